//! Files of the total-station survey: the station file (TOML, [`station`]), the observations
//! (CSV, [`observations`], or Leica GSI-8/GSI-16, [`gsi`]), coordinate files (CSV,
//! [`coords`]), the frame keys they share (`crs`, heights, geoid: [`frame`]) and the reduced
//! targets (CSV, [`targets`]); the mathematics is `onesite_core::survey` and
//! `onesite_core::crs`.
//!
//! Several setups: the station file holds one `[[setup]]` table per instrument setup. A setup's
//! observations come from its own `obs = "file.csv"` (relative to the station file), or from
//! files given on the command line whose rows name the setup in a `setup` column; with a single
//! setup the `setup` column may be left out.

pub mod coords;
pub mod frame;
pub mod gsi;
pub mod observations;
pub mod station;
pub mod targets;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use onesite_core::crs::{CrsError, InputFrame};
use onesite_core::survey::{reduction_notes, Distance, SurveyError};

pub use coords::{parse_coordinate_csv, CoordinateFile, CoordinateRow};
pub use gsi::{is_gsi, parse_gsi};
pub use observations::{parse_observations_csv, ObservationRow};
pub use station::{parse_station_file, parse_station_toml, StationFile, StationSetup};
pub use targets::{format_targets_csv, parse_targets_csv, SurveyedTarget};

/// An error in the survey files, naming the file, the line and the field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SurveyFileError {
    /// A file could not be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The station file is not valid TOML or does not match the schema.
    #[error("{}:{line}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// Line, 1-based (0 if unknown).
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// A setup's definition is inconsistent.
    #[error("{}:{line}: setup `{setup}`, field `{field}`: {message}", path.display())]
    Setup {
        /// The station file.
        path: PathBuf,
        /// Line of the setup's table.
        line: usize,
        /// Setup name.
        setup: String,
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A setup's value is out of range (the core's check).
    #[error("{}:{line}: setup `{setup}`", path.display())]
    SetupValue {
        /// The station file.
        path: PathBuf,
        /// Line of the setup's table.
        line: usize,
        /// Setup name.
        setup: String,
        /// The core's error, naming the field and value.
        #[source]
        source: SurveyError,
    },
    /// The header row of a CSV file is wrong.
    #[error("{}:{line}: header, column `{field}`: {message}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// Line of the header.
        line: usize,
        /// The column concerned.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A CSV row has a bad field.
    #[error("{}:{line}: field `{field}`, value `{value}`: {message}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// Line, 1-based.
        line: usize,
        /// The column (empty when the whole row is wrong).
        field: String,
        /// The text found.
        value: String,
        /// What is wrong.
        message: String,
    },
    /// A CSV row or file that is wrong as a whole (field count, encoding, no setup to assign).
    #[error("{}:{line}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Line, 1-based (0 if unknown).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// An observation that cannot be reduced (the core's check).
    #[error("{}:{line}: target `{id}`", path.display())]
    Reduction {
        /// The file.
        path: PathBuf,
        /// Line, 1-based.
        line: usize,
        /// Target id.
        id: String,
        /// The core's error, naming the field and value.
        #[source]
        source: SurveyError,
    },
    /// A target observed twice.
    #[error(
        "{}:{line}: target `{id}` was already observed at {}:{first_line}; keep one \
         observation per target or rename one",
        path.display(), first_path.display()
    )]
    DuplicateTarget {
        /// The file of the second observation.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// Target id.
        id: String,
        /// The file of the first observation.
        first_path: PathBuf,
        /// Its line.
        first_line: usize,
    },
    /// A point that cannot be taken to or from the file's frame (grid, geoid).
    #[error("{}:{line}: point `{id}`", path.display())]
    Point {
        /// The file.
        path: PathBuf,
        /// Line, 1-based.
        line: usize,
        /// Point id.
        id: String,
        /// The core's error.
        #[source]
        source: CrsError,
    },
    /// A malformed word of a Leica GSI file.
    #[error("{}:{line}: word {word} `{text}`: {message}", path.display())]
    GsiWord {
        /// The file.
        path: PathBuf,
        /// Line (block), 1-based.
        line: usize,
        /// Position of the word in the block, 1-based.
        word: usize,
        /// The word as found.
        text: String,
        /// What is wrong.
        message: String,
    },
    /// No observation at all.
    #[error("no observations: give --obs files or `obs` keys in the station file {}", station.display())]
    NoObservations {
        /// The station file.
        station: PathBuf,
    },
}

/// 1-based line of a byte offset in `text`.
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

pub(crate) fn read(path: &Path) -> Result<String, SurveyFileError> {
    crate::regular_file::read_text(path, "survey file").map_err(|source| SurveyFileError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// A survey read from its files: the setups and every observation row, each row assigned to
/// its setup.
#[derive(Debug, Clone)]
pub struct SurveyInput {
    /// The station file.
    pub station_path: PathBuf,
    /// The setups, in file order.
    pub setups: Vec<StationSetup>,
    /// The frame of the station file's points, in which the targets are written back too.
    pub frame: InputFrame,
    /// Every observation file read, in order.
    pub obs_paths: Vec<PathBuf>,
    /// The rows, in reading order; `setup` is always `Some` here.
    pub rows: Vec<ObservationRow>,
}

/// Reads the station file, the setups' own `obs` files, then `extra_obs`, and assigns every
/// row to a setup.
pub fn load(station: &Path, extra_obs: &[PathBuf]) -> Result<SurveyInput, SurveyFileError> {
    let StationFile { setups, frame, .. } = parse_station_file(&read(station)?, station)?;
    let mut rows = Vec::new();
    let mut obs_paths = Vec::new();
    for s in &setups {
        let Some(path) = &s.obs else { continue };
        for mut row in parse_observation_file(&read(path)?, path)? {
            match &row.setup {
                Some(name) if name != s.setup.name() => {
                    return Err(row_error(
                        &row,
                        "setup",
                        name,
                        &format!("this file is the `obs` of setup `{}`", s.setup.name()),
                    ))
                }
                _ => row.setup = Some(s.setup.name().to_string()),
            }
            rows.push(row);
        }
        obs_paths.push(path.clone());
    }
    for path in extra_obs {
        for mut row in parse_observation_file(&read(path)?, path)? {
            match &row.setup {
                Some(name) => {
                    if !setups.iter().any(|s| s.setup.name() == name) {
                        let known: Vec<&str> = setups.iter().map(|s| s.setup.name()).collect();
                        let msg =
                            format!("no such setup in the station file ({})", known.join(", "));
                        return Err(row_error(&row, "setup", name, &msg));
                    }
                }
                None if setups.len() == 1 => row.setup = Some(setups[0].setup.name().to_string()),
                None => {
                    return Err(SurveyFileError::Malformed {
                        path: row.path.clone(),
                        line: row.line,
                        message: format!(
                            "the file has no `setup` column but the station file has {} \
                             setups, so each row must name its setup",
                            setups.len()
                        ),
                    })
                }
            }
            rows.push(row);
        }
        obs_paths.push(path.clone());
    }
    if rows.is_empty() {
        return Err(SurveyFileError::NoObservations {
            station: station.to_path_buf(),
        });
    }
    Ok(SurveyInput {
        station_path: station.to_path_buf(),
        setups,
        frame,
        obs_paths,
        rows,
    })
}

/// An observation file: Leica GSI when it is one ([`is_gsi`]), else the CSV.
pub fn parse_observation_file(
    text: &str,
    path: &Path,
) -> Result<Vec<ObservationRow>, SurveyFileError> {
    if is_gsi(text, path) {
        parse_gsi(text, path)
    } else {
        parse_observations_csv(text, path)
    }
}

fn row_error(row: &ObservationRow, field: &str, value: &str, message: &str) -> SurveyFileError {
    SurveyFileError::Row {
        path: row.path.clone(),
        line: row.line,
        field: field.to_string(),
        value: value.to_string(),
        message: message.to_string(),
    }
}

/// Reduces every row of a loaded survey; fails on the first bad row or repeated target id.
pub fn reduce(input: &SurveyInput) -> Result<Vec<SurveyedTarget>, SurveyFileError> {
    let mut seen: HashMap<&str, &ObservationRow> = HashMap::new();
    let mut out = Vec::with_capacity(input.rows.len());
    for row in &input.rows {
        let name = row.setup.as_deref().unwrap_or("");
        let Some(s) = input.setups.iter().find(|s| s.setup.name() == name) else {
            return Err(row_error(
                row,
                "setup",
                name,
                "no such setup in the station file",
            ));
        };
        if let Some(first) = seen.insert(&row.id, row) {
            return Err(SurveyFileError::DuplicateTarget {
                path: row.path.clone(),
                line: row.line,
                id: row.id.clone(),
                first_path: first.path.clone(),
                first_line: first.line,
            });
        }
        let ecef =
            s.setup
                .reduce(&row.observation)
                .map_err(|source| SurveyFileError::Reduction {
                    path: row.path.clone(),
                    line: row.line,
                    id: row.id.clone(),
                    source,
                })?;
        let geodetic = ecef.to_geodetic();
        let frame = if input.frame.is_wgs84() {
            None
        } else {
            Some(input.frame.frame_point_of(&geodetic).map_err(|source| {
                SurveyFileError::Point {
                    path: row.path.clone(),
                    line: row.line,
                    id: row.id.clone(),
                    source,
                }
            })?)
        };
        out.push(SurveyedTarget {
            id: row.id.clone(),
            setup: name.to_string(),
            ecef,
            geodetic,
            frame,
        });
    }
    Ok(out)
}

/// The `#` header lines of the output: inputs, columns, the reduction and its approximations.
pub fn header_notes(input: &SurveyInput) -> Vec<String> {
    let horizontal = input
        .rows
        .iter()
        .any(|r| matches!(r.observation.distance, Distance::HorizontalM(_)));
    let setups: Vec<_> = input.setups.iter().map(|s| s.setup.clone()).collect();
    let obs: Vec<String> = input
        .obs_paths
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut lines = vec![
        "onesite survey: targets reduced from total-station observations".to_string(),
        format!("station file: {}", input.station_path.display()),
        format!("observations: {}", obs.join(", ")),
    ];
    lines.extend(input.frame.notes());
    lines.push(targets::columns_note(&input.frame));
    lines.extend(reduction_notes(&setups, horizontal));
    lines
}
