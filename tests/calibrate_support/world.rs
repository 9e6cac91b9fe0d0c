//! Test-side calibration site: surveyed targets on walls around a stopped vehicle, a scanner
//! mounted with known lever arm and boresight, the POS records of the stop (with optional
//! errors drawn from the POS's reported RMS), and the scene the scanner sees. Independent of
//! the simulator crate; conventions.md's frames written out here.

use nalgebra::{Matrix3, Rotation3, Vector3};
use onesite::calib::{
    NavRecord, PerformanceRecord, PosRecords, Scene, SceneBuffer, SceneBufferConfig,
    SurveyedTarget, TimeSyncRecord,
};
use onesite::extract::Threshold;
use onesite_core::geodesy::Geodetic;
use onesite_core::GpsTime;
use rand::Rng;

use super::{scan_patches, Normal, Patch, ScannerModel, Shape};

/// The paper's example mounting: lever arm (m) and boresight (deg).
pub const LEVER_ARM_M: [f64; 3] = [-1.3787, 0.3238, 0.3745];
/// The paper's example boresight angles (deg).
pub const BORESIGHT_DEG: [f64; 3] = [178.9429, -0.0960, -60.1544];

/// Truth rotation `r_v_from_l = Rz Ry Rx`.
pub fn r_v_from_l_truth() -> Rotation3<f64> {
    let [x, y, z] = BORESIGHT_DEG.map(f64::to_radians);
    Rotation3::from_euler_angles(x, y, z)
}

/// `r_n_from_e` written out from conventions.md.
pub fn r_n_from_e(lat: f64, lon: f64) -> Matrix3<f64> {
    let (sf, cf) = lat.sin_cos();
    let (sl, cl) = lon.sin_cos();
    Matrix3::new(
        -sf * cl,
        -sf * sl,
        cf, //
        -sl,
        cl,
        0.0, //
        -cf * cl,
        -cf * sl,
        -sf,
    )
}

/// The site: target centres in the local level frame at the vehicle's reference point (NED,
/// m) with their wall normals (unit, NED).
pub fn site_targets() -> Vec<(String, Vector3<f64>, Vector3<f64>)> {
    let mut out = Vec::new();
    // Four walls around the stop: north at 12 m, east at 10 m, south at 13 m, west at 11 m;
    // four targets on each, from 0.5 m to 3.8 m above the reference point (down negative).
    let walls: [(Vector3<f64>, Vector3<f64>, Vector3<f64>); 4] = [
        (Vector3::new(12.0, 0.0, 0.0), -Vector3::x(), Vector3::y()),
        (Vector3::new(0.0, 10.0, 0.0), -Vector3::y(), Vector3::x()),
        (Vector3::new(-13.0, 0.0, 0.0), Vector3::x(), Vector3::y()),
        (Vector3::new(0.0, -11.0, 0.0), Vector3::y(), Vector3::x()),
    ];
    let mut k = 1;
    for (base, normal, along) in walls {
        for (s, up) in [(-3.0, 0.5), (-0.5, 2.5), (2.0, 1.2), (3.5, 3.8)] {
            out.push((
                format!("T{k:02}"),
                base + along * s - Vector3::z() * up,
                normal,
            ));
            k += 1;
        }
    }
    out
}

/// The site's geodetic origin (the vehicle's reference point position).
pub fn origin() -> Geodetic {
    Geodetic::from_deg(30.527, 114.357, 23.0)
}

/// POS error model: the RMS the POS reports (Group 2), and whether the reported pose carries
/// errors of that size.
#[derive(Debug, Clone, Copy)]
pub struct PosErrorModel {
    /// Position RMS north, east, down (m).
    pub position_ned_m: Vector3<f64>,
    /// Roll, pitch, heading RMS (rad).
    pub attitude_rad: Vector3<f64>,
    /// Draw a bias of that size for the stop.
    pub errors_on: bool,
}

impl Default for PosErrorModel {
    fn default() -> Self {
        Self {
            position_ned_m: Vector3::new(0.02, 0.02, 0.03),
            attitude_rad: Vector3::new(0.005, 0.005, 0.015).map(f64::to_radians),
            errors_on: false,
        }
    }
}

/// One simulated stop.
pub struct StopCapture {
    /// The scene as the buffer kept it.
    pub scene: Scene,
    /// The POS records around the scan.
    pub pos: PosRecords,
}

/// Options of a stop.
#[derive(Debug, Clone)]
pub struct StopSetup {
    /// Vehicle roll, pitch, heading (rad).
    pub attitude_rad: Vector3<f64>,
    /// Target ids not seen (occluded).
    pub occluded: Vec<String>,
    /// Add retro-reflective clutter.
    pub clutter: bool,
    /// POS errors.
    pub pos: PosErrorModel,
    /// Alignment status in the records.
    pub alignment: u8,
    /// Time-sync status in the records.
    pub time_sync: u8,
    /// Whether the echoes are PPS-locked.
    pub pps_locked: bool,
    /// Speed of the vehicle during the scan (m/s, along x of v); 0 when stopped.
    pub speed_m_s: f64,
    /// A step in position (m, along x of v) at the middle of the scan, with no speed reported.
    pub jump_m: f64,
}

impl Default for StopSetup {
    fn default() -> Self {
        Self {
            attitude_rad: Vector3::new(0.8f64.to_radians(), -1.2f64.to_radians(), 0.6),
            occluded: Vec::new(),
            clutter: false,
            pos: PosErrorModel::default(),
            alignment: 0,
            time_sync: 2,
            pps_locked: true,
            speed_m_s: 0.0,
            jump_m: 0.0,
        }
    }
}

/// The surveyed targets in ECEF, with 1 mm survey noise.
pub fn survey<R: Rng>(rng: &mut R) -> Vec<SurveyedTarget> {
    let o = origin();
    let p_e = o.to_ecef().0;
    let r_e_from_n = r_n_from_e(o.lat_rad, o.lon_rad).transpose();
    let noise = Normal(0.001);
    site_targets()
        .into_iter()
        .map(|(id, x_n, _)| SurveyedTarget {
            id,
            x_e_m: p_e
                + r_e_from_n * x_n
                + Vector3::new(noise.sample(rng), noise.sample(rng), noise.sample(rng)),
            sigma_m: 0.001,
        })
        .collect()
}

/// Simulates one stop: scene and POS records.
pub fn capture<R: Rng>(setup: &StopSetup, rng: &mut R) -> StopCapture {
    let a = setup.attitude_rad;
    let r_n_from_v = Rotation3::from_euler_angles(a.x, a.y, a.z);
    let r_v_from_l = r_v_from_l_truth();
    let lever = Vector3::from(LEVER_ARM_M);
    let r_l_from_n = r_v_from_l.inverse() * r_n_from_v.inverse();
    let mut patches: Vec<Patch> = site_targets()
        .into_iter()
        .filter(|(id, _, _)| !setup.occluded.contains(id))
        .map(|(_, x_n, n_n)| {
            let x_v = r_n_from_v.inverse() * x_n;
            Patch {
                centre_l_m: r_v_from_l.inverse() * (x_v - lever),
                normal_l: r_l_from_n * n_n,
                shape: Shape::Disc { radius_m: 0.05 },
                spin_rad: 0.0,
                reflectance_db: 15.0,
            }
        })
        .collect();
    if setup.clutter {
        let on_wall = |x_n: Vector3<f64>, n_n: Vector3<f64>, shape, spin_rad| {
            let x_v = r_n_from_v.inverse() * x_n;
            Patch {
                centre_l_m: r_v_from_l.inverse() * (x_v - lever),
                normal_l: r_l_from_n * n_n,
                shape,
                spin_rad,
                reflectance_db: 14.0,
            }
        };
        // A licence plate, a round sign, a small reflector and a square sticker.
        patches.push(on_wall(
            Vector3::new(12.0, 0.8, -0.6),
            -Vector3::x(),
            Shape::Rect {
                half_u_m: 0.26,
                half_v_m: 0.055,
            },
            0.0,
        ));
        patches.push(on_wall(
            Vector3::new(1.0, 10.0, -2.5),
            -Vector3::y(),
            Shape::Disc { radius_m: 0.3 },
            0.0,
        ));
        patches.push(on_wall(
            Vector3::new(12.0, -2.0, -1.5),
            -Vector3::x(),
            Shape::Disc { radius_m: 0.02 },
            0.0,
        ));
        patches.push(on_wall(
            Vector3::new(-2.0, 10.0, -1.5),
            -Vector3::y(),
            Shape::Rect {
                half_u_m: 0.045,
                half_v_m: 0.045,
            },
            0.4,
        ));
    }
    let echoes = scan_patches(&patches, &ScannerModel::default(), rng);
    let mut buffer = SceneBuffer::new(SceneBufferConfig {
        threshold: Threshold::Reflectance { min_db: 0.0 },
        max_kept_points: 1_000_000,
    });
    for e in &echoes {
        buffer.push(*e, setup.pps_locked);
    }
    let scene = buffer.finish();

    // POS records every 0.1 s from 1 s before to 1 s after the scan.
    let (start, end) = (
        scene.stats.first_time.unwrap_or_default(),
        scene.stats.last_time.unwrap_or_default(),
    );
    let o = origin();
    let m = setup.pos;
    let draw = |s: f64, rng: &mut R| {
        if m.errors_on {
            Normal(s).sample(rng)
        } else {
            0.0
        }
    };
    let dp = Vector3::new(
        draw(m.position_ned_m.x, rng),
        draw(m.position_ned_m.y, rng),
        draw(m.position_ned_m.z, rng),
    );
    let da = Vector3::new(
        draw(m.attitude_rad.x, rng),
        draw(m.attitude_rad.y, rng),
        draw(m.attitude_rad.z, rng),
    );
    let radius = 6_378_137.0;
    let mut nav = Vec::new();
    let mut t = start.add_seconds(-1.0);
    let mut travelled = 0.0;
    while t <= end.add_seconds(1.0) {
        let jitter = Normal(0.0002);
        let mid = start.add_seconds(0.5 * end.seconds_since(start));
        let step = if t >= mid { setup.jump_m } else { 0.0 };
        let along = r_n_from_v * Vector3::new(travelled + step, 0.0, 0.0);
        let d = dp + along;
        nav.push(NavRecord {
            time: t,
            lat_rad: o.lat_rad + (d.x + jitter.sample(rng)) / radius,
            lon_rad: o.lon_rad + (d.y + jitter.sample(rng)) / (radius * o.lat_rad.cos()),
            alt_m: o.h_m - d.z,
            roll_rad: a.x + da.x,
            pitch_rad: a.y + da.y,
            heading_rad: (a.z + da.z).rem_euclid(std::f64::consts::TAU),
            speed_m_s: setup.speed_m_s,
            alignment: setup.alignment,
        });
        travelled += setup.speed_m_s * 0.1;
        t = t.add_seconds(0.1);
    }
    let performance = vec![PerformanceRecord {
        time: start,
        position_rms_ned_m: m.position_ned_m,
        attitude_rms_rad: m.attitude_rad,
    }];
    let time_sync = vec![TimeSyncRecord {
        time: GpsTime::from_ns(start.ns() - start.ns() % 1_000_000_000),
        status: setup.time_sync,
    }];
    StopCapture {
        scene,
        pos: PosRecords {
            nav,
            performance,
            time_sync,
        },
    }
}
