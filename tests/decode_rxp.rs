//! The real VZ-6000 capture (`shared/data/rxp/130501_232206_cut.rxp`) through the scan decoder
//! and the `onesite decode rxp` binary, against RiVLib's published values
//! (`shared/data/README.md`). Skips with a printed reason when the file is absent.

use std::path::PathBuf;
use std::process::Command;

use bytes::BytesMut;
use onesite::scan::{BeamModel, EchoRecord, ScanConfig, ScanDecoder, ScanEvent};
use onesite::timetag::{LockState, TimeLabel};
use onesite_rxp::EchoType;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn data_file() -> Option<PathBuf> {
    let dir = std::env::var_os("ONESITE_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")));
    let path = dir.join("rxp/130501_232206_cut.rxp");
    if path.is_file() {
        Some(path)
    } else {
        println!(
            "skipping: {} not found (set ONESITE_TESTDATA)",
            path.display()
        );
        None
    }
}

struct Decoded {
    echoes: Vec<EchoRecord>,
    errors: usize,
    decoder: ScanDecoder,
}

fn decode(bytes: &[u8], chunk: usize, label: TimeLabel) -> Decoded {
    let mut decoder = ScanDecoder::new(ScanConfig {
        label,
        ..ScanConfig::default()
    });
    let mut buf = BytesMut::new();
    let mut echoes = Vec::new();
    let mut errors = 0;
    let mut take = |r: Result<Option<ScanEvent>, onesite_rxp::RxpError>| match r {
        Ok(Some(ScanEvent::Echo(e))) => {
            echoes.push(e);
            true
        }
        Ok(Some(_)) => true,
        Ok(None) => false,
        Err(_) => {
            errors += 1;
            true
        }
    };
    for piece in bytes.chunks(chunk.max(1)) {
        buf.extend_from_slice(piece);
        while take(decoder.decode(&mut buf)) {}
    }
    while take(decoder.decode_eof(&mut buf)) {}
    Decoded {
        echoes,
        errors,
        decoder,
    }
}

fn published(text: &str) -> f64 {
    text.parse().unwrap()
}

#[test]
fn pps_synchronised_echoes_match_rivlib() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(path).unwrap();
    let week = 1738;
    let d = decode(&bytes, 1 << 16, TimeLabel::GpsWeek { week });
    assert_eq!(d.errors, 0);
    let locked: Vec<&EchoRecord> = d
        .echoes
        .iter()
        .filter(|e| e.lock == LockState::Locked)
        .collect();
    assert_eq!(locked.len(), 177_208);
    assert!(d.echoes.iter().all(|e| e.lock != LockState::Holdover));

    let times = [
        "342656.34233957872",
        "342656.34235912003",
        "342656.34237866144",
    ];
    let ranges = [2.6865001276, 2.6872501276, 2.6917501279];
    let amplitudes = [19.87_f32, 19.53, 19.37];
    let deviations = [4, 2, 5];
    for k in 0..3 {
        let e = locked[k];
        let gps = e.gps.unwrap();
        assert_eq!(gps.week(), week);
        let err_s = gps.sow_s() - published(times[k]);
        println!(
            "echo {k}: sow {:.9} error {:.1} ns",
            gps.sow_s(),
            err_s * 1e9
        );
        assert!(err_s.abs() < 1e-6, "echo {k}: {err_s} s");
        assert!((e.range_m - ranges[k]).abs() < 1e-9, "{}", e.range_m);
        // raw * amplitude_unit in f32 is 19.869999 for the published 19.87 (1 f32 ULP).
        assert!(
            (e.amplitude_db - amplitudes[k]).abs() < 2e-6,
            "{}",
            e.amplitude_db
        );
        assert_eq!(e.deviation, deviations[k]);
        assert_eq!(e.echo_type, EchoType::Single);
    }
    // Every echo after the first locked one is locked (RiVLib emits all of them).
    let first = d
        .echoes
        .iter()
        .position(|e| e.lock == LockState::Locked)
        .unwrap();
    assert!(d.echoes[first..]
        .iter()
        .all(|e| e.lock == LockState::Locked));
    assert!(d.echoes[..first].iter().all(|e| e.gps.is_none()));

    // The drift measured from the PPS edges: the counter runs about 7 ppm slow (reference §4.2).
    let drift = d.decoder.tagger().clock().drift_ppm().unwrap();
    println!("drift {drift:.3} ppm");
    assert!((5.0..9.0).contains(&drift), "{drift}");
    let c = d.decoder.tagger().clock().stats();
    assert_eq!((c.accepted, c.duplicates, c.rejected), (9, 9, 0));
}

#[test]
fn unsynchronised_first_echo_matches_rivlib() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(path).unwrap();
    let d = decode(&bytes, 4093, TimeLabel::GpsWeek { week: 0 });
    assert_eq!(d.echoes.len(), 185_925);
    let e = d.echoes[0];
    assert_eq!(e.internal_s, published("31.917255942733149"));
    assert!((e.range_m - 0.1405).abs() < 1e-7);
    assert_eq!(e.amplitude_db, 0.69_f32);
    assert_eq!(e.deviation, 3);
    assert_eq!(e.gps, None);
    assert_eq!(e.lock, LockState::Unlocked);
    // Internal time never goes backwards.
    assert!(d
        .echoes
        .windows(2)
        .all(|w| w[1].internal_s >= w[0].internal_s));
}

#[test]
fn mirror_model_puts_points_inside_the_scan_pattern() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(path).unwrap();
    let d = decode(&bytes, 1 << 16, TimeLabel::GpsWeek { week: 0 });
    assert!(matches!(d.decoder.beam_model(), BeamModel::Mirror { .. }));
    // scan_rect_fov of the file: theta 60..120 deg. With the raw line angle as theta (the
    // polar model) the points would sit at 30..60 deg: the mirror doubles the angle.
    let mut theta: Vec<f64> = d
        .echoes
        .iter()
        .filter(|e| e.range_m > 2.0)
        .map(|e| {
            let [x, y, z] = e.xyz_socs_m;
            (z / (x * x + y * y + z * z).sqrt()).acos().to_degrees()
        })
        .collect();
    theta.sort_by(f64::total_cmp);
    let (lo, hi) = (
        theta[theta.len() / 1000],
        theta[theta.len() - 1 - theta.len() / 1000],
    );
    println!("theta 0.1%..99.9%: {lo:.2}..{hi:.2} deg");
    assert!(lo > 59.0 && hi < 121.0, "{lo}..{hi}");
    assert!(hi > 119.0, "the lower edge of the pattern is reached: {hi}");
}

#[test]
fn damaged_copies_never_panic_and_keep_decoding() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(path).unwrap();
    let whole = decode(&bytes, 1 << 16, TimeLabel::GpsWeek { week: 0 })
        .echoes
        .len();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for round in 0..4 {
        let mut copy = bytes.clone();
        // A burst of garbage in the middle and a few flipped bytes.
        let at = rng.gen_range(100_000..copy.len() - 10_000);
        for b in &mut copy[at..at + 4096] {
            *b = rng.gen();
        }
        for _ in 0..8 {
            let i = rng.gen_range(0..copy.len());
            copy[i] ^= 1 << rng.gen_range(0..8);
        }
        let cut = rng.gen_range(copy.len() / 2..copy.len());
        let d = decode(&copy[..cut], 1 << 15, TimeLabel::GpsWeek { week: 0 });
        println!(
            "round {round}: {} echoes of {whole}, {} errors",
            d.echoes.len(),
            d.errors
        );
        assert!(
            d.echoes.len() > whole / 3,
            "decoding went on past the damage"
        );
        assert!(d.echoes.len() <= whole + 300);
    }
    // Pure garbage.
    let noise: Vec<u8> = (0..200_000).map(|_| rng.gen()).collect();
    let d = decode(&noise, 7777, TimeLabel::GpsWeek { week: 0 });
    assert!(d.echoes.len() < 10);
}

fn onesite(args: &[&str]) -> (String, String, bool) {
    let out = Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .output()
        .expect("run onesite");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        out.status.success(),
    )
}

#[test]
fn cli_summary_lists_every_packet_type() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let d = decode(&bytes, 1 << 16, TimeLabel::GpsWeek { week: 0 });
    let (stdout, stderr, ok) = onesite(&["decode", "rxp", "--summary", path.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    println!("{stdout}");
    let counts = d.decoder.packet_counts();
    assert!(counts.len() > 40);
    for (id, n) in counts {
        let line = match id.name() {
            Some(name) => format!("  {}/{} {name} {n}\n", id.main, id.sub),
            None => format!("  {}/{} {n}\n", id.main, id.sub),
        };
        assert!(stdout.contains(&line), "missing {line:?}");
    }
    assert!(stdout.contains("  63/0 packed_key_laser_shot_2angles_hr 1536\n"));
    assert!(
        stdout.contains("  4/0 1\n"),
        "device_geometry listed as unknown by id"
    );
    assert!(stdout.contains("echoes 185925 locked 177208 holdover 0 unlocked 8717"));
    assert!(stdout.contains("pulses accepted 9 duplicates 9 rejected 0"));
}

#[test]
fn cli_require_pps_emits_exactly_the_synchronised_echoes() {
    let Some(path) = data_file() else { return };
    let p = path.to_str().unwrap();
    let (stdout, stderr, ok) = onesite(&["decode", "rxp", "--require-pps", "--week", "1738", p]);
    assert!(ok, "{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 177_208);
    let first: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    let sow = first["gps_sow_s"].as_f64().unwrap();
    assert!(
        (sow - published("342656.34233957872")).abs() < 1e-6,
        "{sow}"
    );
    let ns = first["gps_ns"].as_i64().unwrap();
    assert_eq!(ns / 1_000_000_000 / 604_800, 1738);
    assert_eq!(first["lock"], "locked");
    assert_eq!(first["deviation"], 4);
    assert_eq!(first["echo_type"], "single");
    assert!((first["range_m"].as_f64().unwrap() - 2.6865001276).abs() < 1e-9);

    // Without --require-pps: all echoes, the first unsynchronised.
    let (stdout, _, ok) = onesite(&["decode", "rxp", p]);
    assert!(ok);
    assert_eq!(stdout.lines().count(), 185_925);
    let first: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
    assert_eq!(
        first["internal_s"].as_f64().unwrap(),
        published("31.917255942733149")
    );
    assert!(first["gps_sow_s"].is_null());
    assert!(first.get("gps_ns").is_none());
}

#[test]
fn cli_reports_where_a_truncated_file_stopped() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.rxp");
    std::fs::write(&cut, &bytes[..1_000_003]).unwrap();
    let (stdout, stderr, ok) = onesite(&["decode", "rxp", cut.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    println!("{stderr}");
    assert!(stderr.contains("truncated"), "{stderr}");
    assert!(stderr.contains("byte offset"), "{stderr}");
    let n = stdout.lines().count();
    assert!(n > 10_000 && n < 185_925, "{n}");

    let mut damaged = bytes.clone();
    // Inside payloads (invisible to the framer) and a run of marker-like bytes.
    for b in &mut damaged[1_200_000..1_204_096] {
        *b = 0x5a;
    }
    for b in &mut damaged[1_800_000..1_800_064] {
        *b = 0xff;
    }
    let bad = dir.path().join("bad.rxp");
    std::fs::write(&bad, &damaged).unwrap();
    let (stdout, stderr, ok) = onesite(&["decode", "rxp", "--summary", bad.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    println!("{stderr}");
    assert!(stderr.contains("byte offset 12"), "{stderr}");
    assert!(stderr.contains("byte offset 18"), "{stderr}");
    assert!(stdout.contains("echoes "), "{stdout}");
}

#[test]
fn packets_pushed_one_by_one_give_the_same_echoes() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(path).unwrap();
    let whole = decode(&bytes, 1 << 16, TimeLabel::GpsWeek { week: 1738 });
    // The daemon's way: framed packets from the tokio codec, pushed into the scan decoder.
    use tokio_util::codec::Decoder as _;
    let mut codec = onesite::codec::rxp::RxpCodec::new();
    let mut scan = ScanDecoder::new(ScanConfig {
        label: TimeLabel::GpsWeek { week: 0 },
        ..ScanConfig::default()
    });
    let mut buf = BytesMut::from(&bytes[..]);
    let mut echoes = Vec::new();
    while let Some(raw) = codec.decode_eof(&mut buf).unwrap() {
        scan.push(raw).unwrap();
        while let Some(ev) = scan.next_event() {
            match ev {
                // The week becomes known (e.g. from the POS) at the first pulse.
                ScanEvent::Pps { .. } => scan.set_label(TimeLabel::GpsWeek { week: 1738 }),
                ScanEvent::Echo(e) => echoes.push(e),
                _ => {}
            }
        }
    }
    scan.finish();
    while let Some(ev) = scan.next_event() {
        if let ScanEvent::Echo(e) = ev {
            echoes.push(e);
        }
    }
    assert_eq!(echoes.len(), whole.echoes.len());
    assert!(echoes == whole.echoes, "same records, byte for byte");
}

#[test]
fn cli_packets_are_json_lines_one_per_packet() {
    let Some(path) = data_file() else { return };
    let p = path.to_str().unwrap();
    let (stdout, stderr, ok) = onesite(&["decode", "rxp", "--packets", p]);
    assert!(ok, "{stderr}");
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 12_689);
    assert_eq!(lines[0]["name"], "header");
    assert_eq!(lines[0]["offset"], 16);
    let geometry = lines.iter().find(|l| l["main"] == 4).unwrap();
    assert!(geometry["payload_hex"]
        .as_str()
        .unwrap()
        .starts_with("8c4a6a3c"));

    // UTC-day labels (external GGA) need a date; a bad one is refused with a sentence.
    let (_, stderr, ok) = onesite(&["decode", "rxp", "--utc-date", "2013-13-01", p]);
    assert!(!ok);
    assert!(stderr.contains("YYYY-MM-DD"), "{stderr}");
}
