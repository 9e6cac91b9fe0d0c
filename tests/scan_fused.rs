//! The fused path of `ScanDecoder::decode_slice` (shot and echo packets framed, assembled and
//! time-tagged in one loop, `onesite_rxp::fused`) against the general path of the same
//! decoder (`set_fused(false)`: framer, assembler queue, event drain, as before the fused
//! loop) and against `ScanDecoder::decode` over a `BytesMut`: random scans written with the
//! crate's own `RxpWriter`, plain and packed shots, 32-bit and hr forms, short and long ids,
//! PPS records, line markers, values that need escapes, garbage, truncation and arbitrary
//! chunking give exactly the same events, errors, damage reports and statistics.

use bytes::BytesMut;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use onesite::timetag::TimeLabel;
use onesite_rxp::packet::{Header, PpsSource, PpsSync, RawEcho, ShotValues, Units};
use onesite_rxp::{PacketId, RxpError, RxpWriter};
use proptest::prelude::*;

/// One thing the random scan writes.
#[derive(Debug, Clone)]
enum Item {
    /// A shot `dt` ticks after the previous one, with its echoes.
    Shot {
        dt: u32,
        line: i64,
        frame: i64,
        echoes: Vec<RawEcho>,
    },
    /// A group of packed shots (plain streams write them one by one).
    Group(Vec<(u32, i64, i64, Vec<RawEcho>)>),
    /// A `pps_sync` `late` ticks before the current counter, labelled `ms`.
    Pps { late: u32, ms: u64 },
    /// `line_start_up` / `line_stop`.
    Line(bool),
    /// Bytes that are not a packet.
    Garbage(Vec<u8>),
    /// A raw packet of an id the fused path does not take (or does, with odd lengths).
    Raw(u16, Vec<u32>),
}

/// Raw values around the marker and escape patterns as well as ordinary ones.
fn word() -> impl Strategy<Value = u32> {
    prop_oneof![
        4 => any::<u32>(),
        1 => (0u32..=0xFF).prop_map(|b| 0xFFFF_FF00 | b),
        1 => Just(0),
    ]
}

fn echo() -> impl Strategy<Value = RawEcho> {
    (word(), any::<u16>(), any::<i16>(), 0u16..40, any::<i16>()).prop_map(
        |(range, ampl, refl, flags, dev)| RawEcho {
            range: range as i32,
            ampl,
            refl,
            flags,
            dev,
        },
    )
}

fn shot() -> impl Strategy<Value = (u32, i64, i64, Vec<RawEcho>)> {
    (
        prop_oneof![8 => 1u32..4_000, 1 => any::<u32>()],
        0i64..(1 << 24),
        prop_oneof![4 => 0i64..(1 << 20), 1 => Just(0xFFFF_FFF0i64)],
        prop::collection::vec(echo(), 0..4),
    )
}

fn item() -> impl Strategy<Value = Item> {
    prop_oneof![
        30 => shot().prop_map(|(dt, line, frame, echoes)| Item::Shot { dt, line, frame, echoes }),
        6 => prop::collection::vec(shot(), 1..40).prop_map(Item::Group),
        3 => (0u32..100_000, 0u64..700_000_000).prop_map(|(late, ms)| Item::Pps { late, ms }),
        2 => any::<bool>().prop_map(Item::Line),
        1 => prop::collection::vec(any::<u8>(), 1..24).prop_map(Item::Garbage),
        1 => (
            prop_oneof![Just(10u16), Just(42), Just(45), Just(46), Just(47), Just(48), Just(3)],
            prop::collection::vec(word(), 0..6)
        )
            .prop_map(|(main, words)| Item::Raw(main, words)),
    ]
}

/// How the stream is written.
#[derive(Debug, Clone, Copy)]
struct Form {
    packed: bool,
    hr: bool,
    short_ids: bool,
}

fn form() -> impl Strategy<Value = Form> {
    (any::<bool>(), any::<bool>(), any::<bool>()).prop_map(|(packed, hr, short_ids)| Form {
        packed,
        hr,
        short_ids,
    })
}

/// The stream's bytes.
fn write(form: Form, items: &[Item]) -> Vec<u8> {
    let mut w = RxpWriter::new();
    let id_table = if form.short_ids {
        vec![
            PacketId::LASER_SHOT_2ANGLES,
            PacketId::LASER_SHOT_2ANGLES_HR,
            PacketId::ECHO,
            PacketId::PACKED_KEY_SHOT,
            PacketId::PACKED_FRAME_SHOT,
            PacketId::PACKED_KEY_ECHO,
            PacketId::PACKED_FRAME_ECHO,
            PacketId::PACKED_KEY_SHOT_HR,
            PacketId::PACKED_FRAME_SHOT_HR,
            PacketId::PACKED_KEY_ECHO_HR,
            PacketId::PACKED_FRAME_ECHO_HR,
            PacketId::PPS_SYNC,
            PacketId::LINE_STOP,
        ]
    } else {
        Vec::new()
    };
    w.preamble().header(&Header {
        type_id: "VZ-400".into(),
        build: "test".into(),
        serial: "S0001".into(),
        id_table,
    });
    w.write(&Units {
        level: 2,
        range_unit_m: 0.00025,
        line_circle_count: 2_304_000,
        frame_circle_count: 1_382_400,
        time_unit_s: 1.0e-7,
        amplitude_unit_db: Some(0.01),
        time_unit_hi_prec_s: Some(1.0e-7 / 65536.0),
        ..Units::default()
    });
    let mut out = Vec::new();
    let mut systime: u64 = 5_000_000;
    let shot_values = |dt: u32, line: i64, frame: i64, n: usize, systime: &mut u64| {
        *systime = systime.wrapping_add(u64::from(dt));
        let t = if form.hr {
            *systime << 16
        } else {
            *systime & 0xFFFF_FFFF
        };
        ShotValues {
            systime: t,
            num_echoes: n as u8,
            line_angle: line,
            frame_angle: frame,
        }
    };
    for item in items {
        match item {
            Item::Shot {
                dt,
                line,
                frame,
                echoes,
            } => {
                let s = shot_values(*dt, *line, *frame, echoes.len(), &mut systime);
                if form.packed {
                    w.packed_shots_with_echoes(form.hr, &[s], echoes);
                } else {
                    w.plain_shot(form.hr, &s, echoes);
                }
            }
            Item::Group(shots) => {
                let mut values = Vec::new();
                let mut all = Vec::new();
                for (dt, line, frame, echoes) in shots {
                    values.push(shot_values(*dt, *line, *frame, echoes.len(), &mut systime));
                    all.extend_from_slice(echoes);
                }
                if form.packed {
                    w.packed_shots_with_echoes(form.hr, &values, &all);
                } else {
                    let mut at = 0;
                    for s in &values {
                        let n = usize::from(s.num_echoes);
                        w.plain_shot(form.hr, s, &all[at..at + n]);
                        at += n;
                    }
                }
            }
            Item::Pps { late, ms } => {
                w.write(&PpsSync {
                    source: PpsSource::PpsSync,
                    systime: systime.wrapping_sub(u64::from(*late)) & 0xFFFF_FFFF,
                    pps: *ms,
                    utc: None,
                    stream_offset: 0,
                });
            }
            Item::Line(true) => {
                w.marker(PacketId::LINE_START_UP);
            }
            Item::Line(false) => {
                w.marker(PacketId::LINE_STOP);
            }
            Item::Garbage(bytes) => {
                out.extend_from_slice(&w.take());
                out.extend_from_slice(bytes);
            }
            Item::Raw(main, words) => {
                let sub = if *main == 10 { 2 } else { 0 };
                w.raw(PacketId::new(*main, sub), words);
            }
        }
    }
    out.extend_from_slice(&w.take());
    out
}

/// Everything a decoder run gave, in order.
#[derive(Debug, Default, PartialEq)]
struct Run {
    events: Vec<ScanEvent>,
    errors: Vec<String>,
    /// (framer garbage, assembler inconsistencies, stream offset) whenever one of the two grew
    /// after a packet: what `onesite decode rxp` reports as damage.
    damage: Vec<(u64, u64, u64)>,
    seen: (u64, u64),
}

impl ScanSink for Run {
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        self.events.push(ScanEvent::Echo(echo.record()));
    }
    fn event(&mut self, event: ScanEvent) {
        self.events.push(event);
    }
    fn error(&mut self, error: RxpError, decoder: &ScanDecoder) {
        self.errors
            .push(format!("{} at {error}", decoder.framer().stream_offset()));
    }
    fn after_packet(&mut self, d: &ScanDecoder) {
        let now = (
            d.framer().stats().garbage_bytes,
            d.assembler().stats().inconsistencies(),
        );
        if now != self.seen {
            self.seen = now;
            self.damage.push((now.0, now.1, d.framer().stream_offset()));
        }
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
    format!(
        "{:?} {:?} {:?} {} {} {} {:?}",
        d.packet_counts(),
        d.framer().stats(),
        d.assembler().stats(),
        d.decode_errors(),
        d.gps_out_of_range(),
        d.other_packets(),
        d.tagger().clock().stats(),
    )
}

/// `bytes` through `decode_slice` in pieces of `chunks` (cycled), the undecoded rest kept at
/// the front of the buffer.
fn by_slice(bytes: &[u8], chunks: &[usize], fused: bool) -> (Run, String) {
    let mut d = ScanDecoder::new(config());
    d.set_fused(fused);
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
    (run, stats(&d))
}

/// `bytes` through `ScanDecoder::decode` over a `BytesMut` (events and errors only).
fn by_bytes_mut(bytes: &[u8], chunk: usize) -> (Vec<ScanEvent>, usize, String) {
    let mut d = ScanDecoder::new(config());
    let mut buf = BytesMut::new();
    let (mut events, mut errors) = (Vec::new(), 0);
    let mut take = |r: Result<Option<ScanEvent>, RxpError>| match r {
        Ok(Some(e)) => {
            events.push(e);
            true
        }
        Ok(None) => false,
        Err(_) => {
            errors += 1;
            true
        }
    };
    for piece in bytes.chunks(chunk) {
        buf.extend_from_slice(piece);
        while take(d.decode(&mut buf)) {}
    }
    while take(d.decode_eof(&mut buf)) {}
    (events, errors, stats(&d))
}

/// Equal events; NaN fields (a metadata packet's float from random words) equal when their
/// text is.
fn same(a: &[ScanEvent], b: &[ScanEvent]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x == y || format!("{x:?}") == format!("{y:?}"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, ..ProptestConfig::default() })]

    #[test]
    fn fused_path_gives_what_the_general_path_gives(
        form in form(),
        items in prop::collection::vec(item(), 1..120),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
        chunks in prop::collection::vec(1usize..3_000, 1..6),
    ) {
        let mut bytes = write(form, &items);
        if truncate {
            let n = cut.index(bytes.len() + 1);
            bytes.truncate(n);
        }
        let (want, want_stats) = by_slice(&bytes, &chunks, false);
        let (got, got_stats) = by_slice(&bytes, &chunks, true);
        prop_assert_eq!(&got_stats, &want_stats);
        prop_assert_eq!(&got.errors, &want.errors);
        prop_assert_eq!(&got.damage, &want.damage);
        prop_assert_eq!(got.events.len(), want.events.len());
        prop_assert!(same(&got.events, &want.events), "events differ");
        // In one piece, and against the `BytesMut` path.
        let (whole, whole_stats) = by_slice(&bytes, &[bytes.len().max(1)], true);
        prop_assert_eq!(&whole_stats, &want_stats);
        prop_assert!(same(&whole.events, &want.events), "events differ in one piece");
        let (events, errors, bm_stats) = by_bytes_mut(&bytes, chunks[0]);
        prop_assert_eq!(errors, want.errors.len());
        prop_assert_eq!(&bm_stats, &want_stats);
        prop_assert!(same(&events, &want.events), "events differ from the BytesMut path");
    }
}

/// The generator reaches what the property is about: echoes through the fused path in both
/// encodings, escapes, garbage, decode errors and damage reports.
#[test]
fn random_scans_exercise_the_fused_path_and_its_fallbacks() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut echoes, mut escapes, mut garbage, mut errors, mut damage) = (0, 0, 0, 0, 0);
    for packed in [false, true] {
        for _ in 0..20 {
            let items = prop::collection::vec(item(), 100..120)
                .new_tree(&mut runner)
                .unwrap()
                .current();
            let form = Form {
                packed,
                hr: packed,
                short_ids: true,
            };
            let bytes = write(form, &items);
            let mut d = ScanDecoder::new(config());
            let mut run = Run::default();
            let mut pos = 0;
            d.decode_slice(&bytes, &mut pos, true, &mut run);
            echoes += run
                .events
                .iter()
                .filter(|e| matches!(e, ScanEvent::Echo(_)))
                .count();
            escapes += d.framer().stats().escapes;
            garbage += d.framer().stats().garbage_bytes;
            errors += run.errors.len();
            damage += run.damage.len();
        }
        assert!(echoes > 1_000, "{echoes} echoes (packed {packed})");
    }
    assert!(escapes > 10 && garbage > 10 && errors > 0 && damage > 0);
}
