//! `mush bench peers`: the DEM benchmark scenes run by mush and, when `lmp`
//! is on PATH, by LAMMPS on the identical scene, back to back, as one table
//! of particle-steps per second with the ratios (docs/performance.md).
//!
//! LAMMPS reads `cases/peers/in.lammps_dem` and a data file written here from
//! the scene's own placed particles (ids from 1 in mush's order), so both
//! codes start from the same positions and velocities.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use mush_engine::{Scene, Simulation};

use super::bench::{run_dem, DemFigures};
use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct PeersArgs {
    /// Scenes to run.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "cases/bench_dem_10k.toml,cases/bench_dem_40k.toml"
    )]
    pub scenes: Vec<PathBuf>,
    /// Thread counts (mush workers; LAMMPS MPI ranks).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Steps of the settle phase.
    #[arg(long, default_value_t = 50_000)]
    pub settle: u64,
    /// Steps of the timed phase.
    #[arg(long, default_value_t = 20_000)]
    pub timed: u64,
    /// Keep (and reuse) mush's settled states here, as `bench dem --settled`.
    #[arg(long)]
    pub settled: Option<PathBuf>,
    /// The LAMMPS binary; skipped when it cannot be run.
    #[arg(long, default_value = "lmp")]
    pub lmp: String,
    /// The MPI launcher for more than one rank.
    #[arg(long, default_value = "mpirun")]
    pub mpirun: String,
    /// The peer inputs (`in.lammps_dem`).
    #[arg(long, default_value = "cases/peers")]
    pub inputs: PathBuf,
    /// Where LAMMPS' data files and logs go.
    #[arg(long, default_value = "runs/peers")]
    pub out: PathBuf,
    /// Replace the `<!-- bench:peers:begin/end -->` section of this file
    /// with the table.
    #[arg(long)]
    pub write: Option<PathBuf>,
    /// Print the figures as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One LAMMPS run of the timed phase.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LammpsFigures {
    pub ranks: usize,
    pub loop_time_s: f64,
    pub particle_steps_per_s: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct SceneFigures {
    pub scene: String,
    pub particles: usize,
    pub mush: Vec<DemFigures>,
    pub lammps: Vec<LammpsFigures>,
}

pub fn peers(args: PeersArgs) -> CliResult {
    let lammps_here = Command::new(&args.lmp)
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    let mut all = Vec::new();
    for path in &args.scenes {
        let mut mush = Vec::new();
        for &threads in &args.threads {
            let f = run_dem(path, threads, args.settle, args.timed, args.settled.as_deref())?;
            if !args.json {
                eprintln!(
                    "mush    {} threads {threads}: {:.3e} particle-steps/s",
                    f.scene, f.particle_steps_per_s
                );
            }
            mush.push(f);
        }
        let mut lammps = Vec::new();
        if lammps_here {
            let data = write_lammps_data(path, &args.out)?;
            for &ranks in &args.threads {
                let f = run_lammps(&args, path, &data, ranks)?;
                if !args.json {
                    eprintln!(
                        "LAMMPS  {} ranks {ranks}: {:.3e} particle-steps/s",
                        data.display(),
                        f.particle_steps_per_s
                    );
                }
                lammps.push(f);
            }
        } else if !args.json {
            eprintln!("{} cannot be run: LAMMPS skipped", args.lmp);
        }
        all.push(SceneFigures {
            scene: mush.first().map(|f| f.scene.clone()).unwrap_or_default(),
            particles: mush.first().map_or(0, |f| f.particles),
            mush,
            lammps,
        });
    }
    let table = markdown_table(&all, &args);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&all).map_err(|e| e.to_string())?);
    } else {
        print!("{table}");
    }
    if let Some(file) = &args.write {
        replace_section(file, "bench:peers", &table)?;
    }
    Ok(())
}

/// The scene's placed particles as a LAMMPS `atom_style sphere` data file.
fn write_lammps_data(path: &Path, out: &Path) -> Result<PathBuf, String> {
    let scene = Scene::from_file(path, &[]).map_err(|e| e.to_string())?;
    let sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
    let p = &sim.state().particles;
    let (lo, hi) = (scene.domain.lo, scene.domain.hi);
    let mut text = String::new();
    let _ = writeln!(text, "{} as placed by mush\n", scene.name);
    let _ = writeln!(text, "{} atoms\n1 atom types\n", p.len());
    for (a, axis) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(text, "{:?} {:?} {axis}lo {axis}hi", lo[a], hi[a]);
    }
    text.push_str("\nAtoms\n\n");
    for k in 0..p.len() {
        let density = scene.species[p.species[k] as usize].density;
        let x = p.position[k];
        let _ = writeln!(
            text,
            "{} 1 {:?} {:?} {:?} {:?} {:?}",
            k + 1,
            2.0 * p.radius[k],
            density,
            x.x,
            x.y,
            x.z
        );
    }
    text.push_str("\nVelocities\n\n");
    for k in 0..p.len() {
        let (v, w) = (p.velocity[k], p.angular_velocity[k]);
        let _ = writeln!(
            text,
            "{} {:?} {:?} {:?} {:?} {:?} {:?}",
            k + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let file = out.join(format!("{stem}.data"));
    std::fs::write(&file, text).map_err(|e| format!("{}: {e}", file.display()))?;
    Ok(file)
}

/// LAMMPS on `ranks` ranks; the timed phase is the last "Loop time".
fn run_lammps(args: &PeersArgs, scene_path: &Path, data: &Path, ranks: usize) -> Result<LammpsFigures, String> {
    let scene = Scene::from_file(scene_path, &[]).map_err(|e| e.to_string())?;
    let stem = scene_path.file_stem().unwrap_or_default().to_string_lossy();
    let log = args.out.join(format!("{stem}.np{ranks}.log"));
    let length = |a: usize| format!("{:?}", scene.domain.hi[a] - scene.domain.lo[a]);
    let mut command = if ranks > 1 {
        let mut c = Command::new(&args.mpirun);
        c.args(["--allow-run-as-root", "-np", &ranks.to_string(), &args.lmp]);
        c
    } else {
        Command::new(&args.lmp)
    };
    command
        .arg("-in")
        .arg(args.inputs.join("in.lammps_dem"))
        .arg("-var")
        .arg("data")
        .arg(data)
        .args([
            "-var",
            "lx",
            &length(0),
            "-var",
            "ly",
            &length(1),
            "-var",
            "lz",
            &length(2),
        ])
        .args([
            "-var",
            "settle",
            &args.settle.to_string(),
            "-var",
            "timed",
            &args.timed.to_string(),
        ])
        .arg("-log")
        .arg(&log)
        .args(["-screen", "none"]);
    let status = command.status().map_err(|e| format!("{}: {e}", args.lmp))?;
    if !status.success() {
        return Err(format!("LAMMPS failed ({status}); see {}", log.display()));
    }
    let text = std::fs::read_to_string(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let loop_time = text
        .lines()
        .filter_map(|l| l.strip_prefix("Loop time of "))
        .filter_map(|rest| rest.split_whitespace().next()?.parse::<f64>().ok())
        .last()
        .ok_or_else(|| format!("{}: no \"Loop time of\" line", log.display()))?;
    let n = std::fs::read_to_string(data)
        .ok()
        .and_then(|d| {
            d.lines()
                .find_map(|l| l.strip_suffix(" atoms")?.trim().parse::<f64>().ok())
        })
        .ok_or_else(|| format!("{}: no atom count", data.display()))?;
    Ok(LammpsFigures {
        ranks,
        loop_time_s: loop_time,
        particle_steps_per_s: n * args.timed as f64 / loop_time,
    })
}

fn markdown_table(all: &[SceneFigures], args: &PeersArgs) -> String {
    let mut t = String::new();
    let threads: Vec<String> = args.threads.iter().map(|n| n.to_string()).collect();
    let _ = writeln!(
        t,
        "`mush bench peers --threads {} --settle {} --timed {}`: M particle-steps/s of the timed phase, \
         mush and LAMMPS back to back (ratio = mush / LAMMPS at the same thread/rank count).\n",
        threads.join(","),
        args.settle,
        args.timed
    );
    t.push_str("| scene | N |");
    for n in &args.threads {
        let _ = write!(t, " mush {n} | LAMMPS {n} | ratio {n} |");
    }
    t.push_str(" mush scaling | LAMMPS scaling | mush peak RSS (per particle) |\n|---|---|");
    for _ in &args.threads {
        t.push_str("---|---|---|");
    }
    t.push_str("---|---|---|\n");
    for s in all {
        let _ = write!(t, "| {} | {} |", s.scene, s.particles);
        for (k, _) in args.threads.iter().enumerate() {
            let m = s.mush.get(k).map(|f| f.particle_steps_per_s);
            let l = s.lammps.get(k).map(|f| f.particle_steps_per_s);
            let cell = |x: Option<f64>| x.map_or_else(|| "–".to_string(), |x| format!("{:.2}", x / 1e6));
            let ratio = match (m, l) {
                (Some(m), Some(l)) => format!("{:.2}×", m / l),
                _ => "–".to_string(),
            };
            let _ = write!(t, " {} | {} | {ratio} |", cell(m), cell(l));
        }
        let scaling = |v: Vec<f64>| match (v.first(), v.last()) {
            (Some(a), Some(b)) if v.len() > 1 => format!("{:.2}×", b / a),
            _ => "–".to_string(),
        };
        let rss = s.mush.iter().filter_map(|f| f.peak_rss_bytes).max().map_or_else(
            || "–".to_string(),
            |b| {
                format!(
                    "{:.1} MB ({:.0} B)",
                    b as f64 / 1e6,
                    b as f64 / s.particles.max(1) as f64
                )
            },
        );
        let _ = writeln!(
            t,
            " {} | {} | {rss} |",
            scaling(s.mush.iter().map(|f| f.particle_steps_per_s).collect()),
            scaling(s.lammps.iter().map(|f| f.particle_steps_per_s).collect()),
        );
    }
    t
}

/// Replace the text between `<!-- NAME:begin -->` and `<!-- NAME:end -->`.
fn replace_section(file: &Path, name: &str, body: &str) -> CliResult {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let (begin, end) = (format!("<!-- {name}:begin -->"), format!("<!-- {name}:end -->"));
    let (Some(a), Some(b)) = (text.find(&begin), text.find(&end)) else {
        return Err(format!("{}: no {begin} … {end} section", file.display()));
    };
    if b < a {
        return Err(format!("{}: {end} comes before {begin}", file.display()));
    }
    let out = format!("{}{begin}\n{body}{}", &text[..a], &text[b..]);
    super::run::write_atomically(file, out.as_bytes())
}
