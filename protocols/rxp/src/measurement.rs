//! Events of the measurement assembler: echoes in physical units, PPS pairings, scan markers and
//! housekeeping.

use crate::packet::{
    CounterSync, HkGpsTsStatus, HkIncl, HkTime, Inclination, Packet, PpsSync, ScanDirection,
    UnsolicitedMessage,
};

/// Position of an echo among the returns of its shot (RiVLib's echo types).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EchoType {
    /// The only return of its shot.
    Single,
    /// First of several.
    First,
    /// Neither first nor last of several.
    Interior,
    /// Last of several.
    Last,
}

impl EchoType {
    /// The type of return `number` (1-based) of `count` returns.
    pub fn of(number: u8, count: u8) -> Self {
        if count <= 1 {
            Self::Single
        } else if number <= 1 {
            Self::First
        } else if number >= count {
            Self::Last
        } else {
            Self::Interior
        }
    }
}

/// One echo (target) of one laser shot, in physical units, in SOCS angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Echo {
    /// The shot's internal counter exactly as in the stream. With `systime_hr` it is the 64-bit
    /// counter in LSB of `units.time_unit_hi_prec` (= `time_unit` / 65536: the low 16 bits are a
    /// fraction of a `time_unit` tick); otherwise the u32 counter in LSB of `units.time_unit`
    /// (wraps every ~552 s).
    pub systime: u64,
    /// Whether `systime` is the 64-bit high-resolution counter.
    pub systime_hr: bool,
    /// Internal time of the shot, s: `unwrap32(ticks32) * time_unit`, where `ticks32` is
    /// `systime >> 16` (hr, the fraction dropped, as RiVLib does) or `systime` (32-bit), and
    /// `unwrap32` is done by the assembler over the stream's shots ([`Unwrap32`]).
    pub internal_time_s: f64,
    /// Echo range, m: raw range * `units.range_unit` (f32 unit widened to f64). Small negative
    /// ranges occur near the scanner.
    pub range_m: f64,
    /// Amplitude over the detection limit, dB: raw * `units.amplitude_unit` (as f32; NaN when
    /// the stream's `units` packet is level 0, which has no amplitude unit).
    pub amplitude_db: f32,
    /// The stream's raw reflectance field * `units.amplitude_unit`, dB. NOT RiVLib's calibrated
    /// reflectance (that needs calibration tables whose use is not public).
    pub reflectance_db: f32,
    /// Pulse-shape deviation (larger = more distorted; -1 occurs).
    pub deviation: i16,
    /// Echo flags as in the stream (packed frames carry only 4 bits; meanings not public).
    pub flags: u16,
    /// 1-based position among the shot's returns (returns come in ascending range).
    pub return_number: u8,
    /// Number of returns of the shot.
    pub num_returns: u8,
    /// Single / first / interior / last.
    pub echo_type: EchoType,
    /// Line (mirror, zenith) angle, rad: raw * 2 pi / `line_circle_count`.
    pub line_angle_rad: f64,
    /// Frame (head, azimuth) angle, rad: raw * 2 pi / `frame_circle_count`.
    pub frame_angle_rad: f64,
    /// Raw line angle, LSB of `line_circle_count`.
    pub line_angle_raw: i64,
    /// Raw frame angle, LSB of `frame_circle_count`.
    pub frame_angle_raw: i64,
    /// Raw range, LSB of `range_unit`.
    pub range_raw: i32,
    /// Raw amplitude, LSB of `amplitude_unit`.
    pub amplitude_raw: u16,
    /// Raw reflectance field, LSB of `amplitude_unit`.
    pub reflectance_raw: i16,
    /// Index of the shot in the stream (0-based, shots without echoes included).
    pub shot_index: u64,
    /// Stream byte offset of the packet that carried the shot (key for the first shot of a
    /// packed group, its frame for the others; the plain shot packet). Compare with
    /// [`PpsSync::stream_offset`] to order shots and PPS packets exactly.
    pub shot_offset: u64,
}

impl Echo {
    /// The shot counter in LSB of `time_unit` relative to a 32-bit counter value `ticks` (e.g.
    /// a `pps_sync` systime), modulo 2^32 into -2^31..2^31, with the hr fraction kept: for hr
    /// shots exactly `systime / 65536 - ticks`.
    pub fn ticks_since(&self, ticks: u32) -> f64 {
        if self.systime_hr {
            let whole = (self.systime >> 16) as u32;
            let frac = (self.systime & 0xFFFF) as f64 / 65536.0;
            f64::from(whole.wrapping_sub(ticks) as i32) + frac
        } else {
            f64::from((self.systime as u32).wrapping_sub(ticks) as i32)
        }
    }

    /// The shot counter in LSB of `time_unit`, truncated to 32 bits (hr: fraction dropped).
    pub fn ticks32(&self) -> u32 {
        if self.systime_hr {
            (self.systime >> 16) as u32
        } else {
            self.systime as u32
        }
    }
}

/// Unwraps a 32-bit counter into a monotonic 64-bit one, assuming successive values are less
/// than 2^31 ticks apart (about 276 s at the samples' 7.77 MHz). Steps backwards of less than
/// 2^31 are kept as such (not a wrap). Restarts from the raw value rather than overflow.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Unwrap32 {
    last: Option<i64>,
}

impl Unwrap32 {
    /// A fresh unwrapper: the first value is taken as is.
    pub fn new() -> Self {
        Self::default()
    }

    /// The same unwrapper with its last value reduced to the first period: it unwraps every
    /// later value alike, less a whole number of periods.
    pub fn reduced(self) -> Self {
        Self {
            last: self.last.map(|l| l.rem_euclid(1 << 32)),
        }
    }

    /// The unwrapped value of `ticks`.
    pub fn unwrap(&mut self, ticks: u32) -> i64 {
        let value = match self.last {
            None => i64::from(ticks),
            // After about 2^32 forward steps of up to 2^31 ticks the sum would leave i64: it
            // restarts from the raw value instead (no stream of the scanner's lasts that long).
            Some(last) => last
                .checked_add(i64::from(ticks.wrapping_sub(last as u32) as i32))
                .unwrap_or(i64::from(ticks)),
        };
        self.last = Some(value);
        value
    }
}

/// One event of the assembled measurement stream, in stream order.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Measurement {
    /// An echo of a laser shot.
    Echo(Echo),
    /// A PPS pairing (each pulse normally arrives twice: `pps_sync_ext` then `pps_sync`).
    Pps(PpsSync),
    /// `meas_start`.
    MeasStart,
    /// `meas_stop`.
    MeasStop,
    /// `line_start*`: the data of a line follows.
    LineStart(ScanDirection),
    /// `line_stop`.
    LineStop,
    /// `frame_start*`.
    FrameStart(ScanDirection),
    /// `frame_stop`.
    FrameStop,
    /// Raw inclination sample.
    Inclination(Inclination),
    /// Housekeeping inclination (0.001 deg).
    HkIncl(HkIncl),
    /// Housekeeping GNSS solution with PPS systime and sync status.
    HkGps(HkGpsTsStatus),
    /// Housekeeping scanner clock.
    HkTime(HkTime),
    /// External event counter.
    CounterSync(CounterSync),
    /// Message from the instrument.
    Message(Box<UnsolicitedMessage>),
    /// Instrument description (header, units, scan pattern, extents, geometry, mounting, range
    /// finder program, crc32 check, header_ext). Units are also kept by the assembler.
    Metadata(Box<Packet>),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap32_follows_wraps_both_ways() {
        let mut u = Unwrap32::new();
        assert_eq!(u.unwrap(0xFFFF_FFF0), 0xFFFF_FFF0);
        assert_eq!(u.unwrap(0x0000_0010), 0x1_0000_0010);
        assert_eq!(u.unwrap(0xFFFF_FFFF), 0xFFFF_FFFF);
        assert_eq!(u.unwrap(0x8000_0000), 0x8000_0000);
    }

    #[test]
    fn unwrap32_restarts_instead_of_overflowing() {
        // As after 2^32 forward steps of 2^31 - 1 ticks (about 4.3e9 shots).
        let near = i64::MAX - 10;
        let mut u = Unwrap32 { last: Some(near) };
        let ticks = (near as u32).wrapping_add(0x7FFF_FFFF);
        assert_eq!(u.unwrap(ticks), i64::from(ticks));
        assert_eq!(u.unwrap(ticks.wrapping_add(5)), i64::from(ticks) + 5);
    }

    #[test]
    fn echo_types_and_event_sizes() {
        assert_eq!(EchoType::of(1, 1), EchoType::Single);
        assert_eq!(EchoType::of(1, 3), EchoType::First);
        assert_eq!(EchoType::of(2, 3), EchoType::Interior);
        assert_eq!(EchoType::of(3, 3), EchoType::Last);
        // Events are moved per echo: keep them small.
        assert!(
            std::mem::size_of::<Measurement>() <= 128,
            "{}",
            std::mem::size_of::<Measurement>()
        );
    }
}
