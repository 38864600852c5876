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
    assert_eq!(j["parts"].as_array().unwrap().len(), 20);
    let v = j["validation"].as_array().unwrap();
    assert_eq!(v.len(), 9);
    let part_area = v.iter().find(|p| p["kind"] == "surface area" && p["solids"] == serde_json::json!([0, 1])).unwrap();
    let occ = occ_check(&input);
    assert!(rel(part_area["value"][0].as_f64().unwrap(), occ["total_area"].as_f64().unwrap()) < 1e-9);
}
