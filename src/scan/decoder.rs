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

use bytes::BytesMut;
use onesite_rxp::assembler::MAX_COUNTED_IDS;
use onesite_rxp::packet::PpsSync;
use onesite_rxp::{
    Echo, Measurement, MeasurementAssembler, Packet, PacketId, RawPacket, RxpError, RxpFramer,
};

use crate::scan::geometry::{BeamModel, DeviceGeometry};
use crate::scan::record::EchoRecord;
use crate::timetag::{ClockConfig, PpsVerdict, TimeLabel, TimeTagger};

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

/// Bytes in, [`ScanEvent`]s out (`decode(buf)`, `Ok(None)` = need more bytes). Errors cost the
/// bad packet only; call again to continue.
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
    packet_counts: BTreeMap<PacketId, u64>,
    other_packets: u64,
    pending_packet: Option<ScanEvent>,
    decode_errors: u64,
    gps_out_of_range: u64,
    finished: bool,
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
            packet_counts: BTreeMap::new(),
            other_packets: 0,
            pending_packet: None,
            decode_errors: 0,
            gps_out_of_range: 0,
            finished: false,
        }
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

    /// The beam model in use (polar until a `device_geometry` packet arrives).
    pub fn beam_model(&self) -> &BeamModel {
        &self.beam
    }

    /// Packets framed so far, by id (unknown ids included; at most [`MAX_COUNTED_IDS`] ids,
    /// the rest in [`ScanDecoder::other_packets`]).
    pub fn packet_counts(&self) -> &BTreeMap<PacketId, u64> {
        &self.packet_counts
    }

    /// Packets framed whose id did not fit in [`ScanDecoder::packet_counts`] any more.
    pub fn other_packets(&self) -> u64 {
        self.other_packets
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

    fn feed(&mut self, raw: RawPacket) -> Result<(), RxpError> {
        if let Some(n) = self.packet_counts.get_mut(&raw.id) {
            *n += 1;
        } else if self.packet_counts.len() < MAX_COUNTED_IDS {
            self.packet_counts.insert(raw.id, 1);
        } else {
            self.other_packets += 1;
        }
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

    fn tag_echo(&mut self, e: &Echo) -> EchoRecord {
        let ticks = if e.systime_hr {
            self.tagger.counter_hr(e.systime)
        } else {
            self.tagger.counter(e.systime as u32)
        };
        let tagger = match &self.before_pps {
            Some((offset, before)) if e.shot_offset < *offset => before,
            _ => &self.tagger,
        };
        let tag = tagger.tag(ticks);
        if tag.gps_error.is_some() {
            self.gps_out_of_range += 1;
        }
        let beam = self
            .beam
            .beam(e.line_angle_raw, e.line_angle_rad, e.frame_angle_rad);
        EchoRecord {
            ticks,
            internal_s: tag.internal_s,
            gps: tag.gps,
            lock: tag.lock,
            range_m: e.range_m,
            amplitude_db: e.amplitude_db,
            reflectance_db: e.reflectance_db,
            deviation: e.deviation,
            echo_type: e.echo_type,
            return_number: e.return_number,
            num_returns: e.num_returns,
            line_angle_rad: e.line_angle_rad,
            frame_angle_rad: e.frame_angle_rad,
            xyz_socs_m: beam.at(e.range_m),
            shot_index: e.shot_index,
        }
    }
}
