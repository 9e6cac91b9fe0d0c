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
//! [`pos_error_covariance`] carry POS errors into the parameters.

mod angles;
mod correspondence;
mod covariance;
mod error;
mod gauss_newton;
mod geometry_checks;
mod horn;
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
pub use stats::{chi2_cdf, chi2_quantile, f_cdf, f_quantile};
pub use types::{
    Fit, Outlier, Parameter, PointPair, PointResult, SolverOptions, SolverWarning, TestVariance,
};

use nalgebra::Vector3;

use gauss_newton::Adjustment;

/// Within this of +-90 deg `omega_y` earns a [`SolverWarning::NearGimbalLock`].
const NEAR_GIMBAL_DEG: f64 = 1.0;

/// Estimates the mounting parameters from `pairs` (see the module doc for the steps).
pub fn solve(pairs: &[PointPair], options: &SolverOptions) -> Result<Fit, SolverError> {
    check_options(options)?;
    check_finite(pairs)?;
    let mut active: Vec<usize> = (0..pairs.len()).collect();
    let mut outliers = Vec::new();
    let mut adj = adjust(pairs, &active, options)?;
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
        let Ok(next) = adjust(pairs, &rest, options) else {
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
    Ok(assemble(pairs, &active, adj, outliers, options))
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
fn adjust(
    pairs: &[PointPair],
    active: &[usize],
    options: &SolverOptions,
) -> Result<Adjustment, SolverError> {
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
    let with_index: Vec<(usize, &PointPair)> = active.iter().map(|&i| (i, &pairs[i])).collect();
    gauss_newton::refine(&with_index, start, options.max_iterations)
}

/// Builds the [`Fit`] from the final adjustment.
fn assemble(
    pairs: &[PointPair],
    active: &[usize],
    adj: Adjustment,
    outliers: Vec<Outlier>,
    options: &SolverOptions,
) -> Fit {
    let n = active.len();
    let dof = 3 * n - 6;
    let variance_factor = adj.vtwv / dof as f64;
    let sigma0 = variance_factor.sqrt();
    let r_v_from_l = adj.transform.r_v_from_l;
    let angles_rad = angles_from_rotation(&r_v_from_l);
    let covariance_unscaled = rotvec_to_angles_covariance(&adj.q_xx, &angles_rad);

    let mut points = Vec::with_capacity(pairs.len());
    for (index, pair) in pairs.iter().enumerate() {
        let (residual_m, test, used) = match active.iter().position(|&a| a == index) {
            Some(k) => (adj.residuals[k], snooping::test_used(&adj, k), true),
            None => {
                let (v, t) = snooping::test_unused(&adj, pair);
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
    if let Some(w) = geometry_checks::weak_parameter(&adj.normal, &x_v, options.condition_warning) {
        warnings.push(w);
    }
    let omega_y_deg = angles_rad[1].to_degrees();
    if 90.0 - omega_y_deg.abs() < NEAR_GIMBAL_DEG {
        warnings.push(SolverWarning::NearGimbalLock { omega_y_deg });
    }
    let lower = chi2_quantile(options.alpha / 2.0, dof);
    let upper = chi2_quantile(1.0 - options.alpha / 2.0, dof);
    if adj.vtwv < lower || adj.vtwv > upper {
        warnings.push(SolverWarning::GlobalTestFailed {
            variance_factor,
            statistic: adj.vtwv,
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
        covariance_rotvec_unscaled: adj.q_xx,
        sigma0,
        dof,
        rms_m,
        iterations: adj.iterations,
        points,
        outliers,
        warnings,
        used_indices: active.to_vec(),
        normal_matrix: adj.normal,
    }
}
