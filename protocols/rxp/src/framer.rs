//! The RXP stream framer: 32-bit words, markers, escapes, short ids, resynchronisation.
//!
//! A packet starts at a marker word `0xFFFFFFxx` (`xx != 0`) and runs until the next marker, so a
//! variable-length packet is complete only when the next marker arrives ([`RxpFramer::decode`]
//! returns `Ok(None)` until then) or at the end of the stream ([`RxpFramer::decode_eof`]).
//! Packets whose layout has a fixed length ([`PacketId::fixed_payload_words`]) are complete as
//! soon as that many payload words are in. The payload handed out is un-escaped and, when it held
//! no escape, shares the input buffer's memory (no copy); escapes are removed in place.
//!
//! Resynchronisation: after garbage, an error or a fixed-length packet, the next marker is
//! looked for at every byte offset and must be plausible (a short id the header defined, void,
//! crc32, or a long id with a sensible id word), so a stream that is not word-aligned or has
//! stray bytes between packets recovers at the next packet. Word-aligned bytes after a
//! variable-length packet cannot be told from its payload (RXP has no length field): they stay
//! in that packet, whose typed decode ignores tails.

use bytes::{Buf, Bytes, BytesMut};

use crate::error::FrameError;
use crate::id::PacketId;

/// The 16-byte stream preamble: word 0x00000010, word 0x0B000000, ASCII `RieglLMS`.
pub const PREAMBLE: [u8; 16] = [
    0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0B, b'R', b'i', b'e', b'g', b'l', b'L', b'M', b'S',
];

/// Default cap on one packet's un-escaped payload, in bytes (the largest packet in the sample
/// stream is a 3,972-byte calibration table).
pub const DEFAULT_MAX_PAYLOAD_LEN: usize = 256 * 1024;

/// Payload word `0xFFFFFF00`: the next word is the complement of an original marker-like word.
pub const ESCAPE_WORD: u32 = 0xFFFF_FF00;

/// Slots of the framer's long-id cache.
const LONG_CACHE: usize = 32;

/// Marker low byte of a long-id packet (the id word follows the marker).
pub const MARKER_LONG_ID: u8 = 0xFF;
/// Marker low byte of the hard-wired `void_data` packet.
pub const MARKER_VOID: u8 = 0xFE;
/// Marker low byte of the hard-wired `crc32_check` packet.
pub const MARKER_CRC32: u8 = 0xFD;
/// Highest short id a marker can carry (short ids are 1..=252).
pub const MAX_SHORT_ID: u8 = 0xFC;

/// Whether `word` starts a packet (upper 24 bits set, low byte not the escape 0).
#[inline]
pub fn is_marker(word: u32) -> bool {
    word & ESCAPE_WORD == ESCAPE_WORD && word & 0xFF != 0
}

/// One framed packet borrowed from the caller's buffer (or, when it held escapes, from the
/// framer's scratch space): [`RxpFramer::decode_slice`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PacketRef<'a> {
    /// Packet id (short ids already resolved through the header's table).
    pub id: PacketId,
    /// Un-escaped payload, a whole number of 32-bit little-endian words.
    pub payload: &'a [u8],
    /// Stream byte offset of the packet's marker word (preamble included).
    pub offset: u64,
}

/// The bytes the framer works on: a `BytesMut` it consumes, or a borrowed slice with a read
/// position (the zero-copy path). Static dispatch: the framer is generic over it.
trait Input {
    /// The bytes not consumed yet.
    fn bytes(&self) -> &[u8];
    /// Consumes `n` bytes from the front.
    fn advance(&mut self, n: usize);
}

impl Input for BytesMut {
    #[inline]
    fn bytes(&self) -> &[u8] {
        self
    }
    #[inline]
    fn advance(&mut self, n: usize) {
        Buf::advance(self, n);
    }
}

/// A borrowed slice read from `pos` on.
struct SliceInput<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Input for SliceInput<'_> {
    #[inline]
    fn bytes(&self) -> &[u8] {
        &self.data[self.pos..]
    }
    #[inline]
    fn advance(&mut self, n: usize) {
        self.pos += n;
    }
}

/// A packet found at the front of the input, not consumed yet.
#[derive(Debug, Clone, Copy)]
struct Span {
    id: PacketId,
    header_len: usize,
    /// Marker + escaped payload, bytes.
    len: usize,
    escapes: usize,
    /// Bytes after the packet to drop with it (a partial word at the end of the stream).
    tail: usize,
}

/// A packet the fused path frames in one step ([`RxpFramer::hot_front`]), not consumed yet.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HotSpan {
    /// Packet id.
    pub(crate) id: PacketId,
    /// Marker (+ long id word), bytes.
    pub(crate) header_len: usize,
    /// Marker + payload, bytes (the payload holds no escape).
    pub(crate) len: usize,
    /// Whether it ended at the next aligned marker (variable length).
    pub(crate) at_marker: bool,
}

/// What the framer knows of a short id: the id and its payload limits (cached here so that a
/// packet costs no table search).
#[derive(Debug, Clone, Copy)]
struct ShortEntry {
    id: PacketId,
    fixed: Option<usize>,
    max_words: Option<usize>,
}

impl ShortEntry {
    fn of(id: PacketId) -> Self {
        Self {
            id,
            fixed: id.fixed_payload_words(),
            max_words: id.max_payload_words(),
        }
    }
}

/// One framed packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawPacket {
    /// Packet id (short ids already resolved through the header's table).
    pub id: PacketId,
    /// Un-escaped payload, a whole number of 32-bit little-endian words.
    pub payload: Bytes,
    /// Stream byte offset of the packet's marker word (preamble included).
    pub offset: u64,
}

/// What the framer skipped, by cause. All counters only grow.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Packets handed out.
    pub packets: u64,
    /// Whether the stream began with the preamble.
    pub preamble: bool,
    /// Escape pairs replaced by their original word.
    pub escapes: u64,
    /// Bytes skipped while looking for a marker (garbage, misaligned data, bytes after a
    /// fixed-length packet, a partial preamble).
    pub garbage_bytes: u64,
    /// Packets dropped because of a bad escape ([`FrameError::BadEscape`]).
    pub bad_escapes: u64,
    /// Bytes dropped with those packets (up to and including the bad pair).
    pub bad_escape_bytes: u64,
    /// Packets dropped for exceeding the payload cap ([`FrameError::PayloadTooLong`]).
    pub oversized: u64,
    /// Long-id markers with an invalid id word ([`FrameError::BadLongId`]).
    pub bad_long_ids: u64,
    /// Packets with a short id that no header table defines (skipped silently).
    pub unresolved_short_ids: u64,
    /// 1..=3 bytes at the end of the stream that did not make a whole word.
    pub truncated_tail_bytes: u64,
    /// Bytes of the packets handed out (markers, ids, escaped payloads) and of the preamble.
    pub packet_bytes: u64,
    /// Bytes dropped without a packet besides garbage, bad escapes and tails: the marker of
    /// an oversized packet or of a bad long id, and packets of an unresolved short id.
    pub skipped_bytes: u64,
}

/// A counter of a stream decoded in two ranges: `earlier`'s count, plus what the later
/// range's decoder counted (`now`) since it began its range (`then`).
#[inline]
pub fn joined_count(earlier: u64, now: u64, then: u64) -> u64 {
    earlier + now.saturating_sub(then)
}

impl FramerStats {
    /// `earlier + (later - base)`: the counters of a stream decoded in two ranges, `later`
    /// having counted `base` before its own range began. `preamble` is the earlier range's.
    pub fn joined(earlier: &Self, later: &Self, base: &Self) -> Self {
        // Destructured whole, so that a new counter cannot be left out.
        let Self {
            packets,
            preamble: _,
            escapes,
            garbage_bytes,
            bad_escapes,
            bad_escape_bytes,
            oversized,
            bad_long_ids,
            unresolved_short_ids,
            truncated_tail_bytes,
            packet_bytes,
            skipped_bytes,
        } = later;
        let since = |now: u64, then: u64, before: u64| joined_count(before, now, then);
        Self {
            packets: since(*packets, base.packets, earlier.packets),
            preamble: earlier.preamble,
            escapes: since(*escapes, base.escapes, earlier.escapes),
            garbage_bytes: since(*garbage_bytes, base.garbage_bytes, earlier.garbage_bytes),
            bad_escapes: since(*bad_escapes, base.bad_escapes, earlier.bad_escapes),
            bad_escape_bytes: since(
                *bad_escape_bytes,
                base.bad_escape_bytes,
                earlier.bad_escape_bytes,
            ),
            oversized: since(*oversized, base.oversized, earlier.oversized),
            bad_long_ids: since(*bad_long_ids, base.bad_long_ids, earlier.bad_long_ids),
            unresolved_short_ids: since(
                *unresolved_short_ids,
                base.unresolved_short_ids,
                earlier.unresolved_short_ids,
            ),
            truncated_tail_bytes: since(
                *truncated_tail_bytes,
                base.truncated_tail_bytes,
                earlier.truncated_tail_bytes,
            ),
            packet_bytes: since(*packet_bytes, base.packet_bytes, earlier.packet_bytes),
            skipped_bytes: since(*skipped_bytes, base.skipped_bytes, earlier.skipped_bytes),
        }
    }

    /// Every byte consumed that is not in [`FramerStats::packet_bytes`]: garbage, bad-escape
    /// packets, skipped markers and packets, truncated tails. With `packet_bytes` it sums to
    /// [`RxpFramer::stream_offset`].
    pub fn discarded_bytes(&self) -> u64 {
        self.garbage_bytes + self.bad_escape_bytes + self.skipped_bytes + self.truncated_tail_bytes
    }
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    id: Option<PacketId>,
    header_len: usize,
    /// Offset in the buffer of the next word to scan.
    scan: usize,
    /// Un-escaped payload words so far.
    words: usize,
    escapes: usize,
    fixed: Option<usize>,
    /// Payload cap for this packet, bytes.
    max_len: usize,
}

#[derive(Debug, Clone, Copy)]
enum State {
    /// Stream start: a preamble may come.
    Start,
    /// At a packet boundary. `synced`: the previous packet ended at an aligned marker, so
    /// `buf[0..4]` is one; otherwise look for a plausible marker at any byte offset.
    Hunting { synced: bool },
    /// Inside a packet, scanning word-aligned for its end.
    InPacket(Pending),
}

/// Sans-IO RXP framer. Feed it bytes through a `BytesMut`; it consumes what it frames.
#[derive(Debug, Clone)]
pub struct RxpFramer {
    state: State,
    short_ids: [Option<ShortEntry>; MAX_SHORT_ID as usize],
    /// Entries of long ids met so far, direct-mapped (a stream repeats a few ids).
    long_ids: [Option<ShortEntry>; LONG_CACHE],
    /// Number of short ids defined so far by `header` (+ `header_ext`).
    short_id_count: usize,
    max_payload_len: usize,
    /// Stream offset of `buf[0]`.
    consumed: u64,
    /// Whether the hunt for a marker has skipped bytes since the last packet (in earlier
    /// calls: the bytes given now start past garbage, whatever the read sizes were).
    past_garbage: bool,
    stats: FramerStats,
    /// Un-escaped payload of the last escaped packet handed out by the slice path.
    scratch: Vec<u8>,
}

impl Default for RxpFramer {
    fn default() -> Self {
        Self::new()
    }
}

impl RxpFramer {
    /// A framer at the start of a stream, with [`DEFAULT_MAX_PAYLOAD_LEN`].
    pub fn new() -> Self {
        Self {
            state: State::Start,
            short_ids: [None; MAX_SHORT_ID as usize],
            long_ids: [None; LONG_CACHE],
            short_id_count: 0,
            max_payload_len: DEFAULT_MAX_PAYLOAD_LEN,
            consumed: 0,
            past_garbage: false,
            stats: FramerStats::default(),
            scratch: Vec::new(),
        }
    }

    /// Sets the cap on one packet's un-escaped payload, in bytes.
    pub fn with_max_payload_len(mut self, max: usize) -> Self {
        self.max_payload_len = max;
        self
    }

    /// Counters of what was framed and skipped.
    pub fn stats(&self) -> &FramerStats {
        &self.stats
    }

    /// The id short id `short` (1..=252) stands for, per the last `header` (+ `header_ext`).
    pub fn short_id(&self, short: u8) -> Option<PacketId> {
        self.short_entry(short).map(|e| e.id)
    }

    /// The entry of a long id (cached: the id table is searched once per id and slot).
    #[inline]
    fn long_entry(&mut self, id: PacketId) -> ShortEntry {
        let slot = (usize::from(id.main) * 7 + usize::from(id.sub)) % LONG_CACHE;
        match self.long_ids[slot] {
            Some(e) if e.id == id => e,
            _ => {
                let e = ShortEntry::of(id);
                self.long_ids[slot] = Some(e);
                e
            }
        }
    }

    #[inline]
    fn short_entry(&self, short: u8) -> Option<ShortEntry> {
        let i = usize::from(short).checked_sub(1)?;
        self.short_ids.get(i).copied().flatten()
    }

    /// Stream byte offset of the first byte still in the caller's buffer.
    pub fn stream_offset(&self) -> u64 {
        self.consumed
    }

    /// Continues at stream offset `offset` of a stream whose bytes between the last ones
    /// framed and `offset` this framer is not given (a byte range of a file decoded on its
    /// own): the next byte is taken as at `offset`, and a marker is hunted for at any byte
    /// offset from there. The id tables and the counters are kept.
    pub fn resume_at(&mut self, offset: u64) {
        self.state = State::Hunting { synced: false };
        self.past_garbage = false;
        self.consumed = offset;
    }

    /// What decides how this framer frames the bytes that follow, as text to compare: the
    /// state, stream offset, id table and cap, without the counters (they only grow) and the
    /// long-id cache and un-escape scratch (they change no result). Two framers with the same
    /// continuation frame the same later bytes into the same packets.
    pub fn continuation(&self) -> String {
        let mut f = self.clone();
        f.stats = FramerStats::default();
        f.long_ids = [None; LONG_CACHE];
        f.scratch = Vec::new();
        format!("{f:?}")
    }

    /// Takes the counters of a framer that decoded the stream up to where this one's own
    /// range began: this one's become `earlier + (this one's - base)`, `base` being this one's
    /// counters at that point (what it counted before its range is dropped).
    pub fn join_stats(&mut self, earlier: &FramerStats, base: &FramerStats) {
        self.stats = FramerStats::joined(earlier, &self.stats, base);
    }

    /// Frames the next packet. `Ok(None)`: need more bytes (everything useful is kept in `buf`).
    /// `Err`: something was rejected and skipped; the error is not fatal, call again.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<RawPacket>, FrameError> {
        match self.frame(buf)? {
            Some(span) => Ok(Some(self.cut(buf, span))),
            None => Ok(None),
        }
    }

    /// Like [`RxpFramer::decode`], for when the stream has ended: the packet still open is
    /// complete at the last whole word. Returns `Ok(None)` once everything is drained (any
    /// left-over bytes are counted and cleared).
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<RawPacket>, FrameError> {
        match self.frame_eof(buf)? {
            Some(span) => Ok(Some(self.cut(buf, span))),
            None => Ok(None),
        }
    }

    /// The zero-copy form of [`RxpFramer::decode`]: frames the next packet from
    /// `data[*pos..]`, which must start at [`RxpFramer::stream_offset`] (the bytes after those
    /// consumed by earlier calls), and moves `*pos` past what it consumed. The payload borrows
    /// `data` (or, for a packet that held escapes, the framer's scratch space, reused). Same
    /// results, errors and statistics as `decode`: `Ok(None)` = need more bytes; keep
    /// `data[*pos..]` and append to it.
    pub fn decode_slice<'a>(
        &'a mut self,
        data: &'a [u8],
        pos: &mut usize,
    ) -> Result<Option<PacketRef<'a>>, FrameError> {
        let mut input = SliceInput { data, pos: *pos };
        let r = self.frame(&mut input);
        *pos = input.pos;
        match r? {
            Some(span) => Ok(Some(self.cut_slice(data, pos, span))),
            None => Ok(None),
        }
    }

    /// The zero-copy form of [`RxpFramer::decode_eof`] (see [`RxpFramer::decode_slice`]).
    pub fn decode_slice_eof<'a>(
        &'a mut self,
        data: &'a [u8],
        pos: &mut usize,
    ) -> Result<Option<PacketRef<'a>>, FrameError> {
        let mut input = SliceInput { data, pos: *pos };
        let r = self.frame_eof(&mut input);
        *pos = input.pos;
        match r? {
            Some(span) => Ok(Some(self.cut_slice(data, pos, span))),
            None => Ok(None),
        }
    }

    /// Cuts `span` out of `buf`, un-escapes it and updates the id table.
    fn cut(&mut self, buf: &mut BytesMut, span: Span) -> RawPacket {
        let offset = self.consumed;
        let mut raw = buf.split_to(span.len);
        self.consumed += span.len as u64;
        self.stats.packet_bytes += span.len as u64;
        Buf::advance(&mut raw, span.header_len);
        if span.tail > 0 {
            self.consume(buf, span.tail);
        }
        if span.escapes > 0 {
            unescape_in_place(&mut raw);
        }
        let payload = raw.freeze();
        self.framed(span, &payload);
        RawPacket {
            id: span.id,
            payload,
            offset,
        }
    }

    /// Like [`RxpFramer::cut`], borrowing the payload.
    fn cut_slice<'a>(&'a mut self, data: &'a [u8], pos: &mut usize, span: Span) -> PacketRef<'a> {
        let offset = self.consumed;
        let raw = &data[*pos + span.header_len..*pos + span.len];
        *pos += span.len + span.tail;
        self.consumed += (span.len + span.tail) as u64;
        self.stats.packet_bytes += span.len as u64;
        if span.escapes > 0 {
            self.scratch.clear();
            self.scratch.extend_from_slice(raw);
            unescape_vec(&mut self.scratch);
            let mut scratch = std::mem::take(&mut self.scratch);
            self.framed(span, &scratch);
            std::mem::swap(&mut self.scratch, &mut scratch);
            return PacketRef {
                id: span.id,
                payload: &self.scratch,
                offset,
            };
        }
        self.framed(span, raw);
        PacketRef {
            id: span.id,
            payload: raw,
            offset,
        }
    }

    /// Statistics and the short-id table for a packet handed out.
    fn framed(&mut self, span: Span, payload: &[u8]) {
        self.stats.escapes += span.escapes as u64;
        if span.id == PacketId::HEADER {
            self.short_id_count = 0;
            self.short_ids = [None; MAX_SHORT_ID as usize];
            self.add_short_ids(payload.get(48..).unwrap_or(&[]));
        } else if span.id == PacketId::HEADER_EXT {
            self.add_short_ids(payload);
        }
        self.stats.packets += 1;
    }

    /// Finds the next packet at the front of `buf` (consuming what comes before it).
    #[inline]
    fn frame<I: Input>(&mut self, buf: &mut I) -> Result<Option<Span>, FrameError> {
        if let Some(span) = self.fixed_at_front(buf.bytes()) {
            return Ok(Some(span));
        }
        self.frame_slow(buf)
    }

    /// The marker at offset 0 of `b` that the hunt would accept (a plausible long id, or a
    /// defined short id): its id's entry and the header length, bytes.
    #[inline]
    fn marker_at_front(&mut self, b: &[u8]) -> Option<(ShortEntry, usize)> {
        // Right after skipped bytes the hunt reads `xx FF FF FF FF id` as a stray byte before a
        // long marker, not as the short marker `xx` (`find_plausible_marker`): its call.
        if self.past_garbage {
            return None;
        }
        // A marker word is the bytes `xx FF FF FF`.
        let [m0, m1, m2, m3, i0, i1, i2, i3, ..] = *b else {
            return None;
        };
        if m1 & m2 & m3 != 0xFF {
            return None;
        }
        if m0 == MARKER_LONG_ID {
            // `plausible_long_id`, inline.
            let word = u32::from_le_bytes([i0, i1, i2, i3]);
            let (main, sub) = (word >> 16, word & 0xFFFF);
            if word & ESCAPE_WORD == ESCAPE_WORD || main == 0 || main == 0xFFFF || sub >= 0xFF {
                return None;
            }
            Some((self.long_entry(PacketId::from_word(word)), 8))
        } else if m0 != 0 && m0 <= MAX_SHORT_ID {
            Some((self.short_entry(m0)?, 4))
        } else {
            None
        }
    }

    /// The common case in one step: at a packet boundary, a marker the hunt would accept at
    /// offset 0 (a plausible long id or a defined short id) of a fixed-length packet whose
    /// payload is all there and holds no marker-like word. The state machine of
    /// [`RxpFramer::frame_slow`] gives the same span for it.
    #[inline]
    fn fixed_at_front(&mut self, b: &[u8]) -> Option<Span> {
        if !matches!(self.state, State::Hunting { .. }) {
            return None;
        }
        let (entry, header_len) = self.marker_at_front(b)?;
        let words = entry.fixed?;
        let end = header_len + 4 * words;
        if 4 * words > self.max_payload_len {
            return None;
        }
        let payload = b.get(header_len..end)?;
        // No marker-like word (`.. FF FF FF`) in the payload.
        if payload.chunks_exact(4).any(|w| w[1] & w[2] & w[3] == 0xFF) {
            return None;
        }
        self.state = State::Hunting { synced: false };
        Some(Span {
            id: entry.id,
            header_len,
            len: end,
            escapes: 0,
            tail: 0,
        })
    }

    /// The fused path's framing step ([`crate::fused`]): what [`RxpFramer::fixed_at_front`]
    /// takes, and also a variable-length packet at a plausible marker at offset 0 whose payload
    /// holds no escape and ends at an aligned marker within its cap, all in `b`. The state
    /// machine gives the same packet for both (a variable-length packet is complete at the
    /// next marker, and the framer is then synced). Changes nothing but the long-id cache:
    /// [`RxpFramer::hot_commit`] consumes it.
    #[inline]
    pub(crate) fn hot_front(&mut self, b: &[u8]) -> Option<HotSpan> {
        if !matches!(self.state, State::Hunting { .. }) {
            return None;
        }
        let (entry, header_len) = self.marker_at_front(b)?;
        let rest = b.get(header_len..)?;
        if let Some(words) = entry.fixed {
            if 4 * words > self.max_payload_len {
                return None;
            }
            let payload = rest.get(..4 * words)?;
            // No marker-like word (`.. FF FF FF`) in the payload.
            if payload.chunks_exact(4).any(|w| w[1] & w[2] & w[3] == 0xFF) {
                return None;
            }
            return Some(HotSpan {
                id: entry.id,
                header_len,
                len: header_len + 4 * words,
                at_marker: false,
            });
        }
        let max_len = entry
            .max_words
            .map_or(self.max_payload_len, |w| (4 * w).min(self.max_payload_len));
        // The packet ends at the first marker-like word: a marker within the cap completes it;
        // an escape, the cap or the end of `b` leave it to the state machine.
        let scan = rest
            .len()
            .min((max_len / 4).saturating_add(1).saturating_mul(4));
        let words = rest[..scan]
            .chunks_exact(4)
            .position(|w| w[1] & w[2] & w[3] == 0xFF)?;
        if rest[4 * words] == 0 {
            return None;
        }
        Some(HotSpan {
            id: entry.id,
            header_len,
            len: header_len + 4 * words,
            at_marker: true,
        })
    }

    /// Consumes a packet [`RxpFramer::hot_front`] found (the statistics of handing it out).
    #[inline]
    pub(crate) fn hot_commit(&mut self, span: HotSpan) {
        self.state = State::Hunting {
            synced: span.at_marker,
        };
        self.consumed += span.len as u64;
        self.stats.packet_bytes += span.len as u64;
        self.stats.packets += 1;
    }

    fn frame_slow<I: Input>(&mut self, buf: &mut I) -> Result<Option<Span>, FrameError> {
        loop {
            match self.state {
                State::Start => {
                    let b = buf.bytes();
                    let n = b.len().min(PREAMBLE.len());
                    if b[..n] != PREAMBLE[..n] {
                        self.state = State::Hunting { synced: false };
                    } else if n < PREAMBLE.len() {
                        return Ok(None);
                    } else {
                        self.consume(buf, PREAMBLE.len());
                        self.stats.preamble = true;
                        self.stats.packet_bytes += PREAMBLE.len() as u64;
                        self.state = State::Hunting { synced: false };
                    }
                }
                State::Hunting { synced: true } => {
                    if buf.bytes().len() < 4 {
                        return Ok(None);
                    }
                    if !self.begin_packet(buf)? {
                        return Ok(None);
                    }
                }
                State::Hunting { synced: false } => match self.find_plausible_marker(buf.bytes()) {
                    Hunt::Found(p) => {
                        self.skip_garbage(buf, p);
                        self.past_garbage = false;
                        if !self.begin_packet(buf)? {
                            return Ok(None);
                        }
                    }
                    Hunt::NeedMore(p) => {
                        self.skip_garbage(buf, p);
                        // The next call's bytes start past what was skipped.
                        self.past_garbage |= p > 0;
                        return Ok(None);
                    }
                },
                State::InPacket(mut p) => {
                    let result = self.scan_packet(buf, &mut p);
                    match result {
                        Scan::NeedMore => {
                            self.state = State::InPacket(p);
                            return Ok(None);
                        }
                        Scan::Complete { at_marker } => {
                            self.state = State::Hunting { synced: at_marker };
                            if let Some(span) = self.complete(buf, &p) {
                                return Ok(Some(span));
                            }
                        }
                        Scan::Failed(e) => return Err(e),
                    }
                }
            }
        }
    }

    /// [`RxpFramer::frame`] at the end of the stream.
    fn frame_eof<I: Input>(&mut self, buf: &mut I) -> Result<Option<Span>, FrameError> {
        if let Some(span) = self.frame(buf)? {
            return Ok(Some(span));
        }
        let len = buf.bytes().len();
        match self.state {
            State::InPacket(p) => {
                self.state = State::Hunting { synced: false };
                if len >= p.scan + 4 {
                    // Only an escape word can stop the scan with a whole word left.
                    let offset = self.consumed + p.scan as u64;
                    let id = p.id;
                    self.stats.bad_escapes += 1;
                    self.stats.bad_escape_bytes += len as u64;
                    self.consume(buf, len);
                    return Err(FrameError::BadEscape {
                        id,
                        offset,
                        next: None,
                    });
                }
                let tail = len - p.scan;
                self.stats.truncated_tail_bytes += tail as u64;
                match self.complete(buf, &p) {
                    // The tail sits behind the packet's bytes: dropped after the cut.
                    Some(span) => Ok(Some(Span { tail, ..span })),
                    None => {
                        self.consume(buf, tail);
                        Ok(None)
                    }
                }
            }
            State::Start | State::Hunting { .. } => {
                self.skip_garbage(buf, len);
                self.state = State::Hunting { synced: false };
                Ok(None)
            }
        }
    }

    /// Looks for a marker at any byte offset that is plausible out of sync: a short id the
    /// table defines, void, crc32, or a long id whose id word is not marker-like and has
    /// `main` not 0 or 0xFFFF and `sub` < 0xFF (so `xx FF FF FF FF id` resolves to the long
    /// marker, not to a short id `xx`).
    fn find_plausible_marker(&self, buf: &[u8]) -> Hunt {
        let mut p = 0;
        while p + 4 <= buf.len() {
            let w = &buf[p..p + 4];
            if w[0] != 0 && w[1] == 0xFF && w[2] == 0xFF && w[3] == 0xFF {
                let plausible = match w[0] {
                    MARKER_LONG_ID => match plausible_long_id(buf, p) {
                        Some(ok) => ok,
                        None => return Hunt::NeedMore(p),
                    },
                    MARKER_VOID | MARKER_CRC32 => true,
                    short => self.short_id(short).is_some(),
                };
                if plausible {
                    // Past garbage, `xx FF FF FF FF id` is more likely a stray byte before a
                    // long marker than a short marker whose payload starts with 0xFF.
                    if (p > 0 || self.past_garbage) && w[0] != MARKER_LONG_ID {
                        match buf.get(p + 4) {
                            None => return Hunt::NeedMore(p),
                            Some(0xFF) => match plausible_long_id(buf, p + 1) {
                                None => return Hunt::NeedMore(p),
                                Some(true) => return Hunt::Found(p + 1),
                                Some(false) => {}
                            },
                            Some(_) => {}
                        }
                    }
                    return Hunt::Found(p);
                }
            }
            p += 1;
        }
        // Keep the last 3 bytes: they may be the start of a marker.
        Hunt::NeedMore(buf.len().saturating_sub(3))
    }

    #[inline]
    fn consume<I: Input>(&mut self, buf: &mut I, n: usize) {
        buf.advance(n);
        self.consumed += n as u64;
    }

    fn skip_garbage<I: Input>(&mut self, buf: &mut I, n: usize) {
        self.stats.garbage_bytes += n as u64;
        self.consume(buf, n);
    }

    /// `buf[0..4]` is a marker: reads the id and opens the packet. `Ok(false)`: need more bytes.
    #[inline]
    fn begin_packet<I: Input>(&mut self, buf: &mut I) -> Result<bool, FrameError> {
        let b = buf.bytes();
        let (entry, header_len) = match b[0] {
            MARKER_LONG_ID => {
                if b.len() < 8 {
                    return Ok(false);
                }
                let word = word_at(b, 4);
                if word & ESCAPE_WORD == ESCAPE_WORD {
                    let offset = self.consumed;
                    self.stats.bad_long_ids += 1;
                    self.stats.skipped_bytes += 4;
                    self.consume(buf, 4);
                    self.state = State::Hunting { synced: false };
                    return Err(FrameError::BadLongId { offset, word });
                }
                (Some(self.long_entry(PacketId::from_word(word))), 8)
            }
            MARKER_VOID => (Some(ShortEntry::of(PacketId::VOID_DATA)), 4),
            MARKER_CRC32 => (Some(ShortEntry::of(PacketId::CRC32_CHECK)), 4),
            short => (self.short_entry(short), 4),
        };
        self.state = State::InPacket(Pending {
            id: entry.map(|e| e.id),
            header_len,
            scan: header_len,
            words: 0,
            escapes: 0,
            fixed: entry.and_then(|e| e.fixed),
            max_len: entry
                .and_then(|e| e.max_words)
                .map_or(self.max_payload_len, |w| (4 * w).min(self.max_payload_len)),
        });
        Ok(true)
    }

    #[inline]
    fn scan_packet<I: Input>(&mut self, buf: &mut I, p: &mut Pending) -> Scan {
        // Fast over plain payload words (neither marker nor escape), as far as neither the
        // fixed length nor the cap can be reached; the loop below does the rest.
        let b = buf.bytes();
        let limit = p.fixed.unwrap_or(usize::MAX).min(p.max_len / 4);
        while p.words < limit && p.scan + 4 <= b.len() {
            if word_at(b, p.scan) & ESCAPE_WORD == ESCAPE_WORD {
                break;
            }
            p.scan += 4;
            p.words += 1;
        }
        loop {
            let b = buf.bytes();
            if p.fixed == Some(p.words) {
                return Scan::Complete { at_marker: false };
            }
            if p.scan + 4 > b.len() {
                return Scan::NeedMore;
            }
            let word = word_at(b, p.scan);
            if is_marker(word) {
                return Scan::Complete { at_marker: true };
            }
            if word == ESCAPE_WORD {
                if p.scan + 8 > b.len() {
                    return Scan::NeedMore;
                }
                let next = word_at(b, p.scan + 4);
                if next > 0xFF {
                    let offset = self.consumed + p.scan as u64;
                    let id = p.id;
                    self.stats.bad_escapes += 1;
                    self.stats.bad_escape_bytes += (p.scan + 8) as u64;
                    self.consume(buf, p.scan + 8);
                    // The escape may be a symptom of misalignment: hunt at any offset.
                    self.state = State::Hunting { synced: false };
                    return Scan::Failed(FrameError::BadEscape {
                        id,
                        offset,
                        next: Some(next),
                    });
                }
                p.escapes += 1;
                p.scan += 8;
            } else {
                p.scan += 4;
            }
            p.words += 1;
            if p.words * 4 > p.max_len {
                let offset = self.consumed;
                let id = p.id;
                self.stats.oversized += 1;
                self.stats.skipped_bytes += 4;
                // Skip only the marker: the rest may hold misaligned packets.
                self.consume(buf, 4);
                self.state = State::Hunting { synced: false };
                return Scan::Failed(FrameError::PayloadTooLong {
                    id,
                    offset,
                    max: p.max_len,
                });
            }
        }
    }

    /// The scanned packet as a span; an unresolved short id is consumed and counted instead.
    fn complete<I: Input>(&mut self, buf: &mut I, p: &Pending) -> Option<Span> {
        let Some(id) = p.id else {
            self.stats.skipped_bytes += p.scan as u64;
            self.consume(buf, p.scan);
            self.stats.escapes += p.escapes as u64;
            self.stats.unresolved_short_ids += 1;
            return None;
        };
        Some(Span {
            id,
            header_len: p.header_len,
            len: p.scan,
            escapes: p.escapes,
            tail: 0,
        })
    }

    fn add_short_ids(&mut self, table: &[u8]) {
        for entry in table.chunks_exact(4) {
            let Some(slot) = self.short_ids.get_mut(self.short_id_count) else {
                return;
            };
            let word = u32::from_le_bytes([entry[0], entry[1], entry[2], entry[3]]);
            *slot = Some(ShortEntry::of(PacketId::from_word(word)));
            self.short_id_count += 1;
        }
    }
}

enum Scan {
    NeedMore,
    /// `at_marker`: ended because the next aligned word is a marker.
    Complete {
        at_marker: bool,
    },
    Failed(FrameError),
}

enum Hunt {
    /// A plausible marker starts at this offset.
    Found(usize),
    /// None before this offset; the rest may still start one.
    NeedMore(usize),
}

/// Whether a long marker at `p` has a plausible id word (`None`: not all bytes there yet).
fn plausible_long_id(buf: &[u8], p: usize) -> Option<bool> {
    if p + 8 > buf.len() {
        return None;
    }
    let id = word_at(buf, p + 4);
    let (main, sub) = (id >> 16, id & 0xFFFF);
    Some(id & ESCAPE_WORD != ESCAPE_WORD && main != 0 && main != 0xFFFF && sub < 0xFF)
}

#[inline]
fn word_at(buf: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([buf[at], buf[at + 1], buf[at + 2], buf[at + 3]])
}

/// [`unescape_in_place`] over a `Vec`.
fn unescape_vec(raw: &mut Vec<u8>) {
    let n = unescape_words(raw);
    raw.truncate(n);
}

/// Replaces each escape pair `0xFFFFFF00, ~W` by `W`, compacting the words in place.
fn unescape_in_place(raw: &mut BytesMut) {
    let n = unescape_words(raw);
    raw.truncate(n);
}

/// Compacts the words of `raw` in place, escape pairs replaced; returns the new length.
fn unescape_words(raw: &mut [u8]) -> usize {
    let mut read = 0;
    let mut write = 0;
    while read + 4 <= raw.len() {
        let mut word = word_at(raw, read);
        read += 4;
        if word == ESCAPE_WORD && read + 4 <= raw.len() {
            word = !word_at(raw, read);
            read += 4;
        }
        raw[write..write + 4].copy_from_slice(&word.to_le_bytes());
        write += 4;
    }
    write
}
