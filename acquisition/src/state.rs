//! The core's states and the record of each stop.

use std::fmt;

use onesite_core::GpsTime;

use crate::pattern::ScanPattern;
use crate::reason::{Abandonment, Refusal};

/// A calibration stop, numbered from 1 in the order the core declared them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct StopId(pub u32);

/// A scan, numbered from 1 in the order the core commanded them (the recording is
/// `scan-NNN.rxp`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ScanId(pub u32);

impl fmt::Display for StopId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "stop {}", self.0)
    }
}

impl fmt::Display for ScanId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scan {}", self.0)
    }
}

/// Which scan of a stop.
#[derive(Debug, Clone, PartialEq)]
pub enum ScanKind {
    /// The dense panorama of the single-scan procedure.
    Panorama,
    /// The coarse panorama that finds the targets.
    Coarse,
    /// The fine window of one target.
    Fine {
        /// The target's id.
        target: String,
        /// 1-based number of the window.
        index: u32,
        /// Windows planned at the stop.
        of: u32,
    },
}

impl fmt::Display for ScanKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScanKind::Panorama => f.write_str("panorama"),
            ScanKind::Coarse => f.write_str("coarse panorama"),
            ScanKind::Fine { target, index, of } => {
                write!(f, "fine window {index} of {of}, target {target}")
            }
        }
    }
}

/// A scan in progress.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanRun {
    /// The stop it belongs to.
    pub stop: StopId,
    /// The scan.
    pub scan: ScanId,
    /// Which scan of the stop this is.
    pub kind: ScanKind,
    /// The pattern programmed.
    pub pattern: ScanPattern,
    /// Host time of the scan command, ns.
    pub commanded_ns: i64,
    /// GPS time of the navigation solution at the command: the start of the scan window.
    pub window_start: GpsTime,
    /// Host time after which the scan is abandoned, ns.
    pub deadline_ns: i64,
    /// Whether the data task confirmed the recording.
    pub armed: bool,
    /// Whether the scanner accepted the program and started.
    pub started: bool,
    /// Whether the frame's data is arriving.
    pub frame_started: bool,
    /// The scanner's last progress, percent.
    pub progress_percent: Option<f64>,
    /// Host time the scanner reported the measurement finished, ns.
    pub measured_ns: Option<i64>,
}

/// Where the core is.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// The POS is not in full navigation yet (or sends nothing).
    WaitingForPos {
        /// The last alignment status seen, if any.
        alignment: Option<u8>,
    },
    /// Moving or outside the site; no stop pending.
    Driving,
    /// Below the stop thresholds inside the site, waiting for the settle time.
    Settling {
        /// When the vehicle first went below the thresholds.
        since: GpsTime,
    },
    /// The scan is commanded and being recorded.
    Scanning(ScanRun),
    /// The coarse panorama is complete; its targets are being found and matched.
    FindingTargets {
        /// The stop.
        stop: StopId,
        /// The coarse scan.
        scan: ScanId,
        /// Host time after which it is abandoned, ns.
        deadline_ns: i64,
    },
    /// The scene is complete; the calibration runs.
    Calibrating {
        /// The stop.
        stop: StopId,
        /// The scan it uses.
        scan: ScanId,
        /// The scan window, GPS time.
        window: (GpsTime, GpsTime),
        /// Host time after which it is abandoned, ns.
        deadline_ns: i64,
    },
    /// The calibration passed; its file is being written.
    Writing {
        /// The stop.
        stop: StopId,
        /// The scan it calibrated from (its first).
        scan: ScanId,
        /// Host time after which it is abandoned, ns.
        deadline_ns: i64,
    },
    /// The stop's scans are kept for the session's adjustment after its last stop.
    Kept {
        /// The stop.
        stop: StopId,
        /// Stops kept so far.
        kept: u32,
        /// Stops of the session.
        of: u32,
    },
    /// The stop's calibration is written; nothing more until the vehicle leaves the site.
    Done {
        /// The stop.
        stop: StopId,
    },
    /// The stop was refused; the next stop inside the site retries.
    Refused {
        /// The stop.
        stop: StopId,
        /// Why.
        reason: Refusal,
    },
    /// The stop was abandoned; the next stop inside the site retries.
    Abandoned {
        /// The stop.
        stop: StopId,
        /// Why.
        reason: Abandonment,
    },
}

impl State {
    /// The state's name in logs and status (`waiting-for-pos`, `driving` ...).
    pub fn name(&self) -> &'static str {
        match self {
            State::WaitingForPos { .. } => "waiting-for-pos",
            State::Driving => "driving",
            State::Settling { .. } => "settling",
            State::Scanning(_) => "scanning",
            State::FindingTargets { .. } => "finding-targets",
            State::Calibrating { .. } => "calibrating",
            State::Writing { .. } => "writing",
            State::Kept { .. } => "kept",
            State::Done { .. } => "done",
            State::Refused { .. } => "refused",
            State::Abandoned { .. } => "abandoned",
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            State::Refused { reason, .. } => write!(f, "refused ({reason})"),
            State::Abandoned { reason, .. } => write!(f, "abandoned ({reason})"),
            State::Scanning(run) => match (&run.kind, run.progress_percent) {
                (ScanKind::Panorama, Some(p)) => write!(f, "scanning ({p:.0} %)"),
                (ScanKind::Panorama, None) => f.write_str("scanning"),
                (kind, Some(p)) => write!(f, "scanning ({kind}, {p:.0} %)"),
                (kind, None) => write!(f, "scanning ({kind})"),
            },
            State::Kept { kept, of, .. } => write!(f, "kept (stop {kept} of {of})"),
            other => f.write_str(other.name()),
        }
    }
}

/// How a stop ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopOutcome {
    /// Its calibration file was written.
    Done,
    /// Scanned and kept for the session's one adjustment after its last stop.
    Kept {
        /// Stops kept so far, this one included.
        kept: u32,
        /// Stops of the session.
        of: u32,
    },
    /// Refused.
    Refused(Refusal),
    /// Abandoned.
    Abandoned(Abandonment),
}

impl fmt::Display for StopOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopOutcome::Done => f.write_str("calibration written"),
            StopOutcome::Kept { kept, of } => {
                write!(
                    f,
                    "scanned and kept for the session's adjustment ({kept} of {of})"
                )
            }
            StopOutcome::Refused(r) => write!(f, "refused: {r}"),
            StopOutcome::Abandoned(a) => write!(f, "abandoned: {a}"),
        }
    }
}

/// One stop's record.
#[derive(Debug, Clone, PartialEq)]
pub struct StopRecord {
    /// The stop.
    pub stop: StopId,
    /// Its scan, if one was commanded.
    pub scan: Option<ScanId>,
    /// How it ended.
    pub outcome: StopOutcome,
    /// Host time it ended, ns.
    pub ended_ns: i64,
    /// GPS time of the navigation solution that declared it (the vehicle stood still for the
    /// settle time).
    pub declared: GpsTime,
}
