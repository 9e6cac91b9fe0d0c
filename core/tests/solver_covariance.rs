//! The covariances against Monte-Carlo spreads of 500 noisy solves (seeded), and the
//! propagation of POS errors into the mounting parameters.

mod solver_common;

use nalgebra::{DMatrix, Matrix3, Matrix6, Rotation3, Vector3, Vector6};
use onesite_core::solver::{
    block_diagonal, pos_error_covariance, propagate_xv_covariance, solve, Fit, PointPair,
    PosStopErrors, SolverOptions,
};
use rand_chacha::ChaCha8Rng;
use solver_common::{layout, noise, paper_truth, rng, truth};

const TRIALS: usize = 500;

fn no_snooping() -> SolverOptions {
    SolverOptions {
        snooping: false,
        ..SolverOptions::default()
    }
}

/// `[lever_arm; angles]` of a fit, the angles unwrapped next to `reference`.
fn params(fit: &Fit, reference: &Vector3<f64>) -> Vector6<f64> {
    let a = fit.angles_rad;
    let mut out = Vector6::zeros();
    out.fixed_rows_mut::<3>(0).copy_from(&fit.lever_arm_m);
    for k in 0..3 {
        out[3 + k] = reference[k] + onesite_core::solver::wrap_pi(a[k] - reference[k]);
    }
    out
}

fn sample_covariance(samples: &[Vector6<f64>]) -> Matrix6<f64> {
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<Vector6<f64>>() / n;
    samples
        .iter()
        .map(|s| (s - mean) * (s - mean).transpose())
        .sum::<Matrix6<f64>>()
        / (n - 1.0)
}

/// The standard deviation of a standard deviation estimated from 500 samples is 3.2 %, so the
/// 10 % bound is about 3 of those.
fn assert_sigmas_close(predicted: &Matrix6<f64>, observed: &Matrix6<f64>, what: &str) {
    for k in 0..6 {
        let p = predicted[(k, k)].sqrt();
        let o = observed[(k, k)].sqrt();
        assert!(
            (o / p - 1.0).abs() < 0.10,
            "{what}: parameter {k}: predicted sigma {p:.3e}, Monte-Carlo {o:.3e}"
        );
    }
}

/// Noisy copies of the true pairs with per-point covariances `cov_l`, `cov_v`.
fn noisy(
    clean_l: &[Vector3<f64>],
    clean_v: &[Vector3<f64>],
    cov_l: &[Matrix3<f64>],
    sigma_v: f64,
    g: &mut ChaCha8Rng,
) -> Vec<PointPair> {
    clean_l
        .iter()
        .zip(clean_v)
        .zip(cov_l)
        .enumerate()
        .map(|(i, ((l, v), c))| {
            let chol = c.cholesky().unwrap().l();
            PointPair {
                id: format!("T{i}"),
                x_l: l + chol * noise(g, 1.0),
                x_v: v + noise(g, sigma_v),
                cov_l_m2: *c,
                cov_v_m2: Matrix3::identity() * sigma_v * sigma_v,
            }
        })
        .collect()
}

#[test]
fn covariance_matches_monte_carlo_spread() {
    let t = paper_truth();
    let mut g = rng(2024);
    let clean_l = layout(&mut g, 6);
    let clean_v: Vec<_> = clean_l.iter().map(|p| t.apply(p)).collect();
    // Anisotropic scanner errors: 5 mm along the beam, 1.5 mm across.
    let cov_l: Vec<Matrix3<f64>> = clean_l
        .iter()
        .map(|p| {
            let d = p.normalize();
            Matrix3::identity() * 1.5e-3f64.powi(2)
                + d * d.transpose() * (5e-3f64.powi(2) - 1.5e-3f64.powi(2))
        })
        .collect();
    let reference = Vector3::new(178.9429f64, -0.0960, -60.1544).map(f64::to_radians);
    let mut samples = Vec::with_capacity(TRIALS);
    let mut predicted = Matrix6::zeros();
    let mut variance_factor_sum = 0.0;
    for _ in 0..TRIALS {
        let p = noisy(&clean_l, &clean_v, &cov_l, 1e-3, &mut g);
        let fit = solve(&p, &no_snooping()).unwrap();
        samples.push(params(&fit, &reference));
        predicted += fit.covariance_unscaled.unwrap();
        variance_factor_sum += fit.sigma0 * fit.sigma0;
    }
    predicted /= TRIALS as f64;
    let observed = sample_covariance(&samples);
    assert_sigmas_close(&predicted, &observed, "a-priori covariance");
    // The a-posteriori variance factor averages to 1 when the a-priori model is right.
    let mean_vf = variance_factor_sum / TRIALS as f64;
    assert!(
        (mean_vf - 1.0).abs() < 0.1,
        "mean variance factor {mean_vf}"
    );
    // And the mean is the truth (no bias beyond the spread).
    let mean = samples.iter().sum::<Vector6<f64>>() / TRIALS as f64;
    for k in 0..3 {
        assert!(
            (mean[k] - t.translation_m[k]).abs()
                < 4.0 * observed[(k, k)].sqrt() / (TRIALS as f64).sqrt()
        );
    }
}

#[test]
fn scaled_covariance_follows_the_actual_noise() {
    // Stated 1 mm, actual 3 mm: the unscaled covariance is 3x optimistic, the scaled one right.
    let t = truth([2.0, 1.0, -30.0], [0.4, 0.1, -0.3]);
    let mut g = rng(99);
    let clean_l = layout(&mut g, 5);
    let clean_v: Vec<_> = clean_l.iter().map(|p| t.apply(p)).collect();
    let reference = Vector3::new(2.0f64, 1.0, -30.0).map(f64::to_radians);
    let mut samples = Vec::new();
    let mut scaled = Matrix6::zeros();
    for _ in 0..TRIALS {
        let p: Vec<PointPair> = clean_l
            .iter()
            .zip(&clean_v)
            .enumerate()
            .map(|(i, (l, v))| {
                PointPair::isotropic(format!("{i}"), l + noise(&mut g, 3e-3), *v, 1e-3, 1e-9)
            })
            .collect();
        let fit = solve(&p, &no_snooping()).unwrap();
        samples.push(params(&fit, &reference));
        scaled += fit.covariance.unwrap();
    }
    scaled /= TRIALS as f64;
    assert_sigmas_close(&scaled, &sample_covariance(&samples), "scaled covariance");
}

#[test]
fn pos_errors_propagate_into_the_parameters() {
    let t = paper_truth();
    let stop = PosStopErrors {
        roll_rad: 0.01,
        pitch_rad: -0.02,
        heading_rad: 1.2,
        sigma_position_ned_m: Vector3::new(0.02, 0.02, 0.05),
        sigma_attitude_rad: Vector3::new(0.005f64, 0.005, 0.02).map(f64::to_radians),
    };
    let mut g = rng(80);
    let clean_l = layout(&mut g, 6);
    let clean_v: Vec<_> = clean_l.iter().map(|p| t.apply(p)).collect();
    let r_n_from_v = Rotation3::from_euler_angles(stop.roll_rad, stop.pitch_rad, stop.heading_rad);
    let x_n: Vec<_> = clean_v.iter().map(|v| r_n_from_v * v).collect();
    let reference = Vector3::new(178.9429f64, -0.0960, -60.1544).map(f64::to_radians);
    let pairs_of = |x_v: &[Vector3<f64>]| -> Vec<PointPair> {
        clean_l
            .iter()
            .zip(x_v)
            .enumerate()
            .map(|(i, (l, v))| PointPair::isotropic(format!("{i}"), *l, *v, 1e-3, 1e-3))
            .collect()
    };
    let mut samples = Vec::new();
    for _ in 0..TRIALS {
        // The POS is wrong by a common position and attitude error for the whole stop.
        let dp = noise(&mut g, 1.0).component_mul(&stop.sigma_position_ned_m);
        let da = noise(&mut g, 1.0).component_mul(&stop.sigma_attitude_rad);
        let r_est = Rotation3::from_euler_angles(
            stop.roll_rad + da[0],
            stop.pitch_rad + da[1],
            stop.heading_rad + da[2],
        );
        let x_v: Vec<_> = x_n.iter().map(|x| r_est.inverse() * (x - dp)).collect();
        let fit = solve(&pairs_of(&x_v), &no_snooping()).unwrap();
        samples.push(params(&fit, &reference));
    }
    let nominal = pairs_of(&clean_v);
    let fit = solve(&nominal, &no_snooping()).unwrap();
    let c = pos_error_covariance(&clean_v, &stop);
    let prop = propagate_xv_covariance(&fit, &nominal, &c).unwrap();
    assert_sigmas_close(
        &prop.angles.unwrap(),
        &sample_covariance(&samples),
        "POS propagation",
    );
    // A stop's position error goes straight into the lever arm (about 2, 2, 5 cm).
    let s = prop.angles.unwrap().diagonal().map(f64::sqrt);
    assert!(s[2] > 0.04 && s[2] < 0.06, "{s:?}");

    // Wrong size: a typed error with the numbers.
    let err = propagate_xv_covariance(&fit, &nominal, &DMatrix::zeros(9, 9)).unwrap_err();
    assert!(err.to_string().contains("18x18"), "{err}");
    // Two independent stops: the block-diagonal form has the blocks in place.
    let both = block_diagonal(&[c.clone(), c.clone()]);
    assert_eq!(both.nrows(), 36);
    assert_eq!(both[(20, 20)], c[(2, 2)]);
}
