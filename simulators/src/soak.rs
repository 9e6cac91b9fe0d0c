//! A soak's scenario: a base scenario's first calibration stop visited `stops` times in one
//! run, the vehicle driving a loop out of the geofence and back between visits, each stop with
//! faults drawn from a seed out of the simulator's fault set.
//!
//! The loop is a full circle at [`LOOP_SPEED_M_S`] turning right at [`LOOP_YAW_RATE_DEG_S`]
//! (radius 14.3 m): the vehicle passes about 29 m from the stop and comes back to the same
//! pose, so every visit sees the same site from the same place (after a stop with creep, a
//! straight leg halfway round takes back the distance crept).

use rand::seq::SliceRandom;
use rand::Rng;

use crate::scenario::{FaultKind, FaultWindow, Scenario, Segment, SegmentKind};

/// Speed on the loop between stops, m/s.
pub const LOOP_SPEED_M_S: f64 = 5.0;
/// Heading rate on the loop, deg/s (positive turns right).
pub const LOOP_YAW_RATE_DEG_S: f64 = 20.0;
/// Length of the loop, s (one full turn).
pub const LOOP_S: f64 = 360.0 / LOOP_YAW_RATE_DEG_S;

/// Every kind a soak draws from.
pub const SOAK_FAULTS: [FaultKind; 8] = [
    FaultKind::Corrupt,
    FaultKind::Split,
    FaultKind::Stall,
    FaultKind::StallScanner,
    FaultKind::Disconnect,
    FaultKind::PpsLost,
    FaultKind::Creep,
    FaultKind::Occlude,
];

/// One stop of the soak.
#[derive(Debug, Clone, PartialEq)]
pub struct SoakStop {
    /// 1-based index.
    pub index: usize,
    /// Start of the stop, s after the simulation start.
    pub from_s: f64,
    /// Length of the stop, s.
    pub duration_s: f64,
    /// The faults drawn for it (also in the scenario's `faults.windows`).
    pub faults: Vec<FaultWindow>,
}

/// A soak scenario and its stops.
#[derive(Debug, Clone)]
pub struct SoakPlan {
    /// The scenario to run.
    pub scenario: Scenario,
    /// Its calibration stops, in order.
    pub stops: Vec<SoakStop>,
}

/// Why a soak scenario cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SoakError {
    /// The base scenario has no calibration stop to repeat.
    #[error("the base scenario has no calibration stop")]
    NoCalibrationStop,
    /// Zero stops asked for.
    #[error("a soak needs at least one stop")]
    NoStops,
}

/// Builds the soak: the base's segments up to its first calibration stop, then `stops` stops of
/// `stop_s` seconds each followed by a loop (the last by a drive out of the site); faults drawn with `fault_seed` (the base's own
/// fault switches are cleared, so that only the drawn windows apply).
pub fn soak_scenario(
    base: &Scenario,
    stops: usize,
    stop_s: f64,
    fault_seed: u64,
) -> Result<SoakPlan, SoakError> {
    if stops == 0 {
        return Err(SoakError::NoStops);
    }
    let first = base
        .vehicle
        .segments
        .iter()
        .position(|s| s.calibration)
        .ok_or(SoakError::NoCalibrationStop)?;
    let mut sc = base.clone();
    sc.faults = Default::default();
    sc.vehicle.segments.truncate(first);
    let mut t: f64 = sc.vehicle.segments.iter().map(|s| s.duration_s).sum();
    let mut rng = crate::rng::stream(fault_seed, "soak.faults");
    let targets: Vec<String> = base.site.targets.iter().map(|t| t.id.clone()).collect();
    let mut plan = Vec::with_capacity(stops);
    for index in 1..=stops {
        sc.vehicle.segments.push(Segment {
            kind: SegmentKind::Stop,
            duration_s: stop_s,
            speed_mps: 0.0,
            yaw_rate_deg_s: 0.0,
            calibration: true,
        });
        let faults = draw_faults(&mut rng, t, stop_s, &targets);
        sc.faults.windows.extend(faults.iter().cloned());
        plan.push(SoakStop {
            index,
            from_s: t,
            duration_s: stop_s,
            faults,
        });
        t += stop_s;
        let drive = |duration_s: f64, yaw_rate_deg_s: f64| Segment {
            kind: SegmentKind::Drive,
            duration_s,
            speed_mps: LOOP_SPEED_M_S,
            yaw_rate_deg_s,
            calibration: false,
        };
        if index == stops {
            // Straight out of the site, where the vehicle stays: no further stop is declared.
            sc.vehicle.segments.push(drive(LOOP_S, 0.0));
            t += LOOP_S;
            continue;
        }
        // The loop back to the stop: two half turns, with a straight leg between them that
        // takes back what a creeping stop moved the vehicle forward.
        let crept_m = plan.last().map_or(0.0, |s: &SoakStop| creep_mps(&s.faults)) * stop_s;
        sc.vehicle
            .segments
            .push(drive(LOOP_S / 2.0, LOOP_YAW_RATE_DEG_S));
        if crept_m > 0.0 {
            sc.vehicle
                .segments
                .push(drive(crept_m / LOOP_SPEED_M_S, 0.0));
            t += crept_m / LOOP_SPEED_M_S;
        }
        sc.vehicle
            .segments
            .push(drive(LOOP_S / 2.0, LOOP_YAW_RATE_DEG_S));
        t += LOOP_S;
    }
    Ok(SoakPlan {
        scenario: sc,
        stops: plan,
    })
}

/// The creep speed of a stop's faults, m/s (0 without creep).
fn creep_mps(faults: &[FaultWindow]) -> f64 {
    faults
        .iter()
        .filter(|w| w.kind == FaultKind::Creep)
        .filter_map(|w| w.speed_mps)
        .fold(0.0, f64::max)
}

/// Draws a stop's faults: none (30 %), one (50 %) or two (20 %) kinds, each with its values
/// and window relative to the stop starting at `t0_s` and lasting `len_s`.
fn draw_faults(rng: &mut impl Rng, t0_s: f64, len_s: f64, targets: &[String]) -> Vec<FaultWindow> {
    let count = match rng.gen_range(0..10) {
        0..=2 => 0,
        3..=7 => 1,
        _ => 2,
    };
    let kinds: Vec<FaultKind> = SOAK_FAULTS.choose_multiple(rng, count).copied().collect();
    // The whole stop, from a little before it (the settling) to its end.
    let whole = |kind| FaultWindow::new(kind, t0_s - 5.0, len_s + 5.0);
    kinds
        .into_iter()
        .map(|kind| match kind {
            FaultKind::Corrupt => FaultWindow {
                rate: Some(10f64.powf(rng.gen_range(-6.0..-4.7))),
                ..whole(kind)
            },
            FaultKind::Split => whole(kind),
            // A short stall of every stream: the queued data comes late in one burst.
            FaultKind::Stall => FaultWindow::new(
                kind,
                t0_s + rng.gen_range(5.0..60.0),
                rng.gen_range(1.0..15.0),
            ),
            // The scanner's data stops during a scan until the stop's end.
            FaultKind::StallScanner => {
                let from = t0_s + rng.gen_range(8.0..45.0);
                FaultWindow::new(kind, from, t0_s + len_s - from)
            }
            FaultKind::Disconnect => FaultWindow {
                fraction: Some(rng.gen_range(0.1..0.9)),
                ..whole(kind)
            },
            FaultKind::PpsLost => FaultWindow::new(
                kind,
                t0_s + rng.gen_range(-30.0..30.0),
                rng.gen_range(10.0..90.0),
            ),
            // Slower than the stop detector's 0.05 m/s: the stop is declared, then refused.
            FaultKind::Creep => FaultWindow {
                speed_mps: Some(rng.gen_range(0.015..0.03)),
                ..whole(kind)
            },
            FaultKind::Occlude => {
                let n = rng.gen_range(1..=4usize).min(targets.len());
                let mut hidden: Vec<String> = targets.choose_multiple(rng, n).cloned().collect();
                hidden.sort();
                FaultWindow {
                    targets: hidden,
                    ..whole(kind)
                }
            }
        })
        .collect()
}

/// One line of a fault for a soak's report, e.g. `stall_scanner +12.3 s for 107.7 s`.
pub fn describe(w: &FaultWindow, stop_from_s: f64) -> String {
    let when = format!("+{:.1} s for {:.1} s", w.from_s - stop_from_s, w.duration_s);
    match w.kind {
        FaultKind::Corrupt => format!("corrupt {:.1e}/byte", w.rate.unwrap_or(0.0)),
        FaultKind::Disconnect => format!(
            "disconnect at {:.0} % of a scan",
            w.fraction.unwrap_or(0.0) * 100.0
        ),
        FaultKind::Creep => format!("creep {:.3} m/s", w.speed_mps.unwrap_or(0.0)),
        FaultKind::Occlude => format!("occlude {}", w.targets.join("+")),
        FaultKind::Split => "split writes".to_owned(),
        FaultKind::Stall | FaultKind::StallScanner | FaultKind::PpsLost => {
            format!("{} {when}", w.kind.name())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::Trajectory;

    fn small() -> Scenario {
        let text = include_str!("../../config/sim/small.toml");
        Scenario::from_toml_str(text).unwrap()
    }

    #[test]
    fn stops_repeat_at_the_same_pose_and_the_loop_leaves_the_geofence() {
        // Seed 11 draws every kind of fault over 40 stops, creep among them.
        let plan = soak_scenario(&small(), 40, 120.0, 11).unwrap();
        plan.scenario.validate().unwrap();
        assert_eq!(plan.stops.len(), 40);
        assert!(plan.stops[..39]
            .iter()
            .any(|s| s.faults.iter().any(|w| w.kind == FaultKind::Creep)));
        let traj = Trajectory::from_scenario(&plan.scenario);
        let at = |t: f64| traj.state_at(t).position_s;
        let p1 = at(plan.stops[0].from_s + 1e-9);
        for s in &plan.stops[1..] {
            let p = at(s.from_s + 1e-9);
            assert!(
                (p - p1).norm() < 1e-6,
                "stop {} at {p:?}, first at {p1:?}",
                s.index
            );
        }
        // Halfway round the loop the vehicle is a diameter away from the stop.
        let far = at(plan.stops[0].from_s + 120.0 + LOOP_S / 2.0);
        assert!((far - p1).norm() > 28.0, "{far:?}");
        assert!(far.xy().norm() > 25.0, "{far:?}");
        // After the last stop the vehicle leaves the site for good.
        let end = at(plan.scenario.trajectory_duration_s() + 100.0);
        assert!((end - p1).norm() > 80.0, "{end:?}");
        assert_eq!(plan.scenario.trajectory_duration_s(), traj.duration_s());
    }

    #[test]
    fn faults_are_drawn_from_the_seed_and_lie_around_their_stop() {
        let a = soak_scenario(&small(), 40, 120.0, 11).unwrap();
        let b = soak_scenario(&small(), 40, 120.0, 11).unwrap();
        let c = soak_scenario(&small(), 40, 120.0, 12).unwrap();
        assert_eq!(a.stops, b.stops);
        assert_ne!(a.stops, c.stops);
        let mut kinds = std::collections::BTreeSet::new();
        for s in &a.stops {
            assert!(s.faults.len() <= 2);
            for w in &s.faults {
                kinds.insert(w.kind.name());
                assert!(w.from_s >= s.from_s - 30.0, "{w:?}");
                assert!(
                    w.from_s + w.duration_s <= s.from_s + s.duration_s + 60.0,
                    "{w:?}"
                );
            }
        }
        assert_eq!(kinds.len(), SOAK_FAULTS.len(), "{kinds:?}");
        a.scenario.validate().unwrap();
    }
}
