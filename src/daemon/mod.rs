//! The acquisition daemon: configuration, orchestration, captures and the async drivers.

pub mod backoff;
pub mod clock;
pub mod config;
pub mod disk;
pub mod drivers;
pub mod pps;
pub mod retention;
pub mod run;
pub mod session;
pub mod status;
pub mod status_names;
pub mod writer;
