//! A session folder: everything the daemon received, so that `onesite calibrate` can re-run any
//! stop offline. `pos.bin` (raw POS data-port bytes), `scan-NNN.rxp` (raw RXP of each scan),
//! `nmea.log` (raw NMEA bytes), `events.jsonl` (state changes, how each stop ended, sync
//! changes, counts of rejected frames) and `status.json` (the last status, replaced by a
//! rename); for `onesite calibrate --session`, a copy of the site file (and its survey CSV),
//! of the configuration file (`onesite.toml`), and `stop-NNN.toml` for every calibrated stop
//! ([`crate::calib::session_replay::StopReplay`]). The files are written by the daemon's
//! writer thread (`daemon::writer`).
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
    /// A stop ended: done, refused or abandoned.
    Stop {
        /// GPS time of the last navigation solution, ns.
        gps_time_ns: i64,
        /// The stop's number.
        stop: u32,
        /// Its scan's number (`scan-NNN.rxp`), if one was commanded.
        scan: Option<u32>,
        /// `done`, `refused` or `abandoned`.
        outcome: String,
        /// Why, in one sentence (refused and abandoned).
        reason: Option<String>,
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

/// A session folder.
#[derive(Debug)]
pub struct Session {
    folder: PathBuf,
}

impl Session {
    /// Creates `parent/name/` (the name is given by the caller, e.g. from the start time).
    pub fn create(parent: &Path, name: &str) -> Result<Self, SessionError> {
        let folder = parent.join(name);
        fs::create_dir_all(&folder).map_err(|source| SessionError::CreateFolder {
            path: folder.clone(),
            source,
        })?;
        Ok(Self { folder })
    }

    /// The folder.
    pub fn folder(&self) -> &Path {
        &self.folder
    }

    /// The raw capture of a scan: `scan-001.rxp` for the core's scan 1 ...
    pub fn scan_path(&self, scan: onesite_acquisition::ScanId) -> PathBuf {
        self.folder.join(format!("scan-{:03}.rxp", scan.0))
    }
}

/// Replaces a file by one rename of a temporary file beside it, without an fsync: readers see
/// the old or the new content, never a part (for `status.json`, rewritten every second; after a
/// power loss it may be the older one).
pub fn write_replacing(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, bytes)?;
    fs::rename(&tmp, path)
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
    fn scans_are_named_by_their_number_and_events_are_one_json_line() {
        let dir = tempfile::tempdir().unwrap();
        let s = Session::create(dir.path(), "2026-12-12T22-00-00Z").unwrap();
        use onesite_acquisition::ScanId;
        assert_eq!(s.scan_path(ScanId(1)), s.folder().join("scan-001.rxp"));
        assert_eq!(s.scan_path(ScanId(12)), s.folder().join("scan-012.rxp"));
        let line = serde_json::to_string(&Event::Stop {
            gps_time_ns: 5,
            stop: 1,
            scan: Some(1),
            outcome: "refused".into(),
            reason: Some("moved".into()),
        })
        .unwrap();
        assert_eq!(
            line,
            "{\"event\":\"stop\",\"gps_time_ns\":5,\"stop\":1,\"scan\":1,\"outcome\":\"refused\",\"reason\":\"moved\"}"
        );
        write_replacing(&s.folder().join("status.json"), b"{\"state\":\"driving\"}").unwrap();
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
