//! Typed errors: [`FrameError`] for the framing layer, [`DecodeError`] for the field layer,
//! [`EncodeError`] for the encoder.

use crate::ids::FrameKind;

/// Why a candidate frame was rejected by the framer. The framer has already resynchronised
/// when it returns one of these: call `decode` again to continue with the following bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The declared length (byte count + 8) exceeds the framer's cap; refused before buffering.
    #[error("{kind} {id}: declared length {len} bytes exceeds the maximum {max}")]
    LengthTooLarge {
        /// Frame kind from the start token.
        kind: FrameKind,
        /// Group or message ID field.
        id: u16,
        /// Declared total length in bytes (byte count + 8).
        len: usize,
        /// The cap in force.
        max: usize,
    },
    /// The declared length is shorter than the smallest frame or not a multiple of 4.
    #[error("{kind} {id}: declared length {len} bytes is invalid (minimum {min}, multiple of 4)")]
    BadLength {
        /// Frame kind from the start token.
        kind: FrameKind,
        /// Group or message ID field.
        id: u16,
        /// Declared total length in bytes.
        len: usize,
        /// Smallest valid total length of this kind.
        min: usize,
    },
    /// The last two bytes of the frame are not `$#`.
    #[error("{kind} {id}: terminator is {found:02x?}, expected \"$#\"")]
    BadTerminator {
        /// Frame kind from the start token.
        kind: FrameKind,
        /// Group or message ID field.
        id: u16,
        /// The two bytes found where `$#` belongs.
        found: [u8; 2],
    },
    /// The 16-bit word sum of the frame is not zero.
    #[error("{kind} {id}: checksum word is {actual:#06x}, expected {expected:#06x}")]
    BadChecksum {
        /// Frame kind from the start token.
        kind: FrameKind,
        /// Group or message ID field.
        id: u16,
        /// The checksum word that would make the frame sum to zero.
        expected: u16,
        /// The checksum word found in the frame.
        actual: u16,
    },
    /// The frame is intact (checksum and terminator good) but its body does not match the
    /// layout of its ID.
    #[error("{kind} {id}: {source}")]
    Malformed {
        /// Frame kind.
        kind: FrameKind,
        /// Group or message ID.
        id: u16,
        /// What did not fit.
        source: DecodeError,
    },
    /// The input ended inside a frame (end of stream or of datagram).
    #[error("{kind} {id}: input ended after {available} of {len} bytes")]
    Truncated {
        /// Frame kind from the start token.
        kind: FrameKind,
        /// Group or message ID field (0 when the input ended before it).
        id: u16,
        /// Declared total length (0 when the input ended before the byte count).
        len: usize,
        /// Bytes present.
        available: usize,
    },
    /// [`decode_frame`](crate::decode_frame) was given bytes that do not start with a token.
    #[error("no $GRP or $MSG start token at offset 0")]
    NoStartToken,
    /// [`decode_frame`](crate::decode_frame) was given more bytes than the declared length.
    #[error("{extra} bytes follow the frame")]
    TrailingBytes {
        /// Number of bytes after the frame.
        extra: usize,
    },
}

/// A field-level failure inside an intact frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The body length (data + pad, between the header and the checksum) does not match the
    /// layout.
    #[error("body is {found} bytes, expected {expected}")]
    BadLength {
        /// Expected body length in bytes (data + pad).
        expected: usize,
        /// Body length found.
        found: usize,
    },
    /// A field runs past the end of the body.
    #[error("field `{field}` at body offset {offset} runs past the end of the body")]
    Truncated {
        /// Field name.
        field: &'static str,
        /// Offset of the field within the body.
        offset: usize,
    },
    /// A field holds a value the layout cannot accept.
    #[error("field `{field}` has invalid value {value}")]
    InvalidField {
        /// Field name.
        field: &'static str,
        /// The value found.
        value: u64,
    },
}

/// Why a frame could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// The frame would be longer than the 16-bit byte count can describe.
    #[error("{kind} {id}: encoded length {len} bytes exceeds {max}")]
    TooLong {
        /// Frame kind.
        kind: FrameKind,
        /// Group or message ID.
        id: u16,
        /// Total length the frame would have.
        len: usize,
        /// Largest encodable total length (65535 + 8).
        max: usize,
    },
    /// A count field cannot hold the number of records (e.g. more than 65535 group IDs).
    #[error("field `{field}` cannot hold {value}")]
    CountTooLarge {
        /// Field name.
        field: &'static str,
        /// Count requested.
        value: usize,
    },
}
