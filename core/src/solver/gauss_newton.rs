//! Weighted Gauss-Newton refinement of `x_v = r x_l + t (+ g x_extra)` with a full 3x3 weight
//! per point.
//!
//! Unknowns: `[t (m); phi (rad); extra]`, `phi` a left perturbation `r <- exp([phi]x) r` about
//! the axes of frame v. The update is multiplicative, so no rotation is special (no gimbal lock,
//! no 180 deg singularity). Each point's weight is the inverse of its combined covariance
//! `r cov_l r^T + cov_v`, re-formed with the current rotation at every iteration.
//!
//! The adjustment is generic over the number of parameters `P`: the first six are always the
//! mounting `[t; phi]`; parameters `6..P` enter each point's model linearly through its
//! [`Observation::linear`] (3 x P, first six columns zero). The plain mounting adjustment is
//! `P = 6` with no linear part; the multi-stop adjustment adds the horizontal datum offset.

use nalgebra::{
    Cholesky, DMatrix, Matrix3, Matrix3x6, Rotation3, SMatrix, SVector, SymmetricEigen, Vector3,
};

use super::error::SolverError;
use super::horn::RigidTransform;
use super::types::PointPair;

/// Parameters of the mounting: lever arm (3) and rotation (3).
pub(crate) const MOUNTING: usize = 6;

/// Stop when the lever-arm (and extra-parameter) step is below this, m ...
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

/// One observation of the adjustment: an input pair and the part of its model linear in the
/// parameters after the mounting's six.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Observation<'a, const P: usize> {
    /// Index of the pair in the caller's input.
    pub index: usize,
    /// The pair.
    pub pair: &'a PointPair,
    /// `d(model)/d(parameters)` of the linear terms, 3 x P, m per unit of each parameter; the
    /// first six columns are zero (the mounting's part is [`point_jacobian`]).
    pub linear: SMatrix<f64, 3, P>,
}

impl<'a> Observation<'a, MOUNTING> {
    /// An observation of the plain mounting model.
    pub fn plain(index: usize, pair: &'a PointPair) -> Self {
        Self {
            index,
            pair,
            linear: SMatrix::zeros(),
        }
    }
}

/// The model `r x_l + t + linear x_extra` of one observation at `(transform, extra)`, m.
pub(crate) fn predict<const P: usize>(
    transform: &RigidTransform,
    extra: &SVector<f64, P>,
    obs: &Observation<'_, P>,
) -> Vector3<f64> {
    let p = transform.apply(&obs.pair.x_l);
    if P > MOUNTING {
        p + obs.linear * extra
    } else {
        p
    }
}

/// `d(model)/d[t; phi; extra]` of one observation at rotation `r` (3 x P).
pub(crate) fn jacobian<const P: usize>(
    r_v_from_l: &Rotation3<f64>,
    obs: &Observation<'_, P>,
) -> SMatrix<f64, 3, P> {
    let mut a = obs.linear;
    a.fixed_view_mut::<3, 6>(0, 0)
        .copy_from(&point_jacobian(r_v_from_l, &obs.pair.x_l));
    a
}

/// The linearised adjustment at its converged estimate.
#[derive(Debug, Clone)]
pub(crate) struct Adjustment<const P: usize = MOUNTING> {
    /// The estimate's mounting part.
    pub transform: RigidTransform,
    /// The estimate's linear parameters in entries `6..P` (the first six are zero).
    pub extra: SVector<f64, P>,
    /// `N = sum A^T W A` in `[t; phi; extra]`.
    pub normal: SMatrix<f64, P, P>,
    /// `Q_xx = N^-1` (unscaled).
    pub q_xx: SMatrix<f64, P, P>,
    /// Per used point: residual `x_v - model`, m.
    pub residuals: Vec<Vector3<f64>>,
    /// Per used point: combined covariance (m^2).
    pub cov: Vec<Matrix3<f64>>,
    /// Per used point: its inverse, the weight.
    pub weight: Vec<Matrix3<f64>>,
    /// Per used point: the Jacobian.
    pub jacobian: Vec<SMatrix<f64, 3, P>>,
    /// `v^T W v`.
    pub vtwv: f64,
    /// Iterations done.
    pub iterations: usize,
    /// Inverse variances of zero-mean priors on the parameters (0: none), 1/unit^2.
    pub prior: SVector<f64, P>,
}

impl<const P: usize> Adjustment<P> {
    /// Redundancy `3 n + (parameters with a prior) - P`, saturating at 0.
    pub fn dof(&self) -> usize {
        let priors = self.prior.iter().filter(|w| **w > 0.0).count();
        (3 * self.residuals.len() + priors).saturating_sub(P)
    }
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

/// Linearises at `(x, extra)` and accumulates everything, the priors too (each a
/// pseudo-observation `0 = parameter` of weight `prior`).
fn linearise<const P: usize>(
    observations: &[Observation<'_, P>],
    x: &RigidTransform,
    extra: &SVector<f64, P>,
    prior: &SVector<f64, P>,
) -> Result<(Adjustment<P>, SVector<f64, P>), SolverError> {
    let n = observations.len();
    let mut adj = Adjustment {
        transform: *x,
        extra: *extra,
        normal: SMatrix::zeros(),
        q_xx: SMatrix::zeros(),
        residuals: Vec::with_capacity(n),
        cov: Vec::with_capacity(n),
        weight: Vec::with_capacity(n),
        jacobian: Vec::with_capacity(n),
        vtwv: 0.0,
        iterations: 0,
        prior: *prior,
    };
    let mut rhs = SVector::zeros();
    for obs in observations {
        let pair = obs.pair;
        let cov = combined_covariance(&x.r_v_from_l, pair);
        let w = invert_covariance(&cov, obs.index, pair)?;
        let a = jacobian(&x.r_v_from_l, obs);
        let v = pair.x_v - predict(x, extra, obs);
        let atw = a.transpose() * w;
        adj.normal += atw * a;
        rhs += atw * v;
        adj.vtwv += (v.transpose() * w * v)[0];
        adj.residuals.push(v);
        adj.cov.push(cov);
        adj.weight.push(w);
        adj.jacobian.push(a);
    }
    if P > MOUNTING {
        for k in MOUNTING..P {
            adj.normal[(k, k)] += prior[k];
            rhs[k] -= prior[k] * extra[k];
            adj.vtwv += prior[k] * extra[k] * extra[k];
        }
    }
    adj.normal = (adj.normal + adj.normal.transpose()) * 0.5;
    Ok((adj, rhs))
}

/// Condition number of a symmetric matrix (ratio of extreme absolute eigenvalues).
pub(crate) fn condition_number<const P: usize>(n: &SMatrix<f64, P, P>) -> f64 {
    let d = DMatrix::from_column_slice(P, P, n.as_slice());
    let e = SymmetricEigen::new(d).eigenvalues.map(f64::abs);
    let (lo, hi) = (e.min(), e.max());
    if lo > 0.0 {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Refines `start` (with the linear parameters at zero) over `observations` until the step is
/// negligible; `prior` holds the inverse variances of zero-mean priors on parameters `6..P`.
pub(crate) fn refine<const P: usize>(
    observations: &[Observation<'_, P>],
    start: RigidTransform,
    prior: &SVector<f64, P>,
    max_iterations: usize,
) -> Result<Adjustment<P>, SolverError> {
    let mut x = start;
    let mut extra = SVector::<f64, P>::zeros();
    let mut last = (f64::NAN, f64::NAN);
    for iteration in 1..=max_iterations {
        let (adj, rhs) = linearise(observations, &x, &extra, prior)?;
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
        let mut d_extra = 0.0_f64;
        for k in MOUNTING..P {
            extra[k] += dx[k];
            d_extra = d_extra.max(dx[k].abs());
        }
        x.translation_m += dt;
        x.r_v_from_l = Rotation3::from_scaled_axis(dphi) * x.r_v_from_l;
        // Keep the matrix orthonormal against round-off over many updates.
        x.r_v_from_l.renormalize();
        let previous = last;
        last = (dt.norm().max(d_extra), dphi.norm());
        let tiny = last.0 < STEP_TOL_M * (1.0 + x.translation_m.norm()) && last.1 < STEP_TOL_RAD;
        // At the round-off floor the step stops shrinking: accept it there too.
        let stalled = iteration >= 3
            && last.0 < 1e-8
            && last.1 < 1e-9
            && last.0 + last.1 >= 0.5 * (previous.0 + previous.1);
        if tiny || stalled {
            let (mut fin, _) = linearise(observations, &x, &extra, prior)?;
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
    use nalgebra::{Vector2, Vector6};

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

    #[test]
    fn linear_parameters_are_recovered() {
        // Two groups of points whose models differ by g e with e = (0.07, -0.03): the
        // adjustment must find the rigid motion and e exactly (no noise).
        let truth = RigidTransform {
            r_v_from_l: Rotation3::from_euler_angles(0.2, -0.1, 1.3),
            translation_m: Vector3::new(1.0, -0.5, 0.3),
        };
        let e = Vector2::new(0.07, -0.03);
        let rot = |h: f64| Rotation3::from_axis_angle(&Vector3::z_axis(), h);
        let mut pairs = Vec::new();
        let mut linear = Vec::new();
        for (g, h) in [0.0_f64, 2.1, 4.2].iter().enumerate() {
            let m = rot(*h).matrix().transpose();
            let mut lin = SMatrix::<f64, 3, 8>::zeros();
            lin.fixed_view_mut::<3, 2>(0, 6)
                .copy_from(&(-m.fixed_view::<3, 2>(0, 0)));
            for k in 0..5 {
                let x_l = Vector3::new(
                    5.0 + k as f64,
                    (g as f64 - 1.0) * 4.0 + (k * k) as f64 * 0.3,
                    (k % 3) as f64 - 1.0,
                );
                let x_v = truth.apply(&x_l) + lin.fixed_view::<3, 2>(0, 6) * e;
                pairs.push(PointPair::isotropic("p", x_l, x_v, 0.002, 0.002));
                linear.push(lin);
            }
        }
        let obs: Vec<Observation<'_, 8>> = pairs
            .iter()
            .zip(&linear)
            .enumerate()
            .map(|(index, (pair, linear))| Observation {
                index,
                pair,
                linear: *linear,
            })
            .collect();
        let start = RigidTransform {
            r_v_from_l: Rotation3::from_euler_angles(0.25, -0.12, 1.2),
            translation_m: Vector3::zeros(),
        };
        let adj = refine(&obs, start, &SVector::zeros(), 50).unwrap();
        assert!((adj.extra.fixed_rows::<2>(6) - e).norm() < 1e-9);
        assert!((adj.transform.translation_m - truth.translation_m).norm() < 1e-9);
        assert!(adj.vtwv < 1e-12);
        assert_eq!(adj.dof(), 3 * 15 - 8);
    }
}
