//! The one way onesite reads a file a user or another file names: only a regular file, of a
//! bounded size. A folder, a device (`/dev/zero`) or a FIFO named by mistake gets an
//! [`io::ErrorKind::InvalidInput`] error naming what it is, never a read without end or a wait
//! for a writer; the callers wrap it with the path in their own typed errors.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// The largest text file read (a site, survey CSV, configuration, stop record or calibration
/// file): 256 MiB, far above any real one.
pub const MAX_TEXT_BYTES: u64 = 256 << 20;

fn not_a_file(kind: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("not a regular file but {kind}"),
    )
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

/// Opens `path` if it is a regular file: checked before opening (opening a FIFO waits for a
/// writer) and again on what was opened.
pub fn open(path: &Path) -> io::Result<File> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(not_a_file(kind_of(&meta)));
    }
    let file = File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_a_file(kind_of(&meta)));
    }
    Ok(file)
}

/// The bytes of the regular file `path`, of at most `max_bytes` (`what` names the kind of file
/// in the error: "a GTX grid").
pub fn read(path: &Path, max_bytes: u64, what: &str) -> io::Result<Vec<u8>> {
    let file = open(path)?;
    let len = file.metadata()?.len();
    let too_large = |n: &str| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{n}, more than the largest {what} accepted ({max_bytes} bytes)"),
        )
    };
    if len > max_bytes {
        return Err(too_large(&format!("{len} bytes")));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large("grown while read"));
    }
    Ok(bytes)
}

/// The UTF-8 text of the regular file `path`, of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path, what: &str) -> io::Result<String> {
    String::from_utf8(read(path, MAX_TEXT_BYTES, what)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_devices_and_fifos_are_refused_before_they_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let mut cases = vec![
            (dir.path(), "a folder"),
            (Path::new("/dev/zero"), "a device"),
        ];
        match std::process::Command::new("mkfifo").arg(&fifo).status() {
            Ok(s) if s.success() => cases.push((fifo.as_path(), "a FIFO")),
            _ => eprintln!("skipping the FIFO case: mkfifo is not available"),
        }
        for (path, kind) in cases {
            let e = read(path, 10, "thing").unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{}", path.display());
            assert_eq!(e.to_string(), format!("not a regular file but {kind}"));
        }
    }

    #[test]
    fn a_file_is_read_whole_up_to_its_limit_and_text_must_be_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, "héllo").unwrap();
        assert_eq!(read_text(&p, "text").unwrap(), "héllo");
        assert_eq!(read(&p, 6, "text").unwrap().len(), 6);
        let e = read(&p, 5, "text file").unwrap_err();
        assert_eq!(
            e.to_string(),
            "6 bytes, more than the largest text file accepted (5 bytes)"
        );
        std::fs::write(&p, b"ab\xffcd").unwrap();
        let e = read_text(&p, "text").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(e.to_string(), "not UTF-8 text (byte 2)");
    }
}
