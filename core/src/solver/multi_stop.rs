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
//! the adjustment) only when the stops' largest pairwise heading difference reaches
//! [`DatumOptions::min_heading_spread_deg`], the condition number of the scaled 8x8 normal
//! matrix stays within [`DatumOptions::max_condition`] and its accuracy sigma within
//! [`DatumOptions::max_sigma_m`]; otherwise the result is exactly [`super::solve`] over all
//! pairs, and [`DatumEstimate::not_estimated`] says why.
//!
//! `d`'s vertical part maps into frame v as the lever arm's z at every heading: never
//! separable. It is a prior ([`DatumOptions::vertical_prior_sigma_m`]) propagated like a POS
//! position error common to all stops, so it lands in the accuracy of the lever arm's z.
//!
//! The POS's own errors are random per stop, correlated over the targets of a stop
//! ([`super::pos_error_covariance`], [`super::block_diagonal`]) and propagated into the
//! parameters as [`super::propagate_xv_covariance`] does. Data snooping runs over all pairs.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix6, Rotation3, SMatrix, Vector3, Vector6};

use super::angles::wrap_pi;
use super::covariance::{
    block_diagonal, pos_error_covariance, pos_error_jacobian, propagate, propagate_xv_covariance,
    rotvec_to_angles_covariance, PosStopErrors, PropagatedCovariance,
};
use super::error::SolverError;
use super::gauss_newton::{condition_number, point_jacobian, Adjustment, Observation, MOUNTING};
use super::geometry_checks::rms_radius;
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
    /// Largest condition number of the 8x8 normal matrix with the rotations scaled to metres
    /// by the RMS radius of the points. Default 1e4.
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
    /// Condition number of the scaled 8x8 normal matrix (NaN when not formed).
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
    /// datum estimated its covariances are marginal over the datum, its `dof` is `3 n - 8` and
    /// its residuals are `x_v - (r_v_from_l x_l + lever_arm - r_v_from_n_k d)`; otherwise it
    /// is exactly [`super::solve`] over the concatenation.
    pub fit: Fit,
    /// The POS's per-stop reported errors propagated into the mounting.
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
            self.fit.covariance?
                + self.pos_covariance.angles?
                + self.datum_prior_covariance.angles?,
        )
    }

    /// The same in `[lever arm (m); rotation vector (rad)]`: always defined.
    pub fn accuracy_covariance_rotvec(&self) -> Matrix6<f64> {
        self.fit.covariance_rotvec_unscaled * self.fit.sigma0.powi(2)
            + self.pos_covariance.rotvec
            + self.datum_prior_covariance.rotvec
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
    let blocks: Vec<DMatrix<f64>> = stops
        .iter()
        .map(|s| {
            let x_v: Vec<Vector3<f64>> = s.pairs.iter().map(|p| p.x_v).collect();
            pos_error_covariance(&x_v, &s.pos)
        })
        .collect();
    let c_pos = block_diagonal(&blocks);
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
        let linear = |i: usize| datum_part(&r_v_from_n[stop_of[i]]);
        let sources = error_sources(stops, &pairs, &stop_of, &r_v_from_n, d);
        let extra =
            |adj: &Adjustment<JOINT>, active: &[usize]| residual_extra(adj, active, &sources);
        match super::solve_with::<JOINT>(&pairs, &linear, Some(&extra), &options.solver) {
            Err(SolverError::SingularNormalMatrix { condition_number }) => {
                reason = Some(DatumNotEstimated::IllConditioned {
                    condition_number,
                    max: d.max_condition,
                })
            }
            Err(e) => return Err(e),
            Ok((fit, adj)) => {
                let used: Vec<Observation<'_, JOINT>> = fit
                    .used_indices
                    .iter()
                    .map(|&i| Observation {
                        index: i,
                        pair: &pairs[i],
                        linear: linear(i),
                    })
                    .collect();
                let x_v: Vec<Vector3<f64>> = used.iter().map(|o| o.pair.x_v).collect();
                condition = scaled_condition(&adj.normal, rms_radius(&x_v));
                let r = &fit.r_v_from_l;
                let pos = sym(propagate(&adj.q_xx, r, &used, &c_pos));
                let prior = sym(propagate(&adj.q_xx, r, &used, &c_prior));
                let precision = adj.q_xx * fit.sigma0.powi(2);
                let dd = |m: &SMatrix<f64, JOINT, JOINT>| -> Matrix2<f64> {
                    m.fixed_view::<2, 2>(MOUNTING, MOUNTING).into_owned()
                };
                let accuracy_h = dd(&precision) + dd(&pos) + dd(&prior);
                let sigma_m = accuracy_h.symmetric_eigenvalues().max().max(0.0).sqrt();
                if condition.is_nan() || condition > d.max_condition {
                    reason = Some(DatumNotEstimated::IllConditioned {
                        condition_number: condition,
                        max: d.max_condition,
                    });
                } else if sigma_m.is_nan() || sigma_m > d.max_sigma_m {
                    reason = Some(DatumNotEstimated::TooUncertain {
                        sigma_m,
                        max_m: d.max_sigma_m,
                    });
                } else {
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
                    let datum = DatumEstimate {
                        not_estimated: None,
                        offset_ned_m: offset,
                        precision_covariance_m2: precision_ned,
                        accuracy_covariance_m2: accuracy_ned,
                        heading_spread_deg: spread,
                        condition_number: condition,
                    };
                    let mounting = |m: &SMatrix<f64, JOINT, JOINT>| {
                        mounting_covariance(&m.fixed_view::<6, 6>(0, 0).into_owned(), &fit)
                    };
                    return Ok(MultiStopFit {
                        pos_covariance: mounting(&pos),
                        datum_prior_covariance: mounting(&prior),
                        stops: summaries(stops, &fit),
                        datum,
                        fit,
                    });
                }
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

/// Per input pair, how the error sources outside the weights move its `x_v` (3 x E, m per
/// unit standard deviation): the six POS errors of each stop (position north/east/down,
/// roll, pitch, heading; [`pos_error_jacobian`] scaled by the reported sigmas) and the
/// vertical datum prior (last column).
fn error_sources(
    stops: &[StopPairs],
    pairs: &[PointPair],
    stop_of: &[usize],
    r_v_from_n: &[Matrix3<f64>],
    d: &DatumOptions,
) -> Vec<DMatrix<f64>> {
    let e = 6 * stops.len() + 1;
    pairs
        .iter()
        .zip(stop_of)
        .map(|(pair, &k)| {
            let pos = &stops[k].pos;
            let j = pos_error_jacobian(&pair.x_v, pos);
            let sigma = [
                pos.sigma_position_ned_m.x,
                pos.sigma_position_ned_m.y,
                pos.sigma_position_ned_m.z,
                pos.sigma_attitude_rad.x,
                pos.sigma_attitude_rad.y,
                pos.sigma_attitude_rad.z,
            ];
            let mut s = DMatrix::zeros(3, e);
            for (c, sg) in sigma.iter().enumerate() {
                s.set_column(6 * k + c, &(j.column(c) * *sg));
            }
            s.set_column(
                e - 1,
                &(-r_v_from_n[k].column(2) * d.vertical_prior_sigma_m),
            );
            s
        })
        .collect()
}

/// The residual covariance of each used point from the error `sources` (input order):
/// the residual moves by `(S_i - A_i K) e`, `K = Q_xx sum_j A_j^T W_j S_j`, `e` the unit
/// errors, so its covariance is `(S_i - A_i K)(S_i - A_i K)^T`.
fn residual_extra(
    adj: &Adjustment<JOINT>,
    active: &[usize],
    sources: &[DMatrix<f64>],
) -> Vec<Matrix3<f64>> {
    let dense = |a: &SMatrix<f64, 3, JOINT>| DMatrix::from_column_slice(3, JOINT, a.as_slice());
    let w3 = |w: &Matrix3<f64>| DMatrix::from_column_slice(3, 3, w.as_slice());
    let e = sources.first().map_or(0, |s| s.ncols());
    let mut k = DMatrix::zeros(JOINT, e);
    for (n, &i) in active.iter().enumerate() {
        k += dense(&adj.jacobian[n]).transpose() * w3(&adj.weight[n]) * &sources[i];
    }
    let k = DMatrix::from_column_slice(JOINT, JOINT, adj.q_xx.as_slice()) * k;
    active
        .iter()
        .enumerate()
        .map(|(n, &i)| {
            let m = &sources[i] - dense(&adj.jacobian[n]) * &k;
            let c = &m * m.transpose();
            Matrix3::from_fn(|r, col| 0.5 * (c[(r, col)] + c[(col, r)]))
        })
        .collect()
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

/// Condition number of the 8x8 normal matrix with the rotations scaled to metres at
/// `length_m` (as the weak-parameter warning scales the 6x6 one).
fn scaled_condition(normal: &SMatrix<f64, JOINT, JOINT>, length_m: f64) -> f64 {
    let l = if length_m > 0.0 { length_m } else { 1.0 };
    let s = SMatrix::<f64, JOINT, JOINT>::from_diagonal(&nalgebra::SVector::from([
        1.0,
        1.0,
        1.0,
        1.0 / l,
        1.0 / l,
        1.0 / l,
        1.0,
        1.0,
    ]));
    condition_number(&(s * normal * s))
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
