//! `onesite::scan::ranges::decode_ranges` (a file decoded in byte ranges on several threads)
//! against one decoder over the whole file, structure-aware as `scan_slice` (streams with a
//! drifting, consistent PPS, so that ranges warm up and join, and damage of every kind): the
//! echoes (but for their running counts, which range sinks must not use), other events,
//! errors and damage reports with their stream offsets, and every statistic must be equal,
//! for any number of ranges, read size and warm-up.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::scan::ranges::{decode_ranges, RangePlan, RangeSink};
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent, ScanSink, TaggedEcho};
use onesite_fuzz::rxp_gen::{generate, ScanInput};
use onesite_rxp::RxpError;

/// What a sink saw, as text, without the running counts of the echoes.
#[derive(Default, PartialEq, Debug)]
struct Seen {
    items: Vec<String>,
    /// (garbage growth, inconsistency growth, stream offset) after packets.
    damage: Vec<(u64, u64, u64)>,
    last: (u64, u64),
    /// The decoder's counts where a later range began.
    base: (u64, u64),
}

impl Seen {
    fn now(d: &ScanDecoder) -> (u64, u64) {
        (
            d.framer().stats().garbage_bytes,
            d.assembler().stats().inconsistencies(),
        )
    }
}

impl ScanSink for Seen {
    fn echo(&mut self, echo: &TaggedEcho<'_>) {
        let e = echo.echo;
        self.items.push(format!(
            "echo {:?} {:?} {:?} {:?} {:?} {:?} {} {} {:?} {:?} {} {} {:?} {}",
            echo.tag.gps,
            echo.tag.lock,
            echo.tag.gps_error,
            e.range_m,
            e.amplitude_db,
            e.reflectance_db,
            e.return_number,
            e.num_returns,
            e.line_angle_rad,
            e.frame_angle_rad,
            e.systime,
            e.flags,
            echo.xyz_socs_m(),
            e.shot_offset,
        ));
    }
    fn event(&mut self, event: ScanEvent) {
        self.items.push(format!("{event:?}"));
    }
    fn error(&mut self, error: RxpError, d: &ScanDecoder) {
        self.items
            .push(format!("error at {}: {error}", d.framer().stream_offset()));
    }
    fn after_packet(&mut self, d: &ScanDecoder) {
        let now = Self::now(d);
        if now != self.last {
            self.damage.push((
                now.0 - self.last.0,
                now.1 - self.last.1,
                d.framer().stream_offset(),
            ));
            self.last = now;
        }
    }
}

impl RangeSink for Seen {
    fn begin(&mut self, d: &ScanDecoder) {
        self.last = (d.garbage_reported(), d.assembler().stats().inconsistencies());
        self.base = self.last;
    }
    fn append(&mut self, later: Self) {
        self.items.extend(later.items);
        self.damage.extend(later.damage);
        // The joined decoder counts `earlier + (later - later's base)`: so does the sink.
        self.last = (
            self.last.0 + later.last.0 - later.base.0,
            self.last.1 + later.last.1 - later.base.1,
        );
    }
}

fn stats(d: &ScanDecoder) -> String {
    let clock = d.tagger().clock();
    format!(
        "{:?} {:?} {:?} {} {} {} {:?} {:?}",
        d.packet_counts(),
        d.framer().stats(),
        d.assembler().stats(),
        d.decode_errors(),
        d.gps_out_of_range(),
        d.other_packets(),
        clock.stats(),
        clock.drift_ppm().map(f64::to_bits),
    )
}

fuzz_target!(|input: ScanInput| {
    let bytes = generate(&input).bytes;
    let config = ScanConfig {
        label: input.label.label(),
        ..ScanConfig::default()
    };
    let mut one = ScanDecoder::new(config);
    let mut want = Seen::default();
    let mut pos = 0;
    one.decode_slice(&bytes, &mut pos, true, &mut want);

    let knob = |k: usize| input.chunk_lens.get(k).map_or(0, |&v| usize::from(v));
    let plan = RangePlan {
        ranges: 2 + knob(0) % 3,
        read_bytes: 1 + knob(1) % 8_192,
        prefix_bytes: (knob(2) % 4_096) as u64,
        warmup_pulses: 3 + (knob(3) % 3) as u64,
        max_warmup_bytes: bytes.len() as u64,
        min_range_bytes: 256,
    };
    let path = std::env::temp_dir().join(format!("onesite-fuzz-ranges-{}", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let file = std::fs::File::open(&path).unwrap();
    let (many, got, _report) = decode_ranges(
        &file,
        bytes.len() as u64,
        config,
        &plan,
        Seen::default,
        |_| {},
    )
    .unwrap();
    assert_eq!(stats(&many), stats(&one), "statistics, {plan:?}");
    assert_eq!(got.damage, want.damage, "damage reports, {plan:?}");
    assert_eq!(got.items.len(), want.items.len(), "items, {plan:?}");
    for (k, (g, w)) in got.items.iter().zip(&want.items).enumerate() {
        assert_eq!(g, w, "item {k}, {plan:?}");
    }
});
