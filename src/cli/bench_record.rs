//! `mush bench record`: what recording costs, on the 10 000-particle scene.
//! Steps/s with recording off, with hashing only, with the scene's cadence
//! and with every step recorded; bytes on disk per particle-step. The modes
//! run in turn, `--repeat` times over, and each reports the median of its
//! repetitions, so that a machine whose load drifts slows every mode alike.

use std::path::PathBuf;
use std::time::Instant;

use mush_engine::record::StepSummary;
use mush_engine::run::{claim_dir, record_new};
use mush_engine::{Scene, Simulation, State};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct RecordArgs {
    /// Scene to run.
    #[arg(long, default_value = "cases/bench_dem_10k.toml")]
    pub scene: PathBuf,
    /// Start every mode from this state file (a prepared bed, a run's
    /// `final.state`), taken as step 0, instead of the scene's start.
    #[arg(long)]
    pub start: Option<PathBuf>,
    /// Bare steps taken before the modes start (from the scene's start or
    /// `--start`), so that they run on a bed with contacts; the settled
    /// state is then taken as step 0.
    #[arg(long, default_value_t = 0)]
    pub settle: u64,
    /// Steps per mode.
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Repetitions of the whole sequence of modes; each mode reports the
    /// median (and the range) of its steps/s.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Modes to run, in this order: off (the bare step), hash (state hash
    /// and chain), summary (hash, chain and per-step summary), cadence (a
    /// recorded run at the scene's cadence), every (every step recorded, no
    /// view channel), view (every step, with the view channel).
    #[arg(long, value_delimiter = ',', default_value = "off,hash,summary,cadence,every,view")]
    pub modes: Vec<String>,
    /// Print the table as JSON (one object per mode).
    #[arg(long)]
    pub json: bool,
    /// Where the recorded runs go (removed afterwards unless --keep).
    #[arg(long, default_value = "runs/bench-record")]
    pub out: PathBuf,
    /// Keep the recorded runs.
    #[arg(long)]
    pub keep: bool,
}

/// One mode's repetitions.
struct Mode {
    key: String,
    name: String,
    kind: Kind,
    steps_per_s: Vec<f64>,
    bytes: Option<u64>,
}

enum Kind {
    /// A loop without files.
    Loop(Loop),
    /// A recorded run, with these scene overrides.
    Recorded(Vec<String>),
}

/// The loops without files.
#[derive(Clone, Copy)]
enum Loop {
    Bare,
    HashChain,
    HashChainSummary,
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Wall seconds of `steps` steps of one loop without files.
fn time_loop(sim: &mut Simulation, kind: Loop, steps: u64) -> f64 {
    let start = Instant::now();
    let mut chain = sim.state_hash();
    for _ in 0..steps {
        sim.step();
        match kind {
            Loop::Bare => {}
            Loop::HashChain => chain = chain.chain(&sim.state_hash()),
            Loop::HashChainSummary => {
                let before = chain;
                let summary = sim.on_workers(|| {
                    let hash = sim.state().hash();
                    chain = before.chain(&hash);
                    StepSummary::of(sim, &hash, &chain)
                });
                std::hint::black_box(summary);
            }
        }
    }
    std::hint::black_box(chain);
    start.elapsed().as_secs_f64()
}

pub fn record(args: RecordArgs) -> CliResult {
    let load = |extra: &[String]| -> Result<Scene, String> {
        let mut overrides = vec![
            format!("numerics.threads={}", args.threads),
            format!("numerics.steps={}", args.steps),
        ];
        overrides.extend_from_slice(extra);
        Scene::from_file(&args.scene, &overrides).map_err(|e| e.to_string())
    };
    let base = load(&[])?;
    let mut start: State = match &args.start {
        Some(path) => {
            let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            State::from_bytes(&bytes).ok_or_else(|| format!("{} is not a mush state file", path.display()))?
        }
        None => Simulation::new(&base).map_err(|e| e.to_string())?.state().clone(),
    };
    start.step = 0;
    start.time = 0.0;
    if args.settle > 0 {
        let mut sim = Simulation::from_state(&base, start).map_err(|e| e.to_string())?;
        for _ in 0..args.settle {
            sim.step();
        }
        start = sim.state().clone();
        start.step = 0;
        start.time = 0.0;
    }
    let n = start.len();
    let live_springs = start
        .contacts
        .pair_spring
        .iter()
        .filter(|s| s.norm_squared() > 0.0)
        .count();
    let fresh = |scene: &Scene| Simulation::from_state(scene, start.clone()).map_err(|e| e.to_string());

    let every = base.output.every;
    let mut modes = Vec::new();
    for key in &args.modes {
        let (name, kind) = match key.as_str() {
            "off" => ("off".to_string(), Kind::Loop(Loop::Bare)),
            "hash" => ("hash + chain only".to_string(), Kind::Loop(Loop::HashChain)),
            "summary" => (
                "hash + chain + summary, no files".to_string(),
                Kind::Loop(Loop::HashChainSummary),
            ),
            "cadence" => (format!("scene cadence (every {every})"), Kind::Recorded(Vec::new())),
            "every" => (
                "every step, no view".to_string(),
                Kind::Recorded(vec![
                    "output.every=1".to_string(),
                    "output.channels=[\"particles\"]".to_string(),
                ]),
            ),
            "view" => (
                "every step, with view".to_string(),
                Kind::Recorded(vec!["output.every=1".to_string()]),
            ),
            other => {
                return Err(format!(
                    "--modes: unknown mode {other}; the modes are off, hash, summary, cadence, every, view"
                ))
            }
        };
        modes.push(Mode {
            key: key.clone(),
            name,
            kind,
            steps_per_s: Vec::new(),
            bytes: None,
        });
    }
    for _ in 0..args.repeat.max(1) {
        for mode in modes.iter_mut() {
            let wall = match &mode.kind {
                Kind::Loop(kind) => time_loop(&mut fresh(&base)?, *kind, args.steps),
                Kind::Recorded(extra) => {
                    let scene = load(extra)?;
                    let dir = args.out.join(format!("mode-{}", mode.key));
                    claim_dir(&dir, true).map_err(|e| e.to_string())?;
                    let sim = fresh(&scene)?;
                    let begin = Instant::now();
                    let report = record_new(&scene, sim, &dir, None, &mut |_, _, _| {}).map_err(|e| e.to_string())?;
                    let wall = begin.elapsed().as_secs_f64();
                    mode.bytes = Some(report.bytes);
                    if !args.keep {
                        let _ = std::fs::remove_dir_all(&dir);
                    }
                    wall
                }
            };
            mode.steps_per_s.push(args.steps as f64 / wall);
        }
    }
    if !args.keep {
        // Only if empty: never what the user kept there.
        let _ = std::fs::remove_dir(&args.out);
    }

    let bare = modes
        .iter()
        .find(|m| m.key == "off")
        .map_or(f64::NAN, |m| median(&m.steps_per_s));
    let per = |b: u64| b as f64 / (n as f64 * args.steps as f64);
    if args.json {
        let rows: Vec<serde_json::Value> = modes
            .iter()
            .map(|m| {
                let med = median(&m.steps_per_s);
                serde_json::json!({
                    "mode": m.name,
                    "particles": n,
                    "live_pair_springs": live_springs,
                    "steps": args.steps,
                    "threads": args.threads,
                    "steps_per_s_median": med,
                    "steps_per_s": m.steps_per_s,
                    "cost_over_bare": (bare.is_finite()).then(|| bare / med - 1.0),
                    "bytes_on_disk": m.bytes,
                    "bytes_per_particle_step": m.bytes.map(per),
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?);
        return Ok(());
    }
    println!(
        "{n} particles, {live_springs} live pair springs at the start, {} steps per mode, {} threads, {} repetitions",
        args.steps,
        args.threads,
        args.repeat.max(1)
    );
    println!(
        "{:<34} {:>10} {:>19} {:>13} {:>11} {:>14}",
        "mode", "steps/s", "range", "over bare", "MB on disk", "B/particle-step"
    );
    for m in &modes {
        let med = median(&m.steps_per_s);
        let lo = m.steps_per_s.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = m.steps_per_s.iter().copied().fold(0.0, f64::max);
        let (mb, per) = match m.bytes {
            Some(b) => (format!("{:.2}", b as f64 / 1e6), format!("{:.2}", per(b))),
            None => ("-".into(), "-".into()),
        };
        println!(
            "{:<34} {med:>10.1} {:>19} {:>12.1}% {mb:>11} {per:>14}",
            m.name,
            format!("{lo:.1}–{hi:.1}"),
            100.0 * (bare / med - 1.0)
        );
    }
    Ok(())
}
