//! How fast the demo and the soak run the simulators: a factor of real time, or `max`.
//!
//! `max` runs every task on one tokio runtime whose clock is paused and moves only when no
//! task can make progress (tokio's auto-advance): the simulators then produce as fast as the
//! daemon consumes, and simulated time stays the one time base of the run. The simulators'
//! steppers, the daemon's receive stamps ([`RuntimeClock`]), its deadlines and keep-alives,
//! and the simulated gpsd's host stamps all read that clock. A blocking job (target search,
//! calibration) holds the clock while it runs, so a stop's scans and its calibration take no
//! simulated time beyond what the data needs; waits on the file writer's thread let it run on.

use std::sync::Arc;

use crate::daemon::clock::{Clock, RuntimeClock, SharedClock, SystemClock};

/// `--speed`: simulated seconds per wall-clock second, or as fast as the daemon consumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// This many simulated seconds per wall-clock second (> 0).
    Factor(f64),
    /// Unpaced, on tokio's paused clock.
    Max,
}

impl Speed {
    /// Parses `max` or a positive number.
    pub fn parse(text: &str) -> Result<Self, String> {
        if text.trim().eq_ignore_ascii_case("max") {
            return Ok(Self::Max);
        }
        match text.trim().parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 => Ok(Self::Factor(f)),
            _ => Err(format!(
                "`{text}` is neither `max` nor a positive number of simulated seconds per second"
            )),
        }
    }

    /// The factor the simulators pace by and the daemon's deadlines and keep-alive are scaled
    /// by: 1 under the paused clock, where a simulated second is a second of tokio's clock.
    pub fn factor(self) -> f64 {
        match self {
            Self::Factor(f) => f,
            Self::Max => 1.0,
        }
    }

    /// The runtime the run needs: a paused current-thread runtime for `max`, else the
    /// multi-thread one.
    pub fn runtime(self) -> std::io::Result<tokio::runtime::Runtime> {
        match self {
            Self::Factor(_) => tokio::runtime::Runtime::new(),
            // Two blocking threads (the file writer's job and a target search or calibration at
            // once): every extra thread would keep a malloc arena of its own, which a soak of
            // many stops sees as memory growth.
            Self::Max => tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .start_paused(true)
                .max_blocking_threads(2)
                .build(),
        }
    }

    /// The daemon's host clock (call inside the runtime from [`Speed::runtime`]): the system
    /// clock, or for `max` the runtime's clock started at the system clock's reading.
    pub fn clock(self) -> SharedClock {
        match self {
            Self::Factor(_) => Arc::new(SystemClock),
            Self::Max => Arc::new(RuntimeClock::new(SystemClock.now_ns())),
        }
    }

    /// The same clock for the simulated gpsd's host stamps.
    pub fn host_clock(clock: &SharedClock) -> onesite_sim::servers::HostClock {
        let clock = clock.clone();
        Arc::new(move || clock.now_ns())
    }
}

impl std::fmt::Display for Speed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Factor(x) => write!(f, "x{x}"),
            Self::Max => f.write_str("max (unpaced, simulated clock)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_max_and_positive_factors_only() {
        assert_eq!(Speed::parse("max"), Ok(Speed::Max));
        assert_eq!(Speed::parse("MAX"), Ok(Speed::Max));
        assert_eq!(Speed::parse("8"), Ok(Speed::Factor(8.0)));
        assert_eq!(Speed::parse("0.5"), Ok(Speed::Factor(0.5)));
        for bad in ["0", "-3", "nan", "inf", "fast", ""] {
            assert!(Speed::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(Speed::Max.factor(), 1.0);
    }

    #[test]
    fn max_runs_on_a_paused_clock_that_the_daemon_clock_follows() {
        let rt = Speed::Max.runtime().unwrap();
        rt.block_on(async {
            let clock = Speed::Max.clock();
            let host = Speed::host_clock(&clock);
            let t0 = clock.now_ns();
            let wall = std::time::Instant::now();
            tokio::time::sleep(std::time::Duration::from_secs(3600)).await;
            assert_eq!(clock.now_ns() - t0, 3_600_000_000_000);
            assert_eq!(host(), clock.now_ns());
            assert!(wall.elapsed().as_secs() < 60);
        });
    }
}
