//! `mush bench coupled`: the fixed coupled benchmark `cases/bench_injection_quarter.toml`
//! (1 624 crystals, 20 × 10 cells) and the same scene at 4× and 16× the crystals
//! (domain, bed, grid and inlet scaled by 2 and 4 per side; 16× is the paper's
//! 0.96 m × 0.40 m bed with its 0.16 m inlet), for each thread count, without
//! and/or with lubrication (the films of `cases/run2.toml`): wall seconds per
//! simulated second, the fluid's and the films' shares of the step, the cost
//! of lubrication against the same run without, and at 1× the speed against
//! the MFiX figure per core.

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
    /// Lubrication: off (the scene as shipped), on (the films of
    /// cases/run2.toml: h_min = 2e-3 (R1 + R2), h_max = the mean radius), or
    /// both (each run twice, with the on/off ratio).
    #[arg(long, value_enum, default_value_t = Lubrication::Off)]
    pub lubrication: Lubrication,
    /// MFiX 21.3.2's wall seconds for the 1 s of the 1× scene on one core
    /// (../shared/peers/README.md), for the "× MFiX per core" column.
    #[arg(long, default_value_t = 25.5)]
    pub mfix_seconds: f64,
    /// Print the rows as JSON (for scripts and docs/performance.md).
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lubrication {
    Off,
    On,
    Both,
}

/// One timed run.
#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    scale: u32,
    crystals: usize,
    cells: usize,
    threads: usize,
    lubrication: bool,
    steps: u64,
    wall_seconds: f64,
    wall_per_simulated_second: f64,
    fluid_share: f64,
    lubrication_share: f64,
    /// Wall time over the same run without lubrication (lubricated rows of `both`).
    over_unlubricated: Option<f64>,
    /// MFiX's wall per simulated second over this run's, per core (1× only).
    mfix_per_core: Option<f64>,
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

/// The films of cases/run2.toml.
const LUBRICATION: [&str; 3] = [
    "lubrication.enabled=true",
    "lubrication.min_gap.relative=2e-3",
    "lubrication.cutoff.relative=1.0",
];

fn time_one(args: &CoupledArgs, scale: u32, side: u32, threads: usize, lubricated: bool) -> Result<Row, String> {
    let mut overrides = scaled(side);
    overrides.push(format!("numerics.threads={threads}"));
    overrides.push(format!("numerics.duration={}", args.duration));
    if lubricated {
        overrides.extend(LUBRICATION.iter().map(|s| s.to_string()));
    }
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
    let total = times.total().as_secs_f64().max(f64::MIN_POSITIVE);
    let per_second = wall / sim.state().time;
    Ok(Row {
        scale,
        crystals: sim.state().len(),
        cells,
        threads,
        lubrication: lubricated,
        steps,
        wall_seconds: wall,
        wall_per_simulated_second: per_second,
        fluid_share: times.fluid.as_secs_f64() / total,
        lubrication_share: times.lubrication.as_secs_f64() / total,
        over_unlubricated: None,
        mfix_per_core: (scale == 1).then(|| args.mfix_seconds / (per_second * threads as f64)),
    })
}

pub fn coupled(args: CoupledArgs) -> CliResult {
    let variants: &[bool] = match args.lubrication {
        Lubrication::Off => &[false],
        Lubrication::On => &[true],
        Lubrication::Both => &[false, true],
    };
    if !args.json {
        println!(
            "{:>5} {:>8} {:>6} {:>7} {:>4} {:>7} {:>9} {:>13} {:>6} {:>6} {:>8} {:>11}",
            "scale",
            "crystals",
            "cells",
            "threads",
            "lub",
            "steps",
            "wall s",
            "wall s/sim s",
            "fluid",
            "films",
            "on/off",
            "×MFiX/core"
        );
    }
    let mut rows = Vec::new();
    for &scale in &args.scales {
        let side = match scale {
            1 => 1,
            4 => 2,
            16 => 4,
            _ => return Err(format!("--scales takes 1, 4 and 16, not {scale}").into()),
        };
        for &threads in &args.threads {
            let mut unlubricated: Option<f64> = None;
            for &lubricated in variants {
                let mut row = time_one(&args, scale, side, threads, lubricated)?;
                if lubricated {
                    row.over_unlubricated = unlubricated.map(|off| row.wall_seconds / off);
                } else {
                    unlubricated = Some(row.wall_seconds);
                }
                if !args.json {
                    let optional =
                        |v: Option<f64>, digits: usize| v.map_or("–".to_string(), |v| format!("{v:.digits$}"));
                    println!(
                        "{:>5} {:>8} {:>6} {:>7} {:>4} {:>7} {:>9.2} {:>13.1} {:>5.1}% {:>5.1}% {:>8} {:>11}",
                        row.scale,
                        row.crystals,
                        row.cells,
                        row.threads,
                        if row.lubrication { "on" } else { "off" },
                        row.steps,
                        row.wall_seconds,
                        row.wall_per_simulated_second,
                        100.0 * row.fluid_share,
                        100.0 * row.lubrication_share,
                        optional(row.over_unlubricated, 2),
                        optional(row.mfix_per_core, 2),
                    );
                }
                rows.push(row);
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?);
    }
    Ok(())
}
