//! Typed requests: the commands and properties of the control port seen in public sources
//! (`shared/reference/riegl-vz400-rxp.md` §1.4 and §4.1). Angles are degrees, as on the wire.

use crate::error::RequestError;
use crate::wire::{format_number, quote, unquote, RawRequest, RequestForm};

/// A 3D (frame) scan field of view, `SCN_SET_RECT_FOV` arguments, degrees in SOCS terms:
/// `theta` is the line (zenith) angle, `phi` the frame (azimuth) angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RectFov {
    /// Smallest zenith angle, degrees.
    pub theta_min_deg: f64,
    /// Largest zenith angle, degrees.
    pub theta_max_deg: f64,
    /// Zenith step between shots, degrees.
    pub theta_incr_deg: f64,
    /// First azimuth, degrees.
    pub phi_min_deg: f64,
    /// Last azimuth, degrees.
    pub phi_max_deg: f64,
    /// Azimuth step between lines, degrees.
    pub phi_incr_deg: f64,
}

impl RectFov {
    /// From radians (the project's inside unit).
    pub fn from_rad(theta: [f64; 3], phi: [f64; 3]) -> Self {
        Self {
            theta_min_deg: theta[0].to_degrees(),
            theta_max_deg: theta[1].to_degrees(),
            theta_incr_deg: theta[2].to_degrees(),
            phi_min_deg: phi[0].to_degrees(),
            phi_max_deg: phi[1].to_degrees(),
            phi_incr_deg: phi[2].to_degrees(),
        }
    }

    fn args(&self) -> [f64; 6] {
        [
            self.theta_min_deg,
            self.theta_max_deg,
            self.theta_incr_deg,
            self.phi_min_deg,
            self.phi_max_deg,
            self.phi_incr_deg,
        ]
    }

    fn from_args(a: &[f64]) -> Self {
        Self {
            theta_min_deg: a[0],
            theta_max_deg: a[1],
            theta_incr_deg: a[2],
            phi_min_deg: a[3],
            phi_max_deg: a[4],
            phi_incr_deg: a[5],
        }
    }
}

/// The PPS edge the scanner latches, `GPS_EXT_EDGE` (0 positive, 1 negative).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PpsEdge {
    /// Rising edge (0).
    Positive,
    /// Falling edge (1).
    Negative,
}

/// Order of PPS and NMEA message, `GPS_EXT_SEQUENCE`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GpsSequence {
    /// `"PPS_FIRST"`: the message referring to an edge arrives after it.
    PpsFirst,
    /// `"DATA_FIRST"`: the message arrives before its edge.
    DataFirst,
    /// Any other value, kept verbatim.
    Other(String),
}

/// The NMEA sentence the scanner takes the time from, `GPS_EXT_FORMAT`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NmeaFormat {
    /// `"GPGGA"`: time of day only.
    Gpgga,
    /// `"GPZDA"`: date and time (UTC).
    Gpzda,
    /// Any other value, kept verbatim.
    Other(String),
}

/// A property that can be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Property {
    /// `INST_IDENT`: instrument identification, a quoted string starting `"VZ-400` (read-only).
    InstIdent,
    /// `MEAS_PROG`: current measurement program (read-only; set with `MEAS_SET_PROG`).
    MeasProg,
    /// `SCN_PROGRESS`: scan progress in percent (read-only).
    ScnProgress,
    /// `STOR_MEM`: internal memory fill level in percent (read-only).
    StorMem,
    /// `STOR_MEDIA`: internal storage selection (0 = do not store).
    StorMedia,
    /// `GPS_MODE`: time-sync source ordinal (2 = external GPS on RS-232).
    GpsMode,
    /// `GPS_EXT_COM_BAUDRATE`: baud-rate ordinal of the NMEA port (3 = 9600).
    GpsExtComBaudrate,
    /// `GPS_EXT_EDGE`: latched PPS edge.
    GpsExtEdge,
    /// `GPS_EXT_FORMAT`: NMEA sentence used for time.
    GpsExtFormat,
    /// `GPS_EXT_SEQUENCE`: PPS / message order.
    GpsExtSequence,
    /// `HMI_SOUND`: beeper on or off.
    HmiSound,
    /// `TIMEZONE`: time zone name, e.g. `"Europe/Vienna"`.
    Timezone,
}

/// All properties, in declaration order.
pub const PROPERTIES: [Property; 12] = [
    Property::InstIdent,
    Property::MeasProg,
    Property::ScnProgress,
    Property::StorMem,
    Property::StorMedia,
    Property::GpsMode,
    Property::GpsExtComBaudrate,
    Property::GpsExtEdge,
    Property::GpsExtFormat,
    Property::GpsExtSequence,
    Property::HmiSound,
    Property::Timezone,
];

impl Property {
    /// The wire name.
    pub fn name(self) -> &'static str {
        match self {
            Self::InstIdent => "INST_IDENT",
            Self::MeasProg => "MEAS_PROG",
            Self::ScnProgress => "SCN_PROGRESS",
            Self::StorMem => "STOR_MEM",
            Self::StorMedia => "STOR_MEDIA",
            Self::GpsMode => "GPS_MODE",
            Self::GpsExtComBaudrate => "GPS_EXT_COM_BAUDRATE",
            Self::GpsExtEdge => "GPS_EXT_EDGE",
            Self::GpsExtFormat => "GPS_EXT_FORMAT",
            Self::GpsExtSequence => "GPS_EXT_SEQUENCE",
            Self::HmiSound => "HMI_SOUND",
            Self::Timezone => "TIMEZONE",
        }
    }

    /// The property of a wire name.
    pub fn from_name(name: &str) -> Option<Self> {
        PROPERTIES.into_iter().find(|p| p.name() == name)
    }

    /// True for properties a client may set.
    pub fn writable(self) -> bool {
        !matches!(
            self,
            Self::InstIdent | Self::MeasProg | Self::ScnProgress | Self::StorMem
        )
    }
}

/// A value for a writable property (`NAME=value`).
#[derive(Debug, Clone, PartialEq)]
pub enum Setting {
    /// `STOR_MEDIA`: 0 = do not store internally, 1 = store.
    StorMedia(u32),
    /// `GPS_MODE` ordinal.
    GpsMode(u32),
    /// `GPS_EXT_COM_BAUDRATE` ordinal (the ordinal table is not public).
    GpsExtComBaudrate(u32),
    /// `GPS_EXT_EDGE`.
    GpsExtEdge(PpsEdge),
    /// `GPS_EXT_FORMAT`.
    GpsExtFormat(NmeaFormat),
    /// `GPS_EXT_SEQUENCE`.
    GpsExtSequence(GpsSequence),
    /// `HMI_SOUND`.
    HmiSound(bool),
    /// `TIMEZONE`.
    Timezone(String),
}

impl Setting {
    /// The property this value belongs to.
    pub fn property(&self) -> Property {
        match self {
            Self::StorMedia(_) => Property::StorMedia,
            Self::GpsMode(_) => Property::GpsMode,
            Self::GpsExtComBaudrate(_) => Property::GpsExtComBaudrate,
            Self::GpsExtEdge(_) => Property::GpsExtEdge,
            Self::GpsExtFormat(_) => Property::GpsExtFormat,
            Self::GpsExtSequence(_) => Property::GpsExtSequence,
            Self::HmiSound(_) => Property::HmiSound,
            Self::Timezone(_) => Property::Timezone,
        }
    }

    /// The value text as written on the wire.
    pub fn value_text(&self) -> String {
        match self {
            Self::StorMedia(n) | Self::GpsMode(n) | Self::GpsExtComBaudrate(n) => n.to_string(),
            Self::GpsExtEdge(PpsEdge::Positive) => "0".into(),
            Self::GpsExtEdge(PpsEdge::Negative) => "1".into(),
            Self::GpsExtFormat(f) => quote(match f {
                NmeaFormat::Gpgga => "GPGGA",
                NmeaFormat::Gpzda => "GPZDA",
                NmeaFormat::Other(s) => s,
            }),
            Self::GpsExtSequence(s) => quote(match s {
                GpsSequence::PpsFirst => "PPS_FIRST",
                GpsSequence::DataFirst => "DATA_FIRST",
                GpsSequence::Other(s) => s,
            }),
            Self::HmiSound(b) => bool_text(*b).into(),
            Self::Timezone(s) => quote(s),
        }
    }

    /// Parses the value text of a writable property; `None` for a read-only property.
    pub fn parse(property: Property, text: &str) -> Option<Result<Self, RequestError>> {
        let name = property.name();
        let r = match property {
            Property::StorMedia => parse_u32(name, 0, text).map(Self::StorMedia),
            Property::GpsMode => parse_u32(name, 0, text).map(Self::GpsMode),
            Property::GpsExtComBaudrate => parse_u32(name, 0, text).map(Self::GpsExtComBaudrate),
            Property::GpsExtEdge => parse_bool(name, 0, text).map(|b| {
                Self::GpsExtEdge(if b {
                    PpsEdge::Negative
                } else {
                    PpsEdge::Positive
                })
            }),
            Property::GpsExtFormat => parse_str(name, 0, text).map(|s| {
                Self::GpsExtFormat(match s.as_str() {
                    "GPGGA" => NmeaFormat::Gpgga,
                    "GPZDA" => NmeaFormat::Gpzda,
                    _ => NmeaFormat::Other(s),
                })
            }),
            Property::GpsExtSequence => parse_str(name, 0, text).map(|s| {
                Self::GpsExtSequence(match s.as_str() {
                    "PPS_FIRST" => GpsSequence::PpsFirst,
                    "DATA_FIRST" => GpsSequence::DataFirst,
                    _ => GpsSequence::Other(s),
                })
            }),
            Property::HmiSound => parse_bool(name, 0, text).map(Self::HmiSound),
            Property::Timezone => parse_str(name, 0, text).map(Self::Timezone),
            Property::InstIdent
            | Property::MeasProg
            | Property::ScnProgress
            | Property::StorMem => return None,
        };
        Some(r)
    }
}

/// One request to the scanner.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// `MEAS_ABORT()`: abort a running measurement.
    MeasAbort,
    /// `MEAS_BUSY(w)`: `wait` = block until idle; the result is the busy flag.
    MeasBusy {
        /// 1 = wait until the scanner is idle, 0 = return the flag at once.
        wait: bool,
    },
    /// `MEAS_SET_PROG(n)`: select the measurement program (VZ-400: 0 long range, 1 high speed).
    MeasSetProg {
        /// Program number.
        program: u32,
    },
    /// `SCN_SET_RECT_FOV(θmin, θmax, Δθ, φmin, φmax, Δφ)`: 3D scan pattern.
    ScnSetRectFov(RectFov),
    /// `SCN_SET_RECT_FOV_SEQ(θmin, θmax, Δθ, φmin, φmax, Δφ, n)`: repeated 3D scan.
    ScnSetRectFovSeq {
        /// The pattern.
        fov: RectFov,
        /// Number of repetitions (0 = continuous).
        iterations: u32,
    },
    /// `SCN_SET_LINE_SCAN(θstart, θstop, Δθ, φ)`: 2D line scan at a fixed azimuth.
    ScnSetLineScan {
        /// First zenith angle, degrees.
        theta_start_deg: f64,
        /// Last zenith angle, degrees.
        theta_stop_deg: f64,
        /// Zenith step, degrees.
        theta_incr_deg: f64,
        /// Fixed azimuth, degrees.
        phi_deg: f64,
    },
    /// `SCN_SET_SCAN(θstart, θstop, Δθ[, φ])`: line scan, azimuth optional.
    ScnSetScan {
        /// First zenith angle, degrees.
        theta_start_deg: f64,
        /// Last zenith angle, degrees.
        theta_stop_deg: f64,
        /// Zenith step, degrees.
        theta_incr_deg: f64,
        /// Azimuth, degrees, when given.
        phi_deg: Option<f64>,
    },
    /// `SCN_ALIGN_PHI(φ, wait)`: rotate the head to an azimuth.
    ScnAlignPhi {
        /// Target azimuth, degrees.
        phi_deg: f64,
        /// Wait until reached.
        wait: bool,
    },
    /// `MEAS_START()`: start acquisition.
    MeasStart,
    /// `MEAS_STOP()`: stop acquisition.
    MeasStop,
    /// `INCL_ACQUIRE(n)`: read the inclination sensors; the result is `roll,pitch` in degrees.
    InclAcquire {
        /// The argument (public code passes 1; its meaning is not public).
        mode: u32,
    },
    /// `SHUTDOWN()`: power the scanner down.
    Shutdown,
    /// `NAME`: read a property.
    Get(Property),
    /// `NAME=value`: write a property.
    Set(Setting),
    /// Any other command, kept as split from the line.
    Other(RawRequest),
}

impl Request {
    /// The wire name of the command or property.
    pub fn name(&self) -> &str {
        match self {
            Self::MeasAbort => "MEAS_ABORT",
            Self::MeasBusy { .. } => "MEAS_BUSY",
            Self::MeasSetProg { .. } => "MEAS_SET_PROG",
            Self::ScnSetRectFov(_) => "SCN_SET_RECT_FOV",
            Self::ScnSetRectFovSeq { .. } => "SCN_SET_RECT_FOV_SEQ",
            Self::ScnSetLineScan { .. } => "SCN_SET_LINE_SCAN",
            Self::ScnSetScan { .. } => "SCN_SET_SCAN",
            Self::ScnAlignPhi { .. } => "SCN_ALIGN_PHI",
            Self::MeasStart => "MEAS_START",
            Self::MeasStop => "MEAS_STOP",
            Self::InclAcquire { .. } => "INCL_ACQUIRE",
            Self::Shutdown => "SHUTDOWN",
            Self::Get(p) => p.name(),
            Self::Set(s) => s.property().name(),
            Self::Other(raw) => &raw.name,
        }
    }

    /// The request as name + form (the line is [`crate::wire::format_request`] of it).
    pub fn to_raw(&self) -> RawRequest {
        let nums = |v: &[f64]| v.iter().map(|&x| format_number(x)).collect::<Vec<_>>();
        let form = match self {
            Self::MeasAbort | Self::MeasStart | Self::MeasStop | Self::Shutdown => {
                RequestForm::Call(Vec::new())
            }
            Self::MeasBusy { wait } => RequestForm::Call(vec![bool_text(*wait).into()]),
            Self::MeasSetProg { program } => RequestForm::Call(vec![program.to_string()]),
            Self::ScnSetRectFov(fov) => RequestForm::Call(nums(&fov.args())),
            Self::ScnSetRectFovSeq { fov, iterations } => {
                let mut a = nums(&fov.args());
                a.push(iterations.to_string());
                RequestForm::Call(a)
            }
            Self::ScnSetLineScan {
                theta_start_deg,
                theta_stop_deg,
                theta_incr_deg,
                phi_deg,
            } => RequestForm::Call(nums(&[
                *theta_start_deg,
                *theta_stop_deg,
                *theta_incr_deg,
                *phi_deg,
            ])),
            Self::ScnSetScan {
                theta_start_deg,
                theta_stop_deg,
                theta_incr_deg,
                phi_deg,
            } => {
                let mut a = nums(&[*theta_start_deg, *theta_stop_deg, *theta_incr_deg]);
                a.extend(phi_deg.map(format_number));
                RequestForm::Call(a)
            }
            Self::ScnAlignPhi { phi_deg, wait } => {
                RequestForm::Call(vec![format_number(*phi_deg), bool_text(*wait).into()])
            }
            Self::InclAcquire { mode } => RequestForm::Call(vec![mode.to_string()]),
            Self::Get(_) => RequestForm::Get,
            Self::Set(s) => RequestForm::Set(s.value_text()),
            Self::Other(raw) => return raw.clone(),
        };
        RawRequest {
            name: self.name().to_string(),
            form,
        }
    }

    /// Types a split request line. Unknown names become [`Request::Other`]; a known name with
    /// the wrong form, argument count or argument type is an error.
    pub fn from_raw(raw: RawRequest) -> Result<Self, RequestError> {
        let name = raw.name.as_str();
        if let Some(p) = Property::from_name(name) {
            return match &raw.form {
                RequestForm::Get => Ok(Self::Get(p)),
                RequestForm::Set(v) => match Setting::parse(p, v) {
                    Some(r) => r.map(Self::Set),
                    None => Err(wrong_form(name, "set")),
                },
                RequestForm::Call(_) => Err(wrong_form(name, "call")),
            };
        }
        let known = matches!(
            name,
            "MEAS_ABORT"
                | "MEAS_BUSY"
                | "MEAS_SET_PROG"
                | "SCN_SET_RECT_FOV"
                | "SCN_SET_RECT_FOV_SEQ"
                | "SCN_SET_LINE_SCAN"
                | "SCN_SET_SCAN"
                | "SCN_ALIGN_PHI"
                | "MEAS_START"
                | "MEAS_STOP"
                | "INCL_ACQUIRE"
                | "SHUTDOWN"
        );
        if !known {
            return Ok(Self::Other(raw));
        }
        let args = match &raw.form {
            RequestForm::Call(a) => a,
            RequestForm::Get => return Err(wrong_form(name, "get")),
            RequestForm::Set(_) => return Err(wrong_form(name, "set")),
        };
        let count = |expected: &'static str, ok: bool| {
            if ok {
                Ok(())
            } else {
                Err(RequestError::ArgCount {
                    name: name.to_string(),
                    expected,
                    found: args.len(),
                })
            }
        };
        let reals = |n: usize| -> Result<Vec<f64>, RequestError> {
            args[..n]
                .iter()
                .enumerate()
                .map(|(i, t)| parse_f64(name, i, t))
                .collect()
        };
        Ok(match name {
            "MEAS_ABORT" | "MEAS_START" | "MEAS_STOP" | "SHUTDOWN" => {
                count("0", args.is_empty())?;
                match name {
                    "MEAS_ABORT" => Self::MeasAbort,
                    "MEAS_START" => Self::MeasStart,
                    "MEAS_STOP" => Self::MeasStop,
                    _ => Self::Shutdown,
                }
            }
            "MEAS_BUSY" => {
                count("1", args.len() == 1)?;
                Self::MeasBusy {
                    wait: parse_bool(name, 0, &args[0])?,
                }
            }
            "MEAS_SET_PROG" => {
                count("1", args.len() == 1)?;
                Self::MeasSetProg {
                    program: parse_u32(name, 0, &args[0])?,
                }
            }
            "INCL_ACQUIRE" => {
                count("1", args.len() == 1)?;
                Self::InclAcquire {
                    mode: parse_u32(name, 0, &args[0])?,
                }
            }
            "SCN_SET_RECT_FOV" => {
                count("6", args.len() == 6)?;
                Self::ScnSetRectFov(RectFov::from_args(&reals(6)?))
            }
            "SCN_SET_RECT_FOV_SEQ" => {
                count("7", args.len() == 7)?;
                Self::ScnSetRectFovSeq {
                    fov: RectFov::from_args(&reals(6)?),
                    iterations: parse_u32(name, 6, &args[6])?,
                }
            }
            "SCN_SET_LINE_SCAN" => {
                count("4", args.len() == 4)?;
                let a = reals(4)?;
                Self::ScnSetLineScan {
                    theta_start_deg: a[0],
                    theta_stop_deg: a[1],
                    theta_incr_deg: a[2],
                    phi_deg: a[3],
                }
            }
            "SCN_SET_SCAN" => {
                count("3 or 4", args.len() == 3 || args.len() == 4)?;
                let a = reals(args.len())?;
                Self::ScnSetScan {
                    theta_start_deg: a[0],
                    theta_stop_deg: a[1],
                    theta_incr_deg: a[2],
                    phi_deg: a.get(3).copied(),
                }
            }
            _ => {
                // SCN_ALIGN_PHI, the only known name left.
                count("2", args.len() == 2)?;
                Self::ScnAlignPhi {
                    phi_deg: parse_f64(name, 0, &args[0])?,
                    wait: parse_bool(name, 1, &args[1])?,
                }
            }
        })
    }
}

fn wrong_form(name: &str, form: &'static str) -> RequestError {
    RequestError::WrongForm {
        name: name.to_string(),
        form,
    }
}

fn bool_text(b: bool) -> &'static str {
    if b {
        "1"
    } else {
        "0"
    }
}

fn bad(name: &str, index: usize, text: &str, expected: &'static str) -> RequestError {
    RequestError::BadValue {
        name: name.to_string(),
        index,
        text: text.to_string(),
        expected,
    }
}

pub(crate) fn parse_f64(name: &str, index: usize, text: &str) -> Result<f64, RequestError> {
    text.parse::<f64>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or_else(|| bad(name, index, text, "a finite number"))
}

pub(crate) fn parse_u32(name: &str, index: usize, text: &str) -> Result<u32, RequestError> {
    text.parse::<u32>()
        .map_err(|_| bad(name, index, text, "an unsigned integer"))
}

pub(crate) fn parse_bool(name: &str, index: usize, text: &str) -> Result<bool, RequestError> {
    match text {
        "1" => Ok(true),
        "0" => Ok(false),
        _ => Err(bad(name, index, text, "0 or 1")),
    }
}

pub(crate) fn parse_str(name: &str, index: usize, text: &str) -> Result<String, RequestError> {
    unquote(text).ok_or_else(|| bad(name, index, text, "a double-quoted string"))
}
