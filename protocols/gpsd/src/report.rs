//! The typed reports: the members the daemon and the simulator use, in gpsd's order. Members
//! this crate does not know are ignored on decoding (the protocol grows by adding members).
//! Units as on the wire: degrees, metres, m/s, seconds; times UTC.

use serde::{Deserialize, Serialize};

/// One report from gpsd (one line, selected by its `"class"`).
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    /// `VERSION`: sent first on every connection.
    Version(Version),
    /// `DEVICES`: the devices gpsd knows.
    Devices(Devices),
    /// `DEVICE`: one device appeared, changed or went away.
    Device(Device),
    /// `WATCH`: the watch policy in force (the answer to `?WATCH`).
    Watch(Watch),
    /// `TPV`: time, position, velocity of one fix.
    Tpv(Tpv),
    /// `PPS`: the GNSS time and the system clock at one PPS edge.
    Pps(TimePair),
    /// `TOFF`: the same pair for the time of the serial data (tens to hundreds of ms late).
    Toff(TimePair),
    /// `ERROR`: gpsd refused a request.
    Error(GpsdError),
    /// Any other class (`SKY`, `GST`, `ATT`, ...): kept by name, counted, not an error.
    Other {
        /// The `class` member.
        class: String,
    },
}

impl Report {
    /// The `class` member of this report.
    pub fn class(&self) -> &str {
        match self {
            Self::Version(_) => "VERSION",
            Self::Devices(_) => "DEVICES",
            Self::Device(_) => "DEVICE",
            Self::Watch(_) => "WATCH",
            Self::Tpv(_) => "TPV",
            Self::Pps(_) => "PPS",
            Self::Toff(_) => "TOFF",
            Self::Error(_) => "ERROR",
            Self::Other { class } => class,
        }
    }
}

/// `VERSION`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Version {
    /// gpsd's release, e.g. `"3.22"`.
    pub release: String,
    /// Revision string.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rev: Option<String>,
    /// Protocol major version (a change is incompatible).
    pub proto_major: u32,
    /// Protocol minor version.
    pub proto_minor: u32,
}

/// `DEVICE` (also the elements of `DEVICES`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Device {
    /// Device path, e.g. `/dev/ttyS0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Driver name, e.g. `"NMEA0183"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// When the device was activated (ISO 8601 UTC, as sent), or absent when it closed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub activated: Option<String>,
    /// Bit flags: 1 GPS data seen, 2 RTCM2, 4 RTCM3, 8 AIS.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flags: Option<u32>,
    /// 0 NMEA mode, 1 binary mode.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub native: Option<u32>,
    /// Baud rate, bit/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bps: Option<u32>,
    /// Parity: `"N"`, `"O"` or `"E"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parity: Option<String>,
    /// Stop bits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopbits: Option<u32>,
    /// Cycle time, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cycle: Option<f64>,
}

/// `DEVICES`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Devices {
    /// The devices (each sent as an object of class `DEVICE`).
    #[serde(default, serialize_with = "devices_tagged")]
    pub devices: Vec<Device>,
}

/// The `?WATCH` request body and the `WATCH` report: absent members keep gpsd's setting.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Watch {
    /// Streaming on or off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enable: Option<bool>,
    /// JSON reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub json: Option<bool>,
    /// Raw NMEA pass-through.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nmea: Option<bool>,
    /// Raw data level (0, 1, 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub raw: Option<u32>,
    /// Scale binary fields.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scaled: Option<bool>,
    /// Timing information.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<bool>,
    /// Split AIS type 24.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split24: Option<bool>,
    /// `PPS` (and `TOFF`) reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pps: Option<bool>,
    /// Watch only this device.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
}

/// `TPV.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum FixMode {
    /// 0: not known yet.
    #[default]
    Unknown,
    /// 1: no fix.
    NoFix,
    /// 2: 2D fix.
    TwoD,
    /// 3: 3D fix.
    ThreeD,
}

impl TryFrom<u8> for FixMode {
    type Error = String;
    fn try_from(v: u8) -> Result<Self, String> {
        Ok(match v {
            0 => Self::Unknown,
            1 => Self::NoFix,
            2 => Self::TwoD,
            3 => Self::ThreeD,
            _ => return Err(format!("TPV mode {v} is not 0 to 3")),
        })
    }
}

impl From<FixMode> for u8 {
    fn from(m: FixMode) -> u8 {
        match m {
            FixMode::Unknown => 0,
            FixMode::NoFix => 1,
            FixMode::TwoD => 2,
            FixMode::ThreeD => 3,
        }
    }
}

/// `TPV`: one fix. Degrees, metres, m/s, seconds as on the wire.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Tpv {
    /// The device the fix came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// Fix mode (required by the protocol).
    pub mode: FixMode,
    /// Time of the fix, Unix ns UTC (wire: ISO 8601 `time`).
    #[serde(
        default,
        rename = "time",
        with = "utc_member",
        skip_serializing_if = "Option::is_none"
    )]
    pub time_unix_ns: Option<i64>,
    /// GPS - UTC, s, when the receiver knows it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leapseconds: Option<i32>,
    /// Estimated time error, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ept: Option<f64>,
    /// Latitude, degrees north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat: Option<f64>,
    /// Longitude, degrees east.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon: Option<f64>,
    /// Height above the WGS-84 ellipsoid, m.
    #[serde(default, rename = "altHAE", skip_serializing_if = "Option::is_none")]
    pub alt_hae_m: Option<f64>,
    /// Height above mean sea level, m.
    #[serde(default, rename = "altMSL", skip_serializing_if = "Option::is_none")]
    pub alt_msl_m: Option<f64>,
    /// Altitude, m (deprecated in gpsd 3.20 in favour of `altHAE`/`altMSL`; MSL).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alt: Option<f64>,
    /// Longitude error estimate, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epx: Option<f64>,
    /// Latitude error estimate, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epy: Option<f64>,
    /// Vertical error estimate, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epv: Option<f64>,
    /// Course over ground, degrees from true north.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<f64>,
    /// Speed over ground, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Climb rate, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub climb: Option<f64>,
    /// Horizontal error estimate, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eph: Option<f64>,
}

/// `PPS` and `TOFF`: the GNSS's time of an event (`real`) and the system clock at it
/// (`clock`), both as UTC seconds + nanoseconds since 1970.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TimePair {
    /// The device.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
    /// GNSS time of the edge, whole seconds (UTC, Unix).
    pub real_sec: i64,
    /// GNSS time of the edge, nanoseconds (0 to 999 999 999).
    pub real_nsec: i64,
    /// System clock at the edge, whole seconds (Unix).
    pub clock_sec: i64,
    /// System clock at the edge, nanoseconds (0 to 999 999 999).
    pub clock_nsec: i64,
    /// NTP precision, log2 seconds (e.g. -20 for about 1 us).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<i32>,
    /// The NTP shared-memory segment gpsd also feeds, e.g. `"NTP2"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shm: Option<String>,
    /// The receiver's quantisation error of the edge, ps.
    #[serde(default, rename = "qErr", skip_serializing_if = "Option::is_none")]
    pub q_err_ps: Option<i64>,
}

impl TimePair {
    /// GNSS time of the edge, Unix ns UTC; `None` if it overflows i64.
    pub fn real_unix_ns(&self) -> Option<i64> {
        self.real_sec
            .checked_mul(1_000_000_000)?
            .checked_add(self.real_nsec)
    }

    /// System clock at the edge, Unix ns; `None` if it overflows i64.
    pub fn clock_unix_ns(&self) -> Option<i64> {
        self.clock_sec
            .checked_mul(1_000_000_000)?
            .checked_add(self.clock_nsec)
    }
}

/// `ERROR`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GpsdError {
    /// gpsd's message.
    pub message: String,
}

/// Each element of `DEVICES.devices` carries `"class":"DEVICE"` first, as gpsd sends it.
fn devices_tagged<S: serde::Serializer>(devices: &[Device], s: S) -> Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Tagged<'a> {
        class: &'static str,
        #[serde(flatten)]
        body: &'a Device,
    }
    s.collect_seq(devices.iter().map(|body| Tagged {
        class: "DEVICE",
        body,
    }))
}

/// The ISO 8601 `time` member as `Option<i64>` Unix ns.
mod utc_member {
    use serde::{Deserialize, Deserializer, Serializer};

    #[allow(clippy::ref_option)]
    pub fn serialize<S: Serializer>(v: &Option<i64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(ns) => s.serialize_str(&crate::utc::format_utc(*ns)),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<i64>, D::Error> {
        let text = Option::<String>::deserialize(d)?;
        text.map(|t| crate::utc::parse_utc(&t).map_err(serde::de::Error::custom))
            .transpose()
    }
}
