//! Geometric fits for one cluster: a least-squares plane (principal components) and a circle in
//! that plane fitted to the cluster's outline.

use nalgebra::{Matrix3, SymmetricEigen, Vector2, Vector3};

/// A plane through a point set, from the eigen-decomposition of its scatter matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFit {
    /// Mean of the points (m), a point of the plane.
    pub centroid: Vector3<f64>,
    /// Unit normal (smallest principal direction); sign as the eigen solver gives it.
    pub normal: Vector3<f64>,
    /// Unit in-plane axis of the largest spread.
    pub u: Vector3<f64>,
    /// Unit in-plane axis completing (u, v, normal) as a right-handed basis.
    pub v: Vector3<f64>,
    /// Variances along u, v and the normal (m^2), decreasing.
    pub variances: [f64; 3],
    /// RMS distance of the points from the plane (m).
    pub rms_m: f64,
    /// Largest distance of a point from the plane (m).
    pub max_abs_m: f64,
}

/// Fits a plane to at least three points; `None` for fewer points or a non-finite result.
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<PlaneFit> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let centroid = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let scatter = points.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p - centroid;
        a + d * d.transpose()
    }) / n;
    let eig = SymmetricEigen::new(scatter);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let u: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let normal: Vector3<f64> = eig.eigenvectors.column(order[2]).into_owned();
    let v = normal.cross(&u);
    let (mut sum2, mut max_abs) = (0.0f64, 0.0f64);
    for p in points {
        let d = (p - centroid).dot(&normal);
        sum2 += d * d;
        max_abs = max_abs.max(d.abs());
    }
    let fit = PlaneFit {
        centroid,
        normal,
        u,
        v,
        variances: order.map(|i| eig.eigenvalues[i].max(0.0)),
        rms_m: (sum2 / n).sqrt(),
        max_abs_m: max_abs,
    };
    let finite = fit
        .centroid
        .iter()
        .chain(fit.normal.iter())
        .all(|x| x.is_finite())
        && fit.rms_m.is_finite();
    finite.then_some(fit)
}

impl PlaneFit {
    /// In-plane coordinates (m) of a point relative to the centroid, along (u, v).
    pub fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let d = p - self.centroid;
        Vector2::new(d.dot(&self.u), d.dot(&self.v))
    }

    /// The 3D point of in-plane coordinates `q`.
    pub fn lift(&self, q: &Vector2<f64>) -> Vector3<f64> {
        self.centroid + self.u * q.x + self.v * q.y
    }
}

/// A circle in the plane's 2D coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleFit {
    /// Centre (m, in-plane coordinates).
    pub centre: Vector2<f64>,
    /// Radius (m).
    pub radius_m: f64,
    /// RMS of the radial residuals of the fitted points (m).
    pub rms_m: f64,
}

/// Fits a circle to 2D points: algebraic (Kasa) start, then Gauss-Newton on the geometric
/// distances. `None` for fewer than three points or degenerate (collinear) input.
pub fn fit_circle(points: &[Vector2<f64>]) -> Option<CircleFit> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
    // Kasa: minimise sum (x^2 + y^2 + D x + E y + F)^2 in centred coordinates.
    let (mut suu, mut suv, mut svv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let (u, v) = (p.x - mean.x, p.y - mean.y);
        suu += u * u;
        suv += u * v;
        svv += v * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    if det.abs() < f64::EPSILON * (suu + svv).powi(2) || det == 0.0 {
        return None;
    }
    let bu = 0.5 * (suuu + suvv);
    let bv = 0.5 * (svvv + svuu);
    let uc = (bu * svv - bv * suv) / det;
    let vc = (bv * suu - bu * suv) / det;
    let mut centre = Vector2::new(uc, vc) + mean;
    let mut radius = (uc * uc + vc * vc + (suu + svv) / n).sqrt();

    // Gauss-Newton on r_i = |p_i - c| - R, unknowns (cx, cy, R).
    for _ in 0..20 {
        let mut jtj = Matrix3::<f64>::zeros();
        let mut jtr = Vector3::<f64>::zeros();
        for p in points {
            let d = p - centre;
            let dist = d.norm();
            if dist < 1e-12 {
                continue;
            }
            let j = Vector3::new(-d.x / dist, -d.y / dist, -1.0);
            let r = dist - radius;
            jtj += j * j.transpose();
            jtr += j * r;
        }
        let Some(step) = jtj.lu().solve(&(-jtr)) else {
            break;
        };
        centre += Vector2::new(step.x, step.y);
        radius += step.z;
        if step.norm() < 1e-12 {
            break;
        }
    }
    let rms = (points
        .iter()
        .map(|p| ((p - centre).norm() - radius).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let ok = centre.iter().all(|x| x.is_finite()) && radius.is_finite() && radius > 0.0;
    ok.then_some(CircleFit {
        centre,
        radius_m: radius,
        rms_m: rms,
    })
}

/// The outline of a filled 2D point set: in each of `sectors` equal angular sectors around
/// `origin`, the point farthest from it. Empty sectors are skipped.
pub fn outline(points: &[Vector2<f64>], origin: Vector2<f64>, sectors: usize) -> Vec<Vector2<f64>> {
    let sectors = sectors.max(1);
    let mut best: Vec<Option<(f64, Vector2<f64>)>> = vec![None; sectors];
    for p in points {
        let d = p - origin;
        let r2 = d.norm_squared();
        let angle = d.y.atan2(d.x) + std::f64::consts::PI;
        let s = ((angle / std::f64::consts::TAU * sectors as f64) as usize).min(sectors - 1);
        if best[s].is_none_or(|(b, _)| r2 > b) {
            best[s] = Some((r2, *p));
        }
    }
    best.into_iter().flatten().map(|(_, p)| p).collect()
}

/// Departure from roundness of an outline: the largest amplitude of the angular harmonics of
/// orders 2 to 6 of its radius about `circle`'s centre, divided by the radius. An ellipse or
/// a rectangle shows in order 2, a triangle in order 3, a square in order 4; a sampled circle
/// gives only the sampling noise (a few per cent of the radius at most).
pub fn roundness(outline: &[Vector2<f64>], circle: &CircleFit) -> f64 {
    if outline.is_empty() || circle.radius_m <= 0.0 {
        return f64::INFINITY;
    }
    let m = outline.len() as f64;
    let mut worst = 0.0f64;
    for k in 2..=6 {
        let (mut c, mut s) = (0.0, 0.0);
        for p in outline {
            let d = p - circle.centre;
            let theta = d.y.atan2(d.x);
            let dr = d.norm() - circle.radius_m;
            c += dr * (k as f64 * theta).cos();
            s += dr * (k as f64 * theta).sin();
        }
        worst = worst.max(2.0 / m * (c * c + s * s).sqrt());
    }
    worst / circle.radius_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn plane_of_a_tilted_grid() {
        let n = Vector3::new(1.0, 2.0, 3.0).normalize();
        let a = n.cross(&Vector3::x()).normalize();
        let b = n.cross(&a);
        let c = Vector3::new(4.0, -2.0, 1.0);
        let pts: Vec<_> = (0..10)
            .flat_map(|i| (0..5).map(move |j| (i, j)))
            .map(|(i, j)| c + a * (i as f64 * 0.01) + b * (j as f64 * 0.01))
            .collect();
        let fit = fit_plane(&pts).unwrap();
        assert_relative_eq!(fit.normal.dot(&n).abs(), 1.0, epsilon = 1e-12);
        assert!(fit.rms_m < 1e-12);
        assert_relative_eq!(fit.u.dot(&a).abs(), 1.0, epsilon = 1e-9);
        assert_relative_eq!(fit.u.cross(&fit.v).dot(&fit.normal), 1.0, epsilon = 1e-12);
        let q = fit.project(&pts[7]);
        assert_relative_eq!(fit.lift(&q), pts[7], epsilon = 1e-12);
        assert!(fit_plane(&pts[..2]).is_none());
    }

    #[test]
    fn circle_through_points_on_an_arc() {
        let pts: Vec<_> = (0..12)
            .map(|i| {
                let t = 0.3 + i as f64 * 0.2;
                Vector2::new(1.5 + 0.05 * t.cos(), -0.2 + 0.05 * t.sin())
            })
            .collect();
        let c = fit_circle(&pts).unwrap();
        assert_relative_eq!(c.centre, Vector2::new(1.5, -0.2), epsilon = 1e-10);
        assert_relative_eq!(c.radius_m, 0.05, epsilon = 1e-10);
        assert!(c.rms_m < 1e-10);
        let line: Vec<_> = (0..5)
            .map(|i| Vector2::new(i as f64, 2.0 * i as f64))
            .collect();
        assert!(fit_circle(&line).is_none());
    }

    #[test]
    fn roundness_tells_a_square_from_a_disc() {
        let grid: Vec<Vector2<f64>> = (-20..=20)
            .flat_map(|i| (-20..=20).map(move |j| Vector2::new(i as f64, j as f64) * 0.0025))
            .collect();
        let disc: Vec<_> = grid.iter().copied().filter(|p| p.norm() <= 0.05).collect();
        let square: Vec<_> = grid
            .iter()
            .copied()
            .filter(|p| p.x.abs() <= 0.045 && p.y.abs() <= 0.045)
            .collect();
        for (pts, round) in [(&disc, true), (&square, false)] {
            let ring = outline(pts, Vector2::zeros(), 36);
            let c = fit_circle(&ring).unwrap();
            let r = roundness(&ring, &c);
            assert_eq!(r < 0.05, round, "roundness {r}");
        }
    }
}
