//! Test-side RXP writer and framer driver, written independently of the crate's encoder
//! (markers and escapes spelled out from the reference §2.1).
#![allow(dead_code)]

use bytes::BytesMut;
use onesite_rxp::{FrameError, FramerStats, PacketId, RxpFramer};

/// Little-endian bytes of words.
pub fn bytes_of(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// How a test packet's marker is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// `0xFFFFFFFF` + id word.
    Long,
    /// `0xFFFFFF00 | n`.
    Short(u8),
    /// `0xFFFFFFFE` (void).
    Void,
    /// `0xFFFFFFFD` (crc32_check).
    Crc,
}

/// One packet as the test writes it: id, marker form, un-escaped payload words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TestPacket {
    pub id: PacketId,
    pub mark: Mark,
    pub payload: Vec<u32>,
}

impl TestPacket {
    pub fn long(id: PacketId, payload: Vec<u32>) -> Self {
        Self {
            id,
            mark: Mark::Long,
            payload,
        }
    }
    pub fn short(id: PacketId, n: u8, payload: Vec<u32>) -> Self {
        Self {
            id,
            mark: Mark::Short(n),
            payload,
        }
    }
}

/// Appends one packet: marker, then payload words with 0xFFFFFFxx replaced by
/// `0xFFFFFF00, !word`.
pub fn put_packet(out: &mut Vec<u32>, p: &TestPacket) {
    match p.mark {
        Mark::Long => {
            out.push(0xFFFF_FFFF);
            out.push((u32::from(p.id.main) << 16) | u32::from(p.id.sub));
        }
        Mark::Short(n) => out.push(0xFFFF_FF00 | u32::from(n)),
        Mark::Void => out.push(0xFFFF_FFFE),
        Mark::Crc => out.push(0xFFFF_FFFD),
    }
    for &w in &p.payload {
        if w >> 8 == 0x00FF_FFFF {
            out.push(0xFFFF_FF00);
            out.push(!w);
        } else {
            out.push(w);
        }
    }
}

/// A whole stream: optional preamble, then the packets.
pub fn stream(preamble: bool, packets: &[TestPacket]) -> Vec<u8> {
    let mut words = Vec::new();
    if preamble {
        words.extend([0x0000_0010, 0x0B00_0000, 0x6765_6952, 0x534D_4C6C]);
    }
    for p in packets {
        put_packet(&mut words, p);
    }
    bytes_of(&words)
}

/// Everything a framer run produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Outcome {
    pub packets: Vec<(PacketId, Vec<u8>)>,
    pub errors: Vec<FrameError>,
    pub stats: FramerStats,
}

/// Feeds `chunks` in order, draining after each, then finishes with `decode_eof`; checks that
/// the zero-copy path (`decode_slice`) gives exactly the same outcome.
pub fn run_chunks<'a>(chunks: impl IntoIterator<Item = &'a [u8]> + Clone) -> Outcome {
    let out = run_chunks_bytes(chunks.clone());
    assert_eq!(
        run_chunks_slice(chunks),
        out,
        "decode_slice differs from decode"
    );
    out
}

/// [`run_chunks`] through `decode_slice` / `decode_slice_eof` over a buffer that keeps the
/// undecoded rest at its front.
pub fn run_chunks_slice<'a>(chunks: impl IntoIterator<Item = &'a [u8]>) -> Outcome {
    let mut framer = RxpFramer::new().with_max_payload_len(4096);
    let mut buf: Vec<u8> = Vec::new();
    let mut out = Outcome::default();
    let record = |r: Result<Option<onesite_rxp::framer::PacketRef<'_>>, FrameError>,
                  out: &mut Outcome| match r {
        Ok(Some(p)) => {
            out.packets.push((p.id, p.payload.to_vec()));
            true
        }
        Ok(None) => false,
        Err(e) => {
            out.errors.push(e);
            true
        }
    };
    let mut total = 0u64;
    for chunk in chunks {
        total += chunk.len() as u64;
        buf.extend_from_slice(chunk);
        let mut pos = 0;
        while record(framer.decode_slice(&buf, &mut pos), &mut out) {}
        buf.drain(..pos);
    }
    let mut pos = 0;
    while record(framer.decode_slice_eof(&buf, &mut pos), &mut out) {}
    assert_eq!(pos, buf.len(), "decode_slice_eof left bytes");
    out.stats = framer.stats().clone();
    assert_byte_balance(&out.stats, framer.stream_offset(), total);
    out
}

/// Every byte fed is in a packet handed out or counted as discarded, once.
fn assert_byte_balance(stats: &FramerStats, consumed: u64, fed: u64) {
    assert_eq!(
        consumed, fed,
        "the framer did not consume every byte at the end"
    );
    assert_eq!(
        stats.packet_bytes + stats.discarded_bytes(),
        fed,
        "bytes in packets plus bytes discarded differ from the bytes fed: {stats:?}"
    );
}

/// [`run_chunks`] through `decode` / `decode_eof` only.
pub fn run_chunks_bytes<'a>(chunks: impl IntoIterator<Item = &'a [u8]>) -> Outcome {
    let mut framer = RxpFramer::new().with_max_payload_len(4096);
    let mut buf = BytesMut::new();
    let mut out = Outcome::default();
    let record = |r: Result<Option<onesite_rxp::RawPacket>, FrameError>, out: &mut Outcome| match r
    {
        Ok(Some(p)) => {
            out.packets.push((p.id, p.payload.to_vec()));
            true
        }
        Ok(None) => false,
        Err(e) => {
            out.errors.push(e);
            true
        }
    };
    let mut total = 0u64;
    for chunk in chunks {
        total += chunk.len() as u64;
        buf.extend_from_slice(chunk);
        while record(framer.decode(&mut buf), &mut out) {}
    }
    while record(framer.decode_eof(&mut buf), &mut out) {}
    assert!(buf.is_empty(), "decode_eof left {} bytes", buf.len());
    out.stats = framer.stats().clone();
    assert_byte_balance(&out.stats, framer.stream_offset(), total);
    out
}

/// Splits `bytes` at the given sorted offsets and runs the framer over the pieces.
pub fn run_split(bytes: &[u8], cuts: &[usize]) -> Outcome {
    let mut pieces = Vec::new();
    let mut start = 0;
    for &c in cuts {
        let c = c.clamp(start, bytes.len());
        pieces.push(&bytes[start..c]);
        start = c;
    }
    pieces.push(&bytes[start..]);
    run_chunks(pieces)
}

/// The (id, un-escaped payload bytes) a framer should hand out for `packets`.
pub fn expected(packets: &[TestPacket]) -> Vec<(PacketId, Vec<u8>)> {
    packets
        .iter()
        .map(|p| (p.id, bytes_of(&p.payload)))
        .collect()
}

/// Test-side LSB-first packer, bit by bit (deliberately unlike the crate's word-chunked one).
#[derive(Default)]
pub struct Pack {
    pub bits: Vec<bool>,
}

impl Pack {
    pub fn new(total_bits: usize) -> Self {
        Self {
            bits: vec![false; total_bits],
        }
    }
    pub fn put(&mut self, offset: usize, width: usize, value: u64) -> &mut Self {
        if self.bits.len() < offset + width {
            self.bits.resize(offset + width, false);
        }
        for i in 0..width {
            self.bits[offset + i] = (value >> i) & 1 == 1;
        }
        self
    }
    pub fn text(&mut self, offset: usize, n: usize, s: &str) -> &mut Self {
        for i in 0..n {
            self.put(
                offset + 8 * i,
                8,
                u64::from(*s.as_bytes().get(i).unwrap_or(&0)),
            );
        }
        self
    }
    pub fn words(&self) -> Vec<u32> {
        self.bits
            .chunks(32)
            .map(|c| {
                c.iter()
                    .enumerate()
                    .fold(0u32, |w, (i, &b)| w | (u32::from(b) << i))
            })
            .collect()
    }
}
