//! The grain-scale quantities of physics.md §5 (paper §3.2.1), recomputed from a recorded frame
//! alone, then averaged over a group, smoothed and placed on the force diagram.
//!
//! Per particle i of a frame:
//! * **neighbours**: every particle k (of the whole frame, not only the group) whose surface is
//!   within the lubrication cutoff: gap = |x_k − x_i| − R_i − R_k ≤ h_max, h_max from the
//!   scene's `lubrication.cutoff` (relative to the pair's mean radius a, or absolute; default
//!   1 a). Overlapping pairs (gap < 0) are neighbours. Found with a cell list.
//! * **v_p** = |Σ_k (v_i − v_k)|, the magnitude of the sum of the relative velocities (0 without
//!   neighbours);
//! * **β** = mean over neighbours of the incidence angle between w = v_i − v_k and the line of
//!   centres n: atan2(|w × n|, |w · n|), so 0° head-on (approach or separation alike) and 90°
//!   pure sliding; a neighbour with w = 0 has no angle and is left out (NaN without any);
//! * **Φ**: the recorded `phi` column when the table has one (the engine's own value at the
//!   particle, interpolated from its grid with its kernel). Without it, from the neighbours:
//!   the solid volume inside a sampling sphere of radius R_s = `phi_radius` · d̄ (d̄ the frame's
//!   mean diameter) centred on the particle, divided by the sphere's volume. Each particle's
//!   share is the exact sphere–sphere intersection (lens) volume. In a 2D scene (a slab of
//!   thickness L, particles on its mid-plane) the sampling volume is the cylinder of radius R_s
//!   through the slab, π R_s² L, and each particle contributes its volume times the fraction of
//!   its mid-plane disk inside the sampling circle (the engine's slab definition of Φ,
//!   V_cell = dx·dy·L). The sampling volume is not clipped at walls, so Φ reads low within R_s
//!   of a wall;
//! * **v_f** = |v_i − u_f@i|, with u_f the recorded `uf_x`, `uf_y`, `uf_z` columns when present,
//!   otherwise the scene's imposed uniform melt velocity `fluid.velocity` (default 0); NaN in a
//!   scene without `[fluid]` (no melt).
//!
//! Per step, over the group: the means of Φ, v_p, v_f and β (finite values), each smoothed by
//! the zero-phase moving average of [`crate::smooth`]; from the smoothed means, Φ/Φmax,
//! α(Φ), j(Φ/Φmax), A(β, j), U_T(|ρ̄_p − ρ_f|, d̄_group, η, |g|) (the theory of
//! [`crate::scaling`]) and the force-diagram coordinates x = A v_p/U_T, y = v_f/(2 α U_T) and
//! the dominant force. Where the theory does not apply (no melt, Φ/Φmax ≥ 1 so j ≤ 0) x, y are
//! NaN and there is no dominant force.

use crate::load::Frame;
use crate::scaling::{self, DominantForce};
use crate::scene::SceneInfo;
use crate::smooth::zero_phase_moving_average;

/// Choices of the recomputation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricParams {
    /// Radius of the Φ sampling sphere in mean diameters (used without a recorded `phi`).
    pub phi_radius: f64,
    /// Φmax of j(Φ/Φmax).
    pub phimax: f64,
    /// Window of the zero-phase moving average, in recorded steps.
    pub window: usize,
}

impl Default for MetricParams {
    fn default() -> Self {
        MetricParams {
            phi_radius: 1.5,
            phimax: 0.64,
            window: 5,
        }
    }
}

/// The metrics of one particle at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleMetrics {
    pub phi: f64,
    pub v_p: f64,
    pub v_f: f64,
    /// Radians; NaN without a neighbour in relative motion.
    pub beta: f64,
    pub neighbours: usize,
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Volume (m³) of the intersection of spheres of radii `r1`, `r2` whose centres are `c` apart.
/// Lens formula: V = π (r1 + r2 − c)² (c² + 2c r2 − 3 r2² + 2c r1 + 6 r1 r2 − 3 r1²) / (12 c).
pub fn sphere_intersection_volume(r1: f64, r2: f64, c: f64) -> f64 {
    use std::f64::consts::PI;
    if c >= r1 + r2 {
        return 0.0;
    }
    let small = r1.min(r2);
    if c <= (r1 - r2).abs() {
        return 4.0 / 3.0 * PI * small * small * small;
    }
    let t = r1 + r2 - c;
    PI * t * t * (c * c + 2.0 * c * r2 - 3.0 * r2 * r2 + 2.0 * c * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1) / (12.0 * c)
}

/// Area (m²) of the intersection of circles of radii `r1`, `r2` whose centres are `c` apart.
pub fn circle_intersection_area(r1: f64, r2: f64, c: f64) -> f64 {
    use std::f64::consts::PI;
    if c >= r1 + r2 {
        return 0.0;
    }
    let small = r1.min(r2);
    if c <= (r1 - r2).abs() {
        return PI * small * small;
    }
    // A = r1² acos(d1/r1) + r2² acos(d2/r2) − c·h, with d1 = (c² + r1² − r2²)/(2c), d2 = c − d1,
    // h = the half chord √(r1² − d1²).
    let d1 = (c * c + r1 * r1 - r2 * r2) / (2.0 * c);
    let d2 = c - d1;
    let half_chord = (r1 * r1 - d1 * d1).max(0.0).sqrt();
    r1 * r1 * acos(d1 / r1) + r2 * r2 * acos(d2 / r2) - c * half_chord
}

fn acos(x: f64) -> f64 {
    libm::acos(x.clamp(-1.0, 1.0))
}

/// A cell list over a frame's particle centres.
struct CellList {
    lo: V3,
    size: f64,
    dims: [usize; 3],
    /// Particles sorted by cell; `start[c]..start[c + 1]` are those of cell c.
    order: Vec<usize>,
    start: Vec<usize>,
}

impl CellList {
    fn new(positions: &[V3], size: f64) -> CellList {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if positions.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let mut dims = [1usize; 3];
        for a in 0..3 {
            dims[a] = (((hi[a] - lo[a]) / size).floor() as usize + 1).min(1 << 20);
        }
        let mut list = CellList {
            lo,
            size,
            dims,
            order: Vec::new(),
            start: Vec::new(),
        };
        let cells = dims[0] * dims[1] * dims[2];
        let cell_of: Vec<usize> = positions.iter().map(|p| list.cell(list.coords(*p))).collect();
        let mut count = vec![0usize; cells + 1];
        for &c in &cell_of {
            count[c + 1] += 1;
        }
        for c in 0..cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut order = vec![0usize; positions.len()];
        for (i, &c) in cell_of.iter().enumerate() {
            order[fill[c]] = i;
            fill[c] += 1;
        }
        list.order = order;
        list.start = count;
        list
    }

    fn coords(&self, p: V3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let k = ((p[a] - self.lo[a]) / self.size).floor();
            c[a] = (k.max(0.0) as usize).min(self.dims[a] - 1);
        }
        c
    }

    fn cell(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Calls `f(k)` for every particle in the 27 cells around `p` (in a fixed order).
    fn around(&self, p: V3, mut f: impl FnMut(usize)) {
        let c = self.coords(p);
        let range = |a: usize| c[a].saturating_sub(1)..=(c[a] + 1).min(self.dims[a] - 1);
        for z in range(2) {
            for y in range(1) {
                for x in range(0) {
                    let cell = self.cell([x, y, z]);
                    for &k in &self.order[self.start[cell]..self.start[cell + 1]] {
                        f(k);
                    }
                }
            }
        }
    }
}

/// The per-particle metrics of `frame` for the particles at indices `which`.
pub fn particle_metrics(
    frame: &Frame,
    scene: &SceneInfo,
    params: &MetricParams,
    which: &[usize],
) -> Vec<ParticleMetrics> {
    use std::f64::consts::PI;
    let n = frame.id.len();
    if n == 0 {
        return Vec::new();
    }
    let r_max = frame.radius.iter().copied().fold(0.0, f64::max);
    let mean_diameter = 2.0 * frame.radius.iter().sum::<f64>() / n as f64;
    let sample_radius = params.phi_radius * mean_diameter;
    let h_max_of = |a: f64| scene.cutoff.metres(a);
    let reach = (2.0 * r_max + h_max_of(r_max)).max(sample_radius + r_max);
    let cells = CellList::new(&frame.position, reach);
    let two_d = scene.dimension == 2;
    let slab = scene.slab_thickness();
    let sample_volume = if two_d {
        PI * sample_radius * sample_radius * slab
    } else {
        4.0 / 3.0 * PI * sample_radius * sample_radius * sample_radius
    };
    which
        .iter()
        .map(|&i| {
            let (xi, vi, ri) = (frame.position[i], frame.velocity[i], frame.radius[i]);
            let mut sum_rel = [0.0; 3];
            let mut beta_sum = 0.0;
            let mut beta_n = 0usize;
            let mut neighbours = 0usize;
            let mut solid = 0.0;
            cells.around(xi, |k| {
                let rk = frame.radius[k];
                let delta = sub(frame.position[k], xi);
                let c = norm(delta);
                solid += if two_d {
                    let volume = 4.0 / 3.0 * PI * rk * rk * rk;
                    volume * circle_intersection_area(sample_radius, rk, c) / (PI * rk * rk)
                } else {
                    sphere_intersection_volume(sample_radius, rk, c)
                };
                if k == i {
                    return;
                }
                let gap = c - ri - rk;
                if gap > h_max_of(0.5 * (ri + rk)) {
                    return;
                }
                neighbours += 1;
                let w = sub(vi, frame.velocity[k]);
                for a in 0..3 {
                    sum_rel[a] += w[a];
                }
                if norm(w) > 0.0 && c > 0.0 {
                    let line = [delta[0] / c, delta[1] / c, delta[2] / c];
                    beta_sum += libm::atan2(norm(cross(w, line)), dot(w, line).abs());
                    beta_n += 1;
                }
            });
            let phi = match &frame.phi {
                Some(p) => p[i],
                None => solid / sample_volume,
            };
            let v_f = match (&frame.fluid_velocity, &scene.melt) {
                (Some(uf), _) => norm(sub(vi, uf[i])),
                (None, Some(melt)) => norm(sub(vi, melt.velocity)),
                (None, None) => f64::NAN,
            };
            ParticleMetrics {
                phi,
                v_p: norm(sum_rel),
                v_f,
                beta: if beta_n == 0 {
                    f64::NAN
                } else {
                    beta_sum / beta_n as f64
                },
                neighbours,
            }
        })
        .collect()
}

/// The mean of the finite values (NaN if none).
fn finite_mean(values: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = values
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// The group means at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupStep {
    pub step: u64,
    pub time: f64,
    pub phi: f64,
    pub v_p: f64,
    pub v_f: f64,
    /// Radians.
    pub beta: f64,
    /// Mean diameter and mean particle density of the group at this step.
    pub diameter: f64,
    pub rho_p: f64,
}

/// The group means of a frame; `members` are the indices of the group's particles in it.
pub fn group_step(frame: &Frame, scene: &SceneInfo, params: &MetricParams, members: &[usize]) -> GroupStep {
    let m = particle_metrics(frame, scene, params, members);
    let density = |i: usize| {
        scene
            .species_density
            .get(frame.species[i] as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    GroupStep {
        step: frame.step,
        time: frame.time,
        phi: finite_mean(m.iter().map(|p| p.phi)),
        v_p: finite_mean(m.iter().map(|p| p.v_p)),
        v_f: finite_mean(m.iter().map(|p| p.v_f)),
        beta: finite_mean(m.iter().map(|p| p.beta)),
        diameter: finite_mean(members.iter().map(|&i| 2.0 * frame.radius[i])),
        rho_p: finite_mean(members.iter().map(|&i| density(i))),
    }
}

/// One row of the analysis table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub step: u64,
    pub time: f64,
    pub phi: f64,
    pub phi_over_phimax: f64,
    pub beta_deg: f64,
    pub v_p: f64,
    pub v_f: f64,
    pub phi_smooth: f64,
    pub beta_deg_smooth: f64,
    pub v_p_smooth: f64,
    pub v_f_smooth: f64,
    pub alpha: f64,
    pub lubrication_coefficient: f64,
    pub terminal_speed_scale: f64,
    pub x: f64,
    pub y: f64,
    pub dominant: Option<DominantForce>,
}

/// Smooths the group means over time and places each step on the force diagram.
pub fn rows(steps: &[GroupStep], scene: &SceneInfo, params: &MetricParams) -> Vec<Row> {
    let series =
        |f: fn(&GroupStep) -> f64| zero_phase_moving_average(&steps.iter().map(f).collect::<Vec<_>>(), params.window);
    let phi_s = series(|s| s.phi);
    let beta_s = series(|s| s.beta);
    let vp_s = series(|s| s.v_p);
    let vf_s = series(|s| s.v_f);
    steps
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let ratio = phi_s[k] / params.phimax;
            let alpha = scaling::alpha(phi_s[k]);
            let j = scaling::j(ratio);
            let a = if j > 0.0 {
                scaling::lubrication_coefficient(beta_s[k], j)
            } else {
                f64::NAN
            };
            let u_t = match &scene.melt {
                Some(melt) => scaling::terminal_speed_scale(
                    (s.rho_p - melt.density).abs(),
                    s.diameter,
                    melt.viscosity,
                    scene.gravity_magnitude(),
                ),
                None => f64::NAN,
            };
            let (x, y) = scaling::force_diagram_coordinates(a, alpha, u_t, vp_s[k], vf_s[k]);
            let dominant = (x.is_finite() && y.is_finite()).then(|| scaling::dominant_force(x, y));
            Row {
                step: s.step,
                time: s.time,
                phi: s.phi,
                phi_over_phimax: s.phi / params.phimax,
                beta_deg: s.beta.to_degrees(),
                v_p: s.v_p,
                v_f: s.v_f,
                phi_smooth: phi_s[k],
                beta_deg_smooth: beta_s[k].to_degrees(),
                v_p_smooth: vp_s[k],
                v_f_smooth: vf_s[k],
                alpha,
                lubrication_coefficient: a,
                terminal_speed_scale: u_t,
                x,
                y,
                dominant,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Cutoff, Melt};
    use std::f64::consts::PI;

    #[test]
    fn lens_volume_and_area_limits_and_a_hand_value() {
        // Disjoint, contained, and two unit spheres one radius apart:
        // V = π (2 − 1)² (1 + 2 − 3 + 2 + 6 − 3) / 12 = 5π/12.
        assert_eq!(sphere_intersection_volume(1.0, 1.0, 2.0), 0.0);
        assert!((sphere_intersection_volume(2.0, 0.5, 1.0) - 4.0 / 3.0 * PI * 0.125).abs() < 1e-15);
        assert!((sphere_intersection_volume(1.0, 1.0, 1.0) - 5.0 * PI / 12.0).abs() < 1e-15);
        // Two unit circles one radius apart: A = 2 acos(1/2) − √3/2 = 2π/3 − √3/2 = 1.2283696…
        assert!((circle_intersection_area(1.0, 1.0, 1.0) - (2.0 * PI / 3.0 - 3f64.sqrt() / 2.0)).abs() < 1e-14);
        assert!((circle_intersection_area(3.0, 1.0, 0.5) - PI).abs() < 1e-15);
    }

    fn scene(dimension: u8, melt: Option<Melt>) -> SceneInfo {
        SceneInfo {
            name: "t".into(),
            gravity: [0.0, 0.0, -9.81],
            dimension,
            domain_lo: [0.0; 3],
            domain_hi: [1.0, 1.0, 2e-3],
            species_density: vec![2500.0],
            melt,
            drag: None,
            grid: None,
            lubrication: true,
            cutoff: Cutoff::Relative(1.0),
        }
    }

    fn frame(position: Vec<V3>, velocity: Vec<V3>) -> Frame {
        let n = position.len();
        Frame {
            step: 10,
            time: 0.1,
            id: (1..=n as u32).collect(),
            species: vec![0; n],
            radius: vec![1e-3; n],
            position,
            velocity,
            phi: None,
            fluid_velocity: None,
        }
    }

    #[test]
    fn head_on_and_sliding_pairs() {
        let melt = Melt {
            density: 1250.0,
            viscosity: 0.2,
            velocity: [0.0, 0.0, 0.01],
            has_grid: false,
        };
        let s = scene(3, Some(melt));
        // Particles 0 and 1 (R = 1 mm) with centres 2.5 mm apart: gap 0.5 mm ≤ h_max = a = 1 mm.
        // Particle 2 is 10 mm away: no neighbour. Particle 0 moves +x at 1 m/s, 1 moves −x at
        // 1 m/s: w = v0 − v1 = (2, 0, 0) along the line of centres: β = 0, v_p = 2 m/s.
        let f = frame(
            vec![[0.0, 0.0, 0.0], [2.5e-3, 0.0, 0.0], [12.5e-3, 0.0, 0.0]],
            vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        );
        let m = particle_metrics(&f, &s, &MetricParams::default(), &[0, 1, 2]);
        assert_eq!(m[0].neighbours, 1);
        assert!((m[0].v_p - 2.0).abs() < 1e-15 && m[0].beta.abs() < 1e-15);
        assert_eq!((m[2].neighbours, m[2].v_p), (0, 0.0));
        assert!(m[2].beta.is_nan());
        // v_f = |(1, 0, 0) − (0, 0, 0.01)| = √(1 + 10⁻⁴).
        assert!((m[0].v_f - (1.0f64 + 1e-4).sqrt()).abs() < 1e-15);
        // Sliding: velocities along y, perpendicular to the line of centres: β = 90°.
        let f = frame(
            vec![[0.0, 0.0, 0.0], [2.5e-3, 0.0, 0.0]],
            vec![[0.0, 0.5, 0.0], [0.0, -0.5, 0.0]],
        );
        let m = particle_metrics(&f, &s, &MetricParams::default(), &[0]);
        assert!((m[0].beta - PI / 2.0).abs() < 1e-15 && (m[0].v_p - 1.0).abs() < 1e-15);
    }

    #[test]
    fn phi_from_neighbours_on_a_cubic_lattice() {
        // A simple-cubic lattice of touching spheres (spacing d) has Φ = π/6 = 0.5236. The
        // sampling sphere (R_s = 1.5 d) of a particle deep inside sees it within the sampling
        // error of a sphere only 3 diameters wide on a discrete lattice: measured 0.5529 (+5.6 %),
        // so the tolerance is 10 %.
        let d = 2e-3;
        let mut pos = Vec::new();
        for i in 0..9 {
            for j in 0..9 {
                for k in 0..9 {
                    pos.push([i as f64 * d, j as f64 * d, k as f64 * d]);
                }
            }
        }
        let centre = 4 * 81 + 4 * 9 + 4;
        let f = frame(pos.clone(), vec![[0.0; 3]; pos.len()]);
        let m = particle_metrics(&f, &scene(3, None), &MetricParams::default(), &[centre]);
        assert!((m[0].phi - PI / 6.0).abs() < 0.10 * PI / 6.0, "phi = {}", m[0].phi);
        // h_max = a = d/2: the 6 face neighbours (gap 0) and the 12 edge neighbours (gap
        // (√2 − 1) d = 0.41 d) are neighbours, the 8 corners (gap (√3 − 1) d = 0.73 d) are not.
        assert_eq!(m[0].neighbours, 18);
        assert!(m[0].v_f.is_nan());
    }

    #[test]
    fn phi_in_a_slab_counts_sphere_volume_per_cylinder_volume() {
        // One particle (R = 1 mm) alone in a 2 mm slab, sampling radius 1.5 d = 3 mm:
        // Φ = (4/3 π R³) / (π R_s² L) = (4/3 · 1e-9) / (9e-6 · 2e-3) = 0.074074…
        let f = frame(vec![[0.5, 0.5, 1e-3]], vec![[0.0; 3]]);
        let m = particle_metrics(&f, &scene(2, None), &MetricParams::default(), &[0]);
        assert!((m[0].phi - 4.0 / 3.0 * 1e-9 / (9e-6 * 2e-3)).abs() < 1e-12);
    }

    #[test]
    fn force_diagram_row_from_hand_values() {
        let melt = Melt {
            density: 1250.0,
            viscosity: 0.2,
            velocity: [0.0; 3],
            has_grid: false,
        };
        let s = scene(3, Some(melt));
        // Φ = 0.6, Φmax = 0.64·… chosen so that Φ/Φmax = 0.729 (j = 0.1): Φmax = 0.6/0.729.
        let params = MetricParams {
            phi_radius: 1.5,
            phimax: 0.6 / 0.729,
            window: 1,
        };
        let g = GroupStep {
            step: 0,
            time: 0.0,
            phi: 0.6,
            v_p: 1e-3,
            v_f: 1e-4,
            beta: 0.0,
            diameter: 1e-3,
            rho_p: 2500.0,
        };
        let r = rows(&[g], &s, &params)[0];
        // U_T = 1250 · 9.81 · 1e-6 / 0.6 = 0.0204375 m/s; A(0, 0.1) = 15; α(0.6) = 0.004004…
        // x = 15 · 1e-3 / 0.0204375 = 0.733945; y = 1e-4 / (2 · 0.004004004 · 0.0204375) = 0.611009.
        assert!((r.terminal_speed_scale - 0.0204375).abs() < 1e-15);
        assert!((r.lubrication_coefficient - 15.0).abs() < 1e-9);
        assert!((r.x - 0.733944954).abs() < 1e-8, "x = {}", r.x);
        assert!((r.y - 0.611009174).abs() < 1e-8, "y = {}", r.y);
        assert_eq!(r.dominant, Some(DominantForce::Buoyancy));
    }
}
