//! The short soak: five consecutive calibration stops in one daemon run against the
//! simulators, faults drawn per stop from a seed, and every check of `onesite soak` (no panic,
//! each stop ended with a typed reason and logged so, every link's bytes accounted for, every
//! calibration file valid with the earlier ones in `history/`).
#![cfg(feature = "demo")]

use std::path::Path;

use onesite::demo::soak::{self, SoakOptions};
use onesite::demo::Speed;
use onesite_acquisition::StopOutcome;
use onesite_sim::scenario::Scenario;

fn small_scenario() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    Scenario::from_file(&path).unwrap()
}

// Unpaced, as `onesite soak` runs by default: the simulators and the daemon on tokio's paused
// clock, in the runtime `Speed::Max` builds (the CLI's own).
#[test]
fn five_stops_with_random_faults_pass_every_soak_check() {
    let dir = tempfile::tempdir().unwrap();
    let opts = SoakOptions {
        base: small_scenario(),
        stops: 5,
        seed: 3,
        speed: Speed::Max,
        stop_s: 120.0,
        scan_margin_sim_s: 40.0,
        memory_from_stop: 2,
        output: dir.path().join("soak"),
    };
    let runtime = Speed::Max.runtime().unwrap();
    let report = runtime
        .block_on(soak::run(&opts, |line| eprintln!("{line}")))
        .unwrap();
    for f in &report.failures {
        eprintln!("FAILED: {f}");
    }
    assert!(report.failures.is_empty(), "{:?}", report.failures);
    assert_eq!(report.lines.len(), 5);
    assert_eq!(report.panics, 0);
    // Every stop ended, with the memory read there.
    for l in &report.lines {
        assert!(l.outcome.is_some(), "{l}");
        assert!(l.memory.is_some(), "{l}");
    }
    // The faults were drawn: at least one stop has some; a stop without any calibrates.
    assert!(report.lines.iter().any(|l| !l.plan.faults.is_empty()));
    let clean_done = report
        .lines
        .iter()
        .filter(|l| l.plan.faults.is_empty())
        .all(|l| matches!(l.outcome, Some(StopOutcome::Done)));
    assert!(clean_done, "a stop without faults did not calibrate");
    // Both data links carried bytes, and they add up.
    // pos.data, scanner.data, pos.control, scanner.control, gnss.gpsd.
    assert_eq!(report.link_bytes.len(), 5);
    for (link, b) in &report.link_bytes {
        assert!(b.received > 0 && b.decoded > 0, "{link}: {b}");
        assert!(b.balanced(), "{link}: {b}");
    }
    assert_eq!(report.calibration_files, report.count("done"));
}
