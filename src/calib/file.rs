//! The calibration file (TOML): the mounting parameters with their uncertainty, quality
//! figures, the per-target table and exports of the same transformation for other tools.
//!
//! Written atomically (temporary file, fsync, rename, fsync of the folder); a previous file at
//! the same path is moved into a `history/` folder beside it first, never overwritten.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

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
# exports.pdal_transformation: t_v_from_l as the 16 row-major numbers of PDAL's
# filters.transformation `matrix` option. exports.ros_*: T_ros_from_l = diag(1,-1,-1) t_v_from_l,
# ROS base_link (x forward, y left, z up) from the scanner frame; urdf: the same as a joint origin.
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
}

/// `[exports]`: the same transformation for other tools.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportsSection {
    /// `T_v_from_l` row-major, as PDAL's `filters.transformation` `matrix` takes it.
    pub pdal_transformation: [f64; 16],
    /// Translation of `T_ros_from_l` (m).
    pub ros_xyz_m: [f64; 3],
    /// Rotation of `T_ros_from_l` as a quaternion (x, y, z, w).
    pub ros_quaternion_xyzw: [f64; 4],
    /// URDF joint origin of the scanner frame in `base_link`.
    pub urdf: String,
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
}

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

/// `diag(1, -1, -1)`: ROS base_link (x forward, y left, z up) from `v`.
pub fn r_ros_from_v() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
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

/// The homogeneous matrix of a rotation and a translation.
pub fn homogeneous(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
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

impl ExportsSection {
    /// The exports of `T_v_from_l`.
    pub fn new(r_v_from_l: &Rotation3<f64>, lever_arm_m: &Vector3<f64>) -> Self {
        let t = homogeneous(r_v_from_l.matrix(), lever_arm_m);
        let r_ros = Rotation3::from_matrix_unchecked(r_ros_from_v() * r_v_from_l.matrix());
        let xyz = r_ros_from_v() * lever_arm_m;
        let q = quat_wxyz(&r_ros);
        let (roll, pitch, yaw) = r_ros.euler_angles();
        let urdf = format!(
            "<joint name=\"scanner_joint\" type=\"fixed\">\n  <parent link=\"base_link\"/>\n  \
             <child link=\"scanner\"/>\n  <origin xyz=\"{:.6} {:.6} {:.6}\" \
             rpy=\"{:.9} {:.9} {:.9}\"/>\n</joint>",
            xyz.x, xyz.y, xyz.z, roll, pitch, yaw
        );
        Self {
            pdal_transformation: std::array::from_fn(|k| t[(k / 4, k % 4)]),
            ros_xyz_m: xyz.into(),
            ros_quaternion_xyzw: [q[1], q[2], q[3], q[0]],
            urdf,
        }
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
        let pdal = Matrix4::from_fn(|i, j| self.exports.pdal_transformation[4 * i + j]);
        check(
            "pdal_transformation",
            max_diff(pdal.as_slice(), reference.as_slice()),
        )?;
        let [qx, qy, qz, qw] = self.exports.ros_quaternion_xyzw;
        let q_ros = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz));
        let ros = homogeneous(
            q_ros.to_rotation_matrix().matrix(),
            &Vector3::from(self.exports.ros_xyz_m),
        );
        let back = homogeneous(&r_ros_from_v(), &Vector3::zeros()) * ros;
        check(
            "ros export",
            max_diff(back.as_slice(), reference.as_slice()),
        )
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
        let text = fs::read_to_string(path).map_err(io_err(path))?;
        Self::from_toml_str(&text, path)
    }

    /// Writes the file atomically at `path`; a file already there is first linked (or copied)
    /// into `history/` beside it (named by its `created` time, never overwriting), then the new
    /// one is renamed over it: at every instant `path` holds the old or the new calibration,
    /// whatever crash comes between. Returns where the previous file went.
    pub fn write_atomic(&self, path: &Path) -> Result<Option<PathBuf>, CalibFileError> {
        let text = self.to_toml_string()?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "calibration.toml".into());
        fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        {
            let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
            f.write_all(text.as_bytes()).map_err(io_err(&tmp))?;
            f.sync_all().map_err(io_err(&tmp))?;
        }
        let moved = if path.exists() {
            Some(keep_in_history(path, &dir)?)
        } else {
            None
        };
        fs::rename(&tmp, path).map_err(io_err(path))?;
        if let Ok(d) = File::open(&dir) {
            // Persist the renames; not all platforms allow syncing a folder.
            let _ = d.sync_all();
        }
        Ok(moved)
    }
}

/// Keeps a copy of `path` in `dir/history/` (a hard link where the file system allows, else a
/// copy, synced), named `<stem>.<created>.toml` from its own `created` key (or `previous`
/// when unreadable), with a counter when that name is taken. `path` itself stays in place.
fn keep_in_history(path: &Path, dir: &Path) -> Result<PathBuf, CalibFileError> {
    let history = dir.join("history");
    fs::create_dir_all(&history).map_err(io_err(&history))?;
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
            if fs::hard_link(path, &dest).is_err() {
                fs::copy(path, &dest).map_err(io_err(&dest))?;
                File::open(&dest)
                    .and_then(|f| f.sync_all())
                    .map_err(io_err(&dest))?;
            }
            return Ok(dest);
        }
    }
    unreachable!("u32 counter exhausted")
}
