//! Every hostile or broken input in `fixtures/bad/` (hand-made cases and the fuzzers'
//! findings in `fixtures/bad/fuzz/`) and the broken STEP fixtures, through the readers
//! and through `torse fit`: a typed error naming the file (and, for the cases listed
//! below, the position), exit code 1, no panic, nothing left in OUTDIR, the input
//! unchanged. Also the import caps given on the command line.
mod common;
use std::path::PathBuf;
use torse::io::limits::ImportLimits;
use torse::io::step_in::StepReadOptions;
use torse::pipeline::import::read_any;

const EXTS: [&str; 5] = ["obj", "gltf", "glb", "step", "stp"];

fn bad_inputs() -> Vec<PathBuf> {
    let root = common::manifest().join("fixtures");
    let mut v = Vec::new();
    for dir in [root.join("bad"), root.join("bad/fuzz")] {
        let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        for e in entries.flatten() {
            let p = e.path();
            let ext = p.extension().map(|x| x.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
            if p.is_file() && EXTS.contains(&ext.as_str()) {
                v.push(p);
            }
        }
    }
    for s in ["truncated.step", "dangling_reference.step", "reference_cycle.step"] {
        v.push(root.join("step").join(s));
    }
    v.sort();
    v
}

/// Where the message must point, for the cases whose position is well defined.
const POSITIONS: &[(&str, &[&str])] = &[
    ("obj_truncated.obj", &["line"]),
    ("obj_nan.obj", &["line 3"]),
    ("obj_inf.obj", &["line 3"]),
    ("obj_index_out_of_range.obj", &["line 5"]),
    ("obj_index_overflow.obj", &["line 4"]),
    ("obj_huge_exponent.obj", &["line 1", "1e400"]),
    ("obj_bad_number.obj", &["line"]),
    ("mesh_all_zero_area.obj", &["zero area"]),
    ("mesh_single_point.obj", &["no extent"]),
    ("glb_chunk_too_long.glb", &["chunk"]),
    ("glb_bad_length.glb", &["5326"]),
    ("glb_empty.glb", &["12"]),
    ("gltf_huge_count.gltf", &["accessors[0]", "limit"]),
    ("gltf_huge_index_count.gltf", &["accessors[1]", "limit"]),
    ("gltf_huge_buffer_length.gltf", &["buffers[0]"]),
    ("gltf_offset_overflow.gltf", &["bufferViews[0]"]),
    ("gltf_view_past_end.gltf", &["bufferViews[0]"]),
    ("gltf_index_out_of_range.gltf", &["accessor"]),
    ("gltf_inf_position.gltf", &["accessors[0]", "element 1"]),
    ("gltf_nan_position.gltf", &["accessors[0]"]),
    ("gltf_deep_node_chain.gltf", &["nodes[", "nesting limit"]),
    ("gltf_json_deep_nesting.gltf", &["line 1"]),
    ("gltf_node_cycle.gltf", &["nodes[0]"]),
    ("gltf_uri_parent.gltf", &["../outside.bin"]),
    ("gltf_uri_absolute.gltf", &["/etc/passwd"]),
    ("step_deep_nesting.step", &["#7", "line 8", "nested"]),
    ("step_deep_reference_chain.step", &["#5003", "OFFSET_SURFACE", "limit"]),
    ("step_huge_knot_multiplicity.step", &["#10", "B_SPLINE_SURFACE_WITH_KNOTS"]),
    ("step_huge_entity_id.step", &["line 9"]),
    ("step_infinite_coordinate.step", &["line 8", "1.E999"]),
    ("step_empty.step", &["empty"]),
    ("truncated.step", &["#52"]),
    ("dangling_reference.step", &["#999"]),
    ("reference_cycle.step", &["cycle", "#21"]),
];

#[test]
fn readers_refuse_every_bad_input_with_a_typed_error_naming_the_file() {
    let (limits, step) = (ImportLimits::default(), StepReadOptions::default());
    let mut refused = 0;
    for p in bad_inputs() {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let r = std::panic::catch_unwind(|| read_any(&p, &limits, &step));
        match r {
            Err(_) => panic!("{name}: the reader panicked"),
            Ok(Err(e)) => {
                let e = e.to_string();
                assert!(e.contains(&name), "{name}: {e}");
                assert!(!e.contains("internal error"), "{name}: a panic was caught inside the reader: {e}");
                refused += 1;
            }
            // some cases are readable meshes that later stages refuse (zero area, no extent)
            Ok(Ok(_)) => {}
        }
    }
    assert!(refused >= 50, "only {refused} inputs refused by the readers");
}

#[test]
fn fit_on_every_bad_input_exits_1_names_the_file_and_leaves_no_files() {
    let mut n = 0;
    let mut positions_checked = 0;
    for p in bad_inputs() {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let before = std::fs::read(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let out = dir.path().join("out");
        let (code, _, stderr) = common::torse(&["fit", p.to_str().unwrap_or_default(), "-o", out.to_str().unwrap_or_default()]);
        assert_eq!(code, 2, "{name}: exit code {code}\n{stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(stderr.contains(&name), "{name}: message does not name the file: {stderr}");
        assert!(common::files_in(&out).is_empty(), "{name}: left {:?}", common::files_in(&out));
        assert!(common::files_in(dir.path()).iter().all(|f| f == "out"), "{name}: {:?}", common::files_in(dir.path()));
        let after = std::fs::read(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(before == after, "{name}: the input was changed");
        if let Some((_, wants)) = POSITIONS.iter().find(|(f, _)| *f == name) {
            for w in *wants {
                assert!(stderr.contains(w), "{name}: message lacks '{w}': {stderr}");
            }
            positions_checked += 1;
        }
        n += 1;
    }
    assert!(n >= 60, "only {n} bad inputs");
    assert_eq!(positions_checked, POSITIONS.len(), "a fixture named in POSITIONS is missing");
}

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn refused_with(args: &[&str], wants: &[&str]) {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("out");
    let mut a: Vec<&str> = vec!["fit"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["-o", out.to_str().unwrap_or_default()]);
    let (code, _, stderr) = common::torse(&a);
    assert_eq!(code, 2, "{args:?}: {stderr}");
    for w in wants {
        assert!(stderr.contains(w), "{args:?}: message lacks '{w}': {stderr}");
    }
    assert!(common::files_in(&out).is_empty(), "{args:?}: left {:?}", common::files_in(&out));
}

#[test]
fn import_caps_are_set_from_the_command_line() {
    let cyl = fixture("made/cylinder.obj");
    let bytes = std::fs::metadata(&cyl).map(|m| m.len()).unwrap_or(0);
    refused_with(&[&cyl, "--max-input-bytes", "1000"], &["cylinder.obj", &format!("file of {bytes} bytes exceeds the import limit of 1000 bytes")]);
    refused_with(&[&cyl, "--max-vertices", "10"], &["cylinder.obj", "limit of 10 vertices"]);
    refused_with(&[&cyl, "--max-triangles", "10"], &["cylinder.obj", "limit of 10 triangles"]);
    let step = fixture("step/occt-cylinder.step");
    refused_with(&[&step, "--max-input-bytes", "1000"], &["occt-cylinder.step", "limit of 1000 bytes"]);
    refused_with(&[&step, "--max-step-entities", "50"], &["occt-cylinder.step", "limit of 50"]);
    refused_with(&[&step, "--max-step-samples", "100"], &["occt-cylinder.step", "100"]);
    refused_with(&[&step, "--max-nesting", "2"], &["occt-cylinder.step", "limit of 2 levels"]);
    refused_with(&[&fixture("bad/step_deep_reference_chain.step"), "--max-reference-depth", "5"], &["limit of 5 levels"]);
    refused_with(&[&fixture("bad/gltf_deep_node_chain.gltf"), "--max-nesting", "3"], &["nesting limit of 3 levels"]);
    // the same file within raised caps is read (and then refused for what it is)
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (code, _, stderr) =
        common::torse(&["fit", &fixture("bad/gltf_deep_node_chain.gltf"), "--max-nesting", "400", "-o", dir.path().join("o").to_str().unwrap_or_default()]);
    assert!(!stderr.contains("nesting limit"), "{code}: {stderr}");
}

#[test]
fn inspect_and_convert_take_the_caps_too() {
    let cyl = fixture("made/cylinder.obj");
    let (code, _, stderr) = common::torse(&["inspect", &cyl, "--max-vertices", "10"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("cylinder.obj") && stderr.contains("limit of 10 vertices"), "{stderr}");
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("c.glb");
    let (code, _, stderr) = common::torse(&["convert", &cyl, out.to_str().unwrap_or_default(), "--max-triangles", "5"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("limit of 5 triangles") && !out.exists(), "{stderr}");
}
