//! The clock model: internal counter to PPS time, from the PPS sync records.
//!
//! Rule (`shared/reference/riegl-vz400-rxp.md` §10, reproduces RiVLib on the real file): with
//! the two most recent distinct accepted pulses `(sys0, pps0)`, `(sys1, pps1)` received before a
//! measurement, in stream order (causal),
//!
//! ```text
//! time = pps1 + (t - sys1) * (pps1 - pps0) / (sys1 - sys0)
//! ```
//!
//! i.e. piecewise linear with the drift measured from the edges, never the nominal unit alone.
//! On top of RiVLib's rule this model rejects a false pulse (implied drift beyond
//! [`ClockConfig::max_drift_ppm`], or changed by more than [`ClockConfig::max_drift_step_ppm`]
//! from the last interval), and bounds extrapolation after PPS loss: [`LockState::Holdover`] up
//! to [`ClockConfig::holdover_s`], then no time at all.

use crate::timetag::counter::{Ticks, FINE_PER_TICK};

/// Tolerances of the clock model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockConfig {
    /// A measurement is [`LockState::Locked`] while the newest accepted pulse is at most this
    /// old, s (the scanner's own flag uses 1.5 s; PPS records arrive up to ~0.33 s late).
    pub lock_timeout_s: f64,
    /// Beyond `lock_timeout_s` and up to this age of the newest pulse, time is extrapolated
    /// with the last drift and flagged [`LockState::Holdover`], s. Older: no time.
    pub holdover_s: f64,
    /// Largest accepted |rate / nominal - 1| of an interval between pulses, ppm.
    pub max_drift_ppm: f64,
    /// Largest accepted change of the drift from the previous interval, ppm.
    pub max_drift_step_ppm: f64,
}

impl Default for ClockConfig {
    fn default() -> Self {
        Self {
            lock_timeout_s: 1.5,
            holdover_s: 10.0,
            max_drift_ppm: 200.0,
            max_drift_step_ppm: 2.0,
        }
    }
}

/// How trustworthy a measurement's GPS time is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LockState {
    /// Timed from two consistent pulses, the newest recent.
    Locked,
    /// Extrapolated after PPS loss, within the holdover bound.
    Holdover,
    /// No GPS time (fewer than two pulses, or PPS lost beyond the holdover bound).
    Unlocked,
}

/// One PPS edge: the counter at the edge and the edge's label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PpsPulse {
    /// Internal counter at the edge, unwrapped.
    pub counter: Ticks,
    /// The edge's absolute time as carried: ns since the start of the label period (GPS week,
    /// or UTC day with external GGA); `pps_sync` carries ms, `pps_sync_hr` µs.
    pub label_ns: i64,
}

/// Why a pulse was not used.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Rejection {
    /// Label or counter did not advance from the reference pulse.
    NotLater {
        /// Label step, ns.
        label_step_ns: i64,
        /// Counter step, fine ticks.
        counter_step: i64,
    },
    /// Implied drift beyond [`ClockConfig::max_drift_ppm`].
    Drift {
        /// Implied drift, ppm.
        drift_ppm: f64,
    },
    /// Drift changed beyond [`ClockConfig::max_drift_step_ppm`] from the previous interval.
    DriftStep {
        /// Implied drift of the new interval, ppm.
        drift_ppm: f64,
        /// Drift of the previous interval, ppm.
        previous_ppm: f64,
    },
}

/// What the model did with a pulse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PpsVerdict {
    /// The first pulse: stored, no time yet.
    First,
    /// Consistent with the previous one: now the newest edge of the model.
    Accepted,
    /// The same pulse again (`pps_sync_ext` then `pps_sync`): counted once.
    Duplicate,
    /// Inconsistent with the previous accepted pulse; kept as a candidate only.
    Rejected(Rejection),
    /// Inconsistent with the previous accepted pulse but consistent with the last rejected
    /// candidate: the previous reference is dropped and the model restarts from the candidate
    /// pair (recovers from a false first pulse or a real drift change).
    Reanchored,
}

/// Counters of a [`ClockModel`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct ClockStats {
    /// Pulses offered, duplicates included.
    pub pulses: u64,
    /// Duplicates ignored.
    pub duplicates: u64,
    /// Pulses accepted (the first one included).
    pub accepted: u64,
    /// Pulses rejected as inconsistent.
    pub rejected: u64,
    /// Restarts from a candidate pair.
    pub reanchored: u64,
}

/// The PPS clock model (pure: time comes only from its inputs).
#[derive(Debug, Clone)]
pub struct ClockModel {
    config: ClockConfig,
    /// Nominal fine-tick length, ns.
    nominal_ns_per_fine: f64,
    /// Label period, ns (a week or a day); labels are unwrapped across it.
    period_ns: i64,
    label_offset_ns: i64,
    last_label_raw: Option<i64>,
    older: Option<PpsPulse>,
    newest: Option<PpsPulse>,
    candidate: Option<PpsPulse>,
    last_seen: Option<PpsPulse>,
    stats: ClockStats,
}

impl ClockModel {
    /// A model before any pulse. `time_unit_s`: nominal length of one 32-bit counter tick
    /// (`units.time_unit`), s; `period_ns`: period of the pulse labels (a GPS week or a UTC day).
    pub fn new(config: ClockConfig, time_unit_s: f64, period_ns: i64) -> Self {
        Self {
            config,
            nominal_ns_per_fine: time_unit_s * 1e9 / FINE_PER_TICK as f64,
            period_ns: period_ns.max(1),
            label_offset_ns: 0,
            last_label_raw: None,
            older: None,
            newest: None,
            candidate: None,
            last_seen: None,
            stats: ClockStats::default(),
        }
    }

    /// Replaces the nominal tick length (when the `units` packet is read), s.
    pub fn set_time_unit(&mut self, time_unit_s: f64) {
        self.nominal_ns_per_fine = time_unit_s * 1e9 / FINE_PER_TICK as f64;
    }

    /// Counters so far.
    pub fn stats(&self) -> ClockStats {
        self.stats
    }

    /// Drift of the current interval (rate / nominal - 1), ppm; `None` before two pulses.
    pub fn drift_ppm(&self) -> Option<f64> {
        let (a, b) = (self.older?, self.newest?);
        Some(self.drift_of(a, b))
    }

    /// Offers one pulse, in stream order.
    pub fn on_pps(&mut self, raw: PpsPulse) -> PpsVerdict {
        self.stats.pulses += 1;
        if self.last_seen == Some(raw) {
            self.stats.duplicates += 1;
            return PpsVerdict::Duplicate;
        }
        self.last_seen = Some(raw);
        let pulse = PpsPulse {
            counter: raw.counter,
            label_ns: self.unwrap_label(raw.label_ns),
        };
        let Some(newest) = self.newest else {
            self.newest = Some(pulse);
            self.stats.accepted += 1;
            return PpsVerdict::First;
        };
        let previous = self.older.map(|o| self.drift_of(o, newest));
        match self.check(newest, pulse, previous) {
            Ok(()) => {
                self.older = Some(newest);
                self.newest = Some(pulse);
                self.candidate = None;
                self.stats.accepted += 1;
                PpsVerdict::Accepted
            }
            Err(why) => {
                if let Some(c) = self.candidate {
                    if self.check(c, pulse, None).is_ok() {
                        self.older = Some(c);
                        self.newest = Some(pulse);
                        self.candidate = None;
                        self.stats.reanchored += 1;
                        return PpsVerdict::Reanchored;
                    }
                }
                self.candidate = Some(pulse);
                self.stats.rejected += 1;
                PpsVerdict::Rejected(why)
            }
        }
    }

    /// PPS time of an internal counter value: (ns since the start of the first pulse's label
    /// period, or `None`, and the lock state). Labels that rolled over a period boundary keep
    /// counting, so the value may exceed one period.
    pub fn tag(&self, t: Ticks) -> (Option<i64>, LockState) {
        let (Some(a), Some(b)) = (self.older, self.newest) else {
            return (None, LockState::Unlocked);
        };
        let since = (t.0 - b.counter.0) as f64;
        let age_s = (since * self.nominal_ns_per_fine * 1e-9).abs();
        let lock = if age_s <= self.config.lock_timeout_s {
            LockState::Locked
        } else if age_s <= self.config.holdover_s {
            LockState::Holdover
        } else {
            return (None, LockState::Unlocked);
        };
        let rate = (b.label_ns - a.label_ns) as f64 / (b.counter.0 - a.counter.0) as f64;
        (Some(b.label_ns + (since * rate).round() as i64), lock)
    }

    fn unwrap_label(&mut self, raw_ns: i64) -> i64 {
        if let Some(last) = self.last_label_raw {
            if raw_ns < last - self.period_ns / 2 {
                self.label_offset_ns += self.period_ns;
            } else if raw_ns > last + self.period_ns / 2 {
                self.label_offset_ns -= self.period_ns;
            }
        }
        self.last_label_raw = Some(raw_ns);
        raw_ns + self.label_offset_ns
    }

    fn drift_of(&self, a: PpsPulse, b: PpsPulse) -> f64 {
        let rate = (b.label_ns - a.label_ns) as f64 / (b.counter.0 - a.counter.0) as f64;
        (rate / self.nominal_ns_per_fine - 1.0) * 1e6
    }

    fn check(&self, a: PpsPulse, b: PpsPulse, previous_ppm: Option<f64>) -> Result<(), Rejection> {
        let label_step_ns = b.label_ns - a.label_ns;
        let counter_step = b.counter.0 - a.counter.0;
        if label_step_ns <= 0 || counter_step <= 0 {
            return Err(Rejection::NotLater {
                label_step_ns,
                counter_step,
            });
        }
        let drift_ppm = self.drift_of(a, b);
        if drift_ppm.is_nan() || drift_ppm.abs() > self.config.max_drift_ppm {
            return Err(Rejection::Drift { drift_ppm });
        }
        if let Some(previous_ppm) = previous_ppm {
            let step = (drift_ppm - previous_ppm).abs();
            if step.is_nan() || step > self.config.max_drift_step_ppm {
                return Err(Rejection::DriftStep {
                    drift_ppm,
                    previous_ppm,
                });
            }
        }
        Ok(())
    }
}
