//! The paper's run metrics (its §3) from recorded frames alone: the bed's lower front and its
//! dominant wavelength, the plume, the bed's top (for the cavity of [`crate::cavity`]) and the
//! granular vortices. Heights are along the vertical axis (against gravity: y in a 2D slab, y
//! or z in 3D, [`SceneInfo::vertical_axis`]) measured from the floor; columns are along x.
//!
//! Operational definitions (lengths in the first frame's mean diameter d̄):
//!
//! * **clusters**: two crystals are linked when their surface gap is at most `link_gap` d̄;
//!   a cluster is a connected set of links. The **bed** is the largest cluster (ties: the one
//!   holding the lowest frame index).
//! * **lower front**: the domain's width is cut into columns of about `column_width` d̄; in each
//!   column the front height is the lowest centre of a bed crystal in it (NaN for a column
//!   without one). Its **median** over columns is the front's height, robust to a few fingers.
//! * **dominant wavelength**: the column heights (NaN columns filled linearly from their
//!   defined neighbours), less their mean, Fourier-transformed along x; the wavelength is the
//!   domain width over the mode k ≥ 1 of largest power (None with fewer than 4 defined columns
//!   or a flat front), with that mode's amplitude.
//! * **plume**: the lowest centre of any crystal in a cluster of at least `min_cluster` crystals
//!   (the bed's own fingers included, isolated stragglers not) is the **plume front**; its
//!   **depth** is the front's median height minus the plume front's height. **Onset** is the
//!   first time the depth exceeds `onset_depth` d̄ (linearly interpolated between recorded
//!   frames); the plume **reaches half the tank height** when the plume front first comes down
//!   to half the domain's height at or after the onset (interpolated likewise; none without an
//!   onset, so a bed resting on the floor has none).
//! * **bed top**: in each column the highest crystal centre; its median over columns.
//! * **granular vortices**: the crystals' velocity (x and vertical components) averaged in
//!   square cells of about `vortex_cell` d̄ over the vertical section (empty cells at rest), its
//!   vorticity ω = ∂v_up/∂x − ∂v_x/∂up by central differences (one-sided at the section's
//!   edges), and the circulation Γ = Σ ω A of the cells in each half of the section (cell
//!   centres left and right of the mid-width). Γ > 0 turns counter-clockwise with x to the
//!   right and up upwards; two counter-rotating vortices have Γ of opposite signs.

use serde::Serialize;

use crate::load::Frame;
use crate::scene::SceneInfo;

/// The choices of the definitions above, in mean diameters where a length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BedParams {
    pub link_gap: f64,
    pub column_width: f64,
    pub min_cluster: usize,
    pub onset_depth: f64,
    pub vortex_cell: f64,
}

impl Default for BedParams {
    fn default() -> Self {
        BedParams {
            link_gap: 0.5,
            column_width: 1.0,
            min_cluster: 10,
            onset_depth: 3.0,
            vortex_cell: 2.0,
        }
    }
}

/// The section a scene's metrics are measured in: x across, `up` against gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    pub up: usize,
    pub x_lo: f64,
    pub x_hi: f64,
    pub floor: f64,
    pub ceiling: f64,
}

impl Section {
    pub fn of(scene: &SceneInfo) -> Section {
        let up = scene.vertical_axis();
        Section {
            up,
            x_lo: scene.domain_lo[0],
            x_hi: scene.domain_hi[0],
            floor: scene.domain_lo[up],
            ceiling: scene.domain_hi[up],
        }
    }

    pub fn width(&self) -> f64 {
        self.x_hi - self.x_lo
    }

    pub fn height(&self) -> f64 {
        self.ceiling - self.floor
    }
}

/// Mean diameter of a frame's crystals (0 without any).
pub fn mean_diameter(frame: &Frame) -> f64 {
    if frame.radius.is_empty() {
        0.0
    } else {
        2.0 * frame.radius.iter().sum::<f64>() / frame.radius.len() as f64
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The cluster of every crystal (the smallest frame index in it), linked when their surface gap
/// is at most `link` metres.
pub fn cluster_labels(frame: &Frame, link: f64) -> Vec<usize> {
    let n = frame.position.len();
    let mut parent: Vec<usize> = (0..n).collect();
    if n == 0 {
        return parent;
    }
    let r_max = frame.radius.iter().copied().fold(0.0, f64::max);
    let size = (2.0 * r_max + link).max(f64::MIN_POSITIVE);
    let mut lo = [f64::INFINITY; 3];
    for p in &frame.position {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
        }
    }
    let key = |p: &[f64; 3]| -> [i64; 3] { std::array::from_fn(|a| ((p[a] - lo[a]) / size).floor() as i64) };
    let mut cells: std::collections::BTreeMap<[i64; 3], Vec<usize>> = std::collections::BTreeMap::new();
    for (i, p) in frame.position.iter().enumerate() {
        cells.entry(key(p)).or_default().push(i);
    }
    for (i, p) in frame.position.iter().enumerate() {
        let c = key(p);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(others) = cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                        continue;
                    };
                    for &k in others {
                        if k <= i {
                            continue;
                        }
                        let q = frame.position[k];
                        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
                        if d - frame.radius[i] - frame.radius[k] <= link {
                            let (a, b) = (find(&mut parent, i), find(&mut parent, k));
                            if a != b {
                                parent[a.max(b)] = a.min(b);
                            }
                        }
                    }
                }
            }
        }
    }
    (0..n).map(|i| find(&mut parent, i)).collect()
}

/// The number of crystals of each cluster label.
fn cluster_sizes(labels: &[usize]) -> Vec<usize> {
    let mut sizes = vec![0usize; labels.len()];
    for &l in labels {
        sizes[l] += 1;
    }
    sizes
}

/// The median of the finite values (NaN if none).
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The dominant wavelength of a front.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Wavelength {
    /// m.
    pub wavelength: f64,
    /// The mode number k (periods across the domain) and its amplitude (m).
    pub mode: usize,
    pub amplitude: f64,
}

/// The dominant wavelength of heights sampled at `n` equal columns across `width`.
pub fn dominant_wavelength(heights: &[f64], width: f64) -> Option<Wavelength> {
    let n = heights.len();
    let defined: Vec<usize> = (0..n).filter(|&c| heights[c].is_finite()).collect();
    if defined.len() < 4 {
        return None;
    }
    // Fill undefined columns linearly between their defined neighbours (the nearest one at
    // the ends).
    let filled: Vec<f64> = (0..n)
        .map(|c| {
            if heights[c].is_finite() {
                return heights[c];
            }
            let before = defined.iter().rev().find(|&&k| k < c);
            let after = defined.iter().find(|&&k| k > c);
            match (before, after) {
                (Some(&a), Some(&b)) => {
                    let t = (c - a) as f64 / (b - a) as f64;
                    heights[a] + t * (heights[b] - heights[a])
                }
                (Some(&a), None) => heights[a],
                (None, Some(&b)) => heights[b],
                (None, None) => 0.0,
            }
        })
        .collect();
    let mean = filled.iter().sum::<f64>() / n as f64;
    let mut best: Option<(usize, f64)> = None;
    for k in 1..=n / 2 {
        let (mut re, mut im) = (0.0, 0.0);
        for (c, h) in filled.iter().enumerate() {
            let phase = 2.0 * std::f64::consts::PI * (k * c) as f64 / n as f64;
            re += (h - mean) * phase.cos();
            im -= (h - mean) * phase.sin();
        }
        let power = re * re + im * im;
        if best.is_none_or(|(_, p)| power > p) {
            best = Some((k, power));
        }
    }
    let (mode, power) = best?;
    // A mode's amplitude from its DFT coefficient: 2|H_k|/n (|H_k|/n at the Nyquist mode).
    let scale = if 2 * mode == n { 1.0 } else { 2.0 };
    let amplitude = scale * power.sqrt() / n as f64;
    (amplitude > 1e-12 * width).then_some(Wavelength {
        wavelength: width / mode as f64,
        mode,
        amplitude,
    })
}

/// What one frame gives.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMetrics {
    pub step: u64,
    pub time: f64,
    /// Front height of each column above the floor (NaN: no bed crystal in it), m.
    pub front: Vec<f64>,
    pub front_median: f64,
    pub wavelength: Option<Wavelength>,
    /// Plume front height above the floor and its depth below the front's median, m.
    pub plume_front: f64,
    pub plume_depth: f64,
    /// Bed top above the floor (median over columns of the highest centre), m.
    pub bed_top: f64,
    /// Circulation of the crystals' velocity in the left and right halves, m²/s.
    pub circulation: [f64; 2],
    /// Crystals in the bed cluster.
    pub bed_size: usize,
}

/// The columns across a section for mean diameter `d` and `params`: their count and width.
pub fn columns(section: &Section, d: f64, params: &BedParams) -> (usize, f64) {
    // The small slack keeps a width that is a whole number of columns from losing one to rounding.
    let n = ((section.width() / (params.column_width * d) + 1e-9).floor() as usize).max(1);
    (n, section.width() / n as f64)
}

fn column_of(section: &Section, n: usize, width: f64, x: f64) -> usize {
    (((x - section.x_lo) / width).floor().max(0.0) as usize).min(n - 1)
}

/// The circulation of the crystals' velocity in the two halves of the section, with cells of
/// side about `cell` m.
pub fn circulation(frame: &Frame, section: &Section, cell: f64) -> [f64; 2] {
    let up = section.up;
    let nx = ((section.width() / cell).round() as usize).max(2);
    let nu = ((section.height() / cell).round() as usize).max(2);
    let (hx, hu) = (section.width() / nx as f64, section.height() / nu as f64);
    let mut sum = vec![[0.0f64; 2]; nx * nu];
    let mut count = vec![0usize; nx * nu];
    for (p, v) in frame.position.iter().zip(&frame.velocity) {
        let i = (((p[0] - section.x_lo) / hx).floor().max(0.0) as usize).min(nx - 1);
        let j = (((p[up] - section.floor) / hu).floor().max(0.0) as usize).min(nu - 1);
        sum[i + nx * j][0] += v[0];
        sum[i + nx * j][1] += v[up];
        count[i + nx * j] += 1;
    }
    let vel = |i: usize, j: usize, a: usize| {
        let c = i + nx * j;
        if count[c] == 0 {
            0.0
        } else {
            sum[c][a] / count[c] as f64
        }
    };
    // d/dx of component a at (i, j): central inside, one-sided at the edges.
    let ddx = |i: usize, j: usize, a: usize| {
        let (l, r) = (i.saturating_sub(1), (i + 1).min(nx - 1));
        (vel(r, j, a) - vel(l, j, a)) / ((r - l) as f64 * hx)
    };
    let ddu = |i: usize, j: usize, a: usize| {
        let (b, t) = (j.saturating_sub(1), (j + 1).min(nu - 1));
        (vel(i, t, a) - vel(i, b, a)) / ((t - b) as f64 * hu)
    };
    let middle = 0.5 * (section.x_lo + section.x_hi);
    let mut out = [0.0; 2];
    for j in 0..nu {
        for i in 0..nx {
            let omega = ddx(i, j, 1) - ddu(i, j, 0);
            let centre = section.x_lo + (i as f64 + 0.5) * hx;
            out[usize::from(centre > middle)] += omega * hx * hu;
        }
    }
    out
}

/// The metrics of one frame; `d` is the run's mean diameter (of its first frame).
pub fn frame_metrics(frame: &Frame, section: &Section, d: f64, params: &BedParams) -> FrameMetrics {
    let up = section.up;
    let labels = cluster_labels(frame, params.link_gap * d);
    let sizes = cluster_sizes(&labels);
    let bed = (0..sizes.len()).max_by(|&a, &b| sizes[a].cmp(&sizes[b]).then(b.cmp(&a)));
    let (n, width) = columns(section, d, params);
    let mut front = vec![f64::NAN; n];
    let mut top = vec![f64::NAN; n];
    let mut plume_front = f64::NAN;
    for (i, p) in frame.position.iter().enumerate() {
        let c = column_of(section, n, width, p[0]);
        let h = p[up] - section.floor;
        top[c] = if top[c].is_nan() { h } else { top[c].max(h) };
        if Some(labels[i]) == bed {
            front[c] = if front[c].is_nan() { h } else { front[c].min(h) };
        }
        if sizes[labels[i]] >= params.min_cluster {
            plume_front = if plume_front.is_nan() { h } else { plume_front.min(h) };
        }
    }
    let front_median = median(&front);
    FrameMetrics {
        step: frame.step,
        time: frame.time,
        wavelength: dominant_wavelength(&front, section.width()),
        front,
        front_median,
        plume_front,
        plume_depth: front_median - plume_front,
        bed_top: median(&top),
        circulation: circulation(frame, section, params.vortex_cell * d),
        bed_size: bed.map_or(0, |b| sizes[b]),
    }
}

/// The first time the series (time, value) reaches `level` going in the direction `rising`
/// (linearly interpolated between the two samples around the crossing; the first sample when
/// it is already there). NaN samples are skipped.
pub fn crossing_time(series: &[(f64, f64)], level: f64, rising: bool) -> Option<f64> {
    let reached = |v: f64| if rising { v >= level } else { v <= level };
    let mut previous: Option<(f64, f64)> = None;
    for &(t, v) in series.iter().filter(|(_, v)| v.is_finite()) {
        if reached(v) {
            return Some(match previous {
                Some((t0, v0)) if v != v0 => t0 + (level - v0) / (v - v0) * (t - t0),
                _ => t,
            });
        }
        previous = Some((t, v));
    }
    None
}

/// The events of a run, in seconds (None when not reached in the recorded time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Events {
    /// The plume's depth below the front first exceeds `onset_depth` d̄.
    pub plume_onset: Option<f64>,
    /// The plume front first comes down to half the tank height.
    pub plume_half_tank: Option<f64>,
    /// The cavity roof above the inlet first reaches the bed top (within one d̄) or its column
    /// empties ([`crate::cavity`]).
    pub cavity_reaches_top: Option<f64>,
}

/// The plume events of a run's frame metrics.
pub fn plume_events(metrics: &[FrameMetrics], section: &Section, d: f64, params: &BedParams) -> Events {
    let depth: Vec<(f64, f64)> = metrics.iter().map(|m| (m.time, m.plume_depth)).collect();
    let plume: Vec<(f64, f64)> = metrics.iter().map(|m| (m.time, m.plume_front)).collect();
    let onset = crossing_time(&depth, params.onset_depth * d, true);
    // Half the tank is a plume's arrival only once there is a plume: from the last sample at
    // or before the onset (a bed resting on the floor is below half the tank from the start).
    let half_tank = onset.and_then(|t0| {
        let start = plume.iter().rposition(|p| p.0 <= t0).unwrap_or(0);
        crossing_time(&plume[start..], 0.5 * section.height(), false).filter(|&t| t >= t0)
    });
    Events {
        plume_onset: onset,
        plume_half_tank: half_tank,
        cavity_reaches_top: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(position: Vec<[f64; 3]>, velocity: Vec<[f64; 3]>, radius: f64) -> Frame {
        let n = position.len();
        Frame {
            step: 0,
            time: 0.0,
            id: (1..=n as u32).collect(),
            species: vec![0; n],
            radius: vec![radius; n],
            position,
            velocity,
            phi: None,
            fluid_velocity: None,
        }
    }

    fn section() -> Section {
        Section {
            up: 1,
            x_lo: 0.0,
            x_hi: 0.064,
            floor: 0.0,
            ceiling: 0.1,
        }
    }

    #[test]
    fn a_sinusoidal_front_has_its_wavelength_and_amplitude() {
        // 64 columns over 64 mm, front h = 50 mm + 2 mm sin(2π · 4 x / L) + 0.5 mm sin(2π · 9 x / L):
        // dominant mode 4, wavelength 16 mm, amplitude 2 mm.
        let n = 64;
        let h: Vec<f64> = (0..n)
            .map(|c| {
                let x = c as f64 / n as f64;
                0.05 + 2e-3 * (2.0 * std::f64::consts::PI * 4.0 * x).sin()
                    + 0.5e-3 * (2.0 * std::f64::consts::PI * 9.0 * x).sin()
            })
            .collect();
        let w = dominant_wavelength(&h, 0.064).unwrap();
        assert_eq!(w.mode, 4);
        assert!((w.wavelength - 0.016).abs() < 1e-15);
        assert!((w.amplitude - 2e-3).abs() < 1e-12, "{w:?}");
        // A flat front, or too few columns, has none.
        assert_eq!(dominant_wavelength(&[0.05; 16], 0.064), None);
        assert_eq!(dominant_wavelength(&[0.05, f64::NAN, 0.04, 0.05], 0.064), None);
    }

    /// A bed of touching crystals (d = 1 mm) on a square lattice filling 0 ≤ x < 64 mm from
    /// height `bottom(x)` to 90 mm, plus `extra` crystals.
    fn bed(bottom: impl Fn(f64) -> f64, extra: Vec<[f64; 3]>) -> Frame {
        let d = 1e-3;
        let mut pos = Vec::new();
        for i in 0..64 {
            let x = (i as f64 + 0.5) * d;
            let mut k = 0;
            while 0.09 - k as f64 * d >= bottom(x) {
                pos.push([x, 0.09 - k as f64 * d, 0.0]);
                k += 1;
            }
        }
        pos.extend(extra);
        let n = pos.len();
        frame(pos, vec![[0.0; 3]; n], 0.5 * d)
    }

    #[test]
    fn the_front_follows_the_lowest_bed_crystal_of_each_column() {
        // Bottom at 60 mm + 3 mm where sin(2π · 8 x / L) > 0: mode 8, λ = 8 mm. A crystal far
        // below the bed (y = 10 mm) is not in the bed and leaves the front alone.
        let s = section();
        let bottom = |x: f64| {
            if (2.0 * std::f64::consts::PI * 8.0 * x / 0.064).sin() > 0.0 {
                0.0635
            } else {
                0.0605
            }
        };
        let f = bed(bottom, vec![[0.0105, 0.01, 0.0]]);
        let m = frame_metrics(&f, &s, 1e-3, &BedParams::default());
        assert_eq!(m.front.len(), 64);
        assert!((m.front[1] - 0.064).abs() < 1e-12, "{}", m.front[1]);
        let w = m.wavelength.unwrap();
        assert_eq!(w.mode, 8);
        assert!((w.wavelength - 0.008).abs() < 1e-15);
        // The straggler is a cluster of 1 < min_cluster: the plume front is the bed's lowest
        // crystal (61 mm), 1.5 mm below the median front (62.5 mm, half the columns at 64 mm).
        assert!((m.front_median - 0.0625).abs() < 1e-12, "{}", m.front_median);
        assert!((m.plume_depth - 1.5e-3).abs() < 1e-12, "{}", m.plume_depth);
        assert!((m.bed_top - 0.09).abs() < 1e-12);
    }

    #[test]
    fn a_detached_cluster_is_a_plume_and_its_onset_and_half_tank_times_interpolate() {
        // A flat bed whose lowest centres are at 61 mm and a 4 × 4 block of touching crystals
        // (16 ≥ min_cluster) whose lowest centre is at height h: the plume depth is 61 mm − h.
        let s = section();
        let block = |h: f64| -> Vec<[f64; 3]> {
            (0..16)
                .map(|k| [0.03 + (k % 4) as f64 * 1e-3, h + (k / 4) as f64 * 1e-3, 0.0])
                .collect()
        };
        let params = BedParams::default();
        // Frames at t = 0, 1, 2, 3 s with the block's bottom at 59, 55, 45, 35 mm.
        let metrics: Vec<FrameMetrics> = [0.059, 0.055, 0.045, 0.035]
            .iter()
            .enumerate()
            .map(|(k, &h)| {
                let mut f = bed(|_| 0.0605, block(h));
                f.time = k as f64;
                frame_metrics(&f, &s, 1e-3, &params)
            })
            .collect();
        assert!(
            (metrics[1].plume_depth - 0.006).abs() < 1e-12,
            "{:?}",
            metrics[1].plume_depth
        );
        // Onset at depth 3 mm: between t = 0 (2 mm) and 1 s (6 mm): t = 1 / 4 = 0.25 s.
        // Half tank (50 mm): between t = 1 (55 mm) and 2 s (45 mm): t = 1.5 s.
        let e = plume_events(&metrics, &s, 1e-3, &params);
        assert!((e.plume_onset.unwrap() - 0.25).abs() < 1e-12, "{e:?}");
        assert!((e.plume_half_tank.unwrap() - 1.5).abs() < 1e-12, "{e:?}");
        // A bed resting on the floor (lowest crystals below half the tank, no onset) has no
        // half-tank time.
        let resting: Vec<FrameMetrics> = (0..3)
            .map(|k| {
                let mut f = bed(|_| 0.0, Vec::new());
                f.time = k as f64;
                frame_metrics(&f, &s, 1e-3, &params)
            })
            .collect();
        assert_eq!(plume_events(&resting, &s, 1e-3, &params), Events::default());
    }

    #[test]
    fn solid_body_rotation_has_circulation_twice_the_rate_times_the_area() {
        // Crystals at the centres of 2 mm cells over 64 × 100 mm, velocity of a rigid rotation
        // at Ω = 3 rad/s about the section's centre: ω = 2Ω in every cell (a linear field, so
        // central and one-sided differences are exact), Γ = 2Ω · (32 mm × 100 mm) per half.
        let s = section();
        let omega = 3.0;
        let (mut pos, mut vel) = (Vec::new(), Vec::new());
        for i in 0..32 {
            for j in 0..50 {
                let (x, y) = ((i as f64 + 0.5) * 2e-3, (j as f64 + 0.5) * 2e-3);
                pos.push([x, y, 0.0]);
                vel.push([-omega * (y - 0.05), omega * (x - 0.032), 0.0]);
            }
        }
        let f = frame(pos.clone(), vel.clone(), 0.5e-3);
        let g = circulation(&f, &s, 2e-3);
        for half in g {
            assert!((half - 2.0 * omega * 0.032 * 0.1).abs() < 1e-12, "{g:?}");
        }
        // Mirrored about the mid-width (x → L − x, v_x → −v_x): the circulations swap and
        // change sign — two counter-rotating vortices.
        let mirrored: Vec<[f64; 3]> = pos.iter().map(|p| [0.064 - p[0], p[1], 0.0]).collect();
        let mirrored_v: Vec<[f64; 3]> = vel.iter().map(|v| [-v[0], v[1], 0.0]).collect();
        let m = circulation(&frame(mirrored, mirrored_v, 0.5e-3), &s, 2e-3);
        assert!((m[0] + g[1]).abs() < 1e-12 && (m[1] + g[0]).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn crossing_times_interpolate_and_skip_nan() {
        let s = [(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 5.0)];
        assert_eq!(crossing_time(&s, 2.0, true), Some(1.0));
        assert_eq!(crossing_time(&s, 0.5, true), Some(0.0));
        assert_eq!(crossing_time(&s, 6.0, true), None);
        assert_eq!(crossing_time(&s, 0.5, false), None);
        assert_eq!(median(&[3.0, f64::NAN, 1.0, 2.0]), 2.0);
    }
}
