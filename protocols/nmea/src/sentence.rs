//! The time-bearing sentences (ZDA, GGA, RMC), parsed through the `nmea` crate and reduced
//! to one typed [`TimeSentence`].
//!
//! What the `nmea` crate does not give directly is done here: the ZDA day/month/year are
//! validated together into a [`Date`] (a partly filled date is an error, an empty one is
//! `None`), the time of day becomes integer nanoseconds, and single-precision fields are
//! widened to f64 through their shortest decimal form (so `545.4` on the wire is `545.4` here,
//! not `545.400024…`).
//!
//! Known limits inherited from `nmea` 0.7: a time with 60 seconds (a leap second) is rejected
//! as malformed; RMC's two-digit year is read as 1983..=2082 (ZDA's four-digit year is
//! preferred); fractional seconds go through an f64 (exact to well below a microsecond).

use chrono::{Datelike, Timelike};
use nmea::sentences::rmc::RmcStatusOfFix;
use nmea::sentences::FixType;

use crate::date::Date;

/// Which sentence a [`TimeSentence`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SentenceKind {
    /// ZDA: UTC time and full date (four-digit year), local zone.
    Zda,
    /// GGA: fix data; time of day only, no date.
    Gga,
    /// RMC: recommended minimum data; time of day, date with a two-digit year, validity.
    Rmc,
}

impl SentenceKind {
    /// The three-letter sentence formatter, e.g. `"ZDA"`.
    pub fn formatter(self) -> &'static str {
        match self {
            Self::Zda => "ZDA",
            Self::Gga => "GGA",
            Self::Rmc => "RMC",
        }
    }

    /// Preference as a date source: ZDA (four-digit year) over RMC over GGA (no date).
    pub(crate) fn date_rank(self) -> u8 {
        match self {
            Self::Zda => 2,
            Self::Rmc => 1,
            Self::Gga => 0,
        }
    }
}

/// A two-character talker identifier (`GP` GPS, `GN` multi-constellation, `GL`, `GA`, …).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Talker([u8; 2]);

impl Talker {
    /// GPS.
    pub const GP: Self = Self(*b"GP");
    /// Combined GNSS.
    pub const GN: Self = Self(*b"GN");

    /// A talker from two uppercase ASCII letters or digits, or `None`.
    pub fn new(id: &str) -> Option<Self> {
        match id.as_bytes() {
            &[a, b] if is_talker_char(a) && is_talker_char(b) => Some(Self([a, b])),
            _ => None,
        }
    }

    /// The two characters.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.0).unwrap_or("??")
    }
}

fn is_talker_char(b: u8) -> bool {
    b.is_ascii_uppercase() || b.is_ascii_digit()
}

impl std::fmt::Debug for Talker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Talker({})", self.as_str())
    }
}

/// ZDA local zone, as transmitted (informational; UTC fields are authoritative).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LocalZone {
    /// Hours, -13..=13.
    pub hours: i8,
    /// Minutes, carrying the sign of the hours.
    pub minutes: i8,
}

/// GGA fix information.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GgaFix {
    /// Latitude, degrees, north positive (`None` when the field is empty).
    pub latitude_deg: Option<f64>,
    /// Longitude, degrees, east positive.
    pub longitude_deg: Option<f64>,
    /// Fix quality indicator: 0 invalid, 1 GPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float,
    /// 6 estimated, 7 manual, 8 simulation.
    pub quality: u8,
    /// Satellites used.
    pub satellites: Option<u32>,
    /// Horizontal dilution of precision (dimensionless).
    pub hdop: Option<f64>,
    /// Antenna altitude above mean sea level (geoid), metres.
    pub altitude_m: Option<f64>,
    /// Geoid separation (ellipsoid minus geoid), metres.
    pub geoid_separation_m: Option<f64>,
}

impl GgaFix {
    /// Whether the quality indicator is a real fix (1 to 5).
    pub fn has_fix(&self) -> bool {
        (1..=5).contains(&self.quality)
    }
}

/// RMC navigation information.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmcFix {
    /// Status `A` (autonomous) or `D` (differential): data valid. `V`: warning, not valid.
    pub valid: bool,
    /// Latitude, degrees, north positive.
    pub latitude_deg: Option<f64>,
    /// Longitude, degrees, east positive.
    pub longitude_deg: Option<f64>,
    /// Speed over ground, knots (as on the wire).
    pub speed_knots: Option<f64>,
    /// Course over ground, degrees true.
    pub course_deg: Option<f64>,
}

/// One time-bearing sentence.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSentence {
    /// Talker identifier.
    pub talker: Talker,
    /// Sentence type.
    pub kind: SentenceKind,
    /// UTC time of day, nanoseconds since 00:00:00 (`None` when the receiver left it empty).
    pub time_of_day_ns: Option<u64>,
    /// UTC date (ZDA, RMC); `None` for GGA or an empty date field.
    pub date: Option<Date>,
    /// ZDA local zone, when present.
    pub local_zone: Option<LocalZone>,
    /// GGA fix data (GGA only).
    pub gga: Option<GgaFix>,
    /// RMC data (RMC only).
    pub rmc: Option<RmcFix>,
}

impl TimeSentence {
    /// Whether the receiver claims a usable solution: RMC status valid, GGA quality 1-5;
    /// always true for ZDA (it carries no flag; receivers leave its fields empty instead).
    pub fn claims_valid_fix(&self) -> bool {
        match self.kind {
            SentenceKind::Zda => true,
            SentenceKind::Gga => self.gga.is_some_and(|g| g.has_fix()),
            SentenceKind::Rmc => self.rmc.is_some_and(|r| r.valid),
        }
    }
}

/// A field of a sentence as read, "empty" when absent.
fn field<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref()
        .map_or_else(|| "empty".to_owned(), ToString::to_string)
}

/// Why a ZDA, GGA or RMC line could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ParseError {
    /// The `nmea` crate rejected the sentence; `detail` is its message.
    #[error("malformed {} sentence: {detail}", kind.formatter())]
    Malformed {
        /// Sentence type.
        kind: SentenceKind,
        /// The `nmea` crate's description of the failure.
        detail: String,
    },
    /// Day, month and year are all present but do not form a date.
    #[error("{} date {year:04}-{month:02}-{day:02} does not exist", kind.formatter())]
    InvalidDate {
        /// Sentence type.
        kind: SentenceKind,
        /// Year as read.
        year: i32,
        /// Month as read.
        month: u8,
        /// Day as read.
        day: u8,
    },
    /// Some but not all of ZDA's day, month and year are present.
    #[error(
        "ZDA date partly empty: day {}, month {}, year {}",
        field(day),
        field(month),
        field(year)
    )]
    PartialDate {
        /// Day, if present.
        day: Option<u8>,
        /// Month, if present.
        month: Option<u8>,
        /// Year, if present.
        year: Option<u16>,
    },
}

/// The UTC time field (the first after the address in ZDA, GGA and RMC) must be empty or
/// `hhmmss` with an optional fraction. The `nmea` crate reads the seconds as a float, so
/// `1234nan` would pass its `sec >= 60` check and be taken as 12:34:00.
fn check_time_field(line: &str, kind: SentenceKind) -> Result<(), ParseError> {
    let field = line.split(',').nth(1).unwrap_or("");
    let field = field.split('*').next().unwrap_or("");
    if field.is_empty() {
        return Ok(());
    }
    let (whole, fraction) = field.split_once('.').unwrap_or((field, "0"));
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    if whole.len() == 6 && digits(whole) && digits(fraction) {
        Ok(())
    } else {
        Err(ParseError::Malformed {
            kind,
            detail: format!("time field `{field}` is not hhmmss with an optional fraction"),
        })
    }
}

/// Parses one line (start character through checksum, no terminator).
///
/// Returns `Ok(None)` for any sentence other than ZDA, GGA or RMC (including proprietary
/// and `!` sentences), `Ok(Some)` for a readable time sentence, and `Err` for a ZDA, GGA or
/// RMC the parser rejects. The checksum is checked again by the `nmea` crate.
pub fn parse_time_sentence(line: &str) -> Result<Option<TimeSentence>, ParseError> {
    let Some((talker, kind)) = classify(line) else {
        return Ok(None);
    };
    let malformed = |e: nmea::Error<'_>| ParseError::Malformed {
        kind,
        detail: e.to_string(),
    };
    check_time_field(line, kind)?;
    let parsed = nmea::parse_str(line).map_err(malformed)?;
    let sentence = match parsed {
        nmea::ParseResult::ZDA(z) => {
            let date = match (z.day, z.month, z.year) {
                (None, None, None) => None,
                (Some(day), Some(month), Some(year)) => Some(
                    Date::new(i32::from(year), month, day).ok_or(ParseError::InvalidDate {
                        kind,
                        year: i32::from(year),
                        month,
                        day,
                    })?,
                ),
                (day, month, year) => return Err(ParseError::PartialDate { day, month, year }),
            };
            let local_zone = match (z.local_zone_hours, z.local_zone_minutes) {
                (None, None) => None,
                (h, m) => Some(LocalZone {
                    hours: h.unwrap_or(0),
                    minutes: m.unwrap_or(0),
                }),
            };
            TimeSentence {
                talker,
                kind,
                time_of_day_ns: z.utc_time.map(ns_of_day),
                date,
                local_zone,
                gga: None,
                rmc: None,
            }
        }
        nmea::ParseResult::GGA(g) => TimeSentence {
            talker,
            kind,
            time_of_day_ns: g.fix_time.map(ns_of_day),
            date: None,
            local_zone: None,
            gga: Some(GgaFix {
                latitude_deg: g.latitude,
                longitude_deg: g.longitude,
                quality: g.fix_type.map_or(0, quality_digit),
                satellites: g.fix_satellites,
                hdop: g.hdop.map(widen),
                altitude_m: g.altitude.map(widen),
                geoid_separation_m: g.geoid_separation.map(widen),
            }),
            rmc: None,
        },
        nmea::ParseResult::RMC(r) => TimeSentence {
            talker,
            kind,
            time_of_day_ns: r.fix_time.map(ns_of_day),
            date: match r.fix_date {
                None => None,
                Some(d) => {
                    let (year, month, day) = (d.year(), d.month() as u8, d.day() as u8);
                    Some(Date::new(year, month, day).ok_or(ParseError::InvalidDate {
                        kind,
                        year,
                        month,
                        day,
                    })?)
                }
            },
            local_zone: None,
            gga: None,
            rmc: Some(RmcFix {
                valid: r.status_of_fix != RmcStatusOfFix::Invalid,
                latitude_deg: r.lat,
                longitude_deg: r.lon,
                speed_knots: r.speed_over_ground.map(widen),
                course_deg: r.true_course.map(widen),
            }),
        },
        other => {
            return Err(ParseError::Malformed {
                kind,
                detail: format!("parser returned {:?}", nmea::SentenceType::from(&other)),
            })
        }
    };
    Ok(Some(sentence))
}

/// Talker and kind of a `$ttZDA`, `$ttGGA` or `$ttRMC` line, else `None`.
fn classify(line: &str) -> Option<(Talker, SentenceKind)> {
    let rest = line.strip_prefix('$')?;
    let address = rest.get(..5)?;
    if rest.as_bytes().get(5) != Some(&b',') {
        return None;
    }
    let talker = Talker::new(address.get(..2)?)?;
    let kind = match address.get(2..)? {
        "ZDA" => SentenceKind::Zda,
        "GGA" => SentenceKind::Gga,
        "RMC" => SentenceKind::Rmc,
        _ => return None,
    };
    Some((talker, kind))
}

fn ns_of_day(t: chrono::NaiveTime) -> u64 {
    u64::from(t.num_seconds_from_midnight()) * 1_000_000_000 + u64::from(t.nanosecond())
}

/// f32 to f64 through the shortest decimal that round-trips the f32, so that the value is
/// the decimal number that was on the wire.
fn widen(x: f32) -> f64 {
    x.to_string().parse::<f64>().unwrap_or(f64::from(x))
}

fn quality_digit(fix: FixType) -> u8 {
    match fix {
        FixType::Invalid => 0,
        FixType::Gps => 1,
        FixType::DGps => 2,
        FixType::Pps => 3,
        FixType::Rtk => 4,
        FixType::FloatRtk => 5,
        FixType::Estimated => 6,
        FixType::Manual => 7,
        FixType::Simulation => 8,
    }
}
