//! tokio codec for the POS LV `$GRP`/`$MSG` stream: only delegates to
//! [`onesite_poslv::Framer`] and the crate's encoder.
//!
//! A rejected frame never ends the stream: it is counted in [`PoslvCodec::stats`], logged at
//! debug level, and decoding continues with the next bytes.

use bytes::BytesMut;
use onesite_poslv::{encode_group_into, encode_message_into, Frame, Framer, FramerStats};
use tokio_util::codec::{Decoder, Encoder};

/// `Decoder<Item = Frame>` / `Encoder<&Frame>` over a POS LV TCP port (5601–5603).
#[derive(Debug, Default)]
pub struct PoslvCodec {
    framer: Framer,
}

impl PoslvCodec {
    /// A codec with the default length cap ([`onesite_poslv::MAX_FRAME_LEN`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// Frames accepted, bytes discarded and frames rejected by cause, so far.
    pub fn stats(&self) -> &FramerStats {
        self.framer.stats()
    }
}

impl Decoder for PoslvCodec {
    type Item = Frame;
    type Error = std::io::Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Frame>, Self::Error> {
        loop {
            match self.framer.decode(src) {
                Ok(frame) => return Ok(frame),
                Err(error) => tracing::debug!(%error, "POS LV frame rejected"),
            }
        }
    }

    fn decode_eof(&mut self, src: &mut BytesMut) -> Result<Option<Frame>, Self::Error> {
        loop {
            match self.framer.decode_eof(src) {
                Ok(frame) => return Ok(frame),
                Err(error) => tracing::debug!(%error, "POS LV frame rejected at end of stream"),
            }
        }
    }
}

impl Encoder<&Frame> for PoslvCodec {
    type Error = std::io::Error;

    fn encode(&mut self, frame: &Frame, dst: &mut BytesMut) -> Result<(), Self::Error> {
        match frame {
            Frame::Group(g) => encode_group_into(&g.group, &g.time, dst),
            Frame::Message(m) => encode_message_into(&m.message, m.transaction, dst),
        }
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use onesite_poslv::{MessageFrame, ProgramControl};

    #[test]
    fn garbage_and_a_bad_frame_do_not_end_the_stream() {
        let alive = Frame::Message(MessageFrame {
            transaction: 3,
            message: ProgramControl::alive().into(),
        });
        let mut codec = PoslvCodec::new();
        let mut buf = BytesMut::new();
        codec.encode(&alive, &mut buf).unwrap();
        let mut bad = buf.clone();
        bad[10] ^= 1;
        let mut stream = BytesMut::from(&b"junk"[..]);
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(&buf);
        assert_eq!(codec.decode(&mut stream).unwrap(), Some(alive));
        assert_eq!(codec.decode_eof(&mut stream).unwrap(), None);
        assert_eq!(codec.stats().rejected.bad_checksum, 1);
        assert_eq!(codec.stats().bytes_discarded, 4 + 16);
    }
}
