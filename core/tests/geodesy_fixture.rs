//! onesite-core geodesy against an independent reference: PROJ (through pyproj), values
//! generated once by `core/scripts/gen_geodesy_fixture.py` into `tests/fixtures/geodesy.json`.

use nalgebra::Vector3;
use onesite_core::geodesy::{ecef_to_geodetic, geodetic_to_ecef, Ecef, Geodetic, LocalLevel};
use serde::Deserialize;

#[derive(Deserialize)]
struct GeoPoint {
    lat_deg: f64,
    lon_deg: f64,
    h_m: f64,
}

#[derive(Deserialize)]
struct Point {
    lat_deg: f64,
    lon_deg: f64,
    h_m: f64,
    ecef_m: [f64; 3],
}

#[derive(Deserialize)]
struct Local {
    origin: GeoPoint,
    point_ecef_m: [f64; 3],
    enu_m: [f64; 3],
}

#[derive(Deserialize)]
struct Fixture {
    points: Vec<Point>,
    local: Vec<Local>,
}

fn fixture() -> Fixture {
    let text = include_str!("fixtures/geodesy.json");
    serde_json::from_str(text).expect("fixture parses")
}

/// Metres on the ground per radian of latitude (rounded up), for angle tolerances.
const M_PER_RAD: f64 = 6.4e6;

#[test]
fn geodetic_to_ecef_matches_proj() {
    let f = fixture();
    assert!(f.points.len() >= 50);
    let mut worst = 0.0_f64;
    for p in &f.points {
        let e = geodetic_to_ecef(&Geodetic::from_deg(p.lat_deg, p.lon_deg, p.h_m));
        let d = (e.0 - Vector3::from(p.ecef_m)).norm();
        assert!(
            d < 1e-7,
            "({}, {}, {}): {d} m off",
            p.lat_deg,
            p.lon_deg,
            p.h_m
        );
        worst = worst.max(d);
    }
    eprintln!("geodetic -> ECEF: worst difference to PROJ {worst:.3e} m");
}

#[test]
fn ecef_to_geodetic_recovers_the_proj_inputs() {
    let f = fixture();
    let mut worst = 0.0_f64;
    for p in &f.points {
        let g = ecef_to_geodetic(&Ecef(Vector3::from(p.ecef_m)));
        let dlat = (g.lat_rad - p.lat_deg.to_radians()).abs() * M_PER_RAD;
        let on_axis = p.lat_deg.abs() == 90.0;
        // On the axis the longitude is undefined; elsewhere compare the arc along the parallel.
        let dlon = if on_axis {
            0.0
        } else {
            let dl = onesite_core::rotation::wrap_pi(g.lon_rad - p.lon_deg.to_radians());
            dl.abs() * M_PER_RAD * p.lat_deg.to_radians().cos()
        };
        let dh = (g.h_m - p.h_m).abs();
        let d = dlat.max(dlon).max(dh);
        assert!(
            d < 1e-7,
            "({}, {}, {}): {dlat} {dlon} {dh} m",
            p.lat_deg,
            p.lon_deg,
            p.h_m
        );
        worst = worst.max(d);
    }
    eprintln!("ECEF -> geodetic: worst difference {worst:.3e} m");
}

#[test]
fn local_enu_matches_proj_topocentric() {
    let f = fixture();
    for c in &f.local {
        let ll = LocalLevel::at(Geodetic::from_deg(
            c.origin.lat_deg,
            c.origin.lon_deg,
            c.origin.h_m,
        ));
        let p = Ecef(Vector3::from(c.point_ecef_m));
        let enu = ll.enu_of(&p);
        let want = Vector3::from(c.enu_m);
        assert!((enu - want).norm() < 1e-7, "{enu} vs {want}");
        let back = ll.ecef_of_enu(&want);
        assert!((back.0 - p.0).norm() < 1e-7);
    }
}
