//! Property tests. Frames are built by an independent test-side encoder (below: plain byte
//! pushing from the reference tables, never the crate's encoder), interleaved with random
//! garbage, and must decode to the generated values; a single corrupted byte must never
//! produce a frame that was not sent.

use bytes::BytesMut;
use onesite_poslv::*;
use proptest::prelude::*;

// ---------- independent test-side encoder ----------

fn finish(mut frame: Vec<u8>) -> Vec<u8> {
    // Pad so that data + 4 trailer bytes end on a multiple of 4, then the trailer.
    while (frame.len() + 4) % 4 != 0 {
        frame.push(0);
    }
    frame.extend_from_slice(&[0, 0, b'$', b'#']);
    let count = (frame.len() - 8) as u16;
    frame[6..8].copy_from_slice(&count.to_le_bytes());
    let mut sum = 0u16;
    for pair in frame.chunks(2) {
        sum = sum.wrapping_add(u16::from(pair[0]) | (u16::from(pair[1]) << 8));
    }
    let n = frame.len();
    frame[n - 4..n - 2].copy_from_slice(&(0u16.wrapping_sub(sum)).to_le_bytes());
    frame
}

fn group_header(id: u16, t1: f64, t2: f64, dist: f64, types: u8, dtype: u8) -> Vec<u8> {
    let mut f = b"$GRP".to_vec();
    f.extend_from_slice(&id.to_le_bytes());
    f.extend_from_slice(&[0, 0]);
    for v in [t1, t2, dist] {
        f.extend_from_slice(&v.to_le_bytes());
    }
    f.extend_from_slice(&[types, dtype]);
    f
}

fn message_header(id: u16, transaction: u16) -> Vec<u8> {
    let mut f = b"$MSG".to_vec();
    f.extend_from_slice(&id.to_le_bytes());
    f.extend_from_slice(&[0, 0]);
    f.extend_from_slice(&transaction.to_le_bytes());
    f
}

fn f64_or_invalid(v: Option<f64>) -> [u8; 8] {
    v.map_or([0xff; 8], f64::to_le_bytes)
}
fn f32_or_invalid(v: Option<f32>) -> [u8; 4] {
    v.map_or([0xff; 4], f32::to_le_bytes)
}

/// A value the test generated, the bytes the test encoded for it, and the frame the crate
/// must decode from them.
#[derive(Clone, Debug)]
struct Case {
    bytes: Vec<u8>,
    expected: Frame,
}

fn tag(base_code: u8, seconds: f64) -> TimeTag {
    let base = match base_code {
        0 => TimeBase::PosTime,
        1 => TimeBase::GpsSecondsOfWeek,
        2 => TimeBase::UtcSecondsOfWeek,
        3 => TimeBase::UserTime,
        c => TimeBase::Unknown(c),
    };
    TimeTag {
        base,
        seconds: Some(seconds),
    }
}

fn time_strategy() -> impl Strategy<Value = (f64, f64, f64, u8, u8)> {
    (
        0.0..604800.0f64,
        0.0..1e6f64,
        -1.0..1e5f64,
        0u8..16,
        0u8..16,
        0u8..3,
    )
        .prop_map(|(t1, t2, d, b1, b2, dk)| (t1, t2, d, b1 | (b2 << 4), dk))
}

fn time_distance((t1, t2, d, types, dk): (f64, f64, f64, u8, u8)) -> TimeDistance {
    let kind = [
        DistanceKind::NotApplicable,
        DistanceKind::Pos,
        DistanceKind::Dmi,
    ][dk as usize];
    TimeDistance {
        time1: tag(types & 0x0f, t1),
        time2: tag(types >> 4, t2),
        distance: DistanceTag {
            kind,
            metres: Some(d),
        },
    }
}

fn opt_f64() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![1 => Just(None), 6 => (-1e7..1e7f64).prop_map(Some)]
}
fn opt_f32() -> impl Strategy<Value = Option<f32>> {
    prop_oneof![1 => Just(None), 6 => (-1e5..1e5f32).prop_map(Some)]
}

fn nav_solution_case() -> impl Strategy<Value = Case> {
    (
        time_strategy(),
        proptest::collection::vec(opt_f64(), 7),
        proptest::collection::vec(opt_f32(), 11),
        prop_oneof![Just(None), (0u8..9).prop_map(Some)],
    )
        .prop_map(|(td, d, s, align)| {
            let mut f = group_header(1, td.0, td.1, td.2, td.3, td.4);
            // lat, lon, alt (f64) | vN, vE, vD (f32) | roll, pitch, heading, wander (f64) |
            // track, speed, 3 rates, 3 accelerations (f32) | alignment (u8)
            for v in &d[0..3] {
                f.extend_from_slice(&f64_or_invalid(*v));
            }
            for v in &s[0..3] {
                f.extend_from_slice(&f32_or_invalid(*v));
            }
            for v in &d[3..7] {
                f.extend_from_slice(&f64_or_invalid(*v));
            }
            for v in &s[3..11] {
                f.extend_from_slice(&f32_or_invalid(*v));
            }
            f.push(align.unwrap_or(0xff));
            let nav = NavSolution {
                latitude_deg: d[0],
                longitude_deg: d[1],
                altitude_m: d[2],
                north_velocity_m_s: s[0],
                east_velocity_m_s: s[1],
                down_velocity_m_s: s[2],
                roll_deg: d[3],
                pitch_deg: d[4],
                heading_deg: d[5],
                wander_angle_deg: d[6],
                track_angle_deg: s[3],
                speed_m_s: s[4],
                angular_rate_longitudinal_deg_s: s[5],
                angular_rate_transverse_deg_s: s[6],
                angular_rate_down_deg_s: s[7],
                acceleration_longitudinal_m_s2: s[8],
                acceleration_transverse_m_s2: s[9],
                acceleration_down_m_s2: s[10],
                alignment_status: align,
            };
            Case {
                bytes: finish(f),
                expected: Frame::Group(GroupFrame {
                    time: time_distance(td),
                    group: nav.into(),
                }),
            }
        })
}

fn gnss_case() -> impl Strategy<Value = Case> {
    let channel = (
        1u16..300,
        0u16..12,
        0.0..360.0f32,
        0.0..90.0f32,
        0.0..60.0f32,
        0.0..60.0f32,
    );
    (
        time_strategy(),
        -1i8..9,
        proptest::collection::vec(channel, 0..40),
        0u32..3000,
    )
        .prop_map(|(td, status, chans, week)| {
            let mut f = group_header(3, td.0, td.1, td.2, td.3, td.4);
            f.push(status as u8);
            f.push(chans.len() as u8);
            f.extend_from_slice(&((20 * chans.len()) as u16).to_le_bytes());
            for &(prn, st, az, el, l1, l2) in &chans {
                f.extend_from_slice(&prn.to_le_bytes());
                f.extend_from_slice(&st.to_le_bytes());
                for v in [az, el, l1, l2] {
                    f.extend_from_slice(&v.to_le_bytes());
                }
            }
            f.extend_from_slice(&1.25f32.to_le_bytes()); // HDOP
            f.extend_from_slice(&2.5f32.to_le_bytes()); // VDOP
            f.extend_from_slice(&[0xff; 4]); // DGPS latency invalid
            f.extend_from_slice(&7u16.to_le_bytes()); // DGPS reference
            f.extend_from_slice(&week.to_le_bytes());
            f.extend_from_slice(&18.0f64.to_le_bytes()); // GPS − UTC
            f.extend_from_slice(&0.125f32.to_le_bytes());
            f.extend_from_slice(&(-34.5f32).to_le_bytes());
            f.extend_from_slice(&17u16.to_le_bytes());
            f.extend_from_slice(&0u32.to_le_bytes());
            let g = PrimaryGnssStatus {
                nav_solution_status: status,
                sv_tracked: Some(chans.len() as u8),
                channels: chans
                    .iter()
                    .map(|&(prn, st, az, el, l1, l2)| GnssChannel {
                        prn: Some(prn),
                        tracking_status: Some(st),
                        azimuth_deg: Some(az),
                        elevation_deg: Some(el),
                        l1_snr_db: Some(l1),
                        l2_snr_db: Some(l2),
                    })
                    .collect(),
                hdop: Some(1.25),
                vdop: Some(2.5),
                dgps_correction_latency_s: None,
                dgps_reference_id: Some(7),
                gps_utc_week: Some(week),
                gps_utc_time_offset_s: Some(18.0),
                gnss_nav_message_latency_s: Some(0.125),
                geoidal_separation_m: Some(-34.5),
                receiver_type: Some(17),
                receiver_status: Some(0),
            };
            Case {
                bytes: finish(f),
                expected: Frame::Group(GroupFrame {
                    time: time_distance(td),
                    group: g.into(),
                }),
            }
        })
}

fn pps_case() -> impl Strategy<Value = Case> {
    (time_strategy(), any::<u32>(), any::<u8>()).prop_map(|(td, count, status)| {
        let mut f = group_header(7, td.0, td.1, td.2, td.3, td.4);
        f.extend_from_slice(&count.to_le_bytes());
        f.push(status);
        let g = PpsTimeRecovery {
            pps_count: (count != u32::MAX).then_some(count),
            time_sync_status: (status != 0xff).then_some(status),
        };
        Case {
            bytes: finish(f),
            expected: Frame::Group(GroupFrame {
                time: time_distance(td),
                group: g.into(),
            }),
        }
    })
}

fn unknown_group_case() -> impl Strategy<Value = Case> {
    // IDs this crate does not decode; the payload length keeps the frame a multiple of 4.
    (
        time_strategy(),
        prop_oneof![Just(8u16), Just(21), Just(20000), 400u16..500],
        0usize..60,
    )
        .prop_flat_map(|(td, id, words)| {
            proptest::collection::vec(any::<u8>(), 2 + 4 * words).prop_map(move |payload| {
                let mut f = group_header(id, td.0, td.1, td.2, td.3, td.4);
                f.extend_from_slice(&payload);
                Case {
                    bytes: finish(f),
                    expected: Frame::Group(GroupFrame {
                        time: time_distance(td),
                        group: Group::Unknown {
                            id: GroupId(id),
                            payload: payload.into(),
                        },
                    }),
                }
            })
        })
}

fn message_case() -> impl Strategy<Value = Case> {
    prop_oneof![
        (any::<u16>(), any::<u16>()).prop_map(|(tr, control)| {
            let mut f = message_header(90, tr);
            f.extend_from_slice(&control.to_le_bytes());
            Case {
                bytes: finish(f),
                expected: Frame::Message(MessageFrame {
                    transaction: tr,
                    message: ProgramControl { control }.into(),
                }),
            }
        }),
        (
            any::<u16>(),
            proptest::collection::vec(any::<u16>(), 0..30),
            1u16..201
        )
            .prop_map(|(tr, ids, rate)| {
                let mut f = message_header(52, tr);
                f.extend_from_slice(&(ids.len() as u16).to_le_bytes());
                for id in &ids {
                    f.extend_from_slice(&id.to_le_bytes());
                }
                f.extend_from_slice(&rate.to_le_bytes());
                Case {
                    bytes: finish(f),
                    expected: Frame::Message(MessageFrame {
                        transaction: tr,
                        message: Message::PrimaryDataPortControl(DataPortControl {
                            groups: ids.into_iter().map(GroupId).collect(),
                            output_rate_hz: Some(rate),
                        }),
                    }),
                }
            }),
        (any::<u16>(), any::<u16>(), any::<u16>(), "[a-z ]{0,32}").prop_map(
            |(tr, id, code, name)| {
                let mut f = message_header(0, tr);
                f.extend_from_slice(&id.to_le_bytes());
                f.extend_from_slice(&code.to_le_bytes());
                f.push(1);
                let mut field = name.clone().into_bytes();
                field.resize(32, 0);
                f.extend_from_slice(&field);
                Case {
                    bytes: finish(f),
                    expected: Frame::Message(MessageFrame {
                        transaction: tr,
                        message: Acknowledge {
                            message_id: MessageId(id),
                            response_code: ResponseCode(code),
                            new_params_status: 1,
                            rejected_parameter_name: name.trim_end_matches('\0').into(),
                        }
                        .into(),
                    }),
                }
            }
        ),
    ]
}

fn any_case() -> impl Strategy<Value = Case> {
    prop_oneof![
        nav_solution_case(),
        gnss_case(),
        pps_case(),
        unknown_group_case(),
        message_case()
    ]
}

/// Garbage biased towards the bytes that confuse a framer.
fn garbage() -> impl Strategy<Value = Vec<u8>> {
    let byte = prop_oneof![
        4 => any::<u8>(),
        1 => Just(b'$'),
        1 => Just(b'G'),
        1 => Just(b'M'),
        1 => Just(b'#'),
    ];
    let piece = prop_oneof![
        3 => proptest::collection::vec(byte, 0..12),
        1 => Just(b"$GRP".to_vec()),
        1 => Just(b"$MSG".to_vec()),
        1 => Just(b"$GRP\x01\x00\x84\x00".to_vec()),
    ];
    proptest::collection::vec(piece, 0..4).prop_map(|p| p.concat())
}

fn stream_decode(bytes: &[u8], chunk: usize) -> (Vec<Frame>, FramerStats) {
    let mut framer = Framer::new();
    let mut buf = BytesMut::new();
    let mut frames = Vec::new();
    for piece in bytes.chunks(chunk.max(1)) {
        buf.extend_from_slice(piece);
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(f)) => frames.push(f),
                Ok(None) => break,
                Err(_) => {}
            }
        }
    }
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(Some(f)) => frames.push(f),
            Ok(None) => break,
            Err(_) => {}
        }
    }
    (frames, *framer.stats())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn independent_frames_decode_to_their_values(case in any_case()) {
        prop_assert_eq!(decode_frame(&case.bytes), Ok(case.expected.clone()));
        // And the crate's encoder agrees with the independent one, byte for byte.
        prop_assert_eq!(&case.expected.encode().unwrap()[..], &case.bytes[..]);
    }

    #[test]
    fn frames_among_garbage_all_decode_and_only_they(
        items in proptest::collection::vec((garbage(), any_case()), 1..8),
        tail in garbage(),
        chunk in 1usize..300,
    ) {
        let mut stream = Vec::new();
        for (g, case) in &items {
            stream.extend_from_slice(g);
            stream.extend_from_slice(&case.bytes);
        }
        stream.extend_from_slice(&tail);
        let expected: Vec<Frame> = items.iter().map(|(_, c)| c.expected.clone()).collect();
        let (frames, stats) = stream_decode(&stream, chunk);
        prop_assert_eq!(&frames, &expected);
        prop_assert_eq!(stats.bytes_accepted + stats.bytes_discarded, stream.len() as u64);
        let datagram: Vec<Frame> =
            decode_datagram(&stream).into_iter().filter_map(Result::ok).collect();
        prop_assert_eq!(&datagram, &expected);
    }

    #[test]
    fn one_corrupted_byte_costs_exactly_its_frame(
        cases in proptest::collection::vec(any_case(), 2..6),
        which in any::<prop::sample::Index>(),
        offset in any::<prop::sample::Index>(),
        flip in 1u8..=255,
    ) {
        let victim = which.index(cases.len());
        let mut stream = Vec::new();
        let mut start = 0;
        for (i, case) in cases.iter().enumerate() {
            if i == victim {
                start = stream.len();
            }
            stream.extend_from_slice(&case.bytes);
        }
        let at = start + offset.index(cases[victim].bytes.len());
        stream[at] ^= flip;
        let (frames, _) = stream_decode(&stream, 64);
        let expected: Vec<Frame> = cases
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != victim)
            .map(|(_, c)| c.expected.clone())
            .collect();
        prop_assert_eq!(frames, expected);
    }

    #[test]
    fn arbitrary_bytes_never_panic_and_are_all_accounted(
        bytes in proptest::collection::vec(any::<u8>(), 0..2000),
        chunk in 1usize..64,
    ) {
        let (_, stats) = stream_decode(&bytes, chunk);
        prop_assert_eq!(stats.bytes_accepted + stats.bytes_discarded, bytes.len() as u64);
        let _ = decode_datagram(&bytes);
        let _ = decode_frame(&bytes);
    }
}
