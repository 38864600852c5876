//! Unit tests of the development of type-(3) surfaces.
use super::geom2::{dist2, signed_area};
use super::surface::{cross, dot, norm, sub};
use super::*;
use crate::bspline::SplineSpace;
use crate::dual::DevelopableType3;

fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed.wrapping_mul(2862933555777941757).wrapping_add(3037000493);
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn tangent_surface(seed: u64) -> DevelopableType3 {
    let sp = SplineSpace::uniform(3, 8, -0.6, 0.7).unwrap();
    let g = sp.greville();
    let mut r = lcg(seed);
    let u1: Vec<f64> = g.iter().map(|t| 0.3 + 0.8 * t * t + 0.004 * r()).collect();
    let u0: Vec<f64> = u1.iter().zip(&g).map(|(u, t)| -4.0 * u + 0.3 * t + 0.004 * r()).collect();
    DevelopableType3::try_new(sp, u0, u1).unwrap()
}

#[test]
fn type3_frame_matches_finite_differences() {
    let s = tangent_surface(3);
    for t in [-0.5, 0.01, 0.33, 0.6] {
        for x in [-1.0, 0.4] {
            let f = s.frame(t, x);
            let h = 1e-6;
            let (fp, fm) = (s.frame(t + h, x), s.frame(t - h, x));
            let dx = [0, 1, 2].map(|k| (fp.point[k] - fm.point[k]) / (2.0 * h));
            let dr = [0, 1, 2].map(|k| (fp.ruling[k] - fm.ruling[k]) / (2.0 * h));
            assert!(norm(sub(dx, f.point_dt)) < 1e-7 * (1.0 + norm(dx)));
            assert!(norm(sub(dr, f.ruling_dt)) < 1e-7 * (1.0 + norm(dr)));
            assert!(dot(f.normal, f.ruling).abs() < 1e-14 * norm(f.ruling));
            assert!(dot(f.normal, f.point_dt).abs() < 1e-13 * (1.0 + norm(f.point_dt)));
            // along the ruling: X(t, x + 1) = X(t, x) + r
            let q = s.point(t, x + 1.0);
            assert!(norm(sub(q, super::surface::add(f.point, f.ruling))) < 1e-12);
            // type-(3) identity r × w = ρ N
            let w = [0.0, 1.0, t];
            let c = cross(f.ruling, w);
            assert!(norm(cross(c, f.normal)) < 1e-13 * norm(c) && dot(c, f.normal) > 0.0);
        }
    }
}

#[test]
fn tangent_surface_develops_isometrically() {
    for seed in 0..4 {
        let s = tangent_surface(seed);
        let rep = s.regression_in_slab(-1.0, 1.0, 400);
        assert!(!rep.meets_slab, "seed {seed}");
        let d = Development::of_type3(&s, -1.0, 1.0, DevelopOptions::default()).unwrap();
        let r = d.report();
        assert!(r.max_length_error_rel < 1e-10, "{r:?}");
        assert!(r.area_error_rel < 1e-10, "{r:?}");
        assert!(!r.folds && d.converged());
        let (a, _) = s.to_patch(-1.0, 1.0).unwrap().area_adaptive(1e-12);
        assert!((a - r.area_3d).abs() < 1e-9 * a, "{a} vs {}", r.area_3d);
        assert!(r.estimated_integration_error < 1e-9 * d.flat_size());
    }
}

#[test]
fn inverse_maps_round_trip() {
    let s = tangent_surface(7);
    let d = Development::of_type3(&s, -1.0, 1.0, DevelopOptions { mirror: true, ..Default::default() })
        .unwrap()
        .with_placement(Rigid2::rotation(0.3).then(&Rigid2::translation([2.0, -1.0])));
    let mut r = lcg(11);
    for _ in 0..50 {
        let (t, x) = (0.05 + 0.6 * r(), 0.95 * r());
        let uv = d.uv_of(t, x);
        let back = d.param_of_flat(uv, None).unwrap();
        assert!((back[0] - t).abs() < 1e-11 && (back[1] - x).abs() < 1e-10, "{back:?} vs {t} {x}");
        let p = d.point(t, x);
        let ([tt, xx], dist) = d.param_of_point(&p).unwrap();
        assert!(dist < 1e-12 && (tt - t).abs() < 1e-10 && (xx - x).abs() < 1e-10);
        let (uv2, _) = d.flat_of_point(&p).unwrap();
        assert!(dist2(uv, uv2) < 1e-10);
        let p2 = d.point_of_flat(uv).unwrap();
        assert!(norm(sub(p, p2)) < 1e-10);
    }
}

#[test]
fn cylinder_rulings_stay_parallel_and_width_is_the_section_length() {
    let sp = SplineSpace::uniform(3, 9, -0.8, 0.8).unwrap();
    let g = sp.greville();
    let u1: Vec<f64> = g.iter().map(|t| 0.2 - 0.3 * t).collect();
    let u0: Vec<f64> = g.iter().map(|t| 1.5 * (t * 1.7).cos() + 0.2 * t).collect();
    let s = DevelopableType3::try_new(sp, u0, u1).unwrap();
    let d = Development::of_type3(&s, 0.0, 2.0, DevelopOptions::default()).unwrap();
    let e0 = d.flat_ruling_direction(-0.8);
    for t in [-0.3, 0.2, 0.8] {
        let e = d.flat_ruling_direction(t);
        assert!((e[0] * e0[1] - e[1] * e0[0]).abs() < 1e-13);
    }
    // width across the rulings = length of the section by a plane normal to them
    let r = s.ruling_direction(0.0);
    let rn = norm(r);
    let (mut len, n) = (0.0, 20000);
    let mut prev: Option<[f64; 3]> = None;
    for i in 0..=n {
        let t = -0.8 + 1.6 * i as f64 / n as f64;
        let p = s.point(t, 1.0);
        // project onto the plane normal to r
        let q = super::surface::axpy(p, -dot(p, r) / (rn * rn), r);
        if let Some(pp) = prev {
            len += norm(sub(q, pp));
        }
        prev = Some(q);
    }
    let a = d.uv_of(-0.8, 1.0);
    let b = d.uv_of(0.8, 1.0);
    let across = ((b[0] - a[0]) * e0[1] - (b[1] - a[1]) * e0[0]).abs();
    assert!((across - len).abs() < 1e-7 * len, "{across} vs {len}");
}

#[test]
fn cone_apex_develops_to_one_point() {
    let sp = SplineSpace::uniform(4, 9, -0.9, 0.9).unwrap();
    let g = sp.greville();
    let u1: Vec<f64> = g.iter().map(|t| 0.5 + 0.4 * t * t - 0.1 * t).collect();
    let xa = 3.0;
    let u0: Vec<f64> = u1.iter().zip(&g).map(|(u, t)| -xa * u + 0.4 * t - 0.2).collect();
    let s = DevelopableType3::try_new(sp, u0, u1).unwrap();
    let d = Development::of_type3(&s, -1.0, 1.0, DevelopOptions::default()).unwrap();
    let apex = d.uv_of(-0.9, xa);
    for t in [-0.5, 0.0, 0.4, 0.9] {
        assert!(dist2(d.uv_of(t, xa), apex) < 1e-11, "t = {t}");
    }
    // distance from the apex is preserved
    for (t, x) in [(0.1, -0.5), (0.7, 0.9)] {
        let l3 = norm(sub(s.point(t, x), s.point(t, xa)));
        assert!((dist2(d.uv_of(t, x), apex) - l3).abs() < 1e-11 * l3);
    }
}

#[test]
fn trimmed_region_with_hole_and_bend_lines() {
    let s = tangent_surface(5);
    let outer = vec![[-0.5, -0.8], [0.6, -0.6], [0.5, 0.9], [-0.4, 0.7]];
    let hole = vec![[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]];
    let region = Region::polygon(outer, vec![hole]).unwrap();
    let opts = DevelopOptions { bend_lines: BendLines::Knots, chord_tol: Some(1e-6), label: "trim".into(), ..Default::default() };
    let d = Development::new(s.clone(), region, opts).unwrap();
    let piece = d.flat_piece();
    assert!(signed_area(&piece.outline) > 0.0 && signed_area(&piece.holes[0]) < 0.0);
    let r = d.report();
    assert!(r.max_length_error_rel < 1e-10 && r.area_error_rel < 1e-10, "{r:?}");
    // the polygon area of the outline is close to the true area (chord error only)
    assert!((piece.area() - r.area_flat).abs() < 1e-4 * r.area_flat);
    assert!(!piece.bend_lines.is_empty());
    for [a, b] in &piece.bend_lines {
        let t = d.param_of_flat(*a, None).unwrap()[0];
        let t2 = d.param_of_flat(*b, None).unwrap()[0];
        assert!((t - t2).abs() < 1e-9, "a bend line is a ruling");
    }
    assert!(find_overlaps(&crate::pattern::FlatPattern { pieces: vec![piece], unit: crate::mesh::LengthUnit::Millimetre }).is_empty());
}

#[test]
fn rejects_bad_input() {
    let s = tangent_surface(1);
    assert!(Region::slab(0.0, 0.0, 0.0, 1.0).is_err());
    assert!(Development::new(s.clone(), Region::slab(-2.0, 0.0, 0.0, 1.0).unwrap(), DevelopOptions::default()).is_err());
    assert!(Development::of_type3(&s, 1.0, 1.0, DevelopOptions::default()).is_err());
    let d = Development::of_type3(&s, -1.0, 1.0, DevelopOptions::default()).unwrap();
    assert!(d.flat(5.0, 0.0).is_err());
    assert!(d.param_of_point(&[f64::NAN, 0.0, 0.0]).is_err());
}

#[test]
fn rotated_surface_develops_congruently() {
    let s = tangent_surface(2);
    let (c, sn) = (0.6f64.cos(), 0.6f64.sin());
    let rot = [[c, 0.0, sn], [0.0, 1.0, 0.0], [-sn, 0.0, c]];
    let moved = InFrame::new(s.clone(), rot, [1.0, 2.0, 3.0]).unwrap();
    let region = Region::slab(-0.6, 0.7, -1.0, 1.0).unwrap();
    let d1 = Development::new(s, region.clone(), DevelopOptions::default()).unwrap();
    let d2 = Development::new(moved, region, DevelopOptions::default()).unwrap();
    for (p, q) in [((-0.5, -1.0), (0.6, 0.8)), ((0.0, 0.3), (0.2, -0.9))] {
        let a = dist2(d1.uv_of(p.0, p.1), d1.uv_of(q.0, q.1));
        let b = dist2(d2.uv_of(p.0, p.1), d2.uv_of(q.0, q.1));
        assert!((a - b).abs() < 1e-12 * a);
    }
    assert!(InFrame::new(tangent_surface(2), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], [0.0; 3]).is_err());
}

#[test]
fn developed_directrix_has_the_geodesic_curvature() {
    // MATH.md §7: same arc length, curvature κ_g = ⟨C'', N × C'⟩/|C'|³, ruling angles kept
    let s = tangent_surface(9);
    let d = Development::of_type3(&s, -1.0, 1.0, DevelopOptions { directrix_x: Some(0.3), ..Default::default() }).unwrap();
    let x0 = d.directrix_x();
    for t in [-0.45, -0.1, 0.2, 0.55] {
        let (a, b) = s.ders(t);
        let w = [0.0, 1.0, t];
        let m = -(a[2] + x0 * b[2]);
        let dm = -(a[3] + x0 * b[3]);
        let c1 = super::surface::scale(w, m);
        let c2 = super::surface::axpy(super::surface::scale(w, dm), m, [0.0, 0.0, 1.0]);
        let n = s.frame(t, x0).normal;
        let kg = dot(c2, cross(n, c1)) / norm(c1).powi(3);
        // flat curvature from the computed map: p' exactly, p'' by central differences
        let h = 1e-5;
        let [p1, _] = d.jacobian(t, x0);
        let [pp, _] = d.jacobian(t + h, x0);
        let [pm, _] = d.jacobian(t - h, x0);
        let p2 = [(pp[0] - pm[0]) / (2.0 * h), (pp[1] - pm[1]) / (2.0 * h)];
        let kf = (p1[0] * p2[1] - p1[1] * p2[0]) / p1[0].hypot(p1[1]).powi(3);
        assert!((kf - kg).abs() < 1e-6 * kg.abs().max(1.0), "t = {t}: {kf} vs {kg}");
        assert!((p1[0].hypot(p1[1]) - norm(c1)).abs() < 1e-12 * norm(c1), "speed");
        // the angle between ruling and directrix, at any x
        for x in [-0.8, 0.6] {
            let f = s.frame(t, x);
            let [ft, fx] = d.jacobian(t, x);
            let cos3 = dot(f.point_dt, f.ruling) / (norm(f.point_dt) * norm(f.ruling));
            let cosf = (ft[0] * fx[0] + ft[1] * fx[1]) / (ft[0].hypot(ft[1]) * fx[0].hypot(fx[1]));
            assert!((cos3 - cosf).abs() < 1e-12);
        }
    }
}

#[test]
fn developments_are_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Development>();
    assert_send_sync::<PieceDevelopment>();
    let d = Development::of_type3(&tangent_surface(4), -1.0, 1.0, DevelopOptions::default()).unwrap();
    let (lo, hi) = d.uv_bounds();
    assert!(hi[0] > lo[0] && hi[1] > lo[1]);
    let uv = d.uv_normalized(0.0, 0.0);
    assert!(uv.iter().all(|v| (0.0..=1.0).contains(v)));
}

#[test]
fn ruling_index_matches_a_scan_of_all_edges() {
    // star-shaped loops with many vertices (several crossings per ruling), a hole,
    // repeated vertex parameters and vertical edges
    let mut r = lcg(11);
    let n = 400;
    let outer: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let rad = 1.0 + 0.4 * (7.0 * a).sin() + 0.05 * r();
            // snap some parameters so that vertices share t exactly
            let t = if i % 5 == 0 { (rad * a.cos() * 64.0).round() / 64.0 } else { rad * a.cos() };
            [t, rad * a.sin()]
        })
        .collect();
    let hole = vec![[-0.2, -0.1], [0.2, -0.1], [0.2, 0.1], [0.0, 0.15], [-0.2, 0.1]];
    let region = Region::polygon(outer.clone(), vec![hole]).unwrap();
    let mut ts: Vec<f64> = outer.iter().map(|p| p[0]).collect();
    ts.extend([-0.2, 0.2, 0.0, -3.0, 3.0, f64::NAN]);
    for k in 0..2000 {
        ts.push(1.6 * r() + if k % 3 == 0 { 1e-17 } else { 0.0 });
    }
    let mut crossings = 0;
    for t in ts {
        let (a, b) = (region.x_intervals(t), region.x_intervals_scan(t));
        assert_eq!(a, b, "t = {t}");
        crossings += a.len();
    }
    assert!(crossings > 2000, "{crossings}");
    // the area of a slab agrees with the rectangle's
    let s = tangent_surface(5);
    let d = Development::new(s.clone(), Region::slab(-0.5, 0.6, -0.3, 0.4).unwrap(), DevelopOptions::default()).unwrap();
    let rep = d.report();
    assert!(rep.area_error_rel < 1e-10, "{rep:?}");
}
