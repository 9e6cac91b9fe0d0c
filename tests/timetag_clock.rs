//! The clock model against a synthetic truth (seeded): a counter with a few ppm of drift,
//! jittered PPS edges reported late and twice (as the scanner does), a missing pulse, a false
//! pulse, PPS loss and a counter wrap-around. Times must be within 1 µs of the truth while
//! locked.

use onesite::timetag::{
    ClockConfig, LockState, PpsVerdict, Rejection, TimeLabel, TimeTag, TimeTagger,
};
use onesite_core::time::{NS_PER_S, NS_PER_WEEK};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Nominal counter tick of the real file's scanner, s.
const TIME_UNIT_S: f64 = 128.647e-9;
const WEEK: u32 = 1738;

#[derive(Clone)]
struct Scenario {
    /// Counter rate error: the counter runs (1 + drift) times slower than nominal, ppm.
    drift_ppm: f64,
    /// Drift change per second, ppm/s.
    drift_rate_ppm_per_s: f64,
    /// Uniform PPS latch jitter, ± ns.
    jitter_ns: f64,
    /// Counter (32-bit ticks) at the start.
    start_coarse: u64,
    /// Start, GPS seconds of week.
    start_sow: f64,
    duration_s: f64,
    shot_period_s: f64,
    /// Edges (by index from the first whole second) that never arrive.
    missing: Vec<usize>,
    /// False pulses: (after edge k, offset s, label = that edge + 1 s).
    false_pulses: Vec<(usize, f64)>,
    /// No pulse after this many seconds from the start.
    pps_until_s: f64,
    /// `units` packets: (seconds from the start, tick length s).
    units: Vec<(f64, f64)>,
    seed: u64,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            drift_ppm: -7.0,
            drift_rate_ppm_per_s: 0.0,
            jitter_ns: 40.0,
            start_coarse: 248_000_000,
            start_sow: 342_650.3,
            duration_s: 12.0,
            shot_period_s: 0.002,
            missing: Vec::new(),
            false_pulses: Vec::new(),
            pps_until_s: f64::INFINITY,
            units: Vec::new(),
            seed: 7,
        }
    }
}

enum Event {
    Shot {
        truth_ns: i64,
        hr: u64,
    },
    Pps {
        systime: u32,
        pps_ms: u32,
        is_false: bool,
    },
    /// A `units` packet giving this tick length, s.
    Units(f64),
}

struct Outcome {
    points: Vec<(i64, TimeTag)>,
    verdicts: Vec<(bool, PpsVerdict)>,
    tagger: TimeTagger,
}

impl Scenario {
    /// Fine counter ticks elapsed after `dt` true seconds from the start.
    fn fine_at(&self, dt: f64) -> f64 {
        // Integral of 1 / (tick * (1 + drift(t))) with drift(t) = d0 + r t, to first order.
        let d0 = self.drift_ppm * 1e-6;
        let r = self.drift_rate_ppm_per_s * 1e-6;
        let fine_s = TIME_UNIT_S / 65_536.0;
        (dt - d0 * dt - r * dt * dt / 2.0) / fine_s
    }

    fn run(&self) -> Outcome {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let start_fine = (self.start_coarse << 16) as f64;
        let start_ns = (self.start_sow * 1e9).round() as i64;
        let mut events: Vec<(f64, Event)> = Vec::new();
        let shots = (self.duration_s / self.shot_period_s) as usize;
        for i in 0..shots {
            let dt = i as f64 * self.shot_period_s;
            let fine = (start_fine + self.fine_at(dt)) as u64;
            events.push((
                dt,
                Event::Shot {
                    truth_ns: start_ns + (dt * 1e9).round() as i64,
                    hr: fine % (1 << 48),
                },
            ));
        }
        let first_edge = self.start_sow.ceil();
        let mut k = 0;
        loop {
            let sow = first_edge + k as f64;
            let dt = sow - self.start_sow;
            if dt > self.duration_s || dt > self.pps_until_s {
                break;
            }
            if !self.missing.contains(&k) {
                let jitter = rng.gen_range(-self.jitter_ns..=self.jitter_ns) * 1e-9;
                let fine = start_fine + self.fine_at(dt + jitter);
                let systime = ((fine as u64) >> 16) as u32;
                let pps_ms = (sow * 1000.0).round() as u32;
                // Reported 0.25 s late, twice (pps_sync_ext then pps_sync).
                for _ in 0..2 {
                    events.push((
                        dt + 0.25,
                        Event::Pps {
                            systime,
                            pps_ms,
                            is_false: false,
                        },
                    ));
                }
            }
            for &(after, offset) in &self.false_pulses {
                if after == k {
                    let fine = start_fine + self.fine_at(dt + offset);
                    events.push((
                        dt + offset + 0.01,
                        Event::Pps {
                            systime: ((fine as u64) >> 16) as u32,
                            pps_ms: ((sow + 1.0) * 1000.0).round() as u32,
                            is_false: true,
                        },
                    ));
                }
            }
            k += 1;
        }
        for &(at, unit) in &self.units {
            events.push((at, Event::Units(unit)));
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));

        let mut tagger = TimeTagger::new(
            ClockConfig::default(),
            TIME_UNIT_S,
            TimeLabel::GpsWeek { week: WEEK },
        );
        let mut points = Vec::new();
        let mut verdicts = Vec::new();
        for (_, e) in events {
            match e {
                Event::Shot { truth_ns, hr } => {
                    let ticks = tagger.counter_hr(hr);
                    points.push((truth_ns, tagger.tag(ticks)));
                }
                Event::Pps {
                    systime,
                    pps_ms,
                    is_false,
                } => verdicts.push((is_false, tagger.on_pps_ms(systime, pps_ms.into()))),
                Event::Units(unit) => tagger.set_time_unit(unit),
            }
        }
        Outcome {
            points,
            verdicts,
            tagger,
        }
    }
}

fn error_ns(truth_ns: i64, tag: &TimeTag) -> Option<i64> {
    tag.gps
        .map(|g| g.ns() - (i64::from(WEEK) * NS_PER_WEEK + truth_ns))
}

/// Largest |error| over points in `state`, and how many there were.
fn worst(out: &Outcome, state: LockState) -> (i64, usize) {
    let mut n = 0;
    let mut w = 0;
    for (truth, tag) in &out.points {
        if tag.lock == state {
            n += 1;
            w = w.max(error_ns(*truth, tag).map_or(i64::MAX, i64::abs));
        }
    }
    (w, n)
}

#[test]
fn drift_and_jitter_stay_within_a_microsecond() {
    for (seed, drift) in [(1, -7.0), (2, 3.5), (3, 0.0), (4, -25.0)] {
        let out = Scenario {
            drift_ppm: drift,
            drift_rate_ppm_per_s: 0.02,
            seed,
            ..Scenario::default()
        }
        .run();
        let (w, n) = worst(&out, LockState::Locked);
        assert!(n > 4000, "locked points {n}");
        assert!(w < 1_000, "drift {drift} ppm: worst locked error {w} ns");
        assert_eq!(worst(&out, LockState::Holdover).1, 0);
        // Before the second pulse record: no GPS time at all.
        let first_locked = out
            .points
            .iter()
            .position(|p| p.1.lock == LockState::Locked)
            .unwrap();
        assert!(out.points[..first_locked].iter().all(|p| p.1.gps.is_none()));
        // Measured drift close to the truth at the end (jitter 40 ns over 1 s).
        let measured = out.tagger.clock().drift_ppm().unwrap();
        let truth_end = drift + 0.02 * 12.0;
        assert!(
            (measured - truth_end).abs() < 0.3,
            "{measured} vs {truth_end}"
        );
        // The nominal unit alone would be far off: drift * elapsed.
        let stats = out.tagger.clock().stats();
        assert_eq!(stats.duplicates, stats.accepted);
        assert_eq!(stats.rejected, 0);
    }
}

#[test]
fn duplicate_records_are_counted_once() {
    let out = Scenario::default().run();
    let dup = out
        .verdicts
        .iter()
        .filter(|v| v.1 == PpsVerdict::Duplicate)
        .count();
    let accepted = out
        .verdicts
        .iter()
        .filter(|v| matches!(v.1, PpsVerdict::Accepted | PpsVerdict::First))
        .count();
    assert_eq!(dup, accepted);
    assert_eq!(accepted, 12);
}

#[test]
fn a_missing_pulse_is_bridged_in_holdover() {
    let out = Scenario {
        missing: vec![5],
        seed: 11,
        ..Scenario::default()
    }
    .run();
    let (w, n) = worst(&out, LockState::Holdover);
    assert!(n > 100, "holdover points {n}");
    assert!(w < 1_000, "worst holdover error {w} ns");
    let (w, _) = worst(&out, LockState::Locked);
    assert!(w < 1_000, "worst locked error {w} ns");
    // Locked again at the end.
    assert_eq!(out.points.last().unwrap().1.lock, LockState::Locked);
}

#[test]
fn a_false_pulse_is_rejected() {
    let out = Scenario {
        false_pulses: vec![(4, 0.4), (8, 0.7)],
        seed: 12,
        ..Scenario::default()
    }
    .run();
    for (is_false, verdict) in &out.verdicts {
        if *is_false {
            assert!(
                matches!(verdict, PpsVerdict::Rejected(Rejection::Drift { .. })),
                "{verdict:?}"
            );
        } else {
            assert!(
                matches!(
                    verdict,
                    PpsVerdict::Accepted | PpsVerdict::First | PpsVerdict::Duplicate
                ),
                "{verdict:?}"
            );
        }
    }
    let (w, _) = worst(&out, LockState::Locked);
    assert!(w < 1_000, "worst locked error {w} ns");
}

#[test]
fn a_false_first_pulse_is_recovered_by_reanchoring() {
    // The false pulse arrives before the first true one.
    let out = Scenario {
        start_sow: 342_650.95,
        false_pulses: vec![(0, -0.6)],
        seed: 13,
        ..Scenario::default()
    }
    .run();
    assert!(out.verdicts.iter().any(|v| v.1 == PpsVerdict::Reanchored));
    let (w, n) = worst(&out, LockState::Locked);
    assert!(n > 4000);
    assert!(w < 1_000, "worst locked error {w} ns");
}

#[test]
fn pps_loss_holds_over_then_drops_time() {
    let out = Scenario {
        duration_s: 20.0,
        pps_until_s: 4.0,
        seed: 14,
        ..Scenario::default()
    }
    .run();
    let (w, n) = worst(&out, LockState::Holdover);
    assert!(n > 1000);
    // 10 s of extrapolation with 40 ns jitter: a few hundred ns at most.
    assert!(w < 2_000, "worst holdover error {w} ns");
    let unlocked_after: Vec<_> = out
        .points
        .iter()
        .filter(|(truth, _)| *truth > (342_650.3e9 as i64) + 4 * NS_PER_S + 11 * NS_PER_S)
        .collect();
    assert!(!unlocked_after.is_empty());
    assert!(unlocked_after
        .iter()
        .all(|(_, t)| t.lock == LockState::Unlocked && t.gps.is_none()));
}

#[test]
fn a_units_packet_with_a_zero_or_nan_tick_is_ignored_and_pps_loss_still_drops_time() {
    // Before the check a zero unit made every echo's age 0: locked forever after the PPS
    // stopped.
    let out = Scenario {
        duration_s: 20.0,
        pps_until_s: 4.0,
        units: vec![
            (2.0, 0.0),
            // In range, but 64,000 times shorter than the tick the pulses measured.
            (2.5, 2e-12),
            (3.0, f64::NAN),
            (5.0, 1e-300),
            (6.0, TIME_UNIT_S),
        ],
        seed: 14,
        ..Scenario::default()
    }
    .run();
    assert_eq!(out.tagger.clock().stats().bad_time_units, 4);
    assert_eq!(out.tagger.time_unit_s(), TIME_UNIT_S);
    let (w, n) = worst(&out, LockState::Locked);
    assert!(n > 100 && w < 1_000, "worst locked error {w} ns over {n}");
    let late = out
        .points
        .iter()
        .filter(|(truth, _)| *truth > (342_650.3e9 as i64) + 15 * NS_PER_S);
    assert!(late
        .clone()
        .all(|(_, t)| t.lock == LockState::Unlocked && t.gps.is_none()));
    assert!(late.count() > 1000);
}

#[test]
fn counter_wrap_around_is_seamless() {
    // 32-bit counter 5 s before its wrap.
    let start = (1u64 << 32) - (5.0 / TIME_UNIT_S) as u64;
    let out = Scenario {
        start_coarse: start,
        seed: 15,
        ..Scenario::default()
    }
    .run();
    let (w, n) = worst(&out, LockState::Locked);
    assert!(n > 4000);
    assert!(w < 1_000, "worst locked error {w} ns");
    // Internal time keeps increasing through the wrap.
    assert!(out
        .points
        .windows(2)
        .all(|p| p[1].1.internal_s > p[0].1.internal_s));
}

#[test]
fn week_rollover_carries_into_the_next_week() {
    let out = Scenario {
        start_sow: 604_795.5,
        seed: 16,
        ..Scenario::default()
    }
    .run();
    let (w, n) = worst(&out, LockState::Locked);
    assert!(n > 4000);
    assert!(w < 1_000, "worst locked error {w} ns");
    let last = out.points.last().unwrap().1.gps.unwrap();
    assert_eq!(last.week(), WEEK + 1);
}

#[test]
fn random_scenarios_stay_within_a_microsecond() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for round in 0..24 {
        let scenario = Scenario {
            drift_ppm: rng.gen_range(-40.0..40.0),
            drift_rate_ppm_per_s: rng.gen_range(-0.05..0.05),
            jitter_ns: rng.gen_range(0.0..100.0),
            start_coarse: rng.gen_range(0..(1u64 << 32)),
            start_sow: rng.gen_range(0.0..604_799.0),
            duration_s: 8.0,
            shot_period_s: 0.005,
            missing: if rng.gen_bool(0.5) {
                vec![rng.gen_range(2..6)]
            } else {
                Vec::new()
            },
            false_pulses: if rng.gen_bool(0.5) {
                vec![(rng.gen_range(1..6), rng.gen_range(0.1..0.9))]
            } else {
                Vec::new()
            },
            seed: round,
            ..Scenario::default()
        };
        let out = scenario.run();
        let (w, n) = worst(&out, LockState::Locked);
        assert!(n > 500, "round {round}: {n} locked points");
        assert!(w < 1_000, "round {round}: worst locked error {w} ns");
        let (w, _) = worst(&out, LockState::Holdover);
        assert!(w < 1_000, "round {round}: worst holdover error {w} ns");
        let stats = out.tagger.clock().stats();
        assert_eq!(
            stats.rejected as usize,
            scenario.false_pulses.len(),
            "round {round}"
        );
    }
}
