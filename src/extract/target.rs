//! Shape tests and centre estimates for one cluster.

use nalgebra::{Matrix3, Vector2, Vector3};
use onesite_core::GpsTime;

use super::fit::{fit_circle, fit_plane, outline, roundness};
use super::{ExtractConfig, ExtractedTarget, RejectReason, RejectedCluster, ScenePoint};

/// What one cluster turned out to be.
#[derive(Debug, Clone, PartialEq)]
pub enum ClusterOutcome {
    /// It passed every shape test.
    Target(Box<ExtractedTarget>),
    /// It failed one; the first failed test is given.
    Rejected(RejectedCluster),
}

/// Runs the shape tests on one cluster (points in `l`) and, when they pass, computes both
/// centres and the standard error.
pub fn analyse_cluster(points: &[ScenePoint], config: &ExtractConfig) -> ClusterOutcome {
    let n = points.len();
    let xyz: Vec<Vector3<f64>> = points.iter().map(|p| p.xyz_l_m).collect();
    let mean = if n == 0 {
        Vector3::zeros()
    } else {
        xyz.iter().fold(Vector3::zeros(), |a, p| a + p) / n as f64
    };
    let reject = |reason| {
        ClusterOutcome::Rejected(RejectedCluster {
            centroid_l_m: mean,
            points: n,
            reason,
        })
    };
    if n < config.min_points.max(3) {
        return reject(RejectReason::TooFewPoints {
            points: n,
            min: config.min_points.max(3),
        });
    }
    if n > config.max_points {
        return reject(RejectReason::TooManyPoints {
            points: n,
            max: config.max_points,
        });
    }
    let Some(plane) = fit_plane(&xyz) else {
        return reject(RejectReason::Degenerate);
    };
    if plane.rms_m > config.max_plane_rms_m {
        return reject(RejectReason::NotFlat {
            plane_rms_m: plane.rms_m,
            max_m: config.max_plane_rms_m,
        });
    }
    let flat: Vec<Vector2<f64>> = xyz.iter().map(|p| plane.project(p)).collect();
    // About half as many sectors as there are points on the perimeter of a filled disc
    // (2 sqrt(pi n)), so that most sectors hold a point of the edge.
    let sectors = ((std::f64::consts::PI * n as f64).sqrt() as usize).clamp(8, 90);
    let ring = outline(&flat, Vector2::zeros(), sectors);
    let Some(circle) = fit_circle(&ring) else {
        return reject(RejectReason::Degenerate);
    };
    if (circle.radius_m - config.target_radius_m).abs() > config.radius_tolerance_m {
        return reject(RejectReason::WrongRadius {
            radius_m: circle.radius_m,
            expected_m: config.target_radius_m,
            tolerance_m: config.radius_tolerance_m,
        });
    }
    let elongation = (plane.variances[0] / plane.variances[1].max(f64::MIN_POSITIVE)).sqrt();
    // The sample variances of n points scatter by about sqrt(2 / n) each: on coarse scans
    // the limit widens to two such standard deviations (a licence plate is near 5).
    let max_elongation = config
        .max_elongation
        .max(1.0 + 2.0 * (2.0 / n as f64).sqrt());
    if elongation.is_nan() || elongation > max_elongation {
        return reject(RejectReason::Elongated {
            elongation,
            max: max_elongation,
        });
    }
    let round = roundness(&ring, &circle);
    let max_round = config
        .max_roundness
        .max(roundness_noise_limit(n, ring.len()));
    if round.is_nan() || round > max_round {
        return reject(RejectReason::NotRound {
            roundness: round,
            max: max_round,
        });
    }

    // Reflectance-weighted centroid, with linear weights 10^(dB/10) scaled by the brightest
    // echo so that no weight overflows. Mixed edge echoes (part target, part wall) return
    // less light and so count less, which is why the paper weights by reflectance.
    let ref_max = points
        .iter()
        .map(weight_db)
        .fold(f64::NEG_INFINITY, f64::max);
    let weights: Vec<f64> = points
        .iter()
        .map(|p| 10f64.powf((weight_db(p) - ref_max) / 10.0))
        .collect();
    let sum_w: f64 = weights.iter().sum();
    let sum_w2: f64 = weights.iter().map(|w| w * w).sum();
    let centroid = xyz
        .iter()
        .zip(&weights)
        .fold(Vector3::zeros(), |a, (p, w)| a + p * *w)
        / sum_w;
    let n_eff = sum_w * sum_w / sum_w2;

    let geometric = plane.lift(&circle.centre);
    let mut normal = plane.normal;
    if normal.dot(&centroid) > 0.0 {
        normal = -normal;
    }
    let range = centroid.norm();
    let incidence = (normal.dot(&(-centroid / range)).clamp(-1.0, 1.0)).acos();

    let covariance = centroid_covariance(
        plane.rms_m,
        incidence,
        range,
        circle.radius_m,
        n,
        n_eff,
        config.angle_noise_rad,
        (&plane.u, &plane.v, &normal),
    );
    let mean_time = mean_time(points);
    ClusterOutcome::Target(Box::new(ExtractedTarget {
        centroid_l_m: centroid,
        geometric_centre_l_m: geometric,
        points: n,
        radius_m: circle.radius_m,
        normal_l: normal,
        range_m: range,
        incidence_rad: incidence,
        plane_rms_m: plane.rms_m,
        roundness: round,
        elongation,
        centre_disagreement_m: (centroid - geometric).norm(),
        std_error_m: (covariance.trace() / 3.0).sqrt(),
        covariance_l_m2: covariance,
        time: mean_time,
    }))
}

/// Three times the roundness a sampled disc shows from its sampling alone: an outline of `m`
/// points, each off the circle by a uniform error of one sample spacing `h = R sqrt(pi / n)`
/// (standard deviation `h / sqrt(12)`), gives harmonic amplitudes of about
/// `sqrt(2 / m) h / sqrt(12)`. On coarse scans (a few tens of points per target) this, not
/// the configured limit, decides; a square cannot be told from a disc at that sampling anyway.
fn roundness_noise_limit(n: usize, m: usize) -> f64 {
    let rel_h = (std::f64::consts::PI / n.max(1) as f64).sqrt();
    3.0 * (2.0 / m.max(1) as f64).sqrt() * rel_h / 12f64.sqrt()
}

/// The attribute that weights the centroid: reflectance, or amplitude when the scanner gave
/// no reflectance (NaN).
fn weight_db(p: &ScenePoint) -> f64 {
    if p.reflectance_db.is_finite() {
        f64::from(p.reflectance_db)
    } else if p.amplitude_db.is_finite() {
        f64::from(p.amplitude_db)
    } else {
        0.0
    }
}

/// Covariance of the cluster's centroid (m^2, frame `l`), from three sources:
/// - range noise, seen as the plane residual: `plane_rms / cos(incidence)` along the beam,
///   i.e. `plane_rms` along the normal and `plane_rms tan(incidence)` in the plane;
/// - angular noise, `range * angle_noise` per point in the plane;
///   both divided by the effective number of points;
/// - the discrete sampling of the disc's edge: with a sample spacing h = R sqrt(pi / n), each
///   edge sample of the 2 pi R / h is in or out at random, which moves the centroid by
///   h^3 / (4 pi R) in variance per in-plane axis.
#[allow(clippy::too_many_arguments)]
fn centroid_covariance(
    plane_rms_m: f64,
    incidence_rad: f64,
    range_m: f64,
    radius_m: f64,
    n: usize,
    n_eff: f64,
    angle_noise_rad: f64,
    (u, v, normal): (&Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
) -> Matrix3<f64> {
    let var_normal = plane_rms_m.powi(2) / n_eff;
    let along_plane = plane_rms_m * incidence_rad.tan().min(10.0);
    let h = radius_m * (std::f64::consts::PI / n as f64).sqrt();
    let var_edge = h.powi(3) / (4.0 * std::f64::consts::PI * radius_m);
    let var_plane = (along_plane.powi(2) + (range_m * angle_noise_rad).powi(2)) / n_eff + var_edge;
    normal * normal.transpose() * var_normal + (u * u.transpose() + v * v.transpose()) * var_plane
}

fn mean_time(points: &[ScenePoint]) -> GpsTime {
    let Some(first) = points.first() else {
        return GpsTime::default();
    };
    let sum: i128 = points
        .iter()
        .map(|p| i128::from(p.time.ns() - first.time.ns()))
        .sum();
    GpsTime::from_ns(first.time.ns() + (sum / points.len() as i128) as i64)
}
