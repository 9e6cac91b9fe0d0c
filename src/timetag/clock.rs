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

use onesite_core::time::MAX_CARRY_NS;
use onesite_rxp::framer::joined_count;

use crate::timetag::counter::{Ticks, FINE_PER_TICK};

/// Largest |label| (after unwrapping across label periods) the model accepts, ns: 250 GPS
/// weeks ([`MAX_CARRY_NS`], about 4.8 years). A pulse whose label is beyond it (a 64-bit
/// `pps_sync_hr` value from a bad peer, or wraps accumulated by false pulses) is rejected with
/// [`Rejection::LabelOutOfRange`], so every later difference and sum stays inside `i64`, and
/// [`super::TimeLabel::to_gps`] of any accepted label with a week up to
/// [`onesite_core::time::MAX_WEEK`] fits.
pub const MAX_LABEL_NS: i64 = MAX_CARRY_NS;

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
    /// The label, unwrapped, is beyond ±[`MAX_LABEL_NS`] (or could not be unwrapped without
    /// overflow). The pulse is not used at all: not a reference, not a candidate, and the
    /// label unwrapping is left as it was.
    LabelOutOfRange {
        /// The label as carried, ns (saturated at `i64::MAX` when the wire value was larger).
        label_ns: i64,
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
    /// Pulses rejected because their label was out of range ([`Rejection::LabelOutOfRange`];
    /// also counted in `rejected`).
    pub out_of_range: u64,
    /// `units` packets whose time unit no scanner has (not finite, or outside
    /// [`TIME_UNIT_RANGE_S`]); the previous unit is kept.
    pub bad_time_units: u64,
}

/// The tick lengths a `units` packet may give, s (the VZ-400's is tens of ns; a zero or
/// subnormal unit would make every echo's age 0 and so locked forever).
pub const TIME_UNIT_RANGE_S: std::ops::RangeInclusive<f64> = 1e-12..=1e-3;

/// The PPS clock model (pure: time comes only from its inputs).
#[derive(Debug, Clone)]
pub struct ClockModel {
    config: ClockConfig,
    /// Nominal fine-tick length, ns.
    nominal_ns_per_fine: f64,
    /// Label period, ns (a week or a day); labels are unwrapped across it.
    period_ns: i64,
    /// What was added to the newest accepted pulse's raw label to unwrap it, ns.
    label_offset_ns: i64,
    older: Option<PpsPulse>,
    newest: Option<PpsPulse>,
    /// `rate(older, newest)` once both are there (computed once per pulse, not per tag).
    rate: f64,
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
            older: None,
            newest: None,
            rate: f64::NAN,
            candidate: None,
            last_seen: None,
            stats: ClockStats::default(),
        }
    }

    /// Replaces the nominal tick length (when the `units` packet is read), s; a length outside
    /// [`TIME_UNIT_RANGE_S`], or more than `max_drift_ppm` from the tick the pulses measured, is
    /// counted in [`ClockStats::bad_time_units`] and ignored. Whether it was taken.
    pub fn set_time_unit(&mut self, time_unit_s: f64) -> bool {
        if !TIME_UNIT_RANGE_S.contains(&time_unit_s) {
            self.stats.bad_time_units += 1;
            return false;
        }
        let nominal = time_unit_s * 1e9 / FINE_PER_TICK as f64;
        // Once the pulses have measured the tick, a unit that contradicts them beyond the
        // drift limit is refused: the ages of the echoes are reckoned with it (a unit 64,000
        // times too small kept echoes locked for a day on a stale pulse).
        if self.rate.is_finite()
            && ((self.rate / nominal - 1.0) * 1e6).abs() > self.config.max_drift_ppm
        {
            self.stats.bad_time_units += 1;
            return false;
        }
        self.nominal_ns_per_fine = nominal;
        true
    }

    /// Counters so far.
    pub fn stats(&self) -> ClockStats {
        self.stats
    }

    /// What decides how this model tags and judges what follows, as text to compare: its
    /// pulses with their counters less `base` (so that two models whose counters differ by a
    /// whole number of counter periods compare equal), without the counters of
    /// [`ClockStats`] (they only grow).
    pub(crate) fn continuation(&self, base: i64) -> String {
        let mut m = self.clone();
        m.stats = ClockStats::default();
        for p in [
            &mut m.older,
            &mut m.newest,
            &mut m.candidate,
            &mut m.last_seen,
        ]
        .into_iter()
        .flatten()
        {
            p.counter.0 = p.counter.0.wrapping_sub(base);
        }
        format!("{m:?}")
    }

    /// This model's counters become `earlier + (this one's - base)` (a stream decoded in two
    /// ranges; `base`: this model's counters where its own range began).
    pub(crate) fn join_stats(&mut self, earlier: &ClockStats, base: &ClockStats) {
        let ClockStats {
            pulses,
            duplicates,
            accepted,
            rejected,
            reanchored,
            out_of_range,
            bad_time_units,
        } = self.stats;
        let since = |now: u64, then: u64, before: u64| joined_count(before, now, then);
        self.stats = ClockStats {
            pulses: since(pulses, base.pulses, earlier.pulses),
            duplicates: since(duplicates, base.duplicates, earlier.duplicates),
            accepted: since(accepted, base.accepted, earlier.accepted),
            rejected: since(rejected, base.rejected, earlier.rejected),
            reanchored: since(reanchored, base.reanchored, earlier.reanchored),
            out_of_range: since(out_of_range, base.out_of_range, earlier.out_of_range),
            bad_time_units: since(bad_time_units, base.bad_time_units, earlier.bad_time_units),
        };
    }

    /// What was added to the newest accepted pulse's raw label to unwrap it across label
    /// periods, ns (a multiple of the period: one week after a week rollover of `pps_sync`
    /// labels).
    pub fn label_offset_ns(&self) -> i64 {
        self.label_offset_ns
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
        let Some(label_ns) = self.unwrap_label(raw.label_ns) else {
            self.stats.rejected += 1;
            self.stats.out_of_range += 1;
            return PpsVerdict::Rejected(Rejection::LabelOutOfRange {
                label_ns: raw.label_ns,
            });
        };
        let pulse = PpsPulse {
            counter: raw.counter,
            label_ns,
        };
        let offset_ns = label_ns - raw.label_ns;
        let Some(newest) = self.newest else {
            self.newest = Some(pulse);
            self.label_offset_ns = offset_ns;
            self.stats.accepted += 1;
            return PpsVerdict::First;
        };
        let previous = self.older.map(|o| self.drift_of(o, newest));
        match self.check(newest, pulse, previous) {
            Ok(()) => {
                self.older = Some(newest);
                self.newest = Some(pulse);
                self.label_offset_ns = offset_ns;
                self.rate = Self::rate(newest, pulse);
                self.candidate = None;
                self.stats.accepted += 1;
                PpsVerdict::Accepted
            }
            Err(why) => {
                if let Some(c) = self.candidate {
                    if self.check(c, pulse, None).is_ok() {
                        self.older = Some(c);
                        self.newest = Some(pulse);
                        self.label_offset_ns = offset_ns;
                        self.rate = Self::rate(c, pulse);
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
        // Counters far apart (a restarted unwrapping) cannot be timed: no time.
        let Some(since) = t.0.checked_sub(b.counter.0) else {
            return (None, LockState::Unlocked);
        };
        let since = since as f64;
        let age_s = (since * self.nominal_ns_per_fine * 1e-9).abs();
        let lock = if age_s <= self.config.lock_timeout_s {
            LockState::Locked
        } else if age_s <= self.config.holdover_s {
            LockState::Holdover
        } else {
            return (None, LockState::Unlocked);
        };
        debug_assert_eq!(self.rate.to_bits(), Self::rate(a, b).to_bits());
        let rate = self.rate;
        // Accepted labels are within ±MAX_LABEL_NS and the age within the holdover bound, so
        // this stays far inside i64; checked all the same (an absurd holdover setting).
        let label = b.label_ns.checked_add(round_to_i64(since * rate));
        match label {
            Some(l) if l.unsigned_abs() <= MAX_LABEL_NS as u64 => (Some(l), lock),
            _ => (None, LockState::Unlocked),
        }
    }

    /// The label unwrapped across label periods: within half a period of the newest accepted
    /// pulse's (not of the last pulse seen: rejected pulses with false labels must not walk
    /// the unwrapping, as two could by a week); `None` when it, or the arithmetic, falls
    /// outside ±[`MAX_LABEL_NS`].
    fn unwrap_label(&self, raw_ns: i64) -> Option<i64> {
        if raw_ns.unsigned_abs() > MAX_LABEL_NS as u64 {
            return None;
        }
        let mut offset = self.label_offset_ns;
        if let Some(newest) = self.newest {
            let half = self.period_ns / 2;
            let label = raw_ns.checked_add(offset)?;
            if label < newest.label_ns.saturating_sub(half) {
                offset = offset.checked_add(self.period_ns)?;
            } else if label > newest.label_ns.saturating_add(half) {
                offset = offset.checked_sub(self.period_ns)?;
            }
        }
        let label = raw_ns.checked_add(offset)?;
        if label.unsigned_abs() > MAX_LABEL_NS as u64 {
            return None;
        }
        Some(label)
    }

    /// Label ns per fine tick between two pulses (differences saturate: the pulses' labels are
    /// bounded, the counters need not be).
    fn rate(a: PpsPulse, b: PpsPulse) -> f64 {
        b.label_ns.saturating_sub(a.label_ns) as f64
            / b.counter.0.saturating_sub(a.counter.0) as f64
    }

    fn drift_of(&self, a: PpsPulse, b: PpsPulse) -> f64 {
        (Self::rate(a, b) / self.nominal_ns_per_fine - 1.0) * 1e6
    }

    fn check(&self, a: PpsPulse, b: PpsPulse, previous_ppm: Option<f64>) -> Result<(), Rejection> {
        let label_step_ns = b.label_ns.saturating_sub(a.label_ns);
        let counter_step = b.counter.0.saturating_sub(a.counter.0);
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

/// `x.round() as i64` (half away from zero, saturating, NaN to 0) without the software `round`
/// a baseline x86-64 build calls (no SSE4.1): the fraction `x - trunc(x)` is exact in f64.
#[inline]
fn round_to_i64(x: f64) -> i64 {
    // 2^52: from here on every f64 is an integer (and the cast saturates beyond i64).
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x as i64;
    }
    let t = x as i64;
    let frac = x - t as f64;
    if frac >= 0.5 {
        t + 1
    } else if frac <= -0.5 {
        t - 1
    } else {
        t
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn round_to_i64_is_round_then_cast() {
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9.3e18,
            -9.3e18,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push(f64::from_bits(x));
            values.push((x >> 11) as f64 / 1024.0 - 4.0e12);
            values.push(((x >> 40) as f64 + 0.5) * if x & 1 == 0 { 1.0 } else { -1.0 });
        }
        for v in values {
            assert_eq!(round_to_i64(v), v.round() as i64, "{v:e}");
        }
    }
    use super::*;
    use onesite_core::time::NS_PER_WEEK;

    /// A 1 s pulse train on a nominal 128 ns counter (fine ticks: 1 s = 1e9 / 128 * 65536).
    const FINE_PER_S: i64 = 1_000_000_000 / 128 * FINE_PER_TICK;

    fn model() -> ClockModel {
        ClockModel::new(ClockConfig::default(), 128e-9, NS_PER_WEEK)
    }

    fn pulse(counter: i64, label_ns: i64) -> PpsPulse {
        PpsPulse {
            counter: Ticks(counter),
            label_ns,
        }
    }

    #[test]
    fn labels_at_the_i64_extremes_are_rejected_and_counted() {
        let mut m = model();
        assert_eq!(m.on_pps(pulse(0, 1_000_000_000)), PpsVerdict::First);
        for label in [i64::MAX, i64::MIN, MAX_LABEL_NS + 1, -MAX_LABEL_NS - 1] {
            assert_eq!(
                m.on_pps(pulse(FINE_PER_S, label)),
                PpsVerdict::Rejected(Rejection::LabelOutOfRange { label_ns: label })
            );
        }
        assert_eq!(m.stats().out_of_range, 4);
        assert_eq!(m.stats().rejected, 4);
        // The model is untouched: the next good pulse locks.
        assert_eq!(
            m.on_pps(pulse(FINE_PER_S, 2_000_000_000)),
            PpsVerdict::Accepted
        );
        let (label, lock) = m.tag(Ticks(FINE_PER_S + FINE_PER_S / 2));
        assert_eq!(lock, LockState::Locked);
        assert_eq!(label, Some(2_500_000_000));
    }

    #[test]
    fn label_wraps_cannot_accumulate_past_the_range() {
        // Pairs of pulses consistent with each other, each pair's raw labels 0.6 of a period
        // after the last pair's: every pair reanchors the model 0.4 of a period back, the
        // offset walking down by a week each time. It stops at MAX_LABEL_NS instead of
        // overflowing.
        let mut m = model();
        let mut raw = 0_i64;
        let mut last = None;
        'pairs: for k in 0..2_000_i64 {
            raw = (raw + NS_PER_WEEK * 3 / 5) % NS_PER_WEEK;
            for j in 0..2 {
                let verdict = m.on_pps(pulse((2 * k + j) * FINE_PER_S, raw + j * 1_000_000_000));
                if let PpsVerdict::Rejected(Rejection::LabelOutOfRange { .. }) = verdict {
                    last = Some(k);
                    break 'pairs;
                }
            }
        }
        assert!(last.is_some(), "the offset never reached the bound");
        assert_eq!(m.stats().out_of_range, 1);
        assert!(m.stats().reanchored > 100, "{:?}", m.stats());
    }

    /// Two false pulses whose labels step by 0.4 of a period each, then the true ones: the
    /// true pulses are accepted at once with the week they had (before, each rejected pulse
    /// moved the unwrapping reference, and the true pulses came back a week late, locked).
    #[test]
    fn rejected_pulses_do_not_walk_the_label_unwrapping() {
        let s = 1_000_000_000_i64;
        let mut m = model();
        assert_eq!(m.on_pps(pulse(0, 100 * s)), PpsVerdict::First);
        assert_eq!(m.on_pps(pulse(FINE_PER_S, 101 * s)), PpsVerdict::Accepted);
        assert!(matches!(
            m.on_pps(pulse(2 * FINE_PER_S, 242_021 * s)),
            PpsVerdict::Rejected(_)
        ));
        assert!(matches!(
            m.on_pps(pulse(3 * FINE_PER_S, 483_941 * s)),
            PpsVerdict::Rejected(_)
        ));
        assert_eq!(
            m.on_pps(pulse(4 * FINE_PER_S, 104 * s)),
            PpsVerdict::Accepted
        );
        assert_eq!(
            m.on_pps(pulse(5 * FINE_PER_S, 105 * s)),
            PpsVerdict::Accepted
        );
        assert_eq!(m.label_offset_ns(), 0);
        assert_eq!(m.tag(Ticks(5 * FINE_PER_S)).0, Some(105 * s));
        // A true week rollover still unwraps forward.
        let mut m = model();
        let end = NS_PER_WEEK - s;
        assert_eq!(m.on_pps(pulse(0, end - s)), PpsVerdict::First);
        assert_eq!(m.on_pps(pulse(FINE_PER_S, end)), PpsVerdict::Accepted);
        assert_eq!(m.on_pps(pulse(2 * FINE_PER_S, 0)), PpsVerdict::Accepted);
        assert_eq!(m.label_offset_ns(), NS_PER_WEEK);
        assert_eq!(m.tag(Ticks(2 * FINE_PER_S)).0, Some(NS_PER_WEEK));
    }

    #[test]
    fn counters_far_apart_give_no_time_instead_of_overflowing() {
        let mut m = model();
        m.on_pps(pulse(i64::MAX - 2 * FINE_PER_S, 1_000_000_000));
        m.on_pps(pulse(i64::MAX - FINE_PER_S, 2_000_000_000));
        assert_eq!(m.tag(Ticks(i64::MIN)), (None, LockState::Unlocked));
        assert_eq!(m.tag(Ticks(i64::MAX)).1, LockState::Locked);
        // A pulse whose counter is i64::MIN away: not later, rejected.
        assert!(matches!(
            m.on_pps(pulse(i64::MIN, 3_000_000_000)),
            PpsVerdict::Rejected(Rejection::NotLater { .. })
        ));
    }
}
