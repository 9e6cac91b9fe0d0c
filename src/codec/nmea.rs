//! tokio codec for onesite-nmea (filled by its issue).
