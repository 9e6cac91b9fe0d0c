//! The state machine: events in with their host time, commands out.

use std::collections::VecDeque;

use onesite_core::GpsTime;

use crate::config::{seconds_to_ns, AcquisitionConfig, Procedure};
use crate::event::{Event, ExternalError, Link, NavSample, ScannerClock, SceneReport};
use crate::pattern::ScanPattern;
use crate::reason::{Abandonment, Refusal};
use crate::state::{ScanId, ScanKind, ScanRun, State, StopId, StopOutcome, StopRecord};
use crate::windows::{plan_windows, windows_duration_s, CoarseResult, WindowScan};

/// Stop records kept (the newest); older ones are only counted.
const MAX_STOP_RECORDS: usize = 1024;

/// What the daemon's tasks must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Record the next frame of the scanner's data stream as `scan` (raw file and scene).
    ArmRecording {
        /// The scan.
        scan: ScanId,
    },
    /// Program the scan on the scanner and start it; report its progress.
    StartScan {
        /// The scan.
        scan: ScanId,
        /// The field of view to program.
        pattern: ScanPattern,
    },
    /// Find the targets in the coarse panorama `scan` of `stop` and match them to the survey
    /// (with the POS solution of the window); answer [`Event::TargetsFound`].
    FindTargets {
        /// The stop.
        stop: StopId,
        /// The coarse scan.
        scan: ScanId,
        /// The coarse scan's window, GPS time.
        window: (GpsTime, GpsTime),
    },
    /// Stop the scanner's measurement.
    AbortScan {
        /// The scan.
        scan: ScanId,
    },
    /// Stop recording `scan` (the file keeps what it has).
    DisarmRecording {
        /// The scan.
        scan: ScanId,
    },
    /// Calibrate `stop` from the scene of `scan` (the panorama, or the coarse panorama whose
    /// targets `fine` re-scanned) and the POS records of the window.
    Calibrate {
        /// The stop.
        stop: StopId,
        /// The panorama, or the coarse panorama.
        scan: ScanId,
        /// The stop's window, GPS time: from the first scan command to the last scan's end.
        window: (GpsTime, GpsTime),
        /// The fine windows, in scan order (empty for the single panorama); the targets are
        /// extracted from these.
        fine: Vec<FineScan>,
        /// The session's earlier stops, kept for this one adjustment (empty when a session is
        /// one stop).
        earlier: Vec<SessionStop>,
        /// The session's stops that were refused or abandoned since its first, in the order
        /// they ended (empty when a session is one stop): the calibration file lists them.
        missed: Vec<MissedStop>,
    },
    /// Write the calibration of `stop` to the calibration file.
    WriteCalibration {
        /// The stop.
        stop: StopId,
    },
    /// Log a notice (event log, console).
    Log(Notice),
    /// The session's plan is fulfilled (or exhausted): a daemon run for one session may end.
    SessionOver {
        /// Calibrations written.
        calibrations: u32,
        /// Stops ended, whatever their outcome.
        stops: u32,
    },
}

/// A fine window scanned at a stop.
#[derive(Debug, Clone, PartialEq)]
pub struct FineScan {
    /// The scan.
    pub scan: ScanId,
    /// Its plan.
    pub window: WindowScan,
}

/// A stop of a calibration session of several, scanned and kept for the adjustment after the
/// last.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionStop {
    /// The stop.
    pub stop: StopId,
    /// Its panorama or coarse panorama.
    pub scan: ScanId,
    /// Its window, GPS time.
    pub window: (GpsTime, GpsTime),
    /// Its fine windows.
    pub fine: Vec<FineScan>,
    /// The vehicle's heading when the stop was declared, rad (NaN: unknown).
    pub heading_rad: f64,
}

/// A stop of a calibration session of several that was refused or abandoned: not in the
/// adjustment, but listed with its reason.
#[derive(Debug, Clone, PartialEq)]
pub struct MissedStop {
    /// The stop.
    pub stop: StopId,
    /// How it ended: [`StopOutcome::Refused`] or [`StopOutcome::Abandoned`].
    pub outcome: StopOutcome,
    /// From its first scan command (or its end, when it never scanned) to its end, GPS time
    /// (absent before any navigation solution).
    pub window: Option<(GpsTime, GpsTime)>,
    /// The vehicle's heading at the stop, rad (NaN: unknown).
    pub heading_rad: f64,
}

/// Most refused or abandoned stops a session lists (the oldest are dropped beyond).
const MAX_MISSED_STOPS: usize = 64;

/// What the operator is asked to do between the stops of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct NextStop {
    /// Stops kept so far.
    pub kept: u32,
    /// Stops of the session.
    pub of: u32,
    /// Headings of the kept stops, deg in [0, 360).
    pub headings_deg: Vec<f64>,
    /// The heading asked for: the farthest from every kept one, deg.
    pub heading_deg: f64,
    /// The spread asked for from every kept stop, deg.
    pub min_spread_deg: f64,
}

impl std::fmt::Display for NextStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let earlier: Vec<String> = self
            .headings_deg
            .iter()
            .map(|h| format!("{h:.0}"))
            .collect();
        write!(
            f,
            "stop {} of {} done: drive on and stop again inside the geofence at a heading near \
             {:.0} deg, at least {:.0} deg from the earlier stops ({} deg)",
            self.kept,
            self.of,
            self.heading_deg,
            self.min_spread_deg,
            earlier.join(", ")
        )
    }
}

/// The heading farthest from every one of `headings_deg` (1 deg grid; the first best from
/// the last heading clockwise), deg.
pub fn farthest_heading_deg(headings_deg: &[f64]) -> f64 {
    let known: Vec<f64> = headings_deg
        .iter()
        .copied()
        .filter(|h| h.is_finite())
        .collect();
    let Some(&last) = known.last() else {
        return 0.0;
    };
    let gap = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    };
    let mut best = (last, -1.0);
    for k in 1..360 {
        let h = (last + f64::from(k)).rem_euclid(360.0);
        let nearest = known
            .iter()
            .map(|&g| gap(h, g))
            .fold(f64::INFINITY, f64::min);
        if nearest > best.1 + 1e-9 {
            best = (h, nearest);
        }
    }
    best.0
}

/// Something worth logging.
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// A stop of a session of several was kept: what the operator should do next.
    NextStop(NextStop),
    /// The coarse panorama's targets were found and their fine windows planned.
    WindowsPlanned {
        /// The stop.
        stop: StopId,
        /// The windows, in scan order.
        windows: Vec<WindowScan>,
        /// Surveyed targets the coarse panorama did not find.
        missing: Vec<String>,
        /// Detected targets that got no window, with why.
        unplanned: Vec<String>,
        /// Expected scanning time of the windows, s.
        expected_s: f64,
    },
    /// The state changed.
    State {
        /// GPS time of the last navigation solution, if any.
        gps_time: Option<GpsTime>,
        /// The previous state's name.
        from: &'static str,
        /// The new state.
        to: State,
    },
    /// A stop ended.
    StopEnded(StopRecord),
}

/// Which links are up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Links {
    pos_data: bool,
    pos_control: bool,
    scanner_data: bool,
    scanner_control: bool,
    gnss: bool,
}

impl Links {
    fn set(&mut self, link: Link, up: bool) {
        match link {
            Link::PosData => self.pos_data = up,
            Link::PosControl => self.pos_control = up,
            Link::ScannerData => self.scanner_data = up,
            Link::ScannerControl => self.scanner_control = up,
            Link::Gnss => self.gnss = up,
        }
    }
}

/// The scans of the stop in progress.
#[derive(Debug, Clone)]
struct StopProgress {
    stop: StopId,
    /// The panorama or coarse panorama.
    first_scan: ScanId,
    /// GPS time of the first scan command.
    window_start: GpsTime,
    /// Windows still to scan, in order.
    pending: VecDeque<WindowScan>,
    /// The window being scanned.
    current: Option<WindowScan>,
    /// Windows scanned.
    done: Vec<FineScan>,
    /// Windows planned.
    planned: u32,
    /// The vehicle's heading when the stop was declared, rad.
    heading_rad: f64,
}

/// The acquisition core. See the crate documentation.
#[derive(Debug)]
pub struct Acquisition {
    config: AcquisitionConfig,
    state: State,
    commands: VecDeque<Command>,
    now_ns: i64,
    last_nav: Option<NavSample>,
    last_nav_ns: i64,
    links: Links,
    scanner_clock: Option<ScannerClock>,
    disk_available: Option<u64>,
    armed: Option<ScanId>,
    progress: Option<StopProgress>,
    /// The session's stops kept for its one adjustment.
    kept: Vec<SessionStop>,
    /// The session's stops refused or abandoned so far.
    missed: Vec<MissedStop>,
    /// What the operator was last asked to do (cleared when the session calibrates).
    guidance: Option<NextStop>,
    stops_declared: u32,
    /// GPS time the last stop was declared at.
    declared: GpsTime,
    scans_commanded: u32,
    calibrated_this_visit: bool,
    stops: VecDeque<StopRecord>,
    stops_ended: u32,
    calibrations: u32,
    session_over: bool,
    ignored_events: u64,
}

impl Acquisition {
    /// A core waiting for the POS.
    pub fn new(config: AcquisitionConfig) -> Self {
        Self {
            config,
            state: State::WaitingForPos { alignment: None },
            commands: VecDeque::new(),
            now_ns: i64::MIN,
            last_nav: None,
            last_nav_ns: i64::MIN,
            links: Links::default(),
            scanner_clock: None,
            disk_available: None,
            armed: None,
            progress: None,
            kept: Vec::new(),
            missed: Vec::new(),
            guidance: None,
            stops_declared: 0,
            declared: GpsTime::from_ns(0),
            scans_commanded: 0,
            calibrated_this_visit: false,
            stops: VecDeque::new(),
            stops_ended: 0,
            calibrations: 0,
            session_over: false,
            ignored_events: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &AcquisitionConfig {
        &self.config
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The scan being recorded, if any (never more than one).
    pub fn armed(&self) -> Option<ScanId> {
        self.armed
    }

    /// The disk's free space last reported, bytes.
    pub fn disk_available(&self) -> Option<u64> {
        self.disk_available
    }

    /// What the operator is asked to do between the stops of a session, if anything.
    pub fn guidance(&self) -> Option<&NextStop> {
        self.guidance.as_ref()
    }

    /// The session's stops kept so far for its adjustment.
    pub fn kept_stops(&self) -> &[SessionStop] {
        &self.kept
    }

    /// The session's stops refused or abandoned so far (a session of several stops).
    pub fn missed_stops(&self) -> &[MissedStop] {
        &self.missed
    }

    /// The scanner clock's last reported state.
    pub fn scanner_clock(&self) -> Option<ScannerClock> {
        self.scanner_clock
    }

    /// The last navigation solution.
    pub fn last_nav(&self) -> Option<&NavSample> {
        self.last_nav.as_ref()
    }

    /// The newest stop records, oldest first (at most 1024).
    pub fn stops(&self) -> impl Iterator<Item = &StopRecord> {
        self.stops.iter()
    }

    /// Stops ended so far, and calibrations written.
    pub fn counts(&self) -> (u32, u32) {
        (self.stops_ended, self.calibrations)
    }

    /// Whether the session plan is fulfilled.
    pub fn is_session_over(&self) -> bool {
        self.session_over
    }

    /// Events that referred to a scan or stop no longer current (late replies), ignored.
    pub fn ignored_events(&self) -> u64 {
        self.ignored_events
    }

    /// The next command to carry out.
    pub fn poll_command(&mut self) -> Option<Command> {
        self.commands.pop_front()
    }

    /// Host time, ns, at which the core must be handed [`Event::Timer`] at the latest (`None`:
    /// no deadline is running).
    pub fn poll_timeout(&self) -> Option<i64> {
        match &self.state {
            State::Scanning(run) => {
                let mut t = run.deadline_ns;
                if let Some(m) = run.measured_ns {
                    t = t.min(m.saturating_add(self.drain_ns()));
                }
                Some(t.min(self.last_nav_ns.saturating_add(self.nav_silence_ns())))
            }
            State::FindingTargets { deadline_ns, .. }
            | State::Calibrating { deadline_ns, .. }
            | State::Writing { deadline_ns, .. } => Some(*deadline_ns),
            _ => None,
        }
    }

    /// Feeds one event received at host time `now_ns` (ns; a time earlier than one already
    /// seen is taken as the later one, so a stepped host clock cannot move deadlines back).
    pub fn handle(&mut self, event: Event, now_ns: i64) {
        self.now_ns = self.now_ns.max(now_ns);
        self.check_deadlines();
        match event {
            Event::Nav(nav) => self.on_nav(nav),
            Event::Link { link, up } => self.on_link(link, up),
            Event::ScannerClock(c) => self.scanner_clock = Some(c),
            Event::DiskSpace { available_bytes } => self.disk_available = Some(available_bytes),
            Event::RecordingArmed { scan } => {
                if let Some(run) = self.current_scan(scan) {
                    run.armed = true;
                }
            }
            Event::RecordingFailed { scan, error } => {
                if self.current_scan(scan).is_some() {
                    // The recorder is gone: nothing to disarm.
                    self.armed = None;
                    self.abandon(Abandonment::Recording(error));
                } else if self.armed == Some(scan) {
                    self.armed = None;
                }
            }
            Event::ScanStarted { scan } => {
                if let Some(run) = self.current_scan(scan) {
                    run.started = true;
                }
            }
            Event::ScanProgress { scan, percent } => {
                if let Some(run) = self.current_scan(scan) {
                    if percent.is_finite() {
                        run.progress_percent = Some(percent.clamp(0.0, 100.0));
                    }
                }
            }
            Event::ScanMeasured { scan } => {
                let now = self.now_ns;
                if let Some(run) = self.current_scan(scan) {
                    run.measured_ns.get_or_insert(now);
                }
            }
            Event::ScanControlFailed { scan, error } => {
                if self.current_scan(scan).is_some() {
                    self.abandon(Abandonment::ScanControl(error));
                }
            }
            Event::FrameStarted { scan } => {
                if let Some(run) = self.current_scan(scan) {
                    run.frame_started = true;
                }
            }
            Event::SceneComplete { scan, report } => self.on_scene_complete(scan, report),
            Event::TargetsFound { stop, result } => self.on_targets_found(stop, result),
            Event::Calibrated { stop, result } => self.on_calibrated(stop, result),
            Event::CalibrationWritten { stop, result } => self.on_written(stop, result),
            Event::Timer => {}
        }
    }

    fn drain_ns(&self) -> i64 {
        seconds_to_ns(self.config.deadlines.scene_drain_s)
    }

    fn nav_silence_ns(&self) -> i64 {
        seconds_to_ns(self.config.deadlines.nav_silence_s)
    }

    /// The running scan if it is `scan`; a late event of an earlier scan is counted.
    fn current_scan(&mut self, scan: ScanId) -> Option<&mut ScanRun> {
        match &mut self.state {
            State::Scanning(run) if run.scan == scan => Some(run),
            _ => {
                self.ignored_events += 1;
                None
            }
        }
    }

    fn check_deadlines(&mut self) {
        let now = self.now_ns;
        let reason = match &self.state {
            State::Scanning(run) => {
                if now >= run.deadline_ns {
                    Some(Abandonment::ScanDeadline {
                        deadline_s: (run.deadline_ns - run.commanded_ns) as f64 / 1e9,
                        progress_percent: run.progress_percent,
                        frame_started: run.frame_started,
                    })
                } else if run
                    .measured_ns
                    .is_some_and(|m| now >= m.saturating_add(self.drain_ns()))
                {
                    Some(Abandonment::SceneNeverCompleted {
                        waited_s: self.config.deadlines.scene_drain_s,
                    })
                } else if now >= self.last_nav_ns.saturating_add(self.nav_silence_ns()) {
                    Some(Abandonment::NavSilent {
                        limit_s: self.config.deadlines.nav_silence_s,
                    })
                } else {
                    None
                }
            }
            State::FindingTargets { deadline_ns, .. } if now >= *deadline_ns => {
                Some(Abandonment::TargetSearchDeadline {
                    deadline_s: self.config.deadlines.calibration_s,
                })
            }
            State::Calibrating { deadline_ns, .. } if now >= *deadline_ns => {
                Some(Abandonment::CalibrationDeadline {
                    deadline_s: self.config.deadlines.calibration_s,
                })
            }
            State::Writing { deadline_ns, .. } if now >= *deadline_ns => {
                Some(Abandonment::WriteDeadline {
                    deadline_s: self.config.deadlines.write_s,
                })
            }
            _ => None,
        };
        if let Some(r) = reason {
            self.abandon(r);
        }
    }

    fn go(&mut self, next: State) {
        if next == self.state {
            return;
        }
        let from = self.state.name();
        self.state = next;
        self.commands.push_back(Command::Log(Notice::State {
            gps_time: self.last_nav.map(|n| n.time),
            from,
            to: self.state.clone(),
        }));
    }

    fn is_still(&self, nav: &NavSample) -> bool {
        nav.speed_m_s <= self.config.stop.speed_max_m_s
            && nav.max_rate_rad_s <= self.config.stop.rate_max_rad_s
    }

    fn on_nav(&mut self, nav: NavSample) {
        self.last_nav = Some(nav);
        self.last_nav_ns = self.now_ns;
        // NaN distances count as outside, NaN speeds as moving.
        let inside = nav.distance_to_site_m <= self.config.stop.geofence_m;
        let moving = nav.speed_m_s.is_nan() || nav.speed_m_s >= self.config.stop.resume_speed_m_s;
        if !inside {
            // Leaving the site ends the visit: the next visit may calibrate again.
            self.calibrated_this_visit = false;
        }
        if nav.alignment != 0 {
            match &mut self.state {
                State::Scanning(_) | State::FindingTargets { .. } => {
                    self.refuse(Refusal::PosLeftNavigation {
                        alignment: nav.alignment,
                    })
                }
                State::Calibrating { .. } | State::Writing { .. } => {}
                // A stop's end holds through an alignment blip: released to `WaitingForPos`,
                // the next aligned sample found the vehicle still at the site and the stop
                // was tried again in place.
                State::Done { .. }
                | State::Kept { .. }
                | State::Refused { .. }
                | State::Abandoned { .. } => {}
                State::WaitingForPos { alignment } => *alignment = Some(nav.alignment),
                _ => self.go(State::WaitingForPos {
                    alignment: Some(nav.alignment),
                }),
            }
            return;
        }
        match self.state.clone() {
            State::WaitingForPos { .. } => self.go(State::Driving),
            State::Driving => {
                if inside
                    && !self.calibrated_this_visit
                    && !self.session_over
                    && self.is_still(&nav)
                {
                    self.go(State::Settling { since: nav.time });
                }
            }
            State::Settling { since } => {
                if !inside || !self.is_still(&nav) || self.session_over {
                    self.go(State::Driving);
                } else if nav.time.seconds_since(since) >= self.config.stop.settle_s {
                    self.start_scan(nav);
                }
            }
            State::Scanning(_) | State::FindingTargets { .. } => {
                if moving {
                    self.refuse(Refusal::MovedDuringScan {
                        speed_m_s: nav.speed_m_s,
                        limit_m_s: self.config.stop.resume_speed_m_s,
                    });
                }
            }
            State::Calibrating { .. } | State::Writing { .. } => {}
            State::Done { .. }
            | State::Kept { .. }
            | State::Refused { .. }
            | State::Abandoned { .. } => {
                // A stop's end holds until the vehicle drives on: the next stop retries.
                if moving || !inside {
                    self.go(State::Driving);
                }
            }
        }
    }

    fn on_link(&mut self, link: Link, up: bool) {
        self.links.set(link, up);
        if !up && matches!(self.state, State::Scanning(_)) {
            match link {
                Link::ScannerData => {
                    // The data task ends the recording with its connection.
                    self.armed = None;
                    self.abandon(Abandonment::LinkLost { link });
                }
                Link::PosData => self.abandon(Abandonment::LinkLost { link }),
                _ => {}
            }
        }
    }

    fn start_scan(&mut self, nav: NavSample) {
        self.stops_declared += 1;
        self.declared = nav.time;
        let stop = StopId(self.stops_declared);
        if !self.links.scanner_data {
            self.end_stop(
                stop,
                None,
                StopOutcome::Refused(Refusal::ScannerNotConnected),
            );
            return;
        }
        let needed_bytes = self.config.min_free_bytes;
        if let Some(available_bytes) = self.disk_available {
            if available_bytes < needed_bytes {
                self.end_stop(
                    stop,
                    None,
                    StopOutcome::Refused(Refusal::DiskSpace {
                        needed_bytes,
                        available_bytes,
                    }),
                );
                return;
            }
        }
        let (kind, pattern) = match self.config.procedure {
            Procedure::Panorama(p) => (ScanKind::Panorama, p),
            Procedure::CoarseFine { coarse, .. } => (ScanKind::Coarse, coarse),
        };
        let scan = self.begin_scan(stop, kind, pattern, nav.time);
        self.progress = Some(StopProgress {
            stop,
            first_scan: scan,
            window_start: nav.time,
            pending: VecDeque::new(),
            current: None,
            done: Vec::new(),
            planned: 0,
            heading_rad: nav.heading_rad,
        });
    }

    /// Commands one scan of `stop`: arm its recording, program and start it.
    fn begin_scan(
        &mut self,
        stop: StopId,
        kind: ScanKind,
        pattern: ScanPattern,
        window_start: GpsTime,
    ) -> ScanId {
        self.scans_commanded += 1;
        let scan = ScanId(self.scans_commanded);
        let now = self.now_ns;
        let run = ScanRun {
            stop,
            scan,
            kind,
            pattern,
            commanded_ns: now,
            window_start,
            deadline_ns: now.saturating_add(self.config.scan_deadline_ns(&pattern)),
            armed: false,
            started: false,
            frame_started: false,
            progress_percent: None,
            measured_ns: None,
        };
        self.armed = Some(scan);
        self.go(State::Scanning(run));
        self.commands.push_back(Command::ArmRecording { scan });
        self.commands
            .push_back(Command::StartScan { scan, pattern });
        scan
    }

    /// Scans the next planned window, or calibrates when none is left.
    fn next_window(&mut self) {
        let Some(progress) = self.progress.as_mut() else {
            return;
        };
        let stop = progress.stop;
        let window_start = progress.window_start;
        let Some(window) = progress.pending.pop_front() else {
            let fine = std::mem::take(&mut progress.done);
            let first = progress.first_scan;
            self.calibrate(stop, first, fine);
            return;
        };
        let kind = ScanKind::Fine {
            target: window.target.clone(),
            index: progress.done.len() as u32 + 1,
            of: progress.planned,
        };
        let pattern = window.pattern;
        progress.current = Some(window);
        if !self.links.scanner_data {
            self.end_stop(
                stop,
                Some(progress_first(&self.progress)),
                StopOutcome::Abandoned(Abandonment::LinkLost {
                    link: Link::ScannerData,
                }),
            );
            return;
        }
        self.begin_scan(stop, kind, pattern, window_start);
    }

    /// Commands the calibration of `stop` from its scans (and the session's kept stops), or
    /// keeps it when the session has stops to come.
    fn calibrate(&mut self, stop: StopId, scan: ScanId, fine: Vec<FineScan>) {
        let start = self
            .progress
            .as_ref()
            .map(|p| p.window_start)
            .or(self.last_nav.map(|n| n.time));
        let Some(start) = start else {
            return;
        };
        let end = self.last_nav.map_or(start, |n| n.time);
        let window = (start, end.max(start));
        let heading_rad = self.progress.as_ref().map_or(f64::NAN, |p| p.heading_rad);
        let of = self.config.session_stops.max(1);
        if (self.kept.len() as u32) + 1 < of {
            self.kept.push(SessionStop {
                stop,
                scan,
                window,
                fine,
                heading_rad,
            });
            let headings_deg: Vec<f64> = self
                .kept
                .iter()
                .map(|k| k.heading_rad.to_degrees().rem_euclid(360.0))
                .collect();
            let next = NextStop {
                kept: self.kept.len() as u32,
                of,
                heading_deg: farthest_heading_deg(&headings_deg),
                headings_deg,
                min_spread_deg: self.config.heading_spread_deg,
            };
            self.guidance = Some(next.clone());
            let kept = next.kept;
            self.end_stop(stop, Some(scan), StopOutcome::Kept { kept, of });
            self.commands
                .push_back(Command::Log(Notice::NextStop(next)));
            return;
        }
        let earlier = std::mem::take(&mut self.kept);
        let missed = std::mem::take(&mut self.missed);
        self.guidance = None;
        let deadline_ns = self
            .now_ns
            .saturating_add(seconds_to_ns(self.config.deadlines.calibration_s));
        self.go(State::Calibrating {
            stop,
            scan,
            window,
            deadline_ns,
        });
        self.commands.push_back(Command::Calibrate {
            stop,
            scan,
            window,
            fine,
            earlier,
            missed,
        });
    }

    fn on_targets_found(&mut self, stop: StopId, result: Result<CoarseResult, ExternalError>) {
        match self.state {
            State::FindingTargets { stop: current, .. } if current == stop => {}
            _ => {
                self.ignored_events += 1;
                return;
            }
        }
        let Procedure::CoarseFine { coarse, fine } = self.config.procedure else {
            return;
        };
        let found = match result {
            Ok(found) => found,
            Err(e) => {
                self.refuse(Refusal::CoarseScan(e));
                return;
            }
        };
        let head = coarse.phi_max_deg.rem_euclid(360.0);
        let (windows, errors) =
            plan_windows(&found.detections, &coarse, &fine, &self.config.limits, head);
        let expected_s = windows_duration_s(&windows, &self.config.limits, head);
        self.commands
            .push_back(Command::Log(Notice::WindowsPlanned {
                stop,
                windows: windows.clone(),
                missing: found.missing.clone(),
                unplanned: errors.iter().map(|e| e.to_string()).collect(),
                expected_s,
            }));
        if windows.is_empty() {
            self.refuse(Refusal::NoFineWindows {
                detected: found.detections.len(),
                missing: found.missing.len(),
            });
            return;
        }
        if let Some(p) = self.progress.as_mut() {
            p.planned = windows.len() as u32;
            p.pending = windows.into();
        }
        self.next_window();
    }

    fn on_scene_complete(&mut self, scan: ScanId, report: SceneReport) {
        let Some(run) = self.current_scan(scan).cloned() else {
            if self.armed == Some(scan) {
                self.armed = None;
            }
            return;
        };
        // The data task ended the recording with the frame.
        self.armed = None;
        let fraction = report.unlocked_fraction();
        let limit = self.config.max_unlocked_fraction;
        if fraction.is_nan() || limit.is_nan() || fraction > limit {
            self.refuse(Refusal::SceneNotLocked {
                unlocked_fraction: fraction,
                limit,
                untimed_echoes: report.echoes_untimed,
            });
            return;
        }
        match run.kind {
            ScanKind::Panorama => self.calibrate(run.stop, scan, Vec::new()),
            ScanKind::Coarse => {
                let end = self.last_nav.map_or(run.window_start, |n| n.time);
                let window = (run.window_start, end.max(run.window_start));
                let deadline_ns = self
                    .now_ns
                    .saturating_add(seconds_to_ns(self.config.deadlines.calibration_s));
                self.go(State::FindingTargets {
                    stop: run.stop,
                    scan,
                    deadline_ns,
                });
                self.commands.push_back(Command::FindTargets {
                    stop: run.stop,
                    scan,
                    window,
                });
            }
            ScanKind::Fine { .. } => {
                if let Some(p) = self.progress.as_mut() {
                    if let Some(window) = p.current.take() {
                        p.done.push(FineScan { scan, window });
                    }
                }
                self.next_window();
            }
        }
    }

    fn on_calibrated(
        &mut self,
        stop: StopId,
        result: Result<crate::event::CalibrationSummary, ExternalError>,
    ) {
        let State::Calibrating {
            stop: current,
            scan,
            ..
        } = self.state
        else {
            self.ignored_events += 1;
            return;
        };
        if current != stop {
            self.ignored_events += 1;
            return;
        }
        match result {
            Ok(_) => {
                let deadline_ns = self
                    .now_ns
                    .saturating_add(seconds_to_ns(self.config.deadlines.write_s));
                self.go(State::Writing {
                    stop,
                    scan,
                    deadline_ns,
                });
                self.commands.push_back(Command::WriteCalibration { stop });
            }
            Err(e) => self.refuse(Refusal::Calibration(e)),
        }
    }

    fn on_written(&mut self, stop: StopId, result: Result<(), ExternalError>) {
        let scan = match self.state {
            State::Writing {
                stop: current,
                scan,
                ..
            } if current == stop => scan,
            _ => {
                self.ignored_events += 1;
                return;
            }
        };
        match result {
            Ok(()) => {
                self.calibrated_this_visit = true;
                self.calibrations += 1;
                self.end_stop(stop, Some(scan), StopOutcome::Done);
            }
            Err(e) => self.abandon(Abandonment::Write(e)),
        }
    }

    fn refuse(&mut self, reason: Refusal) {
        self.end_current(StopOutcome::Refused(reason));
    }

    fn abandon(&mut self, reason: Abandonment) {
        self.end_current(StopOutcome::Abandoned(reason));
    }

    /// Ends the stop in progress (scanning, calibrating or writing).
    fn end_current(&mut self, outcome: StopOutcome) {
        let first = self.progress.as_ref().map(|p| p.first_scan);
        let (stop, scan) = match &self.state {
            State::Scanning(run) => (run.stop, first.or(Some(run.scan))),
            State::FindingTargets { stop, scan, .. } => (*stop, Some(*scan)),
            State::Calibrating { stop, scan, .. } => (*stop, Some(*scan)),
            State::Writing { stop, scan, .. } => (*stop, Some(*scan)),
            _ => return,
        };
        if let State::Scanning(run) = &self.state {
            let scan = run.scan;
            if self.armed == Some(scan) {
                self.armed = None;
                self.commands.push_back(Command::DisarmRecording { scan });
            }
            self.commands.push_back(Command::AbortScan { scan });
        }
        self.end_stop(stop, scan, outcome);
    }

    fn end_stop(&mut self, stop: StopId, scan: Option<ScanId>, outcome: StopOutcome) {
        let progress = self.progress.take();
        if self.config.session_stops > 1
            && matches!(outcome, StopOutcome::Refused(_) | StopOutcome::Abandoned(_))
        {
            let end = self.last_nav.map(|n| n.time);
            let start = progress.as_ref().map(|p| p.window_start).or(end);
            if self.missed.len() == MAX_MISSED_STOPS {
                self.missed.remove(0);
            }
            self.missed.push(MissedStop {
                stop,
                outcome: outcome.clone(),
                window: start.zip(end).map(|(a, b)| (a, b.max(a))),
                heading_rad: progress
                    .as_ref()
                    .map(|p| p.heading_rad)
                    .or(self.last_nav.map(|n| n.heading_rad))
                    .unwrap_or(f64::NAN),
            });
        }
        let record = StopRecord {
            stop,
            scan,
            outcome: outcome.clone(),
            ended_ns: self.now_ns,
            declared: self.declared,
        };
        self.stops_ended += 1;
        let next = match outcome {
            StopOutcome::Done => State::Done { stop },
            StopOutcome::Kept { kept, of } => State::Kept { stop, kept, of },
            StopOutcome::Refused(reason) => State::Refused { stop, reason },
            StopOutcome::Abandoned(reason) => State::Abandoned { stop, reason },
        };
        self.go(next);
        if self.stops.len() == MAX_STOP_RECORDS {
            self.stops.pop_front();
        }
        self.stops.push_back(record.clone());
        self.commands
            .push_back(Command::Log(Notice::StopEnded(record)));
        let plan = self.config.session;
        let over = plan.calibrations.is_some_and(|n| self.calibrations >= n)
            || plan.stops.is_some_and(|n| self.stops_ended >= n);
        if over && !self.session_over {
            self.session_over = true;
            self.commands.push_back(Command::SessionOver {
                calibrations: self.calibrations,
                stops: self.stops_ended,
            });
        }
    }
}

/// The first scan of the stop in progress (0 when none).
fn progress_first(progress: &Option<StopProgress>) -> ScanId {
    progress.as_ref().map_or(ScanId(0), |p| p.first_scan)
}
