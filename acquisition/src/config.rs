//! What the acquisition core is configured with: stop thresholds, the scan it commands and the
//! deadlines derived from it, and when a session is over.

use crate::pattern::{ScanPattern, ScannerLimits};
use crate::windows::FineScanConfig;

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

/// How a calibration stop is scanned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Procedure {
    /// One dense panorama (the paper's procedure): its targets are extracted and calibrated.
    Panorama(ScanPattern),
    /// A coarse panorama that finds and matches the targets, then one fine window per target;
    /// the fine windows are extracted and calibrated.
    CoarseFine {
        /// The coarse panorama.
        coarse: ScanPattern,
        /// How the windows are planned.
        fine: FineScanConfig,
    },
}

impl Procedure {
    /// The first scan of a stop.
    pub fn first_pattern(&self) -> ScanPattern {
        match self {
            Procedure::Panorama(p) => *p,
            Procedure::CoarseFine { coarse, .. } => *coarse,
        }
    }

    /// The procedure's name in logs (`panorama`, `coarse_fine`).
    pub fn name(&self) -> &'static str {
        match self {
            Procedure::Panorama(_) => "panorama",
            Procedure::CoarseFine { .. } => "coarse_fine",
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
    /// How a stop is scanned.
    pub procedure: Procedure,
    /// The scanner's limits (the scans' expected durations and their deadlines follow).
    pub limits: ScannerLimits,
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
    /// Stops of one calibration session: the scans of each are kept and one adjustment is
    /// made after the last (1: every stop is calibrated on its own).
    pub session_stops: u32,
    /// Spread of headings between a session's stops the operator is asked for, deg.
    pub heading_spread_deg: f64,
}

impl Default for AcquisitionConfig {
    fn default() -> Self {
        Self {
            stop: StopThresholds::default(),
            procedure: Procedure::Panorama(ScanPattern::default()),
            limits: ScannerLimits::default(),
            deadlines: Deadlines::default(),
            max_unlocked_fraction: 1e-4,
            session: SessionPlan::default(),
            min_free_bytes: 0,
            session_stops: 1,
            heading_spread_deg: 60.0,
        }
    }
}

impl AcquisitionConfig {
    /// Expected duration of scanning `pattern`, s of scanner time: the head's worst turn to
    /// its first azimuth (half a revolution) plus its lines ([`ScannerLimits`]).
    pub fn expected_scan_s(&self, pattern: &ScanPattern) -> f64 {
        let l = &self.limits;
        let slew = if l.head_rate_max_deg_s > 0.0 {
            180.0 / l.head_rate_max_deg_s
        } else {
            0.0
        };
        slew + l.scan_duration_s(pattern)
    }

    /// The deadline of a scan of `pattern` after its command, host ns: its expected duration
    /// (scaled to host time), plus the margins.
    pub fn scan_deadline_ns(&self, pattern: &ScanPattern) -> i64 {
        let d = &self.deadlines;
        let scale = if d.time_scale > 0.0 && d.time_scale.is_finite() {
            d.time_scale
        } else {
            1.0
        };
        let s = self.expected_scan_s(pattern) / scale * (1.0 + d.scan_margin_fraction.max(0.0))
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
        // 1000 lines of 1220 shots at 122 kHz: 10 ms a line, 10 s, plus a 3 s turn
        let pattern = ScanPattern {
            theta_min_deg: 30.0,
            theta_max_deg: 130.0,
            theta_step_deg: 100.0 / 1220.0,
            phi_min_deg: 0.0,
            phi_max_deg: 124.875,
            phi_step_deg: 0.125,
        };
        let mut c = AcquisitionConfig::default();
        assert!((c.expected_scan_s(&pattern) - 13.0).abs() < 1e-9);
        c.deadlines.scan_margin_fraction = 0.5;
        c.deadlines.scan_margin_s = 2.0;
        assert_eq!(c.scan_deadline_ns(&pattern), 21_500_000_000);
        c.deadlines.time_scale = 10.0;
        assert_eq!(c.scan_deadline_ns(&pattern), 3_950_000_000);
    }
}
