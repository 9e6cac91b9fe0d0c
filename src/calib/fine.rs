//! Coarse + fine scanning at a stop, the calibration side: the targets of a coarse panorama
//! found and matched to the survey ([`find_targets`]), and the fine windows' targets gathered
//! into the stop's extraction ([`fine_extraction`]).
//!
//! The coarse panorama samples a 5 cm target at 25 m with one to six points, too few for the
//! shape tests meant for a dense scan; so a coarse candidate is any cluster of echoes above the
//! threshold no larger than a target plus the sampling's spacing ([`coarse_candidates`]), and
//! the survey's geometry decides which are targets (the correspondence, with a tolerance grown
//! by the spacing). The fine windows are then extracted with the full tests; in each window
//! the accepted target nearest the coarse centre is the target, and a window holding none
//! drops its target (occluded since the coarse scan) rather than guess.

use nalgebra::Vector3;
use onesite_acquisition::{CoarseDetection, CoarseResult, ScanPattern};
use onesite_core::solver::{match_points, MatchOptions};
use serde::{Deserialize, Serialize};

use super::pipeline::{solution_over_scene, survey_in_vehicle, CalibrateError, CalibrationConfig};
use super::scene::Scene;
use super::site::SurveyedTarget;
use super::stop::PosRecords;
use crate::extract::{
    euclidean_clusters, extract_targets, fit_plane, ExtractConfig, Extraction, RejectedCluster,
    ScenePoint,
};

/// One fine window as the stop records it (in `stop-NNN.toml` and for the calibration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FineWindow {
    /// The recording of the window, file name in the session folder.
    pub scan: String,
    /// The surveyed target it was planned for.
    pub target: String,
    /// The target's centre in the coarse panorama, frame `l`, m.
    pub coarse_centre_l_m: [f64; 3],
    /// Distance from the coarse centre within which the window's target is searched, m.
    pub search_radius_m: f64,
    /// The window's zenith step, deg.
    pub step_deg: f64,
    /// Points of the target in the coarse panorama.
    pub coarse_points: u32,
    /// Points expected on the target in the window.
    pub expected_points: f64,
}

/// What became of one fine window.
#[derive(Debug, Clone, PartialEq)]
pub struct FineNote {
    /// The window.
    pub window: FineWindow,
    /// Index of its target in the stop's extraction, or `None` when the window held none.
    pub target_index: Option<usize>,
}

/// A cluster of a coarse panorama small enough to be a target.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseCandidate {
    /// Reflectance-weighted centroid in `l`, m.
    pub centre_l_m: Vector3<f64>,
    /// Points of the cluster.
    pub points: usize,
    /// Largest distance of a point from the centroid, m.
    pub extent_m: f64,
    /// Incidence of the line of sight on the cluster's plane (0 with fewer than 3 points), rad.
    pub incidence_rad: f64,
}

/// Spacing of a coarse pattern's samples at `range_m`, m.
pub fn coarse_spacing_m(coarse: &ScanPattern, range_m: f64) -> f64 {
    coarse.theta_step_deg.max(coarse.phi_step_deg).to_radians() * range_m
}

/// The clusters of echoes above the threshold no larger than a target of `config`'s radius
/// plus `spacing_m` (clusters are joined within `max(cluster tolerance, 1.5 spacing)`).
pub fn coarse_candidates(
    points: &[ScenePoint],
    config: &ExtractConfig,
    spacing_m: f64,
) -> Vec<CoarseCandidate> {
    let kept: Vec<&ScenePoint> = points
        .iter()
        .filter(|p| config.threshold.keeps(p.reflectance_db, p.amplitude_db))
        .collect();
    let xyz: Vec<Vector3<f64>> = kept.iter().map(|p| p.xyz_l_m).collect();
    let join = config.cluster_tolerance_m.max(1.5 * spacing_m);
    let largest = config.target_radius_m + config.radius_tolerance_m + spacing_m;
    let mut out = Vec::new();
    for members in euclidean_clusters(&xyz, join) {
        // Reflectance in dB weighs as linear power, floored so no echo weighs nothing.
        let weight = |i: usize| {
            10f64
                .powf(f64::from(kept[i].reflectance_db) / 10.0)
                .max(1e-3)
        };
        let total: f64 = members.iter().map(|&i| weight(i)).sum();
        let centre = members
            .iter()
            .fold(Vector3::zeros(), |acc, &i| acc + xyz[i] * weight(i))
            / total;
        let extent = members
            .iter()
            .map(|&i| (xyz[i] - centre).norm())
            .fold(0.0, f64::max);
        if extent > largest || !centre.iter().all(|c| c.is_finite()) {
            continue;
        }
        let cluster: Vec<Vector3<f64>> = members.iter().map(|&i| xyz[i]).collect();
        let incidence_rad = if cluster.len() >= 3 {
            fit_plane(&cluster).map_or(0.0, |plane| {
                let los = centre.normalize();
                plane.normal.dot(&los).abs().clamp(0.0, 1.0).acos()
            })
        } else {
            0.0
        };
        out.push(CoarseCandidate {
            centre_l_m: centre,
            points: members.len(),
            extent_m: extent,
            incidence_rad,
        });
    }
    out
}

/// Finds the targets of a coarse panorama and matches them to the survey through the POS
/// solution over the scene's window.
pub fn find_targets(
    scene: &Scene,
    pos: &PosRecords,
    survey: &[SurveyedTarget],
    config: &CalibrationConfig,
    coarse: &ScanPattern,
) -> Result<CoarseResult, CalibrateError> {
    let solution = solution_over_scene(&scene.stats, pos, &config.stop, 0)?;
    let (_, _, survey_v) = survey_in_vehicle(&solution, survey);
    // the lever arm is at most a few metres: the survey's ranges bound the targets' ranges
    let max_range = survey_v.iter().map(|x| x.norm()).fold(0.0, f64::max) + 5.0;
    let spacing = coarse_spacing_m(coarse, max_range);
    let candidates = coarse_candidates(&scene.points, &config.extract, spacing);
    let x_l: Vec<Vector3<f64>> = candidates.iter().map(|c| c.centre_l_m).collect();
    let options = MatchOptions {
        tolerance_m: config.match_tolerance_m + spacing,
        min_matches: config.min_matches.max(3),
        ..MatchOptions::default()
    };
    let corr = match_points(&x_l, &survey_v, &options).map_err(|source| {
        CalibrateError::Correspondence {
            stop: 0,
            found: x_l.len(),
            surveyed: survey_v.len(),
            source,
        }
    })?;
    let detections = corr
        .pairs
        .iter()
        .map(|&(ti, si)| {
            let c = &candidates[ti];
            let x = c.centre_l_m;
            // A disc sampled by n points at the spacing d: its centroid is off by about
            // d / sqrt(12 n) per axis; a lone point lies anywhere on the disc (within the
            // radius: half of it at the planner's 2.5 sigma and more).
            let at = coarse_spacing_m(coarse, x.norm());
            let radius = config.extract.target_radius_m;
            let sigma =
                (at / (12.0 * c.points as f64).sqrt()).max(radius / (2.0 * c.points as f64));
            CoarseDetection {
                id: survey[si].id.clone(),
                centre_l_m: [x.x, x.y, x.z],
                centre_sigma_m: sigma.min(radius),
                radius_m: radius,
                incidence_rad: c.incidence_rad,
                points: u32::try_from(c.points).unwrap_or(u32::MAX),
            }
        })
        .collect();
    let missing = survey
        .iter()
        .enumerate()
        .filter(|(si, _)| !corr.pairs.iter().any(|&(_, s)| s == *si))
        .map(|(_, t)| t.id.clone())
        .collect();
    Ok(CoarseResult {
        detections,
        missing,
    })
}

/// The stop's extraction from its fine windows: in each window the accepted target nearest
/// the coarse centre (within the window's search radius); the coarse panorama's rejected
/// clusters and every window's are kept for the report.
pub fn fine_extraction(
    coarse: &Scene,
    windows: &[(&FineWindow, &Scene)],
    config: &ExtractConfig,
) -> (Extraction, Vec<FineNote>) {
    let mut out = Extraction::default();
    let mut notes = Vec::with_capacity(windows.len());
    // The coarse scene's clusters that fail the full tests are what the report lists as
    // rejected; its targets were re-scanned.
    let coarse_extraction = extract_targets(&coarse.points, config);
    let mut rejected: Vec<RejectedCluster> = coarse_extraction.rejected;
    for (window, scene) in windows {
        let e = extract_targets(&scene.points, config);
        out.points_in += e.points_in;
        let c = Vector3::from(window.coarse_centre_l_m);
        let best = e
            .targets
            .iter()
            .map(|t| ((t.centre(config.centre) - c).norm(), t))
            .filter(|(d, _)| *d <= window.search_radius_m)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let target_index = best.map(|(_, t)| {
            out.targets.push(t.clone());
            out.targets.len() - 1
        });
        rejected.extend(e.rejected);
        notes.push(FineNote {
            window: (*window).clone(),
            target_index,
        });
    }
    out.rejected = rejected;
    (out, notes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::scene::SceneStats;
    use onesite_core::GpsTime;

    /// Points of a disc of `radius` facing the scanner at `centre`, on a grid of `step` rad.
    fn disc(centre: Vector3<f64>, radius: f64, step: f64, refl: f32) -> Vec<ScenePoint> {
        let range = centre.norm();
        let u = centre.cross(&Vector3::z()).normalize();
        let v = u.cross(&centre).normalize();
        let spacing = step * range;
        let n = (radius / spacing).ceil() as i64 + 1;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (a, b) = ((i as f64 + 0.3) * spacing, (j as f64 + 0.4) * spacing);
                if a * a + b * b <= radius * radius {
                    out.push(ScenePoint {
                        time: GpsTime::from_ns(1_000),
                        xyz_l_m: centre + u * a + v * b,
                        reflectance_db: refl,
                        amplitude_db: 20.0,
                    });
                }
            }
        }
        out
    }

    fn scene(points: Vec<ScenePoint>) -> Scene {
        Scene {
            points,
            stats: SceneStats::default(),
            threshold: crate::extract::Threshold::default(),
        }
    }

    #[test]
    fn sparse_targets_are_candidates_and_large_bright_things_are_not() {
        let config = ExtractConfig::default();
        let step = 0.1f64.to_radians();
        let mut points = disc(Vector3::new(25.0, 0.0, 0.0), 0.05, step, 10.0);
        let sparse = points.len();
        assert!((1..=8).contains(&sparse), "{sparse} points at 25 m");
        points.extend(disc(Vector3::new(0.0, 8.0, 0.0), 0.05, step, 10.0));
        // a road sign: 30 cm, bright
        points.extend(disc(Vector3::new(-6.0, 0.0, 1.0), 0.3, step, 10.0));
        // a dark wall patch below the threshold
        points.extend(disc(Vector3::new(0.0, -9.0, 0.0), 0.05, step, -10.0));
        let found = coarse_candidates(&points, &config, step * 26.0);
        assert_eq!(found.len(), 2, "{found:?}");
        let far = found.iter().find(|c| c.centre_l_m.x > 20.0).unwrap();
        assert_eq!(far.points, sparse);
        assert!((far.centre_l_m - Vector3::new(25.0, 0.0, 0.0)).norm() < 0.05);
    }

    fn window(target: &str, centre: Vector3<f64>) -> FineWindow {
        FineWindow {
            scan: format!("scan-{target}.rxp"),
            target: target.into(),
            coarse_centre_l_m: centre.into(),
            search_radius_m: 0.1,
            step_deg: 0.01,
            coarse_points: 4,
            expected_points: 400.0,
        }
    }

    #[test]
    fn each_window_gives_the_target_nearest_its_coarse_centre_or_none() {
        let config = ExtractConfig::default();
        let step = 0.01f64.to_radians();
        let a = Vector3::new(10.0, 0.0, 0.0);
        let b = Vector3::new(0.0, 12.0, 0.5);
        // window A holds its target and, 0.5 m off, a second disc; window B is empty
        let mut pa = disc(a + Vector3::new(0.0, 0.004, 0.0), 0.05, step, 10.0);
        pa.extend(disc(a + Vector3::new(0.0, 0.5, 0.0), 0.05, step, 10.0));
        let sa = scene(pa);
        let sb = scene(Vec::new());
        let (wa, wb) = (window("A", a), window("B", b));
        let coarse = scene(Vec::new());
        let (extraction, notes) = fine_extraction(&coarse, &[(&wa, &sa), (&wb, &sb)], &config);
        assert_eq!(extraction.targets.len(), 1);
        assert_eq!(notes[0].target_index, Some(0));
        assert_eq!(notes[1].target_index, None);
        let c = extraction.targets[0].centroid_l_m;
        assert!((c - a).norm() < 0.01, "{c}");
        assert!(extraction.targets[0].points >= 300);
    }
}
