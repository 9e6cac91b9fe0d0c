//! Inputs, options and results of the mounting-parameter solver.

use nalgebra::{Matrix3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};

use super::angles;

/// One corresponding pair: a target seen by the scanner (`x_l`) and the same target in the
/// vehicle frame (`x_v`, from the survey moved through the POS solution).
///
/// The pair's covariance in the model `x_v = r_v_from_l x_l + lever_arm` is the combined
/// `r_v_from_l cov_l_m2 r_v_from_l^T + cov_v_m2` (frame v, m^2), formed with the current
/// rotation at every iteration. Points of several stops are simply more pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct PointPair {
    /// Name of the target (reported with residuals and outliers).
    pub id: String,
    /// Target centre in the scanner frame l, m.
    pub x_l: Vector3<f64>,
    /// Target centre in the vehicle frame v, m.
    pub x_v: Vector3<f64>,
    /// Covariance of `x_l` in frame l, m^2 (the extraction error).
    pub cov_l_m2: Matrix3<f64>,
    /// Covariance of `x_v` in frame v, m^2 (survey, plus POS errors if wanted per point).
    pub cov_v_m2: Matrix3<f64>,
}

impl PointPair {
    /// A pair with isotropic standard deviations per coordinate, m.
    pub fn isotropic(
        id: impl Into<String>,
        x_l: Vector3<f64>,
        x_v: Vector3<f64>,
        sigma_l_m: f64,
        sigma_v_m: f64,
    ) -> Self {
        Self {
            id: id.into(),
            x_l,
            x_v,
            cov_l_m2: Matrix3::identity() * (sigma_l_m * sigma_l_m),
            cov_v_m2: Matrix3::identity() * (sigma_v_m * sigma_v_m),
        }
    }
}

/// Which variance factor the per-point outlier test assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum TestVariance {
    /// Baarda: the a-priori covariances are right (variance factor 1); `T_i` against
    /// chi-square(k). Default.
    #[default]
    APriori,
    /// The variance factor is estimated from the other points (leave-one-out):
    /// `F_i = (T_i / k) / ((v^T W v - T_i) / (dof - k))` against F(k, dof - k). Use when the
    /// a-priori sigmas are only a guess; needs `dof > k`.
    Estimated,
}

/// Options of [`super::solve`]; `Default` gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Significance level of the per-point outlier test (Baarda data snooping). Default 0.001.
    pub alpha: f64,
    /// Run data snooping at all. Default true.
    pub snooping: bool,
    /// Variance factor assumed by the outlier test. Default [`TestVariance::APriori`].
    pub test_variance: TestVariance,
    /// Most points snooping may remove; `None` lets it go on while 3 points remain.
    pub max_outliers: Option<usize>,
    /// A set whose second principal RMS spread is below this fraction of the first is refused
    /// as collinear. Default 1e-3.
    pub collinear_ratio: f64,
    /// Condition number of the scaled normal matrix above which a weak parameter is warned
    /// about (rotations scaled to metres by the RMS spread of the points). Default 1e4.
    pub condition_warning: f64,
    /// Gauss-Newton iteration limit. Default 50.
    pub max_iterations: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            alpha: 0.001,
            snooping: true,
            test_variance: TestVariance::APriori,
            max_outliers: None,
            collinear_ratio: 1e-3,
            condition_warning: 1e4,
            max_iterations: 50,
        }
    }
}

/// One of the six mounting parameters, in the order of the 6x6 covariances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Parameter {
    /// Lever arm, x of frame v.
    LeverArmX,
    /// Lever arm, y of frame v.
    LeverArmY,
    /// Lever arm, z of frame v.
    LeverArmZ,
    /// Small rotation about the x axis of frame v (rotation-vector form, used by the geometry
    /// check; near identity it is `omega_x`).
    RotationX,
    /// Small rotation about the y axis of frame v.
    RotationY,
    /// Small rotation about the z axis of frame v.
    RotationZ,
}

impl Parameter {
    /// The six in covariance order.
    pub const ALL: [Parameter; 6] = [
        Parameter::LeverArmX,
        Parameter::LeverArmY,
        Parameter::LeverArmZ,
        Parameter::RotationX,
        Parameter::RotationY,
        Parameter::RotationZ,
    ];

    /// Short name, e.g. `lever_arm_x`, `rotation_about_v_z`.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::LeverArmX => "lever_arm_x",
            Parameter::LeverArmY => "lever_arm_y",
            Parameter::LeverArmZ => "lever_arm_z",
            Parameter::RotationX => "rotation_about_v_x",
            Parameter::RotationY => "rotation_about_v_y",
            Parameter::RotationZ => "rotation_about_v_z",
        }
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Something the caller should know about a solution that was still computed.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SolverWarning {
    /// The scaled normal matrix is ill-conditioned; `parameter` dominates its weakest direction.
    WeakParameter {
        /// The parameter the weakest direction is mostly made of.
        parameter: Parameter,
        /// Condition number of the scaled normal matrix.
        condition_number: f64,
        /// The threshold it exceeded.
        threshold: f64,
    },
    /// `omega_y` is within 1 deg of +-90 deg: `omega_x` and `omega_z` are nearly one angle and
    /// their standard deviations explode (the matrix and quaternion stay exact).
    NearGimbalLock {
        /// The estimated `omega_y`, deg.
        omega_y_deg: f64,
    },
    /// The global test of the variance factor failed: the a-priori covariances do not fit the
    /// residuals (too optimistic if `variance_factor > 1`).
    GlobalTestFailed {
        /// `sigma0^2`.
        variance_factor: f64,
        /// `v^T W v`.
        statistic: f64,
        /// Two-sided chi-square bounds at `alpha` for `dof`.
        lower: f64,
        /// Upper bound.
        upper: f64,
        /// Degrees of freedom.
        dof: usize,
    },
}

impl std::fmt::Display for SolverWarning {
    /// One sentence with the numbers.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::WeakParameter {
                parameter,
                condition_number,
                threshold,
            } => write!(
                f,
                "weak parameter {parameter}: condition number {condition_number:.3e} > {threshold:.1e}"
            ),
            Self::NearGimbalLock { omega_y_deg } => write!(
                f,
                "omega_y = {omega_y_deg:.4} deg is near +-90 deg: omega_x and omega_z are nearly \
                 one angle; use the matrix or quaternion"
            ),
            Self::GlobalTestFailed {
                variance_factor,
                lower,
                upper,
                statistic,
                dof,
            } => write!(
                f,
                "global test failed: v'Wv = {statistic:.2} outside [{lower:.2}, {upper:.2}] for \
                 {dof} dof (variance factor {variance_factor:.3}); the a-priori sigmas do not fit"
            ),
        }
    }
}

/// A point removed by data snooping.
#[derive(Debug, Clone, PartialEq)]
pub struct Outlier {
    /// Index in the input.
    pub index: usize,
    /// Its id.
    pub id: String,
    /// Residual `x_v - (r x_l + lever_arm)` in frame v when it was rejected, m.
    pub residual_m: Vector3<f64>,
    /// Test statistic: `T = v^T Q_vv^+ v` (a-priori), or `F` (estimated variance factor).
    pub statistic: f64,
    /// Critical value at `1 - alpha`: chi-square(`dof`), or F(`dof`, `dof_denominator`).
    pub critical_value: f64,
    /// Degrees of freedom of the test (rank of the point's residual covariance, up to 3).
    pub dof: usize,
    /// Which test: chi-square (a priori) or F (estimated variance factor).
    pub test: TestVariance,
    /// Denominator degrees of freedom of the F test (`dof_adjustment - dof`); 0 for chi-square.
    pub dof_denominator: usize,
    /// The significance level.
    pub alpha: f64,
    /// Rejection round (1 = first point removed).
    pub round: usize,
}

impl Outlier {
    /// One sentence saying why the point was removed, with the numbers.
    pub fn reason(&self) -> String {
        let (name, dist) = match self.test {
            TestVariance::Estimated => ("F", format!("F({}, {}", self.dof, self.dof_denominator)),
            _ => ("T", format!("chi2({}", self.dof)),
        };
        format!(
            "data snooping round {}: {name} = {:.2} > {dist}, 1-{}) = {:.2}, residual {:.4} m",
            self.round,
            self.statistic,
            self.alpha,
            self.critical_value,
            self.residual_m.norm()
        )
    }
}

/// Residual analysis of one input point in the final solution.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// Index in the input.
    pub index: usize,
    /// Its id.
    pub id: String,
    /// Whether it took part in the final adjustment (false for outliers).
    pub used: bool,
    /// `x_v - (r_v_from_l x_l + lever_arm)`, frame v, m.
    pub residual_m: Vector3<f64>,
    /// Per-component standardised residuals `v_j / sqrt(Q_vv[j][j])` (a-priori variance
    /// factor 1); for a point not used, `v_j / sqrt(Q_ll[j][j] + A Q_xx A^T [j][j])`.
    pub standardised: Vector3<f64>,
    /// Per-point statistic `v^T Q_vv^+ v` (for unused points with `Q_ll + A Q_xx A^T`).
    pub statistic: f64,
    /// Degrees of freedom of `statistic`.
    pub dof: usize,
    /// Redundancy number of the point: trace of `Q_vv W` (0..3).
    pub redundancy: f64,
}

/// The estimated mounting parameters with their full uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Rotation from the scanner frame to the vehicle frame.
    pub r_v_from_l: Rotation3<f64>,
    /// Scanner origin in frame v, m.
    pub lever_arm_m: Vector3<f64>,
    /// `(omega_x, omega_y, omega_z)` with `r_v_from_l = Rz(oz) Ry(oy) Rx(ox)`, rad, each in
    /// (-pi, pi], `omega_y` in [-pi/2, pi/2] (at gimbal lock `omega_z` is set to 0).
    pub angles_rad: Vector3<f64>,
    /// Covariance of `[lever_arm (m); angles (rad)]` scaled by the a-posteriori variance
    /// factor `sigma0^2`. `None` at exact gimbal lock, where the angles have no covariance.
    pub covariance: Option<Matrix6<f64>>,
    /// The same, unscaled: from the a-priori covariances alone.
    pub covariance_unscaled: Option<Matrix6<f64>>,
    /// Unscaled covariance of `[lever_arm (m); phi (rad)]` with `phi` the rotation vector of a
    /// left perturbation `r = exp([phi]x) r_hat` about the axes of frame v: always defined.
    pub covariance_rotvec_unscaled: Matrix6<f64>,
    /// `sigma0 = sqrt(v^T W v / dof)`, dimensionless (1 when the a-priori covariances are right).
    pub sigma0: f64,
    /// Redundancy `3 n - 6` of the final adjustment.
    pub dof: usize,
    /// RMS of the 3D residual lengths of the used points, m.
    pub rms_m: f64,
    /// Gauss-Newton iterations of the final adjustment.
    pub iterations: usize,
    /// Every input point, in input order.
    pub points: Vec<PointResult>,
    /// Points removed by snooping, in the order removed.
    pub outliers: Vec<Outlier>,
    /// Warnings (weak parameter, near gimbal lock, failed global test).
    pub warnings: Vec<SolverWarning>,
    /// Input indices of the points used in the final adjustment, ascending.
    pub used_indices: Vec<usize>,
    /// The final normal matrix `A^T W A` in `[lever_arm; phi]` (used for propagation).
    pub normal_matrix: Matrix6<f64>,
}

impl Fit {
    /// The rotation as a unit quaternion, sign chosen so that `w >= 0`.
    pub fn quaternion(&self) -> UnitQuaternion<f64> {
        let q = UnitQuaternion::from_rotation_matrix(&self.r_v_from_l);
        if q.w < 0.0 {
            UnitQuaternion::new_unchecked(-q.into_inner())
        } else {
            q
        }
    }

    /// The angles in degrees, `(omega_x, omega_y, omega_z)`.
    pub fn angles_deg(&self) -> Vector3<f64> {
        self.angles_rad.map(f64::to_degrees)
    }

    /// Standard deviations `[lever_arm (m); angles (rad)]` from the scaled covariance; the
    /// angle entries are NaN at exact gimbal lock.
    pub fn sigmas(&self) -> Vector6<f64> {
        match &self.covariance {
            Some(c) => c.diagonal().map(|v| v.max(0.0).sqrt()),
            None => {
                let c = self.covariance_rotvec_unscaled * (self.sigma0 * self.sigma0);
                let d = c.diagonal().map(|v| v.max(0.0).sqrt());
                Vector6::new(d[0], d[1], d[2], f64::NAN, f64::NAN, f64::NAN)
            }
        }
    }

    /// Maps the unscaled rotation-vector covariance to angles: the Jacobian
    /// `d(angles)/d(phi)` at this solution (None at exact gimbal lock).
    pub fn angles_jacobian(&self) -> Option<Matrix3<f64>> {
        angles::angles_from_rotvec_jacobian(&self.angles_rad)
    }
}
