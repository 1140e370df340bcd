//! `mush metrics RUN` and `mush metrics PAIR`: the paper's run metrics ([`crate::bed_metrics`],
//! [`crate::cavity`]) over a recorded run, from its files alone, written as `metrics.json`
//! (parameters and events), `metrics.parquet` (one row per analysed step), `front.parquet`
//! (the front height of every column at every analysed step) and SVG figures; for the output
//! directory of `mush pair`, every variant's metrics and the delay of each event and level
//! between the variants (`delays.json`, `delays.svg`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;
use serde::Serialize;

use crate::bed_metrics::{self, crossing_time, BedParams, Events, FrameMetrics, Section, Wavelength};
use crate::cavity::{self, Cavity};
use crate::figure_index::{index_html, Entry};
use crate::load::{read_frames, LoadError, Run};
use crate::paper_figures::{self, DrawnRun, FigureOptions};
use crate::plots::{literal, Axis, Color, Series, XyChart};
use crate::run_analysis::AnalyzeError;
use crate::run_figures::Figure;

/// Frames read per pass over the tables (bounds the memory of a long run).
const CHUNK: usize = 64;

/// What `mush metrics` is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsOptions {
    pub params: BedParams,
    /// Every `every`-th recorded step (1 = all).
    pub every: u64,
    /// When the paper's figures show a run or pair ([`crate::paper_figures`]).
    pub figures: FigureOptions,
}

/// A run's metrics: what `metrics.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunMetrics {
    pub run: String,
    pub scene: String,
    /// The first frame's mean diameter d̄ (m), the unit of the parameters' lengths.
    pub mean_diameter: f64,
    pub parameters: BedParams,
    pub every: u64,
    /// The times the paper's figures were asked for (s).
    pub figures: FigureOptions,
    /// Columns across the section and their width (m).
    pub columns: usize,
    pub column_width: f64,
    /// The section: vertical axis ("y" or "z"), width and height (m).
    pub vertical_axis: String,
    pub width: f64,
    pub height: f64,
    pub steps: Vec<u64>,
    pub events: Events,
    /// The front's dominant wavelength at the last analysed step, and the largest amplitude
    /// reached with its step.
    pub last_wavelength: Option<Wavelength>,
    pub peak_wavelength: Option<(u64, Wavelength)>,
    /// The cavity above the floor inlet: its column's centre and half-width (m), rise speed.
    pub cavity: Option<CavitySummary>,
    pub definitions: Vec<String>,
    pub files: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CavitySummary {
    pub centre_x: f64,
    pub half_width: f64,
    /// (speed m/s, from s, to s).
    pub rise: Option<(f64, f64, f64)>,
}

/// Everything computed for a run.
pub struct Computed {
    pub summary: RunMetrics,
    pub frames: Vec<FrameMetrics>,
    pub cavity: Option<Cavity>,
}

/// The metrics of the run in `run_dir`.
pub fn compute(run_dir: &Path, options: &MetricsOptions) -> Result<Computed, AnalyzeError> {
    let run = Run::open(run_dir)?;
    let scene = &run.scene;
    let steps: Vec<u64> = run
        .recorded_steps()
        .into_iter()
        .step_by(options.every.max(1) as usize)
        .collect();
    let section = Section::of(scene);
    let inlet = cavity::floor_inlet(scene);
    let params = &options.params;
    let mut frames = Vec::with_capacity(steps.len());
    let mut cavities = Vec::new();
    let mut d = 0.0;
    for chunk in steps.chunks(CHUNK) {
        let (read, _) = read_frames(&run, chunk)?;
        if d == 0.0 {
            d = read.first().map_or(0.0, bed_metrics::mean_diameter);
        }
        if d <= 0.0 {
            return Err(AnalyzeError::Load(LoadError::BadTable {
                path: run.dir.join("particles"),
                reason: "its first recorded step has no crystal".into(),
            }));
        }
        frames.extend(read.iter().map(|f| bed_metrics::frame_metrics(f, &section, d, params)));
        if let Some(inlet) = inlet {
            cavities.push(cavity::cavity(&read, scene, inlet));
        }
    }
    let cavity = cavity::joined(cavities);
    let mut events = bed_metrics::plume_events(&frames, &section, d, params);
    if let Some(c) = &cavity {
        let wall = scene.domain_lo[section.up];
        let top: Vec<f64> = frames.iter().map(|m| m.bed_top + section.floor - wall).collect();
        events.cavity_reaches_top = cavity::reaches_top(c, &top, d);
    }
    let (columns, column_width) = bed_metrics::columns(&section, d, params);
    let peak_wavelength = frames
        .iter()
        .filter_map(|m| m.wavelength.map(|w| (m.step, w)))
        .max_by(|a, b| a.1.amplitude.total_cmp(&b.1.amplitude).then(b.0.cmp(&a.0)));
    let summary = RunMetrics {
        run: run_dir.display().to_string(),
        scene: scene.name.clone(),
        mean_diameter: d,
        parameters: *params,
        every: options.every.max(1),
        figures: options.figures.clone(),
        columns,
        column_width,
        vertical_axis: if section.up == 1 { "y" } else { "z" }.into(),
        width: section.width(),
        height: section.height(),
        steps: frames.iter().map(|m| m.step).collect(),
        events,
        last_wavelength: frames.last().and_then(|m| m.wavelength),
        peak_wavelength,
        cavity: cavity.as_ref().map(|c| CavitySummary {
            centre_x: c.centre[0],
            half_width: c.half_width,
            rise: c.rise,
        }),
        definitions: definitions(params),
        files: Vec::new(),
    };
    Ok(Computed {
        summary,
        frames,
        cavity,
    })
}

/// The operational definitions, as sentences, with the parameters filled in.
fn definitions(p: &BedParams) -> Vec<String> {
    vec![
        format!(
            "clusters: crystals linked when their surface gap is at most {} d̄; the bed is the largest cluster",
            p.link_gap
        ),
        format!(
            "lower front: in columns of about {} d̄ across x, the lowest centre of a bed crystal; its median over columns is the front's height",
            p.column_width
        ),
        "dominant wavelength: the domain width over the Fourier mode k ≥ 1 of largest power of the column front heights".into(),
        format!(
            "plume front: the lowest centre of a crystal in a cluster of at least {} crystals; depth = front median − plume front; onset when the depth first exceeds {} d̄; half tank when the plume front first reaches half the domain height at or after the onset (both interpolated between recorded steps)",
            p.min_cluster, p.onset_depth
        ),
        "cavity roof: the lowest crystal centre within one d̄ of the floor inlet's centre line; it reaches the bed top (the median over columns of the highest centre) when within one d̄ of it, or when its column empties".into(),
        format!(
            "granular vortices: circulation Γ = Σ ω A of the crystals' velocity binned in cells of about {} d̄, in the left and right halves (Γ > 0 counter-clockwise, x right, up up)",
            p.vortex_cell
        ),
    ]
}

/// Parquet bytes of a table of `u64`/`u32` key columns and `f64` columns (NaN → null), with
/// a unit per column in the field metadata.
fn table_bytes(keys: Vec<(&str, ArrayRef)>, floats: Vec<(&str, &str, Vec<f64>)>) -> Result<Vec<u8>, String> {
    let fail = |e: &dyn std::fmt::Display| format!("cannot encode a metrics table ({e})");
    let unit = |u: &str| std::collections::HashMap::from([("unit".to_string(), u.to_string())]);
    let mut fields = Vec::new();
    let mut arrays = Vec::new();
    for (name, array) in keys {
        fields.push(Field::new(name, array.data_type().clone(), false).with_metadata(unit("1")));
        arrays.push(array);
    }
    for (name, u, values) in floats {
        fields.push(Field::new(name, DataType::Float64, true).with_metadata(unit(u)));
        arrays.push(Arc::new(Float64Array::from(
            values
                .into_iter()
                .map(|v| v.is_finite().then_some(v))
                .collect::<Vec<_>>(),
        )) as ArrayRef);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(Arc::clone(&schema), arrays).map_err(|e| fail(&e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(|e| fail(&e))?))
        .build();
    let mut writer = ArrowWriter::try_new(Vec::new(), schema, Some(props)).map_err(|e| fail(&e))?;
    writer.write(&batch).map_err(|e| fail(&e))?;
    writer.into_inner().map_err(|e| fail(&e))
}

fn series_table(c: &Computed) -> Result<Vec<u8>, String> {
    let f = &c.frames;
    let col = |g: fn(&FrameMetrics) -> f64| f.iter().map(g).collect::<Vec<f64>>();
    let roof: Vec<f64> = match &c.cavity {
        Some(cav) => cav.points.iter().map(|p| p.height.unwrap_or(f64::NAN)).collect(),
        None => vec![f64::NAN; f.len()],
    };
    table_bytes(
        vec![("step", Arc::new(UInt64Array::from(col_u64(f))) as ArrayRef)],
        vec![
            ("time", "s", col(|m| m.time)),
            ("front_median", "m", col(|m| m.front_median)),
            (
                "wavelength",
                "m",
                col(|m| m.wavelength.map_or(f64::NAN, |w| w.wavelength)),
            ),
            (
                "wavelength_amplitude",
                "m",
                col(|m| m.wavelength.map_or(f64::NAN, |w| w.amplitude)),
            ),
            ("plume_front", "m", col(|m| m.plume_front)),
            ("plume_depth", "m", col(|m| m.plume_depth)),
            ("bed_top", "m", col(|m| m.bed_top)),
            ("cavity_roof", "m", roof),
            ("circulation_left", "m2/s", col(|m| m.circulation[0])),
            ("circulation_right", "m2/s", col(|m| m.circulation[1])),
            ("bed_crystals", "1", col(|m| m.bed_size as f64)),
        ],
    )
}

fn col_u64(f: &[FrameMetrics]) -> Vec<u64> {
    f.iter().map(|m| m.step).collect()
}

fn front_table(c: &Computed) -> Result<Vec<u8>, String> {
    let (mut step, mut column, mut time, mut x, mut h) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let width = c.summary.column_width;
    for m in &c.frames {
        for (k, &v) in m.front.iter().enumerate() {
            step.push(m.step);
            column.push(k as u32);
            time.push(m.time);
            x.push((k as f64 + 0.5) * width);
            h.push(v);
        }
    }
    table_bytes(
        vec![
            ("step", Arc::new(UInt64Array::from(step)) as ArrayRef),
            ("column", Arc::new(UInt32Array::from(column)) as ArrayRef),
        ],
        vec![("time", "s", time), ("x", "m", x), ("front", "m", h)],
    )
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo <= 0.0 {
        (lo - 0.5 * lo.abs().max(1e-9), hi + 0.5 * hi.abs().max(1e-9))
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

fn line(label: &str, points: Vec<(f64, f64)>, color: Color) -> Series {
    Series::line(
        label,
        points
            .into_iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect(),
        color,
    )
}

/// The figures of one or more runs (labelled), overlaid.
fn figures(runs: &[(&str, &Computed)]) -> Vec<(String, String, String)> {
    let t = range(runs.iter().flat_map(|(_, c)| c.frames.iter().map(|m| m.time)));
    let height = runs.first().map_or(1.0, |(_, c)| c.summary.height);
    let mut heights = XyChart::new(
        "Bed front, plume front, bed top and cavity roof",
        Axis::linear("t (s)", t.0, t.1),
        Axis::linear("height above the floor (mm)", 0.0, 1e3 * height),
    );
    let mut circulation = XyChart::new(
        "Granular vortices: circulation of the crystals' velocity in each half",
        Axis::linear("t (s)", t.0, t.1),
        Axis::linear(
            "Γ (cm²/s)",
            range(
                runs.iter()
                    .flat_map(|(_, c)| c.frames.iter().flat_map(|m| m.circulation.map(|g| 1e4 * g))),
            )
            .0,
            range(
                runs.iter()
                    .flat_map(|(_, c)| c.frames.iter().flat_map(|m| m.circulation.map(|g| 1e4 * g))),
            )
            .1,
        ),
    );
    let wl = range(
        runs.iter()
            .flat_map(|(_, c)| c.frames.iter().filter_map(|m| m.wavelength.map(|w| 1e3 * w.wavelength))),
    );
    let mut wavelength = XyChart::new(
        "Dominant wavelength of the lower front",
        Axis::linear("t (s)", t.0, t.1),
        Axis::linear("λ (mm)", wl.0.min(0.0), wl.1),
    );
    for (k, (name, c)) in runs.iter().enumerate() {
        let colors = [
            Color::palette(4 * k),
            Color::palette(4 * k + 1),
            Color::palette(4 * k + 2),
            Color::palette(4 * k + 3),
        ];
        let pts = |g: &dyn Fn(&FrameMetrics) -> f64| c.frames.iter().map(|m| (m.time, 1e3 * g(m))).collect();
        heights.series.push(line(
            &format!("{name} front median"),
            pts(&|m| m.front_median),
            colors[0],
        ));
        heights
            .series
            .push(line(&format!("{name} plume front"), pts(&|m| m.plume_front), colors[1]));
        heights
            .series
            .push(line(&format!("{name} bed top"), pts(&|m| m.bed_top), colors[2]));
        if let Some(cav) = &c.cavity {
            heights.series.push(line(
                &format!("{name} cavity roof"),
                cav.points
                    .iter()
                    .map(|p| (p.time, p.height.map_or(f64::NAN, |h| 1e3 * h)))
                    .collect(),
                colors[3],
            ));
        }
        circulation.series.push(line(
            &format!("{name} left half"),
            c.frames.iter().map(|m| (m.time, 1e4 * m.circulation[0])).collect(),
            colors[0],
        ));
        circulation.series.push(line(
            &format!("{name} right half"),
            c.frames.iter().map(|m| (m.time, 1e4 * m.circulation[1])).collect(),
            colors[1],
        ));
        wavelength.series.push(Series::points(
            &format!("{name} λ"),
            c.frames
                .iter()
                .filter_map(|m| m.wavelength.map(|w| (m.time, 1e3 * w.wavelength)))
                .collect(),
            colors[0],
            2.5,
        ));
    }
    vec![
        (
            "heights.svg".into(),
            heights.to_svg(),
            "The median height of the bed's lower front, the plume front, the bed top and the cavity roof over time.".into(),
        ),
        (
            "wavelength.svg".into(),
            wavelength.to_svg(),
            "The dominant wavelength of the lower front (Fourier transform of the column heights) over time.".into(),
        ),
        (
            "circulation.svg".into(),
            circulation.to_svg(),
            "The circulation of the crystals' velocity in the left and right halves of the section: counter-rotating vortices have opposite signs.".into(),
        ),
    ]
}

fn event_lines(e: &Events) -> Vec<String> {
    let t = |v: Option<f64>| v.map_or("not reached".to_string(), |t| format!("{t:.3} s"));
    vec![
        format!("plume onset: {}", t(e.plume_onset)),
        format!("plume at half the tank height: {}", t(e.plume_half_tank)),
        format!("cavity roof at the bed top: {}", t(e.cavity_reaches_top)),
    ]
}

/// Computes and writes a run's metrics into `out_dir`; returns them.
pub fn metrics(run_dir: &Path, out_dir: &Path, options: &MetricsOptions) -> Result<Computed, AnalyzeError> {
    let mut c = compute(run_dir, options)?;
    let label = literal(&c.summary.scene);
    let (paper, notes) = paper_figures_of(&[(label.as_str(), run_dir, &c)], &options.figures, None)?;
    let mut outputs = run_outputs(&c, &paper, &notes)?;
    c.summary.files = outputs.iter().map(|(n, _)| n.clone()).collect();
    c.summary.files.push("metrics.json".into());
    let json = serde_json::to_string_pretty(&c.summary).map_err(|e| AnalyzeError::Write(e.to_string()))?;
    outputs.push(("metrics.json".into(), (json + "\n").into_bytes()));
    crate::run_analysis::write_outputs(out_dir, &outputs, "metrics.json")?;
    Ok(c)
}

/// The paper's figures of a run or pair ([`crate::paper_figures`]), with a note for each not
/// drawn and why; for a pair (`delays`), its fronts with the delays marked.
fn paper_figures_of(
    runs: &[DrawnRun],
    options: &FigureOptions,
    delays: Option<&PairDelays>,
) -> Result<(Vec<Figure>, Vec<String>), AnalyzeError> {
    let mut figures = Vec::new();
    let mut notes = Vec::new();
    match paper_figures::fig3(runs, &options.snapshot_times)? {
        Some(f) => figures.push(f),
        None => notes.push("fig3_snapshots.svg: no analysed step".to_string()),
    }
    match paper_figures::fig6(runs, options.slice_time, options.slice_thickness)? {
        Some(f) => figures.push(f),
        None => notes.push("fig6_slice.svg: drawn for 3D runs only".to_string()),
    }
    match paper_figures::fig7(runs, options.phi_time)? {
        Some(f) => figures.push(f),
        None => notes.push("fig7_phi.svg: the run has no melt grid or no fluid table".to_string()),
    }
    if let (Some(d), [a, b]) = (delays, runs) {
        figures.push(paper_figures::fronts_delay([a.0, b.0], [a.2, b.2], d));
    }
    Ok((figures, notes))
}

fn run_outputs(c: &Computed, paper: &[Figure], notes: &[String]) -> Result<Vec<(String, Vec<u8>)>, AnalyzeError> {
    let mut outputs = vec![
        (
            "metrics.parquet".to_string(),
            series_table(c).map_err(AnalyzeError::Write)?,
        ),
        (
            "front.parquet".to_string(),
            front_table(c).map_err(AnalyzeError::Write)?,
        ),
    ];
    let mut figs = figures(&[(literal(&c.summary.scene).as_str(), c)]);
    figs.extend(paper.iter().map(|f| (f.file.clone(), f.svg.clone(), f.caption.clone())));
    let mut lines = vec![format!("Run {}: {} analysed steps.", c.summary.run, c.frames.len())];
    lines.extend(event_lines(&c.summary.events));
    lines.extend(c.summary.definitions.iter().cloned());
    let entries: Vec<Entry> = figs
        .iter()
        .map(|(file, _, caption)| Entry {
            file: file.clone(),
            caption: caption.clone(),
        })
        .collect();
    let others = [
        ("metrics.json", "parameters, definitions and events"),
        ("metrics.parquet", "one row per analysed step"),
        (
            "front.parquet",
            "the front height of every column at every analysed step",
        ),
    ]
    .map(|(file, caption)| Entry {
        file: file.into(),
        caption: caption.into(),
    });
    for (file, svg, _) in figs {
        outputs.push((file, svg.into_bytes()));
    }
    let page = index_html(
        &format!("{} — metrics", c.summary.scene),
        &lines,
        &entries,
        notes,
        &others,
    );
    outputs.push(("index.html".into(), page.into_bytes()));
    Ok(outputs)
}

/// The delay of one event between two runs (`later` − `earlier` in the pair's order).
#[derive(Debug, Clone, Serialize)]
pub struct Delay {
    pub metric: String,
    /// The event's time in each run (s), and the difference second − first (s).
    pub first: Option<f64>,
    pub second: Option<f64>,
    pub delay: Option<f64>,
}

/// The delay at each level a series reaches in both runs: when each run first reaches it.
#[derive(Debug, Clone, Serialize)]
pub struct LevelDelays {
    pub metric: String,
    /// Levels (m above the floor) and the delay at each (s; None where one run does not reach it).
    pub levels: Vec<f64>,
    pub first: Vec<Option<f64>>,
    pub second: Vec<Option<f64>>,
    pub delay: Vec<Option<f64>>,
}

/// `delays.json` of a pair.
#[derive(Debug, Clone, Serialize)]
pub struct PairDelays {
    pub pair: String,
    pub key: String,
    /// The runs in `pair.json`'s order (first, second) and their directories.
    pub runs: Vec<String>,
    pub events: Vec<Delay>,
    pub levels: Vec<LevelDelays>,
}

/// `count` levels between what every series reaches, in the direction of motion: from the
/// latest start to the nearest end of their ranges (none when the ranges do not overlap).
pub fn common_levels(series: &[&[(f64, f64)]], rising: bool, count: usize) -> Vec<f64> {
    let mut start: Option<f64> = None;
    let mut end: Option<f64> = None;
    for s in series {
        let finite: Vec<f64> = s.iter().map(|p| p.1).filter(|v| v.is_finite()).collect();
        let Some(&first) = finite.first() else {
            return Vec::new();
        };
        let reach = if rising {
            finite.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        } else {
            finite.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let (s0, e0) = match (start, end) {
            (None, None) => (first, reach),
            (Some(a), Some(b)) if rising => (a.max(first), b.min(reach)),
            (Some(a), Some(b)) => (a.min(first), b.max(reach)),
            _ => unreachable!("start and end are set together"),
        };
        start = Some(s0);
        end = Some(e0);
    }
    match (start, end) {
        (Some(start), Some(end)) if (rising && end > start) || (!rising && end < start) => (1..=count)
            .map(|k| start + (end - start) * k as f64 / count as f64)
            .collect(),
        _ => Vec::new(),
    }
}

/// The first time each of two series reaches each level, and the delay second − first.
pub fn level_delays_at(
    metric: &str,
    a: &[(f64, f64)],
    b: &[(f64, f64)],
    rising: bool,
    levels: Vec<f64>,
) -> LevelDelays {
    let first: Vec<Option<f64>> = levels.iter().map(|&l| crossing_time(a, l, rising)).collect();
    let second: Vec<Option<f64>> = levels.iter().map(|&l| crossing_time(b, l, rising)).collect();
    let delay = first
        .iter()
        .zip(&second)
        .map(|(x, y)| Some(y.as_ref()? - x.as_ref()?))
        .collect();
    LevelDelays {
        metric: metric.into(),
        levels,
        first,
        second,
        delay,
    }
}

fn level_delays(metric: &str, a: &[(f64, f64)], b: &[(f64, f64)], rising: bool, count: usize) -> LevelDelays {
    level_delays_at(metric, a, b, rising, common_levels(&[a, b], rising, count))
}

/// A named (time, height) series and whether it moves up (`true`) or down.
pub type MovingSeries = (&'static str, Vec<(f64, f64)>, bool);

/// The (time, height) series of a run's plume front, bed front median and cavity roof (empty
/// without a cavity), with the direction each moves in (`true`: rising).
pub fn level_series(c: &Computed) -> [MovingSeries; 3] {
    let series = |g: fn(&FrameMetrics) -> f64| c.frames.iter().map(|m| (m.time, g(m))).collect::<Vec<_>>();
    let roof = c.cavity.as_ref().map_or(Vec::new(), |cav| {
        cav.points
            .iter()
            .map(|p| (p.time, p.height.unwrap_or(f64::NAN)))
            .collect()
    });
    [
        ("plume_front", series(|m| m.plume_front), false),
        ("front_median", series(|m| m.front_median), false),
        ("cavity_roof", roof, true),
    ]
}

/// The delays between two computed runs.
pub fn delays(pair: &str, key: &str, names: [&str; 2], a: &Computed, b: &Computed) -> PairDelays {
    let event = |metric: &str, g: fn(&Events) -> Option<f64>| {
        let (x, y) = (g(&a.summary.events), g(&b.summary.events));
        Delay {
            metric: metric.into(),
            first: x,
            second: y,
            delay: x.zip(y).map(|(x, y)| y - x),
        }
    };
    let (sa, sb) = (level_series(a), level_series(b));
    let mut levels = Vec::new();
    for ((metric, x, rising), (_, y, _)) in sa.iter().zip(&sb) {
        // The cavity roof only when both runs have a cavity.
        if *metric == "cavity_roof" && (a.cavity.is_none() || b.cavity.is_none()) {
            continue;
        }
        levels.push(level_delays(metric, x, y, *rising, 10));
    }
    PairDelays {
        pair: pair.into(),
        key: key.into(),
        runs: names.iter().map(|n| n.to_string()).collect(),
        events: vec![
            event("plume_onset", |e| e.plume_onset),
            event("plume_half_tank", |e| e.plume_half_tank),
            event("cavity_reaches_top", |e| e.cavity_reaches_top),
        ],
        levels,
    }
}

/// The two runs of a `mush pair` output directory (`pair.json`): key and (value, directory).
pub fn pair_runs(pair_dir: &Path) -> Result<(String, Vec<(String, PathBuf)>), AnalyzeError> {
    let path = pair_dir.join("pair.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| AnalyzeError::Write(format!("{}: cannot read it ({e})", path.display())))?;
    let summary: mush_engine::pair::PairSummary = serde_json::from_str(&text)
        .map_err(|e| AnalyzeError::Write(format!("{} is not a pair summary ({e})", path.display())))?;
    let runs = summary
        .runs
        .iter()
        .map(|r| (r.value.clone(), pair_dir.join(&r.dir)))
        .collect();
    Ok((summary.key, runs))
}

/// Whether `dir` is the output directory of `mush pair`.
pub fn is_pair(dir: &Path) -> bool {
    dir.join("pair.json").is_file() && !dir.join("manifest.json").exists()
}

/// Computes every variant's metrics of the pair in `pair_dir` and the delays of the second
/// against the first, and writes them into `out_dir` (a sub-directory per variant).
pub fn pair_metrics(pair_dir: &Path, out_dir: &Path, options: &MetricsOptions) -> Result<PairDelays, AnalyzeError> {
    let (key, runs) = pair_runs(pair_dir)?;
    if runs.len() != 2 {
        return Err(AnalyzeError::Write(format!(
            "{} holds {} runs; the delays compare two (vary one key over two values)",
            pair_dir.display(),
            runs.len()
        )));
    }
    let computed: Vec<Computed> = runs
        .iter()
        .map(|(_, dir)| compute(dir, options))
        .collect::<Result<_, _>>()?;
    let names = [runs[0].0.as_str(), runs[1].0.as_str()];
    let d = delays(&pair_dir.display().to_string(), &key, names, &computed[0], &computed[1]);
    let mut outputs: Vec<(String, Vec<u8>)> = Vec::new();
    for ((value, _), c) in runs.iter().zip(&computed) {
        let sub = mush_engine::pair::variant_dir_name(&key, value);
        let mut summary = c.summary.clone();
        let files = run_outputs(c, &[], &[])?;
        summary.files = files.iter().map(|(n, _)| n.clone()).collect();
        summary.files.push("metrics.json".into());
        for (name, bytes) in files {
            outputs.push((format!("{sub}/{name}"), bytes));
        }
        let json = serde_json::to_string_pretty(&summary).map_err(|e| AnalyzeError::Write(e.to_string()))?;
        outputs.push((format!("{sub}/metrics.json"), (json + "\n").into_bytes()));
    }
    let labels: Vec<String> = names.iter().map(|v| format!("{key}={v}")).collect();
    let mut figs = figures(&[(labels[0].as_str(), &computed[0]), (labels[1].as_str(), &computed[1])]);
    let drawn: Vec<DrawnRun> = (0..2)
        .map(|k| (labels[k].as_str(), runs[k].1.as_path(), &computed[k]))
        .collect();
    let (paper, paper_notes) = paper_figures_of(&drawn, &options.figures, Some(&d))?;
    figs.extend(paper.into_iter().map(|f| (f.file, f.svg, f.caption)));
    let mut delay_chart = XyChart::new(
        &format!("Delay of {} against {}", labels[1], labels[0]),
        Axis::linear("height above the floor (mm)", 0.0, 1e3 * computed[0].summary.height),
        Axis::linear(
            "delay (s)",
            range(d.levels.iter().flat_map(|l| l.delay.iter().flatten().copied()))
                .0
                .min(0.0),
            range(d.levels.iter().flat_map(|l| l.delay.iter().flatten().copied()))
                .1
                .max(0.0),
        ),
    );
    for (k, l) in d.levels.iter().enumerate() {
        delay_chart.series.push(Series::points(
            &l.metric,
            l.levels
                .iter()
                .zip(&l.delay)
                .filter_map(|(h, t)| t.map(|t| (1e3 * h, t)))
                .collect(),
            Color::palette(k),
            3.0,
        ));
    }
    let mut entries = Vec::new();
    for (file, svg, caption) in figs.into_iter().chain([(
        "delays.svg".to_string(),
        delay_chart.to_svg(),
        "The delay of the second run at each height its plume front, bed front or cavity roof reaches in both runs."
            .to_string(),
    )]) {
        entries.push(Entry {
            file: file.clone(),
            caption,
        });
        outputs.push((file, svg.into_bytes()));
    }
    let mut lines = vec![format!(
        "Pair {}: {} against {}.",
        pair_dir.display(),
        labels[1],
        labels[0]
    )];
    for e in &d.events {
        let t = |v: Option<f64>| v.map_or("not reached".to_string(), |t| format!("{t:.3} s"));
        lines.push(format!(
            "{}: {} then {}, delay {}",
            e.metric,
            t(e.first),
            t(e.second),
            e.delay.map_or("none".to_string(), |x| format!("{x:+.3} s"))
        ));
    }
    let others: Vec<Entry> = runs
        .iter()
        .map(|(value, _)| {
            let sub = mush_engine::pair::variant_dir_name(&key, value);
            Entry {
                file: format!("{sub}/index.html"),
                caption: format!("the metrics of {key}={value}"),
            }
        })
        .chain([Entry {
            file: "delays.json".into(),
            caption: "the delay of every event and level".into(),
        }])
        .collect();
    let page = index_html("pair — metrics and delays", &lines, &entries, &paper_notes, &others);
    outputs.push(("index.html".into(), page.into_bytes()));
    let json = serde_json::to_string_pretty(&d).map_err(|e| AnalyzeError::Write(e.to_string()))?;
    outputs.push(("delays.json".into(), (json + "\n").into_bytes()));
    crate::run_analysis::write_outputs(out_dir, &outputs, "delays.json")?;
    Ok(d)
}

/// The default output directory: `<DIR>-metrics` beside the run or pair.
pub fn default_out_dir(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map_or("run".into(), |n| n.to_string_lossy().into_owned());
    dir.with_file_name(format!("{name}-metrics"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::load::Frame;
    use crate::scene::{Cutoff, GridInfo, Inlet, SceneInfo};

    #[test]
    fn a_cavity_opening_at_a_known_speed_reaches_the_bed_top_at_the_known_time() {
        // A 2D bed of d = 1 mm crystals on a 1 mm lattice, 40 mm wide, centres 0.5 … 19.5 mm
        // above the floor, over a floor inlet centred at x = 20 mm. The cavity empties the
        // lattice within 2 mm of x = 20 mm below h(t) = 2 mm + 10 mm/s · t (t = 0, 0.2 … 2 s):
        // the roof (lowest centre within 1 mm of the centre line) is the first row above h,
        // 2.5, 4.5, … mm, rising at 10 mm/s; it comes within one d̄ of the bed top (19.5 mm)
        // at 18.5 mm, t = 1.6 s, and the column is empty from t = 1.8 s.
        let scene = SceneInfo {
            name: "cavity".into(),
            gravity: [0.0, -9.81, 0.0],
            dimension: 2,
            domain_lo: [0.0; 3],
            domain_hi: [0.04, 0.03, 0.001],
            species_density: vec![2500.0],
            melt: None,
            drag: None,
            grid: Some(GridInfo {
                cells: [8, 6, 1],
                kernel: "cell".into(),
                kernel_width: None,
                periodic: [false; 3],
                inlets: vec![Inlet {
                    side: "y_lo".into(),
                    from: [0.018, 0.0, 0.0],
                    to: [0.022, 0.0, 0.001],
                    speed: 0.01,
                }],
            }),
            lubrication: false,
            cutoff: Cutoff::Relative(1.0),
        };
        let frames: Vec<Frame> = (0..=10)
            .map(|k| {
                let t = 0.2 * k as f64;
                let h = 2e-3 + 0.01 * t;
                let mut position = Vec::new();
                for i in 0..40 {
                    for j in 0..20 {
                        let p = [(i as f64 + 0.5) * 1e-3, (j as f64 + 0.5) * 1e-3, 5e-4];
                        if (p[0] - 0.02).abs() <= 2e-3 && p[1] < h {
                            continue;
                        }
                        position.push(p);
                    }
                }
                let n = position.len();
                Frame {
                    step: k as u64,
                    time: t,
                    id: (1..=n as u32).collect(),
                    species: vec![0; n],
                    radius: vec![5e-4; n],
                    velocity: vec![[0.0; 3]; n],
                    position,
                    phi: None,
                    fluid_velocity: None,
                }
            })
            .collect();
        let inlet = cavity::floor_inlet(&scene).unwrap();
        let c = cavity::cavity(&frames, &scene, inlet);
        let (speed, _, _) = c.rise.unwrap();
        assert!((speed - 0.01).abs() < 1e-12, "{speed}");
        assert!(
            (c.points[3].height.unwrap() - 8.5e-3).abs() < 1e-12,
            "{:?}",
            c.points[3]
        );
        assert_eq!(c.points[9].height, None);
        let section = Section::of(&scene);
        let params = BedParams::default();
        let top: Vec<f64> = frames
            .iter()
            .map(|f| bed_metrics::frame_metrics(f, &section, 1e-3, &params).bed_top)
            .collect();
        assert!((top[0] - 19.5e-3).abs() < 1e-12);
        assert_eq!(cavity::reaches_top(&c, &top, 1e-3), Some(0.2 * 8.0));
    }

    #[test]
    fn level_delays_of_two_rising_roofs() {
        // Roof a rises 1 cm/s from 0, roof b the same 0.5 s later: every level is 0.5 s late.
        let a: Vec<(f64, f64)> = (0..=10).map(|k| (0.1 * k as f64, 0.001 * k as f64)).collect();
        let b: Vec<(f64, f64)> = (0..=10)
            .map(|k| (0.1 * k as f64, (0.001 * k as f64 - 0.005).max(0.0)))
            .collect();
        let l = level_delays("roof", &a, &b, true, 5);
        assert_eq!(l.levels.len(), 5);
        for (h, d) in l.levels.iter().zip(&l.delay) {
            assert!((d.unwrap() - 0.5).abs() < 1e-9, "{h}: {d:?}");
        }
    }
}
