//! A solved [`Calibration`] as a calibration file and as a human summary.

use std::fmt::Write as _;

use nalgebra::Matrix6;

use super::file::{
    CalibrationFile, CalibrationHeader, ExportsSection, MountingSection, QualitySection, TargetRow,
    UncertaintySection,
};
use super::pipeline::Calibration;
use super::provenance::{InputsSection, RejectedClusterRow, StopInput, LISTED_CLUSTER_MIN_POINTS};

/// Software name and version written into calibration files.
pub const SOFTWARE: &str = concat!("onesite ", env!("CARGO_PKG_VERSION"));

fn rows6(m: &Matrix6<f64>) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl Calibration {
    /// The calibration file of this solution. `created` is the time of the calibration, as
    /// RFC 3339 (time is an input: pure code reads no clock).
    pub fn to_file(&self, created: &str, site: &str) -> CalibrationFile {
        let acc = self.accuracy_sigmas();
        let pre = self.precision_sigmas();
        let used = self.targets.iter().filter(|t| t.used).count();
        let rejected = self.outliers;
        let session_index = self.session_index();
        let index_of = |stop: usize| session_index.get(stop).copied().unwrap_or(stop as u32);
        let alignment = self
            .stops
            .iter()
            .map(|s| s.solution.alignment)
            .max()
            .unwrap_or(0);
        CalibrationFile {
            calibration: CalibrationHeader {
                created: created.to_owned(),
                software: SOFTWARE.into(),
                method: "one-site".into(),
                stops: self.stops.len() as u32,
                site: site.to_owned(),
            },
            mounting: MountingSection::new(&self.r_v_from_l, &self.lever_arm_m),
            uncertainty: UncertaintySection {
                lever_arm_sigma_m: [acc[0], acc[1], acc[2]],
                boresight_sigma_deg: [acc[3], acc[4], acc[5]].map(f64::to_degrees),
                lever_arm_precision_m: [pre[0], pre[1], pre[2]],
                boresight_precision_deg: [pre[3], pre[4], pre[5]].map(f64::to_degrees),
                covariance: rows6(&self.accuracy_covariance),
            },
            quality: QualitySection {
                residual_rms_m: self.residual_rms_m,
                sigma0: self.sigma0,
                targets_used: used as u32,
                targets_rejected: rejected as u32,
                pos_alignment: alignment,
                pps_locked: self.pps_locked(),
                unlocked_echo_fraction: self.unlocked_fraction(),
                untimed_echoes: self.untimed_echoes(),
                stop_scan_s: self.stop_scan_s,
            },
            exports: ExportsSection::new(&self.r_v_from_l, &self.lever_arm_m),
            targets: self
                .targets
                .iter()
                .map(|t| TargetRow {
                    id: t.id.clone(),
                    stop: index_of(t.stop),
                    used: t.used,
                    reason: t.reason.clone(),
                    scanner_xyz_m: t.scanner_xyz_m.map(Into::into),
                    vehicle_xyz_m: t.vehicle_xyz_m.map(Into::into),
                    residual_m: t.residual_m.map(Into::into),
                    points: t.points as u32,
                    radius_m: t.radius_m,
                    range_m: t.range_m,
                    incidence_deg: t.incidence_rad.to_degrees(),
                    fine_step_deg: t.fine_step_deg,
                    coarse_points: t.coarse_points,
                })
                .collect(),
            tolerances: None,
            inputs: InputsSection {
                pos_identity: self.pos_identity.clone(),
                files: self.inputs.clone(),
                stops: self
                    .stop_inputs()
                    .into_iter()
                    .map(|s| StopInput {
                        stop: index_of(s.stop as usize),
                        scanner: self
                            .scanner_identity
                            .get(s.stop as usize)
                            .cloned()
                            .flatten(),
                        ..s
                    })
                    .collect(),
            },
            rejected_clusters: self
                .stops
                .iter()
                .enumerate()
                .flat_map(|(i, s)| {
                    s.extraction
                        .rejected
                        .iter()
                        .filter(|r| r.points >= LISTED_CLUSTER_MIN_POINTS)
                        .map(move |r| RejectedClusterRow::new(index_of(i) as usize, r))
                })
                .collect(),
            datum: self.datum.clone(),
            stops: self.stop_rows(),
        }
    }

    /// The `[[inputs.stops]]` rows: time window and scene counts (no scanner identity: the
    /// caller that read the stream adds it).
    fn stop_inputs(&self) -> Vec<StopInput> {
        self.stops
            .iter()
            .enumerate()
            .map(|(i, s)| StopInput {
                stop: i as u32,
                start_gps_ns: s.solution.window.0.ns(),
                end_gps_ns: s.solution.window.1.ns(),
                nav_records: s.solution.nav_records as u32,
                echoes_seen: s.scene_stats.echoes_seen,
                echoes_kept: s.scene_stats.echoes_kept,
                small_clusters: s
                    .extraction
                    .rejected
                    .iter()
                    .filter(|r| r.points < LISTED_CLUSTER_MIN_POINTS)
                    .count() as u32,
                scanner: None,
            })
            .collect()
    }

    /// A few lines for people: the parameters with both uncertainties, quality figures, the
    /// stops and every target that was not used, with the reason.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let acc = self.accuracy_sigmas();
        let pre = self.precision_sigmas();
        let deg = self.angles_rad.map(f64::to_degrees);
        let la = self.lever_arm_m;
        let _ = writeln!(
            s,
            "lever arm (m, frame v):     {:>9.4} {:>9.4} {:>9.4}   accuracy +-{:.4} {:.4} {:.4}   precision +-{:.4} {:.4} {:.4}",
            la.x, la.y, la.z, acc[0], acc[1], acc[2], pre[0], pre[1], pre[2]
        );
        let _ = writeln!(
            s,
            "boresight (deg, Rz Ry Rx):  {:>9.4} {:>9.4} {:>9.4}   accuracy +-{:.4} {:.4} {:.4}   precision +-{:.4} {:.4} {:.4}",
            deg.x,
            deg.y,
            deg.z,
            acc[3].to_degrees(),
            acc[4].to_degrees(),
            acc[5].to_degrees(),
            pre[3].to_degrees(),
            pre[4].to_degrees(),
            pre[5].to_degrees()
        );
        let used = self.targets.iter().filter(|t| t.used).count();
        let _ = writeln!(
            s,
            "residual rms {:.4} m, sigma0 {:.3}, {} targets used, {} rejected as outliers, {} stop(s)",
            self.residual_rms_m,
            self.sigma0,
            used,
            self.outliers,
            self.stops.len()
        );
        let _ = writeln!(
            s,
            "scanner time: {}; {} echoes without GPS time, {:.4} % of a stop's echoes without a PPS-locked time at most",
            if self.pps_locked() {
                "every echo PPS-locked"
            } else {
                "not every echo PPS-locked"
            },
            self.untimed_echoes(),
            100.0 * self.unlocked_fraction()
        );
        for (i, stop) in self.stops.iter().enumerate() {
            let rph = stop.solution.roll_pitch_heading_rad.map(f64::to_degrees);
            let _ = writeln!(
                s,
                "stop {i}: heading {:.3} deg, {} POS records, spread {:.4} m / {:.4} deg; {} clusters: {} targets, {} rejected; {} matched (confidence {:.2})",
                rph.z,
                stop.solution.nav_records,
                stop.solution.position_max_deviation_m,
                stop.solution.attitude_max_deviation_rad.to_degrees(),
                stop.extraction.targets.len() + stop.extraction.rejected.len(),
                stop.extraction.targets.len(),
                stop.extraction.rejected.len(),
                stop.matches.len(),
                stop.match_confidence
            );
        }
        for (i, stop) in self.stops.iter().enumerate() {
            // Clusters of a few points are speckle; the rest are shown with the failed test.
            for r in stop.extraction.rejected.iter().filter(|r| r.points >= 4) {
                let c = r.centroid_l_m;
                let _ = writeln!(
                    s,
                    "  stop {i} cluster at ({:.2}, {:.2}, {:.2}) m in l, {} points: {}",
                    c.x, c.y, c.z, r.points, r.reason
                );
            }
        }
        for t in self.targets.iter().filter(|t| !t.used) {
            let id = if t.id.is_empty() {
                "(unmatched)"
            } else {
                &t.id
            };
            let _ = writeln!(s, "  stop {} target {id}: {}", t.stop, t.reason);
        }
        for (i, fit) in self.stop_fits.iter().enumerate() {
            for w in &fit.warnings {
                let _ = writeln!(s, "stop {i} warning: {w}");
            }
        }
        s
    }
}
