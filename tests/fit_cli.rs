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
    let mut v: Vec<String> =
        std::fs::read_dir(dir).map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

/// Fits a fixture, checks the common contract (status "ok": within the tolerance),
/// returns the report and the OCC view (with OpenCASCADE's deviation measurement
/// under "deviation").
fn fit_ok(rel: &str, extra: &[&str]) -> (Value, Value) {
    fit_written(rel, extra, "ok")
}

/// [`fit_ok`] for a fit that is written with the given status ("ok", or "over
/// tolerance" when the faces written lie farther from the input than the tolerance).
fn fit_written(rel: &str, extra: &[&str], status: &str) -> (Value, Value) {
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
    assert_eq!(r["status"], status, "{rel}: {}", r["notes"]);
    let within = r["max_deviation"].as_f64().unwrap() <= r["tolerance"].as_f64().unwrap();
    assert_eq!(within, status == "ok", "{rel}: status {status} with max deviation {} and tolerance {}", r["max_deviation"], r["tolerance"]);
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{rel}: {occ}");
    assert!(common::fails(&occ).is_empty(), "{rel}: {occ}");
    // the report's area is the area of the faces as written
    let (a3, occ_area) = (r["area_3d"].as_f64().unwrap(), occ["total_area"].as_f64().unwrap());
    assert!((a3 - occ_area).abs() <= 1e-6 * occ_area, "{rel}: report area_3d {a3} vs OpenCASCADE's {occ_area} of surface.step");
    // the development: ezdxf reads it, closed outlines on OUTLINE, its area is the report's
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{rel}: {dxf}");
    assert!(dxf["layers"].as_array().unwrap().iter().any(|l| l == "OUTLINE"));
    assert!(dxf["pieces"].as_array().unwrap().iter().all(|p| p["closed"] == true));
    let flat = r["area_flat"].as_f64().unwrap();
    let dxf_area = dxf["total_area"].as_f64().unwrap().abs();
    assert!((dxf_area - flat).abs() <= 1e-9 * flat, "{rel}: DXF area {dxf_area} vs report {flat}");
    // the development is an isometry of the faces written: the DXF's area (ezdxf) is
    // OpenCASCADE's area of surface.step, up to the outline's chords: the DXF outline
    // joins the developed trim vertices straight, while a trim edge, straight in the
    // patch's (s, t), develops to a slightly curved line (measured: 2.4e-6 on the
    // noisy cone, 1.1e-5 on featuretype.STEP)
    assert!((dxf_area - occ_area).abs() <= 5e-5 * occ_area, "{rel}: DXF area {dxf_area} vs OpenCASCADE's {occ_area} of surface.step");
    // the unit OpenCASCADE reads from surface.step is the report's (a unitless mesh is
    // written in millimetres, its numbers unchanged)
    let unit = if r["units"] == "unitless" { "mm" } else { r["units"].as_str().unwrap() };
    assert_eq!(occ["unit"], unit, "{rel}: report in {}, OpenCASCADE reads surface.step in {}", r["units"], occ["unit"]);
    // the reported deviation is what OpenCASCADE measures from the input's points (for
    // STEP input also points on its edges) to the trimmed faces of surface.step, and
    // the faces lie within the tolerance of the input
    let diag = r["bbox_diagonal"].as_f64().unwrap();
    let cad = rel.to_ascii_lowercase().ends_with(".step");
    let measured = if cad {
        common::occ_deviation_dense(Path::new(&inp), &out.join("surface.step"))
    } else {
        common::occ_deviation(Path::new(&inp), &out.join("surface.step"))
    };
    let to_surface = measured["input_to_surface"]["max"].as_f64().unwrap();
    // (a fit over the tolerance leaves parts of the input's faces uncovered; the report
    // measures their edges at the reader's boundary samples, and between those the
    // strip may be up to 1 % wider: featuretype.STEP reports 0.018699, OpenCASCADE
    // finds 0.018755 inside the strip)
    let reported = r["max_deviation"].as_f64().unwrap();
    if status == "ok" && cad {
        // the report measures the CAD faces' samples; OpenCASCADE's denser points
        // between them lie up to a few per cent farther (featuretype: 8.11e-4 against
        // the report's 7.96e-4)
        assert!(reported + 1e-9 * diag >= 0.95 * to_surface, "{rel}: report says max deviation {reported}, OpenCASCADE measures {to_surface}");
        // (where a planar neighbour's polygon cuts a curved edge's chords the report
        // states half the gap, a bound of the input's distance in the strip between
        // them, which OpenCASCADE's grid seldom lands in: sliced_cylinder.step's
        // bottom disc, a 96-gon on a rational B-spline circle, 0.027 against 0.0028)
        let gap = r["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("from their shared curved edge"));
        let factor = if gap { 20.0 } else { 2.0 };
        // (below 1e-9 of the diagonal both are rounding)
        assert!(reported <= factor * to_surface + 1e-9 * diag, "{rel}: report says max deviation {reported}, over {factor}× OpenCASCADE's {to_surface}");
    } else if status == "ok" {
        common::assert_deviation_measured(rel, reported, to_surface, diag, 2.0);
    } else {
        // over the tolerance: the report is an upper bound of what OpenCASCADE sees,
        // which may miss it (on the kcl bracket the report's worst point is a hole
        // wall's sample on the split between two of its fitted pieces, 8.7e-5 m from
        // both, a strip 0.03 rad wide that a 9 × 9 grid over the face does not hit)
        let to_input = measured["surface_to_input"]["max"].as_f64().unwrap();
        assert!(reported + 1e-9 * diag >= 0.99 * to_surface, "{rel}: report says {reported}, OpenCASCADE measures {to_surface}");
        assert!(reported <= 10.0 * to_surface.max(to_input), "{rel}: report says {reported}, OpenCASCADE measures {to_surface} and {to_input}");
    }
    // isometry of each piece's development against its fitted surface (rulings,
    // random nearby pairs, area); joins between separately fitted segments agree to
    // the fits' own rounding, checked looser
    let dev = &r["development"];
    for key in ["max_ruling_error_rel", "max_pair_error_rel", "area_error_rel"] {
        assert!(dev[key].as_f64().unwrap() < 1e-9, "{rel}: {key} {dev}");
    }
    assert!(dev["max_boundary_error_rel"].as_f64().unwrap() < 1e-6, "{rel}: {dev}");
    let mut occ = occ;
    occ["deviation"] = measured;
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
    // the refusal states the deviation it met, over the tolerance, and which segments
    let tol = r["tolerance"].as_f64().unwrap();
    assert!(r["max_deviation"].as_f64().unwrap() > tol, "{r}");
    let segs = r["segments"].as_array().unwrap();
    assert!(segs.iter().any(|s| s["kind"] == "refused" && s["max_deviation"].as_f64().unwrap() > tol), "{r}");
}

#[test]
fn a_refusal_in_a_used_folder_leaves_no_stale_surfaces_and_never_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    // a developable part first: all seven files
    let (code, _, stderr) = common::torse(&["fit", &fixture("made/cone.obj"), "-o", o]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(files(&out), ["development.dxf", "development.svg", "report.html", "report.json", "surface.glb", "surface.obj", "surface.step"]);
    // then a refused one into the same folder: only its report remains
    let (code, _, _) = common::torse(&["fit", &fixture("made/hypar.obj"), "-o", o]);
    assert_ne!(code, 0);
    assert_eq!(files(&out), ["report.html", "report.json"]);
    assert_eq!(report(&out)["status"], "not developable");
    // an input named like an output, inside the output folder, is read and kept
    let inp = out.join("surface.obj");
    std::fs::copy(fixture("made/cone.obj"), &inp).unwrap();
    let before = std::fs::read(&inp).unwrap();
    let (code, _, stderr) = common::torse(&["fit", inp.to_str().unwrap(), "-o", o]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(report(&out)["status"], "ok");
    // (the run's own tessellation replaced it under that name only after the read)
    assert!(out.join("surface.obj").exists() && std::fs::read(&inp).unwrap() != before);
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

/// `(area, perimeter)` of the largest piece of a development as dxf_check.py reads it.
fn largest_piece(dxf: &Value) -> (f64, f64) {
    dxf["pieces"].as_array().unwrap().iter().map(|p| (p["area"].as_f64().unwrap().abs(), p["perimeter"].as_f64().unwrap())).fold((0.0, 0.0), |b, x| {
        if x.0 > b.0 {
            x
        } else {
            b
        }
    })
}

fn dxf_of(rel: &str, extra: &[&str]) -> (Value, Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture(rel);
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    assert_eq!(code, 0, "{rel}: {stderr}");
    (report(&out), common::dxf_check(&out.join("development.dxf")))
}

#[test]
fn cone_with_180_degrees_of_turning_is_segmented_and_develops_to_its_area() {
    let (r, occ) = fit_ok("made/cone.obj", &[]);
    assert!(r["segments"].as_array().unwrap().len() >= 2, "a 180° cone has no single type-(3) frame");
    // half of the frustum x ∈ [40, 100], half-angle 20°: π (r₁ + r₂) s / 2
    let (t, c) = (20f64.to_radians().tan(), 20f64.to_radians().cos());
    let exact = std::f64::consts::PI * (40.0 * t + 100.0 * t) * (60.0 / c) / 2.0;
    let flat = r["area_flat"].as_f64().unwrap();
    assert!((flat - exact).abs() < 2e-3 * exact, "flat {flat} vs {exact}");
    assert!((occ["total_area"].as_f64().unwrap() - exact).abs() < 2e-3 * exact);
    // the two halves are joined G1 along their shared ruling (fixed boundary planes):
    // both fits end on the same line, and OpenCASCADE sees one shell whose two faces
    // share that edge
    let joins = r["ruling_joins"].as_array().unwrap();
    assert!(!joins.is_empty() && joins.iter().all(|j| j["joined"] == true), "{joins:?}");
    assert_eq!(occ["shells"], 1, "{occ}");
    assert_eq!(occ["edges"].as_u64().unwrap() - occ["free_edges"].as_u64().unwrap(), joins.len() as u64, "{occ}");
    // and the development joins them along it: one piece
    assert!(r["notes"].as_array().unwrap().iter().all(|n| !n.as_str().unwrap().contains("was not made")));
}

#[test]
fn bracket_unfolds_to_one_rectangle_of_legs_plus_bend() {
    let (r, dxf) = dxf_of("made/bracket.obj", &[]);
    // the bend ends on both legs' planes along the bend lines (G1 joins by fixed
    // boundary planes): one shell in OpenCASCADE, the legs sharing their edges with it
    let (_, occ) = fit_ok("made/bracket.obj", &[]);
    let joins = r["ruling_joins"].as_array().unwrap();
    assert_eq!(joins.iter().filter(|j| j["joined"] == true).count(), 2, "{joins:?}");
    assert_eq!(occ["shells"], 1, "{occ}");
    assert_eq!(occ["edges"].as_u64().unwrap() - occ["free_edges"].as_u64().unwrap(), 2, "{occ}");
    let segs = r["segments"].as_array().unwrap();
    assert_eq!(segs.iter().filter(|s| s["kind"] == "planar").count(), 2, "{r}");
    assert_eq!(segs.iter().filter(|s| s["kind"] == "developable").count(), 1);
    let pieces = dxf["pieces"].as_array().unwrap();
    assert_eq!(pieces.len(), 1, "one connected flat piece: {dxf}");
    let length = 50.0 + 8.0 * std::f64::consts::FRAC_PI_2 + 40.0;
    let area = pieces[0]["area"].as_f64().unwrap().abs();
    assert!((area - 60.0 * length).abs() < 1e-3 * 60.0 * length, "area {area} vs {}", 60.0 * length);
    let perim = pieces[0]["perimeter"].as_f64().unwrap();
    assert!((perim - 2.0 * (60.0 + length)).abs() < 1e-3 * perim, "perimeter {perim}");
    // the legs meet the bend tangentially: the two tangent lines are the edges of
    // the bend zone, not fold lines
    assert_eq!(dxf["bend_lines"], 0, "{dxf}");
    assert_eq!(dxf["marking_lines"]["BEND_ZONE"], 2, "{dxf}");
}

#[test]
fn wavy_cylinder_splits_at_its_inflection_generator_and_joins_along_it() {
    let (r, occ) = fit_ok("made/wavy_cylinder.obj", &[]);
    let segs = r["segments"].as_array().unwrap();
    assert!(segs.len() >= 2);
    // both sides of the inflection generator end on the same ruling and tangent plane
    // (the joined fits are checked not to fold): one shell, the ruling shared
    let joins = r["ruling_joins"].as_array().unwrap();
    assert!(!joins.is_empty(), "{r}");
    assert!(joins.iter().all(|j| j["joined"] == true), "{joins:?}");
    assert_eq!(occ["shells"], 1, "{occ}");
    assert_eq!(occ["edges"].as_u64().unwrap() - occ["free_edges"].as_u64().unwrap(), joins.len() as u64, "{occ}");
    // the development joins along the shared rulings to rounding (separately fitted
    // sides would only meet within the tolerance)
    assert_eq!(r["development"]["folds"], false);
    let len = r["development"]["max_length_error_rel"].as_f64().unwrap();
    assert!(len < 1e-9, "{}", r["development"]);
}

#[test]
fn noisy_cone_fits_within_a_few_sigma_and_a_tolerance_below_the_noise_is_refused() {
    // σ = 1e-3 of the diagonal ≈ 0.1: 5σ is met; 2e-4 of the diagonal cannot be
    let (r, occ) = fit_ok("made/noisy_cone.obj", &["--tolerance", "0.5"]);
    assert!(r["rms_deviation"].as_f64().unwrap() < 0.2, "{}", r["rms_deviation"]);
    // the noise bounds the deviation from below: each vertex moved by N(0, σ) per
    // coordinate, σ = 1e-3 of the noise-free cone's diagonal, so its distance from any
    // smooth surface of a few control planes has an rms near σ and, over 2821
    // vertices, a maximum near 3.5σ (σ from the noisy diagonal: 0.1 % off)
    let sigma = 1e-3 * r["bbox_diagonal"].as_f64().unwrap();
    let measured = &occ["deviation"]["input_to_surface"];
    for (what, rms) in [("report", r["rms_deviation"].as_f64().unwrap()), ("OpenCASCADE", measured["rms"].as_f64().unwrap())] {
        assert!(rms >= 0.8 * sigma, "{what}: rms deviation {rms} below the noise σ = {sigma}");
    }
    assert!(r["max_deviation"].as_f64().unwrap() >= 2.5 * sigma, "max deviation {} below 2.5σ = {}", r["max_deviation"], 2.5 * sigma);
    assert_eq!(r["tolerance_source"], "given");
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = common::torse(&["fit", &fixture("made/noisy_cone.obj"), "-o", dir.path().join("o").to_str().unwrap(), "--tolerance", "0.0203"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("not developable within"), "{stderr}");
    // noise, not coarseness: no hint about the facets
    assert!(!stderr.contains("coarse"), "{stderr}");
    // at default settings the noise sets the tolerance (tests/real_meshes.rs)
    let (r, _) = fit_ok("made/noisy_cone.obj", &[]);
    assert_eq!(r["tolerance_source"], "noise");
}

#[test]
fn coarse_wave_is_written_as_its_planar_facets() {
    // z = sin y over ten periods with 57 rows: developable, but its flat facets lie
    // ~0.14 from any smooth surface through the vertices, far above the default
    // tolerance; the mesh is a flat polyhedron (its quads are planar strips), so its
    // facets are the exact answer
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("wave.obj");
    let (rows, cols) = (57, 5);
    let mut text = String::new();
    for j in 0..=rows {
        let y = 20.0 * std::f64::consts::PI * j as f64 / rows as f64;
        for i in 0..=cols {
            text += &format!("v {} {y} {}\n", 10.0 * i as f64 / cols as f64, y.sin());
        }
    }
    for j in 0..rows {
        for i in 0..cols {
            let a = j * (cols + 1) + i + 1;
            let (b, c) = (a + 1, a + cols + 1);
            text += &format!("f {a} {b} {}\nf {a} {} {c}\n", c + 1, c + 1);
        }
    }
    std::fs::write(&obj, text).unwrap();
    let (code, _, stderr) = common::torse(&["fit", obj.to_str().unwrap(), "-o", dir.path().join("o").to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let r = report(&dir.path().join("o"));
    let segs = r["segments"].as_array().unwrap();
    assert!(segs.iter().filter(|s| s["kind"] == "planar").count() >= rows / 2, "{r}");
    assert!(r["max_deviation"].as_f64().unwrap() <= r["tolerance"].as_f64().unwrap(), "{r}");
    assert!(r["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("flat polyhedron")), "{}", r["notes"]);
    assert_eq!(r["development"]["folds"], false);
    // with a tolerance above the facets' sagitta it fits, and whatever the loose fit
    // costs the development is said: a warning exactly when it is not isometric
    let (code, _, stderr) = common::torse(&["fit", obj.to_str().unwrap(), "-o", dir.path().join("o2").to_str().unwrap(), "--tolerance", "0.3"]);
    assert_eq!(code, 0, "{stderr}");
    let r = report(&dir.path().join("o2"));
    let d = &r["development"];
    let bad = d["folds"] == true || d["area_error_rel"].as_f64().unwrap() > 1e-6 || d["max_length_error_rel"].as_f64().unwrap() > 1e-6;
    assert_eq!(stderr.contains("the development is not isometric"), bad, "{stderr} {d}");
}

#[test]
fn freecad_cylinder_and_frustum_solids_unfold_to_their_closed_forms() {
    // side 2π·2 × 10 plus two disks of radius 2
    let (r, occ) = fit_ok("step/occt-cylinder.step", &[]);
    assert_eq!(r["units"], "mm");
    let pi = std::f64::consts::PI;
    let exact = 2.0 * pi * 2.0 * 10.0 + 2.0 * pi * 4.0;
    // (the disks are circles, exact; the fitted side is 5.2e-5 short)
    for a in [r["area_flat"].as_f64().unwrap(), occ["total_area"].as_f64().unwrap()] {
        assert!((a - exact).abs() < 1e-4 * exact, "{a} vs {exact}");
    }
    // the side unrolls to one rectangle 2π·2 × 10 (area 125.66, perimeter 45.13)
    let (_, dxf) = dxf_of("step/occt-cylinder.step", &[]);
    let side = largest_piece(&dxf);
    assert!((side.0 - 40.0 * pi).abs() < 1e-3 * 40.0 * pi && (side.1 - 2.0 * (4.0 * pi + 10.0)).abs() < 1e-3 * side.1, "{side:?}");
    // the frustum's side unrolls to one annular sector: radii 10.198 / 20.396, angle 1.2322
    let (_, dxf) = dxf_of("step/occt-cone.step", &[]);
    let side = largest_piece(&dxf);
    let (r1, r2) = (104f64.sqrt(), 2.0 * 104f64.sqrt());
    let angle = 2.0 * pi * 2.0 / r1;
    let sector = 0.5 * angle * (r2 * r2 - r1 * r1);
    let perimeter = angle * (r1 + r2) + 2.0 * (r2 - r1);
    assert!((side.0 - sector).abs() < 1e-3 * sector, "sector area {} vs {sector}", side.0);
    assert!((side.1 - perimeter).abs() < 1e-3 * perimeter, "sector perimeter {} vs {perimeter}", side.1);
    // frustum r 2 → 4, h 10: side 192.23 plus disks π·4 and π·16
    let (r, _) = fit_ok("step/occt-cone.step", &[]);
    assert!(r["sheet_metal"].is_null(), "a frustum is no sheet-metal part: {}", r["sheet_metal"]);
    let exact = pi * (2.0 + 4.0) * (100.0f64 + 4.0).sqrt() + pi * 4.0 + pi * 16.0;
    let a = r["area_flat"].as_f64().unwrap();
    // (the disks exact, the fitted side 3.8e-5 short)
    assert!((a - exact).abs() < 1e-4 * exact, "{a} vs {exact}");
}

#[test]
fn sliced_cylinder_faces_reach_the_edge_they_share() {
    // Rhino's sliced cylinder (centimetres, read in millimetres): its two cylinder
    // faces share a straight seam 4e-6 rad off the cylinder's axis. The faces written
    // reach it (they used to stop 2.6 mm short, 50 times the tolerance, with 3.2 % and
    // 3.4 % of their area missing): OpenCASCADE measures both ways within the
    // tolerance, and each face's area is the input face's, less its edges' chords
    let (r, _) = fit_written("step/sliced_cylinder.step", &[], "ok");
    assert_eq!(r["units"], "mm");
    // (Rhino's file breaks the schema in small ways OpenCASCADE flags; it reads and
    // measures the faces)
    let (_, input) = common::run_script("occ_check.py", &[&common::manifest().join("fixtures/step/sliced_cylinder.step")]);
    assert_eq!(input["readable"], true, "{input}");
    assert_eq!(input["unit"], "cm");
    let mut want: Vec<f64> =
        input["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "Cylinder").map(|f| f["area"].as_f64().unwrap() * 100.0).collect();
    let mut got: Vec<f64> = r["segments"].as_array().unwrap().iter().filter(|s| s["kind"] != "planar").map(|s| s["area_3d"].as_f64().unwrap()).collect();
    want.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    assert_eq!(got.len(), 2, "{}", r["segments"]);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-3 * w, "cylinder face written with area {g}, the input's is {w}");
    }
}

#[test]
fn kcl_sheet_metal_bracket_in_metres_fits() {
    // the bends and the bolt holes' walls are cylinders, converted as they are (the
    // holes' walls are seamless full turns, cut along a ruling): every face within
    // rounding of the input (fitted, a hole's wall in four pieces was 8.7e-5 m off)
    let (r, occ) = fit_written("step/sheet-metal-bracket.step", &[], "ok");
    let diag = r["bbox_diagonal"].as_f64().unwrap();
    assert!(r["max_deviation"].as_f64().unwrap() <= 1e-9 * diag, "{}", r["max_deviation"]);
    let cylinders = r["segments"].as_array().unwrap().iter().filter(|s| s["kind"] == "cylinder").count();
    assert_eq!(cylinders, 16, "{}", r["notes"]);
    let occ_cyl = occ["faces"].as_array().unwrap().iter().filter(|f| f["type"] == "Cylinder").count();
    assert_eq!(occ_cyl, 16, "{occ}");
    // three closed solids: no free edge
    assert_eq!(occ["free_edges"], 0, "{occ}");
    assert_eq!(r["units"], "m");
    // a sheet-metal part: the report points to --sheet-metal, with the thickness of
    // each of its three solids (0.09 in = 2.286 mm)
    let th = r["sheet_metal"]["thickness"].as_array().unwrap_or_else(|| panic!("no sheet-metal hint: {}", r["notes"]));
    assert_eq!(th.len(), 3, "{th:?}");
    assert!(th.iter().all(|t| (t.as_f64().unwrap() - 0.002286).abs() < 1e-9), "{th:?}");
    assert!(r["sheet_metal"]["bends"].as_u64().unwrap() >= 2);
    assert!(r["max_deviation"].as_f64().unwrap() < 1e-4);

    // the faces share their edges, so OpenCASCADE sees fewer shells than faces
    let faces = occ["faces"].as_array().unwrap().len() as u64;
    assert!(occ["shells"].as_u64().unwrap() < faces, "{occ}");
    assert!(occ["edges"].as_u64().unwrap() > occ["free_edges"].as_u64().unwrap(), "{occ}");
}

#[test]
fn non_developable_controls_are_refused() {
    for rel in ["step/occt-torus.step", "step/occt-sphere.step", "models/trimesh/ico4.obj", "models/openmaterial/sphere_gold.gltf"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (code, _, stderr) = common::torse(&["fit", &fixture(rel), "-o", out.to_str().unwrap()]);
        assert_ne!(code, 0, "{rel} was accepted as developable");
        assert!(stderr.contains("not developable within"), "{rel}: {stderr}");
        assert!(!out.join("surface.step").exists(), "{rel}: surface written");
    }
}

#[test]
fn levels_of_detail_trade_deviation_for_control_planes() {
    let planes = |r: &Value| r["segments"].as_array().unwrap().iter().map(|s| s["control_planes"].as_u64().unwrap()).sum::<u64>();
    let dev = |r: &Value| r["max_deviation"].as_f64().unwrap();
    let inp = fixture("made/helix_tangent.obj");
    let mut levels = Vec::new();
    for lod in ["1", "2", "3"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let (code, _, stderr) = common::torse(&["fit", &inp, "-o", out.to_str().unwrap(), "--lod", lod]);
        assert_eq!(code, 0, "--lod {lod}: {stderr}");
        let r = report(&out);
        let tol = r["tolerance"].as_f64().unwrap();
        // a level over the tolerance is written but says so; one within it is a fit
        let over = dev(&r) > tol;
        assert_eq!(r["status"], if over { "over tolerance" } else { "ok" }, "--lod {lod}: deviation {} tolerance {tol}", dev(&r));
        assert_eq!(stderr.contains("over tolerance"), over, "--lod {lod}: {stderr}");
        // the figure is the one OpenCASCADE measures on the faces written
        let measured = common::occ_deviation(Path::new(&inp), &out.join("surface.step"));
        common::assert_deviation_measured(
            &format!("--lod {lod}"),
            dev(&r),
            measured["input_to_surface"]["max"].as_f64().unwrap(),
            r["bbox_diagonal"].as_f64().unwrap(),
            2.0,
        );
        // every level is still exactly developable: its development is an isometry
        // along the rulings and between nearby pairs; the area agrees to rounding, or
        // the warning says it does not
        let d = &r["development"];
        for key in ["max_ruling_error_rel", "max_pair_error_rel", "max_length_error_rel"] {
            assert!(d[key].as_f64().unwrap() < 1e-9, "--lod {lod}: {key}: {d}");
        }
        let exact_area = d["area_error_rel"].as_f64().unwrap() < 1e-9;
        assert_eq!(stderr.contains("the development is not isometric"), !exact_area, "--lod {lod}: {stderr} {d}");
        levels.push((lod, r, over, exact_area));
    }
    // the coarse level is over the tolerance (0.199 against 0.0117), the finer ones
    // within it, and those develop to their area exactly
    assert_eq!(levels.iter().map(|l| l.2).collect::<Vec<_>>(), [true, false, false], "over tolerance per level");
    assert!(levels.iter().all(|l| l.2 || l.3), "a level within the tolerance whose development is not isometric");
    let (coarse, fine) = (&levels[0].1, &levels[2].1);
    assert!(planes(coarse) < planes(fine), "{} vs {}", planes(coarse), planes(fine));
    assert!(dev(coarse) > dev(fine), "coarse {} vs fine {}", dev(coarse), dev(fine));
}

/// Area and perimeter of the one outline of a development, and the sides of the
/// rectangle with that area and perimeter.
fn strip_sides(dxf: &Value) -> (f64, f64) {
    let pieces = dxf["pieces"].as_array().unwrap();
    let outline: Vec<&Value> = pieces.iter().filter(|p| p["layer"] == "OUTLINE").collect();
    assert_eq!(outline.len(), 1, "one piece expected: {dxf}");
    let (a, p) = (outline[0]["area"].as_f64().unwrap().abs(), outline[0]["perimeter"].as_f64().unwrap());
    let half = 0.5 * p;
    let disc = (half * half - 4.0 * a).max(0.0).sqrt();
    (0.5 * (half + disc), 0.5 * (half - disc))
}

#[test]
fn featuretype_extruded_bspline_face_unrolls_to_a_strip() {
    // the degree-(3,1) face of trimesh's featuretype.STEP: an S-shaped spline profile
    // extruded 0.1875 in, a ruled developable as stored: converted as it is (its own
    // patch in surface.step, no fit), and developed to rounding into one strip of the
    // profile's arc length by the height
    let (r, occ) = fit_written("step/featuretype_bspline_face.step", &[], "ok");
    assert_eq!(r["units"], "in");
    let segs = r["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 1, "one face, one piece: {}", r["notes"]);
    assert_eq!(segs[0]["kind"], "ruled");
    let diag = r["bbox_diagonal"].as_f64().unwrap();
    assert!(r["max_deviation"].as_f64().unwrap() <= 1e-9 * diag, "{}", r["max_deviation"]);
    // OpenCASCADE's area of the input face is 1.35e-6 short of its exact area, the
    // profile's arc length (45.176838248 mm, GCPnts_AbscissaPoint at 1e-12) × 0.1875
    // in = 0.333490439806 in², which torse's figures and OpenCASCADE's area of
    // surface.step (this patch, read the other way round) both give to 1e-11
    let input = common::occ_check(&common::manifest().join("fixtures/step/featuretype_bspline_face.step"))["total_area"].as_f64().unwrap();
    let exact = 45.176838248 / 25.4 * 0.1875;
    let written = occ["total_area"].as_f64().unwrap();
    assert!((written - exact).abs() <= 1e-10 * exact, "OpenCASCADE's area of surface.step {written} vs {exact}");
    assert!((input - exact).abs() <= 2e-6 * exact, "OpenCASCADE's area of the input {input} vs {exact}");
    for key in ["area_3d", "area_flat"] {
        let area = r[key].as_f64().unwrap();
        assert!((area - exact).abs() <= 1e-10 * exact, "{key} {area} vs the face's {exact}");
    }
    let faces = occ["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 1);
    assert_eq!(faces[0]["type"], "BSplineSurface");
    assert_eq!((faces[0]["u_degree"].as_u64(), faces[0]["v_degree"].as_u64()), (Some(1), Some(3)), "{}", faces[0]);
    let out = tempfile::tempdir().unwrap();
    let (code, _, err) = common::torse(&["fit", &fixture("step/featuretype_bspline_face.step"), "-o", out.path().to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (long, short) = strip_sides(&common::dxf_check(&out.path().join("development.dxf")));
    assert!((short - 0.1875).abs() <= 1e-9, "strip height {short}, expected 0.1875 in");
    let arc = exact / 0.1875;
    assert!((long - arc).abs() <= 1e-9 * arc, "strip length {long}, profile arc length {arc}");
}

#[test]
fn featuretype_part_fits_every_face_with_its_holes() {
    // 49 planes (with holes), 46 cylinders and the extruded B-spline face, within the
    // tolerance: the planar faces' outlines follow the CAD edges (taken from the mesh's
    // boundary they stopped 0.0187 in short of a corner, 16x the tolerance)
    let (r, _) = fit_written("step/featuretype.STEP", &[], "ok");
    let exact = common::occ_check(&common::manifest().join("fixtures/step/featuretype.STEP"))["total_area"].as_f64().unwrap();
    for key in ["area_3d", "area_flat"] {
        let a = r[key].as_f64().unwrap();
        // the CAD faces are sampled: 99.5 % of their trimmed area is covered; the fitted
        // surfaces lie within the tolerance of the faces, so over the same region their
        // area may exceed the faces' by about tolerance × curvature (here ~1e-5 relative)
        assert!(a <= exact * (1.0 + 1e-4) && a >= 0.99 * exact, "{key} {a} vs OpenCASCADE's {exact}");
    }
}

#[test]
fn compas_hypar_is_refused_with_the_deviation_it_met() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", &fixture("models/compas/hypar.obj"), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("not developable within"), "{stderr}");
    // only the reports: no surface or pattern
    assert_eq!(files(&out), vec!["report.html".to_string(), "report.json".to_string()]);
    let r = report(&out);
    assert_eq!(r["status"], "not developable");
    let tol = r["tolerance"].as_f64().unwrap();
    let segs = r["segments"].as_array().unwrap();
    assert!(segs.iter().any(|s| s["kind"] == "refused" && s["max_deviation"].as_f64().unwrap() > tol), "{r}");
    assert!(r["max_deviation"].as_f64().unwrap() > 10.0 * tol, "{r}");
}

#[test]
fn crumpled_developable_is_refused_honestly_and_its_worst_segment_is_named() {
    // intrinsically flat but crumpled, with no straight rulings: no smooth developable
    // follows the wrinkles within the default tolerance
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", &fixture("models/crane-crumpled-developable/CrumpledDevelopable.obj"), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    let r = report(&out);
    let worst = r["max_deviation"].as_f64().unwrap();
    assert!(worst > r["tolerance"].as_f64().unwrap());
    // the message quotes the report's worst deviation
    let quoted: f64 =
        stderr.split("worst deviation ").nth(1).and_then(|s| s.split_whitespace().next()).and_then(|s| s.parse().ok()).expect("deviation in message");
    // (to 4 significant digits: the figure a reader needs, report.json has them all)
    assert!((quoted - worst).abs() <= 5e-4 * worst, "message says {quoted}, report {worst}");
    let figure = stderr.split("worst deviation ").nth(1).and_then(|s| s.split_whitespace().next()).unwrap();
    assert!(common::long_numbers(figure, 4).is_empty(), "message quotes {figure}: {stderr}");
    let segs = r["segments"].as_array().unwrap();
    // segments follow the report's order and each keeps its own sample count
    assert!(segs.iter().enumerate().all(|(i, s)| s["index"].as_u64() == Some(i as u64)));
    assert!(segs.iter().filter(|s| s["kind"] == "refused").all(|s| s["refusal"].is_string()));
}

#[test]
fn glb_reads_back_in_pygltflib_with_the_obj_positions_and_the_development_as_uvs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", &fixture("made/helix_tangent.obj"), "-o", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let r = report(&out);
    let g = common::run_checker("glb_check.py", &out.join("surface.glb"));
    // one node, placed as is: the positions are the model's own coordinates
    let nodes = g["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 1, "{g}");
    let m: Vec<f64> = nodes[0]["matrix"].as_array().unwrap().iter().flat_map(|row| row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap())).collect();
    for (k, x) in m.iter().enumerate() {
        assert_eq!(*x, if k % 5 == 0 { 1.0 } else { 0.0 }, "node transform {m:?}");
    }
    // the same vertices as surface.obj (f32 in the GLB), in the same order
    let obj: Vec<[f64; 3]> = std::fs::read_to_string(out.join("surface.obj"))
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(g["positions"].as_u64().unwrap() as usize, obj.len(), "{g}");
    let diag = r["bbox_diagonal"].as_f64().unwrap();
    for (k, p) in g["first_positions"].as_array().unwrap().iter().enumerate() {
        for c in 0..3 {
            let x = p[c].as_f64().unwrap();
            assert!((x - obj[k][c]).abs() <= 1e-6 * diag, "vertex {k}: GLB {x} vs OBJ {}", obj[k][c]);
        }
    }
    // the triangles are inscribed in the faces written: their area is the faces' to the
    // chord error; the UVs are the development, whose area is the pattern's
    let (a3, af) = (r["area_3d"].as_f64().unwrap(), r["area_flat"].as_f64().unwrap());
    let (g3, guv) = (g["area_3d"].as_f64().unwrap(), g["area_uv"].as_f64().unwrap());
    assert!((g3 - a3).abs() <= 1e-4 * a3, "GLB triangles {g3} vs report area_3d {a3}");
    assert!((guv - af).abs() <= 1e-4 * af, "GLB UV area {guv} vs report area_flat {af}");
}

#[test]
fn inspect_and_convert_agree_with_an_outside_reader_on_real_models() {
    // a third-party glTF and a CAD solid: `inspect` states each part's area, `convert`
    // writes a GLB that pygltflib reads back to the same area (f32 positions), and for
    // the STEP solid OpenCASCADE's area of the faces bounds the inscribed triangles'
    let py_area = |file: &std::path::Path| common::run_checker("glb_check.py", file)["area_3d"].as_f64().unwrap();
    for rel in ["models/openmaterial/cone_gold.gltf", "step/occt-cylinder.step"] {
        let (code, stdout, stderr) = common::torse(&["inspect", &fixture(rel), "--json"]);
        assert_eq!(code, 0, "{rel}: {stderr}");
        let info: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{rel}: inspect --json: {e}\n{stdout}"));
        let parts = info["parts"].as_array().unwrap();
        assert!(!parts.is_empty(), "{rel}: {info}");
        let area: f64 = parts.iter().map(|p| p["area"].as_f64().unwrap()).sum();
        let dir = tempfile::tempdir().unwrap();
        let glb = dir.path().join("converted.glb");
        let (code, _, stderr) = common::torse(&["convert", &fixture(rel), glb.to_str().unwrap()]);
        assert_eq!(code, 0, "{rel}: {stderr}");
        let a = py_area(&glb);
        if rel.ends_with(".step") {
            // a CAD solid is sampled anew by each command (inspect more coarsely, 200
            // samples a face): both sets of triangles are inscribed in the faces, so
            // OpenCASCADE's area of the faces bounds both from above
            let exact = common::occ_check(&common::manifest().join("fixtures").join(rel))["total_area"].as_f64().unwrap();
            assert!(a <= exact * (1.0 + 1e-9) && a >= 0.99 * exact, "{rel}: convert's triangles {a} vs OpenCASCADE's faces {exact}");
            assert!(area <= exact * (1.0 + 1e-9) && area >= 0.95 * exact, "{rel}: inspect's triangles {area} vs OpenCASCADE's faces {exact}");
        } else {
            assert!((a - area).abs() <= 1e-5 * area, "{rel}: pygltflib reads area {a}, inspect says {area}");
        }
    }
}
