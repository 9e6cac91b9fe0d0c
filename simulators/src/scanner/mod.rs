//! The VZ-400 scanner simulator: internal clock and the RXP world stepper.

pub mod clock;
pub mod stepper;

pub use clock::ScannerClock;
pub use stepper::{shots_in_fov, ScannerSim, ScannerStats};
