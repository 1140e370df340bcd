//! `members.json`, the file at the top of an ensemble's directory (written by `mush ensemble`):
//! the scene, the varied key and its values, and every member — one realization of the
//! initial bed (the scene's region seeds shifted by the member's offset), run as a pair in
//! its own sub-directory, `seed=<seed>/`, laid out as `mush pair` lays out a pair.

use std::path::Path;

use mush_engine::pair::PairSummary;
use serde::{Deserialize, Serialize};

/// The name of the file.
pub const MEMBERS: &str = "members.json";

/// `members.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EnsembleMembers {
    /// The scene's name.
    pub scene: String,
    /// The blake3 of the scene every member derives from (`--set` applied, the seeds as
    /// written): a rerun with another scene is refused.
    pub scene_hash: String,
    /// The key varied within each member and its values, in order (the difference is
    /// second − first).
    pub key: String,
    pub values: Vec<String>,
    /// The scene keys of the seeds a member shifts (`initial.region.<i>.seed`).
    pub seed_keys: Vec<String>,
    pub members: Vec<Member>,
}

/// One realization.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Member {
    /// The first seeded region's seed (the others are shifted by the same offset).
    pub seed: u64,
    /// Added to every region's seed as written.
    pub offset: u64,
    /// The member's pair directory, relative to the ensemble's.
    pub dir: String,
    /// The pair's summary once every variant has finished (as in its `pair.json`).
    pub pair: Option<PairSummary>,
}

impl EnsembleMembers {
    pub fn read(dir: &Path) -> Result<EnsembleMembers, String> {
        let path = dir.join(MEMBERS);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: cannot read it ({e})", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{} is not an ensemble's member list ({e})", path.display()))
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = serde_json::to_vec_pretty(self).expect("a member list always serialises");
        bytes.push(b'\n');
        bytes
    }
}

/// The directory name of the member with this seed.
pub fn member_dir_name(seed: u64) -> String {
    format!("seed={seed}")
}

/// Whether `dir` is the output directory of `mush ensemble`.
pub fn is_ensemble(dir: &Path) -> bool {
    dir.join(MEMBERS).is_file() && !dir.join("manifest.json").exists()
}
