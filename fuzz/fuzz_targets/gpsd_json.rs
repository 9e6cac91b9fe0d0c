//! gpsd JSON reports: the report decoder (framer + typed decoding) on an arbitrarily chunked
//! stream, every decoded report re-encoded and decoded again (same class), every PPS pair into
//! the time model; and the same bytes through the server side's request framer and parser.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_gpsd::{
    decode_report, encode_report, parse_command, CommandFramer, Report, ReportDecoder,
};
use onesite_nmea::TimeModel;

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let mut decoder = ReportDecoder::new();
    let mut model = TimeModel::new(Default::default());
    let mut buf = BytesMut::new();
    let mut on_report = |r: Report| {
        let again = decode_report(encode_report(&r).trim_end().as_bytes())
            .expect("an encoded report decodes");
        assert_eq!(again.class(), r.class());
        if let Report::Pps(p) = &r {
            if let (Some(real), Some(clock)) = (p.real_unix_ns(), p.clock_unix_ns()) {
                model.on_dated_edge(clock, real);
                let _ = model.status(clock);
            }
        }
    };
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match decoder.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(r)) => on_report(r),
                Err(_) => {}
            }
        }
    }
    loop {
        match decoder.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(r)) => on_report(r),
            Err(_) => {}
        }
    }
    assert!(buf.is_empty());
    let mut framer = CommandFramer::new();
    let mut buf = BytesMut::from(stream);
    loop {
        match framer.decode(&mut buf) {
            Ok(None) => break,
            Ok(Some(text)) => {
                let _ = parse_command(&text);
            }
            Err(_) => {}
        }
    }
});
