//! WGS-84 geodesy: geodetic <-> ECEF, the ECEF -> local level rotations `r_n_from_e` (NED) and
//! `r_enu_from_e` (ENU), and north-east-down (NED) / east-north-up (ENU) offsets from an origin.
//!
//! Frames are those of `conventions.md`: `e` is ECEF, `n` is NED at a point (z down along the
//! ellipsoid normal). ENU (x east, y north, z up along the normal) has no frame letter there and
//! is spelled out as `enu` in names. Angles are radians inside; degrees only through the `*_deg`
//! helpers.

use nalgebra::{Matrix3, Vector3};

/// WGS-84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 semi-minor axis, m.
pub const WGS84_B_M: f64 = WGS84_A_M * (1.0 - WGS84_F);
/// WGS-84 first eccentricity squared.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 second eccentricity squared, `e2 / (1 - e2)`.
pub const WGS84_EP2: f64 = WGS84_E2 / ((1.0 - WGS84_F) * (1.0 - WGS84_F));

/// Convergence tolerance of the ECEF -> geodetic iteration on the parametric latitude, rad.
const LAT_TOL_RAD: f64 = 1e-15;
/// Upper bound of iterations; two or three suffice for terrestrial heights.
const MAX_ITER: usize = 10;

/// A WGS-84 geodetic position: latitude and longitude in rad, ellipsoidal height in m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geodetic {
    /// Geodetic latitude, rad, in [-pi/2, pi/2].
    pub lat_rad: f64,
    /// Longitude, rad, east positive.
    pub lon_rad: f64,
    /// Height above the ellipsoid, m.
    pub h_m: f64,
}

impl Geodetic {
    /// From latitude and longitude in rad and height in m.
    pub const fn new(lat_rad: f64, lon_rad: f64, h_m: f64) -> Self {
        Self {
            lat_rad,
            lon_rad,
            h_m,
        }
    }

    /// From latitude and longitude in degrees and height in m.
    pub fn from_deg(lat_deg: f64, lon_deg: f64, h_m: f64) -> Self {
        Self::new(lat_deg.to_radians(), lon_deg.to_radians(), h_m)
    }

    /// Latitude in degrees.
    pub fn lat_deg(&self) -> f64 {
        self.lat_rad.to_degrees()
    }

    /// Longitude in degrees.
    pub fn lon_deg(&self) -> f64 {
        self.lon_rad.to_degrees()
    }

    /// The ECEF position of this point.
    pub fn to_ecef(&self) -> Ecef {
        geodetic_to_ecef(self)
    }
}

/// A position in WGS-84 ECEF (frame `e`), m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ecef(pub Vector3<f64>);

impl Ecef {
    /// From the three ECEF coordinates in m.
    pub fn new(x_m: f64, y_m: f64, z_m: f64) -> Self {
        Self(Vector3::new(x_m, y_m, z_m))
    }

    /// The geodetic position of this point.
    pub fn to_geodetic(&self) -> Geodetic {
        ecef_to_geodetic(self)
    }
}

/// Prime-vertical radius of curvature `N(lat) = a / sqrt(1 - e2 sin^2 lat)`, m.
pub fn prime_vertical_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    WGS84_A_M / (1.0 - WGS84_E2 * s * s).sqrt()
}

/// Geodetic to ECEF (closed form, exact up to rounding).
pub fn geodetic_to_ecef(g: &Geodetic) -> Ecef {
    let (sin_lat, cos_lat) = g.lat_rad.sin_cos();
    let (sin_lon, cos_lon) = g.lon_rad.sin_cos();
    let n = prime_vertical_radius_m(g.lat_rad);
    let r = (n + g.h_m) * cos_lat;
    Ecef::new(
        r * cos_lon,
        r * sin_lon,
        (n * (1.0 - WGS84_E2) + g.h_m) * sin_lat,
    )
}

/// ECEF to geodetic, valid everywhere except within a few hundred km of the Earth's centre.
///
/// Bowring's iteration on the parametric latitude, started from the point's own direction and
/// run until the parametric latitude changes by less than 1e-15 rad (two or three rounds for
/// heights of -1 km to 20 km; sub-micrometre round trip). Sine and cosine are carried as
/// normalised pairs, so the poles need no special case: on the axis the latitude is exactly
/// +-pi/2 and the longitude 0. The height uses `p cos(lat) + z sin(lat) - a sqrt(1 - e2 sin^2
/// lat)`, which has no singularity at the poles. The Earth's centre itself gives lat 0, h = -a.
pub fn ecef_to_geodetic(e: &Ecef) -> Geodetic {
    let (x, y, z) = (e.0.x, e.0.y, e.0.z);
    let p = x.hypot(y);
    let lon = if p == 0.0 { 0.0 } else { y.atan2(x) };
    if p == 0.0 && z == 0.0 {
        return Geodetic::new(0.0, lon, -WGS84_A_M);
    }
    let one_minus_f = 1.0 - WGS84_F;
    // Parametric latitude beta as (sin, cos), first guess from tan(beta) = z / ((1 - f) p).
    let (mut sb, mut cb) = unit_pair(z, one_minus_f * p);
    let (mut sl, mut cl) = (0.0, 1.0);
    for _ in 0..MAX_ITER {
        // tan(lat) = (z + e'^2 b sin^3 beta) / (p - e^2 a cos^3 beta)
        (sl, cl) = unit_pair(
            z + WGS84_EP2 * WGS84_B_M * sb * sb * sb,
            p - WGS84_E2 * WGS84_A_M * cb * cb * cb,
        );
        // tan(beta) = (1 - f) tan(lat)
        let (sb_new, cb_new) = unit_pair(one_minus_f * sl, cl);
        let change = (sb_new * cb - cb_new * sb).abs(); // |sin(beta_new - beta)|
        sb = sb_new;
        cb = cb_new;
        if change < LAT_TOL_RAD {
            break;
        }
    }
    let lat = sl.atan2(cl);
    let h = p * cl + z * sl - WGS84_A_M * (1.0 - WGS84_E2 * sl * sl).sqrt();
    Geodetic::new(lat, lon, h)
}

/// `(s, c)` scaled to unit length (`s = sin`, `c = cos` of the angle `atan2(s, c)`).
fn unit_pair(s: f64, c: f64) -> (f64, f64) {
    let n = s.hypot(c);
    (s / n, c / n)
}

/// ECEF to local level NED at geodetic latitude `lat_rad`, longitude `lon_rad`
/// (the paper's R_w, eq. 3; the exact matrix of `conventions.md`).
pub fn r_n_from_e(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sf, cf) = lat_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    Matrix3::new(
        -sf * cl,
        -sf * sl,
        cf,
        -sl,
        cl,
        0.0,
        -cf * cl,
        -cf * sl,
        -sf,
    )
}

/// Local level NED to ECEF: the transpose of [`r_n_from_e`].
pub fn r_e_from_n(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    r_n_from_e(lat_rad, lon_rad).transpose()
}

/// ECEF to local level ENU (x east, y north, z up along the ellipsoid normal) at geodetic
/// latitude `lat_rad`, longitude `lon_rad`: the rows of [`r_n_from_e`] reordered east, north,
/// and up (= minus down), i.e. `r_enu_from_ned() * r_n_from_e(lat, lon)` exactly.
pub fn r_enu_from_e(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sf, cf) = lat_rad.sin_cos();
    let (sl, cl) = lon_rad.sin_cos();
    Matrix3::new(-sl, cl, 0.0, -sf * cl, -sf * sl, cf, cf * cl, cf * sl, sf)
}

/// Local level ENU to ECEF: the transpose of [`r_enu_from_e`].
pub fn r_e_from_enu(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    r_enu_from_e(lat_rad, lon_rad).transpose()
}

/// NED to ENU at the same point as a matrix, `x_enu = r_enu_from_ned() * x_ned`: a
/// symmetric signed permutation, its own transpose and inverse (so it is also
/// `r_ned_from_enu`). Applied to a vector it equals [`ned_to_enu`].
pub fn r_enu_from_ned() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// NED components `(n, e, d)` to ENU `(e, n, u)` (and, being its own inverse, back).
pub fn ned_to_enu(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// ENU components `(e, n, u)` to NED `(n, e, d)`.
pub fn enu_to_ned(v: &Vector3<f64>) -> Vector3<f64> {
    ned_to_enu(v)
}

/// A local level frame at a fixed origin: converts ECEF points to NED / ENU offsets from the
/// origin and back. The offset is a plain rotation of the ECEF difference (no map projection,
/// no curvature correction): exact for any distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalLevel {
    /// The origin, geodetic.
    pub origin: Geodetic,
    /// The origin, ECEF, m.
    pub origin_ecef: Ecef,
    /// ECEF to NED at the origin.
    pub r_n_from_e: Matrix3<f64>,
}

impl LocalLevel {
    /// The local level frame at a geodetic origin.
    pub fn at(origin: Geodetic) -> Self {
        Self {
            origin,
            origin_ecef: geodetic_to_ecef(&origin),
            r_n_from_e: r_n_from_e(origin.lat_rad, origin.lon_rad),
        }
    }

    /// The local level frame at an ECEF origin.
    pub fn at_ecef(origin_ecef: Ecef) -> Self {
        let origin = ecef_to_geodetic(&origin_ecef);
        Self {
            origin,
            origin_ecef,
            r_n_from_e: r_n_from_e(origin.lat_rad, origin.lon_rad),
        }
    }

    /// NED offset of an ECEF point from the origin, m.
    pub fn ned_of(&self, p: &Ecef) -> Vector3<f64> {
        self.r_n_from_e * (p.0 - self.origin_ecef.0)
    }

    /// ENU offset of an ECEF point from the origin, m.
    pub fn enu_of(&self, p: &Ecef) -> Vector3<f64> {
        ned_to_enu(&self.ned_of(p))
    }

    /// The ECEF point at a NED offset from the origin.
    pub fn ecef_of_ned(&self, ned_m: &Vector3<f64>) -> Ecef {
        Ecef(self.origin_ecef.0 + self.r_n_from_e.transpose() * ned_m)
    }

    /// The ECEF point at an ENU offset from the origin.
    pub fn ecef_of_enu(&self, enu_m: &Vector3<f64>) -> Ecef {
        self.ecef_of_ned(&enu_to_ned(enu_m))
    }

    /// NED at the origin to ECEF (the transpose of the stored `r_n_from_e`).
    pub fn r_e_from_n(&self) -> Matrix3<f64> {
        self.r_n_from_e.transpose()
    }

    /// ENU at the origin to ECEF: [`r_e_from_enu`] at the origin's latitude and longitude.
    /// A site whose geometry is given in the origin's east-north-up tangent frame maps to ECEF
    /// as `x_e = origin_ecef + r_e_from_enu * x_enu` (what [`LocalLevel::ecef_of_enu`] computes).
    pub fn r_e_from_enu(&self) -> Matrix3<f64> {
        r_e_from_enu(self.origin.lat_rad, self.origin.lon_rad)
    }
}

/// NED offset of `p` from a geodetic origin, m (see [`LocalLevel`]).
pub fn ecef_to_ned(origin: &Geodetic, p: &Ecef) -> Vector3<f64> {
    LocalLevel::at(*origin).ned_of(p)
}

/// The ECEF point at a NED offset (m) from a geodetic origin (see [`LocalLevel`]).
pub fn ned_to_ecef(origin: &Geodetic, ned_m: &Vector3<f64>) -> Ecef {
    LocalLevel::at(*origin).ecef_of_ned(ned_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn equator_and_pole_by_hand() {
        let e = geodetic_to_ecef(&Geodetic::from_deg(0.0, 90.0, 100.0));
        assert_abs_diff_eq!(
            e.0,
            Vector3::new(0.0, WGS84_A_M + 100.0, 0.0),
            epsilon = 1e-9
        );
        let g = ecef_to_geodetic(&Ecef::new(0.0, 0.0, -WGS84_B_M - 20.0));
        assert_eq!(g.lat_rad, -std::f64::consts::FRAC_PI_2);
        assert_abs_diff_eq!(g.h_m, 20.0, epsilon = 1e-9);
        let g = ecef_to_geodetic(&Ecef::new(WGS84_A_M - 1000.0, 0.0, 0.0));
        assert_eq!((g.lat_rad, g.lon_rad), (0.0, 0.0));
        assert_abs_diff_eq!(g.h_m, -1000.0, epsilon = 1e-9);
    }

    #[test]
    fn r_n_from_e_sends_the_normal_down_and_the_axis_north() {
        let (lat, lon) = (0.7_f64, -2.1_f64);
        let r = r_n_from_e(lat, lon);
        let up_e = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
        assert_abs_diff_eq!(r * up_e, Vector3::new(0.0, 0.0, -1.0), epsilon = 1e-15);
        // The Earth's axis has no east component and a positive north component.
        let axis_n = r * Vector3::z();
        assert_abs_diff_eq!(
            axis_n,
            Vector3::new(lat.cos(), 0.0, -lat.sin()),
            epsilon = 1e-15
        );
        assert_abs_diff_eq!(r.determinant(), 1.0, epsilon = 1e-15);
    }

    #[test]
    fn local_level_round_trip() {
        let ll = LocalLevel::at(Geodetic::from_deg(48.0, 11.0, 500.0));
        let ned = Vector3::new(120.0, -35.5, 2.25);
        let p = ll.ecef_of_ned(&ned);
        assert_abs_diff_eq!(ll.ned_of(&p), ned, epsilon = 1e-9);
        assert_abs_diff_eq!(
            ll.enu_of(&p),
            Vector3::new(-35.5, 120.0, -2.25),
            epsilon = 1e-9
        );
        let ll2 = LocalLevel::at_ecef(ll.origin_ecef);
        assert_abs_diff_eq!(ll2.r_n_from_e, ll.r_n_from_e, epsilon = 1e-14);
    }

    #[test]
    fn r_enu_from_e_by_hand_at_lat_0_lon_90() {
        // At (0, 90 deg) east is -X, north is +Z and up is +Y.
        let r = r_enu_from_e(0.0, std::f64::consts::FRAC_PI_2);
        assert_abs_diff_eq!(r * -Vector3::x(), Vector3::x(), epsilon = 1e-15);
        assert_abs_diff_eq!(r * Vector3::z(), Vector3::y(), epsilon = 1e-15);
        assert_abs_diff_eq!(r * Vector3::y(), Vector3::z(), epsilon = 1e-15);
    }

    #[test]
    fn r_enu_from_e_is_the_ned_rotation_reordered_exactly() {
        for &(lat, lon) in &[(0.7, -2.1), (-1.2, 3.0), (0.0, 0.0), (1.5, 0.3)] {
            let r = r_enu_from_e(lat, lon);
            // Bit-identical: the permutation product only multiplies by 0 and +-1.
            assert_eq!(r, r_enu_from_ned() * r_n_from_e(lat, lon));
            assert_eq!(r_e_from_enu(lat, lon), r.transpose());
            assert_abs_diff_eq!(r * r.transpose(), Matrix3::identity(), epsilon = 1e-15);
            assert_abs_diff_eq!(r.determinant(), 1.0, epsilon = 1e-15);
        }
        let v = Vector3::new(1.5, -2.0, 4.25);
        assert_eq!(r_enu_from_ned() * v, ned_to_enu(&v));
        assert_eq!(r_enu_from_ned() * r_enu_from_ned(), Matrix3::identity());
    }

    #[test]
    fn enu_up_is_the_ellipsoid_normal_and_north_points_north() {
        let ll = LocalLevel::at(Geodetic::from_deg(48.2, 16.37, 180.0));
        let up = ll.ecef_of_enu(&Vector3::new(0.0, 0.0, 10.0)).to_geodetic();
        assert_abs_diff_eq!(up.h_m, 190.0, epsilon = 1e-6);
        assert_abs_diff_eq!(up.lat_rad, ll.origin.lat_rad, epsilon = 1e-12);
        assert_abs_diff_eq!(up.lon_rad, ll.origin.lon_rad, epsilon = 1e-12);
        let north = ll.ecef_of_enu(&Vector3::new(0.0, 100.0, 0.0)).to_geodetic();
        assert!(north.lat_rad > ll.origin.lat_rad);
        assert_abs_diff_eq!(north.lon_rad, ll.origin.lon_rad, epsilon = 1e-12);
        let east = ll.ecef_of_enu(&Vector3::new(100.0, 0.0, 0.0)).to_geodetic();
        assert!(east.lon_rad > ll.origin.lon_rad);
        // The matrix form agrees with the offset form.
        let x_enu = Vector3::new(12.0, -30.5, 4.0);
        assert_abs_diff_eq!(
            ll.origin_ecef.0 + ll.r_e_from_enu() * x_enu,
            ll.ecef_of_enu(&x_enu).0,
            epsilon = 1e-9
        );
        assert_abs_diff_eq!(ll.r_e_from_n(), ll.r_e_from_enu() * r_enu_from_ned());
    }
}
