//! Covariances of the mounting parameters: the rotation-vector form mapped to the angles, and
//! the propagation of an extra covariance of the `x_v` points (POS position and attitude errors,
//! correlated over all targets of a stop) into the six parameters:
//! `Cov = N^-1 A^T W C W A N^-1`, `N = A^T W A`.

use nalgebra::{DMatrix, Matrix3, Matrix3x6, Matrix6, Rotation3, SMatrix, Vector3};

use super::angles::angles_from_rotvec_jacobian;
use super::error::SolverError;
use super::gauss_newton::{combined_covariance, jacobian, Observation};
use super::types::{Fit, PointPair};

/// Maps a covariance of `[lever_arm; phi]` to `[lever_arm; angles]` at `angles_rad`; `None` at
/// exact gimbal lock.
pub fn rotvec_to_angles_covariance(
    cov_rotvec: &Matrix6<f64>,
    angles_rad: &Vector3<f64>,
) -> Option<Matrix6<f64>> {
    let j_ang = angles_from_rotvec_jacobian(angles_rad)?;
    let mut j = Matrix6::identity();
    j.fixed_view_mut::<3, 3>(3, 3).copy_from(&j_ang);
    let c = j * cov_rotvec * j.transpose();
    Some((c + c.transpose()) * 0.5)
}

/// A covariance of the parameters from an extra error source, in both forms.
#[derive(Debug, Clone, PartialEq)]
pub struct PropagatedCovariance {
    /// `[lever_arm (m); phi (rad)]`, m^2 / m rad / rad^2.
    pub rotvec: Matrix6<f64>,
    /// `[lever_arm (m); angles (rad)]`; `None` at exact gimbal lock.
    pub angles: Option<Matrix6<f64>>,
}

/// Propagates a covariance `c_xv_m2` of the vehicle-frame points (3 rows per INPUT point of
/// `pairs`, in input order, frame v, m^2) into the parameters of `fit`, using the points `fit`
/// kept: `N^-1 A^T W C W A N^-1` with the fit's weights. `pairs` must be the slice given to
/// [`super::solve`]. Rows of removed points are ignored.
pub fn propagate_xv_covariance(
    fit: &Fit,
    pairs: &[PointPair],
    c_xv_m2: &DMatrix<f64>,
) -> Result<PropagatedCovariance, SolverError> {
    let expected = 3 * pairs.len();
    if c_xv_m2.nrows() != expected || c_xv_m2.ncols() != expected {
        return Err(SolverError::CovarianceSize {
            expected,
            found: c_xv_m2.nrows(),
        });
    }
    let mut used = Vec::with_capacity(fit.used_indices.len());
    for &i in &fit.used_indices {
        let Some(pair) = pairs.get(i) else {
            return Err(SolverError::CovarianceSize {
                expected,
                found: c_xv_m2.nrows(),
            });
        };
        used.push(Observation::plain(i, pair));
    }
    let cov = propagate(
        &fit.covariance_rotvec_unscaled,
        &fit.r_v_from_l,
        &used,
        c_xv_m2,
    );
    let rotvec = (cov + cov.transpose()) * 0.5;
    Ok(PropagatedCovariance {
        angles: rotvec_to_angles_covariance(&rotvec, &fit.angles_rad),
        rotvec,
    })
}

/// `N^-1 A^T W C W A N^-1` over the `used` observations (their `index` addresses the 3-row
/// blocks of `c_xv_m2`, which must cover them), with `n_inv` the unscaled `Q_xx` and the weights
/// formed at rotation `r`.
pub(crate) fn propagate<const P: usize>(
    n_inv: &SMatrix<f64, P, P>,
    r: &Rotation3<f64>,
    used: &[Observation<'_, P>],
    c_xv_m2: &DMatrix<f64>,
) -> SMatrix<f64, P, P> {
    // B_i = N^-1 A_i^T W_i (P x 3) for each used point; Cov = sum_ij B_i C_ij B_j^T.
    let b: Vec<(usize, SMatrix<f64, P, 3>)> = used
        .iter()
        .map(|obs| {
            let a: SMatrix<f64, 3, P> = jacobian(r, obs);
            let w = combined_covariance(r, obs.pair)
                .try_inverse()
                .unwrap_or_else(Matrix3::zeros);
            (obs.index, n_inv * a.transpose() * w)
        })
        .collect();
    let mut cov = SMatrix::<f64, P, P>::zeros();
    for (i, bi) in &b {
        for (j, bj) in &b {
            let cij: Matrix3<f64> = c_xv_m2.fixed_view::<3, 3>(3 * i, 3 * j).into_owned();
            cov += bi * cij * bj.transpose();
        }
    }
    cov
}

/// The POS solution of one stop and its reported errors, for [`pos_error_covariance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosStopErrors {
    /// Vehicle roll during the stop, rad (`r_n_from_v = Rz(heading) Ry(pitch) Rx(roll)`).
    pub roll_rad: f64,
    /// Vehicle pitch, rad.
    pub pitch_rad: f64,
    /// Vehicle heading, rad.
    pub heading_rad: f64,
    /// Standard deviations of the POS reference position, north, east, down, m.
    pub sigma_position_ned_m: Vector3<f64>,
    /// Standard deviations of roll, pitch and heading, rad.
    pub sigma_attitude_rad: Vector3<f64>,
}

/// Jacobian of `x_v = r_v_from_n (x_n - p_n)` for one point with respect to
/// `[p_n (m); roll, pitch, heading (rad)]` (3x6), with `x_v` the point in frame v.
pub fn pos_error_jacobian(x_v: &Vector3<f64>, stop: &PosStopErrors) -> Matrix3x6<f64> {
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), stop.roll_rad);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), stop.pitch_rad);
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), stop.heading_rad);
    let (mx, my, mz) = (*rx.matrix(), *ry.matrix(), *rz.matrix());
    let r_n_from_v = mz * my * mx;
    let d_n = r_n_from_v * x_v;
    let d_roll: Matrix3<f64> = mz * my * Vector3::<f64>::x().cross_matrix() * mx;
    let d_pitch: Matrix3<f64> = mz * Vector3::<f64>::y().cross_matrix() * my * mx;
    let d_heading: Matrix3<f64> = Vector3::<f64>::z().cross_matrix() * mz * my * mx;
    let mut j = Matrix3x6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-r_n_from_v.transpose()));
    j.set_column(3, &(d_roll.transpose() * d_n));
    j.set_column(4, &(d_pitch.transpose() * d_n));
    j.set_column(5, &(d_heading.transpose() * d_n));
    j
}

/// Covariance (3n x 3n, frame v, m^2) of the vehicle-frame points of one stop caused by the
/// POS position and attitude errors of that stop, which are common to all its points (so the
/// matrix is full, not block diagonal). For several stops, combine with [`block_diagonal`].
pub fn pos_error_covariance(x_v: &[Vector3<f64>], stop: &PosStopErrors) -> DMatrix<f64> {
    let n = x_v.len();
    let mut j = DMatrix::zeros(3 * n, 6);
    for (i, p) in x_v.iter().enumerate() {
        j.fixed_view_mut::<3, 6>(3 * i, 0)
            .copy_from(&pos_error_jacobian(p, stop));
    }
    let s = stop.sigma_position_ned_m.map(|v| v * v);
    let a = stop.sigma_attitude_rad.map(|v| v * v);
    let e = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        s[0], s[1], s[2], a[0], a[1], a[2],
    ]));
    let c = &j * e * j.transpose();
    (&c + c.transpose()) * 0.5
}

/// Block-diagonal concatenation (independent stops, in order).
pub fn block_diagonal(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
    let n: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut out = DMatrix::zeros(n, n);
    let mut at = 0;
    for b in blocks {
        let k = b.nrows().min(b.ncols());
        out.view_mut((at, at), (k, k))
            .copy_from(&b.view((0, 0), (k, k)));
        at += b.nrows();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pos_jacobian_matches_numeric_differentiation() {
        let stop = PosStopErrors {
            roll_rad: 0.02,
            pitch_rad: -0.03,
            heading_rad: 2.5,
            sigma_position_ned_m: Vector3::zeros(),
            sigma_attitude_rad: Vector3::zeros(),
        };
        let x_v = Vector3::new(12.0, -4.0, -2.0);
        let att = |s: &PosStopErrors| {
            Rotation3::from_euler_angles(s.roll_rad, s.pitch_rad, s.heading_rad)
        };
        let x_n = att(&stop) * x_v; // p_n = 0
        let model = |dp: Vector3<f64>, s: &PosStopErrors| att(s).inverse() * (x_n - dp);
        let j = pos_error_jacobian(&x_v, &stop);
        let h = 1e-6;
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let num = (model(e, &stop) - model(-e, &stop)) / (2.0 * h);
            assert!((num - j.column(k)).norm() < 1e-8, "position {k}");
        }
        for k in 0..3 {
            let mut sp = stop;
            let mut sm = stop;
            match k {
                0 => (sp.roll_rad += h, sm.roll_rad -= h),
                1 => (sp.pitch_rad += h, sm.pitch_rad -= h),
                _ => (sp.heading_rad += h, sm.heading_rad -= h),
            };
            let num = (model(Vector3::zeros(), &sp) - model(Vector3::zeros(), &sm)) / (2.0 * h);
            assert!((num - j.column(3 + k)).norm() < 1e-7, "attitude {k}");
        }
    }

    #[test]
    fn block_diagonal_places_blocks() {
        let a = DMatrix::from_element(3, 3, 1.0);
        let b = DMatrix::from_element(6, 6, 2.0);
        let c = block_diagonal(&[a, b]);
        assert_eq!(c.nrows(), 9);
        assert_eq!(c[(2, 2)], 1.0);
        assert_eq!(c[(2, 3)], 0.0);
        assert_eq!(c[(8, 3)], 2.0);
    }
}
