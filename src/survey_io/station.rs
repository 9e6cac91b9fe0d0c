//! The station file (TOML): one or more total-station setups.
//!
//! ```toml
//! [[setup]]
//! name = "A"                                     # unique
//! station = { lat_deg = 34.25, lon_deg = 108.93, h_m = 405.12 }   # or { x_m, y_m, z_m } ECEF
//! instrument_height_m = 1.563
//! backsight_azimuth_deg = 123.4567               # geodetic azimuth of the backsight, or:
//! # backsight = { lat_deg = ..., lon_deg = ..., h_m = ... }       # or { x_m, y_m, z_m }
//! backsight_hz_deg = 0.0                         # optional: circle reading on the backsight
//! deflection = { xi_arcsec = 3.2, eta_arcsec = -1.5 }             # optional
//! obs = "obs_a.csv"                              # optional: this setup's observation file,
//!                                                # relative to the station file
//! ```
//!
//! Unknown keys are errors. Every error names the file and the line of the setup.

use std::path::{Path, PathBuf};

use onesite_core::geodesy::{Ecef, Geodetic};
use onesite_core::survey::{Deflection, Orientation, Setup, SetupSpec};
use serde::Deserialize;
use toml::Spanned;

use super::{line_of_offset, SurveyFileError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StationFileToml {
    setup: Vec<Spanned<SetupToml>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SetupToml {
    name: String,
    station: PointToml,
    instrument_height_m: f64,
    #[serde(default)]
    backsight_azimuth_deg: Option<f64>,
    #[serde(default)]
    backsight: Option<PointToml>,
    #[serde(default)]
    backsight_hz_deg: f64,
    #[serde(default)]
    deflection: Option<DeflectionToml>,
    #[serde(default)]
    obs: Option<PathBuf>,
}

/// A control point: geodetic (deg, deg, ellipsoidal m) or ECEF (m), nothing mixed.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PointToml {
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
    h_m: Option<f64>,
    x_m: Option<f64>,
    y_m: Option<f64>,
    z_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DeflectionToml {
    xi_arcsec: f64,
    eta_arcsec: f64,
}

/// One setup of a station file, resolved.
#[derive(Debug, Clone)]
pub struct StationSetup {
    /// The resolved setup.
    pub setup: Setup,
    /// Line of the `[[setup]]` table in the station file.
    pub line: usize,
    /// This setup's own observation file (`obs = ...`), resolved against the station file's
    /// folder.
    pub obs: Option<PathBuf>,
}

impl PointToml {
    fn resolve(&self) -> Result<ControlPoint, String> {
        match (
            self.lat_deg,
            self.lon_deg,
            self.h_m,
            self.x_m,
            self.y_m,
            self.z_m,
        ) {
            (Some(lat), Some(lon), Some(h), None, None, None) => {
                Ok(ControlPoint::Geodetic(Geodetic::from_deg(lat, lon, h)))
            }
            (None, None, None, Some(x), Some(y), Some(z)) => {
                Ok(ControlPoint::Ecef(Ecef::new(x, y, z)))
            }
            _ => Err("give either lat_deg, lon_deg and h_m, or x_m, y_m and z_m".into()),
        }
    }
}

enum ControlPoint {
    Geodetic(Geodetic),
    Ecef(Ecef),
}

impl ControlPoint {
    fn geodetic(&self) -> Geodetic {
        match self {
            Self::Geodetic(g) => *g,
            Self::Ecef(e) => e.to_geodetic(),
        }
    }

    fn ecef(&self) -> Ecef {
        match self {
            Self::Geodetic(g) => g.to_ecef(),
            Self::Ecef(e) => *e,
        }
    }
}

/// The key whose value starts at byte `offset` (`key = value` on that line), if any.
fn key_before(text: &str, offset: usize) -> Option<&str> {
    let before = text.get(..offset)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let prefix = before[line_start..]
        .trim_end()
        .strip_suffix('=')?
        .trim_end();
    let key_start = prefix
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |i| i + 1);
    let key = &prefix[key_start..];
    (!key.is_empty()).then_some(key)
}

/// Parses a station file's text; `path` names it in errors and anchors relative `obs` paths.
pub fn parse_station_toml(text: &str, path: &Path) -> Result<Vec<StationSetup>, SurveyFileError> {
    let file: StationFileToml = toml::from_str(text).map_err(|e| {
        let start = e.span().map(|s| s.start);
        let message = e.message().trim();
        SurveyFileError::Toml {
            path: path.to_path_buf(),
            line: start.map_or(0, |s| line_of_offset(text, s)),
            message: match start.and_then(|s| key_before(text, s)) {
                Some(key) if !message.contains(&format!("`{key}`")) => {
                    format!("field `{key}`: {message}")
                }
                _ => message.to_string(),
            },
        }
    })?;
    if file.setup.is_empty() {
        return Err(SurveyFileError::Toml {
            path: path.to_path_buf(),
            line: 1,
            message: "no [[setup]] table".into(),
        });
    }
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut out: Vec<StationSetup> = Vec::with_capacity(file.setup.len());
    for spanned in &file.setup {
        let line = line_of_offset(text, spanned.span().start);
        let s = spanned.get_ref();
        let err = |field: &str, message: String| SurveyFileError::Setup {
            path: path.to_path_buf(),
            line,
            setup: s.name.clone(),
            field: field.to_string(),
            message,
        };
        if s.name.trim().is_empty() {
            return Err(err("name", "must not be empty".into()));
        }
        if let Some(other) = out.iter().find(|o| o.setup.name() == s.name) {
            return Err(err(
                "name",
                format!("already used by the setup at line {}", other.line),
            ));
        }
        let station = s.station.resolve().map_err(|m| err("station", m))?;
        let orientation = match (&s.backsight_azimuth_deg, &s.backsight) {
            (Some(az), None) => Orientation::BacksightAzimuth {
                azimuth_rad: az.to_radians(),
            },
            (None, Some(p)) => Orientation::BacksightPoint {
                point: p.resolve().map_err(|m| err("backsight", m))?.ecef(),
            },
            _ => {
                return Err(err(
                    "backsight",
                    "give exactly one of backsight_azimuth_deg and backsight".into(),
                ))
            }
        };
        let spec = SetupSpec {
            name: s.name.clone(),
            station: station.geodetic(),
            instrument_height_m: s.instrument_height_m,
            orientation,
            backsight_hz_rad: s.backsight_hz_deg.to_radians(),
            deflection: s
                .deflection
                .as_ref()
                .map(|d| Deflection::from_arcsec(d.xi_arcsec, d.eta_arcsec)),
        };
        let setup = Setup::new(spec).map_err(|source| SurveyFileError::SetupValue {
            path: path.to_path_buf(),
            line,
            setup: s.name.clone(),
            source,
        })?;
        out.push(StationSetup {
            setup,
            line,
            obs: s.obs.as_ref().map(|p| folder.join(p)),
        });
    }
    Ok(out)
}
