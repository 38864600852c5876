//! DXF export of a [`FlatPattern`], for laser, plasma and water-jet cutting.
//!
//! The file is ASCII DXF, version R2000 (AC1015), written with the `dxf` crate:
//!
//! | layer | colour | content |
//! |---|---|---|
//! | `OUTLINE` | 7 (white/black) | each piece's outline and each hole, as a closed `LWPOLYLINE`, or a `CIRCLE` |
//! | `BEND` | 1 (red), line type `DASHED` (6 mm dashes) | bend lines as `LINE` (with [`DxfOptions::bend_layer`]) |
//! | `BEND_UP` | 1 (red), `DASHED` | sheet-metal bend centre lines bent towards the viewer, as `LINE` |
//! | `BEND_DOWN` | 5 (blue), `DASHED` | bend centre lines bent away from the viewer |
//! | `BEND_ZONE` | 8 (grey) | the tangent lines where a bend zone starts and ends |
//! | `SEAM` | 4 (cyan) | joins between pieces of one smooth surface (not a place to bend) |
//! | `LABEL` | 3 (green) | piece labels, and each bend's "UP 90° R2.4 K0.47" along its line, as `TEXT` (with [`DxfOptions::labels`]) |
//! | `LEGEND` | 7 | a nested layout's legend beside it ("P1 ×2: segment 2+segment 5 — 120.0 × 40.0 mm"), as `TEXT` (with [`DxfOptions::labels`]) |
//! | `DIMENSIONS` | 2 (yellow) | each piece's overall width and height: dimension and extension `LINE`s and a `TEXT` |
//! | `SHEET` | 8 (grey) | the stock sheets' frames, as `LINE`s (not cut: no closed polyline on `OUTLINE`) |
//!
//! The last three come from [`Annotations`] ([`crate::nest`]): [`write_dxf`] alone
//! writes none of them. Each layer is in the table only when something is on it.
//!
//! The marking layers ([`crate::pattern::Marking`]) are written when the pattern has
//! such lines and [`DxfOptions::bend_layer`] is set.
//!
//! Holes are on `OUTLINE` too, since CAM software cuts what is on that layer.
//! Outlines are written counter-clockwise and holes clockwise (reversed where
//! the input runs the other way), so the signed areas of all polylines of a
//! piece add up to [`FlatPiece::area`].
//!
//! The header carries the unit: `$INSUNITS` (4 mm, 6 m, 1 inch, 0 unitless) and
//! `$MEASUREMENT` (0 imperial for inches, 1 metric otherwise).
//!
//! Precision: the `dxf` crate formats reals with 12 fixed decimals, which
//! rounds coordinates (absolute error up to 5e-13, so a 0.1 mm part in metres
//! would lose relative accuracy). This writer rewrites every polyline vertex and
//! bend-line end point with the shortest decimal that reads back to the same
//! `f64`, so vertex coordinates in the file are bit-exact.
//!
//! The crate also leaves the symbol-table heads without a handle; the same
//! post-processing pass adds them, so ezdxf's audit finds nothing to fix.
//!
//! The outline polygons are written as given: sampling curved edges (the
//! chord tolerance) is the caller's business. A piece whose loops sample exact
//! curves ([`FlatPiece::exact_arcs`], CAD input) is written with its arcs
//! ([`crate::arcs::recognize`]): a loop that is one circle as a `CIRCLE` (centre
//! and radius), any other loop as a closed `LWPOLYLINE` of its span end points
//! (collinear runs merged), each arc as the bulge `tan(θ/4)` on the vertex that
//! starts it (θ its signed sweep, positive counter-clockwise; arcs over a half
//! turn split in two, so |bulge| ≤ 1). Bulges and circle centres and radii are
//! rewritten with full precision like the vertices; the signed areas of a piece's
//! loops (a `CIRCLE` hole counting negative) add up to [`FlatPiece::area`].
use crate::error::{Error, Result};
use crate::geom::signed_area;
use crate::io::atomic::write_atomic;
use crate::io::svg::{check_finite, label_anchor};
use crate::mesh::LengthUnit;
use crate::pattern::{Annotations, FlatPattern, FlatPiece, Marking, MarkingKind};
use ::dxf::entities::{Circle, Entity, EntityType, Line, LwPolyline, Text};
use ::dxf::enums::{AcadVersion, DrawingUnits, HorizontalTextJustification, Units, VerticalTextJustification};
use ::dxf::tables::{Layer, LineType};
use ::dxf::{Color, Drawing, LwPolylineVertex, Point};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};

/// Layer of outlines and holes (what gets cut).
pub const LAYER_OUTLINE: &str = "OUTLINE";
/// Layer of bend lines.
pub const LAYER_BEND: &str = "BEND";
/// Layer of piece labels.
pub const LAYER_LABEL: &str = "LABEL";
/// Layer of a nested layout's legend.
pub const LAYER_LEGEND: &str = "LEGEND";
/// Layer of the pieces' overall dimensions.
pub const LAYER_DIMENSIONS: &str = "DIMENSIONS";
/// Layer of the stock sheets' frames.
pub const LAYER_SHEET: &str = "SHEET";

/// The layer of a marking kind.
pub fn marking_layer(kind: MarkingKind) -> &'static str {
    match kind {
        MarkingKind::BendUp => "BEND_UP",
        MarkingKind::BendDown => "BEND_DOWN",
        MarkingKind::BendZone => "BEND_ZONE",
        MarkingKind::Seam => "SEAM",
    }
}

/// What to write besides the cut outlines.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DxfOptions {
    /// write bend lines as `LINE` entities on layer `BEND`; default `true`
    pub bend_layer: bool,
    /// write piece labels as `TEXT` entities on layer `LABEL`; default `true`
    pub labels: bool,
}

impl Default for DxfOptions {
    fn default() -> Self {
        DxfOptions { bend_layer: true, labels: true }
    }
}

/// Write `pattern` as DXF (R2000, ASCII) to `path`, atomically.
///
/// # Errors
/// As [`dxf_bytes`], and [`Error::Output`] naming the file when it cannot be written.
pub fn write_dxf(path: &Path, pattern: &FlatPattern, opts: &DxfOptions) -> Result<()> {
    write_dxf_annotated(path, pattern, &Annotations::default(), opts)
}

/// Write `pattern` with a nested layout's `annotations` (legend, dimensions, sheet
/// frames) as DXF to `path`, atomically.
///
/// # Errors
/// As [`write_dxf`].
pub fn write_dxf_annotated(path: &Path, pattern: &FlatPattern, annotations: &Annotations, opts: &DxfOptions) -> Result<()> {
    let bytes = dxf_bytes_annotated(pattern, annotations, opts).map_err(|e| match e {
        Error::Output { path: p, reason } if p.as_os_str().is_empty() => Error::Output { path: path.to_path_buf(), reason },
        e => e,
    })?;
    write_atomic(path, &bytes)
}

/// Render `pattern` as the bytes of an ASCII DXF file (R2000).
///
/// # Errors
/// [`Error::NonFinite`] for a NaN or infinite coordinate; [`Error::Geometry`]
/// for an outline or hole with fewer than 3 points; [`Error::Output`] (with an
/// empty path) if the `dxf` crate fails to serialise the drawing.
pub fn dxf_bytes(pattern: &FlatPattern, opts: &DxfOptions) -> Result<Vec<u8>> {
    dxf_bytes_annotated(pattern, &Annotations::default(), opts)
}

/// [`dxf_bytes`] with a nested layout's `annotations`: the legend on `LEGEND` beside
/// the pieces (with [`DxfOptions::labels`]), each piece's dimensions on `DIMENSIONS`,
/// the sheets' frames on `SHEET`.
///
/// # Errors
/// As [`dxf_bytes`].
pub fn dxf_bytes_annotated(pattern: &FlatPattern, annotations: &Annotations, opts: &DxfOptions) -> Result<Vec<u8>> {
    check_finite(pattern)?;
    for (i, piece) in pattern.pieces.iter().enumerate() {
        if piece.outline.len() < 3 {
            return Err(Error::Geometry(format!("flat pattern piece {i}: outline has {} points, a closed outline needs at least 3", piece.outline.len())));
        }
        if let Some(j) = piece.holes.iter().position(|h| h.len() < 3) {
            return Err(Error::Geometry(format!("flat pattern piece {i}: hole {j} has {} points, a closed loop needs at least 3", piece.holes[j].len())));
        }
    }

    let mut drawing = Drawing::new();
    set_header(&mut drawing, pattern);
    if !annotations.is_empty() {
        // the extents a CAD program zooms to hold the dimensions, frames and legend too
        if let Some((lo0, hi0)) = layout_bbox(pattern, annotations) {
            let g = if annotations.dimensions { annotations.gap } else { 0.0 };
            let mut hi = hi0;
            let mut lo = [lo0[0] - g, lo0[1] - g];
            if opts.labels && !annotations.legend.is_empty() {
                let lines = legend_lines(pattern, annotations);
                let (x, top, height) = legend_place(lo0, hi0, lines.len());
                let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
                hi[0] = hi[0].max(x + 0.6 * chars * height);
                lo[1] = lo[1].min(top - 1.5 * height * lines.len() as f64);
            }
            drawing.header.minimum_drawing_extents = Point::new(lo[0], lo[1], 0.0);
            drawing.header.maximum_drawing_extents = Point::new(hi[0], hi[1], 0.0);
        }
    }
    let kinds: Vec<MarkingKind> = [MarkingKind::BendUp, MarkingKind::BendDown, MarkingKind::BendZone, MarkingKind::Seam]
        .into_iter()
        .filter(|k| pattern.pieces.iter().any(|p| p.markings.iter().any(|m| m.kind == *k)))
        .collect();
    add_tables(&mut drawing, opts, dash_length(pattern), if opts.bend_layer { &kinds } else { &[] });
    let dims: Vec<Vec<crate::pattern::Dimension>> = if annotations.dimensions {
        pattern.pieces.iter().map(|p| crate::pattern::piece_dimensions(p, annotations.gap, pattern.unit)).collect()
    } else {
        Vec::new()
    };
    let legend = opts.labels && !annotations.legend.is_empty();
    for (used, name, color) in
        [(dims.iter().any(|d| !d.is_empty()), LAYER_DIMENSIONS, 2), (legend, LAYER_LEGEND, 7), (!annotations.sheets.is_empty(), LAYER_SHEET, 8)]
    {
        if used {
            drawing.add_layer(Layer {
                name: name.to_string(),
                color: Color::from_index(color),
                line_type_name: "CONTINUOUS".to_string(),
                ..Default::default()
            });
        }
    }

    // coordinates in the order the crate writes them, to restore full precision afterwards
    let mut exact: VecDeque<(u16, f64)> = VecDeque::new();
    let text_height = 0.02 * extent(pattern);
    for piece in &pattern.pieces {
        if piece.exact_arcs {
            let (outline, holes) = piece.contours();
            add_contour(&mut drawing, &mut exact, &outline, true);
            for h in &holes {
                add_contour(&mut drawing, &mut exact, h, false);
            }
        } else {
            add_ring(&mut drawing, &mut exact, &piece.outline, true);
            for h in &piece.holes {
                add_ring(&mut drawing, &mut exact, h, false);
            }
        }
        if opts.bend_layer {
            for b in &piece.bend_lines {
                let mut e = Entity::new(EntityType::Line(Line::new(Point::new(b[0][0], b[0][1], 0.0), Point::new(b[1][0], b[1][1], 0.0))));
                e.common.layer = LAYER_BEND.to_string();
                drawing.add_entity(e);
                exact.extend([(10, b[0][0]), (20, b[0][1]), (11, b[1][0]), (21, b[1][1])]);
            }
        }
        if opts.bend_layer {
            for m in &piece.markings {
                let b = m.line;
                let mut e = Entity::new(EntityType::Line(Line::new(Point::new(b[0][0], b[0][1], 0.0), Point::new(b[1][0], b[1][1], 0.0))));
                e.common.layer = marking_layer(m.kind).to_string();
                drawing.add_entity(e);
                exact.extend([(10, b[0][0]), (20, b[0][1]), (11, b[1][0]), (21, b[1][1])]);
                if opts.labels {
                    add_marking_text(&mut drawing, m, text_height);
                }
            }
        }
        if opts.labels {
            add_label(&mut drawing, piece, text_height);
        }
    }
    for d in dims.iter().flatten() {
        for l in std::iter::once(&d.line).chain(d.extensions.iter()) {
            add_line(&mut drawing, &mut exact, *l, LAYER_DIMENSIONS);
        }
        add_text_on(&mut drawing, LAYER_DIMENSIONS, d.at, d.height, d.angle_deg, &d.text, false);
    }
    for [lo, hi] in &annotations.sheets {
        let c = [*lo, [hi[0], lo[1]], *hi, [lo[0], hi[1]]];
        for k in 0..4 {
            add_line(&mut drawing, &mut exact, [c[k], c[(k + 1) % 4]], LAYER_SHEET);
        }
    }
    if legend {
        add_legend(&mut drawing, pattern, annotations);
    }

    let mut buf: Vec<u8> = Vec::new();
    drawing.save(&mut buf).map_err(|e| Error::Output { path: PathBuf::new(), reason: format!("DXF serialisation failed: {e}") })?;
    // Should the crate's output ever not be in the expected shape, keep it as
    // written (12 decimals) rather than risk a corrupt file.
    Ok(post_process(&buf, exact).unwrap_or(buf))
}

fn set_header(drawing: &mut Drawing, pattern: &FlatPattern) {
    let h = &mut drawing.header;
    h.version = AcadVersion::R2000;
    let (ins, measurement) = match pattern.unit {
        LengthUnit::Millimetre => (Units::Millimeters, DrawingUnits::Metric),
        LengthUnit::Metre => (Units::Meters, DrawingUnits::Metric),
        LengthUnit::Inch => (Units::Inches, DrawingUnits::English),
        LengthUnit::Centimetre => (Units::Centimeters, DrawingUnits::Metric),
        LengthUnit::Foot => (Units::Feet, DrawingUnits::English),
        LengthUnit::Unitless => (Units::Unitless, DrawingUnits::Metric),
    };
    h.default_drawing_units = ins;
    h.drawing_units = measurement;
    if let Some((lo, hi)) = pattern_bbox(pattern) {
        h.minimum_drawing_extents = Point::new(lo[0], lo[1], 0.0);
        h.maximum_drawing_extents = Point::new(hi[0], hi[1], 0.0);
    }
}

/// Dash length of the `DASHED` line type: 6 mm on paper at true size, or 2 %
/// of the pattern's size when the unit is not physical.
fn dash_length(pattern: &FlatPattern) -> f64 {
    match pattern.unit {
        LengthUnit::Inch | LengthUnit::Foot => 0.25 / pattern.unit.factor_to(LengthUnit::Inch).unwrap_or(1.0),
        LengthUnit::Unitless => 0.02 * extent(pattern),
        u => 6.0 / u.millimetres().unwrap_or(1.0),
    }
}

fn add_tables(drawing: &mut Drawing, opts: &DxfOptions, dash: f64, markings: &[MarkingKind]) {
    let layer = |name: &str, color: u8, line_type: &str| Layer {
        name: name.to_string(),
        color: Color::from_index(color),
        line_type_name: line_type.to_string(),
        ..Default::default()
    };
    drawing.add_layer(layer(LAYER_OUTLINE, 7, "CONTINUOUS"));
    if opts.bend_layer {
        // A simple dash-space pattern, in drawing units ($LTSCALE stays 1). The
        // per-element codes 74/75 are left out: the crate would write them
        // grouped after all the 49s instead of interleaved; without them the
        // record has the plain R12 form every reader accepts.
        drawing.add_line_type(LineType {
            name: "DASHED".to_string(),
            description: "Dashed __ __ __".to_string(),
            element_count: 2,
            total_pattern_length: 1.5 * dash,
            dash_dot_space_lengths: vec![dash, -0.5 * dash],
            ..Default::default()
        });
        drawing.add_layer(layer(LAYER_BEND, 1, "DASHED"));
        for k in markings {
            let (color, line_type) = match k {
                MarkingKind::BendUp => (1, "DASHED"),
                MarkingKind::BendDown => (5, "DASHED"),
                MarkingKind::BendZone => (8, "CONTINUOUS"),
                MarkingKind::Seam => (4, "CONTINUOUS"),
            };
            drawing.add_layer(layer(marking_layer(*k), color, line_type));
        }
    }
    if opts.labels {
        drawing.add_layer(layer(LAYER_LABEL, 3, "CONTINUOUS"));
    }
}

/// Add one closed ring; `ccw` is the orientation wanted in the file.
fn add_ring(drawing: &mut Drawing, exact: &mut VecDeque<(u16, f64)>, ring: &[[f64; 2]], ccw: bool) {
    let mut pts: Vec<[f64; 2]> = ring.to_vec();
    if (signed_area(&pts) > 0.0) != ccw {
        pts.reverse();
    }
    let mut poly = LwPolyline::default();
    poly.set_is_closed(true);
    poly.vertices = pts.iter().map(|p| LwPolylineVertex { x: p[0], y: p[1], ..Default::default() }).collect();
    let mut e = Entity::new(EntityType::LwPolyline(poly));
    e.common.layer = LAYER_OUTLINE.to_string();
    drawing.add_entity(e);
    for p in &pts {
        exact.extend([(10, p[0]), (20, p[1])]);
    }
}

/// Add one closed loop with its arcs ([`crate::arcs::Contour`]); `ccw` is the
/// orientation wanted in the file (a whole circle is a `CIRCLE`, which has none).
fn add_contour(drawing: &mut Drawing, exact: &mut VecDeque<(u16, f64)>, contour: &crate::arcs::Contour, ccw: bool) {
    if let Some(c) = contour.circle() {
        let circle = Circle { center: Point::new(c.centre[0], c.centre[1], 0.0), radius: c.radius, ..Default::default() };
        let mut e = Entity::new(EntityType::Circle(circle));
        e.common.layer = LAYER_OUTLINE.to_string();
        drawing.add_entity(e);
        exact.extend([(10, c.centre[0]), (20, c.centre[1]), (40, c.radius)]);
        return;
    }
    let reversed;
    let contour = if (contour.signed_area() > 0.0) != ccw {
        reversed = contour.reversed();
        &reversed
    } else {
        contour
    };
    let spans = contour.split_arcs(std::f64::consts::PI);
    let mut poly = LwPolyline { vertices: Vec::with_capacity(spans.len()), ..Default::default() };
    poly.set_is_closed(true);
    for s in &spans {
        let bulge = s.arc.map_or(0.0, |a| (0.25 * a.sweep).tan());
        poly.vertices.push(LwPolylineVertex { x: s.a[0], y: s.a[1], bulge, ..Default::default() });
        exact.extend([(10, s.a[0]), (20, s.a[1])]);
        if bulge != 0.0 {
            exact.push_back((42, bulge));
        }
    }
    let mut e = Entity::new(EntityType::LwPolyline(poly));
    e.common.layer = LAYER_OUTLINE.to_string();
    drawing.add_entity(e);
}

fn add_label(drawing: &mut Drawing, piece: &FlatPiece, text_height: f64) {
    if piece.label.is_empty() {
        return;
    }
    let Some((at, height)) = piece_label_place(piece, text_height) else { return };
    add_text(drawing, at, height, 0.0, &piece.label);
}

/// Where a piece's label goes and its height, at most `cap`: clear of the piece's
/// lines ([`FlatPiece::label_fit`]), or where that finds no spot, on the most central
/// free horizontal run ([`label_anchor`]) at most a quarter of the box's smaller side
/// high.
pub(crate) fn piece_label_place(piece: &FlatPiece, cap: f64) -> Option<([f64; 2], f64)> {
    let chars = piece.label.chars().count().max(1);
    if let Some(r) = piece.label_fit(chars, cap) {
        return Some(r);
    }
    let (at, run) = label_anchor(piece)?;
    let quarter = piece.bbox().map_or(f64::INFINITY, |(lo, hi)| 0.25 * (hi[0] - lo[0]).min(hi[1] - lo[1]));
    let height = cap.min(run / (0.8 * chars as f64)).min(quarter);
    (height > 0.0 && height.is_finite()).then_some((at, height))
}

/// A centred `TEXT` on layer `LABEL` at `at`, turned by `rotation` degrees.
fn add_text(drawing: &mut Drawing, at: [f64; 2], height: f64, rotation: f64, value: &str) {
    add_text_on(drawing, LAYER_LABEL, at, height, rotation, value, false);
}

/// A `TEXT` on `layer` at `at`, turned by `rotation` degrees: its middle at `at`, or
/// with `left` its left end's middle.
fn add_text_on(drawing: &mut Drawing, layer: &str, at: [f64; 2], height: f64, rotation: f64, value: &str, left: bool) {
    let location = Point::new(at[0], at[1], 0.0);
    let text = Text {
        location: location.clone(),
        second_alignment_point: location,
        text_height: height,
        rotation,
        value: value.replace(['\r', '\n'], " "),
        horizontal_text_justification: if left { HorizontalTextJustification::Left } else { HorizontalTextJustification::Center },
        vertical_text_justification: VerticalTextJustification::Middle,
        ..Default::default()
    };
    let mut e = Entity::new(EntityType::Text(text));
    e.common.layer = layer.to_string();
    drawing.add_entity(e);
}

/// A `LINE` on `layer`, its end points kept for the full-precision pass.
fn add_line(drawing: &mut Drawing, exact: &mut VecDeque<(u16, f64)>, b: [[f64; 2]; 2], layer: &str) {
    let mut e = Entity::new(EntityType::Line(Line::new(Point::new(b[0][0], b[0][1], 0.0), Point::new(b[1][0], b[1][1], 0.0))));
    e.common.layer = layer.to_string();
    drawing.add_entity(e);
    exact.extend([(10, b[0][0]), (20, b[0][1]), (11, b[1][0]), (21, b[1][1])]);
}

/// The legend on `LEGEND`: a heading and one line per kind of piece, left-aligned in
/// a column right of the layout (its sheets included), from its top down.
fn add_legend(drawing: &mut Drawing, pattern: &FlatPattern, annotations: &Annotations) {
    let Some((lo, hi)) = layout_bbox(pattern, annotations) else { return };
    let lines = legend_lines(pattern, annotations);
    let (x, top, height) = legend_place(lo, hi, lines.len());
    for (k, line) in lines.iter().enumerate() {
        add_text_on(drawing, LAYER_LEGEND, [x, top - (k as f64 + 0.5) * 1.5 * height], height, 0.0, line, true);
    }
}

/// The legend's text lines: a heading, then one per kind of piece.
pub(crate) fn legend_lines(pattern: &FlatPattern, annotations: &Annotations) -> Vec<String> {
    let n: usize = annotations.legend.iter().map(|l| l.quantity).sum();
    let kinds = annotations.legend.len();
    let plural = |k: usize, word: &str| if k == 1 { format!("1 {word}") } else { format!("{k} {word}s") };
    let mut lines = vec![format!("LEGEND: {}, {} (unit {})", plural(n, "piece"), plural(kinds, "kind"), crate::pattern::unit_name(pattern.unit))];
    lines.extend(annotations.legend.iter().map(|l| l.text(pattern.unit)));
    lines
}

/// Where a legend of `n` lines goes beside the layout `lo..hi`: the column's left
/// edge, its top and the text height (2 % of the layout's larger side, smaller when
/// the lines would run past its height).
pub(crate) fn legend_place(lo: [f64; 2], hi: [f64; 2], n: usize) -> (f64, f64, f64) {
    let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let ext = if ext > 0.0 && ext.is_finite() { ext } else { 1.0 };
    let height = (0.02 * ext).min((hi[1] - lo[1]).max(0.2 * ext) / (1.5 * n.max(1) as f64));
    (hi[0] + 0.05 * ext, hi[1], height)
}

/// The bounding box of the pieces and the sheets' frames.
pub(crate) fn layout_bbox(pattern: &FlatPattern, annotations: &Annotations) -> Option<([f64; 2], [f64; 2])> {
    let mut r = pattern_bbox(pattern);
    for f in &annotations.sheets {
        for p in f {
            r = Some(match r {
                None => (*p, *p),
                Some((lo, hi)) => ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]),
            });
        }
    }
    r
}

/// A marking's text along its line, beside its middle (so the line does not strike
/// it through), on layer `LABEL`.
fn add_marking_text(drawing: &mut Drawing, m: &Marking, text_height: f64) {
    if m.text.is_empty() {
        return;
    }
    let chars = m.text.chars().count().max(1) as f64;
    let height = text_height.min(m.length() / (0.8 * chars));
    if !(height > 0.0 && height.is_finite()) {
        return;
    }
    let Some((at, u)) = m.text_placement(height) else { return };
    add_text(drawing, at, height, u[1].atan2(u[0]).to_degrees(), &m.text);
}

fn pattern_bbox(pattern: &FlatPattern) -> Option<([f64; 2], [f64; 2])> {
    let mut r: Option<([f64; 2], [f64; 2])> = None;
    for p in pattern.pieces.iter().flat_map(|p| p.outline.iter().chain(p.bend_lines.iter().flatten())) {
        r = Some(match r {
            None => (*p, *p),
            Some((lo, hi)) => ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]),
        });
    }
    r
}

fn extent(pattern: &FlatPattern) -> f64 {
    match pattern_bbox(pattern) {
        Some((lo, hi)) if hi[0] - lo[0] > 0.0 || hi[1] - lo[1] > 0.0 => (hi[0] - lo[0]).max(hi[1] - lo[1]),
        _ => 1.0,
    }
}

/// The shortest decimal that reads back as `v`, always with a decimal point
/// (`None` when that would be unreasonably long for a DXF line).
fn full_precision(v: f64) -> Option<String> {
    let mut s = if v == 0.0 { "0".to_string() } else { format!("{v}") };
    if !s.contains('.') {
        s.push_str(".0");
    }
    (s.len() <= 40).then_some(s)
}

/// Post-process the crate's ASCII DXF `buf`:
///
/// * rewrite the coordinate values of `LWPOLYLINE` (and its bulges), `LINE` and
///   `CIRCLE` (centre and radius) entities in the ENTITIES section with the exact
///   values in `exact` (given in file order);
/// * give each symbol-table head (`0 TABLE`) a handle and a null owner, which
///   the crate leaves out (ezdxf's audit would otherwise report "invalid table
///   head handle" fixes), taking fresh handles from `$HANDSEED` and bumping it.
///
/// `None` when the file does not have the expected shape (the caller then keeps
/// the crate's output as is).
fn post_process(buf: &[u8], mut exact: VecDeque<(u16, f64)>) -> Option<Vec<u8>> {
    let text = std::str::from_utf8(buf).ok()?;
    let body = text.strip_suffix("\r\n")?;
    let lines: Vec<&str> = body.split("\r\n").collect();
    if !lines.len().is_multiple_of(2) {
        return None;
    }
    let pairs: Vec<(i32, &str, &str)> = lines.chunks_exact(2).map(|p| p[0].trim().parse().ok().map(|c| (c, p[0], p[1]))).collect::<Option<_>>()?;

    // fresh handles for the table heads
    let seed_at = pairs.iter().position(|&(c, _, v)| c == 9 && v == "$HANDSEED")? + 1;
    let seed = u64::from_str_radix(pairs.get(seed_at)?.2.trim(), 16).ok()?;
    let n_tables = pairs.iter().filter(|&&(c, _, v)| c == 0 && v == "TABLE").count() as u64;
    let mut next_handle = seed;

    let mut out = String::with_capacity(buf.len() + buf.len() / 8);
    let (mut in_entities, mut prev, mut entity) = (false, (-1, ""), "");
    for (idx, &(code, code_s, value)) in pairs.iter().enumerate() {
        let mut new_value: Option<String> = None;
        if idx == seed_at {
            new_value = Some(format!("{:X}", seed + n_tables));
        }
        if code == 0 {
            entity = value;
            if value == "ENDSEC" {
                in_entities = false;
            }
        } else {
            if code == 2 && prev == (0, "SECTION") {
                in_entities = value == "ENTITIES";
            }
            let exact_code = match entity {
                "LWPOLYLINE" => matches!(code, 10 | 20 | 42),
                "LINE" => matches!(code, 10 | 20 | 11 | 21),
                "CIRCLE" => matches!(code, 10 | 20 | 40),
                _ => false,
            };
            if in_entities && exact_code {
                let (want_code, v) = exact.pop_front()?;
                let written: f64 = value.trim().parse().ok()?;
                if i32::from(want_code) != code || (written - v).abs() > 1e-9 * v.abs().max(1.0) {
                    return None;
                }
                new_value = full_precision(v);
            }
        }
        out.push_str(code_s);
        out.push_str("\r\n");
        out.push_str(new_value.as_deref().unwrap_or(value));
        out.push_str("\r\n");
        if code == 2 && prev == (0, "TABLE") {
            out.push_str(&format!("  5\r\n{next_handle:X}\r\n330\r\n0\r\n"));
            next_handle += 1;
        }
        prev = (code, value);
    }
    (exact.is_empty() && next_handle == seed + n_tables).then(|| out.into_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern() -> FlatPattern {
        let n = 37;
        let hole: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                [0.3 + 0.1 * a.cos(), 0.2 + 0.1 * a.sin()]
            })
            .collect(); // counter-clockwise on purpose: the writer reverses it
        FlatPattern {
            pieces: vec![FlatPiece {
                outline: vec![[0.0, 0.0], [0.7, 0.0], [1.0 / 3.0, 0.4], [0.0, 0.4]],
                holes: vec![hole],
                bend_lines: vec![[[0.1, 0.0], [std::f64::consts::FRAC_1_SQRT_2 / 7.0, 0.4]]],
                label: "P1 Ä<1>".to_string(),
                exact_arcs: false,
                markings: Vec::new(),
            }],
            unit: LengthUnit::Metre,
        }
    }

    #[test]
    fn coordinates_read_back_bit_exact() -> Result<()> {
        let p = pattern();
        let bytes = dxf_bytes(&p, &DxfOptions::default())?;
        let d = Drawing::load(&mut bytes.as_slice()).map_err(|e| Error::Geometry(e.to_string()))?;
        assert_eq!(d.header.version, AcadVersion::R2000);
        assert_eq!(d.header.default_drawing_units, Units::Meters);
        let mut polys = vec![];
        let mut lines = vec![];
        let mut texts = vec![];
        for e in d.entities() {
            match &e.specific {
                EntityType::LwPolyline(pl) => {
                    assert_eq!(e.common.layer, LAYER_OUTLINE);
                    assert!(pl.is_closed());
                    polys.push(pl.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>());
                }
                EntityType::Line(l) => {
                    assert_eq!(e.common.layer, LAYER_BEND);
                    lines.push([[l.p1.x, l.p1.y], [l.p2.x, l.p2.y]]);
                }
                EntityType::Text(t) => {
                    assert_eq!(e.common.layer, LAYER_LABEL);
                    texts.push(t.value.clone());
                }
                _ => {}
            }
        }
        assert_eq!(polys.len(), 2);
        let bits = |v: &[[f64; 2]]| v.iter().map(|p| (p[0].to_bits(), p[1].to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&polys[0]), bits(&p.pieces[0].outline));
        let mut hole = p.pieces[0].holes[0].clone();
        hole.reverse();
        assert_eq!(bits(&polys[1]), bits(&hole));
        assert!(signed_area(&polys[1]) < 0.0);
        assert_eq!(bits(&lines[0]), bits(&p.pieces[0].bend_lines[0]));
        let total: f64 = polys.iter().map(|r| signed_area(r)).sum();
        assert!((total - p.pieces[0].area()).abs() <= 1e-15 * p.pieces[0].area());
        assert_eq!(texts, vec!["P1 Ä<1>".to_string()]);
        Ok(())
    }

    /// `ceil(|t1 − t0| / (2π/96))` equal steps of the circle (c, r), both ends.
    fn arc_pts(c: [f64; 2], r: f64, t0: f64, t1: f64) -> Vec<[f64; 2]> {
        let n = ((t1 - t0).abs() / (std::f64::consts::TAU / 96.0)).ceil() as usize;
        (0..=n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as f64 / n as f64;
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            })
            .collect()
    }

    /// A slot (two half circles of radius 0.1 joined by lines 0.5 long) with a
    /// sampled round hole: a piece of exact arcs.
    fn slot_piece() -> FlatPiece {
        use std::f64::consts::PI;
        let mut outline = arc_pts([0.5, 0.0], 0.1, -PI / 2.0, PI / 2.0);
        outline.extend(arc_pts([0.0, 0.0], 0.1, PI / 2.0, 1.5 * PI));
        let mut hole = arc_pts([0.25, 0.0], 0.05, 0.0, std::f64::consts::TAU);
        hole.pop();
        FlatPiece { outline, holes: vec![hole], label: "slot".into(), exact_arcs: true, ..Default::default() }
    }

    #[test]
    fn exact_arcs_are_bulges_and_circles() -> Result<()> {
        use std::f64::consts::PI;
        let piece = slot_piece();
        let want = PI * 0.01 + 2.0 * 0.1 * 0.5 - PI * 0.0025;
        assert!((piece.area() - want).abs() <= 1e-15, "{} vs {want}", piece.area());
        let p = FlatPattern { pieces: vec![piece.clone()], unit: LengthUnit::Metre };
        let bytes = dxf_bytes(&p, &DxfOptions::default())?;
        let d = Drawing::load(&mut bytes.as_slice()).map_err(|e| Error::Geometry(e.to_string()))?;
        let (mut polys, mut circles) = (vec![], vec![]);
        for e in d.entities() {
            match &e.specific {
                EntityType::LwPolyline(pl) => polys.push(pl.vertices.clone()),
                EntityType::Circle(c) => {
                    assert_eq!(e.common.layer, LAYER_OUTLINE);
                    circles.push(c.clone());
                }
                _ => {}
            }
        }
        assert_eq!((polys.len(), circles.len()), (1, 1));
        // four vertices: two half circles (bulge 1) and two lines
        let v = &polys[0];
        assert_eq!(v.len(), 4, "{v:?}");
        assert_eq!(v.iter().filter(|x| (x.bulge - 1.0).abs() < 1e-12).count(), 2, "{v:?}");
        assert_eq!(v.iter().filter(|x| x.bulge == 0.0).count(), 2);
        // the circle's centre and radius read back bit-exact
        let (outline, holes) = piece.contours();
        let c = holes[0].circle().expect("a circle");
        assert_eq!((circles[0].center.x, circles[0].center.y, circles[0].radius), (c.centre[0], c.centre[1], c.radius));
        // the area of what was written: the polyline's chords and bulges, less the circle
        let n = v.len();
        let mut a = 0.0;
        for i in 0..n {
            let (p, q) = (&v[i], &v[(i + 1) % n]);
            a += 0.5 * (p.x * q.y - q.x * p.y);
            if p.bulge != 0.0 {
                let th = 4.0 * p.bulge.atan();
                let chord = ((q.x - p.x).powi(2) + (q.y - p.y).powi(2)).sqrt();
                let r = chord / (2.0 * (0.5 * th).sin());
                a += 0.5 * r * r * (th - th.sin());
            }
        }
        a -= PI * circles[0].radius * circles[0].radius;
        assert!((a - want).abs() <= 1e-15, "{a} vs {want}");
        assert!((outline.signed_area() - (want + PI * 0.0025)).abs() <= 1e-15);
        Ok(())
    }

    #[test]
    fn without_exact_arcs_the_polygons_stay() -> Result<()> {
        let mut piece = slot_piece();
        piece.exact_arcs = false;
        let n = (piece.outline.len(), piece.holes[0].len());
        let p = FlatPattern { pieces: vec![piece], unit: LengthUnit::Metre };
        let d = Drawing::load(&mut dxf_bytes(&p, &DxfOptions::default())?.as_slice()).map_err(|e| Error::Geometry(e.to_string()))?;
        let lens: Vec<usize> = d
            .entities()
            .filter_map(|e| match &e.specific {
                EntityType::LwPolyline(pl) => {
                    assert!(pl.vertices.iter().all(|v| v.bulge == 0.0));
                    Some(pl.vertices.len())
                }
                EntityType::Circle(_) => panic!("a circle written for a polygon"),
                _ => None,
            })
            .collect();
        assert_eq!(lens, vec![n.0, n.1]);
        Ok(())
    }

    #[test]
    fn crate_alone_rounds_to_12_decimals() {
        // the reason for `post_process`
        let mut d = Drawing::new();
        d.header.version = AcadVersion::R2000;
        let v = 1.0 / 3.0 * 1e-3;
        d.add_entity(Entity::new(EntityType::Line(Line::new(Point::new(v, 0.0, 0.0), Point::origin()))));
        let mut buf = vec![];
        assert!(d.save(&mut buf).is_ok());
        let s = String::from_utf8_lossy(&buf);
        assert!(s.contains("\r\n0.000333333333\r\n"));
        assert!(!s.contains(&format!("{v}")));
    }

    #[test]
    fn options_and_units() -> Result<()> {
        let mut p = pattern();
        p.unit = LengthUnit::Inch;
        let s = String::from_utf8(dxf_bytes(&p, &DxfOptions { bend_layer: false, labels: false })?).map_err(|e| Error::Geometry(e.to_string()))?;
        assert!(s.contains("$ACADVER\r\n  1\r\nAC1015\r\n"));
        assert!(s.contains("$INSUNITS\r\n 70\r\n     1\r\n"));
        assert!(s.contains("$MEASUREMENT\r\n 70\r\n     0\r\n"));
        assert!(!s.contains("\r\nLINE\r\n") && !s.contains("\r\nTEXT\r\n"));
        assert!(!s.contains("\r\nBEND\r\n") && !s.contains("\r\nLABEL\r\n"));
        Ok(())
    }

    #[test]
    fn markings_go_on_their_layers_with_their_text_along_them() -> Result<()> {
        use crate::pattern::{Marking, MarkingKind};
        let mut p = pattern();
        let third = 1.0 / 3.0;
        let kinds = [MarkingKind::BendUp, MarkingKind::BendDown, MarkingKind::BendZone, MarkingKind::Seam];
        for (i, kind) in kinds.into_iter().enumerate() {
            let y = 0.05 + 0.1 * i as f64;
            // the first runs right to left: its text still reads left to right
            let line = if i == 0 { [[0.6, y], [third * 0.1, y]] } else { [[0.0, y], [0.6, y + third * 0.01]] };
            let text = if i == 0 { "UP 90° R2.4 K0.47".to_string() } else { String::new() };
            p.pieces[0].markings.push(Marking { kind, line, text });
        }
        let d = Drawing::load(&mut dxf_bytes(&p, &DxfOptions::default())?.as_slice()).map_err(|e| Error::Geometry(e.to_string()))?;
        let layers: Vec<String> = d.layers().map(|l| l.name.clone()).collect();
        for l in ["BEND_UP", "BEND_DOWN", "BEND_ZONE", "SEAM"] {
            assert!(layers.iter().any(|x| x == l), "{layers:?}");
        }
        let mut seen = 0;
        for e in d.entities() {
            match &e.specific {
                EntityType::Line(l) if e.common.layer != LAYER_BEND => {
                    let k = kinds.iter().position(|k| marking_layer(*k) == e.common.layer).unwrap();
                    let m = &p.pieces[0].markings[k];
                    // full precision, as the outlines
                    assert_eq!((l.p1.x, l.p1.y, l.p2.x, l.p2.y), (m.line[0][0], m.line[0][1], m.line[1][0], m.line[1][1]));
                    seen += 1;
                }
                EntityType::Text(t) if t.value.starts_with("UP") => {
                    assert_eq!(t.value, "UP 90° R2.4 K0.47");
                    assert!(t.rotation.abs() < 1e-12, "reads left to right: {}", t.rotation);
                    // beside the line's middle, above it
                    assert!((t.location.x - 0.5 * (0.6 + third * 0.1)).abs() < 1e-12 && t.location.y > 0.05);
                    seen += 1;
                }
                _ => {}
            }
        }
        assert_eq!(seen, 5);
        // without bend layers, no markings either
        let s = String::from_utf8(dxf_bytes(&p, &DxfOptions { bend_layer: false, labels: true })?).map_err(|e| Error::Geometry(e.to_string()))?;
        assert!(!s.contains("BEND_UP") && !s.contains("SEAM") && !s.contains("UP 90"));
        Ok(())
    }

    #[test]
    fn a_nested_layout_has_its_legend_dimensions_and_sheets_on_their_layers() -> Result<()> {
        let third = 1.0 / 3.0;
        let rect = |w: f64, h: f64, x: f64, label: &str| FlatPiece {
            outline: vec![[x, 0.0], [x + w, third], [x + w, h], [x, h]],
            label: label.into(),
            ..Default::default()
        };
        let p = FlatPattern {
            pieces: vec![rect(40.0, 20.0, 0.0, "segment 0"), rect(40.0, 20.0, 50.0, "segment 1"), rect(15.0, 30.0, 100.0, "segment 2")],
            unit: LengthUnit::Millimetre,
        };
        let n = crate::nest::nest(&p, &crate::nest::NestOptions { sheet: Some([70.0, 50.0]), gap: None })?;
        let d = Drawing::load(&mut dxf_bytes_annotated(&n.pattern, &n.annotations, &DxfOptions::default())?.as_slice())
            .map_err(|e| Error::Geometry(e.to_string()))?;
        let layers: Vec<String> = d.layers().map(|l| l.name.clone()).collect();
        for l in [LAYER_OUTLINE, LAYER_LABEL, LAYER_LEGEND, LAYER_DIMENSIONS, LAYER_SHEET] {
            assert!(layers.iter().any(|x| x == l), "{l} not in {layers:?}");
        }
        let (mut polys, mut texts, mut sheet_lines, mut dim_lines) = (vec![], vec![], 0, 0);
        for e in d.entities() {
            match &e.specific {
                EntityType::LwPolyline(pl) => polys.push(pl.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>()),
                EntityType::Text(t) => texts.push((e.common.layer.clone(), t.value.clone())),
                EntityType::Line(_) if e.common.layer == LAYER_SHEET => sheet_lines += 1,
                EntityType::Line(_) if e.common.layer == LAYER_DIMENSIONS => dim_lines += 1,
                _ => {}
            }
        }
        // the moved outlines bit-exact (the full-precision pass kept its order with the new lines)
        for (got, piece) in polys.iter().zip(&n.pattern.pieces) {
            assert_eq!(got, &piece.outline);
        }
        assert_eq!(sheet_lines, 4 * n.annotations.sheets.len());
        assert_eq!(dim_lines, 3 * 2 * 3, "a dimension line and two extension lines, two dimensions a piece");
        let on = |layer: &str| texts.iter().filter(|t| t.0 == layer).map(|t| t.1.clone()).collect::<Vec<_>>();
        assert_eq!(on(LAYER_LABEL), vec!["P1", "P1", "P2"]);
        let legend = on(LAYER_LEGEND);
        assert_eq!(legend[0], "LEGEND: 3 pieces, 2 kinds (unit mm)");
        assert_eq!(legend[1], "P1 ×2: segment 0, segment 1 — 40.00 × 20.00 mm");
        assert!(on(LAYER_DIMENSIONS).contains(&"30.00 mm".to_string()), "{:?}", on(LAYER_DIMENSIONS));
        // the plain writer adds none of it
        let s = String::from_utf8(dxf_bytes(&p, &DxfOptions::default())?).map_err(|e| Error::Geometry(e.to_string()))?;
        assert!(!s.contains("LEGEND") && !s.contains("DIMENSIONS") && !s.contains("\r\nSHEET\r\n"));
        Ok(())
    }

    #[test]
    fn rejects_bad_input() {
        let mut p = pattern();
        p.pieces[0].outline.truncate(2);
        assert!(matches!(dxf_bytes(&p, &DxfOptions::default()), Err(Error::Geometry(_))));
        let mut p = pattern();
        p.pieces[0].bend_lines[0][1][0] = f64::INFINITY;
        assert!(matches!(dxf_bytes(&p, &DxfOptions::default()), Err(Error::NonFinite(_))));
    }
}
