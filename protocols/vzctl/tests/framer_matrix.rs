//! The framer test matrix, written once as a generic helper and run for both ends of the
//! control port (server: request lines; client: replies ending with a prompt).

use bytes::BytesMut;
use onesite_vzctl::{
    ClientCodec, LineError, Reply, ReplyError, Request, RequestError, ServerCodec, MAX_LINE_LEN,
};
use rstest::rstest;

/// One end of the connection seen as a framer of items `T`.
trait Side {
    type Item: std::fmt::Debug + PartialEq;
    type Error: std::fmt::Debug;
    fn new() -> Self;
    fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Self::Item>, Self::Error>;
    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Self::Item>, Self::Error>;
    /// Two items and their bytes.
    fn two() -> (Vec<Self::Item>, Vec<u8>);
    /// Classifies an error as a line-length rejection.
    fn is_too_long(e: &Self::Error) -> bool;
    /// Items that survive a bad line just before `two()`: the client cannot tell a bad line
    /// between replies from one inside the next reply, so that reply is spoiled (and the error
    /// reported in its place, which keeps replies paired with requests).
    fn after_bad_line() -> Vec<Self::Item> {
        Self::two().0
    }
}

impl Side for ServerCodec {
    type Item = Request;
    type Error = RequestError;
    fn new() -> Self {
        ServerCodec::new()
    }
    fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Request>, RequestError> {
        self.decode_request(buf)
    }
    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Request>, RequestError> {
        if let Some(r) = self.decode_request(buf)? {
            return Ok(Some(r));
        }
        if buf.is_empty() {
            Ok(None)
        } else {
            let len = buf.len();
            buf.clear();
            Err(RequestError::Line(LineError::Truncated { len }))
        }
    }
    fn two() -> (Vec<Request>, Vec<u8>) {
        (
            vec![Request::MeasBusy { wait: true }, Request::MeasStart],
            b"MEAS_BUSY(1)\r\nMEAS_START()\r\n".to_vec(),
        )
    }
    fn is_too_long(e: &RequestError) -> bool {
        matches!(e, RequestError::Line(LineError::TooLong { .. }))
    }
}

impl Side for ClientCodec {
    type Item = Reply;
    type Error = ReplyError;
    fn new() -> Self {
        ClientCodec::new()
    }
    fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Reply>, ReplyError> {
        self.decode_reply(buf)
    }
    fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Reply>, ReplyError> {
        self.decode_reply_eof(buf)
    }
    fn two() -> (Vec<Reply>, Vec<u8>) {
        let mut with_remark = Reply::ok(Some("\"VZ-400 S1\"".into()));
        with_remark.remarks.push("hello".into());
        (
            vec![with_remark, Reply::ok(None)],
            b"\"VZ-400 S1\"\r\n#hello\r\n<OK>\r\n<OK>\r\n".to_vec(),
        )
    }
    fn is_too_long(e: &ReplyError) -> bool {
        matches!(e, ReplyError::Line(LineError::TooLong { .. }))
    }
    fn after_bad_line() -> Vec<Reply> {
        Self::two().0[1..].to_vec()
    }
}

/// Feeds `chunks` one after the other, draining after each; then signals end of stream.
fn run<S: Side>(chunks: &[&[u8]]) -> (Vec<S::Item>, Vec<S::Error>) {
    let mut side = S::new();
    let mut buf = BytesMut::new();
    let (mut items, mut errors) = (Vec::new(), Vec::new());
    let mut drain = |side: &mut S, buf: &mut BytesMut, eof: bool| {
        for _ in 0..10_000 {
            let r = if eof {
                side.decode_eof(buf)
            } else {
                side.decode(buf)
            };
            match r {
                Ok(Some(item)) => items.push(item),
                Ok(None) => return,
                Err(e) => errors.push(e),
            }
        }
        panic!("decoder did not settle");
    };
    for chunk in chunks {
        buf.extend_from_slice(chunk);
        drain(&mut side, &mut buf, false);
    }
    drain(&mut side, &mut buf, true);
    (items, errors)
}

#[derive(Debug, Clone, Copy)]
enum Case {
    Empty,
    ByteByByte,
    Whole,
    TwoInOneRead,
    SplitEverywhere,
    LeadingGarbage,
    BadThenGood,
    Oversized,
    TruncatedAtEof,
}

fn check<S: Side>(case: Case) {
    let (expected, bytes) = S::two();
    match case {
        Case::Empty => {
            let (items, errors) = run::<S>(&[]);
            assert!(items.is_empty() && errors.is_empty());
            let (items, errors) = run::<S>(&[b""]);
            assert!(items.is_empty() && errors.is_empty());
        }
        Case::ByteByByte => {
            let chunks: Vec<&[u8]> = bytes.chunks(1).collect();
            let (items, errors) = run::<S>(&chunks);
            assert_eq!(items, expected);
            assert!(errors.is_empty(), "{errors:?}");
        }
        Case::Whole | Case::TwoInOneRead => {
            let (items, errors) = run::<S>(&[&bytes]);
            assert_eq!(items, expected);
            assert!(errors.is_empty(), "{errors:?}");
        }
        Case::SplitEverywhere => {
            for cut in 0..=bytes.len() {
                let (items, errors) = run::<S>(&[&bytes[..cut], &bytes[cut..]]);
                assert_eq!(items, expected, "cut at {cut}");
                assert!(errors.is_empty(), "cut at {cut}: {errors:?}");
            }
        }
        Case::LeadingGarbage => {
            // A binary blob ending in LF, then repeated terminators, then the good lines.
            let mut input = vec![0x00, 0xff, 0x80, b'\n', b'\r', b'\n', b'\n', b'\r', b'\n'];
            input.extend_from_slice(&bytes);
            let (items, errors) = run::<S>(&[&input]);
            assert_eq!(items, S::after_bad_line());
            assert_eq!(errors.len(), 1, "{errors:?}");
        }
        Case::BadThenGood => {
            // A line with a control byte (the text protocol's "bad checksum"), then good bytes.
            let mut input = b"MEAS\x07START()\r\n".to_vec();
            input.extend_from_slice(&bytes);
            let (items, errors) = run::<S>(&[&input]);
            assert_eq!(items, S::after_bad_line());
            assert_eq!(errors.len(), 1, "{errors:?}");
        }
        Case::Oversized => {
            // An overlong line without terminator in several reads, then the good bytes.
            let long = vec![b'A'; MAX_LINE_LEN * 3];
            let mut tail = b"AAA\r\n".to_vec();
            tail.extend_from_slice(&bytes);
            let (items, errors) = run::<S>(&[&long[..MAX_LINE_LEN], &long[MAX_LINE_LEN..], &tail]);
            assert_eq!(items, S::after_bad_line());
            assert_eq!(errors.len(), 1, "{errors:?}");
            assert!(S::is_too_long(&errors[0]), "{errors:?}");
            // Overlong but terminated within one read: same outcome.
            let mut one = vec![b'B'; MAX_LINE_LEN + 1];
            one.extend_from_slice(b"\r\n");
            one.extend_from_slice(&bytes);
            let (items, errors) = run::<S>(&[&one]);
            assert_eq!(items, S::after_bad_line());
            assert_eq!(errors.len(), 1);
            assert!(S::is_too_long(&errors[0]));
        }
        Case::TruncatedAtEof => {
            let cut = bytes.len() - 3;
            let (items, errors) = run::<S>(&[&bytes[..cut]]);
            assert_eq!(items, expected[..1]);
            assert_eq!(errors.len(), 1, "{errors:?}");
        }
    }
}

#[rstest]
fn server_matrix(
    #[values(
        Case::Empty,
        Case::ByteByByte,
        Case::Whole,
        Case::TwoInOneRead,
        Case::SplitEverywhere,
        Case::LeadingGarbage,
        Case::BadThenGood,
        Case::Oversized,
        Case::TruncatedAtEof
    )]
    case: Case,
) {
    check::<ServerCodec>(case);
}

#[rstest]
fn client_matrix(
    #[values(
        Case::Empty,
        Case::ByteByByte,
        Case::Whole,
        Case::TwoInOneRead,
        Case::SplitEverywhere,
        Case::LeadingGarbage,
        Case::BadThenGood,
        Case::Oversized,
        Case::TruncatedAtEof
    )]
    case: Case,
) {
    check::<ClientCodec>(case);
}

#[test]
fn line_stats_count_discards() {
    let mut codec = ServerCodec::new();
    let mut buf = BytesMut::from(&b"\xff\r\n\r\nMEAS_STOP()\r\n"[..]);
    assert!(codec.decode_request(&mut buf).is_err());
    assert_eq!(codec.decode_request(&mut buf), Ok(Some(Request::MeasStop)));
    let stats = codec.line_stats();
    assert_eq!(stats.lines, 1);
    assert_eq!(stats.bad_byte, 1);
    assert_eq!(stats.discarded_bytes, 5);
}
