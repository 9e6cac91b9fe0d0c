//! Minimal WGS-84 geodesy and rotations for the simulators (private to this crate, so the
//! simulators do not depend on the state of `onesite-core`'s geodesy while it is written).
//!
//! Frames: `e` ECEF, `n` north-east-down at a point, `s` the site's east-north-up tangent frame.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// WGS-84 semi-major axis, m.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// A geodetic position: latitude and longitude in radians, ellipsoidal height in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Latitude, rad.
    pub lat_rad: f64,
    /// Longitude, rad.
    pub lon_rad: f64,
    /// Ellipsoidal height, m.
    pub height_m: f64,
}

/// Geodetic to ECEF, m.
pub fn geodetic_to_ecef(g: Geodetic) -> Vector3<f64> {
    let (sl, cl) = g.lat_rad.sin_cos();
    let (so, co) = g.lon_rad.sin_cos();
    let n = WGS84_A / (1.0 - e2() * sl * sl).sqrt();
    Vector3::new(
        (n + g.height_m) * cl * co,
        (n + g.height_m) * cl * so,
        (n * (1.0 - e2()) + g.height_m) * sl,
    )
}

/// ECEF to geodetic (fixed-point iteration on latitude; converges to well below 1e-12 rad
/// within a few iterations anywhere near the Earth's surface).
pub fn ecef_to_geodetic(x: &Vector3<f64>) -> Geodetic {
    let p = (x.x * x.x + x.y * x.y).sqrt();
    let lon = x.y.atan2(x.x);
    let mut lat = x.z.atan2(p * (1.0 - e2()));
    let mut h = 0.0;
    for _ in 0..8 {
        let sl = lat.sin();
        let n = WGS84_A / (1.0 - e2() * sl * sl).sqrt();
        h = p / lat.cos() - n;
        lat = x.z.atan2(p * (1.0 - e2() * n / (n + h)));
    }
    Geodetic {
        lat_rad: lat,
        lon_rad: lon,
        height_m: h,
    }
}

/// `r_n_from_e` at geodetic latitude/longitude (north-east-down), conventions.md.
pub fn r_n_from_e(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    Matrix3::new(
        -sl * co,
        -sl * so,
        cl,
        -so,
        co,
        0.0,
        -cl * co,
        -cl * so,
        -sl,
    )
}

/// Maps north-east-down coordinates to east-north-up.
pub fn r_enu_from_ned() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// `Rz(z) * Ry(y) * Rx(x)`, angles in rad (the conventions' attitude and boresight sequence).
pub fn rz_ry_rx(x_rad: f64, y_rad: f64, z_rad: f64) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(x_rad, y_rad, z_rad).matrix()
}

/// Inverse of [`rz_ry_rx`]: (x, y, z) angles in rad, y in [-pi/2, pi/2].
pub fn rz_ry_rx_angles(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let rot = Rotation3::from_matrix_unchecked(*r);
    rot.euler_angles()
}

/// The site frame: a rigid east-north-up Cartesian frame at a geodetic origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteFrame {
    /// Origin, ECEF, m.
    pub origin_e: Vector3<f64>,
    /// Origin, geodetic.
    pub origin: Geodetic,
    /// `r_e_from_s` (site ENU to ECEF).
    pub r_e_from_s: Matrix3<f64>,
}

impl SiteFrame {
    /// Builds the frame at a geodetic origin given in degrees and metres.
    pub fn new(lat_deg: f64, lon_deg: f64, height_m: f64) -> Self {
        let origin = Geodetic {
            lat_rad: lat_deg.to_radians(),
            lon_rad: lon_deg.to_radians(),
            height_m,
        };
        let r_e_from_n = r_n_from_e(origin.lat_rad, origin.lon_rad).transpose();
        let r_e_from_s = r_e_from_n * r_enu_from_ned().transpose();
        SiteFrame {
            origin_e: geodetic_to_ecef(origin),
            origin,
            r_e_from_s,
        }
    }

    /// Site coordinates to ECEF, m.
    pub fn to_ecef(&self, x_s: &Vector3<f64>) -> Vector3<f64> {
        self.origin_e + self.r_e_from_s * x_s
    }

    /// ECEF to site coordinates, m.
    pub fn from_ecef(&self, x_e: &Vector3<f64>) -> Vector3<f64> {
        self.r_e_from_s.transpose() * (x_e - self.origin_e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geodetic_round_trip_is_exact_to_sub_millimetre() {
        for &(lat, lon, h) in &[
            (48.2, 16.37, 180.0),
            (-33.9, 151.2, -20.0),
            (0.0, 0.0, 0.0),
            (89.0, -120.0, 3000.0),
        ] {
            let g = Geodetic {
                lat_rad: f64::to_radians(lat),
                lon_rad: f64::to_radians(lon),
                height_m: h,
            };
            let back = ecef_to_geodetic(&geodetic_to_ecef(g));
            assert!((back.lat_rad - g.lat_rad).abs() < 1e-11);
            assert!((back.lon_rad - g.lon_rad).abs() < 1e-11);
            assert!((back.height_m - g.height_m).abs() < 1e-5);
        }
    }

    #[test]
    fn site_up_is_the_ellipsoid_normal_and_north_points_north() {
        let s = SiteFrame::new(48.2, 16.37, 180.0);
        let up = s.to_ecef(&Vector3::new(0.0, 0.0, 10.0));
        let g = ecef_to_geodetic(&up);
        assert!((g.height_m - 190.0).abs() < 1e-6);
        assert!((g.lat_rad - s.origin.lat_rad).abs() < 1e-12);
        let north = ecef_to_geodetic(&s.to_ecef(&Vector3::new(0.0, 100.0, 0.0)));
        assert!(north.lat_rad > s.origin.lat_rad);
        assert!((north.lon_rad - s.origin.lon_rad).abs() < 1e-12);
    }

    #[test]
    fn euler_round_trip() {
        let r = rz_ry_rx(3.0, -0.2, -1.05);
        let (x, y, z) = rz_ry_rx_angles(&r);
        assert!((rz_ry_rx(x, y, z) - r).norm() < 1e-12);
        // heading 90 deg sends the vehicle x axis to east (NED y)
        let r_n_from_v = rz_ry_rx(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let east = r_n_from_v * Vector3::x();
        assert!((east - Vector3::y()).norm() < 1e-12);
    }
}
