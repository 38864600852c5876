//! The degree-(1,k) tensor-product B-spline patch of a developable surface
//! (Lemma 2 and Corollary 3 of the paper; MATH.md §2).
//!
//! `S(s, t) = (1 − s)·C_a(t) + s·C_b(t)`, `s ∈ [0, 1]`, where `C_a`, `C_b` are
//! B-spline curves of degree k on one common clamped knot vector.

/// Dunavant's 7-point rule, exact for polynomials of degree 5 on a triangle:
/// barycentric points and weights (summing to 1).
pub const DUNAVANT_7: [([f64; 3], f64); 7] = {
    const A: f64 = 0.059_715_871_789_770;
    const B: f64 = 0.470_142_064_105_115;
    const C: f64 = 0.797_426_985_353_087;
    const D: f64 = 0.101_286_507_323_456;
    [
        ([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], 0.225),
        ([A, B, B], 0.132_394_152_788_506),
        ([B, A, B], 0.132_394_152_788_506),
        ([B, B, A], 0.132_394_152_788_506),
        ([C, D, D], 0.125_939_180_544_827),
        ([D, C, D], 0.125_939_180_544_827),
        ([D, D, C], 0.125_939_180_544_827),
    ]
};

/// A ruled tensor-product B-spline patch of degree (1, k): two B-spline curves
/// on one knot vector joined by straight lines.
///
/// In `s` the patch has degree 1 with knots `[0, 0, 1, 1]`; in `t` it has degree
/// `degree` with the full clamped knot vector `knots` (length `poles_a.len() + degree + 1`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RuledPatch {
    /// degree k in t
    pub degree: usize,
    /// full clamped knot vector in t (end knots with multiplicity k + 1)
    pub knots: Vec<f64>,
    /// control points of the boundary curve at s = 0 (C_a)
    pub poles_a: Vec<[f64; 3]>,
    /// control points of the boundary curve at s = 1 (C_b)
    pub poles_b: Vec<[f64; 3]>,
}

use crate::bspline::{gauss_legendre, SplineSpace};
use crate::error::Result;
use crate::geom::{cross, dot};

impl RuledPatch {
    fn space(&self) -> Result<SplineSpace> {
        SplineSpace::try_new(self.degree, self.knots.clone())
    }
    fn curve_ders(&self, poles: &[[f64; 3]], t: f64, nd: usize) -> Vec<[f64; 3]> {
        let Ok(sp) = self.space() else { return vec![[f64::NAN; 3]; nd + 1] };
        let (first, b) = sp.basis_ders(t, nd);
        b.iter()
            .map(|row| {
                let mut p = [0.0; 3];
                for (j, n) in row.iter().enumerate() {
                    for (k, pk) in p.iter_mut().enumerate() {
                        *pk += n * poles[first + j][k];
                    }
                }
                p
            })
            .collect()
    }
    /// Parameter domain in t.
    pub fn t_domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.knots.len() - self.degree - 1])
    }
    /// `S(s, t) = (1 − s) C_a(t) + s C_b(t)`.
    pub fn eval(&self, s: f64, t: f64) -> [f64; 3] {
        let a = self.curve_ders(&self.poles_a, t, 0)[0];
        let b = self.curve_ders(&self.poles_b, t, 0)[0];
        [0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k])
    }
    /// `(S, S_s, S_t, S_st, S_tt)` at `(s, t)`.
    pub fn derivatives(&self, s: f64, t: f64) -> [[f64; 3]; 5] {
        let a = self.curve_ders(&self.poles_a, t, 2);
        let b = self.curve_ders(&self.poles_b, t, 2);
        let mix = |d: usize| [0, 1, 2].map(|k| (1.0 - s) * a[d][k] + s * b[d][k]);
        let diff = |d: usize| [0, 1, 2].map(|k| b[d][k] - a[d][k]);
        [mix(0), diff(0), mix(1), diff(1), mix(2)]
    }
    /// Gaussian curvature from the patch's own derivatives. For a ruled patch
    /// `S_ss = 0`, so `K = −M²/(EG − F²)` with `M = S_st·n`.
    pub fn gaussian_curvature(&self, s: f64, t: f64) -> f64 {
        let [_, ss, st, sst, _] = self.derivatives(s, t);
        let n = cross(ss, st);
        let w2 = dot(n, n);
        if w2 == 0.0 {
            return f64::NAN;
        }
        let m = dot(sst, n) / w2.sqrt();
        -m * m / w2
    }
    /// Largest extent of the control net (a length scale for relative tolerances).
    pub fn size(&self) -> f64 {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in self.poles_a.iter().chain(&self.poles_b) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()
    }
    /// Area `∫∫ |S_s × S_t| ds dt` by Gauss–Legendre quadrature, `order` nodes per
    /// knot span in t and in s. The integrand is the square root of a polynomial, so
    /// this converges fast but is not exact; `area_adaptive` checks convergence.
    pub fn area(&self, order: usize) -> f64 {
        let (x, w) = gauss_legendre(order);
        let mut total = 0.0;
        for win in self.knots.windows(2) {
            let (t0, t1) = (win[0], win[1]);
            if t1 <= t0 {
                continue;
            }
            for (xt, wt) in x.iter().zip(&w) {
                let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * xt;
                for (xs, ws) in x.iter().zip(&w) {
                    let s = 0.5 + 0.5 * xs;
                    let d = self.derivatives(s, t);
                    let n = cross(d[1], d[2]);
                    total += wt * ws * 0.25 * (t1 - t0) * dot(n, n).sqrt();
                }
            }
        }
        total
    }
    /// Area with spans subdivided until two successive estimates agree to `rel_tol`.
    /// Returns `(area, estimated error)`.
    pub fn area_adaptive(&self, rel_tol: f64) -> (f64, f64) {
        let mut sub = self.clone();
        let mut prev = sub.area(8);
        for _ in 0..8 {
            sub = sub.subdivided();
            let a = sub.area(8);
            let err = (a - prev).abs();
            if err <= rel_tol * a.abs() {
                return (a, err);
            }
            prev = a;
        }
        (prev, f64::NAN)
    }
    /// Area of the part of the patch over triangles in its `(s, t)` domain (a trimmed
    /// face), `∫∫ |S_s × S_t| ds dt` by the 7-point degree-5 rule on each triangle.
    /// The integrand is smooth, so for triangles small against the patch's curvature
    /// the error is far below the sampling error of the trim itself.
    pub fn area_over_triangles(&self, st: &[[f64; 2]], triangles: &[[u32; 3]]) -> f64 {
        let pts = DUNAVANT_7;
        let mut total = 0.0;
        for tri in triangles {
            let Some(p) = tri.iter().map(|&i| st.get(i as usize).copied()).collect::<Option<Vec<_>>>() else { continue };
            let jac = ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1])).abs() * 0.5;
            if jac == 0.0 {
                continue;
            }
            for (b, w) in &pts {
                let s = b[0] * p[0][0] + b[1] * p[1][0] + b[2] * p[2][0];
                let t = b[0] * p[0][1] + b[1] * p[1][1] + b[2] * p[2][1];
                let d = self.derivatives(s, t);
                let n = cross(d[1], d[2]);
                total += w * jac * dot(n, n).sqrt();
            }
        }
        total
    }

    /// The same patch with a knot inserted in the middle of every span (exact).
    pub fn subdivided(&self) -> RuledPatch {
        let Ok(mut sp) = self.space() else { return self.clone() };
        let mids: Vec<f64> = self.knots.windows(2).filter(|w| w[1] > w[0]).map(|w| 0.5 * (w[0] + w[1])).collect();
        let mut rows: [Vec<Vec<f64>>; 2] =
            [(0..3).map(|k| self.poles_a.iter().map(|p| p[k]).collect()).collect(), (0..3).map(|k| self.poles_b.iter().map(|p| p[k]).collect()).collect()];
        for m in mids {
            let mut next = sp.clone();
            for row in rows.iter_mut() {
                for c in row.iter_mut() {
                    if let Ok((ns, nc)) = sp.insert_knot(c, m) {
                        *c = nc;
                        next = ns;
                    }
                }
            }
            sp = next;
        }
        let to_pts = |r: &Vec<Vec<f64>>| (0..r[0].len()).map(|i| [r[0][i], r[1][i], r[2][i]]).collect();
        RuledPatch { degree: self.degree, knots: sp.knots().to_vec(), poles_a: to_pts(&rows[0]), poles_b: to_pts(&rows[1]) }
    }
    /// The patch moved by the rigid motion `p ↦ R p + o` (exact: B-splines are affinely invariant).
    pub fn transformed(&self, rotation: &[[f64; 3]; 3], origin: &[f64; 3]) -> RuledPatch {
        let f = |p: &[f64; 3]| [0, 1, 2].map(|i| origin[i] + (0..3).map(|j| rotation[i][j] * p[j]).sum::<f64>());
        RuledPatch {
            degree: self.degree,
            knots: self.knots.clone(),
            poles_a: self.poles_a.iter().map(f).collect(),
            poles_b: self.poles_b.iter().map(f).collect(),
        }
    }
}
