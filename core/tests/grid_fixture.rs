//! onesite-core projected grids against an independent reference: PROJ (through pyproj),
//! values generated once by `core/scripts/gen_grid_fixture.py` into `tests/fixtures/grid.json`
//! (UTM north and south, zone edges and beyond, transverse Mercator grids with false origins,
//! scale factors and seven-parameter Helmert shifts in both rotation conventions).

use onesite_core::crs::{GridCrs, Helmert, RotationConvention};
use onesite_core::geodesy::Geodetic;
use serde::Deserialize;

#[derive(Deserialize)]
struct Point {
    datum_lat_deg: f64,
    datum_lon_deg: f64,
    e_m: f64,
    n_m: f64,
    h_datum_m: f64,
    lat_deg: f64,
    lon_deg: f64,
    h_m: f64,
}

#[derive(Deserialize)]
struct HelmertJson {
    convention: String,
    params: [f64; 7],
}

#[derive(Deserialize)]
struct Case {
    crs: String,
    helmert: Option<HelmertJson>,
    points: Vec<Point>,
}

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

fn helmert(h: &HelmertJson) -> Helmert {
    let p = h.params;
    Helmert {
        t_m: [p[0], p[1], p[2]],
        r_arcsec: [p[3], p[4], p[5]],
        ds_ppm: p[6],
        convention: match h.convention.as_str() {
            "position_vector" => RotationConvention::PositionVector,
            "coordinate_frame" => RotationConvention::CoordinateFrame,
            other => panic!("{other}"),
        },
    }
}

/// 1 mm, the bound; the figures reached are printed.
const TOL_M: f64 = 1e-3;

#[test]
fn grids_agree_with_proj_both_ways() {
    let f: Fixture = serde_json::from_str(include_str!("fixtures/grid.json")).unwrap();
    let (mut worst_geo, mut worst_grid, mut worst_h, mut n) = (0.0_f64, 0.0_f64, 0.0_f64, 0);
    for case in &f.cases {
        let crs = GridCrs::parse(&case.crs, case.helmert.as_ref().map(helmert).as_ref())
            .unwrap_or_else(|e| panic!("{e}"));
        for p in &case.points {
            // Grid -> WGS-84: compare the positions in ECEF.
            let g = crs.to_wgs84(p.e_m, p.n_m, p.h_datum_m).unwrap();
            let want = Geodetic::from_deg(p.lat_deg, p.lon_deg, p.h_m);
            let d = (g.to_ecef().0 - want.to_ecef().0).norm();
            assert!(d <= TOL_M, "{} {:?}: {d} m", case.crs, (p.e_m, p.n_m));
            worst_geo = worst_geo.max(d);
            // The projection alone, inverse.
            let (lat, lon) = crs.datum_latlon_of(p.e_m, p.n_m).unwrap();
            let dlat = (lat.to_degrees() - p.datum_lat_deg).abs() * 111_000.0;
            let dlon = ((lon.to_degrees() - p.datum_lon_deg + 540.0) % 360.0 - 180.0).abs()
                * 111_000.0
                * lat.cos();
            assert!(dlat.hypot(dlon) <= TOL_M, "{}: {dlat} {dlon}", case.crs);
            // WGS-84 -> grid.
            let q = crs.from_wgs84(&want).unwrap();
            let d = (q.e_m - p.e_m).hypot(q.n_m - p.n_m);
            assert!(d <= TOL_M, "{} {:?}: {d} m", case.crs, (p.e_m, p.n_m));
            worst_grid = worst_grid.max(d);
            let dh = (q.h_datum_m - p.h_datum_m).abs();
            assert!(dh <= TOL_M, "{}: height {dh} m", case.crs);
            worst_h = worst_h.max(dh);
            n += 1;
        }
    }
    assert!(n >= 300, "{n} points");
    println!(
        "{n} points vs PROJ: grid->WGS-84 max {:.6} mm (ECEF), WGS-84->grid max {:.6} mm, \
         height max {:.6} mm",
        worst_geo * 1e3,
        worst_grid * 1e3,
        worst_h * 1e3
    );
}

#[test]
fn refused_definitions_say_why() {
    let msg = |s: &str| GridCrs::parse(s, None).unwrap_err().to_string();
    assert_eq!(
        msg("EPSG:4326"),
        "crs `EPSG:4326`: not a projected (grid) system"
    );
    assert!(msg("EPSG:1").contains("no such EPSG code"));
    assert!(msg("EPSG:abc").contains("not an EPSG code number"));
    assert!(msg("UTM33").contains("give `EPSG:<code>`"));
    assert!(msg("+proj=tmerc +lon_0=9 +ellps=bessel").contains("no datum shift to WGS-84"));
    // US survey feet.
    assert!(
        msg("EPSG:2263").contains("not metres"),
        "{}",
        msg("EPSG:2263")
    );
}
