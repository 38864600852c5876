//! One-dimensional minimisation of distances along curves: the nearest of evenly
//! spaced samples, refined by golden sections in the bracket around it. Foot points
//! on trim edges, spline edges, cone rulings and MRA contours all use it.

/// Golden-section minimisation of a unimodal `f` on `[a, b]`: `(argmin, min)`, to
/// 1e-15 of the bracket's position or 80 sections.
pub fn golden_min(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..80 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
        if (b - a).abs() < 1e-15 * (1.0 + a.abs()) {
            break;
        }
    }
    if f1 < f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// The minimum of `f` on `[a, b]`: the best of `n + 1` evenly spaced samples, then
/// [`golden_min`] over the two sample intervals beside it (clamped to `[a, b]`).
/// `(argmin, min)`; the sample's own value wins a tie.
pub fn sampled_min(f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize) -> (f64, f64) {
    let n = n.max(1);
    let h = (b - a) / n as f64;
    let (mut best, mut bv) = (a, f(a));
    for k in 1..=n {
        let x = a + h * k as f64;
        let v = f(x);
        if v < bv {
            (best, bv) = (x, v);
        }
    }
    let (lo, hi) = ((best - h.abs()).max(a.min(b)), (best + h.abs()).min(a.max(b)));
    let (x, v) = golden_min(f, lo, hi);
    if v < bv {
        (x, v)
    } else {
        (best, bv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_min_finds_the_global_minimum_of_a_multimodal_function() {
        // cos(5x) + 0.1 x on [0, 4]: local minima near 0.63, 1.89, 3.14; the global
        // one is the first (cos ≈ −1 there and the slope term smallest)
        let f = |x: f64| (5.0 * x).cos() + 0.1 * x;
        let (x, v) = sampled_min(&f, 0.0, 4.0, 64);
        // f'(x) = −5 sin(5x) + 0.1 = 0 near 5x = π: sin(5x) = 0.02, x = (π − asin(0.02)) / 5
        let exact = (std::f64::consts::PI - (0.02f64).asin()) / 5.0;
        assert!((x - exact).abs() < 1e-7, "{x} vs {exact}");
        assert!((v - f(exact)).abs() < 1e-14);
        // at an end of the range
        let (x, _) = sampled_min(&|x: f64| x, 2.0, 3.0, 8);
        assert_eq!(x, 2.0);
        let (x, _) = golden_min(&|x: f64| (x - 0.3).powi(2), 0.0, 1.0);
        assert!((x - 0.3).abs() < 1e-7);
    }
}
