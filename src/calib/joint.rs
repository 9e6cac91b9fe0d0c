//! The joint adjustment of several stops at one site with the survey-to-GNSS datum offset
//! (`onesite_core::solver::solve_stops`) over a [`Calibrator`]'s prepared stops, and its
//! tables in the calibration file: `[datum]` and `[[stops]]`.

use onesite_core::solver::{solve_stops, DatumOptions, MultiStopFit, MultiStopOptions, StopPairs};
use serde::{Deserialize, Serialize};

use super::pipeline::{CalibrateError, Calibration, Calibrator, PreparedStop};

/// How a session's joint adjustment treats the site's datum offset (the daemon's
/// `[calibration.datum]`; recorded in each `stop-NNN.toml` so a replay adjusts alike).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatumSettings {
    /// Estimate the horizontal offset at all (when separable).
    pub estimate_horizontal: bool,
    /// Least largest pairwise heading difference of the stops for the horizontal offset to be
    /// estimated, deg (the daemon takes `[site] heading_spread_deg`).
    pub min_heading_spread_deg: f64,
    /// Largest condition number of the scaled joint information matrix of lever arm,
    /// boresight and horizontal offset.
    pub max_condition: f64,
    /// Largest accuracy standard deviation of the horizontal offset, m.
    pub max_sigma_m: f64,
    /// Prior standard deviation of the vertical offset, m: not separable from the lever arm's
    /// z by headings, it enters that sigma.
    pub vertical_prior_sigma_m: f64,
}

impl Default for DatumSettings {
    fn default() -> Self {
        let d = DatumOptions::default();
        Self {
            estimate_horizontal: d.estimate_horizontal,
            min_heading_spread_deg: d.min_heading_spread_deg,
            max_condition: d.max_condition,
            max_sigma_m: d.max_sigma_m,
            vertical_prior_sigma_m: d.vertical_prior_sigma_m,
        }
    }
}

impl DatumSettings {
    /// The solver's options.
    pub fn options(&self) -> DatumOptions {
        DatumOptions {
            estimate_horizontal: self.estimate_horizontal,
            min_heading_spread_deg: self.min_heading_spread_deg,
            max_condition: self.max_condition,
            max_sigma_m: self.max_sigma_m,
            vertical_prior_sigma_m: self.vertical_prior_sigma_m,
        }
    }
}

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

/// A stop of a session of several that was refused or abandoned, as the session's last stop
/// records it (`[[missed]]` of `stop-NNN.toml`): not adjusted, listed in `[[stops]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissedStop {
    /// The stop's number (the acquisition core's stop id): orders it among the session's
    /// stops.
    pub stop: u32,
    /// Refused or abandoned.
    pub status: StopStatus,
    /// Why, one sentence.
    pub reason: String,
    /// GPS time from its first scan command (or its end, when it never scanned) to its end, ns
    /// since the GPS epoch (zero: no navigation yet).
    pub gps_time: [i64; 2],
    /// The vehicle's heading at the stop, deg in [0, 360) (0 when unknown).
    pub heading_deg: f64,
}

/// Where each stop of a session goes in its `[[stops]]` table: the adjusted stops (their
/// numbers `done`, in the adjustment's order) and the `missed` ones, ordered by stop number.
/// Returns each adjusted stop's session index and each missed stop's.
pub fn session_order(done: &[u32], missed: &[MissedStop]) -> (Vec<u32>, Vec<u32>) {
    let mut all: Vec<(u32, bool, usize)> = done
        .iter()
        .enumerate()
        .map(|(i, &n)| (n, true, i))
        .chain(missed.iter().enumerate().map(|(j, m)| (m.stop, false, j)))
        .collect();
    all.sort_by_key(|&(n, done_first, i)| (n, !done_first, i));
    let mut done_index = vec![0; done.len()];
    let mut missed_index = vec![0; missed.len()];
    for (position, &(_, is_done, i)) in all.iter().enumerate() {
        let position = position as u32;
        if is_done {
            done_index[i] = position;
        } else {
            missed_index[i] = position;
        }
    }
    (done_index, missed_index)
}

impl Calibration {
    /// Lists the session's refused and abandoned stops with the adjusted ones: `numbers` are
    /// the adjusted stops' numbers in the order they were added, `missed` the others. Every
    /// stop index in the file (`[[stops]]`, the targets, `[[inputs.stops]]`, the rejected
    /// clusters) then counts the session's stops in the order they were made.
    pub fn list_missed_stops(&mut self, numbers: &[u32], missed: &[MissedStop]) {
        if missed.is_empty() || numbers.len() != self.stops.len() {
            return;
        }
        self.session_numbers = numbers.to_vec();
        self.missed = missed.to_vec();
    }

    /// Each adjusted stop's index in the session's `[[stops]]` table (the identity unless
    /// [`Self::list_missed_stops`] listed other stops).
    pub fn session_index(&self) -> Vec<u32> {
        if self.missed.is_empty() {
            return (0..self.stops.len() as u32).collect();
        }
        session_order(&self.session_numbers, &self.missed).0
    }

    /// The `[[stops]]` rows: the adjusted stops' and, ordered among them, the missed ones'.
    pub fn stop_rows(&self) -> Vec<StopRow> {
        let mut rows = if self.joint_stops.is_empty() {
            StopRow::of_calibration(self)
        } else {
            self.joint_stops.clone()
        };
        if self.missed.is_empty() {
            return rows;
        }
        let (done_index, missed_index) = session_order(&self.session_numbers, &self.missed);
        for (row, &index) in rows.iter_mut().zip(&done_index) {
            row.index = index;
        }
        rows.extend(
            self.missed
                .iter()
                .zip(&missed_index)
                .map(|(m, &index)| StopRow {
                    index,
                    gps_time: m.gps_time,
                    heading_deg: m.heading_deg,
                    targets_used: 0,
                    residual_rms_m: 0.0,
                    status: m.status,
                    reason: Some(m.reason.clone()),
                }),
        );
        rows.sort_by_key(|r| r.index);
        rows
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
