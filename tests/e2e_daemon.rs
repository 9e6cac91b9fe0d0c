//! End to end: the daemon against the three simulators over real loopback sockets and the GNSS
//! pseudo-terminal, through the same code as `onesite run` and `onesite demo`, on the
//! simulated clock of `demo --speed max` (times below are simulated seconds).
#![cfg(feature = "demo")]

mod e2e_support;

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use e2e_support::paused;

use onesite::daemon::config::Config;
use onesite::daemon::disk::{self, DiskGauge};
use onesite::daemon::run::{RunOptions, RunOutcome};
use onesite::demo::Truth;
use onesite_acquisition::{Abandonment, Link, Refusal, SessionPlan, StopOutcome};
use onesite_sim::scenario::{Scenario, Segment, SegmentKind};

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

/// Runs the daemon on `sc` until `options` ends the session, or 30 s after the simulated
/// trajectory ends.
async fn run_scenario(
    sc: Scenario,
    seed: u64,
    options: RunOptions,
) -> (RunOutcome, Truth, tempfile::TempDir) {
    run_scenario_with(sc, seed, options, |_, _| {}).await
}

/// [`run_scenario`] with the daemon's configuration changed by `tweak`.
async fn run_scenario_with(
    sc: Scenario,
    seed: u64,
    options: RunOptions,
    tweak: impl FnOnce(&mut Config, &Path),
) -> (RunOutcome, Truth, tempfile::TempDir) {
    let limit_s = sc.trajectory_duration_s() + 30.0;
    run_scenario_for(sc, seed, options, limit_s, tweak).await
}

/// [`run_scenario_with`] ended after `limit_s` simulated seconds at the latest.
async fn run_scenario_for(
    sc: Scenario,
    seed: u64,
    options: RunOptions,
    limit_s: f64,
    tweak: impl FnOnce(&mut Config, &Path),
) -> (RunOutcome, Truth, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let mut rig = e2e_support::start(&sc, seed, dir.path()).await;
    tweak(&mut rig.config, dir.path());
    let outcome = rig.run(options, limit_s).await;
    let truth = Truth {
        lever_arm_m: sc.mounting.lever_arm_m,
        boresight_deg: sc.mounting.boresight_deg,
    };
    (outcome, truth, dir)
}

fn until_calibrated() -> RunOptions {
    RunOptions {
        session_name: "s".into(),
        session: SessionPlan {
            calibrations: Some(1),
            stops: None,
        },
        ..RunOptions::default()
    }
}

/// Ends after `stops` stops, whatever their outcome.
fn for_stops(stops: u32) -> RunOptions {
    RunOptions {
        session_name: "s".into(),
        session: SessionPlan {
            calibrations: Some(1),
            stops: Some(stops),
        },
        ..RunOptions::default()
    }
}

fn assert_close_to_truth(outcome: &RunOutcome, truth: &Truth) {
    let (cal, path) = outcome.calibration.as_ref().unwrap_or_else(|| {
        panic!(
            "no calibration; stops {:?}; status {}",
            outcome.failures(),
            outcome.status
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

#[test]
fn a_clean_run_calibrates_within_its_accuracy() {
    paused(async {
        let mut shots = 0;
        let (outcome, truth, dir) =
            run_scenario_with(small_scenario(), 3, until_calibrated(), |c, _| {
                shots = c.scanner.stop_shots()
            })
            .await;
        assert_close_to_truth(&outcome, &truth);
        assert_eq!(outcome.status.pos_rejected, 0, "{}", outcome.status);
        assert_eq!(outcome.status.rxp_rejected, 0, "{}", outcome.status);
        // The host-time path: the simulator's gpsd, PPS on the host clock with its simulated error.
        let st = &outcome.status;
        assert_eq!(st.gnss_time, "locked", "{st}");
        let error_ns = small_scenario().gnss.host_clock_error_s * 1e9;
        let offset = st.host_offset_ns.unwrap() as f64;
        assert!(
            (offset - error_ns).abs() < 150e3,
            "host offset {offset} ns, simulated {error_ns}"
        );
        assert!(st.host_jitter_ns.unwrap() > 0.0, "{st}");
        assert_eq!(st.gnss_fix.as_deref(), Some("3d"), "{st}");
        assert!(st.to_string().contains("GNSS locked (host +0."), "{st}");
        let session = dir.path().join("sessions/s");
        for f in [
            "pos.bin",
            "scan-001.rxp",
            "events.jsonl",
            "status.json",
            "gpsd.log",
        ] {
            let len = std::fs::metadata(session.join(f))
                .map(|m| m.len())
                .unwrap_or(0);
            assert!(len > 0, "{f} is missing or empty");
        }
        // The stop's scans: the coarse panorama, then a fine window per target, each recorded; the
        // calibration's targets come from the windows.
        let (cal, _) = outcome.calibration.as_ref().unwrap();
        let windows = cal.stops[0].fine.len();
        assert!(windows >= 4, "{windows} fine windows");
        for k in 1..=1 + windows {
            let f = format!("scan-{k:03}.rxp");
            assert!(session.join(&f).exists(), "{f} is missing");
        }
        let used_fine = cal
            .targets
            .iter()
            .filter(|t| t.used && t.fine_step_deg.is_some() && t.coarse_points.is_some())
            .count();
        assert_eq!(
            used_fine,
            cal.targets.iter().filter(|t| t.used).count(),
            "a used target without a fine window"
        );
        assert!(cal.stop_scan_s.is_some_and(|t| t > 0.0));
        let events_text = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
        assert!(
            events_text.contains("\"event\":\"windows\""),
            "{events_text}"
        );
        // What people and scripts read: no debug formatting, and every event with its host time
        // (ns and RFC 3339 UTC) and GPS time (ns and UTC) in their own fields.
        for f in ["events.jsonl", "status.json"] {
            let text = std::fs::read_to_string(session.join(f)).unwrap();
            for pattern in ["Some(", "None", " { "] {
                assert!(!text.contains(pattern), "{f} holds `{pattern}`: {text}");
            }
        }
        let events = std::fs::read_to_string(session.join("events.jsonl")).unwrap();
        let mut with_gps = 0;
        for line in events.lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            let host = v["host_time_utc"].as_str().unwrap();
            assert!(host.ends_with('Z') && host.contains('T'), "{line}");
            assert!(v["host_time_ns"].as_i64().unwrap() > 0, "{line}");
            if let Some(gps) = v["gps_time_ns"].as_i64() {
                with_gps += 1;
                let utc = v["gps_time_utc"].as_str().unwrap();
                assert!(utc.ends_with('Z'), "{line}");
                // GPS ns since 1980-01-06 = UTC ns since 1970 - 315964800 s + leap seconds.
                let unix_ns = time::OffsetDateTime::parse(
                    utc,
                    &time::format_description::well_known::Rfc3339,
                )
                .unwrap()
                .unix_timestamp_nanos();
                let leap_ns = i128::from(gps) - (unix_ns - 315_964_800_000_000_000);
                assert!(
                    leap_ns % 1_000_000_000 == 0 && (15..=18).contains(&(leap_ns / 1_000_000_000)),
                    "{line}"
                );
            }
        }
        assert!(with_gps > 0, "no event has a GPS time: {events}");
        // The disk check's estimate bounds the recording it was made for.
        let recorded = std::fs::metadata(session.join("scan-001.rxp"))
            .unwrap()
            .len();
        let estimate = disk::expected_scan_bytes(shots);
        eprintln!("scan of {shots} shots: {recorded} B recorded, {estimate} B estimated");
        assert!(recorded <= estimate, "{recorded} B > {estimate} B");
        let names: Vec<&str> = outcome.phases.iter().map(|p| p.name.as_str()).collect();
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
    })
}

#[test]
fn corrupted_bytes_are_counted_and_the_calibration_still_holds() {
    paused(async {
        let mut sc = small_scenario();
        sc.faults.corrupt_byte_rate = 5e-6;
        let (outcome, truth, _dir) = run_scenario(sc, 4, until_calibrated()).await;
        assert_close_to_truth(&outcome, &truth);
        assert!(
            outcome.status.pos_rejected + outcome.status.rxp_rejected > 0,
            "{}",
            outcome.status
        );
    })
}

#[test]
fn a_scanner_disconnect_abandons_the_scan_and_the_next_stop_succeeds() {
    paused(async {
        let mut sc = with_second_stop(small_scenario());
        sc.faults.disconnect_scan_at_fraction = Some(0.4);
        let (outcome, truth, _dir) = run_scenario(sc, 7, until_calibrated()).await;
        assert_eq!(outcome.stops.len(), 2, "{:?}", outcome.failures());
        assert_eq!(
            outcome.stops[0].outcome,
            StopOutcome::Abandoned(Abandonment::LinkLost {
                link: Link::ScannerData
            }),
        );
        assert_eq!(outcome.stops[1].outcome, StopOutcome::Done);
        assert_close_to_truth(&outcome, &truth);
    })
}

#[test]
fn lost_pps_gives_no_calibration_from_unlocked_data() {
    paused(async {
        let mut sc = small_scenario();
        sc.faults.pps_lost = Some(onesite_sim::scenario::Window {
            from_s: 0.0,
            duration_s: 1e6,
        });
        let (outcome, _truth, _dir) = run_scenario(sc, 6, for_stops(1)).await;
        assert!(
            outcome.calibration.is_none(),
            "calibrated from unlocked data"
        );
        assert!(
            outcome.session_over,
            "the stop did not end: {}",
            outcome.status
        );
        assert!(
            matches!(
                outcome.stops[0].outcome,
                StopOutcome::Refused(Refusal::SceneNotLocked { .. })
            ),
            "{:?}",
            outcome.stops
        );
        assert_ne!(outcome.status.scanner_clock, "locked", "{}", outcome.status);
    })
}

#[test]
fn creeping_during_the_stop_is_refused() {
    paused(async {
        let mut sc = small_scenario();
        sc.faults.creep_mps = 0.02;
        let (outcome, _truth, _dir) = run_scenario(sc, 8, for_stops(1)).await;
        assert!(
            outcome.calibration.is_none(),
            "calibrated while the vehicle crept"
        );
        // Refused when the coarse panorama's targets are sought (the stop's POS solution moved).
        let first = &outcome.stops.first().expect("no stop ended").outcome;
        assert!(
            matches!(first, StopOutcome::Refused(Refusal::Calibration(e) | Refusal::CoarseScan(e)) if e.0.contains("moved") || e.0.contains("moving")),
            "{first}"
        );
    })
}

/// The scanner's data stalls through the first stop's scan (the POS goes on): the scan is
/// abandoned at its deadline, long before the vehicle drives off, and the next stop calibrates.
#[test]
fn a_scan_that_never_completes_is_abandoned_at_its_deadline_and_the_next_stop_calibrates() {
    paused(async {
        let mut sc = with_second_stop(small_scenario());
        // The calibration stops last 90 s (26-116 s and 119-209 s) and the stall covers the
        // first one's scan from its start (about 31 s) past its deadline (44.25 s later, by about
        // 76 s), ending at 111 s: 35 s after the deadline and about 12 s before the second stop's
        // scan starts.
        for s in sc.vehicle.segments.iter_mut().filter(|s| s.calibration) {
            s.duration_s = 90.0;
        }
        sc.faults.stall_scanner = Some(onesite_sim::scenario::Window {
            from_s: 31.0,
            duration_s: 80.0,
        });
        let expected = Arc::new(std::sync::Mutex::new(0.0));
        let expected_in = expected.clone();
        let (outcome, truth, dir) = run_scenario_with(sc, 3, until_calibrated(), move |c, _| {
            // The coarse panorama, 3601 lines of 8.33 ms (120 lines/s) and a 3 s turn: 33 s;
            // deadline 33 s x 1.25 + 3 s.
            c.deadlines.scan_margin_s = 3.0;
            // The scanner reports the measurement finished at 33 s; the frame's end may take
            // 30 s more, so the scan's deadline (44.25 s) is the one that ends the stop.
            c.deadlines.scene_drain_s = 30.0;
            let core = onesite_acquisition::AcquisitionConfig {
                procedure: c.scanner.procedure(),
                limits: c.scanner.limits(),
                deadlines: c.deadlines,
                ..Default::default()
            };
            let first = c.scanner.procedure().first_pattern();
            *expected_in.lock().unwrap() = core.scan_deadline_ns(&first) as f64 * 1e-9;
        })
        .await;
        let expected = *expected.lock().unwrap();
        assert!((expected - 44.26).abs() < 0.02, "{expected}");
        assert_eq!(outcome.stops.len(), 2, "{:?}", outcome.failures());
        match &outcome.stops[0].outcome {
            StopOutcome::Abandoned(Abandonment::ScanDeadline { deadline_s, .. }) => {
                assert!((deadline_s - expected).abs() < 0.01, "{deadline_s}")
            }
            other => panic!("{other}"),
        }
        assert_close_to_truth(&outcome, &truth);
        let events = std::fs::read_to_string(dir.path().join("sessions/s/events.jsonl")).unwrap();
        assert!(
            events.contains(
                "\"outcome\":\"abandoned\",\"reason\":\"the scan did not complete within its"
            ),
            "{events}"
        );
    })
}

/// The first scan's recording cannot be created: the failed arm is reported, the stop is
/// abandoned with the reason, and the next stop calibrates.
#[test]
fn a_recording_that_cannot_be_armed_is_reported_and_the_next_stop_calibrates() {
    paused(async {
        let sc = with_second_stop(small_scenario());
        let (outcome, truth, _dir) = run_scenario_with(sc, 3, until_calibrated(), |c, _| {
            // A folder where the first scan's partial file would go.
            let blocker = c.output.folder.join("s/scan-001.rxp.partial");
            std::fs::create_dir_all(blocker).unwrap();
        })
        .await;
        assert_eq!(outcome.stops.len(), 2, "{:?}", outcome.failures());
        match &outcome.stops[0].outcome {
            StopOutcome::Abandoned(Abandonment::Recording(e)) => {
                assert!(e.0.contains("scan-001.rxp"), "{e}")
            }
            other => panic!("{other}"),
        }
        assert_close_to_truth(&outcome, &truth);
    })
}

/// Also the keep-alive: 120 s, four times the POS's 30 s timeout, on one control connection.
#[test]
fn an_unaligned_pos_keeps_the_daemon_waiting_and_the_control_link_alive() {
    paused(async {
        let mut sc = small_scenario();
        sc.pos.alignment_time_s = 1e6;
        let (outcome, _truth, dir) =
            run_scenario_for(sc, 9, until_calibrated(), 120.0, |_, _| {}).await;
        assert!(outcome.calibration.is_none());
        let names: Vec<&str> = outcome.phases.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, vec!["waiting-for-pos"]);
        assert!(outcome.stops.is_empty());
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
    })
}

/// The disk reports less free space than the scan needs: the stop is refused with that reason
/// before anything is armed. Old session folders beyond `[sessions] keep` are deleted at the
/// start, oldest first, and logged; the running one and other folders stay.
#[test]
fn a_disk_too_small_refuses_the_stop_and_old_sessions_are_pruned() {
    paused(async {
        let options = RunOptions {
            disk: DiskGauge::fixed(5_000_000),
            ..for_stops(1)
        };
        let old = [
            "2026-12-01T08-00-00Z",
            "2026-12-02T08-00-00Z",
            "2026-12-03T08-00-00Z",
        ];
        let mut needed = 0;
        let (outcome, _, dir) = run_scenario_with(small_scenario(), 5, options, |c, _| {
            c.sessions.keep = Some(2);
            needed = disk::needed_bytes(c.scanner.stop_shots(), c.sessions.min_free_bytes());
            for name in old {
                let f = c.output.folder.join(name);
                std::fs::create_dir_all(&f).unwrap();
                std::fs::write(f.join("pos.bin"), [0u8; 100]).unwrap();
                std::thread::sleep(Duration::from_millis(20));
            }
            std::fs::create_dir_all(c.output.folder.join("notes")).unwrap();
        })
        .await;
        assert_eq!(outcome.stops.len(), 1, "{:?}", outcome.failures());
        assert_eq!(
            outcome.stops[0].outcome,
            StopOutcome::Refused(Refusal::DiskSpace {
                needed_bytes: needed,
                available_bytes: 5_000_000
            })
        );
        assert_eq!(outcome.stops[0].scan, None);
        let sessions = dir.path().join("sessions");
        assert!(!sessions.join("s/scan-001.rxp").exists());
        let events = std::fs::read_to_string(sessions.join("s/events.jsonl")).unwrap();
        assert!(
            events.contains("the disk has 5.00 MB free but the scan needs"),
            "{events}"
        );
        assert_eq!(
            events.matches("\"event\":\"session-deleted\"").count(),
            2,
            "{events}"
        );
        let mut left: Vec<String> = std::fs::read_dir(&sessions)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, vec![old[2], "notes", "s"]);
    })
}
