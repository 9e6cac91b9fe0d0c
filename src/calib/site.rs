//! The calibration site: surveyed target coordinates (ECEF, WGS-84) from a site file (TOML) or
//! from the CSV that `onesite survey` writes (`id,x_m,y_m,z_m,lat_deg,lon_deg,h_m`), and the
//! site's target geometry and limits.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use onesite_core::geodesy::Geodetic;
use serde::{Deserialize, Serialize};

use super::stop::StopLimits;
use crate::extract::ExtractConfig;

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
    /// Ellipsoidal height (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h_m: Option<f64>,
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
    #[error("{path}: target {id:?} has no complete finite coordinates")]
    NoCoordinates {
        /// The file.
        path: PathBuf,
        /// The target.
        id: String,
    },
    /// Two targets share an id.
    #[error("{path}: target id {id:?} appears twice")]
    DuplicateId {
        /// The file.
        path: PathBuf,
        /// The id.
        id: String,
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

/// One row of the survey CSV.
#[derive(Debug, Deserialize)]
struct CsvRow {
    id: String,
    #[serde(default)]
    x_m: Option<f64>,
    #[serde(default)]
    y_m: Option<f64>,
    #[serde(default)]
    z_m: Option<f64>,
    #[serde(default)]
    lat_deg: Option<f64>,
    #[serde(default)]
    lon_deg: Option<f64>,
    #[serde(default)]
    h_m: Option<f64>,
    #[serde(default)]
    sigma_m: Option<f64>,
}

fn resolve(
    id: &str,
    ecef: Option<[f64; 3]>,
    geo: (Option<f64>, Option<f64>, Option<f64>),
    path: &Path,
) -> Result<Vector3<f64>, SiteError> {
    let x = match (ecef, geo) {
        (Some(e), _) => Vector3::from(e),
        (None, (Some(lat), Some(lon), Some(h))) => Geodetic::from_deg(lat, lon, h).to_ecef().0,
        _ => Vector3::repeat(f64::NAN),
    };
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(SiteError::NoCoordinates {
            path: path.to_owned(),
            id: id.to_owned(),
        })
    }
}

/// Reads the survey CSV (`id,x_m,y_m,z_m,lat_deg,lon_deg,h_m[,sigma_m]`); ECEF columns win,
/// geodetic ones are used when the ECEF ones are empty.
pub fn read_survey_csv(
    path: &Path,
    default_sigma_m: f64,
) -> Result<Vec<SurveyedTarget>, SiteError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(|error| SiteError::Csv {
            path: path.to_owned(),
            error,
        })?;
    let mut out: Vec<SurveyedTarget> = Vec::new();
    for row in reader.deserialize::<CsvRow>() {
        let row = row.map_err(|error| SiteError::Csv {
            path: path.to_owned(),
            error,
        })?;
        let ecef = match (row.x_m, row.y_m, row.z_m) {
            (Some(x), Some(y), Some(z)) => Some([x, y, z]),
            _ => None,
        };
        let x_e_m = resolve(&row.id, ecef, (row.lat_deg, row.lon_deg, row.h_m), path)?;
        let sigma_m = row.sigma_m.unwrap_or(default_sigma_m);
        if !(sigma_m.is_finite() && sigma_m > 0.0) {
            return Err(SiteError::Invalid {
                path: path.to_owned(),
                key: format!("sigma_m of target {:?}", row.id),
                value: sigma_m,
                reason: "must be a finite number above 0",
            });
        }
        push_unique(
            &mut out,
            SurveyedTarget {
                id: row.id,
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

    /// Every number finite; radii, sigmas and tolerances positive.
    fn check(&self, path: &Path) -> Result<(), SiteError> {
        let e = &self.extract;
        let l = &self.stop;
        let positive: [(&str, f64); 6] = [
            ("target_radius_m", self.target_radius_m),
            ("survey_sigma_m", self.survey_sigma_m),
            ("extract.cluster_tolerance_m", e.cluster_tolerance_m),
            ("extract.radius_tolerance_m", e.radius_tolerance_m),
            ("stop.max_position_deviation_m", l.max_position_deviation_m),
            (
                "stop.max_attitude_deviation_deg",
                l.max_attitude_deviation_deg,
            ),
        ];
        let finite: [(&str, f64); 6] = [
            ("extract.max_plane_rms_m", e.max_plane_rms_m),
            ("extract.max_roundness", e.max_roundness),
            ("extract.max_elongation", e.max_elongation),
            ("extract.angle_noise_rad", e.angle_noise_rad),
            ("stop.max_speed_m_s", l.max_speed_m_s),
            ("stop.status_margin_s", l.status_margin_s),
        ];
        let invalid = |key: &str, value, reason| SiteError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            value,
            reason,
        };
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, v, "must be a finite number above 0"));
            }
        }
        for (key, v) in finite {
            if !v.is_finite() {
                return Err(invalid(key, v, "must be a finite number"));
            }
        }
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
        let text = std::fs::read_to_string(path).map_err(|error| SiteError::Io {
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

    /// The surveyed targets: `[[targets]]`, then those of `survey_csv` (resolved relative to
    /// `site_path`'s folder).
    pub fn surveyed_targets(&self, site_path: &Path) -> Result<Vec<SurveyedTarget>, SiteError> {
        let mut out = Vec::new();
        for t in &self.targets {
            let x_e_m = resolve(&t.id, t.ecef_m, (t.lat_deg, t.lon_deg, t.h_m), site_path)?;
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
            for t in read_survey_csv(&csv_path, self.survey_sigma_m)? {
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
        let g = Geodetic::from_deg(30.5, 114.3, 25.0).to_ecef().0;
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
    fn site_file_rejects_unknown_keys() {
        let text = "name = \"x\"\ntarget_radius_m = 0.05\ncolour = 3\n";
        assert!(SiteFile::from_toml_str(text, "s.toml".as_ref()).is_err());
    }
}
