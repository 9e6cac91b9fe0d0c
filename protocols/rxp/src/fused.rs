//! The fused hot loop: frame, decode and assemble the packets that make up almost all of a
//! scan (plain `laser_shot_2angles*` 10/x, 67/0 and `echo` 42/0; packed shot and echo keys and
//! frames 45-48/0, 63-66/0) in one pass over a borrowed buffer, the echoes handed straight to a
//! [`HotSink`] (no [`crate::Measurement`] queue, no `Result<Option<_>>` per packet).
//!
//! [`decode_hot`] stops, consuming nothing more, at the first packet it does not take: any other
//! id, a payload that holds an escape, a packet not all in the buffer (a variable-length one
//! needs its next marker), one over its cap or one that would fail to decode, and whenever the
//! assembler holds events back (a plain shot with events deferred behind it). The caller then
//! goes on with the general path ([`crate::RxpFramer::decode_slice`] +
//! [`crate::MeasurementAssembler::push_ref`]), which gives the same packets, echoes, events and
//! statistics for the same bytes: the framing step is the general one's for the packets it
//! takes, and the assembly is the same code with another output.

use std::collections::VecDeque;

use crate::assembler::{hot_whole, EchoOut, MeasurementAssembler};
use crate::framer::{HotSpan, RxpFramer};
use crate::id::PacketId;
use crate::measurement::{Echo, Measurement};

/// Receives what [`decode_hot`] produces, in stream order.
pub trait HotSink {
    /// `n` packets of `id` were framed. Counts of the run's fixed-length packets are handed
    /// over at its end (before [`decode_hot`] returns), the others' before their echoes.
    fn packets(&mut self, id: PacketId, n: u64);
    /// An assembled echo, as [`crate::Measurement::Echo`] would carry it.
    fn echo(&mut self, echo: &Echo);
}

/// What one [`decode_hot`] call did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HotRun {
    /// Packets framed and assembled.
    pub packets: u64,
    /// Whether the run ended right after a packet that raised one of the assembler's
    /// inconsistency counters (echoes without shot, missing echoes, orphan frames).
    pub inconsistent: bool,
}

/// Frames and assembles hot packets from `data[*pos..]` (which must start at the framer's
/// stream offset, as for [`RxpFramer::decode_slice`]) into `sink`, moving `*pos` past them. Stops
/// at the first packet it does not take (see the module documentation) or right after one that
/// raised an inconsistency counter, so that a caller reporting those sees them at the same
/// packet as on the general path.
pub fn decode_hot<S: HotSink>(
    framer: &mut RxpFramer,
    assembler: &mut MeasurementAssembler,
    data: &[u8],
    pos: &mut usize,
    sink: &mut S,
) -> HotRun {
    let mut run = HotRun::default();
    if !assembler.quiet() {
        return run;
    }
    let bad = assembler.stats().inconsistencies();
    let mut out = ToSink(sink);
    let mut forms = Forms::default();
    while let Some(b) = data.get(*pos..) {
        let (span, slot) = match forms.find(b) {
            Some(slot) => {
                let span = forms.spans[slot];
                // What `hot_front` checks of a fixed-length packet besides its first bytes.
                let payload = b.get(span.header_len..span.len);
                if !payload.is_some_and(holds_no_marker) {
                    break;
                }
                (span, Some(slot))
            }
            None => {
                let Some(span) = framer.hot_front(b) else {
                    break;
                };
                if !span.at_marker {
                    forms.learn(b, span);
                }
                // Counted at once: the first packet of each id in stream order, as the
                // general path counts them (which ids a full count table still takes).
                (span, None)
            }
        };
        let payload = &b[span.header_len..span.len];
        let Some(hot) = hot_whole(span.id, payload) else {
            break;
        };
        let offset = framer.stream_offset();
        framer.hot_commit(span);
        *pos += span.len;
        match slot {
            Some(slot) => forms.counts[slot] += 1,
            None => out.0.packets(span.id, 1),
        }
        assembler.apply_hot(hot, payload, offset, &mut out);
        run.packets += 1;
        if assembler.stats().inconsistencies() != bad {
            run.inconsistent = true;
            break;
        }
    }
    for (span, &n) in forms.spans.iter().zip(&forms.counts) {
        if n > 0 {
            out.0.packets(span.id, n);
        }
    }
    run
}

/// Whether no payload word is marker-like (`0xFFFFFFxx`: a marker or an escape).
#[inline]
fn holds_no_marker(payload: &[u8]) -> bool {
    let mut any = false;
    for w in payload.chunks_exact(4) {
        any |= w[1] & w[2] & w[3] == 0xFF;
    }
    !any
}

/// Slots of [`Forms`] (a stream's hot fixed-length packets come in two to four forms).
const FORMS: usize = 4;

/// The fixed-length packet forms met in one [`decode_hot`] run: the first bytes of a packet
/// (marker, and the id word of a long id) and the span the framer made of them. Within a run
/// the framer resolves the same bytes to the same span (its short-id table changes only with
/// a `header`, which ends the run), so a packet whose first bytes match a form is framed by
/// checking its payload only. Packets of each form are counted here during the run.
#[derive(Debug)]
struct Forms {
    /// First 8 bytes of each form, masked (an empty slot's key matches nothing).
    keys: [u64; FORMS],
    /// The bytes that count (the marker of a short id, marker + id word of a long one).
    masks: [u64; FORMS],
    spans: [HotSpan; FORMS],
    counts: [u64; FORMS],
    next: usize,
}

impl Default for Forms {
    fn default() -> Self {
        Self {
            keys: [1; FORMS],
            masks: [0; FORMS],
            spans: [HotSpan {
                id: PacketId::new(0, 0),
                header_len: 0,
                len: 0,
                at_marker: false,
            }; FORMS],
            counts: [0; FORMS],
            next: 0,
        }
    }
}

impl Forms {
    #[inline]
    fn head(b: &[u8]) -> Option<u64> {
        let eight: [u8; 8] = b.get(..8)?.try_into().ok()?;
        Some(u64::from_le_bytes(eight))
    }

    /// The slot whose form `b` starts with.
    #[inline]
    fn find(&self, b: &[u8]) -> Option<usize> {
        let head = Self::head(b)?;
        (0..FORMS).find(|&k| head & self.masks[k] == self.keys[k])
    }

    /// Takes `span`'s form, while a slot is free (slots are not reused within a run: their
    /// counts are handed over at its end).
    fn learn(&mut self, b: &[u8], span: HotSpan) {
        let Some(head) = Self::head(b) else { return };
        if self.next == FORMS {
            return;
        }
        let mask = if span.header_len >= 8 {
            u64::MAX
        } else {
            0xFFFF_FFFF
        };
        let slot = self.next;
        self.keys[slot] = head & mask;
        self.masks[slot] = mask;
        self.spans[slot] = span;
        self.next += 1;
    }
}

/// The assembler's echoes straight into a [`HotSink`].
struct ToSink<'a, S>(&'a mut S);

impl<S: HotSink> EchoOut for ToSink<'_, S> {
    #[inline]
    fn echo(&mut self, _events: &mut VecDeque<Measurement>, echo: &Echo) {
        self.0.echo(echo);
    }
}
