//! Stage helpers: B-spline evaluation and interpolation on plain knot vectors and
//! poles. Takes a degree, knots and points (or a function to interpolate) and
//! returns poles or points: span search and Cox–de Boor basis, evaluation of a curve
//! and of a ruled patch, Greville collocation ([`interpolate`]), and the
//! interpolating splines through points at chord-length parameters
//! ([`chord_length_cubic`], banded elimination in [`interpolate_at`]).
use super::geom::dist;
use crate::bspline::{basis_funs, find_span_in};
use crate::error::{Error, Result};
use crate::patch::RuledPatch;

// ---------------------------------------------------------------------------
// B-spline helpers (t-direction of a patch)

pub(crate) fn eval_curve(deg: usize, knots: &[f64], poles: &[[f64; 3]], t: f64) -> [f64; 3] {
    let span = find_span_in(knots, deg, knots.len() - deg - 1, t);
    let b = basis_funs(knots, deg, span, t);
    let mut p = [0.0; 3];
    for (j, w) in b.iter().enumerate() {
        for (k, pk) in p.iter_mut().enumerate() {
            *pk += w * poles[span - deg + j][k];
        }
    }
    p
}

pub(super) fn eval_patch(patch: &RuledPatch, s: f64, t: f64) -> [f64; 3] {
    let a = eval_curve(patch.degree, &patch.knots, &patch.poles_a, t);
    let b = eval_curve(patch.degree, &patch.knots, &patch.poles_b, t);
    [0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k])
}

/// Control points of the spline of degree `deg` on `knots` that interpolates `f` at
/// the Greville abscissae; exact (to rounding) when `f` lies in that spline space.
pub(super) fn interpolate(deg: usize, knots: &[f64], f: impl Fn(f64) -> [f64; 3]) -> Result<Vec<[f64; 3]>> {
    let n = knots.len() - deg - 1;
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut rhs = nalgebra::DMatrix::<f64>::zeros(n, 3);
    for i in 0..n {
        let xi = knots[i + 1..=i + deg].iter().sum::<f64>() / deg as f64;
        let span = find_span_in(knots, deg, knots.len() - deg - 1, xi);
        for (j, w) in basis_funs(knots, deg, span, xi).into_iter().enumerate() {
            a[(i, span - deg + j)] = w;
        }
        let v = f(xi);
        for k in 0..3 {
            rhs[(i, k)] = v[k];
        }
    }
    let x = a.lu().solve(&rhs).ok_or_else(|| Error::Geometry("edge curve construction: singular collocation system".into()))?;
    Ok((0..n).map(|i| [x[(i, 0)], x[(i, 1)], x[(i, 2)]]).collect())
}

/// An interpolating B-spline: `(knots, poles, t)`, `t` the parameters of the points
/// it passes through.
pub(crate) type ChordSpline = (Vec<f64>, Vec<[f64; 3]>, Vec<f64>);

/// The cubic B-spline through `pts` (at least 4) at their chord-length parameters
/// `t ∈ [0, 1]`, with averaged knots (de Boor): `(knots, poles, t)`. `None` for
/// fewer than 4 points, a zero length or a singular collocation matrix.
pub(crate) fn chord_length_cubic(pts: &[[f64; 3]]) -> Option<ChordSpline> {
    if pts.len() < 4 {
        return None;
    }
    chord_length_spline(pts, 3)
}

/// [`chord_length_cubic`] of degree `deg` (`1 ≤ deg < pts.len()`).
pub(super) fn chord_length_spline(pts: &[[f64; 3]], deg: usize) -> Option<ChordSpline> {
    let m = pts.len();
    if deg == 0 || m < deg + 1 {
        return None;
    }
    let mut t = vec![0.0; m];
    for j in 1..m {
        t[j] = t[j - 1] + dist(pts[j - 1], pts[j]);
    }
    let total = t[m - 1];
    if !(total > 0.0) {
        return None;
    }
    t.iter_mut().for_each(|x| *x /= total);
    t[m - 1] = 1.0;
    let mut knots = vec![0.0; deg + 1];
    for j in 1..m - deg {
        knots.push(t[j..j + deg].iter().sum::<f64>() / deg as f64);
    }
    knots.extend(std::iter::repeat_n(1.0, deg + 1));
    let poles = interpolate_at(deg, &knots, &t, pts)?;
    Some((knots, poles, t))
}

/// Poles of the B-spline of degree `deg` on `knots` through `pts[j]` at `t[j]`, by
/// Gaussian elimination without pivoting on the banded collocation matrix (totally
/// positive for parameters interlaced with the knots, as the averaged knots are, so
/// elimination without pivoting is stable; de Boor). `None` when a pivot vanishes.
pub(super) fn interpolate_at(deg: usize, knots: &[f64], t: &[f64], pts: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    let m = pts.len();
    // row i holds columns i − w ..= i + w at offsets 0 ..= 2w
    let w = deg;
    let width = 2 * w + 1;
    let mut a = vec![0.0; m * width];
    let mut rhs: Vec<[f64; 3]> = pts.to_vec();
    for i in 0..m {
        let span = find_span_in(knots, deg, knots.len() - deg - 1, t[i]);
        for (j, b) in basis_funs(knots, deg, span, t[i]).into_iter().enumerate() {
            let col = span - deg + j;
            if col + w < i || col > i + w {
                return None;
            }
            a[i * width + col + w - i] = b;
        }
    }
    let at = |a: &[f64], i: usize, col: usize| a[i * width + col + w - i];
    for k in 0..m {
        let piv = at(&a, k, k);
        if piv.abs() < 1e-300 {
            return None;
        }
        for i in k + 1..m.min(k + w + 1) {
            let f = at(&a, i, k) / piv;
            if f == 0.0 {
                continue;
            }
            for col in k..m.min(k + w + 1) {
                if col + w >= i && col <= i + w {
                    let v = at(&a, k, col);
                    a[i * width + col + w - i] -= f * v;
                }
            }
            let r = rhs[k];
            for (x, y) in rhs[i].iter_mut().zip(r) {
                *x -= f * y;
            }
        }
    }
    let mut x = vec![[0.0; 3]; m];
    for k in (0..m).rev() {
        let mut s = rhs[k];
        for col in k + 1..m.min(k + w + 1) {
            let v = at(&a, k, col);
            for d in 0..3 {
                s[d] -= v * x[col][d];
            }
        }
        let piv = at(&a, k, k);
        x[k] = s.map(|y| y / piv);
    }
    x.iter().flatten().all(|v| v.is_finite()).then_some(x)
}
