//! The daemon's hub: thin I/O around the acquisition core. It starts one task per source,
//! turns what they report into the core's events (with the host time), and carries out the
//! core's commands: arm a recording, program a scan, abort it, calibrate, write the file, log.
//! Every file goes through the one writer thread ([`Writer`]); `status.json` is replaced once a
//! second. `onesite run` and `onesite demo` both end up here.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use nalgebra::Vector3;
use onesite_acquisition::{
    Acquisition, AcquisitionConfig, CalibrationSummary, Command, Event, ExternalError, FineScan,
    Link, MissedStop, NavSample, Notice, ScanId, ScanPattern, ScannerClock, SceneReport,
    SessionPlan, SessionStop, StopId, StopOutcome, StopRecord, StopThresholds,
};
use onesite_core::geodesy::Geodetic;
use onesite_core::GpsTime;
use onesite_poslv::{Frame, Group, GroupFrame, TimeBase};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;

use super::clock::SharedClock;
use super::config::Config;
use super::config::TimeSource;
use super::disk::{self, DiskGauge};
use super::drivers::gnss::{spawn_serial_reader, GnssEvent};
use super::drivers::gpsd::{self, GpsdEvent};
use super::drivers::meter::{ByteBalance, LinkMeter};
use super::drivers::pos::{self, PosEvent};
use super::drivers::scanner::{self, DataTask, ReplayInfo, ScannerCommand, ScannerEvent};
use super::drivers::scanner_control::{self, ControlEvent, ScanOrder, ScannerControl};
use super::drivers::LinkChange;
use super::pps::PpsEdge;
use super::retention;
use super::session::{Event as LogEvent, EventLine, Session, SessionError};
use super::status::Status;
use super::writer::{FileHandle, WriteFailure, Writer};
use crate::calib::fine::{find_targets, FineWindow};
use crate::calib::provenance::InputFile;
use crate::calib::scene::FinishedRecording;
use crate::calib::session_replay::{
    calibrate_recorded_stop, pos_input, scene_role, site_inputs as session_site_inputs,
    EarlierStop, StopReplay, StopScans,
};
use crate::calib::site::SiteError;
use crate::calib::{
    self, Calibration, CalibrationConfig, Scene, SceneBufferConfig, SiteFile, SurveyedTarget,
};
use crate::extract::Threshold;
use crate::scan::ScanConfig;
use crate::timetag::LockState;

/// How long a run lasts and what it reports.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Name of the session folder (e.g. the start time).
    pub session_name: String,
    /// When the session is over; the run ends there (`SessionPlan::default()`: never, the
    /// vehicle daemon's way).
    pub session: SessionPlan,
    /// Receives the state name at every transition (progress display).
    pub phase: Option<watch::Sender<String>>,
    /// Measures the free space of the sessions' disk (the operating system's figure by
    /// default; tests hand in their own).
    pub disk: DiskGauge,
    /// The configuration file the daemon was started with: copied into the session folder.
    pub config_file: Option<PathBuf>,
    /// Receives every stop's record as it ends (a soak samples the process there).
    pub stop_ended: Option<mpsc::UnboundedSender<StopRecord>>,
    /// The run is on tokio's paused clock (`--speed max`): file jobs run on the blocking pool
    /// so that the clock holds while the disk works ([`Writer::start_on_blocking_pool`]).
    pub paused_clock: bool,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct RunOutcome {
    /// The session folder.
    pub session: PathBuf,
    /// The calibration written, if any, with its file.
    pub calibration: Option<(Calibration, PathBuf)>,
    /// Every stop, in order, with how it ended.
    pub stops: Vec<StopRecord>,
    /// Whether the session's plan was fulfilled (else the run was cancelled).
    pub session_over: bool,
    /// Time spent in each state, in order of entry.
    pub phases: Vec<PhaseTime>,
    /// The last status.
    pub status: Status,
    /// Each data link's byte balance over the run (`pos.data`, `scanner.data`), counted
    /// after its driver ended.
    pub link_bytes: Vec<(&'static str, ByteBalance)>,
}

/// Time spent in one phase (consecutive states of one name).
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseTime {
    /// The state's name (`settling`, `scanning`, ...).
    pub name: String,
    /// On the daemon's host clock, s (simulated time under `--speed max`).
    pub host_s: f64,
    /// On the wall clock, s.
    pub wall_s: f64,
}

impl RunOutcome {
    /// Stops that did not end in a calibration, as sentences.
    pub fn failures(&self) -> Vec<String> {
        self.stops
            .iter()
            .filter(|s| !matches!(s.outcome, StopOutcome::Done | StopOutcome::Kept { .. }))
            .map(|s| format!("{}: {}", s.stop, s.outcome))
            .collect()
    }
}

/// One stop of a calibration: its first scan and its fine windows.
struct StopPart {
    stop: StopId,
    scan: ScanId,
    window: (GpsTime, GpsTime),
    windows: Vec<(ScanId, FineWindow)>,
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
    /// The file writer thread could not start.
    #[error("cannot start the file writer: {0}")]
    Writer(std::io::Error),
    /// The site file and the configuration combine into calibration settings out of range
    /// (the stop records would carry them, and `calibrate --session` refuse them).
    #[error(
        "the calibration settings of the site file {site} with the configuration's \
         [calibration] are out of range: {source}"
    )]
    Settings {
        /// The site file.
        site: PathBuf,
        /// The setting.
        source: crate::calib::pipeline::InvalidSetting,
    },
}

/// The records of the POS data-port bytes kept in memory for calibration (the newest
/// `MAX_POS_RING` bytes), cut at a `$GRP` so the framer starts clean.
const MAX_POS_RING: usize = 64 << 20;

/// The POS bytes left in the ring when a stop ends and the session keeps no stop for a later
/// adjustment: the next stop's scans come after the vehicle has driven off and come back, so
/// the older bytes are never read again (the soak of issue 16 found the ring growing by every
/// stop's POS bytes, and each calibration copying all of it).
const POS_RING_AFTER_STOP: usize = 1 << 20;

/// Drops the oldest bytes of `ring` so that at most `keep` remain, cut at a `$GRP` so that a
/// framer reading it starts clean (everything goes when the tail holds no `$GRP`).
fn trim_pos_ring(ring: &mut Vec<u8>, keep: usize) {
    if ring.len() <= keep {
        return;
    }
    let cut = ring.len() - keep;
    let start = ring[cut..]
        .windows(4)
        .position(|w| w == b"$GRP")
        .map_or(ring.len(), |p| cut + p);
    ring.drain(..start);
}

/// Jobs queued to the file writer before senders wait.
const WRITER_QUEUE: usize = 1024;

/// Results of the hub's own background jobs.
enum Completion {
    TargetsFound {
        stop: StopId,
        result: Result<onesite_acquisition::CoarseResult, String>,
    },
    Calibrated {
        stop: StopId,
        result: Result<Calibration, String>,
    },
    Written {
        stop: StopId,
        result: Result<(Calibration, PathBuf), String>,
    },
}

struct Hub {
    config: Config,
    clock: SharedClock,
    options: RunOptions,
    session: Session,
    writer: Writer,
    events: Option<FileHandle>,
    pos_capture: Option<FileHandle>,
    nmea_capture: Option<FileHandle>,
    pos_ring: Vec<u8>,
    /// POS data-port bytes received so far (`pos.bin`'s length while its capture is healthy).
    pos_bytes: u64,
    /// The site file's name in the session folder, once copied there.
    site_copy: Option<String>,
    /// How each finished recording replays: (file name, replay).
    replays: HashMap<ScanId, (String, ReplayInfo)>,
    /// Each finished recording's size, hash and scanner identity.
    recorded: HashMap<ScanId, FinishedRecording>,
    /// The session folder, the site file's copy there and its survey CSV (relative to it).
    site_inputs: (PathBuf, String, Option<PathBuf>),
    /// The site file's `[tolerances]` (the defaults when it has none).
    tolerances: crate::calib::provenance::Tolerances,
    core: Acquisition,
    status: Status,
    site_name: String,
    site_origin: Vector3<f64>,
    survey: Vec<SurveyedTarget>,
    calib_config: CalibrationConfig,
    week: Option<u32>,
    week_tx: watch::Sender<Option<u32>>,
    scanner_cmd: mpsc::Sender<ScannerCommand>,
    control_tx: mpsc::Sender<ControlEvent>,
    done_tx: mpsc::Sender<Completion>,
    scan_task: Option<(ScanId, JoinHandle<()>)>,
    /// Scenes of the stop in progress and of the session's kept stops, shared with the blocking
    /// jobs that search and calibrate them (not copied for the target search, not moved out
    /// by the calibration: the map keeps them until the stop ends).
    scenes: HashMap<ScanId, Arc<Scene>>,
    calibrations: HashMap<StopId, Calibration>,
    outcome: RunOutcome,
    phase_started_ns: i64,
    /// The scanner control link's byte count (one connection per scan and per abort).
    scanner_control_meter: LinkMeter,
    /// Wall-clock start of the phase (for [`PhaseTime::wall_s`] only; never a deadline).
    phase_started_wall: std::time::Instant,
    gnss_model: Option<onesite_nmea::TimeModel>,
    /// Log lines of the synchronous handlers, written by `execute`.
    /// Events queued by the synchronous handlers, with their host time.
    pending_logs: Vec<(i64, LogEvent)>,
    /// Whether the last free-space reading failed (logged once per failure spell).
    disk_unreadable: bool,
}

/// The acquisition core's configuration from the daemon's.
pub fn acquisition_config(
    config: &Config,
    calib: &CalibrationConfig,
    session: SessionPlan,
) -> AcquisitionConfig {
    AcquisitionConfig {
        stop: StopThresholds {
            speed_max_m_s: config.stop.speed_max_m_s,
            rate_max_rad_s: config.stop.rate_max_deg_s.to_radians(),
            settle_s: config.stop.settle_s,
            resume_speed_m_s: config.stop.resume_speed_m_s,
            geofence_m: config.site.geofence_radius_m,
        },
        procedure: config.scanner.procedure(),
        limits: config.scanner.limits(),
        deadlines: config.deadlines,
        max_unlocked_fraction: calib.max_unlocked_fraction,
        session,
        min_free_bytes: disk::needed_bytes(
            config.scanner.stop_shots(),
            config.sessions.min_free_bytes(),
        ),
        session_stops: config.site.stops.max(1),
        heading_spread_deg: config.site.heading_spread_deg,
    }
}

/// Runs the daemon until `cancel` (or the end of the options' session).
pub async fn run(
    config: Config,
    clock: SharedClock,
    options: RunOptions,
    cancel: CancellationToken,
) -> Result<RunOutcome, DaemonError> {
    let site = SiteFile::read(&config.site.file)?;
    let survey = site.surveyed_targets(&config.site.file)?;
    let mut config = config;
    if let Some(p) = site.procedure {
        config.scanner.procedure = match p {
            crate::calib::site::SiteProcedure::CoarseFine => {
                super::config::ProcedureName::CoarseFine
            }
            crate::calib::site::SiteProcedure::Panorama => super::config::ProcedureName::Panorama,
        };
    }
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
    let datum = config.calibration.datum;
    calib_config.datum = crate::calib::joint::DatumSettings {
        estimate_horizontal: datum.estimate_horizontal,
        min_heading_spread_deg: config.site.heading_spread_deg,
        max_condition: datum.max_condition,
        max_sigma_m: datum.max_sigma_m,
        vertical_prior_sigma_m: datum.vertical_prior_sigma_m,
    };
    if let Some(db) = config.calibration.threshold_db {
        calib_config.extract.threshold = match calib_config.extract.threshold {
            Threshold::Amplitude { .. } => Threshold::Amplitude { min_db: db },
            Threshold::Reflectance { .. } => Threshold::Reflectance { min_db: db },
        };
    }
    calib_config
        .check()
        .map_err(|source| DaemonError::Settings {
            site: config.site.file.clone(),
            source,
        })?;
    let session = Session::create(&config.output.folder, &options.session_name)?;
    let (writer, mut write_failures) = if options.paused_clock {
        Writer::start_on_blocking_pool(WRITER_QUEUE)
    } else {
        Writer::start(WRITER_QUEUE).map_err(DaemonError::Writer)?
    };
    let events = open_capture(&writer, &session, "events.jsonl").await;
    let site_copy = copy_inputs(
        &writer,
        session.folder(),
        &config.site.file,
        site.survey_csv.clone(),
        options.config_file.clone(),
    )
    .await;
    let pos_capture = open_capture(&writer, &session, "pos.bin").await;
    // The GNSS input's raw bytes: NMEA from the serial port, or gpsd's JSON lines.
    let nmea_capture = match config.gnss.as_ref().map(|g| g.source) {
        Some(TimeSource::Serial) => open_capture(&writer, &session, "nmea.log").await,
        Some(TimeSource::Gpsd) => open_capture(&writer, &session, "gpsd.log").await,
        None => None,
    };

    let (pos_tx, mut pos_rx) = mpsc::channel::<PosEvent>(4096);
    let (scan_tx, mut scan_rx) = mpsc::channel::<ScannerEvent>(256);
    let (cmd_tx, cmd_rx) = mpsc::channel::<ScannerCommand>(8);
    let (control_tx, mut control_rx) = mpsc::channel::<ControlEvent>(64);
    let (done_tx, mut done_rx) = mpsc::channel::<Completion>(8);
    let (week_tx, week_rx) = watch::channel(None);
    let tasks = CancellationToken::new();
    let pos_meter = LinkMeter::default();
    let scanner_meter = LinkMeter::default();
    let gpsd_meter = LinkMeter::default();
    let pos_control_meter = LinkMeter::default();
    let gpsd_link = config
        .gnss
        .as_ref()
        .is_some_and(|g| g.source == TimeSource::Gpsd);
    let mut handles = vec![
        tokio::spawn(pos::run_data(
            config.pos.clone(),
            config.links,
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
            pos_meter.clone(),
        )),
        tokio::spawn(pos::run_control(
            config.pos.clone(),
            config.links,
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
            pos_control_meter.clone(),
        )),
        tokio::spawn(scanner::run_data(
            DataTask {
                source: config.scanner.data.clone(),
                scan: ScanConfig::default(),
                links: config.links,
                week: week_rx,
                clock: clock.clone(),
                writer: writer.clone(),
                meter: scanner_meter.clone(),
            },
            cmd_rx,
            scan_tx,
            tasks.clone(),
        )),
    ];
    if let Some(listen) = config.pos.display_listen {
        handles.push(tokio::spawn(pos::run_display(
            listen,
            config.pos.control.ip(),
            clock.clone(),
            pos_tx.clone(),
            tasks.clone(),
        )));
    }
    drop(pos_tx);
    let (mut gnss_rx, mut pps_rx) = start_gnss(&config, &clock);
    let mut gpsd_rx = match &config.gnss {
        Some(g) if g.source == TimeSource::Gpsd => {
            let (tx, rx) = mpsc::channel::<GpsdEvent>(256);
            handles.push(tokio::spawn(gpsd::run(
                g.gpsd_address,
                g.gpsd_device.clone(),
                config.links,
                clock.clone(),
                tx,
                tasks.clone(),
                gpsd_meter.clone(),
            )));
            Some(rx)
        }
        _ => None,
    };

    let core = Acquisition::new(acquisition_config(&config, &calib_config, options.session));
    let status = Status {
        state: core.state().to_string(),
        scanner_clock: "no-data".into(),
        gnss_time: if config.gnss.is_some() {
            "starting".into()
        } else {
            "absent".into()
        },
        ..Status::default()
    };
    let site_inputs = (
        session.folder().to_owned(),
        site_copy.clone().unwrap_or_default(),
        site.survey_csv.clone(),
    );

    let mut hub = Hub {
        phase_started_ns: clock.now_ns(),
        scanner_control_meter: LinkMeter::default(),
        phase_started_wall: std::time::Instant::now(),
        gnss_model: config
            .gnss
            .as_ref()
            .map(|_| onesite_nmea::TimeModel::new(Default::default())),
        outcome: RunOutcome {
            session: session.folder().to_owned(),
            ..RunOutcome::default()
        },
        core,
        config,
        clock,
        options,
        session,
        writer,
        events,
        pos_capture,
        nmea_capture,
        pos_ring: Vec::new(),
        pos_bytes: 0,
        site_inputs,
        tolerances: site.tolerances.unwrap_or_default(),
        site_copy,
        replays: HashMap::new(),
        recorded: HashMap::new(),
        status,
        site_name: site.name.clone(),
        site_origin,
        survey,
        calib_config,
        week: None,
        week_tx,
        scanner_cmd: cmd_tx,
        control_tx,
        done_tx,
        scan_task: None,
        scenes: HashMap::new(),
        calibrations: HashMap::new(),
        pending_logs: Vec::new(),
        disk_unreadable: false,
    };
    let first = hub.core.state().name();
    hub.report_phase(first, first);
    hub.prune_sessions().await;
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        let wake = hub.core.poll_timeout().map(|t| {
            Duration::from_nanos(u64::try_from(t.saturating_sub(hub.clock.now_ns())).unwrap_or(0))
        });
        tokio::select! {
            () = cancel.cancelled() => break,
            Some(ev) = pos_rx.recv() => hub.on_pos(ev).await,
            Some(ev) = scan_rx.recv() => hub.on_scanner(ev),
            Some(ev) = control_rx.recv() => hub.on_control(ev),
            Some(done) = done_rx.recv() => hub.on_completion(done).await,
            Some(ev) = recv_opt(&mut gnss_rx) => hub.on_gnss(ev).await,
            Some(edge) = recv_opt(&mut pps_rx) => hub.on_pps(edge).await,
            Some(ev) = recv_opt(&mut gpsd_rx) => hub.on_gpsd(ev).await,
            Some(f) = write_failures.recv() => hub.on_write_failure(f).await,
            () = sleep_opt(wake) => hub.feed(Event::Timer),
            _ = tick.tick() => {
                hub.measure_disk();
                hub.write_status().await;
            }
        }
        hub.execute().await;
        if hub.outcome.session_over {
            break;
        }
    }
    tasks.cancel();
    if let Some((_, t)) = hub.scan_task.take() {
        t.abort();
    }
    for h in handles {
        let _ = h.await;
    }
    hub.write_status().await;
    hub.close_phase();
    for f in [
        hub.pos_capture.take(),
        hub.nmea_capture.take(),
        hub.events.take(),
    ]
    .into_iter()
    .flatten()
    {
        let _ = f.close().await;
    }
    // Everything queued before this has reached the disk's cache.
    let _ = hub.writer.run(|| ()).await;
    hub.outcome.status = hub.status.clone();
    hub.outcome.link_bytes = vec![
        ("pos.data", pos_meter.total()),
        ("scanner.data", scanner_meter.total()),
        ("pos.control", pos_control_meter.total()),
        ("scanner.control", hub.scanner_control_meter.total()),
    ];
    if gpsd_link {
        hub.outcome
            .link_bytes
            .push(("gnss.gpsd", gpsd_meter.total()));
    }
    Ok(hub.outcome)
}

/// Copies the site file (and its survey CSV when it names one by a relative path) and the
/// daemon's configuration file into the session folder, on the writer thread, so that
/// `onesite calibrate --session` finds everything there; the site file's name in the folder.
async fn copy_inputs(
    writer: &Writer,
    folder: &std::path::Path,
    site: &std::path::Path,
    survey_csv: Option<PathBuf>,
    config: Option<PathBuf>,
) -> Option<String> {
    let name = site.file_name()?.to_string_lossy().into_owned();
    let (folder, site) = (folder.to_owned(), site.to_owned());
    let copied = writer
        .run(move || -> std::io::Result<String> {
            std::fs::copy(&site, folder.join(&name))?;
            let relative = survey_csv.filter(|p| {
                p.is_relative()
                    && p.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
            });
            if let Some(csv) = relative {
                let from = site
                    .parent()
                    .unwrap_or(std::path::Path::new("."))
                    .join(&csv);
                let to = folder.join(&csv);
                if let Some(parent) = to.parent() {
                    std::fs::create_dir_all(parent)?;
                }
                std::fs::copy(from, to)?;
            }
            if let Some(config) = config {
                std::fs::copy(config, folder.join("onesite.toml"))?;
            }
            Ok(name)
        })
        .await;
    match copied {
        Ok(Ok(name)) => Some(name),
        Ok(Err(e)) => {
            tracing::error!(error = %e, "cannot copy the site and configuration files into the session");
            None
        }
        Err(e) => {
            tracing::error!(error = %e, "cannot copy the site file into the session");
            None
        }
    }
}

async fn open_capture(writer: &Writer, session: &Session, name: &str) -> Option<FileHandle> {
    match writer.capture(&session.folder().join(name)).await {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::error!(error = %e, "capture disabled");
            None
        }
    }
}

async fn sleep_opt(d: Option<Duration>) {
    match d {
        Some(d) => tokio::time::sleep(d).await,
        None => std::future::pending().await,
    }
}

/// The core's link of a driver's link name.
fn core_link(name: &str) -> Option<Link> {
    Some(match name {
        "pos.data" => Link::PosData,
        "pos.control" => Link::PosControl,
        "scanner.data" => Link::ScannerData,
        "scanner.control" => Link::ScannerControl,
        "gnss" => Link::Gnss,
        _ => return None,
    })
}

impl Hub {
    fn feed(&mut self, event: Event) {
        let now = self.clock.now_ns();
        self.core.handle(event, now);
    }

    /// Appends `event` to `events.jsonl` at host time now, with the GPS time of the latest
    /// navigation solution.
    async fn log(&mut self, event: LogEvent) {
        let host_ns = self.clock.now_ns();
        let gps = self.core.last_nav().map(|n| n.time);
        self.log_at(host_ns, gps, event).await;
    }

    /// Appends `event` to `events.jsonl` with its host and GPS times.
    async fn log_at(&mut self, host_ns: i64, gps: Option<GpsTime>, event: LogEvent) {
        let Some(events) = &self.events else { return };
        let line = EventLine::new(host_ns, gps, &event).to_json_line();
        if events.append(line.into()).await.is_err() {
            self.events = None;
        }
    }

    async fn on_write_failure(&mut self, f: WriteFailure) {
        tracing::error!(path = %f.path.display(), "{}", f.message);
        self.log(LogEvent::DiskError { message: f.message }).await;
    }

    async fn on_link(&mut self, link: LinkChange) {
        match link.link {
            "pos.data" => self.status.pos_link = link.up,
            "scanner.data" => self.status.scanner_link = link.up,
            _ => {}
        }
        if let Some(l) = core_link(link.link) {
            self.feed(Event::Link {
                link: l,
                up: link.up,
            });
        }
        let gps = self.core.last_nav().map(|n| n.time);
        self.log_at(
            link.host_ns,
            gps,
            LogEvent::Connection {
                link: link.link.to_owned(),
                what: link.what,
            },
        )
        .await;
    }

    async fn on_pos(&mut self, ev: PosEvent) {
        match ev {
            PosEvent::Raw { bytes, .. } => {
                self.pos_bytes += bytes.len() as u64;
                self.pos_ring.extend_from_slice(&bytes);
                if let Some(c) = &self.pos_capture {
                    if c.append(bytes).await.is_err() {
                        self.pos_capture = None;
                    }
                }
                if self.pos_ring.len() > MAX_POS_RING {
                    trim_pos_ring(&mut self.pos_ring, MAX_POS_RING / 2);
                }
            }
            PosEvent::Frame { frame, .. } => self.on_pos_frame(*frame).await,
            PosEvent::Display { frame, .. } => {
                if let Frame::Group(g) = *frame {
                    self.show_pos_status(&g.group);
                }
            }
            PosEvent::Stats(stats) => {
                self.status.pos_rejected = stats.rejected.total();
                self.log(LogEvent::Rejections {
                    stream: "pos".into(),
                    frames_rejected: stats.rejected.total(),
                    bytes_discarded: stats.bytes_discarded,
                })
                .await;
            }
            PosEvent::Acknowledged { message_id, code } => {
                tracing::debug!(message_id, code = code.0, "POS acknowledged");
            }
            PosEvent::Link(link) => self.on_link(link).await,
        }
    }

    /// The status fields a POS group shows (data or display port alike).
    fn show_pos_status(&mut self, group: &Group) {
        match group {
            Group::PrimaryGnssStatus(s) => {
                self.status.satellites = s.sv_tracked;
                self.status.gnss_solution = Some(s.nav_solution_status);
            }
            Group::NavPerformance(p) => {
                let f = |v: Option<f32>| v.map_or(f64::NAN, f64::from);
                self.status.pos_position_rms_m = Some([
                    f(p.north_position_rms_m),
                    f(p.east_position_rms_m),
                    f(p.down_position_rms_m),
                ]);
                self.status.pos_attitude_rms_deg =
                    Some([f(p.roll_rms_deg), f(p.pitch_rms_deg), f(p.heading_rms_deg)]);
            }
            _ => {}
        }
    }

    async fn on_pos_frame(&mut self, frame: Frame) {
        let Frame::Group(g) = frame else { return };
        self.show_pos_status(&g.group);
        match &g.group {
            Group::PrimaryGnssStatus(s) => {
                // A week the GPS time cannot hold is refused here, before any label uses it.
                let valid = |w: &u32| (1..=onesite_core::time::MAX_WEEK).contains(w);
                if let Some(w) = s.gps_utc_week.filter(valid) {
                    if self.week != Some(w) {
                        self.week = Some(w);
                        let _ = self.week_tx.send(Some(w));
                    }
                }
            }
            Group::PpsTimeRecovery(p) if p.time_sync_status != self.status.pos_time_sync => {
                self.status.pos_time_sync = p.time_sync_status;
                let state = match p.time_sync_status {
                    Some(code) => format!("time sync status {code}"),
                    None => "time sync status not reported".into(),
                };
                self.log(LogEvent::Sync {
                    source: "pos".into(),
                    state,
                })
                .await;
            }
            Group::NavSolution(n) => {
                let Some(week) = self.week else { return };
                let previous = self.core.last_nav().map(|n| n.time);
                let Some(time) = frame_gps_time(&g, week, previous) else {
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
                self.feed(Event::Nav(NavSample {
                    time,
                    speed_m_s: speed,
                    max_rate_rad_s: max_rate.to_radians(),
                    alignment,
                    distance_to_site_m: distance,
                    heading_rad: n.heading_deg.map_or(f64::NAN, |h| h.to_radians()),
                }));
            }
            _ => {}
        }
    }

    fn on_scanner(&mut self, ev: ScannerEvent) {
        match ev {
            ScannerEvent::Link(link) => {
                self.status.scanner_link = link.up;
                self.feed(Event::Link {
                    link: Link::ScannerData,
                    up: link.up,
                });
                tracing::info!(up = link.up, what = %link.what, "scanner.data");
                self.pending_logs.push((
                    link.host_ns,
                    LogEvent::Connection {
                        link: link.link.to_owned(),
                        what: link.what,
                    },
                ));
            }
            ScannerEvent::Lock(lock) => {
                let (name, clock) = match lock {
                    LockState::Locked => ("locked", ScannerClock::Locked),
                    LockState::Holdover => ("holdover", ScannerClock::Holdover),
                    LockState::Unlocked => ("unlocked", ScannerClock::Unlocked),
                };
                self.status.scanner_clock = name.into();
                self.feed(Event::ScannerClock(clock));
                self.pending_logs.push((
                    self.clock.now_ns(),
                    LogEvent::Sync {
                        source: "scanner".into(),
                        state: name.into(),
                    },
                ));
            }
            ScannerEvent::Armed { scan } => self.feed(Event::RecordingArmed { scan }),
            ScannerEvent::FrameStarted { scan } => {
                tracing::info!(%scan, "frame scan started");
                self.feed(Event::FrameStarted { scan });
            }
            ScannerEvent::SceneComplete {
                scan,
                scene,
                recorded,
                replay,
            } => {
                tracing::info!(
                    %scan,
                    path = %recorded.path.display(),
                    raw_bytes = recorded.bytes,
                    "scene complete"
                );
                let name = recorded
                    .path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                self.replays.insert(scan, (name, replay));
                self.recorded.insert(scan, recorded);
                let s = &scene.stats;
                let report = SceneReport {
                    echoes_timed: s.echoes_timed(),
                    echoes_unlocked: s.echoes_not_pps_locked,
                    echoes_untimed: s.echoes_untimed,
                };
                // The stop's scenes are kept until it ends: the core calibrates from
                // nothing older.
                self.scenes.insert(scan, Arc::from(scene));
                self.feed(Event::SceneComplete { scan, report });
            }
            ScannerEvent::SceneFailed { scan, reason } => self.feed(Event::RecordingFailed {
                scan,
                error: ExternalError(reason),
            }),
            ScannerEvent::Rejected(n) => {
                self.status.rxp_rejected = n;
                self.pending_logs.push((
                    self.clock.now_ns(),
                    LogEvent::Rejections {
                        stream: "rxp".into(),
                        frames_rejected: n,
                        bytes_discarded: 0,
                    },
                ));
            }
        }
    }

    fn on_control(&mut self, ev: ControlEvent) {
        match ev {
            ControlEvent::Started { scan, ident } => {
                tracing::info!(%scan, %ident, "scan started");
                self.feed(Event::ScanStarted { scan });
            }
            ControlEvent::Progress { scan, percent } => {
                self.status.scan_progress_percent = percent.is_finite().then_some(percent);
                self.feed(Event::ScanProgress { scan, percent });
            }
            ControlEvent::Measured { scan } => self.feed(Event::ScanMeasured { scan }),
            ControlEvent::Failed { scan, error } => self.feed(Event::ScanControlFailed {
                scan,
                error: ExternalError::new(error),
            }),
        }
    }

    async fn on_completion(&mut self, done: Completion) {
        match done {
            Completion::TargetsFound { stop, result } => self.feed(Event::TargetsFound {
                stop,
                result: result.map_err(ExternalError),
            }),
            Completion::Calibrated { stop, result } => match result {
                Ok(cal) => {
                    let summary = CalibrationSummary {
                        targets_used: cal.targets.iter().filter(|t| t.used).count(),
                        residual_rms_m: cal.residual_rms_m,
                    };
                    // Only the latest: one that came after its stop's deadline (the core
                    // ignores it, no write takes it out) is not kept for ever.
                    self.calibrations.clear();
                    self.calibrations.insert(stop, cal);
                    self.feed(Event::Calibrated {
                        stop,
                        result: Ok(summary),
                    });
                }
                Err(e) => self.feed(Event::Calibrated {
                    stop,
                    result: Err(ExternalError(e)),
                }),
            },
            Completion::Written { stop, result } => match result {
                Ok((cal, path)) => {
                    self.log(LogEvent::Calibration {
                        path: path.display().to_string(),
                        residual_rms_m: cal.residual_rms_m,
                    })
                    .await;
                    self.outcome.calibration = Some((cal, path));
                    self.feed(Event::CalibrationWritten {
                        stop,
                        result: Ok(()),
                    });
                }
                Err(e) => self.feed(Event::CalibrationWritten {
                    stop,
                    result: Err(ExternalError(e)),
                }),
            },
        }
    }

    /// Carries out the core's commands (and logs what the synchronous handlers queued).
    async fn execute(&mut self) {
        let gps = self.core.last_nav().map(|n| n.time);
        for (host_ns, event) in std::mem::take(&mut self.pending_logs) {
            self.log_at(host_ns, gps, event).await;
        }
        while let Some(command) = self.core.poll_command() {
            match command {
                Command::ArmRecording { scan } => self.arm(scan),
                Command::StartScan { scan, pattern } => self.start_scan(scan, pattern),
                Command::FindTargets { stop, scan, .. } => self.find_targets(stop, scan),
                Command::AbortScan { scan } => self.abort_scan(scan),
                Command::DisarmRecording { scan } => {
                    let _ = self.scanner_cmd.try_send(ScannerCommand::Disarm { scan });
                }
                Command::Calibrate {
                    stop,
                    scan,
                    window,
                    fine,
                    earlier,
                    missed,
                } => self.calibrate(stop, scan, window, fine, earlier, &missed),
                Command::WriteCalibration { stop } => self.write_calibration(stop),
                Command::Log(notice) => self.notice(notice).await,
                Command::SessionOver {
                    calibrations,
                    stops,
                } => {
                    tracing::info!(calibrations, stops, "session over");
                    if self.options.session != SessionPlan::default() {
                        self.outcome.session_over = true;
                    }
                }
            }
        }
    }

    fn arm(&mut self, scan: ScanId) {
        let buffer = SceneBufferConfig {
            threshold: self.calib_config.extract.threshold,
            max_kept_points: self.config.calibration.max_kept_points.unwrap_or(2_000_000),
        };
        let command = ScannerCommand::Arm {
            scan,
            raw_path: self.session.scan_path(scan),
            buffer,
        };
        if let Err(e) = self.scanner_cmd.try_send(command) {
            let why = match e {
                mpsc::error::TrySendError::Full(_) => "its command queue is full",
                mpsc::error::TrySendError::Closed(_) => "it is not running",
            };
            self.feed(Event::RecordingFailed {
                scan,
                error: ExternalError(format!("the scanner data task cannot be armed: {why}")),
            });
        }
    }

    fn start_scan(&mut self, scan: ScanId, pattern: ScanPattern) {
        let order = ScanOrder {
            scan,
            addr: self.config.scanner.control,
            program: self.config.scanner.measurement_program,
            panorama: pattern,
            timeout: Duration::from_secs(10),
            poll: Duration::from_millis(500),
            meter: self.scanner_control_meter.clone(),
        };
        if let Some((_, old)) = self.scan_task.take() {
            old.abort();
        }
        let tx = self.control_tx.clone();
        self.scan_task = Some((scan, tokio::spawn(scanner_control::run_scan(order, tx))));
    }

    fn abort_scan(&mut self, scan: ScanId) {
        if let Some((s, t)) = self.scan_task.take() {
            t.abort();
            if s != scan {
                tracing::debug!(%s, %scan, "aborting an older scan's control task");
            }
        }
        let addr = self.config.scanner.control;
        let meter = self.scanner_control_meter.clone();
        tokio::spawn(async move {
            let result = async {
                let mut c = ScannerControl::connect(addr, Duration::from_secs(5), meter).await?;
                c.abort().await
            }
            .await;
            match result {
                Ok(()) => tracing::info!(%scan, "scan aborted"),
                Err(e) => tracing::warn!(%scan, error = %e, "MEAS_ABORT failed"),
            }
        });
    }

    /// Finds the coarse panorama's targets on a blocking task (the scene stays for the
    /// calibration).
    fn find_targets(&mut self, stop: StopId, scan: ScanId) {
        let Some(scene) = self.scenes.get(&scan) else {
            self.feed(Event::TargetsFound {
                stop,
                result: Err(ExternalError(format!(
                    "the scene of {scan} is not in memory"
                ))),
            });
            return;
        };
        let scene = Arc::clone(scene);
        let bytes = self.pos_ring.clone();
        let week = self.week;
        let survey = self.survey.clone();
        let config = self.calib_config;
        let coarse = self.config.scanner.coarse;
        let tx = self.done_tx.clone();
        tokio::spawn(async move {
            let result = tokio::task::spawn_blocking(move || {
                let (records, _) = crate::calib::pos_input::pos_records_own_week(&bytes, week)
                    .map_err(|e| e.to_string())?;
                find_targets(&scene, &records, &survey, &config, &coarse)
                    .map_err(|e| e.naming_stops(&[stop.0]))
            })
            .await
            .unwrap_or_else(|e| Err(format!("the target search failed: {e}")));
            let _ = tx.send(Completion::TargetsFound { stop, result }).await;
        });
    }

    /// The fine windows of `fine` as the stop records them.
    fn fine_windows(&self, fine: &[FineScan]) -> Vec<(ScanId, FineWindow)> {
        fine.iter()
            .map(|f| {
                let w = &f.window;
                let scan = self
                    .replays
                    .get(&f.scan)
                    .map_or_else(|| format!("scan-{:03}.rxp", f.scan.0), |(n, _)| n.clone());
                (
                    f.scan,
                    FineWindow {
                        scan,
                        target: w.target.clone(),
                        coarse_centre_l_m: w.coarse_centre_l_m,
                        search_radius_m: w.search_radius_m,
                        step_deg: w.pattern.theta_step_deg,
                        coarse_points: w.coarse_points,
                        expected_points: w.expected_points,
                    },
                )
            })
            .collect()
    }

    fn calibrate(
        &mut self,
        stop: StopId,
        scan: ScanId,
        window: (GpsTime, GpsTime),
        fine: Vec<FineScan>,
        earlier: Vec<SessionStop>,
        missed: &[MissedStop],
    ) {
        let missed: Vec<calib::joint::MissedStop> = missed.iter().map(missed_row).collect();
        // The job gets its own handles; the scenes leave the map when the stop ends.
        let scenes = self.scenes.clone();
        let mut parts: Vec<StopPart> = earlier
            .iter()
            .map(|e| StopPart {
                stop: e.stop,
                scan: e.scan,
                window: e.window,
                windows: self.fine_windows(&e.fine),
            })
            .collect();
        parts.push(StopPart {
            stop,
            scan,
            window,
            windows: self.fine_windows(&fine),
        });
        let missing = parts
            .iter()
            .flat_map(|p| std::iter::once(p.scan).chain(p.windows.iter().map(|w| w.0)))
            .find(|s| !scenes.contains_key(s));
        if let Some(missing) = missing {
            self.feed(Event::Calibrated {
                stop,
                result: Err(ExternalError(format!(
                    "the scene of {missing} is not in memory"
                ))),
            });
            return;
        }
        // Each stop's scanning time, from its first scan command to its last scan's last echo.
        let scan_s: Vec<Option<f64>> = parts
            .iter()
            .map(|p| {
                let last = p.windows.last().map_or(p.scan, |w| w.0);
                scenes
                    .get(&last)
                    .and_then(|s| s.stats.last_time)
                    .map(|t| t.seconds_since(p.window.0).max(0.0))
            })
            .collect();
        let stop_scan_s = scan_s.iter().flatten().copied().reduce(f64::max);
        let bytes = self.pos_ring.clone();
        let week = self.week;
        let survey = self.survey.clone();
        let config = self.calib_config;
        self.record_stop(&parts, &scenes, &scan_s, &missed);
        let numbers: Vec<u32> = parts.iter().map(|p| p.stop.0).collect();
        let (recordings, scanners) = self.recorded_inputs(&parts);
        let site_inputs = self.site_inputs.clone();
        let pos_range = [
            self.pos_bytes.saturating_sub(self.pos_ring.len() as u64),
            self.pos_bytes,
        ];
        let tx = self.done_tx.clone();
        tokio::spawn(async move {
            let result = tokio::task::spawn_blocking(move || {
                let mut scenes = scenes;
                let mut owned: Vec<StopScenes> = Vec::new();
                for p in parts {
                    let Some(first) = scenes.remove(&p.scan) else {
                        return Err(format!("the scene of {} is gone", p.scan));
                    };
                    let windows = p
                        .windows
                        .into_iter()
                        .filter_map(|(s, w)| scenes.remove(&s).map(|scene| (w, scene)))
                        .collect();
                    owned.push((first, windows));
                }
                let scans: Vec<StopScans<'_>> = owned
                    .iter()
                    .map(|(first, windows)| {
                        if windows.is_empty() {
                            StopScans::Panorama(vec![&**first])
                        } else {
                            StopScans::CoarseFine {
                                coarse: first,
                                windows: windows.iter().map(|(w, s)| (w, &**s)).collect(),
                            }
                        }
                    })
                    .collect();
                calibrate_recorded_stop(&scans, &bytes, week, survey, config, &numbers)
                    .map(|mut c| {
                        c.stop_scan_s = stop_scan_s;
                        c.list_missed_stops(&numbers, &missed);
                        c.inputs = recordings;
                        c.inputs.push(pos_input("pos.bin", pos_range, &bytes));
                        let (folder, site, csv) = &site_inputs;
                        c.inputs
                            .extend(session_site_inputs(folder, site, csv.as_deref()));
                        c.scanner_identity = scanners;
                        c
                    })
                    .map_err(|e| e.to_string())
            })
            .await
            .unwrap_or_else(|e| Err(format!("the calibration task failed: {e}")));
            let _ = tx.send(Completion::Calibrated { stop, result }).await;
        });
    }

    /// The recordings of `parts` as the calibration file lists them (in the session folder,
    /// by file name), and each stop's scanner identity (its first recording's `header`).
    fn recorded_inputs(&self, parts: &[StopPart]) -> (Vec<InputFile>, Vec<Option<String>>) {
        let mut files = Vec::new();
        let mut scanners = Vec::new();
        for (k, p) in parts.iter().enumerate() {
            let scans = std::iter::once((p.scan, scene_role(k, None)))
                .chain(p.windows.iter().map(|(s, w)| (*s, scene_role(k, Some(w)))));
            for (scan, role) in scans {
                if let Some(r) = self.recorded.get(&scan) {
                    files.push(InputFile {
                        role,
                        path: r
                            .path
                            .file_name()
                            .map(|n| n.to_string_lossy().into_owned())
                            .unwrap_or_default(),
                        bytes: r.bytes,
                        sha256: r.sha256.clone(),
                    });
                }
            }
            scanners.push(self.recorded.get(&p.scan).and_then(|r| r.scanner.clone()));
        }
        (files, scanners)
    }

    /// Writes `stop-NNN.toml` ([`StopReplay`]) of the session's last stop (with its earlier
    /// stops): what `onesite calibrate --session` needs to calibrate it again to the same
    /// numbers.
    fn record_stop(
        &mut self,
        parts: &[StopPart],
        scenes: &HashMap<ScanId, Arc<Scene>>,
        scan_s: &[Option<f64>],
        missed: &[calib::joint::MissedStop],
    ) {
        let Some((last, earlier_parts)) = parts.split_last() else {
            return;
        };
        let scenes_of = |p: &StopPart| -> Vec<&Scene> {
            std::iter::once(p.scan)
                .chain(p.windows.iter().map(|(s, _)| *s))
                .filter_map(|s| scenes.get(&s).map(|s| &**s))
                .collect()
        };
        let span = |all: &[&Scene]| {
            (
                all.iter().filter_map(|s| s.stats.first_time).min(),
                all.iter().filter_map(|s| s.stats.last_time).max(),
            )
        };
        let all = scenes_of(last);
        let (first, end) = span(&all);
        let (Some((file, replay)), Some(site), Some(first), Some(end), Some(scene)) = (
            self.replays.get(&last.scan),
            self.site_copy.clone(),
            first,
            end,
            scenes.get(&last.scan),
        ) else {
            return;
        };
        let scanner_week = match replay.label {
            crate::timetag::TimeLabel::GpsWeek { week } => week,
            crate::timetag::TimeLabel::UtcDay { .. } => return,
        };
        let every_scan = parts
            .iter()
            .flat_map(|p| std::iter::once(p.scan).chain(p.windows.iter().map(|w| w.0)));
        let replay_complete = every_scan
            .clone()
            .all(|s| self.replays.get(&s).is_some_and(|(_, r)| r.complete));
        let file_name = |s: ScanId| {
            self.replays
                .get(&s)
                .map_or_else(|| format!("scan-{:03}.rxp", s.0), |(n, _)| n.clone())
        };
        let mut scans = vec![file.clone()];
        scans.extend(last.windows.iter().map(|(_, w)| w.scan.clone()));
        let earlier = earlier_parts
            .iter()
            .zip(scan_s)
            .filter_map(|(p, t)| {
                let (a, b) = span(&scenes_of(p));
                let mut scans = vec![file_name(p.scan)];
                scans.extend(p.windows.iter().map(|(_, w)| w.scan.clone()));
                Some(EarlierStop {
                    stop: p.stop.0,
                    scans,
                    windows: p.windows.iter().map(|(_, w)| w.clone()).collect(),
                    window_ns: [a?.ns(), b?.ns()],
                    stop_scan_s: *t,
                })
            })
            .collect();
        let record = StopReplay {
            stop: last.stop.0,
            scans,
            site,
            pos: "pos.bin".into(),
            pos_bytes: [
                self.pos_bytes.saturating_sub(self.pos_ring.len() as u64),
                self.pos_bytes,
            ],
            pos_week: self.week,
            scanner_week,
            replay_complete,
            window_ns: [first.ns(), end.ns()],
            untimed_echoes: all.iter().map(|s| s.stats.echoes_untimed).sum(),
            buffer: SceneBufferConfig {
                threshold: scene.threshold,
                max_kept_points: self.config.calibration.max_kept_points.unwrap_or(2_000_000),
            },
            calibration: self.calib_config,
            windows: last.windows.iter().map(|(_, w)| w.clone()).collect(),
            stop_scan_s: scan_s.last().copied().flatten(),
            earlier,
            missed: missed.to_vec(),
        };
        let text = match record.to_toml() {
            Ok(t) => t,
            Err(e) => {
                tracing::error!(error = %e, "cannot write the stop's replay file");
                return;
            }
        };
        let path = self
            .session
            .folder()
            .join(StopReplay::file_name(last.stop.0));
        let writer = self.writer.clone();
        tokio::spawn(async move {
            let target = path.clone();
            match writer
                .run(move || {
                    crate::fsio::write(&target, text.as_bytes(), crate::fsio::Options::default())
                })
                .await
            {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => tracing::error!(path = %path.display(), error = %e, "stop file"),
                Err(e) => tracing::error!(path = %path.display(), error = %e, "stop file"),
            }
        });
    }

    fn write_calibration(&mut self, stop: StopId) {
        let Some(cal) = self.calibrations.remove(&stop) else {
            self.feed(Event::CalibrationWritten {
                stop,
                result: Err(ExternalError(format!("no calibration of {stop} in memory"))),
            });
            return;
        };
        let mut file = cal.to_file(&rfc3339(self.clock.now_ns()), &self.site_name);
        file.tolerances = Some(self.tolerances);
        let path = self.config.output.calibration_file.clone();
        let writer = self.writer.clone();
        let tx = self.done_tx.clone();
        tokio::spawn(async move {
            let target = path.clone();
            let result = match writer.run(move || file.write_atomic(&target)).await {
                Ok(Ok(_)) => Ok((cal, path)),
                Ok(Err(e)) => Err(e.to_string()),
                Err(e) => Err(e.to_string()),
            };
            let _ = tx.send(Completion::Written { stop, result }).await;
        });
    }

    async fn notice(&mut self, notice: Notice) {
        match notice {
            Notice::State { gps_time, from, to } => {
                let text = to.to_string();
                tracing::info!(from, to = %text, "state");
                self.status.state = text.clone();
                let host_ns = self.clock.now_ns();
                self.status.state_since_ns = Some(host_ns);
                self.status.scan_progress_percent = None;
                self.log_at(
                    host_ns,
                    gps_time,
                    LogEvent::State {
                        from: from.to_owned(),
                        to: text.clone(),
                    },
                )
                .await;
                self.close_phase();
                self.report_phase(to.name(), &text);
            }
            Notice::WindowsPlanned {
                stop,
                windows,
                missing,
                unplanned,
                expected_s,
            } => {
                tracing::info!(
                    stop = stop.0,
                    windows = windows.len(),
                    missing = missing.len(),
                    expected_s,
                    "fine windows planned"
                );
                for u in &unplanned {
                    tracing::warn!(stop = stop.0, "no fine window: {u}");
                }
                self.log(LogEvent::Windows {
                    stop: stop.0,
                    windows: windows.iter().map(|w| w.to_string()).collect(),
                    missing,
                    unplanned,
                    expected_s,
                })
                .await;
            }
            Notice::NextStop(next) => {
                let text = next.to_string();
                tracing::info!("{text}");
                self.status.guidance = Some(text.clone());
                self.log(LogEvent::Guidance {
                    kept: next.kept,
                    of: next.of,
                    heading_deg: next.heading_deg,
                    text,
                })
                .await;
            }
            Notice::StopEnded(record) => {
                // The stop's scenes and recordings are not needed any more, unless the
                // session keeps them for its adjustment.
                let kept: Vec<ScanId> = self
                    .core
                    .kept_stops()
                    .iter()
                    .flat_map(|k| std::iter::once(k.scan).chain(k.fine.iter().map(|f| f.scan)))
                    .collect();
                self.scenes.retain(|s, _| kept.contains(s));
                self.replays.retain(|s, _| kept.contains(s));
                self.recorded.retain(|s, _| kept.contains(s));
                if kept.is_empty() {
                    trim_pos_ring(&mut self.pos_ring, POS_RING_AFTER_STOP);
                    self.pos_ring.shrink_to(2 * POS_RING_AFTER_STOP);
                }
                if self.core.guidance().is_none() {
                    self.status.guidance = None;
                }
                let (outcome, reason) = match &record.outcome {
                    StopOutcome::Done => ("done", None),
                    StopOutcome::Kept { .. } => ("kept", None),
                    StopOutcome::Refused(r) => ("refused", Some(r.to_string())),
                    StopOutcome::Abandoned(a) => ("abandoned", Some(a.to_string())),
                };
                if let Some(r) = &reason {
                    tracing::warn!(stop = record.stop.0, outcome, reason = %r, "stop ended");
                    self.status.last_refusal = Some(format!("{}: {outcome}: {r}", record.stop));
                }
                self.log(LogEvent::Stop {
                    stop: record.stop.0,
                    scan: record.scan.map(|s| s.0),
                    outcome: outcome.into(),
                    reason,
                })
                .await;
                if let Some(tx) = &self.options.stop_ended {
                    let _ = tx.send(record.clone());
                }
                self.outcome.stops.push(record);
                self.prune_sessions().await;
            }
        }
    }

    async fn on_gnss(&mut self, ev: GnssEvent) {
        match ev {
            GnssEvent::Raw { bytes, .. } => {
                if let Some(c) = &self.nmea_capture {
                    if c.append(bytes).await.is_err() {
                        self.nmea_capture = None;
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
            GnssEvent::Link(link) => self.on_link(link).await,
        }
    }

    async fn on_gpsd(&mut self, ev: GpsdEvent) {
        match ev {
            GpsdEvent::Raw { bytes, .. } => {
                if let Some(c) = &self.nmea_capture {
                    if c.append(bytes).await.is_err() {
                        self.nmea_capture = None;
                    }
                }
            }
            GpsdEvent::Pps {
                utc_unix_ns,
                edge_host_ns,
            } => {
                if let Some(model) = self.gnss_model.as_mut() {
                    model.on_dated_edge(edge_host_ns, utc_unix_ns);
                }
            }
            GpsdEvent::Fix { mode, .. } => self.status.gnss_fix = Some(fix_name(mode).into()),
            GpsdEvent::Rejected(n) => self.status.nmea_rejected = n,
            GpsdEvent::Link(link) => self.on_link(link).await,
        }
    }

    async fn on_pps(&mut self, edge: Result<PpsEdge, super::pps::PpsError>) {
        match edge {
            Ok(e) => {
                if let Some(model) = self.gnss_model.as_mut() {
                    model.on_pps_edge(e.host_ns);
                }
            }
            Err(e) => {
                self.log(LogEvent::Sync {
                    source: "pps".into(),
                    state: e.to_string(),
                })
                .await;
            }
        }
    }

    /// Deletes the oldest session folders beyond `[sessions]` `keep` and `budget_gb` (never
    /// the running one), logs each, then measures the free space again.
    async fn prune_sessions(&mut self) {
        let limits = retention::Limits {
            keep: self.config.sessions.keep,
            budget_bytes: self.config.sessions.budget_bytes(),
        };
        if limits != retention::Limits::default() {
            let parent = self.config.output.folder.clone();
            let running = self.options.session_name.clone();
            let result =
                tokio::task::spawn_blocking(move || retention::apply(&parent, &running, limits))
                    .await;
            match result {
                Ok(Ok(retention::Pruned { deleted, failed })) => {
                    for d in deleted {
                        tracing::info!(folder = %d.path.display(), bytes = d.bytes, "old session deleted");
                        self.log(LogEvent::SessionDeleted {
                            folder: d.path.display().to_string(),
                            bytes: d.bytes,
                        })
                        .await;
                    }
                    for (path, e) in failed {
                        tracing::error!(folder = %path.display(), error = %e, "cannot delete an old session");
                    }
                }
                Ok(Err(e)) => tracing::error!(
                    folder = %self.config.output.folder.display(),
                    error = %e,
                    "cannot list the session folders"
                ),
                Err(e) => tracing::error!(error = %e, "the session retention task failed"),
            }
        }
        self.measure_disk();
    }

    /// Hands the sessions' disk's free space to the core (which refuses a scan that would not
    /// fit).
    fn measure_disk(&mut self) {
        match self.options.disk.available(self.session.folder()) {
            Ok(available_bytes) => {
                self.disk_unreadable = false;
                self.feed(Event::DiskSpace { available_bytes });
            }
            Err(e) => {
                if !self.disk_unreadable {
                    tracing::warn!(error = %e, "cannot read the free disk space; scans are not checked against it");
                }
                self.disk_unreadable = true;
            }
        }
    }

    /// Starts timing phase `name` (consecutive states of one name, a stop's scans, are one
    /// phase) and shows `text`, the state's sentence, to the progress display.
    fn report_phase(&mut self, name: &str, text: &str) {
        self.phase_started_ns = self.clock.now_ns();
        self.phase_started_wall = std::time::Instant::now();
        if self
            .outcome
            .phases
            .last()
            .is_none_or(|last| last.name != name)
        {
            self.outcome.phases.push(PhaseTime {
                name: name.to_owned(),
                host_s: 0.0,
                wall_s: 0.0,
            });
        }
        if let Some(p) = &self.options.phase {
            let _ = p.send(text.to_owned());
        }
    }

    fn close_phase(&mut self) {
        let now = self.clock.now_ns();
        if let Some(last) = self.outcome.phases.last_mut() {
            last.host_s += (now - self.phase_started_ns) as f64 * 1e-9;
            last.wall_s += self.phase_started_wall.elapsed().as_secs_f64();
        }
    }

    async fn write_status(&mut self) {
        let now = self.clock.now_ns();
        self.status.host_time_ns = now;
        self.status.state = self.core.state().to_string();
        if let Some(model) = self.gnss_model.as_mut() {
            let s = model.status(now);
            self.status.gnss_time = s.to_string();
            let stats = model.offset_stats();
            self.status.host_offset_ns = stats.map(|o| -o.offset_ns);
            self.status.host_jitter_ns = stats.map(|o| o.jitter_rms_ns);
        }
        let text = serde_json::to_vec_pretty(&self.status).unwrap_or_default();
        let path = self.session.folder().join("status.json");
        if self.writer.replace(&path, text).await.is_err() {
            tracing::error!("status write failed: the file writer has stopped");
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
    let Some(serial) = g.serial.clone().filter(|_| g.source == TimeSource::Serial) else {
        return (None, None);
    };
    let lines = spawn_serial_reader(serial.clone(), g.baud, clock.clone());
    let pps = match &g.pps {
        super::config::PpsSource::None => None,
        #[cfg(target_os = "linux")]
        super::config::PpsSource::Kernel { device } => {
            Some(super::pps::spawn_kernel_pps(device.clone()))
        }
        #[cfg(not(target_os = "linux"))]
        super::config::PpsSource::Kernel { .. } => None,
        super::config::PpsSource::Dcd => {
            match serialport::new(serial.display().to_string(), g.baud).open() {
                Ok(port) => Some(super::pps::spawn_dcd_pps(port, serial, clock.clone())),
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

/// The status word of a gpsd fix mode.
fn fix_name(mode: onesite_gpsd::FixMode) -> &'static str {
    match mode {
        onesite_gpsd::FixMode::Unknown => "unknown",
        onesite_gpsd::FixMode::NoFix => "no-fix",
        onesite_gpsd::FixMode::TwoD => "2d",
        onesite_gpsd::FixMode::ThreeD => "3d",
    }
}

/// GPS time of a group frame from its time tags.
/// The GPS time of a frame's GPS seconds-of-week tag: in `week` (the latest Group 3's), or
/// the week after it when that is nearer the `previous` navigation time (a rollover before
/// the next Group 3: before, those samples were a week early, and the stop detector took the
/// next one for a week of standing still).
fn frame_gps_time(g: &GroupFrame, week: u32, previous: Option<GpsTime>) -> Option<GpsTime> {
    let s = [g.time.time1, g.time.time2]
        .into_iter()
        .find_map(|t| match (t.base, t.seconds) {
            (TimeBase::GpsSecondsOfWeek, Some(s)) => Some(s),
            _ => None,
        })?;
    let in_week = GpsTime::try_from_week_sow(week, s).ok()?;
    Some(
        previous
            .and_then(|p| GpsTime::nearest_with_sow(p, in_week.sow_s()).ok())
            .filter(|near| (week..=week.saturating_add(1)).contains(&near.week()))
            .unwrap_or(in_week),
    )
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

/// A refused or abandoned stop of the session as the calibration file lists it.
fn missed_row(m: &MissedStop) -> calib::joint::MissedStop {
    let (status, reason) = match &m.outcome {
        StopOutcome::Abandoned(a) => (calib::joint::StopStatus::Abandoned, a.to_string()),
        StopOutcome::Refused(r) => (calib::joint::StopStatus::Refused, r.to_string()),
        other => (calib::joint::StopStatus::Refused, other.to_string()),
    };
    calib::joint::MissedStop {
        stop: m.stop.0,
        status,
        reason,
        gps_time: m.window.map_or([0, 0], |(a, b)| [a.ns(), b.ns()]),
        heading_deg: if m.heading_rad.is_finite() {
            m.heading_rad.to_degrees().rem_euclid(360.0)
        } else {
            0.0
        },
    }
}

/// One stop's scenes for its calibration job: the first scan's, and each fine window's.
type StopScenes = (Arc<Scene>, Vec<(FineWindow, Arc<Scene>)>);

#[cfg(test)]
mod tests {
    use super::{frame_gps_time, trim_pos_ring};
    use onesite_core::GpsTime;
    use onesite_poslv::{Group, GroupFrame, TimeDistance};

    fn nav_at(sow: f64) -> GroupFrame {
        GroupFrame {
            time: TimeDistance::gps_pos(sow, 1.0, 0.0),
            group: Group::NavSolution(Default::default()),
        }
    }

    /// Navigation samples after a week rollover, before the next Group 3, are in the new week.
    #[test]
    fn navigation_times_follow_a_rollover_before_the_next_group_3() {
        let previous = GpsTime::from_week_sow(2400, 604_799.98);
        let t = frame_gps_time(&nav_at(0.0), 2400, Some(previous)).unwrap();
        assert_eq!(t, GpsTime::from_week_sow(2401, 0.0));
        // Without a previous sample, or one days old, the Group 3 week.
        assert_eq!(
            frame_gps_time(&nav_at(0.0), 2400, None),
            Some(GpsTime::from_week_sow(2400, 0.0))
        );
        let stale = GpsTime::from_week_sow(2400, 100.0);
        assert_eq!(
            frame_gps_time(&nav_at(400_000.0), 2400, Some(stale)),
            Some(GpsTime::from_week_sow(2400, 400_000.0))
        );
        // A Group 3 of the new week already read: the same week.
        assert_eq!(
            frame_gps_time(&nav_at(0.02), 2401, Some(previous)),
            Some(GpsTime::from_week_sow(2401, 0.02))
        );
    }

    #[test]
    fn the_pos_ring_is_cut_at_a_group_start_within_the_tail() {
        let mut ring = b"$GRP-one-$GRP-two-$GRP-three".to_vec();
        trim_pos_ring(&mut ring, 12);
        assert_eq!(ring, b"$GRP-three");
        // Short enough already: untouched.
        trim_pos_ring(&mut ring, 100);
        assert_eq!(ring, b"$GRP-three");
        // No group start in the tail: nothing a framer could use is kept.
        let mut ring = b"$GRP-a-long-group-body".to_vec();
        trim_pos_ring(&mut ring, 5);
        assert!(ring.is_empty());
    }
}
