//! A session folder calibrated again offline, to the same numbers as the live run.
//!
//! When the daemon calibrates a stop it writes `stop-NNN.toml` ([`StopReplay`]) into the
//! session folder beside `pos.bin`, the `scan-NNN.rxp` recordings and its copy of the site
//! file: which scans, which bytes of `pos.bin` the live calibration read, the GPS weeks, the
//! live scene's time window and the settings. `onesite calibrate --session DIR`
//! ([`replay_session`]) reads the recordings with the daemon's frame gate
//! ([`FrameGate::first_frame`]), and each recording starts with the PPS packets that rebuild
//! the live clock model ([`crate::scan::replay`]), so the scene holds the same echoes with the
//! same GPS times; both then go through [`calibrate_recorded_stop`], the one function the
//! daemon calibrates with. The result equals the live one bit for bit.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use onesite_core::GpsTime;
use serde::{Deserialize, Serialize};

use super::fine::FineWindow;
use super::joint::MissedStop;
use super::pipeline::{CalibrateError, Calibration, CalibrationConfig, Calibrator, InvalidSetting};
use super::pos_input::{pos_records_own_week, PosInputError};
use super::provenance::{rxp_identity, InputFile, StreamDigest};
use super::scene::{Scene, SceneBufferConfig, SceneStats};
use super::scene_rxp::{read_scene_gated, FrameGate};
use super::site::{SiteError, SiteFile, SurveyedTarget};
use crate::scan::ScanConfig;
use crate::timetag::TimeLabel;

/// What the daemon records of a calibrated stop (`stop-NNN.toml` in the session folder).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopReplay {
    /// The stop's number (the acquisition core's stop id).
    pub stop: u32,
    /// Its recordings, file names in the session folder, in the order calibrated.
    pub scans: Vec<String>,
    /// The site file (with its survey CSV, if any), in the session folder.
    pub site: String,
    /// The POS recording, in the session folder.
    pub pos: String,
    /// The bytes of `pos` the live calibration decoded: `[first, end)`.
    pub pos_bytes: [u64; 2],
    /// The GPS week the POS records were timed with (POS Group 3).
    pub pos_week: Option<u32>,
    /// The GPS week to decode the recordings' PPS labels with: the live decoder's week
    /// shifted by its label unwrapping at the first replayed pulse.
    pub scanner_week: u32,
    /// Whether each recording's PPS replay rebuilds the live clock model exactly (false only
    /// after a long run of rejected pulses, see [`crate::scan::replay::MAX_REPLAY_BYTES`]).
    pub replay_complete: bool,
    /// GPS times of the first and last echo of the live scene, ns since the GPS epoch.
    pub window_ns: [i64; 2],
    /// Echoes without GPS time in the live scene.
    pub untimed_echoes: u64,
    /// The scene buffer's settings.
    pub buffer: SceneBufferConfig,
    /// The calibration's settings (site file and daemon configuration combined).
    pub calibration: CalibrationConfig,
    /// The fine windows of a coarse + fine stop, in scan order (their recordings follow the
    /// coarse panorama's in `scans`); empty for a single panorama.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<FineWindow>,
    /// Scanning time of the stop, from the first scan command to the last echo, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_scan_s: Option<f64>,
    /// The earlier stops of the session this stop closed, adjusted together with it (empty
    /// when a session is one stop).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earlier: Vec<EarlierStop>,
    /// The session's refused and abandoned stops (a session of several), listed in the
    /// calibration file's `[[stops]]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missed: Vec<MissedStop>,
}

/// An earlier stop of a session of several, as the session's last stop records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarlierStop {
    /// The stop's number.
    pub stop: u32,
    /// Its recordings: the panorama or coarse panorama, then its fine windows'.
    pub scans: Vec<String>,
    /// Its fine windows.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub windows: Vec<FineWindow>,
    /// GPS times of its first and last echo, ns since the GPS epoch.
    pub window_ns: [i64; 2],
    /// Its scanning time, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_scan_s: Option<f64>,
}

/// One normal path component: no folder, no `..`, not absolute (the daemon writes names such as
/// `scan-001.rxp`).
fn is_plain_name(name: &str) -> bool {
    let mut parts = Path::new(name).components();
    matches!(
        (parts.next(), parts.next()),
        (Some(std::path::Component::Normal(_)), None)
    )
}

/// Opens `path` if it is a regular file ([`crate::regular_file::open`]).
fn open_regular(path: &Path) -> Result<fs::File, SessionReplayError> {
    crate::regular_file::open(path).map_err(|source| SessionReplayError::Read {
        path: path.to_owned(),
        source,
    })
}

/// The bytes a stop's live calibration read of the POS recording `path`, and only those.
fn read_pos_range(path: &Path, [start, end]: [u64; 2]) -> Result<Vec<u8>, SessionReplayError> {
    match crate::regular_file::read_range(path, start, end) {
        Ok(Ok(bytes)) => Ok(bytes),
        Ok(Err(short)) => Err(SessionReplayError::PosTooShort {
            path: path.to_owned(),
            len: short.len,
            start,
            end,
        }),
        Err(source) => Err(SessionReplayError::Read {
            path: path.to_owned(),
            source,
        }),
    }
}

/// A recorded stop's scenes by role: the first the panorama or coarse panorama, the rest its
/// fine windows in order.
fn stop_scans<'a>(scenes: &'a [Scene], windows: &'a [FineWindow]) -> StopScans<'a> {
    match scenes.split_first() {
        Some((coarse, rest)) if !windows.is_empty() => StopScans::CoarseFine {
            coarse,
            windows: windows.iter().zip(rest).collect(),
        },
        _ => StopScans::Panorama(scenes.iter().collect()),
    }
}

/// The scenes of one stop, by their role.
#[derive(Debug)]
pub enum StopScans<'a> {
    /// One dense panorama (or several scenes calibrated as separate stops).
    Panorama(Vec<&'a Scene>),
    /// A coarse panorama and its fine windows.
    CoarseFine {
        /// The coarse panorama.
        coarse: &'a Scene,
        /// Each window with its scene, in scan order.
        windows: Vec<(&'a FineWindow, &'a Scene)>,
    },
}

/// Why a session could not be replayed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionReplayError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
    /// A stop file is not valid.
    #[error("{path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: toml::de::Error,
    },
    /// No stop file in the folder.
    #[error(
        "{dir} holds no stop-NNN.toml: no stop of this session was calibrated, or an older \
         daemon wrote it (give --scene, --pos and --site instead)"
    )]
    NoStops {
        /// The session folder.
        dir: PathBuf,
    },
    /// The site file is unusable.
    #[error(transparent)]
    Site(#[from] SiteError),
    /// A stop file names a file outside its session folder.
    #[error(
        "{path}: `{key}` names \"{name}\", which is not a file name in the session folder \
         (a stop file names its recordings, POS and site file by name alone)"
    )]
    OutsideSession {
        /// The stop file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// The name it gives.
        name: String,
    },
    /// A stop file's calibration settings are out of range.
    #[error("{path}: in [calibration], {source}")]
    Setting {
        /// The stop file.
        path: PathBuf,
        /// The setting.
        source: InvalidSetting,
    },
    /// The POS recording is shorter than what the live calibration read.
    #[error("{path} holds {len} bytes, the live calibration read bytes {start} to {end}")]
    PosTooShort {
        /// The POS recording.
        path: PathBuf,
        /// Its length, bytes.
        len: u64,
        /// First byte read live.
        start: u64,
        /// End of the bytes read live.
        end: u64,
    },
}

/// Why a recorded stop could not be calibrated.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum StopCalibrationError {
    /// The POS bytes could not be decoded.
    #[error("POS recording: {0}")]
    Pos(#[from] PosInputError),
    /// The calibration was refused or failed. The sentence names the stop by its number in
    /// the session ([`CalibrateError::naming_stops`]), not by its index in the adjustment.
    #[error("{}", error.naming_stops(stop_numbers))]
    Calibrate {
        /// The calibrator's error.
        error: CalibrateError,
        /// The session's number of each stop the calibrator held, by its index there.
        stop_numbers: Vec<u32>,
    },
}

impl StopReplay {
    /// `stop-001.toml` for stop 1.
    pub fn file_name(stop: u32) -> String {
        format!("stop-{stop:03}.toml")
    }

    /// The file's text: a comment line, then the TOML.
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        Ok(format!(
            "# written by the onesite daemon when it calibrated stop {}; \
             `onesite calibrate --session DIR` replays it\n{}",
            self.stop,
            toml::to_string(self)?
        ))
    }

    /// Reads a stop file.
    pub fn read(path: &Path) -> Result<Self, SessionReplayError> {
        let text = crate::regular_file::read_text(path, "stop record").map_err(|source| {
            SessionReplayError::Read {
                path: path.to_owned(),
                source,
            }
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses a stop file's text (`path` names it in errors) and checks it: every file it
    /// names is a plain name in the session folder, and its calibration settings are in range.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, SessionReplayError> {
        let record: Self = toml::from_str(text).map_err(|source| SessionReplayError::Parse {
            path: path.to_owned(),
            source,
        })?;
        let names = [("site", &record.site), ("pos", &record.pos)]
            .into_iter()
            .chain(record.scans.iter().map(|n| ("scans", n)))
            .chain(
                record
                    .earlier
                    .iter()
                    .flat_map(|e| e.scans.iter().map(|n| ("earlier.scans", n))),
            );
        for (key, name) in names {
            if !is_plain_name(name) {
                return Err(SessionReplayError::OutsideSession {
                    path: path.to_owned(),
                    key,
                    name: name.clone(),
                });
            }
        }
        record
            .calibration
            .check()
            .map_err(|source| SessionReplayError::Setting {
                path: path.to_owned(),
                source,
            })?;
        Ok(record)
    }

    /// The live scene's window.
    pub fn window(&self) -> (GpsTime, GpsTime) {
        (
            GpsTime::from_ns(self.window_ns[0]),
            GpsTime::from_ns(self.window_ns[1]),
        )
    }

    /// The decoder settings of the recordings.
    pub fn scan_config(&self) -> ScanConfig {
        ScanConfig {
            label: TimeLabel::GpsWeek {
                week: self.scanner_week,
            },
            ..ScanConfig::default()
        }
    }
}

/// Calibrates one stop from its scenes and the POS bytes: the daemon's calibration and
/// `onesite calibrate --session`'s, so that the two cannot diverge. `numbers`: the session's
/// number of each of `stops` (an error names its stop by it).
pub fn calibrate_recorded_stop(
    stops: &[StopScans<'_>],
    pos_bytes: &[u8],
    pos_week: Option<u32>,
    survey: Vec<SurveyedTarget>,
    config: CalibrationConfig,
    numbers: &[u32],
) -> Result<Calibration, StopCalibrationError> {
    let (records, pos_stats) = pos_records_own_week(pos_bytes, pos_week)?;
    let options = config.multi_stop_options();
    let mut calibrator = Calibrator::new(config, survey);
    // The session's number of each stop the calibrator holds (a panorama stop of several
    // scans is one calibrator stop a scan).
    let mut stop_numbers = Vec::with_capacity(stops.len());
    let refused = |error, stop_numbers: &Vec<u32>| StopCalibrationError::Calibrate {
        error,
        stop_numbers: stop_numbers.clone(),
    };
    for (k, scans) in stops.iter().enumerate() {
        let number = numbers.get(k).copied().unwrap_or(k as u32);
        match scans {
            StopScans::Panorama(scenes) => {
                for scene in scenes {
                    stop_numbers.push(number);
                    calibrator
                        .add_stop(scene, &records)
                        .map_err(|e| refused(e, &stop_numbers))?;
                }
            }
            StopScans::CoarseFine { coarse, windows } => {
                stop_numbers.push(number);
                calibrator
                    .add_stop_windows(coarse, windows, &records)
                    .map_err(|e| refused(e, &stop_numbers))?;
            }
        }
    }
    let mut calibration = calibrator
        .solve_session(&options)
        .map_err(|e| refused(e, &stop_numbers))?;
    calibration.pos_identity = pos_stats.system_version;
    Ok(calibration)
}

/// The POS bytes a session's calibration decoded, as `[[inputs.files]]` lists them.
pub fn pos_input(pos_name: &str, range: [u64; 2], bytes: &[u8]) -> InputFile {
    InputFile::of_bytes(
        &format!("pos (bytes {} to {} of {pos_name})", range[0], range[1]),
        pos_name,
        bytes,
    )
}

/// The site file's copy in the session folder and its survey CSV's (relative to it), hashed,
/// named by their paths in the folder.
pub fn site_inputs(dir: &Path, site: &str, survey_csv: Option<&Path>) -> Vec<InputFile> {
    let csv = survey_csv
        .filter(|p| p.is_relative())
        .map(|p| p.display().to_string());
    [("site", Some(site.to_owned())), ("survey csv (site)", csv)]
        .into_iter()
        .filter_map(|(role, name)| {
            let name = name?;
            match InputFile::read(role, &dir.join(&name)) {
                Ok(row) => Some(InputFile { path: name, ..row }),
                Err(e) => {
                    tracing::warn!(file = %name, error = %e, "cannot hash an input");
                    None
                }
            }
        })
        .collect()
}

/// The role of a stop's recording in `[[inputs.files]]`: its panorama or coarse panorama, or
/// the fine window of a target.
pub fn scene_role(stop: usize, window: Option<&FineWindow>) -> String {
    match window {
        None => format!("scene {stop}"),
        Some(w) => format!("scene {stop} fine window {}", w.target),
    }
}

/// The recordings of the stops of `record` (its earlier stops first) with the digests taken as
/// they were read (`digests`, in the same order), and each stop's scanner identity (its first
/// recording's `header`).
fn recorded_inputs(
    record: &StopReplay,
    digests: &[Vec<StreamDigest>],
) -> (Vec<InputFile>, Vec<Option<String>>) {
    let stops = record
        .earlier
        .iter()
        .map(|e| (&e.scans, &e.windows))
        .chain([(&record.scans, &record.windows)]);
    let mut files = Vec::new();
    let mut scanners = Vec::new();
    for (k, ((scans, windows), digests)) in stops.zip(digests).enumerate() {
        for (j, (name, digest)) in scans.iter().zip(digests).enumerate() {
            let window = j.checked_sub(1).and_then(|w| windows.get(w));
            files.push(InputFile::of_digest(
                &scene_role(k, window),
                Path::new(name),
                digest,
            ));
        }
        scanners.push(digests.first().and_then(|d| rxp_identity(&d.head)));
    }
    (files, scanners)
}

/// One stop of a session, calibrated again.
#[derive(Debug)]
pub struct ReplayedStop {
    /// What the daemon recorded.
    pub record: StopReplay,
    /// The site's name.
    pub site_name: String,
    /// The site file's `[tolerances]` (the defaults when it has none).
    pub tolerances: super::provenance::Tolerances,
    /// The statistics of each scene read.
    pub scenes: Vec<SceneStats>,
    /// Packets of the recordings that could not be decoded.
    pub decode_errors: u64,
    /// Whether the scenes' time window is the live one.
    pub window_matches: bool,
    /// The calibration, or why not.
    pub result: Result<Calibration, StopCalibrationError>,
}

/// The stop files of a session folder, by stop number.
pub fn stop_files(dir: &Path) -> Result<Vec<PathBuf>, SessionReplayError> {
    let read_err = |source| SessionReplayError::Read {
        path: dir.to_owned(),
        source,
    };
    let mut found = Vec::new();
    for entry in fs::read_dir(dir).map_err(read_err)? {
        let name = entry.map_err(read_err)?.file_name();
        let name = name.to_string_lossy();
        let number = name
            .strip_prefix("stop-")
            .and_then(|n| n.strip_suffix(".toml"))
            .and_then(|n| n.parse::<u32>().ok());
        if let Some(n) = number {
            found.push((n, dir.join(&*name)));
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Calibrates every recorded stop of the session folder `dir` again, in stop order, each as
/// the daemon did. `progress(file, bytes read)` follows the reading of each recording.
pub fn replay_session(
    dir: &Path,
    mut progress: impl FnMut(&Path, u64),
) -> Result<Vec<ReplayedStop>, SessionReplayError> {
    let files = stop_files(dir)?;
    if files.is_empty() {
        return Err(SessionReplayError::NoStops {
            dir: dir.to_owned(),
        });
    }
    let mut out = Vec::with_capacity(files.len());
    for file in files {
        let record = StopReplay::read(&file)?;
        let site_path = dir.join(&record.site);
        let site = SiteFile::read(&site_path)?;
        let survey = site.surveyed_targets(&site_path)?;
        let pos_path = dir.join(&record.pos);
        let pos_bytes = read_pos_range(&pos_path, record.pos_bytes)?;
        let pos = pos_bytes.as_slice();
        let mut decode_errors = 0;
        // Each stop's recordings' digests, taken as they are read (earlier stops first).
        let mut digests: Vec<Vec<StreamDigest>> = Vec::with_capacity(record.earlier.len() + 1);
        let mut read_scenes = |names: &[String]| -> Result<Vec<Scene>, SessionReplayError> {
            let mut scenes = Vec::with_capacity(names.len());
            let mut stop_digests = Vec::with_capacity(names.len());
            for scan in names {
                let path = dir.join(scan);
                let input = open_regular(&path)?;
                let read = read_scene_gated(
                    input,
                    record.scan_config(),
                    record.buffer,
                    FrameGate::first_frame(),
                    |n| progress(&path, n),
                )
                .map_err(|source| SessionReplayError::Read {
                    path: path.clone(),
                    source,
                })?;
                decode_errors += read.decode_errors;
                scenes.push(read.scene);
                stop_digests.push(read.digest);
            }
            digests.push(stop_digests);
            Ok(scenes)
        };
        let mut earlier = Vec::with_capacity(record.earlier.len());
        for e in &record.earlier {
            earlier.push((read_scenes(&e.scans)?, &e.windows));
        }
        let scenes = read_scenes(&record.scans)?;
        let window = (
            scenes.iter().filter_map(|s| s.stats.first_time).min(),
            scenes.iter().filter_map(|s| s.stats.last_time).max(),
        );
        let live = record.window();
        let window_matches = window == (Some(live.0), Some(live.1));
        let mut all: Vec<StopScans<'_>> = earlier
            .iter()
            .map(|(scenes, windows)| stop_scans(scenes, windows))
            .collect();
        all.push(stop_scans(&scenes, &record.windows));
        let stop_scan_s = record
            .earlier
            .iter()
            .filter_map(|e| e.stop_scan_s)
            .chain(record.stop_scan_s)
            .reduce(f64::max);
        let numbers: Vec<u32> = record
            .earlier
            .iter()
            .map(|e| e.stop)
            .chain([record.stop])
            .collect();
        let result = calibrate_recorded_stop(
            &all,
            pos,
            record.pos_week,
            survey,
            record.calibration,
            &numbers,
        )
        .map(|mut c| {
            c.stop_scan_s = stop_scan_s;
            c.list_missed_stops(&numbers, &record.missed);
            let (mut files, scanners) = recorded_inputs(&record, &digests);
            files.push(pos_input(&record.pos, record.pos_bytes, pos));
            files.extend(site_inputs(dir, &record.site, site.survey_csv.as_deref()));
            c.inputs = files;
            c.scanner_identity = scanners;
            c
        });
        drop(all);
        out.push(ReplayedStop {
            site_name: site.name.clone(),
            tolerances: site.tolerances.unwrap_or_default(),
            scenes: scenes.into_iter().map(|s| s.stats).collect(),
            decode_errors,
            window_matches,
            result,
            record,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    type SetName = fn(&mut StopReplay, String);
    type SetSetting = fn(&mut CalibrationConfig);

    fn record() -> StopReplay {
        StopReplay {
            stop: 2,
            scans: vec!["scan-002.rxp".into(), "scan-003.rxp".into()],
            site: "site.toml".into(),
            pos: "pos.bin".into(),
            pos_bytes: [0, 100],
            pos_week: Some(2400),
            scanner_week: 2400,
            replay_complete: true,
            window_ns: [1, 2],
            untimed_echoes: 0,
            buffer: SceneBufferConfig::default(),
            calibration: CalibrationConfig::default(),
            windows: Vec::new(),
            stop_scan_s: None,
            earlier: vec![EarlierStop {
                stop: 1,
                scans: vec!["scan-001.rxp".into()],
                windows: Vec::new(),
                window_ns: [0, 1],
                stop_scan_s: None,
            }],
            missed: Vec::new(),
        }
    }

    fn parse(r: &StopReplay) -> Result<StopReplay, SessionReplayError> {
        StopReplay::from_toml_str(&r.to_toml().unwrap(), Path::new("stop-002.toml"))
    }

    #[test]
    fn a_record_the_daemon_writes_reads_back_unchanged() {
        assert_eq!(parse(&record()).unwrap(), record());
    }

    #[test]
    fn a_record_naming_a_file_outside_its_session_folder_is_refused() {
        let bad = ["../pos.bin", "/dev/zero", "sub/scan.rxp", "", ".", ".."];
        for name in bad {
            let cases: [(&str, SetName); 4] = [
                ("pos", |r, n| r.pos = n),
                ("site", |r, n| r.site = n),
                ("scans", |r, n| r.scans[1] = n),
                ("earlier.scans", |r, n| r.earlier[0].scans[0] = n),
            ];
            for (key, set) in cases {
                let mut r = record();
                set(&mut r, name.to_owned());
                match parse(&r) {
                    Err(SessionReplayError::OutsideSession {
                        key: k, name: n, ..
                    }) => {
                        assert_eq!((k, n.as_str()), (key, name));
                    }
                    other => panic!("{key} = {name:?}: {other:?}"),
                }
            }
        }
        let e = {
            let mut r = record();
            r.pos = "/dev/zero".into();
            parse(&r).unwrap_err().to_string()
        };
        assert!(
            e.starts_with("stop-002.toml: `pos` names \"/dev/zero\", which is not a file name"),
            "{e}"
        );
    }

    #[test]
    fn a_record_with_settings_out_of_range_is_refused_with_the_key() {
        let cases: [(&str, SetSetting); 7] = [
            ("match_tolerance_m", |c| c.match_tolerance_m = f64::NAN),
            ("outlier_alpha", |c| c.outlier_alpha = 1.5),
            ("max_unlocked_fraction", |c| c.max_unlocked_fraction = -0.1),
            ("extract.cluster_tolerance_m", |c| {
                c.extract.cluster_tolerance_m = 0.0
            }),
            ("extract.max_roundness", |c| {
                c.extract.max_roundness = f64::INFINITY
            }),
            ("min_matches", |c| c.min_matches = 0),
            ("datum.max_sigma_m", |c| c.datum.max_sigma_m = -1.0),
        ];
        for (key, set) in cases {
            let mut r = record();
            set(&mut r.calibration);
            match parse(&r) {
                Err(SessionReplayError::Setting { source, .. }) => assert_eq!(source.key, key),
                other => panic!("{key}: {other:?}"),
            }
        }
        let mut r = record();
        r.calibration.outlier_alpha = 1.5;
        assert_eq!(
            parse(&r).unwrap_err().to_string(),
            "stop-002.toml: in [calibration], `outlier_alpha` is 1.5: it must lie between 0 and 1"
        );
    }

    #[test]
    fn a_folder_or_a_device_in_the_session_is_not_read() {
        let dir = tempfile::tempdir().unwrap();
        for path in [dir.path(), Path::new("/dev/zero")] {
            match read_pos_range(path, [0, 1]) {
                Err(SessionReplayError::Read { path: p, source }) => {
                    assert_eq!(p, path);
                    assert_eq!(source.kind(), io::ErrorKind::InvalidInput);
                }
                other => panic!("{}: {other:?}", path.display()),
            }
        }
        let file = dir.path().join("pos.bin");
        fs::write(&file, b"abc").unwrap();
        assert_eq!(read_pos_range(&file, [1, 3]).unwrap(), b"bc");
        let e = read_pos_range(&file, [1, 4]).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{} holds 3 bytes, the live calibration read bytes 1 to 4",
                file.display()
            )
        );
    }

    #[test]
    fn a_record_with_a_duplicate_or_unknown_key_or_of_another_kind_is_refused_with_its_line() {
        let text = record().to_toml().unwrap();
        let p = Path::new("stop-002.toml");
        let dup = text.replacen("stop = 2\n", "stop = 2\nstop = 3\n", 1);
        assert_ne!(dup, text);
        let unknown = text.replacen("stop = 2\n", "stop = 2\nstop_number = 2\n", 1);
        let site = include_str!("../../config/sites/example-depot.toml");
        for (case, bad, says) in [
            ("duplicate", dup.as_str(), "duplicate key"),
            ("unknown", unknown.as_str(), "unknown field `stop_number`"),
            ("a site file", site, "unknown field `name`"),
            ("binary", "\u{1}\u{2}RXP", "TOML parse error"),
        ] {
            match StopReplay::from_toml_str(bad, p) {
                Err(e @ SessionReplayError::Parse { .. }) => {
                    let e = e.to_string();
                    assert!(e.starts_with("stop-002.toml: "), "{case}: {e}");
                    assert!(e.contains(says), "{case}: {e}");
                    assert!(e.contains("line "), "{case}: {e}");
                }
                other => panic!("{case}: {other:?}"),
            }
        }
        // Not UTF-8: refused by the reader, naming the file.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("stop-002.toml");
        fs::write(&file, b"stop = 2\nsite = \"s\xe9.toml\"\n").unwrap();
        let e = StopReplay::read(&file).unwrap_err();
        assert!(matches!(e, SessionReplayError::Read { .. }), "{e:?}");
        assert!(e.to_string().contains(&file.display().to_string()), "{e}");
    }
}
