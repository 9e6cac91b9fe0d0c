//! What the time model reports: the UTC second of an edge, per-edge fixes, the offset
//! statistics, the status with its reasons, and counters.

use crate::date::{Date, SECONDS_PER_DAY};

/// A UTC second: the date when known and the second of the day (0..=86399).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UtcSecond {
    /// UTC date; `None` when only GGA (time of day) named the second.
    pub date: Option<Date>,
    /// Seconds since 00:00:00 UTC.
    pub second_of_day: u32,
}

impl UtcSecond {
    /// Seconds since 1970-01-01T00:00:00 UTC (without leap seconds, as Unix time counts),
    /// or `None` without a date.
    pub fn unix_seconds(&self) -> Option<i64> {
        self.date
            .map(|d| d.days_since_unix_epoch() * SECONDS_PER_DAY + i64::from(self.second_of_day))
    }
}

impl std::fmt::Display for UtcSecond {
    /// `2026-12-17 01:06:11 UTC`, or `01:06:11 UTC (no date)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.second_of_day;
        if let Some(d) = self.date {
            write!(f, "{d} ")?;
        }
        write!(f, "{:02}:{:02}:{:02} UTC", s / 3600, s / 60 % 60, s % 60)?;
        if self.date.is_none() {
            f.write_str(" (no date)")?;
        }
        Ok(())
    }
}

/// Why the model refuses to lock, with the numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Inconsistency {
    /// Edge interval is not a whole number of seconds (false or extra edge, host clock step).
    #[error("edge interval {interval_ns} ns is {deviation_ns} ns from a whole second (tolerance {tolerance_ns} ns)")]
    EdgeInterval {
        /// Interval from the last good edge, ns.
        interval_ns: i64,
        /// Distance from the nearest whole number of seconds (or from 1 s when shorter), ns.
        deviation_ns: i64,
        /// The configured tolerance, ns.
        tolerance_ns: i64,
    },
    /// The named second did not advance with the edges.
    #[error("edges {edge_step_s} s apart but the sentences' second advanced by {label_step_s} s")]
    SecondStep {
        /// Whole seconds between the two labelled edges.
        edge_step_s: i64,
        /// Advance of the named second (modulo one day when a date is missing).
        label_step_s: i64,
    },
    /// Two sentences for the same edge name different seconds or dates.
    #[error("sentences for one edge disagree: {first} vs {second}")]
    SentencesDisagree {
        /// What the first sentence named.
        first: UtcSecond,
        /// What a later sentence named.
        second: UtcSecond,
    },
    /// The offset left the trend of the recent window.
    #[error("offset jumped {jump_ns} ns from the trend (tolerance {tolerance_ns} ns)")]
    OffsetJump {
        /// New offset minus predicted offset, ns.
        jump_ns: i64,
        /// The configured tolerance, ns.
        tolerance_ns: i64,
    },
}

/// Host clock offset from GNSS UTC over the recent window of consistent edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetStats {
    /// Edges in the window.
    pub samples: usize,
    /// GNSS UTC (Unix ns) minus host time at the latest edge, ns.
    pub offset_ns: i64,
    /// Slope of the offset over host time, parts per billion (a host clock running fast
    /// makes it negative). 0 with fewer than 2 samples.
    pub drift_ppb: f64,
    /// Standard deviation of the offsets about the fitted line (n - 2 degrees of freedom),
    /// ns. 0 with fewer than 3 samples.
    pub jitter_rms_ns: f64,
    /// Largest absolute residual about the fitted line, ns.
    pub jitter_max_abs_ns: f64,
}

/// The model's verdict at a given host time.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeStatus {
    /// No PPS edge within [`TimeModelConfig::pps_timeout_ns`](crate::TimeModelConfig::pps_timeout_ns).
    NoPps {
        /// Host time of the last edge ever seen.
        last_edge_host_ns: Option<i64>,
    },
    /// The latest settled edges had no sentence naming them.
    NoTimeSentence {
        /// Consecutive settled edges without a sentence.
        unlabelled_edges: u32,
    },
    /// Checks failed recently; see the reason.
    Inconsistent {
        /// The latest failure.
        reason: Inconsistency,
        /// Consistent edges since, out of [`TimeModelConfig::min_consistent_edges`](crate::TimeModelConfig::min_consistent_edges).
        consistent_edges: u32,
    },
    /// Edges and sentences agree but not for long enough yet.
    Acquiring {
        /// Consecutive consistent edges so far.
        consistent_edges: u32,
        /// Needed for a lock.
        needed: u32,
    },
    /// Time of day is consistent but no sentence gives the date (GGA only).
    NoDate {
        /// Second of day of the latest labelled edge.
        second_of_day: u32,
    },
    /// Consistent edges with a date: the host clock's offset is known.
    Locked(Lock),
}

impl std::fmt::Display for TimeStatus {
    /// A few words for the status line, e.g. `locked`, `acquiring (3 of 5 edges)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoPps {
                last_edge_host_ns: None,
            } => f.write_str("no PPS edge yet"),
            Self::NoPps { .. } => f.write_str("PPS lost"),
            Self::NoTimeSentence { unlabelled_edges } => {
                write!(f, "no time sentence for {unlabelled_edges} edges")
            }
            Self::Inconsistent {
                reason,
                consistent_edges,
            } => write!(
                f,
                "inconsistent ({reason}; {consistent_edges} consistent edges since)"
            ),
            Self::Acquiring {
                consistent_edges,
                needed,
            } => write!(f, "acquiring ({consistent_edges} of {needed} edges)"),
            Self::NoDate { .. } => f.write_str("no date (time of day only)"),
            Self::Locked(_) => f.write_str("locked"),
        }
    }
}

/// What a lock knows.
#[derive(Debug, Clone, PartialEq)]
pub struct Lock {
    /// Host time of the latest labelled edge, ns.
    pub edge_host_ns: i64,
    /// Its UTC second (with date).
    pub utc: UtcSecond,
    /// Its UTC as Unix seconds.
    pub unix_seconds: i64,
    /// Offset statistics.
    pub offset: OffsetStats,
}

/// One settled, labelled edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeFix {
    /// Host time of the edge, ns.
    pub edge_host_ns: i64,
    /// The UTC second the edge starts.
    pub utc: UtcSecond,
    /// GNSS UTC (Unix ns) minus host time, ns; `None` without a date.
    pub offset_ns: Option<i64>,
    /// Whether the edge passed every check.
    pub consistent: bool,
}

/// Counters of the model's inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TimeModelStats {
    /// Edges received.
    pub edges: u64,
    /// Edges settled with at least one sentence.
    pub labelled_edges: u64,
    /// Edges settled without a sentence.
    pub unlabelled_edges: u64,
    /// Edges dropped: delivered after a later edge had settled, or beyond the 64 pending.
    pub late_edges: u64,
    /// Labelling sentences no edge claimed.
    pub orphan_sentences: u64,
    /// Sentences without a time, off the whole second, or without a valid fix (ignored).
    pub ignored_sentences: u64,
    /// Settled edges that failed a check.
    pub inconsistencies: u64,
}
