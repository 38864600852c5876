//! The small geometry kernel every layer uses: vectors in R³ and R² as plain arrays,
//! polygon areas and bounding boxes. Defined once here; the modules import these
//! (the public `dual::{dot3, cross3, norm3, sub3, scale3}` are re-exports).
//!
//! The 3-vector functions take their arguments by value or by reference alike
//! (`impl Borrow<[f64; 3]>`), so `dot(a, b)` and `dot(&a, &b)` are the same call;
//! each is one expression, inlined, in the order the formula reads.
//!
//! ```
//! use torse::geom::{cross, dot, norm, signed_area, unit};
//! let (x, y) = ([1.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
//! assert_eq!(cross(x, y), [0.0, 0.0, 2.0]);
//! assert_eq!(dot(&x, &y), 0.0);
//! assert_eq!(unit(y), Some([0.0, 1.0, 0.0]));
//! assert_eq!(unit([0.0; 3]), None);
//! assert_eq!(norm([3.0, 4.0, 12.0]), 13.0);
//! // the unit square, counter-clockwise
//! assert_eq!(signed_area(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), 1.0);
//! ```
use std::borrow::Borrow;

/// A point or vector in R³.
pub type V3 = [f64; 3];
/// A point or vector in R².
pub type V2 = [f64; 2];

/// `a + b`.
#[inline]
pub fn add(a: impl Borrow<V3>, b: impl Borrow<V3>) -> V3 {
    let (a, b) = (a.borrow(), b.borrow());
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
/// `a − b`.
#[inline]
pub fn sub(a: impl Borrow<V3>, b: impl Borrow<V3>) -> V3 {
    let (a, b) = (a.borrow(), b.borrow());
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// `s·a`.
#[inline]
pub fn scale(a: impl Borrow<V3>, s: f64) -> V3 {
    let a = a.borrow();
    [a[0] * s, a[1] * s, a[2] * s]
}
/// `a + s·b`.
#[inline]
pub fn axpy(a: impl Borrow<V3>, s: f64, b: impl Borrow<V3>) -> V3 {
    let (a, b) = (a.borrow(), b.borrow());
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}
/// `a · b`.
#[inline]
pub fn dot(a: impl Borrow<V3>, b: impl Borrow<V3>) -> f64 {
    let (a, b) = (a.borrow(), b.borrow());
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// `a × b`.
#[inline]
pub fn cross(a: impl Borrow<V3>, b: impl Borrow<V3>) -> V3 {
    let (a, b) = (a.borrow(), b.borrow());
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
/// `|a| = √(a · a)`.
#[inline]
pub fn norm(a: impl Borrow<V3>) -> f64 {
    let a = a.borrow();
    dot(a, a).sqrt()
}
/// `|a − b|`.
#[inline]
pub fn dist(a: impl Borrow<V3>, b: impl Borrow<V3>) -> f64 {
    norm(sub(a, b))
}
/// `a / |a|` (as `a · (1/|a|)`), or `None` for a zero or non-finite vector.
#[inline]
pub fn unit(a: impl Borrow<V3>) -> Option<V3> {
    let a = a.borrow();
    let l = norm(a);
    (l > 0.0 && l.is_finite()).then(|| scale(a, 1.0 / l))
}
/// Distance from `p` to the segment `a`–`b`: to the foot `a + s (b − a)`,
/// `s = (p − a)·(b − a) / |b − a|²` clamped to `[0, 1]` (`s = 0` for `a = b`).
#[inline]
pub fn dist_to_segment(p: impl Borrow<V3>, a: impl Borrow<V3>, b: impl Borrow<V3>) -> f64 {
    let (p, a, b) = (p.borrow(), a.borrow(), b.borrow());
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let s = if l2 > 0.0 { (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]])
}
/// Twice the vector area of a closed polygon, `Σ (pᵢ − p₀) × (pᵢ₊₁ − p₀)` (a fan
/// from the first vertex): its direction is Newell's normal, oriented by the
/// winding; zero for an empty polygon.
pub fn newell_normal(pts: &[V3]) -> V3 {
    let mut n = [0.0; 3];
    let Some(&origin) = pts.first() else { return n };
    for i in 0..pts.len() {
        n = add(n, cross(sub(pts[i], origin), sub(pts[(i + 1) % pts.len()], origin)));
    }
    n
}
/// Twice the vector area of a closed polygon by Newell's formula,
/// `Σ ((yᵢ − yᵢ₊₁)(zᵢ + zᵢ₊₁), (zᵢ − zᵢ₊₁)(xᵢ + xᵢ₊₁), (xᵢ − xᵢ₊₁)(yᵢ + yᵢ₊₁))`: the
/// same vector as [`newell_normal`], rounded differently (its sums grow with the
/// polygon's distance from the origin). The STEP writer's planes and the cone
/// splines' axes are built on it.
pub fn newell_sum(pts: &[V3]) -> V3 {
    let mut n = [0.0; 3];
    for i in 0..pts.len() {
        let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
        n = [n[0] + (a[1] - b[1]) * (a[2] + b[2]), n[1] + (a[2] - b[2]) * (a[0] + b[0]), n[2] + (a[0] - b[0]) * (a[1] + b[1])];
    }
    n
}
/// Some unit vector orthogonal to the unit vector `n`.
#[inline]
pub fn any_orthogonal(n: V3) -> V3 {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() < 0.6 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let v = sub(a, scale(n, dot(a, n)));
    unit(v).unwrap_or([0.0, 0.0, 1.0])
}
/// Angle between two unit vectors, `atan2(|a × b|, a · b)`: robust near 0 and π.
#[inline]
pub fn angle_between(a: V3, b: V3) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

/// `a + b` in R².
#[inline]
pub fn add2(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}
/// `a − b` in R².
#[inline]
pub fn sub2(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}
/// `a · b` in R².
#[inline]
pub fn dot2(a: V2, b: V2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
/// The scalar cross product `a₀b₁ − a₁b₀` (twice the signed area of `0, a, b`).
#[inline]
pub fn cross2(a: V2, b: V2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
/// Orientation of `o, a, b`: `(a − o) × (b − o)`, positive when they turn
/// counter-clockwise.
#[inline]
pub fn orient2(o: V2, a: V2, b: V2) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}
/// `|a|` in R² (`hypot`, no overflow).
#[inline]
pub fn norm2(a: V2) -> f64 {
    a[0].hypot(a[1])
}
/// `|a − b|` in R².
#[inline]
pub fn dist2(a: V2, b: V2) -> f64 {
    norm2(sub2(a, b))
}

/// Signed area of a closed polygon, positive counter-clockwise:
/// `½ Σ (pᵢ − p₀) × (pᵢ₊₁ − p₀)` (a fan from the first vertex, which keeps the
/// products small for a polygon far from the origin); 0 below three points.
pub fn signed_area(p: &[V2]) -> f64 {
    let n = p.len();
    if n < 3 {
        return 0.0;
    }
    let o = p[0];
    (1..n - 1).map(|i| cross2(sub2(p[i], o), sub2(p[i + 1], o))).sum::<f64>() * 0.5
}

/// Axis-aligned bounding box `(min, max)` of the finite points; `None` when there
/// are none.
pub fn bbox3<P: Borrow<V3>>(points: impl IntoIterator<Item = P>) -> Option<(V3, V3)> {
    let mut it = points.into_iter().map(|p| *p.borrow()).filter(|q| q.iter().all(|v| v.is_finite()));
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), q| ([0, 1, 2].map(|k| lo[k].min(q[k])), [0, 1, 2].map(|k| hi[k].max(q[k])))))
}

/// Axis-aligned bounding box `(min, max)` of the finite points in R²; `None` when
/// there are none.
pub fn bbox2<P: Borrow<V2>>(points: impl IntoIterator<Item = P>) -> Option<(V2, V2)> {
    let mut it = points.into_iter().map(|p| *p.borrow()).filter(|q| q[0].is_finite() && q[1].is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), q| ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_value_and_by_reference_are_one_call() {
        let (a, b) = ([1.0, 2.0, 3.0], [-2.0, 0.5, 4.0]);
        assert_eq!(dot(a, b), dot(a, b));
        assert_eq!(cross(a, b), [2.0 * 4.0 - 3.0 * 0.5, 3.0 * -2.0 - 1.0 * 4.0, 1.0 * 0.5 - 2.0 * -2.0]);
        assert_eq!(axpy(a, 2.0, b), [-3.0, 3.0, 11.0]);
        assert_eq!(dist(a, a), 0.0);
        assert_eq!(unit([f64::NAN, 0.0, 0.0]), None);
    }

    #[test]
    fn areas_and_boxes() {
        let sq = [[10.0, 10.0], [10.0, 11.0], [11.0, 11.0], [11.0, 10.0]];
        assert_eq!(signed_area(&sq), -1.0);
        assert_eq!(bbox2(sq), Some(([10.0, 10.0], [11.0, 11.0])));
        assert_eq!(bbox3([[0.0, 1.0, f64::NAN], [1.0, -1.0, 2.0], [0.5, 3.0, -1.0]]), Some(([0.5, -1.0, -1.0], [1.0, 3.0, 2.0])));
        assert_eq!(bbox3(Vec::<V3>::new()), None);
        let o = [0.0, 0.0, 1.0];
        assert!(dot(any_orthogonal(o), o).abs() < 1e-15);
        assert!((angle_between([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
