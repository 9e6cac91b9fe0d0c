//! The ray caster: a scanner shot from a fixed origin against the world's flat primitives, with
//! a beam footprint (exit diameter + divergence) that mixes a target edge with the wall behind.
//!
//! Fast path ([`Caster`]): everything that depends only on the origin is computed once per pose
//! (centre offsets, plane offsets, a bounding cone per primitive); a scan line (fixed head angle)
//! keeps only the primitives whose cone meets the line's great circle ([`Caster::line_candidates`]);
//! a shot tests the remaining cones with one dot product each and intersects only what passes.
//! The footprint is handled analytically: a decal edge is treated as straight at the footprint
//! scale and the covered fraction of the footprint disc is the circular-segment area.
//!
//! Naive baseline ([`cast_naive`]): every primitive for every sub-ray of a sampled footprint;
//! kept for the benchmark and as an independent check of the fast path in tests.

use crate::world::{Outline, World};
use nalgebra::Vector3;

/// The beam: radius at the exit and half of the full divergence angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    /// Beam radius at the exit window, m.
    pub exit_radius_m: f64,
    /// Half of the full divergence angle, rad.
    pub half_divergence_rad: f64,
}

impl Beam {
    /// Footprint radius at range `t_m`, m.
    pub fn footprint_radius_m(&self, t_m: f64) -> f64 {
        self.exit_radius_m + t_m * self.half_divergence_rad
    }
}

/// One return of a shot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Echo {
    /// Range along the beam, m.
    pub range_m: f64,
    /// Reflectance (incidence and footprint fraction included), dB.
    pub reflectance_db: f64,
    /// Index of the dominant primitive in `World::primitives`.
    pub primitive: u32,
    /// Fraction of the footprint on the dominant primitive (1 = clean hit).
    pub fraction: f32,
}

/// Up to two returns of a shot, nearest first.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Returns {
    echoes: [Echo; 2],
    count: u8,
}

impl Returns {
    /// The returns, nearest first.
    pub fn as_slice(&self) -> &[Echo] {
        &self.echoes[..self.count as usize]
    }

    fn push(&mut self, e: Echo) {
        if (self.count as usize) < self.echoes.len() {
            self.echoes[self.count as usize] = e;
            self.count += 1;
        }
    }

    fn sort(&mut self) {
        if self.count == 2 && self.echoes[1].range_m < self.echoes[0].range_m {
            self.echoes.swap(0, 1);
        }
    }
}

/// Two surfaces closer than this along the beam make one mixed echo, m.
pub const ECHO_SEPARATION_M: f64 = 0.5;
/// A decal at most this far behind a surface still wins against it (glued on the wall), m.
pub const DECAL_TOLERANCE_M: f64 = 0.01;

/// Reflectance at incidence `cos_inc` (|n . d|), dB.
fn incidence_db(refl_db: f64, retro: bool, cos_inc: f64) -> f64 {
    let c = cos_inc.max(1e-3).log10();
    if retro {
        refl_db + 5.0 * c
    } else {
        refl_db + 10.0 * c
    }
}

fn db_to_lin(db: f64) -> f64 {
    10f64.powf(db / 10.0)
}

/// Fraction of a footprint disc covered by a half-plane whose edge is `s` inside the centre
/// (`x = s / rho`; 1 at x >= 1, 0 at x <= -1, 1/2 at 0).
pub fn covered_fraction(x: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    1.0 - (x.acos() - x * (1.0 - x * x).sqrt()) / std::f64::consts::PI
}

#[derive(Debug, Clone, Copy)]
struct Prep {
    /// centre - origin
    co: Vector3<f64>,
    normal: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    /// normal . co
    dn: f64,
    /// unit (centre - origin)
    axis: Vector3<f64>,
    cos_half: f64,
    sin_half: f64,
    outline: Outline,
    refl_db: f64,
    retro: bool,
}

/// Indices of primitives worth testing for one scan line.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Candidates {
    /// Surfaces (walls, ground).
    pub surfaces: Vec<u32>,
    /// Decals (targets, clutter).
    pub decals: Vec<u32>,
}

/// The fast ray caster for one scanner origin.
#[derive(Debug, Clone)]
pub struct Caster {
    beam: Beam,
    preps: Vec<Prep>,
    all: Candidates,
}

struct Hit {
    t: f64,
    idx: u32,
    cos_inc: f64,
    edge_s: f64,
}

impl Caster {
    /// Prepares the world for shots from `origin_s` (site frame, m).
    pub fn new(world: &World, origin_s: &Vector3<f64>, beam: Beam) -> Self {
        let mut preps = Vec::with_capacity(world.primitives.len());
        let mut all = Candidates::default();
        for (i, p) in world.primitives.iter().enumerate() {
            let co = p.center - origin_s;
            let dist = co.norm();
            let r = p.outline.bounding_radius_m();
            // Footprint margin: a beam passing just outside the outline still touches it.
            let margin_m = beam.footprint_radius_m(dist + r) * 1.01 + 1e-6;
            let (cos_half, sin_half, axis) = if dist <= r + margin_m {
                (-1.0, 1.0, Vector3::z())
            } else {
                let half = ((r + margin_m) / dist).asin();
                (half.cos(), half.sin(), co / dist)
            };
            preps.push(Prep {
                co,
                normal: p.normal,
                u: p.u,
                v: p.v,
                dn: p.normal.dot(&co),
                axis,
                cos_half,
                sin_half,
                outline: p.outline,
                refl_db: p.reflectance_db,
                retro: p.retro,
            });
            if p.is_decal() {
                all.decals.push(i as u32);
            } else {
                all.surfaces.push(i as u32);
            }
        }
        Caster { beam, preps, all }
    }

    /// All primitives (no line filter).
    pub fn all_candidates(&self) -> &Candidates {
        &self.all
    }

    /// Primitives whose bounding cone meets the great circle of directions orthogonal to
    /// `line_normal_s` (a unit vector, site frame): every direction of a scan line at one head
    /// angle lies on such a circle.
    pub fn line_candidates(&self, line_normal_s: &Vector3<f64>) -> Candidates {
        let keep = |i: &&u32| {
            let p = &self.preps[**i as usize];
            p.axis.dot(line_normal_s).abs() <= p.sin_half + 1e-12
        };
        Candidates {
            surfaces: self.all.surfaces.iter().filter(keep).copied().collect(),
            decals: self.all.decals.iter().filter(keep).copied().collect(),
        }
    }

    #[inline]
    fn intersect(&self, idx: u32, d: &Vector3<f64>, t_max: f64) -> Option<Hit> {
        let p = &self.preps[idx as usize];
        if p.axis.dot(d) < p.cos_half {
            return None;
        }
        let denom = p.normal.dot(d);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = p.dn / denom;
        if t <= 1e-6 || t > t_max {
            return None;
        }
        let rel = d * t - p.co;
        let edge_s = p.outline.signed_edge_distance(rel.dot(&p.u), rel.dot(&p.v));
        Some(Hit {
            t,
            idx,
            cos_inc: denom.abs(),
            edge_s,
        })
    }

    /// Like `intersect` from `origin + delta`, without the cone test (the cones belong to
    /// the prepared origin).
    #[inline]
    fn intersect_offset(
        &self,
        idx: u32,
        delta: &Vector3<f64>,
        d: &Vector3<f64>,
        t_max: f64,
    ) -> Option<Hit> {
        let p = &self.preps[idx as usize];
        let denom = p.normal.dot(d);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = (p.dn - p.normal.dot(delta)) / denom;
        if t <= 1e-6 || t > t_max {
            return None;
        }
        let rel = d * t - (p.co - delta);
        let edge_s = p.outline.signed_edge_distance(rel.dot(&p.u), rel.dot(&p.v));
        Some(Hit {
            t,
            idx,
            cos_inc: denom.abs(),
            edge_s,
        })
    }

    /// Casts one shot in direction `dir_s` (unit, site frame) against all primitives.
    pub fn cast(&self, dir_s: &Vector3<f64>) -> Returns {
        self.cast_with(&self.all, dir_s)
    }

    /// Casts one shot from `origin + delta_s` (a moving scanner; exact for any delta, fastest
    /// when the caster is re-prepared every few metres) against all primitives.
    pub fn cast_from_offset(&self, delta_s: &Vector3<f64>, dir_s: &Vector3<f64>) -> Returns {
        self.cast_impl(&self.all, dir_s, |i, d, m| {
            self.intersect_offset(i, delta_s, d, m)
        })
    }

    /// Casts one shot against a candidate subset (from [`Caster::line_candidates`]).
    pub fn cast_with(&self, cands: &Candidates, dir_s: &Vector3<f64>) -> Returns {
        self.cast_impl(cands, dir_s, |i, d, m| self.intersect(i, d, m))
    }

    #[inline]
    fn cast_impl(
        &self,
        cands: &Candidates,
        dir_s: &Vector3<f64>,
        hit: impl Fn(u32, &Vector3<f64>, f64) -> Option<Hit>,
    ) -> Returns {
        let mut bg: Option<Hit> = None;
        let mut bg_t = f64::INFINITY;
        for &i in &cands.surfaces {
            if let Some(h) = hit(i, dir_s, bg_t) {
                if h.edge_s >= 0.0 {
                    bg_t = h.t;
                    bg = Some(h);
                }
            }
        }
        let mut decal: Option<(Hit, f64)> = None;
        for &i in &cands.decals {
            let t_max = decal
                .as_ref()
                .map_or(bg_t + DECAL_TOLERANCE_M, |(d, _)| d.t);
            if let Some(h) = hit(i, dir_s, t_max) {
                let rho = self.beam.footprint_radius_m(h.t);
                if h.edge_s <= -rho {
                    continue;
                }
                let f = covered_fraction(h.edge_s / rho);
                if decal.as_ref().is_none_or(|(d, _)| h.t < d.t) {
                    decal = Some((h, f));
                }
            }
        }
        let mut out = Returns::default();
        let echo = |h: &Hit, f: f64, refl_extra_db: f64| {
            let p = &self.preps[h.idx as usize];
            Echo {
                range_m: h.t,
                reflectance_db: incidence_db(p.refl_db, p.retro, h.cos_inc) + refl_extra_db,
                primitive: h.idx,
                fraction: f as f32,
            }
        };
        match (decal, bg) {
            (None, None) => {}
            (None, Some(b)) => out.push(echo(&b, 1.0, 0.0)),
            (Some((d, f)), None) => out.push(echo(&d, f, 10.0 * f.log10())),
            (Some((d, f)), Some(_)) if f >= 1.0 => out.push(echo(&d, 1.0, 0.0)),
            (Some((d, f)), Some(b)) => {
                let ed = echo(&d, f, 0.0);
                let eb = echo(&b, 1.0 - f, 0.0);
                let wd = f * db_to_lin(ed.reflectance_db);
                let wb = (1.0 - f) * db_to_lin(eb.reflectance_db);
                if (b.t - d.t).abs() < ECHO_SEPARATION_M {
                    let range_m = (wd * d.t + wb * b.t) / (wd + wb);
                    let dominant = if wd >= wb { ed } else { eb };
                    out.push(Echo {
                        range_m,
                        reflectance_db: 10.0 * (wd + wb).log10(),
                        primitive: dominant.primitive,
                        fraction: dominant.fraction,
                    });
                } else {
                    out.push(Echo {
                        reflectance_db: 10.0 * wd.log10(),
                        ..ed
                    });
                    out.push(Echo {
                        reflectance_db: 10.0 * wb.log10(),
                        ..eb
                    });
                    out.sort();
                }
            }
        }
        out
    }
}

/// Sample points of the unit disc on an `n x n` grid (those inside the disc).
pub fn footprint_samples(n: usize) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let x = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            let y = (j as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            if x * x + y * y <= 1.0 {
                pts.push((x, y));
            }
        }
    }
    if pts.is_empty() {
        pts.push((0.0, 0.0));
    }
    pts
}

/// The naive caster: every sub-ray of the footprint against every primitive, then sub-rays
/// grouped into echoes by range. `samples` from [`footprint_samples`].
pub fn cast_naive(
    world: &World,
    origin_s: &Vector3<f64>,
    dir_s: &Vector3<f64>,
    beam: Beam,
    samples: &[(f64, f64)],
) -> Returns {
    let e1 = if dir_s.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = (e1 - dir_s * dir_s.dot(&e1)).normalize();
    let e2 = dir_s.cross(&e1);
    // (t along the central ray, primitive, weight, linear reflectance)
    let mut hits: Vec<(f64, u32, f64, f64)> = Vec::with_capacity(samples.len());
    let w = 1.0 / samples.len() as f64;
    for &(a, b) in samples {
        let off = e1 * a + e2 * b;
        let o = origin_s + off * beam.exit_radius_m;
        let d = (dir_s + off * beam.half_divergence_rad).normalize();
        let mut best: Option<(f64, u32, bool, f64)> = None;
        let mut best_surface_t = f64::INFINITY;
        for (i, p) in world.primitives.iter().enumerate() {
            let denom = p.normal.dot(&d);
            if denom.abs() < 1e-12 {
                continue;
            }
            let t = p.normal.dot(&(p.center - o)) / denom;
            if t <= 1e-6 {
                continue;
            }
            let rel = o + d * t - p.center;
            if p.outline.signed_edge_distance(rel.dot(&p.u), rel.dot(&p.v)) < 0.0 {
                continue;
            }
            if !p.is_decal() {
                best_surface_t = best_surface_t.min(t);
            }
            let better = match best {
                None => true,
                Some((bt, _, bdecal, _)) => match (p.is_decal(), bdecal) {
                    (true, false) => t <= bt + DECAL_TOLERANCE_M,
                    (false, true) => t < bt - DECAL_TOLERANCE_M,
                    _ => t < bt,
                },
            };
            if better {
                best = Some((t, i as u32, p.is_decal(), denom.abs()));
            }
        }
        if let Some((t, i, decal, cos_inc)) = best {
            if decal && t > best_surface_t + DECAL_TOLERANCE_M {
                continue;
            }
            let p = &world.primitives[i as usize];
            // range along the central beam: project the hit onto the central direction
            let t_c = (o + d * t - origin_s).dot(dir_s);
            hits.push((
                t_c,
                i,
                w,
                db_to_lin(incidence_db(p.reflectance_db, p.retro, cos_inc)),
            ));
        }
    }
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Returns::default();
    let mut k = 0;
    while k < hits.len() {
        let start = hits[k].0;
        let mut end = k;
        while end < hits.len() && hits[end].0 - start < ECHO_SEPARATION_M {
            end += 1;
        }
        let group = &hits[k..end];
        let energy: f64 = group.iter().map(|h| h.2 * h.3).sum();
        let range_m = group.iter().map(|h| h.0 * h.2 * h.3).sum::<f64>() / energy;
        // dominant primitive by energy
        let mut by_prim: Vec<(u32, f64, f64)> = Vec::new();
        for h in group {
            match by_prim.iter_mut().find(|x| x.0 == h.1) {
                Some(x) => {
                    x.1 += h.2 * h.3;
                    x.2 += h.2;
                }
                None => by_prim.push((h.1, h.2 * h.3, h.2)),
            }
        }
        let dom = by_prim
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .copied()
            .unwrap_or((0, 0.0, 0.0));
        out.push(Echo {
            range_m,
            reflectance_db: 10.0 * energy.log10(),
            primitive: dom.0,
            fraction: dom.2 as f32,
        });
        k = end;
    }
    out
}
