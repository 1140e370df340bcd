//! The run driver: scene → simulation → step loop → recorder, with a
//! checkpoint (and a closed segment) every `output.checkpoint_every` steps,
//! and resumption of a killed run from its last checkpoint.
//!
//! The step never looks at the recorder: the loop steps, hashes the new
//! state, chains the hash, and hands the borrowed results to the recorder.

use std::path::{Path, PathBuf};

use crate::record::fluid::{FluidFields, ParticleSample};
use crate::record::manifest::{PairInfo, FORMAT};
use crate::record::{layout, read, BuildInfo, FileEntry, Manifest, RecordError, Recorder, StepRecord, StepSummary};
use crate::scene::{Scene, SceneError};
use crate::simulation::{SimError, Simulation};
use crate::state::{State, StateHash};
use crate::StageTimes;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A problem with the run directory, as one sentence.
    #[error("{0}")]
    Dir(String),
}

/// How a recorded run ended.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub dir: PathBuf,
    pub steps: u64,
    pub particles: usize,
    pub dt: f64,
    pub initial_state_hash: StateHash,
    pub final_state_hash: StateHash,
    pub chain_hash: StateHash,
    pub stage_times: StageTimes,
    /// Bytes of every recorded file.
    pub bytes: u64,
}

/// Called after every step with (step, last step, simulated time).
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64, f64);

/// The entries `--force` may remove from an old run directory.
const RUN_ENTRIES: [&str; 8] = [
    layout::MANIFEST,
    layout::MANIFEST_B3,
    layout::SCENE,
    layout::FINAL_STATE,
    layout::INITIAL_STATE,
    layout::LOG_DIR,
    layout::PARTICLES_DIR,
    layout::FLUID_DIR,
];

/// Make sure `dir` can take a new run: absent or empty, or (with `force`)
/// holding only a previous run's files, which are removed.
pub fn claim_dir(dir: &Path, force: bool) -> Result<(), RunError> {
    let entries: Vec<String> = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(RunError::Dir(format!(
                "cannot read run directory {}: {e}",
                dir.display()
            )))
        }
        Ok(it) => it
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect(),
    };
    if entries.is_empty() {
        return Ok(());
    }
    if !force {
        return Err(RunError::Dir(format!(
            "run directory {} is not empty; choose another --out or pass --force to replace the run in it",
            dir.display()
        )));
    }
    let foreign: Vec<&String> = entries
        .iter()
        .filter(|name| !RUN_ENTRIES.contains(&name.as_str()) && !name.ends_with(layout::PARTIAL))
        .collect();
    if let Some(name) = foreign.first() {
        return Err(RunError::Dir(format!(
            "run directory {} holds {name}, which is not part of a mush run; --force only replaces runs",
            dir.display()
        )));
    }
    for name in &entries {
        let path = dir.join(name);
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        removed.map_err(|e| RunError::Dir(format!("cannot remove {}: {e}", path.display())))?;
    }
    Ok(())
}

struct Driver {
    scene: Scene,
    sim: Simulation,
    recorder: Recorder,
    manifest: Manifest,
    chain: StateHash,
    target: u64,
    /// Stage times of the stepping (wall clock, never reaches the state).
    times: StageTimes,
}

/// Record a new run of `sim` (built from `scene`, at step 0) into `dir`,
/// which `claim_dir` has accepted.
pub fn record_new(
    scene: &Scene,
    sim: Simulation,
    dir: &Path,
    pair: Option<PairInfo>,
    progress: Progress,
) -> Result<RunReport, RunError> {
    let state = sim.state();
    if state.step != 0 {
        return Err(RunError::Dir("a new run starts at step 0".into()));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| RunError::Dir(format!("cannot create run directory {}: {e}", dir.display())))?;
    let build = BuildInfo::current(scene.numerics.threads);
    let scene_path = dir.join(layout::SCENE);
    crate::record::manifest::write_atomically(&scene_path, scene.to_toml().as_bytes())?;
    let initial_path = dir.join(layout::INITIAL_STATE);
    crate::record::manifest::write_atomically(&initial_path, &state.to_bytes())?;
    let closed = vec![FileEntry::of(dir, &scene_path)?, FileEntry::of(dir, &initial_path)?];
    let h0 = state.hash();
    let manifest = Manifest {
        format: FORMAT.to_string(),
        complete: false,
        steps: 0,
        target_steps: sim.derived().steps,
        particles: state.len() as u64,
        dt: sim.dt(),
        scene_name: scene.name.clone(),
        scene_hash: scene.hash().to_hex().to_string(),
        initial_state_hash: h0.to_hex(),
        final_state_hash: h0.to_hex(),
        chain_hash: h0.to_hex(),
        output_every: scene.output.every,
        checkpoint_every: scene.output.checkpoint_every,
        engine_version: build.engine_version.clone(),
        git_revision: build.git_revision.clone(),
        toolchain: build.toolchain.clone(),
        threads: build.threads,
        resumed_at: Vec::new(),
        pair,
        files: closed.clone(),
        manifest_blake3: String::new(),
    };
    manifest.write(dir)?;
    let recorder = Recorder::new(dir, scene, build, 0, closed)?;
    let mut driver = Driver {
        scene: scene.clone(),
        target: sim.derived().steps,
        sim,
        recorder,
        manifest,
        chain: h0,
        times: StageTimes::default(),
    };
    driver.record_start(h0)?;
    driver.run(progress)
}

/// Continue a run that stopped early from the checkpoint that closed its
/// last segment. `threads` overrides the worker count (never the result).
pub fn resume(dir: &Path, threads: Option<usize>, progress: Progress) -> Result<RunReport, RunError> {
    let mut manifest = Manifest::read(dir)?;
    if manifest.complete {
        return Err(RunError::Dir(format!(
            "run {} is complete ({} steps); there is nothing to resume",
            dir.display(),
            manifest.steps
        )));
    }
    let mut checked = crate::record::manifest::verify_files(dir);
    if matches!(&checked, Err(bad) if bad.path == layout::MANIFEST_B3) {
        // Killed between writing manifest.json and MANIFEST.b3: the manifest
        // checked its own hash, so the list can be written again from it.
        manifest.write(dir)?;
        checked = crate::record::manifest::verify_files(dir);
    }
    checked.map_err(|bad| {
        RunError::Dir(format!(
            "run {} cannot be resumed: {bad}; `mush verify` shows the damage",
            dir.display()
        ))
    })?;
    remove_unlisted(dir, &manifest)?;
    let mut scene = load_scene(dir, &[])?;
    if let Some(t) = threads {
        scene.numerics.threads = t;
    }
    let segments = read::log_segments(dir, &manifest);
    let state = match segments.last() {
        Some(last) => read::checkpoints(last)?
            .pop()
            .ok_or_else(|| RunError::Dir(format!("{} holds no checkpoint", last.display())))?,
        None => read_state(&dir.join(layout::INITIAL_STATE))?,
    };
    if state.step != manifest.steps || state.hash().to_hex() != manifest.final_state_hash {
        return Err(RunError::Dir(format!(
            "run {}: the last checkpoint (step {}) does not match the manifest (step {}, state {})",
            dir.display(),
            state.step,
            manifest.steps,
            manifest.final_state_hash
        )));
    }
    let chain = StateHash::from_hex(&manifest.chain_hash)
        .ok_or_else(|| RunError::Dir("manifest.json: chain_hash is not a blake3 hash".into()))?;
    let start = state.step;
    let sim = Simulation::from_state(&scene, state)?;
    let build = BuildInfo::current(scene.numerics.threads);
    let segment = segments.len() as u32;
    manifest.resumed_at.push(start);
    let recorder = Recorder::new(dir, &scene, build, segment, manifest.files.clone())?;
    let mut driver = Driver {
        target: manifest.target_steps,
        scene,
        sim,
        recorder,
        manifest,
        chain,
        times: StageTimes::default(),
    };
    if start == 0 {
        driver.record_start(driver.sim.state().hash())?;
    }
    driver.run(progress)
}

/// Delete what an interrupted run left half-written: every file under the
/// run's record directories that the manifest does not list.
fn remove_unlisted(dir: &Path, manifest: &Manifest) -> Result<(), RunError> {
    let listed: std::collections::BTreeSet<&str> = manifest.files.iter().map(|f| f.path.as_str()).collect();
    for sub in [layout::LOG_DIR, layout::PARTICLES_DIR, layout::FLUID_DIR] {
        let Ok(entries) = std::fs::read_dir(dir.join(sub)) else {
            continue;
        };
        for entry in entries.filter_map(|e| e.ok()) {
            let relative = format!("{sub}/{}", entry.file_name().to_string_lossy());
            if !listed.contains(relative.as_str()) {
                std::fs::remove_file(entry.path())
                    .map_err(|e| RunError::Dir(format!("cannot remove {}: {e}", entry.path().display())))?;
            }
        }
    }
    for entry in std::fs::read_dir(dir).into_iter().flatten().filter_map(|e| e.ok()) {
        if entry.file_name().to_string_lossy().ends_with(layout::PARTIAL) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    Ok(())
}

/// The scene a run recorded, with `key=value` overrides.
pub fn load_scene(dir: &Path, overrides: &[String]) -> Result<Scene, RunError> {
    let path = dir.join(layout::SCENE);
    let text = std::fs::read_to_string(&path).map_err(|e| RecordError::read(&path, e))?;
    Ok(Scene::from_toml_str(&text, &path.display().to_string(), overrides)?)
}

pub(crate) fn read_state(path: &Path) -> Result<State, RunError> {
    let bytes = std::fs::read(path).map_err(|e| RecordError::read(path, e))?;
    State::from_bytes(&bytes).ok_or_else(|| RecordError::read(path, "it is not a mush state (mush-state-v1)").into())
}

impl Driver {
    /// Record step 0: its summary and frame, and the first checkpoint.
    fn record_start(&mut self, h0: StateHash) -> Result<(), RunError> {
        let summary = StepSummary::of(&self.sim, &h0, &h0);
        self.record(&summary)?;
        self.recorder.checkpoint(self.sim.state())?;
        Ok(())
    }

    /// Hand the step just taken to the recorder; in a coupled run, with the
    /// melt's fields and (on recorded steps) Φ and u_f at the particles.
    fn record(&mut self, summary: &StepSummary) -> Result<(), RunError> {
        let state = self.sim.state();
        let fluid = match (self.sim.fluid_coupling(), &state.fluid) {
            (Some(coupling), Some(fluid)) => Some(FluidFields { coupling, state: fluid }),
            _ => None,
        };
        let recorded = state.step % self.scene.output.every == 0;
        let sample = match &fluid {
            Some(fields) if recorded => Some(ParticleSample::of(fields, &state.particles.position)),
            _ => None,
        };
        let particle_fields = sample.as_ref().map(|s| s.fields());
        self.recorder.record(&StepRecord {
            state,
            forces: self.sim.forces(),
            summary,
            particle_fields: particle_fields.as_ref().map_or(&[], |f| f.as_slice()),
            fluid,
        })?;
        Ok(())
    }

    fn run(mut self, progress: Progress) -> Result<RunReport, RunError> {
        let every_checkpoint = self.scene.output.checkpoint_every;
        while self.sim.state().step < self.target {
            self.sim.try_step()?;
            let state = self.sim.state();
            let hash = state.hash();
            self.chain = self.chain.chain(&hash);
            let summary = StepSummary::of(&self.sim, &hash, &self.chain);
            self.record(&summary)?;
            let step = self.sim.state().step;
            if step % every_checkpoint == 0 || step == self.target {
                self.close_segment(&hash)?;
            }
            progress(step, self.target, self.sim.state().time);
        }
        self.times = self.sim.stage_times().clone();
        let bytes = self.manifest.files.iter().map(|f| f.size).sum();
        Ok(RunReport {
            dir: self.recorder.dir().to_path_buf(),
            steps: self.manifest.steps,
            particles: self.sim.state().len(),
            dt: self.sim.dt(),
            initial_state_hash: StateHash::from_hex(&self.manifest.initial_state_hash).expect("written by us"),
            final_state_hash: StateHash::from_hex(&self.manifest.final_state_hash).expect("written by us"),
            chain_hash: self.chain,
            stage_times: self.times,
            bytes,
        })
    }

    /// Checkpoint, close the segment, and bring the manifest up to date.
    fn close_segment(&mut self, hash: &StateHash) -> Result<(), RunError> {
        let state = self.sim.state();
        self.recorder.checkpoint(state)?;
        self.recorder.close_segment()?;
        let dir = self.recorder.dir().to_path_buf();
        let mut files = self.recorder.closed.clone();
        let done = state.step == self.target;
        if done {
            let path = dir.join(layout::FINAL_STATE);
            crate::record::manifest::write_atomically(&path, &state.to_bytes())?;
            files.push(FileEntry::of(&dir, &path)?);
        }
        let m = &mut self.manifest;
        m.steps = state.step;
        m.final_state_hash = hash.to_hex();
        m.chain_hash = self.chain.to_hex();
        m.complete = done;
        m.files = files;
        m.write(&dir)?;
        Ok(())
    }
}
