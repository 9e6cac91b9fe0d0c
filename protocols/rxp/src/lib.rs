//! Sans-IO codec crate `onesite-rxp` (skeleton; filled by its issue).
#![forbid(unsafe_code)]
