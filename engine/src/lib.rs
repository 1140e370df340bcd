//! mush-engine: a deterministic, fixed-step DEM engine for crystal-rich magma.
//!
//! The flow is `scene.toml --validate--> Scene --build--> Simulation --step-->`;
//! every step leaves a state whose canonical bytes hash identically for any
//! number of threads.
//!
//! ```no_run
//! use mush_engine::{Scene, Simulation};
//! let scene = Scene::from_file("cases/smoke_box.toml".as_ref(), &[]).unwrap();
//! let mut sim = Simulation::new(&scene).unwrap();
//! for _ in 0..100 { sim.step(); }
//! println!("{}", sim.state().hash().to_hex());
//! ```

pub mod budget;
pub mod coupling;
pub mod fluid;
pub mod forces;
pub mod held_drag;
pub mod math;
pub mod pair;
pub mod record;
pub mod replay;
pub mod run;
pub mod scene;
pub mod scene_fluid;
pub mod scene_melt;
pub mod state;
pub mod validate;

mod bodies;
mod counters;
mod gap_extremes;
mod integrate;
mod melt;
mod neighbors;
mod packing;
mod params;
mod prepare;
mod simulation;
mod step;
mod tree_hash;

pub use counters::StageTimes;
pub use forces::ForceBreakdown;
pub use melt::LubricationStats;
pub use params::{contact_duration, Derived};
pub use prepare::PrepareReport;
pub use scene::{Scene, SceneError};
pub use simulation::{available_cores, worker_threads, SimError, Simulation};
pub use state::{ParticleState, State, StateHash};
