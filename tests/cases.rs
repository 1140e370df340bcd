//! Every scene in `cases/` is valid (`mush check` accepts it), and the paper's
//! smoke scenes run as paired lubrication runs from one prepared state.

use std::path::Path;
use std::process::Command;

fn mush() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mush"))
}

#[test]
fn every_case_passes_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut cases: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 15, "{cases:?}");
    for case in cases {
        let out = mush().arg("check").arg(&case).output().unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            case.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn the_run2_smoke_scene_pairs_with_and_without_lubrication() {
    let out_dir = std::env::temp_dir().join(format!("mush-cases-run2-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/run2_smoke.toml");
    let out = mush()
        .arg("pair")
        .arg(&case)
        .args(["--vary", "lubrication.enabled=true,false", "--steps", "300", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    let states: Vec<&str> = text
        .lines()
        .filter(|l| l.contains(" steps  state "))
        .map(|l| l.split("state ").nth(1).unwrap().split_whitespace().next().unwrap())
        .collect();
    assert_eq!(states.len(), 2, "{text}");
    assert_ne!(states[0], states[1], "lubrication must change the run: {text}");
    for run in ["lubrication.enabled=true", "lubrication.enabled=false"] {
        let verify = mush().arg("verify").arg(out_dir.join(run)).output().unwrap();
        assert!(verify.status.success(), "{}", String::from_utf8_lossy(&verify.stderr));
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
