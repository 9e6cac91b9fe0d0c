//! The end-to-end tests' harness: the simulators and the daemon over real loopback sockets, on
//! the runtime and clocks of `onesite demo --speed max` ([`Speed::Max`]). Its tokio clock is
//! paused and moves only when every task waits, so the simulators produce as fast as the
//! daemon consumes and simulated time is the one time base of the run: an outcome does not
//! depend on how loaded the machine is (the paced runs these tests made before, at x10 against
//! the host clock, failed on a busy 2-core machine). A wall-clock limit still ends a run that
//! hangs.
#![allow(dead_code)]

use std::future::Future;
use std::path::Path;
use std::time::Duration;

use onesite::daemon::clock::SharedClock;
use onesite::daemon::config::Config;
use onesite::daemon::run::{RunOptions, RunOutcome};
use onesite::demo::{daemon_config, prepare_site, DemoSite, Speed};
use onesite_sim::scenario::Scenario;
use onesite_sim::servers::SimHandles;
use tokio_util::sync::CancellationToken;

/// Runs `f` to completion on the paused runtime `--speed max` builds.
pub fn paused<F: Future>(f: F) -> F::Output {
    Speed::Max
        .runtime()
        .expect("cannot build the paused runtime")
        .block_on(f)
}

/// The simulators of `sc` and the daemon's configuration for them, on one simulated clock.
pub struct Rig {
    pub sims: SimHandles,
    pub clock: SharedClock,
    pub config: Config,
    pub site: DemoSite,
}

/// Starts the simulators of `sc` with `seed` inside [`paused`], the site reduced into `dir`.
pub async fn start(sc: &Scenario, seed: u64, dir: &Path) -> Rig {
    let site = prepare_site(sc, seed, dir).expect("cannot prepare the site");
    let clock = Speed::Max.clock();
    let sims = onesite_sim::servers::start_all_with_clock(
        sc.clone(),
        seed,
        Speed::Max.factor(),
        Speed::host_clock(&clock),
    )
    .await
    .expect("cannot start the simulators");
    let config = daemon_config(&sims, sc, &site, dir, Speed::Max.factor())
        .expect("cannot configure the daemon");
    Rig {
        sims,
        clock,
        config,
        site,
    }
}

impl Rig {
    /// Runs the daemon on the rig's simulators with `options` (on the paused clock) until the
    /// session is over or `sim_s` simulated seconds (240 s of wall time at most), then stops
    /// the simulators.
    pub async fn run(self, options: RunOptions, sim_s: f64) -> RunOutcome {
        let cancel = CancellationToken::new();
        let limit = Limit::new(&cancel, sim_s, 240.0);
        let outcome =
            onesite::daemon::run::run(self.config, self.clock, on_paused_clock(options), cancel)
                .await
                .expect("the daemon could not run");
        drop(limit);
        self.sims.shutdown().await;
        outcome
    }
}

/// `options` for a run on the paused clock (file jobs on tokio's blocking pool, which holds
/// the clock while they run, as `--speed max` does).
pub fn on_paused_clock(options: RunOptions) -> RunOptions {
    RunOptions {
        paused_clock: true,
        ..options
    }
}

/// Cancels the run's token after `sim_s` seconds of simulated time, or after `wall_s` seconds of
/// wall time (a thread: the paused clock does not bound a run that hangs), whichever comes
/// first, unless dropped before. A run cut by the wall-clock limit fails the test when the
/// limit is dropped: it ended on a loaded machine's time, not on the simulated time it claims.
pub struct Limit {
    _alive: std::sync::mpsc::Sender<()>,
    simulated: tokio::task::JoinHandle<()>,
    wall_fired: std::sync::Arc<std::sync::atomic::AtomicBool>,
    wall_s: f64,
}

impl Limit {
    /// Starts both limits on `cancel` (inside [`paused`]).
    pub fn new(cancel: &CancellationToken, sim_s: f64, wall_s: f64) -> Self {
        let (alive, dropped) = std::sync::mpsc::channel::<()>();
        let wall = cancel.clone();
        let wall_fired = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let fired = wall_fired.clone();
        std::thread::spawn(move || {
            let limit = Duration::from_secs_f64(wall_s);
            if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = dropped.recv_timeout(limit) {
                fired.store(true, std::sync::atomic::Ordering::SeqCst);
                wall.cancel();
            }
        });
        let cancel = cancel.clone();
        let simulated = tokio::spawn(async move {
            tokio::time::sleep(Duration::from_secs_f64(sim_s)).await;
            cancel.cancel();
        });
        Self {
            _alive: alive,
            simulated,
            wall_fired,
            wall_s,
        }
    }
}

impl Drop for Limit {
    fn drop(&mut self) {
        self.simulated.abort();
        let fired = self.wall_fired.load(std::sync::atomic::Ordering::SeqCst);
        if fired && !std::thread::panicking() {
            panic!(
                "the run passed its wall-clock limit of {} s and was cancelled",
                self.wall_s
            );
        }
    }
}
