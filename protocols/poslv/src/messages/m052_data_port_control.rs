//! Messages 52 / 61: primary (real-time, TCP 5602) / secondary (logging, TCP 5603) data
//! port group selection (ICD S2 Tables 69–70; byte count 10 + 2n, +2 when n is even). The
//! 52 ↔ 5602 and 61 ↔ 5603 mapping is inferred from TNG3 and POS MV V5 (reference §1).

use crate::error::{DecodeError, EncodeError};
use crate::ids::GroupId;
use crate::wire::{Reader, Writer};

/// Message 52 or 61: which groups a data port sends and at what rate.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DataPortControl {
    /// Selected group IDs, in wire order.
    pub groups: Vec<GroupId>,
    /// Output rate, Hz, one of 1, 2, 10, 20, 25, 50, 100, 200.
    pub output_rate_hz: Option<u16>,
}

impl DataPortControl {
    /// The output rates the ICD allows, Hz.
    pub const RATES_HZ: [u16; 8] = [1, 2, 10, 20, 25, 50, 100, 200];

    /// Data bytes after the transaction number, before the pad.
    pub fn data_len(&self) -> usize {
        4 + 2 * self.groups.len()
    }

    pub(crate) fn check(&self) -> Result<u16, EncodeError> {
        u16::try_from(self.groups.len()).map_err(|_| EncodeError::CountTooLarge {
            field: "number_of_groups",
            value: self.groups.len(),
        })
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let n = r.u16("number_of_groups")?;
        let groups = (0..n)
            .map(|_| r.u16("group_id").map(GroupId))
            .collect::<Result<_, _>>()?;
        Ok(DataPortControl {
            groups,
            output_rate_hz: r.opt_u16("output_rate")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>, count: u16) {
        w.u16(count);
        for g in &self.groups {
            w.u16(g.0);
        }
        w.opt_u16(self.output_rate_hz);
    }
}
