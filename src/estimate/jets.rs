//! Stage 2, the local jets: weighted least-squares quadrics (or planes)
//! `h = a + bx + cy + dx² + exy + fy²` over a tangent plane. [`local_fit`] takes a
//! centre, a frame normal, a radius and the weighted neighbourhood points and
//! returns a [`LocalFit`] (normal, principal curvatures and direction, predicted
//! errors, residual). The normal equations, the Cholesky inverse and the sandwich
//! covariance run two or four lanes at a time in SSE2 / AVX registers, each lane
//! the same operations in the same order as the scalar code (the same bits).
use super::eigen2::sym2_eigen;
use crate::geom::{add, any_orthogonal, cross, dot, scale, sub, unit};

// ---------------------------------------------------------------------------
// the local fits
// ---------------------------------------------------------------------------

/// Result of one local fit.
#[derive(Clone, Copy, Debug)]
pub(super) struct LocalFit {
    pub(super) normal: [f64; 3],
    pub(super) kappa: [f64; 2],
    pub(super) major_dir: [f64; 3],
    pub(super) kappa_sigma: f64,
    pub(super) normal_sigma: f64,
    pub(super) residual: f64,
}

/// Inverse of a small SPD matrix by Cholesky, with the smallest pivot `lᵢᵢ²`
/// relative to the largest diagonal entry. `None` if not (numerically) positive
/// definite (a pivot below 1e-10 of the largest diagonal entry).
pub(super) fn cholesky_inverse_pivot<const N: usize>(m: &[[f64; N]; N]) -> Option<([[f64; N]; N], f64)> {
    let mut l = [[0.0; N]; N];
    let maxd = (0..N).map(|i| m[i][i]).fold(0.0f64, f64::max);
    if !(maxd > 0.0) || !maxd.is_finite() {
        return None;
    }
    let mut min_pivot = f64::INFINITY;
    // column by column (every entry `(mᵢⱼ − Σₖ lᵢₖ lⱼₖ) / lⱼⱼ` as row by row, the
    // pivots in the same order), the entries below the diagonal two rows at a time
    // in SSE2 lanes where available
    for j in 0..N {
        let mut s = m[j][j];
        for k in 0..j {
            s -= l[j][k] * l[j][k];
        }
        if s <= 1e-10 * maxd {
            return None;
        }
        min_pivot = min_pivot.min(s / maxd);
        l[j][j] = s.sqrt();
        #[allow(unused_mut)]
        let mut i = j + 1;
        #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
        while i + 1 < N {
            use sse2::{div2, hi, lo, mul2, pair, splat, sub2};
            let mut s = pair(m[i][j], m[i + 1][j]);
            for k in 0..j {
                s = sub2(s, mul2(pair(l[i][k], l[i + 1][k]), splat(l[j][k])));
            }
            let q = div2(s, splat(l[j][j]));
            l[i][j] = lo(q);
            l[i + 1][j] = hi(q);
            i += 2;
        }
        for i in i..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / l[j][j];
        }
    }
    // inverse two columns at a time, then column by column
    let mut inv = [[0.0; N]; N];
    let mut first = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    while first + 1 < N {
        inverse_column_pair(&l, first, &mut inv);
        first += 2;
    }
    for c in first..N {
        // the solution of L y = e_c is 0 above row c (and subtracting those zeros
        // changes nothing)
        let mut y = [0.0; N];
        for i in c..N {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            let mut s = y[i];
            for k in i + 1..N {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        for i in 0..N {
            inv[i][c] = x[i];
        }
    }
    Some((inv, min_pivot))
}

/// Columns `c` and `c + 1` of the inverse of `L Lᵀ` in the two lanes of SSE2
/// registers: each lane runs the operations of [`cholesky_inverse_pivot`]'s
/// column-by-column solve in the same order (the one term of column `c` that
/// column `c + 1` lacks is done first, on its own), so the inverse is the same to
/// the bit.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
fn inverse_column_pair<const N: usize>(l: &[[f64; N]; N], c: usize, inv: &mut [[f64; N]; N]) {
    use sse2::{div2, hi, lo, mul2, pair, splat, sub2};
    // L y = e_c, e_(c+1); below the diagonal start of a column its y is 0
    let mut y = [splat(0.0); N];
    let yc = 1.0 / l[c][c];
    y[c] = pair(yc, 0.0);
    for i in c + 1..N {
        let mut s = pair(0.0 - l[i][c] * yc, if i == c + 1 { 1.0 } else { 0.0 });
        for k in c + 1..i {
            s = sub2(s, mul2(splat(l[i][k]), y[k]));
        }
        y[i] = div2(s, splat(l[i][i]));
    }
    // Lᵀ x = y
    let mut x = [splat(0.0); N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s = sub2(s, mul2(splat(l[k][i]), x[k]));
        }
        x[i] = div2(s, splat(l[i][i]));
    }
    for i in 0..N {
        inv[i][c] = lo(x[i]);
        inv[i][c + 1] = hi(x[i]);
    }
}

/// Weighted least-squares fit of `h = β·φ(x, y)`, φ the terms `terms` of
/// `1, x, y, x², xy, y²`, with the sandwich covariance of β.
/// Returns `(β, diag(cov), residual RMS, smallest relative Cholesky pivot)` in the
/// scaled units of the input; the variance of the constant term is left 0.
fn weighted_poly_fit<const N: usize>(pts: &[([f64; 3], f64)], terms: [usize; N]) -> Option<([f64; N], [f64; N], f64, f64)> {
    let mut m = [[0.0; N]; N];
    let mut b2 = [[0.0; N]; N];
    let mut rhs = [0.0; N];
    for &(q, w) in pts {
        let f = poly_basis(q[0], q[1], &terms);
        for i in 0..N {
            let wf = w * f[i];
            rhs[i] += wf * q[2];
            for j in 0..=i {
                m[i][j] += wf * f[j];
                b2[i][j] += w * wf * f[j];
            }
        }
    }
    for i in 0..N {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    solve_poly_fit(pts, terms, &m, &b2, &rhs)
}

/// The terms `terms` of `1, x, y, x², xy, y²`.
#[inline(always)]
fn poly_basis<const N: usize>(x: f64, y: f64, terms: &[usize; N]) -> [f64; N] {
    let all = [1.0, x, y, x * x, x * y, y * y];
    let mut f = [0.0; N];
    for (fi, &k) in f.iter_mut().zip(terms) {
        *fi = all[k];
    }
    f
}

/// [`weighted_poly_fit`] of the full quadric (all six terms). The normal equations
/// are summed two rows at a time in SSE2 registers (part of the x86-64 baseline):
/// every entry is still `Σ (w·fᵢ)·fⱼ` (and `Σ (w·(w·fᵢ))·fⱼ`, `Σ (w·fᵢ)·h`) over the
/// points in order, the same operations as the scalar sums, so the result is the
/// same to the bit; a product by the constant term 1 is left out (it is exact).
/// The few SSE2 operations of [`quadric_fit`] (SSE2 is part of the x86-64
/// baseline, so these always run): the lane-wise IEEE sums and products, each lane
/// rounded exactly as the scalar operation.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod sse2 {
    use std::arch::x86_64::{__m128d, _mm_add_pd, _mm_cvtsd_f64, _mm_div_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd, _mm_sub_pd, _mm_unpackhi_pd};
    /// `[a, b]`
    #[inline(always)]
    pub(super) fn pair(a: f64, b: f64) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_set_pd(b, a) }
    }
    /// `[a, a]`
    #[inline(always)]
    pub(super) fn splat(a: f64) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_set1_pd(a) }
    }
    /// `a + b` lane-wise
    #[inline(always)]
    pub(super) fn add2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_add_pd(a, b) }
    }
    /// `a · b` lane-wise
    #[inline(always)]
    pub(super) fn mul2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_mul_pd(a, b) }
    }
    /// `a − b` lane-wise
    #[inline(always)]
    pub(super) fn sub2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_sub_pd(a, b) }
    }
    /// `a / b` lane-wise
    #[inline(always)]
    pub(super) fn div2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_div_pd(a, b) }
    }
    /// the first lane
    #[inline(always)]
    pub(super) fn lo(v: __m128d) -> f64 {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_cvtsd_f64(v) }
    }
    /// the second lane
    #[inline(always)]
    pub(super) fn hi(v: __m128d) -> f64 {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)) }
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
fn quadric_fit(pts: &[([f64; 3], f64)]) -> Option<([f64; 6], [f64; 6], f64, f64)> {
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX (just checked)
        let (m, b2, rhs) = unsafe { quadric_sums_avx(pts) };
        return solve_poly_fit(pts, [0, 1, 2, 3, 4, 5], &m, &b2, &rhs);
    }
    use sse2::{add2, hi, lo, mul2, pair, splat};
    let zero = splat(0.0);
    // mᵢⱼ for the row pairs (0, 1), (2, 3), (4, 5): `mp[j]` holds rows 2p and 2p + 1
    // of column j (for j ≤ 2p + 1; the upper entry (2p, 2p + 1) is not used)
    let (mut m0, mut m1, mut m2) = ([zero; 2], [zero; 4], [zero; 6]);
    let (mut c0, mut c1, mut c2) = ([zero; 2], [zero; 4], [zero; 6]);
    let mut r = [zero; 3];
    for &(q, w) in pts {
        let (x, y) = (q[0], q[1]);
        let (xx, xy, yy) = (x * x, x * y, y * y);
        let wv = splat(w);
        // w·fᵢ for the row pairs, and w·(w·fᵢ)
        let p0 = mul2(wv, pair(1.0, x));
        let p1 = mul2(wv, pair(y, xx));
        let p2 = mul2(wv, pair(xy, yy));
        let (q0, q1, q2) = (mul2(wv, p0), mul2(wv, p1), mul2(wv, p2));
        let f = [splat(x), splat(y), splat(xx), splat(xy), splat(yy)];
        let h = splat(q[2]);
        r[0] = add2(r[0], mul2(p0, h));
        r[1] = add2(r[1], mul2(p1, h));
        r[2] = add2(r[2], mul2(p2, h));
        // column 0 (f₀ = 1): the products are the factors themselves
        m0[0] = add2(m0[0], p0);
        m1[0] = add2(m1[0], p1);
        m2[0] = add2(m2[0], p2);
        c0[0] = add2(c0[0], q0);
        c1[0] = add2(c1[0], q1);
        c2[0] = add2(c2[0], q2);
        for j in 1..6 {
            let fj = f[j - 1];
            if j < 2 {
                m0[j] = add2(m0[j], mul2(p0, fj));
                c0[j] = add2(c0[j], mul2(q0, fj));
            }
            if j < 4 {
                m1[j] = add2(m1[j], mul2(p1, fj));
                c1[j] = add2(c1[j], mul2(q1, fj));
            }
            m2[j] = add2(m2[j], mul2(p2, fj));
            c2[j] = add2(c2[j], mul2(q2, fj));
        }
    }
    let mut m = [[0.0; 6]; 6];
    let mut b2 = [[0.0; 6]; 6];
    for (p, (mp, cp)) in [(&m0[..], &c0[..]), (&m1[..], &c1[..]), (&m2[..], &c2[..])].into_iter().enumerate() {
        for j in 0..=2 * p {
            m[2 * p][j] = lo(mp[j]);
            b2[2 * p][j] = lo(cp[j]);
        }
        for j in 0..=2 * p + 1 {
            m[2 * p + 1][j] = hi(mp[j]);
            b2[2 * p + 1][j] = hi(cp[j]);
        }
    }
    for i in 0..6 {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    let rhs = [lo(r[0]), hi(r[0]), lo(r[1]), hi(r[1]), lo(r[2]), hi(r[2])];
    solve_poly_fit(pts, [0, 1, 2, 3, 4, 5], &m, &b2, &rhs)
}

/// `(colᵀ b2 col` for the columns `c` and `d` of `inv`), each summed as
/// `Σᵢ Σⱼ (colᵢ · b2ᵢⱼ) · colⱼ` in this order (the two in the lanes of SSE2
/// registers where available).
fn sandwich_pair<const N: usize>(inv: &[[f64; N]; N], b2: &[[f64; N]; N], c: usize, d: usize) -> (f64, f64) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        use sse2::{add2, hi, lo, mul2, pair, splat};
        let col: [_; N] = std::array::from_fn(|i| pair(inv[i][c], inv[i][d]));
        let mut s = splat(0.0);
        for i in 0..N {
            for j in 0..N {
                s = add2(s, mul2(mul2(col[i], splat(b2[i][j])), col[j]));
            }
        }
        (lo(s), hi(s))
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
    {
        let one = |c: usize| {
            let mut s = 0.0;
            for i in 0..N {
                for j in 0..N {
                    s += inv[i][c] * b2[i][j] * inv[j][c];
                }
            }
            s
        };
        (one(c), one(d))
    }
}

/// The normal equations of [`quadric_fit`] with rows 2 to 5 four at a time in
/// AVX registers (rows 0 and 1 two at a time): per lane the same operations in
/// the same order as the scalar sums (AVX without FMA: every product and sum
/// rounded on its own), so the same bits. `(m, b2, rhs)`, both matrices filled
/// symmetrically from their lower triangles.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[target_feature(enable = "avx")]
fn quadric_sums_avx(pts: &[([f64; 3], f64)]) -> ([[f64; 6]; 6], [[f64; 6]; 6], [f64; 6]) {
    use std::arch::x86_64::{
        __m128d, __m256d, _mm256_add_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_set_pd, _mm256_setzero_pd, _mm_add_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd,
        _mm_setzero_pd,
    };
    let (z2, z4) = (_mm_setzero_pd(), _mm256_setzero_pd());
    // rows 0, 1 (columns 0, 1) and rows 2..5 (columns 0..5); `c` for b2
    let (mut m0, mut c0, mut r0) = ([z2; 2], [z2; 2], z2);
    let (mut m1, mut c1, mut r1) = ([z4; 6], [z4; 6], z4);
    for &(q, w) in pts {
        let (x, y) = (q[0], q[1]);
        let (xx, xy, yy) = (x * x, x * y, y * y);
        let p0 = _mm_mul_pd(_mm_set1_pd(w), _mm_set_pd(x, 1.0));
        let q0 = _mm_mul_pd(_mm_set1_pd(w), p0);
        let w4 = _mm256_set1_pd(w);
        let p1 = _mm256_mul_pd(w4, _mm256_set_pd(yy, xy, xx, y));
        let q1 = _mm256_mul_pd(w4, p1);
        r0 = _mm_add_pd(r0, _mm_mul_pd(p0, _mm_set1_pd(q[2])));
        r1 = _mm256_add_pd(r1, _mm256_mul_pd(p1, _mm256_set1_pd(q[2])));
        // column 0 (f₀ = 1): the products are the factors themselves
        m0[0] = _mm_add_pd(m0[0], p0);
        c0[0] = _mm_add_pd(c0[0], q0);
        m1[0] = _mm256_add_pd(m1[0], p1);
        c1[0] = _mm256_add_pd(c1[0], q1);
        let x2 = _mm_set1_pd(x);
        m0[1] = _mm_add_pd(m0[1], _mm_mul_pd(p0, x2));
        c0[1] = _mm_add_pd(c0[1], _mm_mul_pd(q0, x2));
        let f = [x, y, xx, xy, yy];
        for j in 1..6 {
            let fj = _mm256_set1_pd(f[j - 1]);
            m1[j] = _mm256_add_pd(m1[j], _mm256_mul_pd(p1, fj));
            c1[j] = _mm256_add_pd(c1[j], _mm256_mul_pd(q1, fj));
        }
    }
    // SAFETY: plain reinterpretations of 16 and 32 bytes of f64 lanes (lowest first)
    let l2 = |v: __m128d| -> [f64; 2] { unsafe { std::mem::transmute(v) } };
    let l4 = |v: __m256d| -> [f64; 4] { unsafe { std::mem::transmute(v) } };
    let mut m = [[0.0; 6]; 6];
    let mut b2 = [[0.0; 6]; 6];
    for j in 0..2 {
        let (a, b) = (l2(m0[j]), l2(c0[j]));
        for i in j..2 {
            m[i][j] = a[i];
            b2[i][j] = b[i];
        }
    }
    for j in 0..6 {
        let (a, b) = (l4(m1[j]), l4(c1[j]));
        for i in 2.max(j)..6 {
            m[i][j] = a[i - 2];
            b2[i][j] = b[i - 2];
        }
    }
    for i in 0..6 {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    let (ra, rb) = (l2(r0), l4(r1));
    (m, b2, [ra[0], ra[1], rb[0], rb[1], rb[2], rb[3]])
}

/// [`weighted_poly_fit`] of the full quadric.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
fn quadric_fit(pts: &[([f64; 3], f64)]) -> Option<([f64; 6], [f64; 6], f64, f64)> {
    weighted_poly_fit::<6>(pts, [0, 1, 2, 3, 4, 5])
}

/// The rest of [`weighted_poly_fit`] from its (symmetric) normal equations `m β = rhs`
/// and the middle `b2 = Σ w² φ φᵀ` of the sandwich covariance.
fn solve_poly_fit<const N: usize>(
    pts: &[([f64; 3], f64)],
    terms: [usize; N],
    m: &[[f64; N]; N],
    b2: &[[f64; N]; N],
    rhs: &[f64; N],
) -> Option<([f64; N], [f64; N], f64, f64)> {
    let basis = |x: f64, y: f64| poly_basis(x, y, &terms);
    let (inv, pivot) = cholesky_inverse_pivot(m)?;
    let mut beta = [0.0; N];
    for i in 0..N {
        beta[i] = (0..N).map(|j| inv[i][j] * rhs[j]).sum();
    }
    let (mut ss, mut sw) = (0.0, 0.0);
    #[allow(unused_assignments)]
    let mut rest = pts;
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        // the weighted squared residuals of two points at a time (one per lane),
        // summed in point order
        use sse2::{add2, hi, lo, mul2, pair, splat, sub2};
        let start = splat(std::iter::empty::<f64>().sum());
        let bv = beta.map(splat);
        let mut two = pts.chunks_exact(2);
        for p in two.by_ref() {
            let ((q0, w0), (q1, w1)) = (p[0], p[1]);
            let (x, y) = (pair(q0[0], q1[0]), pair(q0[1], q1[1]));
            let all = [splat(1.0), x, y, mul2(x, x), mul2(x, y), mul2(y, y)];
            let mut fit = start;
            for i in 0..N {
                fit = add2(fit, mul2(bv[i], all[terms[i]]));
            }
            let r = sub2(pair(q0[2], q1[2]), fit);
            let wrr = mul2(mul2(pair(w0, w1), r), r);
            ss += lo(wrr);
            sw += w0;
            ss += hi(wrr);
            sw += w1;
        }
        rest = two.remainder();
    }
    for &(q, w) in rest {
        let f = basis(q[0], q[1]);
        let r = q[2] - (0..N).map(|i| beta[i] * f[i]).sum::<f64>();
        ss += w * r * r;
        sw += w;
    }
    let n = pts.len() as f64;
    let dof = (n - N as f64).max(1.0);
    let sigma2 = if sw > 0.0 { ss / sw * n / dof } else { 0.0 };
    // diag of inv · b2 · inv, but for the constant term, whose variance no caller reads
    let mut var = [0.0; N];
    let mut c = 0;
    while c < N {
        if terms[c] == 0 {
            c += 1;
            continue;
        }
        // this column and the next one at once
        let d = if c + 1 < N && terms[c + 1] != 0 { c + 1 } else { c };
        let (sc, sd) = sandwich_pair(&inv, b2, c, d);
        var[c] = sigma2 * sc.max(0.0);
        var[d] = sigma2 * sd.max(0.0);
        c = d + 1;
    }
    Some((beta, var, sigma2.sqrt(), pivot))
}

/// Fits a quadric (or a plane, with few points) over the tangent plane of `n0` at
/// `centre` to the points `pts` (world positions, weights), all within `r`.
pub(super) fn local_fit(centre: [f64; 3], n0: [f64; 3], r: f64, pts: &[([f64; 3], f64)], buf: &mut Vec<([f64; 3], f64)>) -> Option<LocalFit> {
    // tangent axes along the principal directions of the points' spread, so that a
    // neighbourhood too thin to fix one quadratic term is thin along an axis
    let a0 = any_orthogonal(n0);
    let b0 = cross(n0, a0);
    let (mut sxx, mut sxy, mut syy, mut sw) = (0.0, 0.0, 0.0, 0.0);
    for &(p, w) in pts {
        let q = sub(p, centre);
        let (x, y) = (dot(q, a0), dot(q, b0));
        sxx += w * x * x;
        sxy += w * x * y;
        syy += w * y * y;
        sw += w;
    }
    let (a, b) = if sw > 0.0 {
        let (_, _, v) = sym2_eigen(sxx, sxy, syy);
        let a = add(scale(a0, v[0]), scale(b0, v[1]));
        (a, cross(n0, a))
    } else {
        (a0, b0)
    };
    buf.clear();
    let inv_r = 1.0 / r;
    for &(p, w) in pts {
        let q = scale(sub(p, centre), inv_r);
        buf.push(([dot(q, a), dot(q, b), dot(q, n0)], w));
    }
    // the full quadric; where the points barely determine it (all on or near two
    // lines, as on a cylinder tessellated by long strips) also the quadrics without
    // x² and without y², keeping the best determined normal
    let mut quad: Option<([f64; 6], [f64; 6], f64)> = None;
    if buf.len() >= 9 {
        let full = quadric_fit(buf);
        let ill = full.as_ref().is_none_or(|f| f.3 < 1e-6);
        quad = full.map(|f| (f.0, f.1, f.2));
        if ill {
            let expand = |(b, v, r, _): ([f64; 5], [f64; 5], f64, f64), skip: usize| {
                let mut bb = [0.0; 6];
                let mut vv = [0.0; 6];
                let mut j = 0;
                for k in 0..6 {
                    if k != skip {
                        bb[k] = b[j];
                        vv[k] = v[j];
                        j += 1;
                    }
                }
                (bb, vv, r)
            };
            let no_xx = weighted_poly_fit::<5>(buf, [0, 1, 2, 4, 5]).map(|f| expand(f, 3));
            let no_yy = weighted_poly_fit::<5>(buf, [0, 1, 2, 3, 4]).map(|f| expand(f, 5));
            for cand in [no_xx, no_yy].into_iter().flatten() {
                let better = match &quad {
                    None => true,
                    Some(q) => cand.1[1] + cand.1[2] < q.1[1] + q.1[2],
                };
                if better {
                    quad = Some(cand);
                }
            }
        }
    }
    if let Some((beta, var, res)) = quad {
        let (gx, gy) = (beta[1], beta[2]);
        let normal = unit(add(add(scale(a, -gx), scale(b, -gy)), n0))?;
        // Hessian in world units
        let (hxx, hxy, hyy) = (2.0 * beta[3] * inv_r, beta[4] * inv_r, 2.0 * beta[5] * inv_r);
        let g = (1.0 + gx * gx + gy * gy).sqrt();
        let (l1, l2, v) = sym2_eigen(hxx / g, hxy / g, hyy / g);
        let (kmaj, kmin, dir2) = if l1.abs() >= l2.abs() { (l1, l2, v) } else { (l2, l1, [-v[1], v[0]]) };
        let d = add(scale(a, dir2[0]), scale(b, dir2[1]));
        let major_dir = unit(sub(d, scale(normal, dot(d, normal)))).unwrap_or([0.0; 3]);
        let ks = (4.0 * var[3] + 2.0 * var[4] + 4.0 * var[5]).sqrt() * inv_r;
        return Some(LocalFit { normal, kappa: [kmaj, kmin], major_dir, kappa_sigma: ks, normal_sigma: (var[1] + var[2]).sqrt(), residual: res * r });
    }
    if buf.len() >= 3 {
        if let Some((beta, var, res, _)) = weighted_poly_fit::<3>(buf, [0, 1, 2]) {
            let normal = unit(add(add(scale(a, -beta[1]), scale(b, -beta[2])), n0))?;
            return Some(LocalFit {
                normal,
                kappa: [0.0, 0.0],
                major_dir: [0.0; 3],
                kappa_sigma: f64::INFINITY,
                normal_sigma: (var[1] + var[2]).sqrt(),
                residual: res * r,
            });
        }
    }
    None
}

/// Normal of the weighted least-squares plane through the points (unoriented).
pub(super) fn pca_normal(pts: &[([f64; 3], f64)]) -> Option<[f64; 3]> {
    let mut sw = 0.0;
    let mut c = [0.0; 3];
    for &(p, w) in pts {
        c = add(c, scale(p, w));
        sw += w;
    }
    if !(sw > 0.0) {
        return None;
    }
    c = scale(c, 1.0 / sw);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for &(p, w) in pts {
        let d = nalgebra::Vector3::from(sub(p, c));
        m += d * d.transpose() * w;
    }
    let eig = m.symmetric_eigen();
    let (i, _) = eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |acc, (i, &l)| if l < acc.1 { (i, l) } else { acc });
    let v = eig.eigenvectors.column(i);
    unit([v[0], v[1], v[2]])
}
