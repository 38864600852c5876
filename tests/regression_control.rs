//! Keeping the curve of regression out of a region (paper §4.4, Lemmas 5 and 6,
//! figures 4–7): the tangent surface of the helix fitted across its edge, the
//! constrained optimum checked by KKT and by a second solver, sharpness of Lemma 6
//! for cubics, unchanged clear fits, and infeasible requests.
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use torse::bspline::SplineSpace;
use torse::fit::regression::{
    check_intervals, check_region, cone_constraints, data_intervals, fit_type3_clear, fit_type3_clear_in, in_forbidden_wedge, region_at, second_derivative_map,
    second_derivative_points, solve_cone_qp, ConeConstraint, Region, RegressionOptions, Sign, Verdict,
};
use torse::fit::{add_smoothing, assemble, fit_type3, FitData, FitOptions, PlaneDatum, PointDatum};
use torse::geom::{cross, dot};
use torse::metric::PlaneMetric;
use torse::{DevelopableType3, Error, RuledPatch};

/// Points of the tangent surface of the helix `(cos s, sin s, s)`,
/// `X(s, v) = c(s) + v c'(s)`, for `t = cos s ∈ [t0, t1]` and `v ∈ [v0, v1]`. In type-(3)
/// form (h = r = 1) this is `u₀(t) = acos t`, `u₁(t) = −√(1 − t²)`, and its regression
/// point at `t` has `x = −u₀''/u₁'' = t` (the helix point `c(acos t)`).
fn helix_points(t0: f64, t1: f64, nt: usize, v0: f64, v1: f64, nv: usize) -> FitData {
    let mut data = FitData::default();
    for i in 0..nt {
        let t = t0 + (t1 - t0) * i as f64 / (nt - 1) as f64;
        let s = t.acos();
        for q in 0..nv {
            let v = v0 + (v1 - v0) * q as f64 / (nv - 1) as f64;
            let p = [s.cos() - v * s.sin(), s.sin() + v * s.cos(), s + v];
            data.points.push(PointDatum { p, t, w_plane: 1.0, w_generator: 1.0 });
        }
    }
    data
}

fn helix_opts() -> FitOptions {
    FitOptions::default().with_degree(3).with_control_planes(8)
}

/// The regression point's abscissa and `(u₀'', u₁'')` at `t`.
fn regression(surf: &DevelopableType3, t: f64) -> (f64, f64, f64) {
    let (a, b) = surf.ders(t);
    (-a[2] / b[2], a[2], b[2])
}

/// Largest violation of "the patch normal `S_s × S_t` keeps its orientation along
/// every ruling": `min over t, s, s' of N(s,t)·N(s',t)` relative to `|N||N'|`
/// (positive when no ruling crosses the cuspidal edge inside the patch).
fn min_normal_agreement(patch: &RuledPatch, t0: f64, t1: f64, nt: usize, ns: usize) -> f64 {
    let mut worst = f64::INFINITY;
    for i in 0..nt {
        let t = t0 + (t1 - t0) * (i as f64 + 0.5) / nt as f64;
        let normals: Vec<[f64; 3]> = (0..=ns)
            .map(|q| {
                let d = patch.derivatives(q as f64 / ns as f64, t);
                cross(d[1], d[2])
            })
            .collect();
        for a in &normals {
            for b in &normals {
                let r = dot(a, b) / (dot(a, a).sqrt() * dot(b, b).sqrt());
                worst = worst.min(r);
            }
        }
    }
    worst
}

#[test]
fn helix_edge_is_pushed_out_of_the_slab() {
    let data = helix_points(0.2, 0.6, 81, -0.3, 0.3, 9);
    let opts = helix_opts();
    let (a, b) = (0.3, 0.5);
    // the unconstrained fit follows the helix: x(t) ≈ t, so the edge crosses the slab
    let free = fit_type3(&data, &opts).unwrap();
    for t in [0.25, 0.4, 0.55] {
        let (x, _, _) = regression(&free.surface, t);
        assert!((x - t).abs() < 0.02, "regression x({t}) = {x}");
    }
    let free_check = check_region(&free.surface, &Region::Slab { a, b }, 256).unwrap();
    assert!(free_check.meets_region && free_check.verdict == Verdict::Meets, "{}", free_check.note);
    assert!(free_check.intervals.iter().any(|iv| iv.0 <= 0.4 && iv.1 >= 0.4));
    // its patch between x = a and x = b contains the edge: the normal turns over
    let free_patch = free.surface.to_patch(a, b).unwrap();
    assert!(min_normal_agreement(&free_patch, 0.2, 0.6, 200, 20) < 0.0);

    let (rep, check) = fit_type3_clear(&data, &opts, &RegressionOptions::slab(a, b)).unwrap();
    assert_eq!(check.verdict, Verdict::Constrained, "{}", check.note);
    assert!(check.constrained && !check.meets_region, "{}", check.note);
    let sign = check.cone.expect("constrained fit lies in one cone");
    assert!(check.control_point_margin > 0.0);
    // objectives: the constrained one is the F3 value of the returned surface, not below the free optimum
    assert_eq!(check.objective_unconstrained, free.objective);
    assert_eq!(check.objective_constrained, rep.objective);
    assert!(check.cost > 0.0 && (check.cost - (rep.objective - free.objective)).abs() <= 1e-15 * rep.objective);
    let direct = torse::fit::objective(&rep.surface, &data, opts.sin2_weights, rep.smoothing_used);
    assert!((direct - rep.objective).abs() <= 1e-12 * rep.objective);
    // every control point of (u0'', u1'') in the chosen cone (Lemma 6)
    for p in second_derivative_points(&rep.surface).unwrap() {
        let s = sign.factor();
        assert!(s * (p[0] + a * p[1]) > 0.0 && s * (p[0] + b * p[1]) > 0.0, "{p:?}");
    }
    // dense sampling of the regression curve: never in the slab
    let n = 20_000;
    for i in 0..=n {
        let t = 0.2 + 0.4 * i as f64 / n as f64;
        let (x, x0, x1) = regression(&rep.surface, t);
        assert!(!in_forbidden_wedge(x0, x1, a, b), "t = {t}: regression x = {x}");
        assert!(!(a..=b).contains(&x), "t = {t}: regression x = {x}");
    }
    // and the exact (1,3) patch between the planes x = a and x = b has no cuspidal edge:
    // its normal keeps its orientation along every ruling
    let patch = rep.surface.to_patch(a, b).unwrap();
    let agree = min_normal_agreement(&patch, 0.2, 0.6, 2000, 24);
    assert!(agree > 0.0, "normal flips along a ruling: {agree}");
    // the report serialises
    let json = serde_json::to_string(&check).unwrap();
    assert!(json.contains("\"verdict\":\"Constrained\""), "{json}");
}

/// All KKT points of `min xᵀAx − 2bᵀx s.t. Gx ≥ h` by enumerating active sets (a
/// second, exact solver for small problems): for every subset S the equality-
/// constrained QP is solved densely; the feasible one with the least objective is the
/// optimum (the optimum solves the problem of its own active set).
fn enumerate_active_sets(a: &DMatrix<f64>, b: &DVector<f64>, cons: &[ConeConstraint]) -> (DVector<f64>, f64, Vec<usize>) {
    let n = a.nrows();
    let m = cons.len();
    assert!(m <= 14, "enumeration is for small problems");
    let g: Vec<DVector<f64>> = cons
        .iter()
        .map(|c| {
            let mut v = DVector::zeros(n);
            for &(i, w) in &c.coeffs {
                v[i] += w;
            }
            v
        })
        .collect();
    let gscale: Vec<f64> = g.iter().map(|v| v.amax()).collect();
    let mut best: Option<(DVector<f64>, f64, Vec<usize>)> = None;
    for mask in 0u32..(1 << m) {
        let s: Vec<usize> = (0..m).filter(|j| mask & (1 << j) != 0).collect();
        let k = n + s.len();
        let mut kkt = DMatrix::zeros(k, k);
        let mut rhs = DVector::zeros(k);
        kkt.view_mut((0, 0), (n, n)).copy_from(&(a * 2.0));
        for i in 0..n {
            rhs[i] = 2.0 * b[i];
        }
        for (r, &j) in s.iter().enumerate() {
            for i in 0..n {
                kkt[(n + r, i)] = g[j][i];
                kkt[(i, n + r)] = -g[j][i];
            }
            rhs[n + r] = cons[j].rhs;
        }
        let Some(sol) = kkt.lu().solve(&rhs) else { continue };
        let x = sol.rows(0, n).into_owned();
        let feasible = (0..m).all(|j| g[j].dot(&x) - cons[j].rhs >= -1e-11 * gscale[j] * x.amax().max(1.0));
        if !feasible {
            continue;
        }
        let f = x.dot(&(a * &x)) - 2.0 * b.dot(&x);
        if best.as_ref().is_none_or(|(_, bf, _)| f < *bf) {
            best = Some((x, f, s));
        }
    }
    best.expect("some active set is feasible")
}

#[test]
fn constrained_optimum_satisfies_kkt_and_matches_a_second_solver() {
    let data = helix_points(0.2, 0.6, 61, -0.3, 0.3, 7);
    let opts = helix_opts().with_control_planes(7);
    let (a, b) = (0.3, 0.5);
    let (rep, check) = fit_type3_clear(&data, &opts, &RegressionOptions::slab(a, b)).unwrap();
    assert_eq!(check.verdict, Verdict::Constrained);
    let sign = check.cone.unwrap();
    let space = rep.surface.space().clone();
    // the same QP, rebuilt from the public pieces
    let ne = assemble(&data, &space, &opts).unwrap();
    let mut amat = ne.a.clone();
    if rep.smoothing_used > 0.0 {
        add_smoothing(&mut amat, &space, rep.smoothing_used);
    }
    let cons = cone_constraints(&space, &check.region, sign, check.margin).unwrap();
    assert_eq!(cons.len(), 2 * (space.dim() - 2));
    let sol = solve_cone_qp(&amat, &ne.rhs, &cons, &[]).unwrap().expect("feasible");
    assert!(sol.polished, "{}", sol.status);
    let x = &sol.x;
    for i in 0..space.dim() {
        assert_eq!(x[2 * i], rep.surface.u0()[i]);
        assert_eq!(x[2 * i + 1], rep.surface.u1()[i]);
    }
    // KKT: ∇f = 2Ax − 2b = Σ μⱼ gⱼ, μ ≥ 0, slack ≥ 0, μⱼ slackⱼ = 0
    let n = x.len();
    let ax = amat.mul(x);
    let grad: Vec<f64> = (0..n).map(|i| 2.0 * ax[i] - 2.0 * ne.rhs[i]).collect();
    let mut lag = grad.clone();
    for (c, mu) in cons.iter().zip(&sol.multipliers) {
        for &(i, w) in &c.coeffs {
            lag[i] -= mu * w;
        }
    }
    let gscale = (0..n).map(|i| (2.0 * ax[i]).abs().max((2.0 * ne.rhs[i]).abs())).fold(0.0f64, f64::max);
    let stat = lag.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(stat <= 1e-7 * gscale, "stationarity residual {stat:.3e} vs {gscale:.3e}");
    let mu_max = sol.multipliers.iter().fold(0.0f64, |m, v| m.max(*v));
    assert!(mu_max > 0.0, "the constraint is active");
    let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (j, (c, mu)) in cons.iter().zip(&sol.multipliers).enumerate() {
        let cmax = c.coeffs.iter().fold(0.0f64, |m, v| m.max(v.1.abs()));
        let slack = c.slack(x);
        assert!(*mu >= -1e-9 * mu_max, "dual feasibility {j}: {mu}");
        assert!(slack >= -1e-9 * cmax * xmax, "primal feasibility {j}: {slack}");
        assert!((mu * slack).abs() <= 1e-7 * mu_max * cmax * xmax, "complementarity {j}: {mu} * {slack}");
    }
    // a second solver: exact enumeration of active sets
    let mut ad = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            ad[(i, j)] = amat.get(i, j);
        }
    }
    let bd = DVector::from_vec(ne.rhs.clone());
    let (xe, fe, active) = enumerate_active_sets(&ad, &bd, &cons);
    assert!(!active.is_empty());
    // objectives from the residuals (eq. 12/13), free of the cancellation in xᵀAx − 2bᵀx + c₀
    let exact =
        DevelopableType3::try_new(space.clone(), (0..space.dim()).map(|i| xe[2 * i]).collect(), (0..space.dim()).map(|i| xe[2 * i + 1]).collect()).unwrap();
    let f_exact = torse::fit::objective(&exact, &data, opts.sin2_weights, rep.smoothing_used);
    assert!((rep.objective - f_exact).abs() <= 1e-8 * f_exact, "F3 {} vs {f_exact}", rep.objective);
    // and the quadratic form agrees to its own rounding (c₀ cancels)
    let f_ipm = sol.value + ne.c0;
    assert!((f_ipm - (fe + ne.c0)).abs() <= 1e-12 * ne.c0.abs().max(f_exact), "{f_ipm} vs {}", fe + ne.c0);
    let dx = (0..n).map(|i| (x[i] - xe[i]).abs()).fold(0.0f64, f64::max);
    assert!(dx <= 1e-8 * xmax, "solutions differ by {dx:.3e}");
    // the solver's active constraints are the enumeration's
    for (j, c) in cons.iter().enumerate() {
        let cmax = c.coeffs.iter().fold(0.0f64, |m, v| m.max(v.1.abs()));
        let is_active = c.slack(x) <= 1e-7 * cmax * xmax;
        assert_eq!(is_active, active.contains(&j), "constraint {j}");
    }
}

#[test]
fn data_band_keeps_the_edge_out_of_the_data() {
    let data = helix_points(0.2, 0.6, 81, -0.3, 0.3, 9);
    let opts = helix_opts();
    let free = fit_type3(&data, &opts).unwrap();
    let space = free.surface.space().clone();
    let band = data_intervals(&data.points, &space, 0.0);
    // the band is slanted: its intervals move with t, and the slab covering all of it holds the whole helix
    let first = band[0].unwrap();
    let last = band[band.len() - 1].unwrap();
    assert!(last.0 > first.0 + 0.2 && last.1 > first.1 + 0.2, "{first:?} {last:?}");
    for p in &data.points {
        let (lo, hi) = region_at(&space, &band, p.t).unwrap();
        assert!(p.p[0] >= lo && p.p[0] <= hi);
    }
    let free_check = check_intervals(&free.surface, &band, 256).unwrap();
    assert!(free_check.meets_region);

    let (rep, check) = fit_type3_clear(&data, &opts, &RegressionOptions::data_band(0.0)).unwrap();
    assert_eq!(check.verdict, Verdict::Constrained, "{}", check.note);
    assert!(!check.meets_region && check.cone.is_some());
    assert_eq!(check.region, band);
    // dense: the regression point at t is outside the data's x-range at t
    let n = 20_000;
    for i in 0..=n {
        let t = 0.2 + 0.4 * i as f64 / n as f64;
        let (lo, hi) = region_at(&space, &check.region, t).unwrap();
        let (x, x0, x1) = regression(&rep.surface, t);
        assert!(!in_forbidden_wedge(x0, x1, lo, hi), "t = {t}: x = {x} in [{lo}, {hi}]");
    }
    // per span, the exact patch between the band's planes has a consistently oriented normal
    for i in space.spans() {
        let (t0, t1) = (space.knots()[i], space.knots()[i + 1]);
        let (lo, hi) = region_at(&space, &check.region, 0.5 * (t0 + t1)).unwrap();
        let patch = rep.surface.to_patch(lo, hi).unwrap();
        let agree = min_normal_agreement(&patch, t0, t1, 300, 16);
        assert!(agree > 0.0, "span [{t0}, {t1}]: {agree}");
    }
}

#[test]
fn fit_that_is_already_clear_is_returned_unchanged() {
    let data = helix_points(0.2, 0.6, 41, -0.3, 0.3, 7);
    let opts = helix_opts();
    let free = fit_type3(&data, &opts).unwrap();
    // the helix edge is at x = t ∈ [0.2, 0.6]: the slab [2, 3] is far from it
    let (rep, check) = fit_type3_clear(&data, &opts, &RegressionOptions::slab(2.0, 3.0)).unwrap();
    assert_eq!(check.verdict, Verdict::ControlPoints, "{}", check.note);
    assert_eq!(check.cone, Some(Sign::Plus));
    assert!(!check.constrained && !check.meets_region && check.cost == 0.0);
    assert!(check.note.contains("unchanged"));
    assert_eq!(rep.surface, free.surface);
    assert_eq!(rep.objective.to_bits(), free.objective.to_bits());
    assert_eq!(check.objective_constrained.to_bits(), free.objective.to_bits());
    // one sheet only (v > 0): the data band lies beside the edge, nothing to do. The
    // band is a rectangle per span (x-range of the span's data, here about 0.08 wide in
    // t); the data start 0.15 sin s ≈ 0.14 beside the edge x = t, more than that.
    let one = helix_points(0.2, 0.6, 41, 0.15, 0.3, 6);
    let free1 = fit_type3(&one, &opts).unwrap();
    let (rep1, check1) = fit_type3_clear(&one, &opts, &RegressionOptions::data_band(0.0)).unwrap();
    assert!(matches!(check1.verdict, Verdict::ControlPoints | Verdict::Sampled), "{}", check1.note);
    assert_eq!(rep1.surface, free1.surface);
    assert_eq!(rep1.objective.to_bits(), free1.objective.to_bits());
}

/// Coefficients of `(u₀, u₁)` whose second-derivative control points are `d`
/// (the map L of Lemma 6 is onto: solve its triangular rows for the last coefficient).
fn surface_with_second_derivatives(space: &SplineSpace, d: &[[f64; 2]], start: [[f64; 2]; 2]) -> DevelopableType3 {
    let l = second_derivative_map(space).unwrap();
    assert_eq!(l.len(), d.len());
    let n = space.dim();
    let mut u0 = vec![0.0; n];
    let mut u1 = vec![0.0; n];
    (u0[0], u1[0]) = (start[0][0], start[0][1]);
    (u0[1], u1[1]) = (start[1][0], start[1][1]);
    for (j, row) in l.iter().enumerate() {
        let (last, wl) = *row.last().unwrap();
        assert_eq!(last, j + 2);
        let (mut s0, mut s1) = (d[j][0], d[j][1]);
        for &(i, w) in &row[..row.len() - 1] {
            s0 -= w * u0[i];
            s1 -= w * u1[i];
        }
        u0[j + 2] = s0 / wl;
        u1[j + 2] = s1 / wl;
    }
    let surf = DevelopableType3::try_new(space.clone(), u0, u1).unwrap();
    for (p, q) in second_derivative_points(&surf).unwrap().iter().zip(d) {
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
    surf
}

#[test]
fn lemma6_is_sharp_for_cubics() {
    let space = SplineSpace::from_interior(3, 0.0, 1.0, &[0.2, 0.45, 0.7]).unwrap();
    let (a, b) = (-1.0, 1.0);
    let region = Region::Slab { a, b };
    // all control points in K+ (x0 > |x1|): clear
    let mut d = vec![[2.0, 0.5], [1.5, -0.8], [3.0, 1.0], [1.2, 0.1], [2.5, -1.5]];
    let clear = surface_with_second_derivatives(&space, &d, [[0.1, 0.2], [0.0, -0.1]]);
    let c = check_region(&clear, &region, 512).unwrap();
    assert_eq!(c.verdict, Verdict::ControlPoints);
    assert!(!c.meets_region);
    // move control point 2 into the forbidden double wedge: regression point x = −x0/x1 = 0.5
    d[2] = [-0.5, 1.0];
    let bad = surface_with_second_derivatives(&space, &d, [[0.1, 0.2], [0.0, -0.1]]);
    let c = check_region(&bad, &region, 512).unwrap();
    assert_eq!(c.verdict, Verdict::Meets);
    // for k = 3 control point j is u'' at the knot τ_{j+3}: the regression point there is in the slab
    let tj = space.knots()[2 + 3];
    let (x, _, _) = regression(&bad, tj);
    assert!((x - 0.5).abs() < 1e-9 && (a..=b).contains(&x));
    assert!(c.intervals.iter().any(|iv| iv.0 <= tj && iv.1 >= tj), "{:?}", c.intervals);
    assert!(c.sampled_points.iter().all(|p| (a..=b).contains(&p[0])));
    // K+ and K− mixed, none in the wedge: the polygon crosses the wedge between them
    d[2] = [-3.0, 0.5];
    let mixed = surface_with_second_derivatives(&space, &d, [[0.1, 0.2], [0.0, -0.1]]);
    let c = check_region(&mixed, &region, 512).unwrap();
    assert_eq!(c.cone, None);
    assert!(c.meets_region);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Lemma 6 for k = 3 with simple knots, both ways: all control points in one
    /// cone ⇒ no regression point in the slab; a control point in the wedge, or a
    /// polygon edge that crosses the wedge over a sampled stretch ⇒ one is found.
    #[test]
    fn lemma6_iff_for_cubics(
        d in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 4..9),
        a in -2.0f64..1.0,
        w in 0.1f64..2.0,
    ) {
        let m = d.len();
        let interior: Vec<f64> = (1..m - 1).map(|i| i as f64 / (m - 1) as f64).collect();
        let space = SplineSpace::from_interior(3, 0.0, 1.0, &interior).unwrap();
        prop_assert_eq!(space.dim() - 2, m);
        let dd: Vec<[f64; 2]> = d.iter().map(|p| [p.0, p.1]).collect();
        let surf = surface_with_second_derivatives(&space, &dd, [[0.3, -0.2], [0.1, 0.4]]);
        let b = a + w;
        let per_span = 512;
        let c = check_region(&surf, &Region::Slab { a, b }, per_span).unwrap();
        let val = |p: &[f64; 2], s: f64| p[0] + s * p[1];
        let in_cone = |sg: f64| dd.iter().all(|p| sg * val(p, a) > 1e-9 && sg * val(p, b) > 1e-9);
        if in_cone(1.0) || in_cone(-1.0) {
            prop_assert!(!c.meets_region);
            prop_assert_eq!(c.verdict, Verdict::ControlPoints);
        } else if let Some(j) = dd.iter().position(|p| val(p, a) * val(p, b) < -1e-9) {
            prop_assert!(c.meets_region);
            let tj = space.knots()[j + 3];
            prop_assert!(c.intervals.iter().any(|iv| iv.0 <= tj && iv.1 >= tj));
        } else {
            // mixed signs: some polygon edge goes from K+ to K−; it meets the wedge on a
            // fraction of its parameter; the sampler must see it when that is not tiny
            let mut frac = 0.0f64;
            for e in dd.windows(2) {
                let hits = (0..=4096)
                    .filter(|q| {
                        let l = *q as f64 / 4096.0;
                        let p = [(1.0 - l) * e[0][0] + l * e[1][0], (1.0 - l) * e[0][1] + l * e[1][1]];
                        in_forbidden_wedge(p[0], p[1], a, b)
                    })
                    .count();
                frac = frac.max(hits as f64 / 4097.0);
            }
            if frac > 4.0 / per_span as f64 {
                prop_assert!(c.meets_region);
            }
            prop_assert_eq!(c.cone, None);
        }
    }
}

#[test]
fn mixed_cones_across_a_discontinuity_are_clear_and_unchanged() {
    // k = 3 with a double knot: u'' jumps at t = 0.5, so the left piece may lie in K+
    // and the right one in K− without crossing the wedge (Lemma 6 sufficient, not necessary)
    let space = SplineSpace::from_interior(3, 0.0, 1.0, &[0.5, 0.5]).unwrap();
    let d = [[1.0, 0.2], [1.0, 0.3], [-1.0, 0.2], [-1.0, 0.3]];
    let truth = surface_with_second_derivatives(&space, &d, [[0.2, 0.1], [0.3, -0.2]]);
    let mut data = FitData::default();
    for i in 0..120 {
        let t = (i as f64 + 0.5) / 120.0;
        let (u0, u1) = truth.ders(t);
        let pts = [[-0.4, 0.0], [0.6, 0.2], [0.1, 1.0]];
        data.planes.push(PlaneDatum { t, plane: [u0[0], u1[0]], metric: PlaneMetric::point_masses(&pts, None), weight: 1.0 });
    }
    let opts = FitOptions::default().with_t_range(0.0, 1.0);
    let free = torse::fit::fit_type3_in(&data, &space, &opts).unwrap();
    let ropts = RegressionOptions::slab(0.0, 1.0);
    let c = check_region(&free.surface, &ropts.region, 256).unwrap();
    assert_eq!(c.verdict, Verdict::Sampled, "{}", c.note);
    assert!(c.cone.is_none() && !c.meets_region);
    let (rep, check) = fit_type3_clear_in(&data, &space, &opts, &ropts).unwrap();
    assert_eq!(check.verdict, Verdict::Sampled, "{}", check.note);
    assert!(!check.constrained && check.note.contains("unchanged"));
    assert_eq!(rep.surface, free.surface);
    assert_eq!(rep.objective.to_bits(), free.objective.to_bits());
}

#[test]
fn infeasible_requests_name_what_to_change() {
    let data = helix_points(0.2, 0.6, 41, -0.3, 0.3, 7);
    let opts = helix_opts();
    let free = fit_type3(&data, &opts).unwrap();
    let (x0, x1, xr) = {
        let p = second_derivative_points(&free.surface).unwrap()[0];
        (p[0], p[1], -p[0] / p[1])
    };
    assert!((xr - 0.2).abs() < 0.05, "first control point of u'' has x = {xr}");
    let _ = (x0, x1);
    // fix the first three control planes: they pin control point 0 of (u0'', u1''), whose
    // regression abscissa lies in the slab [0.1, 0.45]
    let mut pinned = opts.clone();
    pinned.fixed = (0..3).map(|i| (i, [free.surface.u0()[i], free.surface.u1()[i]])).collect();
    let err = fit_type3_clear(&data, &pinned, &RegressionOptions::slab(0.1, 0.45)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::RegressionInfeasible { control_planes: 8, fixed: 3, .. }), "{msg}");
    assert!(msg.contains("infeasible"), "{msg}");
    assert!(msg.contains("more control planes") && msg.contains("narrower slab"), "{msg}");
    // fixing one control plane leaves room: the fit is constrained and keeps it exactly
    let mut one = opts.clone();
    let v = [free.surface.u0()[0], free.surface.u1()[0]];
    one.fixed = vec![(0, v)];
    let (rep, check) = fit_type3_clear(&data, &one, &RegressionOptions::slab(0.3, 0.5)).unwrap();
    assert_eq!(check.verdict, Verdict::Constrained);
    assert!(!check.meets_region);
    assert!((rep.surface.u0()[0] - v[0]).abs() <= 1e-9 * v[0].abs().max(1.0));
    assert!((rep.surface.u1()[0] - v[1]).abs() <= 1e-9 * v[1].abs().max(1.0));
    // non-finite or misdimensioned regions are typed errors
    assert!(matches!(fit_type3_clear(&data, &opts, &RegressionOptions::slab(0.3, f64::INFINITY)), Err(Error::NonFinite(_))));
    assert!(matches!(fit_type3_clear(&data, &opts, &RegressionOptions::per_control_point(vec![Some((0.3, 0.5)); 2])), Err(Error::DimensionMismatch { .. })));
}
