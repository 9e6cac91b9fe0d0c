//! Target extraction against truth on synthetic scenes from the test-side generator (not the
//! simulator): VZ-400 noise, 0.03 deg steps, beam footprint with mixed edge echoes.

mod calibrate_support;

use calibrate_support::{scan_patches, Patch, ScannerModel, Shape};
use nalgebra::Vector3;
use onesite::extract::{extract_targets, CentreEstimator, ExtractConfig, RejectReason, Threshold};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_direction<R: Rng>(rng: &mut R) -> Vector3<f64> {
    // Around the horizon, where walls are.
    let phi = rng.gen_range(-3.1..3.1f64);
    let theta = rng.gen_range(70f64..110.0).to_radians();
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// RMS of the centre error per target, over targets at 5 to 20 m with incidence up to 45 deg.
#[test]
fn centre_error_is_below_one_millimetre_from_5_to_20_m() {
    let model = ScannerModel::default();
    let config = ExtractConfig::default();
    for range in [5.0, 10.0, 15.0, 20.0] {
        let mut rng = ChaCha8Rng::seed_from_u64(range as u64);
        let (mut sum2_c, mut sum2_g, mut sum2_se, mut n) = (0.0, 0.0, 0.0, 0);
        for _ in 0..12 {
            let centre = random_direction(&mut rng) * range;
            let incidence = rng.gen_range(0.0..45f64).to_radians();
            let patch = Patch::disc(
                centre,
                0.05,
                incidence,
                rng.gen_range(0.0..std::f64::consts::TAU),
            );
            let cloud = scan_patches(&[patch], &model, &mut rng);
            let ex = extract_targets(&cloud, &config);
            assert_eq!(ex.targets.len(), 1, "range {range}: {:?}", ex.rejected);
            let t = &ex.targets[0];
            sum2_c += (t.centroid_l_m - centre).norm_squared();
            sum2_g += (t.geometric_centre_l_m - centre).norm_squared();
            sum2_se += 3.0 * t.std_error_m.powi(2);
            n += 1;
            assert!((t.radius_m - 0.05).abs() < 0.01, "radius {}", t.radius_m);
            assert!((t.incidence_rad - incidence).abs() < 3f64.to_radians());
            assert!((t.range_m - range).abs() < 0.01);
            assert!(t.normal_l.dot(&patch.normal_l) > 0.99);
        }
        let rms_c = (sum2_c / n as f64).sqrt();
        let rms_g = (sum2_g / n as f64).sqrt();
        let rms_se = (sum2_se / n as f64).sqrt();
        println!(
            "range {range:>4} m: weighted centroid rms {:.3} mm, geometric {:.3} mm, \
             reported 3D std error {:.3} mm",
            rms_c * 1e3,
            rms_g * 1e3,
            rms_se * 1e3
        );
        assert!(
            rms_c < 1.0e-3,
            "weighted centroid rms {rms_c} m at {range} m"
        );
        assert!(
            rms_g < 2.0e-3,
            "geometric centre rms {rms_g} m at {range} m"
        );
        // The reported standard error is of the same size as the actual error.
        assert!(rms_se > 0.3 * rms_c && rms_se < 4.0 * rms_c.max(1e-4));
    }
}

#[test]
fn clutter_is_rejected_with_the_failed_test() {
    let model = ScannerModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let at = |x: f64, y: f64| Vector3::new(x, y, 0.3);
    let facing = |c: Vector3<f64>| -c.normalize();
    let patch = |c: Vector3<f64>, shape, spin_rad| Patch {
        centre_l_m: c,
        normal_l: facing(c),
        shape,
        spin_rad,
        reflectance_db: 15.0,
    };
    let target = Patch::disc(at(8.0, 0.0), 0.05, 0.2, 1.0);
    let patches = [
        target,
        // A licence plate.
        patch(
            at(8.0, 2.0),
            Shape::Rect {
                half_u_m: 0.26,
                half_v_m: 0.055,
            },
            0.0,
        ),
        // A square sticker of about the target's size.
        patch(
            at(8.0, -2.0),
            Shape::Rect {
                half_u_m: 0.045,
                half_v_m: 0.045,
            },
            0.3,
        ),
        // A round road sign.
        patch(at(0.0, 8.0), Shape::Disc { radius_m: 0.3 }, 0.0),
        // A small reflector.
        patch(at(0.0, -8.0), Shape::Disc { radius_m: 0.02 }, 0.0),
        // A dome-shaped reflector of the target's size.
        patch(
            at(-8.0, 1.0),
            Shape::Dome {
                radius_m: 0.05,
                sphere_m: 0.055,
            },
            0.0,
        ),
    ];
    let cloud = scan_patches(&patches, &model, &mut rng);
    let ex = extract_targets(&cloud, &ExtractConfig::default());
    assert_eq!(ex.targets.len(), 1, "{:#?}", ex.rejected);
    assert!((ex.targets[0].centroid_l_m - target.centre_l_m).norm() < 2e-3);
    let reason_near = |c: Vector3<f64>| {
        ex.rejected
            .iter()
            .filter(|r| r.points >= 12)
            .find(|r| (r.centroid_l_m - c).norm() < 0.3)
            .map(|r| r.reason)
    };
    assert!(matches!(
        reason_near(patches[1].centre_l_m),
        Some(RejectReason::WrongRadius { .. } | RejectReason::Elongated { .. })
    ));
    assert!(
        matches!(
            reason_near(patches[2].centre_l_m),
            Some(RejectReason::NotRound { .. })
        ),
        "{:?}",
        reason_near(patches[2].centre_l_m)
    );
    assert!(matches!(
        reason_near(patches[3].centre_l_m),
        Some(RejectReason::WrongRadius { radius_m, .. }) if radius_m > 0.25
    ));
    let small = ex
        .rejected
        .iter()
        .find(|r| (r.centroid_l_m - patches[4].centre_l_m).norm() < 0.1)
        .map(|r| r.reason);
    assert!(matches!(
        small,
        Some(RejectReason::WrongRadius { .. } | RejectReason::TooFewPoints { .. })
    ));
    assert!(
        matches!(
            reason_near(patches[5].centre_l_m),
            Some(RejectReason::NotFlat { .. })
        ),
        "{:?}",
        reason_near(patches[5].centre_l_m)
    );
}

#[test]
fn wall_echoes_below_the_threshold_are_ignored_and_geometric_centre_is_selectable() {
    let model = ScannerModel::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let target = Patch::disc(Vector3::new(6.0, 3.0, -0.5), 0.05, 0.4, 0.0);
    let cloud = scan_patches(&[target], &model, &mut rng);
    let config = ExtractConfig::default();
    let ex = extract_targets(&cloud, &config);
    // Most of the scanned window is wall, and the wall is far below the threshold.
    assert!(ex.points_in * 3 < cloud.len());
    assert_eq!(ex.targets.len(), 1);
    let t = &ex.targets[0];
    assert!(t.centre_disagreement_m < 2e-3);
    assert_eq!(t.centre(CentreEstimator::Geometric), t.geometric_centre_l_m);
    // With the threshold below the wall, the whole window is one big flat cluster.
    let low = ExtractConfig {
        threshold: Threshold::Reflectance { min_db: -30.0 },
        ..config
    };
    let ex = extract_targets(&cloud, &low);
    assert!(ex.targets.is_empty());
    assert!(matches!(
        ex.rejected[0].reason,
        RejectReason::WrongRadius { .. }
    ));
}
