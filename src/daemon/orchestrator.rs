//! The daemon's state machine: waiting for the POS, driving, stopped, scanning, calibrating,
//! done or refused, back to driving. Pure: it is fed observations with their GPS time and
//! answers with actions; the drivers carry the actions out.

use std::fmt;

use onesite_core::GpsTime;

use super::config::StopConfig;

/// What the navigation solution says at one instant (from POS Group 1, with Group 7's sync).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavObservation {
    /// Time of the solution.
    pub time: GpsTime,
    /// Horizontal speed, m/s.
    pub speed_m_s: f64,
    /// Largest absolute body angular rate over the three axes, rad/s.
    pub max_rate_rad_s: f64,
    /// POS alignment status code (0 = full navigation).
    pub alignment: u8,
    /// Distance of the reference point from the site origin, m.
    pub distance_to_site_m: f64,
}

/// A named state of the daemon.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// The POS is not in full navigation yet (or its time is not synchronised).
    WaitingForPos,
    /// Moving (or outside the site), no scan pending.
    Driving,
    /// Below the stop thresholds since `since`, waiting for the settle time.
    Settling {
        /// When the vehicle first went below the thresholds.
        since: GpsTime,
    },
    /// The 3D panorama has been commanded and is being buffered.
    Scanning {
        /// When the scan was commanded.
        started: GpsTime,
    },
    /// The scene is complete; the calibration runs.
    Calibrating {
        /// Start of the scan window.
        scan_start: GpsTime,
        /// End of the scan window.
        scan_end: GpsTime,
    },
    /// This visit's calibration is written; nothing more until the vehicle leaves the site.
    Done,
    /// The last attempt was refused; the next stop inside the site retries.
    Refused {
        /// Why, in one sentence.
        reason: String,
    },
}

impl State {
    /// The state's name, as logged.
    pub fn name(&self) -> &'static str {
        match self {
            State::WaitingForPos => "waiting-for-pos",
            State::Driving => "driving",
            State::Settling { .. } => "settling",
            State::Scanning { .. } => "scanning",
            State::Calibrating { .. } => "calibrating",
            State::Done => "done",
            State::Refused { .. } => "refused",
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            State::Refused { reason } => write!(f, "refused ({reason})"),
            other => f.write_str(other.name()),
        }
    }
}

/// What the drivers must do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Command the 3D panorama and start buffering the scene.
    StartScan,
    /// Stop and abandon the running scan.
    AbortScan {
        /// Why.
        reason: String,
    },
    /// Run the calibration on the buffered scene and the POS records of the window.
    Calibrate {
        /// Start of the scan window.
        scan_start: GpsTime,
        /// End of the scan window.
        scan_end: GpsTime,
    },
}

/// A logged transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// When.
    pub time: GpsTime,
    /// From which state (name).
    pub from: &'static str,
    /// To which state (display form, with a reason where there is one).
    pub to: String,
}

/// The orchestration state machine.
#[derive(Debug)]
pub struct Orchestrator {
    stop: StopConfig,
    geofence_m: f64,
    state: State,
    /// Whether this visit of the site already produced a calibration.
    calibrated_this_visit: bool,
    transitions: Vec<Transition>,
    last_time: GpsTime,
}

impl Orchestrator {
    /// A machine waiting for the POS.
    pub fn new(stop: StopConfig, geofence_m: f64) -> Self {
        Self {
            stop,
            geofence_m,
            state: State::WaitingForPos,
            calibrated_this_visit: false,
            transitions: Vec::new(),
            last_time: GpsTime::default(),
        }
    }

    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Transitions since the last call (for the event log).
    pub fn drain_transitions(&mut self) -> Vec<Transition> {
        std::mem::take(&mut self.transitions)
    }

    fn go(&mut self, time: GpsTime, next: State) {
        if next != self.state {
            self.transitions.push(Transition {
                time,
                from: self.state.name(),
                to: next.to_string(),
            });
            self.state = next;
        }
    }

    fn is_still(&self, nav: &NavObservation) -> bool {
        nav.speed_m_s <= self.stop.speed_max_m_s
            && nav.max_rate_rad_s <= self.stop.rate_max_deg_s.to_radians()
    }

    /// Feeds one navigation observation; returns the action it calls for, if any.
    pub fn on_nav(&mut self, nav: &NavObservation) -> Option<Action> {
        self.last_time = nav.time;
        let inside = nav.distance_to_site_m <= self.geofence_m;
        if !inside {
            // Leaving the site ends the visit: the next visit may calibrate again.
            self.calibrated_this_visit = false;
        }
        if nav.alignment != 0 {
            return match self.state {
                State::Scanning { .. } => {
                    let reason = format!(
                        "POS left full navigation (alignment status {})",
                        nav.alignment
                    );
                    self.go(nav.time, State::WaitingForPos);
                    Some(Action::AbortScan { reason })
                }
                State::Calibrating { .. } => None,
                _ => {
                    self.go(nav.time, State::WaitingForPos);
                    None
                }
            };
        }
        let moving = nav.speed_m_s >= self.stop.resume_speed_m_s;
        match self.state.clone() {
            State::WaitingForPos => {
                self.go(nav.time, State::Driving);
                None
            }
            State::Driving | State::Refused { .. } => {
                if matches!(self.state, State::Refused { .. }) && !moving {
                    // A refusal stays until the vehicle drives on: retry at the next stop.
                    return None;
                }
                if inside && !self.calibrated_this_visit && self.is_still(nav) {
                    self.go(nav.time, State::Settling { since: nav.time });
                } else if matches!(self.state, State::Refused { .. }) {
                    self.go(nav.time, State::Driving);
                }
                None
            }
            State::Settling { since } => {
                if !inside || !self.is_still(nav) {
                    self.go(nav.time, State::Driving);
                    None
                } else if nav.time.seconds_since(since) >= self.stop.settle_s {
                    self.go(nav.time, State::Scanning { started: nav.time });
                    Some(Action::StartScan)
                } else {
                    None
                }
            }
            State::Scanning { .. } => {
                if moving {
                    let reason = format!(
                        "the vehicle moved during the scan ({:.2} m/s)",
                        nav.speed_m_s
                    );
                    self.go(
                        nav.time,
                        State::Refused {
                            reason: reason.clone(),
                        },
                    );
                    Some(Action::AbortScan { reason })
                } else {
                    None
                }
            }
            State::Calibrating { .. } => None,
            State::Done => {
                if moving || !inside {
                    self.go(nav.time, State::Driving);
                }
                None
            }
        }
    }

    /// The scan finished and the scene is complete.
    pub fn on_scan_complete(&mut self, time: GpsTime) -> Option<Action> {
        if let State::Scanning { started } = self.state {
            self.go(
                time,
                State::Calibrating {
                    scan_start: started,
                    scan_end: time,
                },
            );
            Some(Action::Calibrate {
                scan_start: started,
                scan_end: time,
            })
        } else {
            None
        }
    }

    /// The scan failed (disconnect, scanner error): abandoned, the next stop retries.
    pub fn on_scan_failed(&mut self, time: GpsTime, reason: &str) {
        if matches!(self.state, State::Scanning { .. }) {
            self.go(
                time,
                State::Refused {
                    reason: format!("scan abandoned: {reason}"),
                },
            );
        }
    }

    /// The calibration finished: written, or refused with a reason.
    pub fn on_calibration(&mut self, time: GpsTime, result: Result<(), String>) {
        if !matches!(self.state, State::Calibrating { .. }) {
            return;
        }
        match result {
            Ok(()) => {
                self.calibrated_this_visit = true;
                self.go(time, State::Done);
            }
            Err(reason) => self.go(time, State::Refused { reason }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nav(t_s: f64, speed: f64) -> NavObservation {
        NavObservation {
            time: GpsTime::from_week_sow(2300, 1000.0 + t_s),
            speed_m_s: speed,
            max_rate_rad_s: 0.0,
            alignment: 0,
            distance_to_site_m: 10.0,
        }
    }

    fn machine() -> Orchestrator {
        Orchestrator::new(StopConfig::default(), 100.0)
    }

    #[test]
    fn stop_settle_scan_calibrate_done() {
        let mut m = machine();
        assert_eq!(m.on_nav(&nav(0.0, 5.0)), None);
        assert_eq!(m.state().name(), "driving");
        assert_eq!(m.on_nav(&nav(1.0, 0.0)), None);
        assert_eq!(m.state().name(), "settling");
        assert_eq!(m.on_nav(&nav(2.0, 0.0)), None);
        assert_eq!(m.on_nav(&nav(4.5, 0.0)), Some(Action::StartScan));
        let t = GpsTime::from_week_sow(2300, 1100.0);
        assert!(matches!(
            m.on_scan_complete(t),
            Some(Action::Calibrate { .. })
        ));
        m.on_calibration(t, Ok(()));
        assert_eq!(m.state(), &State::Done);
        // Stopping again on the same visit does not calibrate twice.
        assert_eq!(m.on_nav(&nav(200.0, 2.0)), None);
        assert_eq!(m.on_nav(&nav(201.0, 0.0)), None);
        assert_eq!(m.on_nav(&nav(210.0, 0.0)), None);
        assert_eq!(m.state().name(), "driving");
    }

    #[test]
    fn settling_resets_when_the_vehicle_creeps_on() {
        let mut m = machine();
        m.on_nav(&nav(0.0, 0.0));
        m.on_nav(&nav(1.0, 0.0));
        m.on_nav(&nav(2.0, 0.2));
        assert_eq!(m.state().name(), "driving");
        assert_eq!(m.on_nav(&nav(3.0, 0.0)), None);
        assert_eq!(m.on_nav(&nav(5.0, 0.0)), None);
        assert_eq!(m.on_nav(&nav(6.0, 0.0)), Some(Action::StartScan));
    }

    #[test]
    fn refusal_waits_for_the_next_stop() {
        let mut m = machine();
        m.on_nav(&nav(0.0, 0.0));
        m.on_nav(&nav(1.0, 0.0));
        assert_eq!(m.on_nav(&nav(5.0, 0.0)), Some(Action::StartScan));
        let t = GpsTime::from_week_sow(2300, 1100.0);
        m.on_scan_complete(t);
        m.on_calibration(t, Err("the vehicle moved".into()));
        assert_eq!(m.state().name(), "refused");
        // Still stopped: no retry on the same stop.
        assert_eq!(m.on_nav(&nav(120.0, 0.0)), None);
        assert_eq!(m.on_nav(&nav(130.0, 0.0)), None);
        assert_eq!(m.state().name(), "refused");
        // Drive on, stop again: retry.
        m.on_nav(&nav(131.0, 3.0));
        m.on_nav(&nav(140.0, 0.0));
        assert_eq!(m.on_nav(&nav(144.0, 0.0)), Some(Action::StartScan));
    }

    #[test]
    fn no_scan_outside_the_geofence_or_unaligned() {
        let mut m = machine();
        let mut far = nav(0.0, 0.0);
        far.distance_to_site_m = 500.0;
        m.on_nav(&far);
        far.time = GpsTime::from_week_sow(2300, 1010.0);
        assert_eq!(m.on_nav(&far), None);
        assert_eq!(m.state().name(), "driving");
        let mut unaligned = nav(20.0, 0.0);
        unaligned.alignment = 1;
        assert_eq!(m.on_nav(&unaligned), None);
        assert_eq!(m.state().name(), "waiting-for-pos");
    }

    #[test]
    fn moving_during_the_scan_aborts_it() {
        let mut m = machine();
        m.on_nav(&nav(0.0, 0.0));
        m.on_nav(&nav(1.0, 0.0));
        m.on_nav(&nav(5.0, 0.0));
        let action = m.on_nav(&nav(6.0, 1.0));
        assert!(
            matches!(action, Some(Action::AbortScan { .. })),
            "{action:?}"
        );
        assert_eq!(m.state().name(), "refused");
    }

    #[test]
    fn transitions_are_logged() {
        let mut m = machine();
        m.on_nav(&nav(0.0, 5.0));
        m.on_nav(&nav(1.0, 0.0));
        let t = m.drain_transitions();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].from, "waiting-for-pos");
        assert_eq!(t[1].to, "settling");
    }
}
