//! An observations CSV from text, reduced against the example station file.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::parse_observations_csv;

fuzz_target!(|data: &[u8]| {
    let text = onesite_fuzz::text(data);
    match parse_observations_csv(&text, Path::new("obs.csv")) {
        Ok(rows) => onesite_fuzz::reduce_against_example(rows),
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
