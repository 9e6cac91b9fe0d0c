//! Sans-IO codec crate `onesite-vzctl` (skeleton; filled by its issue).
#![forbid(unsafe_code)]
