//! `onesite decode rxp`: RXP stream to JSON lines (filled by issue 3).

use std::process::ExitCode;

/// Arguments of `onesite decode rxp`.
#[derive(Debug, clap::Args)]
pub struct DecodeRxpArgs {}

/// Runs `onesite decode rxp`.
pub fn run(_args: DecodeRxpArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("decode rxp", 3)
}
