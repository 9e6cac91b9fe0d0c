//! What the daemon's tasks tell the core. Every event is handed in with the host time it was
//! received at (`Acquisition::handle(event, now_ns)`).

use std::fmt;

use onesite_core::GpsTime;

use crate::state::{ScanId, StopId};
use crate::windows::CoarseResult;

/// What the navigation solution says at one instant (POS Group 1 with the week of Group 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSample {
    /// Time of the solution.
    pub time: GpsTime,
    /// Horizontal speed, m/s.
    pub speed_m_s: f64,
    /// Largest absolute body angular rate over the three axes, rad/s.
    pub max_rate_rad_s: f64,
    /// POS alignment status code (0 = full navigation).
    pub alignment: u8,
    /// Distance of the POS reference point from the site origin, m.
    pub distance_to_site_m: f64,
    /// True heading of the vehicle, rad (NaN: unknown).
    pub heading_rad: f64,
}

/// A connection the daemon holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Link {
    /// The POS data port (real-time or logging).
    PosData,
    /// The POS control port.
    PosControl,
    /// The scanner's RXP data stream.
    ScannerData,
    /// The scanner's control port.
    ScannerControl,
    /// The NMEA serial line or gpsd.
    Gnss,
}

impl Link {
    /// The link's name in logs and status (`pos.data` ...).
    pub fn name(self) -> &'static str {
        match self {
            Link::PosData => "pos.data",
            Link::PosControl => "pos.control",
            Link::ScannerData => "scanner.data",
            Link::ScannerControl => "scanner.control",
            Link::Gnss => "gnss",
        }
    }
}

impl fmt::Display for Link {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The scanner clock's state, from the time-tagger.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScannerClock {
    /// PPS-locked.
    Locked,
    /// Pulses lost recently; times extrapolated.
    Holdover,
    /// No usable PPS.
    Unlocked,
}

/// A failure the I/O side reports, in its own words (an IO error, a refused control request,
/// a calibration that did not pass its tests): the core types *where* it happened by the
/// event it comes in and keeps the sentence for the edge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExternalError(pub String);

impl fmt::Display for ExternalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl ExternalError {
    /// The error's sentence.
    pub fn new(e: impl fmt::Display) -> Self {
        Self(e.to_string())
    }
}

/// What the recorder counted in a complete scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SceneReport {
    /// Echoes that carry a GPS time.
    pub echoes_timed: u64,
    /// Timed echoes whose time was not PPS-locked (holdover or unlocked).
    pub echoes_unlocked: u64,
    /// Echoes without any GPS time.
    pub echoes_untimed: u64,
}

impl SceneReport {
    /// Fraction of all echoes without a PPS-locked time (1 when there is none).
    pub fn unlocked_fraction(&self) -> f64 {
        let all = self.echoes_timed.saturating_add(self.echoes_untimed);
        if all == 0 || self.echoes_timed == 0 {
            1.0
        } else {
            (self.echoes_unlocked.saturating_add(self.echoes_untimed)) as f64 / all as f64
        }
    }
}

/// What a successful calibration reported (for the log; the result itself stays with the I/O
/// side until it is written).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSummary {
    /// Targets used in the adjustment.
    pub targets_used: usize,
    /// Residual RMS, m.
    pub residual_rms_m: f64,
}

/// Everything the core reacts to.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A navigation solution.
    Nav(NavSample),
    /// A link came up or went down.
    Link {
        /// Which link.
        link: Link,
        /// Whether it is up now.
        up: bool,
    },
    /// The scanner clock's state changed.
    ScannerClock(ScannerClock),
    /// The scanner data task accepted the recording of `scan`.
    RecordingArmed {
        /// The scan.
        scan: ScanId,
    },
    /// The recording of `scan` could not be armed or was lost (command not delivered, file not
    /// created, disk error, disconnect).
    RecordingFailed {
        /// The scan.
        scan: ScanId,
        /// What went wrong.
        error: ExternalError,
    },
    /// The scanner accepted the programmed scan and started measuring.
    ScanStarted {
        /// The scan.
        scan: ScanId,
    },
    /// The scanner's progress, percent of the programmed field of view.
    ScanProgress {
        /// The scan.
        scan: ScanId,
        /// 0 to 100.
        percent: f64,
    },
    /// The scanner reports the measurement finished (no longer busy).
    ScanMeasured {
        /// The scan.
        scan: ScanId,
    },
    /// The control exchange for `scan` failed.
    ScanControlFailed {
        /// The scan.
        scan: ScanId,
        /// What went wrong.
        error: ExternalError,
    },
    /// The frame of `scan` started arriving on the data stream.
    FrameStarted {
        /// The scan.
        scan: ScanId,
    },
    /// The frame of `scan` is complete and buffered.
    SceneComplete {
        /// The scan.
        scan: ScanId,
        /// What it holds.
        report: SceneReport,
    },
    /// The targets of the coarse panorama of `stop` were found and matched to the survey (or
    /// not).
    TargetsFound {
        /// The stop.
        stop: StopId,
        /// The matched targets and the surveyed ones not found, or why none could be.
        result: Result<CoarseResult, ExternalError>,
    },
    /// The calibration of `stop` finished.
    Calibrated {
        /// The stop.
        stop: StopId,
        /// Its summary, or why it was refused.
        result: Result<CalibrationSummary, ExternalError>,
    },
    /// The calibration file of `stop` was written (or not).
    CalibrationWritten {
        /// The stop.
        stop: StopId,
        /// Ok, or why not.
        result: Result<(), ExternalError>,
    },
    /// The free space of the disk the session is recorded on, as the daemon measured it (before
    /// a stop and after deleting old sessions). A scan is armed only when the last reading holds
    /// [`crate::AcquisitionConfig::min_free_bytes`]; without any reading the core does not
    /// check.
    DiskSpace {
        /// Free space available to the daemon, bytes.
        available_bytes: u64,
    },
    /// A deadline given by `poll_timeout` passed (or any wake-up: the core checks its deadlines
    /// on every event).
    Timer,
}
