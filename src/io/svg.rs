//! SVG export of a [`FlatPattern`], for checking a development by eye and for
//! printing templates at true size.
//!
//! Each piece is one filled `<path>` (outline plus holes, `fill-rule="evenodd"`),
//! bend lines are dashed, labels sit inside their piece and a scale bar with a
//! round length (1-2-5 series) and the unit is drawn below the pieces.
//!
//! The pattern's y axis points up while SVG's points down: every y coordinate is
//! negated on output, so the picture reads the right way round (not mirrored).
//! When the unit is a physical one (mm, m, inch) the `width`/`height` attributes
//! carry that unit (metres are written as millimetres), so printing at 100 %
//! gives true size. Coordinates are written with full `f64` precision
//! (shortest round-trip form); the outline polygon is written as given, its
//! chord tolerance is the caller's business. A piece whose loops sample exact
//! curves ([`FlatPiece::exact_arcs`], CAD input) is drawn with its arcs
//! ([`crate::arcs::recognize`]): `A` commands of at most a half turn each (a whole
//! circle as two), straight runs as one `L` each.
//!
//! A nested layout ([`crate::nest`]) adds its [`Annotations`]: the sheets' frames
//! (group `sheets`), each piece's overall width and height (group `dimensions`:
//! dimension and extension lines below and left of its box, with the length and
//! unit) and a legend beside the layout (group `legend`: "P1 ×2: segment 2+segment 5
//! — 120.0 × 40.0 mm"), the canvas grown to hold them.
use crate::error::{Error, Result};
use crate::geom::bbox2;
use crate::io::atomic::write_atomic;
use crate::mesh::LengthUnit;
use crate::pattern::{Annotations, FlatPattern, FlatPiece};
use std::fmt::Write as _;
use std::path::Path;

/// What to draw besides the piece outlines.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgOptions {
    /// draw bend lines (dashed); default `true`
    pub bend_lines: bool,
    /// draw piece labels; default `true`
    pub labels: bool,
    /// draw a scale bar with a round length and the unit; default `true`
    pub scale_bar: bool,
    /// empty border around the drawing, as a fraction of the larger side of the
    /// pattern's bounding box; default `0.05`
    pub margin: f64,
}

impl Default for SvgOptions {
    fn default() -> Self {
        SvgOptions { bend_lines: true, labels: true, scale_bar: true, margin: 0.05 }
    }
}

/// Render `pattern` as a self-contained SVG document.
///
/// Rings (outlines, holes) or bend lines holding a non-finite coordinate cannot
/// be drawn and are left out, with an XML comment saying so; [`write_svg`]
/// refuses such patterns instead.
pub fn svg_string(pattern: &FlatPattern, opts: &SvgOptions) -> String {
    svg_string_annotated(pattern, &Annotations::default(), opts)
}

/// [`svg_string`] with a nested layout's `annotations` (sheet frames, dimensions,
/// and with [`SvgOptions::labels`] the legend).
pub fn svg_string_annotated(pattern: &FlatPattern, annotations: &Annotations, opts: &SvgOptions) -> String {
    let mut out = String::new();
    // Writing into a String cannot fail; `render` only returns fmt::Result
    // so that `write!` can be used with `?`.
    if render(&mut out, pattern, annotations, opts).is_err() {
        out.clear();
    }
    out
}

/// Write `pattern` as SVG to `path`, atomically.
///
/// # Errors
/// [`Error::NonFinite`] when a coordinate is NaN or infinite;
/// [`Error::Output`] when the file cannot be written.
pub fn write_svg(path: &Path, pattern: &FlatPattern, opts: &SvgOptions) -> Result<()> {
    write_svg_annotated(path, pattern, &Annotations::default(), opts)
}

/// Write `pattern` with a nested layout's `annotations` as SVG to `path`, atomically.
///
/// # Errors
/// As [`write_svg`].
pub fn write_svg_annotated(path: &Path, pattern: &FlatPattern, annotations: &Annotations, opts: &SvgOptions) -> Result<()> {
    check_finite(pattern)?;
    write_atomic(path, svg_string_annotated(pattern, annotations, opts).as_bytes())
}

/// Fail with [`Error::NonFinite`] naming the first piece holding a NaN or infinite coordinate.
pub(crate) fn check_finite(pattern: &FlatPattern) -> Result<()> {
    for (i, piece) in pattern.pieces.iter().enumerate() {
        if !ring_finite(&piece.outline) {
            return Err(Error::NonFinite(format!("flat pattern piece {i} outline")));
        }
        for (j, h) in piece.holes.iter().enumerate() {
            if !ring_finite(h) {
                return Err(Error::NonFinite(format!("flat pattern piece {i} hole {j}")));
            }
        }
        for (j, b) in piece.bend_lines.iter().enumerate() {
            if !ring_finite(b) {
                return Err(Error::NonFinite(format!("flat pattern piece {i} bend line {j}")));
            }
        }
        for (j, m) in piece.markings.iter().enumerate() {
            if !ring_finite(&m.line) {
                return Err(Error::NonFinite(format!("flat pattern piece {i} marking {j}")));
            }
        }
    }
    Ok(())
}

fn ring_finite(p: &[[f64; 2]]) -> bool {
    p.iter().all(|q| q[0].is_finite() && q[1].is_finite())
}

/// Millimetres per model unit, `None` when the unit is not physical.
fn mm_per_unit(unit: LengthUnit) -> Option<f64> {
    unit.millimetres()
}

/// Largest length of the 1-2-5 series (…, 0.5, 1, 2, 5, 10, 20, …) not above `target`.
pub(crate) fn nice_length(target: f64) -> f64 {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let k = target.log10().floor() as i32;
    let mut best = 0.0;
    for kk in [k - 2, k - 1, k, k + 1] {
        for m in [1.0, 2.0, 5.0] {
            // m·10^kk, correctly rounded: divide by the (exact) power for negative exponents
            let v = if kk >= 0 { m * 10f64.powi(kk) } else { m / 10f64.powi(-kk) };
            if v <= target * (1.0 + 1e-12) && v > best {
                best = v;
            }
        }
    }
    best
}

/// A number in SVG/XML: full precision (shortest form that reads back exactly).
fn num(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v}")
    }
}

/// Escape text for XML content and attribute values; drops characters XML 1.0 forbids.
pub(crate) fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' | '\r' | '\t' => o.push(' '),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => o.push(c),
        }
    }
    o
}

/// A point inside the piece (outside its holes) where a label can sit, and
/// the width of the free horizontal run through it (a bound for the text size).
///
/// Scans a few horizontal lines across the outline's bounding box and takes the
/// middle of the most central interior run at least 60 % as wide as the widest.
/// `None` for an empty or degenerate outline.
pub(crate) fn label_anchor(piece: &FlatPiece) -> Option<([f64; 2], f64)> {
    let (lo, hi) = bbox2(piece.outline.iter().copied())?;
    let h = hi[1] - lo[1];
    if h <= 0.0 {
        return None;
    }
    // candidate runs, most central scan line first
    let mut runs: Vec<([f64; 2], f64)> = Vec::new();
    for f in [0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8, 0.1, 0.9] {
        let y = lo[1] + f * h;
        let mut xs: Vec<f64> = Vec::new();
        for ring in std::iter::once(&piece.outline).chain(piece.holes.iter()) {
            let n = ring.len();
            for i in 0..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                if (a[1] > y) != (b[1] > y) {
                    xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
        }
        xs.retain(|x| x.is_finite());
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            runs.push(([0.5 * (pair[0] + pair[1]), y], pair[1] - pair[0]));
        }
    }
    // the most central run that is not much narrower than the widest one
    let widest = runs.iter().map(|r| r.1).fold(0.0, f64::max);
    if widest <= 0.0 {
        return None;
    }
    runs.into_iter().find(|r| r.1 >= 0.6 * widest)
}

fn ring_path(d: &mut String, ring: &[[f64; 2]]) -> std::fmt::Result {
    for (i, p) in ring.iter().enumerate() {
        write!(d, "{}{} {} ", if i == 0 { "M" } else { "L" }, num(p[0]), num(-p[1]))?;
    }
    d.push('Z');
    Ok(())
}

/// A closed loop with its arcs as path commands. The y axis is negated, which turns
/// a counter-clockwise arc (positive sweep) into SVG's negative-angle direction
/// (sweep flag 0); arcs are split to at most a half turn, so the large-arc flag is 0.
fn contour_path(d: &mut String, contour: &crate::arcs::Contour) -> std::fmt::Result {
    let spans = contour.split_arcs(std::f64::consts::PI);
    let n = spans.len();
    for (i, s) in spans.iter().enumerate() {
        if i == 0 {
            write!(d, "M{} {} ", num(s.a[0]), num(-s.a[1]))?;
        }
        match &s.arc {
            Some(a) => write!(d, "A{r} {r} 0 0 {f} {} {} ", num(s.b[0]), num(-s.b[1]), r = num(a.radius), f = if a.sweep < 0.0 { 1 } else { 0 })?,
            // the closing line is the Z
            None if i + 1 == n => {}
            None => write!(d, "L{} {} ", num(s.b[0]), num(-s.b[1]))?,
        }
    }
    d.push('Z');
    Ok(())
}

fn render(out: &mut String, pattern: &FlatPattern, ann: &Annotations, opts: &SvgOptions) -> std::fmt::Result {
    let unit = pattern.unit;
    let all =
        pattern.pieces.iter().flat_map(|p| p.outline.iter().copied().chain(p.holes.iter().flatten().copied()).chain(p.bend_lines.iter().flatten().copied()));
    let (mut lo, mut hi) = bbox2(all).unwrap_or(([0.0, 0.0], [1.0, 1.0]));
    // texts on the pieces are sized by the pieces' extent, not by the legend's
    let piece_ext = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let piece_font = if piece_ext > 0.0 && piece_ext.is_finite() { 0.025 * piece_ext } else { 0.025 };
    // a nested layout's additions: frames, the dimensions in the gap below and left of
    // each box, the legend right of it all; the canvas holds them
    let dims: Vec<crate::pattern::Dimension> = if ann.dimensions {
        pattern.pieces.iter().filter(|p| ring_finite(&p.outline)).flat_map(|p| crate::pattern::piece_dimensions(p, ann.gap, unit)).collect()
    } else {
        Vec::new()
    };
    let legend: Vec<String> = if opts.labels && !ann.legend.is_empty() { crate::io::dxf::legend_lines(pattern, ann) } else { Vec::new() };
    let legend_at = crate::io::dxf::layout_bbox(pattern, ann).map(|(a, b)| crate::io::dxf::legend_place(a, b, legend.len()));
    {
        let mut grow = |p: [f64; 2]| {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        };
        for f in &ann.sheets {
            f.iter().for_each(|p| grow(*p));
        }
        for d in &dims {
            d.extensions.iter().flatten().for_each(|p| grow(*p));
            grow([d.at[0] - d.height, d.at[1] - d.height]);
        }
        if let (false, Some((x, top, lh))) = (legend.is_empty(), legend_at) {
            let chars = legend.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
            grow([x + 0.6 * chars * lh, top - 1.5 * lh * legend.len() as f64]);
        }
    }
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let mut ext = w.max(h);
    if !(ext.is_finite() && ext > 0.0) {
        ext = 1.0;
    }
    let margin = if opts.margin.is_finite() && opts.margin >= 0.0 { opts.margin * ext } else { 0.05 * ext };
    let font = 0.025 * ext;
    let mut stroke = 0.001 * ext;
    if let Some(k) = mm_per_unit(unit) {
        // at least 0.1 mm on paper, so a print at true size shows the lines
        stroke = stroke.max(0.1 / k);
    }

    // viewBox in SVG coordinates (X = x, Y = -y)
    let vx = lo[0] - margin;
    let vy = -hi[1] - margin;
    let vw = w + 2.0 * margin;
    let bar_y = -lo[1] + margin + 0.5 * font;
    let bottom = if opts.scale_bar { bar_y + font + margin } else { -lo[1] + margin };
    let vh = bottom - vy;
    let (vw, vh) = (if vw > 0.0 { vw } else { 1.0 }, if vh > 0.0 { vh } else { 1.0 });

    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n");
    write!(out, "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\"")?;
    match unit {
        LengthUnit::Millimetre => write!(out, " width=\"{}mm\" height=\"{}mm\"", num(vw), num(vh))?,
        LengthUnit::Inch => write!(out, " width=\"{}in\" height=\"{}in\"", num(vw), num(vh))?,
        LengthUnit::Metre => write!(out, " width=\"{}mm\" height=\"{}mm\"", num(vw * 1000.0), num(vh * 1000.0))?,
        LengthUnit::Centimetre => write!(out, " width=\"{}cm\" height=\"{}cm\"", num(vw), num(vh))?,
        LengthUnit::Foot => write!(out, " width=\"{}in\" height=\"{}in\"", num(vw * 12.0), num(vh * 12.0))?,
        LengthUnit::Unitless => {}
    }
    writeln!(out, " viewBox=\"{} {} {} {}\">", num(vx), num(vy), num(vw), num(vh))?;
    writeln!(out, "<title>flat pattern ({} pieces, unit {})</title>", pattern.pieces.len(), unit.short_name())?;

    writeln!(out, "<g id=\"pieces\" fill=\"#dbe6f2\" fill-rule=\"evenodd\" stroke=\"#000000\" stroke-width=\"{}\" stroke-linejoin=\"round\">", num(stroke))?;
    for (i, piece) in pattern.pieces.iter().enumerate() {
        let mut d = String::new();
        for ring in std::iter::once(&piece.outline).chain(piece.holes.iter()) {
            if ring.len() < 2 || !ring_finite(ring) {
                if !ring.is_empty() {
                    writeln!(out, "<!-- piece {i}: a ring with a non-finite coordinate or under 2 points is left out -->")?;
                }
                continue;
            }
            if !d.is_empty() {
                d.push(' ');
            }
            if piece.exact_arcs && ring.len() >= 3 {
                contour_path(&mut d, &crate::arcs::recognize(ring, 0.0))?;
            } else {
                ring_path(&mut d, ring)?;
            }
        }
        if !d.is_empty() {
            writeln!(out, "<path id=\"piece-{i}\" fill-rule=\"evenodd\" d=\"{d}\"/>")?;
        }
    }
    out.push_str("</g>\n");

    if opts.bend_lines && pattern.pieces.iter().any(|p| !p.bend_lines.is_empty()) {
        writeln!(
            out,
            "<g id=\"bend-lines\" fill=\"none\" stroke=\"#d01010\" stroke-width=\"{}\" stroke-dasharray=\"{} {}\">",
            num(stroke),
            num(12.0 * stroke),
            num(6.0 * stroke)
        )?;
        for piece in &pattern.pieces {
            for b in &piece.bend_lines {
                if !ring_finite(b) {
                    out.push_str("<!-- a bend line with a non-finite coordinate is left out -->\n");
                    continue;
                }
                writeln!(out, "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/>", num(b[0][0]), num(-b[0][1]), num(b[1][0]), num(-b[1][1]))?;
            }
        }
        out.push_str("</g>\n");
    }

    // markings: one group per kind (bend centre lines up / down, bend zones, seams)
    if opts.bend_lines {
        use crate::pattern::MarkingKind;
        for (kind, id, style) in [
            (MarkingKind::BendUp, "bend-up", format!("stroke=\"#d01010\" stroke-dasharray=\"{} {}\"", num(12.0 * stroke), num(6.0 * stroke))),
            (MarkingKind::BendDown, "bend-down", format!("stroke=\"#1030d0\" stroke-dasharray=\"{} {}\"", num(12.0 * stroke), num(6.0 * stroke))),
            (MarkingKind::BendZone, "bend-zone", "stroke=\"#909090\"".to_string()),
            (MarkingKind::Seam, "seams", format!("stroke=\"#10a0c0\" stroke-dasharray=\"{} {}\"", num(3.0 * stroke), num(3.0 * stroke))),
        ] {
            let marks: Vec<&crate::pattern::Marking> =
                pattern.pieces.iter().flat_map(|p| p.markings.iter()).filter(|m| m.kind == kind && ring_finite(&m.line)).collect();
            if marks.is_empty() {
                continue;
            }
            writeln!(out, "<g id=\"{id}\" fill=\"none\" stroke-width=\"{}\" {style}>", num(stroke))?;
            for m in &marks {
                let b = m.line;
                writeln!(out, "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/>", num(b[0][0]), num(-b[0][1]), num(b[1][0]), num(-b[1][1]))?;
            }
            out.push_str("</g>\n");
            if opts.labels && marks.iter().any(|m| !m.text.is_empty()) {
                writeln!(out, "<g id=\"{id}-labels\" font-family=\"sans-serif\" fill=\"#000000\" text-anchor=\"middle\" dominant-baseline=\"central\">")?;
                for m in marks.iter().filter(|m| !m.text.is_empty()) {
                    let size = piece_font.min(m.length() / (0.7 * m.text.chars().count().max(1) as f64));
                    if !(size > 0.0 && size.is_finite()) {
                        continue;
                    }
                    let Some((at, [ux, uy])) = m.text_placement(size) else { continue };
                    // SVG's y runs down: the angle's sign flips
                    writeln!(
                        out,
                        "<text x=\"{}\" y=\"{}\" font-size=\"{}\" transform=\"rotate({} {} {})\">{}</text>",
                        num(at[0]),
                        num(-at[1]),
                        num(size),
                        num(-uy.atan2(ux).to_degrees()),
                        num(at[0]),
                        num(-at[1]),
                        xml_escape(&m.text)
                    )?;
                }
                out.push_str("</g>\n");
            }
        }
    }

    if opts.labels && pattern.pieces.iter().any(|p| !p.label.is_empty()) {
        writeln!(out, "<g id=\"labels\" font-family=\"sans-serif\" fill=\"#000000\" text-anchor=\"middle\" dominant-baseline=\"central\">")?;
        for piece in &pattern.pieces {
            if piece.label.is_empty() || !ring_finite(&piece.outline) {
                continue;
            }
            if let Some((p, size)) = crate::io::dxf::piece_label_place(piece, piece_font) {
                writeln!(out, "<text x=\"{}\" y=\"{}\" font-size=\"{}\">{}</text>", num(p[0]), num(-p[1]), num(size), xml_escape(&piece.label))?;
            }
        }
        out.push_str("</g>\n");
    }

    if !ann.sheets.is_empty() {
        writeln!(out, "<g id=\"sheets\" fill=\"none\" stroke=\"#808080\" stroke-width=\"{}\">", num(stroke))?;
        for [a, b] in &ann.sheets {
            writeln!(out, "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>", num(a[0]), num(-b[1]), num(b[0] - a[0]), num(b[1] - a[1]))?;
        }
        out.push_str("</g>\n");
    }
    if !dims.is_empty() {
        writeln!(out, "<g id=\"dimensions\" fill=\"#806000\" stroke=\"#806000\" stroke-width=\"{}\" font-family=\"sans-serif\" text-anchor=\"middle\" dominant-baseline=\"central\">", num(0.5 * stroke))?;
        for d in &dims {
            for l in std::iter::once(&d.line).chain(d.extensions.iter()) {
                writeln!(out, "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/>", num(l[0][0]), num(-l[0][1]), num(l[1][0]), num(-l[1][1]))?;
            }
            let (x, y) = (num(d.at[0]), num(-d.at[1]));
            // SVG's y runs down: a counter-clockwise angle is a negative rotation
            let turn = if d.angle_deg == 0.0 { String::new() } else { format!(" transform=\"rotate({} {x} {y})\"", num(-d.angle_deg)) };
            writeln!(out, "<text x=\"{x}\" y=\"{y}\" font-size=\"{}\" stroke=\"none\"{turn}>{}</text>", num(d.height), xml_escape(&d.text))?;
        }
        out.push_str("</g>\n");
    }
    if let (false, Some((x, top, lh))) = (legend.is_empty(), legend_at) {
        writeln!(
            out,
            "<g id=\"legend\" font-family=\"sans-serif\" fill=\"#000000\" text-anchor=\"start\" dominant-baseline=\"central\" font-size=\"{}\">",
            num(lh)
        )?;
        for (k, line) in legend.iter().enumerate() {
            writeln!(out, "<text x=\"{}\" y=\"{}\">{}</text>", num(x), num(-(top - (k as f64 + 0.5) * 1.5 * lh)), xml_escape(line))?;
        }
        out.push_str("</g>\n");
    }

    if opts.scale_bar {
        let len = nice_length(if w > 0.0 { 0.25 * w } else { 0.25 * ext });
        let x0 = lo[0];
        let t = 0.25 * font;
        let unit_name = match unit {
            LengthUnit::Unitless => "units",
            u => u.short_name(),
        };
        writeln!(out, "<g id=\"scale-bar\" fill=\"#000000\" stroke=\"none\" font-family=\"sans-serif\">")?;
        writeln!(out, "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>", num(x0), num(bar_y - 0.5 * t), num(len), num(t))?;
        for x in [x0, x0 + len] {
            writeln!(out, "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>", num(x - 0.5 * stroke), num(bar_y - 0.5 * font), num(stroke), num(font))?;
        }
        writeln!(
            out,
            "<text x=\"{}\" y=\"{}\" font-size=\"{}\" dominant-baseline=\"central\">{} {}</text>",
            num(x0 + len + 0.5 * font),
            num(bar_y),
            num(font),
            num(len),
            unit_name
        )?;
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(s: f64, label: &str) -> FlatPiece {
        FlatPiece {
            outline: vec![[0.0, 0.0], [s, 0.0], [s, s], [0.0, s]],
            holes: vec![],
            bend_lines: vec![[[0.0, 0.5 * s], [s, 0.5 * s]]],
            label: label.to_string(),
            exact_arcs: false,
            markings: Vec::new(),
        }
    }

    #[test]
    fn markings_are_drawn_by_kind_with_their_labels() {
        use crate::pattern::{Marking, MarkingKind};
        let mut piece = square(10.0, "A");
        piece.markings.push(Marking { kind: MarkingKind::BendDown, line: [[2.0, 0.0], [2.0, 10.0]], text: "DOWN 45° R1 K0.5 <&>".into() });
        piece.markings.push(Marking { kind: MarkingKind::Seam, line: [[0.0, 7.0], [10.0, 7.0]], text: String::new() });
        let p = FlatPattern { pieces: vec![piece], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(s.contains("<g id=\"bend-down\"") && s.contains("<g id=\"seams\""), "{s}");
        assert!(!s.contains("id=\"bend-up\"") && !s.contains("id=\"bend-zone\""));
        assert!(s.contains("DOWN 45° R1 K0.5 &lt;&amp;&gt;</text>"), "{s}");
        // a vertical line: the text turned a quarter (SVG's y runs down)
        assert!(s.contains("rotate(-90 "), "{s}");
        let off = svg_string(&p, &SvgOptions { bend_lines: false, ..SvgOptions::default() });
        assert!(!off.contains("bend-down") && !off.contains("DOWN 45"));
    }

    #[test]
    fn a_nested_layout_draws_its_legend_dimensions_and_sheets() {
        let p = FlatPattern { pieces: vec![square(10.0, "segment 0"), square(10.0, "segment 1"), square(4.0, "segment 2")], unit: LengthUnit::Millimetre };
        let Ok(n) = crate::nest::nest(&p, &crate::nest::NestOptions { sheet: Some([30.0, 12.0]), gap: None }) else { panic!("nests") };
        let s = svg_string_annotated(&n.pattern, &n.annotations, &SvgOptions::default());
        for g in ["<g id=\"sheets\"", "<g id=\"dimensions\"", "<g id=\"legend\""] {
            assert!(s.contains(g), "{g}: {s}");
        }
        assert!(s.contains(">P1 ×2: segment 0, segment 1 — 10.00 × 10.00 mm</text>"), "{s}");
        assert!(s.contains(">10.00 mm</text>") && s.contains("rotate(-90 "), "{s}");
        assert!(!s.contains(">segment 0</text>"));
        // the canvas holds the legend right of the pieces
        let vb: Vec<f64> = s.split("viewBox=\"").nth(1).and_then(|v| v.split('"').next()).unwrap_or("").split(' ').filter_map(|x| x.parse().ok()).collect();
        assert!(vb.len() == 4 && vb[0] + vb[2] > 30.0 + 0.6 * 40.0 * 0.4, "{vb:?}");
        let plain = svg_string(&p, &SvgOptions::default());
        assert!(!plain.contains("id=\"legend\"") && !plain.contains("id=\"dimensions\"") && !plain.contains("id=\"sheets\""));
    }

    #[test]
    fn nice_lengths_follow_1_2_5() {
        assert_eq!(nice_length(30.0), 20.0);
        assert_eq!(nice_length(49.9), 20.0);
        assert_eq!(nice_length(50.0), 50.0);
        assert_eq!(nice_length(99.0), 50.0);
        assert_eq!(nice_length(100.0), 100.0);
        assert_eq!(nice_length(0.07), 0.05);
        assert_eq!(nice_length(0.3), 0.2);
        assert_eq!(nice_length(1.0), 1.0);
        assert_eq!(nice_length(1e-7), 1e-7);
    }

    #[test]
    fn escapes_labels() {
        assert_eq!(xml_escape("a<b & \"c\"\u{1}"), "a&lt;b &amp; &quot;c&quot;");
        let p = FlatPattern { pieces: vec![square(10.0, "<&>")], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(s.contains("&lt;&amp;&gt;"));
        assert!(!s.contains("<&>"));
    }

    #[test]
    fn y_is_flipped_and_units_are_physical() {
        let p = FlatPattern { pieces: vec![square(10.0, "A")], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(s.contains("M0 0 L10 0 L10 -10 L0 -10 Z"), "{s}");
        assert!(s.contains("width=\"11mm\""), "{s}");
        assert!(s.contains(">2 mm</text>"), "{s}");
        let p = FlatPattern { pieces: vec![square(0.01, "A")], unit: LengthUnit::Metre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(s.contains("width=\"11mm\""), "{s}");
        let p = FlatPattern { pieces: vec![square(10.0, "A")], unit: LengthUnit::Unitless };
        let s = svg_string(&p, &SvgOptions::default());
        let svg_tag = s.lines().find(|l| l.starts_with("<svg")).unwrap_or_default();
        assert!(!svg_tag.contains("width=") && svg_tag.contains("viewBox="), "{s}");
        assert!(s.contains("2 units"), "{s}");
    }

    #[test]
    fn exact_arcs_are_drawn_as_arcs() {
        use std::f64::consts::TAU;
        // a square 20 with a round hole of radius 4 sampled at 96 points
        let hole: Vec<[f64; 2]> = (0..96)
            .rev()
            .map(|i| {
                let a = TAU * i as f64 / 96.0;
                [10.0 + 4.0 * a.cos(), 10.0 + 4.0 * a.sin()]
            })
            .collect();
        let outline: Vec<[f64; 2]> = vec![[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]];
        let piece = FlatPiece { outline, holes: vec![hole], exact_arcs: true, ..Default::default() };
        let p = FlatPattern { pieces: vec![piece.clone()], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions { labels: false, bend_lines: false, scale_bar: false, margin: 0.05 });
        let d = s.lines().find(|l| l.starts_with("<path")).unwrap_or_default();
        // the collinear corner merged, the circle as two half turns (clockwise in
        // the pattern: sweep flag 1 once y is negated)
        assert!(d.contains("M0 0 L20 0 L20 -20 L0 -20 Z"), "{d}");
        assert_eq!(d.matches('A').count(), 2, "{d}");
        assert_eq!(d.matches(" 0 0 1 ").count(), 2, "{d}");
        assert_eq!(d.matches('L').count(), 3, "{d}");
        // without the flag: the 96-gon
        let mut poly = piece;
        poly.exact_arcs = false;
        let s = svg_string(&FlatPattern { pieces: vec![poly], unit: LengthUnit::Millimetre }, &SvgOptions::default());
        let d = s.lines().find(|l| l.starts_with("<path")).unwrap_or_default();
        assert!(!d.contains('A') && d.matches('L').count() == 4 + 95, "{d}");
    }

    #[test]
    fn label_sits_inside_an_annulus() {
        let n = 64;
        let ring = |r: f64, rev: bool| -> Vec<[f64; 2]> {
            let mut v: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    [r * a.cos(), r * a.sin()]
                })
                .collect();
            if rev {
                v.reverse();
            }
            v
        };
        let piece = FlatPiece { outline: ring(10.0, false), holes: vec![ring(5.0, true)], ..Default::default() };
        let (p, run) = label_anchor(&piece).unwrap_or(([0.0, 0.0], 0.0));
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        assert!(r > 5.0 && r < 10.0 && run > 0.0, "{p:?}");
    }

    #[test]
    fn empty_and_nonfinite_patterns_still_render() {
        let p = FlatPattern { pieces: vec![], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(s.starts_with("<?xml") && s.trim_end().ends_with("</svg>"));
        let mut bad = square(1.0, "x");
        bad.outline[1][0] = f64::NAN;
        let p = FlatPattern { pieces: vec![bad], unit: LengthUnit::Millimetre };
        let s = svg_string(&p, &SvgOptions::default());
        assert!(!s.contains("NaN"));
        assert!(matches!(check_finite(&p), Err(Error::NonFinite(_))));
    }
}
