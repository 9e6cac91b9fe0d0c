//! `onesite run`: the acquisition daemon on the vehicle.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use tokio_util::sync::CancellationToken;

use crate::daemon::clock::{Clock, SystemClock};
use crate::daemon::config::Config;
use crate::daemon::run::{self as hub, RunOptions};
use crate::daemon::session::session_name;

/// Arguments of `onesite run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The configuration file (see `config/onesite.toml`).
    #[arg(long)]
    pub config: PathBuf,
    /// Stop after the first calibration file is written.
    #[arg(long)]
    pub once: bool,
}

/// Runs `onesite run` until interrupted (Ctrl-C / SIGINT).
pub fn run_daemon(args: RunArgs) -> anyhow::Result<ExitCode> {
    crate::sniff::expect_file(
        &args.config,
        &[crate::sniff::FileKind::Toml],
        "a configuration file (TOML)",
    )?;
    let config = Config::load(&args.config)?;
    init_tracing();
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let clock = Arc::new(SystemClock);
        let options = RunOptions {
            session_name: session_name(clock.now_ns()),
            session: onesite_acquisition::SessionPlan {
                calibrations: args.once.then_some(1),
                stops: None,
            },
            config_file: Some(args.config.clone()),
            ..RunOptions::default()
        };
        let cancel = CancellationToken::new();
        let stop = cancel.clone();
        tokio::spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                stop.cancel();
            }
        });
        let outcome = hub::run(config, clock, options, cancel).await?;
        println!("session: {}", outcome.session.display());
        println!("{}", outcome.status);
        if let Some((_, path)) = &outcome.calibration {
            println!("calibration written to {}", path.display());
        }
        Ok(ExitCode::SUCCESS)
    })
}

/// Runs `onesite run`.
pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    run_daemon(args)
}

/// Logs to stderr, filtered by `RUST_LOG` (default `info`).
pub fn init_tracing() {
    init_tracing_at("info");
}

/// Logs warnings and errors only (the demo prints its own progress).
pub fn init_tracing_quiet() {
    init_tracing_at("warn");
}

/// Logs to stderr at `level` unless `RUST_LOG` says otherwise; colours only on a terminal
/// (journald and log files get plain lines).
fn init_tracing_at(level: &str) {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr)
        .try_init();
}
