//! Calendar dates in the proleptic Gregorian calendar (UTC), with day counts from the Unix
//! epoch, so that the time model can step across midnight and month ends without a date crate.

use std::fmt;

/// Seconds in one UTC day without a leap second.
pub const SECONDS_PER_DAY: i64 = 86_400;
/// Nanoseconds in one UTC day without a leap second.
pub const NS_PER_DAY: u64 = 86_400_000_000_000;

/// A valid UTC calendar date (year, month 1-12, day 1-31 as the month allows).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Date {
    year: i32,
    month: u8,
    day: u8,
}

impl Date {
    /// The date `year-month-day`, or `None` when the month or day does not exist
    /// (e.g. 2023-02-29). Years 0..=9999 are accepted.
    pub fn new(year: i32, month: u8, day: u8) -> Option<Self> {
        if !(0..=9999).contains(&year) || !(1..=12).contains(&month) || day == 0 {
            return None;
        }
        if day > days_in_month(year, month) {
            return None;
        }
        Some(Self { year, month, day })
    }

    /// Year (four digits).
    pub fn year(self) -> i32 {
        self.year
    }

    /// Month, 1 to 12.
    pub fn month(self) -> u8 {
        self.month
    }

    /// Day of month, 1 to 31.
    pub fn day(self) -> u8 {
        self.day
    }

    /// Days since 1970-01-01 (negative before it).
    pub fn days_since_unix_epoch(self) -> i64 {
        // Howard Hinnant's days_from_civil, with March-based years.
        let y = i64::from(self.year) - i64::from(self.month <= 2);
        let era = y.div_euclid(400);
        let yoe = y - era * 400;
        let m = i64::from(self.month);
        let mp = if m > 2 { m - 3 } else { m + 9 };
        let doy = (153 * mp + 2) / 5 + i64::from(self.day) - 1;
        let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
        era * 146_097 + doe - 719_468
    }

    /// The date `days` days after 1970-01-01, or `None` outside years 0..=9999.
    pub fn from_days_since_unix_epoch(days: i64) -> Option<Self> {
        let z = days.checked_add(719_468)?;
        let era = z.div_euclid(146_097);
        let doe = z - era * 146_097;
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = doy - (153 * mp + 2) / 5 + 1;
        let month = if mp < 10 { mp + 3 } else { mp - 9 };
        let year = yoe + era * 400 + i64::from(month <= 2);
        Self::new(
            i32::try_from(year).ok()?,
            u8::try_from(month).ok()?,
            u8::try_from(day).ok()?,
        )
    }

    /// The following day.
    pub fn next_day(self) -> Option<Self> {
        Self::from_days_since_unix_epoch(self.days_since_unix_epoch() + 1)
    }
}

fn is_leap_year(year: i32) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

fn days_in_month(year: i32, month: u8) -> u8 {
    match month {
        2 if is_leap_year(year) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

impl fmt::Debug for Date {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:04}-{:02}-{:02}", self.year, self.month, self.day)
    }
}

impl fmt::Display for Date {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epoch_and_known_days() {
        assert_eq!(Date::new(1970, 1, 1).unwrap().days_since_unix_epoch(), 0);
        // 1980-01-06 is the GPS epoch, 315964800 s after the Unix epoch.
        assert_eq!(
            Date::new(1980, 1, 6).unwrap().days_since_unix_epoch() * SECONDS_PER_DAY,
            315_964_800
        );
        assert_eq!(
            Date::new(2000, 3, 1).unwrap().days_since_unix_epoch(),
            11_017
        );
    }

    #[test]
    fn round_trip_over_four_centuries() {
        let start = Date::new(1900, 1, 1).unwrap().days_since_unix_epoch();
        let mut previous: Option<Date> = None;
        for days in start..start + 146_097 {
            let d = Date::from_days_since_unix_epoch(days).unwrap();
            assert_eq!(d.days_since_unix_epoch(), days);
            if let Some(p) = previous {
                assert_eq!(p.next_day(), Some(d));
                assert!(p < d);
            }
            previous = Some(d);
        }
    }

    #[test]
    fn invalid_dates_rejected() {
        assert!(Date::new(2023, 2, 29).is_none());
        assert!(Date::new(2024, 2, 29).is_some());
        assert!(Date::new(1900, 2, 29).is_none());
        assert!(Date::new(2000, 2, 29).is_some());
        assert!(Date::new(2024, 4, 31).is_none());
        assert!(Date::new(2024, 13, 1).is_none());
        assert!(Date::new(2024, 0, 1).is_none());
        assert!(Date::new(2024, 1, 0).is_none());
    }
}
