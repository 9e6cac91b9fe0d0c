//! Baarda data snooping, 3D form: for each point the statistic `T_i = v_i^T Q_vv,i^+ v_i`
//! (a-priori variance factor 1) is chi-square with `rank(Q_vv,i)` (normally 3) degrees of
//! freedom under H0; it is the likelihood-ratio test of a 3D bias at that one point. The point
//! with the largest `T_i / chi2_(1-alpha)(dof_i)` is rejected if that ratio exceeds 1, then the
//! adjustment is repeated without it, one point at a time.
//!
//! With [`TestVariance::Estimated`] the variance factor is not trusted: the statistic is
//! `F_i = (T_i / k) / ((v^T W v - T_i) / (dof - k))`, the leave-one-out variance ratio, which is
//! F(k, dof - k) under H0 (`v^T W v - T_i` is the `v^T W v` of the adjustment without point i).
//!
//! `Q_vv,i = Q_ll,i - A_i Q_xx A_i^T` for a point in the adjustment. For a point already
//! removed, its residual is predicted from the others, so its covariance is
//! `Q_ll,i + A_i Q_xx A_i^T`.

use nalgebra::{Cholesky, Matrix3, SymmetricEigen, Vector3};

use super::gauss_newton::{combined_covariance, jacobian, predict, Adjustment, Observation};
use super::stats::{chi2_quantile, f_quantile};
use super::types::TestVariance;

/// Eigenvalues of the whitened residual covariance below this count as zero (its eigenvalues
/// are the point's redundancy components, between 0 and 1 for a used point).
const RANK_TOL: f64 = 1e-9;

/// The outcome of testing one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PointTest {
    pub statistic: f64,
    pub dof: usize,
    pub standardised: Vector3<f64>,
    pub redundancy: f64,
}

/// A point's test against its critical value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Decision {
    /// `T` (a priori) or `F` (estimated).
    pub statistic: f64,
    pub critical_value: f64,
    pub dof_denominator: usize,
    /// `statistic / critical_value`.
    pub ratio: f64,
}

impl PointTest {
    /// The test of this point in an adjustment with `v^T W v = vtwv` and `dof_total`; `None`
    /// when the point cannot be tested (no redundancy, or too few dof for the F test).
    pub fn decide(
        &self,
        alpha: f64,
        mode: TestVariance,
        vtwv: f64,
        dof_total: usize,
    ) -> Option<Decision> {
        if self.dof == 0 || !self.statistic.is_finite() {
            return None;
        }
        let d = match mode {
            TestVariance::Estimated => {
                let den = dof_total.checked_sub(self.dof).filter(|d| *d > 0)?;
                let rest = (vtwv - self.statistic).max(f64::MIN_POSITIVE) / den as f64;
                let f = (self.statistic / self.dof as f64) / rest;
                let critical_value = f_quantile(1.0 - alpha, self.dof, den);
                Decision {
                    statistic: f,
                    critical_value,
                    dof_denominator: den,
                    ratio: f / critical_value,
                }
            }
            _ => {
                let critical_value = chi2_quantile(1.0 - alpha, self.dof);
                Decision {
                    statistic: self.statistic,
                    critical_value,
                    dof_denominator: 0,
                    ratio: self.statistic / critical_value,
                }
            }
        };
        Some(d)
    }
}

/// Tests a residual `v` with covariance `q` against the point's own covariance `c`.
fn test_residual(v: &Vector3<f64>, q: &Matrix3<f64>, c: &Matrix3<f64>) -> PointTest {
    let standardised = Vector3::from_fn(|j, _| {
        let var = q[(j, j)];
        if var > RANK_TOL * c[(j, j)] {
            v[j] / var.sqrt()
        } else {
            0.0
        }
    });
    let Some(chol) = Cholesky::new(*c) else {
        return PointTest {
            statistic: f64::NAN,
            dof: 0,
            standardised,
            redundancy: 0.0,
        };
    };
    // Whitened: q_w = L^-1 q L^-T, v_w = L^-1 v.
    let l = chol.l();
    let l_inv = l.try_inverse().unwrap_or_else(Matrix3::zeros);
    let q_w = l_inv * q * l_inv.transpose();
    let v_w = l_inv * v;
    let eig = SymmetricEigen::new((q_w + q_w.transpose()) * 0.5);
    let mut statistic = 0.0;
    let mut dof = 0;
    for k in 0..3 {
        let lambda = eig.eigenvalues[k];
        if lambda > RANK_TOL {
            let proj = eig.eigenvectors.column(k).dot(&v_w);
            statistic += proj * proj / lambda;
            dof += 1;
        }
    }
    PointTest {
        statistic,
        dof,
        standardised,
        redundancy: q_w.trace(),
    }
}

/// Tests the `k`-th point of the adjustment.
pub(crate) fn test_used<const P: usize>(adj: &Adjustment<P>, k: usize) -> PointTest {
    let a = &adj.jacobian[k];
    let q = adj.cov[k] - a * adj.q_xx * a.transpose();
    test_residual(&adj.residuals[k], &((q + q.transpose()) * 0.5), &adj.cov[k])
}

/// Tests a point left out of the adjustment against its prediction. Returns the residual too.
pub(crate) fn test_unused<const P: usize>(
    adj: &Adjustment<P>,
    obs: &Observation<'_, P>,
) -> (Vector3<f64>, PointTest) {
    let r = &adj.transform.r_v_from_l;
    let a = jacobian(r, obs);
    let c = combined_covariance(r, obs.pair);
    let q = c + a * adj.q_xx * a.transpose();
    let v = obs.pair.x_v - predict(&adj.transform, &adj.extra, obs);
    // The statistic of a left-out point is against its full prediction covariance.
    let t = test_residual(&v, &((q + q.transpose()) * 0.5), &q);
    (
        v,
        PointTest {
            redundancy: 0.0,
            ..t
        },
    )
}

/// The worst testable point of the adjustment, `(k, test, decision)`.
pub(crate) fn worst_point<const P: usize>(
    adj: &Adjustment<P>,
    alpha: f64,
    mode: TestVariance,
) -> Option<(usize, PointTest, Decision)> {
    let dof_total = adj.dof();
    (0..adj.residuals.len())
        .filter_map(|k| {
            let t = test_used(adj, k);
            let d = t.decide(alpha, mode, adj.vtwv, dof_total)?;
            d.ratio.is_finite().then_some((k, t, d))
        })
        .max_by(|a, b| a.2.ratio.total_cmp(&b.2.ratio))
}
