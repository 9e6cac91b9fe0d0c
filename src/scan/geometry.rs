//! Echo position in the scanner's own coordinate system (SOCS, frame `l`), from range and the
//! two encoder angles. Both models are approximations: RiVLib's exact mirror model and its
//! further calibration terms are not public (`shared/reference/riegl-vz400-rxp.md` §3.6).
//!
//! - [`BeamModel::Polar`] (no `device_geometry` in the stream, e.g. a simulator stream): the
//!   line angle is taken as the zenith angle `theta`, the frame angle as the azimuth `phi`, the
//!   beam leaves from the SOCS origin: `x = r sin(theta) cos(phi)`, `y = r sin(theta) sin(phi)`,
//!   `z = r cos(theta)` (`conventions.md`).
//! - [`BeamModel::Mirror`] (`device_geometry` 4/0 present, as in real V-Line streams, where the
//!   raw line angle is the *mirror's*: the beam turns twice as fast): the facet normal is turned
//!   about the mirror axis by the line angle minus `line_angle_0`, the laser ray is reflected at
//!   the facet, the virtual origin is the reflection point moved back along the reflected ray by
//!   the laser-to-mirror path, and origin and direction are turned about SOCS +z by the frame
//!   angle. On the VZ-6000 sample this reproduced RiVLib's XYZ to about 6 mm (reference §3.6).

use std::f64::consts::TAU;

use onesite_rxp::BitReader;

/// Vector of three f64.
pub type Vec3 = [f64; 3];

/// The instrument's mirror geometry, `device_geometry` 4/0 (SOCS, m; angles in LSB).
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceGeometry {
    /// Laser exit point, m.
    pub laser_origin: Vec3,
    /// Laser direction (unit vector).
    pub laser_direction: Vec3,
    /// A point of the mirror axis, m.
    pub mirror_axis_origin: Vec3,
    /// Mirror axis direction (unit vector).
    pub mirror_axis_direction: Vec3,
    /// Line-angle encoder value at which the facets have their stated normals, LSB of
    /// `units.line_circle_count`.
    pub line_angle_0: i64,
    /// Facets: (unit normal, distance of the facet plane from the mirror-axis origin, m).
    pub facets: Vec<(Vec3, f64)>,
}

impl DeviceGeometry {
    /// Decodes the payload of `device_geometry` 4/0 (or a newer sub, whose extra fields are
    /// ignored). `None` when the payload is too short or holds no facet.
    pub fn decode(payload: &[u8]) -> Option<Self> {
        let r = BitReader::new(payload);
        let v3 = |off: usize| -> Option<Vec3> {
            Some([
                f64::from(r.f32(off)?),
                f64::from(r.f32(off + 32)?),
                f64::from(r.f32(off + 64)?),
            ])
        };
        let num_facets = r.uint(416, 8)? as usize;
        let mut facets = Vec::new();
        for k in 0..num_facets.min(8) {
            let off = 424 + 128 * k;
            let n = v3(off)?;
            facets.push((n, f64::from(r.f32(off + 96)?)));
        }
        if facets.is_empty() {
            return None;
        }
        Some(Self {
            laser_origin: v3(0)?,
            laser_direction: normalize(v3(96)?),
            mirror_axis_origin: v3(192)?,
            mirror_axis_direction: normalize(v3(288)?),
            line_angle_0: r.int(384, 32)?,
            facets: facets.into_iter().map(|(n, d)| (normalize(n), d)).collect(),
        })
    }
}

/// How SOCS positions are computed.
#[derive(Debug, Clone, PartialEq)]
pub enum BeamModel {
    /// Line angle = zenith, frame angle = azimuth, origin at the SOCS origin.
    Polar,
    /// Mirror reflection model from the stream's device geometry.
    Mirror {
        /// The geometry.
        geometry: DeviceGeometry,
        /// `units.line_circle_count`, LSB per revolution.
        line_circle_count: u32,
    },
}

/// A beam in SOCS: (virtual) origin, m, and unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beam {
    /// Origin, m.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Beam {
    /// The point at `range_m` along the beam, m.
    pub fn at(&self, range_m: f64) -> Vec3 {
        [
            self.origin[0] + range_m * self.direction[0],
            self.origin[1] + range_m * self.direction[1],
            self.origin[2] + range_m * self.direction[2],
        ]
    }
}

impl BeamModel {
    /// The beam of a shot. `line_angle_raw` in LSB (used by the mirror model),
    /// `line_angle_rad` / `frame_angle_rad` the scaled encoder angles.
    pub fn beam(&self, line_angle_raw: i64, line_angle_rad: f64, frame_angle_rad: f64) -> Beam {
        match self {
            Self::Polar => {
                let (st, ct) = line_angle_rad.sin_cos();
                let (sp, cp) = frame_angle_rad.sin_cos();
                Beam {
                    origin: [0.0; 3],
                    direction: [st * cp, st * sp, ct],
                }
            }
            Self::Mirror {
                geometry: g,
                line_circle_count,
            } => {
                let mirror = (line_angle_raw - g.line_angle_0) as f64 * TAU
                    / f64::from((*line_circle_count).max(1));
                let l = g.laser_direction;
                // The facet facing the laser most squarely.
                let mut best: Option<(Vec3, f64, f64)> = None;
                for &(n, d) in &g.facets {
                    let n = rotate(n, g.mirror_axis_direction, mirror);
                    let facing = -dot(n, l);
                    if best.is_none_or(|b| facing > b.2) {
                        best = Some((n, d, facing));
                    }
                }
                let Some((n, d, _)) = best else {
                    return Self::Polar.beam(line_angle_raw, line_angle_rad, frame_angle_rad);
                };
                // Plane: n . (x - mirror_axis_origin) = d.
                let denom = dot(n, l);
                let s = if denom.abs() > 1e-12 {
                    (d - dot(n, sub(g.laser_origin, g.mirror_axis_origin))) / denom
                } else {
                    0.0
                };
                let hit = add(g.laser_origin, scale(l, s));
                let reflected = sub(l, scale(n, 2.0 * denom));
                let origin = sub(hit, scale(reflected, s));
                let z = [0.0, 0.0, 1.0];
                Beam {
                    origin: rotate(origin, z, frame_angle_rad),
                    direction: normalize(rotate(reflected, z, frame_angle_rad)),
                }
            }
        }
    }
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: Vec3) -> Vec3 {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        a
    }
}

/// Rodrigues rotation of `v` about the unit `axis` by `angle` rad (right-handed).
fn rotate(v: Vec3, axis: Vec3, angle: f64) -> Vec3 {
    let (s, c) = angle.sin_cos();
    let k = axis;
    add(
        add(scale(v, c), scale(cross(k, v), s)),
        scale(k, dot(k, v) * (1.0 - c)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn polar_follows_the_conventions() {
        let b = BeamModel::Polar.beam(0, std::f64::consts::FRAC_PI_2, 0.0);
        assert!(close(b.at(2.0), [2.0, 0.0, 0.0]));
        let b = BeamModel::Polar.beam(0, std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
        assert!(close(b.at(2.0), [0.0, 2.0, 0.0]));
        let b = BeamModel::Polar.beam(0, 0.0, 1.0);
        assert!(close(b.at(3.0), [0.0, 0.0, 3.0]));
    }

    #[test]
    fn a_45_degree_mirror_sends_the_beam_sideways_and_doubles_the_angle() {
        // Laser up along +z from the origin, mirror axis +y through (0,0,0.1), one facet at
        // 45 deg with the plane through the axis.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let g = DeviceGeometry {
            laser_origin: [0.0; 3],
            laser_direction: [0.0, 0.0, 1.0],
            mirror_axis_origin: [0.0, 0.0, 0.1],
            mirror_axis_direction: [0.0, 1.0, 0.0],
            line_angle_0: 0,
            facets: vec![([-h, 0.0, -h], 0.0)],
        };
        let model = BeamModel::Mirror {
            geometry: g,
            line_circle_count: 360,
        };
        let b = model.beam(0, 0.0, 0.0);
        // Reflected to -x; virtual origin 0.1 m behind the hit point (0,0,0.1).
        assert!(close(b.direction, [-1.0, 0.0, 0.0]), "{b:?}");
        assert!(close(b.origin, [0.1, 0.0, 0.1]), "{b:?}");
        // Turning the mirror by 10 deg turns the beam by 20 deg.
        let b10 = model.beam(10, 0.0, 0.0);
        let angle = dot(b10.direction, b.direction).acos().to_degrees();
        assert!((angle - 20.0).abs() < 1e-9, "{angle}");
        // The frame angle turns origin and direction about +z.
        let bf = model.beam(0, 0.0, std::f64::consts::FRAC_PI_2);
        assert!(close(bf.direction, [0.0, -1.0, 0.0]), "{bf:?}");
    }

    #[test]
    fn short_payload_is_none() {
        assert_eq!(DeviceGeometry::decode(&[0u8; 20]), None);
    }
}
