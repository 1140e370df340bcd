//! `mush metrics ENSEMBLE`: the run metrics of every finished member of an ensemble (the
//! output directory of `mush ensemble`, [`crate::ensemble_members`]) aggregated over the
//! realizations: each metric's spread per condition, and each paired difference (for the
//! times, the delay second − first) with its tests ([`crate::ensemble_stats`]).
//!
//! The metrics of a member's runs are those of `mush metrics RUN` ([`crate::run_metrics`]):
//! the events (plume onset, plume at half the tank, cavity roof at the bed top), the last
//! dominant wavelength and the largest amplitude of the front, the cavity's rise speed, and,
//! for the plume front, the bed front median and the cavity roof, the time each run has first
//! moved by Δ from where it started (the fronts down, the roof up) at ten Δ up to the smallest
//! total movement of every run of the ensemble (`front_median_moved01` … `_moved10`, each Δ
//! in `ensemble.json` `displacement`), and the furthest each has moved (`…_moved_furthest`, m).
//! Displacements, not heights: the realizations start at
//! different heights (the two runs of a member at the same), and in a short run the fronts
//! move less than that scatter, so no height is reached by every run.
//!
//! Outputs: `ensemble.json`, `ensemble.parquet` (one row per member, condition and metric:
//! `member`, `seed`, `condition`, `metric`, `value`, null where a run does not reach it; the
//! condition `difference` holds second − first), `delays.svg` (the delays against the
//! displacement, with error bars), `event_delays.svg` (when a member reaches an event in both runs),
//! `index.html`.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use serde::Serialize;

use crate::bed_metrics::{crossing_time, BedParams};
use crate::ensemble_members::EnsembleMembers;
use crate::ensemble_stats::{difference, display_unit, spread, verdict, Difference, Spread};
use crate::figure_index::{index_html, Entry};
use crate::plots::{literal, Annotation, Axis, Color, Mark, Series, XyChart};
use crate::run_analysis::AnalyzeError;
use crate::run_metrics::{common_levels, compute, level_series, pair_runs, Computed, MetricsOptions};

/// Displacements per moving series.
const LEVELS: usize = 10;

/// One metric's statistics over the ensemble.
#[derive(Debug, Clone, Serialize)]
pub struct MetricStats {
    pub metric: String,
    pub unit: String,
    /// For a displacement metric, its series (`plume_front`, `front_median`, `cavity_roof`)
    /// and the displacement Δ from the run's first value (m).
    pub series: Option<String>,
    pub displacement: Option<f64>,
    /// The spread in each condition, over the members that define the metric there.
    pub conditions: Vec<Spread>,
    /// second − first over the members that define it in both.
    pub difference: Difference,
    /// Each member's (first, second) values, in the member order of `members`.
    pub values: Vec<[Option<f64>; 2]>,
}

/// `ensemble.json`.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleMetrics {
    pub ensemble: String,
    pub scene: String,
    pub key: String,
    /// `key=value` of the two conditions, in order.
    pub conditions: Vec<String>,
    /// The finished members analysed: (seed, directory).
    pub members: Vec<(u64, String)>,
    /// Seeds of members not finished (not analysed).
    pub unfinished: Vec<u64>,
    pub parameters: BedParams,
    pub every: u64,
    pub statistics: Vec<String>,
    pub metrics: Vec<MetricStats>,
    pub files: Vec<String>,
}

/// How the spread and the tests are defined, as sentences.
fn statistics() -> Vec<String> {
    vec![
        "spread: n members, mean, sample standard deviation sd = sqrt(Σ(x − mean)²/(n − 1)), standard error se = sd/√n".into(),
        "difference: second − first of the members that define the metric in both conditions (for a time: the delay)".into(),
        "paired test: |mean difference| > 2 se of the differences".into(),
        "scatter: the realization-to-realization sd of the metric within a condition, pooled over both conditions on the same members, sqrt((sd₁² + sd₂²)/2); the difference exceeds the scatter when |mean| > scatter".into(),
    ]
}

/// The scalar metrics of a run, with their units (the displacement metrics are added by the caller).
fn scalar_metrics(c: &Computed) -> Vec<(&'static str, &'static str, Option<f64>)> {
    let s = &c.summary;
    vec![
        ("plume_onset", "s", s.events.plume_onset),
        ("plume_half_tank", "s", s.events.plume_half_tank),
        ("cavity_reaches_top", "s", s.events.cavity_reaches_top),
        ("wavelength_last", "m", s.last_wavelength.map(|w| w.wavelength)),
        (
            "wavelength_peak_amplitude",
            "m",
            s.peak_wavelength.map(|(_, w)| w.amplitude),
        ),
        (
            "cavity_rise_speed",
            "m/s",
            s.cavity.as_ref().and_then(|c| c.rise).map(|r| r.0),
        ),
    ]
}

/// A run's plume front, bed front median and cavity roof as the distance moved from their first
/// finite value, in their direction of motion (down for the fronts, up for the roof).
/// Named (time, distance moved) series.
type MovedSeries = Vec<(&'static str, Vec<(f64, f64)>)>;

fn moved_series(c: &Computed) -> MovedSeries {
    level_series(c)
        .into_iter()
        .map(|(name, s, rising)| {
            let first = s.iter().map(|p| p.1).find(|v| v.is_finite());
            let moved = s
                .iter()
                .map(|&(t, v)| {
                    let d = first.map_or(f64::NAN, |f| if rising { v - f } else { f - v });
                    (t, d)
                })
                .collect();
            (name, moved)
        })
        .collect()
}

/// A metric before its statistics: name, unit, series and displacement (for a distance
/// metric), every member's (first, second) values.
type Row = (String, String, Option<String>, Option<f64>, Vec<[Option<f64>; 2]>);

/// The displacements of each moving series (plume front, bed front median, cavity roof) at
/// which every run of every ensemble of `ensembles` is timed: [`LEVELS`] up to the smallest
/// total movement of them all (none for a series some run does not move along).
pub fn common_displacements(ensembles: &[&[[Computed; 2]]]) -> [Vec<f64>; 3] {
    let series: Vec<MovedSeries> = ensembles
        .iter()
        .flat_map(|runs| runs.iter().flat_map(|p| [moved_series(&p[0]), moved_series(&p[1])]))
        .collect();
    std::array::from_fn(|k| {
        let all: Vec<&[(f64, f64)]> = series.iter().map(|s| s[k].1.as_slice()).collect();
        if all.is_empty() {
            Vec::new()
        } else {
            common_levels(&all, true, LEVELS)
        }
    })
}

/// The statistics of the members' computed runs (`runs[m] = [first, second]`), the moving
/// series timed at the distances every run of this ensemble moves.
pub fn aggregate(runs: &[[Computed; 2]]) -> Vec<MetricStats> {
    aggregate_at(runs, &common_displacements(&[runs]))
}

/// [`aggregate`] with the moving series timed at the given displacements (per series, m).
pub fn aggregate_at(runs: &[[Computed; 2]], displacements: &[Vec<f64>; 3]) -> Vec<MetricStats> {
    let mut rows: Vec<Row> = Vec::new();
    if let Some(first) = runs.first() {
        for (k, (name, unit, _)) in scalar_metrics(&first[0]).into_iter().enumerate() {
            let values = runs
                .iter()
                .map(|pair| [scalar_metrics(&pair[0])[k].2, scalar_metrics(&pair[1])[k].2])
                .collect();
            rows.push((name.into(), unit.into(), None, None, values));
        }
        let series: Vec<[_; 2]> = runs
            .iter()
            .map(|p| [moved_series(&p[0]), moved_series(&p[1])])
            .collect();
        for k in 0..3 {
            let name = series[0][0][k].0;
            let furthest = |s: &[(f64, f64)]| {
                let m = s
                    .iter()
                    .map(|p| p.1)
                    .filter(|v| v.is_finite())
                    .fold(f64::NEG_INFINITY, f64::max);
                m.is_finite().then_some(m)
            };
            rows.push((
                format!("{name}_moved_furthest"),
                "m".into(),
                None,
                None,
                series
                    .iter()
                    .map(|p| [furthest(&p[0][k].1), furthest(&p[1][k].1)])
                    .collect(),
            ));
            for (j, &moved) in displacements[k].iter().enumerate() {
                let values = series
                    .iter()
                    .map(|p| {
                        [
                            crossing_time(&p[0][k].1, moved, true),
                            crossing_time(&p[1][k].1, moved, true),
                        ]
                    })
                    .collect();
                rows.push((
                    format!("{name}_moved{:02}", j + 1),
                    "s".into(),
                    Some(name.into()),
                    Some(moved),
                    values,
                ));
            }
        }
    }
    rows.into_iter()
        .map(|(metric, unit, series, displacement, values)| {
            let pairs: Vec<(Option<f64>, Option<f64>)> = values.iter().map(|v| (v[0], v[1])).collect();
            let condition = |i: usize| spread(&values.iter().filter_map(|v| v[i]).collect::<Vec<_>>());
            MetricStats {
                metric,
                unit,
                series,
                displacement,
                conditions: vec![condition(0), condition(1)],
                difference: difference(&pairs),
                values,
            }
        })
        .collect()
}

fn table(members: &[(u64, String)], conditions: &[String], metrics: &[MetricStats]) -> Result<Vec<u8>, String> {
    let fail = |e: &dyn std::fmt::Display| format!("cannot encode the ensemble table ({e})");
    let (mut member, mut seed, mut condition, mut metric, mut value) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (m, (s, _)) in members.iter().enumerate() {
        for stats in metrics {
            let v = stats.values[m];
            let d = v[0].zip(v[1]).map(|(a, b)| b - a);
            for (c, x) in [(&conditions[0], v[0]), (&conditions[1], v[1])]
                .into_iter()
                .chain([(&"difference".to_string(), d)])
            {
                member.push(m as u32);
                seed.push(*s);
                condition.push(c.clone());
                metric.push(stats.metric.clone());
                value.push(x);
            }
        }
    }
    let schema = Arc::new(Schema::new(vec![
        Field::new("member", DataType::UInt32, false),
        Field::new("seed", DataType::UInt64, false),
        Field::new("condition", DataType::Utf8, false),
        Field::new("metric", DataType::Utf8, false),
        Field::new("value", DataType::Float64, true),
    ]));
    let arrays: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from(member)),
        Arc::new(UInt64Array::from(seed)),
        Arc::new(StringArray::from(condition)),
        Arc::new(StringArray::from(metric)),
        Arc::new(Float64Array::from(value)),
    ];
    let batch = RecordBatch::try_new(Arc::clone(&schema), arrays).map_err(|e| fail(&e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(|e| fail(&e))?))
        .build();
    let mut writer = ArrowWriter::try_new(Vec::new(), schema, Some(props)).map_err(|e| fail(&e))?;
    writer.write(&batch).map_err(|e| fail(&e))?;
    writer.into_inner().map_err(|e| fail(&e))
}

/// Padded (min, max) of finite values, 0 included.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let pad = if hi > lo { 0.08 * (hi - lo) } else { 1e-3 };
    (lo - pad, hi + pad)
}

/// Vertical bars from mean − h to mean + h at each x (one polyline per bar).
fn bars(label: &str, centres: &[(f64, f64, f64)], color: Color, width: f64, dashed: bool) -> Series {
    let mut points = Vec::new();
    for &(x, m, h) in centres {
        points.extend([(x, m - h), (x, m + h), (f64::NAN, f64::NAN)]);
    }
    Series {
        label: Some(label.into()),
        points,
        color,
        mark: Mark::Line { width, dashed },
    }
}

/// The members' differences (small points), their mean (large), ± 2 se (solid bars) and
/// ± the scatter (dashed bars, beside), at `x` of each metric.
fn difference_series(chart: &mut XyChart, name: &str, at: &[(f64, &MetricStats)], color: Color, shift: f64) {
    let name = literal(name);
    let members: Vec<(f64, f64)> = at
        .iter()
        .flat_map(|(x, s)| s.values.iter().filter_map(move |v| Some((*x, v[1]? - v[0]?))))
        .collect();
    let mean: Vec<(f64, f64)> = at
        .iter()
        .filter_map(|(x, s)| Some((*x, s.difference.difference.mean?)))
        .collect();
    let se: Vec<(f64, f64, f64)> = at
        .iter()
        .filter_map(|(x, s)| Some((*x, s.difference.difference.mean?, 2.0 * s.difference.difference.se?)))
        .collect();
    let scatter: Vec<(f64, f64, f64)> = at
        .iter()
        .filter_map(|(x, s)| Some((*x + shift, s.difference.difference.mean?, s.difference.scatter?)))
        .collect();
    chart
        .series
        .push(Series::points(&format!("{name}: members"), members, color, 1.8));
    chart
        .series
        .push(Series::points(&format!("{name}: mean"), mean, color, 4.5));
    chart
        .series
        .push(bars(&format!("{name}: ± 2 se"), &se, color, 2.0, false));
    chart
        .series
        .push(bars(&format!("{name}: ± scatter"), &scatter, color, 1.2, true));
}

/// The delay axis' range: every member's difference and each mean ± the
/// larger of 2 se and the scatter.
fn delay_span(stats: &[&MetricStats]) -> (f64, f64) {
    span(stats.iter().flat_map(|s| {
        let d = &s.difference;
        let m = d.difference.mean.unwrap_or(0.0);
        let h = (2.0 * d.difference.se.unwrap_or(0.0)).max(d.scatter.unwrap_or(0.0));
        s.values
            .iter()
            .filter_map(|v| Some(v[1]? - v[0]?))
            .chain([m - h, m + h])
            .collect::<Vec<_>>()
    }))
}

fn moved_chart(title: &str, metrics: &[MetricStats]) -> Option<XyChart> {
    let levels: Vec<&MetricStats> = metrics
        .iter()
        .filter(|s| s.displacement.is_some() && s.difference.difference.n > 0)
        .collect();
    if levels.is_empty() {
        return None;
    }
    let y = delay_span(&levels);
    let longest = levels.iter().filter_map(|s| s.displacement).fold(0.0, f64::max);
    let mut chart = XyChart::new(
        title,
        Axis::linear("distance moved from the start (mm)", 0.0, 1e3 * longest),
        Axis::linear("delay (s)", y.0, y.1),
    );
    chart.width = 900.0;
    let shift = 1e3 * longest * 0.006;
    for (k, name) in ["plume_front", "front_median", "cavity_roof"].into_iter().enumerate() {
        let at: Vec<(f64, &MetricStats)> = levels
            .iter()
            .filter(|s| s.series.as_deref() == Some(name))
            .map(|s| (1e3 * s.displacement.unwrap_or(0.0), *s))
            .collect();
        if !at.is_empty() {
            difference_series(&mut chart, name, &at, Color::palette(k), shift);
        }
    }
    chart.series.push(Series {
        label: None,
        points: vec![(0.0, 0.0), (1e3 * longest, 0.0)],
        color: Color(120, 120, 120),
        mark: Mark::Line {
            width: 0.8,
            dashed: false,
        },
    });
    Some(chart)
}

fn event_chart(title: &str, metrics: &[MetricStats]) -> Option<XyChart> {
    let events: Vec<&MetricStats> = metrics
        .iter()
        .filter(|s| s.displacement.is_none() && s.unit == "s" && s.difference.difference.n > 0)
        .collect();
    if events.is_empty() {
        return None;
    }
    let y = delay_span(&events);
    let mut chart = XyChart::new(
        title,
        Axis::linear("event", 0.5, events.len() as f64 + 0.5),
        Axis::linear("delay (s)", y.0, y.1),
    );
    let at: Vec<(f64, &MetricStats)> = events.iter().enumerate().map(|(k, s)| (k as f64 + 1.0, *s)).collect();
    for (x, s) in &at {
        chart.annotations.push(Annotation {
            at: (*x - 0.3, y.1 - 0.05 * (y.1 - y.0)),
            text: literal(&s.metric),
            color: Color(60, 60, 60),
        });
    }
    difference_series(&mut chart, "event", &at, Color::palette(0), 0.06);
    Some(chart)
}

/// An ensemble's finished members, read and computed.
pub struct LoadedEnsemble {
    pub plan: EnsembleMembers,
    /// (seed, directory) of each finished member, in the order of `runs`.
    pub members: Vec<(u64, String)>,
    /// Seeds of the members not finished.
    pub unfinished: Vec<u64>,
    /// Each finished member's [first, second] run metrics.
    pub runs: Vec<[Computed; 2]>,
    /// The directory of the first finished member's first run.
    pub first_run: std::path::PathBuf,
}

/// Reads the ensemble in `dir` (a `mush ensemble` directory varying one key over two values)
/// and computes the metrics of every run of its finished members.
pub fn load(dir: &Path, options: &MetricsOptions) -> Result<LoadedEnsemble, AnalyzeError> {
    let plan = EnsembleMembers::read(dir).map_err(AnalyzeError::Write)?;
    if plan.values.len() != 2 {
        return Err(AnalyzeError::Write(format!(
            "{} varies {} over {} values; the differences compare two",
            dir.display(),
            plan.key,
            plan.values.len()
        )));
    }
    let mut members = Vec::new();
    let mut unfinished = Vec::new();
    let mut runs: Vec<[Computed; 2]> = Vec::new();
    let mut first_run = None;
    for m in &plan.members {
        if m.pair.is_none() {
            unfinished.push(m.seed);
            continue;
        }
        let member_dir = dir.join(&m.dir);
        let (key, pair) = pair_runs(&member_dir)?;
        let values: Vec<&str> = pair.iter().map(|p| p.0.as_str()).collect();
        if key != plan.key || values != plan.values.iter().map(String::as_str).collect::<Vec<_>>() {
            return Err(AnalyzeError::Write(format!(
                "{}: its pair varies {key} over {values:?}, not {} over {:?} as {} says",
                member_dir.display(),
                plan.key,
                plan.values,
                crate::ensemble_members::MEMBERS
            )));
        }
        runs.push([compute(&pair[0].1, options)?, compute(&pair[1].1, options)?]);
        members.push((m.seed, m.dir.clone()));
        first_run.get_or_insert_with(|| pair[0].1.clone());
    }
    let Some(first_run) = first_run else {
        return Err(AnalyzeError::Write(format!(
            "{} holds no finished member yet; run `mush ensemble` again to finish them",
            dir.display()
        )));
    };
    Ok(LoadedEnsemble {
        plan,
        members,
        unfinished,
        runs,
        first_run,
    })
}

/// The statistics of the ensemble in `dir`, written into `out_dir`.
pub fn ensemble_metrics(dir: &Path, out_dir: &Path, options: &MetricsOptions) -> Result<EnsembleMetrics, AnalyzeError> {
    let LoadedEnsemble {
        plan,
        members,
        unfinished,
        runs,
        ..
    } = load(dir, options)?;
    let metrics = aggregate(&runs);
    let conditions: Vec<String> = plan.values.iter().map(|v| format!("{}={v}", plan.key)).collect();
    let mut outputs: Vec<(String, Vec<u8>)> = vec![(
        "ensemble.parquet".into(),
        table(&members, &conditions, &metrics).map_err(AnalyzeError::Write)?,
    )];
    let title = format!(
        "Delay of {} against {} over {} realizations (mean, ± 2 se, ± scatter)",
        literal(&conditions[1]),
        literal(&conditions[0]),
        runs.len()
    );
    let mut figures = Vec::new();
    let mut notes = Vec::new();
    match moved_chart(&title, &metrics) {
        Some(c) => figures.push((
            "delays.svg",
            c.to_svg(),
            "The delay at each distance the plume front, the bed front median (down) and the cavity roof (up) have moved from their start in every run: members (small), mean (large), ± 2 standard errors (solid bar: the paired test), ± the realization-to-realization scatter (dashed bar)",
        )),
        None => notes.push("delays.svg: no series moves in every run".to_string()),
    }
    match event_chart(&title, &metrics) {
        Some(c) => figures.push((
            "event_delays.svg",
            c.to_svg(),
            "The delay of each event reached in both runs of a member, as in delays.svg",
        )),
        None => notes.push("event_delays.svg: no member reaches an event in both runs".to_string()),
    }
    let mut lines = vec![format!(
        "Ensemble {}: {} finished members (seeds {}), {} against {}{}.",
        dir.display(),
        runs.len(),
        members.iter().map(|m| m.0.to_string()).collect::<Vec<_>>().join(", "),
        conditions[1],
        conditions[0],
        if unfinished.is_empty() {
            String::new()
        } else {
            format!("; unfinished, not analysed: seeds {unfinished:?}")
        }
    )];
    for s in &metrics {
        let (scale, unit) = display_unit(&s.unit);
        let at = s
            .displacement
            .map_or(String::new(), |h| format!(" (moved {:.4} mm)", 1e3 * h));
        lines.push(format!("{}{at}: {}", s.metric, verdict(&s.difference, scale, unit)));
    }
    lines.extend(statistics());
    let mut entries = Vec::new();
    for (file, svg, caption) in figures {
        entries.push(Entry {
            file: file.into(),
            caption: caption.into(),
        });
        outputs.push((file.into(), svg.into_bytes()));
    }
    let others = [
        (
            "ensemble.json",
            "every metric's spread per condition and its difference with the tests",
        ),
        ("ensemble.parquet", "one row per member, condition and metric"),
    ]
    .map(|(file, caption)| Entry {
        file: file.into(),
        caption: caption.into(),
    });
    let page = index_html("ensemble — metrics and delays", &lines, &entries, &notes, &others);
    outputs.push(("index.html".into(), page.into_bytes()));
    let mut result = EnsembleMetrics {
        ensemble: dir.display().to_string(),
        scene: plan.scene.clone(),
        key: plan.key.clone(),
        conditions,
        members,
        unfinished,
        parameters: options.params,
        every: options.every.max(1),
        statistics: statistics(),
        metrics,
        files: Vec::new(),
    };
    result.files = outputs.iter().map(|(n, _)| n.clone()).collect();
    result.files.push("ensemble.json".into());
    let json = serde_json::to_string_pretty(&result).map_err(|e| AnalyzeError::Write(e.to_string()))?;
    outputs.push(("ensemble.json".into(), (json + "\n").into_bytes()));
    crate::run_analysis::write_outputs(out_dir, &outputs, "ensemble.json")?;
    Ok(result)
}
