//! The quick melt-force validations of `mush validate`, as tests: each check
//! states its tolerance (see the validation's module doc for why).

use mush_engine::validate;

fn assert_passes(name: &str) {
    let v = validate::find(name).unwrap();
    let checks = (v.run)().unwrap_or_else(|e| panic!("{name}: {e}"));
    for c in &checks {
        println!(
            "{name}: {} measured {:e} expected {:e} error {:e} (tol {:e}) {}",
            c.quantity, c.measured, c.expected, c.error, c.tolerance, c.note
        );
    }
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).map(|c| &c.quantity).collect();
    assert!(failed.is_empty(), "{name}: missed tolerance: {failed:?}");
}

#[test]
fn settling_reaches_stokes_and_schiller_naumann_speeds() {
    assert_passes("settling");
}

#[test]
fn squeeze_film_closes_exponentially_over_three_decades() {
    assert_passes("squeeze");
}

/// With the calibrated contact film (cases/validate_bounce.toml) every sampled
/// St ≥ 20 is within 0.1 of exp(−35/St) and nothing rebounds at St ≤ 5, at
/// the scene's point and over approach overlaps 0.3–2 % of d and speeds
/// 0.05–0.5 m/s.
#[test]
fn rebound_follows_the_gondret_curve() {
    assert_passes("bounce");
}

/// Every film of 2- and 5-sphere stacks at η = 1e-3…1e4 Pa s within 2 % of
/// its quasi-static law; pairwise films refused there (about 6 s in release).
#[test]
#[ignore]
fn stacked_spheres_follow_the_film_law_in_series() {
    assert_passes("stacks");
}

/// The default film scheme within 2 % of a converged solve in a bed; same
/// hash at 1 and 2 threads.
#[test]
fn a_lubricated_bed_matches_the_converged_solve() {
    assert_passes("bed");
}

#[test]
fn extreme_corners_are_stable_implicit_and_refused_explicit() {
    assert_passes("extremes");
}

/// The one-off calibration of the bounce contact film (`mush validate
/// --calibrate` runs the same search); its result is written in
/// cases/validate_bounce.toml.
#[test]
#[ignore]
fn calibrate_bounce_contact_film() {
    let extra = std::env::var("MUSH_BOUNCE_SET").unwrap_or_default();
    let o: Vec<String> = extra.split_whitespace().map(String::from).collect();
    for t in validate::bounce::calibrate(0.03, 0.5, 14, &o).unwrap() {
        println!(
            "h_c/δ_a = {:.4e}: max |e/e_dry − fit| (St ≥ 20) = {:.4}, max e/e_dry (St ≤ 5) = {:.4}",
            t.contact_film, t.misfit, t.low
        );
    }
}

/// Print the bounce curve at the roughness in MUSH_BOUNCE_MIN_GAP (a scratch aid).
#[test]
#[ignore]
fn print_bounce_curve() {
    let h = std::env::var("MUSH_BOUNCE_MIN_GAP").unwrap_or_else(|_| "1e-3".into());
    let extra = std::env::var("MUSH_BOUNCE_SET").unwrap_or_default();
    let mut o = vec![format!("lubrication.min_gap.relative={h}")];
    o.extend(extra.split_whitespace().map(String::from));
    for (st, e) in validate::bounce::curve(&o).unwrap() {
        println!(
            "St = {st}: e/e_dry = {e:.4}, fit {:.4}",
            validate::bounce::gondret_fit(st)
        );
    }
}

#[test]
fn batch_settling_follows_richardson_zaki_with_the_grid() {
    assert_passes("batch_settling");
}

#[test]
fn a_bed_fluidises_near_the_minimum_fluidisation_velocity() {
    assert_passes("fluidisation");
}

#[test]
fn a_sphere_settling_on_a_grid_agrees_with_the_grid_free_speed() {
    assert_passes("settling_in_a_box");
}

/// The 2D boxes of `mush validate wall_cells` (periodic and closed, both
/// kernels, with and without an inlet floor); 3D is the same to three
/// digits and runs under `mush validate`.
#[test]
fn a_suspension_is_carried_at_richardson_zaki_beside_walls_inlets_and_outlets() {
    use mush_engine::validate::wall_cells;
    for v in wall_cells::variants().into_iter().filter(|v| v.dimension == 2) {
        for c in wall_cells::checks(v).unwrap() {
            assert!(
                c.passed,
                "{} measured {:e} (tol {:e}) {}",
                c.quantity, c.measured, c.tolerance, c.note
            );
        }
    }
}
