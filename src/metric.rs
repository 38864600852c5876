//! Distances between planes over a measure (paper §4.1, MATH.md §3).
//!
//! For planes written as graphs `z = u₀ + u₁x + u₂y` and a positive measure μ on the
//! xy-plane, (6): `d_μ(U₁, U₂) = ‖Δu₀ + Δu₁x + Δu₂y‖_{L²(μ)}`, so
//! `d_μ² = Δᵀ M_μ Δ` with the moment matrix `M_μ = ∫ (1, x, y)ᵀ(1, x, y) dμ`.
//! Lemma 4: `d_μ` is a metric iff μ is not concentrated on a line, iff `M_μ` is
//! positive definite. For type (3) the y-slopes of the two planes agree (`Δu₂ = 0`),
//! so only the 2×2 block on `(1, x)` enters the fit.
use crate::error::{Error, Result};
use crate::tolerance::DEGENERATE_REL;

/// The moment matrix `M_μ` of a measure on the xy-plane, defining the plane metric d_μ (eq. 6).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlaneMetric {
    /// `M[i][j] = ∫ φᵢ φⱼ dμ` with `φ = (1, x, y)`
    pub m: [[f64; 3]; 3],
}

impl PlaneMetric {
    /// The zero measure.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Point masses `Σ wⱼ δ(xⱼ, yⱼ)` (eq. 8); `weights = None` means unit masses.
    pub fn point_masses(points: &[[f64; 2]], weights: Option<&[f64]>) -> Self {
        let mut m = [[0.0; 3]; 3];
        for (i, p) in points.iter().enumerate() {
            let w = weights.map_or(1.0, |w| w[i]);
            let f = [1.0, p[0], p[1]];
            for a in 0..3 {
                for b in 0..3 {
                    m[a][b] += w * f[a] * f[b];
                }
            }
        }
        Self { m }
    }

    /// Lebesgue measure on a polygon (eq. 7), closed form by Green's theorem: area,
    /// first and second moments. The polygon is closed implicitly; either orientation.
    pub fn polygon(poly: &[[f64; 2]]) -> Self {
        let n = poly.len();
        let (mut a, mut cx, mut cy, mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let [x0, y0] = poly[i];
            let [x1, y1] = poly[(i + 1) % n];
            let c = x0 * y1 - x1 * y0;
            a += c;
            cx += (x0 + x1) * c;
            cy += (y0 + y1) * c;
            xx += (x0 * x0 + x0 * x1 + x1 * x1) * c;
            yy += (y0 * y0 + y0 * y1 + y1 * y1) * c;
            xy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * c;
        }
        let s = if a < 0.0 { -1.0 } else { 1.0 };
        let (a, cx, cy, xx, xy, yy) = (s * a / 2.0, s * cx / 6.0, s * cy / 6.0, s * xx / 12.0, s * xy / 24.0, s * yy / 12.0);
        Self { m: [[a, cx, cy], [cx, xx, xy], [cy, xy, yy]] }
    }

    /// `self + w·other` (weighted sums of measures).
    pub fn add_scaled(&self, other: &PlaneMetric, w: f64) -> Self {
        let mut m = self.m;
        for (row, orow) in m.iter_mut().zip(&other.m) {
            for (v, o) in row.iter_mut().zip(orow) {
                *v += w * o;
            }
        }
        Self { m }
    }

    /// The measure scaled by `w`.
    pub fn scaled(&self, w: f64) -> Self {
        Self::zero().add_scaled(self, w)
    }

    /// Total mass `∫ dμ`.
    pub fn mass(&self) -> f64 {
        self.m[0][0]
    }

    /// Squared distance `d_μ(U, V)²` of two graph planes given by `(u₀, u₁, u₂)` (eq. 6).
    ///
    /// ```
    /// use torse::metric::PlaneMetric;
    /// // unit point masses at the corners of the unit square (eq. 8)
    /// let mu = PlaneMetric::point_masses(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], None);
    /// // z = 1 against z = 0: the heights differ by 1 at each of the 4 points
    /// assert_eq!(mu.distance2([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]), 4.0);
    /// // z = x against z = 0: by 0, 1, 0, 1
    /// assert_eq!(mu.distance2([0.0, 1.0, 0.0], [0.0, 0.0, 0.0]), 2.0);
    /// ```
    pub fn distance2(&self, u: [f64; 3], v: [f64; 3]) -> f64 {
        let d = [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        (0..3).map(|i| (0..3).map(|j| d[i] * self.m[i][j] * d[j]).sum::<f64>()).sum()
    }

    /// The 2×2 block on `(1, x)`, all that type (3) needs.
    pub fn block_1x(&self) -> [[f64; 2]; 2] {
        [[self.m[0][0], self.m[0][1]], [self.m[1][0], self.m[1][1]]]
    }

    /// Lemma 4 as a check: `Ok` when `M_μ` is positive definite (relative to its size),
    /// otherwise [`Error::DegenerateRegion`] naming `plane` and the line the measure
    /// is concentrated on.
    ///
    /// The test is made on the Jacobi-scaled matrix `D M D`, `D = diag(m_ii^{-1/2})`
    /// (unit diagonal): definiteness is unchanged by the congruence, and the scaled
    /// matrix does not change when the model is scaled, so a part of 1e-6 mm and one
    /// of 1e6 mm are judged alike (unscaled, `∫x²` and `∫1` differ by the square of
    /// the model size and the eigenvalue ratio would say "degenerate" for both).
    ///
    /// # Errors
    /// [`Error::DegenerateRegion`], or [`Error::NonFinite`] for NaN moments.
    pub fn check(&self, plane: usize) -> Result<()> {
        if self.m.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite(format!("moment matrix of plane {plane}")));
        }
        if !(self.m[0][0] > 0.0) {
            return Err(Error::DegenerateRegion { plane, reason: "the measure is zero".into() });
        }
        // a zero second moment means every point has x = 0 (or y = 0): that line
        for (k, line) in [(1, "x = 0"), (2, "y = 0")] {
            if !(self.m[k][k] > 0.0) {
                return Err(Error::DegenerateRegion { plane, reason: format!("the measure is concentrated on the line {line}") });
            }
        }
        let d = [0, 1, 2].map(|i| 1.0 / self.m[i][i].sqrt());
        let mat = nalgebra::Matrix3::from_fn(|i, j| self.m[i][j] * d[i] * d[j]);
        let eig = mat.symmetric_eigen();
        let (imin, &lmin) = eig.eigenvalues.iter().enumerate().fold((0, &f64::INFINITY), |b, (i, v)| if v < b.1 { (i, v) } else { b });
        let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if lmin <= DEGENERATE_REL * lmax {
            // null vector (c, a, b) of M = D · (null vector of D M D): the measure
            // lives on the line c + a x + b y = 0
            let w = eig.eigenvectors.column(imin);
            let v = [w[0] * d[0], w[1] * d[1], w[2] * d[2]];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let v = v.map(|x| x / l);
            return Err(Error::DegenerateRegion {
                plane,
                reason: format!("the measure is concentrated on the line {:.6} + {:.6}·x + {:.6}·y = 0", v[0], v[1], v[2]),
            });
        }
        Ok(())
    }

    /// Lemma 4 for type (3): only the `(1, x)` block must be definite, i.e. the
    /// measure must not lie on one line `x = const`. Judged on the Jacobi-scaled
    /// block (`1 − (∫x)² / (∫1 ∫x²)`), so the answer does not depend on the model's size.
    ///
    /// # Errors
    /// [`Error::DegenerateRegion`] naming `plane`.
    pub fn check_type3(&self, plane: usize) -> Result<()> {
        let [[a, b], [_, d]] = self.block_1x();
        if !(a.is_finite() && b.is_finite() && d.is_finite()) {
            return Err(Error::NonFinite(format!("moment matrix of plane {plane}")));
        }
        let det = a * d - b * b;
        if a <= 0.0 || !(d > 0.0) || det <= DEGENERATE_REL * a * d {
            let x = if a > 0.0 { b / a } else { f64::NAN };
            return Err(Error::DegenerateRegion { plane, reason: format!("the measure lies on the line x = {x:.6} (type 3 needs spread in x)") });
        }
        Ok(())
    }
}

/// The 2×2 moment matrix `∫_I (1, x)ᵀ(1, x) dx` of an x-interval, used for the
/// generator distance δ_I of eq. (11).
pub fn interval_moments(x0: f64, x1: f64) -> [[f64; 2]; 2] {
    let (a, b) = (x0.min(x1), x0.max(x1));
    let m0 = b - a;
    let m1 = (b * b - a * a) / 2.0;
    let m2 = (b * b * b - a * a * a) / 3.0;
    [[m0, m1], [m1, m2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_moments_match_closed_forms_and_points() {
        // rectangle [1,3] × [0,2]
        let m = PlaneMetric::polygon(&[[1.0, 0.0], [3.0, 0.0], [3.0, 2.0], [1.0, 2.0]]);
        let want = [[4.0, 8.0, 4.0], [8.0, 52.0 / 3.0 * 1.0, 8.0], [4.0, 8.0, 16.0 / 3.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((m.m[i][j] - want[i][j]).abs() < 1e-12, "{i}{j}: {} vs {}", m.m[i][j], want[i][j]);
            }
        }
        // clockwise gives the same
        let mc = PlaneMetric::polygon(&[[1.0, 2.0], [3.0, 2.0], [3.0, 0.0], [1.0, 0.0]]);
        assert_eq!(m, mc);
        // a triangle against a fine point-mass quadrature
        let tri = [[0.0, 0.0], [2.0, 0.5], [0.5, 1.5]];
        let mt = PlaneMetric::polygon(&tri);
        let n = 400;
        let mut pts = Vec::new();
        for i in 0..n {
            for j in 0..n - i {
                let (u, v) = ((i as f64 + 1.0 / 3.0) / n as f64, (j as f64 + 1.0 / 3.0) / n as f64);
                if u + v < 1.0 {
                    pts.push([
                        tri[0][0] + u * (tri[1][0] - tri[0][0]) + v * (tri[2][0] - tri[0][0]),
                        tri[0][1] + u * (tri[1][1] - tri[0][1]) + v * (tri[2][1] - tri[0][1]),
                    ]);
                }
            }
        }
        let area = mt.m[0][0];
        let w = vec![area / pts.len() as f64; pts.len()];
        let mp = PlaneMetric::point_masses(&pts, Some(&w));
        for i in 0..3 {
            for j in 0..3 {
                assert!((mp.m[i][j] - mt.m[i][j]).abs() < 2e-2 * mt.m[i][j].abs().max(0.1));
            }
        }
    }

    #[test]
    fn lemma4_detects_measures_on_a_line() {
        let on_line = PlaneMetric::point_masses(&[[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]], None);
        let e = on_line.check(7).unwrap_err().to_string();
        assert!(e.contains("plane 7") && e.contains("line"), "{e}");
        let spread = PlaneMetric::point_masses(&[[0.0, 1.0], [1.0, 3.0], [2.0, 4.0]], None);
        spread.check(0).unwrap();
        // type 3: points on x = 2 are degenerate, spread in x is enough
        let vertical = PlaneMetric::point_masses(&[[2.0, 0.0], [2.0, 1.0]], None);
        assert!(vertical.check_type3(3).unwrap_err().to_string().contains("x = 2"));
        PlaneMetric::point_masses(&[[1.0, 0.0], [2.0, 0.0]], None).check_type3(0).unwrap();
        assert!(PlaneMetric::zero().check(1).is_err());
        let d = spread.distance2([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]);
        assert!((d - 3.0).abs() < 1e-15);
        // the verdict does not depend on the model's size
        for k in [1e-7, 1e7] {
            let sc = |p: &[[f64; 2]]| p.iter().map(|q| [q[0] * k, q[1] * k]).collect::<Vec<_>>();
            PlaneMetric::point_masses(&sc(&[[0.0, 1.0], [1.0, 3.0], [2.0, 4.0]]), None).check(0).unwrap();
            assert!(PlaneMetric::point_masses(&sc(&[[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]]), None).check(0).is_err());
            PlaneMetric::point_masses(&sc(&[[1.0, 0.0], [2.0, 0.0]]), None).check_type3(0).unwrap();
            assert!(PlaneMetric::point_masses(&sc(&[[2.0, 0.0], [2.0, 1.0]]), None).check_type3(0).is_err());
        }
    }
}
