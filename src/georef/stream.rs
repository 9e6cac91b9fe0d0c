//! An RXP stream georeferenced into a [`CloudWriter`]: the decoder's sink ([`GeorefSink`]) and
//! the read loop ([`georef_stream`], 4 MiB reads on a second thread as `onesite calibrate`).

use std::io::{self, Read, Seek, Write};

use nalgebra::Vector3;
use onesite_rxp::RxpError;

use super::cloud::{CloudError, CloudPoint, CloudWriter};
use super::output_crs::OutputCrs;
use super::trajectory::Trajectory;
use super::Mounting;
use crate::calib::scene_rxp::FrameGate;
use crate::scan::feed::{read_ahead, SliceFeeder};
use crate::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use crate::timetag::LockState;

/// What happened to the echoes of one or more streams.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GeorefStats {
    /// Echoes inside the gate.
    pub echoes: u64,
    /// Written to the cloud.
    pub written: u64,
    /// Below the reflectance threshold.
    pub below_threshold: u64,
    /// Without GPS time.
    pub untimed: u64,
    /// With a GPS time outside the POS records or in a gap between them.
    pub outside_trajectory: u64,
    /// Written with a GPS time in holdover (not PPS-locked).
    pub holdover: u64,
    /// Beyond the output projection's domain.
    pub projection_failed: u64,
    /// Packets the decoder rejected.
    pub decode_errors: u64,
    /// Written with their return number or count clamped to LAS's 15 (a plain shot of more
    /// than 15 echoes).
    pub returns_clamped: u64,
}

impl GeorefStats {
    /// Adds another stream's counts.
    pub fn add(&mut self, o: &GeorefStats) {
        self.echoes += o.echoes;
        self.written += o.written;
        self.below_threshold += o.below_threshold;
        self.untimed += o.untimed;
        self.outside_trajectory += o.outside_trajectory;
        self.holdover += o.holdover;
        self.projection_failed += o.projection_failed;
        self.decode_errors += o.decode_errors;
        self.returns_clamped += o.returns_clamped;
    }
}

/// The decoder's echoes georeferenced into the cloud.
pub struct GeorefSink<'a, W: 'static + Write + Seek + Send + Sync> {
    /// The mounting.
    pub mounting: Mounting,
    /// The POS trajectory.
    pub trajectory: &'a mut Trajectory,
    /// The output CRS.
    pub crs: &'a OutputCrs,
    /// The cloud.
    pub cloud: &'a mut CloudWriter<W>,
    /// Echoes kept at or above this reflectance, dB (`None`: every echo).
    pub min_reflectance_db: Option<f32>,
    /// Point source id of the points.
    pub source_id: u16,
    /// Which echoes belong to the cloud.
    pub gate: FrameGate,
    /// The counts.
    pub stats: GeorefStats,
    /// The first write error (nothing more is written after it).
    pub failed: Option<CloudError>,
}

impl<W: 'static + Write + Seek + Send + Sync> ScanSink for GeorefSink<'_, W> {
    #[inline]
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        if !self.gate.keeps() || self.failed.is_some() {
            return;
        }
        self.stats.echoes += 1;
        let e = echo.echo;
        if let Some(min) = self.min_reflectance_db {
            // NaN reflectance is below any threshold.
            if e.reflectance_db.is_nan() || e.reflectance_db < min {
                self.stats.below_threshold += 1;
                return;
            }
        }
        let Some(time) = echo.tag.gps else {
            self.stats.untimed += 1;
            return;
        };
        let Some(pose) = self.trajectory.pose_at(time) else {
            self.stats.outside_trajectory += 1;
            return;
        };
        let x_l = Vector3::from(echo.xyz_socs_m());
        let x_e = self.mounting.to_ecef(&pose, &x_l);
        let Ok(xyz_m) = self.crs.of_ecef(&x_e) else {
            self.stats.projection_failed += 1;
            return;
        };
        if echo.tag.lock != LockState::Locked {
            self.stats.holdover += 1;
        }
        let point = CloudPoint {
            xyz_m,
            gps_ns: time.ns(),
            reflectance_db: e.reflectance_db,
            return_number: e.return_number,
            num_returns: e.num_returns,
            source_id: self.source_id,
        };
        let clamped = super::cloud::las_returns(e.return_number, e.num_returns).2;
        match self.cloud.push(&point) {
            Ok(()) => {
                self.stats.written += 1;
                self.stats.returns_clamped += u64::from(clamped);
            }
            Err(err) => self.failed = Some(err),
        }
    }

    fn event(&mut self, event: ScanEvent) {
        self.gate.on_event(&event);
    }

    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {
        self.stats.decode_errors += 1;
    }
}

/// Errors of one stream.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GeorefStreamError {
    /// Reading the stream failed.
    #[error("reading the scan: {0}")]
    Read(#[from] io::Error),
    /// Writing the cloud failed.
    #[error(transparent)]
    Cloud(#[from] CloudError),
}

/// Decodes `input` with `scan` and georeferences its echoes through `sink`; `progress` gets
/// the bytes read so far after each 4 MiB read. Returns the sink's counts for this stream.
pub fn georef_stream<R: Read + Send, W: 'static + Write + Seek + Send + Sync>(
    input: R,
    scan: ScanConfig,
    sink: &mut GeorefSink<'_, W>,
    mut progress: impl FnMut(u64),
) -> Result<GeorefStats, GeorefStreamError> {
    let before = sink.stats;
    let mut decoder = ScanDecoder::new(scan);
    let mut feeder = SliceFeeder::new();
    let mut total = 0u64;
    read_ahead(input, 4 << 20, |piece| {
        if sink.failed.is_none() {
            feeder.feed(piece, |data| {
                let mut pos = 0;
                decoder.decode_slice(data, &mut pos, false, sink);
                pos
            });
        }
        total += piece.len() as u64;
        progress(total);
    })?;
    feeder.finish(|data| {
        let mut pos = 0;
        decoder.decode_slice(data, &mut pos, true, sink);
        pos
    });
    if let Some(err) = sink.failed.take() {
        return Err(err.into());
    }
    let s = sink.stats;
    Ok(GeorefStats {
        echoes: s.echoes - before.echoes,
        written: s.written - before.written,
        below_threshold: s.below_threshold - before.below_threshold,
        untimed: s.untimed - before.untimed,
        outside_trajectory: s.outside_trajectory - before.outside_trajectory,
        holdover: s.holdover - before.holdover,
        projection_failed: s.projection_failed - before.projection_failed,
        decode_errors: s.decode_errors - before.decode_errors,
        returns_clamped: s.returns_clamped - before.returns_clamped,
    })
}
