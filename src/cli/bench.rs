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
    /// The DEM scenes by mush and, when `lmp` is on PATH, by LAMMPS on the
    /// identical scene, back to back: the table of docs/performance.md.
    Peers(super::bench_peers::PeersArgs),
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
    /// Print the figures as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn main(args: Args) -> CliResult {
    match args.what {
        What::Dem(a) => dem(a),
        What::Record(a) => super::bench_record::record(a),
        What::Fluid(a) => super::bench_fluid::fluid(a),
        What::Melt(a) => super::bench_melt::melt(a),
        What::Coupled(a) => super::bench_coupled::coupled(a),
        What::Peers(a) => super::bench_peers::peers(a),
    }
}

/// One DEM benchmark run: a settle phase, then the timed phase.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DemFigures {
    pub scene: String,
    pub threads: usize,
    pub particles: usize,
    /// Wall seconds of the settle phase (`None` when none ran: read back, or 0 steps).
    pub settle_wall_s: Option<f64>,
    pub timed_steps: u64,
    pub timed_wall_s: f64,
    /// Particles × timed steps / timed wall seconds.
    pub particle_steps_per_s: f64,
    pub final_state_hash: String,
    /// The process's peak resident set so far (VmHWM), bytes.
    pub peak_rss_bytes: Option<u64>,
}

/// The process's peak resident set (VmHWM) in bytes, where /proc tells it.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Run `path` on `threads` workers: `settle` steps (or the state after them
/// read from `settled`), then `timed` steps on the clock.
pub fn run_dem(
    path: &std::path::Path,
    threads: usize,
    settle: u64,
    timed: u64,
    settled: Option<&std::path::Path>,
) -> Result<DemFigures, String> {
    let scene = Scene::from_file(path, &[format!("numerics.threads={threads}")]).map_err(|e| e.to_string())?;
    let name = path.file_name().unwrap_or_default().to_string_lossy().to_string();
    let cached = settled.map(|dir| {
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        dir.join(format!("{stem}.settled-{settle}.state"))
    });
    let mut sim = match cached.as_ref().filter(|c| c.exists()) {
        Some(c) => {
            let bytes = std::fs::read(c).map_err(|e| format!("{}: {e}", c.display()))?;
            let state = mush_engine::State::from_bytes(&bytes)
                .filter(|s| s.step == settle)
                .ok_or_else(|| format!("{}: not a mush state after {settle} steps", c.display()))?;
            Simulation::from_state(&scene, state).map_err(|e| e.to_string())?
        }
        None => Simulation::new(&scene).map_err(|e| e.to_string())?,
    };
    let particles = sim.state().len();
    let mut settle_wall_s = None;
    if sim.state().step < settle {
        let start = Instant::now();
        while sim.state().step < settle {
            sim.step();
        }
        settle_wall_s = Some(start.elapsed().as_secs_f64());
        if let Some(c) = &cached {
            if let Some(dir) = c.parent() {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            super::run::write_atomically(c, &sim.state().to_bytes())?;
        }
    }
    let start = Instant::now();
    for _ in 0..timed {
        sim.step();
    }
    let timed_wall_s = start.elapsed().as_secs_f64();
    Ok(DemFigures {
        scene: name,
        threads,
        particles,
        settle_wall_s,
        timed_steps: timed,
        timed_wall_s,
        particle_steps_per_s: timed as f64 * particles as f64 / timed_wall_s,
        final_state_hash: sim.state().hash().to_hex().to_string(),
        peak_rss_bytes: peak_rss_bytes(),
    })
}

fn dem(args: DemArgs) -> CliResult {
    if !args.json {
        println!(
            "{:<24} {:>7} {:>8} {:>10} {:>10} {:>16} {:>9}  final state hash",
            "scene", "threads", "N", "settle s", "timed s", "particle-steps/s", "peak RSS"
        );
    }
    let mut all = Vec::new();
    for path in &args.scenes {
        for &threads in &args.threads {
            let f = run_dem(path, threads, args.settle, args.timed, args.settled.as_deref())?;
            if !args.json {
                let settle = f.settle_wall_s.map_or_else(|| "–".to_string(), |s| format!("{s:.3}"));
                let rss = f
                    .peak_rss_bytes
                    .map_or_else(|| "?".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
                println!(
                    "{:<24} {:>7} {:>8} {:>10} {:>10.3} {:>16.4e} {:>9}  {}",
                    f.scene,
                    f.threads,
                    f.particles,
                    settle,
                    f.timed_wall_s,
                    f.particle_steps_per_s,
                    rss,
                    f.final_state_hash
                );
            }
            all.push(f);
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&all).map_err(|e| e.to_string())?);
    }
    Ok(())
}
