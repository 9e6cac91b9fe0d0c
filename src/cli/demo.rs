//! `onesite demo`: the README's main command. Starts the three simulators on loopback
//! ephemeral ports and the GNSS pseudo-terminal, runs the daemon against them exactly as
//! against hardware, and ends with `onesite-demo/calibration.toml` and a summary against the
//! simulator's truth.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use onesite_sim::scenario::Scenario;
use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

use crate::daemon::run::{self as hub, RunOptions};
use crate::demo::{
    apply_faults, daemon_config, demo_session, prepare_site, summarise, Speed, Truth,
};

/// The default scenario, built in so that the demo runs from anywhere.
const DEFAULT_SCENARIO: &str = include_str!("../../config/sim/default.toml");

/// Arguments of `onesite demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Scenario file (default: `config/sim/default.toml`, built in).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Seed of every random stream (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the true lever arm, m: `X,Y,Z`.
    #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
    pub lever_arm: Option<[f64; 3]>,
    /// Override the true boresight angles, deg: `WX,WY,WZ`.
    #[arg(long, value_parser = parse_triple, allow_hyphen_values = true)]
    pub boresight: Option<[f64; 3]>,
    /// Faults, e.g. `corrupt=1e-6,split,disconnect=0.4,pps-lost=60+20,creep=0.02,occlude=T03`.
    #[arg(long, default_value = "")]
    pub faults: String,
    /// Simulated seconds per wall-clock second, or `max`: unpaced, the simulators producing as
    /// fast as the daemon consumes on one simulated clock (`demo::pace`).
    #[arg(long, value_parser = Speed::parse, default_value = "8")]
    pub speed: Speed,
    /// Output folder (`--out` is accepted as an old spelling).
    #[arg(short = 'o', long, alias = "out", default_value = "onesite-demo")]
    pub output: PathBuf,
    /// How the calibration stop is scanned: `coarse-fine` (a coarse panorama, then a fine
    /// window per target) or `panorama` (the scenario's dense panorama only).
    #[arg(long, value_enum, default_value_t = DemoProcedure::CoarseFine)]
    pub procedure: DemoProcedure,
    /// Give up after this many wall-clock seconds.
    #[arg(long, default_value_t = 300.0)]
    pub timeout_s: f64,
}

/// `--procedure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DemoProcedure {
    /// Coarse panorama + fine windows.
    CoarseFine,
    /// One dense panorama.
    Panorama,
}

/// The scenario's calibration stops (at least 1).
fn calibration_stops(scenario: &Scenario) -> u32 {
    let n = scenario
        .vehicle
        .segments
        .iter()
        .filter(|s| s.calibration)
        .count();
    u32::try_from(n.max(1)).unwrap_or(u32::MAX)
}

fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{p}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("expected three numbers X,Y,Z, got {}", v.len()))
}

/// Runs `onesite demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<ExitCode> {
    super::run_daemon::init_tracing_quiet();
    let mut scenario = match &args.scenario {
        Some(p) => Scenario::from_file(p)?,
        None => Scenario::from_toml_str(DEFAULT_SCENARIO)?,
    };
    let seed = args.seed.unwrap_or(scenario.seed);
    if let Some(l) = args.lever_arm {
        scenario.mounting.lever_arm_m = l;
    }
    if let Some(b) = args.boresight {
        scenario.mounting.boresight_deg = b;
    }
    apply_faults(&mut scenario.faults, &args.faults)?;
    scenario.validate()?;
    let truth = Truth {
        lever_arm_m: scenario.mounting.lever_arm_m,
        boresight_deg: scenario.mounting.boresight_deg,
    };
    let out = args.output.clone();
    let started = Instant::now();
    let site = prepare_site(&scenario, seed, &out)?;
    eprintln!(
        "demo: scenario \"{}\", seed {seed}, speed {}; {} surveyed targets reduced to {}",
        scenario.name,
        args.speed,
        site.targets,
        site.targets_csv.display()
    );
    let runtime = args
        .speed
        .runtime()
        .context("cannot start the async runtime")?;
    let speed = args.speed.factor();
    let outcome = runtime.block_on(async {
        let clock = args.speed.clock();
        let sims = onesite_sim::servers::start_all_with_clock(
            scenario.clone(),
            seed,
            speed,
            Speed::host_clock(&clock),
        )
        .await?;
        for (name, addr) in sims.endpoints() {
            eprintln!("demo: simulator {name} {addr}");
        }
        let mut config = daemon_config(&sims, &scenario, &site, &out, speed)?;
        if args.procedure == DemoProcedure::Panorama {
            config.scanner.procedure = crate::daemon::config::ProcedureName::Panorama;
        }
        // Every calibration stop of the scenario is one stop of one calibration session.
        config.site.stops = calibration_stops(&scenario);
        let (phase_tx, mut phase_rx) = watch::channel(String::new());
        let sim_time = sims.sim_time();
        let progress = tokio::spawn(async move {
            while phase_rx.changed().await.is_ok() {
                let phase = phase_rx.borrow_and_update().clone();
                let sim_s = *sim_time.borrow();
                eprintln!(
                    "demo: [{:6.1} s wall, {sim_s:7.1} s simulated] {phase}",
                    started.elapsed().as_secs_f64()
                );
            }
        });
        let options = RunOptions {
            session_name: "session".into(),
            session: demo_session(&scenario),
            phase: Some(phase_tx),
            paused_clock: args.speed == Speed::Max,
            ..RunOptions::default()
        };
        let cancel = CancellationToken::new();
        // Wall-clock time, whatever the simulated clock does: a thread, not a tokio timer.
        let timeout = cancel.clone();
        let limit = Duration::from_secs_f64(args.timeout_s.max(1.0));
        std::thread::spawn(move || {
            std::thread::sleep(limit);
            timeout.cancel();
        });
        let outcome = hub::run(config, clock, options, cancel).await;
        let sim_s = *sims.sim_time().borrow();
        sims.shutdown().await;
        let _ = progress.await;
        anyhow::Ok((outcome?, sim_s))
    })?;
    let (outcome, sim_s) = outcome;
    match &outcome.calibration {
        Some((cal, path)) => {
            println!("{}", summarise(cal, &truth, &outcome.phases));
            println!(
                "{}",
                crate::demo::extraction_truth::extraction_truth(cal, &scenario)
            );
            println!(
                "calibration written to {} in {:.1} s wall, {sim_s:.1} s simulated (session folder {})",
                path.display(),
                started.elapsed().as_secs_f64(),
                outcome.session.display()
            );
            for r in outcome.failures() {
                println!("before it: {r}");
            }
            println!("status: {}", outcome.status);
            Ok(ExitCode::SUCCESS)
        }
        None => {
            for r in outcome.failures() {
                eprintln!("demo: {r}");
            }
            let why = match outcome.stops.last() {
                Some(last) if outcome.session_over => format!("{}: {}", last.stop, last.outcome),
                _ => format!(
                    "no calibration within {} s; last status: {}",
                    args.timeout_s, outcome.status
                ),
            };
            eprintln!(
                "demo: no calibration written after {:.1} s: {why}",
                started.elapsed().as_secs_f64()
            );
            Ok(ExitCode::from(2))
        }
    }
}
