//! Total-station survey reduction: targets observed from a control point, to ECEF.
//!
//! A setup is a total station on a ground mark of known WGS-84 coordinates, at a known height
//! above it, with its horizontal circle oriented either by the azimuth of a backsight direction
//! or by a sighted backsight control point. Each target is observed with a horizontal direction
//! `hz` (clockwise, from the backsight reading), a zenith angle `z` (from the plumb line up) and
//! a slant distance `s` (or, only when the input says so, a horizontal distance).
//!
//! The reduction is the consistent slant-distance form of `method.md` (the paper's eq. 2 with
//! its erratum: horizontal components carry `sin(z)` = `cos(elevation)`), written in a
//! north-east-down basis at the instrument:
//!
//! ```text
//! azimuth A = A_backsight + (hz - hz_backsight)
//! n = s sin(z) cos(A),   e = s sin(z) sin(A),   d = -(h_i + s cos(z) - h_t)   (from the mark)
//! x_e = x_e(station) + r_e_from_a * (n, e, d)
//! ```
//!
//! Frame `a` is the local level frame of the instrument's plumb line: NED with z down along the
//! plumb line and x towards astronomic north. Without a deflection of the vertical it is the
//! geodetic `n` frame at the station (the paper's one approximation). With a deflection
//! `(xi, eta)` the plumb line is tilted from the ellipsoid normal by `xi` towards north and `eta`
//! towards east (`xi = Phi - lat`, `eta = (Lambda - lon) cos(lat)`), and `x` is the Earth's axis
//! projected on that horizon, so the Laplace azimuth correction comes out of the geometry.
//! Computing the vector in the station's tangent frame makes Earth curvature cost nothing; the
//! target height `h_t` is taken along the station's plumb line (a 2 m prism 100 m away would
//! be 30 um off the target's own plumb line).

mod error;
mod setup;

pub use error::{SurveyError, MAX_LENGTH_M};
pub use setup::{r_n_from_a, Deflection, Orientation, Setup, SetupSpec};

/// The distance measured to a target, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distance {
    /// Slant distance from the instrument's centre to the sighted point, m (the normal case).
    SlantM(f64),
    /// Horizontal distance in the instrument's horizon, m: accepted only when the input says so
    /// (the height difference then comes from `cot(zenith)`).
    HorizontalM(f64),
}

/// One total-station observation of a target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Horizontal circle reading, rad, clockwise (any value; wrapped).
    pub hz_rad: f64,
    /// Zenith angle from the plumb line up, rad, face I: in [0, pi].
    pub zenith_rad: f64,
    /// The measured distance.
    pub distance: Distance,
    /// Height of the sighted point (prism, signal) above the target, m; 0 for a flat target
    /// observed reflectorless.
    pub target_height_m: f64,
}

impl Observation {
    /// An observation from the file units: degrees and a slant distance in m.
    pub fn from_deg_slant(
        hz_deg: f64,
        zenith_deg: f64,
        slant_m: f64,
        target_height_m: f64,
    ) -> Self {
        Self {
            hz_rad: hz_deg.to_radians(),
            zenith_rad: zenith_deg.to_radians(),
            distance: Distance::SlantM(slant_m),
            target_height_m,
        }
    }

    /// Horizontal direction in degrees.
    pub fn hz_deg(&self) -> f64 {
        self.hz_rad.to_degrees()
    }

    /// Zenith angle in degrees.
    pub fn zenith_deg(&self) -> f64 {
        self.zenith_rad.to_degrees()
    }

    /// The slant distance in m (a horizontal distance is converted with `sin(zenith)`).
    pub fn slant_m(&self) -> f64 {
        match self.distance {
            Distance::SlantM(s) => s,
            Distance::HorizontalM(d) => d / self.zenith_rad.sin(),
        }
    }
}

/// One radian in arc seconds.
pub const ARCSEC_PER_RAD: f64 = 180.0 * 3600.0 / std::f64::consts::PI;

/// The header lines (without `#`) that state the reduction and its approximations for a set of
/// setups: the formula, the distance kind, then each setup's plumb-line assumption and
/// orientation. `horizontal_distances` says whether any observation gave a horizontal distance.
pub fn reduction_notes(setups: &[Setup], horizontal_distances: bool) -> Vec<String> {
    let mut lines = vec![
        "reduction: n = s*sin(z)*cos(A), e = s*sin(z)*sin(A), up = h_i + s*cos(z) - h_t in the \
         instrument's local level frame (NED), A = backsight azimuth + hz - backsight hz \
         (method.md, erratum applied: the horizontal components carry sin(zenith))"
            .to_string(),
        if horizontal_distances {
            "distance: slant where given as slant_m; horizontal where given as horiz_m \
             (then s = horiz / sin(z))"
                .to_string()
        } else {
            "distance: slant (instrument centre to sighted point)".to_string()
        },
        "target height h_t taken along the station's plumb line".to_string(),
    ];
    for s in setups {
        lines.extend(s.notes());
    }
    lines
}
