//! The boresight angles of the conventions, `r_v_from_l = Rz(oz) Ry(oy) Rx(ox)`, and their
//! Jacobians against the rotation vector the solver refines in.
//!
//! The solver never iterates on the angles: it updates the matrix multiplicatively,
//! `r <- exp([phi]x) r`, which is regular for every rotation (180 deg about any axis, and
//! `omega_y = +-90 deg`). Angles are extracted once at the end and their covariance is the
//! rotation-vector covariance mapped by `d(angles)/d(phi)`, which only degenerates at exact
//! gimbal lock, where the angles themselves are not unique.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Below this `cos(omega_y)` the set is treated as exact gimbal lock.
const GIMBAL_COS: f64 = 1e-10;

/// `Rz(oz) Ry(oy) Rx(ox)` from `(omega_x, omega_y, omega_z)`, rad.
pub fn rotation_from_angles(angles_rad: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_euler_angles(angles_rad[0], angles_rad[1], angles_rad[2])
}

/// `(omega_x, omega_y, omega_z)` of a rotation, rad: `omega_x`, `omega_z` in (-pi, pi],
/// `omega_y` in [-pi/2, pi/2]. At gimbal lock (`|cos omega_y| < 1e-10`) `omega_z` is set to 0
/// and `omega_x` carries the combined angle.
pub fn angles_from_rotation(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let cos_y = m[(0, 0)].hypot(m[(1, 0)]);
    let oy = (-m[(2, 0)]).atan2(cos_y);
    let (ox, oz) = if cos_y > GIMBAL_COS {
        (m[(2, 1)].atan2(m[(2, 2)]), m[(1, 0)].atan2(m[(0, 0)]))
    } else if oy > 0.0 {
        (m[(0, 1)].atan2(m[(1, 1)]), 0.0)
    } else {
        ((-m[(0, 1)]).atan2(m[(1, 1)]), 0.0)
    };
    Vector3::new(wrap_pi(ox), oy, wrap_pi(oz))
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut w = a % (2.0 * pi);
    if w <= -pi {
        w += 2.0 * pi;
    } else if w > pi {
        w -= 2.0 * pi;
    }
    w
}

/// `d(phi)/d(angles)`: the columns are the axes `Rz Ry e_x`, `Rz e_y`, `e_z` in frame v, so
/// that a change of the angles moves the rotation by `exp([M d_angles]x)` (left perturbation).
pub fn rotvec_from_angles_jacobian(angles_rad: &Vector3<f64>) -> Matrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), angles_rad[2]);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), angles_rad[1]);
    let c0 = rz * (ry * Vector3::x());
    let c1 = rz * Vector3::y();
    Matrix3::from_columns(&[c0, c1, Vector3::z()])
}

/// `d(angles)/d(phi)`, the inverse of [`rotvec_from_angles_jacobian`]; `None` at exact gimbal
/// lock (`|cos omega_y| < 1e-10`), where it does not exist.
pub fn angles_from_rotvec_jacobian(angles_rad: &Vector3<f64>) -> Option<Matrix3<f64>> {
    if angles_rad[1].cos().abs() < GIMBAL_COS {
        return None;
    }
    rotvec_from_angles_jacobian(angles_rad).try_inverse()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_round_trip(a: Vector3<f64>) {
        let r = rotation_from_angles(&a);
        let back = angles_from_rotation(&r);
        let r2 = rotation_from_angles(&back);
        assert!(
            (r.matrix() - r2.matrix()).norm() < 1e-12,
            "{a:?} -> {back:?}"
        );
    }

    #[test]
    fn round_trip_including_180_and_gimbal_lock() {
        let h = std::f64::consts::FRAC_PI_2;
        let p = std::f64::consts::PI;
        for a in [
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(p, 0.0, 0.0),
            Vector3::new(0.0, 0.0, p),
            Vector3::new(0.0, p, 0.0),
            Vector3::new(3.12, -0.0017, -1.05),
            Vector3::new(0.4, h, -0.7),
            Vector3::new(0.4, -h, -0.7),
            Vector3::new(-2.0, h - 1e-9, 1.0),
        ] {
            check_round_trip(a);
        }
    }

    #[test]
    fn angles_match_paper_example() {
        let a = Vector3::new(178.9429f64, -0.0960, -60.1544).map(f64::to_radians);
        let back = angles_from_rotation(&rotation_from_angles(&a));
        assert!((back - a).norm() < 1e-12);
    }

    /// Rotation vector of a near-identity rotation (vee of its skew part; error O(|phi|^3)).
    fn small_rotvec(d: &Rotation3<f64>) -> Vector3<f64> {
        let m = d.matrix();
        Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        ) * 0.5
    }

    #[test]
    fn jacobian_matches_numeric_differentiation() {
        let a = Vector3::new(3.0, 0.7, -2.5);
        let r = rotation_from_angles(&a);
        let m = rotvec_from_angles_jacobian(&a);
        let h = 1e-6;
        for k in 0..3 {
            let mut ap = a;
            ap[k] += h;
            let mut am = a;
            am[k] -= h;
            let dp = small_rotvec(&(rotation_from_angles(&ap) * r.inverse()));
            let dm = small_rotvec(&(rotation_from_angles(&am) * r.inverse()));
            let numeric = (dp - dm) / (2.0 * h);
            assert!((numeric - m.column(k)).norm() < 1e-8, "column {k}");
        }
        let inv = angles_from_rotvec_jacobian(&a).unwrap();
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = 1e-6;
            let moved = angles_from_rotation(&(Rotation3::from_scaled_axis(e) * r));
            let numeric = (moved - a).map(wrap_pi) / 1e-6;
            assert!(
                (numeric - inv.column(k)).norm() < 1e-5,
                "inverse column {k}"
            );
        }
    }

    #[test]
    fn no_jacobian_at_gimbal_lock() {
        let a = Vector3::new(0.1, std::f64::consts::FRAC_PI_2, 0.0);
        assert!(angles_from_rotvec_jacobian(&a).is_none());
    }
}
