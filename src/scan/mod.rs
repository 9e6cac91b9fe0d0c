//! Scanner echo records from the RXP stream: time-tagged (GPS time + lock state), in physical
//! units, with an approximate SOCS position.
//!
//! - [`ScanDecoder`]: bytes to [`ScanEvent`]s (echo records, PPS verdicts, other events);
//! - [`EchoRecord`]: one echo;
//! - [`ScanDecoder::decode_slice`] + [`ScanSink`]: the zero-copy path (echoes handed out
//!   before their SOCS position, so a threshold can skip it); [`feed`] drives it from reads;
//! - [`geometry`]: the beam models (polar, mirror from `device_geometry`);
//! - [`ranges`]: one file decoded in byte ranges on several threads, with one decoder's result;
//! - [`replay`]: the PPS packets a scan recording starts with, so that it decodes exactly as live.

pub mod counts;
pub mod decoder;
pub mod feed;
pub mod geometry;
pub mod ranges;
pub mod record;
pub mod replay;

pub use decoder::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho, DEVICE_GEOMETRY};
pub use geometry::{Beam, BeamModel, DeviceGeometry};
pub use record::{echo_type_name, lock_name, EchoRecord};
pub use replay::PpsReplay;
