//! Ray-caster benchmark: the fast caster (per-pose preparation, per-line candidate filter,
//! analytic footprint) against the naive baseline (every primitive, sampled footprint), on the
//! default site from the calibration stop, in one run. Then one full 0.03 deg panorama
//! (theta 30..130 deg, phi 0..360 deg, about 40 million shots) with the fast caster.
//!
//! Run: `cargo bench -p onesite-sim --bench raycast`

use criterion::{black_box, Criterion, Throughput};
use nalgebra::{Matrix3, Vector3};
use onesite_sim::raycast::{cast_naive, Beam, Caster};
use onesite_sim::trajectory::{MountingTruth, Trajectory};
use onesite_sim::world::World;
use onesite_sim::Scenario;
use std::time::Instant;

struct Setup {
    world: World,
    origin: Vector3<f64>,
    r_s_from_l: Matrix3<f64>,
    beam: Beam,
}

fn setup() -> Setup {
    let path = format!("{}/../config/sim/default.toml", env!("CARGO_MANIFEST_DIR"));
    let sc = Scenario::from_file(std::path::Path::new(&path)).expect("default scenario");
    let tr = Trajectory::from_scenario(&sc);
    let stop = tr.calibration_stop().expect("a stop");
    let st = tr.state_at(tr.segments[stop].t0_s + 1.0);
    let (origin, r_s_from_l) = MountingTruth::from_scenario(&sc).scanner_pose(&st);
    let beam = Beam {
        exit_radius_m: sc.scanner.beam_exit_diameter_m / 2.0,
        half_divergence_rad: sc.scanner.beam_divergence_mrad * 1e-3 / 2.0,
    };
    Setup {
        world: World::from_scenario(&sc),
        origin,
        r_s_from_l,
        beam,
    }
}

/// Casts `lines` scan lines of `thetas` from the fast caster; returns the number of echoes.
fn fast_lines(s: &Setup, caster: &Caster, thetas: &[(f64, f64)], phis: &[f64]) -> usize {
    let mut n = 0;
    for &phi in phis {
        let (sp, cp) = phi.sin_cos();
        let line_normal_s = s.r_s_from_l * Vector3::new(-sp, cp, 0.0);
        let cands = caster.line_candidates(&line_normal_s);
        for &(st, ct) in thetas {
            let d = s.r_s_from_l * Vector3::new(st * cp, st * sp, ct);
            n += caster.cast_with(&cands, &d).as_slice().len();
        }
    }
    n
}

fn naive_lines(s: &Setup, samples: &[(f64, f64)], thetas: &[(f64, f64)], phis: &[f64]) -> usize {
    let mut n = 0;
    for &phi in phis {
        let (sp, cp) = phi.sin_cos();
        for &(st, ct) in thetas {
            let d = s.r_s_from_l * Vector3::new(st * cp, st * sp, ct);
            n += cast_naive(&s.world, &s.origin, &d, s.beam, samples)
                .as_slice()
                .len();
        }
    }
    n
}

/// CPU time of this thread, s (Linux `/proc/thread-self/schedstat`: ns on the CPU), so that
/// the per-core figure is not diluted by other processes sharing the machine.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn theta_table(step_deg: f64) -> Vec<(f64, f64)> {
    let n = (100.0 / step_deg).round() as usize + 1;
    (0..n)
        .map(|i| (30.0 + i as f64 * step_deg).to_radians().sin_cos())
        .collect()
}

fn main() {
    let s = setup();
    let thetas = theta_table(0.03);
    // 36 lines spread around the full circle (every 10 deg): all walls and clutter are met
    let phis: Vec<f64> = (0..36)
        .map(|k| (k as f64 * 10.0 + 0.013).to_radians())
        .collect();
    let shots = (thetas.len() * phis.len()) as u64;
    let samples7: Vec<(f64, f64)> = std::iter::once((0.0, 0.0))
        .chain((0..6).map(|k| {
            let a = k as f64 * std::f64::consts::FRAC_PI_3;
            (0.7 * a.cos(), 0.7 * a.sin())
        }))
        .collect();

    let mut c = Criterion::default().configure_from_args().sample_size(10);
    {
        let mut g = c.benchmark_group("raycast");
        g.throughput(Throughput::Elements(shots));
        g.bench_function(
            "fast (prepared pose, line filter, analytic footprint)",
            |b| {
                b.iter(|| {
                    let caster = Caster::new(&s.world, &s.origin, s.beam);
                    black_box(fast_lines(&s, &caster, &thetas, &phis))
                })
            },
        );
        g.bench_function("naive (all primitives, 7 sub-rays)", |b| {
            b.iter(|| black_box(naive_lines(&s, &samples7, &thetas, &phis)))
        });
        g.bench_function("naive (all primitives, 1 ray)", |b| {
            b.iter(|| black_box(naive_lines(&s, &[(0.0, 0.0)], &thetas, &phis)))
        });
        g.finish();
    }
    c.final_summary();

    // One full 0.03 deg panorama with the fast caster, timed once.
    let all_phis: Vec<f64> = (0..12_000)
        .map(|k| (k as f64 * 0.03).to_radians())
        .collect();
    let cpu0 = thread_cpu_s();
    let t0 = Instant::now();
    let caster = Caster::new(&s.world, &s.origin, s.beam);
    let echoes = fast_lines(&s, &caster, &thetas, &all_phis);
    let dt = t0.elapsed().as_secs_f64();
    let cpu = thread_cpu_s().zip(cpu0).map(|(b, a)| b - a);
    let n = (thetas.len() * all_phis.len()) as f64;
    println!(
        "full panorama 0.03 deg: {} shots, {} echoes, {:.2} s wall, {:.2} M shots/s wall",
        n as u64,
        echoes,
        dt,
        n / dt / 1e6
    );
    if let Some(cpu) = cpu {
        println!(
            "full panorama 0.03 deg: {cpu:.2} s on the CPU (this thread), {:.2} M shots/s per core",
            n / cpu / 1e6
        );
    }
}
