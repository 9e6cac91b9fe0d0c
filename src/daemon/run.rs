//! The daemon's hub: starts one task per source, feeds the orchestrator with the POS solution,
//! carries its actions out (command the scan, record the scene, calibrate), keeps the session
//! folder and the status line. `onesite run` and `onesite demo` both end up here.

use std::path::PathBuf;
use std::time::Duration;

use nalgebra::Vector3;
use onesite_core::geodesy::Geodetic;
use onesite_core::GpsTime;
use onesite_poslv::{Frame, Group, GroupFrame, TimeBase};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

use super::clock::SharedClock;
use super::config::Config;
use super::drivers::gnss::{spawn_serial_reader, GnssEvent};
use super::drivers::pos::{self, PosEvent};
use super::drivers::scanner::{self, ScannerCommand, ScannerEvent};
use super::drivers::scanner_control::{ControlError, ScannerControl};
use super::drivers::LinkChange;
use super::orchestrator::{Action, NavObservation, Orchestrator, State};
use super::pps::PpsEdge;
use super::session::{Capture, Event, Session, SessionError};
use super::status::Status;
use crate::calib::pos_input::pos_records_from_bytes;
use crate::calib::site::SiteError;
use crate::calib::{
    calibrate_stop, Calibration, CalibrationConfig, Scene, SceneBufferConfig, SiteFile,
    SurveyedTarget,
};
use crate::extract::Threshold;
use crate::scan::ScanConfig;
use crate::timetag::LockState;

/// How long a run lasts and what it reports.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Name of the session folder (e.g. the start time).
    pub session_name: String,
    /// End the run after the first calibration file is written (the demo and the tests).
    pub stop_after_calibration: bool,
    /// End the run after this many refusals (tests); `None` = never.
    pub stop_after_refusals: Option<usize>,
    /// Receives the state name at every transition (progress display).
    pub phase: Option<watch::Sender<String>>,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct RunOutcome {
    /// The session folder.
    pub session: PathBuf,
    /// The calibration written, if any, with its file.
    pub calibration: Option<(Calibration, PathBuf)>,
    /// Refusals, in order, one sentence each.
    pub refusals: Vec<String>,
    /// Host time spent in each state, in order of entry: (state, seconds).
    pub phases: Vec<(String, f64)>,
    /// The last status.
    pub status: Status,
}

/// Why the daemon could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DaemonError {
    /// The session folder could not be created.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The site file is unusable.
    #[error(transparent)]
    Site(#[from] SiteError),
    /// The site has no surveyed target.
    #[error("the site file {path} lists no surveyed target")]
    NoTargets {
        /// The site file.
        path: PathBuf,
    },
}

/// The records of the POS data-port bytes kept in memory for calibration (the newest
/// `MAX_POS_RING` bytes), cut at a `$GRP` so the framer starts clean.
const MAX_POS_RING: usize = 64 << 20;

struct Hub {
    config: Config,
    clock: SharedClock,
    options: RunOptions,
    session: Session,
    pos_capture: Option<Capture>,
    nmea_capture: Option<Capture>,
    pos_ring: Vec<u8>,
    orchestrator: Orchestrator,
    status: Status,
    site_name: String,
    site_origin: Vector3<f64>,
    survey: Vec<SurveyedTarget>,
    calib_config: CalibrationConfig,
    week: Option<u32>,
    week_tx: watch::Sender<Option<u32>>,
    scanner_cmd: mpsc::Sender<ScannerCommand>,
    scan_task: Option<JoinHandle<Result<(), ControlError>>>,
    calib_task: Option<JoinHandle<Result<Calibration, String>>>,
    pending_scene: Option<Scene>,
    last_nav_time: GpsTime,
    outcome: RunOutcome,
    phase_started_ns: i64,
    gnss_model: Option<onesite_nmea::TimeModel>,
}

/// Runs the daemon until `cancel` (or the options' end condition).
pub async fn run(
    config: Config,
    clock: SharedClock,
    options: RunOptions,
    cancel: CancellationToken,
) -> Result<RunOutcome, DaemonError> {
    let site = SiteFile::read(&config.site.file)?;
    let survey = site.surveyed_targets(&config.site.file)?;
    if survey.is_empty() {
        return Err(DaemonError::NoTargets {
            path: config.site.file.clone(),
        });
    }
    let site_origin =
        survey.iter().fold(Vector3::zeros(), |a, t| a + t.x_e_m) / survey.len() as f64;
    let mut calib_config = CalibrationConfig {
        extract: site.extract_config(),
        stop: site.stop,
        ..CalibrationConfig::default()
    };
    calib_config.max_unlocked_fraction = config.calibration.max_unlocked_fraction.unwrap_or(1e-4);
    if let Some(db) = config.calibration.threshold_db {
        calib_config.extract.threshold = match calib_config.extract.threshold {
            Threshold::Amplitude { .. } => Threshold::Amplitude { min_db: db },
            Threshold::Reflectance { .. } => Threshold::Reflectance { min_db: db },
        };
    }
    let mut session = Session::create(&config.output.folder, &options.session_name)?;
    let pos_capture = open_capture(&mut session, "pos.bin", &clock);
    let nmea_capture = if config.gnss.is_some() {
        open_capture(&mut session, "nmea.log", &clock)
    } else {
        None
    };

    let (pos_tx, mut pos_rx) = mpsc::channel::<PosEvent>(4096);
    let (scan_tx, mut scan_rx) = mpsc::channel::<ScannerEvent>(256);
    let (cmd_tx, cmd_rx) = mpsc::channel::<ScannerCommand>(8);
    let (week_tx, week_rx) = watch::channel(None);
    let tasks = CancellationToken::new();
    let mut handles = vec![
        tokio::spawn(pos::run_data(
            config.pos.clone(),
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
        )),
        tokio::spawn(pos::run_control(
            config.pos.clone(),
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
        )),
        tokio::spawn(scanner::run_data(
            config.scanner.data.clone(),
            ScanConfig::default(),
            week_rx,
            clock.clone(),
            cmd_rx,
            scan_tx,
            tasks.clone(),
        )),
    ];
    if let Some(listen) = config.pos.display_listen {
        handles.push(tokio::spawn(pos::run_display(
            listen,
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
        )));
    }
    drop(pos_tx);
    let (mut gnss_rx, mut pps_rx) = start_gnss(&config, &clock);

    let status = Status {
        state: State::WaitingForPos.to_string(),
        scanner_clock: "no-data".into(),
        gnss_time: if config.gnss.is_some() {
            "starting".into()
        } else {
            "absent".into()
        },
        ..Status::default()
    };
    let mut hub = Hub {
        orchestrator: Orchestrator::new(config.stop, config.site.geofence_radius_m),
        phase_started_ns: clock.now_ns(),
        gnss_model: config
            .gnss
            .as_ref()
            .map(|_| onesite_nmea::TimeModel::new(Default::default())),
        outcome: RunOutcome {
            session: session.folder().to_owned(),
            ..RunOutcome::default()
        },
        config,
        clock,
        options,
        session,
        pos_capture,
        nmea_capture,
        pos_ring: Vec::new(),
        status,
        site_name: site.name.clone(),
        site_origin,
        survey,
        calib_config,
        week: None,
        week_tx,
        scanner_cmd: cmd_tx,
        scan_task: None,
        calib_task: None,
        pending_scene: None,
        last_nav_time: GpsTime::default(),
    };
    hub.report_phase(State::WaitingForPos.name());
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            () = cancel.cancelled() => break,
            Some(ev) = pos_rx.recv() => hub.on_pos(ev),
            Some(ev) = scan_rx.recv() => hub.on_scanner(ev),
            Some(ev) = recv_opt(&mut gnss_rx) => hub.on_gnss(ev),
            Some(edge) = recv_opt(&mut pps_rx) => hub.on_pps(edge),
            r = join_opt(&mut hub.scan_task) => {
                hub.scan_task = None;
                hub.on_scan_control(r);
            }
            r = join_opt(&mut hub.calib_task) => {
                hub.calib_task = None;
                hub.on_calibrated(r);
            }
            _ = tick.tick() => hub.write_status(),
        }
        if hub.finished() {
            break;
        }
    }
    tasks.cancel();
    for h in handles {
        let _ = h.await;
    }
    hub.write_status();
    hub.close_phase();
    if let Some(c) = hub.pos_capture.as_mut() {
        let _ = c.sync();
    }
    hub.outcome.status = hub.status.clone();
    Ok(hub.outcome)
}

fn open_capture(session: &mut Session, name: &str, clock: &SharedClock) -> Option<Capture> {
    match session.capture(name) {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::error!(error = %e, "capture disabled");
            let _ = session.log(&Event::DiskError {
                host_time_ns: clock.now_ns(),
                message: e.to_string(),
            });
            None
        }
    }
}

type PpsRx = mpsc::Receiver<Result<PpsEdge, super::pps::PpsError>>;

fn start_gnss(
    config: &Config,
    clock: &SharedClock,
) -> (Option<mpsc::Receiver<GnssEvent>>, Option<PpsRx>) {
    let Some(g) = &config.gnss else {
        return (None, None);
    };
    let lines = spawn_serial_reader(g.serial.clone(), g.baud, clock.clone());
    let pps = match &g.pps {
        super::config::PpsSource::None => None,
        #[cfg(target_os = "linux")]
        super::config::PpsSource::Kernel { device } => {
            Some(super::pps::spawn_kernel_pps(device.clone()))
        }
        #[cfg(not(target_os = "linux"))]
        super::config::PpsSource::Kernel { .. } => None,
        super::config::PpsSource::Dcd => {
            match serialport::new(g.serial.display().to_string(), g.baud).open() {
                Ok(port) => Some(super::pps::spawn_dcd_pps(
                    port,
                    g.serial.clone(),
                    clock.clone(),
                )),
                Err(e) => {
                    tracing::error!(error = %e, "cannot open the serial port for DCD");
                    None
                }
            }
        }
    };
    (Some(lines), pps)
}

async fn recv_opt<T>(rx: &mut Option<mpsc::Receiver<T>>) -> Option<T> {
    match rx {
        Some(r) => match r.recv().await {
            Some(v) => Some(v),
            None => {
                *rx = None;
                std::future::pending().await
            }
        },
        None => std::future::pending().await,
    }
}

async fn join_opt<T>(task: &mut Option<JoinHandle<T>>) -> Option<T> {
    match task {
        Some(h) => h.await.ok(),
        None => std::future::pending().await,
    }
}

/// GPS time of a group frame from its time tags.
fn frame_gps_time(g: &GroupFrame, week: u32) -> Option<GpsTime> {
    [g.time.time1, g.time.time2]
        .into_iter()
        .find_map(|t| match (t.base, t.seconds) {
            (TimeBase::GpsSecondsOfWeek, Some(s)) if s.is_finite() => {
                Some(GpsTime::from_week_sow(week, s))
            }
            _ => None,
        })
}

impl Hub {
    fn finished(&self) -> bool {
        (self.options.stop_after_calibration && self.outcome.calibration.is_some())
            || self
                .options
                .stop_after_refusals
                .is_some_and(|n| self.outcome.refusals.len() >= n)
    }

    fn log(&mut self, event: Event) {
        if let Err(e) = self.session.log(&event) {
            tracing::error!(error = %e, "event log write failed");
        }
    }

    fn on_link(&mut self, link: LinkChange) {
        match link.link {
            "pos.data" => self.status.pos_link = link.up,
            "scanner.data" => self.status.scanner_link = link.up,
            _ => {}
        }
        self.log(Event::Connection {
            host_time_ns: link.host_ns,
            link: link.link.to_owned(),
            what: link.what,
        });
    }

    fn on_pos(&mut self, ev: PosEvent) {
        match ev {
            PosEvent::Raw { bytes, host_ns } => {
                if let Some(c) = self.pos_capture.as_mut() {
                    if let Err(e) = c.write(&bytes) {
                        self.log(Event::DiskError {
                            host_time_ns: host_ns,
                            message: e.to_string(),
                        });
                    }
                }
                self.pos_ring.extend_from_slice(&bytes);
                if self.pos_ring.len() > MAX_POS_RING {
                    let cut = self.pos_ring.len() - MAX_POS_RING / 2;
                    let start = self.pos_ring[cut..]
                        .windows(4)
                        .position(|w| w == b"$GRP")
                        .map_or(self.pos_ring.len(), |p| cut + p);
                    self.pos_ring.drain(..start);
                }
            }
            PosEvent::Frame { frame, .. } => self.on_pos_frame(*frame),
            PosEvent::Stats(stats) => {
                self.status.pos_rejected = stats.rejected.total();
                self.log(Event::Rejections {
                    host_time_ns: self.clock.now_ns(),
                    stream: "pos".into(),
                    frames_rejected: stats.rejected.total(),
                    bytes_discarded: stats.bytes_discarded,
                });
            }
            PosEvent::Acknowledged { message_id, code } => {
                tracing::debug!(message_id, ?code, "POS acknowledged");
            }
            PosEvent::Link(link) => self.on_link(link),
        }
    }

    fn on_pos_frame(&mut self, frame: Frame) {
        let Frame::Group(g) = frame else { return };
        match &g.group {
            Group::PrimaryGnssStatus(s) => {
                if let Some(w) = s.gps_utc_week.filter(|&w| w > 0) {
                    if self.week != Some(w) {
                        self.week = Some(w);
                        let _ = self.week_tx.send(Some(w));
                    }
                }
            }
            Group::PpsTimeRecovery(p) if p.time_sync_status != self.status.pos_time_sync => {
                self.status.pos_time_sync = p.time_sync_status;
                self.log(Event::Sync {
                    host_time_ns: self.clock.now_ns(),
                    source: "pos".into(),
                    state: format!("time sync {:?}", p.time_sync_status),
                });
            }
            Group::NavSolution(n) => {
                let Some(week) = self.week else { return };
                let Some(time) = frame_gps_time(&g, week) else {
                    return;
                };
                let (Some(lat), Some(lon), Some(alt)) =
                    (n.latitude_deg, n.longitude_deg, n.altitude_m)
                else {
                    return;
                };
                let p = Geodetic::from_deg(lat, lon, alt).to_ecef();
                let distance = (p.0 - self.site_origin).norm();
                let rates = [
                    n.angular_rate_longitudinal_deg_s,
                    n.angular_rate_transverse_deg_s,
                    n.angular_rate_down_deg_s,
                ];
                let max_rate = rates
                    .iter()
                    .map(|r| f64::from(r.unwrap_or(0.0)).abs())
                    .fold(0.0, f64::max);
                let speed = f64::from(n.speed_m_s.unwrap_or(f32::MAX));
                let alignment = n.alignment_status.unwrap_or(u8::MAX);
                self.status.pos_alignment = Some(alignment);
                self.status.speed_m_s = Some(speed);
                self.status.distance_to_site_m = Some(distance);
                self.last_nav_time = time;
                let obs = NavObservation {
                    time,
                    speed_m_s: speed,
                    max_rate_rad_s: max_rate.to_radians(),
                    alignment,
                    distance_to_site_m: distance,
                };
                let action = self.orchestrator.on_nav(&obs);
                self.after_transition();
                if let Some(a) = action {
                    self.act(a);
                }
            }
            _ => {}
        }
    }

    fn act(&mut self, action: Action) {
        match action {
            Action::StartScan => {
                let raw_path = self.session.next_scan_path();
                let buffer = SceneBufferConfig {
                    threshold: self.calib_config.extract.threshold,
                    max_kept_points: self.config.calibration.max_kept_points.unwrap_or(2_000_000),
                };
                let _ = self
                    .scanner_cmd
                    .try_send(ScannerCommand::Arm { raw_path, buffer });
                let addr = self.config.scanner.control;
                let program = self.config.scanner.measurement_program;
                let panorama = self.config.scanner.panorama;
                self.scan_task = Some(tokio::spawn(async move {
                    let mut c = ScannerControl::connect(addr, Duration::from_secs(10)).await?;
                    c.start_panorama(program, &panorama).await?;
                    loop {
                        tokio::time::sleep(Duration::from_millis(500)).await;
                        let (_percent, busy) = c.progress().await?;
                        if !busy {
                            return Ok(());
                        }
                    }
                }));
            }
            Action::AbortScan { reason } => {
                let _ = self.scanner_cmd.try_send(ScannerCommand::Disarm);
                if let Some(t) = self.scan_task.take() {
                    t.abort();
                }
                let addr = self.config.scanner.control;
                tokio::spawn(async move {
                    if let Ok(mut c) = ScannerControl::connect(addr, Duration::from_secs(5)).await {
                        let _ = c.abort().await;
                    }
                });
                self.refused(reason);
            }
            Action::Calibrate { .. } => {
                let Some(scene) = self.pending_scene.take() else {
                    return;
                };
                let bytes = self.pos_ring.clone();
                let week = self.week;
                let survey = self.survey.clone();
                let config = self.calib_config;
                self.calib_task = Some(tokio::task::spawn_blocking(move || {
                    let (records, _) =
                        pos_records_from_bytes(&bytes, week).map_err(|e| e.to_string())?;
                    calibrate_stop(&scene, &records, survey, config).map_err(|e| e.to_string())
                }));
            }
        }
    }

    fn refused(&mut self, reason: String) {
        tracing::warn!(%reason, "calibration refused");
        self.status.last_refusal = Some(reason.clone());
        self.log(Event::Refusal {
            gps_time_ns: self.last_nav_time.ns(),
            reason: reason.clone(),
        });
        self.outcome.refusals.push(reason);
    }

    fn on_scanner(&mut self, ev: ScannerEvent) {
        match ev {
            ScannerEvent::Link(link) => self.on_link(link),
            ScannerEvent::Lock(lock) => {
                self.status.scanner_clock = match lock {
                    LockState::Locked => "locked",
                    LockState::Holdover => "holdover",
                    LockState::Unlocked => "unlocked",
                }
                .into();
                self.log(Event::Sync {
                    host_time_ns: self.clock.now_ns(),
                    source: "scanner".into(),
                    state: self.status.scanner_clock.clone(),
                });
            }
            ScannerEvent::FrameStarted => tracing::info!("frame scan started"),
            ScannerEvent::SceneComplete {
                scene,
                raw_path,
                raw_bytes,
            } => {
                tracing::info!(path = %raw_path.display(), raw_bytes, "scene complete");
                if matches!(self.orchestrator.state(), State::Scanning { .. }) {
                    self.pending_scene = Some(*scene);
                    let time = self.last_nav_time;
                    let action = self.orchestrator.on_scan_complete(time);
                    self.after_transition();
                    if let Some(a) = action {
                        self.act(a);
                    }
                }
            }
            ScannerEvent::SceneFailed { reason } => {
                if matches!(self.orchestrator.state(), State::Scanning { .. }) {
                    self.orchestrator
                        .on_scan_failed(self.last_nav_time, &reason);
                    self.after_transition();
                    if let Some(t) = self.scan_task.take() {
                        t.abort();
                    }
                    self.refused(format!("scan abandoned: {reason}"));
                }
            }
            ScannerEvent::Rejected(n) => {
                self.status.rxp_rejected = n;
                self.log(Event::Rejections {
                    host_time_ns: self.clock.now_ns(),
                    stream: "rxp".into(),
                    frames_rejected: n,
                    bytes_discarded: 0,
                });
            }
        }
    }

    fn on_scan_control(&mut self, result: Option<Result<(), ControlError>>) {
        let failure = match result {
            Some(Ok(())) => return,
            Some(Err(e)) => e.to_string(),
            None => "the scan control task ended abnormally".into(),
        };
        if matches!(self.orchestrator.state(), State::Scanning { .. }) {
            let _ = self.scanner_cmd.try_send(ScannerCommand::Disarm);
            self.orchestrator
                .on_scan_failed(self.last_nav_time, &failure);
            self.after_transition();
            self.refused(format!("scan abandoned: {failure}"));
        }
    }

    fn on_calibrated(&mut self, result: Option<Result<Calibration, String>>) {
        let time = self.last_nav_time;
        let result = match result {
            Some(r) => r,
            None => Err("the calibration task ended abnormally".into()),
        };
        match result {
            Ok(cal) => {
                let created = rfc3339(self.clock.now_ns());
                let file = cal.to_file(&created, &self.site_name);
                let path = self.config.output.calibration_file.clone();
                match file.write_atomic(&path) {
                    Ok(_) => {
                        self.log(Event::Calibration {
                            gps_time_ns: time.ns(),
                            path: path.display().to_string(),
                            residual_rms_m: cal.residual_rms_m,
                        });
                        self.orchestrator.on_calibration(time, Ok(()));
                        self.outcome.calibration = Some((cal, path));
                    }
                    Err(e) => {
                        let reason = format!("the calibration could not be written: {e}");
                        self.orchestrator.on_calibration(time, Err(reason.clone()));
                        self.refused(reason);
                    }
                }
            }
            Err(reason) => {
                self.orchestrator.on_calibration(time, Err(reason.clone()));
                self.refused(reason);
            }
        }
        self.after_transition();
    }

    fn on_gnss(&mut self, ev: GnssEvent) {
        match ev {
            GnssEvent::Raw { bytes, host_ns } => {
                if let Some(c) = self.nmea_capture.as_mut() {
                    if let Err(e) = c.write(&bytes) {
                        self.log(Event::DiskError {
                            host_time_ns: host_ns,
                            message: e.to_string(),
                        });
                    }
                }
            }
            GnssEvent::Line { line, host_ns } => {
                if let (Some(model), Ok(Some(s))) = (
                    self.gnss_model.as_mut(),
                    onesite_nmea::parse_time_sentence(line.as_str()),
                ) {
                    model.on_sentence(&s, host_ns);
                }
            }
            GnssEvent::Rejected(n) => self.status.nmea_rejected = n,
            GnssEvent::Link(link) => self.on_link(link),
        }
    }

    fn on_pps(&mut self, edge: Result<PpsEdge, super::pps::PpsError>) {
        match edge {
            Ok(e) => {
                if let Some(model) = self.gnss_model.as_mut() {
                    model.on_pps_edge(e.host_ns);
                }
            }
            Err(e) => self.log(Event::Sync {
                host_time_ns: self.clock.now_ns(),
                source: "pps".into(),
                state: e.to_string(),
            }),
        }
    }

    fn after_transition(&mut self) {
        for t in self.orchestrator.drain_transitions() {
            tracing::info!(from = t.from, to = %t.to, "state");
            self.status.state = t.to.clone();
            self.log(Event::State {
                gps_time_ns: t.time.ns(),
                from: t.from.to_owned(),
                to: t.to.clone(),
            });
            self.close_phase();
            let name = self.orchestrator.state().name();
            self.report_phase(name);
        }
    }

    fn report_phase(&mut self, name: &str) {
        self.phase_started_ns = self.clock.now_ns();
        self.outcome.phases.push((name.to_owned(), 0.0));
        if let Some(p) = &self.options.phase {
            let _ = p.send(name.to_owned());
        }
    }

    fn close_phase(&mut self) {
        let now = self.clock.now_ns();
        if let Some(last) = self.outcome.phases.last_mut() {
            last.1 = (now - self.phase_started_ns) as f64 * 1e-9;
        }
    }

    fn write_status(&mut self) {
        let now = self.clock.now_ns();
        self.status.host_time_ns = now;
        if let Some(model) = self.gnss_model.as_mut() {
            let s = model.status(now);
            self.status.gnss_time = format!("{s:?}").chars().take(60).collect();
            self.status.host_offset_ns = model.offset_stats().map(|o| -o.offset_ns);
        }
        if let Err(e) = self.session.write_status(&self.status) {
            tracing::error!(error = %e, "status write failed");
        }
    }
}

/// RFC 3339 UTC of a host time in ns since the Unix epoch.
pub fn rfc3339(unix_ns: i64) -> String {
    time::OffsetDateTime::from_unix_timestamp_nanos(i128::from(unix_ns))
        .ok()
        .and_then(|t| {
            t.format(&time::format_description::well_known::Rfc3339)
                .ok()
        })
        .unwrap_or_else(|| "1970-01-01T00:00:00Z".into())
}
