//! The scanner decoder (framer, assembler, clock model, time-tagger), structure-aware: most
//! inputs carry a consistent PPS train and reach a PPS-locked state; labels, weeks, days,
//! counters and units take hostile values too. `ONESITE_FUZZ_LOCKSTAT=1` prints one line per
//! input (`lockstat <locked echoes> <echoes>`) for `fuzz/run.sh`'s locked fraction.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent};
use onesite::timetag::{LockState, TimeLabel};
use onesite_fuzz::rxp_gen::{generate, Control, ScanInput};

fuzz_target!(|input: ScanInput| {
    let g = generate(&input);
    let mut decoder = ScanDecoder::new(ScanConfig {
        label: input.label.label(),
        ..ScanConfig::default()
    });
    let lens: Vec<usize> = input
        .chunk_lens
        .iter()
        .map(|&l| usize::from(l) + 1)
        .collect();
    let mut buf = BytesMut::new();
    let (mut locked, mut echoes) = (0u64, 0u64);
    let mut count = |e: &ScanEvent| {
        if let ScanEvent::Echo(r) = e {
            echoes += 1;
            if r.lock == LockState::Locked {
                locked += 1;
                assert!(r.gps.is_some(), "locked echo without GPS time");
            }
        }
    };
    let mut controls = g.controls.iter().peekable();
    let mut fed = 0usize;
    for chunk in onesite_fuzz::chunks(&lens, &g.bytes) {
        while let Some(Control::SetWeek(at, week)) = controls.peek() {
            if *at > fed {
                break;
            }
            decoder.set_label(TimeLabel::GpsWeek { week: *week });
            controls.next();
        }
        fed += chunk.len();
        buf.extend_from_slice(chunk);
        loop {
            match decoder.decode(&mut buf) {
                Ok(None) => break,
                Ok(Some(e)) => count(&e),
                Err(_) => {}
            }
        }
    }
    loop {
        match decoder.decode_eof(&mut buf) {
            Ok(None) => break,
            Ok(Some(e)) => count(&e),
            Err(_) => {}
        }
    }
    let _ = (decoder.tagger().clock().stats(), decoder.gps_out_of_range());
    if std::env::var_os("ONESITE_FUZZ_LOCKSTAT").is_some() {
        eprintln!("lockstat {locked} {echoes}");
    }
});
