//! Development (unfolding) of developable surfaces into the plane (MATH.md §7).
//!
//! A developable surface is locally isometric to a plane region. This module
//! computes that isometry for ruled developables ([`Development`]), for planar
//! faces ([`PlanarDevelopment`]) and for pieces joined along shared rulings or
//! straight edges ([`connect`]), and checks the result ([`DevelopReport`]).
//!
//! # The construction
//!
//! A ruled surface is written `X(t, x) = P(t) + (x − x₀)·r(t)`, where the
//! *directrix* `P(t) = X(t, x₀)` is the curve `x = x₀` on the surface and `r(t)` the
//! ruling direction (for type (3), MATH.md §2, `x` is the abscissa and
//! `r = (1, −u₁', u₁ − t u₁')`). Let `N(t)` be the unit normal, constant along the
//! ruling, and take the orthonormal tangent frame
//!
//! `e₁ = r/|r|`, `e₂ = N × e₁`.
//!
//! Developability (`det(P', r, r') = 0`) means `P'` and `r'` are tangent, so
//!
//! - `P' = a·e₁ + b·e₂` with `a = ⟨P', e₁⟩`, `b = ⟨P', e₂⟩` (first fundamental form),
//! - `e₁' = ω·e₂ + (normal part)` with `ω = ⟨e₁', e₂⟩ = det(N, r, r')/|r|²`
//!   (the geodesic turning rate of the ruling direction).
//!
//! An isometry maps `(e₁, e₂)` to a plane frame `(ẽ₁, ẽ₂) = ((cos φ, sin φ), (−sin φ, cos φ))`
//! turning at the same rate, so
//!
//! `φ(t) = ∫ ω dt`, `p(t) = ∫ (a·ẽ₁ + b·ẽ₂) dt`, `F(t, x) = p(t) + (x − x₀)·|r(t)|·ẽ₁(t)`.
//!
//! Differentiating, `F_x = |r| ẽ₁` and `F_t = p' + (x − x₀)(⟨r', e₁⟩ ẽ₁ + ⟨r', e₂⟩ ẽ₂)`
//! have the same lengths and angles as `X_x = r` and `X_t = P' + (x − x₀) r'`: the
//! map is an isometry. Each ruling keeps its length and its angle to the directrix,
//! and the developed directrix `p` has the directrix's arc length and, where
//! `P' ≠ 0`, signed curvature equal to its geodesic curvature
//! `κ_g = ⟨P'', N × P'⟩/|P'|³`. Using the ruling rather than the directrix tangent
//! as reference direction keeps the integrands smooth where the directrix crosses
//! the curve of regression (there `P' = 0` and the directrix has a cusp) and needs
//! no second derivatives of `P`.
//!
//! For type (3), with `w = (0, 1, t)`, `ρ = √(1 + t² + u₁²)` and `N = (−u₁, −t, 1)/ρ`:
//! `P' = −(u₀'' + x₀u₁'')·w`, `r' = −u₁''·w`, `r × w = ρN`, hence
//! `ω = −u₁''ρ/|r|²`, `a = −(u₀'' + x₀u₁'')(t u₁ − (1 + t²)u₁')/|r|`,
//! `b = −(u₀'' + x₀u₁'')ρ/|r|`: cylinders (`u₁'' ≡ 0`) do not turn.
//!
//! # Numerics
//!
//! `u₀, u₁` are piecewise polynomials, so the integrands are smooth only per knot
//! span. On every span (bisected adaptively) `ω` and then `p'` are interpolated at
//! 33 Chebyshev–Lobatto points and integrated exactly in the Chebyshev basis
//! (Clenshaw–Curtis); the span is accepted when the last Chebyshev coefficients are
//! below the tolerance, and their sum is the returned error estimate. The result is a
//! piecewise polynomial representation of `φ` and `p`, so `F` is evaluable anywhere,
//! and its exact derivatives are available for the inverse map (Newton) and for the
//! isometry check. The flat pattern is seen from the side `N` points to.
mod cheb;
mod circular;
mod connect;
mod geom2;
mod overlap;
mod planar;
mod ruled;
mod surface;
#[cfg(test)]
mod tests;

pub use circular::CircularDevelopment;
pub use connect::{connect, place_on_segment, ConnectOptions, ConnectedPattern, Join, JoinReport, PieceDevelopment, Seam, SeamReason};
pub(crate) use geom2::point_in_polygon;
pub use geom2::Rigid2;
pub use overlap::{find_overlaps, outlines_overlap, self_intersections, Overlap, OverlapKind};
pub(crate) use planar::newell;
pub use planar::PlanarDevelopment;
pub use ruled::{BendLines, DevelopOptions, Development, Region, ReportOptions};
pub use surface::{InFrame, Ruled, RulingFrame};

/// How far a development is from an isometry, measured independently of how it
/// was computed.
///
/// Lengths are compared as `|L_flat − L_3d| / L_3d`; 3D lengths use the surface's
/// exact derivatives, flat lengths the exact derivatives of the computed
/// (piecewise polynomial) map, both by adaptive Gauss–Legendre quadrature.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DevelopReport {
    /// the largest of the three relative length errors below
    pub max_length_error_rel: f64,
    /// largest relative length error of a boundary edge
    pub max_boundary_error_rel: f64,
    /// largest relative length error of a ruling segment inside the region
    pub max_ruling_error_rel: f64,
    /// largest relative length error of a short segment between random nearby points
    pub max_pair_error_rel: f64,
    /// area of the 3D region, `∫∫ |X_t × X_x| dt dx` (quadrature)
    pub area_3d: f64,
    /// area enclosed by the flat boundary, `½∮ (u dv − v du)` (quadrature)
    pub area_flat: f64,
    /// `|area_flat − area_3d| / area_3d`
    pub area_error_rel: f64,
    /// estimated error of the integrated flat positions (model units): truncation
    /// estimates of the Chebyshev integration, the turning-angle part scaled by the
    /// size of the flat region
    pub estimated_integration_error: f64,
    /// true if the flat Jacobian changes sign in the region (the curve of regression
    /// crosses it), so the development folds over itself
    pub folds: bool,
}

impl DevelopReport {
    /// Combines reports of several pieces: maxima of the errors, sums of the areas.
    pub fn combine(reports: &[DevelopReport]) -> DevelopReport {
        let mut out = DevelopReport::default();
        for r in reports {
            out.max_length_error_rel = out.max_length_error_rel.max(r.max_length_error_rel);
            out.max_boundary_error_rel = out.max_boundary_error_rel.max(r.max_boundary_error_rel);
            out.max_ruling_error_rel = out.max_ruling_error_rel.max(r.max_ruling_error_rel);
            out.max_pair_error_rel = out.max_pair_error_rel.max(r.max_pair_error_rel);
            out.area_3d += r.area_3d;
            out.area_flat += r.area_flat;
            out.estimated_integration_error += r.estimated_integration_error;
            out.folds |= r.folds;
        }
        out.area_error_rel = rel_err(out.area_flat, out.area_3d);
        out
    }
}

/// `|a − b| / |b|` (0 when both vanish).
pub(crate) fn rel_err(a: f64, b: f64) -> f64 {
    let d = (a - b).abs();
    if d == 0.0 {
        0.0
    } else {
        d / b.abs()
    }
}
