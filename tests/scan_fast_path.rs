//! The zero-copy decoder path (`ScanDecoder::decode_slice` into a `ScanSink`, `LiveScene`)
//! against the `BytesMut` path (`ScanDecoder::decode`, `push_echo_record`) on simulator
//! streams of both shot encodings, intact and damaged, fed in pieces of many sizes: the same
//! events in the same order, the same statistics, the same scene.

use bytes::BytesMut;
use onesite::calib::scene_rxp::{push_echo_record, read_scene};
use onesite::calib::{SceneBuffer, SceneBufferConfig};
use onesite::extract::Threshold;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use onesite::timetag::TimeLabel;
use onesite_rxp::RxpError;
use onesite_sim::capture::capture;
use onesite_sim::scenario::ShotEncoding;
use onesite_sim::Scenario;

/// A small panorama (0.5 deg steps) of `config/sim/small.toml` in `encoding`.
fn stream(encoding: ShotEncoding) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    let mut sc = Scenario::from_file(&path).unwrap();
    sc.scanner.shot_encoding = encoding;
    sc.scanner.frame_scan.theta_step_deg = 0.5;
    sc.scanner.frame_scan.phi_step_deg = 0.5;
    capture(&sc, 3).unwrap().scan_rxp
}

/// `bytes` with garbage inserted, a payload run overwritten and marker-like bytes.
fn damaged(bytes: &[u8]) -> Vec<u8> {
    let mut d = bytes.to_vec();
    let n = d.len();
    for b in &mut d[n / 3..n / 3 + 4099] {
        *b = 0x5a;
    }
    for b in &mut d[n / 2..n / 2 + 61] {
        *b = 0xff;
    }
    d.splice(2 * n / 3..2 * n / 3, [1u8, 2, 3, 0xff, 0xff, 0xff]);
    d.truncate(n - 7);
    d
}

#[derive(Debug, Default, PartialEq)]
struct Run {
    events: Vec<ScanEvent>,
    errors: usize,
}

fn config(emit_packets: bool) -> ScanConfig {
    ScanConfig {
        label: TimeLabel::GpsWeek { week: 2400 },
        emit_packets,
        ..ScanConfig::default()
    }
}

fn by_bytes_mut(bytes: &[u8], chunk: usize, emit_packets: bool) -> (Run, ScanDecoder) {
    let mut d = ScanDecoder::new(config(emit_packets));
    let mut buf = BytesMut::new();
    let mut run = Run::default();
    let take = |r: Result<Option<ScanEvent>, RxpError>, run: &mut Run| match r {
        Ok(Some(e)) => {
            run.events.push(e);
            true
        }
        Ok(None) => false,
        Err(_) => {
            run.errors += 1;
            true
        }
    };
    for piece in bytes.chunks(chunk) {
        buf.extend_from_slice(piece);
        while take(d.decode(&mut buf), &mut run) {}
    }
    while take(d.decode_eof(&mut buf), &mut run) {}
    (run, d)
}

impl ScanSink for Run {
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        self.events.push(ScanEvent::Echo(echo.record()));
    }
    fn event(&mut self, event: ScanEvent) {
        self.events.push(event);
    }
    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {
        self.errors += 1;
    }
}

fn by_slice(bytes: &[u8], chunks: &[usize], emit_packets: bool) -> (Run, ScanDecoder) {
    let mut d = ScanDecoder::new(config(emit_packets));
    let mut run = Run::default();
    let mut buf: Vec<u8> = Vec::new();
    let mut at = 0;
    for &c in chunks.iter().cycle() {
        if at >= bytes.len() {
            break;
        }
        let end = (at + c).min(bytes.len());
        buf.extend_from_slice(&bytes[at..end]);
        at = end;
        let mut pos = 0;
        d.decode_slice(&buf, &mut pos, false, &mut run);
        buf.drain(..pos);
    }
    let mut pos = 0;
    d.decode_slice(&buf, &mut pos, true, &mut run);
    assert_eq!(pos, buf.len());
    (run, d)
}

fn same(bytes: &[u8], emit_packets: bool) {
    let (want, wd) = by_bytes_mut(bytes, 65_536, emit_packets);
    assert!(want.events.len() > 1000);
    for chunks in [&[bytes.len()][..], &[1 << 20], &[4093, 17, 1, 60_001, 3]] {
        let (got, gd) = by_slice(bytes, chunks, emit_packets);
        assert_eq!(got.errors, want.errors);
        assert_eq!(got.events.len(), want.events.len());
        assert!(got.events == want.events, "events differ ({chunks:?})");
        assert_eq!(gd.packet_counts(), wd.packet_counts());
        assert_eq!(gd.framer().stats(), wd.framer().stats());
        assert_eq!(gd.assembler().stats(), wd.assembler().stats());
        assert_eq!(gd.decode_errors(), wd.decode_errors());
    }
}

#[test]
fn slice_path_gives_the_same_events_on_both_encodings_intact_and_damaged() {
    for encoding in [ShotEncoding::Plain, ShotEncoding::Packed] {
        let bytes = stream(encoding);
        same(&bytes, false);
        let bad = damaged(&bytes);
        let (run, d) = by_bytes_mut(&bad, 65_536, false);
        assert!(run.errors > 0 || d.framer().stats().garbage_bytes > 0);
        same(&bad, false);
        // `--packets` mode: every packet as an event too.
        same(&bytes[..bytes.len() / 4], true);
    }
}

#[test]
fn live_scene_keeps_the_same_points_as_push_echo_record() {
    for encoding in [ShotEncoding::Plain, ShotEncoding::Packed] {
        let bytes = damaged(&stream(encoding));
        let buffer = SceneBufferConfig {
            threshold: Threshold::Reflectance { min_db: -12.0 },
            max_kept_points: 5_000,
        };
        let (run, _) = by_bytes_mut(&bytes, 65_536, false);
        let mut want = SceneBuffer::new(buffer);
        for e in &run.events {
            if let ScanEvent::Echo(rec) = e {
                push_echo_record(&mut want, rec);
            }
        }
        want.note_raw_bytes(bytes.len() as u64);
        let want = want.finish();
        for chunk in [1 << 22, 5_000, 777] {
            let read =
                read_scene(ChunkedReader(&bytes, chunk), config(false), buffer, |_| {}).unwrap();
            let (got, errors) = (read.scene, read.decode_errors);
            assert_eq!(errors as usize, run.errors);
            assert!(got.points == want.points, "points differ (chunk {chunk})");
            let (mut g, mut w) = (got.stats.clone(), want.stats.clone());
            assert!((g.max_range_m - w.max_range_m).abs() < 1e-9);
            g.max_range_m = 0.0;
            w.max_range_m = 0.0;
            assert_eq!(g, w);
            assert!(want.stats.echoes_over_cap > 0 && want.stats.echoes_kept == 5_000);
        }
    }
}

/// A reader that returns at most `.1` bytes per read.
struct ChunkedReader<'a>(&'a [u8], usize);

impl std::io::Read for ChunkedReader<'_> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        let n = self.0.len().min(self.1).min(out.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        Ok(n)
    }
}
