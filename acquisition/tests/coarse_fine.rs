//! The coarse + fine procedure in the core: a coarse panorama, its targets found, one window
//! per target in azimuth order, then one calibration from all of them; refusals and
//! abandonments on the way are typed and end the stop.

mod support;

use onesite_acquisition::{
    Abandonment, CoarseDetection, CoarseResult, Command, Event, ExternalError, FineScanConfig,
    Notice, Procedure, Refusal, ScanId, ScanKind, SceneReport, State, StopId, StopOutcome,
};
use support::{config, timed_pattern, Harness};

fn coarse_fine() -> Harness {
    let mut c = config();
    c.procedure = Procedure::CoarseFine {
        coarse: timed_pattern(4.0),
        fine: FineScanConfig::default(),
    };
    Harness::new(c)
}

fn locked() -> SceneReport {
    SceneReport {
        echoes_timed: 100_000,
        ..SceneReport::default()
    }
}

fn detection(id: &str, range: f64, phi_deg: f64) -> CoarseDetection {
    let p = phi_deg.to_radians();
    CoarseDetection {
        id: id.into(),
        centre_l_m: [range * p.cos(), range * p.sin(), 0.5],
        centre_sigma_m: 0.004,
        radius_m: 0.05,
        incidence_rad: 0.3,
        points: 5,
    }
}

fn started(cmds: &[Command]) -> Vec<(ScanId, f64)> {
    cmds.iter()
        .filter_map(|c| match c {
            Command::StartScan { scan, pattern } => Some((*scan, pattern.phi_centre_deg())),
            _ => None,
        })
        .collect()
}

/// Completes scan `scan` (armed, measured, scene complete) and returns the commands after.
fn scene(h: &mut Harness, scan: ScanId) -> Vec<Command> {
    h.event(Event::RecordingArmed { scan });
    h.event(Event::ScanStarted { scan });
    h.drive(0.5, 0.0);
    h.event(Event::ScanMeasured { scan });
    h.event(Event::SceneComplete {
        scan,
        report: locked(),
    });
    h.take()
}

fn outcome(cmds: &[Command]) -> Option<StopOutcome> {
    cmds.iter().find_map(|c| match c {
        Command::Log(Notice::StopEnded(r)) => Some(r.outcome.clone()),
        _ => None,
    })
}

#[test]
fn coarse_then_one_window_per_target_then_one_calibration() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let first = started(&cmds);
    assert_eq!(first.len(), 1);
    let State::Scanning(run) = h.core.state() else {
        panic!("not scanning: {}", h.core.state());
    };
    assert_eq!(run.kind, ScanKind::Coarse);
    let coarse = first[0].0;
    let cmds = scene(&mut h, coarse);
    assert!(cmds.iter().any(
        |c| matches!(c, Command::FindTargets { stop, scan, .. } if *stop == StopId(1) && *scan == coarse)
    ));
    assert_eq!(h.core.state().name(), "finding-targets");
    // the coarse scan ended at 49.875 deg: windows from there round the turn
    h.event(Event::TargetsFound {
        stop: StopId(1),
        result: Ok(CoarseResult {
            detections: vec![
                detection("T1", 8.0, 10.0),
                detection("T2", 20.0, 200.0),
                detection("T3", 12.0, 100.0),
            ],
            missing: vec!["T4".into()],
        }),
    });
    let cmds = h.take();
    let planned = cmds.iter().find_map(|c| match c {
        Command::Log(Notice::WindowsPlanned {
            windows, missing, ..
        }) => Some((windows.len(), missing.clone())),
        _ => None,
    });
    assert_eq!(planned, Some((3, vec!["T4".to_string()])));
    let mut order = Vec::new();
    let mut cmds = cmds;
    for k in 0..3 {
        let s = started(&cmds);
        assert_eq!(s.len(), 1, "window {k}: {cmds:?}");
        let State::Scanning(run) = h.core.state() else {
            panic!("not scanning a window");
        };
        let ScanKind::Fine { target, index, of } = &run.kind else {
            panic!("not a fine scan: {}", run.kind);
        };
        assert_eq!((*index, *of), (k + 1, 3));
        order.push(target.clone());
        cmds = scene(&mut h, s[0].0);
    }
    assert_eq!(order, ["T3", "T2", "T1"]);
    let calibrate = cmds.iter().find_map(|c| match c {
        Command::Calibrate {
            scan, fine, window, ..
        } => Some((*scan, fine.clone(), *window)),
        _ => None,
    });
    let (scan, fine, window) = calibrate.expect("calibration commanded");
    assert_eq!(scan, coarse);
    assert_eq!(fine.len(), 3);
    assert_eq!(fine[0].window.target, "T3");
    assert!(
        window.1.seconds_since(window.0) >= 2.0,
        "the window spans every scan"
    );
}

#[test]
fn a_coarse_scan_without_targets_refuses_the_stop() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let coarse = started(&cmds)[0].0;
    scene(&mut h, coarse);
    h.event(Event::TargetsFound {
        stop: StopId(1),
        result: Err(ExternalError("2 clusters, none matches the survey".into())),
    });
    let out = outcome(&h.take());
    assert!(
        matches!(out, Some(StopOutcome::Refused(Refusal::CoarseScan(_)))),
        "{out:?}"
    );
}

#[test]
fn no_usable_window_refuses_and_names_the_counts() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let coarse = started(&cmds)[0].0;
    scene(&mut h, coarse);
    let mut bad = detection("T1", 8.0, 10.0);
    bad.centre_l_m = [f64::NAN, 0.0, 0.0];
    h.event(Event::TargetsFound {
        stop: StopId(1),
        result: Ok(CoarseResult {
            detections: vec![bad],
            missing: vec!["T2".into(), "T3".into()],
        }),
    });
    let out = outcome(&h.take());
    assert_eq!(
        out,
        Some(StopOutcome::Refused(Refusal::NoFineWindows {
            detected: 1,
            missing: 2
        }))
    );
}

#[test]
fn moving_while_targets_are_found_refuses() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let coarse = started(&cmds)[0].0;
    scene(&mut h, coarse);
    h.drive(0.3, 2.0);
    let out = outcome(&h.take());
    assert!(
        matches!(
            out,
            Some(StopOutcome::Refused(Refusal::MovedDuringScan { .. }))
        ),
        "{out:?}"
    );
    // a late answer is counted, not acted on
    let before = h.core.ignored_events();
    h.event(Event::TargetsFound {
        stop: StopId(1),
        result: Ok(CoarseResult::default()),
    });
    assert_eq!(h.core.ignored_events(), before + 1);
}

#[test]
fn a_target_search_that_never_answers_is_abandoned_at_its_deadline() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let coarse = started(&cmds)[0].0;
    scene(&mut h, coarse);
    h.drive(25.0, 0.0);
    let out = outcome(&h.take());
    assert!(
        matches!(
            out,
            Some(StopOutcome::Abandoned(
                Abandonment::TargetSearchDeadline { .. }
            ))
        ),
        "{out:?}"
    );
}

#[test]
fn a_stalled_window_is_abandoned_at_its_own_deadline() {
    let mut h = coarse_fine();
    let cmds = h.stop_and_scan();
    let coarse = started(&cmds)[0].0;
    scene(&mut h, coarse);
    h.event(Event::TargetsFound {
        stop: StopId(1),
        result: Ok(CoarseResult {
            detections: vec![detection("T1", 8.0, 10.0)],
            missing: vec![],
        }),
    });
    let State::Scanning(run) = h.core.state().clone() else {
        panic!("no window scan");
    };
    let deadline_s = (run.deadline_ns - run.commanded_ns) as f64 / 1e9;
    // a small window: its own expected time plus the 5 s margin, far below the panorama's
    assert!(deadline_s < 8.0, "{deadline_s}");
    h.drive(deadline_s + 0.2, 0.0);
    let out = outcome(&h.take());
    assert!(
        matches!(
            out,
            Some(StopOutcome::Abandoned(Abandonment::ScanDeadline { .. }))
        ),
        "{out:?}"
    );
    assert_eq!(h.core.armed(), None);
}
