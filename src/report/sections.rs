//! The report's sections, each from the calibration file alone (and the previous one for the
//! change): mounting parameters with verdicts, targets, rejected clusters, change, inputs.

use nalgebra::{Matrix3, Rotation3, Vector3};
use onesite_core::GpsTime;

use super::html::{escape, note, num, para, section, table, Cell, NOT_RECORDED};
use super::plots::{target_in_l, theta_phi_deg};
use super::{Previous, Report};
use crate::calib::file::{wrap_deg, CalibrationFile};
use crate::calib::provenance::LISTED_CLUSTER_MIN_POINTS;

/// One pass/fail check of the calibration against the tolerances.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What is checked.
    pub what: String,
    /// Whether it is within the tolerance.
    pub pass: bool,
}

/// Every check of the file against `tol` (lever arm and boresight accuracy per axis, residual
/// RMS, targets used). A NaN fails.
pub fn checks(r: &Report<'_>) -> Vec<Check> {
    let (f, tol) = (r.file, &r.tolerances);
    let u = &f.uncertainty;
    let mut out = Vec::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        out.push(Check {
            what: format!("lever arm {axis} accuracy"),
            pass: u.lever_arm_sigma_m[k] <= tol.lever_arm_sigma_m,
        });
    }
    for (k, axis) in ["omega_x", "omega_y", "omega_z"].iter().enumerate() {
        out.push(Check {
            what: format!("boresight {axis} accuracy"),
            pass: u.boresight_sigma_deg[k] <= tol.boresight_sigma_deg,
        });
    }
    out.push(Check {
        what: "residual RMS".into(),
        pass: f.quality.residual_rms_m <= tol.residual_rms_m,
    });
    out.push(Check {
        what: "targets used".into(),
        pass: f.quality.targets_used >= tol.min_targets_used,
    });
    out
}

/// `[mounting]` with both sigmas and the verdicts, then the quality figures.
pub fn mounting(r: &Report<'_>) -> String {
    let (f, tol) = (r.file, &r.tolerances);
    let (m, u) = (&f.mounting, &f.uncertainty);
    let verdicts = checks(r);
    let mut rows = Vec::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        rows.push(vec![
            Cell::text(format!("lever arm {axis} (m)")),
            Cell::num(m.lever_arm_m[k], 4),
            Cell::num(1e3 * u.lever_arm_sigma_m[k], 2),
            Cell::num(1e3 * u.lever_arm_precision_m[k], 2),
            Cell::num(1e3 * tol.lever_arm_sigma_m, 2),
            Cell::verdict(verdicts[k].pass),
        ]);
    }
    for (k, axis) in ["omega_x", "omega_y", "omega_z"].iter().enumerate() {
        rows.push(vec![
            Cell::text(format!("boresight {axis} (deg)")),
            Cell::num(m.boresight_deg[k], 4),
            Cell::num(u.boresight_sigma_deg[k], 4),
            Cell::num(u.boresight_precision_deg[k], 4),
            Cell::num(tol.boresight_sigma_deg, 4),
            Cell::verdict(verdicts[3 + k].pass),
        ]);
    }
    let params = table(
        "mounting",
        &[
            "parameter",
            "value",
            "accuracy sigma (mm | deg)",
            "precision sigma (mm | deg)",
            "tolerance on accuracy",
            "verdict",
        ],
        &rows,
    );
    let q = &f.quality;
    let quality = table(
        "quality",
        &["quality", "value", "tolerance", "verdict"],
        &[
            vec![
                Cell::text("residual RMS (mm)"),
                Cell::num(1e3 * q.residual_rms_m, 2),
                Cell::num(1e3 * tol.residual_rms_m, 2),
                Cell::verdict(verdicts[6].pass),
            ],
            vec![
                Cell::text("targets used"),
                Cell::Num(q.targets_used.to_string()),
                Cell::Num(format!(">= {}", tol.min_targets_used)),
                Cell::verdict(verdicts[7].pass),
            ],
            vec![
                Cell::text("targets rejected as outliers"),
                Cell::Num(q.targets_rejected.to_string()),
                Cell::muted(""),
                Cell::muted(""),
            ],
            vec![
                Cell::text("sigma0 (a posteriori, unit weight)"),
                Cell::num(q.sigma0, 3),
                Cell::muted(""),
                Cell::muted(""),
            ],
            vec![
                Cell::text("POS alignment status (0 = full navigation)"),
                Cell::Num(q.pos_alignment.to_string()),
                Cell::muted(""),
                Cell::muted(""),
            ],
            vec![
                Cell::text("scanner PPS-locked throughout"),
                Cell::text(if q.pps_locked { "yes" } else { "no" }),
                Cell::muted(""),
                Cell::muted(""),
            ],
            vec![
                Cell::text("largest fraction of echoes not PPS-locked (%)"),
                Cell::num(100.0 * q.unlocked_echo_fraction, 3),
                Cell::muted(""),
                Cell::muted(""),
            ],
        ],
    );
    let explain = note(&format!(
        "x_v = r_v_from_l x_l + lever_arm, r_v_from_l = Rz(omega_z) Ry(omega_y) Rx(omega_x); \
         lever arm in the vehicle frame v (x forward, y right, z down). Accuracy includes the \
         POS's reported errors, precision is from the residuals only (one sigma). Tolerances: {}.",
        r.tolerance_source
    ));
    section(
        "mounting",
        "Mounting parameters",
        &format!("{params}{quality}{explain}"),
    )
}

/// `[[targets]]` as a table with (theta, phi) and the residual in mm.
pub fn targets(r: &Report<'_>) -> String {
    let f = r.file;
    if f.targets.is_empty() {
        return section("targets", "Targets", &para("No target rows in the file."));
    }
    let mut rows = Vec::new();
    let fine = f.targets.iter().any(|t| t.fine_step_deg.is_some());
    for t in &f.targets {
        let id = if t.id.is_empty() {
            Cell::muted("(unmatched)")
        } else {
            Cell::text(t.id.clone())
        };
        let (theta_phi, predicted) = match target_in_l(f, t) {
            Some((x_l, predicted)) => (theta_phi_deg(&x_l), predicted),
            None => ((f64::NAN, f64::NAN), false),
        };
        let angle = |v: f64| {
            if predicted {
                Cell::Html(format!(
                    r#"<span class="muted">{}</span>"#,
                    escape(&num(v, 3))
                ))
            } else {
                Cell::num(v, 3)
            }
        };
        let detected = t.scanner_xyz_m.is_some();
        let measured = |v: f64, d: usize| {
            if detected {
                Cell::num(v, d)
            } else {
                Cell::muted("-")
            }
        };
        let (rx, ry, rz, rn) = match t.residual_m {
            Some(res) => {
                let v = 1e3 * Vector3::from(res);
                (
                    Cell::num(v.x, 2),
                    Cell::num(v.y, 2),
                    Cell::num(v.z, 2),
                    Cell::num(v.norm(), 2),
                )
            }
            None => (
                Cell::muted("-"),
                Cell::muted("-"),
                Cell::muted("-"),
                Cell::muted("-"),
            ),
        };
        let status = if t.used {
            Cell::Html(r#"<span class="pass">used</span>"#.into())
        } else {
            Cell::text(t.reason.clone())
        };
        let mut row = vec![
            id,
            Cell::Num(t.stop.to_string()),
            angle(theta_phi.0),
            angle(theta_phi.1),
            measured(t.range_m, 3),
            measured(t.incidence_deg, 1),
            measured(t.points as f64, 0),
        ];
        if fine {
            row.push(
                t.fine_step_deg
                    .map_or(Cell::muted("-"), |v| Cell::num(v, 4)),
            );
            row.push(
                t.coarse_points
                    .map_or(Cell::muted("-"), |n| Cell::Num(n.to_string())),
            );
        }
        row.extend([measured(1e3 * t.radius_m, 1), rx, ry, rz, rn, status]);
        rows.push(row);
    }
    let mut header = vec![
        "id",
        "stop",
        "theta (deg)",
        "phi (deg)",
        "range (m)",
        "incidence (deg)",
        "points",
    ];
    if fine {
        header.extend(["fine step (deg)", "coarse points"]);
    }
    header.extend([
        "radius (mm)",
        "residual x (mm)",
        "residual y (mm)",
        "residual z (mm)",
        "|residual| (mm)",
        "used, or why not",
    ]);
    let tab = table("targets", &header, &rows);
    let explain = note(
        "theta, phi: direction in the scanner frame l (theta from +z, phi from +x towards +y); \
         grey angles are where the survey and the solution put a target that was not detected. \
         Residual: surveyed minus transformed extracted centre, in the vehicle frame v. \
         Fine step: the zenith step of the target's fine window; coarse points: its points in \
         the coarse panorama (a stop scanned coarse + fine).",
    );
    section("targets", "Targets", &format!("{tab}{explain}"))
}

/// `[[rejected_clusters]]` with the failed test.
pub fn rejected(r: &Report<'_>) -> String {
    let f = r.file;
    if f.inputs.stops.is_empty() && f.rejected_clusters.is_empty() {
        return section(
            "rejected",
            "Rejected clusters",
            &para(&format!(
                "Rejected clusters: {NOT_RECORDED} (the calibration file predates them)."
            )),
        );
    }
    let small: u32 = f.inputs.stops.iter().map(|s| s.small_clusters).sum();
    let mut body = String::new();
    if f.rejected_clusters.is_empty() {
        body.push_str(&para(&format!(
            "No cluster of {LISTED_CLUSTER_MIN_POINTS} points or more was rejected."
        )));
    } else {
        let rows: Vec<Vec<Cell>> = f
            .rejected_clusters
            .iter()
            .map(|c| {
                let x = Vector3::from(c.centroid_l_m);
                let (theta, phi) = theta_phi_deg(&x);
                vec![
                    Cell::Num(c.stop.to_string()),
                    Cell::num(x.x, 3),
                    Cell::num(x.y, 3),
                    Cell::num(x.z, 3),
                    Cell::num(x.norm(), 3),
                    Cell::num(theta, 3),
                    Cell::num(phi, 3),
                    Cell::Num(c.points.to_string()),
                    Cell::text(c.test.clone()),
                    Cell::text(c.reason.clone()),
                ]
            })
            .collect();
        body.push_str(&table(
            "rejected",
            &[
                "stop",
                "x (m, l)",
                "y (m, l)",
                "z (m, l)",
                "range (m)",
                "theta (deg)",
                "phi (deg)",
                "points",
                "failed test",
                "numbers",
            ],
            &rows,
        ));
    }
    body.push_str(&note(&format!(
        "Clusters of echoes above the threshold that are not targets; {small} cluster(s) of \
         fewer than {LISTED_CLUSTER_MIN_POINTS} points (speckle) are counted, not listed."
    )));
    section("rejected", "Rejected clusters", &body)
}

/// The change from the previous calibration in `history/`.
pub fn change(r: &Report<'_>) -> String {
    let body = match &r.previous {
        None => para(&format!(
            "No earlier calibration found in {}.",
            r.history_dir.as_deref().unwrap_or("history/")
        )),
        Some(prev) => change_table(r.file, prev),
    };
    section("change", "Change since the previous calibration", &body)
}

fn rotation(f: &CalibrationFile) -> Rotation3<f64> {
    let m = &f.mounting.r_v_from_l;
    Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| m[i][j]))
}

fn change_table(cur: &CalibrationFile, prev: &Previous) -> String {
    let p = &prev.file;
    let (ca, pa) = (&cur.uncertainty, &p.uncertainty);
    let mut rows = Vec::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let d = cur.mounting.lever_arm_m[k] - p.mounting.lever_arm_m[k];
        let s = ca.lever_arm_sigma_m[k].hypot(pa.lever_arm_sigma_m[k]);
        rows.push(vec![
            Cell::text(format!("lever arm {axis}")),
            Cell::num(1e3 * p.mounting.lever_arm_m[k], 2),
            Cell::num(1e3 * cur.mounting.lever_arm_m[k], 2),
            Cell::num(1e3 * d, 2),
            Cell::text("mm"),
            Cell::num(d.abs() / s, 2),
        ]);
    }
    let dl = (cur.mounting.lever_arm() - p.mounting.lever_arm()).norm();
    rows.push(vec![
        Cell::text("lever arm, 3D distance"),
        Cell::muted(""),
        Cell::muted(""),
        Cell::num(1e3 * dl, 2),
        Cell::text("mm"),
        Cell::muted(""),
    ]);
    for (k, axis) in ["omega_x", "omega_y", "omega_z"].iter().enumerate() {
        let d = wrap_deg(cur.mounting.boresight_deg[k] - p.mounting.boresight_deg[k]);
        let s = ca.boresight_sigma_deg[k].hypot(pa.boresight_sigma_deg[k]);
        rows.push(vec![
            Cell::text(format!("boresight {axis}")),
            Cell::num(p.mounting.boresight_deg[k], 4),
            Cell::num(cur.mounting.boresight_deg[k], 4),
            Cell::num(d, 4),
            Cell::text("deg"),
            Cell::num(d.abs() / s, 2),
        ]);
    }
    let angle = (rotation(p).inverse() * rotation(cur)).angle().to_degrees();
    rows.push(vec![
        Cell::text("rotation between the two"),
        Cell::muted(""),
        Cell::muted(""),
        Cell::num(angle, 4),
        Cell::text("deg"),
        Cell::muted(""),
    ]);
    let tab = table(
        "change",
        &[
            "parameter",
            "previous",
            "this",
            "change",
            "unit",
            "change / combined accuracy sigma",
        ],
        &rows,
    );
    format!(
        "{}{tab}",
        para(&format!(
            "Previous: {} (created {}, {}).",
            prev.path, p.calibration.created, p.calibration.software
        ))
    )
}

/// GPS time as `week W, SOW s` and UTC.
fn gps_text(ns: i64) -> (String, String) {
    let t = GpsTime::from_ns(ns);
    let gps = format!("week {} {:.3} s", t.week(), t.sow_s());
    let (unix_s, nanos) = t.to_unix_utc();
    let utc = time::OffsetDateTime::from_unix_timestamp(unix_s)
        .ok()
        .and_then(|d| {
            d.format(time::macros::format_description!(
                "[year]-[month]-[day] [hour]:[minute]:[second]"
            ))
            .ok()
        })
        .map(|s| format!("{s}.{:03} UTC", nanos / 1_000_000))
        .unwrap_or_else(|| "n/a".into());
    (gps, utc)
}

/// `[inputs]`: software, files with size and SHA-256, stops with their GPS time and scanner,
/// the POS's identity.
pub fn inputs(r: &Report<'_>) -> String {
    let f = r.file;
    let c = &f.calibration;
    let about = table(
        "about",
        &["", ""],
        &[
            vec![
                Cell::text("calibration file"),
                Cell::text(r.file_name.clone()),
            ],
            vec![Cell::text("site"), Cell::text(c.site.clone())],
            vec![Cell::text("created"), Cell::text(c.created.clone())],
            vec![Cell::text("method"), Cell::text(c.method.clone())],
            vec![Cell::text("computed by"), Cell::text(c.software.clone())],
            vec![
                Cell::text("report made by"),
                Cell::text(crate::calib::SOFTWARE),
            ],
            vec![
                Cell::text("POS identity (Group 99)"),
                match &f.inputs.pos_identity {
                    Some(s) => Cell::text(s.clone()),
                    None => Cell::muted(NOT_RECORDED),
                },
            ],
        ],
    );
    let files = if f.inputs.files.is_empty() {
        para(&format!("Input files: {NOT_RECORDED}."))
    } else {
        let rows: Vec<Vec<Cell>> = f
            .inputs
            .files
            .iter()
            .map(|i| {
                vec![
                    Cell::text(i.role.clone()),
                    Cell::text(i.path.clone()),
                    Cell::Num(i.bytes.to_string()),
                    Cell::Html(format!("<code>{}</code>", escape(&i.sha256))),
                ]
            })
            .collect();
        table("files", &["role", "file", "bytes", "SHA-256"], &rows)
    };
    let stops = if f.inputs.stops.is_empty() {
        para(&format!("Stops: {NOT_RECORDED}."))
    } else {
        let rows: Vec<Vec<Cell>> = f
            .inputs
            .stops
            .iter()
            .map(|s| {
                let (g0, u0) = gps_text(s.start_gps_ns);
                let (g1, _) = gps_text(s.end_gps_ns);
                vec![
                    Cell::Num(s.stop.to_string()),
                    Cell::text(g0),
                    Cell::text(g1),
                    Cell::text(u0),
                    // In i128: the file's numbers are not checked against each other.
                    Cell::num(
                        (i128::from(s.end_gps_ns) - i128::from(s.start_gps_ns)) as f64 * 1e-9,
                        3,
                    ),
                    Cell::Num(s.nav_records.to_string()),
                    Cell::Num(s.echoes_seen.to_string()),
                    Cell::Num(s.echoes_kept.to_string()),
                    match &s.scanner {
                        Some(id) => Cell::text(id.clone()),
                        None => Cell::muted(NOT_RECORDED),
                    },
                ]
            })
            .collect();
        table(
            "stops",
            &[
                "stop",
                "first echo (GPS)",
                "last echo (GPS)",
                "first echo (UTC)",
                "duration (s)",
                "POS records",
                "echoes",
                "above threshold",
                "scanner",
            ],
            &rows,
        )
    };
    section("inputs", "Inputs", &format!("{about}{files}{stops}"))
}
