//! The extracted target centres against the simulator's truth: each used target's centre in
//! the scanner frame `l` compared with the true centre moved into `l` with the true vehicle
//! pose at the stop and the true mounting (the extraction's own error, free of the POS's and
//! the survey's).

use std::fmt;

use nalgebra::Vector3;
use onesite_core::GpsTime;
use onesite_sim::scenario::Scenario;
use onesite_sim::trajectory::{MountingTruth, Trajectory};

use crate::calib::Calibration;

/// Extraction errors of one calibration, m.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractionTruth {
    /// `(target id, range m, |extracted - true| m)` of every detected surveyed target.
    pub errors: Vec<(String, f64, f64)>,
}

impl ExtractionTruth {
    /// RMS of the errors, m.
    pub fn rms_m(&self) -> f64 {
        let n = self.errors.len().max(1) as f64;
        (self.errors.iter().map(|e| e.2 * e.2).sum::<f64>() / n).sqrt()
    }

    /// Largest error, m.
    pub fn max_m(&self) -> f64 {
        self.errors.iter().map(|e| e.2).fold(0.0, f64::max)
    }
}

impl fmt::Display for ExtractionTruth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo, hi) = self
            .errors
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), e| {
                (a.min(e.1), b.max(e.1))
            });
        write!(
            f,
            "target centres against the truth: RMS {:.3} mm, largest {:.3} mm over {} targets at {:.1}-{:.1} m",
            self.rms_m() * 1e3,
            self.max_m() * 1e3,
            self.errors.len(),
            lo,
            hi
        )
    }
}

/// Compares the calibration's extracted centres with the scenario's true ones.
pub fn extraction_truth(cal: &Calibration, scenario: &Scenario) -> ExtractionTruth {
    let traj = Trajectory::from_scenario(scenario);
    let mount = MountingTruth::from_scenario(scenario);
    let start = GpsTime::from_week_sow(scenario.start.gps_week, scenario.start.sow_s);
    let mut errors = Vec::new();
    for t in &cal.targets {
        let (Some(x_l), Some(stop)) = (t.scanner_xyz_m, cal.stops.get(t.stop)) else {
            continue;
        };
        let Some(spec) = scenario.site.targets.iter().find(|s| s.id == t.id) else {
            continue;
        };
        let Some(time) = stop.scene_stats.first_time else {
            continue;
        };
        let (origin_s, r_s_from_l) = mount.scanner_pose(&traj.state_at(time.seconds_since(start)));
        let truth_l = r_s_from_l.transpose() * (Vector3::from(spec.center_m) - origin_s);
        errors.push((t.id.clone(), truth_l.norm(), (x_l - truth_l).norm()));
    }
    ExtractionTruth { errors }
}
