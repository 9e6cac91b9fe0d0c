//! `onesite survey`: total-station survey reduction of the targets to WGS-84 ECEF and geodetic
//! coordinates, and back to the station file's grid and heights when it gives them. File
//! formats: `crate::survey_io`; mathematics: `onesite_core::survey` and `onesite_core::crs`.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

use crate::survey_io;

/// Arguments of `onesite survey`.
#[derive(Debug, clap::Args)]
pub struct SurveyArgs {
    /// Station file (TOML): one `[[setup]]` table per instrument setup.
    #[arg(long, value_name = "STATION.toml")]
    pub station: PathBuf,
    /// Observations file: CSV (id,hz_deg,zenith_deg,slant_m[,target_height_m][,setup]) or
    /// Leica GSI-8/GSI-16 (`.gsi`, words 11, 21, 22, 31/32, 87); may be repeated, and may be
    /// left out when the setups name their own `obs` files.
    #[arg(long, value_name = "OBS.csv")]
    pub obs: Vec<PathBuf>,
    /// Output file (CSV); written whole or not at all. Default: standard output.
    #[arg(short = 'o', long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
}

/// Runs `onesite survey`.
pub fn run(args: SurveyArgs) -> anyhow::Result<ExitCode> {
    use crate::sniff::{expect_file, FileKind};
    expect_file(&args.station, &[FileKind::Toml], "a station file (TOML)")?;
    for obs in &args.obs {
        expect_file(
            obs,
            &[FileKind::Csv, FileKind::LeicaGsi],
            "an observations file (CSV or Leica GSI)",
        )?;
    }
    let input = survey_io::load(&args.station, &args.obs)?;
    let targets = survey_io::reduce(&input)?;
    let text = survey_io::format_targets_csv(&survey_io::header_notes(&input), &targets);
    match &args.output {
        Some(path) => {
            // Whole or not at all (`crate::fsio`): a failure leaves the old file in place.
            crate::fsio::write(path, text.as_bytes(), crate::fsio::Options::default())?;
            eprintln!(
                "onesite survey: {} targets from {} setups written to {}",
                targets.len(),
                input.setups.len(),
                path.display()
            );
        }
        None => std::io::stdout()
            .lock()
            .write_all(text.as_bytes())
            .context("cannot write to standard output")?,
    }
    Ok(ExitCode::SUCCESS)
}
