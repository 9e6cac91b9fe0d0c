//! `onesite status`: the POS states by their ICD names, and `--watch` following the daemon's
//! `status.json` (a new line per change on a pipe; the in-place view's content).

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::Duration;

use onesite::daemon::status::Status;

fn status(state: &str, alignment: u8) -> Status {
    Status {
        host_time_ns: 1_800_000_000_000_000_000,
        state: state.into(),
        pos_link: true,
        pos_alignment: Some(alignment),
        pos_time_sync: Some(2),
        scanner_link: true,
        scanner_clock: "locked".into(),
        gnss_time: "locked".into(),
        state_since_ns: Some(1_800_000_000_000_000_000 - 12_000_000_000),
        scan_progress_percent: Some(42.0),
        pos_position_rms_m: Some([0.02, 0.02, 0.03]),
        pos_attitude_rms_deg: Some([0.005, 0.005, 0.015]),
        satellites: Some(12),
        gnss_solution: Some(7),
        speed_m_s: Some(0.0),
        distance_to_site_m: Some(7.0),
        ..Status::default()
    }
}

fn write(dir: &std::path::Path, s: &Status) {
    let tmp = dir.join("status.json.tmp");
    std::fs::write(&tmp, serde_json::to_string(s).unwrap()).unwrap();
    std::fs::rename(tmp, dir.join("status.json")).unwrap();
}

#[test]
fn the_status_line_names_the_pos_states() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &status("driving", 1));
    let out = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(["status", "--session"])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success());
    assert!(
        text.starts_with("driving | POS up fine align, time synchronised | scanner up locked"),
        "{text}"
    );
    let view = status("scanning (coarse panorama, 42 %)", 0).watch_view();
    for fact in [
        "for 12 s",
        "scan       42 %",
        "full navigation, time synchronised",
        "position 0.020/0.020/0.030 m (N/E/D)",
        "12 satellites, narrow-lane RTK",
    ] {
        assert!(view.contains(fact), "{fact} not in:\n{view}");
    }
}

#[test]
fn watch_on_a_pipe_prints_each_change_once() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), &status("driving", 0));
    let mut child = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(["status", "--watch", "--interval-s", "0.05", "--session"])
        .arg(dir.path())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(400));
    write(dir.path(), &status("settling", 0));
    std::thread::sleep(Duration::from_millis(400));
    child.kill().unwrap();
    let mut text = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    let _ = child.wait();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(
        lines[0].starts_with("driving | POS up full navigation"),
        "{text}"
    );
    assert!(lines[1].starts_with("settling | "), "{text}");
}
