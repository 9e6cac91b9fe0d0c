//! Framer and decoder together, with counters: what a client of gpsd runs on its socket.

use bytes::BytesMut;

use crate::decode::{decode_report, ReportError};
use crate::framer::{FrameError, FramerStats, GpsdFramer};
use crate::report::Report;

/// One line dropped by the framer or refused by the decoder.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum StreamError {
    /// The framer dropped a line.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// A framed line is not a report.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// Counters of a [`ReportDecoder`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// The framer's counters.
    pub framer: FramerStats,
    /// Reports of a known class decoded.
    pub reports: u64,
    /// Reports of another class (kept as [`Report::Other`]).
    pub other_classes: u64,
    /// Framed lines that were not a report.
    pub refused_lines: u64,
}

impl DecoderStats {
    /// Lines lost, framing and decoding together.
    pub fn rejected(&self) -> u64 {
        self.framer.rejected_lines() + self.refused_lines
    }
}

/// [`GpsdFramer`] + [`decode_report`].
#[derive(Debug, Clone, Default)]
pub struct ReportDecoder {
    framer: GpsdFramer,
    reports: u64,
    other_classes: u64,
    refused_lines: u64,
}

impl ReportDecoder {
    /// A decoder at the start of a stream.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        DecoderStats {
            framer: self.framer.stats(),
            reports: self.reports,
            other_classes: self.other_classes,
            refused_lines: self.refused_lines,
        }
    }

    /// The next report from `buf`: `Ok(None)` needs more bytes, `Err` cost one line (call
    /// again).
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Report>, StreamError> {
        let Some(line) = self.framer.decode(buf)? else {
            return Ok(None);
        };
        self.count(decode_report(line.as_bytes())).map(Some)
    }

    /// Like [`decode`](Self::decode) once the stream has ended (a partial line is an error).
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Report>, StreamError> {
        let Some(line) = self.framer.decode_eof(buf)? else {
            return Ok(None);
        };
        self.count(decode_report(line.as_bytes())).map(Some)
    }

    fn count(&mut self, r: Result<Report, ReportError>) -> Result<Report, StreamError> {
        match &r {
            Ok(Report::Other { .. }) => self.other_classes += 1,
            Ok(_) => self.reports += 1,
            Err(_) => self.refused_lines += 1,
        }
        Ok(r?)
    }
}
