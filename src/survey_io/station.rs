//! The station file (TOML): one or more total-station setups.
//!
//! ```toml
//! crs = "EPSG:32633"          # optional: points may be grid { e_m, n_m, h_m } (see frame.rs)
//! height = "orthometric"      # optional, with geoid_undulation_m or geoid_grid
//! geoid_undulation_m = 45.9
//! control = "control.csv"     # optional: a coordinate file (coords.rs) for station_id etc.
//!
//! [[setup]]
//! name = "A"                                     # unique
//! station = { lat_deg = 34.25, lon_deg = 108.93, h_m = 405.12 }   # or { x_m, y_m, z_m } ECEF
//! # station = { e_m = 601234.5678, n_m = 5340123.4567, h_m = 180.123 }  # grid, with `crs`
//! # station_id = "CP1"                           # or a point of the `control` file
//! instrument_height_m = 1.563
//! backsight_azimuth_deg = 123.4567               # geodetic azimuth of the backsight, or:
//! # backsight = { lat_deg = ..., lon_deg = ..., h_m = ... }       # or { x_m, y_m, z_m }, grid
//! # backsight_id = "CP2"                         # or a point of the `control` file
//! # backsight_grid_bearing_deg = 42.1            # or a grid bearing in the `crs` (meridian
//! #                                              # convergence applied at the station)
//! backsight_hz_deg = 0.0                         # optional: circle reading on the backsight
//! deflection = { xi_arcsec = 3.2, eta_arcsec = -1.5 }             # optional
//! obs = "obs_a.csv"                              # optional: this setup's observation file,
//!                                                # relative to the station file
//! ```
//!
//! Heights `h_m` of geodetic and grid points follow `height` (ellipsoidal by default); ECEF
//! points are unaffected. Unknown keys are errors. Every error names the file and the line of
//! the setup (or of the file-level key).

use std::path::{Path, PathBuf};

use onesite_core::crs::InputFrame;
use onesite_core::geodesy::{Ecef, Geodetic};
use onesite_core::survey::{Deflection, Orientation, Setup, SetupSpec};
use serde::Deserialize;
use toml::Spanned;

use super::coords::{parse_coordinate_csv, CoordinateFile};
use super::frame::{line_of_key, FrameKeys, HeightToml, HelmertToml};
use super::{line_of_offset, SurveyFileError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StationFileToml {
    #[serde(default)]
    crs: Option<String>,
    #[serde(default)]
    height: Option<HeightToml>,
    #[serde(default)]
    geoid_undulation_m: Option<f64>,
    #[serde(default)]
    geoid_grid: Option<PathBuf>,
    #[serde(default)]
    helmert: Option<HelmertToml>,
    #[serde(default)]
    control: Option<PathBuf>,
    setup: Vec<Spanned<SetupToml>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SetupToml {
    name: String,
    #[serde(default)]
    station: Option<PointToml>,
    #[serde(default)]
    station_id: Option<String>,
    instrument_height_m: f64,
    #[serde(default)]
    backsight_azimuth_deg: Option<f64>,
    #[serde(default)]
    backsight: Option<PointToml>,
    #[serde(default)]
    backsight_id: Option<String>,
    #[serde(default)]
    backsight_grid_bearing_deg: Option<f64>,
    #[serde(default)]
    backsight_hz_deg: f64,
    #[serde(default)]
    deflection: Option<DeflectionToml>,
    #[serde(default)]
    obs: Option<PathBuf>,
}

/// A control point: geodetic (deg, deg, m), ECEF (m) or grid (m), nothing mixed.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PointToml {
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
    h_m: Option<f64>,
    x_m: Option<f64>,
    y_m: Option<f64>,
    z_m: Option<f64>,
    e_m: Option<f64>,
    n_m: Option<f64>,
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
    fn resolve(&self, frame: &InputFrame) -> Result<ControlPoint, String> {
        let geo = (self.lat_deg, self.lon_deg);
        let ecef = (self.x_m, self.y_m, self.z_m);
        let grid = (self.e_m, self.n_m);
        match (geo, self.h_m, ecef, grid) {
            ((Some(lat), Some(lon)), Some(h), (None, None, None), (None, None)) => {
                if !(-90.0..=90.0).contains(&lat) {
                    return Err(format!("latitude {lat} deg is outside [-90, 90] deg"));
                }
                frame
                    .geodetic_of_latlon(lat, lon, h)
                    .map(ControlPoint::Geodetic)
                    .map_err(|e| e.to_string())
            }
            ((None, None), None, (Some(x), Some(y), Some(z)), (None, None)) => {
                Ok(ControlPoint::Ecef(Ecef::new(x, y, z)))
            }
            ((None, None), Some(h), (None, None, None), (Some(e), Some(n))) => {
                if frame.crs.is_none() {
                    return Err("grid coordinates e_m, n_m need a file-level `crs`".into());
                }
                frame
                    .geodetic_of_grid(e, n, h)
                    .map(ControlPoint::Geodetic)
                    .map_err(|e| e.to_string())
            }
            _ => Err(
                "give either lat_deg, lon_deg and h_m, or x_m, y_m and z_m, or e_m, n_m \
                      and h_m (with a `crs`)"
                    .into(),
            ),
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
    // After the last character that cannot be in a bare key (it may be several bytes long).
    let key_start = prefix
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let key = &prefix[key_start..];
    (!key.is_empty()).then_some(key)
}

/// A station file read: its setups and the frame of its points.
#[derive(Debug, Clone)]
pub struct StationFile {
    /// The setups, in file order.
    pub setups: Vec<StationSetup>,
    /// The frame of the file's points (`crs`, `height`, geoid).
    pub frame: InputFrame,
    /// The `control` coordinate file, when given.
    pub control: Option<CoordinateFile>,
}

/// Parses a station file's text; `path` names it in errors and anchors relative `obs` paths.
pub fn parse_station_toml(text: &str, path: &Path) -> Result<Vec<StationSetup>, SurveyFileError> {
    parse_station_file(text, path).map(|f| f.setups)
}

/// Parses a station file's text, with its frame; reads the `geoid_grid` and `control` files it
/// names (relative to `path`).
pub fn parse_station_file(text: &str, path: &Path) -> Result<StationFile, SurveyFileError> {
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
    let keys = FrameKeys {
        crs: file.crs.clone(),
        height: file.height,
        geoid_undulation_m: file.geoid_undulation_m,
        geoid_grid: file.geoid_grid.clone(),
        helmert: file.helmert.clone(),
    };
    let frame = keys.resolve(folder).map_err(|e| SurveyFileError::Toml {
        path: path.to_path_buf(),
        line: line_of_key(text, e.key),
        message: format!("field `{}`: {}", e.key, e.message),
    })?;
    let control = match &file.control {
        Some(c) => {
            let cpath = folder.join(c);
            let ctext = super::read(&cpath)?;
            Some(parse_coordinate_csv(&ctext, &cpath, Some(&frame))?)
        }
        None => None,
    };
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
        let by_id = |field: &str, id: &str| -> Result<ControlPoint, SurveyFileError> {
            let Some(c) = &control else {
                return Err(err(
                    field,
                    "needs a file-level `control` coordinate file".into(),
                ));
            };
            let mut rows = c.rows.iter().filter(|r| r.id == id);
            let Some(row) = rows.next() else {
                return Err(err(
                    field,
                    format!("no point `{id}` in {}", c.path.display()),
                ));
            };
            // Two rows of one id: which is the point is not the file's to say silently.
            if let Some(again) = rows.next() {
                return Err(err(
                    field,
                    format!(
                        "point `{id}` is given twice in {}, at lines {} and {}",
                        c.path.display(),
                        row.line,
                        again.line
                    ),
                ));
            }
            match c.ecef_of(row)? {
                Some(e) => Ok(ControlPoint::Ecef(e)),
                None => Err(err(
                    field,
                    format!(
                        "point `{id}` at {}:{} has no complete coordinates",
                        c.path.display(),
                        row.line
                    ),
                )),
            }
        };
        let station = match (&s.station, &s.station_id) {
            (Some(p), None) => p.resolve(&frame).map_err(|m| err("station", m))?,
            (None, Some(id)) => by_id("station_id", id)?,
            _ => {
                return Err(err(
                    "station",
                    "give exactly one of station and station_id".into(),
                ))
            }
        };
        let grid_bearing = match s.backsight_grid_bearing_deg {
            Some(b) => {
                let Some(crs) = &frame.crs else {
                    return Err(err(
                        "backsight_grid_bearing_deg",
                        "a grid bearing needs a file-level `crs`".into(),
                    ));
                };
                let north = crs
                    .north_bearing_rad(&station.geodetic())
                    .map_err(|e| err("backsight_grid_bearing_deg", e.to_string()))?;
                Some(b.to_radians() - north)
            }
            None => None,
        };
        let orientation = match (
            &s.backsight_azimuth_deg,
            &s.backsight,
            &s.backsight_id,
            grid_bearing,
        ) {
            (Some(az), None, None, None) => Orientation::BacksightAzimuth {
                azimuth_rad: az.to_radians(),
            },
            (None, None, None, Some(azimuth_rad)) => Orientation::BacksightAzimuth { azimuth_rad },
            (None, Some(p), None, None) => Orientation::BacksightPoint {
                point: p.resolve(&frame).map_err(|m| err("backsight", m))?.ecef(),
            },
            (None, None, Some(id), None) => Orientation::BacksightPoint {
                point: by_id("backsight_id", id)?.ecef(),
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
    Ok(StationFile {
        setups: out,
        frame,
        control,
    })
}

#[cfg(test)]
mod tests {
    use super::key_before;

    #[test]
    fn the_key_before_a_value_is_found_after_multibyte_characters() {
        let text = "aé b = 1\néb = 2\nڌ = 3\n";
        let at = |v: &str| text.find(v).unwrap();
        assert_eq!(key_before(text, at("1")), Some("b"));
        assert_eq!(key_before(text, at("2")), Some("b"));
        assert_eq!(key_before(text, at("3")), None);
    }
}
