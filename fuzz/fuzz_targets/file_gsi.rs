//! A Leica GSI observation file (GSI-8 and GSI-16 words) from text, reduced against the example
//! station file.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::{is_gsi, parse_gsi};

fuzz_target!(|data: &[u8]| {
    let text = onesite_fuzz::text(data);
    let _ = is_gsi(&text, Path::new("obs.txt"));
    match parse_gsi(&text, Path::new("obs.gsi")) {
        Ok(rows) => onesite_fuzz::reduce_against_example(rows),
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
