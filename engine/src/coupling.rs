//! Particles ↔ grid: deposition of solid volume and drag onto cells, and
//! interpolation of the melt's fields to the particles, with the *same*
//! weights both ways (so the drag the particles feel and the reaction the
//! melt feels balance exactly in cell-centred terms).
//!
//! Kernels (selectable per scene):
//! * cell binning: all of a particle's volume goes to the cell holding its
//!   centre;
//! * smooth: the particle's volume is spread uniformly over an axis-aligned
//!   box of side `width` centred on it; each cell gets the overlap fraction.
//!   `width` = the cell size is cloud-in-cell (Hockney & Eastwood 1988):
//!   volume-conserving and exact for linear fields away from walls; a
//!   width ~d smooths the jump of a particle crossing a cell face. Exact
//!   linear interpolation holds whenever `width` is a whole number of cells.
//!
//! Near a wall the box is shifted inside the domain (volume stays in the
//! box); along periodic axes it wraps. Every scatter runs serially in
//! particle order (deterministic); every gather is per particle.

use rayon::prelude::*;

use crate::fluid::grid::Grid;
use crate::fluid::solve::{FluidState, Interphase, Solids};
use crate::state::Vec3;

/// How particle quantities are spread over cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    CellBinning,
    /// Uniform box of side `width` (m).
    Smooth {
        width: f64,
    },
}

/// At most this many cells per axis receive weight from one particle.
pub const MAX_CELLS_PER_AXIS: usize = 6;

/// A kernel wider than this many cells is refused (MAX_CELLS_PER_AXIS − 1).
pub const MAX_WIDTH_IN_CELLS: f64 = (MAX_CELLS_PER_AXIS - 1) as f64;

/// A particle's weights on the cells along one axis.
#[derive(Debug, Clone, Copy)]
struct AxisWeights {
    cell: [usize; MAX_CELLS_PER_AXIS],
    weight: [f64; MAX_CELLS_PER_AXIS],
    count: usize,
}

impl AxisWeights {
    fn single(cell: usize) -> AxisWeights {
        let mut w = AxisWeights {
            cell: [0; MAX_CELLS_PER_AXIS],
            weight: [0.0; MAX_CELLS_PER_AXIS],
            count: 1,
        };
        w.cell[0] = cell;
        w.weight[0] = 1.0;
        w
    }
}

fn axis_weights(grid: &Grid, kernel: Kernel, axis: usize, x: f64) -> AxisWeights {
    if axis >= grid.dimension {
        return AxisWeights::single(0);
    }
    let width = match kernel {
        Kernel::CellBinning => return AxisWeights::single(grid.cell_of(axis, x)),
        Kernel::Smooth { width } => width,
    };
    let h = grid.spacing[axis];
    let n = grid.cells[axis];
    let lo = grid.lo[axis];
    let length = n as f64 * h;
    let mut start = x - 0.5 * width;
    let periodic = grid.periodic(axis);
    if !periodic {
        // Keep the box inside the domain.
        start = start.max(lo).min(lo + length - width);
    }
    let end = start + width;
    let first = ((start - lo) / h).floor() as i64;
    let last = (((end - lo) / h).ceil() as i64 - 1).max(first);
    let mut w = AxisWeights {
        cell: [0; MAX_CELLS_PER_AXIS],
        weight: [0.0; MAX_CELLS_PER_AXIS],
        count: 0,
    };
    for c in first..=last {
        let cell_lo = lo + c as f64 * h;
        let overlap = (end.min(cell_lo + h) - start.max(cell_lo)).max(0.0);
        if overlap <= 0.0 || w.count == MAX_CELLS_PER_AXIS {
            continue;
        }
        let index = if periodic {
            c.rem_euclid(n as i64) as usize
        } else {
            c.clamp(0, n as i64 - 1) as usize
        };
        w.cell[w.count] = index;
        w.weight[w.count] = overlap / width;
        w.count += 1;
    }
    w
}

/// The cell holding `x` under cell binning (the same cell the general path
/// of `for_each_weight` finds, without building the per-axis weight lists:
/// this runs for every particle every step).
#[inline]
fn binned_cell(grid: &Grid, x: &Vec3) -> usize {
    let cell = |a: usize| if a < grid.dimension { grid.cell_of(a, x[a]) } else { 0 };
    let (nx, ny) = (grid.cells[0], grid.cells[1]);
    cell(0) + nx * (cell(1) + ny * cell(2))
}

/// Call `f(cell, weight)` for every cell a particle at `x` touches; the
/// weights sum to 1.
pub fn for_each_weight(grid: &Grid, kernel: Kernel, x: &Vec3, mut f: impl FnMut(usize, f64)) {
    if kernel == Kernel::CellBinning {
        f(binned_cell(grid, x), 1.0);
        return;
    }
    let w = [0, 1, 2].map(|a| axis_weights(grid, kernel, a, x[a]));
    let (nx, ny) = (grid.cells[0], grid.cells[1]);
    for k in 0..w[2].count {
        for j in 0..w[1].count {
            let wjk = w[1].weight[j] * w[2].weight[k];
            let base = nx * (w[1].cell[j] + ny * w[2].cell[k]);
            for i in 0..w[0].count {
                f(base + w[0].cell[i], w[0].weight[i] * wjk);
            }
        }
    }
}

/// Solid volume fraction per cell, and how many cells were clipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Deposited {
    /// Φ per cell, clipped at the packing limit.
    pub solid_fraction: Vec<f64>,
    /// Cells whose Φ exceeded the packing limit (and were clipped).
    pub clipped_cells: usize,
}

impl Deposited {
    /// ε_f = 1 − Φ per cell.
    pub fn fluid_fraction(&self) -> Vec<f64> {
        self.solid_fraction.iter().map(|p| 1.0 - p).collect()
    }
}

/// Φ per cell from particle volumes (4/3 π r³, also in a 2D slab: the slab's
/// depth is in the cell volume), clipped at `packing_limit`.
pub fn deposit_solid_fraction(
    grid: &Grid,
    kernel: Kernel,
    position: &[Vec3],
    radius: &[f64],
    packing_limit: f64,
) -> Deposited {
    let mut volume = vec![0.0; grid.cell_count()];
    for (x, r) in position.iter().zip(radius) {
        let v = particle_volume(*r);
        for_each_weight(grid, kernel, x, |c, w| volume[c] += w * v);
    }
    let cell_volume = grid.cell_volume();
    let mut clipped_cells = 0;
    let solid_fraction = volume
        .into_iter()
        .map(|v| {
            let phi = v / cell_volume;
            if phi > packing_limit {
                clipped_cells += 1;
                packing_limit
            } else {
                phi
            }
        })
        .collect();
    Deposited {
        solid_fraction,
        clipped_cells,
    }
}

/// Volume of a sphere of radius r (m³).
#[inline]
pub fn particle_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Σ_c w_c field_c at x.
pub fn interpolate(grid: &Grid, kernel: Kernel, field: &[f64], x: &Vec3) -> f64 {
    let mut v = 0.0;
    for_each_weight(grid, kernel, x, |c, w| v += w * field[c]);
    v
}

/// The melt as a particle sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidAtParticle {
    /// Interstitial melt velocity u_f (m/s).
    pub velocity: Vec3,
    /// ε_f.
    pub fluid_fraction: f64,
    /// Total pressure gradient ∇p = ∇p′ + ρ_f g (Pa/m); the pressure force is −V_p ∇p.
    pub pressure_gradient: Vec3,
}

/// Cell-centred fields to interpolate (velocity and ∇p′ per component).
pub struct CellFields<'a> {
    pub velocity: &'a [Vec<f64>; 3],
    pub fluid_fraction: &'a [f64],
    pub pressure_gradient: &'a [Vec<f64>; 3],
    /// ρ_f g, added to ∇p′ to give the total gradient (Pa/m).
    pub hydrostatic_gradient: Vec3,
}

/// Interpolate u_f, ε_f and ∇p to every particle (in parallel, one gather per
/// particle, so the result does not depend on the thread count).
pub fn sample_at_particles(
    grid: &Grid,
    kernel: Kernel,
    fields: &CellFields,
    position: &[Vec3],
    out: &mut Vec<FluidAtParticle>,
) {
    let unset = FluidAtParticle {
        velocity: Vec3::zeros(),
        fluid_fraction: 1.0,
        pressure_gradient: Vec3::zeros(),
    };
    out.resize(position.len(), unset);
    if kernel == Kernel::CellBinning {
        sample_binned(grid, fields, position, out);
        return;
    }
    out.par_iter_mut().zip(position.par_iter()).for_each(|(at, x)| {
        let mut u = Vec3::zeros();
        let mut gp = Vec3::zeros();
        let mut eps = 0.0;
        for_each_weight(grid, kernel, x, |c, w| {
            for a in 0..grid.dimension {
                u[a] += w * fields.velocity[a][c];
                gp[a] += w * fields.pressure_gradient[a][c];
            }
            eps += w * fields.fluid_fraction[c];
        });
        *at = FluidAtParticle {
            velocity: u,
            fluid_fraction: eps,
            pressure_gradient: gp + fields.hydrostatic_gradient,
        };
    });
}

/// `sample_at_particles` under cell binning: each particle takes its cell's
/// values. Written as the general gather's sums with the single weight 1
/// (0 + 1·v), so the bits are the general path's, including a −0 field value
/// becoming +0.
fn sample_binned(grid: &Grid, fields: &CellFields, position: &[Vec3], out: &mut [FluidAtParticle]) {
    let dimension = grid.dimension;
    let n = grid.cell_count();
    fn used(field: &[Vec<f64>; 3], a: usize, dimension: usize, n: usize) -> &[f64] {
        if a < dimension {
            &field[a][..n]
        } else {
            &[]
        }
    }
    let velocity = [0, 1, 2].map(|a| used(fields.velocity, a, dimension, n));
    let gradient = [0, 1, 2].map(|a| used(fields.pressure_gradient, a, dimension, n));
    let fraction = &fields.fluid_fraction[..n];
    out.par_iter_mut().zip(position.par_iter()).for_each(|(at, x)| {
        let c = binned_cell(grid, x);
        let mut u = Vec3::zeros();
        let mut gp = Vec3::zeros();
        for a in 0..dimension {
            u[a] += velocity[a][c];
            gp[a] += gradient[a][c];
        }
        *at = FluidAtParticle {
            velocity: u,
            fluid_fraction: 0.0 + fraction[c],
            pressure_gradient: gp + fields.hydrostatic_gradient,
        };
    });
}

/// The particles as the melt's step sees them.
pub struct ParticleSide<'a> {
    pub position: &'a [Vec3],
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub velocity: &'a [Vec3],
    /// c_k = V_p β/(1−ε_f) at the current slip (kg/s).
    pub drag_coefficient: &'a [f64],
    /// Every force of the last step but drag (N).
    pub other_force: &'a [Vec3],
    /// The particle phase's films and contacts, as the viscosity they give it.
    pub bonds: &'a [Bond],
}

/// One film or contact of the particle phase as the melt's step sees it: a
/// bond of resistance c (kg/s) between centres r apart, deposited half at
/// each end as the viscosity c r²/V it gives the particle phase
/// (`fluid/solid_stress.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bond {
    pub ends: [Vec3; 2],
    /// c r² (kg m²/s).
    pub resistance: f64,
}

/// The drag reaction on the melt: particle k feels c_k (u_f@k − v_k); the
/// melt in cell c feels −Σ_k w_kc c_k (u_c − v_k)/V_cell, i.e.
/// K_c = Σ w c_k / V_cell and K v_s = Σ w c_k v_k / V_cell. With the same
/// weights, the particles as a continuum (`Solids`): their mass, momentum and
/// non-drag forces per unit volume, from which the melt's step predicts how
/// they will move.
pub fn deposit_particles(grid: &Grid, kernel: Kernel, p: &ParticleSide) -> Interphase {
    let mut out = Interphase::none(grid);
    let n = grid.cell_count();
    let zeros = || [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut solids = Solids {
        mass: vec![0.0; n],
        momentum: zeros(),
        force: zeros(),
        viscosity: vec![0.0; n],
    };
    let inv_volume = 1.0 / grid.cell_volume();
    for k in 0..p.position.len() {
        let (c, v, m, f) = (p.drag_coefficient[k], p.velocity[k], p.mass[k], p.other_force[k]);
        for_each_weight(grid, kernel, &p.position[k], |cell, w| {
            let w = w * inv_volume;
            out.coefficient[cell] += w * c;
            solids.mass[cell] += w * m;
            for a in 0..grid.dimension {
                out.source[a][cell] += w * c * v[a];
                solids.momentum[a][cell] += w * m * v[a];
                solids.force[a][cell] += w * f[a];
            }
        });
    }
    for bond in p.bonds {
        for end in &bond.ends {
            for_each_weight(grid, kernel, end, |cell, w| {
                solids.viscosity[cell] += 0.5 * w * bond.resistance * inv_volume;
            });
        }
    }
    out.solids = Some(solids);
    out
}

/// The melt at rest around the particles' initial positions: ε_f from their
/// deposited volume, u = 0 (inlet faces at their speed), p′ = 0.
pub fn initial_fluid_state(plan: &crate::fluid::FluidPlan, position: &[Vec3], radius: &[f64]) -> FluidState {
    let grid = &plan.solver.grid;
    let deposited = deposit_solid_fraction(grid, plan.kernel, position, radius, plan.packing_limit);
    let mut state = FluidState::at_rest(grid, 1.0);
    state.fluid_fraction = deposited.fluid_fraction();
    state
}

/// The grid side of a coupled run: its plan, the last fluid step's report,
/// and the cell-centred fields the particles sample, refreshed after each
/// fluid step (the DEM sub-steps see these frozen fields). The melt's own
/// fields are part of the simulation state (`State::fluid`); everything here
/// is derived from them, so a run restored from a checkpoint continues with
/// the same bits.
#[derive(Debug, Clone)]
pub struct FluidCoupling {
    pub plan: crate::fluid::FluidPlan,
    /// Cells clipped at the packing limit in the last deposition.
    pub clipped_cells: usize,
    pub last_report: crate::fluid::FluidStepReport,
    /// ρ_f g (Pa/m).
    hydrostatic_gradient: Vec3,
    cell_velocity: [Vec<f64>; 3],
    cell_gradient: [Vec<f64>; 3],
}

impl FluidCoupling {
    /// The coupling of `plan` to the melt `fluid`.
    pub fn new(plan: crate::fluid::FluidPlan, gravity: Vec3, fluid: &FluidState) -> FluidCoupling {
        let hydrostatic_gradient = plan.solver.properties.density * gravity;
        FluidCoupling {
            cell_velocity: plan.solver.cell_velocity(&fluid.velocity, &fluid.fluid_fraction),
            cell_gradient: plan.solver.cell_pressure_gradient(&fluid.pressure),
            plan,
            clipped_cells: 0,
            last_report: Default::default(),
            hydrostatic_gradient,
        }
    }

    /// True when the melt advances before DEM step `step`.
    pub fn is_fluid_step(&self, step: u64) -> bool {
        step % self.plan.every == 0
    }

    /// u_f, ε_f and ∇p at every particle, from the frozen fields.
    pub fn sample(&self, fluid: &FluidState, position: &[Vec3]) -> Vec<FluidAtParticle> {
        let mut out = Vec::new();
        self.sample_into(fluid, position, &mut out);
        out
    }

    /// `sample` into a buffer that is reused from step to step.
    pub fn sample_into(&self, fluid: &FluidState, position: &[Vec3], out: &mut Vec<FluidAtParticle>) {
        let fields = CellFields {
            velocity: &self.cell_velocity,
            fluid_fraction: &fluid.fluid_fraction,
            pressure_gradient: &self.cell_gradient,
            hydrostatic_gradient: self.hydrostatic_gradient,
        };
        sample_at_particles(&self.plan.solver.grid, self.plan.kernel, &fields, position, out);
    }

    /// One fluid step of the plan's dt to the particles' current positions:
    /// deposit Φ (clipped), the drag reaction and the particles as a
    /// continuum, solve, refresh the sampled fields.
    pub fn advance(
        &mut self,
        fluid: &mut FluidState,
        particles: &ParticleSide,
    ) -> Result<crate::fluid::FluidStepReport, crate::fluid::FluidError> {
        let plan = &self.plan;
        let grid = &plan.solver.grid;
        let deposited = deposit_solid_fraction(
            grid,
            plan.kernel,
            particles.position,
            particles.radius,
            plan.packing_limit,
        );
        self.clipped_cells = deposited.clipped_cells;
        let fraction = deposited.fluid_fraction();
        let interphase = deposit_particles(grid, plan.kernel, particles);
        let report = plan.solver.step(fluid, &fraction, &interphase, plan.dt)?;
        self.last_report = report;
        self.cell_velocity = plan.solver.cell_velocity(&fluid.velocity, &fluid.fluid_fraction);
        self.cell_gradient = plan.solver.cell_pressure_gradient(&fluid.pressure);
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::grid::SideKind;

    fn grid_2d(periodic_x: bool) -> Grid {
        let mut sides = [[SideKind::Wall; 2]; 3];
        if periodic_x {
            sides[0] = [SideKind::Periodic; 2];
        }
        // 10 × 5 cells of 12 mm on a 4 mm slab.
        Grid::new(2, [10, 5, 1], [0.0; 3], [0.12, 0.06, 0.004], sides, vec![]).unwrap()
    }

    fn grid_3d() -> Grid {
        let mut sides = [[SideKind::Wall; 2]; 3];
        sides[2] = [SideKind::Periodic; 2];
        Grid::new(3, [6, 5, 4], [0.0; 3], [0.06, 0.05, 0.04], sides, vec![]).unwrap()
    }

    /// Seeded scatter of n particles inside the box.
    fn scatter(grid: &Grid, n: usize) -> (Vec<Vec3>, Vec<f64>) {
        let hi = [0, 1, 2].map(|a| grid.lo[a] + grid.cells[a] as f64 * grid.spacing[a]);
        let mut s: u64 = 12345;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut x = Vec::new();
        let mut r = Vec::new();
        for _ in 0..n {
            let mut p = Vec3::zeros();
            for a in 0..3 {
                p[a] = grid.lo[a] + next() * (hi[a] - grid.lo[a]);
            }
            if grid.dimension == 2 {
                p.z = 0.002;
            }
            x.push(p);
            r.push(0.0015 + 0.001 * next());
        }
        (x, r)
    }

    #[test]
    fn deposited_volume_equals_particle_volume() {
        for grid in [grid_2d(false), grid_2d(true), grid_3d()] {
            let (x, r) = scatter(&grid, 200);
            let solid: f64 = r.iter().map(|r| particle_volume(*r)).sum();
            for kernel in [
                Kernel::CellBinning,
                Kernel::Smooth { width: 0.004 },
                Kernel::Smooth { width: grid.spacing[0] },
                Kernel::Smooth { width: 0.03 },
            ] {
                let d = deposit_solid_fraction(&grid, kernel, &x, &r, 1.0);
                let deposited: f64 = d.solid_fraction.iter().sum::<f64>() * grid.cell_volume();
                // Only rounding: 200 particles × a few cells, relative 1e-13.
                assert!(
                    ((deposited - solid) / solid).abs() < 1e-13,
                    "{kernel:?}: {deposited} vs {solid}"
                );
                assert_eq!(d.clipped_cells, 0);
            }
        }
    }

    #[test]
    fn packing_limit_clips_and_counts() {
        // One 4 mm sphere (3.351e-8 m³) in a 12×12×4 mm cell (5.76e-7 m³):
        // Φ = 0.05818. 20 of them in the same cell: Φ = 1.16 > 0.6 → clipped.
        let grid = grid_2d(false);
        let x = vec![Vec3::new(0.006, 0.006, 0.002); 20];
        let r = vec![0.002; 20];
        let one = deposit_solid_fraction(&grid, Kernel::CellBinning, &x[..1], &r[..1], 0.6);
        assert!(
            (one.solid_fraction[0] - 0.058177641733144).abs() < 1e-12,
            "{}",
            one.solid_fraction[0]
        );
        let many = deposit_solid_fraction(&grid, Kernel::CellBinning, &x, &r, 0.6);
        assert_eq!(many.clipped_cells, 1);
        assert_eq!(many.solid_fraction[0], 0.6);
    }

    #[test]
    fn cloud_in_cell_interpolates_a_linear_field_exactly() {
        // f = 3 + 2x − 5y (+ 7z): the width-h box (CIC) and any whole number
        // of cells reproduce it at every point at least a kernel half-width
        // from the walls (and everywhere along periodic axes).
        for grid in [grid_2d(false), grid_2d(true), grid_3d()] {
            let field: Vec<f64> = (0..grid.cell_count())
                .map(|c| {
                    let x = grid.cell_centre(Grid::multi(&grid.cells, c));
                    3.0 + 2.0 * x[0] - 5.0 * x[1] + if grid.dimension == 3 { 7.0 * x[2] } else { 0.0 }
                })
                .collect();
            for cells_wide in [1.0, 2.0] {
                let kernel = Kernel::Smooth {
                    width: cells_wide * grid.spacing[0],
                };
                // Points in the interior, away from the walls by the kernel's reach.
                for f in [[0.371, 0.483, 0.393], [0.5, 0.5, 0.5], [0.613, 0.599, 0.611]] {
                    let p = [0, 1, 2].map(|a| grid.lo[a] + f[a] * grid.cells[a] as f64 * grid.spacing[a]);
                    let x = Vec3::from(p);
                    let expected = 3.0 + 2.0 * x[0] - 5.0 * x[1] + if grid.dimension == 3 { 7.0 * x[2] } else { 0.0 };
                    let got = interpolate(&grid, kernel, &field, &x);
                    if grid
                        .spacing
                        .iter()
                        .take(grid.dimension)
                        .all(|h| (h - grid.spacing[0]).abs() < 1e-15)
                    {
                        assert!(
                            (got - expected).abs() < 1e-12,
                            "{kernel:?} at {p:?}: {got} vs {expected}"
                        );
                    }
                }
            }
            // Binning is exact only for constants.
            let constant = vec![4.5; grid.cell_count()];
            let v = interpolate(&grid, Kernel::CellBinning, &constant, &Vec3::new(0.031, 0.017, 0.01));
            assert_eq!(v, 4.5);
        }
    }

    #[test]
    fn drag_reaction_balances_the_particles_drag() {
        // Σ_cells V (K u_c − K v_s) must equal Σ_k c_k (u_f@k − v_k) for any
        // cell-centred melt velocity u_c: the same weights both ways.
        let grid = grid_3d();
        let (x, r) = scatter(&grid, 50);
        let c: Vec<f64> = r.iter().map(|r| 1e-3 * r / 0.002).collect();
        let v: Vec<Vec3> = (0..x.len())
            .map(|k| Vec3::new(0.01 * k as f64, -0.002, 0.003 * (k % 3) as f64))
            .collect();
        let u: [Vec<f64>; 3] = [0, 1, 2].map(|a| {
            (0..grid.cell_count())
                .map(|k| ((k * (a + 3)) % 7) as f64 * 0.01)
                .collect()
        });
        let kernel = Kernel::Smooth { width: 0.007 };
        let m: Vec<f64> = r.iter().map(|r| 3300.0 * particle_volume(*r)).collect();
        let f = vec![Vec3::zeros(); x.len()];
        let side = ParticleSide {
            position: &x,
            radius: &r,
            mass: &m,
            velocity: &v,
            drag_coefficient: &c,
            other_force: &f,
            bonds: &[],
        };
        let reaction = deposit_particles(&grid, kernel, &side);
        for a in 0..3 {
            let on_melt: f64 = (0..grid.cell_count())
                .map(|k| grid.cell_volume() * (reaction.coefficient[k] * u[a][k] - reaction.source[a][k]))
                .sum();
            let on_particles: f64 = (0..x.len())
                .map(|k| c[k] * (interpolate(&grid, kernel, &u[a], &x[k]) - v[k][a]))
                .sum();
            assert!(
                (on_melt - on_particles).abs() < 1e-12 * on_particles.abs().max(1e-9),
                "axis {a}: {on_melt} vs {on_particles}"
            );
        }
    }

    #[test]
    fn binned_sampling_is_the_weighted_gather_bit_for_bit() {
        // The cell-binning fast path against `interpolate` (the general
        // Σ w f over `for_each_weight`), with −0 and ±values in the fields.
        for grid in [grid_2d(false), grid_2d(true), grid_3d()] {
            let (x, _) = scatter(&grid, 500);
            let n = grid.cell_count();
            let field = |seed: f64| -> Vec<f64> {
                (0..n)
                    .map(|k| {
                        if k % 7 == 3 {
                            -0.0
                        } else {
                            (k as f64 * 0.61 + seed).sin()
                        }
                    })
                    .collect()
            };
            let u = [field(0.0), field(1.0), field(2.0)];
            let g = [field(3.0), field(4.0), field(5.0)];
            let eps = field(6.0);
            let fields = CellFields {
                velocity: &u,
                fluid_fraction: &eps,
                pressure_gradient: &g,
                hydrostatic_gradient: Vec3::new(0.0, -26000.0, 0.0),
            };
            let mut got = Vec::new();
            sample_at_particles(&grid, Kernel::CellBinning, &fields, &x, &mut got);
            for (at, p) in got.iter().zip(&x) {
                let bits = |v: f64| v.to_bits();
                let gather = |f: &[f64]| interpolate(&grid, Kernel::CellBinning, f, p);
                assert_eq!(bits(at.fluid_fraction), bits(gather(&eps)));
                for a in 0..3 {
                    let (ua, ga) = if a < grid.dimension {
                        (gather(&u[a]), gather(&g[a]))
                    } else {
                        (0.0, 0.0)
                    };
                    assert_eq!(bits(at.velocity[a]), bits(ua));
                    assert_eq!(bits(at.pressure_gradient[a]), bits(ga + fields.hydrostatic_gradient[a]));
                }
            }
        }
    }

    #[test]
    fn sampling_is_the_same_for_one_and_two_threads() {
        let grid = grid_3d();
        let (x, _) = scatter(&grid, 3000);
        let u: [Vec<f64>; 3] = [0, 1, 2].map(|a| {
            (0..grid.cell_count())
                .map(|k| (k as f64 * 0.37 + a as f64).sin())
                .collect()
        });
        let eps: Vec<f64> = (0..grid.cell_count()).map(|k| 0.4 + 0.001 * k as f64).collect();
        let fields = CellFields {
            velocity: &u,
            fluid_fraction: &eps,
            pressure_gradient: &u,
            hydrostatic_gradient: Vec3::new(0.0, -26000.0, 0.0),
        };
        let kernel = Kernel::Smooth { width: 0.008 };
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        one.install(|| sample_at_particles(&grid, kernel, &fields, &x, &mut a));
        two.install(|| sample_at_particles(&grid, kernel, &fields, &x, &mut b));
        assert_eq!(a, b);
    }
}
