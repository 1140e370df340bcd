//! mush-analysis: recomputes the paper's grain-scale quantities from theory
//! and from recorded runs (the logs alone, never the engine's step).

pub mod bed_metrics;
pub mod cavity;
pub mod critical;
pub mod crosscheck;
pub mod ensemble_members;
pub mod ensemble_metrics;
pub mod ensemble_stats;
pub mod export;
pub mod figure_index;
pub mod figures;
pub mod fluid_fields;
pub mod fluid_forces;
pub mod groups;
pub mod load;
pub mod math;
pub mod metrics;
pub mod montecarlo;
pub mod paper_figures;
pub mod plots;
pub mod run_analysis;
pub mod run_figures;
pub mod run_metrics;
pub mod scaling;
pub mod scene;
pub mod sensitivity;
pub mod smooth;
pub mod summary;
pub mod table;
