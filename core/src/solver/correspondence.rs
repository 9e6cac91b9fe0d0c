//! Automatic correspondence between the targets found in the scan (frame l) and the surveyed
//! targets (frame v) when no ids link them: rigid motions keep distances, so triangles of one
//! set are looked up among the triangles of the other by their three side lengths; each
//! congruent triangle seeds a rigid hypothesis (Horn on its 3 vertices), verified by how many
//! points of the whole set it maps within tolerance of a partner (one-to-one), refitted on all
//! of them. Missing and extra points in either set only cost votes.
//!
//! The best hypothesis must explain at least `min_matches` points, and must beat by
//! `min_margin` points every hypothesis that is a *different* motion (sharing fewer than 3 pairs
//! with it); otherwise the layout is (nearly) symmetric and the match is refused.

use nalgebra::Vector3;

use super::error::{CorrespondenceError, PointSet};
use super::horn::{horn_fit, RigidTransform};

/// Options of [`match_points`]; `Default` gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct MatchOptions {
    /// Two distances (or a mapped point and its partner) agree within this, m. Default 0.02.
    pub tolerance_m: f64,
    /// Pairs the best hypothesis must explain. Default 4 (3 points cannot be verified).
    pub min_matches: usize,
    /// The best must explain this many more points than any different motion. Default 1.
    pub min_margin: usize,
    /// Largest set handled (the search is exhaustive over triangles). Default 64.
    pub max_points: usize,
}

impl Default for MatchOptions {
    fn default() -> Self {
        Self {
            tolerance_m: 0.02,
            min_matches: 4,
            min_margin: 1,
            max_points: 64,
        }
    }
}

/// The pairing found by [`match_points`].
#[derive(Debug, Clone, PartialEq)]
pub struct Correspondence {
    /// `(index in l, index in v)`, ascending in the l index.
    pub pairs: Vec<(usize, usize)>,
    /// The rigid fit over `pairs` (Horn, equal weights).
    pub transform: RigidTransform,
    /// RMS of the 3D distances between mapped l points and their v partners, m.
    pub rms_m: f64,
    /// Pairs explained by the best hypothesis that is a different motion (0 if none).
    pub second_best_matches: usize,
    /// `1 - (second_best_matches - 3) / (pairs.len() - 3)` (support beyond the 3 seed points
    /// that any congruent triangle has): 1 when no other motion explains more than its own
    /// triangle, 0 when another explains as much.
    pub confidence: f64,
    /// Rigid hypotheses verified.
    pub hypotheses_tested: usize,
}

#[derive(Debug, Clone)]
struct Hypothesis {
    /// `map[i] = Some(a)`: l point i pairs with v point a.
    map: Vec<Option<usize>>,
    pairs: Vec<(usize, usize)>,
    transform: RigidTransform,
    rms_m: f64,
}

impl Hypothesis {
    fn contains(&self, seed: &[(usize, usize); 3]) -> bool {
        seed.iter().all(|&(i, a)| self.map[i] == Some(a))
    }
    fn shared(&self, other: &Hypothesis) -> usize {
        other
            .pairs
            .iter()
            .filter(|&&(i, a)| self.map[i] == Some(a))
            .count()
    }
}

/// Pairs `x_l` with `x_v` without ids (see the module doc).
pub fn match_points(
    x_l: &[Vector3<f64>],
    x_v: &[Vector3<f64>],
    options: &MatchOptions,
) -> Result<Correspondence, CorrespondenceError> {
    check(x_l, x_v, options)?;
    let tol = options.tolerance_m;
    let dl = distances(x_l);
    let dv = distances(x_v);
    let mut v_tris = triangles(&dv, 0.0);
    v_tris.sort_by(|a, b| a.1.total_cmp(&b.1));
    let l_tris = triangles(&dl, 3.0 * tol);

    let mut found: Vec<Hypothesis> = Vec::new();
    let mut tested = 0usize;
    for (lt, l_long) in &l_tris {
        let [i, j, k] = *lt;
        let start = v_tris.partition_point(|t| t.1 < l_long - tol);
        for (vt, v_long) in &v_tris[start..] {
            if *v_long > l_long + tol {
                break;
            }
            for [p, q, r] in permutations(vt) {
                let fits = (dl[i][j] - dv[p][q]).abs() <= tol
                    && (dl[j][k] - dv[q][r]).abs() <= tol
                    && (dl[k][i] - dv[r][p]).abs() <= tol;
                if !fits {
                    continue;
                }
                let seed = [(i, p), (j, q), (k, r)];
                if found.iter().any(|h| h.contains(&seed)) {
                    continue;
                }
                tested += 1;
                if let Some(h) = verify(x_l, x_v, &seed, tol) {
                    found.push(h);
                }
            }
        }
    }

    let best_of = |hs: &mut dyn Iterator<Item = &Hypothesis>| {
        hs.max_by(|a, b| {
            a.pairs
                .len()
                .cmp(&b.pairs.len())
                .then(b.rms_m.total_cmp(&a.rms_m))
        })
        .cloned()
    };
    let Some(best) = best_of(&mut found.iter()) else {
        return Err(CorrespondenceError::NoMatch {
            best_matches: 0,
            required: options.min_matches,
            tolerance_m: tol,
        });
    };
    if best.pairs.len() < options.min_matches {
        return Err(CorrespondenceError::NoMatch {
            best_matches: best.pairs.len(),
            required: options.min_matches,
            tolerance_m: tol,
        });
    }
    let second = best_of(&mut found.iter().filter(|h| best.shared(h) < 3));
    let second_best_matches = second.as_ref().map_or(0, |h| h.pairs.len());
    if let Some(s) = &second {
        if s.pairs.len() + options.min_margin > best.pairs.len() {
            return Err(CorrespondenceError::Ambiguous {
                best_matches: best.pairs.len(),
                second_matches: s.pairs.len(),
                best_rms_m: best.rms_m,
                second_rms_m: s.rms_m,
            });
        }
    }
    // Any congruent triangle explains its own 3 points: only support beyond that counts.
    let support = |m: usize| m.saturating_sub(3) as f64;
    let confidence = if support(best.pairs.len()) > 0.0 {
        1.0 - support(second_best_matches) / support(best.pairs.len())
    } else {
        0.0
    };
    Ok(Correspondence {
        pairs: best.pairs,
        transform: best.transform,
        rms_m: best.rms_m,
        second_best_matches,
        confidence,
        hypotheses_tested: tested,
    })
}

fn check(
    x_l: &[Vector3<f64>],
    x_v: &[Vector3<f64>],
    o: &MatchOptions,
) -> Result<(), CorrespondenceError> {
    if !(o.tolerance_m > 0.0 && o.tolerance_m.is_finite()) {
        return Err(CorrespondenceError::InvalidOption {
            name: "tolerance_m",
            value: o.tolerance_m,
            range: "finite and > 0",
        });
    }
    let required = o.min_matches.max(3);
    for (set, pts) in [(PointSet::Scanner, x_l), (PointSet::Vehicle, x_v)] {
        if pts.len() < required {
            return Err(CorrespondenceError::TooFewPoints {
                set,
                found: pts.len(),
                required,
            });
        }
        if pts.len() > o.max_points {
            return Err(CorrespondenceError::TooManyPoints {
                set,
                found: pts.len(),
                max: o.max_points,
            });
        }
        if let Some(index) = pts.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(CorrespondenceError::NonFinite { set, index });
        }
    }
    Ok(())
}

fn distances(p: &[Vector3<f64>]) -> Vec<Vec<f64>> {
    p.iter()
        .map(|a| p.iter().map(|b| (a - b).norm()).collect())
        .collect()
}

/// Triangles `[i, j, k]` (i < j < k) with their longest side, keeping only those whose
/// shortest side and height both exceed `min_size_m` (well-shaped seeds).
fn triangles(d: &[Vec<f64>], min_size_m: f64) -> Vec<([usize; 3], f64)> {
    let n = d.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (d[i][j], d[j][k], d[k][i]);
                let longest = a.max(b).max(c);
                let shortest = a.min(b).min(c);
                // Heron: height over the longest side = 2 area / longest.
                let s = 0.5 * (a + b + c);
                let area = (s * (s - a) * (s - b) * (s - c)).max(0.0).sqrt();
                let height = if longest > 0.0 {
                    2.0 * area / longest
                } else {
                    0.0
                };
                if shortest > min_size_m && height > min_size_m {
                    out.push(([i, j, k], longest));
                }
            }
        }
    }
    out
}

fn permutations(t: &[usize; 3]) -> [[usize; 3]; 6] {
    let [a, b, c] = *t;
    [
        [a, b, c],
        [a, c, b],
        [b, a, c],
        [b, c, a],
        [c, a, b],
        [c, b, a],
    ]
}

/// Seeds a motion from 3 pairs, collects the one-to-one partners within a loose then the
/// final tolerance, refitting on them each time.
fn verify(
    x_l: &[Vector3<f64>],
    x_v: &[Vector3<f64>],
    seed: &[(usize, usize); 3],
    tol: f64,
) -> Option<Hypothesis> {
    let fit_pairs = |pairs: &[(usize, usize)]| {
        let l: Vec<_> = pairs.iter().map(|&(i, _)| x_l[i]).collect();
        let v: Vec<_> = pairs.iter().map(|&(_, a)| x_v[a]).collect();
        horn_fit(&l, &v, &vec![1.0; pairs.len()])
    };
    let mut transform = fit_pairs(seed)?;
    let mut pairs = assign(x_l, x_v, &transform, 3.0 * tol);
    for threshold in [2.0 * tol, tol] {
        if pairs.len() < 3 {
            return None;
        }
        transform = fit_pairs(&pairs)?;
        pairs = assign(x_l, x_v, &transform, threshold);
    }
    if pairs.len() < 3 {
        return None;
    }
    transform = fit_pairs(&pairs)?;
    pairs.sort_unstable();
    let sq: f64 = pairs
        .iter()
        .map(|&(i, a)| (transform.apply(&x_l[i]) - x_v[a]).norm_squared())
        .sum();
    let mut map = vec![None; x_l.len()];
    for &(i, a) in &pairs {
        map[i] = Some(a);
    }
    Some(Hypothesis {
        rms_m: (sq / pairs.len() as f64).sqrt(),
        map,
        pairs,
        transform,
    })
}

/// One-to-one pairs closest first, each within `threshold` after mapping l into v.
fn assign(
    x_l: &[Vector3<f64>],
    x_v: &[Vector3<f64>],
    t: &RigidTransform,
    threshold: f64,
) -> Vec<(usize, usize)> {
    let mut cand = Vec::new();
    for (i, l) in x_l.iter().enumerate() {
        let m = t.apply(l);
        for (a, v) in x_v.iter().enumerate() {
            let d = (m - v).norm();
            if d <= threshold {
                cand.push((d, i, a));
            }
        }
    }
    cand.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut used_l = vec![false; x_l.len()];
    let mut used_v = vec![false; x_v.len()];
    let mut out = Vec::new();
    for (_, i, a) in cand {
        if !used_l[i] && !used_v[a] {
            used_l[i] = true;
            used_v[a] = true;
            out.push((i, a));
        }
    }
    out
}
