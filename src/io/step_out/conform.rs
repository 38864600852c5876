//! Stage: the edge passes that make neighbouring faces' edges one. Take all faces'
//! pending boundary segments ([`PendingFace`]) and return them with arcs and lines
//! cut where a neighbour's edge ends on them ([`conform_edges`]) and planar faces'
//! cubics replaced by a ruled face's side curve they run along
//! ([`share_ruled_side_curves`]), so that the topology stage shares them.
use super::bspline::eval_curve;
use super::build::PendingFace;
use super::entities::Circle3;
use super::geom::{cross, dist, dot, sub};
use super::segments::{radial, segment_point, EdgeGeom, Segment};

/// Gives a planar face's smooth-run edges (cubics through the samples of a curved
/// CAD edge, [`smooth_runs_as_splines`]) the geometry of a ruled face's side curve
/// when they run along it: same end vertices (either way round) and the cubic within
/// `1e-7` of the model's size of the side curve at its quarter points. The edge is
/// then one `EDGE_CURVE` of both faces (an extruded profile's caps and its wall), on
/// the exact curve (the ruled face's iso-curve) rather than an interpolant.
///
/// Left whole: its two passes (a loop that is one closed curve along a closed side
/// curve, then single segments along open ones) share the side curves and the
/// sampling and distance closures built on them; split, each pass would take them
/// all as arguments and read no shorter.
pub(super) fn share_ruled_side_curves(faces: &mut [PendingFace], tol: f64, scale: f64) {
    // the ruled faces' side curves: spline segments that carry pcurves
    let sides: Vec<(usize, [f64; 3], [f64; 3], EdgeGeom)> = faces
        .iter()
        .enumerate()
        .flat_map(|(fi, f)| f.outer.iter().chain(f.holes.iter().flatten()).map(move |s| (fi, s)))
        .filter(|(_, s)| s.pcurve.is_some() && matches!(s.geom, EdgeGeom::Spline { .. }))
        .map(|(fi, s)| (fi, s.front, s.back, s.geom.clone()))
        .collect();
    if sides.is_empty() {
        return;
    }
    let near = 1e-7 * scale;
    let sampled = |g: &EdgeGeom, n: usize| -> Vec<[f64; 3]> {
        let EdgeGeom::Spline { degree, knots, poles } = g else { return Vec::new() };
        let (a, b) = (knots[0], knots[knots.len() - 1]);
        (0..=n).map(|i| eval_curve(*degree, knots, poles, a + (b - a) * i as f64 / n as f64)).collect()
    };
    // distance from p to a spline: the nearest of 512 samples, refined by golden sections
    let to_curve = |p: [f64; 3], g: &EdgeGeom| -> f64 {
        let EdgeGeom::Spline { degree, knots, poles } = g else { return f64::INFINITY };
        let (a, b) = (knots[0], knots[knots.len() - 1]);
        let at = |u: f64| dist(p, eval_curve(*degree, knots, poles, u.clamp(a, b)));
        crate::minimize::sampled_min(&at, a, b, 512).1
    };
    for (fi, f) in faces.iter_mut().enumerate() {
        if !f.exact {
            continue;
        }
        // a loop that is one smooth closed curve (written as two cubics) along a
        // ruled face's closed side curve: that one closed edge, on its seam vertex
        for lp in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            if lp.len() != 2 || !lp.iter().all(|s| matches!(s.geom, EdgeGeom::Spline { degree: 3, .. }) && s.pcurve.is_none()) {
                continue;
            }
            let mine: Vec<[f64; 3]> = lp
                .iter()
                .flat_map(|s| {
                    let mut p = sampled(&s.geom, 128);
                    if !s.forward {
                        p.reverse();
                    }
                    p.pop();
                    p
                })
                .collect();
            for (sf, front, back, geom) in &sides {
                if *sf == fi || dist(*front, *back) > tol {
                    continue;
                }
                let theirs = sampled(geom, 256);
                let on = mine.iter().step_by(16).all(|&p| to_curve(p, geom) <= near)
                    && theirs.iter().step_by(16).all(|&p| lp.iter().map(|s| to_curve(p, &s.geom)).fold(f64::INFINITY, f64::min) <= near);
                if on {
                    let forward = dot(crate::geom::newell_sum(&mine), crate::geom::newell_sum(&theirs)) > 0.0;
                    *lp = vec![Segment { front: *front, back: *back, geom: geom.clone(), forward, pcurve: None }];
                    break;
                }
            }
        }
        for seg in f.outer.iter_mut().chain(f.holes.iter_mut().flatten()) {
            // a cubic through samples, or the input's own curve ([`use_exact_edges`])
            if !matches!(seg.geom, EdgeGeom::Spline { .. } | EdgeGeom::Rational { .. }) || seg.pcurve.is_some() {
                continue;
            }
            let probe = seg.clone();
            let mine = |u: f64| segment_point(&probe, u);
            for (sf, front, back, geom) in &sides {
                if *sf == fi {
                    continue;
                }
                let same = dist(*front, seg.front) <= tol && dist(*back, seg.back) <= tol;
                let reversed = dist(*front, seg.back) <= tol && dist(*back, seg.front) <= tol;
                if !(same || reversed) {
                    continue;
                }
                let along = [0.25, 0.5, 0.75].iter().all(|&u| to_curve(mine(u), geom) <= near);
                if along {
                    let forward = seg.forward == same;
                    *seg = Segment { front: *front, back: *back, geom: geom.clone(), forward, pcurve: None };
                    break;
                }
            }
        }
    }
}

/// Splits the circular arcs and straight edges of exact faces where a neighbour's
/// edge on the same circle or line ends, so that neighbouring faces share their
/// edges (a plate's round hole written as one closed circle and the hole's wall,
/// whose circle ends at its seam; a flange's edge and the two bends along it). A
/// whole circle that is a loop by itself has no fixed vertex: it is first turned to
/// start where another face's arc on that circle ends.
pub(super) fn conform_edges(faces: &mut [PendingFace], tol: f64) {
    let (circles, line_ends) = fixed_points(faces, tol);
    if circles.is_empty() && line_ends.is_empty() {
        return;
    }
    for f in faces.iter_mut().filter(|f| f.exact) {
        for l in std::iter::once(&mut f.outer).chain(f.holes.iter_mut()) {
            let whole = l.len() == 1;
            let mut out: Vec<Segment> = Vec::with_capacity(l.len());
            for seg in l.drain(..) {
                match &seg.geom {
                    EdgeGeom::Circle(c) => {
                        let c = *c;
                        out.extend(cut_circle(seg, c, &circles, whole, tol));
                    }
                    EdgeGeom::Straight if seg.pcurve.is_none() => out.extend(cut_line(seg, &line_ends, tol)),
                    _ => out.push(seg),
                }
            }
            *l = out;
        }
    }
}

/// Circles, each with the fixed vertices on it ([`fixed_points`]).
type CircleVertices = Vec<(Circle3, Vec<[f64; 3]>)>;

/// The circles of exact faces with the fixed vertices on each (ends of arcs that are
/// not a whole loop by themselves), and the vertices that cut straight edges (all
/// faces' segment ends).
fn fixed_points(faces: &[PendingFace], tol: f64) -> (CircleVertices, Vec<[f64; 3]>) {
    // the circles of exact faces, and the fixed vertices on each (ends of arcs that
    // are not a whole loop by themselves)
    let mut circles: Vec<(Circle3, Vec<[f64; 3]>)> = Vec::new();
    let mut line_ends: Vec<[f64; 3]> = Vec::new();
    for f in faces.iter().filter(|f| f.exact) {
        for l in std::iter::once(&f.outer).chain(&f.holes) {
            let whole = l.len() == 1;
            for seg in l {
                line_ends.push(seg.front);
                line_ends.push(seg.back);
                if let EdgeGeom::Circle(c) = &seg.geom {
                    let k = match circles.iter().position(|(d, _)| same_circle(c, d, tol)) {
                        Some(k) => k,
                        None => {
                            circles.push((*c, Vec::new()));
                            circles.len() - 1
                        }
                    };
                    if !whole {
                        circles[k].1.push(seg.front);
                        circles[k].1.push(seg.back);
                    }
                }
            }
        }
    }
    // the other faces' vertices cut exact faces' straight edges too (a ruled face's
    // end ruling written in pieces, where its trim has corners on it)
    for f in faces.iter().filter(|f| !f.exact) {
        for seg in f.outer.iter().chain(f.holes.iter().flatten()) {
            line_ends.push(seg.front);
            line_ends.push(seg.back);
        }
    }
    (circles, line_ends)
}

/// Two circles of exact faces that are one (centres and radii within `10 tol`,
/// axes parallel either way).
fn same_circle(a: &Circle3, b: &Circle3, tol: f64) -> bool {
    dist(a.centre, b.centre) <= 10.0 * tol && (a.radius - b.radius).abs() <= 10.0 * tol && dot(a.axis, b.axis).abs() >= 1.0 - 1e-9
}

/// The angle of p about c from the circle's start direction, in `[0, 2π)`.
fn circle_angle(c: &Circle3, p: [f64; 3]) -> f64 {
    use std::f64::consts::TAU;
    let y = cross(c.axis, c.xdir);
    let d = sub(p, c.centre);
    let a = dot(d, y).atan2(dot(d, c.xdir));
    if a < 0.0 {
        a + TAU
    } else {
        a
    }
}

/// `p` lies on the circle `c` within `10 tol`.
fn on_circle(c: &Circle3, p: [f64; 3], tol: f64) -> bool {
    let d = sub(p, c.centre);
    let h = dot(d, c.axis);
    h.abs() <= 10.0 * tol && ((dot(d, d) - h * h).max(0.0).sqrt() - c.radius).abs() <= 10.0 * tol
}

/// An arc (or whole circle, `whole`: the loop's only segment) cut at the fixed
/// vertices of its circle among `circles` ([`fixed_points`]), in the loop's order.
fn cut_circle(seg: Segment, c: Circle3, circles: &[(Circle3, Vec<[f64; 3]>)], whole: bool, tol: f64) -> Vec<Segment> {
    use std::f64::consts::TAU;
    let Some(k) = circles.iter().position(|(d, _)| same_circle(&c, d, tol)) else {
        return vec![seg];
    };
    let fixed = &circles[k].1;
    let mut c = c;
    let mut front = seg.front;
    let full = dist(seg.front, seg.back) <= tol;
    if whole && full {
        // a free whole circle starts at the first fixed vertex
        if let Some(&p) = fixed.iter().find(|p| on_circle(&c, **p, tol)) {
            if let Some(x) = radial(c.centre, c.axis, p) {
                c.xdir = x;
                front = p;
            }
        }
    }
    let back = if full { front } else { seg.back };
    let sweep = if full { TAU } else { circle_angle(&c, back) };
    let eps = tol / c.radius.max(tol);
    let mut cuts: Vec<(f64, [f64; 3])> =
        fixed.iter().filter(|p| on_circle(&c, **p, tol)).map(|p| (circle_angle(&c, *p), *p)).filter(|(a, _)| *a > eps && *a < sweep - eps).collect();
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    cuts.dedup_by(|a, b| (a.0 - b.0).abs() <= eps);
    if cuts.is_empty() {
        return vec![Segment { front, back, geom: EdgeGeom::Circle(c), ..seg }];
    }
    // the pieces in the circle's direction
    let mut ends = vec![front];
    ends.extend(cuts.iter().map(|x| x.1));
    ends.push(back);
    let mut pieces: Vec<Segment> = ends
        .windows(2)
        .filter_map(|w| {
            let x = radial(c.centre, c.axis, w[0])?;
            Some(Segment { front: w[0], back: w[1], geom: EdgeGeom::Circle(Circle3 { xdir: x, ..c }), forward: seg.forward, pcurve: None })
        })
        .collect();
    if !seg.forward {
        pieces.reverse();
    }
    pieces
}

/// A straight edge cut at the points of `line_ends` that lie on it (within `10 tol`,
/// away from its ends), in the loop's order.
fn cut_line(seg: Segment, line_ends: &[[f64; 3]], tol: f64) -> Vec<Segment> {
    let d = sub(seg.back, seg.front);
    let len2 = dot(d, d);
    if !(len2 > 0.0) {
        return vec![seg];
    }
    let len = len2.sqrt();
    let mut cuts: Vec<(f64, [f64; 3])> = line_ends
        .iter()
        .filter_map(|p| {
            let t = dot(sub(*p, seg.front), d) / len2;
            if t * len <= 10.0 * tol || (1.0 - t) * len <= 10.0 * tol {
                return None;
            }
            let q = [0, 1, 2].map(|k| seg.front[k] + t * d[k]);
            (dist(q, *p) <= 10.0 * tol).then_some((t, *p))
        })
        .collect();
    if cuts.is_empty() {
        return vec![seg];
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    cuts.dedup_by(|a, b| (a.0 - b.0).abs() * len <= 10.0 * tol);
    let mut ends = vec![seg.front];
    ends.extend(cuts.iter().map(|x| x.1));
    ends.push(seg.back);
    let mut pieces: Vec<Segment> =
        ends.windows(2).map(|w| Segment { front: w[0], back: w[1], geom: EdgeGeom::Straight, forward: seg.forward, pcurve: None }).collect();
    if !seg.forward {
        pieces.reverse();
    }
    pieces
}
