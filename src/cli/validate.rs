//! `mush validate [NAME] [--list] [--json] [--tradeoff] [--calibrate]`: run the
//! melt-force validations, print measured vs expected with the error, and
//! fail (exit code 1) when any misses its tolerance.

use mush_engine::validate::{self, bounce, tradeoff, Check};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// One validation (see --list); none: every quick validation.
    pub name: Option<String>,
    /// List the validations and exit.
    #[arg(long)]
    pub list: bool,
    /// Print JSON instead of a table (for scripts).
    #[arg(long)]
    pub json: bool,
    /// Print the integrator speed–accuracy table (squeeze and bounce) instead.
    #[arg(long)]
    pub tradeoff: bool,
    /// Write the --tradeoff table into this Markdown file, between the
    /// `<!-- tradeoff:begin -->` and `<!-- tradeoff:end -->` markers.
    #[arg(long)]
    pub write: Option<std::path::PathBuf>,
    /// Calibrate the bounce roughness h_min/(R1+R2): golden-section search for
    /// the value that minimises the largest |e/e_dry − exp(−35/St)| over St ≥ 20.
    #[arg(long)]
    pub calibrate: bool,
    /// With --calibrate: `key=value` overrides of the bounce scene (repeatable),
    /// e.g. `--set contact.kn=3e2` to see how the calibration depends on k_n.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

pub fn main(args: Args) -> CliResult {
    if args.list {
        for v in validate::all() {
            println!("{:<10} {}", v.name, v.about);
        }
        return Ok(());
    }
    if args.calibrate {
        let (lo, hi, iterations) = (5e-4, 8e-3, 14);
        println!("golden-section search of h_min/(2R) in [{lo:e}, {hi:e}], {iterations} steps");
        println!(
            "{:>12} {:>22} {:>14}",
            "h_min/(2R)", "max |e - fit|, St>=20", "max e, St<=5"
        );
        let trials = bounce::calibrate(lo, hi, iterations, &args.set)?;
        let (best, scan) = trials.split_last().ok_or("the calibration made no trial")?;
        for t in scan {
            println!("{:>12.4e} {:>22.4} {:>14.4}", t.min_gap, t.misfit, t.low);
        }
        println!(
            "best: h_min/(2R) = {:.4e}, max |e/e_dry - exp(-35/St)| over St >= 20 = {:.4} (tolerance {}), max e/e_dry at St <= 5 = {:.4}",
            best.min_gap,
            best.misfit,
            bounce::TOLERANCE,
            best.low
        );
        return Ok(());
    }
    if args.tradeoff {
        return print_tradeoff(args.json, args.write.as_deref());
    }
    let chosen: Vec<&validate::Validation> = match &args.name {
        Some(name) => vec![validate::find(name).ok_or_else(|| {
            let names: Vec<&str> = validate::all().iter().map(|v| v.name).collect();
            format!("there is no validation \"{name}\"; valid: {}", names.join(", "))
        })?],
        None => validate::all().iter().collect(),
    };
    let mut failed = 0;
    let mut report = Vec::new();
    for v in chosen {
        let checks = (v.run)().map_err(|e| format!("validation {}: {e}", v.name))?;
        failed += checks.iter().filter(|c| !c.passed).count();
        if !args.json {
            println!("== {}: {}", v.name, v.about);
            for c in &checks {
                print_check(c);
            }
        }
        report.push(serde_json::json!({ "name": v.name, "checks": checks }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?);
    } else {
        println!("{failed} checks failed");
    }
    if failed > 0 {
        Err(format!("{failed} validation checks missed their tolerance"))
    } else {
        Ok(())
    }
}

fn print_check(c: &Check) {
    let error = if c.relative {
        format!("{:.3e} ({:.3}%)", c.error, 100.0 * c.error)
    } else {
        format!("{:.3e}", c.error)
    };
    println!(
        "  [{}] {:<72} measured {:<12.6e} expected {:<12.6e} error {:<22} tol {:<9.2e} {}",
        if c.passed { "ok" } else { "FAIL" },
        c.quantity,
        c.measured,
        c.expected,
        error,
        c.tolerance,
        c.note
    );
}

fn print_tradeoff(json: bool, write: Option<&std::path::Path>) -> CliResult {
    let rows = tradeoff::table()?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?);
        return Ok(());
    }
    let mut md = String::from(
        "| scene | integrator | dt (s) | steps | error | wall (s) | note |\n|---|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        let error = match r.error {
            Some(e) => format!("{e:.3e}"),
            None => "refused".into(),
        };
        let note = if r.error.is_none() {
            r.note.split(';').next().unwrap_or("").to_string()
        } else {
            r.note.clone()
        };
        md.push_str(&format!(
            "| {} | {} | {:.3e} | {} | {} | {:.3} | {} |\n",
            r.scene, r.integrator, r.dt, r.steps, error, r.wall_seconds, note
        ));
    }
    print!("{md}");
    if let Some(path) = write {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let (begin, end) = ("<!-- tradeoff:begin -->", "<!-- tradeoff:end -->");
        let (Some(a), Some(b)) = (text.find(begin), text.find(end)) else {
            return Err(format!("{} has no {begin} … {end} markers", path.display()));
        };
        let updated = format!("{}{begin}\n{md}{}", &text[..a], &text[b..]);
        std::fs::write(path, updated).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
