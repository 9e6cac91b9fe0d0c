//! `onesite status`: last status of a running daemon (filled by issue 7).

use std::process::ExitCode;

/// Arguments of `onesite status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {}

/// Runs `onesite status`.
pub fn run(_args: StatusArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("status", 7)
}
