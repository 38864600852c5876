//! Support functions of convex contours and C¹ trigonometric splines (paper §4.5;
//! MATH.md §6(b)).
//!
//! With `n(φ) = (cos φ, sin φ)`, a convex contour is given by its support function
//! `f(φ) = max_{c ∈ contour} ⟨c, n(φ)⟩`; the contour point with normal `n(φ)` is
//! `c(φ) = f n + f' n'` and its curvature radius is `f + f''`.
//!
//! The space `V_j` holds the `2π`-periodic C¹ functions that on each of the `N = 2^j`
//! uniform pieces `[φᵢ, φᵢ₊₁]`, `φᵢ = 2πi/N`, lie in `span{1, cos φ, sin φ}`. Such a
//! piece `a + b cos φ + c sin φ` is the support function of the circle with centre
//! `(b, c)` and (signed) radius `a`, so a function of `V_j` is the support function of
//! an arc spline, its curvature radius piecewise constant `= a`. Nesting
//! `V_j ⊂ V_{j+1}` holds because the breakpoints are dyadic; `dim V_j = N` (3N piece
//! coefficients, 2N conditions of C⁰ and C¹); `j ≥ 2` (four quarter arcs at least).
//!
//! Basis: the trigonometric B-splines of order 3 (Lyche–Winther recursion with
//! half-angle sines), `Bᵢ` supported on `[φᵢ, φᵢ₊₃]`, scaled to `Bᵢ(φᵢ₊₁) = ½`:
//! on its three pieces, with `s = sin(h/2)`, `h = 2π/N` and `y = φ − φᵢ`,
//! - `sin²(y/2) / (2s²)`,
//! - `(cos(y − 3h/2) cos(h/2) − cos h) / (2s²)`,
//! - `sin²((3h − y)/2) / (2s²)`.
//!
//! Pieces are stored about their midpoints `m` as `p + q sin x + r (1 − cos x)`,
//! `x = φ − m` (so `p = f(m)`, `q = f'(m)`, `r = f''(m)`, radius `a = p + r`), which
//! keeps evaluation free of cancellation on fine levels.
use super::filter::FilterBank;
use crate::bspline::gauss_legendre;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{PI, TAU};

/// `n(φ) = (cos φ, sin φ)`.
pub fn normal(phi: f64) -> [f64; 2] {
    [phi.cos(), phi.sin()]
}

/// A closed convex contour through its support function `f(φ)` (period 2π).
pub trait SupportFunction {
    /// `f(φ) = max ⟨c, n(φ)⟩` over the contour.
    fn support(&self, phi: f64) -> f64;
    /// `f'(φ)`; the default is a central difference (step 1e-5).
    fn derivative(&self, phi: f64) -> f64 {
        let h = 1e-5;
        (self.support(phi + h) - self.support(phi - h)) / (2.0 * h)
    }
    /// Curvature radius `f + f''` at the contour point with normal `n(φ)`; the default
    /// is a central second difference (step 1e-3).
    fn curvature_radius(&self, phi: f64) -> f64 {
        let h = 1e-3;
        let f = self.support(phi);
        f + (self.support(phi + h) - 2.0 * f + self.support(phi - h)) / (h * h)
    }
    /// Angles in `[0, 2π)` where `f` is not smooth (integration splits there).
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
    /// The contour point with normal `n(φ)`: `c(φ) = f n + f' n'`.
    fn contour_point(&self, phi: f64) -> [f64; 2] {
        let (f, d) = (self.support(phi), self.derivative(phi));
        let (c, s) = (phi.cos(), phi.sin());
        [f * c - d * s, f * s + d * c]
    }
    /// Points along the contour for deviation measurements (`m` about how many).
    fn contour_samples(&self, m: usize) -> Vec<[f64; 2]> {
        (0..m).map(|i| self.contour_point(TAU * i as f64 / m as f64)).collect()
    }
    /// Euclidean distance from `q` to the contour. The default samples 720 contour
    /// points and refines the nearest by golden-section search in `φ`.
    fn distance_to_contour(&self, q: [f64; 2]) -> f64 {
        let m = 720;
        let d = |phi: f64| {
            let c = self.contour_point(phi);
            (c[0] - q[0]).hypot(c[1] - q[1])
        };
        let (mut best, mut bd) = (0.0, f64::INFINITY);
        for i in 0..m {
            let phi = TAU * i as f64 / m as f64;
            let v = d(phi);
            if v < bd {
                bd = v;
                best = phi;
            }
        }
        let h = TAU / m as f64;
        bd.min(golden_min(&d, best - h, best + h).1)
    }
}

pub(crate) use crate::minimize::golden_min;

/// One circular arc of an arc spline: the points `centre + radius·n(φ)`, `φ ∈ [φ₀, φ₁]`.
/// A negative radius traverses the circle of radius `|radius|` backwards (a concave
/// stretch of the contour).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Arc {
    /// centre `(b, c)`
    pub centre: [f64; 2],
    /// signed radius `a`
    pub radius: f64,
    /// normal angle range `[φ₀, φ₁]`
    pub phi: [f64; 2],
}

impl Arc {
    /// Point with normal angle `φ`.
    pub fn point(&self, phi: f64) -> [f64; 2] {
        let n = normal(phi);
        [self.centre[0] + self.radius * n[0], self.centre[1] + self.radius * n[1]]
    }
    /// Exact Euclidean distance from `q` to the arc.
    pub fn distance(&self, q: [f64; 2]) -> f64 {
        let (dx, dy) = (q[0] - self.centre[0], q[1] - self.centre[1]);
        let rho = dx.hypot(dy);
        let ends = {
            let (a, b) = (self.point(self.phi[0]), self.point(self.phi[1]));
            (a[0] - q[0]).hypot(a[1] - q[1]).min((b[0] - q[0]).hypot(b[1] - q[1]))
        };
        if rho == 0.0 || self.radius == 0.0 {
            return ends.min((rho - self.radius.abs()).abs());
        }
        let mut target = dy.atan2(dx);
        if self.radius < 0.0 {
            target += PI;
        }
        // bring target into [φ₀, φ₀ + 2π)
        let t = self.phi[0] + (target - self.phi[0]).rem_euclid(TAU);
        if t <= self.phi[1] {
            (rho - self.radius.abs()).abs()
        } else {
            ends
        }
    }
}

/// A function of `V_j` (or any periodic piecewise `span{1, cos, sin}` function on `N`
/// uniform pieces), stored per piece as `(p, q, r)`: `p + q sin x + r(1 − cos x)`,
/// `x = φ − mᵢ` about the piece midpoint `mᵢ` (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct TrigSpline {
    pieces: Vec<[f64; 3]>,
}

impl TrigSpline {
    /// From local piece coefficients `(p, q, r)`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for fewer than 3 pieces, [`Error::NonFinite`].
    pub fn from_local(pieces: Vec<[f64; 3]>) -> Result<Self> {
        if pieces.len() < 3 {
            return Err(Error::InvalidSpace(format!("{} pieces are too few for a C¹ trigonometric spline", pieces.len())));
        }
        if pieces.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("trigonometric spline pieces".into()));
        }
        Ok(Self { pieces })
    }

    /// From global piece coefficients `(a, b, c)`: `f = a + b cos φ + c sin φ` on piece `i`
    /// (the circle with centre `(b, c)` and radius `a`).
    ///
    /// # Errors
    /// As [`TrigSpline::from_local`].
    pub fn from_global(pieces: &[[f64; 3]]) -> Result<Self> {
        let n = pieces.len();
        let h = TAU / n.max(1) as f64;
        let local = pieces
            .iter()
            .enumerate()
            .map(|(i, &[a, b, c])| {
                let m = (i as f64 + 0.5) * h;
                let (cm, sm) = (m.cos(), m.sin());
                let p = a + b * cm + c * sm;
                let q = -b * sm + c * cm;
                let r = -b * cm - c * sm;
                [p, q, r]
            })
            .collect();
        Self::from_local(local)
    }

    /// The support function of one circle, on `n` pieces (it lies in every `V_j`).
    ///
    /// # Errors
    /// As [`TrigSpline::from_local`].
    pub fn circle(centre: [f64; 2], radius: f64, n: usize) -> Result<Self> {
        Self::from_global(&vec![[radius, centre[0], centre[1]]; n])
    }

    /// Number of pieces `N`.
    pub fn len(&self) -> usize {
        self.pieces.len()
    }
    /// Always false (at least three pieces).
    pub fn is_empty(&self) -> bool {
        self.pieces.is_empty()
    }
    /// Piece width `h = 2π/N`.
    pub fn width(&self) -> f64 {
        TAU / self.len() as f64
    }
    /// Local coefficients `(p, q, r)` of all pieces.
    pub fn local(&self) -> &[[f64; 3]] {
        &self.pieces
    }
    /// Global coefficients `(a, b, c)` of piece `i`: radius `a`, centre `(b, c)`.
    pub fn global(&self, i: usize) -> [f64; 3] {
        let [p, q, r] = self.pieces[i];
        let m = (i as f64 + 0.5) * self.width();
        let (cm, sm) = (m.cos(), m.sin());
        [p + r, -r * cm - q * sm, -r * sm + q * cm]
    }
    /// Breakpoint `φᵢ = 2πi/N`.
    pub fn breakpoint(&self, i: usize) -> f64 {
        TAU * i as f64 / self.len() as f64
    }
    /// The arc of piece `i`.
    pub fn arc(&self, i: usize) -> Arc {
        let [a, b, c] = self.global(i);
        Arc { centre: [b, c], radius: a, phi: [self.breakpoint(i), self.breakpoint(i + 1)] }
    }
    /// Piece index and local coordinate `x = φ − mᵢ` of `φ` (any real, taken mod 2π).
    pub fn locate(&self, phi: f64) -> (usize, f64) {
        let n = self.len();
        let h = self.width();
        let w = phi.rem_euclid(TAU);
        let i = ((w / h).floor() as usize).min(n - 1);
        (i, w - (i as f64 + 0.5) * h)
    }
    /// `[f, f', f'']` at `φ`.
    pub fn eval_ders(&self, phi: f64) -> [f64; 3] {
        let (i, x) = self.locate(phi);
        let [p, q, r] = self.pieces[i];
        let (s, c) = x.sin_cos();
        let half = (0.5 * x).sin();
        [p + q * s + r * 2.0 * half * half, q * c + r * s, -q * s + r * c]
    }
    /// `f(φ)`.
    pub fn eval(&self, phi: f64) -> f64 {
        self.eval_ders(phi)[0]
    }
    /// Largest jump of `f` and of `f'` over the breakpoints (zero for a function of `V_j`).
    pub fn continuity_defect(&self) -> (f64, f64) {
        let n = self.len();
        let h = self.width();
        let (mut d0, mut d1) = (0.0f64, 0.0f64);
        for i in 0..n {
            let j = (i + 1) % n;
            let val = |k: usize, x: f64| {
                let [p, q, r] = self.pieces[k];
                let half = (0.5 * x).sin();
                (p + q * x.sin() + 2.0 * r * half * half, q * x.cos() + r * x.sin())
            };
            let (l0, l1) = val(i, 0.5 * h);
            let (r0, r1) = val(j, -0.5 * h);
            d0 = d0.max((l0 - r0).abs());
            d1 = d1.max((l1 - r1).abs());
        }
        (d0, d1)
    }
    /// Whether every radius is non-negative: the arc spline is then a convex curve.
    pub fn is_convex(&self) -> bool {
        (0..self.len()).all(|i| self.global(i)[0] >= 0.0)
    }
}

impl SupportFunction for TrigSpline {
    fn support(&self, phi: f64) -> f64 {
        self.eval(phi)
    }
    fn derivative(&self, phi: f64) -> f64 {
        self.eval_ders(phi)[1]
    }
    fn curvature_radius(&self, phi: f64) -> f64 {
        let [f, _, d2] = self.eval_ders(phi);
        f + d2
    }
    fn breakpoints(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.breakpoint(i)).collect()
    }
    fn contour_point(&self, phi: f64) -> [f64; 2] {
        let (i, _) = self.locate(phi);
        self.arc(i).point(phi)
    }
    fn contour_samples(&self, m: usize) -> Vec<[f64; 2]> {
        let per = m.div_ceil(self.len()).max(2);
        let mut out = Vec::new();
        for i in 0..self.len() {
            let arc = self.arc(i);
            for k in 0..per {
                out.push(arc.point(arc.phi[0] + (arc.phi[1] - arc.phi[0]) * k as f64 / per as f64));
            }
        }
        out
    }
    fn distance_to_contour(&self, q: [f64; 2]) -> f64 {
        (0..self.len()).map(|i| self.arc(i).distance(q)).fold(f64::INFINITY, f64::min)
    }
}

/// A convex polygon: `f(φ) = maxᵢ ⟨vᵢ, n(φ)⟩`, piecewise `a cos φ + b sin φ` with
/// breakpoints at the edge normals; its curvature radius is zero between them.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<[f64; 2]>,
    angles: Vec<f64>,
    owner: Vec<usize>,
}

impl ConvexPolygon {
    /// The polygon of a closed convex contour given as a polyline (either orientation,
    /// closing point optional, collinear points allowed). Points farther than 1e-6 of
    /// the diameter inside the convex hull make the contour non-convex.
    ///
    /// # Errors
    /// [`Error::NonFinite`]; [`Error::Geometry`] for fewer than 3 points, a hull of zero
    /// area, or a non-convex contour.
    pub fn new(points: &[[f64; 2]]) -> Result<Self> {
        let poly = Self::hull_of(points)?;
        let diam = poly.diameter();
        let worst = points.iter().map(|&p| poly.distance_to_contour(p)).fold(0.0, f64::max);
        if worst > 1e-6 * diam {
            return Err(Error::Geometry(format!("contour is not convex: a point lies {worst:.3e} inside its convex hull (diameter {diam:.3e})")));
        }
        Ok(poly)
    }

    /// The convex hull of any point set (Andrew's monotone chain), counter-clockwise.
    ///
    /// # Errors
    /// As [`ConvexPolygon::new`], except non-convexity.
    pub fn hull_of(points: &[[f64; 2]]) -> Result<Self> {
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("contour points".into()));
        }
        let mut p: Vec<[f64; 2]> = points.to_vec();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        p.dedup();
        if p.len() < 3 {
            return Err(Error::Geometry(format!("a contour needs at least 3 distinct points, got {}", p.len())));
        }
        let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
        let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
            for &q in iter {
                while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                    hull.pop();
                }
                hull.push(q);
            }
            hull.pop();
        }
        let area: f64 = (0..hull.len())
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            * 0.5;
        let scale = p.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        if hull.len() < 3 || area <= 1e-14 * scale * scale {
            return Err(Error::Geometry("contour has zero area (all points on a line)".into()));
        }
        let n = hull.len();
        let mut pairs: Vec<(f64, usize)> = (0..n)
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % n]);
                // outward normal of a counter-clockwise edge: direction rotated by −90°
                let ang = (-(b[0] - a[0])).atan2(b[1] - a[1]).rem_euclid(TAU);
                (ang, (i + 1) % n)
            })
            .collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self { vertices: hull, angles: pairs.iter().map(|p| p.0).collect(), owner: pairs.iter().map(|p| p.1).collect() })
    }

    /// Hull vertices, counter-clockwise.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// Largest distance between two vertices.
    pub fn diameter(&self) -> f64 {
        let mut d = 0.0f64;
        for a in &self.vertices {
            for b in &self.vertices {
                d = d.max((a[0] - b[0]).hypot(a[1] - b[1]));
            }
        }
        d
    }

    fn vertex_for(&self, phi: f64) -> usize {
        let w = phi.rem_euclid(TAU);
        let k = self.angles.partition_point(|&a| a <= w);
        let idx = if k == 0 { self.owner[self.owner.len() - 1] } else { self.owner[k - 1] };
        // guard against rounding at the breakpoints: best of the vertex and its neighbours
        let n = self.vertices.len();
        let nv = normal(phi);
        let val = |i: usize| self.vertices[i][0] * nv[0] + self.vertices[i][1] * nv[1];
        [idx, (idx + 1) % n, (idx + n - 1) % n].into_iter().fold(idx, |b, i| if val(i) > val(b) { i } else { b })
    }
}

impl SupportFunction for ConvexPolygon {
    fn support(&self, phi: f64) -> f64 {
        let v = self.vertices[self.vertex_for(phi)];
        v[0] * phi.cos() + v[1] * phi.sin()
    }
    fn derivative(&self, phi: f64) -> f64 {
        let v = self.vertices[self.vertex_for(phi)];
        -v[0] * phi.sin() + v[1] * phi.cos()
    }
    fn curvature_radius(&self, _phi: f64) -> f64 {
        0.0
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.angles.clone()
    }
    fn contour_point(&self, phi: f64) -> [f64; 2] {
        self.vertices[self.vertex_for(phi)]
    }
    fn contour_samples(&self, m: usize) -> Vec<[f64; 2]> {
        let n = self.vertices.len();
        let per = m.div_ceil(n).max(1);
        let mut out = Vec::with_capacity(n * per);
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            for k in 0..per {
                let s = k as f64 / per as f64;
                out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
            }
        }
        out
    }
    fn distance_to_contour(&self, q: [f64; 2]) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let l2 = ex * ex + ey * ey;
                let s = if l2 > 0.0 { (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (a[0] + s * ex - q[0]).hypot(a[1] + s * ey - q[1])
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// An ellipse with centre `c`, semi-axes `a`, `b` and the `a` axis at angle `θ`:
/// `f(φ) = ⟨c, n(φ)⟩ + √(a² cos²(φ − θ) + b² sin²(φ − θ))`, curvature radius
/// `a²b² / (a² cos² + b² sin²)^{3/2}`. `a = b` is a circle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    /// centre
    pub centre: [f64; 2],
    /// semi-axis along the direction `θ`
    pub a: f64,
    /// semi-axis across
    pub b: f64,
    /// angle `θ` of the first axis
    pub angle: f64,
}

impl Ellipse {
    /// An axis-parallel ellipse.
    pub fn new(centre: [f64; 2], a: f64, b: f64) -> Self {
        Self { centre, a, b, angle: 0.0 }
    }
    /// A circle.
    pub fn circle(centre: [f64; 2], r: f64) -> Self {
        Self::new(centre, r, r)
    }
    fn parts(&self, phi: f64) -> (f64, f64, f64) {
        let u = phi - self.angle;
        let (a2, b2) = (self.a * self.a, self.b * self.b);
        let s = a2 * u.cos().powi(2) + b2 * u.sin().powi(2);
        let s1 = (b2 - a2) * (2.0 * u).sin();
        let s2 = 2.0 * (b2 - a2) * (2.0 * u).cos();
        (s, s1, s2)
    }
}

impl SupportFunction for Ellipse {
    fn support(&self, phi: f64) -> f64 {
        let n = normal(phi);
        self.centre[0] * n[0] + self.centre[1] * n[1] + self.parts(phi).0.sqrt()
    }
    fn derivative(&self, phi: f64) -> f64 {
        let (s, s1, _) = self.parts(phi);
        -self.centre[0] * phi.sin() + self.centre[1] * phi.cos() + s1 / (2.0 * s.sqrt())
    }
    fn curvature_radius(&self, phi: f64) -> f64 {
        let s = self.parts(phi).0;
        (self.a * self.b).powi(2) / (s * s.sqrt())
    }
}

/// A smooth closed convex contour given by a parametrisation `s ↦ c(s)`, `s ∈ [0, 1)`
/// periodic. The support function is the maximum of `⟨c(s), n(φ)⟩` over `samples`
/// parameters, refined by golden-section search between the neighbours of the best.
pub struct ParametricContour {
    curve: Box<dyn Fn(f64) -> [f64; 2] + Send + Sync>,
    samples: Vec<[f64; 2]>,
}

impl std::fmt::Debug for ParametricContour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParametricContour").field("samples", &self.samples.len()).finish()
    }
}

impl ParametricContour {
    /// Wraps a parametrisation, sampled at `samples` (≥ 16) parameters.
    ///
    /// # Errors
    /// [`Error::Geometry`] for too few samples or a non-convex sampled contour,
    /// [`Error::NonFinite`].
    pub fn new(curve: impl Fn(f64) -> [f64; 2] + Send + Sync + 'static, samples: usize) -> Result<Self> {
        if samples < 16 {
            return Err(Error::Geometry(format!("{samples} samples are too few for a parametric contour (need 16)")));
        }
        let pts: Vec<[f64; 2]> = (0..samples).map(|i| curve(i as f64 / samples as f64)).collect();
        ConvexPolygon::new(&pts)?;
        Ok(Self { curve: Box::new(curve), samples: pts })
    }
    fn argmax(&self, phi: f64) -> f64 {
        let n = normal(phi);
        let m = self.samples.len();
        let val = |p: [f64; 2]| p[0] * n[0] + p[1] * n[1];
        let best = (0..m).fold(0, |b, i| if val(self.samples[i]) > val(self.samples[b]) { i } else { b });
        let h = 1.0 / m as f64;
        let s0 = best as f64 * h;
        let g = |s: f64| -val((self.curve)(s.rem_euclid(1.0)));
        golden_min(&g, s0 - h, s0 + h).0.rem_euclid(1.0)
    }
}

impl SupportFunction for ParametricContour {
    fn support(&self, phi: f64) -> f64 {
        let p = (self.curve)(self.argmax(phi));
        let n = normal(phi);
        p[0] * n[0] + p[1] * n[1]
    }
    fn derivative(&self, phi: f64) -> f64 {
        let p = (self.curve)(self.argmax(phi));
        -p[0] * phi.sin() + p[1] * phi.cos()
    }
    fn contour_point(&self, phi: f64) -> [f64; 2] {
        (self.curve)(self.argmax(phi))
    }
    fn contour_samples(&self, m: usize) -> Vec<[f64; 2]> {
        (0..m).map(|i| (self.curve)(i as f64 / m as f64)).collect()
    }
    fn distance_to_contour(&self, q: [f64; 2]) -> f64 {
        let m = self.samples.len();
        let d = |p: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        let best = (0..m).fold(0, |b, i| if d(self.samples[i]) < d(self.samples[b]) { i } else { b });
        let h = 1.0 / m as f64;
        let s0 = best as f64 * h;
        let g = |s: f64| d((self.curve)(s.rem_euclid(1.0)));
        d(self.samples[best]).min(golden_min(&g, s0 - h, s0 + h).1)
    }
}

/// Quadrature nodes and weights over `[0, 2π)` adapted to the piece structure: each of
/// the `n` uniform pieces is split at `extra` breakpoints and into parts of width at
/// most π/32, with 16 Gauss–Legendre nodes each. Returns `(piece, φ, weight)`.
pub(crate) fn quadrature(n: usize, extra: &[f64]) -> Vec<(usize, f64, f64)> {
    let h = TAU / n as f64;
    let (xg, wg) = gauss_legendre(16);
    let mut ex: Vec<f64> = extra.iter().map(|v| v.rem_euclid(TAU)).collect();
    ex.sort_by(f64::total_cmp);
    let mut out = Vec::new();
    for s in 0..n {
        let (a, b) = (s as f64 * h, (s + 1) as f64 * h);
        let mut cuts = vec![a];
        cuts.extend(ex.iter().copied().filter(|&v| v > a + 1e-14 && v < b - 1e-14));
        cuts.push(b);
        for w in cuts.windows(2) {
            let parts = ((w[1] - w[0]) / (PI / 32.0)).ceil().max(1.0) as usize;
            for k in 0..parts {
                let lo = w[0] + (w[1] - w[0]) * k as f64 / parts as f64;
                let hi = w[0] + (w[1] - w[0]) * (k + 1) as f64 / parts as f64;
                for (x, wq) in xg.iter().zip(&wg) {
                    out.push((s, 0.5 * (lo + hi) + 0.5 * (hi - lo) * x, 0.5 * (hi - lo) * wq));
                }
            }
        }
    }
    out
}

/// The space `V_j` of C¹ trigonometric splines on `2^j` uniform pieces (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrigSplineSpace {
    level: usize,
}

/// Largest trigonometric-spline level accepted (1024 pieces; the solves are dense).
pub const MAX_TRIG_LEVEL: usize = 10;

impl TrigSplineSpace {
    /// `V_level`, `2 ≤ level ≤ MAX_TRIG_LEVEL`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] outside that range.
    pub fn new(level: usize) -> Result<Self> {
        if !(2..=MAX_TRIG_LEVEL).contains(&level) {
            return Err(Error::InvalidSpace(format!("trigonometric spline level {level} outside [2, {MAX_TRIG_LEVEL}] (2^level pieces)")));
        }
        Ok(Self { level })
    }
    /// The level `j`.
    pub fn level(&self) -> usize {
        self.level
    }
    /// Number of pieces and of basis functions, `N = 2^j`.
    pub fn dim(&self) -> usize {
        1 << self.level
    }
    /// Piece width `h = 2π/N`.
    pub fn width(&self) -> f64 {
        TAU / self.dim() as f64
    }

    /// Local coefficients `(p, q, r)` of `B₀` on its pieces 0, 1, 2 (about their
    /// midpoints; closed forms free of cancellation).
    pub fn basis_local(&self) -> [[f64; 3]; 3] {
        let h = self.width();
        let s2 = (0.5 * h).sin().powi(2);
        // piece 0: sin²(y/2)/(2s²), y = x + h/2
        let p0 = (0.25 * h).sin().powi(2) / (2.0 * s2);
        let q0 = (0.5 * h).sin() / (4.0 * s2);
        let r0 = (0.5 * h).cos() / (4.0 * s2);
        // piece 1: (cos x cos(h/2) − cos h)/(2s²); cos(h/2) − cos h = 2 sin(3h/4) sin(h/4)
        let p1 = (0.75 * h).sin() * (0.25 * h).sin() / s2;
        let r1 = -(0.5 * h).cos() / (2.0 * s2);
        [[p0, q0, r0], [p1, 0.0, r1], [p0, -q0, r0]]
    }

    /// The spline `Σ xᵢ Bᵢ`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn spline(&self, x: &[f64]) -> Result<TrigSpline> {
        let n = self.dim();
        if x.len() != n {
            return Err(Error::DimensionMismatch { what: "trigonometric spline coefficients", expected: n, got: x.len() });
        }
        let b = self.basis_local();
        let pieces = (0..n)
            .map(|s| {
                let mut pqr = [0.0; 3];
                for (o, form) in b.iter().enumerate() {
                    let xi = x[(s + n - o) % n];
                    for k in 0..3 {
                        pqr[k] += xi * form[k];
                    }
                }
                pqr
            })
            .collect();
        TrigSpline::from_local(pieces)
    }

    /// Values of the three basis functions `B_s, B_{s−1}, B_{s−2}` that live on piece `s`,
    /// at `φ`, with their indices.
    fn basis_at(&self, s: usize, phi: f64) -> [(usize, f64); 3] {
        let n = self.dim();
        let h = self.width();
        let x = phi - (s as f64 + 0.5) * h;
        let (sx, half) = (x.sin(), (0.5 * x).sin());
        let b = self.basis_local();
        let mut out = [(0, 0.0); 3];
        for (o, form) in b.iter().enumerate() {
            out[o] = ((s + n - o) % n, form[0] + form[1] * sx + form[2] * 2.0 * half * half);
        }
        out
    }

    /// Value of `Bᵢ` at `φ`.
    pub fn basis_value(&self, i: usize, phi: f64) -> f64 {
        let w = phi.rem_euclid(TAU);
        let s = ((w / self.width()).floor() as usize).min(self.dim() - 1);
        self.basis_at(s, w).iter().filter(|(j, _)| *j == i).map(|(_, v)| v).sum()
    }

    /// Gram matrix `∫₀^{2π} Bᵢ Bₖ dφ` (quadrature exact to rounding).
    pub fn gram(&self) -> DMatrix<f64> {
        let n = self.dim();
        let mut g = DMatrix::zeros(n, n);
        for (s, phi, w) in quadrature(n, &[]) {
            let b = self.basis_at(s, phi);
            for &(i, vi) in &b {
                for &(k, vk) in &b {
                    g[(i, k)] += w * vi * vk;
                }
            }
        }
        g
    }

    /// Moments `∫ f Bᵢ dφ` of a support function (quadrature split at its breakpoints).
    pub fn moments(&self, f: &dyn SupportFunction) -> Vec<f64> {
        let n = self.dim();
        let mut m = vec![0.0; n];
        for (s, phi, w) in quadrature(n, &f.breakpoints()) {
            let v = f.support(phi);
            for (i, bi) in self.basis_at(s, phi) {
                m[i] += w * v * bi;
            }
        }
        m
    }

    /// Coefficients of the L2(dφ) projection of `f` onto `V_j` (Corollary 9: the
    /// optimum of (17) for either deviation form).
    ///
    /// # Errors
    /// [`Error::NonFinite`] if `f` returns NaN, [`Error::Singular`] (not expected).
    pub fn project_coeffs(&self, f: &dyn SupportFunction) -> Result<Vec<f64>> {
        let m = self.moments(f);
        if m.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("support function values".into()));
        }
        let chol = self.gram().cholesky().ok_or_else(|| Error::Singular("trigonometric spline Gram matrix".into()))?;
        Ok(chol.solve(&DVector::from_vec(m)).iter().copied().collect())
    }

    /// The L2(dφ) projection of `f` onto `V_j` as a spline.
    ///
    /// # Errors
    /// As [`TrigSplineSpace::project_coeffs`].
    pub fn project(&self, f: &dyn SupportFunction) -> Result<TrigSpline> {
        self.spline(&self.project_coeffs(f)?)
    }

    /// Refinement matrix `V_j → V_{j+1}` (`2N × N`): column `i` holds the coefficients
    /// of `Bᵢ` in the finer basis (exact since `V_j ⊂ V_{j+1}`; computed as
    /// `G_{j+1}⁻¹ ⟨B^{j+1}, B^j⟩`).
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] at the top level, [`Error::Singular`] (not expected).
    pub fn refinement_matrix(&self) -> Result<DMatrix<f64>> {
        let fine = Self::new(self.level + 1)?;
        let (n0, n1) = (self.dim(), fine.dim());
        let mut cross = DMatrix::zeros(n1, n0);
        for (s, phi, w) in quadrature(n1, &[]) {
            let bf = fine.basis_at(s, phi);
            let bc = self.basis_at(s / 2, phi);
            for &(a, va) in &bf {
                for &(i, vi) in &bc {
                    cross[(a, i)] += w * va * vi;
                }
            }
        }
        let chol = fine.gram().cholesky().ok_or_else(|| Error::Singular("trigonometric spline Gram matrix".into()))?;
        Ok(chol.solve(&cross))
    }

    /// The filter bank `V_j → V_{j+1}` with `W_j = V_{j+1} ⊖ V_j` in L2(dφ).
    ///
    /// # Errors
    /// As [`TrigSplineSpace::refinement_matrix`] and [`FilterBank::from_refinement`].
    pub fn filter_bank(&self) -> Result<FilterBank> {
        let p = self.refinement_matrix()?;
        FilterBank::from_refinement(p, Self::new(self.level + 1)?.gram())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_c1_and_matches_the_recursion() {
        for level in [2, 3, 6] {
            let sp = TrigSplineSpace::new(level).unwrap();
            let mut x = vec![0.0; sp.dim()];
            x[1] = 1.0;
            let b = sp.spline(&x).unwrap();
            let (d0, d1) = b.continuity_defect();
            assert!(d0 < 1e-13 && d1 < 1e-12, "level {level}: {d0} {d1}");
            // the recursion's closed form on the first piece, scaled
            let h = sp.width();
            for k in 0..5 {
                let y = h * k as f64 / 4.0;
                let want = (0.5 * y).sin().powi(2) / (2.0 * (0.5 * h).sin().powi(2));
                assert!((b.eval(h + y) - want).abs() < 1e-13);
            }
            assert!((b.eval(2.0 * h) - 0.5).abs() < 1e-13);
            if sp.dim() > 4 {
                assert!(b.eval(4.5 * h).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn circles_lie_in_every_space_and_global_local_roundtrip() {
        let sp = TrigSplineSpace::new(3).unwrap();
        let c = Ellipse::circle([0.3, -0.2], 1.5);
        let g = sp.project(&c).unwrap();
        for i in 0..g.len() {
            let [a, b, cc] = g.global(i);
            assert!((a - 1.5).abs() < 1e-12 && (b - 0.3).abs() < 1e-12 && (cc + 0.2).abs() < 1e-12);
        }
        let t = TrigSpline::from_global(&(0..8).map(|i| [1.0 + i as f64, 0.5, -0.25]).collect::<Vec<_>>()).unwrap();
        for i in 0..8 {
            let [a, b, c] = t.global(i);
            assert!((a - 1.0 - i as f64).abs() < 1e-13 && (b - 0.5).abs() < 1e-13 && (c + 0.25).abs() < 1e-13);
        }
    }

    #[test]
    fn polygon_support_function_and_distances() {
        let sq = ConvexPolygon::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [0.0, 1.0]]).unwrap();
        assert_eq!(sq.vertices().len(), 4);
        assert!((sq.support(0.0) - 2.0).abs() < 1e-15);
        assert!((sq.support(PI / 2.0) - 1.0).abs() < 1e-15);
        assert!((sq.support(PI / 4.0) - 3.0 / 2f64.sqrt()).abs() < 1e-15);
        assert!((sq.distance_to_contour([1.0, 0.5]) - 0.5).abs() < 1e-15);
        assert!(ConvexPolygon::new(&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.2], [2.0, 1.0], [0.0, 1.0]]).is_err());
        assert!(ConvexPolygon::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_err());
    }

    #[test]
    fn arc_distance_is_exact() {
        let a = Arc { centre: [0.0, 0.0], radius: 2.0, phi: [0.0, PI / 2.0] };
        assert!((a.distance([3.0, 3.0]) - (18f64.sqrt() - 2.0)).abs() < 1e-15);
        assert!((a.distance([0.0, -1.0]) - 5f64.sqrt()).abs() < 1e-15);
        let b = Arc { centre: [0.0, 0.0], radius: -2.0, phi: [0.0, PI / 2.0] };
        assert!((b.distance([-1.0, -1.0]) - (2.0 - 2f64.sqrt())).abs() < 1e-15);
    }

    #[test]
    fn ellipse_and_parametric_contour_agree() {
        let e = Ellipse { centre: [0.5, 0.2], a: 2.0, b: 1.0, angle: 0.3 };
        let pc = ParametricContour::new(
            move |s: f64| {
                let u = TAU * s;
                let (x, y) = (2.0 * u.cos(), u.sin());
                [0.5 + x * 0.3f64.cos() - y * 0.3f64.sin(), 0.2 + x * 0.3f64.sin() + y * 0.3f64.cos()]
            },
            256,
        )
        .unwrap();
        for k in 0..13 {
            let phi = 0.37 * k as f64;
            assert!((e.support(phi) - pc.support(phi)).abs() < 1e-12);
            assert!((e.derivative(phi) - pc.derivative(phi)).abs() < 1e-6);
            let h = 1e-4;
            let fd = (e.derivative(phi + h) - e.derivative(phi - h)) / (2.0 * h) + e.support(phi);
            assert!((e.curvature_radius(phi) - fd).abs() < 1e-6);
        }
    }
}
