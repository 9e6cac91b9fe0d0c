//! `onesite::scan::ranges`: a file decoded in byte ranges on several threads gives what one
//! decoder gives over the whole file: the same echoes (but for their running counts, which a
//! range sink must not use), events, errors, damage reports and statistics. Random scans with
//! a consistent PPS (so that the ranges warm up and join), plain and packed shots, with and
//! without damage (garbage, a wild pulse, a `units` packet that changes mid-stream, a cut
//! end), cut into random ranges and read in random sizes.

use std::io::Write as _;

use onesite::scan::ranges::{decode_ranges, RangePlan, RangeSink};
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use onesite::timetag::TimeLabel;
use onesite_rxp::packet::{Header, PpsSource, PpsSync, RawEcho, ShotValues, Units};
use onesite_rxp::{RxpError, RxpWriter};
use proptest::prelude::*;

/// Counter ticks per second (`time_unit` 1e-7 s).
const TICKS_PER_S: u64 = 10_000_000;

/// What goes wrong in a scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Damage {
    None,
    /// Bytes that are not a packet, after shot `at`.
    Garbage {
        at: usize,
    },
    /// A pulse labelled 400 ms off, after shot `at`.
    WildPulse {
        at: usize,
    },
    /// A `units` packet with another range unit after shot `at`.
    NewUnits {
        at: usize,
    },
    /// A new `header` (a new stream: the time tagger restarts) after shot `at`.
    NewHeader {
        at: usize,
    },
}

/// A random scan: `shots` shots `dt` ticks apart, a pulse (written twice, as the scanner
/// does) every second of counter time.
#[derive(Debug, Clone)]
struct Scan {
    packed: bool,
    hr: bool,
    dt: u32,
    /// Echoes of each shot.
    echoes: Vec<Vec<RawEcho>>,
    /// Shots per packed group.
    group: usize,
    damage: Damage,
}

fn echo() -> impl Strategy<Value = RawEcho> {
    (1i32..4_000_000, any::<u16>(), any::<i16>(), any::<i16>()).prop_map(
        |(range, ampl, refl, dev)| RawEcho {
            range,
            ampl,
            refl,
            flags: 0,
            dev,
        },
    )
}

fn scan() -> impl Strategy<Value = Scan> {
    (
        any::<bool>(),
        any::<bool>(),
        2_000u32..20_000,
        prop::collection::vec(prop::collection::vec(echo(), 0..3), 2_000..8_000),
        1usize..200,
        0u8..5,
        any::<prop::sample::Index>(),
    )
        .prop_map(|(packed, hr, dt, echoes, group, damage, at)| {
            let at = at.index(echoes.len());
            let damage = match damage {
                0 => Damage::None,
                1 => Damage::Garbage { at },
                2 => Damage::WildPulse { at },
                3 => Damage::NewUnits { at },
                _ => Damage::NewHeader { at },
            };
            Scan {
                packed,
                hr,
                dt,
                echoes,
                group,
                damage,
            }
        })
}

fn units(range_unit_m: f32) -> Units {
    Units {
        level: 2,
        range_unit_m,
        line_circle_count: 2_304_000,
        frame_circle_count: 1_382_400,
        time_unit_s: 1.0e-7,
        amplitude_unit_db: Some(0.01),
        time_unit_hi_prec_s: Some(1.0e-7 / 65536.0),
        ..Units::default()
    }
}

fn header() -> Header {
    Header {
        type_id: "VZ-400".into(),
        build: "test".into(),
        serial: "S0001".into(),
        id_table: Vec::new(),
    }
}

/// The scan's bytes.
fn write(scan: &Scan) -> Vec<u8> {
    let mut w = RxpWriter::new();
    w.preamble().header(&header());
    w.write(&units(0.00025));
    let mut out = Vec::new();
    // The counter starts near its wrap, so that the ranges unwrap across it.
    let mut systime: u64 = 0xFFFF_FFFF - 3 * TICKS_PER_S;
    let mut next_pulse = systime + TICKS_PER_S / 2;
    let mut label_ms: u64 = 302_400_000;
    let mut pending: Vec<(ShotValues, Vec<RawEcho>)> = Vec::new();
    let flush = |w: &mut RxpWriter, pending: &mut Vec<(ShotValues, Vec<RawEcho>)>| {
        if pending.is_empty() {
            return;
        }
        let shots: Vec<ShotValues> = pending.iter().map(|(s, _)| *s).collect();
        let echoes: Vec<RawEcho> = pending.iter().flat_map(|(_, e)| e.clone()).collect();
        w.packed_shots_with_echoes(scan.hr, &shots, &echoes);
        pending.clear();
    };
    for (k, echoes) in scan.echoes.iter().enumerate() {
        systime += u64::from(scan.dt);
        if systime >= next_pulse {
            flush(&mut w, &mut pending);
            for source in [PpsSource::PpsSyncExt, PpsSource::PpsSync] {
                w.write(&PpsSync {
                    source,
                    systime: next_pulse & 0xFFFF_FFFF,
                    pps: label_ms,
                    utc: None,
                    stream_offset: 0,
                });
            }
            next_pulse += TICKS_PER_S;
            label_ms += 1_000;
        }
        let t = systime & 0xFFFF_FFFF;
        let shot = ShotValues {
            systime: if scan.hr { t << 16 } else { t },
            num_echoes: echoes.len() as u8,
            line_angle: (k as i64 * 37) % 2_304_000,
            frame_angle: (k as i64 / 100) % 1_382_400,
        };
        if scan.packed {
            pending.push((shot, echoes.clone()));
            if pending.len() >= scan.group {
                flush(&mut w, &mut pending);
            }
        } else {
            w.plain_shot(scan.hr, &shot, echoes);
        }
        match scan.damage {
            Damage::Garbage { at } if at == k => {
                flush(&mut w, &mut pending);
                out.extend_from_slice(&w.take());
                out.extend_from_slice(&[0x12, 0x34, 0x56, 0xFF, 0xFF, 0x01, 0x02]);
            }
            Damage::WildPulse { at } if at == k => {
                flush(&mut w, &mut pending);
                w.write(&PpsSync {
                    source: PpsSource::PpsSync,
                    systime: t,
                    pps: label_ms + 400,
                    utc: None,
                    stream_offset: 0,
                });
            }
            Damage::NewUnits { at } if at == k => {
                flush(&mut w, &mut pending);
                w.write(&units(0.0005));
            }
            Damage::NewHeader { at } if at == k => {
                flush(&mut w, &mut pending);
                w.header(&header());
                w.write(&units(0.00025));
            }
            _ => {}
        }
    }
    flush(&mut w, &mut pending);
    out.extend_from_slice(&w.take());
    out
}

/// What a sink saw, without the running counts of the echoes.
#[derive(Debug, Default, PartialEq)]
struct Seen {
    /// Echoes and events as text (echoes without ticks, internal time and shot index).
    items: Vec<String>,
    errors: Vec<String>,
    /// (garbage growth, inconsistency growth, stream offset) after packets.
    damage: Vec<(u64, u64, u64)>,
    last: (u64, u64),
    /// The decoder's counts where a later range began.
    base: (u64, u64),
}

impl ScanSink for Seen {
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        let e = echo.echo;
        self.items.push(format!(
            "echo {:?} {:?} {:?} {} {} {} {} {} {} {} {} {:?} {}",
            echo.tag.gps,
            echo.tag.lock,
            echo.tag.gps_error,
            e.range_m,
            e.amplitude_db,
            e.reflectance_db,
            e.return_number,
            e.num_returns,
            e.line_angle_rad,
            e.frame_angle_rad,
            e.systime,
            echo.xyz_socs_m(),
            e.shot_offset,
        ));
    }

    fn event(&mut self, event: ScanEvent) {
        self.items.push(format!("{event:?}"));
    }

    fn error(&mut self, error: RxpError, decoder: &ScanDecoder) {
        self.errors
            .push(format!("{} {error}", decoder.framer().stream_offset()));
    }

    fn after_packet(&mut self, d: &ScanDecoder) {
        let now = (
            d.framer().stats().garbage_bytes,
            d.assembler().stats().inconsistencies(),
        );
        if now != self.last {
            self.damage.push((
                now.0 - self.last.0,
                now.1 - self.last.1,
                d.framer().stream_offset(),
            ));
            self.last = now;
        }
    }
}

impl RangeSink for Seen {
    fn begin(&mut self, d: &ScanDecoder) {
        // What the sink has seen: the garbage reported so far, not what the framer skipped
        // since (a hunt cut short by the read's end, reported after the next packet).
        self.last = (
            d.garbage_reported(),
            d.assembler().stats().inconsistencies(),
        );
        self.base = self.last;
    }

    fn append(&mut self, later: Self) {
        self.items.extend(later.items);
        self.errors.extend(later.errors);
        self.damage.extend(later.damage);
        // The joined decoder counts `earlier + (later - later's base)`: so does the sink.
        self.last = (
            self.last.0 + later.last.0 - later.base.0,
            self.last.1 + later.last.1 - later.base.1,
        );
    }
}

fn config() -> ScanConfig {
    ScanConfig {
        label: TimeLabel::GpsWeek { week: 2400 },
        ..ScanConfig::default()
    }
}

/// The decoder's statistics, compared whole.
fn stats(d: &ScanDecoder) -> String {
    let clock = d.tagger().clock();
    format!(
        "{:?} {:?} {:?} {} {} {} {:?} {:?}",
        d.packet_counts(),
        d.framer().stats(),
        d.assembler().stats(),
        d.decode_errors(),
        d.gps_out_of_range(),
        d.other_packets(),
        clock.stats(),
        clock.drift_ppm(),
    )
}

/// One decoder over the whole file.
fn serial(bytes: &[u8]) -> (Seen, String) {
    let mut d = ScanDecoder::new(config());
    let mut seen = Seen::default();
    let mut pos = 0;
    d.decode_slice(bytes, &mut pos, true, &mut seen);
    (seen, stats(&d))
}

fn file_of(bytes: &[u8]) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(bytes).unwrap();
    f.flush().unwrap();
    f
}

fn plan(ranges: usize, read_bytes: usize, len: usize) -> RangePlan {
    RangePlan {
        ranges,
        read_bytes,
        prefix_bytes: 2_048,
        warmup_pulses: 3,
        max_warmup_bytes: len as u64,
        min_range_bytes: 4_096,
    }
}

fn by_ranges(bytes: &[u8], plan: &RangePlan) -> (Seen, String, onesite::scan::ranges::RangeReport) {
    let file = file_of(bytes);
    let (d, seen, report) = decode_ranges(
        file.as_file(),
        bytes.len() as u64,
        config(),
        plan,
        Seen::default,
        |_| {},
    )
    .unwrap();
    (seen, stats(&d), report)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn ranges_give_what_one_decoder_gives(
        scan in scan(),
        ranges in 2usize..5,
        read_bytes in 1usize..40_000,
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let mut bytes = write(&scan);
        if truncate {
            let keep = bytes.len() / 2 + cut.index(bytes.len() / 2);
            bytes.truncate(keep);
        }
        let (want, want_stats) = serial(&bytes);
        let plan = plan(ranges, read_bytes, bytes.len());
        let (got, got_stats, report) = by_ranges(&bytes, &plan);
        prop_assert_eq!(&got_stats, &want_stats);
        prop_assert_eq!(&got.errors, &want.errors);
        prop_assert_eq!(&got.damage, &want.damage);
        prop_assert_eq!(got.items.len(), want.items.len());
        prop_assert!(got.items == want.items, "items differ ({:?})", report);
        if scan.damage == Damage::None && !truncate {
            // A clean scan joins every range that warmed up.
            prop_assert_eq!(report.joined, report.warmed, "{:?}", report);
        }
    }
}

/// The ranges do run and join on clean scans, and a scan whose units change mid-stream is
/// decoded the same way when a later range, warmed up on the old units, cannot join.
#[test]
fn clean_scans_join_and_a_changed_unit_falls_back_to_one_decoder() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut joined, mut rejoined) = (0, 0);
    for k in 0..12 {
        let mut scan = scan().new_tree(&mut runner).unwrap().current();
        scan.packed = k % 2 == 1;
        // 12 s of counter time: 12 pulses, 4 a range.
        scan.dt = (12 * TICKS_PER_S / scan.echoes.len() as u64) as u32;
        scan.damage = if k < 6 {
            Damage::None
        } else {
            // Early, before any later range's start: its prefix holds the old units.
            Damage::NewUnits { at: 100 }
        };
        let bytes = write(&scan);
        let (want, want_stats) = serial(&bytes);
        let (got, got_stats, report) = by_ranges(&bytes, &plan(3, 8_192, bytes.len()));
        assert_eq!(got_stats, want_stats);
        assert!(got.items == want.items && got.damage == want.damage);
        assert_eq!(report.planned, 3);
        if k < 6 {
            assert_eq!(report.joined, 2, "{report:?}");
        } else {
            assert!(report.rejoined_at.is_some(), "{report:?}");
        }
        joined += report.joined;
        rejoined += usize::from(report.rejoined_at.is_some());
    }
    assert!(joined >= 12 && rejoined == 6);
}

/// A clean scan, 12 s of counter time, written to a file.
fn clean_file(packed: bool, damage: Damage) -> (Vec<u8>, tempfile::NamedTempFile) {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let mut scan = scan().new_tree(&mut runner).unwrap().current();
    scan.packed = packed;
    // Halfway through the scan.
    let half = scan.echoes.len() / 2;
    scan.damage = match damage {
        Damage::None => Damage::None,
        Damage::Garbage { .. } => Damage::Garbage { at: half },
        Damage::WildPulse { .. } => Damage::WildPulse { at: half },
        Damage::NewUnits { .. } => Damage::NewUnits { at: half },
        Damage::NewHeader { .. } => Damage::NewHeader { at: half },
    };
    scan.dt = (12 * TICKS_PER_S / scan.echoes.len() as u64) as u32;
    let bytes = write(&scan);
    let file = file_of(&bytes);
    (bytes, file)
}

/// `onesite decode rxp --summary`'s own sink: the summary text, report line and damage
/// reports of three joined ranges are those of one decoder.
#[test]
fn the_summary_of_three_ranges_is_the_summary_of_one() {
    use onesite::cli::decode_rxp::summary_of_path;
    for (packed, damage) in [
        (false, Damage::None),
        (true, Damage::None),
        (false, Damage::Garbage { at: 0 }),
        (true, Damage::WildPulse { at: 0 }),
        (false, Damage::NewHeader { at: 0 }),
    ] {
        let (bytes, file) = clean_file(packed, damage);
        let label = TimeLabel::GpsWeek { week: 2400 };
        let one = summary_of_path(file.path(), label, &plan(1, 8_192, bytes.len())).unwrap();
        let three = summary_of_path(file.path(), label, &plan(3, 8_192, bytes.len())).unwrap();
        assert_eq!(one.ranges.planned, 1);
        // Every range that warmed up joined (a new header may leave one too few pulses).
        assert!(three.ranges.joined >= 1, "{:?} {damage:?}", three.ranges);
        assert_eq!(
            three.ranges.joined, three.ranges.warmed,
            "{:?}",
            three.ranges
        );
        assert_eq!(three.text, one.text);
        assert_eq!(three.report, one.report);
        assert_eq!(three.damage, one.damage);
        if !matches!(damage, Damage::NewHeader { .. }) {
            assert!(one.text.contains("pulses accepted 12"), "{}", one.text);
        }
        match damage {
            Damage::Garbage { .. } => assert_eq!(one.damage.len(), 1, "{:?}", one.damage),
            Damage::WildPulse { .. } => assert!(one.text.contains("rejected 1"), "{}", one.text),
            _ => {}
        }
    }
}

/// `onesite calibrate`'s scene path: the scene (kept points in order, statistics, the cap),
/// errors and digest of three joined ranges are those of one decoder.
#[test]
fn a_scene_read_in_three_ranges_is_the_scene_read_by_one() {
    use onesite::calib::scene::SceneBufferConfig;
    use onesite::calib::scene_rxp::{read_scene, read_scene_file};
    for (packed, cap) in [(false, 2_000_000), (true, 2_000_000), (false, 100)] {
        let (bytes, file) = clean_file(packed, Damage::Garbage { at: 0 });
        let buffer = SceneBufferConfig {
            max_kept_points: cap,
            ..SceneBufferConfig::default()
        };
        let one = read_scene(&bytes[..], config(), buffer, |_| {}).unwrap();
        let three = read_scene_file(
            file.as_file(),
            bytes.len() as u64,
            config(),
            buffer,
            &plan(3, 8_192, bytes.len()),
            |_| {},
        )
        .unwrap();
        assert_eq!(
            three.ranges.as_ref().unwrap().joined,
            2,
            "{:?}",
            three.ranges
        );
        assert_eq!(three.scene.points, one.scene.points);
        assert_eq!(three.scene.stats, one.scene.stats);
        assert_eq!(three.decode_errors, one.decode_errors);
        assert_eq!(three.digest, one.digest);
        if cap == 100 {
            assert!(one.scene.stats.echoes_over_cap > 0);
        }
    }
}

/// Where a garbage run is cut by a warm-up's last read: after the shot packet that follows
/// each `pps_sync` of `bytes` (a plain shot packet has a fixed length, so it ends without the
/// next marker, and it releases the pulse held behind the shot before it): stream offsets.
fn after_the_shot_after_each_pulse(bytes: &[u8]) -> Vec<usize> {
    let mut framer = onesite_rxp::RxpFramer::new();
    let mut pos = 0;
    let mut out = Vec::new();
    let mut after_pulse = false;
    while let Ok(Some(p)) = framer.decode_slice(bytes, &mut pos) {
        if p.id == onesite_rxp::PacketId::PPS_SYNC {
            after_pulse = true;
        } else if after_pulse
            && (p.id == onesite_rxp::PacketId::LASER_SHOT_2ANGLES
                || p.id == onesite_rxp::PacketId::LASER_SHOT_2ANGLES_HR)
        {
            out.push(pos);
            after_pulse = false;
        }
    }
    out
}

/// Garbage longer than a read, right after a pulse of a later range's warm-up (after the
/// shot that releases it): the warm-up's last read ends inside it, so the cut falls in a hunt for a marker. The earlier range stops
/// there without reporting what it skipped; the later one reports all of it, as one decoder
/// does (it reported only what it skipped past the cut; found by review).
#[test]
fn garbage_across_a_cut_is_reported_whole() {
    const GARBAGE: usize = 9_001;
    use onesite::cli::decode_rxp::summary_of_path;
    let label = TimeLabel::GpsWeek { week: 2400 };
    let (clean, _) = clean_file(false, Damage::None);
    let pulses: Vec<usize> = after_the_shot_after_each_pulse(&clean)
        .into_iter()
        .filter(|&at| at > clean.len() / 2)
        .take(6)
        .collect();
    assert_eq!(pulses.len(), 6);
    let mut straddled = 0;
    for at in pulses {
        let mut bytes = clean[..at].to_vec();
        // Longer than a read (reads are at least 4 KiB).
        bytes.extend(std::iter::repeat_n(0x11u8, GARBAGE));
        bytes.extend_from_slice(&clean[at..]);
        let file = file_of(&bytes);
        let one = summary_of_path(file.path(), label, &plan(1, 4_096, bytes.len())).unwrap();
        let two = summary_of_path(file.path(), label, &plan(2, 4_096, bytes.len())).unwrap();
        assert_eq!(two.ranges.joined, 1, "{:?}", two.ranges);
        let garbage = at as u64..(at + GARBAGE) as u64;
        straddled += usize::from(garbage.contains(&two.ranges.cuts[0]));
        assert_eq!(one.damage.len(), 1, "{:?}", one.damage);
        assert_eq!(two.damage, one.damage, "garbage after byte {at}");
        assert_eq!((two.text, two.report), (one.text, one.report));
    }
    assert!(straddled > 0, "no cut inside the garbage");
}

/// A file shorter than the length given (shortened after it was measured) and one longer
/// (still being written): the ranges end where the file ends, as one decoder does, and do not
/// wait for bytes that will not come (a warm-up that met the end spun for ever; found by
/// review).
#[test]
fn a_file_that_changed_length_is_decoded_to_its_end() {
    let (bytes, file) = clean_file(true, Damage::None);
    let (want, want_stats) = serial(&bytes);
    for len in [bytes.len() as u64 * 2, bytes.len() as u64 / 2] {
        let (tx, rx) = std::sync::mpsc::channel();
        let path = file.path().to_path_buf();
        std::thread::spawn(move || {
            let f = std::fs::File::open(path).unwrap();
            let plan = plan(3, 8_192, len as usize);
            let r = decode_ranges(&f, len, config(), &plan, Seen::default, |_| {});
            let _ = tx.send(r.map(|(d, seen, report)| (stats(&d), seen, report)));
        });
        let (got_stats, got, report) = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("decode_ranges returns")
            .unwrap();
        assert_eq!(report.bytes, bytes.len() as u64, "length given {len}");
        assert_eq!(got_stats, want_stats, "length given {len}");
        assert!(got.items == want.items && got.damage == want.damage);
    }
}
