//! The site file and its survey CSV: the input is the TOML, a NUL byte, then the CSV (written
//! to a per-process temporary file that the site's `survey_csv` is pointed at).
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::calib::site::SiteFile;

fuzz_target!(|data: &[u8]| {
    let (toml_part, csv_part) = match data.iter().position(|&b| b == 0) {
        Some(k) => (&data[..k], Some(&data[k + 1..])),
        None => (data, None),
    };
    let Ok(text) = std::str::from_utf8(toml_part) else {
        return;
    };
    let site_path = std::env::temp_dir().join(format!("onesite-fuzz-site-{}", std::process::id()));
    let Ok(mut site) = SiteFile::from_toml_str(text, &site_path.join("site.toml")) else {
        return;
    };
    let _ = site.extract_config();
    // Never follow a path from the input: the CSV is always our own file.
    site.survey_csv = None;
    if let Some(csv) = csv_part {
        let _ = std::fs::create_dir_all(&site_path);
        let csv_path = site_path.join("survey.csv");
        if std::fs::write(&csv_path, csv).is_ok() {
            site.survey_csv = Some(csv_path);
        }
    }
    if let Err(e) = site.surveyed_targets(&site_path.join("site.toml")) {
        let _ = e.to_string();
    }
});
