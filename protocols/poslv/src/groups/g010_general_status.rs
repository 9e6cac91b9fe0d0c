//! Group 10: general status and FDIR (ICD S2 Table 23; byte count 60, total 68; the older
//! TNG3 form without the extended status word has byte count 56, total 64).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 10, status and fault-detection bit words (ICD S2 Table 23). Bit words are exempt
/// from the invalid-value rule and are kept as sent; bit meanings are in the consts below
/// and in the reference notes §3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GeneralStatus {
    /// General status A (alignment, navigator, logging, NVM, CPU load).
    pub status_a: u32,
    /// General status B (user accuracies, GAMS, GNSS modes).
    pub status_b: u32,
    /// General status C (aiding in use, IIN modes, corrections received).
    pub status_c: u32,
    /// FDIR level 1 status bits.
    pub fdir_level1: u32,
    /// FDIR level 1 IMU failures: count of bad IMU frames.
    pub fdir_level1_imu_failures: Option<u16>,
    /// FDIR level 2 status bits.
    pub fdir_level2: u16,
    /// FDIR level 3 status (all spare).
    pub fdir_level3: u16,
    /// FDIR level 4 status bits.
    pub fdir_level4: u16,
    /// FDIR level 5 status bits.
    pub fdir_level5: u16,
    /// Extended status bits; `None` for the 56-byte TNG3 form, which has no such word (the
    /// encoder then writes that form).
    pub extended_status: Option<u32>,
}

impl GeneralStatus {
    /// Data bytes of the 60-byte form (with extended status), before the pad (none).
    pub const DATA_LEN: usize = 30;
    /// Data bytes of the older 56-byte form (no extended status).
    pub const DATA_LEN_WITHOUT_EXTENDED: usize = 26;

    /// Status A bit 4: inertial navigator initialised.
    pub const A_NAVIGATOR_INITIALISED: u32 = 1 << 4;
    /// Status A bit 5: inertial navigator alignment active.
    pub const A_ALIGNMENT_ACTIVE: u32 = 1 << 5;
    /// Status A bit 6: degraded navigation solution.
    pub const A_DEGRADED_SOLUTION: u32 = 1 << 6;
    /// Status A bit 7: full navigation solution.
    pub const A_FULL_SOLUTION: u32 = 1 << 7;
    /// Status A bit 8: initial position valid.
    pub const A_INITIAL_POSITION_VALID: u32 = 1 << 8;
    /// Status B bit 18: primary GNSS in C/A mode.
    pub const B_PRIMARY_CA_MODE: u32 = 1 << 18;
    /// Status B bit 22: primary GNSS in narrow-lane RTK.
    pub const B_PRIMARY_NARROW_LANE_RTK: u32 = 1 << 22;

    /// Data bytes of this value's form.
    pub fn data_len(&self) -> usize {
        match self.extended_status {
            Some(_) => Self::DATA_LEN,
            None => Self::DATA_LEN_WITHOUT_EXTENDED,
        }
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let found = r.remaining();
        if found != Self::DATA_LEN && found != Self::DATA_LEN_WITHOUT_EXTENDED {
            return Err(DecodeError::BadLength {
                expected: Self::DATA_LEN,
                found,
            });
        }
        Ok(GeneralStatus {
            status_a: r.u32("general_status_a")?,
            status_b: r.u32("general_status_b")?,
            status_c: r.u32("general_status_c")?,
            fdir_level1: r.u32("fdir_level1")?,
            fdir_level1_imu_failures: r.opt_u16("fdir_level1_imu_failures")?,
            fdir_level2: r.u16("fdir_level2")?,
            fdir_level3: r.u16("fdir_level3")?,
            fdir_level4: r.u16("fdir_level4")?,
            fdir_level5: r.u16("fdir_level5")?,
            extended_status: match r.remaining() {
                0 => None,
                _ => Some(r.u32("extended_status")?),
            },
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.u32(self.status_a);
        w.u32(self.status_b);
        w.u32(self.status_c);
        w.u32(self.fdir_level1);
        w.opt_u16(self.fdir_level1_imu_failures);
        w.u16(self.fdir_level2);
        w.u16(self.fdir_level3);
        w.u16(self.fdir_level4);
        w.u16(self.fdir_level5);
        if let Some(ext) = self.extended_status {
            w.u32(ext);
        }
    }
}
