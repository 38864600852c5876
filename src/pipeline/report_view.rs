//! What report.html draws, taken from the pipeline's segments and results: the
//! input each segment covers (decimated to what a picture shows), its deviations as
//! the report states them, the fitted surface's rulings and curve of regression, and
//! the regression control (§4.4). [`crate::report_html`] only draws it.
use super::run::{FitRunReport, SegmentResult, SegmentSamples};
use super::segment_fit::FittedSegment;
use crate::dual::{dot3, norm3, sub3};
use crate::fit::regression::{data_intervals, second_derivative_dim, second_derivative_points, Sign};
use crate::pattern::FlatPattern;
use crate::report_html::{stratified_subset, RegressionView, ReportInput, SegmentState, SegmentView, MAX_TRIANGLES};

/// Padding of the data band, relative to the x-extent of the data; the value the
/// segment fit uses for [`crate::fit::regression::RegressionOptions::data_band`].
const DATA_BAND_PAD: f64 = 0.02;

/// The input of report.html from what `torse fit` has: the segments' samples,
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
pub fn report_input<'a>(
    report: &'a FitRunReport,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    failed: &[(usize, String)],
    pattern: Option<&'a FlatPattern>,
) -> ReportInput<'a> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
