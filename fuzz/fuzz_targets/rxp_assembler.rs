//! The measurement assembler fed with structure-aware streams (valid packed and plain shots,
//! PPS, markers, odd packets, garbage) through `RxpReader`.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::rxp_gen::{generate, ScanInput};
use onesite_rxp::{Measurement, RxpReader};

fuzz_target!(|input: ScanInput| {
    let g = generate(&input);
    let mut reader = RxpReader::new();
    let lens: Vec<usize> = input
        .chunk_lens
        .iter()
        .map(|&l| usize::from(l) + 1)
        .collect();
    let mut buf = BytesMut::new();
    let mut echoes = 0u64;
    for chunk in onesite_fuzz::chunks(&lens, &g.bytes) {
        buf.extend_from_slice(chunk);
        loop {
            match reader.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(Measurement::Echo(_))) => echoes += 1,
                Ok(Some(_)) | Err(_) => {}
            }
        }
    }
    loop {
        match reader.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(Measurement::Echo(_))) => echoes += 1,
            Ok(Some(_)) | Err(_) => {}
        }
    }
    let _ = echoes;
});
