//! The reduced targets file (CSV), written by `onesite survey` and read by the calibration:
//!
//! ```text
//! # ... header lines stating the inputs, the reduction and its approximations
//! id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup
//! T01,-1715012.3456,4998871.2345,3570123.4567,34.2500123456,108.9300123456,406.2345,A
//! ```
//!
//! ECEF to 0.1 mm, latitude and longitude to 1e-10 deg (about 0.01 mm), height to 0.1 mm.
//! When read back, ECEF is the position; `lat_deg`, `lon_deg`, `h_m` and `setup` are optional.

use std::fmt::Write as _;
use std::path::Path;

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
}

/// The whole output file as text: `notes` as `#` lines, the header row, one row per target.
pub fn format_targets_csv(notes: &[String], targets: &[SurveyedTarget]) -> String {
    let mut s = String::new();
    for n in notes {
        let _ = writeln!(s, "# {n}");
    }
    s.push_str("id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup\n");
    for t in targets {
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{:.4},{:.10},{:.10},{:.4},{}",
            t.id,
            t.ecef.0.x,
            t.ecef.0.y,
            t.ecef.0.z,
            t.geodetic.lat_deg(),
            t.geodetic.lon_deg(),
            t.geodetic.h_m,
            t.setup
        );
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
        out.push(SurveyedTarget {
            id: record.get(id).unwrap_or("").to_string(),
            setup: setup.and_then(|c| record.get(c)).unwrap_or("").to_string(),
            ecef,
            geodetic: ecef.to_geodetic(),
        });
    }
    Ok(out)
}
