//! Sans-IO codec for the RIEGL VZ-400 ASCII configuration/control port (TCP 20002), both ends:
//! [`ClientCodec`] (the daemon: encode [`Request`], decode [`Reply`]) and [`ServerCodec`]
//! (the scanner simulator: decode [`Request`], encode [`Reply`]).
//!
//! The commands, properties and their meaning come from RIEGL's public examples and manual
//! (`shared/reference/riegl-vz400-rxp.md` §1.4, §4.1). The byte framing is **not public**: the
//! project's assumption (CR LF lines, `NAME(args)` / `NAME` / `NAME=value`, replies ending with a
//! status prompt line `<...>`, remarks prefixed by `#`) is written down in [`wire`] and lives
//! only there, so it can be corrected against a real unit without touching callers.
//!
//! ```
//! use bytes::BytesMut;
//! use onesite_vzctl::{Answer, ClientCodec, Request, ServerCodec, Property};
//!
//! let (mut client, mut server) = (ClientCodec::new(), ServerCodec::new());
//! let mut wire_bytes = BytesMut::new();
//! client.encode_request(&Request::Get(Property::InstIdent), &mut wire_bytes);
//! assert_eq!(&wire_bytes[..], b"INST_IDENT\r\n");
//! let request = server.decode_request(&mut wire_bytes).unwrap().unwrap();
//! let mut reply_bytes = BytesMut::new();
//! server.encode_reply(&Answer::Ident("VZ-400 S9999".into()).to_reply(), &mut reply_bytes);
//! let reply = client.decode_reply(&mut reply_bytes).unwrap().unwrap();
//! assert_eq!(request.answer(&reply).unwrap(), Answer::Ident("VZ-400 S9999".into()));
//! ```
#![forbid(unsafe_code)]

pub mod codec;
pub mod error;
pub mod reply;
pub mod request;
pub mod wire;

pub use codec::{
    ClientCodec, ClientStats, Exchange, PendingFull, ServerCodec, ServerStats, MAX_PENDING,
    MAX_REPLY_LINES,
};
pub use error::{LineError, ReplyError, RequestError};
pub use reply::{Answer, Reply, OK_PROMPT};
pub use request::{
    GpsSequence, NmeaFormat, PpsEdge, Property, RectFov, Request, Setting, PROPERTIES,
};
pub use wire::{LineFramer, LineStats, RawRequest, ReplyLine, RequestForm, MAX_LINE_LEN};
