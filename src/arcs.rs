//! Exact arcs in sampled loops: circles that a CAD reader turned into points, found
//! again when the loop is written.
//!
//! The STEP reader samples every circle at 96 points a turn (`c + r (cos φ, sin φ)`
//! at equal steps of the parameter, vertices exact), lines at a few collinear
//! points. [`recognize`] takes such a closed loop of 2-D points and returns it as a
//! compact [`Contour`]: straight [`Span`]s (one per maximal run of collinear points)
//! and circular arcs (one per maximal run of concyclic points), or one whole circle.
//! Writers then put a circle on a plane back as a circle: a DXF `CIRCLE` or bulged
//! `LWPOLYLINE`, an SVG arc, a STEP `CIRCLE` edge; [`Contour::signed_area`] is the
//! area those describe.
//!
//! Only loops of exact curves may be read this way (CAD input): a mesh's polygon is
//! its geometry, and its boundary is never concyclic to rounding anyway.
//!
//! # Criteria
//!
//! A run of consecutive points `p_i … p_j` is an arc of the circle `(c, r)` when
//!
//! 1. every point lies on the circle to rounding: `| |p − c| − r | ≤ tol` with
//!    `tol = 1e-9 · r + 1e-11 · m`, `m` the magnitude of the coordinates (the larger
//!    of `|c|`, the points' own and the caller's position scale). Exact samples of a
//!    circle sit at ~1e-15 of `m`; the second term allows for the file's own
//!    rounding (OpenCASCADE writes 13 significant digits, so a vertex may lie
//!    5e-13 · m off the circle it bounds). A polygon of a mesh, a fitted curve or
//!    1e-6 noise is far outside;
//! 2. the angular step `Δ_k = ∠(p_k − c, p_{k+1} − c)` of every pair is non-zero, of
//!    one sign along the run, and at most [`MAX_STEP`] = (2π/96)·1.01, the sampler's
//!    step with some room: the corners of a square (90°), a hexagon (60°), a 12-gon
//!    (30°) or any regular polygon with fewer than 95 sides are concyclic, but their
//!    steps are far larger, so they stay polygons;
//! 3. the run turns by at least [`MIN_SWEEP`] = π/96 (half a sampler step) in all:
//!    points on a line, collinear only to rounding, lie on a huge circle through
//!    that rounding (a radius of `L²/σ` for a run of length `L` and rounding `σ`,
//!    passing criterion 1), whose turn `σ/L` is many orders below;
//! 4. the run has at least [`MIN_POINTS`] = 5 points (4 steps: four consecutive
//!    corners on one circle at a few degrees each do not happen by chance), or 4
//!    points whose 3 steps are equal to 1e-9 relative (the sampler's uniform steps
//!    on a short arc of 7.5° to 11.25°, which has only 3 segments).
//!
//! The circle is the circumcircle of the run's first, middle and last points,
//! checked against every point of the run. A run that cannot grow further ends the
//! arc; where two arcs meet (two half circles of one hole, a fillet and the next
//! one), the shared point ends one and starts the other. A loop all of whose points
//! pass on one circle, the closing step included, with a total turn of ±2π, is a
//! whole circle.
//!
//! Points between arcs are joined by straight spans; consecutive straight spans are
//! merged while every point in between lies within `1e-9 · length + 1e-11 · m` of
//! the merged segment, in order along it.
//!
//! # Area and length
//!
//! With the spans' end points `a_k → b_k` (a closed chain), the signed area is the
//! shoelace sum plus, for each arc of radius `r` and signed sweep `θ` (positive
//! counter-clockwise), the circular segment between its chord and the arc:
//!
//! `A = ½ Σ (a_k − o) × (b_k − o) + Σ_arcs ½ r² (θ − sin θ)`
//!
//! (`o` any reference point, here the first span's start: it keeps large coordinate
//! offsets out of the products). A whole circle has one span with `a = b`, `θ = ±2π`:
//! `A = ±π r²`. The perimeter is `Σ_lines |b − a| + Σ_arcs r |θ|`.
use crate::geom::{dist2, norm2};
use std::f64::consts::TAU;

/// Largest angular step between consecutive points of an arc (radians):
/// the reader's 2π/96 with 1 % room.
pub const MAX_STEP: f64 = TAU / 96.0 * 1.01;
/// Smallest total turn of an arc (radians): half the reader's step.
pub const MIN_SWEEP: f64 = TAU / 192.0;
/// Fewest points of an arc with unequal steps (see the module's criteria).
pub const MIN_POINTS: usize = 5;
/// Residual allowed from the circle, relative to the radius.
pub const REL_TOL: f64 = 1e-9;
/// Residual allowed for rounding, relative to the magnitude of the coordinates.
pub const POS_TOL: f64 = 1e-11;

/// A circular arc: centre, radius and signed sweep (positive counter-clockwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    /// centre
    pub centre: [f64; 2],
    /// radius
    pub radius: f64,
    /// signed sweep in radians, `0 < |sweep| ≤ 2π`; ±2π for a whole circle
    pub sweep: f64,
}

impl Arc {
    /// The point at angle `φ` (radians, from the +x axis about the centre).
    pub fn point_at(&self, phi: f64) -> [f64; 2] {
        let (s, c) = phi.sin_cos();
        [self.centre[0] + self.radius * c, self.centre[1] + self.radius * s]
    }
    /// The angle of `p` about the centre.
    pub fn angle_of(&self, p: [f64; 2]) -> f64 {
        (p[1] - self.centre[1]).atan2(p[0] - self.centre[0])
    }
    /// The signed area between the chord and the arc, `½ r² (θ − sin θ)`.
    pub fn segment_area(&self) -> f64 {
        0.5 * self.radius * self.radius * (self.sweep - self.sweep.sin())
    }
    /// The arc length `r |θ|`.
    pub fn length(&self) -> f64 {
        self.radius * self.sweep.abs()
    }
}

/// One piece of a [`Contour`]: from `a` to `b`, straight or along `arc`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// start point (a point of the input)
    pub a: [f64; 2],
    /// end point (a point of the input; the next span's start)
    pub b: [f64; 2],
    /// index of `a` in the input
    pub from: usize,
    /// index of `b` in the input
    pub to: usize,
    /// `None` for a straight span
    pub arc: Option<Arc>,
}

impl Span {
    /// The same span run backwards.
    pub fn reversed(&self) -> Span {
        Span { a: self.b, b: self.a, from: self.to, to: self.from, arc: self.arc.map(|c| Arc { sweep: -c.sweep, ..c }) }
    }
    /// The span's length.
    pub fn length(&self) -> f64 {
        match &self.arc {
            Some(c) => c.length(),
            None => dist2(self.a, self.b),
        }
    }
}

/// A closed loop as straight spans and circular arcs (each span ends where the next
/// starts, the last where the first starts).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Contour {
    /// the spans, in loop order
    pub spans: Vec<Span>,
}

impl Contour {
    /// The loop's polygon as it is: one straight span per edge, nothing merged.
    pub fn polygon(points: &[[f64; 2]]) -> Contour {
        let n = points.len();
        Contour { spans: (0..n).map(|i| Span { a: points[i], b: points[(i + 1) % n], from: i, to: (i + 1) % n, arc: None }).collect() }
    }
    /// The circle, when the loop is one whole circle.
    pub fn circle(&self) -> Option<Arc> {
        match self.spans.as_slice() {
            [s] => s.arc.filter(|c| (c.sweep.abs() - TAU).abs() <= 1e-9),
            _ => None,
        }
    }
    /// Whether any span is an arc.
    pub fn has_arcs(&self) -> bool {
        self.spans.iter().any(|s| s.arc.is_some())
    }
    /// Number of arc spans.
    pub fn arc_count(&self) -> usize {
        self.spans.iter().filter(|s| s.arc.is_some()).count()
    }
    /// Signed area (positive counter-clockwise): the shoelace sum of the spans' end
    /// points plus the arcs' circular segments (see the module documentation).
    pub fn signed_area(&self) -> f64 {
        let Some(first) = self.spans.first() else { return 0.0 };
        let o = first.a;
        let mut chords = 0.0;
        let mut segments = 0.0;
        for s in &self.spans {
            let (a, b) = ([s.a[0] - o[0], s.a[1] - o[1]], [s.b[0] - o[0], s.b[1] - o[1]]);
            chords += a[0] * b[1] - a[1] * b[0];
            if let Some(c) = &s.arc {
                segments += c.segment_area();
            }
        }
        0.5 * chords + segments
    }
    /// The perimeter: straight lengths plus arc lengths.
    pub fn perimeter(&self) -> f64 {
        self.spans.iter().map(Span::length).sum()
    }
    /// The same loop run the other way round.
    pub fn reversed(&self) -> Contour {
        Contour { spans: self.spans.iter().rev().map(Span::reversed).collect() }
    }
    /// The spans with every arc of more than `max_sweep` (radians, > 0; to 1e-9
    /// relative) split into equal parts of at most that sweep (the new end points on the circle; the parts
    /// keep the arc's `from` and `to`). DXF bulges and SVG arcs want at most π.
    pub fn split_arcs(&self, max_sweep: f64) -> Vec<Span> {
        let mut out = Vec::with_capacity(self.spans.len() + 2);
        for s in &self.spans {
            match &s.arc {
                // (a half circle, a rounding over π, stays one arc)
                Some(c) if c.sweep.abs() > max_sweep * (1.0 + 1e-9) => {
                    let parts = (c.sweep.abs() / max_sweep).ceil().max(2.0) as usize;
                    let step = c.sweep / parts as f64;
                    let phi0 = c.angle_of(s.a);
                    let mut a = s.a;
                    for k in 1..=parts {
                        let b = if k == parts { s.b } else { c.point_at(phi0 + step * k as f64) };
                        out.push(Span { a, b, from: s.from, to: s.to, arc: Some(Arc { sweep: step, ..*c }) });
                        a = b;
                    }
                }
                _ => out.push(*s),
            }
        }
        out
    }
}

/// The signed area of a closed polygon (shoelace, about its first point).
pub fn polygon_signed_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    let Some(&o) = points.first() else { return 0.0 };
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (points[i], points[(i + 1) % n]);
        s += (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    }
    0.5 * s
}

/// Largest turn between consecutive chords of a run that samples one smooth curve
/// (radians): the STEP reader samples a curved edge at 1/96 of a turn (0.065 rad) a
/// step; CAD corners turn far more.
pub const SMOOTH_TURN: f64 = 0.2;

/// The runs of a contour's single straight chords (spans between consecutive input
/// points, not merged lines, not arcs) that sample one smooth curve: consecutive
/// chords turning by less than [`SMOOTH_TURN`], of lengths within a factor 4 of each
/// other, at least 3 of them. Each run lists its span indices in loop order; a loop
/// that is one smooth closed curve gives two runs (its halves). `points` is the
/// number of input points the contour was recognised from.
///
/// Such a run is a curve that is neither a line nor a circle (an ellipse, a B-spline
/// edge of a neighbouring face): writers put it back as one cubic through its points
/// instead of its chords.
pub fn smooth_runs(contour: &Contour, points: usize) -> Vec<Vec<usize>> {
    let spans = &contour.spans;
    let n = spans.len();
    if n < 3 || points == 0 {
        return Vec::new();
    }
    let single = |i: usize| spans[i].arc.is_none() && spans[i].to == (spans[i].from + 1) % points;
    let chord = |i: usize| [spans[i].b[0] - spans[i].a[0], spans[i].b[1] - spans[i].a[1]];
    let link = |i: usize| {
        let j = (i + 1) % n;
        if !(single(i) && single(j)) {
            return false;
        }
        let (a, b) = (chord(i), chord(j));
        let (la, lb) = (norm2(a), norm2(b));
        if !(la > 0.0 && lb > 0.0) || la > 4.0 * lb || lb > 4.0 * la {
            return false;
        }
        (a[0] * b[1] - a[1] * b[0]).abs().atan2(a[0] * b[0] + a[1] * b[1]) < SMOOTH_TURN
    };
    let links: Vec<bool> = (0..n).map(link).collect();
    if links.iter().all(|&l| l) {
        let h = n / 2;
        return vec![(0..h).collect(), (h..n).collect()];
    }
    let start = (0..n).find(|&i| !links[i]).map_or(0, |i| (i + 1) % n);
    let mut out = Vec::new();
    let mut run = Vec::new();
    for k in 0..n {
        let i = (start + k) % n;
        run.push(i);
        if !links[i] {
            if run.len() >= 3 && run.iter().all(|&r| single(r)) {
                out.push(std::mem::take(&mut run));
            }
            run.clear();
        }
    }
    if run.len() >= 3 && run.iter().all(|&r| single(r)) {
        out.push(run);
    }
    out
}

/// The signed area of a closed loop: with its exact arcs when `exact_arcs` (see
/// [`recognize`]), else as the polygon it is.
pub fn loop_signed_area(points: &[[f64; 2]], exact_arcs: bool) -> f64 {
    if exact_arcs {
        recognize(points, 0.0).signed_area()
    } else {
        polygon_signed_area(points)
    }
}

/// The circle through three points, `None` when they are (nearly) collinear.
fn circumcircle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Option<([f64; 2], f64)> {
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let (cx, cy) = (c[0] - a[0], c[1] - a[1]);
    let d = 2.0 * (bx * cy - by * cx);
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    if !(d.abs() > 1e-12 * (b2.sqrt() * c2.sqrt())) {
        return None;
    }
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    let r = ux.hypot(uy);
    (r.is_finite() && r > 0.0).then_some(([a[0] + ux, a[1] + uy], r))
}

/// Signed angle from `u` to `v`.
fn angle(u: [f64; 2], v: [f64; 2]) -> f64 {
    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
}

/// Tolerance of the residual from a circle.
fn circle_tol(centre: [f64; 2], r: f64, mag: f64) -> f64 {
    REL_TOL * r + POS_TOL * mag.max(norm2(centre))
}

/// Whether the points `pts` (in order) lie on the circle `(c, r)` with steps that pass
/// the criteria; the summed steps when they do.
fn on_circle(pts: &[[f64; 2]], c: [f64; 2], r: f64, mag: f64) -> Option<f64> {
    let tol = circle_tol(c, r, mag);
    let mut sign = 0.0;
    let mut total = 0.0;
    let mut prev: Option<[f64; 2]> = None;
    for p in pts {
        let u = [p[0] - c[0], p[1] - c[1]];
        if !((norm2(u) - r).abs() <= tol) {
            return None;
        }
        if let Some(q) = prev {
            let d = angle(q, u);
            if !(d.abs() > 1e-12 && d.abs() <= MAX_STEP) {
                return None;
            }
            if sign == 0.0 {
                sign = d.signum();
            } else if d.signum() != sign {
                return None;
            }
            total += d;
        }
        prev = Some(u);
    }
    (total.abs() <= TAU * (1.0 + 1e-9)).then_some(total)
}

/// The circle of a run (first, middle and last point) if every point passes.
fn fit_run(pts: &[[f64; 2]], mag: f64) -> Option<([f64; 2], f64, f64)> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let (c, r) = circumcircle(pts[0], pts[n / 2], pts[n - 1])?;
    let total = on_circle(pts, c, r, mag)?;
    Some((c, r, total))
}

/// Whether the steps of a short run are equal (the sampler's uniform steps).
fn uniform_steps(pts: &[[f64; 2]], c: [f64; 2]) -> bool {
    let d: Vec<f64> = pts.windows(2).map(|w| angle([w[0][0] - c[0], w[0][1] - c[1]], [w[1][0] - c[0], w[1][1] - c[1]])).collect();
    let Some(&d0) = d.first() else { return false };
    d.iter().all(|x| (x - d0).abs() <= 1e-9 * d0.abs())
}

/// The sweep of the arc from `a` to `b` about `c` nearest to the summed steps `total`.
fn sweep_between(a: [f64; 2], b: [f64; 2], c: [f64; 2], total: f64) -> f64 {
    let phi = angle([a[0] - c[0], a[1] - c[1]], [b[0] - c[0], b[1] - c[1]]);
    let k = ((total - phi) / TAU).round();
    let s = phi + k * TAU;
    if s == 0.0 {
        total
    } else {
        s
    }
}

/// The longest arc run starting at `i` of the points `q(k)`, `k = i ..= last`:
/// its end index and circle with summed steps.
fn grow_arc(q: &dyn Fn(usize) -> [f64; 2], i: usize, last: usize, mag: f64) -> Option<(usize, [f64; 2], f64, f64)> {
    if i + 3 > last {
        return None;
    }
    let run = |j: usize| (i..=j).map(q).collect::<Vec<_>>();
    let mut end = i + 3;
    let (mut c, mut r, mut total) = fit_run(&run(end), mag)?;
    let mut next_refit = end + (end - i);
    while end < last {
        let j = end + 1;
        let u0 = {
            let p = q(end);
            [p[0] - c[0], p[1] - c[1]]
        };
        let p = q(j);
        let u1 = [p[0] - c[0], p[1] - c[1]];
        let d = angle(u0, u1);
        let ok = (norm2(u1) - r).abs() <= circle_tol(c, r, mag)
            && d.abs() > 1e-12
            && d.abs() <= MAX_STEP
            && d.signum() == total.signum()
            && (total + d).abs() <= TAU * (1.0 + 1e-9);
        if !ok {
            break;
        }
        if j >= next_refit || j == last {
            // refit on the longer run (better conditioned) and check every point
            match fit_run(&run(j), mag) {
                Some((c2, r2, t2)) => {
                    (c, r, total) = (c2, r2, t2);
                    next_refit = j + (j - i);
                }
                None => break,
            }
        } else {
            total += d;
        }
        end = j;
    }
    // the final circle, checked on the whole run
    let pts = run(end);
    let (c, r, total) = match fit_run(&pts, mag) {
        Some(f) => f,
        None => (c, r, on_circle(&pts, c, r, mag)?),
    };
    let len = end - i + 1;
    if !(total.abs() >= MIN_SWEEP) {
        return None;
    }
    if len >= MIN_POINTS || (len == 4 && uniform_steps(&pts, c)) {
        Some((end, c, r, total))
    } else {
        None
    }
}

/// Whether `p` lies on the segment `a b` (within `tol`, strictly between its ends).
fn on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = norm2(d);
    if !(l > 0.0) {
        return false;
    }
    let u = [p[0] - a[0], p[1] - a[1]];
    let t = (u[0] * d[0] + u[1] * d[1]) / l;
    let off = (u[0] * d[1] - u[1] * d[0]).abs() / l;
    off <= tol && t > 0.0 && t < l
}

/// Whether the points `pts` strictly between `a` and `b` lie on segment `a b`, in order.
fn collinear_run(a: [f64; 2], b: [f64; 2], pts: &[[f64; 2]], mag: f64) -> bool {
    let tol = 1e-9 * dist2(a, b) + POS_TOL * mag;
    let mut last = 0.0;
    let d = [b[0] - a[0], b[1] - a[1]];
    for p in pts {
        if !on_segment(*p, a, b, tol) {
            return false;
        }
        let t = (p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1];
        if t <= last {
            return false;
        }
        last = t;
    }
    true
}

/// One pass over the loop `q` (its `m` points from `start` on, back to `start`):
/// arcs where they start, straight spans between, collinear ones merged. Indices in
/// the spans are positions in `q`.
fn pass(q: &[[f64; 2]], start: usize, mag: f64) -> Vec<Span> {
    let m = q.len();
    let at = |k: usize| q[(start + k) % m];
    let idx = |k: usize| (start + k) % m;
    let mut spans: Vec<Span> = Vec::new();
    // the input points of the current straight run (between its ends)
    let mut line_pts: Vec<[f64; 2]> = Vec::new();
    let mut line_from: Option<usize> = None;
    let mut k = 0;
    while k < m {
        if let Some((end, c, r, total)) = grow_arc(&at, k, m, mag) {
            let (a, b) = (at(k), at(end));
            spans.push(Span { a, b, from: idx(k), to: idx(end), arc: Some(Arc { centre: c, radius: r, sweep: sweep_between(a, b, c, total) }) });
            line_from = None;
            line_pts.clear();
            k = end;
            continue;
        }
        let (a, b) = (at(k), at(k + 1));
        match (line_from, spans.last_mut()) {
            (Some(f), Some(last)) if last.arc.is_none() => {
                line_pts.push(a);
                let start_pt = at(f);
                if collinear_run(start_pt, b, &line_pts, mag) {
                    last.b = b;
                    last.to = idx(k + 1);
                } else {
                    spans.push(Span { a, b, from: idx(k), to: idx(k + 1), arc: None });
                    line_from = Some(k);
                    line_pts.clear();
                }
            }
            _ => {
                spans.push(Span { a, b, from: idx(k), to: idx(k + 1), arc: None });
                line_from = Some(k);
                line_pts.clear();
            }
        }
        k += 1;
    }
    spans
}

/// Merge the last straight span into the first one where the loop's start lies on
/// the line between them (a straight run through the start point).
fn merge_wrap(spans: &mut Vec<Span>, q: &[[f64; 2]], mag: f64) {
    let n = spans.len();
    if n < 2 {
        return;
    }
    let (first, last) = (spans[0], spans[n - 1]);
    if first.arc.is_some() || last.arc.is_some() {
        return;
    }
    // an all-straight loop keeps at least three spans
    if n <= 3 && spans.iter().all(|s| s.arc.is_none()) {
        return;
    }
    // every input point from last.from to first.to strictly between them
    let m = q.len();
    let mut inner = Vec::new();
    let mut k = (last.from + 1) % m;
    while k != first.to {
        inner.push(q[k]);
        k = (k + 1) % m;
    }
    if collinear_run(last.a, first.b, &inner, mag) {
        spans[0] = Span { a: last.a, b: first.b, from: last.from, to: first.to, arc: None };
        spans.pop();
    }
}

/// The loop of closed 2-D `points` (first point not repeated) as straight spans and
/// exact arcs, by the criteria of the module documentation. `position_scale` is the
/// magnitude of the coordinates the points were computed from (0 when they are the
/// points' own; a loop projected from far-off 3-D coordinates passes their size),
/// which sets the rounding allowed. Span indices refer to `points`; repeated
/// consecutive points are skipped. Fewer than 3 distinct points give the polygon as
/// it is.
pub fn recognize(points: &[[f64; 2]], position_scale: f64) -> Contour {
    let mag = points.iter().map(|p| norm2(*p)).fold(position_scale.max(0.0), f64::max);
    if points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Contour::polygon(points);
    }
    // distinct consecutive points (and the last not on the first)
    let eps = 1e-15 * mag;
    let mut keep: Vec<usize> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if keep.last().is_none_or(|&j| dist2(points[j], *p) > eps) {
            keep.push(i);
        }
    }
    while keep.len() > 1 && dist2(points[keep[keep.len() - 1]], points[keep[0]]) <= eps {
        keep.pop();
    }
    if keep.len() < 3 {
        return Contour::polygon(points);
    }
    let q: Vec<[f64; 2]> = keep.iter().map(|&i| points[i]).collect();
    let m = q.len();
    let to_input = |mut spans: Vec<Span>| {
        for s in &mut spans {
            s.from = keep[s.from];
            s.to = keep[s.to];
        }
        Contour { spans }
    };

    // a whole circle: every point and the closing step
    if m >= MIN_POINTS {
        if let Some((c, r)) = circumcircle(q[0], q[m / 3], q[2 * m / 3]) {
            let mut closed = q.clone();
            closed.push(q[0]);
            if let Some(total) = on_circle(&closed, c, r, mag) {
                if (total.abs() - TAU).abs() <= 1e-6 {
                    let sweep = TAU.copysign(total);
                    return to_input(vec![Span { a: q[0], b: q[0], from: 0, to: 0, arc: Some(Arc { centre: c, radius: r, sweep }) }]);
                }
            }
        }
    }

    // start where an arc ends (an arc's end is a span boundary whichever way the loop
    // is walked), so that no arc is cut by the start of the loop
    let first = pass(&q, 0, mag);
    let arc_end = first.iter().find(|s| s.arc.is_some()).map(|s| s.to).or_else(|| pass(&q, m / 2, mag).iter().find(|s| s.arc.is_some()).map(|s| s.to));
    let mut spans = match arc_end {
        Some(s) => pass(&q, s, mag),
        None => first,
    };
    merge_wrap(&mut spans, &q, mag);
    to_input(spans)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// `n` samples a turn of the circle (c, r) over `[t0, t1]`, the reader's way:
    /// `ceil(|t1 − t0| / (2π/96))` equal steps, both ends included.
    fn arc_pts(c: [f64; 2], r: f64, t0: f64, t1: f64) -> Vec<[f64; 2]> {
        let n = ((t1 - t0).abs() / (TAU / 96.0)).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| {
                let t = t0 + (t1 - t0) * i as f64 / n as f64;
                [c[0] + r * t.cos(), c[1] + r * t.sin()]
            })
            .collect()
    }

    fn circle(c: [f64; 2], r: f64, ccw: bool) -> Vec<[f64; 2]> {
        let mut p = arc_pts(c, r, 0.0, TAU);
        p.pop();
        if !ccw {
            p.reverse();
        }
        p
    }

    fn line_pts(a: [f64; 2], b: [f64; 2], n: usize) -> Vec<[f64; 2]> {
        (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            })
            .collect()
    }

    /// A loop from pieces that each end where the next starts (the shared point once).
    fn chain(parts: &[Vec<[f64; 2]>]) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for p in parts {
            out.extend_from_slice(&p[..p.len() - 1]);
        }
        out
    }

    fn regular(n: usize, r: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = TAU * i as f64 / n as f64;
                [r * t.cos(), r * t.sin()]
            })
            .collect()
    }

    #[test]
    fn exact_circle_samples_are_a_circle() {
        for (c, r) in [([0.0, 0.0], 1.0), ([3.5, -2.0], 0.25), ([1e4, -2e4], 5.0), ([0.0, 0.0], 1e-3)] {
            for ccw in [true, false] {
                let p = circle(c, r, ccw);
                let k = recognize(&p, 0.0);
                let circ = k.circle().unwrap_or_else(|| panic!("{c:?} {r}: {k:?}"));
                assert!((circ.radius - r).abs() <= 1e-12 * r, "{}", circ.radius);
                assert!(dist2(circ.centre, c) <= 1e-12 * (r + norm2(c)));
                assert_eq!(circ.sweep > 0.0, ccw);
                let want = PI * r * r * if ccw { 1.0 } else { -1.0 };
                assert!((k.signed_area() - want).abs() <= 1e-12 * r * r, "{} vs {want}", k.signed_area());
                assert!((k.perimeter() - TAU * r).abs() <= 1e-12 * r);
                // the polygon is short by a relative 7e-4
                assert!((polygon_signed_area(&p) - want).abs() > 5e-4 * want.abs());
            }
        }
    }

    #[test]
    fn noisy_points_are_not_arcs() {
        // 1e-6 of the radius (a deterministic pseudo-random jitter)
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let p: Vec<[f64; 2]> = circle([1.0, 2.0], 3.0, true).iter().map(|q| [q[0] + 3e-6 * rnd(), q[1] + 3e-6 * rnd()]).collect();
        let k = recognize(&p, 0.0);
        assert!(!k.has_arcs(), "{k:?}");
        assert_eq!(k.spans.len(), p.len());
        assert_eq!(k.signed_area(), polygon_signed_area(&p));
    }

    #[test]
    fn concyclic_polygon_corners_are_not_arcs() {
        for n in [3, 4, 6, 8, 12, 24, 48] {
            let p = regular(n, 2.0);
            let k = recognize(&p, 0.0);
            assert!(!k.has_arcs(), "{n}-gon: {k:?}");
            assert_eq!(k.spans.len(), n, "{n}-gon");
            assert!((k.signed_area() - polygon_signed_area(&p)).abs() <= 1e-14 * 4.0 * n as f64);
        }
        // a square with its edges sampled at 4 points each stays 4 straight spans
        let sq = chain(&[
            line_pts([0.0, 0.0], [1.0, 0.0], 4),
            line_pts([1.0, 0.0], [1.0, 1.0], 4),
            line_pts([1.0, 1.0], [0.0, 1.0], 4),
            line_pts([0.0, 1.0], [0.0, 0.0], 4),
        ]);
        let k = recognize(&sq, 0.0);
        assert_eq!(k.spans.len(), 4, "{k:?}");
        assert!(!k.has_arcs());
        assert!((k.signed_area() - 1.0).abs() < 1e-15);
        assert!((k.perimeter() - 4.0).abs() < 1e-15);
        // a thin rectangle: concyclic corners, one step tiny, the next near π
        let k = recognize(&[[0.0, 0.0], [10.0, 0.0], [10.0, 0.01], [0.0, 0.01]], 0.0);
        assert!(!k.has_arcs());
    }

    #[test]
    fn slot_is_two_half_circles_and_two_lines() {
        let (r, l) = (4.0, 20.0);
        for (ccw, off) in [(true, [0.0, 0.0]), (false, [0.0, 0.0]), (true, [1e4, 1e4]), (false, [-1e4, 3e4])] {
            let o = |p: [f64; 2]| [p[0] + off[0], p[1] + off[1]];
            let mut p = chain(&[
                line_pts(o([0.0, -r]), o([l, -r]), 4),
                arc_pts(o([l, 0.0]), r, -PI / 2.0, PI / 2.0),
                line_pts(o([l, r]), o([0.0, r]), 4),
                arc_pts(o([0.0, 0.0]), r, PI / 2.0, 1.5 * PI),
            ]);
            if !ccw {
                p.reverse();
            }
            // start the loop in the middle of an arc
            p.rotate_left(60);
            let k = recognize(&p, 0.0);
            assert_eq!(k.spans.len(), 4, "{k:?}");
            assert_eq!(k.arc_count(), 2);
            let want = (PI * r * r + 2.0 * r * l) * if ccw { 1.0 } else { -1.0 };
            let tol = 1e-12 * (r * r + norm2(off) * r);
            assert!((k.signed_area() - want).abs() <= tol, "{} vs {want}", k.signed_area());
            assert!((k.perimeter() - (TAU * r + 2.0 * l)).abs() <= 1e-12 * (l + norm2(off)));
            for s in k.spans.iter().filter_map(|s| s.arc) {
                assert!((s.radius - r).abs() <= 1e-12 * (r + norm2(off)));
                assert!((s.sweep.abs() - PI).abs() <= 1e-12);
                assert_eq!(s.sweep > 0.0, ccw);
            }
            // reversing the contour negates the area
            assert!((k.reversed().signed_area() + k.signed_area()).abs() <= tol);
            // split at most a quarter turn: four arcs of π/2, same area
            let parts = k.split_arcs(PI / 2.0);
            assert_eq!(parts.len(), 6);
            assert!((Contour { spans: parts }.signed_area() - want).abs() <= tol);
        }
    }

    /// `v` with 13 significant digits, as OpenCASCADE writes reals.
    fn digits13(v: f64) -> f64 {
        format!("{v:.12e}").parse().unwrap_or(v)
    }

    #[test]
    fn lines_collinear_to_rounding_stay_lines() {
        // a rectangle 50 × 2 turned by 30° and moved to (1000, -2000), its sides
        // sampled at 4 segments, every coordinate rounded to 13 digits: the samples
        // of a side are collinear only to ~1e-10, which a huge circle would pass
        let (s, c) = 30f64.to_radians().sin_cos();
        let place = |p: [f64; 2]| [digits13(1000.0 + c * p[0] - s * p[1]), digits13(-2000.0 + s * p[0] + c * p[1])];
        let corners = [[0.0, 0.0], [50.0, 0.0], [50.0, 2.0], [0.0, 2.0]];
        let mut p = Vec::new();
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            for i in 0..4 {
                let t = i as f64 / 4.0;
                p.push(place([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]));
            }
        }
        let k = recognize(&p, 0.0);
        assert!(!k.has_arcs(), "{k:?}");
        assert_eq!(k.spans.len(), 4, "{k:?}");
        // (the rounded corners move the area by up to the perimeter × 5e-10)
        assert!((k.signed_area() - 100.0).abs() < 1e-7);
    }

    #[test]
    fn thirteen_digit_coordinates_keep_their_arcs() {
        // the slot far from the origin with its points as OpenCASCADE writes them
        let (r, l) = (4.0, 15.0);
        let o = [1004.627848344, -1998.868945342];
        let q = |p: [f64; 2]| [digits13(o[0] + p[0]), digits13(o[1] + p[1])];
        let p: Vec<[f64; 2]> = chain(&[
            line_pts([0.0, -r], [l, -r], 4),
            arc_pts([l, 0.0], r, -PI / 2.0, PI / 2.0),
            line_pts([l, r], [0.0, r], 4),
            arc_pts([0.0, 0.0], r, PI / 2.0, 1.5 * PI),
        ])
        .into_iter()
        .map(q)
        .collect();
        let k = recognize(&p, 0.0);
        assert_eq!((k.spans.len(), k.arc_count()), (4, 2), "{k:?}");
        let want = PI * r * r + 2.0 * r * l;
        assert!((k.signed_area() - want).abs() <= 1e-9 * want, "{} vs {want}", k.signed_area());
        let hole: Vec<[f64; 2]> = circle([3.0, 7.0], 5.0, false).into_iter().map(q).collect();
        let k = recognize(&hole, 0.0);
        assert!(k.circle().is_some(), "{k:?}");
        assert!((k.signed_area() + 25.0 * PI).abs() <= 1e-9 * 25.0 * PI);
    }

    #[test]
    fn rounded_rectangle_with_fillets_and_a_corner() {
        // lines, three quarter-circle fillets of different radii and one sharp corner;
        // one fillet is split into two edges (60° + 30°), sampled separately
        let (w, h) = (30.0, 20.0);
        let (r1, r2, r3) = (3.0, 5.0, 2.0);
        let p = chain(&[
            line_pts([0.0, 0.0], [w - r1, 0.0], 4),
            arc_pts([w - r1, r1], r1, -PI / 2.0, 0.0),
            line_pts([w, r1], [w, h - r2], 4),
            arc_pts([w - r2, h - r2], r2, 0.0, PI / 3.0),
            arc_pts([w - r2, h - r2], r2, PI / 3.0, PI / 2.0),
            line_pts([w - r2, h], [r3, h], 4),
            arc_pts([r3, h - r3], r3, PI / 2.0, PI),
            line_pts([0.0, h - r3], [0.0, 0.0], 4),
        ]);
        let k = recognize(&p, 0.0);
        assert_eq!(k.arc_count(), 3, "{k:?}");
        assert_eq!(k.spans.len(), 7);
        let want = w * h - (r1 * r1 + r2 * r2 + r3 * r3) * (1.0 - PI / 4.0);
        assert!((k.signed_area() - want).abs() <= 1e-12 * want, "{} vs {want}", k.signed_area());
        // every span starts where the previous one ends, at points of the input
        for (i, s) in k.spans.iter().enumerate() {
            assert_eq!(s.to, k.spans[(i + 1) % k.spans.len()].from);
            assert_eq!(p[s.from], s.a);
            assert_eq!(p[s.to], s.b);
        }
    }

    #[test]
    fn short_arcs_and_concave_arcs() {
        // a plate 10 × 4 with a notch: a 10° arc cut into its top edge (concave) and
        // an 8° arc bulging from its bottom (3 and 4 segments: the 4-point rule)
        let c = [5.0, 4.0 + 20.0 * (5f64).to_radians().cos()];
        let top = arc_pts(c, 20.0, -PI / 2.0 + 5f64.to_radians(), -PI / 2.0 - 5f64.to_radians());
        let (ta, tb) = (top[0], top[top.len() - 1]);
        let cb = [5.0, 20.0 * 4f64.to_radians().cos()];
        let bottom = arc_pts(cb, 20.0, -PI / 2.0 - 4f64.to_radians(), -PI / 2.0 + 4f64.to_radians());
        let (ba, bb) = (bottom[0], bottom[bottom.len() - 1]);
        let p = chain(&[
            line_pts([0.0, ba[1]], ba, 1),
            bottom.clone(),
            line_pts(bb, [10.0, bb[1]], 1),
            line_pts([10.0, bb[1]], [10.0, ta[1]], 1),
            line_pts([10.0, ta[1]], ta, 1),
            top.clone(),
            line_pts(tb, [0.0, tb[1]], 1),
            line_pts([0.0, tb[1]], [0.0, ba[1]], 1),
        ]);
        let k = recognize(&p, 0.0);
        assert_eq!(k.arc_count(), 2, "{k:?}");
        let arcs: Vec<Arc> = k.spans.iter().filter_map(|s| s.arc).collect();
        assert!(arcs.iter().any(|a| a.sweep > 0.0) && arcs.iter().any(|a| a.sweep < 0.0));
        let poly = polygon_signed_area(&p);
        let seg = |deg: f64| {
            let t = (2.0 * deg).to_radians();
            0.5 * 400.0 * (t - t.sin())
        };
        // the exact area: the polygon of the span ends, plus the bulge, minus the notch
        let ends: Vec<[f64; 2]> = k.spans.iter().map(|s| s.a).collect();
        let want = polygon_signed_area(&ends) + seg(4.0) - seg(5.0);
        assert!((k.signed_area() - want).abs() <= 1e-12 * want.abs());
        assert!((k.signed_area() - poly).abs() > 1e-7);
    }

    #[test]
    fn collinear_runs_merge_and_corners_stay() {
        let p = chain(&[
            line_pts([0.0, 0.0], [2.0, 0.0], 4),
            line_pts([2.0, 0.0], [4.0, 0.0], 4), // same line, continued: merged
            line_pts([4.0, 0.0], [4.0, 3.0], 4),
            line_pts([4.0, 3.0], [0.0, 0.0], 7),
        ]);
        let mut q = p.clone();
        q.rotate_left(3); // start inside a straight run
        let k = recognize(&q, 0.0);
        assert_eq!(k.spans.len(), 3, "{k:?}");
        assert!((k.signed_area() - 6.0).abs() < 1e-14);
        assert!((k.perimeter() - 12.0).abs() < 1e-14);
        // a back-and-forth spike is not merged into one line
        let k = recognize(&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.0);
        assert_eq!(k.spans.len(), 4);
    }

    #[test]
    fn annulus_orientation_and_offsets() {
        for off in [[0.0, 0.0], [1e4, -1e4]] {
            let outer = circle(off, 10.0, true);
            let hole = circle([off[0] + 2.0, off[1] + 1.0], 3.0, false);
            let a = recognize(&outer, 0.0).signed_area() + recognize(&hole, 0.0).signed_area();
            let want = PI * (100.0 - 9.0);
            assert!((a - want).abs() <= 1e-12 * want * (1.0 + norm2(off) / 10.0), "{a} vs {want}");
            assert!((loop_signed_area(&hole, true) + 9.0 * PI).abs() < 1e-10);
            assert!((loop_signed_area(&hole, false) + 9.0 * PI).abs() > 1e-3);
        }
    }

    #[test]
    fn repeated_points_and_degenerate_loops() {
        let mut p = circle([0.0, 0.0], 1.0, true);
        let dup = p[10];
        p.insert(10, dup);
        let first = p[0];
        p.push(first);
        let k = recognize(&p, 0.0);
        assert!(k.circle().is_some(), "{k:?}");
        assert_eq!(recognize(&[[0.0, 0.0], [1.0, 0.0]], 0.0).spans.len(), 2);
        assert!(recognize(&[], 0.0).spans.is_empty());
        let k = recognize(&[[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]], 0.0);
        assert!(!k.has_arcs());
    }

    #[test]
    fn full_circle_split_for_bulges() {
        let k = recognize(&circle([1.0, 1.0], 2.0, false), 0.0);
        let parts = k.split_arcs(PI);
        assert_eq!(parts.len(), 2);
        // the half-way point is the start's antipode
        let a = parts[0].a;
        assert!((parts[0].b[0] - (2.0 - a[0])).abs() < 1e-14 && (parts[0].b[1] - (2.0 - a[1])).abs() < 1e-14, "{:?}", parts[0].b);
        assert!(parts.iter().all(|s| s.arc.is_some_and(|c| (c.sweep + PI).abs() < 1e-15)));
        assert_eq!(parts[1].b, parts[0].a);
        assert!((Contour { spans: parts }.signed_area() + 4.0 * PI).abs() < 1e-13);
    }
}
