//! The demo's summary: the solved mounting next to the simulator's truth.

use std::fmt::Write;

use nalgebra::{Rotation3, Vector3};

use crate::calib::Calibration;
use crate::daemon::run::PhaseTime;

/// The mounting the simulator used.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    /// Lever arm, m.
    pub lever_arm_m: [f64; 3],
    /// Boresight angles, deg.
    pub boresight_deg: [f64; 3],
}

/// Smallest difference of two angles, deg, in (-180, 180].
fn angle_diff_deg(a: f64, b: f64) -> f64 {
    onesite_core::rotation::wrap_pi((a - b).to_radians()).to_degrees()
}

/// A table of the solution, its sigmas and its error against the truth, plus the targets and
/// the phases.
pub fn summarise(cal: &Calibration, truth: &Truth, phases: &[PhaseTime]) -> String {
    let mut s = String::new();
    let acc = cal.accuracy_sigmas();
    let prec = cal.precision_sigmas();
    let _ = writeln!(
        s,
        "mounting parameter     solved        accuracy   precision  truth         error"
    );
    let names = ["lever arm x (m)", "lever arm y (m)", "lever arm z (m)"];
    for i in 0..3 {
        let v = cal.lever_arm_m[i];
        let t = truth.lever_arm_m[i];
        let _ = writeln!(
            s,
            "{:<22} {:>+12.5}  {:>9.5}  {:>9.5}  {:>+12.5}  {:>+9.2} mm",
            names[i],
            v,
            acc[i],
            prec[i],
            t,
            (v - t) * 1e3
        );
    }
    let names = ["omega x (deg)", "omega y (deg)", "omega z (deg)"];
    for i in 0..3 {
        let v = cal.angles_rad[i].to_degrees();
        let t = truth.boresight_deg[i];
        let _ = writeln!(
            s,
            "{:<22} {:>+12.5}  {:>9.5}  {:>9.5}  {:>+12.5}  {:>+9.4} deg",
            names[i],
            v,
            acc[i + 3].to_degrees(),
            prec[i + 3].to_degrees(),
            t,
            angle_diff_deg(v, t)
        );
    }
    let r_true = Rotation3::from_euler_angles(
        truth.boresight_deg[0].to_radians(),
        truth.boresight_deg[1].to_radians(),
        truth.boresight_deg[2].to_radians(),
    );
    let rot_err = (cal.r_v_from_l.inverse() * r_true).angle().to_degrees();
    let lever_err = (cal.lever_arm_m - Vector3::from(truth.lever_arm_m)).norm();
    let _ = writeln!(
        s,
        "error: lever arm {:.2} mm, rotation {:.4} deg; residual RMS {:.2} mm, sigma0 {:.2}",
        lever_err * 1e3,
        rot_err,
        cal.residual_rms_m * 1e3,
        cal.sigma0
    );
    let used: Vec<&str> = cal
        .targets
        .iter()
        .filter(|t| t.used)
        .map(|t| t.id.as_str())
        .collect();
    let _ = writeln!(s, "targets used ({}): {}", used.len(), used.join(" "));
    for t in cal.targets.iter().filter(|t| !t.used) {
        let id = if t.id.is_empty() {
            "(unmatched detection)"
        } else {
            &t.id
        };
        let _ = writeln!(s, "  not used: {id}: {}", t.reason);
    }
    if let Some(t) = cal.stop_scan_s {
        let windows = cal.stops.iter().map(|st| st.fine.len()).sum::<usize>();
        let _ = writeln!(
            s,
            "stop scanning time: {t:.1} s ({})",
            if windows > 0 {
                format!("coarse panorama + {windows} fine windows")
            } else {
                "one panorama".to_string()
            }
        );
    }
    let _ = writeln!(s, "{:<18} {:>11} {:>9}", "phase", "daemon s", "wall s");
    for p in phases {
        let _ = writeln!(s, "{:<18} {:>11.3} {:>9.3}", p.name, p.host_s, p.wall_s);
    }
    let host: f64 = phases.iter().map(|p| p.host_s).sum();
    let wall: f64 = phases.iter().map(|p| p.wall_s).sum();
    let _ = writeln!(s, "{:<18} {host:>11.3} {wall:>9.3}", "all");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_differences_wrap() {
        assert!((angle_diff_deg(179.0, -179.0) + 2.0).abs() < 1e-12);
        assert!((angle_diff_deg(-60.1, -60.2) - 0.1).abs() < 1e-9);
    }
}
