//! What the simulated gpsd reports (`servers::gpsd` sends it): pure functions of the simulated
//! receiver, the scenario's host-clock error and a seeded jitter.
//!
//! Time: gpsd serves time to the host, whose clock runs in real time whatever the simulation's
//! speed, so the simulated gpsd's GNSS time is real UTC: the PPS edge of UTC second `k` happens
//! when the host clock reads `k s + host_clock_error_s` and gpsd stamps it with that reading
//! plus a Gaussian jitter (`host_pps_jitter_s`), as the kernel would. A daemon that locks on it
//! measures `host_clock_error_s` (host minus GNSS). Positions follow the simulated vehicle at
//! the simulated time of the report; PPS reports stop while the scenario's `pps_lost` window
//! covers the simulated time.

use onesite_gpsd::{Device, Devices, FixMode, Report, TimePair, Tpv, Version, Watch};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::gnss::GnssSim;
use crate::scenario::{Scenario, Window};

const NS_PER_S: i64 = 1_000_000_000;

/// The report source of the simulated gpsd.
pub struct GpsdFeed {
    receiver: GnssSim,
    device: String,
    error_ns: i64,
    jitter: Normal<f64>,
    rng: ChaCha8Rng,
    pps_lost: Vec<Window>,
}

impl GpsdFeed {
    /// The feed of `scenario` with `seed`; `device` is the path gpsd names in its reports.
    pub fn new(scenario: &Scenario, seed: u64, device: &str) -> Self {
        let g = &scenario.gnss;
        let sigma_ns = (g.host_pps_jitter_s * 1e9).abs();
        GpsdFeed {
            receiver: GnssSim::new(scenario, seed),
            device: device.to_owned(),
            error_ns: (g.host_clock_error_s * 1e9).round() as i64,
            jitter: Normal::new(0.0, sigma_ns).unwrap_or_else(|_| {
                Normal::new(0.0, 0.0).expect("a zero standard deviation is valid")
            }),
            rng: crate::rng::stream(seed, "gnss.gpsd.jitter"),
            pps_lost: scenario.faults.pps_lost_windows(),
        }
    }

    /// The host clock reading (ns) at the true edge of UTC second `utc_s`.
    pub fn edge_host_ns(&self, utc_s: i64) -> i64 {
        utc_s.saturating_mul(NS_PER_S).saturating_add(self.error_ns)
    }

    /// The first UTC second whose edge is after host time `host_ns`.
    pub fn next_second_after(&self, host_ns: i64) -> i64 {
        host_ns
            .saturating_sub(self.error_ns)
            .div_euclid(NS_PER_S)
            .saturating_add(1)
    }

    /// Whether PPS is lost at simulated time `t_s`.
    pub fn pps_lost(&self, t_s: f64) -> bool {
        self.pps_lost.iter().any(|w| w.contains(t_s))
    }

    /// The `PPS` report of UTC second `utc_s` (draws one jitter sample).
    pub fn pps(&mut self, utc_s: i64) -> Report {
        let noise = self.jitter.sample(&mut self.rng).round() as i64;
        let clock = self.edge_host_ns(utc_s).saturating_add(noise);
        Report::Pps(TimePair {
            device: Some(self.device.clone()),
            real_sec: utc_s,
            real_nsec: 0,
            clock_sec: clock.div_euclid(NS_PER_S),
            clock_nsec: clock.rem_euclid(NS_PER_S),
            precision: Some(-20),
            ..TimePair::default()
        })
    }

    /// The `TPV` of the fix of UTC second `utc_s`, at simulated time `t_s`.
    pub fn tpv(&self, utc_s: i64, t_s: f64) -> Report {
        let fix = self.receiver.fix_at(t_s);
        let msl = fix.height_m - crate::gnss::GEOID_SEPARATION_M;
        Report::Tpv(Tpv {
            device: Some(self.device.clone()),
            mode: FixMode::ThreeD,
            time_unix_ns: Some(utc_s.saturating_mul(NS_PER_S)),
            leapseconds: Some(self.receiver.leap_seconds()),
            ept: Some(0.005),
            lat: Some(round_to(fix.latitude_deg, 1e9)),
            lon: Some(round_to(fix.longitude_deg, 1e9)),
            alt_hae_m: Some(round_to(fix.height_m, 1e3)),
            alt_msl_m: Some(round_to(msl, 1e3)),
            alt: Some(round_to(msl, 1e3)),
            track: fix.course_deg.map(|c| round_to(c, 1e4)),
            speed: Some(round_to(fix.speed_m_s, 1e3)),
            ..Tpv::default()
        })
    }

    /// The greeting: gpsd's `VERSION`.
    pub fn version() -> Report {
        Report::Version(Version {
            release: "onesite-sim".into(),
            rev: None,
            proto_major: onesite_gpsd::PROTO_MAJOR,
            proto_minor: 14,
        })
    }
}

/// The answer to a `?WATCH={...}`: `DEVICES` (the one receiver, at `device`), then the `WATCH`
/// in force.
pub fn watch_reply(device: &str, watch: &Watch) -> [Report; 2] {
    [
        Report::Devices(Devices {
            devices: vec![Device {
                path: Some(device.to_owned()),
                driver: Some("NMEA0183".into()),
                flags: Some(1),
                native: Some(0),
                bps: Some(9600),
                ..Device::default()
            }],
        }),
        Report::Watch(watch.clone()),
    ]
}

/// `x` rounded to `1 / scale` (gpsd prints fixed decimals).
fn round_to(x: f64, scale: f64) -> f64 {
    (x * scale).round() / scale
}
