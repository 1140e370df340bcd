//! `mush run SCENE [--out DIR] [--force]`: run a scene to the end, recording
//! it into a run directory (event log, particle table, manifest), then print
//! the hashes and where the time went.

use std::path::PathBuf;

use mush_engine::run::{claim_dir, record_new, RunReport};
use mush_engine::{Simulation, StageTimes};

use super::scene_args::SceneArgs;
use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Run directory (overrides output.dir; default runs/<scene name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the run already in the directory.
    #[arg(long)]
    pub force: bool,
}

pub fn main(args: Args) -> CliResult {
    // Everything that can be wrong with the input is found before the run
    // directory is touched, so a bad scene leaves nothing behind.
    let scene = args.scene.load()?;
    super::check::warn_if_contacts_cannot_hold(&scene);
    let out = args
        .out
        .or(scene.output.dir.clone())
        .unwrap_or_else(|| PathBuf::from("runs").join(&scene.name));
    claim_dir(&out, args.force).map_err(|e| e.to_string())?;
    let sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
    let bar = super::progress::bar(sim.derived().steps);
    let mut progress = |step: u64, _: u64, time: f64| {
        if step % 256 == 0 {
            bar.set_position(step);
            bar.set_message(format!("{time:.4} s"));
        }
    };
    let report = record_new(&scene, sim, &out, None, &mut progress).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    println!("scene        {}", scene.name);
    print_report(&report);
    Ok(())
}

/// The hashes and sizes of a recorded run, then where the time went.
pub fn print_report(report: &RunReport) {
    println!("run          {}", report.dir.display());
    println!("particles    {}", report.particles);
    println!(
        "steps        {}  (t = {:.6} s, dt = {:.4e} s)",
        report.steps,
        report.steps as f64 * report.dt,
        report.dt
    );
    println!("initial hash {}", report.initial_state_hash);
    println!("state hash   {}", report.final_state_hash);
    println!("chain hash   {}", report.chain_hash);
    println!("recorded     {:.3} MB", report.bytes as f64 / 1e6);
    print_stage_times(&report.stage_times, report.particles);
}

pub fn print_stage_times(t: &StageTimes, particles: usize) {
    let total = t.total().as_secs_f64();
    if t.steps == 0 || total == 0.0 {
        return;
    }
    let n = particles as f64;
    println!(
        "time         {:.3} s of stepping, {:.0} steps/s, {:.3e} particle-steps/s, {} neighbour rebuilds",
        total,
        t.steps as f64 / total,
        t.steps as f64 * n / total,
        t.neighbor_rebuilds
    );
    for (stage, seconds, share) in t.shares() {
        println!("  {stage:<12} {seconds:>9.3} s  {:>5.1} %", share * 100.0);
    }
}

/// Write a file so that it either appears whole or not at all.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> CliResult {
    mush_engine::record::manifest::write_atomically(path, bytes).map_err(|e| e.to_string())
}
