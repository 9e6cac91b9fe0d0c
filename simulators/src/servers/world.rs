//! The world task: one simulated clock for every stepper, paced by the speed factor.

use super::wire::{offer, serve_data_port, Corrupter, Slot};
use super::{gpsd, pos, scanner, ServerError, SimHandles, Which};
use crate::gnss::{GnssEvent, GnssSim};
use crate::gpsd_feed::GpsdFeed;
use crate::pos_sim::PosSim;
use crate::scanner::ScannerSim;
use crate::scenario::{FieldOfView, Scenario};
use bytes::Bytes;
use onesite_core::GpsTime;
use serialport::SerialPort;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::net::{TcpListener, UdpSocket};
use tokio::sync::{broadcast, watch};

/// Simulated seconds per world step.
pub const TICK_S: f64 = 0.01;
/// A silent control client is dropped after this many simulated seconds.
pub const CONTROL_TIMEOUT_S: f64 = 30.0;

/// A PPS edge of the GNSS time source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PpsEvent {
    /// Simulated time of the edge, ns after the scenario start.
    pub t_ns: i64,
    /// GPS time of the edge.
    pub gps: GpsTime,
}

/// The scanner and its control state.
pub(crate) struct ScannerCtl {
    pub sim: ScannerSim,
    pub pending_fov: Option<FieldOfView>,
    pub props: BTreeMap<String, String>,
    pub program: u32,
    /// The mid-scan disconnects that already happened (0: the switch's, once per run;
    /// `1 + i`: window `i`'s, once per window).
    pub disconnected: std::collections::BTreeSet<usize>,
}

/// What the connection tasks share with the world task.
pub(crate) struct State {
    pub pos: Option<PosSim>,
    pub scanner: Option<ScannerCtl>,
}

pub(crate) type Shared = Arc<Mutex<State>>;

pub(crate) fn lock(s: &Shared) -> std::sync::MutexGuard<'_, State> {
    s.lock().unwrap_or_else(|e| e.into_inner())
}

async fn bind(what: &'static str) -> Result<TcpListener, ServerError> {
    TcpListener::bind("127.0.0.1:0")
        .await
        .map_err(|source| ServerError::Bind { what, source })
}

fn local(l: &TcpListener) -> Option<SocketAddr> {
    l.local_addr().ok()
}

/// The display socket and its subscribers.
type Display = (Arc<UdpSocket>, Arc<Mutex<Vec<SocketAddr>>>);

struct Outputs {
    rt: Slot,
    log: Slot,
    data: Slot,
    display: Option<Display>,
    nmea: Option<std::sync::mpsc::SyncSender<String>>,
    pps: broadcast::Sender<PpsEvent>,
}

/// Most bytes a stalled port holds back, like a device's send buffer: what comes beyond is
/// lost (the client sees a gap in the stream). Bounds the simulator's memory in a long stall.
pub const MAX_HELD_BYTES: usize = 4 << 20;

/// Bytes held back during a stall, per port.
#[derive(Default)]
struct Held {
    rt: Vec<u8>,
    log: Vec<u8>,
    data: Vec<u8>,
}

pub(crate) async fn start(
    which: Which,
    sc: Scenario,
    seed: u64,
    speed: f64,
    host_clock: super::HostClock,
) -> Result<SimHandles, ServerError> {
    let state: Shared = Arc::new(Mutex::new(State {
        pos: which.pos().then(|| PosSim::new(&sc, seed)),
        scanner: which.scanner().then(|| ScannerCtl {
            sim: ScannerSim::new(&sc, seed),
            pending_fov: None,
            props: BTreeMap::new(),
            program: 1,
            disconnected: Default::default(),
        }),
    }));
    let (time_tx, time_rx) = watch::channel(0.0f64);
    let (shutdown_tx, shutdown_rx) = watch::channel(false);
    let (pps_tx, _) = broadcast::channel(64);
    let mut tasks = Vec::new();
    let split = sc.faults.any_split();
    let outputs = Outputs {
        rt: Arc::new(Mutex::new(None)),
        log: Arc::new(Mutex::new(None)),
        data: Arc::new(Mutex::new(None)),
        display: None,
        nmea: None,
        pps: pps_tx.clone(),
    };
    let mut outputs = outputs;
    let mut h = SimHandles {
        pos_control: None,
        pos_realtime: None,
        pos_logging: None,
        pos_display: None,
        scanner_control: None,
        scanner_data: None,
        gnss_tty: None,
        gnss_gpsd: None,
        pps: pps_tx,
        sim_time: time_rx.clone(),
        shutdown: shutdown_tx,
        tasks: Vec::new(),
        _pty_slave: None,
    };
    let split_of = |label: &str| {
        split.then(|| super::wire::Split {
            seed,
            label: format!("faults.split.{label}"),
            faults: Arc::new(sc.faults.clone()),
            time: time_rx.clone(),
        })
    };
    if which.pos() {
        let ctl = bind("pos.control").await?;
        let rt = bind("pos.realtime").await?;
        let lg = bind("pos.logging").await?;
        let udp = UdpSocket::bind("127.0.0.1:0")
            .await
            .map_err(|source| ServerError::Bind {
                what: "pos.display",
                source,
            })?;
        h.pos_control = local(&ctl);
        h.pos_realtime = local(&rt);
        h.pos_logging = local(&lg);
        h.pos_display = udp.local_addr().ok();
        tasks.push(tokio::spawn(pos::serve_control(
            ctl,
            state.clone(),
            time_rx.clone(),
        )));
        tasks.push(tokio::spawn(serve_data_port(
            rt,
            outputs.rt.clone(),
            || None,
            split_of("pos.realtime"),
        )));
        tasks.push(tokio::spawn(serve_data_port(
            lg,
            outputs.log.clone(),
            || None,
            split_of("pos.logging"),
        )));
        let udp = Arc::new(udp);
        let peers = Arc::new(Mutex::new(Vec::new()));
        tasks.push(tokio::spawn(pos::serve_display_subscriptions(
            udp.clone(),
            peers.clone(),
        )));
        outputs.display = Some((udp, peers));
    }
    if which.scanner() {
        let ctl = bind("scanner.control").await?;
        let data = bind("scanner.data").await?;
        h.scanner_control = local(&ctl);
        h.scanner_data = local(&data);
        tasks.push(tokio::spawn(scanner::serve_control(
            ctl,
            state.clone(),
            time_rx.clone(),
        )));
        let st = state.clone();
        let header = move || {
            lock(&st)
                .scanner
                .as_ref()
                .map(|s| Bytes::from(s.sim.stream_header().to_vec()))
        };
        tasks.push(tokio::spawn(serve_data_port(
            data,
            outputs.data.clone(),
            header,
            split_of("scanner.data"),
        )));
    }
    let mut gnss = None;
    if which.gnss() {
        let (mut master, slave) =
            serialport::TTYPort::pair().map_err(|e| ServerError::Pty(e.to_string()))?;
        let _ = master.set_timeout(Duration::from_millis(100));
        h.gnss_tty = slave.name().map(std::path::PathBuf::from);
        h._pty_slave = Some(Arc::new(Mutex::new(slave)));
        let (tx, rx) = std::sync::mpsc::sync_channel::<String>(256);
        std::thread::spawn(move || {
            while let Ok(text) = rx.recv() {
                let _ = master.write_all(text.as_bytes());
            }
        });
        outputs.nmea = Some(tx);
        gnss = Some(GnssSim::new(&sc, seed));
        let listener = bind("gnss.gpsd").await?;
        h.gnss_gpsd = local(&listener);
        let device: Arc<str> = h
            .gnss_tty
            .as_ref()
            .map_or_else(|| "/dev/gnss0".into(), |p| p.display().to_string().into());
        let (feed_tx, _) = broadcast::channel(64);
        tasks.push(tokio::spawn(gpsd::serve(
            listener,
            feed_tx.clone(),
            device.clone(),
        )));
        tasks.push(tokio::spawn(gpsd::run_feed(
            GpsdFeed::new(&sc, seed, &device),
            sc.gnss.nmea_delay_s,
            time_rx.clone(),
            feed_tx,
            host_clock,
        )));
    }
    let faults = sc.faults.clone();
    tasks.push(tokio::spawn(run_world(
        state,
        outputs,
        gnss,
        faults,
        seed,
        speed,
        time_tx,
        shutdown_rx,
    )));
    h.tasks = tasks;
    Ok(h)
}

#[allow(clippy::too_many_arguments)]
async fn run_world(
    state: Shared,
    out: Outputs,
    mut gnss: Option<GnssSim>,
    faults: crate::scenario::Faults,
    seed: u64,
    speed: f64,
    time_tx: watch::Sender<f64>,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut interval = tokio::time::interval(Duration::from_secs_f64(TICK_S / speed));
    interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut corrupt = [
        Corrupter::new(
            faults.corrupt_byte_rate,
            seed,
            "faults.corrupt.pos.realtime",
        ),
        Corrupter::new(faults.corrupt_byte_rate, seed, "faults.corrupt.pos.logging"),
        Corrupter::new(
            faults.corrupt_byte_rate,
            seed,
            "faults.corrupt.scanner.data",
        ),
    ];
    let windowed_corruption = !faults.windows.is_empty() && faults.any_corruption();
    let mut held = Held::default();
    let mut k: u64 = 0;
    loop {
        tokio::select! {
            _ = interval.tick() => {}
            _ = shutdown.changed() => return,
        }
        k += 1;
        let t = k as f64 * TICK_S;
        // Published first: whatever this step sends is seen at (or after) its simulated time.
        let _ = time_tx.send(t);
        let (rt, lg, display, data) = {
            let mut s = lock(&state);
            let (rt, lg, display) = match s.pos.as_mut() {
                Some(p) => {
                    let o = p.advance_to(t);
                    (o.realtime.to_vec(), o.logging.to_vec(), o.display)
                }
                None => (Vec::new(), Vec::new(), Vec::new()),
            };
            let mut data = Vec::new();
            if let Some(sc) = s.scanner.as_mut() {
                data = sc.sim.advance_to(t).to_vec();
                match (sc.sim.frame_progress(), faults.disconnect_at(t)) {
                    (Some(p), Some((key, x))) if p >= x && !sc.disconnected.contains(&key) => {
                        sc.disconnected.insert(key);
                        // The bytes up to the cut still go out; then the connection drops.
                        let _ = offer(&out.data, Bytes::from(std::mem::take(&mut data)));
                        *out.data.lock().unwrap_or_else(|e| e.into_inner()) = None;
                    }
                    // Once per run (or window): the scan after the reconnection goes through.
                    _ => {}
                }
            }
            (rt, lg, display, data)
        };
        let stalled = faults.stalled_at(t);
        let scanner_stalled = faults.scanner_stalled_at(t);
        if windowed_corruption {
            let rate = faults.corrupt_rate_at(t);
            for c in &mut corrupt {
                c.set_rate(rate);
            }
        }
        for (buf, new) in [
            (&mut held.rt, &rt),
            (&mut held.log, &lg),
            (&mut held.data, &data),
        ] {
            if buf.len() + new.len() <= MAX_HELD_BYTES {
                buf.extend_from_slice(new);
            }
        }
        if !stalled {
            for (i, (slot, buf)) in [
                (&out.rt, &mut held.rt),
                (&out.log, &mut held.log),
                (&out.data, &mut held.data),
            ]
            .into_iter()
            .enumerate()
            {
                if i == 2 && scanner_stalled {
                    continue;
                }
                let bytes = corrupt[i].apply(Bytes::from(std::mem::take(buf)));
                offer(slot, bytes);
            }
            if let Some((udp, peers)) = &out.display {
                let peers: Vec<SocketAddr> =
                    peers.lock().unwrap_or_else(|e| e.into_inner()).clone();
                for d in &display {
                    for p in &peers {
                        let _ = udp.try_send_to(d, *p);
                    }
                }
            }
        }
        if let Some(g) = gnss.as_mut() {
            for ev in g.advance_to(t) {
                match ev {
                    GnssEvent::Pps { t_s, gps } => {
                        let _ = out.pps.send(PpsEvent {
                            t_ns: (t_s * 1e9).round() as i64,
                            gps,
                        });
                    }
                    GnssEvent::Nmea { text, .. } => {
                        if let Some(tx) = &out.nmea {
                            let _ = tx.try_send(text);
                        }
                    }
                }
            }
        }
    }
}
