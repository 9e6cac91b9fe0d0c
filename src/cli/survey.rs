//! `onesite survey`: total-station survey reduction (filled by issue 4).

use std::process::ExitCode;

/// Arguments of `onesite survey`.
#[derive(Debug, clap::Args)]
pub struct SurveyArgs {}

/// Runs `onesite survey`.
pub fn run(_args: SurveyArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("survey", 4)
}
