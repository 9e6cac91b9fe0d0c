//! The POS LV world stepper: the byte streams of the real-time (5602-like) and logging
//! (5603-like) data ports and the display-port (5600-like) datagrams as a pure function of
//! simulated time, and the control-port (5601-like) request/acknowledge logic.
//!
//! Data ports: the selected groups (default 1, 2, 3, 7, 10) with Group 1 at `group1_rate_hz`
//! and the others at `status_rate_hz`; echoes of Message 52 / 61 every 10 s (transaction
//! 65534). Display port: one datagram per second with Groups 1, 2, 3, 10 and the echoes.
//! Time 1 is POS time until the GNSS time is recovered (30 % of `sync_time_s`), then GPS
//! seconds of week; Time 2 is always POS time (seconds since power-on).

use crate::pos_model::{NavRecord, PosModel};
use crate::scenario::Scenario;
use bytes::BytesMut;
use onesite_poslv::messages::{Acknowledge, DataPortControl};
use onesite_poslv::{
    encode_group_into, encode_message_into, Frame, GeneralStatus, GnssChannel, Group, GroupId,
    Message, MessageId, NavPerformance, NavSolution, PpsTimeRecovery, PrimaryGnssStatus,
    ProgramControl, ResponseCode, TimeDistance, TimeTag, Versions,
};

/// Transaction number of configuration echoes the POS outputs.
pub const ECHO_TRANSACTION: u16 = 65534;
/// POS time (s since power-on) at the simulation start.
pub const POS_TIME_AT_START_S: f64 = 250.0;

/// What one call of [`PosSim::advance_to`] produced.
#[derive(Debug, Default)]
pub struct PosOutput {
    /// Bytes for the real-time data port.
    pub realtime: BytesMut,
    /// Bytes for the logging data port.
    pub logging: BytesMut,
    /// Display-port datagrams (whole frames only).
    pub display: Vec<BytesMut>,
}

/// The selection of one data port.
#[derive(Debug, Clone, PartialEq)]
pub struct PortConfig {
    /// Groups sent.
    pub groups: Vec<GroupId>,
    /// Group 1 rate, Hz.
    pub rate_hz: f64,
}

/// What a control request did (for the server and tests).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControlEffect {
    /// Nothing beyond the acknowledge.
    None,
    /// Message 90 "terminate TCP": close the control connection.
    Disconnect,
}

/// The POS stepper.
pub struct PosSim {
    model: PosModel,
    start_week: u32,
    start_sow_s: f64,
    leap_s: i32,
    status_rate_hz: f64,
    satellites: u8,
    realtime: PortConfig,
    logging: PortConfig,
    t_s: f64,
    next_g1: [u64; 2],
    next_status: u64,
    next_display: u64,
    next_echo: u64,
    distance_m: f64,
    last_distance_t: f64,
    pps_count: u32,
    nav_mode: u8,
}

fn default_groups() -> Vec<GroupId> {
    vec![
        GroupId::NAV_SOLUTION,
        GroupId::NAV_PERFORMANCE,
        GroupId::PRIMARY_GNSS_STATUS,
        GroupId::PPS_TIME_RECOVERY,
        GroupId::GENERAL_STATUS,
    ]
}

impl PosSim {
    /// A stepper at time 0 for a (validated) scenario and seed.
    pub fn new(sc: &Scenario, seed: u64) -> Self {
        let port = PortConfig {
            groups: default_groups(),
            rate_hz: sc.pos.group1_rate_hz,
        };
        PosSim {
            model: PosModel::new(sc, seed),
            start_week: sc.start.gps_week,
            start_sow_s: sc.start.sow_s,
            leap_s: sc.gnss.leap_seconds,
            status_rate_hz: sc.pos.status_rate_hz,
            satellites: sc.pos.satellites,
            realtime: port.clone(),
            logging: port,
            t_s: 0.0,
            next_g1: [0, 0],
            next_status: 0,
            next_display: 0,
            next_echo: 0,
            distance_m: 0.0,
            last_distance_t: 0.0,
            pps_count: 0,
            nav_mode: 2,
        }
    }

    /// The error model (truth of the applied errors).
    pub fn model(&self) -> &PosModel {
        &self.model
    }

    /// Simulated time reached, s after the start.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Port configurations (real-time, logging).
    pub fn ports(&self) -> (&PortConfig, &PortConfig) {
        (&self.realtime, &self.logging)
    }

    fn gps_sow(&self, t_s: f64) -> f64 {
        (self.start_sow_s + t_s).rem_euclid(604_800.0)
    }

    fn week(&self, t_s: f64) -> u32 {
        self.start_week + ((self.start_sow_s + t_s) / 604_800.0).floor() as u32
    }

    fn time_tags(&self, t_s: f64) -> TimeDistance {
        let pos_time = POS_TIME_AT_START_S + t_s;
        let mut td = TimeDistance::gps_pos(self.gps_sow(t_s), pos_time, self.distance_m);
        if self.model.time_sync_status(t_s) == 0 {
            td.time1 = TimeTag::pos(pos_time);
        }
        td
    }

    fn nav_solution(r: &NavRecord) -> Group {
        Group::NavSolution(NavSolution {
            latitude_deg: Some(r.lat_deg),
            longitude_deg: Some(r.lon_deg),
            altitude_m: Some(r.alt_m),
            north_velocity_m_s: Some(r.vel_ned_mps[0] as f32),
            east_velocity_m_s: Some(r.vel_ned_mps[1] as f32),
            down_velocity_m_s: Some(r.vel_ned_mps[2] as f32),
            roll_deg: Some(r.roll_deg),
            pitch_deg: Some(r.pitch_deg),
            heading_deg: Some(r.heading_deg),
            wander_angle_deg: Some(0.0),
            track_angle_deg: Some(r.track_deg as f32),
            speed_m_s: Some(r.speed_mps as f32),
            angular_rate_longitudinal_deg_s: Some(r.rates_dps[0] as f32),
            angular_rate_transverse_deg_s: Some(r.rates_dps[1] as f32),
            angular_rate_down_deg_s: Some(r.rates_dps[2] as f32),
            acceleration_longitudinal_m_s2: Some(r.accel_mps2[0] as f32),
            acceleration_transverse_m_s2: Some(r.accel_mps2[1] as f32),
            acceleration_down_m_s2: Some(r.accel_mps2[2] as f32),
            alignment_status: Some(r.alignment_status),
        })
    }

    fn performance(r: &NavRecord) -> Group {
        let semi_major = r.position_rms_m[0].max(r.position_rms_m[1]);
        let semi_minor = r.position_rms_m[0].min(r.position_rms_m[1]);
        Group::NavPerformance(NavPerformance {
            north_position_rms_m: Some(r.position_rms_m[0] as f32),
            east_position_rms_m: Some(r.position_rms_m[1] as f32),
            down_position_rms_m: Some(r.position_rms_m[2] as f32),
            north_velocity_rms_m_s: Some(r.velocity_rms_mps[0] as f32),
            east_velocity_rms_m_s: Some(r.velocity_rms_mps[1] as f32),
            down_velocity_rms_m_s: Some(r.velocity_rms_mps[2] as f32),
            roll_rms_deg: Some(r.attitude_rms_deg[0] as f32),
            pitch_rms_deg: Some(r.attitude_rms_deg[1] as f32),
            heading_rms_deg: Some(r.attitude_rms_deg[2] as f32),
            error_ellipsoid_semi_major_m: Some(semi_major as f32),
            error_ellipsoid_semi_minor_m: Some(semi_minor as f32),
            error_ellipsoid_orientation_deg: Some(90.0),
        })
    }

    fn gnss_status(&self, t_s: f64) -> Group {
        let channels = (0..self.satellites)
            .map(|k| GnssChannel {
                prn: Some(u16::from(k) * 2 + 1),
                tracking_status: Some(5),
                azimuth_deg: Some(f32::from(k) * 360.0 / f32::from(self.satellites.max(1))),
                elevation_deg: Some(15.0 + f32::from(k % 5) * 14.0),
                l1_snr_db: Some(45.0),
                l2_snr_db: Some(38.0),
            })
            .collect();
        Group::PrimaryGnssStatus(PrimaryGnssStatus {
            nav_solution_status: if t_s < 2.0 { 2 } else { 7 },
            sv_tracked: Some(self.satellites),
            channels,
            hdop: Some(0.8),
            vdop: Some(1.2),
            dgps_correction_latency_s: Some(1.0),
            dgps_reference_id: Some(1),
            gps_utc_week: Some(self.week(t_s)),
            gps_utc_time_offset_s: Some(f64::from(self.leap_s)),
            gnss_nav_message_latency_s: Some(0.05),
            geoidal_separation_m: Some(45.0),
            receiver_type: Some(16),
            receiver_status: Some(0),
        })
    }

    fn general_status(&self, t_s: f64) -> Group {
        let aligned = self.model.alignment_status(t_s) == 0;
        let mut a =
            GeneralStatus::A_NAVIGATOR_INITIALISED | GeneralStatus::A_INITIAL_POSITION_VALID;
        a |= if aligned {
            GeneralStatus::A_FULL_SOLUTION
        } else {
            GeneralStatus::A_ALIGNMENT_ACTIVE
        };
        Group::GeneralStatus(GeneralStatus {
            status_a: a,
            status_b: GeneralStatus::B_PRIMARY_NARROW_LANE_RTK,
            status_c: 0,
            fdir_level1: 0,
            fdir_level1_imu_failures: Some(0),
            fdir_level2: 0,
            fdir_level3: 0,
            fdir_level4: 0,
            fdir_level5: 0,
            extended_status: Some(0),
        })
    }

    /// Group 99: the simulator's identity, in the field layout of a real POS LV's system
    /// version (model, version, serial, hardware, software date, ICD, OS, IMU, GNSS, DMI).
    fn versions() -> Group {
        Group::Versions(Versions {
            system_version: "onesite-sim POS LV,V5,SIM0001,HW0.0,SW00.00-sim,ICD04.27,OS0.0,\
                             IMU34,PGPS16,SGPS0,DMI0,GIMBAL0"
                .into(),
            primary_gnss_version: "onesite-sim GNSS".into(),
            secondary_gnss_version: String::new(),
            ..Versions::default()
        })
    }

    fn pps_group(&self, t_s: f64) -> Group {
        Group::PpsTimeRecovery(PpsTimeRecovery {
            pps_count: Some(self.pps_count),
            time_sync_status: Some(self.model.time_sync_status(t_s)),
        })
    }

    fn put(out: &mut BytesMut, g: &Group, td: &TimeDistance) {
        // Every group built here is within the encoder's limits.
        let _ = encode_group_into(g, td, out);
    }

    fn echo(out: &mut BytesMut, m: &Message) {
        let _ = encode_message_into(m, ECHO_TRANSACTION, out);
    }

    fn port_echo(port: &PortConfig, secondary: bool) -> Message {
        let c = DataPortControl {
            groups: port.groups.clone(),
            output_rate_hz: Some(port.rate_hz.round() as u16),
        };
        if secondary {
            Message::SecondaryDataPortControl(c)
        } else {
            Message::PrimaryDataPortControl(c)
        }
    }

    /// Advances to `t_end_s` (s after the start), returning what the ports sent in between.
    pub fn advance_to(&mut self, t_end_s: f64) -> PosOutput {
        let mut out = PosOutput::default();
        loop {
            let t_g1 = [0, 1].map(|p| {
                let rate = if p == 0 {
                    self.realtime.rate_hz
                } else {
                    self.logging.rate_hz
                };
                self.next_g1[p] as f64 / rate
            });
            let t_status = self.next_status as f64 / self.status_rate_hz;
            let t_display = self.next_display as f64;
            let t_echo = self.next_echo as f64 * 10.0;
            let t = t_g1[0]
                .min(t_g1[1])
                .min(t_status)
                .min(t_display)
                .min(t_echo);
            if t >= t_end_s {
                break;
            }
            self.t_s = t;
            self.update_distance(t);
            let td = self.time_tags(t);
            if t == t_g1[0] || t == t_g1[1] {
                let rec = self.model.record(t);
                let g = Self::nav_solution(&rec);
                for (p, &tp) in t_g1.iter().enumerate() {
                    if t == tp {
                        self.next_g1[p] += 1;
                        let (cfg, buf) = if p == 0 {
                            (&self.realtime, &mut out.realtime)
                        } else {
                            (&self.logging, &mut out.logging)
                        };
                        if cfg.groups.contains(&GroupId::NAV_SOLUTION) {
                            Self::put(buf, &g, &td);
                        }
                    }
                }
                continue;
            }
            if t == t_status {
                self.next_status += 1;
                if t.fract() == 0.0 && t >= 1.0 {
                    self.pps_count += 1;
                }
                let rec = self.model.record(t);
                let groups = [
                    Self::performance(&rec),
                    self.gnss_status(t),
                    self.pps_group(t),
                    self.general_status(t),
                    Self::versions(),
                ];
                for g in &groups {
                    for (cfg, buf) in [
                        (&self.realtime, &mut out.realtime),
                        (&self.logging, &mut out.logging),
                    ] {
                        if cfg.groups.contains(&g.id()) {
                            Self::put(buf, g, &td);
                        }
                    }
                }
                continue;
            }
            if t == t_display {
                self.next_display += 1;
                let rec = self.model.record(t);
                let mut d = BytesMut::new();
                Self::put(&mut d, &Self::nav_solution(&rec), &td);
                Self::put(&mut d, &Self::performance(&rec), &td);
                Self::put(&mut d, &self.gnss_status(t), &td);
                Self::put(&mut d, &self.general_status(t), &td);
                Self::echo(&mut d, &Self::port_echo(&self.realtime, false));
                Self::echo(&mut d, &Self::port_echo(&self.logging, true));
                out.display.push(d);
                continue;
            }
            self.next_echo += 1;
            Self::echo(&mut out.realtime, &Self::port_echo(&self.realtime, false));
            Self::echo(&mut out.logging, &Self::port_echo(&self.logging, true));
        }
        self.t_s = self.t_s.max(t_end_s);
        out
    }

    fn update_distance(&mut self, t: f64) {
        let dt = t - self.last_distance_t;
        if dt > 0.0 {
            let st = self.model.trajectory().state_at(t);
            self.distance_m += st.velocity_s.norm() * dt;
            self.last_distance_t = t;
        }
    }

    /// Handles one frame from the control client: returns the acknowledge bytes (Message 0
    /// with the client's transaction number) and what to do with the connection. Groups are
    /// answered with "not applicable".
    pub fn handle_control(&mut self, frame: &Frame) -> (BytesMut, ControlEffect) {
        let mut out = BytesMut::new();
        let Frame::Message(m) = frame else {
            return (out, ControlEffect::None);
        };
        let id = m.message.id();
        let mut effect = ControlEffect::None;
        let code = match &m.message {
            Message::PrimaryDataPortControl(c) | Message::SecondaryDataPortControl(c) => {
                let rate = c.output_rate_hz.map(f64::from).unwrap_or(1.0);
                if !DataPortControl::RATES_HZ.contains(&(rate as u16)) {
                    ResponseCode::PARAMETER_ERROR
                } else {
                    let cfg = PortConfig {
                        groups: c.groups.clone(),
                        rate_hz: rate,
                    };
                    let (port, next) = if id == MessageId::PRIMARY_DATA_PORT_CONTROL {
                        (&mut self.realtime, &mut self.next_g1[0])
                    } else {
                        (&mut self.logging, &mut self.next_g1[1])
                    };
                    *next = (self.t_s * rate).ceil() as u64;
                    *port = cfg;
                    ResponseCode::ACCEPTED
                }
            }
            Message::NavigationMode(n) => {
                if n.mode <= 2 {
                    if n.mode != 0 {
                        self.nav_mode = n.mode;
                    }
                    ResponseCode::ACCEPTED
                } else {
                    ResponseCode::PARAMETER_ERROR
                }
            }
            Message::ProgramControl(p) => {
                if p.control == ProgramControl::TERMINATE_TCP {
                    effect = ControlEffect::Disconnect;
                }
                ResponseCode::ACCEPTED
            }
            Message::Acknowledge(_) => ResponseCode::NOT_APPLICABLE,
            Message::GeneralInstallParams(_) => ResponseCode::ACCEPTED,
            _ => ResponseCode::NOT_APPLICABLE,
        };
        let ack = Acknowledge {
            message_id: id,
            response_code: code,
            new_params_status: u8::from(code == ResponseCode::ACCEPTED),
            rejected_parameter_name: String::new(),
        };
        let _ = encode_message_into(&Message::Acknowledge(ack), m.transaction, &mut out);
        (out, effect)
    }

    /// Navigation mode set through Message 50 (2 = navigate).
    pub fn nav_mode(&self) -> u8 {
        self.nav_mode
    }
}
