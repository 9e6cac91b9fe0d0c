//! Weighted Gauss-Newton refinement of `x_v = r x_l + t` with a full 3x3 weight per point.
//!
//! Unknowns: `[t (m); phi (rad)]`, `phi` a left perturbation `r <- exp([phi]x) r` about the
//! axes of frame v. The update is multiplicative, so no rotation is special (no gimbal lock,
//! no 180 deg singularity). Each point's weight is the inverse of its combined covariance
//! `r cov_l r^T + cov_v`, re-formed with the current rotation at every iteration.

use nalgebra::{
    Cholesky, Matrix3, Matrix3x6, Matrix6, Rotation3, SymmetricEigen, Vector3, Vector6,
};

use super::error::SolverError;
use super::horn::RigidTransform;
use super::types::PointPair;

/// Stop when the lever-arm step is below this, m ...
const STEP_TOL_M: f64 = 1e-11;
/// ... and the rotation step below this, rad.
const STEP_TOL_RAD: f64 = 1e-13;

/// `d(r x_l + t)/d[t; phi]` at `r` (3x6): `[I, -[r x_l]x]`.
pub fn point_jacobian(r_v_from_l: &Rotation3<f64>, x_l: &Vector3<f64>) -> Matrix3x6<f64> {
    let p = r_v_from_l * x_l;
    let mut a = Matrix3x6::zeros();
    a.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&Matrix3::identity());
    a.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-p.cross_matrix()));
    a
}

/// The linearised adjustment at its converged estimate.
#[derive(Debug, Clone)]
pub(crate) struct Adjustment {
    /// The estimate.
    pub transform: RigidTransform,
    /// `N = sum A^T W A` in `[t; phi]`.
    pub normal: Matrix6<f64>,
    /// `Q_xx = N^-1` (unscaled).
    pub q_xx: Matrix6<f64>,
    /// Per used point: residual `x_v - (r x_l + t)`, m.
    pub residuals: Vec<Vector3<f64>>,
    /// Per used point: combined covariance (m^2).
    pub cov: Vec<Matrix3<f64>>,
    /// Per used point: its inverse, the weight.
    pub weight: Vec<Matrix3<f64>>,
    /// Per used point: the Jacobian.
    pub jacobian: Vec<Matrix3x6<f64>>,
    /// `v^T W v`.
    pub vtwv: f64,
    /// Iterations done.
    pub iterations: usize,
}

/// Combined covariance of a pair under rotation `r`, m^2.
pub(crate) fn combined_covariance(r: &Rotation3<f64>, pair: &PointPair) -> Matrix3<f64> {
    let m = r.matrix();
    let c = m * pair.cov_l_m2 * m.transpose() + pair.cov_v_m2;
    (c + c.transpose()) * 0.5
}

fn invert_covariance(
    c: &Matrix3<f64>,
    index: usize,
    pair: &PointPair,
) -> Result<Matrix3<f64>, SolverError> {
    let min_eig = SymmetricEigen::new(*c).eigenvalues.min();
    let err = || SolverError::InvalidCovariance {
        index,
        id: pair.id.clone(),
        min_eigenvalue_m2: min_eig,
    };
    if min_eig.is_nan() || min_eig <= 1e-14 * c.trace().abs() {
        return Err(err());
    }
    Cholesky::new(*c).map(|ch| ch.inverse()).ok_or_else(err)
}

/// Linearises at `x` and accumulates everything.
fn linearise(
    pairs: &[(usize, &PointPair)],
    x: &RigidTransform,
) -> Result<(Adjustment, Vector6<f64>), SolverError> {
    let mut adj = Adjustment {
        transform: *x,
        normal: Matrix6::zeros(),
        q_xx: Matrix6::zeros(),
        residuals: Vec::with_capacity(pairs.len()),
        cov: Vec::with_capacity(pairs.len()),
        weight: Vec::with_capacity(pairs.len()),
        jacobian: Vec::with_capacity(pairs.len()),
        vtwv: 0.0,
        iterations: 0,
    };
    let mut rhs = Vector6::zeros();
    for &(index, pair) in pairs {
        let cov = combined_covariance(&x.r_v_from_l, pair);
        let w = invert_covariance(&cov, index, pair)?;
        let a = point_jacobian(&x.r_v_from_l, &pair.x_l);
        let v = pair.x_v - x.apply(&pair.x_l);
        let atw = a.transpose() * w;
        adj.normal += atw * a;
        rhs += atw * v;
        adj.vtwv += (v.transpose() * w * v)[0];
        adj.residuals.push(v);
        adj.cov.push(cov);
        adj.weight.push(w);
        adj.jacobian.push(a);
    }
    adj.normal = (adj.normal + adj.normal.transpose()) * 0.5;
    Ok((adj, rhs))
}

/// Condition number of a symmetric matrix (ratio of extreme absolute eigenvalues).
pub(crate) fn condition_number(n: &Matrix6<f64>) -> f64 {
    let e = SymmetricEigen::new(*n).eigenvalues.map(f64::abs);
    let (lo, hi) = (e.min(), e.max());
    if lo > 0.0 {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Refines `start` over `pairs` (input index, pair) until the step is negligible.
pub(crate) fn refine(
    pairs: &[(usize, &PointPair)],
    start: RigidTransform,
    max_iterations: usize,
) -> Result<Adjustment, SolverError> {
    let mut x = start;
    let mut last = (f64::NAN, f64::NAN);
    for iteration in 1..=max_iterations {
        let (adj, rhs) = linearise(pairs, &x)?;
        let singular = || SolverError::SingularNormalMatrix {
            condition_number: condition_number(&adj.normal),
        };
        let chol = Cholesky::new(adj.normal).ok_or_else(singular)?;
        let dx = chol.solve(&rhs);
        if !dx.iter().all(|d| d.is_finite()) {
            return Err(singular());
        }
        let dt = dx.fixed_rows::<3>(0).into_owned();
        let dphi = dx.fixed_rows::<3>(3).into_owned();
        x.translation_m += dt;
        x.r_v_from_l = Rotation3::from_scaled_axis(dphi) * x.r_v_from_l;
        // Keep the matrix orthonormal against round-off over many updates.
        x.r_v_from_l.renormalize();
        let previous = last;
        last = (dt.norm(), dphi.norm());
        let tiny = last.0 < STEP_TOL_M * (1.0 + x.translation_m.norm()) && last.1 < STEP_TOL_RAD;
        // At the round-off floor the step stops shrinking: accept it there too.
        let stalled = iteration >= 3
            && last.0 < 1e-8
            && last.1 < 1e-9
            && last.0 + last.1 >= 0.5 * (previous.0 + previous.1);
        if tiny || stalled {
            let (mut fin, _) = linearise(pairs, &x)?;
            let chol =
                Cholesky::new(fin.normal).ok_or_else(|| SolverError::SingularNormalMatrix {
                    condition_number: condition_number(&fin.normal),
                })?;
            fin.q_xx = chol.inverse();
            fin.q_xx = (fin.q_xx + fin.q_xx.transpose()) * 0.5;
            fin.iterations = iteration;
            return Ok(fin);
        }
    }
    Err(SolverError::NotConverged {
        iterations: max_iterations,
        last_step_m: last.0,
        last_step_rad: last.1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_numeric_differentiation() {
        let r = Rotation3::from_euler_angles(3.1, -0.4, 2.2);
        let t = Vector3::new(0.3, -1.2, 0.8);
        let x_l = Vector3::new(7.0, -3.0, 2.5);
        let model = |dx: &Vector6<f64>| {
            let rr = Rotation3::from_scaled_axis(dx.fixed_rows::<3>(3).into_owned()) * r;
            rr * x_l + t + dx.fixed_rows::<3>(0)
        };
        let a = point_jacobian(&r, &x_l);
        let h = 1e-6;
        for k in 0..6 {
            let mut e = Vector6::zeros();
            e[k] = h;
            let numeric = (model(&e) - model(&(-e))) / (2.0 * h);
            assert!(
                (numeric - a.column(k)).norm() < 1e-8,
                "column {k}: {numeric:?} vs {:?}",
                a.column(k)
            );
        }
    }
}
