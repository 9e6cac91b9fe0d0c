//! `[exports]` of the calibration file: the mounting transformation `T_v_from_l` in the form each
//! tool takes, ready to paste (formats as `../shared/reference/exports.md`):
//!
//! - PDAL `filters.transformation`: `matrix` is one string of 16 whitespace-separated numbers,
//!   row-major 4x4, `x' = M x` (here `T_v_from_l`: scanner frame `l` to vehicle frame `v`), and
//!   a complete pipeline JSON (reader, the filter, writer);
//! - ROS 2 `tf2_ros static_transform_publisher` with named arguments (Humble and later):
//!   `--x --y --z --qx --qy --qz --qw --frame-id base_link --child-frame-id scanner`, the pose of
//!   the scanner frame in REP 103 `base_link` (x forward, y left, z up):
//!   `T_ros_from_l = diag(1, -1, -1) T_v_from_l`; quaternion (x, y, z, w), Hamilton, as tf2;
//! - URDF fixed joint `<origin xyz rpy>` of the same `T_ros_from_l`, rpy fixed-axis roll, pitch,
//!   yaw (rad): `R = Rz(yaw) Ry(pitch) Rx(roll)`;
//! - CloudCompare "Apply transformation" / `-APPLY_TRANS`: 4 lines of 4 numbers, row-major.
//!
//! The parsers beside the writers read each export back; the file's consistency check uses them.

use nalgebra::{Matrix3, Matrix4, Quaternion, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// ROS parent frame of the scanner.
pub const ROS_PARENT_FRAME: &str = "base_link";
/// ROS frame of the scanner.
pub const ROS_CHILD_FRAME: &str = "scanner";
/// File names in the PDAL pipeline (replace them with yours).
pub const PDAL_INPUT: &str = "scan_in_scanner_frame.las";
/// See [`PDAL_INPUT`].
pub const PDAL_OUTPUT: &str = "scan_in_vehicle_frame.las";

/// `[exports]`: the same transformation for other tools.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExportsSection {
    /// `T_v_from_l` as PDAL's `filters.transformation` `matrix` option: 16 numbers, row-major.
    pub pdal_matrix: String,
    /// A complete PDAL pipeline (JSON) applying `T_v_from_l` to a LAS file.
    pub pdal_pipeline: String,
    /// `ros2 run tf2_ros static_transform_publisher ...`: `T_ros_from_l`, `base_link` parent.
    pub ros2_static_transform: String,
    /// Translation of `T_ros_from_l` (m).
    pub ros_xyz_m: [f64; 3],
    /// Rotation of `T_ros_from_l` as a quaternion (x, y, z, w).
    pub ros_quaternion_xyzw: [f64; 4],
    /// URDF joint origin of the scanner frame in `base_link`.
    pub urdf: String,
    /// `T_v_from_l` as CloudCompare reads a transformation: 4 lines of 4 numbers.
    pub cloudcompare_matrix: String,
}

/// An export that cannot be read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ExportParseError {
    /// Not the expected count of numbers.
    #[error("{what}: expected {expected} numbers, found {found}")]
    Count {
        /// Which export.
        what: &'static str,
        /// How many it takes.
        expected: usize,
        /// How many there are.
        found: usize,
    },
    /// A token that is not a number.
    #[error("{what}: `{token}` is not a number")]
    Number {
        /// Which export.
        what: &'static str,
        /// The token.
        token: String,
    },
    /// A named argument or field missing.
    #[error("{what}: no `{name}`")]
    Missing {
        /// Which export.
        what: &'static str,
        /// The missing argument.
        name: &'static str,
    },
    /// Not valid JSON or not a pipeline with one `filters.transformation`.
    #[error("pdal_pipeline: {0}")]
    Pipeline(String),
}

/// `diag(1, -1, -1)`: ROS base_link (x forward, y left, z up) from `v` (x forward, y right,
/// z down).
pub fn r_ros_from_v() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// The homogeneous matrix of a rotation and a translation.
pub fn homogeneous(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
}

/// A number as written in the exports: 12 decimals (1e-12 m, 1e-12 of a rotation element),
/// trailing zeros dropped, no `-0`.
fn num(v: f64) -> String {
    let s = format!("{v:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" | "" => "0".to_owned(),
        s => s.to_owned(),
    }
}

/// The 16 numbers of a 4x4 matrix, row-major, one space apart.
pub fn matrix_string(m: &Matrix4<f64>) -> String {
    (0..16)
        .map(|k| num(m[(k / 4, k % 4)]))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A 4x4 matrix as 4 lines of 4 numbers (CloudCompare), with a final newline.
pub fn matrix_lines(m: &Matrix4<f64>) -> String {
    (0..4)
        .map(|i| {
            let row: Vec<_> = (0..4).map(|j| num(m[(i, j)])).collect();
            row.join(" ") + "\n"
        })
        .collect()
}

/// Reads 16 whitespace-separated numbers (any line breaks) as a row-major 4x4 matrix.
pub fn parse_matrix(what: &'static str, text: &str) -> Result<Matrix4<f64>, ExportParseError> {
    let values = text
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>().map_err(|_| ExportParseError::Number {
                what,
                token: t.to_owned(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if values.len() != 16 {
        return Err(ExportParseError::Count {
            what,
            expected: 16,
            found: values.len(),
        });
    }
    Ok(Matrix4::from_fn(|i, j| values[4 * i + j]))
}

/// The PDAL pipeline: a reader, `filters.transformation` with `matrix`, a writer.
pub fn pdal_pipeline(matrix: &str) -> String {
    let pipeline = serde_json::json!({
        "pipeline": [
            PDAL_INPUT,
            { "type": "filters.transformation", "matrix": matrix },
            PDAL_OUTPUT,
        ]
    });
    serde_json::to_string_pretty(&pipeline).unwrap_or_default()
}

/// The `matrix` of the one `filters.transformation` stage of a pipeline (an array of stages or
/// an object with `"pipeline"`).
pub fn parse_pdal_pipeline(json: &str) -> Result<Matrix4<f64>, ExportParseError> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| ExportParseError::Pipeline(e.to_string()))?;
    let stages = value
        .get("pipeline")
        .unwrap_or(&value)
        .as_array()
        .ok_or_else(|| ExportParseError::Pipeline("not an array of stages".into()))?;
    let filters: Vec<_> = stages
        .iter()
        .filter(|s| s.get("type").and_then(|t| t.as_str()) == Some("filters.transformation"))
        .collect();
    let [filter] = filters[..] else {
        return Err(ExportParseError::Pipeline(format!(
            "{} filters.transformation stages, expected 1",
            filters.len()
        )));
    };
    let matrix = filter
        .get("matrix")
        .and_then(|m| m.as_str())
        .ok_or_else(|| ExportParseError::Pipeline("the filter has no string `matrix`".into()))?;
    parse_matrix("pdal_pipeline matrix", matrix)
}

/// `T_ros_from_l` as translation and unit quaternion (w >= 0).
fn ros_pose(
    r_v_from_l: &Rotation3<f64>,
    lever_arm_m: &Vector3<f64>,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let r_ros = Rotation3::from_matrix_unchecked(r_ros_from_v() * r_v_from_l.matrix());
    let q = UnitQuaternion::from_rotation_matrix(&r_ros);
    let q = if q.w < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    };
    (r_ros_from_v() * lever_arm_m, q)
}

/// The `ros2 run tf2_ros static_transform_publisher` line of a pose of `scanner` in
/// `base_link`.
pub fn ros2_static_transform(xyz: &Vector3<f64>, q: &UnitQuaternion<f64>) -> String {
    format!(
        "ros2 run tf2_ros static_transform_publisher --x {} --y {} --z {} --qx {} --qy {} --qz {} \
         --qw {} --frame-id {ROS_PARENT_FRAME} --child-frame-id {ROS_CHILD_FRAME}",
        num(xyz.x),
        num(xyz.y),
        num(xyz.z),
        num(q.i),
        num(q.j),
        num(q.k),
        num(q.w),
    )
}

/// A parsed `static_transform_publisher` line.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2StaticTransform {
    /// `--x --y --z` (m).
    pub xyz: Vector3<f64>,
    /// `--qx --qy --qz --qw`, normalised.
    pub rotation: UnitQuaternion<f64>,
    /// `--frame-id`.
    pub frame_id: String,
    /// `--child-frame-id`.
    pub child_frame_id: String,
}

/// Reads the named arguments of a `static_transform_publisher` line.
pub fn parse_ros2_static_transform(line: &str) -> Result<Ros2StaticTransform, ExportParseError> {
    const WHAT: &str = "ros2_static_transform";
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let arg = |name: &'static str| {
        tokens
            .iter()
            .position(|t| *t == name)
            .and_then(|k| tokens.get(k + 1))
            .copied()
            .ok_or(ExportParseError::Missing { what: WHAT, name })
    };
    let number = |name: &'static str| {
        let t = arg(name)?;
        t.parse::<f64>().map_err(|_| ExportParseError::Number {
            what: WHAT,
            token: t.to_owned(),
        })
    };
    Ok(Ros2StaticTransform {
        xyz: Vector3::new(number("--x")?, number("--y")?, number("--z")?),
        rotation: UnitQuaternion::from_quaternion(Quaternion::new(
            number("--qw")?,
            number("--qx")?,
            number("--qy")?,
            number("--qz")?,
        )),
        frame_id: arg("--frame-id")?.to_owned(),
        child_frame_id: arg("--child-frame-id")?.to_owned(),
    })
}

/// The `xyz` and `rpy` attributes of a URDF `<origin>` (m, rad).
pub fn parse_urdf_origin(urdf: &str) -> Result<(Vector3<f64>, [f64; 3]), ExportParseError> {
    const WHAT: &str = "urdf";
    let attr = |name: &'static str| -> Result<[f64; 3], ExportParseError> {
        let text = urdf
            .split(&format!("{name}=\""))
            .nth(1)
            .and_then(|s| s.split('"').next())
            .ok_or(ExportParseError::Missing { what: WHAT, name })?;
        let m = parse_numbers(WHAT, text, 3)?;
        Ok([m[0], m[1], m[2]])
    };
    Ok((Vector3::from(attr("xyz")?), attr("rpy")?))
}

fn parse_numbers(what: &'static str, text: &str, n: usize) -> Result<Vec<f64>, ExportParseError> {
    let v = text
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>().map_err(|_| ExportParseError::Number {
                what,
                token: t.to_owned(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if v.len() == n {
        Ok(v)
    } else {
        Err(ExportParseError::Count {
            what,
            expected: n,
            found: v.len(),
        })
    }
}

impl ExportsSection {
    /// The exports of `x_v = r_v_from_l x_l + lever_arm_m`.
    pub fn new(r_v_from_l: &Rotation3<f64>, lever_arm_m: &Vector3<f64>) -> Self {
        let t = homogeneous(r_v_from_l.matrix(), lever_arm_m);
        let (xyz, q) = ros_pose(r_v_from_l, lever_arm_m);
        let (roll, pitch, yaw) = q.to_rotation_matrix().euler_angles();
        let urdf = format!(
            "<joint name=\"scanner_joint\" type=\"fixed\">\n  <parent link=\"{ROS_PARENT_FRAME}\"/>\n  \
             <child link=\"{ROS_CHILD_FRAME}\"/>\n  <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n</joint>",
            num(xyz.x),
            num(xyz.y),
            num(xyz.z),
            num(roll),
            num(pitch),
            num(yaw)
        );
        let matrix = matrix_string(&t);
        Self {
            pdal_pipeline: pdal_pipeline(&matrix),
            pdal_matrix: matrix,
            ros2_static_transform: ros2_static_transform(&xyz, &q),
            ros_xyz_m: xyz.into(),
            ros_quaternion_xyzw: [q.i, q.j, q.k, q.w],
            urdf,
            cloudcompare_matrix: matrix_lines(&t),
        }
    }

    /// Every export read back as `T_v_from_l` (the ROS ones through `diag(1, -1, -1)`), each
    /// with its name, for the consistency check.
    pub fn read_back(&self) -> Result<Vec<(&'static str, Matrix4<f64>)>, ExportParseError> {
        let v_from_ros = homogeneous(&r_ros_from_v(), &Vector3::zeros());
        let ros = |r: &Matrix3<f64>, t: &Vector3<f64>| v_from_ros * homogeneous(r, t);
        let [qx, qy, qz, qw] = self.ros_quaternion_xyzw;
        let q = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
        let tf = parse_ros2_static_transform(&self.ros2_static_transform)?;
        for (name, got) in [
            ("--frame-id", &tf.frame_id),
            ("--child-frame-id", &tf.child_frame_id),
        ] {
            let want = if name == "--frame-id" {
                ROS_PARENT_FRAME
            } else {
                ROS_CHILD_FRAME
            };
            if got != want {
                return Err(ExportParseError::Missing {
                    what: "ros2_static_transform",
                    name,
                });
            }
        }
        let (urdf_xyz, [r, p, y]) = parse_urdf_origin(&self.urdf)?;
        Ok(vec![
            (
                "pdal_matrix",
                parse_matrix("pdal_matrix", &self.pdal_matrix)?,
            ),
            ("pdal_pipeline", parse_pdal_pipeline(&self.pdal_pipeline)?),
            (
                "cloudcompare_matrix",
                parse_matrix("cloudcompare_matrix", &self.cloudcompare_matrix)?,
            ),
            (
                "ros_xyz_m / ros_quaternion_xyzw",
                ros(
                    q.to_rotation_matrix().matrix(),
                    &Vector3::from(self.ros_xyz_m),
                ),
            ),
            (
                "ros2_static_transform",
                ros(tf.rotation.to_rotation_matrix().matrix(), &tf.xyz),
            ),
            (
                "urdf",
                ros(Rotation3::from_euler_angles(r, p, y).matrix(), &urdf_xyz),
            ),
        ])
    }
}
