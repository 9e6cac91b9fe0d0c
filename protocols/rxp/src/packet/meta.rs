//! Instrument description packets: header, id tables, units, scan pattern, geometry.
//!
//! Layouts from RIEGL's `ridataspec.hpp` as restated in the project's RXP reference (appendix).

use crate::bits::{BitReader, BitWriter};
use crate::error::DecodeError;
use crate::id::PacketId;
use crate::packet::field::{fixed_packet, read};
use crate::packet::Body;

/// `header` 1/0: instrument identity and the short-id table.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Header {
    /// Instrument type, `char[16]` (e.g. `VZ-400`; cutting tools overwrite it).
    pub type_id: String,
    /// Build, `char[16]`.
    pub build: String,
    /// Serial number, `char[16]`.
    pub serial: String,
    /// Short-id table: entry k is the id of short id k + 1 (at most 252 are usable).
    pub id_table: Vec<PacketId>,
}

impl Header {
    /// Bit offset of the id table.
    pub const TABLE_OFFSET: usize = 384;

    /// Decodes the payload.
    pub fn decode(r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = PacketId::HEADER;
        Ok(Self {
            type_id: read(r, id, "type_id", 0, 128)?,
            build: read(r, id, "build", 128, 128)?,
            serial: read(r, id, "serial", 256, 128)?,
            id_table: id_list(r.bytes().get(Self::TABLE_OFFSET / 8..).unwrap_or(&[])),
        })
    }
}

impl Body for Header {
    fn id(&self) -> PacketId {
        PacketId::HEADER
    }
    fn encode(&self, w: &mut BitWriter) {
        w.put_text(0, 16, &self.type_id);
        w.put_text(128, 16, &self.build);
        w.put_text(256, 16, &self.serial);
        for (k, id) in self.id_table.iter().enumerate() {
            w.put_uint(Self::TABLE_OFFSET + 32 * k, 32, u64::from(id.to_word()));
        }
    }
}

/// `header_ext` 43/0: a further list of (main, sub) ids. This crate appends it to the short-id
/// table after the header's entries [INFERRED: harmless if the list only declares ids].
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct HeaderExt {
    /// The listed ids.
    pub ids: Vec<PacketId>,
}

impl HeaderExt {
    /// Decodes the payload.
    pub fn decode(r: &BitReader<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            ids: id_list(r.bytes()),
        })
    }
}

impl Body for HeaderExt {
    fn id(&self) -> PacketId {
        PacketId::HEADER_EXT
    }
    fn encode(&self, w: &mut BitWriter) {
        for (k, id) in self.ids.iter().enumerate() {
            w.put_uint(32 * k, 32, u64::from(id.to_word()));
        }
    }
}

fn id_list(bytes: &[u8]) -> Vec<PacketId> {
    bytes
        .chunks_exact(4)
        .map(|c| PacketId::from_word(u32::from_le_bytes([c[0], c[1], c[2], c[3]])))
        .collect()
}

/// `units` 2/0 .. `units_4` 2/4: scale factors of the raw measurement fields. Always take them
/// from the stream; they differ between instruments.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Units {
    /// Layout version 0..=4 (the sub id; a newer sub decodes as 4 with its tail ignored).
    pub level: u8,
    /// Metres per LSB of echo range.
    pub range_unit_m: f32,
    /// LSB per revolution of the line (mirror) axis.
    pub line_circle_count: u32,
    /// LSB per revolution of the frame (head) axis.
    pub frame_circle_count: u32,
    /// Seconds per LSB of the 32-bit systime.
    pub time_unit_s: f32,
    /// dB per LSB of amplitude / reflectance (level >= 1).
    pub amplitude_unit_db: Option<f32>,
    /// Seconds per LSB of the 64-bit systime (level >= 2).
    pub time_unit_hi_prec_s: Option<f32>,
    /// Valid bits of the 64-bit systime (level >= 3).
    pub time_bits_hi_prec: Option<u32>,
    /// Seconds per LSB of external time (level 4).
    pub time_unit_exttime_s: Option<f32>,
    /// Epoch of external time, `char[32]` (`UNKNOWN` or `YYYYMMDDTHH:MM:SS`) (level 4).
    pub epoch_exttime: Option<String>,
    /// Clock source, `char[16]` (`UNKNOWN`/`RTC`/`GPS`/`UTC`) (level 4).
    pub clock_source: Option<String>,
}

impl Units {
    /// Decodes the payload of sub id `sub` (sub > 4: as `units_4`).
    pub fn decode(sub: u16, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = PacketId::new(2, sub);
        let level = sub.min(4) as u8;
        let opt = |want: u8| level >= want;
        Ok(Self {
            level,
            range_unit_m: read(r, id, "range_unit", 0, 32)?,
            line_circle_count: read(r, id, "line_circle_count", 32, 32)?,
            frame_circle_count: read(r, id, "frame_circle_count", 64, 32)?,
            time_unit_s: read(r, id, "time_unit", 96, 32)?,
            amplitude_unit_db: opt(1)
                .then(|| read(r, id, "amplitude_unit", 128, 32))
                .transpose()?,
            time_unit_hi_prec_s: opt(2)
                .then(|| read(r, id, "time_unit_hi_prec", 160, 32))
                .transpose()?,
            time_bits_hi_prec: opt(3)
                .then(|| read(r, id, "time_bits_hi_prec", 192, 32))
                .transpose()?,
            time_unit_exttime_s: opt(4)
                .then(|| read(r, id, "time_unit_exttime", 224, 32))
                .transpose()?,
            epoch_exttime: opt(4)
                .then(|| read(r, id, "epoch_exttime", 256, 256))
                .transpose()?,
            clock_source: opt(4)
                .then(|| read(r, id, "clock_source", 512, 128))
                .transpose()?,
        })
    }
}

impl Body for Units {
    fn id(&self) -> PacketId {
        PacketId::new(2, u16::from(self.level.min(4)))
    }
    fn encode(&self, w: &mut BitWriter) {
        let bits = [128, 160, 192, 224, 640][usize::from(self.level.min(4))];
        w.reserve_bits(bits);
        w.put_f32(0, self.range_unit_m);
        w.put_uint(32, 32, u64::from(self.line_circle_count));
        w.put_uint(64, 32, u64::from(self.frame_circle_count));
        w.put_f32(96, self.time_unit_s);
        let level = self.level;
        if level >= 1 {
            w.put_f32(128, self.amplitude_unit_db.unwrap_or(0.0));
        }
        if level >= 2 {
            w.put_f32(160, self.time_unit_hi_prec_s.unwrap_or(0.0));
        }
        if level >= 3 {
            w.put_uint(192, 32, u64::from(self.time_bits_hi_prec.unwrap_or(0)));
        }
        if level >= 4 {
            w.put_f32(224, self.time_unit_exttime_s.unwrap_or(0.0));
            w.put_text(256, 32, self.epoch_exttime.as_deref().unwrap_or(""));
            w.put_text(512, 16, self.clock_source.as_deref().unwrap_or(""));
        }
    }
}

/// `scan_rect_fov` 5/0 and `scan_rect_fov_1` 5/1: the commanded scan pattern, degrees.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ScanRectFov {
    /// Minimum line (zenith) angle, degrees.
    pub theta_min_deg: f32,
    /// Maximum line angle, degrees.
    pub theta_max_deg: f32,
    /// Line angle increment, degrees.
    pub theta_incr_deg: f32,
    /// Minimum frame (azimuth) angle, degrees.
    pub phi_min_deg: f32,
    /// Maximum frame angle, degrees.
    pub phi_max_deg: f32,
    /// Frame angle increment, degrees.
    pub phi_incr_deg: f32,
    /// `scan_rect_fov_1` only: line scan mode bit (0 rotating, 1 oscillating).
    pub line_scan_mode: Option<u8>,
}

impl ScanRectFov {
    /// Decodes the payload of sub id `sub`.
    pub fn decode(sub: u16, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = PacketId::new(5, sub);
        Ok(Self {
            theta_min_deg: read(r, id, "theta_min", 0, 32)?,
            theta_max_deg: read(r, id, "theta_max", 32, 32)?,
            theta_incr_deg: read(r, id, "theta_incr", 64, 32)?,
            phi_min_deg: read(r, id, "phi_min", 96, 32)?,
            phi_max_deg: read(r, id, "phi_max", 128, 32)?,
            phi_incr_deg: read(r, id, "phi_incr", 160, 32)?,
            line_scan_mode: (sub >= 1)
                .then(|| read(r, id, "line_scan_mode", 192, 1))
                .transpose()?,
        })
    }
}

impl Body for ScanRectFov {
    fn id(&self) -> PacketId {
        PacketId::new(5, u16::from(self.line_scan_mode.is_some()))
    }
    fn encode(&self, w: &mut BitWriter) {
        w.reserve_bits(if self.line_scan_mode.is_some() {
            193
        } else {
            192
        });
        w.put_f32(0, self.theta_min_deg);
        w.put_f32(32, self.theta_max_deg);
        w.put_f32(64, self.theta_incr_deg);
        w.put_f32(96, self.phi_min_deg);
        w.put_f32(128, self.phi_max_deg);
        w.put_f32(160, self.phi_incr_deg);
        if let Some(mode) = self.line_scan_mode {
            w.put_uint(192, 1, u64::from(mode));
        }
    }
}

/// `range_finder_program` 38/0 and `range_finder_program_1` 38/1.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RangeFinderProgram {
    /// Measurement program number (`MEAS_SET_PROG`).
    pub meas_prog: u8,
    /// `_1` only: program name, `char[64]` (e.g. `300 kHz`).
    pub name: Option<String>,
}

impl RangeFinderProgram {
    /// Decodes the payload of sub id `sub`.
    pub fn decode(sub: u16, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = PacketId::new(38, sub);
        Ok(Self {
            meas_prog: read(r, id, "meas_prog", 0, 8)?,
            name: (sub >= 1)
                .then(|| read(r, id, "name", 8, 512))
                .transpose()?,
        })
    }
}

impl Body for RangeFinderProgram {
    fn id(&self) -> PacketId {
        PacketId::new(38, u16::from(self.name.is_some()))
    }
    fn encode(&self, w: &mut BitWriter) {
        w.reserve_bits(8);
        w.put_uint(0, 8, u64::from(self.meas_prog));
        if let Some(name) = &self.name {
            w.put_text(8, 64, name);
        }
    }
}

fixed_packet! {
    /// `extents` 57/0: value ranges of the measurement fields (`extents_1` tail ignored).
    Extents = PacketId::EXTENTS, bits = 272;
    /// Minimum range, m.
    range_min_m: f32 = 0, 32;
    /// Maximum range, m.
    range_max_m: f32 = 32, 32;
    /// Minimum amplitude, dB.
    amplitude_min_db: f32 = 64, 32;
    /// Maximum amplitude, dB.
    amplitude_max_db: f32 = 96, 32;
    /// Minimum reflectance, dB.
    reflectance_min_db: f32 = 128, 32;
    /// Maximum reflectance, dB.
    reflectance_max_db: f32 = 160, 32;
    /// Valid bits of systime.
    systime_bits: u16 = 192, 16;
    /// Minimum background radiation, raw.
    backgnd_rad_min: u16 = 208, 16;
    /// Maximum background radiation, raw.
    backgnd_rad_max: u16 = 224, 16;
    /// Minimum pulse-shape deviation.
    dev_min: i16 = 240, 16;
    /// Maximum pulse-shape deviation.
    dev_max: i16 = 256, 16;
}

fixed_packet! {
    /// `beam_geometry` 3/0.
    BeamGeometry = PacketId::BEAM_GEOMETRY, bits = 96;
    /// Beam diameter at the exit aperture, m.
    beam_exit_diameter_m: f32 = 0, 32;
    /// Beam divergence, rad.
    beam_divergence_rad: f32 = 32, 32;
    /// Beam focus distance, m [unit INFERRED].
    beam_focus_m: f32 = 64, 32;
}

fixed_packet! {
    /// `device_mounting` 30/0: heights along SOCS z, m.
    DeviceMounting = PacketId::DEVICE_MOUNTING, bits = 160;
    /// Base offset, m.
    base_ofs_m: f32 = 0, 32;
    /// Battery offset, m.
    bat_ofs_m: f32 = 32, 32;
    /// GNSS antenna height over the SOCS origin, m.
    gps_ofs_m: f32 = 64, 32;
    /// Offset of the SOCNB, m.
    socnb_ofs_m: f32 = 96, 32;
    /// Height of the SOCS origin over the tripod base plate, m.
    soc_ofs_m: f32 = 128, 32;
}

fixed_packet! {
    /// `crc32_check` 50/0 (hard-wired marker `0xFFFFFFFD`). The CRC's coverage is not public,
    /// so it is carried, not checked.
    Crc32Check = PacketId::CRC32_CHECK, bits = 64;
    /// Stream id.
    stream_id: u8 = 0, 8;
    /// Sequence number (24 bits).
    sequence: u32 = 8, 24;
    /// CRC-32 value.
    crc: u32 = 32, 32;
}
