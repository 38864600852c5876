//! # torse: developable surfaces for manufacturing
//!
//! torse represents a developable surface the way Pottmann & Wallner do
//! ("Approximation algorithms for developable surfaces", CAGD 16, 1999): as a
//! B-spline *curve of planes* `U(t) = Σ Uᵢ Nᵢᵏ(t)` (eq. 1), whose envelope is the
//! surface. Every surface built this way is developable by construction, so a fit
//! in this dual form can never produce a surface that does not unfold.
//!
//! Modules follow the data flow import → estimate → segment → fit → export/unfold:
//!
//! | module | concept | paper |
//! |---|---|---|
//! | [`bspline`] | spline spaces, local bases, blossoms, exact space conversions | – |
//! | [`dual`] | curves of planes: general NURBS, type (2), type (3); generators, regression curve | §2, §3 |
//! | [`patch`] | the exact degree-(1,k) tensor-product form and its inverse | Lemma 2, Cor. 3 |
//! | [`metric`] | plane distances d_μ and moment matrices | §4.1, Lemma 4 |
//! | [`fit`] | fits F1, F2, F3, weights, fixed planes, parameter correction | §4.2, §4.3 |
//! | [`io`] | readers and writers (OBJ, glTF, STEP, DXF, SVG) on plain data | – |
//! | [`demo`] | the built-in example behind `torse demo` | – |
#![warn(missing_docs)]

pub mod bspline;
pub mod demo;
pub mod dual;
pub mod error;
pub mod fit;
pub mod io;
pub mod mesh;
pub mod pattern;
pub mod metric;
pub mod patch;
pub mod tolerance;

pub use dual::{DevelopableNurbs, DevelopableType2, DevelopableType3};
pub use error::{Error, Result};
pub use patch::RuledPatch;
