//! Cone splines: developable surfaces between two parallel planes made of circular
//! cones (paper §4.5, eqs. 15–19, Theorem 8, Corollary 9; MATH.md §6(b)).
//!
//! Between `z = 0` and `z = H` (the paper takes `H = 1`) a developable surface is
//! determined by its two contours `c₀`, `c₁`: the tangent plane with horizontal normal
//! direction `n(φ)` meets the planes in the support lines of the contours, at offsets
//! `f₀(φ)`, `f₁(φ)`. Two such surfaces differ, for each `φ`, by `h₀ = f₀ − g₀`,
//! `h₁ = f₁ − g₁` (figure 8), measured by
//! - (15) `q(h₀, h₁) = h₀² + h₁²`, or
//! - (16) `q(h₀, h₁) = ∫₀¹ ((1 − z)h₀ + z h₁)² dz = (h₀² + h₀h₁ + h₁²)/3`,
//!
//! and (17) `d_ν(Φ, Ψ) = ∫ q(f₀ − g₀, f₁ − g₁) dν(φ)` with `ν = dφ` on `[0, 2π)`.
//! By Theorem 8 / Corollary 9 the best pair `(g₀, g₁) ∈ V_j × V_j` is the pair of
//! separate L2 projections, for either form ([`joint_projection`] solves the coupled
//! problem to check this).
//!
//! On piece `i` each `gₖ = aₖ + bₖ cos φ + cₖ sin φ` is the support function of the
//! circle with centre `Cₖ = (bₖ, cₖ)` and radius `rₖ = aₖ`. The surface piece is
//! `X(s, φ) = (1 − s) P₀(φ) + s P₁(φ)`, `Pₖ(φ) = (Cₖ + rₖ n(φ), kH)`, the cone with
//! apex at `s* = r₀/(r₀ − r₁)` (a cylinder where `r₀ = r₁`); its section at height
//! `sH` is the circle with centre `(1 − s)C₀ + sC₁` and radius `(1 − s)r₀ + s r₁`.
//! Neighbouring pieces share the ruling and the tangent plane at the breakpoint
//! (`g` is C¹), so the chain is G1.
//!
//! Each cone is exported exactly as a rational degree-(1, 2) patch
//! ([`RationalRuledPatch`]) and developed ([`ConeSpline::develop`]): along the
//! directrix (the contour arc with the larger radius) the flat curve has the arc
//! length and the geodesic curvature of the arc, and the rulings keep their lengths
//! and their angles to it (MATH.md §7). For the oblique circular cones here that
//! involves elliptic integrals; they are evaluated with Chebyshev interpolants to
//! rounding, so flat and spatial areas agree to about 1e-12.
use super::cheb::{self, Cheb};
use super::trig::{quadrature, Arc, ConvexPolygon, SupportFunction, TrigSpline, TrigSplineSpace};
use crate::bspline::{gauss_legendre, SplineSpace};
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::mesh::LengthUnit;
use crate::pattern::{FlatPattern, FlatPiece};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The quadratic form on the contour-line offsets `(h₀, h₁)` (eqs. 15, 16).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum DeviationForm {
    /// (15) `q = h₀² + h₁²`
    SumOfSquares,
    /// (16) `q = ∫₀¹ h(z)² dz = (h₀² + h₀h₁ + h₁²)/3`, `h(z) = (1 − z)h₀ + z h₁`
    Integrated,
}

impl DeviationForm {
    /// Coordinate matrix `(a_ij)` of the form: `q(h) = hᵀ A h`.
    pub fn matrix(self) -> [[f64; 2]; 2] {
        match self {
            DeviationForm::SumOfSquares => [[1.0, 0.0], [0.0, 1.0]],
            DeviationForm::Integrated => [[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]],
        }
    }
    /// `q(h₀, h₁)`.
    pub fn q(self, h0: f64, h1: f64) -> f64 {
        self.polar([h0, h1], [h0, h1])
    }
    /// Polar form (18): `π(u, v) = ½(q(u + v) − q(u) − q(v)) = uᵀ A v`.
    pub fn polar(self, u: [f64; 2], v: [f64; 2]) -> f64 {
        let a = self.matrix();
        (0..2).map(|i| (0..2).map(|j| u[i] * a[i][j] * v[j]).sum::<f64>()).sum()
    }
}

/// A rigid frame: local coordinates (contours in `z = 0` and `z = H`) to world.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Frame {
    /// world position of the local origin
    pub origin: [f64; 3],
    /// world directions of the local x, y, z axes (orthonormal, right-handed)
    pub axes: [[f64; 3]; 3],
}

impl Default for Frame {
    fn default() -> Self {
        Self::identity()
    }
}

impl Frame {
    /// Local = world.
    pub fn identity() -> Self {
        Self { origin: [0.0; 3], axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] }
    }
    /// A local point in world coordinates.
    pub fn to_world(&self, p: &[f64; 3]) -> [f64; 3] {
        let v = self.vector_to_world(p);
        [self.origin[0] + v[0], self.origin[1] + v[1], self.origin[2] + v[2]]
    }
    /// A local direction in world coordinates.
    pub fn vector_to_world(&self, v: &[f64; 3]) -> [f64; 3] {
        let a = &self.axes;
        [0, 1, 2].map(|k| a[0][k] * v[0] + a[1][k] * v[1] + a[2][k] * v[2])
    }
    /// A world point in local coordinates.
    pub fn to_local(&self, p: &[f64; 3]) -> [f64; 3] {
        let d = sub3(p, self.origin);
        [dot3(d, self.axes[0]), dot3(d, self.axes[1]), dot3(d, self.axes[2])]
    }

    /// The frame chosen from two closed loops lying in parallel planes: z along the
    /// mean (Newell) normal, oriented from loop 0 to loop 1, origin at the centroid of
    /// loop 0. Returns the frame, both loops in local xy coordinates and the height `H`.
    ///
    /// # Errors
    /// [`Error::NonFinite`]; [`Error::Geometry`] for loops with fewer than 3 points or
    /// no area, loops not planar or not parallel within 1e-6 of their size, or loops
    /// in one plane.
    pub fn from_loops(loop0: &[[f64; 3]], loop1: &[[f64; 3]]) -> Result<LoopFrame> {
        for l in [loop0, loop1] {
            if l.len() < 3 {
                return Err(Error::Geometry(format!("a contour loop needs at least 3 points, got {}", l.len())));
            }
            if l.iter().flatten().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite("contour loop".into()));
            }
        }
        let centroid = |l: &[[f64; 3]]| {
            let mut c = [0.0; 3];
            for p in l {
                for k in 0..3 {
                    c[k] += p[k] / l.len() as f64;
                }
            }
            c
        };
        let (n0, n1) = (crate::geom::newell_sum(loop0), crate::geom::newell_sum(loop1));
        let s = if dot3(n0, n1) < 0.0 { -1.0 } else { 1.0 };
        let mut e = [n0[0] + s * n1[0], n0[1] + s * n1[1], n0[2] + s * n1[2]];
        let le = norm3(e);
        if le == 0.0 {
            return Err(Error::Geometry("contour loops enclose no area".into()));
        }
        e = e.map(|v| v / le);
        let (c0, c1) = (centroid(loop0), centroid(loop1));
        let mut height = dot3(sub3(c1, c0), e);
        if height < 0.0 {
            e = e.map(|v| -v);
            height = -height;
        }
        let size = loop0.iter().chain(loop1).map(|p| norm3(sub3(p, c0))).fold(0.0, f64::max).max(1e-300);
        if height <= 1e-9 * size {
            return Err(Error::Geometry("the contour loops lie in one plane".into()));
        }
        for (i, (l, c)) in [(loop0, c0), (loop1, c1)].into_iter().enumerate() {
            let off = l.iter().map(|p| dot3(sub3(p, c), e).abs()).fold(0.0, f64::max);
            if off > 1e-6 * size {
                return Err(Error::Geometry(format!("contour loop {i} is not planar or not parallel to the other (off its plane by {off:.3e})")));
            }
        }
        // x axis: the world axis least aligned with e, made orthogonal
        let k = (0..3).min_by(|&a, &b| e[a].abs().total_cmp(&e[b].abs())).unwrap_or(0);
        let mut x = [0.0; 3];
        x[k] = 1.0;
        let d = dot3(x, e);
        x = [x[0] - d * e[0], x[1] - d * e[1], x[2] - d * e[2]];
        let lx = norm3(x);
        x = x.map(|v| v / lx);
        let y = cross3(e, x);
        let frame = Frame { origin: c0, axes: [x, y, e] };
        let flat = |l: &[[f64; 3]]| -> Vec<[f64; 2]> {
            l.iter()
                .map(|p| {
                    let q = frame.to_local(p);
                    [q[0], q[1]]
                })
                .collect()
        };
        Ok(LoopFrame { frame, contour0: flat(loop0), contour1: flat(loop1), height })
    }
}

/// Two loops in parallel planes expressed in a frame chosen from them ([`Frame::from_loops`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LoopFrame {
    /// local-to-world frame (local z from loop 0 to loop 1)
    pub frame: Frame,
    /// loop 0 in local xy coordinates (on z = 0)
    pub contour0: Vec<[f64; 2]>,
    /// loop 1 in local xy coordinates (on z = height)
    pub contour1: Vec<[f64; 2]>,
    /// distance between the planes
    pub height: f64,
}

/// What a cone-spline piece is.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum ConeKind {
    /// a cone with this apex (local coordinates)
    Cone {
        /// the apex `((1 − s*)C₀ + s*C₁, s*H)`, `s* = r₀/(r₀ − r₁)`
        apex: [f64; 3],
    },
    /// a cylinder (`r₀ = r₁`) with this unit ruling direction
    Cylinder {
        /// unit direction `(C₁ − C₀, H)/|·|`
        direction: [f64; 3],
    },
    /// both radii zero: the piece is a single ruling (zero area)
    Degenerate,
}

/// One piece of a cone spline: the cone spanned by two circular arcs with the same
/// normal range, on `z = 0` and `z = H` (local frame).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConePiece {
    /// index of the piece
    pub index: usize,
    /// normal-angle range `[φᵢ, φᵢ₊₁]`
    pub phi: [f64; 2],
    /// centre of the circle on `z = 0`
    pub centre0: [f64; 2],
    /// signed radius on `z = 0` (negative: concave stretch)
    pub radius0: f64,
    /// centre of the circle on `z = H`
    pub centre1: [f64; 2],
    /// signed radius on `z = H`
    pub radius1: f64,
    /// height `H`
    pub height: f64,
    /// cone, cylinder or degenerate
    pub kind: ConeKind,
    /// unit axis direction, from `(C₀, 0)` to `(C₁, H)` (the line of section centres)
    pub axis: [f64; 3],
    /// the apex lies strictly between the planes (radii of opposite sign): the piece
    /// pinches through it and is not a usable sheet
    pub apex_in_slab: bool,
}

impl ConePiece {
    fn from_arcs(index: usize, a0: &Arc, a1: &Arc, height: f64) -> Self {
        let (r0, r1) = (a0.radius, a1.radius);
        let (c0, c1) = (a0.centre, a1.centre);
        let ax = [c1[0] - c0[0], c1[1] - c0[1], height];
        let la = norm3(ax);
        let axis = ax.map(|v| v / la);
        let scale = [r0.abs(), r1.abs(), c0[0].abs(), c0[1].abs(), c1[0].abs(), c1[1].abs(), height].into_iter().fold(0.0, f64::max);
        let kind = if r0 == 0.0 && r1 == 0.0 {
            ConeKind::Degenerate
        } else if (r0 - r1).abs() <= 1e-12 * scale {
            ConeKind::Cylinder { direction: axis }
        } else {
            let s = r0 / (r0 - r1);
            ConeKind::Cone { apex: [(1.0 - s) * c0[0] + s * c1[0], (1.0 - s) * c0[1] + s * c1[1], s * height] }
        };
        Self { index, phi: a0.phi, centre0: c0, radius0: r0, centre1: c1, radius1: r1, height, kind, axis, apex_in_slab: r0 * r1 < 0.0 }
    }

    /// `Pₖ(φ)` on the plane `z = kH`, `k ∈ {0, 1}`.
    pub fn contour_point(&self, k: usize, phi: f64) -> [f64; 3] {
        let (c, r, z) = if k == 0 { (self.centre0, self.radius0, 0.0) } else { (self.centre1, self.radius1, self.height) };
        [c[0] + r * phi.cos(), c[1] + r * phi.sin(), z]
    }
    /// `X(s, φ) = (1 − s)P₀(φ) + sP₁(φ)`.
    pub fn point(&self, s: f64, phi: f64) -> [f64; 3] {
        let (a, b) = (self.contour_point(0, phi), self.contour_point(1, phi));
        [0, 1, 2].map(|k| (1.0 - s) * a[k] + s * b[k])
    }
    /// The horizontal section at `z = sH`: centre `(1 − s)C₀ + sC₁`, radius `(1 − s)r₀ + s r₁`.
    pub fn section(&self, s: f64) -> ([f64; 3], f64) {
        let c = [(1.0 - s) * self.centre0[0] + s * self.centre1[0], (1.0 - s) * self.centre0[1] + s * self.centre1[1], s * self.height];
        (c, (1.0 - s) * self.radius0 + s * self.radius1)
    }
    /// Area of the piece, `∫∫ |X_s × X_φ| ds dφ = ∫ |D × (n', 0)| dφ · ∫₀¹ |(1 − s)r₀ + s r₁| ds`
    /// (`D = P₁ − P₀`), by Gauss–Legendre.
    pub fn area(&self) -> f64 {
        let (r0, r1) = (self.radius0, self.radius1);
        let radial = if r0 * r1 >= 0.0 { 0.5 * (r0.abs() + r1.abs()) } else { 0.5 * (r0 * r0 + r1 * r1) / (r0 - r1).abs() };
        let (xg, wg) = gauss_legendre(24);
        let parts = 8;
        let mut s = 0.0;
        for p in 0..parts {
            let a = self.phi[0] + (self.phi[1] - self.phi[0]) * p as f64 / parts as f64;
            let b = self.phi[0] + (self.phi[1] - self.phi[0]) * (p + 1) as f64 / parts as f64;
            for (x, w) in xg.iter().zip(&wg) {
                let phi = 0.5 * (a + b) + 0.5 * (b - a) * x;
                let d = sub3(self.contour_point(1, phi), self.contour_point(0, phi));
                let np = [-phi.sin(), phi.cos(), 0.0];
                s += w * 0.5 * (b - a) * norm3(cross3(d, np));
            }
        }
        s * radial
    }

    /// The exact rational degree-(1, 2) patch: both arcs as rational quadratic arcs of
    /// at most 90° (weights `1, cos(Δ/2), 1`, middle pole `C + r n(mid)/cos(Δ/2)`), knots
    /// at the sub-arc angles (double interior knots), `s` from `z = 0` to `z = H`. Equal
    /// weights in both rows make `t ↦ (S(0, t), S(1, t))` pair points of equal normal,
    /// so the patch's s-lines are the rulings.
    pub fn rational_patch(&self) -> RationalRuledPatch {
        let mut p = RationalRuledPatch { degree: 2, knots: Vec::new(), weights: Vec::new(), poles_a: Vec::new(), poles_b: Vec::new() };
        append_arcs(&mut p, self, true);
        p
    }
}

fn append_arcs(p: &mut RationalRuledPatch, cone: &ConePiece, first: bool) {
    let (a, b) = (cone.phi[0], cone.phi[1]);
    let m = (((b - a) / FRAC_PI_2) - 1e-9).ceil().max(1.0) as usize;
    if first {
        p.knots.extend([a, a, a]);
        p.weights.push(1.0);
        p.poles_a.push(cone.contour_point(0, a));
        p.poles_b.push(cone.contour_point(1, a));
    } else {
        // close the previous piece's end knot to a double knot
        p.knots.pop();
    }
    for k in 0..m {
        let lo = a + (b - a) * k as f64 / m as f64;
        let hi = a + (b - a) * (k + 1) as f64 / m as f64;
        let half = 0.5 * (hi - lo);
        let mid = 0.5 * (lo + hi);
        let w = half.cos();
        let mid_pole = |k: usize| {
            let (c, r, z) = if k == 0 { (cone.centre0, cone.radius0, 0.0) } else { (cone.centre1, cone.radius1, cone.height) };
            [c[0] + r * mid.cos() / w, c[1] + r * mid.sin() / w, z]
        };
        p.weights.extend([w, 1.0]);
        p.poles_a.extend([mid_pole(0), cone.contour_point(0, hi)]);
        p.poles_b.extend([mid_pole(1), cone.contour_point(1, hi)]);
        if k + 1 < m {
            p.knots.extend([hi, hi]);
        } else {
            p.knots.extend([hi, hi, hi]);
        }
    }
}

/// An exact rational ruled patch of degree (1, `degree`): in `s` linear from the
/// rational curve `(poles_a, weights)` to `(poles_b, weights)`; in `t` a NURBS curve
/// with the clamped knot vector `knots`. For cone-spline pieces `degree = 2`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RationalRuledPatch {
    /// degree in t (2 for circular arcs)
    pub degree: usize,
    /// full clamped knot vector in t
    pub knots: Vec<f64>,
    /// weights, shared by both rows
    pub weights: Vec<f64>,
    /// poles of the curve at s = 0 (on z = 0 in the local frame)
    pub poles_a: Vec<[f64; 3]>,
    /// poles of the curve at s = 1
    pub poles_b: Vec<[f64; 3]>,
}

impl RationalRuledPatch {
    fn space(&self) -> Result<SplineSpace> {
        let sp = SplineSpace::try_new(self.degree, self.knots.clone())?;
        if sp.dim() != self.weights.len() || sp.dim() != self.poles_a.len() || sp.dim() != self.poles_b.len() {
            return Err(Error::DimensionMismatch { what: "rational patch poles", expected: sp.dim(), got: self.weights.len() });
        }
        Ok(sp)
    }
    /// Parameter domain in t.
    pub fn t_domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.knots.len() - self.degree - 1])
    }
    fn rows_with(&self, sp: &SplineSpace, t: f64) -> [[f64; 3]; 4] {
        let (first, b) = sp.basis_ders(t, 1);
        let (mut w, mut dw) = (0.0, 0.0);
        let (mut a, mut da, mut c, mut dc) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for j in 0..b[0].len() {
            let i = first + j;
            let (n, dn) = (b[0][j] * self.weights[i], b[1][j] * self.weights[i]);
            w += n;
            dw += dn;
            for k in 0..3 {
                a[k] += n * self.poles_a[i][k];
                da[k] += dn * self.poles_a[i][k];
                c[k] += n * self.poles_b[i][k];
                dc[k] += dn * self.poles_b[i][k];
            }
        }
        let ca = a.map(|v| v / w);
        let cb = c.map(|v| v / w);
        let dca = [0, 1, 2].map(|k| (da[k] - ca[k] * dw) / w);
        let dcb = [0, 1, 2].map(|k| (dc[k] - cb[k] * dw) / w);
        [ca, cb, dca, dcb]
    }
    /// `(S, S_s, S_t)` at `(s, t)`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] / [`Error::DimensionMismatch`] for inconsistent data.
    pub fn derivatives(&self, s: f64, t: f64) -> Result<[[f64; 3]; 3]> {
        let sp = self.space()?;
        Ok(self.derivatives_with(&sp, s, t))
    }
    fn derivatives_with(&self, sp: &SplineSpace, s: f64, t: f64) -> [[f64; 3]; 3] {
        let [ca, cb, dca, dcb] = self.rows_with(sp, t);
        let p = [0, 1, 2].map(|k| (1.0 - s) * ca[k] + s * cb[k]);
        let ps = [0, 1, 2].map(|k| cb[k] - ca[k]);
        let pt = [0, 1, 2].map(|k| (1.0 - s) * dca[k] + s * dcb[k]);
        [p, ps, pt]
    }
    /// `S(s, t)`.
    ///
    /// # Errors
    /// As [`RationalRuledPatch::derivatives`].
    pub fn eval(&self, s: f64, t: f64) -> Result<[f64; 3]> {
        Ok(self.derivatives(s, t)?[0])
    }
    /// Surface area `∫∫ |S_s × S_t| ds dt` (Gauss–Legendre, 8 parts of 24 nodes per span in
    /// t, 8 nodes in s).
    ///
    /// # Errors
    /// As [`RationalRuledPatch::derivatives`].
    pub fn area(&self) -> Result<f64> {
        let sp = self.space()?;
        let (xt, wt) = gauss_legendre(24);
        let (xs, ws) = gauss_legendre(8);
        let kn = sp.knots().to_vec();
        let mut total = 0.0;
        for i in sp.spans() {
            for part in 0..8 {
                let a = kn[i] + (kn[i + 1] - kn[i]) * part as f64 / 8.0;
                let b = kn[i] + (kn[i + 1] - kn[i]) * (part + 1) as f64 / 8.0;
                for (x, w) in xt.iter().zip(&wt) {
                    let t = 0.5 * (a + b) + 0.5 * (b - a) * x;
                    for (y, v) in xs.iter().zip(&ws) {
                        let s = 0.5 + 0.5 * y;
                        let [_, ss, st] = self.derivatives_with(&sp, s, t);
                        total += w * 0.5 * (b - a) * v * 0.5 * norm3(cross3(ss, st));
                    }
                }
            }
        }
        Ok(total)
    }
    /// The patch moved by a frame (poles mapped to world; weights and knots unchanged).
    pub fn transformed(&self, frame: &Frame) -> Self {
        Self {
            degree: self.degree,
            knots: self.knots.clone(),
            weights: self.weights.clone(),
            poles_a: self.poles_a.iter().map(|p| frame.to_world(p)).collect(),
            poles_b: self.poles_b.iter().map(|p| frame.to_world(p)).collect(),
        }
    }
}

/// Deviations of one level of approximation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LevelReport {
    /// level `j`
    pub level: usize,
    /// number of pieces `2^j`
    pub pieces: usize,
    /// sampled Hausdorff distance between the original and approximated contour on `z = 0`
    pub deviation_bottom: f64,
    /// the same on `z = H`
    pub deviation_top: f64,
    /// `max |f₀ − g₀|` (the offset `h₀` of figure 8), sampled
    pub support_deviation_bottom: f64,
    /// `max |f₁ − g₁|`
    pub support_deviation_top: f64,
    /// the distance (17) with the chosen form
    pub distance17: f64,
}

/// A cone spline: two arc splines on the same breakpoints and the G1 chain of cones
/// they span (module docs). Coordinates are local (contours on `z = 0` and
/// `z = height`); [`Frame`] maps them to the world.
#[derive(Clone, Debug)]
pub struct ConeSpline {
    /// level `j` (`2^j` pieces)
    pub level: usize,
    /// distance between the planes `H`
    pub height: f64,
    /// the deviation form used for (17)
    pub form: DeviationForm,
    /// local-to-world frame
    pub frame: Frame,
    /// support function of the contour on `z = 0`, in `V_j`
    pub bottom: TrigSpline,
    /// support function of the contour on `z = H`, in `V_j`
    pub top: TrigSpline,
    /// the cones, one per piece
    pub cones: Vec<ConePiece>,
    /// deviations of the levels `2 … j` (empty when built from given splines)
    pub levels: Vec<LevelReport>,
}

/// How developed cones are laid out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlatLayout {
    /// one flat piece per cone, placed left to right with this gap
    SideBySide {
        /// gap between pieces (model units)
        gap: f64,
    },
    /// all cones joined along their shared rulings into one piece, cut along the
    /// ruling at `φ = 0`; the inner rulings are bend lines
    Chained,
}

/// Options of [`ConeSpline::develop`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DevelopOptions {
    /// layout of the pieces
    pub layout: FlatLayout,
    /// outline points per cone and contour curve
    pub segments_per_cone: usize,
}

impl Default for DevelopOptions {
    fn default() -> Self {
        Self { layout: FlatLayout::Chained, segments_per_cone: 32 }
    }
}

/// One developed cone in its final placement.
#[derive(Clone, Debug)]
pub struct DevelopedCone {
    /// index of the cone
    pub index: usize,
    /// flat image of the arc on `z = 0`, `segments + 1` points in increasing `φ`
    pub bottom: Vec<[f64; 2]>,
    /// flat image of the arc on `z = H`
    pub top: Vec<[f64; 2]>,
    /// area of the exact flat region, by Green's theorem on the developed boundary
    /// (Chebyshev interpolants, to rounding)
    pub flat_area: f64,
    /// area of the spatial piece, from its rational patch ([`RationalRuledPatch::area`])
    pub surface_area: f64,
}

/// The development of a cone spline.
#[derive(Clone, Debug)]
pub struct Development {
    /// flat pieces (outline polygons through points of the exact flat boundary)
    pub pieces: Vec<FlatPiece>,
    /// the cones
    pub cones: Vec<DevelopedCone>,
    /// total exact flat area
    pub flat_area: f64,
    /// total spatial area
    pub surface_area: f64,
}

impl Development {
    /// As a flat pattern in `unit`.
    pub fn pattern(&self, unit: LengthUnit) -> FlatPattern {
        FlatPattern { pieces: self.pieces.clone(), unit }
    }
}

/// Solves the coupled problem: minimise (17) over `(g₀, g₁) ∈ V_j × V_j` with the form's
/// coordinate matrix `A`, i.e. `(A ⊗ G) x = (A ⊗ I) m` (G the Gram matrix, m the moments
/// of `f₀, f₁`). Corollary 9 says the result equals the separate projections; this is
/// the check.
///
/// # Errors
/// [`Error::Singular`] (not expected), [`Error::NonFinite`].
pub fn joint_projection(space: &TrigSplineSpace, f0: &dyn SupportFunction, f1: &dyn SupportFunction, form: DeviationForm) -> Result<(TrigSpline, TrigSpline)> {
    let n = space.dim();
    let g = space.gram();
    let a = form.matrix();
    let (m0, m1) = (space.moments(f0), space.moments(f1));
    let mut k = DMatrix::zeros(2 * n, 2 * n);
    let mut rhs = DVector::zeros(2 * n);
    for bi in 0..2 {
        for bj in 0..2 {
            for i in 0..n {
                for j in 0..n {
                    k[(bi * n + i, bj * n + j)] = a[bi][bj] * g[(i, j)];
                }
            }
        }
        for i in 0..n {
            rhs[bi * n + i] = a[bi][0] * m0[i] + a[bi][1] * m1[i];
        }
    }
    if rhs.iter().any(|v: &f64| !v.is_finite()) {
        return Err(Error::NonFinite("support function values".into()));
    }
    let x = k.cholesky().ok_or_else(|| Error::Singular("joint cone-spline system".into()))?.solve(&rhs);
    let v: Vec<f64> = x.iter().copied().collect();
    Ok((space.spline(&v[..n])?, space.spline(&v[n..])?))
}

/// The distance (17) `∫₀^{2π} q(f₀ − g₀, f₁ − g₁) dφ` (quadrature split at the
/// breakpoints of all four functions).
pub fn distance17(f0: &dyn SupportFunction, f1: &dyn SupportFunction, g0: &dyn SupportFunction, g1: &dyn SupportFunction, form: DeviationForm) -> f64 {
    let mut br = f0.breakpoints();
    br.extend(f1.breakpoints());
    br.extend(g0.breakpoints());
    br.extend(g1.breakpoints());
    br.sort_by(f64::total_cmp);
    br.dedup();
    quadrature(4, &br).into_iter().map(|(_, phi, w)| w * form.q(f0.support(phi) - g0.support(phi), f1.support(phi) - g1.support(phi))).sum()
}

/// Sampled Hausdorff distance between the contour of `original` and the arc spline of
/// `approx`: points of each (32 per arc; at least 1024 on the original) to the other.
pub fn contour_deviation(original: &dyn SupportFunction, approx: &TrigSpline) -> f64 {
    let n = approx.len();
    let per = 32;
    let mut d = 0.0f64;
    for i in 0..n {
        let arc = approx.arc(i);
        for k in 0..=per {
            let phi = arc.phi[0] + (arc.phi[1] - arc.phi[0]) * k as f64 / per as f64;
            d = d.max(original.distance_to_contour(arc.point(phi)));
        }
    }
    for p in original.contour_samples((8 * n).max(1024)) {
        d = d.max(approx.distance_to_contour(p));
    }
    d
}

fn support_deviation(f: &dyn SupportFunction, g: &TrigSpline) -> f64 {
    let m = 64 * g.len();
    (0..m).map(|i| TAU * (i as f64 + 0.5) / m as f64).map(|phi| (f.support(phi) - g.eval(phi)).abs()).fold(0.0, f64::max)
}

/// Approximates the developable surface between two convex contours, `contour0` on
/// `z = 0` and `contour1` on `z = 1` (closed polylines), by a cone spline of level
/// `level` (`2^level` cones): each support function is projected onto `V_level`
/// (Corollary 9). Deviations are reported for every level `2 … level`.
///
/// # Errors
/// [`Error::Geometry`] for non-convex or degenerate contours, [`Error::InvalidSpace`]
/// for a level outside `[2, MAX_TRIG_LEVEL]`.
pub fn cone_spline_approximation(contour0: &[[f64; 2]], contour1: &[[f64; 2]], level: usize, form: DeviationForm) -> Result<ConeSpline> {
    let f0 = ConvexPolygon::new(contour0)?;
    let f1 = ConvexPolygon::new(contour1)?;
    ConeSpline::approximate(&f0, &f1, 1.0, level, form)
}

/// As [`cone_spline_approximation`] for two closed loops in parallel planes in space;
/// the frame is chosen from the data ([`Frame::from_loops`]) and kept in the result.
///
/// # Errors
/// As [`Frame::from_loops`] and [`cone_spline_approximation`].
pub fn cone_spline_between_loops(loop0: &[[f64; 3]], loop1: &[[f64; 3]], level: usize, form: DeviationForm) -> Result<ConeSpline> {
    let lf = Frame::from_loops(loop0, loop1)?;
    let f0 = ConvexPolygon::new(&lf.contour0)?;
    let f1 = ConvexPolygon::new(&lf.contour1)?;
    let mut cs = ConeSpline::approximate(&f0, &f1, lf.height, level, form)?;
    cs.frame = lf.frame;
    Ok(cs)
}

impl ConeSpline {
    /// Projects the support functions `f0` (contour on `z = 0`) and `f1` (on
    /// `z = height`) onto `V_j` for `j = 2 … level`, reports each level's deviations and
    /// returns the cone spline of `level`.
    ///
    /// # Errors
    /// [`Error::InvalidSpace`] for a bad level, [`Error::Geometry`] for a bad height,
    /// [`Error::NonFinite`] if a support function returns NaN.
    pub fn approximate(f0: &dyn SupportFunction, f1: &dyn SupportFunction, height: f64, level: usize, form: DeviationForm) -> Result<Self> {
        TrigSplineSpace::new(level)?;
        let mut levels = Vec::new();
        let mut last = None;
        for l in 2..=level {
            let sp = TrigSplineSpace::new(l)?;
            let g0 = sp.project(f0)?;
            let g1 = sp.project(f1)?;
            levels.push(LevelReport {
                level: l,
                pieces: sp.dim(),
                deviation_bottom: contour_deviation(f0, &g0),
                deviation_top: contour_deviation(f1, &g1),
                support_deviation_bottom: support_deviation(f0, &g0),
                support_deviation_top: support_deviation(f1, &g1),
                distance17: distance17(f0, f1, &g0, &g1, form),
            });
            last = Some((g0, g1));
        }
        let (g0, g1) = last.ok_or_else(|| Error::InvalidSpace("no level".into()))?;
        let mut cs = Self::from_splines(g0, g1, height, form)?;
        cs.level = level;
        cs.levels = levels;
        Ok(cs)
    }

    /// The cone spline of two given arc splines on the same breakpoints.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for different piece counts, [`Error::Geometry`] for a
    /// non-positive or non-finite height.
    pub fn from_splines(bottom: TrigSpline, top: TrigSpline, height: f64, form: DeviationForm) -> Result<Self> {
        if bottom.len() != top.len() {
            return Err(Error::DimensionMismatch { what: "top arc spline pieces", expected: bottom.len(), got: top.len() });
        }
        if !(height.is_finite() && height > 0.0) {
            return Err(Error::Geometry(format!("height {height} between the planes must be positive")));
        }
        let cones = (0..bottom.len()).map(|i| ConePiece::from_arcs(i, &bottom.arc(i), &top.arc(i), height)).collect();
        let n = bottom.len();
        let level = if n.is_power_of_two() { n.trailing_zeros() as usize } else { 0 };
        Ok(Self { level, height, form, frame: Frame::identity(), bottom, top, cones, levels: Vec::new() })
    }

    /// Number of pieces that are cones (not cylinders, not degenerate).
    pub fn cone_count(&self) -> usize {
        self.cones.iter().filter(|c| matches!(c.kind, ConeKind::Cone { .. })).count()
    }

    /// The exact rational patch of every cone, in world coordinates.
    pub fn patches(&self) -> Vec<RationalRuledPatch> {
        self.cones.iter().map(|c| c.rational_patch().transformed(&self.frame)).collect()
    }

    /// The whole closed chain as one rational patch (double knots at the breakpoints,
    /// G1 there), in world coordinates.
    pub fn chain_patch(&self) -> RationalRuledPatch {
        let mut p = RationalRuledPatch { degree: 2, knots: Vec::new(), weights: Vec::new(), poles_a: Vec::new(), poles_b: Vec::new() };
        for (i, c) in self.cones.iter().enumerate() {
            append_arcs(&mut p, c, i == 0);
        }
        p.transformed(&self.frame)
    }

    /// Surface area (sum over the cones, [`ConePiece::area`]).
    pub fn area(&self) -> f64 {
        self.cones.iter().map(ConePiece::area).sum()
    }

    /// Report data: counts and per-level deviations.
    pub fn report(&self) -> serde_json::Value {
        let cyl = self.cones.iter().filter(|c| matches!(c.kind, ConeKind::Cylinder { .. })).count();
        let deg = self.cones.iter().filter(|c| matches!(c.kind, ConeKind::Degenerate)).count();
        serde_json::json!({
            "level": self.level,
            "pieces": self.cones.len(),
            "cones": self.cone_count(),
            "cylinders": cyl,
            "degenerate": deg,
            "apex_in_slab": self.cones.iter().filter(|c| c.apex_in_slab).count(),
            "convex_bottom": self.bottom.is_convex(),
            "convex_top": self.top.is_convex(),
            "height": self.height,
            "form": self.form,
            "area": self.area(),
            "levels": self.levels,
            "frame": self.frame,
        })
    }

    /// Develops every cone exactly (module docs) and lays the pieces out.
    ///
    /// # Errors
    /// [`Error::Geometry`] if a cone has its apex between the planes (the sheet would
    /// pinch) or `segments_per_cone` is zero.
    pub fn develop(&self, opts: &DevelopOptions) -> Result<Development> {
        if opts.segments_per_cone == 0 {
            return Err(Error::Geometry("segments_per_cone must be positive".into()));
        }
        let mut flats = Vec::new();
        for c in &self.cones {
            if c.apex_in_slab {
                return Err(Error::Geometry(format!(
                    "cone {} has its apex between the planes (radii {:.6e} and {:.6e}); the approximation pinches there",
                    c.index, c.radius0, c.radius1
                )));
            }
            if let Some(f) = ConeFlat::new(c)? {
                let surface_area = c.rational_patch().area()?;
                flats.push((c.index, f, surface_area));
            }
        }
        let m = opts.segments_per_cone;
        let mut cones = Vec::new();
        let mut pieces = Vec::new();
        match opts.layout {
            FlatLayout::SideBySide { gap } => {
                let mut cursor = 0.0;
                for (idx, f, sa) in &flats {
                    let (bot, top) = f.sample(m, &Rigid::identity());
                    let (xmin, xmax, ymin) =
                        bot.iter().chain(&top).fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY), |b, p| (b.0.min(p[0]), b.1.max(p[0]), b.2.min(p[1])));
                    let shift = Rigid { c: 1.0, s: 0.0, t: [cursor - xmin, -ymin] };
                    let bot: Vec<[f64; 2]> = bot.iter().map(|p| shift.apply(*p)).collect();
                    let top: Vec<[f64; 2]> = top.iter().map(|p| shift.apply(*p)).collect();
                    cursor += xmax - xmin + gap;
                    pieces.push(outline_piece(&bot, &top, Vec::new(), format!("cone {idx}")));
                    cones.push(DevelopedCone { index: *idx, bottom: bot, top, flat_area: f.area(), surface_area: *sa });
                }
            }
            FlatLayout::Chained => {
                let mut place = Rigid::identity();
                let mut all_bot: Vec<[f64; 2]> = Vec::new();
                let mut all_top: Vec<[f64; 2]> = Vec::new();
                let mut bends = Vec::new();
                for (k, (idx, f, sa)) in flats.iter().enumerate() {
                    if k > 0 {
                        // map this cone's first ruling onto the previous cone's last one
                        let (pb, pt) = (all_bot[all_bot.len() - 1], all_top[all_top.len() - 1]);
                        let (cb, ct) = f.ruling(f.phi0());
                        place = Rigid::matching(cb, ct, pb, pt);
                        bends.push([pb, pt]);
                    }
                    let (bot, top) = f.sample(m, &place);
                    let skip = usize::from(k > 0);
                    all_bot.extend_from_slice(&bot[skip..]);
                    all_top.extend_from_slice(&top[skip..]);
                    cones.push(DevelopedCone { index: *idx, bottom: bot, top, flat_area: f.area(), surface_area: *sa });
                }
                if !all_bot.is_empty() {
                    pieces.push(outline_piece(&all_bot, &all_top, bends, format!("cone spline level {}", self.level)));
                }
            }
        }
        let flat_area = cones.iter().map(|c| c.flat_area).sum();
        let surface_area = cones.iter().map(|c| c.surface_area).sum();
        Ok(Development { pieces, cones, flat_area, surface_area })
    }
}

fn outline_piece(bot: &[[f64; 2]], top: &[[f64; 2]], bend_lines: Vec<[[f64; 2]; 2]>, label: String) -> FlatPiece {
    let mut outline: Vec<[f64; 2]> = bot.to_vec();
    outline.extend(top.iter().rev());
    let signed: f64 = (0..outline.len())
        .map(|i| {
            let (a, b) = (outline[i], outline[(i + 1) % outline.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    if signed < 0.0 {
        outline.reverse();
    }
    FlatPiece { outline, holes: Vec::new(), bend_lines, label, exact_arcs: false, markings: Vec::new() }
}

/// A rotation by angle (cos c, sin s) followed by a translation.
#[derive(Clone, Copy, Debug)]
struct Rigid {
    c: f64,
    s: f64,
    t: [f64; 2],
}

impl Rigid {
    fn identity() -> Self {
        Self { c: 1.0, s: 0.0, t: [0.0, 0.0] }
    }
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [self.c * p[0] - self.s * p[1] + self.t[0], self.s * p[0] + self.c * p[1] + self.t[1]]
    }
    /// The motion taking the segment (a, b) to (a2, b2) (equal lengths).
    fn matching(a: [f64; 2], b: [f64; 2], a2: [f64; 2], b2: [f64; 2]) -> Self {
        let ang = (b2[1] - a2[1]).atan2(b2[0] - a2[0]) - (b[1] - a[1]).atan2(b[0] - a[0]);
        let (s, c) = ang.sin_cos();
        let r = Self { c, s, t: [0.0, 0.0] };
        let ra = r.apply(a);
        Self { c, s, t: [a2[0] - ra[0], a2[1] - ra[1]] }
    }
}

/// Chebyshev pieces of the flat images of both contour arcs of one cone.
struct FlatSub {
    a: f64,
    b: f64,
    x0: Cheb,
    y0: Cheb,
    x1: Cheb,
    y1: Cheb,
}

struct ConeFlat {
    subs: Vec<FlatSub>,
    reflect: bool,
}

/// Intrinsic quantities along the directrix at `φ`: (ψ' = geodesic curvature × speed,
/// speed, angle β from tangent to ruling, ruling length, unit normal N).
fn directrix_geometry(cone: &ConePiece, d: usize, phi: f64) -> (f64, f64, f64, f64, [f64; 3]) {
    let rd = if d == 0 { cone.radius0 } else { cone.radius1 };
    let (c, s) = (phi.cos(), phi.sin());
    let dvec = sub3(cone.contour_point(1, phi), cone.contour_point(0, phi));
    let len = norm3(dvec);
    let e = dvec.map(|v| v / len);
    let sg = rd.signum();
    let t = [-s * sg, c * sg, 0.0];
    let g1 = [-s * rd, c * rd, 0.0];
    let g2 = [-c * rd, -s * rd, 0.0];
    let cr = cross3(t, e);
    let sb = norm3(cr);
    let cb = dot3(t, e);
    let nrm = cr.map(|v| v / sb);
    let psi_dot = dot3(g2, cross3(nrm, g1)) / (rd * rd);
    (psi_dot, rd.abs(), sb.atan2(cb), len, nrm)
}

impl ConeFlat {
    /// `None` for a degenerate piece (zero area).
    fn new(cone: &ConePiece) -> Result<Option<Self>> {
        let (r0, r1) = (cone.radius0, cone.radius1);
        if r0 == 0.0 && r1 == 0.0 {
            return Ok(None);
        }
        let d = if r0.abs() >= r1.abs() { 0 } else { 1 };
        let (pa, pb) = (cone.phi[0], cone.phi[1]);
        // orientation: the surface normal N against the outward normal (n, −(g₁ − g₀)/H)
        let mid = 0.5 * (pa + pb);
        let (_, _, _, _, nrm) = directrix_geometry(cone, d, mid);
        let n = [mid.cos(), mid.sin()];
        let g0 = cone.centre0[0] * n[0] + cone.centre0[1] * n[1] + r0;
        let g1 = cone.centre1[0] * n[0] + cone.centre1[1] * n[1] + r1;
        let outward = [n[0], n[1], -(g1 - g0) / cone.height];
        let reflect = dot3(nrm, outward) < 0.0;
        let parts = ((pb - pa) / (PI / 16.0)).ceil().max(1.0) as usize;
        let mut state = (0.0, [0.0, 0.0]);
        let mut subs = Vec::new();
        for k in 0..parts {
            let a = pa + (pb - pa) * k as f64 / parts as f64;
            let b = pa + (pb - pa) * (k + 1) as f64 / parts as f64;
            state = Self::build(cone, d, a, b, state, 0, &mut subs)?;
        }
        Ok(Some(Self { subs, reflect }))
    }

    /// Develops `[a, b]` from the state (ψ(a), F_d(a)); splits when the interpolants
    /// have not converged. Returns the state at `b`.
    fn build(cone: &ConePiece, d: usize, a: f64, b: f64, state: (f64, [f64; 2]), depth: usize, out: &mut Vec<FlatSub>) -> Result<(f64, [f64; 2])> {
        let nn = 33;
        let t = cheb::nodes(nn, a, b);
        let geo: Vec<_> = t.iter().map(|&phi| directrix_geometry(cone, d, phi)).collect();
        if geo.iter().any(|g| !(g.0.is_finite() && g.2.is_finite() && g.3.is_finite())) {
            return Err(Error::Geometry(format!("cone {} cannot be developed (ruling tangent to its directrix)", cone.index)));
        }
        let psi_dot = Cheb::from_values(&geo.iter().map(|g| g.0).collect::<Vec<_>>(), a, b);
        let beta = Cheb::from_values(&geo.iter().map(|g| g.2).collect::<Vec<_>>(), a, b);
        let len = Cheb::from_values(&geo.iter().map(|g| g.3).collect::<Vec<_>>(), a, b);
        let unconverged = psi_dot.tail() > 1e-13 || beta.tail() > 1e-13 || len.tail() > 1e-13;
        if unconverged && depth < 8 {
            let m = 0.5 * (a + b);
            let st = Self::build(cone, d, a, m, state, depth + 1, out)?;
            return Self::build(cone, d, m, b, st, depth + 1, out);
        }
        let psi = psi_dot.antiderivative();
        let psis: Vec<f64> = t.iter().map(|&x| state.0 + psi.eval(x)).collect();
        let vx = Cheb::from_values(&psis.iter().zip(&geo).map(|(p, g)| g.1 * p.cos()).collect::<Vec<_>>(), a, b).antiderivative();
        let vy = Cheb::from_values(&psis.iter().zip(&geo).map(|(p, g)| g.1 * p.sin()).collect::<Vec<_>>(), a, b).antiderivative();
        let mut cols = [vec![0.0; nn], vec![0.0; nn], vec![0.0; nn], vec![0.0; nn]];
        for k in 0..nn {
            let fd = [state.1[0] + vx.eval(t[k]), state.1[1] + vy.eval(t[k])];
            let ang = psis[k] + geo[k].2;
            let e = [ang.cos(), ang.sin()];
            for (s, (cx, cy)) in [(0.0, (0, 1)), (1.0, (2, 3))] {
                let f = (s - d as f64) * geo[k].3;
                cols[cx][k] = fd[0] + f * e[0];
                cols[cy][k] = fd[1] + f * e[1];
            }
        }
        let [c0, c1, c2, c3] = cols;
        out.push(FlatSub {
            a,
            b,
            x0: Cheb::from_values(&c0, a, b),
            y0: Cheb::from_values(&c1, a, b),
            x1: Cheb::from_values(&c2, a, b),
            y1: Cheb::from_values(&c3, a, b),
        });
        Ok((state.0 + psi.eval(b), [state.1[0] + vx.eval(b), state.1[1] + vy.eval(b)]))
    }

    fn phi0(&self) -> f64 {
        self.subs[0].a
    }

    fn local(&self, phi: f64) -> ([f64; 2], [f64; 2]) {
        let sub = self.subs.iter().find(|s| phi <= s.b).unwrap_or_else(|| &self.subs[self.subs.len() - 1]);
        let sgn = if self.reflect { -1.0 } else { 1.0 };
        ([sub.x0.eval(phi), sgn * sub.y0.eval(phi)], [sub.x1.eval(phi), sgn * sub.y1.eval(phi)])
    }

    /// The flat ruling (bottom point, top point) at `φ`, local placement.
    fn ruling(&self, phi: f64) -> ([f64; 2], [f64; 2]) {
        self.local(phi)
    }

    /// `m + 1` points of each flat contour image, placed by `rigid`.
    fn sample(&self, m: usize, rigid: &Rigid) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let (a, b) = (self.subs[0].a, self.subs[self.subs.len() - 1].b);
        let mut bot = Vec::with_capacity(m + 1);
        let mut top = Vec::with_capacity(m + 1);
        for k in 0..=m {
            let phi = a + (b - a) * k as f64 / m as f64;
            let (p, q) = self.local(phi);
            bot.push(rigid.apply(p));
            top.push(rigid.apply(q));
        }
        (bot, top)
    }

    /// Exact flat area by Green's theorem: both curves plus the two end rulings.
    fn area(&self) -> f64 {
        let (xg, wg) = gauss_legendre(48);
        let mut green = 0.0;
        for sub in &self.subs {
            let (dx0, dy0, dx1, dy1) = (sub.x0.derivative(), sub.y0.derivative(), sub.x1.derivative(), sub.y1.derivative());
            for (x, w) in xg.iter().zip(&wg) {
                let phi = 0.5 * (sub.a + sub.b) + 0.5 * (sub.b - sub.a) * x;
                let wt = w * 0.5 * (sub.b - sub.a);
                let bottom = sub.x0.eval(phi) * dy0.eval(phi) - sub.y0.eval(phi) * dx0.eval(phi);
                let top = sub.x1.eval(phi) * dy1.eval(phi) - sub.y1.eval(phi) * dx1.eval(phi);
                green += 0.5 * wt * (bottom - top);
            }
        }
        let first = &self.subs[0];
        let last = &self.subs[self.subs.len() - 1];
        let cross = |p: [f64; 2], q: [f64; 2]| 0.5 * (p[0] * q[1] - p[1] * q[0]);
        let (pa0, pa1) = ([first.x0.eval(first.a), first.y0.eval(first.a)], [first.x1.eval(first.a), first.y1.eval(first.a)]);
        let (pb0, pb1) = ([last.x0.eval(last.b), last.y0.eval(last.b)], [last.x1.eval(last.b), last.y1.eval(last.b)]);
        (green + cross(pb0, pb1) + cross(pa1, pa0)).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forms_and_polar_form() {
        let f = DeviationForm::Integrated;
        // (16) against the integral of h(z)²
        let (h0, h1) = (0.7, -1.3);
        let (xg, wg) = gauss_legendre(4);
        let want: f64 = xg
            .iter()
            .zip(&wg)
            .map(|(x, w)| {
                let z = 0.5 + 0.5 * x;
                0.5 * w * ((1.0 - z) * h0 + z * h1).powi(2)
            })
            .sum();
        assert!((f.q(h0, h1) - want).abs() < 1e-15);
        let (u, v) = ([0.3, 0.1], [-0.4, 2.0]);
        let q = |a: [f64; 2]| f.q(a[0], a[1]);
        let pol = 0.5 * (q([u[0] + v[0], u[1] + v[1]]) - q(u) - q(v));
        assert!((f.polar(u, v) - pol).abs() < 1e-15);
        assert_eq!(DeviationForm::SumOfSquares.q(1.0, 2.0), 5.0);
    }

    #[test]
    fn right_circular_cone_develops_to_an_annular_sector() {
        // frustum r0 = 2 → r1 = 1 over H = 1, coaxial: slant l = √2, apex at s = 2
        let bot = TrigSpline::circle([0.0, 0.0], 2.0, 4).unwrap();
        let top = TrigSpline::circle([0.0, 0.0], 1.0, 4).unwrap();
        let cs = ConeSpline::from_splines(bot, top, 1.0, DeviationForm::SumOfSquares).unwrap();
        let c = &cs.cones[0];
        match c.kind {
            ConeKind::Cone { apex } => assert!(norm3(sub3(apex, [0.0, 0.0, 2.0])) < 1e-14),
            other => panic!("{other:?}"),
        }
        let f = ConeFlat::new(c).unwrap().unwrap();
        // slant radii √5·... : |A − P₀| = √(4 + 4) = 2√2, |A − P₁| = √2; angle = (2·π/2)/(2√2)
        let (b0, t0) = f.ruling(c.phi[0]);
        let (b1, t1) = f.ruling(c.phi[1]);
        let apex_flat = {
            // extend the first ruling beyond the top by its own length
            [2.0 * t0[0] - b0[0], 2.0 * t0[1] - b0[1]]
        };
        let r = |p: [f64; 2]| (p[0] - apex_flat[0]).hypot(p[1] - apex_flat[1]);
        assert!((r(b1) - 2.0 * 2f64.sqrt()).abs() < 1e-12 && (r(t1) - 2f64.sqrt()).abs() < 1e-12);
        let theta = PI / (2.0 * 2f64.sqrt());
        let want_area = 0.5 * theta * (8.0 - 2.0);
        assert!((f.area() - want_area).abs() < 1e-12, "{} vs {want_area}", f.area());
        assert!((c.area() - want_area).abs() < 1e-12);
        assert!((c.rational_patch().area().unwrap() - want_area).abs() < 1e-11);
    }
}
