//! Hardware simulators for onesite (skeleton; filled by the simulator issue).
#![forbid(unsafe_code)]
