//! The previous calibration: the latest file in `history/` beside the calibration file (named
//! by `Calibration::write_atomic` as `<stem>.<created>[.<k>].toml`) created before it.

use std::path::{Path, PathBuf};

use super::Previous;
use crate::calib::file::CalibrationFile;

/// The history folder of a calibration file: `history/` beside it, or the folder it is in when
/// that is already a `history/` folder.
pub fn history_dir(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    if dir.file_name().is_some_and(|n| n == "history") {
        dir
    } else {
        dir.join("history")
    }
}

/// The calibration in [`history_dir`] of `path` with the latest `created` before
/// `created` (RFC 3339 strings compare in time order when written the same way), the file at
/// `path` itself left out. Unreadable files are skipped. `None` when there is none.
pub fn find_previous(path: &Path, created: &str) -> Option<Previous> {
    let dir = history_dir(path);
    let name = path.file_name()?.to_string_lossy().into_owned();
    let stem = name.split('.').next().unwrap_or_default().to_owned();
    let prefix = format!("{stem}.");
    let own = path.canonicalize().ok();
    let mut best: Option<(String, PathBuf, CalibrationFile)> = None;
    for entry in std::fs::read_dir(&dir).ok()?.flatten() {
        let p = entry.path();
        let n = entry.file_name().to_string_lossy().into_owned();
        if !(n.starts_with(&prefix) && n.ends_with(".toml")) {
            continue;
        }
        if own.is_some() && p.canonicalize().ok() == own {
            continue;
        }
        let Ok(file) = CalibrationFile::read(&p) else {
            continue;
        };
        let c = file.calibration.created.clone();
        if c.as_str() >= created {
            continue;
        }
        let better = match &best {
            None => true,
            Some((bc, bp, _)) => (c.as_str(), p.as_path()) > (bc.as_str(), bp.as_path()),
        };
        if better {
            best = Some((c, p, file));
        }
    }
    best.map(|(_, p, file)| Previous {
        path: p.display().to_string(),
        file,
    })
}
