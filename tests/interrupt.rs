//! Ctrl-C at any moment of a run leaves a complete, consistent output folder: the
//! earlier run's whole set, or this run's whole set, never a mix and never a
//! temporary file.
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn torse() -> Command {
    Command::new(env!("CARGO_BIN_EXE_torse"))
}

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel)
}

/// An open 270° cylinder band of `n × m` quads (r 1, h 3): large enough that a
/// fit takes a few seconds, so interrupts land in every stage.
fn write_band(path: &Path, n: usize, m: usize) {
    let mut s = String::new();
    for j in 0..=m {
        let z = 3.0 * j as f64 / m as f64;
        for i in 0..n {
            let a = 1.5 * std::f64::consts::PI * i as f64 / (n - 1) as f64;
            s.push_str(&format!("v {:.9} {:.9} {:.9}\n", a.cos(), a.sin(), z));
        }
    }
    for j in 0..m {
        for i in 0..n - 1 {
            let a = j * n + i + 1;
            let (b, c) = (a + 1, a + n);
            s.push_str(&format!("f {a} {b} {}\nf {a} {} {c}\n", c + 1, c + 1));
        }
    }
    std::fs::write(path, s).expect("write the band");
}

/// The folder's files, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// The set a report.json describes: the file names it lists and report.json.
fn described(dir: &Path) -> (Value, Vec<String>) {
    let r: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).expect("report.json")).expect("report.json parses");
    let mut names: Vec<String> = r["files"]
        .as_array()
        .expect("files")
        .iter()
        .map(|f| Path::new(f.as_str().expect("path")).file_name().expect("name").to_string_lossy().into_owned())
        .collect();
    if !names.iter().any(|n| n == "report.json") {
        names.push("report.json".into());
    }
    names.sort();
    (r, names)
}

#[test]
fn interrupted_runs_leave_the_earlier_set_or_the_new_one_whole() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let big = tmp.path().join("band.obj");
    write_band(&big, 600, 400);
    let out = tmp.path().join("out");
    // the earlier complete set, from another input
    let small = fixture("made/cylinder.obj");
    let st = torse().args(["fit", "--quiet"]).arg(&small).arg("-o").arg(&out).status().expect("run");
    assert!(st.success());
    let (old_report, old_names) = described(&out);
    assert_eq!(listing(&out), old_names, "the first run's folder is its set");
    let mut old_bytes: Vec<(String, Vec<u8>)> = old_names.iter().map(|n| (n.clone(), std::fs::read(out.join(n)).expect("read"))).collect();
    // how long the big run takes here, to spread the interrupts over it
    let t0 = Instant::now();
    let probe = tmp.path().join("probe");
    let st = torse().args(["fit", "--quiet"]).arg(&big).arg("-o").arg(&probe).status().expect("run");
    assert!(st.success());
    let full = t0.elapsed().as_secs_f64();
    let mut seen_old = 0;
    let mut seen_new = 0;
    for frac in [0.02, 0.1, 0.25, 0.4, 0.55, 0.7, 0.85, 0.95, 1.1] {
        let mut child = torse().args(["fit", "--quiet"]).arg(&big).arg("-o").arg(&out).stderr(std::process::Stdio::null()).spawn().expect("spawn");
        std::thread::sleep(Duration::from_secs_f64(frac * full));
        // SAFETY: kill(2) on our own child's pid
        unsafe {
            libc::kill(child.id() as i32, libc::SIGINT);
        }
        let st = child.wait().expect("wait");
        let code = st.code().unwrap_or(-1);
        assert!(code == 130 || code == 0, "at {frac} of the run: exit {code}");
        let files = listing(&out);
        assert!(files.iter().all(|f| !f.starts_with('.')), "at {frac}: temporary files left: {files:?}");
        let (r, names) = described(&out);
        assert_eq!(files, names, "at {frac}: the folder is exactly the set its report describes");
        if r["input"] == old_report["input"] {
            // the earlier set, byte for byte
            for (n, bytes) in &old_bytes {
                assert_eq!(&std::fs::read(out.join(n)).expect("read"), bytes, "at {frac}: {n} changed");
            }
            seen_old += 1;
        } else {
            assert_eq!(r["input"].as_str().map(PathBuf::from), Some(big.clone()), "at {frac}");
            assert_eq!(r["status"], "ok");
            seen_new += 1;
            // back to the earlier set for the next interrupt
            let st = torse().args(["fit", "--quiet"]).arg(&small).arg("-o").arg(&out).status().expect("run");
            assert!(st.success());
            let (r, names) = described(&out);
            assert_eq!(r["input"], old_report["input"]);
            assert_eq!(names, old_names);
            // (the DXF header carries the time it was made: compare with this set)
            old_bytes = old_names.iter().map(|n| (n.clone(), std::fs::read(out.join(n)).expect("read"))).collect();
        }
    }
    // interrupts early in the run kept the earlier set
    assert!(seen_old >= 1, "no interrupt landed before the end ({seen_new} finished)");
    // a refusal replaces the set by its report alone, and no surface stays
    let st = torse().args(["fit", "--quiet"]).arg(fixture("made/hypar.obj")).arg("-o").arg(&out).status().expect("run");
    assert_eq!(st.code(), Some(1));
    let files = listing(&out);
    assert!(files.contains(&"report.json".to_string()) && !files.iter().any(|f| f.starts_with("surface")), "{files:?}");
    // and bad input leaves the folder as it was
    let before = listing(&out);
    let st = torse().args(["fit", "--quiet"]).arg(fixture("bad/obj_empty.obj")).arg("-o").arg(&out).status().expect("run");
    assert_eq!(st.code(), Some(2));
    assert_eq!(listing(&out), before);
}
