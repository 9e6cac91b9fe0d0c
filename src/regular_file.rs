//! The one way onesite reads a file a user or another file names: only a regular file, of a
//! bounded size. A folder, a device (`/dev/zero`) or a FIFO named by mistake gets an
//! [`io::ErrorKind::InvalidInput`] error naming what it is, never a read without end or a wait
//! for a writer; the callers wrap it with the path in their own typed errors.

use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::Path;

/// The largest text file read (a site, survey CSV, configuration, stop record or calibration
/// file): 256 MiB, far above any real one.
pub const MAX_TEXT_BYTES: u64 = 256 << 20;

/// The largest POS recording read whole (`calibrate --pos`, `georef --pos`): 16 GiB, about
/// four days of logging at 200 Hz.
pub const MAX_POS_BYTES: u64 = 16 << 30;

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

/// An empty buffer with room for `len` bytes, reserved fallibly: a failed allocation is an
/// `OutOfMemory` error naming the length, not an abort.
fn with_capacity(len: u64) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    usize::try_from(len)
        .map_err(|_| ())
        .and_then(|n| bytes.try_reserve_exact(n).map_err(|_| ()))
        .map_err(|()| {
            io::Error::new(
                io::ErrorKind::OutOfMemory,
                format!("{len} bytes: more than this computer can hold in memory"),
            )
        })?;
    Ok(bytes)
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
    // Reserved fallibly: the length is the file system's word (a sparse file can claim
    // exabytes), and a failed allocation must be an error, not an abort.
    let mut bytes = with_capacity(len)?;
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large("grown while read"));
    }
    Ok(bytes)
}

/// A file holding fewer bytes than a range asked of it (or a range that ends before it starts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShortFile {
    /// The file's length, bytes.
    pub len: u64,
}

/// Bytes `start..end` of the regular file `path` (a stop's part of a POS recording), and only
/// those: a session's recording of hours is not held whole for the minutes of one stop.
/// `Ok(Err(ShortFile))` when the file holds fewer than `end` bytes or `end < start`.
pub fn read_range(path: &Path, start: u64, end: u64) -> io::Result<Result<Vec<u8>, ShortFile>> {
    let mut file = open(path)?;
    let len = file.metadata()?.len();
    if end < start || end > len {
        return Ok(Err(ShortFile { len }));
    }
    let n = end - start;
    let mut bytes = with_capacity(n)?;
    file.seek(SeekFrom::Start(start))?;
    file.take(n).read_to_end(&mut bytes)?;
    if (bytes.len() as u64) < n {
        // Shortened while read.
        return Ok(Err(ShortFile {
            len: start + bytes.len() as u64,
        }));
    }
    Ok(Ok(bytes))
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
    fn a_sparse_file_claiming_more_than_memory_is_an_error_not_an_abort() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pos.bin");
        let file = File::create(&path).unwrap();
        // Holes only (no disk block is used): 4 EiB where the file system takes it, else
        // 8 TiB (ext4's limit is 16 TiB). With the kernel's heuristic overcommit no allocator
        // gives either on a machine of this size; with overcommit always on, 8 TiB might be
        // given, and then read.
        let always_overcommit = std::fs::read_to_string("/proc/sys/vm/overcommit_memory")
            .is_ok_and(|v| v.trim() == "1");
        let len = match [1u64 << 62, 1 << 43]
            .into_iter()
            .find(|&n| file.set_len(n).is_ok())
        {
            Some(n) if n == 1 << 62 || !always_overcommit => n,
            Some(_) => {
                eprintln!("skipping: overcommit is always on and the file system caps at 8 TiB");
                return;
            }
            None => {
                eprintln!("skipping: this file system takes no sparse file of 8 TiB");
                return;
            }
        };
        let e = read(&path, u64::MAX, "POS recording").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::OutOfMemory);
        assert!(e.to_string().contains(&format!("{len} bytes")), "{e}");
    }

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
    fn a_range_is_read_alone_and_a_range_beyond_the_file_says_its_length() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pos.bin");
        std::fs::write(&p, b"0123456789").unwrap();
        assert_eq!(read_range(&p, 2, 5).unwrap().unwrap(), b"234");
        assert_eq!(read_range(&p, 0, 10).unwrap().unwrap(), b"0123456789");
        assert_eq!(read_range(&p, 10, 10).unwrap().unwrap(), b"");
        for (start, end) in [(0, 11), (5, 4), (u64::MAX - 1, u64::MAX)] {
            assert_eq!(
                read_range(&p, start, end).unwrap(),
                Err(ShortFile { len: 10 })
            );
        }
        let e = read_range(Path::new("/dev/zero"), 0, 1).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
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
