//! Sans-IO gpsd JSON protocol (gpsd_json(5), facts in `../shared/reference/gpsd.md`): what a
//! client of gpsd reads and writes on TCP port 2947, and what the simulator serves.
//!
//! - [`GpsdFramer`]: one JSON object per `\n`-terminated line, capped at [`MAX_LINE_LEN`],
//!   `Ok(None)` for "need more", resynchronising after garbage and over-long lines;
//! - [`decode_report`]: a line to a typed [`Report`] (`VERSION`, `DEVICES`, `DEVICE`, `WATCH`,
//!   `TPV`, `PPS`, `TOFF`, `ERROR`; any other class is [`Report::Other`], not an error);
//! - [`ReportDecoder`]: framer + decoder with counters;
//! - [`encode_report`] and [`encode_watch`] (the `?WATCH=` request), [`CommandFramer`] and
//!   [`parse_command`] for the server side.
//!
//! gpsd's times are UTC (Unix seconds without leap seconds); nothing here converts to GPS
//! time or reads a clock.
#![forbid(unsafe_code)]

mod command;
mod decode;
mod encode;
mod framer;
mod report;
mod stream;
mod utc;

pub use command::{
    encode_watch, parse_command, Command, CommandError, CommandFramer, MAX_COMMAND_LEN,
};
pub use decode::{decode_report, ReportError};
pub use encode::encode_report;
pub use framer::{FrameError, FramerStats, GpsdFramer, GpsdLine, MAX_LINE_LEN};
pub use report::{Device, Devices, FixMode, GpsdError, Report, TimePair, Tpv, Version, Watch};
pub use stream::{DecoderStats, ReportDecoder, StreamError};
pub use utc::{format_utc, parse_utc, UtcError};

/// gpsd's default TCP port.
pub const DEFAULT_PORT: u16 = 2947;
/// The protocol major version this crate speaks (`VERSION.proto_major`); another major is
/// incompatible.
pub const PROTO_MAJOR: u32 = 3;
