//! Replies: the generic reply (result, remarks, status prompt) and its typed meaning for each
//! request.

use crate::error::ReplyError;
use crate::request::{parse_bool, parse_f64, parse_u32, Property, Request, Setting};
use crate::wire::{self, format_number, quote, ReplyLine};

/// One whole reply as it travels: optional result, remarks, and the status prompt that ends it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The result value text (e.g. `1`, `"VZ-400 S9999"`, `12.5`), if any.
    pub result: Option<String>,
    /// Remark ("comment") lines from the instrument, in order.
    pub remarks: Vec<String>,
    /// Text of the status prompt `<...>` (see [`wire::ERROR_PREFIX`] for failures).
    pub prompt: String,
}

/// The prompt text the simulator sends after a successful command (an assumption, like all of
/// [`wire`]).
pub const OK_PROMPT: &str = "OK";

impl Reply {
    /// A successful reply with an optional result and the [`OK_PROMPT`].
    pub fn ok(result: Option<String>) -> Self {
        Self {
            result,
            remarks: Vec::new(),
            prompt: OK_PROMPT.to_string(),
        }
    }

    /// A failed reply: prompt `ERR <message>`.
    pub fn error(message: &str) -> Self {
        Self {
            result: None,
            remarks: Vec::new(),
            prompt: format!("{} {message}", wire::ERROR_PREFIX),
        }
    }

    /// True when the prompt reports a failure.
    pub fn is_error(&self) -> bool {
        wire::prompt_is_error(&self.prompt)
    }

    /// The reply as classified lines, in wire order.
    pub fn lines(&self) -> Vec<ReplyLine> {
        let mut lines = Vec::with_capacity(self.remarks.len() + 2);
        lines.extend(self.result.clone().map(ReplyLine::Result));
        lines.extend(self.remarks.iter().cloned().map(ReplyLine::Remark));
        lines.push(ReplyLine::Prompt(self.prompt.clone()));
        lines
    }
}

/// What a reply means for the request it answers.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// The command was executed; no result of interest.
    Done,
    /// `INST_IDENT`: the identification string (unquoted).
    Ident(String),
    /// `MEAS_BUSY`: true while a measurement runs.
    Busy(bool),
    /// `MEAS_PROG`: the current program.
    Program(u32),
    /// `SCN_PROGRESS` or `STOR_MEM`: a percentage.
    Percent(f64),
    /// `INCL_ACQUIRE`: inclination, degrees.
    Inclination {
        /// Roll (about the SOCS x axis), degrees.
        roll_deg: f64,
        /// Pitch (about the SOCS y axis), degrees.
        pitch_deg: f64,
    },
    /// The value of a writable property that was read.
    Setting(Setting),
    /// The result of a request this crate does not know, verbatim.
    Raw(Option<String>),
}

impl Answer {
    /// The result text the scanner (simulator) sends for this answer.
    pub fn result_text(&self) -> Option<String> {
        match self {
            Self::Done => None,
            Self::Ident(s) => Some(quote(s)),
            Self::Busy(b) => Some(if *b { "1" } else { "0" }.to_string()),
            Self::Program(n) => Some(n.to_string()),
            Self::Percent(p) => Some(format_number(*p)),
            Self::Inclination {
                roll_deg,
                pitch_deg,
            } => Some(format!(
                "{},{}",
                format_number(*roll_deg),
                format_number(*pitch_deg)
            )),
            Self::Setting(s) => Some(s.value_text()),
            Self::Raw(r) => r.clone(),
        }
    }

    /// A successful [`Reply`] carrying this answer.
    pub fn to_reply(&self) -> Reply {
        Reply::ok(self.result_text())
    }
}

impl Request {
    /// Interprets `reply` as the answer to this request (client side).
    pub fn answer(&self, reply: &Reply) -> Result<Answer, ReplyError> {
        if reply.is_error() {
            return Err(ReplyError::Failed {
                prompt: reply.prompt.clone(),
            });
        }
        let name = static_name(self);
        let result = || {
            reply
                .result
                .as_deref()
                .ok_or(ReplyError::MissingResult { request: name })
        };
        let bad = |text: &str, expected: &'static str| ReplyError::BadResult {
            request: name,
            text: text.to_string(),
            expected,
        };
        Ok(match self {
            Self::MeasBusy { .. } => {
                let t = result()?;
                Answer::Busy(parse_bool(name, 0, t).map_err(|_| bad(t, "0 or 1"))?)
            }
            Self::InclAcquire { .. } => {
                let t = result()?;
                let parts = wire::split_list(t).map_err(|_| bad(t, "roll,pitch"))?;
                let [roll, pitch] = parts.as_slice() else {
                    return Err(bad(t, "roll,pitch"));
                };
                Answer::Inclination {
                    roll_deg: parse_f64(name, 0, roll).map_err(|_| bad(t, "roll,pitch"))?,
                    pitch_deg: parse_f64(name, 1, pitch).map_err(|_| bad(t, "roll,pitch"))?,
                }
            }
            Self::Get(p) => {
                let t = result()?;
                match p {
                    Property::InstIdent => Answer::Ident(
                        wire::unquote(t).ok_or_else(|| bad(t, "a double-quoted string"))?,
                    ),
                    Property::MeasProg => Answer::Program(
                        parse_u32(name, 0, t).map_err(|_| bad(t, "an unsigned integer"))?,
                    ),
                    Property::ScnProgress | Property::StorMem => {
                        Answer::Percent(parse_f64(name, 0, t).map_err(|_| bad(t, "a number"))?)
                    }
                    writable => match Setting::parse(*writable, t) {
                        Some(Ok(s)) => Answer::Setting(s),
                        _ => return Err(bad(t, "a value of the property's type")),
                    },
                }
            }
            Self::Other(_) => Answer::Raw(reply.result.clone()),
            _ => Answer::Done,
        })
    }
}

fn static_name(req: &Request) -> &'static str {
    match req {
        Request::MeasBusy { .. } => "MEAS_BUSY",
        Request::InclAcquire { .. } => "INCL_ACQUIRE",
        Request::Get(p) => p.name(),
        Request::Set(s) => s.property().name(),
        Request::Other(_) => "(other)",
        Request::MeasAbort => "MEAS_ABORT",
        Request::MeasSetProg { .. } => "MEAS_SET_PROG",
        Request::ScnSetRectFov(_) => "SCN_SET_RECT_FOV",
        Request::ScnSetRectFovSeq { .. } => "SCN_SET_RECT_FOV_SEQ",
        Request::ScnSetLineScan { .. } => "SCN_SET_LINE_SCAN",
        Request::ScnSetScan { .. } => "SCN_SET_SCAN",
        Request::ScnAlignPhi { .. } => "SCN_ALIGN_PHI",
        Request::MeasStart => "MEAS_START",
        Request::MeasStop => "MEAS_STOP",
        Request::Shutdown => "SHUTDOWN",
    }
}
