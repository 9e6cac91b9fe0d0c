//! Encoder: writes RXP streams (preamble, header with short-id table, any packet, packed and
//! plain shots/echoes), escaping payload words >= 0xFFFFFF00.

use bytes::{BufMut, BytesMut};

use crate::bits::BitWriter;
use crate::framer::{ESCAPE_WORD, MARKER_CRC32, MARKER_LONG_ID, MARKER_VOID, PREAMBLE};
use crate::id::PacketId;
use crate::packet::packing::{pack_echoes, pack_shots};
use crate::packet::{
    Body, EchoPacket, Header, LaserShot2Angles, LaserShot2AnglesHr, PackedKeyEcho, PackedKeyShot,
    RawEcho, ShotValues,
};

/// Appends RXP packets to an in-memory buffer. Reuses its scratch space: writing a packet does
/// not allocate once the output buffer has grown.
#[derive(Debug, Default, Clone)]
pub struct RxpWriter {
    out: BytesMut,
    scratch: BitWriter,
    frame: BitWriter,
    short_ids: Vec<(PacketId, u8)>,
}

impl RxpWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty writer with `capacity` bytes reserved.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            out: BytesMut::with_capacity(capacity),
            ..Self::default()
        }
    }

    /// The bytes written and not yet taken.
    pub fn as_bytes(&self) -> &[u8] {
        &self.out
    }

    /// Number of bytes written and not yet taken.
    pub fn len(&self) -> usize {
        self.out.len()
    }

    /// Whether nothing is waiting to be taken.
    pub fn is_empty(&self) -> bool {
        self.out.is_empty()
    }

    /// Takes the bytes written so far (zero-copy split), keeping the short-id table.
    pub fn take(&mut self) -> BytesMut {
        self.out.split()
    }

    /// Writes the 16-byte preamble (once, at the start of a stream).
    pub fn preamble(&mut self) -> &mut Self {
        self.out.put_slice(&PREAMBLE);
        self
    }

    /// Writes a `header` (always with a long id) and adopts its `id_table`: later packets of
    /// those ids are written with short ids 1..=252.
    pub fn header(&mut self, header: &Header) -> &mut Self {
        self.short_ids.clear();
        self.write(header);
        self.short_ids = header
            .id_table
            .iter()
            .take(252)
            .enumerate()
            .map(|(k, id)| (*id, (k + 1) as u8))
            .collect();
        self
    }

    /// Writes any packet.
    pub fn write(&mut self, body: &(impl Body + ?Sized)) -> &mut Self {
        self.scratch.clear();
        body.encode(&mut self.scratch);
        let id = body.id();
        self.begin(id);
        put_escaped(&mut self.out, self.scratch.words());
        self
    }

    /// Writes a packet without payload (`meas_start`, `line_stop`, ...).
    pub fn marker(&mut self, id: PacketId) -> &mut Self {
        self.begin(id);
        self
    }

    /// Writes a packet from raw un-escaped payload words.
    pub fn raw(&mut self, id: PacketId, payload: &[u32]) -> &mut Self {
        self.begin(id);
        put_escaped(&mut self.out, payload);
        self
    }

    /// Writes `shots` as packed key + frame pairs (`_hr` forms 63/0 + 64/0 if `hr`, else 45/0 +
    /// 46/0), starting a new key wherever a difference does not fit its field. Line angles must
    /// be in 0..2^24 and frame angles in 0..2^32 where a key carries them. The reader deals
    /// echoes to the group they follow: when the shots may need more than one group, use
    /// [`RxpWriter::packed_shots_with_echoes`].
    pub fn packed_shots(&mut self, hr: bool, shots: &[ShotValues]) -> &mut Self {
        let mut rest = shots;
        while let Some(first) = rest.first() {
            let mut frame = std::mem::take(&mut self.frame);
            let n = pack_shots(hr, rest, &mut frame).max(1);
            self.write(&PackedKeyShot::from_values(hr, first));
            if n > 1 {
                let id = if hr {
                    PacketId::PACKED_FRAME_SHOT_HR
                } else {
                    PacketId::PACKED_FRAME_SHOT
                };
                self.raw(id, frame.words());
            }
            self.frame = frame;
            rest = &rest[n.min(rest.len())..];
        }
        self
    }

    /// Writes `echoes` as packed key + frame pairs (`_hr` forms 65/0 + 66/0 if `hr`, else 47/0 +
    /// 48/0), first-order deltas, a new key wherever a difference does not fit. Frames carry only
    /// the low 4 bits of `flags`: an echo with larger flags gets a key of its own.
    pub fn packed_echoes(&mut self, hr: bool, echoes: &[RawEcho]) -> &mut Self {
        let mut rest = echoes;
        while let Some(first) = rest.first() {
            let mut frame = std::mem::take(&mut self.frame);
            let n = pack_echoes(hr, rest, &mut frame).max(1);
            self.write(&PackedKeyEcho { hr, echo: *first });
            if n > 1 {
                let id = if hr {
                    PacketId::PACKED_FRAME_ECHO_HR
                } else {
                    PacketId::PACKED_FRAME_ECHO
                };
                self.raw(id, frame.words());
            }
            self.frame = frame;
            rest = &rest[n.min(rest.len())..];
        }
        self
    }

    /// Writes shots and their echoes in the packed form: each key + frame group of shots is
    /// followed by the echoes of its shots (the order the assembler deals them in), `num_echoes`
    /// per shot taken from `echoes` in order. `echoes.len()` should equal the sum of the shots'
    /// `num_echoes`; surplus echoes are written after the last group, a shortfall leaves the
    /// last shots short.
    pub fn packed_shots_with_echoes(
        &mut self,
        hr: bool,
        shots: &[ShotValues],
        echoes: &[RawEcho],
    ) -> &mut Self {
        let mut rest = shots;
        let mut echoes_left = echoes;
        while !rest.is_empty() {
            let mut frame = std::mem::take(&mut self.frame);
            let n = pack_shots(hr, rest, &mut frame).clamp(1, rest.len());
            self.frame = frame;
            // Re-planning the prefix gives the same single group.
            self.packed_shots(hr, &rest[..n]);
            let want: usize = rest[..n].iter().map(|s| usize::from(s.num_echoes)).sum();
            let take = want.min(echoes_left.len());
            self.packed_echoes(hr, &echoes_left[..take]);
            echoes_left = &echoes_left[take..];
            rest = &rest[n..];
        }
        if !echoes_left.is_empty() {
            self.packed_echoes(hr, echoes_left);
        }
        self
    }

    /// Writes one shot in the plain form (`laser_shot_2angles` 10/2, or `laser_shot_2angles_hr`
    /// 67/0 if `hr`) followed by one `echo` 42/0 per echo. Angles are truncated to the fields
    /// (u32; 24 bits for the hr line angle).
    pub fn plain_shot(&mut self, hr: bool, shot: &ShotValues, echoes: &[RawEcho]) -> &mut Self {
        if hr {
            self.write(&LaserShot2AnglesHr {
                systime: shot.systime,
                line_angle: (shot.line_angle as u32) & 0x00FF_FFFF,
                frame_angle: shot.frame_angle as u32,
            });
        } else {
            self.write(&LaserShot2Angles {
                systime: shot.systime as u32,
                line_angle: shot.line_angle as u32,
                frame_angle: shot.frame_angle as u32,
            });
        }
        for e in echoes {
            self.write(&EchoPacket {
                range: e.range,
                ampl: e.ampl,
                refl: e.refl,
                flags: e.flags,
                dev: e.dev,
            });
        }
        self
    }

    fn begin(&mut self, id: PacketId) {
        if id == PacketId::VOID_DATA {
            self.out.put_u32_le(0xFFFF_FF00 | u32::from(MARKER_VOID));
        } else if id == PacketId::CRC32_CHECK {
            self.out.put_u32_le(0xFFFF_FF00 | u32::from(MARKER_CRC32));
        } else if let Some((_, short)) = self.short_ids.iter().find(|(i, _)| *i == id) {
            self.out.put_u32_le(0xFFFF_FF00 | u32::from(*short));
        } else {
            self.out.put_u32_le(0xFFFF_FF00 | u32::from(MARKER_LONG_ID));
            self.out.put_u32_le(id.to_word());
        }
    }
}

fn put_escaped(out: &mut BytesMut, words: &[u32]) {
    out.reserve(words.len() * 4);
    for &w in words {
        if w >= ESCAPE_WORD {
            out.put_u32_le(ESCAPE_WORD);
            out.put_u32_le(!w);
        } else {
            out.put_u32_le(w);
        }
    }
}
