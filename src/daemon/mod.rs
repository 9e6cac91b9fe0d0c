//! The acquisition daemon: configuration, orchestration, captures and the async drivers.

pub mod config;
pub mod orchestrator;
pub mod session;
