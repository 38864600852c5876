//! STEP output read back by OpenCASCADE (`scripts/occ_check.py` in the project's venv).
//!
//! These tests need the Python venv (`scripts/pyenv.sh` creates it on first use); they
//! fail, rather than skip, when it cannot be set up.
mod common;
use serde_json::Value;

use torse::io::step_out::{write_step, StepFace};
use torse::mesh::LengthUnit;
use torse::patch::RuledPatch;

const KNOTS: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.4, 0.7, 1.0, 1.0, 1.0, 1.0];

fn patch() -> RuledPatch {
    let poles_a = (0..6).map(|i| [0.0, i as f64, 0.5 * (i as f64 * 0.9).sin()]).collect();
    let poles_b = (0..6).map(|i| [2.0, 0.3 + 1.1 * i as f64, 0.8 + 0.4 * (i as f64 * 0.6).cos()]).collect();
    RuledPatch { degree: 3, knots: KNOTS.to_vec(), poles_a, poles_b }
}

/// An L-shaped polygon in the plane z = -1, counter-clockwise seen from +z.
fn l_shape() -> Vec<[f64; 3]> {
    vec![[0.0, 0.0, -1.0], [3.0, 0.0, -1.0], [3.0, 1.0, -1.0], [1.0, 1.0, -1.0], [1.0, 2.5, -1.0], [0.0, 2.5, -1.0]]
}

/// A hexagonal hole in the L's long leg (counter-clockwise, like the outline: the
/// writer turns it round).
fn bolt_hole() -> Vec<[f64; 3]> {
    (0..6)
        .map(|i| {
            let a = std::f64::consts::PI / 3.0 * i as f64;
            [2.0 + 0.3 * a.cos(), 0.5 + 0.3 * a.sin(), -1.0]
        })
        .collect()
}

fn shoelace(p: &[[f64; 3]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1]).sum::<f64>() / 2.0
}

// ---------------------------------------------------------------------------
// the Python side

use common::{fails, occ_check};

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn faces_of_type<'a>(report: &'a Value, ty: &str) -> Vec<&'a Value> {
    report["faces"].as_array().expect("faces").iter().filter(|f| f["type"] == ty).collect()
}

/// Poles of a B-spline face as `[s index][t index]`, whichever way OpenCASCADE
/// oriented u and v; also returns the t knots and multiplicities.
fn ruled_poles(face: &Value, k: u64) -> (Vec<Vec<[f64; 3]>>, Vec<f64>, Vec<u64>) {
    let (ud, vd) = (face["u_degree"].as_u64().unwrap(), face["v_degree"].as_u64().unwrap());
    let nu = face["nb_u_poles"].as_u64().unwrap() as usize;
    let nv = face["nb_v_poles"].as_u64().unwrap() as usize;
    let flat: Vec<[f64; 3]> = face["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let c = f64s(p);
            [c[0], c[1], c[2]]
        })
        .collect();
    let at = |i: usize, j: usize| flat[i * nv + j];
    let mults = |key: &str| face[key].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect::<Vec<_>>();
    if (ud, vd) == (1, k) {
        ((0..nu).map(|i| (0..nv).map(|j| at(i, j)).collect()).collect(), f64s(&face["v_knots"]), mults("v_mults"))
    } else if (ud, vd) == (k, 1) {
        ((0..nv).map(|j| (0..nu).map(|i| at(i, j)).collect()).collect(), f64s(&face["u_knots"]), mults("u_mults"))
    } else {
        panic!("B-spline face has degrees ({ud}, {vd}), expected (1, {k}) in either order: {face}")
    }
}

fn assert_same_patch(face: &Value, p: &RuledPatch) {
    let (rows, knots, mults) = ruled_poles(face, p.degree as u64);
    assert_eq!(rows.len(), 2, "two rows of poles");
    for (row, want) in rows.iter().zip([&p.poles_a, &p.poles_b]) {
        assert_eq!(row.len(), want.len());
        for (a, b) in row.iter().zip(want.iter()) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-12, "pole {a:?} read back, {b:?} written");
            }
        }
    }
    assert_eq!(knots, vec![0.0, 0.4, 0.7, 1.0]);
    assert_eq!(mults, vec![4, 1, 1, 4]);
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

// ---------------------------------------------------------------------------
// reference area by Gauss–Legendre quadrature of |S_s × S_t|

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Value and first derivative of a B-spline curve (de Boor on the curve and on its
/// derivative's control points).
fn curve_d1(k: usize, knots: &[f64], poles: &[[f64; 3]], t: f64) -> ([f64; 3], [f64; 3]) {
    fn de_boor(k: usize, knots: &[f64], poles: &[[f64; 3]], t: f64) -> [f64; 3] {
        let n = poles.len();
        let mut span = k;
        while span + 1 < n && knots[span + 1] <= t {
            span += 1;
        }
        let mut d: Vec<[f64; 3]> = (0..=k).map(|j| poles[span - k + j]).collect();
        for r in 1..=k {
            for j in (r..=k).rev() {
                let i = span - k + j;
                let den = knots[i + k + 1 - r] - knots[i];
                let a = if den == 0.0 { 0.0 } else { (t - knots[i]) / den };
                let prev = d[j - 1];
                for (x, p) in d[j].iter_mut().zip(prev) {
                    *x = (1.0 - a) * p + a * *x;
                }
            }
        }
        d[k]
    }
    let q: Vec<[f64; 3]> = (0..poles.len() - 1)
        .map(|i| {
            let den = knots[i + k + 1] - knots[i + 1];
            [0, 1, 2].map(|c| k as f64 * (poles[i + 1][c] - poles[i][c]) / den)
        })
        .collect();
    (de_boor(k, knots, poles, t), de_boor(k - 1, &knots[1..knots.len() - 1], &q, t))
}

fn area_element(p: &RuledPatch, s: f64, t: f64) -> f64 {
    let (a, da) = curve_d1(p.degree, &p.knots, &p.poles_a, t);
    let (b, db) = curve_d1(p.degree, &p.knots, &p.poles_b, t);
    let ss = [0, 1, 2].map(|c| b[c] - a[c]);
    let st = [0, 1, 2].map(|c| (1.0 - s) * da[c] + s * db[c]);
    let n = [ss[1] * st[2] - ss[2] * st[1], ss[2] * st[0] - ss[0] * st[2], ss[0] * st[1] - ss[1] * st[0]];
    (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// Area of the whole patch: per knot span in t, 4 sub-intervals × 24 points, and the
/// same in s.
fn patch_area(p: &RuledPatch) -> f64 {
    let gl = gauss_legendre(24);
    let mut breaks: Vec<f64> = p.knots.clone();
    breaks.dedup();
    let sub = |lo: f64, hi: f64| (0..4).map(move |i| (lo + (hi - lo) * i as f64 / 4.0, lo + (hi - lo) * (i + 1) as f64 / 4.0));
    let mut total = 0.0;
    for w in breaks.windows(2) {
        for (t0, t1) in sub(w[0], w[1]) {
            for (s0, s1) in sub(0.0, 1.0) {
                for &(xt, wt) in &gl {
                    let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * xt;
                    for &(xs, ws) in &gl {
                        let s = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * xs;
                        total += wt * ws * 0.25 * (t1 - t0) * (s1 - s0) * area_element(p, s, t);
                    }
                }
            }
        }
    }
    total
}

/// Area of the part of the patch over a convex polygon in (s, t) lying inside one knot
/// span: fan triangles, each mapped from the unit square by a collapsed (Duffy) map.
fn trimmed_area(p: &RuledPatch, poly: &[[f64; 2]]) -> f64 {
    let gl = gauss_legendre(32);
    let mut total = 0.0;
    for i in 1..poly.len() - 1 {
        let (a, b, c) = (poly[0], poly[i], poly[i + 1]);
        let jac = ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs();
        for &(xu, wu) in &gl {
            let u = 0.5 * (xu + 1.0);
            for &(xv, wv) in &gl {
                let v = 0.5 * (xv + 1.0);
                // (u, v) in [0,1]^2 -> barycentric (u (1 - v), u v)
                let (l1, l2) = (u * (1.0 - v), u * v);
                let s = a[0] + l1 * (b[0] - a[0]) + l2 * (c[0] - a[0]);
                let t = a[1] + l1 * (b[1] - a[1]) + l2 * (c[1] - a[1]);
                total += 0.25 * wu * wv * u * jac * area_element(p, s, t);
            }
        }
    }
    total
}

#[test]
fn quadrature_is_right_on_a_flat_patch() {
    // the reference itself: the rectangle (x, y) = (2 s, 3 t) as a ruled patch (poles at
    // the Greville abscissae make y linear in t)
    let greville: Vec<f64> = (0..6).map(|i| KNOTS[i + 1..=i + 3].iter().sum::<f64>() / 3.0).collect();
    let p = RuledPatch {
        degree: 3,
        knots: KNOTS.to_vec(),
        poles_a: greville.iter().map(|g| [0.0, 3.0 * g, 0.0]).collect(),
        poles_b: greville.iter().map(|g| [2.0, 3.0 * g, 0.0]).collect(),
    };
    assert!(rel(patch_area(&p), 6.0) < 1e-13);
    // a triangle of area 0.1 in (s, t) covers 6 x 0.1 in space
    let tri = [[0.0, 0.1], [1.0, 0.1], [0.0, 0.3]];
    assert!(rel(trimmed_area(&p, &tri), 0.6) < 1e-13);
}

// ---------------------------------------------------------------------------

#[test]
fn ruled_and_planar_faces_read_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("ruled.step");
    let p = patch();
    let faces = vec![
        StepFace::Ruled { patch: p.clone(), name: "ruled".into() },
        StepFace::Planar { outline: l_shape(), holes: vec![bolt_hole()], arcs: false, name: "floor".into() },
    ];
    write_step(&file, &faces, LengthUnit::Millimetre).unwrap();
    let r = occ_check(&file);
    assert_eq!(fails(&r), Vec::<String>::new(), "reader fails: {r}");
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["unit"], "mm");
    assert_eq!(r["faces"].as_array().unwrap().len(), 2, "{r}");

    let bs = faces_of_type(&r, "BSplineSurface");
    assert_eq!(bs.len(), 1, "{r}");
    assert_same_patch(bs[0], &p);
    let want = patch_area(&p);
    let got = bs[0]["area"].as_f64().unwrap();
    assert!(rel(got, want) < 1e-9, "ruled area: OpenCASCADE {got}, quadrature {want}");
    assert!(bs[0]["gaussian_curvature_max_abs"].as_f64().is_some());

    let pl = faces_of_type(&r, "Plane");
    assert_eq!(pl.len(), 1, "{r}");
    // the hole is cut out of the face
    let want = shoelace(&l_shape()) - shoelace(&bolt_hole()).abs();
    let got = pl[0]["area"].as_f64().unwrap();
    assert!(rel(got, want) < 1e-9, "planar area: OpenCASCADE {got}, shoelace {want}");
    let total = r["total_area"].as_f64().unwrap();
    assert!(rel(total, patch_area(&p) + want) < 1e-9);
}

#[test]
fn metre_file_is_reported_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("metre.step");
    let p = patch();
    let faces = vec![
        StepFace::Ruled { patch: p.clone(), name: "ruled".into() },
        StepFace::Planar { outline: l_shape(), holes: Vec::new(), arcs: false, name: "floor".into() },
    ];
    write_step(&file, &faces, LengthUnit::Metre).unwrap();
    let r = occ_check(&file);
    assert_eq!(fails(&r), Vec::<String>::new(), "reader fails: {r}");
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["unit"], "m", "{r}");
    assert_eq!(r["area_unit"], "m^2");
    let bs = faces_of_type(&r, "BSplineSurface");
    assert_eq!(bs.len(), 1);
    assert_same_patch(bs[0], &p);
    let got = bs[0]["area"].as_f64().unwrap();
    assert!(rel(got, patch_area(&p)) < 1e-9, "area {got} m^2");
}

#[test]
fn trimmed_face_reads_back_with_its_trim() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("trimmed.step");
    let p = patch();
    // convex, inside the first knot span t < 0.4, given clockwise on purpose
    let poly = vec![[0.1, 0.05], [0.2, 0.3], [0.8, 0.35], [0.9, 0.1]];
    let faces = vec![StepFace::RuledTrimmed { patch: p.clone(), boundary_st: poly.clone(), name: "trim".into() }];
    write_step(&file, &faces, LengthUnit::Millimetre).unwrap();
    let r = occ_check(&file);
    assert_eq!(fails(&r), Vec::<String>::new(), "reader fails: {r}");
    assert_eq!(r["ok"], true, "{r}");
    let bs = faces_of_type(&r, "BSplineSurface");
    assert_eq!(bs.len(), 1, "{r}");
    assert_same_patch(bs[0], &p);
    let want = trimmed_area(&p, &poly);
    let got = bs[0]["area"].as_f64().unwrap();
    assert!(rel(got, want) < 1e-9, "trimmed area: OpenCASCADE {got}, quadrature {want}");
    assert!(got < 0.5 * patch_area(&p));
}

#[test]
fn neighbouring_patches_share_their_common_edge() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("strip.step");
    let p = patch();
    // the second patch starts where the first ends: its C_a is the first one's C_b
    let q =
        RuledPatch { poles_a: p.poles_b.clone(), poles_b: p.poles_b.iter().map(|x| [x[0] + 1.5, x[1] + 0.2, x[2] - 0.4 + 0.1 * x[1]]).collect(), ..p.clone() };
    let faces = vec![StepFace::Ruled { patch: p.clone(), name: "a".into() }, StepFace::Ruled { patch: q.clone(), name: "b".into() }];
    write_step(&file, &faces, LengthUnit::Millimetre).unwrap();
    let r = occ_check(&file);
    assert_eq!(fails(&r), Vec::<String>::new(), "reader fails: {r}");
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["shells"], 1, "{r}");
    assert_eq!(r["edges"], 7, "one edge shared: {r}");
    assert_eq!(r["free_edges"], 6, "{r}");
    let total = r["total_area"].as_f64().unwrap();
    let want = patch_area(&p) + patch_area(&q);
    assert!(rel(total, want) < 1e-9, "area {total}, quadrature {want}");
}

/// The checker itself finds a fold: fixtures/step/folded_patch.step
/// (scripts/make_folded_step.py) is one plane patch whose parametrisation turns back
/// twice, so its normal reverses inside the face. Every surface.step the tests read
/// back passes this check; here it must fail.
#[test]
fn the_checker_reports_a_normal_reversal_inside_a_face() {
    let path = common::manifest().join("fixtures/step/folded_patch.step");
    let (code, occ) = common::run_script("occ_check.py", &[path.as_path()]);
    assert_ne!(code, 0, "{occ}");
    let faces = occ["faces"].as_array().unwrap();
    assert_eq!(faces.len(), 1, "{occ}");
    assert!(faces[0]["normal_reversals"].as_u64().unwrap() > 0, "{occ}");
    let fails = common::fails(&occ);
    assert!(fails.iter().any(|f| f.contains("a fold")), "{fails:?}");
    assert_eq!(occ["ok"], false);
}
