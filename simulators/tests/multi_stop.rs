//! Several calibration stops in one scenario (`config/sim/three-stops.toml`): the stops, their
//! headings and places, the POS's datum offset on every position, the truth file, and that
//! every stop sees the targets.

use nalgebra::Vector3;
use onesite_core::geodesy::{r_n_from_e, Geodetic};
use onesite_sim::pos_model::PosModel;
use onesite_sim::raycast::{Beam, Caster};
use onesite_sim::trajectory::{MountingTruth, Trajectory};
use onesite_sim::truth::{build_truth, Truth};
use onesite_sim::world::{PrimitiveKind, World};
use onesite_sim::Scenario;

fn three_stops() -> Scenario {
    let path = format!(
        "{}/../config/sim/three-stops.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

/// The difference of two headings wrapped to 0..180 deg.
fn heading_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

#[test]
fn three_calibration_stops_at_headings_120_deg_apart_within_a_small_geofence() {
    let sc = three_stops();
    let tr = Trajectory::from_scenario(&sc);
    let stops = tr.calibration_stops();
    assert_eq!(stops.len(), 3);
    assert_eq!(tr.calibration_stop(), Some(stops[0]));
    let pos = PosModel::new(&sc, 1);
    let mut places = Vec::new();
    let mut headings = Vec::new();
    for &i in &stops {
        let s = &tr.segments[i];
        let a = tr.state_at(s.t0_s + 1.0);
        let b = tr.state_at(s.t0_s + s.duration_s - 1.0);
        assert!(a.stopped && (a.position_s - b.position_s).norm() < 1e-9);
        places.push(a.position_s);
        headings.push(pos.true_pose(s.t0_s + 1.0).rph_deg[2]);
        // Reached by driving: the segment before moves and turns.
        let before = &tr.segments[i - 1];
        assert!(!before.stopped && before.speed_mps > 0.0);
    }
    for (k, want) in [90.0, 330.0, 210.0].iter().enumerate() {
        assert!(
            heading_gap(headings[k], *want) < 0.5,
            "stop {k}: {}",
            headings[k]
        );
    }
    for a in 0..3 {
        for b in a + 1..3 {
            assert!(heading_gap(headings[a], headings[b]) > 100.0);
        }
    }
    let centre = places.iter().sum::<Vector3<f64>>() / 3.0;
    for p in &places {
        assert!(
            (p - centre).xy().norm() < 20.0,
            "stop at {p:?}, centre {centre:?}"
        );
    }
}

#[test]
fn the_datum_offset_is_on_every_pos_position_and_each_stop_has_its_own_error() {
    let mut sc = three_stops();
    sc.pos.record_position_noise_m = 0.0;
    sc.pos.record_attitude_noise_deg = 0.0;
    let offset = Vector3::from(sc.pos.datum_offset_m);
    assert_eq!(offset, Vector3::new(0.05, -0.04, 0.02));
    let mut without = sc.clone();
    without.pos.datum_offset_m = [0.0; 3];
    let mut with_datum = PosModel::new(&sc, 7);
    let mut plain = PosModel::new(&without, 7);
    let tr = with_datum.trajectory().clone();
    let ned_error = |model: &mut PosModel, t: f64| {
        let r = model.record(t);
        let reported = Geodetic::from_deg(r.lat_deg, r.lon_deg, r.alt_m)
            .to_ecef()
            .0;
        let truth = model.true_pose(t);
        let g = Geodetic::from_deg(truth.lat_lon_h[0], truth.lat_lon_h[1], truth.lat_lon_h[2]);
        r_n_from_e(g.lat_rad, g.lon_rad) * (reported - truth.position_e)
    };
    let mut errors = Vec::new();
    for &i in &tr.calibration_stops() {
        let t = tr.segments[i].t0_s + 10.0;
        let e = ned_error(&mut with_datum, t);
        let e0 = ned_error(&mut plain, t);
        assert!((e - e0 - offset).norm() < 1e-6, "stop {i}: {e:?} vs {e0:?}");
        let drawn = Vector3::from(with_datum.segment_errors()[i].position_ned_m);
        assert!((e0 - drawn).norm() < 1e-6);
        errors.push(drawn);
    }
    assert!(errors[0] != errors[1] && errors[1] != errors[2]);
    // The drawn errors follow the scenario's 5 mm (loosely: three draws).
    assert!(errors.iter().all(|e| e.norm() < 0.05));
}

#[test]
fn the_truth_lists_every_calibration_stop_and_the_datum_offset() {
    let sc = three_stops();
    let truth = build_truth(&sc, 3, None, None);
    assert_eq!(truth.pos_datum_offset_ned_m, [0.05, -0.04, 0.02]);
    let cal: Vec<_> = truth.stops.iter().filter(|s| s.calibration).collect();
    assert_eq!(cal.len(), 3);
    let pos = PosModel::new(&sc, 3);
    for (k, s) in cal.iter().enumerate() {
        assert_eq!(s.calibration_index, Some(k));
        assert!((s.end_sow_s - s.start_sow_s - s.duration_s).abs() < 1e-9);
        assert_eq!(s.heading_deg, s.rph_deg[2]);
        assert_eq!(
            s.position_error_ned_m,
            pos.segment_errors()[s.index].position_ned_m
        );
        assert_eq!(s.reported_position_rms_m, [0.005; 3]);
    }
    assert!(truth
        .stops
        .iter()
        .filter(|s| !s.calibration)
        .all(|s| s.calibration_index.is_none()));
    let text = truth.to_toml();
    assert!(text.contains("pos_datum_offset_ned_m"));
    let back: Truth = toml::from_str(&text).unwrap();
    assert_eq!(back, truth);
}

#[test]
fn every_calibration_stop_sees_most_targets_inside_the_frame_scan() {
    let sc = three_stops();
    let world = World::from_scenario(&sc);
    let tr = Trajectory::from_scenario(&sc);
    let m = MountingTruth::from_scenario(&sc);
    let fov = &sc.scanner.frame_scan;
    let pencil = Beam {
        exit_radius_m: 0.0,
        half_divergence_rad: 0.0,
    };
    for &i in &tr.calibration_stops() {
        let st = tr.state_at(tr.segments[i].t0_s + 1.0);
        let (o, r_s_from_l) = m.scanner_pose(&st);
        let caster = Caster::new(&world, &o, pencil);
        let mut seen = 0;
        for t in world
            .primitives
            .iter()
            .filter(|p| p.kind == PrimitiveKind::Target)
        {
            let d = (t.center - o).normalize();
            let theta = (r_s_from_l.transpose() * d)
                .z
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            let inside = (fov.theta_min_deg..=fov.theta_max_deg).contains(&theta);
            let first = caster.cast(&d).as_slice().first().copied();
            let hit = first.is_some_and(|e| world.primitives[e.primitive as usize].name == t.name);
            // Facing the scanner, not seen edge-on.
            let facing = t.normal.dot(&(-d)) > 0.2;
            if inside && hit && facing {
                seen += 1;
            }
        }
        assert!(seen >= 8, "stop {i}: {seen} targets seen");
    }
}
