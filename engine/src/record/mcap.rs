//! The event log: one MCAP file per segment, chunked and zstd-compressed
//! with single-threaded compression so the same run gives the same bytes.
//! zstd level 1, as in the Parquet tables: on the floats of a settled bed
//! (checkpoints, particle frames) levels 1 and 3 both shrink the bytes by
//! ≈ 15 % (×1.167 and ×1.188 on a 10 000-particle bed), and level 1
//! compresses 2.5 times faster.
//! Every message's log time is the simulated time in nanoseconds.
//!
//! Channels (schemas in `docs/log-schema.md`):
//! `/scene` (JSON), `/summary` (JSON, every step), `/particles`
//! (`mush-frame-v1` binary columns, at the cadence), `/view`
//! (`foxglove.SceneUpdate` JSON spheres, at the cadence), `/checkpoint`
//! (`mush-state-v1`, the canonical state bytes).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{WriteOptions, Writer};

use super::columns::{Column, Values};
use super::manifest::BuildInfo;
use super::{layout, RecordError, StepSummary};
use crate::state::State;

pub const TOPIC_SCENE: &str = "/scene";
pub const TOPIC_SUMMARY: &str = "/summary";
pub const TOPIC_PARTICLES: &str = "/particles";
pub const TOPIC_VIEW: &str = "/view";
pub const TOPIC_CHECKPOINT: &str = "/checkpoint";

/// Magic at the start of a particle frame.
pub const FRAME_MAGIC: &[u8] = b"mush-frame-v1";
/// Column type codes in a particle frame.
pub const DTYPE_U16: u8 = 1;
pub const DTYPE_U32: u8 = 2;
pub const DTYPE_F64: u8 = 3;

/// Target uncompressed chunk size (bytes).
const CHUNK_SIZE: u64 = 4 << 20;
/// zstd level of the chunks.
const ZSTD_LEVEL: u32 = 1;

/// The `/summary` JSON schema, with the fluid solver's fields appended in a
/// grid-coupled run (a run without a grid keeps the schema it always had).
macro_rules! summary_schema {
    ($($extra:literal)?) => {
        concat!(
            r#"{"title":"mush.StepSummary","type":"object","properties":{
"step":{"type":"integer"},"time":{"type":"number","description":"s"},
"state_hash":{"type":"string"},"chain_hash":{"type":"string"},
"kinetic_energy":{"type":"number","description":"J"},"rotational_energy":{"type":"number","description":"J"},
"max_overlap":{"type":"number","description":"m"},"min_gap":{"type":["number","null"],"description":"m"},
"contacts":{"type":"integer"},"solver_iterations":{"type":"integer"}"#,
            $($extra,)?
            "}}"
        )
    };
}
const SUMMARY_SCHEMA: &str = summary_schema!();
const SUMMARY_SCHEMA_COUPLED: &str = summary_schema!(
    r#",
"fluid_step":{"type":"boolean"},"momentum_iterations":{"type":"integer"},"pressure_iterations":{"type":"integer"},
"momentum_residual":{"type":"number"},"pressure_residual":{"type":"number"},
"continuity_residual":{"type":"number","description":"1/s"},"cfl":{"type":"number"},"clipped_cells":{"type":"integer"}"#
);

const SCENE_SCHEMA: &str = r#"{"title":"mush.Scene","type":"object","properties":{
"toml":{"type":"string"},"scene_hash":{"type":"string"},"build":{"type":"object"}}}"#;

/// The parts of Foxglove's `foxglove.SceneUpdate` JSON schema this log uses.
const SCENE_UPDATE_SCHEMA: &str = r##"{"title":"foxglove.SceneUpdate","type":"object","$defs":{
"time":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},
"vector3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
"quaternion":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}},
"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}},
"sphere":{"type":"object","properties":{"pose":{"type":"object","properties":{"position":{"$ref":"#/$defs/vector3"},
"orientation":{"$ref":"#/$defs/quaternion"}}},"size":{"$ref":"#/$defs/vector3"},"color":{"$ref":"#/$defs/color"}}}},
"properties":{"deletions":{"type":"array","items":{"type":"object"}},"entities":{"type":"array","items":{"type":"object",
"properties":{"timestamp":{"$ref":"#/$defs/time"},"frame_id":{"type":"string"},"id":{"type":"string"},
"lifetime":{"$ref":"#/$defs/time"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},
"arrows":{"type":"array"},"cubes":{"type":"array"},"spheres":{"type":"array","items":{"$ref":"#/$defs/sphere"}},
"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},
"models":{"type":"array"}}}}}}"##;

/// Simulated time (s) as a log time (ns).
pub fn log_time(time: f64) -> u64 {
    (time * 1e9).round().max(0.0) as u64
}

struct Channels {
    scene: u16,
    summary: u16,
    particles: u16,
    view: u16,
    checkpoint: u16,
}

/// One open MCAP segment, written to `<name>.partial` until finished.
pub struct EventLog {
    writer: Writer<BufWriter<File>>,
    channels: Channels,
    partial: PathBuf,
    path: PathBuf,
}

fn no_metadata() -> BTreeMap<String, String> {
    BTreeMap::new()
}

impl EventLog {
    /// Open a segment and write the scene and build at its start (as a
    /// message and as MCAP metadata records): the scene's TOML when given
    /// (segment 0), its hash always. `coupled`: the run has a fluid grid,
    /// and its summaries carry the fluid solver's fields.
    pub fn create(
        path: &Path,
        scene_toml: Option<&str>,
        scene_hash: &str,
        build: &BuildInfo,
        coupled: bool,
    ) -> Result<EventLog, RecordError> {
        let fail = |e: &dyn std::fmt::Display| RecordError::write(path, e);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| fail(&e))?;
        }
        let partial = PathBuf::from(format!("{}{}", path.display(), layout::PARTIAL));
        let file = File::create(&partial).map_err(|e| fail(&e))?;
        let mut writer = WriteOptions::new()
            .profile("")
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE))
            .create(BufWriter::new(file))
            .map_err(|e| fail(&e))?;
        let mut channel = |topic: &str, schema: Option<(&str, &str)>, encoding: &str| -> Result<u16, RecordError> {
            let schema_id = match schema {
                Some((name, data)) => writer
                    .add_schema(name, "jsonschema", data.as_bytes())
                    .map_err(|e| fail(&e))?,
                None => 0,
            };
            writer
                .add_channel(schema_id, topic, encoding, &no_metadata())
                .map_err(|e| fail(&e))
        };
        let channels = Channels {
            scene: channel(TOPIC_SCENE, Some(("mush.Scene", SCENE_SCHEMA)), "json")?,
            summary: channel(
                TOPIC_SUMMARY,
                Some((
                    "mush.StepSummary",
                    if coupled {
                        SUMMARY_SCHEMA_COUPLED
                    } else {
                        SUMMARY_SCHEMA
                    },
                )),
                "json",
            )?,
            particles: channel(TOPIC_PARTICLES, None, "mush-frame-v1")?,
            view: channel(TOPIC_VIEW, Some(("foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)), "json")?,
            checkpoint: channel(TOPIC_CHECKPOINT, None, "mush-state-v1")?,
        };
        let mut log = EventLog {
            writer,
            channels,
            partial,
            path: path.to_path_buf(),
        };
        let mut scene_message = serde_json::json!({ "scene_hash": scene_hash, "build": build });
        if let Some(toml) = scene_toml {
            scene_message["toml"] = serde_json::Value::from(toml);
        }
        log.write(log.channels.scene, 0, 0, scene_message.to_string().as_bytes())?;
        let metadata = [
            (
                "scene",
                BTreeMap::from([("scene_hash".to_string(), scene_hash.to_string())]),
            ),
            ("build", build.as_map()),
        ];
        for (name, map) in metadata {
            log.writer
                .write_metadata(&Metadata {
                    name: name.to_string(),
                    metadata: map,
                })
                .map_err(|e| fail(&e))?;
        }
        Ok(log)
    }

    fn write(&mut self, channel_id: u16, step: u64, time_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        let header = MessageHeader {
            channel_id,
            sequence: step as u32,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| RecordError::write(&self.path, e))
    }

    pub fn summary(&mut self, s: &StepSummary) -> Result<(), RecordError> {
        let json = serde_json::to_vec(s).map_err(|e| RecordError::write(&self.path, e))?;
        self.write(self.channels.summary, s.step, log_time(s.time), &json)
    }

    /// A particle frame: the columns in `mush-frame-v1` layout.
    pub fn particles(&mut self, step: u64, time: f64, columns: &[Column]) -> Result<(), RecordError> {
        let bytes = encode_frame(step, time, columns);
        self.write(self.channels.particles, step, log_time(time), &bytes)
    }

    /// The particles as Foxglove spheres, coloured by species.
    pub fn view(&mut self, state: &State) -> Result<(), RecordError> {
        let json = scene_update(state);
        self.write(self.channels.view, state.step, log_time(state.time), json.as_bytes())
    }

    pub fn checkpoint(&mut self, state: &State) -> Result<(), RecordError> {
        let bytes = state.to_bytes();
        self.write(self.channels.checkpoint, state.step, log_time(state.time), &bytes)
    }

    /// Finish the file (summary section, footer), flush it and give it its
    /// final name. Returns the final path.
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        let fail = |e: &dyn std::fmt::Display| RecordError::write(&self.path, e);
        self.writer.finish().map_err(|e| fail(&e))?;
        let file = self.writer.into_inner();
        let file = file.into_inner().map_err(|e| fail(&e.error()))?;
        file.sync_all().map_err(|e| fail(&e))?;
        drop(file);
        std::fs::rename(&self.partial, &self.path).map_err(|e| fail(&e))?;
        Ok(self.path)
    }
}

/// `mush-frame-v1`: magic, step u64, time f64, n u64, column count u32, then
/// per column: name length u16, name (UTF-8), type u8, n values; all
/// little-endian. Missing columns are left out.
pub fn encode_frame(step: u64, time: f64, columns: &[Column]) -> Vec<u8> {
    let n = columns.first().map_or(0, |c| match &c.values {
        Values::U16(v) => v.len(),
        Values::U32(v) => v.len(),
        Values::F64(v) => v.len(),
        Values::Missing => 0,
    });
    let present: Vec<&Column> = columns.iter().filter(|c| c.values != Values::Missing).collect();
    let mut out = Vec::with_capacity(64 + present.len() * (24 + 8 * n));
    out.extend_from_slice(FRAME_MAGIC);
    out.extend_from_slice(&step.to_le_bytes());
    out.extend_from_slice(&time.to_le_bytes());
    out.extend_from_slice(&(n as u64).to_le_bytes());
    out.extend_from_slice(&(present.len() as u32).to_le_bytes());
    for c in present {
        out.extend_from_slice(&(c.name.len() as u16).to_le_bytes());
        out.extend_from_slice(c.name.as_bytes());
        match &c.values {
            // Little-endian values copied whole (the target is little-endian,
            // `state.rs`).
            Values::U16(v) => {
                out.push(DTYPE_U16);
                out.extend_from_slice(bytemuck::cast_slice(v));
            }
            Values::U32(v) => {
                out.push(DTYPE_U32);
                out.extend_from_slice(bytemuck::cast_slice(v));
            }
            Values::F64(v) => {
                out.push(DTYPE_F64);
                out.extend_from_slice(bytemuck::cast_slice(v));
            }
            Values::Missing => unreachable!("filtered above"),
        }
    }
    out
}

/// Colours cycled through by species index (RGB, 0–1).
const SPECIES_COLOURS: [[f64; 3]; 6] = [
    [0.85, 0.55, 0.25],
    [0.25, 0.55, 0.85],
    [0.40, 0.75, 0.40],
    [0.80, 0.35, 0.50],
    [0.60, 0.50, 0.80],
    [0.70, 0.70, 0.70],
];

/// A `foxglove.SceneUpdate` with one entity holding every particle as a
/// sphere (diameter as size), in frame `world`, positions in metres.
fn scene_update(state: &State) -> String {
    use std::fmt::Write;
    let ns = log_time(state.time);
    let (sec, nsec) = (ns / 1_000_000_000, ns % 1_000_000_000);
    let p = &state.particles;
    let mut s = String::with_capacity(200 + p.len() * 190);
    let _ = write!(
        s,
        r#"{{"deletions":[],"entities":[{{"timestamp":{{"sec":{sec},"nsec":{nsec}}},"frame_id":"world","id":"particles","lifetime":{{"sec":0,"nsec":0}},"frame_locked":false,"metadata":[],"arrows":[],"cubes":[],"cylinders":[],"lines":[],"triangles":[],"texts":[],"models":[],"spheres":["#
    );
    for k in 0..p.len() {
        let x = p.position[k];
        let d = 2.0 * p.radius[k];
        let [r, g, b] = SPECIES_COLOURS[p.species[k] as usize % SPECIES_COLOURS.len()];
        if k > 0 {
            s.push(',');
        }
        let _ = write!(
            s,
            r#"{{"pose":{{"position":{{"x":{},"y":{},"z":{}}},"orientation":{{"x":0,"y":0,"z":0,"w":1}}}},"size":{{"x":{d},"y":{d},"z":{d}}},"color":{{"r":{r},"g":{g},"b":{b},"a":1}}}}"#,
            x.x, x.y, x.z
        );
    }
    s.push_str("]}]}");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::{ParticleState, Vec3};

    fn schema_keys(schema: &str) -> Vec<String> {
        let v: serde_json::Value = serde_json::from_str(schema).unwrap();
        v["properties"].as_object().unwrap().keys().cloned().collect()
    }

    #[test]
    fn summary_schemas_name_the_fields_a_summary_writes() {
        let base = schema_keys(SUMMARY_SCHEMA);
        assert_eq!(base.len(), 10);
        let coupled = schema_keys(SUMMARY_SCHEMA_COUPLED);
        assert_eq!(coupled.len(), 18);
        assert!(base.iter().all(|k| coupled.contains(k)));
        // A summary after a fluid step writes exactly the coupled keys.
        let mut s = StepSummary {
            step: 1,
            time: 1e-5,
            state_hash: String::new(),
            chain_hash: String::new(),
            kinetic_energy: 0.0,
            rotational_energy: 0.0,
            max_overlap: 0.0,
            min_gap: None,
            contacts: 0,
            solver_iterations: 0,
            fluid_step: None,
            momentum_iterations: None,
            pressure_iterations: None,
            momentum_residual: None,
            pressure_residual: None,
            continuity_residual: None,
            cfl: None,
            clipped_cells: None,
        };
        let keys = |s: &StepSummary| -> Vec<String> {
            let v = serde_json::to_value(s).unwrap();
            v.as_object().unwrap().keys().cloned().collect()
        };
        assert_eq!(keys(&s), base);
        s.fluid_step = Some(true);
        s.momentum_iterations = Some(3);
        s.pressure_iterations = Some(7);
        s.momentum_residual = Some(1e-9);
        s.pressure_residual = Some(1e-9);
        s.continuity_residual = Some(1e-9);
        s.cfl = Some(0.01);
        s.clipped_cells = Some(0);
        assert_eq!(keys(&s), coupled);
    }

    #[test]
    fn log_time_is_simulated_nanoseconds() {
        // 250 steps of dt = 1e-5 s: t = 2.5e-3 s = 2 500 000 ns.
        assert_eq!(log_time(250.0 * 1e-5), 2_500_000);
        assert_eq!(log_time(0.0), 0);
    }

    #[test]
    fn view_is_valid_json_with_one_sphere_per_particle() {
        let mut p = ParticleState::default();
        p.push(0, 1e-3, Vec3::new(0.1, 0.2, 0.3), Vec3::zeros());
        p.push(1, 2e-3, Vec3::new(0.4, 0.5, 0.6), Vec3::zeros());
        let state = State {
            step: 3,
            time: 1.5,
            particles: p,
            ..Default::default()
        };
        let v: serde_json::Value = serde_json::from_str(&scene_update(&state)).unwrap();
        let e = &v["entities"][0];
        assert_eq!(e["timestamp"]["sec"], 1);
        assert_eq!(e["timestamp"]["nsec"], 500_000_000);
        let spheres = e["spheres"].as_array().unwrap();
        assert_eq!(spheres.len(), 2);
        assert_eq!(spheres[1]["size"]["x"], 4e-3);
        assert_eq!(spheres[0]["pose"]["position"]["z"], 0.3);
    }
}
