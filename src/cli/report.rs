//! `onesite report CAL.toml [-o report.html]`: the calibration report as one self-contained
//! HTML file ([`crate::report`]); also what `onesite calibrate` records for it (input files
//! with size and SHA-256, scanner and POS identity, tolerances) and its `--report FILE`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use crate::calib::file::CalibrationFile;
use crate::calib::provenance::{rxp_identity, InputFile, StreamDigest, Tolerances};
use crate::calib::SiteFile;
use crate::report::{find_previous, history_dir, render, Report};

/// Arguments of `onesite report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The calibration file (`onesite calibrate` or the daemon wrote it).
    #[arg(value_name = "CAL.toml")]
    pub calibration: PathBuf,
    /// Where to write the report (default: the calibration file's name with `.html`).
    #[arg(short, long, value_name = "report.html")]
    pub output: Option<PathBuf>,
    /// Judge against this site file's `[tolerances]` instead of those recorded in the
    /// calibration file.
    #[arg(long, value_name = "SITE.toml")]
    pub site: Option<PathBuf>,
}

/// Runs `onesite report`.
pub fn run(args: ReportArgs) -> anyhow::Result<ExitCode> {
    let file = CalibrationFile::read(&args.calibration)?;
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| args.calibration.with_extension("html"));
    let site = match &args.site {
        Some(p) => Some((p.as_path(), SiteFile::read(p)?)),
        None => None,
    };
    write_report(&args.calibration, &file, &out, site)?;
    println!("report written: {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// Renders the report of `file` (read from, or written to, `cal_path`: its `history/` gives
/// the previous calibration) into `out`. With a site, its `[tolerances]` (defaults for absent
/// keys) replace those recorded in the file.
pub fn write_report(
    cal_path: &Path,
    file: &CalibrationFile,
    out: &Path,
    site: Option<(&Path, SiteFile)>,
) -> anyhow::Result<()> {
    let mut report = Report::new(file, &cal_path.display().to_string());
    if let Some((path, site)) = site {
        report.tolerances = site.tolerances.unwrap_or_default();
        report.tolerance_source = match site.tolerances {
            Some(_) => format!("from the site file {}", path.display()),
            None => format!(
                "the defaults (the site file {} has no [tolerances])",
                path.display()
            ),
        };
    }
    report.previous = find_previous(cal_path, &file.calibration.created);
    report.history_dir = Some(history_dir(cal_path).display().to_string());
    let html = render(&report);
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(out, html).with_context(|| format!("writing {}", out.display()))?;
    Ok(())
}

/// What `onesite calibrate` read, for the calibration file's `[inputs]`.
#[derive(Debug, Clone, Copy)]
pub struct CalibrateInputs<'a> {
    /// The scenes, stop by stop.
    pub scenes: &'a [PathBuf],
    /// Their size, hash and first bytes, taken as they were read (one per scene).
    pub scene_digests: &'a [StreamDigest],
    /// The POS recording.
    pub pos: &'a Path,
    /// The targets CSV, if given.
    pub targets: Option<&'a Path>,
    /// The site file, if given.
    pub site: Option<&'a Path>,
    /// The POS's Group 99 system version, when the recording had one.
    pub pos_identity: Option<&'a str>,
}

/// Records the input files (size, SHA-256), each stop's scanner identity (the scene's RXP
/// `header`), the POS identity and the tolerances (the site's, or the defaults) in `file`.
pub fn record_inputs(
    file: &mut CalibrationFile,
    inputs: &CalibrateInputs<'_>,
) -> anyhow::Result<()> {
    let hash = |role: &str, path: &Path| {
        InputFile::read_with_head(role, path).with_context(|| format!("reading {}", path.display()))
    };
    let mut files = Vec::new();
    anyhow::ensure!(
        inputs.scenes.len() == inputs.scene_digests.len(),
        "{} scenes but {} scene digests",
        inputs.scenes.len(),
        inputs.scene_digests.len()
    );
    for (i, (scene, digest)) in inputs.scenes.iter().zip(inputs.scene_digests).enumerate() {
        if let Some(stop) = file.inputs.stops.iter_mut().find(|s| s.stop as usize == i) {
            stop.scanner = rxp_identity(&digest.head);
        }
        files.push(InputFile::of_digest(&format!("scene {i}"), scene, digest));
    }
    files.push(hash("pos", inputs.pos)?.0);
    let mut tolerances = Tolerances::default();
    if let Some(site) = inputs.site {
        files.push(hash("site", site)?.0);
        let parsed = SiteFile::read(site)?;
        if let Some(csv) = &parsed.survey_csv {
            let csv = site.parent().unwrap_or(Path::new("")).join(csv);
            if inputs.targets.is_none() {
                files.push(hash("survey csv (site)", &csv)?.0);
            }
        }
        tolerances = parsed.tolerances.unwrap_or_default();
    }
    if let Some(targets) = inputs.targets {
        files.push(hash("targets", targets)?.0);
    }
    file.inputs.files = files;
    file.inputs.pos_identity = inputs.pos_identity.map(str::to_owned);
    file.tolerances = Some(tolerances);
    Ok(())
}
