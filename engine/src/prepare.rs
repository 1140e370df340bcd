//! Bed preparation: settle seeded, loosely placed particles under gravity
//! (optionally another gravity, e.g. upwards against a lid, and an extra
//! viscous damping) until their kinetic energy falls below a threshold while
//! gravity is carried by the contacts. The settled bed is a state that runs
//! start from at step 0; paired runs share it.

use crate::scene::{Prepare, Scene};
use crate::simulation::{SimError, Simulation};
use crate::state::{State, Vec3};

/// How a preparation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrepareReport {
    pub steps: u64,
    pub kinetic_energy: f64,
}

/// Check the kinetic energy every this many steps.
const CHECK_EVERY: u64 = 100;

/// A bed is settled only when its crystals' mean acceleration is below this
/// fraction of gravity. Particles placed at rest have a small kinetic energy
/// for their first steps while they fall freely (mean acceleration g): with
/// stiff contacts, hence a short dt, the energy threshold alone would pass
/// them after `min_steps` as a "bed".
const SETTLED_ACCELERATION_OVER_G: f64 = 0.1;

/// The particles' mean |Δv|/dt over one step, as a fraction of |g|.
fn mean_acceleration_over_g(before: &[Vec3], after: &[Vec3], dt: f64, g: f64) -> f64 {
    let n = before.len().max(1) as f64;
    let sum: f64 = before.iter().zip(after).map(|(a, b)| (b - a).norm()).sum();
    sum / (n * dt * g)
}

pub(crate) fn settle(scene: &Scene, prepare: &Prepare, placed: State) -> Result<(State, PrepareReport), SimError> {
    let mut settling = scene.clone();
    if let Some(g) = prepare.gravity {
        settling.gravity = g;
    }
    // Contact and gravity only: the melt's forces are not part of preparation.
    settling.fluid = None;
    settling.drag = None;
    settling.lubrication = None;
    let mut sim = Simulation::from_state(&settling, placed)?;
    sim.damping_rate = prepare.damping_rate;
    let g = settling.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    loop {
        for _ in 1..CHECK_EVERY {
            sim.step();
        }
        let before = sim.state.particles.velocity.clone();
        sim.step();
        let e = sim.energies();
        let kinetic = e.kinetic + e.rotational;
        let steps = sim.state.step;
        let carried = g == 0.0
            || mean_acceleration_over_g(&before, &sim.state.particles.velocity, sim.dt(), g)
                < SETTLED_ACCELERATION_OVER_G;
        if steps >= prepare.min_steps && kinetic < prepare.kinetic_energy_below && carried {
            let mut bed = sim.state.clone();
            bed.step = 0;
            bed.time = 0.0;
            bed.particles.velocity.iter_mut().for_each(|v| *v = Vec3::zeros());
            bed.particles
                .angular_velocity
                .iter_mut()
                .for_each(|w| *w = Vec3::zeros());
            return Ok((
                bed,
                PrepareReport {
                    steps,
                    kinetic_energy: kinetic,
                },
            ));
        }
        if steps >= prepare.max_steps {
            return Err(SimError::Scene(format!(
                "initial.prepare: the bed did not settle in {steps} steps (kinetic energy {kinetic:.3e} J, \
                 threshold {:.3e} J); raise max_steps or damping_rate, or the threshold",
                prepare.kinetic_energy_below
            )));
        }
    }
}

impl Simulation {
    /// Prepare the bed a scene describes and return it as a state, with
    /// how the settling ended (for `mush prepare`).
    pub fn prepare_bed(scene: &Scene) -> Result<(State, Option<PrepareReport>), SimError> {
        let mut unprepared = scene.clone();
        let prepare = unprepared.initial.prepare.take();
        let mut placed = Simulation::new(&unprepared)?.state;
        // The melt at rest around the placed particles is not part of the
        // bed: a run builds it around the settled ones.
        placed.fluid = None;
        match prepare {
            Some(p) => settle(scene, &p, placed).map(|(s, r)| (s, Some(r))),
            None => Ok((placed, None)),
        }
    }
}
