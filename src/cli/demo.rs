//! `onesite demo`: the whole pipeline against the simulators (filled by issue 7).

use std::process::ExitCode;

/// Arguments of `onesite demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {}

/// Runs `onesite demo`.
pub fn run(_args: DemoArgs) -> anyhow::Result<ExitCode> {
    super::not_built_yet("demo", 7)
}
