//! `onesite-sim`: runs the hardware simulators.
//!
//! ```text
//! onesite-sim pos|scanner|gnss|all --scenario FILE [--seed N] [--speed X]
//! onesite-sim capture --scenario FILE --out DIR [--seed N]
//! ```
//!
//! The live modes bind loopback ports (127.0.0.1, ephemeral unless given) and print one line
//! per endpoint (`pos.control 127.0.0.1:40123`, `gnss.tty /dev/pts/5`), then run until stopped.
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use onesite_sim::capture::capture;
use onesite_sim::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "onesite-sim",
    about = "POS LV, VZ-400 and GNSS time-source simulators"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct Common {
    /// Scenario file (TOML).
    #[arg(long, value_name = "FILE")]
    scenario: PathBuf,
    /// Seed of every random stream (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Writes the raw streams of the calibration stop to files, without sockets.
    Capture {
        #[command(flatten)]
        common: Common,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

fn load(c: &Common) -> anyhow::Result<(Scenario, u64)> {
    let sc = Scenario::from_file(&c.scenario)?;
    let seed = c.seed.unwrap_or(sc.seed);
    Ok((sc, seed))
}

fn main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Capture { common, out } => {
            let (sc, seed) = load(&common)?;
            let c = capture(&sc, seed)?;
            c.write_to(&out)?;
            let t = c.truth.capture.as_ref();
            println!(
                "capture {}: {} shots, {} echoes, pos.bin {} B, scan.rxp {} B, nmea.log {} B",
                out.display(),
                t.map_or(0, |t| t.shots),
                t.map_or(0, |t| t.echoes),
                c.pos_bin.len(),
                c.scan_rxp.len(),
                c.nmea_log.len()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
