//! tokio codec for the NMEA 0183 serial stream: delegates to [`onesite_nmea::NmeaFramer`].
//!
//! Each item is one checksummed line, or the [`FrameError`] that cost one line; the stream
//! goes on after an error (a `FramedRead` would stop at a codec `Err`, so line errors travel
//! as items). Host receive times are taken by the reader, not here.

use bytes::BytesMut;
use onesite_nmea::{FrameError, FramerStats, NmeaFramer, NmeaLine};
use tokio_util::codec::Decoder;

/// `Decoder` of NMEA lines over [`NmeaFramer`].
#[derive(Debug, Default, Clone)]
pub struct NmeaCodec {
    framer: NmeaFramer,
}

impl NmeaCodec {
    /// A codec that requires checksums.
    pub fn new() -> Self {
        Self::default()
    }

    /// The framer's counters (lines, garbage bytes, rejected lines by cause).
    pub fn stats(&self) -> FramerStats {
        self.framer.stats()
    }
}

impl Decoder for NmeaCodec {
    type Item = Result<NmeaLine, FrameError>;
    type Error = std::io::Error;

    fn decode(&mut self, src: &mut BytesMut) -> Result<Option<Self::Item>, Self::Error> {
        Ok(self.framer.decode(src).transpose())
    }

    fn decode_eof(&mut self, src: &mut BytesMut) -> Result<Option<Self::Item>, Self::Error> {
        Ok(self.framer.decode_eof(src).transpose())
    }
}

#[cfg(test)]
mod tests {
    use futures::StreamExt;
    use tokio_util::codec::FramedRead;

    use super::*;

    #[tokio::test]
    async fn lines_and_errors_flow_through_framed_read() {
        let stream: &[u8] =
            b"xx$GPZDA,160012.71,11,03,2004,-1,00*7E\r\n$GPZDA,160012.71,11,03,2004,-1,00*7D\r\n$GPZ";
        let items: Vec<_> = FramedRead::new(stream, NmeaCodec::new()).collect().await;
        assert_eq!(items.len(), 3);
        assert!(matches!(items[0], Ok(Err(FrameError::BadChecksum { .. }))));
        match &items[1] {
            Ok(Ok(line)) => assert_eq!(line.as_str(), "$GPZDA,160012.71,11,03,2004,-1,00*7D"),
            other => panic!("expected a line, got {other:?}"),
        }
        assert!(matches!(
            items[2],
            Ok(Err(FrameError::TruncatedAtEof { len: 4 }))
        ));
    }
}
