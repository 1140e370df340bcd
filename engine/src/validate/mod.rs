//! The one registry of validations: each runs its scenes (from
//! `cases/validate_*.toml`, compiled in so `mush validate` works from any
//! directory, or built in code) and returns what it measured next to what
//! theory or a published number expects, with its error and the tolerance it
//! must meet. `mush validate` prints them and `mush validate --write FILE`
//! writes each one's table into FILE between its markers ([`sections`]);
//! quick ones also run in `cargo test`.
//!
//! A new validation is one module with a `run` and one line in [`all`].

pub mod batch_settling;
pub mod bed;
pub mod bounce;
pub mod channel;
pub mod coupled_stability;
pub mod ergun;
pub mod extremes;
pub mod fluidisation;
pub mod sections;
pub mod settling;
pub mod settling_in_a_box;
pub mod squeeze;
pub mod stacks;
pub mod tradeoff;
pub mod wall_cells;

use serde::Serialize;

use crate::{Scene, Simulation};

/// One measured quantity against its expectation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What was measured, e.g. "terminal speed, Stokes, exponential drag".
    pub quantity: String,
    pub measured: f64,
    pub expected: f64,
    /// |measured − expected| / |expected| when `relative`, else absolute.
    pub error: f64,
    pub tolerance: f64,
    pub relative: bool,
    pub passed: bool,
    /// Unit or remark.
    pub note: String,
}

impl Check {
    pub fn relative(quantity: impl Into<String>, measured: f64, expected: f64, tolerance: f64, note: &str) -> Check {
        let error = ((measured - expected) / expected).abs();
        Check {
            quantity: quantity.into(),
            measured,
            expected,
            error,
            tolerance,
            relative: true,
            passed: error <= tolerance,
            note: note.into(),
        }
    }

    pub fn absolute(quantity: impl Into<String>, measured: f64, expected: f64, tolerance: f64, note: &str) -> Check {
        let error = (measured - expected).abs();
        Check {
            quantity: quantity.into(),
            measured,
            expected,
            error,
            tolerance,
            relative: false,
            passed: error <= tolerance,
            note: note.into(),
        }
    }

    /// A yes/no fact (e.g. "refused with the limit in the message").
    pub fn fact(quantity: impl Into<String>, holds: bool, note: impl Into<String>) -> Check {
        Check {
            quantity: quantity.into(),
            measured: holds as u8 as f64,
            expected: 1.0,
            error: (!holds) as u8 as f64,
            tolerance: 0.0,
            relative: false,
            passed: holds,
            note: note.into(),
        }
    }
}

/// A validation: a name for the command line, what it shows, and its run.
pub struct Validation {
    pub name: &'static str,
    pub about: &'static str,
    pub run: fn() -> Result<Vec<Check>, String>,
    /// Long (tens of minutes on two cores): run only when named or with
    /// `mush validate --long`.
    pub long: bool,
}

impl Validation {
    pub const fn new(name: &'static str, about: &'static str, run: fn() -> Result<Vec<Check>, String>) -> Self {
        Validation {
            name,
            about,
            run,
            long: false,
        }
    }

    pub const fn long(name: &'static str, about: &'static str, run: fn() -> Result<Vec<Check>, String>) -> Self {
        Validation {
            name,
            about,
            run,
            long: true,
        }
    }
}

/// Every validation, in the order `mush validate` runs them.
pub fn all() -> &'static [Validation] {
    REGISTRY
}

/// The registry: one line per validation.
#[rustfmt::skip]
const REGISTRY: &[Validation] = {
    use Validation as V;
    &[
        V::new("settling", "one sphere settling in a quiescent melt: Stokes speed (Re ≈ 1e-3) and Schiller–Naumann (Re ≈ 4), each drag integrator", settling::run),
        V::new("squeeze", "sphere–wall and sphere–sphere pressed by a constant force: exponential gap closure over three decades", squeeze::run),
        V::new("stacks", "2 and 5 spheres stacked on the floor through melt films, η = 1e-3…1e4 Pa s, dt at the contact limit: every gap against its own quasi-static ODE", stacks::run),
        V::new("bed", "a 24-sphere lubricated bed creeping on the floor, η = 1e-3…1e4 Pa s: the default film scheme against a converged global solve, 1 = 2 threads", bed::run),
        V::new("bounce", "sphere on a wall in a viscous melt: e/e_dry vs St against the Gondret fit exp(−35/St), over approach overlaps 0.3–2 % of d and speeds 0.05–0.5 m/s", bounce::run),
        V::new("poiseuille", "plane Poiseuille flow on the melt grid: the closed-form profile on 8–128 cells across, second order, 2D = 3D", channel::poiseuille_checks),
        V::new("brinkman", "the channel filled with a fixed porous medium: the Brinkman profile on 16–256 cells across and its Darcy core", channel::brinkman_checks),
        V::new("ergun", "a fixed packed bed of spheres deposited on the grid: the Ergun (1952) pressure drop at Re_p = 0.03…0.9, three kernels", ergun::run),
        V::new("batch_settling", "uniform suspension settling in a closed box, coupled to the melt on a grid: U/U_Stokes vs ε_f = 0.5…0.95 against Richardson–Zaki ε_f^4.65 (Wen–Yu)", batch_settling::run),
        V::new("wall_cells", "the batch-settling suspension at ε_f = 0.6 in every cell row and cell, floor, lid, inlet and outlet rows included: 2D and 3D, both kernels, within 5 % of Richardson–Zaki relative to the mixture's flux, in periodic and closed boxes", wall_cells::run),
        V::new("settling_in_a_box", "the lone settling sphere with its melt solved on a grid agrees with the grid-free speed for cells of 10 and 20 diameters", settling_in_a_box::run),
        V::new("fluidisation", "a crystal bed on an inlet floor: fixed-bed pressure drop of the drag law below U_mf, at rest at 0.8 U_mf, lifting at 1.2 U_mf with the drop carrying its weight", fluidisation::run),
        V::new("coupled_stability", "the coupled step (grid + drag + films + contacts) on run1_smoke, run2_smoke and demo at η = 0.2…1e4 Pa s, both kernels, a fluid step every 1, 67 and the derived number of DEM steps: finite, bounded energy, overlaps < 1 % of d", coupled_stability::run),
        V::long("coupled_stability_full", "coupled_stability for each scene's whole duration (run1_smoke 0.05 s, run2_smoke 0.1 s, demo 1 s)", coupled_stability::run_full),
        V::long("coupled_stability_stiff", "coupled_stability on run2_smoke and demo where the shipped contacts cannot hold a crystal against the inlet's drag (η ≥ 10 Pa s), with k_n = 4 c·U/(0.01 d) and the bed prepared at it, for 0.01 s: overlaps < 1 % of d", coupled_stability::run_stiff),
        V::new("extremes", "η ∈ {10, 1e3, 1e4} Pa s, d ∈ {1e-4, 5e-3} m, a bed at Φ/Φmax = 0.99999: stable implicit, explicit refused", extremes::run),
    ]
};

pub fn find(name: &str) -> Option<&'static Validation> {
    all().iter().find(|v| v.name == name)
}

/// A validation scene from `cases/`, with `key=value` overrides.
pub(crate) fn scene(text: &str, origin: &str, overrides: &[String]) -> Result<Scene, String> {
    Scene::from_toml_str(text, origin, overrides).map_err(|e| e.to_string())
}

pub(crate) fn simulation(scene: &Scene) -> Result<Simulation, String> {
    Simulation::new(scene).map_err(|e| e.to_string())
}

/// `a=b` overrides from string slices.
pub(crate) fn set(pairs: &[&str]) -> Vec<String> {
    pairs.iter().map(|s| s.to_string()).collect()
}

/// Whether every position and velocity of a simulation is finite.
pub(crate) fn finite(sim: &Simulation) -> bool {
    let p = &sim.state().particles;
    p.position
        .iter()
        .chain(&p.velocity)
        .all(|v| v.iter().all(|c| c.is_finite()))
}
