//! A scene from the scanner's RXP stream, bytes as they arrive: the raw bytes to disk
//! (optional), the stream decoded and time-tagged ([`crate::scan::ScanDecoder`]) and the echoes
//! offered to the [`SceneBuffer`]. The same path serves the daemon (live socket bytes) and
//! `onesite calibrate` (a recorded `.rxp`).

use std::io::{self, Read};
use std::path::Path;

use nalgebra::Vector3;
use onesite_rxp::{Measurement, RxpError};

use super::provenance::{StreamDigest, StreamHasher};
use super::scene::{RawSceneRecorder, Scene, SceneBuffer, SceneBufferConfig};
use crate::scan::feed::{read_ahead_with, SliceFeeder};
use crate::scan::ranges::{decode_ranges, RangePlan, RangeReport, RangeSink};
use crate::scan::{EchoRecord, ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use crate::timetag::LockState;

/// Offers one time-tagged echo to the buffer: echoes without GPS time are only counted;
/// echoes in holdover are kept but count as not PPS-locked. The same statistics as
/// [`push_tagged_echo`] (the range is the echo's, not the norm of its position), so that the
/// daemon's scene and the replayed one are equal.
pub fn push_echo_record(buffer: &mut SceneBuffer, rec: &EchoRecord) {
    match rec.gps {
        Some(time) => {
            buffer.push_lazy(
                time,
                rec.lock == LockState::Locked,
                rec.range_m,
                rec.reflectance_db,
                rec.amplitude_db,
                || Vector3::from(rec.xyz_socs_m),
            );
        }
        None => buffer.push_untimed(),
    }
}

/// [`push_echo_record`] for an echo of the decoder's fast path: the threshold is applied
/// before the SOCS position is computed (only kept echoes pay for it).
#[inline]
pub fn push_tagged_echo(buffer: &mut SceneBuffer, echo: &TaggedEcho<'_>) {
    match echo.tag.gps {
        Some(time) => {
            let e = echo.echo;
            buffer.push_lazy(
                time,
                echo.tag.lock == LockState::Locked,
                e.range_m,
                e.reflectance_db,
                e.amplitude_db,
                || Vector3::from(echo.xyz_socs_m()),
            );
        }
        None => buffer.push_untimed(),
    }
}

/// Which echoes of a stream make the scene. The daemon records a scan from its arming on and
/// keeps the echoes of its frame scan only: from the first `frame_start` to the `frame_stop`
/// (or `meas_stop`) after it ([`FrameGate::first_frame`]). `onesite calibrate --session`
/// replays a recording with the same gate, so that live and offline scenes hold the same
/// echoes; a file given with `--scene` keeps every echo ([`FrameGate::every_echo`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameGate {
    /// Every echo of the stream.
    Every,
    /// Before the first `frame_start`: echoes are not part of the scene.
    WaitingForFrame,
    /// Inside the frame scan.
    InFrame,
    /// After the frame scan: nothing more.
    Done,
}

impl FrameGate {
    /// The daemon's rule: the echoes of the first frame scan.
    pub fn first_frame() -> Self {
        Self::WaitingForFrame
    }

    /// Every echo.
    pub fn every_echo() -> Self {
        Self::Every
    }

    /// Whether an echo now belongs to the scene.
    #[inline]
    pub fn keeps(&self) -> bool {
        matches!(self, Self::Every | Self::InFrame)
    }

    /// A `frame_start`; true when it opened the scene.
    pub fn frame_start(&mut self) -> bool {
        let opened = *self == Self::WaitingForFrame;
        if opened {
            *self = Self::InFrame;
        }
        opened
    }

    /// A `frame_stop` or `meas_stop`; true when it closed the scene.
    pub fn frame_end(&mut self) -> bool {
        let closed = *self == Self::InFrame;
        if closed {
            *self = Self::Done;
        }
        closed
    }

    /// Moves on a decoder event (frame markers); what it did: `Some(true)` opened, `Some(false)`
    /// closed the scene.
    pub fn on_event(&mut self, event: &ScanEvent) -> Option<bool> {
        match event {
            ScanEvent::Other(Measurement::FrameStart(_)) => self.frame_start().then_some(true),
            ScanEvent::Other(Measurement::FrameStop | Measurement::MeasStop) => {
                self.frame_end().then_some(false)
            }
            _ => None,
        }
    }
}

/// The decoder's echoes into a scene buffer, rejected packets counted.
struct BufferSink<'a> {
    buffer: &'a mut SceneBuffer,
    errors: &'a mut u64,
    gate: &'a mut FrameGate,
}

impl ScanSink for BufferSink<'_> {
    #[inline]
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        if self.gate.keeps() {
            push_tagged_echo(self.buffer, echo);
        }
    }

    fn event(&mut self, event: ScanEvent) {
        self.gate.on_event(&event);
    }

    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {
        *self.errors += 1;
    }
}

/// A scene being received.
#[derive(Debug)]
pub struct LiveScene {
    recorder: Option<RawSceneRecorder>,
    decoder: ScanDecoder,
    buffer: SceneBuffer,
    /// Stream bytes not decoded yet (the end of an earlier `feed`).
    feeder: SliceFeeder,
    decode_errors: u64,
    gate: FrameGate,
}

impl LiveScene {
    /// Starts a scene; with `raw_path`, the bytes are also written there (see
    /// [`RawSceneRecorder`]).
    pub fn new(
        scan: ScanConfig,
        buffer: SceneBufferConfig,
        raw_path: Option<&Path>,
    ) -> io::Result<Self> {
        Ok(Self {
            recorder: raw_path.map(RawSceneRecorder::create).transpose()?,
            decoder: ScanDecoder::new(scan),
            buffer: SceneBuffer::new(buffer),
            feeder: SliceFeeder::new(),
            decode_errors: 0,
            gate: FrameGate::every_echo(),
        })
    }

    /// Keeps only the echoes `gate` lets through (default: every echo).
    pub fn with_gate(mut self, gate: FrameGate) -> Self {
        self.gate = gate;
        self
    }

    /// Where the gate is.
    pub fn gate(&self) -> FrameGate {
        self.gate
    }

    /// Takes the next bytes of the stream.
    pub fn feed(&mut self, bytes: &[u8]) -> io::Result<()> {
        if let Some(rec) = &mut self.recorder {
            rec.write(bytes)?;
        }
        self.buffer.note_raw_bytes(bytes.len() as u64);
        let mut sink = BufferSink {
            buffer: &mut self.buffer,
            errors: &mut self.decode_errors,
            gate: &mut self.gate,
        };
        let decoder = &mut self.decoder;
        self.feeder.feed(bytes, |data| {
            let mut pos = 0;
            decoder.decode_slice(data, &mut pos, false, &mut sink);
            pos
        });
        Ok(())
    }

    /// The buffer so far (statistics, kept points).
    pub fn buffer(&self) -> &SceneBuffer {
        &self.buffer
    }

    /// Packets the decoder could not decode (each costs that packet only).
    pub fn decode_errors(&self) -> u64 {
        self.decode_errors
    }

    /// Ends the stream: drains the decoder, finishes the raw file; returns the scene.
    pub fn finish(self) -> io::Result<Scene> {
        self.finish_counted().map(|(scene, _)| scene)
    }

    /// [`LiveScene::finish`], with the decode errors of the whole stream, those of its end
    /// (a packet cut by the end of the stream) included.
    pub fn finish_counted(mut self) -> io::Result<(Scene, u64)> {
        let mut sink = BufferSink {
            buffer: &mut self.buffer,
            errors: &mut self.decode_errors,
            gate: &mut self.gate,
        };
        let decoder = &mut self.decoder;
        self.feeder.finish(|data| {
            let mut pos = 0;
            decoder.decode_slice(data, &mut pos, true, &mut sink);
            pos
        });
        if let Some(rec) = self.recorder.take() {
            rec.finish()?;
        }
        Ok((self.buffer.finish(), self.decode_errors))
    }
}

/// A stream read into a scene ([`read_scene`]).
#[derive(Debug)]
pub struct ReadScene {
    /// The scene.
    pub scene: Scene,
    /// Packets that could not be decoded.
    pub decode_errors: u64,
    /// Size, SHA-256 and first bytes of the stream, hashed on the reading thread as it was
    /// read (for the calibration file's `[inputs]`, without reading the file again).
    pub digest: StreamDigest,
    /// What the byte ranges did, for a file decoded in ranges ([`read_scene_file`]).
    pub ranges: Option<RangeReport>,
}

/// Reads a recorded RXP stream into a scene in 4 MiB reads on a second thread (overlapped
/// with the decoding, [`read_ahead_with`], which also hashes the bytes); `progress` gets the
/// bytes read so far after each. Every echo of the stream is offered to the buffer.
pub fn read_scene<R: Read + Send>(
    input: R,
    scan: ScanConfig,
    buffer: SceneBufferConfig,
    progress: impl FnMut(u64),
) -> io::Result<ReadScene> {
    read_scene_gated(input, scan, buffer, FrameGate::every_echo(), progress)
}

/// [`read_scene`] keeping only the echoes `gate` lets through (the daemon's recordings:
/// [`FrameGate::first_frame`]).
pub fn read_scene_gated<R: Read + Send>(
    input: R,
    scan: ScanConfig,
    buffer: SceneBufferConfig,
    gate: FrameGate,
    mut progress: impl FnMut(u64),
) -> io::Result<ReadScene> {
    let mut live = LiveScene::new(scan, buffer, None)?.with_gate(gate);
    let mut total = 0u64;
    let mut failed = None;
    let mut hasher = StreamHasher::new();
    read_ahead_with(
        input,
        4 << 20,
        |piece| hasher.update(piece),
        |piece| {
            if failed.is_none() {
                if let Err(e) = live.feed(piece) {
                    failed = Some(e);
                }
            }
            total += piece.len() as u64;
            progress(total);
        },
    )?;
    if let Some(e) = failed {
        return Err(e);
    }
    let (scene, decode_errors) = live.finish_counted()?;
    Ok(ReadScene {
        scene,
        decode_errors,
        digest: hasher.finish(),
        ranges: None,
    })
}

/// The echoes of one byte range of a file into a scene buffer ([`read_scene_file`]).
struct SceneRange {
    buffer: SceneBuffer,
    errors: u64,
}

impl ScanSink for SceneRange {
    #[inline]
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        push_tagged_echo(&mut self.buffer, echo);
    }

    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {
        self.errors += 1;
    }
}

impl RangeSink for SceneRange {
    fn begin(&mut self, _decoder: &ScanDecoder) {}

    fn append(&mut self, later: Self) {
        self.buffer.append(later.buffer);
        self.errors += later.errors;
    }
}

/// [`read_scene`] of a regular file of `len` bytes, decoded in the byte ranges of `plan` on
/// as many threads ([`crate::scan::ranges`]) while another reads it once more to hash it: the
/// same scene, errors and digest. `progress` gets the bytes decoded so far.
pub fn read_scene_file(
    file: &std::fs::File,
    len: u64,
    scan: ScanConfig,
    buffer: SceneBufferConfig,
    plan: &RangePlan,
    progress: impl Fn(u64) + Sync,
) -> io::Result<ReadScene> {
    let make = || SceneRange {
        buffer: SceneBuffer::new(buffer),
        errors: 0,
    };
    let (decoded, digest) = std::thread::scope(|scope| {
        let hashing = scope.spawn(|| hash_file(file, HASH_READ_BYTES));
        let decoded = decode_ranges(file, len, scan, plan, make, progress);
        let digest = hashing
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        (decoded, digest)
    });
    let (_, mut range, report) = decoded?;
    let digest = digest?;
    range.buffer.note_raw_bytes(report.bytes);
    Ok(ReadScene {
        scene: range.buffer.finish(),
        decode_errors: range.errors,
        digest,
        ranges: Some(report),
    })
}

/// Read size of [`hash_file`], bytes: small enough that the hash reads what was just copied
/// from the cache nearest the core (measured: 4 MiB reads cost 2 GB/s of copying).
const HASH_READ_BYTES: usize = 256 << 10;

/// The [`StreamDigest`] of `file`, to its end as the decoding goes (positioned reads).
fn hash_file(file: &std::fs::File, read_bytes: usize) -> io::Result<StreamDigest> {
    use std::os::unix::fs::FileExt;
    let mut hasher = StreamHasher::new();
    let mut buf = vec![0u8; read_bytes.max(4096)];
    let mut pos = 0u64;
    loop {
        let n = match file.read_at(&mut buf, pos) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        hasher.update(&buf[..n]);
        pos += n as u64;
    }
    Ok(hasher.finish())
}
