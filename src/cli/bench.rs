//! `mush bench`: speed on fixed scenes, printed as figures (never asserted in
//! tests: the machines are shared and noisy).

use std::path::PathBuf;
use std::time::Instant;

use mush_engine::{Scene, Simulation};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// DEM core on cases/bench_dem_10k.toml (and the 40 000-sphere version):
    /// a settle phase, then a timed phase, for each thread count.
    Dem(DemArgs),
    /// Cost of recording: steps/s off, hashing only, at the scene's cadence
    /// and every step; bytes on disk per particle-step.
    Record(super::bench_record::RecordArgs),
    /// The fluid solve alone on the injection geometry: 2D and 3D grids of
    /// several sizes, ms per fluid step and CG iterations.
    Fluid(super::bench_fluid::FluidArgs),
    /// Cost of the melt forces over the DEM core (lubrication off must cost nothing).
    Melt(super::bench_melt::MeltArgs),
    /// The coupled injection benchmark at 1×, 4× and 16× the crystals:
    /// wall seconds per simulated second and the fluid's share.
    Coupled(super::bench_coupled::CoupledArgs),
}

#[derive(clap::Args, Debug)]
pub struct DemArgs {
    /// Scenes to run.
    #[arg(long, value_delimiter = ',', default_value = "cases/bench_dem_10k.toml")]
    pub scenes: Vec<PathBuf>,
    /// Thread counts to compare.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Steps of the settle phase.
    #[arg(long, default_value_t = 50_000)]
    pub settle: u64,
    /// Steps of the timed phase.
    #[arg(long, default_value_t = 20_000)]
    pub timed: u64,
    /// Keep the state after the settle phase in this directory
    /// (`<scene>.settled-<steps>.state`) and start from it when it is there:
    /// the timed phase is the same bits either way, and profiles of the timed
    /// phase need not run the settle.
    #[arg(long)]
    pub settled: Option<PathBuf>,
}

pub fn main(args: Args) -> CliResult {
    match args.what {
        What::Dem(a) => dem(a),
        What::Record(a) => super::bench_record::record(a),
        What::Fluid(a) => super::bench_fluid::fluid(a),
        What::Melt(a) => super::bench_melt::melt(a),
        What::Coupled(a) => super::bench_coupled::coupled(a),
    }
}

fn dem(args: DemArgs) -> CliResult {
    println!(
        "{:<28} {:>7} {:>8} {:>10} {:>16} {:>16}  final state hash",
        "scene", "threads", "N", "phase", "wall s", "particle-steps/s"
    );
    for path in &args.scenes {
        for &threads in &args.threads {
            let scene = Scene::from_file(path, &[format!("numerics.threads={threads}")]).map_err(|e| e.to_string())?;
            let name = path.file_name().unwrap_or_default().to_string_lossy().to_string();
            let cached = args.settled.as_ref().map(|dir| {
                let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                dir.join(format!("{stem}.settled-{}.state", args.settle))
            });
            let mut sim = match cached.as_ref().filter(|c| c.exists()) {
                Some(c) => {
                    let bytes = std::fs::read(c).map_err(|e| format!("{}: {e}", c.display()))?;
                    let state = mush_engine::State::from_bytes(&bytes)
                        .ok_or_else(|| format!("{}: not a mush state file", c.display()))?;
                    Simulation::from_state(&scene, state).map_err(|e| e.to_string())?
                }
                None => Simulation::new(&scene).map_err(|e| e.to_string())?,
            };
            let n = sim.state().len();
            for (phase, steps) in [("settle", args.settle), ("timed", args.timed)] {
                let steps = if phase == "settle" { steps - sim.state().step.min(steps) } else { steps };
                let start = Instant::now();
                for _ in 0..steps {
                    sim.step();
                }
                let wall = start.elapsed().as_secs_f64();
                if phase == "settle" {
                    if let Some(c) = cached.as_ref().filter(|c| !c.exists()) {
                        if let Some(dir) = c.parent() {
                            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                        }
                        super::run::write_atomically(c, &sim.state().to_bytes())?;
                    }
                }
                if steps == 0 {
                    continue;
                }
                let hash = if phase == "timed" {
                    sim.state().hash().to_hex().to_string()
                } else {
                    String::new()
                };
                println!(
                    "{name:<28} {threads:>7} {n:>8} {phase:>10} {wall:>16.3} {:>16.4e}  {hash}",
                    steps as f64 * n as f64 / wall
                );
            }
        }
    }
    Ok(())
}
