//! Time synchronisation and housekeeping packets.

use crate::bits::{BitReader, BitWriter};
use crate::error::DecodeError;
use crate::id::PacketId;
use crate::packet::field::{fixed_packet, read};
use crate::packet::Body;

/// Which packet a PPS pairing came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum PpsSource {
    /// `pps_sync` 12/0: systime u32 (`time_unit`), pps in ms.
    #[default]
    PpsSync,
    /// `pps_sync_ext` 12/1: as `pps_sync` plus UTC date/time and flags.
    PpsSyncExt,
    /// `pps_sync_hr` 70/0: systime u64 (`time_unit_hi_prec`), pps in us.
    PpsSyncHr,
    /// `pps_sync_hr_ext` 70/1: as `pps_sync_hr` plus UTC date/time and flags.
    PpsSyncHrExt,
}

impl PpsSource {
    /// The packet id.
    pub fn id(self) -> PacketId {
        match self {
            Self::PpsSync => PacketId::PPS_SYNC,
            Self::PpsSyncExt => PacketId::PPS_SYNC_EXT,
            Self::PpsSyncHr => PacketId::PPS_SYNC_HR,
            Self::PpsSyncHrExt => PacketId::PPS_SYNC_HR_EXT,
        }
    }

    /// Whether systime is the 64-bit high-resolution counter and pps in microseconds.
    pub fn is_hr(self) -> bool {
        matches!(self, Self::PpsSyncHr | Self::PpsSyncHrExt)
    }

    /// Whether the packet carries the UTC date/time and flags.
    pub fn is_ext(self) -> bool {
        matches!(self, Self::PpsSyncExt | Self::PpsSyncHrExt)
    }
}

/// UTC date and time of a PPS edge and the validity flags (`_ext` packets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PpsUtc {
    /// Year.
    pub year: u16,
    /// Month 1..=12.
    pub month: u8,
    /// Day of month.
    pub day: u8,
    /// Hour.
    pub hour: u8,
    /// Minute.
    pub minute: u8,
    /// Second.
    pub second: u8,
    /// B0 time of week valid, B1 week number valid, B2 leap seconds known (the UTC fields are
    /// only trustworthy with B2 set).
    pub flags: u8,
}

impl PpsUtc {
    /// Flag bit: time of week valid.
    pub const TOW_VALID: u8 = 1;
    /// Flag bit: week number valid.
    pub const WEEK_VALID: u8 = 2;
    /// Flag bit: leap seconds known.
    pub const LEAP_SECONDS_KNOWN: u8 = 4;
}

/// A (scanner counter, absolute time) pair at one PPS edge: `pps_sync`, `pps_sync_ext`,
/// `pps_sync_hr` or `pps_sync_hr_ext`.
///
/// Each pulse normally arrives twice (`pps_sync_ext` then `pps_sync` with the same systime and
/// pps); counting it once is the caller's business. PPS packets arrive 0.2-0.33 s after their
/// edge, in the middle of shot data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PpsSync {
    /// The packet this came from.
    pub source: PpsSource,
    /// Internal counter at the edge exactly as in the stream: u32 in LSB of `time_unit` for
    /// 12/x, u64 in LSB of `time_unit_hi_prec` for 70/x.
    pub systime: u64,
    /// Absolute time of the edge "since begin of week or start of day": ms for 12/x, us for
    /// 70/x (GPS time of week with the internal receiver; see [`PpsSync::pps_s`]).
    pub pps: u64,
    /// UTC date/time and flags (`_ext` packets only).
    pub utc: Option<PpsUtc>,
    /// Stream byte offset of the packet (0 when not decoded from a stream).
    pub stream_offset: u64,
}

impl PpsSync {
    /// Decodes a PPS packet of the given `source`.
    pub fn decode(source: PpsSource, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = source.id();
        let (w, t) = if source.is_hr() { (64, 128) } else { (32, 64) };
        let utc = if source.is_ext() {
            Some(PpsUtc {
                year: read(r, id, "year", t, 16)?,
                month: read(r, id, "mon", t + 16, 8)?,
                day: read(r, id, "day", t + 24, 8)?,
                hour: read(r, id, "hour", t + 32, 8)?,
                minute: read(r, id, "min", t + 40, 8)?,
                second: read(r, id, "sec", t + 48, 8)?,
                flags: read(r, id, "flags", t + 56, 8)?,
            })
        } else {
            None
        };
        Ok(Self {
            source,
            systime: read(r, id, "systime", 0, w)?,
            pps: read(r, id, "pps", w as usize, w)?,
            utc,
            stream_offset: 0,
        })
    }

    /// The counter at the edge in LSB of the 32-bit `time_unit`, wrapped to 32 bits (for 70/x
    /// the 16 fraction bits are dropped).
    pub fn ticks32(&self) -> u32 {
        if self.source.is_hr() {
            (self.systime >> 16) as u32
        } else {
            self.systime as u32
        }
    }

    /// The absolute time of the edge in seconds (of week or of day, as the stream defines).
    pub fn pps_s(&self) -> f64 {
        if self.source.is_hr() {
            self.pps as f64 / 1e6
        } else {
            self.pps as f64 / 1e3
        }
    }
}

impl Body for PpsSync {
    fn id(&self) -> PacketId {
        self.source.id()
    }
    fn encode(&self, w: &mut BitWriter) {
        let (width, t) = if self.source.is_hr() {
            (64, 128)
        } else {
            (32, 64)
        };
        w.reserve_bits(t);
        w.put_uint(0, width, self.systime);
        w.put_uint(width as usize, width, self.pps);
        if self.source.is_ext() {
            let u = self.utc.unwrap_or_default();
            w.put_uint(t, 16, u64::from(u.year));
            for (k, v) in [u.month, u.day, u.hour, u.minute, u.second, u.flags]
                .iter()
                .enumerate()
            {
                w.put_uint(t + 16 + 8 * k, 8, u64::from(*v));
            }
        }
    }
}

fixed_packet! {
    /// `hk_gps_ts_status` 10005/2: receiver solution with the PPS systime and sync status
    /// (newer subs decode as this one, tail ignored).
    HkGpsTsStatus = PacketId::HK_GPS_TS_STATUS, bits = 424;
    /// GPS time of week, ms.
    tow_ms: u32 = 0, 32;
    /// ECEF X, cm.
    ecef_x_cm: i32 = 32, 32;
    /// ECEF Y, cm.
    ecef_y_cm: i32 = 64, 32;
    /// ECEF Z, cm.
    ecef_z_cm: i32 = 96, 32;
    /// Position accuracy, cm.
    pos_acc_cm: u32 = 128, 32;
    /// Longitude, 1e-7 deg.
    longitude_1e7_deg: i32 = 160, 32;
    /// Latitude, 1e-7 deg.
    latitude_1e7_deg: i32 = 192, 32;
    /// Ellipsoidal height, mm.
    hgt_ell_mm: i32 = 224, 32;
    /// Height above mean sea level, mm.
    hgt_sea_mm: i32 = 256, 32;
    /// Horizontal accuracy, mm.
    hor_acc_mm: u32 = 288, 32;
    /// Vertical accuracy, mm.
    vert_acc_mm: u32 = 320, 32;
    /// Fix type.
    status1: u8 = 352, 8;
    /// 1 fixOK, 2 diffSoln, 4 wknSet, 8 towSet.
    status2: u8 = 360, 8;
    /// DGPS status.
    status3: u8 = 368, 8;
    /// GPS - UTC, s.
    leap_sec: i8 = 376, 8;
    /// Internal time of the PPS edge, LSB of `time_unit`.
    systime: u32 = 384, 32;
    /// Bit 0 valid GPS seen, bit 1 valid GPS in the last second, bit 7 GPS detected (compare
    /// `& 3`, samples carry 0x83).
    sync_status: u8 = 416, 8;
}

fixed_packet! {
    /// `hk_incl` 10006/0: inclination, 0.001 deg.
    HkIncl = PacketId::HK_INCL, bits = 64;
    /// Inclination along the x axis, 0.001 deg.
    roll_mdeg: i16 = 0, 16;
    /// Inclination along the y axis, 0.001 deg.
    pitch_mdeg: i16 = 16, 16;
    /// Reserved.
    reserved_02: i16 = 32, 16;
    /// Reserved.
    reserved_03: i16 = 48, 16;
}

fixed_packet! {
    /// `inclination` 26/0: raw inclination sensor sample (~2 Hz during a scan).
    Inclination = PacketId::INCLINATION, bits = 96;
    /// Internal time, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Frame angle, LSB of `frame_circle_count`.
    frame_angle: u32 = 32, 32;
    /// Raw ADC of the first axis.
    adc1: u16 = 64, 16;
    /// Raw ADC of the second axis.
    adc2: u16 = 80, 16;
}

fixed_packet! {
    /// `counter_sync` 13/0: external event counter.
    CounterSync = PacketId::COUNTER_SYNC, bits = 64;
    /// Internal time of the event, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Event count.
    count: u32 = 32, 32;
}

fixed_packet! {
    /// `hk_time` 40/0: scanner clock (local time) at a systime.
    HkTime = PacketId::HK_TIME, bits = 96;
    /// Internal time, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Year.
    year: u16 = 32, 16;
    /// Month.
    month: u8 = 48, 8;
    /// Day.
    day: u8 = 56, 8;
    /// Hour.
    hour: u8 = 64, 8;
    /// Minute.
    minute: u8 = 72, 8;
    /// Second.
    second: u8 = 80, 8;
    /// UTC offset, hours [unit INFERRED].
    utc_offset: i8 = 88, 8;
}

fixed_packet! {
    /// `unsolicited_message` 41/0: a message from the instrument.
    UnsolicitedMessage = PacketId::UNSOLICITED_MESSAGE, bits = 1736;
    /// Internal time, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Year.
    year: u16 = 32, 16;
    /// Month.
    month: u8 = 48, 8;
    /// Day.
    day: u8 = 56, 8;
    /// Hour.
    hour: u8 = 64, 8;
    /// Minute.
    minute: u8 = 72, 8;
    /// Second.
    second: u8 = 80, 8;
    /// UTC offset, hours [unit INFERRED].
    utc_offset: i8 = 88, 8;
    /// Severity (INFO..FATAL).
    kind: u8 = 96, 8;
    /// Intended follow-up actions.
    intended_followup_actions: u32 = 104, 32;
    /// Message id.
    message_id: u32 = 136, 32;
    /// Message text, `char[128]`.
    message: String = 168, 1024;
    /// Reserved.
    reserved_00: u32 = 1192, 32;
    /// Reserved, `char[64]`.
    reserved_01: String = 1224, 512;
}
