//! What a scan recording carries so that it replays exactly: the raw PPS packets that rebuild
//! the live decoder's clock model.
//!
//! The daemon decodes the scanner's stream from the moment it connects, so when a scan is armed
//! its clock model ([`crate::timetag::ClockModel`]) has long been locked. A recording that
//! held only the stream's header packets and the bytes from the arming on would be decoded by
//! a fresh decoder that has no pulse until the first `pps_sync` inside the recording and no
//! time until the second: the first second of the rotation (95,607 echoes in the demo) would
//! have no GPS time offline although it had one live.
//!
//! So the recording is `header packets | replay packets | stream from the arming`, where the
//! replay packets are the raw `pps_sync` packets (verbatim, duplicates included) from which a
//! fresh clock model reaches exactly the live model's state. That is a plain RXP stream: any
//! reader decodes it, and this crate's decoder gives every recorded echo the same GPS time and
//! lock state as the live decoder did, bit for bit.
//!
//! Which packets: the clock model's state is a function of the pulses it was offered. Let `B`
//! be a pulse that became the model's newest (verdict first, accepted or re-anchored) and `C`
//! the next non-duplicate pulse, accepted against `B`. A fresh model fed `B` then `C` accepts
//! `C` too (it runs the same checks minus the drift-step test, which has no previous interval),
//! so after `C` both models hold the same two pulses, no candidate and the same last pulse;
//! from there on they give the same verdicts for every pulse. [`PpsReplay`] therefore keeps the
//! packets from the latest such `B` on: two pulses (four packets with `pps_sync_ext` +
//! `pps_sync`) while the PPS is steady, more while pulses are being rejected, everything since
//! the stream's header if the model never settled (bounded by [`MAX_REPLAY_BYTES`]; beyond it
//! the replay is marked incomplete).
//!
//! Two things the packets cannot carry, recorded beside the scan by the daemon:
//! - the labels' unwrapping across periods: a fresh model starts unwrapping at `B`, the live one
//!   had already added [`PpsReplay::label_offset_ns`] (a week after a week rollover), so the
//!   recording is decoded with the live label shifted by it ([`crate::timetag::TimeLabel::shifted`]);
//! - the counter unwrapping: a fresh decoder unwraps from `B`'s counter, which is exact while
//!   the recording starts within half a counter period (about 276 s) of `B` — always so while
//!   the PPS arrives; after a longer PPS loss the live scene is untimed anyway.
//!
//! Shots cut by the arming (a shot whose packet came before it) differ, but they come before
//! the frame scan's `frame_start`, and only echoes between `frame_start` and `frame_stop` make
//! the scene ([`crate::calib::scene_rxp::FrameGate`]), live and offline alike.

use std::collections::VecDeque;

use crate::timetag::PpsVerdict;

/// Most bytes of PPS packets a [`PpsReplay`] holds (about 20,000 packets); beyond it the
/// oldest are dropped and the replay is no longer exact.
pub const MAX_REPLAY_BYTES: usize = 1 << 20;

/// Raw PPS packets whose verdict has not come yet: the assembler holds events behind an open
/// plain shot (up to 32, `onesite_rxp`'s `MAX_DEFERRED`), so this holds more than that. One
/// dropped still makes the replay incomplete.
const MAX_PENDING: usize = 64;

#[derive(Debug, Clone)]
struct Entry {
    raw: Vec<u8>,
    /// The live model's label offset after this pulse, ns.
    label_offset_ns: i64,
}

/// Follows the PPS packets of a live stream and keeps those a recording starting now must
/// begin with (see the module documentation).
///
/// Feed it, in stream order, every PPS packet's raw bytes ([`PpsReplay::on_packet`], from the
/// packet events of a [`crate::scan::ScanDecoder`] with `emit_packets`) and every PPS verdict
/// ([`PpsReplay::on_pps`], from its [`crate::scan::ScanEvent::Pps`] events); a `header` packet
/// starts a new stream ([`PpsReplay::clear`]).
#[derive(Debug, Clone, Default)]
pub struct PpsReplay {
    entries: VecDeque<Entry>,
    bytes: usize,
    /// Index in `entries` of the latest non-duplicate pulse.
    last_pulse: Option<usize>,
    /// Whether that pulse became the model's newest.
    last_made_newest: bool,
    /// Raw packets framed, verdict not yet seen: (stream offset, bytes).
    pending: VecDeque<(u64, Vec<u8>)>,
    complete: bool,
}

impl PpsReplay {
    /// Nothing seen yet.
    pub fn new() -> Self {
        Self {
            complete: true,
            ..Self::default()
        }
    }

    /// A new stream (its `header` packet): the clock model starts again.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// A PPS packet was framed at stream offset `offset` (its marker), `raw` its bytes as they
    /// were on the wire.
    pub fn on_packet(&mut self, offset: u64, raw: &[u8]) {
        if self.pending.len() == MAX_PENDING {
            self.pending.pop_front();
            self.complete = false;
        }
        self.pending.push_back((offset, raw.to_vec()));
    }

    /// The clock model's verdict on the PPS packet at `stream_offset`, with the model's label
    /// offset right after it ([`crate::timetag::ClockModel::label_offset_ns`]).
    pub fn on_pps(&mut self, stream_offset: u64, verdict: PpsVerdict, label_offset_ns: i64) {
        // Packets before this one whose verdict never came (not decodable as PPS) are dropped.
        let raw = loop {
            match self.pending.pop_front() {
                Some((o, raw)) if o == stream_offset => break raw,
                Some(_) => {}
                None => {
                    // A verdict on a packet not held: the replay cannot give that pulse.
                    self.complete = false;
                    return;
                }
            }
        };
        let entry = Entry {
            raw,
            label_offset_ns,
        };
        if verdict != PpsVerdict::Duplicate {
            if verdict == PpsVerdict::Accepted && self.last_made_newest {
                // Synchronised at the previous pulse: nothing before it is needed.
                if let Some(keep_from) = self.last_pulse {
                    for e in self.entries.drain(..keep_from) {
                        self.bytes -= e.raw.len();
                    }
                }
            }
            self.last_pulse = Some(self.entries.len());
            self.last_made_newest = matches!(
                verdict,
                PpsVerdict::First | PpsVerdict::Accepted | PpsVerdict::Reanchored
            );
        }
        self.bytes += entry.raw.len();
        self.entries.push_back(entry);
        while self.bytes > MAX_REPLAY_BYTES {
            let Some(e) = self.entries.pop_front() else {
                break;
            };
            self.bytes -= e.raw.len();
            self.complete = false;
            self.last_pulse = self.last_pulse.and_then(|i| i.checked_sub(1));
        }
    }

    /// The bytes a recording starting now puts after the stream's header packets: the kept
    /// PPS packets, then any PPS packet still waiting for its verdict, in stream order.
    pub fn prefix(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.bytes);
        for e in &self.entries {
            out.extend_from_slice(&e.raw);
        }
        for (_, raw) in &self.pending {
            out.extend_from_slice(raw);
        }
        out
    }

    /// Packets [`PpsReplay::prefix`] holds.
    pub fn packets(&self) -> usize {
        self.entries.len() + self.pending.len()
    }

    /// What the live model had added to the labels when the first kept pulse came, ns: decode
    /// the recording with the live label shifted by it.
    pub fn label_offset_ns(&self) -> i64 {
        self.entries.front().map_or(0, |e| e.label_offset_ns)
    }

    /// Whether the prefix rebuilds the live clock model exactly (false once
    /// [`MAX_REPLAY_BYTES`] made it drop packets).
    pub fn is_complete(&self) -> bool {
        self.complete
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timetag::{ClockConfig, ClockModel, PpsPulse, Ticks};
    use onesite_core::time::NS_PER_WEEK;

    /// 1 s on a nominal 128 ns counter, fine ticks.
    const FINE_PER_S: i64 = 1_000_000_000 / 128 * 65_536;

    fn model() -> ClockModel {
        ClockModel::new(ClockConfig::default(), 128e-9, NS_PER_WEEK)
    }

    /// Feeds `pulses` to a live model and a replay, then the replay's packets (raw bytes: the
    /// pulse's index) to a fresh model; both must time every tick alike, with the label shift.
    fn replays_exactly(pulses: &[PpsPulse]) -> (usize, i64) {
        let mut live = model();
        let mut replay = PpsReplay::new();
        for (i, p) in pulses.iter().enumerate() {
            let raw = (i as u32).to_le_bytes();
            replay.on_packet(i as u64, &raw);
            let verdict = live.on_pps(*p);
            replay.on_pps(i as u64, verdict, live.label_offset_ns());
        }
        let mut fresh = model();
        let prefix = replay.prefix();
        for raw in prefix.chunks(4) {
            let i = u32::from_le_bytes(raw.try_into().unwrap()) as usize;
            fresh.on_pps(pulses[i]);
        }
        let shift = replay.label_offset_ns();
        let last = pulses.last().unwrap().counter.0;
        for k in -40..60 {
            let t = Ticks(last + k * FINE_PER_S / 4);
            let (a, la) = live.tag(t);
            let (b, lb) = fresh.tag(t);
            assert_eq!((a, la), (b.map(|b| b + shift), lb), "tick {k}");
        }
        // And the next pulses get the same verdicts.
        for n in 1..4 {
            let p = PpsPulse {
                counter: Ticks(last + n * FINE_PER_S),
                label_ns: pulses.last().unwrap().label_ns + n * 1_000_000_000,
            };
            assert_eq!(live.on_pps(p), fresh.on_pps(p));
        }
        (replay.packets(), shift)
    }

    fn train(n: i64, drift_ppm: f64) -> Vec<PpsPulse> {
        (0..n)
            .map(|i| PpsPulse {
                counter: Ticks((i as f64 * FINE_PER_S as f64 * (1.0 - drift_ppm * 1e-6)) as i64),
                label_ns: 100_000_000_000 + i * 1_000_000_000,
            })
            .collect()
    }

    #[test]
    fn a_steady_pps_needs_two_pulses_and_their_duplicates() {
        let mut pulses = Vec::new();
        for p in train(30, 3.0) {
            pulses.push(p);
            pulses.push(p); // pps_sync after pps_sync_ext
        }
        let (packets, shift) = replays_exactly(&pulses);
        assert_eq!((packets, shift), (4, 0));
    }

    #[test]
    fn rejected_and_reanchored_pulses_replay_exactly() {
        let mut pulses = train(10, 1.0);
        // A false pulse half a second late, then a drift change the model re-anchors on.
        let mut bad = pulses[9];
        bad.counter.0 += FINE_PER_S / 2;
        pulses.push(bad);
        let base = pulses[9];
        for i in 1..6 {
            pulses.push(PpsPulse {
                counter: Ticks(base.counter.0 + (i as f64 * FINE_PER_S as f64 * 1.00002) as i64),
                label_ns: base.label_ns + i * 1_000_000_000,
            });
        }
        replays_exactly(&pulses);
        // Only the false pulse, nothing settled after it.
        replays_exactly(&pulses[..11]);
        // A single pulse: no time, live or replayed.
        replays_exactly(&pulses[..1]);
    }

    #[test]
    fn a_week_rollover_is_carried_as_the_label_offset() {
        let pulses: Vec<PpsPulse> = (0..8)
            .map(|i| PpsPulse {
                counter: Ticks(i * FINE_PER_S),
                label_ns: (NS_PER_WEEK - 3_000_000_000 + i * 1_000_000_000) % NS_PER_WEEK,
            })
            .collect();
        let (_, shift) = replays_exactly(&pulses);
        assert_eq!(shift, NS_PER_WEEK);
    }

    #[test]
    fn a_header_starts_again_and_unmatched_packets_are_dropped() {
        let mut r = PpsReplay::new();
        r.on_packet(0, b"aa");
        r.on_packet(5, b"bb");
        r.on_pps(5, PpsVerdict::First, 0);
        assert_eq!(r.prefix(), b"bb");
        r.on_packet(9, b"cc");
        assert_eq!(r.prefix(), b"bbcc");
        r.clear();
        assert_eq!(r.packets(), 0);
        assert!(r.is_complete());
    }

    /// 33 PPS packets held behind an open plain shot (more than the assembler's 32 cause it
    /// to close the shot) all get their verdicts, in order; one more than the replay can hold,
    /// or a verdict on a packet it never held, makes it incomplete (before: 16 were held, the
    /// 17th pushed the first out, its verdict then found nothing and the replay still said
    /// complete).
    #[test]
    fn a_burst_of_pulses_behind_an_open_shot_is_replayed_or_reported_incomplete() {
        let mut r = PpsReplay::new();
        for k in 0..33u64 {
            r.on_packet(10 * k, &[k as u8]);
        }
        for k in 0..33u64 {
            r.on_pps(10 * k, PpsVerdict::Duplicate, 0);
        }
        assert!(r.is_complete());
        assert_eq!(r.prefix(), (0..33u8).collect::<Vec<u8>>());

        let mut r = PpsReplay::new();
        for k in 0..=MAX_PENDING as u64 {
            r.on_packet(10 * k, &[1]);
        }
        assert!(!r.is_complete());

        let mut r = PpsReplay::new();
        r.on_pps(7, PpsVerdict::First, 0);
        assert!(!r.is_complete());
    }
}
