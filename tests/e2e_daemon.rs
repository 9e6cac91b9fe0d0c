//! End to end: the daemon against the three simulators over real loopback sockets and the GNSS
//! pseudo-terminal, through the same code as `onesite run` and `onesite demo`.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use onesite::daemon::clock::SystemClock;
use onesite::daemon::run::{run, RunOptions, RunOutcome};
use onesite::demo::{daemon_config, prepare_site, Truth};
use onesite_sim::scenario::{Scenario, Segment, SegmentKind};
use tokio_util::sync::CancellationToken;

fn small_scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    Scenario::from_file(&path).unwrap()
}

/// Adds a drive and a second calibration stop after the first one.
fn with_second_stop(mut sc: Scenario) -> Scenario {
    let pos = sc
        .vehicle
        .segments
        .iter()
        .position(|s| s.calibration)
        .unwrap();
    let stop = sc.vehicle.segments[pos].clone();
    let drive = Segment {
        kind: SegmentKind::Drive,
        duration_s: 3.0,
        speed_mps: 2.0,
        yaw_rate_deg_s: 0.0,
        calibration: false,
    };
    sc.vehicle.segments.insert(pos + 1, drive);
    sc.vehicle.segments.insert(pos + 2, stop);
    sc
}

async fn run_scenario(
    sc: Scenario,
    seed: u64,
    speed: f64,
    options: RunOptions,
    limit_s: f64,
) -> (RunOutcome, Truth, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let site = prepare_site(&sc, seed, dir.path()).unwrap();
    let sims = onesite_sim::servers::start_all(sc.clone(), seed, speed)
        .await
        .unwrap();
    let config = daemon_config(&sims, &sc, &site, dir.path(), speed).unwrap();
    let cancel = CancellationToken::new();
    let stop = cancel.clone();
    let watchdog = tokio::spawn(async move {
        tokio::time::sleep(Duration::from_secs_f64(limit_s)).await;
        stop.cancel();
    });
    let outcome = run(config, Arc::new(SystemClock), options, cancel)
        .await
        .unwrap();
    watchdog.abort();
    sims.shutdown().await;
    let truth = Truth {
        lever_arm_m: sc.mounting.lever_arm_m,
        boresight_deg: sc.mounting.boresight_deg,
    };
    (outcome, truth, dir)
}

fn until_calibrated() -> RunOptions {
    RunOptions {
        session_name: "s".into(),
        stop_after_calibration: true,
        ..RunOptions::default()
    }
}

fn assert_close_to_truth(outcome: &RunOutcome, truth: &Truth) {
    let (cal, path) = outcome.calibration.as_ref().unwrap_or_else(|| {
        panic!(
            "no calibration; refusals {:?}; status {}",
            outcome.refusals, outcome.status
        )
    });
    assert!(path.exists());
    let sig = cal.accuracy_sigmas();
    for i in 0..3 {
        let err = cal.lever_arm_m[i] - truth.lever_arm_m[i];
        assert!(
            err.abs() <= 3.0 * sig[i] + 0.002,
            "lever arm {i}: error {err} m, sigma {}",
            sig[i]
        );
        let mut a = cal.angles_rad[i].to_degrees() - truth.boresight_deg[i];
        a = (a + 180.0).rem_euclid(360.0) - 180.0;
        let s = sig[i + 3].to_degrees();
        assert!(
            a.abs() <= 3.0 * s + 0.005,
            "angle {i}: error {a} deg, sigma {s}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clean_run_calibrates_within_its_accuracy() {
    let (outcome, truth, dir) =
        run_scenario(small_scenario(), 3, 10.0, until_calibrated(), 150.0).await;
    assert_close_to_truth(&outcome, &truth);
    assert_eq!(outcome.status.pos_rejected, 0, "{}", outcome.status);
    assert_eq!(outcome.status.rxp_rejected, 0, "{}", outcome.status);
    let session = dir.path().join("sessions/s");
    for f in [
        "pos.bin",
        "scan-001.rxp",
        "events.jsonl",
        "status.json",
        "nmea.log",
    ] {
        let len = std::fs::metadata(session.join(f))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 0, "{f} is missing or empty");
    }
    let names: Vec<&str> = outcome.phases.iter().map(|(n, _)| n.as_str()).collect();
    for state in [
        "waiting-for-pos",
        "driving",
        "settling",
        "scanning",
        "calibrating",
        "done",
    ] {
        assert!(names.contains(&state), "{state} not in {names:?}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn corrupted_bytes_are_counted_and_the_calibration_still_holds() {
    let mut sc = small_scenario();
    sc.faults.corrupt_byte_rate = 5e-6;
    let (outcome, truth, _dir) = run_scenario(sc, 4, 10.0, until_calibrated(), 150.0).await;
    assert_close_to_truth(&outcome, &truth);
    assert!(
        outcome.status.pos_rejected + outcome.status.rxp_rejected > 0,
        "{}",
        outcome.status
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scanner_disconnect_abandons_the_scan_and_the_next_stop_succeeds() {
    let mut sc = with_second_stop(small_scenario());
    sc.faults.disconnect_scan_at_fraction = Some(0.4);
    let (outcome, truth, _dir) = run_scenario(sc, 7, 10.0, until_calibrated(), 200.0).await;
    assert!(
        !outcome.refusals.is_empty(),
        "the interrupted scan was not reported"
    );
    assert!(
        outcome.refusals[0].contains("abandoned"),
        "{:?}",
        outcome.refusals
    );
    assert_close_to_truth(&outcome, &truth);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lost_pps_gives_no_calibration_from_unlocked_data() {
    let mut sc = small_scenario();
    sc.faults.pps_lost = Some(onesite_sim::scenario::Window {
        from_s: 0.0,
        duration_s: 1e6,
    });
    let options = RunOptions {
        session_name: "s".into(),
        stop_after_calibration: true,
        stop_after_refusals: Some(1),
        ..RunOptions::default()
    };
    let (outcome, _truth, _dir) = run_scenario(sc, 6, 10.0, options, 150.0).await;
    assert!(
        outcome.calibration.is_none(),
        "calibrated from unlocked data"
    );
    assert_ne!(outcome.status.scanner_clock, "locked", "{}", outcome.status);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn creeping_during_the_stop_is_refused() {
    let mut sc = small_scenario();
    sc.faults.creep_mps = 0.02;
    let options = RunOptions {
        stop_after_refusals: Some(1),
        ..until_calibrated()
    };
    let (outcome, _truth, _dir) = run_scenario(sc, 8, 10.0, options, 150.0).await;
    assert!(
        outcome.calibration.is_none(),
        "calibrated while the vehicle crept"
    );
    let first = outcome.refusals.first().expect("no refusal");
    assert!(
        first.contains("moved") || first.contains("moving"),
        "{first}"
    );
}

/// Also the keep-alive: 12 s of wall time at x10 is 120 s of simulated time, four times the
/// POS's 30 s timeout, on one control connection.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unaligned_pos_keeps_the_daemon_waiting_and_the_control_link_alive() {
    let mut sc = small_scenario();
    sc.pos.alignment_time_s = 1e6;
    let (outcome, _truth, dir) = run_scenario(sc, 9, 10.0, until_calibrated(), 12.0).await;
    assert!(outcome.calibration.is_none());
    let names: Vec<&str> = outcome.phases.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, vec!["waiting-for-pos"]);
    assert_ne!(outcome.status.pos_alignment, Some(0), "{}", outcome.status);
    let session = dir.path().join("sessions/s");
    assert!(
        !session.join("scan-001.rxp").exists(),
        "a scan was commanded"
    );
    let events = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
    let control: Vec<&str> = events
        .lines()
        .filter(|l| l.contains("\"link\":\"pos.control\""))
        .collect();
    assert_eq!(
        control.len(),
        1,
        "the control link did not stay up: {control:?}"
    );
    assert!(control[0].contains("connected to"), "{control:?}");
}
