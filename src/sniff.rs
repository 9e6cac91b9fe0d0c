//! What a file looks like, from its first bytes: every reader of the CLI checks its input with
//! [`expect_file`] and names what it got instead ("x.rxp is an RXP stream, not a POS LV
//! recording"), so a file given to the wrong option fails with one clear sentence instead of
//! decoding to nothing.
//!
//! Pure: [`sniff`] looks at bytes only; [`sniff_file`] reads the head of a file.

use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Bytes of a file's head that [`sniff_file`] looks at.
pub const HEAD_BYTES: usize = 64 * 1024;

/// What a file looks like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FileKind {
    /// No bytes.
    Empty,
    /// A RIEGL RXP stream (the `RieglLMS` preamble, or packet start markers `xx ff ff ff`).
    RxpStream,
    /// A POS LV raw stream: `$GRP` / `$MSG` frames.
    PoslvStream,
    /// A classic libpcap capture.
    Pcap,
    /// A pcapng capture.
    PcapNg,
    /// gzip-compressed data.
    Gzip,
    /// A zip archive.
    Zip,
    /// JSON, or JSON lines.
    JsonLines,
    /// A TOML file (tables, `key = value` lines).
    Toml,
    /// Leica GSI-8 or GSI-16 observations.
    LeicaGsi,
    /// Comma-separated values.
    Csv,
    /// Text of none of the kinds above.
    OtherText,
    /// Binary data of none of the kinds above.
    OtherBinary,
}

impl FileKind {
    /// The kind as a noun phrase with its article ("an RXP stream").
    pub fn describe(self) -> &'static str {
        match self {
            Self::Empty => "an empty file",
            Self::RxpStream => "an RXP stream",
            Self::PoslvStream => "a POS LV recording ($GRP stream)",
            Self::Pcap => "a pcap capture",
            Self::PcapNg => "a pcapng capture",
            Self::Gzip => "a gzip-compressed file",
            Self::Zip => "a zip archive",
            Self::JsonLines => "JSON lines",
            Self::Toml => "a TOML file",
            Self::LeicaGsi => "a Leica GSI file",
            Self::Csv => "a CSV file",
            Self::OtherText => "text of no known kind",
            Self::OtherBinary => "binary data of no known kind",
        }
    }
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

const PCAP_MAGICS: [[u8; 4]; 4] = [
    [0xd4, 0xc3, 0xb2, 0xa1],
    [0xa1, 0xb2, 0xc3, 0xd4],
    [0x4d, 0x3c, 0xb2, 0xa1],
    [0xa1, 0xb2, 0x3c, 0x4d],
];
const PCAPNG_MAGIC: [u8; 4] = [0x0a, 0x0d, 0x0d, 0x0a];
/// RXP packet start markers (aligned words `xx ff ff ff`) that make an RXP stream without its
/// preamble (a relay's stream joined mid-way).
const MIN_RXP_MARKERS: usize = 8;

/// What `head` (the first bytes of a file, or all of it) looks like.
pub fn sniff(head: &[u8]) -> FileKind {
    if head.is_empty() {
        return FileKind::Empty;
    }
    let magic = |m: &[u8]| head.starts_with(m);
    if PCAP_MAGICS.iter().any(|m| magic(m)) {
        return FileKind::Pcap;
    }
    if magic(&PCAPNG_MAGIC) {
        return FileKind::PcapNg;
    }
    if magic(&[0x1f, 0x8b]) {
        return FileKind::Gzip;
    }
    if magic(b"PK\x03\x04") || magic(b"PK\x05\x06") {
        return FileKind::Zip;
    }
    if head.get(8..16) == Some(b"RieglLMS".as_slice()) {
        return FileKind::RxpStream;
    }
    if let Some(text) = as_text(head) {
        return sniff_text(text);
    }
    if contains(head, b"$GRP") || contains(head, b"$MSG") {
        return FileKind::PoslvStream;
    }
    let markers = head
        .chunks_exact(4)
        .filter(|w| w[1..] == [0xff, 0xff, 0xff] && w[0] != 0xff)
        .count();
    if markers >= MIN_RXP_MARKERS {
        return FileKind::RxpStream;
    }
    FileKind::OtherBinary
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

/// The head as text: UTF-8 (a character cut at the end allowed), no control bytes but tab, CR,
/// LF and form feed.
fn as_text(head: &[u8]) -> Option<&str> {
    let text = match std::str::from_utf8(head) {
        Ok(t) => t,
        Err(e) if e.error_len().is_none() => std::str::from_utf8(&head[..e.valid_up_to()]).ok()?,
        Err(_) => return None,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.chars()
        .all(|c| !c.is_control() || matches!(c, '\t' | '\r' | '\n' | '\x0c'))
        .then_some(text)
}

fn sniff_text(text: &str) -> FileKind {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let Some(first) = lines.next() else {
        // Only comments and blank lines: nothing to tell TOML from CSV.
        return FileKind::OtherText;
    };
    if first.starts_with('{')
        || (first.starts_with('[') && serde_json::from_str::<serde_json::Value>(text).is_ok())
    {
        return FileKind::JsonLines;
    }
    if is_gsi_word(first.split_whitespace().next().unwrap_or("")) {
        return FileKind::LeicaGsi;
    }
    if is_toml_line(first) {
        return FileKind::Toml;
    }
    if first.contains(',') {
        return FileKind::Csv;
    }
    FileKind::OtherText
}

/// A GSI word: `*` for GSI-16 blocks, then two digits of word index, four characters of
/// additional information, a sign and 8 or 16 data characters.
fn is_gsi_word(word: &str) -> bool {
    let w = word.strip_prefix('*').unwrap_or(word).as_bytes();
    matches!(w.len(), 15 | 23)
        && w[..2].iter().all(u8::is_ascii_digit)
        && matches!(w[6], b'+' | b'-')
}

/// `[table]`, `[[array]]` or `key = value`.
fn is_toml_line(line: &str) -> bool {
    if line.starts_with('[') && line.ends_with(']') && !line.contains(',') {
        return true;
    }
    line.split_once('=').is_some_and(|(key, _)| {
        let key = key.trim();
        !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"'))
    })
}

/// A file that could not be read or is not what the option takes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SniffError {
    /// The file cannot be opened or read.
    #[error("cannot open {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is something else.
    #[error("{path} is {found}, not {expected}{hint}")]
    Wrong {
        /// The file.
        path: PathBuf,
        /// What it looks like.
        found: FileKind,
        /// What was expected, as a noun phrase.
        expected: String,
        /// A hint (e.g. the option that takes this kind), starting with "; " or empty.
        hint: String,
    },
}

/// What the file at `path` looks like, from its first [`HEAD_BYTES`].
pub fn sniff_file(path: &Path) -> Result<FileKind, SniffError> {
    let io = |source| SniffError::Io {
        path: path.to_owned(),
        source,
    };
    // Only a regular file: opening a FIFO would wait for a writer, then take its first bytes.
    let file = crate::regular_file::open(path).map_err(io)?;
    let mut head = Vec::with_capacity(HEAD_BYTES);
    file.take(HEAD_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    Ok(sniff(&head))
}

/// Checks that the file at `path` is one of `accepted` (also accepted: binary or text of no
/// known kind when `accepted` holds a binary or a text kind, since a head cannot prove every
/// file). `expected` names what the option takes ("a POS LV recording"). Returns the kind, or
/// `None` when the file cannot be read: the reader then says why in its own words.
pub fn expect_file(
    path: &Path,
    accepted: &[FileKind],
    expected: &str,
) -> Result<Option<FileKind>, SniffError> {
    match sniff_file(path) {
        Ok(found) => check(path, found, accepted, expected).map(Some),
        Err(SniffError::Io { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// [`expect_file`] on a kind already sniffed.
pub fn check(
    path: &Path,
    found: FileKind,
    accepted: &[FileKind],
    expected: &str,
) -> Result<FileKind, SniffError> {
    use FileKind::*;
    let binary_ok = accepted
        .iter()
        .any(|k| matches!(k, RxpStream | PoslvStream | Pcap | PcapNg));
    let text_ok = accepted
        .iter()
        .any(|k| matches!(k, Toml | Csv | JsonLines | LeicaGsi));
    let fine = accepted.contains(&found)
        || (found == OtherBinary && binary_ok)
        || (found == OtherText && text_ok);
    if fine {
        return Ok(found);
    }
    let hint = match found {
        Gzip | Zip => "; decompress it first",
        Pcap | PcapNg if accepted.contains(&PoslvStream) => {
            "; decode it with `onesite decode poslv --pcap`"
        }
        _ => "",
    };
    Err(SniffError::Wrong {
        path: path.to_owned(),
        found,
        expected: expected.to_owned(),
        hint: hint.to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_kinds() {
        assert_eq!(sniff(b""), FileKind::Empty);
        assert_eq!(sniff(b"{\"a\":1}\n{\"a\":2}\n"), FileKind::JsonLines);
        assert_eq!(sniff(b"# site\nname = \"x\"\n[limits]\n"), FileKind::Toml);
        assert_eq!(sniff(b"[station]\nid = \"S1\"\n"), FileKind::Toml);
        assert_eq!(
            sniff(b"# crs = \"EPSG:25832\"\nid,e_m,n_m,h_m\nT1,1,2,3\n"),
            FileKind::Csv
        );
        assert_eq!(
            sniff(b"110001+0000000A 21.322+09000000 22.322+09000000\n"),
            FileKind::LeicaGsi
        );
        assert_eq!(
            sniff(b"*110001+000000000000000A 21.322+0000000009000000\n"),
            FileKind::LeicaGsi
        );
        assert_eq!(sniff(b"hello\n"), FileKind::OtherText);
    }

    #[test]
    fn binary_kinds() {
        assert_eq!(sniff(&[0xd4, 0xc3, 0xb2, 0xa1, 2, 0]), FileKind::Pcap);
        assert_eq!(sniff(&[0x0a, 0x0d, 0x0d, 0x0a, 0x1c, 0]), FileKind::PcapNg);
        assert_eq!(sniff(&[0x1f, 0x8b, 8, 0]), FileKind::Gzip);
        assert_eq!(sniff(b"PK\x03\x04\x14\0"), FileKind::Zip);
        let mut pos = vec![0u8, 1, 2];
        pos.extend_from_slice(b"$GRP\x01\x00\x84\x00");
        assert_eq!(sniff(&pos), FileKind::PoslvStream);
        let rxp: Vec<u8> = (0..40u8)
            .flat_map(|k| {
                if k % 3 == 0 {
                    [k, 0xff, 0xff, 0xff]
                } else {
                    [k, 1, 2, 0]
                }
            })
            .collect();
        assert_eq!(sniff(&rxp), FileKind::RxpStream);
        assert_eq!(sniff(&[0, 1, 2, 3, 0xfe]), FileKind::OtherBinary);
    }

    #[test]
    fn the_error_names_both_kinds() {
        let err = check(
            Path::new("a.rxp"),
            FileKind::RxpStream,
            &[FileKind::PoslvStream],
            "a POS LV recording",
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "a.rxp is an RXP stream, not a POS LV recording"
        );
    }
}
