//! `torse fit` end to end on fixtures: outputs, honest deviations, refusals, and
//! OpenCASCADE reading every output STEP.
mod common;
use serde_json::Value;
use std::path::Path;

fn fixture(rel: &str) -> String {
    common::manifest().join("fixtures").join(rel).to_string_lossy().into_owned()
}

fn report(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("report.json")).expect("report.json")).expect("json")
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

/// Fits a fixture, checks the common contract, returns the report and the OCC view.
fn fit_ok(rel: &str, extra: &[&str]) -> (Value, Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture(rel);
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = common::torse(&args);
    assert_eq!(code, 0, "{rel}: {stderr}");
    assert!(stdout.contains("max deviation"), "{stdout}");
    for f in ["surface.step", "surface.glb", "surface.obj", "development.dxf", "development.svg", "report.json"] {
        assert!(out.join(f).exists(), "{rel}: {f} missing: {:?}", files(&out));
    }
    assert!(files(&out).iter().all(|f| !f.contains(".tmp")), "temporary files left: {:?}", files(&out));
    let r = report(&out);
    for key in ["units", "bbox_diagonal", "max_deviation", "rms_deviation", "area_3d", "area_flat", "segments"] {
        assert!(!r[key].is_null(), "{rel}: report lacks {key}");
    }
    assert_eq!(r["status"], "ok");
    assert!(r["max_deviation"].as_f64().unwrap() <= r["tolerance"].as_f64().unwrap());
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{rel}: {occ}");
    assert!(common::fails(&occ).is_empty(), "{rel}: {occ}");
    // the development: ezdxf reads it, closed outlines on OUTLINE, its area is the report's
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{rel}: {dxf}");
    assert!(dxf["layers"].as_array().unwrap().iter().any(|l| l == "OUTLINE"));
    assert!(dxf["pieces"].as_array().unwrap().iter().all(|p| p["closed"] == true));
    let flat = r["area_flat"].as_f64().unwrap();
    let dxf_area = dxf["total_area"].as_f64().unwrap().abs();
    assert!((dxf_area - flat).abs() <= 1e-9 * flat, "{rel}: DXF area {dxf_area} vs report {flat}");
    // isometry of the development against the fitted surface
    let dev = &r["development"];
    assert!(dev["max_length_error_rel"].as_f64().unwrap() < 1e-9, "{rel}: {dev}");
    assert!(dev["area_error_rel"].as_f64().unwrap() < 1e-9, "{rel}: {dev}");
    (r, occ)
}

#[test]
fn cylinder_fits_within_tolerance_and_reads_back_in_opencascade() {
    let (r, occ) = fit_ok("made/cylinder.obj", &["--tolerance", "0.01"]);
    assert!(r["max_deviation"].as_f64().unwrap() <= 0.01);
    let faces = occ["faces"].as_array().unwrap();
    assert_eq!(faces.len(), r["segments"].as_array().unwrap().len());
    assert!(faces.iter().all(|f| f["type"] == "BSplineSurface"));
    // the exact cylinder's area is 2π·20·(150/360)·80; the face is trimmed to the mesh's extent
    let area = occ["total_area"].as_f64().unwrap();
    let exact = 2.0 * std::f64::consts::PI * 20.0 * 150.0 / 360.0 * 80.0;
    assert!((area - exact).abs() < 2e-3 * exact, "area {area} vs {exact}");
    // the flat pattern of a cylinder is a rectangle 2πr·θ by h
    let flat = r["area_flat"].as_f64().unwrap();
    assert!((flat - exact).abs() < 2e-3 * exact, "flat area {flat} vs {exact}");
}

#[test]
fn helix_tangent_surface_fits() {
    let (r, _) = fit_ok("made/helix_tangent.obj", &[]);
    assert!(r["max_deviation"].as_f64().unwrap() < 2e-4 * r["bbox_diagonal"].as_f64().unwrap() + 1e-12);
}

#[test]
fn hyperbolic_paraboloid_is_refused_without_surface_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture("made/hypar.obj");
    let (code, _, stderr) = common::torse(&["fit", &inp, "-o", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(stderr.contains("not developable within"), "{stderr}");
    assert!(!out.join("surface.step").exists() && !out.join("surface.glb").exists());
    let r = report(&out);
    assert_eq!(r["status"], "not developable");
    assert!(r["max_deviation"].as_f64().unwrap() > r["tolerance"].as_f64().unwrap() || r["segments"].as_array().unwrap().is_empty());
}

#[test]
fn bad_inputs_exit_nonzero_name_the_file_and_leave_no_files() {
    let bad = common::manifest().join("fixtures/bad");
    let mut n = 0;
    let mut paths: Vec<std::path::PathBuf> = std::fs::read_dir(&bad).unwrap().map(|e| e.unwrap().path()).collect();
    for s in ["truncated.step", "dangling_reference.step", "reference_cycle.step"] {
        paths.push(common::manifest().join("fixtures/step").join(s));
    }
    for p in paths {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if !(name.ends_with(".obj") || name.ends_with(".gltf") || name.ends_with(".glb") || name.ends_with(".step") || name.ends_with(".stp")) {
            continue;
        }
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (code, _, stderr) = common::torse(&["fit", p.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_ne!(code, 0, "{name} was accepted");
        assert!(code != 101, "{name}: panic\n{stderr}");
        assert!(stderr.contains(&name), "{name}: message does not name the file: {stderr}");
        assert!(files(&out).is_empty(), "{name}: left files {:?}", files(&out));
        n += 1;
    }
    assert!(n >= 20, "only {n} bad fixtures found");
}
