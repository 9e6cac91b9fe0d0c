//! Group 7: PPS time recovery and status (ICD S2 Table 20; byte count 36, total 44).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 7. The time/distance block of the frame carries the time and distance **of the
/// PPS edge** (the previous 1PPS), e.g. Time 1 = an integer GPS second of week.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PpsTimeRecovery {
    /// PPS count since power-up / GNSS initialisation.
    pub pps_count: Option<u32>,
    /// Time synchronisation status: 0 not synchronised, 1 synchronising, 2 fully synchronised
    /// (< 10 µs), 3 using old offset (ICD Table 20).
    pub time_sync_status: Option<u8>,
}

impl PpsTimeRecovery {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 5;
    /// `time_sync_status` value for a fully synchronised clock.
    pub const FULLY_SYNCHRONISED: u8 = 2;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(PpsTimeRecovery {
            pps_count: r.opt_u32("pps_count")?,
            time_sync_status: r.opt_u8("time_sync_status")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.opt_u32(self.pps_count);
        w.opt_u8(self.time_sync_status);
    }
}
