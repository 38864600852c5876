//! `--units` (the unit of input that has none) and `--output-units` (the unit of
//! the results): the report, the DXF header, the STEP unit as OpenCASCADE reads it,
//! and the areas, all in the unit asked for; contradictions refused before any work.
mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(rel)
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

/// Runs `torse fit INPUT -o DIR ARGS…` and returns the exit code, stderr and the report.
fn fit(input: &Path, args: &[&str]) -> (i32, String, Option<Value>, tempfile::TempDir) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let mut all = vec!["fit", "--quiet", input.to_str().expect("path"), "-o", out.to_str().expect("path")];
    all.extend_from_slice(args);
    let (code, _, err) = common::torse(&all);
    let report = std::fs::read(out.join("report.json")).ok().map(|b| serde_json::from_slice(&b).expect("report.json parses"));
    (code, err, report, dir)
}

/// The box of fixtures/made/classes/box_unit.obj is 1 × 2 × 0.5: area 7 in its own numbers.
const BOX_AREA: f64 = 7.0;

#[test]
fn a_unitless_mesh_takes_the_declared_unit_and_converts_exactly() {
    let input = fixture("made/classes/box_unit.obj");
    // (unit, DXF $INSUNITS, millimetres per unit)
    for (unit, insunits, mm) in [("mm", 4, 1.0), ("cm", 5, 10.0), ("m", 6, 1000.0), ("in", 1, 25.4), ("ft", 2, 304.8)] {
        let (code, err, r, dir) = fit(&input, &["--units", unit]);
        assert_eq!(code, 0, "--units {unit}: {err}");
        let r = r.expect("report");
        assert_eq!(r["units"], unit);
        assert!((num(&r, "area_3d") - BOX_AREA).abs() <= 1e-9 * BOX_AREA, "{unit}: {}", r["area_3d"]);
        let out = dir.path().join("out");
        let dxf = common::dxf_check(&out.join("development.dxf"));
        assert_eq!(dxf["insunits"], insunits, "{unit}: {dxf}");
        // OpenCASCADE reads the STEP in the unit it declares
        let occ = common::occ_check(&out.join("surface.step"));
        assert_eq!(occ["unit"], unit, "{occ}");
        assert!((occ["unit_in_mm"].as_f64().expect("unit_in_mm") - mm).abs() <= 1e-12 * mm);
        let a = num(&occ, "total_area");
        assert!((a - BOX_AREA).abs() <= 1e-9 * BOX_AREA, "{unit}: OpenCASCADE's area {a}");
    }
    // declared inches, results in millimetres: every length × 25.4
    let (code, err, r, dir) = fit(&input, &["--units", "in", "--output-units", "mm"]);
    assert_eq!(code, 0, "{err}");
    let r = r.expect("report");
    assert_eq!(r["units"], "mm");
    let mm2 = BOX_AREA * 25.4 * 25.4;
    assert!((num(&r, "area_3d") - mm2).abs() <= 1e-9 * mm2, "{}", r["area_3d"]);
    assert!((num(&r, "area_flat") - mm2).abs() <= 1e-9 * mm2, "{}", r["area_flat"]);
    // the default tolerance scales with the model (2e-4 of its diagonal)
    let (_, _, r_in, _d) = fit(&input, &["--units", "in"]);
    let r_in = r_in.expect("report");
    for key in ["bbox_diagonal", "tolerance"] {
        let want = num(&r_in, key) * 25.4;
        assert!((num(&r, key) - want).abs() <= 1e-9 * want, "{key}: {} vs {want}", r[key]);
    }
    let dxf = common::dxf_check(&dir.path().join("out").join("development.dxf"));
    assert_eq!(dxf["insunits"], 4);
    assert!((num(&dxf, "total_area").abs() - mm2).abs() <= 1e-9 * mm2, "{dxf}");
}

#[test]
fn a_step_model_is_converted_as_it_is_read() {
    // an inch part (SolidWorks), results asked in millimetres and in feet
    let input = fixture("step/base_interface_AP203.STEP");
    let occ_in = common::occ_check(&input);
    assert_eq!(occ_in["unit"], "in");
    let in2 = num(&occ_in, "total_area");
    for (unit, per_in) in [("mm", 25.4), ("ft", 1.0 / 12.0)] {
        let (code, err, r, dir) = fit(&input, &["--output-units", unit]);
        assert_eq!(code, 0, "{unit}: {err}");
        let r = r.expect("report");
        assert_eq!(r["units"], unit);
        let want = in2 * per_in * per_in;
        // exact faces: the areas agree to rounding whatever the unit
        assert!((num(&r, "area_3d") - want).abs() <= 1e-9 * want, "{unit}: {} vs {want}", r["area_3d"]);
        let occ = common::occ_check(&dir.path().join("out").join("surface.step"));
        assert_eq!(occ["unit"], unit);
        assert!((num(&occ, "total_area") - want).abs() <= 1e-9 * want, "{unit}: {occ}");
        // the tolerance follows the unit (2e-4 of the diagonal in either)
        assert!((num(&r, "tolerance") / num(&r, "bbox_diagonal") - 2e-4).abs() < 1e-12);
    }
}

#[test]
fn contradicting_or_impossible_units_are_refused_before_any_work() {
    // a STEP file declares its unit: --units may not contradict it
    let (code, err, r, _d) = fit(&fixture("step/base_interface_AP203.STEP"), &["--units", "mm"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("declares its length unit (in)") && err.contains("--output-units"), "{err}");
    assert!(r.is_none(), "nothing is written");
    // converting a unitless mesh needs its unit first
    let (code, err, r, _d) = fit(&fixture("made/classes/box_unit.obj"), &["--output-units", "mm"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--units"), "{err}");
    assert!(r.is_none());
    // a unit that is none
    let (code, err, _, _d) = fit(&fixture("made/classes/box_unit.obj"), &["--units", "furlong"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("mm, cm, m, in or ft"), "{err}");
    // glTF is in metres by its specification; --units reads its numbers otherwise, with a note
    let (code, err, r, _d) = fit(&fixture("made/classes/box_trs.gltf"), &["--units", "mm"]);
    assert_eq!(code, 0, "{err}");
    let r = r.expect("report");
    assert_eq!(r["units"], "mm");
    assert!(r["notes"].as_array().expect("notes").iter().any(|n| n.as_str().is_some_and(|n| n.contains("read as mm"))), "{}", r["notes"]);
}
