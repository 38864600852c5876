//! CAD faces that are ruled developables as the file stores them: B-spline
//! surfaces of degree 1 in one direction and linear extrusions of B-spline curves.
//!
//! Such a face is the ruled patch of Lemma 2 already (MATH.md §2),
//!
//! `S(s, t) = (1 − s)·C_a(t) + s·C_b(t)`,
//!
//! with `C_a`, `C_b` B-spline curves of degree k on one knot vector (an extrusion
//! `C(u) + v·d` over `v ∈ [v₀, v₁]` has `C_a = C + v₀ d`, `C_b = C + v₁ d`). It is
//! developable when its tangent plane is constant along every ruling, i.e. when
//!
//! `n_a(t) = r(t) × C_a'(t)` and `n_b(t) = r(t) × C_b'(t)`, `r = C_b − C_a`,
//!
//! are parallel for every `t` (`det(r, C_a', C_b') = 0`, the ruled-surface form of
//! `K = 0`; MATH.md §7 writes it `det(P', r, r') = 0` with `P = C_a`, `r' = C_b' − C_a'`).
//! The normal along the ruling is then `(1 − s)·n_a + s·n_b`, which keeps its
//! direction unless the curve of regression crosses the ruling (`n_a·n_b < 0`).
//!
//! torse converts such a face without fitting: `surface.step` gets the same patch
//! (its poles and knots as read), trimmed by the face's boundary mapped into
//! `(s, t)`, and the development is [`crate::develop::Development`]'s construction
//! for any ruled developable (MATH.md §7), integrated to rounding. The dual-form fit
//! is for meshes and for faces that are not developable in this sense (a rational
//! patch, a twisted ruled face).
use crate::bspline::SplineSpace;
use crate::develop::{Ruled, RulingFrame};
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::patch::RuledPatch;

/// Largest developability defect ([`RuledPatchSurface::developability_defect`]) of a
/// stored face, relative to its patch's size, that still counts as exactly
/// developable: well below what a fit could reach, above the rounding of poles
/// written with 15 significant digits.
pub const DEVELOPABLE_REL: f64 = 1e-9;

/// Chord tolerance of a converted face's flat outline, relative to its patch's size.
pub const CHORD_REL: f64 = 1e-9;

/// A face's surface as the file stores it, when that is a ruled patch.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StoredRuled {
    /// the patch in model coordinates
    pub patch: RuledPatch,
    /// which of the file's surface parameters `(u, v)` is the patch's `t` (0 or 1)
    pub t_param: usize,
    /// the other parameter's values at `s = 0` and at `s = 1`
    pub s_range: [f64; 2],
    /// how the file stores it: `"B-spline"` or `"linear extrusion"`
    pub stored_as: String,
}

impl StoredRuled {
    /// The patch parameters `(s, t)` of the file's surface parameters `(u, v)`.
    pub fn st_of_uv(&self, uv: [f64; 2]) -> [f64; 2] {
        let [s0, s1] = self.s_range;
        [(uv[1 - self.t_param] - s0) / (s1 - s0), uv[self.t_param]]
    }
}

/// A (1, k) patch as a [`Ruled`] surface: `t` the curve parameter, `x = s`, normal
/// `±(n_a/|n_a| + n_b/|n_b|)` normalised (module docs), `+` the side of `S_s × S_t`
/// unless `flip`.
#[derive(Clone, Debug)]
pub struct RuledPatchSurface {
    patch: RuledPatch,
    space: SplineSpace,
    flip: bool,
}

/// `(C, C', C'')` of a curve with poles `poles` at `t`.
fn curve_ders(space: &SplineSpace, poles: &[[f64; 3]], t: f64) -> [[f64; 3]; 3] {
    let (first, basis) = space.basis_ders(t, 2);
    let mut out = [[0.0; 3]; 3];
    for (d, row) in basis.iter().enumerate().take(3) {
        for (j, n) in row.iter().enumerate() {
            let p = &poles[first + j];
            for k in 0..3 {
                out[d][k] += n * p[k];
            }
        }
    }
    out
}

impl RuledPatchSurface {
    /// Wraps `patch`.
    ///
    /// # Errors
    /// The patch's knots are not a clamped knot vector of its degree, or its two
    /// pole rows differ in length.
    pub fn new(patch: RuledPatch, flip: bool) -> crate::error::Result<Self> {
        let space = SplineSpace::try_new(patch.degree, patch.knots.clone())?;
        if patch.poles_a.len() != space.dim() || patch.poles_b.len() != space.dim() {
            return Err(crate::error::Error::DimensionMismatch { what: "ruled patch poles", expected: space.dim(), got: patch.poles_b.len() });
        }
        Ok(RuledPatchSurface { patch, space, flip })
    }
    /// The patch.
    pub fn patch(&self) -> &RuledPatch {
        &self.patch
    }
    /// Whether the normal is `−S_s × S_t`.
    pub fn flipped(&self) -> bool {
        self.flip
    }
    /// `(C_a, C_a', C_a'')` and `(C_b, C_b', C_b'')` at `t`.
    pub fn curves(&self, t: f64) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
        (curve_ders(&self.space, &self.patch.poles_a, t), curve_ders(&self.space, &self.patch.poles_b, t))
    }
    /// `S(s, t)`.
    pub fn point(&self, s: f64, t: f64) -> [f64; 3] {
        let (a, b) = self.curves(t);
        [0, 1, 2].map(|k| (1.0 - s) * a[0][k] + s * b[0][k])
    }
    /// The unit normal along the ruling at `t` (the face's side), `None` where both
    /// `n_a` and `n_b` vanish.
    pub fn normal(&self, t: f64) -> Option<[f64; 3]> {
        let (a, b) = self.curves(t);
        self.normal_of(&a, &b)
    }
    fn normal_of(&self, a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> Option<[f64; 3]> {
        let r = sub3(b[0], a[0]);
        let (na, nb) = (cross3(r, a[1]), cross3(r, b[1]));
        let (la, lb) = (norm3(na), norm3(nb));
        let scale = la.max(lb);
        if !(scale > 0.0) {
            return None;
        }
        // the side of S_s × S_t = r × ((1 − s) C_a' + s C_b'): either end's where the
        // other vanishes (an apex or the curve of regression on that edge)
        let tiny = 1e-12 * scale;
        let mut n = [0.0; 3];
        for (v, l) in [(na, la), (nb, lb)] {
            if l > tiny {
                for k in 0..3 {
                    n[k] += v[k] / l;
                }
            }
        }
        let ln = norm3(n);
        if !(ln > 0.0) {
            return None;
        }
        let sgn = if self.flip { -1.0 } else { 1.0 };
        Some(n.map(|c| sgn * c / ln))
    }

    /// How far the patch is from developable: over `per_span` parameters per knot
    /// span, the largest `θ(t)·|r(t)|`, `θ` the angle between the tangent planes at
    /// the two ends of the ruling (the far end's lift off the near end's plane, to
    /// first order); and whether the curve of regression crosses a ruling inside
    /// the patch (`n_a·n_b < 0` somewhere).
    pub fn developability_defect(&self, per_span: usize) -> (f64, bool) {
        let mut worst = 0.0f64;
        let mut crosses = false;
        for (t, _) in self.parameters(per_span) {
            let (a, b) = self.curves(t);
            let r = sub3(b[0], a[0]);
            let (na, nb) = (cross3(r, a[1]), cross3(r, b[1]));
            let (la, lb) = (norm3(na), norm3(nb));
            if !(la > 1e-12 * lb.max(1e-300) && lb > 1e-12 * la.max(1e-300)) {
                continue;
            }
            let c = dot3(na, nb);
            let sn = norm3(cross3(na, nb));
            let angle = sn.atan2(c.abs());
            worst = worst.max(angle * norm3(r));
            if c < 0.0 {
                crosses = true;
            }
        }
        (worst, crosses)
    }

    /// The twist of the patch at `t`: `θ(t)·|M'(t)|`, `θ` the angle between the
    /// tangent planes at the two ends of the ruling (as in
    /// [`Self::developability_defect`]) and `M = (C_a + C_b)/2` the middle curve.
    ///
    /// A twisted strip `z = bxy` with rulings across its width `w` and length `L`
    /// has `θ = bw` and lies about `bwL/8 = ∫θ|M'| dt / 8` from its nearest
    /// developable: the integral of this density over a piece, divided by 8,
    /// estimates how far that piece is from developable (0 on a developable).
    pub fn twist_density(&self, t: f64) -> f64 {
        let (a, b) = self.curves(t);
        let r = sub3(b[0], a[0]);
        let (na, nb) = (cross3(r, a[1]), cross3(r, b[1]));
        let (la, lb) = (norm3(na), norm3(nb));
        let mid = [0, 1, 2].map(|k| 0.5 * (a[1][k] + b[1][k]));
        if !(la > 0.0 && lb > 0.0) {
            return 0.0;
        }
        // the tangent planes' angle, whichever side each normal points to
        let angle = norm3(cross3(na, nb)).atan2(dot3(na, nb).abs());
        angle * norm3(mid)
    }

    /// Parameters `t₀ = b₀ < b₁ < … < b_n = t₁` that cut `[t₀, t₁]` into strips of
    /// the patch each estimated within `budget` of a developable
    /// (`∫ twist_density dt / 8 ≤ budget` over every strip, [`Self::twist_density`]),
    /// of equal estimated distance; at most `max_strips` strips.
    pub fn strip_breaks(&self, t0: f64, t1: f64, budget: f64, max_strips: usize) -> Vec<f64> {
        if !(t1 > t0) || !(budget > 0.0) {
            return vec![t0, t1];
        }
        // the cumulative estimate on a fine uniform grid (trapezoids)
        const STEPS: usize = 1024;
        let h = (t1 - t0) / STEPS as f64;
        let mut cum = vec![0.0; STEPS + 1];
        let mut prev = self.twist_density(t0);
        for i in 1..=STEPS {
            let d = self.twist_density(t0 + i as f64 * h);
            cum[i] = cum[i - 1] + 0.5 * (prev + d) * h / 8.0;
            prev = d;
        }
        let total = cum[STEPS];
        let n = ((total / budget).ceil() as usize).clamp(1, max_strips.max(1));
        let mut breaks = vec![t0];
        let mut i = 0;
        for k in 1..n {
            let target = total * k as f64 / n as f64;
            while i < STEPS && cum[i + 1] < target {
                i += 1;
            }
            let span = cum[(i + 1).min(STEPS)] - cum[i];
            let f = if span > 0.0 { ((target - cum[i]) / span).clamp(0.0, 1.0) } else { 0.0 };
            breaks.push(t0 + (i as f64 + f) * h);
        }
        breaks.push(t1);
        breaks
    }

    /// `per_span` parameters inside each knot span (Gauss–Legendre nodes), with
    /// their weights times the span length.
    fn parameters(&self, per_span: usize) -> Vec<(f64, f64)> {
        let (x, w) = crate::bspline::gauss_legendre(per_span.max(1));
        let kn = self.space.knots();
        let mut out = Vec::new();
        for win in kn.windows(2) {
            let (lo, hi) = (win[0], win[1]);
            if hi > lo {
                for (xi, wi) in x.iter().zip(&w) {
                    out.push((lo + 0.5 * (xi + 1.0) * (hi - lo), 0.5 * wi * (hi - lo)));
                }
            }
        }
        out
    }

    /// The foot of `p` on the patch (`s ∈ [0, 1]`, `t` in the domain) near `hint`:
    /// Newton on `f(t) = min_s |S(s, t) − p|²`, `s` in closed form. Returns `(s, t)`
    /// and the distance. (The rulings are not extended: beyond the patch they may
    /// reach the curve of regression and the surface's other sheet.)
    pub fn project(&self, p: &[f64; 3], hint: [f64; 2]) -> ([f64; 2], f64) {
        let (t0, t1) = self.space.domain();
        let [mut s, mut t] = hint;
        t = t.clamp(t0, t1);
        let mut best = ([s, t], f64::INFINITY);
        for _ in 0..60 {
            let (a, b) = self.curves(t);
            // the best s on this ruling, in closed form
            let r = sub3(b[0], a[0]);
            let rr = dot3(r, r);
            let free = if rr > 0.0 { dot3(sub3(p, a[0]), r) / rr } else { s };
            s = free.clamp(0.0, 1.0);
            let x = [0, 1, 2].map(|k| (1.0 - s) * a[0][k] + s * b[0][k]);
            let e = sub3(x, p);
            let d = norm3(e);
            if d < best.1 {
                best = ([s, t], d);
            }
            let xt = [0, 1, 2].map(|k| (1.0 - s) * a[1][k] + s * b[1][k]);
            let xtt = [0, 1, 2].map(|k| (1.0 - s) * a[2][k] + s * b[2][k]);
            let rt = sub3(b[1], a[1]);
            // along the curve s*(t) of best points: f(t) = |e|², f'/2 = e·X_t (s
            // optimal), f''/2 ≈ X_t·X_t + e·X_tt − (r·X_t + e·r')²/|r|²
            let g = dot3(e, xt);
            let coupling = if rr > 0.0 && s == free { (dot3(r, xt) + dot3(e, rt)).powi(2) / rr } else { 0.0 };
            let mut h = dot3(xt, xt) + dot3(e, xtt) - coupling;
            let hmin = 1e-3 * dot3(xt, xt);
            if !(h > hmin) {
                h = dot3(xt, xt).max(1e-300);
            }
            let step = -g / h;
            let limit = 0.25 * (t1 - t0);
            let tn = (t + step.clamp(-limit, limit)).clamp(t0, t1);
            if (tn - t).abs() <= 1e-15 * (t1 - t0).max(1.0) {
                t = tn;
                break;
            }
            t = tn;
        }
        // the last iterate's s for its t
        let (a, b) = self.curves(t);
        let r = sub3(b[0], a[0]);
        let rr = dot3(r, r);
        if rr > 0.0 {
            s = (dot3(sub3(p, a[0]), r) / rr).clamp(0.0, 1.0);
        }
        let x = [0, 1, 2].map(|k| (1.0 - s) * a[0][k] + s * b[0][k]);
        let d = norm3(sub3(x, p));
        if d <= best.1 {
            ([s, t], d)
        } else {
            best
        }
    }

    /// The foot of `p` on the patch, from the best of 8 starting rulings per knot
    /// span (at least 32).
    pub fn project_global(&self, p: &[f64; 3]) -> ([f64; 2], f64) {
        let mut start = [0.5, self.space.domain().0];
        let mut best = f64::INFINITY;
        let spans = self.space.knots().windows(2).filter(|w| w[1] > w[0]).count().max(1);
        for (t, _) in self.parameters(8.max(32usize.div_ceil(spans))) {
            let (a, b) = self.curves(t);
            let r = sub3(b[0], a[0]);
            let rr = dot3(r, r);
            let s = if rr > 0.0 { (dot3(sub3(p, a[0]), r) / rr).clamp(0.0, 1.0) } else { 0.5 };
            let x = [0, 1, 2].map(|k| (1.0 - s) * a[0][k] + s * b[0][k]);
            let d = norm3(sub3(x, p));
            if d < best {
                best = d;
                start = [s, t];
            }
        }
        self.project(p, start)
    }
}

impl Ruled for RuledPatchSurface {
    fn t_domain(&self) -> (f64, f64) {
        self.space.domain()
    }
    fn breaks(&self) -> Vec<f64> {
        self.space.interior_breaks().into_iter().map(|(x, _)| x).collect()
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let (a, b) = self.curves(t);
        let normal = self.normal_of(&a, &b).unwrap_or([f64::NAN; 3]);
        RulingFrame {
            point: [0, 1, 2].map(|k| (1.0 - x) * a[0][k] + x * b[0][k]),
            point_dt: [0, 1, 2].map(|k| (1.0 - x) * a[1][k] + x * b[1][k]),
            ruling: sub3(b[0], a[0]),
            ruling_dt: sub3(b[1], a[1]),
            normal,
        }
    }
}

/// A CAD face converted as it is stored (module docs): its patch, boundary loops
/// in space and in `(s, t)`, and its development.
#[derive(Clone, Debug)]
pub struct RuledCadFace {
    /// the surface, oriented as the face
    pub surface: RuledPatchSurface,
    /// boundary loops (model units), outer first, as the file's edges sample them
    pub loops: Vec<Vec<[f64; 3]>>,
    /// the same loops in the patch's `(s, t)`
    pub loops_st: Vec<Vec<[f64; 2]>>,
    /// how the file stores the surface
    pub stored_as: String,
    /// [`RuledPatchSurface::developability_defect`] (model units)
    pub defect: f64,
    /// the development over the face's region in `(t, x = s)`
    pub development: crate::develop::Development,
}

impl RuledCadFace {
    /// The face of `stored` bounded by `loops` (model units, outer first), oriented
    /// as the samples' normals (`normals` at `points` with surface parameters `uv`
    /// in the file's parametrisation). Every loop point must lie within `edge_tol` of
    /// the surface.
    ///
    /// # Errors
    /// Why the face cannot be taken as it is (in words): not developable to
    /// [`DEVELOPABLE_REL`], its curve of regression crossing it, an edge off the
    /// surface, a loop across the seam of a closed patch, no usable development.
    pub fn new(
        stored: &StoredRuled,
        loops: &[Vec<[f64; 3]>],
        points: &[[f64; 3]],
        normals: &[[f64; 3]],
        uv: &[[f64; 2]],
        edge_tol: f64,
    ) -> Result<Self, String> {
        let plain = RuledPatchSurface::new(stored.patch.clone(), false).map_err(|e| format!("its patch is not usable ({e})"))?;
        let size = stored.patch.size();
        let (defect, crosses) = plain.developability_defect(16);
        if !(defect <= DEVELOPABLE_REL * size) {
            return Err(format!("not developable as stored: its tangent planes turn by {defect:.3e} along a ruling"));
        }
        if crosses {
            return Err("its curve of regression crosses the face".into());
        }
        if loops.is_empty() || points.is_empty() || uv.len() != points.len() || normals.len() != points.len() {
            return Err("no boundary or samples".into());
        }
        // the side: the majority of the samples' normals against S_s × S_t
        let step = points.len().div_ceil(256).max(1);
        let mut vote = 0.0;
        for k in (0..points.len()).step_by(step) {
            let [_, t] = stored.st_of_uv(uv[k]);
            if let Some(n) = plain.normal(t) {
                vote += dot3(n, normals[k]).signum();
            }
        }
        let surface = RuledPatchSurface { flip: vote < 0.0, ..plain };
        // boundary points mapped onto the patch, each from the previous one's
        // parameters (the first from the nearest sample's)
        let (t0, t1) = surface.space.domain();
        let closed = norm3(sub3(surface.point(0.0, t0), surface.point(0.0, t1))) <= 1e-9 * size
            && norm3(sub3(surface.point(1.0, t0), surface.point(1.0, t1))) <= 1e-9 * size;
        let mut loops_st = Vec::with_capacity(loops.len());
        for l in loops {
            if l.len() < 3 {
                return Err("a boundary loop has fewer than 3 points".into());
            }
            let nearest = |p: &[f64; 3]| {
                let k = (0..points.len()).min_by(|&i, &j| norm3(sub3(points[i], p)).total_cmp(&norm3(sub3(points[j], p)))).unwrap_or(0);
                stored.st_of_uv(uv[k])
            };
            // start where t is away from the ends (a closed patch's seam)
            let start = (0..l.len()).find(|&i| {
                let [_, t] = nearest(&l[i]);
                t - t0 > 0.01 * (t1 - t0) && t1 - t > 0.01 * (t1 - t0)
            });
            let start = start.unwrap_or(0);
            let mut st = vec![[0.0; 2]; l.len()];
            let mut hint = nearest(&l[start]);
            for j in 0..l.len() {
                let i = (start + j) % l.len();
                let (q, d) = surface.project(&l[i], hint);
                let (q, d) = if d > edge_tol { surface.project_global(&l[i]) } else { (q, d) };
                if !(d <= edge_tol) {
                    return Err(format!("an edge lies {d:.3e} off its surface"));
                }
                st[i] = q;
                hint = q;
            }
            if closed && (0..l.len()).any(|i| (st[i][1] - st[(i + 1) % l.len()][1]).abs() > 0.5 * (t1 - t0)) {
                return Err("a loop crosses the seam of the closed patch".into());
            }
            // on the sides s = 0, 1 to rounding: exactly on them (the writer's edges)
            for q in &mut st {
                for side in [0.0, 1.0] {
                    if (q[0] - side).abs() <= 1e-9 {
                        q[0] = side;
                    }
                }
            }
            loops_st.push(st);
        }
        let (outer, holes) = loops_st.split_first().ok_or("no boundary")?;
        let swap = |l: &Vec<[f64; 2]>| l.iter().map(|q| [q[1], q[0]]).collect::<Vec<_>>();
        let region =
            crate::develop::Region::polygon(swap(outer), holes.iter().map(swap).collect()).map_err(|e| format!("its boundary is not a usable region ({e})"))?;
        // the outline's chords within 1e-9 of the patch's size of the developed curves
        // (a fit's default is 1e-5 of the flat size): the pattern's area is the face's
        let opts = crate::develop::DevelopOptions { chord_tol: Some(CHORD_REL * size), ..crate::develop::DevelopOptions::default() };
        let development = crate::develop::Development::new(surface.clone(), region, opts).map_err(|e| format!("its development failed ({e})"))?;
        Ok(RuledCadFace { surface, loops: loops.to_vec(), loops_st, stored_as: stored.stored_as.clone(), defect, development })
    }

    /// The patch.
    pub fn patch(&self) -> &RuledPatch {
        self.surface.patch()
    }

    /// The face's area: the development's quadrature over its trimmed region.
    pub fn area(&self) -> f64 {
        self.development.area_3d(1e-12).0
    }

    /// The outer loop in `(s, t)` with the middle points of straight runs removed
    /// (points on one line of the parameter plane, as along the sides `s = 0, 1`): the
    /// patch maps a straight parameter segment to one exact curve, so the face is
    /// the same with fewer edges.
    pub fn outer_trim(&self) -> Vec<[f64; 2]> {
        let l = self.loops_st.first().cloned().unwrap_or_default();
        let (t0, t1) = self.surface.t_domain();
        let scale = [1.0, (t1 - t0).max(1e-300)];
        let mut pts = l;
        loop {
            let n = pts.len();
            if n <= 3 {
                return pts;
            }
            let drop = (0..n).find(|&i| {
                let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
                let u = [(b[0] - a[0]) / scale[0], (b[1] - a[1]) / scale[1]];
                let w = [(c[0] - b[0]) / scale[0], (c[1] - b[1]) / scale[1]];
                let cr = u[0] * w[1] - u[1] * w[0];
                let on_side = |k: usize| a[k] == b[k] && b[k] == c[k];
                (on_side(0) || on_side(1) || cr.abs() <= 1e-14 * (u[0].hypot(u[1]) * w[0].hypot(w[1]))) && u[0] * w[0] + u[1] * w[1] >= 0.0
            });
            match drop {
                Some(i) => {
                    pts.remove(i);
                }
                None => return pts,
            }
        }
    }

    /// Distance from `p` to the patch (its foot found globally).
    pub fn distance(&self, p: &[f64; 3]) -> f64 {
        self.surface.project_global(p).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An extrusion along z of a cubic through (0,0), (1,1), (2,−1), (3,0), height 2.
    fn extrusion() -> RuledPatch {
        let a = vec![[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, -1.0, 0.0], [3.0, 0.0, 0.0]];
        let b = a.iter().map(|p| [p[0], p[1], 2.0]).collect();
        RuledPatch { degree: 3, knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0], poles_a: a, poles_b: b }
    }

    #[test]
    fn an_extrusion_is_developable_and_a_twisted_patch_is_not() {
        let s = RuledPatchSurface::new(extrusion(), false).unwrap();
        let (d, crosses) = s.developability_defect(16);
        assert!(d <= 1e-15 && !crosses, "{d}");
        let mut twisted = extrusion();
        twisted.poles_b[3] = [3.0, 0.5, 2.0];
        let (d, _) = RuledPatchSurface::new(twisted, false).unwrap().developability_defect(16);
        assert!(d > 1e-3, "{d}");
    }

    #[test]
    fn a_twisted_strip_is_cut_by_its_estimated_distance_from_a_developable() {
        // z = b·x·y over x ∈ [0, w] (the rulings) and y ∈ [0, L], slopes small: θ ≈ b·w along every
        // ruling, so the estimate ∫θ|M'|/8 is b·w·L/8 and the strips are equal
        let (b, w, l) = (0.002, 1.2, 20.0);
        let patch = RuledPatch {
            degree: 1,
            knots: vec![0.0, 0.0, 1.0, 1.0],
            poles_a: vec![[0.0, 0.0, 0.0], [0.0, l, 0.0]],
            poles_b: vec![[w, 0.0, 0.0], [w, l, b * w * l]],
        };
        let s = RuledPatchSurface::new(patch, false).unwrap();
        // at y = 0 the tangent planes at the ruling's ends have normals (0, 0, 1)
        // and (0, −b·w, 1), and the middle curve's tangent is (0, L, b·w·L/2)
        let at = s.twist_density(0.0);
        let want = (b * w).atan() * l * (1.0 + (0.5 * b * w).powi(2)).sqrt();
        assert!((at - want).abs() < 1e-12 * want, "{at} vs {want}");
        let total: f64 = (0..1000).map(|i| s.twist_density((i as f64 + 0.5) / 1000.0) / 1000.0).sum::<f64>() / 8.0;
        assert!((total - b * w * l / 8.0).abs() < 0.02 * total, "{total} vs {}", b * w * l / 8.0);
        for budget in [total / 0.9, total / 3.5, total / 10.0] {
            let breaks = s.strip_breaks(0.0, 1.0, budget, 100);
            assert_eq!(breaks.len() - 1, (total / budget).ceil() as usize, "{budget}");
            assert_eq!((breaks[0], breaks[breaks.len() - 1]), (0.0, 1.0));
            assert!(breaks.windows(2).all(|p| p[1] > p[0]));
        }
        // a developable strip (b = 0): one
        let flat = RuledPatch { degree: 1, knots: vec![0.0, 0.0, 1.0, 1.0], poles_a: vec![[0.0; 3], [0.0, l, 0.0]], poles_b: vec![[w, 0.0, 0.0], [w, l, 0.0]] };
        assert_eq!(RuledPatchSurface::new(flat, false).unwrap().strip_breaks(0.0, 1.0, 1e-9, 100), vec![0.0, 1.0]);
        assert_eq!(s.strip_breaks(0.0, 1.0, total / 1000.0, 7).len(), 8, "at most max_strips");
    }

    #[test]
    fn the_foot_point_of_a_surface_point_is_its_parameters() {
        let s = RuledPatchSurface::new(extrusion(), false).unwrap();
        for &(u, t) in &[(0.25, 0.3), (0.9, 0.01), (0.5, 0.77)] {
            let p = s.point(u, t);
            let (q, d) = s.project_global(&p);
            assert!(d <= 1e-12, "{d}");
            assert!((q[0] - u).abs() <= 1e-9 && (q[1] - t).abs() <= 1e-9, "{q:?}");
        }
    }

    /// The rectangle face of the extrusion develops to a rectangle of the profile's
    /// arc length by the height, flat area = 3D area to rounding.
    #[test]
    fn an_extruded_face_develops_to_its_profile_length_by_its_height() {
        let patch = extrusion();
        let s = RuledPatchSurface::new(patch.clone(), false).unwrap();
        let n = 64;
        let mut loop3 = Vec::new();
        for i in 0..=n {
            loop3.push(s.point(0.0, i as f64 / n as f64));
        }
        for i in 0..=n {
            loop3.push(s.point(1.0, 1.0 - i as f64 / n as f64));
        }
        let stored = StoredRuled { patch: patch.clone(), t_param: 0, s_range: [0.0, 1.0], stored_as: "linear extrusion".into() };
        let uv: Vec<[f64; 2]> = (0..=10).flat_map(|i| (0..=2).map(move |j| [i as f64 / 10.0, j as f64 / 2.0])).collect();
        let pts: Vec<[f64; 3]> = uv.iter().map(|q| s.point(q[1], q[0])).collect();
        let nrm: Vec<[f64; 3]> = uv.iter().map(|q| s.normal(q[0]).unwrap()).collect();
        let face = RuledCadFace::new(&stored, &[loop3], &pts, &nrm, &uv, 1e-9).unwrap();
        // arc length of the profile by Gauss–Legendre
        let (x, w) = crate::bspline::gauss_legendre(40);
        let len: f64 = x.iter().zip(&w).map(|(xi, wi)| 0.5 * wi * norm3(s.curves(0.5 * (xi + 1.0)).0[1])).sum();
        let area = face.area();
        assert!((area - 2.0 * len).abs() <= 1e-10 * area, "{area} {}", 2.0 * len);
        let piece = face.development.flat_piece();
        assert!((piece.area() - area).abs() <= 1e-9 * area, "{} {area}", piece.area());
        assert_eq!(face.outer_trim().len(), 4);
    }
}
