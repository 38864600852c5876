//! `torse fit` on the classes of ordinary third-party meshes (fixtures/made/classes,
//! written by scripts/make_mesh_classes.py, and trimesh's cube.glb): polyhedra whose
//! faces have no interior vertex, the same under rotations, scales and glTF node
//! transforms, coarse prisms and faceted bands, square-to-round transitions, and a
//! noisy cone at default settings. Each run is checked for its deviation, folds, the
//! flat area against the 3D area and the input's, the piece counts, and OpenCASCADE's
//! reading of surface.step.
mod common;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    common::manifest().join("fixtures").join(rel)
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number: {}", v[key]))
}

/// The area of an OBJ file's faces (fan-triangulated), straight from its text.
fn obj_area(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v: Vec<[f64; 3]> = Vec::new();
    let mut area = 0.0;
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|x| x.parse().unwrap()).collect();
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let f: Vec<usize> = it.map(|x| x.split('/').next().unwrap().parse::<usize>().unwrap() - 1).collect();
                for i in 1..f.len() - 1 {
                    let (a, b, c) = (v[f[0]], v[f[i]], v[f[i + 1]]);
                    let (p, q) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
                    let x = [p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]];
                    area += 0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                }
            }
            _ => {}
        }
    }
    area
}

/// What one successful run gave.
struct Fitted {
    report: Value,
    occ: Value,
    dxf: Value,
    out: PathBuf,
    _dir: tempfile::TempDir,
}

impl Fitted {
    fn kinds(&self, kind: &str) -> usize {
        self.report["segments"].as_array().unwrap().iter().filter(|s| s["kind"] == kind).count()
    }
}

/// Fits `path`, and checks what every success must hold: exit 0, status ok, the
/// deviation within the tolerance, no fold, the development an isometry (flat area =
/// 3D area = OpenCASCADE's area of surface.step = the DXF's area), every face of the
/// STEP read without failure.
fn fit_ok(path: &Path, extra: &[&str]) -> Fitted {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = path.to_string_lossy().into_owned();
    let mut args = vec!["fit", inp.as_str(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, _, stderr) = common::torse(&args);
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(code, 0, "{name}: {stderr}");
    assert!(!stderr.contains("not isometric"), "{name}: {stderr}");
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "ok", "{name}");
    let (dev, tol) = (num(&r, "max_deviation"), num(&r, "tolerance"));
    assert!(dev <= tol, "{name}: deviation {dev} above the tolerance {tol}");
    let d = &r["development"];
    assert_eq!(d["folds"], false, "{name}: {d}");
    assert!(num(d, "area_error_rel") < 1e-9, "{name}: {d}");
    let (a3, af) = (num(&r, "area_3d"), num(&r, "area_flat"));
    // (the faces' quadrature against the development's polygons: rounding and the
    // curved pieces' integration)
    assert!((a3 - af).abs() <= 1e-5 * a3, "{name}: area_3d {a3} vs area_flat {af}");
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{name}: {occ}");
    assert!(common::fails(&occ).is_empty(), "{name}: {occ}");
    let occ_area = num(&occ, "total_area");
    assert!((occ_area - a3).abs() <= 1e-6 * a3, "{name}: OpenCASCADE's area {occ_area} vs the report's {a3}");
    let dxf = common::dxf_check(&out.join("development.dxf"));
    assert_eq!(dxf["ok"], true, "{name}: {dxf}");
    let dxf_area = num(&dxf, "total_area").abs();
    assert!((dxf_area - occ_area).abs() <= 1e-5 * occ_area, "{name}: DXF area {dxf_area} vs OpenCASCADE's {occ_area}");
    Fitted { report: r, occ, dxf, out, _dir: dir }
}

#[test]
fn boxes_are_six_planar_faces_and_one_net_in_any_pose() {
    let mut cases: Vec<PathBuf> = ["box_unit.obj", "box_grid.obj", "box_tiny.obj", "box_large.obj", "box_trs.gltf", "box_matrix.gltf"]
        .iter()
        .map(|f| fixture(&format!("made/classes/{f}")))
        .collect();
    cases.push(fixture("models/trimesh/cube.glb"));
    for path in cases {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let f = fit_ok(&path, &[]);
        assert_eq!(f.kinds("planar"), 6, "{name}");
        assert_eq!(f.report["segments"].as_array().unwrap().len(), 6, "{name}");
        let faces = f.occ["faces"].as_array().unwrap();
        assert_eq!(faces.len(), 6, "{name}: {}", f.occ);
        // exact: the faces lie on the input's planes to rounding
        let dev = num(&f.report, "max_deviation") / num(&f.report, "bbox_diagonal");
        assert!(dev < 1e-6, "{name}: relative deviation {dev}");
        // one connected net (a cross of six rectangles) where the faces have no
        // interior vertex; gridded faces may be cut into a few pieces
        let pieces = f.dxf["pieces"].as_array().unwrap().len();
        if name.contains("grid") {
            assert!(pieces <= 6, "{name}: {}", f.dxf);
        } else {
            assert_eq!(pieces, 1, "{name}: {}", f.dxf);
        }
        if name.ends_with(".obj") {
            let a = obj_area(&path);
            assert!((num(&f.report, "area_3d") - a).abs() <= 1e-9 * a, "{name}: area {} vs the mesh's {a}", f.report["area_3d"]);
        }
    }
}

#[test]
fn box_under_gltf_transforms_keeps_its_transformed_size() {
    // box 1 x 2 x 0.5, scaled (2, 0.5, 3) then turned: faces 2·(ab + bc + ca) with
    // a = 2, b = 1, c = 1.5
    let f = fit_ok(&fixture("made/classes/box_trs.gltf"), &[]);
    let exact = 2.0 * (2.0 * 1.0 + 1.0 * 1.5 + 1.5 * 2.0);
    assert!((num(&f.report, "area_3d") - exact).abs() < 1e-5 * exact, "{}", f.report["area_3d"]);
    // matrix = R · diag(0.25, 4, 1.5): a = 0.25, b = 8, c = 0.75
    let f = fit_ok(&fixture("made/classes/box_matrix.gltf"), &[]);
    let exact = 2.0 * (0.25 * 8.0 + 8.0 * 0.75 + 0.75 * 0.25);
    assert!((num(&f.report, "area_3d") - exact).abs() < 1e-5 * exact, "{}", f.report["area_3d"]);
    // the other order: the child's rotation under the parent's scale (2, 0.5, 3), a
    // shear: the box becomes a parallelepiped with edges M·(1, 0, 0), M·(0, 2, 0),
    // M·(0, 0, 0.5), M = S · R, still six planes and one net
    let f = fit_ok(&fixture("made/classes/box_sheared.gltf"), &[]);
    let (s, c) = 0.35f64.sin_cos();
    let (x, y, z, w) = (s * 0.6, 0.0, s * 0.8, c);
    let r = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ];
    let scale = [2.0, 0.5, 3.0];
    let edge = |e: [f64; 3]| -> [f64; 3] { [0, 1, 2].map(|i| scale[i] * (r[i][0] * e[0] + r[i][1] * e[1] + r[i][2] * e[2])) };
    let (u, v, t) = (edge([1.0, 0.0, 0.0]), edge([0.0, 2.0, 0.0]), edge([0.0, 0.0, 0.5]));
    let par =
        |a: [f64; 3], b: [f64; 3]| ((a[1] * b[2] - a[2] * b[1]).powi(2) + (a[2] * b[0] - a[0] * b[2]).powi(2) + (a[0] * b[1] - a[1] * b[0]).powi(2)).sqrt();
    let exact = 2.0 * (par(u, v) + par(v, t) + par(t, u));
    assert_eq!(f.kinds("planar"), 6, "{}", f.report["segments"]);
    assert!((num(&f.report, "area_3d") - exact).abs() < 1e-5 * exact, "{} vs {exact}", f.report["area_3d"]);
    assert_eq!(f.dxf["pieces"].as_array().unwrap().len(), 1, "{}", f.dxf);
    let ezdxf = num(&f.dxf, "total_area").abs();
    assert!((ezdxf - exact).abs() < 1e-5 * exact, "the net's area {ezdxf} vs {exact}");
}

#[test]
fn prisms_are_planar_facets_or_a_band_and_never_fold() {
    for n in [6usize, 12, 32, 64] {
        let path = fixture(&format!("made/classes/prism_{n}.obj"));
        let a = obj_area(&path);
        // default tolerance: 2e-4 of the diagonal, 6.9e-4. A smooth band through the
        // vertices lies off the facets by the sagitta r(1 − cos π/n): 0.13 at n = 6,
        // 4.8e-3 at 32, 1.2e-3 at 64, above the tolerance each time, so the facets
        // are the answer (the coverage check measures the facets, not only the
        // vertices, which all lie on the caps' rims)
        let f = fit_ok(&path, &[]);
        let a3 = num(&f.report, "area_3d");
        assert_eq!(f.kinds("planar"), n + 2, "prism {n}: {}", f.report["segments"]);
        assert!((a3 - a).abs() <= 1e-9 * a, "prism {n}: area {a3} vs the mesh's {a}");
        assert_eq!(f.dxf["pieces"].as_array().unwrap().len(), 1, "prism {n}: one net");
        // a loose tolerance: still no fold, the area the input's within the sagitta
        {
            let tol = "0.02";
            let f = fit_ok(&path, &["--tolerance", tol]);
            let a3 = num(&f.report, "area_3d");
            assert!((a3 - a).abs() <= 0.02 * a, "prism {n} at {tol}: area {a3} vs the mesh's {a}");
            if n == 64 {
                // the sagitta 1.2e-3 is within 0.02: a smooth band, the cylinder's area,
                // a little more than the polygon's (π/n / sin(π/n) = 1 + 4e-4)
                assert!(f.kinds("developable") >= 1, "prism {n} at {tol}: {}", f.report["segments"]);
                assert!(a3 >= a && a3 <= a * 1.001, "prism {n} at {tol}: area {a3} vs the mesh's {a}");
            }
        }
    }
}

#[test]
fn faceted_open_cylinders_never_fold() {
    for n in [8usize, 32, 64] {
        let path = fixture(&format!("made/classes/band_{n}.obj"));
        let a = obj_area(&path);
        let f = fit_ok(&path, &[]);
        let a3 = num(&f.report, "area_3d");
        assert!(a3 >= a * (1.0 - 1e-9) && a3 <= a * 1.01, "band {n}: area {a3} vs the mesh's {a}");
        if n <= 32 {
            // sagitta above the tolerance: the facets, exactly
            assert_eq!(f.kinds("planar"), n, "band {n}");
        }
        assert_eq!(f.dxf["pieces"].as_array().unwrap().len(), 1, "band {n}");
    }
}

/// Closed developables with sharp edge arcs. Every vertex of an oloid's hull lies on
/// one of its two edge arcs, and the crease there fades to 0° at the arcs' ends; a
/// sphericon's rims end in the apexes of the other half's cones. Each must come out
/// within the tolerance without a fold, whole (the hull's area), in one net: planar
/// facets where no smooth piece meets the tolerance over the facets (not only at
/// the vertices), curved pieces where one does.
#[test]
fn oloids_and_sphericons_are_facets_or_pieces_and_never_fold() {
    for name in ["oloid_24", "oloid_96", "oloid_384", "oloid_96_turned", "sphericon_12", "sphericon_48"] {
        let path = fixture(&format!("made/classes/{name}.obj"));
        let a = obj_area(&path);
        let f = fit_ok(&path, &[]);
        let a3 = num(&f.report, "area_3d");
        let segs = f.report["segments"].as_array().unwrap().len();
        let (planar, curved) = (f.kinds("planar"), f.kinds("developable"));
        assert_eq!(planar + curved, segs, "{name}: {}", f.report["segments"]);
        // facets are the mesh's own triangles; a smooth piece through the arcs'
        // points bulges out by its sagitta
        let area_rel = if curved == 0 { 1e-9 } else { 2e-3 };
        assert!((a3 - a).abs() <= area_rel * a, "{name}: area {a3} vs the hull's {a} ({planar} planar, {curved} curved)");
        // the oloid of unit circles has the unit sphere's area, 4π; its hulls come close
        if name.starts_with("oloid") && name != "oloid_96_turned" {
            let four_pi = 4.0 * std::f64::consts::PI;
            assert!((a3 - four_pi).abs() < 0.01 * four_pi, "{name}: {a3}");
        }
        assert_eq!(f.dxf["pieces"].as_array().unwrap().len(), 1, "{name}: one net ({planar} planar, {curved} curved)");
        assert_eq!(f.occ["faces"].as_array().unwrap().len(), segs, "{name}");
    }
}

/// Square-to-round and rectangle-to-round transitions: four planar triangles and four
/// oblique cone fans whose apexes are the square's corners (centred and off-centre
/// circles, 24 to 96 fan triangles a quarter, fans cut along their rulings into rows
/// of slivers, a duct of 400 mm turned and moved). Each fan is one cone through its corner (its curve of regression the
/// corner itself, on the data's boundary), joined G1 to the planar triangles along
/// the shared rulings, and the whole transition unrolls into one piece.
#[test]
fn square_and_rectangle_to_round_transitions_are_cones_through_their_corners() {
    for name in ["s2r_24.obj", "s2r_96.obj", "s2r_offset.obj", "r2r_offset.obj", "s2r_turned.obj"] {
        let path = fixture(&format!("made/classes/{name}"));
        // (make_mesh_classes.py writes the four corners first)
        let mut corners: Vec<[f64; 3]> = std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .take(4)
            .map(|l| {
                let c: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                [c[0], c[1], c[2]]
            })
            .collect();
        let a = obj_area(&path);
        let f = fit_ok(&path, &[]);
        let r = &f.report;
        assert_eq!((f.kinds("planar"), f.kinds("developable")), (4, 4), "{name}: {}", r["segments"]);
        // the cones' apexes are the four corners: the fit's frame sits on its apex
        let mut apexes: Vec<[f64; 3]> = r["segments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["kind"] == "developable")
            .map(|s| {
                let o = &s["frame"]["origin"];
                [0, 1, 2].map(|k| o[k].as_f64().unwrap())
            })
            .collect();
        apexes.sort_by(|p, q| p.partial_cmp(q).unwrap());
        corners.sort_by(|p, q| p.partial_cmp(q).unwrap());
        let diag = num(r, "bbox_diagonal");
        for (p, c) in apexes.iter().zip(&corners) {
            assert!((0..3).all(|k| (p[k] - c[k]).abs() < 1e-12 * diag), "{name}: apex {p:?} is not the corner {c:?}");
        }
        // every shared ruling joined (G1, fixed boundary planes), one piece: one seam.
        // (s2r_offset's planar triangles meet the fans' rows of slivers in T-junctions:
        // they share no mesh edge, so nothing is joined and each face is its own piece)
        let joins = r["ruling_joins"].as_array().unwrap();
        let pieces = f.dxf["pieces"].as_array().unwrap().len();
        if name == "s2r_offset.obj" {
            assert!(joins.is_empty() && pieces == 8, "{name}: {joins:?}, {pieces} pieces");
        } else {
            assert_eq!(joins.len(), 8, "{name}: {joins:?}");
            assert!(joins.iter().all(|j| j["joined"] == true), "{name}: {joins:?}");
            assert_eq!(pieces, 1, "{name}: one connected pattern: {}", f.dxf);
            let notes = r["notes"].to_string();
            assert!(!notes.contains("was not made"), "{name}: {notes}");
        }
        // the cones lie between the fans' chords and the circle: the area within the
        // chords' sagitta of the mesh's
        let a3 = num(r, "area_3d");
        assert!((a3 - a).abs() <= 2e-4 * a, "{name}: area {a3} vs the mesh's {a}");
        // OpenCASCADE: four planes and four developable B-spline faces
        let faces = f.occ["faces"].as_array().unwrap();
        let planes = faces.iter().filter(|x| x["type"] == "Plane").count();
        let splines: Vec<&Value> = faces.iter().filter(|x| x["type"] == "BSplineSurface").collect();
        assert_eq!((planes, splines.len()), (4, 4), "{name}: {}", f.occ);
        for s in splines {
            if let Some(k) = s["gaussian_curvature_max_abs"].as_f64() {
                assert!(k < 1e-6, "{name}: K = {k} on a cone face");
            }
        }
    }
}

/// A transition's fans are cones at any tolerance their chords allow, and facets below
/// that: never a fold, always one piece.
#[test]
fn square_to_round_fans_are_cones_or_facets_by_the_tolerance() {
    let path = fixture("made/classes/s2r_24.obj");
    // the fans' chords lie r (1 − cos(π/96)) = 3.7e-4 inside the circle: at a tolerance
    // below that the facets are the answer
    let tight = fit_ok(&path, &["--tolerance", "1e-4"]);
    assert_eq!(tight.kinds("developable"), 0, "{}", tight.report["segments"]);
    assert_eq!(tight.kinds("planar"), 100);
    assert_eq!(tight.dxf["pieces"].as_array().unwrap().len(), 1);
    // (three times the default: the pattern's outline is thinned to a quarter of the
    // tolerance, and fit_ok holds its polygons' area to 1e-5 of the faces')
    let loose = fit_ok(&path, &["--tolerance", "0.002"]);
    assert_eq!((loose.kinds("planar"), loose.kinds("developable")), (4, 4), "{}", loose.report["segments"]);
    assert_eq!(loose.dxf["pieces"].as_array().unwrap().len(), 1);
}

#[test]
fn cylinder_between_planar_rings_fits_as_a_band_and_two_rings() {
    let path = fixture("made/classes/ringed_cylinder.obj");
    let a = obj_area(&path);
    let f = fit_ok(&path, &[]);
    assert_eq!(f.kinds("planar"), 2, "{}", f.report["segments"]);
    assert!(f.kinds("developable") >= 1);
    let a3 = num(&f.report, "area_3d");
    assert!((a3 - a).abs() <= 1e-3 * a, "area {a3} vs the mesh's {a}");
    // the band (h 3 between the rings, its pieces joined) unrolls to a rectangle with
    // straight edges: its outline fills its box (pieces are laid out by quarter
    // turns) within the tolerance along its perimeter
    let tol = num(&f.report, "tolerance");
    let band: Vec<&Value> = f.dxf["pieces"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| {
            let b = &p["bbox"];
            let (w, h) = (b[2].as_f64().unwrap() - b[0].as_f64().unwrap(), b[3].as_f64().unwrap() - b[1].as_f64().unwrap());
            (w.min(h) - 3.0).abs() < 0.01
        })
        .collect();
    assert_eq!(band.len(), 1, "{}", f.dxf);
    let b = &band[0]["bbox"];
    let (w, h) = (b[2].as_f64().unwrap() - b[0].as_f64().unwrap(), b[3].as_f64().unwrap() - b[1].as_f64().unwrap());
    let (area, perimeter) = (num(band[0], "area").abs(), num(band[0], "perimeter"));
    assert!((w * h - area).abs() <= tol * perimeter, "the band's outline is no rectangle: {w} x {h} against its area {area}");
    assert!((w.min(h) - 3.0).abs() <= tol && (w.max(h) - std::f64::consts::TAU).abs() <= 0.01, "{w} x {h}");
}

/// The distance of `p` from the cone of fixtures/made/noisy_cone.obj (apex at the
/// origin, axis x, half-angle 20°): |r cos α − x sin α| with r the distance from the axis.
fn from_clean_cone(p: [f64; 3]) -> f64 {
    let a = 20f64.to_radians();
    (p[1].hypot(p[2]) * a.cos() - p[0] * a.sin()).abs()
}

#[test]
fn noisy_cone_fits_at_default_settings_and_follows_the_cone_not_the_noise() {
    let f = fit_ok(&fixture("made/noisy_cone.obj"), &[]);
    let r = &f.report;
    let diag = num(r, "bbox_diagonal");
    // the fixture's noise: σ = 1e-3 of the clean cone's diagonal (≈ the noisy one's)
    let sigma = 1e-3 * diag;
    assert_eq!(r["tolerance_source"], "noise", "{}", r["notes"]);
    let noise = num(r, "noise_estimate");
    assert!(noise > 0.6 * sigma && noise < 1.4 * sigma, "noise estimate {noise} vs σ {sigma}");
    assert!(r["notes"].as_array().unwrap().iter().any(|n| n.as_str().unwrap().contains("noisy")), "{}", r["notes"]);
    // curved pieces only: no planar islands on a cone
    assert_eq!(f.kinds("planar"), 0, "{}", r["segments"]);
    // the deviation from the noisy points cannot be below the noise itself (the
    // largest of ~2800 Gaussian deviations is ≈ 3.5σ)
    let dev = num(r, "max_deviation");
    assert!(dev >= 2.5 * sigma, "deviation {dev} below what σ = {sigma} allows");
    // the fitted surface lies on the clean cone: its tessellation's vertices, which are
    // points of the surface (on the faces' outlines, at both ends of each ruling the
    // faces are cut along)...
    let obj = std::fs::read_to_string(f.out.join("surface.obj")).unwrap();
    let v: Vec<[f64; 3]> = obj
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let c: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect();
    let worst = v.iter().map(|p| from_clean_cone(*p)).fold(0.0f64, f64::max);
    assert!(worst <= 1.5e-3 * diag, "the fitted surface is {} of the diagonal from the clean cone", worst / diag);
    // ...and inside, the triangles' centroids, which lie within 8/9 of the chord
    // tolerance (a quarter of the fit's) of the fitted surface
    let chord = num(r, "tolerance") / 4.0;
    let centroids = obj.lines().filter_map(|l| l.strip_prefix("f ")).map(|l| {
        let ids: Vec<usize> = l.split_whitespace().map(|w| w.split('/').next().unwrap().parse::<usize>().unwrap() - 1).collect();
        [0, 1, 2].map(|k| ids.iter().map(|&i| v[i][k]).sum::<f64>() / 3.0)
    });
    let inside = centroids.map(from_clean_cone).fold(0.0f64, f64::max);
    assert!(inside <= 1.5e-3 * diag + 8.0 / 9.0 * chord, "the tessellation's triangles are {} of the diagonal from the clean cone", inside / diag);
}

#[test]
fn non_developable_controls_stay_refused_with_the_noise_retry() {
    // the noise-based retry must not turn a sphere, a saddle or a torus into a success
    for rel in
        ["models/trimesh/ico4.obj", "models/compas/hypar.obj", "made/hypar.obj", "models/openmaterial/torus_gold.gltf", "models/openmaterial/sphere_gold.gltf"]
    {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let inp = fixture(rel);
        let (code, _, stderr) = common::torse(&["fit", inp.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert_eq!(code, 1, "{rel}: {stderr}");
        assert!(!out.join("surface.step").exists(), "{rel}: a refusal wrote a surface");
        let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        assert_eq!(r["status"], "not developable", "{rel}");
        // figures in a refusal are true too: no area beyond the input's
        let a3 = num(&r, "area_3d");
        assert!(a3.is_finite() && a3 >= 0.0, "{rel}: area_3d {a3}");
    }
}

#[test]
fn partial_writes_the_pieces_that_fit_and_lists_the_refused_ones() {
    // a box whose top is a dome: the five planes fit, the dome is not developable;
    // with --partial the planes are written and the dome is listed
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let inp = fixture("made/classes/domed_box.obj");
    let (code, _, stderr) = common::torse(&["fit", inp.to_str().unwrap(), "-o", out.to_str().unwrap(), "--partial"]);
    assert_eq!(code, 3, "{stderr}");
    assert!(stderr.contains("partial result"), "{stderr}");
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "partial");
    let segs = r["segments"].as_array().unwrap();
    let refused: Vec<&Value> = segs.iter().filter(|s| s["kind"] == "refused").collect();
    let written: Vec<&Value> = segs.iter().filter(|s| s["kind"] != "refused").collect();
    assert!(!refused.is_empty(), "{r}");
    assert!(written.iter().filter(|s| s["kind"] == "planar").count() >= 5, "{r}");
    let tol = num(&r, "tolerance");
    for s in &refused {
        assert!(s["refusal"].is_string() && num(s, "max_deviation") > tol, "{s}");
    }
    for s in &written {
        assert!(num(s, "max_deviation") <= tol, "{s}");
    }
    // what was written is what the report says: OpenCASCADE's area of surface.step
    // is the written pieces' area, and so is the development's
    let occ = common::occ_check(&out.join("surface.step"));
    assert_eq!(occ["ok"], true, "{occ}");
    let written_area: f64 = written.iter().map(|s| num(s, "area_3d")).sum();
    let occ_area = num(&occ, "total_area");
    assert!((occ_area - written_area).abs() <= 1e-6 * occ_area, "OpenCASCADE {occ_area} vs the written pieces' {written_area}");
    assert!((num(&r, "area_flat") - written_area).abs() <= 1e-5 * written_area, "{}", r["area_flat"]);
    // four sides of 2 x 1 and the 2 x 2 bottom
    assert!((written_area - 12.0).abs() <= 1e-6 * 12.0, "{written_area}");
    // without the flag the input is refused whole
    let out2 = dir.path().join("out2");
    let (code, _, _) = common::torse(&["fit", inp.to_str().unwrap(), "-o", out2.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(!out2.join("surface.step").exists());
}

/// A faceted cone as OBJ text: apex, `n` rim points on a circle of radius `r` at
/// depth `h` below it (turned by `tilt` about x), with its base disk's fan or open.
fn faceted_cone(n: usize, r: f64, h: f64, tilt: f64, base: bool) -> String {
    let turn = |p: [f64; 3]| [p[0], p[1] * tilt.cos() - p[2] * tilt.sin(), p[1] * tilt.sin() + p[2] * tilt.cos()];
    let mut s = String::new();
    let mut v = |p: [f64; 3]| {
        let q = turn(p);
        s.push_str(&format!("v {:.12} {:.12} {:.12}\n", q[0] + 3.0, q[1] - 1.0, q[2] + 2.0));
    };
    v([0.0, 0.0, h]);
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        v([r * a.cos(), r * a.sin(), 0.0]);
    }
    v([0.0, 0.0, 0.0]);
    for k in 0..n {
        s.push_str(&format!("f 1 {} {}\n", k + 2, (k + 1) % n + 2));
        if base {
            s.push_str(&format!("f {} {} {}\n", n + 2, (k + 1) % n + 2, k + 2));
        }
    }
    s
}

#[test]
fn faceted_cones_with_their_apex_inside_unroll_as_their_facets() {
    // Blender's default cone (32 sides, r 1, height 2, base disk; the MANIFEST: the
    // side unrolls to a sector of radius √5) and made ones of 8 to 64 sides, open or
    // closed, turned: no smooth cone meets the tolerance over the facets, and the
    // facets are flat but for the apex (one cut through it develops them), so they
    // are the exact answer: one net of the mesh's own area
    let dir = tempfile::tempdir().unwrap();
    let mut cases: Vec<(PathBuf, usize, f64)> = vec![(fixture("models/openmaterial/cone_gold.gltf"), 33, 0.0)];
    for (n, base, tilt) in [(8usize, true, 0.0), (24, false, 0.7), (64, true, 2.0)] {
        let path = dir.path().join(format!("cone_{n}_{base}.obj"));
        std::fs::write(&path, faceted_cone(n, 1.5, 2.5, tilt, base)).unwrap();
        cases.push((path, n + usize::from(base), 0.0));
    }
    for (path, facets, _) in &cases {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let f = fit_ok(path, &[]);
        assert_eq!(f.kinds("planar"), *facets, "{name}: {}", f.report["notes"]);
        assert_eq!(f.dxf["pieces"].as_array().unwrap().len(), 1, "{name}: one net");
        if name.ends_with(".obj") {
            let a = obj_area(path);
            let a3 = num(&f.report, "area_3d");
            assert!((a3 - a).abs() <= 1e-9 * a, "{name}: {a3} vs the mesh's {a}");
        }
        assert!(num(&f.report["development"], "max_length_error_rel") < 1e-9, "{name}: {}", f.report["development"]);
    }
    // the sector: Blender's rim points lie √5 from the apex in the pattern too
    let f = fit_ok(&cases[0].0, &[]);
    let (a_side, sector) = (num(&f.report, "area_3d") - 0.5 * 32.0 * (std::f64::consts::TAU / 32.0).sin(), 0.5 * 5.0 * 2.806);
    assert!((a_side - sector).abs() < 0.01 * sector, "side {a_side} vs the smooth cone's sector {sector}");
}

#[test]
fn a_tessellated_sphere_is_not_passed_off_as_facets() {
    // every vertex of a sphere carries a defect: none of its pieces is a faceted
    // cone, so the refusal stands (ico4 and the glTF sphere)
    for rel in ["models/trimesh/ico4.obj", "models/openmaterial/sphere_gold.gltf"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let path = fixture(rel);
        let (code, _, stderr) = common::torse(&["fit", path.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"]);
        assert_eq!(code, 1, "{rel}: {stderr}");
        assert!(!out.join("surface.step").exists(), "{rel}");
    }
}
