//! The FreeCAD integration (`scripts/freecad/`), driven headless by `freecadcmd`.
//!
//! `scripts/freecad/check_freecad.py` opens a document, runs the integration
//! (`torse_freecad.run`, what the `TorseFit` macro calls) on a cone face, the
//! sheet-metal bracket, a mesh and a sphere, runs FreeCAD's own
//! `flatmesh.FaceUnwrapper` on the cone face, reads every STEP file with `Part.read`,
//! and records what FreeCAD sees. The tests here compare that with torse's own
//! outputs in the same folders (`report.json`, `development.dxf` through ezdxf,
//! `surface.step`). FreeCAD is installed by `scripts/freecad/setup.sh` if missing.
//!
//! The macro also runs headless straight on a STEP or OBJ file (no document), with
//! the options of its dialog from the environment; those runs are compared with torse
//! run directly with the same flags, and the documents they save are reopened by the
//! checker. `scripts/freecad/check_options.py`, under a plain python3, records the
//! options' mapping to torse's flags and what package.xml holds.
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
        .env("QT_QPA_PLATFORM", "offscreen") // the options dialog, with no display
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
    for (p, k) in
        [("MaxDeviation", "max_deviation"), ("RmsDeviation", "rms_deviation"), ("Area3D", "area_3d"), ("AreaFlat", "area_flat"), ("Tolerance", "tolerance")]
    {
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
    eprintln!(
        "cone: exact area {a_exact}, FreeCAD on surface.step {a} ({:.2e}), pattern {flat} ({:.2e}), bound {:.2e}",
        rel(a, a_exact),
        rel(flat, a_exact),
        d * perimeter / a_exact
    );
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
    assert!(dxf["n_circles"].as_f64().unwrap() >= holes_in, "bolt holes as CIRCLEs: {}", dxf["entity_counts"]);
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

// ------------------------------------------------------------------ headless on a file

/// The variables of the macro's headless interface: none may leak in from the
/// environment the tests run in.
const MACRO_VARS: [&str; 10] = [
    "TORSE_FC_DOC",
    "TORSE_FC_SELECT",
    "TORSE_FC_SAVE",
    "TORSE_FC_INPUT",
    "TORSE_FC_OUT",
    "TORSE_SHEET_METAL",
    "TORSE_K_FACTOR",
    "TORSE_TOLERANCE",
    "TORSE_OUTPUTS",
    "TORSE_FC_RESULT",
];

fn headless_work() -> PathBuf {
    let w = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("freecad-headless");
    std::fs::create_dir_all(&w).unwrap_or_else(|e| panic!("{w:?}: {e}"));
    w
}

/// How the file reaches the macro: TORSE_FC_INPUT, or after the macro on
/// freecadcmd's command line.
#[derive(Clone, Copy)]
enum Route {
    Env,
    Argument,
}

/// Runs `freecadcmd TorseFit.FCMacro` on a model file, torse's files and the
/// document going to a fresh folder; returns the exit code, the macro's JSON summary
/// and that folder.
fn macro_on_file(tag: &str, input: &Path, vars: &[(&str, &str)], route: Route) -> (Option<i32>, Value, PathBuf) {
    let work = headless_work();
    let out = work.join(tag);
    let result = work.join(format!("{tag}.json"));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&result);
    let mut cmd = Command::new(common::freecadcmd());
    cmd.arg(common::manifest().join("scripts/freecad/TorseFit.FCMacro"));
    for v in MACRO_VARS {
        cmd.env_remove(v);
    }
    match route {
        Route::Env => {
            cmd.env("TORSE_FC_INPUT", input);
        }
        Route::Argument => {
            cmd.arg(input);
        }
    }
    let o = cmd
        .env("TORSE", env!("CARGO_BIN_EXE_torse"))
        .env("TORSE_FC_OUT", &out)
        .env("TORSE_FC_RESULT", &result)
        .envs(vars.iter().copied())
        .env("PYTHONDONTWRITEBYTECODE", "1") // keep scripts/freecad free of __pycache__
        .stdin(Stdio::null())
        .output()
        .expect("cannot run freecadcmd");
    let log = format!("{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let json = std::fs::read(&result).unwrap_or_else(|e| panic!("the macro wrote no {result:?} ({e}):\n{log}"));
    (o.status.code(), serde_json::from_slice(&json).expect("macro JSON"), out)
}

/// torse run directly on the same input with the same flags, into a folder of its own.
fn torse_direct(tag: &str, input: &Path, flags: &[&str]) -> PathBuf {
    let out = headless_work().join(format!("{tag}-direct"));
    let _ = std::fs::remove_dir_all(&out);
    let mut args = vec!["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(flags);
    let (code, _, err) = common::torse(&args);
    assert_eq!(code, 0, "torse {args:?}: {err}");
    out
}

/// The objects of saved documents as FreeCAD reopens them (check_freecad.py's
/// inspection mode); one freecadcmd run for all.
fn inspect(tag: &str, docs: &[&Path]) -> Value {
    let work = headless_work().join(format!("inspect-{tag}"));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    let list = docs.iter().map(|p| p.to_str().unwrap()).collect::<Vec<_>>().join(";");
    let o = Command::new(common::freecadcmd())
        .arg(common::manifest().join("scripts/freecad/check_freecad.py"))
        .env("TORSE_FC_WORK", &work)
        .env("TORSE_FC_INSPECT", &list)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null())
        .output()
        .expect("cannot run freecadcmd");
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    let v: Value = serde_json::from_slice(&std::fs::read(work.join("inspect.json")).unwrap_or_else(|e| panic!("no inspect.json ({e}):\n{log}"))).unwrap();
    assert_eq!(v["ok"], true, "inspection failed: {}\n{log}", v["error"]);
    v
}

/// The one object of a document whose name ends with `suffix`.
fn object<'a>(doc: &'a Value, suffix: &str) -> &'a Value {
    let objs = doc["objects"].as_object().unwrap();
    let found: Vec<_> = objs.iter().filter(|(k, _)| k.ends_with(suffix)).collect();
    assert_eq!(found.len(), 1, "one object named *{suffix}: {:?}", objs.keys().collect::<Vec<_>>());
    found[0].1
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{dir:?}: {e}")).map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// A float property read back from a saved document against the value set: FreeCAD
/// writes float properties with 16 decimal places (a deviation of 6.55e-15 reads back
/// as 6.6e-15), so they agree to half the 16th decimal, or to the double's precision.
fn saved_float(read: f64, set: f64) -> bool {
    (read - set).abs() <= 0.5e-16 * (1.0 + 1e-9) + 4.0 * f64::EPSILON * set.abs()
}

/// The saved document holds the model and torse's results as its report says:
/// surface area, flat area, the DXF's loops and bend lines, the pattern beside the
/// model. Returns the document's record.
fn check_saved_document<'a>(case: &str, doc: &'a Value, rep: &Value, dir: &Path, model_type: &str) -> &'a Value {
    assert_eq!(doc["objects"].as_object().unwrap().len(), 4, "{case}: model, surface, pattern, sketch: {doc}");
    let model = object(doc, "Model");
    assert_eq!(model["type"], model_type, "{case}: {model}");
    let surf = object(doc, "Surface");
    let pat = object(doc, "Pattern");
    let sk = object(doc, "Sketch");
    // the surface feature is surface.step, its area torse's (see check_imported)
    assert_eq!(surf["shape"]["valid"], true, "{case}: {surf}");
    let a = f(&surf["shape"]["area"]);
    assert!(rel(a, f(&rep["area_3d"])) < 1e-6, "{case}: FreeCAD area {a} vs report area_3d {}", rep["area_3d"]);
    let props = &surf["props"];
    for (p, k) in [("Area3D", "area_3d"), ("AreaFlat", "area_flat"), ("MaxDeviation", "max_deviation")] {
        assert!(saved_float(f(&props[p]), f(&rep[k])), "{case}: property {p} {} vs report {}", props[p], rep[k]);
    }
    assert_eq!(props["Status"], "ok");
    assert_eq!(props["OutputFolder"], dir.to_str().unwrap(), "{case}");
    // the pattern and its sketch: the report's flat area, the DXF's loops and bends
    let flat = f(&rep["area_flat"]);
    assert!(rel(f(&pat["pattern"]["area"]), flat) < 1e-9, "{case}: pattern area {} vs report area_flat {flat}", pat["pattern"]["area"]);
    assert!(rel(f(&sk["sketch"]["area"]), flat) < 1e-9, "{case}: sketch area {} vs report area_flat {flat}", sk["sketch"]["area"]);
    assert!(pat["props"]["Surface"].as_str().is_some_and(|n| n.ends_with("Surface")), "{case}: the pattern links its surface: {pat}");
    let dxf = common::dxf_check(&dir.join("development.dxf"));
    let loops = dxf["pieces"].as_array().unwrap().len() as f64 + f(&dxf["n_circles"]);
    let bends = f(&dxf["bend_lines"]) + ["BEND_UP", "BEND_DOWN", "BEND_ZONE"].iter().map(|l| dxf["marking_lines"][*l].as_f64().unwrap_or(0.0)).sum::<f64>();
    assert_eq!(f(&pat["pattern"]["faces"]) + f(&pat["pattern"]["holes"]), loops, "{case}: outlines + holes vs DXF polylines and circles");
    assert_eq!(f(&pat["pattern"]["bend_edges"]), bends, "{case}: pattern bend edges vs DXF bend lines");
    assert_eq!(f(&sk["sketch"]["wires"]), loops, "{case}: sketch wires");
    assert_eq!(f(&sk["sketch"]["construction"]), bends, "{case}: sketch construction lines");
    // the pattern lies beside the model, flat
    assert_eq!(pat["pattern"]["planar"], true);
    let mb = model["bbox"].as_array().unwrap();
    let pb = pat["bbox"].as_array().unwrap();
    assert!(f(&pb[0]) > f(&mb[3]), "{case}: pattern (x from {}) not beside the model (x to {})", pb[0], mb[3]);
    surf
}

#[test]
fn freecad_headless_step_file_sheet_metal() {
    let input = common::manifest().join("fixtures/step/openamr/motor_bracket.step");
    let (code, res, out) = macro_on_file("motor-bracket", &input, &[("TORSE_SHEET_METAL", "1"), ("TORSE_K_FACTOR", "0.47")], Route::Env);
    assert_eq!(code, Some(0), "{res}");
    assert_eq!(res["status"], "ok", "{res}");
    let saved = out.join("result.FCStd");
    assert_eq!(res["saved"], saved.to_str().unwrap(), "{res}");
    // the file went to torse as it is (no export of FreeCAD's reading), and sheet
    // metal writes its fixed set of files
    assert_eq!(files_in(&out), ["development.dxf", "development.svg", "report.html", "report.json", "result.FCStd", "surface.step"]);
    let rep = report(&out);
    let sm = &rep["sheet_metal"];
    assert_eq!(f(&sm["k_factor"]), 0.47, "{sm}");
    assert_eq!(sm["k_factor_source"], "option");
    // the same as torse run directly with the flags the options map to
    let direct = report(&torse_direct("motor-bracket", &input, &["--sheet-metal", "--k-factor", "0.47"]));
    for k in ["area_3d", "area_flat", "max_deviation"] {
        assert!(rel(f(&rep[k]), f(&direct[k])) <= 1e-12, "{k}: macro {} vs torse {}", rep[k], direct[k]);
    }
    assert_eq!(sm["bends"].as_array().unwrap().len(), direct["sheet_metal"]["bends"].as_array().unwrap().len());
    assert_eq!(f(&sm["thickness"]), f(&direct["sheet_metal"]["thickness"]));
    // the document as FreeCAD reopens it
    let v = inspect("motor-bracket", &[&saved]);
    let doc = &v["documents"][saved.to_str().unwrap()];
    let surf = check_saved_document("motor_bracket", doc, &rep, &out, "Part::Feature");
    let props = &surf["props"];
    let n_bends = sm["bends"].as_array().unwrap().len();
    assert!(n_bends > 0);
    assert_eq!(f(&props["KFactor"]), 0.47);
    assert_eq!(f(&props["Bends"]), n_bends as f64);
    assert!(saved_float(f(&props["Thickness"]), f(&sm["thickness"])), "Thickness {} vs report {}", props["Thickness"], sm["thickness"]);
    // each bend's centre line is in the pattern and the sketch
    let dxf = common::dxf_check(&out.join("development.dxf"));
    let pat = object(doc, "Pattern");
    eprintln!(
        "motor_bracket (sheet metal, K 0.47): {n_bends} bends, flat {} mm² (FreeCAD's pattern {}), bend edges {}, DXF {}",
        rep["area_flat"], pat["pattern"]["area"], pat["pattern"]["bend_edges"], dxf["entity_counts"]
    );
    assert!(f(&pat["pattern"]["bend_edges"]) >= n_bends as f64, "a bend line per bend: {}", pat["pattern"]["bend_edges"]);
    // the model as FreeCAD reads the file, in the report's millimetres: its size is
    // the report's bounding box (OpenCASCADE's boxes are enlarged by the tolerances)
    let model = object(doc, "Model");
    assert_eq!(model["label"], "motor_bracket.step");
    assert_eq!(model["shape"]["valid"], true);
    let b = model["bbox"].as_array().unwrap().iter().map(f).collect::<Vec<_>>();
    let diag = ((b[3] - b[0]).powi(2) + (b[4] - b[1]).powi(2) + (b[5] - b[2]).powi(2)).sqrt();
    assert!(rel(diag, f(&rep["bbox_diagonal"])) < 1e-3, "model diagonal {diag} vs report {}", rep["bbox_diagonal"]);
}

#[test]
fn freecad_headless_mesh_file() {
    let input = common::manifest().join("fixtures/made/bracket.obj");
    // the file after the macro on the command line, two outputs only
    let (code, res, out) = macro_on_file("bracket-obj", &input, &[("TORSE_OUTPUTS", "step,dxf")], Route::Argument);
    assert_eq!(code, Some(0), "{res}");
    assert_eq!(res["status"], "ok", "{res}");
    assert_eq!(files_in(&out), ["development.dxf", "report.json", "result.FCStd", "surface.step"]);
    let rep = report(&out);
    let direct = report(&torse_direct("bracket-obj", &input, &["--outputs", "step,dxf"]));
    for k in ["area_3d", "area_flat", "max_deviation", "tolerance"] {
        assert!(rel(f(&rep[k]), f(&direct[k])) <= 1e-12, "{k}: macro {} vs torse {}", rep[k], direct[k]);
    }
    let saved = out.join("result.FCStd");
    let v = inspect("bracket-obj", &[&saved]);
    let doc = &v["documents"][saved.to_str().unwrap()];
    let surf = check_saved_document("bracket.obj", doc, &rep, &out, "Mesh::Feature");
    eprintln!(
        "bracket.obj: surface feature {} mm² vs report area_3d {} ({:.2e})",
        surf["shape"]["area"],
        rep["area_3d"],
        rel(f(&surf["shape"]["area"]), f(&rep["area_3d"]))
    );
    // the model is the OBJ's mesh, every triangle of it
    let text = std::fs::read_to_string(&input).unwrap();
    let triangles: usize = text.lines().filter(|l| l.starts_with("f ")).map(|l| l.split_whitespace().count() - 3).sum();
    let model = object(doc, "Model");
    assert_eq!(f(&model["mesh"]["facets"]), triangles as f64, "{model}");
    assert_eq!(model["label"], "bracket.obj");
}

#[test]
fn freecad_headless_file_refusals_and_errors() {
    let made = common::manifest().join("fixtures/made");
    // not developable: exit 1, torse's message, no document saved
    let (code, res, out) = macro_on_file("hypar", &made.join("hypar.obj"), &[], Route::Env);
    assert_eq!(code, Some(1), "{res}");
    assert_eq!(res["status"], "not developable", "{res}");
    assert!(res["message"].as_str().unwrap().contains("not developable within"), "{res}");
    assert!(!out.join("result.FCStd").exists());
    assert_eq!(report(&out)["status"], "not developable");
    // bad input or options: exit 2 and a message naming the file or the variable; a
    // bad option stops before torse runs
    type Case<'a> = (&'a str, PathBuf, Vec<(&'a str, &'a str)>, &'a str);
    let cases: [Case; 5] = [
        ("missing", made.join("no-such-file.obj"), vec![], "no-such-file.obj: no such file"),
        ("bad-k", made.join("bracket.obj"), vec![("TORSE_SHEET_METAL", "1"), ("TORSE_K_FACTOR", "1.5")], "TORSE_K_FACTOR: K-factor '1.5' is outside [0, 1]"),
        ("bad-tolerance", made.join("bracket.obj"), vec![("TORSE_TOLERANCE", "0")], "TORSE_TOLERANCE: tolerance '0' is not positive"),
        ("bad-outputs", made.join("bracket.obj"), vec![("TORSE_OUTPUTS", "svg")], "TORSE_OUTPUTS"),
        ("k-without-sheet-metal", made.join("bracket.obj"), vec![("TORSE_K_FACTOR", "0.4")], "TORSE_K_FACTOR=0.4 applies to sheet metal only"),
    ];
    for (tag, input, vars, msg) in &cases {
        let (code, res, out) = macro_on_file(tag, input, vars, Route::Env);
        assert_eq!(code, Some(2), "{tag}: {res}");
        assert_eq!(res["status"], "error", "{tag}: {res}");
        assert!(res["message"].as_str().unwrap().contains(msg), "{tag}: {res}");
        assert!(!out.join("report.json").exists(), "{tag}: torse ran");
    }
    // torse's own refusal of the options for this input: sheet metal on a mesh
    let (code, res, _) = macro_on_file("mesh-sheet-metal", &made.join("bracket.obj"), &[("TORSE_SHEET_METAL", "1")], Route::Env);
    assert_eq!(code, Some(2), "{res}");
    let m = res["message"].as_str().unwrap();
    assert!(m.contains("bracket.obj") && m.contains("STEP"), "{res}");
}

// ------------------------------------------------------------------ options, dialog, package

/// check_options.py under a plain python3 (no FreeCAD).
fn options_record() -> &'static Value {
    static REC: OnceLock<Value> = OnceLock::new();
    REC.get_or_init(|| {
        let o = Command::new("python3")
            .arg(common::manifest().join("scripts/freecad/check_options.py"))
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .output()
            .expect("cannot run python3");
        assert!(o.status.success(), "check_options.py failed:\n{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("check_options.py printed no JSON ({e}):\n{}", String::from_utf8_lossy(&o.stdout)))
    })
}

fn args_of(v: &Value) -> Vec<&str> {
    assert_eq!(v["ok"], true, "{v}");
    v["value"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect()
}

#[test]
fn freecad_options_to_args() {
    let r = options_record();
    let a = &r["args"];
    let expect: [(&str, &[&str]); 13] = [
        ("default", &[]),
        ("sheet_metal_k044", &["--sheet-metal", "--k-factor", "0.44"]),
        ("sheet_metal_default_k", &["--sheet-metal", "--k-factor", "0.5"]),
        ("sheet_metal_k0", &["--sheet-metal", "--k-factor", "0.0"]),
        ("sheet_metal_k1", &["--sheet-metal", "--k-factor", "1.0"]),
        ("sheet_metal_k_string", &["--sheet-metal", "--k-factor", "0.33"]),
        // torse takes no --outputs with --sheet-metal
        ("sheet_metal_outputs_subset", &["--sheet-metal", "--k-factor", "0.5"]),
        // the K-factor is sheet metal's only
        ("fit_k_ignored", &[]),
        ("tolerance", &["--tolerance", "0.05"]),
        ("tolerance_small", &["--tolerance", "1e-05"]),
        ("tolerance_empty", &[]),
        ("outputs_step_dxf", &["--outputs", "step,dxf"]),
        ("everything", &["--sheet-metal", "--k-factor", "0.47", "--tolerance", "0.01"]),
    ];
    for (case, want) in expect {
        assert_eq!(args_of(&a[case]), want, "{case}");
    }
    assert_eq!(args_of(&a["outputs_text"]), ["--outputs", "dxf,svg"]);
    assert_eq!(args_of(&a["outputs_all"]), Vec::<&str>::new());
    assert_eq!(args_of(&r["args_from_dataclass"]), ["--sheet-metal", "--k-factor", "0.44", "--tolerance", "0.01"]);
    // every bad choice raises ValueError naming the option
    let bad: Vec<(&String, &Value)> = a.as_object().unwrap().iter().filter(|(k, _)| k.starts_with("bad_")).collect();
    assert!(bad.len() >= 10);
    for (case, v) in bad {
        assert_eq!(v["ok"], false, "{case} was accepted: {v}");
        assert!(v["unexpected"].is_null(), "{case}: not a ValueError: {v}");
        let e = v["error"].as_str().unwrap();
        let what = if case.contains("_k_") {
            "K-factor"
        } else if case.contains("tolerance") {
            "tolerance"
        } else {
            "output"
        };
        assert!(e.contains(what), "{case}: {e}");
    }
    assert!(a["bad_k_high"]["error"].as_str().unwrap().contains("outside [0, 1]"));
    assert!(a["bad_tolerance_zero"]["error"].as_str().unwrap().contains("not positive"));
    // the environment of a headless run
    let env = &r["env"];
    assert_eq!(args_of(&json_args(&env["sheet_metal"])), ["--sheet-metal", "--k-factor", "0.47"]);
    assert_eq!(env["sheet_metal"]["value"]["outputs"], serde_json::json!(r["sheet_metal_outputs"]));
    assert_eq!(args_of(&json_args(&env["fit"])), ["--tolerance", "0.02", "--outputs", "step,dxf"]);
    assert_eq!(args_of(&json_args(&env["empty"])), Vec::<&str>::new());
    assert_eq!(env["sheet_metal_yes"]["value"]["sheet_metal"], true);
    for (case, var) in [
        ("bad_flag", "TORSE_SHEET_METAL"),
        ("bad_k", "TORSE_K_FACTOR"),
        ("bad_k_without_sheet_metal", "TORSE_K_FACTOR"),
        ("bad_tolerance", "TORSE_TOLERANCE"),
        ("bad_outputs", "TORSE_OUTPUTS"),
    ] {
        assert_eq!(env[case]["ok"], false, "{case}");
        assert!(env[case]["error"].as_str().unwrap().starts_with(var), "{case}: {}", env[case]["error"]);
    }
    // the last choices through a parameter group
    let p = &r["params"]["value"];
    assert_eq!(p["fresh"], p["invalid_saved"], "an invalid saved K-factor falls back to the defaults");
    assert_eq!(p["fit_saved"]["tolerance"], 0.02);
    assert_eq!(p["fit_saved"]["outputs"], serde_json::json!(["step", "dxf", "obj"]));
    // a sheet-metal run loads as one (the fit's stored outputs, obj among them, are
    // not sheet metal's) and keeps the fit's outputs for the next fit
    assert_eq!(p["sheet_metal_saved"]["sheet_metal"], true, "{p}");
    assert_eq!(p["sheet_metal_saved"]["k_factor"], 0.44);
    assert_eq!(p["sheet_metal_saved"]["outputs"], r["sheet_metal_outputs"]);
    assert_eq!(p["outputs_kept_by_sheet_metal"], "step,dxf,obj", "a sheet-metal run keeps the fit's outputs");
    assert_eq!(p["fit_outputs_after_sheet_metal"], serde_json::json!(["step", "dxf", "obj"]));
    // torse takes the flags and does what they say
    let made = common::manifest().join("fixtures/made/cone.obj");
    let out = headless_work().join("args-tolerance");
    let _ = std::fs::remove_dir_all(&out);
    let mut flags = args_of(&a["tolerance"]);
    flags.extend(args_of(&a["outputs_step_dxf"]));
    let mut cmd = vec!["fit", made.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    cmd.extend(&flags);
    let (code, _, err) = common::torse(&cmd);
    assert_eq!(code, 0, "torse {cmd:?}: {err}");
    assert_eq!(f(&report(&out)["tolerance"]), 0.05);
    assert_eq!(files_in(&out), ["development.dxf", "report.json", "surface.step"]);
    let step = common::manifest().join("fixtures/step/openamr/motor_bracket.step");
    let out = headless_work().join("args-sheet-metal");
    let _ = std::fs::remove_dir_all(&out);
    let mut cmd = vec!["fit", step.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"];
    cmd.extend(args_of(&a["sheet_metal_k044"]));
    let (code, _, err) = common::torse(&cmd);
    assert_eq!(code, 0, "torse {cmd:?}: {err}");
    assert_eq!(f(&report(&out)["sheet_metal"]["k_factor"]), 0.44);
}

/// An environment record's flags, as an args record.
fn json_args(env_rec: &Value) -> Value {
    assert_eq!(env_rec["ok"], true, "{env_rec}");
    serde_json::json!({"ok": true, "value": env_rec["value"]["args"]})
}

#[test]
fn freecad_options_dialog() {
    let d = &run().fc["dialog"];
    let sheet = &options_record()["sheet_metal_outputs"];
    // fit mode: K disabled, the outputs chosen
    assert_eq!(d["initial"]["k_enabled"], false, "{}", d["initial"]);
    assert_eq!(d["initial"]["outputs_checked"], serde_json::json!(["step", "dxf", "svg"]));
    assert_eq!(d["initial"]["outputs_enabled"].as_array().unwrap().len(), 6);
    // sheet metal: K enabled, the outputs torse's fixed set, shown and not choosable
    let s = &d["sheet_metal"];
    assert_eq!(s["k_enabled"], true, "{s}");
    assert_eq!(&s["outputs_checked"], sheet);
    assert_eq!(s["outputs_enabled"], serde_json::json!([]));
    assert_eq!(s["args"], serde_json::json!(["--sheet-metal", "--k-factor", "0.44", "--tolerance", "0.05"]));
    // back to fit: the earlier choice of outputs comes back
    assert_eq!(d["back_to_fit"]["outputs_checked"], serde_json::json!(["step", "dxf", "svg"]));
    assert_eq!(d["back_to_fit"]["k_enabled"], false);
    // OK on a bad tolerance: refused with a warning, the dialog stays
    let b = &d["bad_tolerance"];
    assert_eq!(b["accepted"], false, "{b}");
    assert!(b["warnings"][0].as_str().unwrap().contains("tolerance '-1' is not positive"), "{b}");
    assert!(d["empty_tolerance"]["options"]["tolerance"].is_null());
    assert_eq!(d["initial_sheet_metal"]["k_enabled"], true);
    assert_eq!(d["initial_sheet_metal"]["options"]["k_factor"], 0.3);
    assert_eq!(&d["initial_sheet_metal"]["outputs_checked"], sheet);
    assert_eq!(d["initial_sheet_metal_to_fit"]["outputs_checked"], serde_json::json!(["step", "dxf", "glb"]), "the fit's own outputs on switching");
    // the GUI entry point: the dialog opens on the last choices ...
    let shown = &d["shown"]["opened_with"];
    assert_eq!(shown["sheet_metal"], true, "{shown}");
    assert_eq!(shown["options"]["k_factor"], 0.41);
    assert_eq!(d["shown"]["switched_to_fit"]["outputs_checked"], serde_json::json!(["step", "dxf", "obj"]), "the last fit's outputs");
    // ... and the fit runs with what was chosen: tolerance 0.05, step and dxf, kept
    let g = &d["gui_ok"];
    assert_eq!(g["status"], "ok", "{g}");
    assert_eq!(f(&g["objects_after"]) - f(&g["objects_before"]), 3.0, "{g}");
    assert_eq!(f(&g["surface_props"]["Tolerance"]), 0.05);
    let dir = PathBuf::from(g["outdir"].as_str().unwrap());
    assert_eq!(files_in(&dir), ["development.dxf", "input.step", "report.json", "surface.step"]);
    let rep = report(&dir);
    assert_eq!(f(&rep["tolerance"]), 0.05);
    assert!(rel(f(&g["pattern"]["area"]), f(&rep["area_flat"])) < 1e-9);
    // the choices are remembered
    let saved = &g["saved_params"];
    assert_eq!(saved["sheet_metal"], false);
    assert_eq!(saved["tolerance"], 0.05);
    assert_eq!(saved["outputs"], serde_json::json!(["step", "dxf"]));
    assert_eq!(saved["folder"], dir.to_str().unwrap());
    // Cancel: nothing runs, nothing is added
    let c = &d["gui_cancel"];
    assert!(c["result"].is_null(), "{c}");
    assert_eq!(c["objects_after"], c["objects_before"]);
    assert_eq!(d["shown"]["cancelled"]["options"]["tolerance"], 0.05, "the second run opens on the first's choices");
}

#[test]
fn freecad_package_xml() {
    let folder = common::manifest().join("scripts/freecad");
    // as xml.etree parses it
    let p = &options_record()["package"];
    assert_eq!(p["ok"], true, "package.xml: {p}");
    let p = &p["value"];
    assert_eq!(p["tag"], "{https://wiki.freecad.org/Package_Metadata}package");
    assert_eq!(p["format"], "1");
    for k in ["name", "description", "version"] {
        assert!(!p[k].as_str().unwrap_or("").is_empty(), "package.xml has no {k}: {p}");
    }
    assert!(!p["maintainers"].as_array().unwrap().is_empty() && !p["licenses"].as_array().unwrap().is_empty(), "{p}");
    assert!(p["urls"].as_array().unwrap().iter().any(|u| u["type"] == "repository"), "{p}");
    let macros = p["macros"].as_array().unwrap();
    assert_eq!(macros.len(), 1, "{p}");
    let files: Vec<&str> = macros[0]["files"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
    assert_eq!(files[0], "TorseFit.FCMacro");
    for file in &files {
        assert!(folder.join(file).is_file(), "package.xml names {file}, which is not in {folder:?}");
    }
    // the macro's own header agrees: its modules are the package's other files
    let m = &options_record()["macro"];
    assert_eq!(m["__Version__"], p["version"], "macro and package versions");
    assert_eq!(m["__Title__"], p["name"]);
    let listed: Vec<&str> = m["__Files__"].as_str().unwrap().split(',').collect();
    assert_eq!(listed, files[1..], "__Files__ vs package.xml");
    // and as FreeCAD's own metadata reader (the Addon Manager's) sees it
    let fc = &run().fc["metadata"];
    assert_eq!(fc["name"], p["name"]);
    assert_eq!(fc["version"], p["version"]);
    let macro_items = fc["content"]["macro"].as_array().unwrap();
    assert_eq!(macro_items.len(), 1, "{fc}");
    assert_eq!(macro_items[0]["files"], serde_json::json!(files));
    assert!(macro_items[0]["exist"].as_array().unwrap().iter().all(|e| e == true), "{fc}");
}

#[test]
fn freecad_headless_gltf_file() {
    // glTF is in metres; FreeCAD 0.20 reads no glTF, so the document gets torse's
    // results only, its shapes in FreeCAD's millimetres and the report's figures in
    // the report's unit (property ModelUnits)
    let input = common::manifest().join("fixtures/made/classes/box_trs.gltf");
    let (code, res, out) = macro_on_file("box-trs", &input, &[], Route::Env);
    assert_eq!(code, Some(0), "{res}");
    assert!(res["model"].is_null(), "{res}");
    let rep = report(&out);
    assert_eq!(rep["units"], "m");
    let saved = out.join("result.FCStd");
    let v = inspect("box-trs", &[&saved]);
    let doc = &v["documents"][saved.to_str().unwrap()];
    assert_eq!(doc["objects"].as_object().unwrap().len(), 3, "surface, pattern, sketch: {doc}");
    let surf = object(doc, "Surface");
    assert_eq!(surf["props"]["ModelUnits"], "m");
    assert!(saved_float(f(&surf["props"]["Area3D"]), f(&rep["area_3d"])));
    let mm2 = 1e6; // square millimetres in a square metre
    let a = f(&surf["shape"]["area"]);
    assert!(rel(a, f(&rep["area_3d"]) * mm2) < 1e-6, "FreeCAD area {a} mm² vs report area_3d {} m²", rep["area_3d"]);
    let pat = object(doc, "Pattern");
    assert!(
        rel(f(&pat["pattern"]["area"]), f(&rep["area_flat"]) * mm2) < 1e-9,
        "pattern {} mm² vs report area_flat {} m²",
        pat["pattern"]["area"],
        rep["area_flat"]
    );
}

#[test]
fn freecad_command_line() {
    // torse_freecad.py's flags (for a python3 that imports FreeCAD) map onto the
    // headless run: the tolerance and outputs reach torse, the document is saved
    let r = run();
    let c = &r.fc["cli"]["run"];
    assert_eq!(c["code"], 0, "{c}");
    assert_eq!(c["result"]["status"], "ok", "{c}");
    assert_eq!(c["files"], serde_json::json!(["development.dxf", "report.json", "result.FCStd", "surface.step"]));
    let dir = r.work.join("cli");
    assert_eq!(c["result"]["saved"], dir.join("result.FCStd").to_str().unwrap());
    assert_eq!(f(&report(&dir)["tolerance"]), 0.05);
    assert_eq!(r.fc["cli"]["bad_flag"]["code"], 2);
}
