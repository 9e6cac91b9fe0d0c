//! The streaming scene buffer of a calibration stop.
//!
//! A full 0.03 deg panorama is about 40 million echoes, so the scene is never held whole:
//! the raw RXP bytes go to disk as they arrive ([`RawSceneRecorder`], a valid `.rxp` once
//! finished), and memory keeps only what the calibration needs ([`SceneBuffer`]): the echoes
//! above the threshold with their time and SOCS coordinates, capped, plus running statistics.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use onesite_core::GpsTime;
use serde::{Deserialize, Serialize};

use super::provenance::StreamHasher;
use crate::extract::{ScenePoint, Threshold};

/// Settings of the scene buffer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneBufferConfig {
    /// Which echoes are kept.
    pub threshold: Threshold,
    /// Most echoes kept in memory (40 bytes each); further echoes are counted, not kept.
    pub max_kept_points: usize,
}

impl Default for SceneBufferConfig {
    fn default() -> Self {
        Self {
            threshold: Threshold::default(),
            max_kept_points: 2_000_000,
        }
    }
}

/// Lowest bin edge of the reflectance histogram (dB).
pub const HISTOGRAM_MIN_DB: f32 = -40.0;
/// Number of 1 dB bins of the reflectance histogram; values outside go to the end bins.
pub const HISTOGRAM_BINS: usize = 80;

/// Running statistics of a scene, over every echo seen (not only the kept ones).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneStats {
    /// Echoes seen.
    pub echoes_seen: u64,
    /// Echoes that passed the threshold and were kept.
    pub echoes_kept: u64,
    /// Echoes that passed the threshold but were dropped because the buffer was full.
    pub echoes_over_cap: u64,
    /// Echoes with a GPS time that was not locked to the PPS (holdover).
    pub echoes_not_pps_locked: u64,
    /// Echoes without GPS time (before the scanner clock locked to the PPS, or long after it
    /// lost it): counted, not kept.
    pub echoes_untimed: u64,
    /// Raw bytes recorded to disk.
    pub raw_bytes: u64,
    /// GPS time of the earliest echo.
    pub first_time: Option<GpsTime>,
    /// GPS time of the latest echo.
    pub last_time: Option<GpsTime>,
    /// Largest range seen (m).
    pub max_range_m: f64,
    /// Echo counts per 1 dB reflectance bin from [`HISTOGRAM_MIN_DB`] (NaN not counted).
    pub reflectance_histogram: Vec<u64>,
}

impl Default for SceneStats {
    fn default() -> Self {
        Self {
            echoes_seen: 0,
            echoes_kept: 0,
            echoes_over_cap: 0,
            echoes_not_pps_locked: 0,
            echoes_untimed: 0,
            raw_bytes: 0,
            first_time: None,
            last_time: None,
            max_range_m: 0.0,
            reflectance_histogram: vec![0; HISTOGRAM_BINS],
        }
    }
}

impl SceneStats {
    /// The statistics of several scenes of one stop taken together.
    pub fn merged(all: &[&SceneStats]) -> SceneStats {
        let mut m = SceneStats::default();
        for s in all {
            m.echoes_seen += s.echoes_seen;
            m.echoes_kept += s.echoes_kept;
            m.echoes_over_cap += s.echoes_over_cap;
            m.echoes_not_pps_locked += s.echoes_not_pps_locked;
            m.echoes_untimed += s.echoes_untimed;
            m.raw_bytes += s.raw_bytes;
            m.first_time = match (m.first_time, s.first_time) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            m.last_time = match (m.last_time, s.last_time) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            m.max_range_m = m.max_range_m.max(s.max_range_m);
            for (bin, n) in m
                .reflectance_histogram
                .iter_mut()
                .zip(&s.reflectance_histogram)
            {
                *bin += n;
            }
        }
        m
    }

    /// Echoes that carry a GPS time.
    pub fn echoes_timed(&self) -> u64 {
        self.echoes_seen - self.echoes_untimed
    }

    /// Whether every echo of the scene had a PPS-locked GPS time: at least one echo, none in
    /// holdover and none without GPS time (an untimed echo is a part of the scene the
    /// calibration cannot see, e.g. the start of the rotation of a recording that lacks its
    /// clock state).
    pub fn pps_locked(&self) -> bool {
        self.echoes_seen > 0 && self.echoes_not_pps_locked == 0 && self.echoes_untimed == 0
    }

    /// Echoes without a PPS-locked GPS time: in holdover or untimed.
    pub fn echoes_not_locked(&self) -> u64 {
        self.echoes_not_pps_locked + self.echoes_untimed
    }

    /// Fraction of the echoes seen that had no PPS-locked GPS time (holdover or none at all;
    /// 1 when no echo was seen): the acquisition core's
    /// `SceneReport::unlocked_fraction`, tested against the same limit.
    pub fn unlocked_fraction(&self) -> f64 {
        match self.echoes_seen {
            0 => 1.0,
            n => self.echoes_not_locked() as f64 / n as f64,
        }
    }

    /// Whether the cap dropped echoes that passed the threshold.
    pub fn overflowed(&self) -> bool {
        self.echoes_over_cap > 0
    }

    /// Echoes at or above `min_db` reflectance, from the histogram (to 1 dB resolution).
    pub fn echoes_at_or_above_db(&self, min_db: f32) -> u64 {
        let first = histogram_bin(min_db);
        self.reflectance_histogram[first..].iter().sum()
    }
}

fn histogram_bin(db: f32) -> usize {
    let b = (db - HISTOGRAM_MIN_DB).floor();
    if b <= 0.0 {
        0
    } else {
        (b as usize).min(HISTOGRAM_BINS - 1)
    }
}

/// Keeps the thresholded echoes of one scene in memory, with statistics.
#[derive(Debug, Clone)]
pub struct SceneBuffer {
    config: SceneBufferConfig,
    points: Vec<ScenePoint>,
    stats: SceneStats,
}

/// What the buffer did with one echo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Below the threshold: counted only.
    Below,
    /// Kept.
    Kept,
    /// Above the threshold but the buffer is full: counted only. Returned for every such
    /// echo; the first one is the moment to warn.
    OverCap,
}

impl SceneBuffer {
    /// An empty buffer.
    pub fn new(config: SceneBufferConfig) -> Self {
        Self {
            config,
            points: Vec::new(),
            stats: SceneStats::default(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &SceneBufferConfig {
        &self.config
    }

    /// Offers one echo; `pps_locked` tells whether its time was locked to the PPS.
    pub fn push(&mut self, point: ScenePoint, pps_locked: bool) -> Pushed {
        let range = point.xyz_l_m.norm();
        self.push_lazy(
            point.time,
            pps_locked,
            range,
            point.reflectance_db,
            point.amplitude_db,
            || point.xyz_l_m,
        )
    }

    /// [`SceneBuffer::push`] with the SOCS position computed by `xyz_l_m` only for an echo
    /// that is kept (passes the threshold, buffer not full): the decoder's fast path
    /// ([`crate::calib::scene_rxp::push_tagged_echo`]). `range_m`: the echo's range for
    /// [`SceneStats::max_range_m`], m (its distance from the beam's origin).
    pub fn push_lazy(
        &mut self,
        time: GpsTime,
        pps_locked: bool,
        range_m: f64,
        reflectance_db: f32,
        amplitude_db: f32,
        xyz_l_m: impl FnOnce() -> Vector3<f64>,
    ) -> Pushed {
        let s = &mut self.stats;
        s.echoes_seen += 1;
        if !pps_locked {
            s.echoes_not_pps_locked += 1;
        }
        s.first_time = Some(s.first_time.map_or(time, |t| t.min(time)));
        s.last_time = Some(s.last_time.map_or(time, |t| t.max(time)));
        let range = range_m.abs();
        if range.is_finite() {
            s.max_range_m = s.max_range_m.max(range);
        }
        if !reflectance_db.is_nan() {
            s.reflectance_histogram[histogram_bin(reflectance_db)] += 1;
        }
        if !self.config.threshold.keeps(reflectance_db, amplitude_db) {
            return Pushed::Below;
        }
        if self.points.len() >= self.config.max_kept_points {
            s.echoes_over_cap += 1;
            if s.echoes_over_cap == 1 {
                tracing::warn!(
                    cap = self.config.max_kept_points,
                    "scene buffer full: further echoes above the threshold are dropped; \
                     raise the threshold"
                );
            }
            return Pushed::OverCap;
        }
        s.echoes_kept += 1;
        self.points.push(ScenePoint {
            time,
            xyz_l_m: xyz_l_m(),
            reflectance_db,
            amplitude_db,
        });
        Pushed::Kept
    }

    /// Counts an echo that has no GPS time (the scanner clock not yet, or no longer, locked to
    /// the PPS): it cannot be placed in time, so it is only counted.
    pub fn push_untimed(&mut self) {
        self.stats.echoes_seen += 1;
        self.stats.echoes_untimed += 1;
    }

    /// Counts raw bytes recorded elsewhere (by a [`RawSceneRecorder`]).
    pub fn note_raw_bytes(&mut self, n: u64) {
        self.stats.raw_bytes += n;
    }

    /// The statistics so far.
    pub fn stats(&self) -> &SceneStats {
        &self.stats
    }

    /// The kept echoes so far.
    pub fn points(&self) -> &[ScenePoint] {
        &self.points
    }

    /// Appends `later`, a buffer of the same settings that was offered the echoes right after
    /// this one's (the next byte range of a file, [`crate::scan::ranges`]): the result is the
    /// buffer that would have been offered both in turn, the cap applied to the kept points
    /// in that order.
    pub fn append(&mut self, later: SceneBuffer) {
        let room = self
            .config
            .max_kept_points
            .saturating_sub(self.points.len());
        let taken = later.points.len().min(room);
        let dropped = (later.points.len() - taken) as u64;
        // Warned already if either buffer overflowed on its own.
        let warned = self.stats.echoes_over_cap > 0 || later.stats.echoes_over_cap > 0;
        let mut stats = SceneStats::merged(&[&self.stats, &later.stats]);
        stats.echoes_kept -= dropped;
        stats.echoes_over_cap += dropped;
        self.points.extend(later.points.into_iter().take(taken));
        self.stats = stats;
        if !warned && dropped > 0 {
            tracing::warn!(
                cap = self.config.max_kept_points,
                "scene buffer full: further echoes above the threshold are dropped; \
                 raise the threshold"
            );
        }
    }

    /// Ends the scene.
    pub fn finish(self) -> Scene {
        Scene {
            points: self.points,
            stats: self.stats,
            threshold: self.config.threshold,
        }
    }
}

/// A finished scene: the kept echoes and the statistics.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Echoes above the threshold, in arrival order.
    pub points: Vec<ScenePoint>,
    /// Statistics over every echo.
    pub stats: SceneStats,
    /// The threshold the points passed.
    pub threshold: Threshold,
}

/// Writes the raw RXP bytes of a scene to disk as they arrive. The bytes go to
/// `<path>.partial`, renamed to `path` by [`RawSceneRecorder::finish`] after an fsync, so a
/// file at `path` is always a whole scene.
pub struct RawSceneRecorder {
    out: BufWriter<File>,
    partial: PathBuf,
    path: PathBuf,
    /// Size, SHA-256 and first bytes of what was written, taken as the bytes pass.
    hasher: StreamHasher,
}

impl std::fmt::Debug for RawSceneRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RawSceneRecorder")
            .field("path", &self.path)
            .field("bytes", &self.hasher.bytes())
            .finish_non_exhaustive()
    }
}

/// A recording renamed into place.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedRecording {
    /// Where it is.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// SHA-256 of the whole file, lowercase hex.
    pub sha256: String,
    /// The scanner's identity from the stream's `header` packet (type, serial), if it had one.
    pub scanner: Option<String>,
}

impl RawSceneRecorder {
    /// Creates `<path>.partial` (truncating an old one).
    pub fn create(path: &Path) -> io::Result<Self> {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&partial)?;
        Ok(Self {
            out: BufWriter::with_capacity(1 << 20, file),
            partial,
            path: path.to_owned(),
            hasher: StreamHasher::new(),
        })
    }

    /// Appends bytes exactly as received.
    pub fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.out.write_all(bytes)?;
        self.hasher.update(bytes);
        Ok(())
    }

    /// Bytes written so far.
    pub fn bytes(&self) -> u64 {
        self.hasher.bytes()
    }

    /// Flushes, syncs and renames the file into place; returns its path, size, hash and the
    /// scanner's identity.
    pub fn finish(self) -> io::Result<FinishedRecording> {
        let file = self.out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&self.partial, &self.path)?;
        let digest = self.hasher.finish();
        Ok(FinishedRecording {
            path: self.path,
            bytes: digest.bytes,
            scanner: super::provenance::rxp_identity(&digest.head),
            sha256: digest.sha256,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn point(t: i64, refl: f32) -> ScenePoint {
        ScenePoint {
            time: GpsTime::from_ns(t),
            xyz_l_m: Vector3::new(3.0, 4.0, 0.0),
            reflectance_db: refl,
            amplitude_db: refl + 10.0,
        }
    }

    #[test]
    fn keeps_only_echoes_above_the_threshold_up_to_the_cap() {
        let mut buf = SceneBuffer::new(SceneBufferConfig {
            threshold: Threshold::Reflectance { min_db: 2.0 },
            max_kept_points: 3,
        });
        let outcomes: Vec<Pushed> = [1.0, 2.0, 5.0, -20.0, 3.0, 4.0, f32::NAN]
            .iter()
            .enumerate()
            .map(|(i, &r)| buf.push(point(100 - i as i64, r), i != 2))
            .collect();
        use Pushed::*;
        assert_eq!(outcomes, [Below, Kept, Kept, Below, Kept, OverCap, Below]);
        let scene = buf.finish();
        assert_eq!(scene.points.len(), 3);
        let s = &scene.stats;
        assert_eq!((s.echoes_seen, s.echoes_kept, s.echoes_over_cap), (7, 3, 1));
        assert!(s.overflowed());
        assert!(!s.pps_locked());
        assert_eq!(s.first_time, Some(GpsTime::from_ns(94)));
        assert_eq!(s.last_time, Some(GpsTime::from_ns(100)));
        assert_eq!(s.max_range_m, 5.0);
        assert_eq!(s.reflectance_histogram.iter().sum::<u64>(), 6);
        assert_eq!(s.echoes_at_or_above_db(2.0), 4);
    }

    #[test]
    fn amplitude_threshold_is_an_option() {
        let mut buf = SceneBuffer::new(SceneBufferConfig {
            threshold: Threshold::Amplitude { min_db: 12.0 },
            ..SceneBufferConfig::default()
        });
        assert_eq!(buf.push(point(0, 1.0), true), Pushed::Below);
        assert_eq!(buf.push(point(1, 2.5), true), Pushed::Kept);
        assert!(buf.stats().pps_locked());
        assert_eq!(buf.stats().unlocked_fraction(), 0.0);
        // An echo without GPS time is counted honestly: not locked.
        buf.push_untimed();
        assert!(!buf.stats().pps_locked());
        assert_eq!(buf.stats().echoes_seen, 3);
        assert_eq!(buf.stats().echoes_timed(), 2);
        assert!((buf.stats().unlocked_fraction() - 1.0 / 3.0).abs() < 1e-12);
        buf.push(point(2, 3.0), false);
        assert!(!buf.stats().pps_locked());
        assert_eq!(buf.stats().echoes_not_locked(), 2);
        assert!((buf.stats().unlocked_fraction() - 2.0 / 4.0).abs() < 1e-12);
        let mut none = SceneBuffer::new(SceneBufferConfig::default());
        none.push_untimed();
        assert_eq!(none.stats().unlocked_fraction(), 1.0);
    }

    #[test]
    fn raw_recorder_writes_bytes_verbatim_and_renames_on_finish() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("stop.rxp");
        let mut rec = RawSceneRecorder::create(&path).unwrap();
        rec.write(b"\xff\xff\xff\xfeabc").unwrap();
        rec.write(b"def").unwrap();
        assert!(!path.exists());
        let done = rec.finish().unwrap();
        let (p, n) = (done.path.clone(), done.bytes);
        let on_disk = std::fs::read(&p).unwrap();
        let want = super::super::provenance::hex(&<sha2::Sha256 as sha2::Digest>::digest(&on_disk));
        assert_eq!(done.sha256, want);
        assert_eq!((p.as_path(), n), (path.as_path(), 10));
        assert_eq!(std::fs::read(&path).unwrap(), b"\xff\xff\xff\xfeabcdef");
        assert!(!dir.path().join("stop.rxp.partial").exists());
    }
}
