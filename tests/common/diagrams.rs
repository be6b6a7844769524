//! Helpers shared by the end-to-end tests that write diagram files and run them through `glide run`:
//! a scratch directory per test, a run, the process's text, a CSV's columns. Included with
//! `#[path = "common/diagrams.rs"] mod diagrams;` (a test uses what it needs).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh directory for test `tag` under Cargo's test scratch directory.
pub fn scratch(tag: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("glide-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `files` (name, text) into a scratch directory and runs its `d.ron` with `glide run -q`; gives
/// the process output and the output directory.
pub fn run_files(tag: &str, files: &[(&str, &str)]) -> (Output, PathBuf) {
    let dir = scratch(tag);
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "run",
            "-q",
            dir.join("d.ron").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    (o, out)
}

/// [`run_files`] of one diagram text.
pub fn run_text(tag: &str, text: &str) -> (Output, PathBuf) {
    run_files(tag, &[("d.ron", text)])
}

/// The process's standard output and error.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The columns of a CSV, header skipped.
pub fn columns(path: &Path) -> Vec<Vec<f64>> {
    let t = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<f64>> = t
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (0..rows[0].len())
        .map(|c| rows.iter().map(|r| r[c]).collect())
        .collect()
}
