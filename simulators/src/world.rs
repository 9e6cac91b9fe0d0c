//! The simulated world: the site's surfaces, targets and clutter as flat primitives in the site
//! frame `s` (east-north-up at the site origin, m).

use crate::scenario::{ClutterShape, Scenario};
use nalgebra::Vector3;
use onesite_core::geodesy::{Geodetic, LocalLevel};

/// What a primitive is, for tests and the truth file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimitiveKind {
    /// A wall or the ground (diffuse, large).
    Surface,
    /// A calibration target (retro-reflective disc).
    Target,
    /// A clutter object.
    Clutter,
}

/// The outline of a flat primitive in its own plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outline {
    /// A rectangle with half-extents along `u` and `v`, m.
    Rectangle {
        /// Half-extent along `u`, m.
        half_u_m: f64,
        /// Half-extent along `v`, m.
        half_v_m: f64,
    },
    /// A disc, m.
    Disc {
        /// Radius, m.
        radius_m: f64,
    },
}

impl Outline {
    /// Signed distance from an in-plane point (coordinates along u, v) to the outline's edge,
    /// positive inside, m. For a rectangle this is exact inside and a lower bound outside.
    pub fn signed_edge_distance(&self, a: f64, b: f64) -> f64 {
        match *self {
            Outline::Rectangle { half_u_m, half_v_m } => {
                (half_u_m - a.abs()).min(half_v_m - b.abs())
            }
            Outline::Disc { radius_m } => radius_m - (a * a + b * b).sqrt(),
        }
    }

    /// Radius of the bounding circle, m.
    pub fn bounding_radius_m(&self) -> f64 {
        match *self {
            Outline::Rectangle { half_u_m, half_v_m } => half_u_m.hypot(half_v_m),
            Outline::Disc { radius_m } => radius_m,
        }
    }
}

/// One flat primitive.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    /// Name (target id for targets).
    pub name: String,
    /// Surface, target or clutter.
    pub kind: PrimitiveKind,
    /// Centre, site frame, m.
    pub center: Vector3<f64>,
    /// Unit normal, site frame.
    pub normal: Vector3<f64>,
    /// First in-plane unit axis.
    pub u: Vector3<f64>,
    /// Second in-plane unit axis (`normal x u`).
    pub v: Vector3<f64>,
    /// Outline in the (u, v) plane.
    pub outline: Outline,
    /// Reflectance at normal incidence, dB.
    pub reflectance_db: f64,
    /// Retro-reflective (reflectance almost independent of incidence) or diffuse.
    pub retro: bool,
}

impl Primitive {
    /// A decal (target, clutter) sits on or in front of a surface and wins ties with it.
    pub fn is_decal(&self) -> bool {
        self.kind != PrimitiveKind::Surface
    }

    /// Distance of a point from the primitive's plane, m (absolute).
    pub fn plane_distance(&self, p: &Vector3<f64>) -> f64 {
        (p - self.center).dot(&self.normal).abs()
    }

    /// Whether a point (near the plane) lies inside the outline, with a margin (m).
    pub fn contains(&self, p: &Vector3<f64>, margin_m: f64) -> bool {
        let d = p - self.center;
        self.outline
            .signed_edge_distance(d.dot(&self.u), d.dot(&self.v))
            >= -margin_m
    }
}

/// A surveyed target as the truth knows it (also kept when it is occluded).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetTruth {
    /// Target id.
    pub id: String,
    /// Centre, site frame, m.
    pub center_s: Vector3<f64>,
    /// Centre, ECEF, m.
    pub center_e: Vector3<f64>,
    /// Unit normal, site frame.
    pub normal_s: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
    /// Hidden from the scanner by a fault switch.
    pub occluded: bool,
}

/// The world: the site frame and the primitives the scanner can see.
#[derive(Debug, Clone)]
pub struct World {
    /// Site frame `s`: the east-north-up tangent frame at the geodetic origin
    /// (`site.ecef_of_enu(x_s)` is the ECEF point of site coordinates `x_s`).
    pub site: LocalLevel,
    /// Visible primitives.
    pub primitives: Vec<Primitive>,
    /// All targets, occluded or not.
    pub targets: Vec<TargetTruth>,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// A unit vector perpendicular to `n`, preferring the projection of `up` onto the plane.
fn in_plane_axis(n: &Vector3<f64>, up: &Vector3<f64>) -> Vector3<f64> {
    let p = up - n * n.dot(up);
    if p.norm() > 1e-6 {
        return p.normalize();
    }
    let alt = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    (alt - n * n.dot(&alt)).normalize()
}

fn unit_or_z(a: [f64; 3]) -> Vector3<f64> {
    let v = v3(a);
    if v.norm() > 0.0 {
        v.normalize()
    } else {
        Vector3::z()
    }
}

impl World {
    /// Builds the world of a (validated) scenario, with the targets its fault switches hide.
    pub fn from_scenario(sc: &Scenario) -> Self {
        Self::with_occluded(sc, &sc.faults.occluded_targets)
    }

    /// Builds the world of a (validated) scenario with the targets `occluded` hidden.
    pub fn with_occluded(sc: &Scenario, occluded: &[String]) -> Self {
        let site = LocalLevel::at(Geodetic::from_deg(
            sc.site.origin_lat_deg,
            sc.site.origin_lon_deg,
            sc.site.origin_height_m,
        ));
        let mut primitives = Vec::new();
        for s in &sc.site.surfaces {
            let a = v3(s.edge_a_m);
            let b = v3(s.edge_b_m);
            let u = a.normalize();
            let normal = a.cross(&b).normalize();
            let v = normal.cross(&u);
            primitives.push(Primitive {
                name: s.name.clone(),
                kind: PrimitiveKind::Surface,
                center: v3(s.corner_m) + a * 0.5 + b * 0.5,
                normal,
                u,
                v,
                outline: Outline::Rectangle {
                    half_u_m: a.norm() / 2.0,
                    half_v_m: b.norm() / 2.0,
                },
                reflectance_db: s.reflectance_db,
                retro: false,
            });
        }
        let mut targets = Vec::new();
        for t in &sc.site.targets {
            let normal = unit_or_z(t.normal);
            let u = in_plane_axis(&normal, &Vector3::z());
            let hidden = occluded.contains(&t.id);
            let center = v3(t.center_m);
            targets.push(TargetTruth {
                id: t.id.clone(),
                center_s: center,
                center_e: site.ecef_of_enu(&center).0,
                normal_s: normal,
                radius_m: t.radius_m,
                occluded: hidden,
            });
            if hidden {
                continue;
            }
            primitives.push(Primitive {
                name: t.id.clone(),
                kind: PrimitiveKind::Target,
                center,
                normal,
                u,
                v: normal.cross(&u),
                outline: Outline::Disc {
                    radius_m: t.radius_m,
                },
                reflectance_db: t.reflectance_db,
                retro: true,
            });
        }
        for c in &sc.site.clutter {
            let normal = unit_or_z(c.normal);
            let up = c.up.map(v3).unwrap_or_else(Vector3::z);
            let v_axis = in_plane_axis(&normal, &up);
            let u = v_axis.cross(&normal);
            let outline = match c.shape {
                ClutterShape::Disc => Outline::Disc {
                    radius_m: c.radius_m.unwrap_or(0.05),
                },
                ClutterShape::Rectangle => {
                    let s = c.size_m.unwrap_or([0.5, 0.5]);
                    Outline::Rectangle {
                        half_u_m: s[0] / 2.0,
                        half_v_m: s[1] / 2.0,
                    }
                }
            };
            primitives.push(Primitive {
                name: c.name.clone(),
                kind: PrimitiveKind::Clutter,
                center: v3(c.center_m),
                normal,
                u,
                v: normal.cross(&u),
                outline,
                reflectance_db: c.reflectance_db,
                retro: c.reflectance_db > 0.0,
            });
        }
        World {
            site,
            primitives,
            targets,
        }
    }

    /// Distance from a point to the nearest primitive (plane distance, for points inside the
    /// outline within `margin_m`), m; `None` if the point is over no primitive.
    pub fn distance_to_scene(&self, p: &Vector3<f64>, margin_m: f64) -> Option<(f64, usize)> {
        self.primitives
            .iter()
            .enumerate()
            .filter(|(_, q)| q.contains(p, margin_m))
            .map(|(i, q)| (q.plane_distance(p), i))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}
