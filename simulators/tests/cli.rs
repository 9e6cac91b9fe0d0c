//! The `onesite-sim` binary: `capture` writes its files; `all` prints one parseable line per
//! endpoint and serves.

use onesite_sim::scenario::FieldOfView;
use onesite_sim::Scenario;
use std::io::BufRead as _;
use std::process::{Command, Stdio};

fn small_file(dir: &std::path::Path) -> std::path::PathBuf {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    let mut sc = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    sc.scanner.frame_scan = FieldOfView {
        theta_min_deg: 70.0,
        theta_max_deg: 90.0,
        theta_step_deg: 0.25,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_step_deg: 0.5,
    };
    let p = dir.join("scenario.toml");
    std::fs::write(&p, toml::to_string(&sc).unwrap()).unwrap();
    p
}

#[test]
fn capture_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_file(dir.path());
    let out = dir.path().join("cap");
    let st = Command::new(env!("CARGO_BIN_EXE_onesite-sim"))
        .args(["capture", "--scenario"])
        .arg(&scenario)
        .arg("-o")
        .arg(&out)
        .args(["--seed", "11"])
        .status()
        .unwrap();
    assert!(st.success());
    for f in onesite_sim::capture::FILES {
        let m = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.len() > 0, "{f} is empty");
    }
    let truth: onesite_sim::truth::Truth =
        toml::from_str(&std::fs::read_to_string(out.join("truth.toml")).unwrap()).unwrap();
    assert_eq!(truth.seed, 11);
    // The old spelling `--out` still works.
    let old = dir.path().join("cap-old");
    let st = Command::new(env!("CARGO_BIN_EXE_onesite-sim"))
        .args(["capture", "--scenario"])
        .arg(&scenario)
        .arg("--out")
        .arg(&old)
        .args(["--seed", "11"])
        .status()
        .unwrap();
    assert!(st.success() && old.join("truth.toml").exists());
}

#[test]
fn all_prints_one_line_per_endpoint() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = small_file(dir.path());
    let mut child = Command::new(env!("CARGO_BIN_EXE_onesite-sim"))
        .args(["all", "--speed", "5", "--scenario"])
        .arg(&scenario)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut lines = std::io::BufReader::new(stdout).lines();
    let mut names = Vec::new();
    for _ in 0..8 {
        let l = lines.next().unwrap().unwrap();
        let (name, addr) = l.split_once(' ').unwrap();
        if name != "gnss.tty" {
            addr.parse::<std::net::SocketAddr>().unwrap();
            std::net::TcpStream::connect(addr).ok();
        }
        names.push(name.to_string());
    }
    child.kill().unwrap();
    let _ = child.wait();
    for n in [
        "pos.control",
        "pos.realtime",
        "pos.logging",
        "pos.display",
        "scanner.control",
        "scanner.data",
        "gnss.gpsd",
        "gnss.tty",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} missing in {names:?}");
    }
}
