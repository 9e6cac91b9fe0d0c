//! `$GRP` data groups: the [`Group`] enum, one struct per file, and the body codec shared by
//! the decoder and the encoder.

mod g001_nav_solution;
mod g002_nav_performance;
mod g003_primary_gnss_status;
mod g004_imu_data;
mod g005_event;
mod g007_pps_time_recovery;
mod g010_general_status;
mod g099_versions;

pub use g001_nav_solution::NavSolution;
pub use g002_nav_performance::NavPerformance;
pub use g003_primary_gnss_status::{GnssChannel, PrimaryGnssStatus};
pub use g004_imu_data::ImuData;
pub use g005_event::Event;
pub use g007_pps_time_recovery::PpsTimeRecovery;
pub use g010_general_status::GeneralStatus;
pub use g099_versions::Versions;

use bytes::Bytes;

use crate::error::DecodeError;
use crate::ids::GroupId;
use crate::wire::{parse_body, Reader, Writer};

/// Bytes of a group frame before its data: `$GRP`, ID, byte count, time/distance block.
pub const GROUP_HEADER_LEN: usize = 34;

/// A decoded `$GRP` group body. IDs without a decoder here become [`Group::Unknown`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Group {
    /// Group 1.
    NavSolution(NavSolution),
    /// Group 2.
    NavPerformance(NavPerformance),
    /// Group 3.
    PrimaryGnssStatus(PrimaryGnssStatus),
    /// Group 4.
    ImuData(ImuData),
    /// Group 5.
    Event1(Event),
    /// Group 6.
    Event2(Event),
    /// Group 7.
    PpsTimeRecovery(PpsTimeRecovery),
    /// Group 10 (60- or 56-byte form).
    GeneralStatus(GeneralStatus),
    /// Group 99.
    Versions(Versions),
    /// Any other group: its ID and the bytes between the time/distance block and the
    /// checksum (data and pad).
    Unknown {
        /// Group ID.
        id: GroupId,
        /// Data and pad bytes.
        payload: Bytes,
    },
}

impl Group {
    /// The group ID this body is sent with.
    pub fn id(&self) -> GroupId {
        match self {
            Group::NavSolution(_) => GroupId::NAV_SOLUTION,
            Group::NavPerformance(_) => GroupId::NAV_PERFORMANCE,
            Group::PrimaryGnssStatus(_) => GroupId::PRIMARY_GNSS_STATUS,
            Group::ImuData(_) => GroupId::IMU_DATA,
            Group::Event1(_) => GroupId::EVENT_1,
            Group::Event2(_) => GroupId::EVENT_2,
            Group::PpsTimeRecovery(_) => GroupId::PPS_TIME_RECOVERY,
            Group::GeneralStatus(_) => GroupId::GENERAL_STATUS,
            Group::Versions(_) => GroupId::VERSIONS,
            Group::Unknown { id, .. } => *id,
        }
    }

    /// True for [`Group::Unknown`].
    pub fn is_unknown(&self) -> bool {
        matches!(self, Group::Unknown { .. })
    }

    /// Decodes the body (bytes after the time/distance block up to the checksum) of group `id`.
    pub(crate) fn decode_body(id: GroupId, body: Bytes) -> Result<Group, DecodeError> {
        Ok(match id {
            GroupId::NAV_SOLUTION => Group::NavSolution(parse(
                &body,
                Some(NavSolution::DATA_LEN),
                NavSolution::read,
            )?),
            GroupId::NAV_PERFORMANCE => Group::NavPerformance(parse(
                &body,
                Some(NavPerformance::DATA_LEN),
                NavPerformance::read,
            )?),
            GroupId::PRIMARY_GNSS_STATUS => {
                Group::PrimaryGnssStatus(parse(&body, None, PrimaryGnssStatus::read)?)
            }
            GroupId::IMU_DATA => {
                Group::ImuData(parse(&body, Some(ImuData::DATA_LEN), ImuData::read)?)
            }
            GroupId::EVENT_1 => Group::Event1(parse(&body, Some(Event::DATA_LEN), Event::read)?),
            GroupId::EVENT_2 => Group::Event2(parse(&body, Some(Event::DATA_LEN), Event::read)?),
            GroupId::PPS_TIME_RECOVERY => Group::PpsTimeRecovery(parse(
                &body,
                Some(PpsTimeRecovery::DATA_LEN),
                PpsTimeRecovery::read,
            )?),
            GroupId::GENERAL_STATUS => {
                Group::GeneralStatus(parse(&body, None, GeneralStatus::read)?)
            }
            GroupId::VERSIONS => {
                Group::Versions(parse(&body, Some(Versions::DATA_LEN), Versions::read)?)
            }
            id => Group::Unknown { id, payload: body },
        })
    }

    /// Writes the data bytes (no pad) of this group.
    pub(crate) fn write_data(&self, w: &mut Writer<'_>) {
        match self {
            Group::NavSolution(g) => g.write(w),
            Group::NavPerformance(g) => g.write(w),
            Group::PrimaryGnssStatus(g) => {
                let count = GnssChannel::LEN.saturating_mul(g.channels.len());
                g.write(w, u16::try_from(count).unwrap_or(u16::MAX));
            }
            Group::ImuData(g) => g.write(w),
            Group::Event1(g) | Group::Event2(g) => g.write(w),
            Group::PpsTimeRecovery(g) => g.write(w),
            Group::GeneralStatus(g) => g.write(w),
            Group::Versions(g) => g.write(w),
            Group::Unknown { payload, .. } => w.bytes(payload),
        }
    }
}

fn parse<T>(
    body: &[u8],
    fixed_data_len: Option<usize>,
    read: impl FnOnce(&mut Reader<'_>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    parse_body(body, GROUP_HEADER_LEN, fixed_data_len, read)
}

macro_rules! from_struct {
    ($($ty:ty => $variant:ident),*) => {
        $(impl From<$ty> for Group {
            fn from(value: $ty) -> Group {
                Group::$variant(value)
            }
        })*
    };
}

from_struct!(
    NavSolution => NavSolution,
    NavPerformance => NavPerformance,
    PrimaryGnssStatus => PrimaryGnssStatus,
    ImuData => ImuData,
    PpsTimeRecovery => PpsTimeRecovery,
    GeneralStatus => GeneralStatus,
    Versions => Versions
);
