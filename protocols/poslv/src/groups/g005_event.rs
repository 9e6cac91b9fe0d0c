//! Groups 5 and 6: event 1 / event 2 (ICD S2 Tables 18–19; byte count 36, total 44).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 5 or 6: an event input edge. The time/distance block of the frame carries the time
/// and distance of the edge.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Event {
    /// Event pulse number (count of edges on this input).
    pub pulse_number: Option<u32>,
}

impl Event {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 4;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Event {
            pulse_number: r.opt_u32("event_pulse_number")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.opt_u32(self.pulse_number);
    }
}
