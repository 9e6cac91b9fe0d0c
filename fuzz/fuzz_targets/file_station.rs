//! The station file and observations, reduced: the input is the station TOML, a NUL byte,
//! then an observations CSV whose rows are assigned to the setups as `onesite survey` does.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::{parse_observations_csv, parse_station_file, reduce};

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
    let obs = String::from_utf8_lossy(obs);
    let Ok(rows) = parse_observations_csv(&obs, Path::new("obs.csv")) else {
        return;
    };
    let Some(input) = onesite_fuzz::survey_input(file, rows) else {
        return;
    };
    if let Err(e) = reduce(&input) {
        let _ = e.to_string();
    }
    let _ = onesite::survey_io::header_notes(&input);
});
