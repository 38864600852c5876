//! `torse demo` end to end: the exact STEP it writes is read back by OpenCASCADE
//! with the same surface (one B-spline face, degree (1, k), the same poles) and the
//! area torse computes by quadrature; the fit of the duct's mesh writes the whole
//! output set, and its figures agree with the exact duct and with the outside readers.
mod common;
use torse::demo::{duct_patch, DuctSpec};

#[test]
fn demo_step_reads_back_in_opencascade_with_the_same_surface() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let (code, stdout, stderr) = common::torse(&["demo", "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("duct_exact.step"), "{stdout}");
    let report = common::occ_check(&out.join("duct_exact.step"));
    assert_eq!(report["ok"], true, "{report}");
    assert!(common::fails(&report).is_empty(), "{report}");
    let faces = report["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 1);
    let f = &faces[0];
    assert_eq!(f["type"], "BSplineSurface");
    let (_, patch) = duct_patch(&DuctSpec::default()).unwrap();
    let degs = [f["u_degree"].as_u64().unwrap(), f["v_degree"].as_u64().unwrap()];
    assert!(degs == [1, patch.degree as u64] || degs == [patch.degree as u64, 1], "{degs:?}");
    // same poles (as a set; OpenCASCADE may order u/v either way)
    let poles: Vec<[f64; 3]> = f["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let v: Vec<f64> = p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(poles.len(), 2 * patch.poles_a.len());
    for q in patch.poles_a.iter().chain(&patch.poles_b) {
        let d = poles.iter().map(|p| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()).fold(f64::INFINITY, f64::min);
        assert!(d < 1e-12 * patch.size(), "pole {q:?} missing ({d})");
    }
    // area: OpenCASCADE against torse's adaptive quadrature
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let ours = summary["area"].as_f64().unwrap();
    let occ = f["area"].as_f64().unwrap();
    assert!((ours - occ).abs() <= 1e-9 * ours, "area {ours} vs OpenCASCADE {occ}");
    assert!(summary["max_exactness_residual"].as_f64().unwrap() < 1e-12 * patch.size());
    // the patch is developable: OpenCASCADE's own Gaussian curvature is zero
    assert!(f["gaussian_curvature_max_abs"].as_f64().unwrap() < 1e-12);

    // the main job on the duct's mesh: the whole set, one piece, its area the exact one's
    for f in ["duct.obj", "surface.step", "surface.glb", "surface.obj", "development.dxf", "development.svg", "report.json", "report.html", "summary.json"] {
        assert!(out.join(f).is_file(), "{f} missing: {stdout}");
    }
    let r = common::report_of(&out);
    assert_eq!(r["status"], "ok", "{r}");
    assert_eq!(r["units"], "mm");
    let (tol, dev) = (r["tolerance"].as_f64().unwrap(), r["max_deviation"].as_f64().unwrap());
    assert!(dev <= tol, "{dev} > {tol}");
    // the mesh's chords cut the cone by < 3e-3 mm over a 60 mm long piece: the fitted
    // area is the exact one's to the chords' relative sagitta
    let a3 = r["area_3d"].as_f64().unwrap();
    assert!((a3 - ours).abs() <= 2e-4 * ours, "fitted area {a3} vs exact {ours}");
    let flat = r["area_flat"].as_f64().unwrap();
    // (area_3d integrates the surface over the mesh's triangles, area_flat develops
    // the trim: the two regions differ along the boundary by the trim's chords)
    assert!((flat - a3).abs() <= 1e-6 * a3, "flat area {flat} vs {a3}");
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["pieces"].as_array().unwrap().len(), 1, "{dxf}");
    let ezdxf = dxf["total_area"].as_f64().unwrap().abs();
    assert!((ezdxf - flat).abs() <= 1e-6 * flat, "ezdxf {ezdxf} vs {flat}");
    let occ = common::occ_check(&out.join("surface.step"));
    assert!(common::fails(&occ).is_empty(), "{occ}");
    let occ_area = occ["total_area"].as_f64().unwrap();
    assert!((occ_area - a3).abs() <= 1e-6 * a3, "OpenCASCADE {occ_area} vs {a3}");
    assert_eq!(summary["fit"]["status"], "ok");
    assert_eq!(summary["fit"]["area_flat"].as_f64().unwrap(), flat);
    // the pattern as a browser draws it (the picture in the README's quick start is
    // this screenshot): an image with the piece filled and outlined
    let view = out.join("view.html");
    std::fs::write(&view, "<!doctype html><html><body style=\"margin:10px;background:#fff\"><img src=\"development.svg\" style=\"width:880px\"></body></html>")
        .unwrap();
    let png = out.join("pattern.png");
    let shot = std::process::Command::new("bash")
        .arg(common::manifest().join("scripts/browser.sh"))
        .args(["screenshot", view.to_str().unwrap(), png.to_str().unwrap(), "900,620"])
        .output()
        .expect("scripts/browser.sh");
    assert!(shot.status.success() && png.is_file(), "{}", String::from_utf8_lossy(&shot.stderr));
    let (code, measured) = common::run_script("png_stats.py", &[&png]);
    assert_eq!(code, 0, "{measured}");
    // the sector's fill covers a good part of the picture, in more than two colours
    assert!(measured["drawn_fraction"].as_f64().unwrap() > 0.15, "{measured}");
    assert!(measured["colours"].as_u64().unwrap() > 2, "{measured}");
    let keep = common::manifest().join("target/report-screenshots");
    std::fs::create_dir_all(&keep).unwrap();
    std::fs::copy(&png, keep.join("demo-pattern.png")).unwrap();
}
