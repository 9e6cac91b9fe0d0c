//! The command line: one module per subcommand, each with its clap arguments and its `run`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod calibrate;
pub mod decode_poslv;
pub mod decode_rxp;
#[cfg(feature = "demo")]
pub mod demo;
pub mod fit;
pub mod georef;
pub mod progress;
pub mod report;
pub mod residual_table;
pub mod run_daemon;
#[cfg(feature = "demo")]
pub mod soak;
pub mod status;
pub mod survey;

/// onesite: acquisition daemon and one-site calibration for a VZ-400 + POS LV vehicle.
#[derive(Debug, Parser)]
#[command(name = "onesite", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Decode a recording of one of the wire formats to JSON lines.
    #[command(subcommand)]
    Decode(DecodeCommand),
    /// Reduce total-station observations of the targets to ECEF and geodetic coordinates.
    Survey(survey::SurveyArgs),
    /// Fit a rigid transformation between two corresponding point sets.
    Fit(fit::FitArgs),
    /// Re-run the one-site calibration offline from recorded captures.
    Calibrate(calibrate::CalibrateArgs),
    /// Georeference every echo of recorded scans into a LAS/LAZ cloud.
    Georef(georef::GeorefArgs),
    /// Write a calibration file's report: one self-contained HTML page.
    Report(report::ReportArgs),
    /// Run the acquisition daemon on the vehicle.
    Run(run_daemon::RunArgs),
    /// Print the last status of a running daemon from its session folder.
    Status(status::StatusArgs),
    /// The whole pipeline against the simulators on loopback, ending in a calibration file.
    #[cfg(feature = "demo")]
    Demo(demo::DemoArgs),
    /// Many calibration stops in one daemon run against the simulators, with random faults,
    /// and the reliability checks.
    #[cfg(feature = "demo")]
    Soak(soak::SoakArgs),
}

/// `onesite decode ...`
#[derive(Debug, Subcommand)]
pub enum DecodeCommand {
    /// Decode a POS LV recording (raw TCP bytes or a pcap file) to JSON lines.
    Poslv(decode_poslv::DecodePoslvArgs),
    /// Decode an RXP stream or file to JSON lines of echoes or packets.
    Rxp(decode_rxp::DecodeRxpArgs),
}

/// Parses the command line, runs the subcommand and turns an error into one clear sentence
/// on stderr and a non-zero exit status.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Decode(DecodeCommand::Poslv(args)) => decode_poslv::run(args),
        Command::Decode(DecodeCommand::Rxp(args)) => decode_rxp::run(args),
        Command::Survey(args) => survey::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Georef(args) => georef::run(args),
        Command::Report(args) => report::run(args),
        Command::Run(args) => run_daemon::run(args),
        Command::Status(args) => status::run(args),
        #[cfg(feature = "demo")]
        Command::Demo(args) => demo::run(args),
        #[cfg(feature = "demo")]
        Command::Soak(args) => soak::run(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("onesite: {err:#}");
            ExitCode::from(1)
        }
    }
}
