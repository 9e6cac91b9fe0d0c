//! The report's two plots: the targets on the scanner's panorama (theta, phi of the scanner
//! frame `l`) and in plan view (x, y of the vehicle frame `v`), with residual arrows drawn at
//! one stated scale (px per mm) and a scale bar.

use nalgebra::{Rotation3, Vector3};

use super::svg::{
    nice_floor, Plot, Range, COLOUR_NOT_USED, COLOUR_REJECTED, COLOUR_UNMATCHED, COLOUR_USED,
};
use crate::calib::file::{CalibrationFile, TargetRow};

/// Canvas of each plot (px).
pub const PLOT_WIDTH: f64 = 560.0;
/// Canvas height of each plot (px).
pub const PLOT_HEIGHT: f64 = 430.0;
/// Length on the page of the largest residual arrow (px).
const LONGEST_ARROW_PX: f64 = 48.0;

/// `(theta, phi)` of a point of `l` (deg): theta from +z (zenith angle), phi in the x-y plane
/// from +x towards +y, in [0, 360) (conventions.md).
pub fn theta_phi_deg(x_l: &Vector3<f64>) -> (f64, f64) {
    let r = x_l.norm();
    if !(r.is_finite() && r > 0.0) {
        return (f64::NAN, f64::NAN);
    }
    let theta = (x_l.z / r).clamp(-1.0, 1.0).acos().to_degrees();
    let phi = x_l.y.atan2(x_l.x).to_degrees().rem_euclid(360.0);
    (theta, phi)
}

/// Where a target is in `l`: its extracted centre, or, when it was not detected, its surveyed
/// position taken into `l` with the solution (`r_v_from_l^T (x_v - lever_arm)`). The flag is
/// true for the prediction.
pub fn target_in_l(file: &CalibrationFile, t: &TargetRow) -> Option<(Vector3<f64>, bool)> {
    if let Some(x) = t.scanner_xyz_m {
        return Some((Vector3::from(x), false));
    }
    let x_v = Vector3::from(t.vehicle_xyz_m?);
    let r = rotation(file);
    Some((r.inverse() * (x_v - file.mounting.lever_arm()), true))
}

/// `r_v_from_l` of the file.
fn rotation(file: &CalibrationFile) -> Rotation3<f64> {
    let m = &file.mounting.r_v_from_l;
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_fn(|i, j| m[i][j]))
}

/// The arrow scale shared by both plots: px per mm, so that the largest residual is
/// [`LONGEST_ARROW_PX`] long; with the scale bar's length (mm). `None` without residuals.
pub fn arrow_scale(file: &CalibrationFile) -> Option<(f64, f64)> {
    let largest_mm = file
        .targets
        .iter()
        .filter_map(|t| t.residual_m)
        .map(|r| 1e3 * Vector3::from(r).norm())
        .filter(|n| n.is_finite())
        .fold(0.0, f64::max);
    if largest_mm <= 0.0 {
        return None;
    }
    let px_per_mm = LONGEST_ARROW_PX / largest_mm;
    Some((px_per_mm, nice_floor(largest_mm)))
}

/// A target's label on the plots: its id (or "?" for an unmatched detection), with the stop
/// when there are several.
fn mark_label(t: &TargetRow, stops: u32) -> String {
    let id = if t.id.is_empty() { "?" } else { &t.id };
    if stops > 1 {
        format!("{id}/{}", t.stop)
    } else {
        id.to_owned()
    }
}

/// The marker of a target by what became of it: (colour, hollow, class).
fn marker(t: &TargetRow, predicted: bool) -> (&'static str, bool, &'static str) {
    if t.used {
        (COLOUR_USED, false, "target used")
    } else if t.id.is_empty() {
        (COLOUR_UNMATCHED, false, "target unmatched")
    } else if predicted {
        (COLOUR_NOT_USED, true, "target undetected")
    } else {
        (COLOUR_NOT_USED, false, "target rejected")
    }
}

/// Chooses phi in [0, 360) or in [-180, 180), whichever spans the targets more narrowly.
fn unwrap_phi(phis: &[f64]) -> (Vec<f64>, f64, f64) {
    let span = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    };
    let shifted: Vec<f64> = phis
        .iter()
        .map(|&p| if p >= 180.0 { p - 360.0 } else { p })
        .collect();
    if !phis.is_empty() && span(&shifted) < span(phis) {
        (shifted, -180.0, 180.0)
    } else {
        (phis.to_vec(), 0.0, 360.0)
    }
}

/// The panorama: every target at its (phi, theta) in `l` (undetected ones where the solution
/// puts them), rejected clusters as grey crosses, residual arrows along the image: the
/// residual taken into `l` and split along increasing phi (right) and increasing theta (down).
pub fn panorama(file: &CalibrationFile) -> String {
    let r = rotation(file);
    let scale = arrow_scale(file);
    struct Mark<'a> {
        row: &'a TargetRow,
        predicted: bool,
        theta: f64,
    }
    let mut marks = Vec::new();
    let mut phis = Vec::new();
    for t in &file.targets {
        if let Some((x_l, predicted)) = target_in_l(file, t) {
            let (theta, phi) = theta_phi_deg(&x_l);
            if theta.is_finite() {
                marks.push(Mark {
                    row: t,
                    predicted,
                    theta,
                });
                phis.push(phi);
            }
        }
    }
    let clusters: Vec<(f64, f64)> = file
        .rejected_clusters
        .iter()
        .map(|c| theta_phi_deg(&Vector3::from(c.centroid_l_m)))
        .filter(|(t, _)| t.is_finite())
        .collect();
    let n_marks = phis.len();
    phis.extend(clusters.iter().map(|c| c.1));
    let (phis, lo, hi) = unwrap_phi(&phis);
    let x = Range::of(phis.iter().cloned(), 0.08, 10.0).clamped(lo, hi);
    let thetas = marks
        .iter()
        .map(|m| m.theta)
        .chain(clusters.iter().map(|c| c.0));
    let y = Range::of(thetas, 0.12, 10.0).clamped(0.0, 180.0);
    let mut p = Plot::new(
        "Panorama (scanner frame l)",
        PLOT_WIDTH,
        PLOT_HEIGHT,
        x,
        y,
        true,
    );
    p.axes("phi (deg, from +x towards +y)", "theta (deg, from +z)");
    for (k, (theta, _)) in clusters.iter().enumerate() {
        p.cross(phis[n_marks + k], *theta, 4.0, COLOUR_REJECTED, "cluster");
    }
    for (m, phi) in marks.iter().zip(&phis) {
        if let (Some(res), Some((px_per_mm, _))) = (m.row.residual_m, scale) {
            let res_l = r.inverse() * Vector3::from(res);
            let (st, ct) = (m.theta.to_radians().sin(), m.theta.to_radians().cos());
            let (sp, cp) = (phi.to_radians().sin(), phi.to_radians().cos());
            let e_theta = Vector3::new(ct * cp, ct * sp, -st);
            let e_phi = Vector3::new(-sp, cp, 0.0);
            p.arrow(
                *phi,
                m.theta,
                1e3 * res_l.dot(&e_phi) * px_per_mm,
                1e3 * res_l.dot(&e_theta) * px_per_mm,
            );
        }
        let (colour, hollow, class) = marker(m.row, m.predicted);
        p.circle(*phi, m.theta, 5.0, colour, hollow, class);
        p.label(
            *phi,
            m.theta,
            7.0,
            -6.0,
            &mark_label(m.row, file.calibration.stops),
        );
    }
    if let Some((px_per_mm, bar_mm)) = scale {
        p.scale_bar(bar_mm * px_per_mm, &format!("residual {bar_mm} mm"));
    }
    p.finish("targets on the scanner panorama, theta against phi")
}

/// The plan view in the vehicle frame `v` (looking down: x forward up the page, y right to
/// the right): surveyed targets (unmatched detections and rejected clusters where the solution
/// puts them), the scanner origin (the lever arm) and the POS reference point, residual
/// arrows from their x and y components. Equal scales on both axes.
pub fn plan_view(file: &CalibrationFile) -> String {
    let r = rotation(file);
    let t = file.mounting.lever_arm();
    let scale = arrow_scale(file);
    let to_v = |x_l: [f64; 3]| r * Vector3::from(x_l) + t;
    let targets: Vec<(&TargetRow, Vector3<f64>)> = file
        .targets
        .iter()
        .filter_map(|row| {
            let p = match (row.vehicle_xyz_m, row.scanner_xyz_m) {
                (Some(v), _) => Vector3::from(v),
                (None, Some(l)) => to_v(l),
                (None, None) => return None,
            };
            p.iter().all(|c| c.is_finite()).then_some((row, p))
        })
        .collect();
    let clusters: Vec<Vector3<f64>> = file
        .rejected_clusters
        .iter()
        .map(|c| to_v(c.centroid_l_m))
        .collect();
    let all = || {
        targets
            .iter()
            .map(|(_, p)| *p)
            .chain(clusters.iter().copied())
            .chain([t, Vector3::zeros()])
    };
    let xr = Range::of(all().map(|p| p.y), 0.08, 2.0);
    let yr = Range::of(all().map(|p| p.x), 0.08, 2.0);
    let (w, h) = Plot::area_px(PLOT_WIDTH, PLOT_HEIGHT);
    let m_per_px = (xr.span() / w).max(yr.span() / h);
    let (xr, yr) = (xr.with_span(m_per_px * w), yr.with_span(m_per_px * h));
    let mut p = Plot::new(
        "Plan view (vehicle frame v, from above)",
        PLOT_WIDTH,
        PLOT_HEIGHT,
        xr,
        yr,
        false,
    );
    p.axes("y (m, right)", "x (m, forward)");
    for c in &clusters {
        p.cross(c.y, c.x, 4.0, COLOUR_REJECTED, "cluster");
    }
    p.cross(0.0, 0.0, 6.0, "#000000", "pos-origin");
    p.label(0.0, 0.0, 8.0, 14.0, "POS reference point");
    p.square(t.y, t.x, 5.0, "#000000", "scanner");
    p.label(t.y, t.x, 8.0, 14.0, "scanner");
    for (row, pos) in &targets {
        if let (Some(res), Some((px_per_mm, _))) = (row.residual_m, scale) {
            // Right on the page is +y, up is +x (page y down).
            p.arrow(
                pos.y,
                pos.x,
                1e3 * res[1] * px_per_mm,
                -1e3 * res[0] * px_per_mm,
            );
        }
        let predicted = row.scanner_xyz_m.is_none();
        let (colour, hollow, class) = marker(row, predicted);
        p.circle(pos.y, pos.x, 5.0, colour, hollow, class);
        p.label(
            pos.y,
            pos.x,
            7.0,
            -6.0,
            &mark_label(row, file.calibration.stops),
        );
    }
    if let Some((px_per_mm, bar_mm)) = scale {
        p.scale_bar(bar_mm * px_per_mm, &format!("residual {bar_mm} mm"));
    }
    p.finish("targets in plan view, vehicle frame")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_phi_follow_the_conventions() {
        let (t, p) = theta_phi_deg(&Vector3::new(0.0, 1.0, 0.0));
        assert!((t - 90.0).abs() < 1e-12 && (p - 90.0).abs() < 1e-12);
        let (t, p) = theta_phi_deg(&Vector3::new(1.0, -1.0, 2f64.sqrt()));
        assert!((t - 45.0).abs() < 1e-9 && (p - 315.0).abs() < 1e-9);
        assert!(theta_phi_deg(&Vector3::zeros()).0.is_nan());
    }

    #[test]
    fn phi_is_unwrapped_across_zero() {
        let (v, lo, hi) = unwrap_phi(&[350.0, 10.0]);
        assert_eq!((lo, hi), (-180.0, 180.0));
        assert_eq!(v, vec![-10.0, 10.0]);
        let (v, lo, _) = unwrap_phi(&[90.0, 270.0]);
        assert_eq!((v, lo), (vec![90.0, 270.0], 0.0));
    }
}
