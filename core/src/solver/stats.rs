//! The chi-square distribution, for the outlier and global tests: the regularised lower
//! incomplete gamma function (series below `a + 1`, Lentz continued fraction above) and its
//! inverse by bisection.

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// Regularised lower incomplete gamma `P(a, x)`, `a > 0`, `x >= 0`.
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefix = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let mut term = 1.0 / a;
        let mut sum = term;
        let mut n = a;
        for _ in 0..1000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() + log_prefix).exp().min(1.0)
    } else {
        // Q(a, x) by the continued fraction (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (1.0 - (log_prefix.exp() * h)).max(0.0)
    }
}

/// Chi-square cumulative distribution `P(X <= x)` with `dof` degrees of freedom (`dof >= 1`).
pub fn chi2_cdf(x: f64, dof: usize) -> f64 {
    gamma_p(dof as f64 / 2.0, x / 2.0)
}

/// The `p`-quantile of chi-square with `dof` degrees of freedom (`0 < p < 1`, `dof >= 1`):
/// e.g. `chi2_quantile(1.0 - 0.001, 3)` = 16.266.
pub fn chi2_quantile(p: f64, dof: usize) -> f64 {
    bisect(|x| chi2_cdf(x, dof), p)
}

/// Regularised incomplete beta `I_x(a, b)` (continued fraction, modified Lentz).
fn beta_i(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    // The fraction converges fast below the mean; use the symmetry above it.
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - beta_i(b, a, 1.0 - x);
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let tiny = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..1000 {
        let m = m as f64;
        for num in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + num * d;
            if d.abs() < tiny {
                d = tiny;
            }
            c = 1.0 + num / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (ln_front.exp() * h / a).clamp(0.0, 1.0)
}

/// Fisher F cumulative distribution with `d1`, `d2` degrees of freedom (both >= 1).
pub fn f_cdf(x: f64, d1: usize, d2: usize) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let (a, b) = (d1 as f64, d2 as f64);
    beta_i(a / 2.0, b / 2.0, a * x / (a * x + b))
}

/// The `p`-quantile of F(`d1`, `d2`) (`0 < p < 1`), e.g. `f_quantile(0.999, 3, 10)` = 12.55.
pub fn f_quantile(p: f64, d1: usize, d2: usize) -> f64 {
    bisect(|x| f_cdf(x, d1, d2), p)
}

/// Solves `cdf(x) = p` for an increasing `cdf` on `[0, inf)`.
fn bisect(cdf: impl Fn(f64) -> f64, p: f64) -> f64 {
    let mut hi = 1.0;
    while cdf(hi) < p && hi < 1e12 {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        // Standard chi-square table values.
        for (p, k, q) in [
            (0.95, 1, 3.841_459),
            (0.999, 1, 10.827_566),
            (0.999, 2, 13.815_511),
            (0.999, 3, 16.266_236),
            (0.975, 10, 20.483_177),
            (0.025, 10, 3.246_973),
            (0.5, 30, 29.336_030),
        ] {
            let got = chi2_quantile(p, k);
            assert!((got - q).abs() < 1e-5, "chi2({k}) at {p}: {got} vs {q}");
        }
    }

    #[test]
    fn f_quantiles_match_tables() {
        for (p, d1, d2, q) in [
            (0.95, 1, 10, 4.964_603),
            (0.99, 3, 12, 5.952_545),
            (0.999, 3, 10, 12.552_6),
            (0.95, 3, 30, 2.922_277),
        ] {
            let got = f_quantile(p, d1, d2);
            assert!(
                (got - q).abs() < 1e-4 * q,
                "F({d1},{d2}) at {p}: {got} vs {q}"
            );
        }
        // F(1, d) is the square of Student's t(d), F(k, inf) is chi2(k)/k.
        assert!((f_quantile(0.999, 3, 100_000) - chi2_quantile(0.999, 3) / 3.0).abs() < 1e-3);
    }

    #[test]
    fn cdf_of_two_dof_is_exponential() {
        for x in [0.1, 1.0, 5.0, 20.0] {
            let exact = 1.0 - (-x / 2.0f64).exp();
            assert!((chi2_cdf(x, 2) - exact).abs() < 1e-13);
        }
    }
}
