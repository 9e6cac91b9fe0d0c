//! Pure mathematics of onesite, with no IO and no clock: GPS time, WGS-84 geodesy, rotations
//! named `r_a_from_b` (see `../shared/reference/conventions.md`), total-station survey reduction
//! and the mounting-parameter solver.
#![forbid(unsafe_code)]

pub mod crs;
pub mod geodesy;
pub mod rotation;
pub mod solver;
pub mod survey;
pub mod time;

pub use time::{GpsTime, GpsTimeError};
