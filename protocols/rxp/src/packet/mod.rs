//! Typed RXP packets: one struct per layout, the [`Packet`] enum and its dispatch by id.

pub(crate) mod field;
pub mod meta;
pub mod packed;
pub(crate) mod packing;
pub mod shots;
pub mod sync;

use bytes::Bytes;

use crate::bits::{BitReader, BitWriter};
use crate::error::DecodeError;
use crate::id::PacketId;

pub use meta::{
    BeamGeometry, Crc32Check, DeviceMounting, Extents, Header, HeaderExt, RangeFinderProgram,
    ScanRectFov, Units,
};
pub use packed::{
    EchoDelta, PackedEchoFrame, PackedKeyEcho, PackedKeyShot, PackedShotFrame, RawEcho, ShotDelta,
    ShotStep, ShotValues,
};
pub use shots::{
    EchoPacket, LaserEcho, LaserEchoQual, LaserShot, LaserShot1Angle, LaserShot2Angles,
    LaserShot2AnglesHr, LaserShot2AnglesRad,
};
pub use sync::{
    CounterSync, HkGpsTsStatus, HkIncl, HkTime, Inclination, PpsSource, PpsSync, PpsUtc,
    UnsolicitedMessage,
};

/// A packet payload this crate can encode.
pub trait Body {
    /// The id the packet is written with.
    fn id(&self) -> PacketId;
    /// Writes the un-escaped payload.
    fn encode(&self, w: &mut BitWriter);
}

/// Direction of a line or frame start marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum ScanDirection {
    /// `line_start` 16/0 / `frame_start` 14/0: direction not given.
    Unspecified,
    /// `line_start_up` 24/0 / `frame_start_up` 22/0: increasing angle.
    Up,
    /// `line_start_dn` 25/0 / `frame_start_dn` 23/0: decreasing angle.
    Down,
}

/// A decoded packet. Unknown ids are kept as [`Packet::Unknown`], never an error.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub enum Packet {
    /// `header` 1/0.
    Header(Header),
    /// `header_ext` 43/0.
    HeaderExt(HeaderExt),
    /// `units` 2/0..4 (newer subs decode as 4).
    Units(Units),
    /// `scan_rect_fov` 5/0, 5/1.
    ScanRectFov(ScanRectFov),
    /// `extents` 57/0.
    Extents(Extents),
    /// `beam_geometry` 3/0.
    BeamGeometry(BeamGeometry),
    /// `device_mounting` 30/0.
    DeviceMounting(DeviceMounting),
    /// `range_finder_program` 38/0, 38/1.
    RangeFinderProgram(RangeFinderProgram),
    /// `meas_start` 31/0.
    MeasStart,
    /// `meas_stop` 32/0.
    MeasStop,
    /// `line_start` 16/0, `line_start_up` 24/0, `line_start_dn` 25/0.
    LineStart(ScanDirection),
    /// `line_stop` 17/0.
    LineStop,
    /// `frame_start` 14/0, `frame_start_up` 22/0, `frame_start_dn` 23/0.
    FrameStart(ScanDirection),
    /// `frame_stop` 15/0.
    FrameStop,
    /// `void_data` 65535/65535 (filler).
    Void,
    /// `crc32_check` 50/0.
    Crc32Check(Crc32Check),
    /// `laser_shot` 10/0.
    LaserShot(LaserShot),
    /// `laser_shot_1angle` 10/1.
    LaserShot1Angle(LaserShot1Angle),
    /// `laser_shot_2angles` 10/2.
    LaserShot2Angles(LaserShot2Angles),
    /// `laser_shot_2angles_rad` 20/0.
    LaserShot2AnglesRad(LaserShot2AnglesRad),
    /// `laser_shot_2angles_hr` 67/0.
    LaserShot2AnglesHr(LaserShot2AnglesHr),
    /// `echo` 42/0.
    Echo(EchoPacket),
    /// `laser_echo` 11/0.
    LaserEcho(LaserEcho),
    /// `laser_echo_qual` 11/1.
    LaserEchoQual(LaserEchoQual),
    /// `packed_key_laser_shot_2angles` 45/0 or `_hr` 63/0.
    PackedKeyShot(PackedKeyShot),
    /// `packed_frame_laser_shot_2angles` 46/0 or `_hr` 64/0.
    PackedShotFrame(PackedShotFrame),
    /// `packed_key_echo` 47/0 or `_hr` 65/0.
    PackedKeyEcho(PackedKeyEcho),
    /// `packed_frame_echo` 48/0 or `_hr` 66/0.
    PackedEchoFrame(PackedEchoFrame),
    /// `pps_sync` 12/0, `pps_sync_ext` 12/1, `pps_sync_hr` 70/0, `pps_sync_hr_ext` 70/1.
    PpsSync(PpsSync),
    /// `hk_gps_ts_status` 10005/2 (and newer subs).
    HkGpsTsStatus(HkGpsTsStatus),
    /// `hk_incl` 10006/0.
    HkIncl(HkIncl),
    /// `inclination` 26/0 (and newer subs).
    Inclination(Inclination),
    /// `counter_sync` 13/0.
    CounterSync(CounterSync),
    /// `unsolicited_message` 41/0 (and newer subs).
    UnsolicitedMessage(Box<UnsolicitedMessage>),
    /// `hk_time` 40/0.
    HkTime(HkTime),
    /// Any other id: kept with its payload, counted by the reader (not serialised: its
    /// payload means nothing without the layout).
    #[cfg_attr(feature = "serde", serde(skip_serializing))]
    Unknown {
        /// The id.
        id: PacketId,
        /// Un-escaped payload.
        payload: Bytes,
    },
}

/// Bytes as lower-case hex, for the serialised form of packed payloads.
#[cfg(feature = "serde")]
pub(crate) fn serialize_hex<S: serde::Serializer>(bytes: &Bytes, s: S) -> Result<S::Ok, S::Error> {
    use std::fmt::Write as _;
    let mut hex = String::with_capacity(2 * bytes.len());
    for b in bytes.iter() {
        let _ = write!(hex, "{b:02x}");
    }
    s.serialize_str(&hex)
}

impl Packet {
    /// Decodes an un-escaped payload by id. Ids with a higher sub than this crate knows decode
    /// as the highest known sub of their family (fields are only ever appended).
    pub fn decode(id: PacketId, payload: &Bytes) -> Result<Self, DecodeError> {
        let r = BitReader::new(payload);
        let r = &r;
        let sub = id.sub;
        Ok(match id.main {
            1 => Self::Header(Header::decode(r)?),
            2 => Self::Units(Units::decode(sub, r)?),
            3 => Self::BeamGeometry(BeamGeometry::decode(r)?),
            5 => Self::ScanRectFov(ScanRectFov::decode(sub, r)?),
            10 => match sub {
                0 => Self::LaserShot(LaserShot::decode(r)?),
                1 => Self::LaserShot1Angle(LaserShot1Angle::decode(r)?),
                _ => Self::LaserShot2Angles(LaserShot2Angles::decode(r)?),
            },
            11 => match sub {
                0 => Self::LaserEcho(LaserEcho::decode(r)?),
                _ => Self::LaserEchoQual(LaserEchoQual::decode(r)?),
            },
            12 => {
                let source = if sub == 0 {
                    PpsSource::PpsSync
                } else {
                    PpsSource::PpsSyncExt
                };
                Self::PpsSync(PpsSync::decode(source, r)?)
            }
            13 => Self::CounterSync(CounterSync::decode(r)?),
            14 => Self::FrameStart(ScanDirection::Unspecified),
            15 => Self::FrameStop,
            16 => Self::LineStart(ScanDirection::Unspecified),
            17 => Self::LineStop,
            20 => Self::LaserShot2AnglesRad(LaserShot2AnglesRad::decode(r)?),
            22 => Self::FrameStart(ScanDirection::Up),
            23 => Self::FrameStart(ScanDirection::Down),
            24 => Self::LineStart(ScanDirection::Up),
            25 => Self::LineStart(ScanDirection::Down),
            26 => Self::Inclination(Inclination::decode(r)?),
            30 => Self::DeviceMounting(DeviceMounting::decode(r)?),
            31 => Self::MeasStart,
            32 => Self::MeasStop,
            38 => Self::RangeFinderProgram(RangeFinderProgram::decode(sub, r)?),
            40 => Self::HkTime(HkTime::decode(r)?),
            41 => Self::UnsolicitedMessage(Box::new(UnsolicitedMessage::decode(r)?)),
            42 => Self::Echo(EchoPacket::decode(r)?),
            43 => Self::HeaderExt(HeaderExt::decode(r)?),
            45 => Self::PackedKeyShot(PackedKeyShot::decode(false, r)?),
            46 | 64 => {
                let frame = PackedShotFrame {
                    hr: id.main == 64,
                    payload: payload.clone(),
                };
                frame.validate()?;
                Self::PackedShotFrame(frame)
            }
            47 => Self::PackedKeyEcho(PackedKeyEcho::decode(false, r)?),
            48 => Self::PackedEchoFrame(PackedEchoFrame {
                hr: false,
                payload: payload.clone(),
            }),
            50 => Self::Crc32Check(Crc32Check::decode(r)?),
            57 => Self::Extents(Extents::decode(r)?),
            63 => Self::PackedKeyShot(PackedKeyShot::decode(true, r)?),
            65 => Self::PackedKeyEcho(PackedKeyEcho::decode(true, r)?),
            66 => Self::PackedEchoFrame(PackedEchoFrame {
                hr: true,
                payload: payload.clone(),
            }),
            67 => Self::LaserShot2AnglesHr(LaserShot2AnglesHr::decode(r)?),
            70 => {
                let source = if sub == 0 {
                    PpsSource::PpsSyncHr
                } else {
                    PpsSource::PpsSyncHrExt
                };
                Self::PpsSync(PpsSync::decode(source, r)?)
            }
            10005 if sub >= 2 => Self::HkGpsTsStatus(HkGpsTsStatus::decode(r)?),
            10006 => Self::HkIncl(HkIncl::decode(r)?),
            65535 if sub == 65535 => Self::Void,
            _ => Self::Unknown {
                id,
                payload: payload.clone(),
            },
        })
    }

    /// The id this packet is written with.
    pub fn id(&self) -> PacketId {
        match self {
            Self::Header(p) => p.id(),
            Self::HeaderExt(p) => p.id(),
            Self::Units(p) => p.id(),
            Self::ScanRectFov(p) => p.id(),
            Self::Extents(p) => p.id(),
            Self::BeamGeometry(p) => p.id(),
            Self::DeviceMounting(p) => p.id(),
            Self::RangeFinderProgram(p) => p.id(),
            Self::MeasStart => PacketId::MEAS_START,
            Self::MeasStop => PacketId::MEAS_STOP,
            Self::LineStart(ScanDirection::Unspecified) => PacketId::LINE_START,
            Self::LineStart(ScanDirection::Up) => PacketId::LINE_START_UP,
            Self::LineStart(ScanDirection::Down) => PacketId::LINE_START_DN,
            Self::LineStop => PacketId::LINE_STOP,
            Self::FrameStart(ScanDirection::Unspecified) => PacketId::FRAME_START,
            Self::FrameStart(ScanDirection::Up) => PacketId::FRAME_START_UP,
            Self::FrameStart(ScanDirection::Down) => PacketId::FRAME_START_DN,
            Self::FrameStop => PacketId::FRAME_STOP,
            Self::Void => PacketId::VOID_DATA,
            Self::Crc32Check(p) => p.id(),
            Self::LaserShot(p) => p.id(),
            Self::LaserShot1Angle(p) => p.id(),
            Self::LaserShot2Angles(p) => p.id(),
            Self::LaserShot2AnglesRad(p) => p.id(),
            Self::LaserShot2AnglesHr(p) => p.id(),
            Self::Echo(p) => p.id(),
            Self::LaserEcho(p) => p.id(),
            Self::LaserEchoQual(p) => p.id(),
            Self::PackedKeyShot(p) => p.id(),
            Self::PackedShotFrame(p) => p.id(),
            Self::PackedKeyEcho(p) => p.id(),
            Self::PackedEchoFrame(p) => p.id(),
            Self::PpsSync(p) => p.id(),
            Self::HkGpsTsStatus(p) => p.id(),
            Self::HkIncl(p) => p.id(),
            Self::Inclination(p) => p.id(),
            Self::CounterSync(p) => p.id(),
            Self::UnsolicitedMessage(p) => p.id(),
            Self::HkTime(p) => p.id(),
            Self::Unknown { id, .. } => *id,
        }
    }

    /// Writes the un-escaped payload.
    pub fn encode(&self, w: &mut BitWriter) {
        match self {
            Self::Header(p) => p.encode(w),
            Self::HeaderExt(p) => p.encode(w),
            Self::Units(p) => p.encode(w),
            Self::ScanRectFov(p) => p.encode(w),
            Self::Extents(p) => p.encode(w),
            Self::BeamGeometry(p) => p.encode(w),
            Self::DeviceMounting(p) => p.encode(w),
            Self::RangeFinderProgram(p) => p.encode(w),
            Self::MeasStart
            | Self::MeasStop
            | Self::LineStart(_)
            | Self::LineStop
            | Self::FrameStart(_)
            | Self::FrameStop
            | Self::Void => {}
            Self::Crc32Check(p) => p.encode(w),
            Self::LaserShot(p) => p.encode(w),
            Self::LaserShot1Angle(p) => p.encode(w),
            Self::LaserShot2Angles(p) => p.encode(w),
            Self::LaserShot2AnglesRad(p) => p.encode(w),
            Self::LaserShot2AnglesHr(p) => p.encode(w),
            Self::Echo(p) => p.encode(w),
            Self::LaserEcho(p) => p.encode(w),
            Self::LaserEchoQual(p) => p.encode(w),
            Self::PackedKeyShot(p) => p.encode(w),
            Self::PackedShotFrame(p) => p.encode(w),
            Self::PackedKeyEcho(p) => p.encode(w),
            Self::PackedEchoFrame(p) => p.encode(w),
            Self::PpsSync(p) => p.encode(w),
            Self::HkGpsTsStatus(p) => p.encode(w),
            Self::HkIncl(p) => p.encode(w),
            Self::Inclination(p) => p.encode(w),
            Self::CounterSync(p) => p.encode(w),
            Self::UnsolicitedMessage(p) => p.encode(w),
            Self::HkTime(p) => p.encode(w),
            Self::Unknown { payload, .. } => {
                w.reserve_bits(payload.len() / 4 * 32);
                for (k, c) in payload.chunks_exact(4).enumerate() {
                    let word = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                    w.put_uint(32 * k, 32, u64::from(word));
                }
            }
        }
    }
}

impl Body for Packet {
    fn id(&self) -> PacketId {
        Packet::id(self)
    }
    fn encode(&self, w: &mut BitWriter) {
        Packet::encode(self, w)
    }
}
