//! What the end-to-end tests share: the built `mush` binary and a fresh
//! temporary directory per test. Each test binary uses a part of it.
#![allow(dead_code)]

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
