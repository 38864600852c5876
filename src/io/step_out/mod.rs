//! STEP AP214 (`AUTOMOTIVE_DESIGN`) writer: ruled B-spline patches, exact rational
//! ruled patches (circular cones and cylinders), planar polygons and faces of
//! circular cylinders and cones (`CYLINDRICAL_SURFACE`, `CONICAL_SURFACE`) as bounded
//! `ADVANCED_FACE`s of one shell-based surface model.
//!
//! Rational patches are written as the complex entity
//! `( BOUNDED_SURFACE() B_SPLINE_SURFACE(..) B_SPLINE_SURFACE_WITH_KNOTS(..) … RATIONAL_B_SPLINE_SURFACE(..) … )`,
//! their two curve edges likewise as `RATIONAL_B_SPLINE_CURVE` complex entities and
//! their end rulings as straight edges, all with exact `PCURVE`s.
//!
//! The topology (vertices, edges, loops, faces, shell) is built with
//! truck-topology and written by truck-stepio's writer; its geometry types are
//! wrapped so that every real is written with round-trip precision and every knot
//! vector exactly as given. The text truck-stepio produces is then corrected
//! entity by entity (parsed by record, never by line number):
//!
//! * a clean header: `FILE_NAME` with real author and organisation lists, an ISO 8601
//!   time stamp, and `FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'))`,
//!   which matches the `automotive_design` application protocol truck writes;
//! * `ADVANCED_FACE` with `FACE_OUTER_BOUND` instead of `FACE_SURFACE`/`FACE_BOUND`;
//! * `MANIFOLD_SURFACE_SHAPE_REPRESENTATION` instead of
//!   `ADVANCED_BREP_SHAPE_REPRESENTATION`, which may only hold solids;
//! * the length unit that was asked for instead of a fixed millimetre, and the
//!   uncertainty as a typed `LENGTH_MEASURE`;
//! * each edge of a ruled face carries its exact parameter-space curve
//!   (`SURFACE_CURVE` with `PCURVE`s, `SEAM_CURVE` where a closed patch meets
//!   itself), so a reader never has to project;
//! * one `OPEN_SHELL` per connected set of faces (an open shell is a connected face
//!   set; readers split a disconnected one and warn).
//!
//! Straight edges are `LINE`s, except those of ruled faces, which are degree-1
//! B-splines so that their parameter matches the `PCURVE`s.
//!
//! A planar face whose loops sample exact curves (`StepFace::Planar` with `arcs`,
//! CAD input) gets its circles back: each loop is read in the face's plane
//! coordinates by [`crate::arcs::recognize`], every arc becomes one edge on a
//! `CIRCLE` (its `AXIS2_PLACEMENT_3D` at the centre, the axis the plane's normal
//! for a counter-clockwise arc and its opposite for a clockwise one, the reference
//! direction towards the edge's start, so that the edge runs the positive way from
//! its start to its end vertex), a hole that is one whole circle one closed edge on
//! one vertex, and every straight run (collinear samples) one `LINE` edge. The face
//! then has the area of the curves it was sampled from.
//!
//! A face of a circular cylinder or cone (`StepFace::Circular`, CAD input converted
//! as it is) is written on its `CYLINDRICAL_SURFACE` or `CONICAL_SURFACE` (the
//! semi-angle in radians, the plane angle unit truck writes), with the face's sense
//! as `ADVANCED_FACE`'s `same_sense`. Its loops, given as points with their surface
//! parameters, are split into runs: a run at one `v` is a `CIRCLE` arc about the axis
//! (written as the planar faces write theirs, so that a cap's circle and the side's
//! are one edge), a run at one `u` or ending at the apex a `LINE`, and any other run
//! a cubic B-spline through its points (chord-length parameters, averaged knots),
//! broken where the points turn by more than 0.5 rad (29°). The seam of a full-turn
//! face is one `LINE` edge used both ways by the loop. No `PCURVE`s are written for
//! these faces; readers project edges onto analytic surfaces exactly for lines and
//! circles, and OpenCASCADE to about 1e-9 of the area for the B-splines.
//!
//! The edges of a ruled face are exact: a boundary segment `(s(λ), t(λ))` that is
//! a straight line in the parameter domain maps to `S(s(λ), t(λ))`, which is a
//! B-spline of degree k (s constant), a straight line (t constant, a ruling) or
//! of degree k + 1 with every interior knot one multiplicity higher (both vary).
//!
//! The writer is a folder of stages, each a function that takes and returns plain
//! data:
//!
//! * `ruled`, `planar` and `analytic`: one input face each, to its surface and
//!   boundary segments (`segments`), the ruled ones with their `PCURVE` ends;
//! * `exact_edges` and `conform`: passes over all faces' segments that put runs
//!   along input edges on the edges' own curves and make neighbours' edges meet;
//! * `topology`: the segments to shared vertices, edges and loops, and the truck
//!   shell; `build` runs the stages in order;
//! * `entities`: the geometry records truck-stepio writes for the shell;
//! * `rewrite` (with the lexer in `records`): the post-pass over truck-stepio's
//!   text, record by record;
//! * `text`, `geom`, `bspline`: STEP text primitives, vector helpers, and
//!   B-spline evaluation and interpolation.
mod analytic;
mod bspline;
mod build;
mod conform;
mod entities;
mod exact_edges;
mod geom;
mod planar;
mod records;
mod rewrite;
mod ruled;
mod segments;
#[cfg(test)]
mod tests;
mod text;
mod topology;

pub(crate) use bspline::{chord_length_cubic, eval_curve};
pub use ruled::clean_trim;

use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::step_in::CadEdge;
use crate::mesh::LengthUnit;
use crate::patch::RuledPatch;
use build::build_model_with;
use rewrite::{rewrite, truck_text};
use std::path::Path;
use text::{header, timestamp_seconds};

/// One face of the model to write.
#[derive(Clone, Debug, PartialEq)]
pub enum StepFace {
    /// The whole ruled patch `S(s, t)`, `s ∈ [0, 1]`, `t` over its knot range,
    /// bounded by `C_a`, `C_b` and the two end rulings.
    Ruled {
        /// the patch
        patch: RuledPatch,
        /// face name written into the STEP file
        name: String,
    },
    /// A ruled patch trimmed to a closed polygon in its `(s, t)` parameter domain.
    ///
    /// The polygon is given without repeating its first point; either orientation
    /// is accepted (it is made counter-clockwise in `(s, t)`, i.e. the face normal is
    /// `S_s × S_t`). It must be simple and lie in `[0, 1] × [t_min, t_max]`.
    RuledTrimmed {
        /// the patch
        patch: RuledPatch,
        /// outer boundary as a closed polygon in `(s, t)`
        boundary_st: Vec<[f64; 2]>,
        /// face name written into the STEP file
        name: String,
    },
    /// An exact rational ruled patch of degree `(1, degree)`:
    /// `S(s, t) = (1 − s) A(t) + s B(t)` with the NURBS curves `A` (poles `poles_a`) and
    /// `B` (poles `poles_b`) sharing the clamped knot vector `knots` (in `t`) and the
    /// weights `weights`. Written as a `RATIONAL_B_SPLINE_SURFACE` bounded by `A`, `B`
    /// (as `RATIONAL_B_SPLINE_CURVE`s) and the two end rulings; circular cones and
    /// cylinders are represented exactly this way (degree 2).
    RationalRuled {
        /// degree in `t`
        degree: usize,
        /// full clamped knot vector in `t`
        knots: Vec<f64>,
        /// positive weights, one per pole, shared by both rows
        weights: Vec<f64>,
        /// poles of `A = S(0, ·)`
        poles_a: Vec<[f64; 3]>,
        /// poles of `B = S(1, ·)`
        poles_b: Vec<[f64; 3]>,
        /// face name written into the STEP file
        name: String,
    },
    /// A closed planar polygon (first point not repeated). Its normal follows the
    /// right-hand rule of the point order.
    Planar {
        /// polygon corners
        outline: Vec<[f64; 3]>,
        /// holes: closed polygons inside the outline, in its plane (any orientation;
        /// written as inner bounds, opposite to the outline)
        holes: Vec<Vec<[f64; 3]>>,
        /// the loops sample exact curves (CAD edges): runs of points on one circle to
        /// rounding are written as that circle's arcs (`CIRCLE` edges) and collinear
        /// runs as one line each ([`crate::arcs`]); `false`: the polygons as given
        arcs: bool,
        /// face name written into the STEP file
        name: String,
    },
    /// A planar face of a given plane bounded by loops that run on curves of the input
    /// near the plane but not in it: a strip of a twisted ruled face (a sheet-metal
    /// cut wall across a bend), whose outline is the face's own edges and rulings.
    ///
    /// The loops are written as for [`StepFace::Planar`] with `arcs` (read in the
    /// plane's coordinates; where they run along an input edge, on that edge's own
    /// curve), so that the strip shares its edges with its neighbours and with the
    /// strips beside it; the edges are then up to `max_offset` off the plane (an
    /// edge tolerance a reader takes from the curves). As for `Planar`, the face's
    /// normal follows the right-hand rule of the outline's order (`normal` or its
    /// opposite).
    TolerantPlanar {
        /// a point of the plane
        origin: [f64; 3],
        /// unit normal of the plane (the face's normal)
        normal: [f64; 3],
        /// outline points (first not repeated), on the input's curves
        outline: Vec<[f64; 3]>,
        /// holes, likewise
        holes: Vec<Vec<[f64; 3]>>,
        /// the loops' largest distance from the plane (checked: at most this, with
        /// 1e-6 of the model's size for rounding)
        max_offset: f64,
        /// face name written into the STEP file
        name: String,
    },
    /// A face of a circular cylinder or cone (`CYLINDRICAL_SURFACE` / `CONICAL_SURFACE`)
    /// bounded by closed loops of points on it.
    ///
    /// Each loop is written as its exact curves where the points say which they are:
    /// a run of points at one `v` (to rounding) is a `CIRCLE` arc (a loop that is one
    /// whole circle: one closed edge on one vertex), a run at one `u` (or ending at a
    /// cone's apex) a `LINE` along a ruling, and anything else a cubic B-spline
    /// through the points, broken at sharp corners. A ruling used twice by one loop
    /// (the seam of a full-turn face) is one edge used both ways.
    Circular {
        /// the surface
        surface: crate::circular::Circular,
        /// the face's normal is the surface's natural normal S_u × S_v (pointing away
        /// from the axis): true; or its opposite (a hole's wall): false
        same_sense: bool,
        /// closed loops on the surface, outer first, first point not repeated; each
        /// runs with the face on its left seen from the side the face's normal points to
        loops: Vec<Vec<[f64; 3]>>,
        /// the loops' points as surface parameters (u, v), parallel to `loops`,
        /// continuous along each loop (u unwrapped: it may leave [0, 2π) but does not
        /// jump); a full-turn face's outer loop has its seam at u = u0 and u0 + 2π
        loops_uv: Vec<Vec<[f64; 2]>>,
        /// face name written into the STEP file
        name: String,
    },
}

impl StepFace {
    /// The name written for the face.
    pub fn name(&self) -> &str {
        match self {
            StepFace::Ruled { name, .. }
            | StepFace::RuledTrimmed { name, .. }
            | StepFace::RationalRuled { name, .. }
            | StepFace::Planar { name, .. }
            | StepFace::TolerantPlanar { name, .. }
            | StepFace::Circular { name, .. } => name,
        }
    }
}

/// The STEP file schema line written by [`step_string`] (AP214, `automotive_design`).
pub const FILE_SCHEMA: &str = "AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }";

/// Write `faces` as a STEP AP214 file at `path`, atomically.
///
/// The file label (`FILE_NAME` and product name) is the file name of `path`.
/// [`LengthUnit::Unitless`] is written as millimetre.
///
/// # Errors
/// [`Error::Geometry`] (or another typed error) when a face is malformed, see
/// [`step_string`]; [`Error::Output`] naming the file when it cannot be written.
pub fn write_step(path: &Path, faces: &[StepFace], unit: LengthUnit) -> Result<()> {
    write_step_with_edges(path, faces, &[], &[], unit)
}

/// [`write_step`] with the exact curves of the input's edges: where a loop of a
/// [`StepFace::Planar`] (with `arcs`) or [`StepFace::Circular`] face runs along one
/// of `edges` from one end to the other (its samples, either way round), that run
/// is written as the edge's own B-spline (rational where it has weights), shared by
/// the faces that meet there, instead of a curve through the samples.
///
/// `solids`, when not empty, gives each face's solid (one per face): faces share an
/// edge only within one solid, so that two parts of an assembly that touch along an
/// edge come back as two shells, each closed and consistently oriented.
///
/// # Errors
/// As [`write_step`]; [`Error::Geometry`] when `solids` is not empty and not one per
/// face.
pub fn write_step_with_edges(path: &Path, faces: &[StepFace], edges: &[CadEdge], solids: &[usize], unit: LengthUnit) -> Result<()> {
    let label = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !solids.is_empty() && solids.len() != faces.len() {
        return Err(Error::Geometry(format!("{} solids given for {} faces", solids.len(), faces.len())));
    }
    let text = step_text(faces, edges, solids, unit, &label, timestamp_seconds())?;
    write_atomic(path, text.as_bytes())
}

/// The complete STEP AP214 text (ISO 10303-21) of `faces` as one surface model.
///
/// `file_label` is written as the `FILE_NAME` name and as the product name.
/// Coordinates are written in `unit`; [`LengthUnit::Unitless`] is written as
/// millimetre (`SI_UNIT(.MILLI.,.METRE.)`), since STEP has no unitless length.
/// The time stamp is the current UTC time, or `SOURCE_DATE_EPOCH` when that is set,
/// for reproducible output.
///
/// Vertices closer than 1e-9 of the model size are merged, and an edge that
/// a neighbouring face has with the same geometry is shared between the two faces.
///
/// # Errors
/// * [`Error::Geometry`] for no faces, a malformed patch (knots not clamped or not
///   sorted, pole rows of different lengths), a degenerate or non-planar polygon, or
///   a trim polygon that is not simple or leaves the parameter domain;
/// * [`Error::NonFinite`] for NaN or infinite input.
pub fn step_string(faces: &[StepFace], unit: LengthUnit, file_label: &str) -> Result<String> {
    step_string_at(faces, unit, file_label, timestamp_seconds())
}

#[cfg_attr(not(test), allow(dead_code))]
fn step_string_at(faces: &[StepFace], unit: LengthUnit, file_label: &str, unix_seconds: i64) -> Result<String> {
    step_text(faces, &[], &[], unit, file_label, unix_seconds)
}

fn step_text(faces: &[StepFace], edges: &[CadEdge], solids: &[usize], unit: LengthUnit, file_label: &str, unix_seconds: i64) -> Result<String> {
    if faces.is_empty() {
        return Err(Error::Geometry("STEP output needs at least one face".into()));
    }
    let model = build_model_with(faces, edges, solids)?;
    let raw = truck_text(&model)?;
    let data = rewrite(&raw, &model, faces, unit, file_label)?;
    Ok(format!("ISO-10303-21;\n{}DATA;\n{data}ENDSEC;\nEND-ISO-10303-21;\n", header(file_label, unix_seconds)))
}
