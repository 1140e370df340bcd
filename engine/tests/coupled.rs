//! A run coupled to the melt on a grid is deterministic like a DEM-only run:
//! the same state hash for 1 and 2 threads (and a pinned one), and a run
//! restored from its checkpoint bytes (the melt's fields included) continues
//! with the same bits.

use std::path::Path;

use mush_engine::{Scene, Simulation, State};

/// The injection benchmark (1 624 crystals, 20 × 10 cells, a fluid step every
/// 67 DEM steps): 300 steps hold five fluid steps.
fn injection(threads: usize) -> Scene {
    let overrides = vec![format!("numerics.threads={threads}")];
    Scene::from_file(Path::new("../cases/bench_injection_quarter.toml"), &overrides).unwrap()
}

fn run(sim: &mut Simulation, to: u64) {
    while sim.state().step < to {
        sim.try_step().unwrap();
    }
}

#[test]
fn coupled_hashes_match_for_one_and_two_threads_and_across_a_restore() {
    let mut one = Simulation::new(&injection(1)).unwrap();
    let mut two = Simulation::new(&injection(2)).unwrap();
    run(&mut one, 150);
    let checkpoint = one.state().to_bytes();
    run(&mut one, 300);
    run(&mut two, 300);
    assert_eq!(one.state().hash(), two.state().hash());
    // Pinned: change only for a deliberate change of the coupled model, and
    // say so in the commit (`mush run cases/bench_injection_quarter.toml --steps 300`).
    assert_eq!(
        one.state().hash().to_hex(),
        "30067b2a1997bbb423827f52b5d418515bc30b635a0d301751ed413e21c87b0b"
    );

    let restored = State::from_bytes(&checkpoint).unwrap();
    assert!(restored.fluid.is_some(), "the checkpoint carries the melt");
    let mut resumed = Simulation::from_state(&injection(2), restored).unwrap();
    run(&mut resumed, 300);
    assert_eq!(resumed.state().hash(), one.state().hash());

    // The melt moved: the inlet drives it and the crystals feel it.
    let fluid = one.state().fluid.as_ref().unwrap();
    assert!(fluid.pressure.iter().any(|p| p.abs() > 1.0));
    assert_eq!(one.fluid_at_particles().len(), one.state().len());
    let report = one.fluid_coupling().unwrap().last_report;
    assert!(
        report.pressure.converged && report.continuity_residual < 1e-6,
        "{report:?}"
    );
}

#[test]
fn a_checkpoint_with_a_melt_is_refused_by_a_scene_without_a_grid_and_a_mismatched_grid() {
    let mut sim = Simulation::new(&injection(1)).unwrap();
    run(&mut sim, 1);
    let state = sim.state().clone();
    let mut dry = injection(1);
    dry.fluid.as_mut().unwrap().grid = None;
    let e = Simulation::from_state(&dry, state.clone())
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("no [fluid.grid]"), "{e}");
    let other = Scene::from_file(
        Path::new("../cases/bench_injection_quarter.toml"),
        &["fluid.grid.cells=[10, 5, 1]".to_string()],
    )
    .unwrap();
    let e = Simulation::from_state(&other, state)
        .err()
        .expect("refused")
        .to_string();
    assert!(e.contains("do not fit fluid.grid.cells"), "{e}");
}

#[test]
fn a_coupled_bed_stays_bounded_at_eta_1e4_and_at_the_packing_limit() {
    // η = 1e4 Pa s: drag relaxation times m/c ≈ 1e-8 s against a DEM dt of
    // 1.5e-5 s (exponential drag) and a fluid step of 1e-3 s; the benchmark's
    // lattice bed puts 48 of its 200 cells at the packing limit (clipped).
    let scene = Scene::from_file(
        Path::new("../cases/bench_injection_quarter.toml"),
        &["fluid.viscosity=1e4".to_string()],
    )
    .unwrap();
    let mut sim = Simulation::new(&scene).unwrap();
    run(&mut sim, 300);
    let p = &sim.state().particles;
    assert!(p
        .velocity
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()) && v.norm() < 1.0));
    assert!(sim.summary().max_overlap < 0.01 * 4e-3, "{:?}", sim.summary());
    let coupling = sim.fluid_coupling().unwrap();
    assert!(coupling.clipped_cells > 0, "the bed reaches the packing limit");
    assert!(coupling.last_report.pressure.converged);
}
