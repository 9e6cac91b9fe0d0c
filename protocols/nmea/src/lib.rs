//! Sans-IO codec crate `onesite-nmea` (skeleton; filled by its issue).
#![forbid(unsafe_code)]
