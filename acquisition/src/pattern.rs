//! A scan pattern (the field of view `SCN_SET_RECT_FOV` programs) and how long a VZ-400 takes
//! to scan it.
//!
//! The timing model (the limits are the datasheet figures of
//! `shared/reference/riegl-vz400-rxp.md` §5; the mechanism is inferred): the line scan is a
//! rotating polygon mirror that sweeps the whole line field (zenith 30 to 130 deg) on every
//! line, whatever the pattern's zenith range, so a line takes the time of the full sweep at
//! the pattern's zenith step, `(line field / theta_step) / measurement rate`, and never less
//! than one line at the highest line rate (120 lines/s) nor less than the head's travel of one
//! azimuth step at its highest rate (60 deg/s). A zenith step so fine that a line would be
//! slower than the lowest line rate (3 lines/s) cannot be scanned: with 122 kHz that is the
//! datasheet's smallest step, about 0.0025 deg. Before its first line the head turns from
//! where it is to the pattern's first azimuth, the shorter way round, at its highest rate.
//!
//! Azimuths: `phi_min_deg` in [0, 360), `phi_max_deg` at most `phi_min_deg + 360`; a window
//! across the frame's 0/360 seam has `phi_max_deg > 360` (for example 355 to 365 deg).

use std::fmt;

use serde::{Deserialize, Serialize};

/// A rectangular scan pattern in SOCS angles, degrees at this edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct ScanPattern {
    /// Lowest zenith angle, deg.
    pub theta_min_deg: f64,
    /// Highest zenith angle, deg.
    pub theta_max_deg: f64,
    /// Zenith step between shots of a line, deg.
    pub theta_step_deg: f64,
    /// First azimuth (head angle), deg.
    pub phi_min_deg: f64,
    /// Last azimuth, deg (above 360 for a window across the seam).
    pub phi_max_deg: f64,
    /// Azimuth step between lines, deg.
    pub phi_step_deg: f64,
}

impl Default for ScanPattern {
    /// The real configuration's dense panorama: 0.03 deg over 100 x 360 deg.
    fn default() -> Self {
        Self {
            theta_min_deg: 30.0,
            theta_max_deg: 130.0,
            theta_step_deg: 0.03,
            phi_min_deg: 0.0,
            phi_max_deg: 360.0,
            phi_step_deg: 0.03,
        }
    }
}

/// Samples from one end of `span` to the other at `step`, both ends included (the scanner's
/// and the simulator's count).
fn count(span: f64, step: f64) -> f64 {
    let n = (span.abs() / step + 1e-9).floor() + 1.0;
    if n.is_finite() {
        n
    } else {
        f64::INFINITY
    }
}

fn saturate(n: f64) -> u64 {
    if n.is_finite() && n < 1e15 {
        n as u64
    } else {
        u64::MAX
    }
}

impl ScanPattern {
    /// Lines (azimuth steps, both ends included).
    pub fn lines(&self) -> u64 {
        saturate(count(
            self.phi_max_deg - self.phi_min_deg,
            self.phi_step_deg,
        ))
    }

    /// Shots of one line inside the pattern (zenith steps, both ends included).
    pub fn shots_per_line(&self) -> u64 {
        saturate(count(
            self.theta_max_deg - self.theta_min_deg,
            self.theta_step_deg,
        ))
    }

    /// Shots of the pattern: lines times shots per line.
    pub fn shots(&self) -> u64 {
        saturate(
            count(self.phi_max_deg - self.phi_min_deg, self.phi_step_deg)
                * count(self.theta_max_deg - self.theta_min_deg, self.theta_step_deg),
        )
    }

    /// The pattern's centre azimuth, deg in [0, 360).
    pub fn phi_centre_deg(&self) -> f64 {
        ((self.phi_min_deg + self.phi_max_deg) / 2.0).rem_euclid(360.0)
    }
}

impl fmt::Display for ScanPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "theta {:.3}..{:.3} step {:.4} deg, phi {:.3}..{:.3} step {:.4} deg",
            self.theta_min_deg,
            self.theta_max_deg,
            self.theta_step_deg,
            self.phi_min_deg,
            self.phi_max_deg,
            self.phi_step_deg
        )
    }
}

/// The scanner's mechanical and measurement limits (datasheet table, §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct ScannerLimits {
    /// Effective measurements per second of the program (122,000 in high speed); not read
    /// from a file (the daemon's `scanner.measurement_rate_hz` sets it).
    #[serde(skip)]
    pub measurement_rate_hz: f64,
    /// The zenith range the mirror sweeps on every line, deg.
    pub line_field_deg: [f64; 2],
    /// Highest line rate, lines/s.
    pub line_rate_max_hz: f64,
    /// Lowest line rate, lines/s.
    pub line_rate_min_hz: f64,
    /// Highest head (frame axis) rate, deg/s.
    pub head_rate_max_deg_s: f64,
    /// Smallest and largest zenith step, deg.
    pub theta_step_deg: [f64; 2],
    /// Smallest and largest azimuth step, deg.
    pub phi_step_deg: [f64; 2],
}

impl Default for ScannerLimits {
    fn default() -> Self {
        Self {
            measurement_rate_hz: 122_000.0,
            line_field_deg: [30.0, 130.0],
            line_rate_max_hz: 120.0,
            line_rate_min_hz: 3.0,
            head_rate_max_deg_s: 60.0,
            theta_step_deg: [0.0024, 0.288],
            phi_step_deg: [0.0024, 0.5],
        }
    }
}

impl ScannerLimits {
    /// The line field's span, deg.
    fn field_span_deg(&self) -> f64 {
        (self.line_field_deg[1] - self.line_field_deg[0]).abs()
    }

    /// The finest zenith step the scanner can take: the datasheet's, or the one at which a
    /// full sweep would be slower than the lowest line rate, deg.
    pub fn theta_step_min_deg(&self) -> f64 {
        let by_rate = self.field_span_deg() * self.line_rate_min_hz / self.measurement_rate_hz;
        self.theta_step_deg[0].max(by_rate)
    }

    /// Duration of one line at the pattern's steps, s.
    pub fn line_duration_s(&self, p: &ScanPattern) -> f64 {
        let sweep = self.field_span_deg() / p.theta_step_deg / self.measurement_rate_hz;
        let by_line_rate = 1.0 / self.line_rate_max_hz;
        let by_head = p.phi_step_deg / self.head_rate_max_deg_s;
        sweep.max(by_line_rate).max(by_head)
    }

    /// Time the head takes from azimuth `from_deg` to the pattern's first azimuth, the shorter
    /// way round, s.
    pub fn slew_s(&self, from_deg: f64, p: &ScanPattern) -> f64 {
        let d = (p.phi_min_deg - from_deg).rem_euclid(360.0);
        d.min(360.0 - d) / self.head_rate_max_deg_s
    }

    /// Duration of the pattern's lines (no slew), s.
    pub fn scan_duration_s(&self, p: &ScanPattern) -> f64 {
        let d = p.lines() as f64 * self.line_duration_s(p);
        if d.is_finite() {
            d
        } else {
            f64::INFINITY
        }
    }

    /// The first limit that cannot be a scanner's: its name (as in `[scanner.limits]`), value
    /// and why. Every number must be finite and above 0, each pair in order, the lowest line
    /// rate at most the highest, and the finest zenith step the line rate allows
    /// ([`Self::theta_step_min_deg`]) at most the coarsest.
    pub fn invalid(&self) -> Option<(&'static str, String, &'static str)> {
        let pairs = [
            ("line_field_deg", self.line_field_deg),
            ("theta_step_deg", self.theta_step_deg),
            ("phi_step_deg", self.phi_step_deg),
        ];
        for (name, [lo, hi]) in pairs {
            if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi) {
                return Some((
                    name,
                    format!("[{lo}, {hi}]"),
                    "must be two finite numbers, at least 0, the first below the second",
                ));
            }
        }
        for (name, v) in [
            ("line_rate_max_hz", self.line_rate_max_hz),
            ("line_rate_min_hz", self.line_rate_min_hz),
            ("head_rate_max_deg_s", self.head_rate_max_deg_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Some((name, v.to_string(), "must be a finite number above 0"));
            }
        }
        if self.line_rate_min_hz > self.line_rate_max_hz {
            return Some((
                "line_rate_min_hz",
                self.line_rate_min_hz.to_string(),
                "must be at most line_rate_max_hz",
            ));
        }
        let finest = self.theta_step_min_deg();
        if finest.is_nan() || finest > self.theta_step_deg[1] {
            return Some((
                "theta_step_deg",
                format!(
                    "[{}, {}] (finest at this measurement and line rate: {finest} deg)",
                    self.theta_step_deg[0], self.theta_step_deg[1]
                ),
                "the finest zenith step the lowest line rate allows is above the coarsest",
            ));
        }
        None
    }

    /// Whether the scanner can scan `p`: finite angles, steps within the limits, the zenith
    /// range inside the line field, an azimuth range of at most one turn.
    pub fn check(&self, p: &ScanPattern) -> Result<(), PatternError> {
        let angles = [
            p.theta_min_deg,
            p.theta_max_deg,
            p.theta_step_deg,
            p.phi_min_deg,
            p.phi_max_deg,
            p.phi_step_deg,
        ];
        if angles.iter().any(|a| !a.is_finite()) {
            return Err(PatternError::NotFinite);
        }
        let theta_min = self.theta_step_min_deg();
        if p.theta_step_deg < theta_min * (1.0 - 1e-9) || p.theta_step_deg > self.theta_step_deg[1]
        {
            return Err(PatternError::ThetaStep {
                step_deg: p.theta_step_deg,
                min_deg: theta_min,
                max_deg: self.theta_step_deg[1],
            });
        }
        if p.phi_step_deg < self.phi_step_deg[0] * (1.0 - 1e-9)
            || p.phi_step_deg > self.phi_step_deg[1]
        {
            return Err(PatternError::PhiStep {
                step_deg: p.phi_step_deg,
                min_deg: self.phi_step_deg[0],
                max_deg: self.phi_step_deg[1],
            });
        }
        let [lo, hi] = self.line_field_deg;
        if p.theta_min_deg < lo - 1e-9 || p.theta_max_deg > hi + 1e-9 {
            return Err(PatternError::OutsideLineField {
                theta_min_deg: p.theta_min_deg,
                theta_max_deg: p.theta_max_deg,
                field_deg: self.line_field_deg,
            });
        }
        if p.theta_max_deg < p.theta_min_deg
            || !(0.0..360.0).contains(&p.phi_min_deg)
            || p.phi_max_deg < p.phi_min_deg
            || p.phi_max_deg > p.phi_min_deg + 360.0 + 1e-9
        {
            return Err(PatternError::Range);
        }
        Ok(())
    }
}

/// Why a pattern cannot be scanned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PatternError {
    /// An angle is NaN or infinite.
    #[error("the scan pattern has an angle that is not a finite number")]
    NotFinite,
    /// The zenith step is outside the scanner's range.
    #[error(
        "zenith step {step_deg:.4} deg is outside the scanner's {min_deg:.4}..{max_deg:.3} deg"
    )]
    ThetaStep {
        /// The step, deg.
        step_deg: f64,
        /// Finest step, deg.
        min_deg: f64,
        /// Coarsest step, deg.
        max_deg: f64,
    },
    /// The azimuth step is outside the scanner's range.
    #[error(
        "azimuth step {step_deg:.4} deg is outside the scanner's {min_deg:.4}..{max_deg:.3} deg"
    )]
    PhiStep {
        /// The step, deg.
        step_deg: f64,
        /// Finest step, deg.
        min_deg: f64,
        /// Coarsest step, deg.
        max_deg: f64,
    },
    /// The zenith range leaves the line field.
    #[error(
        "zenith {theta_min_deg:.3}..{theta_max_deg:.3} deg leaves the scanner's line field \
         {:.1}..{:.1} deg", field_deg[0], field_deg[1]
    )]
    OutsideLineField {
        /// Lowest zenith, deg.
        theta_min_deg: f64,
        /// Highest zenith, deg.
        theta_max_deg: f64,
        /// The line field, deg.
        field_deg: [f64; 2],
    },
    /// The ranges are reversed or the azimuth range is not within one turn from [0, 360).
    #[error("the scan pattern's ranges are reversed, or its azimuths are not within one turn starting in 0..360 deg")]
    Range,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(step: f64, phi_step: f64) -> ScanPattern {
        ScanPattern {
            theta_min_deg: 80.0,
            theta_max_deg: 80.4,
            theta_step_deg: step,
            phi_min_deg: 90.0,
            phi_max_deg: 90.4,
            phi_step_deg: phi_step,
        }
    }

    #[test]
    fn a_line_sweeps_the_whole_field_at_the_step() {
        let l = ScannerLimits::default();
        // 100 deg / 0.01 deg = 10,000 shots at 122 kHz
        let p = window(0.01, 0.01);
        assert!((l.line_duration_s(&p) - 10_000.0 / 122_000.0).abs() < 1e-12);
        assert_eq!(p.lines(), 41);
        assert_eq!(p.shots_per_line(), 41);
        assert!((l.scan_duration_s(&p) - 41.0 * 10_000.0 / 122_000.0).abs() < 1e-9);
    }

    #[test]
    fn line_rate_and_head_rate_bound_a_line_below() {
        let l = ScannerLimits::default();
        // 0.1 deg: 1000 shots = 8.2 ms, below 1/120 s
        assert!((l.line_duration_s(&window(0.1, 0.1)) - 1.0 / 120.0).abs() < 1e-12);
        // 0.5 deg azimuth step at 60 deg/s = 8.33 ms; at 0.2 deg zenith 500 shots = 4.1 ms
        let p = window(0.2, 0.5);
        assert!((l.line_duration_s(&p) - 0.5 / 60.0).abs() < 1e-12);
    }

    #[test]
    fn the_finest_step_follows_from_the_lowest_line_rate() {
        let l = ScannerLimits::default();
        let min = l.theta_step_min_deg();
        assert!((min - 100.0 * 3.0 / 122_000.0).abs() < 1e-12, "{min}");
        assert!(l.check(&window(min, 0.01)).is_ok());
        assert!(matches!(
            l.check(&window(0.002, 0.01)),
            Err(PatternError::ThetaStep { .. })
        ));
        assert!(matches!(
            l.check(&window(0.01, 0.001)),
            Err(PatternError::PhiStep { .. })
        ));
        assert!(matches!(
            l.check(&window(0.3, 0.01)),
            Err(PatternError::ThetaStep { .. })
        ));
    }

    #[test]
    fn slews_take_the_shorter_way_round() {
        let l = ScannerLimits::default();
        let mut p = window(0.01, 0.01);
        p.phi_min_deg = 350.0;
        p.phi_max_deg = 370.0;
        assert!(l.check(&p).is_ok(), "a window across the seam");
        assert!((l.slew_s(10.0, &p) - 20.0 / 60.0).abs() < 1e-12);
        assert!((l.slew_s(170.0, &p) - 180.0 / 60.0).abs() < 1e-12);
        p.phi_min_deg = 360.0;
        assert_eq!(l.check(&p), Err(PatternError::Range));
    }

    #[test]
    fn default_panorama_counts() {
        let p = ScanPattern::default();
        assert_eq!(p.shots(), 12_001 * 3_334);
        assert_eq!(p.lines(), 12_001);
    }
}
