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
    /// Signed area of the outline minus the holes (shoelace formula).
    pub fn area(&self) -> f64 {
        fn signed(p: &[[f64; 2]]) -> f64 {
            let n = p.len();
            (0..n).map(|i| { let (a, b) = (p[i], p[(i + 1) % n]); a[0] * b[1] - a[1] * b[0] }).sum::<f64>() * 0.5
        }
        signed(&self.outline).abs() - self.holes.iter().map(|h| signed(h).abs()).sum::<f64>()
    }
}
