//! Development (unfolding): isometry on random type-(3) surfaces, closed forms for
//! cylinders and frusta, joined pieces (a bent bracket, a full frustum, a tube
//! with a seam), inverse maps and overlaps.
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use torse::bspline::SplineSpace;
use torse::develop::*;
use torse::dual::DevelopableType3;
use torse::geom::{norm, sub};
use torse::pattern::{FlatPattern, FlatPiece};

// ---------------------------------------------------------------- helpers

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(7);
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
fn shoelace(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| p[i][0] * p[(i + 1) % n][1] - p[(i + 1) % n][0] * p[i][1]).sum::<f64>() * 0.5
}
fn perimeter(p: &[[f64; 2]]) -> f64 {
    (0..p.len()).map(|i| d2(p[i], p[(i + 1) % p.len()])).sum()
}
fn diameter(p: &[[f64; 2]]) -> f64 {
    let mut m = 0.0f64;
    for a in p {
        for b in p {
            m = m.max(d2(*a, *b));
        }
    }
    m
}

/// Right circular cylinder about the z axis, `X(θ, z) = (R cos θ, R sin θ, z)`,
/// outward normal.
struct Cylinder {
    r: f64,
    theta: (f64, f64),
}
impl Ruled for Cylinder {
    fn t_domain(&self) -> (f64, f64) {
        self.theta
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let (s, c) = t.sin_cos();
        RulingFrame {
            point: [self.r * c, self.r * s, x],
            point_dt: [-self.r * s, self.r * c, 0.0],
            ruling: [0.0, 0.0, 1.0],
            ruling_dt: [0.0; 3],
            normal: [c, s, 0.0],
        }
    }
}

/// Right circular cone, apex at the origin, axis z, half-angle α; `x` is the slant
/// distance from the apex: `X(θ, x) = x (sin α cos θ, sin α sin θ, cos α)`.
struct Cone {
    alpha: f64,
    theta: (f64, f64),
}
impl Ruled for Cone {
    fn t_domain(&self) -> (f64, f64) {
        self.theta
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let (s, c) = t.sin_cos();
        let (sa, ca) = self.alpha.sin_cos();
        let u = [sa * c, sa * s, ca];
        let du = [-sa * s, sa * c, 0.0];
        RulingFrame { point: [x * u[0], x * u[1], x * u[2]], point_dt: [x * du[0], x * du[1], 0.0], ruling: u, ruling_dt: du, normal: [ca * c, ca * s, -sa] }
    }
}

/// Bend about the x axis: `X(φ, x) = (x, R sin φ, R − R cos φ)`, tangent to `z = 0`
/// at `φ = 0`, outward normal.
struct Bend {
    r: f64,
    angle: f64,
}
impl Ruled for Bend {
    fn t_domain(&self) -> (f64, f64) {
        (0.0, self.angle)
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let (s, c) = t.sin_cos();
        RulingFrame {
            point: [x, self.r * s, self.r - self.r * c],
            point_dt: [0.0, self.r * c, self.r * s],
            ruling: [1.0, 0.0, 0.0],
            ruling_dt: [0.0; 3],
            normal: [0.0, s, -c],
        }
    }
}

fn opts() -> DevelopOptions {
    DevelopOptions { chord_tol: Some(1e-6), ..Default::default() }
}

/// Richardson-extrapolated polyline length of `f` on `[0, 1]` (samples n and 2n):
/// the chord error has an expansion in even powers of the step.
fn polyline_length<F: Fn(f64) -> Vec<f64>>(f: F, n: usize) -> f64 {
    let len = |m: usize| {
        let mut s = 0.0;
        let mut prev = f(0.0);
        for i in 1..=m {
            let p = f(i as f64 / m as f64);
            s += prev.iter().zip(&p).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
            prev = p;
        }
        s
    };
    (4.0 * len(2 * n) - len(n)) / 3.0
}

/// Independent isometry checks of a development by polylines (positions only):
/// the directrix-like boundary edges and short random segments.
fn polyline_checks(d: &Development, seed: u64) -> f64 {
    let mut worst = 0.0f64;
    let reg = d.region().clone();
    let (t0, t1) = reg.t_range();
    let (x0, x1) = reg.x_range();
    let mut r = rng(seed);
    let mut segs: Vec<([f64; 2], [f64; 2])> = Vec::new();
    let o = reg.outer();
    for i in 0..o.len() {
        segs.push((o[i], o[(i + 1) % o.len()]));
    }
    while segs.len() < o.len() + 20 {
        let p = [t0 + (t1 - t0) * r(), x0 + (x1 - x0) * r()];
        let a = TAU * r();
        let q = [p[0] + 0.03 * (t1 - t0) * a.cos(), p[1] + 0.03 * (x1 - x0) * a.sin()];
        if reg.contains(p[0], p[1]) && reg.contains(q[0], q[1]) {
            segs.push((p, q));
        }
    }
    for (p, q) in segs {
        let at = |s: f64| [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])];
        let l3 = polyline_length(|s| d.point(at(s)[0], at(s)[1]).to_vec(), 1024);
        let lf = polyline_length(|s| d.uv_of(at(s)[0], at(s)[1]).to_vec(), 1024);
        worst = worst.max((l3 - lf).abs() / l3);
    }
    worst
}

// ---------------------------------------------------------------- random type (3)

/// Random surfaces of the three kinds on `SplineSpace::uniform(3, n, lo, hi)`.
fn random_type3(kind: usize, seed: u64) -> (DevelopableType3, f64, f64) {
    let mut r = rng(seed);
    let n = 6 + (r() * 7.0) as usize;
    let lo = -1.0 + 0.5 * r();
    let hi = 0.3 + 0.7 * r();
    let sp = SplineSpace::uniform(3, n, lo, hi).unwrap();
    let g = sp.greville();
    let (a, b) = (-1.0 - r(), 0.5 + 1.5 * r());
    match kind {
        0 => {
            // cone: u0 = −x_a u1 + α t + β, apex x_a outside the slab
            let xa = b + 1.0 + 3.0 * r();
            let (c1, c2) = (r() - 0.5, 0.3 + 0.5 * r());
            let c3 = 0.25 * c2 * (2.0 * r() - 1.0);
            let h2 = ((hi - lo) / (n - 3) as f64).powi(2);
            // convex: u1'' = 2c2 + 6c3 t > 0 on [−1, 1], noise far below the second differences
            let u1: Vec<f64> = g.iter().map(|t| 0.3 + c1 * t + c2 * t * t + c3 * t * t * t + 0.05 * c2 * h2 * r()).collect();
            let (al, be) = (2.0 * r() - 1.0, 2.0 * r() - 1.0);
            let u0 = u1.iter().zip(&g).map(|(u, t)| -xa * u + al * t + be).collect();
            (DevelopableType3::try_new(sp, u0, u1).unwrap(), a, b)
        }
        1 => {
            // cylinder: u1 linear in t
            let (c0, c1) = (r() - 0.5, r() - 0.5);
            let u1 = g.iter().map(|t| c0 + c1 * t).collect();
            // no inflection generator: u0'' of one sign
            let (d1, d2) = (2.0 * r() - 1.0, 0.5 + r());
            let d3 = 0.25 * d2 * (2.0 * r() - 1.0);
            let h2 = ((hi - lo) / (n - 3) as f64).powi(2);
            let u0 = g.iter().map(|t| d1 * t + d2 * t * t + d3 * t * t * t + 0.05 * d2 * h2 * r()).collect();
            (DevelopableType3::try_new(sp, u0, u1).unwrap(), a, b)
        }
        _ => loop {
            // tangent surface with the curve of regression outside the slab
            let xr = b + 1.0 + 2.0 * r();
            let u1: Vec<f64> = g.iter().map(|t| 0.2 + 0.6 * t * t + 0.01 * r()).collect();
            let u0: Vec<f64> = u1.iter().zip(&g).map(|(u, t)| -xr * u + 0.5 * t + 0.01 * r()).collect();
            let s = DevelopableType3::try_new(sp.clone(), u0, u1).unwrap();
            if !s.regression_in_slab(a, b, 2000).meets_slab {
                break (s, a, b);
            }
        },
    }
}

#[test]
fn random_type3_surfaces_develop_isometrically() {
    for kind in 0..3 {
        for seed in 0..8 {
            let (s, a, b) = random_type3(kind, 100 * kind as u64 + seed);
            let d = Development::of_type3(&s, a, b, opts()).unwrap();
            let rep = d.report();
            let ctx = format!("kind {kind} seed {seed}: {rep:?}");
            assert!(rep.max_length_error_rel < 1e-9, "{ctx}");
            assert!(rep.area_error_rel < 1e-9, "{ctx}");
            assert!(!rep.folds, "{ctx}");
            assert!(rep.estimated_integration_error < 1e-9 * d.flat_size(), "{ctx}");
            // the 3D area by the exact (1,k) patch's own quadrature
            let (area, _) = s.to_patch(a, b).unwrap().area_adaptive(1e-13);
            assert!((area - rep.area_3d).abs() < 1e-9 * area, "{ctx}: patch area {area}");
            // independent polyline checks (positions only)
            let e = polyline_checks(&d, seed);
            assert!(e < 1e-9, "{ctx}: polyline error {e}");
            if std::env::var("DEVELOP_VERBOSE").is_ok() {
                eprintln!(
                    "kind {kind} seed {seed}: len {:.1e} area {:.1e} est {:.1e} polyline {e:.1e} spans {}",
                    rep.max_length_error_rel,
                    rep.area_error_rel,
                    rep.estimated_integration_error,
                    d.span_count()
                );
            }
            // the outline encloses the flat area up to the chord tolerance
            let piece = d.flat_piece();
            assert!(shoelace(&piece.outline) > 0.0);
            assert!((piece.area() - rep.area_flat).abs() < 1e-6 * perimeter(&piece.outline) + 1e-9 * rep.area_flat, "{ctx}");
        }
    }
}

#[test]
fn type3_cone_and_cylinder_closed_forms() {
    // cone: the apex develops to one point, distances from it are kept
    let (s, a, b) = random_type3(0, 3);
    let d = Development::of_type3(&s, a, b, opts()).unwrap();
    let apex_x = s.regression_x(0.5 * (s.space().domain().0 + s.space().domain().1)).unwrap();
    let (t0, t1) = s.space().domain();
    let apex = d.uv_of(t0, apex_x);
    let mut turn = 0.0;
    let n = 4000;
    for i in 0..=n {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        assert!(d2(d.uv_of(t, apex_x), apex) < 1e-9 * d.flat_size());
        if i > 0 {
            // sector angle = length of the spherical curve of unit ruling directions
            let (r0, r1) = (s.ruling_direction(t - (t1 - t0) / n as f64), s.ruling_direction(t));
            let (u, v) = (r0.map(|c| c / norm(r0)), r1.map(|c| c / norm(r1)));
            turn += 2.0 * (0.5 * norm(sub(u, v))).asin();
        }
    }
    let (e0, e1) = (d.flat_ruling_direction(t0), d.flat_ruling_direction(t1));
    let flat_turn = (e0[0] * e1[1] - e0[1] * e1[0]).atan2(e0[0] * e1[0] + e0[1] * e1[1]).abs();
    assert!((flat_turn - turn).abs() < 1e-6 * turn, "{flat_turn} vs {turn}");
    // cylinder: parallel flat rulings
    let (s, a, b) = random_type3(1, 4);
    let d = Development::of_type3(&s, a, b, opts()).unwrap();
    let (t0, t1) = s.space().domain();
    let e0 = d.flat_ruling_direction(t0);
    for k in 1..=10 {
        let e = d.flat_ruling_direction(t0 + (t1 - t0) * k as f64 / 10.0);
        assert!((e[0] * e0[1] - e[1] * e0[0]).abs() < 1e-12);
    }
}

// ---------------------------------------------------------------- closed forms

#[test]
fn cylinder_unrolls_to_a_rectangle() {
    for theta in [TAU, 1.3] {
        let cyl = Cylinder { r: 2.0, theta: (0.0, theta) };
        let d = Development::new(cyl, Region::slab(0.0, theta, 0.0, 10.0).unwrap(), opts()).unwrap();
        let (p00, p10, p01) = (d.uv_of(0.0, 0.0), d.uv_of(theta, 0.0), d.uv_of(0.0, 10.0));
        let w = 2.0 * theta;
        assert!((d2(p00, p10) - w).abs() < 1e-12 * w, "width {} vs {w}", d2(p00, p10));
        assert!((d2(p00, p01) - 10.0).abs() < 1e-12);
        let (u, v) = ([p10[0] - p00[0], p10[1] - p00[1]], [p01[0] - p00[0], p01[1] - p00[1]]);
        assert!((u[0] * v[0] + u[1] * v[1]).abs() < 1e-12 * w * 10.0, "right angle");
        let rep = d.report();
        assert!(rep.max_length_error_rel < 1e-12 && rep.area_error_rel < 1e-12, "{rep:?}");
        assert!((rep.area_3d - w * 10.0).abs() < 1e-11 * w * 10.0);
        let piece = d.flat_piece();
        // a rectangle: the outline has only its four corners
        assert_eq!(piece.outline.len(), 4, "{:?}", piece.outline);
        assert!((piece.area() - w * 10.0).abs() < 1e-11 * w * 10.0);
    }
}

#[test]
fn frustum_unrolls_to_an_annular_sector() {
    // r 2 → 4 over h 10: slant √104, apex distances √104 and 2√104, angle 2π·2/√104
    let slant = 104f64.sqrt();
    let alpha = (2.0 / slant).asin();
    let (l1, l2) = (slant, 2.0 * slant);
    assert!((l1 - 10.198).abs() < 1e-3 && (l2 - 20.396).abs() < 1e-3);
    let angle = TAU * alpha.sin();
    assert!((angle - 1.2322).abs() < 1e-4);
    let area = 0.5 * angle * (l2 * l2 - l1 * l1);
    assert!((area - 192.23).abs() < 1e-2 && (area - 6.0 * PI * slant).abs() < 1e-10);
    let cone = Cone { alpha, theta: (0.0, TAU) };
    let d = Development::new(cone, Region::slab(0.0, TAU, l1, l2).unwrap(), opts()).unwrap();
    let apex = d.uv_of(0.0, 0.0);
    for k in 0..=16 {
        let t = TAU * k as f64 / 16.0;
        assert!(d2(d.uv_of(t, 0.0), apex) < 1e-12 * l2);
        assert!((d2(d.uv_of(t, l1), apex) - l1).abs() < 1e-12 * l1);
        assert!((d2(d.uv_of(t, l2), apex) - l2).abs() < 1e-12 * l2);
    }
    let (e0, e1) = (d.flat_ruling_direction(0.0), d.flat_ruling_direction(TAU));
    let got = (e0[0] * e1[1] - e0[1] * e1[0]).atan2(e0[0] * e1[0] + e0[1] * e1[1]).abs();
    assert!((got - angle).abs() < 1e-12, "{got} vs {angle}");
    let rep = d.report();
    assert!(rep.max_length_error_rel < 1e-12 && rep.area_error_rel < 1e-12, "{rep:?}");
    assert!((rep.area_3d - area).abs() < 1e-10 * area && (rep.area_flat - area).abs() < 1e-10 * area);
    // the outline is the sector: every point between the two radii, area up to chords
    let piece = d.flat_piece();
    for p in &piece.outline {
        let r = d2(*p, apex);
        assert!(r > l1 - 1e-6 && r < l2 + 1e-6);
    }
    assert!((piece.area() - area).abs() < 1e-4 * area);
    // a partial sector scales with θ
    let part = Development::new(Cone { alpha, theta: (0.5, 1.5) }, Region::slab(0.5, 1.5, l1, l2).unwrap(), opts()).unwrap();
    assert!((part.report().area_flat - area / TAU).abs() < 1e-10 * area);
}

fn frustum_pieces(k: usize) -> (Vec<PieceDevelopment>, Vec<Join>, f64, f64, f64) {
    let slant = 104f64.sqrt();
    let alpha = (2.0 / slant).asin();
    let (l1, l2) = (slant, 2.0 * slant);
    let mut pieces = Vec::new();
    let mut joins = Vec::new();
    for i in 0..k {
        let th = (TAU * i as f64 / k as f64, TAU * (i + 1) as f64 / k as f64);
        let o = DevelopOptions { label: format!("q{i}"), ..opts() };
        let d = Development::new(Cone { alpha, theta: th }, Region::slab(th.0, th.1, l1, l2).unwrap(), o).unwrap();
        let c = Cone { alpha, theta: th };
        joins.push(Join { a: i, b: (i + 1) % k, p: c.point_at(th.1, l1), q: c.point_at(th.1, l2), marking: None });
        pieces.push(PieceDevelopment::from(d));
    }
    (pieces, joins, alpha, l1, l2)
}

#[test]
fn full_frustum_from_patches_joined_along_rulings() {
    let (pieces, joins, alpha, l1, l2) = frustum_pieces(4);
    let angle = TAU * alpha.sin();
    let area = 0.5 * angle * (l2 * l2 - l1 * l1);
    let c = connect(pieces, &joins, &ConnectOptions::default()).unwrap();
    // a closed surface: one join is cut, the seam; here all rulings are equally long
    assert_eq!(c.seams.len(), 1, "{:?}", c.seams);
    assert_eq!(c.seams[0].reason, SeamReason::Cycle);
    assert_eq!(c.components.len(), 1);
    assert_eq!(c.pattern.pieces.len(), 1, "merged into one outline");
    let piece = &c.pattern.pieces[0];
    assert!((piece.area() - area).abs() < 1e-4 * area, "{} vs {area}", piece.area());
    assert_eq!(piece.bend_lines.len(), 3, "the three joins are marked");
    // every piece's apex lands on one point, every join's copies coincide
    let apex = match &c.pieces[0] {
        PieceDevelopment::Ruled(d) => d.uv_of(0.0, 0.0),
        _ => unreachable!(),
    };
    for p in &c.pieces {
        let PieceDevelopment::Ruled(d) = p else { unreachable!() };
        let (t0, t1) = d.t_domain();
        assert!(d2(d.uv_of(t0, 0.0), apex) < 1e-9 && d2(d.uv_of(t1, 0.0), apex) < 1e-9);
        assert!(!d.placement().is_mirrored());
    }
    for j in &c.joins {
        if j.seam.is_none() {
            assert!(j.mismatch < 1e-9 && j.merged, "{j:?}");
        }
    }
    // the sector angle between the two copies of the seam ruling
    let seam = &joins[c.seams[0].join];
    let ruling_dir = |i: usize, t: f64| match &c.pieces[i] {
        PieceDevelopment::Ruled(d) => d.flat_ruling_direction(t),
        _ => unreachable!(),
    };
    let (e0, e1) = (ruling_dir(seam.a, TAU * (seam.a + 1) as f64 / 4.0), ruling_dir(seam.b, TAU * seam.b as f64 / 4.0));
    let got = (e0[0] * e1[1] - e0[1] * e1[0]).atan2(e0[0] * e1[0] + e0[1] * e1[1]).abs();
    assert!((got - angle).abs() < 1e-9, "sector angle {got} vs {angle}");
    let rep = c.report();
    assert!(rep.max_length_error_rel < 1e-9 && rep.area_error_rel < 1e-9, "{rep:?}");
    assert!((rep.area_3d - area).abs() < 1e-9 * area);
    assert!(c.overlaps().is_empty());
}

#[test]
fn tube_is_cut_along_its_shortest_ruling() {
    // cylinder R = 2 cut obliquely: ruling length 10 + 3 cos θ, shortest at θ = π
    let r = 2.0;
    let k = 4;
    let mut pieces = Vec::new();
    let mut joins = Vec::new();
    let top = |t: f64| 10.0 + 3.0 * t.cos();
    for i in 0..k {
        let (a, b) = (TAU * i as f64 / k as f64, TAU * (i + 1) as f64 / k as f64);
        let m = 16;
        let mut outer: Vec<[f64; 2]> = vec![[a, 0.0], [b, 0.0]];
        for j in (0..=m).rev() {
            let t = a + (b - a) * j as f64 / m as f64;
            outer.push([t, top(t)]);
        }
        let d = Development::new(Cylinder { r, theta: (a, b) }, Region::polygon(outer, vec![]).unwrap(), opts()).unwrap();
        let c = Cylinder { r, theta: (a, b) };
        joins.push(Join { a: i, b: (i + 1) % k, p: c.point_at(b, 0.0), q: c.point_at(b, top(b)), marking: None });
        pieces.push(PieceDevelopment::from(d));
    }
    let c = connect(pieces, &joins, &ConnectOptions::default()).unwrap();
    assert_eq!(c.seams.len(), 1);
    // join 1 is the ruling at θ = π
    assert_eq!(c.seams[0].join, 1, "{:?}", c.seams);
    assert!((c.seams[0].length - 7.0).abs() < 1e-12);
    assert_eq!(c.pattern.pieces.len(), 1);
    let rep = c.report();
    assert!(rep.max_length_error_rel < 1e-9 && rep.area_error_rel < 1e-9, "{rep:?}");
    // the unrolled width is the circumference
    let piece = &c.pattern.pieces[0];
    let (lo, hi) =
        piece.outline.iter().fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]));
    let dims = [hi[0] - lo[0], hi[1] - lo[1]];
    assert!(dims.iter().any(|w| (w - TAU * r).abs() < 1e-9), "{dims:?}");
}

// ---------------------------------------------------------------- the bracket

fn bracket(l1: f64, l2: f64, r: f64, angle: f64, w: f64, flip: bool) -> ConnectedPattern {
    let bend = Bend { r, angle };
    let e = |x: f64| bend.point_at(angle, x);
    let dir = [0.0, angle.cos(), angle.sin()];
    let mut leg1 = vec![[0.0, -l1, 0.0], [w, -l1, 0.0], [w, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let mut leg2 = vec![e(0.0), e(w), sub(e(w), dir.map(|c| -l2 * c)), sub(e(0.0), dir.map(|c| -l2 * c))];
    if flip {
        leg1.reverse();
    } else {
        leg2.reverse();
    }
    let p1 = PlanarDevelopment::new(leg1, vec![], 1e-12).unwrap().with_label("leg1");
    let p2 = PlanarDevelopment::new(leg2, vec![], 1e-12).unwrap().with_label("leg2");
    let cyl = Development::new(Bend { r, angle }, Region::slab(0.0, angle, 0.0, w).unwrap(), DevelopOptions { label: "bend".into(), ..opts() }).unwrap();
    let pieces = vec![p1.into(), cyl.into(), p2.into()];
    let joins = [Join { a: 0, b: 1, p: [0.0, 0.0, 0.0], q: [w, 0.0, 0.0], marking: None }, Join { a: 1, b: 2, p: e(0.0), q: e(w), marking: None }];
    connect(pieces, &joins, &ConnectOptions::default()).unwrap()
}

fn assert_rectangle(piece: &FlatPiece, w: f64, len: f64, tol: f64) {
    let area = piece.area();
    assert!((area - w * len).abs() < tol * w * len, "area {area} vs {}", w * len);
    let per = perimeter(&piece.outline);
    assert!((per - 2.0 * (w + len)).abs() < tol * (w + len), "perimeter {per}");
    let dia = diameter(&piece.outline);
    assert!((dia - w.hypot(len)).abs() < tol * len, "diagonal {dia}");
}

#[test]
fn bent_bracket_unfolds_to_one_rectangle() {
    for (angle, flip) in [(FRAC_PI_2, false), (FRAC_PI_2, true), (2.1, false)] {
        let (l1, l2, r, w) = (30.0, 20.0, 5.0, 40.0);
        let c = bracket(l1, l2, r, angle, w, flip);
        assert!(c.seams.is_empty());
        assert_eq!(c.pattern.pieces.len(), 1, "one piece");
        let piece = &c.pattern.pieces[0];
        assert_rectangle(piece, w, l1 + l2 + r * angle, 1e-10);
        assert_eq!(piece.label, "leg1+bend+leg2");
        assert_eq!(piece.bend_lines.len(), 2);
        // the bend lines are parallel to the width and r·θ apart
        let [a, b] = piece.bend_lines[0];
        let [c2, d] = piece.bend_lines[1];
        assert!((d2(a, b) - w).abs() < 1e-10 && (d2(c2, d) - w).abs() < 1e-10);
        let dir = [(b[0] - a[0]) / w, (b[1] - a[1]) / w];
        let gap = ((c2[0] - a[0]) * dir[1] - (c2[1] - a[1]) * dir[0]).abs();
        assert!((gap - r * angle).abs() < 1e-10, "{gap}");
        let rep = c.report();
        assert!(rep.max_length_error_rel < 1e-10 && rep.area_error_rel < 1e-10, "{rep:?}");
        assert!(c.overlaps().is_empty());
        // pieces whose normal disagrees with the first leg's are reflected: the bend's
        // outward normal is −z at the first leg; `flip` makes leg 1 agree and leg 2 not
        let m: Vec<bool> = c.joins.iter().map(|j| j.mirrored).collect();
        assert_eq!(m, if flip { vec![false, true] } else { vec![true, true] }, "{:?}", c.joins);
    }
}

/// Least-squares cubic spline of `f` on `[lo, hi]` with `n` coefficients.
fn fit_spline(f: impl Fn(f64) -> f64, n: usize, lo: f64, hi: f64) -> (SplineSpace, Vec<f64>) {
    let sp = SplineSpace::uniform(3, n, lo, hi).unwrap();
    let m = 20 * n;
    let mut ata = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut atb = nalgebra::DVector::<f64>::zeros(n);
    for i in 0..=m {
        let t = lo + (hi - lo) * i as f64 / m as f64;
        let (first, b) = sp.basis_ders(t, 0);
        for (j, nj) in b[0].iter().enumerate() {
            atb[first + j] += nj * f(t);
            for (k, nk) in b[0].iter().enumerate() {
                ata[(first + j, first + k)] += nj * nk;
            }
        }
    }
    let c = ata.cholesky().unwrap().solve(&atb);
    (sp, c.iter().copied().collect())
}

#[test]
fn bracket_with_a_fitted_type3_bend() {
    // circular cylinder about the x axis: tangent planes z = t y − R√(1 + t²) (u1 ≡ 0),
    // t ∈ [−1, 1] turns the normal by π/2
    let (rr, w, l1, l2) = (5.0, 40.0, 30.0, 20.0);
    let (sp, u0) = fit_spline(|t| -rr * (1.0 + t * t).sqrt(), 60, -1.0, 1.0);
    let n = sp.dim();
    let s = DevelopableType3::try_new(sp, u0, vec![0.0; n]).unwrap();
    let bend = Development::of_type3(&s, 0.0, w, opts()).unwrap();
    let rep = bend.report();
    assert!(rep.max_length_error_rel < 1e-9 && rep.area_error_rel < 1e-9, "{rep:?}");
    // legs: the end tangent planes, extended away from the bend
    let (t0, t1) = (-1.0, 1.0);
    let away0 = [0.0, -1.0, -t0].map(|c| c / (1.0f64 + t0 * t0).sqrt());
    let away1 = [0.0, 1.0, t1].map(|c| c / (1.0f64 + t1 * t1).sqrt());
    let (a0, a1) = (s.point(t0, 0.0), s.point(t0, w));
    let (b0, b1) = (s.point(t1, 0.0), s.point(t1, w));
    let add = |p: [f64; 3], d: [f64; 3], l: f64| [p[0] + l * d[0], p[1] + l * d[1], p[2] + l * d[2]];
    let leg1 = PlanarDevelopment::new(vec![a0, a1, add(a1, away0, l1), add(a0, away0, l1)], vec![], 1e-12).unwrap();
    let leg2 = PlanarDevelopment::new(vec![b0, add(b0, away1, l2), add(b1, away1, l2), b1], vec![], 1e-12).unwrap();
    let joins = [Join { a: 0, b: 1, p: a0, q: a1, marking: None }, Join { a: 1, b: 2, p: b0, q: b1, marking: None }];
    let c = connect(vec![leg1.into(), bend.into(), leg2.into()], &joins, &ConnectOptions::default()).unwrap();
    assert_eq!(c.pattern.pieces.len(), 1);
    // within the fit error of the circle: arc R·π/2
    assert_rectangle(&c.pattern.pieces[0], w, l1 + l2 + rr * FRAC_PI_2, 1e-6);
    assert!(c.report().max_length_error_rel < 1e-9);
}

// ---------------------------------------------------------------- inverse, uv, overlaps

#[test]
fn mapping_both_ways_carries_holes_and_markings() {
    let (s, a, b) = random_type3(2, 42);
    let d = Development::of_type3(&s, a, b, opts()).unwrap().with_placement(Rigid2::rotation(1.1).then(&Rigid2::translation([10.0, 5.0])));
    let (t0, t1) = s.space().domain();
    let mut r = rng(5);
    for _ in 0..100 {
        let (t, x) = (t0 + (t1 - t0) * r(), a + (b - a) * r());
        let uv = d.uv_of(t, x);
        let [tt, xx] = d.param_of_flat(uv, None).unwrap();
        assert!((tt - t).abs() < 1e-10 * (t1 - t0) && (xx - x).abs() < 1e-10 * (b - a));
        let p = d.point(t, x);
        let (uv2, dist) = d.flat_of_point(&p).unwrap();
        assert!(dist < 1e-12 && d2(uv, uv2) < 1e-9);
        assert!(norm(sub(d.point_of_flat(uv).unwrap(), p)) < 1e-9);
        // the lead's foot point agrees on t
        let (tf, _) = torse::fit::foot_point(&s, &p, (t + 0.02 * (t1 - t0)).min(t1));
        assert!((tf - t).abs() < 1e-7, "{tf} vs {t}");
        // Jacobian: lengths of the parameter directions are kept
        let [ft, fx] = d.jacobian(t, x);
        let f = s.ruling_direction(t);
        assert!(((fx[0].hypot(fx[1])) - norm(f)).abs() < 1e-12 * norm(f));
        let _ = ft;
    }
    // a circular hole in the parameter plane: its flat area is its 3D area
    let (tc, xc, rad) = (0.5 * (t0 + t1), 0.5 * (a + b), 0.1);
    let hole: Vec<[f64; 2]> = (0..64)
        .map(|k| {
            let th = TAU * k as f64 / 64.0;
            [tc + rad * (t1 - t0) * th.cos(), xc + rad * (b - a) * th.sin()]
        })
        .collect();
    let region = Region::polygon(d.region().outer().to_vec(), vec![hole.clone()]).unwrap();
    let dh = d.with_region(region).unwrap();
    let rep = dh.report();
    assert!(rep.area_error_rel < 1e-9 && rep.max_length_error_rel < 1e-9, "{rep:?}");
    let piece = dh.flat_piece();
    assert_eq!(piece.holes.len(), 1);
    let inner = d.with_region(Region::polygon(hole.clone(), vec![]).unwrap()).unwrap();
    let ha = inner.area_3d(1e-13).0;
    assert!((shoelace(&piece.holes[0]).abs() - ha).abs() < 1e-4 * ha);
    // markings: an open polyline carried across stays on its rulings' images
    let mark = d.map_polyline(&[[t0 + 0.1, a + 0.1], [t1 - 0.1, b - 0.1]], 1e-7);
    for p in &mark {
        let [t, x] = d.param_of_flat(*p, None).unwrap();
        let s_ = (t - (t0 + 0.1)) / (t1 - t0 - 0.2);
        assert!((x - (a + 0.1 + s_ * (b - a - 0.2))).abs() < 1e-5, "marking off its line");
    }
    // texture coordinates
    let uvn = d.uv_normalized(tc, xc);
    assert!(uvn.iter().all(|v| (0.0..=1.0).contains(v)));
    assert_eq!(d.uv_of(tc, xc), d.flat(tc, xc).unwrap());
}

#[test]
fn overlaps_are_found_and_split_away() {
    // a wide cone over 1.25 turns develops to a sector of more than 2π
    let alpha = 70f64.to_radians();
    let th = (0.0, 2.5 * PI);
    let d = Development::new(Cone { alpha, theta: th }, Region::slab(th.0, th.1, 1.0, 3.0).unwrap(), opts()).unwrap();
    let pattern = d.pattern(torse::mesh::LengthUnit::Millimetre);
    let ov = find_overlaps(&pattern);
    assert!(!ov.is_empty() && ov[0].kind == OverlapKind::SelfIntersection, "{ov:?}");
    let parts = d.split_at_overlaps(8).unwrap();
    assert!(parts.len() >= 2);
    let pieces: Vec<FlatPiece> = parts.iter().map(|p| p.flat_piece()).collect();
    let total: f64 = parts.iter().map(|p| p.report().area_flat).sum();
    assert!((total - d.report().area_3d).abs() < 1e-9 * total);
    assert!(find_overlaps(&FlatPattern { pieces, unit: torse::mesh::LengthUnit::Millimetre }).is_empty());
    // round trip through a split piece's own placement
    let p = &parts[1];
    let (t, x) = (0.5 * (p.region().t_range().0 + p.region().t_range().1), 2.0);
    let back = p.param_of_flat(p.uv_of(t, x), None).unwrap();
    assert!((back[0] - t).abs() < 1e-10 && (back[1] - x).abs() < 1e-10);

    // two pieces on top of each other
    let c1 = Development::new(Cylinder { r: 2.0, theta: (0.0, 1.0) }, Region::slab(0.0, 1.0, 0.0, 1.0).unwrap(), opts()).unwrap();
    let c2 = c1.clone().with_placement(Rigid2::translation([0.5, 0.5]));
    let pat = FlatPattern { pieces: vec![c1.flat_piece(), c2.flat_piece()], unit: torse::mesh::LengthUnit::Millimetre };
    let ov = find_overlaps(&pat);
    assert!(ov.iter().any(|o| o.piece_a == 0 && o.piece_b == 1), "{ov:?}");
    let c3 = c1.clone().with_placement(Rigid2::translation([2.0, 0.0]));
    let pat = FlatPattern { pieces: vec![c1.flat_piece(), c3.flat_piece()], unit: torse::mesh::LengthUnit::Millimetre };
    assert!(find_overlaps(&pat).is_empty(), "pieces that touch along an edge do not overlap");
}

#[test]
fn folds_along_the_curve_of_regression_are_reported() {
    // a tangent surface whose curve of regression lies inside the slab
    let sp = SplineSpace::uniform(3, 8, -0.6, 0.6).unwrap();
    let g = sp.greville();
    let u1: Vec<f64> = g.iter().map(|t| 0.3 + 0.8 * t * t).collect();
    let u0: Vec<f64> = u1.iter().zip(&g).map(|(u, t)| -0.2 * u + 0.3 * t + 0.2 * t * t * t).collect();
    let s = DevelopableType3::try_new(sp, u0, u1).unwrap();
    assert!(s.regression_in_slab(-1.0, 1.0, 500).meets_slab);
    let d = Development::of_type3(&s, -1.0, 1.0, opts()).unwrap();
    let rep = d.report();
    assert!(rep.folds, "{rep:?}");
    // lengths are still kept (the map is a local isometry), the areas disagree
    assert!(rep.max_length_error_rel < 1e-9);
    assert!(rep.area_error_rel > 1e-6);
    assert!(d.split_at_overlaps(8).is_err());
}

#[test]
fn adaptive_integration_bounds_its_error() {
    // many turns on one span: the interpolants must bisect
    let th = 60.0;
    for tol in [1e-12, 1e-6] {
        let o = DevelopOptions { rel_tol: tol, ..opts() };
        let d = Development::new(Cone { alpha: 0.4, theta: (0.0, th) }, Region::slab(0.0, th, 1.0, 2.0).unwrap(), o).unwrap();
        assert!(d.converged() && (tol > 1e-9 || d.span_count() > 1), "tol {tol}: {d:?}");
        // exact: the image of the circle x = 2 is an arc of radius 2 about the apex image
        let apex = d.uv_of(0.0, 0.0);
        let sa = 0.4f64.sin();
        let mut worst = 0.0f64;
        for k in 0..=200 {
            let t = th * k as f64 / 200.0;
            worst = worst.max((d2(d.uv_of(t, 2.0), apex) - 2.0).abs());
            // the angle swept so far: sin α · θ (mod 2π), from the chord to the start
            let chord = d2(d.uv_of(t, 2.0), d.uv_of(0.0, 2.0));
            let exact = 2.0 * 2.0 * (0.5 * sa * t).sin().abs();
            worst = worst.max((chord - exact).abs());
        }
        assert!(worst <= d.estimated_error().max(1e-13), "tol {tol}: error {worst:e} above the estimate {:e}", d.estimated_error());
        assert!(d.estimated_error() < 100.0 * tol * d.flat_size(), "estimate {:e}", d.estimated_error());
    }
}
