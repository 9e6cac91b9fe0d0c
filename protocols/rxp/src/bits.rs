//! LSB-first bit fields over an un-escaped RXP payload.
//!
//! RXP packs fields at fixed bit offsets from the first payload bit. Bits are numbered from the
//! least significant bit of the first 32-bit little-endian word and continue into the next word,
//! which is the same as little-endian bit order over the bytes. Every read is bounds-checked:
//! a field that does not lie completely inside the payload reads as `None`.

/// Read-only view of an un-escaped payload with bounds-checked bit-field accessors.
#[derive(Debug, Clone, Copy)]
pub struct BitReader<'a> {
    data: &'a [u8],
}

impl<'a> BitReader<'a> {
    /// Wraps an un-escaped payload (normally a whole number of 32-bit words).
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// The payload bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.data
    }

    /// Payload length in bits.
    pub fn len_bits(&self) -> usize {
        self.data.len() * 8
    }

    /// Whether the field `[offset, offset + width)` lies inside the payload.
    pub fn has(&self, offset: usize, width: u32) -> bool {
        offset
            .checked_add(width as usize)
            .is_some_and(|end| end <= self.len_bits())
    }

    /// Unsigned field of `width` bits (1..=64) at bit `offset`; `None` past the end or for a
    /// width outside 1..=64.
    #[inline]
    pub fn uint(&self, offset: usize, width: u32) -> Option<u64> {
        if width == 0 || width > 64 || !self.has(offset, width) {
            return None;
        }
        let first = offset / 8;
        let shift = (offset % 8) as u32;
        let v = if let Some(chunk) = self.data.get(first..first + 8) {
            let mut eight = [0u8; 8];
            eight.copy_from_slice(chunk);
            let mut v = u64::from_le_bytes(eight) >> shift;
            if shift + width > 64 {
                v |= u64::from(*self.data.get(first + 8)?) << (64 - shift);
            }
            v
        } else {
            // Near the end of the payload: assemble byte by byte.
            let nbytes = (shift + width).div_ceil(8) as usize;
            let mut acc: u128 = 0;
            for (i, b) in self.data.get(first..first + nbytes)?.iter().enumerate() {
                acc |= u128::from(*b) << (8 * i);
            }
            (acc >> shift) as u64
        };
        Some(if width == 64 {
            v
        } else {
            v & ((1u64 << width) - 1)
        })
    }

    /// Signed two's complement field of `width` bits (1..=64), sign-extended to i64.
    #[inline]
    pub fn int(&self, offset: usize, width: u32) -> Option<i64> {
        let v = self.uint(offset, width)?;
        let unused = 64 - width;
        Some(((v << unused) as i64) >> unused)
    }

    /// IEEE-754 single at bit `offset`.
    pub fn f32(&self, offset: usize) -> Option<f32> {
        self.uint(offset, 32).map(|v| f32::from_bits(v as u32))
    }

    /// IEEE-754 double at bit `offset`.
    pub fn f64(&self, offset: usize) -> Option<f64> {
        self.uint(offset, 64).map(f64::from_bits)
    }

    /// `len` raw bytes starting at a byte-aligned bit `offset` (`None` if not byte aligned or
    /// past the end).
    pub fn byte_slice(&self, offset: usize, len: usize) -> Option<&'a [u8]> {
        if offset % 8 != 0 {
            return None;
        }
        let start = offset / 8;
        self.data.get(start..start.checked_add(len)?)
    }

    /// A NUL-padded `char[len]` field as text (up to the first NUL, invalid UTF-8 replaced).
    pub fn text(&self, offset: usize, len: usize) -> Option<String> {
        let raw = self.byte_slice(offset, len)?;
        let end = raw.iter().position(|&b| b == 0).unwrap_or(raw.len());
        Some(String::from_utf8_lossy(&raw[..end]).into_owned())
    }
}

/// Builds an un-escaped payload as 32-bit words, LSB-first, the inverse of [`BitReader`].
///
/// The payload grows to cover every field written; [`BitWriter::reserve_bits`] fixes the length
/// of packets whose last fields are zero.
#[derive(Debug, Default, Clone)]
pub struct BitWriter {
    words: Vec<u32>,
}

impl BitWriter {
    /// An empty payload.
    pub fn new() -> Self {
        Self::default()
    }

    /// Clears the payload, keeping the allocation.
    pub fn clear(&mut self) {
        self.words.clear();
    }

    /// The payload words written so far.
    pub fn words(&self) -> &[u32] {
        &self.words
    }

    /// Makes the payload at least `bits` long (rounded up to whole words, new words zero).
    pub fn reserve_bits(&mut self, bits: usize) {
        let n = bits.div_ceil(32);
        if self.words.len() < n {
            self.words.resize(n, 0);
        }
    }

    /// Writes the low `width` bits (1..=64) of `value` at bit `offset`; higher bits of `value`
    /// are ignored.
    #[inline]
    pub fn put_uint(&mut self, offset: usize, width: u32, value: u64) {
        if width == 0 || width > 64 {
            return;
        }
        self.reserve_bits(offset + width as usize);
        let v = if width == 64 {
            value
        } else {
            value & ((1u64 << width) - 1)
        };
        let mut done = 0u32;
        while done < width {
            let bit = offset + done as usize;
            let word = bit / 32;
            let shift = (bit % 32) as u32;
            let take = (32 - shift).min(width - done);
            let mask = if take == 32 {
                u32::MAX
            } else {
                (1u32 << take) - 1
            };
            let chunk = ((v >> done) as u32) & mask;
            self.words[word] = (self.words[word] & !(mask << shift)) | (chunk << shift);
            done += take;
        }
    }

    /// Writes a signed value as a `width`-bit two's complement field.
    #[inline]
    pub fn put_int(&mut self, offset: usize, width: u32, value: i64) {
        self.put_uint(offset, width, value as u64);
    }

    /// Writes an IEEE-754 single.
    pub fn put_f32(&mut self, offset: usize, value: f32) {
        self.put_uint(offset, 32, u64::from(value.to_bits()));
    }

    /// Writes an IEEE-754 double.
    pub fn put_f64(&mut self, offset: usize, value: f64) {
        self.put_uint(offset, 64, value.to_bits());
    }

    /// Writes `text` as a NUL-padded `char[len]` at a byte-aligned offset (truncated to `len`).
    pub fn put_text(&mut self, offset: usize, len: usize, text: &str) {
        self.reserve_bits(offset + 8 * len);
        let bytes = text.as_bytes();
        for i in 0..len {
            let b = bytes.get(i).copied().unwrap_or(0);
            self.put_uint(offset + 8 * i, 8, u64::from(b));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_cross_word_boundaries_lsb_first() {
        // word0 = 0x8000_0001, word1 = 0x0000_0003
        let data = [0x01, 0x00, 0x00, 0x80, 0x03, 0x00, 0x00, 0x00];
        let r = BitReader::new(&data);
        assert_eq!(r.uint(0, 1), Some(1));
        assert_eq!(r.uint(31, 3), Some(0b111));
        assert_eq!(r.int(31, 3), Some(-1));
        assert_eq!(r.uint(0, 64), Some(0x0000_0003_8000_0001));
        assert_eq!(r.uint(1, 64), None);
        assert_eq!(r.uint(60, 5), None);
        assert_eq!(r.uint(0, 0), None);
        assert_eq!(r.uint(usize::MAX - 2, 8), None);
    }

    #[test]
    fn writer_is_the_inverse_of_reader() {
        let mut w = BitWriter::new();
        w.put_int(5, 23, -12345);
        w.put_uint(28, 36, 0xA_BCDE_F012);
        w.put_text(64, 5, "ab");
        let bytes: Vec<u8> = w.words().iter().flat_map(|x| x.to_le_bytes()).collect();
        let r = BitReader::new(&bytes);
        assert_eq!(r.int(5, 23), Some(-12345));
        assert_eq!(r.uint(28, 36), Some(0xA_BCDE_F012));
        assert_eq!(r.text(64, 5).as_deref(), Some("ab"));
        assert_eq!(w.words().len(), 4);
    }
}
