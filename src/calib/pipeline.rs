//! The one-site calibration pipeline: per stop, scene checks, the POS stop solution, target
//! extraction, the surveyed targets moved into the vehicle frame and the automatic
//! correspondence; over all stops, the weighted adjustment with outlier removal and the two
//! uncertainties (precision from the residuals, accuracy with the POS's reported errors).
//!
//! The daemon and `onesite calibrate` both go through [`Calibrator`] (or [`calibrate_stop`]
//! for a single stop).

use nalgebra::{DMatrix, Matrix3, Matrix6, Rotation3, Vector3, Vector6};
use onesite_core::geodesy::{r_n_from_e, Geodetic};
use onesite_core::solver::{
    self, match_points, pos_error_covariance, propagate_xv_covariance, CorrespondenceError, Fit,
    MatchOptions, PointPair, PosStopErrors, SolverError, SolverOptions,
};
use serde::{Deserialize, Serialize};

use super::fine::{fine_extraction, FineNote, FineWindow};
use super::scene::{Scene, SceneStats};
use super::site::SurveyedTarget;
use super::stop::{solve_stop, PosRecords, StopError, StopLimits, StopSolution};
use crate::extract::{extract_targets, ExtractConfig, Extraction};

/// Settings of the calibration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Target extraction.
    pub extract: ExtractConfig,
    /// Limits of a usable stop.
    pub stop: StopLimits,
    /// Distance agreement of the automatic correspondence (m).
    pub match_tolerance_m: f64,
    /// Fewest matched targets per stop.
    pub min_matches: usize,
    /// Significance level of the outlier test (data snooping).
    pub outlier_alpha: f64,
    /// Refuse scenes in which more than this fraction of the echoes had no PPS-locked GPS
    /// time (holdover, or no GPS time at all: such echoes are not in the scene, so the
    /// calibration cannot see that part of it); a scene with none timed is refused.
    pub max_unlocked_fraction: f64,
    /// The site datum offset of a session of several stops.
    pub datum: super::joint::DatumSettings,
}

impl CalibrationConfig {
    /// The options of a session's joint adjustment ([`Calibrator::solve_session`]).
    pub fn multi_stop_options(&self) -> onesite_core::solver::MultiStopOptions {
        onesite_core::solver::MultiStopOptions {
            solver: SolverOptions {
                alpha: self.outlier_alpha,
                ..SolverOptions::default()
            },
            datum: self.datum.options(),
        }
    }
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            extract: ExtractConfig::default(),
            stop: StopLimits::default(),
            match_tolerance_m: 0.02,
            min_matches: 4,
            outlier_alpha: 0.001,
            max_unlocked_fraction: 0.0,
            datum: super::joint::DatumSettings::default(),
        }
    }
}

/// A setting of a [`CalibrationConfig`] outside its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}` is {value}: it {reason}")]
pub struct InvalidSetting {
    /// The setting, as its TOML key.
    pub key: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must be.
    pub reason: &'static str,
}

impl CalibrationConfig {
    /// Every number finite; lengths, tolerances, sigmas and the condition limit above 0; the
    /// outlier test's significance in (0, 1) and the unlocked fraction in [0, 1]; at least one
    /// point a cluster and one match a stop. The site file and the daemon's configuration
    /// check their parts as they are read; a stop record (`stop-NNN.toml`) carries the whole,
    /// and is checked with this before a calibration reads it.
    pub fn check(&self) -> Result<(), InvalidSetting> {
        check_extract_and_stop(&self.extract, &self.stop)?;
        let d = &self.datum;
        let positive: [(&'static str, f64); 3] = [
            ("match_tolerance_m", self.match_tolerance_m),
            ("datum.max_condition", d.max_condition),
            ("datum.max_sigma_m", d.max_sigma_m),
        ];
        let finite: [(&'static str, f64); 2] = [
            ("datum.min_heading_spread_deg", d.min_heading_spread_deg),
            ("datum.vertical_prior_sigma_m", d.vertical_prior_sigma_m),
        ];
        check_ranges(&positive, &finite)?;
        let invalid = |key, value, reason| Err(InvalidSetting { key, value, reason });
        if d.vertical_prior_sigma_m < 0.0 {
            let v = d.vertical_prior_sigma_m;
            return invalid("datum.vertical_prior_sigma_m", v, "must not be negative");
        }
        if !(self.outlier_alpha > 0.0 && self.outlier_alpha < 1.0) {
            let v = self.outlier_alpha;
            return invalid("outlier_alpha", v, "must lie between 0 and 1");
        }
        if !(0.0..=1.0).contains(&self.max_unlocked_fraction) {
            let v = self.max_unlocked_fraction;
            return invalid(
                "max_unlocked_fraction",
                v,
                "must lie between 0 and 1 inclusive",
            );
        }
        if self.min_matches == 0 {
            return invalid("min_matches", 0.0, "must be at least 1");
        }
        Ok(())
    }
}

/// The extraction settings and the stop limits of [`CalibrationConfig::check`] (the site file
/// checks these with it): lengths and tolerances finite and above 0, every other number finite,
/// at least one point a cluster.
pub fn check_extract_and_stop(e: &ExtractConfig, l: &StopLimits) -> Result<(), InvalidSetting> {
    let positive: [(&'static str, f64); 5] = [
        ("extract.cluster_tolerance_m", e.cluster_tolerance_m),
        ("extract.target_radius_m", e.target_radius_m),
        ("extract.radius_tolerance_m", e.radius_tolerance_m),
        ("stop.max_position_deviation_m", l.max_position_deviation_m),
        (
            "stop.max_attitude_deviation_deg",
            l.max_attitude_deviation_deg,
        ),
    ];
    let finite: [(&'static str, f64); 7] = [
        ("extract.threshold.min_db", f64::from(e.threshold.min_db())),
        ("extract.max_plane_rms_m", e.max_plane_rms_m),
        ("extract.max_roundness", e.max_roundness),
        ("extract.max_elongation", e.max_elongation),
        ("extract.angle_noise_rad", e.angle_noise_rad),
        ("stop.max_speed_m_s", l.max_speed_m_s),
        ("stop.status_margin_s", l.status_margin_s),
    ];
    check_ranges(&positive, &finite)?;
    for (key, n) in [
        ("extract.min_points", e.min_points),
        ("extract.max_points", e.max_points),
    ] {
        if n == 0 {
            return Err(InvalidSetting {
                key,
                value: 0.0,
                reason: "must be at least 1",
            });
        }
    }
    Ok(())
}

/// Each of `positive` finite and above 0, each of `finite` finite.
fn check_ranges(
    positive: &[(&'static str, f64)],
    finite: &[(&'static str, f64)],
) -> Result<(), InvalidSetting> {
    let invalid = |key, value, reason| Err(InvalidSetting { key, value, reason });
    for &(key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return invalid(key, v, "must be a finite number above 0");
        }
    }
    for &(key, v) in finite {
        if !v.is_finite() {
            return invalid(key, v, "must be a finite number");
        }
    }
    Ok(())
}

/// Why a calibration was refused or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrateError {
    /// The stop is not fit to calibrate (moving, not aligned, not synchronised, not locked).
    #[error("stop {stop}: {source}")]
    Stop {
        /// Stop index.
        stop: usize,
        /// The reason.
        source: StopError,
    },
    /// The scene had no echoes.
    #[error("stop {stop}: the scene has no echoes")]
    EmptyScene {
        /// Stop index.
        stop: usize,
    },
    /// The scene buffer dropped echoes above the threshold.
    #[error(
        "stop {stop}: {dropped} echoes above the threshold were dropped (buffer cap {cap}); \
         raise the threshold"
    )]
    SceneOverflow {
        /// Stop index.
        stop: usize,
        /// Echoes dropped.
        dropped: u64,
        /// The cap.
        cap: u64,
    },
    /// Extracted and surveyed targets could not be paired.
    #[error("stop {stop}: {found} targets extracted, {surveyed} surveyed: {source}")]
    Correspondence {
        /// Stop index.
        stop: usize,
        /// Targets extracted.
        found: usize,
        /// Targets surveyed.
        surveyed: usize,
        /// The reason.
        source: CorrespondenceError,
    },
    /// Too few matched targets in a stop.
    #[error("stop {stop}: {matched} targets matched, at least {min} needed")]
    TooFewMatches {
        /// Stop index.
        stop: usize,
        /// Targets matched.
        matched: usize,
        /// Configured minimum.
        min: usize,
    },
    /// No stop was added.
    #[error("no stop to calibrate from")]
    NoStops,
    /// The adjustment failed.
    #[error("adjustment: {0}")]
    Solver(#[from] SolverError),
    /// The adjustment of one stop failed.
    #[error("stop {stop}: adjustment: {source}")]
    StopSolver {
        /// Stop index.
        stop: usize,
        /// The reason.
        source: SolverError,
    },
    /// The solution is at gimbal lock (omega_y = +-90 deg): no angle covariance.
    #[error("boresight omega_y at +-90 deg: the angles have no covariance")]
    GimbalLock,
}

impl CalibrateError {
    /// Index of the stop the error is about (in the order the stops were added), if it is
    /// about one.
    pub fn stop_index(&self) -> Option<usize> {
        match self {
            Self::Stop { stop, .. }
            | Self::EmptyScene { stop }
            | Self::SceneOverflow { stop, .. }
            | Self::Correspondence { stop, .. }
            | Self::TooFewMatches { stop, .. }
            | Self::StopSolver { stop, .. } => Some(*stop),
            Self::NoStops | Self::Solver(_) | Self::GimbalLock => None,
        }
    }

    /// The error as one sentence naming its stop `numbers[index]` (the session's stop
    /// numbers, in the order the stops were added) instead of its index: what the daemon and
    /// `calibrate --session` show, where "stop 0" would not be the operator's stop 42.
    pub fn naming_stops(&self, numbers: &[u32]) -> String {
        let text = self.to_string();
        let Some(index) = self.stop_index() else {
            return text;
        };
        match (
            numbers.get(index),
            text.strip_prefix(&format!("stop {index}: ")),
        ) {
            (Some(number), Some(rest)) => format!("stop {number}: {rest}"),
            _ => text,
        }
    }
}

/// One stop ready for the adjustment.
#[derive(Debug, Clone)]
pub struct PreparedStop {
    /// The POS solution.
    pub solution: StopSolution,
    /// The extracted targets (and rejected clusters).
    pub extraction: Extraction,
    /// Statistics of the scene.
    pub scene_stats: SceneStats,
    /// ECEF position of the POS reference point (m).
    pub p_e_m: Vector3<f64>,
    /// `r_v_from_e = r_v_from_n r_n_from_e` at the stop.
    pub r_v_from_e: Matrix3<f64>,
    /// Every surveyed target in this stop's vehicle frame (m), in survey order.
    pub survey_v_m: Vec<Vector3<f64>>,
    /// `(extracted target index, surveyed target index)` pairs.
    pub matches: Vec<(usize, usize)>,
    /// Confidence of the correspondence (1: no other motion explains any pair).
    pub match_confidence: f64,
    /// The fine windows of a coarse + fine stop (empty for a single panorama).
    pub fine: Vec<FineNote>,
}

impl PreparedStop {
    /// The stop's POS attitude and reported errors, for the adjustment's POS terms.
    pub fn pos_errors(&self) -> PosStopErrors {
        let rph = self.solution.roll_pitch_heading_rad;
        PosStopErrors {
            roll_rad: rph.x,
            pitch_rad: rph.y,
            heading_rad: rph.z,
            sigma_position_ned_m: self.solution.reported.position_ned_m,
            sigma_attitude_rad: self.solution.reported.attitude_rad,
        }
    }
}

/// One row of the per-target report.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetReport {
    /// Surveyed id ("" for an unmatched detection).
    pub id: String,
    /// Stop index.
    pub stop: usize,
    /// In the final solution.
    pub used: bool,
    /// Why not ("" when used).
    pub reason: String,
    /// Extracted centre in `l` (m).
    pub scanner_xyz_m: Option<Vector3<f64>>,
    /// Surveyed position in `v` (m).
    pub vehicle_xyz_m: Option<Vector3<f64>>,
    /// Residual `x_v - (r_v_from_l x_l + lever_arm)` in `v` (m).
    pub residual_m: Option<Vector3<f64>>,
    /// Cluster points (0 when not detected).
    pub points: usize,
    /// Fitted radius (m).
    pub radius_m: f64,
    /// Range (m).
    pub range_m: f64,
    /// Incidence angle (rad).
    pub incidence_rad: f64,
    /// Zenith step of the target's fine window, deg (`None`: no fine window).
    pub fine_step_deg: Option<f64>,
    /// Points of the target in the coarse panorama (`None`: no fine window).
    pub coarse_points: Option<u32>,
}

/// A solved calibration.
///
/// Each stop is adjusted on its own (weights from the targets' standard errors, outliers
/// removed by data snooping); the stops are then combined as independent estimates weighted by
/// the inverse of (precision + POS-induced) covariance, because a stop's POS error moves all
/// its targets together: that is the generalised least-squares solution with the POS errors
/// correlated within a stop and independent between stops. With one stop the combination is
/// that stop's adjustment.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// Rotation from the scanner frame to the vehicle frame.
    pub r_v_from_l: Rotation3<f64>,
    /// Scanner origin in `v` (m).
    pub lever_arm_m: Vector3<f64>,
    /// `(omega_x, omega_y, omega_z)` (rad).
    pub angles_rad: Vector3<f64>,
    /// Precision: covariance from the residuals (lever arm m, angles rad).
    pub precision_covariance: Matrix6<f64>,
    /// The POS reported errors propagated into the parameters.
    pub pos_covariance: Matrix6<f64>,
    /// Accuracy: precision + POS.
    pub accuracy_covariance: Matrix6<f64>,
    /// RMS of the 3D residuals of the used targets against the combined solution (m).
    pub residual_rms_m: f64,
    /// Pooled a-posteriori standard deviation of unit weight of the stop adjustments.
    pub sigma0: f64,
    /// Targets removed as outliers (all stops).
    pub outliers: usize,
    /// The solver's result per stop.
    pub stop_fits: Vec<Fit>,
    /// The stops used.
    pub stops: Vec<PreparedStop>,
    /// Per-target report.
    pub targets: Vec<TargetReport>,
    /// Scanning time of the stop, from the first scan command to the end of the last scan, s
    /// (set by the caller that knows it).
    pub stop_scan_s: Option<f64>,
    /// The site's datum offset, when several stops were adjusted jointly
    /// ([`Calibrator::solve_session`]).
    pub datum: Option<super::joint::DatumSection>,
    /// The stops' rows of a joint adjustment (empty: the per-stop rows are derived).
    pub joint_stops: Vec<super::joint::StopRow>,
    /// The session's refused and abandoned stops, listed in `[[stops]]`
    /// ([`Calibration::list_missed_stops`]).
    pub missed: Vec<super::joint::MissedStop>,
    /// The adjusted stops' numbers, in the order of `stops` (set with `missed`).
    pub session_numbers: Vec<u32>,
    /// The files calibrated from, when the caller recorded them (`[[inputs.files]]`).
    pub inputs: Vec<super::provenance::InputFile>,
    /// Each stop's scanner identity from its stream's `header`, when the caller read it.
    pub scanner_identity: Vec<Option<String>>,
    /// The POS's identity (Group 99 system version), when its recording had one.
    pub pos_identity: Option<String>,
}

fn sigmas(c: &Matrix6<f64>) -> Vector6<f64> {
    c.diagonal().map(|v| v.max(0.0).sqrt())
}

impl Calibration {
    /// Accuracy standard deviations `[lever arm (m); angles (rad)]`.
    pub fn accuracy_sigmas(&self) -> Vector6<f64> {
        sigmas(&self.accuracy_covariance)
    }

    /// Precision standard deviations `[lever arm (m); angles (rad)]`.
    pub fn precision_sigmas(&self) -> Vector6<f64> {
        sigmas(&self.precision_covariance)
    }

    /// Whether every echo of every stop had a PPS-locked GPS time: none in holdover, none
    /// without GPS time (stops with a small unlocked fraction within the configured limit are
    /// accepted, but make this false).
    pub fn pps_locked(&self) -> bool {
        self.stops.iter().all(|s| s.scene_stats.pps_locked())
    }

    /// Echoes without GPS time over the stops (not in the scenes: counted only).
    pub fn untimed_echoes(&self) -> u64 {
        self.stops
            .iter()
            .map(|s| s.scene_stats.echoes_untimed)
            .sum()
    }

    /// The largest fraction of echoes without a PPS-locked GPS time (holdover or none) over
    /// the stops.
    pub fn unlocked_fraction(&self) -> f64 {
        self.stops
            .iter()
            .map(|s| s.scene_stats.unlocked_fraction())
            .fold(0.0, f64::max)
    }
}

/// Collects stops and solves the calibration from them.
#[derive(Debug, Clone)]
pub struct Calibrator {
    config: CalibrationConfig,
    survey: Vec<SurveyedTarget>,
    stops: Vec<PreparedStop>,
}

impl Calibrator {
    /// A calibrator for a site's surveyed targets.
    pub fn new(config: CalibrationConfig, survey: Vec<SurveyedTarget>) -> Self {
        Self {
            config,
            survey,
            stops: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &CalibrationConfig {
        &self.config
    }

    /// The stops added so far.
    pub fn stops(&self) -> &[PreparedStop] {
        &self.stops
    }

    /// Adds one stop: checks the scene, solves the stop's POS solution over the scene's time
    /// window, extracts the targets and pairs them with the survey. A refused stop is not
    /// added.
    pub fn add_stop(
        &mut self,
        scene: &Scene,
        pos: &PosRecords,
    ) -> Result<&PreparedStop, CalibrateError> {
        let stop = self.stops.len();
        let stats = &scene.stats;
        check_not_overflowed(stats, stop)?;
        let solution = solution_over_scene(stats, pos, &self.config.stop, stop)?;
        let extraction = extract_targets(&scene.points, &self.config.extract);
        self.add_prepared(solution, extraction, stats.clone())
    }

    /// Adds one coarse + fine stop: the POS solution over the whole stop (the coarse scan's
    /// first echo to the last window's last), the targets extracted from the fine windows
    /// ([`fine_extraction`]), paired with the survey as any stop.
    pub fn add_stop_windows(
        &mut self,
        coarse: &Scene,
        windows: &[(&FineWindow, &Scene)],
        pos: &PosRecords,
    ) -> Result<&PreparedStop, CalibrateError> {
        let stop = self.stops.len();
        let mut all: Vec<&SceneStats> = vec![&coarse.stats];
        all.extend(windows.iter().map(|(_, s)| &s.stats));
        let stats = SceneStats::merged(&all);
        check_not_overflowed(&stats, stop)?;
        let solution = solution_over_scene(&stats, pos, &self.config.stop, stop)?;
        let (extraction, notes) = fine_extraction(coarse, windows, &self.config.extract);
        self.add_prepared(solution, extraction, stats)?;
        let prepared = &mut self.stops[stop];
        prepared.fine = notes;
        Ok(&self.stops[stop])
    }

    /// Adds one stop from its parts (for callers that solved and extracted themselves).
    pub fn add_prepared(
        &mut self,
        solution: StopSolution,
        extraction: Extraction,
        scene_stats: SceneStats,
    ) -> Result<&PreparedStop, CalibrateError> {
        let stop = self.stops.len();
        if scene_stats.unlocked_fraction() > self.config.max_unlocked_fraction {
            return Err(CalibrateError::Stop {
                stop,
                source: StopError::ScannerNotPpsLocked {
                    unlocked: scene_stats.echoes_not_locked(),
                    total: scene_stats.echoes_seen,
                    untimed: scene_stats.echoes_untimed,
                },
            });
        }
        let (p_e_m, r_v_from_e, survey_v_m) = survey_in_vehicle(&solution, &self.survey);
        let centre = self.config.extract.centre;
        let x_l: Vec<Vector3<f64>> = extraction
            .targets
            .iter()
            .map(|t| t.centre(centre))
            .collect();
        let options = MatchOptions {
            tolerance_m: self.config.match_tolerance_m,
            min_matches: self.config.min_matches.max(3),
            ..MatchOptions::default()
        };
        let corr = match_points(&x_l, &survey_v_m, &options).map_err(|source| {
            CalibrateError::Correspondence {
                stop,
                found: x_l.len(),
                surveyed: survey_v_m.len(),
                source,
            }
        })?;
        if corr.pairs.len() < self.config.min_matches {
            return Err(CalibrateError::TooFewMatches {
                stop,
                matched: corr.pairs.len(),
                min: self.config.min_matches,
            });
        }
        self.stops.push(PreparedStop {
            solution,
            extraction,
            scene_stats,
            p_e_m,
            r_v_from_e,
            survey_v_m,
            matches: corr.pairs,
            match_confidence: corr.confidence,
            fine: Vec::new(),
        });
        Ok(&self.stops[stop])
    }

    /// Solves the mounting parameters from every stop added.
    pub fn solve(&self) -> Result<Calibration, CalibrateError> {
        if self.stops.is_empty() {
            return Err(CalibrateError::NoStops);
        }
        let options = SolverOptions {
            alpha: self.config.outlier_alpha,
            ..SolverOptions::default()
        };
        let mut solved = Vec::with_capacity(self.stops.len());
        for (s, stop) in self.stops.iter().enumerate() {
            solved.push(self.solve_one(s, stop, &options)?);
        }

        // Combine in [lever arm; rotation vector of a left perturbation of the first stop's
        // rotation]: x = (sum W_s)^-1 sum W_s x_s, W_s = (P_s + Q_s)^-1.
        let r0 = solved[0].fit.r_v_from_l;
        let mut w_sum = Matrix6::zeros();
        let mut wx_sum = Vector6::zeros();
        let mut weights = Vec::with_capacity(solved.len());
        for st in &solved {
            let w = (st.precision_rotvec + st.pos_rotvec).try_inverse().ok_or(
                CalibrateError::Solver(SolverError::SingularNormalMatrix {
                    condition_number: f64::INFINITY,
                }),
            )?;
            let phi = (st.fit.r_v_from_l * r0.inverse()).scaled_axis();
            let x = Vector6::new(
                st.fit.lever_arm_m.x,
                st.fit.lever_arm_m.y,
                st.fit.lever_arm_m.z,
                phi.x,
                phi.y,
                phi.z,
            );
            w_sum += w;
            wx_sum += w * x;
            weights.push(w);
        }
        let w_inv = w_sum.try_inverse().ok_or(CalibrateError::Solver(
            SolverError::SingularNormalMatrix {
                condition_number: f64::INFINITY,
            },
        ))?;
        let x = w_inv * wx_sum;
        let r_v_from_l = Rotation3::new(Vector3::new(x[3], x[4], x[5])) * r0;
        let lever_arm_m = Vector3::new(x[0], x[1], x[2]);
        let (mut precision_rotvec, mut pos_rotvec) = (Matrix6::zeros(), Matrix6::zeros());
        for (st, w) in solved.iter().zip(&weights) {
            let a = w_inv * w;
            precision_rotvec += a * st.precision_rotvec * a.transpose();
            pos_rotvec += a * st.pos_rotvec * a.transpose();
        }
        let angles_rad = solver::angles_from_rotation(&r_v_from_l);
        let to_angles = |c: &Matrix6<f64>| {
            solver::rotvec_to_angles_covariance(&((c + c.transpose()) * 0.5), &angles_rad)
                .ok_or(CalibrateError::GimbalLock)
        };
        let precision = to_angles(&precision_rotvec)?;
        let pos_cov = to_angles(&pos_rotvec)?;

        let targets = self.target_report(&solved, &r_v_from_l, &lever_arm_m);
        let used: Vec<&TargetReport> = targets.iter().filter(|t| t.used).collect();
        let residual_rms_m = (used
            .iter()
            .filter_map(|t| t.residual_m)
            .map(|v| v.norm_squared())
            .sum::<f64>()
            / used.len().max(1) as f64)
            .sqrt();
        let (vtwv, dof) = solved.iter().fold((0.0, 0usize), |(a, d), st| {
            (
                a + st.fit.sigma0.powi(2) * st.fit.dof as f64,
                d + st.fit.dof,
            )
        });
        Ok(Calibration {
            r_v_from_l,
            lever_arm_m,
            angles_rad,
            precision_covariance: precision,
            pos_covariance: pos_cov,
            accuracy_covariance: precision + pos_cov,
            residual_rms_m,
            sigma0: (vtwv / dof.max(1) as f64).sqrt(),
            outliers: solved.iter().map(|st| st.fit.outliers.len()).sum(),
            stop_fits: solved.into_iter().map(|st| st.fit).collect(),
            stops: self.stops.clone(),
            targets,
            stop_scan_s: None,
            datum: None,
            joint_stops: Vec::new(),
            missed: Vec::new(),
            session_numbers: Vec::new(),
            inputs: Vec::new(),
            scanner_identity: Vec::new(),
            pos_identity: None,
        })
    }

    /// The surveyed targets.
    pub fn survey(&self) -> &[SurveyedTarget] {
        &self.survey
    }

    /// The matched pairs of a stop (extracted centre in l, surveyed target in v, with their
    /// covariances), in the order of its matches.
    pub fn pairs_of(&self, stop: &PreparedStop) -> Vec<PointPair> {
        let centre = self.config.extract.centre;
        stop.matches
            .iter()
            .map(|&(ti, si)| {
                let t = &stop.extraction.targets[ti];
                let sv = &self.survey[si];
                PointPair {
                    id: sv.id.clone(),
                    x_l: t.centre(centre),
                    x_v: stop.survey_v_m[si],
                    cov_l_m2: t.covariance_l_m2,
                    cov_v_m2: Matrix3::identity() * sv.sigma_m.powi(2),
                }
            })
            .collect()
    }

    /// Solves a calibration session: with one stop exactly [`Calibrator::solve`]; with several,
    /// the joint adjustment of every stop with the site's datum offset
    /// ([`super::joint::solve_joint`]): the mounting, its precision and accuracy (the POS's
    /// per-stop errors and the vertical datum prior included), the targets' residuals against
    /// `x_v = r_v_from_l x_l + lever_arm - r_v_from_n_k d` and the joint adjustment's outliers,
    /// the `[datum]` and `[[stops]]` tables.
    pub fn solve_session(
        &self,
        options: &onesite_core::solver::MultiStopOptions,
    ) -> Result<Calibration, CalibrateError> {
        let mut cal = self.solve()?;
        if self.stops.len() < 2 {
            return Ok(cal);
        }
        let joint = super::joint::solve_joint(self, options)?;
        let fit = &joint.fit;
        cal.r_v_from_l = fit.r_v_from_l;
        cal.lever_arm_m = fit.lever_arm_m;
        cal.angles_rad = fit.angles_rad;
        let angles = |c: Option<Matrix6<f64>>| c.ok_or(CalibrateError::GimbalLock);
        cal.precision_covariance = angles(joint.precision.angles)?;
        let accuracy = angles(joint.accuracy_covariance())?;
        cal.pos_covariance = accuracy - cal.precision_covariance;
        cal.accuracy_covariance = accuracy;
        cal.sigma0 = fit.sigma0;
        cal.outliers = fit.outliers.len();
        let d = joint.datum.offset_ned_m;
        for t in &mut cal.targets {
            let (Some(x_l), Some(x_v), Some(stop)) =
                (t.scanner_xyz_m, t.vehicle_xyz_m, self.stops.get(t.stop))
            else {
                continue;
            };
            // Without the stop's estimated POS errors (the targets' displacement from the
            // joint mounting and datum alone) unless the adjustment gives its own residual.
            let r_v_from_n = stop.solution.r_n_from_v.inverse();
            t.residual_m = Some(x_v - (fit.r_v_from_l * x_l + fit.lever_arm_m - r_v_from_n * d));
            let first = joint.stops.get(t.stop).map_or(0, |s| s.first_pair);
            if let Some(k) = self
                .survey
                .iter()
                .position(|s| s.id == t.id)
                .and_then(|si| stop.matches.iter().position(|&(_, i)| i == si))
            {
                if let Some(p) = fit.points.get(first + k) {
                    // The joint model's residual: the stop's POS errors e_k applied.
                    t.residual_m = Some(p.residual_m);
                }
                let used = fit.points.get(first + k).is_some_and(|p| p.used);
                if t.used && !used {
                    t.reason = fit
                        .outliers
                        .iter()
                        .find(|o| o.index == first + k)
                        .map(|o| o.reason())
                        .unwrap_or_else(|| "removed by the joint adjustment".into());
                }
                t.used = used;
                if used {
                    t.reason.clear();
                }
            }
        }
        let used: Vec<f64> = cal
            .targets
            .iter()
            .filter(|t| t.used)
            .filter_map(|t| t.residual_m.map(|v| v.norm_squared()))
            .collect();
        cal.residual_rms_m = (used.iter().sum::<f64>() / used.len().max(1) as f64).sqrt();
        cal.datum = Some(super::joint::DatumSection::of(&joint));
        cal.joint_stops = super::joint::StopRow::of(&joint, &self.stops);
        Ok(cal)
    }

    /// Adjusts one stop and propagates its POS errors.
    fn solve_one(
        &self,
        s: usize,
        stop: &PreparedStop,
        options: &SolverOptions,
    ) -> Result<StopFit, CalibrateError> {
        let pairs = self.pairs_of(stop);
        let fit = solver::solve(&pairs, options)
            .map_err(|source| CalibrateError::StopSolver { stop: s, source })?;
        let errors = stop.pos_errors();
        let x_v: Vec<Vector3<f64>> = pairs.iter().map(|p| p.x_v).collect();
        let c_pos: DMatrix<f64> = pos_error_covariance(&x_v, &errors);
        let propagated = propagate_xv_covariance(&fit, &pairs, &c_pos)?;
        Ok(StopFit {
            precision_rotvec: fit.covariance_rotvec_unscaled * fit.sigma0.powi(2),
            pos_rotvec: propagated.rotvec,
            fit,
        })
    }

    fn target_report(
        &self,
        solved: &[StopFit],
        r_v_from_l: &Rotation3<f64>,
        lever_arm_m: &Vector3<f64>,
    ) -> Vec<TargetReport> {
        let centre = self.config.extract.centre;
        let mut rows = Vec::new();
        for (s, (stop, st)) in self.stops.iter().zip(solved).enumerate() {
            let detected = |ti: usize, row: &mut TargetReport| {
                let t = &stop.extraction.targets[ti];
                row.scanner_xyz_m = Some(t.centre(centre));
                row.points = t.points;
                row.radius_m = t.radius_m;
                row.range_m = t.range_m;
                row.incidence_rad = t.incidence_rad;
                if let Some(n) = stop.fine.iter().find(|n| n.target_index == Some(ti)) {
                    row.fine_step_deg = Some(n.window.step_deg);
                    row.coarse_points = Some(n.window.coarse_points);
                }
            };
            for (si, sv) in self.survey.iter().enumerate() {
                let x_v = stop.survey_v_m[si];
                let mut row = TargetReport {
                    id: sv.id.clone(),
                    stop: s,
                    used: false,
                    reason: String::new(),
                    scanner_xyz_m: None,
                    vehicle_xyz_m: Some(x_v),
                    residual_m: None,
                    points: 0,
                    radius_m: 0.0,
                    range_m: 0.0,
                    incidence_rad: 0.0,
                    fine_step_deg: None,
                    coarse_points: None,
                };
                match stop.matches.iter().position(|&(_, i)| i == si) {
                    Some(k) => {
                        let ti = stop.matches[k].0;
                        detected(ti, &mut row);
                        let x_l = stop.extraction.targets[ti].centre(centre);
                        row.residual_m = Some(x_v - (r_v_from_l * x_l + lever_arm_m));
                        row.used = st.fit.points.get(k).is_some_and(|p| p.used);
                        if !row.used {
                            row.reason = st
                                .fit
                                .outliers
                                .iter()
                                .find(|o| o.index == k)
                                .map(|o| o.reason())
                                .unwrap_or_else(|| "removed by the adjustment".into());
                        }
                    }
                    None if !stop.fine.is_empty() => {
                        match stop.fine.iter().find(|n| n.window.target == sv.id) {
                            Some(n) => {
                                row.fine_step_deg = Some(n.window.step_deg);
                                row.coarse_points = Some(n.window.coarse_points);
                                row.reason = if n.target_index.is_some() {
                                    "its fine window's target matches no surveyed target".into()
                                } else {
                                    "found in the coarse panorama, but its fine window held no \
                                     target that passed the shape tests (occluded since?)"
                                        .into()
                                };
                            }
                            None => row.reason = "not found in the coarse panorama".into(),
                        }
                    }
                    None => {
                        row.reason = "not detected (occluded, or no cluster passed the shape \
                                      tests)"
                            .into()
                    }
                }
                rows.push(row);
            }
            for ti in 0..stop.extraction.targets.len() {
                if stop.matches.iter().any(|&(t, _)| t == ti) {
                    continue;
                }
                let mut row = TargetReport {
                    id: String::new(),
                    stop: s,
                    used: false,
                    reason: "extracted but matches no surveyed target".into(),
                    scanner_xyz_m: None,
                    vehicle_xyz_m: None,
                    residual_m: None,
                    points: 0,
                    radius_m: 0.0,
                    range_m: 0.0,
                    incidence_rad: 0.0,
                    fine_step_deg: None,
                    coarse_points: None,
                };
                detected(ti, &mut row);
                rows.push(row);
            }
        }
        rows
    }
}

/// The POS solution over a scene's time window (first to last echo), or why not.
pub(crate) fn solution_over_scene(
    stats: &SceneStats,
    pos: &PosRecords,
    limits: &StopLimits,
    stop: usize,
) -> Result<StopSolution, CalibrateError> {
    let (Some(start), Some(end)) = (stats.first_time, stats.last_time) else {
        return Err(CalibrateError::EmptyScene { stop });
    };
    solve_stop(pos, (start, end), limits).map_err(|source| CalibrateError::Stop { stop, source })
}

/// Refuses a scene whose buffer dropped echoes above the threshold.
fn check_not_overflowed(stats: &SceneStats, stop: usize) -> Result<(), CalibrateError> {
    if stats.overflowed() {
        return Err(CalibrateError::SceneOverflow {
            stop,
            dropped: stats.echoes_over_cap,
            cap: stats.echoes_kept,
        });
    }
    Ok(())
}

/// The POS reference point in ECEF (m), `r_v_from_e` at the stop, and every surveyed target
/// in the stop's vehicle frame (m), subtracted first in f64, then rotated (conventions.md).
pub(crate) fn survey_in_vehicle(
    solution: &StopSolution,
    survey: &[SurveyedTarget],
) -> (Vector3<f64>, Matrix3<f64>, Vec<Vector3<f64>>) {
    let p_e_m = Geodetic::new(solution.lat_rad, solution.lon_rad, solution.alt_m)
        .to_ecef()
        .0;
    let r_v_from_e =
        solution.r_n_from_v.matrix().transpose() * r_n_from_e(solution.lat_rad, solution.lon_rad);
    let survey_v = survey
        .iter()
        .map(|t| r_v_from_e * (t.x_e_m - p_e_m))
        .collect();
    (p_e_m, r_v_from_e, survey_v)
}

/// One stop's adjustment with its covariances in `[lever arm; rotation vector]`.
struct StopFit {
    fit: Fit,
    precision_rotvec: Matrix6<f64>,
    pos_rotvec: Matrix6<f64>,
}

/// Calibrates from one stop: the scene and the POS records of the session.
pub fn calibrate_stop(
    scene: &Scene,
    pos: &PosRecords,
    survey: Vec<SurveyedTarget>,
    config: CalibrationConfig,
) -> Result<Calibration, CalibrateError> {
    let mut c = Calibrator::new(config, survey);
    c.add_stop(scene, pos)?;
    c.solve()
}

#[cfg(test)]
mod naming_tests {
    use super::*;

    fn stop_errors(stop: usize) -> Vec<CalibrateError> {
        let solver = SolverError::TooFewPoints {
            found: 2,
            required: 3,
        };
        vec![
            CalibrateError::Stop {
                stop,
                source: StopError::TimeNotSynchronised { status: 1 },
            },
            CalibrateError::EmptyScene { stop },
            CalibrateError::SceneOverflow {
                stop,
                dropped: 7,
                cap: 100,
            },
            CalibrateError::TooFewMatches {
                stop,
                matched: 2,
                min: 3,
            },
            CalibrateError::StopSolver {
                stop,
                source: solver,
            },
        ]
    }

    /// Every error about a stop starts with "stop {index}: ", which `naming_stops` replaces
    /// with the session's number; the others, and an index with no number, keep their text.
    #[test]
    fn errors_about_a_stop_name_it_by_the_sessions_number() {
        for e in stop_errors(1) {
            let text = e.to_string();
            assert!(text.starts_with("stop 1: "), "{text}");
            let named = e.naming_stops(&[41, 42]);
            assert_eq!(named, format!("stop 42: {}", &text["stop 1: ".len()..]));
            assert_eq!(e.naming_stops(&[41]), text, "no number for index 1");
        }
        assert_eq!(
            CalibrateError::NoStops.naming_stops(&[3]),
            "no stop to calibrate from"
        );
        assert_eq!(CalibrateError::GimbalLock.stop_index(), None);
    }
}
