//! Type (3): `U(t) = (u₀(t), u₁(t), t, −1)` (paper §3, MATH.md §2).
//!
//! The tangent plane at `t` is `z = u₀(t) + u₁(t)x + t·y`: the parameter *is* the
//! y-slope of the tangent plane. The class has closed forms for everything the
//! pipeline needs, and its sections with planes `x = c` are polynomial B-splines
//! (Lemma 2), which gives the exact tensor-product patch of Corollary 3.
use super::nurbs::classify_samples;
use super::{DevelopableNurbs, Line, Plane, PlaneCurve, ProjectivePoint, SurfaceClass};
use crate::bspline::{BezierPiece, SplineSpace};
use crate::error::{Error, Result};
use crate::patch::RuledPatch;

/// A developable surface of type (3) in its local frame: the y-slope of the tangent
/// plane is the parameter, `u₀, u₁` are B-splines on one space.
#[derive(Clone)]
pub struct DevelopableType3 {
    space: SplineSpace,
    u0: Vec<f64>,
    u1: Vec<f64>,
    /// the span polynomials of the foot-point search, built on first use (a function
    /// of the fields above, which never change after construction)
    pieces: std::sync::OnceLock<SpanPieces>,
}

impl PartialEq for DevelopableType3 {
    fn eq(&self, other: &Self) -> bool {
        self.space == other.space && self.u0 == other.u0 && self.u1 == other.u1
    }
}

impl std::fmt::Debug for DevelopableType3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DevelopableType3").field("space", &self.space).field("u0", &self.u0).field("u1", &self.u1).finish()
    }
}

/// Classification of a type-(3) surface read off its second-derivative coefficients
/// (exact in the coefficients, no sampling).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Type3Class {
    /// `u₁'' ≡ 0`: rulings parallel to `(1, −u₁', u₁ − t u₁')`, which is constant
    Cylinder {
        /// unit ruling direction
        direction: [f64; 3],
    },
    /// `(u₀'', u₁'')` control points all parallel: the apex has `x = −u₀''/u₁''`
    Cone {
        /// the apex
        apex: [f64; 3],
    },
    /// the tangent surface of a proper space curve
    TangentSurface,
    /// `u₀'' ≡ u₁'' ≡ 0`: a pencil of planes, the envelope is a line
    Pencil,
}

/// Where the curve of regression meets the slab `a ≤ x ≤ b` (paper §4.4, eq. 14).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RegressionReport {
    /// the slab's bounds
    pub slab: (f64, f64),
    /// true if any sampled regression point lies in the slab
    pub meets_slab: bool,
    /// parameter intervals (between samples) where the regression point is in the slab
    pub intervals: Vec<(f64, f64)>,
    /// sampled regression points inside the slab (at most 64 kept)
    pub points_in_slab: Vec<[f64; 3]>,
    /// number of samples taken
    pub samples: usize,
}

impl DevelopableType3 {
    /// Builds a type-(3) surface from the coefficients of `u₀` and `u₁`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] or [`Error::NonFinite`].
    pub fn try_new(space: SplineSpace, u0: Vec<f64>, u1: Vec<f64>) -> Result<Self> {
        for (name, c) in [("u0", &u0), ("u1", &u1)] {
            if c.len() != space.dim() {
                return Err(Error::DimensionMismatch { what: name, expected: space.dim(), got: c.len() });
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite(name.into()));
            }
        }
        Ok(Self { space, u0, u1, pieces: std::sync::OnceLock::new() })
    }
    /// The spline space of `u₀, u₁`.
    pub fn space(&self) -> &SplineSpace {
        &self.space
    }
    /// Coefficients of `u₀`.
    pub fn u0(&self) -> &[f64] {
        &self.u0
    }
    /// Coefficients of `u₁`.
    pub fn u1(&self) -> &[f64] {
        &self.u1
    }
    /// Control planes `Uᵢ = (u₀ᵢ, u₁ᵢ, ξᵢ, −1)` with Greville abscissae `ξᵢ`
    /// (exact, since `t = Σ ξᵢ Nᵢ(t)`).
    pub fn control_planes(&self) -> Vec<Plane> {
        let g = self.space.greville();
        (0..self.space.dim()).map(|i| [self.u0[i], self.u1[i], g[i], -1.0]).collect()
    }
    /// As a general developable NURBS (eq. 1).
    pub fn to_nurbs(&self) -> DevelopableNurbs {
        // the planes and the space are valid by construction
        match DevelopableNurbs::try_new(self.space.clone(), self.control_planes()) {
            Ok(n) => n,
            Err(_) => unreachable!("type (3) control planes match their space"),
        }
    }
    /// End rulings from the control planes, `U₀ ∩ U₁` and `U_{n−1} ∩ U_n`.
    pub fn end_rulings(&self) -> (Option<Line>, Option<Line>) {
        self.to_nurbs().end_rulings()
    }

    /// `[u₀, u₀', u₀'', u₀''']` and the same for `u₁` at `t`.
    pub fn ders(&self, t: f64) -> ([f64; 4], [f64; 4]) {
        let mut a0 = [0.0; 4];
        let mut a1 = [0.0; 4];
        let k = self.space.degree();
        if k <= crate::bspline::MAX_FAST_DEGREE {
            // hot path (regression points, classification): all four rows from one
            // allocation-free evaluation, bit for bit those of `basis_ders`
            let mut b = [[0.0; crate::bspline::FAST_LEN]; 4];
            let first = self.space.basis_ders3_at(t, self.space.find_span(t), &mut b);
            let (c0, c1) = (&self.u0[first..=first + k], &self.u1[first..=first + k]);
            for (d, row) in b.iter().enumerate().take(if k >= 3 { 4 } else { 3 }) {
                for ((n, x0), x1) in row[..=k].iter().zip(c0).zip(c1) {
                    a0[d] += n * x0;
                    a1[d] += n * x1;
                }
            }
            return (a0, a1);
        }
        let (first, b) = self.space.basis_ders(t, 3);
        for (d, row) in b.iter().enumerate() {
            for (j, n) in row.iter().enumerate() {
                a0[d] += n * self.u0[first + j];
                a1[d] += n * self.u1[first + j];
            }
        }
        (a0, a1)
    }

    /// `([u₀, u₀', u₀''], [u₁, u₁', u₁''])` at `t`, without allocation.
    pub fn ders2(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let (a, b, _) = self.ders2_near(t, usize::MAX);
        (a, b)
    }

    /// [`DevelopableType3::ders2`] with a span hint (see [`SplineSpace::span_near`]):
    /// also returns the span of `t`, to pass as the hint of the next call when the
    /// parameters move little (Newton iterates, sorted samples). Same values as
    /// `ders2`, bit for bit.
    #[inline]
    pub fn ders2_near(&self, t: f64, hint: usize) -> ([f64; 3], [f64; 3], usize) {
        let k = self.space.degree();
        let mut a0 = [0.0; 3];
        let mut a1 = [0.0; 3];
        if k > crate::bspline::MAX_FAST_DEGREE {
            // all k + 1 functions (the fixed rows of `basis_ders2` hold only eight)
            let (first, b) = self.space.basis_ders(t, 2);
            for (d, row) in b.iter().enumerate() {
                for (j, n) in row.iter().enumerate() {
                    a0[d] += n * self.u0[first + j];
                    a1[d] += n * self.u1[first + j];
                }
            }
            return (a0, a1, self.space.find_span(t));
        }
        let span = self.space.span_near(t, hint);
        let mut b = [[0.0; crate::bspline::FAST_LEN]; 3];
        let first = self.space.basis_ders2_at(t, span, 2, &mut b);
        let (c0, c1) = (&self.u0[first..=first + k], &self.u1[first..=first + k]);
        for (d, row) in b.iter().enumerate() {
            for ((n, x0), x1) in row[..=k].iter().zip(c0).zip(c1) {
                a0[d] += n * x0;
                a1[d] += n * x1;
            }
        }
        (a0, a1, span)
    }

    /// `(u, u', u'')` of both functions at `t` as [`DevelopableType3::ders2_near`],
    /// from the surface's span polynomials (power form about each span's midpoint,
    /// built once on first use): a few multiply–adds per call, for searches that
    /// evaluate one surface millions of times ([`crate::fit::foot_point`]). Equal to
    /// `ders2` to a few units of rounding, not bit for bit.
    #[inline]
    pub fn ders2_fast(&self, t: f64, hint: usize) -> ([f64; 3], [f64; 3], usize) {
        if self.space.degree() > crate::bspline::MAX_FAST_DEGREE {
            return self.ders2_near(t, hint);
        }
        let pieces = self.pieces.get_or_init(|| SpanPieces::new(&self.space, &self.u0, &self.u1));
        let span = self.space.span_near(t, hint);
        let (a, b) = pieces.eval(span, t);
        (a, b, span)
    }

    /// The point of the generator `g(t)` with abscissa `x`:
    /// `(x, −(u₀' + u₁'x), (u₀ − t u₀') + (u₁ − t u₁')x)` (MATH.md §2).
    pub fn point(&self, t: f64, x: f64) -> [f64; 3] {
        let (a, b) = self.ders2(t);
        [x, -(a[1] + b[1] * x), (a[0] - t * a[1]) + (b[0] - t * b[1]) * x]
    }
    /// Ruling direction `r(t) = (1, −u₁', u₁ − t u₁')`; never parallel to `x = 0`.
    pub fn ruling_direction(&self, t: f64) -> [f64; 3] {
        let (_, b) = self.ders2(t);
        [1.0, -b[1], b[0] - t * b[1]]
    }
    /// Unit normal of the tangent plane, `∝ (u₁, t, −1)`.
    pub fn normal(&self, t: f64) -> [f64; 3] {
        let (_, b) = self.ders2(t);
        let n = [b[0], t, -1.0];
        let l = super::norm3(n);
        [n[0] / l, n[1] / l, n[2] / l]
    }
    /// Abscissa of the regression point, `x = −u₀''/u₁''`; `None` where `u₁'' = 0`
    /// (point at infinity, or undefined if `u₀'' = 0` too).
    pub fn regression_x(&self, t: f64) -> Option<f64> {
        let (a, b) = self.ders(t);
        if b[2] == 0.0 {
            None
        } else {
            Some(-a[2] / b[2])
        }
    }

    /// Control points of `(u₀'', u₁'')`, a B-spline curve of degree k − 2 (Lemma 6)
    /// on the knots without their first two and last two entries. For k = 2 these are
    /// the constant values of `u''` on the knot intervals (zero on empty ones).
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for degree 1 (the curve vanishes identically).
    pub fn second_derivative(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let d1 = self.space.derivative_space()?;
        let (a, b) = (self.space.derivative_coeffs(&self.u0), self.space.derivative_coeffs(&self.u1));
        if d1.degree() < 2 {
            // degree 2: u'' is piecewise constant, one value per span; represent it on
            // a degree-0-like list, one entry per derivative coefficient difference
            let h = |c: &[f64]| -> Vec<f64> {
                (0..c.len() - 1)
                    .map(|j| {
                        let w = d1.knots()[j + 2] - d1.knots()[j + 1];
                        if w > 0.0 {
                            (c[j + 1] - c[j]) / w
                        } else {
                            0.0
                        }
                    })
                    .collect()
            };
            return Ok((h(&a), h(&b)));
        }
        Ok((d1.derivative_coeffs(&a), d1.derivative_coeffs(&b)))
    }

    /// Classification from the control points of `(u₀'', u₁'')`. `rel_tol` is relative
    /// to the size of those control points.
    pub fn classify(&self, rel_tol: f64) -> Type3Class {
        let Ok((a, b)) = self.second_derivative() else {
            return Type3Class::Pencil;
        };
        let scale = a.iter().chain(&b).fold(0.0f64, |m, v| m.max(v.abs()));
        let coeff_scale = self.u0.iter().chain(&self.u1).fold(0.0f64, |m, v| m.max(v.abs())).max(1.0);
        if scale <= 1e-14 * coeff_scale {
            return Type3Class::Pencil;
        }
        let tol = rel_tol * scale;
        if b.iter().all(|v| v.abs() <= tol) {
            let (t0, t1) = self.space.domain();
            let r = self.ruling_direction(0.5 * (t0 + t1));
            let l = super::norm3(r);
            return Type3Class::Cylinder { direction: [r[0] / l, r[1] / l, r[2] / l] };
        }
        // all (a_j, b_j) parallel to the longest one
        let (ja, _) = a.iter().zip(&b).enumerate().fold((0, 0.0), |(bj, bn), (j, (x, y))| if x.hypot(*y) > bn { (j, x.hypot(*y)) } else { (bj, bn) });
        let (pa, pb) = (a[ja], b[ja]);
        let len = pa.hypot(pb);
        if a.iter().zip(&b).all(|(x, y)| (x * pb - y * pa).abs() <= tol * len) && pb != 0.0 {
            let xa = -pa / pb;
            let (t0, t1) = self.space.domain();
            return Type3Class::Cone { apex: self.point(0.5 * (t0 + t1), xa) };
        }
        Type3Class::TangentSurface
    }

    /// Classification by sampled regression points (the general-NURBS test), for
    /// cross-checking [`DevelopableType3::classify`].
    pub fn classify_sampled(&self, samples: usize, tol: f64) -> SurfaceClass {
        classify_samples(self, samples, tol)
    }

    /// The section curve `C_c(t) = (c, −h_c'(t), h_c(t) − t h_c'(t))`, `h_c = u₀ + c u₁`
    /// (Lemma 2, eq. 5), exactly, as a degree-k B-spline whose interior knot
    /// multiplicities are one higher than those of `u₀, u₁`.
    ///
    /// Per span, `h_c` is taken to Bézier form, `h_c'` is raised to degree k and
    /// `t·h_c'` formed by the Bernstein product rule; the coefficients in the target
    /// space are then blossoms. Exact in exact arithmetic.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for degree 1 (the section would be discontinuous).
    pub fn section(&self, c: f64) -> Result<(SplineSpace, Vec<[f64; 3]>)> {
        if self.space.degree() < 2 {
            return Err(Error::InvalidSpace("sections need degree at least 2".into()));
        }
        let target = self.space.refined(0, 1);
        let h: Vec<f64> = self.u0.iter().zip(&self.u1).map(|(a, b)| a + c * b).collect();
        let pieces = self.space.bezier_pieces(&h);
        let mut y_pieces = Vec::with_capacity(pieces.len());
        let mut z_pieces = Vec::with_capacity(pieces.len());
        for p in &pieces {
            let dp = p.derivative();
            let y = dp.elevated();
            y_pieces.push(BezierPiece { a: y.a, b: y.b, coeffs: y.coeffs.iter().map(|v| -v).collect() });
            z_pieces.push(p.lin_comb(1.0, &dp.times_t(), -1.0));
        }
        let ys = target.coeffs_from_pieces(&y_pieces);
        let zs = target.coeffs_from_pieces(&z_pieces);
        let poles = ys.iter().zip(&zs).map(|(y, z)| [c, *y, *z]).collect();
        Ok((target, poles))
    }

    /// The part between the planes `x = a` and `x = b` as the degree-(1,k)
    /// tensor-product B-spline patch `S(s,t) = (1 − s) C_a(t) + s C_b(t)` (Corollary 3).
    ///
    /// The conversion is exact (blossoming, no sampling): every point `S(s, t)` lies
    /// on the tangent plane `U(t)` and on the generator `U(t) ∩ U'(t)` of the same `t`.
    ///
    /// ```
    /// use torse::dual::PlaneCurve;
    /// // the demo duct: a cone in type-(3) form (u₀ ≡ 0, apex at the origin)
    /// let cone = torse::demo::conical_duct(&Default::default())?;
    /// let patch = cone.to_patch(40.0, 100.0)?;
    /// assert_eq!(patch.degree, 3);
    /// for (s, t) in [(0.0, -0.9), (0.5, 0.1), (1.0, 0.8)] {
    ///     let u = cone.tangent_plane(t);
    ///     let p = patch.eval(s, t);
    ///     let n = (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]).sqrt();
    ///     assert!((u[0] + u[1] * p[0] + u[2] * p[1] + u[3] * p[2]).abs() / n < 1e-12 * patch.size());
    ///     // and at x = 40 + 60 s on the ruling of t
    ///     let q = cone.point(t, 40.0 + 60.0 * s);
    ///     assert!((0..3).all(|i| (p[i] - q[i]).abs() < 1e-12 * patch.size()));
    /// }
    /// # Ok::<(), torse::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Geometry`] if `a == b` or not finite; [`Error::InvalidSpace`] for degree 1.
    pub fn to_patch(&self, a: f64, b: f64) -> Result<RuledPatch> {
        if !(a.is_finite() && b.is_finite()) || a == b {
            return Err(Error::Geometry(format!("slab x in [{a}, {b}] is empty or not finite")));
        }
        let (sp, pa) = self.section(a)?;
        let (_, pb) = self.section(b)?;
        Ok(RuledPatch { degree: sp.degree(), knots: sp.knots().to_vec(), poles_a: pa, poles_b: pb })
    }

    /// Recovers the type-(3) dual curve from a (1,k) patch in this local frame
    /// (the inverse of [`DevelopableType3::to_patch`]).
    ///
    /// On each row, `h_c = z − t·y` (since `y = −h_c'`, `z = h_c − t h_c'`); then
    /// `u₁ = (h_b − h_a)/(b − a)` and `u₀ = h_a − a u₁`. Returns the surface and the
    /// largest distance between the given patch and the patch of the recovered
    /// surface (sampled densely): zero to rounding exactly when the patch is a
    /// type-(3) developable in this frame, and otherwise by how much it is not.
    ///
    /// # Errors
    /// [`Error::Geometry`] if the rows do not lie in planes `x = const`, or the knot
    /// vector has a simple interior knot (a type-(3) section always has multiplicity ≥ 2).
    pub fn from_patch(patch: &RuledPatch) -> Result<(DevelopableType3, f64)> {
        let k = patch.degree;
        if k < 2 {
            return Err(Error::Geometry("a type-(3) patch has degree at least 2 in t".into()));
        }
        let size = patch.size().max(1e-300);
        let xa = patch.poles_a[0][0];
        let xb = patch.poles_b[0][0];
        let row_dev = patch.poles_a.iter().map(|p| (p[0] - xa).abs()).chain(patch.poles_b.iter().map(|p| (p[0] - xb).abs())).fold(0.0, f64::max);
        if row_dev > 1e-9 * size || (xb - xa).abs() <= 1e-12 * size {
            return Err(Error::Geometry(format!("patch rows are not sections x = const of a type-(3) surface (x varies by {row_dev:.3e})")));
        }
        let pspace = SplineSpace::try_new(k, patch.knots.clone())?;
        // original space: interior multiplicities one lower
        let (lo, hi) = pspace.domain();
        let mut interior = Vec::new();
        for (x, m) in pspace.interior_breaks() {
            interior.extend(std::iter::repeat_n(x, m.saturating_sub(1)));
        }
        let space = SplineSpace::from_interior(k, lo, hi, &interior)?;
        let h_of = |poles: &[[f64; 3]]| -> Result<Vec<f64>> {
            let y: Vec<f64> = poles.iter().map(|p| p[1]).collect();
            let z: Vec<f64> = poles.iter().map(|p| p[2]).collect();
            let yp = pspace.bezier_pieces(&y);
            let zp = pspace.bezier_pieces(&z);
            // h = z − t y has degree k + 1 formally, degree k in truth: reduce exactly
            let pieces: Vec<BezierPiece> = zp.iter().zip(&yp).map(|(zz, yy)| reduce_degree(&zz.elevated().lin_comb(1.0, &yy.times_t(), -1.0))).collect();
            Ok(space.coeffs_from_pieces(&pieces))
        };
        let ha = h_of(&patch.poles_a)?;
        let hb = h_of(&patch.poles_b)?;
        let u1: Vec<f64> = ha.iter().zip(&hb).map(|(a, b)| (b - a) / (xb - xa)).collect();
        let u0: Vec<f64> = ha.iter().zip(&u1).map(|(h, u)| h - xa * u).collect();
        let surf = DevelopableType3::try_new(space, u0, u1)?;
        // how far the given patch is from the recovered surface
        let mut dev = 0.0f64;
        let n = 16 * pspace.dim();
        for i in 0..=n {
            let t = lo + (hi - lo) * i as f64 / n as f64;
            for s in [0.0, 0.5, 1.0] {
                let p = patch.eval(s, t);
                let q = surf.point(t, xa + s * (xb - xa));
                dev = dev.max(super::norm3(super::sub3(p, q)));
            }
        }
        Ok((surf, dev))
    }

    /// Samples the curve of regression over the domain and reports where it lies in
    /// the slab `a ≤ x ≤ b` (eq. 14: the regression point avoids the slab iff
    /// `|u₀''/u₁'' + c| > r`, `c = (a+b)/2`, `r = (b−a)/2`).
    pub fn regression_in_slab(&self, a: f64, b: f64, samples: usize) -> RegressionReport {
        let (lo, hi) = (a.min(b), a.max(b));
        let (t0, t1) = self.space.domain();
        let n = samples.max(2);
        let mut rep = RegressionReport { slab: (lo, hi), samples: n + 1, ..Default::default() };
        let mut open: Option<f64> = None;
        let mut prev_t = t0;
        for i in 0..=n {
            let t = t0 + (t1 - t0) * i as f64 / n as f64;
            let inside = self.regression_x(t).is_some_and(|x| x >= lo && x <= hi);
            if inside {
                rep.meets_slab = true;
                if rep.points_in_slab.len() < 64 {
                    if let Some(x) = self.regression_x(t) {
                        rep.points_in_slab.push(self.point(t, x));
                    }
                }
                if open.is_none() {
                    open = Some(if i == 0 { t } else { prev_t });
                }
            } else if let Some(s) = open.take() {
                rep.intervals.push((s, t));
            }
            prev_t = t;
        }
        if let Some(s) = open {
            rep.intervals.push((s, t1));
        }
        rep
    }
}

/// Exact degree reduction of a Bézier piece whose top-degree part vanishes
/// (inverse of elevation, taken from both ends and met in the middle for stability).
fn reduce_degree(p: &BezierPiece) -> BezierPiece {
    let n = p.degree();
    let c = &p.coeffs;
    let d = n - 1;
    let mut fwd = vec![0.0; d + 1];
    let mut bwd = vec![0.0; d + 1];
    // c_m = (m/n) b_{m−1} + (1 − m/n) b_m
    fwd[0] = c[0];
    for m in 1..=d {
        let w = m as f64 / n as f64;
        fwd[m] = (c[m] - w * fwd[m - 1]) / (1.0 - w);
    }
    bwd[d] = c[n];
    for m in (1..=d).rev() {
        let w = m as f64 / n as f64;
        bwd[m - 1] = (c[m] - (1.0 - w) * bwd[m]) / w;
    }
    let coeffs = (0..=d).map(|m| if 2 * m < d { fwd[m] } else { bwd[m] }).collect();
    BezierPiece { a: p.a, b: p.b, coeffs }
}

/// `u₀, u₁` on each non-empty span as polynomials in `x = t − m_s` about the span's
/// midpoint (Taylor coefficients from the exact basis derivatives there), for the
/// many evaluations of a foot-point search: `(u, u', u'')` by one Horner pass with
/// derivatives, no division. Agrees with [`DevelopableType3::ders2`] to a few units
/// of rounding (|x| ≤ h/2, so the terms are of the size of the values).
#[derive(Clone, Debug)]
struct SpanPieces {
    k: usize,
    /// per span index: `[m_s, a₀ … a_k, b₀ … b_k]`, `u₀ = Σ aₘ xᵐ`, `u₁ = Σ bₘ xᵐ`
    table: Vec<f64>,
}

impl SpanPieces {
    fn new(space: &SplineSpace, u0: &[f64], u1: &[f64]) -> Self {
        let k = space.degree();
        let stride = 2 * k + 3;
        let u = space.knots();
        let mut table = vec![0.0; space.dim() * stride];
        for s in space.spans() {
            let m = 0.5 * (u[s] + u[s + 1]);
            let mut b = [[0.0; crate::bspline::FAST_LEN]; crate::bspline::FAST_LEN];
            space.basis_all_at(m, s, &mut b);
            let first = s - k;
            let row = &mut table[s * stride..(s + 1) * stride];
            row[0] = m;
            let mut fact = 1.0;
            for (d, bd) in b.iter().enumerate().take(k + 1) {
                if d > 0 {
                    fact *= d as f64;
                }
                let (mut a0, mut a1) = (0.0, 0.0);
                for (j, n) in bd[..=k].iter().enumerate() {
                    a0 += n * u0[first + j];
                    a1 += n * u1[first + j];
                }
                row[1 + d] = a0 / fact;
                row[2 + k + d] = a1 / fact;
            }
        }
        Self { k, table }
    }

    /// `([u₀, u₀', u₀''], [u₁, u₁', u₁''])` on span `span` at `t`.
    #[inline]
    fn eval(&self, span: usize, t: f64) -> ([f64; 3], [f64; 3]) {
        let k = self.k;
        let stride = 2 * k + 3;
        let row = &self.table[span * stride..(span + 1) * stride];
        let x = t - row[0];
        let horner = |c: &[f64]| -> [f64; 3] {
            // value, first derivative and half the second by synthetic division
            let (mut v, mut d1, mut d2) = (c[k], 0.0, 0.0);
            for m in (0..k).rev() {
                d2 = d2 * x + d1;
                d1 = d1 * x + v;
                v = v * x + c[m];
            }
            [v, d1, 2.0 * d2]
        };
        (horner(&row[1..2 + k]), horner(&row[2 + k..3 + 2 * k]))
    }
}

impl PlaneCurve for DevelopableType3 {
    fn domain(&self) -> (f64, f64) {
        self.space.domain()
    }
    fn plane_ders(&self, t: f64) -> [Plane; 4] {
        let (a, b) = self.ders(t);
        [[a[0], b[0], t, -1.0], [a[1], b[1], 1.0, 0.0], [a[2], b[2], 0.0, 0.0], [a[3], b[3], 0.0, 0.0]]
    }
    fn regression_point(&self, t: f64) -> ProjectivePoint {
        let (a, b) = self.ders(t);
        // u₁'' at rounding level relative to u₀'' means x = −u₀''/u₁'' beyond 1e13 units
        if b[2].abs() > 1e-13 * a[2].abs() {
            return ProjectivePoint::Finite(self.point(t, -a[2] / b[2]));
        }
        if a[2] != 0.0 {
            let r = self.ruling_direction(t);
            let l = super::norm3(r);
            return ProjectivePoint::AtInfinity([r[0] / l, r[1] / l, r[2] / l]);
        }
        ProjectivePoint::Undefined
    }
}

#[cfg(test)]
mod tests {
    use super::super::{cross3, dot3, norm3, sub3};
    use super::*;
    use proptest::prelude::*;

    /// A random type-(3) surface: degree 2..=5, random interior knots (some repeated),
    /// smooth-ish random coefficients, t-range [-0.8, 0.9].
    fn arb_surface() -> impl Strategy<Value = DevelopableType3> {
        (2usize..=5, prop::collection::vec(0.02f64..0.98, 0..6), prop::collection::vec(any::<bool>(), 6), any::<u64>()).prop_map(|(k, mut inner, rep, seed)| {
            inner.sort_by(f64::total_cmp);
            let mut knots = Vec::new();
            for (i, x) in inner.iter().enumerate() {
                let x = -0.8 + 1.7 * x;
                if knots.last().is_some_and(|l: &f64| (x - l).abs() < 1e-3) {
                    continue;
                }
                knots.push(x);
                if rep[i] && k >= 3 {
                    knots.push(x);
                }
            }
            let sp = SplineSpace::from_interior(k, -0.8, 0.9, &knots).unwrap();
            let mut state = seed;
            let mut rnd = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            };
            let n = sp.dim();
            let u0 = (0..n).map(|i| 3.0 * (i as f64 * 0.4).sin() + rnd()).collect();
            let u1 = (0..n).map(|i| 0.5 * (i as f64 * 0.3).cos() + 0.5 * rnd()).collect();
            DevelopableType3::try_new(sp, u0, u1).unwrap()
        })
    }

    fn params(sp: &SplineSpace, n: usize) -> Vec<f64> {
        let (a, b) = sp.domain();
        (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn patch_is_exact(surf in arb_surface(), a in -3.0f64..0.0, w in 0.5f64..4.0) {
            let b = a + w;
            let patch = surf.to_patch(a, b).unwrap();
            let size = patch.size();
            for t in params(surf.space(), 40) {
                let g = surf.generator(t).unwrap();
                let plane = surf.tangent_plane(t);
                let nrm = norm3([plane[1], plane[2], plane[3]]);
                for s in [0.0, 0.3, 1.0] {
                    let p = patch.eval(s, t);
                    // on the tangent plane of the same t
                    let on_plane = (plane[0] + plane[1] * p[0] + plane[2] * p[1] + plane[3] * p[2]).abs() / nrm;
                    prop_assert!(on_plane <= 1e-12 * size, "plane residual {on_plane} (size {size})");
                    // on the generator U ∩ U' (computed by the general intersection)
                    let v = sub3(p, g.point);
                    let off = norm3(cross3(v, g.direction)) / norm3(g.direction);
                    prop_assert!(off <= 1e-12 * size, "generator residual {off}");
                    // equals the closed-form point of the same t and x
                    let q = surf.point(t, a + s * w);
                    prop_assert!(norm3(sub3(p, q)) <= 1e-12 * size);
                }
                // the patch's straight line at this t is the generator
                let d = patch.derivatives(0.5, t);
                let ang = norm3(cross3(d[1], g.direction)) / (norm3(d[1]) * norm3(g.direction));
                prop_assert!(ang <= 1e-12, "v-line direction off by {ang}");
                // Gaussian curvature from the patch's own derivatives: det(S_s, S_t, S_st) = 0
                // to rounding: against the vectors, floored by the patch size (units length³)
                let det = dot3(d[1], cross3(d[2], d[3]));
                let bound = 1e-11 * norm3(d[1]) * (norm3(d[2]) + size) * (norm3(d[3]) + size);
                prop_assert!(det.abs() <= bound, "det {det} vs bound {bound}");
                // K = −det²/W⁴ with W = |S_s × S_t|
                let kg = patch.gaussian_curvature(0.5, t);
                let w = norm3(cross3(d[1], d[2]));
                prop_assert!(kg.abs() <= bound * bound / w.powi(4), "K = {kg}");
            }
            // knot multiplicities raised by one
            let target = surf.space().refined(0, 1);
            prop_assert_eq!(&patch.knots, &target.knots().to_vec());
        }

        #[test]
        fn span_polynomials_agree_with_the_recursion(surf in arb_surface()) {
            // ders2_fast (power form per span) against ders2 (Cox–de Boor), on and
            // between knots, each order relative to its own size over the domain
            let mut ts = params(surf.space(), 300);
            ts.extend(surf.space().knots().iter().copied());
            let exact: Vec<([f64; 3], [f64; 3])> = ts.iter().map(|&t| surf.ders2(t)).collect();
            let mut size = [0.0f64; 3];
            for (a, b) in &exact {
                for d in 0..3 {
                    size[d] = size[d].max(a[d].abs()).max(b[d].abs());
                }
            }
            let mut hint = usize::MAX;
            for (&t, (a, b)) in ts.iter().zip(&exact) {
                let (fa, fb, span) = surf.ders2_fast(t, hint);
                prop_assert_eq!(span, surf.space().find_span(t));
                hint = span;
                for d in 0..3 {
                    let tol = 1e-12 * size[d].max(1e-300);
                    prop_assert!((fa[d] - a[d]).abs() <= tol && (fb[d] - b[d]).abs() <= tol, "t={} d={}: {:?} {:?} vs {:?} {:?}", t, d, fa, fb, a, b);
                }
            }
            // the cache is not part of the value
            let fresh = DevelopableType3::try_new(surf.space().clone(), surf.u0().to_vec(), surf.u1().to_vec()).unwrap();
            prop_assert_eq!(&fresh, &surf);
            prop_assert_eq!(format!("{fresh:?}"), format!("{surf:?}"));
        }

        #[test]
        fn round_trip_reproduces_control_planes(surf in arb_surface(), a in -2.0f64..1.0, w in 0.5f64..3.0) {
            let patch = surf.to_patch(a, a + w).unwrap();
            let (back, dev) = DevelopableType3::from_patch(&patch).unwrap();
            let scale = surf.u0().iter().chain(surf.u1()).fold(1.0f64, |m, v| m.max(v.abs()));
            prop_assert_eq!(back.space(), surf.space());
            for (x, y) in back.u0().iter().zip(surf.u0()).chain(back.u1().iter().zip(surf.u1())) {
                prop_assert!((x - y).abs() <= 1e-9 * scale, "{x} vs {y}");
            }
            prop_assert!(dev <= 1e-10 * patch.size());
        }
    }

    #[test]
    fn cone_cylinder_and_tangent_surface_are_classified() {
        let sp = SplineSpace::uniform(3, 7, -1.0, 1.0).unwrap();
        let u1: Vec<f64> = (0..7).map(|i| 0.4 + 0.1 * (i as f64).powi(2)).collect();
        // cone with apex x = 2: u0 = −2 u1 + α t + β, apex (2, −α, β)
        let g = sp.greville();
        let u0: Vec<f64> = u1.iter().zip(&g).map(|(u, t)| -2.0 * u + 0.5 * t + 1.5).collect();
        let cone = DevelopableType3::try_new(sp.clone(), u0, u1.clone()).unwrap();
        match cone.classify(1e-10) {
            Type3Class::Cone { apex } => assert!(norm3(sub3(apex, [2.0, -0.5, 1.5])) < 1e-12),
            other => panic!("{other:?}"),
        }
        for t in [-0.9, 0.0, 0.7] {
            match cone.regression_point(t) {
                ProjectivePoint::Finite(p) => assert!(norm3(sub3(p, [2.0, -0.5, 1.5])) < 1e-12),
                other => panic!("{other:?}"),
            }
        }
        assert!(matches!(cone.classify_sampled(21, 1e-9), SurfaceClass::Cone { .. }));
        // cylinder: u1 linear in t
        let u1l: Vec<f64> = g.iter().map(|t| 0.3 - 0.2 * t).collect();
        let u0c: Vec<f64> = (0..7).map(|i| (i as f64 * 0.9).sin()).collect();
        let cyl = DevelopableType3::try_new(sp.clone(), u0c.clone(), u1l).unwrap();
        match cyl.classify(1e-10) {
            Type3Class::Cylinder { direction } => {
                let r = [1.0, 0.2, 0.3];
                assert!(norm3(cross3(direction, r)) < 1e-12 * norm3(r));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(cyl.regression_point(0.1), ProjectivePoint::AtInfinity(_)));
        assert!(matches!(cyl.classify_sampled(21, 1e-9), SurfaceClass::Cylinder { .. }));
        let tan = DevelopableType3::try_new(sp, u0c, u1).unwrap();
        assert_eq!(tan.classify(1e-10), Type3Class::TangentSurface);
        // the regression point computed by the general 3-plane meet agrees with x = −u0''/u1''
        let nurbs = tan.to_nurbs();
        for t in [-0.5, 0.2, 0.8] {
            let (ProjectivePoint::Finite(p), ProjectivePoint::Finite(q)) = (tan.regression_point(t), nurbs.regression_point(t)) else {
                panic!("finite expected")
            };
            assert!(norm3(sub3(p, q)) < 1e-9 * norm3(p).max(1.0));
        }
    }

    #[test]
    fn non_type3_patch_reports_its_defect() {
        let sp = SplineSpace::uniform(3, 6, 0.0, 1.0).unwrap();
        let u0: Vec<f64> = (0..6).map(|i| (i as f64).sin()).collect();
        let u1: Vec<f64> = (0..6).map(|i| 0.2 * i as f64).collect();
        let surf = DevelopableType3::try_new(sp, u0, u1).unwrap();
        let mut patch = surf.to_patch(0.0, 1.0).unwrap();
        patch.poles_b[3][2] += 0.05; // bend one pole: no longer developable
        let (_, dev) = DevelopableType3::from_patch(&patch).unwrap();
        assert!(dev > 1e-3, "defect {dev} should be visible");
        patch.poles_b[2][0] += 0.1; // row leaves the plane x = 1
        assert!(DevelopableType3::from_patch(&patch).is_err());
    }
}
