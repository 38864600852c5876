//! The degree-(1,k) tensor-product B-spline patch of a developable surface
//! (Lemma 2 and Corollary 3 of the paper; MATH.md §2).
//!
//! `S(s, t) = (1 − s)·C_a(t) + s·C_b(t)`, `s ∈ [0, 1]`, where `C_a`, `C_b` are
//! B-spline curves of degree k on one common clamped knot vector.

/// A ruled tensor-product B-spline patch of degree (1, k): two B-spline curves
/// on one knot vector joined by straight lines.
///
/// In `s` the patch has degree 1 with knots `[0, 0, 1, 1]`; in `t` it has degree
/// `degree` with the full clamped knot vector `knots` (length `poles_a.len() + degree + 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct RuledPatch {
    /// degree k in t
    pub degree: usize,
    /// full clamped knot vector in t (end knots with multiplicity k + 1)
    pub knots: Vec<f64>,
    /// control points of the boundary curve at s = 0 (C_a)
    pub poles_a: Vec<[f64; 3]>,
    /// control points of the boundary curve at s = 1 (C_b)
    pub poles_b: Vec<[f64; 3]>,
}
