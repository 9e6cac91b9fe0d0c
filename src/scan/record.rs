//! One echo as the rest of the project uses it: time-tagged, in physical units, with its SOCS
//! position.

use onesite_core::GpsTime;
use onesite_rxp::EchoType;

use crate::scan::geometry::Vec3;
use crate::timetag::{LockState, Ticks};

/// One echo (target) of one laser shot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EchoRecord {
    /// Unwrapped internal counter of the shot (fine ticks, `time_unit / 65536`).
    pub ticks: Ticks,
    /// Internal time of the shot, s since the counter epoch.
    pub internal_s: f64,
    /// GPS time of the shot (integer ns), when the clock model gives one.
    pub gps: Option<GpsTime>,
    /// Lock state of `gps`.
    pub lock: LockState,
    /// Echo range along the beam from its (virtual) origin, m.
    pub range_m: f64,
    /// Amplitude over the detection limit, dB.
    pub amplitude_db: f32,
    /// The stream's raw reflectance field, dB (not RiVLib's calibrated reflectance).
    pub reflectance_db: f32,
    /// Pulse-shape deviation (larger = more distorted; -1 occurs).
    pub deviation: i16,
    /// Single / first / interior / last.
    pub echo_type: EchoType,
    /// 1-based position among the shot's returns.
    pub return_number: u8,
    /// Number of returns of the shot.
    pub num_returns: u8,
    /// Line (mirror) encoder angle, rad.
    pub line_angle_rad: f64,
    /// Frame (head, azimuth) encoder angle, rad.
    pub frame_angle_rad: f64,
    /// Position in SOCS (frame `l`), m, from the stream's beam model (an approximation, see
    /// [`crate::scan::geometry`]).
    pub xyz_socs_m: Vec3,
    /// Index of the shot in the stream (0-based).
    pub shot_index: u64,
}

/// RiVLib's name of an echo type (`single`, `first`, `interior`, `last`).
pub fn echo_type_name(t: EchoType) -> &'static str {
    match t {
        EchoType::Single => "single",
        EchoType::First => "first",
        EchoType::Interior => "interior",
        EchoType::Last => "last",
    }
}

/// Name of a lock state (`locked`, `holdover`, `unlocked`).
pub fn lock_name(l: LockState) -> &'static str {
    match l {
        LockState::Locked => "locked",
        LockState::Holdover => "holdover",
        LockState::Unlocked => "unlocked",
    }
}
