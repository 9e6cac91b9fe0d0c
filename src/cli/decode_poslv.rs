//! `onesite decode poslv`: POS LV recording to JSON lines (filled by issue 2).

use std::process::ExitCode;

/// Arguments of `onesite decode poslv`.
#[derive(Debug, clap::Args)]
pub struct DecodePoslvArgs {}

/// Runs `onesite decode poslv`.
pub fn run(_args: DecodePoslvArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("decode poslv", 2)
}
