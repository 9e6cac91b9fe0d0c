//! Property: `Setup::observe` inverts `Setup::reduce` for any station (poles included without
//! a deflection), orientation, deflection and observation.

use nalgebra::Vector3;
use onesite_core::geodesy::{Geodetic, LocalLevel};
use onesite_core::survey::{Deflection, Distance, Observation, Orientation, Setup, SetupSpec};
use proptest::prelude::*;

fn setup_strategy() -> impl Strategy<Value = Setup> {
    (
        -90.0_f64..=90.0,
        -180.0_f64..180.0,
        -1000.0_f64..5000.0,
        0.0_f64..2.5,
        0.0_f64..360.0,
        any::<bool>(),
        -360.0_f64..360.0,
        proptest::option::of((-30.0_f64..30.0, -30.0_f64..30.0)),
    )
        .prop_map(|(lat, lon, h, hi, az, by_point, hz_bs, defl)| {
            let station = Geodetic::from_deg(lat, lon, h);
            let orientation = if by_point {
                let a = az.to_radians();
                let p = LocalLevel::at(station).ecef_of_ned(&Vector3::new(
                    150.0 * a.cos(),
                    150.0 * a.sin(),
                    -4.0,
                ));
                Orientation::BacksightPoint { point: p }
            } else {
                Orientation::BacksightAzimuth {
                    azimuth_rad: az.to_radians(),
                }
            };
            // Astronomic north is undefined at the poles: no deflection there.
            let deflection = defl
                .filter(|_| lat.abs() < 89.9)
                .map(|(xi, eta)| Deflection::from_arcsec(xi, eta));
            Setup::new(SetupSpec {
                name: "P".into(),
                station,
                instrument_height_m: hi,
                orientation,
                backsight_hz_rad: hz_bs.to_radians(),
                deflection,
            })
            .expect("valid setup")
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn observe_inverts_reduce(
        setup in setup_strategy(),
        hz_deg in 0.0_f64..360.0,
        zenith_deg in 1.0_f64..179.0,
        slant_m in 0.5_f64..1000.0,
        ht in 0.0_f64..3.0,
        horizontal in any::<bool>(),
    ) {
        let mut obs = Observation::from_deg_slant(hz_deg, zenith_deg, slant_m, ht);
        if horizontal {
            obs.distance = Distance::HorizontalM(slant_m * zenith_deg.to_radians().sin());
        }
        let p = setup.reduce(&obs).unwrap();
        let back = setup.observe(&p, ht);
        // Rounding of ECEF (~1e-9 m) compared as arcs at the target.
        let dhz = onesite_core::rotation::wrap_pi(back.hz_rad - obs.hz_rad);
        prop_assert!(dhz.abs() * slant_m * zenith_deg.to_radians().sin() < 1e-8, "hz {dhz}");
        prop_assert!((back.zenith_rad - obs.zenith_rad).abs() * slant_m < 1e-8);
        prop_assert!((back.slant_m() - slant_m).abs() < 1e-8);
        prop_assert!((setup.reduce(&back).unwrap().0 - p.0).norm() < 1e-8);
    }
}
