//! A scene from the scanner's RXP stream, bytes as they arrive: the raw bytes to disk
//! (optional), the stream decoded and time-tagged ([`crate::scan::ScanDecoder`]) and the echoes
//! offered to the [`SceneBuffer`]. The same path serves the daemon (live socket bytes) and
//! `onesite calibrate` (a recorded `.rxp`).

use std::io::{self, Read};
use std::path::Path;

use bytes::BytesMut;
use nalgebra::Vector3;

use super::scene::{RawSceneRecorder, Scene, SceneBuffer, SceneBufferConfig};
use crate::extract::ScenePoint;
use crate::scan::{EchoRecord, ScanConfig, ScanDecoder, ScanEvent};
use crate::timetag::LockState;

/// Offers one time-tagged echo to the buffer: echoes without GPS time are only counted;
/// echoes in holdover are kept but count as not PPS-locked.
pub fn push_echo_record(buffer: &mut SceneBuffer, rec: &EchoRecord) {
    match rec.gps {
        Some(time) => {
            let point = ScenePoint {
                time,
                xyz_l_m: Vector3::from(rec.xyz_socs_m),
                reflectance_db: rec.reflectance_db,
                amplitude_db: rec.amplitude_db,
            };
            buffer.push(point, rec.lock == LockState::Locked);
        }
        None => buffer.push_untimed(),
    }
}

/// A scene being received.
#[derive(Debug)]
pub struct LiveScene {
    recorder: Option<RawSceneRecorder>,
    decoder: ScanDecoder,
    buffer: SceneBuffer,
    pending: BytesMut,
    decode_errors: u64,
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
            pending: BytesMut::new(),
            decode_errors: 0,
        })
    }

    /// Takes the next bytes of the stream.
    pub fn feed(&mut self, bytes: &[u8]) -> io::Result<()> {
        if let Some(rec) = &mut self.recorder {
            rec.write(bytes)?;
        }
        self.buffer.note_raw_bytes(bytes.len() as u64);
        self.pending.extend_from_slice(bytes);
        loop {
            let before = self.pending.len();
            match self.decoder.decode(&mut self.pending) {
                Ok(Some(ScanEvent::Echo(rec))) => push_echo_record(&mut self.buffer, &rec),
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(_) => {
                    self.decode_errors += 1;
                    // The decoder consumes the bad packet; never spin on one that it did not.
                    if self.pending.len() == before {
                        break;
                    }
                }
            }
        }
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
    pub fn finish(mut self) -> io::Result<Scene> {
        loop {
            let before = self.pending.len();
            match self.decoder.decode_eof(&mut self.pending) {
                Ok(Some(ScanEvent::Echo(rec))) => push_echo_record(&mut self.buffer, &rec),
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(_) => {
                    self.decode_errors += 1;
                    if self.pending.is_empty() || self.pending.len() == before {
                        break;
                    }
                }
            }
        }
        if let Some(rec) = self.recorder.take() {
            rec.finish()?;
        }
        Ok(self.buffer.finish())
    }
}

/// Reads a recorded RXP stream into a scene in 1 MiB chunks; `progress` gets the bytes read
/// so far after each chunk.
pub fn read_scene<R: Read>(
    mut input: R,
    scan: ScanConfig,
    buffer: SceneBufferConfig,
    mut progress: impl FnMut(u64),
) -> io::Result<(Scene, u64)> {
    let mut live = LiveScene::new(scan, buffer, None)?;
    let mut chunk = vec![0u8; 1 << 20];
    let mut total = 0u64;
    loop {
        let n = match input.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        live.feed(&chunk[..n])?;
        total += n as u64;
        progress(total);
    }
    let errors = live.decode_errors();
    Ok((live.finish()?, errors))
}
