//! Why a stop ended without a calibration: refused (the vehicle or the data did not meet the
//! method's conditions) or abandoned (something failed or took too long). Each carries the
//! numbers that caused it; `Display` is the sentence the edge shows.

use std::fmt;

use crate::event::{ExternalError, Link};

/// A stop whose data did not meet the method's conditions.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// The vehicle moved while the scanner scanned.
    MovedDuringScan {
        /// Speed seen, m/s.
        speed_m_s: f64,
        /// The resume-speed threshold, m/s.
        limit_m_s: f64,
    },
    /// The POS left full navigation during the scan.
    PosLeftNavigation {
        /// The alignment status seen (0 = full navigation).
        alignment: u8,
    },
    /// The scanner data link was down when the scan was due.
    ScannerNotConnected,
    /// Too many of the scene's echoes have no PPS-locked GPS time.
    SceneNotLocked {
        /// Fraction of the scene's echoes without a locked time.
        unlocked_fraction: f64,
        /// The configured limit.
        limit: f64,
        /// Echoes without any GPS time.
        untimed_echoes: u64,
    },
    /// The disk cannot hold the scan's expected recording (plus the configured reserve); the
    /// scan was not armed.
    DiskSpace {
        /// Free space the scan needs: its expected recording with margin, plus the reserve,
        /// bytes.
        needed_bytes: u64,
        /// Free space the daemon last measured on the session's disk, bytes.
        available_bytes: u64,
    },
    /// The calibration's own tests refused the stop (geometry, targets, POS quality).
    Calibration(ExternalError),
    /// The coarse panorama's targets could not be found or matched to the survey.
    CoarseScan(ExternalError),
    /// No target found in the coarse panorama could be given a fine window.
    NoFineWindows {
        /// Targets the coarse panorama found and matched.
        detected: usize,
        /// Surveyed targets it did not find.
        missing: usize,
    },
}

/// Bytes as the edge shows them: `12.3 GB`, `456 MB` (decimal units, three significant digits
/// at most).
fn bytes_text(b: u64) -> String {
    let (v, unit) = match b {
        0..=999_999 => (b as f64 / 1e3, "kB"),
        1_000_000..=999_999_999 => (b as f64 / 1e6, "MB"),
        _ => (b as f64 / 1e9, "GB"),
    };
    if v >= 100.0 {
        format!("{v:.0} {unit}")
    } else if v >= 10.0 {
        format!("{v:.1} {unit}")
    } else {
        format!("{v:.2} {unit}")
    }
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::MovedDuringScan {
                speed_m_s,
                limit_m_s,
            } => write!(
                f,
                "the vehicle moved during the scan ({speed_m_s:.2} m/s, limit {limit_m_s:.2} m/s)"
            ),
            Refusal::PosLeftNavigation { alignment } => write!(
                f,
                "the POS left full navigation during the scan (alignment status {alignment})"
            ),
            Refusal::ScannerNotConnected => {
                f.write_str("the scanner data link was down when the scan was due")
            }
            Refusal::SceneNotLocked {
                unlocked_fraction,
                limit,
                untimed_echoes,
            } => write!(
                f,
                "{:.4} % of the scene's echoes have no PPS-locked time (limit {:.4} %, {untimed_echoes} without any time)",
                unlocked_fraction * 100.0,
                limit * 100.0
            ),
            Refusal::DiskSpace {
                needed_bytes,
                available_bytes,
            } => write!(
                f,
                "the disk has {} free but the scan needs {} (its expected recording plus the reserve)",
                bytes_text(*available_bytes),
                bytes_text(*needed_bytes)
            ),
            Refusal::Calibration(e) => write!(f, "calibration refused: {e}"),
            Refusal::CoarseScan(e) => {
                write!(f, "the coarse panorama's targets could not be found: {e}")
            }
            Refusal::NoFineWindows { detected, missing } => write!(
                f,
                "none of the {detected} targets of the coarse panorama could be given a fine \
                 window ({missing} surveyed targets not found)"
            ),
        }
    }
}

/// A stop given up because something failed or a phase overran its deadline.
#[derive(Debug, Clone, PartialEq)]
pub enum Abandonment {
    /// The scan did not complete within its deadline.
    ScanDeadline {
        /// The deadline after the scan command, s of host time.
        deadline_s: f64,
        /// The scanner's last reported progress, percent (None: never reported).
        progress_percent: Option<f64>,
        /// Whether the frame had started arriving on the data stream.
        frame_started: bool,
    },
    /// The scanner said the measurement finished but the frame's end never arrived.
    SceneNeverCompleted {
        /// How long the core waited after the scanner's word, s.
        waited_s: f64,
    },
    /// The recording could not be armed or was lost.
    Recording(ExternalError),
    /// The scanner's control exchange failed.
    ScanControl(ExternalError),
    /// A link the scan needs went down during it.
    LinkLost {
        /// Which.
        link: Link,
    },
    /// No navigation solution for too long during the scan.
    NavSilent {
        /// Silence allowed, s of host time.
        limit_s: f64,
    },
    /// Finding the coarse panorama's targets did not finish in time.
    TargetSearchDeadline {
        /// The deadline, s.
        deadline_s: f64,
    },
    /// The calibration did not finish in time.
    CalibrationDeadline {
        /// The deadline, s.
        deadline_s: f64,
    },
    /// The calibration file could not be written.
    Write(ExternalError),
    /// Writing the calibration file did not finish in time.
    WriteDeadline {
        /// The deadline, s.
        deadline_s: f64,
    },
}

impl fmt::Display for Abandonment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Abandonment::ScanDeadline {
                deadline_s,
                progress_percent,
                frame_started,
            } => {
                write!(f, "the scan did not complete within its {deadline_s:.1} s deadline")?;
                match progress_percent {
                    Some(p) => write!(f, " (scanner at {p:.0} %")?,
                    None => write!(f, " (no progress reported")?,
                }
                if *frame_started {
                    f.write_str(", frame data arriving)")
                } else {
                    f.write_str(", no frame data)")
                }
            }
            Abandonment::SceneNeverCompleted { waited_s } => write!(
                f,
                "the scanner finished measuring but the frame's end did not arrive within {waited_s:.1} s"
            ),
            Abandonment::Recording(e) => write!(f, "the scan recording failed: {e}"),
            Abandonment::ScanControl(e) => write!(f, "the scanner control failed: {e}"),
            Abandonment::LinkLost { link } => write!(f, "the {link} link went down during the scan"),
            Abandonment::NavSilent { limit_s } => write!(
                f,
                "no POS navigation solution for {limit_s:.1} s during the scan"
            ),
            Abandonment::TargetSearchDeadline { deadline_s } => write!(
                f,
                "finding the coarse panorama's targets did not finish within {deadline_s:.0} s"
            ),
            Abandonment::CalibrationDeadline { deadline_s } => write!(
                f,
                "the calibration did not finish within {deadline_s:.0} s"
            ),
            Abandonment::Write(e) => write!(f, "the calibration file could not be written: {e}"),
            Abandonment::WriteDeadline { deadline_s } => write!(
                f,
                "writing the calibration file did not finish within {deadline_s:.0} s"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_space_is_one_sentence_in_decimal_units() {
        let r = Refusal::DiskSpace {
            needed_bytes: 2_600_000_000,
            available_bytes: 812_345_678,
        };
        assert_eq!(
            r.to_string(),
            "the disk has 812 MB free but the scan needs 2.60 GB (its expected recording plus the reserve)"
        );
        assert_eq!(bytes_text(999), "1.00 kB");
        assert_eq!(bytes_text(12_345_678_901), "12.3 GB");
    }
}
