//! The LAS 1.4 point format 6 writer of a georeferenced cloud, through the `las` crate (LAZ
//! with its `laz` feature, chosen by the `.laz` extension).
//!
//! Points are encoded straight into the format's 30-byte records (the layout of the LAS 1.4
//! specification, R15, table 17; checked byte for byte against the `las` crate's own encoding
//! in the tests) and handed to [`las::Writer::write_points`] in batches of [`BATCH_POINTS`], so
//! memory stays at one batch whatever the cloud's size, and no `las::Point` is built per echo.
//!
//! - x, y, z: scale [`SCALE_M`] (1 mm) about an offset near the data (the first pose rounded to
//!   1 km): any point within 2,147 km of it fits;
//! - GPS time: adjusted standard GPS time (GPS seconds since the GPS epoch minus 1e9; global
//!   encoding bit 0 set);
//! - intensity: from the scanner's reflectance, `(reflectance_dB + 50) / 0.002`, rounded and
//!   clamped to 0..65535 (-50 dB .. +81.07 dB in 0.002 dB steps; NaN gives 0), stated in the
//!   `onesite` VLR (record 1) and its description;
//! - return number and number of returns from the shot; classification 0 (never classified);
//!   scan angle 0 (a terrestrial scanner has no nadir angle); point source id = the stop (or
//!   the scene's index);
//! - the CRS as an OGC WKT VLR (`LASF_Projection` 2112, global encoding bit 4).

use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use las::point::Format;
use las::{Builder, GpsTimeType, PointData, PointDataBuilder, Transform, Vector, Version, Vlr};

use super::output_crs::OutputCrs;

/// Coordinate resolution, m.
pub const SCALE_M: f64 = 0.001;
/// Points per batch handed to the writer.
pub const BATCH_POINTS: usize = 65_536;
/// Bytes of one point format 6 record.
pub const RECORD_LEN: usize = 30;
/// Reflectance of intensity 0, dB.
pub const INTENSITY_ZERO_DB: f32 = -50.0;
/// Reflectance step of one intensity unit, dB.
pub const INTENSITY_STEP_DB: f32 = 0.002;
/// The `onesite` VLR's user id.
pub const VLR_USER_ID: &str = "onesite";
/// The record id of the VLR stating the intensity scaling.
pub const VLR_INTENSITY_RECORD: u16 = 1;
/// Its description (the 32-byte field): the formula.
pub const INTENSITY_DESCRIPTION: &str = "intensity=(refl_dB+50)/0.002";
/// Its text.
pub const INTENSITY_TEXT: &str = "intensity = round((reflectance_dB + 50) / 0.002), clamped to \
0..65535 (NaN: 0); reflectance_dB is the RXP stream's reflectance field (amplitude unit x raw \
value), not RiVLib's calibrated reflectance; -50 dB .. +81.07 dB in 0.002 dB steps";
/// Nanoseconds of GPS time subtracted in adjusted standard GPS time (1e9 s).
const ADJUSTED_GPS_OFFSET_NS: i64 = 1_000_000_000_000_000_000;

/// Errors writing a cloud.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CloudError {
    /// The file cannot be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The `las` crate refused or failed (header, write, close).
    #[error("writing the LAS data: {0}")]
    Las(#[from] las::Error),
    /// A coordinate beyond the range the offset and scale can hold.
    #[error("a point at {value_m:.3} m on axis {axis} is beyond the LAS coordinate range about the offset {offset_m:.0} m")]
    OutOfRange {
        /// x, y or z.
        axis: char,
        /// The coordinate, m.
        value_m: f64,
        /// The offset, m.
        offset_m: f64,
    },
}

/// One point of the cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Coordinates in the cloud's CRS, m.
    pub xyz_m: [f64; 3],
    /// GPS time, ns since the GPS epoch.
    pub gps_ns: i64,
    /// Reflectance, dB.
    pub reflectance_db: f32,
    /// 1-based return number.
    pub return_number: u8,
    /// Returns of the shot.
    pub num_returns: u8,
    /// Point source id.
    pub source_id: u16,
}

/// Intensity of a reflectance ([`INTENSITY_TEXT`]).
#[inline]
pub fn intensity_of(reflectance_db: f32) -> u16 {
    let v = ((reflectance_db - INTENSITY_ZERO_DB) / INTENSITY_STEP_DB).round();
    if v.is_nan() {
        0
    } else {
        v.clamp(0.0, 65_535.0) as u16
    }
}

/// Adjusted standard GPS time, s, of a GPS time in ns since the epoch.
#[inline]
pub fn adjusted_gps_time_s(gps_ns: i64) -> f64 {
    (gps_ns - ADJUSTED_GPS_OFFSET_NS) as f64 * 1e-9
}

/// What the header says besides the points.
#[derive(Debug, Clone)]
pub struct CloudHeader {
    /// The CRS.
    pub crs: OutputCrs,
    /// Offset of the coordinates, m (near the data).
    pub offset_m: [f64; 3],
    /// File creation (year, day of year 1-366), from the caller's clock.
    pub created: Option<(i32, u32)>,
    /// Header's system identifier (at most 32 bytes).
    pub system_identifier: String,
}

/// Encodes one point as a point format 6 record into `out` (30 bytes appended).
#[inline]
pub fn encode_record(
    out: &mut Vec<u8>,
    p: &CloudPoint,
    offset_m: &[f64; 3],
) -> Result<(), CloudError> {
    let mut rec = [0u8; RECORD_LEN];
    for axis in 0..3 {
        let v = ((p.xyz_m[axis] - offset_m[axis]) / SCALE_M).round();
        if v.is_nan() || v < f64::from(i32::MIN) || v > f64::from(i32::MAX) {
            return Err(CloudError::OutOfRange {
                axis: ['x', 'y', 'z'][axis],
                value_m: p.xyz_m[axis],
                offset_m: offset_m[axis],
            });
        }
        rec[4 * axis..4 * axis + 4].copy_from_slice(&(v as i32).to_le_bytes());
    }
    rec[12..14].copy_from_slice(&intensity_of(p.reflectance_db).to_le_bytes());
    let (number, count, _) = las_returns(p.return_number, p.num_returns);
    rec[14] = number | (count << 4);
    // 15: classification flags, channel, scan direction, edge: 0; 16 classification 0;
    // 17 user data 0; 18-19 scan angle 0.
    rec[20..22].copy_from_slice(&p.source_id.to_le_bytes());
    rec[22..30].copy_from_slice(&adjusted_gps_time_s(p.gps_ns).to_le_bytes());
    out.extend_from_slice(&rec);
    Ok(())
}

/// The most returns of a shot a LAS 1.4 point of format 6 can say (4-bit fields).
pub const MAX_LAS_RETURNS: u8 = 15;

/// A shot's return number and count as LAS can hold them, and whether they had to be clamped:
/// a plain RXP shot may carry up to 255 echoes; beyond [`MAX_LAS_RETURNS`] both are clamped
/// to it (the 16th and later returns are all written as return 15 of 15) rather than wrapped
/// (16 of 16 became 0 of 0, an invalid return number).
pub fn las_returns(number: u8, count: u8) -> (u8, u8, bool) {
    let clamped = number > MAX_LAS_RETURNS || count > MAX_LAS_RETURNS;
    (
        number.min(MAX_LAS_RETURNS),
        count.min(MAX_LAS_RETURNS),
        clamped,
    )
}

/// A cloud being written: points in, batches to the `las` writer.
pub struct CloudWriter<W: 'static + Write + Seek + Send + Sync> {
    writer: las::Writer<W>,
    /// The slab handed to the writer (reused).
    data: PointData,
    offset_m: [f64; 3],
    batch: Vec<u8>,
    points: u64,
}

impl<W: 'static + Write + Seek + Send + Sync> std::fmt::Debug for CloudWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CloudWriter")
            .field("points", &self.points)
            .finish()
    }
}

/// The LAS header of a cloud.
pub fn las_header(h: &CloudHeader, compressed: bool) -> Result<las::Header, CloudError> {
    let mut b = Builder::from(Version::new(1, 4));
    let mut format = Format::new(6)?;
    format.is_compressed = compressed;
    b.point_format = format;
    b.gps_time_type = GpsTimeType::Standard;
    b.transforms = Vector {
        x: Transform {
            scale: SCALE_M,
            offset: h.offset_m[0],
        },
        y: Transform {
            scale: SCALE_M,
            offset: h.offset_m[1],
        },
        z: Transform {
            scale: SCALE_M,
            offset: h.offset_m[2],
        },
    };
    b.system_identifier = h.system_identifier.chars().take(32).collect();
    b.generating_software = format!("onesite {}", env!("CARGO_PKG_VERSION"));
    b.date = h
        .created
        .and_then(|(y, d)| chrono::NaiveDate::from_yo_opt(y, d));
    b.vlrs.push(Vlr {
        user_id: VLR_USER_ID.to_string(),
        record_id: VLR_INTENSITY_RECORD,
        description: INTENSITY_DESCRIPTION.to_string(),
        data: INTENSITY_TEXT.as_bytes().to_vec(),
    });
    let mut header = b.into_header()?;
    header.set_wkt_crs(h.crs.wkt().as_bytes().to_vec())?;
    Ok(header)
}

/// Whether a cloud at `path` is LAZ (`.laz`), LAS (`.las`), or neither (`None`); any case.
pub fn compressed_by_extension(path: &Path) -> Option<bool> {
    let ext = path.extension().and_then(|e| e.to_str())?;
    if ext.eq_ignore_ascii_case("laz") {
        Some(true)
    } else if ext.eq_ignore_ascii_case("las") {
        Some(false)
    } else {
        None
    }
}

impl CloudWriter<BufWriter<File>> {
    /// Creates the file at `path`, LAZ when `compressed`.
    pub fn create(path: &Path, header: &CloudHeader, compressed: bool) -> Result<Self, CloudError> {
        let file = File::create(path).map_err(|source| CloudError::Create {
            path: path.display().to_string(),
            source,
        })?;
        Self::new(BufWriter::with_capacity(1 << 20, file), header, compressed)
    }
}

impl<W: 'static + Write + Seek + Send + Sync> CloudWriter<W> {
    /// A writer over `write` (LAZ when `compressed`).
    pub fn new(write: W, header: &CloudHeader, compressed: bool) -> Result<Self, CloudError> {
        let las_header = las_header(header, compressed)?;
        let writer = las::Writer::new(write, las_header)?;
        let data = PointDataBuilder::new().for_header(writer.header()).build();
        Ok(Self {
            writer,
            data,
            offset_m: header.offset_m,
            batch: Vec::with_capacity(BATCH_POINTS * RECORD_LEN),
            points: 0,
        })
    }

    /// Adds a point.
    #[inline]
    pub fn push(&mut self, p: &CloudPoint) -> Result<(), CloudError> {
        encode_record(&mut self.batch, p, &self.offset_m)?;
        self.points += 1;
        if self.batch.len() >= BATCH_POINTS * RECORD_LEN {
            self.flush_batch()?;
        }
        Ok(())
    }

    fn flush_batch(&mut self) -> Result<(), CloudError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let n = self.batch.len() / RECORD_LEN;
        self.data.resize_for(n).copy_from_slice(&self.batch);
        self.writer.write_points(&self.data)?;
        self.batch.clear();
        Ok(())
    }

    /// Points added so far.
    pub fn points(&self) -> u64 {
        self.points
    }

    /// Writes the last batch and the final header; returns the inner writer.
    pub fn finish(mut self) -> Result<W, CloudError> {
        self.flush_batch()?;
        let mut inner = self.writer.into_inner()?;
        inner.flush().map_err(las::Error::from)?;
        Ok(inner)
    }
}

#[cfg(test)]
mod tests {
    /// Return numbers and counts beyond 15 are clamped, not wrapped (16 of 16 was written as
    /// 0 of 0), and said to be.
    #[test]
    fn returns_beyond_fifteen_are_clamped_and_flagged() {
        use super::las_returns;
        assert_eq!(las_returns(1, 1), (1, 1, false));
        assert_eq!(las_returns(15, 15), (15, 15, false));
        assert_eq!(las_returns(3, 16), (3, 15, true));
        assert_eq!(las_returns(16, 16), (15, 15, true));
        assert_eq!(las_returns(255, 255), (15, 15, true));
    }

    use super::*;

    fn header() -> CloudHeader {
        CloudHeader {
            crs: OutputCrs::Ecef,
            offset_m: [4_085_000.0, 1_200_000.0, 4_733_000.0],
            created: Some((2026, 351)),
            system_identifier: "test".into(),
        }
    }

    #[test]
    fn records_are_the_las_crates_own_encoding() {
        let h = header();
        let las_header = las_header(&h, false).unwrap();
        let points = [
            CloudPoint {
                xyz_m: [4_085_123.456_7, 1_199_876.543_2, 4_733_210.000_9],
                gps_ns: 1_450_000_000_123_456_789,
                reflectance_db: -12.345,
                return_number: 2,
                num_returns: 3,
                source_id: 7,
            },
            CloudPoint {
                xyz_m: [4_084_000.0, 1_201_000.25, 4_732_999.999_5],
                gps_ns: 1_000_000_000_000_000_001,
                reflectance_db: f32::NAN,
                return_number: 1,
                num_returns: 1,
                source_id: 0,
            },
        ];
        let mut ours = Vec::new();
        for p in &points {
            encode_record(&mut ours, p, &h.offset_m).unwrap();
        }
        let theirs = PointDataBuilder::new()
            .for_header(&las_header)
            .build_from_points(points.iter().map(|p| las::Point {
                x: p.xyz_m[0],
                y: p.xyz_m[1],
                z: p.xyz_m[2],
                intensity: intensity_of(p.reflectance_db),
                return_number: p.return_number,
                number_of_returns: p.num_returns,
                point_source_id: p.source_id,
                gps_time: Some(adjusted_gps_time_s(p.gps_ns)),
                ..las::Point::default()
            }))
            .unwrap();
        assert_eq!(ours, theirs.raw_bytes());
        assert_eq!(ours.len(), 2 * RECORD_LEN);
    }

    #[test]
    fn intensity_and_time_scalings() {
        assert_eq!(intensity_of(-50.0), 0);
        assert_eq!(intensity_of(-60.0), 0);
        assert_eq!(intensity_of(0.0), 25_000);
        assert_eq!(intensity_of(8.0), 29_000);
        assert_eq!(intensity_of(100.0), 65_535);
        assert_eq!(intensity_of(f32::NAN), 0);
        assert_eq!(adjusted_gps_time_s(1_000_000_000_000_000_000), 0.0);
        assert!((adjusted_gps_time_s(1_450_000_000_500_000_000) - 450_000_000.5).abs() < 1e-7);
        let far = CloudPoint {
            xyz_m: [4_085_000.0 + 3.0e6, 0.0, 0.0],
            gps_ns: 0,
            reflectance_db: 0.0,
            return_number: 1,
            num_returns: 1,
            source_id: 0,
        };
        let err = encode_record(&mut Vec::new(), &far, &header().offset_m).unwrap_err();
        assert!(err.to_string().contains("axis x"), "{err}");
    }
}
