//! `onesite status`: prints the last status line of a running (or finished) daemon, read from
//! its session folder's `status.json`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use crate::daemon::config::Config;
use crate::daemon::status::Status;

/// Arguments of `onesite status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// A session folder (contains `status.json`).
    #[arg(long, conflicts_with = "config")]
    pub session: Option<PathBuf>,
    /// The daemon's configuration: the newest session below its output folder is shown.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the status as JSON instead of one line.
    #[arg(long)]
    pub json: bool,
    /// Keep showing the status: refreshed in place on a terminal (one fact a line, the POS
    /// states by name, the state's age, the scan's progress), a new line or JSON object per
    /// change on a pipe; until interrupted.
    #[arg(long)]
    pub watch: bool,
    /// Refresh period of `--watch`, s.
    #[arg(long, default_value_t = 1.0)]
    pub interval_s: f64,
}

/// Runs `onesite status`.
pub fn run(args: StatusArgs) -> anyhow::Result<ExitCode> {
    let folder = match (&args.session, &args.config) {
        (Some(s), _) => s.clone(),
        (None, Some(c)) => {
            crate::sniff::expect_file(
                c,
                &[crate::sniff::FileKind::Toml],
                "a configuration file (TOML)",
            )?;
            let config = Config::load(c)?;
            newest_session(&config.output.folder)?
        }
        (None, None) => anyhow::bail!("give --session DIR or --config FILE"),
    };
    let path = folder.join("status.json");
    if args.watch {
        return watch(&path, &args);
    }
    let status = read_status(&path)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&status)?);
    } else {
        println!("{status}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Reads and parses `status.json`.
fn read_status(path: &Path) -> anyhow::Result<Status> {
    if path.exists() {
        crate::sniff::expect_file(
            path,
            &[crate::sniff::FileKind::JsonLines],
            "a status file (JSON)",
        )?;
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("no status in {} (is the daemon running?)", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a onesite status file", path.display()))
}

/// `--watch`: the status again every `interval_s`, in place on a terminal.
fn watch(path: &Path, args: &StatusArgs) -> anyhow::Result<ExitCode> {
    use std::io::{IsTerminal, Write};
    if !args.interval_s.is_finite() {
        anyhow::bail!(
            "--interval-s {} is not a number of seconds",
            args.interval_s
        );
    }
    let interval = std::time::Duration::from_secs_f64(args.interval_s.clamp(0.05, 3600.0));
    let terminal = std::io::stdout().is_terminal();
    let mut last: Option<Status> = None;
    loop {
        // A status replaced between two reads (one rename) is read whole next time.
        let status = match read_status(path) {
            Ok(s) => s,
            Err(e) if last.is_some() => {
                tracing::debug!(error = %e, "status not readable this time");
                std::thread::sleep(interval);
                continue;
            }
            Err(e) => return Err(e),
        };
        let mut out = std::io::stdout().lock();
        if terminal {
            // Home, clear the screen, then the view.
            write!(out, "\x1b[H\x1b[2J{}", status.watch_view())?;
        } else if last.as_ref() != Some(&status) {
            if args.json {
                writeln!(out, "{}", serde_json::to_string(&status)?)?;
            } else {
                writeln!(out, "{status}")?;
            }
        }
        out.flush()?;
        drop(out);
        last = Some(status);
        std::thread::sleep(interval);
    }
}

/// The most recently modified sub-folder holding a `status.json`.
fn newest_session(output: &Path) -> anyhow::Result<PathBuf> {
    let entries = std::fs::read_dir(output)
        .with_context(|| format!("cannot read the output folder {}", output.display()))?;
    let mut best: Option<(std::time::SystemTime, PathBuf)> = None;
    for entry in entries.flatten() {
        let status = entry.path().join("status.json");
        if let Ok(meta) = std::fs::metadata(&status) {
            let modified = meta.modified().unwrap_or(std::time::UNIX_EPOCH);
            if best.as_ref().is_none_or(|(t, _)| modified > *t) {
                best = Some((modified, entry.path()));
            }
        }
    }
    best.map(|(_, p)| p)
        .with_context(|| format!("no session with a status.json below {}", output.display()))
}
