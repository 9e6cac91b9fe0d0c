//! Hardware simulators for onesite: a simulated calibration site (walls, ground, retro-reflective
//! targets, clutter), a vehicle trajectory with a POS error model, a fast ray caster, and
//! deterministic "world steppers" that produce the byte streams of the POS LV, the VZ-400 and a
//! GNSS time source as functions of simulated time. Thin tokio servers pace those streams onto
//! loopback sockets; `capture` writes them to files without any socket.
//!
//! Frames follow `../shared/reference/conventions.md`; the site frame `s` is the east-north-up
//! tangent frame at the site's geodetic origin (`onesite_core::geodesy::LocalLevel`); geodesy and
//! rotations all come from `onesite-core`.
#![forbid(unsafe_code)]

pub mod capture;
pub mod gnss;
pub mod gpsd_feed;
pub mod pos_model;
pub mod pos_sim;
pub mod raycast;
pub mod rng;
pub mod scanner;
pub mod scenario;
pub mod servers;
pub mod soak;
pub mod survey_out;
pub mod trajectory;
pub mod truth;
pub mod world;

pub use scenario::Scenario;
