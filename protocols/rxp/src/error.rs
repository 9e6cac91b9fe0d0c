//! Typed errors of the framer and of the packet decoders.

use crate::id::PacketId;

/// A packet (or a run of bytes) the framer rejected. Never fatal: the framer has already moved
/// past the bad bytes when it returns this, so the caller logs it and calls `decode` again.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// An escape word `0xFFFFFF00` was not followed by a word <= 0xFF (the complement of a
    /// marker-like word), or was the last word of a packet. The packet is dropped.
    #[error(
        "bad escape in packet {} at stream offset {offset}: {}",
        packet_name(id),
        next_word(next)
    )]
    BadEscape {
        /// Packet whose payload held the bad escape (`None`: a short id no table defines).
        id: Option<PacketId>,
        /// Stream byte offset of the escape word.
        offset: u64,
        /// The word after the escape (`None` when the packet ended there).
        next: Option<u32>,
    },
    /// The un-escaped payload grew past the configured cap (or the bound of its packet type,
    /// [`PacketId::max_payload_words`]) before the next marker arrived.
    /// Only the marker word is skipped; the framer resynchronises on the following bytes.
    #[error(
        "payload of packet {} at stream offset {offset} longer than {max} bytes",
        packet_name(id)
    )]
    PayloadTooLong {
        /// Packet whose payload was too long (`None`: a short id no table defines).
        id: Option<PacketId>,
        /// Stream byte offset of its marker.
        offset: u64,
        /// The cap that applied, bytes.
        max: usize,
    },
    /// A long-id marker (`0xFFFFFFFF`) whose id word is itself a marker word.
    #[error("long-id marker at stream offset {offset} followed by marker word {word:#010x}")]
    BadLongId {
        /// Stream byte offset of the marker.
        offset: u64,
        /// The word where the id should have been.
        word: u32,
    },
}

/// A known packet whose payload could not be decoded into its typed form.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The payload ends before a field the packet must carry.
    #[error("packet {id} truncated: field `{field}` needs bits {offset}..{end}, payload has {have_bits}")]
    Truncated {
        /// Packet id.
        id: PacketId,
        /// Name of the first missing field.
        field: &'static str,
        /// Bit offset of that field.
        offset: usize,
        /// Bit just past that field.
        end: usize,
        /// Payload length in bits.
        have_bits: usize,
    },
    /// A field holds a value the packet cannot carry.
    #[error("packet {id}: field `{field}` has invalid value {value}")]
    InvalidField {
        /// Packet id.
        id: PacketId,
        /// Field name.
        field: &'static str,
        /// The value found.
        value: u64,
    },
}

/// Any error of the combined reader ([`crate::RxpReader`]); never fatal.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RxpError {
    /// Framing error (bytes dropped).
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// A known packet did not decode (that packet dropped).
    #[error(transparent)]
    Decode(#[from] DecodeError),
}

/// A packet id for error text; "of unknown id" for a short id no table defines.
fn packet_name(id: &Option<PacketId>) -> String {
    id.map_or_else(|| "of unknown id".to_owned(), |id| id.to_string())
}

/// The word after an escape, for error text.
fn next_word(next: &Option<u32>) -> String {
    next.map_or_else(
        || "the packet ends after it".to_owned(),
        |w| format!("next word {w:#010x}"),
    )
}
