//! Property tests of the packed shot/echo rules and the assembler.
//!
//! 1. Random packed groups built by the test side from random deltas (its own bit packer and
//!    its own accumulation of the reference's rules) decode to the test side's shots and echoes.
//! 2. The crate's writer (packed hr, packed 32-bit, plain forms) round-trips random shot and
//!    echo sequences through the reader, including key restarts where deltas overflow, 32-bit
//!    systime wrap-around and escape-triggering values.

mod common;

use bytes::BytesMut;
use common::{stream, Pack, TestPacket};
use onesite_rxp::packet::{RawEcho, ShotValues};
use onesite_rxp::{Echo, EchoType, Measurement, PacketId, RxpReader, RxpWriter};
use proptest::prelude::*;

const RANGE_UNIT: u32 = 0x3983_126F;
const TIME_UNIT: u32 = 0x340A_223D;

fn units_packet() -> TestPacket {
    let mut k = Pack::new(192);
    k.put(0, 32, u64::from(RANGE_UNIT))
        .put(32, 32, 2_304_000)
        .put(64, 32, 1_382_400)
        .put(96, 32, u64::from(TIME_UNIT))
        .put(128, 32, 0x3C23_D70A)
        .put(160, 32, 0x2C0A_223D);
    TestPacket::long(PacketId::new(2, 2), k.words())
}

fn header_packet() -> TestPacket {
    let mut words = Pack::new(384).words();
    words.extend([
        PacketId::PACKED_KEY_SHOT_HR.to_word(),
        PacketId::PACKED_FRAME_SHOT_HR.to_word(),
        PacketId::PACKED_KEY_ECHO_HR.to_word(),
        PacketId::PACKED_FRAME_ECHO_HR.to_word(),
    ]);
    TestPacket::long(PacketId::HEADER, words)
}

fn short_or_long(id: PacketId, payload: Vec<u32>) -> TestPacket {
    let table = [
        PacketId::PACKED_KEY_SHOT_HR,
        PacketId::PACKED_FRAME_SHOT_HR,
        PacketId::PACKED_KEY_ECHO_HR,
        PacketId::PACKED_FRAME_ECHO_HR,
    ];
    match table.iter().position(|t| *t == id) {
        Some(k) => TestPacket::short(id, k as u8 + 1, payload),
        None => TestPacket::long(id, payload),
    }
}

/// One random echo: (starts a new key, absolute values for a key, delta for a frame).
type EchoSpec = (bool, RawEcho, (i32, i16, i16, u8, i16));

#[derive(Debug, Clone)]
struct ShotGroup {
    hr: bool,
    key: (u64, u8, u32, u32),
    base: (u32, u8, i16, i16),
    /// (systime, line, frame, num_echoes)
    deltas: Vec<(i32, i8, i8, u8)>,
    with_frame: bool,
    pps_between: bool,
}

/// One echo item: a new key (absolute values) or a frame delta.
#[derive(Debug, Clone)]
enum EchoItem {
    Key(RawEcho),
    Delta(i32, i16, i16, u8, i16),
}

fn shot_group() -> impl Strategy<Value = ShotGroup> {
    any::<bool>().prop_flat_map(|hr| {
        let (dt_max, ds) = if hr {
            (1u32 << 20, 1i32 << 17)
        } else {
            (255, 2)
        };
        (
            (
                any::<u64>(),
                0u8..4,
                100_000u32..(1 << 24) - 100_000,
                100_000u32..u32::MAX - 100_000,
            ),
            (0..dt_max, 0u8..4, -300i16..300, -300i16..300),
            proptest::collection::vec((-ds..ds, -16i8..16, -16i8..16, 0u8..4), 0..40),
            any::<bool>(),
            any::<bool>(),
        )
            .prop_map(move |(key, base, mut deltas, with_frame, pps_between)| {
                let mask = if hr { u64::MAX >> 8 } else { 0xFFFF_FFFF };
                // A 32-bit frame always reads as an odd number of 16-bit deltas.
                if !hr && deltas.len() % 2 == 0 && deltas.pop().is_none() {
                    deltas.push((0, 0, 0, 1));
                }
                ShotGroup {
                    hr,
                    key: (key.0 & mask, key.1, key.2, key.3),
                    base,
                    deltas,
                    with_frame,
                    pps_between,
                }
            })
    })
}

/// The test side's shots of a group, by the reference's rule.
fn group_shots(g: &ShotGroup) -> Vec<ShotValues> {
    let mask = if g.hr { u64::MAX } else { 0xFFFF_FFFF };
    let mut s = ShotValues {
        systime: g.key.0,
        num_echoes: g.key.1,
        line_angle: i64::from(g.key.2),
        frame_angle: i64::from(g.key.3),
    };
    let mut out = vec![s];
    if !g.with_frame {
        return out;
    }
    let (dt, n, dl, df) = g.base;
    s = ShotValues {
        systime: s.systime.wrapping_add(u64::from(dt)) & mask,
        num_echoes: n,
        line_angle: s.line_angle + i64::from(dl),
        frame_angle: s.frame_angle + i64::from(df),
    };
    out.push(s);
    for &(t, l, f, n) in &g.deltas {
        s = ShotValues {
            systime: (s.systime as i128 + i128::from(dt) + i128::from(t)) as u64 & mask,
            num_echoes: n,
            line_angle: s.line_angle + i64::from(dl) + i64::from(l),
            frame_angle: s.frame_angle + i64::from(df) + i64::from(f),
        };
        out.push(s);
    }
    out
}

fn shot_packets(g: &ShotGroup) -> Vec<TestPacket> {
    let (tw, o) = if g.hr { (64, 64) } else { (32, 32) };
    let mut k = Pack::default();
    k.put(0, tw, g.key.0)
        .put(o, 8, u64::from(g.key.1))
        .put(o + 8, 24, u64::from(g.key.2))
        .put(o + 32, 32, u64::from(g.key.3));
    let key_id = if g.hr {
        PacketId::PACKED_KEY_SHOT_HR
    } else {
        PacketId::PACKED_KEY_SHOT
    };
    let mut out = vec![short_or_long(key_id, k.words())];
    if g.pps_between {
        out.push(TestPacket::long(PacketId::PPS_SYNC, vec![7, 8]));
    }
    if g.with_frame {
        let (dt, n, dl, df) = g.base;
        let mut k = Pack::default();
        if g.hr {
            k.put(0, 28, u64::from(dt))
                .put(28, 4, u64::from(n))
                .put(32, 16, dl as u16 as u64)
                .put(48, 16, df as u16 as u64);
            for (i, &(t, l, f, n)) in g.deltas.iter().enumerate() {
                let b = 64 + 32 * i;
                k.put(b, 18, t as u64)
                    .put(b + 18, 5, l as u64)
                    .put(b + 23, 5, f as u64)
                    .put(b + 28, 4, u64::from(n));
            }
        } else {
            k.put(0, 8, u64::from(dt))
                .put(8, 8, u64::from(n))
                .put(16, 16, dl as u16 as u64)
                .put(32, 16, df as u16 as u64);
            for (i, &(t, l, f, n)) in g.deltas.iter().enumerate() {
                let b = 48 + 16 * i;
                k.put(b, 2, t as u64)
                    .put(b + 2, 5, l as u64)
                    .put(b + 7, 5, f as u64)
                    .put(b + 12, 4, u64::from(n));
            }
        }
        let id = if g.hr {
            PacketId::PACKED_FRAME_SHOT_HR
        } else {
            PacketId::PACKED_FRAME_SHOT
        };
        out.push(short_or_long(id, k.words()));
    }
    out
}

fn echo_item() -> impl Strategy<Value = EchoSpec> {
    (
        prop::bool::weighted(0.1),
        (
            prop_oneof![any::<i32>(), -256i32..0],
            any::<u16>(),
            any::<i16>(),
            any::<u16>(),
            any::<i16>(),
        )
            .prop_map(|(range, ampl, refl, flags, dev)| RawEcho {
                range,
                ampl,
                refl,
                flags,
                dev,
            }),
        (
            -(1i32 << 22)..(1 << 22),
            -2048i16..2048,
            -2048i16..2048,
            0u8..16,
            -256i16..256,
        ),
    )
}

/// The test side's encoding of an echo sequence: keys and frames of at most 256 elements, and
/// the absolute echoes it stands for.
fn echo_packets(hr: bool, items: &[EchoSpec]) -> (Vec<TestPacket>, Vec<RawEcho>) {
    let (key_id, frame_id) = if hr {
        (PacketId::PACKED_KEY_ECHO_HR, PacketId::PACKED_FRAME_ECHO_HR)
    } else {
        (PacketId::PACKED_KEY_ECHO, PacketId::PACKED_FRAME_ECHO)
    };
    // Field widths of a delta: hr {25,12,12,4,11}, else {23,14,14,4,9}.
    let (wr, wa, wf, wd) = if hr {
        (25, 12, 12, 11)
    } else {
        (23, 14, 14, 9)
    };
    let mut packets = Vec::new();
    let mut echoes: Vec<RawEcho> = Vec::new();
    let mut frame: Option<Pack> = None;
    let mut in_frame = 0;
    let flush = |frame: &mut Option<Pack>, packets: &mut Vec<TestPacket>| {
        if let Some(k) = frame.take() {
            packets.push(short_or_long(frame_id, k.words()));
        }
    };
    for (i, (is_key, abs, d)) in items.iter().enumerate() {
        let item = if i == 0 || *is_key || in_frame == 256 {
            EchoItem::Key(*abs)
        } else {
            EchoItem::Delta(
                d.0.clamp(-(1 << (wr - 1)), (1 << (wr - 1)) - 1),
                d.1.clamp(-(1 << (wa - 1)), (1 << (wa - 1)) - 1),
                d.2.clamp(-(1 << (wf - 1)), (1 << (wf - 1)) - 1),
                d.3,
                d.4.clamp(-(1 << (wd - 1)), (1 << (wd - 1)) - 1),
            )
        };
        match item {
            EchoItem::Key(e) => {
                flush(&mut frame, &mut packets);
                let mut k = Pack::default();
                k.put(0, 32, e.range as u32 as u64)
                    .put(32, 16, u64::from(e.ampl))
                    .put(48, 16, e.refl as u16 as u64)
                    .put(64, 16, u64::from(e.flags))
                    .put(80, 16, e.dev as u16 as u64);
                packets.push(short_or_long(key_id, k.words()));
                echoes.push(e);
                in_frame = 0;
            }
            EchoItem::Delta(r, a, x, f, d) => {
                let prev = *echoes.last().unwrap();
                let k = frame.get_or_insert_with(Pack::default);
                let b = 64 * in_frame;
                let l: [(usize, usize); 5] = if hr {
                    [(0, 25), (25, 12), (37, 12), (49, 4), (53, 11)]
                } else {
                    [(0, 23), (23, 14), (37, 14), (51, 4), (55, 9)]
                };
                k.put(b + l[0].0, l[0].1, r as u64)
                    .put(b + l[1].0, l[1].1, a as u64)
                    .put(b + l[2].0, l[2].1, x as u64)
                    .put(b + l[3].0, l[3].1, u64::from(f))
                    .put(b + l[4].0, l[4].1, d as u64);
                k.put(
                    b + 63,
                    1,
                    k.bits.get(b + 63).copied().unwrap_or(false) as u64,
                );
                echoes.push(RawEcho {
                    range: prev.range.wrapping_add(r),
                    ampl: prev.ampl.wrapping_add(a as u16),
                    refl: prev.refl.wrapping_add(x),
                    flags: u16::from(f),
                    dev: prev.dev.wrapping_add(d),
                });
                in_frame += 1;
            }
        }
    }
    flush(&mut frame, &mut packets);
    (packets, echoes)
}

fn read_echoes(bytes: &[u8], chunk: usize) -> (Vec<Echo>, RxpReader) {
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::new();
    let mut out = Vec::new();
    for piece in bytes.chunks(chunk.max(1)) {
        buf.extend_from_slice(piece);
        while let Some(m) = reader.decode(&mut buf).unwrap() {
            if let Measurement::Echo(e) = m {
                out.push(e);
            }
        }
    }
    while let Some(m) = reader.decode_eof(&mut buf).unwrap() {
        if let Measurement::Echo(e) = m {
            out.push(e);
        }
    }
    assert_eq!(read_echoes_slice(bytes, chunk), out, "decode_slice differs");
    (out, reader)
}

/// [`read_echoes`] through the zero-copy path.
fn read_echoes_slice(bytes: &[u8], chunk: usize) -> Vec<Echo> {
    let mut reader = RxpReader::new();
    let mut buf: Vec<u8> = Vec::new();
    let mut out = Vec::new();
    for piece in bytes.chunks(chunk.max(1)) {
        buf.extend_from_slice(piece);
        let mut pos = 0;
        while let Some(m) = reader.decode_slice(&buf, &mut pos, false).unwrap() {
            if let Measurement::Echo(e) = m {
                out.push(e);
            }
        }
        buf.drain(..pos);
    }
    let mut pos = 0;
    while let Some(m) = reader.decode_slice(&buf, &mut pos, true).unwrap() {
        if let Measurement::Echo(e) = m {
            out.push(e);
        }
    }
    out
}

/// Expected (shot index, shot, echo, return number, returns) when `echoes` are dealt to `shots`.
fn deal(
    shots: &[ShotValues],
    echoes: &[RawEcho],
    first_index: u64,
) -> Vec<(u64, ShotValues, RawEcho, u8, u8)> {
    let mut out = Vec::new();
    let mut it = echoes.iter();
    for (i, s) in shots.iter().enumerate() {
        for n in 1..=s.num_echoes {
            if let Some(e) = it.next() {
                out.push((first_index + i as u64, *s, *e, n, s.num_echoes));
            }
        }
    }
    out
}

fn check(got: &[Echo], want: &[(u64, ShotValues, RawEcho, u8, u8)]) -> Result<(), TestCaseError> {
    prop_assert_eq!(got.len(), want.len());
    for (e, (index, s, r, n, count)) in got.iter().zip(want) {
        prop_assert_eq!(e.shot_index, *index);
        prop_assert_eq!(
            (e.systime, e.line_angle_raw, e.frame_angle_raw),
            (s.systime, s.line_angle, s.frame_angle)
        );
        prop_assert_eq!(
            (
                e.range_raw,
                e.amplitude_raw,
                e.reflectance_raw,
                e.flags,
                e.deviation
            ),
            (r.range, r.ampl, r.refl, r.flags, r.dev)
        );
        prop_assert_eq!((e.return_number, e.num_returns), (*n, *count));
        prop_assert_eq!(e.echo_type, EchoType::of(*n, *count));
        prop_assert_eq!(
            e.range_m,
            f64::from(r.range) * f64::from(f32::from_bits(RANGE_UNIT))
        );
    }
    Ok(())
}

fn groups_with_echoes() -> impl Strategy<Value = Vec<(ShotGroup, Vec<EchoSpec>)>> {
    proptest::collection::vec(
        shot_group().prop_flat_map(|g| {
            let n: usize = group_shots(&g)
                .iter()
                .map(|s| usize::from(s.num_echoes))
                .sum();
            (Just(g), proptest::collection::vec(echo_item(), n))
        }),
        1..5,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn test_side_packed_groups_decode_to_the_reference_rules(groups in groups_with_echoes(), chunk in 1usize..5000) {
        let mut packets = vec![header_packet(), units_packet()];
        let mut want = Vec::new();
        let mut index = 0;
        for (g, items) in &groups {
            let shots = group_shots(g);
            packets.extend(shot_packets(g));
            let (eps, echoes) = echo_packets(g.hr, items);
            packets.extend(eps);
            want.extend(deal(&shots, &echoes, index));
            index += shots.len() as u64;
        }
        let (got, reader) = read_echoes(&stream(true, &packets), chunk);
        check(&got, &want)?;
        let st = reader.assembler().stats();
        prop_assert_eq!((st.missing_echoes, st.echoes_without_shot, st.shots), (0, 0, index));
    }

    #[test]
    fn writer_round_trips_shots_and_echoes(
        form in 0usize..3,
        start in prop_oneof![any::<u64>(), Just(0xFFFF_FE00u64)],
        steps in proptest::collection::vec((prop_oneof![8 => -2i64..2, 1 => any::<i32>().prop_map(i64::from)], -40i64..40, -40i64..40, 0u8..4), 1..300),
        items in proptest::collection::vec(echo_item(), 0..1200),
        chunk in 1usize..4000,
    ) {
        let hr = form == 0;
        let mask = if hr { u64::MAX >> 8 } else { 0xFFFF_FFFF };
        let mut shots = Vec::new();
        let mut s = ShotValues { systime: start & mask, num_echoes: 0, line_angle: 1 << 23, frame_angle: 1 << 30 };
        for (dt, dl, df, n) in &steps {
            s.systime = (s.systime as i64).wrapping_add(26 + dt) as u64 & mask;
            s.line_angle += 700 + dl;
            s.frame_angle += df;
            s.num_echoes = *n;
            shots.push(s);
        }
        let total: usize = shots.iter().map(|s| usize::from(s.num_echoes)).sum();
        // Echo values: mostly small steps, sometimes a jump (forces a new key).
        let mut echoes = Vec::with_capacity(total);
        let mut e = RawEcho::default();
        for k in 0..total {
            let (jump, abs, d) = items.get(k % items.len().max(1)).cloned().unwrap_or((false, RawEcho::default(), (1, 1, 1, 1, 1)));
            e = if jump { abs } else { RawEcho { range: e.range.wrapping_add(d.0), ampl: e.ampl.wrapping_add(d.1 as u16), refl: e.refl.wrapping_add(d.2), flags: u16::from(d.3), dev: e.dev.wrapping_add(d.4) } };
            echoes.push(e);
        }
        let mut w = RxpWriter::new();
        w.preamble();
        w.write(&onesite_rxp::Packet::decode(PacketId::new(2, 2), &common::bytes_of(&units_packet().payload).into()).unwrap());
        if form == 2 {
            let mut rest = echoes.as_slice();
            for s in &shots {
                let (mine, later) = rest.split_at(usize::from(s.num_echoes));
                w.plain_shot(false, s, mine);
                rest = later;
            }
        } else {
            w.packed_shots_with_echoes(hr, &shots, &echoes);
        }
        let (got, reader) = read_echoes(w.as_bytes(), chunk);
        // Plain shots carry the count implicitly: a shot without echoes is still a shot.
        check(&got, &deal(&shots, &echoes, 0))?;
        let st = reader.assembler().stats();
        prop_assert_eq!((st.missing_echoes, st.echoes_without_shot), (0, 0));
        prop_assert_eq!(st.shots, shots.len() as u64);
        // Internal time: the 32-bit counter unwrapped over the stream's shots.
        let tu = f64::from(f32::from_bits(TIME_UNIT));
        let mut unwrapped = i64::from((shots[0].systime >> if hr { 16 } else { 0 }) as u32);
        let mut last = unwrapped as u32;
        let mut times = Vec::new();
        for s in &shots {
            let t32 = (s.systime >> if hr { 16 } else { 0 }) as u32;
            unwrapped += i64::from(t32.wrapping_sub(last) as i32);
            last = t32;
            for _ in 0..s.num_echoes {
                times.push(unwrapped as f64 * tu);
            }
        }
        for (e, t) in got.iter().zip(times) {
            prop_assert_eq!(e.internal_time_s, t);
        }
    }
}
