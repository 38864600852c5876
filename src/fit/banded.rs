//! Symmetric positive definite banded systems: Cholesky in band storage, O(n·b²).
//!
//! The normal equations of F1/F2/F3 are block-banded (band k + 1 in control planes,
//! MATH.md §4); in scalar unknowns with two coefficients per control plane the
//! half-bandwidth is `2k + 1`.
use crate::error::{Error, Result};

/// A symmetric matrix stored by its lower band: `data[i][d] = A[i][i − d]`, `d ≤ bw`.
#[derive(Clone, Debug)]
pub struct BandedSym {
    n: usize,
    bw: usize,
    data: Vec<f64>,
}

impl BandedSym {
    /// A zero matrix of size `n` with half-bandwidth `bw`.
    pub fn zeros(n: usize, bw: usize) -> Self {
        Self { n, bw, data: vec![0.0; n * (bw + 1)] }
    }
    /// Size.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.bw
    }
    /// The band storage, rows of width `bw + 1`: entry `A[i][i − d]` is at
    /// `i·(bw + 1) + d`. For assembly loops that write whole blocks.
    pub(crate) fn band_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }
    /// Adds `v` to `A[i][j]` (and so to `A[j][i]`); entries outside the band are an error
    /// of the caller and are ignored in release builds.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(i - j <= self.bw, "entry outside the band");
        if i - j <= self.bw {
            self.data[i * (self.bw + 1) + (i - j)] += v;
        }
    }
    /// `A[i][j]`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.bw {
            0.0
        } else {
            self.data[i * (self.bw + 1) + (i - j)]
        }
    }
    fn set(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        self.data[i * (self.bw + 1) + (i - j)] = v;
    }
    /// `y = A x`.
    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for i in 0..self.n {
            for d in 0..=self.bw.min(i) {
                let j = i - d;
                let a = self.data[i * (self.bw + 1) + d];
                y[i] += a * x[j];
                if d > 0 {
                    y[j] += a * x[i];
                }
            }
        }
        y
    }
    /// Largest diagonal entry.
    pub fn max_diag(&self) -> f64 {
        (0..self.n).map(|i| self.get(i, i)).fold(0.0, f64::max)
    }
    /// Fixes unknown `i` to `value`: moves its column to the right-hand side `b` and
    /// replaces its row and column by the identity.
    pub fn fix(&mut self, b: &mut [f64], i: usize, value: f64) {
        let lo = i.saturating_sub(self.bw);
        let hi = (i + self.bw).min(self.n - 1);
        for j in lo..=hi {
            if j != i {
                b[j] -= self.get(j, i) * value;
                self.set(j, i, 0.0);
            }
        }
        let s = self.max_diag().max(1.0);
        self.set(i, i, s);
        b[i] = s * value;
    }
    /// Solves `A x = b` by banded Cholesky. Returns the solution and the smallest
    /// pivot ratio `min Lᵢᵢ²` of the Jacobi-scaled matrix (a cheap conditioning
    /// indicator).
    ///
    /// The factorisation is of `D A D`, `D = diag(Aᵢᵢ^{-1/2})`: the unknowns of a
    /// type-(3) fit mix lengths (`u₀`) and slopes (`u₁`), whose normal-equation
    /// entries differ by the square of the model size, so a pivot test relative to
    /// the largest diagonal entry would call a model of 1e6 mm singular. After the
    /// scaling every diagonal entry is 1 and the test does not depend on units.
    ///
    /// # Errors
    /// [`Error::Singular`] when a pivot is not positive beyond rounding.
    pub fn solve(&self, b: &[f64]) -> Result<(Vec<f64>, f64)> {
        let n = self.n;
        let bw = self.bw;
        let w = bw + 1;
        let scale = self.max_diag();
        if !(scale > 0.0) || !scale.is_finite() {
            return Err(Error::Singular("the normal matrix is zero or not finite".into()));
        }
        let mut dscale = vec![0.0; n];
        for (i, d) in dscale.iter_mut().enumerate() {
            let a = self.get(i, i);
            if !(a > 0.0) || !a.is_finite() {
                return Err(Error::Singular(format!("pivot {i} of {n} is {a:.3e} (matrix scale {scale:.3e}): the data do not determine all coefficients")));
            }
            *d = 1.0 / a.sqrt();
        }
        let mut l = self.data.clone();
        for i in 0..n {
            for dd in 0..=bw.min(i) {
                l[i * w + dd] *= dscale[i] * dscale[i - dd];
            }
        }
        let mut min_ratio = f64::INFINITY;
        for i in 0..n {
            let j0 = i.saturating_sub(bw);
            for j in j0..=i {
                let mut s = l[i * w + (i - j)];
                let k0 = j0.max(j.saturating_sub(bw));
                for k in k0..j {
                    s -= l[i * w + (i - k)] * l[j * w + (j - k)];
                }
                if j == i {
                    if !(s > 1e-14) {
                        return Err(Error::Singular(format!(
                            "pivot {i} of {n} is {:.3e} (matrix scale {scale:.3e}): the data do not determine all coefficients",
                            s / (dscale[i] * dscale[i])
                        )));
                    }
                    min_ratio = min_ratio.min(s);
                    l[i * w] = s.sqrt();
                } else {
                    l[i * w + (i - j)] = s / l[j * w];
                }
            }
        }
        let mut y: Vec<f64> = b.iter().zip(&dscale).map(|(v, d)| v * d).collect();
        for i in 0..n {
            let mut s = y[i];
            for k in i.saturating_sub(bw)..i {
                s -= l[i * w + (i - k)] * y[k];
            }
            y[i] = s / l[i * w];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..=(i + bw).min(n - 1) {
                s -= l[k * w + (k - i)] * y[k];
            }
            y[i] = s / l[i * w];
        }
        for (v, d) in y.iter_mut().zip(&dscale) {
            *v *= d;
        }
        Ok((y, min_ratio))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_banded_spd_system_against_dense() {
        let n = 30;
        let bw = 5;
        let mut a = BandedSym::zeros(n, bw);
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(bw)..=i {
                let v = if i == j { 10.0 + i as f64 } else { ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6 };
                a.add(i, j, v);
                dense[(i, j)] = v;
                dense[(j, i)] = v;
            }
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let (x, _) = a.solve(&b).unwrap();
        let xd = dense.clone().cholesky().unwrap().solve(&nalgebra::DVector::from_vec(b.clone()));
        for i in 0..n {
            assert!((x[i] - xd[i]).abs() < 1e-12);
        }
        let ax = a.mul(&x);
        for i in 0..n {
            assert!((ax[i] - b[i]).abs() < 1e-12);
        }
        let mut a2 = a.clone();
        let mut b2 = b.clone();
        a2.fix(&mut b2, 4, 0.25);
        let (x2, _) = a2.solve(&b2).unwrap();
        assert!((x2[4] - 0.25).abs() < 1e-14);
        assert!(BandedSym::zeros(3, 1).solve(&[1.0, 2.0, 3.0]).is_err());
        // unknowns of very different units (a length of 1e7 and a slope): D A D with
        // D = diag(1e7, 1, 1e7, 1, …) is as well posed as A, and x = D⁻¹ x_A
        let d: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1e7 } else { 1.0 }).collect();
        let mut ad = BandedSym::zeros(n, bw);
        for i in 0..n {
            for j in i.saturating_sub(bw)..=i {
                ad.add(i, j, a.get(i, j) * d[i] * d[j]);
            }
        }
        let bd: Vec<f64> = b.iter().zip(&d).map(|(v, s)| v * s).collect();
        let (xs, ratio) = ad.solve(&bd).unwrap();
        assert!(ratio > 1e-3, "{ratio}");
        for i in 0..n {
            assert!((xs[i] * d[i] - x[i]).abs() < 1e-12 * x[i].abs().max(1.0), "{i}: {} vs {}", xs[i] * d[i], x[i]);
        }
    }
}
