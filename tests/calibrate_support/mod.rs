//! Test-side scene generator for target extraction, independent of the simulator crate: a
//! scanner at the origin of `l` sweeping a regular (theta, phi) grid over small windows around
//! flat or curved retro-reflective patches glued on walls, with the VZ-400's noise, a beam
//! footprint (mixed edge echoes) and reflectance mixing.
#![allow(dead_code)]

pub mod world;

use nalgebra::Vector3;
use onesite::extract::ScenePoint;
use onesite_core::GpsTime;
use rand::Rng;

/// Shape of a reflective patch in its plane (u, v in metres from its centre).
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// A disc of this radius.
    Disc { radius_m: f64 },
    /// A rectangle of these half sizes along u and v.
    Rect { half_u_m: f64, half_v_m: f64 },
    /// A disc bulging out of the wall as a spherical cap of this sphere radius.
    Dome { radius_m: f64, sphere_m: f64 },
}

impl Shape {
    fn contains(&self, u: f64, v: f64) -> bool {
        match *self {
            Shape::Disc { radius_m } | Shape::Dome { radius_m, .. } => {
                u * u + v * v <= radius_m * radius_m
            }
            Shape::Rect { half_u_m, half_v_m } => u.abs() <= half_u_m && v.abs() <= half_v_m,
        }
    }

    /// Height above the wall plane (towards the scanner), metres.
    fn height(&self, u: f64, v: f64) -> f64 {
        match *self {
            Shape::Dome { sphere_m, radius_m } => {
                let rr = u * u + v * v;
                let base = (sphere_m * sphere_m - radius_m * radius_m).sqrt();
                (sphere_m * sphere_m - rr).max(0.0).sqrt() - base
            }
            _ => 0.0,
        }
    }

    fn extent(&self) -> f64 {
        match *self {
            Shape::Disc { radius_m } | Shape::Dome { radius_m, .. } => radius_m,
            Shape::Rect { half_u_m, half_v_m } => half_u_m.hypot(half_v_m),
        }
    }
}

/// A reflective patch on a wall, in the scanner frame.
#[derive(Debug, Clone, Copy)]
pub struct Patch {
    /// Centre of the patch's front face (m, frame l).
    pub centre_l_m: Vector3<f64>,
    /// Unit normal of the wall, pointing towards the scanner.
    pub normal_l: Vector3<f64>,
    /// Shape.
    pub shape: Shape,
    /// Rotation of the shape's u axis in its plane (rad).
    pub spin_rad: f64,
    /// Patch reflectance (dB).
    pub reflectance_db: f64,
}

impl Patch {
    /// A flat disc target of `radius_m` at `centre`, turned away from the line of sight by
    /// `incidence_rad` about an axis perpendicular to it.
    pub fn disc(
        centre: Vector3<f64>,
        radius_m: f64,
        incidence_rad: f64,
        tilt_axis_rad: f64,
    ) -> Self {
        Self {
            centre_l_m: centre,
            normal_l: tilted_normal(centre, incidence_rad, tilt_axis_rad),
            shape: Shape::Disc { radius_m },
            spin_rad: 0.0,
            reflectance_db: 15.0,
        }
    }

    fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let helper = if self.normal_l.z.abs() < 0.9 {
            Vector3::z()
        } else {
            Vector3::x()
        };
        let a = helper.cross(&self.normal_l).normalize();
        let b = self.normal_l.cross(&a);
        let (s, c) = self.spin_rad.sin_cos();
        (a * c + b * s, b * c - a * s)
    }
}

/// The normal of a plane through `centre` facing the scanner, turned by `incidence_rad` from
/// the line of sight about an axis at `axis_rad` around it.
pub fn tilted_normal(centre: Vector3<f64>, incidence_rad: f64, axis_rad: f64) -> Vector3<f64> {
    let los = -centre.normalize();
    let helper = if los.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let a = helper.cross(&los).normalize();
    let b = los.cross(&a);
    let axis = a * axis_rad.cos() + b * axis_rad.sin();
    nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), incidence_rad) * los
}

/// Scanner model: grid step and noise.
#[derive(Debug, Clone, Copy)]
pub struct ScannerModel {
    /// Angular step in theta and phi (rad).
    pub step_rad: f64,
    /// Range noise, 1 sigma (m).
    pub range_noise_m: f64,
    /// Angle noise, 1 sigma per angle (rad).
    pub angle_noise_rad: f64,
    /// Full beam divergence (rad).
    pub divergence_rad: f64,
    /// Beam diameter at the exit aperture (m).
    pub exit_diameter_m: f64,
    /// Reflectance noise, 1 sigma (dB).
    pub reflectance_noise_db: f64,
    /// Wall reflectance (dB).
    pub wall_reflectance_db: f64,
}

impl Default for ScannerModel {
    fn default() -> Self {
        Self {
            step_rad: 0.03f64.to_radians(),
            range_noise_m: 0.003,
            angle_noise_rad: 0.0005f64.to_radians(),
            divergence_rad: 0.3e-3,
            exit_diameter_m: 0.007,
            reflectance_noise_db: 0.5,
            wall_reflectance_db: -8.0,
        }
    }
}

/// Sub-ray offsets in a unit disc (a sunflower pattern) for the footprint integral.
fn footprint_samples() -> Vec<(f64, f64)> {
    let n = 32;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let r = ((i as f64 + 0.5) / n as f64).sqrt();
            let t = i as f64 * golden;
            (r * t.cos(), r * t.sin())
        })
        .collect()
}

/// A zero-mean normal distribution of this standard deviation (Box-Muller).
#[derive(Debug, Clone, Copy)]
pub struct Normal(pub f64);

impl Normal {
    /// One draw.
    pub fn sample<R: Rng>(&self, rng: &mut R) -> f64 {
        let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.gen();
        self.0 * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

fn direction(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// Scans a small window around each patch and returns every echo (wall echoes too).
pub fn scan_patches<R: Rng>(
    patches: &[Patch],
    model: &ScannerModel,
    rng: &mut R,
) -> Vec<ScenePoint> {
    let samples = footprint_samples();
    let range_noise = Normal(model.range_noise_m);
    let angle_noise = Normal(model.angle_noise_rad);
    let refl_noise = Normal(model.reflectance_noise_db);
    let rho_wall = 10f64.powf(model.wall_reflectance_db / 10.0);
    let mut out = Vec::new();
    let mut t_ns = 1_000_000_000i64 * 1_000_000;
    for patch in patches {
        let c = patch.centre_l_m;
        let range = c.norm();
        let theta0 = (c.z / range).acos();
        let phi0 = c.y.atan2(c.x);
        let half = (patch.shape.extent() * 1.6 + 0.02) / range;
        let (pu, pv) = patch.basis();
        let rho_t = 10f64.powf(patch.reflectance_db / 10.0);
        let n_steps = (half / model.step_rad).ceil() as i64;
        // Align the grid to multiples of the step, as a real panorama is.
        let it0 = (theta0 / model.step_rad).round() as i64;
        let ip0 = (phi0 / model.step_rad).round() as i64;
        for it in (it0 - n_steps)..=(it0 + n_steps) {
            for ip in (ip0 - n_steps * 3)..=(ip0 + n_steps * 3) {
                let theta = it as f64 * model.step_rad;
                let phi = ip as f64 * model.step_rad;
                if ((phi - phi0) * theta0.sin()).abs() > half {
                    continue;
                }
                let d = direction(theta, phi);
                let denom = d.dot(&patch.normal_l);
                if denom >= -1e-6 {
                    continue;
                }
                // Beam footprint: an orthonormal pair across the beam.
                let helper = if d.z.abs() < 0.9 {
                    Vector3::z()
                } else {
                    Vector3::x()
                };
                let ea = helper.cross(&d).normalize();
                let eb = d.cross(&ea);
                let wall_range = c.dot(&patch.normal_l) / denom;
                let beam_radius = 0.5 * (model.exit_diameter_m + model.divergence_rad * wall_range);
                let (mut hits, mut range_sum) = (0usize, 0.0f64);
                for (a, b) in &samples {
                    let ds = (d * wall_range + ea * (a * beam_radius) + eb * (b * beam_radius))
                        .normalize();
                    let s = c.dot(&patch.normal_l) / ds.dot(&patch.normal_l);
                    let p = ds * s - c;
                    let (u, v) = (p.dot(&pu), p.dot(&pv));
                    if patch.shape.contains(u, v) {
                        hits += 1;
                        let h = patch.shape.height(u, v);
                        range_sum += s - h / (-ds.dot(&patch.normal_l));
                    }
                }
                let f = hits as f64 / samples.len() as f64;
                let target_range = if hits > 0 {
                    range_sum / hits as f64
                } else {
                    wall_range
                };
                // The patch front is 1 mm in front of the wall.
                let wall_range_back = wall_range + 0.001 / (-denom);
                let e_t = f * rho_t;
                let e_w = (1.0 - f) * rho_wall;
                let true_range = (e_t * target_range + e_w * wall_range_back) / (e_t + e_w);
                let refl_db = 10.0 * (e_t + e_w).log10() + refl_noise.sample(rng);
                let meas = direction(
                    theta + angle_noise.sample(rng),
                    phi + angle_noise.sample(rng),
                ) * (true_range + range_noise.sample(rng));
                t_ns += 200_000;
                out.push(ScenePoint {
                    time: GpsTime::from_ns(t_ns),
                    xyz_l_m: meas,
                    reflectance_db: refl_db as f32,
                    amplitude_db: (refl_db + 20.0 - 20.0 * true_range.log10()) as f32,
                });
            }
        }
    }
    out
}
