//! The report's SVG pictures: the fitted surface's rulings over the input, the
//! deviation map, the flat pattern, and per curved segment its curve of regression
//! against the region kept clear (figs. 5, 7) and the wedges of Lemma 5 (figs. 4, 6).
use super::scene::{frame_of, pt, quantise, sorted_triangles, Frame2, Triangles, View3};
use super::{fmt, full, hex, seg_colour, shade, RegressionView, ReportInput, SegmentState, SegmentView};
use crate::fit::regression::region_at;
use crate::io::svg::{nice_length, xml_escape};
use crate::pattern::FlatPattern;
use std::fmt::Write as _;

pub(crate) fn svg_open(out: &mut String, id: &str, w: f64, h: f64) -> std::fmt::Result {
    write!(out, "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{id}\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">")
}

pub(crate) fn surface_svg(out: &mut String, input: &ReportInput, view: &View3, id: &str) -> std::fmt::Result {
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

pub(crate) fn polylines<'b>(out: &mut String, lines: impl Iterator<Item = &'b Vec<[f64; 3]>>, view: &View3, fr: &Frame2, closed: bool) {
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
pub(crate) fn legend_lines(n: usize) -> usize {
    n.min(6)
}

pub(crate) fn legend_segments(out: &mut String, segs: &[SegmentView], h: f64) -> std::fmt::Result {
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
pub(crate) fn dev_colour(f: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 6] =
        [[48.0, 18.0, 120.0], [40.0, 90.0, 190.0], [30.0, 160.0, 160.0], [80.0, 190.0, 80.0], [240.0, 210.0, 40.0], [215.0, 40.0, 30.0]];
    let f = if f.is_finite() { f.clamp(0.0, 1.0) } else { 0.0 };
    let x = f * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let u = x - i as f64;
    [0, 1, 2].map(|k| (STOPS[i][k] * (1.0 - u) + STOPS[i + 1][k] * u).round() as u8)
}

pub(crate) fn deviation_svg(out: &mut String, input: &ReportInput, view: &View3, vmax: f64, id: &str) -> std::fmt::Result {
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

pub(crate) fn pattern_svg(out: &mut String, p: &FlatPattern, unit: &str) -> std::fmt::Result {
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

pub(crate) fn centroid(ring: &[[f64; 2]]) -> Option<[f64; 2]> {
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

pub(crate) fn arrow_line(out: &mut String, a: [f64; 2], b: [f64; 2]) -> std::fmt::Result {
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

pub(crate) const W2: f64 = 640.0;

pub(crate) const H2: f64 = 440.0;

/// Top view of a segment in its frame: data, rulings, the band kept clear (per knot
/// span the generator pieces with `x ∈ [a, b]`) and the curve of regression.
pub(crate) fn regression_top_svg(out: &mut String, rv: &RegressionView, colour: [u8; 3], id: &str) -> std::fmt::Result {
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
pub(crate) fn wedge_svg(out: &mut String, rv: &RegressionView, id: &str) -> std::fmt::Result {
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
