//! The joint adjustment of several stops at one site with the survey-to-GNSS datum offset
//! (`onesite_core::solver::solve_stops`) over a [`Calibrator`]'s prepared stops, and its
//! tables in the calibration file: `[datum]` and `[[stops]]`.

use onesite_core::solver::{solve_stops, MultiStopFit, MultiStopOptions, StopPairs};
use serde::{Deserialize, Serialize};

use super::pipeline::{CalibrateError, Calibration, Calibrator, PreparedStop};

/// `[datum]`: the site's datum offset (the POS's GNSS position minus the survey's), frame n of
/// the site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatumSection {
    /// Whether the horizontal offset was estimated (the vertical one never is).
    pub estimated: bool,
    /// North, east, down, m (zero where not estimated).
    pub offset_ned_m: [f64; 3],
    /// Accuracy standard deviations north, east, down, m (down: the configured prior).
    pub offset_sigma_m: [f64; 3],
    /// Why the horizontal offset was not estimated (absent when it was).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl DatumSection {
    /// The section of a joint solution.
    pub fn of(fit: &MultiStopFit) -> Self {
        let d = &fit.datum;
        Self {
            estimated: d.estimated(),
            offset_ned_m: d.offset_ned_m.into(),
            offset_sigma_m: d.accuracy_sigmas_m().into(),
            reason: d.not_estimated.map(|r| r.to_string()),
        }
    }
}

/// What became of a stop of the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StopStatus {
    /// Scanned and in the adjustment.
    Done,
    /// Its data failed the method.
    Refused,
    /// A failure or a deadline ended it.
    Abandoned,
}

/// `[[stops]]`: one stop of the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopRow {
    /// Stop index in the session (0-based).
    pub index: u32,
    /// GPS time window of the scene, first and last echo, ns since the GPS epoch (zero for a
    /// stop that never scanned).
    pub gps_time: [i64; 2],
    /// POS heading during the stop, deg in [0, 360) (0 for a stop that never scanned).
    pub heading_deg: f64,
    /// Targets of this stop kept by the adjustment.
    pub targets_used: u32,
    /// RMS of their 3D residuals against the joint solution, m.
    pub residual_rms_m: f64,
    /// Done, refused or abandoned.
    pub status: StopStatus,
    /// Why refused or abandoned (absent when done).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl StopRow {
    /// The rows of the stops in a joint solution (all done), `prepared` in the same order.
    pub fn of(fit: &MultiStopFit, prepared: &[PreparedStop]) -> Vec<Self> {
        fit.stops
            .iter()
            .zip(prepared)
            .map(|(s, p)| Self {
                index: s.stop as u32,
                gps_time: [p.solution.window.0.ns(), p.solution.window.1.ns()],
                heading_deg: s.heading_deg.rem_euclid(360.0),
                targets_used: s.targets_used as u32,
                residual_rms_m: s.residual_rms_m,
                status: StopStatus::Done,
                reason: None,
            })
            .collect()
    }

    /// The rows of a calibration's stops (all done): per stop its targets used and their RMS
    /// residual against the combined solution.
    pub fn of_calibration(cal: &Calibration) -> Vec<Self> {
        cal.stops
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let used: Vec<f64> = cal
                    .targets
                    .iter()
                    .filter(|t| t.stop == i && t.used)
                    .filter_map(|t| t.residual_m.map(|v| v.norm_squared()))
                    .collect();
                Self {
                    index: i as u32,
                    gps_time: [p.solution.window.0.ns(), p.solution.window.1.ns()],
                    heading_deg: p
                        .solution
                        .roll_pitch_heading_rad
                        .z
                        .to_degrees()
                        .rem_euclid(360.0),
                    targets_used: used.len() as u32,
                    residual_rms_m: (used.iter().sum::<f64>() / used.len().max(1) as f64).sqrt(),
                    status: StopStatus::Done,
                    reason: None,
                }
            })
            .collect()
    }

    /// A stop that did not get into the adjustment.
    pub fn not_done(index: u32, status: StopStatus, reason: impl Into<String>) -> Self {
        Self {
            index,
            gps_time: [0, 0],
            heading_deg: 0.0,
            targets_used: 0,
            residual_rms_m: 0.0,
            status,
            reason: Some(reason.into()),
        }
    }
}

/// Each prepared stop's matched pairs (as the per-stop adjustment takes them) with its POS
/// solution and reported errors.
pub fn stop_pairs(calibrator: &Calibrator) -> Vec<StopPairs> {
    calibrator
        .stops()
        .iter()
        .map(|stop| StopPairs {
            pairs: calibrator.pairs_of(stop),
            pos: stop.pos_errors(),
        })
        .collect()
}

/// The joint adjustment over every stop added to `calibrator`.
pub fn solve_joint(
    calibrator: &Calibrator,
    options: &MultiStopOptions,
) -> Result<MultiStopFit, CalibrateError> {
    if calibrator.stops().is_empty() {
        return Err(CalibrateError::NoStops);
    }
    Ok(solve_stops(&stop_pairs(calibrator), options)?)
}
