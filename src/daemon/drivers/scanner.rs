//! The scanner's data input: a raw RXP byte stream (TCP from the simulator or a RiVLib relay, or
//! a file/FIFO), decoded and time-tagged continuously so that the PPS lock is known at all
//! times, and recorded into a scene while a 3D scan is armed.
//!
//! The transport is one seam ([`RxpTransport`]): RDTP can be added there without touching the
//! decoding or the recording.

use std::path::PathBuf;

use bytes::{Bytes, BytesMut};
use onesite_acquisition::ScanId;
use onesite_rxp::{Packet, PacketId};
use tokio::io::{AsyncRead, AsyncReadExt};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

use super::meter::LinkMeter;
use super::{LinkChange, ValidSpan};
use crate::calib::scene::FinishedRecording;
use crate::calib::scene_rxp::{push_echo_record, FrameGate};
use crate::calib::{Scene, SceneBuffer, SceneBufferConfig};
use crate::daemon::backoff::Backoff;
use crate::daemon::clock::SharedClock;
use crate::daemon::config::{LinkConfig, RxpSource};
use crate::daemon::writer::{FileHandle, Writer};
use crate::scan::{PpsReplay, ScanConfig, ScanDecoder, ScanEvent};
use crate::timetag::{LockState, TimeLabel};

/// Commands from the hub to the data task.
#[derive(Debug)]
pub enum ScannerCommand {
    /// Record the next frame scan: raw bytes to `raw_path`, echoes into a scene buffer. The
    /// file starts with the stream's header packets and the PPS packets that rebuild the live
    /// clock model ([`crate::scan::replay`]), so it is a valid `.rxp` that decodes to the same
    /// GPS times as the live stream did.
    Arm {
        /// The scan.
        scan: ScanId,
        /// Where the raw RXP goes.
        raw_path: PathBuf,
        /// The scene buffer's settings.
        buffer: SceneBufferConfig,
    },
    /// Abandon the recording of `scan` (its `.partial` file keeps what it has).
    Disarm {
        /// The scan.
        scan: ScanId,
    },
}

/// What the data task reports.
#[derive(Debug)]
pub enum ScannerEvent {
    /// A link change.
    Link(LinkChange),
    /// The scanner clock's lock state changed.
    Lock(LockState),
    /// The recording of `scan` is armed: it starts at the next measurement packet.
    Armed {
        /// The scan.
        scan: ScanId,
    },
    /// The armed frame scan started (a `frame_start` arrived).
    FrameStarted {
        /// The scan.
        scan: ScanId,
    },
    /// The armed frame scan is complete.
    SceneComplete {
        /// The scan.
        scan: ScanId,
        /// The buffered scene.
        scene: Box<Scene>,
        /// The raw file: path, size, hash, the scanner's identity.
        recorded: FinishedRecording,
        /// What decoding the file needs to give the live times.
        replay: ReplayInfo,
    },
    /// The armed recording was lost (disconnect, disk error).
    SceneFailed {
        /// The scan.
        scan: ScanId,
        /// Why, in one sentence.
        reason: String,
    },
    /// Packets rejected or undecodable so far.
    Rejected(u64),
}

/// How a recording replays: the label meaning to decode it with and how many PPS packets it
/// starts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayInfo {
    /// The live label shifted by the live model's label unwrapping at the first replayed pulse
    /// ([`TimeLabel::shifted`]): decode the recording with this.
    pub label: TimeLabel,
    /// PPS packets after the header packets.
    pub pps_packets: usize,
    /// Whether they rebuild the live clock model exactly ([`PpsReplay::is_complete`]).
    pub complete: bool,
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
    scan: ScanId,
    file: FileHandle,
    bytes: u64,
    buffer: SceneBuffer,
    raw_path: PathBuf,
    /// Which echoes make the scene: the same rule `onesite calibrate --session` applies.
    gate: FrameGate,
    replay: ReplayInfo,
}

/// A recording asked for and not yet started (it starts at the next measurement packet).
#[derive(Debug, Clone)]
struct Armed {
    scan: ScanId,
    raw_path: PathBuf,
    buffer: SceneBufferConfig,
}

/// What the data task needs besides its input.
pub struct DataTask {
    /// Where the RXP bytes come from.
    pub source: RxpSource,
    /// Decoder settings.
    pub scan: ScanConfig,
    /// Reconnection.
    pub links: LinkConfig,
    /// The GPS week of the PPS labels (from the POS); the stream is opened once it is known.
    pub week: watch::Receiver<Option<u32>>,
    /// Host clock.
    pub clock: SharedClock,
    /// The session's file writer (recordings).
    pub writer: Writer,
    /// Counts the link's bytes.
    pub meter: LinkMeter,
}

/// Reads the RXP input until cancelled, reconnecting with back-off.
pub async fn run_data(
    task: DataTask,
    mut commands: mpsc::Receiver<ScannerCommand>,
    tx: mpsc::Sender<ScannerEvent>,
    cancel: CancellationToken,
) {
    let span = tracing::info_span!("scanner.data");
    let DataTask {
        source,
        scan,
        links,
        mut week,
        clock,
        writer,
        meter,
    } = task;
    async move {
        let mut backoff = Backoff::from_config(&links);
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
            let opened = tokio::select! {
                () = cancel.cancelled() => break,
                r = RxpTransport::open(&source) => r,
            };
            match opened {
                Ok(mut transport) => {
                    send_link(&tx, &clock, true, format!("reading {source}")).await;
                    let mut config = scan;
                    config.label = TimeLabel::GpsWeek { week: w };
                    config.emit_packets = true;
                    let mut valid = ValidSpan::default();
                    let (why, lost) = read_stream(
                        &mut transport,
                        config,
                        &clock,
                        &writer,
                        &mut valid,
                        &meter,
                        &mut commands,
                        &tx,
                        &cancel,
                    )
                    .await;
                    backoff.held_valid(valid.duration());
                    send_link(&tx, &clock, false, why.clone()).await;
                    // After the link's end, so the core knows why the recording stopped.
                    if let Some(scan) = lost {
                        let _ = tx
                            .send(ScannerEvent::SceneFailed { scan, reason: why })
                            .await;
                    }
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

#[allow(clippy::too_many_arguments)]
async fn read_stream(
    transport: &mut RxpTransport,
    config: ScanConfig,
    clock: &SharedClock,
    writer: &Writer,
    valid: &mut ValidSpan,
    meter: &LinkMeter,
    commands: &mut mpsc::Receiver<ScannerCommand>,
    tx: &mpsc::Sender<ScannerEvent>,
    cancel: &CancellationToken,
) -> (String, Option<ScanId>) {
    let mut armed: Option<Armed> = None;
    let label = config.label;
    let mut decoder = ScanDecoder::new(config);
    let mut replay = PpsReplay::new();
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
    let connection = meter.connection();
    let mut received = 0u64;
    let count = |decoder: &ScanDecoder, received: u64, pending: &BytesMut| {
        let s = decoder.framer().stats();
        connection.update(
            received,
            s.packet_bytes,
            s.discarded_bytes(),
            pending.len() as u64,
        );
    };
    let result = loop {
        let n = tokio::select! {
            () = cancel.cancelled() => break "cancelled".to_owned(),
            cmd = commands.recv() => {
                match cmd {
                    Some(ScannerCommand::Arm { scan, raw_path, buffer }) => {
                        if let Some(r) = recording.take() {
                            let _ = r.file.close().await;
                        }
                        armed = Some(Armed { scan, raw_path, buffer });
                        let _ = tx.send(ScannerEvent::Armed { scan }).await;
                    }
                    Some(ScannerCommand::Disarm { scan }) => {
                        if armed.as_ref().is_some_and(|a| a.scan == scan) {
                            armed = None;
                        }
                        if let Some(r) = recording.take_if(|r| r.scan == scan) {
                            let _ = r.file.close().await;
                        }
                    }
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
        let host_ns = clock.now_ns();
        received += n as u64;
        let bytes = &chunk[..n];
        // The window always follows the stream (from the current packet on): the prologue,
        // the start of a recording and the raw PPS packets are cut from it.
        window.extend_from_slice(bytes);
        if let Some(rec) = &mut recording {
            rec.bytes += n as u64;
            if rec
                .file
                .append(Bytes::copy_from_slice(bytes))
                .await
                .is_err()
            {
                let scan = rec.scan;
                recording = None;
                let _ = tx
                    .send(ScannerEvent::SceneFailed {
                        scan,
                        reason: "recording the scan failed: the file writer has stopped".into(),
                    })
                    .await;
            }
        }
        pending.extend_from_slice(bytes);
        count(&decoder, received, &pending);
        loop {
            let event = match decoder.decode(&mut pending) {
                Ok(Some(e)) => {
                    valid.saw(host_ns);
                    e
                }
                Ok(None) => break,
                Err(error) => {
                    rejected += 1;
                    tracing::debug!(%error, "RXP packet rejected");
                    continue;
                }
            };
            match event {
                ScanEvent::Packet {
                    offset, id, packet, ..
                } => {
                    // Where this packet starts in `window`; 0 when the window was reset past
                    // it (never an underflow, never past the end).
                    let at = usize::try_from(offset.saturating_sub(window_start))
                        .unwrap_or(usize::MAX)
                        .min(window.len());
                    if prologue.is_none() && !is_prologue_packet(id) {
                        prologue = Some(window[..at].to_vec());
                    }
                    let starts = recording.is_none()
                        && armed.is_some()
                        && prologue.is_some()
                        && !is_prologue_packet(id);
                    if starts {
                        if let (Some(a), Some(pro)) = (armed.take(), prologue.as_ref()) {
                            let info = ReplayInfo {
                                label: label.shifted(replay.label_offset_ns()).unwrap_or(label),
                                pps_packets: replay.packets(),
                                complete: replay.is_complete(),
                            };
                            let head = [pro.as_slice(), &replay.prefix()].concat();
                            match start_recording(writer, &a, &head, &window[at..], info).await {
                                Ok(r) => recording = Some(r),
                                Err(reason) => {
                                    let _ = tx
                                        .send(ScannerEvent::SceneFailed {
                                            scan: a.scan,
                                            reason,
                                        })
                                        .await;
                                }
                            }
                        }
                    }
                    // After the recording's start: a PPS packet that starts a recording is in
                    // its stream, not in its replay prefix.
                    match packet.as_ref() {
                        Packet::Header(_) => replay.clear(),
                        Packet::PpsSync(_) => {
                            let end = decoder.framer().stream_offset();
                            let len = usize::try_from(end.saturating_sub(offset)).unwrap_or(0);
                            if let Some(raw) = window.get(at..at.saturating_add(len)) {
                                replay.on_packet(offset, raw);
                            }
                        }
                        _ => {}
                    }
                    if prologue.is_some() {
                        // Forget the bytes before this packet.
                        let _ = window.split_to(at);
                        window_start = offset;
                    }
                }
                ScanEvent::Pps { pps, verdict } => {
                    let label_offset = decoder.tagger().clock().label_offset_ns();
                    replay.on_pps(pps.stream_offset, verdict, label_offset);
                }
                ScanEvent::Echo(rec) => {
                    if rec.lock != lock {
                        lock = rec.lock;
                        let _ = tx.send(ScannerEvent::Lock(lock)).await;
                    }
                    if let Some(r) = &mut recording {
                        if r.gate.keeps() {
                            push_echo_record(&mut r.buffer, &rec);
                        }
                    }
                }
                other => {
                    let Some(r) = &mut recording else { continue };
                    match r.gate.on_event(&other) {
                        Some(true) => {
                            let _ = tx.send(ScannerEvent::FrameStarted { scan: r.scan }).await;
                        }
                        Some(false) => {
                            if let Some(r) = recording.take() {
                                finish_recording(r, tx).await;
                            }
                        }
                        None => {}
                    }
                }
            }
        }
        count(&decoder, received, &pending);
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
        if window.len() > (16 << 20) {
            // No packet boundary seen for 16 MiB: the stream is garbage; keep memory bounded.
            window_start += window.len() as u64;
            window.clear();
        }
    };
    let lost = match (recording, armed) {
        (Some(r), _) => {
            let _ = r.file.close().await;
            Some(r.scan)
        }
        (None, Some(a)) => Some(a.scan),
        (None, None) => None,
    };
    (result, lost)
}

/// Creates the recording: `head` (the header packets and the PPS replay prefix), then the
/// stream from the packet that starts it.
async fn start_recording(
    writer: &Writer,
    armed: &Armed,
    head: &[u8],
    from_packet: &[u8],
    replay: ReplayInfo,
) -> Result<Recording, String> {
    let path = &armed.raw_path;
    let file = writer
        .recording(path)
        .await
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let gone = |_| {
        format!(
            "cannot write {}: the file writer has stopped",
            path.display()
        )
    };
    file.append(Bytes::copy_from_slice(head))
        .await
        .map_err(gone)?;
    file.append(Bytes::copy_from_slice(from_packet))
        .await
        .map_err(gone)?;
    Ok(Recording {
        scan: armed.scan,
        file,
        bytes: (head.len() + from_packet.len()) as u64,
        buffer: SceneBuffer::new(armed.buffer),
        raw_path: path.clone(),
        gate: FrameGate::first_frame(),
        replay,
    })
}

async fn finish_recording(r: Recording, tx: &mpsc::Sender<ScannerEvent>) {
    let mut buffer = r.buffer;
    buffer.note_raw_bytes(r.bytes);
    let scene = buffer.finish();
    let scan = r.scan;
    let replay = r.replay;
    match r.file.finish_recording().await {
        Ok(recorded) => {
            let _ = tx
                .send(ScannerEvent::SceneComplete {
                    scan,
                    scene: Box::new(scene),
                    recorded,
                    replay,
                })
                .await;
        }
        Err(e) => {
            let reason = format!("finishing {} failed: {e}", r.raw_path.display());
            let _ = tx.send(ScannerEvent::SceneFailed { scan, reason }).await;
        }
    }
}
