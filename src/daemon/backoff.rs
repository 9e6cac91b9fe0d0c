//! Reconnection back-off: doubles from a first delay up to a cap; starts again from the first
//! delay only after a connection carried valid data for long enough (`held_valid`), so a peer
//! that accepts and closes at once is retried ever more slowly.

use std::time::Duration;

/// Exponential back-off between reconnection attempts.
#[derive(Debug, Clone)]
pub struct Backoff {
    first: Duration,
    cap: Duration,
    next: Duration,
    reset_after: Duration,
}

impl Backoff {
    /// Starts at `first`, never waits longer than `cap`.
    pub fn new(first: Duration, cap: Duration) -> Self {
        Self {
            first,
            cap,
            next: first,
            reset_after: Duration::from_secs(5),
        }
    }

    /// From the `[links]` settings.
    pub fn from_config(c: &crate::daemon::config::LinkConfig) -> Self {
        let d = |s: f64| Duration::from_secs_f64(s.clamp(0.0, 1e6));
        let mut b = Self::new(
            d(c.backoff_first_s),
            d(c.backoff_max_s.max(c.backoff_first_s)),
        );
        b.reset_after = d(c.backoff_reset_after_s);
        b
    }

    /// A connection ended after carrying valid data for `valid`: the back-off starts again
    /// from its first delay if that was long enough, and keeps growing otherwise.
    pub fn held_valid(&mut self, valid: Duration) {
        if valid >= self.reset_after {
            self.reset();
        }
    }

    /// The delay before the next attempt (and doubles the one after it).
    pub fn next_delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(self.cap);
        d
    }

    /// A connection succeeded: the next failure waits the first delay again.
    pub fn reset(&mut self) {
        self.next = self.first;
    }
}

impl Default for Backoff {
    fn default() -> Self {
        Self::new(Duration::from_millis(200), Duration::from_secs(10))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_to_the_cap_and_resets() {
        let mut b = Backoff::new(Duration::from_millis(100), Duration::from_millis(500));
        let d: Vec<u128> = (0..5).map(|_| b.next_delay().as_millis()).collect();
        assert_eq!(d, vec![100, 200, 400, 500, 500]);
        b.reset();
        assert_eq!(b.next_delay().as_millis(), 100);
    }

    #[test]
    fn only_a_connection_with_enough_valid_data_resets() {
        let mut b = Backoff::new(Duration::from_millis(100), Duration::from_secs(5));
        b.reset_after = Duration::from_secs(2);
        b.next_delay();
        b.held_valid(Duration::from_millis(1999));
        assert_eq!(b.next_delay().as_millis(), 200);
        b.held_valid(Duration::ZERO);
        assert_eq!(b.next_delay().as_millis(), 400);
        b.held_valid(Duration::from_secs(2));
        assert_eq!(b.next_delay().as_millis(), 100);
    }
}
