//! The scanner's free-running internal counter ("systime"), unwrapped.
//!
//! The stream carries the counter two ways (`shared/reference/riegl-vz400-rxp.md` §4.2, §10):
//! 32-bit in `units.time_unit` (about 128.6 ns, wraps every ~552 s), and as a 64-bit
//! high-resolution value in `units.time_unit_hi_prec` = `time_unit / 65536`. Both count the same
//! clock, so this module keeps one unwrapped count in *fine* ticks (the high-resolution LSB): a
//! 32-bit value `c` is `c << 16` fine ticks, and both wrap together modulo 2^48 fine ticks.

/// Bits of the high-resolution counter below the 32-bit counter's LSB.
pub const FINE_BITS: u32 = 16;
/// Fine ticks per 32-bit counter tick.
pub const FINE_PER_TICK: i64 = 1 << FINE_BITS;
/// Period of the counter in fine ticks: the 32-bit counter's 2^32 ticks.
pub const COUNTER_MODULUS: i64 = 1 << (32 + FINE_BITS);

/// An unwrapped internal-counter value in fine ticks (`time_unit / 65536` each) since the
/// first counter value's epoch (power-on of the scanner for a whole stream).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Ticks(pub i64);

impl Ticks {
    /// From an already unwrapped 32-bit-counter count.
    pub const fn from_coarse(ticks: i64) -> Self {
        Self(ticks * FINE_PER_TICK)
    }

    /// Whole 32-bit-counter ticks (the fine fraction dropped, rounding down).
    pub const fn coarse(self) -> i64 {
        self.0 >> FINE_BITS
    }

    /// Internal time in seconds, RiVLib's rule for unsynchronised points: whole 32-bit ticks
    /// times `time_unit_s` (the fine fraction is dropped; keeping it is 21 ns late on the
    /// published point of the real file).
    pub fn internal_s(self, time_unit_s: f64) -> f64 {
        self.coarse() as f64 * time_unit_s
    }

    /// `self - earlier` in nominal seconds (fine resolution), for differences only.
    pub fn seconds_since(self, earlier: Ticks, time_unit_s: f64) -> f64 {
        (self.0 - earlier.0) as f64 * time_unit_s / FINE_PER_TICK as f64
    }
}

/// Unwraps counter values in arrival order: each value is placed within half a period
/// (~276 s) of the previous one, so a wrap-around moves forward and small backward steps
/// (PPS records arrive after later shots) stay in the same period.
#[derive(Debug, Clone, Default)]
pub struct CounterUnwrapper {
    last: Option<i64>,
    wraps: u64,
    restarts: u64,
}

impl CounterUnwrapper {
    /// An unwrapper before the first value.
    pub fn new() -> Self {
        Self::default()
    }

    /// Unwraps a 32-bit counter value (`time_unit` ticks).
    pub fn unwrap_coarse(&mut self, raw: u32) -> Ticks {
        self.unwrap_fine(i64::from(raw) << FINE_BITS)
    }

    /// Unwraps a high-resolution counter value (`time_unit_hi_prec` ticks); bits above the
    /// 32-bit counter's range are ignored, as RiVLib does.
    pub fn unwrap_hr(&mut self, raw: u64) -> Ticks {
        self.unwrap_fine((raw & (COUNTER_MODULUS as u64 - 1)) as i64)
    }

    /// How many times the unwrapped count crossed a period boundary (in either direction).
    pub fn wraps(&self) -> u64 {
        self.wraps
    }

    /// How many times the unwrapped count would have left `i64` (about 2^16 periods, 9
    /// years of scanning, or a crafted stream stepping by half periods) and restarted from the
    /// raw value; times across a restart are not comparable (the clock model re-anchors).
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Start of the counter period the last value is in, fine ticks (0 before any value):
    /// two unwrappers that unwrap alike less a whole number of periods differ by as much here.
    pub(crate) fn period_start(&self) -> i64 {
        self.last
            .map_or(0, |l| l.wrapping_sub(l.rem_euclid(COUNTER_MODULUS)))
    }

    /// The last value less `base` (what decides how later values unwrap).
    pub(crate) fn last_less(&self, base: i64) -> Option<i64> {
        self.last.map(|l| l.wrapping_sub(base))
    }

    /// This unwrapper's counts become `earlier + (this one's - base)` (see
    /// [`crate::timetag::TimeTagger::join_stats`]).
    pub(crate) fn join_stats(&mut self, earlier: &Self, base: &Self) {
        self.wraps = earlier.wraps + self.wraps.saturating_sub(base.wraps);
        self.restarts = earlier.restarts + self.restarts.saturating_sub(base.restarts);
    }

    fn unwrap_fine(&mut self, value: i64) -> Ticks {
        let unwrapped = match self.last {
            None => value,
            Some(last) => {
                // `value` is in [0, modulus): reduce `last` first so nothing overflows.
                let step = (value - last.rem_euclid(COUNTER_MODULUS)).rem_euclid(COUNTER_MODULUS);
                let step = if step >= COUNTER_MODULUS / 2 {
                    step - COUNTER_MODULUS
                } else {
                    step
                };
                match last.checked_add(step) {
                    Some(next) => {
                        if next.div_euclid(COUNTER_MODULUS) != last.div_euclid(COUNTER_MODULUS) {
                            self.wraps += 1;
                        }
                        next
                    }
                    None => {
                        self.restarts += 1;
                        value
                    }
                }
            }
        };
        self.last = Some(unwrapped);
        Ticks(unwrapped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_forward_and_tolerates_small_backward_steps() {
        let mut u = CounterUnwrapper::new();
        assert_eq!(
            u.unwrap_coarse(u32::MAX - 10),
            Ticks::from_coarse(i64::from(u32::MAX) - 10)
        );
        let after = u.unwrap_coarse(5);
        assert_eq!(after, Ticks::from_coarse(i64::from(u32::MAX) + 6));
        assert_eq!(u.wraps(), 1);
        // A PPS record for an edge just before the wrap, arriving after the wrap.
        let back = u.unwrap_coarse(u32::MAX - 2);
        assert_eq!(back, Ticks::from_coarse(i64::from(u32::MAX) - 2));
        // Forward again: same period as `after`.
        assert_eq!(
            u.unwrap_coarse(100),
            Ticks::from_coarse(i64::from(u32::MAX) + 101)
        );
    }

    #[test]
    fn hr_and_coarse_share_one_count() {
        let mut u = CounterUnwrapper::new();
        let hr = u.unwrap_hr((1_000u64 << 16) + 123);
        let coarse = u.unwrap_coarse(1_000);
        assert_eq!(hr.coarse(), coarse.coarse());
        assert_eq!(hr.0 - coarse.0, 123);
        // Bits above 48 are ignored.
        assert_eq!(
            u.unwrap_hr((1u64 << 48) + (1_001u64 << 16)),
            Ticks::from_coarse(1_001)
        );
    }

    #[test]
    fn unwrapping_restarts_instead_of_overflowing() {
        // Backward half-period steps from 0 walk towards i64::MIN; forward ones towards MAX.
        for dir in [1_i64, -1] {
            let mut u = CounterUnwrapper::new();
            let step = (COUNTER_MODULUS / 2 - 1) * dir;
            let mut raw = 0_i64;
            let mut last = u.unwrap_fine(0);
            for _ in 0..100_000 {
                raw = (raw + step).rem_euclid(COUNTER_MODULUS);
                last = u.unwrap_fine(raw);
            }
            assert_eq!(u.restarts(), 1);
            // Counting on from the restart, in the same direction.
            assert_eq!(last.0.signum(), dir);
        }
    }

    #[test]
    fn internal_seconds_drop_the_fraction() {
        let unit = 128.0e-9;
        let t = Ticks((10 << 16) + 65_535);
        assert_eq!(t.internal_s(unit), 10.0 * unit);
        assert!(
            (t.seconds_since(Ticks(0), unit) - (10.0 + 65_535.0 / 65_536.0) * unit).abs() < 1e-18
        );
    }
}
