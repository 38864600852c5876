//! Stage: faces of exact analytic surfaces, circular cylinders and cones
//! ([`crate::circular::Circular`], written as `CYLINDRICAL_SURFACE` or
//! `CONICAL_SURFACE`). Takes a face's surface and its loops (points with their
//! surface parameters) and returns the validated input and each loop's boundary
//! [`Segment`]s: `CIRCLE` arcs at one `v`, `LINE`s along rulings, cubic B-splines
//! through the other runs.
use super::bspline::{eval_curve, interpolate_at};
use super::entities::Circle3;
use super::geom::{dist, dot, norm, sub, PointSet};
use super::segments::{EdgeGeom, Segment};
use crate::error::{Error, Result};

// ---------------------------------------------------------------------------
// circular cylinders and cones

/// How a loop of a circular face runs from one point to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StepKind {
    /// along a circle (`v` constant)
    Circle,
    /// along a ruling (`u` constant, or from or to a cone's apex)
    Ruling,
    /// anything else
    Free,
}

/// Largest turn between consecutive chords of a free run before it is broken into two
/// edges (radians): far above the turn of dense samples of a smooth curve (a few
/// degrees), far below a corner where two CAD edges meet at an angle.
const CORNER_TURN: f64 = 0.5;

/// Checks a [`StepFace::Circular`]'s surface and loops (all errors name the face).
pub(super) fn validate_circular(c: &crate::circular::Circular, loops: &[Vec<[f64; 3]>], loops_uv: &[Vec<[f64; 2]>], name: &str, scale: f64) -> Result<()> {
    let bad = |m: String| Err(Error::Geometry(format!("circular face '{name}': {m}")));
    let nums = c.origin.iter().chain(&c.axis).chain(&c.xdir).chain([&c.radius, &c.semi_angle]);
    if !nums.copied().all(f64::is_finite) {
        return bad("the surface has a non-finite number".into());
    }
    if (norm(c.axis) - 1.0).abs() > 1e-9 || (norm(c.xdir) - 1.0).abs() > 1e-9 {
        return bad("axis and reference direction must be unit vectors".into());
    }
    if dot(c.axis, c.xdir).abs() > 1e-9 {
        return bad("the reference direction is not perpendicular to the axis".into());
    }
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&c.semi_angle) {
        return bad(format!("semi-angle {} is outside [0, π/2)", c.semi_angle));
    }
    if c.is_cone() && c.radius < 0.0 {
        return bad(format!("cone radius {} is negative", c.radius));
    }
    if !c.is_cone() && c.radius <= 0.0 {
        return bad(format!("cylinder radius {} is not positive", c.radius));
    }
    if loops.is_empty() {
        return bad("no loops".into());
    }
    if loops_uv.len() != loops.len() {
        return bad(format!("{} loops but {} parameter loops", loops.len(), loops_uv.len()));
    }
    for (l, (pts, uv)) in loops.iter().zip(loops_uv).enumerate() {
        if pts.len() != uv.len() {
            return bad(format!("loop {l} has {} points but {} parameters", pts.len(), uv.len()));
        }
        if pts.len() < 2 {
            return bad(format!("loop {l} needs at least 2 points, got {}", pts.len()));
        }
        if !pts.iter().flatten().chain(uv.iter().flatten()).copied().all(f64::is_finite) {
            return bad(format!("loop {l} has a non-finite point or parameter"));
        }
        // the parameters must be the points' (to the 1e-6 of the model size a sampled
        // CAD boundary is good to), or the edges would not lie on the surface written
        if let Some((i, d)) = pts.iter().zip(uv).map(|(p, q)| dist(*p, c.point(q[0], q[1]))).enumerate().find(|(_, d)| !(*d <= 1e-6 * scale)) {
            return bad(format!("loop {l} point {i} is {d} from the surface point of its parameters"));
        }
    }
    Ok(())
}

/// The boundary segments of a validated [`StepFace::Circular`]: the outer loop and the
/// inner ones, each split into circle, ruling and free runs ([`circular_ring`]).
pub(super) fn circular_face(
    c: &crate::circular::Circular,
    loops: &[Vec<[f64; 3]>],
    loops_uv: &[Vec<[f64; 2]>],
    name: &str,
    tol: f64,
    forced: &PointSet,
) -> Result<(Vec<Segment>, Vec<Vec<Segment>>)> {
    let mut rings = loops
        .iter()
        .zip(loops_uv)
        .enumerate()
        .map(|(l, (pts, uv))| circular_ring(c, pts, uv, tol, forced).map_err(|m| Error::Geometry(format!("circular face '{name}' loop {l}: {m}"))))
        .collect::<Result<Vec<_>>>()?;
    let outer = rings.remove(0);
    Ok((outer, rings))
}

/// The edges of one closed loop on a circular surface, between points of the loop:
/// maximal runs of steps along one circle (a `CIRCLE` arc, or one closed circle), along
/// one ruling (a straight edge) or neither (a B-spline through the points, broken at
/// corners and at the points of `forced`). `tol` is the model's vertex tolerance.
pub(super) fn circular_ring(
    c: &crate::circular::Circular,
    pts: &[[f64; 3]],
    uv: &[[f64; 2]],
    tol: f64,
    forced: &PointSet,
) -> std::result::Result<Vec<Segment>, String> {
    use std::f64::consts::TAU;
    let (p, q) = distinct_points(pts, uv, tol);
    let n = p.len();
    if n < 2 {
        return Err("fewer than 2 distinct points".into());
    }
    let steps = LoopSteps::new(c, &p, &q, tol);
    let kind = steps.kinds();
    let mut starts = steps.run_starts(&kind, forced);
    if starts.is_empty() {
        match kind[0] {
            StepKind::Circle => {
                // one whole circle from point 0
                let sweep: f64 = (0..n).map(|i| steps.du(i)).sum();
                if (sweep.abs() - TAU).abs() > 1e-6 {
                    return Err(format!("a closed circle loop turns by {sweep} rad, not a full turn"));
                }
                return Ok(vec![circle_segment(c, p[0], p[0], q[0][1], sweep)]);
            }
            StepKind::Ruling => return Err("the loop runs along one ruling and encloses nothing".into()),
            StepKind::Free => starts = vec![0],
        }
    }
    if starts.len() == 1 && kind[starts[0]] == StepKind::Free {
        // a closed smooth curve (or one corner): two edges, never a closed spline
        starts.push((starts[0] + n / 2) % n);
        starts.sort_unstable();
    }
    steps.run_segments(&kind, &starts)
}

/// The loop's points and parameters without repeats: distinct consecutive points (a
/// sample repeated, or the first point repeated at the end), within `tol`.
fn distinct_points(pts: &[[f64; 3]], uv: &[[f64; 2]], tol: f64) -> (Vec<[f64; 3]>, Vec<[f64; 2]>) {
    // distinct consecutive points (a sample repeated, or the first point repeated at
    // the end)
    let mut keep: Vec<usize> = Vec::with_capacity(pts.len());
    for i in 0..pts.len() {
        if keep.last().is_none_or(|&j| dist(pts[j], pts[i]) > tol) {
            keep.push(i);
        }
    }
    while keep.len() > 1 && dist(pts[keep[keep.len() - 1]], pts[keep[0]]) <= tol {
        keep.pop();
    }
    let p: Vec<[f64; 3]> = keep.iter().map(|&i| pts[i]).collect();
    let q: Vec<[f64; 2]> = keep.iter().map(|&i| uv[i]).collect();
    (p, q)
}

/// The steps of one closed loop of distinct points `p` (at least 2) with their
/// parameters `q` on the surface `c`: step `i` runs from point `i` to point `i + 1`
/// (cyclically).
struct LoopSteps<'a> {
    c: &'a crate::circular::Circular,
    p: &'a [[f64; 3]],
    q: &'a [[f64; 2]],
    n: usize,
    /// the model's vertex tolerance
    tol: f64,
    /// `v` to rounding: 1e-9 of the face's size
    tol_v: f64,
    /// `u` to rounding: 1e-9 rad
    tol_u: f64,
}

impl<'a> LoopSteps<'a> {
    fn new(c: &'a crate::circular::Circular, p: &'a [[f64; 3]], q: &'a [[f64; 2]], tol: f64) -> Self {
        // v to rounding: 1e-9 of the face's size; u to rounding: 1e-9 rad
        let v_lo = q.iter().map(|x| x[1]).fold(f64::INFINITY, f64::min);
        let v_hi = q.iter().map(|x| x[1]).fold(f64::NEG_INFINITY, f64::max);
        let size = (v_hi - v_lo).max(c.radius_at(v_lo).abs()).max(c.radius_at(v_hi).abs());
        let (tol_v, tol_u) = (1e-9 * size, 1e-9);
        LoopSteps { c, p, q, n: p.len(), tol, tol_v, tol_u }
    }

    /// Point `i` is a cone's apex.
    fn apex(&self, i: usize) -> bool {
        self.c.is_cone() && self.c.radius_at(self.q[i][1]).abs() <= self.tol
    }

    /// The step's turn in `u` (wrapped to (−π, π]).
    fn du(&self, i: usize) -> f64 {
        crate::circular::wrap_pi(self.q[(i + 1) % self.n][0] - self.q[i][0])
    }

    /// The step's change in `v`.
    fn dv(&self, i: usize) -> f64 {
        self.q[(i + 1) % self.n][1] - self.q[i][1]
    }

    /// The turn between the chords into and out of point `i`.
    fn turn(&self, i: usize) -> f64 {
        let (p, n) = (self.p, self.n);
        let (a, b, d) = (p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
        let (x, y) = (sub(b, a), sub(d, b));
        let cos = dot(x, y) / (norm(x) * norm(y));
        cos.clamp(-1.0, 1.0).acos()
    }

    /// Each step's kind: along a circle, along a ruling (or from or to the apex), or
    /// free.
    fn kinds(&self) -> Vec<StepKind> {
        let n = self.n;
        let (tol_v, tol_u) = (self.tol_v, self.tol_u);
        let mut kind: Vec<StepKind> = (0..n)
            .map(|i| {
                let j = (i + 1) % n;
                if self.apex(i) || self.apex(j) {
                    StepKind::Ruling
                } else if self.dv(i).abs() <= tol_v && self.du(i).abs() > tol_u {
                    StepKind::Circle
                } else if self.du(i).abs() <= tol_u {
                    StepKind::Ruling
                } else {
                    StepKind::Free
                }
            })
            .collect();
        // a lone circle or ruling step inside a smooth free run is where the curve turns
        // in u or v (a sample on either side of an extremum at the same height), not an
        // edge of its own
        if n >= 3 {
            for i in 0..n {
                let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
                if kind[i] != StepKind::Free
                    && !self.apex(i)
                    && !self.apex(next)
                    && kind[prev] == StepKind::Free
                    && kind[next] == StepKind::Free
                    && self.turn(i) < CORNER_TURN
                    && self.turn(next) < CORNER_TURN
                {
                    kind[i] = StepKind::Free;
                }
            }
        }
        kind
    }

    /// The points where runs start, in loop order: empty for a loop of one run.
    fn run_starts(&self, kind: &[StepKind], forced: &PointSet) -> Vec<usize> {
        let n = self.n;
        // run boundaries: where the kind changes, a circle changes height or direction, a
        // ruling passes the apex, or a free run turns sharply
        (0..n)
            .filter(|&i| {
                let prev = (i + n - 1) % n;
                if n == 2 {
                    return true;
                }
                match (kind[prev], kind[i]) {
                    (a, b) if a != b => true,
                    (StepKind::Circle, _) => self.du(prev).signum() != self.du(i).signum(),
                    (StepKind::Ruling, _) => self.apex(i) || self.dv(prev).signum() != self.dv(i).signum(),
                    (StepKind::Free, _) => self.turn(i) >= CORNER_TURN || forced.contains(self.p[i]),
                }
            })
            .collect()
    }

    /// One segment per run from each of `starts` to the next: a circle arc, a
    /// straight ruling, or a B-spline through a free run's points ([`spline_through`]).
    fn run_segments(&self, kind: &[StepKind], starts: &[usize]) -> std::result::Result<Vec<Segment>, String> {
        use std::f64::consts::TAU;
        let (c, p, q, n, tol) = (self.c, self.p, self.q, self.n, self.tol);
        let mut out = Vec::with_capacity(starts.len());
        for (k, &a) in starts.iter().enumerate() {
            let b = starts[(k + 1) % starts.len()];
            let len = if b > a { b - a } else { b + n - a };
            let idx: Vec<usize> = (0..=len).map(|j| (a + j) % n).collect();
            let (front, back) = (p[a], p[b]);
            match kind[a] {
                StepKind::Circle => {
                    let sweep: f64 = idx[..len].iter().map(|&i| self.du(i)).sum();
                    if sweep.abs() > TAU + 1e-6 {
                        return Err(format!("an arc turns by {sweep} rad, more than a full turn"));
                    }
                    // a height of the run, the same for every point to rounding
                    out.push(circle_segment(c, front, back, q[a][1], sweep));
                }
                StepKind::Ruling => out.push(Segment { front, back, geom: EdgeGeom::Straight, forward: true, pcurve: None }),
                StepKind::Free => {
                    let run: Vec<[f64; 3]> = idx.iter().map(|&i| p[i]).collect();
                    let geom = if run.len() == 2 { EdgeGeom::Straight } else { spline_through(c, &run, tol)? };
                    out.push(Segment { front, back, geom, forward: true, pcurve: None });
                }
            }
        }
        Ok(out)
    }
}

/// The arc of the circle at height `v` of `c` from `front` turning by `sweep` about the
/// axis (positive: counter-clockwise about `z`) to `back`, written as [`arc_ring`]
/// writes a planar face's arcs, so that the two are one edge where they meet.
fn circle_segment(c: &crate::circular::Circular, front: [f64; 3], back: [f64; 3], v: f64, sweep: f64) -> Segment {
    let centre = c.axis_point(v);
    let axis = if sweep > 0.0 { c.axis } else { c.axis.map(|a| -a) };
    let d = sub(front, centre);
    let d = sub(d, axis.map(|a| a * dot(d, axis)));
    let l = norm(d);
    let xdir = if l > 0.0 { d.map(|a| a / l) } else { c.xdir };
    Segment { front, back, geom: EdgeGeom::Circle(Circle3 { centre, axis, xdir, radius: c.radius_at(v) }), forward: true, pcurve: None }
}

/// A B-spline through `run` (at least 3 points on `c`): cubic (quadratic for 3 points)
/// interpolation at chord-length parameters with averaged knots (Piegl & Tiller,
/// eq. 9.8), or the polyline (degree 1) when the cubic strays from the surface more
/// than the chords do between the samples.
fn spline_through(c: &crate::circular::Circular, run: &[[f64; 3]], tol: f64) -> std::result::Result<EdgeGeom, String> {
    let m = run.len();
    let mut t = vec![0.0; m];
    for j in 1..m {
        t[j] = t[j - 1] + dist(run[j - 1], run[j]);
    }
    let total = t[m - 1];
    if !(total > 0.0) {
        return Err("a free run has zero length".into());
    }
    t.iter_mut().for_each(|x| *x /= total);
    t[m - 1] = 1.0;
    let deg = 3.min(m - 1);
    let mut knots = vec![0.0; deg + 1];
    for j in 1..m - deg {
        knots.push(t[j..j + deg].iter().sum::<f64>() / deg as f64);
    }
    knots.extend(std::iter::repeat_n(1.0, deg + 1));
    let poles = interpolate_at(deg, &knots, &t, run).ok_or("singular spline interpolation")?;
    // deviation from the surface halfway between samples, the cubic's and the chords'
    let mut dev_spline: f64 = 0.0;
    let mut dev_chord: f64 = 0.0;
    for j in 0..m - 1 {
        let mid = eval_curve(deg, &knots, &poles, 0.5 * (t[j] + t[j + 1]));
        dev_spline = dev_spline.max(c.distance(&mid).abs());
        let chord = [0, 1, 2].map(|k| 0.5 * (run[j][k] + run[j + 1][k]));
        dev_chord = dev_chord.max(c.distance(&chord).abs());
    }
    if dev_spline > dev_chord.max(tol) {
        let mut knots = vec![0.0, 0.0];
        knots.extend_from_slice(&t[1..m - 1]);
        knots.extend([1.0, 1.0]);
        return Ok(EdgeGeom::Spline { degree: 1, knots, poles: run.to_vec() });
    }
    Ok(EdgeGeom::Spline { degree: deg, knots, poles })
}
