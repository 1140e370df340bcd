//! Run records: one call per step fans a [`StepRecord`] out to the event log
//! (`log/run-NNNNN.mcap`), the particle table (`particles/part-NNNNN.parquet`),
//! in a grid-coupled run the fluid table (`fluid/fluid-NNNNN.parquet`), and,
//! at every checkpoint, the manifest. The recorder only reads what the
//! step produced; it never changes the simulation.
//!
//! A run directory is cut into *segments*: a segment ends at a checkpoint
//! (`output.checkpoint_every`) or at the last step, and then its files are
//! closed, renamed from `*.partial` to their final names and entered in the
//! manifest with their blake3. A killed run therefore keeps every closed
//! segment, and `mush resume` continues from the checkpoint that closed the
//! last one. The layout is documented in `docs/log-schema.md`.

pub mod columns;
pub mod confine;
pub mod fluid;
pub mod manifest;
pub mod mcap;
pub mod parquet;
pub mod read;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::forces::ForceBreakdown;
use crate::scene::{Channel, Scene, Table};
use crate::state::{State, StateHash};

pub use columns::ParticleField;
pub use manifest::{BuildInfo, Execution, FileEntry, Manifest};

/// The per-step summary, written on every step (JSON on `/summary`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSummary {
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// blake3 of the canonical state bytes after this step (hex).
    pub state_hash: String,
    /// h_n = blake3(h_{n−1} ‖ state_n), h_0 = state hash of step 0 (hex).
    pub chain_hash: String,
    /// Translational kinetic energy (J).
    pub kinetic_energy: f64,
    /// Rotational kinetic energy (J).
    pub rotational_energy: f64,
    /// Largest overlap among contacts and walls (m); 0 when nothing touches.
    pub max_overlap: f64,
    /// Smallest surface gap among neighbour-list candidates and walls (m);
    /// null when there is nothing to measure.
    pub min_gap: Option<f64>,
    /// Particle–particle and particle–wall contacts.
    pub contacts: u64,
    /// Iterations of implicit solvers in this step. In a run with a fluid
    /// grid: the fluid step's momentum and pressure CG iterations (0 on steps
    /// where the melt did not advance) plus the implicit lubrication CG's;
    /// 0 in a run without a grid.
    pub solver_iterations: u64,
    // The melt on a grid: absent from the JSON of a run without one, and the
    // figures of the fluid solve only on steps where the melt advanced.
    /// Whether the melt advanced at the start of this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid_step: Option<bool>,
    /// Momentum CG iterations of the fluid step, summed over components.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum_iterations: Option<u64>,
    /// Pressure CG iterations of the fluid step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_iterations: Option<u64>,
    /// Largest relative residual ‖b − Ax‖/‖b‖ among the momentum solves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub momentum_residual: Option<f64>,
    /// Relative residual ‖b − Ax‖/‖b‖ of the pressure solve.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_residual: Option<f64>,
    /// max |∂ε/∂t + ∇·(ε u)| over cells after the projection (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuity_residual: Option<f64>,
    /// Advective CFL number of the fluid step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl: Option<f64>,
    /// Cells whose Φ was clipped at the packing limit in the fluid step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clipped_cells: Option<u64>,
}

impl StepSummary {
    /// The summary of the simulation's current state.
    pub fn of(sim: &crate::Simulation, state_hash: &StateHash, chain_hash: &StateHash) -> StepSummary {
        let state = sim.state();
        let (kinetic, rotational) = sim.kinetic_energies();
        let s = sim.summary();
        let mut summary = StepSummary {
            step: state.step,
            time: state.time,
            state_hash: state_hash.to_hex(),
            chain_hash: chain_hash.to_hex(),
            kinetic_energy: kinetic,
            rotational_energy: rotational,
            max_overlap: s.max_overlap,
            min_gap: s.min_gap.is_finite().then_some(s.min_gap),
            contacts: s.contacts as u64,
            solver_iterations: u64::from(sim.lubrication_stats().iterations),
            fluid_step: None,
            momentum_iterations: None,
            pressure_iterations: None,
            momentum_residual: None,
            pressure_residual: None,
            continuity_residual: None,
            cfl: None,
            clipped_cells: None,
        };
        if let Some(coupling) = sim.fluid_coupling() {
            let f = fluid::FluidSummary::of(coupling, state.step);
            summary.solver_iterations += f.iterations();
            summary.fluid_step = Some(f.fluid_step);
            if f.fluid_step {
                summary.momentum_iterations = Some(f.momentum_iterations);
                summary.pressure_iterations = Some(f.pressure_iterations);
                summary.momentum_residual = Some(f.momentum_residual);
                summary.pressure_residual = Some(f.pressure_residual);
                summary.continuity_residual = Some(f.continuity_residual);
                summary.cfl = Some(f.cfl);
                summary.clipped_cells = Some(f.clipped_cells);
            }
        }
        summary
    }
}

/// What one step produced, borrowed for the recorder.
///
/// `forces` are the forces applied *during* this step (they moved the
/// particles from step n−1 to `state`); at step 0 no step has run yet.
/// `particle_fields` carries extra per-particle quantities (e.g. `phi`, the
/// fluid velocity at the particle) that become extra columns; `fluid`, the
/// melt on its grid in a coupled run, becomes the fluid table.
pub struct StepRecord<'a> {
    pub state: &'a State,
    pub forces: &'a ForceBreakdown,
    pub summary: &'a StepSummary,
    pub particle_fields: &'a [ParticleField<'a>],
    pub fluid: Option<fluid::FluidFields<'a>>,
}

/// What went wrong while recording; names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot write {path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("cannot read {path}: {message}")]
    Read { path: PathBuf, message: String },
}

impl RecordError {
    pub(crate) fn write(path: &Path, message: impl ToString) -> RecordError {
        RecordError::Write {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
    pub(crate) fn read(path: &Path, message: impl ToString) -> RecordError {
        RecordError::Read {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// Where a run's files live, relative to its directory.
pub mod layout {
    pub const MANIFEST: &str = "manifest.json";
    pub const MANIFEST_B3: &str = "MANIFEST.b3";
    pub const SCENE: &str = "scene.toml";
    pub const FINAL_STATE: &str = "final.state";
    pub const INITIAL_STATE: &str = "initial.state";
    pub const LOG_DIR: &str = "log";
    pub const PARTICLES_DIR: &str = "particles";
    pub const FLUID_DIR: &str = "fluid";
    /// Suffix of a file that is still being written.
    pub const PARTIAL: &str = ".partial";

    pub fn log_segment(index: u32) -> String {
        format!("{LOG_DIR}/run-{index:05}.mcap")
    }
    pub fn particle_segment(index: u32) -> String {
        format!("{PARTICLES_DIR}/part-{index:05}.parquet")
    }
    pub fn fluid_segment(index: u32) -> String {
        format!("{FLUID_DIR}/fluid-{index:05}.parquet")
    }
}

/// The fan-out: one call per step, one checkpoint call per segment end.
pub struct Recorder {
    dir: PathBuf,
    every: u64,
    particle_table: bool,
    frames: bool,
    view: bool,
    segment: u32,
    log: Option<mcap::EventLog>,
    table: Option<parquet::SegmentTable>,
    fluid_table: Option<parquet::SegmentTable>,
    /// The scene has a fluid grid (the summary schema names its fields).
    coupled: bool,
    scene_toml: String,
    scene_hash: String,
    build: BuildInfo,
    /// Files of closed segments, in order.
    pub(crate) closed: Vec<FileEntry>,
}

impl Recorder {
    /// A recorder writing segment `segment` onwards into `dir`; `closed` are
    /// the files of segments already closed (empty for a new run).
    pub fn new(
        dir: &Path,
        scene: &Scene,
        build: BuildInfo,
        segment: u32,
        closed: Vec<FileEntry>,
    ) -> Result<Recorder, RecordError> {
        let out = &scene.output;
        Ok(Recorder {
            dir: dir.to_path_buf(),
            every: out.every,
            particle_table: out.tables.contains(&Table::Particles),
            frames: out.channels.contains(&Channel::Particles),
            view: out.channels.contains(&Channel::View),
            segment,
            log: None,
            table: None,
            fluid_table: None,
            coupled: scene.fluid.as_ref().is_some_and(|f| f.grid.is_some()),
            scene_toml: scene.to_toml(),
            scene_hash: scene.hash().to_hex().to_string(),
            build,
            closed,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn log(&mut self) -> Result<&mut mcap::EventLog, RecordError> {
        if self.log.is_none() {
            let path = self.dir.join(layout::log_segment(self.segment));
            // The scene's TOML once per run, in segment 0 (and in
            // scene.toml); later segments name it by its hash.
            let toml = (self.segment == 0).then_some(self.scene_toml.as_str());
            self.log = Some(mcap::EventLog::create(
                &path,
                toml,
                &self.scene_hash,
                &self.build,
                self.coupled,
            )?);
        }
        Ok(self.log.as_mut().expect("just opened"))
    }

    /// Record one step: its summary always, particles at the cadence.
    pub fn record(&mut self, r: &StepRecord) -> Result<(), RecordError> {
        let step = r.summary.step;
        self.log()?.summary(r.summary)?;
        if step % self.every != 0 {
            return Ok(());
        }
        let needs_columns = self.frames || self.particle_table;
        let columns = if needs_columns {
            columns::particle_columns(r.state, r.forces, r.particle_fields)
        } else {
            Vec::new()
        };
        if self.frames {
            self.log()?.particles(step, r.state.time, &columns)?;
        }
        if self.view {
            self.log()?.view(r.state)?;
        }
        if self.particle_table {
            if self.table.is_none() {
                let path = self.dir.join(layout::particle_segment(self.segment));
                self.table = Some(parquet::SegmentTable::create(&path, &columns)?);
            }
            self.table
                .as_mut()
                .expect("just opened")
                .append(step, r.state.time, columns)?;
        }
        if let Some(fields) = &r.fluid {
            let cells = fluid::cell_columns(fields);
            if self.fluid_table.is_none() {
                let path = self.dir.join(layout::fluid_segment(self.segment));
                let table = parquet::SegmentTable::create_with_dictionary(&path, &cells, &fluid::DICTIONARY_COLUMNS)?;
                self.fluid_table = Some(table);
            }
            self.fluid_table
                .as_mut()
                .expect("just opened")
                .append(step, r.state.time, cells)?;
        }
        Ok(())
    }

    /// Write a full checkpoint of `state` into the current segment.
    pub fn checkpoint(&mut self, state: &State) -> Result<(), RecordError> {
        self.log()?.checkpoint(state)
    }

    /// Close the current segment's files (finish, rename, hash) and move to
    /// the next segment. Returns the closed files.
    pub fn close_segment(&mut self) -> Result<&[FileEntry], RecordError> {
        let before = self.closed.len();
        if let Some(log) = self.log.take() {
            let path = log.finish()?;
            self.closed.push(FileEntry::of(&self.dir, &path)?);
        }
        for table in [self.table.take(), self.fluid_table.take()].into_iter().flatten() {
            let path = table.finish()?;
            self.closed.push(FileEntry::of(&self.dir, &path)?);
        }
        self.segment += 1;
        Ok(&self.closed[before..])
    }

    /// Give up the open segment (after a write failed): its writers are
    /// dropped and its half-written `*.partial` files removed.
    pub fn abandon_segment(mut self) {
        let (log, table, fluid) = (self.log.take(), self.table.take(), self.fluid_table.take());
        drop((log, table, fluid));
        for path in [
            layout::log_segment(self.segment),
            layout::particle_segment(self.segment),
            layout::fluid_segment(self.segment),
        ] {
            let _ = std::fs::remove_file(self.dir.join(format!("{path}{}", layout::PARTIAL)));
        }
    }

    pub fn segment(&self) -> u32 {
        self.segment
    }
}
