//! A framed line to a typed [`Report`].

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::report::{Report, TimePair};

/// Why one line is not a report.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// Not one JSON object.
    #[error("gpsd line is not a JSON object: {message} (line {line}, column {column})")]
    NotJson {
        /// serde_json's message.
        message: String,
        /// Line within the text (1 for a framed line).
        line: usize,
        /// Column of the error.
        column: usize,
    },
    /// An object without a string `class` member.
    #[error("gpsd object has no \"class\" string")]
    NoClass,
    /// A known class with a missing or ill-typed member.
    #[error("gpsd {class} report refused: {message}")]
    Member {
        /// The class.
        class: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A `PPS`/`TOFF` nanosecond member outside 0 to 999 999 999.
    #[error("gpsd {class} {member} is {value}, outside 0 to 999999999")]
    Nanoseconds {
        /// The class.
        class: &'static str,
        /// `real_nsec` or `clock_nsec`.
        member: &'static str,
        /// The value received.
        value: i64,
    },
}

fn member<T: DeserializeOwned>(class: &'static str, v: Value) -> Result<T, ReportError> {
    serde_json::from_value(v).map_err(|e| ReportError::Member {
        class,
        message: e.to_string(),
    })
}

fn time_pair(class: &'static str, v: Value) -> Result<TimePair, ReportError> {
    let p: TimePair = member(class, v)?;
    for (name, value) in [("real_nsec", p.real_nsec), ("clock_nsec", p.clock_nsec)] {
        if !(0..1_000_000_000).contains(&value) {
            return Err(ReportError::Nanoseconds {
                class,
                member: name,
                value,
            });
        }
    }
    Ok(p)
}

/// Decodes one line (a JSON object with a `class` member). Unknown classes become
/// [`Report::Other`]; unknown members are ignored.
pub fn decode_report(line: &[u8]) -> Result<Report, ReportError> {
    let value: Value = serde_json::from_slice(line).map_err(|e| ReportError::NotJson {
        message: e.to_string(),
        line: e.line(),
        column: e.column(),
    })?;
    if !value.is_object() {
        return Err(ReportError::NotJson {
            message: "a JSON value that is not an object".into(),
            line: 1,
            column: 1,
        });
    }
    let class = match value.get("class") {
        Some(Value::String(c)) => c.clone(),
        _ => return Err(ReportError::NoClass),
    };
    Ok(match class.as_str() {
        "VERSION" => Report::Version(member("VERSION", value)?),
        "DEVICES" => Report::Devices(member("DEVICES", value)?),
        "DEVICE" => Report::Device(member("DEVICE", value)?),
        "WATCH" => Report::Watch(member("WATCH", value)?),
        "TPV" => Report::Tpv(member("TPV", value)?),
        "PPS" => Report::Pps(time_pair("PPS", value)?),
        "TOFF" => Report::Toff(time_pair("TOFF", value)?),
        "ERROR" => Report::Error(member("ERROR", value)?),
        _ => Report::Other { class },
    })
}
