//! The per-particle fluid forces: buoyancy (the pressure force −V_p ∇p,
//! which is −ρ_f V_p g in a hydrostatic melt) and drag c (u_f − v_p),
//! c = V_p β_d/(1 − ε_f), advanced by the scene's drag integrator.
//!
//! The melt a particle sees is the scene's uniform melt, or, in a scene with
//! a fluid grid, the grid's u_f, ε_f and ∇p interpolated to the particle
//! (`local`, one entry per particle, refreshed every step by the coupling).

use rayon::prelude::*;

use super::FluidModel;
use crate::coupling::FluidAtParticle;
use crate::forces::buoyancy::{hydrostatic_buoyancy, pressure_gradient_force, sphere_volume};
use crate::forces::drag::{particle_drag_coefficient, DragInput};
use crate::params::Params;
use crate::scene_melt::DragIntegrator;
use crate::state::{ParticleState, Vec3};

/// −V_p ∇p on every particle: −ρ_f V_p g without a grid.
pub(crate) fn buoyancy(
    params: &Params,
    fluid: &FluidModel,
    local: &[FluidAtParticle],
    radius: &[f64],
    out: &mut [Vec3],
) {
    let g = params.gravity;
    out.par_iter_mut().enumerate().for_each(|(k, f)| {
        let volume = sphere_volume(radius[k]);
        *f = match local.get(k) {
            Some(at) => pressure_gradient_force(volume, &at.pressure_gradient),
            None => hydrostatic_buoyancy(fluid.density, volume, &g),
        }
    });
}

/// The melt velocity u_f and fluid fraction ε_f particle k sees.
#[inline]
pub(crate) fn melt_at(fluid: &FluidModel, local: &[FluidAtParticle], k: usize) -> (Vec3, f64) {
    match local.get(k) {
        Some(at) => (at.velocity, at.fluid_fraction),
        None => (fluid.velocity, fluid.fluid_fraction),
    }
}

/// The drag coefficient c = V_p β_d/(1 − ε_f) (kg/s) of particle k at its
/// current slip.
#[inline]
pub(crate) fn drag_coefficient(fluid: &FluidModel, local: &[FluidAtParticle], p: &ParticleState, k: usize) -> f64 {
    let (melt_velocity, fluid_fraction) = melt_at(fluid, local, k);
    particle_drag_coefficient(
        fluid.law,
        &DragInput {
            diameter: 2.0 * p.radius[k],
            fluid_fraction,
            viscosity: fluid.viscosity,
            fluid_density: fluid.density,
            slip_speed: (melt_velocity - p.velocity[k]).norm(),
        },
    )
}

/// A term below |sum| × 2⁻⁵⁵ leaves a round-to-nearest sum unchanged.
const NEGLIGIBLE_TERM: f64 = 1.0 / (1u64 << 55) as f64;

/// The fraction of the way to its terminal velocity a particle relaxes in one
/// step, 1 − e^{−x}, x = c dt/m, without cancellation for small x.
#[inline]
pub(crate) fn relaxed_fraction(x: f64) -> f64 {
    if x < 0.5 {
        // x − x²/2! + x³/3! − …, up to 18 terms: the next is below
        // 0.5¹⁹/19! ≈ 2e-23. The terms shrink in magnitude, so once one is
        // below |sum|·2⁻⁵⁵ (under a quarter of the sum's ulp, even just
        // below a power of two) adding it, and every later one, rounds back
        // to the same sum: stopping there gives the same bits as all 18.
        let mut term = x;
        let mut sum = x;
        for n in 2..=18 {
            term *= -x / n as f64;
            if term.abs() < sum.abs() * NEGLIGIBLE_TERM {
                break;
            }
            sum += term;
        }
        sum
    } else {
        1.0 - crate::math::exp(-x)
    }
}

/// Drag on every particle under `other` (the step's other forces so far), and
/// per particle the drag's response c_resp to an extra force and the inertia
/// m_eff = m + c_resp dt that an implicit lubrication solve must see.
///
/// * explicit: F = c (u_f − v) at the start of the step;
/// * implicit (backward Euler): v' = (m v + dt (F_o + c u_f))/(m + c dt), F = c (u_f − v');
/// * exponential: v' = v_T + (v − v_T) e^{−c dt/m} with v_T = u_f + F_o/c (the
///   local fluid velocity plus the terminal slip), F = m (v' − v)/dt − F_o.
///
/// c is evaluated once per step at the start-of-step slip (lagged in Re).
#[allow(clippy::too_many_arguments)]
pub(crate) fn drag(
    params: &Params,
    fluid: &FluidModel,
    local: &[FluidAtParticle],
    p: &ParticleState,
    other: &(impl Fn(usize) -> Vec3 + Sync),
    out: &mut [Vec3],
    response: &mut [f64],
    effective_mass: &mut [f64],
) {
    let dt = params.dt;
    out.par_iter_mut()
        .zip(response.par_iter_mut())
        .zip(effective_mass.par_iter_mut())
        .enumerate()
        .for_each(|(k, ((f, resp), m_eff))| {
            let m = params.mass[k];
            let v = p.velocity[k];
            let (melt_velocity, _) = melt_at(fluid, local, k);
            let slip = melt_velocity - v;
            let c = drag_coefficient(fluid, local, p, k);
            let (force, c_resp) = match fluid.integrator {
                _ if c == 0.0 => (Vec3::zeros(), 0.0),
                DragIntegrator::Explicit => (c * slip, 0.0),
                DragIntegrator::Implicit => {
                    let v_new = (m * v + dt * (other(k) + c * melt_velocity)) / (m + c * dt);
                    (c * (melt_velocity - v_new), c)
                }
                DragIntegrator::Exponential => {
                    let f_other = other(k);
                    let x = c * dt / m;
                    let fraction = relaxed_fraction(x);
                    let terminal = melt_velocity + f_other / c;
                    // v' − v = (v_T − v)(1 − e^{−x}).
                    let dv = (terminal - v) * fraction;
                    // An extra force ΔF moves v' by ΔF (1 − e^{−x})/c: m_eff = c dt/(1 − e^{−x}).
                    let m_exp = c * dt / fraction;
                    (m * dv / dt - f_other, (m_exp - m).max(0.0) / dt)
                }
            };
            *f = force;
            *resp = c_resp;
            *m_eff = m + c_resp * dt;
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relaxed_fraction_stops_the_series_without_changing_a_bit() {
        // The full 18-term series, term by term as before the early stop.
        let full = |x: f64| {
            let mut term = x;
            let mut sum = x;
            for n in 2..=18 {
                term *= -x / n as f64;
                sum += term;
            }
            sum
        };
        let mut x: f64 = 1e-300;
        while x < 0.5 {
            for y in [
                x,
                x * (1.0 + 1e-9),
                f64::from_bits(x.to_bits() + 1),
                f64::from_bits(x.to_bits() - 1),
            ] {
                if y > 0.0 && y < 0.5 {
                    assert_eq!(relaxed_fraction(y).to_bits(), full(y).to_bits(), "x = {y:e}");
                }
            }
            x *= 1.0137;
        }
        assert_eq!(relaxed_fraction(0.0), 0.0);
    }

    #[test]
    fn relaxed_fraction_is_accurate_across_the_switch() {
        // Against libm's expm1 (exact to an ulp): −expm1(−x) = 1 − e^{−x}.
        for x in [1e-12, 1e-7, 1e-3, 0.499_999, 0.500_001, 1.0, 50.0] {
            let exact = -libm::expm1(-x);
            assert!((relaxed_fraction(x) - exact).abs() <= 1e-12 * exact, "x = {x}");
        }
        // 1 − e^{−1} = 0.6321205588.
        assert!((relaxed_fraction(1.0) - 0.632_120_558_8).abs() < 1e-10);
    }
}
