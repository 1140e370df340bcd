//! THE STEP, in the order of the model:
//! the melt on the grid (a fluid step every k DEM steps with the particles
//! frozen, then its fields at the particles) → neighbours → contact (pairs,
//! then walls) → body forces → buoyancy → lubrication films → drag →
//! implicit lubrication → integrate.
//! Melt stages do nothing (and cost nothing) when the scene has no melt, no
//! grid or no lubrication.
//!
//! Pair forces are computed once per pair, in parallel, each into its own
//! slot; every particle then *gathers* its pairs in increasing partner order.
//! No atomics and no float reductions that depend on how rayon splits work,
//! so the result is the same bits for any number of threads.

use rayon::prelude::*;

use crate::bodies::Body;
use crate::counters::timed;
use crate::forces::contact::{spring_dashpot, spring_dashpot_damped, ContactGeometry};
use crate::gap_extremes::GapExtremes;
use crate::neighbors::separation;
use crate::params::Params;
use crate::simulation::{SimError, Simulation};
use crate::state::{ContactHistory, ParticleState, Vec3, WALL_SLOTS};

/// One pair's contribution, computed once and gathered by both particles.
///
/// A pair that does not touch holds its gap and zero vectors, which the
/// gather adds and subtracts like any pair, without a branch: that gives the
/// bits of skipping it. In round-to-nearest, x + y and x − y are −0 only
/// when x is −0 (an exact zero x + (−x) is +0), so a particle's sums, which
/// start at +0, never hold −0; and for any x ≠ −0, x + (±0) = x − (±0) = x.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairForce {
    /// Force on i (j gets the opposite), N.
    pub force_on_i: Vec3,
    pub torque_on_i: Vec3,
    pub torque_on_j: Vec3,
    /// Surface gap h = |x_j − x_i| − R_i − R_j (negative: overlap), m.
    pub gap: f64,
}

impl Default for PairForce {
    fn default() -> Self {
        PairForce::apart(f64::INFINITY)
    }
}

impl PairForce {
    /// A pair at `gap` that does not touch.
    #[inline(always)]
    pub fn apart(gap: f64) -> PairForce {
        PairForce {
            force_on_i: Vec3::zeros(),
            torque_on_i: Vec3::zeros(),
            torque_on_j: Vec3::zeros(),
            gap,
        }
    }

    /// False when no force acts (the gap is not negative): the pair is
    /// skipped in the gather, so candidates that do not touch leave no
    /// trace in the sums.
    #[inline]
    pub fn active(&self) -> bool {
        !(self.gap >= 0.0)
    }
}

impl Simulation {
    /// Advance one fixed step.
    ///
    /// # Panics
    /// When the melt's solve fails in a scene with a fluid grid (a scene
    /// without one cannot fail); runs use [`Simulation::try_step`].
    pub fn step(&mut self) {
        if let Err(e) = self.try_step() {
            panic!("{e}");
        }
    }

    /// Advance one fixed step; a fluid solve that does not converge stops the
    /// run before the particles move, leaving the state as it was.
    pub fn try_step(&mut self) -> Result<(), SimError> {
        let pool = std::sync::Arc::clone(&self.pool);
        pool.install(|| self.advance())
    }

    fn advance(&mut self) -> Result<(), SimError> {
        self.melt_on_grid()?;
        let params = &self.params;
        let state = &mut self.state;
        let times = &mut self.times;

        timed(&mut times.neighbors, || {
            if self.neighbors.is_stale(params, &state.particles.position) {
                self.neighbors
                    .build(params, &state.particles.position, &state.particles.radius);
                state.contacts = state.contacts.realigned(self.neighbors.pairs.clone());
                times.neighbor_rebuilds += 1;
            }
        });

        let melt = &mut self.melt;
        if self.coupling.is_none() && melt.fluid.is_none() && melt.lubrication.is_none() {
            self.contacts_touching = Some(timed(&mut times.contact, || {
                let pairs = pair_contacts(
                    params,
                    &state.particles,
                    &mut state.contacts,
                    &mut self.pair_force,
                    &mut self.bodies,
                );
                let walls = gather_and_integrate(
                    params,
                    &mut state.particles,
                    &mut state.contacts.wall_spring,
                    &self.neighbors,
                    &self.pair_force,
                    &mut self.forces,
                    self.damping_rate,
                );
                pairs.merge(walls)
            }));
            state.step += 1;
            state.time = state.step as f64 * params.dt;
            times.steps += 1;
            return Ok(());
        }

        self.contacts_touching = Some(timed(&mut times.contact, || {
            let pairs = pair_contacts(
                params,
                &state.particles,
                &mut state.contacts,
                &mut self.pair_force,
                &mut self.bodies,
            );
            let walls = gather_contacts(
                params,
                &state.particles,
                &mut state.contacts.wall_spring,
                &self.neighbors,
                &self.pair_force,
                &mut self.forces.contact,
                &mut self.forces.torque,
            );
            pairs.merge(walls)
        }));

        timed(&mut times.body_forces, || {
            let g = params.gravity;
            self.forces
                .gravity
                .par_iter_mut()
                .zip(&params.mass)
                .for_each(|(f, m)| *f = g * *m);
        });

        if melt.fluid.is_some() {
            timed(&mut times.buoyancy, || {
                melt.buoyancy(params, &state.particles, &mut self.forces)
            });
        }
        if melt.lubrication.is_some() {
            timed(&mut times.lubrication, || {
                melt.lubrication_films(
                    params,
                    &state.particles,
                    &self.neighbors,
                    &mut state.contacts,
                    &mut self.forces,
                )
            });
        }
        if melt.drag_modelled() {
            timed(&mut times.drag, || {
                melt.drag(params, &state.particles, &mut self.forces)
            });
        }
        if melt.lubrication.is_some() {
            timed(&mut times.lubrication, || {
                melt.implicit_lubrication(params, &state.particles, &self.neighbors, &mut self.forces)
            });
        }

        timed(&mut times.integrate, || {
            let forces = &self.forces;
            crate::integrate::symplectic_euler(
                params,
                &mut state.particles,
                |k| forces.total(k),
                &forces.torque,
                self.damping_rate,
            );
        });

        state.step += 1;
        state.time = state.step as f64 * params.dt;
        times.steps += 1;
        Ok(())
    }

    /// The melt on the grid, in a coupled scene: a fluid step every k DEM
    /// steps (particles frozen, the melt's fields replaced only if it
    /// converged), then the frozen fields sampled at every particle.
    fn melt_on_grid(&mut self) -> Result<(), SimError> {
        if let Some(coupling) = &mut self.coupling {
            let state = &mut self.state;
            let melt = &mut self.melt;
            timed(&mut self.times.fluid, || {
                let fluid = state.fluid.as_mut().expect("a coupled state carries the melt's fields");
                let p = &state.particles;
                if coupling.is_fluid_step(state.step) {
                    let drag = melt.drag_coefficients(p);
                    let bonds = particle_bonds(
                        &self.params,
                        p,
                        &self.neighbors,
                        &self.pair_force,
                        melt.lubrication.as_ref(),
                        coupling.plan.dt,
                    );
                    let forces = &self.forces;
                    let other: Vec<Vec3> = (0..p.len())
                        .map(|k| forces.total(k) - forces.drag.get(k).copied().unwrap_or_else(Vec3::zeros))
                        .collect();
                    let side = crate::coupling::ParticleSide {
                        position: &p.position,
                        radius: &p.radius,
                        mass: &self.params.mass,
                        velocity: &p.velocity,
                        drag_coefficient: &drag,
                        other_force: &other,
                        bonds: &bonds,
                    };
                    let mut trial = fluid.clone();
                    coupling.advance(&mut trial, &side).map_err(|source| SimError::Fluid {
                        step: state.step,
                        source,
                    })?;
                    *fluid = trial;
                }
                coupling.sample_into(fluid, &p.position, &mut melt.local);
                Ok(())
            })?;
        }
        Ok(())
    }
}

/// The films and contacts of the last step as bonds of the particle phase
/// (`coupling::Bond`), for the melt's step: a film's larger resistance
/// coefficient (normal or tangential, the law's raw value at h_eff), plus for
/// a contact its dashpot η_n and its spring k_n over the fluid step
/// (a spring displaced at a steady rate for a fluid step resists like a
/// dashpot k_n dt_f). A wall bond sits at the particle, its lever the
/// distance to the particle's mirror image.
fn particle_bonds(
    params: &Params,
    p: &ParticleState,
    neighbors: &crate::neighbors::NeighborList,
    pairs: &[PairForce],
    lubrication: Option<&crate::melt::LubricationModel>,
    fluid_dt: f64,
) -> Vec<crate::coupling::Bond> {
    use crate::forces::lubrication::{effective_gap, resistance};
    let film = |gap: f64, reduced_radius: f64, mean_radius: f64, sum_of_radii: f64| -> f64 {
        match lubrication {
            Some(l) if gap < l.cutoff(mean_radius) => {
                let c = resistance(
                    l.viscosity,
                    reduced_radius,
                    mean_radius,
                    effective_gap(gap, l.min_gap(sum_of_radii)),
                );
                c.normal.max(c.tangential)
            }
            _ => 0.0,
        }
    };
    let contact = |law: &crate::params::ContactLaw, gap: f64, reduced_mass: f64| -> f64 {
        if gap < 0.0 {
            law.normal_damping(reduced_mass) + law.kn * fluid_dt
        } else {
            0.0
        }
    };
    let mut bonds = Vec::new();
    for (index, pf) in pairs.iter().enumerate() {
        let (i, j) = (neighbors.pairs[index][0] as usize, neighbors.pairs[index][1] as usize);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let (mi, mj) = (params.mass[i], params.mass[j]);
        let c = film(pf.gap, ri * rj / (ri + rj), 0.5 * (ri + rj), ri + rj)
            + contact(&params.particle_law, pf.gap, mi * mj / (mi + mj));
        if c > 0.0 {
            let r = ri + rj + pf.gap;
            bonds.push(crate::coupling::Bond {
                ends: [p.position[i], p.position[j]],
                resistance: c * r * r,
            });
        }
    }
    if pairs.is_empty() {
        return bonds;
    }
    let wall_films = lubrication.is_some_and(|l| l.walls);
    for k in 0..p.len() {
        let r = p.radius[k];
        for (slot, (_, gap)) in wall_gaps(params, &p.position[k], r).into_iter().enumerate() {
            if !params.wall_active[slot] {
                continue;
            }
            let mut c = contact(&params.wall_law, gap, params.mass[k]);
            if wall_films {
                c += film(gap, r, r, 2.0 * r);
            }
            if c > 0.0 {
                let lever = 2.0 * (r + gap);
                bonds.push(crate::coupling::Bond {
                    ends: [p.position[k]; 2],
                    resistance: c * lever * lever,
                });
            }
        }
    }
    bonds
}

/// Pairs per parallel task. A pair's arithmetic does not depend on the
/// split, so neither do the bits.
const PAIR_CHUNK: usize = 1024;
/// Particles per parallel task of the gather.
const PARTICLE_CHUNK: usize = 512;

/// Candidate pairs per block of the two-pass pair loop (its list of touching
/// pairs stays in L1).
const PAIR_BLOCK: usize = 128;

/// A touching candidate of a block: its place in the block, its separation
/// x_j − x_i and the length of it, and its spring as the step found it.
#[derive(Debug, Clone, Copy, Default)]
struct Touching {
    at: usize,
    d: Vec3,
    distance: f64,
    spring: Vec3,
}

/// Spring–dashpot for every candidate pair, each into its own slot.
///
/// Block by block in two passes: every candidate's gap (its slot's `gap`),
/// listing the touching ones with their springs and zeroing every spring,
/// without a branch on contact — a bed's touching and non-touching
/// candidates alternate at random, which no branch predictor can follow —
/// then the spring–dashpot for the listed ones, which puts their springs
/// back. Returns the pairs in contact and their smallest gap.
fn pair_contacts(
    params: &Params,
    p: &ParticleState,
    contacts: &mut ContactHistory,
    out: &mut Vec<PairForce>,
    bodies: &mut Vec<Body>,
) -> GapExtremes {
    crate::bodies::pack(p, &params.mass, bodies);
    let bodies = &bodies[..];
    out.resize(contacts.pairs.len(), PairForce::default());
    let dt = params.dt;
    let law = &params.particle_law;
    let periodic = params.periodic.iter().any(|&a| a);
    out.par_chunks_mut(PAIR_CHUNK)
        .zip(contacts.pair_spring.par_chunks_mut(PAIR_CHUNK))
        .zip(contacts.pairs.par_chunks(PAIR_CHUNK))
        .map(|((slots, springs), pairs)| {
            let mut in_contact = GapExtremes::NONE;
            // m* and η_n of the last two masses seen: a bed of one species
            // computes them once per task.
            let mut masses = (f64::NAN, f64::NAN);
            let (mut reduced_mass, mut eta_n) = (0.0, 0.0);
            let mut touching = [Touching::default(); PAIR_BLOCK];
            let blocks = slots
                .chunks_mut(PAIR_BLOCK)
                .zip(springs.chunks_mut(PAIR_BLOCK))
                .zip(pairs.chunks(PAIR_BLOCK));
            for ((slots, springs), pairs) in blocks {
                let mut n = 0;
                for (at, ((slot, spring), pair)) in slots.iter_mut().zip(springs.iter_mut()).zip(pairs).enumerate() {
                    let (bi, bj) = (&bodies[pair[0] as usize], &bodies[pair[1] as usize]);
                    let d = if periodic {
                        separation(params, &bi.x, &bj.x)
                    } else {
                        bj.x - bi.x
                    };
                    let distance = d.norm();
                    let gap = distance - bi.r - bj.r;
                    *slot = PairForce::apart(gap);
                    // n ≤ at < PAIR_BLOCK (a power of two): the mask only spares a bounds check.
                    touching[n & (PAIR_BLOCK - 1)] = Touching {
                        at,
                        d,
                        distance,
                        spring: *spring,
                    };
                    *spring = Vec3::zeros();
                    n += !(gap >= 0.0) as usize;
                }
                for t in &touching[..n] {
                    let pair = pairs[t.at];
                    let (bi, bj) = (&bodies[pair[0] as usize], &bodies[pair[1] as usize]);
                    let normal = t.d / t.distance;
                    if (bi.m, bj.m) != masses {
                        masses = (bi.m, bj.m);
                        reduced_mass = bi.m * bj.m / (bi.m + bj.m);
                        eta_n = law.normal_damping(reduced_mass);
                    }
                    let slot = &mut slots[t.at];
                    in_contact = in_contact.with(slot.gap, true);
                    let g = ContactGeometry {
                        overlap: -slot.gap,
                        normal,
                        // Surface velocity of i relative to j at the contact point.
                        relative_velocity: bi.v - bj.v + (bi.r * bi.w + bj.r * bj.w).cross(&normal),
                        reduced_mass,
                    };
                    let mut spring = t.spring;
                    let f = spring_dashpot_damped(law, &g, eta_n, &mut spring, dt);
                    springs[t.at] = spring;
                    let lever_i = bi.r * normal;
                    let lever_j = bj.r * normal;
                    slot.force_on_i = f.normal + f.tangential;
                    slot.torque_on_i = lever_i.cross(&f.tangential);
                    // j feels −F_t at −R_j n: (−R_j n) × (−F_t) = R_j n × F_t.
                    slot.torque_on_j = lever_j.cross(&f.tangential);
                }
            }
            in_contact
        })
        .reduce(|| GapExtremes::NONE, GapExtremes::merge)
}

/// The walls as (slot, outward normal from the particle to the wall, gap).
#[inline]
pub(crate) fn wall_gaps(params: &Params, x: &Vec3, radius: f64) -> [(Vec3, f64); WALL_SLOTS] {
    let mut out = [(Vec3::zeros(), f64::INFINITY); WALL_SLOTS];
    for axis in 0..3 {
        let mut e = Vec3::zeros();
        e[axis] = 1.0;
        out[2 * axis] = (-e, x[axis] - params.lo[axis] - radius);
        out[2 * axis + 1] = (e, params.hi[axis] - x[axis] - radius);
    }
    out
}

/// One particle as the gather sees it: its own state and wall springs.
struct Own<'a> {
    k: usize,
    x: Vec3,
    v: Vec3,
    w: Vec3,
    r: f64,
    springs: &'a mut [Vec3; WALL_SLOTS],
}

/// Particle k's contact force and torque: its pairs in partner order (those
/// below it, then its own row), then its walls; and its touching walls with
/// their smallest gap (the pairs are counted by the pair loop).
#[inline(always)]
fn particle_contacts(
    params: &Params,
    neighbors: &crate::neighbors::NeighborList,
    pairs: &[PairForce],
    own: Own<'_>,
) -> (Vec3, Vec3, GapExtremes) {
    let mut touching = GapExtremes::NONE;
    let mut fk = Vec3::zeros();
    let mut tk = Vec3::zeros();
    let (lower, row) = neighbors.split_incident(own.k);
    // A pair that does not touch adds zeros, which leave the sums as they
    // were (`PairForce`).
    for &index in lower {
        let pf = &pairs[index as usize];
        fk -= pf.force_on_i;
        tk += pf.torque_on_j;
    }
    for pf in &pairs[row] {
        fk += pf.force_on_i;
        tk += pf.torque_on_i;
    }
    let r = own.r;
    // Lo face, then hi face, per axis (the slot order).
    let mut gaps = [0.0; WALL_SLOTS];
    for axis in 0..3 {
        gaps[2 * axis] = own.x[axis] - params.lo[axis] - r;
        gaps[2 * axis + 1] = params.hi[axis] - own.x[axis] - r;
    }
    let mut near_wall = false;
    for slot in 0..WALL_SLOTS {
        near_wall |= params.wall_active[slot] & !(gaps[slot] >= 0.0);
    }
    if !near_wall {
        // The common case: no wall touches, every active wall's spring is zero.
        for slot in 0..WALL_SLOTS {
            if params.wall_active[slot] {
                own.springs[slot] = Vec3::zeros();
            }
        }
        return (fk, tk, touching);
    }
    let law = &params.wall_law;
    for axis in 0..3 {
        for side in 0..2 {
            let slot = 2 * axis + side;
            if !params.wall_active[slot] {
                continue;
            }
            let gap = gaps[slot];
            if gap >= 0.0 {
                own.springs[slot] = Vec3::zeros();
                continue;
            }
            touching = touching.with(gap, true);
            let mut e = Vec3::zeros();
            e[axis] = 1.0;
            let normal = if side == 0 { -e } else { e };
            let relative_velocity = own.v + (r * own.w).cross(&normal);
            let g = ContactGeometry {
                overlap: -gap,
                normal,
                relative_velocity,
                reduced_mass: params.mass[own.k],
            };
            let c = spring_dashpot(law, &g, &mut own.springs[slot], params.dt);
            fk += c.normal + c.tangential;
            tk += (r * normal).cross(&c.tangential);
        }
    }
    (fk, tk, touching)
}

/// Sum, per particle, its pair forces in partner order, then its walls;
/// returns the wall contacts and their smallest gap.
#[allow(clippy::too_many_arguments)]
fn gather_contacts(
    params: &Params,
    p: &ParticleState,
    wall_spring: &mut [[Vec3; WALL_SLOTS]],
    neighbors: &crate::neighbors::NeighborList,
    pairs: &[PairForce],
    force: &mut [Vec3],
    torque: &mut [Vec3],
) -> GapExtremes {
    force
        .par_chunks_mut(PARTICLE_CHUNK)
        .zip(torque.par_chunks_mut(PARTICLE_CHUNK))
        .zip(wall_spring.par_chunks_mut(PARTICLE_CHUNK))
        .enumerate()
        .map(|(chunk, ((fs, ts), ss))| {
            let base = chunk * PARTICLE_CHUNK;
            let mut touching = GapExtremes::NONE;
            for (o, ((f, t), springs)) in fs.iter_mut().zip(ts.iter_mut()).zip(ss.iter_mut()).enumerate() {
                let k = base + o;
                let own = Own {
                    k,
                    x: p.position[k],
                    v: p.velocity[k],
                    w: p.angular_velocity[k],
                    r: p.radius[k],
                    springs,
                };
                let counted;
                (*f, *t, counted) = particle_contacts(params, neighbors, pairs, own);
                touching = touching.merge(counted);
            }
            touching
        })
        .reduce(|| GapExtremes::NONE, GapExtremes::merge)
}

/// In a scene of contacts and gravity alone: the gather, gravity and the
/// integration in one pass over the particles (each particle's gather reads
/// only the pair slots and its own state, so it may move right after).
/// The same arithmetic as the three stages one after another; returns what
/// `gather_contacts` returns.
#[allow(clippy::too_many_arguments)]
fn gather_and_integrate(
    params: &Params,
    p: &mut ParticleState,
    wall_spring: &mut [[Vec3; WALL_SLOTS]],
    neighbors: &crate::neighbors::NeighborList,
    pairs: &[PairForce],
    forces: &mut crate::forces::ForceBreakdown,
    damping_rate: f64,
) -> GapExtremes {
    let kick = crate::integrate::Kick::new(params, damping_rate);
    let g = params.gravity;
    let ParticleState {
        position,
        velocity,
        angular_velocity,
        radius,
        ..
    } = p;
    let c = PARTICLE_CHUNK;
    forces
        .contact
        .par_chunks_mut(c)
        .zip(forces.torque.par_chunks_mut(c))
        .zip(forces.gravity.par_chunks_mut(c))
        .zip(wall_spring.par_chunks_mut(c))
        .zip(position.par_chunks_mut(c))
        .zip(velocity.par_chunks_mut(c))
        .zip(angular_velocity.par_chunks_mut(c))
        .enumerate()
        .map(|(chunk, ((((((fs, ts), gs), ss), xs), vs), ws))| {
            let base = chunk * c;
            let mut touching = GapExtremes::NONE;
            let each = fs
                .iter_mut()
                .zip(ts.iter_mut())
                .zip(gs.iter_mut())
                .zip(ss.iter_mut())
                .zip(xs.iter_mut())
                .zip(vs.iter_mut())
                .zip(ws.iter_mut());
            for (o, ((((((f, t), gravity), springs), x), v), w)) in each.enumerate() {
                let k = base + o;
                let own = Own {
                    k,
                    x: *x,
                    v: *v,
                    w: *w,
                    r: radius[k],
                    springs,
                };
                let counted;
                (*f, *t, counted) = particle_contacts(params, neighbors, pairs, own);
                touching = touching.merge(counted);
                *gravity = g * params.mass[k];
                kick.apply(k, x, v, w, *f + *gravity, *t);
            }
            touching
        })
        .reduce(|| GapExtremes::NONE, GapExtremes::merge)
}
