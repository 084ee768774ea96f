//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data`, or None with a printed reason (the test then skips).
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let p = repo().join("../shared/data");
    if p.join("README.md").exists() {
        Some(p)
    } else {
        println!("SKIPPED {test}: ../shared/data is absent (the full data sets are not on this machine)");
        None
    }
}

/// Files with one of `exts` under `dir`, sorted.
pub fn files(dir: &std::path::Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| exts.iter().any(|e| x.eq_ignore_ascii_case(e))) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// python3 with the given modules, or None with a printed reason.
pub fn python_with(test: &str, modules: &[&str]) -> Option<String> {
    let code = modules.iter().map(|m| format!("import {m}")).collect::<Vec<_>>().join(";");
    let ok = std::process::Command::new("python3").args(["-c", &code]).output().map(|o| o.status.success());
    if ok.unwrap_or(false) {
        Some("python3".into())
    } else {
        println!(
            "SKIPPED {test}: python3 with {modules:?} is not installed (.ci/run installs it: pip install ezc3d c3d)"
        );
        None
    }
}

pub fn gapless() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_gapless"))
}
