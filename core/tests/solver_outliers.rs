//! Data snooping: planted outliers found by id with their numbers; clean data left alone.

mod solver_common;

use nalgebra::Vector3;
use onesite_core::solver::{
    chi2_quantile, f_quantile, solve, SolverError, SolverOptions, SolverWarning, TestVariance,
};
use solver_common::{layout, pairs, paper_truth, rng};

#[test]
fn planted_outliers_are_found_by_id() {
    let t = paper_truth();
    let mut g = rng(42);
    let x_l = layout(&mut g, 12);
    let mut p = pairs(&t, &x_l, 1e-3, 1e-3, &mut g);
    p[4].x_v += Vector3::new(0.05, -0.02, 0.0); // a wrong survey shot, 5.4 cm
    p[9].x_l += Vector3::new(0.0, 0.0, 0.025); // a bad target centre, 2.5 cm
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    let ids: Vec<&str> = fit.outliers.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ids, ["T4", "T9"], "{:#?}", fit.outliers);
    let first = &fit.outliers[0];
    assert_eq!(first.index, 4);
    assert_eq!(first.round, 1);
    assert_eq!(first.dof, 3);
    assert!((first.critical_value - chi2_quantile(0.999, 3)).abs() < 1e-9);
    assert!(first.statistic > first.critical_value);
    assert!(first.residual_m.norm() > 0.02);
    assert!(first.reason().contains("T = "), "{}", first.reason());
    // The final solution is clean again: the truth within a few mm.
    assert!((fit.lever_arm_m - t.translation_m).norm() < 0.005);
    assert_eq!(fit.used_indices.len(), 10);
    assert!(!fit.points[4].used && !fit.points[9].used && fit.points[0].used);
    // A removed point still gets its residual against the final fit.
    let r4 = fit.points[4].residual_m;
    assert!(
        (r4 - Vector3::new(0.05, -0.02, 0.0)).norm() < 0.01,
        "{r4:?}"
    );
    assert!(fit.points[4].statistic > 100.0);
    assert!(fit.sigma0 < 1.5, "sigma0 {}", fit.sigma0);
}

#[test]
fn clean_data_keeps_every_point() {
    let t = paper_truth();
    let mut g = rng(43);
    let x_l = layout(&mut g, 15);
    let p = pairs(&t, &x_l, 1e-3, 1e-3, &mut g);
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    assert!(fit.outliers.is_empty(), "{:#?}", fit.outliers);
    assert!(!fit
        .warnings
        .iter()
        .any(|w| matches!(w, SolverWarning::GlobalTestFailed { .. })));
    // Redundancy numbers sum to the degrees of freedom.
    let r: f64 = fit.points.iter().map(|q| q.redundancy).sum();
    assert!((r - fit.dof as f64).abs() < 1e-9, "{r}");
}

#[test]
fn snooping_limits_are_respected() {
    let t = paper_truth();
    let mut g = rng(44);
    let x_l = layout(&mut g, 10);
    let mut p = pairs(&t, &x_l, 1e-3, 1e-3, &mut g);
    p[1].x_v.x += 0.1;
    p[2].x_v.y -= 0.08;
    let one = SolverOptions {
        max_outliers: Some(1),
        ..SolverOptions::default()
    };
    let fit = solve(&p, &one).unwrap();
    assert_eq!(fit.outliers.len(), 1);
    assert_eq!(fit.outliers[0].id, "T1");
    let off = SolverOptions {
        snooping: false,
        ..SolverOptions::default()
    };
    let fit = solve(&p, &off).unwrap();
    assert!(fit.outliers.is_empty());
    // Left in, the blunders show in the global test.
    assert!(fit
        .warnings
        .iter()
        .any(|w| matches!(w, SolverWarning::GlobalTestFailed { variance_factor, .. } if *variance_factor > 10.0)));
    let bad = SolverOptions {
        alpha: 1.5,
        ..SolverOptions::default()
    };
    assert!(matches!(
        solve(&p, &bad),
        Err(SolverError::InvalidOption { name: "alpha", .. })
    ));
}

#[test]
fn snooping_never_goes_below_three_points() {
    let t = paper_truth();
    let mut g = rng(45);
    let x_l = layout(&mut g, 4);
    let mut p = pairs(&t, &x_l, 1e-3, 1e-3, &mut g);
    p[0].x_v.z += 0.3;
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    assert!(fit.used_indices.len() >= 3);
    assert!(fit.outliers.len() <= 1);
}

#[test]
fn estimated_variance_copes_with_optimistic_sigmas() {
    // Stated 1 mm per side, actual 4 mm, one 6 cm blunder: the a-priori test rejects good
    // points as well; the F test with the estimated variance factor finds only the blunder.
    let t = paper_truth();
    let mut g = rng(46);
    let x_l = layout(&mut g, 12);
    let mut p = pairs(&t, &x_l, 4e-3, 4e-3, &mut g);
    for q in &mut p {
        q.cov_l_m2 /= 16.0;
        q.cov_v_m2 /= 16.0;
    }
    p[7].x_v += Vector3::new(0.0, 0.06, 0.0);
    let a_priori = solve(&p, &SolverOptions::default()).unwrap();
    assert!(a_priori.outliers.len() > 1, "{:#?}", a_priori.outliers);
    let estimated = SolverOptions {
        test_variance: TestVariance::Estimated,
        ..SolverOptions::default()
    };
    let fit = solve(&p, &estimated).unwrap();
    let ids: Vec<&str> = fit.outliers.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ids, ["T7"], "{:#?}", fit.outliers);
    let o = &fit.outliers[0];
    assert_eq!(
        (o.test, o.dof, o.dof_denominator),
        (TestVariance::Estimated, 3, 27)
    );
    assert!((o.critical_value - f_quantile(0.999, 3, 27)).abs() < 1e-9);
    assert!(o.reason().contains("F(3, 27"), "{}", o.reason());
    assert!(
        fit.sigma0 > 2.0 && fit.sigma0 < 6.0,
        "sigma0 {}",
        fit.sigma0
    );
}
