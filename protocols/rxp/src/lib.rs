//! Sans-IO reader and writer for the RIEGL RXP measurement stream (VZ-400 and its V-Line
//! siblings).
//!
//! Layers, each usable alone:
//! - [`RxpFramer`]: bytes to [`RawPacket`]s (32-bit little-endian words, preamble, markers
//!   `0xFFFFFFxx`, escapes, short ids from the `header` table, resynchronisation, stats).
//! - [`Packet::decode`]: a payload to a typed packet ([`BitReader`] LSB-first bit fields).
//! - [`MeasurementAssembler`]: packets to [`Measurement`] events (packed delta rules, echoes
//!   dealt to shots, units applied).
//! - [`RxpReader`]: all three behind one `decode(&mut BytesMut)`.
//! - [`RxpWriter`]: the encoder (for simulators and tests).
//!
//! Facts and their certainty: `shared/reference/riegl-vz400-rxp.md` (§2, §3, §10, appendix).
#![forbid(unsafe_code)]

pub mod assembler;
pub mod bits;
pub mod error;
pub mod framer;
pub mod id;
pub mod measurement;
pub mod packet;
pub mod reader;
pub mod writer;

pub use assembler::{AssemblerStats, MeasurementAssembler};
pub use bits::{BitReader, BitWriter};
pub use error::{DecodeError, FrameError, RxpError};
pub use framer::{FramerStats, RawPacket, RxpFramer, DEFAULT_MAX_PAYLOAD_LEN, PREAMBLE};
pub use id::PacketId;
pub use measurement::{Echo, EchoType, Measurement, Unwrap32};
pub use packet::{Body, Packet, ScanDirection};
pub use reader::RxpReader;
pub use writer::RxpWriter;
