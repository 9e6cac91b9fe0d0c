//! The daemon's configuration file (`config/onesite.toml`): addresses, ports, serial device, PPS
//! source, thresholds, site and targets, output folder.
//!
//! Every key is snake_case, as in the site, scenario and station files, and unknown keys are
//! refused, so a typo is an error naming the file, the line and the key instead of a silently
//! ignored setting. A kebab-case key of the earlier format is refused with the new key's name.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Why a configuration file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read configuration {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The IO error.
        source: std::io::Error,
    },
    /// The TOML is malformed or a key is unknown, missing or of the wrong type.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending key or value.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A key of the earlier kebab-case format.
    #[error("{path}:{line}: `{old}` is the earlier spelling of this key: write `{new}` (every key is snake_case)")]
    OldKey {
        /// The file.
        path: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// The key as written.
        old: String,
        /// The key to write instead.
        new: String,
    },
    /// A value is out of its allowed range.
    #[error("{path}: `{key}` = {value} is out of range: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        key: &'static str,
        /// The value as written.
        value: String,
        /// The allowed range.
        reason: &'static str,
    },
    /// A scan pattern the scanner cannot scan.
    #[error("{path}: `{key}`: {source}")]
    Pattern {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        key: &'static str,
        /// Why.
        source: onesite_acquisition::PatternError,
    },
    /// A scanner limit no scanner can have (NaN, bounds out of order...).
    #[error("{path}: `scanner.limits.{name}` = {value} cannot be a scanner's: {reason}")]
    Limit {
        /// The file.
        path: PathBuf,
        /// The limit's name inside `[scanner.limits]`.
        name: &'static str,
        /// Its value as found.
        value: String,
        /// Why.
        reason: &'static str,
    },
    /// A key that another setting requires is absent.
    #[error("{path}: `{key}` is missing: {reason}")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        key: &'static str,
        /// Why it is needed.
        reason: &'static str,
    },
}

/// The whole daemon configuration.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct Config {
    /// The POS LV connection.
    pub pos: PosConfig,
    /// The scanner connection.
    pub scanner: ScannerConfig,
    /// GNSS time input, NMEA + PPS or gpsd (optional: its absence is reported, not an error).
    #[serde(default)]
    pub gnss: Option<GnssConfig>,
    /// Stop detection thresholds.
    #[serde(default)]
    pub stop: StopConfig,
    /// The calibration site.
    pub site: SiteConfig,
    /// Overrides of the site file's calibration settings.
    #[serde(default)]
    pub calibration: CalibrationSettings,
    /// Where sessions and calibration files go.
    pub output: OutputConfig,
    /// How many old session folders are kept, and the disk they may use.
    #[serde(default)]
    pub sessions: SessionsConfig,
    /// How long each phase of a stop may take (the scan: its programmed duration at
    /// `scanner.measurement_rate_hz` plus the margins).
    #[serde(default)]
    pub deadlines: onesite_acquisition::Deadlines,
    /// Reconnection of the links.
    #[serde(default)]
    pub links: LinkConfig,
}

/// Reconnection of the links (`[links]`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct LinkConfig {
    /// First delay before reconnecting, s; doubles at every failure.
    pub backoff_first_s: f64,
    /// Longest delay between reconnections, s.
    pub backoff_max_s: f64,
    /// The back-off starts again from its first delay only after a link carried valid data
    /// for this long, s: a peer that accepts and closes at once is retried ever more slowly.
    pub backoff_reset_after_s: f64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            backoff_first_s: 0.2,
            backoff_max_s: 10.0,
            backoff_reset_after_s: 5.0,
        }
    }
}

/// Which POS data port the daemon reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PosDataPort {
    /// Ethernet real-time data port (5602): low latency, may drop under load.
    RealTime,
    /// Ethernet logging data port (5603): buffered, no gaps.
    Logging,
}

/// POS LV addresses and what to ask it for.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct PosConfig {
    /// TCP control port (5601 on the unit).
    pub control: SocketAddr,
    /// TCP data port address (5602 real-time or 5603 logging on the unit).
    pub data: SocketAddr,
    /// Which data port `data` is, so the right group-selection message (52 or 61) is sent.
    #[serde(default = "default_pos_port")]
    pub data_port: PosDataPort,
    /// Optional UDP display port to listen on (5600), for monitoring only: its frames show in
    /// the status; they are not recorded, declare no stop and give no week; datagrams from
    /// another address than `control`'s are dropped.
    #[serde(default)]
    pub display_listen: Option<SocketAddr>,
    /// Groups selected on the data port.
    #[serde(default = "default_groups")]
    pub groups: Vec<u16>,
    /// Output rate of the data port, Hz (1, 2, 10, 20, 25, 50, 100 or 200).
    #[serde(default = "default_rate")]
    pub rate_hz: u16,
    /// Keep-alive period on the control port, s (the POS drops a client silent for 30 s).
    #[serde(default = "default_keepalive")]
    pub keepalive_s: f64,
}

fn default_pos_port() -> PosDataPort {
    PosDataPort::RealTime
}
fn default_groups() -> Vec<u16> {
    // 99: the POS's identity (model, serial, software) for the calibration file's inputs.
    vec![1, 2, 3, 7, 10, 99]
}
fn default_rate() -> u16 {
    50
}
fn default_keepalive() -> f64 {
    10.0
}

/// Where the scanner's RXP byte stream comes from.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, tag = "kind")]
pub enum RxpSource {
    /// A raw RXP byte stream over TCP (the simulator, or a RiVLib-based relay on the vehicle
    /// that forwards the scanner's RDTP stream).
    Tcp {
        /// The relay's address.
        address: SocketAddr,
    },
    /// A file or FIFO that a relay writes raw RXP into.
    File {
        /// The path.
        path: PathBuf,
    },
}

impl std::fmt::Display for RxpSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RxpSource::Tcp { address } => write!(f, "TCP {address}"),
            RxpSource::File { path } => write!(f, "file {}", path.display()),
        }
    }
}

/// A scan pattern the daemon commands (SOCS angles, degrees at this edge): the acquisition
/// core's [`onesite_acquisition::ScanPattern`].
pub type PanoramaConfig = onesite_acquisition::ScanPattern;

/// How a calibration stop is scanned (`scanner.procedure`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProcedureName {
    /// A coarse panorama (`scanner.coarse`) finds the targets, then one fine window per target
    /// (`scanner.fine`) is scanned and extracted.
    #[default]
    CoarseFine,
    /// One dense panorama (`scanner.panorama`), the paper's procedure.
    Panorama,
}

fn default_coarse() -> PanoramaConfig {
    PanoramaConfig {
        theta_step_deg: 0.1,
        phi_step_deg: 0.1,
        ..PanoramaConfig::default()
    }
}

/// The scanner's control port and data input.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct ScannerConfig {
    /// ASCII control port (TCP 20002 on the unit).
    pub control: SocketAddr,
    /// The RXP data input.
    pub data: RxpSource,
    /// Measurement program (`MEAS_SET_PROG`).
    #[serde(default = "default_meas_prog")]
    pub measurement_program: u8,
    /// The program's effective measurement rate, measurements/s (the scan's duration and
    /// deadline follow from it and the panorama; 122,000 for the VZ-400's high-speed program).
    #[serde(default = "default_meas_rate")]
    pub measurement_rate_hz: f64,
    /// How a calibration stop is scanned.
    #[serde(default)]
    pub procedure: ProcedureName,
    /// The panorama of the `panorama` procedure.
    #[serde(default)]
    pub panorama: PanoramaConfig,
    /// The coarse panorama of the `coarse_fine` procedure (default 0.1 deg over 100 x 360 deg).
    #[serde(default = "default_coarse")]
    pub coarse: PanoramaConfig,
    /// How the fine windows are planned.
    #[serde(default)]
    pub fine: onesite_acquisition::FineScanConfig,
    /// The scanner's limits (line and head rates, steps); the rate is `measurement_rate_hz`.
    #[serde(default)]
    pub limits: onesite_acquisition::ScannerLimits,
}

impl ScannerConfig {
    /// The procedure as the acquisition core takes it.
    pub fn procedure(&self) -> onesite_acquisition::Procedure {
        match self.procedure {
            ProcedureName::Panorama => onesite_acquisition::Procedure::Panorama(self.panorama),
            ProcedureName::CoarseFine => onesite_acquisition::Procedure::CoarseFine {
                coarse: self.coarse,
                fine: self.fine,
            },
        }
    }

    /// The limits with the program's measurement rate.
    pub fn limits(&self) -> onesite_acquisition::ScannerLimits {
        onesite_acquisition::ScannerLimits {
            measurement_rate_hz: self.measurement_rate_hz,
            ..self.limits
        }
    }

    /// Shots of the stop's largest scan (the panorama, or the coarse panorama), for the disk
    /// estimate; the fine windows add little.
    pub fn stop_shots(&self) -> u64 {
        match self.procedure {
            ProcedureName::Panorama => self.panorama.shots(),
            ProcedureName::CoarseFine => self.coarse.shots(),
        }
    }
}

fn default_meas_prog() -> u8 {
    1
}
fn default_meas_rate() -> f64 {
    122_000.0
}

/// The source of PPS edges.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, tag = "kind")]
pub enum PpsSource {
    /// No PPS: NMEA alone (coarse; reported as such).
    None,
    /// The DCD line of the NMEA serial port.
    Dcd,
    /// A kernel PPS device (`/dev/ppsN`).
    Kernel {
        /// The device.
        device: PathBuf,
    },
}

/// Where the daemon's GNSS time comes from (`gnss.source`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeSource {
    /// NMEA from `gnss.serial` and PPS edges from `gnss.pps`.
    #[default]
    Serial,
    /// gpsd's JSON reports (`PPS`, `TPV`) from `gnss.gpsd_address`: gpsd owns the serial port
    /// and the PPS device.
    Gpsd,
}

/// GNSS time input (`[gnss]`): NMEA + PPS from a serial port, or gpsd.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct GnssConfig {
    /// Which input (`"serial"`, the default, or `"gpsd"`).
    #[serde(default)]
    pub source: TimeSource,
    /// Serial device carrying NMEA (ZDA, RMC, GGA); required with `source = "serial"`.
    #[serde(default)]
    pub serial: Option<PathBuf>,
    /// Baud rate.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Where PPS edges come from (`source = "serial"`).
    #[serde(default = "default_pps")]
    pub pps: PpsSource,
    /// gpsd's TCP address (`source = "gpsd"`; default `127.0.0.1:2947`).
    #[serde(default = "default_gpsd_address")]
    pub gpsd_address: SocketAddr,
    /// Watch only this gpsd device (e.g. `/dev/ttyS0`); all devices when absent.
    #[serde(default)]
    pub gpsd_device: Option<String>,
}

fn default_gpsd_address() -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], onesite_gpsd::DEFAULT_PORT))
}

fn default_baud() -> u32 {
    9600
}
fn default_pps() -> PpsSource {
    PpsSource::None
}

/// When the vehicle counts as stopped, and when as driving again.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct StopConfig {
    /// Speed below which the vehicle may be stopped, m/s.
    pub speed_max_m_s: f64,
    /// Angular rate (each axis) below which the vehicle may be stopped, deg/s.
    pub rate_max_deg_s: f64,
    /// How long both must hold before the stop is declared, s.
    pub settle_s: f64,
    /// Speed above which a stopped vehicle is driving again (hysteresis), m/s.
    pub resume_speed_m_s: f64,
}

impl Default for StopConfig {
    fn default() -> Self {
        Self {
            speed_max_m_s: 0.05,
            rate_max_deg_s: 0.5,
            settle_s: 3.0,
            resume_speed_m_s: 0.5,
        }
    }
}

/// The calibration site: its file and the geofence around its origin.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct SiteConfig {
    /// The site file (origin, target radius, surveyed targets), relative to this file.
    pub file: PathBuf,
    /// Calibrate only within this distance of the site origin, m.
    #[serde(default = "default_geofence")]
    pub geofence_radius_m: f64,
    /// Stops of one calibration session, adjusted together after the last (1: each stop on
    /// its own).
    #[serde(default = "default_session_stops")]
    pub stops: u32,
    /// Spread of headings between a session's stops the operator is asked for, deg.
    #[serde(default = "default_heading_spread")]
    pub heading_spread_deg: f64,
}

fn default_session_stops() -> u32 {
    1
}

fn default_heading_spread() -> f64 {
    60.0
}

fn default_geofence() -> f64 {
    150.0
}

/// Calibration settings that override the site file's.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct CalibrationSettings {
    /// Reflectance threshold of target points, dB (the site file's value when absent).
    pub threshold_db: Option<f32>,
    /// Most echoes above the threshold kept in memory per scene.
    pub max_kept_points: Option<usize>,
    /// Largest fraction of a scene's echoes allowed without a locked GPS time (holdover after
    /// a corrupted PPS record); default 1e-4.
    pub max_unlocked_fraction: Option<f64>,
    /// `[calibration.datum]`: the site datum offset of a session of several stops.
    #[serde(default)]
    pub datum: DatumConfig,
}

/// `[calibration.datum]`: how a session's joint adjustment treats the offset between the
/// survey's datum and the POS's (the minimum heading spread is `[site] heading_spread_deg`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct DatumConfig {
    /// Estimate the horizontal offset when the stops' headings make it separable.
    pub estimate_horizontal: bool,
    /// Prior standard deviation of the vertical offset, m (the lever arm's z sigma carries it).
    pub vertical_prior_sigma_m: f64,
    /// Largest condition number of the joint adjustment for the horizontal offset.
    pub max_condition: f64,
    /// Largest accuracy standard deviation of the horizontal offset, m.
    pub max_sigma_m: f64,
}

impl Default for DatumConfig {
    fn default() -> Self {
        let d = crate::calib::joint::DatumSettings::default();
        Self {
            estimate_horizontal: d.estimate_horizontal,
            vertical_prior_sigma_m: d.vertical_prior_sigma_m,
            max_condition: d.max_condition,
            max_sigma_m: d.max_sigma_m,
        }
    }
}

/// Output folders.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub struct OutputConfig {
    /// Session folders (captures, event log, status) go below this folder.
    pub folder: PathBuf,
    /// The calibration file written after a successful stop.
    pub calibration_file: PathBuf,
}

/// Retention of the session folders and the disk check before a scan (`[sessions]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields, default)]
pub struct SessionsConfig {
    /// Most session folders kept below `output.folder`, the running one included; the oldest
    /// are deleted beyond (absent: no limit on the count).
    pub keep: Option<u32>,
    /// Most disk the session folders may use together, GB (1e9 bytes); the oldest are deleted
    /// beyond (absent: no limit). The running session is never deleted.
    pub budget_gb: Option<f64>,
    /// Free disk space kept beyond a scan's expected recording, GB: a scan is armed only when
    /// the disk has both (room for the POS and NMEA captures, the log, the next session).
    pub min_free_gb: f64,
}

impl Default for SessionsConfig {
    fn default() -> Self {
        Self {
            keep: None,
            budget_gb: None,
            min_free_gb: 1.0,
        }
    }
}

impl SessionsConfig {
    /// `budget_gb` in bytes.
    pub fn budget_bytes(&self) -> Option<u64> {
        self.budget_gb.map(gb_to_bytes)
    }

    /// `min_free_gb` in bytes.
    pub fn min_free_bytes(&self) -> u64 {
        gb_to_bytes(self.min_free_gb)
    }
}

/// GB (1e9 bytes) to bytes, saturating; negative and NaN give 0 (refused by the check).
fn gb_to_bytes(gb: f64) -> u64 {
    let b = gb * 1e9;
    if b.is_nan() || b <= 0.0 {
        0
    } else if b >= u64::MAX as f64 {
        u64::MAX
    } else {
        b.round() as u64
    }
}

impl Config {
    /// Reads and checks a configuration file; relative paths inside it are resolved against
    /// the file's folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text =
            crate::regular_file::read_text(path, "configuration file").map_err(|source| {
                ConfigError::Read {
                    path: path.to_owned(),
                    source,
                }
            })?;
        let mut config = Self::parse(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        config.site.file = base.join(&config.site.file);
        config.output.folder = base.join(&config.output.folder);
        config.output.calibration_file = base.join(&config.output.calibration_file);
        if let RxpSource::File { path } = &mut config.scanner.data {
            *path = base.join(&*path);
        }
        Ok(config)
    }

    /// Parses configuration text; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ConfigError> {
        refuse_old_keys(text, path)?;
        let config: Config = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
            ConfigError::Parse {
                path: path.to_owned(),
                line,
                column,
                message: e.message().trim().to_owned(),
            }
        })?;
        config.check(path)?;
        Ok(config)
    }

    fn check(&self, path: &Path) -> Result<(), ConfigError> {
        let invalid = |key, value: String, reason| ConfigError::Invalid {
            path: path.to_owned(),
            key,
            value,
            reason,
        };
        // Every stop is tested with these: without one, no stop would ever be declared (1: the
        // motion, 3: the GPS week) or calibrated (2: the reported errors, 7: the time sync).
        if [1, 2, 3, 7].iter().any(|g| !self.pos.groups.contains(g)) {
            return Err(invalid(
                "pos.groups",
                format!(
                    "[{}]",
                    self.pos
                        .groups
                        .iter()
                        .map(u16::to_string)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                "must include groups 1, 2, 3 and 7 (navigation, performance, GPS week, time sync)",
            ));
        }
        if ![1, 2, 10, 20, 25, 50, 100, 200].contains(&self.pos.rate_hz) {
            return Err(invalid(
                "pos.rate_hz",
                self.pos.rate_hz.to_string(),
                "the POS accepts 1, 2, 10, 20, 25, 50, 100 or 200 Hz",
            ));
        }
        if !(0.1..=25.0).contains(&self.pos.keepalive_s) {
            return Err(invalid(
                "pos.keepalive_s",
                self.pos.keepalive_s.to_string(),
                "must be 0.1 to 25 s to stay inside the POS's 30 s timeout",
            ));
        }
        let p = &self.scanner.panorama;
        for (key, v) in [
            ("stop.speed_max_m_s", self.stop.speed_max_m_s),
            ("stop.rate_max_deg_s", self.stop.rate_max_deg_s),
            ("stop.settle_s", self.stop.settle_s),
            ("stop.resume_speed_m_s", self.stop.resume_speed_m_s),
            ("site.geofence_radius_m", self.site.geofence_radius_m),
            ("scanner.panorama.theta_min_deg", p.theta_min_deg),
            ("scanner.panorama.theta_max_deg", p.theta_max_deg),
            ("scanner.panorama.theta_step_deg", p.theta_step_deg),
            ("scanner.panorama.phi_min_deg", p.phi_min_deg),
            ("scanner.panorama.phi_max_deg", p.phi_max_deg),
            ("scanner.panorama.phi_step_deg", p.phi_step_deg),
        ] {
            if !v.is_finite() || !(-360.0..=1e6).contains(&v) {
                return Err(invalid(key, v.to_string(), "must be a finite number"));
            }
        }
        // Limits a stop is tested against: a negative one would never be met (the daemon idle,
        // with no error).
        for (key, v) in [
            ("stop.speed_max_m_s", self.stop.speed_max_m_s),
            ("stop.rate_max_deg_s", self.stop.rate_max_deg_s),
            ("stop.settle_s", self.stop.settle_s),
            ("site.geofence_radius_m", self.site.geofence_radius_m),
        ] {
            if v < 0.0 {
                return Err(invalid(key, v.to_string(), "must not be negative"));
            }
        }
        if self.stop.resume_speed_m_s <= self.stop.speed_max_m_s {
            return Err(invalid(
                "stop.resume_speed_m_s",
                self.stop.resume_speed_m_s.to_string(),
                "must exceed stop.speed_max_m_s (hysteresis)",
            ));
        }
        if p.theta_step_deg <= 0.0 || p.phi_step_deg <= 0.0 || p.theta_max_deg <= p.theta_min_deg {
            return Err(invalid(
                "scanner.panorama",
                format!(
                    "theta {}..{} step {} deg, phi {}..{} step {} deg",
                    p.theta_min_deg,
                    p.theta_max_deg,
                    p.theta_step_deg,
                    p.phi_min_deg,
                    p.phi_max_deg,
                    p.phi_step_deg
                ),
                "steps must be positive and theta_max_deg above theta_min_deg",
            ));
        }
        if !(self.scanner.measurement_rate_hz > 0.0 && self.scanner.measurement_rate_hz <= 1.2e6) {
            return Err(invalid(
                "scanner.measurement_rate_hz",
                self.scanner.measurement_rate_hz.to_string(),
                "must be above 0 and at most 1.2 MHz",
            ));
        }
        let c = &self.calibration;
        if let Some(f) = c.max_unlocked_fraction.filter(|f| !(0.0..=1.0).contains(f)) {
            return Err(invalid(
                "calibration.max_unlocked_fraction",
                f.to_string(),
                "must lie between 0 and 1 inclusive",
            ));
        }
        if let Some(db) = c.threshold_db.filter(|db| !db.is_finite()) {
            return Err(invalid(
                "calibration.threshold_db",
                db.to_string(),
                "must be a finite number",
            ));
        }
        let limits = self.scanner.limits();
        if let Some((name, value, reason)) = limits.invalid() {
            return Err(ConfigError::Limit {
                path: path.to_owned(),
                name,
                value,
                reason,
            });
        }
        for (key, p) in [
            ("scanner.panorama", &self.scanner.panorama),
            ("scanner.coarse", &self.scanner.coarse),
        ] {
            if let Err(source) = limits.check(p) {
                return Err(ConfigError::Pattern {
                    path: path.to_owned(),
                    key,
                    source,
                });
            }
        }
        let datum = &self.calibration.datum;
        for (key, v, max) in [
            (
                "calibration.datum.vertical_prior_sigma_m",
                datum.vertical_prior_sigma_m,
                10.0,
            ),
            ("calibration.datum.max_sigma_m", datum.max_sigma_m, 10.0),
            ("calibration.datum.max_condition", datum.max_condition, 1e12),
            (
                "site.heading_spread_deg",
                self.site.heading_spread_deg,
                180.0,
            ),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err(invalid(
                    key,
                    v.to_string(),
                    match key {
                        "site.heading_spread_deg" => "must be above 0 and at most 180 deg",
                        "calibration.datum.max_condition" => "must be above 0 and at most 1e12",
                        _ => "must be above 0 and at most 10 m",
                    },
                ));
            }
        }
        if self.sessions.keep == Some(0) {
            return Err(invalid(
                "sessions.keep",
                "0".into(),
                "must be at least 1 (the running session)",
            ));
        }
        for (key, v) in [
            ("sessions.budget_gb", self.sessions.budget_gb.unwrap_or(0.0)),
            ("sessions.min_free_gb", self.sessions.min_free_gb),
        ] {
            if !(v.is_finite() && (0.0..=1e9).contains(&v)) {
                return Err(invalid(
                    key,
                    v.to_string(),
                    "must be a number of GB from 0 to 1e9",
                ));
            }
        }
        let d = &self.deadlines;
        for (key, v) in [
            ("deadlines.scan_margin_fraction", d.scan_margin_fraction),
            ("deadlines.scan_margin_s", d.scan_margin_s),
            ("deadlines.scene_drain_s", d.scene_drain_s),
            ("deadlines.nav_silence_s", d.nav_silence_s),
            ("deadlines.calibration_s", d.calibration_s),
            ("deadlines.write_s", d.write_s),
            ("deadlines.time_scale", d.time_scale),
            ("links.backoff_first_s", self.links.backoff_first_s),
            ("links.backoff_max_s", self.links.backoff_max_s),
            (
                "links.backoff_reset_after_s",
                self.links.backoff_reset_after_s,
            ),
        ] {
            if !(v.is_finite() && (0.0..=1e6).contains(&v)) {
                return Err(invalid(
                    key,
                    v.to_string(),
                    "must be a number from 0 to 1e6",
                ));
            }
        }
        if let Some(g) = &self.gnss {
            if g.source == TimeSource::Serial && g.serial.is_none() {
                return Err(ConfigError::Missing {
                    path: path.to_owned(),
                    key: "gnss.serial",
                    reason: "gnss.source = \"serial\" (the default) reads NMEA from it; set it, or gnss.source = \"gpsd\"",
                });
            }
        }
        if d.time_scale <= 0.0 {
            return Err(invalid(
                "deadlines.time_scale",
                d.time_scale.to_string(),
                "must be above 0 (1 on a vehicle)",
            ));
        }
        Ok(())
    }
}

/// Refuses a kebab-case key of the earlier format, naming the snake_case key to write.
fn refuse_old_keys(text: &str, path: &Path) -> Result<(), ConfigError> {
    // A text that is not TOML is left to the typed parse, which names the line.
    let Ok(doc) = text.parse::<toml::Table>() else {
        return Ok(());
    };
    let Some(old) = first_kebab_key(&doc) else {
        return Ok(());
    };
    let line = text
        .lines()
        .position(|l| {
            let l = l.trim_start().trim_start_matches('[');
            l.starts_with(old.as_str()) && !l.starts_with('#')
        })
        .or_else(|| text.lines().position(|l| l.contains(old.as_str())))
        .map_or(0, |i| i + 1);
    Err(ConfigError::OldKey {
        path: path.to_owned(),
        line,
        new: old.replace('-', "_"),
        old,
    })
}

fn first_kebab_key(table: &toml::Table) -> Option<String> {
    for (key, value) in table {
        if key.contains('-') {
            return Some(key.clone());
        }
        let found = match value {
            toml::Value::Table(t) => first_kebab_key(t),
            toml::Value::Array(items) => items.iter().find_map(|v| match v {
                toml::Value::Table(t) => first_kebab_key(t),
                _ => None,
            }),
            _ => None,
        };
        if found.is_some() {
            return found;
        }
    }
    None
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    // A span inside a multi-byte character counts from that character's start.
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_of_an_offset_inside_a_multibyte_character() {
        let text = "a = 1\nbé = 2\n";
        let inside_e = text.find('é').unwrap() + 1;
        assert_eq!(line_column(text, inside_e), (2, 2));
        assert_eq!(line_column(text, 1000), (3, 1));
    }

    const GOOD: &str = r#"
[pos]
control = "127.0.0.1:5601"
data = "127.0.0.1:5602"

[scanner]
control = "127.0.0.1:20002"
data = { kind = "tcp", address = "127.0.0.1:20001" }

[site]
file = "sites/demo.toml"

[output]
folder = "sessions"
calibration_file = "calibration.toml"
"#;

    #[test]
    fn minimal_config_parses_with_defaults() {
        let c = Config::parse(GOOD, Path::new("x.toml")).unwrap();
        assert_eq!(c.pos.groups, vec![1, 2, 3, 7, 10, 99]);
        assert_eq!(c.pos.data_port, PosDataPort::RealTime);
        assert!(c.gnss.is_none());
    }

    #[test]
    fn the_gnss_time_source_is_serial_or_gpsd() {
        let gpsd = format!("{GOOD}\n[gnss]\nsource = \"gpsd\"\n");
        let g = Config::parse(&gpsd, Path::new("x.toml"))
            .unwrap()
            .gnss
            .unwrap();
        assert_eq!(g.source, TimeSource::Gpsd);
        assert_eq!(g.gpsd_address.to_string(), "127.0.0.1:2947");
        let serial = format!("{GOOD}\n[gnss]\nserial = \"/dev/ttyS1\"\n");
        let g = Config::parse(&serial, Path::new("x.toml"))
            .unwrap()
            .gnss
            .unwrap();
        assert_eq!(g.source, TimeSource::Serial);
        let missing = format!("{GOOD}\n[gnss]\nbaud = 4800\n");
        let err = Config::parse(&missing, Path::new("x.toml")).unwrap_err();
        assert!(err.to_string().contains("gnss.serial"), "{err}");
        let typo = format!("{GOOD}\n[gnss]\nsource = \"gpsd-json\"\n");
        assert!(Config::parse(&typo, Path::new("x.toml")).is_err());
    }

    #[test]
    fn unknown_key_is_refused_with_its_line() {
        let text = GOOD.replace("[site]\n", "[site]\nfile_name = \"x\"\n");
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        match err {
            ConfigError::Parse { line, message, .. } => {
                assert_eq!(line, 11, "{message}");
                assert!(message.contains("file_name"), "{message}");
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn calibration_settings_out_of_range_are_refused_with_the_key() {
        for (line, key) in [
            (
                "max_unlocked_fraction = 1.5",
                "calibration.max_unlocked_fraction",
            ),
            (
                "max_unlocked_fraction = -0.1",
                "calibration.max_unlocked_fraction",
            ),
            ("threshold_db = nan", "calibration.threshold_db"),
            ("threshold_db = inf", "calibration.threshold_db"),
        ] {
            let text = format!("{GOOD}\n[calibration]\n{line}\n");
            match Config::parse(&text, Path::new("x.toml")) {
                Err(ConfigError::Invalid { key: k, .. }) => assert_eq!(k, key, "{line}"),
                other => panic!("{line}: {other:?}"),
            }
        }
    }

    #[test]
    fn out_of_range_rate_is_refused() {
        let text = GOOD.replace(
            "data = \"127.0.0.1:5602\"",
            "data = \"127.0.0.1:5602\"\nrate_hz = 30",
        );
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert!(
            matches!(
                err,
                ConfigError::Invalid {
                    key: "pos.rate_hz",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn an_old_kebab_case_key_is_refused_with_the_new_name() {
        let text = GOOD.replace("calibration_file", "calibration-file");
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert_eq!(
            err.to_string(),
            "x.toml:15: `calibration-file` is the earlier spelling of this key: write `calibration_file` (every key is snake_case)"
        );
        let text = GOOD.replace(
            "data = \"127.0.0.1:5602\"",
            "data = \"127.0.0.1:5602\"\ndata-port = \"logging\"",
        );
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert!(
            matches!(&err, ConfigError::OldKey { new, line: 5, .. } if new == "data_port"),
            "{err}"
        );
    }

    /// Settings that would leave the daemon idle for ever, with no error, are refused: a
    /// negative stop limit (never met), a group list without 1, 2, 3 or 7 (no stop declared or
    /// none calibrated).
    #[test]
    fn settings_that_would_never_let_a_stop_happen_are_refused() {
        for (table, line, key) in [
            ("stop", "speed_max_m_s = -1", "stop.speed_max_m_s"),
            ("stop", "rate_max_deg_s = -0.5", "stop.rate_max_deg_s"),
            ("stop", "settle_s = -3", "stop.settle_s"),
        ] {
            let full = "speed_max_m_s = 0.05\nrate_max_deg_s = 0.5\nsettle_s = 5\nresume_speed_m_s = 0.5\n";
            let field = line.split(' ').next().unwrap();
            let others: String = full
                .lines()
                .filter(|l| !l.starts_with(field))
                .map(|l| format!("{l}\n"))
                .collect();
            let text = format!("{GOOD}\n[{table}]\n{others}{line}\n");
            let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
            assert!(
                matches!(&err, ConfigError::Invalid { key: k, .. } if *k == key),
                "{line}: {err}"
            );
            assert!(err.to_string().contains("negative"), "{err}");
        }
        let text = GOOD.replace("[site]\n", "[site]\ngeofence_radius_m = -10\n");
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert!(err.to_string().contains("site.geofence_radius_m"), "{err}");
        for groups in ["[1, 2, 7, 10]", "[2, 3, 7]", "[1, 3, 7]", "[1, 2, 3]", "[]"] {
            let text = GOOD.replace(
                "data = \"127.0.0.1:5602\"",
                &format!("data = \"127.0.0.1:5602\"\ngroups = {groups}"),
            );
            let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
            assert!(
                matches!(
                    &err,
                    ConfigError::Invalid {
                        key: "pos.groups",
                        ..
                    }
                ),
                "{groups}: {err}"
            );
        }
        let text = GOOD.replace(
            "data = \"127.0.0.1:5602\"",
            "data = \"127.0.0.1:5602\"\ngroups = [7, 3, 2, 1]",
        );
        assert_eq!(
            Config::parse(&text, Path::new("x.toml"))
                .unwrap()
                .pos
                .groups,
            [7, 3, 2, 1]
        );
    }

    #[test]
    fn deadlines_and_links_parse_and_are_checked() {
        let text = format!("{GOOD}\n[deadlines]\nscan_margin_s = 12\ntime_scale = 8\n[links]\nbackoff_reset_after_s = 2\n");
        let c = Config::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(c.deadlines.scan_margin_s, 12.0);
        assert_eq!(c.deadlines.time_scale, 8.0);
        assert_eq!(c.links.backoff_reset_after_s, 2.0);
        let text = format!("{GOOD}\n[deadlines]\ncalibration_s = nan\n");
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert!(
            matches!(
                err,
                ConfigError::Invalid {
                    key: "deadlines.calibration_s",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn nan_thresholds_and_steps_are_refused() {
        for (key, line) in [
            ("stop.speed_max_m_s", "[stop]\nspeed_max_m_s = nan\nrate_max_deg_s = 0.5\nsettle_s = 3\nresume_speed_m_s = 0.5\n"),
            ("stop.resume_speed_m_s", "[stop]\nspeed_max_m_s = 0.05\nrate_max_deg_s = 0.5\nsettle_s = 3\nresume_speed_m_s = nan\n"),
        ] {
            let text = format!("{GOOD}\n{line}");
            let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
            assert!(matches!(&err, ConfigError::Invalid { key: k, .. } if *k == key), "{err}");
        }
        let text = GOOD.replace(
            "data = { kind = \"tcp\", address = \"127.0.0.1:20001\" }",
            "data = { kind = \"tcp\", address = \"127.0.0.1:20001\" }\npanorama = { theta_min_deg = 30.0, theta_max_deg = 130.0, theta_step_deg = nan, phi_min_deg = 0.0, phi_max_deg = 360.0, phi_step_deg = 0.1 }",
        );
        let err = Config::parse(&text, Path::new("x.toml")).unwrap_err();
        assert!(
            matches!(
                &err,
                ConfigError::Invalid {
                    key: "scanner.panorama.theta_step_deg",
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn the_datum_settings_parse_and_are_checked() {
        let c = Config::parse(GOOD, Path::new("x.toml")).unwrap();
        assert!(c.calibration.datum.estimate_horizontal);
        assert_eq!(c.calibration.datum.vertical_prior_sigma_m, 0.02);
        let text = format!(
            "{GOOD}\n[calibration.datum]\nestimate_horizontal = false\nvertical_prior_sigma_m = 0.05\n"
        );
        let d = Config::parse(&text, Path::new("x.toml"))
            .unwrap()
            .calibration
            .datum;
        assert!(!d.estimate_horizontal);
        assert_eq!(d.vertical_prior_sigma_m, 0.05);
        for (key, line) in [
            (
                "calibration.datum.vertical_prior_sigma_m",
                "[calibration.datum]\nvertical_prior_sigma_m = 0\n",
            ),
            (
                "calibration.datum.max_condition",
                "[calibration.datum]\nmax_condition = nan\n",
            ),
        ] {
            let err = Config::parse(&format!("{GOOD}\n{line}"), Path::new("x.toml")).unwrap_err();
            assert!(
                matches!(&err, ConfigError::Invalid { key: k, .. } if *k == key),
                "{err}"
            );
        }
        let typo = format!("{GOOD}\n[calibration.datum]\nvertical_prior_m = 0.05\n");
        assert!(Config::parse(&typo, Path::new("x.toml")).is_err());
    }

    #[test]
    fn panorama_shots() {
        let p = PanoramaConfig::default();
        assert_eq!(p.shots(), 12_001 * 3_334);
    }
}
