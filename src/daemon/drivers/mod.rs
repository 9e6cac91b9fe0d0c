//! The async drivers: one task per source, each in its own tracing span, reconnecting with
//! back-off and stamping every read with the host receive time. They only move bytes and
//! decoded frames; the pure crates do the decoding, the hub decides.

pub mod gnss;
pub mod gpsd;
pub mod meter;
pub mod pos;
pub mod scanner;
pub mod scanner_control;

use std::time::Duration;

/// A link came up or went down (for the event log and the status line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkChange {
    /// Which link (`pos.data`, `pos.control`, `scanner.control`, `scanner.data`, `gnss`).
    pub link: &'static str,
    /// Whether it is up now.
    pub up: bool,
    /// What happened, in one sentence.
    pub what: String,
    /// Host time, ns since the Unix epoch.
    pub host_ns: i64,
}

/// Why a held connection ended, and how long it carried valid data.
pub struct Held {
    /// Why it ended, in one sentence.
    pub why: String,
    /// Host time between the first and the last valid frame.
    pub valid: Duration,
}

/// Tracks the span of valid data on one connection (host ns).
#[derive(Debug, Default, Clone, Copy)]
pub struct ValidSpan {
    first_ns: Option<i64>,
    last_ns: i64,
}

impl ValidSpan {
    /// A valid frame arrived at `host_ns`.
    pub fn saw(&mut self, host_ns: i64) {
        self.first_ns.get_or_insert(host_ns);
        self.last_ns = host_ns;
    }

    /// How long valid data flowed.
    pub fn duration(&self) -> Duration {
        self.first_ns.map_or(Duration::ZERO, |f| {
            Duration::from_nanos(u64::try_from(self.last_ns.saturating_sub(f)).unwrap_or(0))
        })
    }

    /// The connection ends for `why`.
    pub fn end(&self, why: impl Into<String>) -> Held {
        Held {
            why: why.into(),
            valid: self.duration(),
        }
    }
}
