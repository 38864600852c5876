//! Multiresolution analysis of developable surfaces (paper §4.5; MATH.md §6).
//!
//! Two constructions:
//!
//! - [`wavelet`]: a type-(3) (or type-(2)) surface is a B-spline curve in R² (R³), its
//!   dual curve; endpoint-interpolating B-spline wavelets on dyadic knots decompose it
//!   into a coarse curve and details, orthogonal in the plane metric of §4.1
//!   (`⟨U, W⟩ = ∫ Uᵀ M W dt`, eq. 6 and 10). Every level is again a type-(3) surface,
//!   so exactly developable. [`Multires::truncate_to_tolerance`] picks the coarsest
//!   level within a Euclidean tolerance.
//! - [`cone_spline`]: the part of a surface between two parallel planes is fixed by the
//!   support functions of its two contours; projecting both onto C¹ trigonometric
//!   splines ([`trig`], Corollary 9) gives a G1 chain of circular cones, exported as
//!   exact rational patches and developed exactly.
//!
//! [`filter`] holds the filter bank shared by both, [`plot`] a figure like the paper's
//! figure 9.
mod cheb;
pub mod cone_spline;
pub mod filter;
pub mod plot;
pub mod trig;
pub mod wavelet;

pub use cone_spline::{
    cone_spline_approximation, cone_spline_between_loops, contour_deviation, distance17, joint_projection, ConeKind, ConePiece, ConeSpline, DevelopOptions,
    DevelopedCone, Development, DeviationForm, FlatLayout, Frame, LevelReport, LoopFrame, RationalRuledPatch,
};
pub use filter::FilterBank;
pub use plot::figure9_svg;
pub use trig::{Arc, ConvexPolygon, Ellipse, ParametricContour, SupportFunction, TrigSpline, TrigSplineSpace};
pub use wavelet::{decompose, dyadic_level, dyadic_space, Multires, ProjectionReport, Truncation};
