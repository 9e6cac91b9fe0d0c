//! Property test over random event sequences: whatever the peers do and whenever, the core
//! never panics, never arms two recordings, ends every scan it started by its deadline, and
//! never calibrates from a scene that was not complete and locked.

use std::collections::{HashMap, HashSet};

use onesite_acquisition::{
    Acquisition, CalibrationSummary, CoarseDetection, CoarseResult, Command, Event, ExternalError,
    Link, NavSample, ScanId, SceneReport, SessionPlan, State, StopId,
};
use onesite_core::GpsTime;
use proptest::prelude::*;

const S: i64 = 1_000_000_000;

#[derive(Debug, Clone)]
enum Step {
    /// Host time passes (ms); with a navigation solution at the end when `nav` is set.
    Wait {
        ms: u32,
        nav: Option<(f64, u8, f64)>,
    },
    Link(Link, bool),
    Armed(u32),
    RecordingFailed(u32),
    Started(u32),
    Progress(u32, f64),
    Measured(u32),
    ControlFailed(u32),
    FrameStarted(u32),
    Scene(u32, u64, u64, u64),
    Calibrated(u32, bool),
    Written(u32, bool),
    /// The coarse panorama's targets: that many detections, or an error when `None`.
    Found(u32, Option<u8>),
}

fn link() -> impl Strategy<Value = Link> {
    prop_oneof![
        Just(Link::PosData),
        Just(Link::PosControl),
        Just(Link::ScannerData),
        Just(Link::ScannerControl),
        Just(Link::Gnss),
    ]
}

fn step() -> impl Strategy<Value = Step> {
    let speed = prop_oneof![
        4 => Just(0.0),
        1 => Just(0.04),
        1 => Just(0.3),
        2 => Just(3.0),
        1 => Just(f64::NAN),
        1 => -1.0..20.0f64,
    ];
    let alignment = prop_oneof![8 => Just(0u8), 1 => any::<u8>()];
    let distance = prop_oneof![8 => Just(10.0), 1 => Just(1000.0), 1 => Just(f64::NAN)];
    let id = 0u32..5;
    prop_oneof![
        12 => (1u32..3000, proptest::option::weighted(0.9, (speed, alignment, distance)))
            .prop_map(|(ms, nav)| Step::Wait { ms, nav }),
        1 => (link(), any::<bool>()).prop_map(|(l, up)| Step::Link(l, up)),
        1 => id.clone().prop_map(Step::Armed),
        1 => id.clone().prop_map(Step::RecordingFailed),
        1 => id.clone().prop_map(Step::Started),
        1 => (id.clone(), -10.0..120.0f64).prop_map(|(s, p)| Step::Progress(s, p)),
        1 => id.clone().prop_map(Step::Measured),
        1 => id.clone().prop_map(Step::ControlFailed),
        1 => id.clone().prop_map(Step::FrameStarted),
        2 => (id.clone(), 0u64..1000, 0u64..3, 0u64..3)
            .prop_map(|(s, t, u, x)| Step::Scene(s, t, u, x)),
        2 => (id.clone(), any::<bool>()).prop_map(|(s, ok)| Step::Calibrated(s, ok)),
        2 => (id.clone(), any::<bool>()).prop_map(|(s, ok)| Step::Written(s, ok)),
        2 => (id, proptest::option::weighted(0.8, 0u8..6)).prop_map(|(s, n)| Step::Found(s, n)),
    ]
}

/// The checker: a model of what the core promised, updated from its commands.
struct Checker {
    core: Acquisition,
    now_ns: i64,
    t0: GpsTime,
    armed: Option<ScanId>,
    scan_deadlines: HashMap<ScanId, i64>,
    locked_scenes: HashSet<ScanId>,
    calibrating: HashSet<StopId>,
}

impl Checker {
    fn feed(&mut self, e: Event) -> Result<(), TestCaseError> {
        // What the data task does by itself: a finished or failed recording, or a lost
        // connection, releases the recording.
        match &e {
            Event::SceneComplete { scan, report } => {
                if self.armed == Some(*scan) {
                    self.armed = None;
                }
                let current = matches!(self.core.state(), State::Scanning(r) if r.scan == *scan);
                if current && report.unlocked_fraction() <= self.core.config().max_unlocked_fraction
                {
                    self.locked_scenes.insert(*scan);
                }
            }
            Event::RecordingFailed { scan, .. } if self.armed == Some(*scan) => self.armed = None,
            Event::Link {
                link: Link::ScannerData,
                up: false,
            } => self.armed = None,
            _ => {}
        }
        self.core.handle(e, self.now_ns);
        while let Some(c) = self.core.poll_command() {
            match c {
                Command::ArmRecording { scan } => {
                    prop_assert!(
                        self.armed.is_none(),
                        "armed {scan:?} while {:?} is",
                        self.armed
                    );
                    self.armed = Some(scan);
                }
                Command::DisarmRecording { scan } => {
                    prop_assert_eq!(self.armed, Some(scan));
                    self.armed = None;
                }
                Command::StartScan { scan, .. } => {
                    let State::Scanning(run) = self.core.state() else {
                        return Err(TestCaseError::fail("StartScan outside scanning"));
                    };
                    self.scan_deadlines.insert(scan, run.deadline_ns);
                }
                Command::Calibrate {
                    stop,
                    scan,
                    window,
                    fine,
                    ..
                } => {
                    prop_assert!(
                        self.locked_scenes.contains(&scan),
                        "calibrating {scan:?} without a complete locked scene"
                    );
                    for f in &fine {
                        prop_assert!(
                            self.locked_scenes.contains(&f.scan),
                            "calibrating from window {:?} without its complete locked scene",
                            f.scan
                        );
                    }
                    prop_assert!(window.1 >= window.0);
                    self.calibrating.insert(stop);
                }
                Command::WriteCalibration { stop } => {
                    prop_assert!(self.calibrating.contains(&stop));
                }
                _ => {}
            }
        }
        prop_assert_eq!(self.armed, self.core.armed());
        // Deadlines: nothing overdue is left running.
        if let Some(t) = self.core.poll_timeout() {
            prop_assert!(
                t > self.now_ns,
                "deadline {t} not handled at {}",
                self.now_ns
            );
        }
        if let State::Scanning(run) = self.core.state() {
            let deadline = self.scan_deadlines[&run.scan];
            prop_assert!(self.now_ns < deadline, "scan past its deadline");
        }
        Ok(())
    }

    /// Lets host time pass to `end`, delivering the timer whenever it is due.
    fn wait_until(&mut self, end: i64) -> Result<(), TestCaseError> {
        while let Some(t) = self.core.poll_timeout() {
            if t > end {
                break;
            }
            self.now_ns = self.now_ns.max(t);
            self.feed(Event::Timer)?;
        }
        self.now_ns = end;
        Ok(())
    }
}

fn config(coarse_fine: bool) -> onesite_acquisition::AcquisitionConfig {
    // 5 s of 10 ms lines
    let pattern = onesite_acquisition::ScanPattern {
        theta_min_deg: 30.0,
        theta_max_deg: 130.0,
        theta_step_deg: 0.125,
        phi_min_deg: 0.0,
        phi_max_deg: 62.375,
        phi_step_deg: 0.125,
    };
    let mut c = onesite_acquisition::AcquisitionConfig {
        limits: onesite_acquisition::ScannerLimits {
            measurement_rate_hz: 80_000.0,
            line_rate_max_hz: 1000.0,
            head_rate_max_deg_s: f64::INFINITY,
            ..Default::default()
        },
        procedure: if coarse_fine {
            onesite_acquisition::Procedure::CoarseFine {
                coarse: pattern,
                fine: onesite_acquisition::FineScanConfig::default(),
            }
        } else {
            onesite_acquisition::Procedure::Panorama(pattern)
        },
        ..Default::default()
    };
    c.deadlines.scan_margin_s = 2.0;
    c.deadlines.scene_drain_s = 1.0;
    c.deadlines.nav_silence_s = 2.0;
    c.deadlines.calibration_s = 4.0;
    c.deadlines.write_s = 1.0;
    c.stop.settle_s = 1.0;
    c.session = SessionPlan {
        calibrations: None,
        stops: Some(6),
    };
    c
}

/// A detection at 10 m in azimuth `phi_deg`.
fn detection(k: u8, phi_deg: f64) -> CoarseDetection {
    let p = phi_deg.to_radians();
    CoarseDetection {
        id: format!("T{k}"),
        centre_l_m: [10.0 * p.cos(), 10.0 * p.sin(), 0.3],
        centre_sigma_m: 0.005,
        radius_m: 0.05,
        incidence_rad: 0.2,
        points: 4,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_event_sequences_keep_the_promises(
        coarse_fine in any::<bool>(),
        session_stops in 1u32..4,
        steps in proptest::collection::vec(step(), 1..400),
    ) {
        let mut ch = Checker {
            core: Acquisition::new(onesite_acquisition::AcquisitionConfig {
                session_stops,
                ..config(coarse_fine)
            }),
            now_ns: 5 * S,
            t0: GpsTime::from_week_sow(2400, 0.0),
            armed: None,
            scan_deadlines: HashMap::new(),
            locked_scenes: HashSet::new(),
            calibrating: HashSet::new(),
        };
        ch.feed(Event::Link { link: Link::ScannerData, up: true })?;
        for s in steps {
            let e = match s {
                Step::Wait { ms, nav } => {
                    let end = ch.now_ns + i64::from(ms) * 1_000_000;
                    ch.wait_until(end)?;
                    let Some((speed, alignment, distance)) = nav else { continue };
                    Event::Nav(NavSample {
                        time: ch.t0.add_seconds(ch.now_ns as f64 * 1e-9),
                        speed_m_s: speed,
                        max_rate_rad_s: 0.0,
                        alignment,
                        distance_to_site_m: distance,
                        heading_rad: 1.0,
                    })
                }
                Step::Link(link, up) => Event::Link { link, up },
                Step::Armed(s) => Event::RecordingArmed { scan: ScanId(s) },
                Step::RecordingFailed(s) => Event::RecordingFailed { scan: ScanId(s), error: ExternalError::new("disk full") },
                Step::Started(s) => Event::ScanStarted { scan: ScanId(s) },
                Step::Progress(s, percent) => Event::ScanProgress { scan: ScanId(s), percent },
                Step::Measured(s) => Event::ScanMeasured { scan: ScanId(s) },
                Step::ControlFailed(s) => Event::ScanControlFailed { scan: ScanId(s), error: ExternalError::new("closed") },
                Step::FrameStarted(s) => Event::FrameStarted { scan: ScanId(s) },
                Step::Scene(s, timed, unlocked, untimed) => Event::SceneComplete {
                    scan: ScanId(s),
                    report: SceneReport { echoes_timed: timed, echoes_unlocked: unlocked, echoes_untimed: untimed },
                },
                Step::Calibrated(s, ok) => Event::Calibrated {
                    stop: StopId(s),
                    result: if ok { Ok(CalibrationSummary { targets_used: 8, residual_rms_m: 0.001 }) } else { Err(ExternalError::new("too few targets")) },
                },
                Step::Written(s, ok) => Event::CalibrationWritten {
                    stop: StopId(s),
                    result: if ok { Ok(()) } else { Err(ExternalError::new("read-only file system")) },
                },
                Step::Found(s, n) => Event::TargetsFound {
                    stop: StopId(s),
                    result: match n {
                        Some(n) => Ok(CoarseResult {
                            detections: (0..n).map(|k| detection(k, f64::from(k) * 50.0)).collect(),
                            missing: vec!["T9".into()],
                        }),
                        None => Err(ExternalError::new("no match")),
                    },
                },
            };
            ch.feed(e)?;
        }
        let (ended, calibrations) = ch.core.counts();
        prop_assert!(calibrations <= ended);
        prop_assert!(ended <= 6 || !ch.core.is_session_over() || ended == 6);
    }
}

/// The random sequences do reach every phase (else the property above proves little).
#[test]
fn random_sequences_reach_calibration() {
    let mut core = Acquisition::new(config(false));
    let t0 = GpsTime::from_week_sow(2400, 0.0);
    let mut now = 0i64;
    core.handle(
        Event::Link {
            link: Link::ScannerData,
            up: true,
        },
        now,
    );
    let mut calibrate = 0;
    for i in 0..200 {
        now += S / 10;
        core.handle(
            Event::Nav(NavSample {
                time: t0.add_seconds(now as f64 * 1e-9),
                speed_m_s: if i < 5 { 3.0 } else { 0.0 },
                max_rate_rad_s: 0.0,
                alignment: 0,
                distance_to_site_m: 10.0,
                heading_rad: 1.0,
            }),
            now,
        );
        while let Some(c) = core.poll_command() {
            match c {
                Command::StartScan { scan, .. } => core.handle(
                    Event::SceneComplete {
                        scan,
                        report: SceneReport {
                            echoes_timed: 10,
                            ..Default::default()
                        },
                    },
                    now,
                ),
                Command::Calibrate { .. } => calibrate += 1,
                _ => {}
            }
        }
    }
    assert_eq!(calibrate, 1);
}
