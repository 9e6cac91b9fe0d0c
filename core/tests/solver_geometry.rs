//! Geometry checks: too few points and collinear sets refused with their numbers, a weak
//! parameter warned about by name, bad input typed.

mod solver_common;

use nalgebra::{Matrix3, Vector3};
use onesite_core::solver::{
    solve, Parameter, PointPair, PointSet, SolverError, SolverOptions, SolverWarning,
};
use solver_common::{layout, pairs, paper_truth, rng};

fn line_pairs(n: usize, lateral_m: f64) -> Vec<PointPair> {
    let t = paper_truth();
    (0..n)
        .map(|i| {
            let x = i as f64 * 2.0;
            let y = if i % 2 == 0 { lateral_m } else { -lateral_m };
            let l = Vector3::new(x + 3.0, y, 1.0);
            PointPair::isotropic(format!("L{i}"), l, t.apply(&l), 1e-3, 1e-3)
        })
        .collect()
}

#[test]
fn two_points_are_refused() {
    let mut g = rng(1);
    let x_l = layout(&mut g, 2);
    let p = pairs(&paper_truth(), &x_l, 1e-3, 1e-3, &mut g);
    let err = solve(&p, &SolverOptions::default()).unwrap_err();
    assert_eq!(
        err,
        SolverError::TooFewPoints {
            found: 2,
            required: 3
        }
    );
    assert!(err.to_string().contains("2 point pairs"), "{err}");
    assert!(solve(&[], &SolverOptions::default()).is_err());
}

#[test]
fn collinear_points_are_refused_with_the_numbers() {
    let p = line_pairs(6, 0.0);
    match solve(&p, &SolverOptions::default()).unwrap_err() {
        SolverError::Collinear {
            set,
            along_spread_m,
            lateral_spread_m,
            ratio,
            threshold,
        } => {
            assert_eq!(set, PointSet::Scanner);
            assert!((along_spread_m - 3.416).abs() < 0.01, "{along_spread_m}");
            assert!(lateral_spread_m < 1e-9 && ratio < 1e-9);
            assert_eq!(threshold, 1e-3);
        }
        other => panic!("{other:?}"),
    }
    // 1 mm off a 7 m line: still refused, the message says why.
    let err = solve(&line_pairs(6, 0.001), &SolverOptions::default()).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("collinear") && text.contains("rotation about that line"),
        "{text}"
    );
}

#[test]
fn a_thin_layout_warns_about_the_weak_rotation() {
    // 2 cm off a 7 m line along x of l: solvable, but the rotation about that line is weak.
    let p = line_pairs(6, 0.02);
    let fit = solve(&p, &SolverOptions::default()).unwrap();
    let weak = fit
        .warnings
        .iter()
        .find_map(|w| match w {
            SolverWarning::WeakParameter {
                parameter,
                condition_number,
                threshold,
            } => Some((*parameter, *condition_number, *threshold)),
            _ => None,
        })
        .expect("a weak-parameter warning");
    // The line runs along x of l, which the mounting maps to about x of v (roll ~180 deg).
    let line_v = paper_truth().r_v_from_l * Vector3::x();
    let expected = Parameter::ALL[3 + line_v.abs().imax()];
    assert_eq!(weak.0, expected, "{weak:?}");
    assert!(weak.1 > weak.2);
    // A good layout does not warn.
    let mut g = rng(5);
    let x_l = layout(&mut g, 8);
    let good = solve(
        &pairs(&paper_truth(), &x_l, 1e-3, 1e-3, &mut g),
        &SolverOptions::default(),
    )
    .unwrap();
    assert!(!good
        .warnings
        .iter()
        .any(|w| matches!(w, SolverWarning::WeakParameter { .. })));
}

#[test]
fn bad_input_is_typed() {
    let mut g = rng(9);
    let x_l = layout(&mut g, 5);
    let mut p = pairs(&paper_truth(), &x_l, 1e-3, 1e-3, &mut g);
    p[2].x_v.y = f64::NAN;
    assert!(matches!(
        solve(&p, &SolverOptions::default()),
        Err(SolverError::NonFinite {
            index: 2,
            what: "x_v",
            ..
        })
    ));
    let mut p = pairs(&paper_truth(), &x_l, 1e-3, 1e-3, &mut g);
    p[3].cov_l_m2 = Matrix3::zeros();
    p[3].cov_v_m2 = Matrix3::from_diagonal(&Vector3::new(1e-6, 1e-6, -1e-6));
    match solve(&p, &SolverOptions::default()) {
        Err(SolverError::InvalidCovariance {
            index,
            min_eigenvalue_m2,
            ..
        }) => {
            assert_eq!(index, 3);
            assert!(min_eigenvalue_m2 < 0.0);
        }
        other => panic!("{other:?}"),
    }
}
