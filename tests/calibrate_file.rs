//! The calibration file: round trip, consistency of every representation of the
//! transformation, atomic writing with history, and the exports applied to points.

use nalgebra::{Matrix4, Rotation3, UnitQuaternion, Vector3, Vector4};
use onesite::calib::file::{
    CalibrationFile, CalibrationHeader, ExportsSection, MountingSection, QualitySection, TargetRow,
    UncertaintySection, HEADER,
};

/// The paper's example result: lever arm (-1.3787, 0.3238, 0.3745) m, angles
/// (178.9429, -0.0960, -60.1544) deg.
fn paper_example(created: &str) -> CalibrationFile {
    let angles = Vector3::new(178.9429f64, -0.0960, -60.1544).map(f64::to_radians);
    let r = Rotation3::from_euler_angles(angles.x, angles.y, angles.z);
    let t = Vector3::new(-1.3787, 0.3238, 0.3745);
    let mut cov = [[0.0; 6]; 6];
    for (i, row) in cov.iter_mut().enumerate() {
        row[i] = if i < 3 { 1e-5 } else { 1e-8 };
    }
    CalibrationFile {
        calibration: CalibrationHeader {
            created: created.into(),
            software: "onesite test".into(),
            method: "one-site".into(),
            stops: 1,
            site: "paper".into(),
        },
        mounting: MountingSection::new(&r, &t),
        uncertainty: UncertaintySection {
            lever_arm_sigma_m: [0.003; 3],
            boresight_sigma_deg: [0.006; 3],
            lever_arm_precision_m: [0.002; 3],
            boresight_precision_deg: [0.004; 3],
            covariance: cov,
        },
        quality: QualitySection {
            residual_rms_m: 0.006,
            sigma0: 1.1,
            targets_used: 9,
            targets_rejected: 0,
            pos_alignment: 0,
            pps_locked: true,
            unlocked_echo_fraction: 0.0,
            untimed_echoes: 0,
            stop_scan_s: None,
        },
        exports: ExportsSection::new(&r, &t),
        targets: vec![
            TargetRow {
                id: "T1".into(),
                stop: 0,
                used: true,
                reason: String::new(),
                scanner_xyz_m: Some([1.0, 2.0, 3.0]),
                vehicle_xyz_m: Some([4.0, 5.0, 6.0]),
                residual_m: Some([0.001, -0.002, 0.0]),
                points: 312,
                radius_m: 0.0498,
                range_m: 3.74,
                incidence_deg: 12.5,
                fine_step_deg: None,
                coarse_points: None,
            },
            TargetRow {
                id: "T2".into(),
                stop: 0,
                used: false,
                reason: "not detected".into(),
                scanner_xyz_m: None,
                vehicle_xyz_m: Some([4.0, 5.0, 6.0]),
                residual_m: None,
                points: 0,
                radius_m: 0.0,
                range_m: 0.0,
                incidence_deg: 0.0,
                fine_step_deg: None,
                coarse_points: None,
            },
        ],
        tolerances: None,
        inputs: Default::default(),
        rejected_clusters: Vec::new(),
        datum: None,
        stops: Vec::new(),
    }
}

#[test]
fn round_trips_and_every_representation_agrees() {
    let file = paper_example("2026-12-12T22:00:00Z");
    let text = file.to_toml_string().unwrap();
    assert!(text.starts_with(HEADER));
    assert!(text.contains("[mounting]") && text.contains("[[targets]]"));
    let back = CalibrationFile::from_toml_str(&text, "x.toml".as_ref()).unwrap();
    assert_eq!(back, file);
    back.check_consistency(1e-9).unwrap();
    let b = back.mounting.boresight_deg;
    assert!((b[0] - 178.9429).abs() < 1e-9 && (b[2] + 60.1544).abs() < 1e-9);
    assert!(back.mounting.quaternion_wxyz[0] >= 0.0);
}

/// toml 0.8's writer (toml_write 0.1.2; toml_writer up to 1.1.1 alike) counted a run of quotes
/// in a `u8`: a name with 256 quotes in a row overflowed it in builds with overflow checks (this
/// one). toml 1.2 writes through toml_writer 1.2, whose count saturates.
#[test]
fn names_with_hundreds_of_quotes_in_a_row_are_written_and_read_back() {
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.calibration.site = format!("a{}b", "'".repeat(300));
    file.targets[0].id = format!("{}x{}", "\"".repeat(256), "'".repeat(511));
    let text = file.to_toml_string().unwrap();
    let back = CalibrationFile::from_toml_str(&text, "x.toml".as_ref()).unwrap();
    assert_eq!(back, file);
}

#[test]
fn exports_reproduce_the_transformation_on_points() {
    let file = paper_example("2026-12-12T22:00:00Z");
    let m = &file.mounting;
    let t_v = Matrix4::from_fn(|i, j| m.t_v_from_l[i][j]);
    let pdal_numbers: Vec<f64> = file
        .exports
        .pdal_matrix
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let pdal = Matrix4::from_fn(|i, j| pdal_numbers[4 * i + j]);
    let [w, x, y, z] = m.quaternion_wxyz;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let [qx, qy, qz, qw] = file.exports.ros_quaternion_xyzw;
    let q_ros = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz));
    let ros_t = Vector3::from(file.exports.ros_xyz_m);
    let t_l = Matrix4::from_fn(|i, j| m.t_l_from_v[i][j]);
    for x_l in [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(10.0, -3.0, 1.5),
        Vector3::new(-2.0, 7.0, -0.5),
    ] {
        // The reference: x_v = Rz(oz) Ry(oy) Rx(ox) x_l + lever arm, with the elementary
        // rotations written out here.
        let [ox, oy, oz] = m.boresight_deg.map(f64::to_radians);
        let (rx, ry, rz) = (
            nalgebra::Matrix3::new(
                1.0,
                0.0,
                0.0,
                0.0,
                ox.cos(),
                -ox.sin(),
                0.0,
                ox.sin(),
                ox.cos(),
            ),
            nalgebra::Matrix3::new(
                oy.cos(),
                0.0,
                oy.sin(),
                0.0,
                1.0,
                0.0,
                -oy.sin(),
                0.0,
                oy.cos(),
            ),
            nalgebra::Matrix3::new(
                oz.cos(),
                -oz.sin(),
                0.0,
                oz.sin(),
                oz.cos(),
                0.0,
                0.0,
                0.0,
                1.0,
            ),
        );
        let x_v = rz * ry * rx * x_l + Vector3::from(m.lever_arm_m);
        let h = Vector4::new(x_l.x, x_l.y, x_l.z, 1.0);
        assert!(((t_v * h).xyz() - x_v).norm() < 1e-9);
        assert!(((pdal * h).xyz() - x_v).norm() < 1e-9);
        assert!((q * x_l + Vector3::from(m.lever_arm_m) - x_v).norm() < 1e-9);
        let x_ros = q_ros * x_l + ros_t;
        assert!((Vector3::new(x_ros.x, -x_ros.y, -x_ros.z) - x_v).norm() < 1e-9);
        let hv = Vector4::new(x_v.x, x_v.y, x_v.z, 1.0);
        assert!(((t_l * hv).xyz() - x_l).norm() < 1e-9);
    }
    // URDF origin: the same rotation as rpy = Rz(y) Ry(p) Rx(r).
    let urdf = &file.exports.urdf;
    let rpy: Vec<f64> = urdf
        .split("rpy=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let r_urdf = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    assert!(r_urdf.angle_to(&q_ros.to_rotation_matrix()) < 1e-8);
}

#[test]
fn inputs_that_contradict_themselves_are_refused_with_their_numbers() {
    use onesite::calib::provenance::{InputFile, StopInput};
    let stop = StopInput {
        stop: 3,
        start_gps_ns: 1_500_000_000_000_000_000,
        end_gps_ns: 1_500_000_030_000_000_000,
        nav_records: 6000,
        echoes_seen: 900,
        echoes_kept: 120,
        small_clusters: 0,
        scanner: None,
    };
    let digest = "0123456789abcdef".repeat(4);
    let file_row = |sha256: &str| InputFile {
        role: "pos".into(),
        path: "pos.bin".into(),
        bytes: 10,
        sha256: sha256.into(),
    };
    let mut good = paper_example("2026-12-12T22:00:00Z");
    good.inputs.stops = vec![stop.clone()];
    good.inputs.files = vec![file_row(&digest)];
    good.check_consistency(1e-9).unwrap();

    let mut file = good.clone();
    file.inputs.stops[0].end_gps_ns = stop.start_gps_ns - 1;
    let e = file.check_consistency(1e-9).unwrap_err().to_string();
    assert_eq!(
        e,
        "calibration file inconsistent: [[inputs.stops]] row 0 (stop 3): end_gps_ns \
         1499999999999999999 is before start_gps_ns 1500000000000000000"
    );
    let mut file = good.clone();
    file.inputs.stops[0].echoes_kept = 901;
    let e = file.check_consistency(1e-9).unwrap_err().to_string();
    assert!(
        e.contains("echoes_kept 901 is more than echoes_seen 900"),
        "{e}"
    );
    for bad in [
        &digest[1..],
        &digest.to_uppercase(),
        &format!("{}g", &digest[1..]),
        "",
    ] {
        let mut file = good.clone();
        file.inputs.files[0] = file_row(bad);
        let e = file.check_consistency(1e-9).unwrap_err().to_string();
        assert!(
            e.contains("[[inputs.files]] row 0 (pos.bin)") && e.contains(&format!("\"{bad}\"")),
            "{e}"
        );
    }
}

#[test]
fn inconsistent_files_are_refused() {
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.mounting.boresight_deg[2] += 0.01;
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.pdal_matrix = file.exports.pdal_matrix.replacen(' ', " 0.001", 1);
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.pdal_pipeline = file.exports.pdal_pipeline.replace("0.", "1.");
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.ros2_static_transform =
        file.exports.ros2_static_transform.replace("--y -", "--y ");
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.ros2_static_transform = file
        .exports
        .ros2_static_transform
        .replace("--frame-id base_link", "--frame-id map");
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.cloudcompare_matrix = file.exports.cloudcompare_matrix.replacen('\n', " 2\n", 1);
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.urdf = file.exports.urdf.replace("rpy=\"", "rpy=\"0.01");
    assert!(file.check_consistency(1e-9).is_err());
    let mut file = paper_example("2026-12-12T22:00:00Z");
    file.exports.ros_xyz_m[1] = -file.exports.ros_xyz_m[1];
    assert!(file.check_consistency(1e-9).is_err());
    let text = paper_example("t").to_toml_string().unwrap() + "\n[extra]\nkey = 1\n";
    assert!(CalibrationFile::from_toml_str(&text, "x.toml".as_ref()).is_err());
}

#[test]
fn writes_atomically_and_keeps_every_previous_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calibration.toml");
    let first = paper_example("2026-12-12T22:00:00Z");
    assert_eq!(first.write_atomic(&path).unwrap(), None);
    assert_eq!(CalibrationFile::read(&path).unwrap(), first);

    let second = paper_example("2026-12-12T23:00:00Z");
    let moved = second.write_atomic(&path).unwrap().unwrap();
    assert!(moved.starts_with(dir.path().join("history")));
    assert_eq!(CalibrationFile::read(&moved).unwrap(), first);
    assert_eq!(CalibrationFile::read(&path).unwrap(), second);

    // A third file with the same `created` as the one it replaces: a new history name.
    let third = paper_example("2026-12-12T23:00:00Z");
    let moved2 = third.write_atomic(&path).unwrap().unwrap();
    assert_ne!(moved, moved2);
    assert_eq!(CalibrationFile::read(&moved).unwrap(), first);
    assert_eq!(CalibrationFile::read(&moved2).unwrap(), second);
    // No temporary files left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

/// Stops the write after one step, as a crash there would, and records what a reader of the
/// folder sees at every step reached (before any clean-up of the error path).
struct CrashAfter {
    step: onesite::fsio::Step,
    path: std::path::PathBuf,
    seen: Vec<(onesite::fsio::Step, CalibrationFile, Vec<String>)>,
}

impl onesite::fsio::Steps for CrashAfter {
    fn after(&mut self, step: onesite::fsio::Step) -> std::io::Result<()> {
        let file = CalibrationFile::read(&self.path)
            .unwrap_or_else(|e| panic!("after {step:?} the path holds no valid file: {e}"));
        file.check_consistency(1e-9).unwrap();
        let history = std::fs::read_dir(self.path.parent().unwrap().join("history"))
            .map(|d| {
                d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        self.seen.push((step, file, history));
        if step == self.step {
            Err(std::io::Error::other("injected crash"))
        } else {
            Ok(())
        }
    }
}

#[test]
fn a_failure_at_each_step_of_the_write_leaves_a_valid_file() {
    use onesite::fsio::Step;
    let old = paper_example("2026-12-12T22:00:00Z");
    let mut new = paper_example("2026-12-13T08:00:00Z");
    new.mounting = MountingSection::new(
        &Rotation3::from_euler_angles(0.1, 0.2, 0.3),
        &Vector3::new(0.5, -0.25, 1.0),
    );
    new.exports = ExportsSection::new(
        &Rotation3::from_euler_angles(0.1, 0.2, 0.3),
        &Vector3::new(0.5, -0.25, 1.0),
    );
    assert_ne!(old, new);
    for crash in Step::ALL {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("calibration.toml");
        old.write_atomic(&path).unwrap();
        let mut hook = CrashAfter {
            step: crash,
            path: path.clone(),
            seen: Vec::new(),
        };
        let err = new.write_atomic_with(&path, &mut hook).unwrap_err();
        assert!(err.to_string().contains("injected crash"), "{err}");
        // Every step up to the crash was reached, in order.
        let reached: Vec<Step> = hook.seen.iter().map(|s| s.0).collect();
        let expected: Vec<Step> = Step::ALL.into_iter().filter(|s| *s <= crash).collect();
        assert_eq!(reached, expected);
        for (step, file, history) in &hook.seen {
            // The old file until the rename, the new one from it on.
            let want = if *step >= Step::Renamed { &new } else { &old };
            assert_eq!(file, want, "after {step:?}");
            // The old file is in history from the link on.
            let linked = *step >= Step::HistoryLinked;
            assert_eq!(
                history.len(),
                usize::from(linked),
                "after {step:?}: {history:?}"
            );
        }
        // After the failure (clean-up done) the path still holds a whole file.
        let after = CalibrationFile::read(&path).unwrap();
        assert_eq!(&after, if crash >= Step::Renamed { &new } else { &old });
        if crash >= Step::HistoryLinked {
            let kept = dir
                .path()
                .join("history")
                .join("calibration.2026-12-12T22_00_00Z.toml");
            assert_eq!(CalibrationFile::read(&kept).unwrap(), old);
        }
        // The next write goes through and keeps whatever was there.
        let moved = new.write_atomic(&path).unwrap().unwrap();
        assert_eq!(CalibrationFile::read(&moved).unwrap(), after);
        assert_eq!(CalibrationFile::read(&path).unwrap(), new);
    }
}

/// A lever arm written consistently in every representation but longer than any vehicle's
/// mounting is refused with its length (before: 1e15 m passed, and georef used it).
#[test]
fn a_consistent_but_impossible_lever_arm_is_refused_with_its_length() {
    let r = Rotation3::identity();
    for (t, ok) in [
        (Vector3::new(99.0, 0.0, 0.0), true),
        (Vector3::new(1e15, 0.0, 0.0), false),
        (Vector3::new(0.0, -80.0, 80.0), false),
    ] {
        let mut file = paper_example("2026-12-12T22:00:00Z");
        file.mounting = MountingSection::new(&r, &t);
        file.exports = ExportsSection::new(&r, &t);
        match file.check_consistency(1e-6) {
            Ok(()) => assert!(ok, "{t:?} accepted"),
            Err(e) => {
                assert!(!ok, "{t:?}: {e}");
                let text = e.to_string();
                assert!(
                    text.contains(&format!("{:.3} m long", t.norm())) && text.contains("100 m"),
                    "{text}"
                );
            }
        }
    }
}
