//! The calibration pipeline on test-side synthetic stops (independent of the simulator):
//! truth recovery without POS errors, honest accuracy with them, two stops at opposite
//! headings, refusals, and the written file.

mod calibrate_support;

use calibrate_support::world::{
    capture, survey, PosErrorModel, StopSetup, BORESIGHT_DEG, LEVER_ARM_M,
};
use nalgebra::{Vector3, Vector6};
use onesite::calib::{CalibrateError, Calibration, CalibrationConfig, Calibrator, StopError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn config() -> CalibrationConfig {
    CalibrationConfig::default()
}

fn solve(seed: u64, setups: &[StopSetup]) -> Result<Calibration, CalibrateError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = Calibrator::new(config(), survey(&mut rng));
    for s in setups {
        let cap = capture(s, &mut rng);
        c.add_stop(&cap.scene, &cap.pos)?;
    }
    c.solve()
}

/// Error of a solution against the truth: lever arm (m) and angles (rad).
fn error(cal: &Calibration) -> Vector6<f64> {
    let dl = cal.lever_arm_m - Vector3::from(LEVER_ARM_M);
    let da = cal.angles_rad - Vector3::from(BORESIGHT_DEG.map(f64::to_radians));
    Vector6::new(dl.x, dl.y, dl.z, da.x, da.y, da.z)
}

#[test]
fn without_pos_errors_the_truth_is_recovered_with_clutter_and_an_occluded_target() {
    let setup = StopSetup {
        clutter: true,
        occluded: vec!["T06".into()],
        ..StopSetup::default()
    };
    let mut worst = Vector6::<f64>::zeros();
    for seed in 0..20 {
        let cal = solve(seed, std::slice::from_ref(&setup)).unwrap();
        let e = error(&cal);
        worst = worst.zip_map(&e, |w, v| w.max(v.abs()));
        let t06 = cal.targets.iter().find(|t| t.id == "T06").unwrap();
        assert!(!t06.used && t06.reason.contains("not detected"));
        // 15 detected; data snooping at alpha = 0.001 may reject a point with a large
        // survey error now and then (4 sigma of the 1 mm survey noise).
        let used = cal.targets.iter().filter(|t| t.used).count();
        assert!(
            used == 15 || (used == 14 && cal.outliers == 1),
            "seed {seed}: {}",
            cal.summary()
        );
        // The clutter is rejected by the shape tests, never matched.
        assert!(cal.targets.iter().all(|t| !t.id.is_empty()));
        assert!(cal.stops[0].extraction.rejected.len() >= 4);
    }
    println!(
        "POS errors off, 20 seeds: worst lever arm error {:.2} {:.2} {:.2} mm, angles {:.4} {:.4} {:.4} deg",
        worst[0] * 1e3,
        worst[1] * 1e3,
        worst[2] * 1e3,
        worst[3].to_degrees(),
        worst[4].to_degrees(),
        worst[5].to_degrees()
    );
    for k in 0..3 {
        assert!(worst[k] < 0.002, "lever arm axis {k}: {} m", worst[k]);
        assert!(
            worst[3 + k].to_degrees() < 0.005,
            "angle {k}: {} deg",
            worst[3 + k].to_degrees()
        );
    }
}

/// Runs `seeds` calibrations; returns the RMS error per parameter and the RMS reported sigma.
fn sweep(seeds: u64, setups: &[StopSetup]) -> (Vector6<f64>, Vector6<f64>) {
    let (mut e2, mut s2) = (Vector6::<f64>::zeros(), Vector6::<f64>::zeros());
    for seed in 0..seeds {
        let cal = solve(1000 + seed, setups).unwrap();
        let e = error(&cal);
        let s = cal.accuracy_sigmas();
        for k in 0..6 {
            assert!(
                e[k].abs() <= 3.0 * s[k],
                "seed {seed} parameter {k}: error {} > 3 sigma {}",
                e[k],
                s[k]
            );
        }
        e2 += e.component_mul(&e);
        s2 += s.component_mul(&s);
    }
    let n = seeds as f64;
    ((e2 / n).map(f64::sqrt), (s2 / n).map(f64::sqrt))
}

fn with_pos_errors(heading_rad: f64) -> StopSetup {
    StopSetup {
        attitude_rad: Vector3::new(0.8f64.to_radians(), -1.2f64.to_radians(), heading_rad),
        pos: PosErrorModel {
            errors_on: true,
            ..PosErrorModel::default()
        },
        ..StopSetup::default()
    }
}

#[test]
fn with_pos_errors_the_reported_accuracy_matches_the_spread_over_seeds() {
    let (spread, sigma) = sweep(40, &[with_pos_errors(0.6)]);
    println!(
        "one stop, 40 seeds: rms error {:.5?}\n  reported sigma {:.5?}",
        spread.as_slice(),
        sigma.as_slice()
    );
    for k in 0..6 {
        let ratio = sigma[k] / spread[k];
        assert!(
            (0.7..=1.3).contains(&ratio),
            "parameter {k}: reported {} vs spread {} (ratio {ratio:.2})",
            sigma[k],
            spread[k]
        );
    }
}

#[test]
fn two_stops_at_opposite_headings_shrink_the_pos_induced_error() {
    let (spread1, sigma1) = sweep(20, &[with_pos_errors(0.6)]);
    let (spread2, sigma2) = sweep(
        20,
        &[
            with_pos_errors(0.6),
            with_pos_errors(0.6 + std::f64::consts::PI),
        ],
    );
    println!(
        "20 seeds: lever arm sigma one stop {:.4?}, two stops {:.4?}; rms error {:.4?} -> {:.4?}",
        sigma1.fixed_rows::<3>(0).into_owned().as_slice(),
        sigma2.fixed_rows::<3>(0).into_owned().as_slice(),
        spread1.fixed_rows::<3>(0).into_owned().as_slice(),
        spread2.fixed_rows::<3>(0).into_owned().as_slice()
    );
    for k in 0..3 {
        assert!(sigma2[k] < 0.8 * sigma1[k], "axis {k}");
    }
    assert!(spread2.fixed_rows::<3>(0).norm() < spread1.fixed_rows::<3>(0).norm());
}

#[test]
fn refuses_moving_unaligned_and_unlocked_stops() {
    let moving = StopSetup {
        speed_m_s: 0.5,
        ..StopSetup::default()
    };
    assert!(matches!(
        solve(1, &[moving]),
        Err(CalibrateError::Stop {
            stop: 0,
            source: StopError::Speed { .. } | StopError::Moved { .. }
        })
    ));
    // The vehicle rocked by 10 cm during the scan with a speed below the limit.
    let rocked = StopSetup {
        jump_m: 0.1,
        ..StopSetup::default()
    };
    let err = solve(1, &[rocked]).unwrap_err();
    assert!(
        matches!(
            err,
            CalibrateError::Stop {
                source: StopError::Moved { .. },
                ..
            }
        ),
        "{err}"
    );
    let unaligned = StopSetup {
        alignment: 1,
        ..StopSetup::default()
    };
    assert!(matches!(
        solve(1, &[unaligned]),
        Err(CalibrateError::Stop {
            source: StopError::NotAligned { status: 1, .. },
            ..
        })
    ));
    let unlocked = StopSetup {
        pps_locked: false,
        ..StopSetup::default()
    };
    let err = solve(1, &[unlocked]).unwrap_err();
    assert!(matches!(
        err,
        CalibrateError::Stop {
            source: StopError::ScannerNotPpsLocked { .. },
            ..
        }
    ));
    assert!(err.to_string().contains("PPS"), "{err}");
    let unsynced = StopSetup {
        time_sync: 1,
        ..StopSetup::default()
    };
    assert!(matches!(
        solve(1, &[unsynced]),
        Err(CalibrateError::Stop {
            source: StopError::TimeNotSynchronised { status: 1 },
            ..
        })
    ));
}

#[test]
fn the_written_file_reproduces_the_solution() {
    let cal = solve(3, &[StopSetup::default()]).unwrap();
    let file = cal.to_file("2026-12-12T23:00:00Z", "synthetic");
    file.check_consistency(1e-9).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calibration.toml");
    file.write_atomic(&path).unwrap();
    let back = onesite::calib::file::CalibrationFile::read(&path).unwrap();
    assert_eq!(back, file);
    let t = back.t_v_from_l();
    let x_l = Vector3::new(4.0, -2.0, 1.0);
    let x_v = cal.r_v_from_l * x_l + cal.lever_arm_m;
    let h = t * nalgebra::Vector4::new(x_l.x, x_l.y, x_l.z, 1.0);
    assert!((h.xyz() - x_v).norm() < 1e-12);
    assert_eq!(back.quality.targets_used, 16);
    assert!(back.quality.pps_locked);
    assert_eq!(back.calibration.method, "one-site");
    for k in 0..3 {
        assert!(back.uncertainty.lever_arm_sigma_m[k] >= back.uncertainty.lever_arm_precision_m[k]);
    }
    assert!(cal.summary().contains("lever arm"));
}
