//! The reduced targets file (CSV), written by `onesite survey` and read by the calibration:
//!
//! ```text
//! # ... header lines stating the inputs, the reduction and its approximations
//! id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup
//! T01,-1715012.3456,4998871.2345,3570123.4567,34.2500123456,108.9300123456,406.2345,A
//! ```
//!
//! ECEF to 0.1 mm, latitude and longitude to 1e-10 deg (about 0.01 mm), height to 0.1 mm.
//! When the station file gave a `crs` or orthometric heights, the targets are also written
//! back in that frame, after `setup`:
//! - with a `crs`: `e_m,n_m` (grid, 0.1 mm) and, for ellipsoidal heights, `grid_h_m` (height
//!   above the CRS datum's ellipsoid);
//! - with orthometric heights: `H_m` (orthometric) and `N_m` (the geoid undulation used).
//!
//! When read back, ECEF is the position; `lat_deg`, `lon_deg`, `h_m`, `setup` and the frame
//! columns are optional.

use std::fmt::Write as _;
use std::path::Path;

use onesite_core::crs::{FramePoint, HeightKind, InputFrame};
use onesite_core::geodesy::{Ecef, Geodetic};

use super::SurveyFileError;

/// A target with its reduced coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyedTarget {
    /// Target id.
    pub id: String,
    /// The setup it was observed from (empty if unknown).
    pub setup: String,
    /// Position, WGS-84 ECEF, m.
    pub ecef: Ecef,
    /// Position, WGS-84 geodetic.
    pub geodetic: Geodetic,
    /// Position in the input frame (grid and/or orthometric height), when it is not WGS-84.
    pub frame: Option<FramePoint>,
}

/// The extra columns for targets written back in a frame.
fn frame_columns(grid: bool, orthometric: bool) -> &'static str {
    match (grid, orthometric) {
        (true, true) => ",e_m,n_m,H_m,N_m",
        (true, false) => ",e_m,n_m,grid_h_m",
        (false, true) => ",H_m,N_m",
        (false, false) => "",
    }
}

/// The header line (without `#`) naming the output's columns for a frame.
pub fn columns_note(frame: &InputFrame) -> String {
    let grid = frame.crs.is_some();
    let ortho = matches!(frame.height, HeightKind::Orthometric(_));
    let mut s = "columns: id, WGS-84 ECEF x_m y_m z_m, WGS-84 geodetic lat_deg lon_deg and \
                 ellipsoidal h_m, setup"
        .to_string();
    if grid {
        s.push_str(", grid e_m n_m in the input CRS");
        if !ortho {
            s.push_str(", grid_h_m ellipsoidal height on the CRS's datum");
        }
    }
    if ortho {
        s.push_str(", orthometric height H_m and the geoid undulation N_m used (h = H + N)");
    }
    s
}

/// `text` as one CSV field: quoted (inner quotes doubled) when it holds a comma, a quote or a
/// line break, or starts with `#` (which the readers take for a comment line).
fn csv_field(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) || text.starts_with('#') {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}

/// The whole output file as text: `notes` as `#` lines (a line break in a note, from a setup
/// name, becomes a space), the header row, one row per target (ids and setup names quoted as
/// CSV needs).
pub fn format_targets_csv(notes: &[String], targets: &[SurveyedTarget]) -> String {
    let mut s = String::new();
    for n in notes {
        let _ = writeln!(s, "# {}", n.replace(['\n', '\r'], " "));
    }
    let grid = targets
        .iter()
        .any(|t| t.frame.is_some_and(|f| f.en_m.is_some()));
    let ortho = targets
        .iter()
        .any(|t| t.frame.is_some_and(|f| f.undulation_m.is_some()));
    let _ = writeln!(
        s,
        "id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup{}",
        frame_columns(grid, ortho)
    );
    for t in targets {
        let _ = write!(
            s,
            "{},{:.4},{:.4},{:.4},{:.10},{:.10},{:.4},{}",
            csv_field(&t.id),
            t.ecef.0.x,
            t.ecef.0.y,
            t.ecef.0.z,
            t.geodetic.lat_deg(),
            t.geodetic.lon_deg(),
            t.geodetic.h_m,
            csv_field(&t.setup)
        );
        let f = t.frame.unwrap_or(FramePoint {
            en_m: None,
            h_m: f64::NAN,
            undulation_m: None,
        });
        if grid {
            match f.en_m {
                Some((e, n)) => {
                    let _ = write!(s, ",{e:.4},{n:.4}");
                }
                None => s.push_str(",,"),
            }
        }
        let cell = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:.4}"));
        if ortho {
            let _ = write!(
                s,
                ",{},{}",
                cell(f.undulation_m.map(|_| f.h_m)),
                cell(f.undulation_m)
            );
        } else if grid {
            let _ = write!(s, ",{}", cell(f.en_m.map(|_| f.h_m)));
        }
        s.push('\n');
    }
    s
}

/// Parses a targets file's text (as written by [`format_targets_csv`]); `path` names it in
/// errors. Needs the columns `id`, `x_m`, `y_m`, `z_m`; the geodetic columns are recomputed
/// from ECEF.
pub fn parse_targets_csv(text: &str, path: &Path) -> Result<Vec<SurveyedTarget>, SurveyFileError> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let row_err = |line: usize, field: &str, value: &str, message: String| SurveyFileError::Row {
        path: path.to_path_buf(),
        line,
        field: field.to_string(),
        value: value.to_string(),
        message,
    };
    let pos_line = |p: Option<&csv::Position>| p.map_or(0, |p| p.line() as usize);
    let malformed = |e: csv::Error| SurveyFileError::Malformed {
        path: path.to_path_buf(),
        line: pos_line(e.position()),
        message: e.to_string(),
    };
    let header = reader.headers().map_err(malformed)?.clone();
    for (i, name) in header.iter().enumerate() {
        if header.iter().take(i).any(|n| n == name) {
            return Err(SurveyFileError::Header {
                path: path.to_path_buf(),
                line: pos_line(header.position()),
                field: name.into(),
                message: "column given twice".into(),
            });
        }
    }
    let find = |name: &str| {
        header
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SurveyFileError::Header {
                path: path.to_path_buf(),
                line: pos_line(header.position()),
                field: name.to_string(),
                message: "missing column".into(),
            })
    };
    let (id, x, y, z) = (find("id")?, find("x_m")?, find("y_m")?, find("z_m")?);
    let setup = header.iter().position(|n| n == "setup");
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(malformed)?;
        let line = pos_line(record.position());
        let num = |col: usize| {
            let s = record.get(col).unwrap_or("");
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| row_err(line, &header[col], s, "not a finite number".into()))
        };
        let ecef = Ecef::new(num(x)?, num(y)?, num(z)?);
        let opt = |name: &str| -> Result<Option<f64>, SurveyFileError> {
            match header.iter().position(|n| n == name) {
                Some(c) if !record.get(c).unwrap_or("").is_empty() => num(c).map(Some),
                _ => Ok(None),
            }
        };
        let en = match (opt("e_m")?, opt("n_m")?) {
            (Some(e), Some(n)) => Some((e, n)),
            _ => None,
        };
        let (big_h, und, grid_h) = (opt("H_m")?, opt("N_m")?, opt("grid_h_m")?);
        let frame = match (en, big_h.or(grid_h)) {
            (None, None) => None,
            (en_m, h) => Some(FramePoint {
                en_m,
                h_m: h.unwrap_or(f64::NAN),
                undulation_m: und,
            }),
        };
        out.push(SurveyedTarget {
            id: record.get(id).unwrap_or("").to_string(),
            setup: setup.and_then(|c| record.get(c)).unwrap_or("").to_string(),
            ecef,
            geodetic: ecef.to_geodetic(),
            frame,
        });
    }
    Ok(out)
}
