//! Group 1: vehicle navigation solution (ICD S2 Table 4; byte count 132, total 140).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 1, the blended navigation solution at the POS reference point (ICD S2 Table 4).
///
/// Every value is `None` when the POS marks it invalid (NaN/Inf floats, 0xFF bytes). Angles
/// are Tate-Bryant (heading, then pitch, then roll) of the vehicle frame (x forward, y right,
/// z down) relative to local north-east-down.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NavSolution {
    /// Geodetic latitude, deg, (−90, 90].
    pub latitude_deg: Option<f64>,
    /// Longitude, deg, (−180, 180].
    pub longitude_deg: Option<f64>,
    /// Altitude, m (datum not stated by the ICD).
    pub altitude_m: Option<f64>,
    /// North velocity, m/s.
    pub north_velocity_m_s: Option<f32>,
    /// East velocity, m/s.
    pub east_velocity_m_s: Option<f32>,
    /// Down velocity, m/s.
    pub down_velocity_m_s: Option<f32>,
    /// Roll, deg, (−180, 180], positive right side down.
    pub roll_deg: Option<f64>,
    /// Pitch, deg, (−90, 90], positive nose up.
    pub pitch_deg: Option<f64>,
    /// Heading, deg, [0, 360), clockwise from (true) north.
    pub heading_deg: Option<f64>,
    /// Wander angle, deg, (−180, 180].
    pub wander_angle_deg: Option<f64>,
    /// Track angle over ground, deg, [0, 360), clockwise from north.
    pub track_angle_deg: Option<f32>,
    /// Horizontal speed, m/s, [0, ∞).
    pub speed_m_s: Option<f32>,
    /// Angular rate about the longitudinal axis, deg/s.
    pub angular_rate_longitudinal_deg_s: Option<f32>,
    /// Angular rate about the transverse axis, deg/s.
    pub angular_rate_transverse_deg_s: Option<f32>,
    /// Angular rate about the down axis, deg/s.
    pub angular_rate_down_deg_s: Option<f32>,
    /// Longitudinal acceleration, m/s².
    pub acceleration_longitudinal_m_s2: Option<f32>,
    /// Transverse acceleration, m/s².
    pub acceleration_transverse_m_s2: Option<f32>,
    /// Down acceleration, m/s².
    pub acceleration_down_m_s2: Option<f32>,
    /// Alignment status code (0 full navigation … 8 no valid solution, ICD Table 5).
    pub alignment_status: Option<u8>,
}

impl NavSolution {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 101;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(NavSolution {
            latitude_deg: r.opt_f64("latitude")?,
            longitude_deg: r.opt_f64("longitude")?,
            altitude_m: r.opt_f64("altitude")?,
            north_velocity_m_s: r.opt_f32("north_velocity")?,
            east_velocity_m_s: r.opt_f32("east_velocity")?,
            down_velocity_m_s: r.opt_f32("down_velocity")?,
            roll_deg: r.opt_f64("roll")?,
            pitch_deg: r.opt_f64("pitch")?,
            heading_deg: r.opt_f64("heading")?,
            wander_angle_deg: r.opt_f64("wander_angle")?,
            track_angle_deg: r.opt_f32("track_angle")?,
            speed_m_s: r.opt_f32("speed")?,
            angular_rate_longitudinal_deg_s: r.opt_f32("angular_rate_longitudinal")?,
            angular_rate_transverse_deg_s: r.opt_f32("angular_rate_transverse")?,
            angular_rate_down_deg_s: r.opt_f32("angular_rate_down")?,
            acceleration_longitudinal_m_s2: r.opt_f32("acceleration_longitudinal")?,
            acceleration_transverse_m_s2: r.opt_f32("acceleration_transverse")?,
            acceleration_down_m_s2: r.opt_f32("acceleration_down")?,
            alignment_status: r.opt_u8("alignment_status")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.opt_f64(self.latitude_deg);
        w.opt_f64(self.longitude_deg);
        w.opt_f64(self.altitude_m);
        w.opt_f32(self.north_velocity_m_s);
        w.opt_f32(self.east_velocity_m_s);
        w.opt_f32(self.down_velocity_m_s);
        w.opt_f64(self.roll_deg);
        w.opt_f64(self.pitch_deg);
        w.opt_f64(self.heading_deg);
        w.opt_f64(self.wander_angle_deg);
        w.opt_f32(self.track_angle_deg);
        w.opt_f32(self.speed_m_s);
        w.opt_f32(self.angular_rate_longitudinal_deg_s);
        w.opt_f32(self.angular_rate_transverse_deg_s);
        w.opt_f32(self.angular_rate_down_deg_s);
        w.opt_f32(self.acceleration_longitudinal_m_s2);
        w.opt_f32(self.acceleration_transverse_m_s2);
        w.opt_f32(self.acceleration_down_m_s2);
        w.opt_u8(self.alignment_status);
    }
}
