//! Line framer for gpsd's JSON stream.
//!
//! A line starts at `{` and ends at LF (a CR before the LF is dropped; gpsd ends its lines
//! with CR LF). [`GpsdFramer::decode`] takes whatever bytes have arrived and returns
//!
//! - `Ok(Some(line))` for one line (without its terminator), not yet checked as JSON;
//! - `Ok(None)` when it needs more bytes (never an error);
//! - `Err(FrameError)` when it dropped one line; the error costs that line only, call again.
//!
//! Resynchronisation: bytes before a `{` are discarded and counted as garbage (CR, LF, space
//! and tab are not counted); a control byte inside a line drops the line up to and including
//! that byte; a line longer than [`MAX_LINE_LEN`] is dropped as soon as the cap is exceeded
//! and the rest of it, up to the next LF, is discarded too (a `{` inside a JSON line is no
//! start), so the framer never holds more than `MAX_LINE_LEN + 1` bytes of one line.

use bytes::{Bytes, BytesMut};

/// Most bytes one line may have, excluding the terminator. gpsd's longest reports (`SKY` with
/// many satellites) stay below about 10 KiB; 16 KiB leaves a margin.
pub const MAX_LINE_LEN: usize = 16 * 1024;

/// One framed line: from `{` to the byte before the terminator, without control bytes.
#[derive(Clone, PartialEq, Eq)]
pub struct GpsdLine {
    bytes: Bytes,
}

impl GpsdLine {
    /// The raw bytes (no terminator).
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The line as text, or `None` when it is not UTF-8.
    pub fn as_str(&self) -> Option<&str> {
        std::str::from_utf8(&self.bytes).ok()
    }
}

impl std::fmt::Debug for GpsdLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GpsdLine({:?})", String::from_utf8_lossy(&self.bytes))
    }
}

/// Why one line was dropped, with the bytes it cost.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The line exceeded [`MAX_LINE_LEN`] bytes without a terminator.
    #[error("gpsd line longer than {max} bytes; dropped {dropped} bytes and skipping to the next line end")]
    LineTooLong {
        /// The cap, bytes.
        max: usize,
        /// Bytes dropped at once (the cap plus one); the rest is discarded up to the next LF.
        dropped: usize,
    },
    /// A control byte (below 0x20, other than tab and a CR before the LF) inside the line.
    #[error("byte {byte:#04x} at offset {offset} inside a gpsd line ({dropped} bytes dropped)")]
    InvalidByte {
        /// The offending byte.
        byte: u8,
        /// Its offset from the `{`.
        offset: usize,
        /// Bytes dropped (the line so far and the offending byte).
        dropped: usize,
    },
    /// The stream ended inside a line.
    #[error("stream ended inside a gpsd line of {len} bytes")]
    TruncatedAtEof {
        /// Bytes of the partial line.
        len: usize,
    },
}

/// Counters of a framer's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Lines delivered.
    pub lines: u64,
    /// Bytes discarded before a `{` (not counting CR, LF, space and tab).
    pub garbage_bytes: u64,
    /// Bytes of dropped lines, including the tail of an over-long line.
    pub rejected_bytes: u64,
    /// Lines dropped for exceeding [`MAX_LINE_LEN`].
    pub too_long: u64,
    /// Lines dropped for a control byte.
    pub invalid_byte: u64,
    /// Lines dropped because the stream ended inside them.
    pub truncated_at_eof: u64,
    /// Bytes of the lines delivered, their terminators included.
    pub line_bytes: u64,
    /// CR, LF, space and tab between lines (consumed, not garbage).
    pub blank_bytes: u64,
}

impl FramerStats {
    /// Lines dropped, all causes.
    pub fn rejected_lines(&self) -> u64 {
        self.too_long + self.invalid_byte + self.truncated_at_eof
    }

    /// Bytes consumed without a line: garbage, blanks between lines, dropped lines.
    pub fn discarded_bytes(&self) -> u64 {
        self.garbage_bytes + self.blank_bytes + self.rejected_bytes
    }

    /// Every byte the framer has taken from its buffers: [`line_bytes`](Self::line_bytes) +
    /// [`discarded_bytes`](Self::discarded_bytes).
    pub fn consumed_bytes(&self) -> u64 {
        self.line_bytes + self.discarded_bytes()
    }
}

/// Stateful gpsd line framer. See the module documentation for the contract.
#[derive(Debug, Clone, Default)]
pub struct GpsdFramer {
    /// Bytes of the current line (at `buf[0]`) already scanned.
    scanned: usize,
    /// Discarding the tail of an over-long line up to its LF.
    skipping: bool,
    stats: FramerStats,
}

enum Scan {
    Lf(usize),
    Invalid(usize, u8),
    TooLong,
    NeedMore,
}

fn is_blank(b: u8) -> bool {
    matches!(b, b'\r' | b'\n' | b' ' | b'\t')
}

impl GpsdFramer {
    /// A framer at the start of a stream.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Frames the next line from `buf`, consuming what it uses or discards.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<GpsdLine>, FrameError> {
        if self.skipping {
            match buf.iter().position(|&b| b == b'\n') {
                Some(lf) => {
                    let _ = buf.split_to(lf + 1);
                    self.stats.rejected_bytes += lf as u64 + 1;
                    self.skipping = false;
                }
                None => {
                    self.stats.rejected_bytes += buf.len() as u64;
                    buf.clear();
                    return Ok(None);
                }
            }
        }
        self.skip_to_start(buf);
        if buf.is_empty() {
            return Ok(None);
        }
        match self.scan(buf) {
            Scan::NeedMore => Ok(None),
            Scan::Lf(lf) => {
                let mut line = buf.split_to(lf + 1);
                line.truncate(lf);
                if line.last() == Some(&b'\r') {
                    line.truncate(lf - 1);
                }
                self.scanned = 0;
                self.stats.lines += 1;
                self.stats.line_bytes += lf as u64 + 1;
                Ok(Some(GpsdLine {
                    bytes: line.freeze(),
                }))
            }
            Scan::Invalid(at, byte) => {
                self.drop_line(buf, at + 1);
                self.stats.invalid_byte += 1;
                Err(FrameError::InvalidByte {
                    byte,
                    offset: at,
                    dropped: at + 1,
                })
            }
            Scan::TooLong => {
                let dropped = MAX_LINE_LEN + 1;
                self.drop_line(buf, dropped);
                self.skipping = true;
                self.stats.too_long += 1;
                Err(FrameError::LineTooLong {
                    max: MAX_LINE_LEN,
                    dropped,
                })
            }
        }
    }

    /// Like [`decode`](Self::decode) once the stream has ended: complete lines first, then a
    /// partial line is dropped with [`FrameError::TruncatedAtEof`], then `Ok(None)` with `buf`
    /// empty.
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<GpsdLine>, FrameError> {
        match self.decode(buf)? {
            Some(line) => Ok(Some(line)),
            None if buf.is_empty() => Ok(None),
            None => {
                let len = buf.len();
                self.drop_line(buf, len);
                self.stats.truncated_at_eof += 1;
                Err(FrameError::TruncatedAtEof { len })
            }
        }
    }

    fn skip_to_start(&mut self, buf: &mut BytesMut) {
        let skip = buf.iter().position(|&b| b == b'{').unwrap_or(buf.len());
        if skip > 0 {
            let garbage = buf.iter().take(skip).filter(|&&b| !is_blank(b)).count();
            self.stats.garbage_bytes += garbage as u64;
            self.stats.blank_bytes += (skip - garbage) as u64;
            let _ = buf.split_to(skip);
            self.scanned = 0;
        }
    }

    fn scan(&mut self, buf: &BytesMut) -> Scan {
        let from = self.scanned.max(1);
        // A CR LF terminator may follow the longest line: look one byte further for the LF.
        let limit = buf.len().min(MAX_LINE_LEN + 2);
        for (i, &b) in buf.iter().enumerate().take(limit).skip(from) {
            match b {
                b'\n' => {
                    let len = if buf[i - 1] == b'\r' { i - 1 } else { i };
                    return if len > MAX_LINE_LEN {
                        Scan::TooLong
                    } else {
                        Scan::Lf(i)
                    };
                }
                b'\r' if buf.get(i + 1).is_some_and(|&n| n != b'\n') => return Scan::Invalid(i, b),
                b'\r' | b'\t' => {}
                _ if b < 0x20 || b == 0x7f => return Scan::Invalid(i, b),
                _ => {}
            }
        }
        if buf.len() > MAX_LINE_LEN + 1
            || (buf.len() == MAX_LINE_LEN + 1 && buf[MAX_LINE_LEN] != b'\r')
        {
            return Scan::TooLong;
        }
        // A trailing CR is checked again with the byte after it.
        self.scanned = if buf.last() == Some(&b'\r') {
            buf.len() - 1
        } else {
            buf.len()
        };
        Scan::NeedMore
    }

    fn drop_line(&mut self, buf: &mut BytesMut, len: usize) {
        let len = len.min(buf.len());
        let _ = buf.split_to(len);
        self.stats.rejected_bytes += len as u64;
        self.scanned = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crlf_and_lf_lines_and_counted_garbage() {
        let mut f = GpsdFramer::new();
        let mut buf = BytesMut::from(&b"xx {\"a\":1}\r\n{\"b\":2}\n"[..]);
        let a = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(a.as_bytes(), b"{\"a\":1}");
        let b = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(b.as_str(), Some("{\"b\":2}"));
        assert_eq!(f.decode(&mut buf), Ok(None));
        assert_eq!(f.stats().garbage_bytes, 2);
    }

    #[test]
    fn a_bare_cr_inside_a_line_is_invalid() {
        let mut f = GpsdFramer::new();
        let mut buf = BytesMut::from(&b"{\"a\"\r1}\n{}\n"[..]);
        assert_eq!(
            f.decode(&mut buf),
            Err(FrameError::InvalidByte {
                byte: b'\r',
                offset: 4,
                dropped: 5
            })
        );
        assert_eq!(f.decode(&mut buf).unwrap().unwrap().as_bytes(), b"{}");
    }
}
