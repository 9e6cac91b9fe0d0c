//! The 26-byte time/distance block that follows the header of every group (ICD Tables 2–3):
//! Time 1, Time 2 and the distance tag, each with its type from the type bytes.

use crate::error::DecodeError;
use crate::wire::{Reader, Writer};

/// What a time tag counts, from one nibble of the time-types byte (ICD Table 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TimeBase {
    /// Code 0: POS time, seconds since power-on.
    PosTime,
    /// Code 1: GPS seconds of week (the week comes from Group 3).
    GpsSecondsOfWeek,
    /// Code 2: UTC seconds of week (GPS seconds of week minus the leap seconds).
    UtcSecondsOfWeek,
    /// Code 3: user time (set through Message 55).
    UserTime,
    /// Any other nibble value, kept as received (0–15).
    Unknown(u8),
}

impl TimeBase {
    /// Decodes a 4-bit code (only the low nibble of `code` is used).
    pub const fn from_code(code: u8) -> Self {
        match code & 0x0f {
            0 => TimeBase::PosTime,
            1 => TimeBase::GpsSecondsOfWeek,
            2 => TimeBase::UtcSecondsOfWeek,
            3 => TimeBase::UserTime,
            other => TimeBase::Unknown(other),
        }
    }

    /// The 4-bit wire code.
    pub const fn code(self) -> u8 {
        match self {
            TimeBase::PosTime => 0,
            TimeBase::GpsSecondsOfWeek => 1,
            TimeBase::UtcSecondsOfWeek => 2,
            TimeBase::UserTime => 3,
            TimeBase::Unknown(code) => code & 0x0f,
        }
    }

    /// Snake-case name, for logs and JSON (`"gps_seconds_of_week"`; `"unknown"` otherwise).
    pub const fn as_str(self) -> &'static str {
        match self {
            TimeBase::PosTime => "pos_time",
            TimeBase::GpsSecondsOfWeek => "gps_seconds_of_week",
            TimeBase::UtcSecondsOfWeek => "utc_seconds_of_week",
            TimeBase::UserTime => "user_time",
            TimeBase::Unknown(_) => "unknown",
        }
    }
}

/// A time tag: its base and its value in seconds (`None` when the POS sent NaN/Inf).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeTag {
    /// What the seconds count.
    pub base: TimeBase,
    /// Seconds (of week, since power-on or user time according to `base`); `None` = invalid.
    pub seconds: Option<f64>,
}

impl TimeTag {
    /// A POS-time tag (seconds since power-on).
    pub const fn pos(seconds: f64) -> Self {
        TimeTag {
            base: TimeBase::PosTime,
            seconds: Some(seconds),
        }
    }
    /// A GPS seconds-of-week tag.
    pub const fn gps(seconds_of_week: f64) -> Self {
        TimeTag {
            base: TimeBase::GpsSecondsOfWeek,
            seconds: Some(seconds_of_week),
        }
    }
    /// A UTC seconds-of-week tag.
    pub const fn utc(seconds_of_week: f64) -> Self {
        TimeTag {
            base: TimeBase::UtcSecondsOfWeek,
            seconds: Some(seconds_of_week),
        }
    }
    /// A user-time tag.
    pub const fn user(seconds: f64) -> Self {
        TimeTag {
            base: TimeBase::UserTime,
            seconds: Some(seconds),
        }
    }
}

/// What the distance tag measures (ICD Table 3, distance type byte).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DistanceKind {
    /// Code 0: not applicable.
    NotApplicable,
    /// Code 1: POS distance, from the blended navigation solution (default).
    Pos,
    /// Code 2: DMI distance.
    Dmi,
    /// Any other code, kept as received.
    Unknown(u8),
}

impl DistanceKind {
    /// Decodes the distance-type byte.
    pub const fn from_code(code: u8) -> Self {
        match code {
            0 => DistanceKind::NotApplicable,
            1 => DistanceKind::Pos,
            2 => DistanceKind::Dmi,
            other => DistanceKind::Unknown(other),
        }
    }
    /// The wire code.
    pub const fn code(self) -> u8 {
        match self {
            DistanceKind::NotApplicable => 0,
            DistanceKind::Pos => 1,
            DistanceKind::Dmi => 2,
            DistanceKind::Unknown(code) => code,
        }
    }
    /// Snake-case name, for logs and JSON.
    pub const fn as_str(self) -> &'static str {
        match self {
            DistanceKind::NotApplicable => "not_applicable",
            DistanceKind::Pos => "pos",
            DistanceKind::Dmi => "dmi",
            DistanceKind::Unknown(_) => "unknown",
        }
    }
}

/// The distance tag: its kind and value in metres (`None` when invalid).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceTag {
    /// What the distance measures.
    pub kind: DistanceKind,
    /// Distance travelled, m; `None` = invalid.
    pub metres: Option<f64>,
}

/// The time/distance block of a group (bytes 8..34 of the frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeDistance {
    /// Time 1 (bits 0–3 of the type byte); GPS seconds of week by default once GNSS time is
    /// known, POS time before.
    pub time1: TimeTag,
    /// Time 2 (bits 4–7 of the type byte); POS time by default.
    pub time2: TimeTag,
    /// Distance tag.
    pub distance: DistanceTag,
}

impl TimeDistance {
    /// Size of the block on the wire, bytes.
    pub const LEN: usize = 26;

    /// Time 1 in GPS seconds of week, Time 2 in POS time, POS distance: what a POS sends once
    /// it has GNSS time.
    pub const fn gps_pos(gps_seconds_of_week: f64, pos_seconds: f64, distance_m: f64) -> Self {
        TimeDistance {
            time1: TimeTag::gps(gps_seconds_of_week),
            time2: TimeTag::pos(pos_seconds),
            distance: DistanceTag {
                kind: DistanceKind::Pos,
                metres: Some(distance_m),
            },
        }
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, DecodeError> {
        let t1 = r.opt_f64("time1")?;
        let t2 = r.opt_f64("time2")?;
        let d = r.opt_f64("distance")?;
        let types = r.u8("time_types")?;
        let dtype = r.u8("distance_type")?;
        Ok(TimeDistance {
            time1: TimeTag {
                base: TimeBase::from_code(types & 0x0f),
                seconds: t1,
            },
            time2: TimeTag {
                base: TimeBase::from_code(types >> 4),
                seconds: t2,
            },
            distance: DistanceTag {
                kind: DistanceKind::from_code(dtype),
                metres: d,
            },
        })
    }

    pub(crate) fn write(&self, w: &mut Writer<'_>) {
        w.opt_f64(self.time1.seconds);
        w.opt_f64(self.time2.seconds);
        w.opt_f64(self.distance.metres);
        w.u8(self.time1.base.code() | (self.time2.base.code() << 4));
        w.u8(self.distance.kind.code());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_nibble_round_trips() {
        for code in 0..16u8 {
            assert_eq!(TimeBase::from_code(code).code(), code);
            assert_eq!(DistanceKind::from_code(code).code(), code);
        }
        assert_eq!(TimeBase::from_code(1), TimeBase::GpsSecondsOfWeek);
        assert_eq!(TimeBase::from_code(7), TimeBase::Unknown(7));
    }
}
