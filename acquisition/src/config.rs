//! What the acquisition core is configured with: stop thresholds, the scan it commands and the
//! deadlines derived from it, and when a session is over.

/// When the vehicle counts as stopped, and when as driving again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopThresholds {
    /// Speed below which the vehicle may be stopped, m/s.
    pub speed_max_m_s: f64,
    /// Angular rate (each axis) below which the vehicle may be stopped, rad/s.
    pub rate_max_rad_s: f64,
    /// How long both must hold before the stop is declared, s (GPS time of the solutions).
    pub settle_s: f64,
    /// Speed above which a stopped vehicle is driving again (hysteresis), m/s.
    pub resume_speed_m_s: f64,
    /// Calibrate only within this distance of the site origin, m.
    pub geofence_m: f64,
}

impl Default for StopThresholds {
    fn default() -> Self {
        Self {
            speed_max_m_s: 0.05,
            rate_max_rad_s: 0.5_f64.to_radians(),
            settle_s: 3.0,
            resume_speed_m_s: 0.5,
            geofence_m: 150.0,
        }
    }
}

/// The scan the core commands at a stop, as far as its timing goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanPlan {
    /// Shots the programmed field of view takes (lines x shots per line).
    pub shots: u64,
    /// The measurement program's pulse rate, Hz.
    pub measurement_rate_hz: f64,
}

impl ScanPlan {
    /// The scan's programmed duration at its measurement rate, s of instrument time.
    pub fn duration_s(&self) -> f64 {
        if self.measurement_rate_hz > 0.0 && self.measurement_rate_hz.is_finite() {
            self.shots as f64 / self.measurement_rate_hz
        } else {
            0.0
        }
    }
}

/// How long each phase may take before it is abandoned (the daemon configuration's
/// `[deadlines]` table, snake_case keys, every one optional).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct Deadlines {
    /// Instrument seconds per host second: 1 on a vehicle; the simulators' speed factor when
    /// they run faster than real time. Divides the scan's programmed duration.
    pub time_scale: f64,
    /// Added to the scan's duration for the scan's deadline, as a fraction of it.
    pub scan_margin_fraction: f64,
    /// Added to the scan's duration for the scan's deadline, host s (connection, head
    /// positioning, start-up).
    pub scan_margin_s: f64,
    /// After the scanner reports the measurement finished, how long the data stream may take to
    /// deliver the frame's end, host s.
    pub scene_drain_s: f64,
    /// Longest silence of the navigation solution during a scan, host s.
    pub nav_silence_s: f64,
    /// Longest calibration (extraction, adjustment), host s.
    pub calibration_s: f64,
    /// Longest write of the calibration file, host s.
    pub write_s: f64,
}

impl Default for Deadlines {
    fn default() -> Self {
        Self {
            time_scale: 1.0,
            scan_margin_fraction: 0.25,
            scan_margin_s: 30.0,
            scene_drain_s: 10.0,
            nav_silence_s: 5.0,
            calibration_s: 300.0,
            write_s: 30.0,
        }
    }
}

/// When a calibration session is over (the demo and the tests end there; a vehicle daemon
/// usually runs without an end).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SessionPlan {
    /// The session is over after this many calibrations written; `None`: never.
    pub calibrations: Option<u32>,
    /// The session is over after this many stops ended, whatever their outcome; `None`: never.
    pub stops: Option<u32>,
}

/// The whole configuration of the core.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcquisitionConfig {
    /// Stop detection.
    pub stop: StopThresholds,
    /// The scan commanded at a stop.
    pub scan: ScanPlan,
    /// Phase deadlines.
    pub deadlines: Deadlines,
    /// Largest fraction of a scene's timed echoes allowed without a PPS-locked time.
    pub max_unlocked_fraction: f64,
    /// When the session is over.
    pub session: SessionPlan,
    /// Free disk space a scan needs before it is armed: its expected recording with margin,
    /// plus the reserve the daemon keeps, bytes (0: no check). Compared with the last
    /// [`crate::Event::DiskSpace`].
    pub min_free_bytes: u64,
}

impl Default for AcquisitionConfig {
    fn default() -> Self {
        Self {
            stop: StopThresholds::default(),
            scan: ScanPlan {
                shots: 3334 * 12_000,
                measurement_rate_hz: 122_000.0,
            },
            deadlines: Deadlines::default(),
            max_unlocked_fraction: 1e-4,
            session: SessionPlan::default(),
            min_free_bytes: 0,
        }
    }
}

impl AcquisitionConfig {
    /// The scan's deadline after its command, host ns: the programmed duration at the
    /// measurement rate (scaled to host time), plus the margins.
    pub fn scan_deadline_ns(&self) -> i64 {
        let d = &self.deadlines;
        let scale = if d.time_scale > 0.0 && d.time_scale.is_finite() {
            d.time_scale
        } else {
            1.0
        };
        let s = self.scan.duration_s() / scale * (1.0 + d.scan_margin_fraction.max(0.0))
            + d.scan_margin_s.max(0.0);
        seconds_to_ns(s)
    }
}

/// Seconds to ns, saturating (a deadline of "never" rather than an overflow).
pub(crate) fn seconds_to_ns(s: f64) -> i64 {
    if s.is_nan() || s <= 0.0 {
        0
    } else if s >= 9.0e9 {
        i64::MAX / 4
    } else {
        (s * 1e9).round() as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_deadline_is_duration_plus_margins_in_host_time() {
        let mut c = AcquisitionConfig {
            scan: ScanPlan {
                shots: 1_220_000,
                measurement_rate_hz: 122_000.0,
            },
            ..AcquisitionConfig::default()
        };
        c.deadlines.scan_margin_fraction = 0.5;
        c.deadlines.scan_margin_s = 2.0;
        assert_eq!(c.scan_deadline_ns(), 17_000_000_000);
        c.deadlines.time_scale = 10.0;
        assert_eq!(c.scan_deadline_ns(), 3_500_000_000);
        c.scan.measurement_rate_hz = 0.0;
        assert_eq!(c.scan_deadline_ns(), 2_000_000_000);
    }
}
