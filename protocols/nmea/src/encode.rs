//! Encoders for ZDA, GGA and RMC, in the layout u-blox receivers use (time `hhmmss.ss`,
//! latitude `ddmm.mmmmm`, longitude `dddmm.mmmmm`), each returned as a complete line with
//! its checksum and CR LF. The GNSS simulator builds its serial stream from these.
//!
//! Times are truncated (not rounded) to the hundredth of a second, so that 23:59:59.999 never
//! becomes a nonexistent 24:00:00.00; a time of day of a full day or more is taken modulo one
//! day. Non-finite coordinates or values leave their fields empty.

use std::fmt::Write as _;

use crate::checksum::{checksum, hex_digits};
use crate::date::{Date, NS_PER_DAY};
use crate::sentence::{LocalZone, Talker};

/// A complete line `$<body>*hh\r\n` for `body` (address and fields, without `$` or `*`).
pub fn encode_sentence(body: &str) -> String {
    let [hi, lo] = hex_digits(checksum(body.as_bytes()));
    let mut line = String::with_capacity(body.len() + 6);
    line.push('$');
    line.push_str(body);
    line.push('*');
    line.push(char::from(hi));
    line.push(char::from(lo));
    line.push_str("\r\n");
    line
}

/// Values of a ZDA sentence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ZdaFields {
    /// Talker identifier.
    pub talker: Talker,
    /// UTC date.
    pub date: Date,
    /// UTC time of day, nanoseconds since midnight.
    pub time_of_day_ns: u64,
    /// Local zone fields; u-blox sends `00,00`.
    pub local_zone: LocalZone,
}

/// `$GPZDA,hhmmss.ss,dd,mm,yyyy,00,00*hh` for a UTC date and time of day (ns since midnight).
pub fn encode_zda(date: Date, time_of_day_ns: u64) -> String {
    encode_zda_fields(&ZdaFields {
        talker: Talker::GP,
        date,
        time_of_day_ns,
        local_zone: LocalZone {
            hours: 0,
            minutes: 0,
        },
    })
}

/// ZDA with every field chosen by the caller.
pub fn encode_zda_fields(f: &ZdaFields) -> String {
    let mut body = format!("{}ZDA,", f.talker.as_str());
    push_time(&mut body, f.time_of_day_ns);
    let zone = f.local_zone;
    let sign = if zone.hours < 0 || zone.minutes < 0 {
        "-"
    } else {
        ""
    };
    let _ = write!(
        body,
        ",{:02},{:02},{:04},{sign}{:02},{:02}",
        f.date.day(),
        f.date.month(),
        f.date.year(),
        zone.hours.unsigned_abs(),
        zone.minutes.unsigned_abs()
    );
    encode_sentence(&body)
}

/// Values of a GGA sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GgaFields {
    /// Talker identifier.
    pub talker: Talker,
    /// UTC time of day, nanoseconds since midnight.
    pub time_of_day_ns: u64,
    /// Latitude, degrees, north positive (5 decimals of minutes on the wire, about 2 cm).
    pub latitude_deg: f64,
    /// Longitude, degrees, east positive.
    pub longitude_deg: f64,
    /// Fix quality indicator, 0-8 (see [`GgaFix::quality`](crate::GgaFix::quality)).
    pub quality: u8,
    /// Satellites used.
    pub satellites: u32,
    /// Horizontal dilution of precision (2 decimals on the wire).
    pub hdop: f64,
    /// Altitude above mean sea level, metres (1 decimal on the wire).
    pub altitude_m: f64,
    /// Geoid separation, metres (1 decimal on the wire).
    pub geoid_separation_m: f64,
}

/// `$GPGGA,hhmmss.ss,ddmm.mmmmm,N,dddmm.mmmmm,E,q,nn,h.hh,a.a,M,g.g,M,,*hh`.
pub fn encode_gga(f: &GgaFields) -> String {
    let mut body = format!("{}GGA,", f.talker.as_str());
    push_time(&mut body, f.time_of_day_ns);
    body.push(',');
    push_lat_lon(&mut body, f.latitude_deg, f.longitude_deg);
    let _ = write!(body, ",{},{:02},", f.quality.min(9), f.satellites);
    push_fixed(&mut body, f.hdop, 2);
    body.push(',');
    push_fixed(&mut body, f.altitude_m, 1);
    body.push_str(",M,");
    push_fixed(&mut body, f.geoid_separation_m, 1);
    body.push_str(",M,,");
    encode_sentence(&body)
}

/// Values of an RMC sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmcFields {
    /// Talker identifier.
    pub talker: Talker,
    /// UTC time of day, nanoseconds since midnight.
    pub time_of_day_ns: u64,
    /// UTC date (sent with a two-digit year).
    pub date: Date,
    /// Status `A` when true, `V` when false; also sets the mode indicator `A` / `N`.
    pub valid: bool,
    /// Latitude, degrees, north positive.
    pub latitude_deg: f64,
    /// Longitude, degrees, east positive.
    pub longitude_deg: f64,
    /// Speed over ground, knots (3 decimals on the wire).
    pub speed_knots: f64,
    /// Course over ground, degrees true (2 decimals); `None` leaves it empty.
    pub course_deg: Option<f64>,
}

/// `$GPRMC,hhmmss.ss,A,ddmm.mmmmm,N,dddmm.mmmmm,E,s.sss,c.cc,ddmmyy,,,A*hh` (NMEA 2.3).
pub fn encode_rmc(f: &RmcFields) -> String {
    let mut body = format!("{}RMC,", f.talker.as_str());
    push_time(&mut body, f.time_of_day_ns);
    body.push_str(if f.valid { ",A," } else { ",V," });
    push_lat_lon(&mut body, f.latitude_deg, f.longitude_deg);
    body.push(',');
    push_fixed(&mut body, f.speed_knots, 3);
    body.push(',');
    if let Some(course) = f.course_deg {
        push_fixed(&mut body, course, 2);
    }
    let _ = write!(
        body,
        ",{:02}{:02}{:02},,,{}",
        f.date.day(),
        f.date.month(),
        f.date.year().rem_euclid(100),
        if f.valid { 'A' } else { 'N' }
    );
    encode_sentence(&body)
}

/// `hhmmss.ss`, truncated to centiseconds.
fn push_time(out: &mut String, time_of_day_ns: u64) {
    let t = time_of_day_ns % NS_PER_DAY;
    let centis = t / 10_000_000;
    let (s, cs) = (centis / 100, centis % 100);
    let _ = write!(
        out,
        "{:02}{:02}{:02}.{:02}",
        s / 3600,
        s / 60 % 60,
        s % 60,
        cs
    );
}

/// `ddmm.mmmmm,N,dddmm.mmmmm,E`, or `,,,` when either value is not finite.
fn push_lat_lon(out: &mut String, lat_deg: f64, lon_deg: f64) {
    if !(lat_deg.is_finite() && lon_deg.is_finite()) {
        out.push_str(",,,");
        return;
    }
    push_angle(out, lat_deg, 2, if lat_deg < 0.0 { 'S' } else { 'N' });
    out.push(',');
    push_angle(out, lon_deg, 3, if lon_deg < 0.0 { 'W' } else { 'E' });
}

/// Degrees and minutes with 5 decimals, rounded in integer units of 1e-5 minute so that a
/// rounding never produces 60 minutes.
fn push_angle(out: &mut String, deg: f64, deg_digits: usize, hemisphere: char) {
    const UNITS_PER_MIN: u64 = 100_000;
    const UNITS_PER_DEG: u64 = 60 * UNITS_PER_MIN;
    let units = (deg.abs() * UNITS_PER_DEG as f64).round().min(1e15) as u64;
    let (d, rem) = (units / UNITS_PER_DEG, units % UNITS_PER_DEG);
    let (m, frac) = (rem / UNITS_PER_MIN, rem % UNITS_PER_MIN);
    let _ = write!(out, "{d:0deg_digits$}{m:02}.{frac:05},{hemisphere}");
}

fn push_fixed(out: &mut String, value: f64, decimals: usize) {
    if value.is_finite() {
        let _ = write!(out, "{value:.decimals$}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_truncates_and_wraps() {
        let mut s = String::new();
        push_time(&mut s, NS_PER_DAY - 1);
        assert_eq!(s, "235959.99");
        s.clear();
        push_time(&mut s, NS_PER_DAY + 1_230_000_000);
        assert_eq!(s, "000001.23");
    }

    #[test]
    fn angle_rounding_carries_into_degrees() {
        let mut s = String::new();
        push_angle(&mut s, 47.999_999_999, 2, 'N');
        assert_eq!(s, "4800.00000,N");
    }

    #[test]
    fn non_finite_values_leave_fields_empty() {
        let mut s = String::new();
        push_lat_lon(&mut s, f64::NAN, 8.0);
        push_fixed(&mut s, f64::INFINITY, 2);
        assert_eq!(s, ",,,");
    }
}
