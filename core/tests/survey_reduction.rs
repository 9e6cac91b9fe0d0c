//! Survey reduction: hand-checked cases, the PROJ fixture, round trips, deflection of the
//! vertical and the errors.

use approx::assert_abs_diff_eq;
use nalgebra::Vector3;
use onesite_core::geodesy::{ecef_to_geodetic, Ecef, Geodetic, LocalLevel};
use onesite_core::survey::{
    r_n_from_a, reduction_notes, Deflection, Distance, Observation, Orientation, Setup, SetupSpec,
    SurveyError,
};
use serde::Deserialize;

const LAT_DEG: f64 = 34.25;
const LON_DEG: f64 = 108.93;
const H_M: f64 = 405.0;

fn spec(orientation: Orientation, instrument_height_m: f64) -> SetupSpec {
    SetupSpec {
        name: "A".into(),
        station: Geodetic::from_deg(LAT_DEG, LON_DEG, H_M),
        instrument_height_m,
        orientation,
        backsight_hz_rad: 0.0,
        deflection: None,
    }
}

fn azimuth(deg: f64) -> Orientation {
    Orientation::BacksightAzimuth {
        azimuth_rad: deg.to_radians(),
    }
}

fn ned_from_station(setup: &Setup, p: &Ecef) -> Vector3<f64> {
    LocalLevel::at(setup.spec().station).ned_of(p)
}

#[test]
fn target_due_north_by_hand() {
    // Backsight due north, hz 0, zenith 80 deg, slant 50 m, instrument 1.5 m, prism 0.2 m:
    // n = 50 sin 80, e = 0, up = 1.5 + 50 cos 80 - 0.2.
    let setup = Setup::new(spec(azimuth(0.0), 1.5)).unwrap();
    let obs = Observation::from_deg_slant(0.0, 80.0, 50.0, 0.2);
    let p = setup.reduce(&obs).unwrap();
    let z = 80.0_f64.to_radians();
    let want = Vector3::new(50.0 * z.sin(), 0.0, -(1.5 + 50.0 * z.cos() - 0.2));
    assert_abs_diff_eq!(ned_from_station(&setup, &p), want, epsilon = 1e-9);
    // The same in ECEF, written out with the conventions' r_n_from_e rows: north and down.
    let (lat, lon) = (LAT_DEG.to_radians(), LON_DEG.to_radians());
    let north_e = Vector3::new(-lat.sin() * lon.cos(), -lat.sin() * lon.sin(), lat.cos());
    let down_e = Vector3::new(-lat.cos() * lon.cos(), -lat.cos() * lon.sin(), -lat.sin());
    let want_e = setup.station_ecef().0 + north_e * want.x + down_e * want.z;
    assert_abs_diff_eq!(p.0, want_e, epsilon = 1e-9);
}

#[test]
fn target_due_east_from_a_rotated_backsight() {
    // Backsight at azimuth 30 deg; hz 60 deg points due east. Horizontal sight.
    let setup = Setup::new(spec(azimuth(30.0), 1.6)).unwrap();
    let p = setup
        .reduce(&Observation::from_deg_slant(60.0, 90.0, 25.0, 0.0))
        .unwrap();
    assert_abs_diff_eq!(
        ned_from_station(&setup, &p),
        Vector3::new(0.0, 25.0, -1.6),
        epsilon = 1e-9
    );
}

#[test]
fn slant_distance_is_not_horizontal() {
    // The paper's eq. 2 as printed would put the target 100 m north; the consistent form puts
    // it 100 sin(z) m north.
    let setup = Setup::new(spec(azimuth(0.0), 0.0)).unwrap();
    let z_deg = 60.0_f64;
    let slant = setup
        .reduce(&Observation::from_deg_slant(0.0, z_deg, 100.0, 0.0))
        .unwrap();
    let ned = ned_from_station(&setup, &slant);
    assert_abs_diff_eq!(ned.x, 100.0 * z_deg.to_radians().sin(), epsilon = 1e-9);
    assert_abs_diff_eq!(ned.z, -100.0 * z_deg.to_radians().cos(), epsilon = 1e-9);
    // Declared horizontal: 100 m north, height from cot(z).
    let mut obs = Observation::from_deg_slant(0.0, z_deg, 0.0, 0.0);
    obs.distance = Distance::HorizontalM(100.0);
    let horiz = ned_from_station(&setup, &setup.reduce(&obs).unwrap());
    assert_abs_diff_eq!(horiz.x, 100.0, epsilon = 1e-9);
    assert_abs_diff_eq!(horiz.z, -100.0 / z_deg.to_radians().tan(), epsilon = 1e-9);
}

#[test]
fn backsight_point_orients_like_its_azimuth() {
    // A backsight 200 m away at azimuth 123.4 deg and 3 m higher; the setup oriented on it
    // must reduce like the one oriented on the azimuth.
    let station = Geodetic::from_deg(LAT_DEG, LON_DEG, H_M);
    let ll = LocalLevel::at(station);
    let a = 123.4_f64.to_radians();
    let bs = ll.ecef_of_ned(&Vector3::new(200.0 * a.cos(), 200.0 * a.sin(), -3.0));
    let by_point = Setup::new(spec(Orientation::BacksightPoint { point: bs }, 1.5)).unwrap();
    let by_azimuth = Setup::new(spec(azimuth(123.4), 1.5)).unwrap();
    assert_abs_diff_eq!(by_point.backsight_azimuth_rad(), a, epsilon = 1e-12);
    let obs = Observation::from_deg_slant(47.0, 95.0, 80.0, 0.0);
    let p1 = by_point.reduce(&obs).unwrap();
    let p2 = by_azimuth.reduce(&obs).unwrap();
    assert!((p1.0 - p2.0).norm() < 1e-8);
    // Sighting the backsight reads the backsight hz (0).
    let o = by_point.observe(&bs, 0.0);
    assert_abs_diff_eq!(o.hz_rad.sin(), 0.0, epsilon = 1e-12);
}

#[test]
fn backsight_hz_reading_shifts_the_circle() {
    let mut s = spec(azimuth(10.0), 1.5);
    s.backsight_hz_rad = 25.0_f64.to_radians();
    let setup = Setup::new(s).unwrap();
    // hz 25 is the backsight (azimuth 10); hz 105 is azimuth 90 (east).
    let p = setup
        .reduce(&Observation::from_deg_slant(105.0, 90.0, 10.0, 0.0))
        .unwrap();
    assert_abs_diff_eq!(
        ned_from_station(&setup, &p),
        Vector3::new(0.0, 10.0, -1.5),
        epsilon = 1e-9
    );
}

#[derive(Deserialize)]
struct GeoPoint {
    lat_deg: f64,
    lon_deg: f64,
    h_m: f64,
}

#[derive(Deserialize)]
struct SurveyCase {
    station: GeoPoint,
    backsight_azimuth_deg: f64,
    hz_deg: f64,
    zenith_deg: f64,
    slant_m: f64,
    instrument_height_m: f64,
    target_height_m: f64,
    target_ecef_m: [f64; 3],
}

#[derive(Deserialize)]
struct Fixture {
    survey: Vec<SurveyCase>,
}

#[test]
fn matches_the_proj_topocentric_fixture() {
    let f: Fixture = serde_json::from_str(include_str!("fixtures/geodesy.json")).unwrap();
    assert!(f.survey.len() >= 10);
    for c in &f.survey {
        let setup = Setup::new(SetupSpec {
            name: "fixture".into(),
            station: Geodetic::from_deg(c.station.lat_deg, c.station.lon_deg, c.station.h_m),
            instrument_height_m: c.instrument_height_m,
            orientation: azimuth(c.backsight_azimuth_deg),
            backsight_hz_rad: 0.0,
            deflection: None,
        })
        .unwrap();
        let obs = Observation::from_deg_slant(c.hz_deg, c.zenith_deg, c.slant_m, c.target_height_m);
        let p = setup.reduce(&obs).unwrap();
        let d = (p.0 - Vector3::from(c.target_ecef_m)).norm();
        assert!(d < 1e-7, "{d} m from PROJ");
        // And back to the same observation: angles compared as arcs at the target, since the
        // ECEF difference carries ~1e-9 m of rounding whatever the distance.
        let back = setup.observe(&p, c.target_height_m);
        let dhz = onesite_core::rotation::wrap_pi(back.hz_rad - c.hz_deg.to_radians());
        assert!(dhz.abs() * c.slant_m < 1e-8, "hz {dhz} rad");
        let dz = back.zenith_rad - c.zenith_deg.to_radians();
        assert!(dz.abs() * c.slant_m < 1e-8, "zenith {dz} rad");
        assert_abs_diff_eq!(back.slant_m(), c.slant_m, epsilon = 1e-8);
    }
}

#[test]
fn forward_inverse_round_trip_with_deflection_and_backsight_point() {
    let station = Geodetic::from_deg(-33.87, 151.21, 58.0);
    let bs = LocalLevel::at(station).ecef_of_ned(&Vector3::new(-40.0, 70.0, 1.0));
    let setup = Setup::new(SetupSpec {
        name: "B".into(),
        station,
        instrument_height_m: 1.55,
        orientation: Orientation::BacksightPoint { point: bs },
        backsight_hz_rad: 1.0,
        deflection: Some(Deflection::from_arcsec(7.0, -4.0)),
    })
    .unwrap();
    for i in 0..40 {
        let t = f64::from(i);
        let target = LocalLevel::at(station).ecef_of_ned(&Vector3::new(
            60.0 * (0.37 * t).cos(),
            60.0 * (0.37 * t).sin(),
            -10.0 + 0.5 * t,
        ));
        let obs = setup.observe(&target, 0.1 * (t % 3.0));
        assert!((0.0..std::f64::consts::TAU).contains(&obs.hz_rad));
        let back = setup.reduce(&obs).unwrap();
        assert!(
            (back.0 - target.0).norm() < 1e-9,
            "{}",
            (back.0 - target.0).norm()
        );
    }
    // Sighting the backsight point reads the backsight hz even with a deflection.
    let o = setup.observe(&bs, 0.0);
    assert_abs_diff_eq!(o.hz_rad, 1.0, epsilon = 1e-12);
}

#[test]
fn deflection_of_5_arcsec_moves_a_target_at_50_m_by_1_2_mm() {
    let plain = Setup::new(spec(azimuth(0.0), 1.5)).unwrap();
    let mut s = spec(azimuth(0.0), 1.5);
    s.deflection = Some(Deflection::from_arcsec(5.0, 0.0));
    let tilted = Setup::new(s).unwrap();
    // A horizontal sight 50 m to the north: the astronomic horizon dips to the north by xi.
    let obs = Observation::from_deg_slant(0.0, 90.0, 50.0, 0.0);
    let d = ned_from_station(&plain, &tilted.reduce(&obs).unwrap())
        - ned_from_station(&plain, &plain.reduce(&obs).unwrap());
    let expect = 50.0 * 5.0_f64.to_radians() / 3600.0;
    assert_abs_diff_eq!(d.z, expect, epsilon = 2e-6);
    assert!((d.norm() - 1.212e-3).abs() < 2e-6, "{d}");
    // To the east, eta moves it the same way.
    let mut s = spec(azimuth(90.0), 1.5);
    s.deflection = Some(Deflection::from_arcsec(0.0, 5.0));
    let east = Setup::new(s).unwrap();
    let plain_east = Setup::new(spec(azimuth(90.0), 1.5)).unwrap();
    let d = ned_from_station(&plain, &east.reduce(&obs).unwrap())
        - ned_from_station(&plain, &plain_east.reduce(&obs).unwrap());
    assert_abs_diff_eq!(d.z, expect, epsilon = 2e-6);
}

#[test]
fn astronomic_north_follows_the_laplace_equation() {
    // A - alpha = eta tan(lat) to first order: astronomic north is rotated by -eta tan(lat) from
    // geodetic north (the tolerance, 0.002 arcsec, leaves room for the second-order terms).
    let lat = 50.0_f64.to_radians();
    let d = Deflection::from_arcsec(3.0, 10.0);
    let x_a = r_n_from_a(lat, Some(&d)) * Vector3::x();
    let rot = x_a.y.atan2(x_a.x);
    assert_abs_diff_eq!(rot, -d.eta_rad * lat.tan(), epsilon = 1e-8);
}

#[test]
fn geodetic_output_is_consistent() {
    let setup = Setup::new(spec(azimuth(0.0), 1.5)).unwrap();
    let p = setup
        .reduce(&Observation::from_deg_slant(0.0, 90.0, 0.0, 1.5))
        .unwrap();
    // A zero-length shot with the prism at instrument height is the station mark itself.
    let g = ecef_to_geodetic(&p);
    assert_abs_diff_eq!(g.lat_deg(), LAT_DEG, epsilon = 1e-12);
    assert_abs_diff_eq!(g.h_m, H_M, epsilon = 1e-9);
}

#[test]
fn bad_values_are_typed_errors() {
    let setup = Setup::new(spec(azimuth(0.0), 1.5)).unwrap();
    let r = setup.reduce(&Observation::from_deg_slant(0.0, 181.0, 5.0, 0.0));
    assert!(
        matches!(r, Err(SurveyError::ZenithOutOfRange { .. })),
        "{r:?}"
    );
    let r = setup.reduce(&Observation::from_deg_slant(0.0, 90.0, -5.0, 0.0));
    assert!(
        matches!(
            r,
            Err(SurveyError::Negative {
                field: "slant_m",
                ..
            })
        ),
        "{r:?}"
    );
    let r = setup.reduce(&Observation::from_deg_slant(f64::NAN, 90.0, 5.0, 0.0));
    assert!(
        matches!(
            r,
            Err(SurveyError::NotFinite {
                field: "hz_deg",
                ..
            })
        ),
        "{r:?}"
    );
    let mut obs = Observation::from_deg_slant(0.0, 0.0, 0.0, 0.0);
    obs.distance = Distance::HorizontalM(3.0);
    let r = setup.reduce(&obs);
    assert!(matches!(
        r,
        Err(SurveyError::VerticalSightWithHorizontalDistance { .. })
    ));

    let r = Setup::new(spec(azimuth(0.0), -1.0));
    assert!(matches!(
        r,
        Err(SurveyError::Negative {
            field: "instrument_height_m",
            ..
        })
    ));
    // Lengths beyond any total station's range: a huge slant or target height, a horizontal
    // distance on a sight just off the vertical, a huge instrument height.
    for (obs, field) in [
        (
            Observation::from_deg_slant(0.0, 90.0, 1e300, 0.0),
            "slant_m",
        ),
        (
            Observation::from_deg_slant(0.0, 90.0, 5.0, -2e5),
            "target_height_m",
        ),
        (
            Observation {
                distance: Distance::HorizontalM(3.0),
                ..Observation::from_deg_slant(0.0, 1e-12, 0.0, 0.0)
            },
            "horiz_m / sin(zenith)",
        ),
    ] {
        match setup.reduce(&obs) {
            Err(SurveyError::TooLong {
                field: f, max_m, ..
            }) => {
                assert_eq!((f, max_m), (field, onesite_core::survey::MAX_LENGTH_M))
            }
            other => panic!("{field}: {other:?}"),
        }
    }
    let r = setup.reduce(&Observation::from_deg_slant(1e308, 90.0, 5.0, 0.0));
    assert!(
        matches!(
            r,
            Err(SurveyError::AngleTooLarge {
                field: "hz_deg",
                max_deg: 3600.0,
                ..
            })
        ),
        "{r:?}"
    );
    let r = Setup::new(spec(azimuth(4000.0), 1.5));
    assert!(
        matches!(
            r,
            Err(SurveyError::AngleTooLarge {
                field: "backsight_azimuth_deg",
                ..
            })
        ),
        "{r:?}"
    );
    let r = Setup::new(spec(azimuth(0.0), 1e300));
    assert!(
        matches!(
            r,
            Err(SurveyError::TooLong {
                field: "instrument_height_m",
                ..
            })
        ),
        "{r:?}"
    );
    let over = Setup::new(spec(
        Orientation::BacksightPoint {
            point: Geodetic::from_deg(LAT_DEG, LON_DEG, H_M + 50.0).to_ecef(),
        },
        1.5,
    ));
    assert!(
        matches!(over, Err(SurveyError::BacksightTooClose { .. })),
        "{over:?}"
    );
    let mut s = spec(azimuth(0.0), 1.5);
    s.station = Geodetic::from_deg(90.0, 0.0, 0.0);
    s.deflection = Some(Deflection::from_arcsec(1.0, 1.0));
    assert!(matches!(
        Setup::new(s),
        Err(SurveyError::DeflectionAtPole { .. })
    ));
}

#[test]
fn notes_state_the_approximations() {
    let plain = Setup::new(spec(azimuth(0.0), 1.5)).unwrap();
    let mut s = spec(azimuth(0.0), 1.5);
    s.name = "B".into();
    s.deflection = Some(Deflection::from_arcsec(5.0, -2.0));
    let tilted = Setup::new(s).unwrap();
    let notes = reduction_notes(&[plain, tilted], false).join("\n");
    assert!(notes.contains("sin(zenith)"));
    assert!(notes.contains("distance: slant"));
    assert!(notes.contains("setup A: plumb line taken as the ellipsoid normal"));
    assert!(notes
        .contains("setup B: deflection of the vertical applied, xi = 5.000 arcsec, eta = -2.000"));
}
