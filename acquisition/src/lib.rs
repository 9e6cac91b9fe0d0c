//! The acquisition core of onesite: what the daemon does, without any I/O.
//!
//! In the style of `quinn-proto` and `ntp-proto`, [`Acquisition`] is a state machine that is fed
//! [`Event`]s with the host time they happened at ([`Acquisition::handle`]) and answers with
//! [`Command`]s ([`Acquisition::poll_command`]) that the daemon's tasks carry out: arm a
//! recording, program and start a scan, abort it, calibrate a stop, write the calibration file,
//! log a notice. It never reads a clock, opens a socket or touches a file; the next time it must
//! be woken up at is [`Acquisition::poll_timeout`], and the daemon feeds [`Event::Timer`] then.
//!
//! Two clocks appear, never mixed:
//! - host time, `now_ns`: i64 ns of the host clock, stamped by the drivers when a byte arrived;
//!   every deadline is in host time, so a silent peer cannot stop the machine's clock;
//! - GPS time ([`onesite_core::GpsTime`]): the time of the navigation solution, used for the scan
//!   window the calibration takes its POS records from.
//!
//! Every state, refusal and abandonment is a typed value ([`State`], [`Refusal`],
//! [`Abandonment`]) carrying the numbers that caused it; their `Display` is the one sentence the
//! edge shows.

mod config;
mod event;
mod machine;
mod pattern;
mod reason;
mod state;
mod windows;

pub use config::{AcquisitionConfig, Deadlines, Procedure, SessionPlan, StopThresholds};
pub use event::{
    CalibrationSummary, Event, ExternalError, Link, NavSample, ScannerClock, SceneReport,
};
pub use machine::{
    farthest_heading_deg, Acquisition, Command, FineScan, MissedStop, NextStop, Notice, SessionStop,
};
pub use pattern::{PatternError, ScanPattern, ScannerLimits};
pub use reason::{Abandonment, Refusal};
pub use state::{ScanId, ScanKind, ScanRun, State, StopId, StopOutcome, StopRecord};
pub use windows::{
    plan_window, plan_windows, windows_duration_s, CoarseDetection, CoarseResult, FineScanConfig,
    WindowError, WindowScan,
};
