//! GPS time as integer nanoseconds since the GPS epoch (1980-01-06T00:00:00 UTC), with GPS
//! week / seconds of week and a leap-second table for UTC.
//!
//! f64 seconds since the epoch would resolve only about 240 ns at 1.4e9 s, so the project never
//! uses them; f64 is fine for seconds of week and for differences.

use std::fmt;

/// Nanoseconds in one second.
pub const NS_PER_S: i64 = 1_000_000_000;
/// Seconds in one GPS week.
pub const SECONDS_PER_WEEK: i64 = 604_800;
/// Nanoseconds in one GPS week.
pub const NS_PER_WEEK: i64 = SECONDS_PER_WEEK * NS_PER_S;
/// Seconds from the Unix epoch (1970-01-01T00:00:00 UTC) to the GPS epoch.
pub const GPS_EPOCH_UNIX_S: i64 = 315_964_800;

/// An instant in GPS time: integer nanoseconds since the GPS epoch.
#[derive(
    Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub struct GpsTime(pub i64);

impl GpsTime {
    /// From nanoseconds since the GPS epoch.
    pub const fn from_ns(ns: i64) -> Self {
        Self(ns)
    }

    /// Nanoseconds since the GPS epoch.
    pub const fn ns(self) -> i64 {
        self.0
    }

    /// From a GPS week (full week number, not modulo 1024) and seconds of week.
    ///
    /// Seconds of week are rounded to the nearest nanosecond; values outside [0, 604800) are
    /// accepted and carry into the neighbouring week.
    pub fn from_week_sow(week: u32, sow_s: f64) -> Self {
        let whole = sow_s.floor();
        let frac_ns = ((sow_s - whole) * 1e9).round() as i64;
        Self(i64::from(week) * NS_PER_WEEK + (whole as i64) * NS_PER_S + frac_ns)
    }

    /// From a GPS week and integer nanoseconds of week.
    pub const fn from_week_ns(week: u32, ns_of_week: i64) -> Self {
        Self(week as i64 * NS_PER_WEEK + ns_of_week)
    }

    /// Full GPS week number.
    pub fn week(self) -> u32 {
        self.0.div_euclid(NS_PER_WEEK) as u32
    }

    /// Nanoseconds into the GPS week, in [0, 604800e9).
    pub fn ns_of_week(self) -> i64 {
        self.0.rem_euclid(NS_PER_WEEK)
    }

    /// Seconds of week as f64 (about 0.1 ns resolution at the end of the week).
    pub fn sow_s(self) -> f64 {
        let ns = self.ns_of_week();
        (ns / NS_PER_S) as f64 + (ns % NS_PER_S) as f64 * 1e-9
    }

    /// Adds a duration in seconds (f64), rounded to the nearest nanosecond.
    pub fn add_seconds(self, dt_s: f64) -> Self {
        Self(self.0 + (dt_s * 1e9).round() as i64)
    }

    /// `self - earlier` in seconds.
    pub fn seconds_since(self, earlier: GpsTime) -> f64 {
        (self.0 - earlier.0) as f64 * 1e-9
    }

    /// The instant nearest to `reference` whose seconds of week are `sow_s`: resolves the week
    /// of a seconds-of-week value from a nearby known instant (within half a week).
    pub fn nearest_with_sow(reference: GpsTime, sow_s: f64) -> Self {
        let candidate = Self::from_week_sow(reference.week(), sow_s);
        let diff = candidate.0 - reference.0;
        if diff > NS_PER_WEEK / 2 {
            Self(candidate.0 - NS_PER_WEEK)
        } else if diff < -NS_PER_WEEK / 2 {
            Self(candidate.0 + NS_PER_WEEK)
        } else {
            candidate
        }
    }

    /// From a Unix time in UTC (seconds and nanoseconds since 1970-01-01), adding the leap
    /// seconds of the table in force at that instant.
    pub fn from_unix_utc(unix_s: i64, nanos: u32) -> Self {
        let leap = leap_seconds_at_unix(unix_s);
        Self((unix_s - GPS_EPOCH_UNIX_S + i64::from(leap)) * NS_PER_S + i64::from(nanos))
    }

    /// From a Unix UTC time with a leap-second count given by the caller (as reported by the
    /// GNSS: POS Group 3, RXP `pps_sync_ext`).
    pub fn from_unix_utc_with_leap(unix_s: i64, nanos: u32, leap_s: i32) -> Self {
        Self((unix_s - GPS_EPOCH_UNIX_S + i64::from(leap_s)) * NS_PER_S + i64::from(nanos))
    }

    /// UTC as (Unix seconds, nanoseconds), with the leap seconds of the table.
    pub fn to_unix_utc(self) -> (i64, u32) {
        let s = self.0.div_euclid(NS_PER_S);
        let nanos = self.0.rem_euclid(NS_PER_S) as u32;
        // GPS seconds since epoch -> candidate unix; correct with the leap count at that instant.
        let mut unix = s + GPS_EPOCH_UNIX_S - i64::from(leap_seconds_at_unix(s + GPS_EPOCH_UNIX_S));
        let leap = leap_seconds_at_unix(unix);
        unix = s + GPS_EPOCH_UNIX_S - i64::from(leap);
        (unix, nanos)
    }
}

impl fmt::Debug for GpsTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "GpsTime(week {} sow {:.9})", self.week(), self.sow_s())
    }
}

impl fmt::Display for GpsTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "GPS week {} sow {:.9} s", self.week(), self.sow_s())
    }
}

/// GPS - UTC leap seconds: (Unix UTC second from which the count holds, count).
const LEAP_TABLE: [(i64, i32); 18] = [
    (362_793_600, 1),    // 1981-07-01
    (394_329_600, 2),    // 1982-07-01
    (425_865_600, 3),    // 1983-07-01
    (489_024_000, 4),    // 1985-07-01
    (567_993_600, 5),    // 1988-01-01
    (631_152_000, 6),    // 1990-01-01
    (662_688_000, 7),    // 1991-01-01
    (709_948_800, 8),    // 1992-07-01
    (741_484_800, 9),    // 1993-07-01
    (773_020_800, 10),   // 1994-07-01
    (820_454_400, 11),   // 1996-01-01
    (867_715_200, 12),   // 1997-07-01
    (915_148_800, 13),   // 1999-01-01
    (1_136_073_600, 14), // 2006-01-01
    (1_230_768_000, 15), // 2009-01-01
    (1_341_100_800, 16), // 2012-07-01
    (1_435_708_800, 17), // 2015-07-01
    (1_483_228_800, 18), // 2017-01-01
];

/// GPS - UTC in seconds at a Unix UTC instant, from the table (0 before 1981-07-01).
pub fn leap_seconds_at_unix(unix_s: i64) -> i32 {
    LEAP_TABLE
        .iter()
        .rev()
        .find(|(from, _)| unix_s >= *from)
        .map_or(0, |(_, n)| *n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn week_and_sow_round_trip() {
        let t = GpsTime::from_week_sow(1697, 342_656.342_339_578_7);
        assert_eq!(t.week(), 1697);
        assert!((t.sow_s() - 342_656.342_339_579).abs() < 1e-9);
    }

    #[test]
    fn leap_seconds_in_2012_and_2017() {
        // 2012-06-25 18:14:48 UTC: 15 s; 2012-07-01: 16 s; 2020: 18 s.
        assert_eq!(leap_seconds_at_unix(1_340_648_088), 15);
        assert_eq!(leap_seconds_at_unix(1_341_100_800), 16);
        assert_eq!(leap_seconds_at_unix(1_600_000_000), 18);
    }

    #[test]
    fn unix_round_trip_across_a_leap_second() {
        for unix in [
            1_341_100_799_i64,
            1_341_100_800,
            1_483_228_801,
            1_700_000_000,
        ] {
            let g = GpsTime::from_unix_utc(unix, 123);
            assert_eq!(g.to_unix_utc(), (unix, 123));
        }
    }

    #[test]
    fn gps_epoch_is_week_zero() {
        let g = GpsTime::from_unix_utc(GPS_EPOCH_UNIX_S, 0);
        assert_eq!(g, GpsTime(0));
        assert_eq!(g.week(), 0);
    }

    #[test]
    fn nearest_with_sow_crosses_the_week_boundary() {
        let reference = GpsTime::from_week_sow(2000, 604_799.0);
        let t = GpsTime::nearest_with_sow(reference, 1.0);
        assert_eq!(t.week(), 2001);
        assert!((t.sow_s() - 1.0).abs() < 1e-9);
    }
}
