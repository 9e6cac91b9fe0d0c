//! The file-level keys that say in which frame a file's points are given (station files, site
//! files, coordinate CSV files):
//!
//! ```toml
//! crs = "EPSG:32633"        # or a PROJ.4 string; points may then be { e_m, n_m, h_m }
//! height = "orthometric"    # or "ellipsoidal" (the default)
//! geoid_undulation_m = 45.9 # or geoid_grid = "file.gtx" (relative to the file)
//! helmert = { tx_m = 598.1, ty_m = 73.7, tz_m = 418.2, rx_arcsec = 0.202, ry_arcsec = 0.045,
//!             rz_arcsec = -2.455, ds_ppm = 6.7, convention = "position_vector" }  # optional
//! ```
//!
//! The mathematics is `onesite_core::crs`.

use std::path::{Path, PathBuf};

use onesite_core::crs::{
    Geoid, GeoidGrid, GridCrs, HeightKind, Helmert, InputFrame, RotationConvention,
};
use serde::{Deserialize, Serialize};

/// `height = ...`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeightToml {
    /// Above the ellipsoid (of the CRS's datum for grid points, WGS-84 otherwise).
    Ellipsoidal,
    /// Above the geoid.
    Orthometric,
}

/// `convention = ...` of a Helmert table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConventionToml {
    /// Position vector (EPSG 9606, PROJ's `+towgs84`).
    #[default]
    PositionVector,
    /// Coordinate frame (EPSG 9607).
    CoordinateFrame,
}

/// `helmert = { ... }`: seven parameters from the CRS's datum to WGS-84.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HelmertToml {
    /// Translation X, m.
    pub tx_m: f64,
    /// Translation Y, m.
    pub ty_m: f64,
    /// Translation Z, m.
    pub tz_m: f64,
    /// Rotation about X, arcsec.
    pub rx_arcsec: f64,
    /// Rotation about Y, arcsec.
    pub ry_arcsec: f64,
    /// Rotation about Z, arcsec.
    pub rz_arcsec: f64,
    /// Scale difference, ppm.
    pub ds_ppm: f64,
    /// Sign convention of the rotations.
    #[serde(default)]
    pub convention: ConventionToml,
}

impl HelmertToml {
    /// The core's parameters.
    pub fn to_core(&self) -> Helmert {
        Helmert {
            t_m: [self.tx_m, self.ty_m, self.tz_m],
            r_arcsec: [self.rx_arcsec, self.ry_arcsec, self.rz_arcsec],
            ds_ppm: self.ds_ppm,
            convention: match self.convention {
                ConventionToml::PositionVector => RotationConvention::PositionVector,
                ConventionToml::CoordinateFrame => RotationConvention::CoordinateFrame,
            },
        }
    }
}

/// The frame keys of one file, as read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameKeys {
    /// `crs`.
    pub crs: Option<String>,
    /// `height`.
    pub height: Option<HeightToml>,
    /// `geoid_undulation_m`.
    pub geoid_undulation_m: Option<f64>,
    /// `geoid_grid`, as written (relative to the file).
    pub geoid_grid: Option<PathBuf>,
    /// `helmert`.
    pub helmert: Option<HelmertToml>,
}

/// A frame key that cannot be used: the key and one sentence.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameKeyError {
    /// The key (`crs`, `height`, `geoid_grid`, ...).
    pub key: &'static str,
    /// What is wrong.
    pub message: String,
}

impl FrameKeys {
    /// Whether the file gave any frame key.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Resolves the keys; `folder` anchors a relative `geoid_grid`.
    pub fn resolve(&self, folder: &Path) -> Result<InputFrame, FrameKeyError> {
        let err = |key, message: String| FrameKeyError { key, message };
        if self.helmert.is_some() && self.crs.is_none() {
            return Err(err(
                "helmert",
                "a Helmert shift needs a `crs` whose datum it shifts".into(),
            ));
        }
        let crs = match &self.crs {
            Some(c) => Some(
                GridCrs::parse(c, self.helmert.as_ref().map(HelmertToml::to_core).as_ref())
                    .map_err(|e| err("crs", e.to_string()))?,
            ),
            None => None,
        };
        let height = match (
            self.height.unwrap_or(HeightToml::Ellipsoidal),
            self.geoid_undulation_m,
            &self.geoid_grid,
        ) {
            (HeightToml::Ellipsoidal, None, None) => HeightKind::Ellipsoidal,
            (HeightToml::Ellipsoidal, ..) => {
                return Err(err(
                    "height",
                    "a geoid is given but heights are ellipsoidal; add height = \
                     \"orthometric\" or drop the geoid key"
                        .into(),
                ))
            }
            (HeightToml::Orthometric, Some(n), None) => {
                if !n.is_finite() {
                    return Err(err(
                        "geoid_undulation_m",
                        format!("not a finite number ({n})"),
                    ));
                }
                HeightKind::Orthometric(Geoid::Constant { undulation_m: n })
            }
            (HeightToml::Orthometric, None, Some(file)) => {
                let path = folder.join(file);
                let bytes = read_gtx_bytes(&path).map_err(|e| {
                    err("geoid_grid", format!("cannot read {}: {e}", path.display()))
                })?;
                let grid = GeoidGrid::from_gtx(&bytes)
                    .map_err(|e| err("geoid_grid", format!("{}: {e}", path.display())))?;
                HeightKind::Orthometric(Geoid::Grid {
                    name: path.display().to_string(),
                    grid,
                })
            }
            (HeightToml::Orthometric, None, None) => {
                return Err(err(
                    "height",
                    "orthometric heights need geoid_undulation_m or geoid_grid".into(),
                ))
            }
            (HeightToml::Orthometric, Some(_), Some(_)) => {
                return Err(err(
                    "geoid_grid",
                    "give geoid_undulation_m or geoid_grid, not both".into(),
                ))
            }
        };
        Ok(InputFrame { crs, height })
    }
}

/// The 1-based line of the first `key = ...` line of a TOML or directive text (1 if none).
pub fn line_of_key(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            let l = l.trim_start().trim_start_matches('#').trim_start();
            l.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(1, |i| i + 1)
}

/// A GTX file's bytes: a regular file of at most [`GeoidGrid::MAX_GTX_BYTES`] (a device or a
/// FIFO named by mistake is refused, not read without end).
fn read_gtx_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    crate::regular_file::read(path, GeoidGrid::MAX_GTX_BYTES, "GTX grid")
}
