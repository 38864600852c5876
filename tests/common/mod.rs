//! Shared helpers for the end-to-end tests: the project's Python venv and the
//! OpenCASCADE / ezdxf checkers in `scripts/`. They fail, never skip, when the venv
//! cannot be set up.
#![allow(dead_code)]
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The crate's root folder.
pub fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's python (created on first use by `scripts/pyenv.sh`).
pub fn python() -> PathBuf {
    let out = Command::new("bash")
        .arg(manifest().join("scripts/pyenv.sh"))
        .current_dir(manifest())
        .output()
        .expect("cannot run bash scripts/pyenv.sh");
    assert!(out.status.success(), "scripts/pyenv.sh failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let py = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    assert!(py.exists(), "scripts/pyenv.sh printed {py:?}, which does not exist");
    py
}

/// Runs a checker script on a file and parses its JSON.
pub fn run_checker(script: &str, file: &Path) -> Value {
    let out = Command::new(python()).arg(manifest().join("scripts").join(script)).arg(file).output().expect("cannot run checker");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{script} could not read {file:?}:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{script} printed no JSON ({e}):\n{stdout}"))
}

/// OpenCASCADE's view of a STEP file (`scripts/occ_check.py`).
pub fn occ_check(file: &Path) -> Value {
    run_checker("occ_check.py", file)
}

/// ezdxf's view of a DXF file (`scripts/dxf_check.py`).
pub fn dxf_check(file: &Path) -> Value {
    run_checker("dxf_check.py", file)
}

/// Reader messages of severity "fail".
pub fn fails(report: &Value) -> Vec<String> {
    report["messages"]
        .as_array()
        .map(|m| m.iter().filter(|x| x["severity"] == "fail").map(|x| x.to_string()).collect())
        .unwrap_or_default()
}

/// Runs the torse binary with arguments; returns (status code, stdout, stderr).
pub fn torse(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_torse")).args(args).output().expect("cannot run torse");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// FreeCAD's headless interpreter, installed from the distribution's packages on first
/// use by `scripts/freecad/setup.sh` (which prints its path).
pub fn freecadcmd() -> PathBuf {
    let out = Command::new("bash")
        .arg(manifest().join("scripts/freecad/setup.sh"))
        .current_dir(manifest())
        .output()
        .expect("cannot run bash scripts/freecad/setup.sh");
    assert!(out.status.success(), "scripts/freecad/setup.sh failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let fcc = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    assert!(fcc.exists(), "scripts/freecad/setup.sh printed {fcc:?}, which does not exist");
    fcc
}
