//! An observations CSV from text, reduced against the example station file.
#![no_main]
use std::path::{Path, PathBuf};

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::{parse_observations_csv, parse_station_file, reduce, SurveyInput};

const STATION: &str = include_str!("../../config/survey/two_setups.toml");

fuzz_target!(|data: &[u8]| {
    let text = onesite_fuzz::text(data);
    let rows = match parse_observations_csv(&text, Path::new("obs.csv")) {
        Ok(rows) => rows,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let Ok(file) = parse_station_file(STATION, Path::new("station.toml")) else {
        return;
    };
    let (setups, frame) = (file.setups, file.frame);
    let mut rows = rows;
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
});
