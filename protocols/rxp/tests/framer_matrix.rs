//! The framer test matrix (written once, run over several streams): empty input, byte by byte,
//! whole stream, two packets per read, split at every offset (escape pairs included), markers
//! inside payloads, garbage and repeated sync bytes between packets, a bad escape then a good
//! packet, an oversized payload, truncation at EOF.

mod common;

use common::{bytes_of, expected, run_chunks, run_split, stream, Mark, TestPacket};
use onesite_rxp::{FrameError, PacketId};
use rstest::rstest;

const UNKNOWN: PacketId = PacketId::new(99, 0);

/// A header defining short ids 1 = pps_sync_ext, 2 = packed_frame_echo_hr.
fn header() -> TestPacket {
    let mut payload = vec![0u32; 12];
    payload[0] = u32::from_le_bytes(*b"VZ-4");
    payload[1] = u32::from_le_bytes(*b"00\0\0");
    payload.extend([0x000C_0001, 0x0042_0000]);
    TestPacket::long(PacketId::HEADER, payload)
}

/// Packets of every marker form, with payload words that look like markers.
fn packets() -> Vec<TestPacket> {
    vec![
        header(),
        TestPacket::short(
            PacketId::PPS_SYNC_EXT,
            1,
            vec![0x0E56_8941, 0x146C_8018, 0x0105_07DD, 0x0706_1617],
        ),
        TestPacket::long(
            UNKNOWN,
            vec![0xFFFF_FFFF, 1, 0xFFFF_FF00, 0xFFFF_FFAB, 2, 0xFFFF_FFFE],
        ),
        TestPacket {
            id: PacketId::VOID_DATA,
            mark: Mark::Void,
            payload: vec![],
        },
        TestPacket {
            id: PacketId::CRC32_CHECK,
            mark: Mark::Crc,
            payload: vec![0x0000_0107, 0xDEAD_BEEF],
        },
        TestPacket::short(
            PacketId::PACKED_FRAME_ECHO_HR,
            2,
            vec![0xD800_2710, 0xFF82_00BF, 0xFE00_0001, 0xFFFF_FFDF],
        ),
        TestPacket::long(PacketId::LINE_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![0xFFFF_FFFD]),
        TestPacket::long(PacketId::MEAS_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![7, 0xFFFF_FF01]),
    ]
}

#[derive(Debug, Clone, Copy)]
enum Feed {
    Whole,
    ByteByByte,
    TwoPacketsPerRead,
    EveryOffset,
}

fn packet_boundaries(p: &[TestPacket]) -> Vec<usize> {
    let mut cuts = vec![16];
    let mut at = 16;
    for k in 0..p.len() {
        at += stream(false, &p[k..=k]).len();
        cuts.push(at);
    }
    cuts
}

#[rstest]
fn matrix_yields_every_packet(
    #[values(
        Feed::Whole,
        Feed::ByteByByte,
        Feed::TwoPacketsPerRead,
        Feed::EveryOffset
    )]
    feed: Feed,
    #[values(true, false)] preamble: bool,
) {
    let p = packets();
    let bytes = stream(preamble, &p);
    let want = expected(&p);
    let check = |o: common::Outcome| {
        assert_eq!(o.packets, want);
        assert!(o.errors.is_empty(), "{:?}", o.errors);
        assert_eq!(o.stats.garbage_bytes, 0);
        assert_eq!(o.stats.preamble, preamble);
        assert_eq!(o.stats.escapes, 7);
    };
    match feed {
        Feed::Whole => check(run_chunks([bytes.as_slice()])),
        Feed::ByteByByte => check(run_chunks(bytes.chunks(1))),
        Feed::TwoPacketsPerRead => {
            let cuts = packet_boundaries(&p);
            let offset = if preamble { 0 } else { 16 };
            let two: Vec<usize> = cuts.iter().step_by(2).map(|c| c - offset).collect();
            check(run_split(&bytes, &two));
        }
        Feed::EveryOffset => {
            for k in 0..=bytes.len() {
                check(run_split(&bytes, &[k]));
            }
        }
    }
}

#[test]
fn empty_input_yields_nothing() {
    let o = run_chunks([&[][..]]);
    assert_eq!(o, common::Outcome::default());
    let o = run_chunks(std::iter::empty());
    assert!(o.packets.is_empty() && o.errors.is_empty());
}

#[rstest]
#[case::one_byte(vec![0x55])]
#[case::three_bytes(vec![1, 2, 3])]
#[case::sync_like(vec![0xFF, 0xFF, 0xFF, 0x00, 0xFF, 0xFF])]
#[case::aligned_junk(vec![0x11, 0x22, 0x33, 0x44, 0, 0, 0, 0])]
fn garbage_between_packets_costs_only_the_garbage(#[case] junk: Vec<u8>) {
    // The packet before the garbage must have a fixed length (line_stop, 0 words) for the
    // framer to see where it ends; garbage after a variable-length packet becomes its payload.
    let p = vec![
        header(),
        TestPacket::long(PacketId::LINE_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![5, 0xFFFF_FFFF]),
    ];
    let mut bytes = stream(true, &p[..2]);
    bytes.extend_from_slice(&junk);
    bytes.extend(stream(false, &p[2..]));
    for k in 0..=bytes.len() {
        let o = run_split(&bytes, &[k]);
        assert_eq!(o.packets, expected(&p), "split at {k}");
        assert_eq!(o.stats.garbage_bytes, junk.len() as u64);
        assert!(o.errors.is_empty());
    }
}

#[test]
fn leading_garbage_and_repeated_sync_bytes_are_skipped() {
    let p = vec![header(), TestPacket::long(UNKNOWN, vec![1, 2])];
    let mut bytes = vec![0x00, 0xFF, 0xFF, 0xFF, 0x00, 0xFF, 0xFF, 0x42];
    bytes.extend(stream(false, &p));
    let o = run_chunks(bytes.chunks(3));
    assert_eq!(o.packets, expected(&p));
    assert_eq!(o.stats.garbage_bytes, 8);
}

#[test]
fn misaligned_stream_resynchronises() {
    // A stream that starts 2 bytes into a word (a receiver that joined mid-stream).
    let p = vec![
        header(),
        TestPacket::long(PacketId::LINE_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![9]),
    ];
    let mut bytes = vec![0xAB, 0xCD];
    bytes.extend(stream(false, &p));
    let o = run_chunks([bytes.as_slice()]);
    assert_eq!(o.packets, expected(&p));
    assert_eq!(o.stats.garbage_bytes, 2);
}

#[test]
fn bad_escape_costs_that_packet_only() {
    let good = vec![header(), TestPacket::long(UNKNOWN, vec![3])];
    let mut words = vec![
        0xFFFF_FFFF,
        0x0063_0001,
        0x1234,
        0xFFFF_FF00,
        0x0000_1234,
        0x5678,
    ];
    let mut bytes = stream(false, &good[..1]);
    let bad_at = bytes.len() as u64 + 12;
    bytes.extend(bytes_of(&words));
    bytes.extend(stream(false, &good[1..]));
    for k in 0..=bytes.len() {
        let o = run_split(&bytes, &[k]);
        assert_eq!(o.packets, expected(&good), "split at {k}");
        assert_eq!(
            o.errors,
            [FrameError::BadEscape {
                id: Some(PacketId::new(99, 1)),
                offset: bad_at,
                next: Some(0x1234)
            }]
        );
        assert_eq!(o.stats.bad_escapes, 1);
    }
    // An escape as the very last word of the stream.
    words.truncate(4);
    let mut bytes = stream(false, &good);
    bytes.extend(bytes_of(&words));
    let o = run_chunks([bytes.as_slice()]);
    assert_eq!(o.packets, expected(&good));
    assert!(
        matches!(o.errors[..], [FrameError::BadEscape { next: None, .. }]),
        "{:?}",
        o.errors
    );
}

#[test]
fn oversized_payload_is_rejected_and_the_stream_continues() {
    // The driver caps payloads at 4096 bytes.
    let big = TestPacket::long(UNKNOWN, vec![0x0101_0101; 1025]);
    let p = vec![
        header(),
        big,
        TestPacket::long(PacketId::LINE_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![4]),
    ];
    let bytes = stream(true, &p);
    let o = run_chunks(bytes.chunks(1000));
    let mut want = expected(&p);
    want.remove(1);
    assert_eq!(o.packets, want);
    assert!(
        matches!(o.errors[..], [FrameError::PayloadTooLong { max: 4096, .. }]),
        "{:?}",
        o.errors
    );
    assert_eq!(o.stats.oversized, 1);
    // Only the marker was skipped; the rest of the oversized packet is hunted through.
    assert_eq!(o.stats.garbage_bytes, 4 + 4 * 1025);
}

#[test]
fn truncated_final_packet_is_emitted_short() {
    let p = vec![
        header(),
        TestPacket::long(PacketId::PPS_SYNC_EXT, vec![1, 2, 3, 4]),
    ];
    let bytes = stream(false, &p);
    // Cut inside the last word of pps_sync_ext: two whole payload words and 2 stray bytes.
    let cut = bytes.len() - 4 - 2;
    let o = run_chunks([&bytes[..cut]]);
    assert_eq!(o.packets[0], expected(&p)[0]);
    assert_eq!(o.packets[1], (PacketId::PPS_SYNC_EXT, bytes_of(&[1, 2])));
    assert_eq!(o.stats.truncated_tail_bytes, 2);
    let decoded = onesite_rxp::Packet::decode(o.packets[1].0, &o.packets[1].1.clone().into());
    assert!(
        matches!(
            decoded,
            Err(onesite_rxp::DecodeError::Truncated { field: "year", .. })
        ),
        "{decoded:?}"
    );
}

#[test]
fn unresolved_short_ids_are_skipped_and_counted() {
    let p = vec![header(), TestPacket::long(UNKNOWN, vec![1])];
    let mut bytes = stream(false, &p[..1]);
    bytes.extend(bytes_of(&[0xFFFF_FF09, 1, 2]));
    bytes.extend(stream(false, &p[1..]));
    let o = run_chunks([bytes.as_slice()]);
    assert_eq!(o.packets, expected(&p));
    assert_eq!(o.stats.unresolved_short_ids, 1);
}

#[test]
fn fixed_length_packet_does_not_wait_for_the_next_marker() {
    let mut framer = onesite_rxp::RxpFramer::new();
    let mut buf = bytes::BytesMut::from(
        stream(false, &[TestPacket::long(PacketId::PPS_SYNC, vec![5, 6])]).as_slice(),
    );
    let p = framer.decode(&mut buf).unwrap().unwrap();
    assert_eq!(p.id, PacketId::PPS_SYNC);
    assert!(framer.decode(&mut buf).unwrap().is_none());
}

/// Past garbage, a read that ends inside the hunt for a marker does not change what the hunt
/// finds: the skipped bytes are remembered. Here `FE FF FF FF` (void) right after skipped bytes
/// and before `FF FF FF FF` is a stray byte, not a void marker; it was taken for a void packet
/// when the next read began at it (found by the `scan_ranges` fuzz target, reads of 1 byte).
#[test]
fn a_hunt_split_across_reads_finds_what_one_read_finds() {
    let p = vec![header(), TestPacket::long(PacketId::LINE_STOP, vec![])];
    let mut bytes = stream(true, &p);
    bytes.extend_from_slice(&[
        0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0x03, 0x00,
    ]);
    let whole = run_chunks([bytes.as_slice()]);
    assert_eq!(whole.packets, expected(&p));
    assert_eq!(whole.stats.garbage_bytes, 12);
    for k in 0..=bytes.len() {
        assert_eq!(run_split(&bytes, &[k]), whole, "split at {k}");
    }
    assert_eq!(run_chunks(bytes.chunks(1)), whole, "byte by byte");
}

/// The same when the read ends on the stray byte itself: the next read starts with
/// `xx FF FF FF FF id`, which the one-step path at the front of a read took for the short
/// marker `xx` of a fixed-length packet (found by the `scan_ranges` fuzz target: a `units`
/// packet after garbage lost, a shot made of its bytes).
#[test]
fn a_stray_byte_before_a_long_marker_after_garbage_is_skipped_at_any_split() {
    // A header whose short id 1 is `laser_shot_2angles_hr` 67/0, a fixed-length packet.
    let mut table = header();
    table.payload.truncate(12);
    table.payload.push(0x0043_0000);
    let p = vec![
        table,
        TestPacket::long(PacketId::LINE_STOP, vec![]),
        TestPacket::long(UNKNOWN, vec![7, 8, 9, 10, 11]),
    ];
    let mut bytes = stream(true, &p[..2]);
    // Garbage, then a stray byte that is a defined short id (1), then the long marker.
    bytes.extend_from_slice(&[0xE3, 0xE3, 0xE3, 0xE3, 0xE3, 0x01]);
    bytes.extend(stream(false, &p[2..]));
    let whole = run_chunks([bytes.as_slice()]);
    assert_eq!(whole.packets, expected(&p));
    assert_eq!(whole.stats.garbage_bytes, 6);
    for k in 0..=bytes.len() {
        assert_eq!(run_split(&bytes, &[k]), whole, "split at {k}");
    }
}
