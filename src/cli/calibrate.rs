//! `onesite calibrate`: the one-site calibration from recorded captures, through the same
//! library path as the daemon ([`crate::calib::Calibrator`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};

use crate::calib::pos_input::pos_records_from_bytes;
use crate::calib::provenance::StreamDigest;
use crate::calib::scene_rxp::{read_scene, read_scene_file};
use crate::calib::session_replay::replay_session;
use crate::calib::{
    read_survey_csv, CalibrationConfig, Calibrator, SceneBufferConfig, SceneStats, SiteFile,
    SurveyedTarget,
};
use crate::extract::Threshold;
use crate::regular_file::MAX_POS_BYTES;
use crate::scan::ranges::RangePlan;
use crate::scan::ScanConfig;
use crate::timetag::TimeLabel;

/// Exit status of a refused calibration (moving, unaligned, unlocked, too few targets...).
pub const EXIT_REFUSED: u8 = 2;

/// Arguments of `onesite calibrate`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("control").required(true).args(["targets", "site", "session"])))]
pub struct CalibrateArgs {
    /// A session folder written by the daemon: every calibrated stop again, from its
    /// recordings, `pos.bin` and the site file, as the daemon did (same numbers).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenes", "pos", "threshold_db", "amplitude", "week"])]
    pub session: Option<PathBuf>,
    /// A recorded 3D scan of one stop (`.rxp`); repeat for several stops.
    #[arg(
        long = "scene",
        required_unless_present = "session",
        value_name = "STOP.rxp"
    )]
    pub scenes: Vec<PathBuf>,
    /// The POS LV recording covering the scans (raw `$GRP` stream).
    #[arg(long, value_name = "POS.bin", required_unless_present = "session")]
    pub pos: Option<PathBuf>,
    /// Surveyed targets as written by `onesite survey` (`id,x_m,y_m,z_m,lat_deg,lon_deg,h_m`), or
    /// a coordinate export `id,e_m,n_m,h_m` with `# crs = "EPSG:..."` (and `# height = ...`)
    /// lines.
    #[arg(long, value_name = "TARGETS.csv")]
    pub targets: Option<PathBuf>,
    /// A site file (targets, target radius, limits).
    #[arg(long, value_name = "SITE.toml")]
    pub site: Option<PathBuf>,
    /// Where to write the calibration file (a previous one goes to `history/` beside it).
    #[arg(short, long, default_value = "calibration.toml")]
    pub output: PathBuf,
    /// Echo threshold, dB (overrides the site file).
    #[arg(long, value_name = "X")]
    pub threshold_db: Option<f32>,
    /// Apply the threshold to the amplitude instead of the reflectance.
    #[arg(long)]
    pub amplitude: bool,
    /// Target radius, m, when no site file gives it.
    #[arg(long, default_value_t = 0.05)]
    pub target_radius_m: f64,
    /// GPS week of the scenes (default: from POS Group 3 in the POS recording).
    #[arg(long)]
    pub week: Option<u32>,
    /// Most echoes above the threshold kept per scene.
    #[arg(long, default_value_t = 2_000_000)]
    pub max_points: usize,
    /// Threads that decode each `--scene` at once, each its own byte range, with the result of
    /// one decoder (0: one per CPU; 1: one decoder). While a scene is read, each range keeps
    /// up to `--max-points` echoes. A `--session` replay reads its recordings with one
    /// decoder.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub threads: usize,
    /// Creation time written into the file (RFC 3339; default: now).
    #[arg(long)]
    pub created: Option<String>,
    /// Also write the calibration report (HTML) here, as `onesite report` would.
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

/// Runs `onesite calibrate`.
pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if let Some(dir) = &args.session {
        return run_session(dir, &args);
    }
    let Some(pos_path) = &args.pos else {
        bail!("give --pos POS.bin (or --session DIR)");
    };
    check_inputs(&args, pos_path)?;
    let (site_name, survey, mut config) = load_control(&args)?;
    if let Some(db) = args.threshold_db {
        config.extract.threshold = if args.amplitude {
            Threshold::Amplitude { min_db: db }
        } else {
            Threshold::Reflectance { min_db: db }
        };
    } else if args.amplitude {
        config.extract.threshold = Threshold::Amplitude {
            min_db: config.extract.threshold.min_db(),
        };
    }

    let pos_bytes = crate::regular_file::read(pos_path, MAX_POS_BYTES, "POS recording")
        .with_context(|| format!("reading {}", pos_path.display()))?;
    let (pos, pos_stats) = pos_records_from_bytes(&pos_bytes, args.week)
        .with_context(|| format!("{}", pos_path.display()))?;
    let week = pos_stats.week.unwrap_or_default();
    eprintln!(
        "POS: {} navigation, {} performance, {} time-sync records (GPS week {week}; {} bad frames)",
        pos.nav.len(),
        pos.performance.len(),
        pos.time_sync.len(),
        pos_stats.bad_frames
    );

    let scan = ScanConfig {
        label: TimeLabel::GpsWeek { week },
        ..ScanConfig::default()
    };
    let buffer = SceneBufferConfig {
        threshold: config.extract.threshold,
        max_kept_points: args.max_points,
    };
    let mut calibrator = Calibrator::new(config, survey);
    let mut scene_digests = Vec::with_capacity(args.scenes.len());
    for (i, path) in args.scenes.iter().enumerate() {
        let (scene, digest) = read_one_scene(path, scan, buffer, args.threads)?;
        scene_digests.push(digest);
        eprintln!("stop {i}: {}: {}", path.display(), scene_line(&scene.stats));
        if let Err(e) = calibrator.add_stop(&scene, &pos) {
            eprintln!("onesite calibrate: refused: {e}");
            return Ok(ExitCode::from(EXIT_REFUSED));
        }
    }
    let calibration = match calibrator.solve() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("onesite calibrate: refused: {e}");
            return Ok(ExitCode::from(EXIT_REFUSED));
        }
    };
    let created = created_time(&args)?;
    let mut file = calibration.to_file(&created, &site_name);
    super::report::record_inputs(
        &mut file,
        &super::report::CalibrateInputs {
            scenes: &args.scenes,
            scene_digests: &scene_digests,
            pos: pos_path,
            targets: args.targets.as_deref(),
            site: args.site.as_deref(),
            pos_identity: pos_stats.system_version.as_deref(),
        },
    )?;
    let previous = file
        .write_atomic(&args.output)
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(html) = &args.report {
        super::report::write_report(&args.output, &file, html, None)?;
        println!("report written: {}", html.display());
    }
    print!("{}", calibration.summary());
    print!(
        "{}",
        super::residual_table::format(
            "targets (residual = surveyed - fitted, in v):",
            &super::residual_table::calibration_rows(&calibration)
        )
    );
    println!("written: {}", args.output.display());
    if let Some(p) = previous {
        println!("previous calibration kept as {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// One line on a scene: echoes, kept, untimed, not PPS-locked.
fn scene_line(s: &SceneStats) -> String {
    format!(
        "{} echoes, {} above the threshold, {} without GPS time, {:.4} % without a PPS-locked GPS time",
        s.echoes_seen,
        s.echoes_kept,
        s.echoes_untimed,
        100.0 * s.unlocked_fraction()
    )
}

fn created_time(args: &CalibrateArgs) -> anyhow::Result<String> {
    Ok(match &args.created {
        Some(c) => c.clone(),
        None => time::OffsetDateTime::now_utc()
            .format(&time::format_description::well_known::Rfc3339)
            .context("formatting the creation time")?,
    })
}

/// `onesite calibrate --session DIR`: every stop the daemon calibrated, again, each written to
/// the output in stop order as the daemon wrote them (earlier ones go to `history/`).
fn run_session(dir: &Path, args: &CalibrateArgs) -> anyhow::Result<ExitCode> {
    let created = created_time(args)?;
    let mut bar: Option<(PathBuf, super::progress::FileProgress)> = None;
    let stops = replay_session(dir, |path, n| {
        if bar.as_ref().is_none_or(|(p, _)| p != path) {
            if let Some((_, old)) = bar.take() {
                old.finish();
            }
            bar = Some((
                path.to_owned(),
                super::progress::FileProgress::of_file(path, true),
            ));
        }
        if let Some((_, b)) = &bar {
            b.set(n);
        }
    })?;
    if let Some((_, b)) = bar {
        b.finish();
    }
    let mut written = 0;
    for stop in &stops {
        let r = &stop.record;
        for (scan, stats) in r.scans.iter().zip(&stop.scenes) {
            eprintln!("stop {}: {scan}: {}", r.stop, scene_line(stats));
        }
        if stop.decode_errors > 0 {
            eprintln!(
                "stop {}: {} packets could not be decoded",
                r.stop, stop.decode_errors
            );
        }
        if !stop.window_matches {
            eprintln!(
                "stop {}: the scene's time window differs from the live one{}",
                r.stop,
                if r.replay_complete {
                    ""
                } else {
                    " (the recording's PPS replay is incomplete)"
                }
            );
        }
        let calibration = match &stop.result {
            Ok(c) => c,
            Err(e) => {
                eprintln!("onesite calibrate: stop {}: refused: {e}", r.stop);
                continue;
            }
        };
        let mut file = calibration.to_file(&created, &stop.site_name);
        file.tolerances = Some(stop.tolerances);
        let previous = file
            .write_atomic(&args.output)
            .with_context(|| format!("writing {}", args.output.display()))?;
        println!("stop {}:", r.stop);
        print!("{}", calibration.summary());
        println!("written: {}", args.output.display());
        if let Some(p) = previous {
            println!("previous calibration kept as {}", p.display());
        }
        written += 1;
    }
    Ok(if written > 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_REFUSED)
    })
}

/// The site name, surveyed targets and settings from `--site` or `--targets`.
fn load_control(
    args: &CalibrateArgs,
) -> anyhow::Result<(String, Vec<SurveyedTarget>, CalibrationConfig)> {
    match (&args.site, &args.targets) {
        (Some(site_path), _) => {
            let site = SiteFile::read(site_path)?;
            let mut survey = site.surveyed_targets(site_path)?;
            if let Some(csv) = &args.targets {
                survey = read_survey_csv(csv, site.survey_sigma_m)?;
            }
            let config = CalibrationConfig {
                extract: site.extract_config(),
                stop: site.stop,
                ..CalibrationConfig::default()
            };
            Ok((site.name.clone(), survey, config))
        }
        (None, Some(csv)) => {
            let survey = read_survey_csv(csv, crate::calib::site::DEFAULT_SURVEY_SIGMA_M)?;
            let mut config = CalibrationConfig::default();
            config.extract.target_radius_m = args.target_radius_m;
            let name = csv
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok((name, survey, config))
        }
        (None, None) => bail!("give --targets TARGETS.csv or --site SITE.toml"),
    }
}

/// Reads one scene with a progress bar on stderr when it is a terminal; also its size, hash
/// and first bytes, taken as it was read.
fn read_one_scene(
    path: &Path,
    scan: ScanConfig,
    buffer: SceneBufferConfig,
    threads: usize,
) -> anyhow::Result<(crate::calib::Scene, StreamDigest)> {
    let file =
        crate::regular_file::open(path).with_context(|| format!("opening {}", path.display()))?;
    let bar = super::progress::FileProgress::of_file(path, true);
    // A regular file is decoded in byte ranges on every CPU.
    let plan = RangePlan::with_threads(threads);
    let len = file
        .metadata()
        .map_or(None, |m| m.is_file().then_some(m.len()));
    let read = match len {
        Some(len) if plan.ranges > 1 => {
            read_scene_file(&file, len, scan, buffer, &plan, |n| bar.set(n))
        }
        _ => read_scene(file, scan, buffer, |n| bar.set(n)),
    }
    .with_context(|| format!("reading {}", path.display()))?;
    bar.finish();
    if read.decode_errors > 0 {
        eprintln!(
            "{}: {} packets could not be decoded",
            path.display(),
            read.decode_errors
        );
    }
    Ok((read.scene, read.digest))
}

/// Checks that every input is the kind of file its option takes, and names what it is
/// otherwise (`--scene` and `--pos` swapped, a pcap given as `--pos`...).
fn check_inputs(args: &CalibrateArgs, pos: &std::path::Path) -> anyhow::Result<()> {
    use crate::sniff::{expect_file, sniff_file, FileKind};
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
    for scene in &args.scenes {
        expect_file(scene, &[FileKind::RxpStream], "an RXP stream")?;
    }
    if let Some(site) = &args.site {
        expect_file(site, &[FileKind::Toml], "a site file (TOML)")?;
    }
    if let Some(targets) = &args.targets {
        expect_file(targets, &[FileKind::Csv], "a targets file (CSV)")?;
    }
    Ok(())
}
