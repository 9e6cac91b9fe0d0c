//! The scenario file: site, survey, vehicle, mounting truth, scanner, POS, GNSS and faults.
//!
//! TOML, every table `deny_unknown_fields`. Site geometry is given in the **site frame `s`**:
//! the east-north-up tangent plane at the site's geodetic origin (x east, y north, z up, metres).
//! It is a rigid Cartesian frame: ECEF = origin_e + r_e_from_s * x_s exactly (no curvature model
//! is needed at a site of some tens of metres). Angles are degrees at this edge, converted to
//! radians where they are used.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Errors reading or checking a scenario.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The IO error.
        source: std::io::Error,
    },
    /// The TOML did not parse or did not match the schema.
    #[error("scenario does not parse: {0}")]
    Parse(#[from] toml::de::Error),
    /// A scan pattern the scanner's control port would refuse.
    #[error("scenario field {field}: {source}")]
    Window {
        /// Dotted field name.
        field: &'static str,
        /// Why the scanner refuses it.
        source: crate::scanner::timing::WindowError,
    },
    /// A value is outside its allowed range.
    #[error("scenario field {field}: {reason} (value {value})")]
    Invalid {
        /// Dotted field name.
        field: String,
        /// What is wrong.
        reason: &'static str,
        /// The offending value, printed.
        value: String,
    },
}

/// The whole scenario.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// Default seed of every random stream (overridden by `--seed`).
    #[serde(default)]
    pub seed: u64,
    /// GPS time at which the simulation starts.
    pub start: StartTime,
    /// The calibration site.
    pub site: Site,
    /// The total-station survey of the targets.
    pub survey: Survey,
    /// The vehicle trajectory.
    pub vehicle: Vehicle,
    /// The mounting truth (scanner in the vehicle frame).
    pub mounting: Mounting,
    /// The scanner model.
    pub scanner: Scanner,
    /// The POS LV model.
    pub pos: Pos,
    /// The GNSS time source.
    #[serde(default)]
    pub gnss: Gnss,
    /// Faults to inject (none by default).
    #[serde(default)]
    pub faults: Faults,
}

/// Start of the simulation in GPS time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StartTime {
    /// GPS week number (full, not modulo 1024).
    pub gps_week: u32,
    /// GPS seconds of week, s.
    pub sow_s: f64,
}

/// The calibration site.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Site {
    /// Geodetic latitude of the site origin, deg (WGS-84).
    pub origin_lat_deg: f64,
    /// Geodetic longitude of the site origin, deg.
    pub origin_lon_deg: f64,
    /// Ellipsoidal height of the site origin, m.
    pub origin_height_m: f64,
    /// Walls and ground: finite rectangles of ordinary (diffuse) material.
    #[serde(default, rename = "surface")]
    pub surfaces: Vec<SurfaceSpec>,
    /// The circular flat retro-reflective calibration targets.
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetSpec>,
    /// Other reflective or diffuse objects that are not calibration targets.
    #[serde(default, rename = "clutter")]
    pub clutter: Vec<ClutterSpec>,
}

/// A finite rectangle `corner + a*edge_a + b*edge_b`, `a, b` in [0, 1].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    /// Name (for the truth file and tests).
    pub name: String,
    /// One corner, site frame, m.
    pub corner_m: [f64; 3],
    /// First edge vector from the corner, site frame, m.
    pub edge_a_m: [f64; 3],
    /// Second edge vector from the corner, site frame, m (need not be orthogonal to the first
    /// in the file, but it is checked to be).
    pub edge_b_m: [f64; 3],
    /// Reflectance, dB relative to a white diffuse target (a wall is about -10 dB).
    pub reflectance_db: f64,
}

/// A circular flat retro-reflective calibration target.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Target id, as the survey names it.
    pub id: String,
    /// Radius, m.
    pub radius_m: f64,
    /// Centre, site frame, m.
    pub center_m: [f64; 3],
    /// Outward normal, site frame (normalised on load).
    pub normal: [f64; 3],
    /// Reflectance, dB (retro-reflective foil: well above 0 dB).
    #[serde(default = "default_target_reflectance_db")]
    pub reflectance_db: f64,
}

fn default_target_reflectance_db() -> f64 {
    8.0
}

/// The shape of a clutter object.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ClutterShape {
    /// A flat disc of `radius_m`.
    Disc,
    /// A flat rectangle of `size_m` = (width along `up x normal`, height along `up`).
    Rectangle,
}

/// A clutter object: a flat disc or rectangle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClutterSpec {
    /// Name.
    pub name: String,
    /// Disc or rectangle.
    pub shape: ClutterShape,
    /// Centre, site frame, m.
    pub center_m: [f64; 3],
    /// Normal, site frame.
    pub normal: [f64; 3],
    /// Radius of a disc, m.
    #[serde(default)]
    pub radius_m: Option<f64>,
    /// Width and height of a rectangle, m.
    #[serde(default)]
    pub size_m: Option<[f64; 2]>,
    /// In-plane "up" of a rectangle (projected onto the plane), site frame; default +z.
    #[serde(default)]
    pub up: Option<[f64; 3]>,
    /// Reflectance, dB.
    pub reflectance_db: f64,
}

/// The total-station survey.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Survey {
    /// Control point A (instrument station mark), site frame, m.
    pub station_m: [f64; 3],
    /// Control point B (backsight / orientation mark), site frame, m.
    pub backsight_m: [f64; 3],
    /// Instrument height above mark A, m.
    pub instrument_height_m: f64,
    /// Angle noise (1 sigma) of horizontal and zenith angles, arc seconds.
    pub angle_sigma_arcsec: f64,
    /// Distance noise (1 sigma), constant part, m.
    pub distance_sigma_m: f64,
    /// Distance noise, proportional part, ppm.
    #[serde(default)]
    pub distance_sigma_ppm: f64,
    /// Noise (1 sigma) of the GNSS-surveyed control point coordinates, m (per axis).
    #[serde(default)]
    pub control_sigma_m: f64,
}

/// The vehicle: start pose and a list of drive and stop segments.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Start position of the POS reference point, site frame, m.
    pub start_m: [f64; 3],
    /// Start heading, deg clockwise from north.
    pub start_heading_deg: f64,
    /// Constant roll of the vehicle body, deg (right side down positive).
    #[serde(default)]
    pub roll_deg: f64,
    /// Constant pitch of the vehicle body, deg (nose up positive).
    #[serde(default)]
    pub pitch_deg: f64,
    /// The segments, in order; after the last one the vehicle stays stopped.
    #[serde(rename = "segment")]
    pub segments: Vec<Segment>,
}

/// What a segment does.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SegmentKind {
    /// Drive at `speed_mps`, turning at `yaw_rate_deg_s`.
    Drive,
    /// Stand still.
    Stop,
}

/// One segment of the trajectory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Drive or stop.
    pub kind: SegmentKind,
    /// Duration, s.
    pub duration_s: f64,
    /// Speed while driving, m/s.
    #[serde(default)]
    pub speed_mps: f64,
    /// Heading rate while driving, deg/s (positive turns right).
    #[serde(default)]
    pub yaw_rate_deg_s: f64,
    /// A stop where the 3D calibration panorama is taken.
    #[serde(default)]
    pub calibration: bool,
}

/// The mounting truth: `x_v = r_v_from_l * x_l + lever_arm`, `r_v_from_l = Rz Ry Rx`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mounting {
    /// Scanner origin in the vehicle frame from the POS reference point, m.
    pub lever_arm_m: [f64; 3],
    /// Boresight angles (omega_x, omega_y, omega_z), deg.
    pub boresight_deg: [f64; 3],
}

/// The way shots and echoes are written in the RXP stream.
///
/// The default (and the shipped configs' setting) is [`ShotEncoding::Plain`]:
/// `laser_shot_2angles` 10/2 + `echo` 42/0, one packet per shot and per echo. Why, in terms of
/// `shared/reference/riegl-vz400-rxp.md`: the shot and echo packets are internal, undocumented
/// packets (§2.3); the plain forms' layouts are flat fields, while the packed forms rest on a
/// delta coding that is partly inferred (the echo delta rule is not verified, §2.3), and §8
/// recommends the plain forms for a simulator writer for that reason. What a real VZ-400 most
/// likely sends is the other one: the V-Line sample of its generation (VZ-6000, firmware of
/// December 2012, §6) holds its shots and echoes only as the `_hr` key/frame pairs 63/0, 64/0,
/// 65/0, 66/0 ([`ShotEncoding::Packed`], whose shot rule was verified on it, §2.3); no public
/// sample holds the plain forms. So `packed` is what to test the daemon with as it will meet a
/// real stream; it is not the default yet because this simulator cuts packed groups at its
/// time-step boundaries, so the packed bytes depend on how simulated time is stepped (the
/// determinism test `chunking_of_simulated_time_does_not_change_the_bytes` holds for plain
/// only).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum ShotEncoding {
    /// Unpacked `laser_shot_2angles` + `echo` packets.
    #[default]
    Plain,
    /// Delta-coded `packed_key/frame_*_hr` packets.
    Packed,
}

/// A rectangular field of view (SOCS angles), degrees.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FieldOfView {
    /// First zenith angle of a line, deg.
    pub theta_min_deg: f64,
    /// Last zenith angle of a line, deg.
    pub theta_max_deg: f64,
    /// Zenith angle step, deg.
    pub theta_step_deg: f64,
    /// First head angle, deg, in [0, 360).
    pub phi_min_deg: f64,
    /// Last head angle, deg, in `phi_min_deg ..= phi_min_deg + 360` (a window across the
    /// 0/360 deg seam ends beyond 360; the written frame angle wraps).
    pub phi_max_deg: f64,
    /// Head angle step between lines, deg.
    pub phi_step_deg: f64,
}

/// The scanner model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scanner {
    /// Measurements per second (the VZ-400 reaches 122,000/s).
    pub measurement_rate_hz: f64,
    /// Range noise (1 sigma), m.
    pub range_noise_m: f64,
    /// Angle noise (1 sigma) of both SOCS angles, deg.
    pub angle_noise_deg: f64,
    /// Full-angle beam divergence, mrad.
    pub beam_divergence_mrad: f64,
    /// Beam diameter at the exit, m.
    #[serde(default = "default_exit_diameter_m")]
    pub beam_exit_diameter_m: f64,
    /// Minimum range, m.
    #[serde(default = "default_min_range_m")]
    pub min_range_m: f64,
    /// Maximum range, m.
    #[serde(default = "default_max_range_m")]
    pub max_range_m: f64,
    /// Internal clock: seconds on the counter at the simulation start.
    pub clock_offset_s: f64,
    /// Internal clock rate error, ppm (positive: the counter runs fast).
    pub clock_drift_ppm: f64,
    /// PPS edge jitter (1 sigma) as seen by the scanner, ns.
    #[serde(default)]
    pub pps_jitter_ns: f64,
    /// Delay of a `pps_sync` packet after its edge, s.
    #[serde(default = "default_pps_report_delay_s")]
    pub pps_report_delay_s: f64,
    /// Plain or packed shots.
    #[serde(default)]
    pub shot_encoding: ShotEncoding,
    /// Zenith-angle line pattern while driving (phi_min = phi_max = the fixed head angle).
    pub line_scan: FieldOfView,
    /// The 3D panorama taken at a calibration stop.
    pub frame_scan: FieldOfView,
    /// Scanner inclination sensor noise, deg.
    #[serde(default)]
    pub inclination_noise_deg: f64,
    /// Fastest mirror line rate, lines/s (datasheet table: 120).
    #[serde(default = "default_line_rate_max_hz")]
    pub line_rate_max_hz: f64,
    /// Slowest mirror line rate, lines/s (datasheet table: 3); a zenith step that would need
    /// a slower line is refused.
    #[serde(default = "default_line_rate_min_hz")]
    pub line_rate_min_hz: f64,
    /// Fastest head (frame axis) rotation, deg/s (datasheet table: 60).
    #[serde(default = "default_head_rate_max_deg_s")]
    pub head_rate_max_deg_s: f64,
    /// Zenith angles the mirror sweeps on every line, (first, last), deg: the scanner's full
    /// vertical field of view (30..130). Windows must lie inside it.
    #[serde(default = "default_line_field_deg")]
    pub line_field_deg: [f64; 2],
    /// Finest zenith step, deg (datasheet table: 0.0024).
    #[serde(default = "default_step_min_deg")]
    pub theta_step_min_deg: f64,
    /// Coarsest zenith step, deg (datasheet table: 0.288).
    #[serde(default = "default_theta_step_max_deg")]
    pub theta_step_max_deg: f64,
    /// Finest head step between lines, deg (datasheet table: 0.0024).
    #[serde(default = "default_step_min_deg")]
    pub phi_step_min_deg: f64,
    /// Coarsest head step between lines, deg (datasheet table: 0.5).
    #[serde(default = "default_phi_step_max_deg")]
    pub phi_step_max_deg: f64,
}

fn default_line_rate_max_hz() -> f64 {
    120.0
}
fn default_line_rate_min_hz() -> f64 {
    3.0
}
fn default_head_rate_max_deg_s() -> f64 {
    60.0
}
fn default_line_field_deg() -> [f64; 2] {
    [30.0, 130.0]
}
fn default_step_min_deg() -> f64 {
    0.0024
}
fn default_theta_step_max_deg() -> f64 {
    0.288
}
fn default_phi_step_max_deg() -> f64 {
    0.5
}

fn default_exit_diameter_m() -> f64 {
    0.007
}
fn default_min_range_m() -> f64 {
    1.5
}
fn default_max_range_m() -> f64 {
    350.0
}
fn default_pps_report_delay_s() -> f64 {
    0.25
}

/// The POS LV model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Pos {
    /// Group 1 rate on the data ports, Hz (1..=200).
    pub group1_rate_hz: f64,
    /// Rate of groups 2, 3, 7, 10 on the data ports, Hz.
    #[serde(default = "one_hz")]
    pub status_rate_hz: f64,
    /// Seconds from the start until the alignment converges (full navigation).
    pub alignment_time_s: f64,
    /// Seconds from the start until time synchronisation is complete.
    #[serde(default = "default_sync_time_s")]
    pub sync_time_s: f64,
    /// Static position error (1 sigma, north/east/down), drawn once per stop, m.
    pub stop_position_sigma_m: [f64; 3],
    /// Static attitude error (1 sigma, roll/pitch/heading), drawn once per stop, deg.
    pub stop_attitude_sigma_deg: [f64; 3],
    /// White noise on every record: position (m) per axis.
    #[serde(default)]
    pub record_position_noise_m: f64,
    /// White noise on every record: attitude (deg) per axis.
    #[serde(default)]
    pub record_attitude_noise_deg: f64,
    /// Position RMS the POS reports in Group 2 (north, east, down), m.
    pub reported_position_rms_m: [f64; 3],
    /// Attitude RMS the POS reports in Group 2 (roll, pitch, heading), deg.
    pub reported_attitude_rms_deg: [f64; 3],
    /// Number of satellites reported in Group 3.
    #[serde(default = "default_satellites")]
    pub satellites: u8,
    /// Constant offset of the POS's GNSS datum against the survey's, north/east/down, m:
    /// added to every position the POS outputs (default zero).
    #[serde(default)]
    pub datum_offset_m: [f64; 3],
}

fn one_hz() -> f64 {
    1.0
}
fn default_sync_time_s() -> f64 {
    15.0
}
fn default_satellites() -> u8 {
    12
}

/// The GNSS time source (NMEA + PPS, and gpsd's JSON reports).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gnss {
    /// GPS - UTC, s.
    pub leap_seconds: i32,
    /// Delay of the NMEA sentences after the PPS edge they refer to, s.
    pub nmea_delay_s: f64,
    /// The simulated host clock's error: host clock minus GNSS UTC, s (what the daemon's
    /// gpsd time source should measure). gpsd's `PPS` clock times are the host clock at each
    /// true UTC second plus this error and the jitter.
    #[serde(default = "default_host_clock_error_s")]
    pub host_clock_error_s: f64,
    /// Standard deviation of the host time stamps of the PPS edges, s.
    #[serde(default = "default_host_pps_jitter_s")]
    pub host_pps_jitter_s: f64,
}

fn default_host_clock_error_s() -> f64 {
    4.0e-4
}

fn default_host_pps_jitter_s() -> f64 {
    2.0e-5
}

impl Default for Gnss {
    fn default() -> Self {
        Gnss {
            leap_seconds: 18,
            nmea_delay_s: 0.1,
            host_clock_error_s: default_host_clock_error_s(),
            host_pps_jitter_s: default_host_pps_jitter_s(),
        }
    }
}

/// A time window, s from the simulation start.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Start, s after the simulation start.
    pub from_s: f64,
    /// Length, s.
    pub duration_s: f64,
}

impl Window {
    /// Whether `t_s` (s after the start) lies in the window.
    pub fn contains(&self, t_s: f64) -> bool {
        t_s >= self.from_s && t_s < self.from_s + self.duration_s
    }
}

/// Fault switches. All off by default.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Faults {
    /// Probability per byte that a byte of a data stream is flipped (xor with a random non-zero).
    #[serde(default)]
    pub corrupt_byte_rate: f64,
    /// Split socket writes at random offsets.
    #[serde(default)]
    pub split_writes: bool,
    /// A stall of the data streams (nothing sent, data queued).
    #[serde(default)]
    pub stall: Option<Window>,
    /// A stall of the scanner's data stream only (the POS goes on): a scan whose scene never
    /// completes in time.
    #[serde(default)]
    pub stall_scanner: Option<Window>,
    /// Drop the scanner data connection at this fraction (0..1) of the frame scan.
    #[serde(default)]
    pub disconnect_scan_at_fraction: Option<f64>,
    /// PPS edges missing in this window.
    #[serde(default)]
    pub pps_lost: Option<Window>,
    /// The vehicle creeps during stops at this speed, m/s (along its heading).
    #[serde(default)]
    pub creep_mps: f64,
    /// Targets hidden from the scanner (still surveyed).
    #[serde(default)]
    pub occluded_targets: Vec<String>,
    /// Faults of a time window each (`[[faults.window]]`), on top of the switches above: any
    /// number of each kind, each applied only in its window.
    #[serde(default, rename = "window", skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<FaultWindow>,
}

/// The kind of a windowed fault.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// Data-stream bytes flipped at `rate` per byte.
    Corrupt,
    /// Data-port writes split at random offsets.
    Split,
    /// Every data stream stalls (nothing sent, data queued).
    Stall,
    /// The scanner's data stream stalls (the POS goes on).
    StallScanner,
    /// The scanner data connection drops at `fraction` of the first frame scan in the window.
    Disconnect,
    /// PPS edges missing.
    PpsLost,
    /// The vehicle creeps at `speed_mps` during every stop the window overlaps (the whole stop).
    Creep,
    /// `targets` hidden from the scanner (lines started in the window).
    Occlude,
}

impl FaultKind {
    /// The kind's name in files and logs (`stall_scanner`).
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Corrupt => "corrupt",
            FaultKind::Split => "split",
            FaultKind::Stall => "stall",
            FaultKind::StallScanner => "stall_scanner",
            FaultKind::Disconnect => "disconnect",
            FaultKind::PpsLost => "pps_lost",
            FaultKind::Creep => "creep",
            FaultKind::Occlude => "occlude",
        }
    }
}

/// One fault in one window of simulated time.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FaultWindow {
    /// What goes wrong.
    pub kind: FaultKind,
    /// Start, s after the simulation start.
    pub from_s: f64,
    /// Length, s.
    pub duration_s: f64,
    /// `corrupt`: probability per byte, 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// `disconnect`: fraction of the frame scan, 0..1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// `creep`: speed along the heading, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// `occlude`: the hidden targets' ids.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets: Vec<String>,
}

impl FaultWindow {
    /// A window of `kind` with no value (split, stall, stall_scanner, pps_lost).
    pub fn new(kind: FaultKind, from_s: f64, duration_s: f64) -> Self {
        FaultWindow {
            kind,
            from_s,
            duration_s,
            rate: None,
            fraction: None,
            speed_mps: None,
            targets: Vec::new(),
        }
    }

    /// The window as a [`Window`].
    pub fn window(&self) -> Window {
        Window {
            from_s: self.from_s,
            duration_s: self.duration_s,
        }
    }

    /// Whether `t_s` lies in the window.
    pub fn contains(&self, t_s: f64) -> bool {
        self.window().contains(t_s)
    }

    /// Whether the window overlaps `[t0_s, t1_s)`.
    pub fn overlaps(&self, t0_s: f64, t1_s: f64) -> bool {
        self.from_s < t1_s && t0_s < self.from_s + self.duration_s
    }
}

impl Faults {
    fn windows_of(&self, kind: FaultKind) -> impl Iterator<Item = &FaultWindow> {
        self.windows.iter().filter(move |w| w.kind == kind)
    }

    /// Byte corruption rate at `t_s`: the switch's, or the largest of the windows there.
    pub fn corrupt_rate_at(&self, t_s: f64) -> f64 {
        self.windows_of(FaultKind::Corrupt)
            .filter(|w| w.contains(t_s))
            .filter_map(|w| w.rate)
            .fold(self.corrupt_byte_rate, f64::max)
    }

    /// Whether any corruption is configured at all.
    pub fn any_corruption(&self) -> bool {
        self.corrupt_byte_rate > 0.0 || self.windows_of(FaultKind::Corrupt).next().is_some()
    }

    /// Whether data-port writes are split at `t_s`.
    pub fn split_at(&self, t_s: f64) -> bool {
        self.split_writes || self.windows_of(FaultKind::Split).any(|w| w.contains(t_s))
    }

    /// Whether writes are split at some time of the run.
    pub fn any_split(&self) -> bool {
        self.split_writes || self.windows_of(FaultKind::Split).next().is_some()
    }

    /// Whether every data stream stalls at `t_s`.
    pub fn stalled_at(&self, t_s: f64) -> bool {
        self.stall.as_ref().is_some_and(|w| w.contains(t_s))
            || self.windows_of(FaultKind::Stall).any(|w| w.contains(t_s))
    }

    /// Whether the scanner's data stream stalls at `t_s`.
    pub fn scanner_stalled_at(&self, t_s: f64) -> bool {
        self.stall_scanner.as_ref().is_some_and(|w| w.contains(t_s))
            || self
                .windows_of(FaultKind::StallScanner)
                .any(|w| w.contains(t_s))
    }

    /// The disconnect that applies at `t_s`: `(key, fraction)`, key 0 for the switch (once per
    /// run) and `1 + index` for a window (once per window).
    pub fn disconnect_at(&self, t_s: f64) -> Option<(usize, f64)> {
        self.windows
            .iter()
            .enumerate()
            .filter(|(_, w)| w.kind == FaultKind::Disconnect && w.contains(t_s))
            .find_map(|(i, w)| w.fraction.map(|f| (i + 1, f)))
            .or(self.disconnect_scan_at_fraction.map(|f| (0, f)))
    }

    /// Every window in which PPS edges are missing.
    pub fn pps_lost_windows(&self) -> Vec<Window> {
        self.pps_lost
            .iter()
            .cloned()
            .chain(self.windows_of(FaultKind::PpsLost).map(FaultWindow::window))
            .collect()
    }

    /// Creep speed of a stop over `[t0_s, t1_s)`: the switch's, or the largest of the windows
    /// overlapping it, m/s.
    pub fn creep_for_stop(&self, t0_s: f64, t1_s: f64) -> f64 {
        self.windows_of(FaultKind::Creep)
            .filter(|w| w.overlaps(t0_s, t1_s))
            .filter_map(|w| w.speed_mps)
            .fold(self.creep_mps, f64::max)
    }

    /// The targets hidden at `t_s`: the switch's and those of the windows there, sorted.
    pub fn occluded_at(&self, t_s: f64) -> Vec<String> {
        let mut ids: Vec<String> = self
            .occluded_targets
            .iter()
            .chain(
                self.windows_of(FaultKind::Occlude)
                    .filter(|w| w.contains(t_s))
                    .flat_map(|w| w.targets.iter()),
            )
            .cloned()
            .collect();
        ids.sort();
        ids.dedup();
        ids
    }

    /// Every distinct set of hidden targets of the run (the switch's alone first).
    pub fn occlusion_sets(&self) -> Vec<Vec<String>> {
        let mut sets = vec![self.occluded_at(f64::NAN)];
        for w in self.windows_of(FaultKind::Occlude) {
            let set = self.occluded_at(w.from_s);
            if !sets.contains(&set) {
                sets.push(set);
            }
        }
        sets
    }
}

impl Scenario {
    /// Parses a scenario from TOML text and checks it.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Reads and checks a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// Checks ranges and consistency.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        fn bad(field: &str, reason: &'static str, value: impl std::fmt::Debug) -> ScenarioError {
            ScenarioError::Invalid {
                field: field.to_string(),
                reason,
                value: format!("{value:?}"),
            }
        }
        let sc = &self.scanner;
        if !(sc.measurement_rate_hz > 0.0 && sc.measurement_rate_hz <= 1.2e6) {
            return Err(bad(
                "scanner.measurement_rate_hz",
                "must be in (0, 1.2e6]",
                sc.measurement_rate_hz,
            ));
        }
        for (name, fov) in [
            ("scanner.line_scan", &sc.line_scan),
            ("scanner.frame_scan", &sc.frame_scan),
        ] {
            if !(fov.theta_step_deg > 0.0 && fov.theta_max_deg >= fov.theta_min_deg) {
                return Err(bad(
                    name,
                    "theta range/step invalid",
                    (fov.theta_min_deg, fov.theta_max_deg, fov.theta_step_deg),
                ));
            }
            if !(fov.phi_step_deg > 0.0 && fov.phi_max_deg >= fov.phi_min_deg) {
                return Err(bad(
                    name,
                    "phi range/step invalid",
                    (fov.phi_min_deg, fov.phi_max_deg, fov.phi_step_deg),
                ));
            }
        }
        self.validate_mechanics()?;
        let p = &self.pos;
        if !(p.group1_rate_hz >= 1.0 && p.group1_rate_hz <= 200.0) {
            return Err(bad(
                "pos.group1_rate_hz",
                "must be in [1, 200]",
                p.group1_rate_hz,
            ));
        }
        if !(p.status_rate_hz > 0.0 && p.status_rate_hz <= p.group1_rate_hz) {
            return Err(bad(
                "pos.status_rate_hz",
                "must be in (0, group1_rate_hz]",
                p.status_rate_hz,
            ));
        }
        if p.datum_offset_m
            .iter()
            .any(|v| !v.is_finite() || v.abs() > 100.0)
        {
            return Err(bad(
                "pos.datum_offset_m",
                "must be finite and within 100 m",
                p.datum_offset_m,
            ));
        }
        if !(self.start.sow_s >= 0.0 && self.start.sow_s < 604_800.0) {
            return Err(bad(
                "start.sow_s",
                "must be in [0, 604800)",
                self.start.sow_s,
            ));
        }
        for s in &self.vehicle.segments {
            if s.duration_s.is_nan() || s.duration_s <= 0.0 {
                return Err(bad(
                    "vehicle.segment.duration_s",
                    "must be > 0",
                    s.duration_s,
                ));
            }
        }
        for t in &self.site.targets {
            if t.radius_m.is_nan() || t.radius_m <= 0.0 {
                return Err(bad(
                    "site.target.radius_m",
                    "must be > 0",
                    (&t.id, t.radius_m),
                ));
            }
        }
        for s in &self.site.surfaces {
            let a = s.edge_a_m;
            let b = s.edge_b_m;
            let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            let nb = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
            if na == 0.0 || nb == 0.0 || (dot / (na * nb)).abs() > 1e-9 {
                return Err(bad(
                    "site.surface",
                    "edges must be non-zero and orthogonal",
                    &s.name,
                ));
            }
        }
        for c in &self.site.clutter {
            match c.shape {
                ClutterShape::Disc if c.radius_m.is_none_or(|r| r <= 0.0) => {
                    return Err(bad(
                        "site.clutter.radius_m",
                        "a disc needs radius_m > 0",
                        &c.name,
                    ));
                }
                ClutterShape::Rectangle if c.size_m.is_none_or(|s| s[0] <= 0.0 || s[1] <= 0.0) => {
                    return Err(bad(
                        "site.clutter.size_m",
                        "a rectangle needs size_m > 0",
                        &c.name,
                    ));
                }
                _ => {}
            }
        }
        let f = &self.faults;
        if !(0.0..=1.0).contains(&f.corrupt_byte_rate) {
            return Err(bad(
                "faults.corrupt_byte_rate",
                "must be in [0, 1]",
                f.corrupt_byte_rate,
            ));
        }
        if let Some(x) = f.disconnect_scan_at_fraction {
            if !(0.0..1.0).contains(&x) {
                return Err(bad(
                    "faults.disconnect_scan_at_fraction",
                    "must be in [0, 1)",
                    x,
                ));
            }
        }
        for id in &f.occluded_targets {
            if !self.site.targets.iter().any(|t| &t.id == id) {
                return Err(bad("faults.occluded_targets", "no such target", id));
            }
        }
        for w in &f.windows {
            self.validate_fault_window(w)?;
        }
        Ok(())
    }

    fn validate_fault_window(&self, w: &FaultWindow) -> Result<(), ScenarioError> {
        let bad = |field: &str, reason: &'static str, value: String| ScenarioError::Invalid {
            field: format!("faults.window.{field}"),
            reason,
            value,
        };
        if !(w.from_s.is_finite() && w.duration_s.is_finite() && w.duration_s > 0.0) {
            return Err(bad(
                "duration_s",
                "a window needs a finite start and a positive length",
                format!("{} + {}", w.from_s, w.duration_s),
            ));
        }
        let need = |v: Option<f64>, field: &str, ok: fn(f64) -> bool, reason: &'static str| match v
        {
            Some(x) if ok(x) => Ok(()),
            Some(x) => Err(bad(field, reason, x.to_string())),
            None => Err(bad(field, reason, "missing".into())),
        };
        match w.kind {
            FaultKind::Corrupt => need(
                w.rate,
                "rate",
                |x| (0.0..=1.0).contains(&x),
                "corrupt needs a rate in [0, 1]",
            ),
            FaultKind::Disconnect => need(
                w.fraction,
                "fraction",
                |x| (0.0..1.0).contains(&x),
                "disconnect needs a fraction in [0, 1)",
            ),
            FaultKind::Creep => need(
                w.speed_mps,
                "speed_mps",
                |x| x.is_finite() && x >= 0.0,
                "creep needs a speed >= 0 m/s",
            ),
            FaultKind::Occlude => {
                if w.targets.is_empty() {
                    return Err(bad("targets", "occlude needs target ids", String::new()));
                }
                match w
                    .targets
                    .iter()
                    .find(|id| !self.site.targets.iter().any(|t| &t.id == *id))
                {
                    Some(id) => Err(bad("targets", "no such target", id.clone())),
                    None => Ok(()),
                }
            }
            FaultKind::Split | FaultKind::Stall | FaultKind::StallScanner | FaultKind::PpsLost => {
                Ok(())
            }
        }
    }

    /// Checks the scanner's mechanical limits, and the frame scan against them (the control
    /// port would refuse it otherwise).
    fn validate_mechanics(&self) -> Result<(), ScenarioError> {
        let sc = &self.scanner;
        let invalid = |field: &str, reason: &'static str, value: String| ScenarioError::Invalid {
            field: field.to_string(),
            reason,
            value,
        };
        let positive = [
            ("scanner.line_rate_min_hz", sc.line_rate_min_hz),
            ("scanner.head_rate_max_deg_s", sc.head_rate_max_deg_s),
            ("scanner.theta_step_min_deg", sc.theta_step_min_deg),
            ("scanner.phi_step_min_deg", sc.phi_step_min_deg),
        ];
        for (field, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(field, "must be a positive number", v.to_string()));
            }
        }
        let ordered = [
            (
                "scanner.line_rate_max_hz",
                sc.line_rate_min_hz,
                sc.line_rate_max_hz,
            ),
            (
                "scanner.theta_step_max_deg",
                sc.theta_step_min_deg,
                sc.theta_step_max_deg,
            ),
            (
                "scanner.phi_step_max_deg",
                sc.phi_step_min_deg,
                sc.phi_step_max_deg,
            ),
        ];
        for (field, lo, hi) in ordered {
            if !(hi >= lo && hi.is_finite()) {
                return Err(invalid(
                    field,
                    "must be a number at least the matching minimum",
                    hi.to_string(),
                ));
            }
        }
        let [a, b] = sc.line_field_deg;
        if !(0.0..=180.0).contains(&a) || !(0.0..=180.0).contains(&b) || b <= a {
            return Err(invalid(
                "scanner.line_field_deg",
                "must be increasing zenith angles within 0..180 deg",
                format!("{a}, {b}"),
            ));
        }
        let m = crate::scanner::ScanMechanics::from_scanner(sc);
        m.check_window(0.0, &sc.frame_scan)
            .map_err(|e| ScenarioError::Window {
                field: "scanner.frame_scan",
                source: e,
            })?;
        Ok(())
    }

    /// Total scheduled length of the trajectory, s.
    pub fn trajectory_duration_s(&self) -> f64 {
        self.vehicle.segments.iter().map(|s| s.duration_s).sum()
    }
}
