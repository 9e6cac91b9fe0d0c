//! Group 99: versions and statistics (ICD S2 Table 36; byte count 332, total 340).

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// Group 99, identification strings and usage statistics (ICD S2 Table 36). The text
/// fields are fixed-width NUL-padded character arrays, read as Latin-1 with the trailing
/// NULs removed; the encoder truncates to the field width.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Versions {
    /// System version, comma-separated: model, version, serial, HW, SW date, ICD, OS, IMU
    /// type, GNSS types, DMI, gimbal, options (120 characters).
    pub system_version: String,
    /// Primary GNSS receiver version (80 characters).
    pub primary_gnss_version: String,
    /// Secondary GNSS receiver version (80 characters).
    pub secondary_gnss_version: String,
    /// Total operating hours, h.
    pub total_hours_h: Option<f32>,
    /// Number of runs.
    pub number_of_runs: Option<u32>,
    /// Average run length, h.
    pub average_run_length_h: Option<f32>,
    /// Longest run, h.
    pub longest_run_h: Option<f32>,
    /// Current run, h.
    pub current_run_h: Option<f32>,
}

impl Versions {
    /// Data bytes after the time/distance block, before the pad.
    pub const DATA_LEN: usize = 300;
    /// Width of the system version field, bytes.
    pub const SYSTEM_VERSION_LEN: usize = 120;
    /// Width of each GNSS version field, bytes.
    pub const GNSS_VERSION_LEN: usize = 80;

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        Ok(Versions {
            system_version: r.text(Self::SYSTEM_VERSION_LEN, "system_version")?,
            primary_gnss_version: r.text(Self::GNSS_VERSION_LEN, "primary_gnss_version")?,
            secondary_gnss_version: r.text(Self::GNSS_VERSION_LEN, "secondary_gnss_version")?,
            total_hours_h: r.opt_f32("total_hours")?,
            number_of_runs: r.opt_u32("number_of_runs")?,
            average_run_length_h: r.opt_f32("average_run_length")?,
            longest_run_h: r.opt_f32("longest_run")?,
            current_run_h: r.opt_f32("current_run")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.text(&self.system_version, Self::SYSTEM_VERSION_LEN);
        w.text(&self.primary_gnss_version, Self::GNSS_VERSION_LEN);
        w.text(&self.secondary_gnss_version, Self::GNSS_VERSION_LEN);
        w.opt_f32(self.total_hours_h);
        w.opt_u32(self.number_of_runs);
        w.opt_f32(self.average_run_length_h);
        w.opt_f32(self.longest_run_h);
        w.opt_f32(self.current_run_h);
    }
}
