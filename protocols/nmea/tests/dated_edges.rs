//! Edges that arrive with their UTC second (gpsd's `PPS` reports: `real` and `clock` of one
//! edge) go through the same model as an edge plus a sentence: they lock, measure the host
//! clock's offset and jitter, and refuse a second that does not follow the edges.

use onesite_nmea::{Inconsistency, TimeModel, TimeStatus};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const S: i64 = 1_000_000_000;
/// 2026-12-17T01:00:00Z, Unix seconds.
const UTC0_S: i64 = 1_797_469_200;

/// `n` edges of a host clock `offset_ns` behind GNSS UTC (UTC = host + offset), drifting by
/// `drift_ppb`, with Gaussian timestamp jitter of `sigma_ns`: (host ns, UTC ns) per edge.
fn edges(n: i64, offset_ns: i64, drift_ppb: f64, sigma_ns: f64, seed: u64) -> Vec<(i64, i64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma_ns).unwrap();
    (0..n)
        .map(|k| {
            let utc = (UTC0_S + k) * S;
            let drift = (k as f64 * drift_ppb).round() as i64;
            let host = utc - offset_ns - drift + noise.sample(&mut rng).round() as i64;
            (host, utc)
        })
        .collect()
}

#[test]
fn dated_edges_lock_with_the_offset_and_jitter_of_the_host_clock() {
    let (offset, sigma) = (-412_345, 20_000.0);
    let mut model = TimeModel::new(Default::default());
    let series = edges(40, offset, 0.0, sigma, 7);
    for &(host, utc) in &series {
        model.on_dated_edge(host, utc);
    }
    let last_host = series.last().unwrap().0;
    let TimeStatus::Locked(lock) = model.status(last_host + 300_000_000) else {
        panic!("not locked: {:?}", model.status(last_host))
    };
    // The newest edge is not settled yet (its pairing interval is open).
    assert_eq!(lock.unix_seconds, UTC0_S + 38);
    assert!(
        (lock.offset.offset_ns - offset).abs() < 5 * sigma as i64,
        "{lock:?}"
    );
    let rms = lock.offset.jitter_rms_ns;
    assert!(rms > 0.5 * sigma && rms < 1.6 * sigma, "jitter {rms} ns");
    assert_eq!(lock.offset.samples, 32);
    let first = model.pop_fix().unwrap();
    assert_eq!(first.offset_ns, Some(series[0].1 - series[0].0));
}

#[test]
fn a_fraction_of_a_second_in_the_utc_keeps_the_offset_exact() {
    let mut model = TimeModel::new(Default::default());
    for k in 0..6 {
        let host = 9_000 * S + k * S;
        model.on_dated_edge(host, (UTC0_S + k) * S + 250);
    }
    let fix = model.pop_fix().unwrap();
    assert_eq!(fix.offset_ns, Some(UTC0_S * S + 250 - 9_000 * S));
    assert_eq!(fix.utc.unix_seconds(), Some(UTC0_S));
}

#[test]
fn a_second_that_skips_ahead_of_the_edges_is_inconsistent() {
    let mut model = TimeModel::new(Default::default());
    let series = edges(6, 0, 0.0, 1_000.0, 3);
    for (k, &(host, utc)) in series.iter().enumerate() {
        let skip = if k >= 4 { S } else { 0 };
        model.on_dated_edge(host, utc + skip);
    }
    let last = series.last().unwrap().0;
    model.advance(last + 2 * S);
    match model.status(last + S) {
        TimeStatus::Inconsistent {
            reason:
                Inconsistency::SecondStep {
                    edge_step_s: 1,
                    label_step_s: 2,
                },
            ..
        } => {}
        other => panic!("expected a second-step inconsistency, got {other:?}"),
    }
}
