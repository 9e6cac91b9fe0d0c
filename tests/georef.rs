//! `onesite georef`: a capture of the small simulated site georeferenced with the simulator's
//! true mounting and read back with the `las` crate: the points on each target disc centre on
//! the target's true position (closure), the LAS 1.4 point format 6 header (WKT, GPS time
//! type, scale and offset, the intensity VLR), LAS and LAZ hold the same points, a projected
//! CRS agrees with PROJ (the issue 17 fixture), the pose interpolation agrees with
//! conventions.md's formula, a session folder, and wrong inputs named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use onesite::calib::file::{CalibrationFile, ExportsSection, MountingSection};
use onesite::calib::session_replay::StopReplay;
use onesite::calib::stop::{r_n_from_v, NavRecord};
use onesite::georef::cloud::{intensity_of, INTENSITY_DESCRIPTION, VLR_USER_ID};
use onesite::georef::{Mounting, OutputCrs, Trajectory};
use onesite_core::geodesy::{geodetic_to_ecef, r_e_from_n, Ecef, Geodetic};
use onesite_core::GpsTime;
use std::sync::OnceLock;

use onesite_sim::capture::capture;
use onesite_sim::scenario::ShotEncoding;
use onesite_sim::truth::Truth;
use onesite_sim::Scenario;
use serde::Deserialize;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The small site with a POS that reports the truth (no stop bias, no record noise), so that
/// the closure measures the georeferencing alone, and a frame scan at 0.05 deg (four times the
/// shipped one's points: 12-50 per disc, so that the centroid of a disc's points is within a
/// few millimetres of its centre; packed shots keep the file small).
fn exact_pos_scenario() -> Scenario {
    let mut sc = Scenario::from_file(&repo("config/sim/small.toml")).unwrap();
    sc.pos.stop_position_sigma_m = [0.0; 3];
    sc.pos.stop_attitude_sigma_deg = [0.0; 3];
    sc.pos.record_position_noise_m = 0.0;
    sc.pos.record_attitude_noise_deg = 0.0;
    sc.scanner.frame_scan.theta_step_deg = 0.05;
    sc.scanner.frame_scan.phi_step_deg = 0.05;
    sc.scanner.shot_encoding = ShotEncoding::Packed;
    for seg in &mut sc.vehicle.segments {
        if seg.calibration {
            // The 0.05 deg panorama takes 124 s at a VZ-400's timing.
            seg.duration_s = 140.0;
        }
    }
    sc
}

/// One capture for every test of this file (made once per run, in the target's temporary
/// folder: a static is never dropped, so the folder is emptied at the start of the next run
/// instead), with its calibration file.
struct Shared {
    dir: PathBuf,
    truth: Truth,
    cal: PathBuf,
}

fn shared() -> &'static Shared {
    static SHARED: OnceLock<Shared> = OnceLock::new();
    SHARED.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("georef-tests");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (truth, cal) = capture_with_truth_calibration(&dir);
        Shared { dir, truth, cal }
    })
}

fn onesite(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_onesite"));
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn ok(what: &str, out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{what}: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// A capture in `dir` and a calibration file with the simulator's true mounting.
fn capture_with_truth_calibration(dir: &Path) -> (Truth, PathBuf) {
    let started = std::time::Instant::now();
    let cap = capture(&exact_pos_scenario(), 1).unwrap();
    cap.write_to(dir).unwrap();
    println!("capture: {:.1} s", started.elapsed().as_secs_f64());
    let cal = dir.join("calibration.toml");
    ok(
        "calibrate",
        &onesite(&[
            &"calibrate",
            &"--scene",
            &dir.join("scan.rxp"),
            &"--pos",
            &dir.join("pos.bin"),
            &"--targets",
            &dir.join("targets_ecef.csv"),
            &"-o",
            &cal,
            &"--created",
            &"2026-12-17T00:00:00Z",
        ]),
    );
    let mut file = CalibrationFile::read(&cal).unwrap();
    let m = &cap.truth.mounting;
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| m.r_v_from_l[i][j]));
    let t = Vector3::from(m.lever_arm_m);
    file.mounting = MountingSection::new(&r, &t);
    file.exports = ExportsSection::new(&r, &t);
    let truth_cal = dir.join("truth-calibration.toml");
    std::fs::write(&truth_cal, file.to_toml_string().unwrap()).unwrap();
    (cap.truth, truth_cal)
}

fn georef(dir: &Path, cal: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
        vec![&"georef", &"--calibration", &cal, &"-o", &out];
    let scan = dir.join("scan.rxp");
    let pos = dir.join("pos.bin");
    if !extra.contains(&"--session") {
        args.extend([
            &"--scene" as &dyn AsRef<std::ffi::OsStr>,
            &scan,
            &"--pos",
            &pos,
        ]);
    }
    for e in extra {
        args.push(e);
    }
    ok("georef", &onesite(&args))
}

fn read_all(path: &Path) -> (las::Header, Vec<las::Point>) {
    let mut reader = las::Reader::from_path(path).unwrap();
    let header = reader.header().clone();
    let points: Vec<las::Point> = reader
        .read_all()
        .unwrap()
        .points()
        .map(Result::unwrap)
        .collect();
    (header, points)
}

#[test]
fn target_discs_close_on_the_true_centres_and_the_header_says_what_the_points_are() {
    let s = shared();
    let (d, cal, truth) = (s.dir.as_path(), &s.cal, &s.truth);
    let las_path = d.join("closure.las");
    let stdout = georef(d, cal, &las_path, &[]);
    assert!(
        stdout.contains("written:") && stdout.contains("EPSG:4978"),
        "{stdout}"
    );
    let (header, points) = read_all(&las_path);
    std::fs::remove_file(&las_path).unwrap();

    // Header.
    assert_eq!(header.version(), las::Version::new(1, 4));
    assert_eq!(header.point_format().to_u8().unwrap(), 6);
    assert!(!header.point_format().is_compressed);
    assert_eq!(header.gps_time_type(), las::GpsTimeType::Standard);
    let wkt = std::str::from_utf8(header.get_wkt_crs_bytes().unwrap()).unwrap();
    assert!(
        wkt.starts_with("GEOCCS[\"WGS 84\"") && wkt.contains("AUTHORITY[\"EPSG\",\"4978\"]"),
        "{wkt}"
    );
    assert!(header.has_wkt_crs());
    for t in [
        header.transforms().x,
        header.transforms().y,
        header.transforms().z,
    ] {
        assert!(t.scale <= 0.001, "scale {}", t.scale);
        assert_eq!(t.offset % 1000.0, 0.0);
    }
    let vlr = header
        .vlrs()
        .iter()
        .find(|v| v.user_id == VLR_USER_ID)
        .expect("the intensity VLR");
    assert_eq!(vlr.description, INTENSITY_DESCRIPTION);
    assert!(String::from_utf8_lossy(&vlr.data).contains("reflectance_dB + 50"));
    assert_eq!(header.number_of_points(), points.len() as u64);
    assert!(header.generating_software().starts_with("onesite"));

    // Points: every echo of the capture with a GPS time.
    let echoes = truth.capture.as_ref().unwrap().echoes;
    assert!(points.len() as u64 <= echoes && points.len() as u64 > echoes * 9 / 10);
    let (start, end) = {
        let c = truth.capture.as_ref().unwrap();
        (
            GpsTime::from_week_sow(c.gps_week, c.start_sow_s),
            GpsTime::from_week_sow(c.gps_week, c.end_sow_s),
        )
    };
    let adj = |t: GpsTime| (t.ns() - 1_000_000_000_000_000_000) as f64 * 1e-9;
    for p in &points {
        let t = p.gps_time.unwrap();
        assert!(t >= adj(start) && t <= adj(end), "gps time {t}");
        assert!(p.return_number >= 1 && p.return_number <= p.number_of_returns);
    }
    // Intensity: the sim's surfaces are -15..-9 dB, targets 8 dB.
    let wall = intensity_of(-15.0);
    assert!(points.iter().all(|p| p.intensity >= intensity_of(-40.0)));
    assert!(points.iter().any(|p| p.intensity <= wall + 1000));

    // Closure: the points on each disc (reflectance above 0 dB within 2 radii of the true
    // centre) centre on it.
    let min_intensity = intensity_of(0.0);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for t in truth.targets.iter().filter(|t| !t.occluded) {
        let c = Vector3::from(t.ecef_m);
        let on: Vec<Vector3<f64>> = points
            .iter()
            .filter(|p| p.intensity >= min_intensity)
            .map(|p| Vector3::new(p.x, p.y, p.z))
            .filter(|x| (x - c).norm() < 2.0 * t.radius_m)
            .collect();
        assert!(on.len() >= 5, "{}: {} points", t.id, on.len());
        let centroid = on.iter().sum::<Vector3<f64>>() / on.len() as f64;
        let err = (centroid - c).norm();
        println!(
            "{}: {} points, centroid - true centre {:.2} mm",
            t.id,
            on.len(),
            err * 1e3
        );
        worst = worst.max(err);
        checked += 1;
    }
    println!("worst of {checked} targets: {:.2} mm", worst * 1e3);
    assert!(checked >= 6);
    assert!(worst < 0.005, "worst target {:.2} mm", worst * 1e3);
}

#[test]
fn laz_holds_the_same_points_as_las_and_a_session_folder_reads_its_stops() {
    let s = shared();
    let (d, cal) = (s.dir.as_path(), &s.cal);
    let (las_path, laz_path) = (d.join("roundtrip.las"), d.join("roundtrip.LAZ"));
    georef(d, cal, &las_path, &[]);
    let stdout = georef(d, cal, &laz_path, &[]);
    assert!(stdout.contains("LAZ"), "{stdout}");
    let (h_las, p_las) = read_all(&las_path);
    let (h_laz, p_laz) = read_all(&laz_path);
    assert!(h_laz.point_format().is_compressed);
    assert_eq!(h_laz.point_format().to_u8().unwrap(), 6);
    assert_eq!(h_las.get_wkt_crs_bytes(), h_laz.get_wkt_crs_bytes());
    assert_eq!(p_las, p_laz);
    let (n_las, n_laz) = (
        std::fs::metadata(&las_path).unwrap().len(),
        std::fs::metadata(&laz_path).unwrap().len(),
    );
    println!("{} points: LAS {n_las} B, LAZ {n_laz} B", p_las.len());
    assert!(n_laz < n_las / 2);
    assert!(!d.join("roundtrip.LAZ.partial").exists());

    // A session folder: the capture as the daemon's recording of stop 3.
    let session = d.join("session");
    std::fs::create_dir_all(&session).unwrap();
    std::fs::copy(d.join("scan.rxp"), session.join("scan-003.rxp")).unwrap();
    std::fs::copy(d.join("pos.bin"), session.join("pos.bin")).unwrap();
    let pos_len = std::fs::metadata(session.join("pos.bin")).unwrap().len();
    let record = StopReplay {
        stop: 3,
        scans: vec!["scan-003.rxp".into()],
        site: "site.toml".into(),
        pos: "pos.bin".into(),
        pos_bytes: [0, pos_len],
        pos_week: Some(2400),
        scanner_week: 2400,
        replay_complete: true,
        window_ns: [0, 0],
        untimed_echoes: 0,
        buffer: Default::default(),
        calibration: Default::default(),
        windows: Vec::new(),
        stop_scan_s: None,
        earlier: Vec::new(),
        missed: Vec::new(),
    };
    std::fs::write(
        session.join(StopReplay::file_name(3)),
        record.to_toml().unwrap(),
    )
    .unwrap();
    let out = d.join("session.las");
    georef(d, cal, &out, &["--session", session.to_str().unwrap()]);
    let (_, p_session) = read_all(&out);
    std::fs::remove_file(&out).unwrap();
    // The frame scan's echoes only, with the stop number as point source id.
    assert!(!p_session.is_empty() && p_session.len() <= p_las.len());
    assert!(p_session.iter().all(|p| p.point_source_id == 3));
    assert!(p_las.iter().all(|p| p.point_source_id == 0));
    // Same echoes, same coordinates: every session point is a point of the --scene cloud.
    let offset = p_las.len() - p_session.len();
    let shifted = p_las
        .iter()
        .position(|p| p.gps_time == p_session[0].gps_time)
        .unwrap();
    assert!(shifted <= offset);
    for (a, b) in p_las[shifted..].iter().zip(&p_session) {
        assert_eq!((a.x, a.y, a.z, a.gps_time), (b.x, b.y, b.z, b.gps_time));
    }

    // A threshold keeps fewer points.
    let thr = d.join("thr.las");
    georef(d, cal, &thr, &["--threshold-db", "0"]);
    let (_, p_thr) = read_all(&thr);
    for f in [&thr, &las_path, &laz_path] {
        std::fs::remove_file(f).unwrap();
    }
    assert!(!p_thr.is_empty() && p_thr.len() < p_las.len() / 10);
    assert!(p_thr.iter().all(|p| p.intensity >= intensity_of(0.0)));
}

#[derive(Deserialize)]
struct FixturePoint {
    e_m: f64,
    n_m: f64,
    h_datum_m: f64,
    lat_deg: f64,
    lon_deg: f64,
    h_m: f64,
}

#[derive(Deserialize)]
struct FixtureCase {
    crs: String,
    helmert: Option<serde_json::Value>,
    points: Vec<FixturePoint>,
}

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<FixtureCase>,
}

#[test]
fn a_projected_cloud_agrees_with_proj_and_with_the_ecef_cloud() {
    // PROJ's values (issue 17's fixture, pyproj 3.7.2 / PROJ 9.5.1) through the output CRS.
    let f: Fixture = serde_json::from_str(
        &std::fs::read_to_string(repo("core/tests/fixtures/grid.json")).unwrap(),
    )
    .unwrap();
    let mut n = 0;
    let mut worst: f64 = 0.0;
    for case in f.cases.iter().filter(|c| c.helmert.is_none()) {
        let Ok(crs) = OutputCrs::parse(&case.crs) else {
            continue; // PROJ.4 strings: not an EPSG code.
        };
        assert!(
            crs.wkt().contains(&format!("\"{}\"]]", crs.code())),
            "{}",
            crs.wkt()
        );
        for p in &case.points {
            let x = geodetic_to_ecef(&Geodetic::from_deg(p.lat_deg, p.lon_deg, p.h_m)).0;
            let Ok(g) = crs.of_ecef(&x) else { continue };
            let d = (g[0] - p.e_m)
                .abs()
                .max((g[1] - p.n_m).abs())
                .max((g[2] - p.h_datum_m).abs());
            worst = worst.max(d);
            n += 1;
        }
    }
    println!(
        "{n} fixture points, worst difference from PROJ {:.3} mm",
        worst * 1e3
    );
    assert!(n >= 20 && worst < 1e-3);

    // The same capture in UTM 33N: each point is the ECEF cloud's point projected.
    let s = shared();
    let (d, cal) = (s.dir.as_path(), &s.cal);
    let (ecef, utm) = (d.join("ecef.las"), d.join("utm.laz"));
    georef(d, cal, &ecef, &[]);
    let stdout = georef(d, cal, &utm, &["--crs", "EPSG:32633"]);
    assert!(stdout.contains("EPSG:32633"), "{stdout}");
    let (_, p_ecef) = read_all(&ecef);
    let (h_utm, p_utm) = read_all(&utm);
    std::fs::remove_file(&ecef).unwrap();
    std::fs::remove_file(&utm).unwrap();
    let wkt = std::str::from_utf8(h_utm.get_wkt_crs_bytes().unwrap()).unwrap();
    assert!(wkt.starts_with("PROJCS[\"WGS 84 / UTM zone 33N\""), "{wkt}");
    assert_eq!(p_ecef.len(), p_utm.len());
    let crs = OutputCrs::parse("EPSG:32633").unwrap();
    for (a, b) in p_ecef.iter().zip(&p_utm).step_by(97) {
        let g = crs.of_ecef(&Ecef::new(a.x, a.y, a.z).0).unwrap();
        // Both quantised to 1 mm.
        for (u, v) in g.iter().zip([b.x, b.y, b.z]) {
            assert!((u - v).abs() < 1.5e-3, "{u} {v}");
        }
        // Vienna, 1.36 deg east of zone 33's meridian: easting near 600 km, northing 5340 km.
        assert!((b.x - 600_000.0).abs() < 20_000.0 && (b.y - 5_340_000.0).abs() < 20_000.0);
    }
}

/// conventions.md's formula evaluated as written: position and latitude, longitude, height
/// interpolated linearly, `r_n_from_v` slerped, `r_e_from_n` at the interpolated point.
fn reference_x_e(
    a: &NavRecord,
    b: &NavRecord,
    t: GpsTime,
    m: &Mounting,
    x_l: &Vector3<f64>,
) -> Vector3<f64> {
    let s = (t.ns() - a.time.ns()) as f64 / (b.time.ns() - a.time.ns()) as f64;
    let lerp = |u: f64, v: f64| u + (v - u) * s;
    let (lat, lon, h) = (
        lerp(a.lat_rad, b.lat_rad),
        lerp(a.lon_rad, b.lon_rad),
        lerp(a.alt_m, b.alt_m),
    );
    let qa =
        UnitQuaternion::from_rotation_matrix(&r_n_from_v(a.roll_rad, a.pitch_rad, a.heading_rad));
    let qb =
        UnitQuaternion::from_rotation_matrix(&r_n_from_v(b.roll_rad, b.pitch_rad, b.heading_rad));
    let q = qa.slerp(&qb, s);
    let p_e = geodetic_to_ecef(&Geodetic::new(lat, lon, h)).0;
    p_e + r_e_from_n(lat, lon)
        * (q.to_rotation_matrix().matrix() * (m.r_v_from_l * x_l + m.lever_arm_m))
}

#[test]
fn interpolated_poses_follow_the_formula_on_a_turning_vehicle() {
    // 15 m/s, turning at 30 deg/s through north, rolling and pitching, 200 Hz records.
    let mut nav = Vec::new();
    let (lat0, lon0) = (48.2f64.to_radians(), 16.36f64.to_radians());
    for k in 0..400 {
        let t = k as f64 * 0.005;
        let heading = (-30.0 + 30.0 * t).to_radians();
        nav.push(NavRecord {
            time: GpsTime::from_week_sow(2400, 1000.0 + t),
            lat_rad: lat0 + 15.0 * t * heading.cos() / 6.37e6,
            lon_rad: lon0 + 15.0 * t * heading.sin() / (6.37e6 * lat0.cos()),
            alt_m: 200.0 + 0.5 * t,
            roll_rad: (3.0 * t).sin() * 0.05,
            pitch_rad: (2.0 * t).cos() * 0.03,
            heading_rad: heading.rem_euclid(std::f64::consts::TAU),
            speed_m_s: 15.0,
            alignment: 0,
        });
    }
    let mut tr = Trajectory::from_nav(&nav, 0.1).unwrap();
    let m = Mounting {
        r_v_from_l: *Rotation3::from_euler_angles(179f64.to_radians(), -0.1, -1.05).matrix(),
        lever_arm_m: Vector3::new(-1.38, 0.32, -0.97),
    };
    let x_l = Vector3::new(60.0, -70.0, 12.0);
    let mut worst: f64 = 0.0;
    // Forwards (the cursor) and a few jumps back (the search).
    let times: Vec<i64> = (0..5000)
        .map(|i| i * 397_731)
        .chain([1_500_000_000, 3_000_000, 1_000_000_000])
        .collect();
    for dt in times {
        let t = GpsTime::from_ns(nav[0].time.ns() + dt);
        let i = nav.partition_point(|r| r.time <= t) - 1;
        if i + 1 >= nav.len() {
            continue;
        }
        let want = reference_x_e(&nav[i], &nav[i + 1], t, &m, &x_l);
        let got = m.to_ecef(&tr.pose_at(t).unwrap(), &x_l);
        worst = worst.max((got - want).norm());
    }
    println!(
        "worst difference from the formula at 93 m range: {:.3e} m",
        worst
    );
    assert!(worst < 1e-6, "{worst}");
    // Per-angle interpolation would be far off where heading wraps through north: the slerp
    // is not that (the record pair around heading 0).
    let k = nav.iter().position(|r| r.heading_rad < 0.1).unwrap();
    let t = GpsTime::from_ns((nav[k - 1].time.ns() + nav[k].time.ns()) / 2);
    let p = tr.pose_at(t).unwrap();
    assert!(p.r_e_from_v.iter().all(|v| v.is_finite()));
}

#[test]
fn wrong_inputs_are_named() {
    let s = shared();
    let d = s.dir.as_path();
    let (scan, pos, targets) = (
        d.join("scan.rxp"),
        d.join("pos.bin"),
        d.join("targets_ecef.csv"),
    );
    let cal = d.join("station.toml"); // a TOML file that is not a calibration file
    let out = d.join("wrong.laz");
    let xyz = d.join("wrong.xyz");
    let cases: Vec<(Vec<&dyn AsRef<std::ffi::OsStr>>, &str)> = vec![
        (
            vec![
                &"georef",
                &"--scene",
                &pos,
                &"--pos",
                &scan,
                &"--calibration",
                &cal,
                &"-o",
                &out,
            ],
            "--scene and --pos are swapped",
        ),
        (
            vec![
                &"georef",
                &"--scene",
                &scan,
                &"--pos",
                &pos,
                &"--calibration",
                &targets,
                &"-o",
                &out,
            ],
            "is a CSV file, not a calibration file (TOML)",
        ),
        (
            vec![
                &"georef",
                &"--scene",
                &scan,
                &"--pos",
                &pos,
                &"--calibration",
                &cal,
                &"-o",
                &xyz,
            ],
            "give an output file ending in .laz or .las",
        ),
        (
            vec![
                &"georef",
                &"--scene",
                &scan,
                &"--pos",
                &pos,
                &"--calibration",
                &cal,
                &"-o",
                &out,
                &"--crs",
                &"EPSG:4326",
            ],
            "not a projected",
        ),
        (
            vec![
                &"georef",
                &"--session",
                &d,
                &"--calibration",
                &cal,
                &"-o",
                &out,
            ],
            "holds no stop-NNN.toml",
        ),
    ];
    for (args, expected) in &cases {
        let run = onesite(args);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{expected}: exit 0");
        assert!(err.contains(expected), "expected `{expected}` in: {err}");
        assert!(!err.contains("Some(") && !err.contains("None"), "{err}");
    }
    assert!(!out.exists());
}

/// laspy (with lazrs for LAZ) reading both clouds and measuring the target discs on its own.
const LASPY_SCRIPT: &str = r#"
import json, sys
import laspy
import numpy as np
req = json.loads(sys.argv[1])
out = {}
for path in req["files"]:
    las = laspy.read(path)
    x, y, z = np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)
    t = np.asarray(las.gps_time)
    i = np.asarray(las.intensity)
    discs = {}
    for tg in req["targets"]:
        c = np.array(tg["ecef_m"])
        d = np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2)
        on = (d < 2.0 * tg["radius_m"]) & (i >= req["min_intensity"])
        discs[tg["id"]] = [int(on.sum()), float(x[on].mean()), float(y[on].mean()), float(z[on].mean())] if on.any() else [0, 0.0, 0.0, 0.0]
    out[path] = {
        "version": str(las.header.version),
        "point_format": int(las.header.point_format.id),
        "count": int(las.header.point_count),
        "mean": [float(x.mean()), float(y.mean()), float(z.mean()), float(t.mean())],
        "first": [float(x[0]), float(y[0]), float(z[0]), float(t[0])],
        "last": [float(x[-1]), float(y[-1]), float(z[-1]), float(t[-1])],
        "intensity_sum": int(i.astype(np.int64).sum()),
        "wkt": [getattr(v, "string", "") for v in las.header.vlrs if v.record_id == 2112],
        "discs": discs,
    }
print(json.dumps(out))
"#;

/// Why laspy cannot be run here, if it cannot.
fn laspy_missing() -> Option<String> {
    match Command::new("python3")
        .args(["-c", "import laspy, lazrs, numpy"])
        .output()
    {
        Ok(o) if o.status.success() => None,
        Ok(o) => Some(String::from_utf8_lossy(&o.stderr).trim().to_owned()),
        Err(e) => Some(format!("no python3: {e}")),
    }
}

#[test]
fn laspy_reads_the_las_and_laz_clouds_and_their_discs_close_on_the_truth() {
    if let Some(why) = laspy_missing() {
        println!("skipped: laspy with lazrs cannot be imported ({why}); `.ci/run` installs them");
        return;
    }
    let s = shared();
    let (d, cal, truth) = (s.dir.as_path(), &s.cal, &s.truth);
    let (las_path, laz_path) = (d.join("laspy.las"), d.join("laspy.laz"));
    georef(d, cal, &las_path, &[]);
    georef(d, cal, &laz_path, &[]);
    let (_, ours) = read_all(&las_path);
    let targets: Vec<serde_json::Value> = truth
        .targets
        .iter()
        .filter(|t| !t.occluded)
        .map(|t| serde_json::json!({"id": t.id, "ecef_m": t.ecef_m, "radius_m": t.radius_m}))
        .collect();
    let request = serde_json::json!({
        "files": [las_path, laz_path],
        "targets": targets,
        "min_intensity": intensity_of(0.0),
    });
    let run = Command::new("python3")
        .args(["-c", LASPY_SCRIPT, &request.to_string()])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let seen: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let n = ours.len() as f64;
    let mean = [
        ours.iter().map(|p| p.x).sum::<f64>() / n,
        ours.iter().map(|p| p.y).sum::<f64>() / n,
        ours.iter().map(|p| p.z).sum::<f64>() / n,
        ours.iter().map(|p| p.gps_time.unwrap()).sum::<f64>() / n,
    ];
    let intensity: i64 = ours.iter().map(|p| i64::from(p.intensity)).sum();
    for path in [&las_path, &laz_path] {
        let f = &seen[path.to_str().unwrap()];
        assert_eq!(f["version"], "1.4", "{f}");
        assert_eq!(f["point_format"], 6, "{f}");
        let wkt = f["wkt"][0].as_str().unwrap_or_default();
        assert!(wkt.contains("AUTHORITY[\"EPSG\",\"4978\"]"), "{wkt}");
        assert_eq!(f["count"].as_u64().unwrap(), ours.len() as u64);
        assert_eq!(f["intensity_sum"].as_i64().unwrap(), intensity);
        // the same values: the means to the summation's rounding, the ends exactly
        for (k, m) in mean.iter().enumerate() {
            let theirs = f["mean"][k].as_f64().unwrap();
            assert!(
                (theirs - m).abs() <= 1e-12 * m.abs(),
                "mean {k}: laspy {theirs}, las {m}"
            );
        }
        for (key, p) in [("first", &ours[0]), ("last", &ours[ours.len() - 1])] {
            let want = [p.x, p.y, p.z, p.gps_time.unwrap()];
            for (k, w) in want.iter().enumerate() {
                assert_eq!(f[key][k].as_f64().unwrap(), *w, "{key} {k}");
            }
        }
        let mut worst: f64 = 0.0;
        for t in truth.targets.iter().filter(|t| !t.occluded) {
            let disc = &f["discs"][t.id.as_str()];
            assert!(disc[0].as_u64().unwrap() >= 5, "{}: {disc}", t.id);
            let c = Vector3::new(
                disc[1].as_f64().unwrap(),
                disc[2].as_f64().unwrap(),
                disc[3].as_f64().unwrap(),
            );
            worst = worst.max((c - Vector3::from(t.ecef_m)).norm());
        }
        println!(
            "laspy, {}: {} points, worst disc centroid {:.2} mm from the true centre",
            path.display(),
            ours.len(),
            worst * 1e3
        );
        assert!(worst < 0.005, "worst disc {:.2} mm", worst * 1e3);
    }
    std::fs::remove_file(&las_path).unwrap();
    std::fs::remove_file(&laz_path).unwrap();
}
