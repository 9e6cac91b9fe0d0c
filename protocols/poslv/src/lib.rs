//! Sans-IO codec crate `onesite-poslv` (skeleton; filled by its issue).
#![forbid(unsafe_code)]
