//! Message 50: navigation mode control (ICD S2; byte count 8, total 16).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Message 50: ask the POS to stay, go to standby or navigate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NavigationMode {
    /// Mode: [`NavigationMode::NO_OP`], [`NavigationMode::STANDBY`] or
    /// [`NavigationMode::NAVIGATE`].
    pub mode: u8,
}

impl NavigationMode {
    /// Data bytes after the transaction number, before the pad.
    pub const DATA_LEN: usize = 1;
    /// Mode 0: no operation.
    pub const NO_OP: u8 = 0;
    /// Mode 1: standby.
    pub const STANDBY: u8 = 1;
    /// Mode 2: navigate.
    pub const NAVIGATE: u8 = 2;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(NavigationMode {
            mode: r.u8("navigation_mode")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.u8(self.mode);
    }
}
