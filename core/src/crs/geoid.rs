//! Geoid undulation `N` (geoid above the ellipsoid, m), constant or from a grid in the GTX
//! format (NOAA VDatum / PROJ): a 40-byte big-endian header of f64 lower-left latitude and
//! longitude, f64 latitude and longitude spacing (deg), i32 rows and columns, then
//! `rows * columns` big-endian f32 values, row by row from the south, west to east in a row.
//! The value -88.8888 marks a missing node.
//!
//! Hand-written: the format is 40 bytes of header and a float array, and no maintained crate
//! reads it on its own (proj4rs reads only horizontal-shift grids).

use super::CrsError;

/// Missing-node value of GTX files.
const GTX_NULL: f32 = -88.8888;
/// Header length, bytes.
const GTX_HEADER: usize = 40;
/// Grids larger than this many nodes are refused (a global 1' grid has 233 million).
const MAX_NODES: usize = 250_000_000;

/// A geoid grid read from a GTX file.
#[derive(Clone, Debug, PartialEq)]
pub struct GeoidGrid {
    lat0_deg: f64,
    lon0_deg: f64,
    dlat_deg: f64,
    dlon_deg: f64,
    rows: usize,
    cols: usize,
    values_m: Vec<f32>,
}

fn be_f64(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_be_bytes(a)
}

fn be_i32(b: &[u8], at: usize) -> i32 {
    let mut a = [0u8; 4];
    a.copy_from_slice(&b[at..at + 4]);
    i32::from_be_bytes(a)
}

impl GeoidGrid {
    /// The largest GTX file accepted, bytes: the header and the largest grid's nodes (a reader
    /// checks a file's size against it before reading it).
    pub const MAX_GTX_BYTES: u64 = (GTX_HEADER + 4 * MAX_NODES) as u64;

    /// Parses a GTX file's bytes.
    pub fn from_gtx(bytes: &[u8]) -> Result<Self, CrsError> {
        let bad = |message: String| CrsError::BadGeoidGrid { message };
        if bytes.len() < GTX_HEADER {
            return Err(bad(format!(
                "{} bytes, shorter than the {GTX_HEADER}-byte header",
                bytes.len()
            )));
        }
        let (lat0, lon0) = (be_f64(bytes, 0), be_f64(bytes, 8));
        let (dlat, dlon) = (be_f64(bytes, 16), be_f64(bytes, 24));
        let (rows, cols) = (be_i32(bytes, 32), be_i32(bytes, 36));
        let usable =
            [lat0, lon0, dlat, dlon].iter().all(|v| v.is_finite()) && dlat > 0.0 && dlon > 0.0;
        if !usable {
            return Err(bad(format!(
                "header origin ({lat0}, {lon0}) deg or spacing ({dlat}, {dlon}) deg is not usable"
            )));
        }
        if rows < 2 || cols < 2 {
            return Err(bad(format!(
                "{rows} rows and {cols} columns: at least 2 of each are needed"
            )));
        }
        let (rows, cols) = (rows as usize, cols as usize);
        let nodes = rows.checked_mul(cols).filter(|&n| n <= MAX_NODES);
        let expected = nodes.map(|n| GTX_HEADER + 4 * n);
        if expected != Some(bytes.len()) {
            return Err(bad(format!(
                "{rows} rows x {cols} columns need {} bytes, the file has {}",
                expected.map_or_else(|| "too many".to_string(), |n| n.to_string()),
                bytes.len()
            )));
        }
        let values_m = bytes[GTX_HEADER..]
            .chunks_exact(4)
            .map(|c| f32::from_be_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok(Self {
            lat0_deg: lat0,
            lon0_deg: lon0,
            dlat_deg: dlat,
            dlon_deg: dlon,
            rows,
            cols,
            values_m,
        })
    }

    /// The GTX bytes of a grid (the inverse of [`GeoidGrid::from_gtx`]; for tests and tools).
    pub fn to_gtx(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(GTX_HEADER + 4 * self.values_m.len());
        for v in [self.lat0_deg, self.lon0_deg, self.dlat_deg, self.dlon_deg] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.extend_from_slice(&(self.rows as i32).to_be_bytes());
        b.extend_from_slice(&(self.cols as i32).to_be_bytes());
        for v in &self.values_m {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b
    }

    /// A grid from its nodes, `values_m[row * cols + col]` with row 0 the southernmost.
    pub fn new(
        lower_left_deg: (f64, f64),
        spacing_deg: (f64, f64),
        rows: usize,
        cols: usize,
        values_m: Vec<f32>,
    ) -> Result<Self, CrsError> {
        let g = Self {
            lat0_deg: lower_left_deg.0,
            lon0_deg: lower_left_deg.1,
            dlat_deg: spacing_deg.0,
            dlon_deg: spacing_deg.1,
            rows,
            cols,
            values_m,
        };
        // One validation path: through the bytes.
        Self::from_gtx(&g.to_gtx())
    }

    /// The extent, deg: (south, west, north, east).
    pub fn extent_deg(&self) -> (f64, f64, f64, f64) {
        (
            self.lat0_deg,
            self.lon0_deg,
            self.lat0_deg + self.dlat_deg * (self.rows - 1) as f64,
            self.lon0_deg + self.dlon_deg * (self.cols - 1) as f64,
        )
    }

    /// Bilinear interpolation of the undulation at a latitude and longitude (deg), m.
    pub fn undulation_m(&self, lat_deg: f64, lon_deg: f64) -> Result<f64, CrsError> {
        let outside = || {
            let (s, w, n, e) = self.extent_deg();
            CrsError::OutsideGeoidGrid {
                lat_deg,
                lon_deg,
                extent: format!("lat {s} to {n} deg, lon {w} to {e} deg"),
            }
        };
        if !(lat_deg.is_finite() && lon_deg.is_finite()) {
            return Err(outside());
        }
        let y = (lat_deg - self.lat0_deg) / self.dlat_deg;
        // Longitudes are taken modulo 360 deg from the grid's western edge.
        let x = (lon_deg - self.lon0_deg).rem_euclid(360.0) / self.dlon_deg;
        let (ymax, xmax) = ((self.rows - 1) as f64, (self.cols - 1) as f64);
        const EDGE: f64 = 1e-9;
        if !(-EDGE..=ymax + EDGE).contains(&y) || !(-EDGE..=xmax + EDGE).contains(&x) {
            return Err(outside());
        }
        let (y, x) = (y.clamp(0.0, ymax), x.clamp(0.0, xmax));
        let (i, j) = (
            (y.floor() as usize).min(self.rows - 2),
            (x.floor() as usize).min(self.cols - 2),
        );
        let (fy, fx) = (y - i as f64, x - j as f64);
        let node = |r: usize, c: usize| self.values_m[r * self.cols + c];
        let corners = [
            node(i, j),
            node(i, j + 1),
            node(i + 1, j),
            node(i + 1, j + 1),
        ];
        if corners.iter().any(|&v| v == GTX_NULL || !v.is_finite()) {
            return Err(CrsError::GeoidGridGap { lat_deg, lon_deg });
        }
        let [v00, v01, v10, v11] = corners.map(f64::from);
        Ok((1.0 - fy) * ((1.0 - fx) * v00 + fx * v01) + fy * ((1.0 - fx) * v10 + fx * v11))
    }
}

/// Where the undulation comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Geoid {
    /// One value for the whole site, m.
    Constant {
        /// `N`, m.
        undulation_m: f64,
    },
    /// A grid file.
    Grid {
        /// The file name as given (for the output's notes).
        name: String,
        /// The grid.
        grid: GeoidGrid,
    },
}

impl Geoid {
    /// The undulation at a latitude and longitude (deg), m.
    pub fn undulation_m(&self, lat_deg: f64, lon_deg: f64) -> Result<f64, CrsError> {
        match self {
            Self::Constant { undulation_m } => Ok(*undulation_m),
            Self::Grid { grid, .. } => grid.undulation_m(lat_deg, lon_deg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid whose values are a bilinear function of latitude and longitude, which the
    /// interpolation must reproduce exactly anywhere.
    fn plane() -> (GeoidGrid, impl Fn(f64, f64) -> f64) {
        let f = |lat: f64, lon: f64| 30.0 + 0.5 * lat - 0.25 * lon + 0.01 * lat * lon;
        let (lat0, lon0, d) = (40.0, 10.0, 0.25);
        let (rows, cols) = (9, 13);
        let mut v = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                v.push(f(lat0 + d * r as f64, lon0 + d * c as f64) as f32);
            }
        }
        (
            GeoidGrid::new((lat0, lon0), (d, d), rows, cols, v).unwrap(),
            f,
        )
    }

    #[test]
    fn bilinear_reproduces_a_bilinear_field_and_the_nodes() {
        let (g, f) = plane();
        for (lat, lon) in [(40.0, 10.0), (42.0, 13.0), (41.13, 11.77), (40.01, 12.99)] {
            let n = g.undulation_m(lat, lon).unwrap();
            // f32 storage: 1e-5 m.
            assert!((n - f(lat, lon)).abs() < 1e-5, "{lat} {lon}: {n}");
        }
        // Longitude modulo 360.
        let a = g.undulation_m(41.0, 11.0).unwrap();
        assert_eq!(a, g.undulation_m(41.0, 371.0).unwrap());
        assert_eq!(a, g.undulation_m(41.0, -349.0).unwrap());
    }

    #[test]
    fn outside_gaps_and_bad_files_are_refused() {
        let (g, _) = plane();
        let e = g.undulation_m(39.9, 11.0).unwrap_err().to_string();
        assert!(
            e.starts_with("lat 39.9 deg, lon 11 deg is outside the geoid grid"),
            "{e}"
        );
        assert!(g.undulation_m(41.0, 13.01).is_err());
        let mut bytes = g.to_gtx();
        assert_eq!(GeoidGrid::from_gtx(&bytes).unwrap(), g);
        // Node (row 0, col 0) missing.
        bytes[40..44].copy_from_slice(&GTX_NULL.to_be_bytes());
        let holed = GeoidGrid::from_gtx(&bytes).unwrap();
        assert!(matches!(
            holed.undulation_m(40.1, 10.1),
            Err(CrsError::GeoidGridGap { .. })
        ));
        assert!(holed.undulation_m(41.0, 12.0).is_ok());
        let e = GeoidGrid::from_gtx(&bytes[..bytes.len() - 1]).unwrap_err();
        assert!(
            e.to_string()
                .contains("9 rows x 13 columns need 508 bytes, the file has 507"),
            "{e}"
        );
        assert!(GeoidGrid::from_gtx(&bytes[..39]).is_err());
    }

    #[test]
    fn nan_nodes_are_gaps_and_bad_headers_are_refused_before_the_nodes_are_read() {
        let (g, _) = plane();
        let mut bytes = g.to_gtx();
        bytes[40..44].copy_from_slice(&f32::NAN.to_be_bytes());
        let holed = GeoidGrid::from_gtx(&bytes).unwrap();
        assert!(matches!(
            holed.undulation_m(40.1, 10.1),
            Err(CrsError::GeoidGridGap { .. })
        ));
        // A NaN origin, an infinite spacing, a zero spacing.
        for (at, v) in [(0, f64::NAN), (16, f64::INFINITY), (24, 0.0)] {
            let mut b = g.to_gtx();
            b[at..at + 8].copy_from_slice(&v.to_be_bytes());
            let e = GeoidGrid::from_gtx(&b).unwrap_err().to_string();
            assert!(e.contains("is not usable"), "{at}: {e}");
        }
        // A header declaring more nodes than any grid has, on a short file.
        let mut b = g.to_gtx();
        b[32..36].copy_from_slice(&i32::MAX.to_be_bytes());
        b[36..40].copy_from_slice(&i32::MAX.to_be_bytes());
        let e = GeoidGrid::from_gtx(&b).unwrap_err().to_string();
        assert!(e.contains("need too many bytes"), "{e}");
        b[32..36].copy_from_slice(&(-3i32).to_be_bytes());
        let e = GeoidGrid::from_gtx(&b).unwrap_err().to_string();
        assert!(e.contains("at least 2 of each"), "{e}");
    }
}
