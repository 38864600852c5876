//! `torse cones` end to end: a conical transition duct (ellipse at z = 0 to a shifted
//! circle at z = 100) through the CLI, with OpenCASCADE and ezdxf reading the output;
//! and the rational STEP face on its own.
mod common;
use common::{dxf_check, fails, occ_check, torse};
use serde_json::Value;
use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::fmt::Write as _;
use std::path::Path;
use torse::io::step_out::{write_step, StepFace};
use torse::mesh::LengthUnit;

/// The duct: ellipse (semi-axes 60, 40) at z = 0, circle of radius 30 centred at
/// (15, 10) at z = 100, joined by straight lines at equal parameter; 64 × 20 quads,
/// two triangles each.
fn write_duct(path: &Path) {
    let (n, m) = (64usize, 20usize);
    let mut s = String::from("# conical transition duct\n");
    for j in 0..=m {
        let z = j as f64 / m as f64;
        for i in 0..n {
            let a = 2.0 * PI * i as f64 / n as f64;
            let (x0, y0) = (60.0 * a.cos(), 40.0 * a.sin());
            let (x1, y1) = (15.0 + 30.0 * a.cos(), 10.0 + 30.0 * a.sin());
            let _ = writeln!(s, "v {} {} {}", (1.0 - z) * x0 + z * x1, (1.0 - z) * y0 + z * y1, 100.0 * z);
        }
    }
    for j in 0..m {
        for i in 0..n {
            let v = |i: usize, j: usize| j * n + i % n + 1;
            let _ = writeln!(s, "f {} {} {}", v(i, j), v(i + 1, j), v(i + 1, j + 1));
            let _ = writeln!(s, "f {} {} {}", v(i, j), v(i + 1, j + 1), v(i, j + 1));
        }
    }
    std::fs::write(path, s).unwrap();
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn rational_quarter_cone_reads_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("quarter.step");
    let (r0, r1, h) = (2.0, 1.0, 3.0);
    let arc = |r: f64, z: f64| vec![[r, 0.0, z], [r, r, z], [0.0, r, z]];
    let face = StepFace::RationalRuled {
        degree: 2,
        knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        weights: vec![1.0, FRAC_1_SQRT_2, 1.0],
        poles_a: arc(r0, 0.0),
        poles_b: arc(r1, h),
        name: "quarter cone".into(),
    };
    write_step(&path, &[face], LengthUnit::Millimetre).unwrap();
    let occ = occ_check(&path);
    assert!(fails(&occ).is_empty(), "{occ:#}");
    assert_eq!(occ["ok"], true, "{occ:#}");
    let faces = occ["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 1);
    assert_eq!(faces[0]["type"], "BSplineSurface");
    assert_eq!(faces[0]["rational"], true);
    let slant = ((r0 - r1) * (r0 - r1) + h * h).sqrt();
    let exact = PI * (r0 + r1) * slant / 4.0;
    let area = faces[0]["area"].as_f64().unwrap();
    assert!((area - exact).abs() <= 1e-9 * exact, "OCC area {area}, exact {exact}");
    assert_eq!(occ["free_edges"], 4, "{occ:#}");
}

#[test]
fn cones_cli_coarse_and_fine() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("duct.obj");
    write_duct(&input);
    let mut max_dev = Vec::new();
    for level in [3usize, 5] {
        let out = dir.path().join(format!("out{level}"));
        let lv = level.to_string();
        let (code, stdout, stderr) = torse(&["cones", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--level", &lv]);
        assert_eq!(code, 0, "{stdout}\n{stderr}");
        for f in ["cones.step", "development.dxf", "development.svg", "plots.svg", "report.json"] {
            let p = out.join(f);
            assert!(p.is_file() && std::fs::metadata(&p).unwrap().len() > 0, "{f} missing");
        }
        let report = read_json(&out.join("report.json"));
        let cones = report["cones"].as_u64().unwrap() as usize;
        assert_eq!(cones, 1 << level);
        let levels = report["levels"].as_array().unwrap();
        assert_eq!(levels.len(), level - 1, "levels 2..=j");
        assert_eq!(levels.last().unwrap()["cones"], cones);
        assert!(levels.iter().all(|l| l["deviation"].as_f64().unwrap() >= 0.0));
        let dmax = report["max_deviation"].as_f64().unwrap();
        let diag = report["bbox_diagonal"].as_f64().unwrap();
        assert!(dmax.is_finite() && dmax > 0.0 && dmax < 0.1 * diag, "{dmax} vs {diag}");
        // vertex-to-surface distances are one-sided and measured in space, the contour
        // deviation is a two-sided in-plane distance: same order, not ordered
        let contour = levels.last().unwrap()["deviation"].as_f64().unwrap();
        assert!(dmax > 0.1 * contour && dmax < 10.0 * contour, "{dmax} vs contour deviation {contour}");
        max_dev.push(dmax);

        // OpenCASCADE: one rational B-spline face per cone, area = flat area
        let occ = occ_check(&out.join("cones.step"));
        assert!(fails(&occ).is_empty(), "{occ:#}");
        assert_eq!(occ["ok"], true, "{occ:#}");
        let faces = occ["faces"].as_array().unwrap();
        assert_eq!(faces.len(), cones);
        assert!(faces.iter().all(|f| f["type"] == "BSplineSurface" && f["rational"] == true));
        assert_eq!(occ["shells"], 1, "neighbouring cones share their rulings");
        let occ_area = occ["total_area"].as_f64().unwrap();
        let flat = report["flat_area"].as_f64().unwrap();
        assert!((occ_area - flat).abs() <= 1e-6 * flat, "OCC area {occ_area}, flat area {flat}");

        // ezdxf: closed outlines
        let dxf = dxf_check(&out.join("development.dxf"));
        assert_eq!(dxf["ok"], true, "{dxf:#}");
        let outlines: Vec<&Value> = dxf["pieces"].as_array().unwrap().iter().filter(|p| p["layer"] == "OUTLINE").collect();
        assert!(!outlines.is_empty(), "{dxf:#}");
        assert!(outlines.iter().all(|p| p["closed"] == true), "{dxf:#}");

        let plots = std::fs::read_to_string(out.join("plots.svg")).unwrap();
        assert!(plots.trim_start().starts_with("<?xml") || plots.trim_start().starts_with("<svg"));
        assert!(plots.contains("</svg>") && plots.len() > 200);
    }
    assert!(max_dev[1] < max_dev[0], "fine {} not below coarse {}", max_dev[1], max_dev[0]);
}

#[test]
fn cones_cli_form_15_and_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("duct.obj");
    write_duct(&input);
    let out = dir.path().join("out");
    let (code, stdout, stderr) = torse(&["cones", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--level", "2", "--form", "15"]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert_eq!(read_json(&out.join("report.json"))["form"], "SumOfSquares");
    let (code, _, _) = torse(&["cones", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "--form", "17"]);
    assert_ne!(code, 0);

    // one triangle: a single boundary loop
    let single = dir.path().join("single.obj");
    std::fs::write(&single, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (code, _, stderr) = torse(&["cones", single.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(stderr.contains("single.obj") && stderr.contains("boundary loop"), "{stderr}");
}
