//! `mush bench melt`: what the melt forces cost on top of the DEM core. The
//! same scene runs as DEM only, with a `[lubrication]` section switched off
//! (must cost nothing and leave the state hash unchanged), with a melt
//! (buoyancy alone, then drag by two laws and two integrators), and with
//! lubrication (on the Wen–Yu, exponential-drag melt) by each integrator:
//! explicit, pairwise implicit and conjugate gradient. Each variant settles, then runs
//! `--repeats` timed blocks; the median block is reported.

use std::path::PathBuf;
use std::time::Instant;

use mush_engine::{Scene, Simulation};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct MeltArgs {
    /// Scene to run (a DEM-only scene; the melt is added by overrides).
    #[arg(long, default_value = "cases/bench_dem_10k.toml")]
    pub scene: PathBuf,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Untimed steps first (the bed starts to settle, the lists fill).
    #[arg(long, default_value_t = 1_000)]
    pub settle: u64,
    /// Timed steps per block.
    #[arg(long, default_value_t = 1_000)]
    pub timed: u64,
    /// Timed blocks per variant; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
}

/// The melt of every melt variant: η = 0.01 Pa s, where the explicit film is
/// within its stability limit at the scene's dt, so all three integrators
/// run the same physics.
const MELT: [&str; 2] = ["fluid.density=1000", "fluid.viscosity=0.01"];

pub fn melt(args: MeltArgs) -> CliResult {
    if args.repeats == 0 || args.timed == 0 {
        return Err("--repeats and --timed must be at least 1".into());
    }
    let with = |extra: &[&'static str]| -> Vec<&'static str> { [&MELT[..], extra].concat() };
    let variants: [(&str, Vec<&str>); 9] = [
        ("DEM only", vec![]),
        ("[lubrication] enabled = false", vec!["lubrication.enabled=false"]),
        ("melt: buoyancy only (no drag)", with(&["drag.enabled=false"])),
        ("melt + Wen-Yu drag, exponential", MELT.to_vec()),
        ("melt + Wen-Yu drag, implicit", with(&["drag.integrator=implicit"])),
        (
            "melt + Stokes drag, implicit",
            with(&["drag.integrator=implicit", "drag.law=stokes"]),
        ),
        ("+ lubrication, explicit", with(&["lubrication.integrator=explicit"])),
        (
            "+ lubrication, pairwise",
            with(&["lubrication.integrator=pairwise_implicit"]),
        ),
        (
            "+ lubrication, CG",
            with(&["lubrication.integrator=conjugate_gradient"]),
        ),
    ];
    println!(
        "{} settle steps, then {} rounds of {} timed steps, {} threads; the variants take turns \
         block by block (so the load of a shared machine falls on all alike); median block",
        args.settle, args.repeats, args.timed, args.threads
    );
    struct Run {
        name: &'static str,
        sim: Simulation,
        blocks: Vec<f64>,
        iterations: u64,
        before: mush_engine::StageTimes,
    }
    let mut runs = Vec::new();
    for (name, sets) in variants {
        let mut overrides: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        overrides.push(format!("numerics.threads={}", args.threads));
        let scene = Scene::from_file(&args.scene, &overrides).map_err(|e| e.to_string())?;
        let mut sim = match Simulation::new(&scene) {
            Ok(sim) => sim,
            Err(e) => {
                println!("{name:<34} refused: {e}");
                continue;
            }
        };
        for _ in 0..args.settle {
            sim.step();
        }
        let before = sim.stage_times().clone();
        runs.push(Run {
            name,
            sim,
            blocks: Vec::with_capacity(args.repeats),
            iterations: 0,
            before,
        });
    }
    for _ in 0..args.repeats {
        for run in runs.iter_mut() {
            let start = Instant::now();
            for _ in 0..args.timed {
                run.sim.step();
                run.iterations += u64::from(run.sim.lubrication_stats().iterations);
            }
            run.blocks.push(start.elapsed().as_secs_f64());
        }
    }
    println!(
        "{:<34} {:>7} {:>10} {:>16} {:>8} {:>7} {:>9}  state hash after the timed steps",
        "variant", "N", "s/block", "particle-steps/s", "vs DEM", "films", "CG iter"
    );
    let steps = (args.timed * args.repeats as u64) as f64;
    let mut reference = None;
    let mut stages = Vec::new();
    for run in runs.iter_mut() {
        let name = run.name;
        let after = run.sim.stage_times();
        let before = &run.before;
        let per_step = |a: std::time::Duration, b: std::time::Duration| 1e6 * (a - b).as_secs_f64() / steps;
        stages.push(format!(
            "{name:<34} {:>10.1} {:>10.1} {:>10.1} {:>12.1} {:>10.1}",
            per_step(after.neighbors, before.neighbors),
            per_step(after.contact, before.contact),
            per_step(after.buoyancy + after.drag, before.buoyancy + before.drag),
            per_step(after.lubrication, before.lubrication),
            per_step(after.total(), before.total()),
        ));
        run.blocks.sort_by(f64::total_cmp);
        let wall = run.blocks[run.blocks.len() / 2];
        let n = run.sim.state().len();
        let rate = args.timed as f64 * n as f64 / wall;
        let base = *reference.get_or_insert(rate);
        println!(
            "{name:<34} {n:>7} {wall:>10.3} {rate:>16.4e} {:>8.3} {:>7} {:>9.1}  {}",
            rate / base,
            run.sim.lubrication_stats().films,
            run.iterations as f64 / steps,
            run.sim.state().hash()
        );
    }
    println!("\nstage times, µs per step (mean over the timed steps)");
    println!(
        "{:<34} {:>10} {:>10} {:>10} {:>12} {:>10}",
        "variant", "neighbors", "contact", "melt body", "lubrication", "all stages"
    );
    for line in stages {
        println!("{line}");
    }
    Ok(())
}
