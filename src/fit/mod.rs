//! Fitting developable surfaces in the dual form (paper §4.2–4.3, MATH.md §4).
//!
//! Every fit here minimises a quadratic form in the control coefficients of
//! `u₀, u₁` (type 3), so its minimiser solves a linear system whose matrix is
//! block-banded with band k + 1 ([`banded`]). Cost is linear in the number of data
//! items plus O(n k²) for the solve.
//!
//! - F1 (eq. 9): given planes `Vᵢ` with measures μᵢ: `Σ d_μᵢ(Vᵢ, U(vᵢ))²`.
//! - F2 (eq. 10): a given developable `V(t)`: `∫ d_μ(t)(V(t), U(t))² dt` ([`f2`]).
//! - F3 (eq. 13): F1 plus generator terms `λᵢ δ_I(gᵢ, g(vᵢ))²` (eq. 11) and data
//!   points with the plane residual and the point-to-generator residual (eq. 12).
//!
//! All surfaces produced are developable by construction; the fits only decide how
//! well they follow the data, and [`FitReport`] says how well, in model units.
pub mod banded;
pub mod f2;
mod points;
pub mod regression;
pub mod type2;

use crate::bspline::SplineSpace;
use crate::dual::DevelopableType3;
use crate::error::{Error, Result};
use crate::metric::PlaneMetric;
use banded::BandedSym;

/// A given tangent plane `z = v₀ + v₁x + t·y` with its measure (the F1 data item).
///
/// For type (3) the parameter of a plane is its own y-slope `t`, so no parameter
/// search is needed (MATH.md §4).
#[derive(Clone, Copy, Debug)]
pub struct PlaneDatum {
    /// y-slope, which is the parameter
    pub t: f64,
    /// `(v₀, v₁)`
    pub plane: [f64; 2],
    /// the measure μᵢ (only its `(1, x)` block is used)
    pub metric: PlaneMetric,
    /// weight (multiplies the measure)
    pub weight: f64,
}

/// A given ruling, projected to `z = 0` as `h₀ + h₁x + y = 0`, at parameter `t`,
/// with the 2×2 moment matrix of its x-interval or point masses (eq. 11).
#[derive(Clone, Copy, Debug)]
pub struct GeneratorDatum {
    /// parameter
    pub t: f64,
    /// `(h₀, h₁)`
    pub line: [f64; 2],
    /// `∫ (1, x)ᵀ(1, x) dx` over the interval, see [`crate::metric::interval_moments`]
    pub moments: [[f64; 2]; 2],
    /// weight λᵢ
    pub weight: f64,
}

/// A data point `P` with its parameter `t` (eq. 12): the plane residual
/// `p₃ − u₀(t) − u₁(t)p₁ − t p₂` and the point-to-generator residual
/// `u₀'(t) + u₁'(t)p₁ + p₂`, each with its weight.
#[derive(Clone, Copy, Debug)]
pub struct PointDatum {
    /// the point (local frame)
    pub p: [f64; 3],
    /// its parameter (the y-slope of its tangent plane), updated by parameter correction
    pub t: f64,
    /// weight of the plane residual
    pub w_plane: f64,
    /// weight of the generator residual
    pub w_generator: f64,
}

/// Data for a type-(3) fit; any of the three kinds may be empty.
#[derive(Clone, Debug, Default)]
pub struct FitData {
    /// F1 plane terms
    pub planes: Vec<PlaneDatum>,
    /// eq. (11) generator terms
    pub generators: Vec<GeneratorDatum>,
    /// eq. (12) point terms
    pub points: Vec<PointDatum>,
}

/// Where to put interior knots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KnotPlacement {
    /// uniformly over the parameter range
    Uniform,
    /// at quantiles of the data parameters (equal data count per span)
    DataDensity,
    /// uniformly in the normal angle `atan t` (the slope t grows like tan of the
    /// angle the normals turn; uniform t wastes knots at steep ends)
    UniformAngle,
}

/// Regularisation by `∫ (u₀''² + u₁''²) dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothing {
    /// none: exact data are reproduced exactly, sparse data may be singular
    Off,
    /// none when the data determine the fit; otherwise a small weight (1e-8 of the
    /// data term's scale), reported in [`FitReport::smoothing_used`]
    Auto,
    /// this weight relative to the data term's scale
    Relative(f64),
}

/// Options of a type-(3) fit. `Default` is degree 3, 8 control planes, uniform knots.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// spline degree k (≥ 2)
    pub degree: usize,
    /// number of control planes n + 1
    pub control_planes: usize,
    /// knot placement
    pub knots: KnotPlacement,
    /// parameter range; `None` takes the data's range
    pub t_range: Option<(f64, f64)>,
    /// smoothing term
    pub smoothing: Smoothing,
    /// multiply each plane's weight by `sin² γᵢ = 1/(1 + v₁² + t²)` (vertical to normal distances)
    pub sin2_weights: bool,
    /// control coefficients held fixed: `(index, (u₀ᵢ, u₁ᵢ))` (joins with G0/G1 continuity)
    pub fixed: Vec<(usize, [f64; 2])>,
    /// a plane and a ruling prescribed at an end of the domain (a join to a neighbour
    /// along its boundary ruling), turned into fixed end coefficients for each space
    /// by [`EndCondition::fixed_in`]
    pub ends: Vec<EndCondition>,
    /// passes of parameter correction for point data (replace each t by its foot parameter)
    pub correction_passes: usize,
    /// every plane through the origin: a cone with its apex there. A plane
    /// `z = u₀ + u₁x + ty` holds the origin iff `u₀ = 0`, and `u₀(t) = Σ u₀ᵢ Nᵢ(t)`
    /// vanishes for every `t` iff every `u₀ᵢ` does, so all `u₀ᵢ` are fixed at 0. The
    /// point of regression `x = −u₀''/u₁''` (§2) is then the origin for every `t`:
    /// the apex, where a fan of rulings meets (a square-to-round transition's
    /// corner). Put the apex at the frame's origin first.
    pub through_origin: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            degree: 3,
            control_planes: 8,
            knots: KnotPlacement::Uniform,
            t_range: None,
            smoothing: Smoothing::Auto,
            sin2_weights: false,
            fixed: Vec::new(),
            ends: Vec::new(),
            correction_passes: 0,
            through_origin: false,
        }
    }
}

/// A plane and a ruling prescribed at one end of the domain: `U(t_e) = (u₀, u₁, t_e, −1)`
/// and `U'(t_e) = (u₀', u₁', 1, 0)`, so that the surface ends on the ruling
/// `U(t_e) ∩ U'(t_e)` (eq. 4) of a neighbour. With clamped knots `U(t_e)` is the end
/// control plane and `U'(t_e) = k/(τ_{k+1} − τ_1) (U₁ − U₀)` at the start
/// (`k/(τ_{n+k} − τ_n) (U_n − U_{n−1})` at the end), so both conditions fix the two
/// end control planes (G1 join, §4.2).
///
/// Without the derivative only the end plane is fixed: the surface ends tangent to
/// the plane along a ruling the fit chooses (a bend meeting a flat flange: where it
/// touches the flange is the data's to say, not the flange's outline's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndCondition {
    /// at the end of the domain (else at its start); the domain must end at the plane's `t`
    pub at_end: bool,
    /// `(u₀, u₁)` of the end plane
    pub plane: [f64; 2],
    /// `(u₀', u₁')` of the derivative plane; `None` leaves the end ruling free
    pub derivative: Option<[f64; 2]>,
}

impl EndCondition {
    /// The fixed coefficients `(index, (u₀ᵢ, u₁ᵢ))` this condition asks for in `space`:
    /// the end control plane, and its neighbour when the derivative is given.
    pub fn fixed_in(&self, space: &SplineSpace) -> Vec<(usize, [f64; 2])> {
        let k = space.degree();
        let n = space.dim();
        let tau = space.knots();
        let mut out = Vec::with_capacity(2);
        if self.at_end {
            out.push((n - 1, self.plane));
            if let Some(d) = self.derivative {
                let h = (tau[n + k - 1] - tau[n - 1]) / k as f64;
                out.push((n - 2, [self.plane[0] - h * d[0], self.plane[1] - h * d[1]]));
            }
        } else {
            out.push((0, self.plane));
            if let Some(d) = self.derivative {
                let h = (tau[k + 1] - tau[1]) / k as f64;
                out.push((1, [self.plane[0] + h * d[0], self.plane[1] + h * d[1]]));
            }
        }
        out
    }
}

impl FitOptions {
    /// All fixed coefficients in `space`: [`FitOptions::fixed`] and those of the end conditions.
    pub fn fixed_in(&self, space: &SplineSpace) -> Vec<(usize, [f64; 2])> {
        let mut f = self.fixed.clone();
        for e in &self.ends {
            f.extend(e.fixed_in(space));
        }
        f
    }

    /// Sets the degree.
    pub fn with_degree(mut self, k: usize) -> Self {
        self.degree = k;
        self
    }
    /// Sets the number of control planes.
    pub fn with_control_planes(mut self, n: usize) -> Self {
        self.control_planes = n;
        self
    }
    /// Sets the smoothing mode.
    pub fn with_smoothing(mut self, s: Smoothing) -> Self {
        self.smoothing = s;
        self
    }
    /// Sets the parameter range.
    pub fn with_t_range(mut self, lo: f64, hi: f64) -> Self {
        self.t_range = Some((lo, hi));
        self
    }
    /// Sets the number of parameter-correction passes.
    pub fn with_correction_passes(mut self, n: usize) -> Self {
        self.correction_passes = n;
        self
    }
}

/// Euclidean deviations of data points from a surface (model units).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct DeviationStats {
    /// largest point-to-surface distance
    pub max: f64,
    /// root mean square distance
    pub rms: f64,
    /// index of the worst point
    pub worst: usize,
    /// number of points measured
    pub count: usize,
}

impl DeviationStats {
    /// The statistics of the distances `d` (in order: the first of equal maxima is
    /// the worst; no distances give zeros).
    pub fn of_distances(d: &[f64]) -> Self {
        let mut st = DeviationStats { count: d.len(), ..Default::default() };
        let mut ss = 0.0;
        for (i, &x) in d.iter().enumerate() {
            ss += x * x;
            if x > st.max {
                (st.max, st.worst) = (x, i);
            }
        }
        if !d.is_empty() {
            st.rms = (ss / d.len() as f64).sqrt();
        }
        st
    }
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct FitReport {
    /// the fitted surface (local frame)
    pub surface: DevelopableType3,
    /// value of the objective (F1/F3 with weights) at the solution
    pub objective: f64,
    /// point-to-surface distances of the point data (zero count when there are none)
    pub deviation: DeviationStats,
    /// largest tangent-plane distance d_μ over the plane data, per unit mass
    pub plane_deviation: f64,
    /// smoothing weight actually used (absolute)
    pub smoothing_used: f64,
    /// parameter-correction passes run
    pub passes: usize,
    /// the point data with their final parameters
    pub points: Vec<PointDatum>,
}

/// Builds the spline space for the options and data.
///
/// # Errors
/// [`Error::InvalidSpace`], [`Error::NonFinite`], or [`Error::Geometry`] for no data.
pub fn choose_space(data: &FitData, opts: &FitOptions) -> Result<SplineSpace> {
    let ts: Vec<f64> = data.planes.iter().map(|p| p.t).chain(data.generators.iter().map(|g| g.t)).chain(data.points.iter().map(|p| p.t)).collect();
    if ts.iter().any(|t| !t.is_finite()) {
        return Err(Error::NonFinite("data parameters".into()));
    }
    let (lo, hi) = match opts.t_range {
        Some(r) => r,
        None => {
            if ts.is_empty() {
                return Err(Error::Geometry("no data to fit".into()));
            }
            ts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| (a.min(t), b.max(t)))
        }
    };
    if !(hi > lo) {
        return Err(Error::Geometry(format!("parameter range [{lo}, {hi}] is empty: all data have the same slope (a single plane?)")));
    }
    if opts.degree < 2 {
        return Err(Error::InvalidSpace("type-(3) fits need degree at least 2".into()));
    }
    match opts.knots {
        KnotPlacement::Uniform => SplineSpace::uniform(opts.degree, opts.control_planes, lo, hi),
        KnotPlacement::UniformAngle => {
            let interior = opts.control_planes.saturating_sub(opts.degree + 1);
            let (a0, a1) = (lo.atan(), hi.atan());
            let knots: Vec<f64> = (1..=interior).map(|i| (a0 + (a1 - a0) * i as f64 / (interior + 1) as f64).tan()).collect();
            SplineSpace::from_interior(opts.degree, lo, hi, &knots)
        }
        KnotPlacement::DataDensity => {
            let interior = opts.control_planes.saturating_sub(opts.degree + 1);
            let mut sorted: Vec<f64> = ts.into_iter().filter(|t| *t > lo && *t < hi).collect();
            sorted.sort_by(f64::total_cmp);
            if sorted.len() < interior + 1 {
                return SplineSpace::uniform(opts.degree, opts.control_planes, lo, hi);
            }
            let mut knots: Vec<f64> = (1..=interior).map(|i| sorted[i * sorted.len() / (interior + 1)]).collect();
            // keep knots simple and apart: blend with uniform positions
            for (i, k) in knots.iter_mut().enumerate() {
                let u = lo + (hi - lo) * (i + 1) as f64 / (interior + 1) as f64;
                *k = 0.8 * *k + 0.2 * u;
            }
            SplineSpace::from_interior(opts.degree, lo, hi, &knots)
        }
    }
}

/// Assembles and solves the normal equations of F3 (F1 when only planes are given)
/// in a fixed space. Unknowns interleaved: `x[2i] = u₀ᵢ`, `x[2i+1] = u₁ᵢ`.
/// The normal equations `A x = b` of a fit (data terms only): minimising the
/// objective is minimising `xᵀAx − 2bᵀx + c₀` with interleaved unknowns
/// `x[2i] = u₀ᵢ`, `x[2i+1] = u₁ᵢ`. Exposed for constrained fits (§4.4).
#[derive(Clone, Debug)]
pub struct NormalEquations {
    /// the block-banded matrix A (half-bandwidth 2k + 1)
    pub a: BandedSym,
    /// the right-hand side b
    pub rhs: Vec<f64>,
    /// the constant c₀
    pub c0: f64,
    /// scale of a unit smoothing weight relative to the data term (see [`Smoothing::Relative`])
    pub smooth_scale: f64,
}

/// Assembles the data terms of F3 (F1 with planes only) in `space`.
///
/// # Errors
/// [`Error::NonFinite`], [`Error::ParameterOutOfRange`], [`Error::Geometry`] for data without weight.
pub fn assemble(data: &FitData, space: &SplineSpace, opts: &FitOptions) -> Result<NormalEquations> {
    let n = space.dim();
    let k = space.degree();
    let mut a = BandedSym::zeros(2 * n, 2 * k + 1);
    let mut rhs = vec![0.0; 2 * n];
    let mut c0 = 0.0; // constant term of the objective
                      // plane terms (F1)
    for (i, pd) in data.planes.iter().enumerate() {
        space.check_param(pd.t)?;
        if pd.plane.iter().any(|v| !v.is_finite()) || !pd.weight.is_finite() {
            return Err(Error::NonFinite(format!("plane datum {i}")));
        }
        let mut w = pd.weight;
        if opts.sin2_weights {
            w /= 1.0 + pd.plane[1] * pd.plane[1] + pd.t * pd.t;
        }
        let (first, b) = space.basis_ders2(pd.t, 0);
        c0 += add_moment_term(&mut a, &mut rhs, first, &b[0][..=k], &pd.metric.block_1x(), &pd.plane, w);
    }
    // generator terms (eq. 11): same form on the derivatives
    for (i, gd) in data.generators.iter().enumerate() {
        space.check_param(gd.t)?;
        if gd.line.iter().any(|v| !v.is_finite()) || !gd.weight.is_finite() {
            return Err(Error::NonFinite(format!("generator datum {i}")));
        }
        let (first, b) = space.basis_ders2(gd.t, 1);
        c0 += add_moment_term(&mut a, &mut rhs, first, &b[1][..=k], &gd.moments, &gd.line, gd.weight);
    }
    // point terms (eq. 12): two linear residuals per point
    points::add_points(&mut a, &mut rhs, &mut c0, &data.points, space)?;
    let data_scale = a.max_diag();
    if data_scale == 0.0 {
        return Err(Error::Geometry("the data carry no weight".into()));
    }
    let (t0, t1) = space.domain();
    let smooth_scale = data_scale * (t1 - t0).powi(3) / (n as f64).powi(3);
    Ok(NormalEquations { a, rhs, c0, smooth_scale })
}

/// Adds `w · (v − Σ Nⱼ cⱼ)ᵀ M (v − Σ Nⱼ cⱼ)` to the normal equations, for one datum
/// with basis row `nb` (values for the plane term, eq. 9; derivatives for the
/// generator term, eq. 11) and 2×2 moment matrix `m`; returns its constant part.
fn add_moment_term(a: &mut BandedSym, rhs: &mut [f64], first: usize, nb: &[f64], m: &[[f64; 2]; 2], v: &[f64; 2], w: f64) -> f64 {
    let mv = [m[0][0] * v[0] + m[0][1] * v[1], m[1][0] * v[0] + m[1][1] * v[1]];
    for (jj, nj) in nb.iter().enumerate() {
        let j = first + jj;
        for q in 0..2 {
            rhs[2 * j + q] += w * nj * mv[q];
        }
        for (ll, nl) in nb.iter().enumerate() {
            let l = first + ll;
            for q in 0..2 {
                for r in 0..2 {
                    if 2 * j + q >= 2 * l + r {
                        a.add(2 * j + q, 2 * l + r, w * nj * nl * m[q][r]);
                    }
                }
            }
        }
    }
    w * (v[0] * mv[0] + v[1] * mv[1])
}

/// Adds `λ ∫ (u₀''² + u₁''²) dt` to `a`, by Gauss quadrature exact for the
/// polynomial integrand (degree 2k − 4 per span).
pub fn add_smoothing(a: &mut BandedSym, space: &SplineSpace, lam: f64) {
    let k = space.degree();
    let (xg, wg) = crate::bspline::gauss_legendre(k.max(2));
    for i in space.spans() {
        let (t0, t1) = (space.knots()[i], space.knots()[i + 1]);
        for (x, wq) in xg.iter().zip(&wg) {
            let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x;
            let (first, b) = space.basis_ders2(t, 2);
            let w = lam * wq * 0.5 * (t1 - t0);
            for jj in 0..=k {
                for ll in 0..=jj {
                    let v = w * b[2][jj] * b[2][ll];
                    for q in 0..2 {
                        a.add(2 * (first + jj) + q, 2 * (first + ll) + q, v);
                    }
                }
            }
        }
    }
}

/// The smoothing weight (absolute) that the options ask for; `Auto` starts at zero.
pub fn smoothing_weight(opts: &FitOptions, ne: &NormalEquations) -> f64 {
    match opts.smoothing {
        Smoothing::Relative(r) => r * ne.smooth_scale,
        _ => 0.0,
    }
}

/// Weight used by `Smoothing::Auto` when the data alone do not determine the fit.
pub fn auto_smoothing_weight(ne: &NormalEquations) -> f64 {
    1e-8 * ne.smooth_scale
}

fn solve_in_space(data: &FitData, space: &SplineSpace, opts: &FitOptions) -> Result<(DevelopableType3, f64, f64)> {
    let n = space.dim();
    let ne = assemble(data, space, opts)?;
    let NormalEquations { a, rhs, .. } = ne.clone();
    let add_smoothing = |a: &mut BandedSym, lam: f64| add_smoothing(a, space, lam);
    let mut lambda = smoothing_weight(opts, &ne);
    let solve_with = |lambda: f64| -> Result<(Vec<f64>, f64, BandedSym, Vec<f64>)> {
        let mut aa = a.clone();
        let mut bb = rhs.clone();
        if lambda > 0.0 {
            add_smoothing(&mut aa, lambda);
        }
        let a_obj = aa.clone();
        for &(idx, v) in &opts.fixed_in(space) {
            if idx >= n {
                return Err(Error::DimensionMismatch { what: "fixed control plane index", expected: n, got: idx });
            }
            aa.fix(&mut bb, 2 * idx, v[0]);
            aa.fix(&mut bb, 2 * idx + 1, v[1]);
        }
        if opts.through_origin {
            // (after the end conditions: their planes hold the apex to rounding)
            for i in 0..n {
                aa.fix(&mut bb, 2 * i, 0.0);
            }
        }
        let (x, ratio) = aa.solve(&bb)?;
        Ok((x, ratio, a_obj, bb))
    };
    let (x, a_obj) = match solve_with(lambda) {
        Ok((x, ratio, a_obj, _)) if !(opts.smoothing == Smoothing::Auto && ratio < 1e-13) => (x, a_obj),
        Ok(_) | Err(Error::Singular(_)) if opts.smoothing == Smoothing::Auto => {
            lambda = auto_smoothing_weight(&ne);
            let (x, _, a_obj, _) = solve_with(lambda)?;
            (x, a_obj)
        }
        Err(e) => return Err(e),
        Ok(_) => unreachable!("guard above covers the remaining case"),
    };
    let u0 = (0..n).map(|i| x[2 * i]).collect();
    let u1 = (0..n).map(|i| x[2 * i + 1]).collect();
    let _ = a_obj;
    let surf = DevelopableType3::try_new(space.clone(), u0, u1)?;
    let obj = objective(&surf, data, opts.sin2_weights, lambda);
    Ok((surf, obj, lambda))
}

/// The F3 objective (eq. 13, with the point terms of eq. 12 and the smoothing term)
/// evaluated directly from residuals, so small values are not lost to cancellation.
pub fn objective(surf: &DevelopableType3, data: &FitData, sin2_weights: bool, smoothing: f64) -> f64 {
    let mut f = 0.0;
    for pd in &data.planes {
        let (a, b) = surf.ders2(pd.t);
        let mut w = pd.weight;
        if sin2_weights {
            w /= 1.0 + pd.plane[1] * pd.plane[1] + pd.t * pd.t;
        }
        f += w * pd.metric.distance2([a[0], b[0], 0.0], [pd.plane[0], pd.plane[1], 0.0]);
    }
    for gd in &data.generators {
        let (a, b) = surf.ders2(gd.t);
        let d = [gd.line[0] - a[1], gd.line[1] - b[1]];
        let m = gd.moments;
        f += gd.weight * (d[0] * d[0] * m[0][0] + 2.0 * d[0] * d[1] * m[0][1] + d[1] * d[1] * m[1][1]);
    }
    for pd in &data.points {
        let (a, b) = surf.ders2(pd.t);
        let rp = pd.p[2] - a[0] - b[0] * pd.p[0] - pd.t * pd.p[1];
        let rg = a[1] + b[1] * pd.p[0] + pd.p[1];
        f += pd.w_plane * rp * rp + pd.w_generator * rg * rg;
    }
    if smoothing > 0.0 {
        let sp = surf.space();
        let (xg, wg) = crate::bspline::gauss_legendre(sp.degree().max(2));
        for i in sp.spans() {
            let (t0, t1) = (sp.knots()[i], sp.knots()[i + 1]);
            for (x, wq) in xg.iter().zip(&wg) {
                let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x;
                let (a, b) = surf.ders2(t);
                f += smoothing * wq * 0.5 * (t1 - t0) * (a[2] * a[2] + b[2] * b[2]);
            }
        }
    }
    f
}

/// Fits a type-(3) developable to planes, generators and points (F1/F3), with the
/// requested passes of parameter correction for the points.
///
/// A fit reproduces any surface of its own spline space from exact data:
///
/// ```
/// use torse::bspline::SplineSpace;
/// use torse::fit::{fit_type3, FitData, FitOptions, PointDatum, Smoothing};
/// use torse::DevelopableType3;
/// let space = SplineSpace::uniform(3, 6, -1.0, 1.0)?;
/// let truth = DevelopableType3::try_new(space, vec![0.1, -0.2, 0.3, 0.0, 0.2, -0.1], vec![0.5, 0.7, 0.6, 0.8, 0.5, 0.6])?;
/// // both ends x = ±1 of 40 rulings, at their parameters
/// let points: Vec<PointDatum> = (0..40)
///     .flat_map(|i| {
///         let t = -1.0 + 2.0 * i as f64 / 39.0;
///         [-1.0, 1.0].map(|x| PointDatum { p: truth.point(t, x), t, w_plane: 1.0, w_generator: 1.0 })
///     })
///     .collect();
/// let opts = FitOptions { control_planes: 6, t_range: Some((-1.0, 1.0)), smoothing: Smoothing::Off, ..Default::default() };
/// let fit = fit_type3(&FitData { points, ..Default::default() }, &opts)?;
/// assert!(fit.deviation.max < 1e-9, "{}", fit.deviation.max);
/// assert!((0..6).all(|i| (fit.surface.u1()[i] - truth.u1()[i]).abs() < 1e-9));
/// # Ok::<(), torse::Error>(())
/// ```
///
/// # Errors
/// [`Error::NonFinite`] for NaN data, [`Error::ParameterOutOfRange`] for plane or
/// generator parameters outside `t_range`, [`Error::Singular`] when the data do not
/// determine the surface and smoothing is off, [`Error::InvalidSpace`].
pub fn fit_type3(data: &FitData, opts: &FitOptions) -> Result<FitReport> {
    let space = choose_space(data, opts)?;
    fit_type3_in(data, &space, opts)
}

/// As [`fit_type3`] in a given spline space.
///
/// # Errors
/// As [`fit_type3`].
pub fn fit_type3_in(data: &FitData, space: &SplineSpace, opts: &FitOptions) -> Result<FitReport> {
    if data.planes.is_empty() && !data.points.is_empty() {
        // Lemma 4 on the points themselves: collinear samples carry no surface
        let xy: Vec<[f64; 2]> = data.points.iter().map(|p| [p.p[0], p.p[1]]).collect();
        PlaneMetric::point_masses(&xy, None).check(0).map_err(|e| match e {
            Error::DegenerateRegion { reason, .. } => Error::DegenerateRegion { plane: 0, reason: format!("all {} data points: {reason}", xy.len()) },
            other => other,
        })?;
    }
    let mut work = data.clone();
    let (mut surf, mut obj, mut lam) = solve_in_space(&work, space, opts)?;
    let mut passes = 0;
    for _ in 0..opts.correction_passes {
        let (lo, hi) = space.domain();
        // independent per point: both cores
        use rayon::prelude::*;
        let moved = work
            .points
            .par_iter_mut()
            .with_min_len(1024)
            .map(|p| {
                let (t, _) = foot_point(&surf, &p.p, p.t);
                let t = t.clamp(lo, hi);
                let m = (t - p.t).abs();
                p.t = t;
                m
            })
            .reduce(|| 0.0f64, f64::max);
        let r = solve_in_space(&work, space, opts)?;
        surf = r.0;
        obj = r.1;
        lam = r.2;
        passes += 1;
        // stopping rule: parameters moved less than 1e-10 of the range
        if moved <= 1e-10 * (hi - lo) {
            break;
        }
    }
    let deviation = point_deviations(&surf, &work.points);
    let plane_deviation = data
        .planes
        .iter()
        .map(|pd| {
            let (a, b) = surf.ders2(pd.t);
            let d = pd.metric.distance2([a[0], b[0], pd.t], [pd.plane[0], pd.plane[1], pd.t]);
            (d / pd.metric.mass().max(1e-300)).sqrt()
        })
        .fold(0.0, f64::max);
    Ok(FitReport { surface: surf, objective: obj, deviation, plane_deviation, smoothing_used: lam, passes, points: work.points })
}

/// Foot point of `p` on the (untrimmed) surface: the parameter `t` whose ruling is
/// nearest, found from `F(t) = m(t)·(p − X₀(t)) = 0`, where `m = r × n` is the
/// in-surface direction normal to the ruling (the normal is constant along a
/// ruling, so at the foot `p − X` is normal). Returns `(t, distance)`.
///
/// The distance returned is always the distance to an actual point of the surface
/// (a root's ruling, or the ruling at `t_guess`), so it never underestimates; it is
/// the true distance when the nearest ruling is the root found near `t_guess`.
pub fn foot_point(surf: &DevelopableType3, p: &[f64; 3], t_guess: f64) -> (f64, f64) {
    use crate::dual::{cross3, dot3, norm3, sub3};
    use std::cell::Cell;
    let (lo, hi) = surf.space().domain();
    // (u, u', u'') at t from the surface's span polynomials (a Horner pass, no
    // division): the span of the last call is the hint of the next (Newton iterates
    // stay near each other), and the last evaluation is kept, since the distance at
    // the guess and at the root repeat the residual's evaluation there
    let hint = Cell::new(usize::MAX);
    type Evaluation = (u64, [f64; 3], [f64; 3]); // (bits of t, u₀ ders, u₁ ders)
    let last: Cell<Option<Evaluation>> = Cell::new(None);
    let ders = |t: f64| -> ([f64; 3], [f64; 3]) {
        if let Some((bits, a, b)) = last.get() {
            if bits == t.to_bits() {
                return (a, b);
            }
        }
        let (a, b, span) = surf.ders2_fast(t, hint.get());
        hint.set(span);
        last.set(Some((t.to_bits(), a, b)));
        (a, b)
    };
    // the signed distance of `p` from the ruling's plane through the normal, and its
    // derivative, from one evaluation of (u, u', u''): with the ruling r = (1, −u₁',
    // u₁ − t u₁'), the normal direction ν = (u₁, t, −1), M = r × ν and x₀ the ruling's
    // point at x = p_x, f = M·(p − x₀)/|M|; r' = (0, −u₁'', −t u₁''), ν' = (u₁', 1, 0),
    // x₀' = −(u₀'' + u₁'' p_x)(0, 1, t), so f' = (M'·(p − x₀) − M·x₀')/|M| − f (M·M')/|M|²
    let f_df = |t: f64| -> (f64, f64) {
        let (a, b) = ders(t);
        let r = [1.0, -b[1], b[0] - t * b[1]];
        let nu = [b[0], t, -1.0];
        let m = cross3(r, nu);
        let x0 = [p[0], -(a[1] + b[1] * p[0]), (a[0] - t * a[1]) + (b[0] - t * b[1]) * p[0]];
        let dp = sub3(p, x0);
        let dr = [0.0, -b[2], -t * b[2]];
        let dnu = [b[1], 1.0, 0.0];
        let (m1, m2) = (cross3(dr, nu), cross3(r, dnu));
        let dm = [m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2]];
        let w = a[2] + b[2] * p[0];
        let dx0 = [0.0, -w, -t * w];
        let ml = norm3(m);
        let f = dot3(m, dp) / ml;
        let df = (dot3(dm, dp) - dot3(m, dx0)) / ml - f * dot3(m, dm) / (ml * ml);
        (f, df)
    };
    let dist = |t: f64| -> f64 {
        let (a, b) = ders(t);
        ruling_distance(p, t, &a, &b)
    };
    let pn = norm3(p);
    let newton = |t0: f64| -> Option<f64> {
        let mut t = t0.clamp(lo, hi);
        let (mut ft, mut dt) = f_df(t);
        for _ in 0..40 {
            if ft.abs() <= 1e-13 * (1.0 + pn) {
                return Some(t);
            }
            if !(dt.abs() > 0.0) || !dt.is_finite() {
                return None;
            }
            let mut step = -ft / dt;
            let mut tn = (t + step).clamp(lo, hi);
            let (mut fnew, mut dnew) = f_df(tn);
            let mut tries = 0;
            while fnew.abs() > ft.abs() && tries < 30 {
                step *= 0.5;
                tn = (t + step).clamp(lo, hi);
                (fnew, dnew) = f_df(tn);
                tries += 1;
            }
            if fnew.abs() > ft.abs() {
                return None;
            }
            let done = (tn - t).abs() <= 1e-15 * (hi - lo);
            t = tn;
            (ft, dt) = (fnew, dnew);
            if done {
                break;
            }
        }
        (ft.abs() <= 1e-9 * (1.0 + pn)).then_some(t)
    };
    let g = t_guess.clamp(lo, hi);
    // the ruling at the guess bounds the distance from above
    let best = (g, dist(g));
    let span = hi - lo;
    // Newton from the guess; only when it fails, from a few starts around it
    for start in [g, g - 0.01 * span, g + 0.01 * span, g - 0.05 * span, g + 0.05 * span] {
        if let Some(t) = newton(start) {
            let d = dist(t);
            if d <= best.1 {
                return (t, d);
            }
        }
    }
    best
}

/// Distance from `p` to the ruling line at `t` (x unbounded), given `(u₀, u₀', u₀'')` in `a` and the
/// same of `u₁` in `b`.
#[inline]
fn ruling_distance(p: &[f64; 3], t: f64, a: &[f64; 3], b: &[f64; 3]) -> f64 {
    use crate::dual::{cross3, norm3, sub3};
    let r = [1.0, -b[1], b[0] - t * b[1]];
    let x0 = [0.0, -a[1], a[0] - t * a[1]];
    norm3(cross3(sub3(p, x0), r)) / norm3(r)
}

/// Foot point by a scan of the whole domain (`n` rulings) followed by Newton from the
/// nearest: for points whose own `t` is a poor guess (a sample past an inflection,
/// or a fit far from the data), where the local search of [`foot_point`] can settle
/// on a distant ruling.
pub fn foot_point_global(surf: &DevelopableType3, p: &[f64; 3], n: usize) -> (f64, f64) {
    foot_point_scanned(surf, p, &RulingScan::new(surf, n))
}

/// The `n + 1` rulings `t = lo + (hi − lo)·i/n` of [`foot_point_global`]'s scan with
/// `(u, u', u'')` at each: the same for every point, so a batch of points
/// ([`point_deviations`]) evaluates the surface there once, not once per point.
struct RulingScan {
    rulings: Vec<(f64, [f64; 3], [f64; 3])>,
}

impl RulingScan {
    fn new(surf: &DevelopableType3, n: usize) -> Self {
        let (lo, hi) = surf.space().domain();
        let n = n.max(2);
        let mut hint = usize::MAX;
        let rulings = (0..=n)
            .map(|i| {
                let t = lo + (hi - lo) * i as f64 / n as f64;
                // increasing t: the previous span is the hint
                let (a, b, span) = surf.ders2_near(t, hint);
                hint = span;
                (t, a, b)
            })
            .collect();
        Self { rulings }
    }
}

/// [`foot_point_global`] on a precomputed scan.
fn foot_point_scanned(surf: &DevelopableType3, p: &[f64; 3], scan: &RulingScan) -> (f64, f64) {
    let (mut bt, mut bd) = (surf.space().domain().0, f64::INFINITY);
    for (t, a, b) in &scan.rulings {
        let d = ruling_distance(p, *t, a, b);
        if d < bd {
            (bt, bd) = (*t, d);
        }
    }
    let (t, d) = foot_point(surf, p, bt);
    if d <= bd {
        (t, d)
    } else {
        (bt, bd)
    }
}

/// Point-to-surface distances of the points (their `t` is the starting guess). The
/// points farthest by the local search are measured again with a global scan
/// ([`foot_point_global`]), so a poor guess does not inflate the maximum.
pub fn point_deviations(surf: &DevelopableType3, points: &[PointDatum]) -> DeviationStats {
    // the foot points in parallel, the statistics in order (same sums as serially)
    use rayon::prelude::*;
    let mut dist: Vec<f64> = points.par_iter().with_min_len(1024).map(|p| foot_point(surf, &p.p, p.t).1).collect();
    let local_max = dist.iter().copied().fold(0.0, f64::max);
    let scan = RulingScan::new(surf, 64);
    dist.par_iter_mut().with_min_len(1024).zip(points.par_iter()).for_each(|(d, p)| {
        if *d > 0.25 * local_max && *d > 0.0 {
            *d = d.min(foot_point_scanned(surf, &p.p, &scan).1);
        }
    });
    DeviationStats::of_distances(&dist)
}

/// Options of the adaptive fit: refine until the Euclidean tolerance is met.
#[derive(Clone, Debug)]
pub struct AdaptiveOptions {
    /// the base options (degree, weights, ...); `control_planes` is the start count
    pub base: FitOptions,
    /// required max point-to-surface distance (model units)
    pub tolerance: f64,
    /// give up beyond this many control planes
    pub max_control_planes: usize,
}

/// Fits with doubling numbers of knot spans until the max point deviation is within
/// `tolerance`.
///
/// # Errors
/// [`Error::NotDevelopable`] when the tolerance is not met at `max_control_planes`
/// (carrying the best deviation reached), or any error of [`fit_type3`].
pub fn fit_type3_adaptive(data: &FitData, opts: &AdaptiveOptions) -> Result<FitReport> {
    let mut o = opts.base.clone();
    let mut best: Option<FitReport> = None;
    loop {
        let r = fit_type3(data, &o)?;
        let dev = r.deviation.max;
        if dev <= opts.tolerance {
            return Ok(r);
        }
        if best.as_ref().is_none_or(|b| dev < b.deviation.max) {
            best = Some(r);
        }
        let spans = o.control_planes - o.degree;
        let next = o.degree + 2 * spans;
        if next > opts.max_control_planes || next > data.points.len().max(data.planes.len()) {
            let b = best.ok_or_else(|| Error::Geometry("no fit".into()))?;
            return Err(Error::NotDevelopable {
                tolerance: opts.tolerance,
                deviation: b.deviation.max,
                location: format!("data point {} with {} control planes", b.deviation.worst, b.surface.space().dim()),
                unit: String::new(),
            });
        }
        o.control_planes = next;
    }
}

#[cfg(test)]
mod tests;
