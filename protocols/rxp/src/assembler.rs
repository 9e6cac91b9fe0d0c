//! Sans-IO measurement assembler: packets in, [`Measurement`] events out.
//!
//! Applies the packed shot and echo delta rules (see [`crate::packet::packed`]), deals echoes out
//! to shots (`num_echoes` per shot, in stream order; a key pairs with the next frame of its type
//! even when other packets sit between them) and scales raw values with the stream's `units`.
//!
//! Plain shots (`laser_shot*`, 10/x, 20/0, 67/0) carry no echo count: their echoes (`echo` 42/0,
//! `laser_echo*` 11/x) are the echo packets up to the next shot, so they are held until the shot
//! is closed (next shot, line/frame/measurement stop, header, [`MeasurementAssembler::finish`],
//! or more than 32 other events arriving meanwhile); events that arrive meanwhile are emitted
//! after those echoes. A plain shot keeps at most 255 echoes.

use std::collections::{BTreeMap, VecDeque};
use std::f64::consts::TAU;

use bytes::Bytes;

use crate::bits::BitReader;
use crate::error::DecodeError;
use crate::id::PacketId;
use crate::measurement::{Echo, EchoType, Measurement, Unwrap32};
#[cfg(test)]
use crate::packet::packed::{echo_frame_delta, shot_frame_delta};
use crate::packet::packed::{shot_frame_base, shot_frame_len};
use crate::packet::{
    EchoDelta, EchoPacket, LaserShot2Angles, LaserShot2AnglesHr, PackedKeyEcho, PackedKeyShot,
    Packet, RawEcho, ShotDelta, ShotStep, ShotValues, Units,
};

/// Most distinct ids a per-id counter map holds (garbage can look like many ids).
pub const MAX_COUNTED_IDS: usize = 4096;

/// Counts `id` in `map`, or in `other` once the map is full.
pub(crate) fn count_id(map: &mut BTreeMap<PacketId, u64>, other: &mut u64, id: PacketId) {
    if let Some(n) = map.get_mut(&id) {
        *n += 1;
    } else if map.len() < MAX_COUNTED_IDS {
        map.insert(id, 1);
    } else {
        *other += 1;
    }
}

/// Events held behind an open plain shot before it is closed anyway.
const MAX_DEFERRED: usize = 32;

/// Where assembled echoes go: queued as events (the general path, [`Queued`]) or handed
/// straight to a consumer (the fused path, [`crate::fused`]). The assembly code is the same for
/// both.
pub(crate) trait EchoOut {
    /// One echo; `events` is the assembler's event queue, for an output that queues it.
    fn echo(&mut self, events: &mut VecDeque<Measurement>, echo: &Echo);
}

/// The general path's output: each echo becomes a [`Measurement::Echo`] in the queue.
pub(crate) struct Queued;

impl EchoOut for Queued {
    #[inline]
    fn echo(&mut self, events: &mut VecDeque<Measurement>, echo: &Echo) {
        events.push_back(Measurement::Echo(*echo));
    }
}

/// A shot or echo packet read from its bytes, before it touches the assembler's state
/// ([`hot_of`], [`MeasurementAssembler::apply_hot`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Hot {
    /// `laser_shot_2angles*` 10/x (x >= 2) and `laser_shot_2angles_hr` 67/0.
    PlainShot {
        hr: bool,
        systime: u64,
        line: u32,
        frame: u32,
    },
    /// `echo` 42/0.
    Echo(RawEcho),
    /// A packed shot key (45/0, 63/0).
    KeyShot(PackedKeyShot),
    /// A packed shot frame (46/0, 64/0) whose base step is there.
    ShotFrame { hr: bool },
    /// A packed echo key (47/0, 65/0).
    KeyEcho(PackedKeyEcho),
    /// A packed echo frame (48/0, 66/0).
    EchoFrame { hr: bool },
    /// A shot or echo packet too short for its fields whose layout decode still succeeded:
    /// dropped, as before.
    Nothing,
}

/// The shot and echo packets read straight from their bytes (all fields byte-aligned for the
/// plain ones); `None` for every other id. Errors are those of [`Packet::decode`].
#[inline]
pub(crate) fn hot_of(id: PacketId, payload: &[u8]) -> Option<Result<Hot, DecodeError>> {
    if let Some(hot) = hot_whole(id, payload) {
        return Some(Ok(hot));
    }
    let r = BitReader::new(payload);
    let hot = match id.main {
        10 if id.sub >= 2 => LaserShot2Angles::decode(&r).map(|_| Hot::Nothing),
        67 => LaserShot2AnglesHr::decode(&r).map(|_| Hot::Nothing),
        42 => EchoPacket::decode(&r).map(|_| Hot::Nothing),
        45 | 63 => PackedKeyShot::decode(id.main == 63, &r).map(Hot::KeyShot),
        46 | 64 => {
            let hr = id.main == 64;
            shot_frame_base(hr, payload).map(|_| Hot::ShotFrame { hr })
        }
        47 | 65 => PackedKeyEcho::decode(id.main == 65, &r).map(Hot::KeyEcho),
        48 | 66 => Ok(Hot::EchoFrame { hr: id.main == 66 }),
        _ => return None,
    };
    Some(hot)
}

/// [`hot_of`] for a payload that holds all its fields (what a well-formed stream has): the
/// packet read; `None` for every other case, which [`hot_of`] then takes field by field.
#[inline(always)]
pub(crate) fn hot_whole(id: PacketId, payload: &[u8]) -> Option<Hot> {
    let hot = match id.main {
        10 if id.sub >= 2 => match *payload {
            [t0, t1, t2, t3, l0, l1, l2, l3, f0, f1, f2, f3, ..] => Hot::PlainShot {
                hr: false,
                systime: u64::from(u32::from_le_bytes([t0, t1, t2, t3])),
                line: u32::from_le_bytes([l0, l1, l2, l3]),
                frame: u32::from_le_bytes([f0, f1, f2, f3]),
            },
            _ => return None,
        },
        67 => match *payload {
            [t0, t1, t2, t3, t4, t5, t6, t7, _, l0, l1, l2, f0, f1, f2, f3, ..] => Hot::PlainShot {
                hr: true,
                systime: u64::from_le_bytes([t0, t1, t2, t3, t4, t5, t6, t7]),
                line: u32::from_le_bytes([l0, l1, l2, 0]),
                frame: u32::from_le_bytes([f0, f1, f2, f3]),
            },
            _ => return None,
        },
        42 => match *payload {
            [r0, r1, r2, r3, a0, a1, e0, e1, f0, f1, d0, d1, ..] => Hot::Echo(RawEcho {
                range: i32::from_le_bytes([r0, r1, r2, r3]),
                ampl: u16::from_le_bytes([a0, a1]),
                refl: i16::from_le_bytes([e0, e1]),
                flags: u16::from_le_bytes([f0, f1]),
                dev: i16::from_le_bytes([d0, d1]),
            }),
            _ => return None,
        },
        45 | 63 => {
            Hot::KeyShot(PackedKeyShot::decode(id.main == 63, &BitReader::new(payload)).ok()?)
        }
        46 | 64 => {
            let hr = id.main == 64;
            shot_frame_base(hr, payload).ok()?;
            Hot::ShotFrame { hr }
        }
        47 | 65 => {
            Hot::KeyEcho(PackedKeyEcho::decode(id.main == 65, &BitReader::new(payload)).ok()?)
        }
        48 | 66 => Hot::EchoFrame { hr: id.main == 66 },
        _ => return None,
    };
    Some(hot)
}

/// What the assembler produced and what it could not place. All counters only grow.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AssemblerStats {
    /// Shots seen (with and without echoes).
    pub shots: u64,
    /// Echoes emitted.
    pub echoes: u64,
    /// Echoes dropped because no `units` packet had arrived yet.
    pub echoes_without_units: u64,
    /// Echoes with no shot left to deal them to (more echoes than the shots announced).
    pub echoes_without_shot: u64,
    /// Echoes announced by `num_echoes` that never arrived before the next shot group.
    pub missing_echoes: u64,
    /// Shot frames with no open key to pair with.
    pub orphan_shot_frames: u64,
    /// Echo frames with no open echo key to continue.
    pub orphan_echo_frames: u64,
    /// `void_data` fillers seen.
    pub voids: u64,
    /// Packets of ids this crate does not decode, by id (at most [`MAX_COUNTED_IDS`] ids).
    pub unknown: BTreeMap<PacketId, u64>,
    /// Unknown packets whose id did not fit in `unknown` any more.
    pub unknown_other: u64,
}

impl AssemblerStats {
    /// `earlier + (later - base)`: the counters of a stream assembled in two ranges, `later`
    /// having counted `base` before its own range began. `None` when the per-id table of
    /// unknown packets cannot be joined as one assembler would have filled it (the later
    /// range overflowed its table, or brought ids beyond [`MAX_COUNTED_IDS`]).
    pub fn joined(earlier: &Self, later: &Self, base: &Self) -> Option<Self> {
        let Self {
            shots,
            echoes,
            echoes_without_units,
            echoes_without_shot,
            missing_echoes,
            orphan_shot_frames,
            orphan_echo_frames,
            voids,
            unknown,
            unknown_other,
        } = later;
        let since =
            |now: u64, then: u64, before: u64| crate::framer::joined_count(before, now, then);
        let mut joined_unknown = earlier.unknown.clone();
        if *unknown_other != base.unknown_other {
            return None;
        }
        for (id, &n) in unknown {
            let added = n - base.unknown.get(id).copied().unwrap_or(0);
            if added == 0 {
                continue;
            }
            if !joined_unknown.contains_key(id) && joined_unknown.len() >= MAX_COUNTED_IDS {
                return None;
            }
            *joined_unknown.entry(*id).or_insert(0) += added;
        }
        Some(Self {
            shots: since(*shots, base.shots, earlier.shots),
            echoes: since(*echoes, base.echoes, earlier.echoes),
            echoes_without_units: since(
                *echoes_without_units,
                base.echoes_without_units,
                earlier.echoes_without_units,
            ),
            echoes_without_shot: since(
                *echoes_without_shot,
                base.echoes_without_shot,
                earlier.echoes_without_shot,
            ),
            missing_echoes: since(*missing_echoes, base.missing_echoes, earlier.missing_echoes),
            orphan_shot_frames: since(
                *orphan_shot_frames,
                base.orphan_shot_frames,
                earlier.orphan_shot_frames,
            ),
            orphan_echo_frames: since(
                *orphan_echo_frames,
                base.orphan_echo_frames,
                earlier.orphan_echo_frames,
            ),
            voids: since(*voids, base.voids, earlier.voids),
            unknown: joined_unknown,
            unknown_other: earlier.unknown_other,
        })
    }

    /// Shots and echoes that did not add up so far (damaged payloads show as these): echoes
    /// without shot + missing echoes + orphan shot and echo frames.
    #[inline]
    pub fn inconsistencies(&self) -> u64 {
        self.echoes_without_shot
            + self.missing_echoes
            + self.orphan_shot_frames
            + self.orphan_echo_frames
    }
}

#[derive(Debug, Clone)]
struct PackedGroup {
    hr: bool,
    key: ShotValues,
    key_offset: u64,
    /// The frame's base step and stream offset; its deltas are in
    /// `MeasurementAssembler::frame_deltas`.
    frame: Option<(ShotStep, u64)>,
    /// Index of the next shot to produce (0 = key).
    next: usize,
    last: ShotValues,
    dealing: bool,
}

impl PackedGroup {
    /// The next shot of the group; `deltas` are its frame's.
    #[inline]
    fn next_shot(&mut self, deltas: &[ShotDelta]) -> Option<(ShotValues, u64)> {
        let (shot, offset) = if self.next == 0 {
            (self.key, self.key_offset)
        } else {
            let (base, offset) = self.frame.as_ref()?;
            let delta = match self.next {
                1 => None,
                k => Some(deltas.get(k - 2)?),
            };
            (self.last.step(self.hr, base, delta), *offset)
        };
        self.next += 1;
        self.last = shot;
        Some((shot, offset))
    }
}

#[derive(Debug, Clone, Copy)]
struct CurrentShot {
    shot: ShotValues,
    hr: bool,
    offset: u64,
    index: u64,
    internal_time_s: f64,
    dealt: u8,
}

#[derive(Debug, Clone)]
enum Group {
    None,
    Packed(PackedGroup),
    /// A plain shot whose echoes are being collected.
    Plain,
}

/// Turns decoded packets into [`Measurement`] events. Push packets with
/// [`MeasurementAssembler::push`], drain with [`MeasurementAssembler::next_event`]. No allocation
/// per echo once its queues have grown to a frame's size.
#[derive(Debug, Clone)]
pub struct MeasurementAssembler {
    units: Option<Units>,
    group: Group,
    cur: Option<CurrentShot>,
    /// Last echo of the open echo key, for the frame that may follow it.
    chain: Option<RawEcho>,
    plain_echoes: Vec<RawEcho>,
    /// Deltas of the open group's shot frame (decoded when it arrives; reused).
    frame_deltas: Vec<ShotDelta>,
    deferred: VecDeque<Measurement>,
    events: VecDeque<Measurement>,
    unwrap: Unwrap32,
    shot_counter: u64,
    stats: AssemblerStats,
}

impl Default for MeasurementAssembler {
    fn default() -> Self {
        Self::new()
    }
}

impl MeasurementAssembler {
    /// An assembler at the start of a stream.
    pub fn new() -> Self {
        Self {
            units: None,
            group: Group::None,
            cur: None,
            chain: None,
            plain_echoes: Vec::with_capacity(16),
            frame_deltas: Vec::with_capacity(256),
            deferred: VecDeque::new(),
            events: VecDeque::with_capacity(512),
            unwrap: Unwrap32::new(),
            shot_counter: 0,
            stats: AssemblerStats::default(),
        }
    }

    /// Counters.
    pub fn stats(&self) -> &AssemblerStats {
        &self.stats
    }

    /// The last `units` packet of the stream.
    pub fn units(&self) -> Option<&Units> {
        self.units.as_ref()
    }

    /// What decides how this assembler assembles the packets that follow, as text to
    /// compare: units, the open group and shot, held events, and the unwrapped shot counter
    /// modulo its period; without the counters (they only grow), the running shot index and
    /// the open shot's internal time (they are not used to decide anything), and buffers
    /// whose content is not used any more. Two assemblers with the same continuation make the
    /// same echoes of the same later packets, but for [`Echo::shot_index`] and
    /// [`Echo::internal_time_s`].
    pub fn continuation(&self) -> String {
        let mut a = self.clone();
        a.stats = AssemblerStats::default();
        a.shot_counter = 0;
        a.unwrap = a.unwrap.reduced();
        if let Some(c) = &mut a.cur {
            c.index = 0;
            c.internal_time_s = 0.0;
        }
        if !matches!(&a.group, Group::Packed(g) if g.frame.is_some()) {
            a.frame_deltas.clear();
        }
        if !matches!(a.group, Group::Plain) {
            a.plain_echoes.clear();
        }
        format!("{a:?}")
    }

    /// Takes the counters of an assembler that assembled the stream up to where this one's
    /// own range began (see [`AssemblerStats::joined`]); `false`, and nothing changed, when
    /// the per-id table of unknown packets cannot be joined exactly.
    pub fn join_stats(&mut self, earlier: &AssemblerStats, base: &AssemblerStats) -> bool {
        match AssemblerStats::joined(earlier, &self.stats, base) {
            Some(joined) => {
                self.stats = joined;
                true
            }
            None => false,
        }
    }

    /// The next event, if any is ready.
    pub fn next_event(&mut self) -> Option<Measurement> {
        self.events.pop_front()
    }

    /// End of stream: closes an open plain shot so its echoes (and the events held behind them)
    /// become available.
    pub fn finish(&mut self) {
        self.close_group(&mut Queued);
    }

    /// Processes one packet; `offset` is the stream byte offset of its marker.
    pub fn push(&mut self, packet: Packet, offset: u64) {
        match packet {
            Packet::PackedKeyShot(key) => self.key_shot(&key, offset, &mut Queued),
            Packet::PackedShotFrame(frame) => {
                self.attach_shot_frame(frame.hr, &frame.payload, offset)
            }
            Packet::PackedKeyEcho(key) => self.key_echo(&key, &mut Queued),
            Packet::PackedEchoFrame(frame) => {
                self.echo_frame(frame.hr, &frame.payload, &mut Queued)
            }
            Packet::Echo(e) => self.take_echo(
                RawEcho {
                    range: e.range,
                    ampl: e.ampl,
                    refl: e.refl,
                    flags: e.flags,
                    dev: e.dev,
                },
                &mut Queued,
            ),
            Packet::LaserEcho(e) => self.take_echo(
                RawEcho {
                    range: e.range,
                    ampl: e.amplitude,
                    ..RawEcho::default()
                },
                &mut Queued,
            ),
            Packet::LaserEchoQual(e) => self.take_echo(
                RawEcho {
                    range: e.range,
                    ampl: e.amplitude,
                    flags: u16::from(e.flags),
                    ..RawEcho::default()
                },
                &mut Queued,
            ),
            Packet::LaserShot(s) => {
                self.plain_shot(false, u64::from(s.systime), 0, 0, offset, &mut Queued)
            }
            Packet::LaserShot1Angle(s) => self.plain_shot(
                false,
                u64::from(s.systime),
                s.line_angle,
                0,
                offset,
                &mut Queued,
            ),
            Packet::LaserShot2Angles(s) => self.plain_shot(
                false,
                u64::from(s.systime),
                s.line_angle,
                s.frame_angle,
                offset,
                &mut Queued,
            ),
            Packet::LaserShot2AnglesRad(s) => self.plain_shot(
                false,
                u64::from(s.systime),
                s.line_angle,
                s.frame_angle,
                offset,
                &mut Queued,
            ),
            Packet::LaserShot2AnglesHr(s) => self.plain_shot(
                true,
                s.systime,
                s.line_angle,
                s.frame_angle,
                offset,
                &mut Queued,
            ),
            Packet::PpsSync(mut p) => {
                p.stream_offset = offset;
                self.emit(Measurement::Pps(p));
            }
            Packet::MeasStart => self.emit(Measurement::MeasStart),
            Packet::MeasStop => {
                self.close_plain(&mut Queued);
                self.emit(Measurement::MeasStop);
            }
            Packet::LineStart(d) => {
                self.close_plain(&mut Queued);
                self.emit(Measurement::LineStart(d));
            }
            Packet::LineStop => {
                self.close_plain(&mut Queued);
                self.emit(Measurement::LineStop);
            }
            Packet::FrameStart(d) => {
                self.close_plain(&mut Queued);
                self.emit(Measurement::FrameStart(d));
            }
            Packet::FrameStop => {
                self.close_plain(&mut Queued);
                self.emit(Measurement::FrameStop);
            }
            Packet::Inclination(p) => self.emit(Measurement::Inclination(p)),
            Packet::HkIncl(p) => self.emit(Measurement::HkIncl(p)),
            Packet::HkGpsTsStatus(p) => self.emit(Measurement::HkGps(p)),
            Packet::HkTime(p) => self.emit(Measurement::HkTime(p)),
            Packet::CounterSync(p) => self.emit(Measurement::CounterSync(p)),
            Packet::UnsolicitedMessage(p) => self.emit(Measurement::Message(p)),
            Packet::Void => self.stats.voids += 1,
            Packet::Unknown { id, .. } => {
                count_id(&mut self.stats.unknown, &mut self.stats.unknown_other, id)
            }
            Packet::Units(u) => {
                self.units = Some(u.clone());
                self.emit(Measurement::Metadata(Box::new(Packet::Units(u))));
            }
            Packet::Header(h) => {
                self.close_group(&mut Queued);
                self.unwrap = Unwrap32::new();
                self.emit(Measurement::Metadata(Box::new(Packet::Header(h))));
            }
            other => self.emit(Measurement::Metadata(Box::new(other))),
        }
    }

    /// [`MeasurementAssembler::push`] for a packet still in its framed bytes (`payload` as
    /// [`crate::RxpFramer::decode_slice`] hands it out): the shot and echo packets go straight
    /// in (no [`Packet`], no allocation, no copy); other packets are decoded as by
    /// [`Packet::decode`] (copying their payload) and pushed. Errors are those of
    /// `Packet::decode`; the packet is then dropped.
    pub fn push_ref(
        &mut self,
        id: PacketId,
        payload: &[u8],
        offset: u64,
    ) -> Result<(), DecodeError> {
        match hot_of(id, payload) {
            Some(hot) => self.apply_hot(hot?, payload, offset, &mut Queued),
            None => self.push(
                Packet::decode(id, &Bytes::copy_from_slice(payload))?,
                offset,
            ),
        }
        Ok(())
    }

    /// Whether no event is waiting to be drained or held behind an open plain shot: the
    /// fused path ([`crate::fused`]), which emits echoes only, may run.
    #[inline]
    pub(crate) fn quiet(&self) -> bool {
        self.events.is_empty() && self.deferred.is_empty()
    }

    /// Applies a shot or echo packet read by [`hot_of`] (`payload`: its bytes, for frames);
    /// the echoes it completes go to `out`.
    #[inline]
    pub(crate) fn apply_hot<O: EchoOut>(
        &mut self,
        hot: Hot,
        payload: &[u8],
        offset: u64,
        out: &mut O,
    ) {
        match hot {
            Hot::PlainShot {
                hr,
                systime,
                line,
                frame,
            } => self.plain_shot(hr, systime, line, frame, offset, out),
            Hot::Echo(e) => self.take_echo(e, out),
            Hot::KeyShot(key) => self.key_shot(&key, offset, out),
            Hot::ShotFrame { hr } => self.attach_shot_frame(hr, payload, offset),
            Hot::KeyEcho(key) => self.key_echo(&key, out),
            Hot::EchoFrame { hr } => self.echo_frame(hr, payload, out),
            Hot::Nothing => {}
        }
    }

    fn key_shot<O: EchoOut>(&mut self, key: &PackedKeyShot, offset: u64, out: &mut O) {
        self.close_group(out);
        let values = key.values();
        self.group = Group::Packed(PackedGroup {
            hr: key.hr,
            key: values,
            key_offset: offset,
            frame: None,
            next: 0,
            last: values,
            dealing: false,
        });
    }

    fn key_echo<O: EchoOut>(&mut self, key: &PackedKeyEcho, out: &mut O) {
        self.chain = Some(key.echo);
        self.take_echo(key.echo, out);
    }

    fn emit(&mut self, m: Measurement) {
        if matches!(self.group, Group::Plain) {
            self.deferred.push_back(m);
            if self.deferred.len() > MAX_DEFERRED {
                // A shot left open for long (no next shot): do not hold events back forever.
                self.close_plain(&mut Queued);
            }
        } else {
            self.events.push_back(m);
        }
    }

    fn attach_shot_frame(&mut self, hr: bool, payload: &[u8], offset: u64) {
        let Group::Packed(g) = &mut self.group else {
            self.stats.orphan_shot_frames += 1;
            return;
        };
        if g.frame.is_some() || g.dealing || g.hr != hr {
            self.stats.orphan_shot_frames += 1;
            return;
        }
        match shot_frame_base(hr, payload) {
            Ok(base) => {
                g.frame = Some((base, offset));
                decode_shot_deltas(hr, payload, &mut self.frame_deltas);
            }
            Err(_) => self.stats.orphan_shot_frames += 1,
        }
    }

    fn echo_frame<O: EchoOut>(&mut self, hr: bool, payload: &[u8], out: &mut O) {
        let Some(mut last) = self.chain.take() else {
            self.stats.orphan_echo_frames += 1;
            return;
        };
        for element in payload.chunks_exact(8) {
            let mut eight = [0u8; 8];
            eight.copy_from_slice(element);
            last = last.step(&echo_delta_of(hr, u64::from_le_bytes(eight)));
            self.take_echo(last, out);
        }
    }

    fn take_echo<O: EchoOut>(&mut self, e: RawEcho, out: &mut O) {
        match &mut self.group {
            Group::Plain if self.plain_echoes.len() < usize::from(u8::MAX) => {
                self.plain_echoes.push(e)
            }
            Group::Plain => self.stats.echoes_without_shot += 1,
            Group::Packed(g) => {
                g.dealing = true;
                self.deal(e, out);
            }
            Group::None => self.stats.echoes_without_shot += 1,
        }
    }

    /// Gives `e` to the current shot of the packed group, advancing to the next shot with
    /// echoes left.
    fn deal<O: EchoOut>(&mut self, e: RawEcho, out: &mut O) {
        loop {
            if let Some(c) = &self.cur {
                if c.dealt < c.shot.num_echoes {
                    break;
                }
            }
            let Group::Packed(g) = &mut self.group else {
                return;
            };
            let hr = g.hr;
            match g.next_shot(&self.frame_deltas) {
                Some((shot, offset)) => self.begin_shot(shot, hr, offset),
                None => {
                    self.stats.echoes_without_shot += 1;
                    return;
                }
            }
        }
        // Borrowed field by field, not copied: a copy of the shot just stored by `begin_shot`
        // is a wide load of narrow stores, which the CPU cannot forward (a stall per echo).
        let Self {
            cur,
            units,
            stats,
            events,
            ..
        } = self;
        let Some(c) = cur.as_mut() else { return };
        c.dealt += 1;
        push_echo(units, stats, events, c, &e, c.dealt, c.shot.num_echoes, out);
    }

    #[inline(always)]
    fn begin_shot(&mut self, shot: ShotValues, hr: bool, offset: u64) {
        let unwrapped = self.unwrap.unwrap(ticks32(shot.systime, hr));
        let time_unit = self
            .units
            .as_ref()
            .map_or(f64::NAN, |u| f64::from(u.time_unit_s));
        if let Some(c) = &self.cur {
            self.stats.missing_echoes += u64::from(c.shot.num_echoes.saturating_sub(c.dealt));
        }
        self.cur = Some(CurrentShot {
            shot,
            hr,
            offset,
            index: self.shot_counter,
            internal_time_s: unwrapped as f64 * time_unit,
            dealt: 0,
        });
        self.shot_counter += 1;
        self.stats.shots += 1;
    }

    #[inline]
    fn push_echo<O: EchoOut>(
        &mut self,
        c: &CurrentShot,
        e: &RawEcho,
        number: u8,
        count: u8,
        out: &mut O,
    ) {
        push_echo(
            &self.units,
            &mut self.stats,
            &mut self.events,
            c,
            e,
            number,
            count,
            out,
        );
    }

    fn plain_shot<O: EchoOut>(
        &mut self,
        hr: bool,
        systime: u64,
        line: u32,
        frame: u32,
        offset: u64,
        out: &mut O,
    ) {
        self.close_group(out);
        let shot = ShotValues {
            systime,
            num_echoes: 0,
            line_angle: i64::from(line),
            frame_angle: i64::from(frame),
        };
        self.begin_shot(shot, hr, offset);
        self.group = Group::Plain;
    }

    /// Closes an open plain shot: emits its echoes, then the events held behind them.
    fn close_plain<O: EchoOut>(&mut self, out: &mut O) {
        if !matches!(self.group, Group::Plain) {
            return;
        }
        self.group = Group::None;
        let count = self.plain_echoes.len().min(usize::from(u8::MAX)) as u8;
        if let Some(mut c) = self.cur.take() {
            c.shot.num_echoes = count;
            let echoes = std::mem::take(&mut self.plain_echoes);
            for (k, e) in echoes.iter().enumerate() {
                let number = (k + 1).min(usize::from(u8::MAX)) as u8;
                self.push_echo(&c, e, number, count, out);
            }
            self.plain_echoes = echoes;
        }
        self.plain_echoes.clear();
        if !self.deferred.is_empty() {
            self.events.append(&mut self.deferred);
        }
    }

    /// Closes the open group (plain or packed), accounting for announced echoes never seen.
    fn close_group<O: EchoOut>(&mut self, out: &mut O) {
        if matches!(self.group, Group::Plain) {
            // The plain stream's case, without moving the group out and back.
            self.close_plain(out);
            self.cur = None;
            self.chain = None;
            return;
        }
        match std::mem::replace(&mut self.group, Group::None) {
            Group::Plain => {
                self.group = Group::Plain;
                self.close_plain(out);
            }
            Group::Packed(mut g) => {
                if let Some(c) = self.cur.take() {
                    self.stats.missing_echoes +=
                        u64::from(c.shot.num_echoes.saturating_sub(c.dealt));
                }
                while let Some((shot, _)) = g.next_shot(&self.frame_deltas) {
                    // Unwrap every shot, so that the counter is followed step by step.
                    self.unwrap.unwrap(ticks32(shot.systime, g.hr));
                    self.stats.shots += 1;
                    self.shot_counter += 1;
                    self.stats.missing_echoes += u64::from(shot.num_echoes);
                }
            }
            Group::None => {}
        }
        self.cur = None;
        self.chain = None;
    }
}

/// One echo of shot `c` (`number` of `count`) in physical units, to `out` (`events`: the
/// assembler's queue, for an output that queues it).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn push_echo<O: EchoOut>(
    units: &Option<Units>,
    stats: &mut AssemblerStats,
    events: &mut VecDeque<Measurement>,
    c: &CurrentShot,
    e: &RawEcho,
    number: u8,
    count: u8,
    out: &mut O,
) {
    let Some(u) = units else {
        stats.echoes_without_units += 1;
        return;
    };

    // `units` 2/0 has no amplitude unit: amplitudes are then unknown (NaN), not guessed.
    let amplitude_unit = u.amplitude_unit_db.unwrap_or(f32::NAN);
    let echo = Echo {
        systime: c.shot.systime,
        systime_hr: c.hr,
        internal_time_s: c.internal_time_s,
        range_m: f64::from(e.range) * f64::from(u.range_unit_m),
        amplitude_db: f32::from(e.ampl) * amplitude_unit,
        reflectance_db: f32::from(e.refl) * amplitude_unit,
        deviation: e.dev,
        flags: e.flags,
        return_number: number,
        num_returns: count,
        echo_type: EchoType::of(number, count),
        line_angle_rad: c.shot.line_angle as f64 * TAU / f64::from(u.line_circle_count),
        frame_angle_rad: c.shot.frame_angle as f64 * TAU / f64::from(u.frame_circle_count),
        line_angle_raw: c.shot.line_angle,
        frame_angle_raw: c.shot.frame_angle,
        range_raw: e.range,
        amplitude_raw: e.ampl,
        reflectance_raw: e.refl,
        shot_index: c.index,
        shot_offset: c.offset,
    };
    stats.echoes += 1;
    out.echo(events, &echo);
}

/// Sign-extends the low `width` bits of `v`.
#[inline]
fn sext(v: u64, width: u32) -> i64 {
    let unused = 64 - width;
    ((v << unused) as i64) >> unused
}

/// Decodes every delta of a shot frame payload into `out` (cleared first): the layouts of
/// [`shot_frame_delta`], read element by element from the bytes (32-bit hr elements from byte
/// 8, 16-bit ones from byte 6).
fn decode_shot_deltas(hr: bool, payload: &[u8], out: &mut Vec<ShotDelta>) {
    out.clear();
    if hr {
        let elements = payload.get(8..).unwrap_or(&[]).chunks_exact(4);
        out.extend(elements.map(|c| {
            let w = u64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            ShotDelta {
                systime: sext(w & 0x3_FFFF, 18) as i32,
                line_angle: sext((w >> 18) & 0x1F, 5) as i8,
                frame_angle: sext((w >> 23) & 0x1F, 5) as i8,
                num_echoes: (w >> 28) as u8,
            }
        }));
    } else {
        let elements = payload.get(6..).unwrap_or(&[]).chunks_exact(2);
        out.extend(elements.map(|c| {
            let w = u64::from(u16::from_le_bytes([c[0], c[1]]));
            ShotDelta {
                systime: sext(w & 0x3, 2) as i32,
                line_angle: sext((w >> 2) & 0x1F, 5) as i8,
                frame_angle: sext((w >> 7) & 0x1F, 5) as i8,
                num_echoes: (w >> 12) as u8,
            }
        }));
    }
    debug_assert_eq!(out.len(), shot_frame_len(hr, payload));
}

/// One 64-bit echo frame element (the layouts of [`echo_frame_delta`]).
#[inline]
fn echo_delta_of(hr: bool, w: u64) -> EchoDelta {
    let field = |offset: u32, width: u32| (w >> offset) & ((1u64 << width) - 1);
    if hr {
        EchoDelta {
            range: sext(field(0, 25), 25) as i32,
            ampl: sext(field(25, 12), 12) as i16,
            refl: sext(field(37, 12), 12) as i16,
            flags: field(49, 4) as u8,
            dev: sext(field(53, 11), 11) as i16,
        }
    } else {
        EchoDelta {
            range: sext(field(0, 23), 23) as i32,
            ampl: sext(field(23, 14), 14) as i16,
            refl: sext(field(37, 14), 14) as i16,
            flags: field(51, 4) as u8,
            dev: sext(field(55, 9), 9) as i16,
        }
    }
}

/// A shot counter in LSB of `time_unit`, truncated to 32 bits (hr: fraction dropped).
fn ticks32(systime: u64, hr: bool) -> u32 {
    if hr {
        (systime >> 16) as u32
    } else {
        systime as u32
    }
}

#[cfg(test)]
mod fast_decode_tests {
    use super::*;

    /// The byte-wise element decoders agree with the bit-field layouts on every bit pattern
    /// of a field (each element word walks through patterns that set every field's sign bit).
    #[test]
    fn element_decoders_match_the_layouts() {
        for hr in [false, true] {
            let mut payload = vec![0u8; 8];
            let mut x = 0x9E37_79B9_7F4A_7C15u64;
            for _ in 0..300 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                payload.extend_from_slice(&x.to_le_bytes());
            }
            let mut got = Vec::new();
            decode_shot_deltas(hr, &payload, &mut got);
            let n = shot_frame_len(hr, &payload);
            let want: Vec<ShotDelta> = (0..n)
                .map(|k| shot_frame_delta(hr, &payload, k).unwrap())
                .collect();
            assert_eq!(got, want);
            for (k, c) in payload.chunks_exact(8).enumerate() {
                let w = u64::from_le_bytes(c.try_into().unwrap());
                assert_eq!(
                    Some(echo_delta_of(hr, w)),
                    echo_frame_delta(hr, &payload, k)
                );
            }
        }
    }
}
