//! `onesite demo --speed max`: the whole stop pipeline unpaced on the simulated clock. The
//! binary runs as a user runs it; the test checks that it calibrates, that simulated time ran
//! ahead of the wall clock (the simulators were not paced), that the summary prints each
//! phase's daemon and wall time, and that the receive times stayed consistent (every deadline
//! held and no byte was rejected).
#![cfg(feature = "demo")]

use std::path::Path;
use std::process::Command;

#[test]
fn demo_at_max_speed_calibrates_with_simulated_time_ahead_of_the_wall_clock() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    let started = std::time::Instant::now();
    let run = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(["demo", "--speed", "max", "--timeout-s", "240", "--scenario"])
        .arg(&scenario)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let wall_s = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    eprintln!("{stderr}\n{stdout}");
    assert!(run.status.success(), "exit {:?}", run.status);
    assert!(out.join("calibration.toml").is_file());
    assert!(stderr.contains("speed max"), "{stderr}");
    // "calibration written to ... in W s wall, S s simulated"
    let line = stdout
        .lines()
        .find(|l| l.starts_with("calibration written to"))
        .expect("the closing line");
    let number_before = |word: &str| -> f64 {
        let i = line.find(word).unwrap();
        line[..i]
            .split_whitespace()
            .last()
            .unwrap()
            .parse()
            .unwrap()
    };
    let sim_s = number_before(" s simulated");
    assert!(sim_s > 30.0, "{line}");
    assert!(
        sim_s > wall_s,
        "simulated {sim_s} s did not run ahead of {wall_s:.1} s of wall time"
    );
    // The phase table: each phase with its daemon (simulated) and wall seconds.
    assert!(stdout.contains("daemon s"), "{stdout}");
    for phase in ["driving", "settling", "scanning", "calibrating", "writing"] {
        assert!(
            stdout.lines().any(|l| l.starts_with(phase)),
            "no {phase} row in\n{stdout}"
        );
    }
    assert!(stdout.contains("rejected pos 0 rxp 0 nmea 0"), "{stdout}");
}
