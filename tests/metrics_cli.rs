//! `mush metrics` end to end on synthetic records with a known answer: runs without gravity,
//! melt or contacts (every crystal keeps its initial velocity, so positions are linear in time),
//! recorded by `mush run` — a bed whose lower front is a square wave of four periods, and a
//! block of 16 crystals falling away from it at a set speed — and a pair of two such runs whose
//! blocks fall at different speeds, with its `pair.json` written as `mush pair` writes it.

mod common;

use common::front::record;
use common::ok;
use std::path::Path;

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn close(value: &serde_json::Value, expected: f64, tolerance: f64) {
    let v = value.as_f64().unwrap_or_else(|| panic!("not a number: {value}"));
    assert!((v - expected).abs() <= tolerance, "{v} ≠ {expected}");
}

#[test]
fn metrics_of_a_synthetic_run_and_pair_have_the_known_answers() {
    let dir = common::temp_dir("metrics", "synthetic");
    let fast = record(&dir, "fast", 0.1);
    let out = dir.join("fast-metrics");
    // Onset when the block's bottom is 10 d̄ below the front's median (45.4 mm): at 35.4 mm.
    let printed = ok(&[
        "metrics",
        path(&fast),
        "--out",
        path(&out),
        "--column-width",
        "1.2",
        "--onset-depth",
        "10",
    ]);
    assert!(printed.contains("41 analysed steps"), "{printed}");
    let m = json(&out.join("metrics.json"));
    assert_eq!(m["columns"].as_u64(), Some(24), "{m}");
    // A square-wave front of four periods over 28.8 mm: λ = 7.2 mm. Sampled at six columns a
    // period (44.2 and 46.6 mm: ± 1.2 mm about the mean), its mode has amplitude
    // 2|H|/n = (4/3) · 1.2 mm.
    let w = &m["last_wavelength"];
    assert_eq!(w["mode"].as_u64(), Some(4), "{m}");
    close(&w["wavelength"], 7.2e-3, 1e-12);
    close(&w["amplitude"], 1.6e-3, 1e-9);
    // The block's bottom 38 mm − 0.1 m/s · t: 2.6 mm lower at t = 0.026 s (onset), at 30 mm
    // (half the 60 mm tank) at t = 0.08 s.
    close(&m["events"]["plume_onset"], 0.026, 1e-9);
    close(&m["events"]["plume_half_tank"], 0.08, 1e-9);
    assert!(m["events"]["cavity_reaches_top"].is_null());
    for file in [
        "metrics.parquet",
        "front.parquet",
        "heights.svg",
        "wavelength.svg",
        "circulation.svg",
        "index.html",
    ] {
        assert!(out.join(file).is_file(), "{file}");
    }

    // The pair: the same scene with the block at half the speed is 0.026 s later at onset and
    // 0.08 s later at half the tank height; every level of the plume front is reached later by
    // the time it takes the slow block, (h0 − h)/0.05 − (h0 − h)/0.1.
    let pair = dir.join("pair");
    std::fs::create_dir_all(&pair).unwrap();
    for (name, speed) in [("speed=0.1", 0.1), ("speed=0.05", 0.05)] {
        let run = record(&dir, "tmp", speed);
        std::fs::rename(&run, pair.join(name)).unwrap();
    }
    std::fs::write(
        pair.join("pair.json"),
        r#"{"key": "speed", "shared_initial_state_hash": "-", "runs": [
            {"value": "0.1", "dir": "speed=0.1", "final_state_hash": "-", "chain_hash": "-"},
            {"value": "0.05", "dir": "speed=0.05", "final_state_hash": "-", "chain_hash": "-"}]}"#,
    )
    .unwrap();
    let pair_out = dir.join("pair-metrics");
    let printed = ok(&[
        "metrics",
        path(&pair),
        "--out",
        path(&pair_out),
        "--column-width",
        "1.2",
        "--onset-depth",
        "10",
    ]);
    assert!(printed.contains("plume_onset"), "{printed}");
    let d = json(&pair_out.join("delays.json"));
    let events = d["events"].as_array().unwrap();
    close(&events[0]["delay"], 0.026, 1e-9);
    close(&events[1]["delay"], 0.08, 1e-9);
    let plume = &d["levels"][0];
    assert_eq!(plume["metric"], "plume_front");
    let levels = plume["levels"].as_array().unwrap();
    assert!(!levels.is_empty());
    for (h, delay) in levels.iter().zip(plume["delay"].as_array().unwrap()) {
        let drop = 0.038 - h.as_f64().unwrap();
        close(delay, drop / 0.05 - drop / 0.1, 1e-9);
    }
    for file in [
        "speed=0.1/metrics.json",
        "speed=0.05/metrics.parquet",
        "delays.svg",
        "index.html",
    ] {
        assert!(pair_out.join(file).is_file(), "{file}");
    }
}
