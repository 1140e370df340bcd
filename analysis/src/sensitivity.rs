//! `mush metrics BASE --against OTHER …`: whether a scene key the paper does not state (k_n,
//! h_min, the drag law, the grid, dt, the tank height …) moves the ensembles' delays by more
//! than the realization scatter. BASE and each OTHER are `mush ensemble` directories varying
//! the same key over the same two values; each OTHER differs from BASE in its scene.
//!
//! * **the keys**: those whose values differ between the scenes of the first finished member's
//!   first run of BASE and of OTHER (every key of the recorded, canonical scene; the regions'
//!   seeds, the varied key and the scene's description left out);
//! * **the delays**: every time metric of `mush metrics ENSEMBLE` ([`crate::ensemble_metrics`]),
//!   as the members' differences second − first; the distance metrics are timed at the same
//!   displacements in every ensemble (ten up to the smallest total movement of every run of
//!   them all), so that their delays compare;
//! * **the change** of a delay: OTHER's mean delay − BASE's. It **exceeds the scatter** when
//!   |change| > the realization scatter of the delay, the members' standard deviation of the
//!   delay pooled over the two ensembles, √((s_B² + s_O²)/2); it **exceeds 2 se** when
//!   |change| > 2 √(se_B² + se_O²), a two-sample screening (the ensembles' beds differ, so
//!   the members do not pair).
//!
//! Outputs: `sensitivity.json`, `sensitivity.svg` (each delay's change with ± the scatter, one
//! column per OTHER ensemble), `index.html`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::bed_metrics::BedParams;
use crate::ensemble_metrics::{aggregate_at, common_displacements, load, LoadedEnsemble, MetricStats};
use crate::ensemble_stats::{display_unit, Spread};
use crate::figure_index::{index_html, Entry};
use crate::paper_figures::delay_text;
use crate::plots::{literal, Annotation, Axis, Color, Mark, Series, XyChart};
use crate::run_analysis::AnalyzeError;
use crate::run_metrics::MetricsOptions;

/// A scene key whose value differs between BASE and an OTHER ensemble (None: not in that scene).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyChange {
    pub key: String,
    pub base: Option<String>,
    pub other: Option<String>,
}

/// The change of one delay from BASE to an OTHER ensemble.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayChange {
    pub metric: String,
    /// For a distance metric, its series and displacement (m).
    pub series: Option<String>,
    pub displacement: Option<f64>,
    /// The members' delays (s) in each ensemble.
    pub base: Spread,
    pub other: Spread,
    /// other − base mean delay (s).
    pub change: Option<f64>,
    /// √((s_B² + s_O²)/2) (s).
    pub scatter: Option<f64>,
    /// √(se_B² + se_O²) (s).
    pub standard_error: Option<f64>,
    pub exceeds_scatter: Option<bool>,
    pub exceeds_two_standard_errors: Option<bool>,
}

/// One OTHER ensemble against BASE.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub ensemble: String,
    /// The keys that differ, and their one-line label (`key: base → other; …`).
    pub keys: Vec<KeyChange>,
    pub label: String,
    pub members: usize,
    pub delays: Vec<DelayChange>,
    /// The delays whose change exceeds the scatter.
    pub moved: Vec<String>,
}

/// `sensitivity.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Sensitivity {
    pub base: String,
    pub members: usize,
    /// The key varied within each member and its two values (the delay is second − first).
    pub key: String,
    pub values: Vec<String>,
    pub parameters: BedParams,
    /// The displacements the distance metrics are timed at, per series (m).
    pub displacements: BTreeMap<String, Vec<f64>>,
    pub definitions: Vec<String>,
    pub comparisons: Vec<Comparison>,
    pub files: Vec<String>,
}

fn definitions() -> Vec<String> {
    vec![
        "keys: the scene keys whose values differ between the first finished member's first run of the base ensemble and of the other (seeds, the varied key and the description left out)".into(),
        "delay: second − first of each member, for every time metric; the distance metrics at the same displacements in every ensemble".into(),
        "change: the other ensemble's mean delay − the base's".into(),
        "scatter: the members' standard deviation of the delay pooled over the two ensembles, sqrt((s_B² + s_O²)/2); the change exceeds it when |change| > scatter".into(),
        "2 se: |change| > 2 sqrt(se_B² + se_O²), two-sample (the ensembles' beds differ)".into(),
    ]
}

/// Every key of a TOML value as a dotted path (array elements by index) with its value as text.
fn flatten(prefix: &str, value: &toml::Value, out: &mut BTreeMap<String, String>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match value {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&join(k), v, out);
            }
        }
        toml::Value::Array(a) if a.iter().any(|v| v.is_table()) => {
            for (k, v) in a.iter().enumerate() {
                flatten(&join(&k.to_string()), v, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// Whether a key is left out of the comparison of two ensembles' scenes varying `varied`.
fn ignored(key: &str, varied: &str) -> bool {
    let seed = key.starts_with("initial.region.") && key.ends_with(".seed");
    seed || key == varied || key == "description"
}

/// The keys whose values differ between two scene texts (TOML), in key order.
pub fn scene_differences(base: &str, other: &str, varied: &str) -> Result<Vec<KeyChange>, String> {
    let parse = |text: &str| -> Result<BTreeMap<String, String>, String> {
        let value: toml::Value = toml::from_str(text).map_err(|e| format!("a recorded scene is not TOML ({e})"))?;
        let mut out = BTreeMap::new();
        flatten("", &value, &mut out);
        Ok(out)
    };
    let (a, b) = (parse(base)?, parse(other)?);
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    Ok(keys
        .into_iter()
        .filter(|k| !ignored(k, varied))
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| KeyChange {
            key: k.clone(),
            base: a.get(k).cloned(),
            other: b.get(k).cloned(),
        })
        .collect())
}

fn label(keys: &[KeyChange]) -> String {
    if keys.is_empty() {
        return "no scene key differs".into();
    }
    let side = |v: &Option<String>| v.clone().unwrap_or_else(|| "(absent)".into());
    keys.iter()
        .map(|k| format!("{}: {} → {}", k.key, side(&k.base), side(&k.other)))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The change of each delay between two ensembles' statistics (the metrics in the same order).
pub fn delay_changes(base: &[MetricStats], other: &[MetricStats]) -> Vec<DelayChange> {
    base.iter()
        .filter(|b| b.unit == "s")
        .filter_map(|b| {
            let o = other.iter().find(|o| o.metric == b.metric)?;
            let (sb, so) = (b.difference.difference, o.difference.difference);
            let change = so.mean.zip(sb.mean).map(|(o, b)| o - b);
            let scatter = sb.sd.zip(so.sd).map(|(x, y)| (0.5 * (x * x + y * y)).sqrt());
            let standard_error = sb.se.zip(so.se).map(|(x, y)| (x * x + y * y).sqrt());
            Some(DelayChange {
                metric: b.metric.clone(),
                series: b.series.clone(),
                displacement: b.displacement,
                base: sb,
                other: so,
                change,
                scatter,
                standard_error,
                exceeds_scatter: change.zip(scatter).map(|(c, s)| c.abs() > s),
                exceeds_two_standard_errors: change.zip(standard_error).map(|(c, s)| c.abs() > 2.0 * s),
            })
        })
        .collect()
}

fn read_scene(run: &Path) -> Result<String, AnalyzeError> {
    let path = run.join("scene.toml");
    std::fs::read_to_string(&path).map_err(|e| AnalyzeError::Write(format!("{}: cannot read it ({e})", path.display())))
}

/// The changes of every comparison, as a chart: one column per OTHER ensemble, each delay's
/// change (points, coloured by its series) with ± the scatter (bars).
fn chart(comparisons: &[Comparison]) -> Option<XyChart> {
    let values: Vec<f64> = comparisons
        .iter()
        .flat_map(|c| c.delays.iter())
        .filter_map(|d| Some([d.change? - d.scatter?, d.change? + d.scatter?]))
        .flatten()
        .collect();
    if values.is_empty() {
        return None;
    }
    let (lo, hi) = values.iter().fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let pad = if hi > lo { 0.08 * (hi - lo) } else { 1e-3 };
    // One line of label per ensemble above the data.
    let line = 0.05 * (hi - lo + 2.0 * pad);
    let top = hi + pad + line * comparisons.len() as f64;
    let mut chart = XyChart::new(
        "Change of each delay from the base ensemble (± the realization scatter)",
        Axis::linear(
            "ensemble (numbered as listed at the top)",
            0.5,
            comparisons.len() as f64 + 0.5,
        ),
        Axis::linear("change of the delay (s)", lo - pad, top),
    );
    chart.width = 960.0;
    let groups = ["events", "plume_front", "front_median", "cavity_roof"];
    for (g, group) in groups.iter().enumerate() {
        let mut points = Vec::new();
        let mut bars = Vec::new();
        for (k, c) in comparisons.iter().enumerate() {
            let of_group: Vec<&DelayChange> = c
                .delays
                .iter()
                .filter(|d| d.series.as_deref().unwrap_or("events") == *group)
                .collect();
            for (j, d) in of_group.iter().enumerate() {
                let (Some(m), Some(s)) = (d.change, d.scatter) else {
                    continue;
                };
                let x = k as f64 + 1.0 - 0.3 + 0.15 * g as f64 + 0.1 * j as f64 / of_group.len().max(1) as f64;
                points.push((x, m));
                bars.extend([(x, m - s), (x, m + s), (f64::NAN, f64::NAN)]);
            }
        }
        if points.is_empty() {
            continue;
        }
        chart
            .series
            .push(Series::points(&literal(group), points, Color::palette(g), 3.5));
        chart.series.push(Series {
            label: None,
            points: bars,
            color: Color::palette(g),
            mark: Mark::Line {
                width: 1.2,
                dashed: false,
            },
        });
    }
    chart.series.push(Series {
        label: None,
        points: vec![(0.5, 0.0), (comparisons.len() as f64 + 0.5, 0.0)],
        color: Color::GREY,
        mark: Mark::Line {
            width: 0.8,
            dashed: false,
        },
    });
    for (k, c) in comparisons.iter().enumerate() {
        chart.annotations.push(Annotation {
            at: (0.55, top - line * (k as f64 + 0.7)),
            text: format!("{}: {}", k + 1, literal(&c.label)),
            color: Color(60, 60, 60),
        });
        // The ensemble's number under its column.
        chart.annotations.push(Annotation {
            at: (k as f64 + 1.1, lo - 0.6 * pad),
            text: format!("{}", k + 1),
            color: Color::BLACK,
        });
    }
    Some(chart)
}

/// Compares every ensemble of `others` with `base` and writes the result into `out_dir`.
pub fn sensitivity(
    base: &Path,
    others: &[&Path],
    out_dir: &Path,
    options: &MetricsOptions,
) -> Result<Sensitivity, AnalyzeError> {
    let b = load(base, options)?;
    let o: Vec<LoadedEnsemble> = others.iter().map(|d| load(d, options)).collect::<Result<_, _>>()?;
    for (dir, e) in others.iter().zip(&o) {
        if (&e.plan.key, &e.plan.values) != (&b.plan.key, &b.plan.values) {
            return Err(AnalyzeError::Write(format!(
                "{} varies {} over {:?}, {} varies {} over {:?}: their delays do not compare",
                dir.display(),
                e.plan.key,
                e.plan.values,
                base.display(),
                b.plan.key,
                b.plan.values
            )));
        }
    }
    let all: Vec<&[[crate::run_metrics::Computed; 2]]> = std::iter::once(b.runs.as_slice())
        .chain(o.iter().map(|e| e.runs.as_slice()))
        .collect();
    let displacements = common_displacements(&all);
    let base_stats = aggregate_at(&b.runs, &displacements);
    let base_scene = read_scene(&b.first_run)?;
    let mut comparisons = Vec::new();
    for (dir, e) in others.iter().zip(&o) {
        let keys =
            scene_differences(&base_scene, &read_scene(&e.first_run)?, &b.plan.key).map_err(AnalyzeError::Write)?;
        let delays = delay_changes(&base_stats, &aggregate_at(&e.runs, &displacements));
        comparisons.push(Comparison {
            ensemble: dir.display().to_string(),
            label: label(&keys),
            keys,
            members: e.runs.len(),
            moved: delays
                .iter()
                .filter(|d| d.exceeds_scatter == Some(true))
                .map(|d| d.metric.clone())
                .collect(),
            delays,
        });
    }
    let mut outputs: Vec<(String, Vec<u8>)> = Vec::new();
    let mut entries = Vec::new();
    let mut notes = Vec::new();
    match chart(&comparisons) {
        Some(c) => {
            outputs.push(("sensitivity.svg".into(), c.to_svg().into_bytes()));
            entries.push(Entry {
                file: "sensitivity.svg".into(),
                caption: "The change of each delay from the base ensemble in each other ensemble, with ± the realization scatter of the delay.".into(),
            });
        }
        None => notes.push("sensitivity.svg: no delay is defined with a spread in both ensembles".into()),
    }
    let (scale, unit) = display_unit("s");
    let mut lines = vec![format!(
        "Base {} ({} members), {} over {:?}: the delay is second − first.",
        base.display(),
        b.runs.len(),
        b.plan.key,
        b.plan.values
    )];
    for c in &comparisons {
        lines.push(format!(
            "{} ({} members; {}): {} of {} delays move by more than the scatter{}",
            c.ensemble,
            c.members,
            c.label,
            c.moved.len(),
            c.delays.len(),
            if c.moved.is_empty() {
                String::new()
            } else {
                format!(" ({})", c.moved.join(", "))
            }
        ));
        for d in &c.delays {
            if let (Some(m), Some(s)) = (d.change, d.scatter) {
                lines.push(format!(
                    "  {}: change {:+.3} {unit}, scatter {:.3} {unit}",
                    d.metric,
                    m * scale,
                    s * scale
                ));
            }
        }
    }
    lines.extend(definitions());
    let page = index_html(
        "sensitivity of the delays",
        &lines,
        &entries,
        &notes,
        &[Entry {
            file: "sensitivity.json".into(),
            caption: "every delay's change, its scatter and its tests".into(),
        }],
    );
    outputs.push(("index.html".into(), page.into_bytes()));
    let names = ["plume_front", "front_median", "cavity_roof"];
    let mut result = Sensitivity {
        base: base.display().to_string(),
        members: b.runs.len(),
        key: b.plan.key.clone(),
        values: b.plan.values.clone(),
        parameters: options.params,
        displacements: names
            .iter()
            .zip(displacements)
            .map(|(n, d)| (n.to_string(), d))
            .collect(),
        definitions: definitions(),
        comparisons,
        files: Vec::new(),
    };
    result.files = outputs.iter().map(|(n, _)| n.clone()).collect();
    result.files.push("sensitivity.json".into());
    let json = serde_json::to_string_pretty(&result).map_err(|e| AnalyzeError::Write(e.to_string()))?;
    outputs.push(("sensitivity.json".into(), (json + "\n").into_bytes()));
    crate::run_analysis::write_outputs(out_dir, &outputs, "sensitivity.json")?;
    Ok(result)
}

/// One line per comparison for the terminal: the keys and the delays they move.
pub fn summary_lines(s: &Sensitivity) -> Vec<String> {
    let mut out = Vec::new();
    for c in &s.comparisons {
        out.push(format!("{} — {}", c.ensemble, c.label));
        for d in &c.delays {
            let (Some(m), Some(sc)) = (d.change, d.scatter) else {
                continue;
            };
            let at = d
                .displacement
                .map_or(String::new(), |h| format!(" (moved {:.4} mm)", 1e3 * h));
            out.push(format!(
                "  {}{at}: change {} vs scatter {}: {}",
                d.metric,
                delay_text(m),
                delay_text(sc).trim_start_matches('+'),
                if d.exceeds_scatter == Some(true) {
                    "moves it"
                } else {
                    "within the scatter"
                }
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenes_differ_in_the_keys_changed_not_in_seeds_or_the_varied_key() {
        let base = "name = \"a\"\ndescription = \"x\"\n[contact]\nkn = 1000.0\nen = 0.7\n[[initial.region]]\nseed = 1\ncount = 5\n[lubrication]\nenabled = true\n";
        let other = "name = \"a\"\ndescription = \"y\"\n[contact]\nkn = 10000.0\nen = 0.7\n[[initial.region]]\nseed = 2\ncount = 5\n[lubrication]\nenabled = false\nmin_gap = 0.001\n";
        let d = scene_differences(base, other, "lubrication.enabled").unwrap();
        assert_eq!(
            d,
            vec![
                KeyChange {
                    key: "contact.kn".into(),
                    base: Some("1000.0".into()),
                    other: Some("10000.0".into()),
                },
                KeyChange {
                    key: "lubrication.min_gap".into(),
                    base: None,
                    other: Some("0.001".into()),
                },
            ]
        );
        assert_eq!(
            label(&d),
            "contact.kn: 1000.0 → 10000.0; lubrication.min_gap: (absent) → 0.001"
        );
    }
}
