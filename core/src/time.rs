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

/// Largest GPS week the checked constructors accept (year 2267). Together with
/// [`MAX_CARRY_NS`] it keeps every checked result inside `i64` nanoseconds: i64 holds about
/// 15,250 weeks, and a week above about 15,250 overflowed the unchecked multiply.
pub const MAX_WEEK: u32 = 15_000;
/// Largest offset from the start of the given week (either sign) the checked constructors
/// accept: 250 weeks (about 4.8 years), ns. Offsets outside one week carry into the
/// neighbouring weeks (UTC offsets, labels that rolled over).
pub const MAX_CARRY_NS: i64 = 250 * NS_PER_WEEK;
/// [`MAX_CARRY_NS`] in seconds.
pub const MAX_CARRY_S: f64 = (250 * SECONDS_PER_WEEK) as f64;
/// Earliest instant the checked constructors return, ns since the GPS epoch.
pub const MIN_CHECKED_NS: i64 = -MAX_CARRY_NS;
/// Latest instant the checked constructors return, ns since the GPS epoch.
pub const MAX_CHECKED_NS: i64 = MAX_WEEK as i64 * NS_PER_WEEK + MAX_CARRY_NS;

/// A wire value that does not make a GPS time inside the documented range
/// ([`MAX_WEEK`], [`MAX_CARRY_NS`], [`MIN_CHECKED_NS`]..=[`MAX_CHECKED_NS`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GpsTimeError {
    /// The week number is above [`MAX_WEEK`].
    #[error("GPS week {week} is above the largest accepted week {max}")]
    WeekOutOfRange {
        /// The week given.
        week: u32,
        /// [`MAX_WEEK`].
        max: u32,
    },
    /// Seconds of week not finite or beyond ±[`MAX_CARRY_S`].
    #[error("{sow_s} seconds of week is not a finite number within ±{max_s} s")]
    SowOutOfRange {
        /// The seconds of week given.
        sow_s: f64,
        /// [`MAX_CARRY_S`].
        max_s: f64,
    },
    /// Nanoseconds of week beyond ±[`MAX_CARRY_NS`].
    #[error("{ns} ns of week is beyond ±{max_ns} ns")]
    NsOfWeekOutOfRange {
        /// The nanoseconds of week given.
        ns: i64,
        /// [`MAX_CARRY_NS`].
        max_ns: i64,
    },
    /// The result lies outside [`MIN_CHECKED_NS`]..=[`MAX_CHECKED_NS`] (a Unix time far from
    /// the GPS era, or an offset added past the range).
    #[error("{ns} ns since the GPS epoch is outside the accepted range {min_ns}..={max_ns} ns")]
    OutOfRange {
        /// The result, ns since the GPS epoch (saturated to i128 → i64 when beyond i64).
        ns: i64,
        /// [`MIN_CHECKED_NS`].
        min_ns: i64,
        /// [`MAX_CHECKED_NS`].
        max_ns: i64,
    },
}

/// An instant in GPS time: integer nanoseconds since the GPS epoch.
#[derive(
    Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub struct GpsTime(pub i64);

/// Seconds (finite, within ±[`MAX_CARRY_S`]) to ns rounded to the nearest ns, exactly for the
/// whole part.
fn checked_sow_ns(sow_s: f64) -> Result<i64, GpsTimeError> {
    if !sow_s.is_finite() || sow_s.abs() > MAX_CARRY_S {
        return Err(GpsTimeError::SowOutOfRange {
            sow_s,
            max_s: MAX_CARRY_S,
        });
    }
    let whole = sow_s.floor();
    let frac_ns = ((sow_s - whole) * 1e9).round() as i64;
    // |whole| <= 1.5e8 s: exact in i64 ns with room to spare.
    Ok(whole as i64 * NS_PER_S + frac_ns)
}

/// An i128 ns value inside the checked range, as a [`GpsTime`].
#[inline]
fn in_range(ns: i128) -> Result<GpsTime, GpsTimeError> {
    if (i128::from(MIN_CHECKED_NS)..=i128::from(MAX_CHECKED_NS)).contains(&ns) {
        Ok(GpsTime(ns as i64))
    } else {
        Err(GpsTimeError::OutOfRange {
            ns: ns.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64,
            min_ns: MIN_CHECKED_NS,
            max_ns: MAX_CHECKED_NS,
        })
    }
}

#[inline]
fn check_week(week: u32) -> Result<(), GpsTimeError> {
    if week > MAX_WEEK {
        Err(GpsTimeError::WeekOutOfRange {
            week,
            max: MAX_WEEK,
        })
    } else {
        Ok(())
    }
}

/// An i128 ns value saturated into i64 (the infallible constructors' rule).
fn saturate(ns: i128) -> GpsTime {
    GpsTime(ns.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64)
}

impl GpsTime {
    /// From nanoseconds since the GPS epoch.
    pub const fn from_ns(ns: i64) -> Self {
        Self(ns)
    }

    /// From an exact (wide) count of nanoseconds since the GPS epoch, checked: errors outside
    /// [`MIN_CHECKED_NS`]..=[`MAX_CHECKED_NS`].
    pub fn try_from_ns_wide(ns: i128) -> Result<Self, GpsTimeError> {
        in_range(ns)
    }

    /// Nanoseconds since the GPS epoch.
    pub const fn ns(self) -> i64 {
        self.0
    }

    /// From a GPS week (full week number, not modulo 1024) and seconds of week, checked: the
    /// constructor for values from the wire or a file.
    ///
    /// Seconds of week are rounded to the nearest nanosecond; values outside [0, 604800) carry
    /// into the neighbouring week. Errors: `week` above [`MAX_WEEK`], `sow_s` NaN, infinite or
    /// beyond ±[`MAX_CARRY_S`].
    pub fn try_from_week_sow(week: u32, sow_s: f64) -> Result<Self, GpsTimeError> {
        check_week(week)?;
        let ns = checked_sow_ns(sow_s)?;
        in_range(i128::from(week) * i128::from(NS_PER_WEEK) + i128::from(ns))
    }

    /// [`GpsTime::try_from_week_sow`] for trusted inputs (constants, tests, values already
    /// range-checked): never panics; outside the checked range the result saturates to the
    /// `i64` limits (NaN seconds count as 0). Values from the wire use the checked form.
    pub fn from_week_sow(week: u32, sow_s: f64) -> Self {
        Self::try_from_week_sow(week, sow_s).unwrap_or_else(|_| {
            let sow = if sow_s.is_nan() { 0.0 } else { sow_s };
            // f64 → i128 saturates; the product cannot overflow i128, the sum saturates.
            let ns = (sow * 1e9).round() as i128;
            saturate((i128::from(week) * i128::from(NS_PER_WEEK)).saturating_add(ns))
        })
    }

    /// From a GPS week and integer nanoseconds of week, checked: `week` at most
    /// [`MAX_WEEK`], `ns_of_week` within ±[`MAX_CARRY_NS`] (carrying into the neighbouring
    /// weeks).
    #[inline]
    pub fn try_from_week_ns(week: u32, ns_of_week: i64) -> Result<Self, GpsTimeError> {
        check_week(week)?;
        if ns_of_week.unsigned_abs() > MAX_CARRY_NS as u64 {
            return Err(GpsTimeError::NsOfWeekOutOfRange {
                ns: ns_of_week,
                max_ns: MAX_CARRY_NS,
            });
        }
        in_range(i128::from(week) * i128::from(NS_PER_WEEK) + i128::from(ns_of_week))
    }

    /// [`GpsTime::try_from_week_ns`] for trusted inputs: saturates to the `i64` limits,
    /// never panics.
    pub const fn from_week_ns(week: u32, ns_of_week: i64) -> Self {
        Self(
            (week as i64)
                .saturating_mul(NS_PER_WEEK)
                .saturating_add(ns_of_week),
        )
    }

    /// Full GPS week number (0 for instants before the GPS epoch, `u32::MAX` beyond it).
    pub fn week(self) -> u32 {
        self.0.div_euclid(NS_PER_WEEK).clamp(0, i64::from(u32::MAX)) as u32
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

    /// Adds a duration in seconds (f64), rounded to the nearest nanosecond; saturates at the
    /// `i64` limits (NaN adds nothing).
    pub fn add_seconds(self, dt_s: f64) -> Self {
        Self(self.0.saturating_add((dt_s * 1e9).round() as i64))
    }

    /// Adds `ns` nanoseconds; `None` on `i64` overflow.
    pub fn checked_add_ns(self, ns: i64) -> Option<Self> {
        self.0.checked_add(ns).map(Self)
    }

    /// `self - earlier` in seconds (exact difference, then rounded to f64).
    pub fn seconds_since(self, earlier: GpsTime) -> f64 {
        (i128::from(self.0) - i128::from(earlier.0)) as f64 * 1e-9
    }

    /// The instant nearest to `reference` whose seconds of week are `sow_s`: resolves the week
    /// of a seconds-of-week value from a nearby known instant (within half a week). Errors as
    /// [`GpsTime::try_from_week_sow`] (`sow_s` not finite or beyond the carry range, or a
    /// result outside the checked range).
    pub fn nearest_with_sow(reference: GpsTime, sow_s: f64) -> Result<Self, GpsTimeError> {
        let sow_ns = i128::from(checked_sow_ns(sow_s)?);
        let week_start = i128::from(reference.0) - i128::from(reference.ns_of_week());
        let candidate = week_start + sow_ns;
        let diff = candidate - i128::from(reference.0);
        let half = i128::from(NS_PER_WEEK / 2);
        let nearest = if diff > half {
            candidate - i128::from(NS_PER_WEEK)
        } else if diff < -half {
            candidate + i128::from(NS_PER_WEEK)
        } else {
            candidate
        };
        in_range(nearest)
    }

    /// From a Unix time in UTC (seconds and nanoseconds since 1970-01-01), adding the leap
    /// seconds of the table in force at that instant. Trusted inputs (the host clock):
    /// saturates at the `i64` limits.
    pub fn from_unix_utc(unix_s: i64, nanos: u32) -> Self {
        Self::from_unix_utc_with_leap(unix_s, nanos, leap_seconds_at_unix(unix_s))
    }

    /// From a Unix UTC time with a leap-second count given by the caller (as reported by the
    /// GNSS: POS Group 3, RXP `pps_sync_ext`). Saturates at the `i64` limits; values from the
    /// wire use [`GpsTime::try_from_unix_utc_with_leap`].
    pub fn from_unix_utc_with_leap(unix_s: i64, nanos: u32, leap_s: i32) -> Self {
        saturate(unix_ns(unix_s, nanos, leap_s))
    }

    /// [`GpsTime::from_unix_utc_with_leap`], checked: errors when the result lies outside
    /// [`MIN_CHECKED_NS`]..=[`MAX_CHECKED_NS`].
    pub fn try_from_unix_utc_with_leap(
        unix_s: i64,
        nanos: u32,
        leap_s: i32,
    ) -> Result<Self, GpsTimeError> {
        in_range(unix_ns(unix_s, nanos, leap_s))
    }

    /// UTC as (Unix seconds, nanoseconds), with the leap seconds of the table.
    pub fn to_unix_utc(self) -> (i64, u32) {
        let s = self.0.div_euclid(NS_PER_S);
        let nanos = self.0.rem_euclid(NS_PER_S) as u32;
        // GPS seconds since epoch -> candidate unix; correct with the leap count at that instant.
        // |s| <= 9.3e9: no overflow with the epoch offset and the leap count.
        let mut unix = s + GPS_EPOCH_UNIX_S - i64::from(leap_seconds_at_unix(s + GPS_EPOCH_UNIX_S));
        let leap = leap_seconds_at_unix(unix);
        unix = s + GPS_EPOCH_UNIX_S - i64::from(leap);
        (unix, nanos)
    }
}

/// GPS ns of a Unix UTC time with a leap count, exact in i128.
fn unix_ns(unix_s: i64, nanos: u32, leap_s: i32) -> i128 {
    (i128::from(unix_s) - i128::from(GPS_EPOCH_UNIX_S) + i128::from(leap_s)) * i128::from(NS_PER_S)
        + i128::from(nanos)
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
        let t = GpsTime::nearest_with_sow(reference, 1.0).unwrap();
        assert_eq!(t.week(), 2001);
        assert!((t.sow_s() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn checked_week_sow_accepts_the_documented_range_and_refuses_beyond_it() {
        // The largest week and carry: inside i64, exactly.
        let last = GpsTime::try_from_week_sow(MAX_WEEK, MAX_CARRY_S).unwrap();
        assert_eq!(last.ns(), MAX_CHECKED_NS);
        assert_eq!(
            GpsTime::try_from_week_sow(0, -MAX_CARRY_S).unwrap().ns(),
            MIN_CHECKED_NS
        );
        // The overflow of issue 10/16: week 15,251 (or u32::MAX / u16::MAX) from the wire.
        for week in [MAX_WEEK + 1, 15_251, u32::from(u16::MAX), u32::MAX] {
            assert_eq!(
                GpsTime::try_from_week_sow(week, 0.0),
                Err(GpsTimeError::WeekOutOfRange {
                    week,
                    max: MAX_WEEK
                })
            );
        }
        for sow in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e300,
            -1e300,
            MAX_CARRY_S + 1.0,
        ] {
            assert!(matches!(
                GpsTime::try_from_week_sow(2000, sow),
                Err(GpsTimeError::SowOutOfRange { .. })
            ));
        }
        // Inside: same value as the unchecked form.
        assert_eq!(
            GpsTime::try_from_week_sow(2000, 604_799.5).unwrap(),
            GpsTime::from_week_sow(2000, 604_799.5)
        );
    }

    #[test]
    fn unchecked_constructors_saturate_instead_of_overflowing() {
        assert_eq!(GpsTime::from_week_sow(u32::MAX, 1e300).ns(), i64::MAX);
        assert_eq!(GpsTime::from_week_sow(0, f64::NEG_INFINITY).ns(), i64::MIN);
        assert_eq!(GpsTime::from_week_sow(0, f64::NAN).ns(), 0);
        assert_eq!(GpsTime::from_week_ns(u32::MAX, i64::MAX).ns(), i64::MAX);
        assert_eq!(GpsTime::from_unix_utc(i64::MAX, 999_999_999).ns(), i64::MAX);
        assert_eq!(
            GpsTime::from_unix_utc_with_leap(i64::MIN, 0, i32::MIN).ns(),
            i64::MIN
        );
        assert_eq!(GpsTime(i64::MAX).add_seconds(1e300).ns(), i64::MAX);
        assert_eq!(
            GpsTime(i64::MIN).add_seconds(f64::NEG_INFINITY).ns(),
            i64::MIN
        );
        assert_eq!(GpsTime(i64::MAX).checked_add_ns(1), None);
        assert!(GpsTime(i64::MAX).seconds_since(GpsTime(i64::MIN)) > 1.8e10);
        assert_eq!(GpsTime(-1).week(), 0);
        assert_eq!(GpsTime(i64::MAX).week(), 15_250);
    }

    #[test]
    fn checked_week_ns_and_unix_refuse_each_extreme() {
        assert_eq!(
            GpsTime::try_from_week_ns(MAX_WEEK, MAX_CARRY_NS)
                .unwrap()
                .ns(),
            MAX_CHECKED_NS
        );
        for ns in [i64::MAX, i64::MIN, MAX_CARRY_NS + 1, -MAX_CARRY_NS - 1] {
            assert_eq!(
                GpsTime::try_from_week_ns(1, ns),
                Err(GpsTimeError::NsOfWeekOutOfRange {
                    ns,
                    max_ns: MAX_CARRY_NS
                })
            );
        }
        assert!(matches!(
            GpsTime::try_from_week_ns(u32::MAX, 0),
            Err(GpsTimeError::WeekOutOfRange { .. })
        ));
        for (unix, leap) in [(i64::MAX, i32::MAX), (i64::MIN, i32::MIN), (0, 0)] {
            assert!(matches!(
                GpsTime::try_from_unix_utc_with_leap(unix, 0, leap),
                Err(GpsTimeError::OutOfRange { .. })
            ));
        }
        let now = GpsTime::try_from_unix_utc_with_leap(1_700_000_000, 5, 18).unwrap();
        assert_eq!(now, GpsTime::from_unix_utc(1_700_000_000, 5));
    }

    #[test]
    fn nearest_with_sow_refuses_bad_seconds_and_results_out_of_range() {
        let reference = GpsTime::from_week_sow(2000, 10.0);
        assert!(GpsTime::nearest_with_sow(reference, f64::NAN).is_err());
        assert!(GpsTime::nearest_with_sow(reference, 1e300).is_err());
        assert!(GpsTime::nearest_with_sow(GpsTime(i64::MAX), 1.0).is_err());
        assert!(GpsTime::nearest_with_sow(GpsTime(i64::MIN), 1.0).is_err());
        // Just before the week: the previous week.
        let t = GpsTime::nearest_with_sow(reference, 604_790.0).unwrap();
        assert_eq!(t.week(), 1999);
    }
}
