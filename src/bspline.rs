//! Spline spaces: clamped knot vectors, local B-spline bases with derivatives,
//! blossoms, and exact conversions between spaces.
//!
//! truck-geometry's `KnotVec::bspline_basis_functions` returns all n basis values
//! at a parameter; fits over 10⁶ samples need only the k + 1 that are non-zero, so
//! the local basis (de Boor / Cox recursion, Piegl–Tiller A2.2/A2.3) lives here.
//! truck's curve types are used at the boundary (export, cross-checks in tests).
//!
//! Exact conversions use blossoms (polar forms): a spline `f` of degree k that lies
//! in a space with knots τ has coefficients `cⱼ = F(τⱼ₊₁, …, τⱼ₊ₖ)`, where `F` is the
//! blossom of the polynomial piece of `f` on any span inside the support of `Nⱼ`
//! (de Boor–Fix / Marsden). No sampling and no linear solve is involved, so results
//! agree with the source to rounding.
use crate::error::{Error, Result};

/// Largest degree served by the allocation-free basis [`SplineSpace::basis_ders2`].
pub const MAX_FAST_DEGREE: usize = 7;

/// Length of the fixed rows of the allocation-free bases (`MAX_FAST_DEGREE + 1`).
pub const FAST_LEN: usize = MAX_FAST_DEGREE + 1;

/// Basis values and first two derivatives in fixed rows: `b[d][j] = N⁽ᵈ⁾_{first + j}(t)`.
pub type Basis2 = [[f64; FAST_LEN]; 3];

/// Index `i` of the knot span `[τᵢ, τᵢ₊₁)` that holds `t`, for degree `p` and `n`
/// coefficients on the knots `k` (`p ≤ i < n`; Piegl–Tiller A2.1). Never an empty
/// span: at or past either end, the first or last span of positive length. One
/// search for [`SplineSpace`] and for the STEP reader and writer, whose knot vectors
/// come from files (repeated end knots, empty spans).
pub fn find_span_in(k: &[f64], p: usize, n: usize, t: f64) -> usize {
    if t >= k[n] {
        let mut i = n - 1;
        while i > p && k[i] >= k[i + 1] {
            i -= 1;
        }
        return i;
    }
    if t <= k[p] {
        let mut i = p;
        while i + 1 < n && k[i + 1] <= k[i] {
            i += 1;
        }
        return i;
    }
    let (mut lo, mut hi) = (p, n);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if t < k[mid] {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// The `p + 1` basis functions `N_{span−p}, …, N_span` of degree `p` at `t`
/// (Cox–de Boor, Piegl–Tiller A2.2); a zero denominator (a repeated knot)
/// contributes 0.
pub fn basis_funs(k: &[f64], p: usize, span: usize, t: f64) -> Vec<f64> {
    let mut n = vec![0.0; p + 1];
    let mut left = vec![0.0; p + 1];
    let mut right = vec![0.0; p + 1];
    n[0] = 1.0;
    for j in 1..=p {
        left[j] = t - k[span + 1 - j];
        right[j] = k[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let temp = if den.abs() > 0.0 { n[r] / den } else { 0.0 };
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    n
}

/// [`basis_funs`] and their first derivatives,
/// `N'ᵢ,ₚ = p (Nᵢ,ₚ₋₁ / (τᵢ₊ₚ − τᵢ) − Nᵢ₊₁,ₚ₋₁ / (τᵢ₊ₚ₊₁ − τᵢ₊₁))` (Piegl–Tiller eq. 2.9).
pub fn basis_funs_d1(k: &[f64], p: usize, span: usize, t: f64) -> (Vec<f64>, Vec<f64>) {
    let n = basis_funs(k, p, span, t);
    let prev = if p > 0 { basis_funs(k, p - 1, span, t) } else { Vec::new() };
    let mut d = vec![0.0; p + 1];
    if p > 0 {
        let pf = p as f64;
        for (r, dr) in d.iter_mut().enumerate() {
            let i = span - p + r;
            let mut v = 0.0;
            if r >= 1 {
                let den = k[i + p] - k[i];
                if den > 0.0 {
                    v += prev[r - 1] / den;
                }
            }
            if r < p {
                let den = k[i + p + 1] - k[i + 1];
                if den > 0.0 {
                    v -= prev[r] / den;
                }
            }
            *dr = pf * v;
        }
    }
    (n, d)
}

/// A spline space: degree `k` and a clamped knot vector (end knots of multiplicity
/// `k + 1`, interior multiplicities at most `k + 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct SplineSpace {
    degree: usize,
    knots: Vec<f64>,
}

impl SplineSpace {
    /// Builds a space from a full clamped knot vector.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] when the knots are not finite, not sorted, not clamped,
    /// too few for the degree, or an interior multiplicity exceeds `k + 1`.
    pub fn try_new(degree: usize, knots: Vec<f64>) -> Result<Self> {
        let k = degree;
        if k == 0 {
            return Err(Error::InvalidSpace("degree must be at least 1".into()));
        }
        if knots.len() < 2 * (k + 1) {
            return Err(Error::InvalidSpace(format!("{} knots are too few for degree {k} (need at least {})", knots.len(), 2 * (k + 1))));
        }
        if knots.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidSpace("non-finite knot".into()));
        }
        if knots.windows(2).any(|w| w[1] < w[0]) {
            return Err(Error::InvalidSpace("knots are not sorted".into()));
        }
        let n = knots.len();
        if knots[..=k].iter().any(|&x| x != knots[0]) || knots[n - k - 1..].iter().any(|&x| x != knots[n - 1]) {
            return Err(Error::InvalidSpace(format!("knot vector is not clamped (end multiplicity must be {})", k + 1)));
        }
        if knots[0] >= knots[n - 1] {
            return Err(Error::InvalidSpace("empty parameter domain".into()));
        }
        let mut run = 1;
        for w in knots[k..n - k].windows(2) {
            run = if w[1] == w[0] { run + 1 } else { 1 };
            if run > k + 1 && w[1] != knots[n - 1] {
                return Err(Error::InvalidSpace(format!("interior knot {} has multiplicity above {}", w[0], k + 1)));
            }
        }
        Ok(Self { degree, knots })
    }

    /// A space with `n_coeffs` basis functions and uniformly spaced simple interior
    /// knots on `[lo, hi]`.
    ///
    /// ```
    /// use torse::bspline::SplineSpace;
    /// // cubic, 7 basis functions on [0, 1]: clamped ends and 3 interior knots
    /// let sp = SplineSpace::uniform(3, 7, 0.0, 1.0)?;
    /// assert_eq!((sp.dim(), sp.knots().len()), (7, 11));
    /// // the basis is a partition of unity, Σ Nᵢ(t) = 1, with k + 1 functions alive
    /// let (_first, b) = sp.basis_ders(0.37, 0);
    /// assert_eq!(b[0].len(), 4);
    /// assert!((b[0].iter().sum::<f64>() - 1.0).abs() < 1e-15);
    /// # Ok::<(), torse::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] if `n_coeffs <= degree` or `lo >= hi`.
    pub fn uniform(degree: usize, n_coeffs: usize, lo: f64, hi: f64) -> Result<Self> {
        if n_coeffs <= degree {
            return Err(Error::InvalidSpace(format!("{n_coeffs} coefficients are too few for degree {degree}")));
        }
        let interior = n_coeffs - degree - 1;
        let breaks: Vec<f64> = (1..=interior).map(|i| lo + (hi - lo) * i as f64 / (interior + 1) as f64).collect();
        Self::from_interior(degree, lo, hi, &breaks)
    }

    /// A space on `[lo, hi]` with the given sorted interior knots (repeat a knot for multiplicity).
    ///
    /// # Errors
    /// As [`SplineSpace::try_new`].
    pub fn from_interior(degree: usize, lo: f64, hi: f64, interior: &[f64]) -> Result<Self> {
        let mut knots = vec![lo; degree + 1];
        knots.extend_from_slice(interior);
        knots.extend(std::iter::repeat_n(hi, degree + 1));
        Self::try_new(degree, knots)
    }

    /// Degree k.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// The full knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Number of basis functions (coefficients), `len(knots) − k − 1`.
    pub fn dim(&self) -> usize {
        self.knots.len() - self.degree - 1
    }
    /// Parameter domain `[t_k, t_n]`.
    pub fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.dim()])
    }
    /// Distinct interior knots with their multiplicities.
    pub fn interior_breaks(&self) -> Vec<(f64, usize)> {
        let (lo, hi) = self.domain();
        let mut out: Vec<(f64, usize)> = Vec::new();
        for &x in &self.knots {
            if x <= lo || x >= hi {
                continue;
            }
            match out.last_mut() {
                Some((y, m)) if *y == x => *m += 1,
                _ => out.push((x, 1)),
            }
        }
        out
    }

    /// Index `i` of the span with `t_i <= t < t_{i+1}` (`k <= i < dim`); the last
    /// non-empty span for `t` at the right end. Parameters outside the domain are clamped.
    pub fn find_span(&self, t: f64) -> usize {
        find_span_in(&self.knots, self.degree, self.dim(), t)
    }

    /// Checks that `t` lies in the domain (with a relative slack of 1e-12).
    ///
    /// # Errors
    /// [`Error::ParameterOutOfRange`] or [`Error::NonFinite`].
    pub fn check_param(&self, t: f64) -> Result<()> {
        let (lo, hi) = self.domain();
        if !t.is_finite() {
            return Err(Error::NonFinite(format!("parameter {t}")));
        }
        let slack = 1e-12 * (hi - lo);
        if t < lo - slack || t > hi + slack {
            return Err(Error::ParameterOutOfRange { t, lo, hi });
        }
        Ok(())
    }

    /// Values and derivatives up to order `nd` of the k + 1 non-zero basis functions at `t`
    /// (Piegl–Tiller A2.3). Returns the index of the first non-zero function and
    /// `ders[d][j] = N⁽ᵈ⁾_{first + j}(t)`. Orders above k are zero.
    pub fn basis_ders(&self, t: f64, nd: usize) -> (usize, Vec<Vec<f64>>) {
        let k = self.degree;
        let span = self.find_span(t);
        let u = &self.knots;
        let mut ndu = vec![vec![0.0; k + 1]; k + 1];
        let mut left = vec![0.0; k + 1];
        let mut right = vec![0.0; k + 1];
        ndu[0][0] = 1.0;
        for j in 1..=k {
            left[j] = t - u[span + 1 - j];
            right[j] = u[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = vec![vec![0.0; k + 1]; nd + 1];
        for j in 0..=k {
            ders[0][j] = ndu[j][k];
        }
        let mut a = vec![vec![0.0; k + 1]; 2];
        for r in 0..=k {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for d in 1..=nd.min(k) {
                let mut dd = 0.0;
                let rk = r as isize - d as isize;
                let pk = k - d;
                if r >= d {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    dd = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize { d - 1 } else { k - r };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    dd += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][d] = -a[s1][d - 1] / ndu[pk + 1][r];
                    dd += a[s2][d] * ndu[r][pk];
                }
                ders[d][r] = dd;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut fac = k as f64;
        for d in 1..=nd.min(k) {
            for v in ders[d].iter_mut() {
                *v *= fac;
            }
            fac *= (k - d) as f64;
        }
        (span - k, ders)
    }

    /// Allocation-free variant of [`SplineSpace::basis_ders`] for the hot loops of the
    /// fits: derivatives up to order 2 (higher orders are left zero), degree at most
    /// [`MAX_FAST_DEGREE`]. Falls back to `basis_ders` beyond that degree.
    pub fn basis_ders2(&self, t: f64, nd: usize) -> (usize, Basis2) {
        let mut out = [[0.0; FAST_LEN]; 3];
        if self.degree > MAX_FAST_DEGREE {
            let (first, b) = self.basis_ders(t, nd.min(2));
            for (d, row) in b.iter().enumerate() {
                out[d][..row.len().min(FAST_LEN)].copy_from_slice(&row[..row.len().min(FAST_LEN)]);
            }
            return (first, out);
        }
        let span = self.find_span(t);
        let first = self.basis_ders2_at(t, span, nd, &mut out);
        (first, out)
    }

    /// [`SplineSpace::basis_ders2`] on a known span (from [`SplineSpace::find_span`] or
    /// [`SplineSpace::span_near`]), into a caller's array: writes `out[d][j]` for
    /// `d ≤ min(nd, 2, k)` and `j ≤ k` and leaves every other entry as it was; returns
    /// the index of the first non-zero function. Same arithmetic as `basis_ders`
    /// (Piegl–Tiller A2.3), so the values agree with it bit for bit; the degree is a
    /// compile-time constant inside, which lets the recursion live in registers.
    ///
    /// # Panics
    /// When the degree exceeds [`MAX_FAST_DEGREE`] or `span` is not a span index of
    /// this space (`k ≤ span < dim`).
    #[inline]
    pub fn basis_ders2_at(&self, t: f64, span: usize, nd: usize, out: &mut Basis2) -> usize {
        assert!(self.degree <= MAX_FAST_DEGREE, "basis_ders2_at serves degrees up to {MAX_FAST_DEGREE}");
        basis_fixed_dispatch(self.degree, &self.knots, span, t, nd.min(2), out);
        span - self.degree
    }

    /// Values and derivatives up to order 3 on a known span, as
    /// [`SplineSpace::basis_ders2_at`] with one more row (bit for bit equal to
    /// [`SplineSpace::basis_ders`] with `nd = 3`). Degree at most [`MAX_FAST_DEGREE`].
    ///
    /// # Panics
    /// As [`SplineSpace::basis_ders2_at`].
    #[inline]
    pub fn basis_ders3_at(&self, t: f64, span: usize, out: &mut [[f64; FAST_LEN]; 4]) -> usize {
        assert!(self.degree <= MAX_FAST_DEGREE, "basis_ders3_at serves degrees up to {MAX_FAST_DEGREE}");
        basis_fixed_dispatch(self.degree, &self.knots, span, t, 3, out);
        span - self.degree
    }

    /// All derivatives `0..=k` of the k + 1 non-zero functions on span `span` at `t`
    /// (rows `0..=k` of `out`), for degree at most [`MAX_FAST_DEGREE`]: the Taylor
    /// coefficients of the span's polynomial pieces.
    pub(crate) fn basis_all_at(&self, t: f64, span: usize, out: &mut [[f64; FAST_LEN]; FAST_LEN]) {
        macro_rules! deg {
            ($($k:literal),*) => {
                match self.degree {
                    $($k => basis_fixed::<$k, $k, FAST_LEN>(&self.knots, span, t, out),)*
                    _ => unreachable!("callers check the degree against MAX_FAST_DEGREE"),
                }
            };
        }
        deg!(1, 2, 3, 4, 5, 6, 7)
    }

    /// [`SplineSpace::find_span`] with a hint: when `t` lies inside the non-empty span
    /// `hint` (and strictly inside the domain) that span is the answer and no search
    /// is made; otherwise the binary search runs. Same result as `find_span` always,
    /// so sorted or nearby parameters (a walk along the samples, Newton iterates) find
    /// their span in O(1).
    #[inline]
    pub fn span_near(&self, t: f64, hint: usize) -> usize {
        let u = &self.knots;
        let (k, n) = (self.degree, self.dim());
        if hint >= k && hint < n && t > u[k] && t < u[n] && u[hint] <= t && t < u[hint + 1] {
            return hint;
        }
        self.find_span(t)
    }

    /// Value and derivatives up to order `nd` of the spline with coefficients `c` at `t`.
    pub fn eval_ders(&self, c: &[f64], t: f64, nd: usize) -> Vec<f64> {
        let (first, b) = self.basis_ders(t, nd);
        b.iter().map(|row| row.iter().enumerate().map(|(j, n)| n * c[first + j]).sum()).collect()
    }

    /// Value of the spline with coefficients `c` at `t` (de Boor).
    pub fn eval(&self, c: &[f64], t: f64) -> f64 {
        let args = vec![t; self.degree];
        self.blossom_on_span(c, self.find_span(t), &args)
    }

    /// Greville abscissae `ξⱼ = (t_{j+1} + … + t_{j+k}) / k`; the identity `t = Σ ξⱼ Nⱼ(t)`
    /// holds exactly, which is how type (3)'s third plane coordinate is a spline.
    pub fn greville(&self) -> Vec<f64> {
        let k = self.degree;
        (0..self.dim()).map(|j| self.knots[j + 1..=j + k].iter().sum::<f64>() / k as f64).collect()
    }

    /// The space of derivatives: degree k − 1 on the knots without their first and last entry.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for degree 1 (the derivative space would have degree 0).
    pub fn derivative_space(&self) -> Result<SplineSpace> {
        if self.degree < 2 {
            return Err(Error::InvalidSpace("derivative of a degree-1 space is piecewise constant".into()));
        }
        Ok(SplineSpace { degree: self.degree - 1, knots: self.knots[1..self.knots.len() - 1].to_vec() })
    }

    /// Derivative coefficients: `dⱼ = k (c_{j+1} − cⱼ) / (t_{j+k+1} − t_{j+1})` in
    /// [`SplineSpace::derivative_space`]. Zero where the denominator vanishes.
    pub fn derivative_coeffs(&self, c: &[f64]) -> Vec<f64> {
        let k = self.degree;
        (0..self.dim() - 1)
            .map(|j| {
                let h = self.knots[j + k + 1] - self.knots[j + 1];
                if h > 0.0 {
                    k as f64 * (c[j + 1] - c[j]) / h
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The linear map of [`SplineSpace::derivative_coeffs`] as a sparse matrix: row j has
    /// `(j, −k/h)` and `(j+1, k/h)`. Used for the derivative map L of Lemma 6.
    pub fn derivative_matrix(&self) -> Vec<[(usize, f64); 2]> {
        let k = self.degree;
        (0..self.dim() - 1)
            .map(|j| {
                let h = self.knots[j + k + 1] - self.knots[j + 1];
                let w = if h > 0.0 { k as f64 / h } else { 0.0 };
                [(j, -w), (j + 1, w)]
            })
            .collect()
    }

    /// Blossom (polar form) `F(x₁, …, x_k)` of the polynomial piece of the spline `c`
    /// on span `span` (de Boor's algorithm with a different argument at each level).
    pub fn blossom_on_span(&self, c: &[f64], span: usize, args: &[f64]) -> f64 {
        let k = self.degree;
        let u = &self.knots;
        let mut d: Vec<f64> = c[span - k..=span].to_vec();
        for (r, &x) in args.iter().enumerate().take(k) {
            let r = r + 1;
            for jj in (r..=k).rev() {
                let j = span - k + jj;
                let den = u[j + k + 1 - r] - u[j];
                let alpha = if den > 0.0 { (x - u[j]) / den } else { 0.0 };
                d[jj] = (1.0 - alpha) * d[jj - 1] + alpha * d[jj];
            }
        }
        d[k]
    }

    /// Indices `i` of the non-empty spans `[t_i, t_{i+1})`.
    pub fn spans(&self) -> Vec<usize> {
        (self.degree..self.dim()).filter(|&i| self.knots[i] < self.knots[i + 1]).collect()
    }

    /// Bézier control values of the polynomial piece on every non-empty span:
    /// `(a, b, [F(a,…,a), F(a,…,a,b), …, F(b,…,b)])`.
    pub fn bezier_pieces(&self, c: &[f64]) -> Vec<BezierPiece> {
        let k = self.degree;
        self.spans()
            .into_iter()
            .map(|i| {
                let (a, b) = (self.knots[i], self.knots[i + 1]);
                let coeffs = (0..=k)
                    .map(|m| {
                        let args: Vec<f64> = (0..k).map(|r| if r < k - m { a } else { b }).collect();
                        self.blossom_on_span(c, i, &args)
                    })
                    .collect();
                BezierPiece { a, b, coeffs }
            })
            .collect()
    }

    /// The same breakpoints with every interior multiplicity raised by `extra`
    /// (capped at k + 1) and the degree raised by `raise`.
    ///
    /// Lemma 2: the section curves of a type-(3) surface live in the space with
    /// `extra = 1, raise = 0`.
    pub fn refined(&self, raise: usize, extra: usize) -> SplineSpace {
        let k = self.degree + raise;
        let (lo, hi) = self.domain();
        let mut interior = Vec::new();
        for (x, m) in self.interior_breaks() {
            let m = (m + extra + raise).min(k + 1);
            interior.extend(std::iter::repeat_n(x, m));
        }
        let mut knots = vec![lo; k + 1];
        knots.extend(interior);
        knots.extend(std::iter::repeat_n(hi, k + 1));
        SplineSpace { degree: k, knots }
    }

    /// Coefficients in this space of a piecewise polynomial given by Bézier pieces of
    /// degree `self.degree()` (exact, by blossoms; see the module docs).
    ///
    /// The pieces must cover the domain and the function must lie in this space
    /// (breakpoints among the knots, enough continuity); otherwise the result is the
    /// quasi-interpolant of one piece per coefficient, not the function.
    pub fn coeffs_from_pieces(&self, pieces: &[BezierPiece]) -> Vec<f64> {
        let k = self.degree;
        (0..self.dim())
            .map(|j| {
                // the widest non-empty span inside the support of N_j: the blossom
                // extrapolates the piece to the support's knots, and a wide span keeps
                // that extrapolation (and its rounding) small
                let i = (j.max(k)..=(j + k).min(self.dim() - 1))
                    .max_by(|&p, &q| (self.knots[p + 1] - self.knots[p]).total_cmp(&(self.knots[q + 1] - self.knots[q])))
                    .unwrap_or(k);
                let mid = 0.5 * (self.knots[i] + self.knots[i + 1]);
                let piece = pieces.iter().find(|p| p.a <= mid && mid <= p.b).unwrap_or_else(|| &pieces[if mid < pieces[0].a { 0 } else { pieces.len() - 1 }]);
                piece.blossom(&self.knots[j + 1..=j + k])
            })
            .collect()
    }

    /// Inserts knot `x` once (Boehm); returns the refined space and coefficients.
    ///
    /// # Errors
    /// [`Error::ParameterOutOfRange`] when `x` is outside the domain;
    /// [`Error::InvalidSpace`] when the multiplicity would exceed k + 1.
    pub fn insert_knot(&self, c: &[f64], x: f64) -> Result<(SplineSpace, Vec<f64>)> {
        let (lo, hi) = self.domain();
        if !(lo < x && x < hi) {
            return Err(Error::ParameterOutOfRange { t: x, lo, hi });
        }
        let k = self.degree;
        let span = self.find_span(x);
        let u = &self.knots;
        let mut out = Vec::with_capacity(c.len() + 1);
        for j in 0..=c.len() {
            if j + k <= span {
                out.push(c[j]);
            } else if j > span {
                out.push(c[j - 1]);
            } else {
                let a = (x - u[j]) / (u[j + k] - u[j]);
                out.push((1.0 - a) * c[j - 1] + a * c[j]);
            }
        }
        let mut knots = u.clone();
        knots.insert(span + 1, x);
        let sp = SplineSpace::try_new(k, knots)?;
        Ok((sp, out))
    }

    /// Degree elevation by one, exact (each polynomial piece is raised, then the
    /// coefficients are read off by blossoms in the space with multiplicities + 1).
    pub fn elevate(&self, c: &[f64]) -> (SplineSpace, Vec<f64>) {
        let target = self.refined(1, 0);
        let pieces: Vec<BezierPiece> = self.bezier_pieces(c).into_iter().map(|p| p.elevated()).collect();
        let coeffs = target.coeffs_from_pieces(&pieces);
        (target, coeffs)
    }
}

/// Piegl–Tiller A2.2/A2.3 for a compile-time degree `K` and `ND ≤ K` derivative
/// orders, into the rows `out[0..=ND]` and columns `0..=K`. The operations and their
/// order are those of [`SplineSpace::basis_ders`], so results agree bit for bit; a
/// constant `K` unrolls every loop and keeps the triangle in registers.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the indices are those of the published algorithm
pub(crate) fn basis_fixed<const K: usize, const ND: usize, const R: usize>(knots: &[f64], span: usize, t: f64, out: &mut [[f64; FAST_LEN]; R]) {
    const M: usize = FAST_LEN;
    // the 2K knots the span reads, one bounds check: u[i] = knots[span + 1 − K + i]
    let u = &knots[span + 1 - K..=span + K];
    let mut ndu = [[0.0; M]; M];
    let mut left = [0.0; M];
    let mut right = [0.0; M];
    ndu[0][0] = 1.0;
    for j in 1..=K {
        left[j] = t - u[K - j];
        right[j] = u[K - 1 + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    for j in 0..=K {
        out[0][j] = ndu[j][K];
    }
    if ND == 0 {
        return;
    }
    let mut a = [[0.0; M]; 2];
    for r in 0..=K {
        let (mut s1, mut s2) = (0usize, 1usize);
        a[0][0] = 1.0;
        for d in 1..=ND {
            let mut dd = 0.0;
            let rk = r as isize - d as isize;
            let pk = K - d;
            if r >= d {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                dd = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if (r as isize - 1) <= pk as isize { d - 1 } else { K - r };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                dd += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][d] = -a[s1][d - 1] / ndu[pk + 1][r];
                dd += a[s2][d] * ndu[r][pk];
            }
            if d < R {
                out[d][r] = dd;
            }
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    let mut fac = K as f64;
    for d in 1..=ND.min(R - 1) {
        for v in out[d][..=K].iter_mut() {
            *v *= fac;
        }
        fac *= (K - d) as f64;
    }
}

/// [`basis_fixed`] for a run-time degree `k ≤ MAX_FAST_DEGREE` and order `nd`
/// (clamped to `k` and to the rows of `out`).
#[inline]
fn basis_fixed_dispatch<const R: usize>(k: usize, knots: &[f64], span: usize, t: f64, nd: usize, out: &mut [[f64; FAST_LEN]; R]) {
    let nd = nd.min(k).min(R - 1);
    macro_rules! deg {
        ($k:literal) => {
            match nd {
                0 => basis_fixed::<$k, 0, R>(knots, span, t, out),
                1 => basis_fixed::<$k, 1, R>(knots, span, t, out),
                2 => basis_fixed::<
                    $k,
                    {
                        if $k >= 2 {
                            2
                        } else {
                            1
                        }
                    },
                    R,
                >(knots, span, t, out),
                _ => basis_fixed::<
                    $k,
                    {
                        if $k >= 3 {
                            3
                        } else if $k >= 2 {
                            2
                        } else {
                            1
                        }
                    },
                    R,
                >(knots, span, t, out),
            }
        };
    }
    match k {
        1 => deg!(1),
        2 => deg!(2),
        3 => deg!(3),
        4 => deg!(4),
        5 => deg!(5),
        6 => deg!(6),
        7 => deg!(7),
        _ => unreachable!("callers check the degree against MAX_FAST_DEGREE"),
    }
}

/// One polynomial piece on `[a, b]` in Bézier (Bernstein) form.
#[derive(Clone, Debug, PartialEq)]
pub struct BezierPiece {
    /// left end
    pub a: f64,
    /// right end
    pub b: f64,
    /// Bernstein coefficients; degree = len − 1
    pub coeffs: Vec<f64>,
}

impl BezierPiece {
    /// Degree of the piece.
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }
    /// Blossom `F(x₁, …, x_d)` by de Casteljau with one argument per level.
    pub fn blossom(&self, args: &[f64]) -> f64 {
        let mut b = self.coeffs.clone();
        let d = self.degree();
        for (r, &x) in args.iter().enumerate().take(d) {
            let lam = (x - self.a) / (self.b - self.a);
            for m in 0..d - r {
                b[m] = (1.0 - lam) * b[m] + lam * b[m + 1];
            }
        }
        b[0]
    }
    /// Value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        self.blossom(&vec![t; self.degree()])
    }
    /// Derivative piece (degree − 1): `d (b_{m+1} − b_m) / (b − a)`.
    pub fn derivative(&self) -> BezierPiece {
        let d = self.degree() as f64;
        let h = self.b - self.a;
        let coeffs = if self.degree() == 0 { vec![0.0] } else { self.coeffs.windows(2).map(|w| d * (w[1] - w[0]) / h).collect() };
        BezierPiece { a: self.a, b: self.b, coeffs }
    }
    /// The same polynomial with degree raised by one.
    pub fn elevated(&self) -> BezierPiece {
        let d = self.degree();
        let n = d + 1;
        let mut coeffs = Vec::with_capacity(n + 1);
        for m in 0..=n {
            let w = m as f64 / n as f64;
            let lo = if m > 0 { self.coeffs[m - 1] } else { 0.0 };
            let hi = if m <= d { self.coeffs[m] } else { 0.0 };
            coeffs.push(w * lo + (1.0 - w) * hi);
        }
        BezierPiece { a: self.a, b: self.b, coeffs }
    }
    /// Product with the linear polynomial `t` (degree + 1): Bernstein product formula.
    pub fn times_t(&self) -> BezierPiece {
        let d = self.degree();
        let n = d + 1;
        let lin = [self.a, self.b];
        let mut coeffs = vec![0.0; n + 1];
        for (m, out) in coeffs.iter_mut().enumerate() {
            // c_m = Σ_{i+j=m} C(1,i) C(d,j) / C(n,m) · lin_i · q_j
            let mut s = 0.0;
            for (i, &l) in lin.iter().enumerate() {
                if m < i || m - i > d {
                    continue;
                }
                let j = m - i;
                s += binom(d, j) * l * self.coeffs[j] / binom(n, m);
            }
            *out = s;
        }
        BezierPiece { a: self.a, b: self.b, coeffs }
    }
    /// `α·self + β·other` (same interval and degree).
    pub fn lin_comb(&self, alpha: f64, other: &BezierPiece, beta: f64) -> BezierPiece {
        BezierPiece { a: self.a, b: self.b, coeffs: self.coeffs.iter().zip(&other.coeffs).map(|(x, y)| alpha * x + beta * y).collect() }
    }
}

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The clamped form of a B-spline curve of degree `degree` on any knot vector
/// (`knots.len() == poles.len() + degree + 1`, e.g. the uniform knots of a periodic
/// curve as STEP writes it): the same curve over its domain `[knots[k], knots[n]]`,
/// `n = poles.len()`, with end knots of multiplicity `k + 1`. Each domain end is
/// inserted (Boehm) until it has multiplicity `k`; the poles and knots outside the
/// domain are then dropped. Exact to rounding.
///
/// # Errors
/// [`Error::InvalidSpace`] when the knots are not sorted and finite, too few, or the
/// domain is empty.
pub fn clamp_curve(degree: usize, knots: &[f64], poles: &[[f64; 3]]) -> Result<(Vec<f64>, Vec<[f64; 3]>)> {
    let k = degree;
    let n = poles.len();
    if k == 0 || knots.len() != n + k + 1 || n < k + 1 || knots.iter().any(|x| !x.is_finite()) || knots.windows(2).any(|w| w[1] < w[0]) {
        return Err(Error::InvalidSpace(format!("{} knots for {n} poles of degree {k}", knots.len())));
    }
    let (a, b) = (knots[k], knots[n]);
    if !(b > a) {
        return Err(Error::InvalidSpace(format!("empty domain [{a}, {b}]")));
    }
    let mut kn = knots.to_vec();
    let mut ps = poles.to_vec();
    // one Boehm insertion of x into (kn, ps) in span r (kn[r] <= x <= kn[r + 1])
    let insert = |kn: &mut Vec<f64>, ps: &mut Vec<[f64; 3]>, x: f64, r: usize| {
        let m = ps.len();
        let mut out = Vec::with_capacity(m + 1);
        for j in 0..=m {
            if j + k <= r {
                out.push(ps[j]);
            } else if j > r {
                out.push(ps[j - 1]);
            } else {
                let den = kn[j + k] - kn[j];
                let al = if den > 0.0 { (x - kn[j]) / den } else { 0.0 };
                out.push([0, 1, 2].map(|c| (1.0 - al) * ps[j - 1][c] + al * ps[j][c]));
            }
        }
        kn.insert(r + 1, x);
        *ps = out;
    };
    // the span of x: the last with kn[r] <= x (the domain start), or the last that
    // ends at x (the domain end)
    let span = |kn: &[f64], m: usize, x: f64, at_end: bool| {
        let mut r = k;
        while r + 1 < m && (if at_end { kn[r + 1] < x } else { kn[r + 1] <= x }) {
            r += 1;
        }
        r
    };
    let mult = |kn: &[f64], x: f64| kn.iter().filter(|&&v| v == x).count();
    while mult(&kn, a) < k {
        let r = span(&kn, ps.len(), a, false);
        insert(&mut kn, &mut ps, a, r);
    }
    while mult(&kn, b) < k {
        let r = span(&kn, ps.len(), b, true);
        insert(&mut kn, &mut ps, b, r);
    }
    // k copies of a after some knot before them: the pole before the copies is C(a)
    // (or already k + 1 copies from the first knot on: clamped there)
    let first = kn.iter().position(|&v| v == a).ok_or_else(|| Error::InvalidSpace("domain start lost".into()))?;
    let last = kn.iter().rposition(|&v| v == b).ok_or_else(|| Error::InvalidSpace("domain end lost".into()))?;
    let (start, mut out_knots) = if first == 0 { (0, Vec::new()) } else { (first - 1, vec![a]) };
    out_knots.extend_from_slice(&kn[first..=last]);
    if last + 1 < kn.len() {
        out_knots.push(b);
    }
    let count = out_knots.len() - k - 1;
    if start + count > ps.len() {
        return Err(Error::InvalidSpace("clamped poles out of range".into()));
    }
    let out_poles = ps[start..start + count].to_vec();
    SplineSpace::try_new(k, out_knots.clone())?;
    Ok((out_knots, out_poles))
}

/// Gauss–Legendre nodes and weights on `[-1, 1]` with `n` points (Newton on Legendre
/// polynomials); exact for polynomials of degree `2n − 1`.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            if n == 1 {
                p1 = z;
                p0 = 1.0;
            }
            for j in 2..=n {
                let p2 = ((2 * j - 1) as f64 * z * p1 - (j - 1) as f64 * p0) / j as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 { 1.0 } else { p1 };
            let pnm1 = p0;
            dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    /// de Boor on any knot vector, for the clamping test
    fn de_boor(k: usize, kn: &[f64], ps: &[[f64; 3]], x: f64) -> [f64; 3] {
        let n = ps.len();
        let mut r = k;
        while r + 1 < n && kn[r + 1] <= x {
            r += 1;
        }
        let mut d: Vec<[f64; 3]> = (0..=k).map(|j| ps[j + r - k]).collect();
        for lvl in 1..=k {
            for j in (lvl..=k).rev() {
                let i = j + r - k;
                let al = (x - kn[i]) / (kn[i + k + 1 - lvl] - kn[i]);
                d[j] = [0, 1, 2].map(|c| (1.0 - al) * d[j - 1][c] + al * d[j][c]);
            }
        }
        d[k]
    }

    #[test]
    fn free_basis_agrees_with_the_space_and_skips_empty_spans() {
        // a double interior knot at 1 (an empty span between the two copies)
        let kn = [0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 2.0];
        let sp = super::SplineSpace::try_new(2, kn.to_vec()).unwrap();
        for t in [0.0, 0.3, 1.0, 1.7, 2.0] {
            let span = super::find_span_in(&kn, 2, 5, t);
            assert!(kn[span] < kn[span + 1] && span == sp.find_span(t), "t {t}: span {span}");
            let (n, d) = super::basis_funs_d1(&kn, 2, span, t);
            let (first, ders) = sp.basis_ders(t, 1);
            assert_eq!(first, span - 2);
            for j in 0..3 {
                assert!((n[j] - ders[0][j]).abs() < 1e-15 && (d[j] - ders[1][j]).abs() < 1e-13, "t {t}, j {j}");
            }
            assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn a_periodic_curve_clamps_to_the_same_curve() {
        // uniform knots (a closed periodic cubic as STEP writes it) and a clamped one
        let ps: Vec<[f64; 3]> = (0..9)
            .map(|i| {
                let a = i as f64;
                [a.cos() * 3.0 + 0.1 * a, (1.3 * a).sin(), 0.2 * a * a]
            })
            .collect();
        for kn in [(0..13).map(|i| i as f64 * 0.5).collect::<Vec<f64>>(), vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 3.0, 4.0, 5.0, 5.0, 5.0, 5.0]] {
            let (ck, cp) = clamp_curve(3, &kn, &ps).unwrap();
            let sp = SplineSpace::try_new(3, ck.clone()).unwrap();
            let (a, b) = (kn[3], kn[9]);
            assert_eq!(sp.domain(), (a, b));
            for i in 0..=40 {
                let x = a + (b - a) * i as f64 / 40.0;
                let x = x.min(b - 1e-12);
                let p = de_boor(3, &kn, &ps, x);
                let q = de_boor(3, &ck, &cp, x);
                for c in 0..3 {
                    assert!((p[c] - q[c]).abs() <= 1e-12, "{x}: {p:?} vs {q:?}");
                }
            }
        }
    }

    use super::*;

    fn space() -> SplineSpace {
        SplineSpace::try_new(3, vec![0., 0., 0., 0., 0.3, 0.3, 0.5, 0.8, 1., 1., 1., 1.]).unwrap()
    }

    #[test]
    fn partition_of_unity_and_derivatives_match_finite_differences() {
        let sp = space();
        let c: Vec<f64> = (0..sp.dim()).map(|i| (i as f64 * 1.3).sin()).collect();
        for &t in &[0.0, 0.1, 0.3, 0.45, 0.79, 0.95, 1.0] {
            let (_, b) = sp.basis_ders(t, 0);
            assert!((b[0].iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let h = 1e-6;
            if t > h && t < 1.0 - h && (t - 0.3).abs() > h {
                let d = sp.eval_ders(&c, t, 2);
                let fd = (sp.eval(&c, t + h) - sp.eval(&c, t - h)) / (2.0 * h);
                assert!((d[1] - fd).abs() < 1e-6, "t={t}: {} vs {}", d[1], fd);
                let dd = sp.derivative_space().unwrap();
                let dc = sp.derivative_coeffs(&c);
                assert!((dd.eval(&dc, t) - d[1]).abs() < 1e-12);
            }
            assert!((sp.eval(&c, t) - sp.eval_ders(&c, t, 0)[0]).abs() < 1e-14);
        }
    }

    #[test]
    fn fast_basis_matches_general_basis() {
        for k in 1..=9 {
            let sp = SplineSpace::uniform(k, k + 6, -1.0, 2.0).unwrap();
            for &t in &[-1.0, -0.3, 0.5, 1.7, 2.0] {
                let (f1, b1) = sp.basis_ders(t, 2);
                let (f2, b2) = sp.basis_ders2(t, 2);
                assert_eq!(f1, f2);
                for d in 0..=2.min(k) {
                    for j in 0..=k.min(MAX_FAST_DEGREE) {
                        assert!((b1[d][j] - b2[d][j]).abs() < 1e-12 * (1.0 + b1[d][j].abs()), "k={k} d={d}");
                    }
                }
            }
        }
    }

    #[test]
    fn fixed_degree_basis_is_bit_identical_and_span_hint_agrees() {
        // uneven knots with a double and a triple interior knot, parameters on and
        // between knots and just outside the domain
        for k in 1..=MAX_FAST_DEGREE {
            let interior = [-0.55, -0.2, -0.2, 0.1, 0.45, 0.45, 0.45, 0.8, 1.3];
            let interior: Vec<f64> = {
                // multiplicities above k are not allowed
                let mut v: Vec<f64> = Vec::new();
                for x in interior {
                    if v.iter().filter(|&&y| y == x).count() < k {
                        v.push(x);
                    }
                }
                v
            };
            let sp = SplineSpace::from_interior(k, -1.0, 2.0, &interior).unwrap();
            let mut ts: Vec<f64> = (0..=97).map(|i| -1.0 - 1e-13 + (3.0 + 2e-13) * i as f64 / 97.0).collect();
            ts.extend_from_slice(&[-1.0, 2.0, -0.2, 0.45, 0.1, 1.3]);
            let mut hint = k;
            for &t in &ts {
                let (f1, b1) = sp.basis_ders(t, 3);
                let span = sp.find_span(t);
                assert_eq!(sp.span_near(t, hint), span, "k={k} t={t} hint={hint}");
                assert_eq!(sp.span_near(t, span), span);
                hint = span;
                let mut b2 = [[0.0; FAST_LEN]; 3];
                let mut b3 = [[0.0; FAST_LEN]; 4];
                assert_eq!(sp.basis_ders2_at(t, span, 2, &mut b2), f1);
                assert_eq!(sp.basis_ders3_at(t, span, &mut b3), f1);
                let (f0, b0) = sp.basis_ders2(t, 2);
                assert_eq!(f0, f1);
                for d in 0..=3.min(k) {
                    for j in 0..=k {
                        assert_eq!(b3[d][j].to_bits(), b1[d][j].to_bits(), "k={k} t={t} d={d} j={j}");
                        if d <= 2 {
                            assert_eq!(b2[d][j].to_bits(), b1[d][j].to_bits(), "k={k} t={t} d={d} j={j}");
                            assert_eq!(b0[d][j].to_bits(), b1[d][j].to_bits());
                        }
                    }
                }
                // rows and columns beyond the degree are not written
                for row in b0.iter().skip(k.min(2) + 1) {
                    assert!(row.iter().all(|v| *v == 0.0));
                }
                assert!(b0.iter().all(|row| row[k + 1..].iter().all(|v| *v == 0.0)));
            }
        }
    }

    #[test]
    fn greville_reproduces_identity() {
        let sp = space();
        let g = sp.greville();
        for &t in &[0.0, 0.2, 0.33, 0.7, 1.0] {
            assert!((sp.eval(&g, t) - t).abs() < 1e-15);
        }
    }

    #[test]
    fn elevation_and_knot_insertion_are_exact() {
        let sp = space();
        let c: Vec<f64> = (0..sp.dim()).map(|i| (i as f64).powi(2) - 3.0).collect();
        let (e, ec) = sp.elevate(&c);
        let (ins, ic) = sp.insert_knot(&c, 0.61).unwrap();
        assert_eq!(e.degree(), 4);
        for i in 0..=50 {
            let t = i as f64 / 50.0;
            assert!((e.eval(&ec, t) - sp.eval(&c, t)).abs() < 1e-12);
            assert!((ins.eval(&ic, t) - sp.eval(&c, t)).abs() < 1e-12);
        }
    }

    #[test]
    fn bezier_product_and_derivative() {
        let p = BezierPiece { a: 0.5, b: 2.0, coeffs: vec![1.0, -2.0, 0.5, 3.0] };
        let q = p.times_t();
        let d = p.derivative();
        for &t in &[0.5, 0.8, 1.7, 2.0] {
            assert!((q.eval(t) - t * p.eval(t)).abs() < 1e-13);
            let h = 1e-6;
            assert!((d.eval(t) - (p.eval(t + h) - p.eval(t - h)) / (2.0 * h)).abs() < 1e-6);
            assert!((p.elevated().eval(t) - p.eval(t)).abs() < 1e-13);
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials() {
        let (x, w) = gauss_legendre(5);
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
        assert!((s - 2.0 / 9.0).abs() < 1e-14);
        let (x1, w1) = gauss_legendre(1);
        assert!((x1[0]).abs() < 1e-15 && (w1[0] - 2.0).abs() < 1e-15);
    }

    #[test]
    fn bad_spaces_are_rejected() {
        assert!(SplineSpace::try_new(3, vec![0., 0., 0., 1., 1., 1., 1., 1.]).is_err());
        assert!(SplineSpace::try_new(2, vec![0., 0., 0., 0.7, 0.5, 1., 1., 1.]).is_err());
        assert!(SplineSpace::try_new(2, vec![0., 0., 0., f64::NAN, 1., 1., 1.]).is_err());
        assert!(SplineSpace::uniform(3, 3, 0., 1.).is_err());
    }
}
