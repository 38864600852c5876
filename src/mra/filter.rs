//! A two-scale filter bank built from a refinement matrix and a Gram matrix.
//!
//! Given nested spaces `V_j ⊂ V_{j+1}` with bases `Φ_j`, `Φ_{j+1}`, the refinement
//! matrix `P_j` expresses the coarse basis in the fine one, `Φ_j = Φ_{j+1} P_j`, and
//! `G_{j+1} = ⟨Φ_{j+1}, Φ_{j+1}⟩` is the fine Gram matrix. The wavelet space
//! `W_j = V_{j+1} ⊖ V_j` is spanned by `Ψ_j = Φ_{j+1} Q_j` where the columns of `Q_j`
//! span the null space of `P_jᵀ G_{j+1}` (orthogonality to every coarse function).
//!
//! Here `Q_j` is an orthonormal basis of that null space in the `G_{j+1}` inner
//! product: a Householder QR of `G_{j+1} P_j` gives a Euclidean orthonormal
//! complement, which a Cholesky factor of its Gram matrix turns into
//! `Q_jᵀ G_{j+1} Q_j = I`. The analysis filters are then
//! - `A_j = (P_jᵀ G_{j+1} P_j)⁻¹ P_jᵀ G_{j+1}` (the orthogonal projection onto `V_j`),
//! - `B_j = Q_jᵀ G_{j+1}` (the detail coefficients),
//!
//! and `[A_j; B_j]` is the inverse of `[P_j  Q_j]`: analysis followed by synthesis is
//! the identity to rounding. The wavelets are orthonormal, so the squared norm of a
//! detail function is the sum of squares of its coefficients.
//!
//! The matrices are dense (the orthonormal wavelets have global support, with
//! exponential decay); cost per level is `O(n³)` for the set-up and `O(n²)` per
//! transform, fine up to about a thousand coefficients.
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Analysis and synthesis filters between two nested spaces (see the module docs).
#[derive(Clone, Debug)]
pub struct FilterBank {
    p: DMatrix<f64>,
    q: DMatrix<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    gram_fine: DMatrix<f64>,
    gram_coarse: DMatrix<f64>,
}

impl FilterBank {
    /// Builds the filters from the refinement matrix `p` (`n₁ × n₀`, `Φ_j = Φ_{j+1} P`)
    /// and the fine Gram matrix `gram_fine` (`n₁ × n₁`, symmetric positive definite).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for inconsistent shapes, [`Error::NonFinite`] for
    /// NaN entries, [`Error::Singular`] when the Gram matrix is not positive definite
    /// or `P` does not have full column rank.
    pub fn from_refinement(p: DMatrix<f64>, gram_fine: DMatrix<f64>) -> Result<Self> {
        let (n1, n0) = p.shape();
        if gram_fine.nrows() != n1 || gram_fine.ncols() != n1 {
            return Err(Error::DimensionMismatch { what: "fine Gram matrix", expected: n1, got: gram_fine.nrows() });
        }
        if n0 > n1 {
            return Err(Error::DimensionMismatch { what: "refinement matrix columns", expected: n1, got: n0 });
        }
        if p.iter().chain(gram_fine.iter()).any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("filter bank matrices".into()));
        }
        let gram_fine = symmetrised(&gram_fine);
        let gp = &gram_fine * &p;
        let gram_coarse = symmetrised(&(p.transpose() * &gp));
        let chol0 = gram_coarse.clone().cholesky().ok_or_else(|| Error::Singular("coarse Gram matrix PᵀGP is not positive definite".into()))?;
        let a = chol0.solve(&gp.transpose());
        // Euclidean orthonormal complement of range(G P) = null(Pᵀ G)
        let qr = gp.clone().qr();
        let mut qt = DMatrix::<f64>::identity(n1, n1);
        qr.q_tr_mul(&mut qt);
        let q2 = qt.transpose().columns(n0, n1 - n0).into_owned();
        // G-orthonormalise: Q = Q₂ L⁻ᵀ with L Lᵀ = Q₂ᵀ G Q₂
        let s = symmetrised(&(q2.transpose() * &gram_fine * &q2));
        let q = if n1 > n0 {
            let l = s.cholesky().ok_or_else(|| Error::Singular("wavelet Gram matrix is not positive definite".into()))?.l();
            let x = l.solve_lower_triangular(&q2.transpose()).ok_or_else(|| Error::Singular("wavelet Gram factor is singular".into()))?;
            x.transpose()
        } else {
            DMatrix::zeros(n1, 0)
        };
        let b = q.transpose() * &gram_fine;
        // full column rank of P: the coarse Gram matrix must be well conditioned enough
        // that A P = I holds
        let ap = &a * &p;
        let err = (ap - DMatrix::<f64>::identity(n0, n0)).amax();
        if !(err < 1e-8) {
            return Err(Error::Singular(format!("refinement matrix is rank deficient (‖AP − I‖ = {err:.3e})")));
        }
        Ok(Self { p, q, a, b, gram_fine, gram_coarse })
    }

    /// Dimension of the coarse space `n₀`.
    pub fn coarse_dim(&self) -> usize {
        self.p.ncols()
    }
    /// Dimension of the fine space `n₁`.
    pub fn fine_dim(&self) -> usize {
        self.p.nrows()
    }
    /// Number of wavelets `n₁ − n₀`.
    pub fn detail_dim(&self) -> usize {
        self.q.ncols()
    }
    /// Refinement (scaling synthesis) matrix `P_j`, `n₁ × n₀`.
    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }
    /// Wavelet synthesis matrix `Q_j`, `n₁ × (n₁ − n₀)`, with `Q_jᵀ G_{j+1} P_j = 0`
    /// and `Q_jᵀ G_{j+1} Q_j = I`.
    pub fn q(&self) -> &DMatrix<f64> {
        &self.q
    }
    /// Scaling analysis matrix `A_j = (PᵀGP)⁻¹PᵀG`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// Wavelet analysis matrix `B_j = QᵀG`.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// Fine Gram matrix `G_{j+1}`.
    pub fn gram_fine(&self) -> &DMatrix<f64> {
        &self.gram_fine
    }
    /// Coarse Gram matrix `G_j = PᵀG_{j+1}P`.
    pub fn gram_coarse(&self) -> &DMatrix<f64> {
        &self.gram_coarse
    }

    /// Splits fine coefficients into coarse and detail coefficients:
    /// `c_j = A_j c_{j+1}`, `d_j = B_j c_{j+1}`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `fine` has the wrong length.
    pub fn analyse(&self, fine: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        if fine.len() != self.fine_dim() {
            return Err(Error::DimensionMismatch { what: "fine coefficients", expected: self.fine_dim(), got: fine.len() });
        }
        let f = DVector::from_column_slice(fine);
        let c = &self.a * &f;
        let d = &self.b * &f;
        Ok((c.iter().copied().collect(), d.iter().copied().collect()))
    }

    /// Joins coarse and detail coefficients: `c_{j+1} = P_j c_j + Q_j d_j`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if a slice has the wrong length.
    pub fn synthesise(&self, coarse: &[f64], detail: &[f64]) -> Result<Vec<f64>> {
        if coarse.len() != self.coarse_dim() {
            return Err(Error::DimensionMismatch { what: "coarse coefficients", expected: self.coarse_dim(), got: coarse.len() });
        }
        if detail.len() != self.detail_dim() {
            return Err(Error::DimensionMismatch { what: "detail coefficients", expected: self.detail_dim(), got: detail.len() });
        }
        let c = DVector::from_column_slice(coarse);
        let d = DVector::from_column_slice(detail);
        let f = &self.p * c + &self.q * d;
        Ok(f.iter().copied().collect())
    }

    /// Refines coarse coefficients without details: `P_j c_j`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `coarse` has the wrong length.
    pub fn refine(&self, coarse: &[f64]) -> Result<Vec<f64>> {
        self.synthesise(coarse, &vec![0.0; self.detail_dim()])
    }
}

fn symmetrised(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn haar_like_bank_is_perfect_reconstruction() {
        // piecewise constants on 2 → 4 cells of width 1/4: P duplicates, G = I/4
        let p = DMatrix::from_row_slice(4, 2, &[1., 0., 1., 0., 0., 1., 0., 1.]);
        let g = DMatrix::<f64>::identity(4, 4) * 0.25;
        let fb = FilterBank::from_refinement(p, g).unwrap();
        assert_eq!(fb.detail_dim(), 2);
        let orth = fb.q().transpose() * fb.gram_fine() * fb.p();
        assert!(orth.amax() < 1e-15);
        let f = [1.0, 3.0, -2.0, 5.0];
        let (c, d) = fb.analyse(&f).unwrap();
        assert!((c[0] - 2.0).abs() < 1e-15 && (c[1] - 1.5).abs() < 1e-15);
        let r = fb.synthesise(&c, &d).unwrap();
        for (x, y) in r.iter().zip(&f) {
            assert!((x - y).abs() < 1e-14);
        }
        assert!(fb.analyse(&[1.0]).is_err());
    }
}
