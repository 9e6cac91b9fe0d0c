//! tokio codec for onesite-poslv (filled by its issue).
