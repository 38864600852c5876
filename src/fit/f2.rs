//! F2 (eq. 10): approximate a given developable `V(t)`, `t ∈ [v₀, v₁]`, by one in
//! another spline space: `∫ d_μ(V(t), U(t))² dt`.
//!
//! The integrand is a polynomial on each span of the merged knot vectors, of degree
//! at most `2·max(k_V, k_U)`; Gauss–Legendre with `max(k_V, k_U) + 1` nodes per span
//! integrates it exactly, so F2 becomes an F1 with plane data at the nodes.
//! Applications: degree reduction and knot-count reduction.
use super::{fit_type3_in, FitData, FitOptions, PlaneDatum, Smoothing};
use crate::bspline::{gauss_legendre, SplineSpace};
use crate::dual::DevelopableType3;
use crate::error::{Error, Result};
use crate::metric::PlaneMetric;

/// Result of an F2 approximation.
#[derive(Clone, Debug)]
pub struct F2Report {
    /// the approximation in the target space (developable by construction)
    pub surface: DevelopableType3,
    /// value of F2 at the optimum
    pub objective: f64,
    /// largest distance, sampled, from points of the given surface on the slab
    /// `x ∈ x_range` to the approximation (model units): the reported bound
    pub max_deviation: f64,
}

/// Approximates `v` in `target` under the measure `metric` (constant in t),
/// minimising F2 exactly (quadrature exact for the polynomial integrand).
/// `x_range` is the slab on which the Euclidean deviation is measured.
///
/// # Errors
/// [`Error::Geometry`] if the target's domain is not inside `v`'s; fit errors.
pub fn approximate(v: &DevelopableType3, target: &SplineSpace, metric: &PlaneMetric, x_range: (f64, f64)) -> Result<F2Report> {
    let (a0, a1) = v.space().domain();
    let (b0, b1) = target.domain();
    if b0 < a0 - 1e-12 || b1 > a1 + 1e-12 {
        return Err(Error::Geometry(format!("target domain [{b0}, {b1}] leaves the surface's domain [{a0}, {a1}]")));
    }
    metric.check_type3(0)?;
    let mut breaks: Vec<f64> = v.space().knots().iter().chain(target.knots()).copied().filter(|t| *t >= b0 && *t <= b1).collect();
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let nodes = v.space().degree().max(target.degree()) + 1;
    let (xg, wg) = gauss_legendre(nodes);
    let mut data = FitData::default();
    for w in breaks.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        for (x, wq) in xg.iter().zip(&wg) {
            let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x;
            let (d0, d1) = v.ders(t);
            data.planes.push(PlaneDatum { t, plane: [d0[0], d1[0]], metric: *metric, weight: wq * 0.5 * (t1 - t0) });
        }
    }
    let opts = FitOptions { smoothing: Smoothing::Off, degree: target.degree(), ..FitOptions::default() };
    let r = fit_type3_in(&data, target, &opts)?;
    // Euclidean deviation on the slab, sampled
    let mut dev = 0.0f64;
    let m = 24 * target.dim().max(v.space().dim());
    for i in 0..=m {
        let t = b0 + (b1 - b0) * i as f64 / m as f64;
        for j in 0..=4 {
            let x = x_range.0 + (x_range.1 - x_range.0) * j as f64 / 4.0;
            let p = v.point(t, x);
            dev = dev.max(super::foot_point(&r.surface, &p, t).1);
        }
    }
    Ok(F2Report { surface: r.surface, objective: r.objective, max_deviation: dev })
}

/// Degree reduction: the best approximation of degree `k` on the same breakpoints
/// (simple knots), under the Lebesgue measure of the slab `x ∈ x_range`, `y` unit width.
///
/// # Errors
/// As [`approximate`].
pub fn reduce_degree(v: &DevelopableType3, k: usize, x_range: (f64, f64)) -> Result<F2Report> {
    let (lo, hi) = v.space().domain();
    let interior: Vec<f64> = v.space().interior_breaks().into_iter().map(|(x, _)| x).collect();
    let target = SplineSpace::from_interior(k, lo, hi, &interior)?;
    approximate(v, &target, &slab_metric(x_range), x_range)
}

/// Knot reduction: the best approximation with `control_planes` control planes and
/// uniform knots, same degree.
///
/// # Errors
/// As [`approximate`].
pub fn reduce_knots(v: &DevelopableType3, control_planes: usize, x_range: (f64, f64)) -> Result<F2Report> {
    let (lo, hi) = v.space().domain();
    let target = SplineSpace::uniform(v.space().degree(), control_planes, lo, hi)?;
    approximate(v, &target, &slab_metric(x_range), x_range)
}

fn slab_metric(x_range: (f64, f64)) -> PlaneMetric {
    let (a, b) = x_range;
    PlaneMetric::polygon(&[[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]])
}
