//! Property tests: random typed packets written by an independent test-side bit packer (its own
//! layout tables from the reference appendix, not the crate's encoder) decode to the same
//! values, also inside a whole stream split at a random offset; and the crate's writer produces
//! the same bytes as the test-side writer.

mod common;

use bytes::{Bytes, BytesMut};
use common::{stream, Mark, Pack, TestPacket};
use onesite_rxp::packet::*;
use onesite_rxp::{Packet, PacketId, RxpFramer, RxpWriter};
use proptest::prelude::*;

fn f(v: f32) -> u64 {
    u64::from(v.to_bits())
}

/// The test side's encoding of a packet: (id, payload words).
fn encode(p: &Packet) -> (PacketId, Vec<u32>) {
    let mut k = Pack::default();
    let id = match p {
        Packet::Units(u) => {
            k = Pack::new([128, 160, 192, 224, 640][usize::from(u.level)]);
            k.put(0, 32, f(u.range_unit_m))
                .put(32, 32, u64::from(u.line_circle_count))
                .put(64, 32, u64::from(u.frame_circle_count))
                .put(96, 32, f(u.time_unit_s));
            if let Some(a) = u.amplitude_unit_db {
                k.put(128, 32, f(a));
            }
            if let Some(a) = u.time_unit_hi_prec_s {
                k.put(160, 32, f(a));
            }
            if let Some(a) = u.time_bits_hi_prec {
                k.put(192, 32, u64::from(a));
            }
            if let Some(a) = u.time_unit_exttime_s {
                k.put(224, 32, f(a));
            }
            if let Some(a) = &u.epoch_exttime {
                k.text(256, 32, a);
            }
            if let Some(a) = &u.clock_source {
                k.text(512, 16, a);
            }
            PacketId::new(2, u16::from(u.level))
        }
        Packet::PpsSync(s) => {
            let (w, t) = if s.source.is_hr() {
                (64, 128)
            } else {
                (32, 64)
            };
            k = Pack::new(t);
            k.put(0, w, s.systime).put(w, w, s.pps);
            if let Some(u) = s.utc {
                k.put(t, 16, u64::from(u.year));
                for (i, v) in [u.month, u.day, u.hour, u.minute, u.second, u.flags]
                    .iter()
                    .enumerate()
                {
                    k.put(t + 16 + 8 * i, 8, u64::from(*v));
                }
            }
            s.source.id()
        }
        Packet::LaserShot2Angles(s) => {
            k.put(0, 32, u64::from(s.systime))
                .put(32, 32, u64::from(s.line_angle))
                .put(64, 32, u64::from(s.frame_angle));
            PacketId::LASER_SHOT_2ANGLES
        }
        Packet::LaserShot2AnglesHr(s) => {
            k = Pack::new(128);
            k.put(0, 64, s.systime)
                .put(72, 24, u64::from(s.line_angle))
                .put(96, 32, u64::from(s.frame_angle));
            PacketId::LASER_SHOT_2ANGLES_HR
        }
        Packet::LaserShot2AnglesRad(s) => {
            k = Pack::new(112);
            k.put(0, 32, u64::from(s.systime))
                .put(32, 32, u64::from(s.line_angle))
                .put(64, 32, u64::from(s.frame_angle))
                .put(96, 16, u64::from(s.backgnd_rad));
            PacketId::LASER_SHOT_2ANGLES_RAD
        }
        Packet::Echo(e) => {
            k.put(0, 32, e.range as u32 as u64)
                .put(32, 16, u64::from(e.ampl))
                .put(48, 16, e.refl as u16 as u64)
                .put(64, 16, u64::from(e.flags))
                .put(80, 16, e.dev as u16 as u64);
            PacketId::ECHO
        }
        Packet::LaserEchoQual(e) => {
            k.put(0, 32, e.range as u32 as u64)
                .put(32, 16, u64::from(e.amplitude))
                .put(48, 8, u64::from(e.flags))
                .put(56, 8, u64::from(e.quality));
            PacketId::LASER_ECHO_QUAL
        }
        Packet::PackedKeyShot(s) => {
            let (tw, o) = if s.hr { (64, 64) } else { (32, 32) };
            k.put(0, tw, s.systime)
                .put(o, 8, u64::from(s.num_echoes))
                .put(o + 8, 24, u64::from(s.line_angle))
                .put(o + 32, 32, u64::from(s.frame_angle));
            if s.hr {
                PacketId::PACKED_KEY_SHOT_HR
            } else {
                PacketId::PACKED_KEY_SHOT
            }
        }
        Packet::PackedKeyEcho(s) => {
            let e = s.echo;
            k.put(0, 32, e.range as u32 as u64)
                .put(32, 16, u64::from(e.ampl))
                .put(48, 16, e.refl as u16 as u64)
                .put(64, 16, u64::from(e.flags))
                .put(80, 16, e.dev as u16 as u64);
            if s.hr {
                PacketId::PACKED_KEY_ECHO_HR
            } else {
                PacketId::PACKED_KEY_ECHO
            }
        }
        Packet::HkIncl(h) => {
            k.put(0, 16, h.roll_mdeg as u16 as u64)
                .put(16, 16, h.pitch_mdeg as u16 as u64)
                .put(32, 16, h.reserved_02 as u16 as u64)
                .put(48, 16, h.reserved_03 as u16 as u64);
            PacketId::HK_INCL
        }
        Packet::Inclination(i) => {
            k.put(0, 32, u64::from(i.systime))
                .put(32, 32, u64::from(i.frame_angle))
                .put(64, 16, u64::from(i.adc1))
                .put(80, 16, u64::from(i.adc2));
            PacketId::INCLINATION
        }
        Packet::HkTime(h) => {
            k.put(0, 32, u64::from(h.systime))
                .put(32, 16, u64::from(h.year));
            for (i, v) in [h.month, h.day, h.hour, h.minute, h.second]
                .iter()
                .enumerate()
            {
                k.put(48 + 8 * i, 8, u64::from(*v));
            }
            k.put(88, 8, h.utc_offset as u8 as u64);
            PacketId::HK_TIME
        }
        Packet::CounterSync(c) => {
            k.put(0, 32, u64::from(c.systime))
                .put(32, 32, u64::from(c.count));
            PacketId::COUNTER_SYNC
        }
        Packet::ScanRectFov(s) => {
            k = Pack::new(192);
            for (i, v) in [
                s.theta_min_deg,
                s.theta_max_deg,
                s.theta_incr_deg,
                s.phi_min_deg,
                s.phi_max_deg,
                s.phi_incr_deg,
            ]
            .iter()
            .enumerate()
            {
                k.put(32 * i, 32, f(*v));
            }
            if let Some(m) = s.line_scan_mode {
                k.put(192, 1, u64::from(m));
            }
            PacketId::new(5, u16::from(s.line_scan_mode.is_some()))
        }
        Packet::Crc32Check(c) => {
            k.put(0, 8, u64::from(c.stream_id))
                .put(8, 24, u64::from(c.sequence))
                .put(32, 32, u64::from(c.crc));
            PacketId::CRC32_CHECK
        }
        Packet::LineStop => PacketId::LINE_STOP,
        Packet::FrameStart(ScanDirection::Up) => PacketId::FRAME_START_UP,
        other => panic!("no test encoder for {other:?}"),
    };
    (id, k.words())
}

fn u32_esc() -> impl Strategy<Value = u32> {
    prop_oneof![any::<u32>(), 0xFFFF_FF00u32..=0xFFFF_FFFF, 0u32..0x100]
}

fn i32_esc() -> impl Strategy<Value = i32> {
    prop_oneof![any::<i32>(), -256i32..0]
}

fn finite_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        -1e6f32..1e6f32,
        Just(0.0f32),
        Just(f32::from_bits(0x2C0A_223D))
    ]
}

fn ascii(max: usize) -> impl Strategy<Value = String> {
    proptest::string::string_regex(&format!("[A-Za-z0-9:T]{{0,{max}}}")).unwrap()
}

fn units() -> impl Strategy<Value = Packet> {
    (
        0u8..=4,
        finite_f32(),
        u32_esc(),
        u32_esc(),
        finite_f32(),
        finite_f32(),
        finite_f32(),
        u32_esc(),
        finite_f32(),
        ascii(31),
        ascii(15),
    )
        .prop_map(|(level, r, l, fr, t, a, h, b, x, e, c)| {
            Packet::Units(Units {
                level,
                range_unit_m: r,
                line_circle_count: l,
                frame_circle_count: fr,
                time_unit_s: t,
                amplitude_unit_db: (level >= 1).then_some(a),
                time_unit_hi_prec_s: (level >= 2).then_some(h),
                time_bits_hi_prec: (level >= 3).then_some(b),
                time_unit_exttime_s: (level >= 4).then_some(x),
                epoch_exttime: (level >= 4).then_some(e),
                clock_source: (level >= 4).then_some(c),
            })
        })
}

fn pps() -> impl Strategy<Value = Packet> {
    (
        0usize..4,
        any::<u64>(),
        any::<u64>(),
        any::<[u8; 7]>(),
        any::<u16>(),
    )
        .prop_map(|(s, t, p, b, year)| {
            let source = [
                PpsSource::PpsSync,
                PpsSource::PpsSyncExt,
                PpsSource::PpsSyncHr,
                PpsSource::PpsSyncHrExt,
            ][s];
            let mask = if source.is_hr() {
                u64::MAX
            } else {
                0xFFFF_FFFF
            };
            Packet::PpsSync(PpsSync {
                source,
                systime: t & mask,
                pps: p & mask,
                utc: source.is_ext().then_some(PpsUtc {
                    year,
                    month: b[0],
                    day: b[1],
                    hour: b[2],
                    minute: b[3],
                    second: b[4],
                    flags: b[5],
                }),
                stream_offset: 0,
            })
        })
}

fn packet() -> impl Strategy<Value = Packet> {
    prop_oneof![
        units(),
        pps(),
        (u32_esc(), u32_esc(), u32_esc()).prop_map(|(systime, line_angle, frame_angle)| {
            Packet::LaserShot2Angles(LaserShot2Angles {
                systime,
                line_angle,
                frame_angle,
            })
        }),
        (any::<u64>(), 0u32..1 << 24, u32_esc()).prop_map(|(systime, line_angle, frame_angle)| {
            Packet::LaserShot2AnglesHr(LaserShot2AnglesHr {
                systime,
                line_angle,
                frame_angle,
            })
        }),
        (u32_esc(), u32_esc(), u32_esc(), any::<u16>()).prop_map(
            |(systime, line_angle, frame_angle, backgnd_rad)| {
                Packet::LaserShot2AnglesRad(LaserShot2AnglesRad {
                    systime,
                    line_angle,
                    frame_angle,
                    backgnd_rad,
                })
            }
        ),
        (
            i32_esc(),
            any::<u16>(),
            any::<i16>(),
            any::<u16>(),
            any::<i16>()
        )
            .prop_map(|(range, ampl, refl, flags, dev)| Packet::Echo(EchoPacket {
                range,
                ampl,
                refl,
                flags,
                dev
            })),
        (i32_esc(), any::<u16>(), any::<u8>(), any::<u8>()).prop_map(
            |(range, amplitude, flags, quality)| {
                Packet::LaserEchoQual(LaserEchoQual {
                    range,
                    amplitude,
                    flags,
                    quality,
                })
            }
        ),
        (
            any::<bool>(),
            any::<u64>(),
            any::<u8>(),
            0u32..1 << 24,
            u32_esc()
        )
            .prop_map(|(hr, systime, num_echoes, line_angle, frame_angle)| {
                let systime = if hr { systime } else { systime & 0xFFFF_FFFF };
                Packet::PackedKeyShot(PackedKeyShot {
                    hr,
                    systime,
                    num_echoes,
                    line_angle,
                    frame_angle,
                })
            }),
        (
            any::<bool>(),
            i32_esc(),
            any::<u16>(),
            any::<i16>(),
            any::<u16>(),
            any::<i16>()
        )
            .prop_map(|(hr, range, ampl, refl, flags, dev)| {
                Packet::PackedKeyEcho(PackedKeyEcho {
                    hr,
                    echo: RawEcho {
                        range,
                        ampl,
                        refl,
                        flags,
                        dev,
                    },
                })
            }),
        any::<[i16; 4]>().prop_map(|a| Packet::HkIncl(HkIncl {
            roll_mdeg: a[0],
            pitch_mdeg: a[1],
            reserved_02: a[2],
            reserved_03: a[3]
        })),
        (u32_esc(), u32_esc(), any::<u16>(), any::<u16>()).prop_map(
            |(systime, frame_angle, adc1, adc2)| {
                Packet::Inclination(Inclination {
                    systime,
                    frame_angle,
                    adc1,
                    adc2,
                })
            }
        ),
        (u32_esc(), any::<u16>(), any::<[u8; 5]>(), any::<i8>()).prop_map(
            |(systime, year, b, utc_offset)| {
                Packet::HkTime(HkTime {
                    systime,
                    year,
                    month: b[0],
                    day: b[1],
                    hour: b[2],
                    minute: b[3],
                    second: b[4],
                    utc_offset,
                })
            }
        ),
        (u32_esc(), u32_esc())
            .prop_map(|(systime, count)| Packet::CounterSync(CounterSync { systime, count })),
        (
            proptest::array::uniform6(finite_f32()),
            proptest::option::of(0u8..2)
        )
            .prop_map(|(a, m)| {
                Packet::ScanRectFov(ScanRectFov {
                    theta_min_deg: a[0],
                    theta_max_deg: a[1],
                    theta_incr_deg: a[2],
                    phi_min_deg: a[3],
                    phi_max_deg: a[4],
                    phi_incr_deg: a[5],
                    line_scan_mode: m,
                })
            }),
        (any::<u8>(), 0u32..1 << 24, u32_esc()).prop_map(|(stream_id, sequence, crc)| {
            Packet::Crc32Check(Crc32Check {
                stream_id,
                sequence,
                crc,
            })
        }),
        Just(Packet::LineStop),
        Just(Packet::FrameStart(ScanDirection::Up)),
    ]
}

/// Short ids the test stream's header defines.
const SHORT: [PacketId; 4] = [
    PacketId::PPS_SYNC_EXT,
    PacketId::ECHO,
    PacketId::PACKED_KEY_SHOT_HR,
    PacketId::LINE_STOP,
];

fn header_packet() -> TestPacket {
    let mut k = Pack::new(384);
    k.text(0, 16, "VZ-400")
        .text(128, 16, "sim")
        .text(256, 16, "S0001");
    let mut words = k.words();
    words.extend(SHORT.iter().map(|id| id.to_word()));
    TestPacket::long(PacketId::HEADER, words)
}

fn test_packet(p: &Packet) -> TestPacket {
    let (id, payload) = encode(p);
    let mark = if id == PacketId::CRC32_CHECK {
        Mark::Crc
    } else if let Some(k) = SHORT.iter().position(|s| *s == id) {
        Mark::Short(k as u8 + 1)
    } else {
        Mark::Long
    };
    TestPacket { id, mark, payload }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn one_packet_decodes_to_its_values(p in packet()) {
        let (id, words) = encode(&p);
        let payload: Bytes = common::bytes_of(&words).into();
        prop_assert_eq!(Packet::decode(id, &payload).unwrap(), p.clone());
        // The crate's writer and the test side agree byte for byte (long ids, no header).
        let mut w = RxpWriter::new();
        w.write(&p);
        let mut tp = test_packet(&p);
        if matches!(tp.mark, Mark::Short(_)) {
            tp.mark = Mark::Long;
        }
        let want = stream(false, &[tp]);
        prop_assert_eq!(w.as_bytes(), want.as_slice());
    }

    #[test]
    fn stream_of_packets_split_anywhere_decodes_to_the_same(
        ps in proptest::collection::vec(packet(), 1..24),
        cut in any::<prop::sample::Index>(),
        preamble in any::<bool>(),
    ) {
        let mut tps = vec![header_packet()];
        tps.extend(ps.iter().map(test_packet));
        let bytes = stream(preamble, &tps);
        let k = cut.index(bytes.len() + 1);
        let o = common::run_split(&bytes, &[k]);
        prop_assert!(o.errors.is_empty(), "{:?}", o.errors);
        prop_assert_eq!(o.stats.garbage_bytes, 0);
        prop_assert_eq!(o.packets.len(), ps.len() + 1);
        for ((id, payload), want) in o.packets[1..].iter().zip(&ps) {
            prop_assert_eq!(&Packet::decode(*id, &Bytes::from(payload.clone())).unwrap(), want);
        }
        // Also through the crate's writer with the same header: identical bytes.
        let mut w = RxpWriter::new();
        if preamble {
            w.preamble();
        }
        w.header(&Header { type_id: "VZ-400".into(), build: "sim".into(), serial: "S0001".into(), id_table: SHORT.to_vec() });
        for p in &ps {
            w.write(p);
        }
        prop_assert_eq!(w.as_bytes(), bytes.as_slice());
    }

    #[test]
    fn framer_never_panics_on_random_bytes(
        bytes in proptest::collection::vec(prop_oneof![any::<u8>(), Just(0xFFu8), Just(0u8)], 0..2048),
        chunk in 1usize..300,
    ) {
        let mut reader = onesite_rxp::RxpReader::new();
        let mut buf = BytesMut::new();
        for piece in bytes.chunks(chunk) {
            buf.extend_from_slice(piece);
            let mut guard = 0;
            while !matches!(reader.decode(&mut buf), Ok(None)) {
                guard += 1;
                prop_assert!(guard < 100_000);
            }
            // Bounded buffering: at most one packet's worth plus a marker is held.
            prop_assert!(buf.len() <= onesite_rxp::DEFAULT_MAX_PAYLOAD_LEN + 16);
        }
        let mut guard = 0;
        while !matches!(reader.decode_eof(&mut buf), Ok(None)) {
            guard += 1;
            prop_assert!(guard < 100_000);
        }
        prop_assert!(buf.is_empty());
        let mut framer = RxpFramer::new();
        let mut buf = BytesMut::from(bytes.as_slice());
        while !matches!(framer.decode_eof(&mut buf), Ok(None)) {}
    }

    #[test]
    fn corrupted_valid_streams_never_panic_and_recover(
        ps in proptest::collection::vec(packet(), 1..16),
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8),
        chunk in 1usize..200,
    ) {
        let mut tps = vec![header_packet()];
        tps.extend(ps.iter().map(test_packet));
        let mut bytes = stream(true, &tps);
        for (at, byte, kind) in &edits {
            let i = at.index(bytes.len());
            match kind {
                0 => bytes[i] = *byte,
                1 => bytes.insert(i, *byte),
                _ => {
                    bytes.remove(i);
                }
            }
        }
        // A clean tail after the damage must come out intact. Damage can misalign the rest of
        // a variable-length packet (RXP has no length field), which then runs until the payload
        // cap (4096 bytes in the driver) before the framer hunts again: so the clean part is
        // longer than the cap.
        let tail = TestPacket::long(PacketId::new(777, 3), vec![0x0102_0304, 0xFFFF_FFFF]);
        let mut clean = vec![TestPacket::long(PacketId::LINE_STOP, vec![]); 1100];
        clean.push(tail.clone());
        bytes.extend(stream(false, &clean));
        let o = common::run_split(&bytes, &(chunk..bytes.len()).step_by(chunk).collect::<Vec<_>>());
        prop_assert_eq!(o.packets.last(), Some(&(tail.id, common::bytes_of(&tail.payload))));
        let mut reader = onesite_rxp::RxpReader::new();
        let mut buf = BytesMut::from(bytes.as_slice());
        let mut guard = 0;
        while !matches!(reader.decode_eof(&mut buf), Ok(None)) {
            guard += 1;
            prop_assert!(guard < 100_000);
        }
    }
}
