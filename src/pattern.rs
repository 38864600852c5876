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
