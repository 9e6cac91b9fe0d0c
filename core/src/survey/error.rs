//! Errors of the survey reduction.

/// A setup or an observation that cannot be reduced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SurveyError {
    /// A value is NaN or infinite.
    #[error("{field} is not a finite number ({value})")]
    NotFinite {
        /// The field, as named in the files.
        field: &'static str,
        /// The value found.
        value: f64,
    },
    /// A latitude outside [-90, 90] deg.
    #[error("latitude {lat_deg} deg is outside [-90, 90] deg")]
    LatitudeOutOfRange {
        /// The latitude found, deg.
        lat_deg: f64,
    },
    /// A length that must not be negative is.
    #[error("{field} is negative ({value_m} m)")]
    Negative {
        /// The field, as named in the files.
        field: &'static str,
        /// The value found, m.
        value_m: f64,
    },
    /// A length or height beyond [`MAX_LENGTH_M`]: no total station measures it, and such a
    /// number would give a target far off the Earth.
    #[error(
        "{field} is {value_m} m, beyond the {max_m} m limit (no total station measures that far)"
    )]
    TooLong {
        /// The field, as named in the files.
        field: &'static str,
        /// The value found, m.
        value_m: f64,
        /// The limit, m.
        max_m: f64,
    },
    /// An angle beyond its limit: a circle reading or azimuth beyond ten turns, a deflection of
    /// the vertical beyond 1 deg (the Earth's are under 0.03 deg).
    #[error("{field} is {value_deg} deg, beyond the ±{max_deg} deg limit")]
    AngleTooLarge {
        /// The field, as named in the files.
        field: &'static str,
        /// The value found, deg.
        value_deg: f64,
        /// The limit, deg.
        max_deg: f64,
    },
    /// A zenith angle outside face I.
    #[error(
        "zenith angle {zenith_deg} deg is outside [0, 180] deg (reduce face-II readings to \
         face I first)"
    )]
    ZenithOutOfRange {
        /// The zenith angle found, deg.
        zenith_deg: f64,
    },
    /// A horizontal distance with a vertical sight, where it gives no height.
    #[error(
        "a horizontal distance needs a zenith angle strictly between 0 and 180 deg, found \
         {zenith_deg} deg"
    )]
    VerticalSightWithHorizontalDistance {
        /// The zenith angle found, deg.
        zenith_deg: f64,
    },
    /// The backsight point is (nearly) plumb above or below the instrument: no direction.
    #[error(
        "the backsight point is only {horizontal_m} m from the station horizontally, which \
         gives no direction"
    )]
    BacksightTooClose {
        /// Horizontal distance from the instrument to the backsight point, m.
        horizontal_m: f64,
    },
    /// A deflection of the vertical given at a pole, where astronomic north is undefined.
    #[error(
        "a deflection of the vertical cannot be applied at latitude {lat_deg} deg (within \
         0.01 deg of a pole, where astronomic north is undefined)"
    )]
    DeflectionAtPole {
        /// The station latitude, deg.
        lat_deg: f64,
    },
}

/// `Ok(v)` when finite, else [`SurveyError::NotFinite`].
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, SurveyError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SurveyError::NotFinite { field, value })
    }
}

/// The largest distance, instrument or target height, or station height accepted, m: ten times
/// the longest EDM range to a prism.
pub const MAX_LENGTH_M: f64 = 100_000.0;

/// `Ok(v)` when finite and not negative.
pub(crate) fn non_negative(field: &'static str, value_m: f64) -> Result<f64, SurveyError> {
    if finite(field, value_m)? < 0.0 {
        Err(SurveyError::Negative { field, value_m })
    } else {
        Ok(value_m)
    }
}

/// `Ok(v)` when finite, not negative and at most [`MAX_LENGTH_M`].
pub(crate) fn length(field: &'static str, value_m: f64) -> Result<f64, SurveyError> {
    bounded(field, non_negative(field, value_m)?)
}

/// `Ok(v)` when finite and at most [`MAX_LENGTH_M`] either side of zero.
pub(crate) fn height(field: &'static str, value_m: f64) -> Result<f64, SurveyError> {
    bounded(field, finite(field, value_m)?)
}

/// `Ok(v)` (rad) when finite and at most `max_deg` either side of zero.
pub(crate) fn angle(field: &'static str, value_rad: f64, max_deg: f64) -> Result<f64, SurveyError> {
    let value_deg = finite(field, value_rad)?.to_degrees();
    if value_deg.abs() > max_deg {
        Err(SurveyError::AngleTooLarge {
            field,
            value_deg,
            max_deg,
        })
    } else {
        Ok(value_rad)
    }
}

/// The largest circle reading or azimuth accepted, deg (ten turns).
pub(crate) const MAX_READING_DEG: f64 = 3600.0;
/// The largest deflection of the vertical accepted, deg.
pub(crate) const MAX_DEFLECTION_DEG: f64 = 1.0;

fn bounded(field: &'static str, value_m: f64) -> Result<f64, SurveyError> {
    if value_m.abs() > MAX_LENGTH_M {
        Err(SurveyError::TooLong {
            field,
            value_m,
            max_m: MAX_LENGTH_M,
        })
    } else {
        Ok(value_m)
    }
}
