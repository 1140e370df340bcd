//! One file per subcommand. Each `main` returns one sentence on failure.

pub mod analyze;
pub mod bench;
pub mod bench_coupled;
pub mod bench_fluid;
pub mod bench_melt;
pub mod bench_peers;
pub mod bench_record;
pub mod cases;
pub mod check;
pub mod demo;
pub mod dump;
pub mod ensemble;
pub mod export;
pub mod metrics;
pub mod pair;
pub mod prepare;
pub mod progress;
pub mod replay;
pub mod resume;
pub mod run;
pub mod scene_args;
pub mod theory;
pub mod validate;
pub mod verify;

/// A command's failure: one sentence for a person.
pub type CliResult = Result<(), String>;
