//! Group 4: time-tagged IMU data (ICD S2 Table 16; byte count 60, total 68).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 4, raw IMU increments at the IMU rate (ICD S2 Table 16). The scale factors of the
/// increments and the IMU status word are not published (export control), so they stay in
/// sensor counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuData {
    /// X, Y, Z incremental velocity, IMU counts ("bits"); `None` = 0x7FFFFFFF.
    pub delta_velocity_counts: [Option<i32>; 3],
    /// X, Y, Z incremental angle, IMU counts; `None` = 0x7FFFFFFF.
    pub delta_angle_counts: [Option<i32>; 3],
    /// Data status bits: bit 0 one bad raw IMU frame, bit 1 two, bit 2 three.
    pub data_status: u8,
    /// Applanix IMU type code (e.g. 34).
    pub imu_type: Option<u8>,
    /// POS IMU data rate code (see [`ImuData::data_rate_hz`]).
    pub data_rate_code: Option<u8>,
    /// IMU status word (format withheld by Applanix).
    pub imu_status: u16,
}

impl ImuData {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 29;

    /// The IMU data rate in Hz for the known rate codes (0 = 50, 1 = 100, 2 = 200, 3 = 400,
    /// 4 = 125, 5 = 500 Hz).
    pub fn data_rate_hz(&self) -> Option<u32> {
        match self.data_rate_code? {
            0 => Some(50),
            1 => Some(100),
            2 => Some(200),
            3 => Some(400),
            4 => Some(125),
            5 => Some(500),
            _ => None,
        }
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let mut dv = [None; 3];
        for v in &mut dv {
            *v = r.opt_i32("delta_velocity")?;
        }
        let mut da = [None; 3];
        for v in &mut da {
            *v = r.opt_i32("delta_angle")?;
        }
        Ok(ImuData {
            delta_velocity_counts: dv,
            delta_angle_counts: da,
            data_status: r.u8("data_status")?,
            imu_type: r.opt_u8("imu_type")?,
            data_rate_code: r.opt_u8("data_rate")?,
            imu_status: r.u16("imu_status")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        for v in self
            .delta_velocity_counts
            .iter()
            .chain(&self.delta_angle_counts)
        {
            w.opt_i32(*v);
        }
        w.u8(self.data_status);
        w.opt_u8(self.imu_type);
        w.opt_u8(self.data_rate_code);
        w.u16(self.imu_status);
    }
}
