//! Whether a scene's contacts can hold a crystal against the melt's drag.
//!
//! A crystal held in a bed at the packing limit while the melt passes it at
//! the scene's speed U (the inlet's interstitial speed U_in/(1 − Φ_max), or
//! without an inlet the Stokes speed of the largest crystal) feels the drag
//! c·U, c the drag law's coefficient at Φ_max. Linear contacts carry it at
//! the overlap c·U/k_n; where that exceeds 1 % of d the bed cannot be held
//! within 1 % of d whatever the coupling does: it moves with the melt, and
//! where it is held (floor, inlet) the overlaps are set by c·U/k_n.

use crate::forces::drag::{particle_drag_coefficient, DragInput};
use crate::Scene;

/// The overlap a held crystal's contacts need to carry the melt's drag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldDrag {
    /// c·U (N).
    pub force: f64,
    /// U, the melt's interstitial speed past the crystal (m/s).
    pub speed: f64,
    /// c·U/(k_n d): the overlap over the diameter at the scene's k_n.
    pub overlap_over_d: f64,
    /// The k_n that carries c·U at 1 % of d (N/m).
    pub stiffness_for_one_percent: f64,
}

/// The largest crystal held at the packing limit; None without a melt grid.
pub fn held_drag(scene: &Scene) -> Option<HeldDrag> {
    let fluid = scene.fluid.as_ref()?;
    let grid = fluid.grid.as_ref()?;
    let d = scene
        .species
        .iter()
        .flat_map(|s| s.diameter.diameters().unwrap_or_default())
        .fold(0.0, f64::max);
    let law = scene.drag.clone().unwrap_or_default().law;
    let c = particle_drag_coefficient(
        law,
        &DragInput {
            diameter: d,
            fluid_fraction: 1.0 - grid.packing_limit,
            viscosity: fluid.viscosity,
            fluid_density: fluid.density,
            slip_speed: 0.0,
        },
    );
    let buoyant = scene
        .species
        .iter()
        .map(|s| (s.density - fluid.density).abs())
        .fold(0.0, f64::max);
    let gravity = scene.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let stokes = buoyant * gravity * d * d / (18.0 * fluid.viscosity);
    let inlet = grid.inlet.iter().map(|i| i.speed).fold(0.0, f64::max) / (1.0 - grid.packing_limit);
    let speed = if inlet > 0.0 { inlet } else { stokes };
    let force = c * speed;
    Some(HeldDrag {
        force,
        speed,
        overlap_over_d: force / (scene.contact.kn * d),
        stiffness_for_one_percent: force / (0.01 * d),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// run2_smoke's crystals (d ≤ 4.2 mm) over its inlet (0.023 m/s) at
    /// η = 10 Pa s, Φ_max = 0.64: Gidaspow's dense (Ergun) branch per
    /// particle, c = V_p β/Φ with β = 150 Φ² η/(ε d²) + 1.75 Φ ρ_f |u|/d
    /// (|u| = 0 here), so c = 150 Φ η V_p/(ε d²) = 150 · 0.64 · 10 ·
    /// 3.879e-8 / (0.36 · 1.764e-5) = 5.864 kg/s, U = 0.023/0.36 =
    /// 0.06389 m/s, c·U = 0.3747 N against k_n · 0.01 d = 0.042 N.
    #[test]
    fn run2s_bed_at_ten_pascal_seconds_needs_nine_times_stiffer_contacts() {
        let text = include_str!("../../cases/run2_smoke.toml");
        let scene = Scene::from_toml_str(text, "run2_smoke.toml", &["fluid.viscosity=10".into()]).unwrap();
        let h = held_drag(&scene).unwrap();
        let d: f64 = 4.2e-3;
        let volume = std::f64::consts::PI / 6.0 * d.powi(3);
        let c = 150.0 * 0.64 * 10.0 * volume / (0.36 * d * d);
        let speed = 0.023 / 0.36;
        assert!((h.speed - speed).abs() < 1e-12 * speed, "{h:?}");
        assert!((h.force - c * speed).abs() < 1e-9 * c * speed, "{h:?} vs {}", c * speed);
        assert!((h.overlap_over_d - c * speed / (1000.0 * d)).abs() < 1e-9, "{h:?}");
    }
}
