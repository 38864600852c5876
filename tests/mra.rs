//! Multiresolution (paper §4.5): B-spline wavelets on the dual curve and cone splines.
use std::f64::consts::TAU;
use torse::bspline::SplineSpace;
use torse::dual::{DevelopableType2, DevelopableType3};
use torse::error::Error;
use torse::fit::f2;
use torse::metric::PlaneMetric;
use torse::mra::wavelet::{dyadic_filter_bank, inner_product};
use torse::mra::{
    cone_spline_approximation, cone_spline_between_loops, dyadic_space, figure9_svg, joint_projection, ConeKind, ConeSpline, ConvexPolygon, DevelopOptions,
    DeviationForm, Ellipse, FlatLayout, Multires, SupportFunction, TrigSpline, TrigSplineSpace,
};

/// A reproducible pseudo-random sequence in [−1, 1].
fn noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// The slab x ∈ [0.5, 2.5], y ∈ [0, 1]: its (1, x) block is not diagonal.
fn slab_metric() -> PlaneMetric {
    PlaneMetric::polygon(&[[0.5, 0.0], [2.5, 0.0], [2.5, 1.0], [0.5, 1.0]])
}

/// A smooth type-(3) surface on the dyadic space V_level: coefficients sampled from
/// analytic functions at the Greville abscissae.
fn smooth_surface(level: usize) -> DevelopableType3 {
    let sp = dyadic_space(3, level, -0.6, 0.8).unwrap();
    let g = sp.greville();
    let u0 = g.iter().map(|t| 0.4 * (2.0 * t).sin() + 0.1 * t * t).collect();
    let u1 = g.iter().map(|t| 0.3 * (1.5 * t).cos() - 0.2 * t).collect();
    DevelopableType3::try_new(sp, u0, u1).unwrap()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn wavelet_decomposition_then_reconstruction_is_the_identity() {
    let sp = dyadic_space(3, 6, -0.6, 0.8).unwrap();
    let n = sp.dim();
    let u0 = noise(1, n);
    let u1 = noise(2, n);
    let s = DevelopableType3::try_new(sp.clone(), u0.clone(), u1.clone()).unwrap();
    for coarsest in [0, 2, 5] {
        let m = Multires::decompose(&s, coarsest, &slab_metric()).unwrap();
        assert_eq!(m.finest_level(), 6);
        assert_eq!(m.details.len(), 6 - coarsest);
        let r = m.reconstruct(6).unwrap();
        assert_eq!(r.space(), &sp);
        assert!(max_abs_diff(r.u0(), &u0) < 1e-12, "{}", max_abs_diff(r.u0(), &u0));
        assert!(max_abs_diff(r.u1(), &u1) < 1e-12);
        // every level is a type-(3) surface on V_j
        for j in coarsest..=6 {
            let sj = m.reconstruct(j).unwrap();
            assert_eq!(sj.space().dim(), (1 << j) + 3);
        }
    }
}

#[test]
fn details_are_orthogonal_to_the_coarse_space_in_the_plane_metric() {
    let metric = slab_metric();
    let m2: Vec<Vec<f64>> = metric.block_1x().iter().map(|r| r.to_vec()).collect();
    assert!(m2[0][1].abs() > 0.5, "the test wants a non-diagonal M₂");
    for level in [1, 3] {
        let bank = dyadic_filter_bank(3, level, -0.6, 0.8).unwrap();
        let fine = dyadic_space(3, level + 1, -0.6, 0.8).unwrap();
        let col = |mat: &nalgebra::DMatrix<f64>, i: usize| -> Vec<f64> { mat.column(i).iter().copied().collect() };
        let zero = vec![0.0; fine.dim()];
        let mut worst = 0.0f64;
        for a in 0..bank.detail_dim() {
            for r in 0..bank.coarse_dim() {
                for p in 0..2 {
                    for q in 0..2 {
                        // ψ_a e_p and φ_r e_q as vector splines on V_{j+1}
                        let mut psi = vec![zero.clone(), zero.clone()];
                        psi[p] = col(bank.q(), a);
                        let mut phi = vec![zero.clone(), zero.clone()];
                        phi[q] = col(bank.p(), r);
                        let ip = inner_product(&fine, &psi, &phi, &m2).unwrap();
                        let nn = (inner_product(&fine, &psi, &psi, &m2).unwrap() * inner_product(&fine, &phi, &phi, &m2).unwrap()).sqrt();
                        worst = worst.max(ip.abs() / nn);
                    }
                }
            }
        }
        assert!(worst < 1e-12, "level {level}: relative ⟨ψ, φ⟩_M = {worst:e}");
    }
}

#[test]
fn coarse_levels_are_the_f2_projections_and_details_add_up() {
    let s = smooth_surface(6);
    let metric = slab_metric();
    let m = Multires::decompose(&s, 2, &metric).unwrap();
    let norms = m.detail_norms();
    assert_eq!(norms.len(), 4);
    for j in [2, 4] {
        let coarse = m.reconstruct(j).unwrap();
        let target = dyadic_space(3, j, -0.6, 0.8).unwrap();
        let f2r = f2::approximate(&s, &target, &metric, (0.5, 2.5)).unwrap();
        // the same best approximation (orthogonal projection in ⟨·,·⟩_M)
        assert!(max_abs_diff(coarse.u0(), f2r.surface.u0()) < 1e-10);
        assert!(max_abs_diff(coarse.u1(), f2r.surface.u1()) < 1e-10);
        // Pythagoras: F2 between the level and the finest = Σ of the finer details²
        let d2 = m.distance_to_finest(j).powi(2);
        assert!((d2 - f2r.objective).abs() <= 1e-9 * f2r.objective.max(1e-300), "{d2} vs {}", f2r.objective);
    }
    // smooth data: details shrink level by level
    for w in norms.windows(2) {
        assert!(w[1] < 0.5 * w[0], "{norms:?}");
    }
}

#[test]
fn truncation_picks_the_coarsest_level_within_tolerance() {
    let s = smooth_surface(6);
    let m = Multires::decompose(&s, 0, &slab_metric()).unwrap();
    let tol = 1e-4;
    let tr = m.truncate_to_tolerance(tol, (0.5, 2.5)).unwrap();
    assert!(tr.within_tolerance);
    assert!(tr.deviation < tol);
    assert!(tr.level > 0 && tr.level < 6, "level {}", tr.level);
    let (_, before) = tr.tried[tr.tried.len() - 2];
    assert!(before >= tol, "{:?}", tr.tried);
    assert_eq!(tr.surface.space().dim(), (1 << tr.level) + 3);
    // the finest level reproduces the surface
    let all = m.truncate_to_tolerance(1e-11, (0.5, 2.5)).unwrap();
    assert_eq!(all.level, 6);
    assert!(all.deviation < 1e-11, "{:?}", all.tried);
    assert!(matches!(m.truncate_to_tolerance(-1.0, (0.5, 2.5)), Err(Error::Geometry(_))));
}

#[test]
fn non_dyadic_input_is_projected_first_and_the_error_reported() {
    let sp = SplineSpace::uniform(3, 13, -0.6, 0.8).unwrap();
    let g = sp.greville();
    let u0: Vec<f64> = g.iter().map(|t| 0.4 * (2.0 * t).sin()).collect();
    let u1: Vec<f64> = g.iter().map(|t| 0.3 * (1.5 * t).cos()).collect();
    let s = DevelopableType3::try_new(sp, u0, u1).unwrap();
    assert!(matches!(Multires::decompose(&s, 0, &slab_metric()), Err(Error::InvalidSpace(_))));
    let (m, rep) = Multires::decompose_projected(&s, 5, 1, &slab_metric(), (0.5, 2.5)).unwrap();
    assert!(rep.projected);
    assert!(rep.max_deviation > 0.0 && rep.max_deviation < 1e-4, "{rep:?}");
    assert_eq!(m.finest_level(), 5);
    // truncation measures against the input, so the finest level carries the projection error
    let tr = m.truncate_to_tolerance(1e-2, (0.5, 2.5)).unwrap();
    assert!(tr.within_tolerance);
    let exact = smooth_surface(4);
    let (_, rep2) = Multires::decompose_projected(&exact, 4, 1, &slab_metric(), (0.5, 2.5)).unwrap();
    assert!(!rep2.projected && rep2.max_deviation == 0.0);
    // a measure on a line x = const is not a metric (Lemma 4)
    let line = PlaneMetric::point_masses(&[[1.0, 0.0], [1.0, 1.0]], None);
    assert!(matches!(Multires::decompose(&exact, 0, &line), Err(Error::DegenerateRegion { .. })));
}

#[test]
fn type2_dual_curve_decomposes_in_r3() {
    let sp = dyadic_space(3, 4, 0.0, 1.0).unwrap();
    let n = sp.dim();
    let (a, b, c) = (noise(7, n), noise(8, n), noise(9, n));
    let s = DevelopableType2::try_new(sp, a.clone(), b.clone(), c.clone()).unwrap();
    let metric = PlaneMetric::polygon(&[[0.0, 0.0], [2.0, 0.3], [1.5, 1.7], [0.2, 1.0]]);
    let m = Multires::decompose_type2(&s, 1, &metric).unwrap();
    assert_eq!(m.coordinates(), 3);
    let r = m.reconstruct_type2(4).unwrap();
    for (x, y) in r.coeffs().iter().zip([&a, &b, &c]) {
        assert!(max_abs_diff(x, y) < 1e-12);
    }
    assert!(m.reconstruct(4).is_err());
}

/// Exactly a cone spline at level 4: random coefficients, radii kept positive.
fn random_cone_spline_functions(level: usize) -> (TrigSplineSpace, TrigSpline, TrigSpline) {
    let sp = TrigSplineSpace::new(level).unwrap();
    let n = sp.dim();
    let x0: Vec<f64> = noise(11, n).iter().map(|v| 2.0 + 0.1 * v).collect();
    let x1: Vec<f64> = noise(12, n).iter().map(|v| 1.2 + 0.1 * v).collect();
    let (g0, g1) = (sp.spline(&x0).unwrap(), sp.spline(&x1).unwrap());
    (sp, g0, g1)
}

#[test]
fn a_cone_spline_is_reproduced_exactly_at_its_level_and_above() {
    let (_, g0, g1) = random_cone_spline_functions(4);
    let (d0, d1) = g0.continuity_defect();
    assert!(d0 < 1e-14 && d1 < 1e-13);
    for form in [DeviationForm::SumOfSquares, DeviationForm::Integrated] {
        let cs = ConeSpline::approximate(&g0, &g1, 1.0, 5, form).unwrap();
        let l4 = &cs.levels[2];
        assert_eq!(l4.level, 4);
        assert!(l4.support_deviation_bottom < 1e-12 && l4.support_deviation_top < 1e-12, "{l4:?}");
        assert!(l4.deviation_bottom < 1e-12 && l4.deviation_top < 1e-12);
        assert!(l4.distance17 < 1e-24);
        let l3 = &cs.levels[1];
        assert!(l3.deviation_bottom > 1e-6);
        // at level 5 (finer) too: V₄ ⊂ V₅
        for phi in (0..100).map(|i| TAU * i as f64 / 100.0) {
            assert!((cs.bottom.eval(phi) - g0.eval(phi)).abs() < 1e-12);
            assert!((cs.top.eval(phi) - g1.eval(phi)).abs() < 1e-12);
        }
    }
    // and the projection at level 4 returns the coefficients themselves
    let (sp, g0, _) = random_cone_spline_functions(4);
    let back = sp.project(&g0).unwrap();
    for (a, b) in back.local().iter().zip(g0.local()) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-11 * (1.0 + b[k].abs()));
        }
    }
}

fn duct() -> (Ellipse, Ellipse) {
    (Ellipse { centre: [0.0, 0.0], a: 2.0, b: 1.0, angle: 0.2 }, Ellipse::circle([0.6, 0.3], 0.9))
}

#[test]
fn the_error_falls_as_levels_rise_for_a_smooth_duct() {
    let (e, c) = duct();
    let cs = ConeSpline::approximate(&e, &c, 1.0, 7, DeviationForm::Integrated).unwrap();
    let devs: Vec<f64> = cs.levels.iter().map(|l| l.deviation_bottom).collect();
    for w in devs.windows(2) {
        assert!(w[1] < 0.5 * w[0], "{devs:?}");
    }
    assert!(devs[devs.len() - 1] < 1e-4, "{devs:?}");
    // the circle is a cone spline at every level
    for l in &cs.levels {
        assert!(l.deviation_top < 1e-12 && l.support_deviation_top < 1e-12, "{l:?}");
        assert!(l.distance17 >= 0.0);
    }
    let d17: Vec<f64> = cs.levels.iter().map(|l| l.distance17).collect();
    for w in d17.windows(2) {
        assert!(w[1] < w[0]);
    }
}

#[test]
fn corollary9_joint_minimisation_equals_separate_projections() {
    let poly = ConvexPolygon::new(&[[0.0, 0.0], [3.0, -0.5], [3.5, 1.0], [1.0, 2.2], [-0.5, 1.2]]).unwrap();
    let (e, _) = duct();
    let sp = TrigSplineSpace::new(4).unwrap();
    let (s0, s1) = (sp.project(&poly).unwrap(), sp.project(&e).unwrap());
    for form in [DeviationForm::SumOfSquares, DeviationForm::Integrated] {
        let (j0, j1) = joint_projection(&sp, &poly, &e, form).unwrap();
        for phi in (0..200).map(|i| TAU * i as f64 / 200.0) {
            assert!((j0.eval(phi) - s0.eval(phi)).abs() < 1e-12);
            assert!((j1.eval(phi) - s1.eval(phi)).abs() < 1e-12);
        }
        // the optimum of (17): any perturbation within V₄ × V₄ increases it
        let best = torse::mra::distance17(&poly, &e, &s0, &s1, form);
        let x0 = sp.project_coeffs(&poly).unwrap();
        let x1 = sp.project_coeffs(&e).unwrap();
        for seed in 0..4 {
            let p = noise(100 + seed, 2 * sp.dim());
            let y0: Vec<f64> = x0.iter().zip(&p).map(|(a, b)| a + 1e-3 * b).collect();
            let y1: Vec<f64> = x1.iter().zip(&p[sp.dim()..]).map(|(a, b)| a + 1e-3 * b).collect();
            let d = torse::mra::distance17(&poly, &e, &sp.spline(&y0).unwrap(), &sp.spline(&y1).unwrap(), form);
            assert!(d > best, "{d} ≤ {best}");
        }
    }
}

#[test]
fn horizontal_sections_of_every_cone_are_circles() {
    let (e, c) = duct();
    let cs = ConeSpline::approximate(&e, &c, 1.0, 4, DeviationForm::SumOfSquares).unwrap();
    assert_eq!(cs.cones.len(), 16);
    for cone in &cs.cones {
        let patch = cone.rational_patch();
        assert_eq!(patch.degree, 2);
        let (t0, t1) = patch.t_domain();
        for s in [0.0, 0.25, 0.6, 1.0] {
            let (centre, radius) = cone.section(s);
            for k in 0..=20 {
                let t = t0 + (t1 - t0) * k as f64 / 20.0;
                let p = patch.eval(s, t).unwrap();
                assert!((p[2] - centre[2]).abs() < 1e-14);
                let r = (p[0] - centre[0]).hypot(p[1] - centre[1]);
                assert!((r - radius.abs()).abs() < 1e-12, "cone {} s {s}: {r} vs {radius}", cone.index);
            }
        }
        // rulings go through the apex
        if let ConeKind::Cone { apex } = cone.kind {
            for phi in [cone.phi[0], 0.5 * (cone.phi[0] + cone.phi[1]), cone.phi[1]] {
                let (a, b) = (cone.point(0.0, phi), cone.point(1.0, phi));
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [apex[0] - a[0], apex[1] - a[1], apex[2] - a[2]];
                let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
                let l = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt() * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                assert!((cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt() < 1e-11 * l);
            }
        }
    }
    // G1: neighbouring patches meet along the same ruling with the same tangent plane
    let patches = cs.patches();
    for i in 0..patches.len() {
        let (a, b) = (&patches[i], &patches[(i + 1) % patches.len()]);
        let (_, ta) = a.t_domain();
        let (tb, _) = b.t_domain();
        for s in [0.0, 0.5, 1.0] {
            let [pa, sa, ra] = a.derivatives(s, ta).unwrap();
            let [pb, sb, rb] = b.derivatives(s, tb).unwrap();
            let d = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2)).sqrt();
            assert!(d < 1e-12, "ruling gap {d}");
            let n = |u: [f64; 3], v: [f64; 3]| {
                let c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
                let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
                c.map(|x| x / l)
            };
            let (na, nb) = (n(sa, ra), n(sb, rb));
            let dot = na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2];
            assert!(dot > 1.0 - 1e-12, "tangent planes differ at cone {i}: {dot}");
        }
    }
    // the chain as one patch covers the same surface
    let chain = cs.chain_patch();
    assert_eq!(chain.poles_a.len(), 2 * 16 + 1);
    let first = chain.poles_a[0];
    let last = chain.poles_a[chain.poles_a.len() - 1];
    assert!((first[0] - last[0]).abs() < 1e-12 && (first[1] - last[1]).abs() < 1e-12);
}

fn sampled(e: &dyn SupportFunction, n: usize) -> Vec<[f64; 2]> {
    (0..n).map(|i| e.contour_point(TAU * i as f64 / n as f64)).collect()
}

#[test]
fn end_to_end_conical_transition_developed_with_equal_areas() {
    // an elliptic duct (sampled polyline) to an offset circle (sampled polyline)
    let (e, c) = duct();
    let (p0, p1) = (sampled(&e, 720), sampled(&c, 720));
    let coarse = cone_spline_approximation(&p0, &p1, 3, DeviationForm::Integrated).unwrap();
    let fine = cone_spline_approximation(&p0, &p1, 6, DeviationForm::Integrated).unwrap();
    assert_eq!(coarse.cones.len(), 8);
    assert_eq!(fine.cones.len(), 64);
    assert_eq!(fine.levels.len(), 5);
    let dc = coarse.levels.last().unwrap();
    let df = fine.levels.last().unwrap();
    // the circle's polyline is reproduced up to its own chords at every level
    assert!(df.deviation_bottom < 0.1 * dc.deviation_bottom, "{dc:?} {df:?}");
    assert!(df.deviation_top < 2e-5 && dc.deviation_top < 2e-5, "{dc:?} {df:?}");
    assert!(df.deviation_bottom < 2e-3, "{df:?}");
    let rep = fine.report();
    assert_eq!(rep["pieces"], 64);
    assert_eq!(rep["levels"].as_array().unwrap().len(), 5);
    assert!(rep["levels"][4]["deviation_bottom"].as_f64().unwrap() > 0.0);
    assert_eq!(rep["apex_in_slab"], 0);
    for cs in [&coarse, &fine] {
        for layout in [FlatLayout::Chained, FlatLayout::SideBySide { gap: 0.1 }] {
            let dev = cs.develop(&DevelopOptions { layout, segments_per_cone: 24 }).unwrap();
            let rel = (dev.flat_area - dev.surface_area).abs() / dev.surface_area;
            assert!(rel < 1e-9, "flat {} vs 3D {} ({rel:e})", dev.flat_area, dev.surface_area);
            for cone in &dev.cones {
                assert!((cone.flat_area - cone.surface_area).abs() < 1e-9 * cone.surface_area);
            }
            // independent 3D area from the parametrisation
            assert!((cs.area() - dev.surface_area).abs() < 1e-10 * dev.surface_area);
            // the polygon outlines approach the exact area
            let poly_area: f64 = dev.pieces.iter().map(|p| p.area()).sum();
            assert!((poly_area - dev.flat_area).abs() < 2e-3 * dev.flat_area, "{poly_area} vs {}", dev.flat_area);
            match layout {
                FlatLayout::Chained => {
                    assert_eq!(dev.pieces.len(), 1);
                    assert_eq!(dev.pieces[0].bend_lines.len(), cs.cones.len() - 1);
                }
                FlatLayout::SideBySide { .. } => assert_eq!(dev.pieces.len(), cs.cones.len()),
            }
            // isometry: rulings keep their lengths
            for (cone, flat) in cs.cones.iter().zip(&dev.cones) {
                for (k, phi) in [(0, cone.phi[0]), (24, cone.phi[1])] {
                    let (a, b) = (cone.point(0.0, phi), cone.point(1.0, phi));
                    let l3 = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
                    let (p, q) = (flat.bottom[k], flat.top[k]);
                    let l2 = (p[0] - q[0]).hypot(p[1] - q[1]);
                    assert!((l3 - l2).abs() < 1e-11, "{l3} vs {l2}");
                }
            }
        }
    }
    // the chained development is one strip whose bend lines are the shared rulings
    let dev = fine.develop(&DevelopOptions::default()).unwrap();
    let pat = dev.pattern(torse::mesh::LengthUnit::Millimetre);
    assert_eq!(pat.pieces.len(), 1);
}

#[test]
fn flat_arc_lengths_match_the_contour_arcs() {
    let (e, c) = duct();
    let cs = ConeSpline::approximate(&e, &c, 1.0, 3, DeviationForm::SumOfSquares).unwrap();
    let m = 4000;
    let dev = cs.develop(&DevelopOptions { layout: FlatLayout::SideBySide { gap: 0.0 }, segments_per_cone: m }).unwrap();
    for (cone, flat) in cs.cones.iter().zip(&dev.cones) {
        let len = |p: &[[f64; 2]]| p.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum::<f64>();
        let dphi = cone.phi[1] - cone.phi[0];
        assert!((len(&flat.bottom) - cone.radius0.abs() * dphi).abs() < 1e-6);
        assert!((len(&flat.top) - cone.radius1.abs() * dphi).abs() < 1e-6);
    }
}

#[test]
fn loops_in_a_tilted_frame() {
    // the duct rotated about the x axis by 30° and moved
    let (e, c) = duct();
    let (a, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let h = 2.5;
    let place = |p: [f64; 2], z: f64| [p[0] + 10.0, a * p[1] - s * z - 3.0, s * p[1] + a * z + 1.0];
    let l0: Vec<[f64; 3]> = sampled(&e, 360).into_iter().map(|p| place(p, 0.0)).collect();
    let l1: Vec<[f64; 3]> = sampled(&c, 360).into_iter().map(|p| place(p, h)).collect();
    let cs = cone_spline_between_loops(&l0, &l1, 4, DeviationForm::SumOfSquares).unwrap();
    assert!((cs.height - h).abs() < 1e-9);
    // the world patches start on loop 0's plane and end on loop 1's
    let nrm = [0.0, -s, a];
    for p in cs.patches() {
        for (q, z) in p.poles_a.iter().zip(std::iter::repeat(0.0)).chain(p.poles_b.iter().zip(std::iter::repeat(h))) {
            let d = (q[0] - 10.0) * nrm[0] + (q[1] + 3.0) * nrm[1] + (q[2] - 1.0) * nrm[2];
            assert!((d - z).abs() < 1e-9, "{d} vs {z}");
        }
    }
    assert!(cs.levels.last().unwrap().deviation_bottom < 0.05);
}

#[test]
fn trig_wavelets_are_orthogonal_and_invertible() {
    let sp = TrigSplineSpace::new(3).unwrap();
    let fb = sp.filter_bank().unwrap();
    assert_eq!((fb.coarse_dim(), fb.fine_dim()), (8, 16));
    let orth = fb.q().transpose() * fb.gram_fine() * fb.p();
    assert!(orth.amax() < 1e-13);
    let (e, _) = duct();
    let fine = TrigSplineSpace::new(4).unwrap().project_coeffs(&e).unwrap();
    let (c, d) = fb.analyse(&fine).unwrap();
    let back = fb.synthesise(&c, &d).unwrap();
    assert!(max_abs_diff(&back, &fine) < 1e-12);
    // the coarse part is the level-3 projection
    let direct = sp.project_coeffs(&e).unwrap();
    assert!(max_abs_diff(&c, &direct) < 1e-12);
}

#[test]
fn errors_are_typed() {
    let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let notch = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.3], [1.0, 1.0], [0.0, 1.0]];
    assert!(matches!(cone_spline_approximation(&notch, &sq, 3, DeviationForm::SumOfSquares), Err(Error::Geometry(_))));
    assert!(matches!(cone_spline_approximation(&sq, &sq, 1, DeviationForm::SumOfSquares), Err(Error::InvalidSpace(_))));
    assert!(matches!(cone_spline_approximation(&sq, &[[0.0, 0.0], [1.0, 1.0]], 3, DeviationForm::SumOfSquares), Err(Error::Geometry(_))));
    let g = TrigSpline::circle([0.0, 0.0], 1.0, 8).unwrap();
    let h = TrigSpline::circle([0.0, 0.0], 1.0, 16).unwrap();
    assert!(matches!(ConeSpline::from_splines(g.clone(), h, 1.0, DeviationForm::SumOfSquares), Err(Error::DimensionMismatch { .. })));
    assert!(matches!(ConeSpline::from_splines(g.clone(), g.clone(), 0.0, DeviationForm::SumOfSquares), Err(Error::Geometry(_))));
    // a piece with its apex between the planes cannot be developed
    let neg = TrigSpline::from_global(&[[1.0, 0.0, 0.0], [-0.5, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]).unwrap();
    let pos = TrigSpline::circle([0.0, 0.0], 1.0, 4).unwrap();
    let cs = ConeSpline::from_splines(neg, pos, 1.0, DeviationForm::SumOfSquares).unwrap();
    assert!(cs.cones[1].apex_in_slab);
    assert!(matches!(cs.develop(&DevelopOptions::default()), Err(Error::Geometry(_))));
    assert!(TrigSplineSpace::new(40).is_err());
}

#[test]
fn cylinders_where_the_radii_agree() {
    // a shifted copy of the same contour: every piece is a cylinder
    let (e, _) = duct();
    let sp = TrigSplineSpace::new(3).unwrap();
    let g0 = sp.project(&e).unwrap();
    let shifted = Ellipse { centre: [0.4, -0.2], ..e };
    let g1 = sp.project(&shifted).unwrap();
    let cs = ConeSpline::from_splines(g0, g1, 1.5, DeviationForm::SumOfSquares).unwrap();
    for c in &cs.cones {
        match c.kind {
            ConeKind::Cylinder { direction } => {
                let l = (0.4f64 * 0.4 + 0.04 + 1.5 * 1.5).sqrt();
                assert!((direction[0] - 0.4 / l).abs() < 1e-9 && (direction[2] - 1.5 / l).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
    }
    let dev = cs.develop(&DevelopOptions::default()).unwrap();
    assert!((dev.flat_area - dev.surface_area).abs() < 1e-9 * dev.surface_area);
}

#[test]
fn figure9_svg_shows_levels_and_original() {
    let (e, c) = duct();
    let coarse = ConeSpline::approximate(&e, &c, 1.0, 2, DeviationForm::Integrated).unwrap();
    let fine = ConeSpline::approximate(&e, &c, 1.0, 4, DeviationForm::Integrated).unwrap();
    let svg = figure9_svg(&e, &c, &[&fine, &coarse]);
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("level 4 (16 cones)") && svg.contains("level 2 (4 cones)") && svg.contains("original"));
    assert!(svg.contains("curvature radii") && svg.contains("support functions"));
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    assert!(svg.matches("<polyline").count() >= 3 * 6);
}
