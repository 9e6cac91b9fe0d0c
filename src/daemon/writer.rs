//! The daemon's one file writer: a thread that owns every file of the session (raw captures,
//! scan recordings, the event log, `status.json`, the calibration file) and takes its work from
//! a bounded queue, so that no disk call ever runs on the async runtime. A full queue makes the
//! sender wait (back-pressure on that link), never drops bytes silently.
//!
//! A capture that fails (disk full, folder gone) is reported once on the failure channel and
//! stops growing; what was written before stays on disk.

use std::collections::{HashMap, HashSet};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use bytes::Bytes;
use tokio::sync::{mpsc, oneshot};

use super::session::{Capture, SessionError};
use crate::calib::scene::FinishedRecording;
use crate::calib::RawSceneRecorder;
use crate::fsio;

/// Work items of the writer queue.
enum Job {
    OpenCapture {
        id: u64,
        path: PathBuf,
        reply: oneshot::Sender<Result<(), SessionError>>,
    },
    OpenRecording {
        id: u64,
        path: PathBuf,
        reply: oneshot::Sender<io::Result<()>>,
    },
    Append {
        id: u64,
        bytes: Bytes,
    },
    FinishRecording {
        id: u64,
        reply: oneshot::Sender<io::Result<FinishedRecording>>,
    },
    Close {
        id: u64,
        reply: Option<oneshot::Sender<Result<u64, SessionError>>>,
    },
    Replace {
        path: PathBuf,
        bytes: Vec<u8>,
    },
    Run(Box<dyn FnOnce() + Send>),
}

enum Open {
    Capture(Capture),
    Recording(Result<RawSceneRecorder, ()>, PathBuf),
}

/// A write that failed, reported once per file.
#[derive(Debug)]
pub struct WriteFailure {
    /// The file.
    pub path: PathBuf,
    /// The error, in one sentence.
    pub message: String,
}

/// The handle every task writes through (cheap to clone).
#[derive(Clone)]
pub struct Writer {
    tx: mpsc::Sender<Job>,
    next_id: Arc<AtomicU64>,
}

impl std::fmt::Debug for Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Writer").finish_non_exhaustive()
    }
}

/// Why a request could not reach the writer.
#[derive(Debug, thiserror::Error)]
#[error("the file writer has stopped")]
pub struct WriterGone;

/// An open file of the writer.
#[derive(Debug, Clone)]
pub struct FileHandle {
    writer: Writer,
    id: u64,
}

impl Writer {
    /// Starts the writer thread with a queue of `capacity` jobs; write failures go to the
    /// returned receiver (at most one per file; more are counted by the files themselves).
    pub fn start(capacity: usize) -> io::Result<(Self, mpsc::Receiver<WriteFailure>)> {
        let (tx, mut rx) = mpsc::channel::<Job>(capacity.max(1));
        let (fail_tx, fail_rx) = mpsc::channel(64);
        std::thread::Builder::new()
            .name("onesite-writer".into())
            .spawn(move || {
                let mut files: HashMap<u64, Open> = HashMap::new();
                let mut failing = HashSet::new();
                while let Some(job) = rx.blocking_recv() {
                    run_job(job, &mut files, &mut failing, &fail_tx);
                }
                sync_captures(&mut files);
            })?;
        Ok((Self::with_queue(tx), fail_rx))
    }

    /// The same writer with its jobs run one at a time, in order, on tokio's blocking pool
    /// instead of its own thread (call inside a runtime). Under tokio's paused clock
    /// (`onesite demo --speed max`) a job in progress then holds the clock, as the blocking
    /// pool does: the disk's time is not simulated, so a slow fsync cannot let simulated time
    /// run past the daemon's deadlines.
    pub fn start_on_blocking_pool(capacity: usize) -> (Self, mpsc::Receiver<WriteFailure>) {
        let (tx, mut rx) = mpsc::channel::<Job>(capacity.max(1));
        let (fail_tx, fail_rx) = mpsc::channel(64);
        tokio::spawn(async move {
            let mut files: HashMap<u64, Open> = HashMap::new();
            let mut failing = HashSet::new();
            while let Some(job) = rx.recv().await {
                let fail = fail_tx.clone();
                let done = tokio::task::spawn_blocking(move || {
                    run_job(job, &mut files, &mut failing, &fail);
                    (files, failing)
                });
                match done.await {
                    Ok(f) => (files, failing) = f,
                    Err(_) => return,
                }
            }
            let _ = tokio::task::spawn_blocking(move || sync_captures(&mut files)).await;
        });
        (Self::with_queue(tx), fail_rx)
    }

    fn with_queue(tx: mpsc::Sender<Job>) -> Self {
        Self {
            tx,
            next_id: Arc::new(AtomicU64::new(1)),
        }
    }

    async fn send(&self, job: Job) -> Result<(), WriterGone> {
        self.tx.send(job).await.map_err(|_| WriterGone)
    }

    /// Creates (truncates) an append-only capture file.
    pub async fn capture(&self, path: &Path) -> Result<FileHandle, SessionError> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let (reply, wait) = oneshot::channel();
        let gone = |path: &Path| SessionError::Write {
            path: path.to_owned(),
            written: 0,
            source: io::Error::other(WriterGone),
        };
        self.send(Job::OpenCapture {
            id,
            path: path.to_owned(),
            reply,
        })
        .await
        .map_err(|_| gone(path))?;
        wait.await.map_err(|_| gone(path))??;
        Ok(FileHandle {
            writer: self.clone(),
            id,
        })
    }

    /// Creates a scan recording (`path.partial` until finished, see [`RawSceneRecorder`]).
    pub async fn recording(&self, path: &Path) -> io::Result<FileHandle> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let (reply, wait) = oneshot::channel();
        self.send(Job::OpenRecording {
            id,
            path: path.to_owned(),
            reply,
        })
        .await
        .map_err(io::Error::other)?;
        wait.await.map_err(io::Error::other)??;
        Ok(FileHandle {
            writer: self.clone(),
            id,
        })
    }

    /// Replaces a small file by one rename (a temporary file beside it), without an fsync: for
    /// `status.json`, rewritten every second.
    pub async fn replace(&self, path: &Path, bytes: Vec<u8>) -> Result<(), WriterGone> {
        self.send(Job::Replace {
            path: path.to_owned(),
            bytes,
        })
        .await
    }

    /// Runs a blocking file job on the writer thread (after everything queued before it) and
    /// returns its result.
    pub async fn run<T, F>(&self, job: F) -> Result<T, WriterGone>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let (reply, wait) = oneshot::channel();
        self.send(Job::Run(Box::new(move || {
            let _ = reply.send(job());
        })))
        .await?;
        wait.await.map_err(|_| WriterGone)
    }
}

impl FileHandle {
    /// Appends bytes (waits while the queue is full).
    pub async fn append(&self, bytes: Bytes) -> Result<(), WriterGone> {
        self.writer.send(Job::Append { id: self.id, bytes }).await
    }

    /// Finishes a recording: flush, fsync, rename into place; its path, size and hash.
    pub async fn finish_recording(self) -> io::Result<FinishedRecording> {
        let (reply, wait) = oneshot::channel();
        self.writer
            .send(Job::FinishRecording { id: self.id, reply })
            .await
            .map_err(io::Error::other)?;
        wait.await.map_err(io::Error::other)?
    }

    /// Closes the file (a capture is synced to disk; a recording keeps its `.partial` file);
    /// the bytes written.
    pub async fn close(self) -> Result<u64, SessionError> {
        let (reply, wait) = oneshot::channel();
        let gone = || SessionError::Write {
            path: PathBuf::new(),
            written: 0,
            source: io::Error::other(WriterGone),
        };
        self.writer
            .send(Job::Close {
                id: self.id,
                reply: Some(reply),
            })
            .await
            .map_err(|_| gone())?;
        wait.await.map_err(|_| gone())?
    }
}

/// Syncs every capture still open when the queue closes.
fn sync_captures(files: &mut HashMap<u64, Open>) {
    for (_, f) in files.drain() {
        if let Open::Capture(mut c) = f {
            let _ = c.sync();
        }
    }
}

/// Runs one job. `failing`: the replaced files whose last write failed (each failure is
/// reported once, until a write succeeds again: the status file is replaced every second).
fn run_job(
    job: Job,
    files: &mut HashMap<u64, Open>,
    failing: &mut HashSet<PathBuf>,
    failures: &mpsc::Sender<WriteFailure>,
) {
    match job {
        Job::OpenCapture { id, path, reply } => {
            let result = Capture::create(path).map(|c| {
                files.insert(id, Open::Capture(c));
            });
            let _ = reply.send(result);
        }
        Job::OpenRecording { id, path, reply } => {
            let result = RawSceneRecorder::create(&path).map(|r| {
                files.insert(id, Open::Recording(Ok(r), path));
            });
            let _ = reply.send(result);
        }
        Job::Append { id, bytes } => match files.get_mut(&id) {
            Some(Open::Capture(c)) => {
                if let Err(e) = c.write(&bytes) {
                    let _ = failures.try_send(WriteFailure {
                        path: c.path().to_owned(),
                        message: e.to_string(),
                    });
                }
            }
            Some(Open::Recording(r, path)) => {
                if let Ok(rec) = r {
                    if let Err(e) = rec.write(&bytes) {
                        let _ = failures.try_send(WriteFailure {
                            path: path.clone(),
                            message: format!("recording {} failed: {e}", path.display()),
                        });
                        *r = Err(());
                    }
                }
            }
            None => {}
        },
        Job::FinishRecording { id, reply } => {
            let result = match files.remove(&id) {
                Some(Open::Recording(Ok(r), _)) => r.finish(),
                Some(Open::Recording(Err(()), path)) => Err(io::Error::other(format!(
                    "an earlier write to {} failed",
                    path.display()
                ))),
                _ => Err(io::Error::other("not a recording")),
            };
            let _ = reply.send(result);
        }
        Job::Close { id, reply } => {
            let result = match files.remove(&id) {
                Some(Open::Capture(mut c)) => c.sync().map(|()| c.written()),
                Some(Open::Recording(Ok(r), _)) => Ok(r.bytes()),
                _ => Ok(0),
            };
            if let Some(reply) = reply {
                let _ = reply.send(result);
            }
        }
        Job::Replace { path, bytes } => {
            // Replaced by one rename, without fsync (rewritten every second).
            let options = fsio::Options {
                durability: fsio::Durability::Cached,
                keep_previous: None,
            };
            match fsio::write(&path, &bytes, options) {
                Err(e) if failing.insert(path.clone()) => {
                    let _ = failures.try_send(WriteFailure {
                        message: e.to_string(),
                        path,
                    });
                }
                Err(_) => {}
                Ok(_) => {
                    failing.remove(&path);
                }
            }
        }
        Job::Run(f) => f(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn captures_recordings_and_replacements_land_in_order() {
        let (w, _fail) = Writer::start(2).unwrap();
        lands_in_order(w).await;
    }

    #[tokio::test(start_paused = true)]
    async fn on_the_blocking_pool_jobs_land_in_order_too() {
        let (w, _fail) = Writer::start_on_blocking_pool(2);
        lands_in_order(w).await;
    }

    /// Under tokio's paused clock, a file job in progress holds the clock: a pending timer
    /// does not fire while the disk works (`--speed max`). The writer's own thread does not.
    #[tokio::test(start_paused = true)]
    async fn a_job_on_the_blocking_pool_holds_the_paused_clock() {
        let slow = || std::thread::sleep(std::time::Duration::from_millis(50));
        let timer = tokio::spawn(tokio::time::sleep(std::time::Duration::from_secs(1)));
        let (pool, _f) = Writer::start_on_blocking_pool(2);
        let t0 = tokio::time::Instant::now();
        pool.run(slow).await.unwrap();
        assert_eq!(t0.elapsed(), std::time::Duration::ZERO);
        assert!(!timer.is_finished());
        let (thread, _f) = Writer::start(2).unwrap();
        thread.run(slow).await.unwrap();
        assert!(t0.elapsed() >= std::time::Duration::from_secs(1));
    }

    async fn lands_in_order(w: Writer) {
        let dir = tempfile::tempdir().unwrap();
        let cap = w.capture(&dir.path().join("pos.bin")).await.unwrap();
        for i in 0..100u8 {
            cap.append(Bytes::from(vec![i; 10])).await.unwrap();
        }
        assert_eq!(cap.close().await.unwrap(), 1000);
        let bytes = std::fs::read(dir.path().join("pos.bin")).unwrap();
        assert_eq!(bytes[999], 99);
        let rec = w.recording(&dir.path().join("scan-001.rxp")).await.unwrap();
        rec.append(Bytes::from_static(b"abc")).await.unwrap();
        assert!(dir.path().join("scan-001.rxp.partial").exists());
        let done = rec.finish_recording().await.unwrap();
        let (path, n) = (done.path, done.bytes);
        assert_eq!(
            (path.file_name().unwrap().to_str().unwrap(), n),
            ("scan-001.rxp", 3)
        );
        w.replace(&dir.path().join("status.json"), b"{}".to_vec())
            .await
            .unwrap();
        let status = w
            .run({
                let p = dir.path().join("status.json");
                move || std::fs::read(p).unwrap()
            })
            .await
            .unwrap();
        assert_eq!(status, b"{}");
    }

    #[cfg(target_os = "linux")]
    #[tokio::test]
    async fn a_failing_capture_is_reported_once() {
        let (w, mut fail) = Writer::start(8).unwrap();
        let cap = w.capture(Path::new("/dev/full")).await.unwrap();
        cap.append(Bytes::from(vec![0; 4096])).await.unwrap();
        cap.append(Bytes::from(vec![0; 10])).await.unwrap();
        let f = fail.recv().await.unwrap();
        assert!(f.message.contains("/dev/full"), "{}", f.message);
        w.run(|| ()).await.unwrap();
        assert!(fail.try_recv().is_err());
    }

    /// A replaced file (the status, every second) that cannot be written is reported once,
    /// and again only after a write of it succeeded in between (before: every second).
    #[tokio::test]
    async fn a_failing_replacement_is_reported_once_until_it_succeeds() {
        let dir = tempfile::tempdir().unwrap();
        // A file where the status's folder should be: every write fails.
        let sub = dir.path().join("sub");
        let path = sub.join("status.json");
        std::fs::write(&sub, b"").unwrap();
        let (w, mut fail) = Writer::start(8).unwrap();
        for _ in 0..5 {
            w.replace(&path, b"{}".to_vec()).await.unwrap();
        }
        w.run(|| ()).await.unwrap();
        assert!(fail.try_recv().is_ok());
        assert!(fail.try_recv().is_err(), "reported more than once");
        std::fs::remove_file(&sub).unwrap();
        w.replace(&path, b"{}".to_vec()).await.unwrap();
        w.run(|| ()).await.unwrap();
        assert!(path.exists());
        std::fs::remove_dir_all(&sub).unwrap();
        std::fs::write(&sub, b"").unwrap();
        w.replace(&path, b"{}".to_vec()).await.unwrap();
        w.run(|| ()).await.unwrap();
        assert!(
            fail.try_recv().is_ok(),
            "a new failure after a success is reported"
        );
    }

    #[tokio::test]
    async fn an_unwritable_recording_is_an_error_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let (w, _fail) = Writer::start(8).unwrap();
        let err = w
            .recording(&dir.path().join("missing/scan-001.rxp"))
            .await
            .unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::NotFound);
    }
}
