//! `mush metrics RUN|PAIR|ENSEMBLE`: the paper's run metrics (bed front and its wavelength,
//! plume, cavity, granular vortices) from a recorded run's files alone; for the output
//! directory of `mush pair`, both variants' metrics and the delay of each between them; for
//! that of `mush ensemble`, every metric's spread over the realizations and each delay's
//! tests; with `--against OTHER …`, which scene keys move the ensemble's delays by more than
//! the realization scatter. Runs and pairs also get the paper's Figs. 3, 6 and 7.

use std::path::PathBuf;

use mush_analysis::bed_metrics::{BedParams, Events};
use mush_analysis::ensemble_members::is_ensemble;
use mush_analysis::ensemble_metrics::{ensemble_metrics, EnsembleMetrics};
use mush_analysis::ensemble_stats::{display_unit, spread_text, verdict};
use mush_analysis::paper_figures::{FigureOptions, PAPER_SNAPSHOT_TIMES};
use mush_analysis::run_metrics::{default_out_dir, is_pair, metrics, pair_metrics, MetricsOptions};
use mush_analysis::sensitivity::{sensitivity, summary_lines};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A run directory (written by `mush run`), a pair directory (`mush pair`) or an ensemble
    /// directory (`mush ensemble`).
    pub dir: PathBuf,
    /// Output directory (default: <DIR>-metrics beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Analyse every N-th recorded step.
    #[arg(long, default_value_t = 1)]
    pub every: u64,
    /// Crystals are linked into a cluster when their surface gap is at most this (mean diameters).
    #[arg(long, default_value_t = 0.5)]
    pub link_gap: f64,
    /// Width of the front's columns (mean diameters).
    #[arg(long, default_value_t = 1.0)]
    pub column_width: f64,
    /// Smallest cluster counted as a plume (crystals).
    #[arg(long, default_value_t = 10)]
    pub min_cluster: usize,
    /// Plume onset: the plume front's depth below the bed front's median (mean diameters).
    #[arg(long, default_value_t = 3.0)]
    pub onset_depth: f64,
    /// Side of the cells the crystals' velocity is binned in for the vortices (mean diameters).
    #[arg(long, default_value_t = 2.0)]
    pub vortex_cell: f64,
    /// Times of the snapshots of Fig. 3 (s), each shown at the nearest analysed step (a time
    /// past the run's end at its last).
    #[arg(long, value_delimiter = ',', default_values_t = PAPER_SNAPSHOT_TIMES)]
    pub snapshot_times: Vec<f64>,
    /// Time of the Φ maps of Fig. 7 (s; runs with a melt grid).
    #[arg(long, default_value_t = 9.8)]
    pub phi_time: f64,
    /// Time of the mid-depth slice of Fig. 6 (s; 3D runs).
    #[arg(long, default_value_t = 22.0)]
    pub slice_time: f64,
    /// Thickness of Fig. 6's slice along the depth (mean diameters).
    #[arg(long, default_value_t = 2.0)]
    pub slice_thickness: f64,
    /// Sensitivity: an ensemble differing from DIR (an ensemble) in its scene; reports which
    /// delays the keys that differ move by more than the realization scatter (repeatable;
    /// default output <DIR>-sensitivity).
    #[arg(long, value_name = "ENSEMBLE")]
    pub against: Vec<PathBuf>,
}

fn time(t: Option<f64>) -> String {
    t.map_or("not reached".into(), |t| format!("{t:.3} s"))
}

fn print_events(e: &Events) {
    println!("plume onset                   {}", time(e.plume_onset));
    println!("plume at half the tank height {}", time(e.plume_half_tank));
    println!("cavity roof at the bed top    {}", time(e.cavity_reaches_top));
}

fn print_ensemble(e: &EnsembleMetrics) {
    println!(
        "ensemble {}: {} members, {} against {}{}",
        e.ensemble,
        e.members.len(),
        e.conditions[1],
        e.conditions[0],
        if e.unfinished.is_empty() {
            String::new()
        } else {
            format!(" ({} unfinished, not analysed)", e.unfinished.len())
        }
    );
    for s in &e.metrics {
        let (scale, unit) = display_unit(&s.unit);
        let at = s
            .displacement
            .map_or(String::new(), |h| format!(" moved {:.4} mm", 1e3 * h));
        println!(
            "  {}{at} ({unit}): {} | {}",
            s.metric,
            spread_text(&s.conditions[0], scale),
            spread_text(&s.conditions[1], scale)
        );
        println!("    difference {}", verdict(&s.difference, scale, unit));
    }
}

pub fn main(args: Args) -> CliResult {
    let positive = [
        args.link_gap >= 0.0,
        args.column_width > 0.0,
        args.onset_depth > 0.0,
        args.vortex_cell > 0.0,
        args.slice_thickness > 0.0,
    ];
    if positive.contains(&false) || args.every == 0 || args.min_cluster == 0 {
        return Err(
            "--column-width, --onset-depth, --vortex-cell and --slice-thickness must be > 0, --link-gap ≥ 0, --every and --min-cluster ≥ 1"
                .into(),
        );
    }
    let options = MetricsOptions {
        params: BedParams {
            link_gap: args.link_gap,
            column_width: args.column_width,
            min_cluster: args.min_cluster,
            onset_depth: args.onset_depth,
            vortex_cell: args.vortex_cell,
        },
        every: args.every,
        figures: FigureOptions {
            snapshot_times: args.snapshot_times.clone(),
            phi_time: args.phi_time,
            slice_time: args.slice_time,
            slice_thickness: args.slice_thickness,
        },
    };
    if !args.against.is_empty() {
        if !is_ensemble(&args.dir) {
            return Err(format!(
                "--against compares ensembles: {} is not one (no members.json)",
                args.dir.display()
            ));
        }
        let name = args
            .dir
            .file_name()
            .map_or("ensemble".into(), |n| n.to_string_lossy().into_owned());
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| args.dir.with_file_name(format!("{name}-sensitivity")));
        let others: Vec<&std::path::Path> = args.against.iter().map(PathBuf::as_path).collect();
        let s = sensitivity(&args.dir, &others, &out, &options).map_err(|e| e.to_string())?;
        println!("base {} ({} members): {} over {:?}", s.base, s.members, s.key, s.values);
        for line in summary_lines(&s) {
            println!("{line}");
        }
        println!("wrote {} (open index.html)", out.display());
        return Ok(());
    }
    let out = args.out.clone().unwrap_or_else(|| default_out_dir(&args.dir));
    if is_ensemble(&args.dir) {
        let e = ensemble_metrics(&args.dir, &out, &options).map_err(|e| e.to_string())?;
        print_ensemble(&e);
    } else if is_pair(&args.dir) {
        let d = pair_metrics(&args.dir, &out, &options).map_err(|e| e.to_string())?;
        println!(
            "pair {} ({}): {} against {}",
            args.dir.display(),
            d.key,
            d.runs[1],
            d.runs[0]
        );
        for e in &d.events {
            println!(
                "  {:<20} {:>12} {:>12}  delay {}",
                e.metric,
                time(e.first),
                time(e.second),
                e.delay.map_or("none".into(), |x| format!("{x:+.3} s"))
            );
        }
        for l in &d.levels {
            let known: Vec<f64> = l.delay.iter().flatten().copied().collect();
            if let (Some(first), Some(last)) = (known.first(), known.last()) {
                println!(
                    "  {:<20} delay {first:+.3} s at the first of {} levels, {last:+.3} s at the last",
                    l.metric,
                    known.len()
                );
            }
        }
    } else {
        let c = metrics(&args.dir, &out, &options).map_err(|e| e.to_string())?;
        let s = &c.summary;
        println!(
            "{} analysed steps, d̄ = {:.3} mm, {} columns of {:.3} mm",
            s.steps.len(),
            1e3 * s.mean_diameter,
            s.columns,
            1e3 * s.column_width
        );
        if let Some(w) = s.last_wavelength {
            println!(
                "front wavelength at the last step {:.2} mm (mode {}, amplitude {:.2} mm)",
                1e3 * w.wavelength,
                w.mode,
                1e3 * w.amplitude
            );
        }
        print_events(&s.events);
    }
    println!("wrote {} (open index.html)", out.display());
    Ok(())
}
