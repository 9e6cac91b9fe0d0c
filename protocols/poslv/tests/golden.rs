//! Golden vectors, checked both ways: `decode(bytes) == spelled-out value` and
//! `encode(value) == bytes`.
//!
//! * Real frames from a POS LV 110 V5 (`testdata/*.bin`, provenance in `testdata/README.md`),
//!   with the field values read by the independent `testdata/extract_frames.py`.
//! * Hand-built frames for layouts the capture lacks (groups 5, 10 in its 56-byte form, 3
//!   without channels and with invalid values; messages 0 and 90), one field per line, offsets
//!   from the reference tables.
#![expect(
    clippy::excessive_precision,
    reason = "f32 values are spelled as the exact doubles the extractor printed"
)]

use bytes::Bytes;
use onesite_poslv::*;

fn both_ways(bytes: &[u8], expected: &Frame) {
    let decoded = decode_frame(bytes).expect("golden frame decodes");
    assert_eq!(&decoded, expected);
    let encoded = expected.encode().expect("golden frame encodes");
    assert_eq!(
        &encoded[..],
        bytes,
        "encode(value) differs from the golden bytes"
    );
}

fn group(time: TimeDistance, group: impl Into<Group>) -> Frame {
    Frame::Group(GroupFrame {
        time,
        group: group.into(),
    })
}

fn message(transaction: u16, message: impl Into<Message>) -> Frame {
    Frame::Message(MessageFrame {
        transaction,
        message: message.into(),
    })
}

/// Time 1 GPS seconds of week, Time 2 POS time, POS distance −0.001 m (as the V5 sends).
fn v5_time(gps_sow: f64, pos_s: f64) -> TimeDistance {
    TimeDistance::gps_pos(gps_sow, pos_s, -0.001)
}

#[test]
fn real_group_1_nav_solution() {
    let expected = group(
        v5_time(152182.60424703034, 1756.199227342023),
        NavSolution {
            latitude_deg: Some(44.24494086808903),
            longitude_deg: Some(-76.50962101571727),
            altitude_m: Some(72.79633115808275),
            north_velocity_m_s: Some(0.41688886284828186),
            east_velocity_m_s: Some(0.2506512403488159),
            down_velocity_m_s: Some(-0.27953463792800903),
            roll_deg: Some(2.045509772660849),
            pitch_deg: Some(1.3181307736020005),
            heading_deg: Some(20.812475084968014),
            wander_angle_deg: Some(3.835099947298263e-05),
            track_angle_deg: Some(31.016067504882812),
            speed_m_s: Some(0.48643845319747925),
            angular_rate_longitudinal_deg_s: Some(-0.05503791198134422),
            angular_rate_transverse_deg_s: Some(0.21577057242393494),
            angular_rate_down_deg_s: Some(0.20160354673862457),
            acceleration_longitudinal_m_s2: Some(0.038427624851465225),
            acceleration_transverse_m_s2: Some(0.03970756381750107),
            acceleration_down_m_s2: Some(-0.07990846037864685),
            alignment_status: Some(4),
        },
    );
    both_ways(include_bytes!("../testdata/group_1.bin"), &expected);
}

#[test]
fn real_group_2_nav_performance() {
    let expected = group(
        v5_time(152182.8148900409, 1756.4098703525906),
        NavPerformance {
            north_position_rms_m: Some(20.667160034179688),
            east_position_rms_m: Some(17.3415584564209),
            down_position_rms_m: Some(25.364818572998047),
            north_velocity_rms_m_s: Some(3.3864693641662598),
            east_velocity_rms_m_s: Some(1.3689608573913574),
            down_velocity_rms_m_s: Some(0.31377166509628296),
            roll_rms_deg: Some(1.162558674812317),
            pitch_rms_deg: Some(1.162558674812317),
            heading_rms_deg: Some(55.0),
            error_ellipsoid_semi_major_m: Some(20.921281814575195),
            error_ellipsoid_semi_minor_m: Some(17.033090591430664),
            error_ellipsoid_orientation_deg: Some(12.776189804077148),
        },
    );
    both_ways(include_bytes!("../testdata/group_2.bin"), &expected);
}

#[test]
fn real_group_3_primary_gnss_with_19_channels() {
    #[rustfmt::skip]
    let channels: [(u16, f32, f32, f32, f32); 19] = [
        (3, 154.0, 58.0, 49.10000228881836, 38.400001525878906),
        (6, 118.0, 59.0, 49.10000228881836, 36.79999923706055),
        (7, 298.0, 26.0, 43.29999923706055, 42.70000076293945),
        (10, 300.0, 10.0, 41.20000076293945, 26.200000762939453),
        (13, 292.0, 52.0, 48.70000076293945, 36.900001525878906),
        (16, 44.0, 65.0, 48.400001525878906, 39.400001525878906),
        (19, 176.0, 26.0, 45.10000228881836, 34.0),
        (21, 58.0, 7.0, 36.60000228881836, 18.30000114440918),
        (23, 226.0, 60.0, 49.70000076293945, 39.400001525878906),
        (30, 60.0, 36.0, 46.0, 33.0),
        (31, 108.0, 7.0, 36.900001525878906, 43.10000228881836),
        (57, 248.0, 21.0, 48.400001525878906, 43.900001525878906),
        (58, 304.0, 25.0, 45.900001525878906, 44.0),
        (60, 298.0, 21.0, 47.60000228881836, 41.79999923706055),
        (66, 78.0, 40.0, 47.70000076293945, 46.29999923706055),
        (67, 352.0, 62.0, 53.70000076293945, 49.29999923706055),
        (68, 52.0, 42.0, 51.29999923706055, 47.0),
        (69, 136.0, 47.0, 49.900001525878906, 47.20000076293945),
        (70, 176.0, 8.0, 44.10000228881836, 42.60000228881836),
    ];
    let expected = group(
        v5_time(152182.11437800576, 1755.7093583174476),
        PrimaryGnssStatus {
            nav_solution_status: 2,
            sv_tracked: Some(19),
            channels: channels
                .iter()
                .map(|&(prn, az, el, l1, l2)| GnssChannel {
                    prn: Some(prn),
                    tracking_status: Some(5),
                    azimuth_deg: Some(az),
                    elevation_deg: Some(el),
                    l1_snr_db: Some(l1),
                    l2_snr_db: Some(l2),
                })
                .collect(),
            hdop: Some(0.6086843609809875),
            vdop: Some(0.8531377911567688),
            dgps_correction_latency_s: Some(0.0),
            dgps_reference_id: None, // 0xFFFF on the wire
            gps_utc_week: Some(1694),
            gps_utc_time_offset_s: Some(15.0),
            gnss_nav_message_latency_s: Some(0.1689222753047943),
            geoidal_separation_m: Some(-34.53499984741211),
            receiver_type: Some(16),
            receiver_status: None, // 0xFFFFFFFF on the wire
        },
    );
    both_ways(include_bytes!("../testdata/group_3.bin"), &expected);
}

#[test]
fn real_group_4_imu_data() {
    let expected = group(
        v5_time(152181.9086340456, 1755.503614307123),
        ImuData {
            delta_velocity_counts: [Some(-3004), Some(-104), Some(-64)],
            delta_angle_counts: [Some(-12), Some(3), Some(-17)],
            data_status: 0,
            imu_type: Some(34),
            data_rate_code: Some(2),
            imu_status: 0,
        },
    );
    both_ways(include_bytes!("../testdata/group_4.bin"), &expected);
    let Frame::Group(GroupFrame {
        group: Group::ImuData(imu),
        ..
    }) = expected
    else {
        unreachable!()
    };
    assert_eq!(imu.data_rate_hz(), Some(200));
}

#[test]
fn real_group_7_pps() {
    let expected = group(
        v5_time(152182.0, 1755.5949803117096),
        PpsTimeRecovery {
            pps_count: Some(1756),
            time_sync_status: Some(2),
        },
    );
    both_ways(include_bytes!("../testdata/group_7.bin"), &expected);
}

#[test]
fn real_group_10_general_status() {
    let expected = group(
        v5_time(152182.40339802025, 1755.9983783319474),
        GeneralStatus {
            status_a: 0x170,
            status_b: 0x0085_0000,
            status_c: 0x1000,
            fdir_level1: 0x1200_0000,
            fdir_level1_imu_failures: Some(0),
            fdir_level2: 0x10,
            fdir_level3: 0,
            fdir_level4: 0,
            fdir_level5: 0,
            extended_status: Some(0),
        },
    );
    both_ways(include_bytes!("../testdata/group_10.bin"), &expected);
}

#[test]
fn real_group_99_versions() {
    let expected = group(
        v5_time(152182.40339802025, 1755.9983783319474),
        Versions {
            system_version: "LV-110,VER5,S/N5268,HW1.1-10,SW07.00-Mar01/12,ICD04.27,OS6.4.1,\
                             IMU34,PGPS16,SGPS0,DMI2,GIM0,RTK-0"
                .into(),
            primary_gnss_version: "BD960    SN:5136K22352, v.00443, channels:76, OMNSN:1422352 "
                .into(),
            secondary_gnss_version: String::new(),
            total_hours_h: Some(162.3877716064453),
            number_of_runs: Some(77),
            average_run_length_h: Some(2.108888864517212),
            longest_run_h: Some(27.700000762939453),
            current_run_h: Some(0.4877777695655823),
        },
    );
    both_ways(include_bytes!("../testdata/group_99.bin"), &expected);
}

#[test]
fn real_group_20000_is_unknown_and_kept_whole() {
    let bytes = include_bytes!("../testdata/group_20000.bin");
    let expected = group(
        v5_time(152182.40339802025, 1755.9983783319474),
        Group::Unknown {
            id: GroupId::USER_DIAGNOSTICS,
            payload: Bytes::copy_from_slice(&bytes[34..bytes.len() - 4]),
        },
    );
    both_ways(bytes, &expected);
}

#[test]
fn real_message_20_installation_parameters() {
    let expected = message(
        65534,
        GeneralInstallParams {
            time1_base: TimeBase::GpsSecondsOfWeek,
            time2_base: TimeBase::PosTime,
            distance_kind: DistanceKind::Pos,
            autostart: 1,
            ref_to_imu_lever_arm_m: Some([0.0, 0.0, 0.0]),
            ref_to_primary_gnss_lever_arm_m: Some([
                0.4300000071525574,
                -0.06499999761581421,
                -0.4699999988079071,
            ]),
            ref_to_aux1_gnss_lever_arm_m: Some([0.0, 0.0, 0.0]),
            ref_to_aux2_gnss_lever_arm_m: Some([0.0, 0.0, 0.0]),
            imu_wrt_ref_mounting_angles_deg: Some([0.0, -90.0, 0.0]),
            ref_wrt_vehicle_mounting_angles_deg: Some([0.0, 0.0, 0.0]),
            multipath_environment: Some(2),
        },
    );
    both_ways(include_bytes!("../testdata/message_20.bin"), &expected);
}

#[test]
fn real_message_50_navigation_mode() {
    let expected = message(
        65535,
        NavigationMode {
            mode: NavigationMode::NAVIGATE,
        },
    );
    both_ways(include_bytes!("../testdata/message_50.bin"), &expected);
}

#[test]
fn real_message_52_primary_port_odd_group_count() {
    let expected = Frame::Message(MessageFrame {
        transaction: 65534,
        message: Message::PrimaryDataPortControl(DataPortControl {
            groups: [1, 10, 3].map(GroupId).to_vec(),
            output_rate_hz: Some(20),
        }),
    });
    both_ways(include_bytes!("../testdata/message_52.bin"), &expected);
}

#[test]
fn real_message_61_secondary_port() {
    let ids = [
        1, 2, 4, 5, 9, 10, 99, 10001, 10006, 10009, 10011, 10012, 20000,
    ];
    let expected = Frame::Message(MessageFrame {
        transaction: 65534,
        message: Message::SecondaryDataPortControl(DataPortControl {
            groups: ids.map(GroupId).to_vec(),
            output_rate_hz: Some(10),
        }),
    });
    both_ways(include_bytes!("../testdata/message_61.bin"), &expected);
}

#[rustfmt::skip]
const GROUP_5_EVENT: [u8; 44] = [
    0x24, 0x47, 0x52, 0x50,                         //  0 "$GRP"
    0x05, 0x00,                                     //  4 group 5
    0x24, 0x00,                                     //  6 byte count 36
    0x00, 0x00, 0x00, 0x00, 0x01, 0x18, 0x15, 0x41, //  8 time 1 = 345600.25 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x44, 0x8f, 0x40, // 16 time 2 = 1000.5 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x29, 0x40, // 24 distance = 12.5 m
    0x01,                                           // 32 time 1 GPS SOW, time 2 POS time
    0x02,                                           // 33 distance type DMI
    0x2a, 0x00, 0x00, 0x00,                         // 34 event pulse number 42
    0x00, 0x00,                                     // 38 pad
    0x44, 0x25,                                     // 40 checksum
    0x24, 0x23,                                     // 42 "$#"
];

#[test]
fn hand_group_5_event_1() {
    let expected = Frame::Group(GroupFrame {
        time: TimeDistance {
            time1: TimeTag::gps(345600.25),
            time2: TimeTag::pos(1000.5),
            distance: DistanceTag {
                kind: DistanceKind::Dmi,
                metres: Some(12.5),
            },
        },
        group: Group::Event1(Event {
            pulse_number: Some(42),
        }),
    });
    both_ways(&GROUP_5_EVENT, &expected);
}

#[rustfmt::skip]
const GROUP_10_TNG3_56: [u8; 64] = [
    0x24, 0x47, 0x52, 0x50, 0x0a, 0x00, 0x38, 0x00, //  0 "$GRP", group 10, byte count 56
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x59, 0x40, //  8 time 1 = 100.0 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40, // 16 time 2 = 2.0 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24 distance = 0.0 m
    0x02, 0x00,                                     // 32 time 1 UTC SOW, time 2 POS; distance N/A
    0x70, 0x01, 0x00, 0x00,                         // 34 status A 0x170
    0x00, 0x00, 0x85, 0x00,                         // 38 status B 0x850000
    0x00, 0x10, 0x00, 0x00,                         // 42 status C 0x1000
    0x00, 0x00, 0x00, 0x12,                         // 46 FDIR 1 0x12000000
    0x03, 0x00,                                     // 50 FDIR 1 IMU failures 3
    0x10, 0x00,                                     // 52 FDIR 2 0x10
    0x00, 0x00,                                     // 54 FDIR 3
    0x01, 0x00,                                     // 56 FDIR 4 0x1
    0x00, 0x08,                                     // 58 FDIR 5 0x800
    0xc0, 0x98,                                     // 60 checksum (no extended status, no pad)
    0x24, 0x23,                                     // 62 "$#"
];

#[test]
fn hand_group_10_older_56_byte_form() {
    let expected = Frame::Group(GroupFrame {
        time: TimeDistance {
            time1: TimeTag::utc(100.0),
            time2: TimeTag::pos(2.0),
            distance: DistanceTag {
                kind: DistanceKind::NotApplicable,
                metres: Some(0.0),
            },
        },
        group: Group::GeneralStatus(GeneralStatus {
            status_a: 0x170,
            status_b: 0x0085_0000,
            status_c: 0x1000,
            fdir_level1: 0x1200_0000,
            fdir_level1_imu_failures: Some(3),
            fdir_level2: 0x10,
            fdir_level3: 0,
            fdir_level4: 1,
            fdir_level5: 0x800,
            extended_status: None,
        }),
    });
    both_ways(&GROUP_10_TNG3_56, &expected);
}

#[rustfmt::skip]
const GROUP_3_NO_CHANNELS_INVALID: [u8; 84] = [
    0x24, 0x47, 0x52, 0x50, 0x03, 0x00, 0x4c, 0x00, //  0 "$GRP", group 3, byte count 76
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, //  8 time 1 = 1.5 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, // 16 time 2 = 1.5 s
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // 24 distance 0
    0x00, 0x00,                                     // 32 both POS time (before GNSS time), N/A
    0xff,                                           // 34 solution status −1 (unknown)
    0x00,                                           // 35 0 SVs tracked
    0x00, 0x00,                                     // 36 channel byte count 0
    0xff, 0xff, 0xff, 0xff,                         // 38 HDOP invalid
    0xff, 0xff, 0xff, 0xff,                         // 42 VDOP invalid
    0xff, 0xff, 0xff, 0xff,                         // 46 DGPS latency invalid
    0xff, 0xff,                                     // 50 DGPS reference ID invalid
    0x00, 0x00, 0x00, 0x00,                         // 52 week 0 (not available)
    0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, // 56 GPS−UTC offset invalid
    0xff, 0xff, 0xff, 0xff,                         // 64 nav message latency invalid
    0xff, 0xff, 0xff, 0xff,                         // 68 geoidal separation invalid
    0x10, 0x00,                                     // 72 receiver type 16 (BD960)
    0xff, 0xff, 0xff, 0xff,                         // 74 receiver status invalid
    0x00, 0x00,                                     // 78 pad
    0x29, 0xc4,                                     // 80 checksum
    0x24, 0x23,                                     // 82 "$#"
];

#[test]
fn hand_group_3_without_channels_all_invalid() {
    let expected = Frame::Group(GroupFrame {
        time: TimeDistance {
            time1: TimeTag::pos(1.5),
            time2: TimeTag::pos(1.5),
            distance: DistanceTag {
                kind: DistanceKind::NotApplicable,
                metres: Some(0.0),
            },
        },
        group: Group::PrimaryGnssStatus(PrimaryGnssStatus {
            nav_solution_status: -1,
            sv_tracked: Some(0),
            channels: Vec::new(),
            hdop: None,
            vdop: None,
            dgps_correction_latency_s: None,
            dgps_reference_id: None,
            gps_utc_week: Some(0),
            gps_utc_time_offset_s: None,
            gnss_nav_message_latency_s: None,
            geoidal_separation_m: None,
            receiver_type: Some(16),
            receiver_status: None,
        }),
    });
    both_ways(&GROUP_3_NO_CHANNELS_INVALID, &expected);
}

#[rustfmt::skip]
const MESSAGE_0_ACK: [u8; 52] = [
    0x24, 0x4d, 0x53, 0x47,                         //  0 "$MSG"
    0x00, 0x00, 0x2c, 0x00,                         //  4 message 0, byte count 44
    0x07, 0x00,                                     //  8 transaction 7
    0x14, 0x00,                                     // 10 acknowledges message 20
    0x04, 0x00,                                     // 12 response 4: parameter error
    0x00,                                           // 14 no parameter changed
    b'l', b'e', b'v', b'e', b'r', b' ', b'a', b'r', b'm', // 15 rejected parameter name
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, // (32 bytes)
    0x00,                                           // 47 pad
    0xbe, 0x24,                                     // 48 checksum
    0x24, 0x23,                                     // 50 "$#"
];

#[test]
fn hand_message_0_acknowledge() {
    let expected = message(
        7,
        Acknowledge {
            message_id: MessageId::GENERAL_INSTALL_PARAMS,
            response_code: ResponseCode::PARAMETER_ERROR,
            new_params_status: 0,
            rejected_parameter_name: "lever arm".into(),
        },
    );
    both_ways(&MESSAGE_0_ACK, &expected);
}

#[rustfmt::skip]
const MESSAGE_90_ALIVE: [u8; 16] = [
    0x24, 0x4d, 0x53, 0x47, // "$MSG"
    0x5a, 0x00, 0x08, 0x00, // message 90, byte count 8
    0x34, 0x12,             // transaction 0x1234
    0x00, 0x00,             // control 0: controller alive
    0xcf, 0x35,             // checksum
    0x24, 0x23,             // "$#"
];

#[test]
fn hand_message_90_keep_alive() {
    both_ways(&MESSAGE_90_ALIVE, &message(0x1234, ProgramControl::alive()));
}

#[test]
fn accepted_ack_helper_and_group_builders_encode_decodable_frames() {
    let ack = encode_message(&Acknowledge::accepted(MessageId(52)).into(), 9).unwrap();
    assert_eq!(ack.len(), 52);
    let Frame::Message(m) = decode_frame(&ack).unwrap() else {
        panic!("not a message")
    };
    assert_eq!(m.transaction, 9);
    assert_eq!(
        m.message,
        Message::Acknowledge(Acknowledge {
            message_id: MessageId(52),
            response_code: ResponseCode::ACCEPTED,
            new_params_status: 0,
            rejected_parameter_name: String::new(),
        })
    );
    let time = TimeDistance::gps_pos(1.0, 2.0, 3.0);
    for (group, len) in [
        (Group::from(NavSolution::default()), 140),
        (NavPerformance::default().into(), 88),
        (PpsTimeRecovery::default().into(), 44),
        (
            GeneralStatus {
                extended_status: Some(0),
                ..Default::default()
            }
            .into(),
            68,
        ),
        (Versions::default().into(), 340),
    ] {
        let bytes = encode_group(&group, &time).unwrap();
        assert_eq!(bytes.len(), len, "{:?}", group.id());
        assert_eq!(word_sum(&bytes), 0);
        let Frame::Group(g) = decode_frame(&bytes).unwrap() else {
            panic!("not a group")
        };
        assert_eq!(g.group, group);
    }
}

// ---- malformed cases, each with its exact error ----

#[test]
fn flipped_byte_is_a_bad_checksum_with_both_words() {
    let mut bytes = MESSAGE_90_ALIVE;
    bytes[10] = 0x01; // control 1
    assert_eq!(
        decode_frame(&bytes),
        Err(FrameError::BadChecksum {
            kind: FrameKind::Message,
            id: 90,
            expected: 0x35ce,
            actual: 0x35cf,
        })
    );
}

#[test]
fn missing_terminator_is_reported() {
    let mut bytes = MESSAGE_90_ALIVE;
    bytes[15] = b'!';
    assert_eq!(
        decode_frame(&bytes),
        Err(FrameError::BadTerminator {
            kind: FrameKind::Message,
            id: 90,
            found: *b"$!"
        })
    );
}

#[test]
fn intact_group_1_of_wrong_length_is_malformed_not_misread() {
    // A checksum-valid Group 1 with 4 extra bytes (byte count 136).
    let mut frame = include_bytes!("../testdata/group_1.bin")[..136].to_vec();
    frame.extend_from_slice(&[0, 0, 0, 0]);
    frame[6] = 136;
    frame.extend_from_slice(&[0, 0, b'$', b'#']);
    let sum = word_sum(&frame);
    let n = frame.len();
    frame[n - 4..n - 2].copy_from_slice(&0u16.wrapping_sub(sum).to_le_bytes());
    assert_eq!(
        decode_frame(&frame),
        Err(FrameError::Malformed {
            kind: FrameKind::Group,
            id: 1,
            source: DecodeError::BadLength {
                expected: 102,
                found: 106
            },
        })
    );
}

#[test]
fn group_3_body_not_a_whole_number_of_channels_is_malformed() {
    let mut frame = GROUP_3_NO_CHANNELS_INVALID[..80].to_vec();
    frame.splice(78..78, [0u8; 8]); // 8 more bytes: not a multiple of 20
    frame[6] = 84;
    frame.extend_from_slice(&[0, 0, b'$', b'#']);
    let sum = word_sum(&frame);
    let n = frame.len();
    frame[n - 4..n - 2].copy_from_slice(&0u16.wrapping_sub(sum).to_le_bytes());
    assert!(matches!(
        decode_frame(&frame),
        Err(FrameError::Malformed {
            id: 3,
            source: DecodeError::BadLength { found: 54, .. },
            ..
        })
    ));
}

#[test]
fn encoding_a_frame_beyond_the_byte_count_is_refused() {
    let g3 = PrimaryGnssStatus {
        channels: vec![GnssChannel::default(); 3300],
        ..Default::default()
    };
    let time = TimeDistance::gps_pos(0.0, 0.0, 0.0);
    let mut out = bytes::BytesMut::from(&b"keep"[..]);
    assert!(matches!(
        encode_group_into(&g3.into(), &time, &mut out),
        Err(EncodeError::TooLong {
            id: 3,
            len: 66084,
            ..
        })
    ));
    assert_eq!(&out[..], b"keep", "nothing appended on error");
}
