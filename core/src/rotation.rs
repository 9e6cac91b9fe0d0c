//! Rotations of the project's conventions (`../shared/reference/conventions.md`): active
//! elementary rotations, the POS attitude `r_n_from_v(roll, pitch, heading)`, the boresight
//! `r_v_from_l(omega)`, the Z-Y-X angle extraction back from a matrix, and matrix <->
//! unit quaternion (w, x, y, z).
//!
//! Every angle here is in radians. Both attitude and boresight use the same sequence,
//! `Rz(z) * Ry(y) * Rx(x)`, which is also nalgebra's `Rotation3::from_euler_angles(x, y, z)`.

use nalgebra::{Matrix3, Vector3};

/// Below this value of `cos(y)` (the middle angle of the Z-Y-X sequence, about 2e-4 arcsec from
/// +-90 deg) the first and last angles are no longer separable: the extraction sets `x = 0` and
/// puts the whole rotation about the vertical into `z`.
pub const GIMBAL_LOCK_COS: f64 = 1e-10;

/// Active rotation by `a` (rad) about x: `[[1,0,0],[0,c,-s],[0,s,c]]`.
pub fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Active rotation by `a` (rad) about y: `[[c,0,s],[0,1,0],[-s,0,c]]`.
pub fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Active rotation by `a` (rad) about z: `[[c,-s,0],[s,c,0],[0,0,1]]`.
pub fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// `Rz(z) * Ry(y) * Rx(x)` for the angles `(x, y, z)` in rad.
pub fn r_zyx(angles_rad: &Vector3<f64>) -> Matrix3<f64> {
    rz(angles_rad.z) * ry(angles_rad.y) * rx(angles_rad.x)
}

/// Vehicle (x forward, y right, z down) to local level NED, from the POS attitude in rad
/// (Tate-Bryant: heading clockwise from true north, pitch positive nose up, roll positive right
/// side down): `Rz(heading) * Ry(pitch) * Rx(roll)`.
pub fn r_n_from_v(roll_rad: f64, pitch_rad: f64, heading_rad: f64) -> Matrix3<f64> {
    rz(heading_rad) * ry(pitch_rad) * rx(roll_rad)
}

/// Scanner (SOCS) to vehicle frame from the boresight angles `omega = (omega_x, omega_y,
/// omega_z)` in rad: `Rz(omega_z) * Ry(omega_y) * Rx(omega_x)`.
pub fn r_v_from_l(omega_rad: &Vector3<f64>) -> Matrix3<f64> {
    r_zyx(omega_rad)
}

/// Wraps an angle in rad into (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * ((a + std::f64::consts::PI) / tau).floor();
    // `w` is in [-pi, pi); -pi (and anything rounding to it) becomes +pi.
    if w <= -std::f64::consts::PI {
        w + tau
    } else {
        w
    }
}

/// Wraps an angle in rad into [0, 2 pi).
pub fn wrap_two_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w >= tau {
        0.0
    } else {
        w
    }
}

/// The angles `(x, y, z)` in rad with `r = Rz(z) * Ry(y) * Rx(x)`: `x` and `z` in (-pi, pi],
/// `y` in [-pi/2, pi/2].
///
/// Near gimbal lock (`cos(y) < GIMBAL_LOCK_COS`) only `z - x` (y = +90 deg) or `z + x`
/// (y = -90 deg) is defined; the result then has `x = 0`, and `r_zyx` of it still gives back `r`.
/// `r` should be a rotation matrix (orthonormal, det +1); it is not re-orthonormalised.
pub fn zyx_angles(r: &Matrix3<f64>) -> Vector3<f64> {
    let cos_y = r[(2, 1)].hypot(r[(2, 2)]);
    let y = (-r[(2, 0)]).atan2(cos_y);
    if cos_y < GIMBAL_LOCK_COS {
        // r[(0,1)] = -sin(z -+ x) and r[(1,1)] = cos(z -+ x) for y = +-90 deg; with x = 0 both
        // reduce to -sin(z), cos(z).
        let z = (-r[(0, 1)]).atan2(r[(1, 1)]);
        return Vector3::new(0.0, y, wrap_pi(z));
    }
    let x = r[(2, 1)].atan2(r[(2, 2)]);
    let z = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(wrap_pi(x), y, wrap_pi(z))
}

/// `(roll, pitch, heading)` in rad back from `r_n_from_v` (see [`zyx_angles`]).
pub fn roll_pitch_heading(r_n_from_v: &Matrix3<f64>) -> (f64, f64, f64) {
    let a = zyx_angles(r_n_from_v);
    (a.x, a.y, a.z)
}

/// The boresight angles `omega = (omega_x, omega_y, omega_z)` in rad back from `r_v_from_l`
/// (see [`zyx_angles`]).
pub fn omega_from_r_v_from_l(r_v_from_l: &Matrix3<f64>) -> Vector3<f64> {
    zyx_angles(r_v_from_l)
}

/// The unit quaternion `[w, x, y, z]` of a rotation matrix, with `w >= 0` (Shepperd's method:
/// the largest of the four squared components is taken from the diagonal, so no division by a
/// small number). The quaternion rotates as `v' = q v q*`, i.e. the same active rotation as `r`.
pub fn quat_wxyz_from_matrix(r: &Matrix3<f64>) -> [f64; 4] {
    let t = r.trace();
    let (r00, r11, r22) = (r[(0, 0)], r[(1, 1)], r[(2, 2)]);
    let q = if t >= r00 && t >= r11 && t >= r22 {
        let s = 2.0 * (1.0 + t).sqrt();
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if r00 >= r11 && r00 >= r22 {
        let s = 2.0 * (1.0 + r00 - r11 - r22).sqrt();
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if r11 >= r22 {
        let s = 2.0 * (1.0 - r00 + r11 - r22).sqrt();
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 - r00 - r11 + r22).sqrt();
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    q.map(|c| sign * c / norm)
}

/// The rotation matrix of a quaternion `[w, x, y, z]` (normalised first; `q` and `-q` give the
/// same matrix). A zero quaternion gives NaNs.
pub fn matrix_from_quat_wxyz(q: &[f64; 4]) -> Matrix3<f64> {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|c| c / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn heading_90_sends_vehicle_x_to_east() {
        let r = r_n_from_v(0.0, 0.0, FRAC_PI_2);
        let x_n = r * Vector3::x();
        assert_abs_diff_eq!(x_n, Vector3::new(0.0, 1.0, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn positive_pitch_raises_the_nose_and_positive_roll_lowers_the_right_side() {
        // Nose up: the forward axis gets a negative down (= up) component.
        let x_n = r_n_from_v(0.0, 0.1, 0.0) * Vector3::x();
        assert!(x_n.z < 0.0 && (x_n.z + 0.1_f64.sin()).abs() < 1e-15);
        // Right side down: the right axis gets a positive down component.
        let y_n = r_n_from_v(0.1, 0.0, 0.0) * Vector3::y();
        assert!(y_n.z > 0.0 && (y_n.z - 0.1_f64.sin()).abs() < 1e-15);
    }

    #[test]
    fn elementary_rotations_are_active_and_right_handed() {
        assert_abs_diff_eq!(rz(FRAC_PI_2) * Vector3::x(), Vector3::y(), epsilon = 1e-15);
        assert_abs_diff_eq!(rx(FRAC_PI_2) * Vector3::y(), Vector3::z(), epsilon = 1e-15);
        assert_abs_diff_eq!(ry(FRAC_PI_2) * Vector3::z(), Vector3::x(), epsilon = 1e-15);
    }

    #[test]
    fn matches_nalgebra_euler_angles() {
        let a = Vector3::new(0.3, -0.7, 2.9);
        let na = nalgebra::Rotation3::from_euler_angles(a.x, a.y, a.z);
        assert_abs_diff_eq!(r_v_from_l(&a), *na.matrix(), epsilon = 1e-15);
    }

    #[test]
    fn upright_scanner_on_z_down_vehicle_is_omega_x_180() {
        let r = r_v_from_l(&Vector3::new(PI, 0.0, 0.0));
        assert_abs_diff_eq!(r * Vector3::z(), -Vector3::z(), epsilon = 1e-15);
        let back = omega_from_r_v_from_l(&r);
        assert_abs_diff_eq!(back, Vector3::new(PI, 0.0, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn wrap_pi_is_half_open_at_minus_pi() {
        assert_eq!(wrap_pi(-PI), PI);
        assert_eq!(wrap_pi(PI), PI);
        assert_abs_diff_eq!(wrap_pi(3.0 * PI), PI, epsilon = 1e-15);
        assert_abs_diff_eq!(wrap_pi(-0.5), -0.5, epsilon = 1e-15);
        assert_abs_diff_eq!(wrap_pi(2.0 * PI + 0.25), 0.25, epsilon = 1e-15);
        assert!((0.0..std::f64::consts::TAU).contains(&wrap_two_pi(-1e-300)));
        assert_abs_diff_eq!(wrap_two_pi(-0.5), 2.0 * PI - 0.5, epsilon = 1e-15);
    }

    #[test]
    fn angles_round_trip_away_from_gimbal_lock() {
        for &(x, y, z) in &[
            (0.1, 0.2, 0.3),
            (-3.0, 1.5, 3.1),
            (PI, -0.001, -PI / 3.0),
            (
                178.9429_f64.to_radians(),
                -0.096_f64.to_radians(),
                -60.1544_f64.to_radians(),
            ),
        ] {
            let a = Vector3::new(x, y, z);
            let back = zyx_angles(&r_zyx(&a));
            let expect = Vector3::new(wrap_pi(x), y, wrap_pi(z));
            assert_abs_diff_eq!(back, expect, epsilon = 1e-12);
        }
    }

    #[test]
    fn gimbal_lock_still_reproduces_the_matrix() {
        for &y in &[FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2 - 1e-12, -FRAC_PI_2 + 1e-13] {
            for &(x, z) in &[(0.4, -1.2), (-2.5, 3.0), (PI, PI)] {
                let r = r_zyx(&Vector3::new(x, y, z));
                let a = zyx_angles(&r);
                assert!(a.x > -PI && a.x <= PI && a.z > -PI && a.z <= PI);
                assert_abs_diff_eq!(r_zyx(&a), r, epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn quaternion_rotates_like_the_matrix() {
        // q v q* written out with the Hamilton product, independent of `matrix_from_quat_wxyz`.
        fn hamilton(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
            [
                a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
            ]
        }
        let v = Vector3::new(0.3, -1.1, 2.0);
        for &(x, y, z) in &[
            (0.1, 0.2, 0.3),
            (PI, 0.0, 0.0),
            (0.0, PI, 0.0),
            (0.0, 0.0, PI),
            (3.1, -1.5, -2.0),
            (PI, 0.0, PI / 2.0),
        ] {
            let r = r_zyx(&Vector3::new(x, y, z));
            let q = quat_wxyz_from_matrix(&r);
            assert!(q[0] >= 0.0);
            assert_abs_diff_eq!(q.iter().map(|c| c * c).sum::<f64>(), 1.0, epsilon = 1e-14);
            let qc = [q[0], -q[1], -q[2], -q[3]];
            let rv = hamilton(hamilton(q, [0.0, v.x, v.y, v.z]), qc);
            assert_abs_diff_eq!(Vector3::new(rv[1], rv[2], rv[3]), r * v, epsilon = 1e-13);
            assert_abs_diff_eq!(matrix_from_quat_wxyz(&q), r, epsilon = 1e-14);
            let neg = q.map(|c| -c);
            assert_abs_diff_eq!(matrix_from_quat_wxyz(&neg), r, epsilon = 1e-14);
        }
    }

    #[test]
    fn quaternion_of_a_quarter_turn_about_z() {
        let q = quat_wxyz_from_matrix(&rz(FRAC_PI_2));
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert_abs_diff_eq!(q.as_slice(), [h, 0.0, 0.0, h].as_slice(), epsilon = 1e-15);
    }

    proptest::proptest! {
        #[test]
        fn prop_angles_and_quaternion_round_trip(
            x in -PI..PI,
            y in -FRAC_PI_2..FRAC_PI_2,
            z in -PI..PI,
        ) {
            let r = r_zyx(&Vector3::new(x, y, z));
            let back = r_zyx(&zyx_angles(&r));
            proptest::prop_assert!((back - r).abs().max() < 1e-9);
            let q = quat_wxyz_from_matrix(&r);
            proptest::prop_assert!((matrix_from_quat_wxyz(&q) - r).abs().max() < 1e-14);
            if y.cos() > 1e-6 {
                let a = zyx_angles(&r);
                proptest::prop_assert!((wrap_pi(a.x - x)).abs() < 1e-9);
                proptest::prop_assert!((a.y - y).abs() < 1e-9);
                proptest::prop_assert!((wrap_pi(a.z - z)).abs() < 1e-9);
            }
        }
    }
}
