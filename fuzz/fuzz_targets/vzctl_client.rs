//! VZ-400 control port, client side: replies from the scanner, paired with requests the
//! client sent (chosen by the input from the daemon's commands), arbitrary chunking.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_vzctl::{ClientCodec, ServerCodec};

/// Requests the daemon sends, as request lines (parsed with the server codec).
const REQUESTS: &str = "MEAS_ABORT()\r\nMEAS_BUSY(1)\r\nMEAS_BUSY(0)\r\nMEAS_SET_PROG(1)\r\n\
SCN_SET_RECT_FOV(30,130,0.04,0,360,0.04)\r\nMEAS_START()\r\nMEAS_PROGRESS\r\nSCN_SET_SCAN(30,130,0.04)\r\n\
INST_IDENT\r\nMEAS_STATE\r\nHK_TEMP\r\nSCN_FRAME_PROGRESS\r\n";

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut requests = Vec::new();
    let mut server = ServerCodec::new();
    let mut rbuf = BytesMut::from(REQUESTS.as_bytes());
    loop {
        match server.decode_request(&mut rbuf) {
            Ok(Some(r)) => requests.push(r),
            Ok(None) => break,
            Err(_) => {}
        }
    }
    let mut codec = ClientCodec::new();
    let mut out = BytesMut::new();
    let pick = stream.first().copied().unwrap_or(0);
    for (k, req) in requests.iter().enumerate() {
        if (pick >> (k % 8)) & 1 == 1 {
            let _ = codec.send(req.clone(), &mut out);
        }
    }
    let mut buf = BytesMut::new();
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        while let Some(x) = codec.decode_exchange(&mut buf) {
            let _ = x;
        }
    }
    loop {
        match codec.decode_reply_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(_)) | Err(_) => {}
        }
    }
    let _ = (codec.stats(), codec.line_stats(), codec.pending());
});
