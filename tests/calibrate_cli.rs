//! `onesite calibrate` as a program on files written by `onesite-sim capture`: a calibration
//! file and a summary on success, exit status 2 with the reason on a refusal, the previous
//! file kept in `history/`.

use std::path::Path;
use std::process::Command;

use onesite::calib::file::CalibrationFile;
use onesite_sim::capture::capture;
use onesite_sim::Scenario;

fn small() -> Scenario {
    Scenario::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml"))
        .unwrap()
}

fn calibrate(dir: &Path, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_onesite"))
        .arg("calibrate")
        .arg("--scene")
        .arg(dir.join("scan.rxp"))
        .arg("--pos")
        .arg(dir.join("pos.bin"))
        .arg("--targets")
        .arg(dir.join("targets_ecef.csv"))
        .arg("-o")
        .arg(out)
        .args(["--created", "2026-12-12T23:59:00Z"])
        .output()
        .unwrap()
}

#[test]
fn calibrates_a_capture_and_keeps_the_previous_file() {
    let dir = tempfile::tempdir().unwrap();
    capture(&small(), 1).unwrap().write_to(dir.path()).unwrap();
    let out = dir.path().join("cal/calibration.toml");
    let run = calibrate(dir.path(), &out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("lever arm") && stdout.contains("written"));
    // The site's clutter (road sign, licence plate, small reflector) is listed with its test.
    assert!(stdout.contains("radius"), "{stdout}");
    let file = CalibrationFile::read(&out).unwrap();
    file.check_consistency(1e-9).unwrap();
    assert_eq!(file.calibration.created, "2026-12-12T23:59:00Z");
    assert!(file.quality.targets_used >= 6);
    // Again: the first file moves into history/.
    let run = calibrate(dir.path(), &out);
    assert!(run.status.success());
    assert!(String::from_utf8_lossy(&run.stdout).contains("previous calibration kept"));
    let history: Vec<_> = std::fs::read_dir(dir.path().join("cal/history"))
        .unwrap()
        .collect();
    assert_eq!(history.len(), 1);
}

/// `--threads`: the scene decoded in byte ranges on 1, 2 or 3 threads gives the same
/// calibration file, byte for byte, and `decode rxp --summary` the same summary and report.
#[test]
fn the_same_file_from_any_number_of_threads() {
    let dir = tempfile::tempdir().unwrap();
    capture(&small(), 1).unwrap().write_to(dir.path()).unwrap();
    let scene = dir.path().join("scan.rxp");
    assert!(
        std::fs::metadata(&scene).unwrap().len() > 40 << 20,
        "two ranges of 16 MiB"
    );
    let run = |threads: &str| {
        let out = dir.path().join(format!("cal-{threads}.toml"));
        let cal = Command::new(env!("CARGO_BIN_EXE_onesite"))
            .arg("calibrate")
            .arg("--scene")
            .arg(&scene)
            .arg("--pos")
            .arg(dir.path().join("pos.bin"))
            .arg("--targets")
            .arg(dir.path().join("targets_ecef.csv"))
            .arg("-o")
            .arg(&out)
            .args(["--created", "2026-12-12T23:59:00Z", "--threads", threads])
            .output()
            .unwrap();
        assert!(
            cal.status.success(),
            "{}",
            String::from_utf8_lossy(&cal.stderr)
        );
        let summary = Command::new(env!("CARGO_BIN_EXE_onesite"))
            .args(["decode", "rxp", "--summary", "--threads", threads])
            .arg(&scene)
            .output()
            .unwrap();
        assert!(summary.status.success());
        (
            std::fs::read_to_string(&out).unwrap(),
            String::from_utf8(summary.stdout).unwrap(),
            String::from_utf8(summary.stderr).unwrap(),
        )
    };
    let one = run("1");
    assert!(one.1.contains("pulses accepted"), "{}", one.1);
    for threads in ["2", "3"] {
        let many = run(threads);
        assert_eq!(many.0, one.0, "calibration file, {threads} threads");
        assert_eq!(many.1, one.1, "summary, {threads} threads");
        assert_eq!(many.2, one.2, "report, {threads} threads");
    }
}

#[test]
fn refuses_an_unaligned_pos_with_exit_status_2() {
    let mut sc = small();
    // The POS never reaches full navigation during the capture.
    sc.pos.alignment_time_s = 1.0e6;
    let dir = tempfile::tempdir().unwrap();
    capture(&sc, 1).unwrap().write_to(dir.path()).unwrap();
    let out = dir.path().join("calibration.toml");
    let run = calibrate(dir.path(), &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("refused") && stderr.contains("not aligned"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// A device named as the POS recording or the scene is refused by name before it is read
/// (before: `--pos /dev/zero` read until memory ran out, `--scene /dev/zero` decoded zeros
/// for ever); so is a FIFO, which would otherwise wait for a writer.
#[test]
fn a_pos_or_scene_that_is_a_device_or_a_fifo_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    capture(&small(), 1).unwrap().write_to(dir.path()).unwrap();
    let mut specials = vec![std::path::PathBuf::from("/dev/zero")];
    let fifo = dir.path().join("pos.fifo");
    match Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => specials.push(fifo),
        _ => eprintln!("skipping the FIFO case: mkfifo is not available"),
    }
    for special in &specials {
        for (scene, pos) in [
            (dir.path().join("scan.rxp"), special.clone()),
            (special.clone(), dir.path().join("pos.bin")),
        ] {
            let mut child = Command::new(env!("CARGO_BIN_EXE_onesite"))
                .arg("calibrate")
                .arg("--scene")
                .arg(&scene)
                .arg("--pos")
                .arg(&pos)
                .arg("--targets")
                .arg(dir.path().join("targets_ecef.csv"))
                .arg("-o")
                .arg(dir.path().join("cal.toml"))
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
            // A read without end would hang here: give it 60 s, then fail.
            let mut waited = 0;
            while child.try_wait().unwrap().is_none() {
                assert!(waited < 600, "{} still running", special.display());
                std::thread::sleep(std::time::Duration::from_millis(100));
                waited += 1;
            }
            let out = child.wait_with_output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{stderr}");
            assert!(
                stderr.contains("not a regular file"),
                "{}: {stderr}",
                special.display()
            );
        }
    }
}
