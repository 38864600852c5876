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
    let out = Command::new("bash").arg(manifest().join("scripts/pyenv.sh")).current_dir(manifest()).output().expect("cannot run bash scripts/pyenv.sh");
    assert!(out.status.success(), "scripts/pyenv.sh failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let py = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    assert!(py.exists(), "scripts/pyenv.sh printed {py:?}, which does not exist");
    py
}

/// Runs a checker script with arguments; returns its exit code and parsed JSON. The
/// checkers exit 0 when every check passed, 3 when the file was read but a check
/// failed, 2 when it could not be read.
pub fn run_script(script: &str, args: &[&Path]) -> (i32, Value) {
    let out = Command::new(python()).arg(manifest().join("scripts").join(script)).args(args).output().expect("cannot run checker");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{script} printed no JSON ({e}):\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code().unwrap_or(-1), v)
}

/// Runs a checker script on a file and parses its JSON; fails unless its verdict is
/// that every check passed (exit 0 and `"ok": true`).
pub fn run_checker(script: &str, file: &Path) -> Value {
    let (code, v) = run_script(script, &[file]);
    assert_eq!(code, 0, "{script} rejects {file:?}:\n{v:#}");
    assert_eq!(v["ok"], true, "{script} exits 0 but says not ok for {file:?}:\n{v:#}");
    v
}

/// OpenCASCADE's view of a STEP file (`scripts/occ_check.py`); fails unless it reads
/// the file without a fail and finds the shape valid.
pub fn occ_check(file: &Path) -> Value {
    run_checker("occ_check.py", file)
}

/// ezdxf's view of a DXF file (`scripts/dxf_check.py`); fails unless the audit is clean.
pub fn dxf_check(file: &Path) -> Value {
    run_checker("dxf_check.py", file)
}

/// OpenCASCADE's measurement of how far a fitted `surface.step` lies from the input it
/// was fitted to (`scripts/occ_deviation.py`): the input's points (and, for STEP input,
/// points on its edges) against the trimmed faces, and the faces' points back against
/// the input.
pub fn occ_deviation(input: &Path, surface: &Path) -> Value {
    let (code, v) = run_script("occ_deviation.py", &[input, surface]);
    assert_eq!(code, 0, "occ_deviation.py could not measure {surface:?} against {input:?}:\n{v:#}");
    v
}

/// As [`occ_deviation`], sampling a CAD input densely (a 24 × 24 grid a face, 200
/// points an edge, up to 6000 of each): the report measures the CAD faces' own
/// samples, and between them the distance can be a little larger.
pub fn occ_deviation_dense(input: &Path, surface: &Path) -> Value {
    let flags = ["--grid", "24", "--edge-points", "200", "--max-points", "6000"].map(Path::new);
    let mut args: Vec<&Path> = vec![input, surface];
    args.extend(flags);
    let (code, v) = run_script("occ_deviation.py", &args);
    assert_eq!(code, 0, "occ_deviation.py could not measure {surface:?} against {input:?}:\n{v:#}");
    v
}

/// Asserts that a reported maximum deviation is the independent measurement's, never
/// less (up to 1e-3 of it: OpenCASCADE measures to the edge curves as written, which
/// follow the trims' images to about that, and 1e-9 of the model's size) and not more
/// than `factor` times it (the measurement samples, so it bounds the true maximum from
/// below).
pub fn assert_deviation_measured(what: &str, reported: f64, measured: f64, diag: f64, factor: f64) {
    let slack = 1e-9 * diag;
    assert!(reported + slack >= measured * (1.0 - 1e-3), "{what}: report says max deviation {reported}, OpenCASCADE measures {measured}");
    assert!(reported <= factor * measured + slack, "{what}: report says max deviation {reported}, over {factor}× OpenCASCADE's {measured}");
}

/// Reader messages of severity "fail"; fails when the report has no message list (a
/// missing key is not an empty list).
pub fn fails(report: &Value) -> Vec<String> {
    let m = report["messages"].as_array().unwrap_or_else(|| panic!("checker report has no \"messages\" list: {report}"));
    m.iter().filter(|x| x["severity"] == "fail").map(|x| x.to_string()).collect()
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

/// Writes a triangulated `(nu+1) × (nv+1)` grid of `f(u, v)`, `u, v ∈ [0, 1]`, as OBJ
/// (two triangles per cell, full f64 precision).
pub fn write_grid_obj(path: &Path, nu: usize, nv: usize, f: impl Fn(f64, f64) -> [f64; 3]) {
    use std::fmt::Write as _;
    let mut s = String::new();
    for i in 0..=nu {
        for j in 0..=nv {
            let p = f(i as f64 / nu as f64, j as f64 / nv as f64);
            let _ = writeln!(s, "v {:e} {:e} {:e}", p[0], p[1], p[2]);
        }
    }
    for i in 0..nu {
        for j in 0..nv {
            let a = i * (nv + 1) + j + 1;
            let b = a + nv + 1;
            let _ = writeln!(s, "f {a} {b} {}\nf {a} {} {}", b + 1, b + 1, a + 1);
        }
    }
    std::fs::write(path, s).unwrap_or_else(|e| panic!("cannot write {path:?}: {e}"));
}

/// Files in a folder (names, sorted); empty when it does not exist.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

/// `report.json` of an output folder.
pub fn report_of(dir: &Path) -> Value {
    let bytes = std::fs::read(dir.join("report.json")).unwrap_or_else(|e| panic!("{dir:?}/report.json: {e}"));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{dir:?}/report.json: {e}"))
}

/// The numbers in `text` with more than `max` significant digits (trailing zeros
/// not counted; entity ids `#123` and digits inside words are names, not numbers);
/// exponents are read as part of their number (`1.035e-6`).
pub fn long_numbers(text: &str, max: usize) -> Vec<String> {
    let mut out = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let starts = chars[i].is_ascii_digit() && (i == 0 || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '#' || chars[i - 1] == '_'));
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i;
        let exponent = |j: usize| chars[j] == 'e' && j + 1 < chars.len() && (chars[j + 1] == '-' || chars[j + 1].is_ascii_digit());
        while j < chars.len() && (chars[j].is_ascii_digit() || chars[j] == '.' || exponent(j) || (chars[j] == '-' && j > 0 && chars[j - 1] == 'e')) {
            j += 1;
        }
        let tok: String = chars[i..j].iter().collect::<String>().trim_end_matches('.').to_string();
        let digits: String = tok.split('e').next().unwrap_or("").chars().filter(|c| c.is_ascii_digit()).collect();
        if digits.trim_start_matches('0').trim_end_matches('0').len() > max {
            out.push(tok);
        }
        i = j.max(i + 1);
    }
    out
}

/// A `torse fit` run into a temporary folder, read back: its report and
/// OpenCASCADE's readings of the input and of surface.step.
pub struct FitRun {
    /// keeps the folder alive
    pub dir: tempfile::TempDir,
    /// the output folder
    pub out: PathBuf,
    /// report.json
    pub report: Value,
    /// `occ_check` of the input
    pub occ_in: Value,
    /// `occ_check` of surface.step
    pub occ: Value,
}

/// Runs `torse fit INPUT -o DIR` and checks what every successful CAD conversion
/// must give: exit 0, status ok, surface.step read by OpenCASCADE without a failed
/// check, in the input's unit.
pub fn fit_cad_ok(input: &Path) -> FitRun {
    let name = input.display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = torse(&["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{name}: {stderr}");
    let report = report_of(&out);
    assert_eq!(report["status"], "ok", "{name}: {}", report["notes"]);
    let occ_in = occ_check(input);
    let occ = occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{name}: {occ}");
    assert!(fails(&occ).is_empty(), "{name}: {occ}");
    assert_eq!(occ["unit"], occ_in["unit"], "{name}");
    FitRun { dir, out, report, occ_in, occ }
}
