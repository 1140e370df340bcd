//! `mush metrics BASE --against OTHER …` on synthetic ensembles with a known answer: members
//! made of the run-metrics tests' falling block (`common::front`), whose delays are set by the
//! blocks' speeds. BASE's first runs fall at 0.1 m/s, the second runs of its three members at
//! 0.05, 0.0625 and 0.08 m/s; ensemble `slower` has first runs at 0.08 m/s and `faster` at
//! 0.2 m/s, the same second runs — they differ from BASE in one scene key, the block's
//! initial velocity.
//!
//! A drop Δ of the block is reached after Δ/v, so a delay is Δ (1/v₂ − 1/v₁): changing v₁ moves
//! every member's delay by Δ (1/v₁ − 1/v₁'), while the scatter of the delay is Δ sd(1/v₂) over
//! the members, the same in both ensembles. With sd(1/v₂) = sd(20, 16, 12.5) = 3.7528 s/m: for
//! 0.08 m/s the change is −2.5 s/m · Δ, within the scatter for every delay; for 0.2 m/s it is
//! +5 s/m · Δ, beyond it (1.33 ×) but within 2 se (2 √(2/3) · 3.7528 = 6.13 s/m).

mod common;

use common::front::record;
use common::ok;
use std::path::{Path, PathBuf};

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn close(value: &serde_json::Value, expected: f64, tolerance: f64) {
    let v = value.as_f64().unwrap_or_else(|| panic!("not a number: {value}"));
    assert!((v - expected).abs() <= tolerance, "{v} ≠ {expected}");
}

const SECOND: [f64; 3] = [0.05, 0.0625, 0.08];

/// An ensemble directory `name` of three members: first runs at `first` m/s, second at SECOND.
fn ensemble(dir: &Path, name: &str, first: f64) -> PathBuf {
    let ens = dir.join(name);
    let mut members = Vec::new();
    for (k, v) in SECOND.iter().enumerate() {
        let seed = 7 + k as u64;
        let member = ens.join(format!("seed={seed}"));
        std::fs::create_dir_all(&member).unwrap();
        for (variant, speed) in [("speed=first", first), ("speed=second", *v)] {
            let run = record(dir, "tmp", speed);
            std::fs::rename(&run, member.join(variant)).unwrap();
        }
        let pair = serde_json::json!({"key": "speed", "shared_initial_state_hash": "-", "runs": [
            {"value": "first", "dir": "speed=first", "final_state_hash": "-", "chain_hash": "-"},
            {"value": "second", "dir": "speed=second", "final_state_hash": "-", "chain_hash": "-"}]});
        std::fs::write(member.join("pair.json"), pair.to_string()).unwrap();
        members.push(serde_json::json!({"seed": seed, "offset": k, "dir": format!("seed={seed}"), "pair": pair}));
    }
    let plan = serde_json::json!({"scene": "synthetic_front", "scene_hash": "-", "key": "speed",
        "values": ["first", "second"], "seed_keys": ["initial.region.0.seed"], "members": members});
    std::fs::write(ens.join("members.json"), plan.to_string()).unwrap();
    ens
}

#[test]
fn the_key_that_moves_the_delays_beyond_the_scatter_is_found() {
    let dir = common::temp_dir("sensitivity", "synthetic");
    let base = ensemble(&dir, "base", 0.1);
    let slower = ensemble(&dir, "slower", 0.08);
    let faster = ensemble(&dir, "faster", 0.2);
    let out = dir.join("sensitivity");
    let printed = ok(&[
        "metrics",
        path(&base),
        "--against",
        path(&slower),
        "--against",
        path(&faster),
        "--out",
        path(&out),
        "--column-width",
        "1.2",
        "--onset-depth",
        "10",
    ]);
    assert!(printed.contains("moves it"), "{printed}");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("sensitivity.json")).unwrap()).unwrap();
    let sd_inverse = {
        let x = SECOND.map(|v| 1.0 / v);
        let m = x.iter().sum::<f64>() / 3.0;
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 2.0).sqrt()
    };
    assert!((sd_inverse - 3.7528).abs() < 1e-4, "{sd_inverse}");
    for (k, first, exceeds) in [(0, 0.08, false), (1, 0.2, true)] {
        let c = &s["comparisons"][k];
        // The one key that differs: the block's initial velocity.
        let keys = c["keys"].as_array().unwrap();
        assert_eq!(keys.len(), 1, "{keys:?}");
        assert_eq!(keys[0]["key"], "initial.region.1.velocity.value");
        assert_eq!(keys[0]["base"], "[0.0, -0.1, 0.0]");
        assert_eq!(keys[0]["other"], format!("[0.0, {}, 0.0]", -first));
        // Onset after a 2.6 mm drop, half the tank after 8 mm, and every common displacement.
        let per_metre = 1.0 / 0.1 - 1.0 / first;
        let mut checked = 0;
        for d in c["delays"].as_array().unwrap() {
            let drop = match d["metric"].as_str().unwrap() {
                "plume_onset" => 0.0026,
                "plume_half_tank" => 0.008,
                _ if d["series"] == "plume_front" => d["displacement"].as_f64().unwrap(),
                _ => continue,
            };
            if d["change"].is_null() {
                continue;
            }
            close(&d["change"], drop * per_metre, 1e-9);
            close(&d["scatter"], drop * sd_inverse, 1e-9);
            close(&d["standard_error"], drop * sd_inverse * (2.0f64 / 3.0).sqrt(), 1e-9);
            assert_eq!(d["exceeds_scatter"], exceeds, "{d}");
            assert_eq!(d["exceeds_two_standard_errors"], false, "{d}");
            checked += 1;
        }
        assert!(checked >= 12, "{checked} delays checked");
        assert_eq!(c["moved"].as_array().unwrap().is_empty(), !exceeds);
    }
    // The plume front's displacements are common to the three ensembles: ten up to the
    // smallest total drop, 10 mm (0.05 m/s over 0.2 s).
    let moved = s["displacements"]["plume_front"].as_array().unwrap();
    assert_eq!(moved.len(), 10);
    close(&moved[9], 0.01, 1e-9);
    assert!(out.join("sensitivity.svg").is_file());
    assert!(out.join("index.html").is_file());
    // A directory that is not an ensemble is refused.
    let err = common::mush(&[
        "metrics",
        path(&base),
        "--against",
        path(&dir.join("base").join("seed=7")),
    ]);
    assert!(!err.status.success());
}
