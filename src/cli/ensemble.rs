//! `mush ensemble SCENE --seeds N [--vary key=v1,v2] [--out DIR]`: N realizations of a
//! scene's initial bed (every seeded region's seed shifted by 0 … N − 1), each run as a pair
//! from its own prepared bed (`mush pair`'s layout, in `seed=<seed>/`), listed in
//! `members.json` ([`mush_analysis::ensemble_members`]). Run again after an interruption, it
//! keeps the finished members (every file checked against its manifest's hash), resumes the
//! unfinished runs from their last checkpoint and starts the missing ones; it refuses a
//! directory holding anything it did not write.

use std::path::{Path, PathBuf};
use std::time::Instant;

use mush_analysis::ensemble_members::{member_dir_name, EnsembleMembers, Member, MEMBERS};
use mush_engine::pair::{variant_dir_name, PairRun, PairSummary};
use mush_engine::record::manifest::{verify_files, write_atomically, PairInfo};
use mush_engine::record::Manifest;
use mush_engine::scene::Region;
use mush_engine::{Scene, Simulation};

use super::scene_args::SceneArgs;
use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Realizations: the seeds of every seeded region shifted by 0, 1, …, N − 1.
    #[arg(long, value_name = "N")]
    pub seeds: u64,
    /// The key varied within each realization and its two values; the delays are
    /// second − first (by default lubricated − dry).
    #[arg(long, value_name = "KEY=V1,V2", default_value = "lubrication.enabled=false,true")]
    pub vary: String,
    /// Output directory (default runs/<scene name>-ensemble).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The regions with a seed: (index, seed as written).
fn seeded_regions(scene: &Scene) -> Vec<(usize, u64)> {
    scene
        .initial
        .region
        .iter()
        .enumerate()
        .filter_map(|(i, r)| match r {
            Region::Random { seed, .. } | Region::Lattice { seed, .. } => Some((i, *seed)),
            _ => None,
        })
        .collect()
}

/// `base` with `key=value` and every seeded region's seed shifted by `offset`.
fn derived_scene(base: &Scene, assignments: &[String]) -> Result<Scene, String> {
    let mut s = Scene::from_toml_str(&base.to_toml(), "mush ensemble", assignments).map_err(|e| e.to_string())?;
    // Not in the canonical TOML: how the runs execute.
    s.numerics.threads = base.numerics.threads;
    Ok(s)
}

/// What a variant's directory holds.
enum Variant {
    Absent,
    Finished,
    Unfinished,
}

fn variant_state(dir: &Path, scene: &Scene) -> Result<Variant, String> {
    let empty = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(format!("cannot read {}: {e}", dir.display())),
        Ok(mut it) => it.next().is_none(),
    };
    if empty {
        return Ok(Variant::Absent);
    }
    let manifest = Manifest::read(dir).map_err(|e| {
        format!(
            "{} holds files but no readable run manifest ({e}): it is not a run of this ensemble; move it away",
            dir.display()
        )
    })?;
    let want = scene.hash().to_hex().to_string();
    if manifest.scene_hash != want {
        return Err(format!(
            "{} holds a run of another scene (scene hash {}, this member's is {want}); choose another --out",
            dir.display(),
            manifest.scene_hash
        ));
    }
    if !manifest.complete {
        return Ok(Variant::Unfinished);
    }
    verify_files(dir).map_err(|bad| {
        format!(
            "the finished run {} fails its hashes: {bad}; remove that directory to run it again",
            dir.display()
        )
    })?;
    Ok(Variant::Finished)
}

/// A progress callback drawing `bar` (hidden when standard error is not a terminal).
fn show(bar: &indicatif::ProgressBar) -> impl FnMut(u64, u64, f64) + '_ {
    move |step, last, time| {
        if step % 256 == 0 {
            bar.set_length(last);
            bar.set_position(step);
            bar.set_message(format!("{time:.4} s"));
        }
    }
}

/// Bring one member to completion; returns its pair summary.
fn run_member(
    base: &Scene,
    regions: &[(usize, u64)],
    offset: u64,
    key: &str,
    values: &[String],
    dir: &Path,
) -> Result<PairSummary, String> {
    let seeds: Vec<String> = regions
        .iter()
        .map(|(i, s)| format!("initial.region.{i}.seed={}", s + offset))
        .collect();
    let member = derived_scene(base, &seeds)?;
    let mut variants = Vec::new();
    for value in values {
        let mut assignments = seeds.clone();
        assignments.push(format!("{key}={value}"));
        let scene = derived_scene(base, &assignments)?;
        let vdir = dir.join(variant_dir_name(key, value));
        let state = variant_state(&vdir, &scene)?;
        variants.push((value, scene, vdir, state));
    }
    let seed = regions[0].1 + offset;
    if variants.iter().any(|v| matches!(v.3, Variant::Absent)) {
        let start = Instant::now();
        let (bed, _) = Simulation::prepare_bed(&member).map_err(|e| e.to_string())?;
        let hash = bed.hash().to_hex();
        println!(
            "seed {seed}: bed prepared in {:.1} s, state {hash}",
            start.elapsed().as_secs_f64()
        );
        for (_, _, vdir, _) in &variants {
            if let Ok(m) = Manifest::read(vdir) {
                let theirs = m.pair.map(|p| p.shared_initial_state_hash);
                if theirs.as_deref() != Some(hash.as_str()) {
                    return Err(format!(
                        "{}: its initial state {theirs:?} is not the bed this member prepares ({hash}); \
                         remove the member's directory to run it again",
                        vdir.display()
                    ));
                }
            }
        }
        for (value, scene, vdir, state) in &variants {
            if !matches!(state, Variant::Absent) {
                continue;
            }
            mush_engine::run::claim_dir(vdir, false).map_err(|e| e.to_string())?;
            let sim = Simulation::from_state(scene, bed.clone()).map_err(|e| e.to_string())?;
            let info = PairInfo {
                key: key.to_string(),
                value: value.to_string(),
                shared_initial_state_hash: hash.clone(),
            };
            let start = Instant::now();
            let bar = super::progress::bar(0);
            let report = mush_engine::run::record_new(scene, sim, vdir, Some(info), &mut show(&bar))
                .map_err(|e| e.to_string())?;
            bar.finish_and_clear();
            println!(
                "seed {seed} {key}={value}: ran {} steps in {:.1} s",
                report.steps,
                start.elapsed().as_secs_f64()
            );
        }
    }
    for (value, scene, vdir, state) in &variants {
        match state {
            Variant::Unfinished => {
                let start = Instant::now();
                let at = Manifest::read(vdir).map_err(|e| e.to_string())?.steps;
                let bar = super::progress::bar(0);
                let report = mush_engine::run::resume(vdir, Some(scene.numerics.threads), &mut show(&bar))
                    .map_err(|e| e.to_string())?;
                bar.finish_and_clear();
                println!(
                    "seed {seed} {key}={value}: resumed at step {at}, {} steps in {:.1} s",
                    report.steps,
                    start.elapsed().as_secs_f64()
                );
            }
            Variant::Finished => println!("seed {seed} {key}={value}: finished, kept (hashes verified)"),
            Variant::Absent => {}
        }
    }
    let mut summary = PairSummary {
        key: key.to_string(),
        shared_initial_state_hash: String::new(),
        runs: Vec::new(),
    };
    for (value, _, vdir, _) in &variants {
        let m = Manifest::read(vdir).map_err(|e| e.to_string())?;
        if !m.complete {
            return Err(format!("{} did not finish", vdir.display()));
        }
        let initial = m.pair.map(|p| p.shared_initial_state_hash).unwrap_or_default();
        if summary.runs.is_empty() {
            summary.shared_initial_state_hash = initial.clone();
        } else if initial != summary.shared_initial_state_hash {
            return Err(format!(
                "{}: the variants of seed {seed} did not start from the same bed",
                dir.display()
            ));
        }
        summary.runs.push(PairRun {
            value: value.to_string(),
            dir: variant_dir_name(key, value),
            final_state_hash: m.final_state_hash,
            chain_hash: m.chain_hash,
        });
    }
    let json = serde_json::to_vec_pretty(&summary).expect("a pair summary always serialises");
    write_atomically(&dir.join("pair.json"), &json).map_err(|e| e.to_string())?;
    Ok(summary)
}

/// The member list already in `out`, or a new one; refuses a directory that is not this
/// ensemble's.
fn claim_out(out: &Path, fresh: EnsembleMembers) -> Result<EnsembleMembers, String> {
    if out.join(MEMBERS).is_file() {
        let old = EnsembleMembers::read(out)?;
        if (&old.scene_hash, &old.key, &old.values) != (&fresh.scene_hash, &fresh.key, &fresh.values) {
            return Err(format!(
                "{} holds an ensemble of another scene or key (scene hash {}, {} over {:?}); choose another --out",
                out.display(),
                old.scene_hash,
                old.key,
                old.values
            ));
        }
        let mut merged = old;
        for m in fresh.members {
            if !merged.members.iter().any(|o| o.seed == m.seed) {
                merged.members.push(m);
            }
        }
        merged.members.sort_by_key(|m| m.offset);
        return Ok(merged);
    }
    let empty = match std::fs::read_dir(out) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(format!("cannot read {}: {e}", out.display())),
        Ok(mut it) => it.next().is_none(),
    };
    if !empty {
        return Err(format!(
            "{} is not empty and holds no {MEMBERS}: it is not an ensemble's; choose another --out",
            out.display()
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    Ok(fresh)
}

pub fn main(args: Args) -> CliResult {
    let (key, values) = args
        .vary
        .split_once('=')
        .ok_or_else(|| format!("--vary {}: expected key=v1,v2", args.vary))?;
    let key = key.trim().to_string();
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.len() != 2 {
        return Err(format!("--vary {}: give two values separated by a comma", args.vary));
    }
    if args.seeds == 0 {
        return Err("--seeds: at least one realization".into());
    }
    let base = args.scene.load()?;
    let regions = seeded_regions(&base);
    if regions.is_empty() {
        return Err(format!(
            "scene {} has no seeded region (random or lattice): its realizations would all be the same",
            base.name
        ));
    }
    // Every variant scene is checked before anything is written.
    for value in &values {
        derived_scene(&base, &[format!("{key}={value}")])?;
    }
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-ensemble", base.name)));
    let fresh = EnsembleMembers {
        scene: base.name.clone(),
        scene_hash: base.hash().to_hex().to_string(),
        key: key.clone(),
        values: values.clone(),
        seed_keys: regions
            .iter()
            .map(|(i, _)| format!("initial.region.{i}.seed"))
            .collect(),
        members: (0..args.seeds)
            .map(|offset| {
                let seed = regions[0].1 + offset;
                Member {
                    seed,
                    offset,
                    dir: member_dir_name(seed),
                    pair: None,
                }
            })
            .collect(),
    };
    let mut plan = claim_out(&out, fresh)?;
    write_atomically(&out.join(MEMBERS), &plan.to_bytes()).map_err(|e| e.to_string())?;
    let start = Instant::now();
    for k in 0..plan.members.len() {
        let m = &plan.members[k];
        if m.offset >= args.seeds {
            continue;
        }
        let summary = run_member(&base, &regions, m.offset, &key, &values, &out.join(&m.dir))?;
        plan.members[k].pair = Some(summary);
        write_atomically(&out.join(MEMBERS), &plan.to_bytes()).map_err(|e| e.to_string())?;
    }
    println!(
        "ensemble {} in {}: {} members, {:.1} s",
        key,
        out.display(),
        plan.members.iter().filter(|m| m.pair.is_some()).count(),
        start.elapsed().as_secs_f64()
    );
    for m in &plan.members {
        if let Some(p) = &m.pair {
            println!("  seed {:<6} initial {}", m.seed, p.shared_initial_state_hash);
            for r in &p.runs {
                println!(
                    "    {:<8} state {}  chain {}",
                    r.value, r.final_state_hash, r.chain_hash
                );
            }
        }
    }
    println!("then: mush metrics {}", out.display());
    Ok(())
}
