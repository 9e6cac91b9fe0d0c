//! What people and scripts read: every command of the suite runs on real and simulated files,
//! and nothing it prints (stdout, stderr, JSON) holds Rust debug formatting (`Some(`, `None`,
//! `Struct { .. }` dumps). And every reader, given the wrong kind of file, says what the file
//! looks like and exits non-zero.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use onesite_sim::capture::capture;
use onesite_sim::Scenario;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// `../shared/data` (or `$ONESITE_TESTDATA`), when present.
fn shared(p: &str) -> Option<PathBuf> {
    let base = std::env::var_os("ONESITE_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo("../shared/data"));
    let path = base.join(p);
    if path.exists() {
        Some(path)
    } else {
        eprintln!("skipping {p}: {} is absent", path.display());
        None
    }
}

fn onesite(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_onesite"));
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

/// Debug-formatting patterns: `Some(`, `None` as a word, and `Name { field: ` struct dumps.
fn debug_text(text: &str) -> Option<String> {
    if let Some(k) = text.find("Some(") {
        return Some(context(text, k));
    }
    let bytes = text.as_bytes();
    for (k, _) in text.match_indices("None") {
        let before = k.checked_sub(1).map(|i| bytes[i]);
        let after = bytes.get(k + 4).copied();
        let word = |b: Option<u8>| b.is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_');
        if !word(before) && !word(after) {
            return Some(context(text, k));
        }
    }
    // `Ident { ident:` (a struct dump); JSON objects have quoted keys.
    for (k, _) in text.match_indices(" { ") {
        let name_end = k;
        let name_start = text[..name_end]
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .map_or(0, |i| i + 1);
        let name = &text[name_start..name_end];
        let field: String = text[k + 3..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if name.starts_with(|c: char| c.is_ascii_uppercase())
            && !field.is_empty()
            && text[k + 3 + field.len()..].starts_with(':')
        {
            return Some(context(text, k));
        }
    }
    None
}

fn context(text: &str, k: usize) -> String {
    let start = text[..k].char_indices().rev().nth(60).map_or(0, |(i, _)| i);
    let end = text[k..]
        .char_indices()
        .nth(60)
        .map_or(text.len(), |(i, _)| k + i);
    text[start..end].to_string()
}

fn assert_clean(what: &str, out: &Output) {
    for (stream, bytes) in [("stdout", &out.stdout), ("stderr", &out.stderr)] {
        let text = String::from_utf8_lossy(bytes);
        if let Some(hit) = debug_text(&text) {
            panic!("{what}: debug formatting on {stream}: ...{hit}...");
        }
    }
}

fn assert_ok(what: &str, out: &Output) {
    assert!(
        out.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_clean(what, out);
}

#[test]
fn the_scanner_knows_debug_text() {
    assert!(debug_text("time sync Some(0)").is_some());
    assert!(debug_text("reading Tcp { address: 1 }").is_some());
    assert!(debug_text("warning: GlobalTestFailed { variance_factor: 2.0 }").is_some());
    assert!(debug_text("state None here").is_some());
    assert!(debug_text("{\"a\": 1, \"NoneOfThese\": 2} { \"x\": 1 }").is_none());
}

#[test]
fn commands_on_real_captures_print_no_debug_text() {
    if let Some(rxp) = shared("rxp/130501_232206_cut.rxp") {
        for mode in ["--points", "--packets", "--summary"] {
            let out = onesite(&[&"decode", &"rxp", &rxp, &mode, &"--week", &"1738"]);
            assert_ok(&format!("decode rxp {mode}"), &out);
        }
        let out = onesite(&[&"decode", &"rxp", &rxp, &"--packets"]);
        let text = String::from_utf8_lossy(&out.stdout);
        // Packets are JSON objects of their fields, not text.
        let header = text
            .lines()
            .find(|l| l.contains("\"name\":\"header\""))
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(header).unwrap();
        assert!(v["packet"]["type_id"].is_string(), "{header}");
    }
    for f in [
        "scan_locked_shots.rxp",
        "scan_pps_hr_huge_label.rxp",
        "scan_pps_labels_near_i64_max.rxp",
    ] {
        let path = repo("tests/data/fuzz").join(f);
        for mode in ["--points", "--packets", "--summary"] {
            let out = onesite(&[&"decode", &"rxp", &path, &mode]);
            assert_clean(&format!("decode rxp {f} {mode}"), &out);
        }
    }
    if let Some(pcap) = shared("poslv/clearpath_basic_data_smoke.pcap") {
        let out = onesite(&[&"decode", &"poslv", &"--pcap", &pcap]);
        assert_ok("decode poslv --pcap", &out);
    }
}

/// A classic pcap rewritten as pcapng (one interface, enhanced packet blocks).
fn to_pcapng(pcap: &Path, out: &Path) {
    use pcap_file::pcap::PcapReader;
    use pcap_file::pcapng::blocks::enhanced_packet::EnhancedPacketBlock;
    use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionBlock;
    use pcap_file::pcapng::PcapNgWriter;
    let mut reader = PcapReader::new(std::fs::File::open(pcap).unwrap()).unwrap();
    let link = reader.header().datalink;
    let mut writer = PcapNgWriter::new(std::fs::File::create(out).unwrap()).unwrap();
    writer
        .write_pcapng_block(InterfaceDescriptionBlock::new(link, 65535))
        .unwrap();
    while let Some(p) = reader.next_packet() {
        let p = p.unwrap();
        writer
            .write_pcapng_block(EnhancedPacketBlock {
                interface_id: 0,
                timestamp: p.timestamp,
                original_len: p.orig_len,
                data: p.data,
                options: vec![],
            })
            .unwrap();
    }
}

#[test]
fn pcapng_decodes_like_the_same_pcap() {
    let Some(pcap) = shared("poslv/clearpath_basic_data_smoke.pcap") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let ng = dir.path().join("smoke.pcapng");
    to_pcapng(&pcap, &ng);
    let a = onesite(&[&"decode", &"poslv", &"--pcap", &pcap]);
    let b = onesite(&[&"decode", &"poslv", &"--pcap", &ng]);
    assert_ok("decode poslv --pcap (pcapng)", &b);
    assert_eq!(a.stdout, b.stdout, "pcapng and pcap decode differently");
    let lines = String::from_utf8_lossy(&b.stdout).lines().count();
    assert_eq!(lines, 2973, "the capture's frame count");
    // Without --pcap the capture is named, with the option to use.
    let raw = onesite(&[&"decode", &"poslv", &ng]);
    let err = String::from_utf8_lossy(&raw.stderr);
    assert!(!raw.status.success());
    assert!(
        err.contains("is a pcapng capture, not a POS LV recording") && err.contains("--pcap"),
        "{err}"
    );
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn simulated_session_commands_print_no_debug_text_and_wrong_files_are_named() {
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

    let out = onesite(&[&"decode", &"poslv", &pos]);
    assert_ok("decode poslv", &out);
    let out = onesite(&[&"decode", &"rxp", &scan, &"--summary"]);
    assert_ok("decode rxp --summary", &out);
    let out = onesite(&[&"decode", &"rxp", &scan, &"--packets"]);
    assert_ok("decode rxp --packets", &out);

    // calibrate prints the per-target table.
    let out = onesite(&[
        &"calibrate",
        &"--scene",
        &scan,
        &"--pos",
        &pos,
        &"--targets",
        &targets,
        &"-o",
        &cal,
        &"--created",
        &"2026-12-12T23:59:00Z",
    ]);
    assert_ok("calibrate", &out);
    let text = String::from_utf8_lossy(&out.stdout);
    let table: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("targets (residual"))
        .collect();
    assert!(table.len() > 3, "no target table in\n{text}");
    assert!(
        table[1].contains("range_m") && table[1].contains("|v|_m"),
        "{text}"
    );
    let used = table.iter().filter(|l| l.ends_with(" yes")).count();
    let file = onesite::calib::file::CalibrationFile::read(&cal).unwrap();
    assert_eq!(used as u32, file.quality.targets_used, "{text}");
    assert!(table.iter().any(|l| l.contains(" no: ")), "{text}");

    // georef: the cloud of the scan with the calibration just written.
    let out = onesite(&[
        &"georef",
        &"--scene",
        &scan,
        &"--pos",
        &pos,
        &"--calibration",
        &cal,
        &"-o",
        &d.join("cloud.laz"),
    ]);
    assert_ok("georef", &out);

    // fit and survey.
    let from = d.join("from.csv");
    let to = d.join("to.csv");
    std::fs::write(
        &from,
        "id,x,y,z\nA,0,0,0\nB,1,0,0\nC,0,1,0\nD,0,0,1\nE,1,1,1\n",
    )
    .unwrap();
    std::fs::write(
        &to,
        "id,x,y,z\nA,1,2,3\nB,2,2,3\nC,1,3,3\nD,1,2,4\nE,2,3,4.05\n",
    )
    .unwrap();
    for json in [false, true] {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
            vec![&"fit", &"--from", &from, &"--to", &to];
        if json {
            args.push(&"--json");
        }
        let out = onesite(&args);
        assert_ok("fit", &out);
    }
    let out = onesite(&[
        &"survey",
        &"--station",
        &d.join("station.toml"),
        &"--obs",
        &d.join("observations.csv"),
    ]);
    assert_ok("survey", &out);

    // status on a status file the daemon would write.
    let session = d.join("session");
    std::fs::create_dir_all(&session).unwrap();
    let status = onesite::daemon::status::Status {
        state: "driving".into(),
        scanner_clock: "no-data".into(),
        gnss_time: "absent".into(),
        ..Default::default()
    };
    std::fs::write(
        session.join("status.json"),
        serde_json::to_vec_pretty(&status).unwrap(),
    )
    .unwrap();
    for json in [false, true] {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"status", &"--session", &session];
        if json {
            args.push(&"--json");
        }
        assert_ok("status", &onesite(&args));
    }

    // Wrong files: the reader names what it got, exit non-zero.
    let (station, obs) = (d.join("station.toml"), d.join("observations.csv"));
    let cases: Vec<(Vec<&dyn AsRef<std::ffi::OsStr>>, &str)> = vec![
        (
            vec![&"decode", &"rxp", &pos],
            "is a POS LV recording ($GRP stream), not an RXP stream",
        ),
        (
            vec![&"decode", &"poslv", &scan],
            "is an RXP stream, not a POS LV recording",
        ),
        (
            vec![&"decode", &"poslv", &"--pcap", &pos],
            "is a POS LV recording ($GRP stream), not a pcap or pcapng capture",
        ),
        (
            vec![&"decode", &"rxp", &targets],
            "is a CSV file, not an RXP stream",
        ),
        (
            vec![
                &"calibrate",
                &"--scene",
                &pos,
                &"--pos",
                &scan,
                &"--targets",
                &targets,
                &"-o",
                &cal,
            ],
            "--scene and --pos are swapped",
        ),
        (
            vec![
                &"calibrate",
                &"--scene",
                &scan,
                &"--pos",
                &pos,
                &"--site",
                &targets,
                &"-o",
                &cal,
            ],
            "is a CSV file, not a site file (TOML)",
        ),
        (
            vec![
                &"georef",
                &"--scene",
                &pos,
                &"--pos",
                &scan,
                &"--calibration",
                &cal,
            ],
            "--scene and --pos are swapped",
        ),
        (
            vec![
                &"georef",
                &"--scene",
                &scan,
                &"--pos",
                &pos,
                &"--calibration",
                &targets,
            ],
            "is a CSV file, not a calibration file (TOML)",
        ),
        (
            vec![&"fit", &"--from", &station, &"--to", &to],
            "is a TOML file, not a point file (CSV)",
        ),
        (
            vec![&"survey", &"--station", &obs],
            "is a CSV file, not a station file (TOML)",
        ),
        (
            vec![&"survey", &"--station", &station, &"--obs", &scan],
            "is an RXP stream, not an observations file (CSV or Leica GSI)",
        ),
    ];
    for (args, expected) in &cases {
        let out = onesite(args);
        let err = stderr(&out);
        assert!(!out.status.success(), "{expected}: exit 0");
        assert!(err.contains(expected), "expected `{expected}` in: {err}");
        assert_clean(expected, &out);
    }
    // Empty and compressed files.
    let empty = d.join("empty.rxp");
    std::fs::write(&empty, b"").unwrap();
    let out = onesite(&[&"decode", &"rxp", &empty]);
    assert!(!out.status.success() && stderr(&out).contains("is an empty file, not an RXP stream"));
    let gz = d.join("pos.bin.gz");
    std::fs::write(&gz, [0x1f, 0x8b, 8, 0, 0, 0, 0, 0]).unwrap();
    let out = onesite(&[&"decode", &"poslv", &gz]);
    let err = stderr(&out);
    assert!(
        !out.status.success() && err.contains("gzip") && err.contains("decompress"),
        "{err}"
    );
}

#[test]
fn the_real_captures_are_sniffed_for_what_they_are() {
    use onesite::sniff::{sniff_file, FileKind};
    if let Some(p) = shared("rxp/130501_232206_cut.rxp") {
        assert_eq!(sniff_file(&p).unwrap(), FileKind::RxpStream);
    }
    if let Some(p) = shared("poslv/clearpath_basic_data_smoke.pcap") {
        assert_eq!(sniff_file(&p).unwrap(), FileKind::Pcap);
    }
    for (file, kind) in [
        ("tests/data/fuzz/scan_locked_shots.rxp", FileKind::RxpStream),
        ("config/onesite.toml", FileKind::Toml),
        ("config/survey/station.toml", FileKind::Toml),
        ("config/survey/observations.csv", FileKind::Csv),
        ("config/survey/grid_obs_a.gsi", FileKind::LeicaGsi),
        ("config/survey/grid_control.csv", FileKind::Csv),
    ] {
        assert_eq!(sniff_file(&repo(file)).unwrap(), kind, "{file}");
    }
}
