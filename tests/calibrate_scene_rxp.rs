//! The streaming scene path on the real RXP capture (`../shared/data/rxp/`): every echo is
//! seen and time-tagged, the raw bytes are recorded verbatim, memory holds only the kept echoes.
//! Skips with a reason when the data folder is absent.

use std::path::PathBuf;

use onesite::calib::scene_rxp::{read_scene, LiveScene};
use onesite::calib::SceneBufferConfig;
use onesite::extract::Threshold;
use onesite::scan::ScanConfig;
use sha2::{Digest, Sha256};

fn data_file() -> Option<PathBuf> {
    let root = std::env::var_os("ONESITE_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")));
    let p = root.join("rxp/130501_232206_cut.rxp");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found (set ONESITE_TESTDATA)", p.display());
        None
    }
}

#[test]
fn real_capture_streams_through_the_scene_buffer() {
    let Some(path) = data_file() else { return };
    let bytes = std::fs::read(&path).unwrap();
    let all = SceneBufferConfig {
        threshold: Threshold::Amplitude { min_db: -1000.0 },
        max_kept_points: 10_000_000,
    };
    let mut calls = 0;
    let read = read_scene(&bytes[..], ScanConfig::default(), all, |_| calls += 1).unwrap();
    let (scene, errors) = (read.scene, read.decode_errors);
    assert_eq!(errors, 0);
    assert!(calls >= 1);
    // The stream is hashed as it is read, for the calibration file's inputs.
    let want: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(read.digest.sha256, want);
    assert_eq!(read.digest.bytes, bytes.len() as u64);
    assert_eq!(read.digest.head, bytes[..bytes.len().min(1 << 20)]);
    let s = &scene.stats;
    println!(
        "{} echoes, {} kept, {} without GPS time, {} not PPS-locked, raw {} bytes",
        s.echoes_seen, s.echoes_kept, s.echoes_untimed, s.echoes_not_pps_locked, s.raw_bytes
    );
    assert_eq!(s.raw_bytes, bytes.len() as u64);
    // RiVLib yields 177,208 PPS-synchronised points from this file; the leading echoes before
    // the second PPS pulse have no GPS time.
    assert!(s.echoes_seen >= 177_208, "{}", s.echoes_seen);
    assert_eq!(s.echoes_timed(), s.echoes_kept);
    assert_eq!(s.echoes_kept, 177_208);
    // Every timed echo is locked, but the untimed ones make the scene honestly not locked.
    assert_eq!(s.echoes_not_pps_locked, 0);
    assert_eq!(s.pps_locked(), s.echoes_untimed == 0);

    // A high threshold keeps few echoes, and a tiny cap is reported, not exceeded.
    let capped = SceneBufferConfig {
        threshold: Threshold::Amplitude { min_db: 10.0 },
        max_kept_points: 1000,
    };
    let scene = read_scene(&bytes[..], ScanConfig::default(), capped, |_| {})
        .unwrap()
        .scene;
    assert_eq!(scene.points.len(), 1000);
    assert!(scene.stats.overflowed());

    // Live: bytes in odd-sized pieces, recorded verbatim.
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("stop.rxp");
    let mut live = LiveScene::new(ScanConfig::default(), all, Some(&raw)).unwrap();
    for piece in bytes.chunks(7919) {
        live.feed(piece).unwrap();
    }
    let live_scene = live.finish().unwrap();
    assert_eq!(std::fs::read(&raw).unwrap(), bytes);
    assert_eq!(live_scene.stats, s.clone());
}
