//! Window scans with a VZ-400's timing: the head's slew to the window, lines that cost a whole
//! mirror sweep of the line field (clamped by 120 lines/s and by the head's 60 deg/s), the
//! refused steps, a window across the 0/360 deg seam, and the head staying where the last
//! window ended. Expected times are computed here from the datasheet figures, not taken from
//! the simulator's own timing functions.

use bytes::BytesMut;
use nalgebra::Vector3;
use onesite_rxp::{Echo, Measurement, RxpReader};
use onesite_sim::scanner::clock::time_unit_hi_prec_s;
use onesite_sim::scanner::stepper::{FRAME_CIRCLE_COUNT, LINE_CIRCLE_COUNT};
use onesite_sim::scanner::{LineLimit, ScannerSim, WindowError};
use onesite_sim::scenario::{FieldOfView, TargetSpec};
use onesite_sim::trajectory::{MountingTruth, Trajectory};
use onesite_sim::Scenario;

const RATE_HZ: f64 = 122_000.0;
const FIELD_DEG: f64 = 100.0; // theta 30..130

fn small() -> Scenario {
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(std::path::Path::new(&path)).unwrap()
}

fn window(theta: [f64; 3], phi: [f64; 3]) -> FieldOfView {
    FieldOfView {
        theta_min_deg: theta[0],
        theta_max_deg: theta[1],
        theta_step_deg: theta[2],
        phi_min_deg: phi[0],
        phi_max_deg: phi[1],
        phi_step_deg: phi[2],
    }
}

/// The line of the datasheet model: the whole field's shots at the rate, at least 1/120 s and
/// at least one head step at `head_deg_s`.
fn line_s(theta_step: f64, phi_step: f64, head_deg_s: f64) -> f64 {
    (FIELD_DEG / theta_step / RATE_HZ)
        .max(1.0 / 120.0)
        .max(phi_step / head_deg_s)
}

fn grid(min: f64, max: f64, step: f64) -> u32 {
    ((max - min) / step + 1e-9).floor() as u32 + 1
}

/// A stepper standing at the calibration stop of `sc`, idle, 2 s into the stop (the scanner
/// is mounted upside down: theta below 90 deg looks at the ground).
fn at_stop(sc: &Scenario) -> (ScannerSim, BytesMut) {
    let tr = Trajectory::from_scenario(sc);
    let stop = &tr.segments[tr.calibration_stop().unwrap()];
    let mut sim = ScannerSim::new(sc, 4);
    let out = sim.stream_header();
    sim.advance_to(stop.t0_s + 2.0);
    (sim, out)
}

/// Advances `sim` to `t_s` in uneven chunks, appending the bytes to `out`.
fn run_to(sim: &mut ScannerSim, out: &mut BytesMut, t_s: f64) {
    while sim.time_s() < t_s {
        let t = (sim.time_s() + 0.137).min(t_s);
        out.extend_from_slice(&sim.advance_to(t));
    }
}

fn decode(bytes: &BytesMut) -> Vec<Measurement> {
    let mut reader = RxpReader::new();
    let mut buf = bytes.clone();
    let mut out = Vec::new();
    while let Some(m) = reader.decode(&mut buf).unwrap() {
        out.push(m);
    }
    while let Some(m) = reader.decode_eof(&mut buf).unwrap() {
        out.push(m);
    }
    assert_eq!(reader.decode_errors(), 0);
    out
}

fn echoes(ms: &[Measurement]) -> Vec<&Echo> {
    ms.iter()
        .filter_map(|m| match m {
            Measurement::Echo(e) => Some(e),
            _ => None,
        })
        .collect()
}

/// True time of a shot from its high-resolution counter (the scenario's clock model inverted).
fn shot_time_s(sc: &Scenario, e: &Echo) -> f64 {
    assert!(e.systime_hr);
    let internal = e.systime as f64 * f64::from(time_unit_hi_prec_s());
    (internal - sc.scanner.clock_offset_s) / (1.0 + sc.scanner.clock_drift_ppm * 1e-6)
}

fn raw(deg: f64, count: u32) -> i64 {
    (deg.rem_euclid(360.0) / 360.0 * f64::from(count)).round() as i64 % i64::from(count)
}

/// One window scan: its pattern, the expected slew and line, and where its shots start in the
/// stream.
struct Case {
    fov: FieldOfView,
    slew_s: f64,
    line_s: f64,
    limit: LineLimit,
    t_command_s: f64,
    first_shot: u64,
}

/// Scans `fov` from the current time; checks that it ends exactly at slew + lines x line.
fn scan(
    sim: &mut ScannerSim,
    out: &mut BytesMut,
    fov: FieldOfView,
    slew_s: f64,
    line: f64,
) -> Case {
    let t0 = sim.time_s();
    let first_shot = sim.stats().shots;
    let frames = sim.stats().frames;
    let timing = sim.start_frame_scan(fov.clone());
    let lines = grid(fov.phi_min_deg, fov.phi_max_deg, fov.phi_step_deg);
    let end = t0 + slew_s + f64::from(lines) * line;
    assert!((timing.duration_s() - (end - t0)).abs() < 1e-9, "predicted");
    run_to(sim, out, end - 1e-6);
    assert!(sim.is_measuring(), "ended before slew + lines x line");
    assert_eq!(sim.stats().frames, frames);
    run_to(sim, out, end + 1e-6);
    assert!(
        !sim.is_measuring(),
        "still scanning after slew + lines x line"
    );
    assert_eq!(sim.stats().frames, frames + 1);
    let n = grid(fov.theta_min_deg, fov.theta_max_deg, fov.theta_step_deg);
    assert_eq!(sim.stats().shots - first_shot, u64::from(lines * n));
    let last_phi = fov.phi_min_deg + f64::from(lines - 1) * fov.phi_step_deg;
    let head = sim.head_angle_deg();
    assert!(
        (head - last_phi.rem_euclid(360.0)).abs() < 1e-9,
        "the head rests at {head} deg, not on the last line {last_phi}"
    );
    Case {
        fov,
        slew_s,
        line_s: line,
        limit: timing.limit,
        t_command_s: t0,
        first_shot,
    }
}

/// Every echo of `case` was fired at command + slew + j x line + (theta - 30) / 100 x line,
/// on its line's head angle and its zenith angle.
fn check_shot_times(sc: &Scenario, case: &Case, ms: &[Measurement]) -> usize {
    let f = &case.fov;
    let n = u64::from(grid(f.theta_min_deg, f.theta_max_deg, f.theta_step_deg));
    let lines = u64::from(grid(f.phi_min_deg, f.phi_max_deg, f.phi_step_deg));
    let mine = echoes(ms)
        .into_iter()
        .filter(|e| (case.first_shot..case.first_shot + n * lines).contains(&e.shot_index))
        .collect::<Vec<_>>();
    for e in &mine {
        let k = e.shot_index - case.first_shot;
        let (j, i) = ((k / n) as f64, (k % n) as f64);
        let theta = f.theta_min_deg + i * f.theta_step_deg;
        let phi = f.phi_min_deg + j * f.phi_step_deg;
        let want = case.t_command_s
            + case.slew_s
            + j * case.line_s
            + (theta - 30.0) / FIELD_DEG * case.line_s;
        let got = shot_time_s(sc, e);
        assert!(
            (got - want).abs() < 1e-8,
            "shot {k}: fired at {got}, model {want}"
        );
        assert_eq!(e.line_angle_raw, raw(theta, LINE_CIRCLE_COUNT));
        assert_eq!(e.frame_angle_raw, raw(phi, FRAME_CIRCLE_COUNT));
    }
    mine.len()
}

#[test]
fn a_window_lasts_the_slew_plus_its_lines_whichever_limit_sets_the_line() {
    let mut sc = small();
    // A slower head than the datasheet's, so that the head sets the line of the last case.
    sc.scanner.head_rate_max_deg_s = 30.0;
    let head = 30.0;
    let (mut sim, mut out) = at_stop(&sc);
    assert_eq!(sim.head_angle_deg(), 90.0, "idle on the line-scan angle");
    // The windows look at the east facade, 11 m away (phi about 300 deg at this stop).
    // 1. The shots set the line: 10,000 positions over the field at 0.01 deg, 82 ms.
    let a = scan(
        &mut sim,
        &mut out,
        window([85.0, 87.0, 0.01], [300.0, 300.4, 0.01]),
        150.0 / head,
        line_s(0.01, 0.01, head),
    );
    assert_eq!(a.limit, LineLimit::Shots);
    assert!((a.line_s - 10_000.0 / RATE_HZ).abs() < 1e-12);
    // 2. 120 lines/s sets it: 1000 positions would take 8.2 ms.
    let b = scan(
        &mut sim,
        &mut out,
        window([85.0, 95.0, 0.1], [290.0, 300.0, 0.1]),
        10.4 / head,
        1.0 / 120.0,
    );
    assert_eq!(b.limit, LineLimit::LineRate);
    // 3. The head sets it: 0.4 deg at 30 deg/s is 13.3 ms a line.
    let c = scan(
        &mut sim,
        &mut out,
        window([85.0, 95.0, 0.2], [295.0, 315.0, 0.4]),
        5.0 / head,
        0.4 / head,
    );
    assert_eq!(c.limit, LineLimit::HeadRate);
    assert!((c.line_s - 0.4 / 30.0).abs() < 1e-15);
    let t = sim.time_s() + 1.0;
    run_to(&mut sim, &mut out, t);
    let ms = decode(&out);
    for case in [&a, &b, &c] {
        let f = &case.fov;
        let shots = grid(f.theta_min_deg, f.theta_max_deg, f.theta_step_deg)
            * grid(f.phi_min_deg, f.phi_max_deg, f.phi_step_deg);
        let n = check_shot_times(&sc, case, &ms);
        assert!(n as f64 > 0.9 * f64::from(shots), "{n} echoes of {shots}");
    }
    let frames = ms
        .iter()
        .filter(|m| matches!(m, Measurement::FrameStop))
        .count();
    assert_eq!(frames, 3);
}

#[test]
fn no_shots_during_the_slew_while_pps_and_housekeeping_go_on() {
    let sc = small();
    let (mut sim, mut out) = at_stop(&sc);
    let t0 = sim.time_s();
    // 90 -> 270 deg: half a revolution, 3 s at 60 deg/s.
    let timing = sim.start_frame_scan(window([85.0, 95.0, 0.1], [270.0, 271.0, 0.1]));
    assert!((timing.slew_s - 3.0).abs() < 1e-12);
    run_to(&mut sim, &mut out, t0 + 1.5);
    assert!((sim.head_angle_deg() - 180.0).abs() < 1e-9, "half way");
    assert_eq!(sim.frame_progress(), Some(0.0), "the slew counts as 0 %");
    assert_eq!(sim.stats().shots, 0);
    run_to(&mut sim, &mut out, t0 + 3.0 - 1e-6);
    assert_eq!(sim.stats().shots, 0, "a shot during the slew");
    let ms = decode(&out);
    let pps = ms
        .iter()
        .filter(|m| matches!(m, Measurement::Pps(_)))
        .count();
    let hk = ms
        .iter()
        .filter(|m| matches!(m, Measurement::HkGps(_)))
        .count();
    let incl = ms
        .iter()
        .filter(|m| matches!(m, Measurement::Inclination(_)))
        .count();
    assert!(
        pps >= 4 && hk >= 2 && incl >= 5,
        "pps {pps} hk {hk} incl {incl}"
    );
    run_to(&mut sim, &mut out, t0 + timing.duration_s() / 2.0 + 1.5);
    let p = sim.frame_progress().unwrap();
    assert!(p > 0.0 && p < 1.0, "progress {p}");
    run_to(&mut sim, &mut out, t0 + timing.duration_s() + 0.01);
    assert!(!sim.is_measuring());
    let ms = decode(&out);
    let times: Vec<f64> = echoes(&ms)
        .into_iter()
        .map(|e| shot_time_s(&sc, e))
        .collect();
    assert!(times.len() > 1000, "{} echoes from the facade", times.len());
    let first = times.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(first >= t0 + 3.0, "first shot at {first}");
}

#[test]
fn the_steps_the_scanner_cannot_do_are_refused_and_the_limits_are_scenario_keys() {
    let sc = small();
    let (sim, _) = at_stop(&sc);
    let at = |step: f64| window([60.0, 100.0, step], [0.0, 10.0, 0.1]);
    // 3 lines/s at 122 kHz over 100 deg: 0.00246 deg is the finest step.
    match sim.check_frame(&at(0.0024)) {
        Err(WindowError::LineTooSlow { line_s, min_hz, .. }) => {
            assert!((line_s - FIELD_DEG / 0.0024 / RATE_HZ).abs() < 1e-12);
            assert_eq!(min_hz, 3.0);
        }
        other => panic!("0.0024 deg accepted: {other:?}"),
    }
    let t = sim.check_frame(&at(0.0025)).unwrap();
    assert!((t.line_s - FIELD_DEG / 0.0025 / RATE_HZ).abs() < 1e-12);
    assert!(t.line_s < 1.0 / 3.0);
    assert!(matches!(
        sim.check_frame(&at(0.001)),
        Err(WindowError::StepTooFine { .. })
    ));
    assert!(matches!(
        sim.check_frame(&at(0.29)),
        Err(WindowError::StepTooCoarse { .. })
    ));
    assert!(matches!(
        sim.check_frame(&window([60.0, 100.0, 0.1], [0.0, 10.0, 0.51])),
        Err(WindowError::StepTooCoarse { .. })
    ));
    assert!(matches!(
        sim.check_frame(&window([25.0, 100.0, 0.1], [0.0, 10.0, 0.1])),
        Err(WindowError::ThetaRange { .. })
    ));
    // A slower mirror, a narrower line field, a head of 20 deg/s, from the scenario file.
    let path = format!("{}/../config/sim/small.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap().replace(
        "[scanner]\n",
        "[scanner]\nline_rate_min_hz = 2.0\nline_field_deg = [40.0, 120.0]\n\
         head_rate_max_deg_s = 20.0\n",
    );
    let other = Scenario::from_toml_str(&text).unwrap();
    let (sim2, _) = at_stop(&other);
    let t = sim2.check_frame(&at(0.0024)).unwrap();
    assert!((t.line_s - 80.0 / 0.0024 / RATE_HZ).abs() < 1e-12);
    assert!((t.slew_s - 90.0 / 20.0).abs() < 1e-12);
    assert!(matches!(
        sim2.check_frame(&window([30.0, 100.0, 0.1], [0.0, 10.0, 0.1])),
        Err(WindowError::ThetaRange { .. })
    ));
    let unknown = text.replace("[scanner]\n", "[scanner]\nline_rate_hz = 5.0\n");
    assert!(Scenario::from_toml_str(&unknown).is_err(), "unknown key");
}

#[test]
fn a_window_across_the_seam_wraps_its_frame_angle_and_hits_a_target_at_phi_zero() {
    let mut sc = small();
    sc.faults.occluded_targets.clear();
    let tr = Trajectory::from_scenario(&sc);
    let stop = &tr.segments[tr.calibration_stop().unwrap()];
    // A bright disc 5 m out along the scanner's x axis (theta 90, phi 0), facing it.
    let (o, r_s_from_l) = MountingTruth::from_scenario(&sc).scanner_pose(&tr.state_at(stop.t0_s));
    let d = r_s_from_l * Vector3::new(1.0, 0.0, 0.0);
    let c = o + 5.0 * d;
    sc.site.targets.push(TargetSpec {
        id: "SEAM".into(),
        radius_m: 0.05,
        center_m: [c.x, c.y, c.z],
        normal: [-d.x, -d.y, -d.z],
        reflectance_db: 8.0,
    });
    let (mut sim, mut out) = at_stop(&sc);
    let fov = window([85.0, 95.0, 0.05], [355.0, 365.0, 0.05]);
    sim.check_frame(&fov)
        .expect("phi_max up to phi_min + 360 is accepted");
    let case = scan(
        &mut sim,
        &mut out,
        fov,
        // 90 -> 355 deg the shorter way: 95 deg back through 0.
        95.0 / 60.0,
        line_s(0.05, 0.05, 60.0),
    );
    assert!(
        (sim.head_angle_deg() - 5.0).abs() < 1e-9,
        "rests at 365 = 5 deg"
    );
    let ms = decode(&out);
    assert!(check_shot_times(&sc, &case, &ms) > 0);
    let deg = |e: &Echo| e.frame_angle_raw as f64 / f64::from(FRAME_CIRCLE_COUNT) * 360.0;
    let all = echoes(&ms);
    assert!(all
        .iter()
        .all(|e| deg(e) >= 355.0 - 1e-6 || deg(e) <= 5.0 + 1e-6));
    assert!(all.iter().any(|e| deg(e) > 355.0) && all.iter().any(|e| deg(e) < 5.0));
    let bright: Vec<f64> = all
        .iter()
        .filter(|e| e.reflectance_db > 5.0 && (e.range_m - 5.0).abs() < 0.1)
        .map(|e| deg(e))
        .collect();
    assert!(
        bright.len() > 50,
        "{} echoes on the seam target",
        bright.len()
    );
    // The disc (0.05 m at 5 m) spans +-0.57 deg about phi 0, on both sides of the seam.
    assert!(
        bright.iter().all(|&p| !(0.6..=359.4).contains(&p)),
        "{bright:?}"
    );
    assert!(bright.iter().any(|&p| p < 0.3) && bright.iter().any(|&p| p > 359.7));
}

#[test]
fn the_next_window_slews_from_where_the_last_one_ended() {
    let sc = small();
    let (mut sim, mut out) = at_stop(&sc);
    let w = window([80.0, 85.0, 0.1], [200.0, 203.0, 0.1]);
    let line = 1.0 / 120.0;
    scan(&mut sim, &mut out, w.clone(), 110.0 / 60.0, line);
    // Idle for a while: the head does not move.
    let t = sim.time_s() + 2.0;
    run_to(&mut sim, &mut out, t);
    assert!((sim.head_angle_deg() - 203.0).abs() < 1e-9);
    // 203 -> 10 deg: the shorter way is forward through the seam, 167 deg.
    let v = window([80.0, 85.0, 0.1], [10.0, 12.0, 0.1]);
    scan(&mut sim, &mut out, v, 167.0 / 60.0, line);
    assert!((sim.head_angle_deg() - 12.0).abs() < 1e-9);
    // A stop mid-line leaves the head on that line.
    let u = window([80.0, 85.0, 0.1], [30.0, 40.0, 0.1]);
    let t0 = sim.time_s();
    sim.start_frame_scan(u);
    run_to(&mut sim, &mut out, t0 + 18.0 / 60.0 + 10.5 * line);
    sim.stop();
    assert!(
        (sim.head_angle_deg() - 31.0).abs() < 1e-9,
        "{}",
        sim.head_angle_deg()
    );
    let t = sim.time_s() + 1.0;
    run_to(&mut sim, &mut out, t);
    assert!((sim.head_angle_deg() - 31.0).abs() < 1e-9);
}

#[test]
fn line_scanning_returns_after_a_frame_with_its_slew_and_chunking_keeps_the_bytes() {
    let sc = small();
    let bytes = |chunk: f64| {
        let (mut sim, mut out) = at_stop(&sc);
        let t0 = sim.time_s();
        sim.start_line_scanning();
        let mut t = t0;
        let mut started = false;
        while t < t0 + 6.0 {
            t = (t + chunk).min(t0 + 6.0);
            if !started && t >= t0 + 0.5 {
                out.extend_from_slice(&sim.advance_to(t0 + 0.5));
                sim.start_frame_scan(window([80.0, 85.0, 0.1], [180.0, 185.0, 0.1]));
                started = true;
            }
            out.extend_from_slice(&sim.advance_to(t));
        }
        (out, sim.stats(), sim.head_angle_deg(), sim.is_measuring())
    };
    let (a, stats, head, measuring) = bytes(0.05);
    let (b, ..) = bytes(0.29);
    assert!(a == b, "the chunking of simulated time changed the bytes");
    assert_eq!(stats.frames, 1);
    assert!(measuring, "line scanning again");
    assert_eq!(head, 90.0, "back on the line-scan angle");
    // Lines of 1001 shots (30..130 at 0.1) at 120 lines/s while line scanning.
    let ms = decode(&a);
    let lines = ms
        .iter()
        .filter(|m| matches!(m, Measurement::LineStart(_)))
        .count();
    // 0.5 s of lines, the frame (1.5 + 51/120 s), the slew back (1.58 s), then lines to 6 s.
    let frame_end = 0.5 + 1.5 + 51.0 / 120.0;
    let back = frame_end + 95.0 / 60.0;
    let want = (0.5f64 * 120.0).ceil() + 51.0 + ((6.0f64 - back) * 120.0).ceil();
    assert!(
        (lines as f64 - want).abs() <= 1.0,
        "{lines} lines, want {want}"
    );
}

/// Runs `fov` from the head angle the stepper has, at the calibration stop of `sc`, until it
/// ends; returns (measured duration, predicted duration, shots), s.
fn measure(sc: &Scenario, fov: FieldOfView) -> (f64, f64, u64) {
    let (mut sim, _) = at_stop(sc);
    let t0 = sim.time_s();
    let predicted = sim.start_frame_scan(fov).duration_s();
    // Coarse steps, then 1 ms steps near the end.
    while sim.time_s() < t0 + predicted - 0.5 {
        let t = sim.time_s() + 0.25;
        sim.advance_to(t);
    }
    while sim.is_measuring() {
        let t = sim.time_s() + 1e-3;
        sim.advance_to(t);
    }
    (sim.time_s() - t0, predicted, sim.stats().shots)
}

/// The figure: a 0.4 x 0.4 deg window at 0.01 deg after a 90 deg slew takes
/// 1.5 s + 41 lines x 82.0 ms = 4.861 s (the line is the whole field's 10,000 positions).
#[test]
fn a_fine_window_after_a_quarter_turn_takes_4_9_s() {
    let sc = small();
    let (measured, predicted, shots) = measure(&sc, window([85.0, 85.4, 0.01], [0.0, 0.4, 0.01]));
    let want = 1.5 + 41.0 * (10_000.0 / RATE_HZ);
    assert!((predicted - want).abs() < 1e-9, "{predicted}");
    assert!(measured >= want && measured < want + 1e-3, "{measured}");
    assert_eq!(shots, 41 * 41);
    println!("0.4 x 0.4 deg at 0.01 deg after 90 deg: {measured:.3} s, {shots} shots");
}

/// The coarse panorama of the default scenario at 0.1 deg over the full field (3.6 M shots,
/// about 2 s to simulate): 1.5 s slew + 3601 lines of 1/120 s = 31.5 s.
#[test]
fn the_default_coarse_panorama_at_0_1_deg_takes_31_5_s() {
    let path = format!("{}/../config/sim/default.toml", env!("CARGO_MANIFEST_DIR"));
    let sc = Scenario::from_file(std::path::Path::new(&path)).unwrap();
    let started = std::time::Instant::now();
    let (measured, predicted, shots) = measure(&sc, window([30.0, 130.0, 0.1], [0.0, 360.0, 0.1]));
    let want = 1.5 + 3601.0 / 120.0;
    assert!((predicted - want).abs() < 1e-9, "{predicted}");
    assert!(measured >= want && measured < want + 1e-3, "{measured}");
    println!(
        "default coarse panorama 30..130 x 0..360 at 0.1 deg: {measured:.3} s, {shots} shots \
         ({:.1} s to simulate)",
        started.elapsed().as_secs_f64()
    );
}
