//! One fluid step of the volume-averaged incompressible equations, "model A"
//! (Gidaspow 1994, ch. 2; Zhou et al. 2010, J. Fluid Mech. 661, set I):
//!
//! ```text
//! ε ρ (∂u/∂t + u·∇u) = −ε ∇p′ + ∇·(ε η ∇u) + ε G + K (v_s − u)
//! ∂ε/∂t + ∇·(ε u) = 0
//! ```
//!
//! u is the interstitial melt velocity on the faces, ε the fluid fraction,
//! p′ = p − ρ_f g·x the pressure less the melt's hydrostatic part (so ρ_f g
//! and −ε∇(ρ_f g·x) cancel exactly and do not pollute the solve; the total
//! pressure gradient is ∇p′ + ρ_f g), G an imposed mean pressure gradient
//! −∇p along periodic directions (validation boxes), K the interphase drag
//! coefficient per unit volume and K v_s the particles' momentum source,
//! both deposited from the particles (see `coupling.rs`).
//!
//! The time derivative is written in the non-conservative form, equivalent
//! to ∂(ερu)/∂t + ∇·(ερuu) given continuity.
//!
//! Choices (stated, as the brief asks):
//! * Viscosity is implicit (backward Euler), the stress is ε η ∇u: the part
//!   ∇·(ε η (∇u)ᵀ) − ⅔ ∇(ε η ∇·u), which vanishes for uniform ε, is left out;
//!   treated explicitly it would impose η dt/(ρ h²) < ½, which at η = 10⁴ Pa s
//!   is hopeless.
//! * Drag is implicit on the diagonal with the particle velocity lagged
//!   (K v_s is known for the step).
//! * Advection is explicit (lagged, first-order upwind), so finite Re is
//!   handled with the advective CFL condition Σ|u_a| dt/h_a ≤ 1; it can be
//!   switched off for creeping-flow validations.
//! * Pressure: incremental projection with the drag in the correction,
//!   u = u* − (ε/a) ∇δp with a = ερ/dt + K, so a dense bed's Darcy
//!   resistance is part of the pressure equation
//!   −∇·(ε²/a ∇δp) = −(∂ε/∂t + ∇·(ε u*)). At a steady state δp = 0 and the
//!   steady discrete equations hold exactly (no splitting error).
//! * Continuity in coupled runs is written for the mixture,
//!   ∇·(ε u + ε_s v_s) = 0 with ε_s v_s the particles' volume flux deposited
//!   with the kernel (`Interphase::solids`): continuum-equivalent to
//!   ∂ε/∂t + ∇·(ε u) = 0 (∂ε/∂t = ∇·(ε_s v_s)), but smooth in time. With
//!   cell binning a particle crossing a face changes a cell's ε by
//!   V_p/V_cell at once, and ∂ε/∂t from two snapshots turns that jump into a
//!   melt pulse of order h ΔΦ/(ε dt) (≈ 1 m/s in the injection benchmark)
//!   that blows the coupled run up. Without a solid flux (fixed beds,
//!   validation) the snapshot form ∂ε/∂t is used.
//! * Every linear system is solved by MIC(0)-preconditioned CG to
//!   ‖r‖₂ ≤ tolerance·‖b‖₂; a solve that does not reach it is an error.

use super::grid::{End, FaceKind, Grid, SideKind};
use super::linsolve::{pcg, SolveStats, Stencil};

/// The melt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidProperties {
    /// ρ_f (kg/m³).
    pub density: f64,
    /// η (Pa s).
    pub viscosity: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Relative residual ‖b − A x‖₂/‖b‖₂ every linear solve must reach.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Keep the (explicit, upwind) advection term u·∇u.
    pub advection: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 1e-8,
            max_iterations: 2000,
            advection: true,
        }
    }
}

/// The melt's fields.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidState {
    /// Interstitial velocity, component a on the faces normal to a (m/s);
    /// empty for z in 2D.
    pub velocity: [Vec<f64>; 3],
    /// p′ = p − ρ_f g·x per cell (Pa); zero on a pressure outlet.
    pub pressure: Vec<f64>,
    /// ε_f per cell.
    pub fluid_fraction: Vec<f64>,
}

impl FluidState {
    /// Melt at rest with a uniform fluid fraction; prescribed (inlet) faces
    /// take their velocities.
    pub fn at_rest(grid: &Grid, fluid_fraction: f64) -> FluidState {
        let mut velocity = [Vec::new(), Vec::new(), Vec::new()];
        for (a, v) in velocity.iter_mut().enumerate().take(grid.dimension) {
            *v = grid.face_kind[a]
                .iter()
                .map(|k| match k {
                    FaceKind::Fixed { velocity, .. } => *velocity,
                    _ => 0.0,
                })
                .collect();
        }
        FluidState {
            velocity,
            pressure: vec![0.0; grid.cell_count()],
            fluid_fraction: vec![fluid_fraction; grid.cell_count()],
        }
    }
}

/// The particles' side of the interphase momentum exchange, per cell:
/// the fluid feels K (v_s − u) per unit volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Interphase {
    /// K (kg m⁻³ s⁻¹).
    pub coefficient: Vec<f64>,
    /// K v_s per component (N/m³).
    pub source: [Vec<f64>; 3],
    /// The particles as a continuum on the grid (coupled runs); `None`:
    /// a fixed medium, continuity from the change of ε between steps.
    pub solids: Option<Solids>,
}

/// The particles as a continuum on the grid, per cell, deposited with the
/// kernel: what the melt's step needs to predict how they will move.
#[derive(Debug, Clone, PartialEq)]
pub struct Solids {
    /// Φ ρ_p (kg/m³).
    pub mass: Vec<f64>,
    /// Φ ρ_p v_s per component (kg m⁻² s⁻¹).
    pub momentum: [Vec<f64>; 3],
    /// The particles' forces other than drag (gravity, pressure force,
    /// contacts, lubrication) per unit volume, per component (N/m³).
    pub force: [Vec<f64>; 3],
    /// The particle phase's viscosity from its films and contacts (Pa s),
    /// which makes their lagged stress implicit (`solid_stress.rs`); zero
    /// where the crystals have no bonds.
    pub viscosity: Vec<f64>,
}

/// `Solids` on the faces of each component.
struct FaceSolids {
    /// Φ ρ_p on the faces.
    mass: Vec<Vec<f64>>,
    /// Φ ρ_p v_s/dt + F_s on the faces (N/m³).
    drive: Vec<Vec<f64>>,
}

impl Interphase {
    pub fn none(grid: &Grid) -> Interphase {
        let n = grid.cell_count();
        Interphase {
            coefficient: vec![0.0; n],
            source: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            solids: None,
        }
    }
}

/// What one fluid step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FluidStepReport {
    pub momentum: [SolveStats; 3],
    pub pressure: SolveStats,
    /// max over faces of |u_a| dt / h_a, summed over components.
    pub cfl: f64,
    /// max |∂ε/∂t + ∇·(ε u)| after the projection (1/s).
    pub continuity_residual: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FluidError {
    #[error(
        "the {equation} solve did not reach the relative residual {tolerance:.1e} \
         in {iterations} iterations (reached {residual:.2e}); raise max_iterations or shorten the fluid dt"
    )]
    NotConverged {
        equation: &'static str,
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
    #[error("the fluid fields became non-finite (advective CFL {cfl:.2}); shorten the fluid dt")]
    NonFinite { cfl: f64 },
}

/// A fluid solver on one grid.
#[derive(Debug, Clone)]
pub struct FluidSolver {
    pub grid: Grid,
    pub properties: FluidProperties,
    pub settings: SolverSettings,
    /// Imposed mean pressure gradient G = −∇p (Pa/m); only meaningful along
    /// periodic directions.
    pub driving_gradient: [f64; 3],
}

const EQUATION: [&str; 3] = ["x-momentum", "y-momentum", "z-momentum"];

impl FluidSolver {
    pub fn new(grid: Grid, properties: FluidProperties, settings: SolverSettings) -> FluidSolver {
        FluidSolver {
            grid,
            properties,
            settings,
            driving_gradient: [0.0; 3],
        }
    }

    /// Advance the melt by dt to the new fluid fraction `fraction` (per
    /// cell, from the particles' new positions) with the interphase terms.
    pub fn step(
        &self,
        state: &mut FluidState,
        fraction: &[f64],
        interphase: &Interphase,
        dt: f64,
    ) -> Result<FluidStepReport, FluidError> {
        let g = &self.grid;
        let dim = g.dimension;
        let mut report = FluidStepReport::default();

        // Face coefficients with the new fluid fraction.
        let face_eps: Vec<Vec<f64>> = (0..dim).map(|a| self.face_values(a, fraction, true)).collect();
        let face_k: Vec<Vec<f64>> = (0..dim)
            .map(|a| self.face_values(a, &interphase.coefficient, false))
            .collect();

        let face_solids = interphase.solids.as_ref().map(|s| FaceSolids {
            mass: (0..dim).map(|a| self.face_values(a, &s.mass, false)).collect(),
            drive: (0..dim)
                .map(|a| {
                    let momentum = self.face_values(a, &s.momentum[a], false);
                    let force = self.face_values(a, &s.force[a], false);
                    momentum.iter().zip(&force).map(|(m, f)| m / dt + f).collect()
                })
                .collect(),
        });

        // The particle phase's viscosity, by the share of its forces that
        // reaches the melt, K/(K + Φρ_p/dt).
        let solid_viscosity: Option<Vec<f64>> = interphase
            .solids
            .as_ref()
            .filter(|s| s.viscosity.iter().any(|&mu| mu > 0.0))
            .map(|s| {
                (0..g.cell_count())
                    .map(|c| {
                        let k = interphase.coefficient[c];
                        let held = k + s.mass[c] / dt;
                        if held > 0.0 {
                            s.viscosity[c] * k / held
                        } else {
                            0.0
                        }
                    })
                    .collect()
            });

        // Predictor: each component implicitly, from the old fields.
        let mut predicted: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for a in 0..dim {
            let solids_a = face_solids.as_ref().map(|s| (&s.mass[a][..], &s.drive[a][..]));
            let (mut matrix, mut rhs) =
                self.momentum_system(a, state, fraction, &face_eps[a], &face_k[a], interphase, solids_a, dt);
            if let Some(mu) = &solid_viscosity {
                self.add_solid_stress(a, &mut matrix, &mut rhs, &state.velocity[a], mu);
            }
            let mut u = state.velocity[a].clone();
            let stats = pcg(
                &matrix,
                &rhs,
                &mut u,
                self.settings.tolerance,
                self.settings.max_iterations,
            );
            self.check(EQUATION[a], stats)?;
            report.momentum[a] = stats;
            predicted[a] = u;
        }

        // Projection.
        let (response, mobility) = self.pressure_response(&face_eps, &face_k, face_solids.as_ref(), dt);
        let solids = self.solid_source(
            fraction,
            &state.fluid_fraction,
            &face_eps,
            &face_k,
            face_solids.as_ref(),
            &predicted,
            dt,
        );
        let (matrix, rhs) = self.pressure_system(&predicted, fraction, &solids, &mobility);
        let mut delta = vec![0.0; g.cell_count()];
        let stats = pcg(
            &matrix,
            &rhs,
            &mut delta,
            self.settings.tolerance,
            self.settings.max_iterations,
        );
        self.check("pressure", stats)?;
        report.pressure = stats;

        // u = u* − r ∇δp; the solids' flux moves by −(M − ε r) ∇δp.
        let mut solids = solids;
        for a in 0..dim {
            let gradient = self.face_gradient(a, &delta);
            for (f, u) in predicted[a].iter_mut().enumerate() {
                *u -= response[a][f] * gradient[f];
            }
            if face_solids.is_some() {
                let push: Vec<f64> = (0..gradient.len())
                    .map(|f| -(mobility[a][f] - face_eps[a][f] * response[a][f]) * gradient[f])
                    .collect();
                let divergence = self.face_divergence_of(a, &push);
                solids.iter_mut().zip(divergence).for_each(|(s, d)| *s += d);
            }
        }
        for (p, d) in state.pressure.iter_mut().zip(&delta) {
            *p += d;
        }
        state.fluid_fraction = fraction.to_vec();
        for a in 0..dim {
            state.velocity[a] = std::mem::take(&mut predicted[a]);
        }

        for a in 0..dim {
            let umax = state.velocity[a].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            report.cfl += umax * dt / g.spacing[a];
        }
        let divergence = self.divergence(&state.velocity, fraction);
        report.continuity_residual = divergence
            .iter()
            .zip(&solids)
            .map(|(d, s)| (d + s).abs())
            .fold(0.0, f64::max);
        let finite =
            state.pressure.iter().all(|p| p.is_finite()) && state.velocity.iter().flatten().all(|v| v.is_finite());
        if !finite {
            return Err(FluidError::NonFinite { cfl: report.cfl });
        }
        Ok(report)
    }

    fn check(&self, equation: &'static str, stats: SolveStats) -> Result<(), FluidError> {
        if stats.converged {
            Ok(())
        } else {
            Err(FluidError::NotConverged {
                equation,
                iterations: stats.iterations,
                residual: stats.relative_residual,
                tolerance: self.settings.tolerance,
            })
        }
    }

    /// A cell field averaged onto the faces of component a (the two cells
    /// beside the face, or the one inside on a boundary). With
    /// `inlet_is_melt`, inlet faces carry ε = 1 (crystal-free melt enters).
    pub(crate) fn face_values(&self, a: usize, cells: &[f64], inlet_is_melt: bool) -> Vec<f64> {
        let g = &self.grid;
        let shape = g.face_shape(a);
        let cshape = g.cells;
        (0..g.face_count(a))
            .map(|f| {
                if inlet_is_melt {
                    if let FaceKind::Fixed { inlet: true, .. } = g.face_kind[a][f] {
                        return 1.0;
                    }
                }
                let m = Grid::multi(&shape, f);
                let (lo, hi) = self.cells_beside_face(a, m);
                match (lo, hi) {
                    (Some(l), Some(h)) => 0.5 * (cells[Grid::index(&cshape, l)] + cells[Grid::index(&cshape, h)]),
                    (Some(c), None) | (None, Some(c)) => cells[Grid::index(&cshape, c)],
                    (None, None) => unreachable!("a face has at least one cell"),
                }
            })
            .collect()
    }

    /// The cells on the lo and hi sides of face m of component a.
    pub(super) fn cells_beside_face(&self, a: usize, m: [usize; 3]) -> (Option<[usize; 3]>, Option<[usize; 3]>) {
        let g = &self.grid;
        let n = g.cells[a];
        let mut lo = m;
        let hi = m;
        let lo_ok = if m[a] > 0 {
            lo[a] = m[a] - 1;
            true
        } else if g.periodic(a) {
            lo[a] = n - 1;
            true
        } else {
            false
        };
        let hi_ok = m[a] < n;
        (lo_ok.then_some(lo), hi_ok.then_some(hi))
    }

    /// Neighbour of cell index m[b] one step along ±b: Some(index) inside or
    /// wrapped, None past a non-periodic end.
    pub(super) fn step_cell(&self, b: usize, mb: usize, plus: bool) -> Option<usize> {
        let n = self.grid.cells[b];
        if plus {
            if mb + 1 < n {
                Some(mb + 1)
            } else if self.grid.periodic(b) {
                Some(0)
            } else {
                None
            }
        } else if mb > 0 {
            Some(mb - 1)
        } else if self.grid.periodic(b) {
            Some(n - 1)
        } else {
            None
        }
    }

    /// The + neighbour along b of node m of velocity component a (face
    /// shape `shape`), as an index along b: the next face along a (wrapped
    /// when periodic) or the next cell along b ≠ a; None past a
    /// non-periodic end.
    pub(super) fn next_node(&self, a: usize, b: usize, m: [usize; 3], shape: [usize; 3]) -> Option<usize> {
        if b != a {
            return self.step_cell(b, m[b], true);
        }
        if m[a] + 1 < shape[a] {
            Some(m[a] + 1)
        } else if self.grid.periodic(a) {
            Some(0)
        } else {
            None
        }
    }

    /// ε η at the edge between node m of component a and its ±b neighbour
    /// (b ≠ a): the mean over the (up to) four cells around the edge.
    fn edge_viscosity(&self, a: usize, m: [usize; 3], b: usize, plus: bool, fraction: &[f64]) -> f64 {
        let g = &self.grid;
        let cshape = g.cells;
        let (lo, hi) = self.cells_beside_face(a, m);
        let along_a: Vec<[usize; 3]> = [lo, hi].into_iter().flatten().collect();
        let mut total = 0.0;
        let mut count = 0.0;
        for c in along_a {
            let mut cells = vec![c];
            if let Some(other) = self.step_cell(b, m[b], plus) {
                let mut d = c;
                d[b] = other;
                cells.push(d);
            }
            for cell in cells {
                total += fraction[Grid::index(&cshape, cell)];
                count += 1.0;
            }
        }
        self.properties.viscosity * total / count
    }

    /// Value of component a one step along ±b from node m, with the
    /// boundary rules: no-slip ghost (−u) at walls, zero gradient at
    /// outlets and past the last face along a.
    fn neighbour_value(&self, a: usize, u: &[f64], m: [usize; 3], b: usize, plus: bool) -> f64 {
        let g = &self.grid;
        let shape = g.face_shape(a);
        let here = u[Grid::index(&shape, m)];
        let mut n = m;
        if b == a {
            let last = shape[a] - 1;
            n[a] = if plus {
                if m[a] < last {
                    m[a] + 1
                } else if g.periodic(a) {
                    0
                } else {
                    return here;
                }
            } else if m[a] > 0 {
                m[a] - 1
            } else if g.periodic(a) {
                last
            } else {
                return here;
            };
            return u[Grid::index(&shape, n)];
        }
        match self.step_cell(b, m[b], plus) {
            Some(mb) => {
                n[b] = mb;
                u[Grid::index(&shape, n)]
            }
            None => match g.sides[b][if plus { 1 } else { 0 }] {
                SideKind::Outlet => here,
                _ => -here,
            },
        }
    }

    /// (u·∇) u_a at interior node m, first-order upwind.
    fn advection(&self, a: usize, velocity: &[Vec<f64>; 3], m: [usize; 3]) -> f64 {
        let g = &self.grid;
        let shape = g.face_shape(a);
        let u = &velocity[a];
        let ua = u[Grid::index(&shape, m)];
        let mut total = 0.0;
        for b in 0..g.dimension {
            let carrier = if b == a {
                ua
            } else {
                self.transverse_velocity(a, velocity, m, b)
            };
            let derivative = if carrier > 0.0 {
                (ua - self.neighbour_value(a, u, m, b, false)) / g.spacing[b]
            } else {
                (self.neighbour_value(a, u, m, b, true) - ua) / g.spacing[b]
            };
            total += carrier * derivative;
        }
        total
    }

    /// Component b (≠ a) at node m of component a: mean of the four b-faces
    /// around it.
    fn transverse_velocity(&self, a: usize, velocity: &[Vec<f64>; 3], m: [usize; 3], b: usize) -> f64 {
        let g = &self.grid;
        let bshape = g.face_shape(b);
        let (lo, hi) = self.cells_beside_face(a, m);
        let mut total = 0.0;
        let mut count = 0.0;
        for c in [lo, hi].into_iter().flatten() {
            let mut f = c;
            total += velocity[b][Grid::index(&bshape, f)];
            f[b] = if g.periodic(b) {
                (c[b] + 1) % g.cells[b]
            } else {
                c[b] + 1
            };
            total += velocity[b][Grid::index(&bshape, f)];
            count += 2.0;
        }
        total / count
    }

    #[allow(clippy::too_many_arguments)]
    fn momentum_system(
        &self,
        a: usize,
        state: &FluidState,
        fraction: &[f64],
        eps: &[f64],
        drag: &[f64],
        interphase: &Interphase,
        solids: Option<(&[f64], &[f64])>,
        dt: f64,
    ) -> (Stencil, Vec<f64>) {
        let g = &self.grid;
        let dim = g.dimension;
        let rho = self.properties.density;
        let shape = g.face_shape(a);
        let wrap = [0, 1, 2].map(|b| b < dim && g.periodic(b));
        let mut matrix = Stencil::new(shape, dim, wrap);
        let n = matrix.len();
        let kinds = &g.face_kind[a];
        let u_old = &state.velocity[a];
        let source = self.face_values(a, &interphase.source[a], false);
        let mut rhs = vec![0.0; n];
        let mut outlet_diagonal = vec![0.0; n];

        // Time, drag, pressure, driving, advection, particle source.
        for f in 0..n {
            match kinds[f] {
                FaceKind::Interior => {
                    let m = Grid::multi(&shape, f);
                    let e = eps[f];
                    // Drag toward the particles: with their mass on the face
                    // they are eliminated (v_s = (R_s + K u)/a_s), so the melt
                    // sees K − K²/a_s and the source K R_s/a_s; otherwise the
                    // lagged K v_s.
                    let k = drag[f];
                    let (drag_diagonal, particle_source) = match solids {
                        Some((mass, drive)) if mass[f] > 0.0 => {
                            let a_s = mass[f] / dt + k;
                            (k - k * k / a_s, k * drive[f] / a_s)
                        }
                        _ => (k, source[f]),
                    };
                    matrix.diag[f] += e * rho / dt + drag_diagonal;
                    let (lo, hi) = self.cells_beside_face(a, m);
                    let (lo, hi) = (lo.expect("interior face"), hi.expect("interior face"));
                    let gradient = (state.pressure[Grid::index(&g.cells, hi)]
                        - state.pressure[Grid::index(&g.cells, lo)])
                        / g.spacing[a];
                    let mut b = e * rho * u_old[f] / dt - e * gradient + e * self.driving_gradient[a] + particle_source;
                    if self.settings.advection {
                        b -= e * rho * self.advection(a, &state.velocity, m);
                    }
                    rhs[f] = b;
                }
                FaceKind::Fixed { velocity, .. } => rhs[f] = velocity,
                FaceKind::Outlet => {
                    // The outlet face feels the melt's inertia, drag and the
                    // total pressure between p′ = 0 on the side and the cell
                    // inside, so the pressure there is held at the outlet's
                    // value and not only its increments (no viscous terms:
                    // zero normal gradient).
                    let m = Grid::multi(&shape, f);
                    let gradient = match self.cells_beside_face(a, m) {
                        (Some(c), None) => -state.pressure[Grid::index(&g.cells, c)] / (0.5 * g.spacing[a]),
                        (None, Some(c)) => state.pressure[Grid::index(&g.cells, c)] / (0.5 * g.spacing[a]),
                        _ => unreachable!("an outlet face is on the boundary"),
                    };
                    let e = eps[f];
                    outlet_diagonal[f] = e * rho / dt + drag[f];
                    rhs[f] = e * rho * u_old[f] / dt - e * gradient;
                }
            }
        }

        // A wall's no-slip on the suspension's volume flux ε u + Φ v_s
        // (docs/physics-choices.md, "Side walls"): the friction c on the
        // first tangential face acts on u + (Φ/ε) v_s, with v_s the
        // particles' velocity at the end of the step as the drag's
        // elimination predicts it, v_s = (R_s + K u)/a_s; without particles
        // on the face, on u alone. Per face: (extra diagonal, right side)
        // per unit c.
        let wall_rule: Vec<(f64, f64)> = (0..n)
            .map(|f| match solids {
                Some((mass, drive)) if mass[f] > 0.0 => {
                    let carried = (1.0 - eps[f]) / eps[f];
                    let a_s = mass[f] / dt + drag[f];
                    (1.0 + carried * drag[f] / a_s, -carried * drive[f] / a_s)
                }
                _ => (1.0, 0.0),
            })
            .collect();

        // Viscous links, each computed once from its lower node.
        for f in 0..n {
            let m = Grid::multi(&shape, f);
            for b in 0..dim {
                let h2 = g.spacing[b] * g.spacing[b];
                let next = self.next_node(a, b, m, shape);
                match next {
                    Some(nb) => {
                        let mut mn = m;
                        mn[b] = nb;
                        let fn_ = Grid::index(&shape, mn);
                        let c = if b == a {
                            // The control-volume face between faces m[a] and
                            // m[a]+1 is the centre of cell m[a].
                            self.properties.viscosity * fraction[Grid::index(&g.cells, m)] / h2
                        } else {
                            self.edge_viscosity(a, m, b, true, fraction) / h2
                        };
                        self.couple(&mut matrix, &mut rhs, kinds, f, fn_, b, c);
                    }
                    None if b != a => {
                        // Past the hi end of a non-periodic b: the wall ghost.
                        if kinds[f] == FaceKind::Interior && g.sides[b][1] != SideKind::Outlet {
                            let c = 2.0 * self.edge_viscosity(a, m, b, true, fraction) / h2;
                            matrix.diag[f] += c * wall_rule[f].0;
                            rhs[f] += c * wall_rule[f].1;
                        }
                    }
                    None => {}
                }
                if b != a && m[b] == 0 && !g.periodic(b) {
                    if kinds[f] == FaceKind::Interior && g.sides[b][0] != SideKind::Outlet {
                        let c = 2.0 * self.edge_viscosity(a, m, b, false, fraction) / h2;
                        matrix.diag[f] += c * wall_rule[f].0;
                        rhs[f] += c * wall_rule[f].1;
                    }
                }
            }
        }
        for f in 0..n {
            match kinds[f] {
                FaceKind::Interior => {}
                FaceKind::Outlet => matrix.diag[f] = outlet_diagonal[f],
                FaceKind::Fixed { .. } => matrix.diag[f] = 1.0,
            }
        }
        (matrix, rhs)
    }

    /// Add the viscous coupling c between nodes f and its +b neighbour fn_.
    #[allow(clippy::too_many_arguments)]
    fn couple(
        &self,
        matrix: &mut Stencil,
        rhs: &mut [f64],
        kinds: &[FaceKind],
        f: usize,
        fn_: usize,
        b: usize,
        c: f64,
    ) {
        match (kinds[f], kinds[fn_]) {
            (FaceKind::Interior, FaceKind::Interior) => {
                matrix.diag[f] += c;
                matrix.diag[fn_] += c;
                matrix.link[b][f] = c;
            }
            (FaceKind::Interior, FaceKind::Fixed { velocity, .. }) => {
                matrix.diag[f] += c;
                rhs[f] += c * velocity;
            }
            (FaceKind::Fixed { velocity, .. }, FaceKind::Interior) => {
                matrix.diag[fn_] += c;
                rhs[fn_] += c * velocity;
            }
            // Zero normal gradient at an outlet; nothing between fixed faces.
            _ => {}
        }
    }

    /// ∇·(ε u) per cell (1/s).
    pub(crate) fn divergence(&self, velocity: &[Vec<f64>; 3], fraction: &[f64]) -> Vec<f64> {
        let flux: Vec<Vec<f64>> = (0..self.grid.dimension)
            .map(|a| {
                let eps = self.face_values(a, fraction, true);
                eps.iter().zip(&velocity[a]).map(|(e, u)| e * u).collect()
            })
            .collect();
        self.face_divergence(&flux)
    }

    /// The solids' part of continuity per cell (1/s): ∇·(Φ v_s) with v_s the
    /// solids' velocity predicted for the end of the step on each face,
    /// v_s = (Φρ_p v/dt + F_s + K u*)/(Φρ_p/dt + K) (zero through every
    /// non-periodic boundary: particles do not cross walls, inlets or
    /// outlets); without particles on the grid, (ε_new − ε_old)/dt.
    #[allow(clippy::too_many_arguments)]
    fn solid_source(
        &self,
        fraction: &[f64],
        old_fraction: &[f64],
        face_eps: &[Vec<f64>],
        face_k: &[Vec<f64>],
        solids: Option<&FaceSolids>,
        predicted: &[Vec<f64>; 3],
        dt: f64,
    ) -> Vec<f64> {
        let Some(solids) = solids else {
            return fraction
                .iter()
                .zip(old_fraction)
                .map(|(new, old)| (new - old) / dt)
                .collect();
        };
        let g = &self.grid;
        let face_flux: Vec<Vec<f64>> = (0..g.dimension)
            .map(|a| {
                let shape = g.face_shape(a);
                (0..g.face_count(a))
                    .map(|f| {
                        let m = Grid::multi(&shape, f);
                        let mass = solids.mass[a][f];
                        if mass <= 0.0 || (!g.periodic(a) && (m[a] == 0 || m[a] == g.cells[a])) {
                            return 0.0;
                        }
                        let k = face_k[a][f];
                        let velocity = (solids.drive[a][f] + k * predicted[a][f]) / (mass / dt + k);
                        (1.0 - face_eps[a][f]) * velocity
                    })
                    .collect()
            })
            .collect();
        self.face_divergence(&face_flux)
    }

    /// (F(hi face) − F(lo face))/h_a per cell, for one component a.
    fn face_divergence_of(&self, a: usize, flux: &[f64]) -> Vec<f64> {
        let g = &self.grid;
        let shape = g.face_shape(a);
        (0..g.cell_count())
            .map(|c| {
                let m = Grid::multi(&g.cells, c);
                (flux[Grid::index(&shape, g.upper_face(m, a))] - flux[Grid::index(&shape, m)]) / g.spacing[a]
            })
            .collect()
    }

    /// Σ_a (F_a(hi face) − F_a(lo face))/h_a per cell.
    fn face_divergence(&self, flux: &[Vec<f64>]) -> Vec<f64> {
        let mut d = vec![0.0; self.grid.cell_count()];
        for (a, component) in flux.iter().enumerate() {
            d.iter_mut()
                .zip(self.face_divergence_of(a, component))
                .for_each(|(d, c)| *d += c);
        }
        d
    }

    /// How the melt and the mixture respond to a pressure increment, per face
    /// of each component: Δu = −r ∇δp and Δ(ε u + ε_s v_s) = −M ∇δp.
    ///
    /// Melt alone (no particle mass on the face): a = ερ/dt + K, r = ε/a,
    /// M = ε²/a. With the particles' mass on the face (Φρ_p, deposited), the
    /// solids are taken to respond over the fluid step as a continuum with
    /// inertia a_s = Φρ_p/dt + K, coupled to the melt by the same drag K:
    ///
    /// ```text
    /// a u − K v = … − ε ∇δp,   a_s v − K u = … − Φ ∇δp,   D = a a_s − K²
    /// r = (ε a_s + Φ K)/D,     M = (ε² a_s + 2 ε Φ K + Φ² a)/D
    /// ```
    ///
    /// so the pressure that keeps the mixture's flux divergence-free already
    /// accounts for the particles it will push (their inertia and their drag).
    /// Leaving the solids out (M = ε²/a) is the partitioned scheme's
    /// added-mass instability: with the solids' response lagged, a velocity
    /// disturbance is fed back amplified by ≈ Φ ρ_f/(ε ρ_p) at any dt — 1.2 in
    /// the injection benchmark's bed (Φ = 0.6, ρ_f/ρ_p = 0.8), which diverged
    /// within a few hundred DEM steps even with a fluid step every DEM step.
    fn pressure_response(
        &self,
        face_eps: &[Vec<f64>],
        face_k: &[Vec<f64>],
        solids: Option<&FaceSolids>,
        dt: f64,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let rho = self.properties.density;
        let dim = self.grid.dimension;
        let mut response = Vec::with_capacity(dim);
        let mut mobility = Vec::with_capacity(dim);
        for a in 0..dim {
            let shape = self.grid.face_shape(a);
            let (r, m): (Vec<f64>, Vec<f64>) = (0..face_eps[a].len())
                .map(|f| {
                    let (e, k) = (face_eps[a][f], face_k[a][f]);
                    let a_f = e * rho / dt + k;
                    let boundary = !self.grid.periodic(a) && {
                        let m = Grid::multi(&shape, f);
                        m[a] == 0 || m[a] == self.grid.cells[a]
                    };
                    // Particles cross no wall, inlet or outlet.
                    let solid_mass = match solids {
                        Some(s) if !boundary => s.mass[a][f],
                        _ => 0.0,
                    };
                    if solid_mass <= 0.0 {
                        return (e / a_f, e * e / a_f);
                    }
                    let phi = 1.0 - e;
                    let a_s = solid_mass / dt + k;
                    let d = a_f * a_s - k * k;
                    (
                        (e * a_s + phi * k) / d,
                        (e * e * a_s + 2.0 * e * phi * k + phi * phi * a_f) / d,
                    )
                })
                .unzip();
            response.push(r);
            mobility.push(m);
        }
        (response, mobility)
    }

    fn pressure_system(
        &self,
        predicted: &[Vec<f64>; 3],
        fraction: &[f64],
        solids: &[f64],
        mobility: &[Vec<f64>],
    ) -> (Stencil, Vec<f64>) {
        let g = &self.grid;
        let dim = g.dimension;
        let cshape = g.cells;
        let wrap = [0, 1, 2].map(|b| b < dim && g.periodic(b));
        let mut matrix = Stencil::new(cshape, dim, wrap);
        let divergence = self.divergence(predicted, fraction);
        let mut rhs: Vec<f64> = divergence.iter().zip(solids).map(|(d, s)| -(d + s)).collect();
        for c in 0..g.cell_count() {
            let m = Grid::multi(&cshape, c);
            for a in 0..dim {
                let shape = g.face_shape(a);
                let h2 = g.spacing[a] * g.spacing[a];
                let coefficient = |f: usize| mobility[a][f] / h2;
                // + face of the cell.
                let hi = g.upper_face(m, a);
                let fh = Grid::index(&shape, hi);
                match g.face_kind[a][fh] {
                    FaceKind::Interior => {
                        let k = coefficient(fh);
                        let mut other = m;
                        other[a] = hi[a] % g.cells[a];
                        let o = Grid::index(&cshape, other);
                        matrix.diag[c] += k;
                        matrix.diag[o] += k;
                        matrix.link[a][c] = k;
                    }
                    FaceKind::Outlet => matrix.diag[c] += 2.0 * coefficient(fh),
                    FaceKind::Fixed { .. } => {}
                }
                if m[a] == 0 && !g.periodic(a) {
                    let fl = Grid::index(&shape, m);
                    if g.face_kind[a][fl] == FaceKind::Outlet {
                        matrix.diag[c] += 2.0 * coefficient(fl);
                    }
                }
            }
        }
        if !g.has_outlet() {
            // Pure Neumann: make the right side compatible (zero sum) and pin
            // cell 0; the pinned system's solution solves the singular one.
            let mean = super::linsolve::sum(&rhs) / rhs.len() as f64;
            rhs.iter_mut().for_each(|r| *r -= mean);
            let d0 = matrix.diag[0];
            matrix.diag[0] += if d0 > 0.0 { d0 } else { 1.0 };
        }
        (matrix, rhs)
    }

    /// ∂δp/∂x_a on the faces of component a (interior and outlet faces; 0 on
    /// fixed faces).
    fn face_gradient(&self, a: usize, delta: &[f64]) -> Vec<f64> {
        let g = &self.grid;
        let shape = g.face_shape(a);
        (0..g.face_count(a))
            .map(|f| {
                let m = Grid::multi(&shape, f);
                match g.face_kind[a][f] {
                    FaceKind::Interior => {
                        let (lo, hi) = self.cells_beside_face(a, m);
                        let (lo, hi) = (lo.expect("interior face"), hi.expect("interior face"));
                        (delta[Grid::index(&g.cells, hi)] - delta[Grid::index(&g.cells, lo)]) / g.spacing[a]
                    }
                    FaceKind::Outlet => match self.cells_beside_face(a, m) {
                        // Outlet on the hi end: δp = 0 half a cell above the last centre.
                        (Some(c), None) => -delta[Grid::index(&g.cells, c)] / (0.5 * g.spacing[a]),
                        (None, Some(c)) => delta[Grid::index(&g.cells, c)] / (0.5 * g.spacing[a]),
                        _ => unreachable!("an outlet face is on the boundary"),
                    },
                    FaceKind::Fixed { .. } => 0.0,
                }
            })
            .collect()
    }

    /// Side kind helper for callers.
    pub fn side(&self, axis: usize, end: End) -> SideKind {
        self.grid.sides[axis][end as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::grid::Inlet;

    /// A 3D box fed through part of its floor, with a porous lower half:
    /// 24 × 24 × 20 cells, so the blocked parallel loops are used.
    fn injection_box() -> (FluidSolver, Vec<f64>, Interphase) {
        let mut sides = [[SideKind::Wall; 2]; 3];
        sides[1][1] = SideKind::Outlet;
        sides[2] = [SideKind::Periodic; 2];
        let inlet = Inlet {
            axis: 1,
            end: End::Lo,
            from: [0.03, 0.0, 0.0],
            to: [0.07, 0.0, 0.1],
            speed: 0.02,
        };
        let grid = Grid::new(3, [24, 24, 20], [0.0; 3], [0.1, 0.1, 0.08], sides, vec![inlet]).unwrap();
        let n = grid.cell_count();
        let fraction: Vec<f64> = (0..n)
            .map(|c| if Grid::multi(&grid.cells, c)[1] < 12 { 0.45 } else { 1.0 })
            .collect();
        let mut interphase = Interphase::none(&grid);
        for (c, k) in interphase.coefficient.iter_mut().enumerate() {
            if fraction[c] < 1.0 {
                *k = 5e5;
            }
        }
        let props = FluidProperties {
            density: 2650.0,
            viscosity: 0.2,
        };
        (
            FluidSolver::new(grid, props, SolverSettings::default()),
            fraction,
            interphase,
        )
    }

    #[test]
    fn a_fluid_step_is_the_same_bits_for_one_and_two_threads() {
        let (solver, fraction, interphase) = injection_box();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut state = FluidState::at_rest(&solver.grid, 1.0);
                for _ in 0..3 {
                    solver.step(&mut state, &fraction, &interphase, 1e-3).unwrap();
                }
                state
            })
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
    }

    #[test]
    fn mass_is_conserved_and_the_outlet_passes_the_inlet_flux() {
        // After a step, every cell satisfies ∂ε/∂t + ∇·(εu) = 0 to the
        // pressure solve's tolerance, and the outlet carries the injected
        // flux 0.04 m × 0.08 m × 0.02 m/s = 6.4e-5 m³/s.
        let (solver, fraction, interphase) = injection_box();
        let mut state = FluidState::at_rest(&solver.grid, 1.0);
        state.fluid_fraction = fraction.clone();
        // Scale of ∇·(εu): the inlet speed over a cell; the pressure solve's
        // relative residual 1e-8 leaves far less than 1e-6 of it.
        let scale = 0.02 / solver.grid.spacing[1];
        for _ in 0..2 {
            let report = solver.step(&mut state, &fraction, &interphase, 1e-3).unwrap();
            assert!(report.continuity_residual < 1e-6 * scale, "{report:?}");
        }
        let g = &solver.grid;
        let shape = g.face_shape(1);
        let area = g.spacing[0] * g.spacing[2];
        let mut out = 0.0;
        for k in 0..g.cells[2] {
            for i in 0..g.cells[0] {
                out += state.velocity[1][Grid::index(&shape, [i, g.cells[1], k])] * area;
            }
        }
        assert!((out - 6.4e-5).abs() < 1e-6 * 6.4e-5, "{out}");
        assert!((g.inlet_flux() - 6.4e-5).abs() < 1e-18);
    }

    #[test]
    fn a_stiff_bed_at_high_viscosity_stays_bounded() {
        // η = 1e4 Pa s, K = 1e12 (a bed at the packing limit in such a melt),
        // dt = 1e-3 s: ν dt/h² ≈ 10³ and K dt/ρ ≈ 10⁸ — explicit schemes
        // would blow up; the implicit step must stay finite and converge.
        let (mut solver, fraction, mut interphase) = injection_box();
        solver.properties.viscosity = 1e4;
        interphase
            .coefficient
            .iter_mut()
            .filter(|k| **k > 0.0)
            .for_each(|k| *k = 1e12);
        let mut state = FluidState::at_rest(&solver.grid, 1.0);
        state.fluid_fraction = fraction.clone();
        for _ in 0..3 {
            let r = solver.step(&mut state, &fraction, &interphase, 1e-3).unwrap();
            assert!(r.cfl < 1.0, "{r:?}");
        }
        let umax = state.velocity.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
        // Speeds stay of the order of the inlet's 0.02 m/s (×1/ε in the bed).
        assert!(umax < 0.2, "{umax}");
    }
}
