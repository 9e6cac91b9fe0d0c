//! `onesite calibrate`: offline one-site calibration (filled by issue 6).

use std::process::ExitCode;

/// Arguments of `onesite calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {}

/// Runs `onesite calibrate`.
pub fn run(_args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("calibrate", 6)
}
