//! Direct georeferencing of the scanner's echoes into a LAS/LAZ cloud (`onesite georef`).
//!
//! Each echo of an RXP stream (the zero-copy path: [`crate::scan::feed`] ->
//! [`crate::scan::ScanDecoder::decode_slice`] -> a [`crate::scan::ScanSink`]) with a GPS time
//! and a reflectance at or above the threshold (none by default: every timed echo) is taken
//! from the scanner frame `l` to ECEF with the POS pose interpolated at its time
//! ([`trajectory`]) and the calibration's mounting, conventions.md's
//! `x_e = p_e(t) + r_e_from_v(t) * (r_v_from_l * x_l + lever_arm)`, then to the output CRS
//! ([`output_crs`]) and written as LAS 1.4 point format 6 ([`cloud`]). Nothing holds the cloud:
//! memory is the read-ahead buffers, one batch of points and the POS records.

pub mod cloud;
pub mod output_crs;
pub mod stream;
pub mod trajectory;

use nalgebra::{Matrix3, Vector3};

pub use cloud::{CloudError, CloudHeader, CloudPoint, CloudWriter};
pub use output_crs::{OutputCrs, OutputCrsError};
pub use stream::{georef_stream, GeorefSink, GeorefStats};
pub use trajectory::{Pose, Trajectory, TrajectoryError};

use crate::calib::file::{CalibFileError, CalibrationFile};

/// The mounting parameters as georeferencing uses them: `x_v = r_v_from_l x_l + lever_arm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    /// `r_v_from_l`.
    pub r_v_from_l: Matrix3<f64>,
    /// Scanner origin in `v`, m.
    pub lever_arm_m: Vector3<f64>,
}

/// Largest disagreement between a calibration file's representations of the mounting accepted
/// (the file's numbers are written with 17 significant digits).
pub const MOUNTING_CONSISTENCY: f64 = 1e-9;

impl Mounting {
    /// The mounting of a calibration file: its `r_v_from_l` matrix and lever arm, after
    /// checking that every representation in the file agrees.
    pub fn from_file(file: &CalibrationFile) -> Result<Self, CalibFileError> {
        file.check_consistency(MOUNTING_CONSISTENCY)?;
        let m = &file.mounting;
        Ok(Self {
            r_v_from_l: Matrix3::from_fn(|i, j| m.r_v_from_l[i][j]),
            lever_arm_m: m.lever_arm(),
        })
    }

    /// A scanner point (`l`, m) in ECEF (m) at `pose`.
    #[inline]
    pub fn to_ecef(&self, pose: &Pose, x_l: &Vector3<f64>) -> Vector3<f64> {
        pose.p_e_m + pose.r_e_from_v * (self.r_v_from_l * x_l + self.lever_arm_m)
    }
}
