//! The VZ-400 scanner simulator: internal clock, scan timing and the RXP world stepper.

pub mod clock;
pub mod stepper;
pub mod timing;

pub use clock::ScannerClock;
pub use stepper::{shots_in_fov, ScannerSim, ScannerStats};
pub use timing::{LineLimit, ScanMechanics, WindowError, WindowTiming};
