//! The FreeCAD integration (`scripts/freecad/`), driven headless by `freecadcmd`.
//!
//! `scripts/freecad/check_freecad.py` opens a document, runs the integration
//! (`torse_freecad.run`, what the `TorseFit` macro calls) on a cone face, the
//! sheet-metal bracket, a mesh and a sphere, runs FreeCAD's own
//! `flatmesh.FaceUnwrapper` on the cone face, reads every STEP file with `Part.read`,
//! and records what FreeCAD sees. The tests here compare that with torse's own
//! outputs in the same folders (`report.json`, `development.dxf` through ezdxf,
//! `surface.step`). FreeCAD is installed by `scripts/freecad/setup.sh` if missing.
mod common;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

struct Run {
    work: PathBuf,
    fc: Value,
}

/// Runs the FreeCAD checker once for all tests of this file.
fn run() -> &'static Run {
    static RUN: OnceLock<Result<Run, String>> = OnceLock::new();
    match RUN.get_or_init(run_checker) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    }
}

fn run_checker() -> Result<Run, String> {
    let fcc = common::freecadcmd();
    let work = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("freecad-check");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).map_err(|e| format!("{work:?}: {e}"))?;
    let out = Command::new(&fcc)
        .arg(common::manifest().join("scripts/freecad/check_freecad.py"))
        .env("TORSE", env!("CARGO_BIN_EXE_torse"))
        .env("TORSE_FC_WORK", &work)
        .env("TORSE_FC_ROOT", common::manifest())
        .env("PYTHONDONTWRITEBYTECODE", "1") // keep scripts/freecad free of __pycache__
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run {fcc:?}: {e}"))?;
    let log = format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let tail: String = log.lines().rev().take(40).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n");
    let json = std::fs::read(work.join("freecad.json")).map_err(|e| format!("check_freecad.py wrote no freecad.json ({e}); output:\n{tail}"))?;
    let fc: Value = serde_json::from_slice(&json).map_err(|e| format!("freecad.json: {e}"))?;
    if fc["ok"] != true || !out.status.success() {
        return Err(format!("check_freecad.py failed (exit {:?}):\n{}\n{tail}", out.status.code(), fc["error"].as_str().unwrap_or("")));
    }
    Ok(Run { work, fc })
}

fn report(dir: &Path) -> Value {
    let p = dir.join("report.json");
    serde_json::from_slice(&std::fs::read(&p).unwrap_or_else(|e| panic!("{p:?}: {e}"))).unwrap_or_else(|e| panic!("{p:?}: {e}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// What every successful run must show: the features hold torse's outputs.
/// Returns the case's report.
fn check_imported(case: &str) -> Value {
    let r = run();
    let rec = &r.fc[case];
    let dir = r.work.join(case);
    let rep = report(&dir);
    assert_eq!(rec["status"], "ok", "{case}: {rec}");
    assert_eq!(rep["status"], "ok");
    // three objects added: surface, pattern, sketch
    assert_eq!(f(&rec["objects_after"]) - f(&rec["objects_before"]), 3.0, "{case}: {rec}");

    // the surface feature is surface.step as Part.read gives it
    let surf = &rec["surface"];
    assert_eq!(surf["valid"], true, "{case}: {surf}");
    let step = &r.fc["steps"][format!("{case}/surface.step")];
    assert!(step.is_object(), "{case}: surface.step not read by the checker");
    assert!(rel(f(&surf["area"]), f(&step["area"])) < 1e-12, "{case}: feature {} vs file {}", surf["area"], step["area"]);
    // ... and its area is torse's: the report's figures (and the development's) are
    // quadratures over the trimmed faces as written
    let a = f(&surf["area"]);
    let dev = &rep["development"];
    assert!(rel(a, f(&dev["area_3d"])) < 1e-6, "{case}: FreeCAD area {a} vs development area_3d {}", dev["area_3d"]);
    assert!(rel(a, f(&rep["area_3d"])) < 1e-6, "{case}: FreeCAD area {a} vs report area_3d {}", rep["area_3d"]);
    // face types: a B-spline face per developable segment, a plane per planar one;
    // the reader does not keep the file's face order, so faces and segments are
    // matched by area within each type. Planar areas are exact polygons, curved ones
    // quadratures over the trimmed face (FreeCAD's `Face.Area` integrates with its
    // default precision: ~1e-5 on these trimmed spline faces; the report's areas are
    // held to OpenCASCADE's precise integration to 1e-6 in tests/fit_cli.rs).
    let segs = rep["segments"].as_array().unwrap();
    let faces = surf["faces"].as_array().unwrap();
    assert_eq!(faces.len(), segs.len(), "{case}: {} faces for {} segments", faces.len(), segs.len());
    for (ty, kind, tol) in [("Plane", "planar", 1e-9), ("BSplineSurface", "developable", 5e-5)] {
        let mut fa: Vec<f64> = faces.iter().filter(|x| x["type"] == ty).map(|x| f(&x["area"])).collect();
        let mut sa: Vec<f64> = segs.iter().filter(|x| x["kind"] == kind).map(|x| f(&x["area_3d"])).collect();
        assert_eq!(fa.len(), sa.len(), "{case}: {} {ty} faces for {} {kind} segments", fa.len(), sa.len());
        fa.sort_by(f64::total_cmp);
        sa.sort_by(f64::total_cmp);
        for (x, y) in fa.iter().zip(&sa) {
            assert!(rel(*x, *y) < tol, "{case}: {ty} face area {x} vs segment {y}");
        }
    }
    // the report's figures are on the feature
    let props = &rec["surface_props"];
    for (p, k) in [("MaxDeviation", "max_deviation"), ("RmsDeviation", "rms_deviation"), ("Area3D", "area_3d"), ("AreaFlat", "area_flat"), ("Tolerance", "tolerance")] {
        assert_eq!(f(&props[p]), f(&rep[k]), "{case}: property {p}");
    }
    assert_eq!(props["Status"], "ok");
    assert_eq!(props["ModelUnits"], rep["units"]);
    assert_eq!(f(&props["Segments"]), segs.len() as f64);

    // the flat pattern: FreeCAD's faces from the parsed DXF, and the sketch, enclose
    // the report's flat area (vertices are written at full precision)
    let flat = f(&rep["area_flat"]);
    let pat = &rec["pattern"];
    let sk = &rec["sketch"];
    assert!(rel(f(&pat["area"]), flat) < 1e-9, "{case}: pattern area {} vs report area_flat {flat}", pat["area"]);
    assert!(rel(f(&sk["area"]), flat) < 1e-9, "{case}: sketch area {} vs report area_flat {flat}", sk["area"]);
    assert_eq!(pat["planar"], true);
    assert_eq!(sk["closed"], true);
    // ... with the DXF's entities as ezdxf reads them
    let dxf = common::dxf_check(&dir.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{case}: {dxf}");
    let pieces = dxf["pieces"].as_array().unwrap();
    // (a polyline vertex starts one line or arc, a CIRCLE is one loop of one circle)
    let vertices: f64 = pieces.iter().map(|p| f(&p["n_vertices"])).sum();
    let loops = pieces.len() as f64 + f(&dxf["n_circles"]);
    // bend lines: folds on BEND, bend centre lines and bend-zone edges (not seams)
    let bends = f(&dxf["bend_lines"]) + ["BEND_UP", "BEND_DOWN", "BEND_ZONE"].iter().map(|l| dxf["marking_lines"][*l].as_f64().unwrap_or(0.0)).sum::<f64>();
    assert_eq!(f(&sk["wires"]), loops, "{case}: sketch wires vs DXF polylines and circles");
    assert_eq!(f(&sk["construction"]), bends, "{case}: construction lines vs DXF bend lines");
    assert_eq!(f(&sk["geometry"]) - bends, vertices + f(&dxf["n_circles"]), "{case}: sketch segments vs DXF vertices and circles");
    assert_eq!(f(&pat["bend_edges"]), bends, "{case}: pattern bend edges vs DXF bend lines");
    assert_eq!(f(&pat["faces"]) + f(&pat["holes"]), loops, "{case}: outlines + holes vs DXF polylines and circles");
    // the document saved and reloaded with the features
    let reloaded = &r.fc["reloaded"];
    for obj in ["Surface", "Pattern", "Sketch"] {
        assert!(reloaded.as_object().unwrap().keys().any(|k| k.ends_with(obj)), "{case}: no {obj} after reload: {reloaded}");
    }
    rep
}

#[test]
fn freecad_cone_face() {
    let rep = check_imported("cone");
    let rec = &run().fc["cone"];
    // FreeCAD's cone face is the closed form's (checks the closed form used below)
    let exact = &rec["exact"];
    let a_exact = f(&exact["area"]);
    assert!(rel(f(&rec["input"]["area"]), a_exact) < 1e-9, "{rec}");
    // a CAD cone is written as the cone it is
    assert!(rec["surface"]["faces"].as_array().unwrap().iter().all(|x| x["type"] == "Cone"), "{}", rec["surface"]);
    // the fitted surface and its flat pattern are the cone's to the fit's deviation:
    // a surface within d of another has its area within d times the perimeter
    let d = f(&rep["max_deviation"]);
    assert!(d <= f(&rep["tolerance"]));
    let perimeter = f(&exact["arc1"]) + f(&exact["arc2"]) + 2.0 * f(&exact["slant"]);
    let a = f(&rec["surface"]["area"]);
    let flat = f(&rec["pattern"]["area"]);
    eprintln!("cone: exact area {a_exact}, FreeCAD on surface.step {a} ({:.2e}), pattern {flat} ({:.2e}), bound {:.2e}", rel(a, a_exact), rel(flat, a_exact), d * perimeter / a_exact);
    assert!((a - a_exact).abs() <= d * perimeter, "surface area {a} vs exact {a_exact}");
    assert!((flat - a_exact).abs() <= d * perimeter, "pattern area {flat} vs exact {a_exact}");
    // the GUI entry point on the same face, picked as a selection object, adds the same
    let gui = &rec["gui_selection"];
    assert_eq!(gui["status"], "ok", "{gui}");
    assert_eq!(f(&gui["objects_after"]) - f(&gui["objects_before"]), 3.0, "{gui}");
    assert!(rel(f(&gui["surface"]["area"]), a) < 1e-9, "{gui}");
    assert!(rel(f(&gui["pattern"]["area"]), flat) < 1e-9, "{gui}");
    assert!(rel(f(&gui["sketch"]["area"]), flat) < 1e-9, "{gui}");
}

#[test]
fn freecad_bracket() {
    let rep = check_imported("bracket");
    let rec = &run().fc["bracket"];
    let segs = rep["segments"].as_array().unwrap();
    let planar = segs.iter().filter(|s| s["kind"] == "planar").count();
    assert!(planar > 0 && planar < segs.len(), "the bracket has planes and bends: {planar} of {}", segs.len());
    // against the input (3 solids in metres, which FreeCAD reads in mm): the bends
    // and holes are the input's cylinders
    assert_eq!(rep["units"], "mm");
    let dxf = common::dxf_check(&run().work.join("bracket/development.dxf"));
    // its joins are marked: folds on BEND, or (two coplanar pieces of one flat, as
    // here) seams
    let bends = dxf["bend_lines"].as_u64().unwrap() + ["BEND_ZONE", "SEAM"].iter().map(|l| dxf["marking_lines"][*l].as_u64().unwrap_or(0)).sum::<u64>();
    assert!(bends > 0, "the bracket's pattern marks its joins: {dxf}");
    let total = |faces: &Value, ty: &str| -> (usize, f64, f64) {
        let v: Vec<&Value> = faces.as_array().unwrap().iter().filter(|x| x["type"] == ty).collect();
        (v.len(), v.iter().map(|x| f(&x["area"])).sum(), v.iter().map(|x| f(&x["holes"])).sum())
    };
    let (n_cyl, a_cyl, _) = total(&rec["input"]["faces"], "Cylinder");
    let (n_bs, a_bs, _) = total(&rec["surface"]["faces"], "Cylinder");
    let (n_pl_in, a_pl_in, holes_in) = total(&rec["input"]["faces"], "Plane");
    let (n_pl, a_pl, holes_out) = total(&rec["surface"]["faces"], "Plane");
    eprintln!(
        "bracket: {} segments ({planar} planar), {bends} bend lines; cylinders {n_cyl} faces {a_cyl} mm² -> {n_bs} faces {a_bs} mm² ({:.2e}); planes {n_pl_in} faces {a_pl_in} mm² with {holes_in} holes -> {n_pl} faces {a_pl} mm² with {holes_out} holes",
        segs.len(),
        rel(a_bs, a_cyl)
    );
    assert!(n_cyl > 0 && n_bs == n_cyl, "{n_bs} cylinders written for {n_cyl} read");
    assert!(rel(a_bs, a_cyl) < 1e-9, "bends and holes: written {a_bs} vs input {a_cyl}");
    assert_eq!(n_pl, n_pl_in, "one planar face out per planar face in");
    // the plates keep their bolt holes, as circles (their outlines' and holes' arcs
    // are exact), and so their area, but for the two faces whose fit stops short of
    // an edge (the report says over tolerance): 1.5e-3 in all
    assert_eq!(holes_out, holes_in, "holes in the planar faces");
    assert!(rel(a_pl, a_pl_in) < 2e-3, "planes: written {a_pl} vs input {a_pl_in}");
    let dxf = common::dxf_check(&run().work.join("bracket/development.dxf"));
    assert!(dxf["n_circles"].as_f64().unwrap() >= holes_in as f64, "bolt holes as CIRCLEs: {}", dxf["entity_counts"]);
}

#[test]
fn freecad_mesh() {
    let rep = check_imported("mesh");
    let rec = &run().fc["mesh"];
    // fixtures/made/bracket.obj: vertices on the exact L bracket (legs 50, 40, bend r 8, width 60)
    let a_exact = f(&rec["exact"]["area"]);
    let d = f(&rep["max_deviation"]);
    let perimeter = 2.0 * (60.0 + a_exact / 60.0);
    let flat = f(&rec["pattern"]["area"]);
    eprintln!("mesh: exact area {a_exact}, pattern {flat} ({:.2e}), mesh {}", rel(flat, a_exact), rec["input"]["area"]);
    assert!((flat - a_exact).abs() <= d * perimeter, "pattern area {flat} vs exact {a_exact} (deviation {d})");
}

#[test]
fn freecad_refusal_adds_nothing() {
    let r = run();
    let rec = &r.fc["sphere"];
    assert_eq!(rec["status"], "not developable", "{rec}");
    assert!(rec["message"].as_str().unwrap().contains("not developable within"), "{rec}");
    assert_eq!(rec["objects_after"], rec["objects_before"], "objects were added on refusal: {rec}");
    let rep = report(&r.work.join("sphere"));
    assert_eq!(rep["status"], "not developable");
    assert!(!r.work.join("sphere/surface.step").exists());
}

#[test]
fn freecad_face_unwrapper_against_torse() {
    let r = run();
    let u = &r.fc["unwrap"];
    let rep = report(&r.work.join("cone"));
    let d = f(&rep["max_deviation"]);
    let t = &u["torse"];
    let keys = ["nodes", "triangles", "flat_area", "exact_area", "area_error_rel", "edge_error_rel", "edge_error_abs", "node_offset"];
    eprintln!("cone face (r 20 -> 40, h 60, 120°) against its exact development (annular sector), per flattening:");
    eprintln!("  {:<22} {}", "", keys.join("  "));
    for (name, v) in u.as_object().unwrap() {
        eprintln!("  {name:<22} {}", keys.iter().map(|k| format!("{}", v[*k])).collect::<Vec<_>>().join("  "));
    }
    // FreeCAD's unwrapper ran and flattened a real mesh of the face (nothing is
    // asserted about its accuracy)
    for (name, v) in u.as_object().unwrap().iter().filter(|(k, _)| k.starts_with("freecad")) {
        assert!(f(&v["triangles"]) > 100.0 && f(&v["flat_area"]) > 0.0, "{name}: {v}");
        assert!(f(&v["node_offset"]) < 1e-9, "{name}: the mesh nodes are on the cone: {v}");
    }
    // torse: its nodes are on the fitted surface, within the reported deviation of the
    // cone; its development is exact for that surface, so against the cone's exact
    // development each edge is off by at most the nodes' offsets and the area by the
    // deviation times the perimeter
    assert!(f(&t["triangles"]) > 100.0);
    assert!(f(&t["node_offset"]) <= d * (1.0 + 1e-6) + 1e-12, "torse's nodes off the cone by {} > deviation {d}", t["node_offset"]);
    assert!(f(&t["edge_error_abs"]) <= 2.0 * d, "torse edge-length error {} vs 2 × deviation {d}", t["edge_error_abs"]);
    let exact = &r.fc["cone"]["exact"];
    let perimeter = f(&exact["arc1"]) + f(&exact["arc2"]) + 2.0 * f(&exact["slant"]);
    assert!(f(&t["area_error_rel"]) * f(&t["exact_area"]) <= d * perimeter, "torse flat area error {}", t["area_error_rel"]);
}

#[test]
fn freecad_reads_every_step() {
    let r = run();
    let steps = r.fc["steps"].as_object().expect("steps");
    // every STEP torse wrote (its reports list them) was read by Part.read
    let mut written = 0;
    for case in ["cone", "bracket", "mesh"] {
        let rep = report(&r.work.join(case));
        for file in rep["files"].as_array().unwrap() {
            let p = PathBuf::from(file.as_str().unwrap());
            if p.extension().is_some_and(|e| e == "step") {
                written += 1;
                let key = p.strip_prefix(&r.work).unwrap().to_string_lossy().replace('\\', "/");
                let s = &steps[&key];
                assert!(s.is_object(), "{key} not read by FreeCAD");
                assert_eq!(s["valid"], true, "{key}: {s}");
                let faces = s["faces"].as_array().unwrap();
                let segs = rep["segments"].as_array().unwrap();
                assert_eq!(faces.len(), segs.len(), "{key}");
                // each face of the type its segment says: planes, fitted developables
                // as B-splines, CAD cylinders and cones as themselves
                let count = |ty: &str| faces.iter().filter(|x| x["type"] == ty).count();
                let kinds = |k: &str| segs.iter().filter(|x| x["kind"] == k).count();
                assert_eq!(count("Plane"), kinds("planar"), "{key}");
                assert_eq!(count("Cylinder"), kinds("cylinder"), "{key}: {s}");
                assert_eq!(count("Cone"), kinds("cone"), "{key}: {s}");
                assert_eq!(count("BSplineSurface"), kinds("developable"), "{key}: {s}");
                assert!(rel(f(&s["area"]), f(&rep["development"]["area_3d"])) < 1e-6, "{key}: {} vs {}", s["area"], rep["development"]["area_3d"]);
            }
        }
    }
    assert_eq!(written, 3);
    // the inputs FreeCAD exported for torse read back with the areas FreeCAD had
    for case in ["cone", "bracket"] {
        let s = &steps[&format!("{case}/input.step")];
        assert!(rel(f(&s["area"]), f(&r.fc[case]["input"]["area"])) < 1e-9, "{case}: {s}");
    }
}

/// Runs `freecadcmd TorseFit.FCMacro` on the checker's cone document; returns the
/// exit code and the macro's JSON summary.
fn macro_headless(select: &str, tag: &str) -> (Option<i32>, Value, PathBuf) {
    let r = run();
    let out = r.work.join(format!("macro-{tag}"));
    let result = r.work.join(format!("macro-{tag}.json"));
    let saved = r.work.join(format!("macro-{tag}.FCStd"));
    let o = Command::new(common::freecadcmd())
        .arg(common::manifest().join("scripts/freecad/TorseFit.FCMacro"))
        .env("TORSE", env!("CARGO_BIN_EXE_torse"))
        .env("TORSE_FC_DOC", r.work.join("cone.FCStd"))
        .env("TORSE_FC_SELECT", select)
        .env("TORSE_FC_SAVE", &saved)
        .env("TORSE_FC_OUT", &out)
        .env("TORSE_FC_RESULT", &result)
        .env("PYTHONDONTWRITEBYTECODE", "1") // keep scripts/freecad free of __pycache__
        .stdin(Stdio::null())
        .output()
        .expect("cannot run freecadcmd");
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    let json = std::fs::read(&result).unwrap_or_else(|e| panic!("the macro wrote no {result:?} ({e}):\n{log}"));
    (o.status.code(), serde_json::from_slice(&json).expect("macro JSON"), saved)
}

#[test]
fn freecad_macro_headless() {
    let r = run();
    let select = r.fc["cone"]["selection"].as_str().unwrap().to_string();
    let (code, res, saved) = macro_headless(&select, "cone");
    assert_eq!(code, Some(0), "{res}");
    assert_eq!(res["status"], "ok", "{res}");
    assert!(saved.exists(), "the document was not saved: {res}");
    for k in ["surface", "pattern", "sketch"] {
        assert!(res[k].is_string(), "no {k} object: {res}");
    }
    // same input, same binary: the macro's run is the checker's cone run
    let a = report(&r.work.join("macro-cone"));
    let b = report(&r.work.join("cone"));
    for k in ["max_deviation", "area_3d", "area_flat", "tolerance"] {
        assert!(rel(f(&a[k]), f(&b[k])) < 1e-9, "{k}: macro {} vs checker {}", a[k], b[k]);
    }
    // a refusal: exit code 1, the message, nothing saved
    let (code, res, saved) = macro_headless("Sphere", "sphere");
    assert_eq!(code, Some(1), "{res}");
    assert_eq!(res["status"], "not developable", "{res}");
    assert!(res["message"].as_str().unwrap().contains("not developable within"), "{res}");
    assert!(!saved.exists());
}
