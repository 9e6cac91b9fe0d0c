//! UDP datagrams (display port 5600, and the real-time port of POS MV-like setups): whole
//! frames back to back, decoded with the same scanner as the stream framer.

use bytes::BytesMut;

use crate::error::FrameError;
use crate::frame::Frame;
use crate::framer::{Framer, FramerStats};

/// Decodes datagrams one at a time, keeping counters across them. A datagram is a whole
/// input: a frame cut by its end is reported as [`FrameError::Truncated`], never carried over
/// to the next datagram.
#[derive(Clone, Debug, Default)]
pub struct DatagramDecoder {
    framer: Framer,
    buf: BytesMut,
}

impl DatagramDecoder {
    /// A decoder with the default length cap.
    pub fn new() -> Self {
        DatagramDecoder::default()
    }

    /// A decoder refusing declared total lengths above `max_frame_len` bytes.
    pub fn with_max_frame_len(max_frame_len: usize) -> Self {
        DatagramDecoder {
            framer: Framer::with_max_frame_len(max_frame_len),
            buf: BytesMut::new(),
        }
    }

    /// Every frame and every rejected candidate of `datagram`, in order.
    pub fn decode(&mut self, datagram: &[u8]) -> Vec<Result<Frame, FrameError>> {
        self.buf.clear();
        self.buf.extend_from_slice(datagram);
        let mut out = Vec::new();
        loop {
            match self.framer.decode_eof(&mut self.buf) {
                Ok(Some(frame)) => out.push(Ok(frame)),
                Ok(None) => return out,
                Err(error) => out.push(Err(error)),
            }
        }
    }

    /// The counters over all datagrams so far.
    pub fn stats(&self) -> &FramerStats {
        self.framer.stats()
    }
}

/// Decodes one datagram holding whole frames: every frame and every rejected candidate, in
/// order. Use [`DatagramDecoder`] to keep counters across datagrams.
pub fn decode_datagram(datagram: &[u8]) -> Vec<Result<Frame, FrameError>> {
    DatagramDecoder::new().decode(datagram)
}
