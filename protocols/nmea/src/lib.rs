//! Sans-IO NMEA 0183 for onesite: a line framer for the serial stream, the time sentences
//! (ZDA, GGA, RMC) parsed through the `nmea` crate, encoders for the simulator, and the
//! NMEA + PPS time model.
//!
//! - [`NmeaFramer`]: `decode(&mut BytesMut) -> Result<Option<NmeaLine>, FrameError>`;
//! - [`parse_time_sentence`]: a line to a [`TimeSentence`] (`Ok(None)` for other sentences);
//! - [`encode_zda`], [`encode_gga`], [`encode_rmc`], [`encode_sentence`];
//! - [`TimeModel`]: PPS edges + sentences (host times passed in) to UTC per edge and the
//!   host clock's offset from GNSS UTC, with [`TimeStatus`].
//!
//! Nothing here reads a clock or does I/O.
#![forbid(unsafe_code)]

mod checksum;
mod date;
mod encode;
mod framer;
mod sentence;
mod time_model;
mod time_status;

pub use checksum::checksum;
pub use date::{Date, NS_PER_DAY, SECONDS_PER_DAY};
pub use encode::{
    encode_gga, encode_rmc, encode_sentence, encode_zda, encode_zda_fields, GgaFields, RmcFields,
    ZdaFields,
};
pub use framer::{
    FrameError, FramerStats, NmeaFramer, NmeaLine, MAX_LINE_LEN, NMEA_STANDARD_MAX_LEN,
};
pub use sentence::{
    parse_time_sentence, GgaFix, LocalZone, ParseError, RmcFix, SentenceKind, Talker, TimeSentence,
};
pub use time_model::{SentenceTiming, TimeModel, TimeModelConfig};
pub use time_status::{
    EdgeFix, Inconsistency, Lock, OffsetStats, TimeModelStats, TimeStatus, UtcSecond,
};
