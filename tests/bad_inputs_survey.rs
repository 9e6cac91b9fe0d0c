//! Bad inputs in the survey files a technician gives (station TOML, observations CSV and GSI,
//! the targets CSV, the site's survey CSV): duplicate keys and columns, NaN/inf/huge numbers,
//! non-UTF-8 text. Each is refused with the file, the line and the key or column named
//! (RELIABILITY.md, "Bad input classes").

use std::path::{Path, PathBuf};

use onesite::calib::site::read_survey_csv;
use onesite::survey_io::{
    load, parse_observation_file, parse_observations_csv, parse_station_toml, parse_targets_csv,
    reduce,
};

/// The error and its sources, as the command line prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    text
}

fn example(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_station_file_with_a_duplicate_key_is_refused_with_its_line() {
    let text = example("config/survey/station.toml");
    let bad = text.replacen(
        "instrument_height_m = 1.552\n",
        "instrument_height_m = 1.552\ninstrument_height_m = 1.6\n",
        1,
    );
    assert_ne!(bad, text);
    let line = bad
        .lines()
        .position(|l| l == "instrument_height_m = 1.6")
        .unwrap()
        + 1;
    let e = parse_station_toml(&bad, Path::new("DIR/station.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("DIR/station.toml:{line}")) && e.contains("duplicate"),
        "{e}"
    );
}

#[test]
fn a_station_file_with_nan_inf_or_huge_numbers_is_refused_with_the_setup_and_field() {
    let text = example("config/survey/station.toml");
    for (from, to, field) in [
        (
            "instrument_height_m = 1.552",
            "instrument_height_m = nan",
            "instrument",
        ),
        (
            "instrument_height_m = 1.552",
            "instrument_height_m = 1e300",
            "instrument",
        ),
        (
            "backsight_azimuth_deg = 37.51234",
            "backsight_azimuth_deg = inf",
            "azimuth",
        ),
        ("lat_deg = 34.78", "lat_deg = nan", "station"),
        ("h_m = 110.0", "h_m = -inf", "station"),
        ("backsight_hz_deg = 0.0", "backsight_hz_deg = 1e308", "hz"),
    ] {
        let bad = text.replacen(from, to, 1);
        assert_ne!(bad, text, "{from}");
        let e = match parse_station_toml(&bad, Path::new("DIR/station.toml")) {
            Ok(s) => panic!("{to}: accepted as {s:?}"),
            Err(e) => chain(&e),
        };
        assert!(
            e.contains("DIR/station.toml:") && e.to_lowercase().contains(field),
            "{to}: {e}"
        );
    }
}

#[test]
fn an_observations_file_with_a_column_given_twice_is_refused_naming_it() {
    let text = "id,hz_deg,zenith_deg,slant_m,hz_deg\nT01,1,90,10,2\n";
    let e = parse_observations_csv(text, Path::new("DIR/obs.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("DIR/obs.csv:1") && e.contains("hz_deg") && e.contains("column given twice"),
        "{e}"
    );
}

#[test]
fn observations_with_nan_inf_or_huge_numbers_are_refused_with_the_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let station = dir.path().join("station.toml");
    std::fs::write(&station, example("config/survey/station.toml")).unwrap();
    let obs = dir.path().join("obs.csv");
    for (row, column) in [
        ("T01,nan,90,10,0", "hz_deg"),
        ("T01,1,inf,10,0", "zenith_deg"),
        ("T01,1,90,1e300,0", "slant_m"),
        ("T01,1,90,10,-inf", "target_height_m"),
        ("T01,1,90,10,1e6", "target_height_m"),
    ] {
        let text = format!("id,hz_deg,zenith_deg,slant_m,target_height_m\nT00,1,90,10,0\n{row}\n");
        std::fs::write(&obs, text).unwrap();
        // Refused when the file is read (not a finite number) or when it is reduced (beyond
        // any instrument's range), naming the line either way.
        let e = match load(&station, std::slice::from_ref(&obs)).and_then(|input| reduce(&input)) {
            Ok(t) => panic!("{row}: accepted as {t:?}"),
            Err(e) => chain(&e),
        };
        let at = format!("{}:3", obs.display());
        assert!(e.contains(&at) && e.contains(column), "{row}: {e}");
    }
}

#[test]
fn a_targets_file_with_nan_or_inf_coordinates_is_refused_with_the_line_and_column() {
    for (row, column) in [
        ("T2,nan,2,3", "x_m"),
        ("T2,1,inf,3", "y_m"),
        ("T2,1,2,-inf", "z_m"),
    ] {
        let text = format!("id,x_m,y_m,z_m\nT1,1,2,3\n{row}\n");
        let e = parse_targets_csv(&text, Path::new("DIR/targets.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("DIR/targets.csv:3") && e.contains(column) && e.contains("finite"),
            "{row}: {e}"
        );
    }
}

/// Writes `bytes` as `name` in a new folder.
fn written(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

#[test]
fn non_utf8_survey_files_are_refused_naming_the_file() {
    // A Latin-1 byte in an id, in a survey CSV, an observations CSV and a GSI file.
    let (_d, csv) = written("survey.csv", b"id,x_m,y_m,z_m\nT\xe9,1,2,3\n");
    let e = read_survey_csv(&csv, 0.002).unwrap_err().to_string();
    assert!(e.contains(&csv.display().to_string()), "{e}");

    let station = example("config/survey/station.toml");
    let (dir, obs) = written("obs.csv", b"id,hz_deg,zenith_deg,slant_m\nT\xe9,1,90,10\n");
    let station_path = dir.path().join("station.toml");
    std::fs::write(&station_path, station).unwrap();
    let e = load(&station_path, std::slice::from_ref(&obs))
        .unwrap_err()
        .to_string();
    assert!(e.contains(&obs.display().to_string()), "{e}");

    let gsi = dir.path().join("obs.gsi");
    std::fs::write(&gsi, b"110001+0000T\xe901 21.324+09000000 \n").unwrap();
    let e = load(&station_path, std::slice::from_ref(&gsi))
        .unwrap_err()
        .to_string();
    assert!(e.contains(&gsi.display().to_string()), "{e}");
}

#[test]
fn a_gsi_block_with_a_word_given_twice_is_refused_with_its_line() {
    let good = example("config/survey/grid_obs_a.gsi");
    let first = good.lines().next().unwrap();
    // The block's word 21 (horizontal angle) given a second time.
    let hz = first
        .split_whitespace()
        .find(|w| w.starts_with("21"))
        .expect("a word 21");
    let twice = format!("{first} {hz}\n");
    let e = parse_observation_file(&twice, Path::new("DIR/obs.gsi"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("DIR/obs.gsi:1"), "{e}");
}

/// A control file that gives a point twice is refused where a setup names that point (before:
/// the first row was taken silently), with both lines; a column given twice in a coordinate
/// or targets CSV is refused naming it (before: the first was taken).
#[test]
fn control_points_or_coordinate_columns_given_twice_are_refused_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let station = dir.path().join("station.toml");
    std::fs::write(&station, example("config/survey/grid_control_station.toml")).unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/survey/example_geoid.gtx"),
        dir.path().join("example_geoid.gtx"),
    )
    .unwrap();
    let control = example("config/survey/grid_control.csv");
    let twice = format!("{control}A,601234.0,5340123.0,180.0\n");
    std::fs::write(dir.path().join("grid_control.csv"), &twice).unwrap();
    let e = match parse_station_toml(&std::fs::read_to_string(&station).unwrap(), &station) {
        Ok(s) => panic!("accepted: {s:?}"),
        Err(e) => chain(&e),
    };
    let last = twice.lines().count();
    assert!(
        e.contains("point `A` is given twice") && e.contains(&format!("and {last}")),
        "{e}"
    );

    let columns = "id,e_m,n_m,h_m,h_m\nA,601234.5678,5340123.4567,180.123,0\n\
                   B,601456.1234,5340333.2222,181.000,0\nC,601262.0,5340101.0,180.45,0\n";
    std::fs::write(dir.path().join("grid_control.csv"), columns).unwrap();
    let e = match parse_station_toml(&std::fs::read_to_string(&station).unwrap(), &station) {
        Ok(s) => panic!("accepted: {s:?}"),
        Err(e) => chain(&e),
    };
    assert!(e.contains("h_m") && e.contains("column given twice"), "{e}");

    let e = parse_targets_csv("id,x_m,y_m,z_m,x_m\nT1,1,2,3,4\n", Path::new("DIR/t.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("DIR/t.csv:1") && e.contains("x_m") && e.contains("column given twice"),
        "{e}"
    );
}

/// Ids and setup names that need CSV quoting (a comma, a quote, a leading `#`, a line break)
/// come back as written, through the targets reader and the site's survey reader (before: the
/// row got a field too many, or became a comment line, or a note line broke out of its `#`).
#[test]
fn ids_and_setups_that_need_quoting_survive_the_targets_file() {
    use onesite::survey_io::{format_targets_csv, SurveyedTarget};
    use onesite_core::geodesy::Ecef;
    let ecef = Ecef::new(4_000_000.0, 500_000.0, 4_900_000.0);
    let names = [
        ("T,01", "Pillar 3, north"),
        ("#T5", "plain"),
        ("\"T1\"", "a \"quoted\" setup"),
        ("T9", "two\nlines"),
    ];
    let targets: Vec<SurveyedTarget> = names
        .iter()
        .map(|(id, setup)| SurveyedTarget {
            id: id.to_string(),
            setup: setup.to_string(),
            ecef,
            geodetic: ecef.to_geodetic(),
            frame: None,
        })
        .collect();
    let text = format_targets_csv(&["setup two\nlines: station A".to_string()], &targets);
    let back =
        parse_targets_csv(&text, Path::new("t.csv")).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let got: Vec<(String, String)> = back
        .iter()
        .map(|t| (t.id.clone(), t.setup.clone()))
        .collect();
    let want: Vec<(String, String)> = names
        .iter()
        .map(|(i, s)| (i.to_string(), s.to_string()))
        .collect();
    assert_eq!(got, want, "{text}");
    let (_dir, path) = written("survey.csv", text.as_bytes());
    let site = read_survey_csv(&path, 0.002).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let ids: Vec<&str> = site.iter().map(|t| t.id.as_str()).collect();
    assert_eq!(ids, ["T,01", "#T5", "\"T1\"", "T9"], "{text}");
}
