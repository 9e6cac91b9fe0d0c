//! The async drivers: one task per source, each in its own tracing span, reconnecting with
//! back-off and stamping every read with the host receive time. They only move bytes and
//! decoded frames; the pure crates do the decoding, the hub decides.

pub mod gnss;
pub mod pos;
pub mod scanner;
pub mod scanner_control;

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
