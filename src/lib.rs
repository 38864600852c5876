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
//! | [`mod@fit`] | fits F1, F2, F3, weights, fixed planes, parameter correction | §4.2, §4.3 |
//! | [`io`] | readers and writers (OBJ, glTF, STEP, DXF, SVG) on plain data | – |
//! | [`circular`] | circular cylinders and cones: exact parameters and closed-form developments | – |
//! | [`arcs`] | exact circles and arcs in sampled CAD loops, for the writers | – |
//! | [`tessellate`] | the fitted faces as triangles to a chord tolerance (planar: constrained Delaunay; ruled: strips between rulings) | §2 |
//! | [`nest`] | pieces laid out for cutting: packed on a sheet, short labels, legend, quantities | – |
//! | [`demo`] | the built-in example behind `torse demo` | – |
//!
//! The front door is [`fit()`] and [`FittedModel::develop`], with the options the CLI
//! uses ([`PipelineOptions`]):
//!
//! ```
//! use torse::{fit, Input, LengthUnit, PipelineOptions};
//! let input = Input::from_mesh(torse::demo::duct_mesh(32, 8)?, LengthUnit::Millimetre)?;
//! let model = fit(&input, &PipelineOptions::default())?;
//! for (seg, piece) in model.report.segments.iter().zip(&model.results) {
//!     println!("{}: {} within {:e} mm", seg.name, seg.kind, seg.max_deviation);
//!     assert!(matches!(piece, torse::pipeline::run::SegmentResult::Curved(_)));
//! }
//! let pattern = model.develop()?.pattern; // the flat pattern, as development.dxf draws it
//! assert_eq!(pattern.pieces.len(), 1);
//! # Ok::<(), torse::Error>(())
//! ```
#![warn(missing_docs)]
// Numeric kernels index several arrays with one loop variable (basis rows, moment
// matrices); index loops read like the formulas they implement.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is deliberate: it is true for NaN, which must fail the same checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod arcs;
pub mod bspline;
pub mod cad;
pub mod circular;
pub mod demo;
pub mod develop;
pub mod dual;
pub mod error;
pub mod estimate;
pub mod figures;
pub mod fit;
pub mod geom;
pub mod io;
pub mod mesh;
pub mod mesh_distance;
pub mod metric;
pub mod minimize;
pub mod mra;
pub mod nest;
pub mod patch;
pub mod pattern;
pub mod pipeline;
pub mod progress;
pub mod report;
pub mod report_html;
pub mod ruled_face;
pub mod segment;
pub mod sheet;
pub mod tessellate;
pub mod tolerance;

pub use dual::{DevelopableNurbs, DevelopableType2, DevelopableType3};
pub use error::{Error, Result};
pub use mesh::{LengthUnit, Mesh};
pub use patch::RuledPatch;
pub use pipeline::import::Input;
pub use pipeline::model::{fit, FittedModel};
pub use pipeline::run::PipelineOptions;

/// The README's Rust examples, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
