//! Flat patterns: the plain data of a development, what DXF and SVG writers consume.
use crate::geom::dist2;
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

impl FlatPiece {
    /// Axis-aligned bounding box `(lo, hi)` of everything drawn of the piece: its
    /// outline, holes, bend lines and markings (finite points only), and with
    /// [`FlatPiece::exact_arcs`] the outline's arcs as written (which bulge past their
    /// samples: a circle's extremes lie between them); `None` when it has no finite point.
    pub fn bbox(&self) -> Option<([f64; 2], [f64; 2])> {
        let mut pts: Vec<[f64; 2]> = self
            .outline
            .iter()
            .chain(self.holes.iter().flatten())
            .chain(self.bend_lines.iter().flatten())
            .chain(self.markings.iter().flat_map(|m| m.line.iter()))
            .copied()
            .collect();
        if self.exact_arcs && self.outline.len() >= 3 {
            use std::f64::consts::FRAC_PI_2;
            for s in crate::arcs::recognize(&self.outline, 0.0).spans {
                let Some(a) = s.arc else { continue };
                let phi0 = a.angle_of(s.a);
                let (from, to) = if a.sweep >= 0.0 { (phi0, phi0 + a.sweep) } else { (phi0 + a.sweep, phi0) };
                // the circle's points farthest along ±x, ±y that the arc passes
                let (k0, k1) = ((from / FRAC_PI_2).ceil() as i64, (to / FRAC_PI_2).floor() as i64);
                pts.extend((k0..=k1).take(5).map(|k| a.point_at(k as f64 * FRAC_PI_2)));
            }
        }
        let mut r: Option<([f64; 2], [f64; 2])> = None;
        for p in pts.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            r = Some(match r {
                None => (*p, *p),
                Some((lo, hi)) => ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]),
            });
        }
        r
    }
    /// Length of the outline plus the holes (the polygons' edges, as given).
    pub fn perimeter(&self) -> f64 {
        let ring = |p: &[[f64; 2]]| (0..p.len()).map(|i| dist2(p[i], p[(i + 1) % p.len()])).sum::<f64>();
        ring(&self.outline) + self.holes.iter().map(|h| ring(h)).sum::<f64>()
    }
}

/// What a nested layout ([`crate::nest`]) adds to a drawing besides its pieces: a
/// legend of the short labels, each piece's overall dimensions and the stock sheets'
/// frames. The default (empty) adds nothing, which is what [`crate::io::dxf::write_dxf`]
/// and [`crate::io::svg::write_svg`] draw.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Annotations {
    /// one line per kind of piece (identical pieces share one), in label order
    pub legend: Vec<LegendEntry>,
    /// draw each piece's bounding-box width and height as dimension lines
    pub dimensions: bool,
    /// the free space kept around each piece's box (model units): the dimension lines
    /// and their text sit in it, below and left of the box
    pub gap: f64,
    /// the stock sheets' frames `(lo, hi)` (model units), drawn as rectangles (not cut)
    pub sheets: Vec<[[f64; 2]; 2]>,
}

impl Annotations {
    /// Whether there is nothing to add.
    pub fn is_empty(&self) -> bool {
        self.legend.is_empty() && !self.dimensions && self.sheets.is_empty()
    }
}

/// One line of a layout's legend: a short label, how many pieces carry it, what they
/// are and their size.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LegendEntry {
    /// the short label drawn on the pieces (`P3`)
    pub label: String,
    /// how many identical pieces carry it
    pub quantity: usize,
    /// the pieces' long description (the development's labels, e.g. "segment 2+segment 5")
    pub description: String,
    /// width and height of the (first) piece's bounding box as drawn (model units)
    pub size: [f64; 2],
}

impl LegendEntry {
    /// The legend's text line: `P1 ×2: segment 2+segment 5 — 120.0 × 40.0 mm`; a
    /// description over 80 characters is cut there with "…" (the report keeps it whole).
    pub fn text(&self, unit: LengthUnit) -> String {
        let desc = match self.description.chars().count() {
            0 => String::new(),
            n if n > 80 => format!(": {}…", self.description.chars().take(79).collect::<String>()),
            _ => format!(": {}", self.description),
        };
        format!(
            "{} ×{}{desc} — {} × {} {}",
            self.label,
            self.quantity,
            crate::figures::dimension(self.size[0]),
            crate::figures::dimension(self.size[1]),
            unit_name(unit)
        )
    }
}

/// The unit as written after a length on a drawing ("units" when it is not physical).
pub fn unit_name(unit: LengthUnit) -> &'static str {
    match unit {
        LengthUnit::Unitless => "units",
        u => u.short_name(),
    }
}

/// One dimension of a piece drawn on a layout: the dimension line, the two extension
/// lines from the box to it, and its text.
#[derive(Clone, Debug, PartialEq)]
pub struct Dimension {
    /// the dimension line, parallel to the measured side
    pub line: [[f64; 2]; 2],
    /// the extension lines at its ends, from near the box to just past the line
    pub extensions: [[[f64; 2]; 2]; 2],
    /// the measured length with its unit (`120.0 mm`)
    pub text: String,
    /// where the text's middle sits
    pub at: [f64; 2],
    /// its height (model units)
    pub height: f64,
    /// the direction it runs in, degrees counter-clockwise from +x (0 or 90)
    pub angle_deg: f64,
}

/// The overall dimensions of `piece`: its bounding box's width along the bottom edge
/// and height along the left edge, drawn in the free space `gap` outside the box
/// (line at `0.3·gap`, text below or left of it at most `0.3·gap` high, smaller when
/// the side is too short for it), so that they stay clear of the piece and of its
/// neighbours `gap` away. Empty for a piece without extent or a non-positive gap.
pub fn piece_dimensions(piece: &FlatPiece, gap: f64, unit: LengthUnit) -> Vec<Dimension> {
    let Some((lo, hi)) = piece.bbox() else { return Vec::new() };
    if !(gap > 0.0 && gap.is_finite()) {
        return Vec::new();
    }
    let mut out = Vec::new();
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let text_of = |v: f64| format!("{} {}", crate::figures::dimension(v), unit_name(unit));
    let fit = |len: f64, text: &str| (0.3 * gap).min(len / (0.65 * text.chars().count().max(1) as f64));
    if w > 0.0 {
        let y = lo[1] - 0.3 * gap;
        let text = text_of(w);
        let height = fit(w, &text);
        out.push(Dimension {
            line: [[lo[0], y], [hi[0], y]],
            extensions: [[[lo[0], lo[1] - 0.05 * gap], [lo[0], y - 0.1 * gap]], [[hi[0], lo[1] - 0.05 * gap], [hi[0], y - 0.1 * gap]]],
            at: [0.5 * (lo[0] + hi[0]), y - 0.12 * gap - 0.5 * height],
            height,
            angle_deg: 0.0,
            text,
        });
    }
    if h > 0.0 {
        let x = lo[0] - 0.3 * gap;
        let text = text_of(h);
        let height = fit(h, &text);
        out.push(Dimension {
            line: [[x, lo[1]], [x, hi[1]]],
            extensions: [[[lo[0] - 0.05 * gap, lo[1]], [x - 0.1 * gap, lo[1]]], [[lo[0] - 0.05 * gap, hi[1]], [x - 0.1 * gap, hi[1]]]],
            // read from below (turned a quarter counter-clockwise), left of the line:
            // away from the piece
            at: [x - 0.12 * gap - 0.5 * height, 0.5 * (lo[1] + hi[1])],
            height,
            angle_deg: 90.0,
            text,
        });
    }
    out.retain(|d| d.height > 0.0 && d.height.is_finite());
    out
}

impl FlatPiece {
    /// Where the piece's label goes: the point inside the piece (outside its holes)
    /// farthest from every edge, to a grid of about 20 × 20 over its box refined by
    /// halving steps, and that distance (its clearance); `None` for an outline with
    /// fewer than 3 points or no inside point found. A label whose box stays within
    /// the clearance covers none of the piece's lines.
    pub fn label_spot(&self) -> Option<([f64; 2], f64)> {
        if self.outline.len() < 3 {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in self.outline.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        if !(w > 0.0 && h > 0.0 && w.is_finite() && h.is_finite()) {
            return None;
        }
        let rings: Vec<&Vec<[f64; 2]>> = std::iter::once(&self.outline).chain(self.holes.iter()).collect();
        // the distance to the nearest edge, negative outside the piece (even-odd over all loops)
        let clearance = |q: [f64; 2]| {
            let (mut inside, mut d2) = (false, f64::INFINITY);
            for r in &rings {
                let n = r.len();
                for i in 0..n {
                    let (a, b) = (r[i], r[(i + 1) % n]);
                    if (a[1] > q[1]) != (b[1] > q[1]) && q[0] < a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
                        inside = !inside;
                    }
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    let l2 = ex * ex + ey * ey;
                    let t = if l2 > 0.0 { (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
                    let (dx, dy) = (a[0] + t * ex - q[0], a[1] + t * ey - q[1]);
                    d2 = d2.min(dx * dx + dy * dy);
                }
            }
            if inside {
                d2.sqrt()
            } else {
                -d2.sqrt()
            }
        };
        let side = w.max(h);
        let (nx, ny) = (((20.0 * w / side).ceil() as usize).max(3), ((20.0 * h / side).ceil() as usize).max(3));
        let mut best: Option<([f64; 2], f64)> = None;
        for i in 0..nx {
            for j in 0..ny {
                let q = [lo[0] + w * (i as f64 + 0.5) / nx as f64, lo[1] + h * (j as f64 + 0.5) / ny as f64];
                let c = clearance(q);
                if c > 0.0 && best.is_none_or(|b| c > b.1) {
                    best = Some((q, c));
                }
            }
        }
        let (mut at, mut c) = best?;
        let mut step = 0.5 * (w / nx as f64).max(h / ny as f64);
        for _ in 0..12 {
            let mut moved = false;
            for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let q = [at[0] + dx * step, at[1] + dy * step];
                let cq = clearance(q);
                if cq > c {
                    (at, c, moved) = (q, cq, true);
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        Some((at, c))
    }

    /// The height of a label of `chars` characters at [`FlatPiece::label_spot`], at
    /// most `cap`: its box (about 0.6 of the height per character, and the height)
    /// within the clearance, so it covers none of the piece's lines; the spot and the
    /// height, `None` without a spot.
    pub fn label_fit(&self, chars: usize, cap: f64) -> Option<([f64; 2], f64)> {
        let (at, c) = self.label_spot()?;
        let half_diagonal = (0.35 * chars.max(1) as f64).hypot(0.5);
        let h = cap.min(0.9 * c / half_diagonal);
        (h > 0.0 && h.is_finite()).then_some((at, h))
    }
}
