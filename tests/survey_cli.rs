//! `onesite survey` and its files: the examples in `config/survey/`, several setups, the
//! output, grid and orthometric inputs written back, and one clear error per kind of bad input.

use std::error::Error as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::Vector3;
use onesite::survey_io::{self, parse_targets_csv, SurveyFileError, SurveyedTarget};
use onesite_core::geodesy::{Ecef, Geodetic, LocalLevel};

fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/survey")
        .join(name)
}

fn onesite(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_onesite"))
        .args(args)
        .output()
        .expect("run onesite")
}

/// The error and its causes on one line, as the CLI prints them.
fn chain(e: &SurveyFileError) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}

fn target<'a>(targets: &'a [SurveyedTarget], id: &str) -> &'a SurveyedTarget {
    targets.iter().find(|t| t.id == id).expect(id)
}

const A: (f64, f64, f64) = (34.78, 113.65, 110.0);

fn ned_from_a(p: &Ecef) -> Vector3<f64> {
    LocalLevel::at(Geodetic::from_deg(A.0, A.1, A.2)).ned_of(p)
}

#[test]
fn example_single_setup_reduces_the_wall_of_targets() {
    let st = config("station.toml");
    let obs = config("observations.csv");
    let out = onesite(&[
        "survey",
        "--station",
        st.to_str().unwrap(),
        "--obs",
        obs.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("# reduction: n = s*sin(z)*cos(A)"), "{text}");
    assert!(text.contains("sin(zenith)"));
    assert!(text.contains("# distance: slant"));
    assert!(text.contains("# setup A: plumb line taken as the ellipsoid normal"));
    let targets = parse_targets_csv(&text, Path::new("stdout")).unwrap();
    assert_eq!(targets.len(), 9);
    // The example was made from targets on a wall 14 m north: T05 at (n 14, e 2, up 1.6) from
    // the mark, written with 1e-5 deg and 0.1 mm.
    let ned = ned_from_a(&target(&targets, "T05").ecef);
    assert!((ned - Vector3::new(14.0, 2.0, -1.6)).norm() < 2e-4, "{ned}");
    let ned = ned_from_a(&target(&targets, "T07").ecef);
    assert!(
        (ned - Vector3::new(14.0, -2.0, -2.6)).norm() < 2e-4,
        "{ned}"
    );
    // Geodetic columns agree with ECEF.
    let t = target(&targets, "T01");
    let g = Geodetic::from_deg(t.geodetic.lat_deg(), t.geodetic.lon_deg(), t.geodetic.h_m);
    assert!((g.to_ecef().0 - t.ecef.0).norm() < 1e-3);
}

#[test]
fn example_two_setups_with_obs_keys_backsight_point_and_deflection() {
    let st = config("two_setups.toml");
    let input = survey_io::load(&st, &[]).unwrap();
    assert_eq!(input.setups.len(), 2);
    let targets = survey_io::reduce(&input).unwrap();
    assert_eq!(targets.len(), 14);
    assert_eq!(target(&targets, "T11").setup, "B");
    // B's targets were made 12 m east of B (B is 20 m east of A) with the backsight on A.
    let ned = ned_from_a(&target(&targets, "T11").ecef);
    assert!((ned - Vector3::new(0.0, 32.0, -1.8)).norm() < 2e-3, "{ned}");
    // The prism: 1.8 m pole on the ground mark 6 m west and 8 m south of B.
    let ned = ned_from_a(&target(&targets, "P01").ecef);
    assert!((ned - Vector3::new(-8.0, 14.0, 0.0)).norm() < 2e-3, "{ned}");
    let notes = survey_io::header_notes(&input).join("\n");
    assert!(notes.contains("setup B: deflection of the vertical applied, xi = 2.100 arcsec"));
    assert!(notes.contains("setup B: oriented on backsight point ECEF"));
    assert!(notes.contains("setup A: oriented on backsight azimuth 37.51234000 deg"));
}

#[test]
fn setup_column_assigns_rows_and_output_file_is_written_whole() {
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("st.toml");
    let two = std::fs::read_to_string(config("two_setups.toml")).unwrap();
    // Same setups, without the obs keys (B's station as the example gives it).
    let no_obs: String = two
        .lines()
        .filter(|l| !l.starts_with("obs ="))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&st, no_obs).unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(
        &obs,
        "setup,id,hz_deg,zenith_deg,horiz_m\nA,N1,322.48766,90,10\nB,S1,90,90,5\n",
    )
    .unwrap();
    let out_path = dir.path().join("targets.csv");
    let out = onesite(&[
        "survey",
        "--station",
        st.to_str().unwrap(),
        "--obs",
        obs.to_str().unwrap(),
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_path).unwrap();
    assert!(text.contains("horizontal where given as horiz_m"), "{text}");
    let targets = parse_targets_csv(&text, &out_path).unwrap();
    // hz 322.48766 from a backsight at 37.51234 is due north: 10 m north of A, instrument height.
    let ned = ned_from_a(&target(&targets, "N1").ecef);
    assert!(
        (ned - Vector3::new(10.0, 0.0, -1.552)).norm() < 1e-4,
        "{ned}"
    );
    assert_eq!(target(&targets, "S1").setup, "B");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

/// Writes a station file and an observations file, and returns the load-and-reduce error.
fn error_of(station: &str, obs: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("st.toml");
    let ob = dir.path().join("obs.csv");
    std::fs::write(&st, station).unwrap();
    std::fs::write(&ob, obs).unwrap();
    let r = survey_io::load(&st, &[ob]).and_then(|i| survey_io::reduce(&i));
    let e = r.expect_err("must fail");
    chain(&e).replace(&dir.path().display().to_string(), "DIR")
}

const ST: &str = "[[setup]]\nname = \"A\"\nstation = { lat_deg = 34.78, lon_deg = 113.65, h_m = 110.0 }\ninstrument_height_m = 1.5\nbacksight_azimuth_deg = 10.0\n";
const OBS: &str = "id,hz_deg,zenith_deg,slant_m\n";

#[test]
fn bad_number_names_file_line_field_and_value() {
    let e = error_of(ST, &format!("{OBS}# comment\nT1,10,90,5\nT2,1O.5,90,5\n"));
    assert_eq!(
        e,
        "DIR/obs.csv:4: field `hz_deg`, value `1O.5`: not a number"
    );
    let e = error_of(ST, &format!("{OBS}T1,10,90,nan\n"));
    assert_eq!(
        e,
        "DIR/obs.csv:2: field `slant_m`, value `nan`: not a finite number"
    );
    let e = error_of(ST, &format!("{OBS}T1,10,,5\n"));
    assert_eq!(
        e,
        "DIR/obs.csv:2: field `zenith_deg`, value ``: missing value"
    );
}

#[test]
fn csv_structure_errors() {
    let e = error_of(ST, "id,hz_deg,slant_m\nT1,1,2\n");
    assert_eq!(
        e,
        "DIR/obs.csv:1: header, column `zenith_deg`: missing column"
    );
    let e = error_of(ST, "id,hz_deg,zenith_deg\nT1,1,2\n");
    assert!(
        e.starts_with("DIR/obs.csv:1: header, column `slant_m`: missing column"),
        "{e}"
    );
    let e = error_of(ST, "id,hz_deg,zenith_deg,slant_m,horiz_m\n");
    assert!(e.contains("not both"), "{e}");
    let e = error_of(ST, "id,hz_deg,zenith_deg,slant_m,prism\n");
    assert!(
        e.starts_with("DIR/obs.csv:1: header, column `prism`: unknown column"),
        "{e}"
    );
    let e = error_of(ST, &format!("{OBS}T1,1,90\n"));
    assert_eq!(e, "DIR/obs.csv:2: 3 fields where the header has 4");
}

#[test]
fn observation_out_of_range_and_duplicates() {
    let e = error_of(ST, &format!("{OBS}T1,10,190,5\n"));
    assert!(
        e.starts_with("DIR/obs.csv:2: target `T1`: zenith angle 190"),
        "{e}"
    );
    let e = error_of(ST, &format!("{OBS}T1,10,90,-5\n"));
    assert_eq!(e, "DIR/obs.csv:2: target `T1`: slant_m is negative (-5 m)");
    let e = error_of(ST, &format!("{OBS}T1,10,90,5\nT1,11,90,5\n"));
    assert!(
        e.starts_with("DIR/obs.csv:3: target `T1` was already observed at DIR/obs.csv:2"),
        "{e}"
    );
}

#[test]
fn toml_errors_name_the_line() {
    let unknown = ST.replace(
        "instrument_height_m = 1.5",
        "instrument_height_m = 1.5\ninstrument_hieght = 1.5",
    );
    let e = error_of(&unknown, OBS);
    assert!(e.starts_with("DIR/st.toml:"), "{e}");
    assert!(e.contains("unknown field `instrument_hieght`"), "{e}");
    let line: usize = e.split(':').nth(1).unwrap().parse().unwrap();
    assert!((1..=7).contains(&line), "{e}");
    let bad = ST.replace("1.5", "\"tall\"");
    let e = error_of(&bad, OBS);
    assert_eq!(
        e,
        "DIR/st.toml:4: field `instrument_height_m`: invalid type: string \"tall\", expected f64"
    );
    let bad = ST.replace("lat_deg = 34.78", "lat_deg = \"N34\"");
    let e = error_of(&bad, OBS);
    assert!(
        e.starts_with("DIR/st.toml:3: field `lat_deg`: invalid type"),
        "{e}"
    );
    let both = format!("{ST}backsight = {{ x_m = 1.0, y_m = 2.0, z_m = 3.0 }}\n");
    let e = error_of(&both, OBS);
    assert_eq!(
        e,
        "DIR/st.toml:1: setup `A`, field `backsight`: give exactly one of backsight_azimuth_deg and backsight"
    );
    let mixed = ST.replace("h_m = 110.0", "z_m = 110.0");
    let e = error_of(&mixed, OBS);
    assert!(
        e.contains("field `station`: give either lat_deg, lon_deg and h_m, or x_m, y_m and z_m"),
        "{e}"
    );
    let neg = ST.replace("1.5", "-1.5");
    let e = error_of(&neg, OBS);
    assert_eq!(
        e,
        "DIR/st.toml:1: setup `A`: instrument_height_m is negative (-1.5 m)"
    );
}

#[test]
fn setups_and_rows_must_match() {
    let two = format!("{ST}{}", ST.replace("name = \"A\"", "name = \"B\""));
    let e = error_of(&two, &format!("{OBS}T1,10,90,5\n"));
    assert!(
        e.contains("no `setup` column but the station file has 2 setups"),
        "{e}"
    );
    let e = error_of(&two, "setup,id,hz_deg,zenith_deg,slant_m\nC,T1,10,90,5\n");
    assert_eq!(
        e,
        "DIR/obs.csv:2: field `setup`, value `C`: no such setup in the station file (A, B)"
    );
    let dup = format!("{ST}{ST}");
    let e = error_of(&dup, OBS);
    assert!(
        e.contains("field `name`: already used by the setup at line 1"),
        "{e}"
    );
}

#[test]
fn cli_error_is_one_sentence_and_keeps_the_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("st.toml");
    let ob = dir.path().join("obs.csv");
    let out_path = dir.path().join("out.csv");
    std::fs::write(&st, ST).unwrap();
    std::fs::write(&ob, format!("{OBS}T1,10,90,5\nT2,10,90,x\n")).unwrap();
    std::fs::write(&out_path, "old").unwrap();
    let out = onesite(&[
        "survey",
        "--station",
        st.to_str().unwrap(),
        "--obs",
        ob.to_str().unwrap(),
        "-o",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("obs.csv:3: field `slant_m`, value `x`: not a number"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&out_path).unwrap(), "old");
    let missing = onesite(&["survey", "--station", "/nonexistent/st.toml"]);
    let stderr = String::from_utf8(missing.stderr).unwrap();
    assert!(
        stderr.starts_with("onesite: cannot read /nonexistent/st.toml: "),
        "{stderr}"
    );
}

#[test]
fn targets_file_reads_back_and_rejects_bad_rows() {
    let g = Geodetic::from_deg(34.78, 113.65, 110.0);
    let t = SurveyedTarget {
        id: "T1".into(),
        setup: "A".into(),
        ecef: g.to_ecef(),
        geodetic: g,
        frame: None,
    };
    let text = survey_io::format_targets_csv(&["a note".into()], std::slice::from_ref(&t));
    assert!(text.starts_with("# a note\nid,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup\nT1,"));
    let back = parse_targets_csv(&text, Path::new("t.csv")).unwrap();
    assert_eq!(back.len(), 1);
    assert_eq!((back[0].id.as_str(), back[0].setup.as_str()), ("T1", "A"));
    assert!((back[0].ecef.0 - t.ecef.0).norm() < 1e-4);
    let e = parse_targets_csv("id,x_m,y_m\nT1,1,2\n", Path::new("t.csv")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.csv:1: header, column `z_m`: missing column"
    );
    let e = parse_targets_csv("id,x_m,y_m,z_m\nT1,1,2,zz\n", Path::new("t.csv")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.csv:2: field `z_m`, value `zz`: not a finite number"
    );
}

/// The output's rows by id: every column by name.
fn table(
    text: &str,
) -> std::collections::HashMap<String, std::collections::HashMap<String, String>> {
    let mut r = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let row: std::collections::HashMap<String, String> = header
                .iter()
                .zip(rec.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect();
            (row["id"].clone(), row)
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, col: &str) -> f64 {
    row.get(col)
        .unwrap_or_else(|| panic!("no column {col}"))
        .parse()
        .unwrap()
}

/// The designed marks of the grid example (`core/scripts/gen_grid_example.py`, from PROJ).
fn design() -> Vec<(String, [f64; 3])> {
    let text = std::fs::read_to_string(config("grid_design.csv")).unwrap();
    table(&text)
        .into_iter()
        .map(|(id, r)| (id, [num(&r, "e_m"), num(&r, "n_m"), num(&r, "H_m")]))
        .collect()
}

#[test]
fn example_grid_station_with_gsi_reduces_to_the_designed_marks() {
    let st = config("grid_station.toml");
    let out = onesite(&["survey", "--station", st.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("# input CRS: EPSG:32633 (PROJ.4: +proj=utm +zone=33"),
        "{text}"
    );
    assert!(
        text.contains(
            "# input heights: orthometric, h = H + N with a constant geoid undulation N = 45.9 m"
        ),
        "{text}"
    );
    assert!(
        text.contains("\nid,x_m,y_m,z_m,lat_deg,lon_deg,h_m,setup,e_m,n_m,H_m,N_m\n"),
        "{text}"
    );
    let rows = table(&text);
    let design = design();
    assert_eq!(rows.len(), design.len());
    let mut worst = 0.0_f64;
    for (id, [e, n, h]) in &design {
        let r = &rows[id];
        let d = (num(r, "e_m") - e)
            .hypot(num(r, "n_m") - n)
            .hypot(num(r, "H_m") - h);
        // GSI-8: 1e-5 gon and 0.1 mm; GSI-16: 0.1 arcsec and 1e-4 mil; output to 0.1 mm.
        assert!(d < 1e-3, "{id}: {d} m");
        worst = worst.max(d);
        assert_eq!(num(r, "N_m"), 45.9);
        // Ellipsoidal = orthometric + undulation.
        assert!((num(r, "h_m") - num(r, "H_m") - 45.9).abs() < 2e-4);
    }
    println!(
        "grid example: worst {:.3} mm from the PROJ design",
        worst * 1e3
    );
    // The prisms: reflector heights from word 87 (mm for GSI-8, 1/10 mm for GSI-16).
    assert!(rows["P01"]["setup"] == "A" && rows["P02"]["setup"] == "C");
}

#[test]
fn control_file_and_geoid_grid_give_the_same_targets() {
    let a =
        survey_io::reduce(&survey_io::load(&config("grid_station.toml"), &[]).unwrap()).unwrap();
    let input = survey_io::load(&config("grid_control_station.toml"), &[]).unwrap();
    let notes = survey_io::header_notes(&input).join("\n");
    assert!(
        notes.contains("interpolated bilinearly in the geoid grid"),
        "{notes}"
    );
    assert!(
        notes.contains("example_geoid.gtx (GTX, lat 47.95 to 48.45 deg"),
        "{notes}"
    );
    let b = survey_io::reduce(&input).unwrap();
    assert_eq!(a.len(), b.len());
    for t in &a {
        let u = target(&b, &t.id);
        assert!((t.ecef.0 - u.ecef.0).norm() < 1e-5, "{}", t.id);
    }
}

#[test]
fn every_example_station_file_loads_and_reduces() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/survey");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let obs = if p.ends_with("station.toml") {
                vec![config("observations.csv")]
            } else {
                vec![]
            };
            let input = survey_io::load(&p, &obs).unwrap_or_else(|e| panic!("{}", chain(&e)));
            assert!(!survey_io::reduce(&input).unwrap().is_empty());
            seen += 1;
        }
    }
    assert!(seen >= 4, "{seen}");
}

#[test]
fn grid_site_file_and_coordinate_export_agree_with_the_survey() {
    use onesite::calib::SiteFile;
    let site_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/sites/grid-example/site.toml");
    let site = SiteFile::read(&site_path).unwrap();
    let from_site = site.surveyed_targets(&site_path).unwrap();
    assert_eq!(from_site.len(), 9);
    let surveyed =
        survey_io::reduce(&survey_io::load(&config("grid_station.toml"), &[]).unwrap()).unwrap();
    // The export holds the designed marks; the survey reduced them from GSI observations.
    for t in from_site.iter().filter(|t| t.id.starts_with('G')) {
        let s = target(&surveyed, &t.id);
        assert!((t.x_e_m - s.ecef.0).norm() < 1e-3, "{}", t.id);
    }
    // W01 is 21.4322 m east and 18.5433 m north of A in the grid, 1.377 m higher
    // (orthometric, constant undulation): check in A's local frame.
    let a = survey_io::load(&config("grid_station.toml"), &[])
        .unwrap()
        .setups[0]
        .setup
        .station_ecef();
    let w = from_site.iter().find(|t| t.id == "W01").unwrap();
    let ned = LocalLevel::at_ecef(a).ned_of(&Ecef(w.x_e_m));
    // Grid distances are ground distances times the point scale factor, 0.9996 (1 + x^2 /
    // 2R^2) = 0.999726 at 101 km from the central meridian.
    let ground = 21.4322_f64.hypot(18.5433) / 0.999726;
    assert!(
        (ned.xy().norm() - ground).abs() < 0.005,
        "{ned} vs {ground}"
    );
    assert!((-ned.z - 1.377).abs() < 0.01, "{ned}");
}

/// Writes a station file (and any extra files) and returns the load error.
fn station_error(station: &str, files: &[(&str, &[u8])]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("st.toml");
    std::fs::write(&st, station).unwrap();
    let ob = dir.path().join("obs.csv");
    std::fs::write(&ob, format!("{OBS}T1,10,90,5\n")).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let e = survey_io::load(&st, &[ob])
        .and_then(|i| survey_io::reduce(&i))
        .expect_err("must fail");
    chain(&e).replace(&dir.path().display().to_string(), "DIR")
}

const GRID_ST: &str = "crs = \"EPSG:32633\"\n\n[[setup]]\nname = \"A\"\nstation = { e_m = 601234.5678, n_m = 5340123.4567, h_m = 180.123 }\ninstrument_height_m = 1.6\nbacksight_azimuth_deg = 10.0\n";

#[test]
fn frame_key_errors_name_the_line_and_the_key() {
    let e = station_error(&GRID_ST.replace("EPSG:32633", "EPSG:4326"), &[]);
    assert_eq!(
        e,
        "DIR/st.toml:1: field `crs`: crs `EPSG:4326`: not a projected (grid) system"
    );
    let e = station_error(&format!("height = \"orthometric\"\n{GRID_ST}"), &[]);
    assert_eq!(
        e,
        "DIR/st.toml:1: field `height`: orthometric heights need geoid_undulation_m or geoid_grid"
    );
    let e = station_error(&format!("geoid_undulation_m = 45.0\n{GRID_ST}"), &[]);
    assert!(
        e.starts_with(
            "DIR/st.toml:1: field `height`: a geoid is given but heights are ellipsoidal"
        ),
        "{e}"
    );
    let e = station_error(&GRID_ST.replace("crs = \"EPSG:32633\"", "helmert = { tx_m = 1.0, ty_m = 0.0, tz_m = 0.0, rx_arcsec = 0.0, ry_arcsec = 0.0, rz_arcsec = 0.0, ds_ppm = 0.0 }"), &[]);
    assert!(
        e.contains("field `helmert`: a Helmert shift needs a `crs`"),
        "{e}"
    );
    let e = station_error(&GRID_ST.replace("crs = \"EPSG:32633\"\n", ""), &[]);
    assert_eq!(e, "DIR/st.toml:2: setup `A`, field `station`: grid coordinates e_m, n_m need a file-level `crs`");
    let e = station_error(
        &format!("height = \"orthometric\"\ngeoid_grid = \"g.gtx\"\n{GRID_ST}"),
        &[("g.gtx", b"short")],
    );
    assert!(e.starts_with("DIR/st.toml:2: field `geoid_grid`: DIR/g.gtx: geoid grid: 5 bytes, shorter than the 40-byte header"), "{e}");
    // A grid that does not cover the station: the point and the extent are named.
    let mut gtx = Vec::new();
    for v in [10.0f64, 10.0, 1.0, 1.0] {
        gtx.extend_from_slice(&v.to_be_bytes());
    }
    gtx.extend_from_slice(&2i32.to_be_bytes());
    gtx.extend_from_slice(&2i32.to_be_bytes());
    for _ in 0..4 {
        gtx.extend_from_slice(&40.0f32.to_be_bytes());
    }
    let e = station_error(
        &format!("height = \"orthometric\"\ngeoid_grid = \"g.gtx\"\n{GRID_ST}"),
        &[("g.gtx", &gtx)],
    );
    assert!(e.contains("setup `A`, field `station`: lat 48.206"), "{e}");
    assert!(
        e.contains("is outside the geoid grid (lat 10 to 11 deg, lon 10 to 11 deg)"),
        "{e}"
    );
    let e = station_error(
        &format!(
            "control = \"c.csv\"\n{}",
            GRID_ST.replace("station = {", "station_id = \"X\"\n#")
        ),
        &[("c.csv", b"id,e_m,n_m,h_m\nA,1,2,3\n")],
    );
    assert_eq!(
        e,
        "DIR/st.toml:4: setup `A`, field `station_id`: no point `X` in DIR/c.csv"
    );
}

#[test]
fn gsi_observations_and_their_errors() {
    let dir = tempfile::tempdir().unwrap();
    let st = dir.path().join("st.toml");
    std::fs::write(&st, ST).unwrap();
    let gsi = dir.path().join("obs.gsi");
    let run = |text: &str| {
        std::fs::write(&gsi, text).unwrap();
        survey_io::load(&st, std::slice::from_ref(&gsi))
            .and_then(|i| survey_io::reduce(&i))
            .map_err(|e| chain(&e).replace(&dir.path().display().to_string(), "DIR"))
    };
    let good = "110001+000000T1 21.323+01000000 22.323+09000000 31..00+00005000 \n";
    let t = run(good).unwrap();
    assert_eq!(t.len(), 1);
    assert_eq!(t[0].id, "T1");
    // 5 m horizontal at azimuth 10 + 10 deg, 1.5 m up (instrument height).
    let ned = ned_from_a(&t[0].ecef);
    let az = 20.0_f64.to_radians();
    assert!(
        (ned - Vector3::new(5.0 * az.cos(), 5.0 * az.sin(), -1.5)).norm() < 1e-6,
        "{ned}"
    );
    let e = run(&format!(
        "{good}110002+000000T2 21.329+01000000 22.323+09000000 31..00+00005000 \n"
    ))
    .unwrap_err();
    assert_eq!(e, "DIR/obs.gsi:2: word 2 `21.329+01000000`: unit digit `9` (position 6) is not an angle unit (2 gon, 3 deg, 4 DDD.MMSSS, 5 mil)");
    let e = run(&format!(
        "{good}\n110002+000000T2 21.323+01000000 22.323+09000000 31..00+0000x000 \n"
    ))
    .unwrap_err();
    assert_eq!(
        e,
        "DIR/obs.gsi:3: word 4 `31..00+0000x000`: data `0000x000` is not digits"
    );
    let e = run("110001+000000T1 21.323+0100000 22.323+09000000 31..00+00005000\n").unwrap_err();
    assert!(
        e.starts_with("DIR/obs.gsi:1: word 2 `21.323+0100000 2`: no blank after the word"),
        "{e}"
    );
    let e = run("110001+000000T1 21.323*01000000 22.323+09000000 31..00+00005000\n").unwrap_err();
    assert_eq!(
        e,
        "DIR/obs.gsi:1: word 2 `21.323*01000000`: position 7 is not a sign (+ or -)"
    );
    let e = run("110001+000000T1 22.323+09000000 31..00+00005000\n").unwrap_err();
    assert_eq!(
        e,
        "DIR/obs.gsi:1: the block has a distance but no word 21 (horizontal circle)"
    );
    let e = run("110001+000000T1 21.323+01000000 22.323+09000000 31..03+00005000\n").unwrap_err();
    assert!(
        e.contains("word 4 `31..03+00005000`: unit digit `3` (position 6) is not a length unit"),
        "{e}"
    );
    // Angle-only blocks (no distance) give no position and are skipped.
    let t = run(&format!(
        "110009+000000BS 21.323+00000000 22.323+09000000 \n{good}"
    ))
    .unwrap();
    assert_eq!(t.len(), 1);
}

#[test]
fn coordinate_exports_state_their_frame_and_name_bad_lines() {
    use onesite::calib::read_survey_csv;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.csv");
    let write = |t: &str| std::fs::write(&p, t).unwrap();
    let err = |t: &str| {
        write(t);
        read_survey_csv(&p, 0.001)
            .unwrap_err()
            .to_string()
            .replace(&dir.path().display().to_string(), "DIR")
    };
    // South hemisphere UTM with ellipsoidal heights: the export equals the geodetic point
    // (grid values from PROJ).
    write("# crs = \"EPSG:32756\"\nid,e_m,n_m,h_m\nS1,334368.6336,6250948.3454,58.0\n");
    let t = read_survey_csv(&p, 0.001).unwrap();
    let g = Geodetic::from_deg(-33.8688, 151.2093, 58.0).to_ecef();
    assert!(
        (t[0].x_e_m - g.0).norm() < 1e-3,
        "{}",
        (t[0].x_e_m - g.0).norm()
    );
    // The directive's value may be left unquoted.
    write("# crs = EPSG:32756\nid,e_m,n_m,h_m\nS1,334368.6336,6250948.3454,58.0\n");
    let u = read_survey_csv(&p, 0.001).unwrap();
    assert_eq!(u[0].x_e_m, t[0].x_e_m);
    assert_eq!(
        err("id,e_m,n_m,h_m\nS1,334368.6,6250948.3,58.0\n"),
        "DIR/c.csv:1: header, column `e_m`: grid columns need a `# crs = \"EPSG:...\"` line in the file"
    );
    assert_eq!(
        err("# note\n# crs = \"EPSG:99999\"\nid,e_m,n_m,h_m\n"),
        "DIR/c.csv:2: `crs`: crs `EPSG:99999`: `99999` is not an EPSG code number"
    );
    assert_eq!(
        err("# crs = \"EPSG:32755\"\nid,e_m,n_m,h_m\nS1,334368.6,6250948.3,58.0\nS2,33436B.6,6250948.3,58.0\n"),
        "DIR/c.csv:4: field `e_m`, value `33436B.6`: not a number"
    );
    assert_eq!(
        err("# crs = \"EPSG:32755\"\n# height = \"orthometric\"\nid,e_m,n_m,h_m\n"),
        "DIR/c.csv:2: `height`: orthometric heights need geoid_undulation_m or geoid_grid"
    );
}

#[test]
fn grid_bearing_orients_like_the_backsight_point() {
    // A to B of grid_station.toml: grid bearing atan2(dE, dN) in the grid.
    let bearing = (601_456.123_4_f64 - 601_234.567_8)
        .atan2(5_340_333.222_2 - 5_340_123.456_7)
        .to_degrees();
    let by_point = survey_io::load(&config("grid_station.toml"), &[]).unwrap();
    let text = std::fs::read_to_string(config("grid_station.toml"))
        .unwrap()
        .replacen(
            "backsight = { e_m = 601456.1234, n_m = 5340333.2222, h_m = 181.0 }",
            &format!("backsight_grid_bearing_deg = {bearing}"),
            1,
        );
    let st = survey_io::parse_station_file(&text, &config("grid_station.toml")).unwrap();
    let a = by_point.setups[0].setup.backsight_azimuth_rad();
    let b = st.setups[0].setup.backsight_azimuth_rad();
    // Equal up to the arc-to-chord correction of a 300 m line (< 0.1 arcsec); the meridian
    // convergence here is about 1.0 deg.
    assert!(
        (a - b).abs() * 206_265.0 < 0.2,
        "{} arcsec",
        (a - b) * 206_265.0
    );
    assert!(
        (a.to_degrees() - bearing - 1.0).abs() < 0.1,
        "{} vs {bearing}",
        a.to_degrees()
    );
    let e = survey_io::parse_station_file(
        &text.replace("crs = \"EPSG:32633\"", ""),
        Path::new("s.toml"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("station"), "{e}");
}
