//! Feeding a zero-copy decoder ([`crate::scan::ScanDecoder::decode_slice`]) from reads of any
//! size without copying the stream: [`SliceFeeder`] keeps only a packet that straddles two
//! reads; [`read_ahead`] overlaps the reads with the decoding on a second thread.

use std::io::{self, ErrorKind, Read};
use std::sync::mpsc;

/// Bytes a straddling packet is completed with at a time before decoding goes back to the
/// caller's buffer.
const STITCH: usize = 64 * 1024;

/// Hands successive pieces of a stream to a decoder that reads from a slice and says how much
/// of it it consumed: each piece is decoded where it lies; only the undecoded end of a piece
/// (an incomplete packet) is kept, and completed from the next piece a little at a time.
#[derive(Debug, Default)]
pub struct SliceFeeder {
    pending: Vec<u8>,
}

impl SliceFeeder {
    /// An empty feeder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes kept from earlier pieces, not decoded yet.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Decodes the next piece. `decode(data)` decodes from the start of `data` (the stream
    /// bytes after those consumed so far) and returns how many bytes it consumed.
    pub fn feed(&mut self, bytes: &[u8], mut decode: impl FnMut(&[u8]) -> usize) {
        let mut rest = bytes;
        while !self.pending.is_empty() && !rest.is_empty() {
            let (head, tail) = rest.split_at(rest.len().min(STITCH));
            self.pending.extend_from_slice(head);
            let pos = decode(&self.pending);
            let left = self.pending.len() - pos;
            if left <= head.len() {
                // What is left lies in `head`: go on in the caller's bytes.
                rest = &rest[head.len() - left..];
                self.pending.clear();
            } else {
                self.pending.drain(..pos);
                rest = tail;
            }
        }
        if self.pending.is_empty() && !rest.is_empty() {
            let pos = decode(rest);
            self.pending.extend_from_slice(&rest[pos..]);
        }
    }

    /// The end of the stream: `decode` gets what is kept (possibly nothing) once more, to be
    /// decoded as the end.
    pub fn finish(&mut self, mut decode: impl FnMut(&[u8]) -> usize) {
        decode(&self.pending);
        self.pending.clear();
    }
}

/// Reads `input` to its end in `chunk`-byte reads on a second thread, handing each piece to
/// `f` on this one while the next is read (three buffers in turn, so memory stays at three
/// chunks). Returns the bytes read; the first read error ends it.
pub fn read_ahead<R: Read + Send>(input: R, chunk: usize, f: impl FnMut(&[u8])) -> io::Result<u64> {
    read_ahead_with(input, chunk, |_| {}, f)
}

/// [`read_ahead`], with `on_read` given each piece on the reading thread before `f` gets it on
/// this one: work on the raw bytes (a hash) overlapped with the decoding.
pub fn read_ahead_with<R: Read + Send>(
    mut input: R,
    chunk: usize,
    mut on_read: impl FnMut(&[u8]) + Send,
    mut f: impl FnMut(&[u8]),
) -> io::Result<u64> {
    let (full_tx, full_rx) = mpsc::sync_channel::<io::Result<Vec<u8>>>(2);
    let (empty_tx, empty_rx) = mpsc::channel::<Vec<u8>>();
    for _ in 0..3 {
        let _ = empty_tx.send(vec![0u8; chunk]);
    }
    std::thread::scope(|scope| {
        scope.spawn(move || {
            while let Ok(mut buf) = empty_rx.recv() {
                buf.resize(chunk, 0);
                let n = loop {
                    match input.read(&mut buf) {
                        Ok(n) => break Ok(n),
                        Err(e) if e.kind() == ErrorKind::Interrupted => {}
                        Err(e) => break Err(e),
                    }
                };
                match n {
                    Ok(0) => return,
                    Ok(n) => {
                        buf.truncate(n);
                        on_read(&buf);
                        if full_tx.send(Ok(buf)).is_err() {
                            return;
                        }
                    }
                    Err(e) => {
                        let _ = full_tx.send(Err(e));
                        return;
                    }
                }
            }
        });
        let mut total = 0u64;
        // Ends when the reader thread is done (its sender dropped).
        for piece in &full_rx {
            let buf = piece?;
            total += buf.len() as u64;
            f(&buf);
            let _ = empty_tx.send(buf);
        }
        Ok(total)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A "decoder" that consumes whole 10-byte records and remembers them.
    fn records(out: &mut Vec<Vec<u8>>, data: &[u8], eof: bool) -> usize {
        let mut pos = 0;
        while pos + 10 <= data.len() {
            out.push(data[pos..pos + 10].to_vec());
            pos += 10;
        }
        if eof && pos < data.len() {
            out.push(data[pos..].to_vec());
            pos = data.len();
        }
        pos
    }

    #[test]
    fn feeder_decodes_every_record_once_from_any_split() {
        let bytes: Vec<u8> = (0..100_003u32).map(|i| (i % 251) as u8).collect();
        let want: Vec<Vec<u8>> = bytes.chunks(10).map(<[u8]>::to_vec).collect();
        for piece in [1, 3, 10, 9_999, 70_001, 200_000] {
            let mut got = Vec::new();
            let mut feeder = SliceFeeder::new();
            for p in bytes.chunks(piece) {
                feeder.feed(p, |d| records(&mut got, d, false));
                assert!(feeder.pending() < 10);
            }
            feeder.finish(|d| records(&mut got, d, true));
            assert_eq!(got, want, "pieces of {piece}");
        }
    }

    #[test]
    fn read_ahead_hands_out_the_whole_input_in_order() {
        let bytes: Vec<u8> = (0..1_000_000u32).map(|i| (i % 253) as u8).collect();
        let mut got = Vec::new();
        let n = read_ahead(&bytes[..], 65_536, |p| got.extend_from_slice(p)).unwrap();
        assert_eq!(n, bytes.len() as u64);
        assert_eq!(got, bytes);
    }

    #[test]
    fn read_ahead_with_gives_the_reader_every_piece_in_order() {
        let bytes: Vec<u8> = (0..300_001u32).map(|i| (i % 241) as u8).collect();
        let (mut seen, mut got) = (Vec::new(), Vec::new());
        let n = read_ahead_with(
            &bytes[..],
            4_096,
            |p| seen.extend_from_slice(p),
            |p| got.extend_from_slice(p),
        )
        .unwrap();
        assert_eq!(n, bytes.len() as u64);
        assert_eq!(seen, bytes);
        assert_eq!(got, bytes);
    }
}
