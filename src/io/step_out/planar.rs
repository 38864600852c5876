//! Stage: planar faces. Takes a polygon outline with its holes (and, for a
//! `TolerantPlanar` face, the plane and how far the loops may leave it) and returns
//! the face's `Plane` and boundary [`Segment`]s: straight chords, or with `arcs` the
//! loops' circles (`CIRCLE` edges), straight runs (one `LINE` each) and smooth runs
//! (one cubic B-spline each, [`chord_length_cubic`]).
use super::bspline::chord_length_spline;
use super::entities::Circle3;
use super::geom::{cross, dot, norm, pt, sub, PointSet};
use super::ruled::check_finite;
use super::segments::{EdgeGeom, Segment};
use crate::error::{Error, Result};
use truck_modeling::{Plane, Surface, Vector3};

/// The plane and edges of a planar polygon face; with `arcs`, each loop's circles
/// and straight runs as single edges ([`crate::arcs::recognize`] in the plane's
/// coordinates).
/// `plane`: the face's plane (a point, its unit normal) and how far the loops may
/// leave it ([`StepFace::TolerantPlanar`]); `None`: the loops' own plane (Newell's
/// normal), which they must lie in to 1e-6 of the model's size.
///
/// Left whole: the checks, the plane and the loops run in order on one set of
/// locals (normal, origin, off-plane tolerance, axes), a few lines each; the
/// per-loop work is in [`arc_ring`].
pub(super) fn planar_face(
    outline: &[[f64; 3]],
    holes: &[Vec<[f64; 3]>],
    arcs: bool,
    plane: Option<([f64; 3], [f64; 3], f64)>,
    name: &str,
    scale: f64,
    breaks: &PointSet,
) -> Result<(Surface, Vec<Segment>, Vec<Vec<Segment>>)> {
    let bad = |m: String| Err(Error::Geometry(format!("planar face '{name}': {m}")));
    check_finite(&format!("planar face '{name}' outline"), outline.iter().flatten().copied())?;
    let n = outline.len();
    if n < 3 {
        return bad(format!("outline needs at least 3 points, got {n}"));
    }
    let nrm = crate::geom::newell_sum(outline);
    let len = norm(nrm);
    if len <= 1e-12 * scale * scale {
        return bad("outline encloses no area".into());
    }
    let mut nrm = nrm.map(|x| x / len);
    let mut origin = outline[0];
    let mut off_plane = 1e-6 * scale;
    if let Some((o, n, offset)) = plane {
        check_finite(&format!("planar face '{name}' plane"), o.iter().chain(&n).chain([&offset]).copied())?;
        let l = norm(n);
        if !(l > 0.0) {
            return bad("the plane's normal is zero".into());
        }
        // the face's normal follows the outline's order, as for `Planar`
        let n = n.map(|x| x / l * if dot(n, nrm) < 0.0 { -1.0 } else { 1.0 });
        (nrm, origin, off_plane) = (n, o, offset.abs() + 1e-6 * scale);
    }
    for (i, p) in outline.iter().enumerate() {
        let d = dot(sub(*p, origin), nrm).abs();
        if d > off_plane {
            return bad(format!("point {i} is {d} off the plane of the outline"));
        }
    }
    let first = sub(outline[1], outline[0]);
    let xdir = sub(first, nrm.map(|c| c * dot(first, nrm)));
    let xl = norm(xdir);
    if xl == 0.0 {
        return bad("points 0 and 1 coincide".into());
    }
    let x = xdir.map(|c| c / xl);
    let y = cross(nrm, x);
    let o = pt(origin);
    let plane = Plane::new(o, o + Vector3::new(x[0], x[1], x[2]), o + Vector3::new(y[0], y[1], y[2]));
    let ring = |pts: &[[f64; 3]]| -> Vec<Segment> {
        if arcs {
            return arc_ring(pts, origin, x, y, nrm, breaks);
        }
        (0..pts.len()).map(|i| Segment { front: pts[i], back: pts[(i + 1) % pts.len()], geom: EdgeGeom::Straight, forward: true, pcurve: None }).collect()
    };
    let segments = ring(outline);
    let mut hole_segs = Vec::with_capacity(holes.len());
    for (h, hole) in holes.iter().enumerate() {
        check_finite(&format!("planar face '{name}' hole {h}"), hole.iter().flatten().copied())?;
        if hole.len() < 3 {
            return bad(format!("hole {h} needs at least 3 points, got {}", hole.len()));
        }
        if let Some((i, d)) = hole.iter().map(|p| dot(sub(*p, origin), nrm).abs()).enumerate().find(|(_, d)| *d > off_plane) {
            return bad(format!("hole {h} point {i} is {d} off the plane of the outline"));
        }
        // an inner bound runs against the outline (clockwise seen from the normal)
        let mut hn = 0.0;
        for i in 0..hole.len() {
            let (a, b) = (hole[i], hole[(i + 1) % hole.len()]);
            hn += dot(cross(a, b), nrm);
        }
        let mut pts = hole.clone();
        if hn > 0.0 {
            pts.reverse();
        }
        hole_segs.push(ring(&pts));
    }
    Ok((Surface::Plane(plane), segments, hole_segs))
}

/// The edges of one closed loop of a planar face with its exact arcs: the loop read
/// in the plane's coordinates (`origin`, unit `x`, `y`, normal `nrm = x × y`), each
/// arc a circular edge, each straight run one straight edge, between points of the
/// loop.
pub(super) fn arc_ring(pts: &[[f64; 3]], origin: [f64; 3], x: [f64; 3], y: [f64; 3], nrm: [f64; 3], breaks: &PointSet) -> Vec<Segment> {
    let local: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = sub(*p, origin);
            [dot(d, x), dot(d, y)]
        })
        .collect();
    let mag = pts.iter().map(|p| norm(*p)).fold(0.0, f64::max);
    let contour = crate::arcs::recognize(&local, mag);
    let segs = contour
        .spans
        .iter()
        .map(|s| {
            let (front, back) = (pts[s.from], pts[s.to]);
            let geom = match &s.arc {
                None => EdgeGeom::Straight,
                Some(a) => {
                    let centre = [0, 1, 2].map(|k| origin[k] + a.centre[0] * x[k] + a.centre[1] * y[k]);
                    let axis = if a.sweep > 0.0 { nrm } else { nrm.map(|c| -c) };
                    // towards the start, in the plane
                    let d = sub(front, centre);
                    let d = sub(d, axis.map(|c| c * dot(d, axis)));
                    let l = norm(d);
                    EdgeGeom::Circle(Circle3 { centre, axis, xdir: d.map(|c| c / l), radius: a.radius })
                }
            };
            Segment { front, back, geom, forward: true, pcurve: None }
        })
        .collect::<Vec<_>>();
    smooth_runs_as_splines(segs, &contour, pts.len(), breaks)
}

/// A planar loop's smooth runs ([`crate::arcs::smooth_runs`]) as one cubic B-spline
/// edge each, through their points ([`chord_length_cubic`]): the curve itself to the
/// sampler's interpolation error instead of its chords' sagitta. The pipeline
/// densifies a CAD face's runs on the same cubic where their chords' sagitta is not
/// negligible (`densify_smooth_runs`), so that the polygon the development, the DXF
/// and the report's area use is this curve to 1e-9 of its size or 1/256 of the
/// sagitta. Lines and arcs stay as they are.
pub(super) fn smooth_runs_as_splines(segs: Vec<Segment>, contour: &crate::arcs::Contour, points: usize, breaks: &PointSet) -> Vec<Segment> {
    let runs = crate::arcs::smooth_runs(contour, points);
    if runs.is_empty() || segs.len() != contour.spans.len() {
        return segs;
    }
    let mut run_of = vec![usize::MAX; segs.len()];
    for (r, run) in runs.iter().enumerate() {
        for &i in run {
            run_of[i] = r;
        }
    }
    // from the start of a run (or anywhere, when every span is in one)
    let n = segs.len();
    let start = (0..n).find(|&i| run_of[i] != run_of[(i + n - 1) % n]).unwrap_or(0);
    let mut out = Vec::with_capacity(n);
    let mut k = 0;
    while k < n {
        let i = (start + k) % n;
        if run_of[i] == usize::MAX {
            out.push(segs[i].clone());
            k += 1;
            continue;
        }
        let run: Vec<Segment> = runs[run_of[i]].iter().map(|&j| segs[j].clone()).collect();
        k += run.len();
        // split where a neighbour's edge ends on the run (a vertex of the model), so
        // that each part is the neighbour's cubic through the same samples
        let mut part: Vec<Segment> = Vec::new();
        for seg in run {
            if !part.is_empty() && breaks.contains(seg.front) {
                out.extend(spline_run(&std::mem::take(&mut part)));
            }
            part.push(seg);
        }
        out.extend(spline_run(&part));
    }
    out
}

/// A run of consecutive straight chords as one cubic spline edge through their
/// points when there are at least 3, else the chords as they are.
fn spline_run(run: &[Segment]) -> Vec<Segment> {
    if run.len() < 2 || run.iter().any(|s| !matches!(s.geom, EdgeGeom::Straight)) {
        return run.to_vec();
    }
    let mut pts: Vec<[f64; 3]> = run.iter().map(|s| s.front).collect();
    pts.push(run[run.len() - 1].back);
    match chord_length_spline(&pts, 3.min(pts.len() - 1)) {
        Some((knots, poles, _)) => {
            let degree = 3.min(pts.len() - 1);
            vec![Segment { front: pts[0], back: pts[pts.len() - 1], geom: EdgeGeom::Spline { degree, knots, poles }, forward: true, pcurve: None }]
        }
        None => run.to_vec(),
    }
}
