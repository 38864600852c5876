//! Chebyshev interpolants on an interval: values at Chebyshev–Lobatto points,
//! coefficients (DCT-I), Clenshaw evaluation, derivative and antiderivative. Used to
//! integrate the development of a cone piece to rounding (spectral accuracy for the
//! analytic integrands involved).

/// `f(t) = Σ c_j T_j(x)`, `x = (2t − a − b)/(b − a)`, on `[a, b]`.
#[derive(Clone, Debug)]
pub(crate) struct Cheb {
    pub a: f64,
    pub b: f64,
    pub c: Vec<f64>,
}

/// The `n` Chebyshev–Lobatto points of `[a, b]`, in increasing order.
pub(crate) fn nodes(n: usize, a: f64, b: f64) -> Vec<f64> {
    let m = (n - 1) as f64;
    (0..n)
        .map(|k| {
            let x = -(std::f64::consts::PI * k as f64 / m).cos();
            0.5 * (a + b) + 0.5 * (b - a) * x
        })
        .collect()
}

impl Cheb {
    /// Interpolant through values at [`nodes`] (increasing order).
    pub fn from_values(vals: &[f64], a: f64, b: f64) -> Self {
        let n = vals.len();
        let m = (n - 1) as f64;
        // nodes are x_k = −cos(πk/m) = cos(π(m−k)/m): reverse to the standard order
        let f: Vec<f64> = vals.iter().rev().copied().collect();
        let mut c = vec![0.0; n];
        for (j, cj) in c.iter_mut().enumerate() {
            let mut s = 0.0;
            for (k, fk) in f.iter().enumerate() {
                let w = if k == 0 || k == n - 1 { 0.5 } else { 1.0 };
                // reduce j·k mod 2(n − 1) first: the cosine of a large argument loses digits
                let jk = (j * k) % (2 * (n - 1));
                s += w * fk * (std::f64::consts::PI * jk as f64 / m).cos();
            }
            *cj = 2.0 * s / m;
        }
        c[0] *= 0.5;
        c[n - 1] *= 0.5;
        // chop the trailing coefficients that are rounding noise: they would be
        // amplified by differentiation (T_j'(±1) = ±j²)
        let big = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let keep = c.iter().rposition(|v| v.abs() > 4.0 * f64::EPSILON * big).map_or(1, |i| i + 1);
        for v in c.iter_mut().skip(keep.max(1)) {
            *v = 0.0;
        }
        Self { a, b, c }
    }

    /// Value at `t` (Clenshaw).
    pub fn eval(&self, t: f64) -> f64 {
        let x = (2.0 * t - self.a - self.b) / (self.b - self.a);
        let (mut b1, mut b2) = (0.0, 0.0);
        for &cj in self.c.iter().skip(1).rev() {
            let b0 = 2.0 * x * b1 - b2 + cj;
            b2 = b1;
            b1 = b0;
        }
        x * b1 - b2 + self.c[0]
    }

    /// Derivative interpolant.
    pub fn derivative(&self) -> Self {
        let n = self.c.len();
        if n < 2 {
            return Self { a: self.a, b: self.b, c: vec![0.0] };
        }
        let mut d = vec![0.0; n + 1];
        for j in (1..n).rev() {
            d[j - 1] = d[j + 1] + 2.0 * j as f64 * self.c[j];
        }
        d[0] *= 0.5;
        d.truncate(n - 1);
        let s = 2.0 / (self.b - self.a);
        Self { a: self.a, b: self.b, c: d.into_iter().map(|v| v * s).collect() }
    }

    /// Antiderivative vanishing at `a`.
    pub fn antiderivative(&self) -> Self {
        let n = self.c.len();
        let c = |j: usize| if j < n { self.c[j] } else { 0.0 };
        let mut big = vec![0.0; n + 1];
        for (j, bj) in big.iter_mut().enumerate().skip(1) {
            let prev = if j == 1 { 2.0 * c(0) } else { c(j - 1) };
            *bj = (prev - c(j + 1)) / (2.0 * j as f64);
        }
        let s = 0.5 * (self.b - self.a);
        for v in big.iter_mut() {
            *v *= s;
        }
        // value at x = −1 is Σ C_j (−1)^j
        let at_a: f64 = big.iter().enumerate().skip(1).map(|(j, v)| if j % 2 == 0 { *v } else { -*v }).sum();
        big[0] = -at_a;
        Self { a: self.a, b: self.b, c: big }
    }

    /// Largest absolute value among the last three coefficients relative to the largest
    /// coefficient (a convergence indicator; zero once the series was chopped there).
    pub fn tail(&self) -> f64 {
        let n = self.c.len();
        let big = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        self.c[n.saturating_sub(3)..].iter().fold(0.0f64, |m, v| m.max(v.abs())) / big
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_differentiates_and_integrates() {
        let (a, b) = (0.3, 1.1);
        let t = nodes(33, a, b);
        let v: Vec<f64> = t.iter().map(|x| (2.0 * x).sin()).collect();
        let f = Cheb::from_values(&v, a, b);
        for &x in &[0.3, 0.5, 0.77, 1.1] {
            assert!((f.eval(x) - (2.0 * x).sin()).abs() < 1e-14, "{}", f.eval(x) - (2.0 * x).sin());
            let de = f.derivative().eval(x) - 2.0 * (2.0 * x).cos();
            assert!(de.abs() < 1e-12, "{de}");
            let want = (-(2.0 * x).cos() + (2.0 * a).cos()) / 2.0;
            assert!((f.antiderivative().eval(x) - want).abs() < 1e-14, "{}", f.antiderivative().eval(x) - want);
        }
        assert!(f.tail() < 1e-15);
    }
}
