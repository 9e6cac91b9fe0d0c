//! Progress bars of the long commands (`decode`, `georef`, `calibrate`): drawn on stderr when
//! it is a terminal, nothing on a pipe or a file.

use std::io::IsTerminal;
use std::path::Path;

/// A bar over the bytes of one input file (hidden when stderr is not a terminal).
#[derive(Debug)]
pub struct FileProgress(Option<indicatif::ProgressBar>);

impl FileProgress {
    /// A bar for `path`, `len` bytes long; `shown` false hides it (e.g. when stdout is the same
    /// terminal and carries the command's output).
    pub fn new(path: &Path, len: u64, shown: bool) -> Self {
        Self((shown && std::io::stderr().is_terminal()).then(|| {
            let bar = indicatif::ProgressBar::new(len);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg} [{bar:40}] {bytes}/{total_bytes} ({eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message(path.display().to_string());
            bar
        }))
    }

    /// A bar for the file at `path` (its length from the file system).
    pub fn of_file(path: &Path, shown: bool) -> Self {
        let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        Self::new(path, len, shown)
    }

    /// Bytes read so far.
    pub fn set(&self, bytes: u64) {
        if let Some(b) = &self.0 {
            b.set_position(bytes);
        }
    }

    /// Bytes read since the last call.
    pub fn add(&self, bytes: u64) {
        if let Some(b) = &self.0 {
            b.inc(bytes);
        }
    }

    /// Removes the bar.
    pub fn finish(self) {
        if let Some(b) = self.0 {
            b.finish_and_clear();
        }
    }
}

/// Whether stdout is not a terminal: the command's output does not share the bar's screen.
pub fn stdout_redirected() -> bool {
    !std::io::stdout().is_terminal()
}
