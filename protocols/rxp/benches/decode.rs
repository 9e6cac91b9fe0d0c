//! Decode and encode throughput: synthetic packed-hr and plain streams (written with the
//! crate's writer) and the real sample file when present.
//!
//! Run: `cargo bench -p onesite-rxp --bench decode`
#![expect(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]

use bytes::BytesMut;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use onesite_rxp::packet::{RawEcho, ShotValues, Units};
use onesite_rxp::{Measurement, RxpReader, RxpWriter};

const SHOTS: usize = 100_000;

fn inputs() -> (Vec<ShotValues>, Vec<RawEcho>) {
    let mut shots = Vec::with_capacity(SHOTS);
    let mut echoes = Vec::new();
    for k in 0..SHOTS as u64 {
        let n = (k % 3) as u8;
        shots.push(ShotValues {
            systime: (1 << 40) + k * 26 * 65536 + (k % 5),
            num_echoes: n,
            line_angle: 200_000 + (k % 4000) as i64 * 5,
            frame_angle: 600_000 + (k / 4000) as i64,
        });
        for j in 0..n {
            echoes.push(RawEcho {
                range: 40_000 + (k % 200) as i32 * 3 + i32::from(j) * 9_000,
                ampl: 1_500 + (k % 50) as u16,
                refl: -800 + (k % 20) as i16,
                flags: 0,
                dev: (k % 7) as i16,
            });
        }
    }
    (shots, echoes)
}

fn write(w: &mut RxpWriter, packed: bool, shots: &[ShotValues], echoes: &[RawEcho]) {
    w.preamble();
    w.write(&Units {
        level: 2,
        range_unit_m: 0.00025,
        line_circle_count: 2_304_000,
        frame_circle_count: 1_382_400,
        time_unit_s: 1.286_470_7e-7,
        amplitude_unit_db: Some(0.01),
        time_unit_hi_prec_s: Some(1.963e-12),
        ..Units::default()
    });
    if packed {
        w.packed_shots_with_echoes(true, shots, echoes);
    } else {
        let mut rest = echoes;
        for s in shots {
            let (mine, later) = rest.split_at(usize::from(s.num_echoes));
            w.plain_shot(false, s, mine);
            rest = later;
        }
    }
}

fn decode_stream(bytes: &[u8]) -> u64 {
    let mut reader = RxpReader::new();
    let mut buf = BytesMut::with_capacity(128 * 1024);
    let mut n = 0;
    for chunk in bytes.chunks(64 * 1024) {
        buf.extend_from_slice(chunk);
        while let Ok(Some(m)) = reader.decode(&mut buf) {
            n += u64::from(matches!(m, Measurement::Echo(_)));
        }
    }
    while let Ok(Some(m)) = reader.decode_eof(&mut buf) {
        n += u64::from(matches!(m, Measurement::Echo(_)));
    }
    n
}

fn bench(c: &mut Criterion) {
    let (shots, echoes) = inputs();
    let mut g = c.benchmark_group("rxp");
    for packed in [true, false] {
        let name = if packed { "packed_hr" } else { "plain" };
        let mut w = RxpWriter::with_capacity(SHOTS * 40);
        write(&mut w, packed, &shots, &echoes);
        let bytes = w.take();
        assert_eq!(decode_stream(&bytes), echoes.len() as u64);
        g.throughput(Throughput::Elements(echoes.len() as u64));
        g.bench_function(format!("decode_{name}"), |b| {
            b.iter(|| decode_stream(&bytes))
        });
        g.throughput(Throughput::Elements(SHOTS as u64));
        g.bench_function(format!("encode_{name}_shots"), |b| {
            let mut w = RxpWriter::with_capacity(SHOTS * 40);
            b.iter(|| {
                write(&mut w, packed, &shots, &echoes);
                w.take().len()
            })
        });
    }
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/rxp/130501_232206_cut.rxp"
    );
    if let Ok(bytes) = std::fs::read(path) {
        g.throughput(Throughput::Elements(decode_stream(&bytes)));
        g.bench_function("decode_real_file", |b| b.iter(|| decode_stream(&bytes)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
