//! Typed errors of the solver and of the automatic correspondence, each carrying its numbers.

/// Which of the two point sets a geometry error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PointSet {
    /// The scanner-frame points `x_l`.
    Scanner,
    /// The vehicle-frame points `x_v`.
    Vehicle,
}

impl std::fmt::Display for PointSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PointSet::Scanner => f.write_str("scanner-frame (l)"),
            PointSet::Vehicle => f.write_str("vehicle-frame (v)"),
        }
    }
}

/// Why a rigid fit could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// Fewer point pairs than a rigid transformation needs.
    #[error("{found} point pairs given, at least {required} are needed for a rigid fit")]
    TooFewPoints {
        /// Pairs available.
        found: usize,
        /// Pairs required (3).
        required: usize,
    },
    /// The points lie (nearly) on one line: the rotation about that line is undetermined.
    #[error(
        "the {set} points are nearly collinear: spread across the line {lateral_spread_m:.6} m \
         against {along_spread_m:.6} m along it (ratio {ratio:.3e} < {threshold:.1e}); the \
         rotation about that line is undetermined"
    )]
    Collinear {
        /// Which set.
        set: PointSet,
        /// RMS spread of the points along their principal axis, m.
        along_spread_m: f64,
        /// RMS spread along the second principal axis, m.
        lateral_spread_m: f64,
        /// `lateral_spread_m / along_spread_m`.
        ratio: f64,
        /// The ratio below which the set is refused.
        threshold: f64,
    },
    /// A coordinate or covariance entry is NaN or infinite.
    #[error("point {index} (id {id:?}) has a non-finite {what}")]
    NonFinite {
        /// Index of the point in the input.
        index: usize,
        /// Its id.
        id: String,
        /// `"x_l"`, `"x_v"`, `"cov_l"` or `"cov_v"`.
        what: &'static str,
    },
    /// A point's combined covariance is not symmetric positive definite.
    #[error(
        "point {index} (id {id:?}): combined covariance is not positive definite \
         (smallest eigenvalue {min_eigenvalue_m2:.3e} m^2)"
    )]
    InvalidCovariance {
        /// Index of the point in the input.
        index: usize,
        /// Its id.
        id: String,
        /// Smallest eigenvalue of the combined covariance, m^2.
        min_eigenvalue_m2: f64,
    },
    /// The normal matrix could not be inverted.
    #[error("the normal matrix is singular (condition number {condition_number:.3e})")]
    SingularNormalMatrix {
        /// Its condition number (after scaling the rotation to metres).
        condition_number: f64,
    },
    /// Gauss-Newton did not settle.
    #[error(
        "Gauss-Newton did not converge in {iterations} iterations (last step {last_step_m:.3e} m, \
         {last_step_rad:.3e} rad)"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Norm of the last lever-arm step, m.
        last_step_m: f64,
        /// Norm of the last rotation step, rad.
        last_step_rad: f64,
    },
    /// A covariance passed for propagation has the wrong size.
    #[error("covariance of size {found}x{found} given, {expected}x{expected} expected (3 per input point)")]
    CovarianceSize {
        /// Expected rows (3 x number of input points).
        expected: usize,
        /// Rows found.
        found: usize,
    },
    /// An option is out of its range.
    #[error("option {name} = {value} is out of range ({range})")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
}

/// Why the automatic correspondence refused to pair the two sets.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CorrespondenceError {
    /// A set is too small to verify a match.
    #[error("{set} set has {found} points; automatic matching needs at least {required} in each")]
    TooFewPoints {
        /// Which set.
        set: PointSet,
        /// Points in it.
        found: usize,
        /// Points required.
        required: usize,
    },
    /// A set is too large for the exhaustive triangle search.
    #[error("{set} set has {found} points; automatic matching handles at most {max}")]
    TooManyPoints {
        /// Which set.
        set: PointSet,
        /// Points in it.
        found: usize,
        /// The maximum.
        max: usize,
    },
    /// No rigid hypothesis explains enough points.
    #[error(
        "no rigid match found: the best hypothesis pairs {best_matches} points within \
         {tolerance_m} m, {required} are needed"
    )]
    NoMatch {
        /// Pairs in the best hypothesis (0 when no triangle matched).
        best_matches: usize,
        /// Pairs required.
        required: usize,
        /// Distance tolerance used, m.
        tolerance_m: f64,
    },
    /// Two different pairings explain the data equally well (symmetric configuration).
    #[error(
        "ambiguous match: two different pairings explain {best_matches} and {second_matches} \
         points (RMS {best_rms_m:.4} m and {second_rms_m:.4} m); the configuration is (nearly) \
         symmetric, give the ids instead"
    )]
    Ambiguous {
        /// Pairs of the best hypothesis.
        best_matches: usize,
        /// Pairs of the best hypothesis that differs from it.
        second_matches: usize,
        /// RMS 3D residual of the best, m.
        best_rms_m: f64,
        /// RMS 3D residual of the second, m.
        second_rms_m: f64,
    },
    /// A coordinate is NaN or infinite.
    #[error("{set} point {index} has a non-finite coordinate")]
    NonFinite {
        /// Which set.
        set: PointSet,
        /// Index in that set.
        index: usize,
    },
    /// An option is out of its range.
    #[error("option {name} = {value} is out of range ({range})")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
}
