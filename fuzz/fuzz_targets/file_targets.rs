//! A surveyed-targets CSV from text, and the writer on what was read.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::{format_targets_csv, parse_targets_csv};

fuzz_target!(|data: &[u8]| {
    let text = onesite_fuzz::text(data);
    match parse_targets_csv(&text, Path::new("targets.csv")) {
        Ok(targets) => {
            let again = format_targets_csv(&[], &targets);
            let _ = parse_targets_csv(&again, Path::new("again.csv"));
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
