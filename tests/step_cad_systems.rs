//! STEP files as other CAD systems write them (fixtures made by
//! `scripts/make_step_cad_fixtures.py`): solids referenced by shape aspects and
//! validation properties, cone apexes and frusta. Reference areas are OpenCASCADE's
//! reading of the same input (`scripts/occ_check.py`).
mod common;
use common::{occ_check, report_of, torse};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/step").join(name)
}

fn fit(name: &str, dir: &Path) -> (i32, String, Value) {
    let input = fixture(name);
    let (code, _out, err) = torse(&["fit", input.to_str().unwrap(), "-o", dir.to_str().unwrap()]);
    assert!(code == 0 || code == 1, "{name}: exit {code}: {err}");
    assert!(dir.join("report.json").exists(), "{name}: no report.json (exit {code}: {err})");
    assert!(dir.join("report.html").exists(), "{name}: no report.html (exit {code}: {err})");
    (code, err, report_of(dir))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A part of two solids with validation properties on the part and on each solid
/// (shape aspects holding the solids again): each solid is read once, one segment
/// per face, the area is OpenCASCADE's, and every surface-area property matches.
#[test]
fn shape_aspects_do_not_add_solid_occurrences() {
    let occ = occ_check(&fixture("vp_parts.step"));
    let occ_faces = occ["faces"].as_array().unwrap().len();
    let occ_area = occ["total_area"].as_f64().unwrap();
    assert_eq!(occ_faces, 20);
    // vp_aspect_related.step: the same solids, with the aspect representations also tied
    // to the part's representation (OpenCASCADE's reader then transfers both solids a
    // second time, so its own reading of that file is not the reference)
    for (name, faces, area) in [("vp_parts.step", occ_faces, occ_area), ("vp_aspect_related.step", occ_faces, occ_area)] {
        let dir = tempfile::tempdir().unwrap();
        let (code, err, r) = fit(name, dir.path());
        assert_eq!(code, 0, "{name}: {err}");
        let segs = r["segments"].as_array().unwrap();
        assert_eq!(segs.len(), faces, "{name}: one segment per face");
        let a = r["area_3d"].as_f64().unwrap();
        assert!(rel(a, area) < 1e-9, "{name}: area {a} against OpenCASCADE's {area}");
        check_validation(name, &r, 3);
    }
}

/// The same part placed twice by an assembly: two occurrences of each solid (as
/// OpenCASCADE reads it), not one more per shape aspect.
#[test]
fn assembly_places_each_solid_once_per_occurrence() {
    let occ = occ_check(&fixture("vp_assembly.step"));
    let occ_faces = occ["faces"].as_array().unwrap().len();
    let occ_area = occ["total_area"].as_f64().unwrap();
    assert_eq!(occ_faces, 40);
    let dir = tempfile::tempdir().unwrap();
    let (code, err, r) = fit("vp_assembly.step", dir.path());
    assert_eq!(code, 0, "{err}");
    assert_eq!(r["segments"].as_array().unwrap().len(), occ_faces);
    let a = r["area_3d"].as_f64().unwrap();
    assert!(rel(a, occ_area) < 1e-9, "area {a} against OpenCASCADE's {occ_area}");
    check_validation("vp_assembly.step", &r, 3);
}

/// Every surface-area property has torse's figure beside it, equal to 1e-9; volume
/// and centroid are reported with the file's values.
fn check_validation(name: &str, r: &Value, areas: usize) {
    let v = r["validation"].as_array().unwrap_or_else(|| panic!("{name}: no validation in report.json"));
    let area_checks: Vec<&Value> = v.iter().filter(|c| c["kind"] == "surface area").collect();
    assert_eq!(area_checks.len(), areas, "{name}: {v:?}");
    for c in area_checks {
        let file = c["file_value"][0].as_f64().unwrap();
        let ours = c["torse_value"][0].as_f64().unwrap_or_else(|| panic!("{name}: no torse figure in {c}"));
        assert!(rel(ours, file) < 1e-9, "{name}: {c}");
        assert!(c["relative_difference"].as_f64().unwrap() < 1e-9);
    }
    assert_eq!(v.iter().filter(|c| c["kind"] == "volume").count(), areas);
    let centroids: Vec<&Value> = v.iter().filter(|c| c["kind"] == "centroid").collect();
    assert_eq!(centroids.len(), areas);
    // the cube's centroid (100..110 × 0..10 × 0..10), in the part's coordinates
    assert!(centroids.iter().any(|c| c["file_value"] == serde_json::json!([105.0, 5.0, 5.0])), "{name}: {centroids:?}");
}

/// `inspect` lists the properties and the solids once.
#[test]
fn inspect_lists_validation_properties() {
    let input = fixture("vp_parts.step");
    let (code, out, err) = torse(&["inspect", "--json", input.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let j: Value = serde_json::from_str(&out).unwrap();
    // one part per solid, the faces under their solid
    let parts = j["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 2);
    assert_eq!(parts.iter().map(|p| p["faces"].as_array().unwrap().len()).sum::<usize>(), 20);
    let v = j["validation"].as_array().unwrap();
    assert_eq!(v.len(), 9);
    let part_area = v.iter().find(|p| p["kind"] == "surface area" && p["solids"] == serde_json::json!([0, 1])).unwrap();
    let occ = occ_check(&input);
    assert!(rel(part_area["value"][0].as_f64().unwrap(), occ["total_area"].as_f64().unwrap()) < 1e-9);
}

/// Circular cones whose apex lies on their boundary (OpenCASCADE's pointed cone, a
/// drill point's 118° tip, and a rational B-spline half-cone whose apex is a row of
/// equal poles, as CATIA V4 writes cones) are converted as they are: CONICAL_SURFACE
/// faces with OpenCASCADE's areas of the input to rounding, closed shells, and sectors
/// in the pattern whose area (ezdxf) is the faces'. (Fitted, such a cone's apex, its
/// curve of regression, landed within the tolerance of the trim on either side, and
/// each was refused for a fold.)
#[test]
fn circular_cones_with_their_apex_on_the_face_convert_exactly() {
    for name in ["occ_pointed_cone.step", "drill_point.step", "ruled_halfcone.step"] {
        let dir = tempfile::tempdir().unwrap();
        let (code, err, r) = fit(name, dir.path());
        assert_eq!(code, 0, "{name}: {err}");
        assert_eq!(r["status"], "ok", "{name}");
        let segs = r["segments"].as_array().unwrap();
        assert!(segs.iter().any(|s| s["kind"] == "cone"), "{name}: {segs:?}");
        let diag = r["bbox_diagonal"].as_f64().unwrap();
        assert!(r["max_deviation"].as_f64().unwrap() <= 1e-9 * diag, "{name}: {}", r["max_deviation"]);
        let occ_in = occ_check(&fixture(name));
        let occ_out = occ_check(&dir.path().join("surface.step"));
        assert!(common::fails(&occ_out).is_empty(), "{name}: {occ_out}");
        // each face the input's, by area (the B-spline half-cone comes out a cone)
        let typed = |o: &Value| {
            let mut v: Vec<(String, f64)> =
                o["faces"].as_array().unwrap().iter().map(|f| (f["type"].as_str().unwrap().to_string(), f["area"].as_f64().unwrap())).collect();
            v.sort_by(|a, b| a.1.total_cmp(&b.1));
            v
        };
        let (fi, fo) = (typed(&occ_in), typed(&occ_out));
        assert_eq!(fi.len(), fo.len(), "{name}: {fo:?}");
        for (a, b) in fi.iter().zip(&fo) {
            assert!(a.0 == b.0 || (a.0 == "BSplineSurface" && b.0 == "Cone"), "{name}: {fi:?} -> {fo:?}");
            assert!(rel(b.1, a.1) < 1e-9, "{name}: {} face {} against the input's {}", a.0, b.1, a.1);
        }
        assert!(fo.iter().any(|f| f.0 == "Cone"), "{name}: {fo:?}");
        assert_eq!(occ_out["free_edges"], 0, "{name}: {occ_out}");
        let dxf = common::dxf_check(&dir.path().join("development.dxf"));
        let flat = dxf["total_area"].as_f64().unwrap().abs();
        assert!(rel(flat, occ_out["total_area"].as_f64().unwrap()) < 1e-9, "{name}: DXF area {flat} vs {}", occ_out["total_area"]);
        assert!(dxf["n_bulges"].as_f64().unwrap() + dxf["n_circles"].as_f64().unwrap() > 0.0, "{name}: the sector's arc is an arc");
    }
}

/// A 45° frustum r 20 → 26 between two cylinders, in millimetres and in metres:
/// converted, with the same figures in both units (× 1000, × 10⁶).
#[test]
fn frustum_converts_in_mm_and_m() {
    let mut areas = Vec::new();
    for name in ["frustum_mm.step", "frustum_m.step"] {
        let dir = tempfile::tempdir().unwrap();
        let (code, err, r) = fit(name, dir.path());
        assert_eq!(code, 0, "{name}: {err}");
        assert!(r["segments"].as_array().unwrap().iter().all(|s| s["refusal"].is_null()), "{name}");
        let occ_in = occ_check(&fixture(name));
        let occ_out = occ_check(&dir.path().join("surface.step"));
        assert!(common::fails(&occ_out).is_empty(), "{name}: {occ_out}");
        let a = r["area_3d"].as_f64().unwrap();
        assert!(rel(a, occ_out["total_area"].as_f64().unwrap()) < 1e-12, "{name}");
        // every face is the input's: the discs keep their circles, the cylinders and
        // the cone are converted as they are (they were fitted: 1.5e-5 off in mm)
        let planes = |o: &Value| {
            let mut a: Vec<f64> = o["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "Plane").map(|f| f["area"].as_f64().unwrap()).collect();
            a.sort_by(f64::total_cmp);
            a
        };
        let (pin, pout) = (planes(&occ_in), planes(&occ_out));
        assert_eq!(pin.len(), 2, "{name}: {occ_in}");
        assert_eq!(pin.len(), pout.len(), "{name}: {pout:?}");
        for (i, o) in pin.iter().zip(&pout) {
            assert!(rel(*o, *i) < 1e-12, "{name}: planar face {o} against the input's {i}");
        }
        assert_eq!(occ_out["circle_edges"], 4, "{name}: {}", occ_out["edge_types"]);
        assert_eq!(occ_out["free_edges"], 0, "{name}: a closed shell");
        let types = |o: &Value| {
            let mut t: Vec<String> = o["faces"].as_array().unwrap().iter().map(|f| f["type"].as_str().unwrap().to_string()).collect();
            t.sort();
            t
        };
        assert_eq!(types(&occ_out), types(&occ_in), "{name}");
        let a_in = occ_in["total_area"].as_f64().unwrap();
        assert!(rel(a, a_in) < 1e-12, "{name}: area {a} against the input's {a_in}");
        areas.push(a);
    }
    assert!(rel(areas[1] * 1e6, areas[0]) < 1e-12, "{areas:?}");
}

/// A refusal names the faces that cannot be developable (spheres, tori) first, by
/// type and entity id, in the message and as the first note of report.json.
#[test]
fn refusal_names_spheres_and_tori_first() {
    for (name, what) in [("occ_hemisphere.step", "#17 sphere r 5"), ("pipe-with-bend.step", " torus R ")] {
        let dir = tempfile::tempdir().unwrap();
        let (code, err, r) = fit(name, dir.path());
        assert_eq!(code, 1, "{name}");
        assert_eq!(r["status"], "not developable", "{name}");
        let first = r["notes"][0].as_str().unwrap();
        assert!(first.contains("never developable") && first.contains(what), "{name}: {first}");
        let at = err.find(" at ").unwrap_or_else(|| panic!("{name}: {err}"));
        assert!(err[at..].starts_with(" at ") && err[at + 4..].contains("never developable"), "{name}: {err}");
        assert!(err.find("never developable").unwrap() < err.find("worst segment").unwrap(), "{name}: {err}");
    }
}

/// `--sheet-metal` reports true figures: `max_deviation` (the neutral surface against
/// the exact K·T offset of the inner skin, at the input's samples) and `area_3d` (the
/// neutral surface written, as OpenCASCADE measures surface.step).
#[test]
fn sheet_metal_reports_deviation_and_area() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("occ_l_bracket.step");
    let (code, _out, err) = torse(&["fit", input.to_str().unwrap(), "--sheet-metal", "-o", dir.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let r = report_of(dir.path());
    let dev = r["max_deviation"].as_f64().unwrap_or_else(|| panic!("max_deviation: {}", r["max_deviation"]));
    // planes and cylinders offset exactly: the deviation is rounding of the samples
    assert!(dev < 1e-9, "{dev}");
    let solids = r["sheet_metal"]["solids"].as_array().unwrap();
    let worst = solids.iter().map(|s| s["neutral_offset_error"].as_f64().unwrap()).fold(0.0, f64::max);
    assert_eq!(dev, worst);
    let a = r["area_3d"].as_f64().unwrap_or_else(|| panic!("area_3d: {}", r["area_3d"]));
    let occ = occ_check(&dir.path().join("surface.step"));
    let occ_area = occ["total_area"].as_f64().unwrap();
    // (the flats' hole is its circle in both: the same area to rounding)
    assert!(rel(a, occ_area) < 1e-9, "area_3d {a}, OpenCASCADE's of surface.step {occ_area}");
}
