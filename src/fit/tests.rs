//! Tests of the fits: reproduction, convergence order, generators (figure 3),
//! degree reduction, degenerate input.
use super::f2;
use super::type2::{fit_type2, Type2Datum};
use super::*;
use crate::metric::{interval_moments, PlaneMetric};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn random_surface(k: usize, n: usize, seed: u64) -> DevelopableType3 {
    let mut r = Lcg(seed);
    let sp = SplineSpace::uniform(k, n, -0.6, 0.8).unwrap();
    let u0 = (0..n).map(|i| (i as f64 * 0.5).sin() * 4.0 + r.next()).collect();
    let u1 = (0..n).map(|_| r.next() - 0.5).collect();
    DevelopableType3::try_new(sp, u0, u1).unwrap()
}

fn rel_coeff_err(a: &DevelopableType3, b: &DevelopableType3) -> f64 {
    let scale = a.u0().iter().chain(a.u1()).fold(1e-300f64, |m, v| m.max(v.abs()));
    a.u0().iter().zip(b.u0()).chain(a.u1().iter().zip(b.u1())).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / scale
}

fn plane_data(s: &DevelopableType3, m: usize, seed: u64, weights: bool) -> FitData {
    let mut r = Lcg(seed);
    let (lo, hi) = s.space().domain();
    let planes = (0..m)
        .map(|i| {
            let t = lo + (hi - lo) * (i as f64 + r.next()) / m as f64;
            let (a, b) = s.ders(t);
            let x0 = 2.0 * r.next() - 1.0;
            let pts = [[x0, 0.0], [x0 + 1.0 + r.next(), 0.3], [x0 + 0.5, 1.0]];
            PlaneDatum { t, plane: [a[0], b[0]], metric: PlaneMetric::point_masses(&pts, None), weight: if weights { 0.1 + r.next() } else { 1.0 } }
        })
        .collect();
    FitData { planes, ..Default::default() }
}

#[test]
fn f1_reproduces_data_from_its_own_space() {
    for (k, n, seed) in [(2, 6, 1), (3, 8, 2), (4, 11, 3), (5, 9, 4)] {
        let s = random_surface(k, n, seed);
        for weights in [false, true] {
            let data = plane_data(&s, 12 * n, seed + 10, weights);
            for sin2 in [false, true] {
                let opts = FitOptions { sin2_weights: sin2, ..FitOptions::default() };
                let r = fit_type3_in(&data, s.space(), &opts).unwrap();
                let e = rel_coeff_err(&s, &r.surface);
                assert!(e < 1e-10, "k={k} weights={weights} sin2={sin2}: {e}");
                assert!(r.objective < 1e-20 * (1.0 + data.planes.len() as f64), "objective {}", r.objective);
                assert_eq!(r.smoothing_used, 0.0, "exact data must not be smoothed");
            }
        }
    }
}

#[test]
fn f3_reproduces_points_and_generators_from_its_own_space() {
    let s = random_surface(3, 9, 7);
    let mut r = Lcg(99);
    let (lo, hi) = s.space().domain();
    let mut data = FitData::default();
    for i in 0..400 {
        let t = lo + (hi - lo) * (i as f64 + r.next()) / 400.0;
        let x = 4.0 * r.next() - 2.0;
        data.points.push(PointDatum { p: s.point(t, x), t, w_plane: 1.0, w_generator: 0.01 + r.next() });
    }
    for i in 0..5 {
        let t = lo + (hi - lo) * (i as f64 + 0.5) / 5.0;
        let (a, b) = s.ders(t);
        data.generators.push(GeneratorDatum { t, line: [a[1], b[1]], moments: interval_moments(-1.0, 2.0), weight: 0.5 });
    }
    let fit = fit_type3_in(&data, s.space(), &FitOptions::default().with_smoothing(Smoothing::Off)).unwrap();
    assert!(rel_coeff_err(&s, &fit.surface) < 1e-10);
    assert!(fit.deviation.max < 1e-10, "deviation {}", fit.deviation.max);
}

#[test]
fn f2_reproduces_and_reduces_degree_within_its_bound() {
    let s = random_surface(3, 8, 5);
    let m = PlaneMetric::polygon(&[[-1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [-1.0, 1.0]]);
    // same space: exact
    let r = f2::approximate(&s, s.space(), &m, (-1.0, 2.0)).unwrap();
    assert!(rel_coeff_err(&s, &r.surface) < 1e-10);
    // a space containing it (knot inserted, degree raised): same surface
    let (elevated, _) = s.space().elevate(s.u0());
    let r = f2::approximate(&s, &elevated, &m, (-1.0, 2.0)).unwrap();
    assert!(r.max_deviation < 1e-9, "{}", r.max_deviation);
    // degree 5 → 3: developable by construction, deviation reported and honest
    let s5 = random_surface(5, 10, 6);
    let red = f2::reduce_degree(&s5, 3, (-1.0, 2.0)).unwrap();
    assert_eq!(red.surface.space().degree(), 3);
    assert!(red.max_deviation.is_finite() && red.max_deviation > 0.0);
    // the bound holds on an independent, denser sampling
    let (lo, hi) = s5.space().domain();
    let mut worst = 0.0f64;
    for i in 0..=997 {
        let t = lo + (hi - lo) * i as f64 / 997.0;
        for x in [-1.0, 0.5, 2.0] {
            worst = worst.max(foot_point(&red.surface, &s5.point(t, x), t).1);
        }
    }
    assert!(worst <= 1.05 * red.max_deviation, "{worst} > {}", red.max_deviation);
    let kr = f2::reduce_knots(&s5, 7, (-1.0, 2.0)).unwrap();
    assert_eq!(kr.surface.space().dim(), 7);
}

/// Max vertical distance of tangent planes over x ∈ [−1, 1]: |Δu₀| + |Δu₁|.
fn plane_error(s: &DevelopableType3, f0: &dyn Fn(f64) -> f64, f1: &dyn Fn(f64) -> f64) -> f64 {
    let (lo, hi) = s.space().domain();
    (0..=2000)
        .map(|i| {
            let t = lo + (hi - lo) * i as f64 / 2000.0;
            let (a, b) = s.ders(t);
            (a[0] - f0(t)).abs() + (b[0] - f1(t)).abs()
        })
        .fold(0.0, f64::max)
}

fn dense_planes(f0: &dyn Fn(f64) -> f64, f1: &dyn Fn(f64) -> f64, lo: f64, hi: f64, m: usize) -> FitData {
    let metric = PlaneMetric::point_masses(&[[-1.0, 0.0], [1.0, 0.0]], None);
    let planes = (0..m)
        .map(|i| {
            let t = lo + (hi - lo) * (i as f64 + 0.5) / m as f64;
            PlaneDatum { t, plane: [f0(t), f1(t)], metric, weight: 1.0 }
        })
        .collect();
    FitData { planes, ..Default::default() }
}

#[test]
fn convergence_order_matches_the_degree() {
    let tan = 0.3f64;
    let (h, r) = (1.0f64, 1.0f64);
    // cone (apex at origin), circular cylinder of radius 2 (axis x), tangent surface of a helix
    type Case = (&'static str, Box<dyn Fn(f64) -> f64>, Box<dyn Fn(f64) -> f64>, f64, f64);
    let cases: Vec<Case> = vec![
        ("cone", Box::new(|_| 0.0), Box::new(move |t: f64| tan * (1.0 + t * t).sqrt()), -1.5, 1.5),
        ("cylinder", Box::new(|t: f64| 2.0 * (1.0 + t * t).sqrt()), Box::new(|_| 0.0), -1.5, 1.5),
        ("helix", Box::new(move |t: f64| h * (t * r / h).acos()), Box::new(move |t: f64| -((h / r).powi(2) - t * t).sqrt()), -0.7, 0.7),
    ];
    for k in [2usize, 3] {
        for (name, f0, f1, lo, hi) in &cases {
            let data = dense_planes(f0.as_ref(), f1.as_ref(), *lo, *hi, 4000);
            let mut errs = Vec::new();
            for spans in [4usize, 8, 16, 32] {
                let opts = FitOptions::default().with_degree(k).with_control_planes(spans + k).with_smoothing(Smoothing::Off);
                let fit = fit_type3(&data, &opts).unwrap();
                errs.push(plane_error(&fit.surface, f0.as_ref(), f1.as_ref()));
            }
            let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            let last = orders[orders.len() - 1];
            assert!(last > k as f64 + 0.5, "{name} k={k}: errors {errs:?}, orders {orders:?}");
        }
    }
}

#[test]
fn generators_pull_fitted_rulings_onto_given_ones() {
    // paper figure 3: a sparse plane-only fit, then the same plus two generators
    let truth = random_surface(3, 10, 21);
    let (lo, hi) = truth.space().domain();
    let sparse = plane_data(&truth, 9, 5, false);
    let opts = FitOptions::default().with_control_planes(10).with_t_range(lo, hi).with_smoothing(Smoothing::Relative(1e-3));
    let f1 = fit_type3(&sparse, &opts).unwrap();
    let ts = [lo + 0.3 * (hi - lo), lo + 0.71 * (hi - lo)];
    let ruling_err = |s: &DevelopableType3| -> f64 {
        ts.iter()
            .map(|&t| {
                let (a, b) = s.ders(t);
                let (p, q) = truth.ders(t);
                // line h0 + h1 x + y = 0 over x ∈ [−1, 2]
                (a[1] - p[1]).abs() + 2.0 * (b[1] - q[1]).abs()
            })
            .fold(0.0, f64::max)
    };
    let mut with_gen = sparse.clone();
    for &t in &ts {
        let (p, q) = truth.ders(t);
        with_gen.generators.push(GeneratorDatum { t, line: [p[1], q[1]], moments: interval_moments(-1.0, 2.0), weight: 10.0 });
    }
    let f3 = fit_type3(&with_gen, &opts).unwrap();
    let (e1, e3) = (ruling_err(&f1.surface), ruling_err(&f3.surface));
    assert!(e3 < 0.2 * e1, "generator error {e1} -> {e3}");
}

#[test]
fn degenerate_input_gives_typed_errors() {
    let s = random_surface(3, 8, 3);
    // all points on a line
    let pts: FitData = FitData {
        points: (0..50).map(|i| PointDatum { p: [i as f64, 2.0 * i as f64, 1.0], t: -0.5 + 0.02 * i as f64, w_plane: 1.0, w_generator: 0.1 }).collect(),
        ..Default::default()
    };
    assert!(matches!(fit_type3(&pts, &FitOptions::default()), Err(Error::DegenerateRegion { .. })));
    // a single plane (one slope)
    let mut one = plane_data(&s, 20, 1, false);
    for p in one.planes.iter_mut() {
        p.t = 0.1;
    }
    assert!(matches!(fit_type3(&one, &FitOptions::default()), Err(Error::Geometry(_))));
    // parameters outside the knot range
    let data = plane_data(&s, 40, 2, false);
    let narrow = FitOptions::default().with_t_range(-0.1, 0.1);
    assert!(matches!(fit_type3(&data, &narrow), Err(Error::ParameterOutOfRange { .. })));
    // NaN
    let mut nan = data.clone();
    nan.planes[3].plane[0] = f64::NAN;
    assert!(matches!(fit_type3_in(&nan, s.space(), &FitOptions::default()), Err(Error::NonFinite(_))));
    // too few data, smoothing off: singular, reported
    let few = plane_data(&s, 3, 2, false);
    let e = fit_type3(&few, &FitOptions::default().with_control_planes(12).with_smoothing(Smoothing::Off));
    assert!(matches!(e, Err(Error::Singular(_))), "{e:?}");
    // ... and with Auto smoothing a unique fair solution
    let r = fit_type3(&few, &FitOptions::default().with_control_planes(12)).unwrap();
    assert!(r.smoothing_used > 0.0);
}

/// The tangent surface of the helix (cos s, sin s, s) in type-(3) form (h = r = 1):
/// u₀ = acos t, u₁ = −√(1 − t²); returns the point of parameter t and abscissa x.
pub(crate) fn helix_point(t: f64, x: f64) -> [f64; 3] {
    let w = (1.0 - t * t).sqrt();
    let (u0, u1, d0, d1) = (t.acos(), -w, -1.0 / w, t / w);
    [x, -(d0 + d1 * x), (u0 - t * d0) + (u1 - t * d1) * x]
}

#[test]
fn adaptive_fit_meets_tolerance_or_says_not_developable() {
    let mut data = FitData::default();
    for i in 0..2000 {
        let t = -0.7 + 1.4 * (i as f64 + 0.5) / 2000.0;
        for x in [-1.0, 1.0] {
            data.points.push(PointDatum { p: helix_point(t, x), t, w_plane: 1.0, w_generator: 0.01 });
        }
    }
    let opts = AdaptiveOptions { base: FitOptions::default().with_control_planes(5), tolerance: 2e-5, max_control_planes: 200 };
    let r = fit_type3_adaptive(&data, &opts).unwrap();
    assert!(r.deviation.max <= 2e-5);
    assert!(r.surface.space().dim() > 5, "refinement was needed");
    // a hyperbolic paraboloid z = x·y is not developable: honest refusal
    let mut hyp = FitData::default();
    for i in 0..60 {
        for j in 0..60 {
            let (x, y) = (-1.0 + i as f64 / 29.5, -1.0 + j as f64 / 29.5);
            // tangent plane slope in y is x
            hyp.points.push(PointDatum { p: [x, y, x * y], t: x, w_plane: 1.0, w_generator: 0.01 });
        }
    }
    let opts = AdaptiveOptions { base: FitOptions::default().with_control_planes(5), tolerance: 1e-4, max_control_planes: 40 };
    match fit_type3_adaptive(&hyp, &opts) {
        Err(Error::NotDevelopable { deviation, .. }) => assert!(deviation > 1e-3, "{deviation}"),
        other => panic!("expected a refusal, got {:?}", other.map(|r| r.deviation)),
    }
}

#[test]
fn type2_fit_with_parameter_correction_recovers_a_cone() {
    // planes through the apex (1, 2, 3): u0 = 3 − u1 − 2 u2, (u1, u2) on a circle arc
    let sp = SplineSpace::uniform(3, 7, 0.0, 1.0).unwrap();
    let mut data = Vec::new();
    let mut params = Vec::new();
    for i in 0..80 {
        let a = 0.2 + 1.2 * i as f64 / 79.0;
        let (u1, u2) = (0.5 * a.cos(), 0.5 * a.sin());
        let metric = PlaneMetric::polygon(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        data.push(Type2Datum { plane: [3.0 - u1 - 2.0 * u2, u1, u2], metric, weight: 1.0 });
        // a deliberately poor start: parameters by index squared
        params.push((i as f64 / 79.0).powi(2));
    }
    let r0 = fit_type2(&data, &params, &sp, 0).unwrap();
    let r = fit_type2(&data, &params, &sp, 50).unwrap();
    assert!(r.objective < 0.1 * r0.objective, "{} vs {}", r.objective, r0.objective);
    assert!(r.passes >= 2);
    // degenerate measure is refused (Lemma 4)
    let mut bad = data.clone();
    bad[5].metric = PlaneMetric::point_masses(&[[0.0, 0.0], [1.0, 1.0]], None);
    assert!(matches!(fit_type2(&bad, &params, &sp, 3), Err(Error::DegenerateRegion { plane: 5, .. })));
}

#[test]
fn parameter_correction_recovers_from_noisy_slopes() {
    let mut r = Lcg(5);
    let mut data = FitData::default();
    for i in 0..1500 {
        let t = -0.7 + 1.4 * (i as f64 + 0.5) / 1500.0;
        let x = 2.0 * r.next() - 1.0;
        // slopes from noisy normals: t off by up to ±0.005
        let tn = (t + 0.01 * (r.next() - 0.5)).clamp(-0.7, 0.7);
        data.points.push(PointDatum { p: helix_point(t, x), t: tn, w_plane: 1.0, w_generator: 0.01 });
    }
    let opts = FitOptions::default().with_control_planes(20).with_t_range(-0.7, 0.7);
    let before = fit_type3(&data, &opts).unwrap();
    let after = fit_type3(&data, &opts.clone().with_correction_passes(10)).unwrap();
    assert!(after.passes >= 2);
    assert!(after.deviation.max < 0.2 * before.deviation.max, "{} -> {}", before.deviation.max, after.deviation.max);
}

#[test]
fn fixed_boundary_planes_join_segments_with_g1_continuity() {
    // fit the left half freely, then the right half with its first two control
    // planes fixed to the left fit's last two: the joint is G1 (same tangent plane
    // and generator at the shared parameter), as for consecutive segments
    let truth = random_surface(3, 12, 31);
    let (lo, hi) = truth.space().domain();
    let mid = 0.5 * (lo + hi);
    let data = plane_data(&truth, 400, 3, false);
    let left = FitData { planes: data.planes.iter().filter(|p| p.t <= mid).copied().collect(), ..Default::default() };
    let right = FitData { planes: data.planes.iter().filter(|p| p.t >= mid).copied().collect(), ..Default::default() };
    let lf = fit_type3(&left, &FitOptions::default().with_t_range(lo, mid)).unwrap().surface;
    let n = lf.space().dim();
    let fixed = [(0, [lf.u0()[n - 1], lf.u1()[n - 1]]), (1, [lf.u0()[n - 2], lf.u1()[n - 2]])];
    // u'(mid) from the left is k (c_{n−1} − c_{n−2})/h_l, from the right k (c₁ − c₀)/h_r
    let hl = lf.space().knots()[n + 2] - lf.space().knots()[n - 1];
    let opts = FitOptions { t_range: Some((mid, hi)), ..FitOptions::default() };
    let sp = choose_space(&right, &opts).unwrap();
    let hr = sp.knots()[4] - sp.knots()[1];
    let c1 = |c: &[f64]| c[n - 1] + (c[n - 1] - c[n - 2]) * hr / hl;
    let fixed = vec![fixed[0], (1, [c1(lf.u0()), c1(lf.u1())])];
    let rf = fit_type3_in(&right, &sp, &FitOptions { fixed: fixed.clone(), ..opts }).unwrap().surface;
    assert!((rf.u0()[0] - fixed[0].1[0]).abs() < 1e-14 * (1.0 + fixed[0].1[0].abs()) && (rf.u1()[0] - fixed[0].1[1]).abs() < 1e-14);
    let (a, b) = lf.ders(mid);
    let (c, d) = rf.ders(mid);
    // G0: the same tangent plane; G1: the same generator (u0', u1')
    assert!((a[0] - c[0]).abs() < 1e-12 && (b[0] - d[0]).abs() < 1e-12, "{a:?} {c:?}");
    assert!((a[1] - c[1]).abs() < 1e-10 * (1.0 + a[1].abs()) && (b[1] - d[1]).abs() < 1e-10 * (1.0 + b[1].abs()), "{a:?} {c:?}");
    // and the fit still follows the data
    // the constraint costs little: the joined fit stays close to the free one
    let joined = fit_type3_in(&right, &sp, &FitOptions { fixed, ..FitOptions::default() }).unwrap();
    let free = fit_type3_in(&right, &sp, &FitOptions::default()).unwrap();
    assert!(joined.plane_deviation <= 3.0 * free.plane_deviation + 1e-9, "{} vs {}", joined.plane_deviation, free.plane_deviation);
}

#[test]
fn end_conditions_put_the_end_plane_and_ruling_where_asked() {
    use crate::fit::EndCondition;
    // a cone's planes, then fits asked to end on the exact plane (and ruling) at either
    // end: with the ruling both are met to rounding; with the plane alone the plane is,
    // and the fit finds the cone's ruling there from the data (not imposed); a wrong
    // ruling asked for as well costs deviation the plane alone does not
    let cone = |t: f64| {
        let w = (1.0 - t * t).sqrt();
        ([t.acos(), -w], [-1.0 / w, t / w])
    };
    let data = crate::demo::benchmark_cone_points(400);
    for at_end in [false, true] {
        let te = if at_end { 0.7 } else { -0.7 };
        let (plane, derivative) = cone(te);
        let ends = |d: Option<[f64; 2]>| FitOptions {
            control_planes: 9,
            t_range: Some((-0.7, 0.7)),
            ends: vec![EndCondition { at_end, plane, derivative: d }],
            ..FitOptions::default()
        };
        // (u₀ and its derivatives, u₁ and its derivatives)
        let exact = fit_type3(&data, &ends(Some(derivative))).unwrap();
        let free = fit_type3(&data, &ends(None)).unwrap();
        for (r, ruling_tol) in [(&exact, 1e-9), (&free, 1e-2)] {
            let (u0, u1) = r.surface.ders(te);
            assert!((u0[0] - plane[0]).abs() < 1e-12 && (u1[0] - plane[1]).abs() < 1e-12, "{u0:?} {u1:?} vs {plane:?}");
            assert!((u0[1] - derivative[0]).abs() < ruling_tol && (u1[1] - derivative[1]).abs() < ruling_tol, "{u0:?} {u1:?} vs {derivative:?}");
        }
        let wrong = [derivative[0] + 0.05, derivative[1] - 0.05];
        let forced = fit_type3(&data, &ends(Some(wrong))).unwrap();
        assert!(forced.deviation.max > 10.0 * free.deviation.max, "{} vs {}", forced.deviation.max, free.deviation.max);
    }
}

#[test]
fn a_fit_through_the_origin_reproduces_a_cone_from_its_own_space_and_holds_its_apex() {
    // a cone with its apex at the origin: u₀ ≡ 0, u₁ random in the space; its planes
    // reproduced by F1 held to planes through the origin, every u₀ᵢ exactly 0, and
    // its point of regression −u₀''/u₁'' the apex
    for (k, n, seed) in [(2, 6, 21), (3, 8, 22), (4, 11, 23)] {
        let s0 = random_surface(k, n, seed);
        let s = DevelopableType3::try_new(s0.space().clone(), vec![0.0; n], s0.u1().to_vec()).unwrap();
        let data = plane_data(&s, 12 * n, seed + 10, true);
        let r = fit_type3_in(&data, s.space(), &FitOptions { through_origin: true, ..FitOptions::default() }).unwrap();
        assert!(rel_coeff_err(&s, &r.surface) < 1e-10, "k={k}");
        assert!(r.surface.u0().iter().all(|&v| v == 0.0), "k={k}: {:?}", r.surface.u0());
        // and data of a surface that is no cone: the fit stays a cone (through the
        // origin), the best one in the space, worse than the free fit
        let free_data = plane_data(&s0, 12 * n, seed + 10, true);
        let held = fit_type3_in(&free_data, s.space(), &FitOptions { through_origin: true, ..FitOptions::default() }).unwrap();
        let free = fit_type3_in(&free_data, s.space(), &FitOptions::default()).unwrap();
        assert!(held.surface.u0().iter().all(|&v| v == 0.0));
        assert!(held.objective > free.objective, "k={k}: {} vs {}", held.objective, free.objective);
        let (lo, hi) = s.space().domain();
        for i in 1..8 {
            let t = lo + (hi - lo) * i as f64 / 8.0;
            let x = r.surface.point(t, 0.0);
            assert!(x.iter().all(|v| v.abs() < 1e-12), "k={k}: the ruling at {t} misses the apex: {x:?}");
        }
    }
}
