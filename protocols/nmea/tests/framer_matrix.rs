//! The framer test matrix, written once: every case is fed whole, byte by byte, and split
//! in two at every offset, and must give the same lines, errors and counters each time.

mod common;

use bytes::BytesMut;
use onesite_nmea::{FrameError, FramerStats, NmeaFramer, MAX_LINE_LEN};
use rstest::rstest;

#[derive(Debug, Clone, PartialEq, Eq)]
enum Out {
    Line(String),
    Err(FrameError),
}

/// Feeds `chunks` in order (decoding everything available after each), then ends the
/// stream. Also checks the buffering bound: after `Ok(None)` the framer holds at most one
/// capped line.
fn run(chunks: &[&[u8]]) -> (Vec<Out>, FramerStats) {
    let mut framer = NmeaFramer::new();
    let mut buf = BytesMut::new();
    let mut out = Vec::new();
    for chunk in chunks {
        buf.extend_from_slice(chunk);
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(line)) => out.push(Out::Line(line.as_str().to_owned())),
                Ok(None) => break,
                Err(e) => out.push(Out::Err(e)),
            }
        }
        assert!(buf.len() <= MAX_LINE_LEN, "framer kept {} bytes", buf.len());
    }
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(Some(line)) => out.push(Out::Line(line.as_str().to_owned())),
            Ok(None) => break,
            Err(e) => out.push(Out::Err(e)),
        }
    }
    assert!(buf.is_empty());
    (out, framer.stats())
}

/// The matrix: whole stream, byte by byte, and every two-way split give `expected`.
fn check_matrix(stream: &[u8], expected: &[Out], check_stats: impl Fn(&FramerStats)) {
    let (whole, stats) = run(&[stream]);
    assert_eq!(whole, expected, "whole stream");
    check_stats(&stats);

    let bytes: Vec<&[u8]> = stream.chunks(1).collect();
    let (by_byte, by_byte_stats) = run(&bytes);
    assert_eq!(by_byte, expected, "byte by byte");
    assert_eq!(by_byte_stats, stats, "byte by byte stats");

    for at in 0..=stream.len() {
        let (a, b) = stream.split_at(at);
        let (split, split_stats) = run(&[a, b]);
        assert_eq!(split, expected, "split at {at}");
        assert_eq!(split_stats, stats, "split at {at} stats");
    }
}

const ZDA: &str = "$GPZDA,082710.00,16,09,2002,00,00*64";
const GGA: &str = "$GPGGA,092725.00,4717.11399,N,00833.91590,E,1,08,1.01,499.6,M,48.0,M,,*5B";

fn line(s: &str) -> Out {
    Out::Line(s.to_owned())
}

fn cat(parts: &[&str]) -> Vec<u8> {
    parts.concat().into_bytes()
}

#[rstest]
#[case::empty(vec![], vec![], FramerStats::default())]
#[case::one_line_crlf(cat(&[ZDA, "\r\n"]), vec![line(ZDA)], FramerStats { lines: 1, ..Default::default() })]
#[case::two_lines_lf_only(
    cat(&[ZDA, "\n", GGA, "\n"]),
    vec![line(ZDA), line(GGA)],
    FramerStats { lines: 2, ..Default::default() }
)]
#[case::mixed_endings_and_blank_lines(
    cat(&["\r\n\r\n", ZDA, "\r\n\n", GGA, "\r"]),
    vec![line(ZDA), line(GGA)],
    FramerStats { lines: 2, ..Default::default() }
)]
#[case::leading_garbage_and_repeated_start(
    [&b"\x00\xffjunk 12"[..], b"$$!", ZDA.as_bytes(), b"\r\n"].concat(),
    vec![
        Out::Err(FrameError::Interrupted { len: 1 }),
        Out::Err(FrameError::Interrupted { len: 1 }),
        Out::Err(FrameError::Interrupted { len: 1 }),
        line(ZDA),
    ],
    FramerStats { lines: 1, garbage_bytes: 9, rejected_bytes: 3, interrupted: 3, ..Default::default() }
)]
#[case::bad_checksum_then_good(
    cat(&["$GPZDA,082710.00,16,09,2002,00,00*65\r\n", ZDA, "\r\n"]),
    vec![
        Out::Err(FrameError::BadChecksum { computed: 0x64, found: 0x65, len: ZDA.len() }),
        line(ZDA),
    ],
    FramerStats { lines: 1, rejected_bytes: ZDA.len() as u64, bad_checksum: 1, ..Default::default() }
)]
#[case::missing_checksum_then_good(
    cat(&["$GPZDA,082710.00,16,09,2002,00,00\r\n", ZDA, "\r\n"]),
    vec![Out::Err(FrameError::MissingChecksum { len: ZDA.len() - 3 }), line(ZDA)],
    FramerStats { lines: 1, rejected_bytes: ZDA.len() as u64 - 3, missing_checksum: 1, ..Default::default() }
)]
#[case::oversized_line_then_good(
    cat(&["$GPTXT,", &"A".repeat(200), "*00\r\n", ZDA, "\r\n"]),
    vec![
        Out::Err(FrameError::LineTooLong { max: MAX_LINE_LEN, dropped: MAX_LINE_LEN + 1 }),
        line(ZDA),
    ],
    FramerStats {
        lines: 1,
        garbage_bytes: (7 + 200 + 3 - (MAX_LINE_LEN + 1)) as u64,
        rejected_bytes: (MAX_LINE_LEN + 1) as u64,
        too_long: 1,
        ..Default::default()
    }
)]
#[case::line_interrupted_by_next(
    cat(&["$GPGGA,0927", ZDA, "\r\n"]),
    vec![Out::Err(FrameError::Interrupted { len: 11 }), line(ZDA)],
    FramerStats { lines: 1, rejected_bytes: 11, interrupted: 1, ..Default::default() }
)]
#[case::control_byte_inside_line(
    [&b"$GPZDA,08\x07"[..], ZDA.as_bytes(), b"\r\n"].concat(),
    vec![Out::Err(FrameError::InvalidByte { byte: 0x07, offset: 9, dropped: 10 }), line(ZDA)],
    FramerStats { lines: 1, rejected_bytes: 10, invalid_byte: 1, ..Default::default() }
)]
#[case::non_ascii_byte_inside_line(
    [&b"$GPZDA,08\xc3\xa9"[..], ZDA.as_bytes(), b"\r\n"].concat(),
    vec![Out::Err(FrameError::InvalidByte { byte: 0xc3, offset: 9, dropped: 10 }), line(ZDA)],
    FramerStats { lines: 1, rejected_bytes: 10, invalid_byte: 1, garbage_bytes: 1, ..Default::default() }
)]
#[case::truncated_at_eof(
    cat(&[ZDA, "\r\n", "$GPGGA,0927"]),
    vec![line(ZDA), Out::Err(FrameError::TruncatedAtEof { len: 11 })],
    FramerStats { lines: 1, rejected_bytes: 11, truncated_at_eof: 1, ..Default::default() }
)]
#[case::garbage_at_eof(
    cat(&[ZDA, "\r\n", "noise"]),
    vec![line(ZDA)],
    FramerStats { lines: 1, garbage_bytes: 5, ..Default::default() }
)]
fn framer_matrix(#[case] stream: Vec<u8>, #[case] expected: Vec<Out>, #[case] stats: FramerStats) {
    check_matrix(&stream, &expected, |s| assert_eq!(*s, stats));
}

/// A line of exactly `len` characters (start through checksum) with a valid checksum.
fn line_of_len(len: usize) -> String {
    let body = format!("PXYZ,{}", "9".repeat(len - 1 - 5 - 3));
    common::line(&body).trim_end().to_owned()
}

#[test]
fn cap_is_inclusive() {
    let at_cap = line_of_len(MAX_LINE_LEN);
    assert_eq!(at_cap.len(), MAX_LINE_LEN);
    let stream = format!("{at_cap}\r\n");
    check_matrix(stream.as_bytes(), &[line(&at_cap)], |s| {
        assert_eq!(s.lines, 1)
    });

    let over = line_of_len(MAX_LINE_LEN + 1);
    let stream = format!("{over}\r\n{ZDA}\r\n");
    let expected = [
        Out::Err(FrameError::LineTooLong {
            max: MAX_LINE_LEN,
            dropped: MAX_LINE_LEN + 1,
        }),
        line(ZDA),
    ];
    check_matrix(stream.as_bytes(), &expected, |s| assert_eq!(s.too_long, 1));
}

#[test]
fn encapsulated_sentence_with_bang_is_framed() {
    let ais = common::line("!AIVDM,1,1,,A,13aEOK?P00PD2wVMdLDRhgvL289?,0");
    let expected = [line(ais.trim_end()), line(ZDA)];
    let stream = format!("{ais}{ZDA}\r\n");
    check_matrix(stream.as_bytes(), &expected, |s| assert_eq!(s.lines, 2));
}

#[test]
fn lowercase_checksum_digits_are_accepted() {
    let l = "$GPGGA,092725.00,4717.11399,N,00833.91590,E,1,08,1.01,499.6,M,48.0,M,,*5b";
    let stream = format!("{l}\r\n");
    check_matrix(stream.as_bytes(), &[line(l)], |s| assert_eq!(s.lines, 1));
}
