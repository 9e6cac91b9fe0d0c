//! POS LV TCP stream framer (`$GRP`/`$MSG`), arbitrary chunking, then end of stream.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_poslv::Framer;

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut framer = Framer::new();
    let mut buf = BytesMut::new();
    let mut frames = 0u64;
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match framer.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(_)) => frames += 1,
                Err(_) => {}
            }
        }
        assert!(
            buf.len() <= framer.max_frame_len() + 8,
            "buffered beyond the cap"
        );
    }
    // Drain: every call consumes or ends (a framer that does neither hangs: a finding).
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(_)) => frames += 1,
            Err(_) => {}
        }
    }
    let _ = frames;
});
