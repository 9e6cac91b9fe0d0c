//! The process's resident memory from `/proc/self/status` (Linux): the current resident set
//! (`VmRSS`) and its peak so far (`VmHWM`, the high-water mark).

use std::fmt;

/// One reading, kB (the kernel's units: KiB).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Memory {
    /// Resident set now, KiB.
    pub rss_kib: u64,
    /// Peak resident set since the process started, KiB.
    pub peak_kib: u64,
}

impl fmt::Display for Memory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "RSS {:.1} MiB, peak {:.1} MiB",
            self.rss_kib as f64 / 1024.0,
            self.peak_kib as f64 / 1024.0
        )
    }
}

/// Reads `VmRSS` and `VmHWM` from the text of `/proc/<pid>/status`.
pub fn parse_status(text: &str) -> Option<Memory> {
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| {
                rest.trim()
                    .trim_end_matches("kB")
                    .trim()
                    .parse::<u64>()
                    .ok()
            })
    };
    Some(Memory {
        rss_kib: field("VmRSS:")?,
        peak_kib: field("VmHWM:")?,
    })
}

/// This process's memory now (`None` where `/proc/self/status` is not there, i.e. not Linux).
pub fn current() -> Option<Memory> {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .as_deref()
        .and_then(parse_status)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_fields_are_read_in_kib() {
        let text =
            "Name:\tonesite\nVmPeak:\t  900000 kB\nVmHWM:\t   123456 kB\nVmRSS:\t   100000 kB\n";
        assert_eq!(
            parse_status(text),
            Some(Memory {
                rss_kib: 100_000,
                peak_kib: 123_456
            })
        );
        assert_eq!(parse_status("Name:\tx\n"), None);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn this_process_has_a_resident_set_below_its_peak() {
        let m = current().expect("/proc/self/status on Linux");
        assert!(m.rss_kib > 0 && m.rss_kib <= m.peak_kib, "{m}");
    }
}
