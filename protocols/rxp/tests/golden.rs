//! Golden vectors built by hand from the reference's layout tables (appendix of
//! `riegl-vz400-rxp.md`), every word spelled out. Each is checked both ways: the bytes decode to
//! the spelled-out values, and the crate's writer produces exactly these bytes.

use bytes::{Bytes, BytesMut};
use onesite_rxp::packet::{
    EchoPacket, Header, HkGpsTsStatus, LaserShot2Angles, PackedKeyEcho, PackedKeyShot, PpsSource,
    PpsSync, PpsUtc, RawEcho, ShotValues, Units,
};
use onesite_rxp::{
    Echo, EchoType, Measurement, Packet, PacketId, RawPacket, RxpFramer, RxpReader, RxpWriter,
};

fn bytes_of(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

fn frame_all(bytes: &[u8]) -> Vec<RawPacket> {
    let mut framer = RxpFramer::new();
    let mut buf = BytesMut::from(bytes);
    let mut out = Vec::new();
    while let Some(p) = framer.decode_eof(&mut buf).unwrap() {
        out.push(p);
    }
    assert_eq!(framer.stats().garbage_bytes, 0);
    out
}

const PREAMBLE: [u32; 4] = [0x0000_0010, 0x0B00_0000, 0x6765_6952, 0x534D_4C6C];

/// `header`: type "VZ-400", build "1.0", serial "S9998", short ids 1..=5 =
/// pps_sync_ext, packed_key_shot_hr, packed_key_echo_hr, packed_frame_shot_hr, packed_frame_echo_hr.
const HEADER: [u32; 19] = [
    0xFFFF_FFFF,
    0x0001_0000, // long id 1/0
    0x342D_5A56,
    0x0000_3030,
    0,
    0, // "VZ-400"
    0x0030_2E31,
    0,
    0,
    0, // "1.0"
    0x3939_3953,
    0x0000_0038,
    0,
    0, // "S9998"
    0x000C_0001,
    0x003F_0000,
    0x0041_0000,
    0x0040_0000,
    0x0042_0000,
];

fn header() -> Header {
    Header {
        type_id: "VZ-400".into(),
        build: "1.0".into(),
        serial: "S9998".into(),
        id_table: vec![
            PacketId::PPS_SYNC_EXT,
            PacketId::PACKED_KEY_SHOT_HR,
            PacketId::PACKED_KEY_ECHO_HR,
            PacketId::PACKED_FRAME_SHOT_HR,
            PacketId::PACKED_FRAME_ECHO_HR,
        ],
    }
}

/// `units_2` with the sample file's words.
const UNITS_2: [u32; 8] = [
    0xFFFF_FFFF,
    0x0002_0002,
    0x3983_126F,
    0x0023_2800,
    0x0015_1800,
    0x340A_223D,
    0x3C23_D70A,
    0x2C0A_223D,
];

fn units() -> Units {
    Units {
        level: 2,
        range_unit_m: f32::from_bits(0x3983_126F),
        line_circle_count: 2_304_000,
        frame_circle_count: 1_382_400,
        time_unit_s: f32::from_bits(0x340A_223D),
        amplitude_unit_db: Some(f32::from_bits(0x3C23_D70A)),
        time_unit_hi_prec_s: Some(f32::from_bits(0x2C0A_223D)),
        ..Units::default()
    }
}

/// `pps_sync_ext` with short id 1: 2013-05-01 23:22:06, flags 7.
const PPS_EXT: [u32; 5] = [
    0xFFFF_FF01,
    0x0E56_8941,
    0x146C_8018,
    0x0105_07DD,
    0x0706_1617,
];

fn pps_ext() -> PpsSync {
    PpsSync {
        source: PpsSource::PpsSyncExt,
        systime: 240_552_257,
        pps: 342_655_000,
        utc: Some(PpsUtc {
            year: 2013,
            month: 5,
            day: 1,
            hour: 23,
            minute: 22,
            second: 6,
            flags: 7,
        }),
        stream_offset: 0,
    }
}

/// Packed hr shot key (short id 2). Its systime's low word 0xFFFFFF80 is escaped.
const SHOT_KEY: [u32; 6] = [
    0xFFFF_FF02,
    0xFFFF_FF00,
    0x0000_007F,
    0x0000_0001,
    0x0431_8A01,
    0x0015_17CD,
];
/// Packed hr shot frame (short id 4): base {dt 0xA000, n 2, dl -3, df +1}, deltas
/// {dt -5, dl +2, df -1, n 0} and {dt +7, dl 0, df 0, n 3}.
const SHOT_FRAME: [u32; 5] = [
    0xFFFF_FF04,
    0x2000_A000,
    0x0001_FFFD,
    0x0F8B_FFFB,
    0x3000_0007,
];

fn shots() -> [ShotValues; 4] {
    let s = |systime, num_echoes, line_angle, frame_angle| ShotValues {
        systime,
        num_echoes,
        line_angle,
        frame_angle,
    };
    [
        s(0x1_FFFF_FF80, 1, 274_826, 1_382_349),
        s(0x2_0000_9F80, 2, 274_823, 1_382_350),
        s(0x2_0001_3F7B, 0, 274_822, 1_382_350),
        s(0x2_0001_DF82, 3, 274_819, 1_382_351),
    ]
}

/// Packed hr echo key (short id 3): range 562, ampl 69, refl 108, flags 8, dev 3.
const ECHO_KEY: [u32; 4] = [0xFFFF_FF03, 0x0000_0232, 0x006C_0045, 0x0003_0008];
/// Packed hr echo frame (short id 5), five 64-bit elements (deltas):
/// {+10000, -20, +5, 1, -4}, {+40, +3, -1, 2, +2}, {-9000, +100, 0, 0, 0},
/// {+1, -1, -2, 15, -1} (high word 0xFFFFFFDF escaped), {-2^24, -2048, +2047, 0, -1024}.
const ECHO_FRAME: [u32; 12] = [
    0xFFFF_FF05,
    0xD800_2710,
    0xFF82_00BF,
    0x0600_0028,
    0x0045_FFE0,
    0xC9FF_DCD8,
    0x0000_0000,
    0xFE00_0001,
    0xFFFF_FF00,
    0x0000_0020,
    0x0100_0000,
    0x8000_FFF0,
];

fn echoes() -> [RawEcho; 6] {
    let e = |range, ampl, refl, flags, dev| RawEcho {
        range,
        ampl,
        refl,
        flags,
        dev,
    };
    [
        e(562, 69, 108, 8, 3),
        e(10_562, 49, 113, 1, -1),
        e(10_602, 52, 112, 2, 1),
        e(1_602, 152, 112, 0, 1),
        e(1_603, 151, 110, 15, 0),
        e(-16_775_613, 63_639, 2_157, 0, -1_024),
    ]
}

fn stream_words() -> Vec<u32> {
    [
        &PREAMBLE[..],
        &HEADER,
        &UNITS_2,
        &PPS_EXT,
        &SHOT_KEY,
        &SHOT_FRAME,
        &ECHO_KEY,
        &ECHO_FRAME,
    ]
    .concat()
}

#[test]
fn stream_decodes_to_the_spelled_out_packets() {
    let packets = frame_all(&bytes_of(&stream_words()));
    let ids: Vec<PacketId> = packets.iter().map(|p| p.id).collect();
    assert_eq!(
        ids,
        [
            PacketId::HEADER,
            PacketId::new(2, 2),
            PacketId::PPS_SYNC_EXT,
            PacketId::PACKED_KEY_SHOT_HR,
            PacketId::PACKED_FRAME_SHOT_HR,
            PacketId::PACKED_KEY_ECHO_HR,
            PacketId::PACKED_FRAME_ECHO_HR,
        ]
    );
    let decoded: Vec<Packet> = packets
        .iter()
        .map(|p| Packet::decode(p.id, &p.payload).unwrap())
        .collect();
    assert_eq!(decoded[0], Packet::Header(header()));
    assert_eq!(decoded[1], Packet::Units(units()));
    assert_eq!(decoded[2], Packet::PpsSync(pps_ext()));
    let key = PackedKeyShot {
        hr: true,
        systime: 0x1_FFFF_FF80,
        num_echoes: 1,
        line_angle: 274_826,
        frame_angle: 1_382_349,
    };
    assert_eq!(decoded[3], Packet::PackedKeyShot(key));
    let Packet::PackedShotFrame(frame) = &decoded[4] else {
        panic!("{:?}", decoded[4])
    };
    assert_eq!(frame.len(), 2);
    let base = frame.base().unwrap();
    assert_eq!(
        (
            base.systime_diff,
            base.num_echoes,
            base.line_angle_diff,
            base.frame_angle_diff
        ),
        (0xA000, 2, -3, 1)
    );
    let d0 = frame.delta(0).unwrap();
    assert_eq!(
        (d0.systime, d0.line_angle, d0.frame_angle, d0.num_echoes),
        (-5, 2, -1, 0)
    );
    let d1 = frame.delta(1).unwrap();
    assert_eq!(
        (d1.systime, d1.line_angle, d1.frame_angle, d1.num_echoes),
        (7, 0, 0, 3)
    );
    assert_eq!(frame.delta(2), None);
    assert_eq!(
        decoded[5],
        Packet::PackedKeyEcho(PackedKeyEcho {
            hr: true,
            echo: echoes()[0]
        })
    );
    let Packet::PackedEchoFrame(ef) = &decoded[6] else {
        panic!("{:?}", decoded[6])
    };
    assert_eq!(ef.len(), 5);
    let d = ef.delta(3).unwrap();
    assert_eq!(
        (d.range, d.ampl, d.refl, d.flags, d.dev),
        (1, -1, -2, 15, -1)
    );
    let d = ef.delta(4).unwrap();
    assert_eq!(
        (d.range, d.ampl, d.refl, d.flags, d.dev),
        (-16_777_216, -2048, 2047, 0, -1024)
    );
}

#[test]
fn writer_produces_the_spelled_out_stream() {
    let mut w = RxpWriter::new();
    w.preamble()
        .header(&header())
        .write(&units())
        .write(&pps_ext());
    w.packed_shots(true, &shots());
    w.packed_echoes(true, &echoes());
    assert_eq!(w.as_bytes(), bytes_of(&stream_words()).as_slice());
}

#[test]
fn assembler_applies_the_delta_rules_and_deals_echoes_to_shots() {
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::from(bytes_of(&stream_words()).as_slice());
    let mut got: Vec<Echo> = Vec::new();
    let mut pps = Vec::new();
    while let Some(m) = reader.decode_eof(&mut buf).unwrap() {
        match m {
            Measurement::Echo(e) => got.push(e),
            Measurement::Pps(p) => pps.push(p),
            _ => {}
        }
    }
    assert_eq!(pps.len(), 1);
    assert_eq!(
        pps[0].stream_offset,
        16 + 4 * (HEADER.len() + UNITS_2.len()) as u64
    );
    let sh = shots();
    let ex = echoes();
    // (shot, echo, return number, number of returns, type)
    let expect = [
        (0, 0, 1, 1, EchoType::Single),
        (1, 1, 1, 2, EchoType::First),
        (1, 2, 2, 2, EchoType::Last),
        (3, 3, 1, 3, EchoType::First),
        (3, 4, 2, 3, EchoType::Interior),
        (3, 5, 3, 3, EchoType::Last),
    ];
    assert_eq!(got.len(), expect.len());
    let u = units();
    for (e, (s, k, n, count, ty)) in got.iter().zip(expect) {
        let shot = sh[s];
        let raw = ex[k];
        assert_eq!(e.systime, shot.systime);
        assert!(e.systime_hr);
        assert_eq!(e.shot_index, s as u64);
        assert_eq!(
            (e.line_angle_raw, e.frame_angle_raw),
            (shot.line_angle, shot.frame_angle)
        );
        assert_eq!(
            (e.range_raw, e.amplitude_raw, e.reflectance_raw),
            (raw.range, raw.ampl, raw.refl)
        );
        assert_eq!((e.deviation, e.flags), (raw.dev, raw.flags));
        assert_eq!(
            (e.return_number, e.num_returns, e.echo_type),
            (n, count, ty)
        );
        assert_eq!(e.range_m, f64::from(raw.range) * f64::from(u.range_unit_m));
        assert_eq!(e.amplitude_db, f32::from(raw.ampl) * 0.01_f32);
        let ticks = (shot.systime >> 16) as f64;
        assert_eq!(e.internal_time_s, ticks * f64::from(u.time_unit_s));
        let theta = shot.line_angle as f64 * std::f64::consts::TAU / 2_304_000.0;
        assert_eq!(e.line_angle_rad, theta);
    }
    let st = reader.assembler().stats();
    assert_eq!(
        (
            st.shots,
            st.echoes,
            st.missing_echoes,
            st.echoes_without_shot
        ),
        (4, 6, 0, 0)
    );
}

/// Plain forms (long ids): `laser_shot_2angles` 10/2 and `echo` 42/0 with dev -1.
#[test]
fn plain_shot_and_echo_both_ways() {
    let words = [
        0xFFFF_FFFF,
        0x000A_0002,
        0x0012_D687,
        0x0004_318A,
        0x0015_17CD, // shot
        0xFFFF_FFFF,
        0x002A_0000,
        0x0000_0232,
        0xFFF6_0045,
        0xFFFF_0003, // echo, refl -10, dev -1
    ];
    let shot = LaserShot2Angles {
        systime: 1_234_567,
        line_angle: 274_826,
        frame_angle: 1_382_349,
    };
    let echo = EchoPacket {
        range: 562,
        ampl: 69,
        refl: -10,
        flags: 3,
        dev: -1,
    };
    let packets = frame_all(&bytes_of(&words));
    assert_eq!(
        Packet::decode(packets[0].id, &packets[0].payload).unwrap(),
        Packet::LaserShot2Angles(shot.clone())
    );
    assert_eq!(
        Packet::decode(packets[1].id, &packets[1].payload).unwrap(),
        Packet::Echo(echo.clone())
    );
    let mut w = RxpWriter::new();
    w.write(&shot).write(&echo);
    assert_eq!(w.as_bytes(), bytes_of(&words).as_slice());
}

/// `hk_gps_ts_status` 10005/2 with SYNC_STATUS 0x83 and negative ECEF X (escaped? no: the
/// value 0xFFDC_5B30 is below 0xFFFFFF00) and LEAP_SEC 16.
#[test]
fn hk_gps_ts_status_both_ways() {
    let words = [
        0xFFFF_FFFF,
        0x2715_0002,     // 10005/2
        0x146C_8018,     // TOWms 342655000
        0xFFDC_5B30,     // ECEFX -2335952 cm
        0xFFFF_FFFE_u32, // ECEFY -2: escaped below
        0x0000_0001,
        0x0000_0002,
        0x0000_0003,
        0x0000_0004,
        0x0000_0005,
        0x0000_0006,
        0x0000_0007,
        0x0000_0008,
        0x1002_0F03, // STATUS1 3, STATUS2 15, STATUS3 2, LEAP_SEC 16
        0x0E56_8941, // systime
        0x0000_0083, // SYNC_STATUS
    ];
    let value = HkGpsTsStatus {
        tow_ms: 342_655_000,
        ecef_x_cm: -2_335_952,
        ecef_y_cm: -2,
        ecef_z_cm: 1,
        pos_acc_cm: 2,
        longitude_1e7_deg: 3,
        latitude_1e7_deg: 4,
        hgt_ell_mm: 5,
        hgt_sea_mm: 6,
        hor_acc_mm: 7,
        vert_acc_mm: 8,
        status1: 3,
        status2: 15,
        status3: 2,
        leap_sec: 16,
        systime: 240_552_257,
        sync_status: 0x83,
    };
    // On the wire the word 0xFFFFFFFE is escaped: 0xFFFFFF00, 0x00000001.
    let mut wire = words.to_vec();
    wire.splice(4..5, [0xFFFF_FF00, 0x0000_0001]);
    let packets = frame_all(&bytes_of(&wire));
    assert_eq!(packets.len(), 1);
    assert_eq!(packets[0].payload, Bytes::from(bytes_of(&words[2..])));
    assert_eq!(
        Packet::decode(packets[0].id, &packets[0].payload).unwrap(),
        Packet::HkGpsTsStatus(value.clone())
    );
    let mut w = RxpWriter::new();
    w.write(&value);
    assert_eq!(w.as_bytes(), bytes_of(&wire).as_slice());
}

/// A higher sub only appends fields: `units` sub 5 decodes as `units_4`, tail ignored.
#[test]
fn newer_sub_decodes_as_the_highest_known() {
    let mut payload = vec![0u32; 21];
    payload[0] = 0x3983_126F;
    payload[1] = 2_304_000;
    payload[2] = 1_382_400;
    payload[3] = 0x340A_223D;
    payload[4] = 0x3C23_D70A;
    payload[8] = u32::from_le_bytes(*b"2023");
    payload[16] = u32::from_le_bytes(*b"GPS\0");
    payload[20] = 0xDEAD_BEEF; // a field of sub 5 this crate does not know
    let p = Packet::decode(PacketId::new(2, 5), &Bytes::from(bytes_of(&payload))).unwrap();
    let Packet::Units(u) = p else { panic!("{p:?}") };
    assert_eq!(u.level, 4);
    assert_eq!(u.line_circle_count, 2_304_000);
    assert_eq!(u.epoch_exttime.as_deref(), Some("2023"));
    assert_eq!(u.clock_source.as_deref(), Some("GPS"));
    // And a too-short units_4 is a typed error naming the missing field.
    let short = Packet::decode(PacketId::new(2, 4), &Bytes::from(bytes_of(&payload[..10])));
    assert!(
        matches!(
            short,
            Err(onesite_rxp::DecodeError::Truncated {
                field: "epoch_exttime",
                ..
            })
        ),
        "{short:?}"
    );
}

/// Unknown ids are kept and counted, never an error.
#[test]
fn unknown_packets_are_counted_by_id() {
    let words = [
        0xFFFF_FFFF,
        0x0063_0007,
        0x1234_5678,
        0xFFFF_FFFF,
        0x0063_0007,
        0xFFFF_FFFF,
        0x3039_0000,
    ];
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::from(bytes_of(&words).as_slice());
    while reader.decode_eof(&mut buf).unwrap().is_some() {}
    let unknown = &reader.assembler().stats().unknown;
    assert_eq!(unknown.get(&PacketId::new(99, 7)), Some(&2));
    assert_eq!(unknown.get(&PacketId::new(12345, 0)), Some(&1));
    assert_eq!(reader.decode_errors(), 0);
}

/// The `.bin` vectors in `testdata/` (see its README).
mod testdata {
    use super::*;
    use onesite_rxp::{DecodeError, FrameError};

    #[test]
    fn golden_file_is_the_spelled_out_stream() {
        let file = include_bytes!("../testdata/golden_packed_hr.bin");
        assert_eq!(file.as_slice(), bytes_of(&stream_words()).as_slice());
    }

    fn run(file: &[u8]) -> (Vec<RawPacket>, Vec<FrameError>, RxpFramer) {
        let mut framer = RxpFramer::new();
        let mut buf = BytesMut::from(file);
        let (mut packets, mut errors) = (Vec::new(), Vec::new());
        loop {
            match framer.decode_eof(&mut buf) {
                Ok(Some(p)) => packets.push(p),
                Ok(None) => break,
                Err(e) => errors.push(e),
            }
        }
        (packets, errors, framer)
    }

    #[test]
    fn bad_escape_file() {
        let (packets, errors, _) = run(include_bytes!("../testdata/bad_escape.bin"));
        assert_eq!(
            errors,
            [FrameError::BadEscape {
                id: Some(PacketId::new(99, 1)),
                offset: 4 * (19 + 3),
                next: Some(0x1234)
            }]
        );
        let ids: Vec<PacketId> = packets.iter().map(|p| p.id).collect();
        assert_eq!(ids, [PacketId::HEADER, PacketId::new(99, 0)]);
        assert_eq!(packets[1].payload.as_ref(), &[3, 0, 0, 0]);
    }

    #[test]
    fn truncated_pps_file() {
        let (packets, errors, framer) = run(include_bytes!("../testdata/truncated_pps.bin"));
        assert!(errors.is_empty());
        assert_eq!(framer.stats().truncated_tail_bytes, 2);
        let p = &packets[1];
        assert_eq!(p.id, PacketId::PPS_SYNC_EXT);
        assert_eq!(
            Packet::decode(p.id, &p.payload),
            Err(DecodeError::Truncated {
                id: PacketId::PPS_SYNC_EXT,
                field: "year",
                offset: 64,
                end: 80,
                have_bits: 64
            })
        );
    }
}

/// An open plain shot holds later events back only for a bounded time, and keeps at most 255
/// echoes: a daemon's memory and PPS latency stay bounded on odd streams.
#[test]
fn open_plain_shot_is_bounded() {
    let mut w = RxpWriter::new();
    w.write(&units());
    let shot = ShotValues {
        systime: 5,
        num_echoes: 0,
        line_angle: 0,
        frame_angle: 0,
    };
    w.plain_shot(false, &shot, &[RawEcho::default(); 300]);
    for k in 0..40 {
        w.write(&PpsSync {
            source: PpsSource::PpsSync,
            systime: k,
            pps: k,
            utc: None,
            stream_offset: 0,
        });
    }
    let mut reader = RxpReader::new();
    let mut buf = w.take();
    let mut seen = Vec::new();
    while let Some(m) = reader.decode(&mut buf).unwrap() {
        seen.push(m);
    }
    let echoes = seen
        .iter()
        .filter(|m| matches!(m, Measurement::Echo(_)))
        .count();
    let pps = seen
        .iter()
        .filter(|m| matches!(m, Measurement::Pps(_)))
        .count();
    assert_eq!(echoes, 255, "echoes were released without a closing packet");
    assert!(
        pps >= 33,
        "PPS events released before the stream ended: {pps}"
    );
    assert_eq!(reader.assembler().stats().echoes_without_shot, 45);
    let Some(Measurement::Echo(e)) = seen.iter().find(|m| matches!(m, Measurement::Echo(_))) else {
        unreachable!()
    };
    assert_eq!(e.num_returns, 255);
}
