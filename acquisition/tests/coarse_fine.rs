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

/// A session of three stops: the first two are kept with the operator told where to stop
/// next; a refused stop in between does not end the session; the third calibrates all three.
#[test]
fn a_session_of_three_stops_keeps_two_and_calibrates_from_all() {
    let mut c = config();
    c.session_stops = 3;
    let mut h = Harness::new(c);
    let mut kept = Vec::new();
    for (k, heading_deg) in [(1u32, 10.0f64), (2, 130.0)] {
        h.heading_rad = heading_deg.to_radians();
        let cmds = h.stop_and_scan();
        let scan = started(&cmds)[0].0;
        let cmds = scene(&mut h, scan);
        assert!(
            !cmds.iter().any(|c| matches!(c, Command::Calibrate { .. })),
            "stop {k} calibrated alone"
        );
        assert_eq!(
            outcome(&cmds),
            Some(StopOutcome::Kept { kept: k, of: 3 }),
            "{cmds:?}"
        );
        let next = cmds
            .iter()
            .find_map(|c| match c {
                Command::Log(Notice::NextStop(n)) => Some(n.clone()),
                _ => None,
            })
            .expect("no guidance");
        assert_eq!(h.core.guidance(), Some(&next));
        kept.push(scan);
        let text = next.to_string();
        assert!(
            text.starts_with(&format!("stop {k} of 3 done: drive on")),
            "{text}"
        );
        if k == 1 {
            assert!((next.heading_deg - 190.0).abs() < 1.0, "{text}");
        } else {
            // farthest from 10 and 130 deg: 250 deg
            assert!((next.heading_deg - 250.0).abs() < 1.0, "{text}");
        }
        assert_eq!(h.core.state().name(), "kept");
        h.drive(1.0, 3.0);
    }
    // a stop whose recording fails: abandoned, the session goes on
    h.heading_rad = 200f64.to_radians();
    let cmds = h.stop_and_scan();
    let scan = started(&cmds)[0].0;
    h.event(Event::RecordingFailed {
        scan,
        error: ExternalError("disk".into()),
    });
    assert!(matches!(
        outcome(&h.take()),
        Some(StopOutcome::Abandoned(_))
    ));
    assert_eq!(h.core.kept_stops().len(), 2);
    assert_eq!(h.core.missed_stops().len(), 1);
    h.drive(1.0, 3.0);
    h.heading_rad = 250f64.to_radians();
    let cmds = h.stop_and_scan();
    let scan = started(&cmds)[0].0;
    let cmds = scene(&mut h, scan);
    let (earlier, missed) = cmds
        .iter()
        .find_map(|c| match c {
            Command::Calibrate {
                earlier, missed, ..
            } => Some((earlier.clone(), missed.clone())),
            _ => None,
        })
        .expect("the session's last stop calibrates");
    // the abandoned stop is listed with its reason, its heading and its time window
    assert_eq!(missed.len(), 1, "{missed:?}");
    let m = &missed[0];
    assert!(
        matches!(m.outcome, StopOutcome::Abandoned(_)),
        "{:?}",
        m.outcome
    );
    assert_eq!(m.stop, StopId(3));
    assert!((m.heading_rad.to_degrees() - 200.0).abs() < 1e-9);
    let (from, to) = m.window.expect("the abandoned stop had navigation");
    assert!(from <= to);
    assert!(h.core.missed_stops().is_empty());
    let scans: Vec<ScanId> = earlier.iter().map(|e| e.scan).collect();
    assert_eq!(scans, kept);
    let headings: Vec<f64> = earlier
        .iter()
        .map(|e| e.heading_rad.to_degrees().round())
        .collect();
    assert_eq!(headings, [10.0, 130.0]);
    assert_eq!(h.core.guidance(), None);
    assert!(h.core.kept_stops().is_empty());
}
