//! Long commands draw a progress bar on a terminal and nothing on a pipe: each runs once with
//! stderr on a pseudo-terminal and once on a pipe, on a simulated capture.

use std::io::Read;

use serialport::SerialPort;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use onesite_sim::capture::capture;
use onesite_sim::Scenario;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// Runs `onesite args` with stderr on a fresh pseudo-terminal; returns what the terminal got.
fn on_terminal(args: &[&std::ffi::OsStr]) -> String {
    let (mut master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal");
    let name = slave.name().expect("the terminal's name");
    let stderr = std::fs::OpenOptions::new()
        .write(true)
        .open(&name)
        .expect("open the terminal");
    let _ = master.set_timeout(Duration::from_millis(100));
    // Read the terminal while the command runs (its buffer is small); the slave stays open
    // until the reading is done.
    let done = Arc::new(AtomicBool::new(false));
    let reader = {
        let done = done.clone();
        std::thread::spawn(move || {
            let mut seen = Vec::new();
            let mut buf = [0u8; 4096];
            loop {
                match master.read(&mut buf) {
                    Ok(n) if n > 0 => seen.extend_from_slice(&buf[..n]),
                    _ if done.load(Ordering::SeqCst) => break,
                    _ => {}
                }
            }
            seen
        })
    };
    let status = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(stderr)
        .status()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    done.store(true, Ordering::SeqCst);
    let seen = reader.join().unwrap();
    drop(slave);
    assert!(status.success(), "{args:?}: {status}");
    String::from_utf8_lossy(&seen).into_owned()
}

/// Runs `onesite args` with stderr on a pipe; returns it.
fn on_pipe(args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "{args:?}");
    String::from_utf8(out.stderr).unwrap()
}

/// A bar's marks: indicatif's template `{msg} [{bar:40}] {bytes}/{total_bytes}` and the escape
/// sequences that redraw and clear it.
fn has_bar(text: &str) -> bool {
    text.contains("] ") && text.contains("B/") && text.contains('\x1b')
}

#[test]
fn decode_calibrate_and_georef_draw_a_bar_on_a_terminal_and_nothing_on_a_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sc = Scenario::from_file(&repo("config/sim/small.toml")).unwrap();
    capture(&sc, 1).unwrap().write_to(d).unwrap();
    let (pos, scan, targets) = (
        d.join("pos.bin"),
        d.join("scan.rxp"),
        d.join("targets_ecef.csv"),
    );
    let cal = d.join("calibration.toml");
    let cloud = d.join("cloud.las");
    let commands: Vec<(&str, Vec<&std::ffi::OsStr>)> = vec![
        (
            "decode rxp",
            vec![
                "decode".as_ref(),
                "rxp".as_ref(),
                scan.as_os_str(),
                "--summary".as_ref(),
            ],
        ),
        (
            "decode poslv",
            vec!["decode".as_ref(), "poslv".as_ref(), pos.as_os_str()],
        ),
        (
            "calibrate",
            vec![
                "calibrate".as_ref(),
                "--scene".as_ref(),
                scan.as_os_str(),
                "--pos".as_ref(),
                pos.as_os_str(),
                "--targets".as_ref(),
                targets.as_os_str(),
                "-o".as_ref(),
                cal.as_os_str(),
            ],
        ),
        (
            "georef",
            vec![
                "georef".as_ref(),
                "--calibration".as_ref(),
                cal.as_os_str(),
                "--scene".as_ref(),
                scan.as_os_str(),
                "--pos".as_ref(),
                pos.as_os_str(),
                "-o".as_ref(),
                cloud.as_os_str(),
            ],
        ),
    ];
    for (what, args) in &commands {
        let terminal = on_terminal(args);
        assert!(
            has_bar(&terminal),
            "{what}: no bar on a terminal: {terminal:?}"
        );
        let piped = on_pipe(args);
        assert!(!has_bar(&piped), "{what}: a bar on a pipe: {piped:?}");
        assert!(!piped.contains('\r'), "{what}: {piped:?}");
    }
}
