//! Packet ids: `(main, sub)` pairs from RIEGL's `ridataspec.hpp`.

use std::fmt;

/// A packet id: `main` selects the packet family, `sub` its version. A higher `sub` only appends
/// fields to the layout of a lower one.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PacketId {
    /// Major id.
    pub main: u16,
    /// Minor id (version).
    pub sub: u16,
}

impl PacketId {
    /// An id from its two parts.
    pub const fn new(main: u16, sub: u16) -> Self {
        Self { main, sub }
    }

    /// The id as the 32-bit word of a long-id marker (main in the high half, sub in the low).
    pub const fn to_word(self) -> u32 {
        ((self.main as u32) << 16) | self.sub as u32
    }

    /// The id from the 32-bit word of a long-id marker or an id table entry.
    pub const fn from_word(word: u32) -> Self {
        Self {
            main: (word >> 16) as u16,
            sub: word as u16,
        }
    }

    /// `header` 1/0.
    pub const HEADER: Self = Self::new(1, 0);
    /// `units` 2/0 (`units_1`..`units_4` are subs 1..4).
    pub const UNITS: Self = Self::new(2, 0);
    /// `beam_geometry` 3/0.
    pub const BEAM_GEOMETRY: Self = Self::new(3, 0);
    /// `scan_rect_fov` 5/0 (`scan_rect_fov_1` is sub 1).
    pub const SCAN_RECT_FOV: Self = Self::new(5, 0);
    /// `laser_shot` 10/0.
    pub const LASER_SHOT: Self = Self::new(10, 0);
    /// `laser_shot_1angle` 10/1.
    pub const LASER_SHOT_1ANGLE: Self = Self::new(10, 1);
    /// `laser_shot_2angles` 10/2.
    pub const LASER_SHOT_2ANGLES: Self = Self::new(10, 2);
    /// `laser_echo` 11/0.
    pub const LASER_ECHO: Self = Self::new(11, 0);
    /// `laser_echo_qual` 11/1.
    pub const LASER_ECHO_QUAL: Self = Self::new(11, 1);
    /// `pps_sync` 12/0.
    pub const PPS_SYNC: Self = Self::new(12, 0);
    /// `pps_sync_ext` 12/1.
    pub const PPS_SYNC_EXT: Self = Self::new(12, 1);
    /// `counter_sync` 13/0.
    pub const COUNTER_SYNC: Self = Self::new(13, 0);
    /// `frame_start` 14/0.
    pub const FRAME_START: Self = Self::new(14, 0);
    /// `frame_stop` 15/0.
    pub const FRAME_STOP: Self = Self::new(15, 0);
    /// `line_start` 16/0.
    pub const LINE_START: Self = Self::new(16, 0);
    /// `line_stop` 17/0.
    pub const LINE_STOP: Self = Self::new(17, 0);
    /// `laser_shot_2angles_rad` 20/0.
    pub const LASER_SHOT_2ANGLES_RAD: Self = Self::new(20, 0);
    /// `frame_start_up` 22/0.
    pub const FRAME_START_UP: Self = Self::new(22, 0);
    /// `frame_start_dn` 23/0.
    pub const FRAME_START_DN: Self = Self::new(23, 0);
    /// `line_start_up` 24/0.
    pub const LINE_START_UP: Self = Self::new(24, 0);
    /// `line_start_dn` 25/0.
    pub const LINE_START_DN: Self = Self::new(25, 0);
    /// `inclination` 26/0.
    pub const INCLINATION: Self = Self::new(26, 0);
    /// `device_mounting` 30/0.
    pub const DEVICE_MOUNTING: Self = Self::new(30, 0);
    /// `meas_start` 31/0.
    pub const MEAS_START: Self = Self::new(31, 0);
    /// `meas_stop` 32/0.
    pub const MEAS_STOP: Self = Self::new(32, 0);
    /// `range_finder_program` 38/0 (`_1` is sub 1).
    pub const RANGE_FINDER_PROGRAM: Self = Self::new(38, 0);
    /// `hk_time` 40/0.
    pub const HK_TIME: Self = Self::new(40, 0);
    /// `unsolicited_message` 41/0.
    pub const UNSOLICITED_MESSAGE: Self = Self::new(41, 0);
    /// `echo` 42/0.
    pub const ECHO: Self = Self::new(42, 0);
    /// `header_ext` 43/0.
    pub const HEADER_EXT: Self = Self::new(43, 0);
    /// `packed_key_laser_shot_2angles` 45/0.
    pub const PACKED_KEY_SHOT: Self = Self::new(45, 0);
    /// `packed_frame_laser_shot_2angles` 46/0.
    pub const PACKED_FRAME_SHOT: Self = Self::new(46, 0);
    /// `packed_key_echo` 47/0.
    pub const PACKED_KEY_ECHO: Self = Self::new(47, 0);
    /// `packed_frame_echo` 48/0.
    pub const PACKED_FRAME_ECHO: Self = Self::new(48, 0);
    /// `crc32_check` 50/0 (hard-wired marker `0xFFFFFFFD`).
    pub const CRC32_CHECK: Self = Self::new(50, 0);
    /// `extents` 57/0.
    pub const EXTENTS: Self = Self::new(57, 0);
    /// `packed_key_laser_shot_2angles_hr` 63/0.
    pub const PACKED_KEY_SHOT_HR: Self = Self::new(63, 0);
    /// `packed_frame_laser_shot_2angles_hr` 64/0.
    pub const PACKED_FRAME_SHOT_HR: Self = Self::new(64, 0);
    /// `packed_key_echo_hr` 65/0.
    pub const PACKED_KEY_ECHO_HR: Self = Self::new(65, 0);
    /// `packed_frame_echo_hr` 66/0.
    pub const PACKED_FRAME_ECHO_HR: Self = Self::new(66, 0);
    /// `laser_shot_2angles_hr` 67/0.
    pub const LASER_SHOT_2ANGLES_HR: Self = Self::new(67, 0);
    /// `pps_sync_hr` 70/0.
    pub const PPS_SYNC_HR: Self = Self::new(70, 0);
    /// `pps_sync_hr_ext` 70/1.
    pub const PPS_SYNC_HR_EXT: Self = Self::new(70, 1);
    /// `hk_gps_ts_status` 10005/2 (`hk_gps` 10005/0, `hk_gps_ts` 10005/1 are older subs).
    pub const HK_GPS_TS_STATUS: Self = Self::new(10005, 2);
    /// `hk_incl` 10006/0.
    pub const HK_INCL: Self = Self::new(10006, 0);
    /// `void_data` 65535/65535 (hard-wired marker `0xFFFFFFFE`).
    pub const VOID_DATA: Self = Self::new(65535, 65535);

    /// RIEGL's name of this exact id, if it is one this crate decodes.
    pub fn name(self) -> Option<&'static str> {
        Self::known(self).map(|k| k.1)
    }

    /// The exact payload length in 32-bit words of a fixed-layout packet this crate knows
    /// (`None` for variable-length or unknown packets). The framer uses it to end such a packet
    /// without waiting for the next marker, and to resynchronise when bytes follow it.
    pub fn fixed_payload_words(self) -> Option<usize> {
        Self::known(self).and_then(|k| k.2)
    }

    /// The largest payload in 32-bit words a variable-length packet of this id can have, where
    /// the reference bounds it: `header` (12 words + at most 254 table entries) and the packed
    /// echo frames (at most 256 elements of 2 words). The framer rejects longer ones like any
    /// payload over its cap, which bounds what a misaligned stream can swallow.
    pub fn max_payload_words(self) -> Option<usize> {
        match self {
            Self::HEADER => Some(12 + 254),
            Self::PACKED_FRAME_ECHO | Self::PACKED_FRAME_ECHO_HR => Some(2 * 256),
            _ => self.fixed_payload_words(),
        }
    }

    fn known(self) -> Option<&'static (PacketId, &'static str, Option<usize>)> {
        KNOWN
            .binary_search_by_key(&self, |k| k.0)
            .ok()
            .and_then(|i| KNOWN.get(i))
    }
}

/// (id, name, fixed payload words) of every packet this crate decodes, sorted by id.
const KNOWN: &[(PacketId, &str, Option<usize>)] = &[
    (PacketId::HEADER, "header", None),
    (PacketId::new(2, 0), "units", Some(4)),
    (PacketId::new(2, 1), "units_1", Some(5)),
    (PacketId::new(2, 2), "units_2", Some(6)),
    (PacketId::new(2, 3), "units_3", Some(7)),
    (PacketId::new(2, 4), "units_4", Some(20)),
    (PacketId::BEAM_GEOMETRY, "beam_geometry", Some(3)),
    (PacketId::new(5, 0), "scan_rect_fov", Some(6)),
    (PacketId::new(5, 1), "scan_rect_fov_1", Some(7)),
    (PacketId::LASER_SHOT, "laser_shot", Some(1)),
    (PacketId::LASER_SHOT_1ANGLE, "laser_shot_1angle", Some(2)),
    (PacketId::LASER_SHOT_2ANGLES, "laser_shot_2angles", Some(3)),
    (PacketId::LASER_ECHO, "laser_echo", Some(2)),
    (PacketId::LASER_ECHO_QUAL, "laser_echo_qual", Some(2)),
    (PacketId::PPS_SYNC, "pps_sync", Some(2)),
    (PacketId::PPS_SYNC_EXT, "pps_sync_ext", Some(4)),
    (PacketId::COUNTER_SYNC, "counter_sync", Some(2)),
    (PacketId::FRAME_START, "frame_start", Some(0)),
    (PacketId::FRAME_STOP, "frame_stop", Some(0)),
    (PacketId::LINE_START, "line_start", Some(0)),
    (PacketId::LINE_STOP, "line_stop", Some(0)),
    (
        PacketId::LASER_SHOT_2ANGLES_RAD,
        "laser_shot_2angles_rad",
        Some(4),
    ),
    (PacketId::FRAME_START_UP, "frame_start_up", Some(0)),
    (PacketId::FRAME_START_DN, "frame_start_dn", Some(0)),
    (PacketId::LINE_START_UP, "line_start_up", Some(0)),
    (PacketId::LINE_START_DN, "line_start_dn", Some(0)),
    (PacketId::INCLINATION, "inclination", Some(3)),
    (PacketId::DEVICE_MOUNTING, "device_mounting", Some(5)),
    (PacketId::MEAS_START, "meas_start", Some(0)),
    (PacketId::MEAS_STOP, "meas_stop", Some(0)),
    (PacketId::new(38, 0), "range_finder_program", Some(1)),
    (PacketId::new(38, 1), "range_finder_program_1", Some(17)),
    (PacketId::HK_TIME, "hk_time", Some(3)),
    (
        PacketId::UNSOLICITED_MESSAGE,
        "unsolicited_message",
        Some(55),
    ),
    (PacketId::ECHO, "echo", Some(3)),
    (PacketId::HEADER_EXT, "header_ext", None),
    (
        PacketId::PACKED_KEY_SHOT,
        "packed_key_laser_shot_2angles",
        Some(3),
    ),
    (
        PacketId::PACKED_FRAME_SHOT,
        "packed_frame_laser_shot_2angles",
        None,
    ),
    (PacketId::PACKED_KEY_ECHO, "packed_key_echo", Some(3)),
    (PacketId::PACKED_FRAME_ECHO, "packed_frame_echo", None),
    (PacketId::CRC32_CHECK, "crc32_check", Some(2)),
    (PacketId::EXTENTS, "extents", Some(9)),
    (
        PacketId::PACKED_KEY_SHOT_HR,
        "packed_key_laser_shot_2angles_hr",
        Some(4),
    ),
    (
        PacketId::PACKED_FRAME_SHOT_HR,
        "packed_frame_laser_shot_2angles_hr",
        None,
    ),
    (PacketId::PACKED_KEY_ECHO_HR, "packed_key_echo_hr", Some(3)),
    (PacketId::PACKED_FRAME_ECHO_HR, "packed_frame_echo_hr", None),
    (
        PacketId::LASER_SHOT_2ANGLES_HR,
        "laser_shot_2angles_hr",
        Some(4),
    ),
    (PacketId::PPS_SYNC_HR, "pps_sync_hr", Some(4)),
    (PacketId::PPS_SYNC_HR_EXT, "pps_sync_hr_ext", Some(6)),
    (PacketId::HK_GPS_TS_STATUS, "hk_gps_ts_status", Some(14)),
    (PacketId::HK_INCL, "hk_incl", Some(2)),
    (PacketId::VOID_DATA, "void_data", Some(0)),
];

impl fmt::Debug for PacketId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PacketId({}/{})", self.main, self.sub)
    }
}

impl fmt::Display for PacketId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(name) => write!(f, "{}/{} ({name})", self.main, self.sub),
            None => write!(f, "{}/{}", self.main, self.sub),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_table_is_sorted_for_binary_search() {
        assert!(KNOWN.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(PacketId::VOID_DATA.fixed_payload_words(), Some(0));
        assert_eq!(PacketId::HEADER.fixed_payload_words(), None);
        assert_eq!(PacketId::HK_GPS_TS_STATUS.fixed_payload_words(), Some(14));
    }

    #[test]
    fn word_round_trip_and_names() {
        let id = PacketId::from_word(0x0001_0000);
        assert_eq!(id, PacketId::HEADER);
        assert_eq!(PacketId::PPS_SYNC_EXT.to_word(), 0x000C_0001);
        assert_eq!(
            PacketId::PACKED_FRAME_ECHO_HR.to_string(),
            "66/0 (packed_frame_echo_hr)"
        );
        assert_eq!(PacketId::new(9999, 3).to_string(), "9999/3");
    }
}
