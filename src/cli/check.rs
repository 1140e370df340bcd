//! `mush check SCENE`: validate a scene and print what it derives.

use std::path::PathBuf;

use mush_engine::{budget, Simulation};

use super::scene_args::SceneArgs;
use super::CliResult;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub fn main(args: Args) -> CliResult {
    let scene = args.scene.load()?;
    // Check the placed particles without running the (possibly long) settling.
    let mut unprepared = scene.clone();
    let prepare = unprepared.initial.prepare.take();
    let sim = Simulation::new(&unprepared).map_err(|e| e.to_string())?;
    let d = sim.derived();
    println!("scene             {} ({}D)", scene.name, d.dimension);
    println!("particles         {}", d.n_particles);
    println!("diameters         {:.4e} … {:.4e} m", d.min_diameter, d.max_diameter);
    println!("t_c particle      {:.4e} s (smallest pair)", d.contact_time_particle);
    println!("t_c wall          {:.4e} s", d.contact_time_wall);
    println!(
        "dt                {:.4e} s (t_c/{:.1})",
        d.dt,
        d.contact_time_particle.min(d.contact_time_wall) / d.dt
    );
    println!("dt limit          {:.4e} s", d.dt_limit);
    println!("steps             {} ({:.6} s)", d.steps, d.steps as f64 * d.dt);
    if let Some(p) = prepare {
        println!(
            "preparation       settle until KE < {:.3e} J, {}…{} steps",
            p.kinetic_energy_below, p.min_steps, p.max_steps
        );
    }
    let n = d.n_particles as f64;
    let m = budget::memory(&scene, n);
    let free_memory = budget::free_memory().map_or("unknown".into(), budget::human);
    println!(
        "memory estimate   {} (state {}, contacts and pairs {}, neighbour grid {}, fluid grid {}, records {}); {} free",
        budget::human(m.total()),
        budget::human(m.particles),
        budget::human(m.contacts),
        budget::human(m.neighbour_grid),
        budget::human(m.fluid_grid),
        budget::human(m.record_buffers),
        free_memory
    );
    let out = scene
        .output
        .dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&scene.name));
    let disk = budget::disk(&scene, n, 0, d.steps);
    let free_disk = budget::free_disk(&out).map_or("unknown".into(), budget::human);
    println!(
        "disk estimate     {} ({} recorded steps of {}); {} free for {}",
        budget::human(disk.total()),
        disk.recorded_steps,
        d.steps + 1,
        free_disk,
        out.display()
    );
    budget::check_disk(&scene, d.n_particles, 0, d.steps, &out)?;
    if let Some(h) = mush_engine::held_drag::held_drag(&scene) {
        println!(
            "held drag         c·U = {:.3e} N at U = {:.3e} m/s: overlap c·U/k_n = {:.2e} d (1 % of d needs k_n ≥ {:.3e} N/m)",
            h.force, h.speed, h.overlap_over_d, h.stiffness_for_one_percent
        );
    }
    warn_if_contacts_cannot_hold(&scene);
    println!("scene hash        {}", scene.hash().to_hex());
    println!("ok");
    Ok(())
}

/// One warning on stderr when the scene's contacts cannot hold a crystal
/// against the melt's drag within 1 % of d (`mush_engine::held_drag`).
pub(super) fn warn_if_contacts_cannot_hold(scene: &mush_engine::Scene) {
    if let Some(h) = mush_engine::held_drag::held_drag(scene).filter(|h| h.overlap_over_d > 0.01) {
        eprintln!(
            "warning: contact.kn = {:e} N/m cannot hold a crystal against the melt's drag within 1 % of d \
             (c·U/k_n = {:.2e} d): the bed will move with the melt and held crystals overlap by about c·U/k_n; \
             contact.kn ≥ {:.3e} N/m holds it",
            scene.contact.kn, h.overlap_over_d, h.stiffness_for_one_percent
        );
    }
}
