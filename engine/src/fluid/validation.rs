//! Validations of the fluid solver against closed-form results, as library
//! functions that return what they measured (tests and `docs/validation.md`
//! use them; the fast tests run small grids, `#[ignore]`d ones finer grids).
//!
//! * Plane Poiseuille flow between no-slip walls, driven by a mean pressure
//!   gradient G along a periodic x: u(y) = G y (H − y)/(2η).
//! * The same channel filled with a uniform fixed porous medium (fluid
//!   fraction ε, drag coefficient K): the Brinkman profile
//!   u(y) = (εG/K)[1 − cosh((y − H/2)/δ)/cosh(H/(2δ))], δ = √(εη/K), whose
//!   core is the Darcy velocity εG/K.
//! * A fixed packed bed of spheres (deposited on the grid by `coupling`,
//!   drag Gidaspow's Ergun branch, written here) against the Ergun
//!   (1952) pressure drop over a range of flow rates.

use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::grid::{End, Grid, Inlet, SideKind};
use super::solve::{FluidError, FluidProperties, FluidSolver, FluidState, Interphase, SolverSettings};
use crate::coupling::{self, Kernel};
use crate::state::Vec3;

/// Melt of the paper's run 2 (ρ_f = 2650 kg/m³, η = 0.2 Pa s).
const MELT: FluidProperties = FluidProperties {
    density: 2650.0,
    viscosity: 0.2,
};

/// Channel width H (m), mean pressure gradient G (Pa/m) of the channel tests.
const CHANNEL_WIDTH: f64 = 0.01;
const CHANNEL_GRADIENT: f64 = 100.0;

/// A profile compared with its closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileReport {
    /// Cells across the channel.
    pub cells: usize,
    /// max |u − u_exact| / (velocity scale: u_max for Poiseuille, εG/K for Brinkman).
    pub max_relative_error: f64,
    /// Fluid steps to the steady state.
    pub steps: usize,
    /// Pressure-solve iterations of the last step.
    pub pressure_iterations: usize,
}

/// March a linear problem to its steady state with long implicit steps.
fn steady(
    solver: &FluidSolver,
    state: &mut FluidState,
    interphase: &Interphase,
    dt: f64,
) -> Result<(usize, usize), FluidError> {
    let fraction = state.fluid_fraction.clone();
    let mut last_iterations = 0;
    for step in 1..=200 {
        let before = state.velocity.clone();
        let report = solver.step(state, &fraction, interphase, dt)?;
        last_iterations = report.pressure.iterations;
        let scale = state.velocity.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        let change = state
            .velocity
            .iter()
            .zip(&before)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max);
        if change <= 1e-12 * scale {
            return Ok((step, last_iterations));
        }
    }
    Ok((200, last_iterations))
}

/// The channel: walls at y = 0 and H, periodic x (and z in 3D, 4 cells).
fn channel(cells_across: usize, dimension: usize) -> FluidSolver {
    let mut sides = [[SideKind::Wall; 2]; 3];
    sides[0] = [SideKind::Periodic; 2];
    sides[2] = [SideKind::Periodic; 2];
    let h = CHANNEL_WIDTH / cells_across as f64;
    let (nz, depth) = if dimension == 3 { (4, 4.0 * h) } else { (1, 1e-3) };
    let grid = Grid::new(
        dimension,
        [4, cells_across, nz],
        [0.0; 3],
        [4.0 * h, CHANNEL_WIDTH, depth],
        sides,
        vec![],
    )
    .expect("a valid channel");
    let settings = SolverSettings {
        tolerance: 1e-12,
        max_iterations: 5000,
        advection: true,
    };
    let mut solver = FluidSolver::new(grid, MELT, settings);
    solver.driving_gradient = [CHANNEL_GRADIENT, 0.0, 0.0];
    solver
}

/// u_x on the x-faces of column 0 against `exact(y)`, relative to `scale`.
fn profile_error(solver: &FluidSolver, state: &FluidState, exact: impl Fn(f64) -> f64, scale: f64) -> f64 {
    let g = &solver.grid;
    let shape = g.face_shape(0);
    (0..g.cells[1])
        .map(|j| {
            let y = g.lo[1] + (j as f64 + 0.5) * g.spacing[1];
            let u = state.velocity[0][Grid::index(&shape, [0, j, 0])];
            (u - exact(y)).abs() / scale
        })
        .fold(0.0, f64::max)
}

/// Plane Poiseuille flow on `cells_across` cells (ρ_f = 2650, η = 0.2,
/// H = 1 cm, G = 100 Pa/m: u_max = G H²/(8η) = 6.25 mm/s, Re = 0.83).
/// `dimension` 3 runs the same channel on a 3D grid periodic in z.
pub fn poiseuille(cells_across: usize, dimension: usize) -> Result<ProfileReport, FluidError> {
    let solver = channel(cells_across, dimension);
    let mut state = FluidState::at_rest(&solver.grid, 1.0);
    let (steps, pressure_iterations) = steady(&solver, &mut state, &Interphase::none(&solver.grid), 10.0)?;
    let (eta, gr, h) = (MELT.viscosity, CHANNEL_GRADIENT, CHANNEL_WIDTH);
    let u_max = gr * h * h / (8.0 * eta);
    let err = profile_error(&solver, &state, |y| gr * y * (h - y) / (2.0 * eta), u_max);
    Ok(ProfileReport {
        cells: cells_across,
        max_relative_error: err,
        steps,
        pressure_iterations,
    })
}

/// Fluid fraction and Brinkman length of the porous channel (δ = H/10).
pub const BRINKMAN_FLUID_FRACTION: f64 = 0.5;
pub const BRINKMAN_LENGTH_OVER_WIDTH: f64 = 0.1;

/// The channel filled with a uniform fixed porous medium: ε = 0.5 and
/// K = εη/δ² with δ = H/10; error relative to the Darcy velocity εG/K.
/// Also returns the measured centre velocity over εG/K (closed form:
/// 1 − 1/cosh(5) = 0.98652).
pub fn brinkman(cells_across: usize) -> Result<(ProfileReport, f64), FluidError> {
    let solver = channel(cells_across, 2);
    let eps = BRINKMAN_FLUID_FRACTION;
    let (eta, gr, h) = (MELT.viscosity, CHANNEL_GRADIENT, CHANNEL_WIDTH);
    let delta = BRINKMAN_LENGTH_OVER_WIDTH * h;
    let k = eps * eta / (delta * delta);
    let mut state = FluidState::at_rest(&solver.grid, eps);
    let mut interphase = Interphase::none(&solver.grid);
    interphase.coefficient.iter_mut().for_each(|c| *c = k);
    let (steps, pressure_iterations) = steady(&solver, &mut state, &interphase, 10.0)?;
    let darcy = eps * gr / k;
    let exact = |y: f64| darcy * (1.0 - ((y - 0.5 * h) / delta).cosh() / (0.5 * h / delta).cosh());
    let err = profile_error(&solver, &state, exact, darcy);
    // Centre: mean of the two middle rows (even cell counts) vs the closed form there.
    let g = &solver.grid;
    let shape = g.face_shape(0);
    let mid = g.cells[1] / 2;
    let centre = 0.5
        * (state.velocity[0][Grid::index(&shape, [0, mid - 1, 0])]
            + state.velocity[0][Grid::index(&shape, [0, mid, 0])]);
    Ok((
        ProfileReport {
            cells: cells_across,
            max_relative_error: err,
            steps,
            pressure_iterations,
        },
        centre / darcy,
    ))
}

/// Observed order of convergence between two grids refined by 2.
pub fn convergence_order(coarse_error: f64, fine_error: f64) -> f64 {
    (coarse_error / fine_error).ln() / 2f64.ln()
}

/// Ergun (1952) pressure gradient through a packed bed (Pa/m):
/// −dp/dy = 150 η Φ² U/(ε³ d²) + 1.75 ρ_f Φ U²/(ε³ d), U superficial.
pub const ERGUN_VISCOUS: f64 = 150.0;
pub const ERGUN_INERTIAL: f64 = 1.75;

pub fn ergun_gradient(fluid_fraction: f64, diameter: f64, superficial: f64, fluid: FluidProperties) -> f64 {
    let eps = fluid_fraction;
    let phi = 1.0 - eps;
    let e3 = eps * eps * eps;
    ERGUN_VISCOUS * fluid.viscosity * phi * phi * superficial / (e3 * diameter * diameter)
        + ERGUN_INERTIAL * fluid.density * phi * superficial * superficial / (e3 * diameter)
}

/// The drag coefficient of one particle in Gidaspow's (1994) Ergun branch,
/// c = V_p β/Φ = V_p [150 Φ η/(ε d²) + 1.75 ρ_f |w|/d] (kg/s), |w| the
/// interstitial slip. Written here so the validation does not depend on code
/// in progress; it is the same form as `forces::drag`'s Gidaspow for ε ≤ 0.8.
pub fn ergun_particle_coefficient(diameter: f64, fluid_fraction: f64, slip: f64, fluid: FluidProperties) -> f64 {
    let (d, eps) = (diameter, fluid_fraction);
    let volume = std::f64::consts::PI * d * d * d / 6.0;
    volume * (ERGUN_VISCOUS * (1.0 - eps) * fluid.viscosity / (eps * d * d) + ERGUN_INERTIAL * fluid.density * slip / d)
}

/// One flow rate through the fixed bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErgunPoint {
    /// Superficial velocity U (m/s).
    pub superficial_velocity: f64,
    /// Re_p = ρ_f U d / η.
    pub reynolds: f64,
    /// Bed fluid fraction (particle volume over bed volume).
    pub fluid_fraction: f64,
    /// −dp′/dy measured between two planes inside the bed (Pa/m).
    pub measured_gradient: f64,
    /// Ergun's −dp/dy at the bed's fluid fraction (Pa/m).
    pub ergun_gradient: f64,
    pub relative_error: f64,
    pub steps: usize,
}

/// The fixed bed of the benchmark's geometry: a 2D slab of depth d = 4 mm,
/// spheres d = 4 mm on a hexagonal lattice of spacing 4.1 mm (12 per row,
/// the box 49.2 mm wide and periodic in x) with ±50 µm seeded x-jitter,
/// rows from y = 24 mm to 96 mm, in a column 120 mm tall fed through the
/// whole floor at U with a pressure outlet at the top. `cell` is the cell
/// size in y (x: 49.2 mm / 4).
pub struct PackedBed {
    pub grid: Grid,
    pub position: Vec<Vec3>,
    pub radius: Vec<f64>,
    /// Bed bottom and top (m).
    pub bed: (f64, f64),
    pub fluid_fraction: f64,
    pub diameter: f64,
}

pub fn packed_bed(cells_y: usize, superficial: f64) -> PackedBed {
    let d = 0.004;
    let spacing = 0.0041;
    let per_row = 12;
    let width = per_row as f64 * spacing;
    let height = 0.12;
    let row_step = spacing * 3f64.sqrt() / 2.0;
    let (bottom, top) = (0.024, 0.096);
    let rows = ((top - bottom) / row_step).floor() as usize;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut position = Vec::new();
    for row in 0..rows {
        let y = bottom + (row as f64 + 0.5) * row_step;
        for k in 0..per_row {
            let jitter = 100e-6 * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
            let x = (k as f64 + if row % 2 == 1 { 0.5 } else { 0.0 }) * spacing + 0.5 * spacing * 0.5 + jitter;
            position.push(Vec3::new(x.rem_euclid(width), y, 0.5 * d));
        }
    }
    let radius = vec![0.5 * d; position.len()];
    let bed_top = bottom + rows as f64 * row_step;
    let solid = position.len() as f64 * coupling::particle_volume(0.5 * d);
    let fluid_fraction = 1.0 - solid / (width * (bed_top - bottom) * d);
    let mut sides = [[SideKind::Wall; 2]; 3];
    sides[0] = [SideKind::Periodic; 2];
    sides[1][1] = SideKind::Outlet;
    let inlet = Inlet {
        axis: 1,
        end: End::Lo,
        from: [0.0; 3],
        to: [width, 0.0, d],
        speed: superficial,
    };
    let grid = Grid::new(2, [4, cells_y, 1], [0.0; 3], [width, height, d], sides, vec![inlet]).expect("a valid column");
    PackedBed {
        grid,
        position,
        radius,
        bed: (bottom, bed_top),
        fluid_fraction,
        diameter: d,
    }
}

/// Flow through the fixed bed at each superficial velocity; the drag of
/// every particle is Gidaspow's Ergun branch (`ergun_particle_coefficient`) at its interpolated ε_f and
/// slip, deposited back with the same kernel (a Picard iteration on the
/// inertial term, marched to steady state).
pub fn ergun(cells_y: usize, kernel: Kernel, velocities: &[f64]) -> Result<Vec<ErgunPoint>, FluidError> {
    let mut out = Vec::new();
    for &u in velocities {
        let bed = packed_bed(cells_y, u);
        let grid = bed.grid.clone();
        let settings = SolverSettings {
            tolerance: 1e-11,
            max_iterations: 5000,
            advection: true,
        };
        let solver = FluidSolver::new(grid.clone(), MELT, settings);
        let plan = super::FluidPlan {
            solver,
            kernel,
            packing_limit: 0.9,
            every: 1,
            dt: 1.0,
        };
        // No gravity: p′ excludes the melt's hydrostatic part anyway.
        let mut fluid = coupling::initial_fluid_state(&plan, &bed.position, &bed.radius);
        let mut melt = coupling::FluidCoupling::new(plan, Vec3::zeros(), &fluid);
        let rest = vec![Vec3::zeros(); bed.position.len()];
        // A fixed bed: no particle mass on the grid, so nothing moves it.
        let mass = vec![0.0; bed.position.len()];
        let mut steps = 0;
        for step in 1..=100 {
            steps = step;
            let coefficient: Vec<f64> = melt
                .sample(&fluid, &bed.position)
                .iter()
                .map(|s| ergun_particle_coefficient(bed.diameter, s.fluid_fraction, s.velocity.norm(), MELT))
                .collect();
            let before = fluid.pressure.clone();
            let bed_side = coupling::ParticleSide {
                position: &bed.position,
                radius: &bed.radius,
                mass: &mass,
                velocity: &rest,
                drag_coefficient: &coefficient,
                other_force: &rest,
            };
            melt.advance(&mut fluid, &bed_side)?;
            let pressure = &fluid.pressure;
            let scale = pressure.iter().fold(0.0_f64, |m, p| m.max(p.abs()));
            let change = pressure
                .iter()
                .zip(&before)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if change <= 1e-10 * scale {
                break;
            }
        }
        let state = &fluid;
        // −dp′/dy between the cell rows whose centres are a cell inside the
        // bed's top and bottom, averaged over x.
        let h = grid.spacing[1];
        let row_mean = |j: usize| {
            (0..grid.cells[0])
                .map(|i| state.pressure[Grid::index(&grid.cells, [i, j, 0])])
                .sum::<f64>()
                / grid.cells[0] as f64
        };
        let lower = ((bed.bed.0 - grid.lo[1]) / h).ceil() as usize + 1;
        let upper = ((bed.bed.1 - grid.lo[1]) / h).floor() as usize - 2;
        let (y1, y2) = (
            grid.lo[1] + (lower as f64 + 0.5) * h,
            grid.lo[1] + (upper as f64 + 0.5) * h,
        );
        let measured = (row_mean(lower) - row_mean(upper)) / (y2 - y1);
        let expected = ergun_gradient(bed.fluid_fraction, bed.diameter, u, MELT);
        out.push(ErgunPoint {
            superficial_velocity: u,
            reynolds: MELT.density * u * bed.diameter / MELT.viscosity,
            fluid_fraction: bed.fluid_fraction,
            measured_gradient: measured,
            ergun_gradient: expected,
            relative_error: (measured - expected) / expected,
            steps,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poiseuille_within_one_percent_and_second_order() {
        // 16, 32, 64 cells across: the MAC ghost-cell wall is second order,
        // the interior stencil exact for a parabola, so the error must fall
        // by ~4 per refinement (it is u_max·(h/H)² exactly: 1.56 % at 8
        // cells); 1 % is the bar, met from 16 cells on.
        let r: Vec<ProfileReport> = [16, 32, 64].iter().map(|&n| poiseuille(n, 2).unwrap()).collect();
        for p in &r {
            println!(
                "poiseuille {} cells: max error {:.3e} of u_max ({} steps)",
                p.cells, p.max_relative_error, p.steps
            );
        }
        assert!(r[0].max_relative_error < 0.01, "{:?}", r[0]);
        for w in r.windows(2) {
            let order = convergence_order(w[0].max_relative_error, w[1].max_relative_error);
            println!("order {} → {}: {order:.3}", w[0].cells, w[1].cells);
            assert!((order - 2.0).abs() < 0.15, "order {order}");
        }
    }

    #[test]
    fn brinkman_profile_and_darcy_core() {
        // δ = H/10 resolved by 1.6, 3.2, 6.4 cells: second order again; the
        // core must reach the Darcy velocity times 1 − 1/cosh(5) = 0.98652
        // (closed form at the centre) within the profile error.
        let r: Vec<(ProfileReport, f64)> = [16, 32, 64].iter().map(|&n| brinkman(n).unwrap()).collect();
        for (p, c) in &r {
            println!(
                "brinkman {} cells: max error {:.3e} of εG/K, centre/Darcy {c:.5}",
                p.cells, p.max_relative_error
            );
        }
        assert!(r[2].0.max_relative_error < 0.01, "{:?}", r[2]);
        let order = convergence_order(r[1].0.max_relative_error, r[2].0.max_relative_error);
        assert!((order - 2.0).abs() < 0.25, "order {order}");
        let expected_centre = 1.0 - 1.0 / 5f64.cosh();
        assert!((r[2].1 - expected_centre).abs() < 0.01, "{}", r[2].1);
    }

    #[test]
    fn packed_bed_follows_ergun_within_five_percent() {
        // Re_p from 0.05 to 0.9; the cell rows are 12 mm (the benchmark's
        // grid), the kernel cloud-in-cell. The bed's Φ per cell row varies
        // with how lattice rows fall into cells, and Ergun is nonlinear in ε,
        // so the cell-averaged drag is not exactly the mean-ε drag: 5 %.
        let points = ergun(10, Kernel::Smooth { width: 0.012 }, &[0.001, 0.005, 0.017]).unwrap();
        for p in &points {
            println!(
                "ergun U = {:.3e} m/s Re_p = {:.3}: −dp/dy {:.5e} vs {:.5e} Pa/m ({:+.3}%), ε = {:.4}",
                p.superficial_velocity,
                p.reynolds,
                p.measured_gradient,
                p.ergun_gradient,
                100.0 * p.relative_error,
                p.fluid_fraction
            );
            assert!(p.reynolds < 1.0);
            assert!(p.relative_error.abs() < 0.05, "{p:?}");
        }
    }

    #[test]
    fn ergun_coefficient_and_gradient_match_hand_values() {
        // d = 4 mm, ε = 0.4245 (Φ = 0.5755), η = 0.2, ρ_f = 2650, slip 0.01 m/s:
        // V_p = π·6.4e-8/6 = 3.351032e-8 m³; 150·0.5755·0.2/(0.4245·1.6e-5) = 17.265/6.792e-6
        // = 2.541961e6; 1.75·2650·0.01/0.004 = 11593.75; c = 3.351032e-8 · 2.553555e6 = 0.0855704 kg/s.
        let c = ergun_particle_coefficient(0.004, 0.4245, 0.01, MELT);
        assert!((c - 0.0855704).abs() < 1e-6, "{c}");
        // Ergun at U = 1e-3 m/s, ε³ = 0.0764958: viscous 150·0.2·0.331200·1e-3/(0.0764958·1.6e-5)
        // = 8118.18 Pa/m, inertial 1.75·2650·0.5755·1e-6/(0.0764958·0.004) = 8.72 → 8126.91 Pa/m.
        let g = ergun_gradient(0.4245, 0.004, 1e-3, MELT);
        assert!((g - 8126.91).abs() < 0.05, "{g}");
    }

    #[test]
    fn poiseuille_on_a_3d_grid_matches_the_slab() {
        // Periodic z: the 3D solver must give the 2D profile (same error
        // u_max·(h/H)² = 1/256 at 16 cells) to solver tolerance.
        let flat = poiseuille(16, 2).unwrap();
        let deep = poiseuille(16, 3).unwrap();
        assert!((flat.max_relative_error - 1.0 / 256.0).abs() < 1e-9, "{flat:?}");
        assert!(
            (deep.max_relative_error - flat.max_relative_error).abs() < 1e-9,
            "{deep:?}"
        );
    }

    /// The numbers of docs/validation.md (finer grids, more flow rates).
    #[test]
    #[ignore]
    fn fluid_validation_table() {
        println!("| grid (cells across) | Poiseuille max error / u_max | order |");
        let p: Vec<ProfileReport> = [8, 16, 32, 64, 128]
            .iter()
            .map(|&n| poiseuille(n, 2).unwrap())
            .collect();
        for (k, r) in p.iter().enumerate() {
            let order = if k > 0 {
                format!(
                    "{:.3}",
                    convergence_order(p[k - 1].max_relative_error, r.max_relative_error)
                )
            } else {
                "—".into()
            };
            println!("| {} | {:.4e} | {order} |", r.cells, r.max_relative_error);
        }
        let deep = poiseuille(32, 3).unwrap();
        println!("3D grid, 32 cells across: {:.4e}", deep.max_relative_error);
        println!("| grid | Brinkman max error / (εG/K) | order | centre / (εG/K) |");
        let b: Vec<(ProfileReport, f64)> = [16, 32, 64, 128, 256].iter().map(|&n| brinkman(n).unwrap()).collect();
        for (k, (r, c)) in b.iter().enumerate() {
            let order = if k > 0 {
                format!(
                    "{:.3}",
                    convergence_order(b[k - 1].0.max_relative_error, r.max_relative_error)
                )
            } else {
                "—".into()
            };
            println!("| {} | {:.4e} | {order} | {c:.5} |", r.cells, r.max_relative_error);
        }
        println!("closed-form centre: {:.5}", 1.0 - 1.0 / 5f64.cosh());
        let rates = [0.0005, 0.001, 0.002, 0.005, 0.01, 0.017];
        for (label, cells, kernel) in [
            ("12 mm rows, cell binning", 10, Kernel::CellBinning),
            ("12 mm rows, cloud-in-cell", 10, Kernel::Smooth { width: 0.012 }),
            ("6 mm rows, smooth d = 4 mm", 20, Kernel::Smooth { width: 0.004 }),
        ] {
            println!("{label}:");
            println!("| U (m/s) | Re_p | −dp/dy measured (Pa/m) | Ergun (Pa/m) | error |");
            for p in ergun(cells, kernel, &rates).unwrap() {
                println!(
                    "| {:.1e} | {:.3} | {:.5e} | {:.5e} | {:+.3}% |",
                    p.superficial_velocity,
                    p.reynolds,
                    p.measured_gradient,
                    p.ergun_gradient,
                    100.0 * p.relative_error
                );
            }
        }
    }
}
