//! NMEA 0183 line framer (both checksum policies) and the time-sentence parser on every line,
//! arbitrary chunking.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite_fuzz::{chunk_plan, chunks};
use onesite_nmea::{parse_time_sentence, NmeaFramer};

fuzz_target!(|data: &[u8]| {
    let (lens, stream) = chunk_plan(data);
    let optional = data.first().is_some_and(|h| h & 0x80 != 0);
    let mut framer = if optional {
        NmeaFramer::with_optional_checksum()
    } else {
        NmeaFramer::new()
    };
    let mut buf = BytesMut::new();
    let on_line = |line: onesite_nmea::NmeaLine| {
        let _ = (line.address(), line.start_char());
        let _ = parse_time_sentence(line.as_str());
    };
    for chunk in chunks(&lens, stream) {
        buf.extend_from_slice(chunk);
        loop {
            match framer.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(line)) => on_line(line),
                Err(_) => {}
            }
        }
    }
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(line)) => on_line(line),
            Err(_) => {}
        }
    }
});
