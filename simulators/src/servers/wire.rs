//! Byte-moving helpers: the one-client data-port server and the wire faults (corruption,
//! split writes).

use crate::rng;
use crate::scenario::Faults;
use bytes::Bytes;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::sync::{Arc, Mutex};
use tokio::io::AsyncWriteExt;
use tokio::net::TcpListener;
use tokio::sync::{mpsc, watch};

/// Chunks queued per data client before the world starts dropping (a slow client).
pub const CLIENT_QUEUE: usize = 4096;

/// The sender of the connected client of a data port, if any.
pub type Slot = Arc<Mutex<Option<mpsc::Sender<Bytes>>>>;

/// Flips bytes at `rate` (xor with a non-zero random byte).
pub struct Corrupter {
    rate: f64,
    rng: ChaCha8Rng,
}

impl Corrupter {
    /// A corrupter drawing from stream `label` of `seed`.
    pub fn new(rate: f64, seed: u64, label: &str) -> Self {
        Corrupter {
            rate,
            rng: rng::stream(seed, label),
        }
    }

    /// Changes the rate (the random stream goes on).
    pub fn set_rate(&mut self, rate: f64) {
        self.rate = rate;
    }

    /// Applies the fault to `bytes` (returned unchanged when the rate is 0).
    pub fn apply(&mut self, bytes: Bytes) -> Bytes {
        if self.rate <= 0.0 || bytes.is_empty() {
            return bytes;
        }
        let mut v = bytes.to_vec();
        for b in &mut v {
            if self.rng.gen_bool(self.rate) {
                *b ^= self.rng.gen_range(1..=255u8);
            }
        }
        Bytes::from(v)
    }
}

/// The split-writes fault of one data port: its random stream and when it applies.
pub struct Split {
    /// Scenario seed.
    pub seed: u64,
    /// Label of the port's random stream.
    pub label: String,
    /// The faults (the switch, or its windows in simulated time).
    pub faults: Arc<Faults>,
    /// Simulated time, s after the start.
    pub time: watch::Receiver<f64>,
}

/// Serves one client at a time on `listener`: each accepted connection replaces the previous
/// one in `slot`; `on_connect` gives the first bytes (e.g. the RXP header), taken under the
/// same lock so that nothing is lost or duplicated between them and the live data.
pub async fn serve_data_port<F>(
    listener: TcpListener,
    slot: Slot,
    on_connect: F,
    split: Option<Split>,
) where
    F: Fn() -> Option<Bytes> + Send + Sync + 'static,
{
    let on_connect = Arc::new(on_connect);
    let mut n = 0u64;
    loop {
        let Ok((mut sock, _)) = listener.accept().await else {
            return;
        };
        let _ = sock.set_nodelay(true);
        n += 1;
        let (tx, mut rx) = mpsc::channel::<Bytes>(CLIENT_QUEUE);
        {
            let mut g = slot.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(first) = on_connect() {
                let _ = tx.try_send(first);
            }
            *g = Some(tx);
        }
        let mut splitter = split.as_ref().map(|s| {
            (
                rng::stream(s.seed, &format!("{}.{n}", s.label)),
                s.faults.clone(),
                s.time.clone(),
            )
        });
        tokio::spawn(async move {
            while let Some(chunk) = rx.recv().await {
                let ok = match splitter.as_mut() {
                    Some((r, faults, time)) if faults.split_at(*time.borrow()) => {
                        write_split(&mut sock, &chunk, r).await
                    }
                    _ => sock.write_all(&chunk).await.is_ok(),
                };
                if !ok {
                    return;
                }
            }
            let _ = sock.shutdown().await;
        });
    }
}

/// Writes `chunk` in 1..=4 pieces cut at random offsets, yielding between them.
pub async fn write_split(
    sock: &mut tokio::net::TcpStream,
    chunk: &[u8],
    rng: &mut ChaCha8Rng,
) -> bool {
    let mut rest = chunk;
    let pieces = rng.gen_range(1..=4);
    for _ in 1..pieces {
        if rest.len() < 2 {
            break;
        }
        let cut = rng.gen_range(1..rest.len());
        if sock.write_all(&rest[..cut]).await.is_err() || sock.flush().await.is_err() {
            return false;
        }
        tokio::task::yield_now().await;
        rest = &rest[cut..];
    }
    sock.write_all(rest).await.is_ok()
}

/// Sends `bytes` to the client in `slot` without waiting; a full or closed queue drops them
/// (a closed one also empties the slot). Returns whether they were queued.
pub fn offer(slot: &Slot, bytes: Bytes) -> bool {
    if bytes.is_empty() {
        return true;
    }
    let mut g = slot.lock().unwrap_or_else(|e| e.into_inner());
    match g.as_ref().map(|tx| tx.try_send(bytes)) {
        Some(Ok(())) => true,
        Some(Err(mpsc::error::TrySendError::Closed(_))) => {
            *g = None;
            false
        }
        _ => false,
    }
}
