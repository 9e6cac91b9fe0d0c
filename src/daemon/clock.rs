//! The host clock, read only at the edges (socket and serial reads, PPS edges) and passed
//! inward as data. Tests use [`ManualClock`].

use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;

/// A source of host time in nanoseconds since the Unix epoch (the host's UTC clock).
pub trait Clock: Send + Sync + std::fmt::Debug {
    /// Host time now, ns since the Unix epoch.
    fn now_ns(&self) -> i64;
}

/// The system's real-time clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now_ns(&self) -> i64 {
        match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
            Err(e) => -i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX),
        }
    }
}

/// Host time that follows tokio's clock from a starting reading: the wall clock at start plus
/// the runtime's elapsed time. Under tokio's paused time (`onesite demo --speed max`, the
/// soak) it is simulated time, the same clock the simulators pace themselves by, so every
/// receive stamp, deadline and keep-alive of the daemon stays consistent with the simulation
/// however fast it runs; on a running clock it is the monotonic clock offset to UTC once.
#[derive(Debug, Clone, Copy)]
pub struct RuntimeClock {
    start_ns: i64,
    start: tokio::time::Instant,
}

impl RuntimeClock {
    /// A clock reading `start_ns` now (call inside the runtime whose clock it follows).
    pub fn new(start_ns: i64) -> Self {
        Self {
            start_ns,
            start: tokio::time::Instant::now(),
        }
    }
}

impl Clock for RuntimeClock {
    fn now_ns(&self) -> i64 {
        let elapsed = i64::try_from(self.start.elapsed().as_nanos()).unwrap_or(i64::MAX);
        self.start_ns.saturating_add(elapsed)
    }
}

/// A clock that moves only when told to.
#[derive(Debug, Clone, Default)]
pub struct ManualClock(Arc<AtomicI64>);

impl ManualClock {
    /// A clock reading `ns`.
    pub fn new(ns: i64) -> Self {
        Self(Arc::new(AtomicI64::new(ns)))
    }

    /// Moves the clock by `dt_ns`.
    pub fn advance(&self, dt_ns: i64) {
        self.0.fetch_add(dt_ns, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now_ns(&self) -> i64 {
        self.0.load(Ordering::SeqCst)
    }
}

/// Shared handle to the daemon's clock.
pub type SharedClock = Arc<dyn Clock>;

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(start_paused = true)]
    async fn runtime_clock_follows_paused_time() {
        let c = RuntimeClock::new(1_000);
        assert_eq!(c.now_ns(), 1_000);
        tokio::time::sleep(std::time::Duration::from_millis(1_500)).await;
        assert_eq!(c.now_ns(), 1_000 + 1_500_000_000);
    }
}
