//! `onesite demo`: the simulators on loopback, the daemon against them exactly as against
//! hardware (same drivers, real sockets), and a summary against the simulator's truth.

pub mod extraction_truth;
pub mod faults;
pub mod pace;
pub mod setup;
pub mod soak;
pub mod summary;

pub use faults::apply_faults;
pub use pace::Speed;
pub use setup::{daemon_config, demo_session, prepare_site, DemoSite};
pub use summary::{summarise, Truth};
