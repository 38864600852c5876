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
use crate::dual::{dot3, norm3, sub3, DevelopableType3};
use crate::error::Result;
use crate::fit::regression::{data_intervals, second_derivative_dim, second_derivative_points, Sign};
use crate::geom::bbox3;
use crate::io::svg::xml_escape;
use crate::pattern::FlatPattern;
use crate::pipeline::run::{FitRunReport, SegmentResult, SegmentSamples};
use crate::pipeline::segment_fit::FittedSegment;
use crate::segment::Frame;
use std::fmt::Write as _;
use std::path::Path;

mod pictures;
mod scene;
mod sheet;
use pictures::{deviation_svg, pattern_svg, regression_top_svg, surface_svg, wedge_svg};
use scene::{stratified_subset, Views};
pub use sheet::{render_sheet, write_sheet_report_html};

/// Most triangles drawn in one 3D picture; larger inputs are clustered down. A
/// picture of 560 × 460 px shows 4 000 triangles at about 8 px each, finer than
/// the eye follows a colour map; a report of four such pictures stays under a
/// megabyte, whatever the input's sampling (12 000 made a 2.4 MB report for a
/// 42 KB beam of 14 planes).
pub const MAX_TRIANGLES: usize = 4_000;

/// Padding of the data band, relative to the x-extent of the data; the value the
/// segment fit uses for [`crate::fit::regression::RegressionOptions::data_band`].
const DATA_BAND_PAD: f64 = 0.02;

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

impl<'a> ReportInput<'a> {
    /// Builds the report's input from what `torse fit` has: the segments' samples,
    /// the results of the segments that were fitted (in order, skipping the indices
    /// in `failed`, as `run_fit` collects them), and the flat pattern.
    ///
    /// Large segments are reduced to a stratified subset of their points for
    /// drawing ([`MAX_TRIANGLES`] triangles in all), and the deviations drawn are
    /// the ones the report states: each sample's distance to the faces as written
    /// where measured ([`crate::pipeline::segment_fit::FittedSegment::written_deviation`]), else computed for the
    /// drawn points only, in parallel ([`crate::fit::foot_point`] on the fit's final
    /// point data); plane distances for planar faces. The subset holds the fit's worst point, and the
    /// colour scale runs to the fit's reported maximum in any case.
    pub fn from_pipeline(
        report: &'a FitRunReport,
        segments: &[SegmentSamples],
        results: &[SegmentResult],
        failed: &[(usize, String)],
        pattern: Option<&'a FlatPattern>,
    ) -> Self {
        use rayon::prelude::*;
        let mut views = Vec::with_capacity(segments.len());
        let mut next = results.iter();
        let total: usize = segments.iter().map(|s| s.triangles.len()).sum::<usize>().max(1);
        for (i, seg) in segments.iter().enumerate() {
            let boundary = seg.boundary.iter().map(|l| l.iter().filter_map(|&v| seg.points.get(v).copied()).collect()).collect();
            let failed_why = failed.iter().find(|f| f.0 == i).map(|f| f.1.clone());
            let result = if failed_why.is_some() { None } else { next.next() };
            // the point the picture must not lose: the fit's worst one
            let worst = match result {
                Some(SegmentResult::Curved(f)) if f.fit.points.len() == seg.points.len() => Some(f.deviation().worst),
                Some(SegmentResult::Planar { origin, normal, .. }) => {
                    seg.points.iter().map(|p| dot3(sub3(p, origin), normal).abs()).enumerate().max_by(|a, b| a.1.total_cmp(&b.1)).map(|(k, _)| k)
                }
                _ => None,
            };
            let budget = if total <= MAX_TRIANGLES { seg.triangles.len() } else { (MAX_TRIANGLES * seg.triangles.len() / total).max(16) };
            let (drawn, triangles) = stratified_subset(&seg.points, &seg.triangles, &seg.boundary, budget, worst);
            let mut view = SegmentView {
                name: format!("segment {i}: {}", seg.name),
                state: SegmentState::Planar,
                points: drawn.iter().map(|&v| seg.points[v as usize]).collect(),
                deviation: vec![f64::NAN; drawn.len()],
                triangles,
                max_deviation: f64::NAN,
                input_size: (seg.points.len(), seg.triangles.len()),
                boundary,
                rulings: Vec::new(),
                regression_curve: Vec::new(),
                regression: None,
            };
            if let Some(why) = failed_why {
                view.state = SegmentState::Failed(why);
                views.push(view);
                continue;
            }
            match result {
                Some(SegmentResult::Planar { origin, normal, deviation, .. }) => {
                    view.deviation = view.points.iter().map(|p| dot3(sub3(p, origin), normal).abs()).collect();
                    view.max_deviation = deviation.0;
                }
                Some(SegmentResult::Curved(f)) => {
                    view.state = SegmentState::Curved;
                    if let Some(d) = f.written_deviation.as_ref().filter(|d| d.len() == seg.points.len()) {
                        // the distances the report states: to the faces as written
                        view.deviation = drawn.iter().map(|&v| d[v as usize]).collect();
                    } else if f.fit.points.len() == seg.points.len() {
                        let surf = f.surface();
                        view.deviation = drawn
                            .par_iter()
                            .with_min_len(256)
                            .map(|&v| {
                                let pd = &f.fit.points[v as usize];
                                let d = crate::fit::foot_point(surf, &pd.p, pd.t).1;
                                // as the fit measured it: a local foot point above the
                                // reported maximum is rechecked by the global scan
                                if d > f.deviation().max {
                                    d.min(crate::fit::foot_point_global(surf, &pd.p, 64).1)
                                } else {
                                    d
                                }
                            })
                            .collect();
                    }
                    view.max_deviation = f.deviation().max;
                    fill_curved(&mut view, f);
                }
                Some(SegmentResult::Circular(c)) => {
                    view.state = SegmentState::Curved;
                    if let Some(d) = c.written_deviation.as_ref().filter(|d| d.len() == seg.points.len()) {
                        view.deviation = drawn.iter().map(|&v| d[v as usize]).collect();
                    }
                    view.max_deviation = c.deviation.max;
                }
                Some(SegmentResult::RuledCad(c)) => {
                    view.state = SegmentState::Curved;
                    if let Some(d) = c.written_deviation.as_ref().filter(|d| d.len() == seg.points.len()) {
                        view.deviation = drawn.iter().map(|&v| d[v as usize]).collect();
                    }
                    view.max_deviation = c.deviation.max;
                    let region = c.face.development.region();
                    let (t0, t1) = region.t_range();
                    for q in 0..=24 {
                        let t = t0 + (t1 - t0) * (q as f64 + 0.5) / 25.0;
                        for (a, b) in region.x_intervals(t) {
                            view.rulings.push([c.face.surface.point(a, t), c.face.surface.point(b, t)]);
                        }
                    }
                }
                None => view.state = SegmentState::Failed("no result".into()),
            }
            views.push(view);
        }
        ReportInput { report, segments: views, pattern }
    }
}

fn fill_curved(view: &mut SegmentView, f: &FittedSegment) {
    let surf = f.surface();
    let (t0, t1) = surf.space().domain();
    let outer: Option<&Vec<[f64; 2]>> = f.trim_tx.first().filter(|l| l.len() >= 3);
    let (tlo, thi) = outer.map_or((t0, t1), |l| l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p[0]), a.1.max(p[0]))));
    let n = 24;
    for q in 0..=n {
        let t = tlo + (thi - tlo) * (q as f64 + 0.5) / (n as f64 + 1.0);
        let runs = match outer {
            Some(l) => polygon_runs(l, t),
            None => vec![f.slab],
        };
        for (a, b) in runs {
            view.rulings.push([f.frame.to_world(surf.point(t, a)), f.frame.to_world(surf.point(t, b))]);
        }
    }
    // the curve of regression near the data (within three times its extent)
    // (one pass over the data: no copy of it)
    let (mut extreme, mut lo, mut hi) = ([0usize; 4], [f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (i, p) in f.fit.points.iter().enumerate().filter(|(_, p)| p.p.iter().all(|v| v.is_finite())) {
        for k in 0..2 {
            if p.p[k] < lo[k] {
                extreme[2 * k] = i;
            }
            if p.p[k] > hi[k] {
                extreme[2 * k + 1] = i;
            }
        }
        lo = [0, 1, 2].map(|k| lo[k].min(p.p[k]));
        hi = [0, 1, 2].map(|k| hi[k].max(p.p[k]));
    }
    let step = (f.fit.points.len() / 1000).max(1);
    let mut local: Vec<[f64; 3]> = f.fit.points.iter().step_by(step).map(|p| p.p).collect();
    if lo[0] <= hi[0] {
        local.extend(extreme.iter().map(|&i| f.fit.points[i].p));
    }
    if lo[0] <= hi[0] {
        let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        let r = 1.5 * norm3(sub3(hi, lo)).max(1e-300);
        let mut cur: Vec<[f64; 3]> = Vec::new();
        let m = 1500;
        for q in 0..=m {
            let t = t0 + (t1 - t0) * q as f64 / m as f64;
            match surf.regression_x(t).map(|x| surf.point(t, x)) {
                Some(p) if norm3(sub3(p, c)) <= r => cur.push(f.frame.to_world(p)),
                _ => {
                    if cur.len() >= 2 {
                        view.regression_curve.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                }
            }
        }
        if cur.len() >= 2 {
            view.regression_curve.push(cur);
        }
    }
    if surf.space().degree() < 2 {
        return;
    }
    let Ok(control_points) = second_derivative_points(surf) else { return };
    let m = second_derivative_dim(surf.space());
    let (intervals, note, cone, constrained) = match f.regression.as_ref() {
        Some(r) if r.region.len() == m => (r.region.clone(), r.note.clone(), r.cone, r.constrained),
        // the check belongs to another space (a refined or truncated fit): the data
        // band of this surface's space, as the fit would have enforced it
        other => (
            data_intervals(&f.fit.points, surf.space(), DATA_BAND_PAD),
            other.map_or_else(|| "the curve of regression was not controlled".to_string(), |r| r.note.clone()),
            None,
            other.is_some_and(|r| r.constrained),
        ),
    };
    let cone = cone.or_else(|| common_cone(&control_points, &intervals));
    view.regression = Some(RegressionView { frame: f.frame, surface: surf.clone(), points: local, intervals, control_points, cone, note, constrained });
}

/// The component `K±` holding every constrained control point (Lemma 6), if one does.
fn common_cone(pts: &[[f64; 2]], iv: &[Option<(f64, f64)>]) -> Option<Sign> {
    Sign::both().into_iter().find(|s| {
        let f = s.factor();
        pts.iter().zip(iv).all(|(p, iv)| iv.is_none_or(|(a, b)| f * (p[0] + a * p[1]) > 0.0 && f * (p[0] + b * p[1]) > 0.0))
    })
}

/// The x-intervals where the line `t = const` crosses the interior of a closed
/// polygon in `(t, x)` (even-odd rule).
fn polygon_runs(poly: &[[f64; 2]], t: f64) -> Vec<(f64, f64)> {
    let mut xs = Vec::new();
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        if (p[0] > t) != (q[0] > t) {
            xs.push(p[1] + (t - p[0]) / (q[0] - p[0]) * (q[1] - p[1]));
        }
    }
    xs.retain(|x| x.is_finite());
    xs.sort_by(f64::total_cmp);
    xs.chunks_exact(2).map(|c| (c[0], c[1])).collect()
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
    fn runs_of_a_square_and_an_annulus() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]];
        assert_eq!(polygon_runs(&sq, 0.5), vec![(0.0, 2.0)]);
        assert!(polygon_runs(&sq, 1.5).is_empty());
        // a U shape: two runs
        let u = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [2.0, 3.0], [2.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        assert_eq!(polygon_runs(&u, 0.5), vec![(0.0, 3.0)]);
        assert_eq!(polygon_runs(&u, 1.5), vec![(0.0, 1.0)]);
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
