//! Closed-form absolute orientation (Horn 1987, unit quaternions): the weighted least-squares
//! rigid transformation `x_v = r x_l + t` for scalar weights, used as the start of the
//! Gauss-Newton refinement and as the paper's own estimator.
//!
//! The optimal quaternion is the eigenvector of the largest eigenvalue of Horn's symmetric
//! 4x4 matrix built from the cross-covariance of the centred sets. It is always a proper
//! rotation (no reflection fix needed, unlike SVD/Kabsch), and 180 deg rotations are regular.

use nalgebra::{Matrix3, Matrix4, Quaternion, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};

/// A rigid transformation `x_v = r_v_from_l x_l + translation_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidTransform {
    /// Rotation from frame l to frame v.
    pub r_v_from_l: Rotation3<f64>,
    /// Translation (lever arm), frame v, m.
    pub translation_m: Vector3<f64>,
}

impl RigidTransform {
    /// `r x + t`.
    pub fn apply(&self, x_l: &Vector3<f64>) -> Vector3<f64> {
        self.r_v_from_l * x_l + self.translation_m
    }
}

/// Horn's closed form with scalar weights (all > 0). `None` when the slices differ in length,
/// are empty, or the weights do not sum to a positive finite number.
pub fn horn_fit(
    x_l: &[Vector3<f64>],
    x_v: &[Vector3<f64>],
    weights: &[f64],
) -> Option<RigidTransform> {
    if x_l.len() != x_v.len() || x_l.len() != weights.len() || x_l.is_empty() {
        return None;
    }
    let w_sum: f64 = weights.iter().sum();
    if !(w_sum.is_finite() && w_sum > 0.0) {
        return None;
    }
    let weighted_mean = |pts: &[Vector3<f64>]| {
        pts.iter()
            .zip(weights)
            .fold(Vector3::zeros(), |acc, (p, w)| acc + p * *w)
            / w_sum
    };
    let c_l = weighted_mean(x_l);
    let c_v = weighted_mean(x_v);

    // s[(a, b)] = sum w (l_a - c_l_a)(v_b - c_v_b)
    let s = x_l
        .iter()
        .zip(x_v)
        .zip(weights)
        .fold(Matrix3::zeros(), |acc, ((l, v), w)| {
            acc + (l - c_l) * (v - c_v).transpose() * *w
        });
    let (sxx, sxy, sxz) = (s[(0, 0)], s[(0, 1)], s[(0, 2)]);
    let (syx, syy, syz) = (s[(1, 0)], s[(1, 1)], s[(1, 2)]);
    let (szx, szy, szz) = (s[(2, 0)], s[(2, 1)], s[(2, 2)]);
    #[rustfmt::skip]
    let n = Matrix4::new(
        sxx + syy + szz, syz - szy,       szx - sxz,        sxy - syx,
        syz - szy,       sxx - syy - szz, sxy + syx,        szx + sxz,
        szx - sxz,       sxy + syx,       -sxx + syy - szz, syz + szy,
        sxy - syx,       szx + sxz,       syz + szy,        -sxx - syy + szz,
    );
    let eig = SymmetricEigen::new(n);
    let best = eig.eigenvalues.imax();
    let q = eig.eigenvectors.column(best);
    let quat = UnitQuaternion::try_new(Quaternion::new(q[0], q[1], q[2], q[3]), 1e-12)?;
    let r_v_from_l = quat.to_rotation_matrix();
    Some(RigidTransform {
        r_v_from_l,
        translation_m: c_v - r_v_from_l * c_l,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_half_turn_exactly() {
        let r = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let t = Vector3::new(-1.3787, 0.3238, 0.3745);
        let l = [
            Vector3::new(5.0, 1.0, 0.5),
            Vector3::new(-3.0, 7.0, 2.0),
            Vector3::new(1.0, -4.0, 6.0),
            Vector3::new(0.0, 2.0, -1.0),
        ];
        let v: Vec<_> = l.iter().map(|p| r * p + t).collect();
        let fit = horn_fit(&l, &v, &[1.0; 4]).unwrap();
        assert!((fit.r_v_from_l.matrix() - r.matrix()).norm() < 1e-12);
        assert!((fit.translation_m - t).norm() < 1e-12);
    }

    #[test]
    fn refuses_mismatched_input() {
        assert!(horn_fit(&[Vector3::zeros()], &[], &[1.0]).is_none());
        assert!(horn_fit(&[Vector3::zeros()], &[Vector3::zeros()], &[0.0]).is_none());
    }
}
