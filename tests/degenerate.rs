//! Degenerate geometry through `torse fit`: a single plane, collinear samples,
//! normals perpendicular to a frame axis, an inflection generator exactly on a
//! sample row, and the same surfaces at 1e-6 and 1e6 scale. Each must give a
//! correct result or a refusal that says precisely what is wrong.
mod common;
use serde_json::Value;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Runs `torse fit INPUT -o DIR/out` with extra arguments; returns (code, stderr, out).
fn fit(input: &Path, dir: &Path, extra: &[&str]) -> (i32, String, PathBuf) {
    let out = dir.join("out");
    let mut args = vec!["fit", input.to_str().unwrap_or_default(), "-o", out.to_str().unwrap_or_default()];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    (code, stderr, out)
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Rotation taking the z axis to a generic direction (no coordinate axis special).
fn tilt(p: [f64; 3]) -> [f64; 3] {
    let (a, b) = (0.7f64, -0.4f64);
    let (ca, sa, cb, sb) = (a.cos(), a.sin(), b.cos(), b.sin());
    // about x by a, then about z by b
    let q = [p[0], ca * p[1] - sa * p[2], sa * p[1] + ca * p[2]];
    [cb * q[0] - sb * q[1], sb * q[0] + cb * q[1], q[2]]
}

fn assert_successful_fit(r: &Value, what: &str) {
    assert_eq!(r["status"], "ok", "{what}: {r}");
    assert!(num(r, "max_deviation") <= num(r, "tolerance"), "{what}: deviation over tolerance");
    let dev = &r["development"];
    for key in ["max_ruling_error_rel", "max_pair_error_rel", "area_error_rel"] {
        assert!(num(dev, key) < 1e-9, "{what}: {key} {dev}");
    }
}

#[test]
fn single_plane_is_one_planar_face_whose_development_is_the_input_rectangle() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let input = dir.path().join("plane.obj");
    // a 100 × 60 rectangle in a tilted plane, offset from the origin
    common::write_grid_obj(&input, 10, 6, |u, v| {
        let p = tilt([100.0 * u, 60.0 * v, 0.0]);
        [p[0] + 5.0, p[1] - 3.0, p[2] + 12.0]
    });
    let (code, stderr, out) = fit(&input, dir.path(), &[]);
    assert_eq!(code, 0, "{stderr}");
    let r = common::report_of(&out);
    let segs = r["segments"].as_array().cloned().unwrap_or_default();
    assert_eq!(segs.len(), 1, "{r}");
    assert_eq!(segs[0]["kind"], "planar");
    let diag = num(&r, "bbox_diagonal");
    assert!(num(&r, "max_deviation") < 1e-9 * diag, "{}", r["max_deviation"]);
    assert!((num(&r, "area_3d") - 6000.0).abs() < 1e-9 * 6000.0, "{}", r["area_3d"]);
    assert!((num(&r, "area_flat") - 6000.0).abs() < 1e-9 * 6000.0, "{}", r["area_flat"]);
    // the flat pattern is the rectangle itself: one closed outline, area and perimeter
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{dxf}");
    let outlines: Vec<&Value> = dxf["pieces"].as_array().map(|p| p.iter().filter(|x| x["layer"] == "OUTLINE").collect()).unwrap_or_default();
    assert_eq!(outlines.len(), 1, "{dxf}");
    assert!((num(outlines[0], "area").abs() - 6000.0).abs() < 1e-6, "{dxf}");
    assert!((num(outlines[0], "perimeter") - 320.0).abs() < 1e-6, "{dxf}");
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{occ}");
    assert!((num(&occ, "total_area") - 6000.0).abs() < 1e-6 * 6000.0, "{occ}");
}

#[test]
fn collinear_samples_are_refused_naming_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let input = dir.path().join("line.obj");
    // a "grid" squashed onto a line: every triangle has zero area
    common::write_grid_obj(&input, 6, 4, |u, v| [10.0 * u + 3.0 * v, 20.0 * u + 6.0 * v, -5.0 * u - 1.5 * v]);
    let (code, stderr, out) = fit(&input, dir.path(), &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("line.obj") && stderr.contains("zero area"), "{stderr}");
    assert!(common::files_in(&out).is_empty(), "{:?}", common::files_in(&out));
}

/// Lemma 4 at the fit: samples on one line in the segment's frame (with normals that
/// turn, so the frame exists) do not determine the curve of planes.
#[test]
fn collinear_segment_samples_are_a_lemma_4_refusal() {
    use torse::pipeline::segment_fit::{fit_segment, SegmentFitOptions};
    // points on the x axis with normals turning about it: the frame exists, but in it
    // every sample lies on one line of the (x, y) plane
    let n = 40;
    let points: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 0.0]).collect();
    let normals: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let a = -0.5 + i as f64 / n as f64;
            [0.0, a.sin(), a.cos()]
        })
        .collect();
    let r = fit_segment(&points, &normals, None, &[], &SegmentFitOptions { tolerance: 1e-3, ..SegmentFitOptions::default() });
    match r {
        Ok(_) => panic!("collinear samples fitted"),
        Err(e) => {
            let e = e.to_string();
            assert!(e.contains("Lemma 4") && e.contains("line"), "{e}");
        }
    }
}

#[test]
fn zero_area_and_duplicate_triangles_do_not_change_the_fit() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let clean = dir.path().join("cyl.obj");
    let cyl = |u: f64, v: f64| [80.0 * u, 20.0 * (2.0 * v).cos(), 20.0 * (2.0 * v).sin()];
    common::write_grid_obj(&clean, 16, 20, cyl);
    let text = std::fs::read_to_string(&clean).unwrap_or_else(|e| panic!("{e}"));
    // every face twice, plus a zero-area sliver and a triangle on one vertex
    let faces: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
    let dirty = dir.path().join("cyl_dirty.obj");
    let mut s = text.clone();
    for f in &faces {
        s.push_str(f);
        s.push('\n');
    }
    s.push_str("f 1 2 2\nf 5 5 5\n");
    std::fs::write(&dirty, s).unwrap_or_else(|e| panic!("{e}"));
    let d1 = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d2 = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (c1, e1, o1) = fit(&clean, d1.path(), &[]);
    let (c2, e2, o2) = fit(&dirty, d2.path(), &[]);
    assert_eq!(c1, 0, "{e1}");
    assert_eq!(c2, 0, "{e2}");
    let (r1, r2) = (common::report_of(&o1), common::report_of(&o2));
    assert_successful_fit(&r2, "dirty cylinder");
    assert!(r2["notes"].to_string().contains("duplicate"), "{}", r2["notes"]);
    let (a1, a2) = (num(&r1, "area_flat"), num(&r2, "area_flat"));
    assert!((a1 - a2).abs() < 1e-9 * a1, "{a1} vs {a2}");
}

/// Normals perpendicular to a coordinate axis, and normals all around: a half tube
/// and a full tube about the z axis have no single type-(3) frame (their normals
/// cover 180° and 360°), so each is split into pieces that each have one, and fitted,
/// like the 180° cone.
#[test]
fn normals_perpendicular_to_the_axis_are_reframed() {
    for (name, turn) in [("half_tube.obj", PI), ("tube.obj", 2.0 * PI - 1e-9)] {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let input = dir.path().join(name);
        let r0 = 15.0;
        // axis z: every normal is ⟂ z; the tube is open at its ends, the seam left open
        common::write_grid_obj(&input, 12, 48, |u, v| [r0 * (turn * v).cos(), r0 * (turn * v).sin(), 50.0 * u]);
        let (code, stderr, out) = fit(&input, dir.path(), &[]);
        assert_eq!(code, 0, "{name}: {stderr}");
        let r = common::report_of(&out);
        assert_successful_fit(&r, name);
        assert!(r["segments"].as_array().map_or(0, |s| s.len()) >= 2, "{name}: {r}");
        // the lateral area 2π r h · (turn / 2π) unrolls exactly
        let exact = r0 * turn * 50.0;
        let flat = num(&r, "area_flat");
        assert!((flat - exact).abs() < 5e-3 * exact, "{name}: flat {flat} vs {exact}");
        // and OpenCASCADE measures the faces written within the reported deviation of
        // the mesh's vertices
        let dev = common::occ_deviation(&input, &out.join("surface.step"));
        common::assert_deviation_measured(name, num(&r, "max_deviation"), num(&dev["input_to_surface"], "max"), num(&r, "bbox_diagonal"), 3.0);
    }
}

/// z = 10 sin(y/10), y ∈ [0, 15π], extruded along x, with a sample row exactly on the
/// inflection generator y = 10π, and the same surface sampled with no row there: both
/// split into the two arcs, and both develop to the curve's arc length × width.
#[test]
fn inflection_generator_exactly_on_a_sample_row() {
    let (w, ymax) = (40.0, 15.0 * PI);
    // arc length of z = 10 sin(y/10), y ∈ [0, 15π] (Simpson, 3000 intervals)
    let m = 3000;
    let g = |y: f64| (1.0 + (y / 10.0).cos().powi(2)).sqrt();
    let h = ymax / m as f64;
    let arc = (0..=m)
        .map(|i| {
            g(i as f64 * h)
                * if i == 0 || i == m {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                }
        })
        .sum::<f64>()
        * h
        / 3.0;
    let mut flats = Vec::new();
    // 60 rows: row 40 is y = 10π; 61 rows: the inflection falls between rows
    for rows in [60, 61] {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let input = dir.path().join(format!("wave{rows}.obj"));
        common::write_grid_obj(&input, 12, rows, |u, v| [w * u, ymax * v, 10.0 * (ymax * v / 10.0).sin()]);
        let (code, stderr, out) = fit(&input, dir.path(), &[]);
        assert_eq!(code, 0, "{rows} rows: {stderr}");
        let r = common::report_of(&out);
        assert_successful_fit(&r, "wave");
        let segs = r["segments"].as_array().cloned().unwrap_or_default();
        assert!(segs.len() >= 2, "{rows} rows: not split at the inflection: {r}");
        let flat = num(&r, "area_flat");
        assert!((flat - arc * w).abs() < 5e-3 * arc * w, "{rows} rows: flat {flat} vs {}", arc * w);
        flats.push(flat);
    }
    assert!((flats[0] - flats[1]).abs() < 5e-3 * flats[0], "{flats:?}");
}

/// A parametric surface `(u, v) ∈ [0, 1]² → R³`.
type Shape = dyn Fn(f64, f64) -> [f64; 3];

/// The same cylinder and cone at 1e-6, 1 and 1e6: the fit is scale-free (relative
/// tolerance), so segment counts, relative deviations and the development scale.
#[test]
fn tiny_and_huge_models_give_the_same_result_scaled() {
    let cylinder = |u: f64, v: f64| {
        let phi = 150f64.to_radians() * v;
        [80.0 * u, 20.0 * phi.cos(), 20.0 * phi.sin()]
    };
    let cone = |u: f64, v: f64| {
        let x = 40.0 + 60.0 * u;
        let r = x * 20f64.to_radians().tan();
        let phi = 0.8 * PI * v;
        [x, r * phi.cos(), r * phi.sin()]
    };
    let shapes: [(&str, &Shape); 2] = [("cylinder", &cylinder), ("cone", &cone)];
    for (name, f) in shapes {
        let mut results = Vec::new();
        for scale in [1e-6, 1.0, 1e6] {
            let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
            let input = dir.path().join(format!("{name}.obj"));
            common::write_grid_obj(&input, 12, 30, |u, v| f(u, v).map(|c| c * scale));
            let (code, stderr, out) = fit(&input, dir.path(), &[]);
            assert_eq!(code, 0, "{name} at scale {scale}: {stderr}");
            let r = common::report_of(&out);
            assert_successful_fit(&r, name);
            assert_eq!(r["units"], "unitless");
            // surface.step: OBJ has no unit; the STEP is written in millimetres and
            // its coordinates are the model's own numbers
            let step = std::fs::read_to_string(out.join("surface.step")).unwrap_or_default();
            assert!(step.contains(".MILLI.") && step.contains(".METRE."), "{name}: no mm unit in surface.step");
            let occ = common::occ_check(&out.join("surface.step"));
            assert_eq!(occ["ok"], true, "{name} at {scale}: {occ}");
            results.push((scale, r, num(&occ, "total_area")));
        }
        let (_, base, base_occ) = &results[1];
        let diag0 = num(base, "bbox_diagonal");
        for (scale, r, occ_area) in &results {
            let s2 = scale * scale;
            assert!((num(r, "bbox_diagonal") / scale - diag0).abs() < 1e-9 * diag0, "{name} {scale}");
            assert_eq!(r["segments"].as_array().map(|s| s.len()), base["segments"].as_array().map(|s| s.len()), "{name} at {scale}");
            let rel = num(r, "max_deviation") / num(r, "bbox_diagonal");
            let rel0 = num(base, "max_deviation") / diag0;
            assert!(rel <= 2e-4 + 1e-12 && (rel - rel0).abs() <= 0.05 * rel0 + 1e-9, "{name} at {scale}: relative deviation {rel} vs {rel0}");
            for key in ["area_flat", "area_3d"] {
                let (a, a0) = (num(r, key) / s2, num(base, key));
                assert!((a - a0).abs() < 1e-6 * a0, "{name} at {scale}: {key} {a} vs {a0}");
            }
            assert!((occ_area / s2 - base_occ).abs() < 1e-4 * base_occ, "{name} at {scale}: OCC area {occ_area}");
        }
    }
}
