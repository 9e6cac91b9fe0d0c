//! POS LV frames as JSON objects: field by field, by hand (serde stays out of the protocol
//! crate), in wire order, with the unit-suffixed names of the crate's structs. f32 values are
//! written with the shortest f32 representation (0.43, not 0.4300000071525574).

use onesite_poslv::{
    DataPortControl, Frame, GeneralInstallParams, Group, Message, TimeBase, TimeTag,
};
use serde::ser::{Serialize, SerializeMap, SerializeSeq, Serializer};

/// A JSON value whose objects keep their key order and whose f32 stay f32.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum J {
    Null,
    Bool(bool),
    U(u64),
    I(i64),
    F32(f32),
    F64(f64),
    Str(String),
    Arr(Vec<J>),
    Obj(Vec<(&'static str, J)>),
}

impl Serialize for J {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            J::Null => s.serialize_unit(),
            J::Bool(v) => s.serialize_bool(*v),
            J::U(v) => s.serialize_u64(*v),
            J::I(v) => s.serialize_i64(*v),
            J::F32(v) => s.serialize_f32(*v),
            J::F64(v) => s.serialize_f64(*v),
            J::Str(v) => s.serialize_str(v),
            J::Arr(items) => {
                let mut seq = s.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            J::Obj(fields) => {
                let mut map = s.serialize_map(Some(fields.len()))?;
                for (k, v) in fields {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

macro_rules! from_num {
    ($($t:ty => $v:ident as $as:ty),*) => {$(
        impl From<$t> for J {
            fn from(v: $t) -> J {
                J::$v(<$as>::from(v))
            }
        }
    )*};
}
from_num!(u8 => U as u64, u16 => U as u64, u32 => U as u64, i8 => I as i64, f32 => F32 as f32, f64 => F64 as f64);

impl From<&str> for J {
    fn from(v: &str) -> J {
        J::Str(v.to_owned())
    }
}

impl<T: Into<J>> From<Option<T>> for J {
    fn from(v: Option<T>) -> J {
        v.map_or(J::Null, Into::into)
    }
}

/// A lever arm or angle triple, `null` when invalid.
fn triple(v: Option<[f32; 3]>) -> J {
    v.map_or(J::Null, |v| J::Arr(v.iter().map(|&x| J::F32(x)).collect()))
}

/// An object builder: `o.f("latitude_deg", g.latitude_deg)`.
struct Obj(Vec<(&'static str, J)>);

impl Obj {
    fn f(&mut self, key: &'static str, value: impl Into<J>) -> &mut Self {
        self.0.push((key, value.into()));
        self
    }
}

fn time_base(base: TimeBase) -> J {
    match base {
        TimeBase::Unknown(code) => J::Str(format!("unknown_{code}")),
        known => known.as_str().into(),
    }
}

fn time_tag(o: &mut Obj, type_key: &'static str, s_key: &'static str, tag: &TimeTag) {
    o.f(type_key, time_base(tag.base)).f(s_key, tag.seconds);
}

fn hex(bytes: &[u8]) -> J {
    J::Str(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The JSON object of one frame: `kind`, `id`, `name` when known, the time tags (groups) or
/// the transaction (messages), then every field; `flow` names the capture's UDP/TCP flow.
pub(crate) fn frame_to_json(frame: &Frame, flow: Option<&str>) -> J {
    let mut o = Obj(Vec::with_capacity(32));
    o.f("kind", frame.kind().as_str()).f("id", frame.raw_id());
    if let Some(flow) = flow {
        o.f("flow", flow);
    }
    match frame {
        Frame::Group(g) => {
            if let Some(name) = g.group.id().name() {
                o.f("name", J::Str(name.to_ascii_lowercase()));
            }
            time_tag(&mut o, "time1_type", "time1_s", &g.time.time1);
            time_tag(&mut o, "time2_type", "time2_s", &g.time.time2);
            o.f("distance_type", g.time.distance.kind.as_str())
                .f("distance_m", g.time.distance.metres);
            group_fields(&mut o, &g.group);
        }
        Frame::Message(m) => {
            if let Some(name) = m.message.id().name() {
                o.f("name", J::Str(name.to_ascii_lowercase()));
            }
            o.f("transaction", m.transaction);
            message_fields(&mut o, &m.message);
        }
    }
    J::Obj(o.0)
}

fn group_fields(o: &mut Obj, group: &Group) {
    match group {
        Group::NavSolution(g) => {
            o.f("latitude_deg", g.latitude_deg)
                .f("longitude_deg", g.longitude_deg)
                .f("altitude_m", g.altitude_m)
                .f("north_velocity_m_s", g.north_velocity_m_s)
                .f("east_velocity_m_s", g.east_velocity_m_s)
                .f("down_velocity_m_s", g.down_velocity_m_s)
                .f("roll_deg", g.roll_deg)
                .f("pitch_deg", g.pitch_deg)
                .f("heading_deg", g.heading_deg)
                .f("wander_angle_deg", g.wander_angle_deg)
                .f("track_angle_deg", g.track_angle_deg)
                .f("speed_m_s", g.speed_m_s)
                .f(
                    "angular_rate_longitudinal_deg_s",
                    g.angular_rate_longitudinal_deg_s,
                )
                .f(
                    "angular_rate_transverse_deg_s",
                    g.angular_rate_transverse_deg_s,
                )
                .f("angular_rate_down_deg_s", g.angular_rate_down_deg_s)
                .f(
                    "acceleration_longitudinal_m_s2",
                    g.acceleration_longitudinal_m_s2,
                )
                .f(
                    "acceleration_transverse_m_s2",
                    g.acceleration_transverse_m_s2,
                )
                .f("acceleration_down_m_s2", g.acceleration_down_m_s2)
                .f("alignment_status", g.alignment_status);
        }
        Group::NavPerformance(g) => {
            o.f("north_position_rms_m", g.north_position_rms_m)
                .f("east_position_rms_m", g.east_position_rms_m)
                .f("down_position_rms_m", g.down_position_rms_m)
                .f("north_velocity_rms_m_s", g.north_velocity_rms_m_s)
                .f("east_velocity_rms_m_s", g.east_velocity_rms_m_s)
                .f("down_velocity_rms_m_s", g.down_velocity_rms_m_s)
                .f("roll_rms_deg", g.roll_rms_deg)
                .f("pitch_rms_deg", g.pitch_rms_deg)
                .f("heading_rms_deg", g.heading_rms_deg)
                .f(
                    "error_ellipsoid_semi_major_m",
                    g.error_ellipsoid_semi_major_m,
                )
                .f(
                    "error_ellipsoid_semi_minor_m",
                    g.error_ellipsoid_semi_minor_m,
                )
                .f(
                    "error_ellipsoid_orientation_deg",
                    g.error_ellipsoid_orientation_deg,
                );
        }
        Group::PrimaryGnssStatus(g) => {
            let channels = g
                .channels
                .iter()
                .map(|c| {
                    let mut ch = Obj(Vec::with_capacity(6));
                    ch.f("prn", c.prn)
                        .f("tracking_status", c.tracking_status)
                        .f("azimuth_deg", c.azimuth_deg)
                        .f("elevation_deg", c.elevation_deg)
                        .f("l1_snr_db", c.l1_snr_db)
                        .f("l2_snr_db", c.l2_snr_db);
                    J::Obj(ch.0)
                })
                .collect();
            o.f("nav_solution_status", g.nav_solution_status)
                .f("sv_tracked", g.sv_tracked)
                .f("channels", J::Arr(channels))
                .f("hdop", g.hdop)
                .f("vdop", g.vdop)
                .f("dgps_correction_latency_s", g.dgps_correction_latency_s)
                .f("dgps_reference_id", g.dgps_reference_id)
                .f("gps_utc_week", g.gps_utc_week)
                .f("gps_utc_time_offset_s", g.gps_utc_time_offset_s)
                .f("gnss_nav_message_latency_s", g.gnss_nav_message_latency_s)
                .f("geoidal_separation_m", g.geoidal_separation_m)
                .f("receiver_type", g.receiver_type)
                .f("receiver_status", g.receiver_status);
        }
        Group::ImuData(g) => {
            let counts = |v: &[Option<i32>; 3]| {
                J::Arr(
                    v.iter()
                        .map(|x| x.map_or(J::Null, |x| J::I(x.into())))
                        .collect(),
                )
            };
            o.f("delta_velocity_counts", counts(&g.delta_velocity_counts))
                .f("delta_angle_counts", counts(&g.delta_angle_counts))
                .f("data_status", g.data_status)
                .f("imu_type", g.imu_type)
                .f("data_rate_code", g.data_rate_code)
                .f("data_rate_hz", g.data_rate_hz())
                .f("imu_status", g.imu_status);
        }
        Group::Event1(g) | Group::Event2(g) => {
            o.f("pulse_number", g.pulse_number);
        }
        Group::PpsTimeRecovery(g) => {
            o.f("pps_count", g.pps_count)
                .f("time_sync_status", g.time_sync_status);
        }
        Group::GeneralStatus(g) => {
            o.f("status_a", g.status_a)
                .f("status_b", g.status_b)
                .f("status_c", g.status_c)
                .f("fdir_level1", g.fdir_level1)
                .f("fdir_level1_imu_failures", g.fdir_level1_imu_failures)
                .f("fdir_level2", g.fdir_level2)
                .f("fdir_level3", g.fdir_level3)
                .f("fdir_level4", g.fdir_level4)
                .f("fdir_level5", g.fdir_level5)
                .f("extended_status", g.extended_status);
        }
        Group::Versions(g) => {
            o.f("system_version", g.system_version.as_str())
                .f("primary_gnss_version", g.primary_gnss_version.as_str())
                .f("secondary_gnss_version", g.secondary_gnss_version.as_str())
                .f("total_hours_h", g.total_hours_h)
                .f("number_of_runs", g.number_of_runs)
                .f("average_run_length_h", g.average_run_length_h)
                .f("longest_run_h", g.longest_run_h)
                .f("current_run_h", g.current_run_h);
        }
        Group::Unknown { payload, .. } => {
            o.f("unknown", J::Bool(true))
                .f("payload_len", J::U(payload.len() as u64))
                .f("payload_hex", hex(payload));
        }
        _ => {
            // A type this decoder knows but this writer does not list field by field.
            o.f("fields_shown", J::Bool(false));
        }
    }
}

fn install_params(o: &mut Obj, m: &GeneralInstallParams) {
    o.f("time1_type", time_base(m.time1_base))
        .f("time2_type", time_base(m.time2_base))
        .f("distance_type", m.distance_kind.as_str())
        .f("autostart", m.autostart)
        .f("ref_to_imu_lever_arm_m", triple(m.ref_to_imu_lever_arm_m))
        .f(
            "ref_to_primary_gnss_lever_arm_m",
            triple(m.ref_to_primary_gnss_lever_arm_m),
        )
        .f(
            "ref_to_aux1_gnss_lever_arm_m",
            triple(m.ref_to_aux1_gnss_lever_arm_m),
        )
        .f(
            "ref_to_aux2_gnss_lever_arm_m",
            triple(m.ref_to_aux2_gnss_lever_arm_m),
        )
        .f(
            "imu_wrt_ref_mounting_angles_deg",
            triple(m.imu_wrt_ref_mounting_angles_deg),
        )
        .f(
            "ref_wrt_vehicle_mounting_angles_deg",
            triple(m.ref_wrt_vehicle_mounting_angles_deg),
        )
        .f("multipath_environment", m.multipath_environment);
}

fn port_control(o: &mut Obj, m: &DataPortControl) {
    o.f(
        "groups",
        J::Arr(m.groups.iter().map(|g| g.0.into()).collect()),
    )
    .f("output_rate_hz", m.output_rate_hz);
}

fn message_fields(o: &mut Obj, message: &Message) {
    match message {
        Message::Acknowledge(m) => {
            o.f("message_id", m.message_id.0)
                .f("response_code", m.response_code.0)
                .f(
                    "response",
                    m.response_code
                        .name()
                        .map(str::to_ascii_lowercase)
                        .map(J::Str),
                )
                .f("new_params_status", m.new_params_status)
                .f(
                    "rejected_parameter_name",
                    m.rejected_parameter_name.as_str(),
                );
        }
        Message::GeneralInstallParams(m) => install_params(o, m),
        Message::NavigationMode(m) => {
            o.f("mode", m.mode);
        }
        Message::PrimaryDataPortControl(m) | Message::SecondaryDataPortControl(m) => {
            port_control(o, m)
        }
        Message::ProgramControl(m) => {
            o.f("control", m.control);
        }
        Message::Unknown { payload, .. } => {
            o.f("unknown", J::Bool(true))
                .f("payload_len", J::U(payload.len() as u64))
                .f("payload_hex", hex(payload));
        }
        _ => {
            // A type this decoder knows but this writer does not list field by field.
            o.f("fields_shown", J::Bool(false));
        }
    }
}
