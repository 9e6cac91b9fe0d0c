//! The POS LV error model: what the navigation system reports at a given time, from the true
//! trajectory, a static error drawn once per segment (so each stop has its own position and
//! attitude error, as a real POS has), a constant datum offset (the POS's GNSS datum against
//! the survey's, the same at every stop), white noise per record, and the alignment state.

use crate::rng;
use crate::scenario::Scenario;
use crate::trajectory::Trajectory;
use nalgebra::{Matrix3, Vector3};
use onesite_core::geodesy::{r_n_from_e, Ecef, LocalLevel};
use onesite_core::rotation::roll_pitch_heading;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The static error applied during one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentError {
    /// Position error, local north-east-down at the vehicle, m.
    pub position_ned_m: [f64; 3],
    /// Attitude error (roll, pitch, heading), deg.
    pub attitude_deg: [f64; 3],
}

/// One POS navigation record (what Group 1 and Group 2 carry), degrees at this edge as on
/// the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavRecord {
    /// Latitude of the reference point, deg.
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Ellipsoidal height, m.
    pub alt_m: f64,
    /// Velocity north, east, down, m/s.
    pub vel_ned_mps: [f64; 3],
    /// Roll, deg.
    pub roll_deg: f64,
    /// Pitch, deg.
    pub pitch_deg: f64,
    /// Heading, deg [0, 360).
    pub heading_deg: f64,
    /// Track angle, deg [0, 360).
    pub track_deg: f64,
    /// Horizontal speed, m/s.
    pub speed_mps: f64,
    /// Angular rates about the longitudinal, transverse, down axes, deg/s.
    pub rates_dps: [f64; 3],
    /// Accelerations along the longitudinal, transverse, down axes, m/s^2.
    pub accel_mps2: [f64; 3],
    /// Group 1 alignment status code (8 no solution .. 0 full navigation).
    pub alignment_status: u8,
    /// Reported position RMS (north, east, down), m.
    pub position_rms_m: [f64; 3],
    /// Reported velocity RMS (north, east, down), m/s.
    pub velocity_rms_mps: [f64; 3],
    /// Reported attitude RMS (roll, pitch, heading), deg.
    pub attitude_rms_deg: [f64; 3],
}

/// The true pose of the reference point at one instant, for the truth file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruePose {
    /// ECEF, m.
    pub position_e: Vector3<f64>,
    /// Latitude, longitude (deg), ellipsoidal height (m).
    pub lat_lon_h: [f64; 3],
    /// Roll, pitch, heading relative to the local NED frame at the vehicle, deg.
    pub rph_deg: [f64; 3],
}

/// The POS model.
#[derive(Debug, Clone)]
pub struct PosModel {
    /// The site frame `s` (ENU at the site origin).
    site: LocalLevel,
    /// `r_e_from_s`: site ENU to ECEF.
    r_e_from_s: Matrix3<f64>,
    traj: Trajectory,
    errors: Vec<SegmentError>,
    record_noise: ChaCha8Rng,
    pos_noise_m: f64,
    att_noise_deg: f64,
    alignment_time_s: f64,
    sync_time_s: f64,
    rms_pos: [f64; 3],
    rms_att: [f64; 3],
    datum_ned_m: [f64; 3],
}

fn wrap360(a: f64) -> f64 {
    let x = a.rem_euclid(360.0);
    if x >= 360.0 {
        0.0
    } else {
        x
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl PosModel {
    /// Builds the model; static errors are drawn from the `pos.static` stream of `seed`.
    pub fn new(sc: &Scenario, seed: u64) -> Self {
        let site = crate::world::World::from_scenario(sc).site;
        let traj = Trajectory::from_scenario(sc);
        let mut rs = rng::stream(seed, "pos.static");
        let p = &sc.pos;
        let errors = traj
            .segments
            .iter()
            .map(|_| SegmentError {
                position_ned_m: std::array::from_fn(|i| {
                    p.stop_position_sigma_m[i] * normal(&mut rs)
                }),
                attitude_deg: std::array::from_fn(|i| {
                    p.stop_attitude_sigma_deg[i] * normal(&mut rs)
                }),
            })
            .collect();
        PosModel {
            r_e_from_s: site.r_e_from_enu(),
            site,
            traj,
            errors,
            record_noise: rng::stream(seed, "pos.record"),
            pos_noise_m: p.record_position_noise_m,
            att_noise_deg: p.record_attitude_noise_deg,
            alignment_time_s: p.alignment_time_s,
            sync_time_s: p.sync_time_s,
            rms_pos: p.reported_position_rms_m,
            rms_att: p.reported_attitude_rms_deg,
            datum_ned_m: p.datum_offset_m,
        }
    }

    /// The static error of each segment (index = segment index).
    pub fn segment_errors(&self) -> &[SegmentError] {
        &self.errors
    }

    /// The trajectory the model follows.
    pub fn trajectory(&self) -> &Trajectory {
        &self.traj
    }

    /// The true pose of the reference point at `t_s` after the start.
    pub fn true_pose(&self, t_s: f64) -> TruePose {
        let st = self.traj.state_at(t_s);
        let position_e = self.site.ecef_of_enu(&st.position_s);
        let g = position_e.to_geodetic();
        let r_n_from_v = r_n_from_e(g.lat_rad, g.lon_rad) * self.r_e_from_s * st.r_s_from_v();
        let (r, p, h) = roll_pitch_heading(&r_n_from_v);
        TruePose {
            position_e: position_e.0,
            lat_lon_h: [g.lat_rad.to_degrees(), g.lon_rad.to_degrees(), g.h_m],
            rph_deg: [r.to_degrees(), p.to_degrees(), wrap360(h.to_degrees())],
        }
    }

    /// Alignment status at `t_s` (Group 1 codes): no solution, initial, coarse levelling,
    /// GC CHI 1, GC CHI 2, fine alignment, full navigation.
    pub fn alignment_status(&self, t_s: f64) -> u8 {
        let x = if self.alignment_time_s > 0.0 {
            t_s / self.alignment_time_s
        } else {
            1.0
        };
        match x {
            x if x >= 1.0 => 0,
            x if x >= 0.8 => 1,
            x if x >= 0.6 => 2,
            x if x >= 0.45 => 4,
            x if x >= 0.3 => 6,
            x if x >= 0.1 => 7,
            _ => 8,
        }
    }

    /// Group 7 time-synchronisation status at `t_s`: 0 not synchronised, 1 synchronising,
    /// 2 fully synchronised.
    pub fn time_sync_status(&self, t_s: f64) -> u8 {
        if t_s >= self.sync_time_s {
            2
        } else if t_s >= self.sync_time_s * 0.3 {
            1
        } else {
            0
        }
    }

    /// The record the POS outputs at `t_s` (draws white noise from the `pos.record` stream, so
    /// call it in time order for reproducible output).
    pub fn record(&mut self, t_s: f64) -> NavRecord {
        let st = self.traj.state_at(t_s);
        let err = self.errors[st.segment];
        let pos_e = self.site.ecef_of_enu(&st.position_s).0;
        let g = Ecef(pos_e).to_geodetic();
        let r_n_from_e_v = r_n_from_e(g.lat_rad, g.lon_rad);
        let r_n_from_s = r_n_from_e_v * self.r_e_from_s;
        let noise_p: [f64; 3] =
            std::array::from_fn(|_| self.pos_noise_m * normal(&mut self.record_noise));
        let noise_a: [f64; 3] =
            std::array::from_fn(|_| self.att_noise_deg * normal(&mut self.record_noise));
        let dp_n = Vector3::from(std::array::from_fn(|i| {
            err.position_ned_m[i] + self.datum_ned_m[i] + noise_p[i]
        }));
        let reported = Ecef(pos_e + r_n_from_e_v.transpose() * dp_n).to_geodetic();
        let (r, p, h) = roll_pitch_heading(&(r_n_from_s * st.r_s_from_v()));
        let v_n = r_n_from_s * st.velocity_s;
        let speed = v_n.x.hypot(v_n.y);
        let align = self.alignment_status(t_s);
        let inflate = if self.alignment_time_s > 0.0 {
            1.0 + 50.0 * (1.0 - t_s / self.alignment_time_s).max(0.0)
        } else {
            1.0
        };
        NavRecord {
            lat_deg: reported.lat_rad.to_degrees(),
            lon_deg: reported.lon_rad.to_degrees(),
            alt_m: reported.h_m,
            vel_ned_mps: [v_n.x, v_n.y, v_n.z],
            roll_deg: r.to_degrees() + err.attitude_deg[0] + noise_a[0],
            pitch_deg: p.to_degrees() + err.attitude_deg[1] + noise_a[1],
            heading_deg: wrap360(h.to_degrees() + err.attitude_deg[2] + noise_a[2]),
            track_deg: if speed > 1e-3 {
                wrap360(v_n.y.atan2(v_n.x).to_degrees())
            } else {
                0.0
            },
            speed_mps: speed,
            rates_dps: [0.0, 0.0, st.yaw_rate_rad_s.to_degrees()],
            accel_mps2: [0.0, speed * st.yaw_rate_rad_s, 0.0],
            alignment_status: align,
            position_rms_m: self.rms_pos.map(|x| x * inflate),
            velocity_rms_mps: [0.02 * inflate, 0.02 * inflate, 0.02 * inflate],
            attitude_rms_deg: self.rms_att.map(|x| x * inflate),
        }
    }
}
