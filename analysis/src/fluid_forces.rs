//! The melt's forces on one particle, recomputed from a recorded state: buoyancy −ρ_f V_p g
//! (a melt without a grid is hydrostatic) and drag F = c (u_f − v_p), c = V_p β_d/(1 − ε_f)
//! (physics.md §1, `docs/scene.md` `[drag]`).
//!
//! The analysis crate does not depend on the engine, so the drag laws are **mirrored** from
//! `engine/src/forces/drag.rs` — the same formulas with the same order of operations and the same
//! portable `libm` functions, so that a recomputation from the recorded state gives the engine's
//! bits. Each law has a unit test against the same hand value as the engine's test. Mirrored:
//! Stokes, Schiller–Naumann, Wen–Yu, Gidaspow, Carman–Kozeny (the paper's); the other engine laws
//! (Huilin–Gidaspow, Di Felice, Beetstra) are not, and [`DragLaw::parse`] says so.

use std::f64::consts::PI;

use crate::math;

/// The drag laws the analysis can recompute (`[drag] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DragLaw {
    Stokes,
    SchillerNaumann,
    WenYu,
    Gidaspow,
    CarmanKozeny,
}

impl DragLaw {
    /// The law of a scene's `drag.law` value; `Err` names the laws that are mirrored.
    pub fn parse(name: &str) -> Result<DragLaw, String> {
        match name {
            "stokes" => Ok(DragLaw::Stokes),
            "schiller_naumann" => Ok(DragLaw::SchillerNaumann),
            "wen_yu" => Ok(DragLaw::WenYu),
            "gidaspow" => Ok(DragLaw::Gidaspow),
            "carman_kozeny" => Ok(DragLaw::CarmanKozeny),
            other => Err(format!(
                "drag law {other:?} is not mirrored by the analysis (it recomputes stokes, schiller_naumann, \
                 wen_yu, gidaspow and carman_kozeny)"
            )),
        }
    }
}

/// Carman–Kozeny constant of the paper (P2), smooth spheres (as the engine's `CARMAN_KOZENY_C`).
pub const CARMAN_KOZENY_C: f64 = 44.4;
/// Wen & Yu (1966) voidage exponent.
pub const WEN_YU_EXPONENT: f64 = 2.65;
/// Gidaspow (1994): Ergun below this fluid fraction, Wen–Yu above.
pub const GIDASPOW_SWITCH: f64 = 0.8;
/// Reynolds number above which C_D is the Newton-regime constant 0.44.
pub const NEWTON_REYNOLDS: f64 = 1000.0;

/// What a drag law needs about one particle and the melt around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragInput {
    /// d (m).
    pub diameter: f64,
    /// ε_f at the particle, in (0, 1].
    pub fluid_fraction: f64,
    /// η (Pa s).
    pub viscosity: f64,
    /// ρ_f (kg/m³).
    pub fluid_density: f64,
    /// |u_f − v_p| (m/s).
    pub slip_speed: f64,
}

/// C_D·Re/24: 1 + 0.15 Re^0.687 below Re = 1000 (Schiller & Naumann 1933), 0.44·Re/24 above.
pub fn schiller_naumann_correction(re: f64) -> f64 {
    if re < NEWTON_REYNOLDS {
        1.0 + 0.15 * math::pow(re, 0.687)
    } else {
        0.44 * re / 24.0
    }
}

/// k = β_d/(1 − ε_f) (kg m⁻³ s⁻¹); F_drag = V_p k (u_f − v_p).
pub fn beta_over_solid_fraction(law: DragLaw, g: &DragInput) -> f64 {
    let d = g.diameter;
    let eta = g.viscosity;
    let eps = g.fluid_fraction;
    let stokes = 18.0 * eta / (d * d);
    match law {
        DragLaw::Stokes => stokes,
        DragLaw::SchillerNaumann => stokes * schiller_naumann_correction(g.fluid_density * d * g.slip_speed / eta),
        DragLaw::WenYu => wen_yu(g),
        DragLaw::Gidaspow => {
            if eps <= GIDASPOW_SWITCH {
                ergun(g)
            } else {
                wen_yu(g)
            }
        }
        DragLaw::CarmanKozeny => {
            // Per unit mass 3ηv_f/(2αρ_p d²) → per unit volume k = 3η/(2αd²), α = ε_f³/(C Φ²).
            let phi = 1.0 - eps;
            let alpha = eps * eps * eps / (CARMAN_KOZENY_C * phi * phi);
            3.0 * eta / (2.0 * alpha * d * d)
        }
    }
}

/// Wen & Yu: k = 18η/d² · (C_D Re/24) · ε_f^−2.65, Re = ε_f ρ_f d |w|/η.
fn wen_yu(g: &DragInput) -> f64 {
    let eps = g.fluid_fraction;
    let re = eps * g.fluid_density * g.diameter * g.slip_speed / g.viscosity;
    18.0 * g.viscosity / (g.diameter * g.diameter) * schiller_naumann_correction(re) * math::pow(eps, -WEN_YU_EXPONENT)
}

/// Ergun as in Gidaspow (1994), as k: 150 Φ η/(ε_f d²) + 1.75 ρ_f |w|/d.
fn ergun(g: &DragInput) -> f64 {
    let eps = g.fluid_fraction;
    let phi = 1.0 - eps;
    let d = g.diameter;
    150.0 * phi * g.viscosity / (eps * d * d) + 1.75 * g.fluid_density * g.slip_speed / d
}

/// c = V_p k (kg/s): F_drag = c (u_f − v_p).
pub fn particle_drag_coefficient(law: DragLaw, g: &DragInput) -> f64 {
    let volume = PI * g.diameter * g.diameter * g.diameter / 6.0;
    volume * beta_over_solid_fraction(law, g)
}

/// |a| as the engine's vectors compute it: √((x² + y²) + z²).
pub fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The drag c(|s|) s on a particle of radius `radius` with slip s = u_f − v_p, at the start of
/// a step: what the engine's explicit drag integrator applies.
pub fn explicit_drag(
    law: DragLaw,
    radius: f64,
    fluid_fraction: f64,
    viscosity: f64,
    fluid_density: f64,
    slip: [f64; 3],
) -> [f64; 3] {
    let c = particle_drag_coefficient(
        law,
        &DragInput {
            diameter: 2.0 * radius,
            fluid_fraction,
            viscosity,
            fluid_density,
            slip_speed: norm(slip),
        },
    );
    if c == 0.0 {
        return [0.0; 3];
    }
    [c * slip[0], c * slip[1], c * slip[2]]
}

/// Archimedes' force −ρ_f V_p g (N), V_p = 4/3 π R³.
pub fn hydrostatic_buoyancy(fluid_density: f64, radius: f64, gravity: [f64; 3]) -> [f64; 3] {
    let volume = 4.0 / 3.0 * PI * radius * radius * radius;
    let s = -fluid_density * volume;
    [s * gravity[0], s * gravity[1], s * gravity[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(eps: f64, slip: f64) -> DragInput {
        DragInput {
            diameter: 1e-3,
            fluid_fraction: eps,
            viscosity: 1.0,
            fluid_density: 1000.0,
            slip_speed: slip,
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    // The hand values are those of the engine's tests in `engine/src/forces/drag.rs`.

    #[test]
    fn stokes_and_wen_yu_lone_sphere_is_three_pi_eta_d() {
        // c = (π/6)(1e-3)³ · 18·1/1e-6 = 3π·1e-3 = 9.42478e-3 kg/s.
        for law in [DragLaw::Stokes, DragLaw::WenYu, DragLaw::SchillerNaumann] {
            let c = particle_drag_coefficient(law, &input(1.0, 0.0));
            assert!(close(c, 3.0 * PI * 1e-3, 1e-12), "{law:?}: {c}");
        }
    }

    #[test]
    fn schiller_naumann_at_re_one_and_newton() {
        // slip 1 m/s: Re = 1000·1e-3·1/1 = 1 → 1 + 0.15 = 1.15; Re = 2000 → 0.44·2000/24 = 36.667.
        let k = beta_over_solid_fraction(DragLaw::SchillerNaumann, &input(1.0, 1.0));
        assert!(close(k, 18e6 * 1.15, 1e-12), "{k}");
        assert!(close(schiller_naumann_correction(2000.0), 36.666_666_666_7, 1e-10));
    }

    #[test]
    fn wen_yu_hand_value() {
        // ε = 0.6, slip 0: k = 18e6 · 0.6^−2.65 = 18e6 · 3.871678 = 6.969020e7; β = 0.4 k = 2.787608e7.
        let k = beta_over_solid_fraction(DragLaw::WenYu, &input(0.6, 0.0));
        assert!(close(0.4 * k, 2.787608e7, 1e-6), "{k}");
    }

    #[test]
    fn ergun_below_the_gidaspow_switch() {
        // ε = 0.5, slip 0.01: β = 0.5 k = 150·0.25·1/(0.5·1e-6) + 1.75·0.5·1000·0.01/1e-3 = 75 008 750.
        let k = beta_over_solid_fraction(DragLaw::Gidaspow, &input(0.5, 0.01));
        assert!(close(0.5 * k, 75_008_750.0, 1e-12), "{k}");
        let dilute = input(0.9, 0.0);
        assert_eq!(
            beta_over_solid_fraction(DragLaw::Gidaspow, &dilute),
            beta_over_solid_fraction(DragLaw::WenYu, &dilute)
        );
    }

    #[test]
    fn carman_kozeny_as_the_paper() {
        // Φ = 0.6: α = 0.4³/(44.4·0.36) = 4.004004e-3; k = 3/(2·4.004004e-3·1e-6) = 3.746250e8.
        let k = beta_over_solid_fraction(DragLaw::CarmanKozeny, &input(0.4, 0.0));
        assert!(close(k, 3.74625e8, 1e-6), "{k}");
    }

    #[test]
    fn explicit_drag_and_buoyancy_hand_values() {
        // R = 0.5 mm, Stokes, η = 1, slip (0, 0, 2e-3): F = 3π·1·1e-3·2e-3 ẑ = 1.884956e-5 N.
        let f = explicit_drag(DragLaw::Stokes, 0.5e-3, 1.0, 1.0, 1000.0, [0.0, 0.0, 2e-3]);
        assert!(close(f[2], 1.884_955_6e-5, 1e-7) && f[0] == 0.0 && f[1] == 0.0, "{f:?}");
        // r = 1 mm: V = 4.18879e-9 m³; ρ_f = 1250, g = −9.81 ẑ: F = 5.136503e-5 N upwards.
        let b = hydrostatic_buoyancy(1250.0, 1e-3, [0.0, 0.0, -9.81]);
        assert!((b[2] - 5.136503e-5).abs() < 1e-10 && b[0] == 0.0, "{b:?}");
        assert!(DragLaw::parse("beetstra").unwrap_err().contains("not mirrored"));
    }
}
