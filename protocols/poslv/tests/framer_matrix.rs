//! The framer test matrix, written once and run against both entry points: the stream
//! [`Framer`] (TCP; chunks arrive one read at a time) and the [`DatagramDecoder`] (UDP; the
//! chunks of a case form one datagram, since a datagram is always a whole input).

use bytes::BytesMut;
use onesite_poslv::*;
use rstest::rstest;

const G1: &[u8] = include_bytes!("../testdata/group_1.bin");
const G3: &[u8] = include_bytes!("../testdata/group_3.bin");
const M20: &[u8] = include_bytes!("../testdata/message_20.bin");
const M50: &[u8] = include_bytes!("../testdata/message_50.bin");

#[derive(Clone, Copy, Debug)]
enum Entry {
    Stream,
    Datagram,
}

/// What an entry point made of a whole input.
#[derive(Debug, Default)]
struct Outcome {
    frames: Vec<Frame>,
    errors: Vec<FrameError>,
    stats: FramerStats,
    /// Errors the stream framer raised before the end of input (not at EOF).
    errors_before_eof: usize,
}

impl Entry {
    fn run(self, chunks: &[&[u8]]) -> Outcome {
        let mut out = Outcome::default();
        match self {
            Entry::Stream => {
                let mut framer = Framer::new();
                let mut buf = BytesMut::new();
                for chunk in chunks {
                    buf.extend_from_slice(chunk);
                    loop {
                        match framer.decode(&mut buf) {
                            Ok(Some(f)) => out.frames.push(f),
                            Ok(None) => break,
                            Err(e) => out.errors.push(e),
                        }
                    }
                }
                out.errors_before_eof = out.errors.len();
                loop {
                    match framer.decode_eof(&mut buf) {
                        Ok(Some(f)) => out.frames.push(f),
                        Ok(None) => break,
                        Err(e) => out.errors.push(e),
                    }
                }
                assert!(buf.is_empty(), "decode_eof leaves nothing behind");
                out.stats = *framer.stats();
            }
            Entry::Datagram => {
                let datagram = chunks.concat();
                let mut decoder = DatagramDecoder::new();
                for event in decoder.decode(&datagram) {
                    match event {
                        Ok(f) => out.frames.push(f),
                        Err(e) => out.errors.push(e),
                    }
                }
                out.stats = *decoder.stats();
                out.errors_before_eof = out.errors.len();
            }
        }
        let total: usize = chunks.iter().map(|c| c.len()).sum();
        assert_eq!(
            out.stats.bytes_accepted + out.stats.bytes_discarded,
            total as u64,
            "every input byte is counted once"
        );
        assert_eq!(out.stats.frames, out.frames.len() as u64);
        assert_eq!(out.stats.rejected.total(), out.errors.len() as u64);
        out
    }
}

fn decoded(frames: &[&[u8]]) -> Vec<Frame> {
    frames.iter().map(|f| decode_frame(f).unwrap()).collect()
}

#[rstest]
fn empty_input(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let out = entry.run(&[]);
    assert!(out.frames.is_empty() && out.errors.is_empty());
    assert_eq!(out.stats, FramerStats::default());
}

#[rstest]
fn byte_by_byte(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let stream = [G1, M20, G3, M50].concat();
    let chunks: Vec<&[u8]> = stream.chunks(1).collect();
    let out = entry.run(&chunks);
    assert_eq!(out.frames, decoded(&[G1, M20, G3, M50]));
    assert!(out.errors.is_empty());
    assert_eq!(out.stats.bytes_discarded, 0);
    assert_eq!((out.stats.groups, out.stats.messages), (2, 2));
}

#[rstest]
fn whole_stream_in_one_write(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let stream = [G1, M20, G3, M50, G1].concat();
    let out = entry.run(&[&stream]);
    assert_eq!(out.frames, decoded(&[G1, M20, G3, M50, G1]));
    assert!(out.errors.is_empty());
}

#[rstest]
fn two_frames_in_one_read(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let two = [M50, G1].concat();
    let out = entry.run(&[&two]);
    assert_eq!(out.frames, decoded(&[M50, G1]));
    assert_eq!(out.stats.bytes_accepted, two.len() as u64);
}

#[rstest]
fn frame_split_at_every_offset(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    for frame in [G1, M50] {
        for k in 0..=frame.len() {
            let out = entry.run(&[&frame[..k], &frame[k..]]);
            assert_eq!(out.frames, decoded(&[frame]), "split at {k}");
            assert!(out.errors.is_empty(), "split at {k}: {:?}", out.errors);
        }
    }
}

#[rstest]
fn leading_garbage_and_repeated_sync_bytes(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let garbage: &[u8] = b"\x00\xff$G$GR$GRP$GRP$MSG$MSG$#$$$";
    let out = entry.run(&[garbage, G1, M50]);
    assert_eq!(out.frames, decoded(&[G1, M50]));
    assert_eq!(out.stats.bytes_discarded, garbage.len() as u64);
    // Each false "$GRP"/"$MSG" start reads the following token as its byte count (> cap).
    assert!(!out.errors.is_empty());
    assert!(out
        .errors
        .iter()
        .all(|e| matches!(e, FrameError::LengthTooLarge { .. })));
}

#[rstest]
fn frame_behind_a_false_start_is_found(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    // "$GRP", id 1, byte count 132: a plausible header whose claimed frame swallows G1.
    let false_start: &[u8] = &[b'$', b'G', b'R', b'P', 1, 0, 132, 0];
    let out = entry.run(&[false_start, G1, M50]);
    assert_eq!(out.frames, decoded(&[G1, M50]));
    assert_eq!(out.stats.bytes_discarded, false_start.len() as u64);
    assert_eq!(out.errors.len(), 1, "{:?}", out.errors);
}

#[rstest]
fn bad_checksum_then_good_frame(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    let mut bad = G1.to_vec();
    bad[40] ^= 0x01; // one latitude bit
    let out = entry.run(&[&bad, G3]);
    assert_eq!(out.frames, decoded(&[G3]));
    assert!(matches!(
        out.errors[..],
        [FrameError::BadChecksum {
            kind: FrameKind::Group,
            id: 1,
            ..
        }]
    ));
    assert_eq!(out.stats.rejected.bad_checksum, 1);
    assert_eq!(out.stats.bytes_discarded, G1.len() as u64);
}

#[rstest]
fn oversized_length_is_refused_before_buffering(
    #[values(Entry::Stream, Entry::Datagram)] entry: Entry,
) {
    let header: &[u8] = &[b'$', b'M', b'S', b'G', 20, 0, 0xf0, 0xff]; // byte count 65520
    let out = entry.run(&[header, M20]);
    assert_eq!(out.frames, decoded(&[M20]));
    assert_eq!(
        out.errors,
        [FrameError::LengthTooLarge {
            kind: FrameKind::Message,
            id: 20,
            len: 65528,
            max: 4096
        }]
    );
    // The stream framer says so from the 8 header bytes alone, without waiting for 64 KiB.
    let mut framer = Framer::new();
    let mut buf = BytesMut::from(header);
    assert!(matches!(
        framer.decode(&mut buf),
        Err(FrameError::LengthTooLarge { .. })
    ));
    assert_eq!(framer.decode(&mut buf), Ok(None));
    assert!(buf.is_empty());
}

#[rstest]
fn truncation_at_eof(#[values(Entry::Stream, Entry::Datagram)] entry: Entry) {
    for cut in 1..4 {
        let out = entry.run(&[G1, &G3[..cut]]);
        assert_eq!(out.frames, decoded(&[G1]));
        assert!(
            out.errors.is_empty(),
            "a token prefix at EOF is garbage, not a frame"
        );
        assert_eq!(out.stats.bytes_discarded, cut as u64);
    }
    for cut in [4, 7, 8, 100, G3.len() - 1] {
        let out = entry.run(&[G1, &G3[..cut]]);
        assert_eq!(out.frames, decoded(&[G1]), "cut at {cut}");
        assert_eq!(
            out.stats.rejected.truncated, 1,
            "cut at {cut}: {:?}",
            out.errors
        );
        if let Entry::Stream = entry {
            assert_eq!(
                out.errors_before_eof, 0,
                "incomplete is never an error before EOF"
            );
        }
        if cut >= 8 {
            assert_eq!(
                out.errors,
                [FrameError::Truncated {
                    kind: FrameKind::Group,
                    id: 3,
                    len: G3.len(),
                    available: cut
                }]
            );
        }
    }
}

#[test]
fn a_smaller_cap_refuses_group_3() {
    let mut framer = Framer::with_max_frame_len(256);
    let mut buf = BytesMut::from(G3);
    assert!(matches!(
        framer.decode(&mut buf),
        Err(FrameError::LengthTooLarge {
            id: 3,
            len: 464,
            max: 256,
            ..
        })
    ));
}

#[test]
fn bad_lengths_are_rejected_by_cause() {
    let mut framer = Framer::new();
    // Byte count 30 (total 38) is not a multiple of 4; byte count 4 is below the minimum.
    let mut buf = BytesMut::from(&b"$GRP\x01\x00\x1e\x00$MSG\x00\x00\x04\x00"[..]);
    assert!(matches!(
        framer.decode(&mut buf),
        Err(FrameError::BadLength {
            len: 38,
            min: 40,
            ..
        })
    ));
    assert!(matches!(
        framer.decode(&mut buf),
        Err(FrameError::BadLength {
            kind: FrameKind::Message,
            len: 12,
            min: 16,
            ..
        })
    ));
    assert_eq!(framer.stats().rejected.bad_length, 2);
}
