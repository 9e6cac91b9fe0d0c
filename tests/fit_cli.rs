//! `onesite fit` run as a binary on temporary CSV files: text and JSON output, automatic
//! matching, and CSV errors naming file, line and field.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Rotation3, Vector3};

const ANGLES_DEG: [f64; 3] = [178.9429, -0.0960, -60.1544];
const LEVER_M: [f64; 3] = [-1.3787, 0.3238, 0.3745];

/// Scanner-frame targets (m): an irregular layout around the scanner.
fn targets() -> Vec<Vector3<f64>> {
    [
        [8.1, 3.2, 1.1],
        [-6.5, 9.8, 2.4],
        [12.3, -4.4, -0.7],
        [-3.9, -11.2, 3.9],
        [5.5, 14.0, 0.2],
        [-13.1, 2.7, -1.5],
        [2.2, -7.9, 4.6],
        [9.7, 9.1, 2.9],
    ]
    .iter()
    .map(|p| Vector3::from(*p))
    .collect()
}

fn truth(p: &Vector3<f64>) -> Vector3<f64> {
    let [x, y, z] = ANGLES_DEG.map(f64::to_radians);
    Rotation3::from_euler_angles(x, y, z) * p + Vector3::from(LEVER_M)
}

/// Small fixed "noise" (deterministic, sub-millimetre) so the fit has residuals.
fn jitter(i: usize) -> Vector3<f64> {
    let s = [
        0.3e-3, -0.5e-3, 0.2e-3, 0.6e-3, -0.4e-3, 0.1e-3, -0.2e-3, 0.4e-3,
    ];
    Vector3::new(s[i % 8], s[(i + 3) % 8], s[(i + 5) % 8])
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn csv(rows: &[(String, Vector3<f64>)]) -> String {
    let mut s = String::from("id,x,y,z\n");
    for (id, p) in rows {
        s.push_str(&format!("{id},{:.5},{:.5},{:.5}\n", p.x, p.y, p.z));
    }
    s
}

fn onesite(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .output()
        .unwrap()
}

fn files(dir: &Path, outlier: Option<usize>) -> (PathBuf, PathBuf) {
    let t = targets();
    let from: Vec<_> = t
        .iter()
        .enumerate()
        .map(|(i, p)| (format!("T{i}"), *p))
        .collect();
    let to: Vec<_> = t
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let blunder = if Some(i) == outlier {
                Vector3::new(0.0, 0.06, 0.0)
            } else {
                Vector3::zeros()
            };
            (format!("T{i}"), truth(p) + jitter(i) + blunder)
        })
        .rev()
        .collect();
    (
        write(dir, "l.csv", &csv(&from)),
        write(dir, "v.csv", &csv(&to)),
    )
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn json_has_every_key_and_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let (l, v) = files(dir.path(), Some(5));
    let out = onesite(&[
        "fit",
        "--from",
        l.to_str().unwrap(),
        "--to",
        v.to_str().unwrap(),
        "--json",
    ]);
    let j = json_of(&out);
    for key in [
        "rotation",
        "quaternion_wxyz",
        "angles_deg",
        "translation_m",
        "residuals",
        "rms_m",
        "sigma0_m",
        "sigma_angles_deg",
        "sigma_translation_m",
        "outliers",
    ] {
        assert!(j.get(key).is_some(), "missing {key} in {j}");
    }
    for k in 0..3 {
        let a = j["angles_deg"][k].as_f64().unwrap();
        assert!((a - ANGLES_DEG[k]).abs() < 0.01, "angle {k}: {a}");
        let t = j["translation_m"][k].as_f64().unwrap();
        assert!((t - LEVER_M[k]).abs() < 0.002, "translation {k}: {t}");
        assert!(j["sigma_angles_deg"][k].as_f64().unwrap() > 0.0);
    }
    let rot = j["rotation"].as_array().unwrap();
    assert_eq!(rot.len(), 3);
    assert_eq!(rot[0].as_array().unwrap().len(), 3);
    let q: Vec<f64> = (0..4)
        .map(|k| j["quaternion_wxyz"][k].as_f64().unwrap())
        .collect();
    assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-9);
    // The planted 6 cm blunder on T5 is found by id and reported with its numbers.
    let outliers = j["outliers"].as_array().unwrap();
    assert_eq!(outliers.len(), 1, "{outliers:?}");
    assert_eq!(outliers[0]["id"], "T5");
    assert!(
        outliers[0]["test_statistic"].as_f64().unwrap()
            > outliers[0]["critical_value"].as_f64().unwrap()
    );
    assert_eq!(j["residuals"]["T5"]["used"], false);
    assert_eq!(j["residuals"]["T0"]["used"], true);
    assert!(j["residuals"]["T5"]["norm_m"].as_f64().unwrap() > 0.05);
    assert!(j["rms_m"].as_f64().unwrap() < 0.002);
}

#[test]
fn text_output_names_everything() {
    let dir = tempfile::tempdir().unwrap();
    let (l, v) = files(dir.path(), None);
    let out = onesite(&[
        "fit",
        "--from",
        l.to_str().unwrap(),
        "--to",
        v.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "rotation R",
        "quaternion (w, x, y, z)",
        "omega_x = +178.94",
        "translation t",
        "T7",
        "RMS",
        "sigma0",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    assert!(!text.contains("outlier"), "{text}");
}

#[test]
fn estimated_variance_and_alpha_options() {
    let dir = tempfile::tempdir().unwrap();
    let (l, v) = files(dir.path(), Some(2));
    let (l, v) = (l.to_str().unwrap(), v.to_str().unwrap());
    // The jitter is about 0.4 mm: stated 0.05 mm it is far too optimistic for chi-square...
    let tight = [
        "fit",
        "--from",
        l,
        "--to",
        v,
        "--json",
        "--sigma-from-mm",
        "0.05",
        "--sigma-to-mm",
        "0.05",
    ];
    let j = json_of(&onesite(&tight));
    assert!(
        j["outliers"].as_array().unwrap().len() > 1,
        "{}",
        j["outliers"]
    );
    // ... while the F test with the estimated variance factor removes only the blunder.
    let mut est = tight.to_vec();
    est.push("--estimated-variance");
    let j = json_of(&onesite(&est));
    let ids: Vec<_> = j["outliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["id"].clone())
        .collect();
    assert_eq!(ids, ["T2"]);
    assert!(j["outliers"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("F(3,"));
    // A bad alpha is refused with its value.
    let out = onesite(&["fit", "--from", l, "--to", v, "--alpha", "2"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("alpha = 2"));
}

#[test]
fn automatic_matching_ignores_the_ids() {
    let dir = tempfile::tempdir().unwrap();
    let t = targets();
    let from: Vec<_> = t
        .iter()
        .enumerate()
        .map(|(i, p)| (format!("scan{i}"), *p))
        .collect();
    // Survey: other names, other order, one target missing, one extra control point.
    let mut to: Vec<_> = t
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, p)| (format!("S{}", 100 + i), truth(p) + jitter(i)))
        .collect();
    to.swap(0, 4);
    to.push(("CP1".into(), Vector3::new(30.0, -20.0, 1.0)));
    let l = write(dir.path(), "l.csv", &csv(&from));
    let v = write(dir.path(), "v.csv", &csv(&to));
    let args = [
        "fit",
        "--from",
        l.to_str().unwrap(),
        "--to",
        v.to_str().unwrap(),
        "--json",
    ];
    // By id nothing pairs: a clear error.
    let out = onesite(&args);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 point pairs"));
    let mut auto = args.to_vec();
    auto.extend(["--match", "auto"]);
    let j = json_of(&onesite(&auto));
    assert_eq!(j["residuals"]["scan3"]["to_id"], "S103");
    assert_eq!(j["residuals"].as_object().unwrap().len(), 7);
    assert!(j["match"]["confidence"].as_f64().unwrap() > 0.5);
    assert!((j["angles_deg"][2].as_f64().unwrap() - ANGLES_DEG[2]).abs() < 0.01);
}

fn error_of(from: &str, to: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let l = write(dir.path(), "from.csv", from);
    let v = write(dir.path(), "to.csv", to);
    let out = onesite(&[
        "fit",
        "--from",
        l.to_str().unwrap(),
        "--to",
        v.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn csv_errors_name_file_line_and_field() {
    let good = "id,x,y,z\nA,1,2,3\nB,4,5,6\nC,7,8,10\nD,0,1,-1\n";
    let e = error_of("id,x,y,z\nA,1,2,3\nB,4,five,6\n", good);
    assert!(
        e.contains("from.csv:3") && e.contains("field `y`") && e.contains("five"),
        "{e}"
    );
    let e = error_of(good, "id,x,z\nA,1,2\n");
    assert!(e.contains("to.csv:1") && e.contains("column `y`"), "{e}");
    let e = error_of(good, "id,x,y,z\nA,1,2,3\nA,1,2,3\n");
    assert!(
        e.contains("to.csv:3") && e.contains("already used on line 2"),
        "{e}"
    );
    let e = error_of("id,x,y,z\nA,1,2\n", good);
    assert!(
        e.contains("from.csv:2") && e.contains("field `z` is missing"),
        "{e}"
    );
    let e = error_of("id,x,y,z\n", good);
    assert!(e.contains("from.csv: no data rows"), "{e}");
    let e = error_of("id,x,y,z\nA,1,2,inf\n", good);
    assert!(e.contains("field `z`"), "{e}");
    // Collinear: the solver's reason reaches the user.
    let line = "id,x,y,z\nA,0,0,0\nB,1,0,0\nC,2,0,0\nD,3,0,0\n";
    let e = error_of(line, line);
    assert!(e.contains("collinear"), "{e}");
}
