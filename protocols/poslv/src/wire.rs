//! Little-endian field access: a bounds-checked [`Reader`], a [`Writer`] over `BytesMut`, the
//! ICD invalid-value conventions (`None` <-> all-ones/maximum), padding and the checksum.

use bytes::{BufMut, BytesMut};

use crate::error::DecodeError;

/// Sum of the little-endian 16-bit words of `bytes` modulo 2^16 (a trailing odd byte counts
/// as the low byte of a word). A valid frame sums to 0 (ICD §3.2.3).
pub fn word_sum(bytes: &[u8]) -> u16 {
    let mut chunks = bytes.chunks_exact(2);
    let mut sum = chunks.by_ref().fold(0u16, |acc, w| {
        acc.wrapping_add(u16::from_le_bytes([w[0], w[1]]))
    });
    if let [last] = chunks.remainder() {
        sum = sum.wrapping_add(u16::from(*last));
    }
    sum
}

/// Pad bytes after `data_len` data bytes that start at `header_len` with 4 trailer bytes
/// (checksum + `$#`), so that the frame length is a multiple of 4.
pub(crate) const fn pad_len(header_len: usize, data_len: usize) -> usize {
    (4 - (header_len + data_len + 4) % 4) % 4
}

/// Runs `read` over a frame `body` (bytes between the header of `header_len` bytes and the
/// checksum), checking that the body is exactly the data read plus the pad, and for fixed
/// layouts the expected length before reading anything.
pub(crate) fn parse_body<T>(
    body: &[u8],
    header_len: usize,
    fixed_data_len: Option<usize>,
    read: impl FnOnce(&mut Reader<'_>) -> Result<T, DecodeError>,
) -> Result<T, DecodeError> {
    if let Some(data) = fixed_data_len {
        let expected = data + pad_len(header_len, data);
        if body.len() != expected {
            return Err(DecodeError::BadLength {
                expected,
                found: body.len(),
            });
        }
    }
    let mut r = Reader::new(body);
    let value = read(&mut r)?;
    let used = r.position();
    let expected = used + pad_len(header_len, used);
    if body.len() != expected {
        return Err(DecodeError::BadLength {
            expected,
            found: body.len(),
        });
    }
    Ok(value)
}

/// Bounds-checked little-endian cursor over a frame body. Reads never panic.
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Reader { buf, pos: 0 }
    }

    pub(crate) fn position(&self) -> usize {
        self.pos
    }

    pub(crate) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    pub(crate) fn bytes(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.checked_add(n).filter(|&end| end <= self.buf.len());
        match end {
            Some(end) => {
                let out = &self.buf[self.pos..end];
                self.pos = end;
                Ok(out)
            }
            None => Err(DecodeError::Truncated {
                field,
                offset: self.pos,
            }),
        }
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], DecodeError> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.bytes(N, field)?);
        Ok(out)
    }

    pub(crate) fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.array::<1>(field)?[0])
    }
    pub(crate) fn i8(&mut self, field: &'static str) -> Result<i8, DecodeError> {
        Ok(i8::from_le_bytes(self.array(field)?))
    }
    pub(crate) fn u16(&mut self, field: &'static str) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.array(field)?))
    }
    pub(crate) fn u32(&mut self, field: &'static str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }
    pub(crate) fn i32(&mut self, field: &'static str) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.array(field)?))
    }
    pub(crate) fn f32(&mut self, field: &'static str) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.array(field)?))
    }
    pub(crate) fn f64(&mut self, field: &'static str) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.array(field)?))
    }

    /// An f32 with NaN/Inf (the POS writes all ones) as `None`.
    pub(crate) fn opt_f32(&mut self, field: &'static str) -> Result<Option<f32>, DecodeError> {
        self.f32(field).map(|v| v.is_finite().then_some(v))
    }
    /// An f64 with NaN/Inf as `None`.
    pub(crate) fn opt_f64(&mut self, field: &'static str) -> Result<Option<f64>, DecodeError> {
        self.f64(field).map(|v| v.is_finite().then_some(v))
    }
    /// Three f32; `None` when any of them is invalid.
    pub(crate) fn opt_f32x3(
        &mut self,
        field: &'static str,
    ) -> Result<Option<[f32; 3]>, DecodeError> {
        let v = [self.f32(field)?, self.f32(field)?, self.f32(field)?];
        Ok(v.iter().all(|x| x.is_finite()).then_some(v))
    }
    /// A u8 with 0xFF as `None`.
    pub(crate) fn opt_u8(&mut self, field: &'static str) -> Result<Option<u8>, DecodeError> {
        self.u8(field).map(|v| (v != u8::MAX).then_some(v))
    }
    /// A u16 with 0xFFFF as `None`.
    pub(crate) fn opt_u16(&mut self, field: &'static str) -> Result<Option<u16>, DecodeError> {
        self.u16(field).map(|v| (v != u16::MAX).then_some(v))
    }
    /// A u32 with 0xFFFFFFFF as `None`.
    pub(crate) fn opt_u32(&mut self, field: &'static str) -> Result<Option<u32>, DecodeError> {
        self.u32(field).map(|v| (v != u32::MAX).then_some(v))
    }
    /// An i32 with 0x7FFFFFFF as `None`.
    pub(crate) fn opt_i32(&mut self, field: &'static str) -> Result<Option<i32>, DecodeError> {
        self.i32(field).map(|v| (v != i32::MAX).then_some(v))
    }

    /// A fixed-width NUL-padded character field, read as Latin-1, trailing NULs removed.
    pub(crate) fn text(&mut self, n: usize, field: &'static str) -> Result<String, DecodeError> {
        let raw = self.bytes(n, field)?;
        let end = raw.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
        Ok(raw[..end].iter().map(|&b| char::from(b)).collect())
    }
}

/// Little-endian writer with the invalid-value conventions of the ICD for `None`.
pub(crate) struct Writer<'a> {
    out: &'a mut BytesMut,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(out: &'a mut BytesMut) -> Self {
        Writer { out }
    }

    pub(crate) fn u8(&mut self, v: u8) {
        self.out.put_u8(v);
    }
    pub(crate) fn i8(&mut self, v: i8) {
        self.out.put_i8(v);
    }
    pub(crate) fn u16(&mut self, v: u16) {
        self.out.put_u16_le(v);
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.out.put_u32_le(v);
    }
    pub(crate) fn i32(&mut self, v: i32) {
        self.out.put_i32_le(v);
    }
    pub(crate) fn f32(&mut self, v: f32) {
        self.out.put_f32_le(v);
    }
    pub(crate) fn bytes(&mut self, v: &[u8]) {
        self.out.put_slice(v);
    }
    pub(crate) fn zeros(&mut self, n: usize) {
        self.out.put_bytes(0, n);
    }

    /// `None` is written with all bits set, as the POS does.
    pub(crate) fn opt_f32(&mut self, v: Option<f32>) {
        self.out.put_u32_le(v.map_or(u32::MAX, f32::to_bits));
    }
    pub(crate) fn opt_f64(&mut self, v: Option<f64>) {
        self.out.put_u64_le(v.map_or(u64::MAX, f64::to_bits));
    }
    pub(crate) fn opt_f32x3(&mut self, v: Option<[f32; 3]>) {
        match v {
            Some(v) => v.iter().for_each(|&x| self.f32(x)),
            None => (0..3).for_each(|_| self.opt_f32(None)),
        }
    }
    pub(crate) fn opt_u8(&mut self, v: Option<u8>) {
        self.u8(v.unwrap_or(u8::MAX));
    }
    pub(crate) fn opt_u16(&mut self, v: Option<u16>) {
        self.u16(v.unwrap_or(u16::MAX));
    }
    pub(crate) fn opt_u32(&mut self, v: Option<u32>) {
        self.u32(v.unwrap_or(u32::MAX));
    }
    pub(crate) fn opt_i32(&mut self, v: Option<i32>) {
        self.i32(v.unwrap_or(i32::MAX));
    }

    /// A fixed-width field: Latin-1 characters (others become `?`), truncated to `n` bytes
    /// and NUL-padded.
    pub(crate) fn text(&mut self, s: &str, n: usize) {
        let mut written = 0;
        for c in s.chars().take(n) {
            self.out.put_u8(u8::try_from(u32::from(c)).unwrap_or(b'?'));
            written += 1;
        }
        self.zeros(n - written);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pad_makes_frames_multiple_of_four() {
        // Group 1: header 34 + data 101 -> pad 1 (total 140); message 0: 10 + 37 -> pad 1.
        assert_eq!(pad_len(34, 101), 1);
        assert_eq!(pad_len(34, 48), 2);
        assert_eq!(pad_len(34, 30), 0);
        assert_eq!(pad_len(10, 37), 1);
        assert_eq!(pad_len(10, 2), 0);
    }

    #[test]
    fn reader_reports_truncation_with_offset() {
        let mut r = Reader::new(&[1, 2, 3]);
        assert_eq!(r.u16("a"), Ok(0x0201));
        assert_eq!(
            r.u16("b"),
            Err(DecodeError::Truncated {
                field: "b",
                offset: 2
            })
        );
    }

    #[test]
    fn word_sum_is_modular_little_endian() {
        assert_eq!(word_sum(&[0xff, 0xff, 0x01, 0x00]), 0);
        assert_eq!(word_sum(&[0x34, 0x12, 0x01]), 0x1235);
    }
}
