//! The framer on a fixed stream of gpsd lines: split at every byte, garbage between lines,
//! control bytes, an over-long line, CR LF or LF, truncated at the end.

use bytes::BytesMut;
use onesite_gpsd::{FrameError, GpsdFramer, MAX_LINE_LEN};
use proptest::prelude::*;

const LINES: [&str; 4] = [
    r#"{"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14}"#,
    r#"{"class":"DEVICES","devices":[{"class":"DEVICE","path":"/dev/pts/3"}]}"#,
    r#"{"class":"TPV","mode":3,"time":"2005-06-08T10:34:48.283Z","lat":46.5,"lon":7.5}"#,
    r#"{"class":"PPS","real_sec":1,"real_nsec":0,"clock_sec":1,"clock_nsec":92385}"#,
];

/// Feeds `stream` in pieces cut at `cuts`, then ends it; returns lines and errors.
fn run(stream: &[u8], cuts: &[usize]) -> (Vec<String>, Vec<FrameError>, GpsdFramer) {
    let mut f = GpsdFramer::new();
    let mut buf = BytesMut::new();
    let (mut lines, mut errors) = (Vec::new(), Vec::new());
    let mut from = 0;
    let mut drain = |f: &mut GpsdFramer, buf: &mut BytesMut, eof: bool| loop {
        let r = if eof {
            f.decode_eof(buf)
        } else {
            f.decode(buf)
        };
        match r {
            Ok(Some(l)) => lines.push(l.as_str().unwrap().to_owned()),
            Ok(None) => break,
            Err(e) => errors.push(e),
        }
    };
    for &cut in cuts.iter().chain(std::iter::once(&stream.len())) {
        buf.extend_from_slice(&stream[from..cut]);
        from = cut;
        drain(&mut f, &mut buf, false);
    }
    drain(&mut f, &mut buf, true);
    (lines, errors, f)
}

fn joined(term: &str) -> Vec<u8> {
    LINES
        .iter()
        .flat_map(|l| format!("{l}{term}").into_bytes())
        .collect()
}

#[test]
fn every_split_point_gives_the_same_lines() {
    for term in ["\r\n", "\n"] {
        let stream = joined(term);
        for cut in 0..=stream.len() {
            let (lines, errors, f) = run(&stream, &[cut]);
            assert_eq!(lines, LINES, "cut at {cut} ({term:?})");
            assert!(errors.is_empty(), "cut at {cut}: {errors:?}");
            assert_eq!(f.stats().garbage_bytes, 0);
        }
    }
}

#[test]
fn byte_by_byte_is_the_same_as_at_once() {
    let stream = joined("\r\n");
    let cuts: Vec<usize> = (1..stream.len()).collect();
    assert_eq!(run(&stream, &cuts).0, LINES);
}

#[test]
fn garbage_between_lines_is_counted_and_skipped() {
    let mut stream = Vec::new();
    for (i, l) in LINES.iter().enumerate() {
        stream.extend_from_slice(&b"\x00\xffjunk"[..i % 3 + 3]);
        stream.extend_from_slice(l.as_bytes());
        stream.extend_from_slice(b"\r\n");
    }
    let (lines, errors, f) = run(&stream, &[7, 100]);
    assert_eq!(lines, LINES);
    assert!(errors.is_empty());
    assert_eq!(f.stats().garbage_bytes, 3 + 4 + 5 + 3);
}

#[test]
fn a_control_byte_costs_its_line_only() {
    let bad = LINES[2].replacen("TPV", "T\u{1}V", 1);
    let stream = format!("{}\n{bad}\n{}\n", LINES[0], LINES[3]);
    let (lines, errors, f) = run(stream.as_bytes(), &[]);
    assert_eq!(lines, [LINES[0], LINES[3]]);
    assert!(
        matches!(
            errors[..],
            [FrameError::InvalidByte {
                byte: 1,
                offset: 11,
                ..
            }]
        ),
        "{errors:?}"
    );
    assert_eq!(f.stats().invalid_byte, 1);
}

#[test]
fn an_overlong_line_is_dropped_with_its_tail_and_the_next_line_survives() {
    // A long line full of nested objects: its `{` are no resynchronisation points.
    let long = format!(
        "{{\"class\":\"SKY\",\"x\":[{}]}}",
        "{\"a\":1},".repeat(MAX_LINE_LEN / 8 + 10)
    );
    for cut_step in [1usize, 4096, usize::MAX] {
        let stream = format!("{}\n{long}\n{}\n", LINES[0], LINES[1]);
        let cuts: Vec<usize> = if cut_step == usize::MAX {
            Vec::new()
        } else {
            (cut_step..stream.len()).step_by(cut_step).collect()
        };
        let (lines, errors, f) = run(stream.as_bytes(), &cuts);
        assert_eq!(lines, [LINES[0], LINES[1]], "step {cut_step}");
        assert_eq!(
            errors,
            [FrameError::LineTooLong {
                max: MAX_LINE_LEN,
                dropped: MAX_LINE_LEN + 1
            }]
        );
        assert_eq!(f.stats().rejected_bytes, long.len() as u64 + 1);
        assert_eq!(f.stats().garbage_bytes, 0);
    }
}

#[test]
fn a_line_of_exactly_the_cap_passes_with_either_terminator() {
    let body = format!(
        "{{\"class\":\"X\",\"p\":\"{}\"}}",
        "a".repeat(MAX_LINE_LEN - 20)
    );
    assert_eq!(body.len(), MAX_LINE_LEN);
    for term in ["\n", "\r\n"] {
        let stream = format!("{body}{term}");
        for cut in [MAX_LINE_LEN, MAX_LINE_LEN + 1] {
            let (lines, errors, _) = run(stream.as_bytes(), &[cut.min(stream.len())]);
            assert_eq!(lines.len(), 1, "{term:?} cut {cut}: {errors:?}");
        }
    }
}

#[test]
fn a_line_cut_by_the_end_of_the_stream_is_reported() {
    let stream = format!("{}\n{}", LINES[0], &LINES[1][..20]);
    let (lines, errors, f) = run(stream.as_bytes(), &[]);
    assert_eq!(lines, [LINES[0]]);
    assert_eq!(errors, [FrameError::TruncatedAtEof { len: 20 }]);
    assert_eq!(f.stats().rejected_lines(), 1);
}

/// Feeds `stream` in pieces of the given lengths (cycled), then ends it; every line's bytes,
/// and the framer.
fn feed_all(stream: &[u8], pieces: &[usize]) -> (u64, GpsdFramer, usize) {
    let mut f = GpsdFramer::new();
    let mut buf = BytesMut::new();
    let mut line_bytes = 0u64;
    let mut at = 0;
    let mut k = 0;
    let mut eof = false;
    loop {
        if at < stream.len() {
            let n = pieces[k % pieces.len()].clamp(1, stream.len() - at);
            k += 1;
            buf.extend_from_slice(&stream[at..at + n]);
            at += n;
        } else {
            eof = true;
        }
        loop {
            let r = if eof {
                f.decode_eof(&mut buf)
            } else {
                f.decode(&mut buf)
            };
            match r {
                Ok(Some(l)) => line_bytes += l.as_bytes().len() as u64,
                Ok(None) => break,
                Err(_) => {}
            }
        }
        if eof {
            return (line_bytes, f, buf.len());
        }
    }
}

proptest! {
    /// Byte conservation (what the daemon's link balance rests on): every byte fed is in a
    /// delivered line (with its terminator), or counted as discarded; nothing stays behind at
    /// the end of the stream.
    #[test]
    fn every_byte_is_in_a_line_or_counted_as_discarded(
        parts in prop::collection::vec(
            prop_oneof![
                prop::sample::select(LINES.to_vec()).prop_map(|l| format!("{l}\r\n").into_bytes()),
                prop::sample::select(LINES.to_vec()).prop_map(|l| format!("{l}\n").into_bytes()),
                prop::collection::vec(prop::num::u8::ANY, 0..40),
                prop::collection::vec(prop::sample::select(b"{}\r\n \t\x01a\"".to_vec()), 0..40),
                (0usize..3).prop_map(|k| vec![b'x'; MAX_LINE_LEN - 1 + k]),
            ],
            0..12,
        ),
        pieces in prop::collection::vec(1usize..5000, 1..6),
    ) {
        let stream: Vec<u8> = parts.concat();
        let (line_bytes, f, left) = feed_all(&stream, &pieces);
        let s = f.stats();
        prop_assert_eq!(left, 0);
        prop_assert_eq!(s.consumed_bytes(), stream.len() as u64, "{:?}", s);
        // Delivered lines lose only their terminators (LF, or CR LF).
        prop_assert!(s.line_bytes >= line_bytes + s.lines);
        prop_assert!(s.line_bytes <= line_bytes + 2 * s.lines);
    }
}
