//! onesite: acquisition daemon for a RIEGL VZ-400 + Applanix POS LV mobile laser scanner, and
//! the one-site calibration of the scanner's mounting parameters.
//!
//! See `ARCHITECTURE.md` for the crates, the data flow and where each frame and time lives.
#![forbid(unsafe_code)]

pub mod calib;
pub mod cli;
pub mod codec;
pub mod daemon;
#[cfg(feature = "demo")]
pub mod demo;
pub mod extract;
pub mod fsio;
pub mod georef;
pub mod regular_file;
pub mod report;
pub mod scan;
pub mod sniff;
pub mod survey_io;
pub mod timetag;
