//! `onesite georef`: a georeferenced LAS/LAZ cloud from recorded scans, the POS recording and a
//! calibration file ([`crate::georef`]).
//!
//! Echoes: every echo with a GPS time by default (the cloud is the whole scene, not only the
//! targets the calibration's threshold keeps); `--threshold-db X` keeps those whose reflectance
//! is at least X dB. With `--session DIR` each calibrated stop's recordings are read as the
//! daemon's scene (its frame scan only, [`FrameGate::first_frame`]) with the stop's scanner
//! week and the POS bytes and week of its `stop-NNN.toml`; with `--scene` every echo of each
//! file, timed with the week of POS Group 3 (or `--week`). Point source id: the stop number
//! (session) or the `--scene` index (0-based).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};

use crate::calib::file::CalibrationFile;
use crate::calib::pos_input::pos_records_from_bytes;
use crate::calib::scene_rxp::FrameGate;
use crate::calib::session_replay::{stop_files, StopReplay};
use crate::georef::cloud::compressed_by_extension;
use crate::georef::stream::{georef_stream, GeorefSink, GeorefStats};
use crate::georef::trajectory::DEFAULT_MAX_GAP_S;
use crate::georef::{CloudHeader, CloudWriter, Mounting, OutputCrs, Trajectory};
use crate::regular_file::MAX_POS_BYTES;
use crate::scan::ScanConfig;
use crate::timetag::TimeLabel;

/// Arguments of `onesite georef`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["session", "scenes"])))]
pub struct GeorefArgs {
    /// A session folder written by the daemon: the recordings of every calibrated stop
    /// (`stop-NNN.toml`), each with the POS bytes its calibration read.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenes", "pos", "week"])]
    pub session: Option<PathBuf>,
    /// A recorded scan (`.rxp`); repeat for several.
    #[arg(long = "scene", value_name = "SCAN.rxp", requires = "pos")]
    pub scenes: Vec<PathBuf>,
    /// The POS LV recording covering the scans (raw `$GRP` stream).
    #[arg(long, value_name = "POS.bin")]
    pub pos: Option<PathBuf>,
    /// The calibration file whose mounting (lever arm, boresight) is applied.
    #[arg(long, value_name = "CAL.toml")]
    pub calibration: PathBuf,
    /// The cloud to write: `.laz` (compressed) or `.las`.
    #[arg(short, long, value_name = "CLOUD.laz", default_value = "cloud.laz")]
    pub output: PathBuf,
    /// The cloud's coordinate system: `EPSG:4978` (ECEF, the default) or a projected grid's
    /// EPSG code (z is then the ellipsoidal height on the grid's datum).
    #[arg(long, value_name = "EPSG:N", default_value = "EPSG:4978")]
    pub crs: String,
    /// Keep only echoes whose reflectance is at least this, dB (default: every echo).
    #[arg(long, value_name = "X")]
    pub threshold_db: Option<f32>,
    /// GPS week of the scans (default: from POS Group 3 in the POS recording).
    #[arg(long)]
    pub week: Option<u32>,
    /// Largest gap between two POS navigation records interpolated across, s.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_MAX_GAP_S)]
    pub max_gap_s: f64,
}

/// One stream to georeference.
struct Job {
    scan: PathBuf,
    config: ScanConfig,
    gate: FrameGate,
    source_id: u16,
    /// Index into the trajectories.
    trajectory: usize,
}

/// Runs `onesite georef`.
pub fn run(args: GeorefArgs) -> anyhow::Result<ExitCode> {
    let Some(compressed) = compressed_by_extension(&args.output) else {
        bail!(
            "{}: give an output file ending in .laz or .las",
            args.output.display()
        );
    };
    check_inputs(&args)?;
    if let Some(dir) = &args.session {
        if stop_files(dir)?.is_empty() {
            bail!(
                "{} holds no stop-NNN.toml: no stop of this session was calibrated (give --scene and --pos instead)",
                dir.display()
            );
        }
    }
    let crs = OutputCrs::parse(&args.crs)?;
    let file = CalibrationFile::read(&args.calibration)?;
    let mounting =
        Mounting::from_file(&file).with_context(|| format!("{}", args.calibration.display()))?;
    if !args.max_gap_s.is_finite() || args.max_gap_s <= 0.0 {
        bail!(
            "--max-gap-s {} is not a positive number of seconds",
            args.max_gap_s
        );
    }
    let (mut trajectories, jobs) = match &args.session {
        Some(dir) => session_jobs(dir, args.max_gap_s)?,
        None => scene_jobs(&args)?,
    };

    // Offset: the first pose, in the output CRS, rounded to 1 km.
    let first = crs
        .of_ecef(&trajectories[0].first_position_e_m())
        .context("the first POS position in the output CRS")?;
    let header = CloudHeader {
        crs: crs.clone(),
        offset_m: first.map(|v| (v / 1000.0).round() * 1000.0),
        created: Some({
            let now = time::OffsetDateTime::now_utc();
            (now.year(), u32::from(now.ordinal()))
        }),
        system_identifier: "onesite georef".to_string(),
    };
    let partial = partial_path(&args.output);
    let result = write_cloud(
        &partial,
        &header,
        compressed,
        &mut trajectories,
        &jobs,
        &mounting,
        &crs,
        args.threshold_db,
    );
    let total = match result {
        Ok(t) => t,
        Err(e) => {
            let _ = std::fs::remove_file(&partial);
            return Err(e);
        }
    };
    if total.written == 0 {
        let _ = std::fs::remove_file(&partial);
        bail!(
            "no echo could be georeferenced ({} echoes: {} below the threshold, {} without GPS \
             time, {} outside the POS records): no cloud written",
            total.echoes,
            total.below_threshold,
            total.untimed,
            total.outside_trajectory
        );
    }
    std::fs::rename(&partial, &args.output).with_context(|| {
        format!(
            "renaming {} to {}",
            partial.display(),
            args.output.display()
        )
    })?;
    println!(
        "written: {} points to {} ({}, LAS 1.4 point format 6{})",
        total.written,
        args.output.display(),
        crs.describe(),
        if compressed { ", LAZ" } else { "" }
    );
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn write_cloud(
    path: &Path,
    header: &CloudHeader,
    compressed: bool,
    trajectories: &mut [Trajectory],
    jobs: &[Job],
    mounting: &Mounting,
    crs: &OutputCrs,
    threshold_db: Option<f32>,
) -> anyhow::Result<GeorefStats> {
    let mut cloud = CloudWriter::create(path, header, compressed)?;
    let mut total = GeorefStats::default();
    for job in jobs {
        let input = crate::regular_file::open(&job.scan)
            .with_context(|| format!("opening {}", job.scan.display()))?;
        let len = input.metadata().map(|m| m.len()).unwrap_or(0);
        let bar = super::progress::FileProgress::new(&job.scan, len, true);
        let mut sink = GeorefSink {
            mounting: *mounting,
            trajectory: &mut trajectories[job.trajectory],
            crs,
            cloud: &mut cloud,
            min_reflectance_db: threshold_db,
            source_id: job.source_id,
            gate: job.gate,
            stats: GeorefStats::default(),
            failed: None,
        };
        let stats = georef_stream(input, job.config, &mut sink, |n| bar.set(n))
            .with_context(|| format!("{}", job.scan.display()))?;
        bar.finish();
        eprintln!("{}: {}", job.scan.display(), stats_line(&stats));
        total.add(&stats);
    }
    cloud
        .finish()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(total)
}

/// `cloud.laz` is written as `cloud.laz.partial` and renamed when complete.
fn partial_path(output: &Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    output.with_file_name(name)
}

fn stats_line(s: &GeorefStats) -> String {
    let mut line = format!("{} echoes, {} points written", s.echoes, s.written);
    for (n, what) in [
        (s.below_threshold, "below the threshold"),
        (s.untimed, "without GPS time"),
        (s.outside_trajectory, "outside the POS records"),
        (s.projection_failed, "outside the projection"),
        (s.holdover, "written with a GPS time in holdover"),
        (s.decode_errors, "packets could not be decoded"),
        (
            s.returns_clamped,
            "written with their return number clamped to LAS's 15",
        ),
    ] {
        if n > 0 {
            line.push_str(&format!(", {n} {what}"));
        }
    }
    line
}

fn scene_jobs(args: &GeorefArgs) -> anyhow::Result<(Vec<Trajectory>, Vec<Job>)> {
    let Some(pos_path) = &args.pos else {
        bail!("give --pos POS.bin with --scene (or --session DIR)");
    };
    let bytes = crate::regular_file::read(pos_path, MAX_POS_BYTES, "POS recording")
        .with_context(|| format!("reading {}", pos_path.display()))?;
    let (pos, stats) = pos_records_from_bytes(&bytes, args.week)
        .with_context(|| format!("{}", pos_path.display()))?;
    drop(bytes);
    let trajectory = Trajectory::from_nav(&pos.nav, args.max_gap_s)
        .with_context(|| format!("{}", pos_path.display()))?;
    let week = stats.week.unwrap_or_default();
    let config = ScanConfig {
        label: TimeLabel::GpsWeek { week },
        ..ScanConfig::default()
    };
    let jobs = args
        .scenes
        .iter()
        .enumerate()
        .map(|(i, scan)| Job {
            scan: scan.clone(),
            config,
            gate: FrameGate::every_echo(),
            source_id: u16::try_from(i).unwrap_or(u16::MAX),
            trajectory: 0,
        })
        .collect();
    Ok((vec![trajectory], jobs))
}

fn session_jobs(dir: &Path, max_gap_s: f64) -> anyhow::Result<(Vec<Trajectory>, Vec<Job>)> {
    let files = stop_files(dir)?;
    let mut trajectories = Vec::new();
    let mut jobs = Vec::new();
    for file in files {
        let record = StopReplay::read(&file)?;
        let pos_path = dir.join(&record.pos);
        let [start, end] = record.pos_bytes;
        let range = crate::regular_file::read_range(&pos_path, start, end)
            .with_context(|| format!("reading {}", pos_path.display()))?;
        let range = match range {
            Ok(range) => range,
            Err(short) => bail!(
                "{} holds {} bytes, stop {} read bytes {start} to {end}",
                pos_path.display(),
                short.len,
                record.stop
            ),
        };
        let (pos, _) = crate::calib::pos_input::pos_records_own_week(&range, record.pos_week)
            .with_context(|| format!("{}, stop {}", pos_path.display(), record.stop))?;
        drop(range);
        let trajectory = Trajectory::from_nav(&pos.nav, max_gap_s)
            .with_context(|| format!("{}, stop {}", pos_path.display(), record.stop))?;
        trajectories.push(trajectory);
        // A session of several stops: the last stop's record holds the earlier ones, whose
        // POS records lie in the same bytes.
        let stops = record
            .earlier
            .iter()
            .map(|e| (e.stop, &e.scans))
            .chain([(record.stop, &record.scans)]);
        for (stop, scans) in stops {
            for scan in scans {
                jobs.push(Job {
                    scan: dir.join(scan),
                    config: record.scan_config(),
                    gate: FrameGate::first_frame(),
                    source_id: u16::try_from(stop).unwrap_or(u16::MAX),
                    trajectory: trajectories.len() - 1,
                });
            }
        }
    }
    Ok((trajectories, jobs))
}

/// Checks that every input is the kind of file its option takes, and names what it is
/// otherwise.
fn check_inputs(args: &GeorefArgs) -> anyhow::Result<()> {
    use crate::sniff::{expect_file, sniff_file, FileKind};
    if let Some(pos) = &args.pos {
        if let (Ok(FileKind::RxpStream), Some(scene)) = (sniff_file(pos), args.scenes.first()) {
            if let Ok(FileKind::PoslvStream) = sniff_file(scene) {
                bail!(
                    "--scene and --pos are swapped: {} is a POS LV recording and {} an RXP stream",
                    scene.display(),
                    pos.display()
                );
            }
        }
        expect_file(pos, &[FileKind::PoslvStream], "a POS LV recording")?;
    }
    for scene in &args.scenes {
        expect_file(scene, &[FileKind::RxpStream], "an RXP stream")?;
    }
    expect_file(
        &args.calibration,
        &[FileKind::Toml],
        "a calibration file (TOML)",
    )?;
    Ok(())
}
