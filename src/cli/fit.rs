//! `onesite fit`: the rigid transformation `x_to = R x_from + t` between two corresponding point
//! sets (CSV `id,x,y,z` in metres), by the mounting-parameter solver of `onesite_core::solver`:
//! Horn start, weighted Gauss-Newton, Baarda data snooping, full covariance. Pairs by id, or
//! by geometry with `--match auto`.

use std::collections::{BTreeMap, HashMap};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use nalgebra::Vector3;
use onesite_core::solver::{
    match_points, solve, Correspondence, Fit, MatchOptions, PointPair, SolverOptions,
    SolverWarning, TestVariance,
};
use serde_json::json;

use super::residual_table::{self, Row};

/// How the rows of the two files are paired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MatchMode {
    /// Rows with the same id.
    Id,
    /// By geometry (rigid-invariant distances), ignoring the ids.
    Auto,
}

/// Arguments of `onesite fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Points in the source frame (e.g. the scanner frame l): CSV `id,x,y,z`, m, header row.
    #[arg(long, value_name = "FROM.csv")]
    pub from: PathBuf,
    /// The same points in the target frame (e.g. the vehicle frame v): CSV `id,x,y,z`, m.
    #[arg(long, value_name = "TO.csv")]
    pub to: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Pair rows by `id`, or find the pairing from the geometry (`auto`).
    #[arg(long = "match", value_enum, default_value = "id")]
    pub match_mode: MatchMode,
    /// A-priori standard deviation of each coordinate of the FROM points, mm.
    #[arg(long, default_value_t = 1.0)]
    pub sigma_from_mm: f64,
    /// A-priori standard deviation of each coordinate of the TO points, mm.
    #[arg(long, default_value_t = 1.0)]
    pub sigma_to_mm: f64,
    /// Significance level of the outlier test (Baarda data snooping, 3 dof per point).
    #[arg(long, default_value_t = 0.001)]
    pub alpha: f64,
    /// Do not remove outliers.
    #[arg(long)]
    pub no_snooping: bool,
    /// Test outliers against the variance factor estimated from the other points (F test)
    /// instead of the a-priori sigmas (chi-square): for when the sigmas are only a guess.
    #[arg(long)]
    pub estimated_variance: bool,
    /// Remove at most this many outliers.
    #[arg(long)]
    pub max_outliers: Option<usize>,
    /// With `--match auto`: distances agree within this, m.
    #[arg(long, default_value_t = 0.02)]
    pub match_tolerance_m: f64,
}

/// Runs `onesite fit`.
pub fn run(args: FitArgs) -> anyhow::Result<ExitCode> {
    for (name, v) in [
        ("--sigma-from-mm", args.sigma_from_mm),
        ("--sigma-to-mm", args.sigma_to_mm),
    ] {
        anyhow::ensure!(v.is_finite() && v >= 0.0, "{name} must be >= 0, got {v}");
    }
    let sigma_from_m = args.sigma_from_mm * 1e-3;
    let sigma_to_m = args.sigma_to_mm * 1e-3;
    anyhow::ensure!(
        sigma_from_m > 0.0 || sigma_to_m > 0.0,
        "--sigma-from-mm and --sigma-to-mm cannot both be 0"
    );
    for path in [&args.from, &args.to] {
        crate::sniff::expect_file(path, &[crate::sniff::FileKind::Csv], "a point file (CSV)")?;
    }
    let from = read_points(&args.from)?;
    let to = read_points(&args.to)?;
    let paired = pair_rows(&from, &to, &args)?;
    let pairs: Vec<PointPair> = paired
        .rows
        .iter()
        .map(|&(i, a)| {
            PointPair::isotropic(
                from[i].id.clone(),
                from[i].xyz,
                to[a].xyz,
                sigma_from_m,
                sigma_to_m,
            )
        })
        .collect();
    let options = SolverOptions {
        alpha: args.alpha,
        snooping: !args.no_snooping,
        test_variance: if args.estimated_variance {
            TestVariance::Estimated
        } else {
            TestVariance::APriori
        },
        max_outliers: args.max_outliers,
        ..SolverOptions::default()
    };
    let fit = solve(&pairs, &options).context("the rigid fit failed")?;
    let sigma_pair_m = sigma_from_m.hypot(sigma_to_m);
    let report = Report {
        fit: &fit,
        to_ids: paired
            .rows
            .iter()
            .map(|&(_, a)| to[a].id.as_str())
            .collect(),
        paired: &paired,
        sigma0_m: fit.sigma0 * sigma_pair_m,
    };
    let text = if args.json {
        let mut s = serde_json::to_string_pretty(&report.json())?;
        s.push('\n');
        s
    } else {
        report.text()
    };
    std::io::stdout()
        .lock()
        .write_all(text.as_bytes())
        .context("cannot write to standard output")?;
    Ok(ExitCode::SUCCESS)
}

/// One row of a point file.
#[derive(Debug, Clone, PartialEq)]
struct PointRow {
    id: String,
    xyz: Vector3<f64>,
    line: u64,
}

/// A point file that cannot be read, with the place.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
enum PointFileError {
    #[error("{file}: cannot read: {source}")]
    Open {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: {message}")]
    Csv {
        file: String,
        line: u64,
        message: String,
    },
    #[error("{file}:1: header has no column `{column}` (expected id,x,y,z)")]
    MissingColumn { file: String, column: &'static str },
    #[error("{file}:{line}: field `{field}`: cannot read `{value}` as a number of metres")]
    BadNumber {
        file: String,
        line: u64,
        field: &'static str,
        value: String,
    },
    #[error("{file}:{line}: field `{field}` is missing (row has {found} fields)")]
    MissingField {
        file: String,
        line: u64,
        field: &'static str,
        found: usize,
    },
    #[error("{file}:{line}: field `id` is empty")]
    EmptyId { file: String, line: u64 },
    #[error("{file}:{line}: id `{id}` already used on line {first_line}")]
    DuplicateId {
        file: String,
        line: u64,
        id: String,
        first_line: u64,
    },
    #[error("{file}: no data rows")]
    Empty { file: String },
}

/// Reads a CSV `id,x,y,z` (header row, columns found by name, extra columns ignored).
fn read_points(path: &Path) -> Result<Vec<PointRow>, PointFileError> {
    let file = path.display().to_string();
    let reader = std::fs::File::open(path).map_err(|source| PointFileError::Open {
        file: file.clone(),
        source,
    })?;
    let mut csv = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(reader);
    let csv_err = |e: csv::Error| PointFileError::Csv {
        file: file.clone(),
        line: e.position().map_or(0, |p| p.line()),
        message: e.to_string(),
    };
    let header = csv.headers().map_err(csv_err)?.clone();
    let column = |name: &'static str| {
        header
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name))
            .ok_or(PointFileError::MissingColumn {
                file: file.clone(),
                column: name,
            })
    };
    let cols = [column("id")?, column("x")?, column("y")?, column("z")?];
    let mut rows = Vec::new();
    let mut seen: HashMap<String, u64> = HashMap::new();
    for record in csv.records() {
        let record = record.map_err(csv_err)?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: usize, name: &'static str| {
            record.get(cols[k]).ok_or(PointFileError::MissingField {
                file: file.clone(),
                line,
                field: name,
                found: record.len(),
            })
        };
        let id = field(0, "id")?.to_string();
        if id.is_empty() {
            return Err(PointFileError::EmptyId {
                file: file.clone(),
                line,
            });
        }
        let mut xyz = Vector3::zeros();
        for (k, name) in [(1, "x"), (2, "y"), (3, "z")] {
            let text = field(k, name)?;
            xyz[k - 1] = text
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| PointFileError::BadNumber {
                    file: file.clone(),
                    line,
                    field: name,
                    value: text.to_string(),
                })?;
        }
        if let Some(&first_line) = seen.get(&id) {
            return Err(PointFileError::DuplicateId {
                file: file.clone(),
                line,
                id,
                first_line,
            });
        }
        seen.insert(id.clone(), line);
        rows.push(PointRow { id, xyz, line });
    }
    if rows.is_empty() {
        return Err(PointFileError::Empty { file });
    }
    Ok(rows)
}

/// How the rows were paired.
#[derive(Debug)]
struct Paired {
    /// `(row in from, row in to)`.
    rows: Vec<(usize, usize)>,
    /// Ids of either file left without a partner.
    unpaired_from: Vec<String>,
    unpaired_to: Vec<String>,
    /// The geometric match, with `--match auto`.
    auto: Option<Correspondence>,
}

fn pair_rows(from: &[PointRow], to: &[PointRow], args: &FitArgs) -> anyhow::Result<Paired> {
    let (rows, auto) = match args.match_mode {
        MatchMode::Id => {
            let index: HashMap<&str, usize> = to
                .iter()
                .enumerate()
                .map(|(a, r)| (r.id.as_str(), a))
                .collect();
            let rows = from
                .iter()
                .enumerate()
                .filter_map(|(i, r)| index.get(r.id.as_str()).map(|&a| (i, a)))
                .collect();
            (rows, None)
        }
        MatchMode::Auto => {
            let options = MatchOptions {
                tolerance_m: args.match_tolerance_m,
                ..MatchOptions::default()
            };
            let l: Vec<_> = from.iter().map(|r| r.xyz).collect();
            let v: Vec<_> = to.iter().map(|r| r.xyz).collect();
            let m = match_points(&l, &v, &options).context("automatic matching failed")?;
            (m.pairs.clone(), Some(m))
        }
    };
    let mut used_from = vec![false; from.len()];
    let mut used_to = vec![false; to.len()];
    for &(i, a) in &rows {
        used_from[i] = true;
        used_to[a] = true;
    }
    let left = |rows: &[PointRow], used: &[bool]| -> Vec<String> {
        rows.iter()
            .zip(used)
            .filter(|(_, u)| !**u)
            .map(|(r, _)| format!("{} (line {})", r.id, r.line))
            .collect()
    };
    Ok(Paired {
        unpaired_from: left(from, &used_from),
        unpaired_to: left(to, &used_to),
        rows,
        auto,
    })
}

/// Everything printed.
struct Report<'a> {
    fit: &'a Fit,
    to_ids: Vec<&'a str>,
    paired: &'a Paired,
    /// `sigma0 * sqrt(sigma_from^2 + sigma_to^2)`: a-posteriori standard deviation of one
    /// coordinate of a pair's residual, m.
    sigma0_m: f64,
}

fn warning_text(w: &SolverWarning) -> String {
    w.to_string()
}

impl Report<'_> {
    fn json(&self) -> serde_json::Value {
        let f = self.fit;
        let m = f.r_v_from_l.matrix();
        let q = f.quaternion();
        let s = f.sigmas();
        let mut residuals = BTreeMap::new();
        for p in &f.points {
            residuals.insert(
                p.id.clone(),
                json!({
                    "to_id": self.to_ids[p.index],
                    "residual_m": [p.residual_m.x, p.residual_m.y, p.residual_m.z],
                    "norm_m": p.residual_m.norm(),
                    "standardised": [p.standardised.x, p.standardised.y, p.standardised.z],
                    "test_statistic": p.statistic,
                    "redundancy": p.redundancy,
                    "used": p.used,
                }),
            );
        }
        let outliers: Vec<_> = f
            .outliers
            .iter()
            .map(|o| {
                json!({
                    "id": o.id,
                    "reason": o.reason(),
                    "test_statistic": o.statistic,
                    "critical_value": o.critical_value,
                    "dof": o.dof,
                    "alpha": o.alpha,
                    "residual_m": [o.residual_m.x, o.residual_m.y, o.residual_m.z],
                })
            })
            .collect();
        json!({
            "direction": "x_to = rotation * x_from + translation_m",
            "angles_convention": "rotation = Rz(z) Ry(y) Rx(x), angles_deg = [x, y, z]",
            "rotation": [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
            ],
            "quaternion_wxyz": [q.w, q.i, q.j, q.k],
            "angles_deg": f.angles_deg().as_slice(),
            "translation_m": f.lever_arm_m.as_slice(),
            "sigma_angles_deg": [s[3].to_degrees(), s[4].to_degrees(), s[5].to_degrees()],
            "sigma_translation_m": [s[0], s[1], s[2]],
            "residuals": residuals,
            "rms_m": f.rms_m,
            "sigma0_m": self.sigma0_m,
            "sigma0": f.sigma0,
            "dof": f.dof,
            "pairs": f.points.len(),
            "used": f.used_indices.len(),
            "outliers": outliers,
            "warnings": f.warnings.iter().map(warning_text).collect::<Vec<_>>(),
            "unpaired_from": self.paired.unpaired_from,
            "unpaired_to": self.paired.unpaired_to,
            "match": self.paired.auto.as_ref().map(|m| json!({
                "mode": "auto",
                "pairs": m.pairs.len(),
                "confidence": m.confidence,
                "second_best_pairs": m.second_best_matches,
                "rms_m": m.rms_m,
            })),
        })
    }

    fn text(&self) -> String {
        use std::fmt::Write as _;
        let f = self.fit;
        let m = f.r_v_from_l.matrix();
        let q = f.quaternion();
        let a = f.angles_deg();
        let s = f.sigmas();
        let mut o = String::new();
        let _ = writeln!(
            o,
            "x_to = R x_from + t from {} pairs ({} used, {} dof)",
            f.points.len(),
            f.used_indices.len(),
            f.dof
        );
        if let Some(am) = &self.paired.auto {
            let _ = writeln!(
                o,
                "pairing: automatic, {} pairs, confidence {:.2} (next different pairing explains {})",
                am.pairs.len(),
                am.confidence,
                am.second_best_matches
            );
        }
        let _ = writeln!(o, "rotation R:");
        for r in 0..3 {
            let _ = writeln!(
                o,
                "  [{:+.9} {:+.9} {:+.9}]",
                m[(r, 0)],
                m[(r, 1)],
                m[(r, 2)]
            );
        }
        let _ = writeln!(
            o,
            "quaternion (w, x, y, z): {:+.9} {:+.9} {:+.9} {:+.9}",
            q.w, q.i, q.j, q.k
        );
        let _ = writeln!(o, "angles, R = Rz(z) Ry(y) Rx(x), deg:");
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            let _ = writeln!(
                o,
                "  omega_{name} = {:+.6} +- {:.6}",
                a[k],
                s[3 + k].to_degrees()
            );
        }
        let _ = writeln!(o, "translation t, m:");
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            let _ = writeln!(o, "  {name} = {:+.5} +- {:.5}", f.lever_arm_m[k], s[k]);
        }
        let rows: Vec<Row> = f
            .points
            .iter()
            .map(|p| Row {
                id: p.id.clone(),
                residual_m: Some(p.residual_m.into()),
                statistic: Some(p.statistic),
                used: p.used,
                reason: if p.used {
                    String::new()
                } else {
                    "removed as an outlier".into()
                },
                ..Row::default()
            })
            .collect();
        o.push_str(&residual_table::format("residuals (to - fitted):", &rows));
        let _ = writeln!(o, "RMS 3D residual: {:.5} m", f.rms_m);
        let _ = writeln!(
            o,
            "sigma0: {:.5} m per coordinate (variance factor {:.3})",
            self.sigma0_m,
            f.sigma0 * f.sigma0
        );
        for out in &f.outliers {
            let _ = writeln!(o, "outlier {}: {}", out.id, out.reason());
        }
        for w in &f.warnings {
            let _ = writeln!(o, "warning: {}", warning_text(w));
        }
        for (which, ids) in [
            ("from", &self.paired.unpaired_from),
            ("to", &self.paired.unpaired_to),
        ] {
            if !ids.is_empty() {
                let _ = writeln!(o, "unpaired in {which}: {}", ids.join(", "));
            }
        }
        o
    }
}
