//! The ray caster against the scene: points on surfaces, agreement with the naive caster,
//! footprint mixing at target edges, line candidate filtering.

use nalgebra::Vector3;
use onesite_sim::raycast::{cast_naive, covered_fraction, footprint_samples, Beam, Caster};
use onesite_sim::trajectory::{MountingTruth, Trajectory};
use onesite_sim::world::{PrimitiveKind, World};
use onesite_sim::Scenario;
use rand::{Rng, SeedableRng};

fn load(name: &str) -> Scenario {
    let path = format!("{}/../config/sim/{name}", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

fn scanner_origin(sc: &Scenario) -> Vector3<f64> {
    let tr = Trajectory::from_scenario(sc);
    let stop = tr.calibration_stop().unwrap();
    let st = tr.state_at(tr.segments[stop].t0_s + 1.0);
    MountingTruth::from_scenario(sc).scanner_pose(&st).0
}

fn dir(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

const PENCIL: Beam = Beam {
    exit_radius_m: 0.0,
    half_divergence_rad: 0.0,
};

#[test]
fn every_example_scenario_parses() {
    let dir = format!("{}/../config/sim", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            Scenario::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 3, "expected the example scenarios in {dir}");
}

#[test]
fn unknown_fields_are_rejected() {
    let text = std::fs::read_to_string(format!(
        "{}/../config/sim/default.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let bad = text.replace("[scanner]\n", "[scanner]\nrange_noise_mm = 3.0\n");
    assert!(Scenario::from_toml_str(&bad).is_err());
    let bad = text.replace("[mounting]\n", "[mounting]\nlever_arm = [0.0, 0.0, 0.0]\n");
    assert!(Scenario::from_toml_str(&bad).is_err());
}

#[test]
fn clean_hits_lie_on_the_hit_primitive() {
    let sc = load("default.toml");
    let world = World::from_scenario(&sc);
    let o = scanner_origin(&sc);
    let caster = Caster::new(&world, &o, PENCIL);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut hits = 0;
    for _ in 0..20_000 {
        let d = dir(
            rng.gen_range(0.3..2.6),
            rng.gen_range(0.0..std::f64::consts::TAU),
        );
        for e in caster.cast(&d).as_slice() {
            let p = o + d * e.range_m;
            let prim = &world.primitives[e.primitive as usize];
            assert!(prim.plane_distance(&p) < 1e-9);
            assert!(prim.contains(&p, 1e-9));
            // nothing is nearer along the ray
            let naive = cast_naive(&world, &o, &d, PENCIL, &[(0.0, 0.0)]);
            assert!((naive.as_slice()[0].range_m - e.range_m).abs() < 1e-9);
            hits += 1;
        }
    }
    assert!(hits > 10_000, "hits {hits}");
}

#[test]
fn line_candidates_lose_no_hit() {
    let sc = load("clutter.toml");
    let world = World::from_scenario(&sc);
    let o = scanner_origin(&sc);
    let beam = Beam {
        exit_radius_m: 0.0035,
        half_divergence_rad: 0.15e-3,
    };
    let caster = Caster::new(&world, &o, beam);
    let mut kept = 0;
    for k in 0..360 {
        let phi = (k as f64).to_radians();
        let normal = Vector3::new(-phi.sin(), phi.cos(), 0.0);
        let cands = caster.line_candidates(&normal);
        kept += cands.decals.len();
        for j in 0..400 {
            let d = dir(0.2 + j as f64 * 0.007, phi);
            assert_eq!(
                caster.cast(&d),
                caster.cast_with(&cands, &d),
                "phi {k} j {j}"
            );
        }
    }
    // the filter keeps on average far fewer decals than there are
    assert!(
        kept * 4 < 360 * caster.all_candidates().decals.len(),
        "kept {kept}"
    );
}

#[test]
fn footprint_fraction_matches_sampled_footprint_across_a_target_edge() {
    let sc = load("default.toml");
    let world = World::from_scenario(&sc);
    let o = scanner_origin(&sc);
    // a wide beam so the mixing zone is resolved
    let beam = Beam {
        exit_radius_m: 0.01,
        half_divergence_rad: 0.0,
    };
    let caster = Caster::new(&world, &o, beam);
    let samples = footprint_samples(40);
    let t = world.primitives.iter().find(|p| p.name == "T03").unwrap();
    let mut last_fraction = 2.0;
    for k in -20..=20 {
        // walk across the target's edge along its in-plane u axis
        let p = t.center + t.u * (0.05 + k as f64 * 0.001);
        let d = (p - o).normalize();
        let fast = caster.cast(&d);
        let naive = cast_naive(&world, &o, &d, beam, &samples);
        assert_eq!(fast.as_slice().len(), 1);
        assert_eq!(naive.as_slice().len(), 1);
        let (f, n) = (fast.as_slice()[0], naive.as_slice()[0]);
        assert!(
            (f.reflectance_db - n.reflectance_db).abs() < 0.6,
            "k {k}: {f:?} vs {n:?}"
        );
        assert!((f.range_m - n.range_m).abs() < 2e-3);
        let on_target = world.primitives[f.primitive as usize].kind == PrimitiveKind::Target;
        let frac = if on_target {
            f.fraction
        } else {
            1.0 - f.fraction
        };
        assert!(
            frac <= last_fraction + 1e-6,
            "fraction must fall across the edge"
        );
        last_fraction = frac;
    }
    assert!(last_fraction < 1e-6);
    assert!((covered_fraction(0.0) - 0.5).abs() < 1e-12);
}

#[test]
fn target_centre_returns_bright_and_wall_dark() {
    let sc = load("default.toml");
    let world = World::from_scenario(&sc);
    let o = scanner_origin(&sc);
    let beam = Beam {
        exit_radius_m: 0.0035,
        half_divergence_rad: 0.15e-3,
    };
    let caster = Caster::new(&world, &o, beam);
    for t in world
        .primitives
        .iter()
        .filter(|p| p.kind == PrimitiveKind::Target)
    {
        let d = (t.center - o).normalize();
        let r = caster.cast(&d);
        let e = r.as_slice()[0];
        assert_eq!(world.primitives[e.primitive as usize].name, t.name);
        assert!((e.range_m - (t.center - o).norm()).abs() < 1e-9);
        assert!(e.reflectance_db > 0.0);
        let beside = (t.center + t.u * 0.2 - o).normalize();
        assert!(caster.cast(&beside).as_slice()[0].reflectance_db < -8.0);
    }
}

#[test]
fn the_post_hides_t03_in_the_occluded_site() {
    let sc = load("occluded.toml");
    let world = World::from_scenario(&sc);
    let o = scanner_origin(&sc);
    let caster = Caster::new(&world, &o, PENCIL);
    let t = world.targets.iter().find(|t| t.id == "T03").unwrap();
    let e = caster.cast(&(t.center_s - o).normalize()).as_slice()[0];
    assert_eq!(world.primitives[e.primitive as usize].name, "lamp post");
    // the same ray in the default site hits T03
    let sc = load("default.toml");
    let world = World::from_scenario(&sc);
    let caster = Caster::new(&world, &o, PENCIL);
    let e = caster.cast(&(t.center_s - o).normalize()).as_slice()[0];
    assert_eq!(world.primitives[e.primitive as usize].name, "T03");
}

#[test]
fn a_fault_occluded_target_is_not_seen_but_still_known() {
    let mut sc = load("default.toml");
    sc.faults.occluded_targets = vec!["T05".into()];
    sc.validate().unwrap();
    let world = World::from_scenario(&sc);
    assert!(world.primitives.iter().all(|p| p.name != "T05"));
    assert!(world.targets.iter().any(|t| t.id == "T05" && t.occluded));
    sc.faults.occluded_targets = vec!["T99".into()];
    assert!(sc.validate().is_err());
}
