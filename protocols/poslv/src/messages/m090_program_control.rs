//! Message 90: program control (ICD S2 Table 76; byte count 8, total 16).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Message 90. With [`ProgramControl::ALIVE`] it is the intended keep-alive: the POS drops a
/// control connection that is silent for 30 s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProgramControl {
    /// Control code (the consts below).
    pub control: u16,
}

impl ProgramControl {
    /// Data bytes after the transaction number, before the pad.
    pub const DATA_LEN: usize = 2;
    /// 0: controller alive (keep-alive, no operation).
    pub const ALIVE: u16 = 0;
    /// 1: terminate the TCP connection.
    pub const TERMINATE_TCP: u16 = 1;
    /// 100: reset GAMS.
    pub const RESET_GAMS: u16 = 100;
    /// 101: reset POS.
    pub const RESET_POS: u16 = 101;
    /// 102: shut down.
    pub const SHUTDOWN: u16 = 102;

    /// The keep-alive message.
    pub const fn alive() -> Self {
        ProgramControl {
            control: Self::ALIVE,
        }
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(ProgramControl {
            control: r.u16("control")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.u16(self.control);
    }
}
