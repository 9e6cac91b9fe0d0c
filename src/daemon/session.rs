//! A session folder: everything the daemon received, so that `onesite calibrate` can re-run any
//! stop offline. `pos.bin` (raw POS data-port bytes), `scan-NNN.rxp` (raw RXP of each scan),
//! `nmea.log` (raw NMEA bytes), `events.jsonl` (state changes, refusals, sync changes, counts of
//! rejected frames) and `status.json` (the last status line, replaced atomically).
//!
//! A write that fails (disk full, folder unwritable) is reported once as an error, that one
//! capture stops growing, and acquisition goes on: what was written before stays on disk.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

/// Why a session folder could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// The folder could not be created.
    #[error("cannot create session folder {path}: {source}")]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// The IO error.
        source: io::Error,
    },
    /// A capture file could not be opened or written.
    #[error("capture {path} stopped after {written} bytes: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Bytes safely written before the failure.
        written: u64,
        /// The IO error.
        source: io::Error,
    },
}

/// One raw capture file that keeps what it has when the disk fails.
#[derive(Debug)]
pub struct Capture {
    path: PathBuf,
    file: Option<File>,
    written: u64,
    dropped: u64,
}

impl Capture {
    /// Creates (truncates) the capture file.
    pub fn create(path: PathBuf) -> Result<Self, SessionError> {
        let file = File::create(&path).map_err(|source| SessionError::Write {
            path: path.clone(),
            written: 0,
            source,
        })?;
        Ok(Self {
            path,
            file: Some(file),
            written: 0,
            dropped: 0,
        })
    }

    /// Appends bytes. After the first failure the capture is closed and further bytes are only
    /// counted; the error is returned once, on the write that failed.
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), SessionError> {
        let Some(file) = self.file.as_mut() else {
            self.dropped += bytes.len() as u64;
            return Ok(());
        };
        match file.write_all(bytes) {
            Ok(()) => {
                self.written += bytes.len() as u64;
                Ok(())
            }
            Err(source) => {
                self.file = None;
                self.dropped += bytes.len() as u64;
                Err(SessionError::Write {
                    path: self.path.clone(),
                    written: self.written,
                    source,
                })
            }
        }
    }

    /// Flushes to the operating system and asks it to write to disk.
    pub fn sync(&mut self) -> Result<(), SessionError> {
        if let Some(file) = self.file.as_mut() {
            let result = file.flush().and_then(|()| file.sync_data());
            if let Err(source) = result {
                self.file = None;
                return Err(SessionError::Write {
                    path: self.path.clone(),
                    written: self.written,
                    source,
                });
            }
        }
        Ok(())
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes written.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Bytes lost after a write failure.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Whether the capture still accepts bytes.
    pub fn is_healthy(&self) -> bool {
        self.file.is_some()
    }
}

/// One event of the event log.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    /// The orchestrator changed state.
    State {
        /// GPS time, ns since the GPS epoch.
        gps_time_ns: i64,
        /// Previous state.
        from: String,
        /// New state, with its reason where it has one.
        to: String,
    },
    /// A calibration was refused.
    Refusal {
        /// GPS time, ns.
        gps_time_ns: i64,
        /// Why.
        reason: String,
    },
    /// A sync state changed (scanner PPS lock, POS time sync, NMEA/PPS).
    Sync {
        /// Host receive time, ns of the host clock.
        host_time_ns: i64,
        /// Which source.
        source: String,
        /// Its new state.
        state: String,
    },
    /// Counts of rejected frames and discarded bytes of one stream.
    Rejections {
        /// Host time, ns.
        host_time_ns: i64,
        /// Which stream.
        stream: String,
        /// Frames rejected.
        frames_rejected: u64,
        /// Bytes discarded.
        bytes_discarded: u64,
    },
    /// A connection was made or lost.
    Connection {
        /// Host time, ns.
        host_time_ns: i64,
        /// Which link.
        link: String,
        /// What happened.
        what: String,
    },
    /// A calibration file was written.
    Calibration {
        /// GPS time, ns.
        gps_time_ns: i64,
        /// The file.
        path: String,
        /// Residual RMS, m.
        residual_rms_m: f64,
    },
    /// A capture or other file stopped being written.
    DiskError {
        /// Host time, ns.
        host_time_ns: i64,
        /// The error, in one sentence.
        message: String,
    },
}

/// A session folder and its captures.
#[derive(Debug)]
pub struct Session {
    folder: PathBuf,
    events: Capture,
    scans: u32,
}

impl Session {
    /// Creates `parent/name/` (the name is given by the caller, e.g. from the start time).
    pub fn create(parent: &Path, name: &str) -> Result<Self, SessionError> {
        let folder = parent.join(name);
        fs::create_dir_all(&folder).map_err(|source| SessionError::CreateFolder {
            path: folder.clone(),
            source,
        })?;
        let events = Capture::create(folder.join("events.jsonl"))?;
        Ok(Self {
            folder,
            events,
            scans: 0,
        })
    }

    /// The folder.
    pub fn folder(&self) -> &Path {
        &self.folder
    }

    /// Opens a raw capture file inside the session (`pos.bin`, `nmea.log` ...).
    pub fn capture(&self, file_name: &str) -> Result<Capture, SessionError> {
        Capture::create(self.folder.join(file_name))
    }

    /// The path of the next scan's raw capture: `scan-001.rxp`, `scan-002.rxp` ... (the
    /// scanner driver's recorder creates it).
    pub fn next_scan_path(&mut self) -> PathBuf {
        self.scans += 1;
        self.folder.join(format!("scan-{:03}.rxp", self.scans))
    }

    /// Appends an event as one JSON line, flushed at once.
    pub fn log(&mut self, event: &Event) -> Result<(), SessionError> {
        let mut line = serde_json::to_vec(event).unwrap_or_default();
        line.push(b'\n');
        self.events.write(&line)?;
        self.events.sync()
    }

    /// Replaces `status.json` atomically (temporary file, fsync, rename).
    pub fn write_status<T: Serialize>(&self, status: &T) -> Result<(), SessionError> {
        let path = self.folder.join("status.json");
        let text = serde_json::to_vec_pretty(status).unwrap_or_default();
        write_atomically(&path, &text).map_err(|source| SessionError::Write {
            path,
            written: 0,
            source,
        })
    }
}

/// Writes a file atomically: a temporary file beside it, fsync, rename over the target.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut file = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
    }
    fs::rename(&tmp, path)?;
    if let Some(dir) = path.parent() {
        // Make the rename itself durable; not all platforms allow opening a folder.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn captures_and_events_land_in_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Session::create(dir.path(), "2026-12-12T22-00-00Z").unwrap();
        let mut pos = s.capture("pos.bin").unwrap();
        pos.write(b"$GRP").unwrap();
        pos.sync().unwrap();
        let scan = s.next_scan_path();
        assert_eq!(scan, s.folder().join("scan-001.rxp"));
        assert_eq!(s.next_scan_path(), s.folder().join("scan-002.rxp"));
        fs::write(&scan, [1, 2, 3, 4]).unwrap();
        s.log(&Event::Refusal {
            gps_time_ns: 5,
            reason: "moved".into(),
        })
        .unwrap();
        s.write_status(&serde_json::json!({"state": "driving"}))
            .unwrap();
        assert_eq!(fs::read(s.folder().join("pos.bin")).unwrap(), b"$GRP");
        assert!(s.folder().join("scan-001.rxp").exists());
        let events = fs::read_to_string(s.folder().join("events.jsonl")).unwrap();
        assert_eq!(
            events,
            "{\"event\":\"refusal\",\"gps_time_ns\":5,\"reason\":\"moved\"}\n"
        );
        assert!(fs::read_to_string(s.folder().join("status.json"))
            .unwrap()
            .contains("driving"));
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn disk_full_keeps_what_was_written_and_reports_once() {
        // /dev/full accepts the open and fails every write with ENOSPC.
        let mut c = Capture {
            path: "/dev/full".into(),
            file: Some(OpenOptions::new().write(true).open("/dev/full").unwrap()),
            written: 0,
            dropped: 0,
        };
        let err = c.write(&[0; 4096]).unwrap_err();
        assert!(err.to_string().contains("/dev/full"), "{err}");
        assert!(!c.is_healthy());
        c.write(&[0; 10]).unwrap();
        assert_eq!(c.dropped(), 4106);
    }

    #[test]
    fn unwritable_folder_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("file");
        fs::write(&blocker, b"x").unwrap();
        let err = Session::create(&blocker, "s").unwrap_err();
        assert!(
            err.to_string().contains("cannot create session folder"),
            "{err}"
        );
    }
}
