//! Stage data: the boundary [`Segment`]s every face stage returns and every edge
//! pass takes, with their [`EdgeGeom`] (straight, B-spline, rational B-spline or
//! circle), and the small functions on them: a point at a share of the parameter
//! range, the loop-order ends, moving an end, and a circle's radial direction.
use super::bspline::eval_curve;
use super::entities::Circle3;
use super::geom::{cross, dot, norm, sub};

#[derive(Clone, Debug)]
pub(super) enum EdgeGeom {
    /// straight segment from the front to the back vertex, parameter [0, 1]
    Straight,
    /// B-spline curve (front vertex at the start)
    Spline { degree: usize, knots: Vec<f64>, poles: Vec<[f64; 3]> },
    /// rational B-spline curve (front vertex at the start)
    Rational { knots: Vec<f64>, poles: Vec<[f64; 3]>, weights: Vec<f64> },
    /// circular arc from the front vertex (at parameter 0) the positive way about
    /// the circle's axis to the back vertex (the same vertex for a whole circle)
    Circle(Circle3),
}

/// One boundary segment of a face before it becomes (or joins) an edge: geometry in
/// its canonical direction, from `front` to `back`.
#[derive(Clone, Debug)]
pub(super) struct Segment {
    pub(super) front: [f64; 3],
    pub(super) back: [f64; 3],
    pub(super) geom: EdgeGeom,
    /// the loop runs along the canonical direction
    pub(super) forward: bool,
    /// parameter-space end points (front, back) on a ruled face
    pub(super) pcurve: Option<[[f64; 2]; 2]>,
}

/// A B-spline edge's knots, poles and weights (none for a polynomial one).
pub(super) type SplineParts<'a> = (&'a [f64], &'a [[f64; 3]], Option<&'a [f64]>);

pub(super) fn spline_parts(g: &EdgeGeom) -> Option<SplineParts<'_>> {
    match g {
        EdgeGeom::Spline { knots, poles, .. } => Some((knots, poles, None)),
        EdgeGeom::Rational { knots, poles, weights } => Some((knots, poles, Some(weights))),
        EdgeGeom::Straight | EdgeGeom::Circle(_) => None,
    }
}

/// The point of a segment at the share `f` of its parameter range.
pub(super) fn segment_point(seg: &Segment, f: f64) -> [f64; 3] {
    match &seg.geom {
        EdgeGeom::Straight => [0, 1, 2].map(|k| seg.front[k] + f * (seg.back[k] - seg.front[k])),
        EdgeGeom::Spline { degree, knots, poles } => {
            let (a, b) = (knots[0], knots[knots.len() - 1]);
            eval_curve(*degree, knots, poles, a + f * (b - a))
        }
        EdgeGeom::Rational { knots, poles, weights } => {
            let degree = knots.len() - poles.len() - 1;
            let (a, b) = (knots[0], knots[knots.len() - 1]);
            let t = a + f * (b - a);
            let pw: Vec<[f64; 3]> = poles.iter().zip(weights).map(|(p, w)| p.map(|c| c * w)).collect();
            let ws: Vec<[f64; 3]> = weights.iter().map(|&w| [w, 0.0, 0.0]).collect();
            let (num, den) = (eval_curve(degree, knots, &pw, t), eval_curve(degree, knots, &ws, t)[0]);
            num.map(|c| c / den)
        }
        EdgeGeom::Circle(c) => {
            let y = cross(c.axis, c.xdir);
            let d = sub(seg.back, c.centre);
            let mut sweep = dot(d, y).atan2(dot(d, c.xdir));
            if sweep <= 1e-12 {
                sweep += std::f64::consts::TAU;
            }
            let a = f * sweep;
            [0, 1, 2].map(|k| c.centre[k] + c.radius * (a.cos() * c.xdir[k] + a.sin() * y[k]))
        }
    }
}

/// A segment's first point in its loop's direction.
pub(super) fn loop_start(s: &Segment) -> [f64; 3] {
    if s.forward {
        s.front
    } else {
        s.back
    }
}

/// A segment's last point in its loop's direction.
pub(super) fn loop_end(s: &Segment) -> [f64; 3] {
    if s.forward {
        s.back
    } else {
        s.front
    }
}

/// Moves a segment's end vertex `front` (or `back`) to `p`, with the end pole of
/// a spline (a circle keeps its geometry: the vertex moves within tolerance of it).
fn move_end(s: &mut Segment, at_front: bool, p: [f64; 3]) {
    if at_front {
        s.front = p;
    } else {
        s.back = p;
    }
    match &mut s.geom {
        EdgeGeom::Spline { poles, .. } | EdgeGeom::Rational { poles, .. } => {
            let k = if at_front { 0 } else { poles.len() - 1 };
            poles[k] = p;
        }
        EdgeGeom::Straight | EdgeGeom::Circle(_) => {}
    }
}

pub(super) fn set_loop_start(s: &mut Segment, p: [f64; 3]) {
    let f = s.forward;
    move_end(s, f, p);
}

pub(super) fn set_loop_end(s: &mut Segment, p: [f64; 3]) {
    let f = s.forward;
    move_end(s, !f, p);
}

/// The unit vector from `c` to `p` in the plane of `axis`.
pub(super) fn radial(c: [f64; 3], axis: [f64; 3], p: [f64; 3]) -> Option<[f64; 3]> {
    let d = sub(p, c);
    let h = dot(d, axis);
    let r = [d[0] - h * axis[0], d[1] - h * axis[1], d[2] - h * axis[2]];
    let l = norm(r);
    (l > 0.0).then(|| r.map(|x| x / l))
}
