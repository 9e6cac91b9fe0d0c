//! `onesite run`: the acquisition daemon (filled by issue 7).

use std::process::ExitCode;

/// Arguments of `onesite run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {}

/// Runs `onesite run`.
pub fn run(_args: RunArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("run", 7)
}
