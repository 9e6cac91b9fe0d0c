//! Decode + time-tag + threshold filter, the calibration's scene path, per core: a simulator
//! panorama (`config/sim/small.toml`, 0.2 deg steps) in both shot encodings, through
//! `read_scene` (the zero-copy `ScanDecoder::decode_slice`, threshold before the SOCS
//! position) and, as the baseline in the same run, through the previous path
//! (`ScanDecoder::decode` over a `BytesMut` + `push_echo_record`).
//!
//! Run: `cargo bench -p onesite --bench scan`
#![expect(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]

use bytes::BytesMut;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use onesite::calib::scene_rxp::{push_echo_record, read_scene};
use onesite::calib::{SceneBuffer, SceneBufferConfig};
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent};
use onesite::timetag::TimeLabel;
use onesite_sim::capture::capture;
use onesite_sim::scenario::ShotEncoding;
use onesite_sim::Scenario;

fn stream(encoding: ShotEncoding) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    let mut sc = Scenario::from_file(&path).unwrap();
    sc.scanner.shot_encoding = encoding;
    sc.scanner.frame_scan.theta_step_deg = 0.2;
    sc.scanner.frame_scan.phi_step_deg = 0.2;
    capture(&sc, 1).unwrap().scan_rxp
}

fn scan_config() -> ScanConfig {
    ScanConfig {
        label: TimeLabel::GpsWeek { week: 2400 },
        ..ScanConfig::default()
    }
}

/// The new path: what `onesite calibrate` runs per scene. Returns (echoes seen, kept).
fn fast(bytes: &[u8]) -> (u64, u64) {
    let scene = read_scene(bytes, scan_config(), SceneBufferConfig::default(), |_| {})
        .unwrap()
        .scene;
    (scene.stats.echoes_seen, scene.stats.echoes_kept)
}

/// The previous path, in 1 MiB reads as `read_scene` did.
fn previous(bytes: &[u8]) -> (u64, u64) {
    let mut d = ScanDecoder::new(scan_config());
    let mut buffer = SceneBuffer::new(SceneBufferConfig::default());
    let mut buf = BytesMut::new();
    for chunk in bytes.chunks(1 << 20) {
        buf.extend_from_slice(chunk);
        loop {
            match d.decode(&mut buf) {
                Ok(Some(ScanEvent::Echo(rec))) => push_echo_record(&mut buffer, &rec),
                Ok(Some(_)) | Err(_) => {}
                Ok(None) => break,
            }
        }
    }
    loop {
        match d.decode_eof(&mut buf) {
            Ok(Some(ScanEvent::Echo(rec))) => push_echo_record(&mut buffer, &rec),
            Ok(Some(_)) | Err(_) => {}
            Ok(None) => break,
        }
    }
    let s = buffer.stats();
    (s.echoes_seen, s.echoes_kept)
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("scan");
    g.sample_size(20);
    for encoding in [ShotEncoding::Plain, ShotEncoding::Packed] {
        let name = match encoding {
            ShotEncoding::Plain => "plain",
            ShotEncoding::Packed => "packed",
        };
        let bytes = stream(encoding);
        let (echoes, kept) = fast(&bytes);
        assert_eq!(previous(&bytes), (echoes, kept));
        assert!(kept > 0 && kept < echoes);
        g.throughput(Throughput::Elements(echoes));
        g.bench_function(format!("decode_tag_threshold_{name}"), |b| {
            b.iter(|| fast(&bytes))
        });
        g.bench_function(format!("previous_{name}"), |b| b.iter(|| previous(&bytes)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
