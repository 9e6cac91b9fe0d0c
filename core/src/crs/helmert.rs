//! Seven-parameter Helmert datum shift from a grid's datum to WGS-84.

/// Sign convention of the rotations (EPSG methods 1033/9606 and 1032/9607).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RotationConvention {
    /// Position vector (EPSG 9606; PROJ's `+towgs84`): the default.
    #[default]
    PositionVector,
    /// Coordinate frame (EPSG 9607): the rotations have the opposite sign.
    CoordinateFrame,
}

/// A seven-parameter (Bursa-Wolf) shift of geocentric coordinates from the grid's datum to
/// WGS-84, small-angle form as PROJ applies `+towgs84`:
/// `X_wgs84 = T + (1 + ds) * R * X_datum` with, in the position-vector convention,
/// `R = [[1, -rz, ry], [rz, 1, -rx], [-ry, rx, 1]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Helmert {
    /// Translation, m (X, Y, Z of the datum's centre in WGS-84).
    pub t_m: [f64; 3],
    /// Rotations about X, Y, Z, arc seconds.
    pub r_arcsec: [f64; 3],
    /// Scale difference, ppm.
    pub ds_ppm: f64,
    /// Sign convention of `r_arcsec`.
    pub convention: RotationConvention,
}

impl Helmert {
    /// The rotations in the position-vector convention, arc seconds.
    pub fn position_vector_r_arcsec(&self) -> [f64; 3] {
        match self.convention {
            RotationConvention::PositionVector => self.r_arcsec,
            RotationConvention::CoordinateFrame => self.r_arcsec.map(|r| -r),
        }
    }

    /// Every parameter is finite.
    pub fn is_finite(&self) -> bool {
        self.t_m
            .iter()
            .chain(self.r_arcsec.iter())
            .chain(std::iter::once(&self.ds_ppm))
            .all(|v| v.is_finite())
    }

    /// The PROJ `+towgs84=` value (position vector, m, arcsec, ppm).
    pub fn towgs84(&self) -> String {
        let r = self.position_vector_r_arcsec();
        format!(
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            self.t_m[0], self.t_m[1], self.t_m[2], r[0], r[1], r[2], self.ds_ppm
        )
    }
}
