//! Byte accounting of a data link: every byte read from the link is, once its connection has
//! ended, in a decoded frame, counted by the framer as discarded, or dropped with the
//! connection (a partial frame left in the buffer). The soak checks that the three add up.

use std::fmt;
use std::sync::{Arc, Mutex};

/// What one link (or one connection of it) did with the bytes it read, bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ByteBalance {
    /// Bytes read from the socket (or file).
    pub received: u64,
    /// Bytes inside the frames (packets) the framer handed out.
    pub decoded: u64,
    /// Bytes the framer consumed without a frame (garbage, bad frames), by its own count.
    pub discarded: u64,
    /// Bytes still in the buffer when a connection ended (a partial frame), dropped with it.
    pub dropped: u64,
}

impl ByteBalance {
    /// Whether decoded + discarded + dropped = received.
    pub fn balanced(&self) -> bool {
        self.decoded
            .checked_add(self.discarded)
            .and_then(|s| s.checked_add(self.dropped))
            == Some(self.received)
    }

    /// received - (decoded + discarded + dropped): 0 when balanced.
    pub fn difference(&self) -> i128 {
        i128::from(self.received)
            - i128::from(self.decoded)
            - i128::from(self.discarded)
            - i128::from(self.dropped)
    }

    fn add(&mut self, o: ByteBalance) {
        self.received += o.received;
        self.decoded += o.decoded;
        self.discarded += o.discarded;
        self.dropped += o.dropped;
    }
}

impl fmt::Display for ByteBalance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} B received, {} B decoded, {} B discarded, {} B dropped with a connection",
            self.received, self.decoded, self.discarded, self.dropped
        )
    }
}

#[derive(Debug, Default)]
struct State {
    /// Every ended connection.
    closed: ByteBalance,
    /// The open connection so far (`dropped` = what its buffer holds now).
    open: ByteBalance,
}

/// The running byte count of one link, shared between its driver and the hub.
#[derive(Debug, Clone, Default)]
pub struct LinkMeter(Arc<Mutex<State>>);

impl LinkMeter {
    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The open connection's counts so far: `received` read, the framer's `decoded` and
    /// `discarded`, and `buffered` bytes waiting in the buffer.
    pub fn update(&self, received: u64, decoded: u64, discarded: u64, buffered: u64) {
        self.state().open = ByteBalance {
            received,
            decoded,
            discarded,
            dropped: buffered,
        };
    }

    /// A connection starts; when the guard drops, the connection's last counts are closed
    /// (what its buffer held is dropped with it).
    pub fn connection(&self) -> ConnectionGuard {
        self.state().open = ByteBalance::default();
        ConnectionGuard(self.clone())
    }

    /// Every connection so far, the open one as if it ended now.
    pub fn total(&self) -> ByteBalance {
        let s = self.state();
        let mut t = s.closed;
        t.add(s.open);
        t
    }
}

/// Closes a connection's counts when dropped (see [`LinkMeter::connection`]).
#[derive(Debug)]
pub struct ConnectionGuard(LinkMeter);

impl Drop for ConnectionGuard {
    fn drop(&mut self) {
        let mut s = self.0.state();
        let open = std::mem::take(&mut s.open);
        s.closed.add(open);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connections_add_up_and_a_buffered_rest_is_dropped() {
        let m = LinkMeter::default();
        {
            let _c = m.connection();
            m.update(100, 60, 30, 10);
        }
        {
            let _c = m.connection();
            m.update(50, 50, 0, 0);
            assert_eq!(m.total().received, 150);
        }
        let t = m.total();
        assert_eq!(
            t,
            ByteBalance {
                received: 150,
                decoded: 110,
                discarded: 30,
                dropped: 10
            }
        );
        assert!(t.balanced());
        m.update(5, 0, 0, 0);
        assert!(!m.total().balanced());
        assert_eq!(m.total().difference(), 5);
    }
}
