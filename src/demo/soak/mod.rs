//! `onesite soak`: many calibration stops in one daemon run (one process, one session) against
//! the in-process simulators, each stop with faults drawn from a seed
//! ([`onesite_sim::soak`]), then the checks of [`checks`]: no panic, every stop ended done,
//! refused or abandoned with its typed reason (and logged so), every data link's bytes
//! accounted for, the peak resident memory bounded between two stops, and every calibration
//! file valid with each earlier one kept in `history/`.
//!
//! The simulators run in this process: the memory figures include them.

pub mod checks;
pub mod memory;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use onesite_acquisition::{SessionPlan, StopOutcome, StopRecord};
use onesite_sim::scenario::Scenario;
use onesite_sim::soak::{describe, soak_scenario, SoakStop};
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

use crate::daemon::drivers::meter::ByteBalance;
use crate::daemon::run::{self as hub, RunOptions};
use crate::demo::{daemon_config, prepare_site, Speed};
use memory::Memory;

pub use checks::{SoakFailure, MEMORY_GROWTH_LIMIT_KIB};

/// What a soak runs.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// The scenario whose first calibration stop is repeated.
    pub base: Scenario,
    /// Calibration stops.
    pub stops: usize,
    /// Seed of the simulators and of the faults drawn.
    pub seed: u64,
    /// Simulated seconds per wall-clock second, or unpaced ([`Speed::Max`]: the caller runs
    /// [`run`] on [`Speed::runtime`]).
    pub speed: Speed,
    /// Length of each stop, simulated s.
    pub stop_s: f64,
    /// The scan deadline's margin, simulated s (the daemon's `deadlines.scan_margin_s` is
    /// this divided by the speed factor).
    pub scan_margin_sim_s: f64,
    /// The memory check runs from the end of this stop to the end of the last one (1-based).
    pub memory_from_stop: usize,
    /// Output folder (must be new or empty).
    pub output: PathBuf,
}

/// How one planned stop went.
#[derive(Debug, Clone)]
pub struct StopLine {
    /// The planned stop (1-based) and its faults.
    pub plan: SoakStop,
    /// How the daemon's stop in its visit ended (`None`: no stop ended there).
    pub outcome: Option<StopOutcome>,
    /// Daemon stops declared in this planned stop that ended (1 when all is well).
    pub daemon_stops: usize,
    /// Memory at the end of the stop.
    pub memory: Option<Memory>,
    /// Simulated time the stop ended, s after the start.
    pub ended_sim_s: Option<f64>,
}

impl StopLine {
    /// `done`, `refused`, `abandoned`, `kept`, or `never ended`.
    pub fn outcome_name(&self) -> &'static str {
        match &self.outcome {
            Some(o) => checks::outcome_name(o),
            None => "never ended",
        }
    }

    /// The faults drawn, in one phrase (`none` when there are none).
    pub fn faults_text(&self) -> String {
        if self.plan.faults.is_empty() {
            return "none".into();
        }
        self.plan
            .faults
            .iter()
            .map(|w| describe(w, self.plan.from_s))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl std::fmt::Display for StopLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "stop {:>3}: {:<9}", self.plan.index, self.outcome_name())?;
        if let Some(o @ (StopOutcome::Refused(_) | StopOutcome::Abandoned(_))) = &self.outcome {
            write!(f, " [{}] {o}", checks::reason_kind(o))?
        }
        write!(f, "; faults: {}", self.faults_text())?;
        if let Some(m) = self.memory {
            write!(f, "; {m}")?;
        }
        Ok(())
    }
}

/// What a soak did and found.
#[derive(Debug, Clone)]
pub struct SoakReport {
    /// Every planned stop, in order.
    pub lines: Vec<StopLine>,
    /// Each data link's bytes over the run.
    pub link_bytes: Vec<(&'static str, ByteBalance)>,
    /// Calibration files checked: the current one and those in `history/`.
    pub calibration_files: usize,
    /// Panics in this process during the run (any thread).
    pub panics: usize,
    /// Wall-clock time of the run (simulators and daemon), s.
    pub wall_s: f64,
    /// Simulated time reached, s.
    pub sim_s: f64,
    /// The session folder.
    pub session: PathBuf,
    /// The checks that failed (empty: the soak passed).
    pub failures: Vec<SoakFailure>,
}

impl SoakReport {
    /// Planned stops that ended `name` (`done`, `refused`, `abandoned`).
    pub fn count(&self, name: &str) -> usize {
        self.lines
            .iter()
            .filter(|l| l.outcome_name() == name)
            .count()
    }
}

/// Panics seen by the hook installed by [`count_panics`].
static PANICS: AtomicUsize = AtomicUsize::new(0);

/// Installs (once) a panic hook that counts every panic of the process, then calls the hook
/// that was there. Returns the count so far.
pub fn count_panics() -> usize {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            PANICS.fetch_add(1, Ordering::SeqCst);
            previous(info);
        }));
    });
    PANICS.load(Ordering::SeqCst)
}

fn ensure_empty(dir: &Path) -> anyhow::Result<()> {
    if let Ok(mut entries) = std::fs::read_dir(dir) {
        if entries.next().is_some() {
            anyhow::bail!(
                "{} is not empty: give the soak a new output folder",
                dir.display()
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// Runs the soak; `on_stop` sees each planned stop's line as soon as its daemon stop ends.
pub async fn run(
    opts: &SoakOptions,
    mut on_stop: impl FnMut(&StopLine),
) -> anyhow::Result<SoakReport> {
    let panics_before = count_panics();
    ensure_empty(&opts.output)?;
    let plan = soak_scenario(&opts.base, opts.stops, opts.stop_s, opts.seed)?;
    let scenario = plan.scenario.clone();
    scenario.validate()?;
    let out = opts.output.clone();
    let started = Instant::now();
    let site = prepare_site(&scenario, opts.seed, &out)?;
    let speed = opts.speed.factor();
    let clock = opts.speed.clock();
    let sims = onesite_sim::servers::start_all_with_clock(
        scenario.clone(),
        opts.seed,
        speed,
        Speed::host_clock(&clock),
    )
    .await?;
    let mut config = daemon_config(&sims, &scenario, &site, &out, speed)?;
    config.site.stops = 1;
    config.deadlines.scan_margin_s = opts.scan_margin_sim_s / speed;
    let (stop_tx, mut stop_rx) = mpsc::unbounded_channel::<StopRecord>();
    let options = RunOptions {
        session_name: "soak".into(),
        session: SessionPlan {
            calibrations: None,
            stops: Some(u32::try_from(opts.stops).unwrap_or(u32::MAX)),
        },
        stop_ended: Some(stop_tx),
        paused_clock: opts.speed == Speed::Max,
        ..RunOptions::default()
    };
    let cancel = CancellationToken::new();
    // Ends the run once the simulated trajectory is over (a stop that never ended).
    let end_s = scenario.trajectory_duration_s() + 30.0;
    let mut sim_time = sims.sim_time();
    let watchdog = {
        let cancel = cancel.clone();
        let mut sim_time = sims.sim_time();
        let wall_limit = Duration::from_secs_f64(end_s / speed.max(0.1) * 3.0 + 120.0);
        tokio::spawn(async move {
            let t0 = Instant::now();
            loop {
                tokio::time::sleep(Duration::from_millis(200)).await;
                if *sim_time.borrow_and_update() > end_s || t0.elapsed() > wall_limit {
                    cancel.cancel();
                    return;
                }
            }
        })
    };
    let mut lines: Vec<StopLine> = plan
        .stops
        .iter()
        .map(|s| StopLine {
            plan: s.clone(),
            outcome: None,
            daemon_stops: 0,
            memory: None,
            ended_sim_s: None,
        })
        .collect();
    let start_ns =
        onesite_core::GpsTime::from_week_sow(scenario.start.gps_week, scenario.start.sow_s).ns();
    let daemon = hub::run(config, clock, options, cancel);
    let collect = async {
        while let Some(record) = stop_rx.recv().await {
            let t = *sim_time.borrow_and_update();
            let memory = memory::current();
            // The planned stop it was declared in, by the GPS time of the navigation solution
            // that declared it (the simulation's GPS time is its start plus simulated time).
            let declared_s = (record.declared.ns() - start_ns) as f64 * 1e-9;
            let Some(line) = lines
                .iter_mut()
                .rev()
                .find(|l| declared_s >= l.plan.from_s - 5.0)
            else {
                continue;
            };
            line.daemon_stops += 1;
            if line.outcome.is_none() {
                line.outcome = Some(record.outcome);
                line.memory = memory;
                line.ended_sim_s = Some(t);
                on_stop(line);
            }
        }
    };
    let (outcome, ()) = tokio::join!(daemon, collect);
    watchdog.abort();
    let sim_s = *sims.sim_time().borrow();
    sims.shutdown().await;
    let outcome = outcome?;
    let wall_s = started.elapsed().as_secs_f64();
    let panics = count_panics() - panics_before;
    let mut failures = Vec::new();
    checks::stops(&lines, &mut failures);
    checks::events(
        &outcome.session.join("events.jsonl"),
        &outcome.stops,
        &mut failures,
    );
    checks::links(&outcome.link_bytes, &mut failures);
    checks::memory(&lines, opts.memory_from_stop, &mut failures);
    let calibration_files = checks::calibrations(
        &out.join("calibration.toml"),
        &lines,
        start_ns,
        &mut failures,
    );
    if panics > 0 {
        failures.insert(0, SoakFailure::Panicked { count: panics });
    }
    Ok(SoakReport {
        lines,
        link_bytes: outcome.link_bytes,
        calibration_files,
        panics,
        wall_s,
        sim_s,
        session: outcome.session,
        failures,
    })
}
