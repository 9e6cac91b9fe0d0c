//! A small harness around the core for the tests: feeds events at a host time and collects the
//! commands.

#![allow(dead_code)]

use onesite_acquisition::{
    Acquisition, AcquisitionConfig, Command, Event, Link, NavSample, Procedure, ScanPattern,
    ScannerLimits, SessionPlan,
};
use onesite_core::GpsTime;

pub const S: i64 = 1_000_000_000;

/// Limits under which a line takes 10 ms and the head turns at once.
pub fn fast_limits() -> ScannerLimits {
    ScannerLimits {
        measurement_rate_hz: 80_000.0,
        line_rate_max_hz: 1000.0,
        head_rate_max_deg_s: f64::INFINITY,
        ..ScannerLimits::default()
    }
}

/// A full-field pattern of `seconds` of scanning under [`fast_limits`] (100 lines a second
/// of 800 shots, steps exact in binary).
pub fn timed_pattern(seconds: f64) -> ScanPattern {
    ScanPattern {
        theta_min_deg: 30.0,
        theta_max_deg: 130.0,
        theta_step_deg: 0.125,
        phi_min_deg: 0.0,
        phi_max_deg: (seconds * 100.0 - 1.0) * 0.125,
        phi_step_deg: 0.125,
    }
}

/// A config whose scan lasts 10 s with a 5 s margin: deadline 15 s.
pub fn config() -> AcquisitionConfig {
    let mut c = AcquisitionConfig {
        procedure: Procedure::Panorama(timed_pattern(10.0)),
        limits: fast_limits(),
        ..AcquisitionConfig::default()
    };
    c.deadlines.scan_margin_fraction = 0.0;
    c.deadlines.scan_margin_s = 5.0;
    c.deadlines.scene_drain_s = 2.0;
    c.deadlines.nav_silence_s = 1.0;
    c.deadlines.calibration_s = 20.0;
    c.deadlines.write_s = 3.0;
    c.session = SessionPlan::default();
    c
}

pub struct Harness {
    pub core: Acquisition,
    pub now_ns: i64,
    pub commands: Vec<Command>,
    /// Heading of the navigation samples, rad.
    pub heading_rad: f64,
    t0: GpsTime,
}

impl Harness {
    pub fn new(config: AcquisitionConfig) -> Self {
        let mut h = Self {
            core: Acquisition::new(config),
            now_ns: 1_000 * S,
            commands: Vec::new(),
            heading_rad: 1.0,
            t0: GpsTime::from_week_sow(2400, 1000.0),
        };
        h.event(Event::Link {
            link: Link::ScannerData,
            up: true,
        });
        h.event(Event::Link {
            link: Link::PosData,
            up: true,
        });
        h
    }

    pub fn event(&mut self, e: Event) {
        self.core.handle(e, self.now_ns);
        while let Some(c) = self.core.poll_command() {
            self.commands.push(c);
        }
    }

    pub fn nav_sample(&self, speed: f64, distance: f64, alignment: u8) -> NavSample {
        NavSample {
            time: self.t0.add_seconds((self.now_ns - 1_000 * S) as f64 * 1e-9),
            speed_m_s: speed,
            max_rate_rad_s: 0.0,
            alignment,
            distance_to_site_m: distance,
            heading_rad: self.heading_rad,
        }
    }

    pub fn nav(&mut self, speed: f64) {
        let n = self.nav_sample(speed, 10.0, 0);
        self.event(Event::Nav(n));
    }

    /// Advances host (and GPS) time by `s` seconds in 0.1 s steps, one nav sample each at
    /// `speed`, with timers delivered when due.
    pub fn drive(&mut self, s: f64, speed: f64) {
        let steps = (s * 10.0).round() as i64;
        for _ in 0..steps {
            self.advance(S / 10);
            self.nav(speed);
        }
    }

    /// Advances host time without navigation (a silent POS), delivering timers when due.
    pub fn advance(&mut self, dt_ns: i64) {
        let end = self.now_ns + dt_ns;
        while let Some(t) = self.core.poll_timeout() {
            if t > end {
                break;
            }
            self.now_ns = self.now_ns.max(t);
            self.event(Event::Timer);
        }
        self.now_ns = end;
    }

    pub fn take(&mut self) -> Vec<Command> {
        std::mem::take(&mut self.commands)
    }

    /// Drives to a stop and waits until the scan is commanded; returns the commands.
    pub fn stop_and_scan(&mut self) -> Vec<Command> {
        self.drive(1.0, 3.0);
        self.drive(3.5, 0.0);
        self.take()
    }
}
