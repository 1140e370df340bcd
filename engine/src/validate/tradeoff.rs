//! The speed–accuracy trade of the lubrication integrators, measured on the
//! squeeze (sphere–wall) and bounce scenes: error vs dt and scheme, with the
//! wall time of each run (`mush validate --tradeoff`). Wall time is measured
//! here but never reaches a state.
//!
//! * Squeeze: error = max |h/h_exact − 1| over three decades of gap, against
//!   the analytic h0 exp(−t/T) (discretisation error plus an inertial lag
//!   ≤ 3e-3 T). The sweep runs with a softer contact spring than the
//!   validation (k_n = 1e-4 N/m instead of 0.1) so that the contact limit
//!   t_c/10 does not cap dt: the gap never closes (h ≥ 1e-7 m), so the spring
//!   never acts and only the film integrator is measured.
//! * Bounce: error = |e/e_dry − e_ref|, e_ref the same bounce at dt = t_c/1000
//!   with the pairwise scheme (converged to < 1e-3: the three schemes agree to
//!   5e-4 at t_c/200); the misfit to exp(−35/St) is kept beside it.
//!
//! Each run is repeated [`REPEATS`] times and its median wall time kept (the
//! runs are deterministic: every repeat gives the same bits).

use std::time::Instant;

use serde::Serialize;

use super::{bounce, set, squeeze};

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub scene: String,
    pub integrator: String,
    pub dt: f64,
    pub steps: u64,
    /// What `error` is measured against.
    pub error_kind: String,
    /// None when the scheme was refused at this dt.
    pub error: Option<f64>,
    /// Bounce only: |e/e_dry − exp(−35/St)| (model and discretisation together).
    pub fit_error: Option<f64>,
    /// Median over the repeats (s).
    pub wall_seconds: f64,
    pub note: String,
}

pub const SCHEMES: [&str; 3] = ["explicit", "pairwise_implicit", "conjugate_gradient"];

/// Runs per row; the median wall time is kept.
pub const REPEATS: usize = 3;

/// Squeeze time steps (s); T = 3.06 s, so dt/T from 3e-4 to 1.6e-2.
pub const SQUEEZE_DT: [f64; 6] = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2];

/// Contact stiffness of the squeeze sweep (N/m): t_c/10 = 0.072 s > every dt.
pub const SQUEEZE_SWEEP_KN: f64 = 1e-4;

/// Bounce time steps as dt = t_c/n.
pub const BOUNCE_STEPS_PER_CONTACT: [f64; 5] = [10.0, 25.0, 50.0, 100.0, 200.0];

/// Bounce Stokes numbers of the sweep.
pub const BOUNCE_STOKES: [f64; 2] = [50.0, 200.0];

/// Run `f` [`REPEATS`] times: its (last) result and the median wall time.
fn timed<T>(mut f: impl FnMut() -> T) -> (T, f64) {
    let mut walls = Vec::with_capacity(REPEATS);
    let mut result = None;
    for _ in 0..REPEATS {
        let start = Instant::now();
        result = Some(f());
        walls.push(start.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    (result.expect("REPEATS > 0"), walls[REPEATS / 2])
}

pub fn table() -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for dt in SQUEEZE_DT {
        for scheme in SCHEMES {
            let o = set(&[
                &format!("lubrication.integrator={scheme}"),
                &format!("numerics.dt={dt:e}"),
                &format!("contact.kn={SQUEEZE_SWEEP_KN:e}"),
            ]);
            let (result, wall) = timed(|| squeeze::squeeze(false, &o));
            rows.push(match result {
                Ok(r) => Row {
                    scene: "squeeze sphere–wall".into(),
                    integrator: scheme.into(),
                    dt,
                    steps: r.steps,
                    error_kind: "max |h/h_exact − 1|, 3 decades".into(),
                    error: Some(r.max_error),
                    fit_error: None,
                    wall_seconds: wall,
                    note: format!("dt/T = {:.1e}", dt / r.closure_time),
                },
                Err(e) => refused("squeeze sphere–wall", scheme, dt, wall, e),
            });
        }
    }
    for st in BOUNCE_STOKES {
        let reference = bounce::rebound(
            st,
            &set(&[
                "lubrication.integrator=pairwise_implicit",
                "numerics.steps_per_contact=1000",
            ]),
        )?
        .0;
        for steps_per_contact in BOUNCE_STEPS_PER_CONTACT {
            for scheme in SCHEMES {
                let o = set(&[
                    &format!("lubrication.integrator={scheme}"),
                    &format!("numerics.steps_per_contact={steps_per_contact}"),
                ]);
                let (result, wall) = timed(|| bounce::rebound(st, &o));
                let dt = bounce_dt(&o)?;
                let scene = format!("bounce St = {st}");
                rows.push(match result {
                    Ok((e, steps)) => Row {
                        scene,
                        integrator: scheme.into(),
                        dt,
                        steps,
                        error_kind: "|e/e_dry − e_ref|, e_ref at dt = t_c/1000".into(),
                        error: Some((e - reference).abs()),
                        fit_error: Some((e - bounce::gondret_fit(st)).abs()),
                        wall_seconds: wall,
                        note: format!("e/e_dry = {e:.4} (e_ref = {reference:.4}), dt = t_c/{steps_per_contact}"),
                    },
                    Err(e) => refused(&scene, scheme, dt, wall, e),
                });
            }
        }
    }
    Ok(rows)
}

fn bounce_dt(overrides: &[String]) -> Result<f64, String> {
    let mut o = overrides.to_vec();
    o.push("lubrication.integrator=pairwise_implicit".into());
    let s = super::scene(bounce::SCENE, "cases/validate_bounce.toml", &o)?;
    Ok(super::simulation(&s)?.dt())
}

fn refused(scene: &str, scheme: &str, dt: f64, wall: f64, message: String) -> Row {
    Row {
        scene: scene.into(),
        integrator: scheme.into(),
        dt,
        steps: 0,
        error_kind: String::new(),
        error: None,
        fit_error: None,
        wall_seconds: wall,
        note: message,
    }
}
