//! A calibration session of several stops on the simulators, over many seeds: the joint
//! adjustment's errors against the simulator's truth and its reported sigmas against the
//! spread (issue 13's goals).
//!
//! ```sh
//! cargo bench --bench session_study -- [SEEDS] [SCENARIO] [SPEED] [HEADING_SIGMA_DEG]
//! ```
//!
//! Defaults: 30 seeds, `config/sim/three-stops.toml`, speed x16. `HEADING_SIGMA_DEG`, when
//! given, replaces the scenario's per-stop POS heading error and the heading RMS the POS
//! reports (the boresight's omega_z cannot be better than that error over the square root of
//! the number of stops). Each seed runs the simulators and the daemon over loopback sockets as
//! `onesite demo --scenario` does, one session of all the scenario's calibration stops. Prints
//! one row per seed (lever arm error mm, boresight error deg, datum error mm, each over its
//! reported accuracy sigma), then per parameter the RMS error over the seeds, the RMS reported
//! sigma, their ratio, and the largest |error| / sigma.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use onesite::daemon::clock::SystemClock;
use onesite::daemon::run::{run, RunOptions};
use onesite::demo::{daemon_config, prepare_site};
use onesite_acquisition::SessionPlan;
use onesite_sim::scenario::Scenario;
use tokio_util::sync::CancellationToken;

/// The parameters compared: lever arm x, y, z (m), boresight x, y, z (rad), datum north,
/// east (m).
const NAMES: [&str; 8] = [
    "lever_x", "lever_y", "lever_z", "omega_x", "omega_y", "omega_z", "datum_n", "datum_e",
];

/// One seed's errors and reported accuracy sigmas, in the units of [`NAMES`].
struct Run {
    seed: u64,
    error: [f64; 8],
    sigma: [f64; 8],
}

fn arg<T: std::str::FromStr>(i: usize) -> Option<T> {
    std::env::args()
        .filter(|a| !a.starts_with("--"))
        .nth(i)
        .and_then(|a| a.parse().ok())
}

fn one_seed(scenario: &Scenario, seed: u64, speed: f64) -> anyhow::Result<Run> {
    let dir = tempfile::tempdir()?;
    let site = prepare_site(scenario, seed, dir.path())?;
    let stops = scenario
        .vehicle
        .segments
        .iter()
        .filter(|s| s.calibration)
        .count() as u32;
    let runtime = tokio::runtime::Runtime::new()?;
    let outcome = runtime.block_on(async {
        let sims = onesite_sim::servers::start_all(scenario.clone(), seed, speed).await?;
        let mut config = daemon_config(&sims, scenario, &site, dir.path(), speed)?;
        config.site.stops = stops;
        let cancel = CancellationToken::new();
        let watchdog = {
            let cancel = cancel.clone();
            tokio::spawn(async move {
                tokio::time::sleep(Duration::from_secs(600)).await;
                cancel.cancel();
            })
        };
        let options = RunOptions {
            session_name: "s".into(),
            session: SessionPlan {
                calibrations: Some(1),
                stops: Some(stops + 2),
            },
            ..RunOptions::default()
        };
        let outcome = run(config, Arc::new(SystemClock), options, cancel).await;
        watchdog.abort();
        sims.shutdown().await;
        anyhow::Ok(outcome?)
    })?;
    let Some((cal, _)) = outcome.calibration.as_ref() else {
        let why: Vec<String> = outcome.failures().iter().map(|f| f.to_string()).collect();
        anyhow::bail!("no calibration: {}", why.join("; "));
    };
    let datum = cal
        .datum
        .clone()
        .ok_or_else(|| anyhow::anyhow!("the session wrote no [datum]"))?;
    let truth = &scenario.mounting;
    let sig = cal.accuracy_sigmas();
    let mut error = [0.0; 8];
    let mut sigma = [0.0; 8];
    for i in 0..3 {
        error[i] = cal.lever_arm_m[i] - truth.lever_arm_m[i];
        sigma[i] = sig[i];
        let d = cal.angles_rad[i].to_degrees() - truth.boresight_deg[i];
        error[i + 3] = ((d + 180.0).rem_euclid(360.0) - 180.0).to_radians();
        sigma[i + 3] = sig[i + 3];
    }
    for i in 0..2 {
        error[6 + i] = datum.offset_ned_m[i] - scenario.pos.datum_offset_m[i];
        sigma[6 + i] = datum.offset_sigma_m[i];
    }
    if !datum.estimated {
        anyhow::bail!(
            "the datum offset was not estimated: {}",
            datum.reason.unwrap_or_default()
        );
    }
    Ok(Run { seed, error, sigma })
}

/// Errors and sigmas in the printed units: mm for lengths, deg for angles.
fn shown(i: usize, v: f64) -> f64 {
    if (3..6).contains(&i) {
        v.to_degrees()
    } else {
        v * 1e3
    }
}

fn main() -> anyhow::Result<()> {
    let seeds: u64 = arg(1).unwrap_or(30);
    let path: PathBuf = arg(2).unwrap_or_else(|| "config/sim/three-stops.toml".into());
    let speed: f64 = arg(3).unwrap_or(16.0);
    let heading_sigma: Option<f64> = arg(4);
    let mut scenario = Scenario::from_file(&path)?;
    if let Some(h) = heading_sigma {
        scenario.pos.stop_attitude_sigma_deg[2] = h;
        scenario.pos.reported_attitude_rms_deg[2] = h;
    }
    println!(
        "session study: {} ({} calibration stops), seeds 1..={seeds}, speed x{speed}, per-stop \
         POS errors {:?} m, {:?} deg, datum offset {:?} m",
        path.display(),
        scenario
            .vehicle
            .segments
            .iter()
            .filter(|s| s.calibration)
            .count(),
        scenario.pos.stop_position_sigma_m,
        scenario.pos.stop_attitude_sigma_deg,
        scenario.pos.datum_offset_m
    );
    println!("units: mm (lever arm, datum), deg (boresight); each error / its reported sigma");
    print!("{:>5}", "seed");
    for n in NAMES {
        print!(" {n:>17}");
    }
    println!();
    let started = Instant::now();
    let mut runs = Vec::new();
    for seed in 1..=seeds {
        match one_seed(&scenario, seed, speed) {
            Ok(r) => {
                print!("{:>5}", r.seed);
                for i in 0..8 {
                    print!(
                        " {:>9.4} {:>6.2}σ",
                        shown(i, r.error[i]),
                        r.error[i] / r.sigma[i]
                    );
                }
                println!();
                runs.push(r);
            }
            Err(e) => println!("{seed:>5} failed: {e}"),
        }
    }
    let n = runs.len() as f64;
    println!(
        "{} of {seeds} seeds calibrated in {:.0} s",
        runs.len(),
        started.elapsed().as_secs_f64()
    );
    if runs.is_empty() {
        anyhow::bail!("no seed calibrated");
    }
    println!(
        "{:>9} {:>11} {:>11} {:>12} {:>13} {:>9}",
        "parameter", "rms_error", "rms_sigma", "sigma/error", "max|e|/sigma", "beyond3σ"
    );
    for (i, name) in NAMES.iter().enumerate() {
        let rms =
            |f: &dyn Fn(&Run) -> f64| (runs.iter().map(|r| f(r).powi(2)).sum::<f64>() / n).sqrt();
        let e = rms(&|r| r.error[i]);
        let s = rms(&|r| r.sigma[i]);
        let worst = runs
            .iter()
            .map(|r| (r.error[i] / r.sigma[i]).abs())
            .fold(0.0, f64::max);
        let beyond = runs
            .iter()
            .filter(|r| r.error[i].abs() > 3.0 * r.sigma[i])
            .count();
        println!(
            "{name:>9} {:>11.4} {:>11.4} {:>12.2} {:>13.2} {beyond:>9}",
            shown(i, e),
            shown(i, s),
            s / e,
            worst
        );
    }
    // RMS over the seeds of the error's norm over `axes`, divided by `per` (1: the norm; the
    // axis count: per axis).
    let rms_of = |axes: &[usize], per: f64| {
        (runs
            .iter()
            .map(|r| axes.iter().map(|&k| r.error[k].powi(2)).sum::<f64>() / per)
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let horizontal = rms_of(&[0, 1], 1.0);
    let datum = rms_of(&[6, 7], 1.0);
    let boresight = rms_of(&[3, 4, 5], 3.0);
    println!(
        "horizontal lever arm {:.2} mm RMS, boresight {:.4} deg RMS (per axis), horizontal datum \
         {:.2} mm RMS",
        horizontal * 1e3,
        boresight.to_degrees(),
        datum * 1e3
    );
    Ok(())
}
