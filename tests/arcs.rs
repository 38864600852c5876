//! Circles stay circles: the circular edges of CAD input come out of `torse fit` as
//! circles and arcs (DXF `CIRCLE`s and bulges, SVG arcs, STEP `CIRCLE` edges on the
//! planar faces), with the areas OpenCASCADE finds in the input; a mesh's polygons
//! stay polygons.
mod common;
use serde_json::Value;
use std::f64::consts::PI;
use std::path::Path;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// `torse fit INPUT -o OUT [extra]`, exit 0; the report.
fn fit(input: &str, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["fit", input, "-o", out.to_str().unwrap(), "--quiet"];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    assert_eq!(code, 0, "{input}: {stderr}");
    common::report_of(out)
}

fn f64_of(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The areas of the planar faces OpenCASCADE reads, sorted.
fn plane_areas(occ: &Value) -> Vec<f64> {
    let mut a: Vec<f64> = occ["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "Plane").map(|f| f64_of(&f["area"])).collect();
    a.sort_by(f64::total_cmp);
    a
}

/// The plate of `fixtures/step/make_arc_fixtures.py`: 60 × 40 × 2, corners rounded
/// with radius 5, a round hole of diameter 10 and a slot of width 8 whose half
/// circles are 15 apart.
const W: f64 = 60.0;
const H: f64 = 40.0;
const R: f64 = 5.0;
const HOLE_R: f64 = 5.0;
const SLOT_R: f64 = 4.0;
const SLOT_L: f64 = 15.0;

fn outline_area() -> f64 {
    W * H - (4.0 - PI) * R * R
}

fn slot_area() -> f64 {
    PI * SLOT_R * SLOT_R + 2.0 * SLOT_R * SLOT_L
}

/// The checks every CAD fit with circles must pass: the DXF's area (bulges and
/// circles) is the report's, OpenCASCADE's area of surface.step is the report's and,
/// face by planar face, the input's, and surface.step has the input's circles.
fn check_exact(input: &str, out: &Path, r: &Value) -> (Value, Value) {
    let dxf = common::dxf_check(&out.join("development.dxf"));
    let flat = f64_of(&r["area_flat"]);
    let dxf_area = f64_of(&dxf["total_area"]);
    assert!(rel(dxf_area, flat) <= 1e-12, "{input}: DXF area {dxf_area} vs report {flat}");
    let occ = common::occ_check(&out.join("surface.step"));
    assert!(common::fails(&occ).is_empty(), "{input}: {occ}");
    let a3 = f64_of(&r["area_3d"]);
    let occ_area = f64_of(&occ["total_area"]);
    assert!(rel(a3, occ_area) <= 1e-9, "{input}: report area_3d {a3} vs OpenCASCADE's {occ_area}");
    // the planar faces, as OpenCASCADE reads them, have the input's areas
    let inp = common::occ_check(Path::new(input));
    let (got, want) = (plane_areas(&occ), plane_areas(&inp));
    assert_eq!(got.len(), want.len(), "{input}: planar faces {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(&want) {
        assert!(rel(*g, *w) <= 1e-9, "{input}: planar face area {g} vs the input's {w} ({:.2e})", rel(*g, *w));
    }
    let (gs, ws) = (got.iter().sum::<f64>(), want.iter().sum::<f64>());
    assert!(rel(gs, ws) <= 1e-9, "{input}: planar area {gs} vs {ws}");
    (dxf, occ)
}

#[test]
fn plate_with_round_and_slotted_holes_keeps_its_circles() {
    for name in ["occ_plate_holes", "occ_plate_holes_tilted"] {
        let input = fixture(&format!("step/{name}.step"));
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let r = fit(&input, &out, &[]);
        assert_eq!(r["status"], "ok", "{name}: {}", r["notes"]);
        let (dxf, occ) = check_exact(&input, &out, &r);
        // every circular edge of the input is a circular edge of surface.step: the
        // hole, the slot's two half circles and the four corners, top and bottom
        let inp = common::occ_check(Path::new(&input));
        assert_eq!(inp["circle_edges"], 14, "{name}: {inp}");
        assert_eq!(occ["circle_edges"], inp["circle_edges"], "{name}: {}", occ["edge_types"]);
        // the DXF: the round holes (top and bottom face) are CIRCLEs of radius 5, the
        // slots polylines of two straight and two half-circle spans, the faces'
        // outlines four lines and four quarter circles
        assert_eq!(dxf["n_circles"], 2, "{name}: {}", dxf["entity_counts"]);
        for c in dxf["circles"].as_array().unwrap() {
            // (the turned plate's file has 13 digits: its vertices lie up to 5e-10 off)
            assert!(rel(f64_of(&c["radius"]), HOLE_R) < 1e-9, "{c}");
            assert_eq!(c["hole"], true);
        }
        let pieces = dxf["pieces"].as_array().unwrap();
        let slots: Vec<&Value> = pieces.iter().filter(|p| f64_of(&p["area"]) < 0.0).collect();
        assert_eq!(slots.len(), 2, "{name}: {pieces:?}");
        for s in &slots {
            assert_eq!((s["n_vertices"].as_u64(), s["n_bulges"].as_u64()), (Some(4), Some(2)), "{s}");
            assert!(rel(-f64_of(&s["area"]), slot_area()) < 1e-9, "{s} vs {}", slot_area());
            assert!(rel(f64_of(&s["perimeter"]), 2.0 * PI * SLOT_R + 2.0 * SLOT_L) < 1e-9, "{s}");
        }
        let faces: Vec<&Value> = pieces.iter().filter(|p| p["n_vertices"] == 8).collect();
        assert_eq!(faces.len(), 2, "{name}: {pieces:?}");
        for f in &faces {
            assert_eq!(f["n_bulges"], 4, "{f}");
            assert!(rel(f64_of(&f["area"]), outline_area()) < 1e-9, "{f} vs {}", outline_area());
        }
        // the faces with holes, as the report has them
        let face = outline_area() - PI * HOLE_R * HOLE_R - slot_area();
        let planar: Vec<f64> = r["segments"].as_array().unwrap().iter().filter(|s| s["kind"] == "planar").map(|s| f64_of(&s["area_3d"])).collect();
        assert_eq!(planar.iter().filter(|a| rel(**a, face) < 1e-9).count(), 2, "{name}: {planar:?} vs {face}");
        // the SVG draws the arcs
        let svg = std::fs::read_to_string(out.join("development.svg")).unwrap();
        assert!(svg.matches('A').count() >= 2 * (4 + 2 + 2), "{name}: too few arcs in the SVG");
    }
}

#[test]
fn frustum_caps_are_circles() {
    let input = fixture("step/frustum_mm.step");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let r = fit(&input, &out, &[]);
    let (dxf, occ) = check_exact(&input, &out, &r);
    // the two caps: discs of radius 20 and 26, one CIRCLE each in the DXF; in
    // surface.step every circle of the input is one circular edge, shared by the
    // faces either side of it (the caps and the cylinders, the cylinders and the cone)
    assert_eq!(dxf["n_circles"], 2, "{}", dxf["entity_counts"]);
    let mut radii: Vec<f64> = dxf["circles"].as_array().unwrap().iter().map(|c| f64_of(&c["radius"])).collect();
    radii.sort_by(f64::total_cmp);
    assert!(rel(radii[0], 20.0) < 1e-12 && rel(radii[1], 26.0) < 1e-12, "{radii:?}");
    assert!(dxf["circles"].as_array().unwrap().iter().all(|c| c["hole"] == false));
    let occ_in = common::occ_check(std::path::Path::new(&input));
    assert_eq!(occ["circle_edges"], occ_in["circle_edges"], "{}", occ["edge_types"]);
    assert_eq!(occ["free_edges"], 0, "{}", occ["edge_types"]);
    let caps = plane_areas(&occ);
    assert!(rel(caps[0], PI * 400.0) < 1e-12 && rel(caps[1], PI * 676.0) < 1e-12, "{caps:?}");
}

#[test]
fn sheet_metal_plate_develops_to_its_circles() {
    let input = fixture("step/occ_plate_holes.step");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let r = fit(&input, &out, &["--sheet-metal"]);
    // the neutral plane of a flat plate is the plate's face: outline, hole and slot
    let face = outline_area() - PI * HOLE_R * HOLE_R - slot_area();
    assert!(rel(f64_of(&r["area_flat"]), face) < 1e-12, "{} vs {face}", r["area_flat"]);
    assert!(rel(f64_of(&r["area_3d"]), face) < 1e-12, "{} vs {face}", r["area_3d"]);
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert!(rel(f64_of(&dxf["total_area"]), face) < 1e-12, "{}", dxf["total_area"]);
    assert_eq!(dxf["n_circles"], 1);
    assert_eq!(dxf["n_bulges"], 6);
    let occ = common::occ_check(&out.join("surface.step"));
    assert!(rel(f64_of(&occ["total_area"]), face) < 1e-12, "{}", occ["total_area"]);
    assert_eq!(occ["circle_edges"], 7, "{}", occ["edge_types"]);
}

/// A flat annulus mesh (radii 5 and 15, 128 vertices on each rim: points exactly on
/// the circles, at steps of 2.8°).
fn write_annulus(path: &Path) {
    use std::fmt::Write as _;
    let n = 128;
    let mut s = String::new();
    for r in [5.0, 15.0] {
        for i in 0..n {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let _ = writeln!(s, "v {:e} {:e} 0", r * t.cos(), r * t.sin());
        }
    }
    for i in 0..n {
        let (a, b) = (i + 1, (i + 1) % n + 1);
        let _ = writeln!(s, "f {a} {} {}\nf {a} {} {b}", a + n, b + n, b + n);
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn mesh_polygons_stay_polygons() {
    // a mesh's boundary is its geometry, even where its points lie on a circle
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("annulus.obj");
    write_annulus(&mesh);
    let out = dir.path().join("out");
    let r = fit(mesh.to_str().unwrap(), &out, &[]);
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["n_circles"], 0, "{}", dxf["entity_counts"]);
    assert_eq!(dxf["n_bulges"], 0);
    let n: Vec<u64> = dxf["pieces"].as_array().unwrap().iter().map(|p| p["n_vertices"].as_u64().unwrap()).collect();
    assert_eq!(n, vec![128, 128], "{n:?}");
    // the area is the polygons', as the report says
    let poly = 0.5 * 128.0 * (std::f64::consts::TAU / 128.0).sin() * (225.0 - 25.0);
    assert!(rel(f64_of(&dxf["total_area"]), poly) < 1e-12, "{} vs {poly}", dxf["total_area"]);
    assert!(rel(f64_of(&r["area_flat"]), poly) < 1e-12);
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["circle_edges"], 0, "{}", occ["edge_types"]);
    assert!(!std::fs::read_to_string(out.join("development.svg")).unwrap().contains(" A"));
    // a sampled cylinder's development: polylines only
    let out = dir.path().join("cyl");
    fit(&fixture("made/cylinder.obj"), &out, &[]);
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!((dxf["n_circles"].as_u64(), dxf["n_bulges"].as_u64()), (Some(0), Some(0)), "{}", dxf["entity_counts"]);
}
