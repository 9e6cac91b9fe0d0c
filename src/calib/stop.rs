//! The POS solution of a calibration stop: the average position and attitude over the scan
//! window, their spread, the POS's own reported accuracy (Group 2), its alignment (Group 1) and
//! time synchronisation (Group 7) status, with refusals when the stop is not fit to calibrate.
//!
//! Positions are geodetic (WGS-84); the attitude is `r_n_from_v` (conventions.md), averaged as
//! rotation matrices (the chordal mean, projected back on SO(3)), so heading wrap-around at
//! 0/360 deg costs nothing.

use nalgebra::{Matrix3, Rotation3, Vector3};
use onesite_core::GpsTime;
use serde::{Deserialize, Serialize};

/// Group 1 alignment status "full navigation".
pub const ALIGNMENT_FULL_NAVIGATION: u8 = 0;
/// Group 7 time synchronisation status "fully synchronised".
pub const TIME_SYNC_FULL: u8 = 2;

/// One POS navigation record (Group 1), in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavRecord {
    /// GPS time of the record.
    pub time: GpsTime,
    /// Geodetic latitude of the POS reference point (rad).
    pub lat_rad: f64,
    /// Longitude (rad).
    pub lon_rad: f64,
    /// Ellipsoidal height (m).
    pub alt_m: f64,
    /// Roll (rad).
    pub roll_rad: f64,
    /// Pitch (rad).
    pub pitch_rad: f64,
    /// Heading, clockwise from true north (rad).
    pub heading_rad: f64,
    /// Horizontal speed (m/s).
    pub speed_m_s: f64,
    /// Alignment status code (0 = full navigation).
    pub alignment: u8,
}

/// One POS performance record (Group 2): RMS errors, in SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerformanceRecord {
    /// GPS time of the record.
    pub time: GpsTime,
    /// Position RMS error north, east, down (m).
    pub position_rms_ned_m: Vector3<f64>,
    /// Roll, pitch, heading RMS error (rad).
    pub attitude_rms_rad: Vector3<f64>,
}

/// One POS time synchronisation record (Group 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeSyncRecord {
    /// GPS time of the PPS the record refers to.
    pub time: GpsTime,
    /// Time synchronisation status (2 = fully synchronised).
    pub status: u8,
}

/// The POS records of a session, each list in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PosRecords {
    /// Group 1 records.
    pub nav: Vec<NavRecord>,
    /// Group 2 records.
    pub performance: Vec<PerformanceRecord>,
    /// Group 7 records.
    pub time_sync: Vec<TimeSyncRecord>,
}

/// Limits of a usable stop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StopLimits {
    /// Largest distance of a position record from the mean (m).
    pub max_position_deviation_m: f64,
    /// Largest rotation of an attitude record from the mean (deg).
    pub max_attitude_deviation_deg: f64,
    /// Largest speed of any record (m/s).
    pub max_speed_m_s: f64,
    /// Fewest Group 1 records in the window.
    pub min_nav_records: usize,
    /// How far before and after the window Group 2 / Group 7 records are still used (s).
    pub status_margin_s: f64,
}

impl Default for StopLimits {
    fn default() -> Self {
        Self {
            max_position_deviation_m: 0.03,
            max_attitude_deviation_deg: 0.05,
            max_speed_m_s: 0.05,
            min_nav_records: 3,
            status_margin_s: 2.0,
        }
    }
}

/// The POS's reported accuracy over the stop (RMS, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosAccuracy {
    /// Position RMS north, east, down (m).
    pub position_ned_m: Vector3<f64>,
    /// Roll, pitch, heading RMS (rad).
    pub attitude_rad: Vector3<f64>,
}

/// The averaged POS solution of one stop.
#[derive(Debug, Clone, PartialEq)]
pub struct StopSolution {
    /// Start and end of the scan window.
    pub window: (GpsTime, GpsTime),
    /// Group 1 records averaged.
    pub nav_records: usize,
    /// Mean latitude (rad).
    pub lat_rad: f64,
    /// Mean longitude (rad).
    pub lon_rad: f64,
    /// Mean ellipsoidal height (m).
    pub alt_m: f64,
    /// Mean attitude, local level from vehicle.
    pub r_n_from_v: Rotation3<f64>,
    /// Roll, pitch, heading of the mean attitude (rad; heading in [0, 2 pi)).
    pub roll_pitch_heading_rad: Vector3<f64>,
    /// Standard deviation of the position records north, east, down (m).
    pub position_std_ned_m: Vector3<f64>,
    /// Largest distance of a position record from the mean (m).
    pub position_max_deviation_m: f64,
    /// Standard deviation of the attitude records as rotation-vector components in `v` (rad).
    pub attitude_std_rad: Vector3<f64>,
    /// Largest rotation of an attitude record from the mean (rad).
    pub attitude_max_deviation_rad: f64,
    /// Largest speed in the window (m/s).
    pub max_speed_m_s: f64,
    /// The POS's own reported accuracy (RMS over the window's Group 2 records).
    pub reported: PosAccuracy,
    /// Alignment status (0: every record in full navigation).
    pub alignment: u8,
    /// Time synchronisation status (2: fully synchronised throughout).
    pub time_sync: u8,
}

/// Why a stop cannot be used for calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StopError {
    /// Too few Group 1 records in the window.
    #[error("only {found} POS navigation records in the scan window {start} .. {end}, need {min}")]
    TooFewNavRecords {
        /// Records found.
        found: usize,
        /// Configured minimum.
        min: usize,
        /// Window start.
        start: GpsTime,
        /// Window end.
        end: GpsTime,
    },
    /// A record was not in full navigation.
    #[error("POS not aligned: alignment status {status} in {records} of {total} records (0 = full navigation needed)")]
    NotAligned {
        /// The worst (largest) status code seen.
        status: u8,
        /// Records not in full navigation.
        records: usize,
        /// Records in the window.
        total: usize,
    },
    /// The vehicle moved.
    #[error("vehicle moved during the scan: position {deviation_m:.3} m from the mean, limit {limit_m:.3} m")]
    Moved {
        /// Largest deviation (m).
        deviation_m: f64,
        /// Configured limit (m).
        limit_m: f64,
    },
    /// The vehicle turned.
    #[error("vehicle turned during the scan: attitude {deviation_deg:.4} deg from the mean, limit {limit_deg:.4} deg")]
    Turned {
        /// Largest deviation (deg).
        deviation_deg: f64,
        /// Configured limit (deg).
        limit_deg: f64,
    },
    /// A record reported a speed above the limit.
    #[error("vehicle moving during the scan: speed {speed_m_s:.3} m/s, limit {limit_m_s:.3} m/s")]
    Speed {
        /// Largest speed (m/s).
        speed_m_s: f64,
        /// Configured limit (m/s).
        limit_m_s: f64,
    },
    /// No Group 2 record near the window.
    #[error("no POS performance (Group 2) record within {margin_s} s of the scan window")]
    NoPerformanceRecords {
        /// Margin searched (s).
        margin_s: f64,
    },
    /// No Group 7 record near the window.
    #[error("no POS time-sync (Group 7) record within {margin_s} s of the scan window")]
    NoTimeSyncRecords {
        /// Margin searched (s).
        margin_s: f64,
    },
    /// The POS clock was not fully synchronised to GNSS time.
    #[error("POS time not synchronised: Group 7 status {status} (2 = fully synchronised needed)")]
    TimeNotSynchronised {
        /// The status seen (the first one that is not 2).
        status: u8,
    },
    /// The scanner's echo times were not locked to the PPS.
    #[error(
        "scanner time not PPS-locked: {unlocked} of {total} echoes without a PPS-locked GPS \
         time, {untimed} of them without any GPS time"
    )]
    ScannerNotPpsLocked {
        /// Echoes not locked: in holdover or without GPS time.
        unlocked: u64,
        /// Echoes in the scene, timed or not.
        total: u64,
        /// Echoes without any GPS time (counted in `unlocked`).
        untimed: u64,
    },
}

// WGS-84.
const A_M: f64 = 6_378_137.0;
const F: f64 = 1.0 / 298.257_223_563;

/// Meridian and prime-vertical radii of curvature at a latitude (m).
fn radii(lat_rad: f64) -> (f64, f64) {
    let e2 = F * (2.0 - F);
    let w = (1.0 - e2 * lat_rad.sin().powi(2)).sqrt();
    (A_M * (1.0 - e2) / (w * w * w), A_M / w)
}

fn wrap_pi(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
    t - std::f64::consts::PI
}

/// `r_n_from_v = Rz(heading) Ry(pitch) Rx(roll)`.
pub fn r_n_from_v(roll_rad: f64, pitch_rad: f64, heading_rad: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(roll_rad, pitch_rad, heading_rad)
}

/// The rotation nearest (Frobenius) to the mean of `rotations`.
pub fn mean_rotation(rotations: &[Rotation3<f64>]) -> Option<Rotation3<f64>> {
    if rotations.is_empty() {
        return None;
    }
    let m = rotations
        .iter()
        .fold(Matrix3::zeros(), |a, r| a + r.matrix())
        / rotations.len() as f64;
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Some(Rotation3::from_matrix_unchecked(u * d * v_t))
}

/// Averages the POS records in `window` and checks the stop against `limits`.
pub fn solve_stop(
    records: &PosRecords,
    window: (GpsTime, GpsTime),
    limits: &StopLimits,
) -> Result<StopSolution, StopError> {
    let (start, end) = window;
    let nav: Vec<&NavRecord> = records
        .nav
        .iter()
        .filter(|r| r.time >= start && r.time <= end)
        .collect();
    if nav.len() < limits.min_nav_records.max(1) {
        return Err(StopError::TooFewNavRecords {
            found: nav.len(),
            min: limits.min_nav_records.max(1),
            start,
            end,
        });
    }
    let not_aligned: Vec<u8> = nav
        .iter()
        .map(|r| r.alignment)
        .filter(|&a| a != ALIGNMENT_FULL_NAVIGATION)
        .collect();
    if let Some(&worst) = not_aligned.iter().max() {
        return Err(StopError::NotAligned {
            status: worst,
            records: not_aligned.len(),
            total: nav.len(),
        });
    }
    let max_speed = nav.iter().map(|r| r.speed_m_s).fold(0.0, f64::max);
    if max_speed > limits.max_speed_m_s {
        return Err(StopError::Speed {
            speed_m_s: max_speed,
            limit_m_s: limits.max_speed_m_s,
        });
    }

    // Position: mean in geodetic coordinates (longitudes relative to the first record),
    // deviations in metres north, east, down.
    let n = nav.len() as f64;
    let lon0 = nav[0].lon_rad;
    let lat = nav.iter().map(|r| r.lat_rad).sum::<f64>() / n;
    let dlon = nav.iter().map(|r| wrap_pi(r.lon_rad - lon0)).sum::<f64>() / n;
    let lon = wrap_pi(lon0 + dlon);
    let alt = nav.iter().map(|r| r.alt_m).sum::<f64>() / n;
    let (m_r, n_r) = radii(lat);
    let ned: Vec<Vector3<f64>> = nav
        .iter()
        .map(|r| {
            Vector3::new(
                (r.lat_rad - lat) * (m_r + alt),
                wrap_pi(r.lon_rad - lon) * (n_r + alt) * lat.cos(),
                -(r.alt_m - alt),
            )
        })
        .collect();
    let position_max = ned.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let position_std = ned
        .iter()
        .fold(Vector3::zeros(), |a, d| a + d.component_mul(d))
        .map(|s| (s / n).sqrt());
    if position_max > limits.max_position_deviation_m {
        return Err(StopError::Moved {
            deviation_m: position_max,
            limit_m: limits.max_position_deviation_m,
        });
    }

    // Attitude: chordal mean of r_n_from_v, deviations as rotation vectors in v.
    let rotations: Vec<Rotation3<f64>> = nav
        .iter()
        .map(|r| r_n_from_v(r.roll_rad, r.pitch_rad, r.heading_rad))
        .collect();
    let mean = mean_rotation(&rotations).unwrap_or_else(Rotation3::identity);
    let dev: Vec<Vector3<f64>> = rotations
        .iter()
        .map(|r| (mean.inverse() * r).scaled_axis())
        .collect();
    let attitude_max = dev.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let attitude_std = dev
        .iter()
        .fold(Vector3::zeros(), |a, d| a + d.component_mul(d))
        .map(|s| (s / n).sqrt());
    if attitude_max > limits.max_attitude_deviation_deg.to_radians() {
        return Err(StopError::Turned {
            deviation_deg: attitude_max.to_degrees(),
            limit_deg: limits.max_attitude_deviation_deg,
        });
    }
    let (roll, pitch, yaw) = mean.euler_angles();
    let heading = yaw.rem_euclid(std::f64::consts::TAU);

    let near = |t: GpsTime| {
        t.seconds_since(start) >= -limits.status_margin_s
            && end.seconds_since(t) >= -limits.status_margin_s
    };
    let perf: Vec<&PerformanceRecord> = records
        .performance
        .iter()
        .filter(|r| near(r.time))
        .collect();
    if perf.is_empty() {
        return Err(StopError::NoPerformanceRecords {
            margin_s: limits.status_margin_s,
        });
    }
    let rms = |f: &dyn Fn(&PerformanceRecord) -> Vector3<f64>| {
        perf.iter()
            .fold(Vector3::zeros(), |a, r| a + f(r).component_mul(&f(r)))
            .map(|s| (s / perf.len() as f64).sqrt())
    };
    let reported = PosAccuracy {
        position_ned_m: rms(&|r| r.position_rms_ned_m),
        attitude_rad: rms(&|r| r.attitude_rms_rad),
    };

    let sync: Vec<&TimeSyncRecord> = records.time_sync.iter().filter(|r| near(r.time)).collect();
    if sync.is_empty() {
        return Err(StopError::NoTimeSyncRecords {
            margin_s: limits.status_margin_s,
        });
    }
    if let Some(bad) = sync.iter().find(|r| r.status != TIME_SYNC_FULL) {
        return Err(StopError::TimeNotSynchronised { status: bad.status });
    }

    Ok(StopSolution {
        window,
        nav_records: nav.len(),
        lat_rad: lat,
        lon_rad: lon,
        alt_m: alt,
        r_n_from_v: mean,
        roll_pitch_heading_rad: Vector3::new(roll, pitch, heading),
        position_std_ned_m: position_std,
        position_max_deviation_m: position_max,
        attitude_std_rad: attitude_std,
        attitude_max_deviation_rad: attitude_max,
        max_speed_m_s: max_speed,
        reported,
        alignment: ALIGNMENT_FULL_NAVIGATION,
        time_sync: TIME_SYNC_FULL,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn nav(t_s: f64, heading_deg: f64) -> NavRecord {
        NavRecord {
            time: GpsTime::from_week_sow(2000, t_s),
            lat_rad: 45f64.to_radians(),
            lon_rad: 179.9999999f64.to_radians(),
            alt_m: 100.0,
            roll_rad: 0.5f64.to_radians(),
            pitch_rad: -1.0f64.to_radians(),
            heading_rad: heading_deg.to_radians(),
            speed_m_s: 0.001,
            alignment: 0,
        }
    }

    fn records(navs: Vec<NavRecord>) -> PosRecords {
        let t = navs[0].time;
        PosRecords {
            nav: navs,
            performance: vec![PerformanceRecord {
                time: t,
                position_rms_ned_m: Vector3::new(0.02, 0.02, 0.05),
                attitude_rms_rad: Vector3::new(0.005, 0.005, 0.02).map(f64::to_radians),
            }],
            time_sync: vec![TimeSyncRecord { time: t, status: 2 }],
        }
    }

    fn window() -> (GpsTime, GpsTime) {
        (
            GpsTime::from_week_sow(2000, 100.0),
            GpsTime::from_week_sow(2000, 110.0),
        )
    }

    #[test]
    fn averages_across_heading_and_longitude_wrap() {
        // Headings alternating 359.99 / 0.01 deg: the mean is 0, not 180.
        let mut navs: Vec<NavRecord> = (0..10)
            .map(|i| nav(100.0 + i as f64, if i % 2 == 0 { 359.99 } else { 0.01 }))
            .collect();
        for (i, r) in navs.iter_mut().enumerate() {
            // Longitudes straddling the antimeridian by a few millimetres.
            r.lon_rad = if i % 2 == 0 {
                179.99999999f64
            } else {
                -179.99999999f64
            }
            .to_radians();
        }
        let s = solve_stop(&records(navs), window(), &StopLimits::default()).unwrap();
        let h = s.roll_pitch_heading_rad.z.to_degrees();
        assert!(h.min(360.0 - h) < 1e-9, "heading {h}");
        assert_relative_eq!(
            s.roll_pitch_heading_rad.x,
            0.5f64.to_radians(),
            epsilon = 1e-9
        );
        assert_relative_eq!(
            s.roll_pitch_heading_rad.y,
            -1.0f64.to_radians(),
            epsilon = 1e-9
        );
        assert!((s.lon_rad.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!(s.position_max_deviation_m < 0.01);
        assert_relative_eq!(
            s.attitude_max_deviation_rad,
            0.01f64.to_radians(),
            epsilon = 1e-6
        );
        assert_eq!(s.nav_records, 10);
        assert_relative_eq!(s.reported.position_ned_m.z, 0.05, epsilon = 1e-12);
    }

    #[test]
    fn refuses_a_moving_turning_unaligned_or_unsynchronised_stop() {
        let base: Vec<NavRecord> = (0..10).map(|i| nav(100.0 + i as f64, 90.0)).collect();
        let limits = StopLimits::default();
        assert!(solve_stop(&records(base.clone()), window(), &limits).is_ok());

        let mut moved = base.clone();
        moved[9].lat_rad += 0.2 / 6.4e6;
        let err = solve_stop(&records(moved), window(), &limits).unwrap_err();
        assert!(matches!(err, StopError::Moved { deviation_m, .. } if deviation_m > 0.1));

        let mut turned = base.clone();
        turned[3].heading_rad += 0.5f64.to_radians();
        let err = solve_stop(&records(turned), window(), &limits).unwrap_err();
        assert!(matches!(err, StopError::Turned { deviation_deg, .. } if deviation_deg > 0.3));

        let mut fast = base.clone();
        fast[2].speed_m_s = 1.0;
        assert!(matches!(
            solve_stop(&records(fast), window(), &limits),
            Err(StopError::Speed { .. })
        ));

        let mut unaligned = base.clone();
        unaligned[4].alignment = 1;
        unaligned[5].alignment = 7;
        assert_eq!(
            solve_stop(&records(unaligned), window(), &limits).unwrap_err(),
            StopError::NotAligned {
                status: 7,
                records: 2,
                total: 10
            }
        );

        let mut unsynced = records(base.clone());
        unsynced.time_sync[0].status = 3;
        assert_eq!(
            solve_stop(&unsynced, window(), &limits).unwrap_err(),
            StopError::TimeNotSynchronised { status: 3 }
        );
        let mut no_perf = records(base.clone());
        no_perf.performance.clear();
        assert!(matches!(
            solve_stop(&no_perf, window(), &limits),
            Err(StopError::NoPerformanceRecords { .. })
        ));
        let late = (window().1.add_seconds(100.0), window().1.add_seconds(110.0));
        assert!(matches!(
            solve_stop(&records(base), late, &limits),
            Err(StopError::TooFewNavRecords { found: 0, .. })
        ));
    }

    #[test]
    fn mean_rotation_of_symmetric_perturbations_is_the_centre() {
        let centre = r_n_from_v(0.1, -0.2, 2.0);
        let rots: Vec<_> = [Vector3::x(), Vector3::y(), Vector3::z()]
            .iter()
            .flat_map(|a| [1.0, -1.0].map(|s| centre * Rotation3::new(a * (s * 0.01))))
            .collect();
        let m = mean_rotation(&rots).unwrap();
        assert!(m.angle_to(&centre) < 1e-9);
    }
}
