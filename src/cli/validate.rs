//! `mush validate [NAME] [--long] [--list] [--json] [--write FILE] [--tradeoff] [--calibrate]`:
//! run the validations of the registry, print measured vs expected with the
//! error, write their tables into a Markdown file's marked sections, and fail
//! (exit code 1) when any misses its tolerance.

use std::path::Path;

use mush_engine::validate::{self, bounce, sections, tradeoff, Check};

use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// One validation (see --list); none: every validation that is not long.
    pub name: Option<String>,
    /// Without NAME: the long validations too.
    #[arg(long)]
    pub long: bool,
    /// List the validations and exit.
    #[arg(long)]
    pub list: bool,
    /// Print JSON instead of a table (for scripts).
    #[arg(long)]
    pub json: bool,
    /// Print the integrator speed–accuracy table (squeeze and bounce) instead.
    #[arg(long)]
    pub tradeoff: bool,
    /// Write each validation's table into this Markdown file, between its
    /// `<!-- validate:NAME:begin -->` and `<!-- validate:NAME:end -->` markers
    /// (the prose around them is kept). Without NAME every section of the
    /// file is regenerated, and the trade-off table too when the file has
    /// `<!-- tradeoff:begin -->` … `<!-- tradeoff:end -->` markers (its plots
    /// go to figures/validation/ under the file's directory, unless --plot
    /// says where); with --tradeoff only the trade-off table.
    #[arg(long)]
    pub write: Option<std::path::PathBuf>,
    /// With --tradeoff: write the error-vs-dt plot here (SVG) and the
    /// error-vs-wall-time plot beside it (`_wall` added to the name).
    #[arg(long)]
    pub plot: Option<std::path::PathBuf>,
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
            let long = if v.long { " (long)" } else { "" };
            println!("{:<10} {}{long}", v.name, v.about);
        }
        return Ok(());
    }
    if args.calibrate {
        let (lo, hi, iterations) = (0.03, 0.5, 14);
        println!("golden-section search of the contact-film ratio h_c/δ_a in [{lo:e}, {hi:e}], {iterations} steps");
        println!(
            "{:>12} {:>22} {:>14}",
            "h_c/δ_a", "max |e - fit|, St>=20", "max e, St<=5"
        );
        let trials = bounce::calibrate(lo, hi, iterations, &args.set)?;
        let (best, scan) = trials.split_last().ok_or("the calibration made no trial")?;
        for t in scan {
            println!("{:>12.4e} {:>22.4} {:>14.4}", t.contact_film, t.misfit, t.low);
        }
        println!(
            "best: h_c/δ_a = {:.4e}, max |e/e_dry - exp(-35/St)| over St >= 20 = {:.4} (tolerance {}), max e/e_dry at St <= 5 = {:.4}",
            best.contact_film,
            best.misfit,
            bounce::TOLERANCE,
            best.low
        );
        return Ok(());
    }
    if args.tradeoff {
        return print_tradeoff(args.json, args.write.as_deref(), args.plot.as_deref());
    }
    let chosen: Vec<&validate::Validation> = match &args.name {
        Some(name) => vec![validate::find(name).ok_or_else(|| {
            let names: Vec<&str> = validate::all().iter().map(|v| v.name).collect();
            format!("there is no validation \"{name}\"; valid: {}", names.join(", "))
        })?],
        None => validate::all().iter().filter(|v| args.long || !v.long).collect(),
    };
    let document = match &args.write {
        Some(path) => Some(Document::read(path, &chosen, args.name.is_some())?),
        None => None,
    };
    let mut failed = 0;
    let mut report = Vec::new();
    let mut tables = Vec::new();
    for v in chosen {
        let checks = (v.run)().map_err(|e| format!("validation {}: {e}", v.name))?;
        failed += checks.iter().filter(|c| !c.passed).count();
        if !args.json {
            println!("== {}: {}", v.name, v.about);
            for c in &checks {
                print_check(c);
            }
        }
        tables.push((v.name, sections::table(v, &checks)));
        report.push(serde_json::json!({ "name": v.name, "checks": checks }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?);
    } else {
        println!("{failed} checks failed");
    }
    if let Some(document) = document {
        document.write(&tables)?;
        if document.has_tradeoff && args.name.is_none() {
            print_tradeoff(false, Some(&document.path), args.plot.as_deref())?;
        }
    }
    if failed > 0 {
        Err(format!("{failed} validation checks missed their tolerance"))
    } else {
        Ok(())
    }
}

/// A Markdown file whose marked sections `--write` regenerates.
struct Document {
    path: std::path::PathBuf,
    text: String,
    has_tradeoff: bool,
}

impl Document {
    /// Read `path` and check its sections against the registry before any
    /// validation runs: a section that names no validation is an error, and
    /// so is a requested validation (`named`) without a section; validations
    /// without a section are listed.
    fn read(path: &Path, chosen: &[&validate::Validation], named: bool) -> Result<Document, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let present = sections::names_in(&text);
        if let Some(unknown) = present.iter().find(|n| validate::find(n).is_none()) {
            return Err(format!(
                "{} has a section {} that names no validation; valid names: see `mush validate --list`",
                path.display(),
                sections::begin_marker(unknown)
            ));
        }
        let missing: Vec<&str> = chosen
            .iter()
            .map(|v| v.name)
            .filter(|n| !present.iter().any(|p| p == n))
            .collect();
        if named && !missing.is_empty() {
            return Err(format!(
                "{} has no section for {0}: add {} and {} where its table belongs",
                path.display(),
                sections::begin_marker(missing[0]),
                sections::end_marker(missing[0])
            ));
        }
        if !missing.is_empty() {
            eprintln!(
                "note: {} has no section for {} (add <!-- validate:NAME:begin --> and <!-- validate:NAME:end --> where each table belongs)",
                path.display(),
                missing.join(", ")
            );
        }
        let has_tradeoff = text.contains(TRADEOFF_BEGIN) && text.contains(TRADEOFF_END);
        Ok(Document {
            path: path.to_path_buf(),
            text,
            has_tradeoff,
        })
    }

    /// Fill the sections of the tables that were made and write the file.
    fn write(&self, tables: &[(&str, String)]) -> Result<(), String> {
        let mut text = self.text.clone();
        let mut written = 0;
        for (name, table) in tables {
            if sections::names_in(&text).iter().any(|n| n == name) {
                text = sections::fill(&text, name, table).map_err(|e| format!("{}: {e}", self.path.display()))?;
                written += 1;
            }
        }
        std::fs::write(&self.path, text).map_err(|e| format!("cannot write {}: {e}", self.path.display()))?;
        println!("wrote {written} tables into {}", self.path.display());
        Ok(())
    }
}

const TRADEOFF_BEGIN: &str = "<!-- tradeoff:begin -->";
const TRADEOFF_END: &str = "<!-- tradeoff:end -->";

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

fn print_tradeoff(json: bool, write: Option<&Path>, plot: Option<&Path>) -> CliResult {
    let rows = tradeoff::table()?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?);
        return Ok(());
    }
    let mut md = String::from(
        "| scene | integrator | dt (s) | steps | error | vs fit | wall (s), median of 3 | note |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        let (error, note) = match r.error {
            Some(e) => (format!("{e:.3e}"), r.note.clone()),
            None => {
                let what = if r.note.contains("exceeds") {
                    "refused"
                } else {
                    "failed"
                };
                (what.to_string(), r.note.split(';').next().unwrap_or("").to_string())
            }
        };
        let fit = r.fit_error.map(|e| format!("{e:.4}")).unwrap_or_else(|| "–".into());
        md.push_str(&format!(
            "| {} | {} | {:.3e} | {} | {} | {} | {:.4} | {} |\n",
            r.scene, r.integrator, r.dt, r.steps, error, fit, r.wall_seconds, note
        ));
    }
    print!("{md}");
    let plot = plot.map(Path::to_path_buf).or_else(|| {
        write.map(|md| {
            md.parent()
                .unwrap_or(Path::new("."))
                .join("figures/validation/tradeoff.svg")
        })
    });
    if let Some(path) = &plot {
        write_tradeoff_plots(&rows, path)?;
    }
    if let Some(path) = write {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let (begin, end) = (TRADEOFF_BEGIN, TRADEOFF_END);
        let (Some(a), Some(b)) = (text.find(begin), text.find(end)) else {
            return Err(format!("{} has no {begin} … {end} markers", path.display()));
        };
        let updated = format!("{}{begin}\n{md}{}", &text[..a], &text[b..]);
        std::fs::write(path, updated).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}

/// Two log–log figures of the trade: error vs dt (at `path`) and error vs
/// median wall time (beside it, `_wall` added to the stem). One colour per
/// integrator, one line style per scene; refused runs are not drawn.
fn write_tradeoff_plots(rows: &[tradeoff::Row], path: &Path) -> CliResult {
    use mush_analysis::plots::{Axis, Color, Mark, Series, XyChart};
    let colour = |scheme: &str| match scheme {
        "explicit" => Color::RED,
        "pairwise_implicit" => Color::BLUE,
        _ => Color::GREEN,
    };
    let mut scenes: Vec<&str> = Vec::new();
    for r in rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
    }
    let ran: Vec<&tradeoff::Row> = rows.iter().filter(|r| r.error.is_some_and(|e| e > 0.0)).collect();
    if ran.is_empty() {
        return Err("the trade-off table has no run to plot".into());
    }
    let decade_range = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = values.fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil()))
    };
    let (e_lo, e_hi) = decade_range(&mut ran.iter().map(|r| r.error.unwrap_or(1.0)));
    // (title, x label, file suffix, x of a row)
    type Figure = (&'static str, &'static str, &'static str, fn(&tradeoff::Row) -> f64);
    let figures: [Figure; 2] = [
        ("Lubrication integrators: error vs dt", "dt (s)", "", |r| r.dt),
        (
            "Lubrication integrators: error vs wall time",
            "wall time per run, median of 3 (s)",
            "_wall",
            |r| r.wall_seconds.max(1e-5),
        ),
    ];
    // Short legend names; the pairwise line is drawn wide under the others
    // because on a single film it gives the same numbers as CG.
    let short_scene = |scene: &str| {
        scene
            .replace("squeeze sphere–wall", "squeeze")
            .replace("bounce St = ", "bounce St")
    };
    let short_scheme = |scheme: &str| match scheme {
        "explicit" => ("explicit", 1.5),
        "pairwise_implicit" => ("pairwise", 4.0),
        _ => ("CG", 1.5),
    };
    for (title, x_label, suffix, x_of) in figures {
        let (x_lo, x_hi) = decade_range(&mut ran.iter().map(|r| x_of(r)));
        let mut chart = XyChart::new(title, Axis::log(x_label, x_lo, x_hi), Axis::log("error", e_lo, e_hi));
        chart.width = 900.0;
        for (k, scene) in scenes.iter().enumerate() {
            for scheme in ["pairwise_implicit", "explicit", "conjugate_gradient"] {
                // Joined in order of dt in both figures.
                let mut runs: Vec<&&tradeoff::Row> = ran
                    .iter()
                    .filter(|r| r.scene == *scene && r.integrator == scheme)
                    .collect();
                if runs.is_empty() {
                    continue;
                }
                runs.sort_by(|a, b| a.dt.total_cmp(&b.dt));
                let points: Vec<(f64, f64)> = runs.iter().map(|r| (x_of(r), r.error.unwrap_or(f64::NAN))).collect();
                let (name, width) = short_scheme(scheme);
                chart.series.push(Series {
                    label: Some(format!("{}, {name}", short_scene(scene))),
                    points: points.clone(),
                    color: colour(scheme),
                    mark: Mark::Line {
                        width,
                        dashed: k % 2 == 1,
                    },
                });
                chart.series.push(Series {
                    label: None,
                    points,
                    color: colour(scheme),
                    mark: Mark::Points { radius: 3.0 },
                });
            }
        }
        let file = match suffix {
            "" => path.to_path_buf(),
            _ => {
                let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("tradeoff");
                path.with_file_name(format!("{stem}{suffix}.svg"))
            }
        };
        if let Some(dir) = file.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        chart
            .write(&file)
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        println!("wrote {}", file.display());
    }
    Ok(())
}
