//! Geometry checks before and after solving: enough points, not collinear, and no parameter
//! left weak by the layout.

use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, SymmetricEigen, Vector3};

use super::error::{PointSet, SolverError};
use super::types::{Parameter, SolverWarning};

/// Points a rigid transformation needs.
pub const MIN_POINTS: usize = 3;

/// Refuses fewer than [`MIN_POINTS`] pairs.
pub fn check_count(found: usize) -> Result<(), SolverError> {
    if found < MIN_POINTS {
        return Err(SolverError::TooFewPoints {
            found,
            required: MIN_POINTS,
        });
    }
    Ok(())
}

/// Principal RMS spreads of a point set about its centroid, largest first, m.
pub fn principal_spreads(points: &[Vector3<f64>]) -> Vector3<f64> {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let scatter = points.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p - c;
        a + d * d.transpose()
    }) / n;
    let mut e: Vec<f64> = SymmetricEigen::new(scatter)
        .eigenvalues
        .iter()
        .map(|v| v.max(0.0).sqrt())
        .collect();
    e.sort_by(|a, b| b.total_cmp(a));
    Vector3::new(e[0], e[1], e[2])
}

/// Refuses a set whose second principal spread is below `threshold` times its first (all on
/// one line, or all at one point).
pub fn check_collinear(
    points: &[Vector3<f64>],
    set: PointSet,
    threshold: f64,
) -> Result<(), SolverError> {
    let s = principal_spreads(points);
    let ratio = if s[0] > 0.0 { s[1] / s[0] } else { 0.0 };
    if ratio < threshold {
        return Err(SolverError::Collinear {
            set,
            along_spread_m: s[0],
            lateral_spread_m: s[1],
            ratio,
            threshold,
        });
    }
    Ok(())
}

/// The normal matrix `[t; phi; ...]` (metres after the rotation) with the rotation scaled to
/// metres at `length_m` (the RMS distance of the points from their centroid), so that its
/// condition number compares how well each direction is known in one unit.
pub fn scaled_normal<const P: usize>(
    normal: &SMatrix<f64, P, P>,
    length_m: f64,
) -> SMatrix<f64, P, P> {
    let l = if length_m > 0.0 { length_m } else { 1.0 };
    let s = SMatrix::<f64, P, P>::from_diagonal(&SVector::from_fn(|k, _| {
        if (3..6).contains(&k) {
            1.0 / l
        } else {
            1.0
        }
    }));
    s * normal * s
}

/// RMS distance of the points from their centroid, m.
pub fn rms_radius(points: &[Vector3<f64>]) -> f64 {
    principal_spreads(points).norm()
}

/// Warns when the scaled normal matrix has a condition number above `threshold`, naming the
/// parameter that dominates its weakest direction (eigenvector of the smallest eigenvalue).
pub fn weak_parameter(
    normal: &Matrix6<f64>,
    points_v: &[Vector3<f64>],
    threshold: f64,
) -> Option<SolverWarning> {
    let scaled = scaled_normal(normal, rms_radius(points_v));
    let eig = SymmetricEigen::new(scaled);
    let abs = eig.eigenvalues.map(f64::abs);
    let (lo, hi) = (abs.imin(), abs.imax());
    let condition_number = if abs[lo] > 0.0 {
        abs[hi] / abs[lo]
    } else {
        f64::INFINITY
    };
    if condition_number <= threshold {
        return None;
    }
    let weakest = eig.eigenvectors.column(lo).map(f64::abs).imax();
    Some(SolverWarning::WeakParameter {
        parameter: Parameter::ALL[weakest],
        condition_number,
        threshold,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_of_a_line_and_a_plane() {
        let line: Vec<_> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        let s = principal_spreads(&line);
        assert!((s[0] - 2f64.sqrt()).abs() < 1e-12 && s[1] < 1e-12);
        assert!(check_collinear(&line, PointSet::Scanner, 1e-3).is_err());
        let square = [
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(-1.0, 1.0, 0.0),
            Vector3::new(-1.0, -1.0, 0.0),
            Vector3::new(1.0, -1.0, 0.0),
        ];
        assert!(check_collinear(&square, PointSet::Vehicle, 1e-3).is_ok());
    }
}
