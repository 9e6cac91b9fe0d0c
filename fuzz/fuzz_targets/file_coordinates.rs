//! A coordinate CSV (frame directives, then rows in ECEF, geodetic or grid coordinates) from
//! text, every row to ECEF. The file lies in a per-process folder holding the example GTX grid
//! as `g.gtx` (`config/survey/example_geoid.gtx`), so `geoid_grid = "g.gtx"` reaches the grid;
//! any other name the input gives is read as the user's file would be.
#![no_main]
use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use onesite::survey_io::parse_coordinate_csv;

const GRID: &[u8] = include_bytes!("../../config/survey/example_geoid.gtx");

fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("onesite-fuzz-coords-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(dir.join("g.gtx"), GRID);
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let text = onesite_fuzz::text(data);
    let file = match parse_coordinate_csv(&text, &folder().join("coords.csv"), None) {
        Ok(file) => file,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    for row in &file.rows {
        if let Err(e) = file.ecef_of(row) {
            let _ = e.to_string();
        }
    }
});
