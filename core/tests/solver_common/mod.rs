//! Shared synthetic-data helpers of the solver tests: seeded layouts, known truths, noise.
#![allow(
    dead_code,
    reason = "each test file uses its own subset of the helpers"
)]

use nalgebra::{Rotation3, Vector3};
use onesite_core::solver::{PointPair, RigidTransform};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// The truth: `r_v_from_l = Rz(oz) Ry(oy) Rx(ox)` from degrees, and a lever arm in m.
pub fn truth(angles_deg: [f64; 3], lever_arm_m: [f64; 3]) -> RigidTransform {
    RigidTransform {
        r_v_from_l: Rotation3::from_euler_angles(
            angles_deg[0].to_radians(),
            angles_deg[1].to_radians(),
            angles_deg[2].to_radians(),
        ),
        translation_m: Vector3::from(lever_arm_m),
    }
}

/// The paper's example mounting (lever arm and angles of method.md).
pub fn paper_truth() -> RigidTransform {
    truth([178.9429, -0.0960, -60.1544], [-1.3787, 0.3238, 0.3745])
}

/// `n` targets around the scanner, 4 to 25 m away, heights -2 to 6 m (frame l, m).
pub fn layout(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|_| {
            let range = rng.gen_range(4.0..25.0);
            let az: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            Vector3::new(range * az.cos(), range * az.sin(), rng.gen_range(-2.0..6.0))
        })
        .collect()
}

/// Gaussian noise vector with standard deviation `sigma` per coordinate.
pub fn noise(rng: &mut ChaCha8Rng, sigma: f64) -> Vector3<f64> {
    if sigma == 0.0 {
        return Vector3::zeros();
    }
    let n = Normal::new(0.0, sigma).unwrap();
    Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng))
}

/// Pairs `T{i}` of `x_l` and `truth(x_l)`, each side with its own isotropic noise and stated
/// sigma.
pub fn pairs(
    truth: &RigidTransform,
    x_l: &[Vector3<f64>],
    sigma_l_m: f64,
    sigma_v_m: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<PointPair> {
    x_l.iter()
        .enumerate()
        .map(|(i, p)| {
            let v = truth.apply(p) + noise(rng, sigma_v_m);
            let l = p + noise(rng, sigma_l_m);
            PointPair::isotropic(
                format!("T{i}"),
                l,
                v,
                sigma_l_m.max(1e-4),
                sigma_v_m.max(1e-4),
            )
        })
        .collect()
}

/// Frobenius distance between two rotation matrices (precise near zero, unlike `angle_to`).
pub fn rot_diff(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    (a.matrix() - b.matrix()).norm()
}

pub mod site;
