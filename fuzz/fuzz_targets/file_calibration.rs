//! The calibration file from text: parse, consistency check, and write back.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::calib::file::CalibrationFile;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match CalibrationFile::from_toml_str(text, std::path::Path::new("fuzz.toml")) {
        Ok(file) => {
            let _ = file.check_consistency(1e-6).map_err(|e| e.to_string());
            let _ = file.to_toml_string();
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
