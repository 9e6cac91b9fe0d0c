//! The disk a session is recorded on: how much a scan is expected to write, and how much is
//! free. The daemon hands the reading to the acquisition core
//! ([`onesite_acquisition::Event::DiskSpace`]), which refuses a stop whose scan would not fit
//! ([`onesite_acquisition::Refusal::DiskSpace`]) before arming it.
//!
//! The estimate of a scan's raw recording (`scan-NNN.rxp`) from its pattern: shots = lines
//! (frame steps) x shots per line (line steps) of the panorama
//! ([`super::config::PanoramaConfig::shots`]), times the bytes of one shot in the RXP stream.
//! The plain encoding the simulator writes (`shared/reference/riegl-vz400-rxp.md` §2.3) takes
//! 20 B per shot (`laser_shot_2angles_hr` 10/2: one marker word and 128 bits) and 16 B per echo
//! (`echo` 42/0: one marker word and 96 bits); the packed `_hr` forms a real V-Line scanner
//! sends are smaller (the VZ-6000 sample: 13.8 B per echo, shot included). Counted with
//! [`ECHOES_PER_SHOT`] echoes for every shot, sky and misses included, which bounds the usual
//! mean of a scene from above, then [`MARGIN_FRACTION`] and [`MARGIN_BYTES`] for the header,
//! housekeeping, PPS packets and escape words.

use std::fmt;
use std::io;
use std::path::Path;
use std::sync::Arc;

/// RXP bytes of one shot packet (plain encoding), B.
pub const SHOT_BYTES: u64 = 20;
/// RXP bytes of one echo packet (plain encoding), B.
pub const ECHO_BYTES: u64 = 16;
/// Echoes counted for every shot of the estimate.
pub const ECHOES_PER_SHOT: u64 = 2;
/// Fraction added to the estimate.
pub const MARGIN_FRACTION: f64 = 0.25;
/// Bytes added to the estimate (header, housekeeping, PPS packets), B.
pub const MARGIN_BYTES: u64 = 16_000_000;

/// The expected size of the raw recording of a scan of `shots` shots, margins included, B.
pub fn expected_scan_bytes(shots: u64) -> u64 {
    let raw = shots.saturating_mul(SHOT_BYTES + ECHOES_PER_SHOT * ECHO_BYTES);
    let with_margin = raw as f64 * (1.0 + MARGIN_FRACTION);
    if with_margin >= u64::MAX as f64 {
        u64::MAX
    } else {
        (with_margin as u64).saturating_add(MARGIN_BYTES)
    }
}

/// Free space a scan of `shots` shots needs before it is armed: its expected recording plus
/// the reserve kept for everything else (`sessions.min_free_gb`), B.
pub fn needed_bytes(shots: u64, reserve_bytes: u64) -> u64 {
    expected_scan_bytes(shots).saturating_add(reserve_bytes)
}

type Measure = dyn Fn(&Path) -> io::Result<u64> + Send + Sync;

/// Reads the space available to the daemon on the file system holding a path, B. The default
/// asks the operating system (statvfs through `fs4`); tests hand in their own figure.
#[derive(Clone)]
pub struct DiskGauge(Arc<Measure>);

impl DiskGauge {
    /// The operating system's figure.
    pub fn system() -> Self {
        Self(Arc::new(|p: &Path| fs4::available_space(p)))
    }

    /// Any measurement.
    pub fn new(f: impl Fn(&Path) -> io::Result<u64> + Send + Sync + 'static) -> Self {
        Self(Arc::new(f))
    }

    /// Always `bytes` (tests, and a disk that is not to be checked: `u64::MAX`).
    pub fn fixed(bytes: u64) -> Self {
        Self::new(move |_| Ok(bytes))
    }

    /// The space available on the file system of `path`, B.
    pub fn available(&self, path: &Path) -> io::Result<u64> {
        (self.0)(path)
    }
}

impl Default for DiskGauge {
    fn default() -> Self {
        Self::system()
    }
}

impl fmt::Debug for DiskGauge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("DiskGauge")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_of_the_default_panorama() {
        // 3334 lines x 12,000 shots (0.03 deg steps over 100 x 360 deg) at 52 B a shot:
        // 2.08 GB, plus 25 % and 16 MB.
        let shots = 3334 * 12_000;
        assert_eq!(shots * 52, 2_080_416_000);
        assert_eq!(expected_scan_bytes(shots), 2_616_520_000);
        assert_eq!(needed_bytes(shots, 1_000_000_000), 3_616_520_000);
        assert_eq!(expected_scan_bytes(0), MARGIN_BYTES);
        assert_eq!(expected_scan_bytes(u64::MAX), u64::MAX);
    }

    #[test]
    fn the_system_gauge_reads_a_real_folder() {
        let dir = tempfile::tempdir().unwrap();
        let free = DiskGauge::system().available(dir.path()).unwrap();
        assert!(free > 0);
        assert!(DiskGauge::system()
            .available(&dir.path().join("missing"))
            .is_err());
        assert_eq!(DiskGauge::fixed(7).available(dir.path()).unwrap(), 7);
    }
}
