//! The scanner's internal clock: a free-running counter with an offset at the simulation start
//! and a rate error (drift), and the PPS edges it latches (with jitter).

use crate::rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Nominal length of one `time_unit` tick, s (8 MHz; stored in the stream as f32, and the
/// counter is defined against the f32 value so that the stream's nominal unit is exact).
pub const TIME_UNIT_S: f32 = 1.25e-7;

/// `time_unit_hi_prec` = `time_unit` / 65536, s.
pub fn time_unit_hi_prec_s() -> f32 {
    TIME_UNIT_S / 65536.0
}

/// The internal clock model.
#[derive(Debug, Clone)]
pub struct ScannerClock {
    offset_s: f64,
    rate: f64,
    hr_unit_s: f64,
    jitter_s: f64,
    jitter_rng: ChaCha8Rng,
}

impl ScannerClock {
    /// A clock that reads `offset_s` at the simulation start and runs `drift_ppm` fast.
    pub fn new(offset_s: f64, drift_ppm: f64, pps_jitter_ns: f64, seed: u64) -> Self {
        ScannerClock {
            offset_s,
            rate: 1.0 + drift_ppm * 1e-6,
            hr_unit_s: f64::from(time_unit_hi_prec_s()),
            jitter_s: pps_jitter_ns * 1e-9,
            jitter_rng: rng::stream(seed, "scanner.pps_jitter"),
        }
    }

    /// Internal seconds at true time `t_s` (s after the simulation start).
    pub fn internal_s(&self, t_s: f64) -> f64 {
        self.offset_s + t_s * self.rate
    }

    /// The 64-bit high-resolution counter at true time `t_s`.
    pub fn systime_hr(&self, t_s: f64) -> u64 {
        (self.internal_s(t_s) / self.hr_unit_s).round().max(0.0) as u64
    }

    /// The 32-bit `time_unit` counter (wrapping) at true time `t_s`.
    pub fn systime32(&self, t_s: f64) -> u32 {
        (self.systime_hr(t_s) >> 16) as u32
    }

    /// The 32-bit counter latched at a PPS edge at true time `edge_s`, with jitter (draws
    /// from the jitter stream: call once per edge, in order).
    pub fn latch_pps(&mut self, edge_s: f64) -> u32 {
        let j: f64 = StandardNormal.sample(&mut self.jitter_rng);
        self.systime32(edge_s + j * self.jitter_s)
    }

    /// Rate factor (1 + drift).
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift_shows_in_ticks_per_second() {
        let c = ScannerClock::new(10.0, 7.0, 0.0, 1);
        let ticks = f64::from(c.systime32(101.0).wrapping_sub(c.systime32(100.0)));
        let nominal = 1.0 / f64::from(TIME_UNIT_S);
        assert!((ticks / nominal - 1.0 - 7e-6).abs() < 2e-7, "{ticks}");
        assert_eq!(c.systime32(5.0), (c.systime_hr(5.0) >> 16) as u32);
    }
}
