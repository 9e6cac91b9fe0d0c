//! A synthetic calibration site seen from several stops: targets in the site's NED frame, the
//! vehicle's true POS position and attitude per stop, the POS's reported solution with a
//! random error per stop and a constant datum offset, and the pairs the calibration forms.

use nalgebra::{Rotation3, Vector3};
use onesite_core::solver::{PointPair, PosStopErrors, RigidTransform, StopPairs};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::noise;

/// The demo's default targets (site ENU, m), given here in NED.
pub fn targets_ned() -> Vec<Vector3<f64>> {
    [
        [10.0, -6.0, 1.2],
        [10.0, -2.0, 3.0],
        [10.0, 2.0, 1.0],
        [10.0, 5.0, 4.5],
        [10.0, 9.0, 2.2],
        [6.0, 12.0, 1.5],
        [1.0, 12.0, 3.8],
        [-4.0, 12.0, 1.1],
        [-8.0, 12.0, 2.8],
        [-12.0, -3.0, 1.4],
        [-12.0, 2.0, 2.0],
    ]
    .iter()
    .map(|[e, n, u]| Vector3::new(*n, *e, -*u))
    .collect()
}

/// The demo's default mounting.
pub fn default_mounting() -> RigidTransform {
    super::truth([178.9429, -0.0960, -60.1544], [-1.3787, 0.3238, -0.9745])
}

/// How the POS errs.
#[derive(Debug, Clone, Copy)]
pub struct PosErrors {
    /// Per-stop position error (and reported RMS), north/east/down, m.
    pub position_m: [f64; 3],
    /// Per-stop attitude error (and reported RMS), roll/pitch/heading, deg.
    pub attitude_deg: [f64; 3],
    /// The constant datum offset, north/east/down, m.
    pub datum_ned_m: [f64; 3],
}

/// One stop: true POS position (NED of the site, m) and heading (deg).
#[derive(Debug, Clone, Copy)]
pub struct StopPose {
    /// Position, m.
    pub p_ned_m: [f64; 3],
    /// Heading, deg; roll 0.4 deg, pitch -0.7 deg.
    pub heading_deg: f64,
}

/// Three stops inside 20 m of the site origin at headings 120 deg apart.
pub fn three_stops() -> Vec<StopPose> {
    vec![
        StopPose {
            p_ned_m: [-2.0, -2.0, -0.8],
            heading_deg: 90.0,
        },
        StopPose {
            p_ned_m: [1.0, 3.0, -0.8],
            heading_deg: 210.0,
        },
        StopPose {
            p_ned_m: [3.0, -1.0, -0.8],
            heading_deg: 330.0,
        },
    ]
}

/// The pairs of every stop: extraction noise `sigma_l_m`, survey noise `sigma_v_m`, and the
/// POS errors drawn per stop (Gaussian).
pub fn stop_pairs(
    mounting: &RigidTransform,
    stops: &[StopPose],
    pos: &PosErrors,
    sigma_l_m: f64,
    sigma_v_m: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<StopPairs> {
    let gauss = |rng: &mut ChaCha8Rng, s: f64| {
        if s == 0.0 {
            0.0
        } else {
            Normal::new(0.0, s).unwrap().sample(rng)
        }
    };
    let targets = targets_ned();
    let datum = Vector3::from(pos.datum_ned_m);
    stops
        .iter()
        .map(|stop| {
            let (roll, pitch, heading) = (
                0.4_f64.to_radians(),
                (-0.7_f64).to_radians(),
                stop.heading_deg.to_radians(),
            );
            let p_true = Vector3::from(stop.p_ned_m);
            let r_n_from_v_true = Rotation3::from_euler_angles(roll, pitch, heading);
            let dp = Vector3::new(
                gauss(rng, pos.position_m[0]),
                gauss(rng, pos.position_m[1]),
                gauss(rng, pos.position_m[2]),
            );
            let da: Vec<f64> = pos
                .attitude_deg
                .iter()
                .map(|s| gauss(rng, s.to_radians()))
                .collect();
            let (rr, pr, hr) = (roll + da[0], pitch + da[1], heading + da[2]);
            let r_n_from_v_rep = Rotation3::from_euler_angles(rr, pr, hr);
            let p_rep = p_true + dp + datum;
            let pairs = targets
                .iter()
                .enumerate()
                .map(|(i, x_n)| {
                    let x_v_true = r_n_from_v_true.inverse() * (x_n - p_true);
                    let x_l = mounting.r_v_from_l.inverse() * (x_v_true - mounting.translation_m)
                        + noise(rng, sigma_l_m);
                    let x_v = r_n_from_v_rep.inverse() * (x_n + noise(rng, sigma_v_m) - p_rep);
                    PointPair::isotropic(format!("T{:02}", i + 1), x_l, x_v, sigma_l_m, sigma_v_m)
                })
                .collect();
            StopPairs {
                pairs,
                pos: PosStopErrors {
                    roll_rad: rr,
                    pitch_rad: pr,
                    heading_rad: hr,
                    sigma_position_ned_m: Vector3::from(pos.position_m),
                    sigma_attitude_rad: Vector3::from(pos.attitude_deg).map(f64::to_radians),
                },
            }
        })
        .collect()
}
