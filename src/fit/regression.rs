//! Keeping the curve of regression out of a region of interest (paper §4.4,
//! MATH.md §5).
//!
//! For a surface of type (3) the point of regression at the parameter `t` lies in
//! the plane `U''(t) = (u₀'', u₁'', 0, 0)`, so its abscissa is `x = −u₀''/u₁''`.
//! **Lemma 5 (eq. 14):** it avoids the slab `a ≤ x ≤ b` iff
//! `|u₀''/u₁'' + c| > r` with `c = (a + b)/2`, `r = (b − a)/2`. In the plane of
//! `(x₀, x₁) = (u₀'', u₁'')` the forbidden set is the closed double wedge
//! `(x₀ + a x₁)(x₀ + b x₁) ≤ 0` (origin included), and the allowed set has the two
//! convex components
//!
//! - `K⁺ = {x₀ + a x₁ > 0, x₀ + b x₁ > 0}` ([`Sign::Plus`]),
//! - `K⁻ = {x₀ + a x₁ < 0, x₀ + b x₁ < 0}` ([`Sign::Minus`]).
//!
//! **Lemma 6:** `(u₀'', u₁'')` is a B-spline curve of degree `k − 2` whose control
//! points are a fixed linear map `L` of the control coefficients of `(u₀, u₁)`
//! ([`second_derivative_map`]). If all of them lie in `K⁺`, or all in `K⁻`, the curve
//! of regression misses the slab (convex hull property). For `k = 3` with simple
//! interior knots the condition is sharp: the second-derivative curve is piecewise
//! linear and continuous, its own control polygon, and a polygon edge from `K⁺` to
//! `K⁻` crosses the wedge. (Where `u''` jumps, at a knot of multiplicity ≥ k − 1, the
//! pieces on either side may lie in different components.)
//! For `k = 2` it is piecewise constant and the test is exact per span.
//!
//! The constrained fit ([`fit_type3_clear`]) minimises the F1/F3 objective
//! `xᵀAx − 2bᵀx + c₀` subject to "every control point of `(u₀'', u₁'')` in `K`",
//! linear inequalities in the unknowns, once for `K⁺` and once for `K⁻`, and keeps the
//! better one. The paper follows gradient lines over the faces of the polyhedron
//! `L⁻¹(K × … × K)`; here the convex QP is solved by the interior-point method of
//! clarabel, whose dual variables certify optimality (KKT).
//!
//! ## Regions that follow the data
//! The slab of Lemma 5 is a rectangle in `(t, x)`, but data usually occupy a
//! slanted band (the rulings turn with `t`). [`Region::PerControlPoint`] gives every
//! control point `j` of `(u₀'', u₁'')` its own interval `[aⱼ, bⱼ]`, still one pair of
//! half-planes per control point. If every control point lies in its own `K_j⁺`
//! (or every one in its `K_j⁻`), then at each `t` the regression point avoids
//! `⋂ [aⱼ, bⱼ]` over the control points whose basis function is positive at `t`
//! (same convex-hull argument, because `x₀ + s x₁ > 0` for all `s ∈ [aⱼ, bⱼ]` iff it
//! holds at both ends). [`data_intervals`] takes `[aⱼ, bⱼ]` as the x-range of the data
//! over the support of the j-th basis function, so that intersection contains the
//! x-range of the data over the span containing `t`: the edge stays out of the data.
//! The region at `t` is still a rectangle per span, so on a slanted band it also
//! covers some x beside the data of that span; an edge running close beside the data
//! may count as inside. More knot spans make the band tighter.
use super::banded::BandedSym;
use super::{add_smoothing, assemble, choose_space, fit_type3_in, foot_point, objective, point_deviations, FitData, FitOptions, FitReport, PointDatum};
use crate::bspline::SplineSpace;
use crate::dual::DevelopableType3;
use crate::error::{Error, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// One of the two convex components of the allowed set (Fig. 4 of the paper).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Sign {
    /// `K⁺ = {x₀ + a x₁ > 0, x₀ + b x₁ > 0}`
    Plus,
    /// `K⁻ = {x₀ + a x₁ < 0, x₀ + b x₁ < 0}`
    Minus,
}

impl Sign {
    /// `+1` for [`Sign::Plus`], `−1` for [`Sign::Minus`].
    pub fn factor(self) -> f64 {
        match self {
            Sign::Plus => 1.0,
            Sign::Minus => -1.0,
        }
    }
    /// Both components, in the order the constrained fit tries them.
    pub fn both() -> [Sign; 2] {
        [Sign::Plus, Sign::Minus]
    }
    fn name(self) -> &'static str {
        match self {
            Sign::Plus => "K+",
            Sign::Minus => "K-",
        }
    }
}

/// The x-region the curve of regression must avoid.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// The slab `a ≤ x ≤ b` of Lemma 5 for every `t` (the bounds may be given in either order).
    Slab {
        /// one bound
        a: f64,
        /// the other bound
        b: f64,
    },
    /// One interval `[aⱼ, bⱼ]` per control point of `(u₀'', u₁'')` (there are
    /// `dim − 2`, see [`second_derivative_dim`]); `None` leaves that control point free.
    PerControlPoint(Vec<Option<(f64, f64)>>),
    /// [`Region::PerControlPoint`] computed from the point data of the fit by
    /// [`data_intervals`], each interval widened by `pad_rel` times the data's x-extent.
    DataBand {
        /// relative padding of each interval
        pad_rel: f64,
    },
}

impl Region {
    /// The interval of every control point of `(u₀'', u₁'')` in `space`: `None` where
    /// the control point is unconstrained (no data over its support, or a basis
    /// function with empty support). `points` is used only by [`Region::DataBand`].
    ///
    /// # Errors
    /// [`Error::NonFinite`] for non-finite bounds, [`Error::DimensionMismatch`] when a
    /// per-control-point list has the wrong length, [`Error::InvalidSpace`] for degree < 2.
    pub fn intervals(&self, space: &SplineSpace, points: &[PointDatum]) -> Result<Vec<Option<(f64, f64)>>> {
        if space.degree() < 2 {
            return Err(Error::InvalidSpace("the curve of regression needs degree at least 2".into()));
        }
        let m = second_derivative_dim(space);
        match self {
            Region::Slab { a, b } => {
                if !(a.is_finite() && b.is_finite()) {
                    return Err(Error::NonFinite(format!("slab bounds [{a}, {b}]")));
                }
                let iv = (a.min(*b), a.max(*b));
                Ok((0..m).map(|j| (!support_is_empty(space, j)).then_some(iv)).collect())
            }
            Region::PerControlPoint(v) => {
                if v.len() != m {
                    return Err(Error::DimensionMismatch { what: "per-control-point region intervals", expected: m, got: v.len() });
                }
                v.iter()
                    .enumerate()
                    .map(|(j, iv)| match iv {
                        None => Ok(None),
                        Some((a, b)) if a.is_finite() && b.is_finite() => Ok((!support_is_empty(space, j)).then_some((a.min(*b), a.max(*b)))),
                        Some((a, b)) => Err(Error::NonFinite(format!("region interval {j}: [{a}, {b}]"))),
                    })
                    .collect()
            }
            Region::DataBand { pad_rel } => {
                if !pad_rel.is_finite() {
                    return Err(Error::NonFinite(format!("region padding {pad_rel}")));
                }
                Ok(data_intervals(points, space, *pad_rel))
            }
        }
    }
}

/// Options of the constrained fit.
#[derive(Clone, Debug, PartialEq)]
pub struct RegressionOptions {
    /// the region to keep the curve of regression out of
    pub region: Region,
    /// margin of the cone constraints relative to the size of the unconstrained
    /// fit's second-derivative control points: `±(x₀ + a x₁) ≥ margin_rel · scale`
    pub margin_rel: f64,
    /// samples of the regression curve per knot span for the check
    pub samples_per_span: usize,
}

impl RegressionOptions {
    /// The slab `a ≤ x ≤ b` (Lemma 5), margin 1e-5, 256 samples per span.
    pub fn slab(a: f64, b: f64) -> Self {
        Self { region: Region::Slab { a, b }, margin_rel: 1e-5, samples_per_span: 256 }
    }
    /// The data band ([`Region::DataBand`]) with the given padding.
    pub fn data_band(pad_rel: f64) -> Self {
        Self { region: Region::DataBand { pad_rel }, ..Self::slab(0.0, 0.0) }
    }
    /// Explicit per-control-point intervals ([`Region::PerControlPoint`]).
    pub fn per_control_point(intervals: Vec<Option<(f64, f64)>>) -> Self {
        Self { region: Region::PerControlPoint(intervals), ..Self::slab(0.0, 0.0) }
    }
}

/// How a [`RegressionCheck`] was decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Verdict {
    /// All control points of `(u₀'', u₁'')` lie in one component `K±` (Lemma 6):
    /// certainly clear. A fit in this state is returned unchanged.
    ControlPoints,
    /// The control points do not lie in one component, but no sampled regression
    /// point lies in the region. A fit in this state is returned unchanged.
    Sampled,
    /// The region is empty (no constrained control point): nothing to avoid.
    NoRegion,
    /// The unconstrained fit met the region; the result is the constrained QP fit.
    Constrained,
    /// The regression curve meets the region (a check only, no fit changed).
    Meets,
}

/// Where the curve of regression lies relative to the region, and what keeping it
/// out cost (paper §4.4).
#[derive(Clone, Debug, serde::Serialize)]
pub struct RegressionCheck {
    /// how the result was decided
    pub verdict: Verdict,
    /// true if any sampled regression point lies in the region
    pub meets_region: bool,
    /// parameter intervals (between samples) where the regression point is in the region
    pub intervals: Vec<(f64, f64)>,
    /// sampled regression points inside the region (at most 64 kept)
    pub sampled_points: Vec<[f64; 3]>,
    /// number of samples taken
    pub samples: usize,
    /// true if the surface is the constrained QP fit
    pub constrained: bool,
    /// the component `K±` holding all control points of `(u₀'', u₁'')`, if one does
    pub cone: Option<Sign>,
    /// `max over signs of min over control points j of ±(x₀ⱼ + s x₁ⱼ)`, `s` the ends of
    /// the j-th interval: positive iff `cone` is `Some` (how far inside, in units of u₀'')
    pub control_point_margin: f64,
    /// the absolute margin used in the cone constraints (0 when unconstrained)
    pub margin: f64,
    /// objective of the unconstrained fit (NaN from [`check_region`], which fits nothing)
    pub objective_unconstrained: f64,
    /// objective of the returned fit (equal to the unconstrained one when unchanged)
    pub objective_constrained: f64,
    /// `objective_constrained − objective_unconstrained`, the price of the constraint
    pub cost: f64,
    /// the interval of each control point of `(u₀'', u₁'')` that was enforced
    pub region: Vec<Option<(f64, f64)>>,
    /// a one-line human-readable account
    pub note: String,
}

/// Number of control points of `(u₀'', u₁'')`: `dim − 2` (zero for tiny spaces).
pub fn second_derivative_dim(space: &SplineSpace) -> usize {
    space.dim().saturating_sub(2)
}

/// The support `[τ_{j+2}, τ_{j+k+1}]` (original knots τ) of the j-th basis function
/// of the second-derivative space (degree `k − 2`); `None` unless
/// `j <` [`second_derivative_dim`].
pub fn second_derivative_support(space: &SplineSpace, j: usize) -> Option<(f64, f64)> {
    if j >= second_derivative_dim(space) {
        return None;
    }
    let k = space.degree();
    let t = space.knots();
    Some((*t.get(j + 2)?, *t.get(j + k + 1)?))
}

fn support_is_empty(space: &SplineSpace, j: usize) -> bool {
    second_derivative_support(space, j).is_none_or(|(a, b)| !(b > a))
}

/// The linear map `L` of Lemma 6 as sparse rows: row j holds `(i, Lⱼᵢ)` such that the
/// j-th control point of `(u₀'', u₁'')` is `(Σᵢ Lⱼᵢ u₀ᵢ, Σᵢ Lⱼᵢ u₁ᵢ)` (the same map
/// for both coordinates). It is the derivative formula for B-spline coefficients
/// applied twice, `dⱼ = k (c_{j+1} − cⱼ)/(t_{j+k+1} − t_{j+1})`. For `k = 2` the result
/// is piecewise constant and row j is its value on `[τ_{j+2}, τ_{j+3})`. Rows of basis
/// functions with empty support are empty.
///
/// # Errors
/// [`Error::InvalidSpace`] for degree 1 (`u''` vanishes identically).
pub fn second_derivative_map(space: &SplineSpace) -> Result<Vec<Vec<(usize, f64)>>> {
    if space.degree() < 2 {
        return Err(Error::InvalidSpace("the second derivative of a degree-1 spline vanishes".into()));
    }
    let d1 = space.derivative_space()?;
    let m1 = space.derivative_matrix();
    // for k = 2, d1 has degree 1 and its derivative matrix is the piecewise-constant map
    let m2 = d1.derivative_matrix();
    Ok(m2
        .iter()
        .map(|row2| {
            let mut out: Vec<(usize, f64)> = Vec::with_capacity(3);
            for &(l, w2) in row2 {
                for &(i, w1) in &m1[l] {
                    let v = w2 * w1;
                    match out.iter_mut().find(|(ii, _)| *ii == i) {
                        Some(e) => e.1 += v,
                        None => out.push((i, v)),
                    }
                }
            }
            out.retain(|(_, v)| *v != 0.0);
            out.sort_by_key(|e| e.0);
            out
        })
        .collect())
}

/// The control points `(x₀ⱼ, x₁ⱼ)` of `(u₀'', u₁'')` of a surface, by [`second_derivative_map`].
///
/// # Errors
/// [`Error::InvalidSpace`] for degree 1.
pub fn second_derivative_points(surf: &DevelopableType3) -> Result<Vec<[f64; 2]>> {
    let l = second_derivative_map(surf.space())?;
    Ok(l.iter().map(|row| row.iter().fold([0.0, 0.0], |acc, &(i, w)| [acc[0] + w * surf.u0()[i], acc[1] + w * surf.u1()[i]])).collect())
}

/// The x-range of the data over the support of each control point of `(u₀'', u₁'')`:
/// interval j is `[min x, max x]` over the points with `t ∈ [τ_{j+2}, τ_{j+k+1}]`,
/// widened on both sides by `pad_rel` times the x-extent of all points; `None` where
/// no point lies in the support. Parameters are clamped to the domain; non-finite
/// points are skipped.
pub fn data_intervals(points: &[PointDatum], space: &SplineSpace, pad_rel: f64) -> Vec<Option<(f64, f64)>> {
    let m = second_derivative_dim(space);
    let k = space.degree();
    let knots = space.knots();
    let (lo, hi) = space.domain();
    let mut iv: Vec<Option<(f64, f64)>> = vec![None; m];
    let mut ext = (f64::INFINITY, f64::NEG_INFINITY);
    if k < 2 || m == 0 {
        return iv;
    }
    let mut widen = |j: usize, x: f64| {
        if j < m && !support_is_empty(space, j) {
            iv[j] = Some(match iv[j] {
                None => (x, x),
                Some((a, b)) => (a.min(x), b.max(x)),
            });
        }
    };
    for p in points {
        let x = p.p[0];
        if !(x.is_finite() && p.t.is_finite()) {
            continue;
        }
        ext = (ext.0.min(x), ext.1.max(x));
        let t = p.t.clamp(lo, hi);
        let i = space.find_span(t);
        // basis functions positive on span i: j = i − k ..= i − 2
        for j in i - k..=i - 2 {
            widen(j, x);
        }
        // those whose closed support ends exactly at t (t on a knot)
        let mut j = i - k;
        while j > 0 && knots[j - 1 + k + 1] >= t && knots[j - 1 + 2] <= t {
            j -= 1;
            widen(j, x);
        }
    }
    let pad = if ext.1 >= ext.0 { pad_rel.max(0.0) * (ext.1 - ext.0) } else { 0.0 };
    for v in iv.iter_mut().flatten() {
        *v = (v.0 - pad, v.1 + pad);
    }
    iv
}

/// The region at parameter `t`: the intersection of the intervals of the control
/// points whose basis functions are positive on the span containing `t` (indices
/// `i − k ..= i − 2` for the span `[τᵢ, τᵢ₊₁)`). `None` if one of them is
/// unconstrained or the intersection is empty.
pub fn region_at(space: &SplineSpace, intervals: &[Option<(f64, f64)>], t: f64) -> Option<(f64, f64)> {
    let k = space.degree();
    if k < 2 {
        return None;
    }
    let i = space.find_span(t);
    let mut out = (f64::NEG_INFINITY, f64::INFINITY);
    for j in i - k..=i - 2 {
        let (a, b) = (*intervals.get(j)?)?;
        out = (out.0.max(a), out.1.min(b));
    }
    (out.0 <= out.1).then_some(out)
}

/// True if `(x₀, x₁) = (u₀'', u₁'')` lies in the forbidden double wedge of the interval
/// `[a, b]`, `(x₀ + a x₁)(x₀ + b x₁) ≤ 0` (Lemma 5, eq. 14; the origin is forbidden).
pub fn in_forbidden_wedge(x0: f64, x1: f64, a: f64, b: f64) -> bool {
    (x0 + a * x1) * (x0 + b * x1) <= 0.0
}

/// Which component `K±` holds every constrained control point, and the margin
/// `max over signs of min over j of ±(x₀ⱼ + s x₁ⱼ)` (`s` both ends of interval j).
fn cone_membership(points: &[[f64; 2]], intervals: &[Option<(f64, f64)>]) -> (Option<Sign>, f64, bool) {
    let mut best = (None, f64::NEG_INFINITY);
    let mut any = false;
    for sign in Sign::both() {
        let s = sign.factor();
        let mut worst = f64::INFINITY;
        for (p, iv) in points.iter().zip(intervals) {
            if let Some((a, b)) = iv {
                any = true;
                worst = worst.min(s * (p[0] + a * p[1])).min(s * (p[0] + b * p[1]));
            }
        }
        if worst > best.1 {
            best = (Some(sign), worst);
        }
    }
    if !any {
        return (None, f64::INFINITY, false);
    }
    let cone = if best.1 > 0.0 { best.0 } else { None };
    (cone, best.1, true)
}

/// Checks the curve of regression against a region (Lemma 5 by dense sampling,
/// Lemma 6 by the control points). [`Region::DataBand`] needs data: resolve it with
/// [`Region::intervals`] and use [`check_intervals`].
///
/// # Errors
/// As [`Region::intervals`]; [`Error::Geometry`] for [`Region::DataBand`].
pub fn check_region(surf: &DevelopableType3, region: &Region, samples_per_span: usize) -> Result<RegressionCheck> {
    if matches!(region, Region::DataBand { .. }) {
        return Err(Error::Geometry("a data-band region needs the data points: resolve it with Region::intervals".into()));
    }
    let iv = region.intervals(surf.space(), &[])?;
    check_intervals(surf, &iv, samples_per_span)
}

/// As [`check_region`] for resolved per-control-point intervals (see [`Region::intervals`]).
///
/// Samples `samples_per_span` parameters on every non-empty knot span (and the
/// domain end); the regression point at `t` is in the region iff
/// `(u₀''(t), u₁''(t))` lies in the double wedge of [`region_at`]`(t)`.
///
/// # Errors
/// [`Error::InvalidSpace`] for degree 1, [`Error::DimensionMismatch`] for a wrong
/// number of intervals.
pub fn check_intervals(surf: &DevelopableType3, intervals: &[Option<(f64, f64)>], samples_per_span: usize) -> Result<RegressionCheck> {
    let space = surf.space();
    let m = second_derivative_dim(space);
    if intervals.len() != m {
        return Err(Error::DimensionMismatch { what: "region intervals", expected: m, got: intervals.len() });
    }
    let pts = second_derivative_points(surf)?;
    let (cone, cp_margin, any) = cone_membership(&pts, intervals);
    let s = samples_per_span.max(1);
    let knots = space.knots();
    let mut ts = Vec::new();
    for i in space.spans() {
        let (a, b) = (knots[i], knots[i + 1]);
        ts.extend((0..s).map(|q| a + (b - a) * q as f64 / s as f64));
    }
    ts.push(space.domain().1);
    let mut intervals_t = Vec::new();
    let mut sampled_points = Vec::new();
    let mut meets = false;
    let mut open: Option<f64> = None;
    let mut prev_t = ts[0];
    for (q, &t) in ts.iter().enumerate() {
        let inside = match region_at(space, intervals, t) {
            None => false,
            Some((a, b)) => {
                let (d0, d1) = surf.ders(t);
                let inside = in_forbidden_wedge(d0[2], d1[2], a, b);
                if inside && sampled_points.len() < 64 && d1[2] != 0.0 {
                    sampled_points.push(surf.point(t, -d0[2] / d1[2]));
                }
                inside
            }
        };
        if inside {
            meets = true;
            if open.is_none() {
                open = Some(if q == 0 { t } else { prev_t });
            }
        } else if let Some(o) = open.take() {
            intervals_t.push((o, t));
        }
        prev_t = t;
    }
    if let Some(o) = open {
        intervals_t.push((o, space.domain().1));
    }
    let (verdict, note) = if !any {
        (Verdict::NoRegion, "the region is empty: no control point of (u0'', u1'') is constrained".to_string())
    } else if let Some(c) = cone {
        (Verdict::ControlPoints, format!("clear by Lemma 6: every control point of (u0'', u1'') lies in {} (margin {cp_margin:.3e})", c.name()))
    } else if !meets {
        (Verdict::Sampled, format!("clear by sampling ({} samples); the control points of (u0'', u1'') are not in one cone", ts.len()))
    } else {
        (Verdict::Meets, format!("the curve of regression meets the region on {} parameter interval(s)", intervals_t.len()))
    };
    Ok(RegressionCheck {
        verdict,
        meets_region: meets,
        intervals: intervals_t,
        sampled_points,
        samples: ts.len(),
        constrained: false,
        cone,
        control_point_margin: cp_margin,
        margin: 0.0,
        objective_unconstrained: f64::NAN,
        objective_constrained: f64::NAN,
        cost: 0.0,
        region: intervals.to_vec(),
        note,
    })
}

/// A linear inequality `Σ coeffs · x ≥ rhs` on the interleaved unknowns
/// (`x[2i] = u₀ᵢ`, `x[2i+1] = u₁ᵢ`): `±(x₀ⱼ + s x₁ⱼ) ≥ margin` for the j-th control point
/// of `(u₀'', u₁'')` and an end `s` of its interval.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeConstraint {
    /// index j of the control point of `(u₀'', u₁'')`
    pub control_point: usize,
    /// the interval end `s` (a slab bound)
    pub x: f64,
    /// sparse coefficients over the interleaved unknowns
    pub coeffs: Vec<(usize, f64)>,
    /// right-hand side (the margin)
    pub rhs: f64,
}

impl ConeConstraint {
    /// `Σ coeffs · x − rhs` (non-negative when satisfied).
    pub fn slack(&self, x: &[f64]) -> f64 {
        self.coeffs.iter().map(|&(i, c)| c * x.get(i).copied().unwrap_or(0.0)).sum::<f64>() - self.rhs
    }
}

/// The inequalities "control point j of `(u₀'', u₁'')` in `K_j^±`" with margin:
/// `±(x₀ⱼ + aⱼ x₁ⱼ) ≥ margin` and `±(x₀ⱼ + bⱼ x₁ⱼ) ≥ margin`, `(x₀ⱼ, x₁ⱼ) = Lⱼ(u₀, u₁)`
/// (Lemma 6). One constraint when `aⱼ = bⱼ`; none for unconstrained control points.
///
/// # Errors
/// [`Error::InvalidSpace`] for degree 1, [`Error::DimensionMismatch`] for a wrong
/// number of intervals.
pub fn cone_constraints(space: &SplineSpace, intervals: &[Option<(f64, f64)>], sign: Sign, margin: f64) -> Result<Vec<ConeConstraint>> {
    let l = second_derivative_map(space)?;
    if intervals.len() != l.len() {
        return Err(Error::DimensionMismatch { what: "region intervals", expected: l.len(), got: intervals.len() });
    }
    let s = sign.factor();
    let mut out = Vec::new();
    for (j, (row, iv)) in l.iter().zip(intervals).enumerate() {
        let Some((a, b)) = *iv else { continue };
        if row.is_empty() {
            continue;
        }
        let ends: &[f64] = if a == b { &[a][..] } else { &[a, b][..] };
        for &x in ends {
            let coeffs = row.iter().flat_map(|&(i, w)| [(2 * i, s * w), (2 * i + 1, s * w * x)]).collect();
            out.push(ConeConstraint { control_point: j, x, coeffs, rhs: margin });
        }
    }
    Ok(out)
}

/// A solution of the cone-constrained QP with its Lagrange multipliers: at the
/// optimum `2Ax − 2b = Σⱼ μⱼ gⱼ + Σᵢ νᵢ eᵢ` (gⱼ the constraint gradients, eᵢ the unit
/// vectors of the fixed unknowns), `μ ≥ 0`, `μⱼ · slackⱼ = 0`.
#[derive(Clone, Debug)]
pub struct QpSolution {
    /// the minimiser (interleaved unknowns)
    pub x: Vec<f64>,
    /// multipliers μⱼ ≥ 0 of the inequalities, in the order given
    pub multipliers: Vec<f64>,
    /// multipliers νᵢ of the equalities, two per fixed control plane (u₀ then u₁)
    pub eq_multipliers: Vec<f64>,
    /// the fixed unknowns `(index, value)` of the equalities, in the order of `eq_multipliers`
    pub equalities: Vec<(usize, f64)>,
    /// `xᵀAx − 2bᵀx` at the solution (the objective without its constant)
    pub value: f64,
    /// interior-point iterations
    pub iterations: u32,
    /// the solver's status
    pub status: String,
    /// true if the interior-point solution was polished: `x` is the exact minimiser
    /// on the face of the active constraints (KKT to rounding)
    pub polished: bool,
}

/// Minimises `xᵀAx − 2bᵀx` subject to the inequalities and the fixed control planes
/// (equalities `u₀ᵢ = v₀`, `u₁ᵢ = v₁`), by clarabel's interior-point method:
/// `P = 2A` (upper triangle in CSC, from the band), `q = −2b`, inequalities as rows
/// `−g·x + s = −h`, `s ≥ 0` (`NonnegativeConeT`), equalities as `ZeroConeT` rows. The
/// problem is scaled by `1/max Aᵢᵢ` and each inequality row by its largest
/// coefficient; the multipliers are returned for the unscaled problem.
///
/// The interior point stops at a small positive slack on the active constraints,
/// and since the objective `xᵀAx − 2bᵀx` is the F3 value minus the large constant
/// `c₀`, its relative gap tolerance is coarse for F3 itself. So the solution is then
/// polished: on the interior point's active set the equality-constrained QP is solved
/// exactly; that point is taken if it is feasible with non-negative multipliers.
///
/// Returns `Ok(None)` when the solver certifies the constraints infeasible.
///
/// # Errors
/// [`Error::Singular`] when the solver fails or the objective is unbounded on the
/// feasible set; [`Error::DimensionMismatch`], [`Error::NonFinite`] for bad input.
pub fn solve_cone_qp(a: &BandedSym, rhs: &[f64], constraints: &[ConeConstraint], fixed: &[(usize, [f64; 2])]) -> Result<Option<QpSolution>> {
    solve_cone_qp_with(a, rhs, constraints, fixed, false)
}

/// As [`solve_cone_qp`], with every `u₀ᵢ` held at 0 when `through_origin`
/// ([`FitOptions::through_origin`]: a cone with its apex at the origin).
///
/// # Errors
/// As [`solve_cone_qp`].
pub fn solve_cone_qp_with(
    a: &BandedSym,
    rhs: &[f64],
    constraints: &[ConeConstraint],
    fixed: &[(usize, [f64; 2])],
    through_origin: bool,
) -> Result<Option<QpSolution>> {
    let n = a.n();
    if rhs.len() != n {
        return Err(Error::DimensionMismatch { what: "QP right-hand side", expected: n, got: rhs.len() });
    }
    let scale = a.max_diag();
    if !(scale > 0.0 && scale.is_finite()) || rhs.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite("QP matrix or right-hand side".into()));
    }
    // P = 2A / scale, upper triangle, column by column
    let bw = a.bandwidth();
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..n {
        for i in j.saturating_sub(bw)..=j {
            let v = a.get(i, j);
            if !v.is_finite() {
                return Err(Error::NonFinite(format!("QP matrix entry ({i}, {j})")));
            }
            if v != 0.0 {
                rowval.push(i);
                nzval.push(2.0 * v / scale);
            }
        }
        colptr.push(rowval.len());
    }
    if constraints.is_empty() && fixed.is_empty() && !through_origin {
        // nothing to constrain: the normal equations
        let (x, _) = a.solve(rhs)?;
        let ax = a.mul(&x);
        let value = x.iter().zip(&ax).map(|(xi, ai)| xi * ai).sum::<f64>() - 2.0 * x.iter().zip(rhs).map(|(xi, bi)| xi * bi).sum::<f64>();
        return Ok(Some(QpSolution {
            x,
            multipliers: Vec::new(),
            eq_multipliers: Vec::new(),
            equalities: Vec::new(),
            value,
            iterations: 0,
            status: "Unconstrained".into(),
            polished: true,
        }));
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let q: Vec<f64> = rhs.iter().map(|v| -2.0 * v / scale).collect();
    // equalities first (last value wins for a repeated index, as in the unconstrained fit)
    let mut eq: Vec<(usize, f64)> = Vec::new();
    for &(idx, v) in fixed {
        if 2 * idx + 1 >= n {
            return Err(Error::DimensionMismatch { what: "fixed control plane index", expected: n / 2, got: idx });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(Error::NonFinite(format!("fixed control plane {idx}")));
        }
        for (c, val) in [(2 * idx, v[0]), (2 * idx + 1, v[1])] {
            match eq.iter_mut().find(|e| e.0 == c) {
                Some(e) => e.1 = val,
                None => eq.push((c, val)),
            }
        }
    }
    if through_origin {
        for c in (0..n).step_by(2) {
            match eq.iter_mut().find(|e| e.0 == c) {
                Some(e) => e.1 = 0.0,
                None => eq.push((c, 0.0)),
            }
        }
    }
    let (mut ti, mut tj, mut tv) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(eq.len() + constraints.len());
    for (r, &(c, val)) in eq.iter().enumerate() {
        ti.push(r);
        tj.push(c);
        tv.push(1.0);
        b.push(val);
    }
    let mut row_scale = Vec::with_capacity(constraints.len());
    for (r, con) in constraints.iter().enumerate() {
        let norm = con.coeffs.iter().fold(0.0f64, |m, c| m.max(c.1.abs()));
        if !(norm.is_finite() && con.rhs.is_finite()) {
            return Err(Error::NonFinite(format!("cone constraint {r}")));
        }
        if norm == 0.0 {
            return Err(Error::Geometry(format!("cone constraint {r} has no coefficients")));
        }
        for &(c, v) in &con.coeffs {
            if c >= n {
                return Err(Error::DimensionMismatch { what: "cone constraint unknown", expected: n, got: c });
            }
            ti.push(eq.len() + r);
            tj.push(c);
            tv.push(-v / norm);
        }
        b.push(-con.rhs / norm);
        row_scale.push(norm);
    }
    let rows = eq.len() + constraints.len();
    let amat = CscMatrix::new_from_triplets(rows, n, ti, tj, tv);
    let mut cones = Vec::new();
    if !eq.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(eq.len()));
    }
    if !constraints.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(constraints.len()));
    }
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 400,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_infeas_abs: 1e-10,
        tol_infeas_rel: 1e-10,
        tol_ktratio: 1e-9,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &amat, &b, &cones, settings).map_err(|e| Error::Singular(format!("QP setup failed: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => return Ok(None),
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            return Err(Error::Singular("the objective is unbounded on the constrained set: the data do not determine the surface (enable smoothing)".into()))
        }
        other => return Err(Error::Singular(format!("the QP solver stopped with status {other:?} after {} iterations", sol.iterations))),
    }
    if sol.x.iter().any(|v| !v.is_finite()) {
        return Err(Error::Singular("the QP solver returned a non-finite solution".into()));
    }
    // clarabel: P x + q + Aᵀ z = 0 with rows [E; −Ĝ]; so 2Ax − 2b = scale (Ĝᵀ z_G − Eᵀ z_E)
    let ipm_eq: Vec<f64> = sol.z[..eq.len()].iter().map(|z| -scale * z).collect();
    let ipm_mu: Vec<f64> = sol.z[eq.len()..].iter().zip(&row_scale).map(|(z, r)| scale * z / r).collect();
    // the constraints the interior point holds active: dual above slack (both scaled)
    let active: Vec<usize> = (0..constraints.len()).filter(|&j| sol.z[eq.len() + j] > sol.s[eq.len() + j]).collect();
    let (x, multipliers, eq_multipliers, polished) = match polish(a, rhs, constraints, &eq, &active) {
        Some((x, mu, nu)) => (x, mu, nu, true),
        None => (sol.x.clone(), ipm_mu, ipm_eq, false),
    };
    let ax = a.mul(&x);
    let value = x.iter().zip(&ax).map(|(xi, ai)| xi * ai).sum::<f64>() - 2.0 * x.iter().zip(rhs).map(|(xi, bi)| xi * bi).sum::<f64>();
    Ok(Some(QpSolution { x, multipliers, eq_multipliers, equalities: eq, value, iterations: sol.iterations, status: format!("{:?}", sol.status), polished }))
}

/// Polishing: the exact minimiser on the face of the active set found by the interior
/// point (equality-constrained QP, by the Schur complement on the banded Cholesky
/// factor with the fixed unknowns eliminated). A constraint with a negative multiplier
/// is dropped and a violated one added until the point is primal feasible with
/// non-negative multipliers (KKT to rounding); `None` if that does not happen within
/// `2m + 2` steps or `A` is singular, and the interior-point solution stands.
fn polish(a: &BandedSym, rhs: &[f64], cons: &[ConeConstraint], eq: &[(usize, f64)], active: &[usize]) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = a.n();
    let mut af = a.clone();
    let mut bf = rhs.to_vec();
    let mut fixed = vec![None; n];
    for &(i, v) in eq {
        af.fix(&mut bf, i, v);
        fixed[i] = Some(v);
    }
    let (x0, _) = af.solve(&bf).ok()?;
    // every row with the fixed columns moved to the right-hand side, and A⁻¹ applied
    let mut rows = Vec::with_capacity(cons.len());
    let mut h = Vec::with_capacity(cons.len());
    for c in cons {
        let mut row = vec![0.0; n];
        let mut hj = c.rhs;
        for &(i, w) in &c.coeffs {
            match fixed.get(i).copied().flatten() {
                Some(v) => hj -= w * v,
                None => row[i] += w,
            }
        }
        rows.push(row);
        h.push(hj);
    }
    let mut ys: Vec<Option<Vec<f64>>> = vec![None; cons.len()];
    let dotv = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(p, q)| p * q).sum::<f64>();
    let cmax: Vec<f64> = cons.iter().map(|c| c.coeffs.iter().fold(0.0f64, |m, v| m.max(v.1.abs()))).collect();
    let mut set: Vec<usize> = active.to_vec();
    // a few steps of a primal-dual active-set method from the interior point's guess
    for _ in 0..=2 * cons.len() + 1 {
        for &j in &set {
            if ys[j].is_none() {
                ys[j] = Some(af.solve(&rows[j]).ok()?.0);
            }
        }
        let r = set.len();
        let y = |q: usize| ys[set[q]].as_deref().unwrap_or(&[]);
        // ½ S λ = h − C x₀ with S = C A⁻¹ Cᵀ
        let smat = nalgebra::DMatrix::from_fn(r, r, |p, q| 0.5 * dotv(&rows[set[p]], y(q)));
        let sr = nalgebra::DVector::from_fn(r, |p, _| h[set[p]] - dotv(&rows[set[p]], &x0));
        let lam = if r == 0 { nalgebra::DVector::zeros(0) } else { smat.lu().solve(&sr)? };
        let mut x = x0.clone();
        for q in 0..r {
            for (xi, yi) in x.iter_mut().zip(y(q)) {
                *xi += 0.5 * lam[q] * yi;
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let lmax = lam.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        let worst_dual = (0..r).min_by(|&p, &q| lam[p].total_cmp(&lam[q]));
        if let Some(q) = worst_dual.filter(|&q| lam[q] < -1e-10 * lmax) {
            set.remove(q);
            continue;
        }
        let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        let violated = (0..cons.len())
            .filter(|j| !set.contains(j))
            .map(|j| (j, cons[j].slack(&x) / (cmax[j] * xmax).max(f64::MIN_POSITIVE)))
            .filter(|(_, s)| *s < -1e-12)
            .min_by(|p, q| p.1.total_cmp(&q.1));
        if let Some((j, _)) = violated {
            set.push(j);
            continue;
        }
        let mut mu = vec![0.0; cons.len()];
        for (q, &j) in set.iter().enumerate() {
            mu[j] = lam[q].max(0.0);
        }
        // multipliers of the fixed unknowns: what is left of the gradient there
        let ax = a.mul(&x);
        let mut resid: Vec<f64> = (0..n).map(|i| 2.0 * ax[i] - 2.0 * rhs[i]).collect();
        for (c, m) in cons.iter().zip(&mu) {
            for &(i, w) in &c.coeffs {
                resid[i] -= m * w;
            }
        }
        let nu = eq.iter().map(|&(i, _)| resid[i]).collect();
        return Some((x, mu, nu));
    }
    None
}

fn surface_from(space: &SplineSpace, x: &[f64]) -> Result<DevelopableType3> {
    let n = space.dim();
    let u0 = (0..n).map(|i| x[2 * i]).collect();
    let u1 = (0..n).map(|i| x[2 * i + 1]).collect();
    DevelopableType3::try_new(space.clone(), u0, u1)
}

fn plane_deviation(surf: &DevelopableType3, data: &FitData) -> f64 {
    data.planes
        .iter()
        .map(|pd| {
            let (a, b) = surf.ders(pd.t);
            let d = pd.metric.distance2([a[0], b[0], pd.t], [pd.plane[0], pd.plane[1], pd.t]);
            (d / pd.metric.mass().max(1e-300)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// A constrained fit for one sign: the QP at the unconstrained fit's parameters, then
/// the requested passes of parameter correction, each followed by a new QP.
struct SignedFit {
    surface: DevelopableType3,
    objective: f64,
    points: Vec<PointDatum>,
    passes: usize,
}

#[allow(clippy::too_many_arguments)]
fn fit_signed(
    data: &FitData,
    start_points: &[PointDatum],
    space: &SplineSpace,
    opts: &FitOptions,
    lambda: f64,
    intervals: &[Option<(f64, f64)>],
    sign: Sign,
    margin: f64,
) -> Result<Option<SignedFit>> {
    let cons = cone_constraints(space, intervals, sign, margin)?;
    let mut work = data.clone();
    work.points = start_points.to_vec();
    let solve = |work: &FitData| -> Result<Option<DevelopableType3>> {
        let ne = assemble(work, space, opts)?;
        let mut a = ne.a;
        if lambda > 0.0 {
            add_smoothing(&mut a, space, lambda);
        }
        match solve_cone_qp_with(&a, &ne.rhs, &cons, &opts.fixed_in(space), opts.through_origin)? {
            None => Ok(None),
            Some(sol) => {
                let surf = surface_from(space, &sol.x)?;
                // the margin keeps the solution strictly inside the open cones
                let pts = second_derivative_points(&surf)?;
                let (cone, m, _) = cone_membership(&pts, intervals);
                if cone != Some(sign) {
                    return Err(Error::Singular(format!("the QP solution in {} leaves the cone (margin {m:.3e}, required {margin:.3e})", sign.name())));
                }
                Ok(Some(surf))
            }
        }
    };
    let Some(mut surf) = solve(&work)? else { return Ok(None) };
    let mut passes = 0;
    let (lo, hi) = space.domain();
    for _ in 0..opts.correction_passes {
        let mut moved = 0.0f64;
        for p in work.points.iter_mut() {
            let (t, _) = foot_point(&surf, &p.p, p.t);
            let t = t.clamp(lo, hi);
            moved = moved.max((t - p.t).abs());
            p.t = t;
        }
        let Some(s) = solve(&work)? else { break };
        surf = s;
        passes += 1;
        if moved <= 1e-10 * (hi - lo) {
            break;
        }
    }
    let obj = objective(&surf, &work, opts.sin2_weights, lambda);
    Ok(Some(SignedFit { surface: surf, objective: obj, points: work.points, passes }))
}

/// Fits a type-(3) developable (F1/F3, as [`super::fit_type3`]) whose curve of regression
/// avoids the region (paper §4.4).
///
/// 1. The unconstrained fit is computed and checked. If it is already clear (all
///    control points of `(u₀'', u₁'')` in one component `K±`, Lemma 6, or no sampled
///    regression point in the region, Lemma 5 / eq. 14) it is returned unchanged,
///    bit for bit, with [`Verdict::ControlPoints`] or [`Verdict::Sampled`].
/// 2. Otherwise the objective is minimised subject to "every control point in `K⁺`"
///    and then "every control point in `K⁻`" ([`cone_constraints`], margin
///    `margin_rel` times the size of the unconstrained second-derivative control
///    points), at the unconstrained fit's parameters, with the same smoothing weight
///    and fixed control planes as equalities; then `opts.correction_passes` passes of
///    parameter correction, each with a new QP. The better of the two is returned
///    with [`Verdict::Constrained`], the two objectives and their difference.
///
/// The two components are the paper's two global choices. Where `u''` is
/// discontinuous (k = 2, or interior knots of multiplicity ≥ k − 1) a different
/// choice on each piece would also be admissible; those mixtures are not searched.
///
/// # Errors
/// Any error of [`super::fit_type3`] or [`Region::intervals`]; [`Error::Geometry`] (message
/// starting "infeasible") when neither component admits a fit, which happens when
/// fixed control planes pin a control point of `(u₀'', u₁'')` in the forbidden wedge
/// (or pin two in different components); [`Error::Singular`] when the QP solver fails.
pub fn fit_type3_clear(data: &FitData, opts: &FitOptions, ropts: &RegressionOptions) -> Result<(FitReport, RegressionCheck)> {
    let space = choose_space(data, opts)?;
    fit_type3_clear_in(data, &space, opts, ropts)
}

/// As [`fit_type3_clear`] in a given spline space (the unconstrained fit is
/// [`fit_type3_in`]).
///
/// # Errors
/// As [`fit_type3_clear`].
pub fn fit_type3_clear_in(data: &FitData, space: &SplineSpace, opts: &FitOptions, ropts: &RegressionOptions) -> Result<(FitReport, RegressionCheck)> {
    if !(ropts.margin_rel.is_finite() && ropts.margin_rel >= 0.0) {
        return Err(Error::NonFinite(format!("regression margin {}", ropts.margin_rel)));
    }
    let report = fit_type3_in(data, space, opts)?;
    let space = report.surface.space().clone();
    let intervals = ropts.region.intervals(&space, &report.points)?;
    let mut check = check_intervals(&report.surface, &intervals, ropts.samples_per_span)?;
    check.objective_unconstrained = report.objective;
    check.objective_constrained = report.objective;
    if opts.through_origin && check.cone.is_none() && check.verdict == Verdict::Sampled {
        // a cone (u₀ ≡ 0): its point of regression −u₀''/u₁'' is the apex wherever
        // u₁'' ≠ 0, and sampling never finds it in a slab off the apex; where u₁''
        // changes sign its sections have a cusp and the development folds. So its
        // control points must keep one sign: one component K±
        check.verdict = Verdict::Meets;
        check.note = format!("a cone whose u1'' changes sign: {}", check.note);
    }
    if check.verdict != Verdict::Meets {
        check.note = format!("unconstrained fit returned unchanged: {}", check.note);
        return Ok((report, check));
    }
    // margin scale: the size of x₀ + s x₁ at the unconstrained control points
    let pts = second_derivative_points(&report.surface)?;
    let mut sigma = pts.iter().zip(&intervals).filter_map(|(p, iv)| iv.map(|(a, b)| p[0].abs() + a.abs().max(b.abs()) * p[1].abs())).fold(0.0f64, f64::max);
    if !(sigma > 0.0) {
        // a pencil of planes: fall back to the coefficient size over the squared parameter range
        let (lo, hi) = space.domain();
        let r = intervals.iter().flatten().fold(0.0f64, |m, iv| m.max(iv.0.abs()).max(iv.1.abs()));
        let c0 = report.surface.u0().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let c1 = report.surface.u1().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        sigma = (c0 + r * c1) / (hi - lo).powi(2);
        if !(sigma > 0.0 && sigma.is_finite()) {
            sigma = 1.0;
        }
    }
    let margin = ropts.margin_rel * sigma;
    let lambda = report.smoothing_used;
    let mut best: Option<(Sign, SignedFit)> = None;
    for sign in Sign::both() {
        if let Some(f) = fit_signed(data, &report.points, &space, opts, lambda, &intervals, sign, margin)? {
            if best.as_ref().is_none_or(|(_, b)| f.objective < b.objective) {
                best = Some((sign, f));
            }
        }
    }
    let Some((sign, fit)) = best else {
        let constrained = intervals.iter().flatten().count();
        let (lo, hi) = intervals.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), iv| (a.min(iv.0), b.max(iv.1)));
        return Err(Error::RegressionInfeasible { lo, hi, control_planes: space.dim(), fixed: opts.fixed_in(&space).len(), constrained, margin });
    };
    let mut out_check = check_intervals(&fit.surface, &intervals, ropts.samples_per_span)?;
    let deviation = point_deviations(&fit.surface, &fit.points);
    let plane_dev = plane_deviation(&fit.surface, data);
    out_check.verdict = Verdict::Constrained;
    out_check.constrained = true;
    out_check.margin = margin;
    out_check.objective_unconstrained = report.objective;
    out_check.objective_constrained = fit.objective;
    out_check.cost = fit.objective - report.objective;
    out_check.note = format!(
        "constrained to {} (Lemma 6): objective {:.6e} -> {:.6e} (cost {:.3e}); {}",
        sign.name(),
        report.objective,
        fit.objective,
        out_check.cost,
        if out_check.meets_region { "sampling still finds regression points in the region" } else { "no sampled regression point in the region" }
    );
    let rep = FitReport {
        surface: fit.surface,
        objective: fit.objective,
        deviation,
        plane_deviation: plane_dev,
        smoothing_used: lambda,
        passes: report.passes + fit.passes,
        points: fit.points,
    };
    Ok((rep, out_check))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::PlaneMetric;

    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_surface(k: usize, interior: &[f64], seed: u64) -> DevelopableType3 {
        let sp = SplineSpace::from_interior(k, -0.5, 0.7, interior).unwrap();
        let mut s = seed;
        let n = sp.dim();
        let u0 = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.5 * lcg(&mut s)).collect();
        let u1 = (0..n).map(|i| 0.3 * (i as f64 * 0.4).cos() + 0.5 * lcg(&mut s)).collect();
        DevelopableType3::try_new(sp, u0, u1).unwrap()
    }

    #[test]
    fn map_l_matches_second_derivative_coefficients_and_values() {
        for (k, interior) in
            [(2, vec![-0.2, 0.1, 0.1, 0.4]), (3, vec![-0.3, 0.0, 0.0, 0.5]), (4, vec![-0.1, 0.2, 0.2, 0.2]), (5, vec![0.0, 0.3]), (3, vec![0.1, 0.1, 0.1])]
        {
            let surf = random_surface(k, &interior, k as u64 * 17 + interior.len() as u64);
            let pts = second_derivative_points(&surf).unwrap();
            let (a, b) = surf.second_derivative().unwrap();
            assert_eq!(pts.len(), a.len());
            assert_eq!(pts.len(), second_derivative_dim(surf.space()));
            let scale = pts.iter().fold(1.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
            for (j, p) in pts.iter().enumerate() {
                assert!((p[0] - a[j]).abs() <= 1e-12 * scale && (p[1] - b[j]).abs() <= 1e-12 * scale, "k={k} j={j}");
            }
            // the curve of control points reproduces u'' on every span
            let sp = surf.space();
            for i in sp.spans() {
                let (t0, t1) = (sp.knots()[i], sp.knots()[i + 1]);
                for q in 0..5 {
                    let t = t0 + (t1 - t0) * q as f64 / 5.0;
                    let (d0, d1) = surf.ders(t);
                    let val = if k == 2 {
                        pts[i - 2]
                    } else {
                        let d2 = sp.derivative_space().unwrap().derivative_space().unwrap();
                        let (first, nb) = d2.basis_ders(t, 0);
                        nb[0].iter().enumerate().fold([0.0, 0.0], |acc, (jj, w)| [acc[0] + w * pts[first + jj][0], acc[1] + w * pts[first + jj][1]])
                    };
                    assert!((val[0] - d0[2]).abs() <= 1e-10 * scale && (val[1] - d1[2]).abs() <= 1e-10 * scale, "k={k} t={t}");
                }
            }
        }
        let lin = SplineSpace::uniform(1, 4, 0.0, 1.0).unwrap();
        assert!(second_derivative_map(&lin).is_err());
    }

    #[test]
    fn eq14_is_the_double_wedge() {
        let (a, b) = (-0.5, 1.5);
        let (c, r) = ((a + b) / 2.0, (b - a) / 2.0);
        let mut s = 5u64;
        for _ in 0..2000 {
            let x0 = 4.0 * lcg(&mut s) - 2.0;
            let x1 = 4.0 * lcg(&mut s) - 2.0;
            let avoids = (x0 / x1 + c).abs() > r;
            assert_eq!(avoids, !in_forbidden_wedge(x0, x1, a, b));
            let x = -x0 / x1;
            assert_eq!(avoids, !(a..=b).contains(&x));
            // K+ and K- are the two components of the allowed set
            let kp = x0 + a * x1 > 0.0 && x0 + b * x1 > 0.0;
            let km = x0 + a * x1 < 0.0 && x0 + b * x1 < 0.0;
            assert_eq!(avoids, kp || km);
        }
        assert!(in_forbidden_wedge(0.0, 0.0, a, b));
        assert!(!in_forbidden_wedge(1.0, 0.0, a, b), "u1'' = 0: regression point at infinity");
    }

    #[test]
    fn data_intervals_cover_the_data_over_each_support() {
        let sp = SplineSpace::from_interior(3, 0.0, 1.0, &[0.25, 0.5, 0.5, 0.75]).unwrap();
        let mut s = 3u64;
        let pts: Vec<PointDatum> = (0..300)
            .map(|i| {
                let t = if i % 50 == 0 { 0.5 } else { lcg(&mut s) };
                PointDatum { p: [2.0 * t + lcg(&mut s), 0.0, 0.0], t, w_plane: 1.0, w_generator: 0.0 }
            })
            .collect();
        let iv = data_intervals(&pts, &sp, 0.0);
        assert_eq!(iv.len(), sp.dim() - 2);
        assert!(second_derivative_support(&sp, iv.len()).is_none());
        for (j, v) in iv.iter().enumerate() {
            let (lo, hi) = second_derivative_support(&sp, j).unwrap();
            let inside: Vec<f64> = pts.iter().filter(|p| p.t >= lo && p.t <= hi).map(|p| p.p[0]).collect();
            match v {
                None => assert!(inside.is_empty() || hi <= lo),
                Some((a, b)) => {
                    let mn = inside.iter().copied().fold(f64::INFINITY, f64::min);
                    let mx = inside.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    assert_eq!((*a, *b), (mn, mx), "j={j}");
                }
            }
        }
        // the region at t contains the data of t's span
        for p in &pts {
            let (a, b) = region_at(&sp, &iv, p.t).unwrap();
            assert!(p.p[0] >= a && p.p[0] <= b);
        }
        let padded = data_intervals(&pts, &sp, 0.1);
        let (e0, e1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.p[0]), b.max(p.p[0])));
        let pad = 0.1 * (e1 - e0);
        for (u, v) in iv.iter().zip(&padded) {
            let (u, v) = (u.unwrap(), v.unwrap());
            assert!((v.0 - (u.0 - pad)).abs() < 1e-12 && (v.1 - (u.1 + pad)).abs() < 1e-12);
        }
    }

    #[test]
    fn small_qp_matches_closed_form() {
        // min (x0 − 1)² + (x1 − 2)² s.t. x0 + x1 ≥ 4 (and x1 fixed = 2.5 in the second case)
        let mut a = BandedSym::zeros(2, 1);
        a.add(0, 0, 1.0);
        a.add(1, 1, 1.0);
        let rhs = [1.0, 2.0];
        let con = ConeConstraint { control_point: 0, x: 0.0, coeffs: vec![(0, 1.0), (1, 1.0)], rhs: 4.0 };
        let sol = solve_cone_qp(&a, &rhs, std::slice::from_ref(&con), &[]).unwrap().unwrap();
        assert!((sol.x[0] - 1.5).abs() < 1e-9 && (sol.x[1] - 2.5).abs() < 1e-9, "{:?}", sol.x);
        // gradient 2(x − b) = μ (1, 1): μ = 1
        assert!((sol.multipliers[0] - 1.0).abs() < 1e-8, "{:?}", sol.multipliers);
        // fixed control plane 0 (both unknowns): x = (3, 0.5) violates nothing? 3.5 < 4: infeasible
        let none = solve_cone_qp(&a, &rhs, std::slice::from_ref(&con), &[(0, [3.0, 0.5])]).unwrap();
        assert!(none.is_none());
        let fixed = solve_cone_qp(&a, &rhs, std::slice::from_ref(&con), &[(0, [3.0, 1.5])]).unwrap().unwrap();
        assert!((fixed.x[0] - 3.0).abs() < 1e-10 && (fixed.x[1] - 1.5).abs() < 1e-10);
        assert!(fixed.multipliers[0].abs() < 1e-8);
        // ν = gradient at the fixed point: 2(x − b) = (4, −1)
        assert!((fixed.eq_multipliers[0] - 4.0).abs() < 1e-7 && (fixed.eq_multipliers[1] + 1.0).abs() < 1e-7);
        assert!(sol.polished && fixed.polished);
        // no constraints at all: the normal equations
        let free = solve_cone_qp(&a, &rhs, &[], &[]).unwrap().unwrap();
        assert_eq!(free.x, vec![1.0, 2.0]);
        assert!((free.value + 5.0).abs() < 1e-14);
    }

    /// k = 2: u'' is piecewise constant, so sampling decides exactly; the constrained
    /// fit of data from a surface whose edge crosses the slab ends up in one cone.
    #[test]
    fn quadratic_fit_is_pushed_out_of_the_slab() {
        let sp = SplineSpace::uniform(2, 8, 0.0, 1.0).unwrap();
        let g = sp.greville();
        // a cone with apex x = 0.5 bent into a tangent surface: regression x moves across [0.3, 0.7]
        let u1: Vec<f64> = g.iter().map(|t| 0.8 * t * t).collect();
        let u0: Vec<f64> = g.iter().zip(&u1).map(|(t, u)| -(0.2 + 0.6 * t) * u + 0.1 * t).collect();
        let truth = DevelopableType3::try_new(sp.clone(), u0, u1).unwrap();
        let mut data = FitData::default();
        let mut s = 11u64;
        for i in 0..200 {
            let t = (i as f64 + 0.5) / 200.0;
            let (a, b) = truth.ders(t);
            let x0 = lcg(&mut s) - 0.5;
            let pts = [[x0, 0.0], [x0 + 1.0, 0.2], [x0 + 0.4, 1.0]];
            data.planes.push(crate::fit::PlaneDatum { t, plane: [a[0], b[0]], metric: PlaneMetric::point_masses(&pts, None), weight: 1.0 });
        }
        let opts = FitOptions::default().with_degree(2).with_control_planes(8).with_t_range(0.0, 1.0);
        let ropts = RegressionOptions::slab(0.3, 0.7);
        let (rep, check) = fit_type3_clear(&data, &opts, &ropts).unwrap();
        assert_eq!(check.verdict, Verdict::Constrained, "{}", check.note);
        assert!(check.cone.is_some() && !check.meets_region);
        assert!(check.cost > 0.0 && check.objective_constrained > check.objective_unconstrained);
        // exact for k = 2: every span's constant (u0'', u1'') avoids the wedge
        for p in second_derivative_points(&rep.surface).unwrap() {
            assert!(!in_forbidden_wedge(p[0], p[1], 0.3, 0.7));
        }
    }

    #[test]
    fn bad_regions_are_rejected() {
        let sp = SplineSpace::uniform(3, 6, 0.0, 1.0).unwrap();
        assert!(matches!(Region::Slab { a: 0.0, b: f64::NAN }.intervals(&sp, &[]), Err(Error::NonFinite(_))));
        assert!(matches!(Region::PerControlPoint(vec![Some((0.0, 1.0)); 3]).intervals(&sp, &[]), Err(Error::DimensionMismatch { expected: 4, got: 3, .. })));
        let iv = Region::Slab { a: 2.0, b: 1.0 }.intervals(&sp, &[]).unwrap();
        assert!(iv.iter().all(|v| *v == Some((1.0, 2.0))));
        let surf = random_surface(3, &[0.0], 1);
        assert!(check_region(&surf, &Region::DataBand { pad_rel: 0.0 }, 8).is_err());
    }
}
