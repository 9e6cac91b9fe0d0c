//! The calibration site: surveyed target coordinates (ECEF, WGS-84) from a site file (TOML) or
//! from a coordinate CSV (the one `onesite survey` writes, `id,x_m,y_m,z_m,lat_deg,lon_deg,h_m`,
//! or a total station's `id,e_m,n_m,h_m` export with a `# crs = "EPSG:..."` line; see
//! `survey_io::coords`), and the site's target geometry and limits.
//!
//! A site file may give its targets in a grid and with orthometric heights through the frame
//! keys of `survey_io::frame` (`crs`, `height`, `geoid_undulation_m` / `geoid_grid`,
//! `helmert`); its `survey_csv` is read in that frame unless the CSV states its own.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use onesite_core::crs::InputFrame;
use serde::{Deserialize, Serialize};

use super::pipeline::check_extract_and_stop;
use super::provenance::Tolerances;
use super::stop::StopLimits;
use crate::extract::ExtractConfig;
use crate::survey_io::coords::parse_coordinate_csv;
use crate::survey_io::frame::{FrameKeys, HeightToml, HelmertToml};
use crate::survey_io::SurveyFileError;

/// Default standard deviation per coordinate of a surveyed target (m): total station, about
/// 1 mm (method.md).
pub const DEFAULT_SURVEY_SIGMA_M: f64 = 0.001;

/// A surveyed target.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyedTarget {
    /// Target id.
    pub id: String,
    /// Centre in ECEF (m).
    pub x_e_m: Vector3<f64>,
    /// Standard deviation per coordinate (m).
    pub sigma_m: f64,
}

/// Where a site file gives a target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteTarget {
    /// Target id.
    pub id: String,
    /// ECEF coordinates (m); or give `lat_deg`, `lon_deg`, `h_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ecef_m: Option<[f64; 3]>,
    /// Geodetic latitude (deg, WGS-84).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    /// Longitude (deg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
    /// Height (m): ellipsoidal, or orthometric with the site's `height = "orthometric"`;
    /// with `lat_deg`, `lon_deg` or with `e_m`, `n_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_m: Option<f64>,
    /// Grid easting (m) in the site's `crs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e_m: Option<f64>,
    /// Grid northing (m) in the site's `crs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_m: Option<f64>,
    /// Standard deviation per coordinate (m); the site's `survey_sigma_m` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<f64>,
}

/// A site file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteFile {
    /// Site name (written into the calibration file).
    pub name: String,
    /// Radius of the circular targets (m); overrides `extract.target_radius_m`.
    pub target_radius_m: f64,
    /// Default survey standard deviation per coordinate (m).
    #[serde(default = "default_sigma")]
    pub survey_sigma_m: f64,
    /// A survey CSV (relative to the site file) with the targets, instead of or beside
    /// `[[targets]]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survey_csv: Option<PathBuf>,
    /// Target extraction settings.
    #[serde(default)]
    pub extract: ExtractConfig,
    /// Limits of a usable stop.
    #[serde(default)]
    pub stop: StopLimits,
    /// The targets.
    #[serde(default)]
    pub targets: Vec<SiteTarget>,
    /// Projected grid of the targets' `e_m`, `n_m` (`EPSG:<code>` or a PROJ.4 string).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crs: Option<String>,
    /// Meaning of `h_m`: ellipsoidal (default) or orthometric.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<HeightToml>,
    /// Geoid undulation for orthometric heights (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geoid_undulation_m: Option<f64>,
    /// Geoid grid (GTX, relative to the site file) for orthometric heights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geoid_grid: Option<PathBuf>,
    /// Seven-parameter shift from the `crs` datum to WGS-84.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub helmert: Option<HelmertToml>,
    /// Limits of the report's pass/fail verdicts (`[tolerances]`; defaults for absent keys).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerances: Option<Tolerances>,
    /// How the daemon scans at this site (`coarse_fine` or `panorama`), overriding
    /// `scanner.procedure` of its configuration: a site can ask for the single dense panorama.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedure: Option<SiteProcedure>,
}

/// `procedure` of a site file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SiteProcedure {
    /// A coarse panorama, then one fine window per target.
    CoarseFine,
    /// One dense panorama.
    Panorama,
}

fn default_sigma() -> f64 {
    DEFAULT_SURVEY_SIGMA_M
}

/// Errors reading a site file or a survey CSV.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SiteError {
    /// File system error.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// Not valid TOML or not the schema.
    #[error("{path}: {error}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's error (line, column).
        error: toml::de::Error,
    },
    /// A CSV record could not be read.
    #[error("{path}: {error}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The error (with the record's line).
        error: csv::Error,
    },
    /// A target has neither ECEF nor complete geodetic coordinates, or a non-finite one.
    #[error("{path}: target `{id}` has no complete finite coordinates")]
    NoCoordinates {
        /// The file.
        path: PathBuf,
        /// The target.
        id: String,
    },
    /// Two targets share an id.
    #[error("{path}: target id `{id}` appears twice")]
    DuplicateId {
        /// The file.
        path: PathBuf,
        /// The id.
        id: String,
    },
    /// A coordinate file or frame key that cannot be read (names the file, line and field).
    #[error(transparent)]
    Survey(#[from] SurveyFileError),
    /// A frame key of the site file that cannot be used.
    #[error("{path}: field `{key}`: {message}")]
    Frame {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A target whose coordinates cannot be taken to WGS-84.
    #[error("{path}: target `{id}`: {error}")]
    Point {
        /// The file.
        path: PathBuf,
        /// The target.
        id: String,
        /// The error.
        error: onesite_core::crs::CrsError,
    },
    /// The file gives no target at all.
    #[error("{path}: no targets")]
    NoTargets {
        /// The file.
        path: PathBuf,
    },
    /// A number is not finite (TOML allows `nan` and `inf`) or not positive where it must be.
    #[error("{path}: `{key}` = {value} {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
}

fn resolve(t: &SiteTarget, frame: &InputFrame, path: &Path) -> Result<Vector3<f64>, SiteError> {
    let point_err = |error| SiteError::Point {
        path: path.to_owned(),
        id: t.id.clone(),
        error,
    };
    let x = match (t.ecef_m, (t.lat_deg, t.lon_deg, t.h_m), (t.e_m, t.n_m)) {
        (Some(e), _, _) => Vector3::from(e),
        (None, (Some(lat), Some(lon), Some(h)), _) if (-90.0..=90.0).contains(&lat) => {
            frame
                .geodetic_of_latlon(lat, lon, h)
                .map_err(point_err)?
                .to_ecef()
                .0
        }
        (None, (None, None, Some(_)), (Some(_), Some(_))) if frame.crs.is_none() => {
            return Err(SiteError::Frame {
                path: path.to_owned(),
                key: "crs",
                message: format!(
                    "target `{}` is given as grid e_m, n_m but the site file has no `crs`",
                    t.id
                ),
            })
        }
        (None, (None, None, Some(h)), (Some(e), Some(n))) => {
            frame
                .geodetic_of_grid(e, n, h)
                .map_err(point_err)?
                .to_ecef()
                .0
        }
        _ => Vector3::repeat(f64::NAN),
    };
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(SiteError::NoCoordinates {
            path: path.to_owned(),
            id: t.id.clone(),
        })
    }
}

/// Reads a coordinate CSV (`id` and `x_m,y_m,z_m`, `lat_deg,lon_deg,h_m` or `e_m,n_m,h_m`,
/// optional `sigma_m`); ECEF columns win, then geodetic, then grid. The file's own frame
/// directives apply, else WGS-84.
pub fn read_survey_csv(
    path: &Path,
    default_sigma_m: f64,
) -> Result<Vec<SurveyedTarget>, SiteError> {
    read_survey_csv_in(path, default_sigma_m, None)
}

/// [`read_survey_csv`] with the frame of the file that names this one (used when the CSV
/// states none).
pub fn read_survey_csv_in(
    path: &Path,
    default_sigma_m: f64,
    inherited: Option<&InputFrame>,
) -> Result<Vec<SurveyedTarget>, SiteError> {
    let text =
        crate::regular_file::read_text(path, "survey CSV").map_err(|error| SiteError::Io {
            path: path.to_owned(),
            error,
        })?;
    let file = parse_coordinate_csv(&text, path, inherited)?;
    let mut out: Vec<SurveyedTarget> = Vec::new();
    for row in &file.rows {
        let x_e_m = match file.ecef_of(row)? {
            Some(e) if e.0.iter().all(|v| v.is_finite()) => e.0,
            _ => {
                return Err(SiteError::NoCoordinates {
                    path: path.to_owned(),
                    id: row.id.clone(),
                })
            }
        };
        let sigma_m = row.sigma_m.unwrap_or(default_sigma_m);
        if !(sigma_m.is_finite() && sigma_m > 0.0) {
            return Err(SiteError::Invalid {
                path: path.to_owned(),
                key: format!("sigma_m of target `{}`", row.id),
                value: sigma_m,
                reason: "must be a finite number above 0",
            });
        }
        push_unique(
            &mut out,
            SurveyedTarget {
                id: row.id.clone(),
                x_e_m,
                sigma_m,
            },
            path,
        )?;
    }
    if out.is_empty() {
        return Err(SiteError::NoTargets {
            path: path.to_owned(),
        });
    }
    Ok(out)
}

fn push_unique(
    out: &mut Vec<SurveyedTarget>,
    t: SurveyedTarget,
    path: &Path,
) -> Result<(), SiteError> {
    if out.iter().any(|o| o.id == t.id) {
        return Err(SiteError::DuplicateId {
            path: path.to_owned(),
            id: t.id,
        });
    }
    out.push(t);
    Ok(())
}

impl SiteFile {
    /// Parses a site file's text (`path` names it in errors).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, SiteError> {
        let site: Self = toml::from_str(text).map_err(|error| SiteError::Toml {
            path: path.to_owned(),
            error,
        })?;
        site.check(path)?;
        Ok(site)
    }

    /// Every number finite; radii, sigmas and tolerances positive
    /// ([`check_extract_and_stop`] for the extraction and the stop limits).
    fn check(&self, path: &Path) -> Result<(), SiteError> {
        let invalid = |key: &str, value, reason| SiteError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            value,
            reason,
        };
        for (key, v) in [
            ("target_radius_m", self.target_radius_m),
            ("survey_sigma_m", self.survey_sigma_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, v, "must be a finite number above 0"));
            }
        }
        check_extract_and_stop(&self.extract_config(), &self.stop)
            .map_err(|e| invalid(e.key, e.value, e.reason))?;
        for t in &self.targets {
            if let Some(v) = t.sigma_m.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(invalid(
                    &format!("targets.{}.sigma_m", t.id),
                    v,
                    "must be a finite number above 0",
                ));
            }
        }
        Ok(())
    }

    /// Reads a site file.
    pub fn read(path: &Path) -> Result<Self, SiteError> {
        let text =
            crate::regular_file::read_text(path, "site file").map_err(|error| SiteError::Io {
                path: path.to_owned(),
                error,
            })?;
        Self::from_toml_str(&text, path)
    }

    /// The extraction settings with the site's target radius.
    pub fn extract_config(&self) -> ExtractConfig {
        ExtractConfig {
            target_radius_m: self.target_radius_m,
            ..self.extract
        }
    }

    /// The frame of the site's points (`crs`, `height`, geoid; relative to `site_path`).
    pub fn frame(&self, site_path: &Path) -> Result<InputFrame, SiteError> {
        let keys = FrameKeys {
            crs: self.crs.clone(),
            height: self.height,
            geoid_undulation_m: self.geoid_undulation_m,
            geoid_grid: self.geoid_grid.clone(),
            helmert: self.helmert.clone(),
        };
        keys.resolve(site_path.parent().unwrap_or(Path::new(".")))
            .map_err(|e| SiteError::Frame {
                path: site_path.to_owned(),
                key: e.key,
                message: e.message,
            })
    }

    /// The surveyed targets: `[[targets]]`, then those of `survey_csv` (resolved relative to
    /// `site_path`'s folder).
    pub fn surveyed_targets(&self, site_path: &Path) -> Result<Vec<SurveyedTarget>, SiteError> {
        let frame = self.frame(site_path)?;
        let mut out = Vec::new();
        for t in &self.targets {
            let x_e_m = resolve(t, &frame, site_path)?;
            push_unique(
                &mut out,
                SurveyedTarget {
                    id: t.id.clone(),
                    x_e_m,
                    sigma_m: t.sigma_m.unwrap_or(self.survey_sigma_m),
                },
                site_path,
            )?;
        }
        if let Some(csv) = &self.survey_csv {
            let csv_path = site_path.parent().unwrap_or(Path::new(".")).join(csv);
            for t in read_survey_csv_in(&csv_path, self.survey_sigma_m, Some(&frame))? {
                push_unique(&mut out, t, site_path)?;
            }
        }
        if out.is_empty() {
            return Err(SiteError::NoTargets {
                path: site_path.to_owned(),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_ecef_or_geodetic_columns() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let g = onesite_core::geodesy::Geodetic::from_deg(30.5, 114.3, 25.0)
            .to_ecef()
            .0;
        std::fs::write(
            &path,
            format!(
                "id,x_m,y_m,z_m,lat_deg,lon_deg,h_m\nA,{},{},{},30.5,114.3,25.0\nB,,,,30.5,114.3,25.0\n",
                g.x, g.y, g.z
            ),
        )
        .unwrap();
        let t = read_survey_csv(&path, 0.002).unwrap();
        assert_eq!(t.len(), 2);
        assert!((t[0].x_e_m - t[1].x_e_m).norm() < 1e-6);
        assert_eq!(t[1].sigma_m, 0.002);
        std::fs::write(&path, "id,x_m,y_m,z_m,lat_deg,lon_deg,h_m\nA,1,2,,,,\n").unwrap();
        assert!(matches!(
            read_survey_csv(&path, 0.001),
            Err(SiteError::NoCoordinates { .. })
        ));
        std::fs::write(
            &path,
            "id,x_m,y_m,z_m,lat_deg,lon_deg,h_m\nA,1,2,3,,,\nA,1,2,3,,,\n",
        )
        .unwrap();
        assert!(matches!(
            read_survey_csv(&path, 0.001),
            Err(SiteError::DuplicateId { .. })
        ));
    }

    #[test]
    fn site_targets_in_a_grid_with_orthometric_heights() {
        let text = "name = \"g\"\ntarget_radius_m = 0.05\ncrs = \"EPSG:32633\"\nheight = \"orthometric\"\ngeoid_undulation_m = 45.9\n\
                    [[targets]]\nid = \"A\"\ne_m = 601234.5678\nn_m = 5340123.4567\nh_m = 180.123\n\
                    [[targets]]\nid = \"B\"\nlat_deg = 48.2\nlon_deg = 16.36\nh_m = 100.0\n";
        let path = Path::new("s.toml");
        let site = SiteFile::from_toml_str(text, path).unwrap();
        let t = site.surveyed_targets(path).unwrap();
        // Grid point: PROJ gives lat 48.20626311035227, lon 16.362567950685502 for it.
        let g = onesite_core::geodesy::Geodetic::from_deg(
            48.206_263_110_352_27,
            16.362_567_950_685_5,
            226.023,
        );
        assert!((t[0].x_e_m - g.to_ecef().0).norm() < 1e-3);
        let b = onesite_core::geodesy::Geodetic::from_deg(48.2, 16.36, 145.9);
        assert!((t[1].x_e_m - b.to_ecef().0).norm() < 1e-9);
        let no_crs = text.replace("crs = \"EPSG:32633\"\n", "");
        let e = SiteFile::from_toml_str(&no_crs, path)
            .unwrap()
            .surveyed_targets(path)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.toml: field `crs`: target `A` is given as grid e_m, n_m but the site file has no `crs`"
        );
    }

    #[test]
    fn site_file_rejects_unknown_keys() {
        let text = "name = \"x\"\ntarget_radius_m = 0.05\ncolour = 3\n";
        assert!(SiteFile::from_toml_str(text, "s.toml".as_ref()).is_err());
    }
}
