//! What the end-to-end tests share: the built `mush` binary and a fresh
//! temporary directory per test. Each test binary uses a part of it.
#![allow(dead_code)]

pub mod front;

use std::path::PathBuf;
use std::process::{Command, Output};

pub const MUSH: &str = env!("CARGO_BIN_EXE_mush");

/// An empty directory `mush-<suite>-<pid>-<name>` under the system's temp dir.
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mush-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Run `mush` with `args`.
pub fn mush(args: &[&str]) -> Output {
    Command::new(MUSH).args(args).output().expect("the mush binary runs")
}

/// Run `mush` expecting success; its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = mush(args);
    assert!(
        out.status.success(),
        "mush {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Melt injected through the floor of a small packed bed on a fluid grid: a
/// shrunk `cases/bench_injection_quarter.toml` (176 spheres, 8 × 5 cells of
/// 12 mm; the melt advances every 67 DEM steps, 400 steps), named `name`,
/// recording as `output` (the body of its `[output]` table) says.
pub fn injection_bed(name: &str, output: &str) -> String {
    format!("name = \"{name}\"\n{INJECTION_BED}[output]\n{output}")
}

const INJECTION_BED: &str = r#"gravity = [0.0, -9.81, 0.0]
[domain]
dimension = 2
lo = [0.0, 0.0, 0.0]
hi = [0.096, 0.06, 0.004]
[[species]]
name = "crystal"
density = 3300.0
diameter = 4e-3
[[initial.region]]
kind = "lattice"
species = "crystal"
lattice = "hexagonal"
spacing = 4.1e-3
first = [2.05e-3, 2.0e-3, 2.0e-3]
counts = [22, 8, 1]
jitter = 50e-6
seed = 2019
[contact]
kn = 1000.0
en = 0.7
friction = 0.1
[fluid]
density = 2650.0
viscosity = 0.2
[fluid.grid]
cells = [8, 5, 1]
dt = 1e-3
kernel = "cell"
outlet = "y_hi"
[[fluid.grid.inlet]]
side = "y_lo"
from = [0.04, 0.0, 0.0]
to = [0.056, 0.0, 0.0]
speed = 0.023
[drag]
law = "gidaspow"
[numerics]
dt = "auto"
steps_per_contact = 50
steps = 400
"#;
