//! Framer + packet decoder + assembler in one sans-IO object.

use std::collections::BTreeMap;

use bytes::BytesMut;

use crate::assembler::{count_id, MeasurementAssembler};
use crate::error::RxpError;
use crate::framer::{RawPacket, RxpFramer};
use crate::id::PacketId;
use crate::measurement::Measurement;
use crate::packet::Packet;

/// Bytes in, [`Measurement`] events out: `decode(buf)` with the tri-state contract
/// (`Ok(None)` = need more bytes). Errors are never fatal: the bad packet is dropped and the
/// next call continues.
#[derive(Debug, Clone, Default)]
pub struct RxpReader {
    framer: RxpFramer,
    assembler: MeasurementAssembler,
    packet_counts: BTreeMap<PacketId, u64>,
    other_packets: u64,
    decode_errors: u64,
    finished: bool,
}

impl RxpReader {
    /// A reader at the start of a stream.
    pub fn new() -> Self {
        Self::default()
    }

    /// A reader with a custom framer (e.g. another payload cap).
    pub fn with_framer(framer: RxpFramer) -> Self {
        Self {
            framer,
            ..Self::default()
        }
    }

    /// The framer (stats, short-id table).
    pub fn framer(&self) -> &RxpFramer {
        &self.framer
    }

    /// The assembler (stats, units).
    pub fn assembler(&self) -> &MeasurementAssembler {
        &self.assembler
    }

    /// Packets framed, by id (at most [`crate::assembler::MAX_COUNTED_IDS`] ids; the rest in
    /// [`RxpReader::other_packets`]).
    pub fn packet_counts(&self) -> &BTreeMap<PacketId, u64> {
        &self.packet_counts
    }

    /// Packets framed whose id did not fit in [`RxpReader::packet_counts`] any more.
    pub fn other_packets(&self) -> u64 {
        self.other_packets
    }

    /// Known packets that failed to decode (each also returned as an error).
    pub fn decode_errors(&self) -> u64 {
        self.decode_errors
    }

    /// The next event. `Ok(None)`: need more bytes.
    pub fn decode(&mut self, buf: &mut BytesMut) -> Result<Option<Measurement>, RxpError> {
        loop {
            if let Some(m) = self.assembler.next_event() {
                return Ok(Some(m));
            }
            match self.framer.decode(buf)? {
                Some(raw) => self.feed(raw)?,
                None => return Ok(None),
            }
        }
    }

    /// The next event once the stream has ended; `Ok(None)` when everything is drained.
    pub fn decode_eof(&mut self, buf: &mut BytesMut) -> Result<Option<Measurement>, RxpError> {
        loop {
            if let Some(m) = self.assembler.next_event() {
                return Ok(Some(m));
            }
            match self.framer.decode_eof(buf)? {
                Some(raw) => self.feed(raw)?,
                None => {
                    if self.finished {
                        return Ok(None);
                    }
                    self.finished = true;
                    self.assembler.finish();
                }
            }
        }
    }

    /// The zero-copy form of [`RxpReader::decode`] / [`RxpReader::decode_eof`] (`eof`): reads
    /// from `data[*pos..]`, which must start at the framer's
    /// [`RxpFramer::stream_offset`], and moves `*pos` past what it consumed (see
    /// [`RxpFramer::decode_slice`]). Shot and echo packets go to the assembler without a
    /// [`Packet`] ([`MeasurementAssembler::push_ref`]).
    pub fn decode_slice(
        &mut self,
        data: &[u8],
        pos: &mut usize,
        eof: bool,
    ) -> Result<Option<Measurement>, RxpError> {
        loop {
            if let Some(m) = self.assembler.next_event() {
                return Ok(Some(m));
            }
            let framed = if eof {
                self.framer.decode_slice_eof(data, pos)?
            } else {
                self.framer.decode_slice(data, pos)?
            };
            match framed {
                Some(p) => {
                    count_id(&mut self.packet_counts, &mut self.other_packets, p.id);
                    if let Err(e) = self.assembler.push_ref(p.id, p.payload, p.offset) {
                        self.decode_errors += 1;
                        return Err(e.into());
                    }
                }
                None if eof && !self.finished => {
                    self.finished = true;
                    self.assembler.finish();
                }
                None => return Ok(None),
            }
        }
    }

    fn feed(&mut self, raw: RawPacket) -> Result<(), RxpError> {
        count_id(&mut self.packet_counts, &mut self.other_packets, raw.id);
        match Packet::decode(raw.id, &raw.payload) {
            Ok(packet) => {
                self.assembler.push(packet, raw.offset);
                Ok(())
            }
            Err(e) => {
                self.decode_errors += 1;
                Err(e.into())
            }
        }
    }
}
