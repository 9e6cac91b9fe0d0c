//! POS LV UDP display-port datagrams: each chunk is one datagram.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_poslv::DatagramDecoder;

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut decoder = DatagramDecoder::new();
    for datagram in chunks(&lens, stream) {
        let _ = decoder.decode(datagram);
    }
    let _ = decoder.stats();
});
