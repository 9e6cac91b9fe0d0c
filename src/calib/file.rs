//! The calibration file (TOML): the mounting parameters with their uncertainty, quality
//! figures, the per-target table and exports of the same transformation for other tools.
//!
//! Written atomically ([`crate::fsio`]: temporary file, fsync, hard link of the previous file
//! into a `history/` folder beside it, rename, fsync of the folder); history is never
//! overwritten.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::exports::ExportParseError;
pub use super::exports::{homogeneous, r_ros_from_v, ExportsSection};
use super::joint::{DatumSection, StopRow};
use super::provenance::{InputsSection, RejectedClusterRow, Tolerances};
use crate::fsio;

/// The comment header of every calibration file: frames and directions, as conventions.md.
pub const HEADER: &str = "\
# onesite one-site calibration of the scanner mounting parameters.
# Frames (conventions.md): l = scanner's own frame (RIEGL SOCS, z up along the head axis);
# v = POS vehicle frame (x forward, y right, z down), origin at the POS output reference point.
# x_v = r_v_from_l * x_l + lever_arm_m, with r_v_from_l = Rz(omega_z) * Ry(omega_y) * Rx(omega_x)
# and boresight_deg = [omega_x, omega_y, omega_z] in (-180, 180]; quaternion_wxyz is r_v_from_l.
# t_v_from_l: 4x4 homogeneous matrix, row-major, translation in the last column; t_l_from_v is
# its inverse. uncertainty.covariance: 6x6, order lever arm x, y, z (m^2), then omega_x, omega_y,
# omega_z (rad^2). *_sigma_* = accuracy (POS reported errors included); *_precision_* =
# residuals only. [[targets]]: scanner_xyz_m in l, vehicle_xyz_m (surveyed) and residual_m in v.
# [exports], to paste as is: pdal_matrix = t_v_from_l as PDAL filters.transformation's `matrix`
# (16 numbers, row-major), pdal_pipeline = a whole PDAL pipeline applying it, cloudcompare_matrix
# = t_v_from_l as 4 lines of 4 numbers (Apply transformation, -APPLY_TRANS).
# ros2_static_transform, ros_*, urdf: T_ros_from_l = diag(1,-1,-1) t_v_from_l, the scanner frame
# in ROS base_link (REP 103: x forward, y left, z up); quaternions (x, y, z, w) as tf2; urdf rpy
# fixed-axis roll, pitch, yaw (rad).
# [inputs]: files read (size, SHA-256) and stops (GPS time ns, scanner identity); [tolerances]:
# limits of the report's pass/fail; [[rejected_clusters]]: centroid_l_m in l with the failed test.
";

/// `[calibration]`: what made this file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationHeader {
    /// When the calibration was computed (RFC 3339, UTC).
    pub created: String,
    /// Software name and version.
    pub software: String,
    /// Always "one-site".
    pub method: String,
    /// Number of stops (scenes) combined.
    pub stops: u32,
    /// Site name.
    pub site: String,
}

/// `[mounting]`: the transformation from the scanner frame `l` to the vehicle frame `v`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountingSection {
    /// Scanner origin in `v` (m).
    pub lever_arm_m: [f64; 3],
    /// (omega_x, omega_y, omega_z) of `r_v_from_l = Rz Ry Rx` (deg, (-180, 180]).
    pub boresight_deg: [f64; 3],
    /// `r_v_from_l`, three rows.
    pub r_v_from_l: [[f64; 3]; 3],
    /// `r_v_from_l` as a unit quaternion (w, x, y, z), w >= 0.
    pub quaternion_wxyz: [f64; 4],
    /// Homogeneous `T_v_from_l`, four rows.
    pub t_v_from_l: [[f64; 4]; 4],
    /// Homogeneous `T_l_from_v`, four rows.
    pub t_l_from_v: [[f64; 4]; 4],
}

/// `[uncertainty]`: one sigma.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySection {
    /// Lever arm accuracy, POS reported errors included (m).
    pub lever_arm_sigma_m: [f64; 3],
    /// Boresight accuracy, POS reported errors included (deg).
    pub boresight_sigma_deg: [f64; 3],
    /// Lever arm precision from the residuals only (m).
    pub lever_arm_precision_m: [f64; 3],
    /// Boresight precision from the residuals only (deg).
    pub boresight_precision_deg: [f64; 3],
    /// Accuracy covariance (lever arm m, then angles rad), six rows.
    pub covariance: [[f64; 6]; 6],
}

/// `[quality]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QualitySection {
    /// RMS of the 3D residuals of the used targets (m).
    pub residual_rms_m: f64,
    /// A posteriori standard deviation of unit weight.
    pub sigma0: f64,
    /// Targets in the solution.
    pub targets_used: u32,
    /// Targets matched but rejected as outliers.
    pub targets_rejected: u32,
    /// POS alignment status code over all stops (0 = full navigation).
    pub pos_alignment: u8,
    /// Whether every scanner echo had a PPS-locked GPS time (none in holdover, none without
    /// GPS time).
    pub pps_locked: bool,
    /// Largest fraction of a stop's echoes without a PPS-locked GPS time, untimed echoes
    /// included (accepted up to the configured limit).
    #[serde(default)]
    pub unlocked_echo_fraction: f64,
    /// Echoes without any GPS time, over all stops: counted, not in the scenes (a recording
    /// that starts before the scanner clock's second PPS pulse, a PPS lost beyond holdover).
    #[serde(default)]
    pub untimed_echoes: u64,
    /// Scanning time of the stop, from the first scan command to the end of the last scan
    /// (the coarse panorama and every fine window, the head's turns between them), s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_scan_s: Option<f64>,
}

/// `[[targets]]`: one row per surveyed or extracted target and stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetRow {
    /// Surveyed id ("" for an extracted target matched to none).
    pub id: String,
    /// Stop index (0-based).
    pub stop: u32,
    /// Whether the target is in the solution.
    pub used: bool,
    /// Why not ("" when used).
    pub reason: String,
    /// Extracted centre in `l` (m); absent when not detected.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scanner_xyz_m: Option<[f64; 3]>,
    /// Surveyed position in `v` (m); absent for an unmatched detection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle_xyz_m: Option<[f64; 3]>,
    /// Residual, surveyed minus transformed extracted, in `v` (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_m: Option<[f64; 3]>,
    /// Points in the cluster.
    pub points: u32,
    /// Fitted radius (m).
    pub radius_m: f64,
    /// Range from the scanner (m).
    pub range_m: f64,
    /// Incidence angle (deg).
    pub incidence_deg: f64,
    /// Zenith step of the target's fine window, deg (absent without fine windows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fine_step_deg: Option<f64>,
    /// Points of the target in the coarse panorama (absent without fine windows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coarse_points: Option<u32>,
}

/// A whole calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// `[calibration]`.
    pub calibration: CalibrationHeader,
    /// `[mounting]`.
    pub mounting: MountingSection,
    /// `[uncertainty]`.
    pub uncertainty: UncertaintySection,
    /// `[quality]`.
    pub quality: QualitySection,
    /// `[exports]`.
    pub exports: ExportsSection,
    /// `[[targets]]`.
    #[serde(default)]
    pub targets: Vec<TargetRow>,
    /// `[tolerances]` the calibration was judged against (absent in older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerances: Option<Tolerances>,
    /// `[inputs]`: files, stops, instrument identities (empty in older files).
    #[serde(default, skip_serializing_if = "InputsSection::is_empty")]
    pub inputs: InputsSection,
    /// `[[rejected_clusters]]`: clusters that are not targets, with the failed test.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rejected_clusters: Vec<RejectedClusterRow>,
    /// `[datum]`: the site's datum offset of a joint multi-stop adjustment (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub datum: Option<DatumSection>,
    /// `[[stops]]`: the session's stops (absent in older files).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stops: Vec<StopRow>,
}

/// The longest lever arm a calibration file may give, m: a vehicle's IMU-to-scanner offset is
/// a few metres; 100 m is beyond any vehicle.
pub const MAX_LEVER_ARM_M: f64 = 100.0;

/// Errors reading, checking or writing a calibration file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibFileError {
    /// File system error.
    #[error("{path}: {error}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// Not valid TOML or not this schema.
    #[error("{path}: {error}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's error (with line and column).
        error: toml::de::Error,
    },
    /// Serialisation failed.
    #[error("cannot serialise the calibration: {0}")]
    Serialise(#[from] toml::ser::Error),
    /// An export that cannot be read back.
    #[error("calibration file: {0}")]
    Export(#[from] ExportParseError),
    /// A `[[inputs.stops]]` row contradicts itself.
    #[error("calibration file inconsistent: [[inputs.stops]] row {row} (stop {stop}): {what}")]
    InputsStop {
        /// Row index (0-based).
        row: usize,
        /// The row's stop.
        stop: u32,
        /// What is wrong, with the numbers.
        what: String,
    },
    /// A `[[inputs.files]]` digest that is not a SHA-256 in lowercase hex.
    #[error(
        "calibration file inconsistent: [[inputs.files]] row {row} ({path}): sha256 \"{found}\" is not 64 lowercase hex digits"
    )]
    InputsDigest {
        /// Row index (0-based).
        row: usize,
        /// The file's path as recorded.
        path: String,
        /// The digest as written.
        found: String,
    },
    /// A lever arm no vehicle's mounting can have (consistent in every representation, but
    /// georeferencing with it would move every point by that much).
    #[error(
        "calibration file: the lever arm is {length_m:.3} m long, more than the {MAX_LEVER_ARM_M} m any mounting on a vehicle can be"
    )]
    LeverArm {
        /// Its length, m.
        length_m: f64,
    },
    /// Two representations of the transformation disagree.
    #[error("calibration file inconsistent: {what} differs by {difference:e}")]
    Inconsistent {
        /// Which representation.
        what: &'static str,
        /// Largest element difference.
        difference: f64,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CalibFileError + '_ {
    move |error| CalibFileError::Io {
        path: path.to_owned(),
        error,
    }
}

/// Angle in degrees mapped into (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w <= -180.0 {
        w + 360.0
    } else {
        w
    }
}

fn rows3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn rows4(m: &Matrix4<f64>) -> [[f64; 4]; 4] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

fn quat_wxyz(r: &Rotation3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(r);
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

impl MountingSection {
    /// The section of `x_v = r_v_from_l x_l + lever_arm_m`.
    pub fn new(r_v_from_l: &Rotation3<f64>, lever_arm_m: &Vector3<f64>) -> Self {
        let (ox, oy, oz) = r_v_from_l.euler_angles();
        let t = homogeneous(r_v_from_l.matrix(), lever_arm_m);
        let inv = homogeneous(
            r_v_from_l.inverse().matrix(),
            &(-(r_v_from_l.inverse() * lever_arm_m)),
        );
        Self {
            lever_arm_m: (*lever_arm_m).into(),
            boresight_deg: [ox, oy, oz].map(|a| wrap_deg(a.to_degrees())),
            r_v_from_l: rows3(r_v_from_l.matrix()),
            quaternion_wxyz: quat_wxyz(r_v_from_l),
            t_v_from_l: rows4(&t),
            t_l_from_v: rows4(&inv),
        }
    }

    /// `r_v_from_l` from the boresight angles.
    pub fn rotation_from_angles(&self) -> Rotation3<f64> {
        let [x, y, z] = self.boresight_deg.map(f64::to_radians);
        Rotation3::from_euler_angles(x, y, z)
    }

    /// The lever arm (m).
    pub fn lever_arm(&self) -> Vector3<f64> {
        Vector3::from(self.lever_arm_m)
    }

    /// `T_v_from_l` from the matrix rows.
    pub fn t_v_from_l_matrix(&self) -> Matrix4<f64> {
        Matrix4::from_fn(|i, j| self.t_v_from_l[i][j])
    }
}

/// Largest absolute difference; NaN when any difference is NaN (`f64::max` would drop it and
/// let a NaN in the file pass the consistency check).
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, |m: f64, d| {
            if d.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(d)
            }
        })
}

impl CalibrationFile {
    /// `T_v_from_l` as given by the file's mounting matrix.
    pub fn t_v_from_l(&self) -> Matrix4<f64> {
        self.mounting.t_v_from_l_matrix()
    }

    /// Checks that every representation of the transformation (angles, matrix, quaternion,
    /// 4x4 matrices, PDAL and ROS exports) describes the same one, to `tolerance`.
    pub fn check_consistency(&self, tolerance: f64) -> Result<(), CalibFileError> {
        let m = &self.mounting;
        let r = Matrix3::from_fn(|i, j| m.r_v_from_l[i][j]);
        let t = m.lever_arm();
        let reference = homogeneous(&r, &t);
        let check = |what, d: f64| {
            if d.is_finite() && d <= tolerance {
                Ok(())
            } else {
                Err(CalibFileError::Inconsistent {
                    what,
                    difference: d,
                })
            }
        };
        check(
            "r_v_from_l orthonormality",
            max_diff(
                (r.transpose() * r).as_slice(),
                Matrix3::identity().as_slice(),
            ),
        )?;
        check(
            "boresight_deg",
            max_diff(m.rotation_from_angles().matrix().as_slice(), r.as_slice()),
        )?;
        let [w, x, y, z] = m.quaternion_wxyz;
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        check(
            "quaternion_wxyz",
            max_diff(q.to_rotation_matrix().matrix().as_slice(), r.as_slice()),
        )?;
        check(
            "t_v_from_l",
            max_diff(self.t_v_from_l().as_slice(), reference.as_slice()),
        )?;
        let inv = Matrix4::from_fn(|i, j| m.t_l_from_v[i][j]);
        check(
            "t_l_from_v",
            max_diff((inv * reference).as_slice(), Matrix4::identity().as_slice()),
        )?;
        let exports = self.exports.read_back().map_err(CalibFileError::Export)?;
        for (what, m) in exports {
            check(what, max_diff(m.as_slice(), reference.as_slice()))?;
        }
        let length_m = t.norm();
        if length_m.is_nan() || length_m > MAX_LEVER_ARM_M {
            return Err(CalibFileError::LeverArm { length_m });
        }
        self.check_inputs()
    }

    /// Checks that `[inputs]` agrees with itself: each stop's window runs forward and keeps no
    /// more echoes than it saw; each file's digest is a SHA-256 in lowercase hex.
    fn check_inputs(&self) -> Result<(), CalibFileError> {
        for (row, s) in self.inputs.stops.iter().enumerate() {
            let what = if s.end_gps_ns < s.start_gps_ns {
                format!(
                    "end_gps_ns {} is before start_gps_ns {}",
                    s.end_gps_ns, s.start_gps_ns
                )
            } else if s.echoes_kept > s.echoes_seen {
                format!(
                    "echoes_kept {} is more than echoes_seen {}",
                    s.echoes_kept, s.echoes_seen
                )
            } else {
                continue;
            };
            return Err(CalibFileError::InputsStop {
                row,
                stop: s.stop,
                what,
            });
        }
        for (row, f) in self.inputs.files.iter().enumerate() {
            let hex = f.sha256.len() == 64
                && f.sha256
                    .bytes()
                    .all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f'));
            if !hex {
                return Err(CalibFileError::InputsDigest {
                    row,
                    path: f.path.clone(),
                    found: f.sha256.clone(),
                });
            }
        }
        Ok(())
    }

    /// The file's text: the comment header, then the TOML.
    pub fn to_toml_string(&self) -> Result<String, CalibFileError> {
        Ok(format!("{HEADER}\n{}", toml::to_string(self)?))
    }

    /// Parses a calibration file's text (`path` names it in errors).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, CalibFileError> {
        toml::from_str(text).map_err(|error| CalibFileError::Parse {
            path: path.to_owned(),
            error,
        })
    }

    /// Reads a calibration file.
    pub fn read(path: &Path) -> Result<Self, CalibFileError> {
        let text =
            crate::regular_file::read_text(path, "calibration file").map_err(io_err(path))?;
        Self::from_toml_str(&text, path)
    }

    /// Writes the file atomically at `path` ([`crate::fsio`]); a file already there is first
    /// linked (or copied) into `history/` beside it (named by its `created` time, never
    /// overwriting), then the new one is renamed over it: at every instant `path` holds the old
    /// or the new calibration, whatever crash comes between. Returns where the previous file
    /// went.
    pub fn write_atomic(&self, path: &Path) -> Result<Option<PathBuf>, CalibFileError> {
        self.write_atomic_with(path, &mut fsio::NoFaults)
    }

    /// [`Self::write_atomic`] with a hook after each step of the write (tests stop it there).
    pub fn write_atomic_with<S: fsio::Steps>(
        &self,
        path: &Path,
        steps: &mut S,
    ) -> Result<Option<PathBuf>, CalibFileError> {
        let text = self.to_toml_string()?;
        let history = if path.exists() {
            Some(history_name(path)?)
        } else {
            None
        };
        let options = fsio::Options {
            durability: fsio::Durability::Synced,
            keep_previous: history.as_deref(),
        };
        fsio::write_with(path, text.as_bytes(), options, steps).map_err(|e| CalibFileError::Io {
            path: e.path,
            error: e.source,
        })
    }
}

/// Where `path` goes in `history/` beside it: `<stem>.<created>.toml` from its own `created`
/// key (or `previous` when unreadable), with a counter when that name is taken.
fn history_name(path: &Path) -> Result<PathBuf, CalibFileError> {
    let history = fsio::folder_of(path).join("history");
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let tag = CalibrationFile::read(path)
        .map(|c| c.calibration.created)
        .unwrap_or_else(|_| "previous".into())
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect::<String>();
    for k in 0u32.. {
        let name = if k == 0 {
            format!("{stem}.{tag}.toml")
        } else {
            format!("{stem}.{tag}.{k}.toml")
        };
        let dest = history.join(name);
        if !dest.exists() {
            return Ok(dest);
        }
    }
    Err(CalibFileError::Io {
        path: history,
        error: std::io::Error::other("no free history name"),
    })
}
