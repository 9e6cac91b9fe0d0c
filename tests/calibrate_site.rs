//! Every example site file under `config/sites/` parses (unknown keys are errors) and resolves
//! its targets; the example depot matches the test-side synthetic site, whose ECEF coordinates
//! were computed here independently of the site file's generator.

mod calibrate_support;

use std::path::{Path, PathBuf};

use onesite::calib::SiteFile;
use rand::SeedableRng;

fn site_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            site_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

#[test]
fn every_example_site_parses_and_resolves_its_targets() {
    let mut files = Vec::new();
    site_files(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/sites")),
        &mut files,
    );
    assert!(files.len() >= 2, "{files:?}");
    for f in &files {
        let site = SiteFile::read(f).unwrap_or_else(|e| panic!("{e}"));
        let targets = site.surveyed_targets(f).unwrap_or_else(|e| panic!("{e}"));
        assert!(targets.len() >= 4, "{}", f.display());
        assert!(site.extract_config().target_radius_m > 0.0);
    }
}

#[test]
fn example_depot_is_the_synthetic_site() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/sites/example-depot.toml"
    ));
    let site = SiteFile::read(path).unwrap();
    let from_file = site.surveyed_targets(path).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let synthetic = calibrate_support::world::survey(&mut rng);
    assert_eq!(from_file.len(), synthetic.len());
    for (a, b) in from_file.iter().zip(&synthetic) {
        assert_eq!(a.id, b.id);
        // The synthetic survey carries 1 mm noise per axis.
        assert!((a.x_e_m - b.x_e_m).norm() < 0.006, "{}", a.id);
    }
}
