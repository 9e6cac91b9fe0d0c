//! What the PPS labels count, and how a label becomes GPS time.
//!
//! `pps_sync.pps` is the edge's time "since begin of week or start of day"
//! (`shared/reference/riegl-vz400-rxp.md` §3.3, §4.1): GPS seconds of week with the internal
//! receiver (both sample files), UTC seconds of day with an external receiver sending GGA.

use onesite_core::time::{leap_seconds_at_unix, GPS_EPOCH_UNIX_S, MAX_WEEK, NS_PER_S, NS_PER_WEEK};
use onesite_core::{GpsTime, GpsTimeError};

/// Nanoseconds in a day.
pub const NS_PER_DAY: i64 = 86_400 * NS_PER_S;

/// The meaning of the PPS labels, with the context the stream does not carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeLabel {
    /// Labels are GPS time of week; `week` is the full GPS week of the first pulse (from POS
    /// Group 3, NMEA ZDA or the caller). Week 0 yields times whose seconds of week are right
    /// and whose week is unknown.
    GpsWeek {
        /// Full GPS week number.
        week: u32,
    },
    /// Labels are UTC time of day (external GGA); `unix_day` is the UTC date of the first
    /// pulse as days since 1970-01-01; `leap_s` is GPS - UTC if the receiver reported it,
    /// else the table value at that date is used.
    UtcDay {
        /// Days since 1970-01-01 of the UTC date.
        unix_day: i64,
        /// GPS - UTC, s, when known from the receiver.
        leap_s: Option<i32>,
    },
}

impl TimeLabel {
    /// Period of the labels, ns.
    pub fn period_ns(&self) -> i64 {
        match self {
            Self::GpsWeek { .. } => NS_PER_WEEK,
            Self::UtcDay { .. } => NS_PER_DAY,
        }
    }

    /// The same labels counted from `offset_ns` later (a whole number of periods, as
    /// [`super::ClockModel::label_offset_ns`] gives): a decoder that starts at a pulse the live
    /// decoder had unwrapped by `offset_ns` gives the same GPS times with this label. `None`
    /// when the offset is not a whole number of periods or the week or day leaves its range.
    pub fn shifted(self, offset_ns: i64) -> Option<Self> {
        if offset_ns % self.period_ns() != 0 {
            return None;
        }
        let periods = offset_ns / self.period_ns();
        match self {
            Self::GpsWeek { week } => {
                let week = u32::try_from(i64::from(week).checked_add(periods)?).ok()?;
                (week <= MAX_WEEK).then_some(Self::GpsWeek { week })
            }
            Self::UtcDay { unix_day, leap_s } => Some(Self::UtcDay {
                unix_day: unix_day.checked_add(periods)?,
                leap_s,
            }),
        }
    }

    /// GPS time of a label value (ns since the start of the first pulse's period, may exceed
    /// one period after a rollover), checked: an error when the week is above
    /// [`MAX_WEEK`], the label beyond ±[`onesite_core::time::MAX_CARRY_NS`], or the result
    /// outside the range of [`GpsTime::try_from_week_ns`] (the week and the day come from
    /// POS Group 3, NMEA or `pps_sync_ext`: other peers' values).
    #[inline]
    pub fn to_gps(&self, label_ns: i64) -> Result<GpsTime, GpsTimeError> {
        match *self {
            Self::GpsWeek { week } => GpsTime::try_from_week_ns(week, label_ns),
            Self::UtcDay { unix_day, leap_s } => {
                // Exact in i128 for any day and label, then checked into range.
                let day_s = i128::from(unix_day) * 86_400;
                let unix_s = day_s + i128::from(label_ns.div_euclid(NS_PER_S));
                let leap = leap_s.unwrap_or_else(|| {
                    leap_seconds_at_unix(unix_s.clamp(i64::MIN.into(), i64::MAX.into()) as i64)
                });
                GpsTime::try_from_ns_wide(
                    (day_s - i128::from(GPS_EPOCH_UNIX_S) + i128::from(leap))
                        * i128::from(NS_PER_S)
                        + i128::from(label_ns),
                )
            }
        }
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (for [`TimeLabel::UtcDay`] and for
/// the week of a `pps_sync_ext` date).
pub fn unix_day_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = i64::from(year) - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The GPS week of a UTC calendar instant (as carried by `pps_sync_ext`), with GPS - UTC from
/// the receiver when it says it knows it, else from the table. `None` for a date before the
/// GPS epoch or an impossible field.
pub fn gps_week_of_utc(
    year: i32,
    month: u32,
    day: u32,
    seconds_of_day: u32,
    leap_s: Option<i32>,
) -> Option<u32> {
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) || seconds_of_day > 86_400 {
        return None;
    }
    let unix_s = unix_day_from_civil(year, month, day) * 86_400 + i64::from(seconds_of_day);
    let leap = leap_s.unwrap_or_else(|| leap_seconds_at_unix(unix_s));
    let gps_s = unix_s - GPS_EPOCH_UNIX_S + i64::from(leap);
    let week = u32::try_from(gps_s / 604_800).ok()?;
    (gps_s >= 0 && week <= MAX_WEEK).then_some(week)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifted_labels_move_by_whole_periods() {
        let w = TimeLabel::GpsWeek { week: 2000 };
        assert_eq!(w.shifted(0), Some(w));
        assert_eq!(
            w.shifted(NS_PER_WEEK),
            Some(TimeLabel::GpsWeek { week: 2001 })
        );
        assert_eq!(
            w.shifted(-2 * NS_PER_WEEK),
            Some(TimeLabel::GpsWeek { week: 1998 })
        );
        assert_eq!(w.shifted(NS_PER_S), None);
        assert_eq!(TimeLabel::GpsWeek { week: 0 }.shifted(-NS_PER_WEEK), None);
        let g = w
            .shifted(NS_PER_WEEK)
            .unwrap()
            .to_gps(5 * NS_PER_S)
            .unwrap();
        assert_eq!(g, w.to_gps(NS_PER_WEEK + 5 * NS_PER_S).unwrap());
        let d = TimeLabel::UtcDay {
            unix_day: 20_000,
            leap_s: Some(18),
        };
        assert_eq!(
            d.shifted(NS_PER_DAY),
            Some(TimeLabel::UtcDay {
                unix_day: 20_001,
                leap_s: Some(18)
            })
        );
    }

    #[test]
    fn civil_days() {
        assert_eq!(unix_day_from_civil(1970, 1, 1), 0);
        assert_eq!(unix_day_from_civil(1980, 1, 6), GPS_EPOCH_UNIX_S / 86_400);
        assert_eq!(unix_day_from_civil(2000, 3, 1), 11_017);
    }

    #[test]
    fn week_of_the_real_file_date() {
        // 2013-05-01 (sample file): GPS week 1738 (from 2013-04-28), Wednesday.
        assert_eq!(gps_week_of_utc(2013, 5, 1, 23 * 3600, Some(16)), Some(1738));
        assert_eq!(gps_week_of_utc(2013, 13, 1, 0, None), None);
    }

    #[test]
    fn utc_day_labels_become_gps_with_leap_seconds() {
        // 2017-06-30 12:00:00 UTC = GPS + 18 s.
        let day = unix_day_from_civil(2017, 6, 30);
        let label = TimeLabel::UtcDay {
            unix_day: day,
            leap_s: None,
        };
        let g = label.to_gps(12 * 3600 * NS_PER_S).unwrap();
        assert_eq!(g, GpsTime::from_unix_utc(day * 86_400 + 12 * 3600, 0));
        let reported = TimeLabel::UtcDay {
            unix_day: day,
            leap_s: Some(17),
        };
        assert_eq!(
            reported.to_gps(0).unwrap().ns() - label.to_gps(0).unwrap().ns(),
            -NS_PER_S
        );
    }

    #[test]
    fn week_labels_refuse_weeks_and_labels_out_of_range() {
        // Issue 16: week >= 15,251 overflowed `week * NS_PER_WEEK`.
        for week in [15_251, u32::from(u16::MAX), u32::MAX] {
            assert!(matches!(
                TimeLabel::GpsWeek { week }.to_gps(0),
                Err(GpsTimeError::WeekOutOfRange { .. })
            ));
        }
        for label in [i64::MAX, i64::MIN] {
            assert!(TimeLabel::GpsWeek { week: 2000 }.to_gps(label).is_err());
        }
        let t = TimeLabel::GpsWeek { week: MAX_WEEK }
            .to_gps(NS_PER_WEEK - 1)
            .unwrap();
        assert_eq!(t.week(), MAX_WEEK);
    }

    #[test]
    fn day_labels_refuse_days_and_labels_out_of_range() {
        for (unix_day, label) in [(i64::MAX, 0), (i64::MIN, 0), (0, 0), (20_000, i64::MAX)] {
            let l = TimeLabel::UtcDay {
                unix_day,
                leap_s: None,
            };
            assert!(l.to_gps(label).is_err(), "day {unix_day} label {label}");
        }
        let l = TimeLabel::UtcDay {
            unix_day: 20_000,
            leap_s: Some(i32::MIN),
        };
        assert!(l.to_gps(0).is_err());
    }

    #[test]
    fn weeks_of_dates_beyond_the_range_are_unknown() {
        assert_eq!(gps_week_of_utc(i32::MAX, 12, 31, 0, None), None);
        assert_eq!(gps_week_of_utc(i32::MIN, 1, 1, 0, None), None);
        assert_eq!(gps_week_of_utc(2013, 5, 1, 0, Some(i32::MIN)), None);
    }
}
