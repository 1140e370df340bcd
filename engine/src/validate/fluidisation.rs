//! A bed of crystals on a floor through which melt is injected: below the
//! minimum fluidisation velocity U_mf it stays put and the melt loses the
//! fixed-bed pressure of the drag law; above U_mf it lifts.
//! Scene: `cases/validate_fluidisation.toml` (288 crystals, d = 1 mm, a
//! touching cubic lattice of 8 layers, ε_f = 1 − π/6, Wen–Yu drag, the floor
//! an inlet over its whole area, the top a pressure outlet, 0.3 s).
//!
//! With the melt interstitial speed u = U/ε_f through a fixed bed, the melt's
//! momentum gives −∂p′/∂y = β(ε_f, u) U/ε_f²; the bed lifts when that equals
//! its buoyant weight per volume Φ (ρ_p − ρ_f) g, which defines U_mf for the
//! drag law (physics.md §7). The pressure drop is measured between the
//! centres of the bottom and the fourth cell row, 6 mm of bed.
//!
//! Checks: the fixed-bed drop within 2 % at 0.5 and 0.8 U_mf (the coupled
//! steady state has no splitting error; it is the same for any fluid dt);
//! the bed at rest at 0.8 U_mf and rising at 1.2 U_mf (onset within ±20 % of
//! U_mf); above U_mf the drop within 15 % of the buoyant weight — the cells
//! are two crystals tall, so the bottom row (next to the crystal-free inlet)
//! and the half-filled top row of a rising bed are felt: measured +7.7 % at
//! 1.2 U_mf, and the bed rises at 0.61 (U − U_mf) instead of U − U_mf.
//! For reference the note gives Wen & Yu's correlation for U_mf,
//! Re_mf = √(33.7² + 0.0408 Ar) − 33.7, an empirical fit for real beds
//! (ε_mf ≈ 0.4–0.45, not a lattice at 0.476).

use std::f64::consts::PI;

use super::{scene, simulation, Check};
use crate::forces::drag::{beta, DragInput, DragLaw};

pub const SCENE: &str = include_str!("../../../cases/validate_fluidisation.toml");

/// The melt and crystals of the scene.
struct Bed {
    diameter: f64,
    rho_p: f64,
    rho_f: f64,
    eta: f64,
    g: f64,
    fluid_fraction: f64,
}

impl Bed {
    fn of(s: &crate::Scene) -> Result<Bed, String> {
        let fluid = s.fluid.as_ref().ok_or("the fluidisation scene needs [fluid]")?;
        Ok(Bed {
            diameter: s.species[0].diameter.diameters()?[0],
            rho_p: s.species[0].density,
            rho_f: fluid.density,
            eta: fluid.viscosity,
            g: crate::state::Vec3::from(s.gravity).norm(),
            // A touching cubic lattice.
            fluid_fraction: 1.0 - PI / 6.0,
        })
    }

    /// −∂p′/∂y through the fixed bed at superficial speed U (Pa/m).
    fn fixed_bed_gradient(&self, superficial: f64) -> f64 {
        let eps = self.fluid_fraction;
        let input = DragInput {
            diameter: self.diameter,
            fluid_fraction: eps,
            viscosity: self.eta,
            fluid_density: self.rho_f,
            slip_speed: superficial / eps,
        };
        beta(DragLaw::WenYu, &input) * superficial / (eps * eps)
    }

    /// Φ (ρ_p − ρ_f) g (N/m³).
    fn buoyant_weight(&self) -> f64 {
        (1.0 - self.fluid_fraction) * (self.rho_p - self.rho_f) * self.g
    }

    /// U_mf of the drag law, by bisection on the fixed-bed balance.
    fn minimum_fluidisation(&self) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.fixed_bed_gradient(mid) > self.buoyant_weight() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Wen & Yu (1966): Re_mf = √(33.7² + 0.0408 Ar) − 33.7.
    fn wen_yu_correlation(&self) -> f64 {
        let d = self.diameter;
        let archimedes = self.rho_f * (self.rho_p - self.rho_f) * self.g * d * d * d / (self.eta * self.eta);
        let re = (33.7 * 33.7 + 0.0408 * archimedes).sqrt() - 33.7;
        re * self.eta / (self.rho_f * d)
    }
}

/// One run at superficial speed U: (p′ drop over cell rows 0 → 3 in Pa, mean crystal speed in m/s).
fn run_at(superficial: f64) -> Result<(f64, f64), String> {
    let s = scene(
        SCENE,
        "cases/validate_fluidisation.toml",
        &[format!("fluid.grid.inlet.0.speed={superficial:e}")],
    )?;
    let mut sim = simulation(&s)?;
    for _ in 0..sim.derived().steps {
        sim.try_step().map_err(|e| e.to_string())?;
    }
    let grid = &sim
        .fluid_coupling()
        .ok_or("the fluidisation scene needs [fluid.grid]")?
        .plan
        .solver
        .grid;
    let fluid = sim.state().fluid.as_ref().expect("coupled");
    let [nx, ny, nz] = grid.cells;
    let row = |j: usize| {
        let mut sum = 0.0;
        for k in 0..nz {
            for i in 0..nx {
                sum += fluid.pressure[i + nx * (j + ny * k)];
            }
        }
        sum / (nx * nz) as f64
    };
    let p = &sim.state().particles;
    let speed = p.velocity.iter().map(|v| v.y).sum::<f64>() / p.len() as f64;
    Ok((row(0) - row(3), speed))
}

pub fn run() -> Result<Vec<Check>, String> {
    let bed = Bed::of(&scene(SCENE, "cases/validate_fluidisation.toml", &[])?)?;
    let u_mf = bed.minimum_fluidisation();
    let height = 6e-3;
    let weight = bed.buoyant_weight() * height;
    let mut checks = Vec::new();
    for ratio in [0.5, 0.8] {
        let u = ratio * u_mf;
        let (drop, speed) = run_at(u)?;
        checks.push(Check::relative(
            format!("fixed-bed pressure drop over 6 mm at {ratio} U_mf"),
            drop,
            bed.fixed_bed_gradient(u) * height,
            0.02,
            &format!(
                "Pa; U_mf = {u_mf:.4e} m/s (Wen–Yu, ε_f = 0.476); correlation {:.3e} m/s",
                bed.wen_yu_correlation()
            ),
        ));
        if ratio == 0.8 {
            checks.push(Check::fact(
                "the bed stays at rest at 0.8 U_mf",
                speed.abs() < 1e-3 * u,
                format!("mean crystal speed {speed:.3e} m/s"),
            ));
        }
    }
    let u = 1.2 * u_mf;
    let (drop, speed) = run_at(u)?;
    checks.push(Check::fact(
        "the bed rises at 1.2 U_mf",
        speed > 0.05 * (u - u_mf),
        format!("mean crystal speed {speed:.3e} m/s, U − U_mf = {:.3e} m/s", u - u_mf),
    ));
    checks.push(Check::relative(
        "pressure drop over 6 mm at 1.2 U_mf vs the bed's buoyant weight",
        drop,
        weight,
        0.15,
        "Pa; two-crystal cells at the inlet and at the rising top",
    ));
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_fluidisation_balances_the_weight() {
        // ε = 1 − π/6 = 0.47640, Φ = 0.52360; Φ Δρ g = 0.5236·1500·9.81 = 7704.7 N/m³.
        // Stokes limit at η = 0.1: U_St ε^4.65 = 8.175e-3·0.031811 = 2.6005e-4 m/s; Wen–Yu's
        // 1 + 0.15 Re^0.687 at Re = ε ρ_f d u/η = 2.6e-3 is 1.0025, so U_mf = 2.594e-4 m/s.
        let bed = Bed {
            diameter: 1e-3,
            rho_p: 2500.0,
            rho_f: 1000.0,
            eta: 0.1,
            g: 9.81,
            fluid_fraction: 1.0 - PI / 6.0,
        };
        assert!((bed.buoyant_weight() - 7704.7).abs() < 0.1);
        let u = bed.minimum_fluidisation();
        assert!((bed.fixed_bed_gradient(u) / bed.buoyant_weight() - 1.0).abs() < 1e-12);
        assert!((u / 2.594e-4 - 1.0).abs() < 0.001, "{u}");
        // Ar = 1000·1500·9.81·1e-9/0.01 = 1.4715; Re_mf = √(1135.69 + 0.0600) − 33.7 = 8.907e-4,
        // U_mf = Re_mf η/(ρ_f d) = 8.907e-5 m/s.
        let c = bed.wen_yu_correlation();
        assert!((c - 8.907e-5).abs() < 1e-8, "{c}");
    }
}
