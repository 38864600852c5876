//! Unit tests of the tessellation of fitted faces.
use super::*;
use crate::demo::{conical_duct, DuctSpec};
use crate::develop::{DevelopOptions, Region};

const IDENTITY: Frame = Frame { origin: [0.0; 3], axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

fn cone() -> DevelopableType3 {
    conical_duct(&DuctSpec { t_range: (-0.8, 0.8), ..DuctSpec::default() }).unwrap()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Smallest and largest relative difference of a triangle edge's length in the
/// texture and in 3D. The texture is the development, where an edge is the straight
/// segment between its ends on the surface, never shorter than their chord in 3D and
/// longer by at most `κ²L²/24 ≤ κδ/3` (an arc of curvature `κ` and chord `L` whose
/// sagitta `κL²/8` is at most the chord tolerance `δ`).
fn uv_length_error(m: &FaceMesh) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for t in &m.triangles {
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let (a, b) = (t[i] as usize, t[j] as usize);
            let l3 = dist(&m.positions[a], &m.positions[b]);
            let l2 = dist(&m.uvs[a], &m.uvs[b]);
            let e = (l2 - l3) / l3.max(1e-300);
            lo = lo.min(e);
            hi = hi.max(e);
        }
    }
    (lo, hi)
}

/// Largest distance, along the surface normal, of a triangle's centroid and edge
/// midpoints from the surface point at the same parameters.
fn chord_error(face: &RuledFace, m: &FaceMesh) -> f64 {
    let mut worst = 0.0f64;
    let mut hint = usize::MAX;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| i as usize);
        for w in [[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]] {
            let s: f64 = w.iter().sum();
            let mix = |v: [&[f64]; 3], k: usize| (w[0] * v[0][k] + w[1] * v[1][k] + w[2] * v[2][k]) / s;
            let q = [0, 1, 2].map(|k| mix([&m.positions[a], &m.positions[b], &m.positions[c]], k));
            let uv = [0, 1].map(|k| mix([&m.params[a], &m.params[b], &m.params[c]], k));
            let (p, n, _) = face.eval(uv[0], uv[1], &mut hint);
            worst = worst.max(dot3(sub3(q, p), n).abs());
        }
    }
    worst
}

#[test]
fn a_planar_polygon_with_holes_triangulates_to_its_exact_area() {
    // a 10 × 6 plate in a tilted plane, two square holes (2 × 2, 1 × 1), the outline
    // dense along one edge (collinear points that carry nothing)
    let (e1, e2) = ([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]);
    let at = |u: f64, v: f64| [3.0 + u * e1[0] + v * e2[0], -1.0 + u * e1[1] + v * e2[1], 2.0 + u * e1[2] + v * e2[2]];
    let mut outline: Vec<[f64; 3]> = (0..100).map(|k| at(10.0 * k as f64 / 100.0, 0.0)).collect();
    outline.extend([at(10.0, 0.0), at(10.0, 6.0), at(0.0, 6.0)]);
    let holes = vec![vec![at(1.0, 1.0), at(1.0, 3.0), at(3.0, 3.0), at(3.0, 1.0)], vec![at(6.0, 2.0), at(7.0, 2.0), at(7.0, 3.0), at(6.0, 3.0)]];
    let normal = cross3(e1, e2);
    let dev = PlanarDevelopment::new(outline.clone(), holes.clone(), 1e-9).unwrap().with_normal(normal);
    let m = planar_face(&outline, &holes, normal, Some(&dev), 1e-6);
    let exact = 60.0 - 4.0 - 1.0;
    assert!((m.area() - exact).abs() <= 1e-12 * exact, "area {} vs {exact}", m.area());
    // the dense edge is one edge: 4 + 4 + 4 vertices, n + 2h − 2 = 14 triangles
    assert_eq!(m.positions.len(), 12, "{:?}", m.positions);
    assert_eq!(m.triangles.len(), 14);
    // every triangle faces the normal, and the texture is the plate itself
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!(dot3(cross3(sub3(b, a), sub3(c, a)), normal) > 0.0);
    }
    assert!(m.normals.iter().all(|n| dist(n, &normal) < 1e-15));
    let (lo, hi) = uv_length_error(&m);
    assert!(lo > -1e-12 && hi < 1e-12, "{lo:e} {hi:e}");
    // no triangle covers a hole
    for t in &m.triangles {
        let c = t.iter().fold([0.0; 3], |s, &i| {
            let p = m.positions[i as usize];
            [s[0] + p[0] / 3.0, s[1] + p[1] / 3.0, s[2] + p[2] / 3.0]
        });
        let d = sub3(c, at(0.0, 0.0));
        let (u, v) = (dot3(d, e1), dot3(d, e2));
        let in_hole = (1.0..3.0).contains(&u) && (1.0..3.0).contains(&v) || (6.0..7.0).contains(&u) && (2.0..3.0).contains(&v);
        assert!(!in_hole);
    }
}

#[test]
fn thinning_keeps_the_corners_and_drops_what_lies_on_the_chords() {
    // a square of side 1 sampled at 50 points a side, with a bump of 1e-3 on one side
    let mut l: Vec<[f64; 3]> = Vec::new();
    for side in 0..4 {
        for k in 0..50 {
            let s = k as f64 / 50.0;
            let bump = if side == 0 { 1e-3 * (std::f64::consts::PI * s).sin() } else { 0.0 };
            l.push(match side {
                0 => [s, -bump, 0.0],
                1 => [1.0, s, 0.0],
                2 => [1.0 - s, 1.0, 0.0],
                _ => [0.0, 1.0 - s, 0.0],
            });
        }
    }
    let m = planar_face(&l, &[], [0.0, 0.0, 1.0], None, 1e-2);
    assert_eq!(m.positions.len(), 4, "the bump is below the tolerance: {:?}", m.positions);
    for c in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
        assert!(m.positions.iter().any(|p| dist(p, &c) == 0.0), "corner {c:?} lost");
    }
    assert!((m.area() - 1.0).abs() < 1e-12);
    // a tolerance below the bump keeps points along it, within the tolerance
    let m = planar_face(&l, &[], [0.0, 0.0, 1.0], None, 1e-4);
    let on_bump = m.positions.iter().filter(|p| p[1] < -1e-5).count();
    assert!(on_bump >= 2 && m.positions.len() < 30, "{} points, {on_bump} on the bump", m.positions.len());
}

#[test]
fn a_cone_tessellates_on_the_surface_within_the_chord_tolerance_with_few_vertices() {
    let s = cone();
    let d = Development::of_type3(&s, 40.0, 100.0, DevelopOptions::default()).unwrap();
    let face = RuledFace { surface: &s, frame: &IDENTITY, development: Some(&d), flip: false };
    let region = vec![vec![[-0.8, 40.0], [0.8, 40.0], [0.8, 100.0], [-0.8, 100.0]]];
    for tol in [1e-2, 1e-3] {
        let m = ruled_face(&face, &region, tol);
        // the chord error of a cone of radius r ≤ 36.4 over 1.5 rad: n ≈ 1.5 √(r / 8δ)
        // strips, twice as many vertices
        let n_expected = 1.5 * (36.4 / (8.0 * tol)).sqrt();
        assert!(m.positions.len() as f64 <= 2.0 * (1.3 * n_expected + 10.0), "{tol}: {} vertices", m.positions.len());
        assert!(m.positions.len() >= 2 * n_expected as usize, "{tol}: {} vertices", m.positions.len());
        // every vertex is the surface's point at its parameters
        for (p, q) in m.positions.iter().zip(&m.params) {
            assert!(dist(p, &s.point(q[0], q[1])) <= 1e-12 * 100.0, "{p:?} at {q:?}");
        }
        let e = chord_error(&face, &m);
        assert!(e <= tol && e >= 0.3 * tol, "{tol}: chord error {e}");
        // the area of the inscribed triangles: the surface's to the chord error's effect
        let (a3, _) = d.area_3d(1e-10);
        let rel = (a3 - m.area()) / a3;
        assert!((0.0..=2.0 * tol / 36.4).contains(&rel), "{tol}: area {} vs {a3} ({rel:e})", m.area());
        // the texture is the development: lengths kept per triangle
        // (the normal curvature of the cone across its rulings is at most 1 / r,
        // r ≥ 40 tan 20° the smallest radius)
        let kappa = 1.0 / (40.0 * 20f64.to_radians().tan());
        let (lo, hi) = uv_length_error(&m);
        assert!(lo > -1e-9 && hi <= kappa * tol / 3.0, "{tol}: UV edge length error {lo:e} .. {hi:e}");
        // counter-clockwise about the normals, which are the surface's
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let g = cross3(sub3(b, a), sub3(c, a));
            assert!(dot3(g, m.normals[t[0] as usize]) > 0.0);
        }
    }
}

#[test]
fn a_trim_with_a_hole_is_thinned_and_triangulated_around_it() {
    let s = cone();
    // outer: a densely sampled rectangle; hole: a circle of radius 8 in x (0.15 in t)
    let mut outer: Vec<[f64; 2]> = Vec::new();
    for k in 0..400 {
        let u = k as f64 / 100.0;
        outer.push(match k / 100 {
            0 => [-0.7 + 1.4 * u, 45.0],
            1 => [0.7, 45.0 + 50.0 * (u - 1.0)],
            2 => [0.7 - 1.4 * (u - 2.0), 95.0],
            _ => [-0.7, 95.0 - 50.0 * (u - 3.0)],
        });
    }
    let hole: Vec<[f64; 2]> = (0..1000).map(|k| 2.0 * std::f64::consts::PI * k as f64 / 1000.0).map(|a| [0.1 + 0.15 * a.cos(), 70.0 + 8.0 * a.sin()]).collect();
    let region = Region::polygon(outer.clone(), vec![hole.clone()]).unwrap();
    let d = Development::new(s.clone(), region, DevelopOptions::default()).unwrap();
    let face = RuledFace { surface: &s, frame: &IDENTITY, development: Some(&d), flip: true };
    let tol = 1e-3;
    let m = ruled_face(&face, &[outer, hole.clone()], tol);
    assert!(m.positions.len() < 1400 / 2, "{} vertices for 1400 trim points", m.positions.len());
    for (p, q) in m.positions.iter().zip(&m.params) {
        assert!(dist(p, &s.point(q[0], q[1])) <= 1e-12 * 100.0);
    }
    assert!(chord_error(&face, &m) <= tol);
    // no triangle inside the hole, and the hole's boundary is within the tolerance of
    // the kept polygon: the area is the trimmed surface's to the boundary's effect
    let in_hole = |q: [f64; 2]| ((q[0] - 0.1) / 0.15).powi(2) + ((q[1] - 70.0) / 8.0).powi(2) < 0.98;
    for t in &m.triangles {
        let c = t.iter().fold([0.0; 2], |c, &i| [c[0] + m.params[i as usize][0] / 3.0, c[1] + m.params[i as usize][1] / 3.0]);
        assert!(!in_hole(c), "triangle at {c:?} inside the hole");
    }
    let (a3, _) = d.area_3d(1e-10);
    // perimeter: the outer rectangle ≈ 2 (50 + 1.4 · 30) plus the hole's ≈ 2π · 8
    let perimeter = 2.0 * (50.0 + 1.4 * 30.0) + 2.0 * std::f64::consts::PI * 8.0;
    assert!((m.area() - a3).abs() <= perimeter * tol, "area {} vs {a3}", m.area());
    let (lo, hi) = uv_length_error(&m);
    assert!(lo > -1e-9 && hi <= tol / (3.0 * 40.0 * 20f64.to_radians().tan()), "UV edge length error {lo:e} .. {hi:e}");
    // flipped: the normals point to −(u₁, t, −1), the triangles follow them
    for (n, q) in m.normals.iter().zip(&m.params) {
        assert!(dot3(n, s.normal(q[0])) < -0.999);
    }
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!(dot3(cross3(sub3(b, a), sub3(c, a)), m.normals[t[0] as usize]) > 0.0);
    }
}

#[test]
fn no_triangle_crosses_a_cut() {
    // an L-shaped polygon cut by lines t = c: every triangle lies between two cuts
    let l = vec![[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
    let cuts = [0.25, 0.5, 1.0, 1.7, 2.2, 2.9];
    let (pts, tris) = triangulate_cut(&[l], &cuts, 1.0).unwrap();
    let area: f64 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| pts[i as usize]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        })
        .sum();
    assert!((area - 5.0).abs() < 1e-12, "area {area}");
    for t in &tris {
        let ts = t.map(|i| pts[i as usize][0]);
        let (lo, hi) = (ts.iter().copied().fold(f64::INFINITY, f64::min), ts.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        assert!(!cuts.iter().any(|&c| c > lo + 1e-6 && c < hi - 1e-6), "triangle {ts:?} crosses a cut");
    }
    // the cut at t = 1, on two vertices, was moved off them and still cuts
    assert!(pts.iter().any(|p| (p[0] - 1.0).abs() < 1e-6 && p[1] == 0.0));
}
