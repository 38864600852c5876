//! Flat patterns: the plain data of a development, what DXF and SVG writers consume.
use crate::mesh::LengthUnit;

/// One connected piece of a flat pattern, cut from one sheet.
#[derive(Clone, Debug, Default)]
pub struct FlatPiece {
    /// closed outline, counter-clockwise, first point not repeated (model units)
    pub outline: Vec<[f64; 2]>,
    /// inner closed loops (holes), clockwise
    pub holes: Vec<Vec<[f64; 2]>>,
    /// bend lines / rulings to mark, as segments
    pub bend_lines: Vec<[[f64; 2]; 2]>,
    /// a label (segment or face names)
    pub label: String,
    /// the loops are samples of exact curves (CAD edges): runs of points on one
    /// circle to rounding are that circle's arcs ([`crate::arcs`]), which the DXF and
    /// SVG writers write as arcs and circles and [`FlatPiece::area`] measures exactly.
    /// `false` (a mesh's boundary, a developed fit): the loops are the polygons given.
    pub exact_arcs: bool,
    /// lines drawn on the piece that say how to form it (bend centre lines with
    /// their direction and label, bend-zone edges, seams), besides [`FlatPiece::bend_lines`]
    pub markings: Vec<Marking>,
}

/// What a [`Marking`] line means; each kind has its own DXF layer and SVG class.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum MarkingKind {
    /// a bend's centre line, bent towards the viewer (the flange comes up out of the
    /// drawing's plane); layer `BEND_UP`
    BendUp,
    /// a bend's centre line, bent away from the viewer; layer `BEND_DOWN`
    BendDown,
    /// an edge of a bend zone (a tangent line: where the bend starts); layer `BEND_ZONE`
    BendZone,
    /// a join of two pieces of one smooth surface: not a place to bend; layer `SEAM`
    Seam,
}

/// A straight line marked on a piece, with an optional text written along it
/// (a bend's "UP 90° R2.4 K0.47").
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Marking {
    /// what the line is
    pub kind: MarkingKind,
    /// its end points (model units, placed like the piece)
    pub line: [[f64; 2]; 2],
    /// text written along the line's middle, or empty
    pub text: String,
}

impl Marking {
    /// The line's length.
    pub fn length(&self) -> f64 {
        let [a, b] = self.line;
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
    /// Where its text of height `height` goes: the point `0.8·height` beside the
    /// line's middle (so the line does not strike it through) and the unit direction
    /// the text runs in, left to right (`x ≥ 0`); `None` for a line of no length.
    pub fn text_placement(&self, height: f64) -> Option<([f64; 2], [f64; 2])> {
        let [a, b] = self.line;
        let len = self.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let (dx, dy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
        let u = if dx < 0.0 || (dx == 0.0 && dy < 0.0) { [-dx, -dy] } else { [dx, dy] };
        Some(([0.5 * (a[0] + b[0]) - 0.8 * height * u[1], 0.5 * (a[1] + b[1]) + 0.8 * height * u[0]], u))
    }
}

/// A whole flat pattern: pieces laid out in the plane.
#[derive(Clone, Debug)]
pub struct FlatPattern {
    /// the pieces
    pub pieces: Vec<FlatPiece>,
    /// length unit of all coordinates
    pub unit: LengthUnit,
}

impl FlatPiece {
    /// Area of the outline minus the holes: the shoelace formula of the polygons, or
    /// with [`FlatPiece::exact_arcs`] the area of the loops with their arcs
    /// ([`crate::arcs::Contour::signed_area`]).
    pub fn area(&self) -> f64 {
        let ring = |p: &[[f64; 2]]| crate::arcs::loop_signed_area(p, self.exact_arcs).abs();
        ring(&self.outline) - self.holes.iter().map(|h| ring(h)).sum::<f64>()
    }
    /// The outline and the holes as [`crate::arcs::Contour`]s: recognized arcs with
    /// [`FlatPiece::exact_arcs`], the polygons as given without.
    pub fn contours(&self) -> (crate::arcs::Contour, Vec<crate::arcs::Contour>) {
        let c = |p: &[[f64; 2]]| if self.exact_arcs { crate::arcs::recognize(p, 0.0) } else { crate::arcs::Contour::polygon(p) };
        (c(&self.outline), self.holes.iter().map(|h| c(h)).collect())
    }
}
