//! Time integration: symplectic Euler with a fixed step (v, then x with the
//! new v), as MFIX-DEM.

use rayon::prelude::*;

use crate::params::Params;
use crate::state::{ParticleState, Vec3};

/// One particle's update, the same arithmetic wherever it is applied (the
/// stage below, or fused after the contact gather).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kick<'a> {
    params: &'a Params,
    dt: f64,
    planar: bool,
    damping_rate: f64,
    relax: f64,
}

impl<'a> Kick<'a> {
    /// `damping_rate` (1/s) is an implicit −c·v used only by bed preparation.
    pub fn new(params: &'a Params, damping_rate: f64) -> Self {
        let dt = params.dt;
        Kick {
            params,
            dt,
            planar: params.dimension == 2,
            damping_rate,
            relax: 1.0 / (1.0 + damping_rate * dt),
        }
    }

    /// Advance particle `k` under `force` and `torque`.
    #[inline(always)]
    pub fn apply(&self, k: usize, x: &mut Vec3, v: &mut Vec3, w: &mut Vec3, force: Vec3, torque: Vec3) {
        let params = self.params;
        let dt = self.dt;
        let mut dv = force * (params.inv_mass[k] * dt);
        let mut dw = torque * (params.inv_inertia[k] * dt);
        if self.planar {
            dv.z = 0.0;
            dw.x = 0.0;
            dw.y = 0.0;
        }
        *v += dv;
        if self.damping_rate > 0.0 {
            *v *= self.relax;
            *w *= self.relax;
        }
        *w += dw;
        *x += *v * dt;
        for a in 0..3 {
            if params.periodic[a] {
                let l = params.hi[a] - params.lo[a];
                if x[a] < params.lo[a] {
                    x[a] += l;
                } else if x[a] >= params.hi[a] {
                    x[a] -= l;
                }
            }
        }
    }
}

/// Advance velocities and positions by one step under `force` and `torque`.
/// `damping_rate` (1/s) is an implicit −c·v used only by bed preparation.
pub(crate) fn symplectic_euler(
    params: &Params,
    particles: &mut ParticleState,
    force: impl Fn(usize) -> Vec3 + Sync,
    torque: &[Vec3],
    damping_rate: f64,
) {
    let kick = Kick::new(params, damping_rate);
    let ParticleState {
        position,
        velocity,
        angular_velocity,
        ..
    } = particles;
    position
        .par_iter_mut()
        .zip(velocity.par_iter_mut())
        .zip(angular_velocity.par_iter_mut())
        .enumerate()
        .for_each(|(k, ((x, v), w))| kick.apply(k, x, v, w, force(k), torque[k]));
}
