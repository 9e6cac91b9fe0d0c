//! The simulated total-station survey: the observations a total station on control point A,
//! oriented on control point B, would make of every target centre (through
//! `onesite_core::survey::Setup::observe`, the inverse of the reduction), with the stated noise,
//! written in the input format of `onesite survey` (station TOML + observations CSV), plus the
//! exact target ECEF coordinates (`id,x_m,y_m,z_m`).

use crate::rng;
use crate::scenario::Scenario;
use crate::world::World;
use nalgebra::Vector3;
use onesite_core::geodesy::{Ecef, Geodetic};
use onesite_core::survey::{Orientation, Setup, SetupSpec, ARCSEC_PER_RAD};
use rand_distr::{Distribution, StandardNormal};
use std::fmt::Write as _;

/// The survey files' contents.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyFiles {
    /// `station.toml`.
    pub station_toml: String,
    /// `observations.csv`: `id,hz_deg,zenith_deg,slant_m,target_height_m`.
    pub observations_csv: String,
    /// `targets_ecef.csv`: `id,x_m,y_m,z_m`, the exact centres.
    pub targets_ecef_csv: String,
    /// Error applied to the station mark (north, east, down), m.
    pub station_error_ned_m: [f64; 3],
    /// Backsight azimuth written, deg.
    pub backsight_azimuth_deg: f64,
}

/// Errors of the survey simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SurveySimError {
    /// The setup could not be built (degenerate backsight).
    #[error("survey setup: {0}")]
    Setup(#[from] onesite_core::survey::SurveyError),
}

/// Simulates the survey of a scenario with the `survey` stream of `seed`.
pub fn simulate_survey(sc: &Scenario, seed: u64) -> Result<SurveyFiles, SurveySimError> {
    let world = World::from_scenario(sc);
    let site = &world.site;
    let sv = &sc.survey;
    let mut rng = rng::stream(seed, "survey");
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
    let mark_e = site.ecef_of_enu(&v(sv.station_m)).0;
    let back_e = site.ecef_of_enu(&v(sv.backsight_m)).0;
    let mark_g = Ecef(mark_e).to_geodetic();
    let r_n_from_e = onesite_core::geodesy::r_n_from_e(mark_g.lat_rad, mark_g.lon_rad);
    let b_n = r_n_from_e * (back_e - mark_e);
    let azimuth = b_n.y.atan2(b_n.x);
    let true_spec = SetupSpec {
        name: "A".into(),
        station: mark_g,
        instrument_height_m: sv.instrument_height_m,
        orientation: Orientation::BacksightAzimuth {
            azimuth_rad: azimuth,
        },
        backsight_hz_rad: 0.0,
        deflection: None,
    };
    let setup = Setup::new(true_spec)?;
    let err_ned = [normal(), normal(), normal()].map(|x| x * sv.control_sigma_m);
    let written_mark_e =
        mark_e + r_n_from_e.transpose() * Vector3::new(err_ned[0], err_ned[1], err_ned[2]);
    let written: Geodetic = Ecef(written_mark_e).to_geodetic();
    let az_deg = azimuth.to_degrees().rem_euclid(360.0);
    let mut station_toml = String::new();
    let _ = writeln!(
        station_toml,
        "# onesite-sim: simulated total-station setup of scenario \"{}\"",
        sc.name
    );
    let _ = writeln!(
        station_toml,
        "# backsight: control point B at site {:?} m",
        sv.backsight_m
    );
    let _ = writeln!(station_toml, "[[setup]]\nname = \"A\"");
    let _ = writeln!(
        station_toml,
        "station = {{ lat_deg = {:.11}, lon_deg = {:.11}, h_m = {:.5} }}",
        written.lat_rad.to_degrees(),
        written.lon_rad.to_degrees(),
        written.h_m
    );
    let _ = writeln!(
        station_toml,
        "instrument_height_m = {:.4}",
        sv.instrument_height_m
    );
    let _ = writeln!(station_toml, "backsight_azimuth_deg = {az_deg:.9}");
    let _ = writeln!(station_toml, "backsight_hz_deg = 0.0");

    let sigma_ang = sv.angle_sigma_arcsec / ARCSEC_PER_RAD;
    let mut observations_csv = String::from(
        "# onesite-sim: reflectorless observations of the target centres from setup A\n\
         id,hz_deg,zenith_deg,slant_m,target_height_m\n",
    );
    let mut targets_ecef_csv = String::from("id,x_m,y_m,z_m\n");
    for t in &world.targets {
        let o = setup.observe(&Ecef(t.center_e), 0.0);
        let slant = o.slant_m();
        let sigma_d = sv.distance_sigma_m + sv.distance_sigma_ppm * 1e-6 * slant;
        let hz = (o.hz_rad + sigma_ang * normal()).rem_euclid(std::f64::consts::TAU);
        let zen = o.zenith_rad + sigma_ang * normal();
        let s = slant + sigma_d * normal();
        let _ = writeln!(
            observations_csv,
            "{},{:.7},{:.7},{:.5},0.000",
            t.id,
            hz.to_degrees(),
            zen.to_degrees(),
            s
        );
        let _ = writeln!(
            targets_ecef_csv,
            "{},{:.5},{:.5},{:.5}",
            t.id, t.center_e.x, t.center_e.y, t.center_e.z
        );
    }
    Ok(SurveyFiles {
        station_toml,
        observations_csv,
        targets_ecef_csv,
        station_error_ned_m: err_ned,
        backsight_azimuth_deg: az_deg,
    })
}
