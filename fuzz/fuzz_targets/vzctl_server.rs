//! VZ-400 control port, server side: request lines from a client, arbitrary chunking; every
//! decoded request's reply is encoded back.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_vzctl::{Reply, ServerCodec};

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut codec = ServerCodec::new();
    let mut buf = BytesMut::new();
    let mut out = BytesMut::new();
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match codec.decode_request(&mut buf) {
                Ok(None) => break,
                Ok(Some(req)) => {
                    let _ = req.name();
                    codec.encode_reply(&Reply::ok(Some("1".into())), &mut out);
                    out.clear();
                }
                Err(_) => {}
            }
        }
    }
    let _ = (codec.stats(), codec.line_stats());
});
