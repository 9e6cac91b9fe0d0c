//! The joint adjustment of several stops at one site: the mounting (lever arm, boresight) and
//! the site's datum offset `d` between the POS's GNSS datum and the survey's, estimated
//! together from the pairs of all stops.
//!
//! # Model
//!
//! The POS position of stop `k` is the truth plus `d` (north, east, down, frame n of the site,
//! m). The survey is moved into the vehicle frame with that position, so the vehicle-frame
//! point is `x_v = r_v_from_n_k (x_n - p_n - d) = x_v,true - r_v_from_n_k d`, and the model of
//! each pair of stop `k` is
//!
//! `x_v = r_v_from_l x_l + lever_arm - r_v_from_n_k d`,
//!
//! `r_v_from_n_k` the POS attitude at stop `k` (the stops' own level frames differ from the
//! site's by well under 1e-5 rad within a site: neglected).
//!
//! # What is estimated
//!
//! `d`'s horizontal part `(north, east)` maps into frame v through the heading, so stops at
//! different headings separate it from the lever arm. It is estimated (parameters 7 and 8 of
//! the adjustment; at most 8 stops) only when the stops' largest pairwise heading difference reaches
//! [`DatumOptions::min_heading_spread_deg`], the condition number of the scaled 8x8 normal
//! matrix stays within [`DatumOptions::max_condition`] and its accuracy sigma within
//! [`DatumOptions::max_sigma_m`]; otherwise the result is exactly [`super::solve`] over all
//! pairs, and [`DatumEstimate::not_estimated`] says why.
//!
//! `d`'s vertical part maps into frame v as the lever arm's z at every heading: never
//! separable. It is a prior ([`DatumOptions::vertical_prior_sigma_m`]) propagated like a POS
//! position error common to all stops, so it lands in the accuracy of the lever arm's z.
//!
//! The POS's own errors are random per stop, common to the targets of a stop and independent
//! between stops. With the datum estimated they are parameters of the adjustment, six per
//! stop (position north/east/down, roll, pitch, heading, entering through
//! [`super::pos_error_jacobian`]) with the POS's reported sigmas as zero-mean priors: the
//! generalised least squares with the POS errors correlated within a stop, which lets each
//! stop's own errors stay in that stop (propagating them into an adjustment that ignores them
//! costs the boresight several times its error: a per-stop vertical error tilts the joint
//! solution). The covariance `Q = (N_targets + P)^-1` splits exactly into the targets' part
//! `Q N_targets Q` (scaled by `sigma0^2`: the precision) and the POS errors' part `Q P Q`.
//! Without the datum (one stop, not separable) the adjustment is [`super::solve`] and the POS
//! errors are propagated as [`super::propagate_xv_covariance`] does, over
//! [`super::block_diagonal`] of each stop's [`super::pos_error_covariance`]. Data snooping
//! runs over all pairs, the residuals tested against their covariance in that adjustment.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix6, Rotation3, SMatrix, SVector, Vector3, Vector6};

use super::angles::wrap_pi;
use super::covariance::{
    block_diagonal, pos_error_covariance, pos_error_jacobian, propagate, propagate_xv_covariance,
    rotvec_to_angles_covariance, PosStopErrors, PropagatedCovariance,
};
use super::error::SolverError;
use super::gauss_newton::{condition_number, point_jacobian, Observation, MOUNTING};
use super::geometry_checks::{rms_radius, scaled_normal};
use super::types::{Fit, PointPair, SolverOptions};

/// Parameters of the joint adjustment: `[lever arm (m); phi (rad); d_north, d_east (m)]`.
pub const JOINT: usize = MOUNTING + 2;

/// The pairs of one stop and the POS solution they were moved into frame v with.
#[derive(Debug, Clone, PartialEq)]
pub struct StopPairs {
    /// The stop's corresponding pairs (matched per stop).
    pub pairs: Vec<PointPair>,
    /// The stop's POS attitude (it gives `r_v_from_n_k`) and its reported errors.
    pub pos: PosStopErrors,
}

impl StopPairs {
    /// `r_v_from_n` of this stop: the transpose of `Rz(heading) Ry(pitch) Rx(roll)`.
    pub fn r_v_from_n(&self) -> Matrix3<f64> {
        Rotation3::from_euler_angles(self.pos.roll_rad, self.pos.pitch_rad, self.pos.heading_rad)
            .matrix()
            .transpose()
    }
}

/// When and how the datum offset is estimated; `Default` gives the documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatumOptions {
    /// Estimate the horizontal offset at all. Default true.
    pub estimate_horizontal: bool,
    /// Least largest pairwise heading difference of the stops, deg. Default 60.
    pub min_heading_spread_deg: f64,
    /// Largest condition number of the 8x8 information matrix of `[lever arm; phi; d_north,
    /// d_east]` (marginal over the POS errors) with the rotations scaled to metres by the RMS
    /// radius of the points. Default 1e4.
    pub max_condition: f64,
    /// Largest accuracy standard deviation of the horizontal offset (its covariance's largest
    /// axis), m. Default 0.05.
    pub max_sigma_m: f64,
    /// Prior standard deviation of the vertical offset, m (enters the lever arm's z).
    /// Default 0.02.
    pub vertical_prior_sigma_m: f64,
}

impl Default for DatumOptions {
    fn default() -> Self {
        Self {
            estimate_horizontal: true,
            min_heading_spread_deg: 60.0,
            max_condition: 1e4,
            max_sigma_m: 0.05,
            vertical_prior_sigma_m: 0.02,
        }
    }
}

/// Options of [`solve_stops`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MultiStopOptions {
    /// The adjustment's options (snooping, iteration limit, warnings).
    pub solver: SolverOptions,
    /// The datum offset's.
    pub datum: DatumOptions,
}

/// Why the horizontal datum offset was not estimated.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DatumNotEstimated {
    /// Switched off by the options.
    #[error("the horizontal datum offset is not estimated: switched off in the options")]
    Disabled,
    /// One stop (with pairs) only.
    #[error(
        "the horizontal datum offset is not estimated: {stops} stop with targets, at least 2 at \
         different headings are needed"
    )]
    TooFewStops {
        /// Stops with at least one pair.
        stops: usize,
    },
    /// The headings are too close together.
    #[error(
        "the horizontal datum offset is not separable from the lever arm: the stops' headings \
         differ by at most {spread_deg:.1} deg, at least {min_deg:.1} deg are needed"
    )]
    HeadingSpread {
        /// Largest pairwise heading difference, deg.
        spread_deg: f64,
        /// The configured minimum, deg.
        min_deg: f64,
    },
    /// The joint normal matrix is ill-conditioned (or singular).
    #[error(
        "the horizontal datum offset is not separable from the lever arm: the joint normal \
         matrix's condition number is {condition_number:.3e}, at most {max:.1e} is allowed"
    )]
    IllConditioned {
        /// Condition number of the scaled 8x8 normal matrix (infinite when singular).
        condition_number: f64,
        /// The configured maximum.
        max: f64,
    },
    /// The estimate would be too uncertain.
    #[error(
        "the horizontal datum offset is not estimated: its standard deviation would be \
         {sigma_m:.4} m, at most {max_m:.4} m is allowed"
    )]
    TooUncertain {
        /// Largest axis of its accuracy covariance, m.
        sigma_m: f64,
        /// The configured maximum, m.
        max_m: f64,
    },
}

/// The site's datum offset (POS position minus truth), frame n of the site.
#[derive(Debug, Clone, PartialEq)]
pub struct DatumEstimate {
    /// `None` when the horizontal offset was estimated; otherwise why not.
    pub not_estimated: Option<DatumNotEstimated>,
    /// `(north, east, down)`, m: the horizontal estimate (zero when not estimated) and 0 down
    /// (never estimated: the prior's mean).
    pub offset_ned_m: Vector3<f64>,
    /// Precision covariance (from the residuals, scaled by `sigma0^2`), m^2; zero when not
    /// estimated and in the down row and column.
    pub precision_covariance_m2: Matrix3<f64>,
    /// Accuracy covariance (precision + the POS errors + the vertical prior), m^2; when not
    /// estimated only the down variance (the prior) is set.
    pub accuracy_covariance_m2: Matrix3<f64>,
    /// Largest pairwise heading difference of the stops with pairs, deg.
    pub heading_spread_deg: f64,
    /// Condition number of the scaled 8x8 information matrix (NaN when not formed).
    pub condition_number: f64,
}

impl DatumEstimate {
    /// Whether the horizontal offset was estimated.
    pub fn estimated(&self) -> bool {
        self.not_estimated.is_none()
    }

    /// Accuracy standard deviations `(north, east, down)`, m.
    pub fn accuracy_sigmas_m(&self) -> Vector3<f64> {
        self.accuracy_covariance_m2
            .diagonal()
            .map(|v| v.max(0.0).sqrt())
    }
}

/// One stop's share of the joint adjustment.
#[derive(Debug, Clone, PartialEq)]
pub struct StopSummary {
    /// Index of the stop in the input.
    pub stop: usize,
    /// Index of its first pair in the concatenation ([`concatenate`]).
    pub first_pair: usize,
    /// Its pairs.
    pub targets: usize,
    /// Its pairs kept by data snooping.
    pub targets_used: usize,
    /// RMS of the 3D residuals of its used pairs against the joint solution, m (0 if none).
    pub residual_rms_m: f64,
    /// Its POS heading, deg.
    pub heading_deg: f64,
}

/// The joint solution.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStopFit {
    /// The mounting over the concatenated pairs ([`concatenate`]; indices address it): with the
    /// datum estimated, the joint adjustment's (its covariances cover the targets and the POS
    /// errors together, marginal over the datum and the POS errors; `dof` is `3 n - 8`; the
    /// residuals are `x_v - (r_v_from_l x_l + lever_arm - r_v_from_n_k d + J_k e_k)` with
    /// `e_k` stop k's estimated POS errors); otherwise exactly [`super::solve`] over the
    /// concatenation. Use [`MultiStopFit::accuracy_covariance`] and `precision` for the
    /// uncertainties.
    pub fit: Fit,
    /// Precision of the mounting: the targets' errors alone, scaled by `sigma0^2`.
    pub precision: PropagatedCovariance,
    /// The POS's per-stop reported errors' share of the mounting's covariance.
    pub pos_covariance: PropagatedCovariance,
    /// The vertical datum prior propagated into the mounting.
    pub datum_prior_covariance: PropagatedCovariance,
    /// The datum offset.
    pub datum: DatumEstimate,
    /// Per stop, in input order.
    pub stops: Vec<StopSummary>,
}

impl MultiStopFit {
    /// Accuracy covariance of `[lever arm (m); angles (rad)]`: precision + POS + datum prior
    /// (`None` at exact gimbal lock).
    pub fn accuracy_covariance(&self) -> Option<Matrix6<f64>> {
        Some(
            self.precision.angles?
                + self.pos_covariance.angles?
                + self.datum_prior_covariance.angles?,
        )
    }

    /// The same in `[lever arm (m); rotation vector (rad)]`: always defined.
    pub fn accuracy_covariance_rotvec(&self) -> Matrix6<f64> {
        self.precision.rotvec + self.pos_covariance.rotvec + self.datum_prior_covariance.rotvec
    }

    /// Accuracy standard deviations `[lever arm (m); angles (rad)]` (NaN angles at gimbal lock).
    pub fn accuracy_sigmas(&self) -> Vector6<f64> {
        match self.accuracy_covariance() {
            Some(c) => c.diagonal().map(|v| v.max(0.0).sqrt()),
            None => {
                let d = self.accuracy_covariance_rotvec().diagonal();
                Vector6::new(d[0], d[1], d[2], f64::NAN, f64::NAN, f64::NAN)
                    .map(|v| v.max(0.0).sqrt())
            }
        }
    }
}

/// All stops' pairs in one list, stop after stop (the input of [`super::solve`] and the index
/// space of [`MultiStopFit::fit`]).
pub fn concatenate(stops: &[StopPairs]) -> Vec<PointPair> {
    stops.iter().flat_map(|s| s.pairs.iter().cloned()).collect()
}

/// Covariance of the concatenated `x_v` points ([`concatenate`], 3 rows each, frame v of each
/// stop, m^2) from the POS errors: each stop's [`pos_error_covariance`], independent between
/// stops ([`block_diagonal`]).
pub fn stops_pos_covariance(stops: &[StopPairs]) -> DMatrix<f64> {
    let blocks: Vec<DMatrix<f64>> = stops
        .iter()
        .map(|s| {
            let x_v: Vec<Vector3<f64>> = s.pairs.iter().map(|p| p.x_v).collect();
            pos_error_covariance(&x_v, &s.pos)
        })
        .collect();
    block_diagonal(&blocks)
}

/// Largest pairwise difference of `headings_rad`, wrapped to 0..180 deg.
pub fn heading_spread_deg(headings_rad: &[f64]) -> f64 {
    let mut spread: f64 = 0.0;
    for (i, a) in headings_rad.iter().enumerate() {
        for b in &headings_rad[i + 1..] {
            spread = spread.max(wrap_pi(a - b).abs().to_degrees());
        }
    }
    spread
}

/// `d(model)/d[lever arm; phi; d_north, d_east]` of one pair (3x8) at `r_v_from_l`: the
/// mounting's [`point_jacobian`] and `-r_v_from_n`'s north and east columns.
pub fn joint_point_jacobian(
    r_v_from_l: &Rotation3<f64>,
    x_l: &Vector3<f64>,
    r_v_from_n: &Matrix3<f64>,
) -> SMatrix<f64, 3, JOINT> {
    let mut a = datum_part(r_v_from_n);
    a.fixed_view_mut::<3, 6>(0, 0)
        .copy_from(&point_jacobian(r_v_from_l, x_l));
    a
}

/// The linear (datum) part of the model of a pair: zero but for `-r_v_from_n`'s first two
/// columns in columns 6 and 7.
fn datum_part(r_v_from_n: &Matrix3<f64>) -> SMatrix<f64, 3, JOINT> {
    let mut a = SMatrix::<f64, 3, JOINT>::zeros();
    a.fixed_view_mut::<3, 2>(0, MOUNTING)
        .copy_from(&(-r_v_from_n.fixed_view::<3, 2>(0, 0)));
    a
}

/// Adjusts the mounting and the site's datum offset jointly over `stops` (see the module doc).
/// With one stop, or the horizontal offset not separable, the fit is exactly
/// [`super::solve`] over [`concatenate`]`(stops)`.
pub fn solve_stops(
    stops: &[StopPairs],
    options: &MultiStopOptions,
) -> Result<MultiStopFit, SolverError> {
    check_datum_options(&options.datum)?;
    let pairs = concatenate(stops);
    let stop_of: Vec<usize> = stops
        .iter()
        .enumerate()
        .flat_map(|(k, s)| std::iter::repeat_n(k, s.pairs.len()))
        .collect();
    let r_v_from_n: Vec<Matrix3<f64>> = stops.iter().map(StopPairs::r_v_from_n).collect();
    let headings: Vec<f64> = stops
        .iter()
        .filter(|s| !s.pairs.is_empty())
        .map(|s| s.pos.heading_rad)
        .collect();
    let spread = heading_spread_deg(&headings);
    let d = &options.datum;

    // The random per-stop POS errors and the common vertical datum prior, as covariances of
    // the concatenated x_v points (3 rows each).
    let c_pos = stops_pos_covariance(stops);
    let g = DMatrix::from_fn(3 * pairs.len(), 1, |row, _| {
        -r_v_from_n[stop_of[row / 3]][(row % 3, 2)] * d.vertical_prior_sigma_m
    });
    let c_prior = &g * g.transpose();

    let mut reason = if !d.estimate_horizontal {
        Some(DatumNotEstimated::Disabled)
    } else if headings.len() < 2 {
        Some(DatumNotEstimated::TooFewStops {
            stops: headings.len(),
        })
    } else if spread < d.min_heading_spread_deg {
        Some(DatumNotEstimated::HeadingSpread {
            spread_deg: spread,
            min_deg: d.min_heading_spread_deg,
        })
    } else {
        None
    };
    let mut condition = f64::NAN;
    if reason.is_none() {
        let input = JointInput {
            stops,
            pairs: &pairs,
            stop_of: &stop_of,
            r_v_from_n: &r_v_from_n,
            c_prior: &c_prior,
            spread,
        };
        let outcome = match stops.len() {
            2 => joint::<20>(&input, options),
            3 => joint::<26>(&input, options),
            4 => joint::<32>(&input, options),
            5 => joint::<38>(&input, options),
            6 => joint::<44>(&input, options),
            7 => joint::<50>(&input, options),
            _ => joint::<56>(&input, options),
        }?;
        match outcome {
            Ok(fit) => return Ok(fit),
            Err((why, cond)) => {
                reason = Some(why);
                condition = cond;
            }
        }
    }

    // Not separable: the plain adjustment over all pairs.
    let fit = super::solve(&pairs, &options.solver)?;
    let pos_covariance = propagate_xv_covariance(&fit, &pairs, &c_pos)?;
    let datum_prior_covariance = propagate_xv_covariance(&fit, &pairs, &c_prior)?;
    let mut accuracy_ned = Matrix3::zeros();
    accuracy_ned[(2, 2)] = d.vertical_prior_sigma_m.powi(2);
    Ok(MultiStopFit {
        precision: PropagatedCovariance {
            rotvec: fit.covariance_rotvec_unscaled * fit.sigma0.powi(2),
            angles: fit.covariance,
        },
        pos_covariance,
        datum_prior_covariance,
        stops: summaries(stops, &fit),
        datum: DatumEstimate {
            not_estimated: reason,
            offset_ned_m: Vector3::zeros(),
            precision_covariance_m2: Matrix3::zeros(),
            accuracy_covariance_m2: accuracy_ned,
            heading_spread_deg: spread,
            condition_number: condition,
        },
        fit,
    })
}

/// What the joint adjustment works on.
struct JointInput<'a> {
    stops: &'a [StopPairs],
    pairs: &'a [PointPair],
    stop_of: &'a [usize],
    r_v_from_n: &'a [Matrix3<f64>],
    c_prior: &'a DMatrix<f64>,
    spread: f64,
}

/// The joint adjustment with `P = 8 + 6 N` parameters: the mounting, the horizontal datum and
/// per stop its six POS errors (position north/east/down, roll, pitch, heading) with their
/// reported sigmas as zero-mean priors, the generalised least squares with the POS errors
/// correlated within a stop and independent between stops. `Ok(Err(..))` when the datum
/// turns out not separable (with the condition number, NaN if not formed).
#[allow(
    clippy::type_complexity,
    reason = "an outcome and a refusal, each with its numbers"
)]
fn joint<const P: usize>(
    input: &JointInput<'_>,
    options: &MultiStopOptions,
) -> Result<Result<MultiStopFit, (DatumNotEstimated, f64)>, SolverError> {
    let d = &options.datum;
    let stops = input.stops;
    if JOINT + 6 * stops.len() > P {
        return Err(SolverError::InvalidOption {
            name: "stops",
            value: stops.len() as f64,
            range: "at most 8 stops in one adjustment",
        });
    }
    let sigmas = |k: usize| -> [f64; 6] {
        let pos = &stops[k].pos;
        [
            pos.sigma_position_ned_m.x,
            pos.sigma_position_ned_m.y,
            pos.sigma_position_ned_m.z,
            pos.sigma_attitude_rad.x,
            pos.sigma_attitude_rad.y,
            pos.sigma_attitude_rad.z,
        ]
    };
    // A component reported with no error is pinned at zero (no column, unit prior).
    let mut prior = SVector::<f64, P>::zeros();
    for k in 0..stops.len() {
        for (c, sg) in sigmas(k).iter().enumerate() {
            prior[JOINT + 6 * k + c] = if *sg > 0.0 { 1.0 / (sg * sg) } else { 1.0 };
        }
    }
    for j in JOINT + 6 * stops.len()..P {
        prior[j] = 1.0;
    }
    let linear = |i: usize| {
        let k = input.stop_of[i];
        let pair = &input.pairs[i];
        let mut a = SMatrix::<f64, 3, P>::zeros();
        a.fixed_view_mut::<3, 2>(0, MOUNTING)
            .copy_from(&(-input.r_v_from_n[k].fixed_view::<3, 2>(0, 0)));
        let j = pos_error_jacobian(&pair.x_v, &stops[k].pos);
        for (c, sg) in sigmas(k).iter().enumerate() {
            if *sg > 0.0 {
                a.set_column(JOINT + 6 * k + c, &j.column(c));
            }
        }
        a
    };
    let (fit, adj) = match super::solve_with::<P>(input.pairs, &linear, &prior, &options.solver) {
        Err(SolverError::SingularNormalMatrix { condition_number }) => {
            return Ok(Err((
                DatumNotEstimated::IllConditioned {
                    condition_number,
                    max: d.max_condition,
                },
                condition_number,
            )))
        }
        Err(e) => return Err(e),
        Ok(v) => v,
    };
    let used: Vec<Observation<'_, P>> = fit
        .used_indices
        .iter()
        .map(|&i| Observation {
            index: i,
            pair: &input.pairs[i],
            linear: linear(i),
        })
        .collect();
    // Q = (N_pts + Pr)^-1 = Q N_pts Q + Q Pr Q: the targets' part (scaled by sigma0^2: the
    // precision) and the POS errors' part.
    let q = &adj.q_xx;
    let n_pts = adj.normal - SMatrix::<f64, P, P>::from_diagonal(&adj.prior);
    let precision = sym(q * n_pts * q) * fit.sigma0.powi(2);
    let pos = sym(q * SMatrix::<f64, P, P>::from_diagonal(&adj.prior) * q);
    let prior_cov = sym(propagate(q, &fit.r_v_from_l, &used, input.c_prior));
    let x_v: Vec<Vector3<f64>> = used.iter().map(|o| o.pair.x_v).collect();
    let q8: SMatrix<f64, JOINT, JOINT> = q.fixed_view::<JOINT, JOINT>(0, 0).into_owned();
    let condition = q8.try_inverse().map_or(f64::INFINITY, |info| {
        scaled_condition(&sym(info), rms_radius(&x_v))
    });
    let dd = |m: &SMatrix<f64, P, P>| -> Matrix2<f64> {
        m.fixed_view::<2, 2>(MOUNTING, MOUNTING).into_owned()
    };
    let accuracy_h = dd(&precision) + dd(&pos) + dd(&prior_cov);
    let sigma_m = accuracy_h.symmetric_eigenvalues().max().max(0.0).sqrt();
    if condition.is_nan() || condition > d.max_condition {
        let why = DatumNotEstimated::IllConditioned {
            condition_number: condition,
            max: d.max_condition,
        };
        return Ok(Err((why, condition)));
    }
    if sigma_m.is_nan() || sigma_m > d.max_sigma_m {
        let why = DatumNotEstimated::TooUncertain {
            sigma_m,
            max_m: d.max_sigma_m,
        };
        return Ok(Err((why, condition)));
    }
    let mut offset = Vector3::zeros();
    offset
        .fixed_rows_mut::<2>(0)
        .copy_from(&adj.extra.fixed_rows::<2>(MOUNTING));
    let mut precision_ned = Matrix3::zeros();
    precision_ned
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&dd(&precision));
    let mut accuracy_ned = Matrix3::zeros();
    accuracy_ned
        .fixed_view_mut::<2, 2>(0, 0)
        .copy_from(&accuracy_h);
    accuracy_ned[(2, 2)] = d.vertical_prior_sigma_m.powi(2);
    let mounting = |m: &SMatrix<f64, P, P>| {
        mounting_covariance(&m.fixed_view::<6, 6>(0, 0).into_owned(), &fit)
    };
    Ok(Ok(MultiStopFit {
        precision: mounting(&precision),
        pos_covariance: mounting(&pos),
        datum_prior_covariance: mounting(&prior_cov),
        stops: summaries(stops, &fit),
        datum: DatumEstimate {
            not_estimated: None,
            offset_ned_m: offset,
            precision_covariance_m2: precision_ned,
            accuracy_covariance_m2: accuracy_ned,
            heading_spread_deg: input.spread,
            condition_number: condition,
        },
        fit,
    }))
}

fn check_datum_options(d: &DatumOptions) -> Result<(), SolverError> {
    let checks = [
        ("min_heading_spread_deg", d.min_heading_spread_deg),
        ("max_condition", d.max_condition),
        ("max_sigma_m", d.max_sigma_m),
        ("vertical_prior_sigma_m", d.vertical_prior_sigma_m),
    ];
    for (name, value) in checks {
        if value.is_nan() || value < 0.0 {
            return Err(SolverError::InvalidOption {
                name,
                value,
                range: ">= 0",
            });
        }
    }
    Ok(())
}

fn sym<const P: usize>(m: SMatrix<f64, P, P>) -> SMatrix<f64, P, P> {
    (m + m.transpose()) * 0.5
}

/// Condition number of an 8x8 information matrix of `[lever arm; phi; d_north, d_east]`
/// (with the POS errors, the inverse of their marginal covariance) with the rotations scaled
/// to metres at `length_m` (as the weak-parameter warning scales the 6x6 one).
fn scaled_condition(normal: &SMatrix<f64, JOINT, JOINT>, length_m: f64) -> f64 {
    condition_number(&scaled_normal(normal, length_m))
}

fn mounting_covariance(rotvec: &Matrix6<f64>, fit: &Fit) -> PropagatedCovariance {
    PropagatedCovariance {
        angles: rotvec_to_angles_covariance(rotvec, &fit.angles_rad),
        rotvec: *rotvec,
    }
}

fn summaries(stops: &[StopPairs], fit: &Fit) -> Vec<StopSummary> {
    let mut first = 0;
    stops
        .iter()
        .enumerate()
        .map(|(stop, s)| {
            let points = &fit.points[first..first + s.pairs.len()];
            let used: Vec<f64> = points
                .iter()
                .filter(|p| p.used)
                .map(|p| p.residual_m.norm_squared())
                .collect();
            let summary = StopSummary {
                stop,
                first_pair: first,
                targets: s.pairs.len(),
                targets_used: used.len(),
                residual_rms_m: if used.is_empty() {
                    0.0
                } else {
                    (used.iter().sum::<f64>() / used.len() as f64).sqrt()
                },
                heading_deg: s.pos.heading_rad.to_degrees(),
            };
            first += s.pairs.len();
            summary
        })
        .collect()
}
