//! The coordinate frame in which a surveyor delivers points: WGS-84 geodetic or a projected
//! grid (EPSG code or PROJ.4 string, with an optional seven-parameter Helmert shift), with
//! ellipsoidal or orthometric heights (geoid undulation constant or from a GTX grid).
//!
//! Heights: an orthometric height `H` becomes the ellipsoidal height `h = H + N`, with `N`
//! taken at the point on the ellipsoid of the frame's datum (the grid's datum for grid
//! points, WGS-84 for geodetic points), as national geoid models are given. Grid points then
//! reach WGS-84 through the grid's datum shift, height included.

mod geoid;
mod grid;
mod helmert;

pub use geoid::{Geoid, GeoidGrid};
pub use grid::{GridCrs, GridFromWgs84};
pub use helmert::{Helmert, RotationConvention};

use crate::geodesy::Geodetic;

/// Errors of the coordinate frames.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CrsError {
    /// The `crs` cannot be used.
    #[error("crs `{crs}`: {message}")]
    BadCrs {
        /// The crs as given.
        crs: String,
        /// Why.
        message: String,
    },
    /// A grid point the projection cannot take back to geodetic.
    #[error("grid point e {e_m} m, n {n_m} m: {message}")]
    Projection {
        /// Easting, m.
        e_m: f64,
        /// Northing, m.
        n_m: f64,
        /// Why.
        message: String,
    },
    /// A geodetic point the projection cannot take to the grid.
    #[error("lat {lat_deg} deg, lon {lon_deg} deg cannot be projected to the grid: {message}")]
    ToGrid {
        /// Latitude, deg.
        lat_deg: f64,
        /// Longitude, deg.
        lon_deg: f64,
        /// Why.
        message: String,
    },
    /// A GTX file that cannot be read.
    #[error("geoid grid: {message}")]
    BadGeoidGrid {
        /// Why.
        message: String,
    },
    /// A point outside the geoid grid.
    #[error("lat {lat_deg} deg, lon {lon_deg} deg is outside the geoid grid ({extent})")]
    OutsideGeoidGrid {
        /// Latitude, deg.
        lat_deg: f64,
        /// Longitude, deg.
        lon_deg: f64,
        /// The grid's extent.
        extent: String,
    },
    /// A point next to a missing node of the geoid grid.
    #[error("lat {lat_deg} deg, lon {lon_deg} deg is next to a missing node of the geoid grid")]
    GeoidGridGap {
        /// Latitude, deg.
        lat_deg: f64,
        /// Longitude, deg.
        lon_deg: f64,
    },
    /// A geoid undulation that is not finite.
    #[error("geoid_undulation_m is not a finite number ({value})")]
    BadUndulation {
        /// The value.
        value: f64,
    },
}

/// How heights are given.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum HeightKind {
    /// Above the ellipsoid of the frame's datum (the default).
    #[default]
    Ellipsoidal,
    /// Above the geoid: `h = H + N`.
    Orthometric(Geoid),
}

/// The frame of a file's points.
#[derive(Clone, Debug, Default)]
pub struct InputFrame {
    /// The grid, when points are given as `e_m, n_m, h_m`.
    pub crs: Option<GridCrs>,
    /// The meaning of `h_m`.
    pub height: HeightKind,
}

/// A point written back in the input frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePoint {
    /// Easting and northing, m, when the frame has a grid.
    pub en_m: Option<(f64, f64)>,
    /// Height in the frame's convention (orthometric, or ellipsoidal on the grid's datum), m.
    pub h_m: f64,
    /// The undulation used, m, for orthometric heights.
    pub undulation_m: Option<f64>,
}

impl InputFrame {
    /// WGS-84 geodetic with ellipsoidal heights: the frame of files that say nothing.
    pub fn wgs84() -> Self {
        Self::default()
    }

    /// Whether anything differs from WGS-84 with ellipsoidal heights.
    pub fn is_wgs84(&self) -> bool {
        self.crs.is_none() && self.height == HeightKind::Ellipsoidal
    }

    fn undulation(&self, lat_rad: f64, lon_rad: f64) -> Result<f64, CrsError> {
        match &self.height {
            HeightKind::Ellipsoidal => Ok(0.0),
            HeightKind::Orthometric(g) => {
                let n = g.undulation_m(lat_rad.to_degrees(), lon_rad.to_degrees())?;
                if n.is_finite() {
                    Ok(n)
                } else {
                    Err(CrsError::BadUndulation { value: n })
                }
            }
        }
    }

    /// A WGS-84 latitude, longitude (deg) and height in this frame's convention, to WGS-84
    /// geodetic with ellipsoidal height.
    pub fn geodetic_of_latlon(
        &self,
        lat_deg: f64,
        lon_deg: f64,
        h_m: f64,
    ) -> Result<Geodetic, CrsError> {
        let g = Geodetic::from_deg(lat_deg, lon_deg, h_m);
        let n = self.undulation(g.lat_rad, g.lon_rad)?;
        Ok(Geodetic::new(g.lat_rad, g.lon_rad, h_m + n))
    }

    /// A grid point (easting, northing, height in this frame's convention; m) to WGS-84.
    /// Without a grid this is an error naming the missing `crs`.
    pub fn geodetic_of_grid(&self, e_m: f64, n_m: f64, h_m: f64) -> Result<Geodetic, CrsError> {
        let Some(crs) = &self.crs else {
            return Err(CrsError::BadCrs {
                crs: String::new(),
                message: "grid coordinates (e_m, n_m) need a `crs`".into(),
            });
        };
        let n = match &self.height {
            HeightKind::Ellipsoidal => 0.0,
            HeightKind::Orthometric(_) => {
                let (lat, lon) = crs.datum_latlon_of(e_m, n_m)?;
                self.undulation(lat, lon)?
            }
        };
        crs.to_wgs84(e_m, n_m, h_m + n)
    }

    /// A WGS-84 point in this frame: grid coordinates when there is a grid, and the height in
    /// the frame's convention.
    pub fn frame_point_of(&self, g: &Geodetic) -> Result<FramePoint, CrsError> {
        let (en_m, h_datum, lat, lon) = match &self.crs {
            Some(crs) => {
                let p = crs.from_wgs84(g)?;
                (
                    Some((p.e_m, p.n_m)),
                    p.h_datum_m,
                    p.lat_datum_rad,
                    p.lon_datum_rad,
                )
            }
            None => (None, g.h_m, g.lat_rad, g.lon_rad),
        };
        let (h_m, undulation_m) = match &self.height {
            HeightKind::Ellipsoidal => (h_datum, None),
            HeightKind::Orthometric(_) => {
                let n = self.undulation(lat, lon)?;
                (h_datum - n, Some(n))
            }
        };
        Ok(FramePoint {
            en_m,
            h_m,
            undulation_m,
        })
    }

    /// The lines (without `#`) that state the frame for an output's header.
    pub fn notes(&self) -> Vec<String> {
        let mut lines = Vec::new();
        match &self.crs {
            None => lines.push("input coordinates: WGS-84 geodetic or ECEF".to_string()),
            Some(c) => {
                lines.push(format!(
                    "input CRS: {} (PROJ.4: {}); {}",
                    c.name(),
                    c.proj_string(),
                    c.datum_note()
                ));
            }
        }
        lines.push(match &self.height {
            HeightKind::Ellipsoidal => match &self.crs {
                Some(_) => "input heights: ellipsoidal, on the CRS's datum".to_string(),
                None => "input heights: ellipsoidal (WGS-84)".to_string(),
            },
            HeightKind::Orthometric(Geoid::Constant { undulation_m }) => format!(
                "input heights: orthometric, h = H + N with a constant geoid undulation N = \
                 {undulation_m} m"
            ),
            HeightKind::Orthometric(Geoid::Grid { name, grid }) => {
                let (s, w, n, e) = grid.extent_deg();
                format!(
                    "input heights: orthometric, h = H + N with N interpolated bilinearly in \
                     the geoid grid {name} (GTX, lat {s} to {n} deg, lon {w} to {e} deg)"
                )
            }
        });
        lines
    }
}
