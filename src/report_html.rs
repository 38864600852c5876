//! `report.html`: a self-contained visual report of a `torse fit` run.
//!
//! One HTML file with inline CSS and inline SVG, no scripts and no external
//! resources, so it opens anywhere and can be archived with the other outputs:
//!
//! - a header with the numbers of `report.json` (status, units, tolerance, max / rms
//!   deviation, areas, isometry check); each value is also written at full
//!   precision in a `data-value` attribute, so tools can compare it with the JSON;
//! - the fitted surface: every segment's rulings (generators `U ∩ U'`, clipped to the
//!   segment's trim) coloured by segment, over the shaded input, with the input's
//!   boundary and the curve of regression where it comes near, in an oblique and a
//!   top orthographic view (the top view looks along the input's least principal axis);
//! - the deviation of every input point from its segment's surface as a colour map
//!   over the input triangles, with a legend in model units; segments that could
//!   not be fitted (a refusal) are hatched;
//! - the flat pattern: outlines, bend lines, overall width × height and a scale bar;
//! - per curved segment, the curve of regression against the region kept clear of it
//!   (paper figs. 5 and 7, MATH.md §5), in a top view of the segment's frame, and the
//!   control polygon of `(u₀'', u₁'')` against the forbidden double wedges
//!   `(x₀ + a x₁)(x₀ + b x₁) ≤ 0` of Lemma 5 (paper figs. 4 and 6).
//!
//! Large inputs are drawn from a stratified subset of their points (one per cell
//! of a grid, the boundary and each segment's worst point; at most
//! [`MAX_TRIANGLES`] per picture), and deviations are computed for the drawn points
//! only; the numbers in the header and the top of the colour scale are always
//! those of the whole input.
use crate::dual::DevelopableType3;
use crate::error::Result;
use crate::fit::regression::Sign;
use crate::geom::bbox3;
use crate::io::svg::xml_escape;
use crate::pattern::FlatPattern;
use crate::report::FitRunReport;
use crate::segment::Frame;
use std::fmt::Write as _;
use std::path::Path;

mod pictures;
mod scene;
mod sheet;
use pictures::{deviation_svg, pattern_svg, regression_top_svg, surface_svg, wedge_svg};
pub(crate) use scene::stratified_subset;
use scene::Views;
pub use sheet::{render_sheet, write_sheet_report_html};

/// Most triangles drawn in one 3D picture; larger inputs are clustered down. A
/// picture of 560 × 460 px shows 4 000 triangles at about 8 px each, finer than
/// the eye follows a colour map; a report of four such pictures stays under a
/// megabyte, whatever the input's sampling (12 000 made a 2.4 MB report for a
/// 42 KB beam of 14 planes).
pub const MAX_TRIANGLES: usize = 4_000;

/// What became of a segment, for drawing.
#[derive(Clone, Debug)]
pub enum SegmentState {
    /// a planar face
    Planar,
    /// a fitted developable
    Curved,
    /// not fitted within the tolerance (the reason)
    Failed(String),
}

/// The curve of regression and its control, in the segment's frame (paper §4.4).
#[derive(Clone, Debug)]
pub struct RegressionView {
    /// the segment's frame (local x along the rulings)
    pub frame: Frame,
    /// the fitted surface, local frame
    pub surface: DevelopableType3,
    /// the data points to draw, local frame: every k-th of them (about a thousand)
    /// and those extreme in x or in y (so their bounding rectangle is the data's)
    pub points: Vec<[f64; 3]>,
    /// the interval `[aⱼ, bⱼ]` of each control point of `(u₀'', u₁'')` (`None` = free)
    pub intervals: Vec<Option<(f64, f64)>>,
    /// the control points `(u₀''ⱼ, u₁''ⱼ)` (Lemma 6)
    pub control_points: Vec<[f64; 2]>,
    /// the component `K±` holding every constrained control point, if one does
    pub cone: Option<Sign>,
    /// the check's one-line account
    pub note: String,
    /// true if the surface is the constrained fit
    pub constrained: bool,
}

/// One segment as drawn: the input it covers and what was fitted to it.
#[derive(Clone, Debug)]
pub struct SegmentView {
    /// name (source part and segment index)
    pub name: String,
    /// planar, curved or failed
    pub state: SegmentState,
    /// the input points drawn (world): all of them, or for large inputs a stratified
    /// subset (one per cell of a grid, every boundary point, and the worst point)
    pub points: Vec<[f64; 3]>,
    /// point-to-surface distance of each drawn point (model units); NaN where unknown
    pub deviation: Vec<f64>,
    /// triangles over `points`
    pub triangles: Vec<[u32; 3]>,
    /// the largest deviation over all the segment's input points, as the fit
    /// measured it (what report.json reports); NaN where not fitted
    pub max_deviation: f64,
    /// number of input points and triangles of the segment (before the subset)
    pub input_size: (usize, usize),
    /// the input's boundary loops (world)
    pub boundary: Vec<Vec<[f64; 3]>>,
    /// rulings of the fitted surface, clipped to the trim (world)
    pub rulings: Vec<[[f64; 3]; 2]>,
    /// the curve of regression (world), broken where it leaves the neighbourhood of the data
    pub regression_curve: Vec<Vec<[f64; 3]>>,
    /// the regression control, curved segments of degree ≥ 2 only
    pub regression: Option<RegressionView>,
}

/// Everything the report draws.
#[derive(Clone, Debug)]
pub struct ReportInput<'a> {
    /// the run's report (the header's numbers)
    pub report: &'a FitRunReport,
    /// the segments, in report order
    pub segments: Vec<SegmentView>,
    /// the flat pattern (absent on a refusal)
    pub pattern: Option<&'a FlatPattern>,
}

/// Writes `report.html` for `input` to `path`, atomically.
///
/// # Errors
/// [`crate::Error::Output`] when the file cannot be written.
pub fn write_report_html(path: &Path, input: &ReportInput) -> Result<()> {
    crate::io::atomic::write_atomic(path, render(input).as_bytes())
}

/// The report as an HTML document.
pub fn render(input: &ReportInput) -> String {
    let mut out = String::with_capacity(1 << 20);
    // writing into a String cannot fail
    let _ = render_into(&mut out, input);
    out
}

pub(crate) const CSS: &str = "body{font-family:sans-serif;margin:16px 24px;color:#1b1b1b;background:#ffffff}\
h1{font-size:22px;margin:0 0 8px}h2{font-size:17px;margin:22px 0 6px}\
table.summary{border-collapse:collapse;font-size:13px}table.summary td{padding:2px 10px;border-bottom:1px solid #e3e3e3}\
td.k{color:#555}.status-ok{color:#11772b;font-weight:bold}.status-bad{color:#b3261e;font-weight:bold}\
div.row{display:flex;flex-wrap:wrap;gap:14px;align-items:flex-start}figure{margin:6px 0}figcaption{font-size:12px;color:#444;max-width:660px}\
svg{background:#fbfbfb;border:1px solid #d6d6d6}ul.notes{font-size:12px;color:#444}";

/// Segment colours (distinct hues, readable on white).
const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

fn seg_colour(i: usize) -> [u8; 3] {
    PALETTE[i % PALETTE.len()]
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn shade(c: [u8; 3], f: f64) -> [u8; 3] {
    c.map(|v| (v as f64 * f + 255.0 * (1.0 - f) * 0.15).clamp(0.0, 255.0) as u8)
}

/// A number for people: 4 significant digits, scientific outside [1e-3, 1e6).
fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return if v.is_nan() { "n/a".into() } else { "∞".into() };
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Full precision for `data-value` (shortest round-trip form, as `report.json` has it).
fn full(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() && (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else if v.is_finite() {
        format!("{v:e}")
    } else {
        "null".into()
    }
}

fn render_into(out: &mut String, input: &ReportInput) -> std::fmt::Result {
    let r = input.report;
    let name = r.input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| r.input.display().to_string());
    let u = r.units.as_str();
    out.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    writeln!(out, "<title>torse fit: {}</title><style>{CSS}</style></head>\n<body>", xml_escape(&name))?;
    writeln!(out, "<h1>torse fit: {}</h1>", xml_escape(&name))?;
    out.push_str("<table class=\"summary\" id=\"summary\">\n");
    let ok = r.status == "ok";
    writeln!(
        out,
        "<tr data-key=\"status\" data-value=\"{}\"><td class=\"k\">status</td><td class=\"{}\">{}</td></tr>",
        xml_escape(&r.status),
        if ok { "status-ok" } else { "status-bad" },
        xml_escape(&r.status)
    )?;
    writeln!(out, "<tr data-key=\"input\" data-value=\"{0}\"><td class=\"k\">input</td><td>{0}</td></tr>", xml_escape(&r.input.display().to_string()))?;
    writeln!(out, "<tr data-key=\"units\" data-value=\"{0}\"><td class=\"k\">units</td><td>{0}</td></tr>", xml_escape(u))?;
    let row = |out: &mut String, key: &str, label: &str, v: f64, unit: &str| {
        let _ = writeln!(out, "<tr data-key=\"{key}\" data-value=\"{}\"><td class=\"k\">{label}</td><td>{} {unit}</td></tr>", full(v), fmt(v));
    };
    let u2 = format!("{u}²");
    row(out, "bbox_diagonal", "bounding-box diagonal", r.bbox_diagonal, u);
    row(out, "tolerance", "tolerance", r.tolerance, u);
    row(out, "max_deviation", "max deviation (point to surface)", r.max_deviation, u);
    row(out, "rms_deviation", "rms deviation", r.rms_deviation, u);
    row(out, "area_3d", "area 3D", r.area_3d, &u2);
    row(out, "area_flat", "area flat", r.area_flat, &u2);
    if let Some(d) = &r.development {
        row(out, "development.max_length_error_rel", "isometry: max relative length error", d.max_length_error_rel, "");
        row(out, "development.area_error_rel", "isometry: relative area error", d.area_error_rel, "");
    }
    let (np, nc) = input.segments.iter().fold((0, 0), |a, s| match s.state {
        SegmentState::Planar => (a.0 + 1, a.1),
        _ => (a.0, a.1 + 1),
    });
    writeln!(
        out,
        "<tr data-key=\"segments\" data-value=\"{}\"><td class=\"k\">segments</td><td>{} ({np} planar, {nc} curved)</td></tr>",
        input.segments.len(),
        input.segments.len()
    )?;
    out.push_str("</table>\n");
    for s in &input.segments {
        if let SegmentState::Failed(why) = &s.state {
            writeln!(out, "<p class=\"status-bad\">{}: not fitted ({})</p>", xml_escape(&s.name), xml_escape(why))?;
        }
    }

    let views = Views::new(&input.segments);
    out.push_str("<h2>Fitted surface</h2>\n<div class=\"row\">");
    for (vi, (view, label)) in [(&views.oblique, "oblique view"), (&views.top, "top view (along the least principal axis)")].into_iter().enumerate() {
        out.push_str("<figure>");
        surface_svg(out, input, view, &format!("surface-{vi}"))?;
        writeln!(out, "<figcaption>Rulings of each fitted segment (one colour per segment) over the shaded input, the input's boundary in black, the curve of regression dashed where it comes near; {label}.</figcaption></figure>")?;
    }
    out.push_str("</div>\n<h2>Deviation</h2>\n<div class=\"row\">");
    // the scale runs to the largest deviation over all input points, as the fits
    // measured it (report.json), not only over the points drawn
    let drawn_max = input.segments.iter().flat_map(|s| s.deviation.iter().copied()).filter(|d| d.is_finite()).fold(0.0f64, f64::max);
    let vmax = input
        .segments
        .iter()
        .filter(|s| !matches!(s.state, SegmentState::Failed(_)))
        .map(|s| s.max_deviation)
        .filter(|d| d.is_finite())
        .fold(drawn_max, f64::max);
    let (drawn_tris, input_tris, input_pts) =
        input.segments.iter().fold((0, 0, 0), |a, s| (a.0 + s.triangles.len(), a.1 + s.input_size.1, a.2 + s.input_size.0));
    let subset = if drawn_tris < input_tris {
        format!(" ({drawn_tris} of the {input_tris} input triangles drawn, between a stratified subset of the points that holds each segment's worst one)")
    } else {
        String::new()
    };
    for (vi, (view, label)) in [(&views.oblique, "oblique view"), (&views.back, "opposite side")].into_iter().enumerate() {
        out.push_str("<figure>");
        deviation_svg(out, input, view, vmax, &format!("deviation-{vi}"))?;
        writeln!(
            out,
            "<figcaption>Distance of each input point from its segment's fitted surface, in {u}, over the input triangles{subset}; {label}. The colour scale runs to the largest deviation over all {input_pts} input points as the fit measured it (report.json), {} {u} (tolerance {} {u}).</figcaption></figure>",
            fmt(vmax),
            fmt(r.tolerance)
        )?;
    }
    out.push_str("</div>\n");
    writeln!(out, "<p id=\"deviation-scale\" data-max=\"{}\" data-tolerance=\"{}\"></p>", full(vmax), full(r.tolerance))?;

    out.push_str("<h2>Flat pattern</h2>\n");
    match input.pattern {
        Some(p) if !p.pieces.is_empty() => {
            out.push_str("<figure>");
            pattern_svg(out, p, u)?;
            out.push_str("<figcaption>The development: outlines, bend lines (dashed red) and overall dimensions; the same pattern as development.dxf / development.svg.</figcaption></figure>\n");
        }
        _ => out.push_str("<p>No flat pattern (the input was not developed).</p>\n"),
    }

    let curved: Vec<(usize, &SegmentView, &RegressionView)> =
        input.segments.iter().enumerate().filter_map(|(i, s)| s.regression.as_ref().map(|r| (i, s, r))).collect();
    if !curved.is_empty() {
        out.push_str("<h2>Curve of regression</h2>\n");
    }
    for (i, s, rv) in curved {
        write!(out, "<h3 style=\"font-size:14px;margin:12px 0 2px\">{}</h3>\n<div class=\"row\">", xml_escape(&s.name))?;
        out.push_str("<figure>");
        regression_top_svg(out, rv, seg_colour(i), &format!("regression-{i}"))?;
        write!(
            out,
            "<figcaption>Top view of the segment in its frame (x along the rulings): data points, rulings, the band kept clear of the curve of regression (red, one x-interval per knot span, §4.4), and the curve of regression (blue, where it comes into view). {}</figcaption></figure>",
            xml_escape(&rv.note)
        )?;
        out.push_str("<figure>");
        wedge_svg(out, rv, &format!("wedges-{i}"))?;
        writeln!(
            out,
            "<figcaption>Control polygon of (u₀'', u₁'') (Lemma 6) against the forbidden double wedges (x₀ + a x₁)(x₀ + b x₁) ≤ 0 of the control points' intervals (Lemma 5, grey); a point is green in its K⁺, blue in its K⁻, red inside its wedge. {}{}</figcaption></figure>",
            match rv.cone {
                Some(Sign::Plus) => "All constrained control points lie in K⁺.",
                Some(Sign::Minus) => "All constrained control points lie in K⁻.",
                None => "The control points are not in one component.",
            },
            if rv.constrained { " The surface is the constrained fit." } else { "" }
        )?;
        out.push_str("</div>\n");
    }
    if !r.notes.is_empty() {
        out.push_str("<h2>Notes</h2>\n<ul class=\"notes\">");
        for n in &r.notes {
            write!(out, "<li>{}</li>", xml_escape(n))?;
        }
        out.push_str("</ul>\n");
    }
    out.push_str("</body></html>\n");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pictures::dev_colour;
    use super::scene::decimate;
    use super::*;

    #[test]
    fn numbers_for_people() {
        assert_eq!(fmt(0.0), "0");
        assert_eq!(fmt(1.23456), "1.235");
        assert_eq!(fmt(123.456), "123.5");
        assert_eq!(fmt(2.5e-7), "2.500e-7");
        assert_eq!(full(0.1), "0.1");
    }

    #[test]
    fn colour_map_runs_from_blue_to_red() {
        let (a, b) = (dev_colour(0.0), dev_colour(1.0));
        assert!(a[2] > a[0] && b[0] > b[2]);
        assert_eq!(dev_colour(f64::NAN), a);
    }

    #[test]
    fn clustering_reduces_a_grid_and_keeps_the_worst_deviation() {
        let n = 200;
        let mut points = Vec::new();
        let mut deviation = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                points.push([i as f64, j as f64, 0.0]);
                deviation.push(if i == 77 && j == 123 { 5.0 } else { 0.1 });
            }
        }
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let v = |a: usize, b: usize| (a * (n + 1) + b) as u32;
                triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        let s = SegmentView {
            name: "grid".into(),
            state: SegmentState::Planar,
            points,
            deviation,
            triangles,
            max_deviation: 5.0,
            input_size: (0, 0),
            boundary: vec![],
            rulings: vec![],
            regression_curve: vec![],
            regression: None,
        };
        let m = decimate(&s, 2000);
        assert!(m.triangles.len() <= 2000 + 2000 / 3 && m.triangles.len() > 500, "{}", m.triangles.len());
        assert_eq!(m.deviation.iter().copied().fold(0.0, f64::max), 5.0);
    }

    #[test]
    fn stratified_subset_keeps_the_boundary_and_the_worst_point_within_budget() {
        let n = 300;
        let v = |a: usize, b: usize| (a * (n + 1) + b) as u32;
        let mut points = Vec::new();
        for i in 0..=n {
            for j in 0..=n {
                points.push([i as f64, j as f64, 0.01 * ((i * j) % 7) as f64]);
            }
        }
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..n {
                triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        let mut ring: Vec<usize> = (0..n).map(|j| v(0, j) as usize).collect();
        ring.extend((0..n).map(|i| v(i, n) as usize));
        ring.extend((0..n).map(|j| v(n, n - j) as usize));
        ring.extend((0..n).map(|i| v(n - i, 0) as usize));
        let worst = v(151, 77) as usize;
        let (drawn, tris) = stratified_subset(&points, &triangles, std::slice::from_ref(&ring), 5000, Some(worst));
        assert!(tris.len() <= 5000 && tris.len() > 1500, "{}", tris.len());
        assert!(drawn.contains(&(worst as u32)));
        assert!(ring.iter().all(|b| drawn.contains(&(*b as u32))));
        assert!(tris.iter().flatten().all(|&c| (c as usize) < drawn.len()));
        // the same input gives the same subset
        assert_eq!(stratified_subset(&points, &triangles, std::slice::from_ref(&ring), 5000, Some(worst)), (drawn, tris));
        // a small mesh is drawn whole
        let (d, t) = stratified_subset(&points, &triangles[..100], &[], 5000, None);
        assert_eq!((d.len(), t.len()), (points.len(), 100));
    }
}
