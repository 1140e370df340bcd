//! Bed preparation: loose seeded placement settles into a jammed bed that
//! runs can start from, the same bed every time.

use mush_engine::{Scene, Simulation, State};

fn bed_scene(gravity_y: f64) -> Scene {
    let text = format!(
        r#"
name = "bed"
gravity = [0.0, -9.81, 0.0]
[domain]
dimension = 3
lo = [0.0, 0.0, 0.0]
hi = [0.006, 0.008, 0.006]
[[species]]
name = "grain"
density = 2500.0
diameter = "0.5e-3 ± 0.05e-3"
[[initial.region]]
kind = "random"
species = "grain"
lo = [0.0, 0.0, 0.0]
hi = [0.006, 0.008, 0.006]
phi = 0.2
seed = 3
[initial.prepare]
gravity = [0.0, {gravity_y:e}, 0.0]
kinetic_energy_below = 1e-11
max_steps = 200000
damping_rate = 100.0
[contact]
kn = 20.0
en = 0.5
friction = 0.3
"#
    );
    Scene::from_toml_str(&text, "bed", &[]).unwrap()
}

/// (A strong preparation gravity, 200 m/s², packs the bed in a few thousand steps.)
///
/// Solid fraction between the bed's floor (y = 0 or the top lid) and its
/// free surface.
fn bed_phi(bed: &State, against_lid: bool) -> f64 {
    let p = &bed.particles;
    let volume: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let height = if against_lid {
        0.008
            - (0..p.len())
                .map(|k| p.position[k].y - p.radius[k])
                .fold(f64::INFINITY, f64::min)
    } else {
        (0..p.len()).map(|k| p.position[k].y + p.radius[k]).fold(0.0, f64::max)
    };
    volume / (0.006 * 0.006 * height)
}

#[test]
fn a_loose_placement_settles_into_a_packed_bed_against_the_preparation_gravity() {
    for (gravity_y, against_lid) in [(-200.0, false), (200.0, true)] {
        let scene = bed_scene(gravity_y);
        let (bed, report) = Simulation::prepare_bed(&scene).unwrap();
        let report = report.unwrap();
        assert!(report.kinetic_energy < 1e-11);
        assert_eq!(bed.step, 0);
        assert!(bed.particles.velocity.iter().all(|v| v.norm() == 0.0));
        // Random loose packing of frictional spheres is Φ ≈ 0.55–0.60; the walls
        // of a box 12 grains wide and the rough free surface lower it.
        let phi = bed_phi(&bed, against_lid);
        assert!(phi > 0.45 && phi < 0.66, "bed Φ = {phi} (placed at 0.2)");
    }
}

#[test]
fn the_prepared_bed_is_the_same_state_every_time_and_runs_start_from_it() {
    let scene = bed_scene(-200.0);
    let (a, _) = Simulation::prepare_bed(&scene).unwrap();
    let (b, _) = Simulation::prepare_bed(&scene).unwrap();
    assert_eq!(a.hash(), b.hash());
    // A run of the scene starts from exactly the prepared bed…
    let run = Simulation::new(&scene).unwrap();
    assert_eq!(run.state().hash(), a.hash());
    // …and so does a run that reads it back from its bytes (mush prepare).
    let restored = Simulation::from_state(&scene, State::from_bytes(&a.to_bytes()).unwrap()).unwrap();
    assert_eq!(restored.state().hash(), a.hash());
}

/// A sphere placed at rest in mid-air has almost no kinetic energy during its
/// first steps of free fall; a loose energy threshold must not pass it as a
/// settled bed before gravity is carried by a contact.
#[test]
fn a_sphere_still_falling_is_not_a_settled_bed_however_loose_the_energy_threshold() {
    let text = r#"
name = "falling"
gravity = [0.0, -9.81, 0.0]
[domain]
dimension = 3
lo = [0.0, 0.0, 0.0]
hi = [0.004, 0.008, 0.004]
[[species]]
name = "grain"
density = 2500.0
diameter = 1e-3
[[initial.region]]
kind = "lattice"
species = "grain"
lattice = "cubic"
spacing = 1e-3
first = [0.002, 0.006, 0.002]
counts = [1, 1, 1]
[initial.prepare]
kinetic_energy_below = 1.0
max_steps = 400000
damping_rate = 50.0
[contact]
kn = 1000.0
en = 0.5
friction = 0.3
"#;
    let scene = Scene::from_toml_str(text, "falling", &[]).unwrap();
    let (bed, report) = Simulation::prepare_bed(&scene).unwrap();
    let report = report.unwrap();
    let p = &bed.particles;
    let gap_over_d = (p.position[0].y - p.radius[0]) / (2.0 * p.radius[0]);
    assert!(
        gap_over_d.abs() < 0.01,
        "the sphere was reported settled {gap_over_d:.3} d above the floor after {} steps",
        report.steps
    );
}
