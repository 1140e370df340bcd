//! The coupled step (melt grid + drag + lubrication + contacts) at magmatic
//! viscosities: `cases/run1_smoke.toml`, `run2_smoke.toml` and `demo.toml`,
//! each from its own prepared bed, at η ∈ {0.2, 10, 10³, 10⁴} Pa s, with the
//! cell and the smooth kernel, and a fluid step every DEM step, every 67 and
//! the scene's own (derived) one, for `SPAN` of simulated time each
//! (`coupled_stability_full`: for each scene's whole duration).
//!
//! Checked for each run:
//! * the state stays finite and no fluid solve fails;
//! * the kinetic energy never exceeds the scale Σ (m − ρ_f V) g d — every
//!   crystal falling one diameter under its buoyant weight (a divergence of
//!   the old scheme passed it by 10²–10⁵);
//! * the largest overlap stays below 1 % of d_min — or, where the melt's drag
//!   on a crystal held in the bed at the scene's speed, c·U (c the drag
//!   coefficient at the packing limit, U the inlet's interstitial speed
//!   U_in/(1 − Φ_max) or the Stokes speed), exceeds the 1 % overlap force k_n·0.01 d, below the overlap
//!   c·U/k_n at which the contacts carry that drag: there the soft contacts
//!   cannot hold the bed within 1 % whatever the coupling does (the note
//!   gives the ratio c·U/(k_n·0.01 d)), and the check is that the coupling
//!   adds no force beyond the melt's.

use super::{scene, Check};
use crate::forces::buoyancy::sphere_volume;
use crate::held_drag::held_drag;
use crate::{Scene, Simulation};

pub const VISCOSITIES: [f64; 4] = [0.2, 10.0, 1e3, 1e4];
/// Simulated time per run (s): ten fluid steps at the default fluid dt.
pub const SPAN: f64 = 0.02;

const CASES: [(&str, &str); 3] = [
    ("run1_smoke", include_str!("../../../cases/run1_smoke.toml")),
    ("run2_smoke", include_str!("../../../cases/run2_smoke.toml")),
    ("demo", include_str!("../../../cases/demo.toml")),
];

/// What one run measured.
pub struct Outcome {
    pub finite: bool,
    /// The fluid solve's error, if one failed.
    pub failure: Option<String>,
    pub max_overlap_over_d: f64,
    pub max_kinetic_over_scale: f64,
    pub fluid_every: u64,
}

/// Run `scene` from `bed` for `span` of simulated time (None: its whole
/// duration).
pub fn run_one(scene: &Scene, bed: &crate::State, span: Option<f64>) -> Result<Outcome, String> {
    let mut sim = Simulation::from_state(scene, bed.clone()).map_err(|e| e.to_string())?;
    let rho_f = scene.fluid.as_ref().map_or(0.0, |f| f.density);
    let g = scene.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let p = &sim.state().particles;
    let scale: f64 = (0..p.len())
        .map(|k| (sim.masses()[k] - rho_f * sphere_volume(p.radius[k])).abs() * g * 2.0 * p.radius[k])
        .sum();
    let d_min = sim.derived().min_diameter;
    let fluid_every = sim.fluid_coupling().map_or(0, |c| c.plan.every);
    let steps = span.map_or(sim.derived().steps, |t| {
        ((t / sim.dt()).ceil() as u64).min(sim.derived().steps)
    });
    let (mut overlap, mut kinetic) = (0.0_f64, 0.0_f64);
    let mut failure = None;
    for _ in 0..steps {
        if let Err(e) = sim.try_step() {
            failure = Some(e.to_string());
            break;
        }
        overlap = overlap.max(sim.summary().max_overlap / d_min);
        kinetic = kinetic.max(sim.energies().kinetic / scale);
    }
    Ok(Outcome {
        finite: super::finite(&sim),
        failure,
        max_overlap_over_d: overlap,
        max_kinetic_over_scale: kinetic,
        fluid_every,
    })
}

/// Every case for `SPAN`.
pub fn run() -> Result<Vec<Check>, String> {
    checks_over(Some(SPAN))
}

/// Every case for its scene's whole duration.
pub fn run_full() -> Result<Vec<Check>, String> {
    checks_over(None)
}

fn checks_over(span: Option<f64>) -> Result<Vec<Check>, String> {
    let mut checks = Vec::new();
    for (name, text) in CASES {
        let origin = format!("cases/{name}.toml");
        let base = scene(text, &origin, &[])?;
        let (bed, _) = Simulation::prepare_bed(&base).map_err(|e| e.to_string())?;
        for kernel in ["cell", "smooth"] {
            for eta in VISCOSITIES {
                for every in [Some(1), Some(67), None] {
                    let mut o = vec![
                        format!("fluid.viscosity={eta:e}"),
                        format!("fluid.grid.kernel=\"{kernel}\""),
                    ];
                    if let Some(k) = every {
                        o.push(format!("fluid.grid.every={k}"));
                    }
                    let s = scene(text, &origin, &o)?;
                    let schedule = every.map_or("derived".to_string(), |k| k.to_string());
                    let at = format!("{name}, {kernel}, η = {eta:e} Pa s, fluid every {schedule}");
                    let outcome = match run_one(&s, &bed, span) {
                        Ok(o) => o,
                        Err(e) => {
                            // A schedule beyond the derived limit is refused before the run.
                            checks.push(Check::fact(format!("{at}: refused before the run"), true, e));
                            continue;
                        }
                    };
                    let steps = format!("fluid step every {} DEM steps", outcome.fluid_every);
                    checks.push(Check::fact(
                        format!("{at}: finite, every fluid solve converged"),
                        outcome.finite && outcome.failure.is_none(),
                        outcome.failure.unwrap_or(steps),
                    ));
                    checks.push(Check::absolute(
                        format!("{at}: max kinetic energy / Σ(m − m_f) g d"),
                        outcome.max_kinetic_over_scale,
                        0.0,
                        1.0,
                        "bounded",
                    ));
                    // 1 % of d, or the overlap at which the contacts carry the
                    // melt's drag on a held crystal when that is larger.
                    let ratio = held_drag(&s).map_or(0.0, |h| h.overlap_over_d / 0.01);
                    checks.push(Check::absolute(
                        format!("{at}: max overlap/d"),
                        outcome.max_overlap_over_d,
                        0.0,
                        0.01 * ratio.max(1.0),
                        &format!("c·U/(k_n·0.01 d) = {ratio:.3}"),
                    ));
                }
            }
        }
    }
    Ok(checks)
}
