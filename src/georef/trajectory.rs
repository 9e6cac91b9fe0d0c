//! The POS trajectory interpolated at any GPS time inside it: the position of the POS
//! reference point in ECEF (frame `e`) linearly between two Group 1 records, and the attitude
//! `r_e_from_v` by spherical linear interpolation (slerp) of the rotation, never per angle.
//!
//! conventions.md's direct georeferencing reads
//! `x_e = p_e(t) + r_e_from_n(lat(t), lon(t)) * r_n_from_v(t) * x_v`. Each record's
//! `r_e_from_v = r_e_from_n(lat, lon) * r_n_from_v(roll, pitch, heading)` is formed once and the
//! product is slerped: it differs from slerping `r_n_from_v` alone and evaluating `r_e_from_n`
//! at the interpolated latitude and longitude by at most the turn of the local level frame
//! between two records (speed x interval / Earth radius: 8e-9 rad at 10 m/s and 200 Hz, under
//! 1 micrometre at 100 m range; `tests/georef.rs` checks this against the formula itself).
//! Heading wrap-around at 0/360 deg and the roll/pitch/heading coupling cost nothing.
//!
//! Echoes come in time order, so the lookup keeps the current interval and its slerp
//! constants (a cursor), moving forwards or searching only when the time leaves it.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use onesite_core::geodesy::{geodetic_to_ecef, r_e_from_n, Geodetic};
use onesite_core::GpsTime;

use crate::calib::stop::{r_n_from_v, NavRecord};

/// Default largest gap between two navigation records interpolated across, s (the POS LV
/// sends Group 1 at up to 200 Hz; a longer gap is a lost stretch, not a pose).
pub const DEFAULT_MAX_GAP_S: f64 = 0.1;

/// Why a trajectory cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// Fewer than two navigation records.
    #[error("the POS recording holds {records} navigation records (Group 1); at least 2 are needed to interpolate")]
    TooFewRecords {
        /// Records found.
        records: usize,
    },
}

/// The pose of the POS reference point at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position in `e`, m.
    pub p_e_m: Vector3<f64>,
    /// Attitude: `x_e - p_e = r_e_from_v * x_v`.
    pub r_e_from_v: Matrix3<f64>,
}

/// Constants of the current interval `[i, i + 1]`.
#[derive(Debug, Clone, Copy)]
struct Interval {
    i: usize,
    t0_ns: i64,
    inv_dt_per_ns: f64,
    p0: Vector3<f64>,
    dp: Vector3<f64>,
    q0: UnitQuaternion<f64>,
    /// Unit axis of `q0^-1 q1` (in the frame after `q0`).
    axis: Vector3<f64>,
    /// Its angle, rad.
    angle: f64,
    /// The records are further apart than the gap limit: no pose inside.
    gap: bool,
}

/// A POS trajectory: time-ordered records with their ECEF position and `r_e_from_v`.
#[derive(Debug, Clone)]
pub struct Trajectory {
    times_ns: Vec<i64>,
    p_e_m: Vec<Vector3<f64>>,
    q_e_from_v: Vec<UnitQuaternion<f64>>,
    max_gap_ns: i64,
    current: Option<Interval>,
}

impl Trajectory {
    /// From Group 1 records (any order; records with equal times keep the first). Intervals
    /// longer than `max_gap_s` are not interpolated across.
    pub fn from_nav(nav: &[NavRecord], max_gap_s: f64) -> Result<Self, TrajectoryError> {
        let mut recs: Vec<&NavRecord> = nav.iter().collect();
        recs.sort_by_key(|r| r.time);
        recs.dedup_by_key(|r| r.time);
        if recs.len() < 2 {
            return Err(TrajectoryError::TooFewRecords {
                records: recs.len(),
            });
        }
        let mut times_ns = Vec::with_capacity(recs.len());
        let mut p_e_m = Vec::with_capacity(recs.len());
        let mut q_e_from_v: Vec<UnitQuaternion<f64>> = Vec::with_capacity(recs.len());
        for r in recs {
            let g = Geodetic::new(r.lat_rad, r.lon_rad, r.alt_m);
            let r_e_from_v = r_e_from_n(r.lat_rad, r.lon_rad)
                * r_n_from_v(r.roll_rad, r.pitch_rad, r.heading_rad).matrix();
            let mut q = UnitQuaternion::from_matrix(&r_e_from_v);
            // Same hemisphere as the previous record: slerp takes the short way.
            if let Some(prev) = q_e_from_v.last() {
                if prev.coords.dot(&q.coords) < 0.0 {
                    q = UnitQuaternion::new_unchecked(-q.into_inner());
                }
            }
            times_ns.push(r.time.ns());
            p_e_m.push(geodetic_to_ecef(&g).0);
            q_e_from_v.push(q);
        }
        Ok(Self {
            times_ns,
            p_e_m,
            q_e_from_v,
            max_gap_ns: (max_gap_s * 1e9).round() as i64,
            current: None,
        })
    }

    /// First and last record times.
    pub fn span(&self) -> (GpsTime, GpsTime) {
        (
            GpsTime::from_ns(self.times_ns[0]),
            GpsTime::from_ns(self.times_ns[self.times_ns.len() - 1]),
        )
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.times_ns.len()
    }

    /// Always false (a trajectory has at least two records).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Position of the first record, m in `e` (a reference point for the cloud's offset).
    pub fn first_position_e_m(&self) -> Vector3<f64> {
        self.p_e_m[0]
    }

    fn interval(&self, i: usize) -> Interval {
        let (t0, t1) = (self.times_ns[i], self.times_ns[i + 1]);
        // In i128: two records of a hostile recording can be more than i64::MAX ns apart.
        let dt_ns = i128::from(t1) - i128::from(t0);
        let q0 = self.q_e_from_v[i];
        let rel = q0.inverse() * self.q_e_from_v[i + 1];
        let (axis, angle) = rel
            .axis_angle()
            .map_or((Vector3::x(), 0.0), |(a, ang)| (a.into_inner(), ang));
        Interval {
            i,
            t0_ns: t0,
            inv_dt_per_ns: 1.0 / dt_ns as f64,
            p0: self.p_e_m[i],
            dp: self.p_e_m[i + 1] - self.p_e_m[i],
            q0,
            axis,
            angle,
            gap: dt_ns > i128::from(self.max_gap_ns),
        }
    }

    /// Index `i` of the interval `[t_i, t_i+1]` holding `t_ns`, if any.
    fn find(&self, t_ns: i64) -> Option<usize> {
        let n = self.times_ns.len();
        if t_ns < self.times_ns[0] || t_ns > self.times_ns[n - 1] {
            return None;
        }
        // First index whose time is > t, minus one; the last record belongs to the last
        // interval.
        let k = self.times_ns.partition_point(|&x| x <= t_ns);
        Some(k.saturating_sub(1).min(n - 2))
    }

    /// The pose at `t`, or `None` when `t` is outside the records or inside a gap longer than
    /// the limit.
    #[inline]
    pub fn pose_at(&mut self, t: GpsTime) -> Option<Pose> {
        let t_ns = t.ns();
        let iv = match self.current {
            Some(iv) if t_ns >= iv.t0_ns && t_ns <= self.times_ns[iv.i + 1] => iv,
            _ => {
                let i = self.next_interval(t_ns)?;
                let iv = self.interval(i);
                self.current = Some(iv);
                iv
            }
        };
        if iv.gap {
            return None;
        }
        let s = (t_ns - iv.t0_ns) as f64 * iv.inv_dt_per_ns;
        let (sin, cos) = (0.5 * s * iv.angle).sin_cos();
        let step = UnitQuaternion::new_unchecked(Quaternion::from_parts(cos, iv.axis * sin));
        let q = iv.q0 * step;
        Some(Pose {
            p_e_m: iv.p0 + iv.dp * s,
            r_e_from_v: *q.to_rotation_matrix().matrix(),
        })
    }

    /// The interval after the current one when `t_ns` is in it (the common case), else a
    /// search.
    fn next_interval(&self, t_ns: i64) -> Option<usize> {
        if let Some(iv) = self.current {
            let j = iv.i + 1;
            if j + 1 < self.times_ns.len()
                && t_ns >= self.times_ns[j]
                && t_ns <= self.times_ns[j + 1]
            {
                return Some(j);
            }
        }
        self.find(t_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(sow: f64, lat_deg: f64, heading_deg: f64) -> NavRecord {
        NavRecord {
            time: GpsTime::from_week_sow(2400, sow),
            lat_rad: lat_deg.to_radians(),
            lon_rad: 16f64.to_radians(),
            alt_m: 200.0,
            roll_rad: 0.01,
            pitch_rad: -0.02,
            heading_rad: heading_deg.to_radians(),
            speed_m_s: 0.0,
            alignment: 0,
        }
    }

    #[test]
    fn ends_and_midpoints_interpolate_position_and_heading_across_north() {
        let nav = [rec(100.0, 48.0, 359.0), rec(100.01, 48.000001, 1.0)];
        let mut tr = Trajectory::from_nav(&nav, 0.1).unwrap();
        let p0 = tr.pose_at(nav[0].time).unwrap();
        let p1 = tr.pose_at(nav[1].time).unwrap();
        let mid = tr.pose_at(GpsTime::from_week_sow(2400, 100.005)).unwrap();
        assert!((mid.p_e_m - (p0.p_e_m + p1.p_e_m) / 2.0).norm() < 1e-9);
        // Heading through 0 deg, not back through 180.
        let lat = nav[0].lat_rad;
        let want = r_e_from_n(lat, nav[0].lon_rad) * r_n_from_v(0.01, -0.02, 0.0).matrix();
        assert!((mid.r_e_from_v - want).amax() < 1e-6, "{}", mid.r_e_from_v);
        let want0 =
            r_e_from_n(lat, nav[0].lon_rad) * r_n_from_v(0.01, -0.02, 359f64.to_radians()).matrix();
        assert!((p0.r_e_from_v - want0).amax() < 1e-12);
        assert!(tr.pose_at(GpsTime::from_week_sow(2400, 99.999)).is_none());
        assert!(tr.pose_at(GpsTime::from_week_sow(2400, 100.011)).is_none());
    }

    #[test]
    fn gaps_longer_than_the_limit_give_no_pose_and_searches_go_back() {
        let nav = [
            rec(10.0, 48.0, 10.0),
            rec(10.01, 48.0, 10.0),
            rec(11.0, 48.0, 10.0),
            rec(11.01, 48.0, 10.0),
        ];
        let mut tr = Trajectory::from_nav(&nav, 0.1).unwrap();
        assert!(tr.pose_at(GpsTime::from_week_sow(2400, 11.005)).is_some());
        assert!(tr.pose_at(GpsTime::from_week_sow(2400, 10.5)).is_none());
        assert!(tr.pose_at(GpsTime::from_week_sow(2400, 10.005)).is_some());
        assert_eq!(
            Trajectory::from_nav(&nav[..1], 0.1).unwrap_err(),
            TrajectoryError::TooFewRecords { records: 1 }
        );
    }

    #[test]
    fn records_further_apart_than_i64_ns_give_no_pose_not_an_overflow() {
        let mut nav = [rec(10.0, 48.0, 10.0), rec(10.0, 48.0, 10.0)];
        nav[0].time = GpsTime::from_ns(-5_000_000_000_000_000_000);
        nav[1].time = GpsTime::from_ns(5_000_000_000_000_000_000);
        let mut tr = Trajectory::from_nav(&nav, 0.1).unwrap();
        assert!(tr.pose_at(GpsTime::from_ns(0)).is_none());
        assert!(tr.pose_at(nav[1].time).is_none());
    }
}
