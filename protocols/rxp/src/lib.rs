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
//!
//! ```
//! use onesite_rxp::packet::{RawEcho, ShotValues, Units};
//! use onesite_rxp::{EchoType, Measurement, RxpReader, RxpWriter};
//!
//! // A simulator writes a stream...
//! let mut w = RxpWriter::new();
//! w.preamble().write(&Units {
//!     level: 1,
//!     range_unit_m: 0.00025,
//!     line_circle_count: 2_304_000,
//!     frame_circle_count: 1_382_400,
//!     time_unit_s: 1.0e-7,
//!     amplitude_unit_db: Some(0.01),
//!     ..Units::default()
//! });
//! let shot = ShotValues { systime: 1_000, num_echoes: 1, line_angle: 576_000, frame_angle: 0 };
//! w.plain_shot(false, &shot, &[RawEcho { range: 40_000, ampl: 1_500, ..RawEcho::default() }]);
//!
//! // ...and the daemon reads it back, from any split of the bytes.
//! let mut buf = w.take();
//! let mut reader = RxpReader::new();
//! let mut echoes = Vec::new();
//! while let Some(m) = reader.decode_eof(&mut buf).unwrap() {
//!     if let Measurement::Echo(e) = m {
//!         echoes.push(e);
//!     }
//! }
//! assert_eq!(echoes.len(), 1);
//! assert!((echoes[0].range_m - 10.0).abs() < 1e-5);
//! assert!((echoes[0].line_angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! assert_eq!(echoes[0].echo_type, EchoType::Single);
//! ```
#![forbid(unsafe_code)]

pub mod assembler;
pub mod bits;
pub mod error;
pub mod framer;
pub mod fused;
pub mod id;
pub mod measurement;
pub mod packet;
pub mod reader;
pub mod writer;

pub use assembler::{AssemblerStats, MeasurementAssembler};
pub use bits::{BitReader, BitWriter};
pub use error::{DecodeError, FrameError, RxpError};
pub use framer::{FramerStats, PacketRef, RawPacket, RxpFramer, DEFAULT_MAX_PAYLOAD_LEN, PREAMBLE};
pub use fused::{decode_hot, HotRun, HotSink};
pub use id::PacketId;
pub use measurement::{Echo, EchoType, Measurement, Unwrap32};
pub use packet::{Body, Packet, ScanDirection};
pub use reader::RxpReader;
pub use writer::RxpWriter;
