//! `torse fit A B C -o DIR` and `torse fit FOLDER -o DIR`: one child process per
//! input into `DIR/<name>/`, `--jobs` at a time, `DIR/summary.json` and
//! `DIR/summary.csv`, and the largest child exit code as the batch's.
mod common;
use serde_json::Value;
use std::path::Path;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn summary(dir: &Path) -> (Value, Vec<Vec<String>>) {
    let json: Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    // no field of these runs holds a comma except the message, which is last
    let rows = csv.lines().map(|l| l.splitn(12, ',').map(str::to_string).collect()).collect();
    (json, rows)
}

#[test]
fn three_inputs_two_at_a_time_with_one_bad() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (good_mesh, good_cad, bad) = (fixture("made/cylinder.obj"), fixture("step/occt-cylinder.step"), fixture("bad/gltf_empty.gltf"));
    let (code, stdout, stderr) = common::torse(&["fit", &good_mesh, &good_cad, &bad, "-o", out.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(code, 2, "the bad input's exit code is the batch's:\n{stdout}\n{stderr}");
    // one line per input as it finishes, then the totals
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 4, "{stdout}");
    for k in 1..=3 {
        assert!(lines.iter().any(|l| l.starts_with(&format!("[{k}/3] "))), "{stdout}");
    }
    assert!(lines[3].contains("3 input(s)") && lines[3].contains("summary.json"), "{stdout}");
    for sub in ["cylinder", "occt-cylinder"] {
        assert!(out.join(sub).join("report.json").exists(), "{sub}: {:?}", common::files_in(&out));
        assert!(out.join(sub).join("surface.step").exists());
    }
    assert!(!out.join("report.json").exists() && !out.join("gltf_empty").join("report.json").exists());
    let (json, csv) = summary(&out);
    assert_eq!(json["exit_code"], 2);
    assert_eq!(json["jobs"], 2);
    let files = json["files"].as_array().unwrap();
    assert_eq!(files.len(), 3);
    // rows in input order
    let want = [(&good_mesh, "cylinder", 0, "ok"), (&good_cad, "occt-cylinder", 0, "ok"), (&bad, "gltf_empty", 2, "bad input")];
    for (row, (path, sub, code, status)) in files.iter().zip(want) {
        assert_eq!(row["path"].as_str(), Some(path.as_str()), "{row}");
        assert_eq!(row["output"].as_str(), out.join(sub).to_str(), "{row}");
        assert_eq!((row["exit_code"].as_i64(), row["status"].as_str()), (Some(code), Some(status)), "{row}");
        if code == 0 {
            let report = common::report_of(&out.join(sub));
            assert_eq!(row["segments"].as_u64(), report["segments"].as_array().map(|s| s.len() as u64), "{row}");
            assert_eq!(row["max_deviation"], report["max_deviation"]);
            assert_eq!(row["tolerance"], report["tolerance"]);
            assert_eq!(row["area_flat"], report["area_flat"]);
            assert_eq!(row["units"], report["units"]);
            assert_eq!(row["message"], "");
        } else {
            let m = row["message"].as_str().unwrap();
            assert!(m.contains("gltf_empty.gltf") && m.contains("error"), "{row}");
            assert!(row["segments"].is_null(), "{row}");
        }
        assert!(row["seconds"].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(csv[0].join(","), "path,output,exit_code,status,segments,max_deviation,tolerance,units,area_3d,area_flat,seconds,message");
    assert_eq!(csv.len(), 4, "{csv:?}");
    for (row, (path, _, code, status)) in csv[1..].iter().zip(want) {
        assert_eq!((row[0].as_str(), row[2].as_str(), row[3].as_str()), (path.as_str(), code.to_string().as_str(), status), "{row:?}");
    }
    assert_eq!(csv[2][7], "mm");
    let dev: f64 = csv[2][5].parse().unwrap();
    assert_eq!(Some(dev), files[1]["max_deviation"].as_f64());
}

#[test]
fn a_folder_is_every_input_file_in_it_sorted_and_equal_stems_are_told_apart() {
    let dir = tempfile::tempdir().unwrap();
    let parts = dir.path().join("parts");
    std::fs::create_dir(&parts).unwrap();
    std::fs::copy(fixture("step/occt-cylinder.step"), parts.join("part.step")).unwrap();
    std::fs::copy(fixture("made/cylinder.obj"), parts.join("part.obj")).unwrap();
    std::fs::copy(fixture("made/cone.obj"), parts.join("Cone.OBJ")).unwrap();
    std::fs::write(parts.join("notes.txt"), "not an input").unwrap();
    std::fs::create_dir(parts.join("sub")).unwrap();
    std::fs::copy(fixture("made/cone.obj"), parts.join("sub").join("deeper.obj")).unwrap();
    let out = dir.path().join("out");
    let (code, stdout, stderr) = common::torse(&["fit", parts.to_str().unwrap(), "-o", out.to_str().unwrap(), "-j", "2", "--outputs", "dxf"]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let (json, _) = summary(&out);
    let files = json["files"].as_array().unwrap();
    let names: Vec<&str> = files.iter().map(|f| Path::new(f["path"].as_str().unwrap()).file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(names, ["Cone.OBJ", "part.obj", "part.step"], "{json}");
    let subs: Vec<&str> = files.iter().map(|f| Path::new(f["output"].as_str().unwrap()).file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(subs, ["Cone", "part.obj", "part.step"], "{json}");
    for s in &subs {
        // the options reach every child: report.json and the DXF only
        assert_eq!(common::files_in(&out.join(s)), vec!["development.dxf", "report.json"], "{s}");
    }
    assert_eq!(common::report_of(&out.join("part.step"))["units"], "mm");
    assert_eq!(common::report_of(&out.join("part.obj"))["units"], "unitless");
    assert_eq!(json["counts"], serde_json::json!({"ok": 3}));
}

#[test]
fn one_input_keeps_the_output_folder_and_an_empty_folder_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("one");
    let (code, stdout, stderr) = common::torse(&["fit", &fixture("made/cylinder.obj"), "-o", out.to_str().unwrap(), "--jobs", "3"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(out.join("report.json").exists() && !out.join("summary.json").exists(), "{stdout}");
    assert!(stdout.starts_with("torse fit: "), "{stdout}");
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let (code, _, stderr) = common::torse(&["fit", empty.to_str().unwrap(), "-o", dir.path().join("o2").to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("empty") && stderr.contains("is a folder with no input file"), "{stderr}");
}

#[test]
fn a_batch_with_a_wrong_option_stops_before_any_folder_is_made() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("batch");
    let (a, b) = (fixture("made/cylinder.obj"), fixture("made/cone.obj"));
    let (code, _, stderr) = common::torse(&["fit", &a, &b, "-o", out.to_str().unwrap(), "--tolerance", "0"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--tolerance 0"), "{stderr}");
    assert!(!out.exists(), "the output folder was made");
}
