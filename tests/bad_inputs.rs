//! Bad-input classes that the protocol matrices and the CLI tests did not already cover (the
//! table in `RELIABILITY.md` names these and the older tests): wrong file type, non-UTF-8,
//! NaN / inf numbers, duplicate keys, missing columns. Each gets a typed error naming the file
//! (and key or line), and nothing already good is lost.

use std::path::Path;

use bytes::BytesMut;
use onesite::calib::file::{CalibFileError, CalibrationFile};
use onesite::calib::site::{read_survey_csv, SiteError, SiteFile};
use onesite::daemon::config::Config;
use onesite::scan::{ScanConfig, ScanDecoder, ScanEvent};
use onesite_poslv::{encode_group, Framer, Group, NavSolution, TimeDistance};
use onesite_rxp::packet::{Header, PpsSource, PpsSync};
use onesite_rxp::RxpWriter;

const SITE: &str = r#"
name = "depot"
target_radius_m = 0.05

[[targets]]
id = "T1"
ecef_m = [-2267000.0, 5009000.0, 3221000.0]
"#;

fn site_err(text: &str) -> SiteError {
    SiteFile::from_toml_str(text, Path::new("DIR/site.toml")).unwrap_err()
}

#[test]
fn site_nan_and_inf_numbers_are_refused_with_their_key() {
    assert!(SiteFile::from_toml_str(SITE, Path::new("site.toml")).is_ok());
    for (line, key) in [
        ("target_radius_m = nan", "target_radius_m"),
        ("target_radius_m = -inf", "target_radius_m"),
        ("target_radius_m = 0.0", "target_radius_m"),
        ("survey_sigma_m = inf", "survey_sigma_m"),
    ] {
        let text = if line.starts_with("target_radius_m") {
            SITE.replace("target_radius_m = 0.05", line)
        } else {
            SITE.replace(
                "target_radius_m = 0.05",
                &format!("target_radius_m = 0.05\n{line}"),
            )
        };
        let e = site_err(&text);
        assert!(
            matches!(&e, SiteError::Invalid { key: k, .. } if k == key),
            "{line}: {e}"
        );
        assert!(e.to_string().starts_with("DIR/site.toml: `"), "{e}");
    }
    let e = site_err(&format!("{SITE}\n[extract]\nmax_roundness = nan\n"));
    assert!(e.to_string().contains("extract.max_roundness"), "{e}");
    let e = site_err(&SITE.replace("id = \"T1\"", "id = \"T1\"\nsigma_m = nan"));
    assert!(e.to_string().contains("targets.T1.sigma_m"), "{e}");
    // A NaN coordinate: no finite coordinates.
    let t = SiteFile::from_toml_str(
        &SITE.replace("-2267000.0", "nan"),
        Path::new("DIR/site.toml"),
    )
    .unwrap();
    let e = t.surveyed_targets(Path::new("DIR/site.toml")).unwrap_err();
    assert!(matches!(e, SiteError::NoCoordinates { .. }), "{e}");
}

#[test]
fn site_duplicate_keys_are_a_toml_error_with_the_line() {
    let e = site_err(&SITE.replace(
        "target_radius_m = 0.05",
        "target_radius_m = 0.05\ntarget_radius_m = 0.06",
    ));
    let text = e.to_string();
    assert!(matches!(e, SiteError::Toml { .. }), "{text}");
    assert!(
        text.contains("line 4") && text.contains("duplicate"),
        "{text}"
    );
}

#[test]
fn survey_csv_nan_sigma_missing_column_and_inf_coordinate() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("survey.csv");
    let read = |text: &str| {
        std::fs::write(&path, text).unwrap();
        read_survey_csv(&path, 0.002)
    };
    let good = "id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,sigma_m\nT1,1,2,3,,,,0.003\n";
    assert_eq!(read(good).unwrap()[0].sigma_m, 0.003);
    let e = read("id,x_m,y_m,z_m,lat_deg,lon_deg,h_m,sigma_m\nT1,1,2,3,,,,NaN\n").unwrap_err();
    // Refused by the coordinate-CSV parser, naming the line, the field and the value.
    let text = e.to_string();
    assert!(
        text.contains("survey.csv:2") && text.contains("sigma_m") && text.contains("NaN"),
        "{e}"
    );
    let e = read("x_m,y_m,z_m\n1,2,3\n").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("survey.csv:1") && text.contains("`id`") && text.contains("missing column"),
        "{e}"
    );
    let e = read("id,x_m,y_m,z_m\nT1,inf,2,3\n").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("survey.csv:2") && text.contains("x_m") && text.contains("inf"),
        "{e}"
    );
}

#[test]
fn non_utf8_files_are_refused_by_every_reader_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    // Valid TOML up to a Latin-1 byte in a string.
    std::fs::write(&path, b"name = \"d\xe9p\xf4t\"\ntarget_radius_m = 0.05\n").unwrap();
    let shown = path.display().to_string();
    let e = SiteFile::read(&path).unwrap_err();
    assert!(
        matches!(e, SiteError::Io { .. }) && e.to_string().contains(&shown),
        "{e}"
    );
    let e = CalibrationFile::read(&path).unwrap_err();
    assert!(
        matches!(e, CalibFileError::Io { .. }) && e.to_string().contains(&shown),
        "{e}"
    );
    let e = Config::load(&path).unwrap_err();
    assert!(e.to_string().contains(&shown), "{e}");
    let e = onesite::survey_io::load(&path, &[]).unwrap_err();
    assert!(e.to_string().contains(&shown), "{e}");
}

#[test]
fn wrong_file_types_are_refused_by_the_parsers() {
    let p = Path::new("DIR/x.toml");
    // A site file given as the daemon config, as a calibration file, and the reverse.
    let e = Config::parse(SITE, p).unwrap_err().to_string();
    assert!(e.contains("DIR/x.toml"), "{e}");
    assert!(CalibrationFile::from_toml_str(SITE, p).is_err());
    let calib = include_str!("../fuzz/seeds-static/file_calibration/identity.toml");
    let c = CalibrationFile::from_toml_str(calib, p).unwrap();
    c.check_consistency(1e-9).unwrap();
    assert!(matches!(
        SiteFile::from_toml_str(calib, p),
        Err(SiteError::Toml { .. })
    ));
    // Binary bytes (an RXP preamble) given as text.
    let text = String::from_utf8_lossy(&onesite_rxp::PREAMBLE).into_owned();
    assert!(Config::parse(&text, p).is_err());
    assert!(onesite::survey_io::parse_station_toml(&text, p).is_err());
}

#[test]
fn calibration_file_with_nan_or_inf_fails_the_consistency_check() {
    let calib = include_str!("../fuzz/seeds-static/file_calibration/identity.toml");
    let p = Path::new("DIR/calibration.toml");
    for bad in ["nan", "inf", "1e308"] {
        let text = calib.replacen("lever_arm_m = [0.0,", &format!("lever_arm_m = [{bad},"), 1);
        let c = CalibrationFile::from_toml_str(&text, p).unwrap();
        let e = c.check_consistency(1e-9).unwrap_err();
        assert!(
            matches!(e, CalibFileError::Inconsistent { .. }),
            "{bad}: {e}"
        );
    }
    let dup = calib.replacen("sigma0 = 1.0", "sigma0 = 1.0\nsigma0 = 2.0", 1);
    let e = CalibrationFile::from_toml_str(&dup, p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("duplicate"), "{e}");
}

#[test]
fn daemon_config_duplicate_key_is_refused_with_its_line() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("config/onesite.toml"))
            .unwrap();
    let (first, _) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.starts_with('[') && l.contains("pos"))
        .expect("a [pos] table");
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(first + 1, "keepalive_s = 5.0\nkeepalive_s = 6.0");
    let e = Config::parse(&lines.join("\n"), Path::new("DIR/onesite.toml"))
        .unwrap_err()
        .to_string();
    // The second `keepalive_s` is on the line after the first, two after the table header.
    let line = format!("DIR/onesite.toml:{}:", first + 3);
    assert!(e.contains(&line) && e.contains("duplicate"), "{e}");
}

/// The example daemon configuration as a TOML table.
fn example_config() -> toml::Table {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/onesite.toml");
    std::fs::read_to_string(path).unwrap().parse().unwrap()
}

/// The example configuration with `table.key = value` (a TOML value), as the daemon refuses it.
fn refused_with(table: &[&str], key: &str, value: &str) -> String {
    let mut doc = example_config();
    let mut t = &mut doc;
    for name in table {
        t = t
            .entry(*name)
            .or_insert_with(|| toml::Table::new().into())
            .as_table_mut()
            .unwrap();
    }
    let v = format!("v = {value}").parse::<toml::Table>().unwrap()["v"].clone();
    t.insert(key.into(), v);
    let text = toml::to_string(&doc).unwrap();
    match Config::parse(&text, Path::new("DIR/onesite.toml")) {
        Ok(_) => panic!("{}.{key} = {value} was accepted", table.join(".")),
        Err(e) => e.to_string(),
    }
}

#[test]
fn daemon_config_nan_inf_and_huge_numbers_are_refused_with_their_key() {
    for (table, key, value) in [
        ("pos", "keepalive_s", "nan"),
        ("site", "geofence_radius_m", "inf"),
        ("site", "geofence_radius_m", "1e300"),
        ("links", "backoff_first_s", "nan"),
        ("links", "backoff_max_s", "-inf"),
        ("deadlines", "scene_drain_s", "1e300"),
        ("sessions", "min_free_gb", "nan"),
        ("stop", "settle_s", "inf"),
    ] {
        let e = refused_with(&[table], key, value);
        let name = format!("{table}.{key}");
        assert!(
            e.contains("DIR/onesite.toml") && e.contains(&name),
            "{name} = {value}: {e}"
        );
    }
}

#[test]
fn daemon_config_scanner_limits_no_scanner_can_have_are_refused_with_their_name() {
    // Before this check, a NaN or reversed step limit passed and `plan_window` panicked
    // (`f64::clamp`) at the first coarse detection.
    for (key, value) in [
        ("theta_step_deg", "[0.0024, nan]"),
        ("phi_step_deg", "[0.5, 0.0024]"),
        ("line_field_deg", "[130.0, 30.0]"),
        ("line_rate_min_hz", "inf"),
        ("head_rate_max_deg_s", "0.0"),
    ] {
        let e = refused_with(&["scanner", "limits"], key, value);
        assert!(
            e.contains("DIR/onesite.toml") && e.contains(&format!("scanner.limits.{key}")),
            "{key} = {value}: {e}"
        );
    }
}

#[test]
fn scan_decoder_given_a_pos_capture_yields_nothing_and_counts_the_garbage() {
    let mut bytes = Vec::new();
    for _ in 0..50 {
        let nav = NavSolution::default();
        bytes.extend_from_slice(
            &encode_group(
                &Group::NavSolution(nav),
                &TimeDistance::gps_pos(1.0, 2.0, 0.0),
            )
            .unwrap(),
        );
    }
    let mut decoder = ScanDecoder::new(ScanConfig::default());
    let mut buf = BytesMut::from(&bytes[..]);
    let mut events = 0;
    loop {
        match decoder.decode_eof(&mut buf) {
            Ok(Some(ScanEvent::Echo(_))) => panic!("an echo from a POS file"),
            Ok(Some(_)) => events += 1,
            Ok(None) => break,
            Err(_) => {}
        }
    }
    assert_eq!(events, 0);
    let s = decoder.framer().stats();
    assert_eq!(s.packets, 0);
    assert_eq!(s.garbage_bytes, bytes.len() as u64, "{s:?}");
}

#[test]
fn pos_framer_given_an_rxp_stream_yields_no_frame_and_counts_every_byte() {
    let mut w = RxpWriter::new();
    w.preamble().header(&Header::default());
    for k in 0..100u64 {
        w.write(&PpsSync {
            source: PpsSource::PpsSync,
            systime: k * 1000,
            pps: k,
            utc: None,
            stream_offset: 0,
        });
    }
    let bytes = w.take();
    let mut framer = Framer::new();
    let mut buf = BytesMut::from(&bytes[..]);
    loop {
        match framer.decode_eof(&mut buf) {
            Ok(Some(f)) => panic!("a frame from an RXP stream: {f:?}"),
            Ok(None) => break,
            Err(_) => {}
        }
    }
    let s = framer.stats();
    assert_eq!(s.frames, 0);
    assert_eq!(s.bytes_discarded, bytes.len() as u64, "{s:?}");
}

#[test]
fn a_geoid_grid_that_is_a_device_or_not_a_grid_is_refused_before_it_is_read() {
    use onesite::survey_io::parse_coordinate_csv;
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("coords.csv");
    let text = |grid: &str| {
        format!(
            "# crs = \"EPSG:32633\"\n# height = \"orthometric\"\n# geoid_grid = \"{grid}\"\n\
             id,e_m,n_m,h_m\nA,601234.5,5340123.4,180.1\n"
        )
    };
    // A character device (endless bytes if read): refused at once, naming the file.
    let e = parse_coordinate_csv(&text("/dev/zero"), &csv, None).unwrap_err();
    let shown = e.to_string();
    assert!(
        shown.contains("/dev/zero") && shown.contains("not a regular file"),
        "{shown}"
    );
    // A directory.
    let e = parse_coordinate_csv(&text("."), &csv, None).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
    // A FIFO with no writer (opening it would wait for one).
    let fifo = dir.path().join("grid.fifo");
    match std::process::Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {
            let e = parse_coordinate_csv(&text("grid.fifo"), &csv, None).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
        _ => eprintln!("skipping the FIFO case: mkfifo is not available"),
    }
    // A regular file that is not a grid: the GTX parser's error, with the file.
    std::fs::write(dir.path().join("not.gtx"), b"id,e_m\n").unwrap();
    let e = parse_coordinate_csv(&text("not.gtx"), &csv, None).unwrap_err();
    assert!(e.to_string().contains("not.gtx"), "{e}");
    // The example grid is read.
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/survey/example_geoid.gtx"),
        dir.path().join("g.gtx"),
    )
    .unwrap();
    let file = parse_coordinate_csv(&text("g.gtx"), &csv, None).unwrap();
    assert_eq!(file.rows.len(), 1);
}

/// A site file's `survey_csv` (and a site, record or configuration file itself) naming a
/// device, a folder or a FIFO is refused by name before anything is read from it.
#[test]
fn a_survey_csv_that_is_a_device_or_a_folder_is_refused_before_it_is_read() {
    use onesite::calib::site::SiteFile;
    let dir = tempfile::tempdir().unwrap();
    let site_path = dir.path().join("site.toml");
    let mut names = vec!["/dev/zero".to_owned(), ".".to_owned()];
    let fifo = dir.path().join("targets.fifo");
    match std::process::Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => names.push("targets.fifo".to_owned()),
        _ => eprintln!("skipping the FIFO case: mkfifo is not available"),
    }
    for name in names {
        let text = format!("name = \"x\"\ntarget_radius_m = 0.05\nsurvey_csv = \"{name}\"\n");
        std::fs::write(&site_path, text).unwrap();
        let site = SiteFile::read(&site_path).unwrap();
        let e = site.surveyed_targets(&site_path).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{name}: {e}");
    }
    // The site file itself.
    let e = SiteFile::read(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/dev/zero") && e.contains("not a regular file but a device"),
        "{e}"
    );
}
