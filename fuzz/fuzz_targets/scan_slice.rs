//! The zero-copy scanner decoder `ScanDecoder::decode_slice` (what `onesite calibrate` and the
//! daemon's scene run: the fused shot/echo loop, `hot_front`, the general path after it),
//! structure-aware as `scan_decoder` and differential: its echoes, other events, error count
//! and every statistic must equal `ScanDecoder::decode`'s over a `BytesMut` for the same bytes,
//! the same chunking and the same week changes at the same stream positions.
#![no_main]
use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use onesite::timetag::TimeLabel;
use onesite_fuzz::rxp_gen::{generate, Control, ScanInput};
use onesite_rxp::RxpError;

/// Events as text (NaN amplitudes compare equal so), and the error count.
#[derive(Default)]
struct Collect {
    events: Vec<String>,
    errors: usize,
}

impl ScanSink for Collect {
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        self.events
            .push(format!("{:?}", ScanEvent::Echo(echo.record())));
    }
    fn event(&mut self, event: ScanEvent) {
        self.events.push(format!("{event:?}"));
    }
    fn error(&mut self, _error: RxpError, _decoder: &ScanDecoder) {
        self.errors += 1;
    }
}

fn stats(d: &ScanDecoder) -> String {
    format!(
        "{:?} {:?} {:?} {} {} {} {:?}",
        d.packet_counts(),
        d.framer().stats(),
        d.assembler().stats(),
        d.decode_errors(),
        d.gps_out_of_range(),
        d.other_packets(),
        d.tagger().clock().stats(),
    )
}

fuzz_target!(|input: ScanInput| {
    let g = generate(&input);
    let config = ScanConfig {
        label: input.label.label(),
        ..ScanConfig::default()
    };
    let lens: Vec<usize> = input
        .chunk_lens
        .iter()
        .map(|&l| usize::from(l) + 1)
        .collect();

    // The zero-copy path: the undecoded rest kept at the front of the buffer.
    let mut slice = ScanDecoder::new(config);
    let mut by_slice = Collect::default();
    let mut buf: Vec<u8> = Vec::new();
    // The general path over a BytesMut.
    let mut general = ScanDecoder::new(config);
    let mut by_general = Collect::default();
    let mut bytes_mut = BytesMut::new();
    let take = |r: Result<Option<ScanEvent>, RxpError>, c: &mut Collect| match r {
        Ok(None) => false,
        Ok(Some(e)) => {
            c.events.push(format!("{e:?}"));
            true
        }
        Err(_) => {
            c.errors += 1;
            true
        }
    };

    let mut controls = g.controls.iter().peekable();
    let mut fed = 0usize;
    for chunk in onesite_fuzz::chunks(&lens, &g.bytes) {
        while let Some(Control::SetWeek(at, week)) = controls.peek() {
            if *at > fed {
                break;
            }
            slice.set_label(TimeLabel::GpsWeek { week: *week });
            general.set_label(TimeLabel::GpsWeek { week: *week });
            controls.next();
        }
        fed += chunk.len();
        buf.extend_from_slice(chunk);
        let mut pos = 0;
        slice.decode_slice(&buf, &mut pos, false, &mut by_slice);
        assert!(pos <= buf.len());
        buf.drain(..pos);
        bytes_mut.extend_from_slice(chunk);
        while take(general.decode(&mut bytes_mut), &mut by_general) {}
    }
    let mut pos = 0;
    slice.decode_slice(&buf, &mut pos, true, &mut by_slice);
    assert_eq!(
        pos,
        buf.len(),
        "decode_slice left bytes at the end of the stream"
    );
    while take(general.decode_eof(&mut bytes_mut), &mut by_general) {}

    assert_eq!(by_slice.errors, by_general.errors, "error counts differ");
    if by_slice.events != by_general.events {
        let k = by_slice
            .events
            .iter()
            .zip(&by_general.events)
            .position(|(a, b)| a != b)
            .unwrap_or(by_slice.events.len().min(by_general.events.len()));
        panic!(
            "events differ at {k} of {} / {}:\n slice   {:?}\n general {:?}",
            by_slice.events.len(),
            by_general.events.len(),
            by_slice.events.get(k),
            by_general.events.get(k)
        );
    }
    assert_eq!(stats(&slice), stats(&general), "statistics differ");
});
