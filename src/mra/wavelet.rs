//! Multiresolution of the dual curve (paper §4.5, first part; MATH.md §6(a)).
//!
//! A type-(3) surface is the B-spline curve `t ↦ (u₀(t), u₁(t))` in R², a type-(2)
//! surface the curve `t ↦ (u₀, u₁, u₂)` in R³. The spaces are
//! `V_j` = degree-k splines on `[t₀, t₁]` with `2^j` uniform spans and clamped ends
//! (endpoint-interpolating B-splines), nested since each dyadic knot vector contains
//! the previous one. The inner product is the one of F2 (eq. 10) with a fixed measure
//! μ (eq. 6, §4.1):
//!
//! `⟨U, W⟩_M = ∫ U(t)ᵀ M W(t) dt`, `M` the 2×2 block `M₂` on `(1, x)` (type 3) or the
//! full 3×3 moment matrix (type 2), so that `‖U − W‖²_M = F2(U, W)`.
//!
//! In coefficients, `⟨U, W⟩_M = Σ_{a,b} G_ab U_aᵀ M W_b` with the scalar Gram
//! matrix `G`, i.e. the Gram matrix is `G ⊗ M`. The `M`-orthogonal complement of
//! `V_j ⊗ R^d` in `V_{j+1} ⊗ R^d` is the null space of `(P_jᵀ G_{j+1}) ⊗ M`, which,
//! `M` being invertible (Lemma 4), is `null(P_jᵀ G_{j+1}) ⊗ R^d = W_j ⊗ R^d`: the
//! wavelets are the scalar semi-orthogonal B-spline wavelets applied to each
//! coordinate (the same argument as the proof of Theorem 8). The decomposition is
//! therefore the same for every fixed measure; `M` enters the norms of the details,
//! [`Multires::detail_norms`], which by orthogonality add up to F2 between levels.
//!
//! Every level is a type-(3) surface `(u₀, u₁, t, −1)` on `V_j`: exactly developable
//! by construction.
use super::filter::FilterBank;
use crate::bspline::{gauss_legendre, SplineSpace};
use crate::dual::{DevelopableType2, DevelopableType3};
use crate::error::{Error, Result};
use crate::fit::f2;
use crate::fit::foot_point;
use crate::metric::PlaneMetric;
use nalgebra::DMatrix;

/// Largest dyadic level accepted (2^16 spans); the dense filters limit practical use
/// to about level 10.
pub const MAX_LEVEL: usize = 16;

/// The dyadic space `V_j`: degree `degree`, `2^level` uniform spans on `[lo, hi]`,
/// clamped (end knots of multiplicity k + 1).
///
/// # Errors
/// [`Error::InvalidSpace`] for a bad degree or interval, or `level > MAX_LEVEL`.
pub fn dyadic_space(degree: usize, level: usize, lo: f64, hi: f64) -> Result<SplineSpace> {
    if level > MAX_LEVEL {
        return Err(Error::InvalidSpace(format!("dyadic level {level} exceeds {MAX_LEVEL}")));
    }
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(Error::InvalidSpace(format!("dyadic space on [{lo}, {hi}] is empty or not finite")));
    }
    let n = 1usize << level;
    let interior: Vec<f64> = (1..n).map(|i| dyadic_knot(lo, hi, i, n)).collect();
    SplineSpace::from_interior(degree, lo, hi, &interior)
}

fn dyadic_knot(lo: f64, hi: f64, i: usize, n: usize) -> f64 {
    lo + (hi - lo) * i as f64 / n as f64
}

/// The level `j` if `space` is a dyadic space `V_j` (simple interior knots at
/// `t₀ + i (t₁ − t₀)/2^j`, to 1e-12 of the domain), else `None`.
pub fn dyadic_level(space: &SplineSpace) -> Option<usize> {
    let (lo, hi) = space.domain();
    let breaks = space.interior_breaks();
    if breaks.iter().any(|&(_, m)| m != 1) {
        return None;
    }
    let n = breaks.len() + 1;
    if !n.is_power_of_two() {
        return None;
    }
    let ok = breaks.iter().enumerate().all(|(i, &(x, _))| (x - dyadic_knot(lo, hi, i + 1, n)).abs() <= 1e-12 * (hi - lo));
    ok.then(|| n.trailing_zeros() as usize)
}

/// Gram matrix `G_ab = ∫ N_a N_b dt` of a spline space, exact (Gauss–Legendre with
/// k + 1 nodes per span integrates the degree-2k products exactly).
pub fn gram_matrix(space: &SplineSpace) -> DMatrix<f64> {
    let k = space.degree();
    let n = space.dim();
    let (xg, wg) = gauss_legendre(k + 1);
    let mut g = DMatrix::zeros(n, n);
    let kn = space.knots();
    for i in space.spans() {
        let (t0, t1) = (kn[i], kn[i + 1]);
        for (x, w) in xg.iter().zip(&wg) {
            let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x;
            let wt = w * 0.5 * (t1 - t0);
            let (first, b) = space.basis_ders(t, 0);
            for (ia, va) in b[0].iter().enumerate() {
                for (ib, vb) in b[0].iter().enumerate() {
                    g[(first + ia, first + ib)] += wt * va * vb;
                }
            }
        }
    }
    g
}

/// Refinement matrix `P_j` of the dyadic spaces `V_j ⊂ V_{j+1}`: column `i` holds the
/// coefficients in `V_{j+1}` of the `i`-th B-spline of `V_j`, obtained by inserting
/// every span midpoint once (Boehm), exact to rounding.
///
/// # Errors
/// As [`dyadic_space`].
pub fn refinement_matrix(degree: usize, level: usize, lo: f64, hi: f64) -> Result<DMatrix<f64>> {
    let coarse = dyadic_space(degree, level, lo, hi)?;
    let fine_n = 1usize << (level + 1);
    let mids: Vec<f64> = (0..1usize << level).map(|i| dyadic_knot(lo, hi, 2 * i + 1, fine_n)).collect();
    let n0 = coarse.dim();
    let n1 = fine_n + degree;
    let mut p = DMatrix::zeros(n1, n0);
    for i in 0..n0 {
        let mut c = vec![0.0; n0];
        c[i] = 1.0;
        let mut sp = coarse.clone();
        for &x in &mids {
            let (s, cc) = sp.insert_knot(&c, x)?;
            sp = s;
            c = cc;
        }
        for (r, v) in c.iter().enumerate() {
            p[(r, i)] = *v;
        }
    }
    Ok(p)
}

/// The filter bank between the dyadic levels `level` and `level + 1` (L2(dt) Gram
/// matrices; see the module docs for why a fixed measure `M` changes nothing).
///
/// # Errors
/// As [`dyadic_space`] and [`FilterBank::from_refinement`].
pub fn dyadic_filter_bank(degree: usize, level: usize, lo: f64, hi: f64) -> Result<FilterBank> {
    let p = refinement_matrix(degree, level, lo, hi)?;
    let g = gram_matrix(&dyadic_space(degree, level + 1, lo, hi)?);
    FilterBank::from_refinement(p, g)
}

/// `⟨f, g⟩_M = ∫ f(t)ᵀ M g(t) dt` for two vector splines on one space, given by their
/// coordinate coefficient vectors (`f[p]` is coordinate `p`), by Gauss–Legendre per
/// span (exact). Used to check orthogonality directly, independent of the filters.
///
/// # Errors
/// [`Error::DimensionMismatch`] if the shapes do not match `space` and `metric`.
pub fn inner_product(space: &SplineSpace, f: &[Vec<f64>], g: &[Vec<f64>], metric: &[Vec<f64>]) -> Result<f64> {
    let d = metric.len();
    for (what, v) in [("f", f), ("g", g)] {
        if v.len() != d {
            return Err(Error::DimensionMismatch { what, expected: d, got: v.len() });
        }
        if let Some(c) = v.iter().find(|c| c.len() != space.dim()) {
            return Err(Error::DimensionMismatch { what, expected: space.dim(), got: c.len() });
        }
    }
    let k = space.degree();
    let (xg, wg) = gauss_legendre(k + 1);
    let kn = space.knots();
    let mut s = 0.0;
    for i in space.spans() {
        let (t0, t1) = (kn[i], kn[i + 1]);
        for (x, w) in xg.iter().zip(&wg) {
            let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x;
            let fv: Vec<f64> = f.iter().map(|c| space.eval(c, t)).collect();
            let gv: Vec<f64> = g.iter().map(|c| space.eval(c, t)).collect();
            let mut q = 0.0;
            for p in 0..d {
                for r in 0..d {
                    q += fv[p] * metric[p][r] * gv[r];
                }
            }
            s += w * 0.5 * (t1 - t0) * q;
        }
    }
    Ok(s)
}

/// Decomposes a type-(3) surface on a dyadic space `V_J` down to level `coarsest`
/// (shorthand for [`Multires::decompose`]).
///
/// # Errors
/// As [`Multires::decompose`].
pub fn decompose(surface: &DevelopableType3, coarsest: usize, metric: &PlaneMetric) -> Result<Multires> {
    Multires::decompose(surface, coarsest, metric)
}

/// A multiresolution decomposition `V_J = V_{j₀} ⊕ W_{j₀} ⊕ … ⊕ W_{J−1}` of a dual
/// curve with `d` coordinates (2 for type 3, 3 for type 2).
#[derive(Clone, Debug)]
pub struct Multires {
    /// spline degree k
    pub degree: usize,
    /// parameter domain `[t₀, t₁]`
    pub domain: (f64, f64),
    /// coarsest level `j₀`
    pub coarse_level: usize,
    /// coefficients in `V_{j₀}`, one vector per coordinate (`coarse[p][i]`)
    pub coarse: Vec<Vec<f64>>,
    /// detail coefficients of `W_j`, `j = j₀ … J − 1`: `details[j − j₀][p][i]`
    pub details: Vec<Vec<Vec<f64>>>,
    /// the metric `M` (`d × d`) used for the detail norms
    pub metric: Vec<Vec<f64>>,
    banks: Vec<FilterBank>,
    reference: Option<DevelopableType3>,
}

/// How a surface was brought onto the finest dyadic space before decomposition.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ProjectionReport {
    /// false when the input already lay on the finest dyadic space (no error)
    pub projected: bool,
    /// finest level `J`
    pub level: usize,
    /// value of F2 (eq. 10) between the input and its projection
    pub objective: f64,
    /// sampled Euclidean deviation of the projection from the input on the slab (model units)
    pub max_deviation: f64,
}

/// Result of [`Multires::truncate_to_tolerance`].
#[derive(Clone, Debug)]
pub struct Truncation {
    /// the level chosen (the coarsest meeting the tolerance, or the finest)
    pub level: usize,
    /// the surface at that level (exactly developable)
    pub surface: DevelopableType3,
    /// its sampled Euclidean deviation from the reference surface on the slab
    pub deviation: f64,
    /// whether `deviation < tol`
    pub within_tolerance: bool,
    /// `(level, deviation)` for every level tried, coarse to fine
    pub tried: Vec<(usize, f64)>,
}

fn metric_rows(m: &[[f64; 2]; 2]) -> Vec<Vec<f64>> {
    m.iter().map(|r| r.to_vec()).collect()
}

impl Multires {
    /// Decomposes a type-(3) surface whose space is a dyadic `V_J` down to level
    /// `coarsest`, with the 2×2 block of `metric` as `M` (eq. 6).
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] if the space is not dyadic (use
    /// [`Multires::decompose_projected`]) or `coarsest > J`;
    /// [`Error::DegenerateRegion`] if the measure lies on a line `x = const` (Lemma 4).
    pub fn decompose(surface: &DevelopableType3, coarsest: usize, metric: &PlaneMetric) -> Result<Self> {
        metric.check_type3(0)?;
        let space = surface.space();
        let j = dyadic_level(space).ok_or_else(|| Error::InvalidSpace("surface is not on dyadic knots (2^J uniform simple spans); project it first".into()))?;
        let mut m = Self::decompose_coordinates(
            space.degree(),
            space.domain(),
            j,
            coarsest,
            vec![surface.u0().to_vec(), surface.u1().to_vec()],
            metric_rows(&metric.block_1x()),
        )?;
        m.reference = Some(surface.clone());
        Ok(m)
    }

    /// Projects a type-(3) surface on any knots onto the dyadic space `V_finest` of the
    /// same degree and domain by F2 (eq. 10, exact quadrature) under `metric`, then
    /// decomposes. The report gives the projection error (zero, without projecting,
    /// when the surface already lies on `V_finest`). The reference surface for
    /// [`Multires::truncate_to_tolerance`] stays the input.
    ///
    /// # Errors
    /// As [`Multires::decompose`] and [`f2::approximate`].
    pub fn decompose_projected(
        surface: &DevelopableType3,
        finest: usize,
        coarsest: usize,
        metric: &PlaneMetric,
        x_range: (f64, f64),
    ) -> Result<(Self, ProjectionReport)> {
        metric.check_type3(0)?;
        let (lo, hi) = surface.space().domain();
        let k = surface.space().degree();
        if dyadic_level(surface.space()) == Some(finest) {
            let m = Self::decompose(surface, coarsest, metric)?;
            return Ok((m, ProjectionReport { projected: false, level: finest, objective: 0.0, max_deviation: 0.0 }));
        }
        let target = dyadic_space(k, finest, lo, hi)?;
        let rep = f2::approximate(surface, &target, metric, x_range)?;
        let mut m = Self::decompose(&rep.surface, coarsest, metric)?;
        m.reference = Some(surface.clone());
        Ok((m, ProjectionReport { projected: true, level: finest, objective: rep.objective, max_deviation: rep.max_deviation }))
    }

    /// Decomposes a type-(2) surface (the dual curve in R³) on a dyadic space, with the
    /// full 3×3 moment matrix of `metric` as `M`.
    ///
    /// # Errors
    /// As [`Multires::decompose`]; [`Error::DegenerateRegion`] if `M` is singular.
    pub fn decompose_type2(surface: &DevelopableType2, coarsest: usize, metric: &PlaneMetric) -> Result<Self> {
        metric.check(0)?;
        let space = surface.space();
        let j = dyadic_level(space).ok_or_else(|| Error::InvalidSpace("surface is not on dyadic knots (2^J uniform simple spans)".into()))?;
        Self::decompose_coordinates(space.degree(), space.domain(), j, coarsest, surface.coeffs().to_vec(), metric.m.iter().map(|r| r.to_vec()).collect())
    }

    /// Decomposes a vector spline given coordinate-wise on the dyadic space
    /// `V_finest(degree, domain)` down to `coarsest`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] if `coarsest > finest`, [`Error::DimensionMismatch`]
    /// for wrong coefficient counts or a non-square metric, filter-bank errors.
    pub fn decompose_coordinates(
        degree: usize,
        domain: (f64, f64),
        finest: usize,
        coarsest: usize,
        coords: Vec<Vec<f64>>,
        metric: Vec<Vec<f64>>,
    ) -> Result<Self> {
        if coarsest > finest {
            return Err(Error::InvalidSpace(format!("coarsest level {coarsest} is above the finest level {finest}")));
        }
        let d = coords.len();
        if metric.len() != d || metric.iter().any(|r| r.len() != d) {
            return Err(Error::DimensionMismatch { what: "metric", expected: d, got: metric.len() });
        }
        let space = dyadic_space(degree, finest, domain.0, domain.1)?;
        for c in &coords {
            if c.len() != space.dim() {
                return Err(Error::DimensionMismatch { what: "coordinate coefficients", expected: space.dim(), got: c.len() });
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite("coordinate coefficients".into()));
            }
        }
        let mut banks = Vec::with_capacity(finest - coarsest);
        for j in coarsest..finest {
            banks.push(dyadic_filter_bank(degree, j, domain.0, domain.1)?);
        }
        let mut cur = coords;
        let mut details_rev = Vec::with_capacity(banks.len());
        for bank in banks.iter().rev() {
            let mut next = Vec::with_capacity(d);
            let mut det = Vec::with_capacity(d);
            for c in &cur {
                let (a, b) = bank.analyse(c)?;
                next.push(a);
                det.push(b);
            }
            details_rev.push(det);
            cur = next;
        }
        details_rev.reverse();
        Ok(Self { degree, domain, coarse_level: coarsest, coarse: cur, details: details_rev, metric, banks, reference: None })
    }

    /// Finest level `J = j₀ + number of detail levels`.
    pub fn finest_level(&self) -> usize {
        self.coarse_level + self.details.len()
    }

    /// Number of coordinates `d` of the dual curve.
    pub fn coordinates(&self) -> usize {
        self.coarse.len()
    }

    /// The dyadic space `V_level`.
    ///
    /// # Errors
    /// As [`dyadic_space`].
    pub fn space(&self, level: usize) -> Result<SplineSpace> {
        dyadic_space(self.degree, level, self.domain.0, self.domain.1)
    }

    /// The filter bank between `level` and `level + 1` (`j₀ ≤ level < J`).
    pub fn bank(&self, level: usize) -> Option<&FilterBank> {
        level.checked_sub(self.coarse_level).and_then(|i| self.banks.get(i))
    }

    /// Coefficients at `level` (`j₀ ≤ level ≤ J`): synthesis `c_{j+1} = P_j c_j + Q_j d_j`
    /// with the details of all levels below `level`, i.e. the `M`-orthogonal projection
    /// of the finest curve onto `V_level`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for a level outside `[j₀, J]`, [`Error::DimensionMismatch`]
    /// if the public fields were edited inconsistently.
    pub fn coefficients(&self, level: usize) -> Result<Vec<Vec<f64>>> {
        if level < self.coarse_level || level > self.finest_level() {
            return Err(Error::InvalidSpace(format!("level {level} outside the decomposition's levels [{}, {}]", self.coarse_level, self.finest_level())));
        }
        let mut cur = self.coarse.clone();
        for (bank, det) in self.banks.iter().zip(&self.details).take(level - self.coarse_level) {
            if det.len() != cur.len() {
                return Err(Error::DimensionMismatch { what: "detail coordinates", expected: cur.len(), got: det.len() });
            }
            cur = cur.iter().zip(det).map(|(c, d)| bank.synthesise(c, d)).collect::<Result<_>>()?;
        }
        Ok(cur)
    }

    /// The type-(3) surface at `level`; at `J` it reproduces the decomposed surface
    /// (to rounding).
    ///
    /// # Errors
    /// As [`Multires::coefficients`]; [`Error::DimensionMismatch`] if `d ≠ 2`.
    pub fn reconstruct(&self, level: usize) -> Result<DevelopableType3> {
        if self.coordinates() != 2 {
            return Err(Error::DimensionMismatch { what: "dual curve coordinates (type 3)", expected: 2, got: self.coordinates() });
        }
        let mut c = self.coefficients(level)?;
        let u1 = c.pop().unwrap_or_default();
        let u0 = c.pop().unwrap_or_default();
        DevelopableType3::try_new(self.space(level)?, u0, u1)
    }

    /// The type-(2) surface at `level`.
    ///
    /// # Errors
    /// As [`Multires::coefficients`]; [`Error::DimensionMismatch`] if `d ≠ 3`.
    pub fn reconstruct_type2(&self, level: usize) -> Result<DevelopableType2> {
        if self.coordinates() != 3 {
            return Err(Error::DimensionMismatch { what: "dual curve coordinates (type 2)", expected: 3, got: self.coordinates() });
        }
        let c = self.coefficients(level)?;
        DevelopableType2::try_new(self.space(level)?, c[0].clone(), c[1].clone(), c[2].clone())
    }

    /// `‖Σᵢ ψᵢ dᵢ‖_M` for each detail level `j₀ … J−1`. The wavelets are orthonormal in
    /// L2(dt), so `‖·‖²_M = Σᵢ dᵢᵀ M dᵢ`.
    pub fn detail_norms(&self) -> Vec<f64> {
        self.details
            .iter()
            .map(|det| {
                let n = det.first().map_or(0, |v| v.len());
                let mut s = 0.0;
                for i in 0..n {
                    for (p, dp) in det.iter().enumerate() {
                        for (r, dr) in det.iter().enumerate() {
                            s += dp[i] * self.metric[p][r] * dr[i];
                        }
                    }
                }
                s.max(0.0).sqrt()
            })
            .collect()
    }

    /// `√F2` between the surface at `level` and the finest one (eq. 10 with the fixed
    /// measure): by orthogonality the root of the sum of squared detail norms above.
    pub fn distance_to_finest(&self, level: usize) -> f64 {
        let skip = level.saturating_sub(self.coarse_level);
        self.detail_norms().iter().skip(skip).map(|v| v * v).sum::<f64>().sqrt()
    }

    /// The reference surface for deviations: the surface given to
    /// [`Multires::decompose`] / [`Multires::decompose_projected`] (type 3 only).
    pub fn reference(&self) -> Option<&DevelopableType3> {
        self.reference.as_ref()
    }

    /// Sampled Euclidean deviation of `surface` from the reference: the largest
    /// distance from points of the reference on the slab `x ∈ x_range` (5 abscissae, 8
    /// parameters per span of the finer space) to `surface` ([`foot_point`]).
    ///
    /// # Errors
    /// [`Error::Geometry`] without a reference surface (type 2).
    pub fn deviation_from_reference(&self, surface: &DevelopableType3, x_range: (f64, f64)) -> Result<f64> {
        let r = self.reference.as_ref().ok_or_else(|| Error::Geometry("no type-(3) reference surface".into()))?;
        let (lo, hi) = r.space().domain();
        let spans = (1usize << self.finest_level()).max(r.space().spans().len());
        let m = 8 * spans;
        let mut dev = 0.0f64;
        for i in 0..=m {
            let t = lo + (hi - lo) * i as f64 / m as f64;
            for j in 0..=4 {
                let x = x_range.0 + (x_range.1 - x_range.0) * j as f64 / 4.0;
                let p = r.point(t, x);
                dev = dev.max(foot_point(surface, &p, t).1);
            }
        }
        Ok(dev)
    }

    /// Picks the coarsest level whose surface deviates less than `tol` (Euclidean, model
    /// units) from the reference surface on the slab `x ∈ x_range`, trying levels from
    /// `j₀` upwards; if none does, returns the finest with `within_tolerance = false`
    /// (possible only when a projection error already exceeds `tol`).
    ///
    /// # Errors
    /// [`Error::Geometry`] for a non-positive or non-finite `tol`, an empty slab, or
    /// without a reference surface.
    pub fn truncate_to_tolerance(&self, tol: f64, x_range: (f64, f64)) -> Result<Truncation> {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(Error::Geometry(format!("tolerance {tol} must be positive")));
        }
        if !(x_range.0.is_finite() && x_range.1.is_finite()) {
            return Err(Error::Geometry("slab bounds are not finite".into()));
        }
        let mut tried = Vec::new();
        let mut last = None;
        for level in self.coarse_level..=self.finest_level() {
            let s = self.reconstruct(level)?;
            let dev = self.deviation_from_reference(&s, x_range)?;
            tried.push((level, dev));
            if dev < tol {
                return Ok(Truncation { level, surface: s, deviation: dev, within_tolerance: true, tried });
            }
            last = Some((level, s, dev));
        }
        let (level, surface, deviation) = last.ok_or_else(|| Error::Geometry("no levels".into()))?;
        Ok(Truncation { level, surface, deviation, within_tolerance: false, tried })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dyadic_spaces_are_detected_and_nested() {
        let s = dyadic_space(3, 3, -1.0, 2.0).unwrap();
        assert_eq!(s.dim(), 8 + 3);
        assert_eq!(dyadic_level(&s), Some(3));
        assert_eq!(dyadic_level(&SplineSpace::uniform(3, 10, 0.0, 1.0).unwrap()), None);
        assert_eq!(dyadic_level(&dyadic_space(2, 0, 0.0, 1.0).unwrap()), Some(0));
        // P reproduces the coarse functions on the fine space
        let p = refinement_matrix(3, 2, -1.0, 2.0).unwrap();
        let c = dyadic_space(3, 2, -1.0, 2.0).unwrap();
        let f = dyadic_space(3, 3, -1.0, 2.0).unwrap();
        let coef: Vec<f64> = (0..c.dim()).map(|i| (i as f64 * 0.9).sin()).collect();
        let fine: Vec<f64> = (0..f.dim()).map(|r| (0..c.dim()).map(|i| p[(r, i)] * coef[i]).sum()).collect();
        for i in 0..=40 {
            let t = -1.0 + 3.0 * i as f64 / 40.0;
            assert!((c.eval(&coef, t) - f.eval(&fine, t)).abs() < 1e-14);
        }
    }

    #[test]
    fn gram_matrix_matches_inner_product() {
        let s = dyadic_space(3, 2, 0.0, 2.0).unwrap();
        let g = gram_matrix(&s);
        let e = |i: usize| -> Vec<f64> { (0..s.dim()).map(|r| if r == i { 1.0 } else { 0.0 }).collect() };
        let m = vec![vec![1.0]];
        let v = inner_product(&s, &[e(2)], &[e(3)], &m).unwrap();
        assert!((v - g[(2, 3)]).abs() < 1e-15);
        // partition of unity: Σ G = domain length
        assert!((g.sum() - 2.0).abs() < 1e-14);
    }
}
