//! RXP framer (markers, escapes, short ids, caps), arbitrary chunking.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_rxp::RxpFramer;

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut framer = RxpFramer::new();
    let mut buf = BytesMut::new();
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match framer.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(_)) | Err(_) => {}
            }
        }
    }
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(_)) | Err(_) => {}
        }
    }
    let _ = framer.stats();
});
