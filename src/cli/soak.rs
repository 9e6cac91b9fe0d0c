//! `onesite soak`: consecutive calibration stops in one daemon run against the in-process
//! simulators, faults drawn at random per stop, one line per stop and a verdict; exit 1 when a
//! check fails.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use onesite_sim::scenario::Scenario;

use crate::demo::soak::{self, SoakOptions, MEMORY_GROWTH_LIMIT_KIB};
use crate::demo::Speed;

/// The small site, built in so that the soak runs from anywhere.
const SMALL_SCENARIO: &str = include_str!("../../config/sim/small.toml");

/// Arguments of `onesite soak`.
#[derive(Debug, clap::Args)]
pub struct SoakArgs {
    /// Calibration stops.
    #[arg(long, default_value_t = 50)]
    pub stops: usize,
    /// Seed of the simulators and of the faults drawn.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated seconds per wall-clock second, or `max` (the default): unpaced, the simulators
    /// producing as fast as the daemon consumes on one simulated clock.
    #[arg(long, value_parser = Speed::parse, default_value = "max")]
    pub speed: Speed,
    /// Length of each stop, simulated s.
    #[arg(long, default_value_t = 120.0)]
    pub stop_s: f64,
    /// The scan deadline's margin, simulated s (host s times the speed).
    #[arg(long, default_value_t = 40.0)]
    pub scan_margin_sim_s: f64,
    /// The memory check compares the end of this stop with the end of the last one.
    #[arg(long, default_value_t = 5)]
    pub memory_from_stop: usize,
    /// Scenario whose first calibration stop is repeated (default: `config/sim/small.toml`,
    /// built in).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Output folder (new or empty).
    #[arg(short = 'o', long, default_value = "onesite-soak")]
    pub output: PathBuf,
}

/// Runs `onesite soak`.
pub fn run(args: SoakArgs) -> anyhow::Result<ExitCode> {
    super::run_daemon::init_tracing_quiet();
    let base = match &args.scenario {
        Some(p) => Scenario::from_file(p)?,
        None => Scenario::from_toml_str(SMALL_SCENARIO)?,
    };
    let opts = SoakOptions {
        base,
        stops: args.stops,
        seed: args.seed,
        speed: args.speed,
        stop_s: args.stop_s,
        scan_margin_sim_s: args.scan_margin_sim_s,
        memory_from_stop: args.memory_from_stop,
        output: args.output.clone(),
    };
    eprintln!(
        "soak: {} stops of {} s, seed {}, speed {}, output {}",
        opts.stops,
        opts.stop_s,
        opts.seed,
        opts.speed,
        opts.output.display()
    );
    let runtime = opts
        .speed
        .runtime()
        .context("cannot start the async runtime")?;
    let report = runtime.block_on(soak::run(&opts, |line| println!("{line}")))?;
    println!(
        "stops: {} done, {} refused, {} abandoned, {} never ended, of {}",
        report.count("done"),
        report.count("refused"),
        report.count("abandoned"),
        report.count("never ended"),
        report.lines.len()
    );
    for (link, b) in &report.link_bytes {
        println!(
            "link {link}: {b}: {}",
            if b.balanced() {
                "balanced"
            } else {
                "NOT balanced"
            }
        );
    }
    let at = |k: usize| report.lines.get(k.saturating_sub(1)).and_then(|l| l.memory);
    if let (Some(a), Some(b)) = (
        at(opts.memory_from_stop),
        report.lines.last().and_then(|l| l.memory),
    ) {
        println!(
            "memory (this process, simulators included): end of stop {}: {a}; end of stop {}: {b}; peak growth {:.1} MiB (limit {:.0} MiB)",
            opts.memory_from_stop,
            report.lines.len(),
            b.peak_kib.saturating_sub(a.peak_kib) as f64 / 1024.0,
            MEMORY_GROWTH_LIMIT_KIB as f64 / 1024.0
        );
    }
    println!(
        "calibration files checked: {}; panics: {}; wall time {:.1} s for {:.0} s simulated; session {}",
        report.calibration_files,
        report.panics,
        report.wall_s,
        report.sim_s,
        report.session.display()
    );
    if report.failures.is_empty() {
        println!("soak passed");
        Ok(ExitCode::SUCCESS)
    } else {
        for f in &report.failures {
            println!("FAILED: {f}");
        }
        println!("soak failed: {} checks", report.failures.len());
        Ok(ExitCode::FAILURE)
    }
}
