//! The mounting-parameter solver: `x_v = r_v_from_l x_l + lever_arm` from corresponding
//! target pairs (method.md, step 3, with the project's extensions).
//!
//! [`solve`] runs, in order:
//! 1. geometry checks: at least 3 pairs, neither set nearly collinear ([`SolverError`]);
//! 2. Horn's closed form ([`horn_fit`]) with scalar weights `3 / trace(cov)`;
//! 3. weighted Gauss-Newton with per-point 3x3 weights and a multiplicative rotation update
//!    (regular at 180 deg and at `omega_y = +-90 deg`);
//! 4. Baarda data snooping (3-dof statistic per point, level `alpha`), one point at a time
//!    (or its F form with the variance factor estimated, [`TestVariance::Estimated`]);
//! 5. the covariances (rotation vector and angles, scaled by `sigma0^2` and unscaled), residual
//!    analysis of every input point, and warnings (weak parameter by the condition number of the
//!    scaled normal matrix, near gimbal lock, global variance test).
//!
//! [`match_points`] pairs two point sets without ids; [`propagate_xv_covariance`] and
//! [`pos_error_covariance`] carry POS errors into the parameters. [`solve_stops`] adjusts
//! several stops jointly with the site's datum offset (`multi_stop`).

mod angles;
mod correspondence;
mod covariance;
mod error;
mod gauss_newton;
mod geometry_checks;
mod horn;
mod multi_stop;
mod snooping;
mod stats;
mod types;

pub use angles::{
    angles_from_rotation, angles_from_rotvec_jacobian, rotation_from_angles,
    rotvec_from_angles_jacobian, wrap_pi,
};
pub use correspondence::{match_points, Correspondence, MatchOptions};
pub use covariance::{
    block_diagonal, pos_error_covariance, pos_error_jacobian, propagate_xv_covariance,
    rotvec_to_angles_covariance, PosStopErrors, PropagatedCovariance,
};
pub use error::{CorrespondenceError, PointSet, SolverError};
pub use gauss_newton::point_jacobian;
pub use geometry_checks::{principal_spreads, MIN_POINTS};
pub use horn::{horn_fit, RigidTransform};
pub use multi_stop::{
    concatenate, heading_spread_deg, joint_point_jacobian, solve_stops, stops_pos_covariance,
    DatumEstimate, DatumNotEstimated, DatumOptions, MultiStopFit, MultiStopOptions, StopPairs,
    StopSummary, JOINT,
};
pub use stats::{chi2_cdf, chi2_quantile, f_cdf, f_quantile};
pub use types::{
    Fit, Outlier, Parameter, PointPair, PointResult, SolverOptions, SolverWarning, TestVariance,
};

use nalgebra::{Matrix6, SMatrix, SVector, Vector3};

use gauss_newton::{Adjustment, Observation, MOUNTING};

/// Within this of +-90 deg `omega_y` earns a [`SolverWarning::NearGimbalLock`].
const NEAR_GIMBAL_DEG: f64 = 1.0;

/// Estimates the mounting parameters from `pairs` (see the module doc for the steps).
pub fn solve(pairs: &[PointPair], options: &SolverOptions) -> Result<Fit, SolverError> {
    solve_with::<MOUNTING>(pairs, &|_| SMatrix::zeros(), &SVector::zeros(), options)
        .map(|(fit, _)| fit)
}

/// The linear part of the model of input pair `i` (3 x P, first six columns zero), see
/// [`gauss_newton::Observation::linear`].
pub(crate) type LinearPart<'a, const P: usize> = &'a dyn Fn(usize) -> SMatrix<f64, 3, P>;

/// [`solve`] for a model with `P - 6` extra parameters entering linearly, `prior` the inverse
/// variances of zero-mean priors on them (0: none): returns the fit of the mounting
/// (covariances marginal over the extra parameters) and the final adjustment.
pub(crate) fn solve_with<const P: usize>(
    pairs: &[PointPair],
    linear: LinearPart<'_, P>,
    prior: &SVector<f64, P>,
    options: &SolverOptions,
) -> Result<(Fit, Adjustment<P>), SolverError> {
    check_options(options)?;
    check_finite(pairs)?;
    let adjust = |active: &[usize]| adjust(pairs, active, linear, prior, options);
    let mut active: Vec<usize> = (0..pairs.len()).collect();
    let mut outliers = Vec::new();
    let mut adj = adjust(&active)?;
    while options.snooping && options.max_outliers.is_none_or(|m| outliers.len() < m) {
        let Some((k, test, decision)) =
            snooping::worst_point(&adj, options.alpha, options.test_variance)
        else {
            break;
        };
        if decision.ratio <= 1.0 || active.len() <= MIN_POINTS {
            break;
        }
        let mut rest = active.clone();
        rest.remove(k);
        // Stop rather than remove a point whose loss leaves an unsolvable geometry.
        let Ok(next) = adjust(&rest) else {
            break;
        };
        let index = active[k];
        outliers.push(Outlier {
            index,
            id: pairs[index].id.clone(),
            residual_m: adj.residuals[k],
            statistic: decision.statistic,
            critical_value: decision.critical_value,
            dof: test.dof,
            test: options.test_variance,
            dof_denominator: decision.dof_denominator,
            alpha: options.alpha,
            round: outliers.len() + 1,
        });
        active = rest;
        adj = next;
    }
    let fit = assemble(pairs, &active, &adj, outliers, linear, options);
    Ok((fit, adj))
}

fn check_options(o: &SolverOptions) -> Result<(), SolverError> {
    if !(o.alpha > 0.0 && o.alpha < 1.0) {
        return Err(SolverError::InvalidOption {
            name: "alpha",
            value: o.alpha,
            range: "0 < alpha < 1",
        });
    }
    if !(o.collinear_ratio >= 0.0 && o.collinear_ratio < 1.0) {
        return Err(SolverError::InvalidOption {
            name: "collinear_ratio",
            value: o.collinear_ratio,
            range: "0 <= ratio < 1",
        });
    }
    Ok(())
}

fn check_finite(pairs: &[PointPair]) -> Result<(), SolverError> {
    for (index, p) in pairs.iter().enumerate() {
        let bad = |what| SolverError::NonFinite {
            index,
            id: p.id.clone(),
            what,
        };
        if !p.x_l.iter().all(|v| v.is_finite()) {
            return Err(bad("x_l"));
        }
        if !p.x_v.iter().all(|v| v.is_finite()) {
            return Err(bad("x_v"));
        }
        if !p.cov_l_m2.iter().all(|v| v.is_finite()) {
            return Err(bad("cov_l"));
        }
        if !p.cov_v_m2.iter().all(|v| v.is_finite()) {
            return Err(bad("cov_v"));
        }
    }
    Ok(())
}

/// Checks the geometry of the `active` pairs, starts with Horn and refines.
fn adjust<const P: usize>(
    pairs: &[PointPair],
    active: &[usize],
    linear: LinearPart<'_, P>,
    prior: &SVector<f64, P>,
    options: &SolverOptions,
) -> Result<Adjustment<P>, SolverError> {
    geometry_checks::check_count(active.len())?;
    let x_l: Vec<Vector3<f64>> = active.iter().map(|&i| pairs[i].x_l).collect();
    let x_v: Vec<Vector3<f64>> = active.iter().map(|&i| pairs[i].x_v).collect();
    geometry_checks::check_collinear(&x_l, PointSet::Scanner, options.collinear_ratio)?;
    geometry_checks::check_collinear(&x_v, PointSet::Vehicle, options.collinear_ratio)?;
    let weights: Vec<f64> = active
        .iter()
        .map(|&i| {
            let tr = (pairs[i].cov_l_m2 + pairs[i].cov_v_m2).trace();
            if tr > 0.0 {
                3.0 / tr
            } else {
                1.0
            }
        })
        .collect();
    let start = horn_fit(&x_l, &x_v, &weights).ok_or(SolverError::SingularNormalMatrix {
        condition_number: f64::INFINITY,
    })?;
    let observations: Vec<Observation<'_, P>> = active
        .iter()
        .map(|&i| observation(pairs, i, linear))
        .collect();
    gauss_newton::refine(&observations, start, prior, options.max_iterations)
}

fn observation<'a, const P: usize>(
    pairs: &'a [PointPair],
    index: usize,
    linear: LinearPart<'_, P>,
) -> Observation<'a, P> {
    Observation {
        index,
        pair: &pairs[index],
        linear: linear(index),
    }
}

/// The mounting's blocks of an adjustment: `(normal, Q_xx)` in `[t; phi]`. With extra
/// parameters `Q_xx` is the marginal block and the normal matrix its inverse (the Schur
/// complement, the information left on the mounting).
fn mounting_blocks<const P: usize>(adj: &Adjustment<P>) -> (Matrix6<f64>, Matrix6<f64>) {
    let q: Matrix6<f64> = adj.q_xx.fixed_view::<6, 6>(0, 0).into_owned();
    let block: Matrix6<f64> = adj.normal.fixed_view::<6, 6>(0, 0).into_owned();
    if P == MOUNTING {
        return (block, q);
    }
    let normal = nalgebra::Cholesky::new(q)
        .map(|c| {
            let n = c.inverse();
            (n + n.transpose()) * 0.5
        })
        .unwrap_or(block);
    (normal, q)
}

/// Builds the [`Fit`] from the final adjustment.
fn assemble<const P: usize>(
    pairs: &[PointPair],
    active: &[usize],
    adj: &Adjustment<P>,
    outliers: Vec<Outlier>,
    linear: LinearPart<'_, P>,
    options: &SolverOptions,
) -> Fit {
    let n = active.len();
    let dof = adj.dof();
    let variance_factor = adj.vtwv / dof as f64;
    let statistic = adj.vtwv;
    let sigma0 = variance_factor.sqrt();
    let r_v_from_l = adj.transform.r_v_from_l;
    let angles_rad = angles_from_rotation(&r_v_from_l);
    let (normal, q_xx) = mounting_blocks(adj);
    let covariance_unscaled = rotvec_to_angles_covariance(&q_xx, &angles_rad);

    let mut points = Vec::with_capacity(pairs.len());
    for (index, pair) in pairs.iter().enumerate() {
        let (residual_m, test, used) = match active.iter().position(|&a| a == index) {
            Some(k) => (adj.residuals[k], snooping::test_used(adj, k), true),
            None => {
                let (v, t) = snooping::test_unused(adj, &observation(pairs, index, linear));
                (v, t, false)
            }
        };
        points.push(PointResult {
            index,
            id: pair.id.clone(),
            used,
            residual_m,
            standardised: test.standardised,
            statistic: test.statistic,
            dof: test.dof,
            redundancy: test.redundancy,
        });
    }
    let rms_m = (adj.residuals.iter().map(|v| v.norm_squared()).sum::<f64>() / n as f64).sqrt();

    let mut warnings = Vec::new();
    let x_v: Vec<Vector3<f64>> = active.iter().map(|&i| pairs[i].x_v).collect();
    if let Some(w) = geometry_checks::weak_parameter(&normal, &x_v, options.condition_warning) {
        warnings.push(w);
    }
    let omega_y_deg = angles_rad[1].to_degrees();
    if 90.0 - omega_y_deg.abs() < NEAR_GIMBAL_DEG {
        warnings.push(SolverWarning::NearGimbalLock { omega_y_deg });
    }
    let lower = chi2_quantile(options.alpha / 2.0, dof);
    let upper = chi2_quantile(1.0 - options.alpha / 2.0, dof);
    if statistic < lower || statistic > upper {
        warnings.push(SolverWarning::GlobalTestFailed {
            variance_factor,
            statistic,
            lower,
            upper,
            dof,
        });
    }

    Fit {
        r_v_from_l,
        lever_arm_m: adj.transform.translation_m,
        angles_rad,
        covariance: covariance_unscaled.map(|c| c * variance_factor),
        covariance_unscaled,
        covariance_rotvec_unscaled: q_xx,
        sigma0,
        dof,
        rms_m,
        iterations: adj.iterations,
        points,
        outliers,
        warnings,
        used_indices: active.to_vec(),
        normal_matrix: normal,
    }
}
