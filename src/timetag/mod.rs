//! Scanner time-tagging: the internal counter (unwrapped) mapped to GPS time through the PPS
//! sync records. Pure: time comes only from the stream and the caller.
//!
//! - [`counter`]: the 32-bit / high-resolution counter as one unwrapped [`Ticks`] count;
//! - [`clock`]: the PPS clock model (causal, piecewise linear, drift from the edges, duplicate
//!   and false-pulse handling, lock / holdover / unlocked);
//! - [`label`]: what the PPS labels count (GPS week or UTC day) and how they become GPS time;
//! - [`TimeTagger`]: the three together, fed in stream order.
//!
//! Internal seconds (`f64`) are for display and differences only; GPS time is integer ns
//! ([`GpsTime`]).

pub mod clock;
pub mod counter;
pub mod label;

use onesite_core::{GpsTime, GpsTimeError};

pub use clock::{ClockConfig, ClockModel, ClockStats, LockState, PpsPulse, PpsVerdict, Rejection};
pub use counter::{CounterUnwrapper, Ticks};
pub use label::{gps_week_of_utc, unix_day_from_civil, TimeLabel};

/// Nanoseconds per millisecond (`pps_sync.pps` unit).
const NS_PER_MS: i64 = 1_000_000;
/// Nanoseconds per microsecond (`pps_sync_hr.pps` unit).
const NS_PER_US: i64 = 1_000;

/// The time of one measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeTag {
    /// Unwrapped internal counter.
    pub ticks: Ticks,
    /// Internal time, s since the counter epoch (RiVLib's unsynchronised time).
    pub internal_s: f64,
    /// GPS time, when the clock model can give one.
    pub gps: Option<GpsTime>,
    /// How trustworthy `gps` is.
    pub lock: LockState,
    /// Why `gps` is `None` although the clock model gave a label: the label with the
    /// [`TimeLabel`]'s week or day is outside the range of GPS time (a week from a bad POS
    /// peer, say); `lock` is then [`LockState::Unlocked`]. Callers count these.
    pub gps_error: Option<GpsTimeError>,
}

/// Unwrapper + clock model + label meaning, fed in stream order.
#[derive(Debug, Clone)]
pub struct TimeTagger {
    unwrapper: CounterUnwrapper,
    clock: ClockModel,
    label: TimeLabel,
    time_unit_s: f64,
}

impl TimeTagger {
    /// A tagger for a counter of nominal tick `time_unit_s` (s, `units.time_unit`) whose PPS
    /// labels mean `label`.
    pub fn new(config: ClockConfig, time_unit_s: f64, label: TimeLabel) -> Self {
        Self {
            unwrapper: CounterUnwrapper::new(),
            clock: ClockModel::new(config, time_unit_s, label.period_ns()),
            label,
            time_unit_s,
        }
    }

    /// Sets the nominal tick length when the stream's `units` packet is read, s; one no
    /// scanner has is counted and ignored ([`clock::ClockModel::set_time_unit`]).
    pub fn set_time_unit(&mut self, time_unit_s: f64) {
        if self.clock.set_time_unit(time_unit_s) {
            self.time_unit_s = time_unit_s;
        }
    }

    /// Nominal tick length, s.
    pub fn time_unit_s(&self) -> f64 {
        self.time_unit_s
    }

    /// The label meaning (to change the week once it is known, make a new tagger or use
    /// [`TimeTagger::set_label`]).
    pub fn label(&self) -> TimeLabel {
        self.label
    }

    /// Replaces the label meaning (e.g. once the week is known); the clock model is kept.
    pub fn set_label(&mut self, label: TimeLabel) {
        self.label = label;
    }

    /// The clock model (stats, drift).
    pub fn clock(&self) -> &ClockModel {
        &self.clock
    }

    /// Start of the counter period of the last value unwrapped, fine ticks: the `base` of
    /// [`TimeTagger::continuation`].
    pub(crate) fn period_start(&self) -> i64 {
        self.unwrapper.period_start()
    }

    /// What decides how this tagger tags what follows, as text to compare: counter values less
    /// `base` (a [`TimeTagger::period_start`]), so that taggers whose unwrapped counts differ by
    /// whole counter periods compare equal; no counters of what was seen. Two taggers with the
    /// same continuation give the same GPS times and lock states for the same later input.
    pub(crate) fn continuation(&self, base: i64) -> String {
        format!(
            "{:?} {:?} {} {}",
            self.unwrapper.last_less(base),
            self.label,
            self.time_unit_s.to_bits(),
            self.clock.continuation(base),
        )
    }

    /// This tagger's counters (clock model and unwrapper) become `earlier + (this one's -
    /// base)`: a stream decoded in two ranges, `base` being this tagger where its range began.
    pub(crate) fn join_stats(&mut self, earlier: &TimeTagger, base: &TimeTagger) {
        self.clock
            .join_stats(&earlier.clock.stats(), &base.clock.stats());
        self.unwrapper
            .join_stats(&earlier.unwrapper, &base.unwrapper);
    }

    /// Unwraps a 32-bit counter value.
    pub fn counter(&mut self, systime: u32) -> Ticks {
        self.unwrapper.unwrap_coarse(systime)
    }

    /// Unwraps a high-resolution counter value.
    pub fn counter_hr(&mut self, systime_hr: u64) -> Ticks {
        self.unwrapper.unwrap_hr(systime_hr)
    }

    /// A `pps_sync` / `pps_sync_ext` record: counter at the edge (32-bit) and the edge's label
    /// in ms (any 64-bit wire value: the ns label saturates at `i64::MAX`, which the clock
    /// model rejects as [`Rejection::LabelOutOfRange`]).
    pub fn on_pps_ms(&mut self, systime: u32, pps_ms: u64) -> PpsVerdict {
        let counter = self.counter(systime);
        self.clock.on_pps(PpsPulse {
            counter,
            label_ns: label_ns(pps_ms, NS_PER_MS),
        })
    }

    /// A `pps_sync_hr` / `pps_sync_hr_ext` record: high-resolution counter and label in µs
    /// (saturating as in [`TimeTagger::on_pps_ms`]).
    pub fn on_pps_hr_us(&mut self, systime_hr: u64, pps_us: u64) -> PpsVerdict {
        let counter = self.counter_hr(systime_hr);
        self.clock.on_pps(PpsPulse {
            counter,
            label_ns: label_ns(pps_us, NS_PER_US),
        })
    }

    /// The time of a measurement at `ticks` (already unwrapped, in stream order).
    #[inline]
    pub fn tag(&self, ticks: Ticks) -> TimeTag {
        let (label_ns, lock) = self.clock.tag(ticks);
        let internal_s = ticks.internal_s(self.time_unit_s);
        match label_ns.map(|ns| self.label.to_gps(ns)) {
            Some(Err(e)) => TimeTag {
                ticks,
                internal_s,
                gps: None,
                lock: LockState::Unlocked,
                gps_error: Some(e),
            },
            gps => TimeTag {
                ticks,
                internal_s,
                gps: gps.and_then(Result::ok),
                lock,
                gps_error: None,
            },
        }
    }
}

/// A wire label in `unit_ns` units as ns, saturating at `i64::MAX` (out of the clock model's
/// range, so rejected there and counted).
fn label_ns(value: u64, unit_ns: i64) -> i64 {
    i64::try_from(value)
        .unwrap_or(i64::MAX)
        .saturating_mul(unit_ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_labels_saturate_into_the_rejected_range() {
        assert_eq!(label_ns(u64::MAX, NS_PER_US), i64::MAX);
        assert_eq!(label_ns(1 << 62, NS_PER_US), i64::MAX);
        assert_eq!(
            label_ns(u64::from(u32::MAX), NS_PER_MS),
            4_294_967_295_000_000
        );
        assert_eq!(label_ns(7, NS_PER_US), 7_000);
    }
}
