//! The melt's forces on the particles in a scene without a fluid grid:
//! buoyancy, drag and lubrication, with the integrators that keep them stable
//! when their relaxation times fall far below dt (physics.md §1–2).
//!
//! Only what the scene models is built: no `[fluid]` means no fluid work at
//! all, and lubrication off means no film search, no solve, and a contact-only
//! neighbour reach.
//!
//! * `fluid_forces.rs`: buoyancy and drag per particle (explicit, implicit,
//!   exponential);
//! * `films.rs`: the lubricated pairs and walls of a step and the linear
//!   operator F = −Bᵀ K B (v, ω) they define;
//! * `implicit.rs`: the pairwise implicit dashpots and the global
//!   conjugate-gradient solve of the lubrication resistance system;
//! * `approach.rs`: the contact-film rule: each film's approach overlap,
//!   and the film a contact traps;
//! * `stability.rs`: the explicit schemes' limits, checked before a run.

pub(crate) mod approach;
pub(crate) mod films;
pub(crate) mod fluid_forces;
pub(crate) mod implicit;
pub(crate) mod stability;

use rayon::prelude::*;

use crate::forces::drag::DragLaw;
use crate::forces::ForceBreakdown;
use crate::neighbors::NeighborList;
use crate::params::Params;
use crate::scene::Scene;
use crate::scene_melt::{DragIntegrator, Length, LubricationIntegrator};
use crate::state::{ContactHistory, ParticleState, Vec3};

/// The melt as the drag and buoyancy stages use it (no grid: uniform).
#[derive(Debug, Clone)]
pub(crate) struct FluidModel {
    pub density: f64,
    pub viscosity: f64,
    pub velocity: Vec3,
    pub fluid_fraction: f64,
    /// False only in lubrication-only experiments (`drag.enabled = false`).
    pub drag: bool,
    pub law: DragLaw,
    pub integrator: DragIntegrator,
}

/// Lubrication as the film stages use it.
#[derive(Debug, Clone)]
pub(crate) struct LubricationModel {
    pub viscosity: f64,
    pub min_gap: Length,
    pub cutoff: Length,
    /// α of the contact-film rule, h_c = α·max(δ_a, δ) (`approach.rs`).
    pub contact_film: Option<f64>,
    pub walls: bool,
    pub integrator: LubricationIntegrator,
    pub tolerance: f64,
    pub max_iterations: u32,
}

impl LubricationModel {
    /// h_min of a pair (m): relative to R1 + R2 (2R for a wall).
    #[inline]
    pub fn min_gap(&self, sum_of_radii: f64) -> f64 {
        self.min_gap.metres(sum_of_radii)
    }
    /// h_max of a pair (m): relative to the mean radius a (R for a wall).
    #[inline]
    pub fn cutoff(&self, mean_radius: f64) -> f64 {
        self.cutoff.metres(mean_radius)
    }
}

/// Counters of the last step's lubrication work (for summaries and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LubricationStats {
    /// Lubricated films (pairs and walls) in the last step.
    pub films: usize,
    /// Conjugate-gradient iterations of the last step (0 for other schemes).
    pub iterations: u32,
    /// Relative (preconditioned) residual the last solve reached.
    pub residual: f64,
    /// Steps whose solve stopped at max_iterations above the tolerance.
    pub unconverged_steps: u64,
}

/// What the melt stages need across steps.
#[derive(Debug, Clone, Default)]
pub(crate) struct Melt {
    pub fluid: Option<FluidModel>,
    pub lubrication: Option<LubricationModel>,
    pub work: films::FilmWork,
    /// Per particle: the drag's response to an extra force over the step,
    /// c_resp (kg/s), and the inertia the implicit lubrication sees,
    /// m_eff = m + c_resp·dt (drag-augmented).
    pub drag_response: Vec<f64>,
    pub effective_mass: Vec<f64>,
    /// The grid's melt at each particle in a coupled scene; empty for a
    /// uniform melt (see `fluid_forces`).
    pub local: Vec<crate::coupling::FluidAtParticle>,
    pub stats: LubricationStats,
    predicted_v: Vec<Vec3>,
    predicted_w: Vec<Vec3>,
    film_torque: Vec<Vec3>,
    cg: implicit::CgWork,
}

impl Melt {
    /// The melt model a scene asks for, with the explicit schemes' limits
    /// checked against dt (one sentence with the limit when refused).
    pub fn new(scene: &Scene, params: &Params, radius: &[f64]) -> Result<Melt, String> {
        let fluid = scene.fluid.as_ref().map(|f| {
            let drag = scene.drag.clone().unwrap_or_default();
            FluidModel {
                density: f.density,
                viscosity: f.viscosity,
                velocity: Vec3::from(f.velocity),
                // With a grid the drag sees the grid's ε_f; this is then the
                // densest the grid allows, for the explicit drag's stability check.
                fluid_fraction: match &f.grid {
                    Some(g) => 1.0 - g.packing_limit,
                    None => drag.fluid_fraction,
                },
                drag: drag.enabled,
                law: drag.law,
                integrator: drag.integrator,
            }
        });
        let lubrication = match (&scene.lubrication, &scene.fluid) {
            (Some(l), Some(f)) if l.enabled => Some(LubricationModel {
                viscosity: f.viscosity,
                min_gap: l.min_gap,
                cutoff: l.cutoff,
                contact_film: l.contact_film,
                walls: l.walls,
                integrator: l.integrator,
                tolerance: l.tolerance,
                max_iterations: l.max_iterations,
            }),
            _ => None,
        };
        let melt = Melt {
            fluid,
            lubrication,
            ..Default::default()
        };
        stability::check(&melt, params, radius)?;
        Ok(melt)
    }

    /// Surface gap out to which neighbour pairs must be kept (m): the largest
    /// lubrication cutoff, or 0 (contacts only).
    pub fn interaction_range(&self, max_radius: f64) -> f64 {
        match &self.lubrication {
            Some(l) => l.cutoff(max_radius),
            None => 0.0,
        }
    }

    /// Allocate the force kinds this melt models (the others stay empty).
    pub fn allocate(&self, forces: &mut crate::forces::ForceBreakdown, n: usize) {
        if let Some(f) = &self.fluid {
            forces.buoyancy = vec![Vec3::zeros(); n];
            if f.drag {
                forces.drag = vec![Vec3::zeros(); n];
            }
        }
        if self.lubrication.is_some() {
            forces.lubrication = vec![Vec3::zeros(); n];
        }
    }
}

/// The stages the step calls, in the model's order.
impl Melt {
    /// Buoyancy −V_p ∇p on every particle (−ρ_f V_p g in a uniform melt).
    pub fn buoyancy(&self, params: &Params, p: &ParticleState, forces: &mut ForceBreakdown) {
        if let Some(f) = &self.fluid {
            fluid_forces::buoyancy(params, f, &self.local, &p.radius, &mut forces.buoyancy);
        }
    }

    /// Each particle's drag coefficient c_k (kg/s) at its current slip, for
    /// the drag reaction deposited on the grid.
    pub fn drag_coefficients(&self, p: &ParticleState) -> Vec<f64> {
        match self.fluid.as_ref().filter(|f| f.drag) {
            Some(f) => (0..p.len())
                .into_par_iter()
                .map(|k| fluid_forces::drag_coefficient(f, &self.local, p, k))
                .collect(),
            None => vec![0.0; p.len()],
        }
    }

    /// True when the scene has drag.
    pub fn drag_modelled(&self) -> bool {
        matches!(&self.fluid, Some(f) if f.drag)
    }

    /// True when the lubrication forces are found before drag (explicit) and
    /// so count among the forces the drag update sees.
    fn explicit_lubrication(&self) -> bool {
        matches!(&self.lubrication, Some(l) if l.integrator == LubricationIntegrator::Explicit)
    }

    /// Find the films of the step (with a contact-film rule, record each
    /// film's approach overlap and give films in contact their trapped
    /// thickness); the explicit scheme also applies them now, at the
    /// start-of-step velocities.
    pub fn lubrication_films(
        &mut self,
        params: &Params,
        p: &ParticleState,
        neighbors: &NeighborList,
        contacts: &mut ContactHistory,
        forces: &mut ForceBreakdown,
    ) {
        let Some(l) = &self.lubrication else { return };
        self.work.find(params, l, p, neighbors);
        if let Some(ratio) = l.contact_film {
            approach::trap(params, l, ratio, p, neighbors, contacts, &mut self.work);
        }
        self.work.compact(p, neighbors);
        self.stats.films = self.work.films();
        self.stats.iterations = 0;
        forces.lubrication.iter_mut().for_each(|f| *f = Vec3::zeros());
        if self.explicit_lubrication() {
            self.film_torque.resize(p.len(), Vec3::zeros());
            self.work.forces(
                p,
                &p.velocity,
                &p.angular_velocity,
                &mut forces.lubrication,
                &mut self.film_torque,
            );
            for (t, extra) in forces.torque.iter_mut().zip(&self.film_torque) {
                *t += extra;
            }
        }
    }

    /// Drag on every particle, advanced by the scene's drag integrator under
    /// the forces found so far.
    pub fn drag(&mut self, params: &Params, p: &ParticleState, forces: &mut ForceBreakdown) {
        let Some(f) = self.fluid.as_ref().filter(|f| f.drag) else {
            return;
        };
        let n = p.len();
        self.drag_response.resize(n, 0.0);
        self.effective_mass.resize(n, 0.0);
        let ForceBreakdown {
            contact,
            lubrication,
            drag,
            buoyancy,
            gravity,
            ..
        } = forces;
        let explicit_films = self.explicit_lubrication();
        let lubrication = &*lubrication;
        let other = |k: usize| {
            let mut s = contact[k] + gravity[k] + buoyancy[k];
            if explicit_films {
                s += lubrication[k];
            }
            s
        };
        fluid_forces::drag(
            params,
            f,
            &self.local,
            p,
            &other,
            drag,
            &mut self.drag_response,
            &mut self.effective_mass,
        );
    }

    /// The implicit lubrication schemes: film forces at the end-of-step
    /// velocities; the drag is then corrected by its response to them, so the
    /// recorded forces stay what moves the particles.
    pub fn implicit_lubrication(
        &mut self,
        params: &Params,
        p: &ParticleState,
        neighbors: &NeighborList,
        forces: &mut ForceBreakdown,
    ) {
        let Some(l) = &self.lubrication else { return };
        if l.integrator == LubricationIntegrator::Explicit {
            return;
        }
        let n = p.len();
        let drag = self.drag_modelled();
        if !drag {
            self.effective_mass.clear();
            self.effective_mass.extend_from_slice(&params.mass);
        }
        {
            let f: &ForceBreakdown = forces;
            let total = |k: usize| f.total(k);
            implicit::predict(
                params,
                p,
                &total,
                &f.torque,
                &mut self.predicted_v,
                &mut self.predicted_w,
            );
        }
        let prediction = implicit::Prediction {
            velocity: &self.predicted_v,
            angular_velocity: &self.predicted_w,
            effective_mass: &self.effective_mass,
        };
        self.film_torque.resize(n, Vec3::zeros());
        match l.integrator {
            LubricationIntegrator::PairwiseImplicit => implicit::pairwise(
                params,
                p,
                neighbors,
                &mut self.work,
                &prediction,
                &mut forces.lubrication,
                &mut self.film_torque,
            ),
            LubricationIntegrator::ConjugateGradient => implicit::conjugate_gradient(
                params,
                l,
                p,
                &mut self.work,
                &mut self.cg,
                &prediction,
                &mut forces.lubrication,
                &mut self.film_torque,
                &mut self.stats,
            ),
            LubricationIntegrator::Explicit => unreachable!("handled above"),
        }
        for (t, extra) in forces.torque.iter_mut().zip(&self.film_torque) {
            *t += extra;
        }
        // The drag's response: v' − v_p = dt F_lub/m_eff, and drag changes by −c_resp (v' − v_p).
        if drag {
            let dt = params.dt;
            let (drag, lubrication) = (&mut forces.drag, &forces.lubrication);
            drag.par_iter_mut().enumerate().for_each(|(k, f)| {
                let c = self.drag_response[k];
                if c > 0.0 {
                    *f -= c * dt / self.effective_mass[k] * lubrication[k];
                }
            });
        }
    }
}
