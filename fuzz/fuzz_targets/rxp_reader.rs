//! RXP bytes through framer, packet decoder and measurement assembler (`RxpReader`), arbitrary
//! chunking.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_rxp::RxpReader;

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::new();
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match reader.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(_)) | Err(_) => {}
            }
        }
    }
    loop {
        match reader.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(_)) | Err(_) => {}
        }
    }
});
