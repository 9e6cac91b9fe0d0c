//! A session folder as `onesite calibrate --session` reads it: a stop record (`stop-NNN.toml`),
//! the site file and the recordings it names. The input is the record's TOML, a NUL byte, the
//! site file's TOML, a NUL byte, the site's survey CSV, a NUL byte, a 4-byte little-endian
//! length, that many bytes of RXP stream (written under every recording name the record gives)
//! and the POS bytes. The files are
//! written only under names the record's own check accepted (plain names in a per-process
//! folder), then the whole folder is replayed: scenes, POS, calibration.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::calib::session_replay::{replay_session, StopReplay};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let mut parts = data.splitn(4, |&b| b == 0);
    let (Some(record), Some(site), Some(csv), Some(rest)) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return;
    };
    let (Ok(record_text), Ok(site_text)) = (std::str::from_utf8(record), std::str::from_utf8(site))
    else {
        return;
    };
    let (scan, pos) = match rest {
        [a, b, c, d, tail @ ..] => {
            let n = (u32::from_le_bytes([*a, *b, *c, *d]) as usize).min(tail.len());
            tail.split_at(n)
        }
        _ => (&[][..], rest),
    };
    let dir = std::env::temp_dir().join(format!("onesite-fuzz-session-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if std::fs::create_dir_all(&dir).is_err() {
        return;
    }
    let record_path = dir.join("stop-001.toml");
    let parsed = match StopReplay::from_toml_str(record_text, &record_path) {
        Ok(r) => r,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let write = |name: &str, bytes: &[u8]| {
        // The record's check made every name a plain file name; never write anything else.
        let p = Path::new(name);
        if p.components().count() == 1 && p.file_name().is_some() {
            let _ = std::fs::write(dir.join(p), bytes);
        }
    };
    let scans = parsed
        .scans
        .iter()
        .chain(parsed.earlier.iter().flat_map(|e| &e.scans));
    for name in scans.take(32) {
        write(name, scan);
    }
    write(&parsed.pos, pos);
    write(&parsed.site, site_text.as_bytes());
    // The survey CSV under the name the site gives, when that is a plain name in the folder.
    if let Some(name) = site_text
        .lines()
        .find_map(|l| l.trim().strip_prefix("survey_csv"))
        .and_then(|l| l.trim().strip_prefix('='))
        .map(|v| v.trim().trim_matches('"'))
    {
        write(name, csv);
    }
    let _ = std::fs::write(&record_path, record_text);
    match replay_session(&dir, |_, _| {}) {
        Ok(stops) => {
            for s in stops {
                if let Ok(c) = &s.result {
                    let _ = c.summary();
                    let _ = c.to_file("2026-01-01T00:00:00Z", &s.site_name);
                }
            }
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
