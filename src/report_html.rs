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
use crate::dual::{cross3, dot3, norm3, sub3, DevelopableType3};
use crate::error::Result;
use crate::fit::regression::{data_intervals, region_at, second_derivative_dim, second_derivative_points, Sign};
use crate::io::svg::{nice_length, xml_escape};
use crate::pattern::FlatPattern;
use crate::pipeline::run::{FitRunReport, SegmentResult, SegmentSamples};
use crate::pipeline::segment_fit::{FittedSegment, LocalFrame};
use std::fmt::Write as _;
use std::path::Path;

mod sheet;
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
    pub frame: LocalFrame,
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
                    seg.points.iter().map(|p| dot3(&sub3(p, origin), normal).abs()).enumerate().max_by(|a, b| a.1.total_cmp(&b.1)).map(|(k, _)| k)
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
                    view.deviation = view.points.iter().map(|p| dot3(&sub3(p, origin), normal).abs()).collect();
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
            view.rulings.push([f.frame.to_world(&surf.point(t, a)), f.frame.to_world(&surf.point(t, b))]);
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
        let r = 1.5 * norm3(&sub3(&hi, &lo)).max(1e-300);
        let mut cur: Vec<[f64; 3]> = Vec::new();
        let m = 1500;
        for q in 0..=m {
            let t = t0 + (t1 - t0) * q as f64 / m as f64;
            match surf.regression_x(t).map(|x| surf.point(t, x)) {
                Some(p) if norm3(&sub3(&p, &c)) <= r => cur.push(f.frame.to_world(&p)),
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

fn bbox3(p: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let mut it = p.iter().filter(|q| q.iter().all(|v| v.is_finite()));
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), q| ([0, 1, 2].map(|k| lo[k].min(q[k])), [0, 1, 2].map(|k| hi[k].max(q[k])))))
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

/// An orthographic view: rows of `r` are screen x, screen y (up) and the direction
/// towards the viewer.
#[derive(Clone, Copy, Debug)]
struct View3 {
    r: [[f64; 3]; 3],
}

impl View3 {
    fn apply(&self, p: &[f64; 3]) -> [f64; 3] {
        [dot3(&self.r[0], p), dot3(&self.r[1], p), dot3(&self.r[2], p)]
    }
    /// Turned by `yaw` about screen y, then `pitch` about screen x.
    fn turned(&self, yaw: f64, pitch: f64) -> View3 {
        let (cy, sy, cp, sp) = (yaw.cos(), yaw.sin(), pitch.cos(), pitch.sin());
        let x = [0, 1, 2].map(|k| cy * self.r[0][k] - sy * self.r[2][k]);
        let z = [0, 1, 2].map(|k| sy * self.r[0][k] + cy * self.r[2][k]);
        let y = self.r[1];
        View3 { r: [x, [0, 1, 2].map(|k| cp * y[k] - sp * z[k]), [0, 1, 2].map(|k| sp * y[k] + cp * z[k])] }
    }
}

struct Views {
    top: View3,
    oblique: View3,
    back: View3,
}

impl Views {
    /// Views from the principal axes of all input points: the top view looks along
    /// the least axis, so it shows the input's largest extent.
    fn new(segs: &[SegmentView]) -> Views {
        let pts: Vec<&[f64; 3]> = segs.iter().flat_map(|s| s.points.iter()).filter(|p| p.iter().all(|v| v.is_finite())).collect();
        let n = pts.len().max(1) as f64;
        let c = pts.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        for p in &pts {
            let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
            m += d * d.transpose();
        }
        let e = m.symmetric_eigen();
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
        let col = |i: usize| {
            let v = e.eigenvectors.column(i);
            [v[0], v[1], v[2]]
        };
        let (ex, ey) = (col(idx[0]), col(idx[1]));
        let ez = cross3(&ex, &ey);
        let ok = [ex, ey, ez].iter().all(|v| v.iter().all(|x| x.is_finite())) && norm3(&ez) > 0.5;
        let top = View3 { r: if ok { [ex, ey, ez] } else { [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] } };
        let oblique = top.turned(30f64.to_radians(), 35f64.to_radians());
        let back = top.turned(210f64.to_radians(), -35f64.to_radians());
        Views { top, oblique, back }
    }
}

/// A picture frame: maps model coordinates (after a view) to SVG pixels, y up.
struct Frame2 {
    w: f64,
    h: f64,
    scale: f64,
    ox: f64,
    oy: f64,
}

impl Frame2 {
    fn fit(lo: [f64; 2], hi: [f64; 2], w: f64, h: f64, pad: f64) -> Frame2 {
        let (dx, dy) = ((hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300));
        let scale = ((w - 2.0 * pad) / dx).min((h - 2.0 * pad) / dy);
        let scale = if scale.is_finite() && scale > 0.0 { scale } else { 1.0 };
        let ox = 0.5 * w - scale * 0.5 * (lo[0] + hi[0]);
        let oy = 0.5 * h + scale * 0.5 * (lo[1] + hi[1]);
        Frame2 { w, h, scale, ox, oy }
    }
    fn px(&self, p: [f64; 2]) -> [f64; 2] {
        [self.ox + self.scale * p[0], self.oy - self.scale * p[1]]
    }
}

/// Filled triangles in drawing order, each stroked in its own colour so
/// antialiasing leaves no seams. Colours are CSS classes (the picture's `<style>`),
/// and consecutive triangles of one colour share a `<path>`: a few tens of bytes
/// per triangle.
#[derive(Default)]
struct Triangles {
    classes: Vec<(String, String)>,
    index: std::collections::HashMap<(String, String), usize>,
    body: String,
    run: Option<usize>,
}

impl Triangles {
    fn add(&mut self, fill: &str, stroke: &str, q: &[[f64; 2]; 3]) {
        let key = (fill.to_string(), stroke.to_string());
        let n = self.classes.len();
        let c = *self.index.entry(key.clone()).or_insert(n);
        if c == n {
            self.classes.push(key);
        }
        if self.run != Some(c) {
            if self.run.is_some() {
                self.body.push_str("\"/>");
            }
            let _ = write!(self.body, "<path class=\"t{c}\" d=\"");
            self.run = Some(c);
        }
        let _ = write!(self.body, "M{:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z", q[0][0], q[0][1], q[1][0], q[1][1], q[2][0], q[2][1]);
    }
    fn finish(mut self, out: &mut String, id: &str) {
        if self.run.is_some() {
            self.body.push_str("\"/>");
        }
        out.push_str("<style>");
        for (i, (f, s)) in self.classes.iter().enumerate() {
            let _ = write!(out, "#{id} .t{i}{{fill:{f};stroke:{s}}}");
        }
        out.push_str("</style>");
        out.push_str(&self.body);
    }
}

/// Shading steps: coarse enough that neighbouring triangles share a colour.
fn quantise(f: f64, steps: f64) -> f64 {
    (f * steps).round() / steps
}

fn pt(out: &mut String, p: [f64; 2]) {
    let _ = write!(out, "{:.1},{:.1} ", p[0], p[1]);
}

/// A triangle set ready to draw: positions, per-vertex deviation, triangles.
struct DrawMesh {
    points: Vec<[f64; 3]>,
    deviation: Vec<f64>,
    triangles: Vec<[u32; 3]>,
}

/// The segment's triangles, clustered down to about `budget` when there are more:
/// vertices are merged per cell of a grid (positions averaged, the largest deviation
/// kept, so the worst places stay visible), degenerate triangles dropped.
fn decimate(s: &SegmentView, budget: usize) -> DrawMesh {
    let valid = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < s.points.len());
    let tris: Vec<[u32; 3]> = s.triangles.iter().copied().filter(valid).collect();
    if tris.len() <= budget.max(1) {
        return DrawMesh { points: s.points.clone(), deviation: s.deviation.clone(), triangles: tris };
    }
    let area: f64 = tris
        .iter()
        .map(|t| {
            let p = t.map(|v| s.points[v as usize]);
            0.5 * norm3(&cross3(&sub3(&p[1], &p[0]), &sub3(&p[2], &p[0])))
        })
        .sum();
    let Some((lo, _)) = bbox3(&s.points) else { return DrawMesh { points: vec![], deviation: vec![], triangles: vec![] } };
    // vertices on the boundary keep their place, so neighbouring segments still meet
    // (while that thins the triangles enough)
    let mut edges: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    for t in &tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut on_boundary = vec![false; s.points.len()];
    for (&(a, b), &c) in &edges {
        if c == 1 {
            on_boundary[a as usize] = true;
            on_boundary[b as usize] = true;
        }
    }
    let mut cell = (area / (0.5 * budget as f64)).sqrt().max(1e-300);
    let mut best = None;
    for round in 0..8 {
        // (after three rounds the boundary is clustered too: a CAD face's triangles
        // are mostly along its edges, and pinned they would not thin at all)
        let pin = round < 3;
        let mut id: std::collections::HashMap<[i64; 3], u32> = std::collections::HashMap::new();
        let mut sum: Vec<([f64; 3], f64, f64)> = Vec::new();
        let map: Vec<u32> = s
            .points
            .iter()
            .zip(&s.deviation)
            .enumerate()
            .map(|(v, (p, d))| {
                let key = if pin && on_boundary[v] { [i64::MIN, v as i64, 0] } else { [0, 1, 2].map(|k| ((p[k] - lo[k]) / cell).floor() as i64) };
                let i = *id.entry(key).or_insert_with(|| {
                    sum.push(([0.0; 3], 0.0, f64::NAN));
                    (sum.len() - 1) as u32
                });
                let e = &mut sum[i as usize];
                for k in 0..3 {
                    e.0[k] += p[k];
                }
                e.1 += 1.0;
                if d.is_finite() {
                    e.2 = if e.2.is_nan() { *d } else { e.2.max(*d) };
                }
                i
            })
            .collect();
        let mut seen = std::collections::HashSet::new();
        let t2: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| t.map(|v| map[v as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter(|t| {
                let mut k = *t;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
        let done = t2.len() <= budget + budget / 3;
        best = Some(DrawMesh { points: sum.iter().map(|e| e.0.map(|v| v / e.1)).collect(), deviation: sum.iter().map(|e| e.2).collect(), triangles: t2 });
        if done {
            break;
        }
        cell *= 1.4;
    }
    best.unwrap_or(DrawMesh { points: vec![], deviation: vec![], triangles: vec![] })
}

/// A fast hasher for the integer keys of the subset (cell coordinates, vertex
/// triples): multiply–rotate (FxHash), deterministic.
#[derive(Default, Clone, Copy)]
struct FxHasher(u64);

impl std::hash::Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type FxBuild = std::hash::BuildHasherDefault<FxHasher>;

/// The points and triangles to draw of a mesh, at most `budget` triangles when it
/// has more: a stratified subset of the points, one per cell of a uniform grid
/// (the lowest-numbered point of the cell, or `keep` in its cell), every boundary
/// point (so neighbouring segments still meet), and the triangles between the
/// cells' points (a triangle whose corners fall into three different cells becomes
/// the triangle of their representatives, each once). The cell grows until the
/// budget is met; each larger cell clusters the previous level's points and
/// triangles (not the whole mesh again), so the cost is one pass over the mesh.
/// Returns the input indices of the drawn points and the triangles over them.
/// Deterministic.
fn stratified_subset(points: &[[f64; 3]], triangles: &[[u32; 3]], boundary: &[Vec<usize>], budget: usize, keep: Option<usize>) -> (Vec<u32>, Vec<[u32; 3]>) {
    use std::collections::{HashMap, HashSet};
    let n = points.len();
    // (this runs beside the writing of the large files: one thread, no copies)
    let valid = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < n);
    let tris: std::borrow::Cow<[[u32; 3]]> = if triangles.iter().all(valid) {
        std::borrow::Cow::Borrowed(triangles)
    } else {
        std::borrow::Cow::Owned(triangles.iter().copied().filter(valid).collect())
    };
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    if tris.len() <= budget.max(1) || n > u32::MAX as usize {
        return ((0..n as u32).collect(), tris.into_owned());
    }
    // the area sets only the first cell size: from at most 2¹⁶ evenly spaced triangles
    let stride = tris.len().div_ceil(1 << 16);
    let sampled: f64 = tris
        .iter()
        .step_by(stride)
        .map(|t| {
            let p = t.map(|v| points[v as usize]);
            0.5 * norm3(&cross3(&sub3(&p[1], &p[0]), &sub3(&p[2], &p[0])))
        })
        .filter(|a| a.is_finite())
        .sum();
    let area = sampled * (tris.len() as f64 / tris.len().div_ceil(stride) as f64);
    let Some((lo, _)) = bbox3(points) else { return (Vec::new(), Vec::new()) };
    let mut on_boundary = vec![false; n];
    for &v in boundary.iter().flatten().filter(|&&v| v < n) {
        on_boundary[v] = true;
    }
    let keep = keep.filter(|&k| k < n);
    // about two triangles per cell of a surface
    let mut cell = (area / (0.5 * budget as f64)).sqrt().max(1e-300);
    // the current level: input index of each node (ascending), triangles over nodes
    let mut nodes: Vec<u32> = (0..n as u32).collect();
    let mut level = tris;
    let mut kept_node = keep.map(|k| k as u32);
    for round in 0..12 {
        let mut id: HashMap<[i64; 3], u32, FxBuild> = HashMap::with_capacity_and_hasher(4 * budget, FxBuild::default());
        // cluster of each node; each cluster's representative (an input index)
        let mut reps: Vec<u32> = Vec::new();
        let mut map = vec![u32::MAX; nodes.len()];
        for (c, &v) in nodes.iter().enumerate() {
            let p = &points[v as usize];
            if !finite(p) {
                continue;
            }
            map[c] = if on_boundary[v as usize] {
                reps.push(v);
                (reps.len() - 1) as u32
            } else {
                let key = [0, 1, 2].map(|k| ((p[k] - lo[k]) / cell).floor() as i64);
                *id.entry(key).or_insert_with(|| {
                    reps.push(v);
                    (reps.len() - 1) as u32
                })
            };
        }
        // the kept point represents its cluster
        let kept_cluster = kept_node.and_then(|k| nodes.binary_search(&k).ok()).map(|c| map[c]).filter(|&c| c != u32::MAX);
        if let (Some(c), Some(k)) = (kept_cluster, kept_node) {
            reps[c as usize] = k;
        }
        let mut seen: HashSet<[u32; 3], FxBuild> = HashSet::with_capacity_and_hasher(2 * budget, FxBuild::default());
        let t2: Vec<[u32; 3]> = level
            .iter()
            .map(|t| t.map(|v| map[v as usize]))
            .filter(|t| t.iter().all(|&c| c != u32::MAX) && t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter(|t| {
                let mut k = *t;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
        let count = t2.len();
        // only the clusters some triangle uses (and the kept point) are kept, in the
        // order the triangles first use them
        let mut used = vec![u32::MAX; reps.len()];
        let mut drawn: Vec<u32> = Vec::new();
        let renum = |c: u32, used: &mut Vec<u32>, drawn: &mut Vec<u32>| {
            if used[c as usize] == u32::MAX {
                used[c as usize] = drawn.len() as u32;
                drawn.push(reps[c as usize]);
            }
            used[c as usize]
        };
        let t3: Vec<[u32; 3]> = t2.iter().map(|t| t.map(|c| renum(c, &mut used, &mut drawn))).collect();
        if let Some(c) = kept_cluster {
            renum(c, &mut used, &mut drawn);
        }
        if count <= budget || round == 11 {
            return (drawn, t3);
        }
        // the next level clusters this one: its nodes in ascending input order (so a
        // cell's representative is again its lowest-numbered point)
        let mut order: Vec<u32> = (0..drawn.len() as u32).collect();
        order.sort_unstable_by_key(|&i| drawn[i as usize]);
        let mut rank = vec![0u32; drawn.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        nodes = order.iter().map(|&i| drawn[i as usize]).collect();
        level = t3.iter().map(|t| t.map(|c| rank[c as usize])).collect();
        kept_node = kept_cluster.map(|c| reps[c as usize]);
        // the triangle count goes as the inverse square of the cell size
        cell *= (count as f64 / budget as f64).sqrt().max(1.05) * 1.02;
    }
    (Vec::new(), Vec::new())
}

fn budgets(segs: &[SegmentView]) -> Vec<usize> {
    let total: usize = segs.iter().map(|s| s.triangles.len()).sum::<usize>().max(1);
    segs.iter().map(|s| if total <= MAX_TRIANGLES { s.triangles.len() } else { (MAX_TRIANGLES * s.triangles.len() / total).max(16) }).collect()
}

const W3: f64 = 560.0;
const H3: f64 = 460.0;

/// The frame of a 3D picture: all input points and rulings in view.
fn frame_of(segs: &[SegmentView], view: &View3) -> Frame2 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in segs.iter().flat_map(|s| s.points.iter().chain(s.rulings.iter().flatten())) {
        let q = view.apply(p);
        if q.iter().all(|v| v.is_finite()) {
            lo = [lo[0].min(q[0]), lo[1].min(q[1])];
            hi = [hi[0].max(q[0]), hi[1].max(q[1])];
        }
    }
    if !(lo[0] <= hi[0]) {
        lo = [0.0, 0.0];
        hi = [1.0, 1.0];
    }
    // the segment legend sits below the drawing
    let legend = 14.0 * legend_lines(segs.len()) as f64;
    let mut fr = Frame2::fit(lo, hi, W3, H3 - legend, 20.0);
    fr.h = H3;
    fr
}

/// Triangles of all segments, depth-sorted back to front: (depth, segment, 2D corners, view normal z, deviation).
#[allow(clippy::type_complexity)]
fn sorted_triangles(segs: &[SegmentView], view: &View3, fr: &Frame2) -> Vec<(f64, usize, [[f64; 2]; 3], f64, f64)> {
    // Sheets modelled as thin solids put two faces within a hair of each other; depth
    // sorting by centroids interleaves them. Triangles facing the viewer (counter-
    // clockwise on screen, outward for consistently oriented input) are drawn as if a
    // hundredth of the model's size nearer, so the near face wins.
    let all_pts: Vec<[f64; 3]> = segs.iter().flat_map(|s| s.points.iter().copied()).collect();
    let bias = bbox3(&all_pts).map_or(0.0, |(lo, hi)| 0.01 * norm3(&sub3(&hi, &lo)));
    let mut all = Vec::new();
    for ((si, s), budget) in segs.iter().enumerate().zip(budgets(segs)) {
        let m = decimate(s, budget);
        let pv: Vec<[f64; 3]> = m.points.iter().map(|p| view.apply(p)).collect();
        for t in &m.triangles {
            let q = t.map(|v| pv[v as usize]);
            if q.iter().flatten().any(|v| !v.is_finite()) {
                continue;
            }
            let n = cross3(&sub3(&q[1], &q[0]), &sub3(&q[2], &q[0]));
            let l = norm3(&n);
            let nz = if l > 0.0 { (n[2] / l).abs() } else { 0.0 };
            let depth = (q[0][2] + q[1][2] + q[2][2]) / 3.0 + if n[2] > 0.0 { bias } else { 0.0 };
            let dev = t.iter().map(|&v| m.deviation[v as usize]).fold(f64::NAN, |a, d| {
                if d.is_finite() {
                    if a.is_nan() {
                        d
                    } else {
                        a.max(d)
                    }
                } else {
                    a
                }
            });
            all.push((depth, si, q.map(|p| fr.px([p[0], p[1]])), nz, dev));
        }
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all
}

fn svg_open(out: &mut String, id: &str, w: f64, h: f64) -> std::fmt::Result {
    write!(out, "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{id}\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">")
}

fn surface_svg(out: &mut String, input: &ReportInput, view: &View3, id: &str) -> std::fmt::Result {
    let segs = &input.segments;
    let fr = frame_of(segs, view);
    svg_open(out, id, fr.w, fr.h)?;
    out.push_str("<g stroke-width=\"0.4\" stroke-linejoin=\"round\">");
    let mut tris = Triangles::default();
    for (_, si, q, nz, _) in sorted_triangles(segs, view, &fr) {
        let base = seg_colour(si).map(|v| (0.35 * v as f64 + 0.65 * 225.0) as u8);
        let c = hex(shade(base, 0.55 + 0.45 * quantise(nz, 24.0)));
        tris.add(&c, &c, &q);
    }
    tris.finish(out, id);
    out.push_str("</g>\n<g fill=\"none\" stroke-width=\"1.3\" stroke-linecap=\"round\">");
    for (si, s) in segs.iter().enumerate() {
        if s.rulings.is_empty() {
            continue;
        }
        write!(out, "<g class=\"rulings\" stroke=\"{}\">", hex(shade(seg_colour(si), 0.8)))?;
        for r in &s.rulings {
            let (a, b) = (view.apply(&r[0]), view.apply(&r[1]));
            let (a, b) = (fr.px([a[0], a[1]]), fr.px([b[0], b[1]]));
            write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\"/>", a[0], a[1], b[0], b[1])?;
        }
        out.push_str("</g>");
    }
    out.push_str("</g>\n<g fill=\"none\" stroke=\"#111111\" stroke-width=\"1.2\">");
    polylines(out, segs.iter().flat_map(|s| s.boundary.iter()), view, &fr, true);
    out.push_str("</g>\n");
    write!(out, "<clipPath id=\"{id}-clip\"><rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\"/></clipPath>", fr.w, fr.h)?;
    write!(out, "<g fill=\"none\" stroke=\"#c00000\" stroke-width=\"1.6\" stroke-dasharray=\"6 3\" clip-path=\"url(#{id}-clip)\">")?;
    polylines(out, segs.iter().flat_map(|s| s.regression_curve.iter()), view, &fr, false);
    out.push_str("</g>\n");
    legend_segments(out, segs, fr.h)?;
    out.push_str("</svg>");
    Ok(())
}

fn polylines<'b>(out: &mut String, lines: impl Iterator<Item = &'b Vec<[f64; 3]>>, view: &View3, fr: &Frame2, closed: bool) {
    for l in lines {
        if l.len() < 2 {
            continue;
        }
        out.push_str(if closed { "<polygon points=\"" } else { "<polyline points=\"" });
        for p in l {
            let q = view.apply(p);
            if q.iter().all(|v| v.is_finite()) {
                pt(out, fr.px([q[0], q[1]]));
            }
        }
        out.push_str("\"/>");
    }
}

/// Lines of the segment legend: at most six, the last one "… more" when they do not fit.
fn legend_lines(n: usize) -> usize {
    n.min(6)
}

fn legend_segments(out: &mut String, segs: &[SegmentView], h: f64) -> std::fmt::Result {
    let lines = legend_lines(segs.len());
    let n = if segs.len() > lines { lines - 1 } else { lines };
    out.push_str("<g font-size=\"11\" fill=\"#222222\">");
    for (i, s) in segs.iter().take(n).enumerate() {
        let y = h - 8.0 - 14.0 * (lines - 1 - i) as f64;
        let kind = match s.state {
            SegmentState::Planar => "planar",
            SegmentState::Curved => "developable",
            SegmentState::Failed(_) => "not fitted",
        };
        write!(out, "<rect x=\"8\" y=\"{:.1}\" width=\"10\" height=\"10\" fill=\"{}\"/>", y - 9.0, hex(seg_colour(i)))?;
        write!(out, "<text x=\"22\" y=\"{y:.1}\">{} ({kind})</text>", xml_escape(&s.name))?;
    }
    if segs.len() > n {
        write!(out, "<text x=\"8\" y=\"{:.1}\">… {} more segments</text>", h - 8.0, segs.len() - n)?;
    }
    out.push_str("</g>");
    Ok(())
}

/// Colour map for deviations: dark blue (0) through teal, green, yellow to red (max).
fn dev_colour(f: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 6] =
        [[48.0, 18.0, 120.0], [40.0, 90.0, 190.0], [30.0, 160.0, 160.0], [80.0, 190.0, 80.0], [240.0, 210.0, 40.0], [215.0, 40.0, 30.0]];
    let f = if f.is_finite() { f.clamp(0.0, 1.0) } else { 0.0 };
    let x = f * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let u = x - i as f64;
    [0, 1, 2].map(|k| (STOPS[i][k] * (1.0 - u) + STOPS[i + 1][k] * u).round() as u8)
}

fn deviation_svg(out: &mut String, input: &ReportInput, view: &View3, vmax: f64, id: &str) -> std::fmt::Result {
    let segs = &input.segments;
    let fr = frame_of(segs, view);
    let legend_w = 96.0;
    svg_open(out, id, fr.w + legend_w, fr.h)?;
    write!(
        out,
        "<defs><pattern id=\"{id}-hatch\" width=\"8\" height=\"8\" patternUnits=\"userSpaceOnUse\"><rect width=\"8\" height=\"8\" fill=\"#f1d6d6\"/><path d=\"M0 8 L8 0\" stroke=\"#a01818\" stroke-width=\"1.5\"/></pattern></defs>"
    )?;
    out.push_str("<g stroke-width=\"0.4\" stroke-linejoin=\"round\">");
    let scale = if vmax > 0.0 { vmax } else { 1.0 };
    let mut tris = Triangles::default();
    for (_, si, q, nz, dev) in sorted_triangles(segs, view, &fr) {
        let fill = if matches!(segs[si].state, SegmentState::Failed(_)) || !dev.is_finite() {
            format!("url(#{id}-hatch)")
        } else {
            hex(shade(dev_colour(quantise(dev / scale, 64.0)), 0.8 + 0.2 * quantise(nz, 8.0)))
        };
        let stroke = if fill.starts_with('#') { fill.clone() } else { "none".to_string() };
        tris.add(&fill, &stroke, &q);
    }
    tris.finish(out, id);
    out.push_str("</g>\n");
    // failed segments carry their index, for the list of reasons above the pictures
    out.push_str("<g font-size=\"13\" font-weight=\"bold\" fill=\"#7a0d0d\" text-anchor=\"middle\">");
    for (si, s) in segs.iter().enumerate().filter(|(_, s)| matches!(s.state, SegmentState::Failed(_))) {
        let n = s.points.len().max(1) as f64;
        let c = s.points.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
        let q = view.apply(&c);
        if q.iter().all(|v| v.is_finite()) {
            let p = fr.px([q[0], q[1]]);
            write!(out, "<text x=\"{:.1}\" y=\"{:.1}\" stroke=\"#ffffff\" stroke-width=\"3\" paint-order=\"stroke\">segment {si}</text>", p[0], p[1])?;
        }
    }
    out.push_str("</g>\n");
    let (x0, y0, bw, bh) = (fr.w + 14.0, 30.0, 18.0, fr.h - 90.0);
    if segs.iter().any(|s| matches!(s.state, SegmentState::Failed(_))) {
        write!(out, "<rect x=\"{x0:.1}\" y=\"{:.1}\" width=\"{bw}\" height=\"12\" fill=\"url(#{id}-hatch)\"/>", y0 + bh + 18.0)?;
        write!(out, "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">not fitted</text>", x0 - 8.0, y0 + bh + 44.0)?;
    }
    if !(vmax > 0.0) {
        out.push_str("</svg>");
        return Ok(());
    }
    // legend: a bar of 40 steps, ticks in model units
    let u = input.report.units.as_str();
    out.push_str("<g class=\"legend\" font-size=\"11\" fill=\"#222222\">");
    let steps = 40;
    for k in 0..steps {
        let f = (k as f64 + 0.5) / steps as f64;
        let y = y0 + bh * (1.0 - (k + 1) as f64 / steps as f64);
        write!(out, "<rect x=\"{x0:.1}\" y=\"{y:.1}\" width=\"{bw}\" height=\"{:.2}\" fill=\"{}\"/>", bh / steps as f64 + 0.3, hex(dev_colour(f)))?;
    }
    for k in 0..=4 {
        let f = k as f64 / 4.0;
        let y = y0 + bh * (1.0 - f);
        write!(out, "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#222222\"/>", x0 + bw, x0 + bw + 4.0)?;
        write!(out, "<text x=\"{:.1}\" y=\"{:.1}\">{}</text>", x0 + bw + 6.0, y + 4.0, fmt(f * vmax))?;
    }
    write!(out, "<text x=\"{x0:.1}\" y=\"{:.1}\">{}</text>", y0 - 12.0, xml_escape(u))?;
    let tol = input.report.tolerance;
    if tol > 0.0 && tol < vmax {
        let y = y0 + bh * (1.0 - tol / vmax);
        write!(out, "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#000000\" stroke-width=\"2\"/>", x0 - 3.0, x0 + bw + 3.0)?;
    }
    out.push_str("</g></svg>");
    Ok(())
}

fn pattern_svg(out: &mut String, p: &FlatPattern, unit: &str) -> std::fmt::Result {
    let all: Vec<[f64; 2]> =
        p.pieces.iter().flat_map(|q| q.outline.iter().chain(q.holes.iter().flatten())).copied().filter(|q| q[0].is_finite() && q[1].is_finite()).collect();
    let lo = all.iter().fold([f64::INFINITY; 2], |a, q| [a[0].min(q[0]), a[1].min(q[1])]);
    let hi = all.iter().fold([f64::NEG_INFINITY; 2], |a, q| [a[0].max(q[0]), a[1].max(q[1])]);
    let (lo, hi) = if lo[0] <= hi[0] { (lo, hi) } else { ([0.0, 0.0], [1.0, 1.0]) };
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let width = 1100.0;
    let aspect = (h / w.max(1e-300)).clamp(0.1, 10.0);
    let height = ((width - 160.0) * aspect).min(520.0) + 150.0;
    // room for the dimension lines left (70 px) and below, the scale bar at the bottom
    let mut fr = Frame2::fit(lo, hi, width - 90.0, height - 110.0, 0.0);
    fr.ox += 70.0;
    fr.oy += 20.0;
    fr.w = width;
    fr.h = height;
    svg_open(out, "pattern", width, height)?;
    out.push_str("<g fill=\"#dbe6f2\" stroke=\"#000000\" stroke-width=\"1.2\" fill-rule=\"evenodd\">");
    for piece in &p.pieces {
        out.push_str("<path d=\"");
        for ring in std::iter::once(&piece.outline).chain(piece.holes.iter()) {
            for (i, q) in ring.iter().filter(|q| q[0].is_finite() && q[1].is_finite()).enumerate() {
                let s = fr.px(*q);
                write!(out, "{}{:.2} {:.2} ", if i == 0 { "M" } else { "L" }, s[0], s[1])?;
            }
            out.push('Z');
        }
        out.push_str("\"/>");
    }
    out.push_str("</g>\n<g stroke=\"#d01010\" stroke-width=\"1\" stroke-dasharray=\"8 4\">");
    for b in p.pieces.iter().flat_map(|q| q.bend_lines.iter()) {
        let (a, c) = (fr.px(b[0]), fr.px(b[1]));
        if a.iter().chain(&c).all(|v| v.is_finite()) {
            write!(out, "<line class=\"bend\" x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\"/>", a[0], a[1], c[0], c[1])?;
        }
    }
    out.push_str("</g>\n<g font-size=\"12\" fill=\"#333333\" text-anchor=\"middle\">");
    for piece in &p.pieces {
        // a label wider than its piece would only clutter
        let pw = piece.outline.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, q| (a.0.min(q[0]), a.1.max(q[0])));
        let fits = (pw.1 - pw.0) * fr.scale >= 6.5 * piece.label.chars().count() as f64;
        if let (Some(c), false, true) = (centroid(&piece.outline), piece.label.is_empty(), fits) {
            let s = fr.px(c);
            write!(out, "<text x=\"{:.1}\" y=\"{:.1}\">{}</text>", s[0], s[1], xml_escape(&piece.label))?;
        }
    }
    out.push_str("</g>\n");
    // overall dimensions
    let a = fr.px(lo);
    let b = fr.px(hi);
    let yd = a[1] + 26.0;
    let xd = a[0] - 26.0;
    out.push_str("<g id=\"dimensions\" stroke=\"#1a1a1a\" stroke-width=\"1\" fill=\"#1a1a1a\" font-size=\"13\">");
    write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke-dasharray=\"2 2\"/>", a[0], a[1] + 4.0, a[0], yd + 6.0)?;
    write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke-dasharray=\"2 2\"/>", b[0], a[1] + 4.0, b[0], yd + 6.0)?;
    arrow_line(out, [a[0], yd], [b[0], yd])?;
    write!(
        out,
        "<text class=\"dim\" data-value=\"{}\" x=\"{:.1}\" y=\"{:.1}\" stroke=\"none\" text-anchor=\"middle\">{} {unit}</text>",
        full(w),
        0.5 * (a[0] + b[0]),
        yd + 17.0,
        fmt(w)
    )?;
    write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke-dasharray=\"2 2\"/>", a[0] - 4.0, a[1], xd - 6.0, a[1])?;
    write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke-dasharray=\"2 2\"/>", a[0] - 4.0, b[1], xd - 6.0, b[1])?;
    arrow_line(out, [xd, a[1]], [xd, b[1]])?;
    let my = 0.5 * (a[1] + b[1]);
    write!(
        out,
        "<text class=\"dim\" data-value=\"{}\" x=\"{:.1}\" y=\"{my:.1}\" stroke=\"none\" text-anchor=\"middle\" transform=\"rotate(-90 {:.1} {my:.1})\">{} {unit}</text>",
        full(h),
        xd - 8.0,
        xd - 8.0,
        fmt(h)
    )?;
    out.push_str("</g>\n");
    // scale bar
    let len = nice_length(0.25 * w.max(h));
    let (sx, sy) = (a[0], height - 18.0);
    write!(
        out,
        "<g id=\"scale-bar\" fill=\"#000000\" font-size=\"12\"><rect x=\"{sx:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"5\"/>",
        sy - 5.0,
        len * fr.scale
    )?;
    write!(out, "<text x=\"{:.1}\" y=\"{sy:.1}\">{} {unit}</text></g>", sx + len * fr.scale + 8.0, fmt(len))?;
    write!(
        out,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"13\" text-anchor=\"end\">overall {} × {} {unit}, {} piece(s)</text>",
        width - 12.0,
        height - 12.0,
        fmt(w),
        fmt(h),
        p.pieces.len()
    )?;
    out.push_str("</svg>");
    Ok(())
}

fn centroid(ring: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = ring.len();
    if n < 3 {
        return None;
    }
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (p, q) = (ring[i], ring[(i + 1) % n]);
        let c = p[0] * q[1] - q[0] * p[1];
        a += c;
        cx += (p[0] + q[0]) * c;
        cy += (p[1] + q[1]) * c;
    }
    (a.abs() > 0.0).then(|| [cx / (3.0 * a), cy / (3.0 * a)]).filter(|c| c[0].is_finite() && c[1].is_finite())
}

fn arrow_line(out: &mut String, a: [f64; 2], b: [f64; 2]) -> std::fmt::Result {
    write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\"/>", a[0], a[1], b[0], b[1])?;
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
    let (ux, uy) = (d[0] / l, d[1] / l);
    for (p, s) in [(a, 1.0), (b, -1.0)] {
        let (tx, ty) = (p[0] + s * 8.0 * ux, p[1] + s * 8.0 * uy);
        write!(
            out,
            "<polygon stroke=\"none\" points=\"{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}\"/>",
            p[0],
            p[1],
            tx - 3.0 * uy,
            ty + 3.0 * ux,
            tx + 3.0 * uy,
            ty - 3.0 * ux
        )?;
    }
    Ok(())
}

const W2: f64 = 640.0;
const H2: f64 = 440.0;

/// Top view of a segment in its frame: data, rulings, the band kept clear (per knot
/// span the generator pieces with `x ∈ [a, b]`) and the curve of regression.
fn regression_top_svg(out: &mut String, rv: &RegressionView, colour: [u8; 3], id: &str) -> std::fmt::Result {
    let surf = &rv.surface;
    let space = surf.space();
    let (t0, t1) = space.domain();
    let xy: Vec<[f64; 2]> = rv.points.iter().map(|p| [p[0], p[1]]).collect();
    let lo = xy.iter().fold([f64::INFINITY; 2], |a, q| [a[0].min(q[0]), a[1].min(q[1])]);
    let hi = xy.iter().fold([f64::NEG_INFINITY; 2], |a, q| [a[0].max(q[0]), a[1].max(q[1])]);
    let (lo, hi) = if lo[0] <= hi[0] { (lo, hi) } else { ([0.0, 0.0], [1.0, 1.0]) };
    // some room around the data so a curve of regression close beside it shows
    let pad = 0.3 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let fr = Frame2::fit([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad], W2, H2, 10.0);
    svg_open(out, id, W2, H2)?;
    write!(out, "<clipPath id=\"{id}-clip\"><rect x=\"0\" y=\"0\" width=\"{W2}\" height=\"{H2}\"/></clipPath><g clip-path=\"url(#{id}-clip)\">")?;
    // the band: one polygon per run of parameters with a region
    let n = 600;
    let mut runs: Vec<Vec<([f64; 2], [f64; 2])>> = Vec::new();
    let mut cur = Vec::new();
    for q in 0..=n {
        let t = t0 + (t1 - t0) * q as f64 / n as f64;
        match region_at(space, &rv.intervals, t) {
            Some((a, b)) => {
                let (pa, pb) = (surf.point(t, a), surf.point(t, b));
                cur.push((fr.px([pa[0], pa[1]]), fr.px([pb[0], pb[1]])));
            }
            None => {
                if cur.len() >= 2 {
                    runs.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    out.push_str("<g class=\"band\" fill=\"#f3b7b2\" fill-opacity=\"0.75\" stroke=\"#d46a61\" stroke-width=\"0.8\">");
    for run in &runs {
        out.push_str("<polygon points=\"");
        for (a, _) in run {
            pt(out, *a);
        }
        for (_, b) in run.iter().rev() {
            pt(out, *b);
        }
        out.push_str("\"/>");
    }
    out.push_str("</g>\n");
    // rulings over the data's x-range at every tenth of the parameter range
    write!(out, "<g stroke=\"{}\" stroke-width=\"0.8\" stroke-opacity=\"0.7\">", hex(shade(colour, 0.7)))?;
    for q in 0..=20 {
        let t = t0 + (t1 - t0) * q as f64 / 20.0;
        let (a, b) = (surf.point(t, lo[0]), surf.point(t, hi[0]));
        let (a, b) = (fr.px([a[0], a[1]]), fr.px([b[0], b[1]]));
        write!(out, "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\"/>", a[0], a[1], b[0], b[1])?;
    }
    out.push_str("</g>\n<g fill=\"#444444\">");
    for p in &xy {
        let s = fr.px(*p);
        write!(out, "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"1.6\" height=\"1.6\"/>", s[0] - 0.8, s[1] - 0.8)?;
    }
    out.push_str("</g>\n");
    // the curve of regression, broken at points at infinity and far outside the view
    let far = 20.0 * (W2 + H2);
    let mut d = String::new();
    let mut pen = false;
    let mut drawn = 0usize;
    for q in 0..=3000 {
        let t = t0 + (t1 - t0) * q as f64 / 3000.0;
        match surf.regression_x(t).map(|x| surf.point(t, x)) {
            Some(p) => {
                let s = fr.px([p[0], p[1]]);
                if s.iter().all(|v| v.is_finite() && v.abs() < far) {
                    let _ = write!(d, "{}{:.1} {:.1} ", if pen { "L" } else { "M" }, s[0], s[1]);
                    pen = true;
                    if (0.0..=W2).contains(&s[0]) && (0.0..=H2).contains(&s[1]) {
                        drawn += 1;
                    }
                    continue;
                }
                pen = false;
            }
            None => pen = false,
        }
    }
    // a cone's curve of regression is one point (its apex): mark the samples too
    out.push_str("<g fill=\"#1f4fd1\">");
    for q in 0..=60 {
        let t = t0 + (t1 - t0) * q as f64 / 60.0;
        if let Some(p) = surf.regression_x(t).map(|x| surf.point(t, x)) {
            let s = fr.px([p[0], p[1]]);
            if s.iter().all(|v| v.is_finite() && v.abs() < far) {
                write!(out, "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\"/>", s[0], s[1])?;
            }
        }
    }
    out.push_str("</g>");
    if !d.is_empty() {
        write!(out, "<path class=\"regression\" fill=\"none\" stroke=\"#1f4fd1\" stroke-width=\"2\" d=\"{d}\"/>")?;
    }
    out.push_str("</g>\n");
    let msg = if drawn == 0 { "curve of regression: outside this view" } else { "curve of regression (blue)" };
    write!(out, "<g font-size=\"11\" fill=\"#222222\"><text x=\"8\" y=\"16\">{msg}; kept-clear band (red); x →, y ↑ (segment frame)</text></g>")?;
    out.push_str("</svg>");
    Ok(())
}

/// The plane of `(x₀, x₁) = (u₀'', u₁'')` (Lemma 5/6): forbidden wedges, the control
/// polygon and the curve `(u₀''(t), u₁''(t))`. The axes are scaled separately (the
/// two coordinates have different units); lines through the origin stay lines.
fn wedge_svg(out: &mut String, rv: &RegressionView, id: &str) -> std::fmt::Result {
    let surf = &rv.surface;
    let (t0, t1) = surf.space().domain();
    let curve: Vec<[f64; 2]> = (0..=400)
        .map(|q| {
            let (a, b) = surf.ders(t0 + (t1 - t0) * q as f64 / 400.0);
            [a[2], b[2]]
        })
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let pts = &rv.control_points;
    let mut lo = [0.0f64, 0.0];
    let mut hi = [0.0f64, 0.0];
    for p in pts.iter().chain(&curve).filter(|p| p[0].is_finite() && p[1].is_finite()) {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    let span = [(hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300)];
    // the axis that is (nearly) zero gets a symmetric range of the other's share
    let span = [if span[0] <= 1e-12 * span[1] { span[1] } else { span[0] }, if span[1] <= 1e-12 * span[0] { span[0] } else { span[1] }];
    let lo = [lo[0] - 0.12 * span[0], lo[1] - 0.12 * span[1]];
    let hi = [hi[0] + 0.12 * span[0], hi[1] + 0.12 * span[1]];
    let (m, w, h) = (40.0, W2, H2);
    let sx = (w - 2.0 * m) / (hi[0] - lo[0]);
    let sy = (h - 2.0 * m) / (hi[1] - lo[1]);
    let px = |p: [f64; 2]| [m + (p[0] - lo[0]) * sx, h - m - (p[1] - lo[1]) * sy];
    svg_open(out, id, w, h)?;
    write!(out, "<clipPath id=\"{id}-clip\"><rect x=\"{m}\" y=\"{m}\" width=\"{}\" height=\"{}\"/></clipPath>", w - 2.0 * m, h - 2.0 * m)?;
    // the union of the wedges in one translucent group (overlaps do not darken)
    let o = px([0.0, 0.0]);
    let reach = 4.0 * (w + h);
    let mut seen: Vec<(f64, f64)> = Vec::new();
    let mut widest = 0.0f64;
    write!(out, "<g class=\"wedges\" clip-path=\"url(#{id}-clip)\" opacity=\"0.35\" fill=\"#7a7a7a\" stroke=\"#4a4a4a\" stroke-width=\"1\">")?;
    for &(a, b) in rv.intervals.iter().flatten() {
        let tol = 1e-6 * (a.abs() + b.abs()).max(1e-300);
        if seen.iter().any(|s| (s.0 - a).abs() <= tol && (s.1 - b).abs() <= tol) {
            continue;
        }
        seen.push((a, b));
        // x₀ + s x₁ = 0 has direction (−s, 1); on screen (−s sx, −sy)
        let dir = |s: f64| {
            let v = [-s * sx, -sy];
            let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
            [v[0] / l, v[1] / l]
        };
        let (da, db) = (dir(a), dir(b));
        widest = widest.max((da[0] * db[1] - da[1] * db[0]).abs().asin());
        let mid = [da[0] + db[0], da[1] + db[1]];
        let ml = (mid[0] * mid[0] + mid[1] * mid[1]).sqrt().max(1e-12);
        let mid = [mid[0] / ml, mid[1] / ml];
        for sgn in [1.0, -1.0] {
            out.push_str("<polygon points=\"");
            pt(out, o);
            for d in [da, mid, db] {
                pt(out, [o[0] + sgn * reach * d[0], o[1] + sgn * reach * d[1]]);
            }
            out.push_str("\"/>");
        }
    }
    out.push_str("</g>\n");
    // axes through the origin
    write!(
        out,
        "<g stroke=\"#555555\" stroke-width=\"1\"><line x1=\"{m}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\"/><line x1=\"{:.1}\" y1=\"{m}\" x2=\"{:.1}\" y2=\"{:.1}\"/></g>",
        o[1].clamp(m, h - m),
        w - m,
        o[1].clamp(m, h - m),
        o[0].clamp(m, w - m),
        o[0].clamp(m, w - m),
        h - m
    )?;
    write!(out, "<g font-size=\"12\" fill=\"#222222\"><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">x₀ = u₀'' →</text><text x=\"{m}\" y=\"{:.1}\">↑ x₁ = u₁''</text>", w - m, h - m + 16.0, m - 8.0)?;
    write!(
        out,
        "<text x=\"{m}\" y=\"{:.1}\">window u₀'' ∈ [{}, {}], u₁'' ∈ [{}, {}] (axes scaled separately)</text></g>",
        h - 8.0,
        fmt(lo[0]),
        fmt(hi[0]),
        fmt(lo[1]),
        fmt(hi[1])
    )?;
    if !seen.is_empty() && widest < 0.01 {
        write!(out, "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#222222\">the wedges are under 1/100 rad wide at this scale: they lie along the x₁ axis</text>", m + 4.0, m + 14.0)?;
    }
    write!(out, "<g clip-path=\"url(#{id}-clip)\">")?;
    if curve.len() >= 2 {
        out.push_str("<polyline class=\"second-derivative\" fill=\"none\" stroke=\"#9a9a9a\" stroke-width=\"3\" points=\"");
        for p in &curve {
            pt(out, px(*p));
        }
        out.push_str("\"/>");
    }
    if pts.len() >= 2 {
        out.push_str("<polyline class=\"control-polygon\" fill=\"none\" stroke=\"#111111\" stroke-width=\"1.2\" points=\"");
        for p in pts {
            pt(out, px(*p));
        }
        out.push_str("\"/>");
    }
    for (p, iv) in pts.iter().zip(rv.intervals.iter().chain(std::iter::repeat(&None))) {
        let c = match iv {
            None => "#9a9a9a",
            Some((a, b)) => {
                let (ea, eb) = (p[0] + a * p[1], p[0] + b * p[1]);
                if ea > 0.0 && eb > 0.0 {
                    "#1a9a3a"
                } else if ea < 0.0 && eb < 0.0 {
                    "#1f4fd1"
                } else {
                    "#d01010"
                }
            }
        };
        let s = px(*p);
        write!(out, "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"{c}\" stroke=\"#000000\" stroke-width=\"0.6\"/>", s[0], s[1])?;
    }
    out.push_str("</g></svg>");
    Ok(())
}

#[cfg(test)]
mod tests {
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
