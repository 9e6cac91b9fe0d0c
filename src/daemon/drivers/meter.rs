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
    /// The open connections so far, by id (`dropped` = what each buffer holds now). A link
    /// may have two at once: the scanner's control port gets a fresh connection for
    /// `MEAS_ABORT` while the aborted scan's is still closing.
    open: Vec<(u64, ByteBalance)>,
    next_id: u64,
}

/// The running byte count of one link, shared between its driver and the hub.
#[derive(Debug, Clone, Default)]
pub struct LinkMeter(Arc<Mutex<State>>);

impl LinkMeter {
    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A connection starts; its guard takes its counts ([`ConnectionGuard::update`]), and
    /// when it drops, they are closed (what its buffer held is dropped with it).
    pub fn connection(&self) -> ConnectionGuard {
        let mut s = self.state();
        s.next_id += 1;
        let id = s.next_id;
        s.open.push((id, ByteBalance::default()));
        ConnectionGuard {
            meter: self.clone(),
            id,
        }
    }

    /// Every connection so far, the open ones as if they ended now.
    pub fn total(&self) -> ByteBalance {
        let s = self.state();
        let mut t = s.closed;
        for (_, o) in &s.open {
            t.add(*o);
        }
        t
    }
}

/// One connection's counts (see [`LinkMeter::connection`]); closed when dropped.
#[derive(Debug)]
pub struct ConnectionGuard {
    meter: LinkMeter,
    id: u64,
}

impl ConnectionGuard {
    /// The connection's counts so far: `received` read, the framer's `decoded` and
    /// `discarded`, and `buffered` bytes waiting in the buffer.
    pub fn update(&self, received: u64, decoded: u64, discarded: u64, buffered: u64) {
        let mut s = self.meter.state();
        if let Some((_, o)) = s.open.iter_mut().find(|(id, _)| *id == self.id) {
            *o = ByteBalance {
                received,
                decoded,
                discarded,
                dropped: buffered,
            };
        }
    }
}

impl Drop for ConnectionGuard {
    fn drop(&mut self) {
        let mut s = self.meter.state();
        if let Some(i) = s.open.iter().position(|(id, _)| *id == self.id) {
            let (_, o) = s.open.swap_remove(i);
            s.closed.add(o);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connections_add_up_and_a_buffered_rest_is_dropped() {
        let m = LinkMeter::default();
        {
            let c = m.connection();
            c.update(100, 60, 30, 10);
        }
        {
            let c = m.connection();
            c.update(50, 50, 0, 0);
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
        let c = m.connection();
        c.update(5, 0, 0, 0);
        assert!(!m.total().balanced());
        assert_eq!(m.total().difference(), 5);
    }

    #[test]
    fn overlapping_connections_keep_their_own_counts() {
        let m = LinkMeter::default();
        let a = m.connection();
        a.update(10, 10, 0, 0);
        let b = m.connection();
        b.update(7, 5, 2, 0);
        a.update(20, 18, 0, 2);
        drop(a);
        assert_eq!(m.total().received, 27);
        b.update(9, 7, 2, 0);
        drop(b);
        let t = m.total();
        assert_eq!(
            (t.received, t.decoded, t.discarded, t.dropped),
            (29, 25, 2, 2)
        );
        assert!(t.balanced());
    }
}
