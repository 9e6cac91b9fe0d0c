//! Every daemon configuration in `config/` parses, and the site file it names loads.

use std::path::Path;

use onesite::calib::SiteFile;
use onesite::daemon::config::{Config, ConfigError};

#[test]
fn every_daemon_config_parses_and_its_site_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let config = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let site = SiteFile::read(&config.site.file).unwrap_or_else(|e| panic!("{e}"));
            assert!(!site.surveyed_targets(&config.site.file).unwrap().is_empty());
            seen += 1;
        }
    }
    assert!(seen >= 1, "no daemon configuration in {}", dir.display());
}

#[test]
fn a_typo_in_the_example_config_names_file_line_and_key() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/onesite.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("settle_s", "setle_s");
    let err = Config::parse(&text, &path).unwrap_err();
    let ConfigError::Parse { line, message, .. } = &err else {
        panic!("{err}")
    };
    let expected = text.lines().position(|l| l.starts_with("setle_s")).unwrap() + 1;
    assert_eq!(*line, expected);
    assert!(message.contains("setle_s"), "{message}");
    assert!(err.to_string().contains("onesite.toml"), "{err}");
}
