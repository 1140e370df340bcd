//! A small lubricated bed against a converged global solve
//! (`cases/validate_bed.toml`): 24 spheres on jittered hexagonal rows, three
//! high and two deep, every neighbour, the floor and the side walls 0.05 d
//! away, so each crystal has 5–9 films (normal and tangential, pairs and
//! walls) and creeps under its buoyant weight; lubrication only.
//!
//! The reference is the same backward-Euler system solved with
//! `lubrication.tolerance` = 10⁻¹³ (the default is 10⁻⁶; the solve stops at
//! a relative residual of tolerance/(1 + S), S the stiffest particle's films
//! per step, melt/implicit.rs): the difference is then the
//! default scheme's solver error alone. Measured: the largest displacement
//! difference over all spheres, over the largest displacement, after a
//! quarter of the bed's closure time T₁ = 6πηR²/W (dt = T₁/4000 at the
//! contact limit t_c/10). The run at 2 threads must give the same state hash.
//! At η ≥ 50 Pa s a bed eight times larger (192 spheres, twice as high) is
//! checked the same way, with its iteration count.

use std::f64::consts::PI;

use super::{scene, set, simulation, Check};
use crate::forces::buoyancy::sphere_volume;
use crate::state::Vec3;

pub const SCENE: &str = include_str!("../../../cases/validate_bed.toml");

pub const VISCOSITIES: [f64; 4] = [1e-3, 0.2, 50.0, 1e4];
const DIAMETER: f64 = 5e-3;
const DENSITY_DIFFERENCE: f64 = 1500.0;
const PARTICLE_DENSITY: f64 = 2500.0;
/// Steps per T₁ and the fraction of T₁ run.
const STEPS_PER_CLOSURE: f64 = 4000.0;
const RUN_OVER_CLOSURE: f64 = 0.25;

/// T₁ = 6πηR²/W of one sphere on the floor (s).
pub fn closure_time(eta: f64) -> f64 {
    let r = DIAMETER / 2.0;
    6.0 * PI * eta * r * r / (DENSITY_DIFFERENCE * sphere_volume(r) * 9.81)
}

/// The bed's overrides at η: contact stiffness for dt = T₁/4000 at t_c/10.
pub fn overrides(eta: f64, integrator: &str) -> Vec<String> {
    let dt = closure_time(eta) / STEPS_PER_CLOSURE;
    let m = PARTICLE_DENSITY * sphere_volume(DIAMETER / 2.0);
    let kn = (m / 2.0) * (PI / (10.0 * dt)).powi(2);
    set(&[
        &format!("fluid.viscosity={eta:e}"),
        &format!("contact.kn={kn:e}"),
        &format!("lubrication.integrator={integrator}"),
    ])
}

/// What one bed run ended with.
pub struct Bed {
    pub start: Vec<Vec3>,
    pub end: Vec<Vec3>,
    pub hash: String,
    pub steps: u64,
    /// Mean solver iterations per step (0 for a pairwise scheme).
    pub iterations: f64,
    pub films: usize,
    /// Steps whose solve stopped at max_iterations above the tolerance.
    pub unconverged: u64,
}

/// Run the bed at η with the given overrides for a quarter of T₁.
pub fn bed(eta: f64, integrator: &str, extra: &[String]) -> Result<Bed, String> {
    let mut o = overrides(eta, integrator);
    o.extend_from_slice(extra);
    let s = scene(SCENE, "cases/validate_bed.toml", &o)?;
    let mut sim = simulation(&s)?;
    let start = sim.state().particles.position.clone();
    let steps = (RUN_OVER_CLOSURE * closure_time(eta) / sim.dt()).round() as u64;
    let mut iterations = 0u64;
    let mut films = 0;
    for _ in 0..steps {
        sim.step();
        let stats = sim.lubrication_stats();
        iterations += stats.iterations as u64;
        films = films.max(stats.films);
    }
    Ok(Bed {
        start,
        end: sim.state().particles.position.clone(),
        hash: sim.state().hash().to_hex(),
        steps,
        iterations: iterations as f64 / steps.max(1) as f64,
        films,
        unconverged: sim.lubrication_stats().unconverged_steps,
    })
}

/// max_k |Δx_k − Δx_ref,k| / max_k |Δx_ref,k|.
pub fn displacement_error(run: &Bed, reference: &Bed) -> f64 {
    let largest = reference
        .end
        .iter()
        .zip(&reference.start)
        .map(|(e, s)| (e - s).norm())
        .fold(0.0, f64::max);
    let difference = run
        .end
        .iter()
        .zip(&reference.end)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    difference / largest
}

/// The larger bed: 192 spheres, eight across, six high, four deep (the
/// same spacing, gaps and walls).
pub fn larger() -> Vec<String> {
    set(&[
        "initial.region.0.counts=[8, 6, 4]",
        "domain.hi=[0.044875, 0.035, 0.02125]",
    ])
}

/// The converged reference: the same solve to 10⁻¹³.
pub fn converged() -> Vec<String> {
    set(&["lubrication.tolerance=1e-13", "lubrication.max_iterations=20000"])
}

pub fn run() -> Result<Vec<Check>, String> {
    let mut checks = Vec::new();
    for eta in VISCOSITIES {
        let at = format!("bed, η = {eta:e} Pa s");
        let reference = bed(eta, "conjugate_gradient", &converged())?;
        let default = bed(eta, "conjugate_gradient", &[])?;
        checks.push(Check::absolute(
            format!("{at}: max |Δx − Δx_converged| / max |Δx_converged|, conjugate_gradient"),
            displacement_error(&default, &reference),
            0.0,
            0.02,
            &format!(
                "{} steps, {} films, {:.1} iterations/step (converged: {:.1})",
                default.steps, default.films, default.iterations, reference.iterations
            ),
        ));
        let two = bed(eta, "conjugate_gradient", &set(&["numerics.threads=2"]))?;
        checks.push(Check::fact(
            format!("{at}: same state hash at 1 and 2 threads"),
            two.hash == default.hash,
            format!("{}…", &default.hash[..16]),
        ));
        if eta >= 50.0 {
            let mut tight = converged();
            tight.extend(larger());
            let reference = bed(eta, "conjugate_gradient", &tight)?;
            let default = bed(eta, "conjugate_gradient", &larger())?;
            checks.push(Check::absolute(
                format!("192-sphere bed, η = {eta:e} Pa s: max |Δx − Δx_converged| / max |Δx_converged|, conjugate_gradient"),
                displacement_error(&default, &reference),
                0.0,
                0.02,
                &format!(
                    "{} steps, {} films, {:.1} iterations/step (converged: {:.1}), {} steps at max_iterations",
                    default.steps, default.films, default.iterations, reference.iterations, default.unconverged
                ),
            ));
        }
        checks.push(match bed(eta, "pairwise_implicit", &[]) {
            Err(e) => Check::fact(
                format!("{at}: pairwise_implicit refused with its limit"),
                e.contains("pairwise"),
                e,
            ),
            Ok(p) => Check::absolute(
                format!("{at}: max |Δx − Δx_converged| / max |Δx_converged|, pairwise_implicit"),
                displacement_error(&p, &reference),
                0.0,
                0.02,
                "allowed: below its limit",
            ),
        });
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scheme_matches_the_converged_bed_on_any_thread_count() {
        let reference = bed(50.0, "conjugate_gradient", &converged()).unwrap();
        let one = bed(50.0, "conjugate_gradient", &[]).unwrap();
        let two = bed(50.0, "conjugate_gradient", &set(&["numerics.threads=2"])).unwrap();
        let e = displacement_error(&one, &reference);
        assert!(e < 0.02, "{e}");
        assert_eq!(one.hash, two.hash);
    }
}
