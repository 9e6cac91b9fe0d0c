//! A whole frame: finding one in bytes (shared by the stream framer and the datagram
//! decoder), validating its length, terminator and checksum, and decoding its body.

use bytes::Bytes;

use crate::error::FrameError;
use crate::groups::{Group, GROUP_HEADER_LEN};
use crate::ids::{FrameKind, GroupId, MessageId};
use crate::messages::{Message, MESSAGE_HEADER_LEN};
use crate::time_tag::TimeDistance;
use crate::wire::{word_sum, Reader};

/// Default cap on the declared total frame length, bytes. The largest documented frame is a
/// Group 3 with 60 channel records (1,284 bytes); display-port datagrams hold at most about
/// 1,456 bytes. A larger declared length is refused at once, before any buffering, so a
/// false start token in garbage never makes the framer wait for up to 64 KiB.
pub const MAX_FRAME_LEN: usize = 4096;

/// Smallest valid group frame: header 34 + trailer 4, padded to 40 bytes.
pub const MIN_GROUP_LEN: usize = 40;
/// Smallest valid message frame: header 10 + trailer 4, padded to 16 bytes.
pub const MIN_MESSAGE_LEN: usize = 16;
/// The frame terminator.
pub const TERMINATOR: [u8; 2] = *b"$#";

/// A decoded frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Frame {
    /// A `$GRP` group.
    Group(GroupFrame),
    /// A `$MSG` message.
    Message(MessageFrame),
}

/// A `$GRP` frame: its time/distance tags and its body.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupFrame {
    /// Time 1, Time 2 and the distance tag.
    pub time: TimeDistance,
    /// The group body.
    pub group: Group,
}

/// A `$MSG` frame: its transaction number and its body.
#[derive(Clone, Debug, PartialEq)]
pub struct MessageFrame {
    /// Transaction number: any value from a client, copied into the acknowledge; 65533–65535
    /// on messages the POS outputs (configuration echoes).
    pub transaction: u16,
    /// The message body.
    pub message: Message,
}

impl Frame {
    /// Group or message.
    pub fn kind(&self) -> FrameKind {
        match self {
            Frame::Group(_) => FrameKind::Group,
            Frame::Message(_) => FrameKind::Message,
        }
    }

    /// The raw 16-bit ID (group or message, see [`Frame::kind`]).
    pub fn raw_id(&self) -> u16 {
        match self {
            Frame::Group(g) => g.group.id().0,
            Frame::Message(m) => m.message.id().0,
        }
    }

    /// True when the body has no decoder here (`Group::Unknown` / `Message::Unknown`).
    pub fn is_unknown(&self) -> bool {
        match self {
            Frame::Group(g) => g.group.is_unknown(),
            Frame::Message(m) => m.message.is_unknown(),
        }
    }
}

/// Decodes exactly one whole frame (start token through `$#`), checking everything the
/// framer checks.
pub fn decode_frame(bytes: &[u8]) -> Result<Frame, FrameError> {
    match scan(bytes, usize::from(u16::MAX) + 8) {
        Scan::Frame(len) if len == bytes.len() => parse_valid(Bytes::copy_from_slice(bytes)),
        Scan::Frame(len) => Err(FrameError::TrailingBytes {
            extra: bytes.len() - len,
        }),
        Scan::Reject { error, .. } => Err(error),
        Scan::Garbage(_) => Err(FrameError::NoStartToken),
        Scan::NeedMore { .. } => Err(truncated(bytes)),
    }
}

/// One step of the frame search over the front of a buffer.
#[derive(Debug)]
pub(crate) enum Scan {
    /// The first `n` bytes cannot start a frame: drop them.
    Garbage(usize),
    /// The buffer starts with a (partial) start token whose frame is incomplete; `len` is
    /// the declared total length when known.
    NeedMore { len: Option<usize> },
    /// The candidate at offset 0 failed: drop `skip` bytes (the start token) and report.
    Reject { error: FrameError, skip: usize },
    /// A valid frame (length, terminator, checksum) of `len` bytes sits at offset 0.
    Frame(usize),
}

const TOKENS: [(FrameKind, &[u8; 4]); 2] =
    [(FrameKind::Group, b"$GRP"), (FrameKind::Message, b"$MSG")];

/// Offset of the first full start token, or of a partial one at the very end.
fn find_start(buf: &[u8]) -> usize {
    let mut from = 0;
    while let Some(i) = buf[from..].iter().position(|&b| b == b'$') {
        let at = from + i;
        let rest = &buf[at..];
        let hit = TOKENS.iter().any(|(_, t)| {
            if rest.len() >= 4 {
                rest[..4] == t[..]
            } else {
                t.starts_with(rest)
            }
        });
        if hit {
            return at;
        }
        from = at + 1;
    }
    buf.len()
}

pub(crate) fn scan(buf: &[u8], max_len: usize) -> Scan {
    let start = find_start(buf);
    if start > 0 {
        return Scan::Garbage(start);
    }
    if buf.len() < 8 {
        return Scan::NeedMore { len: None };
    }
    let kind = if buf[1] == b'G' {
        FrameKind::Group
    } else {
        FrameKind::Message
    };
    let id = u16::from_le_bytes([buf[4], buf[5]]);
    let len = usize::from(u16::from_le_bytes([buf[6], buf[7]])) + 8;
    let min = match kind {
        FrameKind::Group => MIN_GROUP_LEN,
        FrameKind::Message => MIN_MESSAGE_LEN,
    };
    let reject = |error| Scan::Reject { error, skip: 4 };
    if len > max_len {
        return reject(FrameError::LengthTooLarge {
            kind,
            id,
            len,
            max: max_len,
        });
    }
    if len < min || len % 4 != 0 {
        return reject(FrameError::BadLength { kind, id, len, min });
    }
    if buf.len() < len {
        return Scan::NeedMore { len: Some(len) };
    }
    let frame = &buf[..len];
    let found = [frame[len - 2], frame[len - 1]];
    if found != TERMINATOR {
        return reject(FrameError::BadTerminator { kind, id, found });
    }
    let sum = word_sum(frame);
    if sum != 0 {
        let actual = u16::from_le_bytes([frame[len - 4], frame[len - 3]]);
        let expected = actual.wrapping_sub(sum);
        return reject(FrameError::BadChecksum {
            kind,
            id,
            expected,
            actual,
        });
    }
    Scan::Frame(len)
}

/// The error for an input that ends inside a frame starting at offset 0.
pub(crate) fn truncated(buf: &[u8]) -> FrameError {
    let kind = if buf.get(1) == Some(&b'M') {
        FrameKind::Message
    } else {
        FrameKind::Group
    };
    let id = match buf {
        [_, _, _, _, a, b, ..] => u16::from_le_bytes([*a, *b]),
        _ => 0,
    };
    let len = match buf {
        [_, _, _, _, _, _, a, b, ..] => usize::from(u16::from_le_bytes([*a, *b])) + 8,
        _ => 0,
    };
    FrameError::Truncated {
        kind,
        id,
        len,
        available: buf.len(),
    }
}

/// Decodes a frame whose length, terminator and checksum [`scan`] has accepted.
pub(crate) fn parse_valid(frame: Bytes) -> Result<Frame, FrameError> {
    let len = frame.len();
    let id = u16::from_le_bytes([frame[4], frame[5]]);
    if frame[1] == b'G' {
        let mut r = Reader::new(&frame[8..GROUP_HEADER_LEN]);
        let malformed = |source| FrameError::Malformed {
            kind: FrameKind::Group,
            id,
            source,
        };
        let time = TimeDistance::read(&mut r).map_err(malformed)?;
        let group = Group::decode_body(GroupId(id), frame.slice(GROUP_HEADER_LEN..len - 4))
            .map_err(malformed)?;
        Ok(Frame::Group(GroupFrame { time, group }))
    } else {
        let transaction = u16::from_le_bytes([frame[8], frame[9]]);
        let message = Message::decode_body(MessageId(id), frame.slice(MESSAGE_HEADER_LEN..len - 4))
            .map_err(|source| FrameError::Malformed {
                kind: FrameKind::Message,
                id,
                source,
            })?;
        Ok(Frame::Message(MessageFrame {
            transaction,
            message,
        }))
    }
}
