//! The joint multi-stop adjustment over a calibrator's prepared stops (test-side synthetic
//! stops) and its `[datum]` and `[[stops]]` tables in the calibration file.

mod calibrate_support;

use calibrate_support::world::{capture, survey, StopSetup, BORESIGHT_DEG, LEVER_ARM_M};
use nalgebra::Vector3;
use onesite::calib::file::CalibrationFile;
use onesite::calib::joint::{
    session_order, solve_joint, stop_pairs, DatumSection, MissedStop, StopRow, StopStatus,
};
use onesite::calib::{CalibrationConfig, Calibrator};
use onesite_core::solver::{solve, MultiStopOptions};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn calibrator(seed: u64, headings_rad: &[f64]) -> Calibrator {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut c = Calibrator::new(CalibrationConfig::default(), survey(&mut rng));
    for h in headings_rad {
        let setup = StopSetup {
            attitude_rad: Vector3::new(0.8f64.to_radians(), -1.2f64.to_radians(), *h),
            ..StopSetup::default()
        };
        let cap = capture(&setup, &mut rng);
        c.add_stop(&cap.scene, &cap.pos).unwrap();
    }
    c
}

#[test]
fn three_stops_estimate_the_datum_and_the_file_carries_the_tables() {
    let c = calibrator(4, &[0.6, 0.6 + 2.094, 0.6 + 4.189]);
    let fit = solve_joint(&c, &MultiStopOptions::default()).unwrap();
    assert!(fit.datum.estimated(), "{:?}", fit.datum.not_estimated);
    // No POS errors and no datum offset in these stops: the estimate is near zero.
    assert!(
        fit.datum.offset_ned_m.norm() < 0.005,
        "{}",
        fit.datum.offset_ned_m
    );
    assert!((fit.fit.lever_arm_m - Vector3::from(LEVER_ARM_M)).norm() < 0.01);
    let angles = Vector3::from(BORESIGHT_DEG.map(f64::to_radians));
    assert!((fit.fit.angles_rad - angles).norm() < 1e-3);

    let datum = DatumSection::of(&fit);
    assert!(datum.estimated && datum.reason.is_none());
    assert_eq!(datum.offset_sigma_m[2], 0.02);
    let rows = StopRow::of(&fit, c.stops());
    assert_eq!(rows.len(), 3);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.index as usize, k);
        assert_eq!(row.status, StopStatus::Done);
        assert!(row.targets_used >= 4 && row.residual_rms_m < 0.01);
        assert!(row.gps_time[0] < row.gps_time[1]);
        let want = c.stops()[k].solution.roll_pitch_heading_rad.z.to_degrees();
        assert!((row.heading_deg - want.rem_euclid(360.0)).abs() < 1e-9);
    }

    // One stop's file (today's content) with the tables added reads back the same.
    let cal = c.solve().unwrap();
    let mut file = cal.to_file("2026-12-17T04:00:00Z", "synthetic");
    assert_eq!(file.stops.len(), 3);
    assert!(file.datum.is_none());
    file.datum = Some(datum);
    let mut rows = rows;
    rows.push(StopRow::not_done(
        3,
        StopStatus::Refused,
        "the vehicle moved during the scan",
    ));
    file.stops = rows;
    let text = file.to_toml_string().unwrap();
    assert!(text.contains("[datum]") && text.contains("[[stops]]"));
    assert!(text.contains("status = \"refused\""));
    let back = CalibrationFile::from_toml_str(&text, std::path::Path::new("c.toml")).unwrap();
    assert_eq!(back, file);
}

#[test]
fn one_stop_is_the_plain_adjustment_and_says_why_the_datum_is_not_estimated() {
    let c = calibrator(5, &[0.6]);
    let fit = solve_joint(&c, &MultiStopOptions::default()).unwrap();
    let pairs = &stop_pairs(&c)[0].pairs;
    assert_eq!(
        fit.fit,
        solve(pairs, &MultiStopOptions::default().solver).unwrap()
    );
    let datum = DatumSection::of(&fit);
    assert!(!datum.estimated);
    assert_eq!(datum.offset_ned_m, [0.0; 3]);
    let reason = datum.reason.unwrap();
    assert!(reason.contains("1 stop"), "{reason}");
    let file = c
        .solve()
        .unwrap()
        .to_file("2026-12-17T04:00:00Z", "synthetic");
    assert_eq!(file.stops.len(), 1);
    assert_eq!(file.stops[0].status, StopStatus::Done);
}

/// A session's refused and abandoned stops are listed in `[[stops]]` among the adjusted ones,
/// in the order the stops were made, and every stop index of the file counts them.
#[test]
fn missed_stops_are_listed_in_session_order_and_the_indexes_follow() {
    let c = calibrator(6, &[0.6, 0.6 + 2.094]);
    let mut cal = c.solve_session(&MultiStopOptions::default()).unwrap();
    let plain = cal.to_file("2026-12-17T04:00:00Z", "synthetic");
    // stops 1 (refused) and 3 (abandoned) between the adjusted stops 2 and 4
    let missed = [
        MissedStop {
            stop: 1,
            status: StopStatus::Refused,
            reason: "the vehicle moved during the scan".into(),
            gps_time: [10, 20],
            heading_deg: 45.0,
        },
        MissedStop {
            stop: 3,
            status: StopStatus::Abandoned,
            reason: "the scanner data link was lost".into(),
            gps_time: [30, 40],
            heading_deg: 200.0,
        },
    ];
    cal.list_missed_stops(&[2, 4], &missed);
    let file = cal.to_file("2026-12-17T04:00:00Z", "synthetic");
    let summary: Vec<(u32, StopStatus)> = file.stops.iter().map(|s| (s.index, s.status)).collect();
    assert_eq!(
        summary,
        [
            (0, StopStatus::Refused),
            (1, StopStatus::Done),
            (2, StopStatus::Abandoned),
            (3, StopStatus::Done),
        ]
    );
    assert_eq!(
        file.stops[2].reason.as_deref(),
        Some("the scanner data link was lost")
    );
    assert_eq!(file.stops[2].gps_time, [30, 40]);
    assert_eq!(file.stops[0].heading_deg, 45.0);
    // the adjusted stops' rows are the plain file's, renumbered
    for (plain_row, row) in plain.stops.iter().zip([&file.stops[1], &file.stops[3]]) {
        assert_eq!(row.gps_time, plain_row.gps_time);
        assert_eq!(row.targets_used, plain_row.targets_used);
    }
    // targets and inputs of adjusted stop k now name its session index
    let index = [1u32, 3];
    for (p, t) in plain.targets.iter().zip(&file.targets) {
        assert_eq!(t.stop, index[p.stop as usize], "{}", t.id);
    }
    for (p, s) in plain.inputs.stops.iter().zip(&file.inputs.stops) {
        assert_eq!(s.stop, index[p.stop as usize]);
        assert_eq!(s.start_gps_ns, p.start_gps_ns);
    }
    assert_eq!(file.calibration.stops, 2);
    let text = file.to_toml_string().unwrap();
    let back = CalibrationFile::from_toml_str(&text, std::path::Path::new("c.toml")).unwrap();
    assert_eq!(back, file);
}

#[test]
fn session_order_sorts_by_stop_number() {
    let m = |stop| MissedStop {
        stop,
        status: StopStatus::Refused,
        reason: String::new(),
        gps_time: [0, 0],
        heading_deg: 0.0,
    };
    assert_eq!(session_order(&[5, 9], &[]), (vec![0, 1], vec![]));
    assert_eq!(
        session_order(&[5, 9], &[m(7), m(2), m(11)]),
        (vec![1, 3], vec![2, 0, 4])
    );
}
