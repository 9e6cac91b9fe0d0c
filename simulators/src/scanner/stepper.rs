//! The VZ-400 world stepper: the RXP byte stream as a pure function of simulated time.
//!
//! Geometry written to the stream: `line_angle` is the SOCS zenith angle theta and
//! `frame_angle` the SOCS azimuth phi, in LSB of `units.line_circle_count` /
//! `frame_circle_count` per revolution (a mirror-free virtual geometry, no `device_geometry`
//! packet), so that `x_l = range * (sin theta cos phi, sin theta sin phi, cos theta)`.
//! The beam direction actually cast is the written (quantised) angles plus angle noise.
//!
//! Order of a measurement: `meas_start`, 1 Hz `pps_sync_ext` + `pps_sync` (their edge plus
//! `pps_report_delay_s`), 1 Hz `void_data` + `hk_incl` + `hk_gps_ts_status`, 2 Hz
//! `inclination`, and per line `line_start_up`, shots and echoes, `line_stop`; a frame scan is
//! wrapped in `frame_start_up` / `frame_stop`; `meas_stop` at the end.
//!
//! Timing (see [`super::timing`]): a measurement first turns the head from where it is to its
//! first line's angle at the head's fastest rate (no shots; PPS and housekeeping go on), then
//! runs lines of [`super::timing::ScanMechanics::line_s`] each, line `j` starting at
//! `t_command + slew + j * line_s`, the shot at zenith angle theta fired
//! [`super::timing::ScanMechanics::shot_offset_s`] after its line's start. A frame ends at
//! the end of its last line; the head stays on that line's angle. Every event's time is a
//! function of the command time and the pattern only, so how simulated time is stepped does
//! not change the (plain) bytes.

use super::clock::{time_unit_hi_prec_s, ScannerClock, TIME_UNIT_S};
use super::timing::{count, ScanMechanics, WindowError, WindowTiming};
use crate::raycast::{Beam, Candidates, Caster};
use crate::rng;
use crate::scenario::{FieldOfView, Scenario, ShotEncoding, Window};
use crate::trajectory::{MountingTruth, Trajectory};
use crate::world::World;
use bytes::BytesMut;
use nalgebra::{Matrix3, Vector3};
use onesite_rxp::packet::{
    BeamGeometry, Extents, HkGpsTsStatus, HkIncl, Inclination, PpsSource, PpsSync, PpsUtc,
    RangeFinderProgram, RawEcho, ScanRectFov, ShotValues, Units,
};
use onesite_rxp::{packet::Header, PacketId, RxpWriter};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::TAU;

/// Range LSB, m.
pub const RANGE_UNIT_M: f32 = 0.000_25;
/// Line-angle LSB per revolution.
pub const LINE_CIRCLE_COUNT: u32 = 2_304_000;
/// Frame-angle LSB per revolution.
pub const FRAME_CIRCLE_COUNT: u32 = 1_382_400;
/// Amplitude / reflectance LSB, dB.
pub const AMPLITUDE_UNIT_DB: f32 = 0.01;
/// Amplitude (dB over the detection limit) of a 0 dB target at 1 m; falls 20 dB per decade.
pub const AMPLITUDE_AT_1M_DB: f64 = 40.0;

/// What the scanner is doing.
#[derive(Debug, Clone, PartialEq)]
enum Mode {
    Idle,
    /// 2D line scanning at a fixed head angle.
    Lines,
    /// A 3D frame scan, then back to `after`.
    Frame {
        lines: u32,
        after_lines: bool,
    },
}

/// Counters of what the stepper has produced.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScannerStats {
    /// Laser shots.
    pub shots: u64,
    /// Echoes.
    pub echoes: u64,
    /// Scan lines completed.
    pub lines: u64,
    /// Frame scans completed.
    pub frames: u64,
    /// PPS pairings written.
    pub pps: u64,
}

/// The schedule of the running measurement (times in s after the simulation start).
struct Run {
    /// Head angle at the command, deg (any real; read modulo a revolution).
    slew_from_deg: f64,
    /// Signed head rotation to the first line, deg (the shorter way round).
    slew_delta_deg: f64,
    /// Command time.
    t_command_s: f64,
    /// Start of line 0 (the end of the slew).
    t_lines_s: f64,
    /// Length of one line.
    line_s: f64,
    /// The window's zenith angles, LSB.
    theta_raw: Vec<i64>,
    /// Their firing times after the line's start.
    offsets_s: Vec<f64>,
    /// Index of the current (or next) line.
    line: u32,
    /// Index of the next shot in the current line.
    next_shot: usize,
}

impl Run {
    fn line_start_s(&self, j: u32) -> f64 {
        self.t_lines_s + f64::from(j) * self.line_s
    }

    /// Time of the next event: the next line's start, or the current line's next shot.
    fn next_event_s(&self, in_line: bool) -> f64 {
        let t0 = self.line_start_s(self.line);
        if in_line {
            t0 + self.offsets_s[self.next_shot]
        } else {
            t0
        }
    }
}

struct LineState {
    phi_raw: i64,
    /// Index of the world (occlusion set) the caster was built on.
    world: usize,
    caster: Caster,
    cands: Candidates,
    origin_s: Vector3<f64>,
    r_s_from_l: Matrix3<f64>,
    moving: bool,
}

/// The scanner stepper.
pub struct ScannerSim {
    world: World,
    /// The world of each distinct set of hidden targets of the faults (the first is `world`'s),
    /// with the set.
    worlds: Vec<(Vec<String>, World)>,
    faults: crate::scenario::Faults,
    traj: Trajectory,
    mount: MountingTruth,
    clock: ScannerClock,
    noise: ChaCha8Rng,
    beam: Beam,
    mech: ScanMechanics,
    range_noise_m: f64,
    angle_noise_rad: f64,
    incl_noise_deg: f64,
    min_range_m: f64,
    max_range_m: f64,
    pps_delay_s: f64,
    pps_lost: Vec<Window>,
    encoding: ShotEncoding,
    line_fov: FieldOfView,
    fov: FieldOfView,
    start_week: u32,
    start_sow_s: f64,
    leap_s: i32,
    writer: RxpWriter,
    mode: Mode,
    /// Simulated time reached, s after the start.
    t_s: f64,
    /// The running measurement's schedule (`None` when idle).
    run: Option<Run>,
    /// Head angle while idle, deg in [0, 360).
    head_rest_deg: f64,
    /// Inside a line (between its `line_start_up` and `line_stop`).
    in_line: bool,
    /// The current or last line (its caster is reused while the scanner stands still).
    line: Option<LineState>,
    next_pps_edge: i64,
    next_hk_s: f64,
    next_incl_s: f64,
    last_pps_systime: u32,
    last_pps_edge_s: Option<f64>,
    stats: ScannerStats,
    shots_buf: Vec<ShotValues>,
    echoes_buf: Vec<RawEcho>,
}

fn raw_angle(rad: f64, count: u32) -> i64 {
    (rad.rem_euclid(TAU) / TAU * f64::from(count)).round() as i64 % i64::from(count)
}

fn fov_counts(f: &FieldOfView) -> (u32, u32) {
    (
        count(f.theta_min_deg, f.theta_max_deg, f.theta_step_deg),
        count(f.phi_min_deg, f.phi_max_deg, f.phi_step_deg),
    )
}

/// Number of shots of one pass over `fov` (lines x shots per line).
pub fn shots_in_fov(fov: &FieldOfView) -> u64 {
    let (a, b) = fov_counts(fov);
    u64::from(a) * u64::from(b)
}

impl ScannerSim {
    /// A stepper for a (validated) scenario and seed, idle at time 0.
    pub fn new(sc: &Scenario, seed: u64) -> Self {
        let s = &sc.scanner;
        ScannerSim {
            world: World::from_scenario(sc),
            worlds: sc
                .faults
                .occlusion_sets()
                .into_iter()
                .map(|set| {
                    let w = World::with_occluded(sc, &set);
                    (set, w)
                })
                .collect(),
            faults: sc.faults.clone(),
            traj: Trajectory::from_scenario(sc),
            mount: MountingTruth::from_scenario(sc),
            clock: ScannerClock::new(s.clock_offset_s, s.clock_drift_ppm, s.pps_jitter_ns, seed),
            noise: rng::stream(seed, "scanner.noise"),
            beam: Beam {
                exit_radius_m: s.beam_exit_diameter_m / 2.0,
                half_divergence_rad: s.beam_divergence_mrad * 1e-3 / 2.0,
            },
            mech: ScanMechanics::from_scanner(s),
            range_noise_m: s.range_noise_m,
            angle_noise_rad: s.angle_noise_deg.to_radians(),
            incl_noise_deg: s.inclination_noise_deg,
            min_range_m: s.min_range_m,
            max_range_m: s.max_range_m,
            pps_delay_s: s.pps_report_delay_s,
            pps_lost: sc.faults.pps_lost_windows(),
            encoding: s.shot_encoding,
            line_fov: s.line_scan.clone(),
            fov: s.line_scan.clone(),
            start_week: sc.start.gps_week,
            start_sow_s: sc.start.sow_s,
            leap_s: sc.gnss.leap_seconds,
            writer: RxpWriter::with_capacity(1 << 16),
            mode: Mode::Idle,
            t_s: 0.0,
            run: None,
            head_rest_deg: s.line_scan.phi_min_deg.rem_euclid(360.0),
            in_line: false,
            line: None,
            next_pps_edge: 0,
            next_hk_s: 0.0,
            next_incl_s: 0.0,
            last_pps_systime: 0,
            last_pps_edge_s: None,
            stats: ScannerStats::default(),
            shots_buf: Vec::with_capacity(4096),
            echoes_buf: Vec::with_capacity(4096),
        }
    }

    /// Simulated time reached, s after the start.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Counters.
    pub fn stats(&self) -> ScannerStats {
        self.stats
    }

    /// The short-id table of the header.
    pub fn id_table() -> Vec<PacketId> {
        vec![
            PacketId::LASER_SHOT_2ANGLES_HR,
            PacketId::ECHO,
            PacketId::PACKED_KEY_SHOT_HR,
            PacketId::PACKED_FRAME_SHOT_HR,
            PacketId::PACKED_KEY_ECHO_HR,
            PacketId::PACKED_FRAME_ECHO_HR,
            PacketId::PPS_SYNC_EXT,
            PacketId::PPS_SYNC,
            PacketId::LINE_START_UP,
            PacketId::LINE_STOP,
            PacketId::FRAME_START_UP,
            PacketId::FRAME_STOP,
            PacketId::INCLINATION,
            PacketId::HK_INCL,
            PacketId::HK_GPS_TS_STATUS,
        ]
    }

    /// The bytes a client receives first on (re)connection: preamble, `header` with its id
    /// table, `units_2`, `scan_rect_fov_1`, `beam_geometry`, `extents`, `range_finder_program`.
    pub fn stream_header(&self) -> BytesMut {
        let mut w = RxpWriter::new();
        w.preamble();
        w.header(&Header {
            type_id: "VZ-400".into(),
            build: "onesite-sim".into(),
            serial: "S9999400".into(),
            id_table: Self::id_table(),
        });
        w.write(&Units {
            level: 2,
            range_unit_m: RANGE_UNIT_M,
            line_circle_count: LINE_CIRCLE_COUNT,
            frame_circle_count: FRAME_CIRCLE_COUNT,
            time_unit_s: TIME_UNIT_S,
            amplitude_unit_db: Some(AMPLITUDE_UNIT_DB),
            time_unit_hi_prec_s: Some(time_unit_hi_prec_s()),
            ..Default::default()
        });
        w.write(&self.fov_packet());
        w.write(&BeamGeometry {
            beam_exit_diameter_m: (self.beam.exit_radius_m * 2.0) as f32,
            beam_divergence_rad: (self.beam.half_divergence_rad * 2.0) as f32,
            ..Default::default()
        });
        w.write(&Extents {
            range_min_m: self.min_range_m as f32,
            range_max_m: self.max_range_m as f32,
            ..Default::default()
        });
        w.write(&RangeFinderProgram {
            meas_prog: 1,
            name: None,
        });
        w.take()
    }

    fn fov_packet(&self) -> ScanRectFov {
        let f = &self.fov;
        ScanRectFov {
            theta_min_deg: f.theta_min_deg as f32,
            theta_max_deg: f.theta_max_deg as f32,
            theta_incr_deg: f.theta_step_deg as f32,
            phi_min_deg: f.phi_min_deg as f32,
            phi_max_deg: f.phi_max_deg as f32,
            phi_incr_deg: f.phi_step_deg as f32,
            line_scan_mode: Some(0),
        }
    }

    /// Sets the 2D line pattern used by the next [`ScannerSim::start_line_scanning`] (phi_min is
    /// the fixed head angle).
    pub fn set_line_pattern(&mut self, fov: FieldOfView) {
        self.line_fov = fov;
    }

    /// The current pattern (the line pattern or the commanded frame).
    pub fn current_fov(&self) -> &FieldOfView {
        &self.fov
    }

    /// Whether a measurement (line or frame scanning) is running.
    pub fn is_measuring(&self) -> bool {
        self.mode != Mode::Idle
    }

    /// Progress of a running frame scan, 0..1 of its lines' time (`None` when no frame scan
    /// runs; 0 during the head's slew to the first line).
    pub fn frame_progress(&self) -> Option<f64> {
        match (&self.mode, &self.run) {
            (Mode::Frame { lines, .. }, Some(r)) => {
                let total = f64::from(*lines) * r.line_s;
                let done = self.t_s - r.t_lines_s;
                Some(if total > 0.0 {
                    (done / total).clamp(0.0, 1.0)
                } else {
                    0.0
                })
            }
            _ => None,
        }
    }

    /// The scanner's limits (from the scenario).
    pub fn mechanics(&self) -> &ScanMechanics {
        &self.mech
    }

    /// The head (frame axis) angle at the simulated time reached, deg in [0, 360): where the
    /// head rests between measurements, moves during a slew, and the current line's angle.
    pub fn head_angle_deg(&self) -> f64 {
        self.head_at_deg(self.t_s).rem_euclid(360.0)
    }

    /// The head angle at `t_s` (not reduced modulo a revolution), deg.
    fn head_at_deg(&self, t_s: f64) -> f64 {
        let Some(r) = &self.run else {
            return self.head_rest_deg;
        };
        if t_s < r.t_lines_s {
            let moved = (t_s - r.t_command_s).max(0.0) * self.mech.head_rate_max_deg_s;
            return r.slew_from_deg + r.slew_delta_deg.signum() * moved.min(r.slew_delta_deg.abs());
        }
        self.line_phi_deg(r.line.min(self.last_line()))
    }

    /// Index of the last line of the running frame (0 for line scanning).
    fn last_line(&self) -> u32 {
        match self.mode {
            Mode::Frame { lines, .. } => lines.saturating_sub(1),
            _ => 0,
        }
    }

    /// The head angle of line `j` of the current pattern, deg (line scanning: the fixed angle).
    fn line_phi_deg(&self, j: u32) -> f64 {
        let f = &self.fov;
        match self.mode {
            Mode::Frame { .. } => f.phi_min_deg + f64::from(j) * f.phi_step_deg,
            _ => f.phi_min_deg,
        }
    }

    /// The timing a frame scan of `fov` would have if commanded now, or why the control port
    /// refuses it.
    pub fn check_frame(&self, fov: &FieldOfView) -> Result<WindowTiming, WindowError> {
        self.mech.check_window(self.head_angle_deg(), fov)
    }

    fn begin_measurement(&mut self) -> WindowTiming {
        self.writer.marker(PacketId::MEAS_START);
        let from = self.head_angle_deg();
        let f = &self.fov;
        let phi_step = if matches!(self.mode, Mode::Frame { .. }) {
            f.phi_step_deg
        } else {
            0.0
        };
        let mut timing = self.mech.frame_timing(from, f);
        if phi_step == 0.0 {
            (timing.line_s, timing.limit) = self.mech.line_s(f.theta_step_deg, 0.0);
        }
        let (n_theta, _) = fov_counts(f);
        let thetas = (0..n_theta).map(|i| f.theta_min_deg + f64::from(i) * f.theta_step_deg);
        let theta_raw = thetas
            .clone()
            .map(|th| raw_angle(th.to_radians(), LINE_CIRCLE_COUNT))
            .collect();
        let offsets_s = thetas
            .map(|th| self.mech.shot_offset_s(th, timing.line_s))
            .collect();
        self.run = Some(Run {
            slew_from_deg: from,
            slew_delta_deg: ScanMechanics::slew_delta_deg(from, f.phi_min_deg),
            t_command_s: self.t_s,
            t_lines_s: self.t_s + timing.slew_s,
            line_s: timing.line_s,
            theta_raw,
            offsets_s,
            line: 0,
            next_shot: 0,
        });
        self.in_line = false;
        timing
    }

    /// Starts 2D line scanning at the configured head angle (from the current time, after the
    /// head's slew to it).
    pub fn start_line_scanning(&mut self) {
        self.finish_current();
        self.fov = self.line_fov.clone();
        self.mode = Mode::Lines;
        self.begin_measurement();
    }

    /// Starts a 3D frame scan of `fov` (from the current time: the head's slew to
    /// `phi_min_deg`, then the lines) and returns its timing; when it completes the scanner
    /// returns to line scanning if it was line scanning, else it stops. The pattern is not
    /// checked against the limits here ([`ScannerSim::check_frame`] does, the control port
    /// refuses what fails).
    pub fn start_frame_scan(&mut self, fov: FieldOfView) -> WindowTiming {
        let after_lines = self.mode == Mode::Lines;
        self.finish_current();
        self.fov = fov;
        let (_, lines) = fov_counts(&self.fov);
        self.mode = Mode::Frame { lines, after_lines };
        let timing = self.begin_measurement();
        self.writer.marker(PacketId::FRAME_START_UP);
        timing
    }

    /// Stops any measurement (`meas_stop`); the head stays where it is.
    pub fn stop(&mut self) {
        self.finish_current();
    }

    fn finish_current(&mut self) {
        if self.mode == Mode::Idle {
            return;
        }
        self.flush_shots();
        if self.in_line {
            self.writer.marker(PacketId::LINE_STOP);
            self.in_line = false;
        }
        if matches!(self.mode, Mode::Frame { .. }) {
            self.writer.marker(PacketId::FRAME_STOP);
        }
        self.writer.marker(PacketId::MEAS_STOP);
        self.end_run();
    }

    /// Leaves the head where it is and the scanner idle.
    fn end_run(&mut self) {
        self.head_rest_deg = self.head_angle_deg();
        self.run = None;
        self.mode = Mode::Idle;
    }

    fn gps_sow_at(&self, t_s: f64) -> (u32, f64) {
        let sow = self.start_sow_s + t_s;
        let weeks = (sow / 604_800.0).floor();
        (self.start_week + weeks as u32, sow - weeks * 604_800.0)
    }

    /// Advances simulated time to `t_end_s` (s after the start) and returns the bytes produced
    /// in between, in stream order.
    pub fn advance_to(&mut self, t_end_s: f64) -> BytesMut {
        while self.t_s < t_end_s {
            let pps_report_s = self.next_pps_edge as f64 + self.pps_delay_s;
            let aux = pps_report_s.min(self.next_hk_s).min(self.next_incl_s);
            let limit = aux.min(t_end_s);
            if self.next_scan_event_s().is_some_and(|t| t < limit) {
                self.scan_until(limit);
                continue;
            }
            if aux >= t_end_s {
                break;
            }
            self.t_s = aux;
            self.flush_shots();
            if aux == pps_report_s {
                self.emit_pps();
            } else if aux == self.next_hk_s {
                self.emit_hk();
            } else {
                self.emit_inclination();
            }
        }
        self.flush_shots();
        self.t_s = self.t_s.max(t_end_s);
        self.writer.take()
    }

    fn emit_pps(&mut self) {
        let edge = self.next_pps_edge;
        self.next_pps_edge += 1;
        let edge_s = edge as f64;
        let systime = self.clock.latch_pps(edge_s);
        if self.pps_lost.iter().any(|w| w.contains(edge_s)) {
            return;
        }
        let (_, sow) = self.gps_sow_at(edge_s);
        let pps_ms = (sow * 1000.0).round() as u64;
        let utc = self.utc_fields(edge_s);
        for source in [PpsSource::PpsSyncExt, PpsSource::PpsSync] {
            self.writer.write(&PpsSync {
                source,
                systime: u64::from(systime),
                pps: pps_ms,
                utc: source.is_ext().then_some(utc),
                stream_offset: 0,
            });
        }
        self.last_pps_systime = systime;
        self.last_pps_edge_s = Some(edge_s);
        self.stats.pps += 1;
    }

    fn utc_fields(&self, t_s: f64) -> PpsUtc {
        // civil date of the UTC instant (GPS epoch 1980-01-06, leap seconds subtracted)
        let (week, sow) = self.gps_sow_at(t_s);
        let total = i64::from(week) * 604_800 + sow.round() as i64 - i64::from(self.leap_s);
        let days = total.div_euclid(86_400) + 2_444_245; // Julian day number of 1980-01-06 = 2444245
        let secs = total.rem_euclid(86_400);
        let (y, m, d) = civil_from_jdn(days);
        PpsUtc {
            year: y as u16,
            month: m as u8,
            day: d as u8,
            hour: (secs / 3600) as u8,
            minute: (secs / 60 % 60) as u8,
            second: (secs % 60) as u8,
            flags: PpsUtc::TOW_VALID | PpsUtc::WEEK_VALID | PpsUtc::LEAP_SECONDS_KNOWN,
        }
    }

    fn scanner_pose(&self, t_s: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.mount.scanner_pose(&self.traj.state_at(t_s))
    }

    fn noise(&mut self) -> f64 {
        StandardNormal.sample(&mut self.noise)
    }

    fn emit_hk(&mut self) {
        let t = self.next_hk_s;
        self.next_hk_s += 1.0;
        let (origin_s, r_s_from_l) = self.scanner_pose(t);
        // gravity (site -z) in the scanner frame; the level sensor reads its tilt [sign INFERRED]
        let g_l = r_s_from_l.transpose() * Vector3::new(0.0, 0.0, -1.0);
        let roll = g_l.y.atan2(-g_l.z).to_degrees() + self.incl_noise_deg * self.noise();
        let pitch = (-g_l.x).atan2(-g_l.z).to_degrees() + self.incl_noise_deg * self.noise();
        self.writer.marker(PacketId::VOID_DATA);
        self.writer.write(&HkIncl {
            roll_mdeg: (roll * 1000.0).round().clamp(-32768.0, 32767.0) as i16,
            pitch_mdeg: (pitch * 1000.0).round().clamp(-32768.0, 32767.0) as i16,
            ..Default::default()
        });
        let e_ecef = self.world.site.ecef_of_enu(&origin_s);
        let g = e_ecef.to_geodetic();
        let e = e_ecef.0;
        let locked = self.last_pps_edge_s.is_some_and(|s| t - s < 1.5);
        let (_, sow) = self.gps_sow_at(t.floor());
        self.writer.write(&HkGpsTsStatus {
            tow_ms: (sow * 1000.0).round() as u32,
            ecef_x_cm: (e.x * 100.0).round() as i32,
            ecef_y_cm: (e.y * 100.0).round() as i32,
            ecef_z_cm: (e.z * 100.0).round() as i32,
            pos_acc_cm: 300,
            longitude_1e7_deg: (g.lon_rad.to_degrees() * 1e7).round() as i32,
            latitude_1e7_deg: (g.lat_rad.to_degrees() * 1e7).round() as i32,
            hgt_ell_mm: (g.h_m * 1000.0).round() as i32,
            hgt_sea_mm: ((g.h_m - 45.0) * 1000.0).round() as i32,
            hor_acc_mm: 2000,
            vert_acc_mm: 3000,
            status1: 3,
            status2: 0x0F,
            status3: 0,
            leap_sec: self.leap_s as i8,
            systime: self.last_pps_systime,
            sync_status: if locked {
                0x83
            } else if self.last_pps_edge_s.is_some() {
                0x81
            } else {
                0x80
            },
        });
    }

    fn emit_inclination(&mut self) {
        let t = self.next_incl_s;
        self.next_incl_s += 0.5;
        if self.mode == Mode::Idle {
            return;
        }
        let phi_raw = raw_angle(self.head_at_deg(t).to_radians(), FRAME_CIRCLE_COUNT);
        let n1 = self.noise();
        let n2 = self.noise();
        self.writer.write(&Inclination {
            systime: self.clock.systime32(t),
            frame_angle: phi_raw as u32,
            adc1: (32768.0 + 50.0 * n1).round() as u16,
            adc2: (32768.0 + 50.0 * n2).round() as u16,
        });
    }

    /// Time of the next line start, shot or frame end of the running measurement.
    fn next_scan_event_s(&self) -> Option<f64> {
        self.run.as_ref().map(|r| r.next_event_s(self.in_line))
    }

    /// Index in `worlds` of the world with the targets hidden at `t_s`.
    fn world_at(&self, t_s: f64) -> usize {
        if self.worlds.len() == 1 {
            return 0;
        }
        let set = self.faults.occluded_at(t_s);
        self.worlds.iter().position(|(s, _)| *s == set).unwrap_or(0)
    }

    fn begin_line(&mut self, phi_deg: f64, t_s: f64) {
        let phi_raw = raw_angle(phi_deg.to_radians(), FRAME_CIRCLE_COUNT);
        let st = self.traj.state_at(t_s);
        let moving = st.velocity_s.norm() > 0.0 || st.yaw_rate_rad_s != 0.0;
        let (origin_s, r_s_from_l) = self.mount.scanner_pose(&st);
        let world = self.world_at(t_s);
        let reuse = self.line.take().filter(|l| {
            !moving && !l.moving && l.world == world && (l.origin_s - origin_s).norm() < 1e-9
        });
        let caster = match reuse {
            Some(l) => l.caster,
            None => Caster::new(&self.worlds[world].1, &origin_s, self.beam),
        };
        let phi = phi_raw as f64 / f64::from(FRAME_CIRCLE_COUNT) * TAU;
        let cands = if moving {
            caster.all_candidates().clone()
        } else {
            caster.line_candidates(&(r_s_from_l * Vector3::new(-phi.sin(), phi.cos(), 0.0)))
        };
        self.writer.marker(PacketId::LINE_START_UP);
        self.in_line = true;
        self.line = Some(LineState {
            phi_raw,
            world,
            caster,
            cands,
            origin_s,
            r_s_from_l,
            moving,
        });
    }

    /// Produces the line starts, shots, line stops and the frame's end with times before
    /// `limit_s`.
    fn scan_until(&mut self, limit_s: f64) {
        while let Some(t) = self.next_scan_event_s() {
            if t >= limit_s {
                return;
            }
            self.t_s = t;
            let Some(run) = self.run.as_ref() else {
                return;
            };
            let line = run.line;
            if !self.in_line {
                if let Mode::Frame { lines, after_lines } = self.mode {
                    if line >= lines {
                        self.flush_shots();
                        self.writer.marker(PacketId::FRAME_STOP);
                        self.writer.marker(PacketId::MEAS_STOP);
                        self.stats.frames += 1;
                        self.end_run();
                        if after_lines {
                            self.start_line_scanning();
                        }
                        continue;
                    }
                }
                // Line scanning keeps the previous line's caster (the pose permitting).
                let phi = self.line_phi_deg(line);
                self.begin_line(phi, t);
                continue;
            }
            self.one_shot(t);
            let Some(run) = self.run.as_mut() else {
                return;
            };
            run.next_shot += 1;
            if run.next_shot >= run.theta_raw.len() {
                run.next_shot = 0;
                run.line += 1;
                self.flush_shots();
                self.writer.marker(PacketId::LINE_STOP);
                self.stats.lines += 1;
                self.in_line = false;
            }
        }
    }

    fn one_shot(&mut self, t_s: f64) {
        let n_th = self.noise() * self.angle_noise_rad;
        let n_ph = self.noise() * self.angle_noise_rad;
        let Some(theta_raw) = self.run.as_ref().map(|r| r.theta_raw[r.next_shot]) else {
            return;
        };
        let Some(line) = self.line.as_mut() else {
            return;
        };
        let theta = theta_raw as f64 / f64::from(LINE_CIRCLE_COUNT) * TAU + n_th;
        let phi = line.phi_raw as f64 / f64::from(FRAME_CIRCLE_COUNT) * TAU + n_ph;
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let d_l = Vector3::new(st * cp, st * sp, ct);
        let returns = if line.moving {
            let (o, r) = self.mount.scanner_pose(&self.traj.state_at(t_s));
            line.caster
                .cast_from_offset(&(o - line.origin_s), &(r * d_l))
        } else {
            line.caster.cast_with(&line.cands, &(line.r_s_from_l * d_l))
        };
        let phi_raw = line.phi_raw;
        let mut n = 0u8;
        for e in returns.as_slice() {
            let nr: f64 = StandardNormal.sample(&mut self.noise);
            let range = e.range_m + self.range_noise_m * nr;
            if range < self.min_range_m || range > self.max_range_m {
                continue;
            }
            let amplitude_db =
                AMPLITUDE_AT_1M_DB + e.reflectance_db - 20.0 * range.max(1.0).log10();
            if amplitude_db <= 0.0 {
                continue;
            }
            let dev = 3.0 + 30.0 * (1.0 - f64::from(e.fraction).max(1.0 - f64::from(e.fraction)));
            self.echoes_buf.push(RawEcho {
                range: (range / f64::from(RANGE_UNIT_M)).round() as i32,
                ampl: (amplitude_db / f64::from(AMPLITUDE_UNIT_DB))
                    .round()
                    .min(65535.0) as u16,
                refl: (e.reflectance_db / f64::from(AMPLITUDE_UNIT_DB))
                    .round()
                    .clamp(-32768.0, 32767.0) as i16,
                flags: 0,
                dev: dev.round() as i16,
            });
            n += 1;
        }
        self.shots_buf.push(ShotValues {
            systime: self.clock.systime_hr(t_s),
            num_echoes: n,
            line_angle: theta_raw,
            frame_angle: phi_raw,
        });
        self.stats.shots += 1;
        self.stats.echoes += u64::from(n);
    }

    fn flush_shots(&mut self) {
        if self.shots_buf.is_empty() {
            return;
        }
        match self.encoding {
            ShotEncoding::Packed => {
                self.writer
                    .packed_shots_with_echoes(true, &self.shots_buf, &self.echoes_buf);
            }
            ShotEncoding::Plain => {
                let mut k = 0;
                for s in &self.shots_buf {
                    let n = usize::from(s.num_echoes);
                    self.writer.plain_shot(true, s, &self.echoes_buf[k..k + n]);
                    k += n;
                }
            }
        }
        self.shots_buf.clear();
        self.echoes_buf.clear();
    }
}

/// Proleptic Gregorian date of a Julian day number.
fn civil_from_jdn(jdn: i64) -> (i64, i64, i64) {
    let a = jdn + 32_044;
    let b = (4 * a + 3) / 146_097;
    let c = a - 146_097 * b / 4;
    let d = (4 * c + 3) / 1461;
    let e = c - 1461 * d / 4;
    let m = (5 * e + 2) / 153;
    let day = e - (153 * m + 2) / 5 + 1;
    let month = m + 3 - 12 * (m / 10);
    let year = 100 * b + d - 4800 + m / 10;
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use super::civil_from_jdn;

    #[test]
    fn julian_day_numbers() {
        assert_eq!(civil_from_jdn(2_444_245), (1980, 1, 6));
        assert_eq!(civil_from_jdn(2_451_545), (2000, 1, 1));
    }
}
