//! Test-side NMEA writer, independent of the crate's encoder: it formats the fields its own
//! way and computes the checksum with its own loop, so the crate is not tested against itself.

#![allow(dead_code)]

/// `$body*HH\r\n` (or `!body...` when `body` starts with `!`), checksum computed here.
pub fn line(body: &str) -> String {
    let (start, rest) = match body.strip_prefix('!') {
        Some(rest) => ('!', rest),
        None => ('$', body),
    };
    let mut x = 0u8;
    for b in rest.bytes() {
        x ^= b;
    }
    format!("{start}{rest}*{x:02X}\r\n")
}

/// Time of day in centiseconds as `hhmmss.cc`.
pub fn hms(centis: u32) -> String {
    let s = centis / 100;
    format!(
        "{:02}{:02}{:02}.{:02}",
        s / 3600,
        (s % 3600) / 60,
        s % 60,
        centis % 100
    )
}

/// Latitude or longitude in 1e-5 minutes of arc (signed), as `d..dmm.mmmmm,H`.
pub fn angle(units: i64, deg_width: usize, pos: char, neg: char) -> String {
    let a = units.unsigned_abs();
    let deg = a / 6_000_000;
    let min_units = a % 6_000_000;
    let hemi = if units < 0 { neg } else { pos };
    format!(
        "{deg:0width$}{:02}.{:05},{hemi}",
        min_units / 100_000,
        min_units % 100_000,
        width = deg_width
    )
}

/// Degrees from 1e-5 minute units.
pub fn units_to_deg(units: i64) -> f64 {
    units as f64 / 6_000_000.0
}

/// A sentence the generators produce, with the values it carries.
#[derive(Debug, Clone, PartialEq)]
pub enum Spec {
    /// ZDA: centiseconds of day, (year, month, day).
    Zda { centis: u32, ymd: (i32, u8, u8) },
    /// GGA: centiseconds, lat/lon in 1e-5 minutes, quality, satellites, hdop in 1/100,
    /// altitude in decimetres.
    Gga {
        centis: u32,
        lat: i64,
        lon: i64,
        quality: u8,
        sats: u8,
        hdop_centi: u16,
        alt_dm: i32,
    },
    /// RMC: centiseconds, valid, lat/lon, speed in 1/1000 knot, (year 2000-2082, month, day).
    Rmc {
        centis: u32,
        valid: bool,
        lat: i64,
        lon: i64,
        speed_milli: u32,
        ymd: (i32, u8, u8),
    },
}

impl Spec {
    /// The complete line with CR LF.
    pub fn to_line(&self) -> String {
        match *self {
            Spec::Zda {
                centis,
                ymd: (y, m, d),
            } => line(&format!("GPZDA,{},{d:02},{m:02},{y:04},00,00", hms(centis))),
            Spec::Gga {
                centis,
                lat,
                lon,
                quality,
                sats,
                hdop_centi,
                alt_dm,
            } => {
                let alt_sign = if alt_dm < 0 { "-" } else { "" };
                let alt = alt_dm.unsigned_abs();
                line(&format!(
                    "GNGGA,{},{},{},{quality},{sats:02},{}.{:02},{alt_sign}{}.{},M,47.3,M,,",
                    hms(centis),
                    angle(lat, 2, 'N', 'S'),
                    angle(lon, 3, 'E', 'W'),
                    hdop_centi / 100,
                    hdop_centi % 100,
                    alt / 10,
                    alt % 10
                ))
            }
            Spec::Rmc {
                centis,
                valid,
                lat,
                lon,
                speed_milli,
                ymd: (y, m, d),
            } => line(&format!(
                "GPRMC,{},{},{},{},{}.{:03},,{d:02}{m:02}{:02},,,{}",
                hms(centis),
                if valid { 'A' } else { 'V' },
                angle(lat, 2, 'N', 'S'),
                angle(lon, 3, 'E', 'W'),
                speed_milli / 1000,
                speed_milli % 1000,
                y % 100,
                if valid { 'A' } else { 'N' }
            )),
        }
    }
}
