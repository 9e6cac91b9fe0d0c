//! The encoder: whole frames with byte count, pad, checksum and terminator.

use bytes::{BufMut, BytesMut};

use crate::error::EncodeError;
use crate::frame::{Frame, TERMINATOR};
use crate::groups::{Group, GROUP_HEADER_LEN};
use crate::ids::FrameKind;
use crate::messages::{Message, MESSAGE_HEADER_LEN};
use crate::time_tag::TimeDistance;
use crate::wire::{pad_len, word_sum, Writer};

/// Largest encodable total frame length: a 16-bit byte count plus the 8 bytes it excludes.
pub const MAX_ENCODED_LEN: usize = u16::MAX as usize + 8;

/// Encodes `group` with the time/distance tags `time` into a new buffer.
pub fn encode_group(group: &Group, time: &TimeDistance) -> Result<BytesMut, EncodeError> {
    let mut out = BytesMut::with_capacity(64);
    encode_group_into(group, time, &mut out)?;
    Ok(out)
}

/// Appends the frame of `group` to `out` (e.g. a per-connection write buffer at 200 Hz).
/// On error nothing is appended.
pub fn encode_group_into(
    group: &Group,
    time: &TimeDistance,
    out: &mut BytesMut,
) -> Result<(), EncodeError> {
    let start = out.len();
    out.put_slice(FrameKind::Group.start_token());
    out.put_u16_le(group.id().0);
    out.put_u16_le(0);
    let mut w = Writer::new(out);
    time.write(&mut w);
    group.write_data(&mut w);
    finish(out, start, GROUP_HEADER_LEN, FrameKind::Group, group.id().0)
}

/// Encodes `message` with transaction number `transaction` into a new buffer.
pub fn encode_message(message: &Message, transaction: u16) -> Result<BytesMut, EncodeError> {
    let mut out = BytesMut::with_capacity(32);
    encode_message_into(message, transaction, &mut out)?;
    Ok(out)
}

/// Appends the frame of `message` to `out`. On error nothing is appended.
pub fn encode_message_into(
    message: &Message,
    transaction: u16,
    out: &mut BytesMut,
) -> Result<(), EncodeError> {
    let start = out.len();
    out.put_slice(FrameKind::Message.start_token());
    out.put_u16_le(message.id().0);
    out.put_u16_le(0);
    out.put_u16_le(transaction);
    if let Err(e) = message.write_data(&mut Writer::new(out)) {
        out.truncate(start);
        return Err(e);
    }
    finish(
        out,
        start,
        MESSAGE_HEADER_LEN,
        FrameKind::Message,
        message.id().0,
    )
}

/// Encodes any decoded frame (re-encoding a decoded frame gives its bytes back, except for
/// non-zero pad bytes and non-canonical invalid-value patterns, which become canonical).
pub fn encode_frame(frame: &Frame) -> Result<BytesMut, EncodeError> {
    match frame {
        Frame::Group(g) => encode_group(&g.group, &g.time),
        Frame::Message(m) => encode_message(&m.message, m.transaction),
    }
}

impl Frame {
    /// Encodes this frame; see [`encode_frame`].
    pub fn encode(&self) -> Result<BytesMut, EncodeError> {
        encode_frame(self)
    }
}

/// Pads, checks the length, writes the trailer, byte count and checksum of the frame that
/// starts at `start` in `out`.
fn finish(
    out: &mut BytesMut,
    start: usize,
    header_len: usize,
    kind: FrameKind,
    id: u16,
) -> Result<(), EncodeError> {
    let data_len = out.len() - start - header_len;
    out.put_bytes(0, pad_len(header_len, data_len));
    out.put_u16_le(0);
    out.put_slice(&TERMINATOR);
    let len = out.len() - start;
    let Ok(byte_count) = u16::try_from(len - 8) else {
        out.truncate(start);
        return Err(EncodeError::TooLong {
            kind,
            id,
            len,
            max: MAX_ENCODED_LEN,
        });
    };
    out[start + 6..start + 8].copy_from_slice(&byte_count.to_le_bytes());
    let checksum = 0u16.wrapping_sub(word_sum(&out[start..]));
    out[start + len - 4..start + len - 2].copy_from_slice(&checksum.to_le_bytes());
    Ok(())
}
