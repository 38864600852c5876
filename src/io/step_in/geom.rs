//! Curves and surfaces of a STEP B-rep, evaluated directly (no tessellator).
//!
//! Parameterisations follow ISO 10303-42 so that `(u, v)` means what the file means.
//! Every evaluation is a closed formula or a bounded loop; closest-point projections
//! run a fixed number of Gauss–Newton steps from a bounded set of seeds.
use crate::bspline::{basis_funs_d1, find_span_in};
pub(crate) use crate::geom::{add, cross, dist, dot, norm, scale, sub, unit, V3};
use std::cell::OnceCell;
use std::f64::consts::{FRAC_PI_2, TAU};

/// `a + s·b`
pub(crate) fn axpy(a: V3, s: f64, b: V3) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// Any unit vector perpendicular to the unit vector `z`.
pub(crate) fn perpendicular(z: V3) -> V3 {
    let helper = if z[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let x = sub(helper, scale(z, dot(helper, z)));
    unit(x).unwrap_or([0.0, 0.0, 1.0])
}

/// A right-handed orthonormal frame (AXIS2_PLACEMENT_3D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    pub o: V3,
    pub x: V3,
    pub y: V3,
    pub z: V3,
}

impl Frame {
    /// Frame from a location, an axis and a reference direction (ISO 10303-42 rules:
    /// x is the reference direction projected perpendicular to the axis).
    pub(crate) fn new(o: V3, axis: Option<V3>, ref_dir: Option<V3>) -> Option<Frame> {
        let z = match axis {
            Some(a) => unit(a)?,
            None => [0.0, 0.0, 1.0],
        };
        let x = match ref_dir {
            Some(r) => {
                let r = unit(r)?;
                match unit(sub(r, scale(z, dot(r, z)))) {
                    Some(x) => x,
                    None => perpendicular(z),
                }
            }
            None => {
                // ISO 10303-42 build_axes: default x is (1,0,0) made perpendicular to z
                match unit(sub([1.0, 0.0, 0.0], scale(z, z[0]))) {
                    Some(x) => x,
                    None => perpendicular(z),
                }
            }
        };
        let y = cross(z, x);
        Some(Frame { o, x, y, z })
    }

    /// The point `o + a·x + b·y + c·z`.
    pub(crate) fn at(&self, a: f64, b: f64, c: f64) -> V3 {
        axpy(axpy(axpy(self.o, a, self.x), b, self.y), c, self.z)
    }

    /// Local coordinates of `p`.
    pub(crate) fn local(&self, p: V3) -> V3 {
        let d = sub(p, self.o);
        [dot(d, self.x), dot(d, self.y), dot(d, self.z)]
    }
}

/// Expands STEP (multiplicities, knots) into a full knot vector of `expected` knots
/// (`None` when the lists do not match, are not sorted, or sum to another length —
/// checked before anything is allocated).
pub(crate) fn expand_knots(mults: &[i64], knots: &[f64], expected: usize) -> Option<Vec<f64>> {
    if mults.len() != knots.len() {
        return None;
    }
    let mut total: usize = 0;
    for &m in mults {
        total = total.checked_add(usize::try_from(m).ok()?)?;
    }
    if total != expected {
        return None;
    }
    let mut out = Vec::with_capacity(total);
    for (&m, &k) in mults.iter().zip(knots) {
        if !k.is_finite() {
            return None;
        }
        out.extend(std::iter::repeat_n(k, m as usize));
    }
    if out.windows(2).any(|w| w[1] < w[0]) {
        return None;
    }
    Some(out)
}

/// A (possibly rational) B-spline curve with homogeneous poles `[w·x, w·y, w·z, w]`.
#[derive(Clone, Debug)]
pub(crate) struct BsCurve {
    pub p: usize,
    pub knots: Vec<f64>,
    pub poles: Vec<[f64; 4]>,
    pub rational: bool,
}

impl BsCurve {
    pub(crate) fn domain(&self) -> (f64, f64) {
        (self.knots[self.p], self.knots[self.poles.len()])
    }
    fn d1(&self, t: f64) -> (V3, V3) {
        let n = self.poles.len();
        let (a, b) = self.domain();
        let t = t.clamp(a, b);
        let span = find_span_in(&self.knots, self.p, n, t);
        let (bn, bd) = basis_funs_d1(&self.knots, self.p, span, t);
        let mut c = [0.0; 4];
        let mut cd = [0.0; 4];
        for r in 0..=self.p {
            let q = self.poles[span - self.p + r];
            for m in 0..4 {
                c[m] += bn[r] * q[m];
                cd[m] += bd[r] * q[m];
            }
        }
        let w = if c[3].abs() > 1e-300 { c[3] } else { 1e-300 };
        let pt = [c[0] / w, c[1] / w, c[2] / w];
        let der = [(cd[0] - cd[3] * pt[0]) / w, (cd[1] - cd[3] * pt[1]) / w, (cd[2] - cd[3] * pt[2]) / w];
        (pt, der)
    }
    /// The curve over `[a, b]` (`a < b` inside the domain) as a clamped curve of its
    /// own: `a` and `b` inserted as knots of multiplicity `p` (Boehm's insertion, on
    /// the homogeneous poles), the poles between them kept. The same curve to
    /// rounding; `None` for an empty range.
    pub(crate) fn restricted(&self, a: f64, b: f64) -> Option<BsCurve> {
        let (d0, d1) = self.domain();
        let (a, b) = (a.max(d0), b.min(d1));
        if !(b > a) {
            return None;
        }
        // a parameter within rounding of a knot is that knot (no sliver spans)
        let snap = |t: f64, k: &[f64]| k.iter().copied().find(|&x| (x - t).abs() <= 1e-12 * (d1 - d0)).unwrap_or(t);
        let (a, b) = (snap(a, &self.knots), snap(b, &self.knots));
        let mut c = self.clone();
        for t in [a, b] {
            loop {
                let mult = c.knots.iter().filter(|&&x| x == t).count();
                if mult >= c.p {
                    break;
                }
                c.insert_knot(t);
            }
        }
        let p = c.p;
        let last_a = c.knots.iter().rposition(|&x| x == a)?;
        let first_b = c.knots.iter().position(|&x| x == b)?;
        let r = last_a.checked_sub(p)?;
        let s = first_b.checked_sub(1)?;
        if s < r {
            return None;
        }
        let poles = c.poles[r..=s].to_vec();
        let mut knots = vec![a];
        knots.extend_from_slice(&c.knots[r + 1..=s + p]);
        knots.push(b);
        Some(BsCurve { p, knots, poles, rational: self.rational })
    }

    /// The point at `t` (clamped to the domain).
    pub(crate) fn point(&self, t: f64) -> V3 {
        self.d1(t).0
    }

    /// The parameter of the curve's point nearest to `p`: the nearest of 32 samples
    /// a span, refined by golden-section search between its neighbours.
    pub(crate) fn nearest_param(&self, p: V3) -> f64 {
        let (a, b) = self.domain();
        let n = 32 * self.spans_in(a, b);
        let d2 = |t: f64| {
            let q = self.point(t);
            // the distance, not its square: a point on the curve is a V-shaped
            // minimum, which the search finds to rounding
            (0..3).map(|k| (q[k] - p[k]) * (q[k] - p[k])).sum::<f64>().sqrt()
        };
        crate::minimize::sampled_min(&d2, a, b, n).0
    }

    /// Inserts the knot `t` once (Boehm; Piegl & Tiller, A5.1 with r = 1).
    fn insert_knot(&mut self, t: f64) {
        let (p, n) = (self.p, self.poles.len());
        let k = find_span_in(&self.knots, p, n, t);
        let mut q = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let pole = if i + p <= k {
                self.poles[i]
            } else if i > k {
                self.poles[i - 1]
            } else {
                let den = self.knots[i + p] - self.knots[i];
                let alpha = if den > 0.0 { (t - self.knots[i]) / den } else { 0.0 };
                let (x, y) = (self.poles[i], self.poles[i - 1]);
                [0, 1, 2, 3].map(|m| alpha * x[m] + (1.0 - alpha) * y[m])
            };
            q.push(pole);
        }
        self.knots.insert(k + 1, t);
        self.poles = q;
    }

    /// This curve followed by `next` (same degree, starting where this one ends), as
    /// one clamped curve: `next`'s knots shifted to follow on, the joint a knot of
    /// multiplicity `p` (continuous there), `next`'s homogeneous poles scaled so
    /// that the joint's weight is one (a rational curve is unchanged by a common
    /// factor of its homogeneous poles). `None` for another degree or a gap of more
    /// than `gap`.
    pub(crate) fn joined(&self, next: &BsCurve, gap: f64) -> Option<BsCurve> {
        let p = self.p;
        if next.p != p || self.poles.is_empty() || next.poles.is_empty() {
            return None;
        }
        let (last, first) = (self.poles[self.poles.len() - 1], next.poles[0]);
        if !(last[3] > 0.0 && first[3] > 0.0) {
            return None;
        }
        let cart = |h: [f64; 4]| [h[0] / h[3], h[1] / h[3], h[2] / h[3]];
        if dist(cart(last), cart(first)) > gap {
            return None;
        }
        let f = last[3] / first[3];
        let shift = self.knots[self.knots.len() - 1] - next.knots[0];
        let mut knots = self.knots[..self.knots.len() - 1].to_vec();
        knots.extend(next.knots[p + 1..].iter().map(|k| k + shift));
        let mut poles = self.poles.clone();
        poles.extend(next.poles[1..].iter().map(|h| h.map(|c| c * f)));
        Some(BsCurve { p, knots, poles, rational: self.rational || next.rational })
    }

    /// The curve run the other way: `t ↦ a + b − t` over the same domain.
    pub(crate) fn reversed(&self) -> BsCurve {
        let (k0, k1) = (self.knots[0], self.knots[self.knots.len() - 1]);
        let knots = self.knots.iter().rev().map(|&k| k0 + k1 - k).collect();
        let poles = self.poles.iter().rev().copied().collect();
        BsCurve { p: self.p, knots, poles, rational: self.rational }
    }

    /// Segments, uniform in `t` over `[t0, t1]`, that keep each step's turn of the
    /// tangent within 1/96 of a turn, from the tangents at 16 points a span.
    fn turning_segments(&self, t0: f64, t1: f64) -> usize {
        let m = 16 * self.spans_in(t0, t1);
        let tangents: Vec<V3> = (0..=m).filter_map(|i| unit(self.d1(t0 + (t1 - t0) * i as f64 / m as f64).1)).collect();
        let widest = tangents.windows(2).map(|w| norm(cross(w[0], w[1])).atan2(dot(w[0], w[1]))).fold(0.0, f64::max);
        ((widest * m as f64) / (TAU / 96.0) * 1.001).ceil().max(1.0) as usize
    }
    fn spans_in(&self, t0: f64, t1: f64) -> usize {
        let (lo, hi) = (t0.min(t1), t0.max(t1));
        let mut count = 0;
        for w in self.knots[self.p..=self.poles.len()].windows(2) {
            if w[1] > w[0] && w[1] > lo && w[0] < hi {
                count += 1;
            }
        }
        count.max(1)
    }
}

/// A (possibly rational) B-spline surface; `poles[i * nv + j]`, `i` along u.
#[derive(Clone, Debug)]
pub(crate) struct BsSurface {
    pub pu: usize,
    pub pv: usize,
    pub ku: Vec<f64>,
    pub kv: Vec<f64>,
    pub nu: usize,
    pub nv: usize,
    pub poles: Vec<[f64; 4]>,
    /// weights differ (a truly rational surface)
    pub rational: bool,
    pub closed: [bool; 2],
    pub seeds: OnceCell<Vec<([f64; 2], V3)>>,
}

impl BsSurface {
    pub(crate) fn domain(&self) -> [[f64; 2]; 2] {
        [[self.ku[self.pu], self.ku[self.nu]], [self.kv[self.pv], self.kv[self.nv]]]
    }
    fn d1(&self, u: f64, v: f64) -> (V3, V3, V3) {
        let [[u0, u1], [v0, v1]] = self.domain();
        let u = u.clamp(u0, u1);
        let v = v.clamp(v0, v1);
        let su = find_span_in(&self.ku, self.pu, self.nu, u);
        let sv = find_span_in(&self.kv, self.pv, self.nv, v);
        let (nu, du) = basis_funs_d1(&self.ku, self.pu, su, u);
        let (nv, dv) = basis_funs_d1(&self.kv, self.pv, sv, v);
        let mut a = [0.0; 4];
        let mut au = [0.0; 4];
        let mut av = [0.0; 4];
        for r in 0..=self.pu {
            let i = su - self.pu + r;
            for s in 0..=self.pv {
                let j = sv - self.pv + s;
                let q = self.poles[i * self.nv + j];
                let f = nu[r] * nv[s];
                let fu = du[r] * nv[s];
                let fv = nu[r] * dv[s];
                for m in 0..4 {
                    a[m] += f * q[m];
                    au[m] += fu * q[m];
                    av[m] += fv * q[m];
                }
            }
        }
        let w = if a[3].abs() > 1e-300 { a[3] } else { 1e-300 };
        let p = [a[0] / w, a[1] / w, a[2] / w];
        let su_ = [(au[0] - au[3] * p[0]) / w, (au[1] - au[3] * p[1]) / w, (au[2] - au[3] * p[2]) / w];
        let sv_ = [(av[0] - av[3] * p[0]) / w, (av[1] - av[3] * p[1]) / w, (av[2] - av[3] * p[2]) / w];
        (p, su_, sv_)
    }
    /// Number of non-empty knot spans along u and v.
    fn span_counts(&self) -> (usize, usize) {
        let c = |k: &[f64], p: usize, n: usize| k[p..=n].windows(2).filter(|w| w[1] > w[0]).count().max(1);
        (c(&self.ku, self.pu, self.nu), c(&self.kv, self.pv, self.nv))
    }
}

/// The arc `o + a cos t·x + b sin t·y`, `t` from `t0` to `t1` (either way), as a
/// rational quadratic B-spline: the circle's arcs of at most a quarter turn
/// (middle pole at `1/cos(δ/2)`, weight `cos(δ/2)`, Piegl & Tiller §7.5) mapped by
/// the affine map that takes the unit circle to the ellipse (NURBS are affinely
/// invariant), so the curve is the ellipse exactly.
pub(crate) fn ellipse_arc(f: &Frame, a: f64, b: f64, t0: f64, t1: f64) -> Option<BsCurve> {
    let sweep = t1 - t0;
    if !(sweep.abs() > 0.0) || !sweep.is_finite() {
        return None;
    }
    let n = (sweep.abs() / (TAU / 4.0) - 1e-9).ceil().max(1.0) as usize;
    let d = sweep / n as f64;
    let w = (0.5 * d).cos();
    let at = |u: f64, v: f64| f.at(a * u, b * v, 0.0);
    let mut poles = Vec::with_capacity(2 * n + 1);
    let mut knots = vec![0.0; 3];
    for i in 0..n {
        let (s0, s1) = (t0 + d * i as f64, t0 + d * (i + 1) as f64);
        let m = 0.5 * (s0 + s1);
        if i == 0 {
            let p = at(s0.cos(), s0.sin());
            poles.push([p[0], p[1], p[2], 1.0]);
        }
        let q = at(m.cos() / w, m.sin() / w);
        poles.push([q[0] * w, q[1] * w, q[2] * w, w]);
        let p = at(s1.cos(), s1.sin());
        poles.push([p[0], p[1], p[2], 1.0]);
        let k = (i + 1) as f64;
        if i + 1 < n {
            knots.extend([k, k]);
        }
    }
    knots.extend([n as f64; 3]);
    Some(BsCurve { p: 2, knots, poles, rational: true })
}

// ---------------------------------------------------------------------------
// Curves

/// A 3D curve (2D curves of pcurves live in the z = 0 plane).
#[derive(Clone, Debug)]
pub(crate) enum Curve {
    /// `p + t·d`
    Line {
        p: V3,
        d: V3,
    },
    /// `o + r(cos t·x + sin t·y)`
    Circle {
        f: Frame,
        r: f64,
    },
    /// `o + a cos t·x + b sin t·y`
    Ellipse {
        f: Frame,
        a: f64,
        b: f64,
    },
    /// `o + a cosh t·x + b sinh t·y`
    Hyperbola {
        f: Frame,
        a: f64,
        b: f64,
    },
    /// `o + fl t²·x + 2 fl t·y`
    Parabola {
        f: Frame,
        fl: f64,
    },
    BSpline(BsCurve),
    /// vertices; `t ∈ [0, n-1]`
    Polyline(Vec<V3>),
    /// a curve given in the parameter space of a surface (PCURVE)
    OnSurface {
        surf: Box<Surface>,
        c2: Box<Curve>,
    },
}

impl Curve {
    pub(crate) fn d1(&self, t: f64) -> (V3, V3) {
        match self {
            Curve::Line { p, d } => (axpy(*p, t, *d), *d),
            Curve::Circle { f, r } => {
                let (s, c) = t.sin_cos();
                (f.at(r * c, r * s, 0.0), axpy(scale(f.x, -r * s), r * c, f.y))
            }
            Curve::Ellipse { f, a, b } => {
                let (s, c) = t.sin_cos();
                (f.at(a * c, b * s, 0.0), axpy(scale(f.x, -a * s), b * c, f.y))
            }
            Curve::Hyperbola { f, a, b } => (f.at(a * t.cosh(), b * t.sinh(), 0.0), axpy(scale(f.x, a * t.sinh()), b * t.cosh(), f.y)),
            Curve::Parabola { f, fl } => (f.at(fl * t * t, 2.0 * fl * t, 0.0), axpy(scale(f.x, 2.0 * fl * t), 2.0 * fl, f.y)),
            Curve::BSpline(b) => b.d1(t),
            Curve::Polyline(pts) => {
                if pts.len() < 2 {
                    return (pts.first().copied().unwrap_or([0.0; 3]), [0.0; 3]);
                }
                let last = (pts.len() - 1) as f64;
                let t = t.clamp(0.0, last);
                let i = (t.floor() as usize).min(pts.len() - 2);
                let s = t - i as f64;
                let d = sub(pts[i + 1], pts[i]);
                (axpy(pts[i], s, d), d)
            }
            Curve::OnSurface { surf, c2 } => {
                let (q, dq) = c2.d1(t);
                let (p, su, sv) = surf.d1(q[0], q[1]);
                (p, axpy(scale(su, dq[0]), dq[1], sv))
            }
        }
    }

    pub(crate) fn eval(&self, t: f64) -> V3 {
        self.d1(t).0
    }

    /// Period of a closed analytic curve.
    pub(crate) fn period(&self) -> Option<f64> {
        match self {
            Curve::Circle { .. } | Curve::Ellipse { .. } => Some(TAU),
            _ => None,
        }
    }

    /// Parameter range (infinite for lines and open conics).
    pub(crate) fn domain(&self) -> (f64, f64) {
        match self {
            Curve::Circle { .. } | Curve::Ellipse { .. } => (0.0, TAU),
            Curve::BSpline(b) => b.domain(),
            Curve::Polyline(p) => (0.0, p.len().saturating_sub(1) as f64),
            Curve::OnSurface { c2, .. } => c2.domain(),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        }
    }

    /// Whether a bounded curve ends where it starts.
    pub(crate) fn closed_bounded(&self) -> bool {
        let (a, b) = self.domain();
        if !(a.is_finite() && b.is_finite()) || self.period().is_some() {
            return false;
        }
        let pa = self.eval(a);
        let pb = self.eval(b);
        let size = dist(pa, self.eval(0.5 * (a + b))).max(dist(pa, self.eval(a + 0.25 * (b - a)))).max(1e-12);
        dist(pa, pb) <= 1e-7 * size
    }

    /// Parameter of the point of the curve closest to `p`.
    pub(crate) fn project(&self, p: V3) -> f64 {
        match self {
            Curve::Line { p: o, d } => {
                let dd = dot(*d, *d);
                if dd > 0.0 {
                    dot(sub(p, *o), *d) / dd
                } else {
                    0.0
                }
            }
            Curve::Circle { f, .. } => {
                let l = f.local(p);
                l[1].atan2(l[0]).rem_euclid(TAU)
            }
            Curve::Ellipse { f, a, b } => {
                let l = f.local(p);
                let t0 = (l[1] / b.max(1e-300)).atan2(l[0] / a.max(1e-300));
                self.newton(p, t0, None).rem_euclid(TAU)
            }
            Curve::Polyline(pts) => {
                let mut best = (f64::INFINITY, 0.0);
                for (i, w) in pts.windows(2).enumerate() {
                    let d = sub(w[1], w[0]);
                    let dd = dot(d, d);
                    let s = if dd > 0.0 { (dot(sub(p, w[0]), d) / dd).clamp(0.0, 1.0) } else { 0.0 };
                    let q = axpy(w[0], s, d);
                    let e = dist(p, q);
                    if e < best.0 {
                        best = (e, i as f64 + s);
                    }
                }
                best.1
            }
            _ => {
                let (a, b) = self.domain();
                let (a, b) = if a.is_finite() && b.is_finite() { (a, b) } else { (-10.0, 10.0) };
                let n = match self {
                    Curve::BSpline(bs) => (bs.spans_in(a, b) * 8).clamp(16, 4096),
                    _ => 64,
                };
                let mut best = (f64::INFINITY, a);
                for i in 0..=n {
                    let t = a + (b - a) * i as f64 / n as f64;
                    let e = dist(self.eval(t), p);
                    if e < best.0 {
                        best = (e, t);
                    }
                }
                let bounds = match self {
                    Curve::Hyperbola { .. } | Curve::Parabola { .. } => None,
                    _ => Some((a, b)),
                };
                self.newton(p, best.1, bounds)
            }
        }
    }

    fn newton(&self, p: V3, mut t: f64, bounds: Option<(f64, f64)>) -> f64 {
        for _ in 0..30 {
            let (c, d) = self.d1(t);
            let dd = dot(d, d);
            if dd <= 1e-300 {
                break;
            }
            let step = -dot(sub(c, p), d) / dd;
            let mut nt = t + step;
            if let Some((a, b)) = bounds {
                nt = nt.clamp(a, b);
            }
            let moved = (nt - t).abs();
            t = nt;
            if moved <= 1e-14 * (1.0 + t.abs()) {
                break;
            }
        }
        t
    }

    /// For a curve that is a circular arc over `[t0, t1]` (a rational quadratic
    /// B-spline, as Rhino and others store circles): as many segments, uniform in the
    /// parameter, as keep every step's turn within 1/96 of a turn (the sampling of a
    /// `CIRCLE`), so that the arc is sampled like one and found again as one
    /// ([`crate::arcs`]); `None` when the curve is not a circle to 1e-9 of its radius.
    fn circle_segments(&self, t0: f64, t1: f64, spans: usize) -> Option<usize> {
        let m = 32 * spans.max(1);
        let pts: Vec<V3> = (0..=m).map(|i| self.eval(t0 + (t1 - t0) * i as f64 / m as f64)).collect();
        // the circle through three spread points
        let (a, b, c) = (pts[0], pts[m / 3], pts[2 * m / 3]);
        let (ab, ac) = (sub(b, a), sub(c, a));
        let n = cross(ab, ac);
        let nn = dot(n, n);
        if !(nn > 0.0) {
            return None;
        }
        let centre = add(a, scale(add(scale(cross(n, ab), dot(ac, ac)), scale(cross(ac, n), dot(ab, ab))), 0.5 / nn));
        let r = dist(a, centre);
        let nu = scale(n, 1.0 / nn.sqrt());
        let tol = 1e-9 * (r + norm(centre));
        if !(r > 0.0) || pts.iter().any(|p| (dist(*p, centre) - r).abs() > tol || dot(sub(*p, centre), nu).abs() > tol) {
            return None;
        }
        let steps: Vec<f64> = pts
            .windows(2)
            .map(|w| {
                let (x, y) = (sub(w[0], centre), sub(w[1], centre));
                norm(cross(x, y)).atan2(dot(x, y))
            })
            .collect();
        let total: f64 = steps.iter().sum();
        let widest = steps.iter().copied().fold(0.0, f64::max);
        if !(total > 0.0) {
            return None;
        }
        // uniform in t: the widest step sets the count
        Some(((widest * m as f64) / (TAU / 96.0) * 1.001).ceil().max(1.0) as usize)
    }

    /// Number of segments used to sample the parameter interval `[t0, t1]`.
    pub(crate) fn segments(&self, t0: f64, t1: f64) -> usize {
        let n = match self {
            Curve::Line { .. } => 4,
            Curve::Circle { .. } | Curve::Ellipse { .. } => ((t1 - t0).abs() / (TAU / 96.0)).ceil() as usize,
            Curve::Hyperbola { .. } | Curve::Parabola { .. } => 32,
            Curve::BSpline(b) if b.rational && b.p == 2 => match self.circle_segments(t0, t1, b.spans_in(t0, t1)) {
                Some(n) => n,
                None => b.spans_in(t0, t1) * 12,
            },
            Curve::BSpline(b) if b.p == 1 && !b.rational => b.spans_in(t0, t1),
            // 12 a span, and no step turning more than a CIRCLE's (1/96 of a turn):
            // a half circle stored as one cubic span gets 48, not a 12-gon's chords
            Curve::BSpline(b) => (b.spans_in(t0, t1) * 12).max(b.turning_segments(t0, t1)),
            Curve::Polyline(_) => ((t1 - t0).abs().ceil() as usize).max(1),
            Curve::OnSurface { c2, .. } => c2.segments(t0, t1).max(32),
        };
        n.clamp(1, 2000)
    }
}

// ---------------------------------------------------------------------------
// Surfaces

/// A surface of a face, in the coordinates of its representation.
#[derive(Clone, Debug)]
pub(crate) enum Surface {
    /// `o + u·x + v·y`
    Plane {
        f: Frame,
    },
    /// `o + r(cos u·x + sin u·y) + v·z`
    Cylinder {
        f: Frame,
        r: f64,
    },
    /// `o + (r + v tanα)(cos u·x + sin u·y) + v·z`
    Cone {
        f: Frame,
        r: f64,
        tan: f64,
        semi_angle: f64,
    },
    /// `o + r cos v(cos u·x + sin u·y) + r sin v·z`
    Sphere {
        f: Frame,
        r: f64,
    },
    /// `o + (R + r cos v)(cos u·x + sin u·y) + r sin v·z`
    Torus {
        f: Frame,
        big: f64,
        small: f64,
    },
    BSpline(BsSurface),
    /// `λ(u) + v·d`
    Extrusion {
        curve: Box<Curve>,
        d: V3,
    },
    /// `λ(u)` turned by the angle `v` about the axis `(o, a)`
    Revolution {
        curve: Box<Curve>,
        o: V3,
        a: V3,
    },
    /// `S(u,v) + dist·N(u,v)`
    Offset {
        base: Box<Surface>,
        dist: f64,
    },
}

fn rotate(p: V3, o: V3, a: V3, ang: f64) -> V3 {
    // Rodrigues' rotation of p about the axis through o with unit direction a
    let d = sub(p, o);
    let (s, c) = ang.sin_cos();
    let par = scale(a, dot(d, a));
    let perp = sub(d, par);
    add(o, add(par, add(scale(perp, c), scale(cross(a, d), s))))
}

impl Surface {
    /// Point and first partial derivatives.
    pub(crate) fn d1(&self, u: f64, v: f64) -> (V3, V3, V3) {
        match self {
            Surface::Plane { f } => (f.at(u, v, 0.0), f.x, f.y),
            Surface::Cylinder { f, r } => {
                let (s, c) = u.sin_cos();
                (f.at(r * c, r * s, v), axpy(scale(f.x, -r * s), r * c, f.y), f.z)
            }
            Surface::Cone { f, r, tan, .. } => {
                let (s, c) = u.sin_cos();
                let rho = r + v * tan;
                let radial = axpy(scale(f.x, c), s, f.y);
                (f.at(rho * c, rho * s, v), axpy(scale(f.x, -rho * s), rho * c, f.y), axpy(f.z, *tan, radial))
            }
            Surface::Sphere { f, r } => {
                let (su, cu) = u.sin_cos();
                let (sv, cv) = v.sin_cos();
                let radial = axpy(scale(f.x, cu), su, f.y);
                let tang = axpy(scale(f.x, -su), cu, f.y);
                (add(f.o, add(scale(radial, r * cv), scale(f.z, r * sv))), scale(tang, r * cv), add(scale(radial, -r * sv), scale(f.z, r * cv)))
            }
            Surface::Torus { f, big, small } => {
                let (su, cu) = u.sin_cos();
                let (sv, cv) = v.sin_cos();
                let radial = axpy(scale(f.x, cu), su, f.y);
                let tang = axpy(scale(f.x, -su), cu, f.y);
                let rho = big + small * cv;
                (add(f.o, add(scale(radial, rho), scale(f.z, small * sv))), scale(tang, rho), add(scale(radial, -small * sv), scale(f.z, small * cv)))
            }
            Surface::BSpline(b) => {
                let [[u0, u1], [v0, v1]] = b.domain();
                let u = if b.closed[0] { u0 + (u - u0).rem_euclid(u1 - u0) } else { u };
                let v = if b.closed[1] { v0 + (v - v0).rem_euclid(v1 - v0) } else { v };
                b.d1(u, v)
            }
            Surface::Extrusion { curve, d } => {
                let (c, dc) = curve.d1(self.reduce_curve_param(curve, u));
                (axpy(c, v, *d), dc, *d)
            }
            Surface::Revolution { curve, o, a } => {
                let (c, dc) = curve.d1(self.reduce_curve_param(curve, u));
                let p = rotate(c, *o, *a, v);
                let su = sub(rotate(add(c, dc), *o, *a, v), rotate(c, *o, *a, v));
                let sv = cross(*a, sub(p, *o));
                (p, su, sv)
            }
            Surface::Offset { base, dist } => {
                let (p, su, sv) = base.d1(u, v);
                let n = base.normal(u, v);
                let h = 1e-6 * (1.0 + u.abs().max(v.abs()));
                let nu = scale(sub(base.normal(u + h, v), base.normal(u - h, v)), 0.5 / h);
                let nv = scale(sub(base.normal(u, v + h), base.normal(u, v - h)), 0.5 / h);
                (axpy(p, *dist, n), axpy(su, *dist, nu), axpy(sv, *dist, nv))
            }
        }
    }

    fn reduce_curve_param(&self, curve: &Curve, t: f64) -> f64 {
        if let Some(per) = self.periods()[0] {
            if curve.period().is_none() {
                let (a, _) = curve.domain();
                return a + (t - a).rem_euclid(per);
            }
        }
        t
    }

    pub(crate) fn eval(&self, u: f64, v: f64) -> V3 {
        self.d1(u, v).0
    }

    /// Unit normal `Su × Sv / |Su × Sv|` (ISO 10303-42 sense); at singular points the
    /// normal of a nearby regular point is used.
    pub(crate) fn normal(&self, u: f64, v: f64) -> V3 {
        match self {
            Surface::Plane { f } => return f.z,
            // parallel surfaces share their normals (away from the focal surface)
            Surface::Offset { base, .. } => return base.normal(u, v),
            Surface::Sphere { f, .. } => {
                let (su, cu) = u.sin_cos();
                let (sv, cv) = v.sin_cos();
                return add(scale(axpy(scale(f.x, cu), su, f.y), cv), scale(f.z, sv));
            }
            _ => {}
        }
        let (_, su, sv) = self.d1(u, v);
        if let Some(n) = unit(cross(su, sv)) {
            if norm(cross(su, sv)) > 1e-14 * (dot(su, su) + dot(sv, sv)).max(1e-300) {
                return n;
            }
        }
        // singular point: step towards the inside of the parameter domain
        let [[u0, u1], [v0, v1]] = self.domain();
        let cu = if u0.is_finite() && u1.is_finite() { 0.5 * (u0 + u1) } else { u };
        let cv = if v0.is_finite() && v1.is_finite() { 0.5 * (v0 + v1) } else { v };
        for k in 1..=8 {
            let s = 1e-6 * 4f64.powi(k);
            let (uu, vv) = (u + (cu - u) * s, v + (cv - v) * s);
            let (_, a, b) = self.d1(uu, vv);
            if let Some(n) = unit(cross(a, b)) {
                return n;
            }
        }
        for (du, dv) in [(1e-4, 0.0), (-1e-4, 0.0), (0.0, 1e-4), (0.0, -1e-4)] {
            let (_, a, b) = self.d1(u + du, v + dv);
            if let Some(n) = unit(cross(a, b)) {
                return n;
            }
        }
        [0.0, 0.0, 1.0]
    }

    /// Periods in u and v (closed directions).
    pub(crate) fn periods(&self) -> [Option<f64>; 2] {
        match self {
            Surface::Plane { .. } => [None, None],
            Surface::Cylinder { .. } | Surface::Cone { .. } | Surface::Sphere { .. } => [Some(TAU), None],
            Surface::Torus { .. } => [Some(TAU), Some(TAU)],
            Surface::BSpline(b) => {
                let [[u0, u1], [v0, v1]] = b.domain();
                [b.closed[0].then_some(u1 - u0), b.closed[1].then_some(v1 - v0)]
            }
            Surface::Extrusion { curve, .. } => [curve_period(curve), None],
            Surface::Revolution { curve, .. } => [curve_period(curve), Some(TAU)],
            Surface::Offset { base, .. } => base.periods(),
        }
    }

    /// Natural parameter domain (infinite where the surface is unbounded).
    pub(crate) fn domain(&self) -> [[f64; 2]; 2] {
        const INF: f64 = f64::INFINITY;
        match self {
            Surface::Plane { .. } => [[-INF, INF], [-INF, INF]],
            Surface::Cylinder { .. } => [[0.0, TAU], [-INF, INF]],
            Surface::Cone { r, tan, .. } => {
                if *tan > 0.0 {
                    [[0.0, TAU], [-r / tan, INF]]
                } else if *tan < 0.0 {
                    [[0.0, TAU], [-INF, -r / tan]]
                } else {
                    [[0.0, TAU], [-INF, INF]]
                }
            }
            Surface::Sphere { .. } => [[0.0, TAU], [-FRAC_PI_2, FRAC_PI_2]],
            Surface::Torus { .. } => [[0.0, TAU], [0.0, TAU]],
            Surface::BSpline(b) => b.domain(),
            Surface::Extrusion { curve, .. } => {
                let (a, b) = curve.domain();
                [[a, b], [-INF, INF]]
            }
            Surface::Revolution { curve, .. } => {
                let (a, b) = curve.domain();
                [[a, b], [0.0, TAU]]
            }
            Surface::Offset { base, .. } => base.domain(),
        }
    }

    /// Parameters of the point of the surface closest to `p` (any representative in
    /// periodic directions). `hint` is a nearby parameter pair, if known.
    pub(crate) fn project(&self, p: V3, hint: Option<[f64; 2]>) -> [f64; 2] {
        match self {
            Surface::Plane { f } => {
                let l = f.local(p);
                [l[0], l[1]]
            }
            Surface::Cylinder { f, .. } => {
                let l = f.local(p);
                [l[1].atan2(l[0]), l[2]]
            }
            Surface::Cone { f, r, tan, .. } => {
                let l = f.local(p);
                let rho = l[0].hypot(l[1]);
                // closest point on the generator line in the (rho, z) half-plane
                let (c, s) = (1.0 / (1.0 + tan * tan).sqrt(), tan / (1.0 + tan * tan).sqrt());
                // generator: (r + v tan, v) = (r, 0) + v (tan, 1); unit direction (s, c)
                let t = (rho - r) * s + l[2] * c;
                [l[1].atan2(l[0]), t * c]
            }
            Surface::Sphere { f, .. } => {
                let l = f.local(p);
                [l[1].atan2(l[0]), l[2].atan2(l[0].hypot(l[1]))]
            }
            Surface::Torus { f, big, .. } => {
                let l = f.local(p);
                let rho = l[0].hypot(l[1]);
                [l[1].atan2(l[0]), l[2].atan2(rho - big)]
            }
            _ => {
                let mut seeds: Vec<[f64; 2]> = Vec::new();
                if let Some(h) = hint {
                    seeds.push(h);
                }
                seeds.push(self.seed(p));
                let mut best = ([0.0, 0.0], f64::INFINITY);
                for s in seeds {
                    let uv = self.refine(p, s);
                    let e = dist(self.eval(uv[0], uv[1]), p);
                    if e < best.1 {
                        best = (uv, e);
                    }
                }
                best.0
            }
        }
    }

    /// A starting parameter pair for the projection of `p`.
    fn seed(&self, p: V3) -> [f64; 2] {
        match self {
            Surface::BSpline(b) => {
                let seeds = b.seeds.get_or_init(|| {
                    let (cu, cv) = b.span_counts();
                    let nu = (cu * 4).clamp(8, 96);
                    let nv = (cv * 4).clamp(8, 96);
                    let [[u0, u1], [v0, v1]] = b.domain();
                    let mut out = Vec::with_capacity((nu + 1) * (nv + 1));
                    for i in 0..=nu {
                        for j in 0..=nv {
                            let u = u0 + (u1 - u0) * i as f64 / nu as f64;
                            let v = v0 + (v1 - v0) * j as f64 / nv as f64;
                            out.push(([u, v], b.d1(u, v).0));
                        }
                    }
                    out
                });
                let mut best = ([0.0, 0.0], f64::INFINITY);
                for (uv, q) in seeds {
                    let e = dist(*q, p);
                    if e < best.1 {
                        best = (*uv, e);
                    }
                }
                best.0
            }
            Surface::Extrusion { curve, d } => {
                // project along d onto the curve: minimise the distance perpendicular to d
                let dd = dot(*d, *d).max(1e-300);
                let (a, b) = curve.domain();
                let (a, b) = if a.is_finite() && b.is_finite() { (a, b) } else { (-10.0, 10.0) };
                let n = curve.segments(a, b).clamp(16, 2048) * 2;
                let mut best = (a, f64::INFINITY, 0.0);
                for i in 0..=n {
                    let t = a + (b - a) * i as f64 / n as f64;
                    let c = curve.eval(t);
                    let w = sub(p, c);
                    let s = dot(w, *d) / dd;
                    let e = norm(axpy(w, -s, *d));
                    if e < best.1 {
                        best = (t, e, s);
                    }
                }
                [best.0, best.2]
            }
            Surface::Revolution { curve, o, a } => {
                let (lo, hi) = curve.domain();
                let (lo, hi) = if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (-10.0, 10.0) };
                let n = curve.segments(lo, hi).clamp(16, 2048) * 2;
                let d = sub(p, *o);
                let zp = dot(d, *a);
                let rp = norm(axpy(d, -zp, *a));
                let mut best = (lo, f64::INFINITY);
                for i in 0..=n {
                    let t = lo + (hi - lo) * i as f64 / n as f64;
                    let dc = sub(curve.eval(t), *o);
                    let zc = dot(dc, *a);
                    let rc = norm(axpy(dc, -zc, *a));
                    let e = (zp - zc).hypot(rp - rc);
                    if e < best.1 {
                        best = (t, e);
                    }
                }
                // angle from the curve point to p about the axis
                let dc = sub(curve.eval(best.0), *o);
                let e1 = axpy(dc, -dot(dc, *a), *a);
                let e2 = cross(*a, e1);
                let pp = axpy(d, -zp, *a);
                let ang = dot(pp, e2).atan2(dot(pp, e1));
                [best.0, ang]
            }
            Surface::Offset { base, .. } => base.project(p, None),
            _ => self.project(p, None),
        }
    }

    /// Gauss–Newton refinement of a projection.
    fn refine(&self, p: V3, mut uv: [f64; 2]) -> [f64; 2] {
        let [[u0, u1], [v0, v1]] = self.domain();
        let per = self.periods();
        for _ in 0..40 {
            let (s, su, sv) = self.d1(uv[0], uv[1]);
            let r = sub(s, p);
            let (a11, a12, a22) = (dot(su, su), dot(su, sv), dot(sv, sv));
            let (b1, b2) = (-dot(r, su), -dot(r, sv));
            let det = a11 * a22 - a12 * a12;
            let scale_ = (a11 * a22).max(1e-300);
            let (du, dv) = if det > 1e-12 * scale_ {
                ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det)
            } else if a11 >= a22 && a11 > 1e-300 {
                (b1 / a11, 0.0)
            } else if a22 > 1e-300 {
                (0.0, b2 / a22)
            } else {
                break;
            };
            let mut nu = uv[0] + du;
            let mut nv = uv[1] + dv;
            if per[0].is_none() && u0.is_finite() && u1.is_finite() {
                nu = nu.clamp(u0, u1);
            }
            if per[1].is_none() && v0.is_finite() && v1.is_finite() {
                nv = nv.clamp(v0, v1);
            }
            let moved = (nu - uv[0]).abs() + (nv - uv[1]).abs();
            uv = [nu, nv];
            if moved <= 1e-14 * (1.0 + uv[0].abs() + uv[1].abs()) {
                break;
            }
        }
        uv
    }
}

fn curve_period(c: &Curve) -> Option<f64> {
    if let Some(p) = c.period() {
        return Some(p);
    }
    if c.closed_bounded() {
        let (a, b) = c.domain();
        return Some(b - a);
    }
    None
}

/// Whether a B-spline surface closes on itself along u (`dir = 0`) or v (`dir = 1`),
/// checked numerically at several iso-lines.
pub(crate) fn bspline_closed(b: &BsSurface, dir: usize) -> bool {
    let [[u0, u1], [v0, v1]] = b.domain();
    let mut size: f64 = 0.0;
    let mut gap: f64 = 0.0;
    for k in 0..=8 {
        let s = k as f64 / 8.0;
        let (pa, pb, pm) = if dir == 0 {
            let v = v0 + (v1 - v0) * s;
            (b.d1(u0, v).0, b.d1(u1, v).0, b.d1(0.5 * (u0 + u1), v).0)
        } else {
            let u = u0 + (u1 - u0) * s;
            (b.d1(u, v0).0, b.d1(u, v1).0, b.d1(u, 0.5 * (v0 + v1)).0)
        };
        size = size.max(dist(pa, pm));
        gap = gap.max(dist(pa, pb));
    }
    size > 0.0 && gap <= 1e-7 * size
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: V3, b: V3, tol: f64) -> bool {
        dist(a, b) <= tol
    }

    /// A cubic with interior knots, rational (weights not all 1).
    fn wavy() -> BsCurve {
        let pts: [(V3, f64); 6] =
            [([0.0, 0.0, 0.0], 1.0), ([1.0, 2.0, 0.5], 0.7), ([2.0, -1.0, 1.0], 1.3), ([3.0, 1.5, 0.0], 0.9), ([4.0, 0.0, -1.0], 1.1), ([5.0, 1.0, 0.0], 1.0)];
        BsCurve {
            p: 3,
            knots: vec![0.0, 0.0, 0.0, 0.0, 0.4, 0.7, 1.0, 1.0, 1.0, 1.0],
            poles: pts.iter().map(|(q, w)| [q[0] * w, q[1] * w, q[2] * w, *w]).collect(),
            rational: true,
        }
    }

    #[test]
    fn a_restricted_curve_is_the_curve_over_its_range() {
        let c = wavy();
        // inside spans, at a knot, to the ends
        for (a, b) in [(0.13, 0.86), (0.4, 0.55), (0.0, 0.7), (0.2, 1.0), (0.5, 0.5000001)] {
            let r = c.restricted(a, b).unwrap();
            assert_eq!(r.domain(), (a, b));
            assert_eq!(r.knots.len(), r.poles.len() + 4);
            for i in 0..=20 {
                let t = a + (b - a) * i as f64 / 20.0;
                assert!(close(r.d1(t).0, c.d1(t).0, 1e-12), "{a}..{b} at {t}: {:?} vs {:?}", r.d1(t).0, c.d1(t).0);
            }
            // run the other way
            let back = r.reversed();
            for i in 0..=20 {
                let t = a + (b - a) * i as f64 / 20.0;
                assert!(close(back.d1(a + b - t).0, c.d1(t).0, 1e-12));
            }
        }
        assert!(c.restricted(0.6, 0.6).is_none());
    }

    #[test]
    fn an_edge_split_at_its_samples_is_the_curve_in_pieces() {
        use crate::io::step_in::{CadCurve, CadEdge};
        let c = wavy();
        let ts: Vec<f64> = (0..=40).map(|i| i as f64 / 40.0).collect();
        let points: Vec<V3> = ts.iter().map(|&t| c.point(t)).collect();
        // the parameter of a point on the curve, to rounding
        for &t in &ts[1..40] {
            assert!((c.nearest_param(c.point(t)) - t).abs() < 1e-9, "at {t}");
        }
        let e = CadEdge {
            id: "#7".into(),
            solid: 0,
            points: points.clone(),
            curve: CadCurve::BSpline {
                degree: 3,
                knots: c.knots.clone(),
                poles: c.poles.iter().map(|h| [h[0] / h[3], h[1] / h[3], h[2] / h[3]]).collect(),
                weights: Some(c.poles.iter().map(|h| h[3]).collect()),
            },
        };
        // cut at samples 9 and 30 (and at an end, which is no cut)
        let at: std::collections::HashSet<[u64; 3]> = [points[9], points[30], points[40]].iter().map(|p| p.map(f64::to_bits)).collect();
        let pieces = e.split_at(&at);
        assert_eq!(pieces.len(), 3);
        assert_eq!(pieces.iter().map(|p| p.points.len()).collect::<Vec<_>>(), [10, 22, 11]);
        assert_eq!(pieces.iter().map(|p| p.id.as_str()).collect::<Vec<_>>(), ["#7/1", "#7/2", "#7/3"]);
        for p in &pieces {
            let CadCurve::BSpline { degree, knots, poles, weights } = &p.curve else { panic!("{:?}", p.curve) };
            let w = weights.as_ref().unwrap();
            let b = BsCurve {
                p: *degree,
                knots: knots.clone(),
                poles: poles.iter().zip(w).map(|(q, w)| [q[0] * w, q[1] * w, q[2] * w, *w]).collect(),
                rational: true,
            };
            let (d0, d1) = b.domain();
            // from its first sample to its last, through the others
            assert!(close(b.point(d0), p.points[0], 1e-12) && close(b.point(d1), *p.points.last().unwrap(), 1e-12));
            for q in &p.points {
                assert!(close(b.point(b.nearest_param(*q)), *q, 1e-12));
            }
        }
        // no cut: the edge itself
        assert_eq!(e.split_at(&Default::default()), vec![e.clone()]);
    }

    #[test]
    fn a_closed_curve_cut_at_a_point_and_joined_again_is_the_curve_from_there() {
        // a closed rational cubic: its last pole is its first
        let mut c = wavy();
        let first = c.poles[0];
        let n = c.poles.len();
        c.poles[n - 1] = first;
        let (a, b) = c.domain();
        let ts = 0.55;
        let (x, y) = (c.restricted(ts, b).unwrap(), c.restricted(a, ts).unwrap());
        let j = x.joined(&y, 1e-12).unwrap();
        assert_eq!(j.knots.len(), j.poles.len() + 4);
        let (d0, d1) = j.domain();
        assert!((d1 - d0 - (b - a)).abs() < 1e-15);
        for i in 0..=40 {
            // the joined curve at d0 + u is the closed curve at ts + u, wrapped
            let u = (b - a) * i as f64 / 40.0;
            let t = if ts + u <= b { ts + u } else { ts + u - (b - a) };
            assert!(close(j.point(d0 + u), c.point(t), 1e-12), "{u}");
        }
        // another degree, or a gap, is not joined
        assert!(x.joined(&BsCurve { p: 2, knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], poles: vec![first; 3], rational: false }, 1e-12).is_none());
        assert!(x.joined(&c.restricted(0.1, 0.3).unwrap(), 1e-12).is_none());
    }

    #[test]
    fn an_ellipse_arc_is_exact_either_way_round() {
        let f = Frame::new([1.0, 2.0, 3.0], Some([0.0, 0.6, 0.8]), Some([1.0, 0.0, 0.0])).unwrap();
        let (a, b) = (5.0, 2.0);
        for (t0, t1) in [(0.3, 2.9), (0.0, TAU), (4.0, 1.0), (1.0, 1.2)] {
            let c = ellipse_arc(&f, a, b, t0, t1).unwrap();
            let (d0, d1) = c.domain();
            assert!(close(c.d1(d0).0, f.at(a * t0.cos(), b * t0.sin(), 0.0), 1e-12));
            assert!(close(c.d1(d1).0, f.at(a * t1.cos(), b * t1.sin(), 0.0), 1e-12));
            for i in 0..=100 {
                let p = c.d1(d0 + (d1 - d0) * i as f64 / 100.0).0;
                // in the ellipse's plane and on it: (x/a)² + (y/b)² = 1
                let q = sub(p, f.o);
                let (x, y, z) = (dot(q, f.x), dot(q, f.y), dot(q, f.z));
                assert!(z.abs() < 1e-12 && ((x / a).powi(2) + (y / b).powi(2) - 1.0).abs() < 1e-12, "{x} {y} {z}");
            }
        }
    }

    #[test]
    fn rational_quarter_circle() {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let c = BsCurve {
            p: 2,
            knots: vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            poles: vec![[1.0, 0.0, 0.0, 1.0], [w, w, 0.0, w], [0.0, 1.0, 0.0, 1.0]],
            rational: true,
        };
        for i in 0..=10 {
            let t = i as f64 / 10.0;
            let (p, d) = c.d1(t);
            assert!((norm(p) - 1.0).abs() < 1e-12);
            assert!(dot(p, d).abs() < 1e-9);
            let h = 1e-6;
            let fd = scale(sub(c.d1((t + h).min(1.0)).0, c.d1((t - h).max(0.0)).0), 1.0 / ((t + h).min(1.0) - (t - h).max(0.0)));
            assert!(close(fd, d, 1e-5), "{fd:?} {d:?}");
        }
    }

    #[test]
    fn cone_projection_is_inverse() {
        let f = Frame::new([1.0, 2.0, 3.0], Some([0.0, 1.0, 1.0]), Some([1.0, 0.0, 0.0])).unwrap_or(Frame {
            o: [0.0; 3],
            x: [1.0, 0.0, 0.0],
            y: [0.0, 1.0, 0.0],
            z: [0.0, 0.0, 1.0],
        });
        let s = Surface::Cone { f, r: 2.0, tan: 0.2, semi_angle: 0.2f64.atan() };
        for (u, v) in [(0.3, 1.0), (2.0, -3.0), (-1.0, 7.5)] {
            let p = s.eval(u, v);
            let uv = s.project(p, None);
            assert!(close(s.eval(uv[0], uv[1]), p, 1e-12));
            assert!((uv[1] - v).abs() < 1e-12);
        }
    }
}
