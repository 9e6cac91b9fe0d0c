//! The live calibration equals `onesite calibrate --session` on the folder the live run wrote:
//! the daemon against the simulators over loopback (the demo's session on the small
//! scenario, on the simulated clock of `demo --speed max`), then the session replayed through
//! the library and through the binary.
#![cfg(feature = "demo")]

mod e2e_support;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use onesite::calib::file::CalibrationFile;
use onesite::calib::session_replay::{replay_session, StopReplay};
use onesite::calib::Calibration;
use onesite::daemon::run::{RunOptions, RunOutcome};
use onesite::demo::demo_session;
use onesite_acquisition::StopOutcome;
use onesite_sim::scenario::Scenario;

use e2e_support::paused;

fn small_scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    Scenario::from_file(&path).unwrap()
}

/// The demo's run (its session plan, its configuration) on `sc`.
async fn demo_run(sc: Scenario, seed: u64) -> (RunOutcome, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let rig = e2e_support::start(&sc, seed, dir.path()).await;
    let options = RunOptions {
        session_name: "s".into(),
        session: demo_session(&sc),
        ..RunOptions::default()
    };
    let outcome = rig.run(options, sc.trajectory_duration_s() + 30.0).await;
    (outcome, dir)
}

fn used(cal: &Calibration) -> BTreeSet<String> {
    cal.targets
        .iter()
        .filter(|t| t.used)
        .map(|t| t.id.clone())
        .collect()
}

/// Largest |difference| of the lever arm (m) and of the angles (deg).
fn max_differences(a: &Calibration, b: &Calibration) -> (f64, f64) {
    let dl = (a.lever_arm_m - b.lever_arm_m).abs().max();
    let da = (a.angles_rad - b.angles_rad)
        .map(f64::to_degrees)
        .abs()
        .max();
    (dl, da)
}

#[test]
fn the_live_calibration_equals_calibrate_session_on_the_recorded_session() {
    let (outcome, dir) = paused(demo_run(small_scenario(), 3));
    let (live, live_path) = outcome.calibration.as_ref().unwrap_or_else(|| {
        panic!(
            "no calibration; stops {:?}; status {}",
            outcome.failures(),
            outcome.status
        )
    });
    let session = outcome.session.clone();
    assert!(
        session.join("site.toml").exists(),
        "the site file was not copied"
    );
    assert!(
        session.join("targets.csv").exists(),
        "the survey was not copied"
    );
    let done = outcome
        .stops
        .iter()
        .find(|s| s.outcome == StopOutcome::Done)
        .unwrap();
    let record = StopReplay::read(&session.join(StopReplay::file_name(done.stop.0))).unwrap();
    assert!(record.replay_complete);
    // The coarse panorama, then one fine window per target found in it.
    assert!(!record.windows.is_empty(), "no fine windows");
    assert_eq!(record.scans.len(), 1 + record.windows.len());
    for (scan, window) in record.scans[1..].iter().zip(&record.windows) {
        assert_eq!(scan, &window.scan);
    }
    for scan in &record.scans {
        assert!(
            scan.starts_with("scan-") && session.join(scan).exists(),
            "{scan}"
        );
    }
    assert!(record.stop_scan_s.is_some_and(|t| t > 0.0));

    // Through the library.
    let replayed = replay_session(&session, |_, _| {}).unwrap();
    let stop = replayed
        .iter()
        .find(|r| r.record.stop == done.stop.0)
        .unwrap();
    let offline = stop.result.as_ref().unwrap();
    let (dl, da) = max_differences(live, offline);
    println!(
        "live {} targets {:?}, offline {} targets {:?}; max differences {dl:e} m, {da:e} deg; \
         untimed echoes live {} offline {}; echoes {}",
        used(live).len(),
        used(live),
        used(offline).len(),
        used(offline),
        live.untimed_echoes(),
        offline.untimed_echoes(),
        stop.scenes[0].echoes_seen,
    );
    assert!(dl <= 1e-9, "lever arm differs by {dl} m");
    assert!(da <= 1e-9, "angles differ by {da} deg");
    assert_eq!(used(live), used(offline));
    assert_eq!(live.untimed_echoes(), offline.untimed_echoes());
    assert_eq!(live.untimed_echoes(), record.untimed_echoes);
    assert!(stop.window_matches);
    assert_eq!(stop.decode_errors, 0);
    // The whole scene, statistics and all, is the live one.
    let scenes: Vec<&onesite::calib::SceneStats> = stop.scenes.iter().collect();
    assert_eq!(
        live.stops[0].scene_stats,
        onesite::calib::SceneStats::merged(&scenes)
    );
    assert_eq!(live.stop_scan_s, offline.stop_scan_s);
    assert_eq!(live.stops[0].fine, offline.stops[0].fine);
    assert_eq!(live.pps_locked(), offline.pps_locked());
    assert_eq!(live.unlocked_fraction(), offline.unlocked_fraction());

    // Through the binary: the calibration file's numbers are the live file's.
    let out = dir.path().join("offline/calibration.toml");
    let run = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .arg("calibrate")
        .arg("--session")
        .arg(&session)
        .arg("-o")
        .arg(&out)
        .args(["--created", "2026-12-17T00:00:00Z"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        run.status.success(),
        "{}\n{stderr}",
        String::from_utf8_lossy(&run.stdout)
    );
    assert!(stderr.contains("without GPS time"), "{stderr}");
    let a = CalibrationFile::read(live_path).unwrap();
    let b = CalibrationFile::read(&out).unwrap();
    for k in 0..3 {
        assert!((a.mounting.lever_arm_m[k] - b.mounting.lever_arm_m[k]).abs() <= 1e-9);
        assert!((a.mounting.boresight_deg[k] - b.mounting.boresight_deg[k]).abs() <= 1e-9);
    }
    assert_eq!(a.mounting, b.mounting);
    assert_eq!(a.uncertainty, b.uncertainty);
    assert_eq!(a.quality, b.quality);
    assert_eq!(a.targets, b.targets);
    // The live file names what it was calibrated from (recordings by their SHA-256 as
    // written, the POS bytes decoded, the site's copy), the scanner's identity and the site's
    // tolerances; the replay, hashing the session's files, lists the same.
    let roles: Vec<&str> = a.inputs.files.iter().map(|f| f.role.as_str()).collect();
    assert_eq!(roles[0], "scene 0", "{roles:?}");
    assert!(
        roles.iter().any(|r| r.starts_with("scene 0 fine window")),
        "{roles:?}"
    );
    assert!(
        roles.iter().any(|r| r.starts_with("pos (bytes ")),
        "{roles:?}"
    );
    assert!(roles.contains(&"site"), "{roles:?}");
    for f in &a.inputs.files {
        assert_eq!(f.sha256.len(), 64, "{f:?}");
        assert!(f.bytes > 0, "{f:?}");
        if f.role.starts_with("scene") {
            let on_disk = std::fs::metadata(session.join(&f.path)).unwrap().len();
            assert_eq!(f.bytes, on_disk, "{f:?}");
        }
    }
    let scanner = a.inputs.stops[0].scanner.as_deref().unwrap_or_default();
    assert!(scanner.contains("VZ-400"), "{scanner:?}");
    assert!(a.tolerances.is_some());
    let pos = a.inputs.pos_identity.as_deref().unwrap_or_default();
    assert!(pos.starts_with("onesite-sim POS LV,V5,SIM0001"), "{pos:?}");
    assert_eq!(a.inputs, b.inputs);
    assert_eq!(a.tolerances, b.tolerances);

    // A refusal names the stop by its number in the session, not by its index in the
    // adjustment (before: "stop 1: refused: stop 0: ..."): the record asks for more matches
    // than the site has targets.
    let mut strict = record.clone();
    strict.calibration.min_matches = 1000;
    let record_path = session.join(StopReplay::file_name(done.stop.0));
    std::fs::write(&record_path, strict.to_toml().unwrap()).unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .arg("calibrate")
        .arg("--session")
        .arg(&session)
        .arg("-o")
        .arg(dir.path().join("offline/strict.toml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    let n = done.stop.0;
    assert_ne!(n, 0);
    assert!(
        stderr.contains(&format!("stop {n}: refused: stop {n}: ")),
        "{stderr}"
    );
}
