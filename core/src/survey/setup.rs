//! A total-station setup: resolved once (instrument centre, plumb-line frame, orientation),
//! then used to reduce observations to ECEF and, inversely, to predict observations of known
//! points (the simulator's synthetic survey).

use nalgebra::{Matrix3, Vector3};

use super::error::{angle, finite, height, length, MAX_DEFLECTION_DEG, MAX_READING_DEG};
use super::{Distance, Observation, SurveyError, ARCSEC_PER_RAD};
use crate::geodesy::{geodetic_to_ecef, r_e_from_n, Ecef, Geodetic};
use crate::rotation::{wrap_pi, wrap_two_pi};

/// Below this horizontal distance (m) a backsight point gives no usable direction.
const MIN_BACKSIGHT_HORIZONTAL_M: f64 = 1e-3;
/// A deflection is refused this close to a pole (deg of latitude).
const POLE_MARGIN_DEG: f64 = 0.01;

/// Deflection of the vertical at the station, rad: the plumb line ("down") is tilted from the
/// ellipsoid normal so that the astronomic zenith lies `xi` towards north and `eta` towards east
/// of the geodetic zenith (`xi = Phi - lat`, `eta = (Lambda - lon) cos(lat)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deflection {
    /// North-south component, rad.
    pub xi_rad: f64,
    /// East-west component, rad.
    pub eta_rad: f64,
}

impl Deflection {
    /// From the components in arc seconds.
    pub fn from_arcsec(xi_arcsec: f64, eta_arcsec: f64) -> Self {
        Self {
            xi_rad: xi_arcsec / ARCSEC_PER_RAD,
            eta_rad: eta_arcsec / ARCSEC_PER_RAD,
        }
    }
}

/// How the horizontal circle is oriented.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orientation {
    /// The geodetic azimuth (rad, clockwise from north) of the backsight direction, e.g.
    /// computed from two control points. With a deflection of the vertical it is taken as the
    /// azimuth of a horizontal sight (Laplace correction `eta tan(lat)` applied through the
    /// geometry); for a steep backsight give the point instead.
    BacksightAzimuth {
        /// Azimuth, rad.
        azimuth_rad: f64,
    },
    /// A backsight control point (its mark, ECEF). Only its horizontal direction from the
    /// instrument matters; a signal height above the mark shifts it along the line of sight.
    BacksightPoint {
        /// The backsight mark, ECEF.
        point: Ecef,
    },
}

/// Everything that defines a setup, in SI units (what the station file holds).
#[derive(Clone, Debug, PartialEq)]
pub struct SetupSpec {
    /// Name of the setup (for messages and the output).
    pub name: String,
    /// The ground mark under the instrument, geodetic.
    pub station: Geodetic,
    /// Height of the instrument's centre above the mark along the plumb line, m.
    pub instrument_height_m: f64,
    /// Orientation of the horizontal circle.
    pub orientation: Orientation,
    /// Horizontal circle reading on the backsight, rad (usually 0).
    pub backsight_hz_rad: f64,
    /// Deflection of the vertical; `None` takes the plumb line as the ellipsoid normal.
    pub deflection: Option<Deflection>,
}

/// A resolved setup: ready to reduce observations ([`Setup::reduce`]) and to predict them
/// ([`Setup::observe`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    spec: SetupSpec,
    station_ecef: Ecef,
    instrument_ecef: Ecef,
    r_e_from_a: Matrix3<f64>,
    /// Azimuth in the instrument's horizon (from astronomic north) of the circle's zero, rad.
    zero_azimuth_rad: f64,
    /// Azimuth in the instrument's horizon of the backsight, rad.
    backsight_azimuth_a_rad: f64,
}

/// The plumb-line local level frame `a` (NED, z down along the plumb line, x towards
/// astronomic north) in the geodetic NED frame `n` at latitude `lat_rad`: the identity without
/// a deflection.
pub fn r_n_from_a(lat_rad: f64, deflection: Option<&Deflection>) -> Matrix3<f64> {
    let Some(d) = deflection else {
        return Matrix3::identity();
    };
    let z_a = Vector3::new(-d.xi_rad, -d.eta_rad, 1.0).normalize();
    // The Earth's rotation axis in n; astronomic north is its projection on the a-horizon.
    let axis_n = Vector3::new(lat_rad.cos(), 0.0, -lat_rad.sin());
    let x_a = (axis_n - z_a * axis_n.dot(&z_a)).normalize();
    let y_a = z_a.cross(&x_a);
    Matrix3::from_columns(&[x_a, y_a, z_a])
}

impl Setup {
    /// Resolves a setup: checks the numbers, places the instrument's centre and orients the
    /// circle.
    pub fn new(spec: SetupSpec) -> Result<Self, SurveyError> {
        let st = spec.station;
        finite("lat_deg", st.lat_rad)?;
        finite("lon_deg", st.lon_rad)?;
        height("h_m", st.h_m)?;
        let lat_deg = st.lat_rad.to_degrees();
        if lat_deg.abs() > 90.0 {
            return Err(SurveyError::LatitudeOutOfRange { lat_deg });
        }
        length("instrument_height_m", spec.instrument_height_m)?;
        angle("backsight_hz_deg", spec.backsight_hz_rad, MAX_READING_DEG)?;
        if let Some(d) = &spec.deflection {
            angle("xi_arcsec", d.xi_rad, MAX_DEFLECTION_DEG)?;
            angle("eta_arcsec", d.eta_rad, MAX_DEFLECTION_DEG)?;
            if lat_deg.abs() > 90.0 - POLE_MARGIN_DEG {
                return Err(SurveyError::DeflectionAtPole { lat_deg });
            }
        }
        let station_ecef = geodetic_to_ecef(&st);
        let r_e_from_a =
            r_e_from_n(st.lat_rad, st.lon_rad) * r_n_from_a(st.lat_rad, spec.deflection.as_ref());
        let instrument_ecef =
            Ecef(station_ecef.0 + r_e_from_a * Vector3::new(0.0, 0.0, -spec.instrument_height_m));
        let backsight_azimuth_a_rad = match spec.orientation {
            Orientation::BacksightAzimuth { azimuth_rad } => {
                angle("backsight_azimuth_deg", azimuth_rad, MAX_READING_DEG)?;
                // The horizontal geodetic direction, projected on the instrument's horizon.
                let d_n = Vector3::new(azimuth_rad.cos(), azimuth_rad.sin(), 0.0);
                let d_a = r_n_from_a(st.lat_rad, spec.deflection.as_ref()).transpose() * d_n;
                d_a.y.atan2(d_a.x)
            }
            Orientation::BacksightPoint { point } => {
                finite("backsight x_m", point.0.x)?;
                finite("backsight y_m", point.0.y)?;
                finite("backsight z_m", point.0.z)?;
                let d_a = r_e_from_a.transpose() * (point.0 - instrument_ecef.0);
                let horizontal_m = d_a.x.hypot(d_a.y);
                if horizontal_m < MIN_BACKSIGHT_HORIZONTAL_M {
                    return Err(SurveyError::BacksightTooClose { horizontal_m });
                }
                d_a.y.atan2(d_a.x)
            }
        };
        let zero_azimuth_rad = backsight_azimuth_a_rad - spec.backsight_hz_rad;
        Ok(Self {
            spec,
            station_ecef,
            instrument_ecef,
            r_e_from_a,
            zero_azimuth_rad,
            backsight_azimuth_a_rad,
        })
    }

    /// The definition this setup was resolved from.
    pub fn spec(&self) -> &SetupSpec {
        &self.spec
    }

    /// Name of the setup.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// The station mark, ECEF.
    pub fn station_ecef(&self) -> Ecef {
        self.station_ecef
    }

    /// The instrument's centre (trunnion axis), ECEF.
    pub fn instrument_ecef(&self) -> Ecef {
        self.instrument_ecef
    }

    /// Plumb-line local level frame `a` (NED) to ECEF.
    pub fn r_e_from_a(&self) -> Matrix3<f64> {
        self.r_e_from_a
    }

    /// Azimuth of the backsight in the instrument's horizon, rad in [0, 2 pi) (equal to the
    /// geodetic azimuth when no deflection is given).
    pub fn backsight_azimuth_rad(&self) -> f64 {
        wrap_two_pi(self.backsight_azimuth_a_rad)
    }

    /// Reduces one observation to the ECEF position of the target (the mark under the sighted
    /// point).
    pub fn reduce(&self, obs: &Observation) -> Result<Ecef, SurveyError> {
        let hz = angle("hz_deg", obs.hz_rad, MAX_READING_DEG)?;
        let z = finite("zenith_deg", obs.zenith_rad)?;
        let ht = height("target_height_m", obs.target_height_m)?;
        let zenith_deg = z.to_degrees();
        if !(0.0..=180.0).contains(&zenith_deg) {
            return Err(SurveyError::ZenithOutOfRange { zenith_deg });
        }
        let slant_m = match obs.distance {
            Distance::SlantM(s) => length("slant_m", s)?,
            Distance::HorizontalM(d) => {
                let d = length("horiz_m", d)?;
                if zenith_deg <= 0.0 || zenith_deg >= 180.0 {
                    return Err(SurveyError::VerticalSightWithHorizontalDistance { zenith_deg });
                }
                // A sight just off the vertical turns a short horizontal distance into a
                // slant one beyond any instrument's range.
                length("horiz_m / sin(zenith)", d / z.sin())?
            }
        };
        let azimuth = self.zero_azimuth_rad + hz;
        let (sin_z, cos_z) = z.sin_cos();
        let (sin_a, cos_a) = azimuth.sin_cos();
        // From the instrument's centre to the target mark, in frame a (NED).
        let v_a = Vector3::new(
            slant_m * sin_z * cos_a,
            slant_m * sin_z * sin_a,
            -slant_m * cos_z + ht,
        );
        Ok(Ecef(self.instrument_ecef.0 + self.r_e_from_a * v_a))
    }

    /// The observation (slant distance) that this setup would make of a target mark at `target`
    /// with the sighted point `target_height_m` above it: the inverse of [`Setup::reduce`].
    /// `hz` is in [0, 2 pi), the zenith in [0, pi].
    pub fn observe(&self, target: &Ecef, target_height_m: f64) -> Observation {
        let v_a = self.r_e_from_a.transpose() * (target.0 - self.instrument_ecef.0)
            - Vector3::new(0.0, 0.0, target_height_m);
        let horizontal = v_a.x.hypot(v_a.y);
        let azimuth = v_a.y.atan2(v_a.x);
        Observation {
            hz_rad: wrap_two_pi(azimuth - self.zero_azimuth_rad),
            zenith_rad: horizontal.atan2(-v_a.z),
            distance: Distance::SlantM(v_a.norm()),
            target_height_m,
        }
    }

    /// The header lines (without `#`) stating this setup's assumptions and orientation.
    pub fn notes(&self) -> Vec<String> {
        let s = &self.spec;
        let name = &s.name;
        let mut lines = vec![format!(
            "setup {name}: station lat {:.10} deg, lon {:.10} deg, h {:.4} m, instrument \
             height {:.4} m",
            s.station.lat_deg(),
            s.station.lon_deg(),
            s.station.h_m,
            s.instrument_height_m
        )];
        lines.push(match s.deflection {
            None => format!(
                "setup {name}: plumb line taken as the ellipsoid normal (deflection of the \
                 vertical neglected; 5 arcsec would move a target 50 m away by about 1.2 mm)"
            ),
            Some(d) => format!(
                "setup {name}: deflection of the vertical applied, xi = {:.3} arcsec, eta = \
                 {:.3} arcsec",
                d.xi_rad * ARCSEC_PER_RAD,
                d.eta_rad * ARCSEC_PER_RAD
            ),
        });
        let how = match s.orientation {
            Orientation::BacksightAzimuth { azimuth_rad } => format!(
                "backsight azimuth {:.8} deg (geodetic)",
                wrap_two_pi(azimuth_rad).to_degrees()
            ),
            Orientation::BacksightPoint { point } => format!(
                "backsight point ECEF ({:.4}, {:.4}, {:.4}) m",
                point.0.x, point.0.y, point.0.z
            ),
        };
        lines.push(format!(
            "setup {name}: oriented on {how}; backsight azimuth in the instrument's horizon \
             {:.8} deg at hz {:.8} deg",
            self.backsight_azimuth_rad().to_degrees(),
            wrap_pi(s.backsight_hz_rad).to_degrees()
        ));
        lines
    }
}
