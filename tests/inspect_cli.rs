//! `torse inspect`: a human summary per part first (faces by type with radii, area,
//! developable or not and why), the faces one per line only with `--verbose`, to 6
//! significant digits; `--json` with each face's type, radii, axes and area. The
//! references are the files' own values and OpenCASCADE's reading of them
//! (`scripts/occ_check.py`).
mod common;
use serde_json::Value;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn inspect(args: &[&str]) -> String {
    let (code, stdout, stderr) = common::torse(args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    stdout
}

fn inspect_json(rel: &str) -> Value {
    let out = inspect(&["inspect", &fixture(rel), "--json"]);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{rel}: inspect --json: {e}\n{out}"))
}

/// The numeric parameters after the placement of every `entity( 'name', #placement,
/// a, b, … )` in a STEP file (the radii of CYLINDRICAL_SURFACE, TOROIDAL_SURFACE).
fn surface_parameters(path: &str, entity: &str) -> Vec<Vec<f64>> {
    let text: String = std::fs::read_to_string(path).unwrap().chars().filter(|c| !c.is_whitespace()).collect();
    let mut out = Vec::new();
    for chunk in text.split(&format!("={entity}(")).skip(1) {
        let args = &chunk[..chunk.find(')').unwrap()];
        let nums: Vec<f64> = args.split(',').skip(2).map(|x| x.parse().unwrap()).collect();
        out.push(nums);
    }
    assert!(!out.is_empty(), "no {entity} in {path}");
    out
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

#[test]
fn motor_bracket_summary_first_in_words_then_faces_with_verbose() {
    let path = fixture("step/openamr/motor_bracket.step");
    let out = inspect(&["inspect", &path]);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].starts_with(&path) && lines[0].contains("(mm): 1 solid, 64 faces, area"), "{out}");
    assert!(lines[1].starts_with("  solid 0: 64 faces: 34 planes, 30 cylinders (r 2.4–17.5 mm); area ") && lines[1].ends_with(" mm²"), "{out}");
    assert_eq!(lines[2], "    developable: every face is a plane or cylinder", "{out}");
    assert!(lines[3..].iter().all(|l| l.starts_with("  note: ") || l.starts_with("  validation property ")), "faces listed without --verbose:\n{out}");
    assert!(!out.contains('{') && !out.contains('}') && !out.contains("Cylinder"), "Debug output:\n{out}");
    assert!(common::long_numbers(&out, 6).is_empty(), "{:?}\n{out}", common::long_numbers(&out, 6));

    let verbose = inspect(&["inspect", &path, "--verbose"]);
    assert!(verbose.starts_with(&out[..out.find("  note:").unwrap_or(out.len())]), "the summary comes first:\n{verbose}");
    let faces: Vec<&str> = verbose.lines().filter(|l| l.starts_with("    #")).collect();
    assert_eq!(faces.len(), 64, "{verbose}");
    assert!(verbose.contains("    #187 cylinder r 5.25 mm, axis (0, 0, -1) through (58.5, 35, -2), area 32.9787 mm², developable\n"), "{verbose}");
    assert!(faces.iter().any(|l| l.contains(" plane, normal (") && l.ends_with("mm², developable")), "{verbose}");
    assert!(!verbose.contains('{') && !verbose.contains('}'), "{verbose}");
    assert!(common::long_numbers(&verbose, 6).is_empty(), "{:?}\n{verbose}", common::long_numbers(&verbose, 6));
}

#[test]
fn motor_bracket_json_has_types_radii_axes_and_areas_as_opencascade_reads_them() {
    let rel = "step/openamr/motor_bracket.step";
    let j = inspect_json(rel);
    assert_eq!(j["units"], "mm");
    assert_eq!(j["developable"], true);
    let parts = j["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 1);
    let p = &parts[0];
    assert_eq!(p["name"], "solid 0");
    assert_eq!(p["developable"], true);
    assert_eq!(p["reason"], "every face is a plane or cylinder");
    assert_eq!(p["counts_by_type"], serde_json::json!({"cylinder": 30, "plane": 34}));
    let faces = p["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 64);
    // the radii the file states (SolidWorks wrote them to ~1e-14)
    let mut radii: Vec<f64> = Vec::new();
    for f in faces {
        assert!(f["id"].as_str().unwrap().starts_with('#'), "{f}");
        assert_eq!(f["developable"], true, "{f}");
        assert!(f["area"].as_f64().unwrap() > 0.0, "{f}");
        match f["type"].as_str().unwrap() {
            "cylinder" => {
                let r = f["radius"].as_f64().unwrap();
                let axis: Vec<f64> = f["axis"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                assert!(close(axis.iter().map(|x| x * x).sum::<f64>(), 1.0), "{f}");
                assert_eq!(f["origin"].as_array().unwrap().len(), 3, "{f}");
                if !radii.iter().any(|&q| close(q, r)) {
                    radii.push(r);
                }
            }
            "plane" => {
                assert_eq!(f["normal"].as_array().unwrap().len(), 3, "{f}");
                assert!(f.get("radius").is_none(), "{f}");
            }
            t => panic!("unexpected type {t}: {f}"),
        }
    }
    // the radii the file states (SolidWorks wrote them to ~1e-14): the same set
    radii.sort_by(f64::total_cmp);
    let mut want: Vec<f64> = Vec::new();
    for r in surface_parameters(&fixture(rel), "CYLINDRICAL_SURFACE").iter().map(|p| p[0]) {
        if !want.iter().any(|&q| close(q, r)) {
            want.push(r);
        }
    }
    want.sort_by(f64::total_cmp);
    assert_eq!(radii.len(), want.len(), "{radii:?} vs the file's {want:?}");
    for (r, w) in radii.iter().zip(&want) {
        assert!(close(*r, *w), "{radii:?} vs the file's {want:?}");
    }
    for w in [2.4, 3.55, 4.4, 5.25, 10.0, 17.5] {
        assert!(want.iter().any(|&q| close(q, w)), "{want:?}");
    }
    let f187 = faces.iter().find(|f| f["id"] == "#187").unwrap();
    assert!(close(f187["radius"].as_f64().unwrap(), 5.25) && close(f187["origin"][1].as_f64().unwrap(), 35.0), "{f187}");
    // OpenCASCADE: the same faces by type, and the sampled triangles are inscribed in
    // its exact faces
    let occ = common::occ_check(std::path::Path::new(&fixture(rel)));
    let occ_faces = occ["faces"].as_array().unwrap();
    let count = |t: &str| occ_faces.iter().filter(|f| f["type"] == t).count();
    assert_eq!((count("Plane"), count("Cylinder"), occ_faces.len()), (34, 30, 64));
    let exact = occ["total_area"].as_f64().unwrap();
    let area = p["area"].as_f64().unwrap();
    assert!(area <= exact * (1.0 + 1e-9) && area >= 0.99 * exact, "inspect {area} vs OpenCASCADE {exact}");
    assert!(close(j["area"].as_f64().unwrap(), area));
    // the fields scripts read: parts' areas, notes, triangles
    assert!(p["triangles"].as_u64().unwrap() > 0 && j["notes"].is_array() && j["bbox"].is_array());
}

#[test]
fn tori_and_spheres_are_named_as_not_developable() {
    let rel = "step/pipe-with-bend.step";
    let out = inspect(&["inspect", &fixture(rel)]);
    assert!(out.contains("  solid 0: 4 faces: 2 planes, 2 tori (R 0.762 m, r 0.127–0.254 m); area "), "{out}");
    assert!(out.contains("    not developable: faces #72, #93 are tori (curved in two directions)\n"), "{out}");
    assert!(common::long_numbers(&out, 6).is_empty() && !out.contains("Torus {"), "{out}");
    let j = inspect_json(rel);
    assert_eq!(j["units"], "m");
    assert_eq!(j["developable"], false);
    let p = &j["parts"][0];
    assert_eq!(p["developable"], false);
    assert_eq!(p["counts_by_type"], serde_json::json!({"plane": 2, "torus": 2}));
    let tori: Vec<&Value> = p["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "torus").collect();
    assert_eq!(tori.len(), 2);
    for t in &tori {
        assert_eq!(t["developable"], false);
        assert!(t["reason"].as_str().unwrap().contains("curved in two directions"), "{t}");
        assert!(close(t["major_radius"].as_f64().unwrap(), 0.762), "{t}");
        assert_eq!(t["axis"], serde_json::json!([0.0, 1.0, 0.0]));
    }
    let mut minor: Vec<f64> = tori.iter().map(|t| t["minor_radius"].as_f64().unwrap()).collect();
    minor.sort_by(f64::total_cmp);
    assert!(close(minor[0], 0.127) && close(minor[1], 0.254), "{minor:?}");
    // the file's own tori: (R, r) = (0.762, 0.254) and (0.762, 0.127)
    let file = surface_parameters(&fixture(rel), "TOROIDAL_SURFACE");
    assert_eq!(file.len(), 2);
    let mut file_minor: Vec<f64> = file.iter().map(|p| p[1]).collect();
    file_minor.sort_by(f64::total_cmp);
    assert!(file.iter().all(|p| close(p[0], 0.762)) && close(file_minor[0], minor[0]) && close(file_minor[1], minor[1]), "{file:?}");

    let s = inspect_json("step/occt-sphere.step");
    let f = &s["parts"][0]["faces"][0];
    assert_eq!((f["type"].as_str(), f["developable"].as_bool()), (Some("sphere"), Some(false)), "{f}");
    assert!(close(f["radius"].as_f64().unwrap(), 5.0), "{f}");
    assert_eq!(f["center"].as_array().unwrap().len(), 3);
    let text = inspect(&["inspect", &fixture("step/occt-sphere.step")]);
    assert!(text.contains("1 sphere (r 5 mm)") && text.contains("not developable: face #17 is a sphere (curved in two directions)"), "{text}");
}

#[test]
fn a_mesh_states_triangles_area_boundary_loops_and_its_angle_defect() {
    let rel = "made/classes/box_unit.obj";
    let out = inspect(&["inspect", &fixture(rel)]);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].ends_with("box_unit.obj (unitless): 1 part, area 7"), "{out}");
    assert_eq!(lines[1], "  default: 12 triangles, area 7, 0 boundary loops", "{out}");
    assert!(lines[2].starts_with("    not developable: the angle defect at interior vertices adds up to 1 of a sphere's (largest 90°)"), "{out}");
    assert!(!out.contains('{') && common::long_numbers(&out, 6).is_empty(), "{out}");
    let j = inspect_json(rel);
    let p = &j["parts"][0];
    assert_eq!((p["triangles"].as_u64(), p["boundary_loops"].as_u64(), p["developable"].as_bool()), (Some(12), Some(0), Some(false)), "{p}");
    assert!(close(p["area"].as_f64().unwrap(), 7.0) && p.get("faces").is_none(), "{p}");
    // an open developable sheet
    let c = inspect_json("made/cylinder.obj");
    assert_eq!((c["developable"].as_bool(), c["parts"][0]["boundary_loops"].as_u64()), (Some(true), Some(1)), "{c}");
    let v = inspect(&["inspect", &fixture("made/cylinder.obj"), "-v"]);
    assert!(v.contains("    developable: zero angle defect at every interior vertex\n") && v.contains(" vertices, angle defect: total "), "{v}");
}
