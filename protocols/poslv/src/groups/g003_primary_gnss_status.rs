//! Group 3: primary GNSS status (ICD S2 Tables 7–11; byte count 76 + 20·n, total 84 + 20·n).

use crate::error::DecodeError;
use crate::wire::{pad_len, Reader, Writer};

/// One receiver channel record of Group 3 (ICD S2 Table 8, 20 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GnssChannel {
    /// SV PRN (S4 extended ranges: GLONASS 52–75, BeiDou 76–105, Galileo 201–252, …).
    pub prn: Option<u16>,
    /// Channel tracking status (0 L1 idle, 2 L1 acquisition, 3 L1 code lock, 5 L1 phase lock,
    /// 6/8/9/11 the same for L2; ICD Table 10).
    pub tracking_status: Option<u16>,
    /// SV azimuth, deg, [0, 360).
    pub azimuth_deg: Option<f32>,
    /// SV elevation, deg, [0, 90].
    pub elevation_deg: Option<f32>,
    /// L1 signal-to-noise ratio, dB.
    pub l1_snr_db: Option<f32>,
    /// L2 signal-to-noise ratio, dB.
    pub l2_snr_db: Option<f32>,
}

impl GnssChannel {
    /// Size of one record on the wire, bytes.
    pub const LEN: usize = 20;
}

/// Group 3, the status of the primary GNSS receiver (ICD S2 Table 7). Group 11 (secondary
/// GNSS) shares the layout.
///
/// The number of channel records is derived from the group byte count,
/// n = (byte count − 76) / 20, and is not capped at 12 (a real V5 sends 19). The channel
/// byte-count field is written as 20·n and not trusted on input.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrimaryGnssStatus {
    /// Navigation solution status, signed (−1 unknown, 0 no data, 1/2 C/A, 3/4 DGPS,
    /// 5 float RTK, 6 wide-lane RTK, 7 narrow-lane RTK, 8 P-code; 9+ version-specific).
    pub nav_solution_status: i8,
    /// Number of SVs tracked.
    pub sv_tracked: Option<u8>,
    /// Channel records.
    pub channels: Vec<GnssChannel>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f32>,
    /// Vertical dilution of precision.
    pub vdop: Option<f32>,
    /// DGPS correction latency, s.
    pub dgps_correction_latency_s: Option<f32>,
    /// DGPS reference station ID, [0, 1023].
    pub dgps_reference_id: Option<u16>,
    /// GPS week number (full week on V5; 0 = not available).
    pub gps_utc_week: Option<u32>,
    /// GPS − UTC offset, s (leap seconds, +15 in mid-2012).
    pub gps_utc_time_offset_s: Option<f64>,
    /// Seconds from the PPS to the start of the receiver's navigation message.
    pub gnss_nav_message_latency_s: Option<f32>,
    /// Geoidal separation, m.
    pub geoidal_separation_m: Option<f32>,
    /// Receiver type (16 = BD960, 17 = BD982, …).
    pub receiver_type: Option<u16>,
    /// Receiver-specific status word.
    pub receiver_status: Option<u32>,
}

impl PrimaryGnssStatus {
    /// Data bytes after the time/distance block without channel records, before the pad.
    pub const FIXED_DATA_LEN: usize = 44;

    /// Data bytes after the time/distance block for this record count, before the pad.
    pub fn data_len(&self) -> usize {
        Self::FIXED_DATA_LEN + GnssChannel::LEN * self.channels.len()
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let body = r.remaining();
        let fixed = Self::FIXED_DATA_LEN + pad_len(34, Self::FIXED_DATA_LEN);
        let records = body
            .checked_sub(fixed)
            .filter(|n| n % GnssChannel::LEN == 0);
        let Some(record_bytes) = records else {
            return Err(DecodeError::BadLength {
                expected: fixed + body.saturating_sub(fixed) / GnssChannel::LEN * GnssChannel::LEN,
                found: body,
            });
        };
        let nav_solution_status = r.i8("nav_solution_status")?;
        let sv_tracked = r.opt_u8("sv_tracked")?;
        let _channel_byte_count = r.u16("channel_status_byte_count")?;
        let channels = (0..record_bytes / GnssChannel::LEN)
            .map(|_| {
                Ok(GnssChannel {
                    prn: r.opt_u16("sv_prn")?,
                    tracking_status: r.opt_u16("channel_tracking_status")?,
                    azimuth_deg: r.opt_f32("sv_azimuth")?,
                    elevation_deg: r.opt_f32("sv_elevation")?,
                    l1_snr_db: r.opt_f32("sv_l1_snr")?,
                    l2_snr_db: r.opt_f32("sv_l2_snr")?,
                })
            })
            .collect::<Result<Vec<_>, DecodeError>>()?;
        Ok(PrimaryGnssStatus {
            nav_solution_status,
            sv_tracked,
            channels,
            hdop: r.opt_f32("hdop")?,
            vdop: r.opt_f32("vdop")?,
            dgps_correction_latency_s: r.opt_f32("dgps_correction_latency")?,
            dgps_reference_id: r.opt_u16("dgps_reference_id")?,
            gps_utc_week: r.opt_u32("gps_utc_week")?,
            gps_utc_time_offset_s: r.opt_f64("gps_utc_time_offset")?,
            gnss_nav_message_latency_s: r.opt_f32("gnss_nav_message_latency")?,
            geoidal_separation_m: r.opt_f32("geoidal_separation")?,
            receiver_type: r.opt_u16("receiver_type")?,
            receiver_status: r.opt_u32("receiver_status")?,
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>, channel_byte_count: u16) {
        w.i8(self.nav_solution_status);
        w.opt_u8(self.sv_tracked);
        w.u16(channel_byte_count);
        for c in &self.channels {
            w.opt_u16(c.prn);
            w.opt_u16(c.tracking_status);
            w.opt_f32(c.azimuth_deg);
            w.opt_f32(c.elevation_deg);
            w.opt_f32(c.l1_snr_db);
            w.opt_f32(c.l2_snr_db);
        }
        w.opt_f32(self.hdop);
        w.opt_f32(self.vdop);
        w.opt_f32(self.dgps_correction_latency_s);
        w.opt_u16(self.dgps_reference_id);
        w.opt_u32(self.gps_utc_week);
        w.opt_f64(self.gps_utc_time_offset_s);
        w.opt_f32(self.gnss_nav_message_latency_s);
        w.opt_f32(self.geoidal_separation_m);
        w.opt_u16(self.receiver_type);
        w.opt_u32(self.receiver_status);
    }
}
