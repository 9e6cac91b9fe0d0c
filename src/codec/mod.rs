//! `tokio_util::codec` adapters that only delegate to the sans-IO protocol crates.

pub mod nmea;
pub mod poslv;
pub mod rxp;
