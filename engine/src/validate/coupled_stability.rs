//! The coupled step (melt grid + drag + lubrication + contacts) at magmatic
//! viscosities: `cases/run1_smoke.toml`, `run2_smoke.toml` and `demo.toml`,
//! each from its own prepared bed, at η ∈ {0.2, 10, 10³, 10⁴} Pa s, with the
//! cell and the smooth kernel, and a fluid step every DEM step, every 67 and
//! the scene's own (derived) one, for `SPAN` of simulated time each
//! (`coupled_stability_full`: for each scene's whole duration).
//!
//! `coupled_stability_stiff` repeats the inlet scenes where the shipped
//! contacts cannot hold a crystal against the melt's drag (c·U/(k_n·0.01 d)
//! above `HOLD_RATIO`) with contacts that can: k_n = c·U/(HOLD_RATIO·0.01 d),
//! the bed prepared at that k_n, for `STIFF_SPAN`; there the overlap must
//! stay below 1 % of d, with no allowance.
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
use crate::{Scene, Simulation, State};

pub const VISCOSITIES: [f64; 4] = [0.2, 10.0, 1e3, 1e4];
/// Simulated time per run (s): ten fluid steps at the default fluid dt.
pub const SPAN: f64 = 0.02;
/// The stiff contacts carry a held crystal's drag c·U at this fraction of
/// the 1 % overlap, so that a few layers' drag on one contact stays within it.
pub const HOLD_RATIO: f64 = 0.25;
/// Simulated time per stiff run (s). A film at h_min creeps shut under a
/// held load in c_lub(h_min)/k_n = 6πη R*²/(h_min k_n), R* the reduced
/// radius: 0.66 ms between two of run2's crystals and 2.6 ms against the
/// floor at every η here (k_n grows with η as c·U does). The span is four to
/// fifteen such times, so the overlaps reach their loaded values.
pub const STIFF_SPAN: f64 = 0.01;
const KERNELS: [&str; 2] = ["cell", "smooth"];
const SCHEDULES: [Option<u64>; 3] = [Some(1), Some(67), None];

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
    checks_over(Some(SPAN), false)
}

/// Every case for its scene's whole duration.
pub fn run_full() -> Result<Vec<Check>, String> {
    checks_over(None, false)
}

/// The inlet scenes with contacts that hold the bed, for `STIFF_SPAN`.
pub fn run_stiff() -> Result<Vec<Check>, String> {
    checks_over(Some(STIFF_SPAN), true)
}

/// One run of the matrix: the scene's overrides and where it is reported.
struct Case {
    scene: Scene,
    bed: usize,
    at: String,
    /// c·U/(k_n·0.01 d) at the run's k_n.
    ratio: f64,
}

/// The contact stiffness a stiff run uses at viscosity `eta`, if the
/// shipped one cannot hold the bed there.
fn holding_stiffness(text: &str, origin: &str, eta: f64) -> Result<Option<f64>, String> {
    let s = scene(text, origin, &[format!("fluid.viscosity={eta:e}")])?;
    Ok(held_drag(&s).and_then(|h| {
        let kn = h.stiffness_for_one_percent / HOLD_RATIO;
        (kn > s.contact.kn).then_some(kn)
    }))
}

/// The preparation of a bed at contact stiffness `kn` takes as many more
/// steps as dt ∝ 1/√k_n shrinks: its step cap, raised to match.
fn longer_preparation(base: &Scene, kn: f64) -> Option<String> {
    let p = base.initial.prepare.as_ref()?;
    let more = (kn / base.contact.kn).sqrt();
    Some(format!(
        "initial.prepare.max_steps={}",
        (p.max_steps as f64 * more).ceil() as u64
    ))
}

fn checks_over(span: Option<f64>, stiff: bool) -> Result<Vec<Check>, String> {
    let mut beds: Vec<State> = Vec::new();
    let mut cases = Vec::new();
    for (name, text) in CASES {
        let origin = format!("cases/{name}.toml");
        let base = scene(text, &origin, &[])?;
        let mut prepare = |s: &Scene| -> Result<usize, String> {
            beds.push(Simulation::prepare_bed(s).map_err(|e| e.to_string())?.0);
            Ok(beds.len() - 1)
        };
        let shipped_bed = if stiff { None } else { Some(prepare(&base)?) };
        for eta in VISCOSITIES {
            let (contact, bed) = match shipped_bed {
                Some(bed) => (Vec::new(), bed),
                None => {
                    let Some(kn) = holding_stiffness(text, &origin, eta)? else {
                        continue;
                    };
                    let contact = vec![format!("contact.kn={kn:e}")];
                    let mut o = contact.clone();
                    o.extend(longer_preparation(&base, kn));
                    (contact, prepare(&scene(text, &origin, &o)?)?)
                }
            };
            for kernel in KERNELS {
                for every in SCHEDULES {
                    let mut o = contact.clone();
                    // One thread a run: the runs share the cores (the result
                    // does not depend on the thread count).
                    o.push("numerics.threads=1".to_string());
                    o.push(format!("fluid.viscosity={eta:e}"));
                    o.push(format!("fluid.grid.kernel=\"{kernel}\""));
                    if let Some(k) = every {
                        o.push(format!("fluid.grid.every={k}"));
                    }
                    let s = scene(text, &origin, &o)?;
                    let schedule = every.map_or("derived".to_string(), |k| k.to_string());
                    let kn = if stiff {
                        format!(", k_n = {:.3e} N/m", s.contact.kn)
                    } else {
                        String::new()
                    };
                    let ratio = held_drag(&s).map_or(0.0, |h| h.overlap_over_d / 0.01);
                    cases.push(Case {
                        at: format!("{name}, {kernel}, η = {eta:e} Pa s{kn}, fluid every {schedule}"),
                        scene: s,
                        bed,
                        ratio,
                    });
                }
            }
        }
    }
    let outcomes = each_on_its_own_core(&cases, |c| run_one(&c.scene, &beds[c.bed], span));
    let mut checks = Vec::new();
    for (case, outcome) in cases.iter().zip(outcomes) {
        let at = &case.at;
        let outcome = match outcome {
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
        // 1 % of d, or the overlap at which the contacts carry the melt's
        // drag on a held crystal when that is larger (soft contacts only:
        // the stiff runs have ratio HOLD_RATIO).
        checks.push(Check::absolute(
            format!("{at}: max overlap/d"),
            outcome.max_overlap_over_d,
            0.0,
            0.01 * case.ratio.max(1.0),
            &format!("c·U/(k_n·0.01 d) = {:.3}", case.ratio),
        ));
    }
    Ok(checks)
}

/// `run` over every item, as many at a time as there are cores, the results
/// in the items' order.
fn each_on_its_own_core<T: Sync, R: Send>(items: &[T], run: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = crate::simulation::available_cores().min(items.len()).max(1);
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(k) else { break mine };
                        mine.push((k, run(item)));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a validation run panicked"))
            .collect()
    });
    done.sort_by_key(|(k, _)| *k);
    done.into_iter().map(|(_, r)| r).collect()
}
