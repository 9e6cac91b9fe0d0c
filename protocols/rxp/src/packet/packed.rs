//! Packed ("compressed") shot and echo packets: a key with absolute values, followed by a frame
//! of bit-packed deltas.
//!
//! Shot rule (reference §2.3, verified): shot0 = key, shot1 = shot0 + base step,
//! shot(k+1) = shot(k) + base step + delta(k); `num_echoes` of shot1 is the base step's, of
//! later shots the delta's (absolute, not a difference).
//! Echo rule (reference §10, verified): e0 = key, e(k+1) = e(k) + delta(k) for range, ampl, refl
//! and dev (wrapping in their key types), flags = the delta's value. The chain runs across shots.
//!
//! Frames are views over the packet payload (`Bytes`, shared, never copied); deltas are decoded
//! on demand.

use bytes::Bytes;

use crate::bits::{BitReader, BitWriter};
use crate::error::DecodeError;
use crate::id::PacketId;
use crate::packet::field::read;
use crate::packet::Body;

/// Most deltas this crate's encoder puts in one shot frame (the sample stream's maximum).
pub const MAX_SHOT_FRAME_DELTAS: usize = 128;
/// Most elements in one echo frame (reference §10).
pub const MAX_ECHO_FRAME_ELEMENTS: usize = 256;

/// Absolute values of one shot as the packed forms carry them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ShotValues {
    /// Internal time: LSB of `time_unit_hi_prec` (hr) or of `time_unit` (32-bit, wraps).
    pub systime: u64,
    /// Number of echoes of this shot (0 = no return).
    pub num_echoes: u8,
    /// Line angle, LSB of `line_circle_count` (a key holds 0..2^24).
    pub line_angle: i64,
    /// Frame angle, LSB of `frame_circle_count` (a key holds 0..2^32).
    pub frame_angle: i64,
}

impl ShotValues {
    /// `self` advanced by a base step and (for shots after the first frame shot) a delta.
    pub fn step(&self, hr: bool, base: &ShotStep, delta: Option<&ShotDelta>) -> Self {
        let (dt, dl, df, n) = match delta {
            Some(d) => (
                i64::from(d.systime),
                i64::from(d.line_angle),
                i64::from(d.frame_angle),
                d.num_echoes,
            ),
            None => (0, 0, 0, base.num_echoes),
        };
        let mut systime = self
            .systime
            .wrapping_add(u64::from(base.systime_diff))
            .wrapping_add(dt as u64);
        if !hr {
            systime &= 0xFFFF_FFFF;
        }
        Self {
            systime,
            num_echoes: n,
            line_angle: self.line_angle + i64::from(base.line_angle_diff) + dl,
            frame_angle: self.frame_angle + i64::from(base.frame_angle_diff) + df,
        }
    }
}

/// `packed_key_laser_shot_2angles` 45/0 and `packed_key_laser_shot_2angles_hr` 63/0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PackedKeyShot {
    /// `_hr` form (63/0): 64-bit systime.
    pub hr: bool,
    /// Internal time (u32 for 45/0).
    pub systime: u64,
    /// Echoes of this shot.
    pub num_echoes: u8,
    /// Line angle, 24 bits.
    pub line_angle: u32,
    /// Frame angle.
    pub frame_angle: u32,
}

impl PackedKeyShot {
    /// Decodes a key; `hr` selects the 63/0 layout.
    pub fn decode(hr: bool, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = if hr {
            PacketId::PACKED_KEY_SHOT_HR
        } else {
            PacketId::PACKED_KEY_SHOT
        };
        let (tw, o) = if hr { (64, 64) } else { (32, 32) };
        Ok(Self {
            hr,
            systime: read(r, id, "systime", 0, tw)?,
            num_echoes: read(r, id, "num_echoes", o, 8)?,
            line_angle: read(r, id, "line_angle", o + 8, 24)?,
            frame_angle: read(r, id, "frame_angle", o + 32, 32)?,
        })
    }

    /// The key's shot.
    pub fn values(&self) -> ShotValues {
        ShotValues {
            systime: self.systime,
            num_echoes: self.num_echoes,
            line_angle: i64::from(self.line_angle),
            frame_angle: i64::from(self.frame_angle),
        }
    }

    /// A key holding `shot` (fields truncated to their widths).
    pub fn from_values(hr: bool, shot: &ShotValues) -> Self {
        Self {
            hr,
            systime: if hr {
                shot.systime
            } else {
                shot.systime & 0xFFFF_FFFF
            },
            num_echoes: shot.num_echoes,
            line_angle: (shot.line_angle as u32) & 0x00FF_FFFF,
            frame_angle: shot.frame_angle as u32,
        }
    }
}

impl Body for PackedKeyShot {
    fn id(&self) -> PacketId {
        if self.hr {
            PacketId::PACKED_KEY_SHOT_HR
        } else {
            PacketId::PACKED_KEY_SHOT
        }
    }
    fn encode(&self, w: &mut BitWriter) {
        let (tw, o) = if self.hr { (64, 64) } else { (32, 32) };
        w.put_uint(0, tw, self.systime);
        w.put_uint(o, 8, u64::from(self.num_echoes));
        w.put_uint(o + 8, 24, u64::from(self.line_angle));
        w.put_uint(o + 32, 32, u64::from(self.frame_angle));
    }
}

/// Base step of a shot frame: the difference shot1 - shot0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ShotStep {
    /// Systime step (u28 hr, u8 otherwise).
    pub systime_diff: u32,
    /// Echoes of shot1 (u4 hr, u8 otherwise).
    pub num_echoes: u8,
    /// Line angle step.
    pub line_angle_diff: i16,
    /// Frame angle step.
    pub frame_angle_diff: i16,
}

/// One delta element of a shot frame (second-order difference from the base step).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ShotDelta {
    /// Systime correction (i18 hr, i2 otherwise).
    pub systime: i32,
    /// Line angle correction (i5).
    pub line_angle: i8,
    /// Frame angle correction (i5).
    pub frame_angle: i8,
    /// Echoes of this shot, absolute (u4).
    pub num_echoes: u8,
}

/// `packed_frame_laser_shot_2angles` 46/0 and `_hr` 64/0, as a view over the payload.
///
/// Non-hr frames hold 16-bit deltas after a 48-bit base, so the word-padded payload always reads
/// as an odd number of deltas; this crate's encoder only writes odd counts (an even count would
/// leave a 16-bit zero padding that reads as one more no-echo shot).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PackedShotFrame {
    /// `_hr` form (64/0).
    pub hr: bool,
    /// Un-escaped payload.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::packet::serialize_hex")
    )]
    pub payload: Bytes,
}

impl PackedShotFrame {
    fn packet_id(&self) -> PacketId {
        if self.hr {
            PacketId::PACKED_FRAME_SHOT_HR
        } else {
            PacketId::PACKED_FRAME_SHOT
        }
    }

    /// Checks that the base step is present.
    pub fn validate(&self) -> Result<(), DecodeError> {
        self.base().map(|_| ())
    }

    /// The base step.
    pub fn base(&self) -> Result<ShotStep, DecodeError> {
        shot_frame_base(self.hr, &self.payload)
    }

    /// Number of delta elements (the frame carries `1 + len()` shots after the key).
    pub fn len(&self) -> usize {
        shot_frame_len(self.hr, &self.payload)
    }

    /// Whether the frame holds no delta elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Delta element `k` (`None` past the end).
    pub fn delta(&self, k: usize) -> Option<ShotDelta> {
        shot_frame_delta(self.hr, &self.payload, k)
    }

    /// A frame from its parts (fields truncated to their widths).
    pub fn from_parts(hr: bool, base: &ShotStep, deltas: &[ShotDelta]) -> Self {
        let mut w = BitWriter::new();
        encode_shot_frame(hr, base, deltas.iter(), &mut w);
        Self {
            hr,
            payload: words_to_bytes(w.words()),
        }
    }
}

/// The base step of a shot frame payload (46/0, or 64/0 with `hr`): [`PackedShotFrame::base`]
/// over a borrowed payload.
pub fn shot_frame_base(hr: bool, payload: &[u8]) -> Result<ShotStep, DecodeError> {
    let r = BitReader::new(payload);
    Ok(if hr {
        let id = PacketId::PACKED_FRAME_SHOT_HR;
        ShotStep {
            systime_diff: read(&r, id, "systime_diff", 0, 28)?,
            num_echoes: read(&r, id, "num_echoes", 28, 4)?,
            line_angle_diff: read(&r, id, "line_angle_diff", 32, 16)?,
            frame_angle_diff: read(&r, id, "frame_angle_diff", 48, 16)?,
        }
    } else {
        let id = PacketId::PACKED_FRAME_SHOT;
        ShotStep {
            systime_diff: read(&r, id, "systime_diff", 0, 8)?,
            num_echoes: read(&r, id, "num_echoes", 8, 8)?,
            line_angle_diff: read(&r, id, "line_angle_diff", 16, 16)?,
            frame_angle_diff: read(&r, id, "frame_angle_diff", 32, 16)?,
        }
    })
}

/// Number of delta elements of a shot frame payload ([`PackedShotFrame::len`]).
#[inline]
pub fn shot_frame_len(hr: bool, payload: &[u8]) -> usize {
    let (base, elem) = if hr { (64, 32) } else { (48, 16) };
    (payload.len() * 8).saturating_sub(base) / elem
}

/// Delta element `k` of a shot frame payload ([`PackedShotFrame::delta`]).
#[inline]
pub fn shot_frame_delta(hr: bool, payload: &[u8], k: usize) -> Option<ShotDelta> {
    let r = BitReader::new(payload);
    Some(if hr {
        let o = 64 + k * 32;
        ShotDelta {
            systime: r.int(o, 18)? as i32,
            line_angle: r.int(o + 18, 5)? as i8,
            frame_angle: r.int(o + 23, 5)? as i8,
            num_echoes: r.uint(o + 28, 4)? as u8,
        }
    } else {
        let o = 48 + k * 16;
        ShotDelta {
            systime: r.int(o, 2)? as i32,
            line_angle: r.int(o + 2, 5)? as i8,
            frame_angle: r.int(o + 7, 5)? as i8,
            num_echoes: r.uint(o + 12, 4)? as u8,
        }
    })
}

/// Delta element `k` of an echo frame payload (48/0, or 66/0 with `hr`):
/// [`PackedEchoFrame::delta`] over a borrowed payload.
#[inline]
pub fn echo_frame_delta(hr: bool, payload: &[u8], k: usize) -> Option<EchoDelta> {
    let r = BitReader::new(payload);
    let l = PackedEchoFrame::layout(hr);
    let o = 64 * k;
    Some(EchoDelta {
        range: r.int(o + l[0].0, l[0].1)? as i32,
        ampl: r.int(o + l[1].0, l[1].1)? as i16,
        refl: r.int(o + l[2].0, l[2].1)? as i16,
        flags: r.uint(o + l[3].0, l[3].1)? as u8,
        dev: r.int(o + l[4].0, l[4].1)? as i16,
    })
}

impl Body for PackedShotFrame {
    fn id(&self) -> PacketId {
        self.packet_id()
    }
    fn encode(&self, w: &mut BitWriter) {
        copy_payload(&self.payload, w);
    }
}

pub(crate) fn encode_shot_frame<'a>(
    hr: bool,
    base: &ShotStep,
    deltas: impl Iterator<Item = &'a ShotDelta>,
    w: &mut BitWriter,
) {
    if hr {
        w.put_uint(0, 28, u64::from(base.systime_diff));
        w.put_uint(28, 4, u64::from(base.num_echoes));
        w.put_int(32, 16, i64::from(base.line_angle_diff));
        w.put_int(48, 16, i64::from(base.frame_angle_diff));
        for (k, d) in deltas.enumerate() {
            let o = 64 + 32 * k;
            w.put_int(o, 18, i64::from(d.systime));
            w.put_int(o + 18, 5, i64::from(d.line_angle));
            w.put_int(o + 23, 5, i64::from(d.frame_angle));
            w.put_uint(o + 28, 4, u64::from(d.num_echoes));
        }
    } else {
        w.put_uint(0, 8, u64::from(base.systime_diff));
        w.put_uint(8, 8, u64::from(base.num_echoes));
        w.put_int(16, 16, i64::from(base.line_angle_diff));
        w.put_int(32, 16, i64::from(base.frame_angle_diff));
        for (k, d) in deltas.enumerate() {
            let o = 48 + 16 * k;
            w.put_int(o, 2, i64::from(d.systime));
            w.put_int(o + 2, 5, i64::from(d.line_angle));
            w.put_int(o + 7, 5, i64::from(d.frame_angle));
            w.put_uint(o + 12, 4, u64::from(d.num_echoes));
        }
    }
}

/// Absolute values of one echo as the echo packets carry them (raw LSB).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RawEcho {
    /// Range, LSB of `range_unit`.
    pub range: i32,
    /// Amplitude, LSB of `amplitude_unit`.
    pub ampl: u16,
    /// Raw reflectance field, LSB of `amplitude_unit`.
    pub refl: i16,
    /// Echo flags (a frame carries only the low 4 bits).
    pub flags: u16,
    /// Pulse-shape deviation (declared u16 in keys, used as i16: 65535 = -1).
    pub dev: i16,
}

impl RawEcho {
    /// `self` advanced by one frame delta.
    pub fn step(&self, d: &EchoDelta) -> Self {
        Self {
            range: self.range.wrapping_add(d.range),
            ampl: self.ampl.wrapping_add(d.ampl as u16),
            refl: self.refl.wrapping_add(d.refl),
            flags: u16::from(d.flags),
            dev: self.dev.wrapping_add(d.dev),
        }
    }
}

/// `packed_key_echo` 47/0 and `packed_key_echo_hr` 65/0 (same layout).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PackedKeyEcho {
    /// `_hr` form (65/0).
    pub hr: bool,
    /// The echo.
    pub echo: RawEcho,
}

impl PackedKeyEcho {
    /// Decodes a key; `hr` selects the id only (the layouts are the same).
    pub fn decode(hr: bool, r: &BitReader<'_>) -> Result<Self, DecodeError> {
        let id = if hr {
            PacketId::PACKED_KEY_ECHO_HR
        } else {
            PacketId::PACKED_KEY_ECHO
        };
        Ok(Self {
            hr,
            echo: RawEcho {
                range: read(r, id, "range", 0, 32)?,
                ampl: read(r, id, "ampl", 32, 16)?,
                refl: read(r, id, "refl", 48, 16)?,
                flags: read(r, id, "flags", 64, 16)?,
                dev: read::<u16>(r, id, "dev", 80, 16)? as i16,
            },
        })
    }
}

impl Body for PackedKeyEcho {
    fn id(&self) -> PacketId {
        if self.hr {
            PacketId::PACKED_KEY_ECHO_HR
        } else {
            PacketId::PACKED_KEY_ECHO
        }
    }
    fn encode(&self, w: &mut BitWriter) {
        let e = &self.echo;
        w.put_int(0, 32, i64::from(e.range));
        w.put_uint(32, 16, u64::from(e.ampl));
        w.put_int(48, 16, i64::from(e.refl));
        w.put_uint(64, 16, u64::from(e.flags));
        w.put_uint(80, 16, u64::from(e.dev as u16));
    }
}

/// One 64-bit element of an echo frame: first-order differences to the previous echo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct EchoDelta {
    /// Range difference (i25 hr, i23 otherwise).
    pub range: i32,
    /// Amplitude difference (i12 hr, i14 otherwise).
    pub ampl: i16,
    /// Reflectance difference (i12 hr, i14 otherwise).
    pub refl: i16,
    /// New flags value (u4).
    pub flags: u8,
    /// Deviation difference (i11 hr, i9 otherwise).
    pub dev: i16,
}

/// Bit layout of an echo delta element: (offset, width) of range, ampl, refl, flags, dev.
const ECHO_HR: [(usize, u32); 5] = [(0, 25), (25, 12), (37, 12), (49, 4), (53, 11)];
const ECHO_32: [(usize, u32); 5] = [(0, 23), (23, 14), (37, 14), (51, 4), (55, 9)];

/// `packed_frame_echo` 48/0 and `packed_frame_echo_hr` 66/0, as a view over the payload:
/// 64-bit delta elements from bit 0.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PackedEchoFrame {
    /// `_hr` form (66/0).
    pub hr: bool,
    /// Un-escaped payload.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::packet::serialize_hex")
    )]
    pub payload: Bytes,
}

impl PackedEchoFrame {
    pub(crate) fn layout(hr: bool) -> &'static [(usize, u32); 5] {
        if hr {
            &ECHO_HR
        } else {
            &ECHO_32
        }
    }

    /// Number of delta elements.
    pub fn len(&self) -> usize {
        self.payload.len() / 8
    }

    /// Whether the frame holds no element.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Delta element `k` (`None` past the end).
    pub fn delta(&self, k: usize) -> Option<EchoDelta> {
        echo_frame_delta(self.hr, &self.payload, k)
    }

    /// A frame from its elements (fields truncated to their widths).
    pub fn from_deltas(hr: bool, deltas: &[EchoDelta]) -> Self {
        let mut w = BitWriter::new();
        encode_echo_frame(hr, deltas.iter(), &mut w);
        Self {
            hr,
            payload: words_to_bytes(w.words()),
        }
    }
}

impl Body for PackedEchoFrame {
    fn id(&self) -> PacketId {
        if self.hr {
            PacketId::PACKED_FRAME_ECHO_HR
        } else {
            PacketId::PACKED_FRAME_ECHO
        }
    }
    fn encode(&self, w: &mut BitWriter) {
        copy_payload(&self.payload, w);
    }
}

pub(crate) fn encode_echo_frame<'a>(
    hr: bool,
    deltas: impl Iterator<Item = &'a EchoDelta>,
    w: &mut BitWriter,
) {
    let l = PackedEchoFrame::layout(hr);
    for (k, d) in deltas.enumerate() {
        let o = 64 * k;
        w.put_int(o + l[0].0, l[0].1, i64::from(d.range));
        w.put_int(o + l[1].0, l[1].1, i64::from(d.ampl));
        w.put_int(o + l[2].0, l[2].1, i64::from(d.refl));
        w.put_uint(o + l[3].0, l[3].1, u64::from(d.flags));
        w.put_int(o + l[4].0, l[4].1, i64::from(d.dev));
    }
}

fn copy_payload(payload: &[u8], w: &mut BitWriter) {
    w.reserve_bits(payload.len() / 4 * 32);
    for (k, c) in payload.chunks_exact(4).enumerate() {
        w.put_uint(
            32 * k,
            32,
            u64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        );
    }
}

fn words_to_bytes(words: &[u32]) -> Bytes {
    words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .collect::<Vec<u8>>()
        .into()
}
