//! The sync monitor and the one status line a technician reads: scanner PPS lock, POS time
//! sync (Group 7) and alignment, NMEA/PPS against the host clock, link health, the state.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize};

/// Three numbers as `serde_json` writes them, NaN as `null`, read back with NaN (before, one
/// value the POS marks not available made the whole status file unreadable).
fn nullable_triple<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    let v: Option<[Option<f64>; 3]> = Option::deserialize(d)?;
    Ok(v.map(|a| a.map(|x| x.unwrap_or(f64::NAN))))
}

/// `v` with `decimals`, or `-` when it is not a number.
fn number_or_dash(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "-".into()
    }
}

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
    /// Host time the state was entered at, ns since the Unix epoch (its age is the
    /// difference from `host_time_ns`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_since_ns: Option<i64>,
    /// The running scan's progress reported by the scanner, percent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scan_progress_percent: Option<f64>,
    /// POS position RMS (north, east, down), m (Group 2; NaN where the POS marks a value not
    /// available, written `null`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "nullable_triple"
    )]
    pub pos_position_rms_m: Option<[f64; 3]>,
    /// POS attitude RMS (roll, pitch, heading), deg (Group 2; NaN as above).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "nullable_triple"
    )]
    pub pos_attitude_rms_deg: Option<[f64; 3]>,
    /// Satellites the POS's primary receiver tracks (Group 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub satellites: Option<u8>,
    /// The POS's GNSS navigation solution status (Group 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gnss_solution: Option<i8>,
    /// What the operator should do next in a calibration session of several stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<String>,
}

impl Status {
    /// The watch view: one fact a line, with the POS states by their ICD names, the state's
    /// age and the scan's progress.
    pub fn watch_view(&self) -> String {
        use super::status_names::{alignment_name, gnss_solution_name, time_sync_name};
        use std::fmt::Write;
        let mut s = String::new();
        let age = self
            .state_since_ns
            .map(|t| format!(" for {:.0} s", (self.host_time_ns - t).max(0) as f64 * 1e-9))
            .unwrap_or_default();
        let _ = writeln!(s, "state      {}{age}", self.state);
        if let Some(p) = self.scan_progress_percent {
            let _ = writeln!(s, "scan       {p:.0} %");
        }
        let up = |b: bool| if b { "up" } else { "DOWN" };
        let _ = write!(s, "POS        {}", up(self.pos_link));
        if let Some(a) = self.pos_alignment {
            let _ = write!(s, ", {}", alignment_name(a));
        }
        if let Some(t) = self.pos_time_sync {
            let _ = write!(s, ", {}", time_sync_name(t));
        }
        s.push('\n');
        if let (Some(p), Some(a)) = (self.pos_position_rms_m, self.pos_attitude_rms_deg) {
            let [p0, p1, p2] = p.map(|v| number_or_dash(v, 3));
            let [a0, a1, a2] = a.map(|v| number_or_dash(v, 4));
            let _ = writeln!(
                s,
                "POS RMS    position {p0}/{p1}/{p2} m (N/E/D), attitude {a0}/{a1}/{a2} deg (R/P/H)"
            );
        }
        if self.satellites.is_some() || self.gnss_solution.is_some() {
            let _ = writeln!(
                s,
                "POS GNSS   {} satellites, {}",
                self.satellites.map_or("-".to_string(), |n| n.to_string()),
                self.gnss_solution
                    .map_or("no solution reported", gnss_solution_name)
            );
        }
        let _ = writeln!(
            s,
            "scanner    {}, clock {}",
            up(self.scanner_link),
            self.scanner_clock
        );
        let _ = write!(s, "time       GNSS {}", self.gnss_time);
        if let Some(o) = self.host_offset_ns {
            let _ = write!(s, ", host {:+.3} ms", o as f64 * 1e-6);
        }
        if let Some(fix) = &self.gnss_fix {
            let _ = write!(s, ", fix {fix}");
        }
        s.push('\n');
        if let (Some(v), Some(d)) = (self.speed_m_s, self.distance_to_site_m) {
            let _ = writeln!(s, "vehicle    {v:.2} m/s, {d:.0} m from the site");
        }
        let _ = writeln!(
            s,
            "rejected   pos {}, rxp {}, gnss {}",
            self.pos_rejected, self.rxp_rejected, self.nmea_rejected
        );
        if let Some(r) = &self.last_refusal {
            let _ = writeln!(s, "last       {r}");
        }
        if let Some(g) = &self.guidance {
            let _ = writeln!(s, "next       {g}");
        }
        s
    }

    /// Whether every clock the calibration depends on is in a good state.
    pub fn all_synced(&self) -> bool {
        self.pos_alignment == Some(0)
            && self.pos_time_sync == Some(2)
            && self.scanner_clock == "locked"
    }
}

impl fmt::Display for Status {
    /// One line, e.g.
    /// `driving | POS up full navigation, time synchronised | scanner up locked | GNSS locked (+0.3 ms) | 2.1 m/s 40 m from site | rejected pos 0 rxp 0 nmea 0`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use super::status_names::{alignment_name, time_sync_name};
        let up = |b: bool| if b { "up" } else { "DOWN" };
        write!(
            f,
            "{} | POS {} {}, {} | scanner {} {} | GNSS {}",
            self.state,
            up(self.pos_link),
            self.pos_alignment
                .map_or("alignment not reported", alignment_name),
            self.pos_time_sync
                .map_or("time sync not reported", time_sync_name),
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
            "driving | POS up full navigation, time synchronised | scanner DOWN no-data | GNSS absent | 2.14 m/s | rejected pos 0 rxp 0 nmea 0"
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

    /// A Group 2 value the POS marks not available (NaN, written `null`) reads back as NaN and
    /// shows as `-` (before, the status file could not be read at all).
    #[test]
    fn rms_values_not_available_round_trip_and_show_as_a_dash() {
        let s = Status {
            state: "driving".into(),
            pos_position_rms_m: Some([0.02, f64::NAN, 0.03]),
            pos_attitude_rms_deg: Some([f64::NAN; 3]),
            ..Status::default()
        };
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains("[0.02,null,0.03]"), "{json}");
        let back: Status = serde_json::from_str(&json).unwrap();
        assert!(back.pos_position_rms_m.unwrap()[1].is_nan());
        assert_eq!(back.pos_position_rms_m.unwrap()[2], 0.03);
        let text = back.watch_view();
        assert!(
            text.contains("position 0.020/-/0.030 m") && text.contains("attitude -/-/- deg"),
            "{text}"
        );
    }
}
