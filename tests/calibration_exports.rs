//! Every export of the calibration file, parsed back here the way each tool reads it
//! (`../shared/reference/exports.md`), with the conventions written out (not the library's
//! parsers): PDAL's `matrix` string and pipeline, the ROS 2 `static_transform_publisher` line
//! (named arguments, quaternion x y z w, Hamilton as tf2), the URDF origin (fixed-axis rpy) and
//! CloudCompare's 4x4 text, each compared to `t_v_from_l` of the same file.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};
use onesite::calib::file::{ExportsSection, MountingSection};

fn numbers(text: &str) -> Vec<f64> {
    text.split_whitespace()
        .map(|t| {
            t.parse()
                .unwrap_or_else(|_| panic!("`{t}` is not a number"))
        })
        .collect()
}

fn rows(values: &[f64]) -> Matrix4<f64> {
    assert_eq!(values.len(), 16);
    Matrix4::from_fn(|i, j| values[4 * i + j])
}

fn max_abs(m: Matrix4<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

fn homogeneous(r: Matrix3<f64>, t: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    for i in 0..3 {
        for j in 0..3 {
            m[(i, j)] = r[(i, j)];
        }
        m[(i, 3)] = t[i];
    }
    m
}

/// tf2's quaternion (x, y, z, w) to a rotation matrix (Hamilton convention).
fn quat_matrix(x: f64, y: f64, z: f64, w: f64) -> Matrix3<f64> {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let (x, y, z, w) = (x / n, y / n, z / n, w / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - z * w),
        2.0 * (x * z + y * w),
        2.0 * (x * y + z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - x * w),
        2.0 * (x * z - y * w),
        2.0 * (y * z + x * w),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// URDF rpy: fixed axes x, y, z in that order, i.e. `Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy_matrix(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, r.cos(), -r.sin(), 0.0, r.sin(), r.cos());
    let ry = Matrix3::new(p.cos(), 0.0, p.sin(), 0.0, 1.0, 0.0, -p.sin(), 0.0, p.cos());
    let rz = Matrix3::new(y.cos(), -y.sin(), 0.0, y.sin(), y.cos(), 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

fn attribute<'a>(xml: &'a str, name: &str) -> &'a str {
    xml.split(&format!("{name}=\""))
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap_or_else(|| panic!("no {name} in {xml}"))
}

/// The mountings checked: the paper's example (a z-up scanner on a z-down vehicle), a
/// near-gimbal-lock one, the identity and one with every angle negative.
fn mountings() -> Vec<(Rotation3<f64>, Vector3<f64>)> {
    [
        ([178.9429, -0.0960, -60.1544], [-1.3787, 0.3238, 0.3745]),
        ([12.0, 89.7, -33.0], [0.5, -0.25, -1.75]),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([-179.99, -45.0, -170.0], [2.0, 1.0, -0.1]),
    ]
    .into_iter()
    .map(|(deg, t)| {
        let [x, y, z] = deg.map(f64::to_radians);
        (Rotation3::from_euler_angles(x, y, z), Vector3::from(t))
    })
    .collect()
}

#[test]
fn pdal_and_cloudcompare_exports_are_t_v_from_l() {
    for (r, t) in mountings() {
        let mounting = MountingSection::new(&r, &t);
        let exports = ExportsSection::new(&r, &t);
        let t_v_from_l = Matrix4::from_fn(|i, j| mounting.t_v_from_l[i][j]);

        // PDAL `matrix`: one string, 16 numbers, row-major.
        let pdal = rows(&numbers(&exports.pdal_matrix));
        assert!(
            max_abs(pdal - t_v_from_l) < 1e-11,
            "{}",
            exports.pdal_matrix
        );
        assert!(!exports.pdal_matrix.contains(['[', ',', '\n']));

        // The pipeline: reader by file name, the filter with the same string, writer.
        let json: serde_json::Value = serde_json::from_str(&exports.pdal_pipeline).unwrap();
        let stages = json["pipeline"].as_array().unwrap();
        assert_eq!(stages.len(), 3, "{json}");
        assert!(stages[0].as_str().unwrap().ends_with(".las"));
        assert!(stages[2].as_str().unwrap().ends_with(".las"));
        assert_eq!(stages[1]["type"], "filters.transformation");
        let matrix = stages[1]["matrix"].as_str().unwrap();
        assert_eq!(matrix, exports.pdal_matrix);

        // CloudCompare: 4 lines of 4 numbers.
        let lines: Vec<&str> = exports.cloudcompare_matrix.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines.iter().all(|l| numbers(l).len() == 4));
        let cc = rows(&numbers(&exports.cloudcompare_matrix));
        assert!(max_abs(cc - t_v_from_l) < 1e-11);
    }
}

#[test]
fn ros2_and_urdf_exports_are_the_scanner_in_base_link() {
    // REP 103 base_link (x forward, y left, z up) from v (x forward, y right, z down).
    let ros_from_v = homogeneous(
        Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
        Vector3::zeros(),
    );
    for (r, t) in mountings() {
        let mounting = MountingSection::new(&r, &t);
        let exports = ExportsSection::new(&r, &t);
        let t_ros_from_l = ros_from_v * Matrix4::from_fn(|i, j| mounting.t_v_from_l[i][j]);

        // `ros2 run tf2_ros static_transform_publisher --x .. --qw .. --frame-id P
        // --child-frame-id C`: the child's pose in the parent.
        let line = &exports.ros2_static_transform;
        let tokens: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(
            tokens[..4],
            ["ros2", "run", "tf2_ros", "static_transform_publisher"]
        );
        let names: Vec<&str> = tokens[4..].iter().step_by(2).copied().collect();
        assert_eq!(
            names,
            [
                "--x",
                "--y",
                "--z",
                "--qx",
                "--qy",
                "--qz",
                "--qw",
                "--frame-id",
                "--child-frame-id"
            ]
        );
        let value = |k: usize| tokens[5 + 2 * k];
        let v: Vec<f64> = (0..7).map(|k| value(k).parse().unwrap()).collect();
        assert_eq!(value(7), "base_link");
        assert_eq!(value(8), "scanner");
        let tf = homogeneous(
            quat_matrix(v[3], v[4], v[5], v[6]),
            Vector3::new(v[0], v[1], v[2]),
        );
        assert!(max_abs(tf - t_ros_from_l) < 1e-11, "{line}");
        // The same quaternion in the TOML fields.
        let [qx, qy, qz, qw] = exports.ros_quaternion_xyzw;
        let fields = homogeneous(
            quat_matrix(qx, qy, qz, qw),
            Vector3::from(exports.ros_xyz_m),
        );
        assert!(max_abs(fields - t_ros_from_l) < 1e-11);

        // URDF: <parent base_link>, <child scanner>, origin xyz + rpy.
        let urdf = &exports.urdf;
        assert!(urdf.contains("type=\"fixed\""));
        assert_eq!(attribute(urdf, "<parent link"), "base_link");
        assert_eq!(attribute(urdf, "<child link"), "scanner");
        let xyz = numbers(attribute(urdf, "xyz"));
        let rpy = numbers(attribute(urdf, "rpy"));
        let joint = homogeneous(
            rpy_matrix(rpy[0], rpy[1], rpy[2]),
            Vector3::new(xyz[0], xyz[1], xyz[2]),
        );
        assert!(max_abs(joint - t_ros_from_l) < 1e-10, "{urdf}");
    }
}

#[test]
fn a_written_file_checks_and_a_broken_export_is_named() {
    let (r, t) = mountings()[0];
    let mut exports = ExportsSection::new(&r, &t);
    let fine = exports.read_back().unwrap();
    assert_eq!(fine.len(), 6);
    exports.pdal_matrix.push_str(" 1");
    let err = exports.read_back().unwrap_err().to_string();
    assert!(err.contains("pdal_matrix") && err.contains("17"), "{err}");
}
