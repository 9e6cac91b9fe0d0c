//! The stream framer for TCP ports (control 5601, data 5602/5603) and raw recordings, and the
//! counters it keeps.

use bytes::{Buf, BytesMut};

use crate::error::FrameError;
use crate::frame::{parse_valid, scan, truncated, Frame, Scan, MAX_FRAME_LEN};

/// Frames rejected by the framer, by cause.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectedFrames {
    /// Declared length above the cap ([`FrameError::LengthTooLarge`]).
    pub length_too_large: u64,
    /// Declared length too short or not a multiple of 4 ([`FrameError::BadLength`]).
    pub bad_length: u64,
    /// No `$#` at the declared end ([`FrameError::BadTerminator`]).
    pub bad_terminator: u64,
    /// Word sum not zero ([`FrameError::BadChecksum`]).
    pub bad_checksum: u64,
    /// Intact frame whose body does not fit its ID's layout ([`FrameError::Malformed`]).
    pub malformed: u64,
    /// Input ended inside a frame ([`FrameError::Truncated`]).
    pub truncated: u64,
}

impl RejectedFrames {
    /// All rejected candidates.
    pub fn total(&self) -> u64 {
        self.length_too_large
            + self.bad_length
            + self.bad_terminator
            + self.bad_checksum
            + self.malformed
            + self.truncated
    }

    fn count(&mut self, error: &FrameError) {
        match error {
            FrameError::LengthTooLarge { .. } => self.length_too_large += 1,
            FrameError::BadLength { .. } => self.bad_length += 1,
            FrameError::BadTerminator { .. } => self.bad_terminator += 1,
            FrameError::BadChecksum { .. } => self.bad_checksum += 1,
            FrameError::Malformed { .. } => self.malformed += 1,
            FrameError::Truncated { .. }
            | FrameError::NoStartToken
            | FrameError::TrailingBytes { .. } => self.truncated += 1,
        }
    }
}

/// What a framer has seen. Every byte consumed is counted once, either in `bytes_accepted`
/// (inside an accepted frame) or in `bytes_discarded` (garbage, skipped start tokens,
/// malformed and truncated frames).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Frames accepted (groups + messages).
    pub frames: u64,
    /// Accepted `$GRP` frames.
    pub groups: u64,
    /// Accepted `$MSG` frames.
    pub messages: u64,
    /// Accepted frames with an ID this crate does not decode (`Unknown` bodies).
    pub unknown: u64,
    /// Bytes inside accepted frames.
    pub bytes_accepted: u64,
    /// Bytes dropped.
    pub bytes_discarded: u64,
    /// Rejected candidates, by cause.
    pub rejected: RejectedFrames,
}

/// Stateful stream framer: pulls whole frames off the front of a `BytesMut`.
///
/// It scans for `$GRP`/`$MSG`, refuses declared lengths above the cap before buffering,
/// checks the terminator and the checksum, and after any failure skips only the 4-byte
/// start token, so a frame hiding behind a false start is still found. It never panics.
#[derive(Clone, Debug)]
pub struct Framer {
    max_frame_len: usize,
    stats: FramerStats,
}

impl Default for Framer {
    fn default() -> Self {
        Framer::new()
    }
}

impl Framer {
    /// A framer with the default cap [`MAX_FRAME_LEN`].
    pub fn new() -> Self {
        Framer::with_max_frame_len(MAX_FRAME_LEN)
    }

    /// A framer refusing declared total lengths above `max_frame_len` bytes.
    pub fn with_max_frame_len(max_frame_len: usize) -> Self {
        Framer {
            max_frame_len,
            stats: FramerStats::default(),
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> &FramerStats {
        &self.stats
    }

    /// The cap on the declared total length, bytes.
    pub fn max_frame_len(&self) -> usize {
        self.max_frame_len
    }

    /// Takes the next frame off the front of `buf`.
    ///
    /// * `Ok(Some(frame))`: a frame was consumed.
    /// * `Ok(None)`: need more bytes; `buf` then holds at most a partial frame (garbage
    ///   before it has been dropped).
    /// * `Err(e)`: a candidate frame was rejected and counted, and the framer has already
    ///   resynchronised: call again to continue. The stream is never poisoned.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Frame>, FrameError> {
        loop {
            match scan(buf, self.max_frame_len) {
                Scan::Garbage(n) => self.discard(buf, n),
                Scan::NeedMore { len } => {
                    if let Some(len) = len {
                        buf.reserve(len.saturating_sub(buf.len()));
                    }
                    return Ok(None);
                }
                Scan::Reject { error, skip } => {
                    self.discard(buf, skip);
                    self.stats.rejected.count(&error);
                    return Err(error);
                }
                Scan::Frame(len) => {
                    let bytes = buf.split_to(len).freeze();
                    return match parse_valid(bytes) {
                        Ok(frame) => {
                            self.accept(&frame, len);
                            Ok(Some(frame))
                        }
                        Err(error) => {
                            self.stats.bytes_discarded += len as u64;
                            self.stats.rejected.count(&error);
                            Err(error)
                        }
                    };
                }
            }
        }
    }

    /// Like [`Framer::decode`] at the end of the input: a pending partial frame (a whole start
    /// token and more) is reported as [`FrameError::Truncated`] and its start token skipped,
    /// so repeated calls also find frames hidden behind a false start; a trailing prefix of a
    /// token (`$`, `$G`, `$GR`) is discarded as garbage. Returns `Ok(None)` only once `buf` is
    /// empty.
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Frame>, FrameError> {
        if let Some(frame) = self.decode(buf)? {
            return Ok(Some(frame));
        }
        if buf.len() < 4 {
            // Only a prefix of a start token is left: garbage, not a frame.
            let n = buf.len();
            self.discard(buf, n);
            return Ok(None);
        }
        let error = truncated(buf);
        self.discard(buf, buf.len().min(4));
        self.stats.rejected.count(&error);
        Err(error)
    }

    fn discard(&mut self, buf: &mut BytesMut, n: usize) {
        buf.advance(n);
        self.stats.bytes_discarded += n as u64;
    }

    fn accept(&mut self, frame: &Frame, len: usize) {
        let s = &mut self.stats;
        s.frames += 1;
        s.bytes_accepted += len as u64;
        match frame {
            Frame::Group(_) => s.groups += 1,
            Frame::Message(_) => s.messages += 1,
        }
        if frame.is_unknown() {
            s.unknown += 1;
        }
    }
}
