//! Thin tokio servers that pace the world steppers onto loopback sockets.
//!
//! One world task owns the steppers (POS, scanner, GNSS) on one simulated clock and advances
//! it by [`TICK_S`] of simulated time every `TICK_S / speed` of wall time; the bytes depend only
//! on simulated time, so any speed gives the same bytes (control commands take effect at the
//! simulated time they arrive). Connection tasks only move bytes. Faults that live on the
//! wire (corrupted bytes, split writes, stalls, the mid-scan disconnect) are applied here.
//!
//! Endpoints (all on 127.0.0.1, ephemeral ports): `pos.control` (TCP, Message 0 acknowledges,
//! dropped after 30 s of simulated silence), `pos.realtime` and `pos.logging` (TCP, one client
//! each), `pos.display` (UDP: send any datagram to it to subscribe, then receive the 1 Hz
//! display datagrams), `scanner.control` (TCP, ASCII), `scanner.data` (TCP, RXP from a fresh
//! header on every connection), `gnss.tty` (the pseudo-terminal's path), the PPS events
//! through [`SimHandles::pps_events`], and `gnss.gpsd` (TCP, gpsd's JSON protocol: `TPV` and
//! `PPS` reports on the host's real-time clock, [`crate::gpsd_feed`]).

mod gpsd;
mod pos;
mod scanner;
mod wire;
mod world;

pub use world::{PpsEvent, TICK_S};

use crate::scenario::Scenario;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use tokio::sync::{broadcast, watch};
use tokio::task::JoinHandle;

/// Which simulators to start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// POS LV only.
    Pos,
    /// VZ-400 only.
    Scanner,
    /// GNSS time source only.
    Gnss,
    /// All three.
    All,
}

impl Which {
    fn pos(self) -> bool {
        matches!(self, Which::Pos | Which::All)
    }
    fn scanner(self) -> bool {
        matches!(self, Which::Scanner | Which::All)
    }
    fn gnss(self) -> bool {
        matches!(self, Which::Gnss | Which::All)
    }
}

/// Errors starting the servers.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServerError {
    /// Binding a socket failed.
    #[error("cannot bind {what}: {source}")]
    Bind {
        /// Endpoint.
        what: &'static str,
        /// Cause.
        source: std::io::Error,
    },
    /// The pseudo-terminal could not be created.
    #[error("cannot create the GNSS pseudo-terminal: {0}")]
    Pty(String),
    /// The speed factor is not positive.
    #[error("speed factor must be > 0, got {0}")]
    Speed(f64),
}

/// Handles of running simulators: bound addresses, the pty path, the PPS event channel and
/// the shutdown switch.
pub struct SimHandles {
    /// POS control port (TCP).
    pub pos_control: Option<SocketAddr>,
    /// POS real-time data port (TCP).
    pub pos_realtime: Option<SocketAddr>,
    /// POS logging data port (TCP).
    pub pos_logging: Option<SocketAddr>,
    /// POS display port (UDP; subscribe by sending any datagram).
    pub pos_display: Option<SocketAddr>,
    /// Scanner control port (TCP).
    pub scanner_control: Option<SocketAddr>,
    /// Scanner data port (TCP).
    pub scanner_data: Option<SocketAddr>,
    /// Path of the GNSS pseudo-terminal (open it as a serial port).
    pub gnss_tty: Option<PathBuf>,
    /// The simulated gpsd (TCP, gpsd's JSON protocol; its time is the host's real time).
    pub gnss_gpsd: Option<SocketAddr>,
    pps: broadcast::Sender<PpsEvent>,
    sim_time: watch::Receiver<f64>,
    shutdown: watch::Sender<bool>,
    tasks: Vec<JoinHandle<()>>,
    _pty_slave: Option<Arc<Mutex<serialport::TTYPort>>>,
}

impl SimHandles {
    /// A receiver of PPS edges (simulated time and GPS time of each edge, as the pty cannot
    /// carry DCD). Subscribe before the edges you want.
    pub fn pps_events(&self) -> broadcast::Receiver<PpsEvent> {
        self.pps.subscribe()
    }

    /// The simulated time, s after the scenario start (watch it to wait for simulated time).
    pub fn sim_time(&self) -> watch::Receiver<f64> {
        self.sim_time.clone()
    }

    /// One `(name, address)` line per endpoint, as the binary prints them.
    pub fn endpoints(&self) -> Vec<(String, String)> {
        let mut v = Vec::new();
        let mut add = |n: &str, a: &Option<SocketAddr>| {
            if let Some(a) = a {
                v.push((n.to_string(), a.to_string()));
            }
        };
        add("pos.control", &self.pos_control);
        add("pos.realtime", &self.pos_realtime);
        add("pos.logging", &self.pos_logging);
        add("pos.display", &self.pos_display);
        add("scanner.control", &self.scanner_control);
        add("scanner.data", &self.scanner_data);
        add("gnss.gpsd", &self.gnss_gpsd);
        if let Some(p) = &self.gnss_tty {
            v.push(("gnss.tty".into(), p.display().to_string()));
        }
        v
    }

    /// Stops every task and waits for them.
    pub async fn shutdown(self) {
        let _ = self.shutdown.send(true);
        for t in self.tasks {
            t.abort();
            let _ = t.await;
        }
    }
}

/// The host's clock as the simulated gpsd reads it: ns since the Unix epoch. The default is
/// the system's real-time clock; a run under tokio's paused time (`onesite demo --speed max`)
/// gives the daemon's own clock, which follows tokio's, so that gpsd's host stamps and the
/// daemon's receive times stay on one time base.
pub type HostClock = Arc<dyn Fn() -> i64 + Send + Sync>;

/// The system's real-time clock, ns since the Unix epoch.
pub fn system_host_clock() -> HostClock {
    Arc::new(
        || match std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            Ok(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
            Err(e) => -i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX),
        },
    )
}

/// Starts all simulators of `scenario` with `seed` at `speed` x real time.
pub async fn start_all(
    scenario: Scenario,
    seed: u64,
    speed: f64,
) -> Result<SimHandles, ServerError> {
    start(Which::All, scenario, seed, speed).await
}

/// Starts all simulators with the host clock `host_clock` (see [`HostClock`]).
pub async fn start_all_with_clock(
    scenario: Scenario,
    seed: u64,
    speed: f64,
    host_clock: HostClock,
) -> Result<SimHandles, ServerError> {
    start_with_clock(Which::All, scenario, seed, speed, host_clock).await
}

/// Starts the chosen simulators (must run inside a tokio runtime).
pub async fn start(
    which: Which,
    scenario: Scenario,
    seed: u64,
    speed: f64,
) -> Result<SimHandles, ServerError> {
    start_with_clock(which, scenario, seed, speed, system_host_clock()).await
}

/// Starts the chosen simulators with the host clock `host_clock`.
pub async fn start_with_clock(
    which: Which,
    scenario: Scenario,
    seed: u64,
    speed: f64,
    host_clock: HostClock,
) -> Result<SimHandles, ServerError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(ServerError::Speed(speed));
    }
    world::start(which, scenario, seed, speed, host_clock).await
}
