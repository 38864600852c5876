//! CAD faces that are ruled developables as stored (degree-(1,k) B-spline surfaces,
//! linear extrusions of B-spline curves) convert as they are: the same patch in
//! surface.step, developed to rounding, never fitted. Fixtures:
//! `fixtures/step/ruled/` (`make_ruled_fixtures.py`, OpenCASCADE) and featuretype's
//! extruded profile face; each is checked against OpenCASCADE's reading of the input.
mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    common::manifest().join("fixtures/step").join(name)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

struct Case {
    name: &'static str,
    /// faces converted as they are
    ruled: usize,
    /// the development is one rectangle (an extrusion along its profile's normal)
    rectangle: Option<f64>,
    /// how far OpenCASCADE's area of the input may be from the faces', `None` where
    /// it is no reference. Its own integration is not exact everywhere: over
    /// featuretype's face 1.35e-6 short of the strip (the profile's arc length × the
    /// height, GCPnts_AbscissaPoint at 1e-12), and over a SURFACE_OF_LINEAR_EXTRUSION
    /// face off by up to 2.5 % (ext_closed_solid: 795.31 or 762.95 at two tolerances
    /// for the strip's 776.2972), where its area of surface.step, the same surface as
    /// a B-spline patch, is the strip's to 1e-11
    input_area: Option<f64>,
    /// the extruded profile's length (OpenCASCADE's GCPnts_AbscissaPoint at 1e-12 on
    /// the input's edge), where known
    profile_length: Option<f64>,
}

const CASES: [Case; 7] = [
    Case { name: "ruled/ext_open_mm.step", ruled: 1, rectangle: Some(30.0), input_area: None, profile_length: Some(55.56613182236559) },
    Case { name: "ruled/ext_slanted_m.step", ruled: 1, rectangle: None, input_area: None, profile_length: None },
    Case { name: "ruled/ext_closed_solid.step", ruled: 1, rectangle: Some(12.0), input_area: None, profile_length: Some(64.69143003560815) },
    Case { name: "ruled/cone_loft.step", ruled: 1, rectangle: None, input_area: Some(1e-9), profile_length: None },
    // the same cone written with its rulings extended: four collinear pole rows
    Case { name: "ruled/cone_loft_extended.step", ruled: 1, rectangle: None, input_area: Some(1e-9), profile_length: None },
    Case { name: "ruled/tangent_patch.step", ruled: 1, rectangle: None, input_area: Some(1e-9), profile_length: None },
    Case { name: "featuretype_bspline_face.step", ruled: 1, rectangle: Some(0.1875), input_area: Some(2e-6), profile_length: Some(45.17683824800619 / 25.4) },
];

/// Runs `torse fit` on the case and checks it against OpenCASCADE: what was
/// converted, the deviation both ways, the areas (surface.step, report, DXF) and the
/// development.
fn check(case: &Case) {
    let name = case.name;
    let input = fixture(name);
    let run = common::fit_cad_ok(&input);
    let (out, r, occ_in, occ) = (&run.out, &run.report, &run.occ_in, &run.occ);
    let segs = r["segments"].as_array().unwrap();
    let kinds = |k: &str| segs.iter().filter(|s| s["kind"] == k).count();
    assert_eq!(kinds("ruled"), case.ruled, "{name}: {}", r["notes"]);
    assert_eq!(kinds("developable"), 0, "{name}: nothing fitted: {}", r["notes"]);
    let diag = num(&r["bbox_diagonal"]);
    assert!(num(&r["max_deviation"]) <= 1e-9 * diag, "{name}: max deviation {}", r["max_deviation"]);
    // OpenCASCADE: the written faces, their types and areas against the input's
    let bsplines: Vec<&Value> = occ["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "BSplineSurface").collect();
    assert_eq!(bsplines.len(), case.ruled, "{name}: {occ}");
    for f in &bsplines {
        assert_eq!(f["u_degree"], 1, "{name}: {f}");
        assert_eq!(f["rational"], false, "{name}: {f}");
        assert!(num(&f["gaussian_curvature_max_abs"]) * diag * diag <= 1e-6, "{name}: K {} on a converted face", f["gaussian_curvature_max_abs"]);
    }
    let (a_in, a_out) = (num(&occ_in["total_area"]), num(&occ["total_area"]));
    if let Some(bound) = case.input_area {
        assert!(rel(a_out, a_in) <= bound, "{name}: surface.step area {a_out} vs the input's {a_in} ({:.2e})", rel(a_out, a_in));
    }
    let (a3, af) = (num(&r["area_3d"]), num(&r["area_flat"]));
    // the strip of an extrusion along its profile's normal: the profile's length
    // (its edge in the input, measured by OpenCASCADE) by the height
    let strip_area = case.rectangle.zip(case.profile_length).map(|(h, len)| h * len);
    if let (Some(strip), 1) = (strip_area, occ["faces"].as_array().unwrap().len()) {
        assert!(rel(a_out, strip) <= 1e-10, "{name}: surface.step area {a_out} vs the strip {strip}");
    }
    if let Some(strip) = strip_area {
        let face = bsplines[0]["area"].as_f64().unwrap();
        assert!(rel(face, strip) <= 1e-9, "{name}: OpenCASCADE's area of the written patch {face} vs the strip {strip}");
    }
    // (a planar face bounded by a curve that is no line or circle, as the closed
    // extrusion's caps: the report measures the polygon through the edge's samples
    // refined on the cubic through them, within 1e-8 of the face's area by
    // construction, where surface.step has the curve itself: 7.6e-8 measured)
    let bound = if name.contains("closed") { 2e-7 } else { 1e-9 };
    assert!(rel(a3, a_out) <= bound, "{name}: report area_3d {a3} vs OpenCASCADE's {a_out} ({:.2e})", rel(a3, a_out));
    // a closed solid stays closed: every edge shared by two faces
    if name.contains("closed") {
        assert_eq!(occ["free_edges"], 0, "{name}: {occ}");
        assert_eq!(occ["shells"], 1, "{name}: {occ}");
    }
    assert!(rel(af, a3) <= 1e-8, "{name}: area_flat {af} vs area_3d {a3} ({:.2e})", rel(af, a3));
    let dev = &r["development"];
    assert!(num(&dev["max_length_error_rel"]) < 1e-9, "{name}: {dev}");
    // the DXF (ezdxf): one closed outline of the pattern's area
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{name}: {dxf}");
    let outlines: Vec<&Value> = dxf["pieces"].as_array().unwrap().iter().filter(|p| p["layer"] == "OUTLINE").collect();
    assert!(outlines.iter().all(|p| p["closed"] == true), "{name}");
    assert!(rel(num(&dxf["total_area"]).abs(), af) <= 1e-9, "{name}: DXF area {} vs report {af}", dxf["total_area"]);
    // an extrusion along its profile's normal unrolls to the profile's length by the height
    if let Some(h) = case.rectangle {
        let target = strip_area.unwrap_or(af);
        let strip = outlines.iter().min_by(|p, q| rel(num(&p["area"]).abs(), target).total_cmp(&rel(num(&q["area"]).abs(), target))).copied().unwrap();
        assert!(rel(num(&strip["area"]).abs(), target) <= 1e-8, "{name}: no piece of the strip's area {target}: {dxf}");
        let (a, p) = (num(&strip["area"]).abs(), num(&strip["perimeter"]));
        let disc = (0.25 * p * p - 4.0 * a).max(0.0).sqrt();
        let short = 0.5 * (0.5 * p - disc);
        assert!(rel(short, h) <= 1e-9, "{name}: strip height {short}, expected {h}");
    }
    // OpenCASCADE's distances both ways, the input's edges included
    let m = common::occ_deviation_dense(Path::new(&input), &out.join("surface.step"));
    let (to, back) = (num(&m["input_to_surface"]["max"]), num(&m["surface_to_input"]["max"]));
    let edges = num(&m["input_to_surface"]["edges_max"]);
    println!(
        "{name}: diagonal {diag:.4}, input→output {to:.2e}, output→input {back:.2e}, edges {edges:.2e}, free edges {} (input {})",
        occ["free_edges"], occ_in["free_edges"]
    );
    for (what, d) in [("input to output", to), ("output to input", back), ("input edges to output", edges)] {
        assert!(d <= 1e-7 * diag, "{name}: {what} {d:e} (diagonal {diag})");
    }
}

#[test]
fn ruled_developable_cad_faces_convert_as_they_are() {
    for case in &CASES {
        check(case);
    }
}

#[test]
fn a_twisted_ruled_face_is_not_converted_as_developable() {
    // ruled (degree 1 across) but its tangent planes turn along the rulings: the
    // conversion says so, and the fit that follows cannot pass it off as developable
    let input = fixture("ruled/twisted_ruled.step");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    let r = common::report_of(&out);
    assert_eq!(r["status"], "not developable");
    assert!(r["segments"].as_array().unwrap().iter().all(|s| s["kind"] != "ruled"));
    let notes = r["notes"].to_string();
    assert!(notes.contains("not developable as stored"), "{notes}");
}

#[test]
fn a_thin_twisted_wall_bent_along_its_length_is_cut_into_planar_strips() {
    // a cut wall 1.2 mm high along a bulging cubic 60 mm long (normal curvature about
    // 1/75 mm⁻¹ along it), its top edge leaning from +0.15 to −0.15 mm: no one
    // developable fits it, and strips cut by its twist alone are still bent. A plane
    // over a strip of length L lies κL²/8 from it, so at the tolerance T the wall
    // needs at least 60 / √(8·75·T) strips (22 at T = 0.012 mm)
    let input = fixture("ruled/twisted_wall.step");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{stderr}");
    let r = common::report_of(&out);
    assert_eq!(r["status"], "ok", "{}", r["notes"]);
    let tol = r["tolerance"].as_f64().unwrap();
    let segs = r["segments"].as_array().unwrap();
    let need = (60.0 / (8.0 * 75.0 * tol).sqrt()).floor() as usize;
    assert!(segs.len() >= need, "{} strips, {need} needed at least", segs.len());
    assert!(segs.iter().all(|s| s["kind"] == "planar" && s["max_deviation"].as_f64().unwrap() <= tol), "{segs:?}");
    // OpenCASCADE: within the tolerance both ways, area kept
    let d = common::occ_deviation(&input, &out.join("surface.step"));
    let (to, back) = (d["input_to_surface"]["max"].as_f64().unwrap(), d["surface_to_input"]["max"].as_f64().unwrap());
    assert!(to <= tol && back <= tol, "{to} and {back} against {tol}");
    let occ = common::occ_check(&out.join("surface.step"));
    let occ_in = common::occ_check(&input);
    let (a_in, a3, af) = (occ_in["total_area"].as_f64().unwrap(), r["area_3d"].as_f64().unwrap(), r["area_flat"].as_f64().unwrap());
    assert!((a3 - occ["total_area"].as_f64().unwrap()).abs() <= 1e-6 * a3, "{a3} vs {}", occ["total_area"]);
    assert!((a3 - af).abs() <= 1e-9 * a3, "{af} vs {a3}");
    assert!((a3 - a_in).abs() <= 1e-3 * a_in, "{a3} vs the input's {a_in}");
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["pieces"].as_array().unwrap().len(), segs.len(), "one flat piece a strip");
}
