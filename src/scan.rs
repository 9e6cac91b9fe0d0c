//! Scanner echo records from the RXP stream (filled by the RXP issue).
