//! Message 20: general installation and processing parameters (ICD S2 Table 49; byte count
//! 84, total 92).

use crate::error::DecodeError;
use crate::time_tag::{DistanceKind, TimeBase};
use crate::wire::{Reader, Writer};

/// Message 20: time and distance types, lever arms and mounting angles (ICD S2 Table 49).
///
/// Lever arms go from the reference-frame origin to the sensor, resolved in the reference
/// frame (x forward, y right, z down), metres. Mounting angles are Tate-Bryant (x, y, z)
/// triples in degrees. A triple is `None` when any of its three floats is invalid (written
/// back as three all-ones floats).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneralInstallParams {
    /// What Time 1 of the groups counts.
    pub time1_base: TimeBase,
    /// What Time 2 of the groups counts.
    pub time2_base: TimeBase,
    /// What the distance tag of the groups measures.
    pub distance_kind: DistanceKind,
    /// Autostart: 0 disabled (default), 1 enabled.
    pub autostart: u8,
    /// Reference → IMU lever arm, m.
    pub ref_to_imu_lever_arm_m: Option<[f32; 3]>,
    /// Reference → primary GNSS antenna lever arm, m.
    pub ref_to_primary_gnss_lever_arm_m: Option<[f32; 3]>,
    /// Reference → auxiliary 1 GNSS antenna lever arm, m.
    pub ref_to_aux1_gnss_lever_arm_m: Option<[f32; 3]>,
    /// Reference → auxiliary 2 GNSS antenna lever arm, m.
    pub ref_to_aux2_gnss_lever_arm_m: Option<[f32; 3]>,
    /// IMU with respect to reference frame mounting angles x, y, z, deg, [−180, 180].
    pub imu_wrt_ref_mounting_angles_deg: Option<[f32; 3]>,
    /// Reference with respect to vehicle frame mounting angles x, y, z, deg.
    pub ref_wrt_vehicle_mounting_angles_deg: Option<[f32; 3]>,
    /// Multipath environment: 0 low, 1 medium, 2 high (default).
    pub multipath_environment: Option<u8>,
}

impl Default for GeneralInstallParams {
    fn default() -> Self {
        GeneralInstallParams {
            time1_base: TimeBase::GpsSecondsOfWeek,
            time2_base: TimeBase::PosTime,
            distance_kind: DistanceKind::Pos,
            autostart: 0,
            ref_to_imu_lever_arm_m: Some([0.0; 3]),
            ref_to_primary_gnss_lever_arm_m: Some([0.0; 3]),
            ref_to_aux1_gnss_lever_arm_m: Some([0.0; 3]),
            ref_to_aux2_gnss_lever_arm_m: Some([0.0; 3]),
            imu_wrt_ref_mounting_angles_deg: Some([0.0; 3]),
            ref_wrt_vehicle_mounting_angles_deg: Some([0.0; 3]),
            multipath_environment: Some(2),
        }
    }
}

impl GeneralInstallParams {
    /// Data bytes after the transaction number, before the pad.
    pub const DATA_LEN: usize = 76;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let types = r.u8("time_types")?;
        Ok(GeneralInstallParams {
            time1_base: TimeBase::from_code(types & 0x0f),
            time2_base: TimeBase::from_code(types >> 4),
            distance_kind: DistanceKind::from_code(r.u8("distance_type")?),
            autostart: r.u8("autostart")?,
            ref_to_imu_lever_arm_m: r.opt_f32x3("ref_to_imu_lever_arm")?,
            ref_to_primary_gnss_lever_arm_m: r.opt_f32x3("ref_to_primary_gnss_lever_arm")?,
            ref_to_aux1_gnss_lever_arm_m: r.opt_f32x3("ref_to_aux1_gnss_lever_arm")?,
            ref_to_aux2_gnss_lever_arm_m: r.opt_f32x3("ref_to_aux2_gnss_lever_arm")?,
            imu_wrt_ref_mounting_angles_deg: r.opt_f32x3("imu_wrt_ref_mounting_angles")?,
            ref_wrt_vehicle_mounting_angles_deg: r.opt_f32x3("ref_wrt_vehicle_mounting_angles")?,
            multipath_environment: r.opt_u8("multipath_environment")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.u8(self.time1_base.code() | (self.time2_base.code() << 4));
        w.u8(self.distance_kind.code());
        w.u8(self.autostart);
        w.opt_f32x3(self.ref_to_imu_lever_arm_m);
        w.opt_f32x3(self.ref_to_primary_gnss_lever_arm_m);
        w.opt_f32x3(self.ref_to_aux1_gnss_lever_arm_m);
        w.opt_f32x3(self.ref_to_aux2_gnss_lever_arm_m);
        w.opt_f32x3(self.imu_wrt_ref_mounting_angles_deg);
        w.opt_f32x3(self.ref_wrt_vehicle_mounting_angles_deg);
        w.opt_u8(self.multipath_environment);
    }
}
