//! Property: geodetic -> ECEF -> geodetic is sub-micrometre anywhere on Earth for heights of
//! -1 km to 20 km, poles included.

use onesite_core::geodesy::{ecef_to_geodetic, geodetic_to_ecef, Geodetic};
use proptest::prelude::*;

fn close(a: &Geodetic, b: &Geodetic) -> Result<(), TestCaseError> {
    let ea = geodetic_to_ecef(a);
    let eb = geodetic_to_ecef(b);
    let d = (ea.0 - eb.0).norm();
    prop_assert!(d < 1e-7, "{a:?} -> {b:?}: {d} m");
    prop_assert!((a.lat_rad - b.lat_rad).abs() < 1e-13, "lat {a:?} {b:?}");
    prop_assert!((a.h_m - b.h_m).abs() < 1e-7, "h {a:?} {b:?}");
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn round_trip_anywhere(
        lat_deg in -90.0_f64..=90.0,
        lon_deg in -180.0_f64..180.0,
        h_m in -1000.0_f64..20000.0,
    ) {
        let g = Geodetic::from_deg(lat_deg, lon_deg, h_m);
        close(&g, &ecef_to_geodetic(&geodetic_to_ecef(&g)))?;
    }

    #[test]
    fn round_trip_near_the_poles(
        colat_deg in 0.0_f64..1e-3,
        north in any::<bool>(),
        lon_deg in -180.0_f64..180.0,
        h_m in -1000.0_f64..20000.0,
    ) {
        let lat_deg = if north { 90.0 - colat_deg } else { colat_deg - 90.0 };
        let g = Geodetic::from_deg(lat_deg, lon_deg, h_m);
        close(&g, &ecef_to_geodetic(&geodetic_to_ecef(&g)))?;
    }
}

#[test]
fn exact_poles_and_equator() {
    for &(lat, h) in &[
        (90.0, 0.0),
        (-90.0, 20000.0),
        (0.0, -1000.0),
        (90.0, -1000.0),
    ] {
        let g = Geodetic::from_deg(lat, 0.0, h);
        let back = ecef_to_geodetic(&geodetic_to_ecef(&g));
        assert!((back.lat_rad - g.lat_rad).abs() < 1e-15, "{back:?}");
        assert!((back.h_m - h).abs() < 1e-8, "{back:?}");
    }
}
