//! Time model scenarios: a scripted receiver emits PPS edges and sentences on a host clock
//! (with an offset, drift and jitter chosen by the test), the model must date the edges,
//! measure the offset, and refuse to lock when something is off.

mod common;

use bytes::BytesMut;
use onesite_nmea::{
    encode_gga, encode_rmc, encode_zda, parse_time_sentence, Date, GgaFields, GgaFix,
    Inconsistency, NmeaFramer, RmcFields, RmcFix, SentenceKind, SentenceTiming, Talker, TimeModel,
    TimeModelConfig, TimeSentence, TimeStatus,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const S: i64 = 1_000_000_000;
const MS: i64 = 1_000_000;
/// Host clock reading at the first edge (an arbitrary monotonic-clock value).
const HOST0: i64 = 5_000 * S;

fn date(y: i32, m: u8, d: u8) -> Date {
    Date::new(y, m, d).unwrap()
}

fn zda(d: Date, second_of_day: u32) -> TimeSentence {
    TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Zda,
        time_of_day_ns: Some(u64::from(second_of_day) * S as u64),
        date: Some(d),
        local_zone: None,
        gga: None,
        rmc: None,
    }
}

fn gga(second_of_day: u32, quality: u8) -> TimeSentence {
    TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Gga,
        time_of_day_ns: Some(u64::from(second_of_day) * S as u64),
        date: None,
        local_zone: None,
        gga: Some(GgaFix {
            latitude_deg: Some(47.0),
            longitude_deg: Some(8.0),
            quality,
            satellites: Some(9),
            hdop: Some(0.9),
            altitude_m: Some(500.0),
            geoid_separation_m: Some(48.0),
        }),
        rmc: None,
    }
}

fn rmc(d: Date, second_of_day: u32, valid: bool) -> TimeSentence {
    TimeSentence {
        talker: Talker::GP,
        kind: SentenceKind::Rmc,
        time_of_day_ns: Some(u64::from(second_of_day) * S as u64),
        date: Some(d),
        local_zone: None,
        gga: None,
        rmc: Some(RmcFix {
            valid,
            latitude_deg: Some(47.0),
            longitude_deg: Some(8.0),
            speed_knots: Some(0.0),
            course_deg: None,
        }),
    }
}

/// Unix ns of `date` + `second_of_day`.
fn unix_ns(d: Date, second_of_day: u32) -> i64 {
    (d.days_since_unix_epoch() * 86_400 + i64::from(second_of_day)) * S
}

/// One scripted event.
#[derive(Debug, Clone)]
#[expect(
    clippy::large_enum_variant,
    reason = "test scripts of a few dozen events"
)]
enum Ev {
    Edge(i64),
    Sentence(TimeSentence, i64),
}

impl Ev {
    fn time(&self) -> i64 {
        match self {
            Ev::Edge(t) | Ev::Sentence(_, t) => *t,
        }
    }
}

fn feed(model: &mut TimeModel, events: &[Ev]) {
    for ev in events {
        match ev {
            Ev::Edge(t) => model.on_pps_edge(*t),
            Ev::Sentence(s, t) => model.on_sentence(s, *t),
        }
    }
}

/// `n` seconds of edges (every second from HOST0) each followed after `delay` by a ZDA
/// naming `first` + k seconds of `d`.
fn zda_after_edges(d: Date, first: u32, n: u32, delay: i64) -> Vec<Ev> {
    let mut out = Vec::new();
    for k in 0..n {
        let edge = HOST0 + i64::from(k) * S;
        out.push(Ev::Edge(edge));
        out.push(Ev::Sentence(zda(d, first + k), edge + delay));
    }
    out
}

fn locked(status: &TimeStatus) -> &onesite_nmea::Lock {
    match status {
        TimeStatus::Locked(lock) => lock,
        other => panic!("expected Locked, got {other:?}"),
    }
}

#[test]
fn sentence_after_edge_locks_with_exact_offset() {
    let d = date(2026, 12, 12);
    let first = 22 * 3600;
    let mut model = TimeModel::new(TimeModelConfig::default());
    let events = zda_after_edges(d, first, 5, 150 * MS);
    feed(&mut model, &events);
    let now = HOST0 + 4 * S + 400 * MS;
    let status = model.status(now);
    // Edge k settles at edge k+1 plus the 200 ms slack: at edge 4 + 0.4 s, edges 0..=3 are in.
    let lock = locked(&status);
    assert_eq!(lock.edge_host_ns, HOST0 + 3 * S);
    assert_eq!(lock.utc.date, Some(d));
    assert_eq!(lock.utc.second_of_day, first + 3);
    assert_eq!(lock.unix_seconds * S, unix_ns(d, first + 3));
    assert_eq!(lock.offset.offset_ns, unix_ns(d, first) - HOST0);
    assert_eq!(lock.offset.samples, 4);
    assert_eq!(lock.offset.jitter_rms_ns, 0.0);
    assert_eq!(lock.offset.drift_ppb, 0.0);
    for k in 0..4 {
        let fix = model.pop_fix().unwrap();
        assert_eq!(fix.edge_host_ns, HOST0 + k * S);
        assert_eq!(fix.offset_ns, Some(unix_ns(d, first) - HOST0));
        assert!(fix.consistent);
    }
    assert_eq!(model.pop_fix(), None);
    assert_eq!(
        model.utc_unix_ns_at(HOST0 + 2 * S + 123),
        Some(unix_ns(d, first + 2) + 123)
    );
}

#[test]
fn acquiring_until_three_consistent_edges() {
    let d = date(2026, 12, 12);
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &zda_after_edges(d, 100, 3, 150 * MS));
    // Edges 0 and 1 settled; edge 2 not yet.
    assert_eq!(
        model.status(HOST0 + 2 * S + 300 * MS),
        TimeStatus::Acquiring {
            consistent_edges: 2,
            needed: 3
        }
    );
    assert!(matches!(
        model.status(HOST0 + 3 * S + 250 * MS),
        TimeStatus::Locked(_)
    ));
}

#[test]
fn sentence_before_edge_with_before_edge_timing() {
    let d = date(2026, 6, 30);
    let cfg = TimeModelConfig {
        sentence_timing: SentenceTiming::BeforeEdge,
        ..TimeModelConfig::default()
    };
    let mut model = TimeModel::new(cfg);
    let mut events = Vec::new();
    for k in 0..5u32 {
        let edge = HOST0 + i64::from(k) * S;
        // The announcement of edge k comes 400 ms before it.
        events.push(Ev::Sentence(zda(d, 500 + k), edge - 400 * MS));
        events.push(Ev::Edge(edge));
    }
    feed(&mut model, &events);
    let lock = locked(&model.status(HOST0 + 4 * S + 300 * MS)).clone();
    assert_eq!(lock.edge_host_ns, HOST0 + 4 * S);
    assert_eq!(lock.utc.second_of_day, 504);
    assert_eq!(lock.offset.offset_ns, unix_ns(d, 500) - HOST0);
}

#[test]
fn delivery_order_does_not_matter() {
    let d = date(2026, 12, 12);
    let events = zda_after_edges(d, 3000, 6, 80 * MS);
    // The serial task delivers each sentence before the PPS task delivers the edge that
    // precedes it in host time.
    let mut swapped = events.clone();
    for pair in swapped.chunks_mut(2) {
        pair.swap(0, 1);
    }
    let now = HOST0 + 5 * S + 500 * MS;
    let mut a = TimeModel::new(TimeModelConfig::default());
    feed(&mut a, &events);
    let mut b = TimeModel::new(TimeModelConfig::default());
    feed(&mut b, &swapped);
    assert_eq!(a.status(now), b.status(now));
    assert!(matches!(a.status(now), TimeStatus::Locked(_)));
    assert_eq!(a.stats(), b.stats());
    assert_eq!(b.stats().orphan_sentences, 0);
}

#[test]
fn missing_pps_is_no_pps() {
    let d = date(2026, 12, 12);
    let mut model = TimeModel::new(TimeModelConfig::default());
    for k in 0..5u32 {
        model.on_sentence(&zda(d, 10 + k), HOST0 + i64::from(k) * S + 100 * MS);
    }
    assert_eq!(
        model.status(HOST0 + 5 * S),
        TimeStatus::NoPps {
            last_edge_host_ns: None
        }
    );
    assert!(model.stats().orphan_sentences >= 2);

    // PPS that was there and stopped.
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &zda_after_edges(d, 10, 5, 100 * MS));
    assert!(matches!(
        model.status(HOST0 + 4 * S + 500 * MS),
        TimeStatus::Locked(_)
    ));
    for k in 5..8u32 {
        model.on_sentence(&zda(d, 10 + k), HOST0 + i64::from(k) * S + 100 * MS);
    }
    assert_eq!(
        model.status(HOST0 + 7 * S + 200 * MS),
        TimeStatus::NoPps {
            last_edge_host_ns: Some(HOST0 + 4 * S)
        }
    );
}

#[test]
fn missing_sentences_are_no_time_sentence() {
    let mut model = TimeModel::new(TimeModelConfig::default());
    for k in 0..4 {
        model.on_pps_edge(HOST0 + k * S);
    }
    assert_eq!(
        model.status(HOST0 + 3 * S + 300 * MS),
        TimeStatus::NoTimeSentence {
            unlabelled_edges: 3
        }
    );
    assert_eq!(model.pop_fix(), None);
}

#[test]
fn one_lost_sentence_costs_one_second_only() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 8, 150 * MS);
    // Drop the sentence of edge 4.
    events.remove(9);
    let check_at = HOST0 + 5 * S + 250 * MS;
    let (before, after): (Vec<_>, Vec<_>) = events.into_iter().partition(|e| e.time() < check_at);
    let mut model = TimeModel::new(TimeModelConfig::default());
    let mut statuses = Vec::new();
    for ev in before.iter().chain(&after) {
        feed(&mut model, std::slice::from_ref(ev));
        statuses.push(model.clone().status(ev.time()));
        if ev.time() == before.last().map_or(0, Ev::time) {
            // Edge 4 settles once edge 5 + 200 ms slack has passed.
            assert_eq!(
                model.clone().status(check_at),
                TimeStatus::NoTimeSentence {
                    unlabelled_edges: 1
                }
            );
        }
    }
    let lock = locked(&model.status(HOST0 + 7 * S + 300 * MS)).clone();
    assert_eq!(lock.utc.second_of_day, 106);
    assert_eq!(lock.offset.samples, 6);
    assert!(statuses
        .iter()
        .all(|s| !matches!(s, TimeStatus::Inconsistent { .. })));
}

#[test]
fn extra_pps_edge_is_inconsistent_then_recovers() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 9, 150 * MS);
    // A false edge 400 ms after edge 3 (the sentence of edge 3 came before it).
    events.push(Ev::Edge(HOST0 + 3 * S + 400 * MS));
    events.sort_by_key(Ev::time);
    let mut model = TimeModel::new(TimeModelConfig::default());
    let (before, after): (Vec<_>, Vec<_>) = events
        .iter()
        .cloned()
        .partition(|e| e.time() <= HOST0 + 5 * S);
    feed(&mut model, &before);
    match model.status(HOST0 + 5 * S + 300 * MS) {
        TimeStatus::Inconsistent {
            reason:
                Inconsistency::EdgeInterval {
                    interval_ns,
                    deviation_ns,
                    tolerance_ns,
                },
            ..
        } => {
            assert_eq!(interval_ns, 400 * MS);
            assert_eq!(deviation_ns, -600 * MS);
            assert_eq!(tolerance_ns, 10 * MS);
        }
        other => panic!("expected an edge interval inconsistency, got {other:?}"),
    }
    feed(&mut model, &after);
    let lock = locked(&model.status(HOST0 + 8 * S + 300 * MS)).clone();
    assert_eq!(lock.utc.second_of_day, 107);
    assert_eq!(lock.offset.offset_ns, unix_ns(d, 100) - HOST0);
    assert_eq!(model.stats().inconsistencies, 1);
}

#[test]
fn skipping_second_is_inconsistent() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 8, 150 * MS);
    // Edge 3 is named 104 instead of 103, later edges are right again.
    events[7] = Ev::Sentence(zda(d, 104), HOST0 + 3 * S + 150 * MS);
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &events[..8]);
    assert_eq!(
        model.status(HOST0 + 4 * S + 250 * MS),
        TimeStatus::Inconsistent {
            reason: Inconsistency::SecondStep {
                edge_step_s: 1,
                label_step_s: 2
            },
            consistent_edges: 0
        }
    );
    feed(&mut model, &events[8..]);
    // Edge 4 (104 after 104) fails too; edges 5 and 6 are consistent: still not locked.
    assert_eq!(
        model.status(HOST0 + 7 * S + 250 * MS),
        TimeStatus::Inconsistent {
            reason: Inconsistency::SecondStep {
                edge_step_s: 1,
                label_step_s: 0
            },
            consistent_edges: 2
        }
    );
    let fixes: Vec<_> = std::iter::from_fn(|| model.pop_fix()).collect();
    assert_eq!(
        fixes.iter().map(|f| f.consistent).collect::<Vec<_>>(),
        [true, true, true, false, false, true, true]
    );
}

#[test]
fn sentences_that_disagree_are_inconsistent() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 4, 150 * MS);
    events.push(Ev::Sentence(rmc(d, 102, true), HOST0 + 3 * S + 200 * MS));
    events.sort_by_key(Ev::time);
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &events);
    let status = model.status(HOST0 + 4 * S + 300 * MS);
    assert!(
        matches!(
            status,
            TimeStatus::Inconsistent {
                reason: Inconsistency::SentencesDisagree { first, second },
                ..
            } if first.second_of_day == 103 && second.second_of_day == 102
        ),
        "{status:?}"
    );
}

#[test]
fn host_clock_step_is_an_offset_jump_then_new_offset() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 12, 150 * MS);
    // From edge 5 on, the host clock reads 300 ms later (stepped).
    for ev in events.iter_mut().skip(10) {
        match ev {
            Ev::Edge(t) | Ev::Sentence(_, t) => *t += 300 * MS,
        }
    }
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &events);
    let fixes: Vec<_> = std::iter::from_fn(|| model.pop_fix()).collect();
    assert!(!fixes[5].consistent);
    assert!(fixes[6..].iter().all(|f| f.consistent));
    let lock = locked(&model.status(HOST0 + 11 * S + 600 * MS)).clone();
    assert_eq!(lock.offset.offset_ns, unix_ns(d, 100) - HOST0 - 300 * MS);
}

#[test]
fn jitter_and_drift_figures_match_injected_values() {
    let d = date(2026, 12, 12);
    let mut rng = ChaCha8Rng::seed_from_u64(0x4e4d_4541);
    let jitter_ns = 50_000.0; // uniform in +-50 us: standard deviation 28.9 us
    let drift = 20e-6; // host clock 20 ppm fast
    let n = 40u32;
    let mut model = TimeModel::new(TimeModelConfig::default());
    for k in 0..n {
        let nominal = i64::from(k) * S;
        let noise = rng.gen_range(-jitter_ns..jitter_ns);
        let edge = HOST0 + nominal + (nominal as f64 * drift + noise).round() as i64;
        model.on_pps_edge(edge);
        model.on_sentence(&zda(d, 1000 + k), edge + 120 * MS);
    }
    let lock = locked(&model.status(HOST0 + i64::from(n - 1) * S + 400 * MS)).clone();
    let stats = lock.offset;
    println!("{stats:?}");
    assert_eq!(stats.samples, 32);
    let sigma = jitter_ns / 3f64.sqrt();
    assert!(
        (0.75 * sigma..1.25 * sigma).contains(&stats.jitter_rms_ns),
        "rms {} vs {sigma}",
        stats.jitter_rms_ns
    );
    assert!(stats.jitter_max_abs_ns <= jitter_ns * 1.3 && stats.jitter_max_abs_ns >= sigma);
    // The offset (UTC - host) falls by 20 us per second.
    assert!(
        (stats.drift_ppb + 20_000.0).abs() < 1_500.0,
        "drift {} ppb",
        stats.drift_ppb
    );
}

#[test]
fn midnight_and_new_year_rollover() {
    let mut model = TimeModel::new(TimeModelConfig::default());
    let days = [
        (date(2025, 12, 31), 86_397),
        (date(2025, 12, 31), 86_398),
        (date(2025, 12, 31), 86_399),
        (date(2026, 1, 1), 0),
        (date(2026, 1, 1), 1),
    ];
    for (k, (d, sod)) in days.iter().enumerate() {
        let edge = HOST0 + k as i64 * S;
        model.on_pps_edge(edge);
        model.on_sentence(&zda(*d, *sod), edge + 100 * MS);
    }
    let lock = locked(&model.status(HOST0 + 4 * S + 300 * MS)).clone();
    assert_eq!(lock.utc.date, Some(date(2026, 1, 1)));
    assert_eq!(lock.utc.second_of_day, 0);
    assert_eq!(
        lock.offset.offset_ns,
        unix_ns(date(2025, 12, 31), 86_397) - HOST0
    );
    assert_eq!(model.stats().inconsistencies, 0);
}

#[test]
fn date_not_advancing_at_midnight_is_inconsistent() {
    let d = date(2025, 12, 31);
    let mut model = TimeModel::new(TimeModelConfig::default());
    for (k, sod) in [86_398u32, 86_399, 0].iter().enumerate() {
        let edge = HOST0 + k as i64 * S;
        model.on_pps_edge(edge);
        model.on_sentence(&zda(d, *sod), edge + 100 * MS);
    }
    model.on_pps_edge(HOST0 + 3 * S);
    assert_eq!(
        model.status(HOST0 + 3 * S + 300 * MS),
        TimeStatus::Inconsistent {
            reason: Inconsistency::SecondStep {
                edge_step_s: 1,
                label_step_s: -86_399
            },
            consistent_edges: 0
        }
    );
}

#[test]
fn gga_only_has_no_date_but_tracks_time_of_day_across_midnight() {
    let mut model = TimeModel::new(TimeModelConfig::default());
    for (k, sod) in [86_398u32, 86_399, 0, 1, 2].iter().enumerate() {
        let edge = HOST0 + k as i64 * S;
        model.on_pps_edge(edge);
        model.on_sentence(&gga(*sod, 1), edge + 100 * MS);
    }
    assert_eq!(
        model.status(HOST0 + 4 * S + 300 * MS),
        TimeStatus::NoDate { second_of_day: 1 }
    );
    assert_eq!(model.offset_stats(), None);
    let fix = model.pop_fix().unwrap();
    assert_eq!(
        (fix.utc.date, fix.offset_ns, fix.consistent),
        (None, None, true)
    );
}

#[test]
fn gga_supplies_nothing_a_zda_does_not_override() {
    let d = date(2026, 12, 12);
    let mut events = zda_after_edges(d, 100, 4, 150 * MS);
    for k in 0..4u32 {
        events.push(Ev::Sentence(
            gga(100 + k, 1),
            HOST0 + i64::from(k) * S + 100 * MS,
        ));
    }
    events.sort_by_key(Ev::time);
    let mut model = TimeModel::new(TimeModelConfig::default());
    feed(&mut model, &events);
    let lock = locked(&model.status(HOST0 + 3 * S + 300 * MS)).clone();
    assert_eq!(lock.utc.date, Some(d));
}

#[test]
fn invalid_fix_and_off_second_sentences_are_ignored() {
    let d = date(2026, 12, 12);
    let mut model = TimeModel::new(TimeModelConfig::default());
    for k in 0..4 {
        let edge = HOST0 + k * S;
        model.on_pps_edge(edge);
        model.on_sentence(&rmc(d, 100 + k as u32, false), edge + 100 * MS);
        model.on_sentence(&gga(100 + k as u32, 0), edge + 110 * MS);
        let mut tenth = zda(d, 100 + k as u32);
        tenth.time_of_day_ns = tenth.time_of_day_ns.map(|t| t + 200_000_000);
        model.on_sentence(&tenth, edge + 120 * MS);
    }
    assert_eq!(
        model.status(HOST0 + 3 * S + 300 * MS),
        TimeStatus::NoTimeSentence {
            unlabelled_edges: 3
        }
    );
    assert_eq!(model.stats().ignored_sentences, 12);
}

/// End to end: the crate's encoders write a receiver's serial stream, the framer and parser
/// read it, the model dates the edges.
#[test]
fn encoded_stream_through_framer_parser_and_model() {
    let d = date(2026, 12, 12);
    let mut framer = NmeaFramer::new();
    let mut model = TimeModel::new(TimeModelConfig::default());
    let mut buf = BytesMut::new();
    for k in 0..5u32 {
        let edge = HOST0 + i64::from(k) * S;
        model.on_pps_edge(edge);
        let tod = u64::from(43_200 + k) * S as u64;
        let lines = [
            encode_rmc(&RmcFields {
                talker: Talker::GN,
                time_of_day_ns: tod,
                date: d,
                valid: true,
                latitude_deg: 47.3,
                longitude_deg: 8.5,
                speed_knots: 10.0,
                course_deg: Some(90.0),
            }),
            encode_gga(&GgaFields {
                talker: Talker::GN,
                time_of_day_ns: tod,
                latitude_deg: 47.3,
                longitude_deg: 8.5,
                quality: 1,
                satellites: 11,
                hdop: 0.8,
                altitude_m: 450.0,
                geoid_separation_m: 48.0,
            }),
            common::line("GNGSA,A,3,01,02,03,,,,,,,,,,1.5,0.8,1.2"),
            encode_zda(d, tod),
        ];
        for (i, line) in lines.iter().enumerate() {
            buf.extend_from_slice(line.as_bytes());
            let rx = edge + 100 * MS + i as i64 * 30 * MS;
            while let Ok(Some(l)) = framer.decode(&mut buf) {
                if let Ok(Some(s)) = parse_time_sentence(l.as_str()) {
                    model.on_sentence(&s, rx);
                }
            }
        }
    }
    let lock = locked(&model.status(HOST0 + 4 * S + 300 * MS)).clone();
    assert_eq!(lock.unix_seconds * S, unix_ns(d, 43_203));
    assert_eq!(framer.stats().lines, 20);
    assert_eq!(model.stats().labelled_edges, 4);
    assert_eq!(model.stats().orphan_sentences, 0);
}
