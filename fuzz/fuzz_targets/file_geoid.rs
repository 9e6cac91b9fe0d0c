//! A GTX geoid grid file: parsed, its undulation asked at points taken from the input's first
//! bytes (inside, on the edges and outside the grid), and written back (the same bytes).
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite_core::crs::GeoidGrid;

fuzz_target!(|data: &[u8]| {
    let grid = match GeoidGrid::from_gtx(data) {
        Ok(grid) => grid,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    assert_eq!(
        grid.to_gtx(),
        data,
        "a parsed grid writes back its own bytes"
    );
    let (lat_min, lon_min, lat_max, lon_max) = grid.extent_deg();
    let fractions = data.iter().take(16).map(|&b| f64::from(b) / 200.0 - 0.1);
    let mut last = None;
    for f in fractions {
        if let Some(g) = last.replace(f) {
            let lat = lat_min + (lat_max - lat_min) * g;
            let lon = lon_min + (lon_max - lon_min) * f;
            if let Ok(n) = grid.undulation_m(lat, lon) {
                let _ = n;
            }
        }
    }
    for (lat, lon) in [
        (f64::NAN, 0.0),
        (f64::INFINITY, 0.0),
        (lat_max, lon_max),
        (1e300, -1e300),
    ] {
        let _ = grid.undulation_m(lat, lon);
    }
});
