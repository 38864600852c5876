//! The eigen decomposition of a symmetric 2×2 matrix (the shape operator of a
//! local fit, in its tangent frame). The vector helpers the estimates use are
//! [`crate::geom`]'s.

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
