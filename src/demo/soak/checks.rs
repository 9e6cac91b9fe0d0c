//! The soak's checks, each adding a [`SoakFailure`] per thing found wrong.

use std::path::{Path, PathBuf};

use onesite_acquisition::{Abandonment, Refusal, StopOutcome, StopRecord};

use super::StopLine;
use crate::calib::file::CalibrationFile;
use crate::daemon::drivers::meter::ByteBalance;

/// Largest growth of the peak resident set allowed between the two stops the memory check
/// compares, KiB (16 MiB).
pub const MEMORY_GROWTH_LIMIT_KIB: u64 = 16 * 1024;

/// Consistency asked of each calibration file's representations of the mounting.
const CONSISTENCY: f64 = 1e-9;

/// A soak check that failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SoakFailure {
    /// Something panicked during the run.
    #[error("{count} panics during the run")]
    Panicked {
        /// Panics counted.
        count: usize,
    },
    /// No stop was declared in a planned stop, or none of its stops ended.
    #[error("stop {stop}: the daemon declared no stop there, or it never ended")]
    StopNeverEnded {
        /// The planned stop (1-based).
        stop: usize,
    },
    /// More than one stop was declared in one planned stop.
    #[error("stop {stop}: the daemon declared {count} stops there")]
    SeveralStops {
        /// The planned stop.
        stop: usize,
        /// Stops that ended in it.
        count: usize,
    },
    /// `events.jsonl` does not log the stops as they ended.
    #[error(
        "events.jsonl logs {logged} stops with an outcome and reason where {ended} ended: {detail}"
    )]
    EventsDisagree {
        /// Stop lines logged in agreement.
        logged: usize,
        /// Stops that ended.
        ended: usize,
        /// The first disagreement.
        detail: String,
    },
    /// A link's bytes do not add up.
    #[error("{link}: {balance}: {difference} B unaccounted for")]
    Unbalanced {
        /// The link.
        link: String,
        /// Its counts.
        balance: ByteBalanceText,
        /// received - (decoded + discarded + dropped), B.
        difference: i128,
    },
    /// The peak resident set grew too much.
    #[error("peak resident memory grew {growth_kib} KiB from the end of stop {from_stop} to the end of stop {to_stop} (limit {limit_kib} KiB)")]
    MemoryGrowth {
        /// First stop compared.
        from_stop: usize,
        /// Last stop compared.
        to_stop: usize,
        /// Growth of VmHWM, KiB.
        growth_kib: u64,
        /// The limit, KiB.
        limit_kib: u64,
    },
    /// The memory could not be read at a stop the check needs.
    #[error("the resident memory could not be read at the end of stop {stop}")]
    MemoryUnknown {
        /// The stop.
        stop: usize,
    },
    /// A calibration file is not valid.
    #[error("{path}: {reason}")]
    InvalidCalibration {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The calibration files are not one per stop done.
    #[error("{files} calibration files (current and history/) for {done} stops done; stops done without a file: {missing}; files of no stop done: {extra}")]
    CalibrationsDisagree {
        /// Files found.
        files: usize,
        /// Stops done.
        done: usize,
        /// Done stops without a file, as a list.
        missing: String,
        /// Files that no done stop explains, as a list.
        extra: String,
    },
}

/// A byte balance as the failure's text shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ByteBalanceText(pub ByteBalance);

impl std::fmt::Display for ByteBalanceText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// `done`, `kept`, `refused` or `abandoned`.
pub fn outcome_name(o: &StopOutcome) -> &'static str {
    match o {
        StopOutcome::Done => "done",
        StopOutcome::Kept { .. } => "kept",
        StopOutcome::Refused(_) => "refused",
        StopOutcome::Abandoned(_) => "abandoned",
    }
}

/// The typed reason's name, e.g. `scene-not-locked`, `scan-deadline` (`-` for done and kept).
pub fn reason_kind(o: &StopOutcome) -> &'static str {
    match o {
        StopOutcome::Done | StopOutcome::Kept { .. } => "-",
        StopOutcome::Refused(r) => match r {
            Refusal::MovedDuringScan { .. } => "moved-during-scan",
            Refusal::PosLeftNavigation { .. } => "pos-left-navigation",
            Refusal::ScannerNotConnected => "scanner-not-connected",
            Refusal::SceneNotLocked { .. } => "scene-not-locked",
            Refusal::DiskSpace { .. } => "disk-space",
            Refusal::Calibration(_) => "calibration",
            Refusal::CoarseScan(_) => "coarse-scan",
            Refusal::NoFineWindows { .. } => "no-fine-windows",
        },
        StopOutcome::Abandoned(a) => match a {
            Abandonment::ScanDeadline { .. } => "scan-deadline",
            Abandonment::SceneNeverCompleted { .. } => "scene-never-completed",
            Abandonment::Recording(_) => "recording",
            Abandonment::ScanControl(_) => "scan-control",
            Abandonment::LinkLost { .. } => "link-lost",
            Abandonment::NavSilent { .. } => "nav-silent",
            Abandonment::TargetSearchDeadline { .. } => "target-search-deadline",
            Abandonment::CalibrationDeadline { .. } => "calibration-deadline",
            Abandonment::Write(_) => "write",
            Abandonment::WriteDeadline { .. } => "write-deadline",
        },
    }
}

/// Every planned stop ended exactly one daemon stop.
pub fn stops(lines: &[StopLine], failures: &mut Vec<SoakFailure>) {
    for l in lines {
        match l.daemon_stops {
            0 => failures.push(SoakFailure::StopNeverEnded { stop: l.plan.index }),
            1 => {}
            n => failures.push(SoakFailure::SeveralStops {
                stop: l.plan.index,
                count: n,
            }),
        }
    }
}

/// `events.jsonl` logs each ended stop, in order, with its outcome, and a reason sentence
/// for a refused or abandoned one (no Rust debug text).
pub fn events(path: &Path, ended: &[StopRecord], failures: &mut Vec<SoakFailure>) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let logged: Vec<serde_json::Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["event"] == "stop")
        .collect();
    let mut agree = 0;
    let mut detail = None;
    for (i, record) in ended.iter().enumerate() {
        let Some(v) = logged.get(i) else {
            detail.get_or_insert_with(|| format!("{} is not logged", record.stop));
            break;
        };
        let name = outcome_name(&record.outcome);
        let reason = v["reason"].as_str();
        let needs_reason = matches!(name, "refused" | "abandoned");
        let debug_text =
            reason.is_some_and(|r| r.contains("Some(") || r.contains("None") || r.contains(" { "));
        if v["stop"].as_u64() != Some(u64::from(record.stop.0))
            || v["outcome"].as_str() != Some(name)
            || (needs_reason && reason.is_none_or(|r| r.trim().is_empty()))
            || debug_text
        {
            detail.get_or_insert_with(|| format!("{} ended {name}, logged as {v}", record.stop));
            continue;
        }
        agree += 1;
    }
    if agree != ended.len() || logged.len() != ended.len() {
        failures.push(SoakFailure::EventsDisagree {
            logged: agree,
            ended: ended.len(),
            detail: detail.unwrap_or_else(|| format!("{} stop lines logged", logged.len())),
        });
    }
}

/// Every link's bytes add up.
pub fn links(links: &[(&'static str, ByteBalance)], failures: &mut Vec<SoakFailure>) {
    for (link, b) in links {
        if !b.balanced() {
            failures.push(SoakFailure::Unbalanced {
                link: (*link).to_owned(),
                balance: ByteBalanceText(*b),
                difference: b.difference(),
            });
        }
    }
}

/// The peak resident set grows at most [`MEMORY_GROWTH_LIMIT_KIB`] from the end of stop
/// `from_stop` to the end of the last stop (skipped when the soak has no later stop).
pub fn memory(lines: &[StopLine], from_stop: usize, failures: &mut Vec<SoakFailure>) {
    let (Some(first), Some(last)) = (lines.get(from_stop.saturating_sub(1)), lines.last()) else {
        return;
    };
    if first.plan.index >= last.plan.index {
        return;
    }
    let (Some(a), Some(b)) = (first.memory, last.memory) else {
        let stop = if first.memory.is_none() { first } else { last };
        failures.push(SoakFailure::MemoryUnknown {
            stop: stop.plan.index,
        });
        return;
    };
    let growth_kib = b.peak_kib.saturating_sub(a.peak_kib);
    if growth_kib > MEMORY_GROWTH_LIMIT_KIB {
        failures.push(SoakFailure::MemoryGrowth {
            from_stop: first.plan.index,
            to_stop: last.plan.index,
            growth_kib,
            limit_kib: MEMORY_GROWTH_LIMIT_KIB,
        });
    }
}

/// The current calibration file and each one in `history/` beside it are valid, and they are
/// one per stop done: each file's stop (by the GPS time of its scene, `start_ns` being the
/// simulation's start) is a stop that ended done, and every done stop has its file. Returns
/// the number of files read.
pub fn calibrations(
    current: &Path,
    lines: &[StopLine],
    start_ns: i64,
    failures: &mut Vec<SoakFailure>,
) -> usize {
    let mut files: Vec<PathBuf> = Vec::new();
    if current.exists() {
        files.push(current.to_owned());
    }
    let history = current.parent().unwrap_or(Path::new(".")).join("history");
    if let Ok(entries) = std::fs::read_dir(&history) {
        let mut h: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        h.sort();
        files.extend(h);
    }
    let mut of_stop: Vec<usize> = Vec::new();
    let mut extra: Vec<String> = Vec::new();
    for path in &files {
        let file = match CalibrationFile::read(path) {
            Ok(f) => f,
            Err(e) => {
                failures.push(SoakFailure::InvalidCalibration {
                    path: path.clone(),
                    reason: e.to_string(),
                });
                continue;
            }
        };
        if let Err(e) = file.check_consistency(CONSISTENCY) {
            failures.push(SoakFailure::InvalidCalibration {
                path: path.clone(),
                reason: e.to_string(),
            });
        }
        let stop = file.inputs.stops.first().and_then(|s| {
            let t = (i128::from(s.start_gps_ns) - i128::from(start_ns)) as f64 * 1e-9;
            lines
                .iter()
                .find(|l| t >= l.plan.from_s && t < l.plan.from_s + l.plan.duration_s)
                .map(|l| l.plan.index)
        });
        match stop {
            Some(i) => of_stop.push(i),
            None => extra.push(path.display().to_string()),
        }
    }
    let done: Vec<usize> = lines
        .iter()
        .filter(|l| matches!(l.outcome, Some(StopOutcome::Done)))
        .map(|l| l.plan.index)
        .collect();
    let mut sorted = of_stop.clone();
    sorted.sort_unstable();
    let mut missing: Vec<String> = Vec::new();
    for d in &done {
        match sorted.iter().position(|s| s == d) {
            Some(k) => {
                sorted.remove(k);
            }
            None => missing.push(d.to_string()),
        }
    }
    extra.extend(sorted.iter().map(|s| format!("stop {s}")));
    if !missing.is_empty() || !extra.is_empty() || files.len() != done.len() {
        let list = |v: &[String]| {
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.join(", ")
            }
        };
        failures.push(SoakFailure::CalibrationsDisagree {
            files: files.len(),
            done: done.len(),
            missing: list(&missing),
            extra: list(&extra),
        });
    }
    files.len()
}
