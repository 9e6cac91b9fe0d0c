//! Retro-reflective target extraction from a 3D scene in the scanner frame `l` (SOCS).
//!
//! The method of the paper (`method.md`, step 2): keep the echoes above a reflectance threshold,
//! group them by Euclidean clustering, test each cluster's shape against the site's target
//! (flat, of the known radius, round, with enough points) and take its reflectance-weighted
//! centroid as the centre. The project adds a geometric centre (plane fit, then a circle fitted
//! to the cluster's outline in that plane) and reports the distance between the two centres.

mod cluster;
mod fit;
mod target;

pub use cluster::euclidean_clusters;
pub use fit::{fit_circle, fit_plane, outline, roundness, CircleFit, PlaneFit};
pub use target::{analyse_cluster, ClusterOutcome};

use nalgebra::{Matrix3, Vector3};
use onesite_core::GpsTime;
use serde::{Deserialize, Serialize};

/// One echo kept for target extraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenePoint {
    /// GPS time of the echo.
    pub time: GpsTime,
    /// Position in the scanner frame `l` (SOCS), metres.
    pub xyz_l_m: Vector3<f64>,
    /// Reflectance (dB relative to a white diffuse target at the same range).
    pub reflectance_db: f32,
    /// Amplitude (dB over the detection limit).
    pub amplitude_db: f32,
}

/// Which echo attribute the threshold applies to, and its value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "on", rename_all = "snake_case", deny_unknown_fields)]
pub enum Threshold {
    /// Keep echoes whose reflectance is at least `min_db` (the paper's choice).
    Reflectance {
        /// Lowest kept reflectance, dB.
        min_db: f32,
    },
    /// Keep echoes whose amplitude is at least `min_db`.
    Amplitude {
        /// Lowest kept amplitude, dB.
        min_db: f32,
    },
}

impl Default for Threshold {
    fn default() -> Self {
        Threshold::Reflectance { min_db: 0.0 }
    }
}

impl Threshold {
    /// Whether an echo with these attributes passes (NaN never passes).
    pub fn keeps(&self, reflectance_db: f32, amplitude_db: f32) -> bool {
        match *self {
            Threshold::Reflectance { min_db } => reflectance_db >= min_db,
            Threshold::Amplitude { min_db } => amplitude_db >= min_db,
        }
    }

    /// The threshold value, dB.
    pub fn min_db(&self) -> f32 {
        match *self {
            Threshold::Reflectance { min_db } | Threshold::Amplitude { min_db } => min_db,
        }
    }
}

/// Which centre estimate the calibration uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CentreEstimator {
    /// Reflectance-weighted centroid of the cluster (the paper's estimator).
    #[default]
    WeightedCentroid,
    /// Centre of the circle fitted to the cluster outline, in the fitted plane.
    Geometric,
}

/// Target extraction settings. Lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtractConfig {
    /// Echo threshold.
    pub threshold: Threshold,
    /// Largest gap between two points of one cluster (m).
    pub cluster_tolerance_m: f64,
    /// Nominal radius of the site's circular targets (m).
    pub target_radius_m: f64,
    /// Accepted |fitted radius - nominal radius| (m).
    pub radius_tolerance_m: f64,
    /// Largest RMS distance of the cluster's points from its plane (m).
    pub max_plane_rms_m: f64,
    /// Fewest points in an accepted cluster.
    pub min_points: usize,
    /// Most points in an accepted cluster (larger clusters are not analysed further).
    pub max_points: usize,
    /// Largest departure from roundness (harmonic amplitude over radius, see
    /// [`fit::roundness`]); raised to three times the sampling noise on coarse scans.
    pub max_roundness: f64,
    /// Largest ratio of the in-plane standard deviations (major / minor).
    pub max_elongation: f64,
    /// Per-point angular noise of the scanner (rad), used in each target's standard error.
    pub angle_noise_rad: f64,
    /// Centre estimate the calibration uses.
    pub centre: CentreEstimator,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        Self {
            threshold: Threshold::default(),
            cluster_tolerance_m: 0.05,
            target_radius_m: 0.05,
            radius_tolerance_m: 0.012,
            max_plane_rms_m: 0.008,
            min_points: 8,
            max_points: 200_000,
            max_roundness: 0.06,
            max_elongation: 1.3,
            angle_noise_rad: 0.0005f64.to_radians(),
            centre: CentreEstimator::WeightedCentroid,
        }
    }
}

/// An accepted target. Coordinates in the scanner frame `l`, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractedTarget {
    /// Reflectance-weighted centroid (the paper's estimator).
    pub centroid_l_m: Vector3<f64>,
    /// Centre of the fitted circle, in the fitted plane.
    pub geometric_centre_l_m: Vector3<f64>,
    /// Number of points in the cluster.
    pub points: usize,
    /// Radius of the circle fitted to the outline (m).
    pub radius_m: f64,
    /// Unit plane normal, pointing towards the scanner.
    pub normal_l: Vector3<f64>,
    /// Distance from the scanner origin to the centroid (m).
    pub range_m: f64,
    /// Angle between the line of sight and the plane normal (rad).
    pub incidence_rad: f64,
    /// RMS distance of the points from the fitted plane (m).
    pub plane_rms_m: f64,
    /// Departure from roundness of the outline (dimensionless).
    pub roundness: f64,
    /// Ratio of the in-plane standard deviations.
    pub elongation: f64,
    /// Distance between the weighted centroid and the geometric centre (m).
    pub centre_disagreement_m: f64,
    /// Covariance of the weighted centroid from the cluster (m^2, frame `l`).
    pub covariance_l_m2: Matrix3<f64>,
    /// Standard error of the centroid per coordinate, sqrt(trace(covariance) / 3) (m).
    pub std_error_m: f64,
    /// Mean GPS time of the cluster's echoes.
    pub time: GpsTime,
}

impl ExtractedTarget {
    /// The centre chosen by `estimator`.
    pub fn centre(&self, estimator: CentreEstimator) -> Vector3<f64> {
        match estimator {
            CentreEstimator::WeightedCentroid => self.centroid_l_m,
            CentreEstimator::Geometric => self.geometric_centre_l_m,
        }
    }
}

/// Why a cluster is not a target, with the numbers of the failed test.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RejectReason {
    /// Fewer points than `min_points`.
    #[error("too few points: {points} < {min}")]
    TooFewPoints {
        /// Points in the cluster.
        points: usize,
        /// Configured minimum.
        min: usize,
    },
    /// More points than `max_points`.
    #[error("too many points: {points} > {max}")]
    TooManyPoints {
        /// Points in the cluster.
        points: usize,
        /// Configured maximum.
        max: usize,
    },
    /// The plane or circle fit failed (degenerate, e.g. collinear points).
    #[error("degenerate geometry: no plane or circle fit")]
    Degenerate,
    /// Plane residual above the limit.
    #[error("not flat: plane rms {plane_rms_m:.4} m > {max_m:.4} m")]
    NotFlat {
        /// RMS plane residual (m).
        plane_rms_m: f64,
        /// Configured limit (m).
        max_m: f64,
    },
    /// Fitted radius too far from the nominal one.
    #[error("radius {radius_m:.4} m, expected {expected_m:.4} +- {tolerance_m:.4} m")]
    WrongRadius {
        /// Fitted radius (m).
        radius_m: f64,
        /// Nominal radius (m).
        expected_m: f64,
        /// Configured tolerance (m).
        tolerance_m: f64,
    },
    /// In-plane spread too unequal (a strip, a licence plate).
    #[error("elongated: ratio {elongation:.2} > {max:.2}")]
    Elongated {
        /// Ratio of in-plane standard deviations.
        elongation: f64,
        /// Configured maximum.
        max: f64,
    },
    /// Outline not circular (a square, a triangle).
    #[error("not round: roundness {roundness:.3} > {max:.3}")]
    NotRound {
        /// Harmonic amplitude over radius.
        roundness: f64,
        /// Configured maximum.
        max: f64,
    },
}

/// A rejected cluster with the test it failed.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectedCluster {
    /// Mean of the cluster's points in `l` (m).
    pub centroid_l_m: Vector3<f64>,
    /// Number of points.
    pub points: usize,
    /// The failed test.
    pub reason: RejectReason,
}

/// The result of target extraction on one scene.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Extraction {
    /// Accepted targets, in order of their first point in the input.
    pub targets: Vec<ExtractedTarget>,
    /// Rejected clusters with reasons.
    pub rejected: Vec<RejectedCluster>,
    /// Points given to the extraction (after the threshold).
    pub points_in: usize,
}

/// Extracts targets from the points of one scene. Points that fail `config.threshold` are
/// ignored, so the input may be the thresholded buffer or a raw cloud.
pub fn extract_targets(points: &[ScenePoint], config: &ExtractConfig) -> Extraction {
    let kept: Vec<ScenePoint> = points
        .iter()
        .filter(|p| config.threshold.keeps(p.reflectance_db, p.amplitude_db))
        .copied()
        .collect();
    let xyz: Vec<Vector3<f64>> = kept.iter().map(|p| p.xyz_l_m).collect();
    let mut out = Extraction {
        points_in: kept.len(),
        ..Extraction::default()
    };
    for members in euclidean_clusters(&xyz, config.cluster_tolerance_m) {
        let cluster: Vec<ScenePoint> = members.iter().map(|&i| kept[i]).collect();
        match analyse_cluster(&cluster, config) {
            ClusterOutcome::Target(t) => out.targets.push(*t),
            ClusterOutcome::Rejected(r) => out.rejected.push(r),
        }
    }
    out
}
