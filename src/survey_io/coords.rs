//! Coordinate files (CSV): one point per row, as total stations and GNSS controllers export
//! them and as `onesite survey` writes them.
//!
//! ```text
//! # crs = "EPSG:32633"          optional frame directives, as in the station file
//! # height = "orthometric"
//! # geoid_undulation_m = 45.9
//! id,e_m,n_m,h_m
//! T01,601234.5678,5340123.4567,180.123
//! ```
//!
//! Columns: `id`, then a position as ECEF `x_m,y_m,z_m`, WGS-84 `lat_deg,lon_deg,h_m`, or grid
//! `e_m,n_m,h_m` (needs a `crs`); ECEF wins, then geodetic, then grid, so the file written by
//! `onesite survey` reads back by its ECEF columns. `sigma_m` is optional; other columns are
//! ignored. The directives are `#` lines holding `key = value` for the keys of
//! [`super::frame`]; without them the file's points are WGS-84 with ellipsoidal heights, or in
//! the frame of the file that names this one.

use std::path::{Path, PathBuf};

use onesite_core::crs::InputFrame;
use onesite_core::geodesy::Ecef;
use serde::Deserialize;

use super::frame::{line_of_key, FrameKeys, HeightToml, HelmertToml};
use super::SurveyFileError;

/// The directive keys.
const DIRECTIVES: [&str; 5] = [
    "crs",
    "height",
    "geoid_undulation_m",
    "geoid_grid",
    "helmert",
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DirectivesToml {
    crs: Option<String>,
    height: Option<HeightToml>,
    geoid_undulation_m: Option<f64>,
    geoid_grid: Option<PathBuf>,
    helmert: Option<HelmertToml>,
}

/// The position columns a row filled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RowPosition {
    /// `x_m, y_m, z_m`, m.
    pub ecef_m: Option<[f64; 3]>,
    /// `lat_deg, lon_deg, h_m`.
    pub geodetic: Option<[f64; 3]>,
    /// `e_m, n_m, h_m`, m.
    pub grid_m: Option<[f64; 3]>,
}

/// One row of a coordinate file.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateRow {
    /// Line in the file, 1-based.
    pub line: usize,
    /// Point id.
    pub id: String,
    /// The position columns given.
    pub position: RowPosition,
    /// `sigma_m`, when given.
    pub sigma_m: Option<f64>,
}

/// A coordinate file read.
#[derive(Debug, Clone)]
pub struct CoordinateFile {
    /// The file.
    pub path: PathBuf,
    /// The frame of its points.
    pub frame: InputFrame,
    /// Whether the file stated its frame itself (directives).
    pub own_frame: bool,
    /// The rows, in file order.
    pub rows: Vec<CoordinateRow>,
}

/// The frame directives of a coordinate file's text (`#` lines holding `key = value`).
pub fn directives(text: &str, path: &Path) -> Result<FrameKeys, SurveyFileError> {
    let mut toml_text = String::new();
    for line in text.lines() {
        let Some(body) = line.trim_start().strip_prefix('#') else {
            toml_text.push('\n');
            continue;
        };
        let body = body.trim();
        let is_directive = DIRECTIVES.iter().any(|k| {
            body.strip_prefix(k)
                .is_some_and(|r| r.trim_start().starts_with('='))
        });
        if is_directive {
            toml_text.push_str(&quote_bare(body));
        }
        toml_text.push('\n');
    }
    let d: DirectivesToml = toml::from_str(&toml_text).map_err(|e| SurveyFileError::Toml {
        path: path.to_path_buf(),
        line: e
            .span()
            .map_or(0, |s| super::line_of_offset(&toml_text, s.start)),
        message: e.message().trim().to_string(),
    })?;
    Ok(FrameKeys {
        crs: d.crs,
        height: d.height,
        geoid_undulation_m: d.geoid_undulation_m,
        geoid_grid: d.geoid_grid,
        helmert: d.helmert,
    })
}

/// `crs = EPSG:32633` (a bare text value of a string key) as TOML: `crs = "EPSG:32633"`.
fn quote_bare(body: &str) -> String {
    let Some((key, value)) = body.split_once('=') else {
        return body.to_string();
    };
    let v = value.trim();
    let string_key = matches!(key.trim(), "crs" | "height" | "geoid_grid");
    if string_key && !v.starts_with(['"', '\'']) && !v.is_empty() {
        format!("{} = {}", key.trim(), basic_string(v))
    } else {
        body.to_string()
    }
}

/// `v` as a TOML basic string (`"..."`, with `"`, backslash and control characters escaped).
/// Written here rather than by `toml::Value`'s display: its writer (`toml_write` 0.1.2, and
/// `toml_writer` 1.1.1 alike) counts a run of quotes in a `u8`, so a value with 256 `'` in a
/// row overflowed (a panic with overflow checks; found by the `file_coordinates` fuzz target).
fn basic_string(v: &str) -> String {
    let mut s = String::with_capacity(v.len() + 2);
    s.push('"');
    for c in v.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '\t' => s.push(c),
            c if c < ' ' || c == '\u{7f}' => s.push_str(&format!("\\u{:04X}", u32::from(c))),
            c => s.push(c),
        }
    }
    s.push('"');
    s
}

/// Parses a coordinate file's text; `path` names it in errors and anchors a `geoid_grid`.
/// `inherited` is the frame of the file that names this one, used when this file states none.
pub fn parse_coordinate_csv(
    text: &str,
    path: &Path,
    inherited: Option<&InputFrame>,
) -> Result<CoordinateFile, SurveyFileError> {
    let keys = directives(text, path)?;
    let own_frame = !keys.is_empty();
    let frame = if own_frame {
        let folder = path.parent().unwrap_or(Path::new(""));
        keys.resolve(folder)
            .map_err(|e| SurveyFileError::Malformed {
                path: path.to_path_buf(),
                line: line_of_key(text, e.key),
                message: format!("`{}`: {}", e.key, e.message),
            })?
    } else {
        inherited.cloned().unwrap_or_default()
    };
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let pos_line = |p: Option<&csv::Position>| p.map_or(0, |p| p.line() as usize);
    let malformed = |e: csv::Error| SurveyFileError::Malformed {
        path: path.to_path_buf(),
        line: pos_line(e.position()),
        message: match e.kind() {
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => format!("{len} fields where the header has {expected_len}"),
            _ => e.to_string(),
        },
    };
    let header = reader.headers().map_err(malformed)?.clone();
    let header_line = pos_line(header.position());
    for (i, name) in header.iter().enumerate() {
        if header.iter().take(i).any(|n| n == name) {
            return Err(SurveyFileError::Header {
                path: path.to_path_buf(),
                line: header_line,
                field: name.into(),
                message: "column given twice".into(),
            });
        }
    }
    let col = |name: &str| header.iter().position(|n| n == name);
    let id = col("id").ok_or_else(|| SurveyFileError::Header {
        path: path.to_path_buf(),
        line: header_line,
        field: "id".into(),
        message: "missing column".into(),
    })?;
    let triple = |names: [&str; 3]| -> Option<[usize; 3]> {
        Some([col(names[0])?, col(names[1])?, col(names[2])?])
    };
    let ecef_cols = triple(["x_m", "y_m", "z_m"]);
    let geo_cols = triple(["lat_deg", "lon_deg", "h_m"]);
    let grid_cols = triple(["e_m", "n_m", "h_m"]);
    if ecef_cols.is_none() && geo_cols.is_none() && grid_cols.is_none() {
        return Err(SurveyFileError::Header {
            path: path.to_path_buf(),
            line: header_line,
            field: "x_m".into(),
            message: "no position columns: give x_m,y_m,z_m or lat_deg,lon_deg,h_m or \
                      e_m,n_m,h_m"
                .into(),
        });
    }
    if grid_cols.is_some() && frame.crs.is_none() && ecef_cols.is_none() && geo_cols.is_none() {
        return Err(SurveyFileError::Header {
            path: path.to_path_buf(),
            line: header_line,
            field: "e_m".into(),
            message: "grid columns need a `# crs = \"EPSG:...\"` line in the file".into(),
        });
    }
    let sigma = col("sigma_m");
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(malformed)?;
        let line = pos_line(record.position());
        let row_err = |c: usize, value: &str, message: &str| SurveyFileError::Row {
            path: path.to_path_buf(),
            line,
            field: header[c].to_string(),
            value: value.to_string(),
            message: message.to_string(),
        };
        let number = |c: usize| -> Result<Option<f64>, SurveyFileError> {
            let s = record.get(c).unwrap_or("");
            if s.is_empty() {
                return Ok(None);
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                Ok(_) => Err(row_err(c, s, "not a finite number")),
                Err(_) => Err(row_err(c, s, "not a number")),
            }
        };
        let read = |cols: Option<[usize; 3]>| -> Result<Option<[f64; 3]>, SurveyFileError> {
            let Some(c) = cols else { return Ok(None) };
            Ok(match (number(c[0])?, number(c[1])?, number(c[2])?) {
                (Some(a), Some(b), Some(h)) => Some([a, b, h]),
                _ => None,
            })
        };
        let id_text = record.get(id).unwrap_or("");
        if id_text.is_empty() {
            return Err(row_err(id, "", "missing value"));
        }
        let position = RowPosition {
            ecef_m: read(ecef_cols)?,
            geodetic: read(geo_cols)?,
            grid_m: read(grid_cols)?,
        };
        rows.push(CoordinateRow {
            line,
            id: id_text.to_string(),
            position,
            sigma_m: match sigma {
                Some(c) => number(c)?,
                None => None,
            },
        });
    }
    Ok(CoordinateFile {
        path: path.to_path_buf(),
        frame,
        own_frame,
        rows,
    })
}

impl CoordinateFile {
    /// The ECEF position of a row: ECEF columns, else geodetic, else grid, through the file's
    /// frame. `Ok(None)` when no set of columns is complete.
    pub fn ecef_of(&self, row: &CoordinateRow) -> Result<Option<Ecef>, SurveyFileError> {
        let p = &row.position;
        let err = |source| SurveyFileError::Point {
            path: self.path.clone(),
            line: row.line,
            id: row.id.clone(),
            source,
        };
        if let Some([x, y, z]) = p.ecef_m {
            return Ok(Some(Ecef::new(x, y, z)));
        }
        if let Some([lat, lon, h]) = p.geodetic {
            if !(-90.0..=90.0).contains(&lat) {
                return Err(SurveyFileError::Row {
                    path: self.path.clone(),
                    line: row.line,
                    field: "lat_deg".into(),
                    value: lat.to_string(),
                    message: "outside [-90, 90] deg".into(),
                });
            }
            let g = self.frame.geodetic_of_latlon(lat, lon, h).map_err(err)?;
            return Ok(Some(g.to_ecef()));
        }
        if let Some([e, n, h]) = p.grid_m {
            let g = self.frame.geodetic_of_grid(e, n, h).map_err(err)?;
            return Ok(Some(g.to_ecef()));
        }
        Ok(None)
    }
}
