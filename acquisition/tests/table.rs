//! Table-driven cases of the acquisition core, without tokio: each case feeds a sequence of
//! events and checks the commands and the end state.

mod support;

use onesite_acquisition::{
    Abandonment, CalibrationSummary, Command, Event, ExternalError, Link, Notice, Refusal, ScanId,
    SceneReport, State, StopId, StopOutcome,
};
use support::{config, Harness, S};

fn locked_scene() -> SceneReport {
    SceneReport {
        echoes_timed: 1_000_000,
        echoes_unlocked: 0,
        echoes_untimed: 0,
    }
}

fn scans_started(cmds: &[Command]) -> Vec<ScanId> {
    cmds.iter()
        .filter_map(|c| match c {
            Command::StartScan { scan, .. } => Some(*scan),
            _ => None,
        })
        .collect()
}

fn stop_outcomes(cmds: &[Command]) -> Vec<StopOutcome> {
    cmds.iter()
        .filter_map(|c| match c {
            Command::Log(Notice::StopEnded(r)) => Some(r.outcome.clone()),
            _ => None,
        })
        .collect()
}

/// The scan of the stop in progress runs to its scene and calibration file.
fn complete(h: &mut Harness, scan: ScanId, stop: StopId) {
    h.event(Event::RecordingArmed { scan });
    h.event(Event::ScanStarted { scan });
    h.drive(5.0, 0.0);
    h.event(Event::FrameStarted { scan });
    h.event(Event::ScanProgress {
        scan,
        percent: 60.0,
    });
    h.drive(4.0, 0.0);
    h.event(Event::ScanMeasured { scan });
    h.event(Event::SceneComplete {
        scan,
        report: locked_scene(),
    });
    assert!(h.take().iter().any(
        |c| matches!(c, Command::Calibrate { stop: s, scan: sc, .. } if *s == stop && *sc == scan)
    ));
    h.event(Event::Calibrated {
        stop,
        result: Ok(CalibrationSummary {
            targets_used: 11,
            residual_rms_m: 0.001,
        }),
    });
    assert!(h.take().contains(&Command::WriteCalibration { stop }));
    h.event(Event::CalibrationWritten {
        stop,
        result: Ok(()),
    });
}

#[test]
fn a_stop_settles_scans_calibrates_and_writes() {
    let mut h = Harness::new(config());
    h.drive(1.0, 5.0);
    assert_eq!(h.core.state().name(), "driving");
    let cmds = h.stop_and_scan();
    assert_eq!(scans_started(&cmds), vec![ScanId(1)]);
    assert!(cmds.contains(&Command::ArmRecording { scan: ScanId(1) }));
    assert_eq!(h.core.armed(), Some(ScanId(1)));
    complete(&mut h, ScanId(1), StopId(1));
    assert_eq!(h.core.state(), &State::Done { stop: StopId(1) });
    let cmds = h.take();
    assert_eq!(stop_outcomes(&cmds), vec![StopOutcome::Done]);
    // The done stop's record names its scan (it had none before).
    let scans: Vec<Option<ScanId>> = cmds
        .iter()
        .filter_map(|c| match c {
            Command::Log(Notice::StopEnded(r)) => Some(r.scan),
            _ => None,
        })
        .collect();
    assert_eq!(scans, vec![Some(ScanId(1))]);
    assert_eq!(h.core.armed(), None);
    // Stopping again on the same visit does not calibrate twice.
    h.drive(1.0, 2.0);
    h.drive(10.0, 0.0);
    assert!(scans_started(&h.take()).is_empty());
    assert_eq!(h.core.state().name(), "driving");
}

#[test]
fn the_window_spans_the_command_to_the_scene() {
    let mut h = Harness::new(config());
    h.stop_and_scan();
    let State::Scanning(run) = h.core.state().clone() else {
        panic!("{:?}", h.core.state())
    };
    h.drive(8.0, 0.0);
    h.event(Event::SceneComplete {
        scan: run.scan,
        report: locked_scene(),
    });
    let window = h
        .take()
        .into_iter()
        .find_map(|c| match c {
            Command::Calibrate { window, .. } => Some(window),
            _ => None,
        })
        .unwrap();
    assert_eq!(window.0, run.window_start);
    assert_eq!(window.1, h.core.last_nav().unwrap().time);
    assert!(window.1.seconds_since(window.0) >= 8.0, "{window:?}");
}

#[test]
fn a_stalled_scan_is_abandoned_at_its_deadline_and_the_next_stop_calibrates() {
    let mut h = Harness::new(config());
    h.stop_and_scan();
    let State::Scanning(run) = h.core.state().clone() else {
        panic!("{:?}", h.core.state())
    };
    let commanded = run.commanded_ns;
    h.event(Event::RecordingArmed { scan: ScanId(1) });
    h.event(Event::ScanStarted { scan: ScanId(1) });
    h.event(Event::ScanProgress {
        scan: ScanId(1),
        percent: 12.0,
    });
    // The data stalls: no scene ever arrives. Deadline 10 s + 5 s.
    let left = (commanded + 15 * S - h.now_ns) as f64 * 1e-9;
    h.drive(left - 0.1, 0.0);
    assert_eq!(h.core.state().name(), "scanning");
    h.drive(0.2, 0.0);
    let cmds = h.take();
    let State::Abandoned { stop, reason } = h.core.state().clone() else {
        panic!("{:?}", h.core.state())
    };
    assert_eq!(stop, StopId(1));
    assert_eq!(
        reason,
        Abandonment::ScanDeadline {
            deadline_s: 15.0,
            progress_percent: Some(12.0),
            frame_started: false
        }
    );
    assert!(h.now_ns - commanded >= 15 * S);
    assert!(cmds.contains(&Command::AbortScan { scan: ScanId(1) }));
    assert!(cmds.contains(&Command::DisarmRecording { scan: ScanId(1) }));
    assert_eq!(h.core.armed(), None);
    assert_eq!(
        reason.to_string(),
        "the scan did not complete within its 15.0 s deadline (scanner at 12 %, no frame data)"
    );
    // A late scene of the abandoned scan is ignored.
    h.event(Event::SceneComplete {
        scan: ScanId(1),
        report: locked_scene(),
    });
    assert!(!h
        .take()
        .iter()
        .any(|c| matches!(c, Command::Calibrate { .. })));
    // Drive on, stop again: scan 2 of stop 2 calibrates.
    let cmds = h.stop_and_scan();
    assert_eq!(scans_started(&cmds), vec![ScanId(2)]);
    complete(&mut h, ScanId(2), StopId(2));
    assert_eq!(h.core.state(), &State::Done { stop: StopId(2) });
}

#[test]
fn failures_during_the_scan_abandon_it_with_their_reason() {
    type Case = (&'static str, fn(&mut Harness), Abandonment);
    let cases: [Case; 6] = [
        (
            "arm failed",
            |h| {
                h.event(Event::RecordingFailed {
                    scan: ScanId(1),
                    error: ExternalError::new("the scanner data task is not running"),
                })
            },
            Abandonment::Recording(ExternalError::new("the scanner data task is not running")),
        ),
        (
            "control failed",
            |h| {
                h.event(Event::ScanControlFailed {
                    scan: ScanId(1),
                    error: ExternalError::new("no reply to MEAS_START within 10 s"),
                })
            },
            Abandonment::ScanControl(ExternalError::new("no reply to MEAS_START within 10 s")),
        ),
        (
            "scanner data lost",
            |h| {
                h.event(Event::Link {
                    link: Link::ScannerData,
                    up: false,
                })
            },
            Abandonment::LinkLost {
                link: Link::ScannerData,
            },
        ),
        (
            "POS data lost",
            |h| {
                h.event(Event::Link {
                    link: Link::PosData,
                    up: false,
                })
            },
            Abandonment::LinkLost {
                link: Link::PosData,
            },
        ),
        (
            "POS silent",
            |h| h.advance(2 * S),
            Abandonment::NavSilent { limit_s: 1.0 },
        ),
        (
            "scene never completes after the scanner finished",
            |h| {
                h.event(Event::ScanMeasured { scan: ScanId(1) });
                h.drive(2.5, 0.0);
            },
            Abandonment::SceneNeverCompleted { waited_s: 2.0 },
        ),
    ];
    for (name, act, expected) in cases {
        let mut h = Harness::new(config());
        h.stop_and_scan();
        h.event(Event::RecordingArmed { scan: ScanId(1) });
        act(&mut h);
        match h.core.state() {
            State::Abandoned { reason, .. } => assert_eq!(reason, &expected, "{name}"),
            other => panic!("{name}: {other:?}"),
        }
        assert!(
            h.take().contains(&Command::AbortScan { scan: ScanId(1) }),
            "{name}: no abort"
        );
        assert_eq!(h.core.armed(), None, "{name}");
    }
}

#[test]
fn refusals_carry_their_numbers() {
    // Moving during the scan.
    let mut h = Harness::new(config());
    h.stop_and_scan();
    h.drive(0.1, 0.7);
    assert_eq!(
        h.core.state(),
        &State::Refused {
            stop: StopId(1),
            reason: Refusal::MovedDuringScan {
                speed_m_s: 0.7,
                limit_m_s: 0.5
            }
        }
    );
    // POS left navigation.
    let mut h = Harness::new(config());
    h.stop_and_scan();
    let n = h.nav_sample(0.0, 10.0, 3);
    h.event(Event::Nav(n));
    assert!(matches!(
        h.core.state(),
        State::Refused {
            reason: Refusal::PosLeftNavigation { alignment: 3 },
            ..
        }
    ));
    // A scene without locked time is never calibrated.
    let mut h = Harness::new(config());
    h.stop_and_scan();
    h.event(Event::SceneComplete {
        scan: ScanId(1),
        report: SceneReport {
            echoes_timed: 1000,
            echoes_unlocked: 10,
            echoes_untimed: 0,
        },
    });
    let cmds = h.take();
    assert!(!cmds.iter().any(|c| matches!(c, Command::Calibrate { .. })));
    match h.core.state() {
        State::Refused {
            reason: Refusal::SceneNotLocked {
                unlocked_fraction, ..
            },
            ..
        } => assert!((unlocked_fraction - 0.01).abs() < 1e-12),
        other => panic!("{other:?}"),
    }
    // The scanner data link down when the scan is due: no scan.
    let mut h = Harness::new(config());
    h.event(Event::Link {
        link: Link::ScannerData,
        up: false,
    });
    let cmds = h.stop_and_scan();
    assert!(scans_started(&cmds).is_empty());
    assert_eq!(
        stop_outcomes(&cmds),
        vec![StopOutcome::Refused(Refusal::ScannerNotConnected)]
    );
}

/// A refused stop's end holds until the vehicle drives on, also through a POS alignment blip
/// (or a Group 1 without its alignment field): the vehicle still at the site is not a new
/// stop (before, the blip released it and the stop was tried again in place).
#[test]
fn a_refusal_waits_for_the_next_stop() {
    for blip in [false, true] {
        let mut h = Harness::new(config());
        h.stop_and_scan();
        h.event(Event::SceneComplete {
            scan: ScanId(1),
            report: locked_scene(),
        });
        h.event(Event::Calibrated {
            stop: StopId(1),
            result: Err(ExternalError::new("only 3 targets matched, need 4")),
        });
        assert_eq!(
            h.core.state().to_string(),
            "refused (calibration refused: only 3 targets matched, need 4)"
        );
        h.take();
        if blip {
            h.advance(S / 10);
            let unaligned = h.nav_sample(0.0, 10.0, u8::MAX);
            h.event(Event::Nav(unaligned));
            assert_eq!(h.core.state().name(), "refused");
        }
        h.drive(30.0, 0.0);
        assert!(
            scans_started(&h.take()).is_empty(),
            "retried on the same stop (alignment blip: {blip})"
        );
        let cmds = h.stop_and_scan();
        assert_eq!(scans_started(&cmds), vec![ScanId(2)]);
    }
}

#[test]
fn calibration_and_write_have_deadlines() {
    let mut h = Harness::new(config());
    h.stop_and_scan();
    h.event(Event::SceneComplete {
        scan: ScanId(1),
        report: locked_scene(),
    });
    h.drive(19.9, 0.0);
    assert_eq!(h.core.state().name(), "calibrating");
    h.drive(0.2, 0.0);
    assert!(matches!(
        h.core.state(),
        State::Abandoned {
            reason: Abandonment::CalibrationDeadline { .. },
            ..
        }
    ));
    // A result that comes after the deadline is ignored.
    h.event(Event::Calibrated {
        stop: StopId(1),
        result: Ok(CalibrationSummary {
            targets_used: 9,
            residual_rms_m: 0.002,
        }),
    });
    assert!(!h
        .take()
        .iter()
        .any(|c| matches!(c, Command::WriteCalibration { .. })));

    let mut h = Harness::new(config());
    h.stop_and_scan();
    h.event(Event::SceneComplete {
        scan: ScanId(1),
        report: locked_scene(),
    });
    h.event(Event::Calibrated {
        stop: StopId(1),
        result: Ok(CalibrationSummary {
            targets_used: 9,
            residual_rms_m: 0.002,
        }),
    });
    h.advance(4 * S);
    assert!(matches!(
        h.core.state(),
        State::Abandoned {
            reason: Abandonment::WriteDeadline { .. },
            ..
        }
    ));
}

#[test]
fn the_session_ends_after_its_plan() {
    let mut c = config();
    c.session.stops = Some(2);
    let mut h = Harness::new(c);
    h.stop_and_scan();
    h.event(Event::ScanControlFailed {
        scan: ScanId(1),
        error: ExternalError::new("refused MEAS_START"),
    });
    assert!(!h.core.is_session_over());
    h.stop_and_scan();
    h.drive(0.2, 1.0);
    let cmds = h.take();
    assert!(cmds.contains(&Command::SessionOver {
        calibrations: 0,
        stops: 2
    }));
    assert!(h.core.is_session_over());
    // Nothing more is scanned.
    assert!(scans_started(&h.stop_and_scan()).is_empty());

    let mut c = config();
    c.session.calibrations = Some(1);
    let mut h = Harness::new(c);
    h.stop_and_scan();
    complete(&mut h, ScanId(1), StopId(1));
    assert!(h.take().contains(&Command::SessionOver {
        calibrations: 1,
        stops: 1
    }));
}

#[test]
fn waiting_for_the_pos_and_the_geofence() {
    let mut h = Harness::new(config());
    let n = h.nav_sample(0.0, 10.0, 1);
    h.event(Event::Nav(n));
    assert_eq!(h.core.state(), &State::WaitingForPos { alignment: Some(1) });
    for _ in 0..100 {
        h.advance(S / 10);
        let n = h.nav_sample(0.0, 500.0, 0);
        h.event(Event::Nav(n));
    }
    assert_eq!(h.core.state().name(), "driving");
    assert!(scans_started(&h.take()).is_empty());
    // NaN speed is never "still".
    h.drive(5.0, f64::NAN);
    assert_eq!(h.core.state().name(), "driving");
}

#[test]
fn states_render_as_sentences() {
    assert_eq!(
        Refusal::SceneNotLocked {
            unlocked_fraction: 0.25,
            limit: 1e-4,
            untimed_echoes: 95_607
        }
        .to_string(),
        "25.0000 % of the scene's echoes have no PPS-locked time (limit 0.0100 %, 95607 without any time)"
    );
    assert_eq!(
        Abandonment::LinkLost {
            link: Link::ScannerData
        }
        .to_string(),
        "the scanner.data link went down during the scan"
    );
}

#[test]
fn a_disk_too_small_for_the_scan_refuses_the_stop_before_arming() {
    let needed = 2_600_000_000;
    // (free space reported, whether the scan is armed)
    for (available, armed) in [
        (None, true),
        (Some(needed - 1), false),
        (Some(0), false),
        (Some(needed), true),
        (Some(u64::MAX), true),
    ] {
        let mut c = config();
        c.min_free_bytes = needed;
        let mut h = Harness::new(c);
        if let Some(available_bytes) = available {
            h.event(Event::DiskSpace { available_bytes });
        }
        let cmds = h.stop_and_scan();
        let arms = cmds
            .iter()
            .any(|c| matches!(c, Command::ArmRecording { .. }));
        assert_eq!(arms, armed, "{available:?}");
        assert_eq!(!scans_started(&cmds).is_empty(), armed, "{available:?}");
        if !armed {
            let refusal = Refusal::DiskSpace {
                needed_bytes: needed,
                available_bytes: available.unwrap(),
            };
            assert_eq!(stop_outcomes(&cmds), vec![StopOutcome::Refused(refusal)]);
            assert!(h
                .core
                .state()
                .to_string()
                .contains("the scan needs 2.60 GB"));
        }
    }
    // Space freed after the refusal: the next stop scans.
    let mut c = config();
    c.min_free_bytes = needed;
    let mut h = Harness::new(c);
    h.event(Event::DiskSpace { available_bytes: 1 });
    h.stop_and_scan();
    h.event(Event::DiskSpace {
        available_bytes: needed * 2,
    });
    h.drive(1.0, 5.0);
    assert_eq!(scans_started(&h.stop_and_scan()), vec![ScanId(1)]);
}
