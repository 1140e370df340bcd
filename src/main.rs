//! The `mush` command line: parse, call a library, print. No physics here.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "mush", version, about = "CFD-DEM of crystal-rich magma, with lubrication")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene to the end, recording it into a run directory.
    Run(cli::run::Args),
    /// Check every hash of a recorded run; name the first bad file.
    Verify(cli::verify::Args),
    /// Re-execute a recorded run from a checkpoint and compare every step's hash.
    Replay(cli::replay::Args),
    /// Continue a stopped run from its last checkpoint.
    Resume(cli::resume::Args),
    /// Run variants of one scene key from the same prepared initial state.
    Pair(cli::pair::Args),
    /// Run N realizations (seeds of the initial bed) of a pair; resumable.
    Ensemble(cli::ensemble::Args),
    /// Print one recorded step (summary and particle frame) as JSON.
    Dump(cli::dump::Args),
    /// Validate a scene and print what it derives (N, t_c, dt, limits, memory).
    Check(cli::check::Args),
    /// List the scenes in cases/.
    Cases(cli::cases::Args),
    /// Settle a scene's bed and write it as a state file runs can start from.
    Prepare(cli::prepare::Args),
    /// Measure speed on fixed benchmark scenes and print the figures.
    Bench(cli::bench::Args),
    /// The paper's grain-scale theory: force diagram, Monte-Carlo, critical concentration.
    Theory(cli::theory::Args),
    /// A group's grain-scale metrics from a recorded run: table, time series, force diagram, snapshots.
    Analyze(cli::analyze::Args),
    /// The paper's run metrics from a recorded run, pair or ensemble: bed front and wavelength, plume, cavity, vortices, delays.
    Metrics(cli::metrics::Args),
    /// Export a recorded run for other tools: `export vtk RUN` writes ParaView files.
    Export(cli::export::Args),
    /// Run the melt-force validations: measured vs expected, non-zero exit on a miss.
    Validate(cli::validate::Args),
    /// A default scene end to end: check, run (recorded), verify, analyse.
    Demo(cli::demo::Args),
}

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`mush dump RUN | head`)
    // ends the program quietly, as for any Unix tool, instead of a panic in
    // `println!`.
    // SAFETY: setting a signal's disposition to its default at start-up,
    // before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match dispatch(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn dispatch(command: Command) -> cli::CliResult {
    match command {
        Command::Run(args) => cli::run::main(args),
        Command::Verify(args) => cli::verify::main(args),
        Command::Replay(args) => cli::replay::main(args),
        Command::Resume(args) => cli::resume::main(args),
        Command::Pair(args) => cli::pair::main(args),
        Command::Ensemble(args) => cli::ensemble::main(args),
        Command::Dump(args) => cli::dump::main(args),
        Command::Check(args) => cli::check::main(args),
        Command::Cases(args) => cli::cases::main(args),
        Command::Prepare(args) => cli::prepare::main(args),
        Command::Bench(args) => cli::bench::main(args),
        Command::Theory(args) => cli::theory::main(args),
        Command::Analyze(args) => cli::analyze::main(args),
        Command::Metrics(args) => cli::metrics::main(args),
        Command::Validate(args) => cli::validate::main(args),
        Command::Export(args) => cli::export::main(args),
        Command::Demo(args) => cli::demo::main(args, |line| {
            let argv = std::iter::once("mush".to_string()).chain(line.iter().cloned());
            let cli = Cli::try_parse_from(argv).map_err(|e| e.to_string())?;
            dispatch(cli.command)
        }),
    }
}
