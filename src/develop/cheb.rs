//! Chebyshev interpolation and integration on `[−1, 1]` (Clenshaw–Curtis), and an
//! adaptive Gauss–Legendre rule.
use crate::bspline::gauss_legendre;
use std::sync::OnceLock;

/// Polynomial degree of the interpolants; `DEG + 1` Chebyshev–Lobatto points.
pub(crate) const DEG: usize = 32;
/// Number of trailing coefficients whose size is the truncation estimate.
const TAIL: usize = 5;

struct Table {
    nodes: Vec<f64>,
    /// `cos(π m / DEG)` for `m < 2·DEG`
    cos: Vec<f64>,
}

fn table() -> &'static Table {
    static T: OnceLock<Table> = OnceLock::new();
    T.get_or_init(|| {
        let pi = std::f64::consts::PI;
        let nodes = (0..=DEG).map(|j| (pi * j as f64 / DEG as f64).cos()).collect();
        let cos = (0..2 * DEG).map(|m| (pi * m as f64 / DEG as f64).cos()).collect();
        Table { nodes, cos }
    })
}

/// The Chebyshev–Lobatto points `τⱼ = cos(πj/DEG)`, `j = 0..=DEG` (τ₀ = 1).
pub(crate) fn nodes() -> &'static [f64] {
    &table().nodes
}

/// Coefficients `c` of the interpolant `Σ cₖ Tₖ` of values at [`nodes`] (DCT-I).
pub(crate) fn coeffs(values: &[f64]) -> Vec<f64> {
    let tb = table();
    let n = DEG;
    (0..=n)
        .map(|k| {
            let mut s = 0.0;
            for (j, f) in values.iter().enumerate() {
                let w = if j == 0 || j == n { 0.5 } else { 1.0 };
                s += w * f * tb.cos[(j * k) % (2 * n)];
            }
            let c = 2.0 * s / n as f64;
            if k == 0 || k == n {
                0.5 * c
            } else {
                c
            }
        })
        .collect()
}

/// Coefficients of the antiderivative `F` of `Σ cₖ Tₖ` with `F(−1) = 0`, scaled by
/// `scale` (the half-width of the interval, `dt = scale·dτ`). Exact: degree `len(c)`.
pub(crate) fn integrate(c: &[f64], scale: f64) -> Vec<f64> {
    let n = c.len();
    let get = |k: usize| if k < n { c[k] } else { 0.0 };
    let mut out = vec![0.0; n + 1];
    out[1] = get(0) - 0.5 * get(2);
    for (k, o) in out.iter_mut().enumerate().skip(2) {
        *o = (get(k - 1) - get(k + 1)) / (2.0 * k as f64);
    }
    // F(−1) = Σ Cₖ (−1)ᵏ = 0
    let mut s = 0.0;
    for (k, o) in out.iter().enumerate().skip(1) {
        s += if k % 2 == 0 { *o } else { -*o };
    }
    out[0] = -s;
    for o in out.iter_mut() {
        *o *= scale;
    }
    out
}

/// `Σ cₖ Tₖ(x)` by Clenshaw's recurrence.
pub(crate) fn eval(c: &[f64], x: f64) -> f64 {
    let (mut b1, mut b2) = (0.0, 0.0);
    for &ck in c.iter().skip(1).rev() {
        let b0 = ck + 2.0 * x * b1 - b2;
        b2 = b1;
        b1 = b0;
    }
    c[0] + x * b1 - b2
}

/// [`eval`] of three series at one point, the recurrences interleaved (they are
/// independent, so this is three times the work in about the time of one); each
/// result is bit-for-bit that of [`eval`].
pub(crate) fn eval3(c: [&[f64]; 3], x: f64) -> [f64; 3] {
    let n = c[0].len();
    if c[1].len() != n || c[2].len() != n || n == 0 {
        return c.map(|c| eval(c, x));
    }
    let (mut b1, mut b2) = ([0.0; 3], [0.0; 3]);
    for k in (1..n).rev() {
        for j in 0..3 {
            let b0 = c[j][k] + 2.0 * x * b1[j] - b2[j];
            b2[j] = b1[j];
            b1[j] = b0;
        }
    }
    [0, 1, 2].map(|j| c[j][0] + x * b1[j] - b2[j])
}

/// `Σ cₖ` (the value at τ = 1).
pub(crate) fn value_at_one(c: &[f64]) -> f64 {
    c.iter().sum()
}

/// Sum of the magnitudes of the last few coefficients: the truncation estimate.
pub(crate) fn tail(c: &[f64]) -> f64 {
    c.iter().rev().take(TAIL).map(|v| v.abs()).sum()
}

struct Gl {
    x: Vec<f64>,
    w: Vec<f64>,
}

fn gl() -> &'static Gl {
    static G: OnceLock<Gl> = OnceLock::new();
    G.get_or_init(|| {
        let (x, w) = gauss_legendre(12);
        Gl { x, w }
    })
}

/// 12-point Gauss–Legendre on `[a, b]`.
pub(crate) fn gauss<F: FnMut(f64) -> f64>(f: &mut F, a: f64, b: f64) -> f64 {
    let g = gl();
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    g.x.iter().zip(&g.w).map(|(x, w)| w * f(m + h * x)).sum::<f64>() * h
}

/// Fixed low-order Gauss–Legendre (8 points) on `[a, b]`, exact to degree 15.
pub(crate) fn gauss8<F: FnMut(f64) -> f64>(f: &mut F, a: f64, b: f64) -> f64 {
    static G: OnceLock<Gl> = OnceLock::new();
    let g = G.get_or_init(|| {
        let (x, w) = gauss_legendre(8);
        Gl { x, w }
    });
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    g.x.iter().zip(&g.w).map(|(x, w)| w * f(m + h * x)).sum::<f64>() * h
}

/// Adaptive Gauss–Legendre: a span is accepted when the 12-point rule on it and the
/// sum of the rules on its halves agree to `tol` (absolute, shared out by width).
/// Returns `(integral, error estimate)`.
pub(crate) fn adaptive<F: FnMut(f64) -> f64>(f: &mut F, a: f64, b: f64, tol: f64) -> (f64, f64) {
    if b <= a {
        return (0.0, 0.0);
    }
    let whole = gauss(f, a, b);
    let floor = 1e-15 * whole.abs();
    rec(f, a, b, whole, tol.max(floor), floor, 30)
}

fn rec<F: FnMut(f64) -> f64>(f: &mut F, a: f64, b: f64, whole: f64, tol: f64, floor: f64, depth: usize) -> (f64, f64) {
    let m = 0.5 * (a + b);
    let l = gauss(f, a, m);
    let r = gauss(f, m, b);
    let diff = (l + r - whole).abs();
    if diff <= tol || depth == 0 || m <= a || m >= b {
        return (l + r, diff);
    }
    let t = (0.5 * tol).max(floor);
    let (vl, el) = rec(f, a, m, l, t, floor, depth - 1);
    let (vr, er) = rec(f, m, b, r, t, floor, depth - 1);
    (vl + vr, el + er)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_integrates_exactly() {
        // exp on [−1, 1]: antiderivative exp(τ) − exp(−1)
        let vals: Vec<f64> = nodes().iter().map(|t| t.exp()).collect();
        let c = coeffs(&vals);
        for x in [-1.0, -0.3, 0.2, 0.9, 1.0] {
            assert!((eval(&c, x) - f64::exp(x)).abs() < 1e-15 * 4.0);
        }
        let ci = integrate(&c, 1.0);
        for x in [-1.0, -0.5, 0.0, 0.7, 1.0] {
            assert!((eval(&ci, x) - (f64::exp(x) - f64::exp(-1.0))).abs() < 1e-14, "{x}");
        }
        assert!((value_at_one(&ci) - (1f64.exp() - (-1f64).exp())).abs() < 1e-14);
        assert!(tail(&c) < 1e-15);
        let c2: Vec<f64> = c.iter().map(|v| v * 0.7 - 0.1).collect();
        let c3: Vec<f64> = c.iter().rev().copied().collect();
        for x in [-1.0, -0.3, 0.2, 0.9, 1.0] {
            let e = eval3([&c, &c2, &c3], x);
            assert_eq!(e, [eval(&c, x), eval(&c2, x), eval(&c3, x)]);
        }
        assert_eq!(eval3([&c, &c2, &c[..5]], 0.3), [eval(&c, 0.3), eval(&c2, 0.3), eval(&c[..5], 0.3)]);
        // a scaled interval: ∫₀² t² dt with t = 1 + τ
        let vals: Vec<f64> = nodes().iter().map(|t| (1.0 + t).powi(2)).collect();
        let ci = integrate(&coeffs(&vals), 1.0);
        assert!((value_at_one(&ci) - 8.0 / 3.0).abs() < 1e-14);
    }

    #[test]
    fn adaptive_handles_kinks() {
        let (v, e) = adaptive(&mut |x: f64| (x - 0.3).abs(), -1.0, 1.0, 1e-13);
        assert!((v - (0.5 * 1.3 * 1.3 + 0.5 * 0.7 * 0.7)).abs() < 1e-12, "{v} {e}");
        let (v, _) = adaptive(&mut |x: f64| x.sin(), 0.0, std::f64::consts::PI, 1e-14);
        assert!((v - 2.0).abs() < 1e-14);
    }
}
