//! `onesite-sim`: runs the hardware simulators.
//!
//! ```text
//! onesite-sim pos|scanner|gnss|all --scenario FILE [--seed N] [--speed X]
//! onesite-sim capture --scenario FILE -o DIR [--seed N]
//! ```
//!
//! The live modes bind loopback ports (127.0.0.1, ephemeral unless given) and print one line
//! per endpoint (`pos.control 127.0.0.1:40123`, `gnss.tty /dev/pts/5`), then run until stopped.
#![forbid(unsafe_code)]

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use onesite_sim::capture::capture;
use onesite_sim::scenario::Window;
use onesite_sim::servers::{start, Which};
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

#[derive(Debug, clap::Args)]
struct Live {
    #[command(flatten)]
    common: Common,
    /// Simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Fault: probability per byte that a data-stream byte is corrupted.
    #[arg(long)]
    corrupt_byte_rate: Option<f64>,
    /// Fault: split socket writes at random offsets.
    #[arg(long)]
    split_writes: bool,
    /// Fault: drop the scanner data connection at this fraction of a frame scan.
    #[arg(long)]
    disconnect_scan_at: Option<f64>,
    /// Fault: stall the data streams from this simulated second ...
    #[arg(long, requires = "stall_for")]
    stall_at: Option<f64>,
    /// ... for this many seconds.
    #[arg(long, requires = "stall_at")]
    stall_for: Option<f64>,
    /// Fault: no PPS edges from this simulated second ...
    #[arg(long, requires = "pps_lost_for")]
    pps_lost_at: Option<f64>,
    /// ... for this many seconds.
    #[arg(long, requires = "pps_lost_at")]
    pps_lost_for: Option<f64>,
    /// Fault: the vehicle creeps during stops at this speed, m/s.
    #[arg(long)]
    creep_mps: Option<f64>,
    /// Fault: hide this target from the scanner (repeatable).
    #[arg(long = "occlude", value_name = "TARGET_ID")]
    occlude: Vec<String>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The POS LV simulator (control, real-time, logging, display ports).
    Pos(Live),
    /// The VZ-400 simulator (control and data ports).
    Scanner(Live),
    /// The GNSS time source (NMEA on a pseudo-terminal, PPS events).
    Gnss(Live),
    /// All three, on one simulated clock.
    All(Live),
    /// Writes the raw streams of the calibration stop to files, without sockets.
    Capture {
        #[command(flatten)]
        common: Common,
        /// Output folder (`--out` is accepted as an old spelling).
        #[arg(short = 'o', long, alias = "out", value_name = "DIR")]
        output: PathBuf,
    },
}

fn load(c: &Common) -> anyhow::Result<(Scenario, u64)> {
    let sc = Scenario::from_file(&c.scenario)?;
    let seed = c.seed.unwrap_or(sc.seed);
    Ok((sc, seed))
}

fn live(which: Which, args: Live) -> anyhow::Result<ExitCode> {
    let (mut sc, seed) = load(&args.common)?;
    if let Some(r) = args.corrupt_byte_rate {
        sc.faults.corrupt_byte_rate = r;
    }
    sc.faults.split_writes |= args.split_writes;
    if args.disconnect_scan_at.is_some() {
        sc.faults.disconnect_scan_at_fraction = args.disconnect_scan_at;
    }
    if let (Some(from_s), Some(duration_s)) = (args.stall_at, args.stall_for) {
        sc.faults.stall = Some(Window { from_s, duration_s });
    }
    if let (Some(from_s), Some(duration_s)) = (args.pps_lost_at, args.pps_lost_for) {
        sc.faults.pps_lost = Some(Window { from_s, duration_s });
    }
    if let Some(v) = args.creep_mps {
        sc.faults.creep_mps = v;
    }
    sc.faults.occluded_targets.extend(args.occlude);
    sc.validate()?;
    if args.speed.is_nan() || args.speed <= 0.0 {
        anyhow::bail!("--speed must be > 0");
    }
    let rt = tokio::runtime::Runtime::new().context("tokio runtime")?;
    rt.block_on(async move {
        let handles = start(which, sc, seed, args.speed).await?;
        for (name, addr) in handles.endpoints() {
            println!("{name} {addr}");
        }
        tokio::signal::ctrl_c()
            .await
            .context("waiting for ctrl-c")?;
        handles.shutdown().await;
        anyhow::Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}

fn main() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Pos(a) => live(Which::Pos, a),
        Command::Scanner(a) => live(Which::Scanner, a),
        Command::Gnss(a) => live(Which::Gnss, a),
        Command::All(a) => live(Which::All, a),
        Command::Capture {
            common,
            output: out,
        } => {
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
