//! What the demo prepares before the daemon starts: the technicians' survey of the simulated
//! site reduced with `onesite survey`'s code, the site file, and a daemon configuration that
//! points at the simulators' loopback ports.

use std::path::{Path, PathBuf};

use anyhow::Context;
use onesite_sim::scenario::Scenario;
use onesite_sim::servers::SimHandles;
use onesite_sim::survey_out::simulate_survey;

use crate::calib::SiteFile;
use crate::daemon::config::{
    CalibrationSettings, Config, LinkConfig, OutputConfig, PanoramaConfig, PosConfig, PosDataPort,
    ProcedureName, RxpSource, ScannerConfig, SessionsConfig, SiteConfig, StopConfig,
};
use crate::extract::ExtractConfig;
use crate::survey_io;

/// The files of the demo's site.
#[derive(Debug, Clone)]
pub struct DemoSite {
    /// The site file the daemon reads.
    pub site_file: PathBuf,
    /// The reduced target coordinates.
    pub targets_csv: PathBuf,
    /// Number of surveyed targets.
    pub targets: usize,
}

/// Simulates the total-station survey, reduces it, and writes `site.toml` into `dir`.
pub fn prepare_site(scenario: &Scenario, seed: u64, dir: &Path) -> anyhow::Result<DemoSite> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let files = simulate_survey(scenario, seed).context("simulating the survey")?;
    let station = dir.join("station.toml");
    let obs = dir.join("observations.csv");
    std::fs::write(&station, &files.station_toml)?;
    std::fs::write(&obs, &files.observations_csv)?;
    let input = survey_io::load(&station, std::slice::from_ref(&obs))?;
    let targets = survey_io::reduce(&input)?;
    let targets_csv = dir.join("targets.csv");
    std::fs::write(
        &targets_csv,
        survey_io::format_targets_csv(&survey_io::header_notes(&input), &targets),
    )?;
    let radius = scenario.site.targets.first().map_or(0.05, |t| t.radius_m);
    let site = SiteFile {
        name: scenario.name.clone(),
        target_radius_m: radius,
        survey_sigma_m: 0.001,
        survey_csv: Some(PathBuf::from("targets.csv")),
        extract: ExtractConfig::default(),
        stop: Default::default(),
        targets: Vec::new(),
        crs: None,
        height: None,
        geoid_undulation_m: None,
        geoid_grid: None,
        helmert: None,
        tolerances: None,
        procedure: None,
    };
    let site_file = dir.join("site.toml");
    std::fs::write(&site_file, toml::to_string(&site)?)?;
    Ok(DemoSite {
        site_file,
        targets_csv,
        targets: targets.len(),
    })
}

/// Step of the demo's coarse panorama, deg.
pub const COARSE_STEP_DEG: f64 = 0.1;

/// The daemon configuration for the running simulators (the coarse + fine procedure; set
/// `scanner.procedure` to [`ProcedureName::Panorama`] for the single dense panorama).
pub fn daemon_config(
    sims: &SimHandles,
    scenario: &Scenario,
    site: &DemoSite,
    out: &Path,
    speed: f64,
) -> anyhow::Result<Config> {
    let need = |a: Option<std::net::SocketAddr>, what: &str| {
        a.with_context(|| format!("the simulator did not open {what}"))
    };
    let fov = &scenario.scanner.frame_scan;
    let panorama = PanoramaConfig {
        theta_min_deg: fov.theta_min_deg,
        theta_max_deg: fov.theta_max_deg,
        theta_step_deg: fov.theta_step_deg,
        phi_min_deg: fov.phi_min_deg,
        phi_max_deg: fov.phi_max_deg,
        phi_step_deg: fov.phi_step_deg,
    };
    Ok(Config {
        pos: PosConfig {
            control: need(sims.pos_control, "the POS control port")?,
            data: need(sims.pos_realtime, "the POS real-time port")?,
            data_port: PosDataPort::RealTime,
            display_listen: None,
            groups: vec![1, 2, 3, 7, 10, 99],
            rate_hz: 50,
            // The POS drops a controller silent for 30 s of its (simulated) time.
            keepalive_s: (10.0 / speed).clamp(0.1, 10.0),
        },
        scanner: ScannerConfig {
            control: need(sims.scanner_control, "the scanner control port")?,
            data: RxpSource::Tcp {
                address: need(sims.scanner_data, "the scanner data port")?,
            },
            measurement_program: 1,
            measurement_rate_hz: scenario.scanner.measurement_rate_hz,
            procedure: ProcedureName::CoarseFine,
            panorama,
            // The scenario's field of view at the coarse step (never finer than its panorama).
            coarse: PanoramaConfig {
                theta_step_deg: COARSE_STEP_DEG.max(fov.theta_step_deg),
                phi_step_deg: COARSE_STEP_DEG.max(fov.phi_step_deg),
                ..panorama
            },
            fine: onesite_acquisition::FineScanConfig::default(),
            limits: onesite_acquisition::ScannerLimits::default(),
        },
        // The host-time path end to end: the simulator's gpsd (PPS + TPV on the host clock);
        // the NMEA pseudo-terminal stays open for `gnss.source = "serial"`.
        gnss: sims
            .gnss_gpsd
            .map(|address| crate::daemon::config::GnssConfig {
                source: crate::daemon::config::TimeSource::Gpsd,
                serial: sims.gnss_tty.clone(),
                baud: 9600,
                pps: crate::daemon::config::PpsSource::None,
                gpsd_address: address,
                gpsd_device: None,
            }),
        stop: StopConfig::default(),
        // The stop where the POS aligns lies 30 m before the site: outside this fence.
        site: SiteConfig {
            file: site.site_file.clone(),
            geofence_radius_m: 20.0,
            stops: 1,
            heading_spread_deg: 60.0,
        },
        calibration: CalibrationSettings::default(),
        output: OutputConfig {
            folder: out.join("sessions"),
            calibration_file: out.join("calibration.toml"),
        },
        // The simulators run `speed` times faster than real time: so do the deadlines.
        deadlines: onesite_acquisition::Deadlines {
            time_scale: speed,
            ..Default::default()
        },
        links: LinkConfig::default(),
        // The demo's sessions are one run each, in their own folder: no retention, and a small
        // reserve beyond the scan's expected recording.
        sessions: SessionsConfig {
            keep: None,
            budget_gb: None,
            min_free_gb: 0.1,
        },
    })
}

/// The demo's session: one calibration, within the scenario's calibration stops.
pub fn demo_session(scenario: &Scenario) -> onesite_acquisition::SessionPlan {
    let stops = scenario
        .vehicle
        .segments
        .iter()
        .filter(|s| s.calibration)
        .count();
    onesite_acquisition::SessionPlan {
        calibrations: Some(1),
        stops: Some(u32::try_from(stops.max(1)).unwrap_or(u32::MAX)),
    }
}
