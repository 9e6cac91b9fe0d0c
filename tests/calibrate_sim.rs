//! The whole calibration on `onesite-sim` captures (in memory): RXP scene through the scan
//! decoder and the scene buffer, POS recording through the Group decoder, the site's exact
//! target coordinates, against the simulator's truth. The coarse `small` scenario (0.1 deg
//! steps, clutter, occluded targets) keeps most of this fast; the 0.04 deg `default` scenario
//! (13.5 M shots, a 437 MB stream held in memory) is the accuracy run, about 10 s.

use std::path::Path;

use nalgebra::{Vector3, Vector6};
use onesite::calib::pos_input::pos_records_from_bytes;
use onesite::calib::scene_rxp::read_scene;
use onesite::calib::{
    calibrate_stop, read_survey_csv, Calibration, CalibrationConfig, SceneBufferConfig,
};
use onesite::scan::ScanConfig;
use onesite::timetag::TimeLabel;
use onesite_sim::capture::capture;
use onesite_sim::Scenario;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/sim")
        .join(name);
    Scenario::from_file(&p).unwrap()
}

/// Runs the capture and the calibration; returns the calibration and the truth error
/// `[lever arm (m); angles (rad)]`.
fn run(sc: &Scenario, seed: u64) -> (Calibration, Vector6<f64>) {
    let cap = capture(sc, seed).unwrap();
    let (pos, stats) = pos_records_from_bytes(&cap.pos_bin, None).unwrap();
    let week = stats.week.unwrap();
    let config = CalibrationConfig::default();
    let scan = ScanConfig {
        label: TimeLabel::GpsWeek { week },
        ..ScanConfig::default()
    };
    let buffer = SceneBufferConfig {
        threshold: config.extract.threshold,
        max_kept_points: 1_000_000,
    };
    let read = read_scene(&cap.scan_rxp[..], scan, buffer, |_| {}).unwrap();
    let (scene, errors) = (read.scene, read.decode_errors);
    assert_eq!(errors, 0);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("targets.csv");
    std::fs::write(&csv, &cap.targets_ecef_csv).unwrap();
    let survey = read_survey_csv(&csv, 0.001).unwrap();
    let cal = calibrate_stop(&scene, &pos, survey, config).unwrap();
    let m = &cap.truth.mounting;
    let dl = cal.lever_arm_m - Vector3::from(m.lever_arm_m);
    let da = cal.angles_rad - Vector3::from(m.boresight_deg.map(f64::to_radians));
    (cal, Vector6::new(dl.x, dl.y, dl.z, da.x, da.y, da.z))
}

fn print(label: &str, cal: &Calibration, e: &Vector6<f64>) {
    let acc = cal.accuracy_sigmas();
    let pre = cal.precision_sigmas();
    println!(
        "{label}: error lever arm {:.1} {:.1} {:.1} mm, angles {:.4} {:.4} {:.4} deg; \
         precision {:.1} {:.1} {:.1} mm {:.4} {:.4} {:.4} deg; accuracy {:.1} {:.1} {:.1} mm",
        e[0] * 1e3,
        e[1] * 1e3,
        e[2] * 1e3,
        e[3].to_degrees(),
        e[4].to_degrees(),
        e[5].to_degrees(),
        pre[0] * 1e3,
        pre[1] * 1e3,
        pre[2] * 1e3,
        pre[3].to_degrees(),
        pre[4].to_degrees(),
        pre[5].to_degrees(),
        acc[0] * 1e3,
        acc[1] * 1e3,
        acc[2] * 1e3,
    );
    print!("{}", cal.summary());
}

#[test]
fn coarse_site_with_clutter_without_pos_errors_is_within_its_precision() {
    let mut sc = scenario("small.toml");
    sc.pos.stop_position_sigma_m = [0.0; 3];
    sc.pos.stop_attitude_sigma_deg = [0.0; 3];
    let (cal, e) = run(&sc, 1);
    print("small, POS errors off", &cal, &e);
    let pre = cal.precision_sigmas();
    assert!(cal.targets.iter().filter(|t| t.used).count() >= 6);
    for k in 0..3 {
        assert!(e[k].abs() < 0.002, "lever arm axis {k}: {} m", e[k]);
    }
    for k in 0..6 {
        assert!(
            e[k].abs() <= 3.0 * pre[k],
            "parameter {k}: {} > 3 x {}",
            e[k],
            pre[k]
        );
    }
}

#[test]
fn coarse_site_with_pos_errors_is_within_its_accuracy() {
    let sc = scenario("small.toml");
    let (cal, e) = run(&sc, 1);
    print("small, POS errors on", &cal, &e);
    let acc = cal.accuracy_sigmas();
    for k in 0..6 {
        assert!(
            e[k].abs() <= 3.0 * acc[k],
            "parameter {k}: {} > 3 x {}",
            e[k],
            acc[k]
        );
    }
}

#[test]
fn occluded_target_is_reported_and_the_rest_calibrate() {
    let mut sc = scenario("occluded.toml");
    // Coarse steps, as the small scenario, to stay fast.
    sc.scanner.frame_scan.theta_step_deg = 0.1;
    sc.scanner.frame_scan.phi_step_deg = 0.1;
    sc.pos.stop_position_sigma_m = [0.0; 3];
    sc.pos.stop_attitude_sigma_deg = [0.0; 3];
    let (cal, e) = run(&sc, 2);
    print("occluded, POS errors off", &cal, &e);
    let t03 = cal.targets.iter().find(|t| t.id == "T03").unwrap();
    assert!(!t03.used && t03.reason.contains("not detected"), "{t03:?}");
    let pre = cal.precision_sigmas();
    // Six parameters of one seed: 3.5 sigma each keeps the family's chance of a false failure
    // near 0.3 % (3 sigma: 1.6 %, which the simulator's noise order of the VZ-400 timing hit).
    for k in 0..6 {
        assert!(
            e[k].abs() <= 3.5 * pre[k],
            "parameter {k}: {} > 3.5 x {}",
            e[k],
            pre[k]
        );
    }
}

#[test]
fn fine_site_without_pos_errors_meets_the_accuracy_figures() {
    let mut sc = scenario("default.toml");
    sc.pos.stop_position_sigma_m = [0.0; 3];
    sc.pos.stop_attitude_sigma_deg = [0.0; 3];
    let (cal, e) = run(&sc, 1);
    print("default, POS errors off", &cal, &e);
    for k in 0..3 {
        assert!(e[k].abs() < 0.002, "lever arm axis {k}: {} m", e[k]);
        assert!(e[3 + k].to_degrees().abs() < 0.005, "angle {k}");
    }
}

#[test]
fn with_pos_errors_the_reported_accuracy_matches_the_spread_over_seeds() {
    let sc = scenario("small.toml");
    let seeds = 30;
    let (mut e2, mut s2) = (Vector6::<f64>::zeros(), Vector6::<f64>::zeros());
    // The simulator draws each stop's POS error from a normal law, so over 30 x 6 cases about
    // 0.5 are beyond 3 sigma (seed 115 draws a 3.5 sigma east error): allow 2, none beyond 4.5.
    let mut beyond_3 = Vec::new();
    for seed in 0..seeds {
        let (cal, e) = run(&sc, 100 + seed);
        let s = cal.accuracy_sigmas();
        for k in 0..6 {
            let z = e[k].abs() / s[k];
            assert!(
                z <= 4.5,
                "seed {seed} parameter {k}: {} = {z:.1} sigma",
                e[k]
            );
            if z > 3.0 {
                beyond_3.push((seed, k, z));
            }
        }
        e2 += e.component_mul(&e);
        s2 += s.component_mul(&s);
    }
    let spread = (e2 / seeds as f64).map(f64::sqrt);
    let sigma = (s2 / seeds as f64).map(f64::sqrt);
    println!(
        "{seeds} seeds: rms error {:.5?}\n  reported {:.5?}",
        spread.as_slice(),
        sigma.as_slice()
    );
    // The RMS over 30 seeds has a relative standard error of 1 / sqrt(60) = 13 %: the ratio
    // is allowed 3 of those either way.
    for k in 0..6 {
        let ratio = sigma[k] / spread[k];
        assert!(
            (0.6..=1.4).contains(&ratio),
            "parameter {k}: ratio {ratio:.2}"
        );
    }
}
