//! tokio codec for the RXP stream: only delegates to [`onesite_rxp::RxpFramer`].
//!
//! A rejected packet never ends the stream: it is counted in the framer's stats
//! ([`RxpCodec::stats`]), logged at debug level, and decoding continues with the next bytes.

use bytes::BytesMut;
use onesite_rxp::{FramerStats, RawPacket, RxpFramer};
use tokio_util::codec::Decoder;

/// `Decoder<Item = RawPacket>` over the RXP byte stream (a file, the simulator's data port, or
/// the bytes a RiVLib bridge forwards from the scanner's RDTP port 20001).
#[derive(Debug, Default)]
pub struct RxpCodec {
    framer: RxpFramer,
}

impl RxpCodec {
    /// A codec at the start of a stream (preamble optional).
    pub fn new() -> Self {
        Self::default()
    }

    /// Packets framed, bytes skipped and packets rejected by cause, so far.
    pub fn stats(&self) -> &FramerStats {
        self.framer.stats()
    }

    /// The framer (short-id table, stream offset).
    pub fn framer(&self) -> &RxpFramer {
        &self.framer
    }
}

impl Decoder for RxpCodec {
    type Item = RawPacket;
    type Error = std::io::Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<RawPacket>, Self::Error> {
        loop {
            match self.framer.decode(src) {
                Ok(packet) => return Ok(packet),
                Err(error) => tracing::debug!(%error, "RXP packet rejected"),
            }
        }
    }

    fn decode_eof(&mut self, src: &mut BytesMut) -> Result<Option<RawPacket>, Self::Error> {
        loop {
            match self.framer.decode_eof(src) {
                Ok(packet) => return Ok(packet),
                Err(error) => tracing::debug!(%error, "RXP packet rejected at end of stream"),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use onesite_rxp::{PacketId, RxpWriter};

    #[test]
    fn delegates_and_survives_garbage() {
        let mut w = RxpWriter::new();
        w.preamble()
            .marker(PacketId::new(31, 0))
            .marker(PacketId::new(17, 0));
        let bytes = w.take();
        let mut with_garbage = BytesMut::from(&bytes[..16]);
        with_garbage.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 8]);
        with_garbage.extend_from_slice(&bytes[16..]);
        let mut codec = RxpCodec::new();
        let mut ids = Vec::new();
        while let Some(p) = codec.decode_eof(&mut with_garbage).unwrap() {
            ids.push(p.id);
        }
        assert_eq!(ids, vec![PacketId::new(31, 0), PacketId::new(17, 0)]);
        assert_eq!(codec.stats().garbage_bytes, 8);
    }
}
