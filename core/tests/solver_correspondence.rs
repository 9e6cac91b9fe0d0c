//! Automatic correspondence: shuffled sets with missing and extra points paired correctly,
//! symmetric layouts refused, impossible ones typed.

mod solver_common;

use nalgebra::Vector3;
use onesite_core::solver::{match_points, CorrespondenceError, MatchOptions, PointSet};
use rand::seq::SliceRandom;
use solver_common::{layout, noise, paper_truth, rng, rot_diff};

#[test]
fn shuffled_sets_with_missing_and_extra_points() {
    let t = paper_truth();
    let mut g = rng(8);
    let targets = layout(&mut g, 12);
    // Scanner: targets 0..10 (10, 11 not detected) plus 3 reflective clutter detections.
    let mut scan: Vec<(Option<usize>, Vector3<f64>)> = (0..10)
        .map(|i| (Some(i), targets[i] + noise(&mut g, 0.002)))
        .collect();
    for p in layout(&mut g, 3) {
        scan.push((None, p));
    }
    // Survey: targets 2..12 (0, 1 not surveyed) plus one control point far away.
    let mut survey: Vec<(Option<usize>, Vector3<f64>)> = (2..12)
        .map(|i| (Some(i), t.apply(&targets[i]) + noise(&mut g, 0.002)))
        .collect();
    survey.push((None, Vector3::new(40.0, -30.0, 2.0)));
    scan.shuffle(&mut g);
    survey.shuffle(&mut g);
    let l: Vec<_> = scan.iter().map(|s| s.1).collect();
    let v: Vec<_> = survey.iter().map(|s| s.1).collect();
    let m = match_points(&l, &v, &MatchOptions::default()).unwrap();
    // Exactly the 8 common targets, each with its true partner.
    assert_eq!(m.pairs.len(), 8, "{:?}", m.pairs);
    for &(i, a) in &m.pairs {
        assert!(
            scan[i].0.is_some() && scan[i].0 == survey[a].0,
            "{i} -> {a}"
        );
    }
    assert!(m.pairs.windows(2).all(|w| w[0].0 < w[1].0));
    assert!(rot_diff(&m.transform.r_v_from_l, &t.r_v_from_l) < 1e-3);
    assert!(m.rms_m < 0.01);
    assert!(m.confidence > 0.5, "confidence {}", m.confidence);
    assert!(m.hypotheses_tested >= 1);
}

#[test]
fn a_symmetric_layout_is_refused() {
    // A rectangle with a point over its centre: a half turn about the centre maps it to itself.
    let l = vec![
        Vector3::new(10.0, 2.0, 0.0),
        Vector3::new(10.0, -2.0, 0.0),
        Vector3::new(10.0, -2.0, 3.0),
        Vector3::new(10.0, 2.0, 3.0),
        Vector3::new(12.0, 0.0, 1.5),
    ];
    let t = paper_truth();
    let v: Vec<_> = l.iter().rev().map(|p| t.apply(p)).collect();
    match match_points(&l, &v, &MatchOptions::default()) {
        Err(CorrespondenceError::Ambiguous {
            best_matches,
            second_matches,
            ..
        }) => {
            assert_eq!((best_matches, second_matches), (5, 5));
        }
        other => panic!("{other:?}"),
    }
    // Break the symmetry with one more target: now unique.
    let mut l2 = l.clone();
    l2.push(Vector3::new(9.0, 1.0, 0.5));
    let v2: Vec<_> = l2.iter().map(|p| t.apply(p)).collect();
    let m = match_points(&l2, &v2, &MatchOptions::default()).unwrap();
    assert_eq!(m.pairs, (0..6).map(|i| (i, i)).collect::<Vec<_>>());
    assert_eq!(m.second_best_matches, 5);
    assert!(m.confidence > 0.0 && m.confidence < 0.5);
}

#[test]
fn unrelated_sets_and_small_sets_are_typed() {
    let mut g = rng(21);
    let l = layout(&mut g, 6);
    let v = layout(&mut g, 6);
    match match_points(&l, &v, &MatchOptions::default()) {
        Err(CorrespondenceError::NoMatch {
            best_matches,
            required: 4,
            ..
        }) => {
            assert!(best_matches < 4)
        }
        other => panic!("{other:?}"),
    }
    let err = match_points(&l[..3], &v, &MatchOptions::default()).unwrap_err();
    assert_eq!(
        err,
        CorrespondenceError::TooFewPoints {
            set: PointSet::Scanner,
            found: 3,
            required: 4
        }
    );
    let bad = MatchOptions {
        tolerance_m: -1.0,
        ..MatchOptions::default()
    };
    assert!(matches!(
        match_points(&l, &v, &bad),
        Err(CorrespondenceError::InvalidOption { .. })
    ));
}
