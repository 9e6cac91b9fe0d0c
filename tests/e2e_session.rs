//! A calibration session of three stops at headings 120 deg apart, over the real loopback
//! sockets: the daemon keeps the first two stops and tells the operator where to stop next,
//! refuses a stop the vehicle drives off from without ending the session, adjusts all three
//! with the site's datum offset after the third, lists the refused stop in `[[stops]]`, and
//! `calibrate --session` replays it to the same numbers. On the simulated clock of
//! `demo --speed max`.
#![cfg(feature = "demo")]

mod e2e_support;

use std::path::Path;

use onesite::calib::joint::StopStatus;
use onesite::calib::session_replay::replay_session;
use onesite::daemon::run::RunOptions;
use onesite_acquisition::StopOutcome;
use onesite_acquisition::{Refusal, SessionPlan};
use onesite_sim::scenario::{Scenario, Segment, SegmentKind};

use e2e_support::paused;

#[test]
fn three_stops_are_kept_guided_and_adjusted_with_the_datum_offset() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/three-stops.toml");
    let mut sc = Scenario::from_file(&path).unwrap();
    // Halfway through the turn after the first stop, a stop of 10 s: the daemon settles,
    // starts the coarse scan, and the vehicle drives off during it.
    let first = sc
        .vehicle
        .segments
        .iter()
        .position(|s| s.calibration)
        .unwrap();
    let turn = sc.vehicle.segments[first + 1].clone();
    assert!(matches!(turn.kind, SegmentKind::Drive) && turn.yaw_rate_deg_s != 0.0);
    let half = Segment {
        duration_s: turn.duration_s / 2.0,
        ..turn
    };
    let short = Segment {
        kind: SegmentKind::Stop,
        duration_s: 10.0,
        speed_mps: 0.0,
        yaw_rate_deg_s: 0.0,
        calibration: false,
    };
    sc.vehicle
        .segments
        .splice(first + 1..first + 2, [half.clone(), short, half]);
    let seed = sc.seed;
    let dir = tempfile::tempdir().unwrap();
    let outcome = paused(async {
        let mut rig = e2e_support::start(&sc, seed, dir.path()).await;
        rig.config.site.stops = 3;
        let options = RunOptions {
            session_name: "s".into(),
            // one calibration, whatever number of stops it takes
            session: SessionPlan {
                calibrations: Some(1),
                stops: None,
            },
            ..RunOptions::default()
        };
        rig.run(options, sc.trajectory_duration_s() + 30.0).await
    });

    let outcomes: Vec<&StopOutcome> = outcome.stops.iter().map(|s| &s.outcome).collect();
    assert!(
        matches!(
            outcomes[..],
            [
                &StopOutcome::Kept { kept: 1, of: 3 },
                &StopOutcome::Refused(Refusal::MovedDuringScan { .. }),
                &StopOutcome::Kept { kept: 2, of: 3 },
                &StopOutcome::Done
            ]
        ),
        "{outcomes:?} {:?}",
        outcome.failures()
    );
    let (cal, cal_path) = outcome.calibration.as_ref().expect("no calibration");
    assert_eq!(cal.stops.len(), 3);
    let events = std::fs::read_to_string(outcome.session.join("events.jsonl")).unwrap();
    for k in 1..=2 {
        let text = format!("stop {k} of 3 done: drive on and stop again inside the geofence");
        assert!(events.contains(&text), "no guidance {k}: {events}");
    }

    // The datum offset: estimated horizontally, within 3 sigma of the simulator's.
    let datum = cal.datum.as_ref().expect("no [datum]");
    assert!(datum.estimated, "{datum:?}");
    let truth = sc.pos.datum_offset_m;
    for (i, t) in truth.iter().take(2).enumerate() {
        let e = datum.offset_ned_m[i] - t;
        assert!(
            e.abs() <= 3.0 * datum.offset_sigma_m[i],
            "datum {i}: {e} m, {datum:?}"
        );
    }
    // The mounting within 3 accuracy sigmas; the lever arm's z carries the vertical datum
    // offset, which its sigma includes through the prior.
    let sig = cal.accuracy_sigmas();
    for i in 0..3 {
        let e = cal.lever_arm_m[i] - sc.mounting.lever_arm_m[i];
        assert!(
            e.abs() <= 3.0 * sig[i],
            "lever arm {i}: {e} m, sigma {}",
            sig[i]
        );
        let mut a = cal.angles_rad[i].to_degrees() - sc.mounting.boresight_deg[i];
        a = (a + 180.0).rem_euclid(360.0) - 180.0;
        let s = sig[i + 3].to_degrees();
        assert!(a.abs() <= 3.0 * s, "angle {i}: {a} deg, sigma {s}");
    }
    assert!(
        sig[2] >= 0.02,
        "the vertical prior is not in the z sigma: {}",
        sig[2]
    );
    let file = cal.to_file("2026-12-17T00:00:00Z", "three stops");
    let statuses: Vec<StopStatus> = file.stops.iter().map(|s| s.status).collect();
    assert_eq!(
        statuses,
        [
            StopStatus::Done,
            StopStatus::Refused,
            StopStatus::Done,
            StopStatus::Done
        ]
    );
    let refused = &file.stops[1];
    let reason = refused.reason.as_deref().unwrap_or_default();
    assert!(reason.contains("moved"), "{reason}");
    assert!((refused.heading_deg - 30.0).abs() < 5.0, "{refused:?}");
    assert!(file.stops[0].gps_time[1] < refused.gps_time[0]);
    assert!(refused.gps_time[1] < file.stops[2].gps_time[0]);
    // the targets of the third stop name its session index
    assert!(file.targets.iter().any(|t| t.stop == 3));
    assert!(file.targets.iter().all(|t| t.stop != 1));
    assert!(file.datum.is_some());

    // Offline: the last stop's file holds the two earlier stops, and replays to the same numbers.
    let replayed = replay_session(&outcome.session, |_, _| {}).unwrap();
    assert_eq!(replayed.len(), 1);
    assert_eq!(replayed[0].record.earlier.len(), 2);
    let offline = replayed[0].result.as_ref().unwrap();
    let dl = (offline.lever_arm_m - cal.lever_arm_m).abs().max();
    let da = (offline.angles_rad - cal.angles_rad).abs().max();
    assert!(
        dl <= 1e-9 && da <= 1e-12,
        "offline differs by {dl} m, {da} rad"
    );
    assert_eq!(offline.datum, cal.datum);
    let offline_file = offline.to_file("2026-12-17T00:00:00Z", "three stops");
    assert_eq!(offline_file.stops, file.stops);
    assert_eq!(offline_file.targets, file.targets);

    // `georef --session` georeferences every adjusted stop's recordings, each point tagged
    // with its stop's number; the refused stop (2) recorded nothing that is read.
    let cloud = outcome.session.join("cloud.las");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_onesite"))
        .arg("georef")
        .arg("--session")
        .arg(&outcome.session)
        .arg("--calibration")
        .arg(cal_path)
        .arg("-o")
        .arg(&cloud)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut reader = las::Reader::from_path(&cloud).unwrap();
    let mut sources = std::collections::BTreeSet::new();
    for p in reader.read_all().unwrap().points() {
        sources.insert(p.unwrap().point_source_id);
    }
    let numbers: Vec<u16> = outcome
        .stops
        .iter()
        .filter(|s| !matches!(s.outcome, StopOutcome::Refused(_)))
        .map(|s| s.stop.0 as u16)
        .collect();
    assert_eq!(sources.into_iter().collect::<Vec<_>>(), numbers);
}
