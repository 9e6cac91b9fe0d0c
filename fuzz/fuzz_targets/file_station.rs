//! The station file and observations, reduced: the input is the station TOML, a NUL byte,
//! then an observations CSV whose rows are assigned to the setups as `onesite survey` does.
#![no_main]
use std::path::{Path, PathBuf};

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::{parse_observations_csv, parse_station_file, reduce, SurveyInput};

fuzz_target!(|data: &[u8]| {
    let (station, obs) = match data.iter().position(|&b| b == 0) {
        Some(k) => (&data[..k], &data[k + 1..]),
        None => (data, &b""[..]),
    };
    let Ok(station) = std::str::from_utf8(station) else {
        return;
    };
    let Ok(file) = parse_station_file(station, Path::new("station.toml")) else {
        return;
    };
    let (setups, frame) = (file.setups, file.frame);
    let obs = String::from_utf8_lossy(obs);
    let Ok(mut rows) = parse_observations_csv(&obs, Path::new("obs.csv")) else {
        return;
    };
    if setups.is_empty() {
        return;
    }
    for row in &mut rows {
        if row.setup.is_none() {
            row.setup = Some(setups[0].setup.name().to_string());
        }
    }
    let input = SurveyInput {
        station_path: PathBuf::from("station.toml"),
        setups,
        frame,
        obs_paths: vec![PathBuf::from("obs.csv")],
        rows,
    };
    if let Err(e) = reduce(&input) {
        let _ = e.to_string();
    }
    let _ = onesite::survey_io::header_notes(&input);
});
