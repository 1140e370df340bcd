//! Interphase drag: the momentum-exchange coefficient β_d of a drag law, so
//! that the drag on one particle is (physics.md §1)
//!
//! F_drag = V_p β_d / (1 − ε_f) · (u_f − v_p).
//!
//! Every law is written here as `k = β_d/(1 − ε_f)` (kg m⁻³ s⁻¹), which stays
//! finite for a lone sphere (ε_f → 1), and β_d = (1 − ε_f)·k. The fluid
//! fraction, fluid velocity and (later) pressure gradient at the particle come
//! from a [`FluidSample`]: a scene constant without a grid, the grid's
//! interpolated fields with one.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::math;
use crate::state::Vec3;

/// Drag laws, chosen per scene (`[drag] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// A lone sphere in creeping flow: F = 3πηd(u − v), at any fluid fraction.
    Stokes,
    /// A lone sphere at finite Re: Stokes × (1 + 0.15 Re^0.687), Re < 1000.
    SchillerNaumann,
    /// Wen & Yu (1966): Schiller–Naumann on the interstitial slip, × ε_f^−2.65.
    #[default]
    WenYu,
    /// Gidaspow (1994): Ergun for ε_f ≤ 0.8, Wen–Yu above (a jump at 0.8).
    Gidaspow,
    /// Huilin & Gidaspow (2003): Ergun and Wen–Yu blended smoothly around Φ = 0.2.
    HuilinGidaspow,
    /// Di Felice (1994): a single-sphere C_D × ε_f^−χ(Re).
    DiFelice,
    /// Beetstra, van der Hoef & Kuipers (2007), from lattice-Boltzmann data.
    Beetstra,
    /// The paper's Carman–Kozeny form (P1–P2): 3ηv_f/(2αρ_p d²) per unit mass.
    CarmanKozeny,
}

/// What a drag law needs to know about one particle and the melt around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragInput {
    /// Particle diameter d (m).
    pub diameter: f64,
    /// Fluid fraction ε_f at the particle, in (0, 1].
    pub fluid_fraction: f64,
    /// Melt viscosity η (Pa s).
    pub viscosity: f64,
    /// Melt density ρ_f (kg/m³).
    pub fluid_density: f64,
    /// |u_f − v_p| (m/s).
    pub slip_speed: f64,
}

/// The melt as seen by one particle. Without a grid: the scene's uniform
/// velocity and constant fluid fraction, no pressure gradient (buoyancy is
/// then −ρ_f V_p g); with a grid: interpolated u_f, ε_f and ∇p.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidSample {
    pub velocity: Vec3,
    pub fluid_fraction: f64,
    /// Total fluid pressure gradient (Pa/m), when a grid provides it.
    pub pressure_gradient: Option<Vec3>,
}

/// Carman–Kozeny constant of the paper (P2), smooth spheres (MacDonald et al. 1979).
pub const CARMAN_KOZENY_C: f64 = 44.4;
/// Wen & Yu (1966) voidage exponent.
pub const WEN_YU_EXPONENT: f64 = 2.65;
/// Gidaspow (1994): Ergun below this fluid fraction, Wen–Yu above.
pub const GIDASPOW_SWITCH: f64 = 0.8;
/// Reynolds number above which C_D is the Newton-regime constant 0.44.
pub const NEWTON_REYNOLDS: f64 = 1000.0;

/// C_D·Re/24: 1 + 0.15 Re^0.687 below Re = 1000 (Schiller & Naumann 1933),
/// 0.44·Re/24 above.
pub fn schiller_naumann_correction(re: f64) -> f64 {
    if re < NEWTON_REYNOLDS {
        1.0 + 0.15 * math::pow(re, 0.687)
    } else {
        0.44 * re / 24.0
    }
}

/// k = β_d/(1 − ε_f) (kg m⁻³ s⁻¹) of a law; F_drag = V_p k (u_f − v_p).
#[inline]
pub fn beta_over_solid_fraction(law: DragLaw, g: &DragInput) -> f64 {
    let d = g.diameter;
    let eta = g.viscosity;
    let eps = g.fluid_fraction;
    let phi = 1.0 - eps;
    // Each found only by the laws that use it.
    let stokes = || 18.0 * eta / (d * d);
    // Reynolds number on the superficial slip ε_f|u − v|.
    let re_superficial = || eps * g.fluid_density * d * g.slip_speed / eta;
    match law {
        DragLaw::Stokes => stokes(),
        DragLaw::SchillerNaumann => stokes() * schiller_naumann_correction(g.fluid_density * d * g.slip_speed / eta),
        DragLaw::WenYu => wen_yu(g),
        DragLaw::Gidaspow => {
            if eps <= GIDASPOW_SWITCH {
                ergun(g)
            } else {
                wen_yu(g)
            }
        }
        DragLaw::HuilinGidaspow => {
            // ψ = 1/2 + atan(150·1.75·(0.2 − Φ))/π: 1 when dilute (Wen–Yu), 0 when dense (Ergun).
            let psi = 0.5 + math::atan2(150.0 * 1.75 * (0.2 - phi), 1.0) / PI;
            (1.0 - psi) * ergun(g) + psi * wen_yu(g)
        }
        DragLaw::DiFelice => {
            // F = ½ C_D ρ_f (πd²/4) ε_f² |w| w ε_f^−χ, C_D = (0.63 + 4.8/√Re)²,
            // χ = 3.7 − 0.65 exp(−(1.5 − log10 Re)²/2), Re superficial.
            // C_D|w| is written as (0.63 √|w| + 4.8 √(η/(ε_f ρ_f d)))², finite at |w| = 0.
            let root = 0.63 * g.slip_speed.sqrt() + 4.8 * (eta / (eps * g.fluid_density * d)).sqrt();
            let cd_times_slip = root * root;
            let re_superficial = re_superficial();
            let chi = if re_superficial > 0.0 {
                let log10_re = math::ln(re_superficial) / std::f64::consts::LN_10;
                3.7 - 0.65 * math::exp(-0.5 * (1.5 - log10_re) * (1.5 - log10_re))
            } else {
                3.7
            };
            0.75 * cd_times_slip * g.fluid_density * math::pow(eps, 2.0 - chi) / d
        }
        DragLaw::Beetstra => {
            // F_d = 3πηd ε_f F(Φ, Re) w, so k = 18 η ε_f F / d²;
            // F = 10Φ/ε² + ε²(1 + 1.5√Φ) + 0.413 Re/(24ε²)·(1/ε + 3εΦ + 8.4 Re^−0.343)
            //     / (1 + 10^{3Φ} Re^{−(1+4Φ)/2}).
            let viscous = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * phi.sqrt());
            let re = re_superficial();
            let inertial = if re > 0.0 {
                0.413 * re / (24.0 * eps * eps) * (1.0 / eps + 3.0 * eps * phi + 8.4 * math::pow(re, -0.343))
                    / (1.0 + math::pow(10.0, 3.0 * phi) * math::pow(re, -(1.0 + 4.0 * phi) / 2.0))
            } else {
                0.0
            };
            stokes() * eps * (viscous + inertial)
        }
        DragLaw::CarmanKozeny => {
            // Per unit mass 3ηv_f/(2αρ_p d²) → per unit volume k = 3η/(2αd²),
            // α = ε_f³/(C Φ²).
            let alpha = eps * eps * eps / (CARMAN_KOZENY_C * phi * phi);
            3.0 * eta / (2.0 * alpha * d * d)
        }
    }
}

/// β_d (kg m⁻³ s⁻¹) of a law, as physics.md §1 defines it.
pub fn beta(law: DragLaw, g: &DragInput) -> f64 {
    (1.0 - g.fluid_fraction) * beta_over_solid_fraction(law, g)
}

/// The drag coefficient of one particle, c = V_p β_d/(1 − ε_f) (kg/s):
/// F_drag = c (u_f − v_p), and m/c is the drag relaxation time.
#[inline]
pub fn particle_drag_coefficient(law: DragLaw, g: &DragInput) -> f64 {
    let volume = PI * g.diameter * g.diameter * g.diameter / 6.0;
    volume * beta_over_solid_fraction(law, g)
}

/// Wen & Yu (1966): β = ¾ C_D ρ_f |w| ε_f Φ/d · ε_f^−2.65, C_D from
/// Schiller–Naumann on Re = ε_f ρ_f d |w|/η, so k = 18η/d² · (C_D Re/24) · ε_f^−2.65.
fn wen_yu(g: &DragInput) -> f64 {
    let eps = g.fluid_fraction;
    let re = eps * g.fluid_density * g.diameter * g.slip_speed / g.viscosity;
    18.0 * g.viscosity / (g.diameter * g.diameter) * schiller_naumann_correction(re) * math::pow(eps, -WEN_YU_EXPONENT)
}

/// Ergun (1952) as in Gidaspow (1994): β = 150 Φ² η/(ε_f d²) + 1.75 Φ ρ_f |w|/d.
fn ergun(g: &DragInput) -> f64 {
    let eps = g.fluid_fraction;
    let phi = 1.0 - eps;
    let d = g.diameter;
    150.0 * phi * g.viscosity / (eps * d * d) + 1.75 * g.fluid_density * g.slip_speed / d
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

    #[test]
    fn stokes_is_three_pi_eta_d() {
        // c = V_p·18η/d² = (π/6)(1e-3)³ · 18·1/(1e-6) = 3π·1·1e-3 = 9.42478e-3 kg/s.
        for law in [DragLaw::Stokes, DragLaw::WenYu, DragLaw::DiFelice, DragLaw::Beetstra] {
            let c = particle_drag_coefficient(law, &input(1.0, 0.0));
            // Di Felice's C_D tends to 23.04/Re, not 24/Re: 4% low by construction.
            let tolerance = if law == DragLaw::DiFelice { 0.041 } else { 1e-12 };
            assert!(close(c, 3.0 * PI * 1e-3, tolerance), "{law:?}: {c}");
        }
    }

    #[test]
    fn schiller_naumann_at_re_one() {
        // slip 1e-3 m/s: Re = 1000·1e-3·1e-3/1 = 1e-3 → correction 1 + 0.15·1e-3^0.687
        // = 1 + 0.15·0.0086896 = 1.0013034; at Re = 1 (slip 1 m/s): 1.15.
        let k0 = beta_over_solid_fraction(DragLaw::SchillerNaumann, &input(1.0, 1e-3));
        assert!(close(k0, 18e6 * 1.0013034, 1e-6), "{k0}");
        let k1 = beta_over_solid_fraction(DragLaw::SchillerNaumann, &input(1.0, 1.0));
        assert!(close(k1, 18e6 * 1.15, 1e-12), "{k1}");
        // Newton regime: Re = 2000 → C_D Re/24 = 0.44·2000/24 = 36.667.
        assert!(close(schiller_naumann_correction(2000.0), 36.666_666_666_7, 1e-10));
    }

    #[test]
    fn wen_yu_hand_value() {
        // ε = 0.6, Stokes limit (slip 0): k = 18e6 · 0.6^−2.65.
        // ln 0.6 = −0.5108256, ×−2.65 = 1.3536879, e^ = 3.871678 → k = 6.969020e7;
        // β = 0.4 k = 2.787608e7.
        let b = beta(DragLaw::WenYu, &input(0.6, 0.0));
        assert!(close(b, 2.787608e7, 1e-6), "{b}");
    }

    #[test]
    fn ergun_and_gidaspow() {
        // ε = 0.5, slip 0.01: β = 150·0.25·1/(0.5·1e-6) + 1.75·0.5·1000·0.01/1e-3
        // = 7.5e7 + 8750 = 75_008_750.
        let b = beta(DragLaw::Gidaspow, &input(0.5, 0.01));
        assert!(close(b, 75_008_750.0, 1e-12), "{b}");
        // Above ε = 0.8 Gidaspow is Wen–Yu.
        let g = input(0.9, 0.0);
        assert_eq!(beta(DragLaw::Gidaspow, &g), beta(DragLaw::WenYu, &g));
    }

    #[test]
    fn huilin_blend_is_half_and_half_at_phi_point_two() {
        // Φ = 0.2: atan(0) = 0 → ψ = ½: β = (β_Ergun + β_WenYu)/2.
        // Ergun (slip 0): 150·0.04/(0.8·1e-6) = 7.5e6; Wen–Yu: 0.2·18e6·0.8^−2.65
        // = 3.6e6·1.806390 = 6.503004e6 → mean 7.001502e6.
        let b = beta(DragLaw::HuilinGidaspow, &input(0.8, 0.0));
        assert!(close(b, 7.001502e6, 1e-6), "{b}");
        // Dilute: the blend tends to Wen–Yu (ψ = ½ + atan(262.5·0.19)/π = 0.99362).
        let dilute = input(0.99, 0.0);
        let ratio = beta(DragLaw::HuilinGidaspow, &dilute) / beta(DragLaw::WenYu, &dilute);
        assert!(close(ratio, 1.0, 0.05), "{ratio}");
    }

    #[test]
    fn di_felice_hand_value() {
        // ε = 0.6, slip 0.1 m/s: Re = 0.6·1000·1e-3·0.1/1 = 0.06; √(η/(ερ_f d)) = √(1/0.6) = 1.2909944;
        // root = 0.63·√0.1 + 4.8·1.2909944 = 0.1992243 + 6.1967731 = 6.3959974; C_D|w| = 40.908776;
        // log10 0.06 = −1.2218487, (1.5 + 1.2218487)²/2 = 3.704230, e^−3.704230 = 0.024619 ⇒
        // χ = 3.7 − 0.65·0.024619 = 3.683998; ε^(2−χ) = 0.6^−1.683998 = e^{0.860229} = 2.363702;
        // k = 0.75·40.908776·1000·2.363702/1e-3 = 7.252212e7.
        let k = beta_over_solid_fraction(DragLaw::DiFelice, &input(0.6, 0.1));
        assert!(close(k, 7.252212e7, 1e-6), "{k}");
    }

    #[test]
    fn beetstra_hand_value() {
        // ε = 0.6, Φ = 0.4, slip 0: F = 10·0.4/0.36 + 0.36·(1 + 1.5·0.6324555)
        // = 11.111111 + 0.36·1.9486833 = 11.812637; k = 18e6·0.6·11.812637 = 1.2757648e8.
        let k = beta_over_solid_fraction(DragLaw::Beetstra, &input(0.6, 0.0));
        assert!(close(k, 1.2757648e8, 1e-7), "{k}");
    }

    #[test]
    fn carman_kozeny_as_the_paper() {
        // Φ = 0.6: α = 0.4³/(44.4·0.36) = 0.064/15.984 = 4.004004e-3;
        // k = 3·1/(2·4.004004e-3·1e-6) = 3.746250e8.
        let k = beta_over_solid_fraction(DragLaw::CarmanKozeny, &input(0.4, 0.0));
        assert!(close(k, 3.74625e8, 1e-6), "{k}");
        // Per unit particle mass (ρ_p = 2500): 3η/(2αρ_p d²) = k/ρ_p = 1.4985e5 s⁻¹ (P1).
        assert!(close(k / 2500.0, 1.4985e5, 1e-6));
    }

    /// Wen–Yu plus the mixture pressure gradient: a uniform suspension settles
    /// at U_Stokes·ε_f^4.65 in the zero-volume-flux frame (Richardson–Zaki).
    #[test]
    fn wen_yu_with_pressure_force_is_richardson_zaki() {
        let (rho_p, rho_f, eta, d, g) = (2500.0, 1000.0, 1.0, 1e-4, 9.81);
        let u_stokes = (rho_p - rho_f) * g * d * d / (18.0 * eta);
        let volume = PI * d * d * d / 6.0;
        for eps in [0.5, 0.6, 0.8, 0.95] {
            let phi = 1.0 - eps;
            // Particles settle at −V; zero net volume flux: ε u + Φ v = 0 → u = Φ V/ε.
            // Net of weight and the mixture pressure force −V_p∇p = V_p ρ_m g ẑ:
            // −V_p (ρ_p − ρ_m) g with ρ_m = ε ρ_f + Φ ρ_p.
            let rho_m = eps * rho_f + phi * rho_p;
            let net_body = volume * (rho_p - rho_m) * g;
            // Solve drag(V) = net_body for V by bisection (drag grows with V).
            let drag = |v: f64| {
                let slip = v / eps; // u − v = ΦV/ε + V = V/ε
                let c = particle_drag_coefficient(
                    DragLaw::WenYu,
                    &DragInput {
                        diameter: d,
                        fluid_fraction: eps,
                        viscosity: eta,
                        fluid_density: rho_f,
                        slip_speed: slip,
                    },
                );
                c * slip
            };
            let (mut lo, mut hi) = (0.0, u_stokes);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if drag(mid) > net_body {
                    hi = mid
                } else {
                    lo = mid
                }
            }
            let expected = u_stokes * math::pow(eps, 4.65);
            // Re ~ 1e-6 here: the Schiller–Naumann term adds < 1e-4 relative.
            assert!(close(lo, expected, 1e-4), "ε = {eps}: {lo} vs {expected}");
        }
    }
}
