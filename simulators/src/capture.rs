//! `capture`: the raw byte streams of one calibration stop written to files, with no socket:
//! `pos.bin` (real-time data port bytes), `scan.rxp` (the RXP stream from its header through
//! the frame scan), `nmea.log` (the serial bytes), `pps.csv` (PPS edges), the survey files
//! (`station.toml`, `observations.csv`, `targets_ecef.csv`) and `truth.toml`.
//!
//! Timeline: the capture starts 1 s after the stop begins; the scanner stream starts there
//! (header, `meas_start` with the frame scan 2.5 s later, after two PPS pairs) and the
//! capture ends 1 s after the frame scan's end (the head's slew from the line-scan angle to
//! `phi_min`, then the lines, [`crate::scanner::timing`]). The stop must be long enough.

use crate::gnss::{GnssEvent, GnssSim};
use crate::pos_sim::PosSim;
use crate::scanner::ScannerSim;
use crate::scenario::Scenario;
use crate::survey_out::{simulate_survey, SurveySimError};
use crate::trajectory::Trajectory;
use crate::truth::{build_truth, CaptureTruth, Truth};
use std::fmt::Write as _;
use std::path::Path;

/// Seconds from the stop start to the capture start.
pub const SETTLE_S: f64 = 1.0;
/// Seconds from the capture start to the frame scan.
pub const SCAN_DELAY_S: f64 = 2.5;
/// Seconds after the frame scan's end until the capture ends.
pub const TAIL_S: f64 = 1.0;
/// Simulated seconds per stepping chunk (the output does not depend on it).
pub const CHUNK_S: f64 = 0.1;

/// Errors of a capture.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CaptureError {
    /// The trajectory has no stop.
    #[error("the scenario has no stop to capture")]
    NoStop,
    /// The frame scan does not fit in the stop.
    #[error("the frame scan needs {need_s:.1} s but stop {stop} lasts {have_s:.1} s")]
    StopTooShort {
        /// Stop index.
        stop: usize,
        /// Seconds needed.
        need_s: f64,
        /// Seconds available.
        have_s: f64,
    },
    /// Survey simulation failed.
    #[error(transparent)]
    Survey(#[from] SurveySimError),
    /// Writing a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
}

/// Everything a capture produces, in memory.
#[derive(Debug, Clone)]
pub struct Capture {
    /// Real-time data port bytes.
    pub pos_bin: Vec<u8>,
    /// RXP stream.
    pub scan_rxp: Vec<u8>,
    /// NMEA serial bytes.
    pub nmea_log: Vec<u8>,
    /// PPS edges: `gps_ns,gps_week,sow_s`.
    pub pps_csv: String,
    /// Survey station file.
    pub station_toml: String,
    /// Survey observations.
    pub observations_csv: String,
    /// Exact target ECEF.
    pub targets_ecef_csv: String,
    /// Truth.
    pub truth: Truth,
}

/// File names a capture writes.
pub const FILES: [&str; 8] = [
    "pos.bin",
    "scan.rxp",
    "nmea.log",
    "pps.csv",
    "station.toml",
    "observations.csv",
    "targets_ecef.csv",
    "truth.toml",
];

/// Runs the capture of the calibration stop of `sc` with `seed`, in memory.
pub fn capture(sc: &Scenario, seed: u64) -> Result<Capture, CaptureError> {
    let tr = Trajectory::from_scenario(sc);
    let stop_index = tr.calibration_stop().ok_or(CaptureError::NoStop)?;
    let stop = tr.segments[stop_index];
    let t_a = stop.t0_s + SETTLE_S;
    let t_scan = t_a + SCAN_DELAY_S;
    let fov = &sc.scanner.frame_scan;
    let mut scanner = ScannerSim::new(sc, seed);
    // Idle until the scan: the head does not move before it.
    let timing = scanner
        .mechanics()
        .frame_timing(scanner.head_angle_deg(), fov);
    let t_b = t_scan + timing.duration_s() + TAIL_S;
    let last = stop_index + 1 == tr.segments.len();
    if !last && t_b > stop.t0_s + stop.duration_s {
        return Err(CaptureError::StopTooShort {
            stop: stop_index,
            need_s: t_b - stop.t0_s,
            have_s: stop.duration_s,
        });
    }

    let mut pos = PosSim::new(sc, seed);
    let mut gnss = GnssSim::new(sc, seed);
    // Run the world up to the capture start; what was sent before is not captured.
    let mut t = 0.0;
    while t < t_a {
        t = (t + 10.0).min(t_a);
        pos.advance_to(t);
        scanner.advance_to(t);
        gnss.advance_to(t);
    }
    let mut pos_bin = Vec::new();
    let mut scan_rxp = scanner.stream_header().to_vec();
    let mut nmea_log = Vec::new();
    let mut pps_csv = String::from("gps_ns,gps_week,sow_s\n");
    let mut scan_started = false;
    let mut t = t_a;
    while t < t_b {
        let mut t_next = (t + CHUNK_S).min(t_b);
        if !scan_started && t_next >= t_scan {
            t_next = t_scan;
        }
        pos_bin.extend_from_slice(&pos.advance_to(t_next).realtime);
        scan_rxp.extend_from_slice(&scanner.advance_to(t_next));
        for ev in gnss.advance_to(t_next) {
            match ev {
                GnssEvent::Pps { gps, .. } => {
                    let _ = writeln!(pps_csv, "{},{},{:.9}", gps.ns(), gps.week(), gps.sow_s());
                }
                GnssEvent::Nmea { text, .. } => nmea_log.extend_from_slice(text.as_bytes()),
            }
        }
        if !scan_started && t_next >= t_scan {
            scanner.start_frame_scan(sc.scanner.frame_scan.clone());
            scan_started = true;
        }
        t = t_next;
    }
    scanner.stop();
    scan_rxp.extend_from_slice(&scanner.advance_to(t_b));

    let survey = simulate_survey(sc, seed)?;
    let sow = |t: f64| (sc.start.sow_s + t).rem_euclid(604_800.0);
    let st = scanner.stats();
    let mech = scanner.mechanics();
    let capture_truth = CaptureTruth {
        stop_index,
        gps_week: sc.start.gps_week + ((sc.start.sow_s + t_a) / 604_800.0).floor() as u32,
        start_sow_s: sow(t_a),
        end_sow_s: sow(t_b),
        scan_start_sow_s: sow(t_scan + mech.shot_time_s(&timing, fov, 0, 0)),
        scan_end_sow_s: sow(t_scan
            + mech.shot_time_s(
                &timing,
                fov,
                timing.lines.saturating_sub(1),
                timing.shots_per_line.saturating_sub(1),
            )),
        frame_scan: sc.scanner.frame_scan.clone(),
        shots: st.shots,
        echoes: st.echoes,
        files: FILES.iter().map(|s| s.to_string()).collect(),
    };
    let truth = build_truth(sc, seed, Some(&survey), Some(capture_truth));
    Ok(Capture {
        pos_bin,
        scan_rxp,
        nmea_log,
        pps_csv,
        station_toml: survey.station_toml,
        observations_csv: survey.observations_csv,
        targets_ecef_csv: survey.targets_ecef_csv,
        truth,
    })
}

impl Capture {
    /// Writes the files into `dir` (created if needed).
    pub fn write_to(&self, dir: &Path) -> Result<(), CaptureError> {
        let io = |path: &Path, source| CaptureError::Io {
            path: path.display().to_string(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let truth = self.truth.to_toml();
        let contents: [&[u8]; 8] = [
            &self.pos_bin,
            &self.scan_rxp,
            &self.nmea_log,
            self.pps_csv.as_bytes(),
            self.station_toml.as_bytes(),
            self.observations_csv.as_bytes(),
            self.targets_ecef_csv.as_bytes(),
            truth.as_bytes(),
        ];
        for (name, bytes) in FILES.iter().zip(contents) {
            let p = dir.join(name);
            std::fs::write(&p, bytes).map_err(|e| io(&p, e))?;
        }
        Ok(())
    }
}
