//! Known truths recovered: exactly without noise (every awkward rotation included), and the
//! weighted refinement agreeing with the closed forms where they are the optimum.

mod solver_common;

use nalgebra::{Matrix3, Rotation3, Vector3};
use onesite_core::solver::{
    angles_from_rotation, horn_fit, solve, wrap_pi, PointPair, SolverOptions, SolverWarning,
};
use solver_common::{layout, pairs, paper_truth, rng, rot_diff, truth};

fn assert_exact(angles_deg: [f64; 3], lever: [f64; 3]) {
    let t = truth(angles_deg, lever);
    let mut g = rng(7);
    let x_l = layout(&mut g, 8);
    let p = pairs(&t, &x_l, 0.0, 0.0, &mut g);
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    assert!(
        rot_diff(&fit.r_v_from_l, &t.r_v_from_l) < 1e-9,
        "{angles_deg:?}: rotation off by {}",
        rot_diff(&fit.r_v_from_l, &t.r_v_from_l)
    );
    assert!(
        (fit.lever_arm_m - t.translation_m).norm() < 1e-9,
        "{angles_deg:?}: lever arm {:?}",
        fit.lever_arm_m
    );
    assert!(fit.rms_m < 1e-9 && fit.outliers.is_empty());
    // The angles reproduce the matrix and sit in (-pi, pi].
    let back =
        Rotation3::from_euler_angles(fit.angles_rad[0], fit.angles_rad[1], fit.angles_rad[2]);
    assert!(rot_diff(&back, &fit.r_v_from_l) < 1e-9);
    for a in fit.angles_rad.iter() {
        assert!(*a > -std::f64::consts::PI && *a <= std::f64::consts::PI);
    }
}

#[test]
fn exact_recovery_without_noise() {
    let t = paper_truth();
    let mut g = rng(1);
    let x_l = layout(&mut g, 9);
    let p = pairs(&t, &x_l, 0.0, 0.0, &mut g);
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    let expect = Vector3::new(178.9429f64, -0.0960, -60.1544);
    assert!(
        (fit.angles_deg() - expect).norm() < 1e-9,
        "{:?}",
        fit.angles_deg()
    );
    assert!((fit.lever_arm_m - t.translation_m).norm() < 1e-9);
    assert_eq!(fit.dof, 3 * 9 - 6);
    assert_eq!(fit.used_indices.len(), 9);
    // Quaternion and matrix say the same thing.
    assert!(rot_diff(&fit.quaternion().to_rotation_matrix(), &fit.r_v_from_l) < 1e-12);
}

#[test]
fn near_half_turns_about_each_axis() {
    for angles in [
        [180.0, 0.0, 0.0],
        [179.9999, 0.0, 0.0],
        [-179.9999, 0.3, -0.2],
        [0.0, 0.0, 180.0],
        [0.0, 0.0, -179.99],
        [0.0, 179.9, 0.0], // omega_y beyond 90: comes back as another angle triple, same matrix
        [180.0, 0.0, 180.0], // = half turn about y
        [90.0, 0.0, 180.0],
    ] {
        assert_exact(angles, [-1.3787, 0.3238, 0.3745]);
    }
}

#[test]
fn gimbal_lock_and_its_neighbourhood() {
    for angles in [
        [30.0, 90.0, 0.0],
        [-120.0, -90.0, 45.0],
        [10.0, 89.9999, -20.0],
        [179.0, -89.99, 60.0],
    ] {
        assert_exact(angles, [0.5, -0.2, 1.1]);
    }
    let t = truth([30.0, 90.0, 0.0], [0.0, 0.0, 0.0]);
    let mut g = rng(3);
    let x_l = layout(&mut g, 6);
    let p = pairs(&t, &x_l, 0.0, 0.0, &mut g);
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    assert!(fit
        .warnings
        .iter()
        .any(|w| matches!(w, SolverWarning::NearGimbalLock { .. })));
    // The rotation-vector covariance stays finite there, whatever the angles do.
    assert!(fit.covariance_rotvec_unscaled.iter().all(|v| v.is_finite()));
}

/// Kabsch through the SVD with the reflection fix: an estimator independent of Horn's.
fn kabsch(l: &[Vector3<f64>], v: &[Vector3<f64>]) -> (Rotation3<f64>, Vector3<f64>) {
    let n = l.len() as f64;
    let cl = l.iter().sum::<Vector3<f64>>() / n;
    let cv = v.iter().sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = l
        .iter()
        .zip(v)
        .map(|(a, b)| (b - cv) * (a - cl).transpose())
        .sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    let r = Rotation3::from_matrix_unchecked(r);
    (r, cv - r * cl)
}

#[test]
fn equal_weights_reproduce_the_closed_forms() {
    let t = paper_truth();
    let mut g = rng(11);
    let x_l = layout(&mut g, 7);
    let p = pairs(&t, &x_l, 0.002, 0.002, &mut g);
    let fit = solve(
        &p,
        &SolverOptions {
            snooping: false,
            ..SolverOptions::default()
        },
    )
    .unwrap();
    let l: Vec<_> = p.iter().map(|q| q.x_l).collect();
    let v: Vec<_> = p.iter().map(|q| q.x_v).collect();
    let horn = horn_fit(&l, &v, &[1.0; 7]).unwrap();
    let (r_k, t_k) = kabsch(&l, &v);
    assert!(rot_diff(&fit.r_v_from_l, &horn.r_v_from_l) < 1e-9);
    assert!((fit.lever_arm_m - horn.translation_m).norm() < 1e-9);
    assert!(rot_diff(&fit.r_v_from_l, &r_k) < 1e-9);
    assert!((fit.lever_arm_m - t_k).norm() < 1e-9);
    // Noisy, so not the truth, but close.
    assert!((fit.lever_arm_m - t.translation_m).norm() < 0.02);
    assert!(fit.rms_m > 1e-4);
}

#[test]
fn full_weights_minimise_the_weighted_objective() {
    // Anisotropic covariances: the weighted optimum differs from Horn, and no small move of
    // the six parameters lowers v^T W v.
    let t = truth([3.0, -2.0, 100.0], [1.0, 0.5, -0.7]);
    let mut g = rng(5);
    let x_l = layout(&mut g, 8);
    let mut p = pairs(&t, &x_l, 0.003, 0.001, &mut g);
    for (i, q) in p.iter_mut().enumerate() {
        let d = q.x_l.normalize();
        // Range direction 10x worse than across.
        q.cov_l_m2 = Matrix3::identity() * 1e-6 + d * d.transpose() * (1e-4 * (1.0 + i as f64));
    }
    let fit = solve(
        &p,
        &SolverOptions {
            snooping: false,
            ..SolverOptions::default()
        },
    )
    .unwrap();
    let objective = |r: &Rotation3<f64>, tr: &Vector3<f64>| -> f64 {
        p.iter()
            .map(|q: &PointPair| {
                let c = r.matrix() * q.cov_l_m2 * r.matrix().transpose() + q.cov_v_m2;
                let v = q.x_v - (r * q.x_l + tr);
                (v.transpose() * c.try_inverse().unwrap() * v)[0]
            })
            .sum()
    };
    let best = objective(&fit.r_v_from_l, &fit.lever_arm_m);
    assert!((best - fit.sigma0.powi(2) * fit.dof as f64).abs() < 1e-9 * best.max(1.0));
    for k in 0..6 {
        for s in [-1.0, 1.0] {
            let mut r = fit.r_v_from_l;
            let mut tr = fit.lever_arm_m;
            if k < 3 {
                tr[k] += s * 1e-4;
            } else {
                let mut e = Vector3::zeros();
                e[k - 3] = s * 1e-5;
                r = Rotation3::from_scaled_axis(e) * r;
            }
            assert!(objective(&r, &tr) > best, "parameter {k} sign {s}");
        }
    }
    let horn = horn_fit(
        &p.iter().map(|q| q.x_l).collect::<Vec<_>>(),
        &p.iter().map(|q| q.x_v).collect::<Vec<_>>(),
        &[1.0; 8],
    )
    .unwrap();
    assert!(objective(&horn.r_v_from_l, &horn.translation_m) > best);
}

#[test]
fn angles_of_the_fit_are_the_conventions_angles() {
    let r = Rotation3::from_euler_angles(0.1, 0.2, 0.3);
    let m = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), 0.2)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.1);
    assert!(rot_diff(&r, &m) < 1e-15);
    let a = angles_from_rotation(&m);
    assert!((a - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-14);
    assert!((wrap_pi(-std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-15);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Any rotation (uniform over the sphere of unit quaternions, so half turns and gimbal
    /// lock neighbourhoods included) and lever arm is recovered exactly without noise.
    #[test]
    fn any_rotation_is_recovered(
        q in proptest::array::uniform4(-1.0f64..1.0),
        lever in proptest::array::uniform3(-3.0f64..3.0),
        seed in 0u64..1000,
    ) {
        let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
        proptest::prop_assume!(quat.norm() > 0.1);
        let r = nalgebra::UnitQuaternion::from_quaternion(quat).to_rotation_matrix();
        let t = onesite_core::solver::RigidTransform {
            r_v_from_l: r,
            translation_m: Vector3::from(lever),
        };
        let mut g = rng(seed);
        let x_l = layout(&mut g, 5);
        let p = pairs(&t, &x_l, 0.0, 0.0, &mut g);
        let fit = solve(&p, &SolverOptions::default()).unwrap();
        proptest::prop_assert!(rot_diff(&fit.r_v_from_l, &r) < 1e-9);
        proptest::prop_assert!((fit.lever_arm_m - t.translation_m).norm() < 1e-9);
        let back = angles_from_rotation(&fit.r_v_from_l);
        let rr = Rotation3::from_euler_angles(back[0], back[1], back[2]);
        proptest::prop_assert!(rot_diff(&rr, &r) < 1e-9);
    }
}
