//! The scene's melt-force sections, `[drag]` and `[lubrication]`, with their
//! validation (documented key by key in docs/scene.md). They sit next to
//! `[fluid]`, whose density, viscosity and imposed velocity they use.

use serde::{Deserialize, Serialize};

pub use crate::forces::drag::DragLaw;
use crate::scene::Scene;

/// `[drag]`: the drag law, the fluid fraction it sees, and its integrator.
/// Only read when the scene has a `[fluid]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Drag {
    /// Drag on/off (off only for lubrication-only numerical experiments).
    #[serde(default = "default_true")]
    pub enabled: bool,
    #[serde(default)]
    pub law: DragLaw,
    /// Fluid fraction ε_f at every particle in a scene without a fluid grid
    /// (a scene constant; 1 = a lone sphere).
    #[serde(default = "default_fluid_fraction")]
    pub fluid_fraction: f64,
    #[serde(default)]
    pub integrator: DragIntegrator,
}

impl Default for Drag {
    fn default() -> Self {
        Drag {
            enabled: true,
            law: DragLaw::default(),
            fluid_fraction: default_fluid_fraction(),
            integrator: DragIntegrator::default(),
        }
    }
}

fn default_fluid_fraction() -> f64 {
    1.0
}

/// How drag is advanced over a step (physics.md §2).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum DragIntegrator {
    /// F = c (u_f − v) at the start of the step; stable only for dt < 2 m/c.
    Explicit,
    /// Backward Euler: the drag at the end-of-step velocity.
    Implicit,
    /// The exact relaxation towards u_f + terminal slip under the step's other forces.
    #[default]
    Exponential,
}

/// `[lubrication]`: the film forces between close surfaces.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Lubrication {
    /// On/off switch (the paper's paired runs differ only here).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Roughness h_min: the film never acts as thinner than this.
    #[serde(default = "default_min_gap")]
    pub min_gap: Length,
    /// Cutoff h_max: no lubrication beyond this gap.
    #[serde(default = "default_cutoff")]
    pub cutoff: Length,
    /// Contact-film ratio α: while surfaces overlap the film acts at
    /// h_c = α·max(δ_a, δ), δ_a = v_a √(m*/k_n) from the largest closing
    /// speed v_a since the film formed; unset, it acts at `min_gap`.
    #[serde(default)]
    pub contact_film: Option<f64>,
    /// Include particle–wall films.
    #[serde(default = "default_true")]
    pub walls: bool,
    #[serde(default)]
    pub integrator: LubricationIntegrator,
    /// Residual, relative to the step's forces (melt/implicit.rs), at which
    /// the conjugate-gradient solve stops.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Iteration cap of the conjugate-gradient solve.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
}

impl Default for Lubrication {
    fn default() -> Self {
        Lubrication {
            enabled: true,
            min_gap: default_min_gap(),
            cutoff: default_cutoff(),
            contact_film: None,
            walls: true,
            integrator: LubricationIntegrator::default(),
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
        }
    }
}

fn default_true() -> bool {
    true
}
/// 10⁻³ (R1 + R2): physics.md §1's default roughness, before calibration.
fn default_min_gap() -> Length {
    Length::Relative(1e-3)
}
/// h_max = a (j = 1 in the paper's notation).
fn default_cutoff() -> Length {
    Length::Relative(1.0)
}
fn default_tolerance() -> f64 {
    1e-6
}
fn default_max_iterations() -> u32 {
    500
}

/// A length either in metres or relative to the pair's size: for `min_gap`
/// relative to R1 + R2 (2R for a wall), for `cutoff` relative to the mean
/// radius a = (R1 + R2)/2 (R for a wall). Written `{ relative = 1e-3 }` or
/// `{ absolute = 2e-7 }`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Length {
    Relative(f64),
    Absolute(f64),
}

impl Length {
    /// The length in metres for a pair whose reference size is `scale` (m).
    pub fn metres(&self, scale: f64) -> f64 {
        match *self {
            Length::Relative(f) => f * scale,
            Length::Absolute(h) => h,
        }
    }
}

/// How lubrication is advanced over a step (physics.md §2).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LubricationIntegrator {
    /// F = −K w at the start of the step; stable only for dt < 2 m*/c_n(h_min).
    Explicit,
    /// Each pair a backward-Euler dashpot on its own (others' forces predicted);
    /// refused where films in series would be wrong by more than 2 %.
    PairwiseImplicit,
    /// Backward Euler on the whole resistance system, solved by conjugate gradients.
    #[default]
    ConjugateGradient,
}

/// Checks of the melt sections that need no derived quantities.
pub(crate) fn validate(scene: &Scene) -> Result<(), String> {
    if let Some(f) = &scene.fluid {
        if f.velocity.iter().any(|v| !v.is_finite()) {
            return Err(format!("fluid.velocity = {:?} must be finite (m/s)", f.velocity));
        }
    }
    if let Some(d) = &scene.drag {
        if scene.fluid.is_none() {
            return Err(
                "[drag] is given but there is no [fluid]; add [fluid] density and viscosity or remove [drag]".into(),
            );
        }
        if !(d.fluid_fraction > 0.0 && d.fluid_fraction <= 1.0) {
            return Err(format!(
                "drag.fluid_fraction = {} is not valid; a fluid fraction lies in (0, 1]",
                d.fluid_fraction
            ));
        }
        if d.law == DragLaw::CarmanKozeny && d.fluid_fraction == 1.0 {
            return Err("drag.law = \"carman_kozeny\" gives no drag at fluid_fraction = 1; set drag.fluid_fraction below 1 (the form holds for Φ ≳ 0.3)".into());
        }
    }
    if let Some(l) = &scene.lubrication {
        if l.enabled && scene.fluid.is_none() {
            return Err("[lubrication] is enabled but there is no [fluid] to give its viscosity; add [fluid] or set lubrication.enabled = false".into());
        }
        for (key, length) in [("lubrication.min_gap", l.min_gap), ("lubrication.cutoff", l.cutoff)] {
            let v = match length {
                Length::Relative(v) | Length::Absolute(v) => v,
            };
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{key} = {v} is not valid; it must be a positive length"));
            }
        }
        if let (Length::Absolute(h_min), Length::Absolute(h_max)) = (l.min_gap, l.cutoff) {
            if h_min >= h_max {
                return Err(format!(
                    "lubrication.min_gap = {h_min} m must be smaller than lubrication.cutoff = {h_max} m"
                ));
            }
        }
        if let Some(alpha) = l.contact_film {
            if !(alpha > 0.0 && alpha.is_finite()) {
                return Err(format!(
                    "lubrication.contact_film = {alpha} is not valid; it is a positive ratio h_c/δ_a"
                ));
            }
            if l.integrator == LubricationIntegrator::Explicit {
                return Err("lubrication.contact_film needs an implicit film scheme (the trapped film is thinner than min_gap, beyond the explicit scheme's checked limit); use integrator = \"pairwise_implicit\" or \"conjugate_gradient\"".into());
            }
        }
        if !(l.tolerance > 0.0 && l.tolerance < 1.0) {
            return Err(format!(
                "lubrication.tolerance = {} is not valid; use 0 < tolerance < 1",
                l.tolerance
            ));
        }
        if l.max_iterations == 0 {
            return Err("lubrication.max_iterations = 0 is not valid; allow at least one iteration".into());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::scene::Scene;

    const BASE: &str = r#"
        name = "t"
        [domain]
        dimension = 3
        lo = [0, 0, 0]
        hi = [0.01, 0.01, 0.01]
        [[species]]
        name = "a"
        density = 2500
        diameter = 1e-3
        [[initial.region]]
        kind = "list"
        species = "a"
        particles = [[0.005, 0.005, 0.005, 1e-3]]
        [contact]
        kn = 10
        en = 0.7
        friction = 0.3
    "#;

    #[test]
    fn melt_sections_parse_with_defaults() {
        let text = format!(
            "{BASE}\n[fluid]\ndensity = 1000\nviscosity = 10\nvelocity = [0, 1e-3, 0]\n[drag]\nlaw = \"di_felice\"\n\
             [lubrication]\nmin_gap = {{ absolute = 1e-7 }}\n"
        );
        let s = Scene::from_toml_str(&text, "t", &[]).unwrap();
        let l = s.lubrication.as_ref().unwrap();
        assert!(l.enabled);
        assert_eq!(l.min_gap, super::Length::Absolute(1e-7));
        assert_eq!(l.cutoff, super::Length::Relative(1.0));
        assert_eq!(s.drag.as_ref().unwrap().law, super::DragLaw::DiFelice);
        // The canonical TOML round-trips.
        assert_eq!(Scene::from_toml_str(&s.to_toml(), "t", &[]).unwrap(), s);
    }

    #[test]
    fn contact_film_needs_a_positive_ratio_and_an_implicit_scheme() {
        let melt = format!("{BASE}\n[fluid]\ndensity = 1000\nviscosity = 1\n[lubrication]\n");
        let s = Scene::from_toml_str(&format!("{melt}contact_film = 0.12\n"), "t", &[]).unwrap();
        assert_eq!(s.lubrication.unwrap().contact_film, Some(0.12));
        let e = Scene::from_toml_str(&format!("{melt}contact_film = 0.0\n"), "t", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("lubrication.contact_film = 0"), "{e}");
        let e = Scene::from_toml_str(
            &format!("{melt}contact_film = 0.12\nintegrator = \"explicit\"\n"),
            "t",
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("needs an implicit film scheme"), "{e}");
    }

    #[test]
    fn lubrication_without_melt_is_refused() {
        let e = Scene::from_toml_str(&format!("{BASE}\n[lubrication]\n"), "t", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("no [fluid]"), "{e}");
        let e = Scene::from_toml_str(
            &format!("{BASE}\n[fluid]\ndensity = 1000\nviscosity = 1\n[drag]\nfluid_fraction = 1.5\n"),
            "t",
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("drag.fluid_fraction"), "{e}");
    }
}
