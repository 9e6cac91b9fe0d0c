//! The GNSS time source stepper: a PPS edge at every whole GPS second, and ZDA, GGA and RMC
//! for that edge `nmea_delay_s` later, as a pure function of simulated time. The PPS edge is
//! an event of its own (a pseudo-terminal has no DCD line to carry it).

use crate::pos_model::PosModel;
use crate::scenario::{Scenario, Window};
use onesite_core::GpsTime;
use onesite_nmea::{
    encode_gga, encode_rmc, encode_zda, Date, GgaFields, RmcFields, Talker, NS_PER_DAY,
};

/// Geoid separation the simulated receiver reports, m.
pub const GEOID_SEPARATION_M: f64 = 45.0;

/// One output of the time source.
#[derive(Debug, Clone, PartialEq)]
pub enum GnssEvent {
    /// A PPS edge at this GPS time (the true edge; what a PPS device would timestamp).
    Pps {
        /// Simulated time of the edge, s after the start.
        t_s: f64,
        /// GPS time of the edge.
        gps: GpsTime,
    },
    /// NMEA sentences (complete lines with CR LF) written at `t_s`.
    Nmea {
        /// Simulated time of the write, s after the start.
        t_s: f64,
        /// The lines.
        text: String,
    },
}

/// The receiver's position and velocity at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Latitude, degrees (WGS-84).
    pub latitude_deg: f64,
    /// Longitude, degrees (WGS-84).
    pub longitude_deg: f64,
    /// Height above the WGS-84 ellipsoid, m.
    pub height_m: f64,
    /// Speed over ground, m/s.
    pub speed_m_s: f64,
    /// Course over ground, degrees from true north, when moving (above 0.1 m/s).
    pub course_deg: Option<f64>,
}

/// The stepper.
pub struct GnssSim {
    model: PosModel,
    start: GpsTime,
    start_offset_ns: i64,
    leap_s: i32,
    delay_s: f64,
    /// Windows without PPS edges.
    pps_lost: Vec<Window>,
    next_edge: i64,
    next_nmea: i64,
    t_s: f64,
    satellites: u8,
}

impl GnssSim {
    /// A stepper at time 0 (the first edge is the first whole GPS second at or after the start).
    pub fn new(sc: &Scenario, seed: u64) -> Self {
        let start = GpsTime::from_week_sow(sc.start.gps_week, sc.start.sow_s);
        let first = (start.ns() + 999_999_999).div_euclid(1_000_000_000);
        let start_offset_ns = first * 1_000_000_000 - start.ns();
        GnssSim {
            model: PosModel::new(sc, seed),
            start,
            start_offset_ns,
            leap_s: sc.gnss.leap_seconds,
            delay_s: sc.gnss.nmea_delay_s,
            pps_lost: sc.faults.pps_lost_windows(),
            next_edge: 0,
            next_nmea: 0,
            t_s: 0.0,
            satellites: sc.pos.satellites,
        }
    }

    fn edge_t_s(&self, k: i64) -> f64 {
        (self.start_offset_ns as f64) * 1e-9 + k as f64
    }

    fn gps_of(&self, t_s: f64) -> GpsTime {
        GpsTime::from_ns(self.start.ns() + (t_s * 1e9).round() as i64)
    }

    fn lost(&self, t_s: f64) -> bool {
        self.pps_lost.iter().any(|w| w.contains(t_s))
    }

    /// The receiver's fix at simulated time `t_s` (what its sentences and gpsd's `TPV` carry).
    pub fn fix_at(&self, t_s: f64) -> Fix {
        let pose = self.model.true_pose(t_s);
        let st = self.model.trajectory().state_at(t_s);
        let speed = st.velocity_s.norm();
        Fix {
            latitude_deg: pose.lat_lon_h[0],
            longitude_deg: pose.lat_lon_h[1],
            height_m: pose.lat_lon_h[2],
            speed_m_s: speed,
            course_deg: (speed > 0.1).then(|| st.heading_rad.to_degrees().rem_euclid(360.0)),
        }
    }

    /// GPS - UTC, s, as the receiver reports it.
    pub fn leap_seconds(&self) -> i32 {
        self.leap_s
    }

    /// The satellites the receiver uses.
    pub fn satellites(&self) -> u8 {
        self.satellites
    }

    /// The three sentences for the edge at `edge_t_s`.
    pub fn sentences(&self, edge_t_s: f64) -> String {
        let gps = self.gps_of(edge_t_s);
        // the receiver's own leap count, not the library's table
        let utc_ns = i128::from(gps.ns())
            + i128::from(onesite_core::time::GPS_EPOCH_UNIX_S) * 1_000_000_000
            - i128::from(self.leap_s) * 1_000_000_000;
        let days = utc_ns.div_euclid(i128::from(NS_PER_DAY)) as i64;
        let tod = utc_ns.rem_euclid(i128::from(NS_PER_DAY)) as u64;
        let date = Date::from_days_since_unix_epoch(days)
            .unwrap_or_else(|| Date::new(1980, 1, 6).expect("valid date"));
        let fix = self.fix_at(edge_t_s);
        let mut text = encode_zda(date, tod);
        text.push_str(&encode_gga(&GgaFields {
            talker: Talker::GP,
            time_of_day_ns: tod,
            latitude_deg: fix.latitude_deg,
            longitude_deg: fix.longitude_deg,
            quality: 4,
            satellites: u32::from(self.satellites),
            hdop: 0.8,
            altitude_m: fix.height_m - GEOID_SEPARATION_M,
            geoid_separation_m: GEOID_SEPARATION_M,
        }));
        text.push_str(&encode_rmc(&RmcFields {
            talker: Talker::GP,
            time_of_day_ns: tod,
            date,
            valid: true,
            latitude_deg: fix.latitude_deg,
            longitude_deg: fix.longitude_deg,
            speed_knots: fix.speed_m_s * 3600.0 / 1852.0,
            course_deg: fix.course_deg,
        }));
        text
    }

    /// Advances to `t_end_s`, returning the events in time order.
    pub fn advance_to(&mut self, t_end_s: f64) -> Vec<GnssEvent> {
        let mut out = Vec::new();
        loop {
            let te = self.edge_t_s(self.next_edge);
            let tn = self.edge_t_s(self.next_nmea) + self.delay_s;
            let t = te.min(tn);
            if t >= t_end_s {
                break;
            }
            self.t_s = t;
            if te <= tn {
                self.next_edge += 1;
                if !self.lost(te) {
                    out.push(GnssEvent::Pps {
                        t_s: te,
                        gps: self.gps_of(te),
                    });
                }
            } else {
                let edge = self.edge_t_s(self.next_nmea);
                self.next_nmea += 1;
                out.push(GnssEvent::Nmea {
                    t_s: tn,
                    text: self.sentences(edge),
                });
            }
        }
        self.t_s = self.t_s.max(t_end_s);
        out
    }
}
