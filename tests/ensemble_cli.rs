//! `mush ensemble` and `mush metrics ENSEMBLE` end to end: an ensemble of synthetic member
//! records (the run-metrics tests' falling block, `common::front`) whose delays are set by the
//! blocks' speeds, checked for each delay's mean, spread and verdict; and a tiny real ensemble
//! (two seeds of the shrunk injection bed, 400 steps) that is interrupted, damaged and run
//! again: finished members are kept, removed runs rerun and interrupted runs resumed to the
//! same hashes, and nothing that is not the ensemble's is touched.

mod common;

use common::front::record;
use common::{mush, ok};
use mush_engine::record::Manifest;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::RowAccessor;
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

fn metric<'a>(e: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    e["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["metric"] == name)
        .unwrap_or_else(|| panic!("no metric {name}"))
}

/// Sample mean and standard deviation, written out.
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let ss: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    (mean, (ss / (n - 1.0)).sqrt())
}

#[test]
fn an_ensemble_of_synthetic_members_has_the_known_delays_spread_and_verdict() {
    // Three members; in each, the first run's block falls at 0.1 m/s and the second's at
    // 0.05, 0.0625 and 0.08 m/s. The block's bottom starts at 38 mm: onset (10 d̄ = 10 mm below
    // the front's median, 45.4 mm) after a 2.6 mm drop, half the 60 mm tank after 8 mm; so the
    // delays are 2.6 mm/v − 0.026 s and 8 mm/v − 0.08 s, and when the plume front has moved
    // down by Δ, Δ (1/v − 1/0.1).
    let dir = common::temp_dir("ensemble", "synthetic");
    let ens = dir.join("ens");
    let speeds = [0.05, 0.0625, 0.08];
    let mut members = Vec::new();
    for (k, v) in speeds.iter().enumerate() {
        let seed = 7 + k as u64;
        let member = ens.join(format!("seed={seed}"));
        std::fs::create_dir_all(&member).unwrap();
        for (name, speed) in [("speed=0.1", 0.1), ("speed=slow", *v)] {
            let run = record(&dir, "tmp", speed);
            std::fs::rename(&run, member.join(name)).unwrap();
        }
        let pair = serde_json::json!({"key": "speed", "shared_initial_state_hash": "-", "runs": [
            {"value": "0.1", "dir": "speed=0.1", "final_state_hash": "-", "chain_hash": "-"},
            {"value": "slow", "dir": "speed=slow", "final_state_hash": "-", "chain_hash": "-"}]});
        std::fs::write(member.join("pair.json"), pair.to_string()).unwrap();
        members.push(serde_json::json!({"seed": seed, "offset": k, "dir": format!("seed={seed}"), "pair": pair}));
    }
    // A fourth member that has not finished is listed but not analysed.
    members.push(serde_json::json!({"seed": 10, "offset": 3, "dir": "seed=10", "pair": null}));
    let plan = serde_json::json!({"scene": "synthetic_front", "scene_hash": "-", "key": "speed",
        "values": ["0.1", "slow"], "seed_keys": ["initial.region.0.seed"], "members": members});
    std::fs::write(ens.join("members.json"), plan.to_string()).unwrap();

    let out = dir.join("ens-metrics");
    let printed = ok(&[
        "metrics",
        path(&ens),
        "--out",
        path(&out),
        "--column-width",
        "1.2",
        "--onset-depth",
        "10",
    ]);
    assert!(printed.contains("3 members"), "{printed}");
    let e = json(&out.join("ensemble.json"));
    assert_eq!(e["unfinished"], serde_json::json!([10]));
    assert_eq!(e["members"].as_array().unwrap().len(), 3);
    for (name, drop) in [("plume_onset", 0.0026), ("plume_half_tank", 0.008)] {
        let m = metric(&e, name);
        let delays: Vec<f64> = speeds.iter().map(|v| drop / v - drop / 0.1).collect();
        let (mean, sd) = mean_sd(&delays);
        let d = &m["difference"];
        assert_eq!(d["difference"]["n"], 3);
        close(&d["difference"]["mean"], mean, 1e-9);
        close(&d["difference"]["sd"], sd, 1e-9);
        close(&d["difference"]["se"], sd / 3f64.sqrt(), 1e-9);
        close(&d["t"], mean / (sd / 3f64.sqrt()), 1e-6);
        // The first runs are all alike (no scatter); the second's scatter is that of drop / v.
        let (_, sd_first) = mean_sd(&[drop / 0.1; 3]);
        let (_, sd_second) = mean_sd(&speeds.map(|v| drop / v));
        let scatter = (0.5 * (sd_first.powi(2) + sd_second.powi(2))).sqrt();
        close(&d["scatter"], scatter, 1e-9);
        assert_eq!(d["exceeds_two_standard_errors"], mean.abs() > 2.0 * sd / 3f64.sqrt());
        assert_eq!(d["exceeds_scatter"], mean.abs() > scatter);
        close(&m["conditions"][0]["mean"], drop / 0.1, 1e-9);
        close(&m["conditions"][1]["sd"], sd_second, 1e-9);
    }
    // Half tank: delays 0.08, 0.048, 0.02 s — mean 0.04933 s, sd 0.03005 s, 2 se 0.0347 s: the
    // paired test passes; the scatter 0.02125 s is exceeded too.
    let half = &metric(&e, "plume_half_tank")["difference"];
    assert_eq!(half["exceeds_two_standard_errors"], true);
    assert_eq!(half["exceeds_scatter"], true);
    // Every distance the plume front moves in all six runs.
    let mut checked = 0;
    for m in e["metrics"].as_array().unwrap() {
        if m["series"] != "plume_front" || m["difference"]["difference"]["n"] != 3 {
            continue;
        }
        let drop = m["displacement"].as_f64().unwrap();
        let (mean, sd) = mean_sd(&speeds.map(|v| drop / v - drop / 0.1));
        close(&m["difference"]["difference"]["mean"], mean, 1e-9);
        close(&m["difference"]["difference"]["sd"], sd, 1e-9);
        checked += 1;
    }
    assert!(checked >= 9, "{checked} plume-front distances reached by every run");

    // The table: one row per member, condition and metric; the difference rows are the delays.
    let file = std::fs::File::open(out.join("ensemble.parquet")).unwrap();
    let reader = SerializedFileReader::new(file).unwrap();
    let fields: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    assert_eq!(fields, ["member", "seed", "condition", "metric", "value"]);
    let metrics = e["metrics"].as_array().unwrap().len();
    let mut rows = 0;
    for row in reader.get_row_iter(None).unwrap() {
        let row = row.unwrap();
        rows += 1;
        if row.get_string(2).unwrap() == "difference" && row.get_string(3).unwrap() == "plume_half_tank" {
            let member = row.get_uint(0).unwrap() as usize;
            assert_eq!(row.get_ulong(1).unwrap(), 7 + member as u64);
            let v = row.get_double(4).unwrap();
            assert!((v - (0.008 / speeds[member] - 0.08)).abs() <= 1e-9, "{v}");
        }
    }
    assert_eq!(rows, 3 * 3 * metrics);
    for file in ["delays.svg", "event_delays.svg", "index.html"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}

/// The hashes of every run of an ensemble: (member dir, variant dir) → (final, chain).
fn hashes(ens: &Path) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    for m in json(&ens.join("members.json"))["members"].as_array().unwrap() {
        for r in m["pair"]["runs"].as_array().unwrap() {
            let run = ens.join(m["dir"].as_str().unwrap()).join(r["dir"].as_str().unwrap());
            let manifest = Manifest::read(&run).unwrap();
            assert!(manifest.complete);
            assert_eq!(manifest.final_state_hash, r["final_state_hash"].as_str().unwrap());
            out.push((
                run.display().to_string(),
                manifest.final_state_hash,
                manifest.chain_hash,
            ));
        }
    }
    out
}

#[test]
fn a_tiny_ensemble_runs_resumes_and_keeps_what_is_not_its_own() {
    let dir = common::temp_dir("ensemble", "tiny");
    let scene = dir.join("tiny.toml");
    std::fs::write(
        &scene,
        common::injection_bed("tiny", "every = 20\ncheckpoint_every = 100\n"),
    )
    .unwrap();
    let ens = dir.join("ens");
    let args = ["ensemble", path(&scene), "--seeds", "2", "--out", path(&ens)];
    let printed = ok(&args);
    assert!(printed.contains("2 members"), "{printed}");
    let plan = json(&ens.join("members.json"));
    let members = plan["members"].as_array().unwrap();
    assert_eq!(members.len(), 2);
    assert_eq!(plan["seed_keys"], serde_json::json!(["initial.region.0.seed"]));
    assert_eq!(
        (members[0]["seed"].as_u64(), members[1]["seed"].as_u64()),
        (Some(2019), Some(2020))
    );
    // The realizations differ; within one, both variants start from the same bed.
    let initial: Vec<&str> = members
        .iter()
        .map(|m| m["pair"]["shared_initial_state_hash"].as_str().unwrap())
        .collect();
    assert_ne!(initial[0], initial[1]);
    for m in members {
        let member = ens.join(m["dir"].as_str().unwrap());
        for v in ["lubrication.enabled=false", "lubrication.enabled=true"] {
            let manifest = Manifest::read(&member.join(v)).unwrap();
            assert_eq!(
                manifest.pair.unwrap().shared_initial_state_hash,
                m["pair"]["shared_initial_state_hash"].as_str().unwrap()
            );
        }
    }
    let first = hashes(&ens);

    // Run again: everything is kept, nothing rerun.
    let again = ok(&args);
    assert_eq!(again.matches("kept (hashes verified)").count(), 4, "{again}");
    assert_eq!(hashes(&ens), first);

    // A removed run is run again from its member's bed; a run stopped at its start (the
    // manifest written at step 0 and a half-written table, as a kill leaves it) is resumed.
    let removed = ens.join("seed=2020/lubrication.enabled=true");
    std::fs::remove_dir_all(&removed).unwrap();
    let stopped = ens.join("seed=2019/lubrication.enabled=false");
    let mut m = Manifest::read(&stopped).unwrap();
    for f in &m.files {
        if f.path != "scene.toml" && f.path != "initial.state" {
            std::fs::remove_file(stopped.join(&f.path)).unwrap();
        }
    }
    let _ = std::fs::remove_file(stopped.join("final.state"));
    m.files.retain(|f| f.path == "scene.toml" || f.path == "initial.state");
    m.complete = false;
    m.steps = 0;
    m.final_state_hash = m.initial_state_hash.clone();
    m.chain_hash = m.initial_state_hash.clone();
    m.write(&stopped).unwrap();
    std::fs::write(stopped.join("particles/part-00000.parquet.partial"), b"PAR1").unwrap();
    // Files that are not the ensemble's stay where they are.
    std::fs::write(ens.join("notes.txt"), b"mine").unwrap();
    std::fs::write(ens.join("seed=2019/notes.txt"), b"mine").unwrap();
    let resumed = ok(&args);
    assert!(
        resumed.contains("seed 2019 lubrication.enabled=false: resumed at step 0"),
        "{resumed}"
    );
    assert!(
        resumed.contains("seed 2020 lubrication.enabled=true: ran 400 steps"),
        "{resumed}"
    );
    assert_eq!(resumed.matches("kept (hashes verified)").count(), 2, "{resumed}");
    assert_eq!(
        hashes(&ens),
        first,
        "resumed and rerun members end with the same hashes"
    );
    assert!(!stopped.join("particles/part-00000.parquet.partial").exists());
    assert_eq!(std::fs::read(ens.join("seed=2019/notes.txt")).unwrap(), b"mine");
    ok(&["verify", path(&stopped)]);

    // A finished run whose file was damaged is refused, and nothing is deleted.
    let damaged = ens.join("seed=2020/lubrication.enabled=false/scene.toml");
    let mut bytes = std::fs::read(&damaged).unwrap();
    bytes.push(b'\n');
    std::fs::write(&damaged, &bytes).unwrap();
    let out = mush(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("fails its hashes"), "{stderr}");
    assert_eq!(std::fs::read(&damaged).unwrap(), bytes);
    bytes.pop();
    std::fs::write(&damaged, &bytes).unwrap();

    // A variant directory holding someone else's file is not claimed.
    let foreign = ens.join("seed=2020/lubrication.enabled=true");
    std::fs::remove_dir_all(&foreign).unwrap();
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), b"mine").unwrap();
    let out = mush(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("not a run of this ensemble"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(foreign.join("notes.txt")).unwrap(), b"mine");
    std::fs::remove_file(foreign.join("notes.txt")).unwrap();

    // Another scene into the same directory is refused, as is a directory that is not an
    // ensemble's.
    let out = mush(&[
        "ensemble",
        path(&scene),
        "--seeds",
        "2",
        "--set",
        "contact.en=0.5",
        "--out",
        path(&ens),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("another scene"));
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("data.csv"), b"1,2").unwrap();
    let out = mush(&["ensemble", path(&scene), "--seeds", "2", "--out", path(&other)]);
    assert!(!out.status.success());
    assert_eq!(std::fs::read_dir(&other).unwrap().count(), 1);

    // Finished again, then aggregated: both members, every metric's row in the table.
    ok(&args);
    assert_eq!(hashes(&ens), first);
    let out = dir.join("ens-metrics");
    let printed = ok(&["metrics", path(&ens), "--out", path(&out)]);
    assert!(printed.contains("2 members"), "{printed}");
    let e = json(&out.join("ensemble.json"));
    assert_eq!(
        e["conditions"],
        serde_json::json!(["lubrication.enabled=false", "lubrication.enabled=true"])
    );
    let roof = e["metrics"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["series"] == "cavity_roof")
        .count();
    assert_eq!(roof, 10, "the cavity roof's distances");
    assert!(out.join("delays.svg").is_file());
    // The same ensemble aggregated again gives the same bytes.
    let again = dir.join("again");
    ok(&["metrics", path(&ens), "--out", path(&again)]);
    for file in ["ensemble.json", "ensemble.parquet", "delays.svg", "index.html"] {
        let first = std::fs::read(out.join(file)).unwrap();
        assert_eq!(std::fs::read(again.join(file)).unwrap(), first, "{file}");
    }
}

#[test]
fn an_ensemble_killed_mid_run_resumes_to_the_uninterrupted_hashes() {
    let dir = common::temp_dir("ensemble", "killed");
    let scene = dir.join("tiny.toml");
    std::fs::write(
        &scene,
        common::injection_bed("tiny", "every = 50\ncheckpoint_every = 100\n"),
    )
    .unwrap();
    let args = |out: &Path| -> Vec<String> {
        [
            "ensemble",
            path(&scene),
            "--seeds",
            "1",
            "--steps",
            "2000",
            "--out",
            path(out),
        ]
        .map(String::from)
        .to_vec()
    };
    let whole = dir.join("whole");
    let a = args(&whole);
    ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let killed = dir.join("killed");
    let a = args(&killed);
    let mut child = std::process::Command::new(common::MUSH)
        .args(&a)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = killed.join("seed=2019/lubrication.enabled=false");
    let start = std::time::Instant::now();
    loop {
        if let Ok(m) = Manifest::read(&first) {
            assert!(!m.complete, "the run finished before it could be killed; lengthen it");
            if m.steps >= 300 {
                std::thread::sleep(std::time::Duration::from_millis(20));
                break;
            }
        }
        assert!(start.elapsed().as_secs() < 60, "no segment closed in 60 s");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let before = Manifest::read(&first).unwrap();
    assert!(!before.complete, "killed at step {}", before.steps);
    let printed = ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        printed.contains("seed 2019 lubrication.enabled=false: resumed at step"),
        "{printed}"
    );
    let strip = |h: Vec<(String, String, String)>| h.into_iter().map(|(_, f, c)| (f, c)).collect::<Vec<_>>();
    assert_eq!(strip(hashes(&killed)), strip(hashes(&whole)));
    assert!(!Manifest::read(&first).unwrap().execution.resumed_at.is_empty());
}
