//! The scanner's data input: a raw RXP byte stream (TCP from the simulator or a RiVLib relay, or
//! a file/FIFO), decoded and time-tagged continuously so that the PPS lock is known at all
//! times, and recorded into a scene while a 3D scan is armed.
//!
//! The transport is one seam ([`RxpTransport`]): RDTP can be added there without touching the
//! decoding or the recording.

use std::path::PathBuf;

use bytes::BytesMut;
use onesite_rxp::{Measurement, PacketId};
use tokio::io::{AsyncRead, AsyncReadExt};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

use super::LinkChange;
use crate::calib::scene_rxp::push_echo_record;
use crate::calib::{RawSceneRecorder, Scene, SceneBuffer, SceneBufferConfig};
use crate::daemon::backoff::Backoff;
use crate::daemon::clock::SharedClock;
use crate::daemon::config::RxpSource;
use crate::scan::{ScanConfig, ScanDecoder, ScanEvent};
use crate::timetag::{LockState, TimeLabel};

/// Commands from the hub to the data task.
#[derive(Debug)]
pub enum ScannerCommand {
    /// Record the next frame scan: raw bytes to `raw_path` (prefixed by the stream's header
    /// packets, so the file is a valid `.rxp`), echoes into a scene buffer.
    Arm {
        /// Where the raw RXP goes.
        raw_path: PathBuf,
        /// The scene buffer's settings.
        buffer: SceneBufferConfig,
    },
    /// Abandon the recording in progress (the file keeps what it has).
    Disarm,
}

/// What the data task reports.
#[derive(Debug)]
pub enum ScannerEvent {
    /// A link change.
    Link(LinkChange),
    /// The scanner clock's lock state changed.
    Lock(LockState),
    /// The armed frame scan started (a `frame_start` arrived).
    FrameStarted,
    /// The armed frame scan is complete.
    SceneComplete {
        /// The buffered scene.
        scene: Box<Scene>,
        /// The raw file.
        raw_path: PathBuf,
        /// Raw bytes written.
        raw_bytes: u64,
    },
    /// The armed recording was lost (disconnect, disk error).
    SceneFailed {
        /// Why, in one sentence.
        reason: String,
    },
    /// Packets rejected or undecodable so far.
    Rejected(u64),
}

/// Where RXP bytes come from.
#[derive(Debug)]
enum RxpTransport {
    Tcp(tokio::net::TcpStream),
    File(tokio::fs::File),
}

impl RxpTransport {
    async fn open(source: &RxpSource) -> std::io::Result<Self> {
        match source {
            RxpSource::Tcp { address } => {
                Ok(Self::Tcp(tokio::net::TcpStream::connect(address).await?))
            }
            RxpSource::File { path } => Ok(Self::File(tokio::fs::File::open(path).await?)),
        }
    }

    fn reader(&mut self) -> &mut (dyn AsyncRead + Unpin + Send) {
        match self {
            Self::Tcp(s) => s,
            Self::File(f) => f,
        }
    }
}

/// Packets that describe the instrument and the stream rather than measure: the prologue a
/// recorded scan starts with.
fn is_prologue_packet(id: PacketId) -> bool {
    matches!(
        (id.main, id.sub),
        (1, _)
            | (2, _)
            | (3, _)
            | (4, _)
            | (5, _)
            | (30, _)
            | (38, _)
            | (43, _)
            | (50, _)
            | (57, _)
            | (65535, 65535)
    )
}

struct Recording {
    recorder: RawSceneRecorder,
    buffer: SceneBuffer,
    raw_path: PathBuf,
    frame_started: bool,
}

/// Reads the RXP input until cancelled, reconnecting with back-off. `week` gives the GPS week
/// of the PPS labels; the stream is opened once it is known.
pub async fn run_data(
    source: RxpSource,
    scan: ScanConfig,
    mut week: watch::Receiver<Option<u32>>,
    clock: SharedClock,
    mut commands: mpsc::Receiver<ScannerCommand>,
    tx: mpsc::Sender<ScannerEvent>,
    cancel: CancellationToken,
) {
    let span = tracing::info_span!("scanner.data");
    async move {
        let mut backoff = Backoff::default();
        let mut armed: Option<(PathBuf, SceneBufferConfig)> = None;
        while !cancel.is_cancelled() {
            let w = loop {
                if let Some(w) = *week.borrow_and_update() {
                    break w;
                }
                tokio::select! {
                    () = cancel.cancelled() => return,
                    r = week.changed() => if r.is_err() { return },
                }
            };
            match RxpTransport::open(&source).await {
                Ok(mut transport) => {
                    backoff.reset();
                    let what = format!("reading {source:?}");
                    send_link(&tx, &clock, true, what).await;
                    let mut config = scan;
                    config.label = TimeLabel::GpsWeek { week: w };
                    config.emit_packets = true;
                    let why = read_stream(
                        &mut transport,
                        config,
                        &mut armed,
                        &mut commands,
                        &tx,
                        &cancel,
                    )
                    .await;
                    send_link(&tx, &clock, false, why).await;
                }
                Err(e) => tracing::debug!(error = %e, "cannot open the RXP input"),
            }
            let delay = backoff.next_delay();
            tokio::select! {
                () = cancel.cancelled() => break,
                () = tokio::time::sleep(delay) => {}
            }
        }
    }
    .instrument(span)
    .await;
}

async fn send_link(tx: &mpsc::Sender<ScannerEvent>, clock: &SharedClock, up: bool, what: String) {
    tracing::info!(up, %what, "scanner.data");
    let link = LinkChange {
        link: "scanner.data",
        up,
        what,
        host_ns: clock.now_ns(),
    };
    let _ = tx.send(ScannerEvent::Link(link)).await;
}

async fn read_stream(
    transport: &mut RxpTransport,
    config: ScanConfig,
    armed: &mut Option<(PathBuf, SceneBufferConfig)>,
    commands: &mut mpsc::Receiver<ScannerCommand>,
    tx: &mpsc::Sender<ScannerEvent>,
    cancel: &CancellationToken,
) -> String {
    let mut decoder = ScanDecoder::new(config);
    let mut pending = BytesMut::with_capacity(1 << 20);
    // Raw bytes not yet known to be past: `window` starts at stream offset `window_start`.
    let mut window = BytesMut::new();
    let mut window_start = 0u64;
    let mut prologue: Option<Vec<u8>> = None;
    let mut recording: Option<Recording> = None;
    let mut lock = LockState::Unlocked;
    let mut rejected = 0u64;
    let mut reported_rejected = 0u64;
    let mut chunk = vec![0u8; 256 * 1024];
    let result = loop {
        let n = tokio::select! {
            () = cancel.cancelled() => break "cancelled".to_owned(),
            cmd = commands.recv() => {
                match cmd {
                    Some(ScannerCommand::Arm { raw_path, buffer }) => *armed = Some((raw_path, buffer)),
                    Some(ScannerCommand::Disarm) => { *armed = None; recording = None; }
                    None => break "hub gone".to_owned(),
                }
                continue;
            }
            r = transport.reader().read(&mut chunk) => r,
        };
        let n = match n {
            Ok(0) => break "the RXP stream ended".to_owned(),
            Ok(n) => n,
            Err(e) => break format!("RXP read failed: {e}"),
        };
        let bytes = &chunk[..n];
        if let Some(rec) = &mut recording {
            if let Err(e) = rec.recorder.write(bytes) {
                recording = None;
                *armed = None;
                let _ = tx
                    .send(ScannerEvent::SceneFailed {
                        reason: format!("recording the scan failed: {e}"),
                    })
                    .await;
            }
        } else {
            window.extend_from_slice(bytes);
        }
        pending.extend_from_slice(bytes);
        loop {
            let event = match decoder.decode(&mut pending) {
                Ok(Some(e)) => e,
                Ok(None) => break,
                Err(error) => {
                    rejected += 1;
                    tracing::debug!(%error, "RXP packet rejected");
                    continue;
                }
            };
            match event {
                ScanEvent::Packet { offset, id, .. } => {
                    if prologue.is_none() && !is_prologue_packet(id) {
                        let end = (offset - window_start) as usize;
                        prologue = Some(window[..end.min(window.len())].to_vec());
                    }
                    if recording.is_none() {
                        if let (Some((raw_path, buffer)), Some(pro)) =
                            (armed.as_ref(), prologue.as_ref())
                        {
                            if !is_prologue_packet(id) {
                                match start_recording(
                                    raw_path.clone(),
                                    *buffer,
                                    pro,
                                    &window[(offset - window_start) as usize..],
                                ) {
                                    Ok(r) => recording = Some(r),
                                    Err(reason) => {
                                        *armed = None;
                                        let _ = tx.send(ScannerEvent::SceneFailed { reason }).await;
                                    }
                                }
                                window.clear();
                            }
                        } else if prologue.is_some() {
                            // Nothing armed: forget the bytes before this packet.
                            let cut = ((offset - window_start) as usize).min(window.len());
                            let _ = window.split_to(cut);
                            window_start = offset;
                        }
                    } else {
                        window.clear();
                        window_start = offset;
                    }
                }
                ScanEvent::Echo(rec) => {
                    if rec.lock != lock {
                        lock = rec.lock;
                        let _ = tx.send(ScannerEvent::Lock(lock)).await;
                    }
                    if let Some(r) = &mut recording {
                        if r.frame_started {
                            push_echo_record(&mut r.buffer, &rec);
                        }
                    }
                }
                ScanEvent::Other(Measurement::FrameStart(_)) => {
                    if let Some(r) = &mut recording {
                        r.frame_started = true;
                        let _ = tx.send(ScannerEvent::FrameStarted).await;
                    }
                }
                ScanEvent::Other(Measurement::FrameStop | Measurement::MeasStop)
                    if recording.as_ref().is_some_and(|r| r.frame_started) =>
                {
                    if let Some(r) = recording.take() {
                        *armed = None;
                        finish_recording(r, tx).await;
                    }
                }
                _ => {}
            }
        }
        let stats = decoder.framer().stats();
        let now_rejected = rejected
            + stats.oversized
            + stats.bad_long_ids
            + stats.unresolved_short_ids
            + stats.bad_escapes
            + stats.garbage_bytes
            + stats.bad_escape_bytes;
        if now_rejected != reported_rejected {
            reported_rejected = now_rejected;
            let _ = tx.send(ScannerEvent::Rejected(now_rejected)).await;
        }
        if recording.is_none() && armed.is_none() && window.len() > (16 << 20) {
            // No packet boundary seen for 16 MiB: the stream is garbage; keep memory bounded.
            window_start += window.len() as u64;
            window.clear();
        }
    };
    if recording.is_some() {
        let _ = tx
            .send(ScannerEvent::SceneFailed {
                reason: result.clone(),
            })
            .await;
    }
    result
}

fn start_recording(
    raw_path: PathBuf,
    buffer: SceneBufferConfig,
    prologue: &[u8],
    from_packet: &[u8],
) -> Result<Recording, String> {
    let mut recorder = RawSceneRecorder::create(&raw_path)
        .map_err(|e| format!("cannot create {}: {e}", raw_path.display()))?;
    recorder
        .write(prologue)
        .and_then(|()| recorder.write(from_packet))
        .map_err(|e| format!("cannot write {}: {e}", raw_path.display()))?;
    Ok(Recording {
        recorder,
        buffer: SceneBuffer::new(buffer),
        raw_path,
        frame_started: false,
    })
}

async fn finish_recording(r: Recording, tx: &mpsc::Sender<ScannerEvent>) {
    let scene = r.buffer.finish();
    match r.recorder.finish() {
        Ok((raw_path, raw_bytes)) => {
            let _ = tx
                .send(ScannerEvent::SceneComplete {
                    scene: Box::new(scene),
                    raw_path,
                    raw_bytes,
                })
                .await;
        }
        Err(e) => {
            let reason = format!("finishing {} failed: {e}", r.raw_path.display());
            let _ = tx.send(ScannerEvent::SceneFailed { reason }).await;
        }
    }
}
