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

use crate::assembler::{hot_of, EchoOut, MeasurementAssembler};
use crate::framer::RxpFramer;
use crate::id::PacketId;
use crate::measurement::{Echo, Measurement};

/// Receives what [`decode_hot`] produces, in stream order.
pub trait HotSink {
    /// A packet of `id` was framed (before the echoes it completes).
    fn packet(&mut self, id: PacketId);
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
    while let Some(b) = data.get(*pos..) {
        let Some(span) = framer.hot_front(b) else {
            break;
        };
        let payload = &b[span.header_len..span.len];
        let Some(Ok(hot)) = hot_of(span.id, payload) else {
            break;
        };
        let offset = framer.stream_offset();
        framer.hot_commit(span);
        *pos += span.len;
        out.0.packet(span.id);
        assembler.apply_hot(hot, payload, offset, &mut out);
        run.packets += 1;
        if assembler.stats().inconsistencies() != bad {
            run.inconsistent = true;
            break;
        }
    }
    run
}

/// The assembler's echoes straight into a [`HotSink`].
struct ToSink<'a, S>(&'a mut S);

impl<S: HotSink> EchoOut for ToSink<'_, S> {
    #[inline]
    fn echo(&mut self, _events: &mut VecDeque<Measurement>, echo: &Echo) {
        self.0.echo(echo);
    }
}
