//! The figures of a run analysis, built on [`crate::plots`] and [`crate::figures`]: the group's
//! time series (the paper's Fig. 4), its trajectory on the force diagram (Fig. 5F), and
//! snapshots of every particle coloured by v_p (Fig. 5A–E) or by Φ (Fig. 7).

use crate::figures::force_diagram;
use crate::fluid_fields::Reading;
use crate::metrics::Row;
use crate::plots::{literal, Axis, Color, Disk, DiskChart, Mark, Segment, Series, XyChart};
use crate::scene::SceneInfo;

/// Several SVG documents stacked vertically into one (each keeps its own clip ids, prefixed).
pub fn stack(panels: &[String], width: f64, heights: &[f64]) -> String {
    let total: f64 = heights.iter().sum();
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{total:.0}\" viewBox=\"0 0 {width:.0} {total:.0}\">\n"
    );
    let mut y = 0.0;
    for (k, (svg, h)) in panels.iter().zip(heights).enumerate() {
        let renamed = svg
            .replace("id=\"clip", &format!("id=\"p{k}clip"))
            .replace("url(#clip", &format!("url(#p{k}clip"));
        out.push_str(&format!("<g transform=\"translate(0 {y:.0})\">\n"));
        out.push_str(&renamed);
        out.push_str("</g>\n");
        y += h;
    }
    out.push_str("</svg>\n");
    out
}

/// SVG documents, each with its (width, height), laid out row by row in `columns` columns: a
/// column as wide as its widest panel, a row as tall as its tallest (clip ids prefixed, as in
/// [`stack`]).
pub fn tile(panels: &[(String, (f64, f64))], columns: usize) -> String {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let mut widths = vec![0.0f64; columns];
    let mut heights = vec![0.0f64; rows];
    for (k, (_, (w, h))) in panels.iter().enumerate() {
        widths[k % columns] = widths[k % columns].max(*w);
        heights[k / columns] = heights[k / columns].max(*h);
    }
    let (total_w, total_h): (f64, f64) = (widths.iter().sum(), heights.iter().sum());
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{total_w:.0}\" height=\"{total_h:.0}\" viewBox=\"0 0 {total_w:.0} {total_h:.0}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for (k, (svg, _)) in panels.iter().enumerate() {
        // A fold from +0: the sum of an empty slice of f64 is −0, printed "-0".
        let x = widths[..k % columns].iter().fold(0.0, |a, b| a + b);
        let y = heights[..k / columns].iter().fold(0.0, |a, b| a + b);
        let renamed = svg
            .replace("id=\"clip", &format!("id=\"p{k}clip"))
            .replace("url(#clip", &format!("url(#p{k}clip"));
        out.push_str(&format!("<g transform=\"translate({x:.0} {y:.0})\">\n"));
        out.push_str(&renamed);
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |r, v| {
        Some(r.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v))))
    })
}

/// A linear range with 5 % margins around `values` (a unit range around a constant).
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    match finite_range(values) {
        None => (0.0, 1.0),
        Some((lo, hi)) if hi - lo <= 0.0 => (lo - 0.5 * lo.abs().max(1e-12), hi + 0.5 * hi.abs().max(1e-12)),
        Some((lo, hi)) => (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)),
    }
}

/// A log range of whole decades around the positive `values`.
fn decades(values: impl Iterator<Item = f64>) -> (f64, f64) {
    match finite_range(values.filter(|v| *v > 0.0)) {
        None => (1e-6, 1.0),
        Some((lo, hi)) => {
            let lo = 10f64.powf(lo.log10().floor());
            let hi = 10f64.powf(hi.log10().ceil());
            (lo, if hi > lo { hi } else { lo * 10.0 })
        }
    }
}

fn raw_points(label: &str, rows: &[Row], f: impl Fn(&Row) -> f64, color: Color) -> Series {
    Series {
        label: Some(label.into()),
        points: rows.iter().map(|r| (r.time, f(r))).collect(),
        color,
        mark: Mark::Points { radius: 2.0 },
    }
}

/// The time series (Fig. 4): Φ/Φmax, β, v_p and v_f of the group (points raw, lines smoothed).
pub fn time_series(rows: &[Row], phimax: f64, title: &str) -> String {
    let (t0, t1) = padded(rows.iter().map(|r| r.time));
    let mut phi = XyChart::new(
        &format!("{title}: packing and incidence"),
        Axis::linear("t (s)", t0, t1),
        Axis::linear(
            &format!("Φ/Φmax (Φmax = {phimax})"),
            0.0,
            1.1f64.max(padded(rows.iter().map(|r| r.phi_over_phimax)).1),
        ),
    );
    phi.height = 360.0;
    phi.series
        .push(raw_points("Φ/Φmax", rows, |r| r.phi_over_phimax, Color::BLUE));
    phi.series.push(Series::line(
        "Φ/Φmax smoothed",
        rows.iter().map(|r| (r.time, r.phi_smooth / phimax)).collect(),
        Color::BLUE,
    ));
    phi.series
        .push(raw_points("β/90°", rows, |r| r.beta_deg / 90.0, Color::PURPLE));
    phi.series.push(Series::line(
        "β/90° smoothed",
        rows.iter().map(|r| (r.time, r.beta_deg_smooth / 90.0)).collect(),
        Color::PURPLE,
    ));
    let (lo, hi) = decades(rows.iter().flat_map(|r| [r.v_p, r.v_f, r.v_p_smooth, r.v_f_smooth]));
    let mut speeds = XyChart::new(
        &format!("{title}: relative speeds"),
        Axis::linear("t (s)", t0, t1),
        Axis::log("speed (m/s)", lo, hi),
    );
    speeds.height = 360.0;
    speeds.series.push(raw_points("v_p", rows, |r| r.v_p, Color::RED));
    speeds.series.push(Series::line(
        "v_p smoothed",
        rows.iter().map(|r| (r.time, r.v_p_smooth)).collect(),
        Color::RED,
    ));
    speeds.series.push(raw_points("v_f", rows, |r| r.v_f, Color::GREEN));
    speeds.series.push(Series::line(
        "v_f smoothed",
        rows.iter().map(|r| (r.time, r.v_f_smooth)).collect(),
        Color::GREEN,
    ));
    stack(
        &[phi.to_svg(), speeds.to_svg()],
        phi.width,
        &[phi.height, speeds.height],
    )
}

/// The group's trajectory on the force diagram (Fig. 5F), from its first to its last step; None
/// when no step can be placed on it (x and y must be positive: a run without melt has v_f = 0
/// and so no y), rather than an empty diagram under a trajectory's legend.
pub fn trajectory(rows: &[Row]) -> Option<XyChart> {
    let points: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.x > 0.0 && r.y > 0.0)
        .map(|r| (r.x, r.y))
        .collect();
    let (&first, &last) = (points.first()?, points.last()?);
    let (lo, hi) = decades(points.iter().flat_map(|p| [p.0, p.1]));
    let (min, max) = (lo.min(1e-2), hi.max(1e2));
    let overlays = vec![
        Series {
            label: Some(format!("group trajectory ({} steps)", points.len())),
            points,
            color: Color::RED,
            mark: Mark::Line {
                width: 2.0,
                dashed: false,
            },
        },
        Series::points("first step", vec![first], Color::BLACK, 5.0),
        Series::points("last step", vec![last], Color::PURPLE, 5.0),
    ];
    let mut chart = force_diagram(min, max, overlays);
    chart.title = "Group trajectory on the force diagram (Fig. 5F)".into();
    Some(chart)
}

/// What every snapshot of a run shows besides the particles: the section of the domain, the
/// inlets drawn on their walls, and the notes under the chart.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotView {
    pub domain: ([f64; 3], [f64; 3]),
    pub two_d: bool,
    /// The axis drawn upwards ([`SceneInfo::vertical_axis`]).
    pub vertical: usize,
    pub inlets: Vec<Segment>,
    pub notes: Vec<String>,
}

/// The colour the analysed group is outlined in, and the colour of the inlets.
pub const GROUP_OUTLINE: Color = Color::RED;
pub const INLET_COLOR: Color = Color::ORANGE;

impl SnapshotView {
    /// The view of `scene`'s snapshots, whose group has `group_size` particles.
    pub fn new(scene: &SceneInfo, group_size: usize) -> Self {
        let two_d = scene.dimension == 2;
        let (vertical, depth) = (scene.vertical_axis(), scene.depth_axis());
        let (lo, hi) = (scene.domain_lo, scene.domain_hi);
        let mut inlets = Vec::new();
        let mut notes = vec![format!("red outline: the analysed group ({group_size} particles)")];
        for inlet in scene.grid.iter().flat_map(|g| &g.inlets) {
            let axis = match inlet.side.get(..1) {
                Some("x") => 0,
                Some("y") => 1,
                _ => 2,
            };
            let wall = if inlet.side.ends_with("_lo") {
                lo[axis]
            } else {
                hi[axis]
            };
            let what = format!("melt inlet on the {} wall, {} m/s", literal(&inlet.side), inlet.speed);
            if axis == depth {
                notes.push(format!("{what} (not in this section)"));
                continue;
            }
            let segment = if axis == 0 {
                ((wall, inlet.from[vertical]), (wall, inlet.to[vertical]))
            } else {
                ((inlet.from[0], wall), (inlet.to[0], wall))
            };
            inlets.push(Segment {
                from: segment.0,
                to: segment.1,
                color: INLET_COLOR,
                width: 7.0,
            });
            notes.push(format!("orange bar: {what}"));
        }
        SnapshotView {
            domain: (lo, hi),
            two_d,
            vertical,
            inlets,
            notes,
        }
    }
}

/// Every particle of a step as a disk coloured by `values`, the group (`in_group`) outlined and
/// the inlets drawn (x against the vertical axis: the slab's x–y plane in 2D, in 3D the
/// projection along the depth axis). `note` is one more line under the chart.
#[allow(clippy::too_many_arguments)]
pub fn snapshot(
    view: &SnapshotView,
    title: &str,
    positions: &[[f64; 3]],
    radii: &[f64],
    values: &[f64],
    in_group: &[bool],
    value_axis: Axis,
    note: Option<&str>,
) -> DiskChart {
    let vertical = view.vertical;
    let (lo, hi) = view.domain;
    let disks = (0..positions.len())
        .map(|k| Disk {
            x: positions[k][0],
            y: positions[k][vertical],
            radius: radii[k],
            value: values[k],
            outlined: in_group.get(k).copied().unwrap_or(false),
        })
        .collect();
    let mut chart = DiskChart::new(
        title,
        Axis::linear("x (m)", lo[0], hi[0]),
        Axis::linear(["x (m)", "y (m)", "z (m)"][vertical], lo[vertical], hi[vertical]),
        disks,
        value_axis,
        520.0,
    );
    chart.outline = GROUP_OUTLINE;
    chart.segments = view.inlets.clone();
    chart.notes = view.notes.clone();
    chart.notes.extend(note.map(str::to_string));
    chart
}

/// The colour axis of the v_p snapshots of a run, from every snapshot's values (the same range
/// on every frame, so that frames compare): whole decades up to the largest value, at most six
/// (smaller speeds take the lowest colour).
pub fn speed_axis(label: &str, values: &[f64]) -> Axis {
    let (lo, hi) = decades(values.iter().copied());
    Axis::log(label, lo.max(hi * 1e-6), hi)
}

/// The colour axis of the Φ snapshots of a run, from every snapshot's values: 0 to the larger of
/// Φmax and the largest value.
pub fn phi_axis(values: &[f64], phimax: f64) -> Axis {
    let hi = finite_range(values.iter().copied()).map_or(phimax, |(_, hi)| hi.max(phimax));
    Axis::linear("Φ", 0.0, hi)
}

/// How the Φ of a snapshot was obtained, one line: from the melt grid with the analysis'
/// reading (with the cell reading every particle of a cell shows the cell's Φ, so the picture
/// is made of blocks; the interpolated reading is smooth between cell centres), or from a
/// sampling sphere around each centre (a run without a grid).
pub fn phi_note(scene: &SceneInfo, reading: Option<Reading>, phi_radius: f64) -> String {
    let cells = |g: &crate::scene::GridInfo| format!("{}×{} cells", g.cells[0], g.cells[scene.vertical_axis()]);
    match (&scene.grid, reading) {
        (Some(g), Some(Reading::Cell)) => format!(
            "Φ of the melt-grid cell holding each centre (reading cell, {}): particles of one cell share its Φ, hence the blocks",
            cells(g)
        ),
        (Some(g), Some(Reading::Interpolated)) => format!(
            "Φ of the melt grid ({}) interpolated {} from the cell centres to each centre (reading interpolated)",
            cells(g),
            if scene.dimension == 2 { "bilinearly" } else { "trilinearly" }
        ),
        _ => format!("Φ: solid volume fraction in a sphere of radius {phi_radius} mean diameters around each centre"),
    }
}

/// One snapshot step's particles, as the figures need them.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotData {
    pub step: u64,
    pub time: f64,
    pub positions: Vec<[f64; 3]>,
    pub radii: Vec<f64>,
    pub v_p: Vec<f64>,
    pub phi: Vec<f64>,
    pub in_group: Vec<bool>,
}

/// A figure file and its one-line caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub file: String,
    pub svg: String,
    pub caption: String,
}

/// The v_p and Φ snapshots of a run: the colour range of each quantity fixed over all of them.
pub fn snapshots(data: &[SnapshotData], view: &SnapshotView, phimax: f64, phi_note: &str) -> Vec<Figure> {
    let speed = speed_axis(
        "v_p (m/s)",
        &data.iter().flat_map(|d| d.v_p.iter().copied()).collect::<Vec<_>>(),
    );
    let phi = phi_axis(
        &data.iter().flat_map(|d| d.phi.iter().copied()).collect::<Vec<_>>(),
        phimax,
    );
    let mut out = Vec::new();
    for d in data {
        let when = format!("step {} (t = {:.4} s)", d.step, d.time);
        let chart = snapshot(
            view,
            &format!("v_p of every particle, {when}"),
            &d.positions,
            &d.radii,
            &d.v_p,
            &d.in_group,
            speed.clone(),
            Some("v_p = |Σ (v_i − v_k)| over the neighbours within the lubrication cutoff; one colour range for all snapshots"),
        );
        out.push(Figure {
            file: format!("snapshot_vp_{:08}.svg", d.step),
            svg: chart.to_svg(),
            caption: format!(
                "Particles coloured by v_p, their summed velocity relative to their neighbours, {when} (Fig. 5A–E)."
            ),
        });
        let chart = snapshot(
            view,
            &format!("Φ at every particle, {when}"),
            &d.positions,
            &d.radii,
            &d.phi,
            &d.in_group,
            phi.clone(),
            Some(phi_note),
        );
        out.push(Figure {
            file: format!("snapshot_phi_{:08}.svg", d.step),
            svg: chart.to_svg(),
            caption: format!("Particles coloured by the solid fraction Φ around them, {when} (Fig. 7)."),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_take_the_widest_of_each_column_and_the_tallest_of_each_row() {
        let panel = |k: usize| format!("<svg><clipPath id=\"clip1\"/><g clip-path=\"url(#clip1)\">{k}</g></svg>\n");
        let panels = vec![
            (panel(0), (100.0, 50.0)),
            (panel(1), (80.0, 70.0)),
            (panel(2), (60.0, 40.0)),
        ];
        let svg = tile(&panels, 2);
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"180\" height=\"110\""));
        assert!(
            svg.contains(
                "<g transform=\"translate(100 0)\">\n<svg><clipPath id=\"p1clip1\"/><g clip-path=\"url(#p1clip1)\">1"
            ),
            "{svg}"
        );
        assert!(svg.contains("<g transform=\"translate(0 70)\">\n<svg><clipPath id=\"p2clip1\"/>"));
    }
}
