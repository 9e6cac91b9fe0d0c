//! `onesite fit`: rigid transformation between two point sets (filled by issue 4).

use std::process::ExitCode;

/// Arguments of `onesite fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {}

/// Runs `onesite fit`.
pub fn run(_args: FitArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("fit", 4)
}
