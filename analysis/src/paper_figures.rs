//! The paper's figures of a run or a pair, drawn from the records alone with [`crate::plots`]:
//!
//! * **Fig. 3** (`fig3_snapshots.svg`): every crystal at given times (by default the paper's
//!   0, 6, 12, 15, 18.8 and 25 s), the runs of a pair side by side, coloured by the vertical
//!   velocity on one colour range for every panel; a 3D run is projected along its depth axis.
//! * **Fig. 6** (`fig6_slice.svg`, 3D runs): at one time (22 s by default), the crystals whose
//!   centres lie in a slab at mid-depth beside the projection of all of them, one row per run.
//! * **Fig. 7** (`fig7_phi.svg`, runs with a melt grid): Φ = 1 − ε_f of every cell of the
//!   fluid table at one time (9.8 s by default), the runs of a pair side by side; in 3D the
//!   middle layer of cells along the depth.
//! * **the fronts and their delays** (`fronts_delay.svg`, pairs): the bed front median, the
//!   plume front and the cavity roof of both runs over time, each delay between the runs drawn
//!   as a bar at the height both reach, from the first run's time to the second's.
//!
//! A time is shown at the analysed step nearest to it: a time past the run's end shows its last
//! analysed step, and the times that fall on one step show it once, titled with all of them.

use std::path::Path;

use serde::Serialize;

use crate::fluid_fields::FluidFields;
use crate::load::{read_frames, Frame, Run};
use crate::plots::{literal, Annotation, Axis, CellRect, Color, Disk, DiskChart, Mark, Series, XyChart};
use crate::run_analysis::AnalyzeError;
use crate::run_figures::{tile, Figure};
use crate::run_metrics::{level_series, Computed, PairDelays};
use crate::scene::SceneInfo;

/// The times of the paper's Fig. 3 (s).
pub const PAPER_SNAPSHOT_TIMES: [f64; 6] = [0.0, 6.0, 12.0, 15.0, 18.8, 25.0];

/// When the figures show a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureOptions {
    /// Fig. 3's times (s).
    pub snapshot_times: Vec<f64>,
    /// Fig. 7's time (s).
    pub phi_time: f64,
    /// Fig. 6's time (s) and its slab's thickness along the depth (mean diameters).
    pub slice_time: f64,
    pub slice_thickness: f64,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            snapshot_times: PAPER_SNAPSHOT_TIMES.to_vec(),
            phi_time: 9.8,
            slice_time: 22.0,
            slice_thickness: 2.0,
        }
    }
}

/// An analysed step picked for a figure: its step and time, and the times asked that it answers.
#[derive(Debug, Clone, PartialEq)]
pub struct Picked {
    pub step: u64,
    pub time: f64,
    pub asked: Vec<f64>,
}

/// The analysed step (`steps`: (step, time)) nearest each asked time (the earlier on a tie),
/// each step once, in step order; non-finite times are ignored.
pub fn pick_steps(steps: &[(u64, f64)], asked: &[f64]) -> Vec<Picked> {
    let mut out: Vec<Picked> = Vec::new();
    for &t in asked.iter().filter(|t| t.is_finite()) {
        let Some(&(step, time)) = steps.iter().min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs())) else {
            continue;
        };
        match out.iter_mut().find(|p| p.step == step) {
            Some(p) => p.asked.push(t),
            None => out.push(Picked {
                step,
                time,
                asked: vec![t],
            }),
        }
    }
    out.sort_by_key(|p| p.step);
    out
}

/// A run drawn in a figure: its label, directory and metrics (for its analysed steps).
pub type DrawnRun<'a> = (&'a str, &'a Path, &'a Computed);

fn analysed_steps(c: &Computed) -> Vec<(u64, f64)> {
    c.frames.iter().map(|m| (m.step, m.time)).collect()
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

fn frame_at(run: &Run, step: u64) -> Result<Frame, AnalyzeError> {
    let (mut frames, _) = read_frames(run, &[step])?;
    frames
        .pop()
        .ok_or_else(|| AnalyzeError::Write(format!("{}: step {step} is not recorded", run.dir.display())))
}

/// The crystals of `frame` that `keep` accepts as disks in the x–vertical plane, coloured by the
/// vertical velocity, drawn from the far side of the depth axis to the near one.
fn disks(frame: &Frame, scene: &SceneInfo, keep: impl Fn(&[f64; 3]) -> bool) -> Vec<Disk> {
    let (up, depth) = (scene.vertical_axis(), scene.depth_axis());
    let mut order: Vec<usize> = (0..frame.position.len())
        .filter(|&i| keep(&frame.position[i]))
        .collect();
    order.sort_by(|&a, &b| frame.position[b][depth].total_cmp(&frame.position[a][depth]));
    order
        .into_iter()
        .map(|i| Disk {
            x: frame.position[i][0],
            y: frame.position[i][up],
            radius: frame.radius[i],
            value: frame.velocity[i][up],
            outlined: false,
        })
        .collect()
}

/// Pixels across a panel: 360, less for a tall section (at most 480 px high), at least 160.
fn panel_width(scene: &SceneInfo) -> f64 {
    let up = scene.vertical_axis();
    let aspect = (scene.domain_hi[up] - scene.domain_lo[up]) / (scene.domain_hi[0] - scene.domain_lo[0]);
    (480.0 / aspect).clamp(160.0, 360.0)
}

fn panel(scene: &SceneInfo, title: &str, disks: Vec<Disk>, colour: &Axis, notes: Vec<String>) -> DiskChart {
    let up = scene.vertical_axis();
    let (lo, hi) = (scene.domain_lo, scene.domain_hi);
    let mut chart = DiskChart::new(
        title,
        Axis::linear("x (m)", lo[0], hi[0]),
        Axis::linear(&format!("{} (m)", AXIS_NAMES[up]), lo[up], hi[up]),
        disks,
        colour.clone(),
        panel_width(scene),
    );
    chart.notes = notes;
    chart
}

/// A linear colour axis over the finite `values` (a small range around a constant).
fn value_axis(label: &str, values: impl Iterator<Item = f64>) -> Axis {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return Axis::linear(label, 0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-30) {
        let pad = 0.5 * lo.abs().max(1e-9);
        return Axis::linear(label, lo - pad, hi + pad);
    }
    Axis::linear(label, lo, hi)
}

fn times_text(times: &[f64]) -> String {
    times.iter().map(|t| format!("{t}")).collect::<Vec<_>>().join(", ")
}

/// The note of a panel whose step is not at the time asked.
fn asked_note(p: &Picked) -> Option<String> {
    let off = p
        .asked
        .iter()
        .any(|t| (t - p.time).abs() > 1e-9 * p.time.abs().max(1.0));
    off.then(|| format!("asked t = {} s: the nearest analysed step", times_text(&p.asked)))
}

/// Fig. 3: the runs side by side at each time (the first run's nearest steps; the others at
/// theirs nearest to those). None when the first run has no analysed step.
pub fn fig3(runs: &[DrawnRun], times: &[f64]) -> Result<Option<Figure>, AnalyzeError> {
    let Some(first) = runs.first() else {
        return Ok(None);
    };
    let picked = pick_steps(&analysed_steps(first.2), times);
    if picked.is_empty() {
        return Ok(None);
    }
    let opened: Vec<Run> = runs.iter().map(|r| Run::open(r.1)).collect::<Result<_, _>>()?;
    let mut cells: Vec<(String, &Run, Frame, &Picked)> = Vec::new();
    for p in &picked {
        for (r, run) in runs.iter().zip(&opened) {
            let own = pick_steps(&analysed_steps(r.2), &[p.time]);
            let step = own.first().map_or(p.step, |q| q.step);
            cells.push((r.0.to_string(), run, frame_at(run, step)?, p));
        }
    }
    let up = opened[0].scene.vertical_axis();
    let colour = value_axis(
        &format!("v_{} (m/s)", AXIS_NAMES[up]),
        cells.iter().flat_map(|c| c.2.velocity.iter().map(move |v| v[up])),
    );
    let mut panels = Vec::new();
    for (label, run, frame, p) in &cells {
        let scene = &run.scene;
        let mut notes = Vec::new();
        if scene.dimension == 3 {
            notes.push(format!(
                "every crystal, projected along {}",
                AXIS_NAMES[scene.depth_axis()]
            ));
        }
        notes.extend(asked_note(p));
        let chart = panel(
            scene,
            &format!("{label}: t = {:.3} s (step {})", frame.time, frame.step),
            disks(frame, scene, |_| true),
            &colour,
            notes,
        );
        panels.push((chart.to_svg(), chart.size()));
    }
    let names: Vec<&str> = runs.iter().map(|r| r.0).collect();
    Ok(Some(Figure {
        file: "fig3_snapshots.svg".into(),
        svg: tile(&panels, runs.len()),
        caption: format!(
            "Fig. 3: every crystal of {} at t = {} s (asked {} s), coloured by the vertical velocity on one range.",
            names.join(" and "),
            picked
                .iter()
                .map(|p| format!("{:.3}", p.time))
                .collect::<Vec<_>>()
                .join(", "),
            times_text(times)
        ),
    }))
}

/// Fig. 6: for each 3D run at the step nearest `time`, the crystals whose centres lie within
/// half of `thickness` mean diameters of the mid-depth plane, beside all of them projected
/// along the depth. None for a 2D run.
pub fn fig6(runs: &[DrawnRun], time: f64, thickness: f64) -> Result<Option<Figure>, AnalyzeError> {
    let mut rows = Vec::new();
    for r in runs {
        let run = Run::open(r.1)?;
        if run.scene.dimension != 3 {
            return Ok(None);
        }
        let Some(p) = pick_steps(&analysed_steps(r.2), &[time]).pop() else {
            return Ok(None);
        };
        let frame = frame_at(&run, p.step)?;
        rows.push((r.0, run, frame, p, r.2.summary.mean_diameter));
    }
    let Some(first) = rows.first() else {
        return Ok(None);
    };
    let up = first.1.scene.vertical_axis();
    let colour = value_axis(
        &format!("v_{} (m/s)", AXIS_NAMES[up]),
        rows.iter().flat_map(|r| r.2.velocity.iter().map(move |v| v[up])),
    );
    let mut panels = Vec::new();
    for (label, run, frame, p, d) in &rows {
        let scene = &run.scene;
        let depth = scene.depth_axis();
        let mid = 0.5 * (scene.domain_lo[depth] + scene.domain_hi[depth]);
        let half = 0.5 * thickness * d;
        let slab: Vec<Disk> = disks(frame, scene, |x| (x[depth] - mid).abs() <= half);
        let count = slab.len();
        let when = format!("t = {:.3} s (step {})", frame.time, frame.step);
        let mut notes = vec![format!(
            "{count} of {} crystals: centres within {:.3} mm of {} = {:.3} mm ({thickness} d̄ thick)",
            frame.position.len(),
            1e3 * half,
            AXIS_NAMES[depth],
            1e3 * mid
        )];
        notes.extend(asked_note(p));
        let slice = panel(
            scene,
            &format!("{label}: mid-depth slice, {when}"),
            slab,
            &colour,
            notes,
        );
        panels.push((slice.to_svg(), slice.size()));
        let all = panel(
            scene,
            &format!("{label}: every crystal, {when}"),
            disks(frame, scene, |_| true),
            &colour,
            vec![format!("projected along {}, the near side on top", AXIS_NAMES[depth])],
        );
        panels.push((all.to_svg(), all.size()));
    }
    Ok(Some(Figure {
        file: "fig6_slice.svg".into(),
        svg: tile(&panels, 2),
        caption: format!(
            "Fig. 6: the 3D run at t = {:.3} s (asked {time} s): a {thickness} d̄ slab at mid-depth and every crystal projected, coloured by the vertical velocity.",
            first.3.time
        ),
    }))
}

/// The cells of the x–vertical plane of a grid as rectangles coloured by Φ = 1 − ε_f (`eps_f`:
/// one step's field, linear cell index, i fastest); in 3D the middle layer along the depth
/// (the upper one of the two middle layers of an even count). With that layer's index.
pub fn phi_cells(scene: &SceneInfo, eps_f: &[f64]) -> Option<(Vec<CellRect>, usize)> {
    let grid = scene.grid.as_ref()?;
    let (up, depth) = (scene.vertical_axis(), scene.depth_axis());
    let n = grid.cells;
    if eps_f.len() != n.iter().product::<usize>() {
        return None;
    }
    let layer = n[depth] / 2;
    let h: [f64; 3] = std::array::from_fn(|a| (scene.domain_hi[a] - scene.domain_lo[a]) / n[a] as f64);
    let mut out = Vec::with_capacity(n[0] * n[up]);
    for j in 0..n[up] {
        for i in 0..n[0] {
            let mut c = [0usize; 3];
            c[0] = i;
            c[up] = j;
            c[depth] = layer;
            let index = c[0] + n[0] * (c[1] + n[1] * c[2]);
            let (x0, y0) = (
                scene.domain_lo[0] + i as f64 * h[0],
                scene.domain_lo[up] + j as f64 * h[up],
            );
            out.push(CellRect {
                x0,
                y0,
                x1: x0 + h[0],
                y1: y0 + h[up],
                value: 1.0 - eps_f[index],
            });
        }
    }
    Some((out, layer))
}

/// Fig. 7: Φ of every cell of each run's fluid table at the step nearest `time`, side by side.
/// None when a run has no melt grid or no fluid table.
pub fn fig7(runs: &[DrawnRun], time: f64) -> Result<Option<Figure>, AnalyzeError> {
    let mut maps = Vec::new();
    for r in runs {
        let run = Run::open(r.1)?;
        if run.scene.grid.is_none() || run.fluid_files.is_empty() {
            return Ok(None);
        }
        let Some(p) = pick_steps(&analysed_steps(r.2), &[time]).pop() else {
            return Ok(None);
        };
        let fields = FluidFields::read(&run, &[p.step])?;
        let Some((cells, layer)) = phi_cells(&run.scene, &fields.eps_f) else {
            return Ok(None);
        };
        maps.push((r.0, run, p, cells, layer));
    }
    let Some(first) = maps.first() else {
        return Ok(None);
    };
    let hi = maps
        .iter()
        .flat_map(|m| m.3.iter().map(|c| c.value))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let colour = Axis::linear("Φ = 1 − ε_f", 0.0, hi.max(1e-3));
    let mut panels = Vec::new();
    for (label, run, p, cells, layer) in maps.iter() {
        let scene = &run.scene;
        let grid = scene.grid.as_ref().expect("checked above");
        let (up, depth) = (scene.vertical_axis(), scene.depth_axis());
        let mut notes = vec![format!(
            "Φ of each melt-grid cell ({}×{} cells{})",
            grid.cells[0],
            grid.cells[up],
            if scene.dimension == 3 {
                format!(
                    ", layer {} of {} along {}",
                    layer + 1,
                    grid.cells[depth],
                    AXIS_NAMES[depth]
                )
            } else {
                String::new()
            }
        )];
        notes.extend(asked_note(p));
        let mut chart = panel(
            scene,
            &format!("{label}: Φ at t = {:.3} s (step {})", p.time, p.step),
            Vec::new(),
            &colour,
            notes,
        );
        chart.cells = cells.clone();
        panels.push((chart.to_svg(), chart.size()));
    }
    Ok(Some(Figure {
        file: "fig7_phi.svg".into(),
        svg: tile(&panels, maps.len()),
        caption: format!(
            "Fig. 7: the solid fraction Φ of the melt grid's cells at t = {:.3} s (asked {time} s), on one colour range.",
            first.2.time
        ),
    }))
}

/// The value of a (time, value) series at `t`, linear between its finite samples (None
/// outside them).
fn value_at(series: &[(f64, f64)], t: f64) -> Option<f64> {
    let finite: Vec<(f64, f64)> = series.iter().copied().filter(|p| p.1.is_finite()).collect();
    finite.windows(2).find_map(|w| {
        let ((t0, v0), (t1, v1)) = (w[0], w[1]);
        (t0 <= t && t <= t1).then(|| {
            if t1 > t0 {
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            } else {
                v0
            }
        })
    })
}

/// A delay as text: seconds from 1 s, milliseconds below.
pub fn delay_text(d: f64) -> String {
    if d.abs() >= 1.0 {
        format!("{d:+.3} s")
    } else {
        format!("{:+.3} ms", 1e3 * d)
    }
}

/// A horizontal bar from (t1, h) to (t2, h) with its ends marked, and its label.
fn delay_bar(chart: &mut XyChart, from: f64, to: f64, h: f64, color: Color, text: String) {
    chart.series.push(Series {
        label: None,
        points: vec![(from, h), (to, h)],
        color,
        mark: Mark::Line {
            width: 4.0,
            dashed: false,
        },
    });
    chart.series.push(Series {
        label: None,
        points: vec![(from, h), (to, h)],
        color: Color::BLACK,
        mark: Mark::Points { radius: 3.0 },
    });
    chart.annotations.push(Annotation {
        at: (from.min(to), h),
        text,
        color: Color::BLACK,
    });
}

/// The fronts of a pair over time with every delay marked: each event both runs reach (at
/// the first run's height of the series at its time), and, for each moving series, the
/// highest level of [`PairDelays`] that both reach.
pub fn fronts_delay(labels: [&str; 2], runs: [&Computed; 2], delays: &PairDelays) -> Figure {
    let t = runs
        .iter()
        .flat_map(|c| c.frames.iter().map(|m| m.time))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let t = if t.1 > t.0 { t } else { (t.0 - 0.5, t.0 + 0.5) };
    let height = runs[0].summary.height;
    let series = [level_series(runs[0]), level_series(runs[1])];
    // The heights the series span, padded by a tenth, within the tank.
    let (lo, hi) = series
        .iter()
        .flatten()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if hi > lo {
        let pad = 0.1 * (hi - lo);
        ((lo - pad).max(0.0), (hi + pad).min(height))
    } else {
        (0.0, height)
    };
    let mut chart = XyChart::new(
        &format!(
            "Fronts of {} (solid) and {} (dashed) and their delays",
            literal(labels[0]),
            literal(labels[1])
        ),
        Axis::linear("t (s)", t.0, t.1),
        Axis::linear("height above the floor (mm)", 1e3 * lo, 1e3 * hi),
    );
    chart.width = 960.0;
    let mm = |s: &[(f64, f64)]| s.iter().map(|&(t, h)| (t, 1e3 * h)).collect::<Vec<_>>();
    for (k, (name, _, _)) in series[0].iter().enumerate() {
        for (r, dashed) in [(0, false), (1, true)] {
            let points: Vec<(f64, f64)> = mm(&series[r][k].1);
            if points.iter().all(|p| !p.1.is_finite()) {
                continue;
            }
            chart.series.push(Series {
                label: Some(format!("{} {}", literal(labels[r]), literal(name))),
                points,
                color: Color::palette(k),
                mark: Mark::Line { width: 2.0, dashed },
            });
        }
    }
    let bed_top: Vec<(f64, f64)> = runs[0].frames.iter().map(|m| (m.time, m.bed_top)).collect();
    for e in &delays.events {
        let (Some(t1), Some(t2), Some(d)) = (e.first, e.second, e.delay) else {
            continue;
        };
        let (k, h) = match e.metric.as_str() {
            "plume_onset" => (0, value_at(&series[0][0].1, t1)),
            "plume_half_tank" => (0, Some(0.5 * height)),
            _ => (2, value_at(&bed_top, t1)),
        };
        if let Some(h) = h {
            delay_bar(
                &mut chart,
                t1,
                t2,
                1e3 * h,
                Color::palette(k),
                format!("{}: {}", literal(&e.metric), delay_text(d)),
            );
        }
    }
    for l in &delays.levels {
        let k = series[0].iter().position(|s| s.0 == l.metric).unwrap_or(0);
        let last = (0..l.levels.len()).rev().find(|&i| l.delay[i].is_some());
        if let Some(i) = last {
            if let (Some(t1), Some(t2), Some(d)) = (l.first[i], l.second[i], l.delay[i]) {
                delay_bar(
                    &mut chart,
                    t1,
                    t2,
                    1e3 * l.levels[i],
                    Color::palette(k),
                    format!(
                        "{} at {:.3} mm: {}",
                        literal(&l.metric),
                        1e3 * l.levels[i],
                        delay_text(d)
                    ),
                );
            }
        }
    }
    Figure {
        file: "fronts_delay.svg".into(),
        svg: chart.to_svg(),
        caption: format!(
            "The bed front median, plume front and cavity roof of {} (solid) and {} (dashed) over time; a bar joins the times both reach an event or a height, labelled with the delay.",
            labels[0], labels[1]
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Cutoff, GridInfo};

    #[test]
    fn times_past_the_end_show_the_last_step_once() {
        // Steps every 0.5 s up to 2 s: the paper's times give t = 0 and, for 6 … 25 s, t = 2 s.
        let steps: Vec<(u64, f64)> = (0..=4).map(|k| (100 * k, 0.5 * k as f64)).collect();
        let p = pick_steps(&steps, &PAPER_SNAPSHOT_TIMES);
        assert_eq!(p.len(), 2);
        assert_eq!((p[0].step, p[0].time, p[0].asked.clone()), (0, 0.0, vec![0.0]));
        assert_eq!((p[1].step, p[1].time), (400, 2.0));
        assert_eq!(p[1].asked, vec![6.0, 12.0, 15.0, 18.8, 25.0]);
        // 0.74 s is nearest 0.5 s, 0.76 s nearest 1 s; a tie (0.25 s) takes the earlier step.
        let q = pick_steps(&steps, &[0.76, 0.74, 0.25, f64::NAN]);
        let picked: Vec<u64> = q.iter().map(|p| p.step).collect();
        assert_eq!(picked, vec![0, 100, 200]);
        assert!(asked_note(&q[0]).unwrap().contains("0.25"));
        assert_eq!(asked_note(&p[0]), None);
    }

    #[test]
    fn phi_cells_of_a_3d_grid_with_gravity_along_y_are_its_mid_depth_layer() {
        // 2 × 3 × 4 cells over 2 × 3 × 4 cm, gravity along −y: x across, y up, z the depth; the
        // middle layer along z is k = 2. ε_f of cell (i, j, k) = (i + 2 j + 6 k)/100.
        let scene = SceneInfo {
            name: "grid".into(),
            gravity: [0.0, -9.81, 0.0],
            dimension: 3,
            domain_lo: [0.0; 3],
            domain_hi: [0.02, 0.03, 0.04],
            species_density: vec![2500.0],
            melt: None,
            drag: None,
            grid: Some(GridInfo {
                cells: [2, 3, 4],
                kernel: "cell".into(),
                kernel_width: None,
                periodic: [false; 3],
                inlets: Vec::new(),
            }),
            lubrication: false,
            cutoff: Cutoff::Relative(1.0),
        };
        assert_eq!((scene.vertical_axis(), scene.depth_axis()), (1, 2));
        let eps: Vec<f64> = (0..24).map(|c| c as f64 / 100.0).collect();
        let (cells, layer) = phi_cells(&scene, &eps).unwrap();
        assert_eq!((cells.len(), layer), (6, 2));
        // Cell (1, 2, 2): x 1–2 cm, y 2–3 cm, Φ = 1 − (1 + 4 + 12)/100.
        let c = cells[2 * 2 + 1];
        assert_eq!((c.x0, c.x1, c.y0, c.y1), (0.01, 0.02, 0.02, 0.03));
        assert!((c.value - 0.83).abs() < 1e-15, "{c:?}");
        // Gravity along −z: z up, y the depth, middle layer j = 1 of 3.
        let mut upright = scene.clone();
        upright.gravity = [0.0, 0.0, -9.81];
        let (cells, layer) = phi_cells(&upright, &eps).unwrap();
        assert_eq!((cells.len(), layer), (8, 1));
        // Cell (i = 0, j = 1, k = 3): Φ = 1 − (0 + 2 + 18)/100, at z 3–4 cm.
        let c = cells[3 * 2];
        assert_eq!((c.y0, c.y1), (0.03, 0.04));
        assert!((c.value - 0.8).abs() < 1e-15, "{c:?}");
        assert_eq!(phi_cells(&scene, &eps[..23]), None);
    }

    #[test]
    fn a_series_is_read_between_its_samples() {
        let s = [(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)];
        assert_eq!(value_at(&s, 1.0), Some(2.0));
        assert_eq!(value_at(&s, 2.5), None);
        assert_eq!(delay_text(0.026), "+26.000 ms");
        assert_eq!(delay_text(-1.1), "-1.100 s");
    }
}
