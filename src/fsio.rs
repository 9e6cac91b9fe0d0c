//! The one way onesite replaces a file: a temporary file in the same folder, written and
//! (when durable) fsynced; optionally the previous file kept in a history folder by a hard link;
//! then one rename over the target and an fsync of the folder. At every instant the target path
//! holds either the complete old file or the complete new one, whatever crash comes between.
//!
//! The steps are named by [`Step`]; [`write_with`] calls a [`Steps`] hook after each of them,
//! so a test can stop the write there as a crash would ([`write`] passes [`NoFaults`], a no-op
//! the compiler removes).

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A step of a replacing write, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Step {
    /// The new content is in the temporary file (maybe only in the page cache).
    TempWritten,
    /// The temporary file is fsynced (skipped by [`Durability::Cached`], the hook still runs).
    TempSynced,
    /// The previous file is linked (or copied) into history (only with a history destination).
    HistoryLinked,
    /// The temporary file is renamed over the target.
    Renamed,
    /// The folder is fsynced: the rename is durable.
    FolderSynced,
}

impl Step {
    /// Every step, in order.
    pub const ALL: [Step; 5] = [
        Step::TempWritten,
        Step::TempSynced,
        Step::HistoryLinked,
        Step::Renamed,
        Step::FolderSynced,
    ];
}

/// Called after each step; an error stops the write there (returned to the caller), as a crash
/// at that point would.
pub trait Steps {
    /// The write has just done `step`.
    fn after(&mut self, step: Step) -> io::Result<()>;
}

/// The production hook: nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoFaults;

impl Steps for NoFaults {
    #[inline(always)]
    fn after(&mut self, _: Step) -> io::Result<()> {
        Ok(())
    }
}

/// Whether the write must survive a power loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// fsync the file and the folder (calibration files, exports).
    Synced,
    /// No fsync: readers see the old or the new content, never a part, but after a power loss
    /// it may be the older one (`status.json`, rewritten every second).
    Cached,
}

/// How to replace a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options<'a> {
    /// fsync or not.
    pub durability: Durability,
    /// Where to keep the previous file (a path in a history folder, which is created), if
    /// there is one at the target: hard-linked there before the rename (copied and synced where
    /// the file system has no hard links). An existing file there is never overwritten.
    pub keep_previous: Option<&'a Path>,
}

impl Default for Options<'_> {
    fn default() -> Self {
        Self {
            durability: Durability::Synced,
            keep_previous: None,
        }
    }
}

/// A replacing write that failed, with the file it was at.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct WriteError {
    /// The file or folder the failing step worked on.
    pub path: PathBuf,
    /// The step that failed or after which the write was stopped.
    pub step: Step,
    /// The error.
    pub source: io::Error,
}

/// Replaces `path` by `bytes` (see the module). Returns where the previous file was kept, if
/// `options.keep_previous` was given and a file was there.
pub fn write(
    path: &Path,
    bytes: &[u8],
    options: Options<'_>,
) -> Result<Option<PathBuf>, WriteError> {
    write_with(path, bytes, options, &mut NoFaults)
}

/// [`write`] with a hook after each step (tests stop the write there).
pub fn write_with<S: Steps>(
    path: &Path,
    bytes: &[u8],
    options: Options<'_>,
    steps: &mut S,
) -> Result<Option<PathBuf>, WriteError> {
    let dir = folder_of(path);
    let tmp = temp_path(&dir, path);
    let result = replace(path, &dir, &tmp, bytes, options, steps);
    if result.is_err() {
        // Best effort: a crash would leave the temporary file, an error need not.
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn replace<S: Steps>(
    path: &Path,
    dir: &Path,
    tmp: &Path,
    bytes: &[u8],
    options: Options<'_>,
    steps: &mut S,
) -> Result<Option<PathBuf>, WriteError> {
    let synced = options.durability == Durability::Synced;
    let at = |p: &Path, step: Step| {
        let path = p.to_owned();
        move |source| WriteError { path, step, source }
    };
    fs::create_dir_all(dir).map_err(at(dir, Step::TempWritten))?;
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)
        .map_err(at(tmp, Step::TempWritten))?;
    file.write_all(bytes).map_err(at(tmp, Step::TempWritten))?;
    steps
        .after(Step::TempWritten)
        .map_err(at(tmp, Step::TempWritten))?;
    if synced {
        file.sync_all().map_err(at(tmp, Step::TempSynced))?;
    }
    drop(file);
    steps
        .after(Step::TempSynced)
        .map_err(at(tmp, Step::TempSynced))?;
    let mut kept = None;
    if let Some(dest) = options.keep_previous {
        if path.exists() {
            keep(path, dest, synced).map_err(at(dest, Step::HistoryLinked))?;
            kept = Some(dest.to_owned());
            steps
                .after(Step::HistoryLinked)
                .map_err(at(dest, Step::HistoryLinked))?;
        }
    }
    fs::rename(tmp, path).map_err(at(path, Step::Renamed))?;
    steps
        .after(Step::Renamed)
        .map_err(at(path, Step::Renamed))?;
    if synced {
        sync_folder(dir);
    }
    steps
        .after(Step::FolderSynced)
        .map_err(at(dir, Step::FolderSynced))?;
    Ok(kept)
}

/// Links (else copies) `path` to `dest`, never overwriting; fsyncs what it made durable.
fn keep(path: &Path, dest: &Path, synced: bool) -> io::Result<()> {
    let history = folder_of(dest);
    fs::create_dir_all(&history)?;
    if let Err(link_error) = fs::hard_link(path, dest) {
        if dest.exists() {
            return Err(link_error);
        }
        let mut out = OpenOptions::new().write(true).create_new(true).open(dest)?;
        io::copy(&mut File::open(path)?, &mut out)?;
        if synced {
            out.sync_all()?;
        }
    }
    if synced {
        sync_folder(&history);
    }
    Ok(())
}

/// The folder of `path` (`.` for a bare file name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// `.NAME.tmp-PID-N` beside the target: hidden, unique within and across processes.
fn temp_path(dir: &Path, path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// fsyncs a folder, persisting the renames and links in it; not every platform allows opening
/// a folder, so a failure is ignored.
fn sync_folder(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct FailAfter(Step);

    impl Steps for FailAfter {
        fn after(&mut self, step: Step) -> io::Result<()> {
            if step == self.0 {
                Err(io::Error::other("injected"))
            } else {
                Ok(())
            }
        }
    }

    #[test]
    fn cached_replacement_and_no_temporary_left_after_a_failure() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("status.json");
        let cached = Options {
            durability: Durability::Cached,
            keep_previous: None,
        };
        write(&path, b"one", cached).unwrap();
        write(&path, b"two", cached).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        let err =
            write_with(&path, b"three", cached, &mut FailAfter(Step::TempSynced)).unwrap_err();
        assert_eq!(err.step, Step::TempSynced);
        assert!(err.to_string().starts_with("cannot write "), "{err}");
        assert_eq!(fs::read(&path).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("status.json")]);
    }

    #[test]
    fn history_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.toml");
        let dest = dir.path().join("history").join("a.old.toml");
        let opts = Options {
            keep_previous: Some(&dest),
            ..Options::default()
        };
        assert_eq!(write(&path, b"1", opts).unwrap(), None);
        assert_eq!(write(&path, b"2", opts).unwrap(), Some(dest.clone()));
        assert_eq!(fs::read(&dest).unwrap(), b"1");
        let err = write(&path, b"3", opts).unwrap_err();
        assert_eq!(err.step, Step::HistoryLinked);
        assert_eq!(fs::read(&dest).unwrap(), b"1");
        assert_eq!(fs::read(&path).unwrap(), b"2");
    }
}
