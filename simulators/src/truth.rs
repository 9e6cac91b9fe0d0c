//! `truth.toml`: what the simulation really did, for tests and for judging a calibration:
//! the mounting truth (angles, matrix, quaternion), target centres, the POS errors applied at
//! every stop, the scanner clock parameters, the survey errors and the faults.

use crate::pos_model::PosModel;
use crate::scanner::clock::{time_unit_hi_prec_s, TIME_UNIT_S};
use crate::scenario::{Faults, FieldOfView, Scenario};
use crate::survey_out::SurveyFiles;
use crate::trajectory::MountingTruth;
use crate::world::World;
use nalgebra::{Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// The truth file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Truth {
    /// Scenario name.
    pub scenario: String,
    /// Seed used.
    pub seed: u64,
    /// Site origin.
    pub site: SiteTruth,
    /// Mounting truth.
    pub mounting: MountingOut,
    /// The POS's datum offset against the survey (north, east, down, m), added to every POS
    /// position on top of each stop's own error.
    #[serde(default)]
    pub pos_datum_offset_ned_m: [f64; 3],
    /// Scanner clock.
    pub clock: ClockTruth,
    /// GNSS time source.
    pub gnss: GnssTruth,
    /// What `capture` wrote (absent for live runs).
    #[serde(default)]
    pub capture: Option<CaptureTruth>,
    /// Every stop of the trajectory.
    #[serde(rename = "stop")]
    pub stops: Vec<StopTruth>,
    /// Every target (occluded ones too).
    #[serde(rename = "target")]
    pub targets: Vec<TargetOut>,
    /// Survey errors.
    pub survey: Option<SurveyTruth>,
    /// Faults in force.
    pub faults: Faults,
}

/// Site origin.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SiteTruth {
    /// Latitude, deg.
    pub origin_lat_deg: f64,
    /// Longitude, deg.
    pub origin_lon_deg: f64,
    /// Ellipsoidal height, m.
    pub origin_height_m: f64,
}

/// Mounting truth: `x_v = r_v_from_l * x_l + lever_arm_m`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MountingOut {
    /// Lever arm, vehicle frame, m.
    pub lever_arm_m: [f64; 3],
    /// (omega_x, omega_y, omega_z), deg; `r_v_from_l = Rz(omega_z) Ry(omega_y) Rx(omega_x)`.
    pub boresight_deg: [f64; 3],
    /// `r_v_from_l`, row-major.
    pub r_v_from_l: [[f64; 3]; 3],
    /// Unit quaternion of `r_v_from_l`, (w, x, y, z).
    pub quaternion_wxyz: [f64; 4],
}

/// Scanner clock truth.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ClockTruth {
    /// Internal seconds at the simulation start.
    pub offset_s: f64,
    /// Rate error, ppm (positive: fast).
    pub drift_ppm: f64,
    /// Nominal `time_unit`, s (as written in `units`).
    pub time_unit_s: f64,
    /// Nominal `time_unit_hi_prec`, s.
    pub time_unit_hi_prec_s: f64,
    /// PPS latch jitter (1 sigma), ns.
    pub pps_jitter_ns: f64,
    /// Delay of `pps_sync` packets after their edge, s.
    pub pps_report_delay_s: f64,
}

/// GNSS time-source truth.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GnssTruth {
    /// GPS - UTC, s.
    pub leap_seconds: i32,
    /// NMEA delay after the PPS edge, s.
    pub nmea_delay_s: f64,
}

/// What a capture contains.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CaptureTruth {
    /// Index of the captured stop.
    pub stop_index: usize,
    /// GPS week of the capture start.
    pub gps_week: u32,
    /// Capture start, GPS seconds of week.
    pub start_sow_s: f64,
    /// Capture end, GPS seconds of week.
    pub end_sow_s: f64,
    /// First shot of the frame scan, GPS seconds of week.
    pub scan_start_sow_s: f64,
    /// Last shot of the frame scan, GPS seconds of week.
    pub scan_end_sow_s: f64,
    /// Frame scan pattern.
    pub frame_scan: FieldOfView,
    /// Shots written.
    pub shots: u64,
    /// Echoes written.
    pub echoes: u64,
    /// Files written (relative to the capture directory).
    pub files: Vec<String>,
}

/// One stop.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StopTruth {
    /// Segment index.
    pub index: usize,
    /// A calibration stop.
    pub calibration: bool,
    /// Its rank among the calibration stops (0, 1, ...); absent for other stops.
    #[serde(default)]
    pub calibration_index: Option<usize>,
    /// Start, GPS seconds of week.
    pub start_sow_s: f64,
    /// End, GPS seconds of week.
    #[serde(default)]
    pub end_sow_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// True heading during the stop, deg (as `rph_deg[2]`).
    #[serde(default)]
    pub heading_deg: f64,
    /// True POS reference point (stop start), ECEF, m.
    pub position_ecef_m: [f64; 3],
    /// True latitude, longitude (deg), ellipsoidal height (m).
    pub lat_lon_h: [f64; 3],
    /// True roll, pitch, heading in the local NED frame, deg.
    pub rph_deg: [f64; 3],
    /// True scanner origin, ECEF, m.
    pub scanner_origin_ecef_m: [f64; 3],
    /// Static position error the POS reports during this stop (north, east, down), m.
    pub position_error_ned_m: [f64; 3],
    /// Static attitude error (roll, pitch, heading), deg.
    pub attitude_error_deg: [f64; 3],
    /// Position RMS reported in Group 2 once aligned (north, east, down), m.
    pub reported_position_rms_m: [f64; 3],
    /// Attitude RMS reported in Group 2 once aligned (roll, pitch, heading), deg.
    pub reported_attitude_rms_deg: [f64; 3],
}

/// One target.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TargetOut {
    /// Id.
    pub id: String,
    /// Centre, ECEF, m.
    pub ecef_m: [f64; 3],
    /// Centre, site frame (ENU at the origin), m.
    pub site_m: [f64; 3],
    /// Unit normal, site frame.
    pub normal_site: [f64; 3],
    /// Radius, m.
    pub radius_m: f64,
    /// Hidden from the scanner by a fault.
    pub occluded: bool,
}

/// Survey errors.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SurveyTruth {
    /// Error applied to the station mark written (north, east, down), m.
    pub station_error_ned_m: [f64; 3],
    /// Backsight azimuth written, deg.
    pub backsight_azimuth_deg: f64,
    /// Angle noise, arcsec.
    pub angle_sigma_arcsec: f64,
    /// Distance noise, m + ppm.
    pub distance_sigma_m: f64,
    /// Distance noise, ppm.
    pub distance_sigma_ppm: f64,
}

fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Builds the truth of a scenario run with `seed`.
pub fn build_truth(
    sc: &Scenario,
    seed: u64,
    survey: Option<&SurveyFiles>,
    capture: Option<CaptureTruth>,
) -> Truth {
    let world = World::from_scenario(sc);
    let m = MountingTruth::from_scenario(sc);
    let pos = PosModel::new(sc, seed);
    let tr = pos.trajectory();
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m.r_v_from_l));
    let r = m.r_v_from_l;
    let calibration_stops = tr.calibration_stops();
    let stops = tr
        .segments
        .iter()
        .enumerate()
        .filter(|(_, s)| s.stopped)
        .map(|(i, s)| {
            let p = pos.true_pose(s.t0_s);
            let (o_s, _) = m.scanner_pose(&tr.state_at(s.t0_s));
            let e = pos.segment_errors()[i];
            let sow = |t: f64| (sc.start.sow_s + t).rem_euclid(604_800.0);
            StopTruth {
                index: i,
                calibration: s.calibration,
                calibration_index: calibration_stops.iter().position(|&c| c == i),
                start_sow_s: sow(s.t0_s),
                end_sow_s: sow(s.t0_s + s.duration_s),
                duration_s: s.duration_s,
                heading_deg: p.rph_deg[2],
                position_ecef_m: arr(&p.position_e),
                lat_lon_h: p.lat_lon_h,
                rph_deg: p.rph_deg,
                scanner_origin_ecef_m: arr(&world.site.ecef_of_enu(&o_s).0),
                position_error_ned_m: e.position_ned_m,
                attitude_error_deg: e.attitude_deg,
                reported_position_rms_m: sc.pos.reported_position_rms_m,
                reported_attitude_rms_deg: sc.pos.reported_attitude_rms_deg,
            }
        })
        .collect();
    Truth {
        scenario: sc.name.clone(),
        seed,
        site: SiteTruth {
            origin_lat_deg: sc.site.origin_lat_deg,
            origin_lon_deg: sc.site.origin_lon_deg,
            origin_height_m: sc.site.origin_height_m,
        },
        mounting: MountingOut {
            lever_arm_m: sc.mounting.lever_arm_m,
            boresight_deg: sc.mounting.boresight_deg,
            r_v_from_l: [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
        },
        pos_datum_offset_ned_m: sc.pos.datum_offset_m,
        clock: ClockTruth {
            offset_s: sc.scanner.clock_offset_s,
            drift_ppm: sc.scanner.clock_drift_ppm,
            time_unit_s: f64::from(TIME_UNIT_S),
            time_unit_hi_prec_s: f64::from(time_unit_hi_prec_s()),
            pps_jitter_ns: sc.scanner.pps_jitter_ns,
            pps_report_delay_s: sc.scanner.pps_report_delay_s,
        },
        gnss: GnssTruth {
            leap_seconds: sc.gnss.leap_seconds,
            nmea_delay_s: sc.gnss.nmea_delay_s,
        },
        capture,
        stops,
        targets: world
            .targets
            .iter()
            .map(|t| TargetOut {
                id: t.id.clone(),
                ecef_m: arr(&t.center_e),
                site_m: arr(&t.center_s),
                normal_site: arr(&t.normal_s),
                radius_m: t.radius_m,
                occluded: t.occluded,
            })
            .collect(),
        survey: survey.map(|s| SurveyTruth {
            station_error_ned_m: s.station_error_ned_m,
            backsight_azimuth_deg: s.backsight_azimuth_deg,
            angle_sigma_arcsec: sc.survey.angle_sigma_arcsec,
            distance_sigma_m: sc.survey.distance_sigma_m,
            distance_sigma_ppm: sc.survey.distance_sigma_ppm,
        }),
        faults: sc.faults.clone(),
    }
}

impl Truth {
    /// The TOML text.
    pub fn to_toml(&self) -> String {
        let mut s = String::from(
            "# onesite-sim truth: what the simulation did. Frames: conventions.md; site frame = ENU\n\
             # tangent frame at the site origin. Angles in degrees, distances in metres.\n",
        );
        // All fields are plain numbers, strings and tables: serialisation cannot fail.
        s.push_str(&toml::to_string(self).unwrap_or_default());
        s
    }
}
