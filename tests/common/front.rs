//! The synthetic records of the run-metrics tests: runs without gravity, melt or contacts
//! (every crystal keeps its initial velocity, so positions are linear in time) of a bed whose
//! lower front is a square wave of four periods, and a block of 16 crystals falling away from
//! it at a set speed.

use std::path::{Path, PathBuf};

use super::ok;

/// The synthetic scene: d = 1 mm crystals 1.2 mm apart (surface gap 0.2 mm) over 24 columns of
/// 1.2 mm; the bed's rows at 46.6 … 57.4 mm, two more rows (44.2, 45.4 mm) under columns 0–2,
/// 6–8, 12–14 and 18–20; the block (4 × 4 crystals, bottom row at 38 mm) falls at `speed`.
pub fn scene(speed: f64) -> String {
    let mut s = format!(
        r#"
name = "synthetic_front"
gravity = [0.0, 0.0, 0.0]
[domain]
dimension = 2
lo = [0.0, 0.0, 0.0]
hi = [0.0288, 0.06, 0.001]
[[species]]
name = "crystal"
density = 2500.0
diameter = 1e-3
[[initial.region]]
kind = "lattice"
species = "crystal"
spacing = 0.0012
first = [0.0006, 0.0466, 0.0005]
counts = [24, 10, 1]
[[initial.region]]
kind = "lattice"
species = "crystal"
spacing = 0.0012
first = [0.0126, 0.038, 0.0005]
counts = [4, 4, 1]
velocity = {{ kind = "uniform", value = [0.0, {v}, 0.0] }}
"#,
        v = -speed
    );
    for b in 0..4 {
        s.push_str(&format!(
            "[[initial.region]]\nkind = \"lattice\"\nspecies = \"crystal\"\nspacing = 0.0012\nfirst = [{}, 0.0442, 0.0005]\ncounts = [3, 2, 1]\n",
            0.0006 + 0.0072 * b as f64
        ));
    }
    s.push_str(
        "[contact]\nkn = 1.0\nen = 0.7\nfriction = 0.3\n[numerics]\ndt = 1e-4\nsteps = 2000\n[output]\nevery = 50\n",
    );
    s
}

/// Records the synthetic scene with the block at `speed` into `dir/name` (`mush run`).
pub fn record(dir: &Path, name: &str, speed: f64) -> PathBuf {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, scene(speed)).unwrap();
    let run = dir.join(name);
    ok(&["run", file.to_str().unwrap(), "--out", run.to_str().unwrap()]);
    run
}
