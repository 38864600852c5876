//! Small vector helpers of the estimates (and of the crate: `crate::estimate::sub`,
//! `unit`, ... are re-exported from here): plain `[f64; 3]` arithmetic, unit
//! vectors and angles, and the eigen decomposition of a symmetric 2×2 matrix.
//! Every function takes and returns plain arrays and numbers.

// ---------------------------------------------------------------------------
// small vector helpers
// ---------------------------------------------------------------------------

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
/// Unit vector along `a`, or `None` for a zero or non-finite vector.
#[inline]
pub(crate) fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let l = norm(a);
    if l > 0.0 && l.is_finite() {
        Some(scale(a, 1.0 / l))
    } else {
        None
    }
}
/// Some unit vector orthogonal to the unit vector `n`.
#[inline]
pub(crate) fn any_orthogonal(n: [f64; 3]) -> [f64; 3] {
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
/// Angle between two unit vectors, robust near 0 and π.
#[inline]
pub(crate) fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

/// Eigen decomposition of the symmetric 2×2 matrix `[[a, b], [b, c]]`:
/// `(λ_major, λ_minor, unit eigenvector of λ_major)` with `λ_major ≥ λ_minor`.
pub(super) fn sym2_eigen(a: f64, b: f64, c: f64) -> (f64, f64, [f64; 2]) {
    let m = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (m + d, m - d);
    // eigenvector of l1: (b, l1 - a) or (l1 - c, b)
    let v1 = [b, l1 - a];
    let v2 = [l1 - c, b];
    // the longer of the two, by its squared length where that decides it beyond
    // doubt (far from under- and overflow, lengths apart by more than 1e-9, where
    // the comparison of the `hypot`s, each within an ulp, cannot come out
    // otherwise): then only its own `hypot` is needed
    let (s1, s2) = (v1[0] * v1[0] + v1[1] * v1[1], v2[0] * v2[0] + v2[1] * v2[1]);
    let normal = |x: f64| (1e-290..=1e290).contains(&x);
    if normal(s1) && normal(s2) {
        if s1 > s2 * (1.0 + 1e-9) {
            let n1 = v1[0].hypot(v1[1]);
            return (l1, l2, [v1[0] / n1, v1[1] / n1]);
        }
        if s2 > s1 * (1.0 + 1e-9) {
            let n2 = v2[0].hypot(v2[1]);
            return (l1, l2, [v2[0] / n2, v2[1] / n2]);
        }
    }
    let (n1, n2) = (v1[0].hypot(v1[1]), v2[0].hypot(v2[1]));
    let v = if n1 >= n2 && n1 > 0.0 {
        [v1[0] / n1, v1[1] / n1]
    } else if n2 > 0.0 {
        [v2[0] / n2, v2[1] / n2]
    } else {
        [1.0, 0.0]
    };
    (l1, l2, v)
}
