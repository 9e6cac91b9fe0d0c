//! The sync monitor and the one status line a technician reads: scanner PPS lock, POS time
//! sync (Group 7) and alignment, NMEA/PPS against the host clock, link health, the state.

use std::fmt;

use serde::{Deserialize, Serialize};

/// The daemon's status as written to `status.json` and printed by `onesite status`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Host time of this status, ns since the Unix epoch.
    pub host_time_ns: i64,
    /// Orchestrator state (display form).
    pub state: String,
    /// Whether the POS data link is up.
    pub pos_link: bool,
    /// POS alignment status code (Group 1; 0 = full navigation), if received.
    pub pos_alignment: Option<u8>,
    /// POS time synchronisation status (Group 7; 2 = fully synchronised), if received.
    pub pos_time_sync: Option<u8>,
    /// Whether the scanner data link is up.
    pub scanner_link: bool,
    /// Scanner clock state: "locked", "holdover", "unlocked" or "no-data".
    pub scanner_clock: String,
    /// GNSS time model state (NMEA + PPS or gpsd; the time model's `Display`), or "absent" when no GNSS
    /// input is configured.
    pub gnss_time: String,
    /// Host clock minus GNSS time (UTC), ns, when known.
    pub host_offset_ns: Option<i64>,
    /// RMS of the host offsets about their fitted line over the recent edges, ns.
    #[serde(default)]
    pub host_jitter_ns: Option<f64>,
    /// gpsd's fix mode (`no-fix`, `2d`, `3d`, `unknown`), when the input is gpsd.
    #[serde(default)]
    pub gnss_fix: Option<String>,
    /// Frames rejected so far on the POS stream.
    pub pos_rejected: u64,
    /// RXP packets rejected plus bytes skipped as garbage, so far.
    pub rxp_rejected: u64,
    /// Lines rejected so far on the GNSS input (NMEA lines, or gpsd's JSON lines).
    pub nmea_rejected: u64,
    /// Speed of the vehicle, m/s.
    pub speed_m_s: Option<f64>,
    /// Distance to the site origin, m.
    pub distance_to_site_m: Option<f64>,
    /// The last refusal, if any.
    pub last_refusal: Option<String>,
    /// What the operator should do next in a calibration session of several stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<String>,
}

impl Status {
    /// Whether every clock the calibration depends on is in a good state.
    pub fn all_synced(&self) -> bool {
        self.pos_alignment == Some(0)
            && self.pos_time_sync == Some(2)
            && self.scanner_clock == "locked"
    }
}

fn opt<T: fmt::Display>(v: &Option<T>) -> String {
    v.as_ref()
        .map_or_else(|| "-".to_owned(), ToString::to_string)
}

impl fmt::Display for Status {
    /// One line, e.g.
    /// `driving | POS up align 0 sync 2 | scanner up locked | GNSS locked (+0.3 ms) | 2.1 m/s 40 m from site | rejected pos 0 rxp 0 nmea 0`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let up = |b: bool| if b { "up" } else { "DOWN" };
        write!(
            f,
            "{} | POS {} align {} sync {} | scanner {} {} | GNSS {}",
            self.state,
            up(self.pos_link),
            opt(&self.pos_alignment),
            opt(&self.pos_time_sync),
            up(self.scanner_link),
            self.scanner_clock,
            self.gnss_time,
        )?;
        if let Some(o) = self.host_offset_ns {
            write!(f, " (host {:+.3} ms", o as f64 * 1e-6)?;
            if let Some(j) = self.host_jitter_ns {
                write!(f, ", jitter {:.3} ms", j * 1e-6)?;
            }
            write!(f, ")")?;
        }
        if let Some(fix) = &self.gnss_fix {
            write!(f, " fix {fix}")?;
        }
        if let Some(s) = self.speed_m_s {
            write!(f, " | {s:.2} m/s")?;
        }
        if let Some(d) = self.distance_to_site_m {
            write!(f, " {d:.0} m from site")?;
        }
        write!(
            f,
            " | rejected pos {} rxp {} nmea {}",
            self.pos_rejected, self.rxp_rejected, self.nmea_rejected
        )?;
        if let Some(r) = &self.last_refusal {
            write!(f, " | last refusal: {r}")?;
        }
        if let Some(g) = &self.guidance {
            write!(f, " | next: {g}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use onesite_nmea::TimeStatus;

    #[test]
    fn one_readable_line() {
        let s = Status {
            state: "driving".into(),
            pos_link: true,
            pos_alignment: Some(0),
            pos_time_sync: Some(2),
            scanner_link: false,
            scanner_clock: "no-data".into(),
            gnss_time: "absent".into(),
            speed_m_s: Some(2.14),
            ..Status::default()
        };
        let line = s.to_string();
        assert_eq!(
            line,
            "driving | POS up align 0 sync 2 | scanner DOWN no-data | GNSS absent | 2.14 m/s | rejected pos 0 rxp 0 nmea 0"
        );
        assert!(!line.contains('\n'));
        assert!(!s.all_synced());
    }

    #[test]
    fn a_locked_time_source_shows_offset_jitter_and_fix() {
        let s = Status {
            state: "driving".into(),
            gnss_time: "locked".into(),
            host_offset_ns: Some(412_000),
            host_jitter_ns: Some(21_000.0),
            gnss_fix: Some("3d".into()),
            ..Status::default()
        };
        let line = s.to_string();
        assert!(
            line.contains("GNSS locked (host +0.412 ms, jitter 0.021 ms) fix 3d |"),
            "{line}"
        );
        let acquiring = TimeStatus::Acquiring {
            consistent_edges: 2,
            needed: 3,
        };
        assert_eq!(acquiring.to_string(), "acquiring (2 of 3 edges)");
    }

    #[test]
    fn round_trips_through_json() {
        let s = Status {
            state: "done".into(),
            host_offset_ns: Some(-1200),
            ..Status::default()
        };
        let back: Status = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}
