//! Fine windows: from the targets a coarse panorama found, one small scan pattern per target
//! at a step fine enough for a set number of points on it (RiSCAN PRO's reflector fine scans,
//! automated).
//!
//! For a target of radius `r` at range `R` (angular radius `a = asin(r / R)`) seen at incidence
//! `i`, the disc covers `pi a^2 cos i` steradians; with a zenith step `d` and an azimuth step
//! `d / sin(theta)` (equal spacing on the sphere) it gets `pi a^2 cos i / d^2` points, so the
//! step for `n` points is `d = a sqrt(pi cos i / n)`, never finer than the scanner can scan
//! ([`ScannerLimits::theta_step_min_deg`]). The window is the disc plus a margin: the coarse
//! centre's uncertainty (never below the coarse sampling's, `spacing / sqrt(12 n)`) times a
//! factor, and a fixed angle.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::pattern::{PatternError, ScanPattern, ScannerLimits};

/// A target the coarse panorama found and matched to the survey. Scanner frame `l`, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseDetection {
    /// The surveyed target's id.
    pub id: String,
    /// Centre in `l`, m.
    pub centre_l_m: [f64; 3],
    /// Standard error of that centre per coordinate, m.
    pub centre_sigma_m: f64,
    /// The target's radius, m.
    pub radius_m: f64,
    /// Incidence angle of the line of sight on the target, rad.
    pub incidence_rad: f64,
    /// Points of the target in the coarse scan.
    pub points: u32,
}

/// What the coarse scan found: the matched targets, and the surveyed ones it did not find.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoarseResult {
    /// Matched targets.
    pub detections: Vec<CoarseDetection>,
    /// Ids of surveyed targets not found in the coarse scan.
    pub missing: Vec<String>,
}

/// Settings of the coarse + fine procedure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct FineScanConfig {
    /// Points wanted on each target.
    pub min_points: u32,
    /// Margin around the disc, in standard errors of the coarse centre.
    pub margin_sigmas: f64,
    /// Fixed margin around the disc, deg.
    pub margin_deg: f64,
    /// Largest window side, deg (a target closer than that is scanned in part).
    pub max_window_deg: f64,
    /// Incidence assumed at most when planning the step (a steeper target gets the step of
    /// this incidence), deg.
    pub max_incidence_deg: f64,
}

impl Default for FineScanConfig {
    fn default() -> Self {
        Self {
            min_points: 400,
            margin_sigmas: 2.5,
            margin_deg: 0.05,
            max_window_deg: 12.0,
            max_incidence_deg: 70.0,
        }
    }
}

/// One planned fine window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowScan {
    /// The target's id.
    pub target: String,
    /// The pattern to program.
    pub pattern: ScanPattern,
    /// Points expected on the target.
    pub expected_points: f64,
    /// Points the coarse scan had on it.
    pub coarse_points: u32,
    /// The coarse centre in `l`, m (the fine extraction keeps the target nearest to it).
    pub coarse_centre_l_m: [f64; 3],
    /// Radius of the search around the coarse centre, m.
    pub search_radius_m: f64,
}

/// Why a target gets no window.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WindowError {
    /// The detection's numbers are not usable (range zero, NaN).
    #[error("target {id}: its coarse centre is not usable (range {range_m} m)")]
    BadDetection {
        /// The target.
        id: String,
        /// Range, m.
        range_m: f64,
    },
    /// The window cannot be scanned.
    #[error("target {id}: {source}")]
    Pattern {
        /// The target.
        id: String,
        /// Why.
        source: PatternError,
    },
}

impl fmt::Display for WindowScan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} ({:.0} points expected)",
            self.target, self.pattern, self.expected_points
        )
    }
}

/// The window of one detection. `coarse` is the coarse pattern (its step sets part of the
/// margin).
pub fn plan_window(
    d: &CoarseDetection,
    coarse: &ScanPattern,
    config: &FineScanConfig,
    limits: &ScannerLimits,
) -> Result<WindowScan, WindowError> {
    let [x, y, z] = d.centre_l_m;
    let range = (x * x + y * y + z * z).sqrt();
    if !range.is_finite() || range <= d.radius_m || !d.radius_m.is_finite() || d.radius_m <= 0.0 {
        return Err(WindowError::BadDetection {
            id: d.id.clone(),
            range_m: range,
        });
    }
    let theta = (z / range).clamp(-1.0, 1.0).acos();
    let phi = y.atan2(x).rem_euclid(std::f64::consts::TAU);
    let disc = (d.radius_m / range).asin();
    let incidence = d
        .incidence_rad
        .abs()
        .min(config.max_incidence_deg.to_radians());
    let n = f64::from(config.min_points.max(1));
    let step = (disc * (std::f64::consts::PI * incidence.cos() / n).sqrt()).to_degrees();
    let [theta_step_lo, theta_step_hi] = [limits.theta_step_min_deg(), limits.theta_step_deg[1]];
    // max then min, not clamp: clamp panics on a NaN bound or bounds in the wrong order, and
    // the limits come from a file (the configuration refuses such limits too).
    let theta_step = step.max(theta_step_lo).min(theta_step_hi);
    let sin_theta = theta.sin().max(1e-3);
    let phi_step = (theta_step / sin_theta)
        .max(limits.phi_step_deg[0])
        .min(limits.phi_step_deg[1]);
    // The coarse sampling bounds the centre's error from below: a disc sampled by n points at
    // the coarse spacing has its centroid off by about spacing / sqrt(12 n) per axis.
    let spacing = coarse.theta_step_deg.max(coarse.phi_step_deg).to_radians() * range;
    let sampling = spacing / (12.0 * f64::from(d.points.max(1))).sqrt();
    let sigma = if d.centre_sigma_m.is_finite() {
        d.centre_sigma_m.max(sampling)
    } else {
        d.radius_m
    };
    let margin_rad = config.margin_sigmas * sigma / range + config.margin_deg.to_radians();
    let half = (disc + margin_rad)
        .to_degrees()
        .min(config.max_window_deg / 2.0);
    let half_phi = (half / sin_theta).min(config.max_window_deg / 2.0);
    let [lo, hi] = limits.line_field_deg;
    let theta_deg = theta.to_degrees();
    let mut phi_min = (phi.to_degrees() - half_phi).rem_euclid(360.0);
    if phi_min >= 360.0 {
        phi_min = 0.0;
    }
    let pattern = ScanPattern {
        theta_min_deg: (theta_deg - half).max(lo),
        theta_max_deg: (theta_deg + half).min(hi),
        theta_step_deg: theta_step,
        phi_min_deg: phi_min,
        phi_max_deg: phi_min + 2.0 * half_phi,
        phi_step_deg: phi_step,
    };
    limits
        .check(&pattern)
        .map_err(|source| WindowError::Pattern {
            id: d.id.clone(),
            source,
        })?;
    let expected_points = std::f64::consts::PI * disc * disc * incidence.cos()
        / (theta_step.to_radians() * phi_step.to_radians() * sin_theta);
    Ok(WindowScan {
        target: d.id.clone(),
        pattern,
        expected_points,
        coarse_points: d.points,
        coarse_centre_l_m: d.centre_l_m,
        search_radius_m: d.radius_m
            + config.margin_sigmas * sigma
            + 0.5 * half.to_radians() * range,
    })
}

/// The windows of every detection, in azimuth order from `head_deg` (where the head stands)
/// so that the head turns once round; detections that get no window come back as errors.
pub fn plan_windows(
    detections: &[CoarseDetection],
    coarse: &ScanPattern,
    config: &FineScanConfig,
    limits: &ScannerLimits,
    head_deg: f64,
) -> (Vec<WindowScan>, Vec<WindowError>) {
    let mut windows = Vec::new();
    let mut errors = Vec::new();
    for d in detections {
        match plan_window(d, coarse, config, limits) {
            Ok(w) => windows.push(w),
            Err(e) => errors.push(e),
        }
    }
    let from = if head_deg.is_finite() { head_deg } else { 0.0 };
    windows.sort_by(|a, b| {
        let ka = (a.pattern.phi_min_deg - from).rem_euclid(360.0);
        let kb = (b.pattern.phi_min_deg - from).rem_euclid(360.0);
        ka.total_cmp(&kb).then_with(|| a.target.cmp(&b.target))
    });
    (windows, errors)
}

/// Expected scanning time of `windows` one after the other from azimuth `head_deg`, with the
/// head's turns between them, s.
pub fn windows_duration_s(windows: &[WindowScan], limits: &ScannerLimits, head_deg: f64) -> f64 {
    let mut head = head_deg;
    let mut total = 0.0;
    for w in windows {
        total += limits.slew_s(head, &w.pattern) + limits.scan_duration_s(&w.pattern);
        head = w.pattern.phi_max_deg.rem_euclid(360.0);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coarse() -> ScanPattern {
        ScanPattern {
            theta_step_deg: 0.1,
            phi_step_deg: 0.1,
            ..ScanPattern::default()
        }
    }

    fn at(id: &str, range: f64, theta_deg: f64, phi_deg: f64) -> CoarseDetection {
        let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
        CoarseDetection {
            id: id.into(),
            centre_l_m: [
                range * t.sin() * p.cos(),
                range * t.sin() * p.sin(),
                range * t.cos(),
            ],
            centre_sigma_m: 0.005,
            radius_m: 0.05,
            incidence_rad: 0.0,
            points: 6,
        }
    }

    #[test]
    fn the_step_gives_the_wanted_points_and_shrinks_with_range() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let near = plan_window(&at("A", 5.0, 90.0, 40.0), &coarse(), &config, &limits).unwrap();
        let far = plan_window(&at("B", 25.0, 90.0, 40.0), &coarse(), &config, &limits).unwrap();
        // a = asin(0.05 / 25) = 0.1146 deg; d = a sqrt(pi / 400) = 0.01016 deg
        assert!(
            (far.pattern.theta_step_deg - 0.010_156).abs() < 1e-5,
            "{far}"
        );
        assert!((near.pattern.theta_step_deg / far.pattern.theta_step_deg - 5.0).abs() < 1e-3);
        for w in [&near, &far] {
            assert!((w.expected_points - 400.0).abs() < 1.0, "{w}");
            // the window holds the disc and its margin
            let half = (w.pattern.theta_max_deg - w.pattern.theta_min_deg) / 2.0;
            assert!(half > (0.05f64 / 25.0).asin().to_degrees() + 0.05);
        }
    }

    #[test]
    fn incidence_needs_a_finer_step() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let mut d = at("A", 10.0, 90.0, 0.0);
        let face = plan_window(&d, &coarse(), &config, &limits).unwrap();
        d.incidence_rad = 60f64.to_radians();
        let steep = plan_window(&d, &coarse(), &config, &limits).unwrap();
        let ratio = face.pattern.theta_step_deg / steep.pattern.theta_step_deg;
        assert!((ratio - 2f64.sqrt()).abs() < 1e-6, "{ratio}");
    }

    #[test]
    fn the_margin_grows_with_the_coarse_uncertainty() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let mut d = at("A", 20.0, 90.0, 10.0);
        let tight = plan_window(&d, &coarse(), &config, &limits).unwrap();
        d.centre_sigma_m = 0.02;
        let loose = plan_window(&d, &coarse(), &config, &limits).unwrap();
        let side = |w: &WindowScan| w.pattern.theta_max_deg - w.pattern.theta_min_deg;
        // 2.5 sigma more of 15 mm on each side at 20 m
        let grown = side(&loose) - side(&tight);
        assert!((grown - 2.0 * (2.5f64 * 0.015 / 20.0).to_degrees()).abs() < 1e-9);
        assert!(loose.search_radius_m > tight.search_radius_m);
    }

    #[test]
    fn a_far_target_is_never_finer_than_the_scanner_can_scan() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig {
            min_points: 100_000,
            ..FineScanConfig::default()
        };
        let w = plan_window(&at("A", 25.0, 90.0, 0.0), &coarse(), &config, &limits).unwrap();
        assert!((w.pattern.theta_step_deg - limits.theta_step_min_deg()).abs() < 1e-12);
        assert!(w.expected_points < 100_000.0);
        assert!(limits.check(&w.pattern).is_ok());
    }

    #[test]
    fn a_window_at_the_seam_crosses_360() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let w = plan_window(&at("A", 10.0, 90.0, 0.05), &coarse(), &config, &limits).unwrap();
        assert!(
            w.pattern.phi_min_deg > 359.0 && w.pattern.phi_min_deg < 360.0,
            "{w}"
        );
        assert!(w.pattern.phi_max_deg > 360.0);
        let centre = w.pattern.phi_centre_deg();
        assert!(!(0.06..=359.99).contains(&centre), "{centre}");
        let w = plan_window(&at("B", 10.0, 90.0, 359.95), &coarse(), &config, &limits).unwrap();
        assert!(w.pattern.phi_max_deg > 360.0 && w.pattern.phi_min_deg < 360.0);
    }

    #[test]
    fn windows_go_round_once_from_the_head() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let dets = [
            at("A", 10.0, 90.0, 300.0),
            at("B", 10.0, 90.0, 20.0),
            at("C", 10.0, 90.0, 200.0),
        ];
        let (w, errors) = plan_windows(&dets, &coarse(), &config, &limits, 180.0);
        assert!(errors.is_empty());
        let order: Vec<&str> = w.iter().map(|w| w.target.as_str()).collect();
        assert_eq!(order, ["C", "A", "B"]);
        let total = windows_duration_s(&w, &limits, 180.0);
        let slews = 20.0 / 60.0 + 100.0 / 60.0 + 80.0 / 60.0;
        assert!(total > slews * 0.95 && total < slews + 10.0, "{total}");
    }

    #[test]
    fn unusable_detections_are_errors() {
        let limits = ScannerLimits::default();
        let config = FineScanConfig::default();
        let mut d = at("A", 10.0, 90.0, 0.0);
        d.centre_l_m = [f64::NAN, 0.0, 0.0];
        let (w, errors) = plan_windows(&[d], &coarse(), &config, &limits, 0.0);
        assert!(w.is_empty());
        assert!(matches!(errors[0], WindowError::BadDetection { .. }));
    }

    #[test]
    fn limits_no_scanner_has_give_an_error_or_a_window_never_a_panic() {
        let config = FineScanConfig::default();
        let bad = [
            ScannerLimits {
                theta_step_deg: [0.0024, f64::NAN],
                ..ScannerLimits::default()
            },
            ScannerLimits {
                phi_step_deg: [0.5, 0.0024],
                ..ScannerLimits::default()
            },
            ScannerLimits {
                measurement_rate_hz: 1.0,
                ..ScannerLimits::default()
            },
        ];
        for limits in bad {
            assert!(limits.invalid().is_some(), "{limits:?}");
            // Reached only if a caller skipped the check: still no panic.
            let _ = plan_window(&at("A", 10.0, 90.0, 0.0), &coarse(), &config, &limits);
        }
        assert_eq!(ScannerLimits::default().invalid(), None);
    }
}
