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

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use onesite_core::GpsTime;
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

/// One event of the event log, without its time (see [`EventLine`]).
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    /// The orchestrator changed state.
    State {
        /// Previous state.
        from: String,
        /// New state, with its reason where it has one.
        to: String,
    },
    /// A stop ended: done, refused or abandoned.
    Stop {
        /// The stop's number.
        stop: u32,
        /// Its scan's number (`scan-NNN.rxp`), if one was commanded.
        scan: Option<u32>,
        /// `done`, `refused` or `abandoned`.
        outcome: String,
        /// Why, in one sentence (refused and abandoned).
        reason: Option<String>,
    },
    /// The coarse panorama's targets were found and their fine windows planned.
    Windows {
        /// The stop's number.
        stop: u32,
        /// One entry per window, in scan order: `target: pattern (points expected)`.
        windows: Vec<String>,
        /// Surveyed targets the coarse panorama did not find.
        missing: Vec<String>,
        /// Targets found that got no window, with why.
        unplanned: Vec<String>,
        /// Expected scanning time of the windows, s.
        expected_s: f64,
    },
    /// A stop of a session of several was kept: what the operator should do next.
    Guidance {
        /// Stops kept so far.
        kept: u32,
        /// Stops of the session.
        of: u32,
        /// The heading asked for, deg.
        heading_deg: f64,
        /// The sentence for the operator.
        text: String,
    },
    /// A sync state changed (scanner PPS lock, POS time sync, NMEA/PPS).
    Sync {
        /// Which source.
        source: String,
        /// Its new state.
        state: String,
    },
    /// Counts of rejected frames and discarded bytes of one stream.
    Rejections {
        /// Which stream.
        stream: String,
        /// Frames rejected.
        frames_rejected: u64,
        /// Bytes discarded.
        bytes_discarded: u64,
    },
    /// A connection was made or lost.
    Connection {
        /// Which link.
        link: String,
        /// What happened.
        what: String,
    },
    /// A calibration file was written.
    Calibration {
        /// The file.
        path: String,
        /// Residual RMS, m.
        residual_rms_m: f64,
    },
    /// An old session folder was deleted to hold `[sessions]` `keep` or `budget_gb`.
    SessionDeleted {
        /// The folder.
        folder: String,
        /// Bytes it held.
        bytes: u64,
    },
    /// A capture or other file stopped being written.
    DiskError {
        /// The error, in one sentence.
        message: String,
    },
}

/// One line of `events.jsonl`: when (host clock and, where known, GPS time, each as integer
/// ns and as RFC 3339 UTC), then the event's fields.
#[derive(Debug, Clone, Serialize)]
pub struct EventLine<'a> {
    /// Host clock (the host's UTC), RFC 3339 with nanoseconds.
    pub host_time_utc: String,
    /// Host clock, ns since the Unix epoch.
    pub host_time_ns: i64,
    /// GPS time of the event (the latest navigation solution's), ns since the GPS epoch;
    /// `null` before the POS gives one.
    pub gps_time_ns: Option<i64>,
    /// The same GPS time as RFC 3339 UTC (leap seconds of its date applied).
    pub gps_time_utc: Option<String>,
    /// What happened.
    #[serde(flatten)]
    pub event: &'a Event,
}

impl<'a> EventLine<'a> {
    /// The line of `event` at host time `host_time_ns` and GPS time `gps_time`.
    pub fn new(host_time_ns: i64, gps_time: Option<GpsTime>, event: &'a Event) -> Self {
        Self {
            host_time_utc: rfc3339_utc(i128::from(host_time_ns)),
            host_time_ns,
            gps_time_ns: gps_time.map(GpsTime::ns),
            gps_time_utc: gps_time.map(|t| {
                let (s, ns) = t.to_unix_utc();
                rfc3339_utc(i128::from(s) * 1_000_000_000 + i128::from(ns))
            }),
            event,
        }
    }

    /// The JSON line, with its newline.
    pub fn to_json_line(&self) -> Vec<u8> {
        let mut line = serde_json::to_vec(self).unwrap_or_default();
        line.push(b'\n');
        line
    }
}

/// Unix ns as RFC 3339 UTC (`2026-12-17T01:06:11.123456789Z`); out of range as the number.
pub fn rfc3339_utc(unix_ns: i128) -> String {
    time::OffsetDateTime::from_unix_timestamp_nanos(unix_ns)
        .ok()
        .and_then(|t| {
            t.format(&time::format_description::well_known::Rfc3339)
                .ok()
        })
        .unwrap_or_else(|| format!("{unix_ns} ns since 1970"))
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

/// The name of a session folder started at host time `unix_ns` (ns since the Unix epoch): its
/// RFC 3339 UTC time with `-` for `:`, e.g. `2026-12-12T22-00-00Z` (a fraction of a second is
/// kept when there is one: `2026-12-12T22-00-00.25Z`).
pub fn session_name(unix_ns: i64) -> String {
    super::run::rfc3339(unix_ns).replace(':', "-")
}

/// Whether a folder name is one [`session_name`] makes (`YYYY-MM-DDTHH-MM-SS[.fraction]Z`):
/// only such folders are ever deleted by the retention of old sessions.
pub fn is_session_name(name: &str) -> bool {
    let b = name.as_bytes();
    let Some(rest) = b.strip_suffix(b"Z") else {
        return false;
    };
    if rest.len() < 19 {
        return false;
    }
    let (stamp, fraction) = rest.split_at(19);
    let stamp_ok = stamp.iter().enumerate().all(|(i, c)| match i {
        4 | 7 | 13 | 16 => *c == b'-',
        10 => *c == b'T',
        _ => c.is_ascii_digit(),
    });
    let fraction_ok = match fraction {
        [] => true,
        [b'.', digits @ ..] => !digits.is_empty() && digits.iter().all(u8::is_ascii_digit),
        _ => false,
    };
    stamp_ok && fraction_ok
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
        let event = Event::Stop {
            stop: 1,
            scan: Some(1),
            outcome: "refused".into(),
            reason: Some("moved".into()),
        };
        // 2026-12-12T22:00:00Z on the host; GPS 18 leap seconds ahead.
        let host_ns = 1_797_112_800_000_000_000;
        let gps = GpsTime::from_unix_utc(1_797_112_800, 500);
        let line =
            String::from_utf8(EventLine::new(host_ns, Some(gps), &event).to_json_line()).unwrap();
        assert_eq!(
            line,
            format!(
                "{{\"host_time_utc\":\"2026-12-12T22:00:00Z\",\"host_time_ns\":{host_ns},\
                 \"gps_time_ns\":{},\"gps_time_utc\":\"2026-12-12T22:00:00.0000005Z\",\
                 \"event\":\"stop\",\"stop\":1,\"scan\":1,\"outcome\":\"refused\",\
                 \"reason\":\"moved\"}}\n",
                gps.ns()
            )
        );
        assert_eq!(
            (gps.ns() - (host_ns - 315_964_800_000_000_000)) / 1_000_000_000,
            18,
            "GPS is 18 s ahead of UTC in 2026"
        );
        let unknown = EventLine::new(0, None, &event).to_json_line();
        assert!(String::from_utf8(unknown)
            .unwrap()
            .starts_with("{\"host_time_utc\":\"1970-01-01T00:00:00Z\",\"host_time_ns\":0,\"gps_time_ns\":null,\"gps_time_utc\":null,"));
    }

    #[test]
    fn session_names_are_recognised_and_nothing_else() {
        let name = session_name(1_797_112_800_000_000_000);
        assert_eq!(name, "2026-12-12T22-00-00Z");
        assert!(is_session_name(&name));
        assert!(is_session_name(&session_name(1_797_112_800_250_000_000)));
        for other in [
            "session",
            "history",
            "2026-12-12T22:00:00Z",
            "2026-12-12T22-00-00",
            "2026-12-12T22-00-00.Z",
            "2026-12-12 22-00-00Z",
            "x2026-12-12T22-00-00Z",
            "2026-12-12T22-00-00Zx",
        ] {
            assert!(!is_session_name(other), "{other}");
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn disk_full_keeps_what_was_written_and_reports_once() {
        // /dev/full accepts the open and fails every write with ENOSPC.
        let mut c = Capture {
            path: "/dev/full".into(),
            file: Some(
                fs::OpenOptions::new()
                    .write(true)
                    .open("/dev/full")
                    .unwrap(),
            ),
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
