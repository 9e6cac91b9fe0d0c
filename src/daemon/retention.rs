//! Retention of the session folders: beyond a configured count or disk budget the oldest are
//! deleted first, never the running one, and only folders named as sessions
//! ([`super::session::is_session_name`]). [`plan`] decides from a listing, without I/O;
//! [`list`] and [`apply`] read and delete.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use super::session::is_session_name;

/// One session folder as listed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionEntry {
    /// The folder's name.
    pub name: String,
    /// Bytes of the files in it (all levels).
    pub bytes: u64,
    /// Its last modification, ns since the Unix epoch (host clock).
    pub modified_ns: i64,
}

/// How many sessions and how much disk are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limits {
    /// Most sessions, the running one included (`None`: no limit).
    pub keep: Option<u32>,
    /// Most bytes of all sessions together, the running one included (`None`: no limit).
    pub budget_bytes: Option<u64>,
}

/// The names to delete, oldest first: the oldest session folders (by modification time, then
/// name) until the rest holds the count and the budget. `running` and names that are not
/// session names are never chosen (but they count: the running session's bytes are in the
/// budget).
pub fn plan(entries: &[SessionEntry], running: &str, limits: Limits) -> Vec<String> {
    let sessions: Vec<&SessionEntry> = entries
        .iter()
        .filter(|e| is_session_name(&e.name) || e.name == running)
        .collect();
    let mut count = sessions.len() as u64;
    let mut bytes: u64 = sessions
        .iter()
        .map(|e| e.bytes)
        .fold(0, u64::saturating_add);
    let mut candidates: Vec<&SessionEntry> =
        sessions.into_iter().filter(|e| e.name != running).collect();
    candidates.sort_by(|a, b| (a.modified_ns, &a.name).cmp(&(b.modified_ns, &b.name)));
    let over = |count: u64, bytes: u64| {
        limits.keep.is_some_and(|k| count > u64::from(k))
            || limits.budget_bytes.is_some_and(|b| bytes > b)
    };
    let mut delete = Vec::new();
    for e in candidates {
        if !over(count, bytes) {
            break;
        }
        delete.push(e.name.clone());
        count -= 1;
        bytes = bytes.saturating_sub(e.bytes);
    }
    delete
}

/// The folders directly below `parent` (files and links are left out), with their sizes.
pub fn list(parent: &Path) -> io::Result<Vec<SessionEntry>> {
    let mut out = Vec::new();
    for entry in fs::read_dir(parent)? {
        let entry = entry?;
        let meta = entry.metadata()?;
        if !meta.is_dir() {
            continue;
        }
        let modified_ns = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        out.push(SessionEntry {
            name: entry.file_name().to_string_lossy().into_owned(),
            bytes: folder_bytes(&entry.path()),
            modified_ns,
        });
    }
    Ok(out)
}

/// Bytes of the files below `dir` (symbolic links not followed; unreadable parts count 0).
pub fn folder_bytes(dir: &Path) -> u64 {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let mut total = 0u64;
    for entry in entries.flatten() {
        let Ok(meta) = entry.metadata() else { continue };
        total = total.saturating_add(if meta.is_dir() {
            folder_bytes(&entry.path())
        } else {
            meta.len()
        });
    }
    total
}

/// A session folder deleted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Deleted {
    /// The folder.
    pub path: PathBuf,
    /// Bytes it held.
    pub bytes: u64,
}

/// What [`apply`] did.
#[derive(Debug, Default)]
pub struct Pruned {
    /// The folders deleted, oldest first.
    pub deleted: Vec<Deleted>,
    /// The folders that could not be deleted, with the error.
    pub failed: Vec<(PathBuf, io::Error)>,
}

/// Deletes the session folders below `parent` beyond `limits` (see [`plan`]).
pub fn apply(parent: &Path, running: &str, limits: Limits) -> io::Result<Pruned> {
    let entries = list(parent)?;
    let mut deleted = Vec::new();
    let mut failed = Vec::new();
    for name in plan(&entries, running, limits) {
        let path = parent.join(&name);
        let bytes = entries
            .iter()
            .find(|e| e.name == name)
            .map_or(0, |e| e.bytes);
        match fs::remove_dir_all(&path) {
            Ok(()) => deleted.push(Deleted { path, bytes }),
            Err(e) => failed.push((path, e)),
        }
    }
    Ok(Pruned { deleted, failed })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(name: &str, bytes: u64, modified_ns: i64) -> SessionEntry {
        SessionEntry {
            name: name.into(),
            bytes,
            modified_ns,
        }
    }

    const A: &str = "2026-12-01T08-00-00Z";
    const B: &str = "2026-12-02T08-00-00Z";
    const C: &str = "2026-12-03T08-00-00Z";
    const D: &str = "2026-12-04T08-00-00Z";

    #[test]
    fn the_oldest_go_first_never_the_running_one_nor_other_folders() {
        let listing = vec![
            e(C, 300, 30),
            e(A, 100, 10),
            e("history", 5_000, 0),
            e(D, 400, 40),
            e(B, 200, 20),
        ];
        let limits = |keep, budget_bytes| Limits { keep, budget_bytes };
        // (limits, running, expected deletions)
        let cases: Vec<(Limits, &str, Vec<&str>)> = vec![
            (limits(None, None), D, vec![]),
            (limits(Some(4), None), D, vec![]),
            (limits(Some(3), None), D, vec![A]),
            (limits(Some(1), None), D, vec![A, B, C]),
            // The running session is kept even when it is the oldest.
            (limits(Some(1), None), A, vec![B, C, D]),
            (limits(Some(2), None), B, vec![A, C]),
            // Budget: 1000 bytes in all (the non-session folder does not count).
            (limits(None, Some(1000)), D, vec![]),
            (limits(None, Some(999)), D, vec![A]),
            (limits(None, Some(700)), D, vec![A, B]),
            (limits(None, Some(699)), D, vec![A, B, C]),
            // The running session alone is over the budget: everything else goes, it stays.
            (limits(None, Some(10)), D, vec![A, B, C]),
            // Both limits: the stricter one rules.
            (limits(Some(3), Some(700)), D, vec![A, B]),
            (limits(Some(3), Some(600)), D, vec![A, B, C]),
            (limits(Some(2), Some(10_000)), D, vec![A, B]),
        ];
        for (limits, running, want) in cases {
            assert_eq!(
                plan(&listing, running, limits),
                want,
                "{limits:?} {running}"
            );
        }
    }

    #[test]
    fn modification_time_orders_then_the_name() {
        // B was written to after C (a replayed session): C is older.
        let listing = vec![e(A, 1, 5), e(B, 1, 50), e(C, 1, 20), e(D, 1, 20)];
        let keep = |k| Limits {
            keep: Some(k),
            budget_bytes: None,
        };
        assert_eq!(plan(&listing, "session", keep(2)), vec![A, C]);
        assert_eq!(plan(&listing, "session", keep(1)), vec![A, C, D]);
        // A running folder of another name counts towards the limit.
        let mut with_demo = listing.clone();
        with_demo.push(e("session", 1, 100));
        assert_eq!(plan(&with_demo, "session", keep(2)), vec![A, C, D]);
    }

    #[test]
    fn a_real_folder_loses_its_oldest_sessions() {
        let dir = tempfile::tempdir().unwrap();
        for (name, bytes) in [(A, 1000), (B, 2000), (C, 3000), (D, 10)] {
            let f = dir.path().join(name);
            fs::create_dir(&f).unwrap();
            fs::create_dir(f.join("sub")).unwrap();
            fs::write(f.join("pos.bin"), vec![0u8; bytes]).unwrap();
            fs::write(f.join("sub").join("x"), b"12345").unwrap();
            // Modification times in creation order, whatever the file system's resolution.
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        fs::create_dir(dir.path().join("notes")).unwrap();
        fs::write(
            dir.path().join("2026-11-30T08-00-00Z"),
            b"a file, not a folder",
        )
        .unwrap();
        let listed = list(dir.path()).unwrap();
        assert_eq!(listed.len(), 5);
        let c = listed.iter().find(|e| e.name == C).unwrap();
        assert_eq!(c.bytes, 3005);
        // At most 3 sessions within 4 kB: A goes for the count, B for the budget (C and D hold
        // 3020 bytes).
        let Pruned { deleted, failed } = apply(
            dir.path(),
            D,
            Limits {
                keep: Some(3),
                budget_bytes: Some(4_000),
            },
        )
        .unwrap();
        assert!(failed.is_empty(), "{failed:?}");
        assert_eq!(
            deleted,
            vec![
                Deleted {
                    path: dir.path().join(A),
                    bytes: 1005
                },
                Deleted {
                    path: dir.path().join(B),
                    bytes: 2005
                },
            ]
        );
        let mut left: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, vec!["2026-11-30T08-00-00Z", C, D, "notes"]);
    }
}
