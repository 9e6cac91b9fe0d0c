//! A framed line to a typed [`Report`].

use std::fmt;

use serde::de::{DeserializeOwned, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};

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
    /// One member name given twice in the object. serde_json would keep the last without a
    /// word; gpsd never sends a member twice, so such a line is ambiguous and refused.
    #[error("gpsd object gives the member \"{name}\" twice")]
    DuplicateMember {
        /// The member's name.
        name: String,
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

/// A line's top-level JSON value: an object with its members (the first name given twice
/// noted), or something else.
enum TopLevel {
    Object(Map<String, Value>, Option<String>),
    NotObject,
}

impl<'de> serde::Deserialize<'de> for TopLevel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TopLevelVisitor)
    }
}

struct TopLevelVisitor;

macro_rules! not_an_object {
    ($($method:ident: $ty:ty),*) => {
        $(fn $method<E: serde::de::Error>(self, _: $ty) -> Result<TopLevel, E> {
            Ok(TopLevel::NotObject)
        })*
    };
}

impl<'de> Visitor<'de> for TopLevelVisitor {
    type Value = TopLevel;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON object")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<TopLevel, A::Error> {
        let mut map = Map::new();
        let mut twice = None;
        while let Some((name, value)) = access.next_entry::<String, Value>()? {
            if map.contains_key(&name) {
                twice.get_or_insert(name);
            } else {
                map.insert(name, value);
            }
        }
        Ok(TopLevel::Object(map, twice))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut access: A) -> Result<TopLevel, A::Error> {
        while access.next_element::<IgnoredAny>()?.is_some() {}
        Ok(TopLevel::NotObject)
    }

    fn visit_unit<E: serde::de::Error>(self) -> Result<TopLevel, E> {
        Ok(TopLevel::NotObject)
    }

    not_an_object!(visit_bool: bool, visit_i64: i64, visit_u64: u64, visit_f64: f64, visit_str: &str);
}

/// Decodes one line (a JSON object with a `class` member). Unknown classes become
/// [`Report::Other`]; unknown members are ignored; a member given twice is refused.
pub fn decode_report(line: &[u8]) -> Result<Report, ReportError> {
    let top: TopLevel = serde_json::from_slice(line).map_err(|e| ReportError::NotJson {
        message: e.to_string(),
        line: e.line(),
        column: e.column(),
    })?;
    let map = match top {
        TopLevel::Object(_, Some(name)) => return Err(ReportError::DuplicateMember { name }),
        TopLevel::Object(map, None) => map,
        TopLevel::NotObject => {
            return Err(ReportError::NotJson {
                message: "a JSON value that is not an object".into(),
                line: 1,
                column: 1,
            })
        }
    };
    let value = Value::Object(map);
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
