//! `mush bench coupled`: the fixed coupled benchmark `cases/bench_injection_quarter.toml`
//! (1 624 crystals, 20 × 10 cells) and the same scene at 4× and 16× the crystals
//! (domain, bed, grid and inlet scaled by 2 and 4 per side; 16× is the paper's
//! 0.96 m × 0.40 m bed with its 0.16 m inlet), for each thread count: wall
//! seconds per simulated second and the fluid's share of the step.

use std::path::PathBuf;
use std::time::Instant;

use mush_engine::{Scene, Simulation};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct CoupledArgs {
    /// The benchmark scene.
    #[arg(long, default_value = "cases/bench_injection_quarter.toml")]
    pub scene: PathBuf,
    /// Sizes to run: 1 (the scene), 4 and 16 (crystals ×4, ×16).
    #[arg(long, value_delimiter = ',', default_value = "1,4,16")]
    pub scales: Vec<u32>,
    /// Thread counts to compare.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Simulated seconds per run (the scene's 1 s is the reference; shorter
    /// runs report the same per-second figure from the start of injection).
    #[arg(long, default_value_t = 0.1)]
    pub duration: f64,
}

/// The overrides that scale the quarter benchmark by `side` per side
/// (crystals × side²): lattice 58 × 28 → 116 × 56 → 232 × 112, cells
/// 20 × 10 → 40 × 20 → 80 × 40, inlet 0.04 → 0.08 → 0.16 m centred.
fn scaled(side: u32) -> Vec<String> {
    let s = side as f64;
    let (width, height) = (0.24 * s, 0.12 * s);
    let rows = ((0.10 * s - 4e-3) / 3.5507e-3).floor() as u32 + 1;
    let centre = 0.5 * width;
    vec![
        format!("domain.hi=[{width}, {height}, 0.004]"),
        format!("initial.region.0.counts=[{}, {rows}, 1]", 58 * side),
        format!("fluid.grid.cells=[{}, {}, 1]", 20 * side, 10 * side),
        format!("fluid.grid.inlet.0.from=[{}, 0, 0]", centre - 0.02 * s),
        format!("fluid.grid.inlet.0.to=[{}, 0, 0]", centre + 0.02 * s),
    ]
}

pub fn coupled(args: CoupledArgs) -> CliResult {
    println!(
        "{:>5} {:>8} {:>8} {:>7} {:>8} {:>10} {:>14} {:>11}",
        "scale", "crystals", "cells", "threads", "steps", "wall s", "wall s / sim s", "fluid share"
    );
    for &scale in &args.scales {
        let side = match scale {
            1 => 1,
            4 => 2,
            16 => 4,
            _ => return Err(format!("--scales takes 1, 4 and 16, not {scale}").into()),
        };
        for &threads in &args.threads {
            let mut overrides = scaled(side);
            overrides.push(format!("numerics.threads={threads}"));
            overrides.push(format!("numerics.duration={}", args.duration));
            let scene = Scene::from_file(&args.scene, &overrides).map_err(|e| e.to_string())?;
            let mut sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
            let steps = sim.derived().steps;
            let cells = sim.fluid_coupling().map_or(0, |c| c.plan.solver.grid.cell_count());
            let start = Instant::now();
            for _ in 0..steps {
                sim.try_step().map_err(|e| e.to_string())?;
            }
            let wall = start.elapsed().as_secs_f64();
            let times = sim.stage_times();
            let share = times.fluid.as_secs_f64() / times.total().as_secs_f64();
            println!(
                "{scale:>5} {:>8} {cells:>8} {threads:>7} {steps:>8} {wall:>10.2} {:>14.1} {:>10.1}%",
                sim.state().len(),
                wall / sim.state().time,
                100.0 * share
            );
        }
    }
    Ok(())
}
