//! Lossless CAD conversion of the shared STEP models (`fixtures/step`, copied from
//! `models/` with their licences): every face converted as it is comes back on the
//! input's own edge curves (B-splines, ellipses and circles as read, shared by the
//! faces that meet there), so a closed solid is a closed shell again, surface.step
//! stays the size of the input, and OpenCASCADE measures the input's area.
mod common;

use std::path::Path;

fn fixture(rel: &str) -> std::path::PathBuf {
    common::manifest().join("fixtures").join(rel)
}

/// `torse fit INPUT` (exit 0, status ok), its output directory, the report,
/// OpenCASCADE's check of the input (read, whatever small schema faults it flags:
/// Rhino's files have some) and of surface.step (no failed check).
fn fit(input: &Path) -> (tempfile::TempDir, std::path::PathBuf, serde_json::Value, serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, _, stderr) = common::torse(&["fit", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{input:?}: {stderr}");
    let report = common::report_of(&out);
    assert_eq!(report["status"], "ok", "{input:?}: {}", report["notes"]);
    let (_, occ_in) = common::run_script("occ_check.py", &[input]);
    assert_eq!(occ_in["readable"], true, "{occ_in}");
    let occ = common::occ_check(&out.join("surface.step"));
    assert!(common::fails(&occ).is_empty(), "{input:?}: {occ}");
    (dir, out, report, occ_in, occ)
}

/// Edge curve types of an `occ_check` report (`{"Line": n, …}`).
fn edge_count(occ: &serde_json::Value, kind: &str) -> u64 {
    occ["edge_types"][kind].as_u64().unwrap_or(0)
}

#[test]
fn closed_solids_come_back_as_closed_shells_of_the_input_size_and_area() {
    // (fixture, relative area bound against OpenCASCADE's area of the input): the
    // sliced cylinder is Rhino's, its cylinders 3.8e-4 mm off its edges (radius
    // 100.00038 and 99.99972 for 100), and OpenCASCADE's area of a face over
    // edges off its surface moves by 3e-7 with the edges' parameter ranges; the
    // openAMR parts' twisted walls are planar strips within the tolerance
    let cases = [
        ("step/sliced_cylinder.step", 5e-7),
        ("step/featuretype.STEP", 2e-8),
        ("step/base_interface_AP203.STEP", 1e-9),
        ("step/openamr/motor_bracket.step", 1e-9),
        ("step/sheet-metal-bracket.step", 1e-9),
        ("step/occt-cone.step", 1e-9),
        ("step/occt-cylinder.step", 1e-9),
        ("step/box_sides.STEP", 1e-9),
        ("step/occ_l_bracket_3solids.step", 1e-9),
        // a hole through the bend: its wall meets the bend's cylinders in closed
        // B-spline edges (written as 305 KB of cubics through samples, 6 edges free)
        ("step/occ_l_bracket_bend_hole.step", 1e-9),
        ("step/openamr/support.step", 1e-5),
        ("step/openamr/cover_flange.step", 1e-5),
    ];
    let mut table = Vec::new();
    for (rel, area_rel) in cases {
        let input = fixture(rel);
        let (_dir, out, report, occ_in, occ) = fit(&input);
        let (occ_in, occ) = (&occ_in, &occ);
        // the pattern keeps the area: joined pieces' unions too (a union thinned a
        // face's densified smooth edge: base_interface 4.7e-7, featuretype 1.1e-7 off)
        let (a3, af) = (report["area_3d"].as_f64().unwrap(), report["area_flat"].as_f64().unwrap());
        assert!((af - a3).abs() <= 1e-9 * a3, "{rel}: flat {af} against {a3}");
        // the input is closed: so is the output
        assert_eq!(occ_in["free_edges"], 0, "{rel}: {occ_in}");
        assert_eq!(occ["free_edges"], 0, "{rel}: {}", occ["edge_types"]);
        // one shell a solid (the solids of an assembly that touch along edges do not
        // share them: box_sides came back as 7 shells for 10 solids, which
        // OpenCASCADE's reader had to reorient), each consistently oriented
        assert_eq!(occ["shells"], occ_in["shells"], "{rel}");
        let repaired: Vec<&serde_json::Value> =
            occ["messages"].as_array().unwrap().iter().filter(|m| m["text"].as_str().unwrap_or("").contains("incorrectly oriented")).collect();
        assert!(repaired.is_empty(), "{rel}: {repaired:?}");
        // the input's circles stay circles
        assert!(edge_count(occ, "Circle") >= edge_count(occ_in, "Circle").min(1), "{rel}: {} against {}", occ["edge_types"], occ_in["edge_types"]);
        // the area OpenCASCADE measures is the input's
        let (a_in, a_out) = (occ_in["total_area"].as_f64().unwrap(), occ["total_area"].as_f64().unwrap());
        let scale = if occ_in["unit"] == occ["unit"] { 1.0 } else { 100.0 };
        assert!((a_out - scale * a_in).abs() <= area_rel * a_out, "{rel}: {a_out} against the input's {}", scale * a_in);
        // compact: of the order of the input
        let (n_in, n_out) = (std::fs::metadata(&input).unwrap().len(), std::fs::metadata(out.join("surface.step")).unwrap().len());
        table.push(format!(
            "{rel}: input {n_in} B, surface.step {n_out} B ({:.2}x), {} faces, {} shells, 0 free edges",
            n_out as f64 / n_in as f64,
            occ["faces"].as_array().unwrap().len(),
            occ["shells"]
        ));
        assert!(n_out <= 3 * n_in, "{rel}: surface.step {n_out} bytes for an input of {n_in}");
    }
    println!("{}", table.join("\n"));
}

#[test]
fn the_plane_cylinder_edges_of_the_sliced_cylinder_are_the_input_curves() {
    // two planes cut a cylinder along cubic B-splines of 9 poles: both faces along
    // each cut use that curve (one EDGE_CURVE), not cubics through its samples
    let input = fixture("step/sliced_cylinder.step");
    let (_dir, out, report, _, occ) = fit(&input);
    let text = std::fs::read_to_string(out.join("surface.step")).unwrap();
    let splines = text.matches("B_SPLINE_CURVE_WITH_KNOTS").count();
    // 3 cut curves and the 4 degree-1 straight edges of the file, once each
    assert!(splines <= 7, "{splines} B-spline curves:\n{}", occ["edge_types"]);
    assert_eq!(occ["shells"], 1, "{occ}");
    assert_eq!(edge_count(&occ, "Circle"), 2, "{}", occ["edge_types"]);
    // the cylinders are written on the file's edges, not moved onto the surface:
    // the boundary check measures the input's own edges
    let d = common::occ_deviation(&input, &out.join("surface.step"));
    let diag = report["bbox_diagonal"].as_f64().unwrap();
    assert!(d["input_to_surface"]["edges_max"].as_f64().unwrap() <= 1e-5 * diag, "{d}");
    assert!(out.join("development.dxf").exists());
}

#[test]
fn an_i_beam_of_planes_gives_outputs_of_its_own_size() {
    // 14 planes (a 200 x 100 mm I-profile extruded 1 m; make_step_cad_fixtures.py):
    // every output together within 30 times the input, each face's outline its
    // corners (the rectangles were 272–820-vertex polylines)
    let input = fixture("step/i_beam.step");
    let (_dir, out, report, occ_in, occ) = fit(&input);
    assert_eq!(occ["faces"].as_array().unwrap().len(), 14, "{occ}");
    assert!(occ["faces"].as_array().unwrap().iter().all(|f| f["type"] == "Plane"));
    assert_eq!(occ["free_edges"], 0);
    let (a_in, a_out) = (occ_in["total_area"].as_f64().unwrap(), occ["total_area"].as_f64().unwrap());
    assert!((a_in - a_out).abs() <= 1e-9 * a_in, "{a_out} vs {a_in}");
    let n_in = std::fs::metadata(&input).unwrap().len();
    let mut total = 0;
    let mut sizes = Vec::new();
    for f in report["files"].as_array().unwrap() {
        let name = f.as_str().unwrap();
        let n = std::fs::metadata(name).unwrap().len();
        sizes.push(format!("{name} {n} B"));
        total += n;
    }
    println!("i_beam.step {n_in} B: {} (all {:.1}x)", sizes.join(", "), total as f64 / n_in as f64);
    assert!(total <= 30 * n_in, "{total} bytes of outputs for {n_in}: {sizes:?}");
    // the pattern: 14 pieces, each a polygon of its corners
    let dxf = common::dxf_check(&out.join("development.dxf"));
    let pieces = dxf["pieces"].as_array().unwrap();
    assert_eq!(pieces.len(), 14, "{dxf}");
    let vertices: u64 = pieces.iter().map(|p| p["n_vertices"].as_u64().unwrap_or(0)).sum();
    // 12 rectangles (4 corners) and the two I-profiles (12 corners)
    assert!(vertices <= 12 * 4 + 2 * 12, "{vertices} vertices in the pattern: {dxf}");
}
