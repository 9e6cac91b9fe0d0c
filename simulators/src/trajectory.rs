//! The vehicle trajectory: drive and stop segments in the site frame, the true pose of the POS
//! reference point at any time, and the scanner pose through the mounting truth.
//!
//! Times are seconds after the simulation start (f64 is fine for durations of hours).
//! Heading is clockwise from north; the site frame is east-north-up, so a heading `h` moves the
//! vehicle along (east, north) = (sin h, cos h).

use crate::scenario::{Scenario, SegmentKind};
use nalgebra::{Matrix3, Vector3};
use onesite_core::geodesy::r_enu_from_ned;
use onesite_core::rotation::{r_n_from_v, r_v_from_l};

/// The true state of the vehicle at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// POS reference point, site frame, m.
    pub position_s: Vector3<f64>,
    /// Velocity, site frame, m/s.
    pub velocity_s: Vector3<f64>,
    /// Heading, rad, clockwise from the site's north.
    pub heading_rad: f64,
    /// Heading rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Roll, rad.
    pub roll_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Index of the segment this instant belongs to (the last segment extends forever).
    pub segment: usize,
    /// The vehicle is in a stop segment.
    pub stopped: bool,
}

impl VehicleState {
    /// `r_s_from_v`: vehicle frame (forward-right-down) to the site frame (ENU), through the
    /// site's NED axes: `r_enu_from_ned * r_n_from_v(roll, pitch, heading)`.
    pub fn r_s_from_v(&self) -> Matrix3<f64> {
        r_enu_from_ned() * r_n_from_v(self.roll_rad, self.pitch_rad, self.heading_rad)
    }
}

/// A segment with its start state and time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPlan {
    /// Start, s after the simulation start.
    pub t0_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Start position, site frame, m.
    pub p0_s: Vector3<f64>,
    /// Start heading, rad.
    pub h0_rad: f64,
    /// Speed, m/s (the creep speed for a stop).
    pub speed_mps: f64,
    /// Heading rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Stop or drive.
    pub stopped: bool,
    /// A calibration stop.
    pub calibration: bool,
}

/// The whole trajectory.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// The segments in time order.
    pub segments: Vec<SegmentPlan>,
    roll_rad: f64,
    pitch_rad: f64,
}

fn advance(p0: Vector3<f64>, h0: f64, v: f64, w: f64, tau: f64) -> (Vector3<f64>, f64) {
    if w.abs() < 1e-12 {
        let p = p0 + Vector3::new(h0.sin(), h0.cos(), 0.0) * (v * tau);
        (p, h0)
    } else {
        let h = h0 + w * tau;
        let r = v / w;
        let p = p0 + Vector3::new(r * (h0.cos() - h.cos()), r * (h.sin() - h0.sin()), 0.0);
        (p, h)
    }
}

impl Trajectory {
    /// Plans the trajectory of a scenario (creep from the faults moves stopped vehicles, for the whole stop).
    pub fn from_scenario(sc: &Scenario) -> Self {
        let v = &sc.vehicle;
        let mut p = Vector3::new(v.start_m[0], v.start_m[1], v.start_m[2]);
        let mut h = v.start_heading_deg.to_radians();
        let mut t = 0.0;
        let mut segments = Vec::new();
        for s in &v.segments {
            let stopped = s.kind == SegmentKind::Stop;
            let (speed, w) = if stopped {
                (sc.faults.creep_for_stop(t, t + s.duration_s), 0.0)
            } else {
                (s.speed_mps, s.yaw_rate_deg_s.to_radians())
            };
            let plan = SegmentPlan {
                t0_s: t,
                duration_s: s.duration_s,
                p0_s: p,
                h0_rad: h,
                speed_mps: speed,
                yaw_rate_rad_s: w,
                stopped,
                calibration: s.calibration,
            };
            (p, h) = advance(p, h, speed, w, s.duration_s);
            t += s.duration_s;
            segments.push(plan);
        }
        if segments.is_empty() {
            segments.push(SegmentPlan {
                t0_s: 0.0,
                duration_s: f64::INFINITY,
                p0_s: p,
                h0_rad: h,
                speed_mps: 0.0,
                yaw_rate_rad_s: 0.0,
                stopped: true,
                calibration: false,
            });
        }
        Trajectory {
            segments,
            roll_rad: v.roll_deg.to_radians(),
            pitch_rad: v.pitch_deg.to_radians(),
        }
    }

    /// Index of the segment containing `t_s` (the last one after the end, the first before 0).
    pub fn segment_at(&self, t_s: f64) -> usize {
        let i = self.segments.partition_point(|s| s.t0_s <= t_s);
        i.saturating_sub(1)
    }

    /// The true vehicle state at `t_s` seconds after the start. After the last segment the
    /// vehicle stays where it is (stopped, no creep).
    pub fn state_at(&self, t_s: f64) -> VehicleState {
        let i = self.segment_at(t_s);
        let s = &self.segments[i];
        let last = i + 1 == self.segments.len();
        let tau = (t_s - s.t0_s).max(0.0);
        let (tau, moving) = if last && tau > s.duration_s {
            (s.duration_s, false)
        } else {
            (tau, true)
        };
        let (p, h) = advance(s.p0_s, s.h0_rad, s.speed_mps, s.yaw_rate_rad_s, tau);
        let (speed, w) = if moving {
            (s.speed_mps, s.yaw_rate_rad_s)
        } else {
            (0.0, 0.0)
        };
        VehicleState {
            position_s: p,
            velocity_s: Vector3::new(h.sin(), h.cos(), 0.0) * speed,
            heading_rad: h,
            yaw_rate_rad_s: w,
            roll_rad: self.roll_rad,
            pitch_rad: self.pitch_rad,
            segment: i,
            stopped: s.stopped || !moving,
        }
    }

    /// The first calibration stop, or else the first stop.
    pub fn calibration_stop(&self) -> Option<usize> {
        self.segments
            .iter()
            .position(|s| s.stopped && s.calibration)
            .or_else(|| self.segments.iter().position(|s| s.stopped))
    }

    /// Every calibration stop (segment indices, in time order).
    pub fn calibration_stops(&self) -> Vec<usize> {
        self.segments
            .iter()
            .enumerate()
            .filter(|(_, s)| s.stopped && s.calibration)
            .map(|(i, _)| i)
            .collect()
    }

    /// Total scheduled duration, s.
    pub fn duration_s(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.t0_s + s.duration_s)
    }
}

/// The mounting truth as matrices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountingTruth {
    /// Lever arm, vehicle frame, m.
    pub lever_arm_v: Vector3<f64>,
    /// `r_v_from_l = Rz(omega_z) Ry(omega_y) Rx(omega_x)`.
    pub r_v_from_l: Matrix3<f64>,
    /// (omega_x, omega_y, omega_z), rad.
    pub omega_rad: [f64; 3],
}

impl MountingTruth {
    /// From the scenario's mounting table.
    pub fn from_scenario(sc: &Scenario) -> Self {
        let m = &sc.mounting;
        let o = m.boresight_deg.map(f64::to_radians);
        MountingTruth {
            lever_arm_v: Vector3::new(m.lever_arm_m[0], m.lever_arm_m[1], m.lever_arm_m[2]),
            r_v_from_l: r_v_from_l(&Vector3::from(o)),
            omega_rad: o,
        }
    }

    /// Scanner origin (site frame, m) and `r_s_from_l` for a vehicle state.
    pub fn scanner_pose(&self, v: &VehicleState) -> (Vector3<f64>, Matrix3<f64>) {
        let r_s_from_v = v.r_s_from_v();
        (
            v.position_s + r_s_from_v * self.lever_arm_v,
            r_s_from_v * self.r_v_from_l,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(include_str!("../../config/sim/default.toml")).unwrap()
    }

    #[test]
    fn position_is_continuous_and_speed_matches() {
        let tr = Trajectory::from_scenario(&scenario());
        for s in &tr.segments {
            let a = tr.state_at(s.t0_s - 1e-6).position_s;
            let b = tr.state_at(s.t0_s + 1e-6).position_s;
            assert!((a - b).norm() < 1e-4, "jump at {}", s.t0_s);
        }
        for t in [0.5, 3.0, 7.5, 20.0] {
            let st = tr.state_at(t);
            let dt = 1e-4;
            let num =
                (tr.state_at(t + dt).position_s - tr.state_at(t - dt).position_s) / (2.0 * dt);
            if tr.segment_at(t - dt) == tr.segment_at(t + dt) {
                assert!(
                    (num - st.velocity_s).norm() < 1e-5,
                    "t {t}: {num} vs {}",
                    st.velocity_s
                );
            }
        }
    }

    #[test]
    fn heading_90_drives_east_and_upright_scanner_points_up() {
        let mut sc = scenario();
        sc.vehicle.start_heading_deg = 90.0;
        sc.vehicle.roll_deg = 0.0;
        sc.vehicle.pitch_deg = 0.0;
        sc.mounting.boresight_deg = [180.0, 0.0, 0.0];
        let tr = Trajectory::from_scenario(&sc);
        let st = tr.state_at(0.0);
        let fwd = st.r_s_from_v() * Vector3::x();
        assert!((fwd - Vector3::x()).norm() < 1e-12);
        let m = MountingTruth::from_scenario(&sc);
        let (_, r_s_from_l) = m.scanner_pose(&st);
        assert!((r_s_from_l * Vector3::z() - Vector3::z()).norm() < 1e-12);
    }
}
