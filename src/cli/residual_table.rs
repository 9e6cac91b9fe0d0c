//! The per-point residual table of `onesite fit` and `onesite calibrate`: one row per point
//! (target), its residual vector and norm, and whether it was used or why not. Columns that
//! no row fills are left out.

use std::fmt::Write as _;

/// One row of the table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Row {
    /// Point or target id ("" for an extracted target matched to none).
    pub id: String,
    /// Stop index (calibrate).
    pub stop: Option<usize>,
    /// Range from the scanner, m.
    pub range_m: Option<f64>,
    /// Incidence angle, deg.
    pub incidence_deg: Option<f64>,
    /// Points in the target's cluster.
    pub points: Option<usize>,
    /// Residual vector (surveyed or `to` minus fitted), m.
    pub residual_m: Option<[f64; 3]>,
    /// Outlier test statistic.
    pub statistic: Option<f64>,
    /// Whether it is in the solution.
    pub used: bool,
    /// Why not, when not used.
    pub reason: String,
}

/// The table: a title line, a header, one line per row.
pub fn format(title: &str, rows: &[Row]) -> String {
    let any = |f: fn(&Row) -> bool| rows.iter().any(f);
    let stop = any(|r| r.stop.is_some());
    let range = any(|r| r.range_m.is_some());
    let incidence = any(|r| r.incidence_deg.is_some());
    let points = any(|r| r.points.is_some());
    let statistic = any(|r| r.statistic.is_some());
    let width = rows
        .iter()
        .map(|r| id_text(r).len())
        .max()
        .unwrap_or(2)
        .max(12);
    let mut o = String::new();
    let _ = writeln!(o, "{title}");
    let mut header = format!("  {:<width$}", "id");
    if stop {
        header.push_str(" stop");
    }
    if range {
        header.push_str(&format!(" {:>8}", "range_m"));
    }
    if incidence {
        header.push_str(&format!(" {:>9}", "incid_deg"));
    }
    if points {
        header.push_str(&format!(" {:>7}", "points"));
    }
    header.push_str(&format!(
        " {:>9} {:>9} {:>9} {:>9}",
        "dx_m", "dy_m", "dz_m", "|v|_m"
    ));
    if statistic {
        header.push_str(&format!(" {:>8}", "T"));
    }
    header.push_str("  used");
    let _ = writeln!(o, "{header}");
    let blank = |w: usize| format!(" {:>w$}", "-");
    for r in rows {
        let mut line = format!("  {:<width$}", id_text(r));
        if stop {
            line.push_str(&r.stop.map_or_else(|| blank(4), |s| format!(" {s:>4}")));
        }
        if range {
            line.push_str(&r.range_m.map_or_else(|| blank(8), |v| format!(" {v:>8.3}")));
        }
        if incidence {
            line.push_str(
                &r.incidence_deg
                    .map_or_else(|| blank(9), |v| format!(" {v:>9.2}")),
            );
        }
        if points {
            line.push_str(&r.points.map_or_else(|| blank(7), |v| format!(" {v:>7}")));
        }
        match r.residual_m {
            Some([x, y, z]) => {
                let n = (x * x + y * y + z * z).sqrt();
                line.push_str(&format!(" {x:+9.5} {y:+9.5} {z:+9.5} {n:9.5}"));
            }
            None => (0..4).for_each(|_| line.push_str(&blank(9))),
        }
        if statistic {
            line.push_str(
                &r.statistic
                    .map_or_else(|| blank(8), |v| format!(" {v:8.2}")),
            );
        }
        if r.used {
            line.push_str("  yes");
        } else if r.reason.is_empty() {
            line.push_str("  no");
        } else {
            line.push_str(&format!("  no: {}", r.reason));
        }
        let _ = writeln!(o, "{line}");
    }
    o
}

/// The rows of every target of a calibration (surveyed, detected or both, per stop).
pub fn calibration_rows(c: &crate::calib::Calibration) -> Vec<Row> {
    c.targets
        .iter()
        .map(|t| {
            let detected = t.scanner_xyz_m.is_some();
            Row {
                id: t.id.clone(),
                stop: Some(t.stop),
                range_m: detected.then_some(t.range_m),
                incidence_deg: detected.then(|| t.incidence_rad.to_degrees()),
                points: Some(t.points),
                residual_m: t.residual_m.map(Into::into),
                statistic: None,
                used: t.used,
                reason: t.reason.clone(),
            }
        })
        .collect()
}

fn id_text(r: &Row) -> &str {
    if r.id.is_empty() {
        "(unmatched)"
    } else {
        &r.id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_follow_the_rows_and_reasons_are_shown() {
        let rows = [
            Row {
                id: "T1".into(),
                stop: Some(0),
                range_m: Some(7.25),
                incidence_deg: Some(12.5),
                points: Some(312),
                residual_m: Some([0.003, -0.004, 0.0]),
                used: true,
                ..Row::default()
            },
            Row {
                id: "T2".into(),
                stop: Some(0),
                used: false,
                reason: "not detected".into(),
                ..Row::default()
            },
        ];
        let t = format("targets:", &rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4, "{t}");
        assert!(
            lines[1].contains("range_m") && !lines[1].contains(" T "),
            "{t}"
        );
        assert!(
            lines[2].contains("7.250") && lines[2].contains("0.00500"),
            "{t}"
        );
        assert!(lines[2].ends_with("yes"), "{t}");
        assert!(lines[3].ends_with("no: not detected"), "{t}");
    }
}
