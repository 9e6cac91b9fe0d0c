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

#[test]
fn the_example_config_sets_session_retention_and_the_disk_reserve() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/onesite.toml");
    let config = Config::load(&path).unwrap();
    assert_eq!(config.sessions.keep, Some(30));
    assert_eq!(config.sessions.budget_bytes(), Some(200_000_000_000));
    assert_eq!(config.sessions.min_free_bytes(), 2_000_000_000);
    // Every key is optional: no count or budget limit, 1 GB reserve.
    let text = std::fs::read_to_string(&path).unwrap();
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("keep =") && !l.starts_with("budget_gb"))
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        .replace("min_free_gb = 2.0", "");
    let config = Config::parse(&without, &path).unwrap();
    assert_eq!(config.sessions.keep, None);
    assert_eq!(config.sessions.budget_bytes(), None);
    assert_eq!(config.sessions.min_free_bytes(), 1_000_000_000);
    // Out of range, named by its key.
    for (from, to, key) in [
        ("keep = 30", "keep = 0", "sessions.keep"),
        (
            "budget_gb = 200.0",
            "budget_gb = -1.0",
            "sessions.budget_gb",
        ),
        (
            "min_free_gb = 2.0",
            "min_free_gb = nan",
            "sessions.min_free_gb",
        ),
    ] {
        let err = Config::parse(&text.replace(from, to), &path).unwrap_err();
        assert!(err.to_string().contains(key), "{err}");
    }
    // A kebab-case key is refused with its snake_case name.
    let err = Config::parse(&text.replace("min_free_gb", "min-free-gb"), &path).unwrap_err();
    assert!(err.to_string().contains("min_free_gb"), "{err}");
}
