//! `comzmp`: the command-line program. Raw arguments -> validated configuration -> library calls ->
//! output and exit code (0 success, 2 bad input or failure, broken pipe treated as success).

mod batch_cmd;
mod convert_cmd;
mod cop_cmd;
mod identify_cmd;
mod import_cmd;
mod inspect_cmd;
mod live_cmd;
mod params;
mod portrait_cmd;
mod process_cmd;
mod recordings;
mod region_cmd;
mod report_cmd;
mod simulate_cmd;
mod sway_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// comzmp identifies how a person controls lateral standing balance with the COM-ZMP model and a
/// saturated piecewise-linear ZMP controller (Kaneta, Murai, Sugihara).
#[derive(Debug, Parser)]
#[command(name = "comzmp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job on embedded defaults: simulate the paper's second experiment (128 trials, both
    /// COM-height conditions), process, identify and write an HTML report; prints truth beside the
    /// identified values.
    #[command(after_help = report_cmd::DEMO_EXAMPLES)]
    Demo(report_cmd::DemoArgs),
    /// The exact stable region of a controller: kind, share of the capture strip, boundary; or
    /// classify states from a CSV file.
    #[command(after_help = region_cmd::EXAMPLES)]
    Region(region_cmd::RegionArgs),
    /// Draw a phase portrait (paper Fig. 2 style) as SVG or PNG, optionally with measured loci.
    #[command(after_help = portrait_cmd::EXAMPLES)]
    Portrait(portrait_cmd::PortraitArgs),
    /// What a recording holds: format, rates, points, analog channels with units, events, force
    /// plates with corners, origin and load, and warnings.
    #[command(after_help = inspect_cmd::INSPECT_EXAMPLES)]
    Inspect(inspect_cmd::InspectArgs),
    /// Per-plate force and COP and the net COP (lab frame, SI) of a C3D file, as CSV.
    #[command(after_help = cop_cmd::COP_EXAMPLES)]
    Cop(cop_cmd::CopArgs),
    /// Session manifests from a public data set's own metadata (one per subject).
    #[command(after_help = import_cmd::EXAMPLES)]
    Import(import_cmd::ImportArgs),
    /// Many sessions: each processed, identified and its quiet trials measured into its own
    /// folder, and one long table (batch.csv); finished sessions are skipped on a rerun.
    #[command(after_help = batch_cmd::EXAMPLES)]
    Batch(batch_cmd::BatchArgs),
    /// Standard sway measures of a recording's COP: per axis and in the plane, the 95 %
    /// prediction ellipse, Welch spectra (F50, F95, centroid, dispersion).
    #[command(after_help = sway_cmd::EXAMPLES)]
    Sway(sway_cmd::SwayArgs),
    /// Convert a C3D file to CSV, OpenSim .trc/.mot, or an Intel float C3D.
    #[command(after_help = convert_cmd::CONVERT_EXAMPLES)]
    Convert(convert_cmd::ConvertArgs),
    /// Simulate a lab session with known truth: C3D trials, session.toml and truth.json.
    #[command(after_help = simulate_cmd::EXAMPLES)]
    Simulate(simulate_cmd::SimulateArgs),
    /// Process a session of recordings into COM/ZMP state trajectories (one CSV per trial).
    #[command(after_help = process_cmd::EXAMPLES)]
    Process(process_cmd::ProcessArgs),
    /// Identify the controller of each condition of a session (paper Tables II and III), with
    /// bootstrap intervals and residual diagnostics.
    #[command(after_help = identify_cmd::EXAMPLES)]
    Identify(identify_cmd::IdentifyArgs),
    /// Process and identify a session and write a self-contained HTML report with figures.
    #[command(after_help = report_cmd::REPORT_EXAMPLES)]
    Report(report_cmd::ReportArgs),
    /// Process, identify and report a session in one go (CSV, JSON, HTML and figures in one folder).
    #[command(after_help = report_cmd::RUN_EXAMPLES)]
    Run(report_cmd::RunArgs),
    /// The realtime display (paper Fig. 7): a web server with the subject view (COM, support,
    /// reference, COM height) and the experimenter view (live phase plane, stable region, trials,
    /// the controller estimate converging), fed by the simulator, a recording or UDP.
    #[command(after_help = live_cmd::EXAMPLES)]
    Live(live_cmd::LiveArgs),
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The error and its causes, each cause once: a message that already quotes its cause (`cannot
/// read: No such file or directory`) is not followed by it again.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.is_empty() {
            text = c;
        } else if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    comzmp_io::printable(&text).into_owned()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // An interrupt ends the process before destructors run: remove the outputs' temporary files
    // first (the live server handles Ctrl-C itself and writes nothing).
    if !matches!(cli.command, Command::Live(_)) {
        let _ = ctrlc::set_handler(|| {
            comzmp_io::atomic::remove_in_flight();
            std::process::exit(130);
        });
    }
    let result = match cli.command {
        Command::Region(a) => region_cmd::run(&a),
        Command::Portrait(a) => portrait_cmd::run(&a),
        Command::Inspect(a) => inspect_cmd::inspect(&a),
        Command::Cop(a) => cop_cmd::cop(&a),
        Command::Sway(a) => sway_cmd::run(&a),
        Command::Batch(a) => batch_cmd::run(&a),
        Command::Import(a) => import_cmd::run(&a),
        Command::Convert(a) => convert_cmd::convert(&a),
        Command::Simulate(a) => simulate_cmd::run(&a),
        Command::Process(a) => process_cmd::run(&a),
        Command::Identify(a) => identify_cmd::run(&a),
        Command::Demo(a) => report_cmd::demo(&a),
        Command::Report(a) => report_cmd::report(&a),
        Command::Run(a) => report_cmd::run(&a),
        Command::Live(a) => live_cmd::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<identify_cmd::StrictFailure>().is_some() => {
            eprintln!("comzmp: {}", error_text(&e));
            ExitCode::from(3)
        }
        Err(e) => {
            eprintln!("comzmp: error: {}", error_text(&e));
            ExitCode::from(2)
        }
    }
}
