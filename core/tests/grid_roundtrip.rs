//! Round trips grid -> WGS-84 -> grid within 0.1 mm (the bound) over UTM zones north
//! and south, out to 3.5 deg beyond the central meridian, and through transverse Mercator
//! grids with Helmert shifts and orthometric heights.

use onesite_core::crs::{
    Geoid, GeoidGrid, GridCrs, HeightKind, Helmert, InputFrame, RotationConvention,
};
use onesite_core::geodesy::Geodetic;
use proptest::prelude::*;

const TOL_M: f64 = 1e-4;

fn utm(zone: u32, south: bool) -> GridCrs {
    let code = if south { 32700 } else { 32600 } + zone;
    GridCrs::parse(&format!("EPSG:{code}"), None).unwrap()
}

/// Start in the grid (from a geodetic draw), go to WGS-84 and back.
fn round_trip(crs: &GridCrs, lat_deg: f64, lon_deg: f64, h_m: f64) -> f64 {
    let start = crs
        .from_wgs84(&Geodetic::from_deg(lat_deg, lon_deg, h_m))
        .unwrap();
    let g = crs.to_wgs84(start.e_m, start.n_m, start.h_datum_m).unwrap();
    let back = crs.from_wgs84(&g).unwrap();
    let d = (back.e_m - start.e_m).hypot(back.n_m - start.n_m);
    d.max((back.h_datum_m - start.h_datum_m).abs())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn utm_round_trip(zone in 1u32..=60, south: bool, lat in 0.0f64..84.0, dlon in -3.5f64..3.5,
                      h in -100.0f64..5000.0) {
        let cm = -183.0 + 6.0 * f64::from(zone);
        let lat = if south { -lat.min(80.0) } else { lat };
        let d = round_trip(&utm(zone, south), lat, cm + dlon, h);
        prop_assert!(d < TOL_M, "zone {zone} south {south}: {d} m");
    }

    #[test]
    fn helmert_and_orthometric_round_trip(lat in 47.0f64..55.0, lon in 5.0f64..13.0,
                                          big_h in 0.0f64..3000.0, cf: bool) {
        let helmert = Helmert {
            t_m: [598.1, 73.7, 418.2],
            r_arcsec: [0.202, 0.045, -2.455],
            ds_ppm: 6.7,
            convention: if cf { RotationConvention::CoordinateFrame } else {
                RotationConvention::PositionVector },
        };
        let crs = GridCrs::parse("EPSG:31467", Some(&helmert)).unwrap();
        let geoid = GeoidGrid::new((46.0, 4.0), (0.5, 0.5), 21, 21,
            (0..441).map(|i| 40.0 + (i % 21) as f32 * 0.3 + (i / 21) as f32 * 0.2).collect())
            .unwrap();
        let frame = InputFrame {
            crs: Some(crs.clone()),
            height: HeightKind::Orthometric(Geoid::Grid { name: "g.gtx".into(), grid: geoid }),
        };
        let start = crs.from_wgs84(&Geodetic::from_deg(lat, lon, 0.0)).unwrap();
        let g = frame.geodetic_of_grid(start.e_m, start.n_m, big_h).unwrap();
        let back = frame.frame_point_of(&g).unwrap();
        let (e, n) = back.en_m.unwrap();
        prop_assert!((e - start.e_m).hypot(n - start.n_m) < TOL_M);
        prop_assert!((back.h_m - big_h).abs() < TOL_M, "{} vs {big_h}", back.h_m);
    }
}

#[test]
fn south_false_northing_and_scale_by_hand() {
    // On the central meridian at the equator: e = 500 km; north grids n = 0, south grids
    // n = 10 000 km.
    let p = utm(33, false)
        .from_wgs84(&Geodetic::from_deg(0.0, 15.0, 0.0))
        .unwrap();
    assert!(
        (p.e_m - 500_000.0).abs() < 1e-6 && p.n_m.abs() < 1e-6,
        "{p:?}"
    );
    let p = utm(33, true)
        .from_wgs84(&Geodetic::from_deg(0.0, 15.0, 0.0))
        .unwrap();
    assert!((p.n_m - 10_000_000.0).abs() < 1e-6, "{p:?}");
    // 1 arcsec of longitude at the equator, on the central meridian: 0.9996 * a * 1".
    let p = utm(33, false)
        .from_wgs84(&Geodetic::from_deg(0.0, 15.0 + 1.0 / 3600.0, 0.0))
        .unwrap();
    let want = 0.9996 * 6_378_137.0 * (1.0_f64 / 3600.0).to_radians();
    assert!(
        (p.e_m - 500_000.0 - want).abs() < 1e-6,
        "{}",
        p.e_m - 500_000.0
    );
    // The equator's arc on the central meridian: 10 001 965.729 m to the pole (WGS-84).
    let p = utm(33, false)
        .from_wgs84(&Geodetic::from_deg(84.0, 15.0, 0.0))
        .unwrap();
    assert!(p.n_m > 9_300_000.0 && p.n_m < 0.9996 * 10_001_965.73);
}

#[test]
fn constant_undulation_is_added() {
    let frame = InputFrame {
        crs: Some(utm(33, false)),
        height: HeightKind::Orthometric(Geoid::Constant { undulation_m: 45.9 }),
    };
    let g = frame
        .geodetic_of_grid(601_234.567_8, 5_340_123.456_7, 180.123)
        .unwrap();
    assert!((g.h_m - 226.023).abs() < 1e-9, "{}", g.h_m);
    let plain = InputFrame {
        crs: Some(utm(33, false)),
        height: HeightKind::Ellipsoidal,
    };
    let e = plain
        .geodetic_of_grid(601_234.567_8, 5_340_123.456_7, 180.123)
        .unwrap();
    assert!((e.lat_rad - g.lat_rad).abs() < 1e-15 && (e.h_m - 180.123).abs() < 1e-9);
    let geo = InputFrame {
        crs: None,
        height: frame.height.clone(),
    };
    assert!((geo.geodetic_of_latlon(48.0, 16.0, 100.0).unwrap().h_m - 145.9).abs() < 1e-12);
}

#[test]
fn round_trip_sweep_prints_its_worst_case() {
    let mut worst = 0.0_f64;
    for zone in [1, 17, 31, 33, 55, 60] {
        for south in [false, true] {
            let crs = utm(zone, south);
            let cm = -183.0 + 6.0 * f64::from(zone);
            for lat in [0.0, 0.001, 20.0, 45.0, 60.0, 79.9] {
                for dlon in [-3.5, -3.0, -1.0, 0.0, 2.0, 3.0, 3.5] {
                    let lat = if south { -lat } else { lat };
                    worst = worst.max(round_trip(&crs, lat, cm + dlon, 250.0));
                }
            }
        }
    }
    assert!(worst < TOL_M, "{worst} m");
    println!(
        "UTM round trip grid -> WGS-84 -> grid: worst {:.2e} mm",
        worst * 1e3
    );
}
