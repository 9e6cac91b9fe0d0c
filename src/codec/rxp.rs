//! tokio codec for onesite-rxp (filled by its issue).
