//! What the process-level test suites share: running the `crex` binary and a scratch folder.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the built `crex` binary with `args`.
pub fn crex(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crex"))
        .args(args)
        .output()
        .expect("runs")
}

/// `name` in this test process's scratch folder for `suite`.
pub fn tmp(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("crex-{suite}-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
