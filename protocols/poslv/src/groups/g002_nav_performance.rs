//! Group 2: vehicle navigation performance metrics (ICD S2 Table 6; byte count 80, total 88).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 2, RMS errors of the navigation solution of Group 1 (ICD S2 Table 6).
/// `None` = invalid (NaN/Inf on the wire).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NavPerformance {
    /// North position RMS error, m.
    pub north_position_rms_m: Option<f32>,
    /// East position RMS error, m.
    pub east_position_rms_m: Option<f32>,
    /// Down position RMS error, m.
    pub down_position_rms_m: Option<f32>,
    /// North velocity RMS error, m/s.
    pub north_velocity_rms_m_s: Option<f32>,
    /// East velocity RMS error, m/s.
    pub east_velocity_rms_m_s: Option<f32>,
    /// Down velocity RMS error, m/s.
    pub down_velocity_rms_m_s: Option<f32>,
    /// Roll RMS error, deg.
    pub roll_rms_deg: Option<f32>,
    /// Pitch RMS error, deg.
    pub pitch_rms_deg: Option<f32>,
    /// Heading RMS error, deg.
    pub heading_rms_deg: Option<f32>,
    /// Horizontal error ellipsoid semi-major axis, m.
    pub error_ellipsoid_semi_major_m: Option<f32>,
    /// Horizontal error ellipsoid semi-minor axis, m.
    pub error_ellipsoid_semi_minor_m: Option<f32>,
    /// Error ellipsoid orientation, deg, (0, 360].
    pub error_ellipsoid_orientation_deg: Option<f32>,
}

impl NavPerformance {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 48;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(NavPerformance {
            north_position_rms_m: r.opt_f32("north_position_rms")?,
            east_position_rms_m: r.opt_f32("east_position_rms")?,
            down_position_rms_m: r.opt_f32("down_position_rms")?,
            north_velocity_rms_m_s: r.opt_f32("north_velocity_rms")?,
            east_velocity_rms_m_s: r.opt_f32("east_velocity_rms")?,
            down_velocity_rms_m_s: r.opt_f32("down_velocity_rms")?,
            roll_rms_deg: r.opt_f32("roll_rms")?,
            pitch_rms_deg: r.opt_f32("pitch_rms")?,
            heading_rms_deg: r.opt_f32("heading_rms")?,
            error_ellipsoid_semi_major_m: r.opt_f32("error_ellipsoid_semi_major")?,
            error_ellipsoid_semi_minor_m: r.opt_f32("error_ellipsoid_semi_minor")?,
            error_ellipsoid_orientation_deg: r.opt_f32("error_ellipsoid_orientation")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        for v in [
            self.north_position_rms_m,
            self.east_position_rms_m,
            self.down_position_rms_m,
            self.north_velocity_rms_m_s,
            self.east_velocity_rms_m_s,
            self.down_velocity_rms_m_s,
            self.roll_rms_deg,
            self.pitch_rms_deg,
            self.heading_rms_deg,
            self.error_ellipsoid_semi_major_m,
            self.error_ellipsoid_semi_minor_m,
            self.error_ellipsoid_orientation_deg,
        ] {
            w.opt_f32(v);
        }
    }
}
