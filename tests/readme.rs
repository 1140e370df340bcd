//! Every command of README.md, run as written, so that the README cannot drift from the CLI.
//!
//! The commands are read from the README's `sh` blocks. Each must have an entry below saying
//! how it is tested: most run exactly as written; a long one (a benchmark, the paper's
//! full-size pair) runs a small variant of itself that parses the same arguments and checks the
//! same scenes. They run from a scratch directory that links the repository's `cases/`, so the
//! README's relative paths resolve as from the top directory while its outputs (`runs/…`) stay
//! out of the repository; `mush` is the binary under test.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use common::{temp_dir, MUSH};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// How a README command is tested.
#[derive(Clone, Copy, Debug)]
enum How {
    /// `mush …`, exactly as written.
    AsWritten,
    /// A smaller variant of a long command (the reason in the entry's comment).
    Instead(&'static [&'static str]),
    /// Checked by a test of its own below.
    OwnTest,
}

use How::*;

/// Every command of the README, in its order, and how each is tested.
const COMMANDS: &[(&str, How)] = &[
    ("cargo run --release -- demo", OwnTest),
    ("tests/run", OwnTest),
    ("cargo install --locked --path .", OwnTest),
    ("mush pair cases/run1_smoke.toml --vary lubrication.enabled=true,false", AsWritten),
    ("mush pair cases/run1_3d_smoke.toml --vary lubrication.enabled=true,false", AsWritten),
    ("mush pair cases/run2_smoke.toml --vary lubrication.enabled=true,false", AsWritten),
    // The paper's sizes run for hours: check both variants of each pair instead.
    (
        "mush pair cases/run1.toml --set lubrication.enabled=false --vary contact.en=0.7,0.01",
        Instead(&[
            "check cases/run1.toml --set lubrication.enabled=false --set contact.en=0.7",
            "check cases/run1.toml --set lubrication.enabled=false --set contact.en=0.01",
        ]),
    ),
    (
        "mush pair cases/run2.toml --vary lubrication.enabled=true,false",
        Instead(&[
            "check cases/run2.toml --set lubrication.enabled=true",
            "check cases/run2.toml --set lubrication.enabled=false",
        ]),
    ),
    ("mush cases", AsWritten),
    ("mush check cases/smoke_box.toml", AsWritten),
    (
        "mush run cases/smoke_box.toml --out runs/smoke --set contact.en=0.5 --threads 2",
        AsWritten,
    ),
    ("mush verify runs/smoke", AsWritten),
    ("mush replay runs/smoke --verify", AsWritten),
    ("mush resume runs/smoke", AsWritten),
    ("mush pair cases/smoke_box.toml --vary contact.friction=0.3,0.0", AsWritten),
    ("mush prepare cases/demo.toml --out runs/demo-bed.state", AsWritten),
    // runs/demo is the demo's run: here a shorter run of the demo's scene stands in for it
    // (made before the tour, see `tour`).
    ("mush analyze runs/demo --near 0.06,0.03,0.002 --k 50 --at-step 0", AsWritten),
    ("mush export vtk runs/demo --every 2", AsWritten),
    ("mush metrics runs/run2_smoke-pair", AsWritten),
    ("mush dump runs/smoke --step 200", AsWritten),
    ("mush validate --list", AsWritten),
    (
        "mush theory point --phi-ratio 0.9 --phimax 0.64 --beta 30 --d 1e-3 --eta 100 --rho-p 2700 --rho-f 2400 --vp 1e-4 --vf 1e-5 --json",
        AsWritten,
    ),
    ("mush theory montecarlo --n 1000000 --seed 1 --json", AsWritten),
    // The benchmarks take minutes by design: the same subcommands on tiny sizes.
    ("mush bench dem", Instead(&["bench dem --settle 5 --timed 5 --threads 1"])),
    (
        "mush bench peers",
        Instead(&["bench peers --scenes cases/bench_dem_10k.toml --settle 5 --timed 5 --threads 1 --lmp no-such-lmp"]),
    ),
    ("mush bench record", Instead(&["bench record --steps 5 --threads 1"])),
    (
        "mush bench melt",
        Instead(&["bench melt --settle 5 --timed 5 --repeats 1 --threads 1"]),
    ),
    (
        "mush bench fluid",
        Instead(&["bench fluid --grids-2d 20x10 --grids-3d 8x4x4 --warmup 1 --steps 2 --threads 1"]),
    ),
    (
        "mush bench coupled",
        Instead(&["bench coupled --scales 1 --threads 1 --duration 0.002"]),
    ),
];

/// The commands of the README's `sh` blocks: comments dropped, continued lines joined,
/// whitespace collapsed.
fn readme_commands() -> Vec<String> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("README.md")).expect("README.md");
    let mut out = Vec::new();
    let mut in_block = false;
    let mut pending = String::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block && line.trim() == "```sh";
            continue;
        }
        if !in_block {
            continue;
        }
        let code = match line.find(" #") {
            Some(k) => &line[..k],
            None => line,
        };
        let (code, continued) = match code.trim_end().strip_suffix('\\') {
            Some(c) => (c, true),
            None => (code, false),
        };
        pending.push(' ');
        pending.push_str(code);
        if !continued {
            let command = pending.split_whitespace().collect::<Vec<_>>().join(" ");
            if !command.is_empty() {
                out.push(command);
            }
            pending.clear();
        }
    }
    out
}

/// A scratch directory laid out like the repository's top for the README's paths.
fn scratch(name: &str) -> PathBuf {
    let dir = temp_dir("readme", name);
    std::os::unix::fs::symlink(Path::new(ROOT).join("cases"), dir.join("cases")).unwrap();
    dir
}

/// Runs `mush ARGS` in `dir`, expecting success; its stdout.
fn run_in(dir: &Path, args: &str) -> String {
    let started = Instant::now();
    let out = Command::new(MUSH)
        .args(args.split_whitespace())
        .current_dir(dir)
        .output()
        .expect("the mush binary runs");
    assert!(
        out.status.success(),
        "`mush {args}` (README) failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("mush {args}: {:.1} s", started.elapsed().as_secs_f64());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn every_readme_command_has_a_test() {
    let readme = readme_commands();
    let known: Vec<&str> = COMMANDS.iter().map(|(c, _)| *c).collect();
    for command in &readme {
        assert!(
            known.contains(&command.as_str()),
            "README command `{command}` has no entry in tests/readme.rs (say how it is tested)"
        );
    }
    for command in &known {
        assert!(
            readme.iter().any(|c| c == command),
            "tests/readme.rs lists `{command}`, which is no longer in the README"
        );
    }
}

#[test]
fn the_readme_commands_run_as_written() {
    let dir = scratch("tour");
    // The tour's `runs/demo` is the demo's run; a tenth of it (0.1 s of the same scene, from the
    // same prepared bed, same recording cadence) stands in here: the demo has its own test.
    run_in(&dir, "run cases/demo.toml --out runs/demo --set numerics.duration=0.1");
    let mut seen = 0;
    for command in readme_commands() {
        let Some((_, how)) = COMMANDS.iter().find(|(c, _)| *c == command) else {
            continue;
        };
        match how {
            AsWritten => {
                let args = command.strip_prefix("mush ").expect("a mush command");
                run_in(&dir, args);
            }
            Instead(variants) => variants.iter().for_each(|v| drop(run_in(&dir, v))),
            OwnTest => continue,
        }
        seen += 1;
    }
    assert!(seen >= 20, "only {seen} README commands ran");
    // What the tour says it writes.
    for path in [
        "runs/smoke/MANIFEST.b3",
        "runs/demo-bed.state",
        "runs/demo-analysis/index.html",
        "runs/demo-vtk/particles.pvd",
        "runs/demo-vtk/melt.pvd",
        "runs/run2_smoke-pair-metrics/delays.json",
    ] {
        assert!(dir.join(path).is_file(), "{path} is missing after the tour");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `cargo run --release -- demo` is `mush demo` in the top directory: the whole demo, from the
/// scratch directory. About half a minute on 2 quiet cores, several on a busy machine: ignored
/// by default (`cargo test --release --test readme -- --ignored` runs it).
#[test]
#[ignore]
fn the_demo_runs_as_written() {
    let dir = scratch("demo");
    let out = run_in(&dir, "demo");
    for line in [
        "$ mush check cases/demo.toml",
        "$ mush verify runs/demo",
        "$ mush export vtk runs/demo --out runs/demo-vtk",
        "What happened, in the terms of Carrara et al. (2019):",
        "cavity above the inlet",
        "dominant force on the group over time",
    ] {
        assert!(out.contains(line), "the demo did not print {line:?}:\n{out}");
    }
    assert!(dir.join("runs/demo-analysis/index.html").is_file());
    assert!(dir.join("runs/demo-vtk/particles.pvd").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tests/run` is the project's test command (it runs this very test): its script must run the
/// whole workspace's tests with the release build, then the interop tests; CI runs it.
#[test]
fn the_test_command_is_the_release_test_run() {
    let script = std::fs::read_to_string(Path::new(ROOT).join("tests/run")).unwrap();
    assert!(script.contains("cargo test --release --workspace --locked --no-fail-fast"));
    assert!(script.contains("pytest -q tests/interop"));
    let syntax = Command::new("bash")
        .args(["-n", "tests/run"])
        .current_dir(ROOT)
        .status()
        .unwrap();
    assert!(syntax.success(), "tests/run is not valid bash");
    let ci = std::fs::read_to_string(Path::new(ROOT).join(".ci/run")).unwrap();
    assert!(ci.contains("exec tests/run"));
}

/// `cargo install --locked --path .` installs the `mush` binary of the top package: checked with
/// `cargo metadata` (the install itself builds with the release profile this suite already
/// built; `cargo install --locked --path . --root DIR` then copies it).
#[test]
fn cargo_install_finds_the_mush_binary() {
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--locked",
            "--offline",
            "--no-deps",
            "--format-version",
            "1",
        ])
        .current_dir(ROOT)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let metadata: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let root = Path::new(ROOT).join("Cargo.toml");
    let package = metadata["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| Path::new(p["manifest_path"].as_str().unwrap()) == root)
        .expect("the top package");
    let bins: Vec<&str> = package["targets"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"))
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert_eq!(bins, ["mush"]);
}
