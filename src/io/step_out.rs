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
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::step_in::{CadCurve, CadEdge};
use crate::mesh::LengthUnit;
use crate::patch::RuledPatch;
use std::collections::{BTreeMap, HashMap};
use std::fmt::{self, Formatter, Write as _};
use std::path::Path;
use truck_modeling::{BSplineCurve, BSplineSurface, Curve, InnerSpace, KnotVec, Line, NurbsCurve, NurbsSurface, Plane, Point3, Surface, Vector3, Vector4};
use truck_stepio::out::{CompleteStepDisplay, DisplayByStep, StepCurve, StepHeaderDescriptor, StepLength, StepModel, StepSurface};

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

// ---------------------------------------------------------------------------
// header and small text helpers

fn header(file_label: &str, unix_seconds: i64) -> String {
    let version = env!("CARGO_PKG_VERSION");
    format!(
        "HEADER;\nFILE_DESCRIPTION(('torse developable surface model'),'2;1');\n\
FILE_NAME('{name}','{time}',('torse'),('torse'),'torse {version}','torse','');\n\
FILE_SCHEMA(('{FILE_SCHEMA}'));\nENDSEC;\n",
        name = step_escape(file_label),
        time = iso8601_utc(unix_seconds),
    )
}

fn timestamp_seconds() -> i64 {
    if let Some(s) = std::env::var("SOURCE_DATE_EPOCH").ok().and_then(|v| v.trim().parse::<i64>().ok()) {
        return s;
    }
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| i64::try_from(d.as_secs()).unwrap_or(0)).unwrap_or(0)
}

/// `YYYY-MM-DDTHH:MM:SSZ` for seconds since 1970-01-01 UTC (proleptic Gregorian).
fn iso8601_utc(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // civil-from-days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// A STEP string literal body: `'` doubled, `\` doubled, non-ASCII and control
/// characters as `\X2\…\X0\` (UTF-16 code units).
fn step_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut wide: Vec<u16> = Vec::new();
    let flush = |wide: &mut Vec<u16>, out: &mut String| {
        if !wide.is_empty() {
            out.push_str("\\X2\\");
            for u in wide.iter() {
                let _ = write!(out, "{u:04X}");
            }
            out.push_str("\\X0\\");
            wide.clear();
        }
    };
    for c in s.chars() {
        if c.is_ascii() && !c.is_ascii_control() {
            flush(&mut wide, &mut out);
            match c {
                '\'' => out.push_str("''"),
                '\\' => out.push_str("\\\\"),
                _ => out.push(c),
            }
        } else {
            let mut buf = [0u16; 2];
            wide.extend_from_slice(c.encode_utf16(&mut buf));
        }
    }
    flush(&mut wide, &mut out);
    out
}

/// A STEP real with round-trip precision (`1.0`, `0.1`, `1.0E-7`, `-2.5E20`).
fn real(x: f64) -> String {
    if x == 0.0 {
        return "0.0".into();
    }
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => format!("{m}E{e}"),
        Some((m, e)) => format!("{m}.0E{e}"),
        None => s,
    }
}

fn reals(xs: &[f64]) -> String {
    let v: Vec<String> = xs.iter().map(|&x| real(x)).collect();
    format!("({})", v.join(", "))
}

fn refs(ids: impl IntoIterator<Item = usize>) -> String {
    let v: Vec<String> = ids.into_iter().map(|i| format!("#{i}")).collect();
    format!("({})", v.join(", "))
}

fn ints(xs: &[usize]) -> String {
    let v: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    format!("({})", v.join(", "))
}

fn logical(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => ".T.",
        Some(false) => ".F.",
        None => ".U.",
    }
}

/// Distinct knots and multiplicities, exact comparison (no tolerance merging).
fn knots_mults(knots: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut k: Vec<f64> = Vec::new();
    let mut m: Vec<usize> = Vec::new();
    for &x in knots {
        match k.last() {
            Some(&last) if last == x => {
                if let Some(c) = m.last_mut() {
                    *c += 1;
                }
            }
            _ => {
                k.push(x);
                m.push(1);
            }
        }
    }
    (k, m)
}

fn p3(p: Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

fn pt(a: [f64; 3]) -> Point3 {
    Point3::new(a[0], a[1], a[2])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

// ---------------------------------------------------------------------------
// geometry wrappers written by truck-stepio's shell writer

/// A vertex point, written with round-trip precision.
#[derive(Clone, Copy, Debug)]
struct StepPoint([f64; 3]);

impl DisplayByStep for StepPoint {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        writeln!(f, "#{idx} = CARTESIAN_POINT('', {});", reals(&self.0))
    }
}

impl StepLength for StepPoint {
    fn step_length(&self) -> usize {
        1
    }
}

/// An edge curve (a truck-modeling curve: `Line` or `BSplineCurve`, or a circle)
/// with the index of the edge it belongs to.
#[derive(Clone, Debug)]
struct EdgeCurve {
    edge: usize,
    curve: Curve,
    /// a `CIRCLE` instead of `curve`
    circle: Option<Circle3>,
}

/// A circle in space: `centre + r (cos φ · xdir + sin φ · (axis × xdir))`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Circle3 {
    centre: [f64; 3],
    /// unit normal of the circle's plane; the curve runs counter-clockwise about it
    axis: [f64; 3],
    /// unit direction from the centre to the point at parameter 0
    xdir: [f64; 3],
    radius: f64,
}

fn fmt_bspline_curve(c: &BSplineCurve<Point3>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let poles = c.control_points();
    let (k, m) = knots_mults(c.knot_vec());
    let closed = match (poles.first(), poles.last()) {
        (Some(a), Some(b)) => a == b,
        _ => false,
    };
    writeln!(
        f,
        "#{idx} = B_SPLINE_CURVE_WITH_KNOTS('', {deg}, {pts}, .UNSPECIFIED., {closed}, .U., {mults}, {knots}, .UNSPECIFIED.);",
        deg = c.degree(),
        pts = refs(idx + 1..=idx + poles.len()),
        closed = logical(Some(closed)),
        mults = ints(&m),
        knots = reals(&k),
    )?;
    for (i, p) in poles.iter().enumerate() {
        DisplayByStep::fmt(&StepPoint(p3(*p)), idx + 1 + i, f)?;
    }
    Ok(())
}

/// A homogeneous pole `(w x, w y, w z, w)` as the point and its weight.
fn dehomogenize(v: &Vector4) -> ([f64; 3], f64) {
    ([v.x / v.w, v.y / v.w, v.z / v.w], v.w)
}

/// A homogeneous pole of the point `p` with weight `w`.
fn homogenize(p: [f64; 3], w: f64) -> Vector4 {
    Vector4::new(p[0] * w, p[1] * w, p[2] * w, w)
}

/// A rational B-spline curve as the complex entity of `B_SPLINE_CURVE_WITH_KNOTS` and
/// `RATIONAL_B_SPLINE_CURVE` (partial entities in alphabetical order, ISO 10303-21 §12.2.5).
fn fmt_nurbs_curve(c: &NurbsCurve<Vector4>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let poles: Vec<([f64; 3], f64)> = c.control_points().iter().map(dehomogenize).collect();
    let (k, m) = knots_mults(c.knot_vec());
    let closed = match (poles.first(), poles.last()) {
        (Some(a), Some(b)) => a.0 == b.0,
        _ => false,
    };
    let weights: Vec<f64> = poles.iter().map(|p| p.1).collect();
    writeln!(
        f,
        "#{idx} = ( BOUNDED_CURVE() B_SPLINE_CURVE({deg}, {pts}, .UNSPECIFIED., {closed}, .U.) \
B_SPLINE_CURVE_WITH_KNOTS({mults}, {knots}, .UNSPECIFIED.) CURVE() GEOMETRIC_REPRESENTATION_ITEM() \
RATIONAL_B_SPLINE_CURVE({w}) REPRESENTATION_ITEM('') );",
        deg = c.degree(),
        pts = refs(idx + 1..=idx + poles.len()),
        closed = logical(Some(closed)),
        mults = ints(&m),
        knots = reals(&k),
        w = reals(&weights),
    )?;
    for (i, p) in poles.iter().enumerate() {
        DisplayByStep::fmt(&StepPoint(p.0), idx + 1 + i, f)?;
    }
    Ok(())
}

impl DisplayByStep for EdgeCurve {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        if let Some(c) = &self.circle {
            writeln!(f, "#{idx} = CIRCLE('', #{}, {});", idx + 1, real(c.radius))?;
            writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
            DisplayByStep::fmt(&StepPoint(c.centre), idx + 2, f)?;
            writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&c.axis))?;
            return writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&c.xdir));
        }
        match &self.curve {
            Curve::Line(Line(a, b)) => {
                let d = *b - *a;
                let len = d.magnitude();
                if len == 0.0 {
                    return Err(fmt::Error);
                }
                let u = d / len;
                writeln!(f, "#{idx} = LINE('', #{}, #{});", idx + 1, idx + 2)?;
                DisplayByStep::fmt(&StepPoint(p3(*a)), idx + 1, f)?;
                writeln!(f, "#{} = VECTOR('', #{}, {});", idx + 2, idx + 3, real(len))?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&[u.x, u.y, u.z]))
            }
            Curve::BSplineCurve(c) => fmt_bspline_curve(c, idx, f),
            Curve::NurbsCurve(c) => fmt_nurbs_curve(c, idx, f),
            _ => Err(fmt::Error),
        }
    }
}

impl StepLength for EdgeCurve {
    fn step_length(&self) -> usize {
        if self.circle.is_some() {
            return 5;
        }
        match &self.curve {
            Curve::Line(_) => 4,
            Curve::BSplineCurve(c) => 1 + c.control_points().len(),
            Curve::NurbsCurve(c) => 1 + c.control_points().len(),
            _ => 1,
        }
    }
}

impl StepCurve for EdgeCurve {}

/// A face surface: a truck-modeling surface (`Plane`, `BSplineSurface` or
/// `NurbsSurface`), or a circular cylinder or cone with the sense of the face on it.
#[derive(Clone, Debug)]
enum FaceSurface {
    Truck(Surface),
    Circular { surface: crate::circular::Circular, same_sense: bool },
}

/// `CYLINDRICAL_SURFACE` (α = 0) or `CONICAL_SURFACE` on its `AXIS2_PLACEMENT_3D`; the
/// semi-angle in radians, the plane angle unit of the representation context.
fn fmt_circular_surface(c: &crate::circular::Circular, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    if c.is_cone() {
        writeln!(f, "#{idx} = CONICAL_SURFACE('', #{}, {}, {});", idx + 1, real(c.radius), real(c.semi_angle))?;
    } else {
        writeln!(f, "#{idx} = CYLINDRICAL_SURFACE('', #{}, {});", idx + 1, real(c.radius))?;
    }
    writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
    DisplayByStep::fmt(&StepPoint(c.origin), idx + 2, f)?;
    writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&c.axis))?;
    writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&c.xdir))
}

impl DisplayByStep for FaceSurface {
    fn fmt(&self, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
        let surface = match self {
            FaceSurface::Truck(s) => s,
            FaceSurface::Circular { surface, .. } => return fmt_circular_surface(surface, idx, f),
        };
        match surface {
            Surface::Plane(p) => {
                let n = p.normal();
                let x = p.u_axis().normalize();
                writeln!(f, "#{idx} = PLANE('', #{});", idx + 1)?;
                writeln!(f, "#{} = AXIS2_PLACEMENT_3D('', #{}, #{}, #{});", idx + 1, idx + 2, idx + 3, idx + 4)?;
                DisplayByStep::fmt(&StepPoint(p3(p.origin())), idx + 2, f)?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 3, reals(&[n.x, n.y, n.z]))?;
                writeln!(f, "#{} = DIRECTION('', {});", idx + 4, reals(&[x.x, x.y, x.z]))
            }
            Surface::BSplineSurface(s) => {
                let rows = s.control_points();
                let (uk, um) = knots_mults(s.uknot_vec());
                let (vk, vm) = knots_mults(s.vknot_vec());
                let mut next = idx + 1;
                let lists: Vec<String> = rows
                    .iter()
                    .map(|row| {
                        let r = refs(next..next + row.len());
                        next += row.len();
                        r
                    })
                    .collect();
                let v_closed = rows.iter().all(|row| row.first() == row.last());
                writeln!(
                    f,
                    "#{idx} = B_SPLINE_SURFACE_WITH_KNOTS('', {ud}, {vd}, ({lists}), .UNSPECIFIED., .F., {vc}, .U., {um}, {vm}, {uk}, {vk}, .UNSPECIFIED.);",
                    ud = s.udegree(),
                    vd = s.vdegree(),
                    lists = lists.join(", "),
                    vc = logical(Some(v_closed)),
                    um = ints(&um),
                    vm = ints(&vm),
                    uk = reals(&uk),
                    vk = reals(&vk),
                )?;
                let mut i = idx + 1;
                for row in rows {
                    for p in row {
                        DisplayByStep::fmt(&StepPoint(p3(*p)), i, f)?;
                        i += 1;
                    }
                }
                Ok(())
            }
            Surface::NurbsSurface(s) => fmt_nurbs_surface(s, idx, f),
            _ => Err(fmt::Error),
        }
    }
}

/// A rational B-spline surface as the complex entity of `B_SPLINE_SURFACE_WITH_KNOTS`
/// and `RATIONAL_B_SPLINE_SURFACE` (partial entities in alphabetical order).
fn fmt_nurbs_surface(s: &NurbsSurface<Vector4>, idx: usize, f: &mut Formatter<'_>) -> fmt::Result {
    let rows: Vec<Vec<([f64; 3], f64)>> = s.control_points().iter().map(|row| row.iter().map(dehomogenize).collect()).collect();
    let (uk, um) = knots_mults(s.uknot_vec());
    let (vk, vm) = knots_mults(s.vknot_vec());
    let mut next = idx + 1;
    let lists: Vec<String> = rows
        .iter()
        .map(|row| {
            let r = refs(next..next + row.len());
            next += row.len();
            r
        })
        .collect();
    let wlists: Vec<String> = rows.iter().map(|row| reals(&row.iter().map(|p| p.1).collect::<Vec<_>>())).collect();
    let v_closed = rows.iter().all(|row| row.first().map(|p| p.0) == row.last().map(|p| p.0));
    let (ud, vd) = s.degrees();
    writeln!(
        f,
        "#{idx} = ( BOUNDED_SURFACE() B_SPLINE_SURFACE({ud}, {vd}, ({lists}), .UNSPECIFIED., .F., {vc}, .U.) \
B_SPLINE_SURFACE_WITH_KNOTS({um}, {vm}, {uk}, {vk}, .UNSPECIFIED.) GEOMETRIC_REPRESENTATION_ITEM() \
RATIONAL_B_SPLINE_SURFACE(({w})) REPRESENTATION_ITEM('') SURFACE() );",
        lists = lists.join(", "),
        vc = logical(Some(v_closed)),
        um = ints(&um),
        vm = ints(&vm),
        uk = reals(&uk),
        vk = reals(&vk),
        w = wlists.join(", "),
    )?;
    let mut i = idx + 1;
    for row in &rows {
        for p in row {
            DisplayByStep::fmt(&StepPoint(p.0), i, f)?;
            i += 1;
        }
    }
    Ok(())
}

impl StepLength for FaceSurface {
    fn step_length(&self) -> usize {
        let surface = match self {
            FaceSurface::Truck(s) => s,
            FaceSurface::Circular { .. } => return 5,
        };
        match surface {
            Surface::Plane(_) => 5,
            Surface::BSplineSurface(s) => 1 + s.control_points().iter().map(Vec::len).sum::<usize>(),
            Surface::NurbsSurface(s) => 1 + s.control_points().iter().map(Vec::len).sum::<usize>(),
            _ => 1,
        }
    }
}

impl StepSurface for FaceSurface {
    /// `ADVANCED_FACE`'s `same_sense` (truck writes a face's orientation, always
    /// forward here, against this).
    fn same_sense(&self) -> bool {
        match self {
            FaceSurface::Truck(_) => true,
            FaceSurface::Circular { same_sense, .. } => *same_sense,
        }
    }
}

// ---------------------------------------------------------------------------
// B-spline helpers (t-direction of a patch)

/// Index `i` with `knots[i] <= t < knots[i + 1]` among the valid spans; the last
/// span for `t` at (or past) the end.
fn find_span(deg: usize, knots: &[f64], t: f64) -> usize {
    let n = knots.len() - deg - 1;
    if t >= knots[n] {
        let mut i = n - 1;
        while i > deg && knots[i] == knots[n] {
            i -= 1;
        }
        return i;
    }
    if t <= knots[deg] {
        let mut i = deg;
        while i + 1 < n && knots[i + 1] <= t {
            i += 1;
        }
        return i;
    }
    let (mut lo, mut hi) = (deg, n);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if t < knots[mid] {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// The `deg + 1` non-zero basis functions on `span` at `t` (Cox–de Boor).
fn basis(deg: usize, knots: &[f64], span: usize, t: f64) -> Vec<f64> {
    let mut n = vec![0.0; deg + 1];
    let mut left = vec![0.0; deg + 1];
    let mut right = vec![0.0; deg + 1];
    n[0] = 1.0;
    for j in 1..=deg {
        left[j] = t - knots[span + 1 - j];
        right[j] = knots[span + j] - t;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let tmp = if den == 0.0 { 0.0 } else { n[r] / den };
            n[r] = saved + right[r + 1] * tmp;
            saved = left[j - r] * tmp;
        }
        n[j] = saved;
    }
    n
}

pub(crate) fn eval_curve(deg: usize, knots: &[f64], poles: &[[f64; 3]], t: f64) -> [f64; 3] {
    let span = find_span(deg, knots, t);
    let b = basis(deg, knots, span, t);
    let mut p = [0.0; 3];
    for (j, w) in b.iter().enumerate() {
        for (k, pk) in p.iter_mut().enumerate() {
            *pk += w * poles[span - deg + j][k];
        }
    }
    p
}

fn eval_patch(patch: &RuledPatch, s: f64, t: f64) -> [f64; 3] {
    let a = eval_curve(patch.degree, &patch.knots, &patch.poles_a, t);
    let b = eval_curve(patch.degree, &patch.knots, &patch.poles_b, t);
    [0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k])
}

/// Control points of the spline of degree `deg` on `knots` that interpolates `f` at
/// the Greville abscissae; exact (to rounding) when `f` lies in that spline space.
fn interpolate(deg: usize, knots: &[f64], f: impl Fn(f64) -> [f64; 3]) -> Result<Vec<[f64; 3]>> {
    let n = knots.len() - deg - 1;
    let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut rhs = nalgebra::DMatrix::<f64>::zeros(n, 3);
    for i in 0..n {
        let xi = knots[i + 1..=i + deg].iter().sum::<f64>() / deg as f64;
        let span = find_span(deg, knots, xi);
        for (j, w) in basis(deg, knots, span, xi).into_iter().enumerate() {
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

// ---------------------------------------------------------------------------
// validation

fn check_finite(what: &str, xs: impl IntoIterator<Item = f64>) -> Result<()> {
    if xs.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(Error::NonFinite(what.into()))
    }
}

fn validate_patch(patch: &RuledPatch, name: &str) -> Result<()> {
    let k = patch.degree;
    let n = patch.poles_a.len();
    let bad = |m: String| Err(Error::Geometry(format!("ruled face '{name}': {m}")));
    if k == 0 {
        return bad("degree must be at least 1".into());
    }
    if patch.poles_b.len() != n {
        return bad(format!("C_a has {n} poles but C_b has {}", patch.poles_b.len()));
    }
    if n < k + 1 {
        return bad(format!("{n} poles are too few for degree {k}"));
    }
    if patch.knots.len() != n + k + 1 {
        return bad(format!("{} knots for {n} poles of degree {k}, expected {}", patch.knots.len(), n + k + 1));
    }
    check_finite(&format!("ruled face '{name}' knots"), patch.knots.iter().copied())?;
    check_finite(&format!("ruled face '{name}' poles"), patch.poles_a.iter().chain(&patch.poles_b).flatten().copied())?;
    if patch.knots.windows(2).any(|w| w[1] < w[0]) {
        return bad("knots are not sorted".into());
    }
    let kn = &patch.knots;
    let (lo, hi) = (kn[k], kn[n]);
    if kn[..=k].iter().any(|&x| x != lo) || kn[n..].iter().any(|&x| x != hi) {
        return bad(format!("knot vector is not clamped (end knots need multiplicity {})", k + 1));
    }
    if hi <= lo {
        return bad("knot range is empty".into());
    }
    let (_, mults) = knots_mults(&kn[k..=n]);
    if mults.len() > 2 && mults[1..mults.len() - 1].iter().any(|&m| m > k) {
        return bad(format!("an interior knot has multiplicity above the degree {k}"));
    }
    Ok(())
}

/// Signed area of a 2D polygon (positive counter-clockwise).
fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
    let on_seg = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| r[0] >= p[0].min(q[0]) && r[0] <= p[0].max(q[0]) && r[1] >= p[1].min(q[1]) && r[1] <= p[1].max(q[1]);
    let (d1, d2, d3, d4) = (orient(c, d, a), orient(c, d, b), orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && on_seg(c, d, a)) || (d2 == 0.0 && on_seg(c, d, b)) || (d3 == 0.0 && on_seg(a, b, c)) || (d4 == 0.0 && on_seg(a, b, d))
}

/// A trim polygon in `(s, t)` as [`StepFace::RuledTrimmed`] takes it: clamped into
/// the patch's domain (as the writer clamps it), with repeated points and spikes (a
/// point where the polygon runs straight back the way it came) removed. Both enclose
/// no area, so the trimmed region is unchanged; they arise where several boundary
/// samples map to one point, as at a cone apex on the boundary, where every ruling
/// meets and the samples' `t` is arbitrary; so do the middle points of a run along a
/// side of the domain (samples beyond it, clamped onto it). Returns the polygon
/// unchanged in shape otherwise (fewer than 3 points left means the trim encloses
/// nothing).
pub fn clean_trim(patch: &RuledPatch, boundary: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let k = patch.degree;
    if patch.knots.len() < 2 * k + 2 {
        return boundary.to_vec();
    }
    let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
    // clamped, and snapped onto the sides s = 0 and s = 1 within the writer's own
    // domain tolerance (an apex curve at s = 0 comes back as s ~ 1e-15)
    let snap = |s: f64| {
        if s.abs() <= 1e-9 {
            0.0
        } else if (1.0 - s).abs() <= 1e-9 {
            1.0
        } else {
            s.clamp(0.0, 1.0)
        }
    };
    let mut pts: Vec<[f64; 2]> = boundary.iter().map(|&[s, t]| [snap(s), t.clamp(lo, hi)]).collect();
    // the writer's snap of nearly constant-t segments onto exact rulings
    let n = pts.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i][1] != pts[j][1] && (pts[i][1] - pts[j][1]).abs() <= 1e-12 * (hi - lo) {
            pts[j][1] = pts[i][1];
        }
    }
    // remove repeats and spikes until none is left (each pass removes at least one
    // point or stops)
    loop {
        let n = pts.len();
        if n < 3 {
            return pts;
        }
        let mut drop = None;
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            if b == c || a == b {
                drop = Some(i);
                break;
            }
            let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
            if u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0 {
                drop = Some(i);
                break;
            }
            // a middle point of a run along a side of the domain (where clamping put
            // the points beyond it): the run, zigzag or not, encloses nothing
            let side = |k: usize, v: f64| a[k] == v && b[k] == v && c[k] == v;
            if side(0, 0.0) || side(0, 1.0) || side(1, lo) || side(1, hi) {
                drop = Some(i);
                break;
            }
        }
        match drop {
            Some(i) => {
                pts.remove(i);
            }
            None => return pts,
        }
    }
}

/// Check, clamp into the domain and orient counter-clockwise a trim polygon.
fn prepare_trim(patch: &RuledPatch, boundary: &[[f64; 2]], name: &str) -> Result<Vec<[f64; 2]>> {
    let bad = |m: String| Err(Error::Geometry(format!("trimmed face '{name}': {m}")));
    check_finite(&format!("trimmed face '{name}' boundary"), boundary.iter().flatten().copied())?;
    if boundary.len() < 3 {
        return bad(format!("boundary needs at least 3 points, got {}", boundary.len()));
    }
    let k = patch.degree;
    let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
    let (es, et) = (1e-9, 1e-9 * (hi - lo));
    let mut pts = Vec::with_capacity(boundary.len());
    for (i, &[s, t]) in boundary.iter().enumerate() {
        if s < -es || s > 1.0 + es || t < lo - et || t > hi + et {
            return bad(format!("point {i} ({s}, {t}) lies outside the domain [0, 1] x [{lo}, {hi}]"));
        }
        pts.push([s.clamp(0.0, 1.0), t.clamp(lo, hi)]);
    }
    // snap nearly constant-t segments onto exact rulings
    let n = pts.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i][1] != pts[j][1] && (pts[i][1] - pts[j][1]).abs() <= 1e-12 * (hi - lo) {
            pts[j][1] = pts[i][1];
        }
    }
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i] == pts[j] {
            return bad(format!("points {i} and {j} coincide"));
        }
    }
    for i in 0..n {
        // the boundary must not fold back on itself at a corner
        let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
        let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        if u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0 {
            return bad(format!("boundary folds back at point {i}"));
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if segments_intersect(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n]) {
                return bad(format!("boundary segments {i} and {j} intersect"));
            }
        }
    }
    let area = signed_area(&pts);
    if area.abs() <= 1e-14 * (hi - lo) {
        return bad("boundary encloses no area".into());
    }
    if area < 0.0 {
        pts.reverse();
    }
    Ok(pts)
}

// ---------------------------------------------------------------------------
// model: vertices, edges with their pcurves, faces

#[derive(Clone, Debug)]
enum EdgeGeom {
    /// straight segment from the front to the back vertex, parameter [0, 1]
    Straight,
    /// B-spline curve (front vertex at the start)
    Spline { degree: usize, knots: Vec<f64>, poles: Vec<[f64; 3]> },
    /// rational B-spline curve (front vertex at the start)
    Rational { knots: Vec<f64>, poles: Vec<[f64; 3]>, weights: Vec<f64> },
    /// circular arc from the front vertex (at parameter 0) the positive way about
    /// the circle's axis to the back vertex (the same vertex for a whole circle)
    Circle(Circle3),
}

/// A parameter-space curve of an edge on one ruled face: the line from `a` to `b`
/// in `(s, t)` over the edge curve's parameter range `range`.
#[derive(Clone, Debug)]
struct PCurve {
    face: usize,
    range: (f64, f64),
    a: [f64; 2],
    b: [f64; 2],
}

#[derive(Clone, Debug)]
struct EdgeRec {
    v: (usize, usize),
    geom: EdgeGeom,
    /// faces using the edge (in order)
    faces: Vec<usize>,
    pcurves: Vec<PCurve>,
}

#[derive(Clone, Debug)]
struct FaceRec {
    surface: FaceSurface,
    /// (edge index, traversed from front to back)
    loop_: Vec<(usize, bool)>,
    /// inner loops (holes), same form
    holes: Vec<Vec<(usize, bool)>>,
}

#[derive(Clone, Debug)]
struct Model {
    tol: f64,
    edges: Vec<EdgeRec>,
    /// candidates compared by vertex merging and edge sharing ([`Builder::probes`]);
    /// read by the growth test
    #[cfg_attr(not(test), allow(dead_code))]
    probes: usize,
    /// the shell compressed by truck-topology (the order truck-stepio writes)
    shell: truck_topology::compress::CompressedShell<StepPoint, EdgeCurve, FaceSurface>,
}

/// One boundary segment of a face before it becomes (or joins) an edge: geometry in
/// its canonical direction, from `front` to `back`.
#[derive(Clone, Debug)]
struct Segment {
    front: [f64; 3],
    back: [f64; 3],
    geom: EdgeGeom,
    /// the loop runs along the canonical direction
    forward: bool,
    /// parameter-space end points (front, back) on a ruled face
    pcurve: Option<[[f64; 2]; 2]>,
}

struct Builder {
    tol: f64,
    points: Vec<[f64; 3]>,
    edges: Vec<EdgeRec>,
    faces: Vec<FaceRec>,
    /// vertices by grid cell of size 2 tol
    grid: HashMap<[i64; 3], Vec<usize>>,
    /// edges by unordered vertex pair
    by_pair: HashMap<(usize, usize), Vec<usize>>,
    /// candidates compared so far (vertices in the neighbouring cells, edges on the
    /// same vertex pair): linear in the size of the model when the lookups are
    /// local, the operation count the growth test compares
    probes: std::cell::Cell<usize>,
    /// the solid each face belongs to (by face index): an edge is shared only
    /// within one solid, so that solids touching along an edge stay shells of their
    /// own; empty: all one
    solids: Vec<usize>,
}

impl Builder {
    fn new(tol: f64) -> Self {
        Builder {
            tol,
            points: Vec::new(),
            edges: Vec::new(),
            faces: Vec::new(),
            grid: HashMap::new(),
            by_pair: HashMap::new(),
            probes: std::cell::Cell::new(0),
            solids: Vec::new(),
        }
    }

    fn cell(&self, p: [f64; 3]) -> [i64; 3] {
        // saturating casts: far-away coordinates share cells, which is only slower
        p.map(|x| (x / (2.0 * self.tol)).floor() as i64)
    }

    /// The vertex at `p`: an existing one within the tolerance, or a new one.
    fn vertex(&mut self, p: [f64; 3]) -> usize {
        let c = self.cell(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let key = [c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_add(dz)];
                    for &i in self.grid.get(&key).into_iter().flatten() {
                        self.probes.set(self.probes.get() + 1);
                        let d = dist(self.points[i], p);
                        if d <= self.tol && best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        if let Some((_, i)) = best {
            return i;
        }
        self.points.push(p);
        let i = self.points.len() - 1;
        self.grid.entry(c).or_default().push(i);
        i
    }

    /// An existing edge of another face with the same geometry: (index, same direction).
    fn find_shared(&self, v: (usize, usize), geom: &EdgeGeom, face: usize) -> Option<(usize, bool)> {
        let same_knots = |a: &[f64], b: &[f64], rev: bool| {
            if a.len() != b.len() {
                return false;
            }
            let (a0, a1) = (a[0], a[a.len() - 1]);
            let (b0, b1) = (b[0], b[b.len() - 1]);
            (0..a.len()).all(|i| {
                let x = (a[i] - a0) / (a1 - a0);
                let j = if rev { b.len() - 1 - i } else { i };
                let y = if rev { (b1 - b[j]) / (b1 - b0) } else { (b[j] - b0) / (b1 - b0) };
                (x - y).abs() <= 1e-12
            })
        };
        let key = (v.0.min(v.1), v.0.max(v.1));
        self.by_pair.get(&key).into_iter().flatten().find_map(|&i| {
            self.probes.set(self.probes.get() + 1);
            let e = &self.edges[i];
            if e.faces.len() != 1 || self.solids.get(e.faces[0]) != self.solids.get(face) {
                return None;
            }
            // within one face only a straight seam (the ruling where a closed patch
            // meets itself) is shared
            let seam = e.faces[0] == face;
            let fwd = e.v == v;
            let rev = e.v == (v.1, v.0);
            if !fwd && !rev {
                return None;
            }
            match (&e.geom, geom) {
                (EdgeGeom::Straight, EdgeGeom::Straight) => Some((i, fwd)),
                _ if seam => None,
                (EdgeGeom::Circle(c1), EdgeGeom::Circle(c2)) if dist(c1.centre, c2.centre) <= self.tol && (c1.radius - c2.radius).abs() <= self.tol => {
                    // the same arc: the same way round from the same start, or the
                    // opposite way from the other end (a whole circle: either)
                    let same_axis = dot(c1.axis, c2.axis) > 0.0;
                    if fwd && same_axis {
                        Some((i, true))
                    } else if rev && !same_axis {
                        Some((i, false))
                    } else {
                        None
                    }
                }
                (a, b) if spline_parts(a).is_some() && spline_parts(b).is_some() => {
                    // the same B-spline (rational or not), either way round
                    let ((k1, p1, w1), (k2, p2, w2)) = (spline_parts(a)?, spline_parts(b)?);
                    if k1.len() != k2.len() || p1.len() != p2.len() || w1.is_some() != w2.is_some() {
                        return None;
                    }
                    let n = p1.len();
                    let try_dir = |r: bool| {
                        same_knots(k1, k2, r)
                            && (0..n).all(|j| {
                                let jj = if r { n - 1 - j } else { j };
                                let same_weight = match (w1, w2) {
                                    (Some(w1), Some(w2)) => (w1[j] - w2[jj]).abs() <= 1e-12 * w1[j].abs(),
                                    _ => true,
                                };
                                dist(p1[j], p2[jj]) <= self.tol && same_weight
                            })
                    };
                    if fwd && try_dir(false) {
                        Some((i, true))
                    } else if rev && try_dir(true) {
                        Some((i, false))
                    } else {
                        None
                    }
                }
                _ => None,
            }
        })
    }

    fn add_face_with_holes(&mut self, name: &str, surface: FaceSurface, segments: Vec<Segment>, holes: Vec<Vec<Segment>>) -> Result<()> {
        let loop_ = self.add_loop(name, segments)?;
        let holes = holes.into_iter().map(|h| self.add_loop(name, h)).collect::<Result<Vec<_>>>()?;
        self.faces.push(FaceRec { surface, loop_, holes });
        Ok(())
    }

    /// The edges of one closed loop of the next face (shared with earlier faces where
    /// they coincide).
    fn add_loop(&mut self, name: &str, segments: Vec<Segment>) -> Result<Vec<(usize, bool)>> {
        let face = self.faces.len();
        let mut loop_ = Vec::with_capacity(segments.len());
        for seg in segments {
            let v = (self.vertex(seg.front), self.vertex(seg.back));
            let degenerate = match &seg.geom {
                EdgeGeom::Straight => v.0 == v.1,
                EdgeGeom::Spline { poles, .. } | EdgeGeom::Rational { poles, .. } => v.0 == v.1 && poles.iter().all(|p| dist(*p, self.points[v.0]) <= self.tol),
                EdgeGeom::Circle(c) => c.radius <= self.tol,
            };
            if degenerate {
                continue;
            }
            let (index, same) = match self.find_shared(v, &seg.geom, face) {
                Some(found) => found,
                None => {
                    let key = (v.0.min(v.1), v.0.max(v.1));
                    self.by_pair.entry(key).or_default().push(self.edges.len());
                    self.edges.push(EdgeRec { v, geom: seg.geom, faces: Vec::new(), pcurves: Vec::new() });
                    (self.edges.len() - 1, true)
                }
            };
            let edge = &mut self.edges[index];
            edge.faces.push(face);
            if let Some([a, b]) = seg.pcurve {
                let range = match &edge.geom {
                    EdgeGeom::Straight | EdgeGeom::Circle(_) => (0.0, 1.0),
                    EdgeGeom::Spline { knots, .. } | EdgeGeom::Rational { knots, .. } => (knots[0], knots[knots.len() - 1]),
                };
                let (a, b) = if same { (a, b) } else { (b, a) };
                edge.pcurves.push(PCurve { face, range, a, b });
            }
            loop_.push((index, seg.forward == same));
        }
        if loop_.len() < 2 && !loop_.iter().any(|&(e, _)| self.edges[e].v.0 == self.edges[e].v.1) {
            return Err(Error::Geometry(format!("face '{name}' collapses to fewer than two edges")));
        }
        // the loop must close
        let ends = |&(e, fwd): &(usize, bool)| {
            let v = self.edges[e].v;
            if fwd {
                v
            } else {
                (v.1, v.0)
            }
        };
        for i in 0..loop_.len() {
            let (_, b) = ends(&loop_[i]);
            let (a, _) = ends(&loop_[(i + 1) % loop_.len()]);
            if a != b {
                return Err(Error::Geometry(format!("face '{name}': boundary does not close at edge {i}")));
            }
        }
        Ok(loop_)
    }
}

/// The boundary segments of a ruled face trimmed by the counter-clockwise polygon `st`.
fn ruled_segments(patch: &RuledPatch, st: &[[f64; 2]]) -> Result<Vec<Segment>> {
    let k = patch.degree;
    let kn = &patch.knots;
    let (lo, hi) = (kn[k], kn[kn.len() - k - 1]);
    let n = st.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (p, q) = (st[i], st[(i + 1) % n]);
        // a ruling (to rounding: a straight edge along a ruling sampled at several
        // points, whose t differ in the last digits; a spline over such a span has
        // coincident collocation points)
        if (p[1] - q[1]).abs() <= 1e-12 * (hi - lo) {
            // a ruling: straight, parameter [0, 1] from p to q
            out.push(Segment {
                front: eval_patch(patch, p[0], p[1]),
                back: eval_patch(patch, q[0], q[1]),
                geom: EdgeGeom::Straight,
                forward: true,
                pcurve: Some([p, q]),
            });
            continue;
        }
        // canonical direction: increasing t, parameter t
        let forward = p[1] < q[1];
        let (a, b) = if forward { (p, q) } else { (q, p) };
        let (ta, tb) = (a[1], b[1]);
        let span = (hi - lo) * 1e-12;
        let interior: Vec<f64> = kn.iter().copied().filter(|&u| u > ta + span && u < tb - span).collect();
        let (degree, knots, poles) = if a[0] == b[0] {
            let s = a[0];
            let mut knots = vec![ta; k + 1];
            knots.extend_from_slice(&interior);
            knots.extend(std::iter::repeat_n(tb, k + 1));
            let poles = if ta == lo && tb == hi {
                patch
                    .poles_a
                    .iter()
                    .zip(&patch.poles_b)
                    .map(|(pa, pb)| {
                        if s == 0.0 {
                            *pa
                        } else if s == 1.0 {
                            *pb
                        } else {
                            [0, 1, 2].map(|c| (1.0 - s) * pa[c] + s * pb[c])
                        }
                    })
                    .collect()
            } else {
                interpolate(k, &knots, |t| eval_patch(patch, s, t))?
            };
            (k, knots, poles)
        } else {
            let (k1, mults) = knots_mults(&interior);
            let mut knots = vec![ta; k + 2];
            for (x, m) in k1.iter().zip(&mults) {
                knots.extend(std::iter::repeat_n(*x, m + 1));
            }
            knots.extend(std::iter::repeat_n(tb, k + 2));
            let (sa, sb) = (a[0], b[0]);
            let s_of = |t: f64| sa + (sb - sa) * (t - ta) / (tb - ta);
            let poles = interpolate(k + 1, &knots, |t| eval_patch(patch, s_of(t), t))?;
            (k + 1, knots, poles)
        };
        out.push(Segment {
            front: eval_patch(patch, a[0], a[1]),
            back: eval_patch(patch, b[0], b[1]),
            geom: EdgeGeom::Spline { degree, knots, poles },
            forward,
            pcurve: Some([a, b]),
        });
    }
    Ok(out)
}

fn ruled_surface(patch: &RuledPatch) -> Surface {
    let rows = vec![patch.poles_a.iter().map(|p| pt(*p)).collect::<Vec<_>>(), patch.poles_b.iter().map(|p| pt(*p)).collect::<Vec<_>>()];
    // validated beforehand: clamped sorted knots, rows of equal length
    Surface::BSplineSurface(BSplineSurface::new_unchecked((KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), KnotVec::from(patch.knots.clone())), rows))
}

fn validate_weights(weights: &[f64], n: usize, name: &str) -> Result<()> {
    if weights.len() != n {
        return Err(Error::Geometry(format!("rational ruled face '{name}': {} weights for {n} poles", weights.len())));
    }
    check_finite(&format!("rational ruled face '{name}' weights"), weights.iter().copied())?;
    if weights.iter().any(|&w| w <= 0.0) {
        return Err(Error::Geometry(format!("rational ruled face '{name}': weights must be positive")));
    }
    Ok(())
}

/// The rational surface and the four boundary segments of a validated rational
/// ruled patch (`patch` holds the poles and knots, `weights` the shared weights):
/// the ruling at `t_min`, `B`, the ruling at `t_max`, `A` backwards.
fn rational_face(patch: &RuledPatch, weights: &[f64]) -> (Surface, Vec<Segment>) {
    let k = patch.degree;
    let n = patch.poles_a.len();
    let (lo, hi) = (patch.knots[k], patch.knots[n]);
    // clamped: the curve ends are the end poles
    let (a0, a1) = (patch.poles_a[0], patch.poles_a[n - 1]);
    let (b0, b1) = (patch.poles_b[0], patch.poles_b[n - 1]);
    let row = |poles: &[[f64; 3]]| poles.iter().zip(weights).map(|(p, w)| homogenize(*p, *w)).collect::<Vec<_>>();
    let surface = Surface::NurbsSurface(NurbsSurface::new(BSplineSurface::new_unchecked(
        (KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), KnotVec::from(patch.knots.clone())),
        vec![row(&patch.poles_a), row(&patch.poles_b)],
    )));
    let curve = |poles: &[[f64; 3]]| EdgeGeom::Rational { knots: patch.knots.clone(), poles: poles.to_vec(), weights: weights.to_vec() };
    let segments = vec![
        Segment { front: a0, back: b0, geom: EdgeGeom::Straight, forward: true, pcurve: Some([[0.0, lo], [1.0, lo]]) },
        Segment { front: b0, back: b1, geom: curve(&patch.poles_b), forward: true, pcurve: Some([[1.0, lo], [1.0, hi]]) },
        Segment { front: b1, back: a1, geom: EdgeGeom::Straight, forward: true, pcurve: Some([[1.0, hi], [0.0, hi]]) },
        Segment { front: a0, back: a1, geom: curve(&patch.poles_a), forward: false, pcurve: Some([[0.0, lo], [0.0, hi]]) },
    ];
    (surface, segments)
}

/// The plane and edges of a planar polygon face; with `arcs`, each loop's circles
/// and straight runs as single edges ([`crate::arcs::recognize`] in the plane's
/// coordinates).
/// `plane`: the face's plane (a point, its unit normal) and how far the loops may
/// leave it ([`StepFace::TolerantPlanar`]); `None`: the loops' own plane (Newell's
/// normal), which they must lie in to 1e-6 of the model's size.
fn planar_face(
    outline: &[[f64; 3]],
    holes: &[Vec<[f64; 3]>],
    arcs: bool,
    plane: Option<([f64; 3], [f64; 3], f64)>,
    name: &str,
    scale: f64,
    breaks: &PointSet,
) -> Result<(Surface, Vec<Segment>, Vec<Vec<Segment>>)> {
    let bad = |m: String| Err(Error::Geometry(format!("planar face '{name}': {m}")));
    check_finite(&format!("planar face '{name}' outline"), outline.iter().flatten().copied())?;
    let n = outline.len();
    if n < 3 {
        return bad(format!("outline needs at least 3 points, got {n}"));
    }
    // Newell normal
    let mut nrm = [0.0; 3];
    for i in 0..n {
        let (a, b) = (outline[i], outline[(i + 1) % n]);
        nrm[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nrm[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nrm[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    let len = norm(nrm);
    if len <= 1e-12 * scale * scale {
        return bad("outline encloses no area".into());
    }
    let mut nrm = nrm.map(|x| x / len);
    let mut origin = outline[0];
    let mut off_plane = 1e-6 * scale;
    if let Some((o, n, offset)) = plane {
        check_finite(&format!("planar face '{name}' plane"), o.iter().chain(&n).chain([&offset]).copied())?;
        let l = norm(n);
        if !(l > 0.0) {
            return bad("the plane's normal is zero".into());
        }
        // the face's normal follows the outline's order, as for `Planar`
        let n = n.map(|x| x / l * if dot(n, nrm) < 0.0 { -1.0 } else { 1.0 });
        (nrm, origin, off_plane) = (n, o, offset.abs() + 1e-6 * scale);
    }
    for (i, p) in outline.iter().enumerate() {
        let d = dot(sub(*p, origin), nrm).abs();
        if d > off_plane {
            return bad(format!("point {i} is {d} off the plane of the outline"));
        }
    }
    let first = sub(outline[1], outline[0]);
    let xdir = sub(first, nrm.map(|c| c * dot(first, nrm)));
    let xl = norm(xdir);
    if xl == 0.0 {
        return bad("points 0 and 1 coincide".into());
    }
    let x = xdir.map(|c| c / xl);
    let y = cross(nrm, x);
    let o = pt(origin);
    let plane = Plane::new(o, o + Vector3::new(x[0], x[1], x[2]), o + Vector3::new(y[0], y[1], y[2]));
    let ring = |pts: &[[f64; 3]]| -> Vec<Segment> {
        if arcs {
            return arc_ring(pts, origin, x, y, nrm, breaks);
        }
        (0..pts.len()).map(|i| Segment { front: pts[i], back: pts[(i + 1) % pts.len()], geom: EdgeGeom::Straight, forward: true, pcurve: None }).collect()
    };
    let segments = ring(outline);
    let mut hole_segs = Vec::with_capacity(holes.len());
    for (h, hole) in holes.iter().enumerate() {
        check_finite(&format!("planar face '{name}' hole {h}"), hole.iter().flatten().copied())?;
        if hole.len() < 3 {
            return bad(format!("hole {h} needs at least 3 points, got {}", hole.len()));
        }
        if let Some((i, d)) = hole.iter().map(|p| dot(sub(*p, origin), nrm).abs()).enumerate().find(|(_, d)| *d > off_plane) {
            return bad(format!("hole {h} point {i} is {d} off the plane of the outline"));
        }
        // an inner bound runs against the outline (clockwise seen from the normal)
        let mut hn = 0.0;
        for i in 0..hole.len() {
            let (a, b) = (hole[i], hole[(i + 1) % hole.len()]);
            hn += dot(cross(a, b), nrm);
        }
        let mut pts = hole.clone();
        if hn > 0.0 {
            pts.reverse();
        }
        hole_segs.push(ring(&pts));
    }
    Ok((Surface::Plane(plane), segments, hole_segs))
}

/// The edges of one closed loop of a planar face with its exact arcs: the loop read
/// in the plane's coordinates (`origin`, unit `x`, `y`, normal `nrm = x × y`), each
/// arc a circular edge, each straight run one straight edge, between points of the
/// loop.
fn arc_ring(pts: &[[f64; 3]], origin: [f64; 3], x: [f64; 3], y: [f64; 3], nrm: [f64; 3], breaks: &PointSet) -> Vec<Segment> {
    let local: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = sub(*p, origin);
            [dot(d, x), dot(d, y)]
        })
        .collect();
    let mag = pts.iter().map(|p| norm(*p)).fold(0.0, f64::max);
    let contour = crate::arcs::recognize(&local, mag);
    let segs = contour
        .spans
        .iter()
        .map(|s| {
            let (front, back) = (pts[s.from], pts[s.to]);
            let geom = match &s.arc {
                None => EdgeGeom::Straight,
                Some(a) => {
                    let centre = [0, 1, 2].map(|k| origin[k] + a.centre[0] * x[k] + a.centre[1] * y[k]);
                    let axis = if a.sweep > 0.0 { nrm } else { nrm.map(|c| -c) };
                    // towards the start, in the plane
                    let d = sub(front, centre);
                    let d = sub(d, axis.map(|c| c * dot(d, axis)));
                    let l = norm(d);
                    EdgeGeom::Circle(Circle3 { centre, axis, xdir: d.map(|c| c / l), radius: a.radius })
                }
            };
            Segment { front, back, geom, forward: true, pcurve: None }
        })
        .collect::<Vec<_>>();
    smooth_runs_as_splines(segs, &contour, pts.len(), breaks)
}

/// A planar loop's smooth runs ([`crate::arcs::smooth_runs`]) as one cubic B-spline
/// edge each, through their points ([`chord_length_cubic`]): the curve itself to the
/// sampler's interpolation error instead of its chords' sagitta. The pipeline
/// densifies a CAD face's runs on the same cubic where their chords' sagitta is not
/// negligible (`densify_smooth_runs`), so that the polygon the development, the DXF
/// and the report's area use is this curve to 1e-9 of its size or 1/256 of the
/// sagitta. Lines and arcs stay as they are.
fn smooth_runs_as_splines(segs: Vec<Segment>, contour: &crate::arcs::Contour, points: usize, breaks: &PointSet) -> Vec<Segment> {
    let runs = crate::arcs::smooth_runs(contour, points);
    if runs.is_empty() || segs.len() != contour.spans.len() {
        return segs;
    }
    let mut run_of = vec![usize::MAX; segs.len()];
    for (r, run) in runs.iter().enumerate() {
        for &i in run {
            run_of[i] = r;
        }
    }
    // from the start of a run (or anywhere, when every span is in one)
    let n = segs.len();
    let start = (0..n).find(|&i| run_of[i] != run_of[(i + n - 1) % n]).unwrap_or(0);
    let mut out = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        let i = (start + k) % n;
        if run_of[i] == usize::MAX {
            out.push(segs[i].clone());
            k += 1;
            continue;
        }
        let run: Vec<Segment> = runs[run_of[i]].iter().map(|&j| segs[j].clone()).collect();
        k += run.len();
        // split where a neighbour's edge ends on the run (a vertex of the model), so
        // that each part is the neighbour's cubic through the same samples
        let mut part: Vec<Segment> = Vec::new();
        for seg in run {
            if !part.is_empty() && breaks.contains(seg.front) {
                out.extend(spline_run(&std::mem::take(&mut part)));
            }
            part.push(seg);
        }
        out.extend(spline_run(&part));
    }
    out
}

/// A run of consecutive straight chords as one cubic spline edge through their
/// points when there are at least 3, else the chords as they are.
fn spline_run(run: &[Segment]) -> Vec<Segment> {
    if run.len() < 2 || run.iter().any(|s| !matches!(s.geom, EdgeGeom::Straight)) {
        return run.to_vec();
    }
    let mut pts: Vec<[f64; 3]> = run.iter().map(|s| s.front).collect();
    pts.push(run[run.len() - 1].back);
    match chord_length_spline(&pts, 3.min(pts.len() - 1)) {
        Some((knots, poles, _)) => {
            let degree = 3.min(pts.len() - 1);
            vec![Segment { front: pts[0], back: pts[pts.len() - 1], geom: EdgeGeom::Spline { degree, knots, poles }, forward: true, pcurve: None }]
        }
        None => run.to_vec(),
    }
}

/// Points of a model for exact lookups within a tolerance (a grid of cells of twice
/// the tolerance).
pub(crate) struct PointSet {
    tol: f64,
    cells: HashMap<[i64; 3], Vec<[f64; 3]>>,
}

impl PointSet {
    fn new(tol: f64) -> Self {
        PointSet { tol, cells: HashMap::new() }
    }
    fn key(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|x| (x / (2.0 * self.tol)).floor() as i64)
    }
    fn insert(&mut self, p: [f64; 3]) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(p);
    }
    fn contains(&self, p: [f64; 3]) -> bool {
        if self.cells.is_empty() {
            return false;
        }
        let k = self.key(p);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let c = [k[0].saturating_add(dx), k[1].saturating_add(dy), k[2].saturating_add(dz)];
                    if self.cells.get(&c).is_some_and(|v| v.iter().any(|q| dist(*q, p) <= self.tol)) {
                        return true;
                    }
                }
            }
        }
        false
    }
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
fn chord_length_spline(pts: &[[f64; 3]], deg: usize) -> Option<ChordSpline> {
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

// ---------------------------------------------------------------------------
// circular cylinders and cones

/// How a loop of a circular face runs from one point to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StepKind {
    /// along a circle (`v` constant)
    Circle,
    /// along a ruling (`u` constant, or from or to a cone's apex)
    Ruling,
    /// anything else
    Free,
}

/// Largest turn between consecutive chords of a free run before it is broken into two
/// edges (radians): far above the turn of dense samples of a smooth curve (a few
/// degrees), far below a corner where two CAD edges meet at an angle.
const CORNER_TURN: f64 = 0.5;

/// Checks a [`StepFace::Circular`]'s surface and loops (all errors name the face).
fn validate_circular(c: &crate::circular::Circular, loops: &[Vec<[f64; 3]>], loops_uv: &[Vec<[f64; 2]>], name: &str, scale: f64) -> Result<()> {
    let bad = |m: String| Err(Error::Geometry(format!("circular face '{name}': {m}")));
    let nums = c.origin.iter().chain(&c.axis).chain(&c.xdir).chain([&c.radius, &c.semi_angle]);
    if !nums.copied().all(f64::is_finite) {
        return bad("the surface has a non-finite number".into());
    }
    if (norm(c.axis) - 1.0).abs() > 1e-9 || (norm(c.xdir) - 1.0).abs() > 1e-9 {
        return bad("axis and reference direction must be unit vectors".into());
    }
    if dot(c.axis, c.xdir).abs() > 1e-9 {
        return bad("the reference direction is not perpendicular to the axis".into());
    }
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&c.semi_angle) {
        return bad(format!("semi-angle {} is outside [0, π/2)", c.semi_angle));
    }
    if c.is_cone() && c.radius < 0.0 {
        return bad(format!("cone radius {} is negative", c.radius));
    }
    if !c.is_cone() && c.radius <= 0.0 {
        return bad(format!("cylinder radius {} is not positive", c.radius));
    }
    if loops.is_empty() {
        return bad("no loops".into());
    }
    if loops_uv.len() != loops.len() {
        return bad(format!("{} loops but {} parameter loops", loops.len(), loops_uv.len()));
    }
    for (l, (pts, uv)) in loops.iter().zip(loops_uv).enumerate() {
        if pts.len() != uv.len() {
            return bad(format!("loop {l} has {} points but {} parameters", pts.len(), uv.len()));
        }
        if pts.len() < 2 {
            return bad(format!("loop {l} needs at least 2 points, got {}", pts.len()));
        }
        if !pts.iter().flatten().chain(uv.iter().flatten()).copied().all(f64::is_finite) {
            return bad(format!("loop {l} has a non-finite point or parameter"));
        }
        // the parameters must be the points' (to the 1e-6 of the model size a sampled
        // CAD boundary is good to), or the edges would not lie on the surface written
        if let Some((i, d)) = pts.iter().zip(uv).map(|(p, q)| dist(*p, c.point(q[0], q[1]))).enumerate().find(|(_, d)| !(*d <= 1e-6 * scale)) {
            return bad(format!("loop {l} point {i} is {d} from the surface point of its parameters"));
        }
    }
    Ok(())
}

/// The boundary segments of a validated [`StepFace::Circular`]: the outer loop and the
/// inner ones, each split into circle, ruling and free runs ([`circular_ring`]).
fn circular_face(
    c: &crate::circular::Circular,
    loops: &[Vec<[f64; 3]>],
    loops_uv: &[Vec<[f64; 2]>],
    name: &str,
    tol: f64,
    forced: &PointSet,
) -> Result<(Vec<Segment>, Vec<Vec<Segment>>)> {
    let mut rings = loops
        .iter()
        .zip(loops_uv)
        .enumerate()
        .map(|(l, (pts, uv))| circular_ring(c, pts, uv, tol, forced).map_err(|m| Error::Geometry(format!("circular face '{name}' loop {l}: {m}"))))
        .collect::<Result<Vec<_>>>()?;
    let outer = rings.remove(0);
    Ok((outer, rings))
}

/// The edges of one closed loop on a circular surface, between points of the loop:
/// maximal runs of steps along one circle (a `CIRCLE` arc, or one closed circle), along
/// one ruling (a straight edge) or neither (a B-spline through the points, broken at
/// corners and at the points of `forced`). `tol` is the model's vertex tolerance.
fn circular_ring(c: &crate::circular::Circular, pts: &[[f64; 3]], uv: &[[f64; 2]], tol: f64, forced: &PointSet) -> std::result::Result<Vec<Segment>, String> {
    use std::f64::consts::TAU;
    // distinct consecutive points (a sample repeated, or the first point repeated at
    // the end)
    let mut keep: Vec<usize> = Vec::with_capacity(pts.len());
    for i in 0..pts.len() {
        if keep.last().is_none_or(|&j| dist(pts[j], pts[i]) > tol) {
            keep.push(i);
        }
    }
    while keep.len() > 1 && dist(pts[keep[keep.len() - 1]], pts[keep[0]]) <= tol {
        keep.pop();
    }
    let p: Vec<[f64; 3]> = keep.iter().map(|&i| pts[i]).collect();
    let q: Vec<[f64; 2]> = keep.iter().map(|&i| uv[i]).collect();
    let n = p.len();
    if n < 2 {
        return Err("fewer than 2 distinct points".into());
    }
    let apex = |i: usize| c.is_cone() && c.radius_at(q[i][1]).abs() <= tol;
    // v to rounding: 1e-9 of the face's size; u to rounding: 1e-9 rad
    let v_lo = q.iter().map(|x| x[1]).fold(f64::INFINITY, f64::min);
    let v_hi = q.iter().map(|x| x[1]).fold(f64::NEG_INFINITY, f64::max);
    let size = (v_hi - v_lo).max(c.radius_at(v_lo).abs()).max(c.radius_at(v_hi).abs());
    let (tol_v, tol_u) = (1e-9 * size, 1e-9);
    let du = |i: usize| crate::circular::wrap_pi(q[(i + 1) % n][0] - q[i][0]);
    let dv = |i: usize| q[(i + 1) % n][1] - q[i][1];
    let mut kind: Vec<StepKind> = (0..n)
        .map(|i| {
            let j = (i + 1) % n;
            if apex(i) || apex(j) {
                StepKind::Ruling
            } else if dv(i).abs() <= tol_v && du(i).abs() > tol_u {
                StepKind::Circle
            } else if du(i).abs() <= tol_u {
                StepKind::Ruling
            } else {
                StepKind::Free
            }
        })
        .collect();
    // the turn between the chords into and out of point i
    let turn = |i: usize| {
        let (a, b, d) = (p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
        let (x, y) = (sub(b, a), sub(d, b));
        let cos = dot(x, y) / (norm(x) * norm(y));
        cos.clamp(-1.0, 1.0).acos()
    };
    // a lone circle or ruling step inside a smooth free run is where the curve turns
    // in u or v (a sample on either side of an extremum at the same height), not an
    // edge of its own
    if n >= 3 {
        for i in 0..n {
            let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
            if kind[i] != StepKind::Free
                && !apex(i)
                && !apex(next)
                && kind[prev] == StepKind::Free
                && kind[next] == StepKind::Free
                && turn(i) < CORNER_TURN
                && turn(next) < CORNER_TURN
            {
                kind[i] = StepKind::Free;
            }
        }
    }
    // run boundaries: where the kind changes, a circle changes height or direction, a
    // ruling passes the apex, or a free run turns sharply
    let breaks: Vec<usize> = (0..n)
        .filter(|&i| {
            let prev = (i + n - 1) % n;
            if n == 2 {
                return true;
            }
            match (kind[prev], kind[i]) {
                (a, b) if a != b => true,
                (StepKind::Circle, _) => du(prev).signum() != du(i).signum(),
                (StepKind::Ruling, _) => apex(i) || dv(prev).signum() != dv(i).signum(),
                (StepKind::Free, _) => turn(i) >= CORNER_TURN || forced.contains(p[i]),
            }
        })
        .collect();
    let mut starts = breaks;
    if starts.is_empty() {
        match kind[0] {
            StepKind::Circle => {
                // one whole circle from point 0
                let sweep: f64 = (0..n).map(du).sum();
                if (sweep.abs() - TAU).abs() > 1e-6 {
                    return Err(format!("a closed circle loop turns by {sweep} rad, not a full turn"));
                }
                return Ok(vec![circle_segment(c, p[0], p[0], q[0][1], sweep)]);
            }
            StepKind::Ruling => return Err("the loop runs along one ruling and encloses nothing".into()),
            StepKind::Free => starts = vec![0],
        }
    }
    if starts.len() == 1 && kind[starts[0]] == StepKind::Free {
        // a closed smooth curve (or one corner): two edges, never a closed spline
        starts.push((starts[0] + n / 2) % n);
        starts.sort_unstable();
    }
    let mut out = Vec::with_capacity(starts.len());
    for (k, &a) in starts.iter().enumerate() {
        let b = starts[(k + 1) % starts.len()];
        let len = if b > a { b - a } else { b + n - a };
        let idx: Vec<usize> = (0..=len).map(|j| (a + j) % n).collect();
        let (front, back) = (p[a], p[b]);
        match kind[a] {
            StepKind::Circle => {
                let sweep: f64 = idx[..len].iter().map(|&i| du(i)).sum();
                if sweep.abs() > TAU + 1e-6 {
                    return Err(format!("an arc turns by {sweep} rad, more than a full turn"));
                }
                // a height of the run, the same for every point to rounding
                out.push(circle_segment(c, front, back, q[a][1], sweep));
            }
            StepKind::Ruling => out.push(Segment { front, back, geom: EdgeGeom::Straight, forward: true, pcurve: None }),
            StepKind::Free => {
                let run: Vec<[f64; 3]> = idx.iter().map(|&i| p[i]).collect();
                let geom = if run.len() == 2 { EdgeGeom::Straight } else { spline_through(c, &run, tol)? };
                out.push(Segment { front, back, geom, forward: true, pcurve: None });
            }
        }
    }
    Ok(out)
}

/// The arc of the circle at height `v` of `c` from `front` turning by `sweep` about the
/// axis (positive: counter-clockwise about `z`) to `back`, written as [`arc_ring`]
/// writes a planar face's arcs, so that the two are one edge where they meet.
fn circle_segment(c: &crate::circular::Circular, front: [f64; 3], back: [f64; 3], v: f64, sweep: f64) -> Segment {
    let centre = c.axis_point(v);
    let axis = if sweep > 0.0 { c.axis } else { c.axis.map(|a| -a) };
    let d = sub(front, centre);
    let d = sub(d, axis.map(|a| a * dot(d, axis)));
    let l = norm(d);
    let xdir = if l > 0.0 { d.map(|a| a / l) } else { c.xdir };
    Segment { front, back, geom: EdgeGeom::Circle(Circle3 { centre, axis, xdir, radius: c.radius_at(v) }), forward: true, pcurve: None }
}

/// A B-spline through `run` (at least 3 points on `c`): cubic (quadratic for 3 points)
/// interpolation at chord-length parameters with averaged knots (Piegl & Tiller,
/// eq. 9.8), or the polyline (degree 1) when the cubic strays from the surface more
/// than the chords do between the samples.
fn spline_through(c: &crate::circular::Circular, run: &[[f64; 3]], tol: f64) -> std::result::Result<EdgeGeom, String> {
    let m = run.len();
    let mut t = vec![0.0; m];
    for j in 1..m {
        t[j] = t[j - 1] + dist(run[j - 1], run[j]);
    }
    let total = t[m - 1];
    if !(total > 0.0) {
        return Err("a free run has zero length".into());
    }
    t.iter_mut().for_each(|x| *x /= total);
    t[m - 1] = 1.0;
    let deg = 3.min(m - 1);
    let mut knots = vec![0.0; deg + 1];
    for j in 1..m - deg {
        knots.push(t[j..j + deg].iter().sum::<f64>() / deg as f64);
    }
    knots.extend(std::iter::repeat_n(1.0, deg + 1));
    let poles = interpolate_at(deg, &knots, &t, run).ok_or("singular spline interpolation")?;
    // deviation from the surface halfway between samples, the cubic's and the chords'
    let mut dev_spline: f64 = 0.0;
    let mut dev_chord: f64 = 0.0;
    for j in 0..m - 1 {
        let mid = eval_curve(deg, &knots, &poles, 0.5 * (t[j] + t[j + 1]));
        dev_spline = dev_spline.max(c.distance(&mid).abs());
        let chord = [0, 1, 2].map(|k| 0.5 * (run[j][k] + run[j + 1][k]));
        dev_chord = dev_chord.max(c.distance(&chord).abs());
    }
    if dev_spline > dev_chord.max(tol) {
        let mut knots = vec![0.0, 0.0];
        knots.extend_from_slice(&t[1..m - 1]);
        knots.extend([1.0, 1.0]);
        return Ok(EdgeGeom::Spline { degree: 1, knots, poles: run.to_vec() });
    }
    Ok(EdgeGeom::Spline { degree: deg, knots, poles })
}

/// Poles of the B-spline of degree `deg` on `knots` through `pts[j]` at `t[j]`, by
/// Gaussian elimination without pivoting on the banded collocation matrix (totally
/// positive for parameters interlaced with the knots, as the averaged knots are, so
/// elimination without pivoting is stable; de Boor). `None` when a pivot vanishes.
fn interpolate_at(deg: usize, knots: &[f64], t: &[f64], pts: &[[f64; 3]]) -> Option<Vec<[f64; 3]>> {
    let m = pts.len();
    // row i holds columns i − w ..= i + w at offsets 0 ..= 2w
    let w = deg;
    let width = 2 * w + 1;
    let mut a = vec![0.0; m * width];
    let mut rhs: Vec<[f64; 3]> = pts.to_vec();
    for i in 0..m {
        let span = find_span(deg, knots, t[i]);
        for (j, b) in basis(deg, knots, span, t[i]).into_iter().enumerate() {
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

fn model_scale(faces: &[StepFace]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |p: &[f64; 3]| {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    for f in faces {
        match f {
            StepFace::Ruled { patch, .. } | StepFace::RuledTrimmed { patch, .. } => patch.poles_a.iter().chain(&patch.poles_b).for_each(&mut add),
            StepFace::RationalRuled { poles_a, poles_b, .. } => poles_a.iter().chain(poles_b).for_each(&mut add),
            StepFace::Planar { outline, .. } | StepFace::TolerantPlanar { outline, .. } => outline.iter().for_each(&mut add),
            StepFace::Circular { loops, .. } => loops.iter().flatten().for_each(&mut add),
        }
    }
    let d = norm(sub(hi, lo));
    if d.is_finite() && d > 0.0 {
        d
    } else {
        1.0
    }
}

/// One face's surface and boundary segments, before the edges are made.
struct PendingFace {
    name: String,
    surface: FaceSurface,
    outer: Vec<Segment>,
    holes: Vec<Vec<Segment>>,
    /// the face's loops sample exact CAD edges (their edges are made to conform to
    /// their neighbours', [`conform_edges`])
    exact: bool,
}

/// Gives a planar face's smooth-run edges (cubics through the samples of a curved
/// CAD edge, [`smooth_runs_as_splines`]) the geometry of a ruled face's side curve
/// when they run along it: same end vertices (either way round) and the cubic within
/// `1e-7` of the model's size of the side curve at its quarter points. The edge is
/// then one `EDGE_CURVE` of both faces (an extruded profile's caps and its wall), on
/// the exact curve (the ruled face's iso-curve) rather than an interpolant.
fn share_ruled_side_curves(faces: &mut [PendingFace], tol: f64, scale: f64) {
    // the ruled faces' side curves: spline segments that carry pcurves
    let sides: Vec<(usize, [f64; 3], [f64; 3], EdgeGeom)> = faces
        .iter()
        .enumerate()
        .flat_map(|(fi, f)| f.outer.iter().chain(f.holes.iter().flatten()).map(move |s| (fi, s)))
        .filter(|(_, s)| s.pcurve.is_some() && matches!(s.geom, EdgeGeom::Spline { .. }))
        .map(|(fi, s)| (fi, s.front, s.back, s.geom.clone()))
        .collect();
    if sides.is_empty() {
        return;
    }
    let near = 1e-7 * scale;
    let sampled = |g: &EdgeGeom, n: usize| -> Vec<[f64; 3]> {
        let EdgeGeom::Spline { degree, knots, poles } = g else { return Vec::new() };
        let (a, b) = (knots[0], knots[knots.len() - 1]);
        (0..=n).map(|i| eval_curve(*degree, knots, poles, a + (b - a) * i as f64 / n as f64)).collect()
    };
    // distance from p to a spline: the nearest of 512 samples, refined by golden sections
    let to_curve = |p: [f64; 3], g: &EdgeGeom| -> f64 {
        let EdgeGeom::Spline { degree, knots, poles } = g else { return f64::INFINITY };
        let (a, b) = (knots[0], knots[knots.len() - 1]);
        let at = |u: f64| dist(p, eval_curve(*degree, knots, poles, u.clamp(a, b)));
        crate::minimize::sampled_min(&at, a, b, 512).1
    };
    let newell = |pts: &[[f64; 3]]| {
        let mut n = [0.0; 3];
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            n = [n[0] + (a[1] - b[1]) * (a[2] + b[2]), n[1] + (a[2] - b[2]) * (a[0] + b[0]), n[2] + (a[0] - b[0]) * (a[1] + b[1])];
        }
        n
    };
    for (fi, f) in faces.iter_mut().enumerate() {
        if !f.exact {
            continue;
        }
        // a loop that is one smooth closed curve (written as two cubics) along a
        // ruled face's closed side curve: that one closed edge, on its seam vertex
        for lp in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            if lp.len() != 2 || !lp.iter().all(|s| matches!(s.geom, EdgeGeom::Spline { degree: 3, .. }) && s.pcurve.is_none()) {
                continue;
            }
            let mine: Vec<[f64; 3]> = lp
                .iter()
                .flat_map(|s| {
                    let mut p = sampled(&s.geom, 128);
                    if !s.forward {
                        p.reverse();
                    }
                    p.pop();
                    p
                })
                .collect();
            for (sf, front, back, geom) in &sides {
                if *sf == fi || dist(*front, *back) > tol {
                    continue;
                }
                let theirs = sampled(geom, 256);
                let on = mine.iter().step_by(16).all(|&p| to_curve(p, geom) <= near)
                    && theirs.iter().step_by(16).all(|&p| lp.iter().map(|s| to_curve(p, &s.geom)).fold(f64::INFINITY, f64::min) <= near);
                if on {
                    let forward = dot(newell(&mine), newell(&theirs)) > 0.0;
                    *lp = vec![Segment { front: *front, back: *back, geom: geom.clone(), forward, pcurve: None }];
                    break;
                }
            }
        }
        for seg in f.outer.iter_mut().chain(f.holes.iter_mut().flatten()) {
            // a cubic through samples, or the input's own curve ([`use_exact_edges`])
            if !matches!(seg.geom, EdgeGeom::Spline { .. } | EdgeGeom::Rational { .. }) || seg.pcurve.is_some() {
                continue;
            }
            let probe = seg.clone();
            let mine = |u: f64| segment_point(&probe, u);
            for (sf, front, back, geom) in &sides {
                if *sf == fi {
                    continue;
                }
                let same = dist(*front, seg.front) <= tol && dist(*back, seg.back) <= tol;
                let reversed = dist(*front, seg.back) <= tol && dist(*back, seg.front) <= tol;
                if !(same || reversed) {
                    continue;
                }
                let along = [0.25, 0.5, 0.75].iter().all(|&u| to_curve(mine(u), geom) <= near);
                if along {
                    let forward = seg.forward == same;
                    *seg = Segment { front: *front, back: *back, geom: geom.clone(), forward, pcurve: None };
                    break;
                }
            }
        }
    }
}

/// A B-spline edge's knots, poles and weights (none for a polynomial one).
type SplineParts<'a> = (&'a [f64], &'a [[f64; 3]], Option<&'a [f64]>);

fn spline_parts(g: &EdgeGeom) -> Option<SplineParts<'_>> {
    match g {
        EdgeGeom::Spline { knots, poles, .. } => Some((knots, poles, None)),
        EdgeGeom::Rational { knots, poles, weights } => Some((knots, poles, Some(weights))),
        EdgeGeom::Straight | EdgeGeom::Circle(_) => None,
    }
}

/// How close (relative to the model's size) a loop's point must be to an exact
/// input edge's end to start or end that edge's run ([`use_exact_edges`]): a
/// cylinder or cone face's loops are written on its surface, and a CAD system's
/// edges lie within its modelling tolerance of the surface (Rhino: 3.8e-4 mm on a
/// 314 mm part, 1.2e-6 of it), so the run's ends are moved back to the edge's.
const EXACT_EDGE_END_REL: f64 = 1e-5;

/// How close (relative to the edge's length) the points and segment middles of a
/// loop's run must lie to an exact input edge's samples for the run to be that
/// edge: the samples' chords are within about 5e-4 of their curve's radius of it,
/// and a different edge between the same vertices (the other half of a circle) is
/// a large share of its length away.
const EXACT_EDGE_MATCH_REL: f64 = 5e-3;

/// An input edge's curve as an edge geometry from its start, or run the other way;
/// `None` for a malformed curve.
fn exact_geom(e: &CadEdge, reversed: bool) -> Option<EdgeGeom> {
    let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) else { return None };
    match &e.curve {
        CadCurve::Circle { centre, axis, radius } => {
            let (front, axis) = if reversed { (z, axis.map(|c| -c)) } else { (a, *axis) };
            let xdir = radial(*centre, axis, front)?;
            Some(EdgeGeom::Circle(Circle3 { centre: *centre, axis, xdir, radius: *radius }))
        }
        CadCurve::BSpline { degree, knots, poles, weights } => {
            if knots.len() != poles.len() + degree + 1 || weights.as_ref().is_some_and(|w| w.len() != poles.len()) {
                return None;
            }
            let (k0, k1) = (knots[0], knots[knots.len() - 1]);
            let knots: Vec<f64> = if reversed { knots.iter().rev().map(|&k| k0 + k1 - k).collect() } else { knots.clone() };
            let mut poles = poles.clone();
            let mut weights = weights.clone();
            if reversed {
                poles.reverse();
                if let Some(w) = weights.as_mut() {
                    w.reverse();
                }
            }
            Some(match weights {
                Some(w) if w.iter().any(|&x| (x - w[0]).abs() > 1e-15 * w[0].abs()) => EdgeGeom::Rational { knots, poles, weights: w },
                _ => EdgeGeom::Spline { degree: *degree, knots, poles },
            })
        }
    }
}

/// The point of a segment at the share `f` of its parameter range.
fn segment_point(seg: &Segment, f: f64) -> [f64; 3] {
    match &seg.geom {
        EdgeGeom::Straight => [0, 1, 2].map(|k| seg.front[k] + f * (seg.back[k] - seg.front[k])),
        EdgeGeom::Spline { degree, knots, poles } => {
            let (a, b) = (knots[0], knots[knots.len() - 1]);
            eval_curve(*degree, knots, poles, a + f * (b - a))
        }
        EdgeGeom::Rational { knots, poles, weights } => {
            let degree = knots.len() - poles.len() - 1;
            let (a, b) = (knots[0], knots[knots.len() - 1]);
            let t = a + f * (b - a);
            let pw: Vec<[f64; 3]> = poles.iter().zip(weights).map(|(p, w)| p.map(|c| c * w)).collect();
            let ws: Vec<[f64; 3]> = weights.iter().map(|&w| [w, 0.0, 0.0]).collect();
            let (num, den) = (eval_curve(degree, knots, &pw, t), eval_curve(degree, knots, &ws, t)[0]);
            num.map(|c| c / den)
        }
        EdgeGeom::Circle(c) => {
            let y = cross(c.axis, c.xdir);
            let d = sub(seg.back, c.centre);
            let mut sweep = dot(d, y).atan2(dot(d, c.xdir));
            if sweep <= 1e-12 {
                sweep += std::f64::consts::TAU;
            }
            let a = f * sweep;
            [0, 1, 2].map(|k| c.centre[k] + c.radius * (a.cos() * c.xdir[k] + a.sin() * y[k]))
        }
    }
}

/// Distance from `p` to the polyline `pts`.
fn polyline_distance(p: [f64; 3], pts: &[[f64; 3]]) -> f64 {
    if pts.len() == 1 {
        return dist(p, pts[0]);
    }
    pts.windows(2)
        .map(|w| {
            let d = sub(w[1], w[0]);
            let l2 = dot(d, d);
            let t = if l2 > 0.0 { (dot(sub(p, w[0]), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
            dist(p, [0, 1, 2].map(|k| w[0][k] + t * d[k]))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The share along the polyline `pts` of its point nearest to `p`.
fn polyline_share(p: [f64; 3], pts: &[[f64; 3]]) -> f64 {
    let n = pts.len();
    let k = (0..n).min_by(|&i, &j| dist(pts[i], p).total_cmp(&dist(pts[j], p))).unwrap_or(0);
    k as f64 / (n.max(2) - 1) as f64
}

/// Writes the loops of exact faces (planar faces from CAD loops, cylinder and cone
/// faces) along the input's own curves where they run along an input edge
/// ([`write_step_with_edges`]): a run of a loop's segments from one end of the edge
/// to the other, each of its inner vertices and segment middles within
/// [`EXACT_EDGE_MATCH_REL`] of the edge's samples, becomes one segment on the edge's
/// curve. Both faces along the edge get the same curve, so the builder shares it.
fn use_exact_edges(faces: &mut [PendingFace], edges: &[CadEdge], scale: f64) {
    if edges.is_empty() {
        return;
    }
    let near = EXACT_EDGE_END_REL * scale;
    let lengths: Vec<f64> = edges.iter().map(|e| e.points.windows(2).map(|w| dist(w[0], w[1])).sum()).collect();
    let at = EdgeEnds::new(edges, near);
    let candidates = |p: [f64; 3]| -> Vec<(usize, bool)> { at.near(edges, p).into_iter().map(|(i, s, _)| (i, s)).collect() };
    let mut ends: Vec<[f64; 3]> = edges.iter().filter_map(|e| Some([*e.points.first()?, *e.points.last()?])).flatten().collect();
    ends.sort_by(|a, b| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));
    ends.dedup();
    for f in faces.iter_mut().filter(|f| f.exact) {
        for ring in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            // arcs and lines through an edge's end are cut there first (two edges on
            // one circle read as one arc from the samples)
            *ring = ring.drain(..).flat_map(|seg| split_at_points(seg, &ends, near)).collect();
            if let Some(new) = exact_ring(ring, edges, &lengths, near, &candidates, false) {
                *ring = new;
            }
        }
    }
    // a fitted face of a CAD model (a ruled patch within the fit's tolerance of the
    // input face) runs along its input edges within that tolerance: its runs along
    // them are written on the edges' own curves too, so that it shares them with the
    // exact faces beyond (the edge is then within the fit's deviation of the
    // patch, an edge tolerance a reader takes from the curves)
    // (the exact faces' straight edges too, as degree-1 curves between their ends)
    let mut fit_edges: Vec<CadEdge> = edges.to_vec();
    let mut seen_lines: std::collections::HashSet<[u64; 6]> = std::collections::HashSet::new();
    for f in faces.iter().filter(|f| f.exact) {
        for seg in f.outer.iter().chain(f.holes.iter().flatten()) {
            if !matches!(seg.geom, EdgeGeom::Straight) || seg.front == seg.back {
                continue;
            }
            let (a, b) = if seg.front.map(f64::to_bits) <= seg.back.map(f64::to_bits) { (seg.front, seg.back) } else { (seg.back, seg.front) };
            let key = [a[0], a[1], a[2], b[0], b[1], b[2]].map(f64::to_bits);
            if seen_lines.insert(key) {
                let curve = CadCurve::BSpline { degree: 1, knots: vec![0.0, 0.0, 1.0, 1.0], poles: vec![a, b], weights: None };
                fit_edges.push(CadEdge { id: String::new(), solid: 0, points: vec![a, b], curve });
            }
        }
    }
    let edges = &fit_edges[..];
    let lengths: Vec<f64> = edges.iter().map(|e| e.points.windows(2).map(|w| dist(w[0], w[1])).sum()).collect();
    let far = FITTED_EDGE_END_REL * scale;
    let at_far = EdgeEnds::new(edges, far);
    let candidates_far = |p: [f64; 3]| -> Vec<(usize, bool)> {
        let mut out = at_far.near(edges, p);
        // nearest first
        out.sort_by(|a, b| a.2.total_cmp(&b.2));
        out.into_iter().map(|(i, s, _)| (i, s)).collect()
    };
    for f in faces.iter_mut().filter(|f| !f.exact && matches!(f.surface, FaceSurface::Truck(_))) {
        for ring in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            if let Some(mut new) = exact_ring(ring, edges, &lengths, far, &candidates_far, true) {
                // a run along an exact face's line is that line (an input edge that
                // is a degree-1 B-spline stays one, as its exact face writes it)
                for seg in new.iter_mut() {
                    if seg.pcurve.is_none() && matches!(&seg.geom, EdgeGeom::Spline { degree: 1, poles, .. } if poles.len() == 2) {
                        let (a, b) = if seg.front.map(f64::to_bits) <= seg.back.map(f64::to_bits) { (seg.front, seg.back) } else { (seg.back, seg.front) };
                        if seen_lines.contains(&[a[0], a[1], a[2], b[0], b[1], b[2]].map(f64::to_bits)) {
                            seg.geom = EdgeGeom::Straight;
                        }
                    }
                }
                *ring = new;
            }
        }
    }
}

/// The ends of the input's edges (those with an exact curve) by grid cell, for the
/// edges that start or end near a point ([`use_exact_edges`]).
struct EdgeEnds {
    near: f64,
    /// (edge, the end is its start) by the cell of side `2 near` the end lies in
    at: HashMap<[i64; 3], Vec<(usize, bool)>>,
}

impl EdgeEnds {
    fn new(edges: &[CadEdge], near: f64) -> Self {
        let mut ends = EdgeEnds { near, at: HashMap::new() };
        for (i, e) in edges.iter().enumerate() {
            let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) else { continue };
            if exact_geom(e, false).is_none() {
                continue;
            }
            for (p, start) in [(a, true), (z, false)] {
                let c = ends.cell(p);
                ends.at.entry(c).or_default().push((i, start));
            }
        }
        ends
    }
    fn cell(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|x| (x / (2.0 * self.near)).floor() as i64)
    }
    /// The edges with an end within `near` of `p`: (edge, the end is its start, its
    /// distance), in the order of the cells.
    fn near(&self, edges: &[CadEdge], p: [f64; 3]) -> Vec<(usize, bool, f64)> {
        let c = self.cell(p);
        let mut out = Vec::new();
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    for &(i, start) in self.at.get(&[c[0] + dx, c[1] + dy, c[2] + dz]).into_iter().flatten() {
                        let e = &edges[i];
                        let end = if start { e.points[0] } else { e.points[e.points.len() - 1] };
                        let d = dist(end, p);
                        if d <= self.near {
                            out.push((i, start, d));
                        }
                    }
                }
            }
        }
        out
    }
}

/// How near (a share of the model's size) a fitted face's trim must come to an
/// input edge's ends for its run along the edge to be written on the edge's curve
/// ([`use_exact_edges`]): the trim of a fit follows the input's boundary samples
/// on the fitted patch, within the fit's deviation of them.
const FITTED_EDGE_END_REL: f64 = 1e-4;

/// One loop's segments with its runs along exact edges replaced ([`use_exact_edges`]);
/// `None` when no run is.
///
/// `collapse` (a fitted face's trim): the loop's segments left between runs with
/// both ends within `near` of a run's ends (the fit's trim rounding a corner of the
/// input) are dropped, and runs that then do not meet are joined by a line.
fn exact_ring(
    ring: &[Segment],
    edges: &[CadEdge],
    lengths: &[f64],
    near: f64,
    candidates: &dyn Fn([f64; 3]) -> Vec<(usize, bool)>,
    collapse: bool,
) -> Option<Vec<Segment>> {
    let m = ring.len();
    let start_of = |k: usize| if ring[k].forward { ring[k].front } else { ring[k].back };
    let end_of = |k: usize| if ring[k].forward { ring[k].back } else { ring[k].front };
    // the loop-order point of segment k at share f
    let along = |k: usize, f: f64| segment_point(&ring[k], if ring[k].forward { f } else { 1.0 - f });
    let mut covered = vec![false; m];
    let mut runs: Vec<Option<(usize, Segment)>> = vec![None; m];
    for i in 0..m {
        if covered[i] {
            continue;
        }
        let a = start_of(i);
        for (ei, from_start) in candidates(a) {
            let e = &edges[ei];
            let tol = EXACT_EDGE_MATCH_REL * lengths[ei] + near;
            let last = e.points.len() - 1;
            let to = if from_start { e.points[last] } else { e.points[0] };
            // a closed edge: the loop must run its way round
            if dist(e.points[0], e.points[last]) <= near {
                let share = polyline_share(along(i, 0.25), &e.points);
                if (share < 0.5) != from_start {
                    continue;
                }
            }
            let mut len = 0;
            for step in 0..m {
                let k = (i + step) % m;
                if covered[k] || polyline_distance(along(k, 0.5), &e.points) > tol {
                    break;
                }
                let b = end_of(k);
                if dist(b, to) <= near {
                    len = step + 1;
                    break;
                }
                if polyline_distance(b, &e.points) > tol {
                    break;
                }
            }
            if len == 0 {
                continue;
            }
            for step in 0..len {
                covered[(i + step) % m] = true;
            }
            let Some(geom) = exact_geom(e, !from_start) else { continue };
            // the edge's own vertices (the loop's may have been moved onto its surface)
            let from = if from_start { e.points[0] } else { e.points[last] };
            let seg = Segment { front: from, back: to, geom, forward: true, pcurve: None };
            runs[i] = Some((len, seg));
            break;
        }
    }
    let first = runs.iter().position(Option::is_some)?;
    let mut out: Vec<(Segment, bool)> = Vec::with_capacity(m);
    let mut k = 0;
    while k < m {
        let i = (first + k) % m;
        match &runs[i] {
            Some((len, seg)) => {
                out.push((seg.clone(), true));
                k += len;
            }
            None => {
                out.push((ring[i].clone(), false));
                k += 1;
            }
        }
    }
    if collapse {
        let run_ends: Vec<[f64; 3]> = out.iter().filter(|x| x.1).flat_map(|x| [loop_start(&x.0), loop_end(&x.0)]).collect();
        let near_run = |p: [f64; 3]| run_ends.iter().any(|q| dist(p, *q) <= near);
        out.retain(|(seg, run)| *run || !(near_run(loop_start(seg)) && near_run(loop_end(seg))));
        let n = out.len();
        let mut joined = Vec::with_capacity(n + 2);
        for j in 0..n {
            joined.push(out[j].clone());
            let next = &out[(j + 1) % n];
            let (end, start) = (loop_end(&out[j].0), loop_start(&next.0));
            if out[j].1 && next.1 && end != start {
                joined.push((Segment { front: end, back: start, geom: EdgeGeom::Straight, forward: true, pcurve: None }, true));
            }
        }
        out = joined;
    }
    // the segments next to an edge's run end where it does (moved by less than the
    // end tolerance: a loop written on its surface, moved back to the file's vertex)
    let n = out.len();
    for j in 0..n {
        let next = (j + 1) % n;
        let (end, start) = (loop_end(&out[j].0), loop_start(&out[next].0));
        if end == start {
            continue;
        }
        match (out[j].1, out[next].1) {
            (true, false) => set_loop_start(&mut out[next].0, end),
            (false, true) => set_loop_end(&mut out[j].0, start),
            _ => {}
        }
    }
    Some(out.into_iter().map(|(s, _)| s).collect())
}

/// A straight or circular segment cut at the points of `pts` that lie on it
/// (within `near`, away from its ends), in its canonical direction; other
/// segments as they are.
fn split_at_points(seg: Segment, pts: &[[f64; 3]], near: f64) -> Vec<Segment> {
    // the points on the segment with their position along it
    let mut cuts: Vec<(f64, [f64; 3])> = match &seg.geom {
        EdgeGeom::Straight => {
            let d = sub(seg.back, seg.front);
            let l2 = dot(d, d);
            if !(l2 > 0.0) {
                return vec![seg];
            }
            let len = l2.sqrt();
            pts.iter()
                .filter_map(|p| {
                    let t = dot(sub(*p, seg.front), d) / l2;
                    let q = [0, 1, 2].map(|k| seg.front[k] + t * d[k]);
                    (t * len > near && (1.0 - t) * len > near && dist(q, *p) <= near).then_some((t, *p))
                })
                .collect()
        }
        EdgeGeom::Circle(c) => {
            let y = cross(c.axis, c.xdir);
            let angle = |p: [f64; 3]| {
                let d = sub(p, c.centre);
                let a = dot(d, y).atan2(dot(d, c.xdir));
                if a < 0.0 {
                    a + std::f64::consts::TAU
                } else {
                    a
                }
            };
            let full = dist(seg.front, seg.back) <= near;
            let sweep = if full { std::f64::consts::TAU } else { angle(seg.back) };
            let eps = near / c.radius.max(near);
            pts.iter()
                .filter_map(|p| {
                    let d = sub(*p, c.centre);
                    let h = dot(d, c.axis);
                    let r = (dot(d, d) - h * h).max(0.0).sqrt();
                    if h.abs() > near || (r - c.radius).abs() > near {
                        return None;
                    }
                    let a = angle(*p);
                    (a > eps && a < sweep - eps).then_some((a, *p))
                })
                .collect()
        }
        _ => return vec![seg],
    };
    if cuts.is_empty() {
        return vec![seg];
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ends = vec![seg.front];
    ends.extend(cuts.iter().map(|c| c.1));
    ends.push(seg.back);
    let mut pieces: Vec<Segment> = ends
        .windows(2)
        .filter(|w| dist(w[0], w[1]) > near)
        .filter_map(|w| {
            let geom = match &seg.geom {
                EdgeGeom::Circle(c) => EdgeGeom::Circle(Circle3 { xdir: radial(c.centre, c.axis, w[0])?, ..*c }),
                g => g.clone(),
            };
            Some(Segment { front: w[0], back: w[1], geom, forward: seg.forward, pcurve: None })
        })
        .collect();
    if !seg.forward {
        pieces.reverse();
    }
    pieces
}

/// A segment's first point in its loop's direction.
fn loop_start(s: &Segment) -> [f64; 3] {
    if s.forward {
        s.front
    } else {
        s.back
    }
}

/// A segment's last point in its loop's direction.
fn loop_end(s: &Segment) -> [f64; 3] {
    if s.forward {
        s.back
    } else {
        s.front
    }
}

/// Moves a segment's end vertex `front` (or `back`) to `p`, with the end pole of
/// a spline (a circle keeps its geometry: the vertex moves within tolerance of it).
fn move_end(s: &mut Segment, at_front: bool, p: [f64; 3]) {
    if at_front {
        s.front = p;
    } else {
        s.back = p;
    }
    match &mut s.geom {
        EdgeGeom::Spline { poles, .. } | EdgeGeom::Rational { poles, .. } => {
            let k = if at_front { 0 } else { poles.len() - 1 };
            poles[k] = p;
        }
        EdgeGeom::Straight | EdgeGeom::Circle(_) => {}
    }
}

fn set_loop_start(s: &mut Segment, p: [f64; 3]) {
    let f = s.forward;
    move_end(s, f, p);
}

fn set_loop_end(s: &mut Segment, p: [f64; 3]) {
    let f = s.forward;
    move_end(s, !f, p);
}

/// The unit vector from `c` to `p` in the plane of `axis`.
fn radial(c: [f64; 3], axis: [f64; 3], p: [f64; 3]) -> Option<[f64; 3]> {
    let d = sub(p, c);
    let h = dot(d, axis);
    let r = [d[0] - h * axis[0], d[1] - h * axis[1], d[2] - h * axis[2]];
    let l = norm(r);
    (l > 0.0).then(|| r.map(|x| x / l))
}

/// Splits the circular arcs and straight edges of exact faces where a neighbour's
/// edge on the same circle or line ends, so that neighbouring faces share their
/// edges (a plate's round hole written as one closed circle and the hole's wall,
/// whose circle ends at its seam; a flange's edge and the two bends along it). A
/// whole circle that is a loop by itself has no fixed vertex: it is first turned to
/// start where another face's arc on that circle ends.
fn conform_edges(faces: &mut [PendingFace], tol: f64) {
    use std::f64::consts::TAU;
    // the circles of exact faces, and the fixed vertices on each (ends of arcs that
    // are not a whole loop by themselves)
    let mut circles: Vec<(Circle3, Vec<[f64; 3]>)> = Vec::new();
    let same_circle = |a: &Circle3, b: &Circle3| {
        dist(a.centre, b.centre) <= 10.0 * tol && (a.radius - b.radius).abs() <= 10.0 * tol && dot(a.axis, b.axis).abs() >= 1.0 - 1e-9
    };
    let mut line_ends: Vec<[f64; 3]> = Vec::new();
    for f in faces.iter().filter(|f| f.exact) {
        for l in std::iter::once(&f.outer).chain(&f.holes) {
            let whole = l.len() == 1;
            for seg in l {
                line_ends.push(seg.front);
                line_ends.push(seg.back);
                if let EdgeGeom::Circle(c) = &seg.geom {
                    let k = match circles.iter().position(|(d, _)| same_circle(c, d)) {
                        Some(k) => k,
                        None => {
                            circles.push((*c, Vec::new()));
                            circles.len() - 1
                        }
                    };
                    if !whole {
                        circles[k].1.push(seg.front);
                        circles[k].1.push(seg.back);
                    }
                }
            }
        }
    }
    // the other faces' vertices cut exact faces' straight edges too (a ruled face's
    // end ruling written in pieces, where its trim has corners on it)
    for f in faces.iter().filter(|f| !f.exact) {
        for seg in f.outer.iter().chain(f.holes.iter().flatten()) {
            line_ends.push(seg.front);
            line_ends.push(seg.back);
        }
    }
    if circles.is_empty() && line_ends.is_empty() {
        return;
    }
    // the angle of p about c from the circle's start direction
    let angle = |c: &Circle3, p: [f64; 3]| -> f64 {
        let y = cross(c.axis, c.xdir);
        let d = sub(p, c.centre);
        let a = dot(d, y).atan2(dot(d, c.xdir));
        if a < 0.0 {
            a + TAU
        } else {
            a
        }
    };
    let on_circle = |c: &Circle3, p: [f64; 3]| {
        let d = sub(p, c.centre);
        let h = dot(d, c.axis);
        h.abs() <= 10.0 * tol && ((dot(d, d) - h * h).max(0.0).sqrt() - c.radius).abs() <= 10.0 * tol
    };
    for f in faces.iter_mut().filter(|f| f.exact) {
        for l in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            let whole = l.len() == 1;
            let mut out: Vec<Segment> = Vec::with_capacity(l.len());
            for seg in l.drain(..) {
                match &seg.geom {
                    EdgeGeom::Circle(c) => {
                        let Some(k) = circles.iter().position(|(d, _)| same_circle(c, d)) else {
                            out.push(seg);
                            continue;
                        };
                        let fixed = &circles[k].1;
                        let mut c = *c;
                        let mut front = seg.front;
                        let full = dist(seg.front, seg.back) <= tol;
                        if whole && full {
                            // a free whole circle starts at the first fixed vertex
                            if let Some(&p) = fixed.iter().find(|p| on_circle(&c, **p)) {
                                if let Some(x) = radial(c.centre, c.axis, p) {
                                    c.xdir = x;
                                    front = p;
                                }
                            }
                        }
                        let back = if full { front } else { seg.back };
                        let sweep = if full { TAU } else { angle(&c, back) };
                        let eps = tol / c.radius.max(tol);
                        let mut cuts: Vec<(f64, [f64; 3])> =
                            fixed.iter().filter(|p| on_circle(&c, **p)).map(|p| (angle(&c, *p), *p)).filter(|(a, _)| *a > eps && *a < sweep - eps).collect();
                        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
                        cuts.dedup_by(|a, b| (a.0 - b.0).abs() <= eps);
                        if cuts.is_empty() {
                            out.push(Segment { front, back, geom: EdgeGeom::Circle(c), ..seg });
                            continue;
                        }
                        // the pieces in the circle's direction
                        let mut ends = vec![front];
                        ends.extend(cuts.iter().map(|x| x.1));
                        ends.push(back);
                        let mut pieces: Vec<Segment> = ends
                            .windows(2)
                            .filter_map(|w| {
                                let x = radial(c.centre, c.axis, w[0])?;
                                Some(Segment { front: w[0], back: w[1], geom: EdgeGeom::Circle(Circle3 { xdir: x, ..c }), forward: seg.forward, pcurve: None })
                            })
                            .collect();
                        if !seg.forward {
                            pieces.reverse();
                        }
                        out.extend(pieces);
                    }
                    EdgeGeom::Straight if seg.pcurve.is_none() => {
                        let d = sub(seg.back, seg.front);
                        let len2 = dot(d, d);
                        if !(len2 > 0.0) {
                            out.push(seg);
                            continue;
                        }
                        let len = len2.sqrt();
                        let mut cuts: Vec<(f64, [f64; 3])> = line_ends
                            .iter()
                            .filter_map(|p| {
                                let t = dot(sub(*p, seg.front), d) / len2;
                                if t * len <= 10.0 * tol || (1.0 - t) * len <= 10.0 * tol {
                                    return None;
                                }
                                let q = [0, 1, 2].map(|k| seg.front[k] + t * d[k]);
                                (dist(q, *p) <= 10.0 * tol).then_some((t, *p))
                            })
                            .collect();
                        if cuts.is_empty() {
                            out.push(seg);
                            continue;
                        }
                        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
                        cuts.dedup_by(|a, b| (a.0 - b.0).abs() * len <= 10.0 * tol);
                        let mut ends = vec![seg.front];
                        ends.extend(cuts.iter().map(|x| x.1));
                        ends.push(seg.back);
                        let mut pieces: Vec<Segment> = ends
                            .windows(2)
                            .map(|w| Segment { front: w[0], back: w[1], geom: EdgeGeom::Straight, forward: seg.forward, pcurve: None })
                            .collect();
                        if !seg.forward {
                            pieces.reverse();
                        }
                        out.extend(pieces);
                    }
                    _ => out.push(seg),
                }
            }
            *l = out;
        }
    }
}

#[cfg(test)]
fn build_model(faces: &[StepFace]) -> Result<Model> {
    build_model_with(faces, &[], &[])
}

fn build_model_with(faces: &[StepFace], exact_edges: &[CadEdge], solids: &[usize]) -> Result<Model> {
    let scale = model_scale(faces);
    let mut b = Builder::new(1e-9 * scale);
    b.solids = solids.to_vec();
    // the ends of the input's exact edges: curves through samples are broken there,
    // so that each such edge is a run of its own ([`use_exact_edges`])
    let mut edge_ends = PointSet::new(EXACT_EDGE_END_REL * scale);
    for e in exact_edges {
        if let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) {
            edge_ends.insert(a);
            edge_ends.insert(z);
        }
    }
    // the ends of the circular faces' edges: a planar face's smooth run is split there
    // (see `smooth_runs_as_splines`)
    let mut breaks = PointSet::new(b.tol);
    for e in exact_edges {
        if let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) {
            breaks.insert(a);
            breaks.insert(z);
        }
    }
    for f in faces {
        if let StepFace::Circular { surface, loops, loops_uv, name, .. } = f {
            if validate_circular(surface, loops, loops_uv, name, scale).is_ok() {
                if let Ok((segs, holes)) = circular_face(surface, loops, loops_uv, name, b.tol, &edge_ends) {
                    for s in segs.iter().chain(holes.iter().flatten()) {
                        breaks.insert(s.front);
                        breaks.insert(s.back);
                    }
                }
            }
        }
    }
    let mut pending: Vec<PendingFace> = Vec::with_capacity(faces.len());
    let mut push = |name: &str, surface: FaceSurface, outer: Vec<Segment>, holes: Vec<Vec<Segment>>, exact: bool| {
        pending.push(PendingFace { name: name.to_string(), surface, outer, holes, exact });
    };
    for f in faces.iter() {
        match f {
            StepFace::Ruled { patch, name } => {
                validate_patch(patch, name)?;
                let k = patch.degree;
                let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
                let rect = [[0.0, lo], [1.0, lo], [1.0, hi], [0.0, hi]];
                let segs = ruled_segments(patch, &rect)?;
                push(name, FaceSurface::Truck(ruled_surface(patch)), segs, Vec::new(), false);
            }
            StepFace::RuledTrimmed { patch, boundary_st, name } => {
                validate_patch(patch, name)?;
                let st = prepare_trim(patch, boundary_st, name)?;
                let segs = ruled_segments(patch, &st)?;
                push(name, FaceSurface::Truck(ruled_surface(patch)), segs, Vec::new(), false);
            }
            StepFace::RationalRuled { degree, knots, weights, poles_a, poles_b, name } => {
                let patch = RuledPatch { degree: *degree, knots: knots.clone(), poles_a: poles_a.clone(), poles_b: poles_b.clone() };
                validate_patch(&patch, name)?;
                validate_weights(weights, patch.poles_a.len(), name)?;
                let (surface, segs) = rational_face(&patch, weights);
                push(name, FaceSurface::Truck(surface), segs, Vec::new(), false);
            }
            StepFace::Planar { outline, holes, arcs, name } => {
                let (surface, segs, hole_segs) = planar_face(outline, holes, *arcs, None, name, scale, &breaks)?;
                push(name, FaceSurface::Truck(surface), segs, hole_segs, *arcs);
            }
            StepFace::TolerantPlanar { origin, normal, outline, holes, max_offset, name } => {
                let plane = Some((*origin, *normal, *max_offset));
                let (surface, segs, hole_segs) = planar_face(outline, holes, true, plane, name, scale, &breaks)?;
                push(name, FaceSurface::Truck(surface), segs, hole_segs, true);
            }
            StepFace::Circular { surface, same_sense, loops, loops_uv, name } => {
                validate_circular(surface, loops, loops_uv, name, scale)?;
                let (segs, hole_segs) = circular_face(surface, loops, loops_uv, name, b.tol, &edge_ends)?;
                let surface = FaceSurface::Circular { surface: *surface, same_sense: *same_sense };
                push(name, surface, segs, hole_segs, true);
            }
        }
    }
    use_exact_edges(&mut pending, exact_edges, scale);
    conform_edges(&mut pending, b.tol);
    share_ruled_side_curves(&mut pending, b.tol, scale);
    for (i, f) in pending.into_iter().enumerate() {
        b.add_face_with_holes(&f.name, f.surface, f.outer, f.holes)?;
        debug_assert_eq!(b.faces.len(), i + 1);
    }
    let Builder { tol, points, edges, faces: face_recs, .. } = b;
    // truck topology
    let vertices: Vec<truck_topology::Vertex<StepPoint>> = points.iter().map(|p| truck_topology::Vertex::new(StepPoint(*p))).collect();
    let tedges: Vec<truck_topology::Edge<StepPoint, EdgeCurve>> = edges
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let circle = match &e.geom {
                EdgeGeom::Circle(c) => Some(*c),
                _ => None,
            };
            let curve = match &e.geom {
                // (a circle is written from `circle`; the chord only fills the slot)
                EdgeGeom::Straight | EdgeGeom::Circle(_) if e.pcurves.is_empty() => Curve::Line(Line(pt(points[e.v.0]), pt(points[e.v.1]))),
                EdgeGeom::Circle(_) => return Err(Error::Geometry("a circular edge on a ruled face".into())),
                EdgeGeom::Straight => {
                    Curve::BSplineCurve(BSplineCurve::new_unchecked(KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), vec![pt(points[e.v.0]), pt(points[e.v.1])]))
                }
                EdgeGeom::Spline { knots, poles, .. } => {
                    Curve::BSplineCurve(BSplineCurve::new_unchecked(KnotVec::from(knots.clone()), poles.iter().map(|p| pt(*p)).collect()))
                }
                EdgeGeom::Rational { knots, poles, weights } => Curve::NurbsCurve(NurbsCurve::new(BSplineCurve::new_unchecked(
                    KnotVec::from(knots.clone()),
                    poles.iter().zip(weights).map(|(p, w)| homogenize(*p, *w)).collect(),
                ))),
            };
            // front == back is allowed for closed curves (checked in add_face)
            Ok(truck_topology::Edge::new_unchecked(&vertices[e.v.0], &vertices[e.v.1], EdgeCurve { edge: i, curve, circle }))
        })
        .collect::<Result<_>>()?;
    let tfaces: Vec<truck_topology::Face<StepPoint, EdgeCurve, FaceSurface>> = face_recs
        .iter()
        .map(|f| {
            let wire: truck_topology::Wire<StepPoint, EdgeCurve> =
                f.loop_.iter().map(|&(e, fwd)| if fwd { tedges[e].clone() } else { tedges[e].inverse() }).collect();
            let wire_of = |l: &[(usize, bool)]| -> truck_topology::Wire<StepPoint, EdgeCurve> {
                l.iter().map(|&(e, fwd)| if fwd { tedges[e].clone() } else { tedges[e].inverse() }).collect()
            };
            let mut wires = vec![wire];
            wires.extend(f.holes.iter().map(|h| wire_of(h)));
            truck_topology::Face::new_unchecked(wires, f.surface.clone())
        })
        .collect();
    let shell: truck_topology::Shell<StepPoint, EdgeCurve, FaceSurface> = tfaces.into_iter().collect();
    let shell = shell.compress();
    Ok(Model { tol, edges, probes: b.probes.get(), shell })
}

fn truck_text(model: &Model) -> Result<String> {
    let header = StepHeaderDescriptor {
        file_name: String::new(),
        time_stamp: String::new(),
        authors: Vec::new(),
        organization: Vec::new(),
        organization_system: String::new(),
        authorization: String::new(),
    };
    let display = CompleteStepDisplay::new(StepModel::from(&model.shell), header);
    let mut s = String::new();
    write!(s, "{display}").map_err(|_| Error::Geometry("the STEP writer rejected the model".into()))?;
    Ok(s)
}

// ---------------------------------------------------------------------------
// entity-level rewriting of the truck-stepio text

fn internal(m: impl Into<String>) -> Error {
    Error::Geometry(format!("STEP writer: unexpected output structure ({})", m.into()))
}

/// The `#id = body` records of the DATA section, in file order.
fn parse_data(text: &str) -> Result<BTreeMap<usize, String>> {
    let start = text.find("\nDATA;").ok_or_else(|| internal("no DATA section"))? + "\nDATA;".len();
    let bytes = text.as_bytes();
    let mut out = BTreeMap::new();
    let mut i = start;
    loop {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() {
            return Err(internal("DATA section not closed"));
        }
        if text[i..].starts_with("ENDSEC;") {
            break;
        }
        // one statement up to ';' outside strings
        let st = i;
        let mut in_str = false;
        while i < bytes.len() {
            let c = bytes[i];
            if in_str {
                if c == b'\'' {
                    if bytes.get(i + 1) == Some(&b'\'') {
                        i += 1;
                    } else {
                        in_str = false;
                    }
                }
            } else if c == b'\'' {
                in_str = true;
            } else if c == b';' {
                break;
            }
            i += 1;
        }
        if i >= bytes.len() {
            return Err(internal("unterminated record"));
        }
        let stmt = &text[st..i];
        i += 1;
        let (lhs, rhs) = stmt.split_once('=').ok_or_else(|| internal(format!("record without '=': {stmt}")))?;
        let id = lhs.trim().strip_prefix('#').and_then(|x| x.parse::<usize>().ok()).ok_or_else(|| internal(format!("bad record id: {lhs}")))?;
        if out.insert(id, rhs.trim().to_string()).is_some() {
            return Err(internal(format!("duplicate record #{id}")));
        }
    }
    Ok(out)
}

/// Split a parameter list body at top-level commas.
fn split_top(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0i32;
    let mut in_str = false;
    let mut cur = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if in_str {
            cur.push(c);
            if c == '\'' {
                if chars.peek() == Some(&'\'') {
                    cur.push('\'');
                    chars.next();
                } else {
                    in_str = false;
                }
            }
            continue;
        }
        match c {
            '\'' => {
                in_str = true;
                cur.push(c);
            }
            '(' => {
                depth += 1;
                cur.push(c);
            }
            ')' => {
                depth -= 1;
                cur.push(c);
            }
            ',' if depth == 0 => out.push(std::mem::take(&mut cur).trim().to_string()),
            _ => cur.push(c),
        }
    }
    if !cur.trim().is_empty() || !out.is_empty() {
        out.push(cur.trim().to_string());
    }
    out
}

/// `NAME(args)` of a simple record.
fn simple(body: &str) -> Option<(&str, Vec<String>)> {
    let open = body.find('(')?;
    let name = body[..open].trim();
    if name.is_empty() || !body.ends_with(')') {
        return None;
    }
    Some((name, split_top(&body[open + 1..body.len() - 1])))
}

/// The `NAME(args)` parts of a complex record `( A(..) B(..) )`.
fn complex_parts(body: &str) -> Option<Vec<(String, String)>> {
    let inner = body.trim().strip_prefix('(')?.strip_suffix(')')?;
    let mut parts = Vec::new();
    let mut rest = inner.trim();
    while !rest.is_empty() {
        let open = rest.find('(')?;
        let name = rest[..open].trim().to_string();
        let mut depth = 0;
        let mut in_str = false;
        let mut end = None;
        let b = rest.as_bytes();
        let mut i = open;
        while i < b.len() {
            let c = b[i];
            if in_str {
                if c == b'\'' {
                    if b.get(i + 1) == Some(&b'\'') {
                        i += 1;
                    } else {
                        in_str = false;
                    }
                }
            } else if c == b'\'' {
                in_str = true;
            } else if c == b'(' {
                depth += 1;
            } else if c == b')' {
                depth -= 1;
                if depth == 0 {
                    end = Some(i);
                    break;
                }
            }
            i += 1;
        }
        let end = end?;
        parts.push((name, rest[open + 1..end].to_string()));
        rest = rest[end + 1..].trim();
    }
    Some(parts)
}

fn get_ref(arg: &str) -> Result<usize> {
    arg.trim().strip_prefix('#').and_then(|x| x.parse().ok()).ok_or_else(|| internal(format!("expected a reference, got '{arg}'")))
}

fn get_refs(arg: &str) -> Result<Vec<usize>> {
    let inner = arg.trim().strip_prefix('(').and_then(|x| x.strip_suffix(')')).ok_or_else(|| internal(format!("expected a list, got '{arg}'")))?;
    split_top(inner).iter().map(|a| get_ref(a)).collect()
}

struct Records {
    map: BTreeMap<usize, String>,
    next: usize,
}

impl Records {
    fn body(&self, id: usize) -> Result<&str> {
        self.map.get(&id).map(String::as_str).ok_or_else(|| internal(format!("missing #{id}")))
    }
    fn simple(&self, id: usize, expect: &str) -> Result<Vec<String>> {
        let body = self.body(id)?;
        match simple(body) {
            Some((name, args)) if name == expect => Ok(args),
            _ => Err(internal(format!("#{id} is not {expect}: {body}"))),
        }
    }
    fn find_unique(&self, name: &str) -> Result<(usize, Vec<String>)> {
        let mut found = self.map.iter().filter_map(|(id, b)| match simple(b) {
            Some((n, args)) if n == name => Some((*id, args)),
            _ => None,
        });
        let first = found.next().ok_or_else(|| internal(format!("no {name}")))?;
        if found.next().is_some() {
            return Err(internal(format!("more than one {name}")));
        }
        Ok(first)
    }
    fn set(&mut self, id: usize, body: String) {
        self.map.insert(id, body);
    }
    fn add(&mut self, body: String) -> usize {
        let id = self.next;
        self.next += 1;
        self.map.insert(id, body);
        id
    }
    /// Reserve an id for a record written later with [`Records::set`].
    fn reserve(&mut self) -> usize {
        let id = self.next;
        self.next += 1;
        id
    }
}

/// Length unit body and, for inch, the records it refers to.
fn length_unit(recs: &mut Records, id: usize, unit: LengthUnit) {
    const MM: &str = "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )";
    match unit {
        LengthUnit::Millimetre | LengthUnit::Unitless => recs.set(id, MM.into()),
        LengthUnit::Metre => recs.set(id, "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) )".into()),
        LengthUnit::Centimetre => recs.set(id, "( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.CENTI.,.METRE.) )".into()),
        LengthUnit::Inch | LengthUnit::Foot => {
            let (name, mm_per) = if unit == LengthUnit::Inch { ("INCH", "25.4") } else { ("FOOT", "304.8") };
            let mm = recs.add(MM.into());
            let measure = recs.add(format!("LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE({mm_per}), #{mm})"));
            let dims = recs.add("DIMENSIONAL_EXPONENTS(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)".into());
            recs.set(id, format!("( CONVERSION_BASED_UNIT('{name}', #{measure}) LENGTH_UNIT() NAMED_UNIT(#{dims}) )"));
        }
    }
}

/// Millimetres per model unit.
fn mm_per_unit(unit: LengthUnit) -> f64 {
    unit.millimetres().unwrap_or(1.0)
}

/// Faces grouped by shared edges, each group in face order, groups by first face.
fn components(n: usize, edges: &[EdgeRec]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for e in edges {
        for w in e.faces.windows(2) {
            let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for f in 0..n {
        let r = root(&mut parent, f);
        groups.entry(r).or_default().push(f);
    }
    groups.into_values().collect()
}

fn rewrite(raw: &str, model: &Model, faces: &[StepFace], unit: LengthUnit, label: &str) -> Result<String> {
    let map = parse_data(raw)?;
    let next = map.keys().next_back().map_or(1, |m| m + 1);
    let mut recs = Records { map, next };
    let label_s = step_escape(label);

    // product
    let (product, args) = recs.find_unique("PRODUCT")?;
    let ctx_list = args.get(3).ok_or_else(|| internal("PRODUCT arguments"))?.clone();
    recs.set(product, format!("PRODUCT('{label_s}', '{label_s}', '', {ctx_list})"));
    recs.add(format!("PRODUCT_RELATED_PRODUCT_CATEGORY('part', $, (#{product}))"));

    // shape representation: a surface model belongs in a manifold surface shape representation
    let (rep, args) = recs.find_unique("ADVANCED_BREP_SHAPE_REPRESENTATION")?;
    if args.len() != 3 {
        return Err(internal("ADVANCED_BREP_SHAPE_REPRESENTATION arguments"));
    }
    let items = get_refs(&args[1])?;
    let ctx = get_ref(&args[2])?;
    let [sbsm] = items[..] else {
        return Err(internal("expected one representation item"));
    };
    let origin = recs.add("CARTESIAN_POINT('', (0.0, 0.0, 0.0))".into());
    let zdir = recs.add("DIRECTION('', (0.0, 0.0, 1.0))".into());
    let xdir = recs.add("DIRECTION('', (1.0, 0.0, 0.0))".into());
    let axis = recs.add(format!("AXIS2_PLACEMENT_3D('', #{origin}, #{zdir}, #{xdir})"));
    recs.set(rep, format!("MANIFOLD_SURFACE_SHAPE_REPRESENTATION('{label_s}', (#{axis}, #{sbsm}), #{ctx})"));

    // units and uncertainty
    let parts = complex_parts(recs.body(ctx)?).ok_or_else(|| internal("representation context"))?;
    let units = parts.iter().find(|(n, _)| n == "GLOBAL_UNIT_ASSIGNED_CONTEXT").ok_or_else(|| internal("no unit context")).and_then(|(_, a)| get_refs(a))?;
    let uncert = parts
        .iter()
        .find(|(n, _)| n == "GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT")
        .ok_or_else(|| internal("no uncertainty context"))
        .and_then(|(_, a)| get_refs(a))?;
    let len_unit = units.iter().copied().find(|&u| recs.body(u).is_ok_and(|b| b.contains("LENGTH_UNIT()"))).ok_or_else(|| internal("no length unit"))?;
    length_unit(&mut recs, len_unit, unit);
    let mm = mm_per_unit(unit);
    let uncertainty = (1e-6 / mm).max(model.tol);
    for u in uncert {
        recs.simple(u, "UNCERTAINTY_MEASURE_WITH_UNIT")?;
        recs.set(
            u,
            format!("UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({}), #{len_unit}, 'distance_accuracy_value', 'confusion accuracy')", real(uncertainty)),
        );
    }

    // topology: shell -> faces -> loops -> edges
    let sb = recs.simple(sbsm, "SHELL_BASED_SURFACE_MODEL")?;
    let shells = get_refs(sb.get(1).ok_or_else(|| internal("surface model arguments"))?)?;
    let [shell] = shells[..] else {
        return Err(internal("expected one shell"));
    };
    let sh = recs.simple(shell, "OPEN_SHELL")?;
    let face_ids = get_refs(sh.get(1).ok_or_else(|| internal("shell arguments"))?)?;
    if face_ids.len() != model.shell.faces.len() || face_ids.len() != faces.len() {
        return Err(internal("face count"));
    }
    let mut surface_of_face = Vec::with_capacity(faces.len());
    // edge index (ours) -> EDGE_CURVE id
    let mut edge_curve_of: BTreeMap<usize, usize> = BTreeMap::new();
    for (fi, &fid) in face_ids.iter().enumerate() {
        let a = recs.simple(fid, "FACE_SURFACE")?;
        if a.len() != 4 {
            return Err(internal("FACE_SURFACE arguments"));
        }
        let bounds = get_refs(&a[1])?;
        let surf = get_ref(&a[2])?;
        surface_of_face.push(surf);
        let cface = &model.shell.faces[fi];
        if bounds.len() != cface.boundaries.len() || bounds.is_empty() {
            return Err(internal("face bounds"));
        }
        for (bi, &bound) in bounds.iter().enumerate() {
            let fb = recs.simple(bound, "FACE_BOUND")?;
            if fb.len() != 3 {
                return Err(internal("FACE_BOUND arguments"));
            }
            // the first bound is the outline; holes stay FACE_BOUNDs
            if bi == 0 {
                recs.set(bound, format!("FACE_OUTER_BOUND('', {}, {})", fb[1], fb[2]));
            }
            let el = recs.simple(get_ref(&fb[1])?, "EDGE_LOOP")?;
            let oes = get_refs(el.get(1).ok_or_else(|| internal("EDGE_LOOP arguments"))?)?;
            if oes.len() != cface.boundaries[bi].len() {
                return Err(internal("loop length"));
            }
            for (oe, ce) in oes.iter().zip(&cface.boundaries[bi]) {
                let o = recs.simple(*oe, "ORIENTED_EDGE")?;
                let ec = get_ref(o.get(3).ok_or_else(|| internal("ORIENTED_EDGE arguments"))?)?;
                let ours = model.shell.edges.get(ce.index).ok_or_else(|| internal("edge index"))?.curve.edge;
                if let Some(prev) = edge_curve_of.insert(ours, ec) {
                    if prev != ec {
                        return Err(internal("edge mapped twice"));
                    }
                }
            }
        }
        recs.set(fid, format!("ADVANCED_FACE('{}', {}, #{surf}, {})", step_escape(faces[fi].name()), a[1], a[3]));
    }

    // exact parameter-space curves of the edges of ruled faces
    let mut ctx2d = None;
    for (ei, edge) in model.edges.iter().enumerate() {
        if edge.pcurves.is_empty() {
            continue;
        }
        let ec = *edge_curve_of.get(&ei).ok_or_else(|| internal("edge not written"))?;
        let a = recs.simple(ec, "EDGE_CURVE")?;
        if a.len() != 5 {
            return Err(internal("EDGE_CURVE arguments"));
        }
        let curve3d = get_ref(&a[3])?;
        let ctx2 = match ctx2d {
            Some(c) => c,
            None => {
                let c = recs.add("( GEOMETRIC_REPRESENTATION_CONTEXT(2) PARAMETRIC_REPRESENTATION_CONTEXT() REPRESENTATION_CONTEXT('2D SPACE', '') )".into());
                ctx2d = Some(c);
                c
            }
        };
        let mut pcs = Vec::new();
        for pc in &edge.pcurves {
            let surf = *surface_of_face.get(pc.face).ok_or_else(|| internal("pcurve face"))?;
            let pcurve = recs.reserve();
            let rep = recs.reserve();
            let line = recs.reserve();
            let p0 = recs.add(format!("CARTESIAN_POINT('', {})", reals(&pc.a)));
            let p1 = recs.add(format!("CARTESIAN_POINT('', {})", reals(&pc.b)));
            recs.set(pcurve, format!("PCURVE('', #{surf}, #{rep})"));
            recs.set(rep, format!("DEFINITIONAL_REPRESENTATION('', (#{line}), #{ctx2})"));
            recs.set(
                line,
                format!(
                    "B_SPLINE_CURVE_WITH_KNOTS('', 1, (#{p0}, #{p1}), .POLYLINE_FORM., .F., .F., (2, 2), {}, .UNSPECIFIED.)",
                    reals(&[pc.range.0, pc.range.1])
                ),
            );
            pcs.push(pcurve);
        }
        let seam = edge.pcurves.len() == 2 && edge.pcurves[0].face == edge.pcurves[1].face;
        let kind = if seam { "SEAM_CURVE" } else { "SURFACE_CURVE" };
        let sc = recs.add(format!("{kind}('', #{curve3d}, {}, .CURVE_3D.)", refs(pcs)));
        recs.set(ec, format!("EDGE_CURVE('', {}, {}, #{sc}, {})", a[1], a[2], a[4]));
    }

    // one open shell per connected set of faces (an OPEN_SHELL is a connected face set)
    let comps = components(faces.len(), &model.edges);
    if comps.len() > 1 {
        let mut shell_ids = vec![shell];
        recs.set(shell, format!("OPEN_SHELL('', {})", refs(comps[0].iter().map(|&f| face_ids[f]))));
        for comp in &comps[1..] {
            shell_ids.push(recs.add(format!("OPEN_SHELL('', {})", refs(comp.iter().map(|&f| face_ids[f])))));
        }
        recs.set(sbsm, format!("SHELL_BASED_SURFACE_MODEL('', {})", refs(shell_ids)));
    }

    // checks on what is left of truck-stepio's vocabulary
    if recs.map.values().any(|b| simple(b).is_some_and(|(n, _)| n == "FACE_SURFACE" || n == "ADVANCED_BREP_SHAPE_REPRESENTATION")) {
        return Err(internal("unconverted face records"));
    }
    let mut out = String::new();
    for (id, body) in &recs.map {
        let _ = writeln!(out, "#{id} = {body};");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use truck_stepio::r#in::ruststep;

    fn patch() -> RuledPatch {
        let poles_a: Vec<[f64; 3]> = (0..6).map(|i| [0.0, i as f64, (i as f64 * 0.7).sin()]).collect();
        let poles_b: Vec<[f64; 3]> = (0..6).map(|i| [2.0, i as f64 * 1.1, 0.3 + (i as f64 * 0.5).cos()]).collect();
        RuledPatch { degree: 3, knots: vec![0.0, 0.0, 0.0, 0.0, 0.4, 0.7, 1.0, 1.0, 1.0, 1.0], poles_a, poles_b }
    }

    fn faces() -> Vec<StepFace> {
        vec![
            StepFace::Ruled { patch: patch(), name: "ruled 'A'".into() },
            StepFace::Planar {
                outline: vec![[0.0, 0.0, -3.0], [4.0, 0.0, -3.0], [4.0, 5.0, -3.0], [0.0, 5.0, -3.0]],
                holes: vec![vec![[1.0, 1.0, -3.0], [2.0, 1.0, -3.0], [2.0, 2.0, -3.0], [1.0, 2.0, -3.0]]],
                arcs: false,
                name: "floor".into(),
            },
        ]
    }

    fn records(text: &str) -> Vec<(usize, String)> {
        parse_data(text).map(|m| m.into_iter().collect()).unwrap_or_default()
    }

    fn names(text: &str) -> Vec<String> {
        records(text).into_iter().filter_map(|(_, b)| simple(&b).map(|(n, _)| n.to_string())).collect()
    }

    #[test]
    fn raw_truck_output_has_the_known_defects() {
        // what the post-processing repairs: documents truck-stepio 0.3's text
        let model = build_model(&faces()).unwrap();
        let raw = truck_text(&model).unwrap();
        assert!(raw.contains("FILE_NAME('', '', (('')), (('')), 'truck', '', '')"), "{raw}");
        assert!(raw.contains("FILE_SCHEMA(('ISO-10303-042'))"));
        assert!(raw.contains("FACE_SURFACE("));
        assert!(raw.contains("SI_UNIT(.MILLI.,.METRE.)"));
        assert!(raw.contains("ADVANCED_BREP_SHAPE_REPRESENTATION"));
    }

    #[test]
    fn header_is_clean() {
        let s = step_string_at(&faces(), LengthUnit::Millimetre, "part.step", 1_700_000_000).unwrap();
        assert!(s.starts_with("ISO-10303-21;\nHEADER;\n"));
        assert!(s.contains("FILE_NAME('part.step','2023-11-14T22:13:20Z',('torse'),('torse'),'torse "), "{s}");
        assert!(s.contains("FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));"));
        assert!(s.contains("'automotive_design'"));
        assert!(!s.contains("('')"));
        assert!(!s.contains("ISO-10303-042"));
        assert!(s.ends_with("ENDSEC;\nEND-ISO-10303-21;\n"));
    }

    #[test]
    fn faces_are_advanced() {
        let s = step_string_at(&faces(), LengthUnit::Millimetre, "x", 0).unwrap();
        let n = names(&s);
        assert_eq!(n.iter().filter(|x| *x == "ADVANCED_FACE").count(), 2);
        assert!(!n.iter().any(|x| x == "FACE_SURFACE"));
        assert_eq!(n.iter().filter(|x| *x == "FACE_OUTER_BOUND").count(), 2);
        // the floor's hole is an inner bound
        assert_eq!(n.iter().filter(|x| *x == "FACE_BOUND").count(), 1);
        assert!(n.iter().any(|x| x == "MANIFOLD_SURFACE_SHAPE_REPRESENTATION"));
        assert!(!n.iter().any(|x| x == "ADVANCED_BREP_SHAPE_REPRESENTATION"));
        assert!(s.contains("ADVANCED_FACE('ruled ''A''', "));
        assert!(s.contains("ADVANCED_FACE('floor', "));
        // four edges of the ruled face carry pcurves, the planar ones do not
        assert_eq!(n.iter().filter(|x| *x == "SURFACE_CURVE").count(), 4);
        assert_eq!(n.iter().filter(|x| *x == "PCURVE").count(), 4);
        // the floor's outline and its hole: four lines each
        assert_eq!(n.iter().filter(|x| *x == "LINE").count(), 8);
    }

    #[test]
    fn units() {
        let mm = step_string_at(&faces(), LengthUnit::Millimetre, "x", 0).unwrap();
        assert!(mm.contains("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )"));
        let un = step_string_at(&faces(), LengthUnit::Unitless, "x", 0).unwrap();
        assert!(un.contains("SI_UNIT(.MILLI.,.METRE.)"));
        let m = step_string_at(&faces(), LengthUnit::Metre, "x", 0).unwrap();
        assert!(m.contains("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) )"));
        assert!(!m.contains(".MILLI."));
        let inch = step_string_at(&faces(), LengthUnit::Inch, "x", 0).unwrap();
        assert!(inch.contains("CONVERSION_BASED_UNIT('INCH', #"));
        assert!(inch.contains("LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4), #"));
        assert!(inch.contains("DIMENSIONAL_EXPONENTS(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)"));
        for s in [&mm, &m, &inch] {
            assert!(s.contains("UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE("));
            // exactly one length unit in the context
            let n = names(s);
            assert_eq!(n.iter().filter(|x| *x == "UNCERTAINTY_MEASURE_WITH_UNIT").count(), 1);
        }
    }

    #[test]
    fn parses_with_ruststep_and_references_resolve() {
        for unit in [LengthUnit::Millimetre, LengthUnit::Metre, LengthUnit::Inch] {
            // ruststep 0.4 cannot tokenize a doubled quote inside a string, which STEP allows
            let mut fs = faces();
            fs[0] = StepFace::Ruled { patch: patch(), name: "ruled A".into() };
            let p = patch();
            fs.push(StepFace::RuledTrimmed { patch: p, boundary_st: vec![[0.1, 0.05], [0.9, 0.2], [0.6, 0.9], [0.2, 0.9]], name: "trim".into() });
            let s = step_string_at(&fs, unit, "x", 0).unwrap();
            ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
            let recs = records(&s);
            let ids: std::collections::BTreeSet<usize> = recs.iter().map(|r| r.0).collect();
            for (id, body) in &recs {
                let mut rest = body.as_str();
                while let Some(p) = rest.find('#') {
                    let digits: String = rest[p + 1..].chars().take_while(char::is_ascii_digit).collect();
                    if !digits.is_empty() && !body.contains("'Context #") {
                        let r: usize = digits.parse().unwrap();
                        assert!(ids.contains(&r), "#{id} refers to missing #{r}");
                    }
                    rest = &rest[p + 1..];
                }
            }
        }
    }

    #[test]
    fn poles_and_knots_exact() {
        let mut p = patch();
        p.poles_a[2] = [0.001_234_567_890_123_4, 1e-17, 123_456_789.123_456_78];
        p.knots = vec![0.0, 0.0, 0.0, 0.0, 0.4, 0.400_000_000_1, 1.0, 1.0, 1.0, 1.0];
        let s = step_string_at(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x", 0).unwrap();
        assert!(s.contains("(0.0012345678901234, 1.0E-17, 123456789.12345678)"), "{s}");
        assert!(s.contains("(0.0, 0.4, 0.4000000001, 1.0)"));
    }

    /// A quarter of the frustum of the right circular cone with radius 2 at z = 0 and
    /// 1 at z = 3, as a rational degree-(1, 2) face.
    fn quarter_cone() -> StepFace {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let arc = |r: f64, z: f64| vec![[r, 0.0, z], [r, r, z], [0.0, r, z]];
        StepFace::RationalRuled {
            degree: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            weights: vec![1.0, w, 1.0],
            poles_a: arc(2.0, 0.0),
            poles_b: arc(1.0, 3.0),
            name: "quarter cone".into(),
        }
    }

    #[test]
    fn rational_faces_are_complex_entities() {
        let s = step_string_at(&[quarter_cone()], LengthUnit::Millimetre, "x", 0).unwrap();
        ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
        let recs = records(&s);
        let surf: Vec<&String> = recs.iter().map(|r| &r.1).filter(|b| b.contains("RATIONAL_B_SPLINE_SURFACE")).collect();
        assert_eq!(surf.len(), 1, "{s}");
        let parts = complex_parts(surf[0]).unwrap();
        let part_names: Vec<&str> = parts.iter().map(|p| p.0.as_str()).collect();
        assert_eq!(
            part_names,
            [
                "BOUNDED_SURFACE",
                "B_SPLINE_SURFACE",
                "B_SPLINE_SURFACE_WITH_KNOTS",
                "GEOMETRIC_REPRESENTATION_ITEM",
                "RATIONAL_B_SPLINE_SURFACE",
                "REPRESENTATION_ITEM",
                "SURFACE"
            ]
        );
        assert!(parts[1].1.starts_with("1, 2, ((#"), "{}", parts[1].1);
        assert_eq!(parts[2].1, "(2, 2), (3, 3), (0.0, 1.0), (0.0, 1.0), .UNSPECIFIED.");
        assert_eq!(parts[4].1, "((1.0, 0.7071067811865476, 1.0), (1.0, 0.7071067811865476, 1.0))");
        // two rational arcs, two rulings (degree-1 B-splines, since they carry pcurves)
        let curves = recs.iter().filter(|r| r.1.contains("RATIONAL_B_SPLINE_CURVE")).count();
        assert_eq!(curves, 2);
        let n = names(&s);
        assert_eq!(n.iter().filter(|x| *x == "PCURVE").count(), 4);
        assert_eq!(n.iter().filter(|x| *x == "ADVANCED_FACE").count(), 1);
        // bad weights are typed errors
        let StepFace::RationalRuled { degree, knots, poles_a, poles_b, .. } = quarter_cone() else { unreachable!() };
        for weights in [vec![1.0, 0.0, 1.0], vec![1.0, 1.0], vec![1.0, f64::NAN, 1.0]] {
            let f = StepFace::RationalRuled { degree, knots: knots.clone(), weights, poles_a: poles_a.clone(), poles_b: poles_b.clone(), name: "w".into() };
            assert!(matches!(step_string(&[f], LengthUnit::Metre, "x"), Err(Error::Geometry(_) | Error::NonFinite(_))));
        }
    }

    #[test]
    fn reals_are_step_reals() {
        assert_eq!(real(1.0), "1.0");
        assert_eq!(real(-0.0), "0.0");
        assert_eq!(real(1e-7), "1.0E-7");
        assert_eq!(real(-2.5e20), "-2.5E20");
        assert_eq!(real(0.1), "0.1");
        assert_eq!(step_escape("a'b\\c"), "a''b\\\\c");
        assert_eq!(step_escape("Maß"), "Ma\\X2\\00DF\\X0\\");
        assert_eq!(iso8601_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(iso8601_utc(951_782_400), "2000-02-29T00:00:00Z");
    }

    #[test]
    fn trimmed_edges_are_exact() {
        let p = patch();
        let st = prepare_trim(&p, &[[0.1, 0.05], [0.9, 0.2], [0.9, 0.8], [0.3, 0.8], [0.3, 0.5]], "t").unwrap();
        let segs = ruled_segments(&p, &st).unwrap();
        for seg in &segs {
            let Some([pa, pb]) = seg.pcurve else { panic!() };
            let (a, b) = match &seg.geom {
                EdgeGeom::Straight => (0.0, 1.0),
                EdgeGeom::Spline { knots, .. } | EdgeGeom::Rational { knots, .. } => (knots[0], knots[knots.len() - 1]),
                EdgeGeom::Circle(_) => panic!("a ruled face gave a circular edge"),
            };
            for i in 0..=20 {
                let u = a + (b - a) * i as f64 / 20.0;
                let l = (u - a) / (b - a);
                let (s, t) = (pa[0] + l * (pb[0] - pa[0]), pa[1] + l * (pb[1] - pa[1]));
                let want = eval_patch(&p, s, t);
                let got = match &seg.geom {
                    EdgeGeom::Straight => [0, 1, 2].map(|k| seg.front[k] + l * (seg.back[k] - seg.front[k])),
                    EdgeGeom::Spline { degree, knots, poles } => eval_curve(*degree, knots, poles, u),
                    EdgeGeom::Rational { .. } | EdgeGeom::Circle(_) => panic!("polynomial patch gave a rational edge"),
                };
                assert!(dist(want, got) < 1e-12, "{want:?} vs {got:?}");
            }
        }
        // the slanted segment has degree k + 1
        assert!(segs.iter().any(|s| matches!(&s.geom, EdgeGeom::Spline { degree: 4, .. })));
    }

    #[test]
    fn untrimmed_boundary_is_the_input() {
        let p = patch();
        let rect = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let segs = ruled_segments(&p, &rect).unwrap();
        let spl: Vec<_> = segs
            .iter()
            .filter_map(|s| match &s.geom {
                EdgeGeom::Spline { knots, poles, .. } => Some((knots.clone(), poles.clone())),
                EdgeGeom::Straight | EdgeGeom::Rational { .. } | EdgeGeom::Circle(_) => None,
            })
            .collect();
        assert_eq!(spl.len(), 2);
        assert_eq!(spl[0], (p.knots.clone(), p.poles_b.clone()));
        assert_eq!(spl[1], (p.knots.clone(), p.poles_a.clone()));
    }

    #[test]
    fn neighbours_share_edges_and_cones_collapse() {
        let p = patch();
        let mut q = patch();
        q.poles_a = p.poles_b.clone();
        q.poles_b = p.poles_b.iter().map(|x| [x[0] + 1.0, x[1], x[2] - 0.5]).collect();
        let m = build_model(&[StepFace::Ruled { patch: p.clone(), name: "a".into() }, StepFace::Ruled { patch: q, name: "b".into() }]).unwrap();
        assert_eq!(m.edges.len(), 7);
        assert_eq!(m.edges.iter().filter(|e| e.pcurves.len() == 2).count(), 1);
        assert_eq!(m.shell.edges.len(), 7);
        // a cone: C_b is one point
        let mut c = patch();
        c.poles_b = vec![[5.0, 5.0, 5.0]; 6];
        let m = build_model(&[StepFace::Ruled { patch: c, name: "cone".into() }]).unwrap();
        assert_eq!(m.shell.faces[0].boundaries[0].len(), 3);
        assert!(step_string_at(&[StepFace::Ruled { patch: patch(), name: "c".into() }], LengthUnit::Millimetre, "x", 0).is_ok());
    }

    /// A plate 10 × 8 at z = 1 with rounded corners (radius 2, each quarter sampled
    /// at 24 steps, the straight sides at 4) and a round hole of radius 1 (96 steps).
    fn rounded_plate(arcs: bool) -> StepFace {
        use std::f64::consts::{FRAC_PI_2, TAU};
        let (w, h, r) = (10.0, 8.0, 2.0);
        let mut outline = Vec::new();
        let corners = [[w - r, r], [w - r, h - r], [r, h - r], [r, r]];
        for (k, c) in corners.iter().enumerate() {
            let t0 = -FRAC_PI_2 + FRAC_PI_2 * k as f64;
            for i in 0..24 {
                let t = t0 + FRAC_PI_2 * i as f64 / 24.0;
                outline.push([c[0] + r * t.cos(), c[1] + r * t.sin(), 1.0]);
            }
            // the straight side to the next corner
            let a = [c[0] + r * (t0 + FRAC_PI_2).cos(), c[1] + r * (t0 + FRAC_PI_2).sin()];
            let n = corners[(k + 1) % 4];
            let t1 = t0 + FRAC_PI_2;
            let b = [n[0] + r * t1.cos(), n[1] + r * t1.sin()];
            for i in 0..4 {
                let u = i as f64 / 4.0;
                outline.push([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), 1.0]);
            }
        }
        let hole = (0..96)
            .map(|i| {
                let t = TAU * i as f64 / 96.0;
                [4.0 + t.cos(), 4.0 + t.sin(), 1.0]
            })
            .collect();
        StepFace::Planar { outline, holes: vec![hole], arcs, name: "plate".into() }
    }

    #[test]
    fn planar_arcs_are_circle_edges() {
        let s = step_string_at(&[rounded_plate(true)], LengthUnit::Millimetre, "x", 0).unwrap();
        let n = names(&s);
        let count = |k: &str| n.iter().filter(|x| *x == k).count();
        // four fillets and the hole on CIRCLEs, four straight sides on LINEs
        assert_eq!(count("CIRCLE"), 5, "{s}");
        assert_eq!(count("LINE"), 4, "{s}");
        assert_eq!(count("EDGE_CURVE"), 9, "{s}");
        // the hole is one closed edge on one vertex
        assert_eq!(count("VERTEX_POINT"), 9, "{s}");
        for (_, b) in records(&s) {
            if let Some(("CIRCLE", args)) = simple(&b) {
                let r: f64 = args[2].parse().unwrap();
                assert!((r - 2.0).abs() < 1e-12 || (r - 1.0).abs() < 1e-12, "{b}");
            }
        }
        assert!(ruststep::parser::parse(&s).is_ok());
        // without arcs: one straight edge per sample
        let s = step_string_at(&[rounded_plate(false)], LengthUnit::Millimetre, "x", 0).unwrap();
        let n = names(&s);
        assert_eq!(n.iter().filter(|x| *x == "CIRCLE").count(), 0);
        assert_eq!(n.iter().filter(|x| *x == "EDGE_CURVE").count(), 4 * 28 + 96);
    }

    #[test]
    fn large_outlines_grow_linearly() {
        // an n-gon and a 4n-gon: vertex merging and edge sharing compare a bounded
        // number of candidates per vertex and edge, so four times the edges cost four
        // times the comparisons (a quadratic search would cost sixteen), and the file
        // grows by four
        let disc = |n: usize| {
            let outline: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    [a.cos(), a.sin(), 0.0]
                })
                .collect();
            vec![StepFace::Planar { outline, holes: Vec::new(), arcs: false, name: "disc".into() }]
        };
        let measure = |n: usize| {
            let faces = disc(n);
            let m = build_model(&faces).unwrap();
            assert_eq!(m.edges.len(), n);
            let s = step_string_at(&faces, LengthUnit::Millimetre, "x", 0).unwrap();
            assert_eq!(names(&s).iter().filter(|x| *x == "EDGE_CURVE").count(), n);
            (m.probes as f64, s.len() as f64)
        };
        let (p1, s1) = measure(1_250);
        let (p4, s4) = measure(5_000);
        assert!(p1 >= 1_250.0, "{p1} comparisons for 1250 edges: the count is not counting");
        assert!(p4 / p1 < 4.5, "comparisons grow {:.2}× for 4× the edges ({p1} → {p4})", p4 / p1);
        assert!(s4 / s1 < 4.5, "the file grows {:.2}× for 4× the edges", s4 / s1);
    }

    /// A cylinder of radius 2 about the z axis, or a cone with its apex at the origin.
    fn circ(semi_angle: f64) -> crate::circular::Circular {
        let radius = if semi_angle > 0.0 { 0.0 } else { 2.0 };
        crate::circular::Circular { origin: [0.0; 3], axis: [0.0, 0.0, 1.0], xdir: [1.0, 0.0, 0.0], radius, semi_angle }
    }

    fn kinds(segs: &[Segment]) -> String {
        segs.iter()
            .map(|s| match &s.geom {
                EdgeGeom::Straight => 'L',
                EdgeGeom::Circle(_) => 'C',
                EdgeGeom::Spline { degree: 3, .. } => 'S',
                EdgeGeom::Spline { .. } | EdgeGeom::Rational { .. } => '?',
            })
            .collect()
    }

    #[test]
    fn circular_loops_split_into_exact_runs() {
        use std::f64::consts::TAU;
        let c = circ(0.0);
        let ring = |uv: &[[f64; 2]]| {
            let pts: Vec<[f64; 3]> = uv.iter().map(|q| c.point(q[0], q[1])).collect();
            circular_ring(&c, &pts, uv, 1e-9, &PointSet::new(1e-9)).unwrap()
        };
        // a full turn with its seam: circle, seam, circle back, seam back
        let mut uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 0.0]).collect();
        uv.extend((0..3).map(|j| [TAU, j as f64]));
        uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 3.0]));
        uv.extend((0..3).map(|j| [0.0, 3.0 - j as f64]));
        let segs = ring(&uv);
        assert_eq!(kinds(&segs), "CLCL");
        let EdgeGeom::Circle(bottom) = &segs[0].geom else { unreachable!() };
        assert_eq!(bottom.axis, [0.0, 0.0, 1.0]);
        assert!(dist(segs[0].front, segs[0].back) < 1e-12 && (bottom.radius - 2.0).abs() < 1e-15);
        let EdgeGeom::Circle(top) = &segs[2].geom else { unreachable!() };
        assert_eq!(top.axis, [0.0, 0.0, -1.0]);
        // a whole circle, and one starting anywhere, with u jumping back by 2π at the
        // closing step
        let uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 1.0]).collect();
        assert_eq!(kinds(&ring(&uv)), "C");
        // a closed smooth curve: two splines; an extremum between two samples at one
        // height does not break it
        let uv: Vec<[f64; 2]> = (0..95)
            .map(|i| {
                let t = TAU * (i as f64 + 0.5) / 95.0;
                [1.0 + 0.3 * t.cos(), 1.0 + 0.5 * t.sin()]
            })
            .collect();
        assert_eq!(kinds(&ring(&uv)), "SS");
        // a pointed cone: apex, seam, base circle, seam
        let k = circ(0.4);
        let mut uv = vec![[0.0, 0.0]];
        uv.extend((1..4).map(|j| [TAU, j as f64]));
        uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 4.0]));
        uv.extend((0..4).map(|j| [0.0, 4.0 - j as f64]));
        let pts: Vec<[f64; 3]> = uv.iter().map(|q| k.point(q[0], q[1])).collect();
        let segs = circular_ring(&k, &pts, &uv, 1e-9, &PointSet::new(1e-9)).unwrap();
        assert_eq!(kinds(&segs), "LCL");
        assert_eq!(segs[0].front, [0.0; 3]);
        assert_eq!(segs[2].back, [0.0; 3]);
        // a corner in a free run breaks it
        let mut uv: Vec<[f64; 2]> = (0..=20).map(|i| [0.1 * i as f64, 0.1 * i as f64]).collect();
        uv.extend((1..20).map(|i| [2.0 - 0.1 * i as f64, 2.0 + 0.05 * i as f64]));
        uv.push([0.0, 2.5]);
        uv.push([0.0, 1.0]);
        let segs = ring(&uv);
        assert_eq!(kinds(&segs), "SSLL", "{:?}", segs.iter().map(|s| s.front).collect::<Vec<_>>());
    }

    #[test]
    fn circular_faces_write_their_surface_and_sense() {
        use std::f64::consts::TAU;
        let k = crate::circular::Circular { semi_angle: 0.25, radius: 1.0, ..circ(0.0) };
        let mut uv: Vec<[f64; 2]> = (0..96).map(|i| [TAU * i as f64 / 96.0, 0.0]).collect();
        uv.extend((0..2).map(|j| [TAU, 2.0 * j as f64]));
        uv.extend((0..96).map(|i| [TAU - TAU * i as f64 / 96.0, 4.0]));
        uv.extend((0..2).map(|j| [0.0, 4.0 - 2.0 * j as f64]));
        uv.reverse();
        let loops = vec![uv.iter().map(|q| k.point(q[0], q[1])).collect()];
        let face = StepFace::Circular { surface: k, same_sense: false, loops, loops_uv: vec![uv], name: "hole".into() };
        let s = step_string_at(&[face], LengthUnit::Millimetre, "x", 0).unwrap();
        ruststep::parser::parse(&s).unwrap_or_else(|e| panic!("{e}\n{s}"));
        assert!(s.contains("CONICAL_SURFACE('', #") && s.contains(", 1.0, 0.25);"), "{s}");
        assert!(s.contains("PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.)"), "{s}");
        let n = names(&s);
        assert_eq!(n.iter().filter(|x| *x == "EDGE_CURVE").count(), 3, "{s}");
        assert_eq!(n.iter().filter(|x| *x == "ORIENTED_EDGE").count(), 4, "{s}");
        let face = records(&s).into_iter().find(|r| r.1.starts_with("ADVANCED_FACE")).unwrap().1;
        assert!(face.ends_with(".F.)"), "{face}");
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let mut p = patch();
        p.knots[5] = 0.1;
        assert!(matches!(step_string(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
        let mut p = patch();
        p.poles_a[0][1] = f64::NAN;
        assert!(matches!(step_string(&[StepFace::Ruled { patch: p, name: "x".into() }], LengthUnit::Metre, "x"), Err(Error::NonFinite(_))));
        assert!(matches!(step_string(&[], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
        let bow = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9]], name: "bow".into() };
        assert!(matches!(step_string(&[bow], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
        let spike = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [0.5, 0.1], [0.3, 0.1], [0.3, 0.5]], name: "spike".into() };
        let err = step_string(&[spike], LengthUnit::Metre, "x");
        assert!(matches!(&err, Err(Error::Geometry(m)) if m.contains("folds back")), "{err:?}");
        // the same spike, cleaned, is the triangle it surrounds
        let cleaned = clean_trim(&patch(), &[[0.1, 0.1], [0.5, 0.1], [0.3, 0.1], [0.3, 0.1], [0.3, 0.5]]);
        assert_eq!(cleaned, vec![[0.1, 0.1], [0.3, 0.1], [0.3, 0.5]]);
        let spike = StepFace::RuledTrimmed { patch: patch(), boundary_st: cleaned, name: "cleaned".into() };
        assert!(step_string(&[spike], LengthUnit::Metre, "x").is_ok());
        let outside = StepFace::RuledTrimmed { patch: patch(), boundary_st: vec![[0.1, 0.1], [1.5, 0.1], [0.3, 0.5]], name: "outside".into() };
        let err = step_string(&[outside], LengthUnit::Metre, "x");
        assert!(matches!(&err, Err(Error::Geometry(m)) if m.contains("outside")), "{err:?}");
        let off =
            StepFace::Planar { outline: vec![[0.0; 3], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5], [0.0, 1.0, 0.0]], holes: Vec::new(), arcs: false, name: "p".into() };
        assert!(matches!(step_string(&[off], LengthUnit::Metre, "x"), Err(Error::Geometry(_))));
    }
}
