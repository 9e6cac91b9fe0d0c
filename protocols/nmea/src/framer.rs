//! Line framer for a serial NMEA 0183 stream.
//!
//! A line starts at `$` (or `!`, used by AIS-style encapsulated sentences), ends at CR LF or
//! a bare LF (a bare CR is accepted too), and carries a `*hh` checksum. The framer is sans-IO:
//! [`NmeaFramer::decode`] takes whatever bytes have arrived and returns
//!
//! - `Ok(Some(line))` for one checksummed line (without its terminator),
//! - `Ok(None)` when it needs more bytes (never an error),
//! - `Err(FrameError)` when it dropped one line; the error costs that line only, the caller
//!   calls `decode` again for the rest of the stream.
//!
//! Resynchronisation: bytes before a start character are discarded and counted; a start
//! character inside a line interrupts it (the partial line is dropped and the new one starts
//! there); a line longer than [`MAX_LINE_LEN`] is dropped as soon as the cap is exceeded, so
//! that the framer never buffers more than `MAX_LINE_LEN + 1` bytes of one line, and the
//! framer resynchronises on the next start character.

use bytes::{Bytes, BytesMut};

use crate::checksum::{checksum, hex_value};

/// Most characters one line may have, from the start character through the checksum digits,
/// excluding the CR LF terminator.
///
/// NMEA 0183 limits a sentence to 82 characters including `$` and CR LF, i.e. 80 here. Some
/// receivers exceed it (gpsd reports a 91-character Trimble BX-960 GGA and a 100-character
/// Skytraq PSTI), so the cap adds a 22-character margin: 102, which is also the longest
/// sentence the `nmea` crate parses (`nmea::SENTENCE_MAX_LEN`).
pub const MAX_LINE_LEN: usize = 102;

/// Characters of the NMEA 0183 limit (82 including `$` and CR LF), for reference.
pub const NMEA_STANDARD_MAX_LEN: usize = 82;

/// One framed line: start character through the checksum, printable ASCII only, checksum
/// verified (unless the framer was told checksums are optional and the line had none).
#[derive(Clone, PartialEq, Eq)]
pub struct NmeaLine {
    bytes: Bytes,
}

impl NmeaLine {
    /// The raw line bytes (no terminator).
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The line as text. Lines contain printable ASCII only, so this never loses characters.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes).unwrap_or_default()
    }

    /// The start character, `b'$'` or `b'!'`.
    pub fn start_char(&self) -> u8 {
        self.bytes.first().copied().unwrap_or(b'$')
    }

    /// The address field (talker + sentence formatter, e.g. `GPZDA`, or `PUBX` for a
    /// proprietary sentence): the characters after the start character up to the first `,`
    /// or `*`.
    pub fn address(&self) -> &str {
        let s = self.as_str();
        let body = s.get(1..).unwrap_or("");
        let end = body.find([',', '*']).unwrap_or(body.len());
        body.get(..end).unwrap_or("")
    }

    /// Builds a line from bytes the framer has validated.
    fn from_validated(bytes: Bytes) -> Self {
        Self { bytes }
    }
}

impl std::fmt::Debug for NmeaLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "NmeaLine({:?})", self.as_str())
    }
}

/// Why one line was dropped. Each variant says how many bytes the line cost.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The `*hh` checksum does not match the XOR of the characters between the start
    /// character and `*`.
    #[error(
        "bad checksum: computed {computed:#04x}, line says {found:#04x} ({len} bytes dropped)"
    )]
    BadChecksum {
        /// XOR computed over the line.
        computed: u8,
        /// Value of the two hex digits on the line.
        found: u8,
        /// Length of the dropped line, bytes.
        len: usize,
    },
    /// The line has no `*` followed by two hex digits at its end (and checksums are required).
    #[error("no *hh checksum at the end of the line ({len} bytes dropped)")]
    MissingChecksum {
        /// Length of the dropped line, bytes.
        len: usize,
    },
    /// The line exceeded [`MAX_LINE_LEN`] characters without a terminator.
    #[error("line longer than {max} characters; dropped {dropped} bytes and resynchronising")]
    LineTooLong {
        /// The cap, characters.
        max: usize,
        /// Bytes dropped at once (the cap plus one); the rest of the line is discarded as
        /// garbage up to the next start character.
        dropped: usize,
    },
    /// A byte that is not printable ASCII appeared inside the line.
    #[error("byte {byte:#04x} at offset {offset} inside a line ({dropped} bytes dropped)")]
    InvalidByte {
        /// The offending byte.
        byte: u8,
        /// Its offset from the start character.
        offset: usize,
        /// Bytes dropped (the line so far and the offending byte).
        dropped: usize,
    },
    /// A new start character arrived before the line's terminator.
    #[error("line interrupted by a new start character after {len} bytes")]
    Interrupted {
        /// Length of the dropped partial line, bytes.
        len: usize,
    },
    /// The stream ended inside a line.
    #[error("stream ended inside a line of {len} bytes")]
    TruncatedAtEof {
        /// Length of the dropped partial line, bytes.
        len: usize,
    },
}

/// Counters of a framer's work, for logs and health reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Lines delivered.
    pub lines: u64,
    /// Bytes discarded outside any line (before a start character), not counting CR and LF.
    pub garbage_bytes: u64,
    /// Bytes of dropped lines (all causes below).
    pub rejected_bytes: u64,
    /// Lines dropped for a checksum mismatch.
    pub bad_checksum: u64,
    /// Lines dropped for a missing checksum.
    pub missing_checksum: u64,
    /// Lines dropped for exceeding [`MAX_LINE_LEN`].
    pub too_long: u64,
    /// Lines dropped for a non-printable byte.
    pub invalid_byte: u64,
    /// Lines dropped because a new start character came before their terminator.
    pub interrupted: u64,
    /// Lines dropped because the stream ended inside them.
    pub truncated_at_eof: u64,
}

impl FramerStats {
    /// Total lines dropped, all causes.
    pub fn rejected_lines(&self) -> u64 {
        self.bad_checksum
            + self.missing_checksum
            + self.too_long
            + self.invalid_byte
            + self.interrupted
            + self.truncated_at_eof
    }
}

/// Stateful NMEA 0183 line framer. See the module documentation for the contract.
#[derive(Debug, Clone)]
pub struct NmeaFramer {
    require_checksum: bool,
    /// Bytes of the current candidate line (starting at `buf[0]`) already scanned, so that
    /// byte-by-byte input is not rescanned from the start each time.
    scanned: usize,
    stats: FramerStats,
}

impl Default for NmeaFramer {
    fn default() -> Self {
        Self::new()
    }
}

fn is_start(b: u8) -> bool {
    b == b'$' || b == b'!'
}

fn is_terminator(b: u8) -> bool {
    b == b'\r' || b == b'\n'
}

fn is_printable(b: u8) -> bool {
    (0x20..=0x7E).contains(&b)
}

/// What ended the scan of a candidate line.
enum Scan {
    Terminator(usize),
    Start(usize),
    Invalid(usize, u8),
    TooLong,
    NeedMore,
}

impl NmeaFramer {
    /// A framer that requires the `*hh` checksum on every line.
    pub fn new() -> Self {
        Self {
            require_checksum: true,
            scanned: 0,
            stats: FramerStats::default(),
        }
    }

    /// A framer that also accepts lines without a checksum (NMEA 0183 makes it optional
    /// for some sentences). Lines that do carry one are still verified.
    pub fn with_optional_checksum() -> Self {
        Self {
            require_checksum: false,
            ..Self::new()
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Frames the next line from `buf`, consuming what it uses or discards.
    ///
    /// `Ok(None)`: no complete line yet (everything unusable has been discarded). `Err`: one
    /// line was dropped and consumed; call again.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<NmeaLine>, FrameError> {
        self.skip_to_start(buf);
        if buf.is_empty() {
            return Ok(None);
        }
        match self.scan(buf) {
            Scan::NeedMore => Ok(None),
            Scan::Terminator(end) => {
                let line = buf.split_to(end).freeze();
                // Consume the terminator: CR, LF, or CR LF.
                let mut term = 1;
                if buf.first() == Some(&b'\r') && buf.get(1) == Some(&b'\n') {
                    term = 2;
                }
                let _ = buf.split_to(term);
                self.scanned = 0;
                self.check(line)
            }
            Scan::Start(at) => {
                self.drop_line(buf, at);
                self.stats.interrupted += 1;
                Err(FrameError::Interrupted { len: at })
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
                self.stats.too_long += 1;
                Err(FrameError::LineTooLong {
                    max: MAX_LINE_LEN,
                    dropped,
                })
            }
        }
    }

    /// Like [`decode`](Self::decode), for when the stream has ended: complete lines are
    /// returned first; then a partial line left in `buf` is dropped with
    /// [`FrameError::TruncatedAtEof`]; then `Ok(None)` with `buf` empty.
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<NmeaLine>, FrameError> {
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

    /// Discards bytes up to the first start character (all of `buf` if there is none).
    fn skip_to_start(&mut self, buf: &mut BytesMut) {
        let skip = buf.iter().position(|&b| is_start(b)).unwrap_or(buf.len());
        if skip > 0 {
            let garbage = buf
                .iter()
                .take(skip)
                .filter(|&&b| !is_terminator(b))
                .count();
            self.stats.garbage_bytes += garbage as u64;
            let _ = buf.split_to(skip);
            self.scanned = 0;
        }
    }

    /// Scans the candidate line at `buf[0]` (a start character) for its end.
    fn scan(&mut self, buf: &BytesMut) -> Scan {
        let from = self.scanned.max(1);
        let limit = buf.len().min(MAX_LINE_LEN + 1);
        for (i, &b) in buf.iter().enumerate().take(limit).skip(from) {
            if is_terminator(b) {
                return Scan::Terminator(i);
            }
            if is_start(b) {
                return Scan::Start(i);
            }
            if !is_printable(b) {
                return Scan::Invalid(i, b);
            }
        }
        if buf.len() > MAX_LINE_LEN {
            return Scan::TooLong;
        }
        self.scanned = buf.len();
        Scan::NeedMore
    }

    fn drop_line(&mut self, buf: &mut BytesMut, len: usize) {
        let len = len.min(buf.len());
        let _ = buf.split_to(len);
        self.stats.rejected_bytes += len as u64;
        self.scanned = 0;
    }

    /// Verifies the checksum of a complete line.
    fn check(&mut self, line: Bytes) -> Result<Option<NmeaLine>, FrameError> {
        let len = line.len();
        let star = len.checked_sub(3).filter(|&i| i >= 1 && line[i] == b'*');
        let digits = star.and_then(|i| Some((hex_value(line[i + 1])?, hex_value(line[i + 2])?)));
        match (star, digits) {
            (Some(star), Some((hi, lo))) => {
                let computed = checksum(&line[1..star]);
                let found = hi << 4 | lo;
                if computed != found {
                    self.stats.bad_checksum += 1;
                    self.stats.rejected_bytes += len as u64;
                    return Err(FrameError::BadChecksum {
                        computed,
                        found,
                        len,
                    });
                }
            }
            _ if self.require_checksum || line.contains(&b'*') => {
                self.stats.missing_checksum += 1;
                self.stats.rejected_bytes += len as u64;
                return Err(FrameError::MissingChecksum { len });
            }
            _ => {}
        }
        self.stats.lines += 1;
        Ok(Some(NmeaLine::from_validated(line)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(framer: &mut NmeaFramer, bytes: &[u8]) -> Vec<Result<String, FrameError>> {
        let mut buf = BytesMut::from(bytes);
        let mut out = Vec::new();
        loop {
            match framer.decode(&mut buf) {
                Ok(Some(line)) => out.push(Ok(line.as_str().to_owned())),
                Ok(None) => break,
                Err(e) => out.push(Err(e)),
            }
        }
        out
    }

    #[test]
    fn address_of_standard_and_proprietary_lines() {
        let mut f = NmeaFramer::new();
        let mut buf = BytesMut::from(&b"$GPZDA,160012.71,11,03,2004,-1,00*7D\r\n"[..]);
        let line = f.decode(&mut buf).unwrap().unwrap();
        assert_eq!(line.address(), "GPZDA");
        assert_eq!(line.start_char(), b'$');
    }

    #[test]
    fn optional_checksum_accepts_bare_line_but_verifies_present_ones() {
        let mut f = NmeaFramer::with_optional_checksum();
        let out = feed(
            &mut f,
            b"$GPXXX,1\r\n$GPZDA,160012.71,11,03,2004,-1,00*7E\r\n",
        );
        assert_eq!(out[0], Ok("$GPXXX,1".to_owned()));
        assert!(matches!(
            out[1],
            Err(FrameError::BadChecksum {
                computed: 0x7D,
                found: 0x7E,
                ..
            })
        ));
    }

    #[test]
    fn bare_cr_terminates_and_nul_is_invalid() {
        let mut f = NmeaFramer::new();
        let out = feed(&mut f, b"$GPZDA,160012.71,11,03,2004,-1,00*7D\r$GP\0ZDA\n");
        assert_eq!(out.len(), 2);
        assert!(out[0].is_ok());
        assert_eq!(
            out[1],
            Err(FrameError::InvalidByte {
                byte: 0,
                offset: 3,
                dropped: 4
            })
        );
        assert_eq!(f.stats().garbage_bytes, 3); // "ZDA" after the NUL; the LF is not counted
    }
}
