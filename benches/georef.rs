//! `onesite georef`'s throughput, per core, in points written:
//!
//! - `georef+las` / `georef+laz`: pose interpolation (slerp), mounting, ECEF, the record
//!   encoding and the `las` crate's writer (LAS into memory; LAZ compressed), on synthetic
//!   echoes (no decoding): what georeferencing itself costs;
//! - `las-floor` / `laz-floor`: the writer alone (the same records, no georeferencing);
//! - `georef+utm`: the same as `georef+las` with the projection to UTM 33N per point (proj4rs);
//! - `stream-packed` / `stream-plain`: the whole path of the command on a simulator panorama
//!   (`config/sim/small.toml`, 0.1 deg), read, decode, time tag, georeference, LAS into memory.
//!
//! Run: `cargo bench -p onesite --bench georef`
#![expect(
    missing_docs,
    reason = "criterion_group! generates an undocumented function"
)]

use std::io::Cursor;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Matrix3, Rotation3, Vector3};
use onesite::calib::scene_rxp::FrameGate;
use onesite::calib::stop::NavRecord;
use onesite::georef::stream::{georef_stream, GeorefSink, GeorefStats};
use onesite::georef::{CloudHeader, CloudPoint, CloudWriter, Mounting, OutputCrs, Trajectory};
use onesite::scan::ScanConfig;
use onesite::timetag::TimeLabel;
use onesite_core::GpsTime;
use onesite_sim::capture::capture;
use onesite_sim::scenario::ShotEncoding;
use onesite_sim::Scenario;

const POINTS: usize = 1_000_000;

fn nav() -> Vec<NavRecord> {
    // 60 s at 200 Hz, 10 m/s north-east, slowly turning.
    (0..12_000)
        .map(|k| {
            let t = k as f64 * 0.005;
            NavRecord {
                time: GpsTime::from_week_sow(2400, 302_400.0 + t),
                lat_rad: 48.21f64.to_radians() + 7.0 * t / 6.37e6,
                lon_rad: 16.36f64.to_radians() + 7.0 * t / 4.24e6,
                alt_m: 210.0,
                roll_rad: 0.007 * (t * 0.3).sin(),
                pitch_rad: -0.012,
                heading_rad: (45.0 + 0.5 * t).to_radians(),
                speed_m_s: 10.0,
                alignment: 0,
            }
        })
        .collect()
}

fn mounting() -> Mounting {
    Mounting {
        r_v_from_l: *Rotation3::from_euler_angles(
            178.94f64.to_radians(),
            -0.096f64.to_radians(),
            -60.15f64.to_radians(),
        )
        .matrix(),
        lever_arm_m: Vector3::new(-1.3787, 0.3238, -0.9745),
    }
}

/// Synthetic echoes at 122 kHz in the scanner frame.
fn echoes() -> Vec<(GpsTime, Vector3<f64>)> {
    let t0 = GpsTime::from_week_sow(2400, 302_401.0).ns();
    (0..POINTS)
        .map(|i| {
            let a = i as f64 * 1e-3;
            let r = 5.0 + (i % 997) as f64 * 0.05;
            (
                GpsTime::from_ns(t0 + (i as i64) * 8_197),
                Vector3::new(r * a.cos(), r * a.sin(), 0.3 * r),
            )
        })
        .collect()
}

fn header(crs: OutputCrs, tr: &Trajectory) -> CloudHeader {
    let first = crs.of_ecef(&tr.first_position_e_m()).unwrap();
    CloudHeader {
        crs,
        offset_m: first.map(|v| (v / 1000.0).round() * 1000.0),
        created: None,
        system_identifier: "bench".into(),
    }
}

fn georef_points(
    echoes: &[(GpsTime, Vector3<f64>)],
    crs: &OutputCrs,
    compressed: bool,
    n: usize,
) -> usize {
    let mut tr = Trajectory::from_nav(&nav(), 0.1).unwrap();
    let m = mounting();
    let h = header(crs.clone(), &tr);
    let mut w = CloudWriter::new(Cursor::new(Vec::new()), &h, compressed).unwrap();
    for (t, x_l) in &echoes[..n] {
        let pose = tr.pose_at(*t).unwrap();
        let x_e = m.to_ecef(&pose, x_l);
        let xyz_m = crs.of_ecef(&x_e).unwrap();
        w.push(&CloudPoint {
            xyz_m,
            gps_ns: t.ns(),
            reflectance_db: -12.0,
            return_number: 1,
            num_returns: 1,
            source_id: 0,
        })
        .unwrap();
    }
    w.finish().unwrap().into_inner().len()
}

fn floor(points: &[CloudPoint], h: &CloudHeader, compressed: bool) -> usize {
    let mut w = CloudWriter::new(Cursor::new(Vec::new()), h, compressed).unwrap();
    for p in points {
        w.push(p).unwrap();
    }
    w.finish().unwrap().into_inner().len()
}

fn stream(encoding: ShotEncoding) -> (Vec<u8>, Vec<NavRecord>, Mounting) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sim/small.toml");
    let mut sc = Scenario::from_file(&path).unwrap();
    sc.scanner.shot_encoding = encoding;
    let cap = capture(&sc, 1).unwrap();
    let (pos, _) = onesite::calib::pos_input::pos_records_from_bytes(&cap.pos_bin, None).unwrap();
    let m = &cap.truth.mounting;
    let mounting = Mounting {
        r_v_from_l: Matrix3::from_fn(|i, j| m.r_v_from_l[i][j]),
        lever_arm_m: Vector3::from(m.lever_arm_m),
    };
    (cap.scan_rxp, pos.nav, mounting)
}

fn stream_run(bytes: &[u8], nav: &[NavRecord], mounting: Mounting) -> GeorefStats {
    let mut tr = Trajectory::from_nav(nav, 0.1).unwrap();
    let crs = OutputCrs::Ecef;
    let h = header(crs.clone(), &tr);
    let mut cloud = CloudWriter::new(Cursor::new(Vec::new()), &h, false).unwrap();
    let mut sink = GeorefSink {
        mounting,
        trajectory: &mut tr,
        crs: &crs,
        cloud: &mut cloud,
        min_reflectance_db: None,
        source_id: 0,
        gate: FrameGate::every_echo(),
        stats: GeorefStats::default(),
        failed: None,
    };
    let config = ScanConfig {
        label: TimeLabel::GpsWeek { week: 2400 },
        ..ScanConfig::default()
    };
    let stats = georef_stream(bytes, config, &mut sink, |_| {}).unwrap();
    cloud.finish().unwrap();
    stats
}

fn bench(c: &mut Criterion) {
    let echoes = echoes();
    let mut g = c.benchmark_group("georef");
    g.sample_size(10);
    g.throughput(Throughput::Elements(POINTS as u64));
    g.bench_function("georef+las", |b| {
        b.iter(|| georef_points(&echoes, &OutputCrs::Ecef, false, POINTS))
    });
    g.bench_function("georef+laz", |b| {
        b.iter(|| georef_points(&echoes, &OutputCrs::Ecef, true, POINTS))
    });
    let tr = Trajectory::from_nav(&nav(), 0.1).unwrap();
    let h = header(OutputCrs::Ecef, &tr);
    let points: Vec<CloudPoint> = echoes
        .iter()
        .map(|(t, x)| CloudPoint {
            xyz_m: [
                h.offset_m[0] + x.x,
                h.offset_m[1] + x.y,
                h.offset_m[2] + x.z,
            ],
            gps_ns: t.ns(),
            reflectance_db: -12.0,
            return_number: 1,
            num_returns: 1,
            source_id: 0,
        })
        .collect();
    g.bench_function("las-floor", |b| b.iter(|| floor(&points, &h, false)));
    g.bench_function("laz-floor", |b| b.iter(|| floor(&points, &h, true)));
    let utm_n = POINTS / 10;
    g.throughput(Throughput::Elements(utm_n as u64));
    let utm = OutputCrs::parse("EPSG:32633").unwrap();
    g.bench_function("georef+utm", |b| {
        b.iter(|| georef_points(&echoes, &utm, false, utm_n))
    });
    for encoding in [ShotEncoding::Packed, ShotEncoding::Plain] {
        let (bytes, nav, mounting) = stream(encoding);
        let n = stream_run(&bytes, &nav, mounting).written;
        g.throughput(Throughput::Elements(n));
        let name = match encoding {
            ShotEncoding::Plain => "stream-plain",
            ShotEncoding::Packed => "stream-packed",
        };
        eprintln!("{name}: {} bytes, {n} points", bytes.len());
        g.bench_function(name, |b| b.iter(|| stream_run(&bytes, &nav, mounting)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
