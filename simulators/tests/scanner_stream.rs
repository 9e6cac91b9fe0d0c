//! The VZ-400 stepper's RXP stream, read back with the project's RXP reader: zero rejects,
//! points on the scene surfaces within the noise, deterministic bytes, clock drift visible.

use bytes::BytesMut;
use nalgebra::Vector3;
use onesite_rxp::{Measurement, RxpReader};
use onesite_sim::scanner::{shots_in_fov, ScannerSim};
use onesite_sim::scenario::{FieldOfView, ShotEncoding};
use onesite_sim::trajectory::{MountingTruth, Trajectory};
use onesite_sim::world::World;
use onesite_sim::Scenario;

fn scenario(encoding: ShotEncoding) -> Scenario {
    let path = format!("{}/../config/sim/default.toml", env!("CARGO_MANIFEST_DIR"));
    let mut sc = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    sc.scanner.shot_encoding = encoding;
    sc
}

fn coarse_fov() -> FieldOfView {
    FieldOfView {
        theta_min_deg: 60.0,
        theta_max_deg: 100.0,
        theta_step_deg: 0.5,
        phi_min_deg: 0.0,
        phi_max_deg: 360.0,
        phi_step_deg: 1.0,
    }
}

/// Runs a frame scan at the calibration stop; returns the stream and the scan start time.
fn frame_scan_stream(sc: &Scenario, seed: u64) -> (BytesMut, f64, ScannerSim) {
    let tr = Trajectory::from_scenario(sc);
    let stop = &tr.segments[tr.calibration_stop().unwrap()];
    let mut sim = ScannerSim::new(sc, seed);
    let mut out = sim.stream_header();
    let t0 = stop.t0_s + 2.0;
    sim.advance_to(t0); // before any client: discarded
    let dur = sim.start_frame_scan(coarse_fov()).duration_s();
    let mut t = t0;
    while t < t0 + dur + 1.5 {
        t += 0.05;
        out.extend_from_slice(&sim.advance_to(t));
    }
    (out, t0, sim)
}

fn decode_all(bytes: &BytesMut) -> (Vec<Measurement>, RxpReader) {
    let mut reader = RxpReader::new();
    let mut buf = bytes.clone();
    let mut out = Vec::new();
    while let Some(m) = reader.decode(&mut buf).unwrap() {
        out.push(m);
    }
    while let Some(m) = reader.decode_eof(&mut buf).unwrap() {
        out.push(m);
    }
    (out, reader)
}

fn check_stream(encoding: ShotEncoding) {
    let sc = scenario(encoding);
    let (bytes, t0, sim) = frame_scan_stream(&sc, 5);
    let (ms, reader) = decode_all(&bytes);
    let fs = reader.framer().stats();
    assert_eq!(fs.garbage_bytes, 0);
    assert_eq!(fs.bad_escapes, 0);
    assert_eq!(fs.unresolved_short_ids, 0);
    assert_eq!(reader.decode_errors(), 0);
    let a = reader.assembler().stats();
    assert_eq!(
        a.missing_echoes + a.echoes_without_shot + a.orphan_shot_frames + a.orphan_echo_frames,
        0
    );
    assert_eq!(a.shots, sim.stats().shots);
    assert_eq!(a.shots, shots_in_fov(&coarse_fov()));
    assert_eq!(a.echoes, sim.stats().echoes);
    assert!(a.unknown.is_empty(), "unknown packets {:?}", a.unknown);

    // Points on surfaces: the true scanner pose at the stop, SOCS -> site frame.
    let world = World::from_scenario(&sc);
    let tr = Trajectory::from_scenario(&sc);
    let (o, r_s_from_l) = MountingTruth::from_scenario(&sc).scanner_pose(&tr.state_at(t0));
    let sigma = sc.scanner.range_noise_m;
    let (mut n, mut within, mut targets) = (0, 0, 0);
    let mut frames = (0, 0);
    for m in &ms {
        match m {
            Measurement::FrameStart(_) => frames.0 += 1,
            Measurement::FrameStop => frames.1 += 1,
            Measurement::Echo(e) => {
                let (st, ct) = e.line_angle_rad.sin_cos();
                let (sp, cp) = e.frame_angle_rad.sin_cos();
                let x_l = Vector3::new(st * cp, st * sp, ct) * e.range_m;
                let p = o + r_s_from_l * x_l;
                let (d, i) = world
                    .distance_to_scene(&p, 0.02)
                    .expect("a point over no surface");
                n += 1;
                if d < 4.0 * sigma + 1e-3 {
                    within += 1;
                }
                assert!(
                    d < 10.0 * sigma,
                    "point {p} is {d} m off {}",
                    world.primitives[i].name
                );
                if e.reflectance_db > 0.0 {
                    targets += 1;
                }
            }
            _ => {}
        }
    }
    assert_eq!(frames, (1, 1));
    assert!(n > 10_000, "echoes {n}");
    assert!(
        within as f64 > 0.995 * n as f64,
        "{within} of {n} within 4 sigma"
    );
    assert!(targets > 0, "no bright echo at all");
}

#[test]
fn plain_stream_decodes_cleanly_and_points_lie_on_surfaces() {
    check_stream(ShotEncoding::Plain);
}

#[test]
fn packed_stream_decodes_cleanly_and_points_lie_on_surfaces() {
    check_stream(ShotEncoding::Packed);
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let sc = scenario(ShotEncoding::Packed);
    let a = frame_scan_stream(&sc, 9).0;
    let b = frame_scan_stream(&sc, 9).0;
    let c = frame_scan_stream(&sc, 10).0;
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn pps_pairs_show_the_configured_drift() {
    let sc = scenario(ShotEncoding::Plain);
    let (bytes, _, _) = frame_scan_stream(&sc, 1);
    let (ms, _) = decode_all(&bytes);
    let pps: Vec<(u32, u64)> = ms
        .iter()
        .filter_map(|m| match m {
            Measurement::Pps(p) if !p.source.is_ext() => Some((p.ticks32(), p.pps)),
            _ => None,
        })
        .collect();
    assert!(pps.len() >= 2);
    let unit = f64::from(onesite_sim::scanner::clock::TIME_UNIT_S);
    for w in pps.windows(2) {
        assert_eq!(w[1].1 - w[0].1, 1000, "pps in ms of week, one per second");
        let ticks = f64::from(w[1].0.wrapping_sub(w[0].0));
        let ppm = (ticks * unit - 1.0) * 1e6;
        // 20 ns jitter on a 1 s interval is 0.03 ppm at 1 sigma
        assert!(
            (ppm - sc.scanner.clock_drift_ppm).abs() < 0.3,
            "drift {ppm} ppm"
        );
    }
}

#[test]
fn line_scans_while_driving_lie_on_surfaces_at_each_shot_pose() {
    let sc = scenario(ShotEncoding::Packed);
    let tr = Trajectory::from_scenario(&sc);
    // the first drive segment
    let drive = tr.segments.iter().find(|s| !s.stopped).unwrap();
    let mut sim = ScannerSim::new(&sc, 2);
    let mut out = sim.stream_header();
    sim.advance_to(drive.t0_s + 0.5);
    sim.start_line_scanning();
    let mut t = drive.t0_s + 0.5;
    while t < drive.t0_s + 2.5 {
        t += 0.1;
        out.extend_from_slice(&sim.advance_to(t));
    }
    let (ms, reader) = decode_all(&out);
    assert_eq!(reader.decode_errors(), 0);
    let world = World::from_scenario(&sc);
    let m = MountingTruth::from_scenario(&sc);
    let rate = 1.0 + sc.scanner.clock_drift_ppm * 1e-6;
    let mut n = 0;
    for e in ms.iter().filter_map(|m| match m {
        Measurement::Echo(e) => Some(e),
        _ => None,
    }) {
        // invert the clock model to the shot's true time
        let t_s = (e.internal_time_s - sc.scanner.clock_offset_s) / rate;
        let (o, r_s_from_l) = m.scanner_pose(&tr.state_at(t_s));
        let (st, ct) = e.line_angle_rad.sin_cos();
        let (sp, cp) = e.frame_angle_rad.sin_cos();
        let p = o + r_s_from_l * (Vector3::new(st * cp, st * sp, ct) * e.range_m);
        let (d, _) = world.distance_to_scene(&p, 0.02).expect("over a surface");
        assert!(
            d < 10.0 * sc.scanner.range_noise_m,
            "{p}: {d} m off at t {t_s}"
        );
        n += 1;
    }
    assert!(n > 50_000, "{n} echoes in 2 s of line scanning");
}
