//! Group and message identifiers: newtypes that keep every value, with named constants.

use std::fmt;

/// Which of the two frame families a frame belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FrameKind {
    /// A `$GRP` data group (POS output).
    Group,
    /// A `$MSG` control message (client command, POS acknowledge or configuration echo).
    Message,
}

impl FrameKind {
    /// The 4-byte start token of this kind on the wire.
    pub const fn start_token(self) -> &'static [u8; 4] {
        match self {
            FrameKind::Group => b"$GRP",
            FrameKind::Message => b"$MSG",
        }
    }

    /// `"group"` or `"message"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            FrameKind::Group => "group",
            FrameKind::Message => "message",
        }
    }
}

impl fmt::Display for FrameKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

macro_rules! wire_id {
    ($(#[$doc:meta])* $name:ident, $prefix:literal { $($(#[$cdoc:meta])* $konst:ident = $value:literal,)* }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
        pub struct $name(pub u16);

        impl $name {
            $($(#[$cdoc])* pub const $konst: $name = $name($value);)*

            /// The constant's name when this ID has one in this crate, e.g. `"NAV_SOLUTION"`.
            pub const fn name(self) -> Option<&'static str> {
                match self.0 {
                    $($value => Some(stringify!($konst)),)*
                    _ => None,
                }
            }
        }

        impl fmt::Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                match self.name() {
                    Some(name) => write!(f, "{}({:#06x} {})", stringify!($name), self.0, name),
                    None => write!(f, "{}({:#06x})", stringify!($name), self.0),
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{} {}", $prefix, self.0)
            }
        }

        impl From<u16> for $name {
            fn from(value: u16) -> Self {
                $name(value)
            }
        }

        impl From<$name> for u16 {
            fn from(value: $name) -> u16 {
                value.0
            }
        }
    };
}

wire_id!(
    /// A `$GRP` group ID (ICD §3.2.2: 0–99 core, 400–499 POS LV, 10000+ raw, 20000 diagnostics).
    GroupId, "group" {
        /// Group 1: vehicle navigation solution.
        NAV_SOLUTION = 1,
        /// Group 2: vehicle navigation performance metrics.
        NAV_PERFORMANCE = 2,
        /// Group 3: primary GNSS status.
        PRIMARY_GNSS_STATUS = 3,
        /// Group 4: time-tagged IMU data.
        IMU_DATA = 4,
        /// Group 5: event 1.
        EVENT_1 = 5,
        /// Group 6: event 2.
        EVENT_2 = 6,
        /// Group 7: PPS time recovery and status.
        PPS_TIME_RECOVERY = 7,
        /// Group 8: logging status (decoded as unknown here).
        LOGGING_STATUS = 8,
        /// Group 9: GAMS solution (decoded as unknown here).
        GAMS_SOLUTION = 9,
        /// Group 10: general status and FDIR.
        GENERAL_STATUS = 10,
        /// Group 11: secondary GNSS status (decoded as unknown here).
        SECONDARY_GNSS_STATUS = 11,
        /// Group 12: auxiliary 1 GNSS status (decoded as unknown here).
        AUX1_GNSS_STATUS = 12,
        /// Group 13: auxiliary 2 GNSS status (decoded as unknown here).
        AUX2_GNSS_STATUS = 13,
        /// Group 99: versions and statistics.
        VERSIONS = 99,
        /// Group 20000: core user diagnostics (layout not public).
        USER_DIAGNOSTICS = 20000,
    }
);

wire_id!(
    /// A `$MSG` message ID (ICD §4.2.1: 0 acknowledge, 20–49 installation, 50–79 processing
    /// control, 90–99 program control).
    MessageId, "message" {
        /// Message 0: acknowledge.
        ACKNOWLEDGE = 0,
        /// Message 20: general installation and processing parameters.
        GENERAL_INSTALL_PARAMS = 20,
        /// Message 50: navigation mode control.
        NAVIGATION_MODE = 50,
        /// Message 51: display port control (decoded as unknown here).
        DISPLAY_PORT_CONTROL = 51,
        /// Message 52: primary (real-time, TCP 5602) data port group selection.
        PRIMARY_DATA_PORT_CONTROL = 52,
        /// Message 61: secondary (logging, TCP 5603) data port group selection.
        SECONDARY_DATA_PORT_CONTROL = 61,
        /// Message 90: program control (keep-alive, terminate, reset, shutdown).
        PROGRAM_CONTROL = 90,
    }
);

wire_id!(
    /// The response code of a Message 0 acknowledge (ICD S2 Table 48).
    ResponseCode, "response code" {
        /// 0: not applicable.
        NOT_APPLICABLE = 0,
        /// 1: message accepted.
        ACCEPTED = 1,
        /// 2: accepted, message too long.
        ACCEPTED_TOO_LONG = 2,
        /// 3: accepted, message too short.
        ACCEPTED_TOO_SHORT = 3,
        /// 4: parameter error.
        PARAMETER_ERROR = 4,
        /// 5: not applicable in the current state.
        NOT_APPLICABLE_IN_STATE = 5,
        /// 6: data not available.
        DATA_NOT_AVAILABLE = 6,
        /// 7: message start error (no `$MSG`).
        START_ERROR = 7,
        /// 8: message end error (no `$#`).
        END_ERROR = 8,
        /// 9: byte count error (too large for the buffer).
        BYTE_COUNT_ERROR = 9,
        /// 10: checksum error.
        CHECKSUM_ERROR = 10,
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_is_hex_with_name() {
        assert_eq!(
            format!("{:?}", GroupId::NAV_SOLUTION),
            "GroupId(0x0001 NAV_SOLUTION)"
        );
        assert_eq!(format!("{:?}", GroupId(0x4e21)), "GroupId(0x4e21)");
        assert_eq!(
            format!("{:?}", MessageId(90)),
            "MessageId(0x005a PROGRAM_CONTROL)"
        );
        assert_eq!(GroupId::USER_DIAGNOSTICS.to_string(), "group 20000");
    }
}
