//! Scanner time-tagging: internal counter to GPS time through PPS sync (filled by the RXP issue).
