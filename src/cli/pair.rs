//! `mush pair SCENE --vary key=v1,v2 [--out DIR]`: run the variants of one
//! scene key from the same prepared initial state.

use std::path::PathBuf;

use mush_engine::pair::run_pair;

use super::scene_args::SceneArgs;
use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The key to vary and its values, e.g. lubrication.enabled=true,false.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub vary: String,
    /// Output directory: one run directory per value inside it
    /// (default runs/<scene name>-pair).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace runs already in the output directory.
    #[arg(long)]
    pub force: bool,
}

pub fn main(args: Args) -> CliResult {
    let (key, values) = args.vary.split_once('=').ok_or_else(|| {
        format!(
            "--vary {}: expected key=v1,v2 (e.g. contact.friction=0.3,0.0)",
            args.vary
        )
    })?;
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    let scene = args.scene.load()?;
    super::check::warn_if_contacts_cannot_hold(&scene);
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{}-pair", scene.name)));
    let bar = super::progress::bar(0);
    let mut progress = |_: &str, step: u64, last: u64, _: f64| {
        if step % 256 == 0 {
            bar.set_length(last);
            bar.set_position(step);
        }
    };
    let (summary, reports) =
        run_pair(&scene, key.trim(), &values, &out, args.force, &mut progress).map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    println!("pair         {} in {}", summary.key, out.display());
    println!("initial hash {} (shared)", summary.shared_initial_state_hash);
    for (run, report) in summary.runs.iter().zip(&reports) {
        println!(
            "  {:<12} {} steps  state {}  chain {}",
            run.value, report.steps, run.final_state_hash, run.chain_hash
        );
    }
    Ok(())
}
