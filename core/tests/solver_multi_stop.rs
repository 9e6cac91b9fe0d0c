//! The joint multi-stop adjustment with the site's datum offset: Jacobian, identity with the
//! plain adjustment where the offset is not estimated, the separability decision, recovery of
//! the offset, snooping across stops.

mod solver_common;

use nalgebra::{Matrix3, Rotation3, SVector, Vector3};
use onesite_core::solver::{
    concatenate, heading_spread_deg, joint_point_jacobian, pos_error_covariance,
    propagate_xv_covariance, solve, solve_stops, stops_pos_covariance, DatumNotEstimated,
    DatumOptions, MultiStopOptions, StopPairs, JOINT,
};
use solver_common::site::{default_mounting, stop_pairs, three_stops, PosErrors, StopPose};
use solver_common::{rng, rot_diff};

const DATUM: [f64; 3] = [0.05, -0.04, 0.02];

/// The POS errors of `config/sim/three-stops.toml`: `position_m` per axis and the default
/// attitude errors, with the datum offset.
fn pos_errors(position_m: f64) -> PosErrors {
    PosErrors {
        position_m: [position_m; 3],
        attitude_deg: [0.005, 0.005, 0.005],
        datum_ned_m: DATUM,
    }
}

/// The three stops with 2 mm extraction and 1 mm survey noise and the shipped POS errors.
fn noisy_three_stops(seed: u64) -> Vec<StopPairs> {
    let mut r = rng(seed);
    stop_pairs(
        &default_mounting(),
        &three_stops(),
        &pos_errors(0.005),
        0.002,
        0.001,
        &mut r,
    )
}

#[test]
fn joint_jacobian_matches_numeric_differentiation() {
    let r = Rotation3::from_euler_angles(3.1, -0.4, 2.2);
    let t = Vector3::new(0.3, -1.2, 0.8);
    let x_l = Vector3::new(7.0, -3.0, 2.5);
    let r_v_from_n: Matrix3<f64> = Rotation3::from_euler_angles(0.01, -0.02, 2.4)
        .matrix()
        .transpose();
    let d0 = Vector3::new(0.05, -0.04, 0.0);
    // The model x_v = r x_l + t - r_v_from_n d, perturbed in [t; phi; d_n, d_e].
    let model = |dx: &SVector<f64, JOINT>| {
        let rr = Rotation3::from_scaled_axis(dx.fixed_rows::<3>(3).into_owned()) * r;
        let d = d0 + Vector3::new(dx[6], dx[7], 0.0);
        rr * x_l + t + dx.fixed_rows::<3>(0) - r_v_from_n * d
    };
    let a = joint_point_jacobian(&r, &x_l, &r_v_from_n);
    let h = 1e-6;
    for k in 0..JOINT {
        let mut e = SVector::<f64, JOINT>::zeros();
        e[k] = h;
        let numeric = (model(&e) - model(&(-e))) / (2.0 * h);
        assert!(
            (numeric - a.column(k)).norm() < 1e-8,
            "column {k}: numeric {} analytic {}",
            numeric.transpose(),
            a.column(k).transpose()
        );
    }
}

#[test]
fn one_stop_is_identical_to_solve() {
    let mut r = rng(11);
    let stops = stop_pairs(
        &default_mounting(),
        &three_stops()[..1],
        &pos_errors(0.005),
        0.002,
        0.001,
        &mut r,
    );
    let options = MultiStopOptions {
        datum: DatumOptions {
            vertical_prior_sigma_m: 0.0,
            ..DatumOptions::default()
        },
        ..MultiStopOptions::default()
    };
    let joint = solve_stops(&stops, &options).unwrap();
    let pairs = &stops[0].pairs;
    let plain = solve(pairs, &options.solver).unwrap();
    assert_eq!(joint.fit, plain);
    let x_v: Vec<Vector3<f64>> = pairs.iter().map(|p| p.x_v).collect();
    let c = pos_error_covariance(&x_v, &stops[0].pos);
    assert_eq!(
        joint.pos_covariance,
        propagate_xv_covariance(&plain, pairs, &c).unwrap()
    );
    assert_eq!(joint.datum_prior_covariance.rotvec.norm(), 0.0);
    assert_eq!(
        joint.datum.not_estimated,
        Some(DatumNotEstimated::TooFewStops { stops: 1 })
    );
    assert_eq!(joint.datum.offset_ned_m, Vector3::zeros());
    assert_eq!(joint.stops.len(), 1);
    assert_eq!(joint.stops[0].targets, pairs.len());
    assert_eq!(joint.stops[0].targets_used, pairs.len());
    assert!((joint.stops[0].residual_rms_m - plain.rms_m).abs() < 1e-15);

    // The vertical prior adds (nearly) its variance to the lever arm's z accuracy, and leaves
    // the estimate alone.
    let with_prior = solve_stops(&stops, &MultiStopOptions::default()).unwrap();
    assert_eq!(with_prior.fit, plain);
    let added = with_prior.accuracy_covariance().unwrap() - joint.accuracy_covariance().unwrap();
    let prior = 0.02_f64.powi(2);
    assert!(
        (added[(2, 2)] - prior).abs() < 0.01 * prior,
        "z variance added {} m^2, prior {prior} m^2",
        added[(2, 2)]
    );
    assert!(added[(0, 0)] < 0.01 * prior && added[(1, 1)] < 0.01 * prior);
    assert_eq!(with_prior.datum.accuracy_sigmas_m()[2], 0.02);
}

#[test]
fn two_stops_at_one_heading_are_the_plain_adjustment() {
    let poses = [
        StopPose {
            p_ned_m: [-2.0, -2.0, -0.8],
            heading_deg: 90.0,
        },
        StopPose {
            p_ned_m: [3.0, 1.0, -0.8],
            heading_deg: 100.0,
        },
    ];
    let mut r = rng(5);
    let stops = stop_pairs(
        &default_mounting(),
        &poses,
        &pos_errors(0.005),
        0.002,
        0.001,
        &mut r,
    );
    let options = MultiStopOptions::default();
    let joint = solve_stops(&stops, &options).unwrap();
    let pairs = concatenate(&stops);
    let plain = solve(&pairs, &options.solver).unwrap();
    assert_eq!(joint.fit, plain);
    match joint.datum.not_estimated {
        Some(DatumNotEstimated::HeadingSpread {
            spread_deg,
            min_deg,
        }) => {
            assert!((spread_deg - 10.0).abs() < 0.1, "spread {spread_deg}");
            assert_eq!(min_deg, 60.0);
        }
        other => panic!("expected the heading spread as the reason, got {other:?}"),
    }
    // The POS errors propagate exactly as over the concatenation.
    let c = stops_pos_covariance(&stops);
    let x_v: Vec<Vector3<f64>> = stops[1].pairs.iter().map(|p| p.x_v).collect();
    let n0 = 3 * stops[0].pairs.len();
    assert_eq!(
        c.view((n0, n0), (3 * x_v.len(), 3 * x_v.len())),
        pos_error_covariance(&x_v, &stops[1].pos)
    );
    assert_eq!(c[(0, n0)], 0.0);
    assert_eq!(
        joint.pos_covariance,
        propagate_xv_covariance(&plain, &pairs, &c).unwrap()
    );
    let text = joint.datum.not_estimated.unwrap().to_string();
    assert!(
        text.contains("10.0 deg") && text.contains("60.0 deg"),
        "{text}"
    );
}

#[test]
fn three_stops_recover_the_datum_offset_without_noise() {
    let mut r = rng(1);
    let pos = PosErrors {
        position_m: [0.0; 3],
        attitude_deg: [0.0; 3],
        datum_ned_m: DATUM,
    };
    let stops = stop_pairs(
        &default_mounting(),
        &three_stops(),
        &pos,
        1e-6,
        1e-6,
        &mut r,
    );
    let joint = solve_stops(&stops, &MultiStopOptions::default()).unwrap();
    assert!(joint.datum.estimated(), "{:?}", joint.datum.not_estimated);
    let truth = default_mounting();
    let d = joint.datum.offset_ned_m;
    assert!(
        (d.xy() - Vector3::from(DATUM).xy()).norm() < 1e-5,
        "datum {}",
        d.transpose()
    );
    assert_eq!(d.z, 0.0);
    // The vertical offset is not separable: it lands in the lever arm (x_v = ... - r_v_from_n
    // d), the same at every heading for the same roll and pitch.
    let expected = truth.translation_m - stops[0].r_v_from_n() * Vector3::new(0.0, 0.0, DATUM[2]);
    let lever = joint.fit.lever_arm_m;
    assert!(
        (lever - expected).norm() < 1e-5,
        "lever arm {} expected {}",
        lever.transpose(),
        expected.transpose()
    );
    assert!(rot_diff(&joint.fit.r_v_from_l, &truth.r_v_from_l) < 1e-6);
    assert_eq!(joint.fit.dof, 3 * 33 - 8);
    assert!((joint.datum.heading_spread_deg - 120.0).abs() < 1e-9);
    assert!(joint.datum.condition_number.is_finite());
    // The plain adjustment of the same pairs absorbs the offset and fits badly.
    let plain = solve(&concatenate(&stops), &MultiStopOptions::default().solver).unwrap();
    assert!(plain.rms_m > 100.0 * joint.fit.rms_m.max(1e-6));
}

#[test]
fn separability_is_decided_by_spread_condition_and_sigma() {
    let stops = noisy_three_stops(2);
    let with = |datum: DatumOptions| {
        solve_stops(
            &stops,
            &MultiStopOptions {
                datum,
                ..MultiStopOptions::default()
            },
        )
        .unwrap()
    };
    let default = with(DatumOptions::default());
    assert!(default.datum.estimated());
    let cond = default.datum.condition_number;

    let spread = with(DatumOptions {
        min_heading_spread_deg: 121.0,
        ..DatumOptions::default()
    });
    assert!(matches!(
        spread.datum.not_estimated,
        Some(DatumNotEstimated::HeadingSpread { .. })
    ));
    let ill = with(DatumOptions {
        max_condition: cond * 0.99,
        ..DatumOptions::default()
    });
    assert_eq!(
        ill.datum.not_estimated,
        Some(DatumNotEstimated::IllConditioned {
            condition_number: cond,
            max: cond * 0.99
        })
    );
    let sigma = default.datum.accuracy_sigmas_m().xy().max();
    let uncertain = with(DatumOptions {
        max_sigma_m: sigma * 0.5,
        ..DatumOptions::default()
    });
    assert!(matches!(
        uncertain.datum.not_estimated,
        Some(DatumNotEstimated::TooUncertain { .. })
    ));
    let off = with(DatumOptions {
        estimate_horizontal: false,
        ..DatumOptions::default()
    });
    assert_eq!(off.datum.not_estimated, Some(DatumNotEstimated::Disabled));
    // Every refusal is the plain adjustment.
    let plain = solve(&concatenate(&stops), &MultiStopOptions::default().solver).unwrap();
    for refused in [&spread, &ill, &uncertain, &off] {
        assert_eq!(refused.fit, plain);
        assert_eq!(refused.datum.offset_ned_m, Vector3::zeros());
    }
    assert!(solve_stops(
        &stops,
        &MultiStopOptions {
            datum: DatumOptions {
                vertical_prior_sigma_m: -1.0,
                ..DatumOptions::default()
            },
            ..MultiStopOptions::default()
        }
    )
    .is_err());
}

#[test]
fn heading_spread_wraps() {
    let deg = |v: &[f64]| -> Vec<f64> { v.iter().map(|d| d.to_radians()).collect() };
    assert!((heading_spread_deg(&deg(&[350.0, 10.0])) - 20.0).abs() < 1e-9);
    assert!((heading_spread_deg(&deg(&[0.0, 120.0, 240.0])) - 120.0).abs() < 1e-9);
    assert!((heading_spread_deg(&deg(&[0.0, 180.0])) - 180.0).abs() < 1e-9);
    assert_eq!(heading_spread_deg(&deg(&[42.0])), 0.0);
}

#[test]
fn snooping_removes_a_bad_target_of_one_stop_with_the_datum_estimated() {
    let mut stops = noisy_three_stops(3);
    stops[1].pairs[4].x_v += Vector3::new(0.0, 0.06, 0.0);
    let joint = solve_stops(&stops, &MultiStopOptions::default()).unwrap();
    assert!(joint.datum.estimated());
    let removed: Vec<usize> = joint.fit.outliers.iter().map(|o| o.index).collect();
    assert_eq!(removed, vec![11 + 4]);
    assert_eq!(joint.stops[1].targets_used, 10);
    assert_eq!(joint.stops[0].targets_used, 11);
    assert_eq!(joint.stops[1].first_pair, 11);
}

/// Sample standard deviation.
fn spread(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The study at core level: 30 seeds, three stops 120 deg apart, datum 5/-4/2 cm,
/// per-stop POS errors of 5 mm (and 0.005 deg on each attitude axis) reported as such. Prints the
/// figures and checks the goals.
#[test]
fn study_three_stops_thirty_seeds() {
    let truth = default_mounting();
    let angles_truth = onesite_core::solver::angles_from_rotation(&truth.r_v_from_l);
    let n: u64 = 30;
    let mut lever_err = vec![Vec::new(); 3];
    let mut angle_err = vec![Vec::new(); 3];
    let mut datum_err = vec![Vec::new(); 2];
    let mut sig = vec![Vec::new(); 8];
    let mut single_h = Vec::new();
    let mut outside_3sigma = 0;
    let mut worst_ratio: f64 = 0.0;
    let mut outliers = 0;
    for seed in 0..n {
        let mut r = rng(1000 + seed);
        let stops = stop_pairs(
            &truth,
            &three_stops(),
            &pos_errors(0.005),
            0.002,
            0.001,
            &mut r,
        );
        let joint = solve_stops(&stops, &MultiStopOptions::default()).unwrap();
        outliers += joint.fit.outliers.len();
        assert!(
            joint.datum.estimated(),
            "seed {seed}: {:?}",
            joint.datum.not_estimated
        );
        let s = joint.accuracy_sigmas();
        let ds = joint.datum.accuracy_sigmas_m();
        // The lever arm's z truth includes the vertical offset (never separable; its sigma
        // carries the prior).
        let lever_truth = truth.translation_m - Vector3::new(0.0, 0.0, DATUM[2]);
        let dl = joint.fit.lever_arm_m - truth.translation_m;
        let dlz = joint.fit.lever_arm_m - lever_truth;
        let da = (joint.fit.angles_rad - angles_truth).map(onesite_core::solver::wrap_pi);
        let dd = joint.datum.offset_ned_m - Vector3::from(DATUM);
        let errors = [dl.x, dl.y, dl.z, da.x, da.y, da.z, dd.x, dd.y];
        let sigmas = [s[0], s[1], s[2], s[3], s[4], s[5], ds[0], ds[1]];
        for k in 0..8 {
            let ratio = errors[k].abs() / sigmas[k];
            worst_ratio = worst_ratio.max(ratio);
            if ratio > 3.0 {
                outside_3sigma += 1;
            }
            sig[k].push(sigmas[k]);
        }
        for k in 0..3 {
            lever_err[k].push(if k == 2 { dlz.z } else { dl[k] });
            angle_err[k].push(da[k].to_degrees());
        }
        datum_err[0].push(dd.x);
        datum_err[1].push(dd.y);
        // One stop alone takes the whole horizontal offset into the lever arm.
        let single = solve_stops(&stops[..1], &MultiStopOptions::default()).unwrap();
        single_h.push((single.fit.lever_arm_m - truth.translation_m).xy().norm());
    }
    let lever_h_rms = (rms(&lever_err[0]).powi(2) + rms(&lever_err[1]).powi(2)).sqrt();
    let angle_rms: Vec<f64> = angle_err.iter().map(|v| rms(v)).collect();
    let datum_h_rms = (rms(&datum_err[0]).powi(2) + rms(&datum_err[1]).powi(2)).sqrt();
    let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "three stops, 30 seeds: horizontal lever arm error RMS {:.2} mm",
        lever_h_rms * 1e3
    );
    println!(
        "lever arm RMS x {:.2} y {:.2} z(vs truth - d_down) {:.2} mm",
        rms(&lever_err[0]) * 1e3,
        rms(&lever_err[1]) * 1e3,
        rms(&lever_err[2]) * 1e3
    );
    println!(
        "boresight RMS omega_x {:.4} omega_y {:.4} omega_z {:.4} deg",
        angle_rms[0], angle_rms[1], angle_rms[2]
    );
    println!(
        "datum horizontal error RMS {:.2} mm (north {:.2}, east {:.2})",
        datum_h_rms * 1e3,
        rms(&datum_err[0]) * 1e3,
        rms(&datum_err[1]) * 1e3
    );
    println!(
        "single stop horizontal lever arm error mean {:.1} mm",
        mean(&single_h) * 1e3
    );
    let names = ["lx", "ly", "lz", "ox", "oy", "oz", "dn", "de"];
    let spreads = [
        spread(&lever_err[0]),
        spread(&lever_err[1]),
        spread(&lever_err[2]),
        spread(&angle_err[0]).to_radians(),
        spread(&angle_err[1]).to_radians(),
        spread(&angle_err[2]).to_radians(),
        spread(&datum_err[0]),
        spread(&datum_err[1]),
    ];
    for k in 0..8 {
        println!(
            "{}: mean reported sigma {:.3e} / spread over seeds {:.3e} = {:.3}",
            names[k],
            mean(&sig[k]),
            spreads[k],
            mean(&sig[k]) / spreads[k]
        );
    }
    println!("good targets removed by snooping: {outliers} of {}", 33 * n);
    println!(
        "parameters outside 3 sigma: {outside_3sigma} of {}; worst |error|/sigma {worst_ratio:.2}",
        8 * n
    );
    assert!(
        lever_h_rms <= 0.005,
        "horizontal lever arm RMS {lever_h_rms}"
    );
    assert!(datum_h_rms <= 0.005, "datum RMS {datum_h_rms}");
    // The boresight: omega_z cannot beat the heading error over sqrt(3 stops), 0.0029 deg.
    for (k, a) in angle_rms.iter().enumerate() {
        assert!(*a <= 0.005, "boresight {k}: {a} deg RMS");
    }
    assert!(
        mean(&single_h) > 0.03,
        "a single stop should take the offset"
    );
    assert!(outside_3sigma <= 2, "{outside_3sigma} outside 3 sigma");
    // Reported sigmas against the spread, but the lever arm's z: its sigma carries the vertical
    // prior, a constant over the seeds (the offset's 2 cm down). 30 seeds know a spread to
    // about 13 % (one standard error): the band is +-2.5 of them.
    for k in (0..8).filter(|&k| k != 2) {
        let ratio = mean(&sig[k]) / spreads[k];
        assert!(
            (0.67..=1.33).contains(&ratio),
            "{}: sigma / spread {ratio}",
            names[k]
        );
    }
    assert!(outliers <= n as usize, "{outliers} good targets removed");
}
