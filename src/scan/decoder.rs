//! RXP bytes to time-tagged [`EchoRecord`]s: the `onesite-rxp` framer, packet decoder and
//! measurement assembler, plus this crate's [`TimeTagger`] and beam model.
//!
//! The layers are driven here (rather than through `onesite_rxp::RxpReader`) to see the raw
//! packets: `device_geometry` (4/0) for the beam model, per-type counts, and the packet view of
//! `onesite decode rxp --packets`.
//!
//! PPS causality: a shot is timed with the pulses whose packets came *before the shot's own
//! packet* in the stream (the assembler may emit a group's echoes after a PPS packet that sits
//! between the group's key and frame); the clock state before the latest pulse is kept for that.

use std::collections::BTreeMap;

use bytes::{Bytes, BytesMut};
use onesite_rxp::framer::joined_count;
use onesite_rxp::packet::PpsSync;
use onesite_rxp::{
    decode_hot, Echo, HotRun, HotSink, Measurement, MeasurementAssembler, Packet, PacketId,
    RawPacket, RxpError, RxpFramer,
};

use crate::scan::counts::PacketCounts;
use crate::scan::geometry::{BeamModel, DeviceGeometry, Vec3};
use crate::scan::record::EchoRecord;
use crate::timetag::{ClockConfig, PpsVerdict, TimeLabel, TimeTag, TimeTagger};

/// `device_geometry` 4/0.
pub const DEVICE_GEOMETRY: PacketId = PacketId::new(4, 0);

/// Nominal `time_unit` used until the stream's `units` packet arrives, s (the samples' value;
/// never used for a stream that carries `units` before its shots, as all do).
const FALLBACK_TIME_UNIT_S: f64 = 128.647e-9;

/// Settings of a [`ScanDecoder`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// Clock-model tolerances.
    pub clock: ClockConfig,
    /// Meaning of the PPS labels (GPS week or UTC day).
    pub label: TimeLabel,
    /// Also return every packet as [`ScanEvent::Packet`].
    pub emit_packets: bool,
}

impl Default for ScanConfig {
    fn default() -> Self {
        Self {
            clock: ClockConfig::default(),
            label: TimeLabel::GpsWeek { week: 0 },
            emit_packets: false,
        }
    }
}

/// One output of the [`ScanDecoder`], in stream order.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScanEvent {
    /// A time-tagged echo.
    Echo(EchoRecord),
    /// A PPS record and what the clock model made of it.
    Pps {
        /// The record.
        pps: PpsSync,
        /// The clock model's verdict.
        verdict: PpsVerdict,
    },
    /// Any other assembler event (scan markers, housekeeping, metadata).
    Other(Measurement),
    /// A framed packet (only with [`ScanConfig::emit_packets`]).
    Packet {
        /// Stream byte offset of its marker.
        offset: u64,
        /// Its id.
        id: PacketId,
        /// Un-escaped payload length, bytes.
        payload_len: usize,
        /// The decoded packet.
        packet: Box<Packet>,
    },
}

/// A time-tagged echo whose SOCS position is not computed yet (see [`ScanSink`]): the
/// position costs two `sin_cos` (polar) or a mirror reflection, so a consumer that keeps only
/// some echoes (a threshold) asks for it after its test.
#[derive(Debug, Clone, Copy)]
pub struct TaggedEcho<'a> {
    /// The assembled echo (physical units, raw fields).
    pub echo: &'a Echo,
    /// Its time.
    pub tag: TimeTag,
    beam: &'a BeamModel,
}

impl TaggedEcho<'_> {
    /// Position in SOCS (frame `l`), m, from the stream's beam model.
    pub fn xyz_socs_m(&self) -> Vec3 {
        let e = self.echo;
        self.beam
            .beam(e.line_angle_raw, e.line_angle_rad, e.frame_angle_rad)
            .at(e.range_m)
    }

    /// The full record, as [`ScanEvent::Echo`] carries it.
    pub fn record(&self) -> EchoRecord {
        let e = self.echo;
        EchoRecord {
            ticks: self.tag.ticks,
            internal_s: self.tag.internal_s,
            gps: self.tag.gps,
            lock: self.tag.lock,
            range_m: e.range_m,
            amplitude_db: e.amplitude_db,
            reflectance_db: e.reflectance_db,
            deviation: e.deviation,
            echo_type: e.echo_type,
            return_number: e.return_number,
            num_returns: e.num_returns,
            line_angle_rad: e.line_angle_rad,
            frame_angle_rad: e.frame_angle_rad,
            xyz_socs_m: self.xyz_socs_m(),
            shot_index: e.shot_index,
        }
    }
}

/// Receives what [`ScanDecoder::decode_slice`] produces, in stream order (static dispatch:
/// the decoder's loop is compiled for each sink).
pub trait ScanSink {
    /// A time-tagged echo.
    fn echo(&mut self, echo: &TaggedEcho<'_>);
    /// Any other event ([`ScanEvent::Pps`], [`ScanEvent::Other`], [`ScanEvent::Packet`]).
    fn event(&mut self, _event: ScanEvent) {}
    /// A packet was rejected (the error `decode` would have returned); decoding goes on.
    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {}
    /// Called with the decoder (stats, stream offset) after each packet of the general path,
    /// and after each run of shot and echo packets of the fused path
    /// ([`onesite_rxp::fused`]): such a run skips no bytes and ends right after a packet that
    /// raised the assembler's inconsistency counters, so a sink that reports those counters'
    /// growth with the stream offset reports the same as after every packet.
    fn after_packet(&mut self, _decoder: &ScanDecoder) {}
}

/// Bytes in, [`ScanEvent`]s out (`decode(buf)`, `Ok(None)` = need more bytes). Errors cost the
/// bad packet only; call again to continue. [`ScanDecoder::decode_slice`] is the same over a
/// borrowed buffer, into a [`ScanSink`], without copying the stream.
#[derive(Debug, Clone)]
pub struct ScanDecoder {
    config: ScanConfig,
    framer: RxpFramer,
    assembler: MeasurementAssembler,
    tagger: TimeTagger,
    /// The tagger as it was before the latest accepted pulse, with that pulse's offset.
    before_pps: Option<(u64, TimeTagger)>,
    beam: BeamModel,
    geometry: Option<DeviceGeometry>,
    counts: PacketCounts,
    pending_packet: Option<ScanEvent>,
    decode_errors: u64,
    gps_out_of_range: u64,
    finished: bool,
    /// Whether [`ScanDecoder::decode_slice`] takes the fused path for shot and echo packets.
    fused: bool,
    /// The framer's garbage count at the latest [`ScanSink::after_packet`] call.
    garbage_reported: u64,
    /// `header` packets that restarted the time tagger (its counters count from the latest).
    tagger_resets: u64,
}

impl ScanDecoder {
    /// A decoder at the start of a stream.
    pub fn new(config: ScanConfig) -> Self {
        Self {
            config,
            framer: RxpFramer::new(),
            assembler: MeasurementAssembler::new(),
            tagger: TimeTagger::new(config.clock, FALLBACK_TIME_UNIT_S, config.label),
            before_pps: None,
            beam: BeamModel::Polar,
            geometry: None,
            counts: PacketCounts::default(),
            pending_packet: None,
            decode_errors: 0,
            gps_out_of_range: 0,
            finished: false,
            fused: true,
            garbage_reported: 0,
            tagger_resets: 0,
        }
    }

    /// Turns the fused path of [`ScanDecoder::decode_slice`] on (the default) or off. Off,
    /// every packet goes through the general path (framer, assembler queue, event drain): the
    /// same output, slower; for comparisons (tests, benchmarks).
    pub fn set_fused(&mut self, on: bool) {
        self.fused = on;
    }

    /// The framer (stats, stream offset).
    pub fn framer(&self) -> &RxpFramer {
        &self.framer
    }

    /// The assembler (stats, units).
    pub fn assembler(&self) -> &MeasurementAssembler {
        &self.assembler
    }

    /// The time tagger (clock model stats, drift).
    pub fn tagger(&self) -> &TimeTagger {
        &self.tagger
    }

    /// The framer's garbage count as last handed to [`ScanSink::after_packet`]: what a sink
    /// reporting the garbage's growth has seen (the framer may have skipped more since, in a
    /// hunt that a read's end cut short).
    pub fn garbage_reported(&self) -> u64 {
        self.garbage_reported
    }

    /// How many `header` packets restarted the time tagger (a new stream: its clock
    /// statistics count from the latest one).
    pub fn tagger_resets(&self) -> u64 {
        self.tagger_resets
    }

    /// The beam model in use (polar until a `device_geometry` packet arrives).
    pub fn beam_model(&self) -> &BeamModel {
        &self.beam
    }

    /// Packets framed so far, by id (unknown ids included; at most
    /// [`onesite_rxp::assembler::MAX_COUNTED_IDS`] ids, the rest in
    /// [`ScanDecoder::other_packets`]).
    pub fn packet_counts(&self) -> BTreeMap<PacketId, u64> {
        self.counts.map()
    }

    /// Packets framed whose id did not fit in [`ScanDecoder::packet_counts`] any more.
    pub fn other_packets(&self) -> u64 {
        self.counts.other()
    }

    /// Known packets that failed to decode.
    pub fn decode_errors(&self) -> u64 {
        self.decode_errors
    }

    /// Echoes left without GPS time because their label with the configured week or day was
    /// outside the range of GPS time ([`crate::timetag::TimeTag::gps_error`]); such echoes are
    /// [`crate::timetag::LockState::Unlocked`].
    pub fn gps_out_of_range(&self) -> u64 {
        self.gps_out_of_range
    }

    /// Changes the meaning of the PPS labels (e.g. once the GPS week is known from POS Group 3
    /// or NMEA ZDA); later echoes are tagged with it.
    pub fn set_label(&mut self, label: TimeLabel) {
        self.config.label = label;
        self.tagger.set_label(label);
        if let Some((_, before)) = &mut self.before_pps {
            before.set_label(label);
        }
    }

    /// Continues at stream offset `offset`, the bytes from the last ones decoded up to there
    /// not given (a byte range of a file decoded on its own, [`crate::scan::ranges`]): see
    /// [`RxpFramer::resume_at`]. Assembly and time-tagging go on from where they were.
    pub fn resume_at(&mut self, offset: u64) {
        self.framer.resume_at(offset);
    }

    /// What decides how this decoder decodes the bytes that follow, as text to compare:
    /// settings, framer, assembler and tagger continuations, the beam model, and the garbage
    /// not reported yet; without anything that only counts. Counter values are taken less the
    /// start of the current counter period. Two decoders with the same continuation, given the
    /// same later bytes, hand the same echoes and events to their sinks but for the running
    /// counts in them: [`TimeTag::ticks`], [`TimeTag::internal_s`], [`Echo::shot_index`] and
    /// [`Echo::internal_time_s`] may differ by whole counter periods and shots.
    pub fn continuation(&self) -> String {
        let base = self.tagger.period_start();
        format!(
            "config {:?}\nframer {}\nassembler {}\ntagger {}\nbefore_pps {:?}\n\
             beam {:?}\ngeometry {:?}\npending {:?}\nfinished {} fused {} unreported {}",
            self.config,
            self.framer.continuation(),
            self.assembler.continuation(),
            self.tagger.continuation(base),
            self.before_pps
                .as_ref()
                .map(|(offset, before)| (offset, before.continuation(base))),
            self.beam,
            self.geometry,
            self.pending_packet,
            self.finished,
            self.fused,
            self.framer
                .stats()
                .garbage_bytes
                .wrapping_sub(self.garbage_reported),
        )
    }

    /// Takes the statistics of `earlier`, which decoded the stream up to where this decoder's
    /// own range began; `base` is this decoder as it was there (its counts before its range
    /// are dropped). Every counter becomes `earlier + (this one's - base)`. `false`, and
    /// nothing changed, when a per-id table cannot be joined as one decoder would have filled
    /// it. Only the statistics are joined: the running counts of the tagger and assembler stay
    /// this decoder's own (see [`ScanDecoder::continuation`]).
    pub fn join_earlier(&mut self, earlier: &ScanDecoder, base: &ScanDecoder) -> bool {
        let Some(counts) = self.counts.joined(&earlier.counts, &base.counts) else {
            return false;
        };
        if !self
            .assembler
            .join_stats(earlier.assembler.stats(), base.assembler.stats())
        {
            return false;
        }
        self.counts = counts;
        self.framer
            .join_stats(earlier.framer.stats(), base.framer.stats());
        let since = |now: u64, then: u64, before: u64| joined_count(before, now, then);
        // A header after `base` restarted the tagger: its counters are this range's own.
        if self.tagger_resets == base.tagger_resets {
            self.tagger.join_stats(&earlier.tagger, &base.tagger);
        }
        self.tagger_resets = since(
            self.tagger_resets,
            base.tagger_resets,
            earlier.tagger_resets,
        );
        self.decode_errors = since(
            self.decode_errors,
            base.decode_errors,
            earlier.decode_errors,
        );
        self.gps_out_of_range = since(
            self.gps_out_of_range,
            base.gps_out_of_range,
            earlier.gps_out_of_range,
        );
        self.garbage_reported = since(
            self.garbage_reported,
            base.garbage_reported,
            earlier.garbage_reported,
        );
        true
    }

    /// Feeds one framed packet (from [`crate::codec::rxp::RxpCodec`] or any
    /// [`RxpFramer`]); drain the results with [`ScanDecoder::next_event`]. A packet that fails
    /// to decode is dropped and reported.
    pub fn push(&mut self, raw: RawPacket) -> Result<(), RxpError> {
        self.feed(raw)
    }

    /// The next event made from the packets pushed so far, if any.
    pub fn next_event(&mut self) -> Option<ScanEvent> {
        loop {
            if let Some(p) = self.pending_packet.take() {
                return Some(p);
            }
            let m = self.assembler.next_event()?;
            if let Some(e) = self.handle(m) {
                return Some(e);
            }
        }
    }

    /// End of stream for a decoder fed with [`ScanDecoder::push`]: closes an open shot.
    pub fn finish(&mut self) {
        if !self.finished {
            self.finished = true;
            self.assembler.finish();
        }
    }

    /// The next event. `Ok(None)`: need more bytes.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<ScanEvent>, RxpError> {
        self.next(buf, false)
    }

    /// The next event once the stream has ended; `Ok(None)` when everything is drained.
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<ScanEvent>, RxpError> {
        self.next(buf, true)
    }

    fn next(&mut self, buf: &mut BytesMut, eof: bool) -> Result<Option<ScanEvent>, RxpError> {
        loop {
            if let Some(e) = self.next_event() {
                return Ok(Some(e));
            }
            let raw = if eof {
                self.framer.decode_eof(buf)?
            } else {
                self.framer.decode(buf)?
            };
            match raw {
                Some(raw) => self.feed(raw)?,
                None if eof && !self.finished => {
                    self.finished = true;
                    self.assembler.finish();
                }
                None => return Ok(None),
            }
        }
    }

    /// Decodes `data[*pos..]` (which must start at [`RxpFramer::stream_offset`]: the bytes
    /// after those consumed by earlier calls) into `sink`, moving `*pos` past what it consumed;
    /// keep `data[*pos..]` and append the next bytes to it. `eof`: the stream ends with `data`
    /// (the open packet and shot are closed). The same events, in the same order, as
    /// [`ScanDecoder::decode`] / [`ScanDecoder::decode_eof`], with the echoes handed out before
    /// their SOCS position is computed; errors go to [`ScanSink::error`].
    pub fn decode_slice<S: ScanSink>(
        &mut self,
        data: &[u8],
        pos: &mut usize,
        eof: bool,
        sink: &mut S,
    ) {
        self.drain_into(sink);
        loop {
            // Garbage the general framer skipped before a call that ended without a packet is
            // reported after the next packet, as the general path does: that packet is then
            // left to the general path (a fused run reports only at its end).
            let garbage_pending = self.framer.stats().garbage_bytes != self.garbage_reported;
            if self.fused && !self.config.emit_packets && !garbage_pending {
                let run = self.decode_hot(data, pos, sink);
                if run.packets > 0 {
                    self.after_packet(sink);
                }
            }
            let framed = if eof {
                self.framer.decode_slice_eof(data, pos)
            } else {
                self.framer.decode_slice(data, pos)
            };
            let pushed = match framed {
                Err(e) => Err(RxpError::from(e)),
                Ok(None) if eof && !self.finished => {
                    self.finished = true;
                    self.assembler.finish();
                    Ok(())
                }
                Ok(None) => return,
                Ok(Some(p)) => {
                    self.counts.add(p.id);
                    let geometry = (p.id.main == DEVICE_GEOMETRY.main)
                        .then(|| DeviceGeometry::decode(p.payload));
                    let r = if self.config.emit_packets {
                        let payload = Bytes::copy_from_slice(p.payload);
                        match Packet::decode(p.id, &payload) {
                            Ok(packet) => {
                                sink.event(ScanEvent::Packet {
                                    offset: p.offset,
                                    id: p.id,
                                    payload_len: payload.len(),
                                    packet: Box::new(packet.clone()),
                                });
                                self.assembler.push(packet, p.offset);
                                Ok(())
                            }
                            Err(e) => Err(e),
                        }
                    } else {
                        self.assembler.push_ref(p.id, p.payload, p.offset)
                    };
                    match r {
                        Ok(()) => {
                            if let Some(g) = geometry {
                                self.geometry = g;
                                self.update_beam();
                            }
                            Ok(())
                        }
                        Err(e) => {
                            self.decode_errors += 1;
                            Err(RxpError::from(e))
                        }
                    }
                }
            };
            if let Err(e) = pushed {
                sink.error(e, self);
            }
            self.drain_into(sink);
            self.after_packet(sink);
        }
    }

    fn after_packet<S: ScanSink>(&mut self, sink: &mut S) {
        self.garbage_reported = self.framer.stats().garbage_bytes;
        sink.after_packet(self);
    }

    /// The fused path: shot and echo packets framed, assembled and time-tagged in one loop,
    /// their echoes straight into `sink`, up to the first other packet (or buffer end, escape,
    /// error: see [`onesite_rxp::fused`]), which the general path then takes.
    #[inline]
    fn decode_hot<S: ScanSink>(&mut self, data: &[u8], pos: &mut usize, sink: &mut S) -> HotRun {
        let mut hot = HotTagger {
            counts: &mut self.counts,
            tagger: &mut self.tagger,
            before_pps: &self.before_pps,
            beam: &self.beam,
            gps_out_of_range: &mut self.gps_out_of_range,
            sink,
        };
        decode_hot(&mut self.framer, &mut self.assembler, data, pos, &mut hot)
    }

    /// Hands the events ready so far to `sink`.
    fn drain_into<S: ScanSink>(&mut self, sink: &mut S) {
        if let Some(p) = self.pending_packet.take() {
            sink.event(p);
        }
        while let Some(m) = self.assembler.next_event() {
            match m {
                Measurement::Echo(e) => {
                    let tag = self.tag_of(&e);
                    sink.echo(&TaggedEcho {
                        echo: &e,
                        tag,
                        beam: &self.beam,
                    });
                }
                other => {
                    if let Some(ev) = self.handle(other) {
                        sink.event(ev);
                    }
                }
            }
        }
    }

    fn feed(&mut self, raw: RawPacket) -> Result<(), RxpError> {
        self.counts.add(raw.id);
        let packet = match Packet::decode(raw.id, &raw.payload) {
            Ok(p) => p,
            Err(e) => {
                self.decode_errors += 1;
                return Err(e.into());
            }
        };
        if raw.id.main == DEVICE_GEOMETRY.main {
            self.geometry = DeviceGeometry::decode(&raw.payload);
            self.update_beam();
        }
        if self.config.emit_packets {
            self.pending_packet = Some(ScanEvent::Packet {
                offset: raw.offset,
                id: raw.id,
                payload_len: raw.payload.len(),
                packet: Box::new(packet.clone()),
            });
        }
        self.assembler.push(packet, raw.offset);
        Ok(())
    }

    fn update_beam(&mut self) {
        self.beam = match (&self.geometry, self.assembler.units()) {
            (Some(g), Some(u)) => BeamModel::Mirror {
                geometry: g.clone(),
                line_circle_count: u.line_circle_count,
            },
            _ => BeamModel::Polar,
        };
    }

    fn handle(&mut self, m: Measurement) -> Option<ScanEvent> {
        match m {
            Measurement::Echo(e) => Some(ScanEvent::Echo(self.tag_echo(&e))),
            Measurement::Pps(pps) => {
                let before = self.tagger.clone();
                let verdict = if pps.source.is_hr() {
                    self.tagger.on_pps_hr_us(pps.systime, pps.pps)
                } else {
                    self.tagger.on_pps_ms(pps.systime as u32, pps.pps)
                };
                if verdict != PpsVerdict::Duplicate {
                    self.before_pps = Some((pps.stream_offset, before));
                }
                Some(ScanEvent::Pps { pps, verdict })
            }
            Measurement::Metadata(packet) => {
                match packet.as_ref() {
                    Packet::Units(u) => {
                        self.tagger.set_time_unit(f64::from(u.time_unit_s));
                        self.update_beam();
                    }
                    Packet::Header(_) => {
                        // A new stream: new counter epoch, new clock.
                        self.tagger_resets += 1;
                        self.tagger = TimeTagger::new(
                            self.config.clock,
                            self.tagger.time_unit_s(),
                            self.config.label,
                        );
                        self.before_pps = None;
                    }
                    _ => {}
                }
                Some(ScanEvent::Other(Measurement::Metadata(packet)))
            }
            other => Some(ScanEvent::Other(other)),
        }
    }

    /// The time of an echo's shot (advances the counter unwrapper).
    #[inline]
    fn tag_of(&mut self, e: &Echo) -> TimeTag {
        tag_echo(
            &mut self.tagger,
            &self.before_pps,
            &mut self.gps_out_of_range,
            e,
        )
    }

    fn tag_echo(&mut self, e: &Echo) -> EchoRecord {
        let tag = self.tag_of(e);
        TaggedEcho {
            echo: e,
            tag,
            beam: &self.beam,
        }
        .record()
    }
}

/// The time of an echo's shot with `tagger` (advancing its counter unwrapper), or with the
/// tagger as it was before the latest pulse when the shot's packet came before that pulse's;
/// a label out of GPS time's range is counted in `gps_out_of_range`.
#[inline]
fn tag_echo(
    tagger: &mut TimeTagger,
    before_pps: &Option<(u64, TimeTagger)>,
    gps_out_of_range: &mut u64,
    e: &Echo,
) -> TimeTag {
    let ticks = if e.systime_hr {
        tagger.counter_hr(e.systime)
    } else {
        tagger.counter(e.systime as u32)
    };
    let tagger = match before_pps {
        Some((offset, before)) if e.shot_offset < *offset => before,
        _ => tagger,
    };
    let tag = tagger.tag(ticks);
    if tag.gps_error.is_some() {
        *gps_out_of_range += 1;
    }
    tag
}

/// The decoder's state the fused path needs, as the [`HotSink`] of
/// [`onesite_rxp::decode_hot`]: packets counted, echoes time-tagged into the [`ScanSink`].
struct HotTagger<'a, S> {
    counts: &'a mut PacketCounts,
    tagger: &'a mut TimeTagger,
    before_pps: &'a Option<(u64, TimeTagger)>,
    beam: &'a BeamModel,
    gps_out_of_range: &'a mut u64,
    sink: &'a mut S,
}

impl<S: ScanSink> HotSink for HotTagger<'_, S> {
    #[inline]
    fn packets(&mut self, id: PacketId, n: u64) {
        self.counts.add_n(id, n);
    }

    #[inline]
    fn echo(&mut self, echo: &Echo) {
        let tag = tag_echo(self.tagger, self.before_pps, self.gps_out_of_range, echo);
        self.sink.echo(&TaggedEcho {
            echo,
            tag,
            beam: self.beam,
        });
    }
}
