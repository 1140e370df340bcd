//! A simulation: a scene built into a state, with what the step needs.

use std::sync::Arc;

use crate::counters::StageTimes;
use crate::forces::ForceBreakdown;
use crate::gap_extremes::GapExtremes;
use crate::melt::LubricationStats;
use crate::neighbors::{separation, NeighborList};
use crate::params::{Derived, Params};
use crate::scene::Scene;
use crate::state::{ContactHistory, State};
use crate::step::{wall_gaps, PairForce};

/// Initial overlaps beyond this fraction of the smaller diameter are refused.
pub const INITIAL_OVERLAP_TOLERANCE: f64 = 0.01;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene cannot run as given (one sentence: what, where, what is valid).
    #[error("{0}")]
    Scene(String),
    #[error("cannot read the initial state {path}: {message}")]
    InitialState { path: String, message: String },
    #[error("cannot start the worker threads: {0}")]
    Threads(String),
    /// The melt's solve failed during a step.
    #[error("at step {step}: {source}")]
    Fluid {
        step: u64,
        source: crate::fluid::FluidError,
    },
}

/// Energies of the particles (J).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energies {
    pub kinetic: f64,
    pub rotational: f64,
    /// m g·x relative to the origin (−Σ m g·x).
    pub gravitational: f64,
    /// ½ k_n δ² + ½ k_t |ξ_t|² over contacts.
    pub elastic: f64,
}

impl Energies {
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.gravitational + self.elastic
    }
}

/// One line of the per-step summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub max_overlap: f64,
    /// Smallest surface gap among candidate pairs (negative when overlapping).
    pub min_gap: f64,
    pub contacts: usize,
}

pub struct Simulation {
    pub(crate) scene: Scene,
    pub(crate) params: Params,
    pub(crate) derived: Derived,
    pub(crate) state: State,
    pub(crate) neighbors: NeighborList,
    pub(crate) forces: ForceBreakdown,
    pub(crate) pair_force: Vec<PairForce>,
    /// The particles packed for the pair loop (`bodies.rs`), refilled every step.
    pub(crate) bodies: Vec<crate::bodies::Body>,
    /// The pair and wall contacts of the last step and their smallest gap
    /// (largest overlap), as its contact stage counted them; `None` before
    /// the first step.
    pub(crate) contacts_touching: Option<GapExtremes>,
    pub(crate) pool: Arc<rayon::ThreadPool>,
    pub(crate) times: StageTimes,
    /// Buoyancy, drag and lubrication: only what the scene models.
    pub(crate) melt: crate::melt::Melt,
    /// The melt on a grid, two-way coupled; `None` without `[fluid.grid]`.
    pub(crate) coupling: Option<crate::coupling::FluidCoupling>,
    /// Preparation-only viscous damping (1/s); zero in a run.
    pub(crate) damping_rate: f64,
}

/// The cores this machine offers (1 if it cannot tell).
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Worker threads for a requested count: 0 means all cores, and more than
/// the machine's cores is capped at them (extra threads only contend for
/// the same cores; the result is the same for any count).
pub fn worker_threads(requested: usize) -> usize {
    let cores = available_cores();
    if requested == 0 {
        cores
    } else {
        requested.min(cores)
    }
}

impl Simulation {
    /// Build the initial state of a scene: read its prepared state file, or
    /// place its regions and, if asked, settle them into a bed.
    pub fn new(scene: &Scene) -> Result<Simulation, SimError> {
        // Refused before anything is allocated, rather than aborted on a
        // failed allocation.
        crate::budget::check_memory(scene).map_err(SimError::Scene)?;
        let state = match &scene.initial.state {
            Some(path) => load_state(path)?,
            None => {
                let particles = crate::packing::place_particles(scene).map_err(SimError::Scene)?;
                let n = particles.len();
                let placed = State {
                    step: 0,
                    time: 0.0,
                    particles,
                    contacts: ContactHistory::empty(n),
                    fluid: None,
                };
                check_placement(scene, &placed)?;
                match &scene.initial.prepare {
                    Some(prepare) => crate::prepare::settle(scene, prepare, placed)?.0,
                    None => placed,
                }
            }
        };
        Simulation::from_state(scene, state)
    }

    /// Build a simulation that continues from `state` (a checkpoint or a
    /// prepared bed) under `scene`.
    pub fn from_state(scene: &Scene, mut state: State) -> Result<Simulation, SimError> {
        if let Some(k) = state
            .particles
            .species
            .iter()
            .find(|&&s| s as usize >= scene.species.len())
        {
            return Err(SimError::Scene(format!(
                "the initial state uses species index {k}, but the scene defines only {} species",
                scene.species.len()
            )));
        }
        let (params, derived) = Params::new(scene, &state.particles).map_err(SimError::Scene)?;
        let coupling = coupled_melt(scene, &params, &derived, &mut state)?;
        let threads = worker_threads(scene.numerics.threads);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| SimError::Threads(e.to_string()))?;
        let n = state.len();
        let melt = crate::melt::Melt::new(scene, &params, &state.particles.radius).map_err(SimError::Scene)?;
        let mut forces = ForceBreakdown::new(n);
        melt.allocate(&mut forces, n);
        let sim = Simulation {
            scene: scene.clone(),
            neighbors: NeighborList::new(melt.interaction_range(params.max_radius), &params),
            melt,
            coupling,
            params,
            derived,
            forces,
            pair_force: Vec::new(),
            bodies: Vec::new(),
            contacts_touching: None,
            pool: Arc::new(pool),
            times: StageTimes::default(),
            damping_rate: 0.0,
            state,
        };
        if sim.state.contacts.wall_spring.len() != n {
            return Err(SimError::Scene(
                "the initial state's contact history does not match its particles".into(),
            ));
        }
        Ok(sim)
    }

    /// The grid side of a coupled run (plan, last fluid step), if any.
    pub fn fluid_coupling(&self) -> Option<&crate::coupling::FluidCoupling> {
        self.coupling.as_ref()
    }
    /// The melt as each particle saw it in the last step (u_f, ε_f, ∇p),
    /// interpolated from the grid; empty without a fluid grid.
    pub fn fluid_at_particles(&self) -> &[crate::coupling::FluidAtParticle] {
        &self.melt.local
    }

    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    pub fn derived(&self) -> &Derived {
        &self.derived
    }
    /// The forces applied in the last step, by kind.
    pub fn forces(&self) -> &ForceBreakdown {
        &self.forces
    }
    pub fn stage_times(&self) -> &StageTimes {
        &self.times
    }
    pub fn dt(&self) -> f64 {
        self.params.dt
    }
    pub fn masses(&self) -> &[f64] {
        &self.params.mass
    }
    /// Film count and solver figures of the last step's lubrication.
    pub fn lubrication_stats(&self) -> LubricationStats {
        self.melt.stats
    }

    /// Energies of the current state, summed serially in particle order.
    pub fn energies(&self) -> Energies {
        let p = &self.state.particles;
        let prm = &self.params;
        let mut e = Energies::default();
        for k in 0..p.len() {
            let m = prm.mass[k];
            e.kinetic += 0.5 * m * p.velocity[k].norm_squared();
            if prm.inv_inertia[k] > 0.0 {
                e.rotational += 0.5 / prm.inv_inertia[k] * p.angular_velocity[k].norm_squared();
            }
            e.gravitational -= m * prm.gravity.dot(&p.position[k]);
        }
        let c = &self.state.contacts;
        for (index, pair) in c.pairs.iter().enumerate() {
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let overlap = p.radius[i] + p.radius[j] - separation(prm, &p.position[i], &p.position[j]).norm();
            if overlap > 0.0 {
                let law = &prm.particle_law;
                e.elastic += 0.5 * law.kn * overlap * overlap + 0.5 * law.kt * c.pair_spring[index].norm_squared();
            }
        }
        for k in 0..p.len() {
            for (slot, (_, gap)) in wall_gaps(prm, &p.position[k], p.radius[k]).into_iter().enumerate() {
                if prm.wall_active[slot] && gap < 0.0 {
                    let law = &prm.wall_law;
                    e.elastic += 0.5 * law.kn * gap * gap + 0.5 * law.kt * c.wall_spring[k][slot].norm_squared();
                }
            }
        }
        e
    }

    /// Translational and rotational kinetic energy (J), summed serially in
    /// particle order: the same bits as [`Simulation::energies`]' terms.
    pub fn kinetic_energies(&self) -> (f64, f64) {
        let p = &self.state.particles;
        let prm = &self.params;
        let (mut kinetic, mut rotational) = (0.0, 0.0);
        for k in 0..p.len() {
            kinetic += 0.5 * prm.mass[k] * p.velocity[k].norm_squared();
            if prm.inv_inertia[k] > 0.0 {
                rotational += 0.5 / prm.inv_inertia[k] * p.angular_velocity[k].norm_squared();
            }
        }
        (kinetic, rotational)
    }

    /// The state hash, its subtrees hashed on the simulation's workers.
    pub fn state_hash(&self) -> crate::state::StateHash {
        self.pool.install(|| self.state.hash())
    }

    /// Run `work` on the simulation's workers: what it parallelises (the
    /// state hash, the summary) shares one hand-over to the pool, instead of
    /// waking the workers once per part.
    pub fn on_workers<R: Send>(&self, work: impl FnOnce() -> R + Send) -> R {
        self.pool.install(work)
    }

    /// Overlaps and gaps as seen by the last step: the smallest gap among
    /// candidate pairs and active walls, the largest overlap (0 when nothing
    /// touches), and the contacts. When something touches, the step's
    /// contact stage has counted them (at the positions it saw); when
    /// nothing does, or before the first step, the gaps are measured again
    /// over the last pair forces and the walls at the current positions.
    pub fn summary(&self) -> Summary {
        let extremes = match self.contacts_touching {
            Some(touching) if touching.contacts > 0 => touching,
            _ => self.pool.install(|| self.gaps_of_state()),
        };
        Summary {
            max_overlap: if extremes.min_gap < 0.0 { -extremes.min_gap } else { 0.0 },
            min_gap: extremes.min_gap,
            contacts: extremes.contacts,
        }
    }

    /// The smallest gap and the contacts over the pair forces of the last
    /// step and the active walls at the current positions. Minima and counts
    /// are exact in any order, so the work is split over the workers.
    fn gaps_of_state(&self) -> GapExtremes {
        use rayon::prelude::*;
        /// Items per parallel task.
        const CHUNK: usize = 4096;
        let (pair_gap, pair_contacts) = {
            self.pair_force
                .par_chunks(CHUNK)
                .map(|chunk| {
                    chunk.iter().fold((f64::INFINITY, 0usize), |(gap, n), pf| {
                        (gap.min(pf.gap), n + pf.active() as usize)
                    })
                })
                .reduce(|| (f64::INFINITY, 0), |a, b| (a.0.min(b.0), a.1 + b.1))
        };
        let prm = &self.params;
        let p = &self.state.particles;
        let (wall_gap, wall_contacts) = if !prm.wall_active.iter().any(|&a| a) {
            (f64::INFINITY, 0)
        } else {
            {
                p.position
                    .par_chunks(CHUNK)
                    .zip(p.radius.par_chunks(CHUNK))
                    .map(|(xs, rs)| {
                        let mut gap = f64::INFINITY;
                        let mut n = 0usize;
                        for (x, &r) in xs.iter().zip(rs) {
                            for axis in 0..3 {
                                // As in `wall_gaps`: lo face, then hi face.
                                let faces = [x[axis] - prm.lo[axis] - r, prm.hi[axis] - x[axis] - r];
                                for (side, g) in faces.into_iter().enumerate() {
                                    if prm.wall_active[2 * axis + side] {
                                        gap = gap.min(g);
                                        n += (g < 0.0) as usize;
                                    }
                                }
                            }
                        }
                        (gap, n)
                    })
                    .reduce(|| (f64::INFINITY, 0), |a, b| (a.0.min(b.0), a.1 + b.1))
            }
        };
        GapExtremes {
            min_gap: pair_gap.min(wall_gap),
            contacts: pair_contacts + wall_contacts,
        }
    }
}

/// The coupling of a scene with `[fluid.grid]`: its plan (refusing a fluid dt
/// that cannot work), and the melt's fields in the state — at rest around the
/// particles for a fresh run, or the checkpoint's, which must fit the grid.
fn coupled_melt(
    scene: &Scene,
    params: &Params,
    derived: &Derived,
    state: &mut State,
) -> Result<Option<crate::coupling::FluidCoupling>, SimError> {
    let plan = crate::fluid::plan(scene, derived.dt, derived.max_diameter).map_err(SimError::Scene)?;
    let Some(plan) = plan else {
        if state.fluid.is_some() {
            return Err(SimError::Scene(
                "the initial state carries fluid-grid fields, but the scene has no [fluid.grid]; add the grid it was \
                 run with or start from a state without a melt"
                    .into(),
            ));
        }
        return Ok(None);
    };
    let grid = &plan.solver.grid;
    let fluid = state.fluid.get_or_insert_with(|| {
        crate::coupling::initial_fluid_state(&plan, &state.particles.position, &state.particles.radius)
    });
    let fits = (0..3).all(|a| fluid.velocity[a].len() == if a < grid.dimension { grid.face_count(a) } else { 0 })
        && fluid.pressure.len() == grid.cell_count()
        && fluid.fluid_fraction.len() == grid.cell_count();
    if !fits {
        return Err(SimError::Scene(format!(
            "the initial state's fluid fields do not fit fluid.grid.cells = {:?}; use the grid the state was run with",
            grid.cells
        )));
    }
    Ok(Some(crate::coupling::FluidCoupling::new(plan, params.gravity, fluid)))
}

fn load_state(path: &std::path::Path) -> Result<State, SimError> {
    let err = |message: String| SimError::InitialState {
        path: path.display().to_string(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let state = State::from_bytes(&bytes).ok_or_else(|| err("it is not a mush state file (mush-state-v1)".into()))?;
    Ok(state)
}

/// Particles must start inside the box and must not overlap beyond the tolerance.
fn check_placement(scene: &Scene, state: &State) -> Result<(), SimError> {
    let p = &state.particles;
    let d = &scene.domain;
    for k in 0..p.len() {
        let x = p.position[k];
        let r = p.radius[k];
        for axis in 0..3 {
            if d.dimension == 2 && axis == 2 {
                continue;
            }
            let periodic = d.boundaries[axis] == crate::scene::Boundary::Periodic;
            let (lo, hi) = if periodic {
                (d.lo[axis], d.hi[axis])
            } else {
                (d.lo[axis] + r, d.hi[axis] - r)
            };
            let slack = if periodic {
                0.0
            } else {
                INITIAL_OVERLAP_TOLERANCE * 2.0 * r
            };
            if x[axis] < lo - slack || x[axis] > hi + slack {
                return Err(SimError::Scene(format!(
                    "particle {} at ({:.4e}, {:.4e}, {:.4e}) m with radius {:.3e} m lies outside the domain along {}; the box is [{}, {}]",
                    p.id[k], x.x, x.y, x.z, r, ["x", "y", "z"][axis], d.lo[axis], d.hi[axis]
                )));
            }
        }
    }
    // Pair overlaps, from a contact-range neighbour list.
    let (params, _) = Params::new(scene, p).map_err(SimError::Scene)?;
    let mut list = NeighborList::new(0.0, &params);
    list.build(&params, &p.position, &p.radius);
    for pair in &list.pairs {
        let (i, j) = (pair[0] as usize, pair[1] as usize);
        let overlap = p.radius[i] + p.radius[j] - separation(&params, &p.position[i], &p.position[j]).norm();
        let allowed = INITIAL_OVERLAP_TOLERANCE * 2.0 * p.radius[i].min(p.radius[j]);
        if overlap > allowed {
            return Err(SimError::Scene(format!(
                "particles {} and {} overlap by {:.3e} m at the start, more than {:.0}% of the smaller diameter ({:.3e} m); space them further apart",
                p.id[i], p.id[j], overlap, INITIAL_OVERLAP_TOLERANCE * 100.0, allowed
            )));
        }
    }
    Ok(())
}
