//! gpsd's ISO 8601 UTC times (`"2005-06-08T10:34:48.283Z"`) to and from Unix nanoseconds (UTC,
//! no leap seconds, as Unix time counts). Parsing goes through the `time` crate's RFC 3339
//! parser (gpsd's form is a subset of it).

use time::format_description::well_known::Rfc3339;
use time::OffsetDateTime;

/// Why a time string was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum UtcError {
    /// Not an ISO 8601 / RFC 3339 date and time.
    #[error("time {text:?} is not an ISO 8601 UTC time ({message})")]
    Syntax {
        /// The text as received.
        text: String,
        /// What the parser said.
        message: String,
    },
    /// The time is outside what i64 nanoseconds since 1970 hold (years 1678 to 2262).
    #[error("time {text:?} is outside the years 1678 to 2262")]
    OutOfRange {
        /// The text as received.
        text: String,
    },
}

/// Unix nanoseconds (UTC) of an ISO 8601 time such as gpsd's `TPV.time`.
pub fn parse_utc(text: &str) -> Result<i64, UtcError> {
    let t = OffsetDateTime::parse(text, &Rfc3339).map_err(|e| UtcError::Syntax {
        text: text.to_owned(),
        message: e.to_string(),
    })?;
    i64::try_from(t.unix_timestamp_nanos()).map_err(|_| UtcError::OutOfRange {
        text: text.to_owned(),
    })
}

/// gpsd's form of a Unix-nanosecond UTC time: `YYYY-MM-DDTHH:MM:SS.sssZ`, milliseconds
/// truncated toward the past (gpsd prints milliseconds).
pub fn format_utc(unix_ns: i64) -> String {
    let ms = unix_ns.div_euclid(1_000_000);
    let t = OffsetDateTime::from_unix_timestamp_nanos(i128::from(ms) * 1_000_000)
        .unwrap_or(OffsetDateTime::UNIX_EPOCH);
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second(),
        t.millisecond()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpsd_example_time() {
        let ns = parse_utc("2005-06-08T10:34:48.283Z").unwrap();
        assert_eq!(ns, 1_118_226_888_283_000_000);
        assert_eq!(format_utc(ns), "2005-06-08T10:34:48.283Z");
    }

    #[test]
    fn before_1970_and_garbage() {
        assert_eq!(format_utc(-1), "1969-12-31T23:59:59.999Z");
        assert!(matches!(
            parse_utc("yesterday"),
            Err(UtcError::Syntax { .. })
        ));
    }
}
