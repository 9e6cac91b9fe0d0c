//! The observations file (CSV): one total-station observation per row.
//!
//! ```text
//! # comment lines start with '#'
//! setup,id,hz_deg,zenith_deg,slant_m,target_height_m
//! A,T01,12.34567,91.2345,23.456,0.0
//! ```
//!
//! Columns (any order, header required, names exact):
//! - `id`: the target's name (unique over the whole survey);
//! - `hz_deg`: horizontal circle reading, deg, clockwise;
//! - `zenith_deg`: zenith angle, deg, face I (0 = up, 90 = horizontal);
//! - `slant_m`: slant distance, m; **or** `horiz_m`: a horizontal distance, m, accepted only
//!   under that column name (never both columns);
//! - `target_height_m` (optional, empty = 0): prism or signal height above the target, m;
//! - `setup` (optional): the name of the `[[setup]]` the row was observed from. Needed when the
//!   station file has several setups, unless the file is a setup's own `obs` file.
//!
//! Other columns are errors. Every error names the file, the line and the field.

use std::path::{Path, PathBuf};

use onesite_core::survey::{Distance, Observation};

use super::SurveyFileError;

/// One row of an observations file.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationRow {
    /// The file it came from.
    pub path: PathBuf,
    /// Its line in that file (1-based).
    pub line: usize,
    /// Target id.
    pub id: String,
    /// The `setup` column, when the file has one.
    pub setup: Option<String>,
    /// The observation, SI.
    pub observation: Observation,
}

struct Columns {
    id: usize,
    hz: usize,
    zenith: usize,
    distance: (usize, bool),
    target_height: Option<usize>,
    setup: Option<usize>,
}

const KNOWN: [&str; 7] = [
    "id",
    "hz_deg",
    "zenith_deg",
    "slant_m",
    "horiz_m",
    "target_height_m",
    "setup",
];

fn columns(
    header: &csv::StringRecord,
    path: &Path,
    line: usize,
) -> Result<Columns, SurveyFileError> {
    let err = |field: &str, message: String| SurveyFileError::Header {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        message,
    };
    for (i, name) in header.iter().enumerate() {
        if !KNOWN.contains(&name) {
            return Err(err(
                name,
                format!("unknown column (expected some of {})", KNOWN.join(", ")),
            ));
        }
        if header.iter().take(i).any(|n| n == name) {
            return Err(err(name, "column given twice".into()));
        }
    }
    let find = |name: &str| header.iter().position(|n| n == name);
    let need = |name: &str| find(name).ok_or_else(|| err(name, "missing column".into()));
    let distance = match (find("slant_m"), find("horiz_m")) {
        (Some(i), None) => (i, false),
        (None, Some(i)) => (i, true),
        (Some(_), Some(_)) => {
            return Err(err("slant_m", "give slant_m or horiz_m, not both".into()))
        }
        (None, None) => {
            return Err(err(
                "slant_m",
                "missing column (or horiz_m for horizontal distances)".into(),
            ))
        }
    };
    Ok(Columns {
        id: need("id")?,
        hz: need("hz_deg")?,
        zenith: need("zenith_deg")?,
        distance,
        target_height: find("target_height_m"),
        setup: find("setup"),
    })
}

/// Parses an observations file's text; `path` names it in errors.
pub fn parse_observations_csv(
    text: &str,
    path: &Path,
) -> Result<Vec<ObservationRow>, SurveyFileError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let csv_err = |e: csv::Error| {
        let line = e.position().map_or(0, |p| p.line() as usize);
        let message = match e.kind() {
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => format!("{len} fields where the header has {expected_len}"),
            _ => e.to_string(),
        };
        SurveyFileError::Malformed {
            path: path.to_path_buf(),
            line,
            message,
        }
    };
    let header = reader.headers().map_err(csv_err)?.clone();
    let header_line = header.position().map_or(1, |p| p.line() as usize);
    if header.is_empty() || header.iter().all(str::is_empty) {
        return Err(SurveyFileError::Header {
            path: path.to_path_buf(),
            line: header_line,
            field: String::new(),
            message: "no header row".into(),
        });
    }
    let cols = columns(&header, path, header_line)?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_err)?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let field_err = |col: usize, message: &str| SurveyFileError::Row {
            path: path.to_path_buf(),
            line,
            field: header.get(col).unwrap_or("").to_string(),
            value: record.get(col).unwrap_or("").to_string(),
            message: message.to_string(),
        };
        let number = |col: usize, default: Option<f64>| -> Result<f64, SurveyFileError> {
            let s = record.get(col).unwrap_or("");
            if s.is_empty() {
                return default.ok_or_else(|| field_err(col, "missing value"));
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(field_err(col, "not a finite number")),
                Err(_) => Err(field_err(col, "not a number")),
            }
        };
        let id = record.get(cols.id).unwrap_or("").to_string();
        if id.is_empty() {
            return Err(field_err(cols.id, "missing value"));
        }
        let setup = match cols.setup {
            Some(c) => {
                let s = record.get(c).unwrap_or("");
                if s.is_empty() {
                    return Err(field_err(c, "missing value"));
                }
                Some(s.to_string())
            }
            None => None,
        };
        let (dist_col, horizontal) = cols.distance;
        let d = number(dist_col, None)?;
        let observation = Observation {
            hz_rad: number(cols.hz, None)?.to_radians(),
            zenith_rad: number(cols.zenith, None)?.to_radians(),
            distance: if horizontal {
                Distance::HorizontalM(d)
            } else {
                Distance::SlantM(d)
            },
            target_height_m: match cols.target_height {
                Some(c) => number(c, Some(0.0))?,
                None => 0.0,
            },
        };
        rows.push(ObservationRow {
            path: path.to_path_buf(),
            line,
            id,
            setup,
            observation,
        });
    }
    Ok(rows)
}
