//! Stage: the input's exact edge curves. Takes all faces' pending boundary
//! segments ([`PendingFace`]) and the input's [`CadEdge`]s and returns the segments
//! with each run along an input edge replaced by one segment on that edge's own
//! curve (circle or B-spline, rational where it has weights), for exact faces and,
//! within the fit's tolerance, for fitted ones ([`use_exact_edges`]).
use super::build::PendingFace;
use super::entities::{Circle3, FaceSurface};
use super::geom::{cross, dist, dot, sub};
use super::segments::{loop_end, loop_start, radial, segment_point, set_loop_end, set_loop_start, EdgeGeom, Segment};
use crate::io::step_in::{CadCurve, CadEdge};
use std::collections::HashMap;

/// How close (relative to the model's size) a loop's point must be to an exact
/// input edge's end to start or end that edge's run ([`use_exact_edges`]): a
/// cylinder or cone face's loops are written on its surface, and a CAD system's
/// edges lie within its modelling tolerance of the surface (Rhino: 3.8e-4 mm on a
/// 314 mm part, 1.2e-6 of it), so the run's ends are moved back to the edge's.
pub(super) const EXACT_EDGE_END_REL: f64 = 1e-5;

/// How close (relative to the edge's length) the points and segment middles of a
/// loop's run must lie to an exact input edge's samples for the run to be that
/// edge: the samples' chords are within about 5e-4 of their curve's radius of it,
/// and a different edge between the same vertices (the other half of a circle) is
/// a large share of its length away.
const EXACT_EDGE_MATCH_REL: f64 = 5e-3;

/// An input edge's curve as an edge geometry from its start, or run the other way;
/// `None` for a malformed curve.
fn exact_geom(e: &CadEdge, reversed: bool) -> Option<EdgeGeom> {
    let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) else { return None };
    match &e.curve {
        CadCurve::Circle { centre, axis, radius } => {
            let (front, axis) = if reversed { (z, axis.map(|c| -c)) } else { (a, *axis) };
            let xdir = radial(*centre, axis, front)?;
            Some(EdgeGeom::Circle(Circle3 { centre: *centre, axis, xdir, radius: *radius }))
        }
        CadCurve::BSpline { degree, knots, poles, weights } => {
            if knots.len() != poles.len() + degree + 1 || weights.as_ref().is_some_and(|w| w.len() != poles.len()) {
                return None;
            }
            let (k0, k1) = (knots[0], knots[knots.len() - 1]);
            let knots: Vec<f64> = if reversed { knots.iter().rev().map(|&k| k0 + k1 - k).collect() } else { knots.clone() };
            let mut poles = poles.clone();
            let mut weights = weights.clone();
            if reversed {
                poles.reverse();
                if let Some(w) = weights.as_mut() {
                    w.reverse();
                }
            }
            Some(match weights {
                Some(w) if w.iter().any(|&x| (x - w[0]).abs() > 1e-15 * w[0].abs()) => EdgeGeom::Rational { knots, poles, weights: w },
                _ => EdgeGeom::Spline { degree: *degree, knots, poles },
            })
        }
    }
}

/// Distance from `p` to the polyline `pts`.
fn polyline_distance(p: [f64; 3], pts: &[[f64; 3]]) -> f64 {
    if pts.len() == 1 {
        return dist(p, pts[0]);
    }
    pts.windows(2)
        .map(|w| {
            let d = sub(w[1], w[0]);
            let l2 = dot(d, d);
            let t = if l2 > 0.0 { (dot(sub(p, w[0]), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
            dist(p, [0, 1, 2].map(|k| w[0][k] + t * d[k]))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The share along the polyline `pts` of its point nearest to `p`.
fn polyline_share(p: [f64; 3], pts: &[[f64; 3]]) -> f64 {
    let n = pts.len();
    let k = (0..n).min_by(|&i, &j| dist(pts[i], p).total_cmp(&dist(pts[j], p))).unwrap_or(0);
    k as f64 / (n.max(2) - 1) as f64
}

/// Writes the loops of exact faces (planar faces from CAD loops, cylinder and cone
/// faces) along the input's own curves where they run along an input edge
/// ([`write_step_with_edges`]): a run of a loop's segments from one end of the edge
/// to the other, each of its inner vertices and segment middles within
/// [`EXACT_EDGE_MATCH_REL`] of the edge's samples, becomes one segment on the edge's
/// curve. Both faces along the edge get the same curve, so the builder shares it.
///
/// Left whole: two passes (the exact faces, then the fitted faces, also on the
/// exact faces' lines) over the edge tables built between them.
pub(super) fn use_exact_edges(faces: &mut [PendingFace], edges: &[CadEdge], scale: f64) {
    if edges.is_empty() {
        return;
    }
    let near = EXACT_EDGE_END_REL * scale;
    let lengths: Vec<f64> = edges.iter().map(|e| e.points.windows(2).map(|w| dist(w[0], w[1])).sum()).collect();
    let at = EdgeEnds::new(edges, near);
    let candidates = |p: [f64; 3]| -> Vec<(usize, bool)> { at.near(edges, p).into_iter().map(|(i, s, _)| (i, s)).collect() };
    let mut ends: Vec<[f64; 3]> = edges.iter().filter_map(|e| Some([*e.points.first()?, *e.points.last()?])).flatten().collect();
    ends.sort_by(|a, b| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));
    ends.dedup();
    for f in faces.iter_mut().filter(|f| f.exact) {
        for ring in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            // arcs and lines through an edge's end are cut there first (two edges on
            // one circle read as one arc from the samples)
            *ring = ring.drain(..).flat_map(|seg| split_at_points(seg, &ends, near)).collect();
            if let Some(new) = exact_ring(ring, edges, &lengths, near, &candidates, false) {
                *ring = new;
            }
        }
    }
    // a fitted face of a CAD model (a ruled patch within the fit's tolerance of the
    // input face) runs along its input edges within that tolerance: its runs along
    // them are written on the edges' own curves too, so that it shares them with the
    // exact faces beyond (the edge is then within the fit's deviation of the
    // patch, an edge tolerance a reader takes from the curves)
    // (the exact faces' straight edges too, as degree-1 curves between their ends)
    let mut fit_edges: Vec<CadEdge> = edges.to_vec();
    let mut seen_lines: std::collections::HashSet<[u64; 6]> = std::collections::HashSet::new();
    for f in faces.iter().filter(|f| f.exact) {
        for seg in f.outer.iter().chain(f.holes.iter().flatten()) {
            if !matches!(seg.geom, EdgeGeom::Straight) || seg.front == seg.back {
                continue;
            }
            let (a, b) = if seg.front.map(f64::to_bits) <= seg.back.map(f64::to_bits) { (seg.front, seg.back) } else { (seg.back, seg.front) };
            let key = [a[0], a[1], a[2], b[0], b[1], b[2]].map(f64::to_bits);
            if seen_lines.insert(key) {
                let curve = CadCurve::BSpline { degree: 1, knots: vec![0.0, 0.0, 1.0, 1.0], poles: vec![a, b], weights: None };
                fit_edges.push(CadEdge { id: String::new(), solid: 0, points: vec![a, b], curve });
            }
        }
    }
    let edges = &fit_edges[..];
    let lengths: Vec<f64> = edges.iter().map(|e| e.points.windows(2).map(|w| dist(w[0], w[1])).sum()).collect();
    let far = FITTED_EDGE_END_REL * scale;
    let at_far = EdgeEnds::new(edges, far);
    let candidates_far = |p: [f64; 3]| -> Vec<(usize, bool)> {
        let mut out = at_far.near(edges, p);
        // nearest first
        out.sort_by(|a, b| a.2.total_cmp(&b.2));
        out.into_iter().map(|(i, s, _)| (i, s)).collect()
    };
    for f in faces.iter_mut().filter(|f| !f.exact && matches!(f.surface, FaceSurface::Truck(_))) {
        for ring in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            if let Some(mut new) = exact_ring(ring, edges, &lengths, far, &candidates_far, true) {
                // a run along an exact face's line is that line (an input edge that
                // is a degree-1 B-spline stays one, as its exact face writes it)
                for seg in new.iter_mut() {
                    if seg.pcurve.is_none() && matches!(&seg.geom, EdgeGeom::Spline { degree: 1, poles, .. } if poles.len() == 2) {
                        let (a, b) = if seg.front.map(f64::to_bits) <= seg.back.map(f64::to_bits) { (seg.front, seg.back) } else { (seg.back, seg.front) };
                        if seen_lines.contains(&[a[0], a[1], a[2], b[0], b[1], b[2]].map(f64::to_bits)) {
                            seg.geom = EdgeGeom::Straight;
                        }
                    }
                }
                *ring = new;
            }
        }
    }
}

/// The ends of the input's edges (those with an exact curve) by grid cell, for the
/// edges that start or end near a point ([`use_exact_edges`]).
struct EdgeEnds {
    near: f64,
    /// (edge, the end is its start) by the cell of side `2 near` the end lies in
    at: HashMap<[i64; 3], Vec<(usize, bool)>>,
}

impl EdgeEnds {
    fn new(edges: &[CadEdge], near: f64) -> Self {
        let mut ends = EdgeEnds { near, at: HashMap::new() };
        for (i, e) in edges.iter().enumerate() {
            let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) else { continue };
            if exact_geom(e, false).is_none() {
                continue;
            }
            for (p, start) in [(a, true), (z, false)] {
                let c = ends.cell(p);
                ends.at.entry(c).or_default().push((i, start));
            }
        }
        ends
    }
    fn cell(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|x| (x / (2.0 * self.near)).floor() as i64)
    }
    /// The edges with an end within `near` of `p`: (edge, the end is its start, its
    /// distance), in the order of the cells.
    fn near(&self, edges: &[CadEdge], p: [f64; 3]) -> Vec<(usize, bool, f64)> {
        let c = self.cell(p);
        let mut out = Vec::new();
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    for &(i, start) in self.at.get(&[c[0] + dx, c[1] + dy, c[2] + dz]).into_iter().flatten() {
                        let e = &edges[i];
                        let end = if start { e.points[0] } else { e.points[e.points.len() - 1] };
                        let d = dist(end, p);
                        if d <= self.near {
                            out.push((i, start, d));
                        }
                    }
                }
            }
        }
        out
    }
}

/// How near (a share of the model's size) a fitted face's trim must come to an
/// input edge's ends for its run along the edge to be written on the edge's curve
/// ([`use_exact_edges`]): the trim of a fit follows the input's boundary samples
/// on the fitted patch, within the fit's deviation of them.
const FITTED_EDGE_END_REL: f64 = 1e-4;

/// One loop's segments with its runs along exact edges replaced ([`use_exact_edges`]);
/// `None` when no run is.
///
/// `collapse` (a fitted face's trim): the loop's segments left between runs with
/// both ends within `near` of a run's ends (the fit's trim rounding a corner of the
/// input) are dropped, and runs that then do not meet are joined by a line.
fn exact_ring(
    ring: &[Segment],
    edges: &[CadEdge],
    lengths: &[f64],
    near: f64,
    candidates: &dyn Fn([f64; 3]) -> Vec<(usize, bool)>,
    collapse: bool,
) -> Option<Vec<Segment>> {
    let runs = find_runs(ring, edges, lengths, near, candidates);
    let mut out = with_runs(ring, &runs)?;
    if collapse {
        out = collapse_runs(out, near);
    }
    snap_to_runs(&mut out);
    Some(out.into_iter().map(|(s, _)| s).collect())
}

/// The runs of `ring` along exact edges: at the index of each run's first segment,
/// its number of segments and the segment on the edge's curve (between the edge's
/// own vertices).
///
/// Left whole: one greedy scan of the loop whose inner loop extends a run along a
/// candidate edge.
fn find_runs(
    ring: &[Segment],
    edges: &[CadEdge],
    lengths: &[f64],
    near: f64,
    candidates: &dyn Fn([f64; 3]) -> Vec<(usize, bool)>,
) -> Vec<Option<(usize, Segment)>> {
    let m = ring.len();
    let start_of = |k: usize| if ring[k].forward { ring[k].front } else { ring[k].back };
    let end_of = |k: usize| if ring[k].forward { ring[k].back } else { ring[k].front };
    // the loop-order point of segment k at share f
    let along = |k: usize, f: f64| segment_point(&ring[k], if ring[k].forward { f } else { 1.0 - f });
    let mut covered = vec![false; m];
    let mut runs: Vec<Option<(usize, Segment)>> = vec![None; m];
    for i in 0..m {
        if covered[i] {
            continue;
        }
        let a = start_of(i);
        for (ei, from_start) in candidates(a) {
            let e = &edges[ei];
            let tol = EXACT_EDGE_MATCH_REL * lengths[ei] + near;
            let last = e.points.len() - 1;
            let to = if from_start { e.points[last] } else { e.points[0] };
            // a closed edge: the loop must run its way round
            if dist(e.points[0], e.points[last]) <= near {
                let share = polyline_share(along(i, 0.25), &e.points);
                if (share < 0.5) != from_start {
                    continue;
                }
            }
            let mut len = 0;
            for step in 0..m {
                let k = (i + step) % m;
                if covered[k] || polyline_distance(along(k, 0.5), &e.points) > tol {
                    break;
                }
                let b = end_of(k);
                if dist(b, to) <= near {
                    len = step + 1;
                    break;
                }
                if polyline_distance(b, &e.points) > tol {
                    break;
                }
            }
            if len == 0 {
                continue;
            }
            for step in 0..len {
                covered[(i + step) % m] = true;
            }
            let Some(geom) = exact_geom(e, !from_start) else { continue };
            // the edge's own vertices (the loop's may have been moved onto its surface)
            let from = if from_start { e.points[0] } else { e.points[last] };
            let seg = Segment { front: from, back: to, geom, forward: true, pcurve: None };
            runs[i] = Some((len, seg));
            break;
        }
    }
    runs
}

/// The loop from its first run on, each run in place of its segments: `(segment,
/// it is a run)`; `None` when there is no run.
fn with_runs(ring: &[Segment], runs: &[Option<(usize, Segment)>]) -> Option<Vec<(Segment, bool)>> {
    let m = ring.len();
    let first = runs.iter().position(Option::is_some)?;
    let mut out: Vec<(Segment, bool)> = Vec::with_capacity(m);
    let mut k = 0;
    while k < m {
        let i = (first + k) % m;
        match &runs[i] {
            Some((len, seg)) => {
                out.push((seg.clone(), true));
                k += len;
            }
            None => {
                out.push((ring[i].clone(), false));
                k += 1;
            }
        }
    }
    Some(out)
}

/// A fitted face's loop (`(segment, it is a run)`, [`with_runs`]) without the
/// segments between runs that have both ends within `near` of a run's ends, with a
/// line joining runs that then do not meet.
fn collapse_runs(mut out: Vec<(Segment, bool)>, near: f64) -> Vec<(Segment, bool)> {
    let run_ends: Vec<[f64; 3]> = out.iter().filter(|x| x.1).flat_map(|x| [loop_start(&x.0), loop_end(&x.0)]).collect();
    let near_run = |p: [f64; 3]| run_ends.iter().any(|q| dist(p, *q) <= near);
    out.retain(|(seg, run)| *run || !(near_run(loop_start(seg)) && near_run(loop_end(seg))));
    let n = out.len();
    let mut joined = Vec::with_capacity(n + 2);
    for j in 0..n {
        joined.push(out[j].clone());
        let next = &out[(j + 1) % n];
        let (end, start) = (loop_end(&out[j].0), loop_start(&next.0));
        if out[j].1 && next.1 && end != start {
            joined.push((Segment { front: end, back: start, geom: EdgeGeom::Straight, forward: true, pcurve: None }, true));
        }
    }
    joined
}

/// Moves the ends of the segments next to a run onto the run's ends.
fn snap_to_runs(out: &mut [(Segment, bool)]) {
    // the segments next to an edge's run end where it does (moved by less than the
    // end tolerance: a loop written on its surface, moved back to the file's vertex)
    let n = out.len();
    for j in 0..n {
        let next = (j + 1) % n;
        let (end, start) = (loop_end(&out[j].0), loop_start(&out[next].0));
        if end == start {
            continue;
        }
        match (out[j].1, out[next].1) {
            (true, false) => set_loop_start(&mut out[next].0, end),
            (false, true) => set_loop_end(&mut out[j].0, start),
            _ => {}
        }
    }
}

/// A straight or circular segment cut at the points of `pts` that lie on it
/// (within `near`, away from its ends), in its canonical direction; other
/// segments as they are.
///
/// Left whole: the cut positions of a straight or a circular segment (one match, a
/// few lines per case), then one cutting step.
fn split_at_points(seg: Segment, pts: &[[f64; 3]], near: f64) -> Vec<Segment> {
    // the points on the segment with their position along it
    let mut cuts: Vec<(f64, [f64; 3])> = match &seg.geom {
        EdgeGeom::Straight => {
            let d = sub(seg.back, seg.front);
            let l2 = dot(d, d);
            if !(l2 > 0.0) {
                return vec![seg];
            }
            let len = l2.sqrt();
            pts.iter()
                .filter_map(|p| {
                    let t = dot(sub(*p, seg.front), d) / l2;
                    let q = [0, 1, 2].map(|k| seg.front[k] + t * d[k]);
                    (t * len > near && (1.0 - t) * len > near && dist(q, *p) <= near).then_some((t, *p))
                })
                .collect()
        }
        EdgeGeom::Circle(c) => {
            let y = cross(c.axis, c.xdir);
            let angle = |p: [f64; 3]| {
                let d = sub(p, c.centre);
                let a = dot(d, y).atan2(dot(d, c.xdir));
                if a < 0.0 {
                    a + std::f64::consts::TAU
                } else {
                    a
                }
            };
            let full = dist(seg.front, seg.back) <= near;
            let sweep = if full { std::f64::consts::TAU } else { angle(seg.back) };
            let eps = near / c.radius.max(near);
            pts.iter()
                .filter_map(|p| {
                    let d = sub(*p, c.centre);
                    let h = dot(d, c.axis);
                    let r = (dot(d, d) - h * h).max(0.0).sqrt();
                    if h.abs() > near || (r - c.radius).abs() > near {
                        return None;
                    }
                    let a = angle(*p);
                    (a > eps && a < sweep - eps).then_some((a, *p))
                })
                .collect()
        }
        _ => return vec![seg],
    };
    if cuts.is_empty() {
        return vec![seg];
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ends = vec![seg.front];
    ends.extend(cuts.iter().map(|c| c.1));
    ends.push(seg.back);
    let mut pieces: Vec<Segment> = ends
        .windows(2)
        .filter(|w| dist(w[0], w[1]) > near)
        .filter_map(|w| {
            let geom = match &seg.geom {
                EdgeGeom::Circle(c) => EdgeGeom::Circle(Circle3 { xdir: radial(c.centre, c.axis, w[0])?, ..*c }),
                g => g.clone(),
            };
            Some(Segment { front: w[0], back: w[1], geom, forward: seg.forward, pcurve: None })
        })
        .collect();
    if !seg.forward {
        pieces.reverse();
    }
    pieces
}
