//! Circular cylinders and cones written as `CYLINDRICAL_SURFACE` / `CONICAL_SURFACE`
//! faces (`StepFace::Circular`) and read back by OpenCASCADE: the surface types, the
//! exact areas, the edges (circles shared with planar caps, one seam edge used twice)
//! and closed shells.
mod common;
use common::{fails, occ_check};
use serde_json::Value;
use std::f64::consts::{PI, TAU};
use std::path::Path;
use torse::circular::Circular;
use torse::geom::{cross, unit};
use torse::io::step_out::{write_step, StepFace};
use torse::mesh::LengthUnit;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn upright(origin: [f64; 3], radius: f64, semi_angle: f64) -> Circular {
    Circular { origin, axis: [0.0, 0.0, 1.0], xdir: [1.0, 0.0, 0.0], radius, semi_angle }
}

/// A surface on the tilted axis `(0.3, −0.5, 0.8)` through a far-off origin.
fn tilted(radius: f64, semi_angle: f64) -> Circular {
    let axis = unit([0.3, -0.5, 0.8]).unwrap();
    let xdir = unit(cross(axis, [1.0, 0.0, 0.0])).unwrap();
    Circular { origin: [1000.0, -2000.0, 500.0], axis, xdir, radius, semi_angle }
}

/// A parameter loop and its points.
struct Loop {
    uv: Vec<[f64; 2]>,
}

impl Loop {
    fn on(&self, c: &Circular) -> Vec<[f64; 3]> {
        self.uv.iter().map(|q| c.point(q[0], q[1])).collect()
    }
    fn reversed(mut self) -> Loop {
        self.uv.reverse();
        self
    }
}

/// The counter-clockwise boundary of `[u0, u1] × [v0, v1]` in `(u, v)` (the face on
/// its left seen from outside): circles at 96 points a turn, rulings at `nv` steps.
fn rect(u0: f64, u1: f64, v0: f64, v1: f64, nv: usize) -> Loop {
    let nu = ((u1 - u0) / TAU * 96.0).round() as usize;
    let mut uv = Vec::new();
    for i in 0..nu {
        uv.push([u0 + (u1 - u0) * i as f64 / nu as f64, v0]);
    }
    for j in 0..nv {
        uv.push([u1, v0 + (v1 - v0) * j as f64 / nv as f64]);
    }
    for i in 0..nu {
        uv.push([u1 - (u1 - u0) * i as f64 / nu as f64, v1]);
    }
    for j in 0..nv {
        uv.push([u0, v1 - (v1 - v0) * j as f64 / nv as f64]);
    }
    Loop { uv }
}

fn circular(c: Circular, same_sense: bool, loops: Vec<Loop>, name: &str) -> StepFace {
    StepFace::Circular {
        surface: c,
        same_sense,
        loops: loops.iter().map(|l| l.on(&c)).collect(),
        loops_uv: loops.into_iter().map(|l| l.uv).collect(),
        name: name.into(),
    }
}

/// The circle at `v` of `c`, 96 points from `u = 0`, counter-clockwise about the axis
/// (`ccw`) or clockwise.
fn ring(c: &Circular, v: f64, ccw: bool) -> Vec<[f64; 3]> {
    let s = if ccw { 1.0 } else { -1.0 };
    (0..96).map(|i| c.point(s * TAU * i as f64 / 96.0, v)).collect()
}

/// A planar disc at `v` of `c`, its normal `+axis` (`up`) or `−axis`.
fn cap(c: &Circular, v: f64, up: bool, name: &str) -> StepFace {
    StepFace::Planar { outline: ring(c, v, up), holes: Vec::new(), arcs: true, name: name.into() }
}

/// A square plate of side 20 about the axis at `v`, its normal `+axis` (`up`) or
/// `−axis`, with the round hole of `c` at `v`.
fn plate(c: &Circular, v: f64, up: bool, name: &str) -> StepFace {
    let y = cross(c.axis, c.xdir);
    let o = c.axis_point(v);
    let corner = |a: f64, b: f64| [0, 1, 2].map(|k| o[k] + a * c.xdir[k] + b * y[k]);
    let mut outline = vec![corner(-10.0, -10.0), corner(10.0, -10.0), corner(10.0, 10.0), corner(-10.0, 10.0)];
    if !up {
        outline.reverse();
    }
    // the hole runs against the outline: clockwise seen from the plate's normal
    StepFace::Planar { outline, holes: vec![ring(c, v, !up)], arcs: true, name: name.into() }
}

fn write(dir: &Path, name: &str, faces: &[StepFace]) -> (Value, String) {
    let file = dir.join(name);
    write_step(&file, faces, LengthUnit::Millimetre).unwrap_or_else(|e| panic!("{name}: {e}"));
    let text = std::fs::read_to_string(&file).unwrap();
    let r = occ_check(&file);
    assert_eq!(fails(&r), Vec::<String>::new(), "{name}: reader fails: {r}");
    assert_eq!(r["brep_valid"], true, "{name}: {r}");
    (r, text)
}

fn types(r: &Value) -> Vec<String> {
    r["faces"].as_array().unwrap().iter().map(|x| x["type"].as_str().unwrap().to_string()).collect()
}

fn area_of(r: &Value, ty: &str) -> Vec<f64> {
    r["faces"].as_array().unwrap().iter().filter(|x| x["type"] == ty).map(|x| f(&x["area"])).collect()
}

fn edge_count(r: &Value, ty: &str) -> u64 {
    r["edge_types"][ty].as_u64().unwrap_or(0)
}

fn count(text: &str, entity: &str) -> usize {
    text.matches(&format!("= {entity}(")).count()
}

#[test]
fn half_cylinder_is_a_cylinder_with_circles_and_lines() {
    let dir = tempfile::tempdir().unwrap();
    let c = upright([0.0; 3], 2.0, 0.0);
    let faces = [circular(c, true, vec![rect(0.0, PI, 0.0, 10.0, 5)], "half")];
    let (r, text) = write(dir.path(), "half.step", &faces);
    assert_eq!(types(&r), ["Cylinder"], "{r}");
    let want = PI * 2.0 * 10.0;
    let got = f(&r["faces"][0]["area"]);
    eprintln!("half cylinder: OCC {got}, exact {want}, rel {:.2e}", rel(got, want));
    assert!(rel(got, want) <= 1e-9, "area {got} vs {want}");
    assert_eq!(edge_count(&r, "Circle"), 2, "{r}");
    assert_eq!(edge_count(&r, "Line"), 2, "{r}");
    assert_eq!(count(&text, "CYLINDRICAL_SURFACE"), 1);
    assert!(text.contains("CYLINDRICAL_SURFACE('', #") && text.contains(", 2.0);"));
}

#[test]
fn closed_cylinder_shares_its_circles_with_the_caps() {
    let dir = tempfile::tempdir().unwrap();
    let c = upright([0.0; 3], 2.0, 0.0);
    let faces = [circular(c, true, vec![rect(0.0, TAU, 0.0, 10.0, 5)], "side"), cap(&c, 0.0, false, "bottom"), cap(&c, 10.0, true, "top")];
    let (r, text) = write(dir.path(), "can.step", &faces);
    assert_eq!(types(&r), ["Cylinder", "Plane", "Plane"], "{r}");
    assert_eq!(r["free_edges"], 0, "{r}");
    assert_eq!(r["circle_edges"], 2, "{r}");
    assert_eq!(edge_count(&r, "Line"), 1, "the seam: {r}");
    assert_eq!(r["shells"], 1, "{r}");
    let side = area_of(&r, "Cylinder")[0];
    let want_side = TAU * 2.0 * 10.0;
    let total = f(&r["total_area"]);
    let want = want_side + 2.0 * PI * 4.0;
    eprintln!("closed cylinder: side OCC {side} exact {want_side}; total OCC {total} exact {want} (rel {:.2e})", rel(total, want));
    assert!(rel(side, want_side) <= 1e-9);
    assert!(rel(total, want) <= 1e-9);
    // one seam line, two circles, in the file
    assert_eq!(count(&text, "EDGE_CURVE"), 3, "{text}");
    assert_eq!(count(&text, "CIRCLE"), 2);
}

#[test]
fn hole_wall_faces_the_axis() {
    let dir = tempfile::tempdir().unwrap();
    let c = upright([0.0; 3], 2.0, 0.0);
    let faces = [plate(&c, 10.0, true, "top"), plate(&c, 0.0, false, "bottom"), circular(c, false, vec![rect(0.0, TAU, 0.0, 10.0, 5).reversed()], "wall")];
    let (r, text) = write(dir.path(), "hole.step", &faces);
    assert_eq!(types(&r), ["Plane", "Plane", "Cylinder"], "{r}");
    let wall = area_of(&r, "Cylinder")[0];
    let want_wall = TAU * 2.0 * 10.0;
    let plates: f64 = area_of(&r, "Plane").iter().sum();
    let want_plates = 2.0 * (400.0 - PI * 4.0);
    eprintln!("hole wall: OCC {wall} exact {want_wall}; plates OCC {plates} exact {want_plates}");
    assert!(rel(wall, want_wall) <= 1e-9);
    assert!(rel(plates, want_plates) <= 1e-9);
    // the holes' circles are the wall's; only the plates' outlines are free
    assert_eq!(r["circle_edges"], 2, "{r}");
    assert_eq!(r["free_edges"], 8, "{r}");
    assert!(text.contains("ADVANCED_FACE('wall', ") && text.contains(".F.)"), "{text}");
}

/// The side of `c` over `v ∈ [v0, v1]`, a full turn, and its two caps.
fn closed_solid(c: Circular, v0: f64, v1: f64) -> Vec<StepFace> {
    vec![circular(c, true, vec![rect(0.0, TAU, v0, v1, 4)], "side"), cap(&c, v0, false, "bottom"), cap(&c, v1, true, "top")]
}

#[test]
fn frustum_is_a_closed_cone() {
    let dir = tempfile::tempdir().unwrap();
    let alpha = 0.2f64.atan();
    let c = upright([0.0; 3], 2.0, alpha);
    let (r, text) = write(dir.path(), "frustum.step", &closed_solid(c, 0.0, 10.0));
    assert_eq!(types(&r), ["Cone", "Plane", "Plane"], "{r}");
    assert_eq!(r["free_edges"], 0, "{r}");
    assert_eq!(r["circle_edges"], 2, "{r}");
    let slant = (10.0f64 * 10.0 + 2.0 * 2.0).sqrt();
    let want_side = PI * (2.0 + 4.0) * slant;
    let side = area_of(&r, "Cone")[0];
    let mut caps = area_of(&r, "Plane");
    caps.sort_by(f64::total_cmp);
    eprintln!("frustum: side OCC {side} exact {want_side} (rel {:.2e}); caps OCC {caps:?} exact [{}, {}]", rel(side, want_side), PI * 4.0, PI * 16.0);
    assert!(rel(side, want_side) <= 1e-9);
    assert!(rel(caps[0], PI * 4.0) <= 1e-9 && rel(caps[1], PI * 16.0) <= 1e-9);
    assert!(text.contains(&format!(", 2.0, {alpha:?});")), "semi-angle in radians: {text}");
}

#[test]
fn pointed_cone_with_its_base() {
    let dir = tempfile::tempdir().unwrap();
    let alpha = 0.4f64.atan();
    // apex at the origin (r = 0 at v = 0), base radius 4 at v = 10
    let c = upright([0.0; 3], 0.0, alpha);
    // apex, the seam up at u = 2π, the base circle back to u = 0, the seam down
    let mut uv = vec![[0.0, 0.0]];
    for j in 1..5 {
        uv.push([TAU, 10.0 * j as f64 / 5.0]);
    }
    for i in 0..96 {
        uv.push([TAU - TAU * i as f64 / 96.0, 10.0]);
    }
    for j in 0..4 {
        uv.push([0.0, 10.0 - 2.5 * j as f64]);
    }
    let faces = [circular(c, true, vec![Loop { uv }], "cone"), cap(&c, 10.0, true, "base")];
    let (r, _) = write(dir.path(), "pointed.step", &faces);
    assert_eq!(types(&r), ["Cone", "Plane"], "{r}");
    // (OpenCASCADE closes the cone's parameter rectangle at the apex with a degenerate
    // edge of its own, which occ_check does not count)
    assert_eq!(r["free_edges"], 0, "{r}");
    let want = PI * 4.0 * (16.0f64 + 100.0).sqrt();
    let got = area_of(&r, "Cone")[0];
    eprintln!("pointed cone: OCC {got} exact {want} (rel {:.2e}); base OCC {} exact {}", rel(got, want), area_of(&r, "Plane")[0], PI * 16.0);
    assert!(rel(got, want) <= 1e-9);
    assert!(rel(area_of(&r, "Plane")[0], PI * 16.0) <= 1e-9);
}

#[test]
fn oblique_cut_is_a_spline_edge_on_a_cylinder() {
    let dir = tempfile::tempdir().unwrap();
    let c = upright([0.0; 3], 2.0, 0.0);
    let mut uv = Vec::new();
    for i in 0..48 {
        uv.push([PI * i as f64 / 48.0, 0.0]);
    }
    for j in 0..5 {
        uv.push([PI, 5.0 * j as f64 / 5.0]);
    }
    // an odd count: two samples at one height either side of the top at u = π/2
    let n = 63;
    for i in 0..n {
        let u = PI - PI * i as f64 / n as f64;
        uv.push([u, 5.0 + 2.0 * u.sin()]);
    }
    for j in 0..5 {
        uv.push([0.0, 5.0 - 5.0 * j as f64 / 5.0]);
    }
    let faces = [circular(c, true, vec![Loop { uv }], "cut")];
    let (r, text) = write(dir.path(), "cut.step", &faces);
    assert_eq!(types(&r), ["Cylinder"], "{r}");
    assert_eq!(edge_count(&r, "BSplineCurve"), 1, "{r}");
    assert_eq!(edge_count(&r, "Circle"), 1, "{r}");
    assert_eq!(edge_count(&r, "Line"), 2, "{r}");
    let want = 2.0 * (5.0 * PI + 4.0);
    let got = f(&r["faces"][0]["area"]);
    eprintln!("oblique cut: OCC {got} exact {want} (rel {:.2e})", rel(got, want));
    assert!(rel(got, want) <= 1e-6, "{got} vs {want}");
    assert_eq!(count(&text, "B_SPLINE_CURVE_WITH_KNOTS"), 1);
    // the part above the cut, its loop from the cut's other end: one spline edge
    // for both, and together the half cylinder
    let mut uv: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let u = PI * i as f64 / n as f64;
            [u, 5.0 + 2.0 * u.sin()]
        })
        .collect();
    for j in 0..5 {
        uv.push([PI, 5.0 + j as f64]);
    }
    for i in 0..48 {
        uv.push([PI - PI * i as f64 / 48.0, 10.0]);
    }
    for j in 0..5 {
        uv.push([0.0, 10.0 - j as f64]);
    }
    let both = [faces[0].clone(), circular(c, true, vec![Loop { uv }], "above")];
    let (r, _) = write(dir.path(), "cut_both.step", &both);
    assert_eq!(types(&r), ["Cylinder", "Cylinder"], "{r}");
    assert_eq!(edge_count(&r, "BSplineCurve"), 1, "{r}");
    assert_eq!(r["free_edges"], 6, "{r}");
    let (total, want) = (f(&r["total_area"]), 20.0 * PI);
    eprintln!("both sides of the cut: total OCC {total} exact {want} (rel {:.2e})", rel(total, want));
    assert!(rel(total, want) <= 1e-9);
}

#[test]
fn tilted_far_cylinder_and_countersunk_hole() {
    let dir = tempfile::tempdir().unwrap();
    // a closed cylinder, outward
    let c = tilted(3.0, 0.0);
    let (r, text) = write(dir.path(), "tilted_can.step", &closed_solid(c, -2.0, 10.0));
    assert_eq!(types(&r), ["Cylinder", "Plane", "Plane"], "{r}");
    assert_eq!(r["free_edges"], 0, "{r}");
    let (side, want_side) = (area_of(&r, "Cylinder")[0], TAU * 3.0 * 12.0);
    let (total, want) = (f(&r["total_area"]), want_side + 2.0 * PI * 9.0);
    eprintln!("tilted cylinder: side OCC {side} exact {want_side}; total OCC {total} exact {want} (rel {:.2e})", rel(total, want));
    assert!(rel(side, want_side) <= 1e-9 && rel(total, want) <= 1e-9);
    assert!(text.contains("CYLINDRICAL_SURFACE"));
    // a conical hole wall, inward, between two plates: radius 2 at v = 0, 3 at v = 5
    let k = tilted(2.0, 0.2f64.atan());
    let faces = [plate(&k, 5.0, true, "top"), plate(&k, 0.0, false, "bottom"), circular(k, false, vec![rect(0.0, TAU, 0.0, 5.0, 3).reversed()], "countersink")];
    let (r, text) = write(dir.path(), "tilted_hole.step", &faces);
    assert_eq!(types(&r), ["Plane", "Plane", "Cone"], "{r}");
    assert_eq!(r["circle_edges"], 2, "{r}");
    assert_eq!(r["free_edges"], 8, "{r}");
    let want_wall = k.area_of_rect(0.0, TAU, 0.0, 5.0);
    let wall = area_of(&r, "Cone")[0];
    let plates: f64 = area_of(&r, "Plane").iter().sum();
    let want_plates = 2.0 * 400.0 - PI * 4.0 - PI * 9.0;
    eprintln!("tilted countersink: wall OCC {wall} exact {want_wall} (rel {:.2e}); plates OCC {plates} exact {want_plates}", rel(wall, want_wall));
    assert!(rel(wall, want_wall) <= 1e-9);
    assert!(rel(plates, want_plates) <= 1e-9);
    assert!(text.contains("CONICAL_SURFACE") && text.contains(".F.)"));
}

#[test]
fn bad_circular_faces_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.step");
    let c = upright([0.0; 3], 2.0, 0.0);
    let good = || circular(c, true, vec![rect(0.0, PI, 0.0, 10.0, 2)], "bad one");
    let with = |edit: &dyn Fn(&mut StepFace)| {
        let mut face = good();
        edit(&mut face);
        face
    };
    let cases: Vec<(&str, StepFace)> = vec![
        (
            "nan point",
            with(&|fc| {
                if let StepFace::Circular { loops, .. } = fc {
                    loops[0][3][1] = f64::NAN
                }
            }),
        ),
        (
            "one point",
            with(&|fc| {
                if let StepFace::Circular { loops, loops_uv, .. } = fc {
                    loops[0].truncate(1);
                    loops_uv[0].truncate(1)
                }
            }),
        ),
        (
            "uv length",
            with(&|fc| {
                if let StepFace::Circular { loops_uv, .. } = fc {
                    loops_uv[0].pop();
                }
            }),
        ),
        (
            "uv loops",
            with(&|fc| {
                if let StepFace::Circular { loops_uv, .. } = fc {
                    loops_uv.clear()
                }
            }),
        ),
        (
            "radius",
            with(&|fc| {
                if let StepFace::Circular { surface, .. } = fc {
                    surface.radius = 0.0
                }
            }),
        ),
        (
            "angle",
            with(&|fc| {
                if let StepFace::Circular { surface, .. } = fc {
                    surface.semi_angle = PI / 2.0
                }
            }),
        ),
        (
            "negative angle",
            with(&|fc| {
                if let StepFace::Circular { surface, .. } = fc {
                    surface.semi_angle = -0.1
                }
            }),
        ),
        (
            "axis",
            with(&|fc| {
                if let StepFace::Circular { surface, .. } = fc {
                    surface.axis = [0.0, 0.0, 2.0]
                }
            }),
        ),
        (
            "off the surface",
            with(&|fc| {
                if let StepFace::Circular { loops, .. } = fc {
                    loops[0][3][0] += 0.1
                }
            }),
        ),
        (
            "no loops",
            with(&|fc| {
                if let StepFace::Circular { loops, loops_uv, .. } = fc {
                    loops.clear();
                    loops_uv.clear()
                }
            }),
        ),
    ];
    for (what, face) in cases {
        match write_step(&file, &[face], LengthUnit::Millimetre) {
            Err(torse::error::Error::Geometry(m)) => assert!(m.contains("bad one"), "{what}: {m}"),
            other => panic!("{what}: {other:?}"),
        }
    }
}

#[test]
fn closed_half_cylinder_shares_arcs_and_lines_with_planes() {
    let dir = tempfile::tempdir().unwrap();
    let c = upright([0.0; 3], 2.0, 0.0);
    // a half disc at height z, counter-clockwise seen from +z: the arc u ∈ [0, π], then
    // the diameter back in four steps
    let half_disc = |z: f64, up: bool, name: &str| {
        let mut pts: Vec<[f64; 3]> = (0..=48).map(|i| c.point(PI * i as f64 / 48.0, z)).collect();
        pts.extend((1..4).map(|i| [-2.0 + i as f64, 0.0, z]));
        if !up {
            pts.reverse();
        }
        StepFace::Planar { outline: pts, holes: Vec::new(), arcs: true, name: name.into() }
    };
    let flat = StepFace::Planar {
        outline: vec![[2.0, 0.0, 0.0], [2.0, 0.0, 5.0], [2.0, 0.0, 10.0], [-2.0, 0.0, 10.0], [-2.0, 0.0, 5.0], [-2.0, 0.0, 0.0]],
        holes: Vec::new(),
        arcs: true,
        name: "flat".into(),
    };
    let faces = [circular(c, true, vec![rect(0.0, PI, 0.0, 10.0, 5)], "half"), half_disc(0.0, false, "bottom"), half_disc(10.0, true, "top"), flat];
    let (r, _) = write(dir.path(), "half_solid.step", &faces);
    assert_eq!(types(&r), ["Cylinder", "Plane", "Plane", "Plane"], "{r}");
    assert_eq!(r["free_edges"], 0, "{r}");
    assert_eq!(edge_count(&r, "Circle"), 2, "{r}");
    assert_eq!(edge_count(&r, "Line"), 4, "{r}");
    let (total, want) = (f(&r["total_area"]), 20.0 * PI + 4.0 * PI + 40.0);
    eprintln!("closed half cylinder: total OCC {total} exact {want} (rel {:.2e})", rel(total, want));
    assert!(rel(total, want) <= 1e-9);
}

#[test]
fn free_hole_loops_are_spline_edges() {
    // an inner loop that is an ellipse in (u, v), clockwise (the face on its left seen
    // from outside): its area on the surface is known exactly, r·πab on a cylinder and
    // (r + v_c tan α)/cos α · πab on a cone (the area element is linear in v)
    let dir = tempfile::tempdir().unwrap();
    let (a, b, uc, vc) = (0.3, 1.0, PI / 2.0, 5.0);
    let hole = Loop {
        uv: (0..96)
            .map(|i| {
                let t = -TAU * i as f64 / 96.0;
                [uc + a * t.cos(), vc + b * t.sin()]
            })
            .collect(),
    };
    for (name, c) in [("cyl", upright([0.0; 3], 2.0, 0.0)), ("cone", tilted(2.0, 0.3))] {
        let hole = Loop { uv: hole.uv.clone() };
        let faces = [circular(c, true, vec![rect(0.0, PI, 0.0, 10.0, 5), hole], name)];
        let (r, _) = write(dir.path(), &format!("{name}_hole.step"), &faces);
        assert_eq!(r["faces"].as_array().unwrap().len(), 1, "{r}");
        assert_eq!(edge_count(&r, "BSplineCurve"), 2, "{name}: {r}");
        let t = c.semi_angle.tan();
        let want = c.area_of_rect(0.0, PI, 0.0, 10.0) - (c.radius + vc * t) / c.semi_angle.cos() * PI * a * b;
        let got = f(&r["faces"][0]["area"]);
        eprintln!("{name} with an elliptic hole: OCC {got} exact {want} (rel {:.2e})", rel(got, want));
        assert!(rel(got, want) <= 1e-6, "{name}: {got} vs {want}");
    }
}
