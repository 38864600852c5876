//! The development of a ruled developable over a region of its parameter plane.
use super::cheb;
use super::geom2::{bounds, cross2, dist2, dist_point_segment, dot2, norm2, point_in_polygon, signed_area, sub2, Rigid2};
use super::surface::{axpy, cross, dot, norm, scale, sub, Ruled};
use super::{rel_err, DevelopReport};
use crate::error::{Error, Result};
use crate::mesh::LengthUnit;
use crate::pattern::{FlatPattern, FlatPiece};
use std::collections::VecDeque;
use std::sync::Arc;

/// A region of the parameter plane, points `[t, x]`: an outer loop and holes
/// (closed polygons, first point not repeated, either orientation).
///
/// For type (3) this is the trimmed face's boundary (the input's extent) in
/// `(t, x)`; [`Region::slab`] is the whole patch `[t₀, t₁] × [a, b]`.
#[derive(Clone)]
pub struct Region {
    outer: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
    /// the edges crossing each ruling, indexed by `t` (built from the loops)
    slices: Arc<Slices>,
}

impl PartialEq for Region {
    fn eq(&self, other: &Self) -> bool {
        self.outer == other.outer && self.holes == other.holes
    }
}

impl std::fmt::Debug for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Region").field("outer", &self.outer).field("holes", &self.holes).finish()
    }
}

/// Which loop edges a ruling `t = const` crosses, for [`Region::x_intervals`]: a
/// segment tree over the elementary intervals between the sorted distinct vertex
/// parameters. An edge running from `t = a` to `t = b` (`a < b`) crosses exactly the
/// rulings `a ≤ t < b`, a contiguous run of elementary intervals, and is stored in
/// O(log n) nodes; a query walks from its interval's leaf to the root. So a ruling
/// costs O(log n + crossings) instead of a pass over all edges (the area quadrature
/// asks for thousands of rulings on inputs with thousands of boundary vertices).
#[derive(Clone, Debug, Default)]
struct Slices {
    /// sorted distinct vertex parameters `t`
    ts: Vec<f64>,
    /// non-horizontal edges `(a, b)` in loop order (as the loops run)
    edges: Vec<([f64; 2], [f64; 2])>,
    /// number of leaves (a power of two ≥ the number of elementary intervals)
    size: usize,
    /// CSR of edge indices per tree node: node `i` holds `items[start[i]..start[i + 1]]`
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Slices {
    fn new<'a>(loops: impl Iterator<Item = &'a Vec<[f64; 2]>>) -> Slices {
        let mut edges = Vec::new();
        let mut ts = Vec::new();
        for l in loops {
            let n = l.len();
            for i in 0..n {
                let (a, b) = (l[i], l[(i + 1) % n]);
                ts.push(a[0]);
                if a[0] != b[0] {
                    edges.push((a, b));
                }
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        let windows = ts.len().saturating_sub(1);
        let size = windows.max(1).next_power_of_two();
        let index = |t: f64| ts.partition_point(|&v| v < t);
        let ranges: Vec<(usize, usize)> = edges.iter().map(|(a, b)| (index(a[0].min(b[0])), index(a[0].max(b[0])))).collect();
        // nodes covering [l, r) of the leaves, bottom-up
        let visit = |(l, r): (usize, usize), f: &mut dyn FnMut(usize)| {
            let (mut l, mut r) = (l + size, r + size);
            while l < r {
                if l & 1 == 1 {
                    f(l);
                    l += 1;
                }
                if r & 1 == 1 {
                    r -= 1;
                    f(r);
                }
                l >>= 1;
                r >>= 1;
            }
        };
        let mut count = vec![0u32; 2 * size + 1];
        for &rg in &ranges {
            visit(rg, &mut |node| count[node + 1] += 1);
        }
        for i in 1..count.len() {
            count[i] += count[i - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![0u32; *start.last().unwrap_or(&0) as usize];
        for (e, &rg) in ranges.iter().enumerate() {
            visit(rg, &mut |node| {
                items[fill[node] as usize] = e as u32;
                fill[node] += 1;
            });
        }
        Slices { ts, edges, size, start, items }
    }

    /// Calls `f` with every edge `(a, b)` that satisfies `a.t ≤ t < b.t` or
    /// `b.t ≤ t < a.t` (each once, in no particular order).
    fn crossing(&self, t: f64, mut f: impl FnMut([f64; 2], [f64; 2])) {
        let n = self.ts.len();
        if n < 2 || !(t >= self.ts[0] && t < self.ts[n - 1]) {
            return;
        }
        // the elementary interval [ts[w], ts[w + 1]) holding t
        let w = self.ts.partition_point(|&v| v <= t) - 1;
        let mut node = w + self.size;
        while node >= 1 {
            for &e in &self.items[self.start[node] as usize..self.start[node + 1] as usize] {
                let (a, b) = self.edges[e as usize];
                f(a, b);
            }
            node >>= 1;
        }
    }
}

fn clean_loop(mut l: Vec<[f64; 2]>, what: &str) -> Result<Vec<[f64; 2]>> {
    if l.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite(format!("{what} of a development region")));
    }
    l.dedup();
    while l.len() > 1 && l.first() == l.last() {
        l.pop();
    }
    if l.len() < 3 || signed_area(&l) == 0.0 {
        return Err(Error::Geometry(format!("{what} of a development region needs three points and a non-zero area")));
    }
    Ok(l)
}

impl Region {
    /// The rectangle `[t₀, t₁] × [a, b]` (counter-clockwise in `(t, x)`).
    ///
    /// # Errors
    /// [`Error::Geometry`] if either interval is empty; [`Error::NonFinite`].
    pub fn slab(t0: f64, t1: f64, a: f64, b: f64) -> Result<Self> {
        let (t0, t1, a, b) = (t0.min(t1), t0.max(t1), a.min(b), a.max(b));
        Self::polygon(vec![[t0, a], [t1, a], [t1, b], [t0, b]], Vec::new())
    }
    /// A polygon with holes.
    ///
    /// # Errors
    /// [`Error::Geometry`] for a loop with fewer than three distinct points or zero
    /// area; [`Error::NonFinite`].
    pub fn polygon(outer: Vec<[f64; 2]>, holes: Vec<Vec<[f64; 2]>>) -> Result<Self> {
        let outer = clean_loop(outer, "outer loop")?;
        let holes = holes.into_iter().map(|h| clean_loop(h, "hole")).collect::<Result<Vec<_>>>()?;
        let slices = Arc::new(Slices::new(std::iter::once(&outer).chain(&holes)));
        Ok(Self { outer, holes, slices })
    }
    /// The outer loop.
    pub fn outer(&self) -> &[[f64; 2]] {
        &self.outer
    }
    /// The holes.
    pub fn holes(&self) -> &[Vec<[f64; 2]>] {
        &self.holes
    }
    fn loops(&self) -> impl Iterator<Item = &Vec<[f64; 2]>> {
        std::iter::once(&self.outer).chain(&self.holes)
    }
    /// `(min t, max t)` of the outer loop.
    pub fn t_range(&self) -> (f64, f64) {
        let (lo, hi) = bounds(&self.outer);
        (lo[0], hi[0])
    }
    /// `(min x, max x)` of the outer loop.
    pub fn x_range(&self) -> (f64, f64) {
        let (lo, hi) = bounds(&self.outer);
        (lo[1], hi[1])
    }
    /// Even–odd containment over all loops.
    pub fn contains(&self, t: f64, x: f64) -> bool {
        self.loops().filter(|l| point_in_polygon(l, [t, x])).count() % 2 == 1
    }
    /// The x-intervals of the region on the ruling `t` (sorted, disjoint).
    pub fn x_intervals(&self, t: f64) -> Vec<(f64, f64)> {
        let mut xs = Vec::new();
        self.slices.crossing(t, |a, b| xs.push(a[1] + (t - a[0]) / (b[0] - a[0]) * (b[1] - a[1])));
        xs.sort_by(f64::total_cmp);
        xs.chunks_exact(2).map(|c| (c[0], c[1])).filter(|(a, b)| b > a).collect()
    }
    /// [`Region::x_intervals`] by a pass over all edges (the reference the index is
    /// tested against).
    #[cfg(test)]
    pub(crate) fn x_intervals_scan(&self, t: f64) -> Vec<(f64, f64)> {
        let mut xs = Vec::new();
        for l in self.loops() {
            let n = l.len();
            for i in 0..n {
                let (a, b) = (l[i], l[(i + 1) % n]);
                if (a[0] <= t && t < b[0]) || (b[0] <= t && t < a[0]) {
                    xs.push(a[1] + (t - a[0]) / (b[0] - a[0]) * (b[1] - a[1]));
                }
            }
        }
        xs.sort_by(f64::total_cmp);
        xs.chunks_exact(2).map(|c| (c[0], c[1])).filter(|(a, b)| b > a).collect()
    }
    /// Distance to the region in units of its extent (0 inside).
    fn normalized_distance(&self, t: f64, x: f64) -> f64 {
        if self.contains(t, x) {
            return 0.0;
        }
        let (t0, t1) = self.t_range();
        let (x0, x1) = self.x_range();
        let (st, sx) = ((t1 - t0).max(1e-300), (x1 - x0).max(1e-300));
        let q = [t / st, x / sx];
        self.loops()
            .map(|l| {
                let n = l.len();
                (0..n)
                    .map(|i| {
                        let (a, b) = (l[i], l[(i + 1) % n]);
                        dist_point_segment(q, [a[0] / st, a[1] / sx], [b[0] / st, b[1] / sx]).0
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min)
    }
    /// The parts with `t ≤ tc` and `t ≥ tc` (Sutherland–Hodgman clipping of every
    /// loop against the half-plane; a loop on one side only stays whole).
    pub(crate) fn split_at_t(&self, tc: f64) -> (Option<Region>, Option<Region>) {
        let clip = |l: &[[f64; 2]], keep_left: bool| -> Vec<[f64; 2]> {
            let inside = |p: &[f64; 2]| if keep_left { p[0] <= tc } else { p[0] >= tc };
            let n = l.len();
            let mut out = Vec::new();
            for i in 0..n {
                let (a, b) = (l[i], l[(i + 1) % n]);
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    out.push(a);
                }
                if ia != ib && a[0] != b[0] {
                    let s = (tc - a[0]) / (b[0] - a[0]);
                    out.push([tc, a[1] + s * (b[1] - a[1])]);
                }
            }
            out
        };
        let side = |left: bool| -> Option<Region> {
            let outer = clip(&self.outer, left);
            let holes = self.holes.iter().map(|h| clip(h, left)).filter(|h| h.len() >= 3).collect();
            Region::polygon(outer, holes).ok()
        };
        (side(true), side(false))
    }
}

/// Which rulings to mark as bend lines on the flat piece.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum BendLines {
    /// none
    #[default]
    None,
    /// the rulings at the interior knots (breaks) of the surface
    Knots,
    /// the rulings at the given parameters
    At(Vec<f64>),
    /// `n` rulings evenly spaced in `t` strictly inside the region
    Uniform(usize),
}

/// Options of a development.
#[derive(Clone, Debug, PartialEq)]
pub struct DevelopOptions {
    /// relative tolerance of the integration of the turning angle and the developed
    /// directrix (relative to the surface's length scale)
    pub rel_tol: f64,
    /// abscissa `x₀` of the directrix `x = x₀`; default the middle of the region
    /// (for fitted data, the curve `x = const` through the data)
    pub directrix_x: Option<f64>,
    /// see the surface from the other side (reflect the pattern)
    pub mirror: bool,
    /// chord tolerance of the outline (model units); default 1e-5 of the flat size
    pub chord_tol: Option<f64>,
    /// rulings to mark as bend lines
    pub bend_lines: BendLines,
    /// label of the flat piece
    pub label: String,
}

impl Default for DevelopOptions {
    fn default() -> Self {
        Self { rel_tol: 1e-12, directrix_x: None, mirror: false, chord_tol: None, bend_lines: BendLines::None, label: String::new() }
    }
}

/// Options of the isometry check ([`Development::report_with`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// number of random pairs of nearby points
    pub pairs: usize,
    /// distance of a pair in units of the region's extent
    pub pair_length_rel: f64,
    /// number of rulings compared (evenly spaced in t)
    pub rulings: usize,
    /// seed of the pair sampler
    pub seed: u64,
    /// relative tolerance of the quadratures
    pub rel_tol: f64,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self { pairs: 64, pair_length_rel: 0.02, rulings: 33, seed: 1, rel_tol: 1e-13 }
    }
}

/// One integration span: Chebyshev series (in `τ ∈ [−1, 1]`) of `φ, φ', p, p'`.
#[derive(Clone, Debug)]
struct Span {
    a: f64,
    b: f64,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    p: [Vec<f64>; 2],
    dp: [Vec<f64>; 2],
}

impl Span {
    fn tau(&self, t: f64) -> f64 {
        ((2.0 * t - self.a - self.b) / (self.b - self.a)).clamp(-1.0, 1.0)
    }
}

/// Intrinsic values at `t`: `φ, φ', p, p'`.
#[derive(Clone, Copy, Debug)]
struct Intrinsic {
    phi: f64,
    dphi: f64,
    p: [f64; 2],
    dp: [f64; 2],
}

/// The development of a ruled developable: the isometry `(t, x) ↦ (u, v)` onto the
/// plane (see the [module documentation](super) for the construction), over a
/// [`Region`] of the parameter plane, followed by a placement [`Rigid2`].
///
/// The map is defined on the whole t-domain of the surface and for every `x`; the
/// region is what [`Development::flat_piece`] cuts out and [`Development::report`]
/// checks. Without placement, `F(t₀, x₀) = (0, 0)` at the domain start and the
/// ruling there points along `+u`.
#[derive(Clone)]
pub struct Development {
    surface: Arc<dyn Ruled>,
    region: Region,
    x0: f64,
    domain: (f64, f64),
    spans: Arc<Vec<Span>>,
    est_phi: f64,
    est_p: f64,
    converged: bool,
    placement: Rigid2,
    options: DevelopOptions,
    scale3: f64,
    flat_size: f64,
    /// coarse samples of the outer loop, intrinsic (before placement)
    coarse: Arc<Vec<[f64; 2]>>,
}

impl std::fmt::Debug for Development {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Development")
            .field("region", &self.region)
            .field("directrix_x", &self.x0)
            .field("domain", &self.domain)
            .field("spans", &self.spans.len())
            .field("estimated_error", &self.estimated_error())
            .field("placement", &self.placement)
            .finish()
    }
}

const MAX_DEPTH: usize = 24;
/// Most spans an integration may make: a surface that needs more nowhere settles at
/// the tolerance (a fold through the directrix, a NaN), and the spans then stop being
/// split; the development reports itself as not converged with its error estimate.
const MAX_SPANS: usize = 1 << 14;
const CONTRACT_TOL: f64 = 1e-8;

impl Development {
    /// Develops `surface` over `region`.
    ///
    /// ```
    /// use torse::develop::{DevelopOptions, Development, Region};
    /// // the demo cone between x = 40 and x = 100, over its whole t-domain
    /// let cone = torse::demo::conical_duct(&Default::default())?;
    /// let (t0, t1) = cone.space().domain();
    /// let dev = Development::new(cone, Region::slab(t0, t1, 40.0, 100.0)?, DevelopOptions::default())?;
    /// // an isometry: lengths and the area are kept to rounding, nothing folds
    /// let r = dev.report();
    /// assert!(!r.folds && r.area_error_rel < 1e-9 && r.max_length_error_rel < 1e-9, "{r:?}");
    /// # Ok::<(), torse::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Geometry`] if the region leaves the surface's t-domain, or a ruling
    /// direction vanishes; [`Error::NotDevelopable`] if the frame breaks the
    /// [`Ruled`] contract (normal not orthogonal to `r`, `r'`, `X_t`);
    /// [`Error::NonFinite`] for non-finite options.
    pub fn new<S: Ruled + 'static>(surface: S, region: Region, options: DevelopOptions) -> Result<Self> {
        Self::from_arc(Arc::new(surface), region, options)
    }

    /// The slab `x ∈ [a, b]` of a type-(3) surface over its whole t-domain.
    ///
    /// # Errors
    /// As [`Development::new`]; [`Error::Geometry`] if `a == b`.
    pub fn of_type3(surface: &crate::dual::DevelopableType3, a: f64, b: f64, options: DevelopOptions) -> Result<Self> {
        let (t0, t1) = surface.space().domain();
        if a == b {
            return Err(Error::Geometry(format!("slab x in [{a}, {b}] is empty")));
        }
        Self::new(surface.clone(), Region::slab(t0, t1, a, b)?, options)
    }

    /// As [`Development::new`] for a shared surface.
    ///
    /// # Errors
    /// As [`Development::new`].
    pub fn from_arc(surface: Arc<dyn Ruled>, region: Region, options: DevelopOptions) -> Result<Self> {
        if !(options.rel_tol.is_finite() && options.rel_tol > 0.0) {
            return Err(Error::NonFinite("development tolerance must be positive and finite".into()));
        }
        let (d0, d1) = surface.t_domain();
        if !(d0.is_finite() && d1.is_finite() && d1 > d0) {
            return Err(Error::Geometry(format!("empty or non-finite t-domain [{d0}, {d1}]")));
        }
        check_region(&region, (d0, d1))?;
        let (xa, xb) = region.x_range();
        let x0 = options.directrix_x.unwrap_or(0.5 * (xa + xb));
        if !x0.is_finite() {
            return Err(Error::NonFinite("directrix abscissa".into()));
        }
        let scale3 = length_scale(surface.as_ref(), (d0, d1), x0, (xa, xb));
        let mut breaks: Vec<f64> = surface.breaks().into_iter().filter(|b| *b > d0 && *b < d1).collect();
        breaks.sort_by(f64::total_cmp);
        breaks.dedup();
        let mut cuts = vec![d0];
        cuts.extend(breaks);
        cuts.push(d1);
        let (spans, est_phi, est_p, converged) = integrate(surface.as_ref(), x0, &cuts, options.rel_tol, scale3, (d0, d1))?;
        let placement = if options.mirror { Rigid2::mirror() } else { Rigid2::IDENTITY };
        let mut dev = Development {
            surface,
            region,
            x0,
            domain: (d0, d1),
            spans: Arc::new(spans),
            est_phi,
            est_p,
            converged,
            placement,
            options,
            scale3,
            flat_size: 0.0,
            coarse: Arc::new(Vec::new()),
        };
        dev.refresh_coarse();
        Ok(dev)
    }

    /// The same map over another region of the same surface (no re-integration).
    ///
    /// # Errors
    /// [`Error::Geometry`] if the region leaves the t-domain.
    pub fn with_region(&self, region: Region) -> Result<Self> {
        check_region(&region, self.domain)?;
        let mut d = self.clone();
        d.region = region;
        d.refresh_coarse();
        Ok(d)
    }

    /// The same development with another label on its flat piece (no re-integration).
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.options.label = label.into();
        self
    }

    /// The same development with another placement.
    pub fn with_placement(mut self, placement: Rigid2) -> Self {
        self.placement = placement;
        self
    }
    /// The current placement (applied after the intrinsic map).
    pub fn placement(&self) -> Rigid2 {
        self.placement
    }
    /// Replaces the placement.
    pub fn set_placement(&mut self, placement: Rigid2) {
        self.placement = placement;
    }
    /// The region.
    pub fn region(&self) -> &Region {
        &self.region
    }
    /// The developed surface.
    pub fn surface(&self) -> &dyn Ruled {
        self.surface.as_ref()
    }
    /// The options the development was made with.
    pub fn options(&self) -> &DevelopOptions {
        &self.options
    }
    /// The abscissa `x₀` of the directrix.
    pub fn directrix_x(&self) -> f64 {
        self.x0
    }
    /// The t-domain of the map.
    pub fn t_domain(&self) -> (f64, f64) {
        self.domain
    }
    /// Number of integration spans (knot spans, bisected adaptively).
    pub fn span_count(&self) -> usize {
        self.spans.len()
    }
    /// Estimated error of the flat positions (model units): the Chebyshev truncation
    /// estimates of `p`, plus those of `φ` times the flat size.
    pub fn estimated_error(&self) -> f64 {
        self.est_p + self.est_phi * self.flat_size.max(self.scale3)
    }
    /// False if some span did not reach the tolerance within the bisection limit.
    pub fn converged(&self) -> bool {
        self.converged
    }
    /// Diagonal of the flat region's bounding box (coarse).
    pub fn flat_size(&self) -> f64 {
        self.flat_size
    }

    fn span_at(&self, t: f64) -> &Span {
        let i = self.spans.partition_point(|s| s.b < t).min(self.spans.len() - 1);
        &self.spans[i]
    }
    fn intrinsic(&self, t: f64) -> Intrinsic {
        let s = self.span_at(t);
        let tau = s.tau(t);
        Intrinsic {
            phi: cheb::eval(&s.phi, tau),
            dphi: cheb::eval(&s.dphi, tau),
            p: [cheb::eval(&s.p[0], tau), cheb::eval(&s.p[1], tau)],
            dp: [cheb::eval(&s.dp[0], tau), cheb::eval(&s.dp[1], tau)],
        }
    }
    fn clamp_t(&self, t: f64) -> f64 {
        t.clamp(self.domain.0, self.domain.1)
    }
    /// Intrinsic `F`, `F_t`, `F_x` (before placement).
    fn eval_intrinsic(&self, t: f64, x: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let t = self.clamp_t(t);
        let fr = self.surface.frame(t, self.x0);
        let i = self.intrinsic(t);
        let lr = norm(fr.ruling);
        let dlr = dot(fr.ruling, fr.ruling_dt) / lr;
        let (s, c) = i.phi.sin_cos();
        let e1 = [c, s];
        let e2 = [-s, c];
        let q = [lr * e1[0], lr * e1[1]];
        let dq = [dlr * e1[0] + lr * i.dphi * e2[0], dlr * e1[1] + lr * i.dphi * e2[1]];
        let h = x - self.x0;
        ([i.p[0] + h * q[0], i.p[1] + h * q[1]], [i.dp[0] + h * dq[0], i.dp[1] + h * dq[1]], q)
    }

    /// The flat point `(u, v)` of `(t, x)` in the placed pattern (model units);
    /// texture coordinates for a tessellation (a texture then shows no stretch).
    /// For the (1,k) patch `S(s, t)` of `to_patch(a, b)` use `x = a + s(b − a)`.
    /// `t` outside the domain is clamped to it.
    pub fn uv_of(&self, t: f64, x: f64) -> [f64; 2] {
        self.placement.apply(self.flat_intrinsic(t, x))
    }
    /// [`Development::uv_of`] for a caller that has the length `|r(t)|` of the
    /// ruling vector `r = (1, −u₁', u₁ − t u₁')` at `t` already (MATH.md §2; a
    /// tessellation evaluates `u₁` and `u₁'` there anyway): the same value to
    /// rounding, without evaluating the surface again. Where `t` lies outside the
    /// domain the ruling is evaluated at the clamped `t`, as in `uv_of`.
    pub fn uv_of_with_ruling_length(&self, t: f64, x: f64, ruling_length: f64) -> [f64; 2] {
        let tc = self.clamp_t(t);
        let lr = if tc == t { ruling_length } else { norm(self.surface.ruling(tc)) };
        self.placement.apply(self.flat_intrinsic_with(tc, x, lr))
    }
    /// Intrinsic `F` alone: the first part of [`Development::eval_intrinsic`] with
    /// the same operations (so the same values), evaluating only `φ` and `p` of the
    /// span (three Clenshaw sums side by side) and only the ruling of the surface.
    fn flat_intrinsic(&self, t: f64, x: f64) -> [f64; 2] {
        let t = self.clamp_t(t);
        self.flat_intrinsic_with(t, x, norm(self.surface.ruling(t)))
    }
    /// [`Development::flat_intrinsic`] at a clamped `t` with the ruling's length `lr`.
    fn flat_intrinsic_with(&self, t: f64, x: f64, lr: f64) -> [f64; 2] {
        let s = self.span_at(t);
        let [phi, p0, p1] = cheb::eval3([&s.phi, &s.p[0], &s.p[1]], s.tau(t));
        let (sn, c) = phi.sin_cos();
        let q = [lr * c, lr * sn];
        let h = x - self.x0;
        [p0 + h * q[0], p1 + h * q[1]]
    }
    /// [`Development::uv_of`] scaled so that the flat region's bounding box fits
    /// `[0, 1]²` with its aspect kept (for textures that expect unit UVs).
    pub fn uv_normalized(&self, t: f64, x: f64) -> [f64; 2] {
        let (lo, hi) = self.uv_bounds();
        let s = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-300);
        let p = self.uv_of(t, x);
        [(p[0] - lo[0]) / s, (p[1] - lo[1]) / s]
    }
    /// Bounding box `(min, max)` of the placed flat region (from 16 samples per
    /// boundary edge, so slightly inside the exact box on curved edges).
    pub fn uv_bounds(&self) -> ([f64; 2], [f64; 2]) {
        bounds(&self.coarse.iter().map(|p| self.placement.apply(*p)).collect::<Vec<_>>())
    }
    /// The flat point of `(t, x)`.
    ///
    /// # Errors
    /// [`Error::ParameterOutOfRange`] for `t` outside the domain (beyond rounding).
    pub fn flat(&self, t: f64, x: f64) -> Result<[f64; 2]> {
        let (lo, hi) = self.domain;
        let slack = 1e-12 * (hi - lo);
        if !(t >= lo - slack && t <= hi + slack && x.is_finite()) {
            return Err(Error::ParameterOutOfRange { t, lo, hi });
        }
        Ok(self.uv_of(t, x))
    }
    /// The Jacobian columns `[F_t, F_x]` of the placed map at `(t, x)`.
    pub fn jacobian(&self, t: f64, x: f64) -> [[f64; 2]; 2] {
        let (_, ft, fx) = self.eval_intrinsic(t, x);
        [self.placement.apply_vector(ft), self.placement.apply_vector(fx)]
    }
    /// The 3D point `X(t, x)`.
    pub fn point(&self, t: f64, x: f64) -> [f64; 3] {
        self.surface.point_at(self.clamp_t(t), x)
    }
    /// Unit direction of the flat ruling at `t` (placed).
    pub fn flat_ruling_direction(&self, t: f64) -> [f64; 2] {
        let (_, _, q) = self.eval_intrinsic(t, self.x0);
        let v = self.placement.apply_vector(q);
        let l = norm2(v);
        [v[0] / l, v[1] / l]
    }

    /// 2D Newton on `F(t, x) = w` (intrinsic `w`) from `start`.
    fn newton_flat(&self, w: [f64; 2], start: [f64; 2]) -> Option<([f64; 2], f64)> {
        let (lo, hi) = self.domain;
        let [mut t, mut x] = start;
        let (f, _, _) = self.eval_intrinsic(t, x);
        let mut res = dist2(f, w);
        let tol = 1e-14 * (self.scale3 + norm2(w));
        for _ in 0..60 {
            if res <= tol {
                break;
            }
            let (f, ft, fx) = self.eval_intrinsic(t, x);
            let r = sub2(w, f);
            let det = cross2(ft, fx);
            if det == 0.0 || !det.is_finite() {
                return None;
            }
            let mut dt = cross2(r, fx) / det;
            let mut dx = cross2(ft, r) / det;
            let mut improved = false;
            for _ in 0..40 {
                let tn = (t + dt).clamp(lo, hi);
                let xn = x + dx;
                let rn = dist2(self.eval_intrinsic(tn, xn).0, w);
                if rn < res || rn <= tol {
                    t = tn;
                    x = xn;
                    res = rn;
                    improved = true;
                    break;
                }
                dt *= 0.5;
                dx *= 0.5;
            }
            if !improved {
                break;
            }
        }
        (res <= 1e-9 * (self.scale3 + norm2(w))).then_some(([t, x], res))
    }

    /// Sample parameters for root scans: 8 per span and the domain end.
    fn scan_params(&self) -> Vec<f64> {
        let mut ts: Vec<f64> = self.spans.iter().flat_map(|s| (0..8).map(move |k| s.a + (s.b - s.a) * k as f64 / 8.0)).collect();
        ts.push(self.domain.1);
        ts
    }

    /// Roots of `f` on the t-domain (sign changes between scan samples, refined).
    fn roots<F: Fn(f64) -> f64>(&self, f: F) -> Vec<f64> {
        let ts = self.scan_params();
        let vals: Vec<f64> = ts.iter().map(|&t| f(t)).collect();
        let mut out = Vec::new();
        for i in 0..ts.len() {
            if vals[i] == 0.0 {
                out.push(ts[i]);
                continue;
            }
            if i + 1 < ts.len() && vals[i] * vals[i + 1] < 0.0 {
                out.push(bracketed_root(&f, ts[i], vals[i], ts[i + 1], vals[i + 1]));
            }
        }
        out
    }

    /// The parameters `(t, x)` of a flat point (the inverse map): the ruling through
    /// the point is found by a root scan of its signed distance to the flat ruling
    /// lines, then polished by Newton on the forward map. Where the development
    /// overlaps itself the answer is not unique: a candidate inside the region is
    /// preferred, then the one nearest to `guess`.
    ///
    /// # Errors
    /// [`Error::Geometry`] if no ruling of the domain passes through the point.
    pub fn param_of_flat(&self, uv: [f64; 2], guess: Option<[f64; 2]>) -> Result<[f64; 2]> {
        let w = self.placement.inverse().apply(uv);
        if let Some(g) = guess {
            if let Some((tx, _)) = self.newton_flat(w, g) {
                return Ok(tx);
            }
        }
        let h = |t: f64| {
            let i = self.intrinsic(t);
            let (s, c) = i.phi.sin_cos();
            cross2([c, s], sub2(w, i.p))
        };
        let mut best: Option<([f64; 2], f64)> = None;
        for t in self.roots(h) {
            let i = self.intrinsic(t);
            let (s, c) = i.phi.sin_cos();
            let lr = norm(self.surface.frame(t, self.x0).ruling);
            let x = self.x0 + dot2(sub2(w, i.p), [c, s]) / lr;
            let tx = self.newton_flat(w, [t, x]).map(|(p, _)| p).unwrap_or([t, x]);
            let mut key = self.region.normalized_distance(tx[0], tx[1]);
            if let Some(g) = guess {
                key += 1e-6 * dist2(g, tx);
            }
            if best.is_none_or(|(_, k)| key < k) {
                best = Some((tx, key));
            }
        }
        best.map(|(p, _)| p).ok_or_else(|| Error::Geometry(format!("flat point ({}, {}) is not covered by the development", uv[0], uv[1])))
    }

    /// The parameters `(t, x)` of the foot point of a 3D point and its distance to
    /// the surface. The ruling is the root of `⟨p − X(t, x₀), N × r⟩` (the
    /// component of `p − X` across the ruling in the tangent plane); `x` follows by
    /// projection onto the ruling. Candidates in the region are preferred.
    ///
    /// # Errors
    /// [`Error::Geometry`] if no ruling qualifies; [`Error::NonFinite`].
    pub fn param_of_point(&self, p: &[f64; 3]) -> Result<([f64; 2], f64)> {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("3D point to develop".into()));
        }
        let g = |t: f64| {
            let f = self.surface.frame(t, self.x0);
            let e2 = cross(f.normal, f.ruling);
            dot(sub(p, f.point), e2) / norm(f.ruling)
        };
        // the end rulings always compete: a point on an end ruling is a root there
        // that a sign test can miss by rounding, and on a 180° bend the opposite end
        // is a root too (its ruling plane is the same), 2R away
        let mut cands = self.roots(g);
        cands.extend([self.domain.0, self.domain.1]);
        let mut best: Option<([f64; 2], f64, f64)> = None;
        for t in cands {
            let f = self.surface.frame(t, self.x0);
            let x = self.x0 + dot(sub(p, f.point), f.ruling) / dot(f.ruling, f.ruling);
            let d = norm(sub(p, self.surface.point_at(t, x)));
            let key = d + self.scale3 * self.region.normalized_distance(t, x);
            if best.is_none_or(|(_, _, k)| key < k) {
                best = Some(([t, x], d, key));
            }
        }
        best.map(|(tx, d, _)| (tx, d)).ok_or_else(|| Error::Geometry("no ruling found for the point".into()))
    }

    /// The unit normal `N(t)` of the surface at the foot point of `p`.
    ///
    /// # Errors
    /// As [`Development::param_of_point`].
    pub fn normal_at(&self, p: &[f64; 3]) -> Result<[f64; 3]> {
        let ([t, x], _) = self.param_of_point(p)?;
        Ok(self.surface.frame(self.clamp_t(t), x).normal)
    }
    /// The flat point of a 3D point (through its foot point) and the point's
    /// distance to the surface.
    ///
    /// # Errors
    /// As [`Development::param_of_point`].
    pub fn flat_of_point(&self, p: &[f64; 3]) -> Result<([f64; 2], f64)> {
        let ([t, x], d) = self.param_of_point(p)?;
        Ok((self.uv_of(t, x), d))
    }
    /// The 3D point of a flat point.
    ///
    /// # Errors
    /// As [`Development::param_of_flat`].
    pub fn point_of_flat(&self, uv: [f64; 2]) -> Result<[f64; 3]> {
        let [t, x] = self.param_of_flat(uv, None)?;
        Ok(self.point(t, x))
    }

    /// The chord tolerance of outlines (option, or 1e-5 of the flat size).
    pub fn chord_tolerance(&self) -> f64 {
        self.options.chord_tol.filter(|v| *v > 0.0).unwrap_or(1e-5 * self.flat_size.max(1e-300))
    }

    /// A closed loop of the parameter plane mapped to the placed flat pattern, each
    /// edge sampled densely enough that the flat curve stays within `tol` of its
    /// chords (rulings map to straight segments and stay single segments).
    pub fn map_loop(&self, lp: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
        let n = lp.len();
        let mut out = Vec::new();
        for i in 0..n {
            self.map_edge(lp[i], lp[(i + 1) % n], tol, &mut out);
        }
        out.dedup_by(|a, b| dist2(*a, *b) <= 1e-14 * self.flat_size);
        while out.len() > 1 && dist2(out[0], out[out.len() - 1]) <= 1e-14 * self.flat_size {
            out.pop();
        }
        drop_collinear(&out, 1e-3 * tol)
    }
    /// An open polyline of the parameter plane mapped with the chord tolerance
    /// (end points included): markings and trims carried across.
    pub fn map_polyline(&self, pts: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for w in pts.windows(2) {
            self.map_edge(w[0], w[1], tol, &mut out);
        }
        if let Some(l) = pts.last() {
            out.push(self.uv_of(l[0], l[1]));
        }
        out
    }
    /// Pushes the flat images of the edge `a → b`, `a` included, `b` excluded.
    fn map_edge(&self, a: [f64; 2], b: [f64; 2], tol: f64, out: &mut Vec<[f64; 2]>) {
        let eval = |s: f64| self.uv_of(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]));
        let mut cuts = vec![0.0];
        if a[0] != b[0] {
            let (lo, hi) = (a[0].min(b[0]), a[0].max(b[0]));
            let mut inner: Vec<f64> = self.spans.iter().skip(1).map(|s| s.a).filter(|&t| t > lo && t < hi).map(|t| (t - a[0]) / (b[0] - a[0])).collect();
            inner.sort_by(f64::total_cmp);
            cuts.extend(inner);
        }
        cuts.push(1.0);
        let limit = out.len() + REFINE_BUDGET;
        for w in cuts.windows(2) {
            let (s0, s1) = (w[0], w[1]);
            // at least four pieces where t varies, so that a wiggle is not missed
            let k = if a[0] != b[0] { 4 } else { 1 };
            for j in 0..k {
                let (u0, u1) = (s0 + (s1 - s0) * j as f64 / k as f64, s0 + (s1 - s0) * (j + 1) as f64 / k as f64);
                refine(&eval, u0, eval(u0), u1, eval(u1), tol, 0, limit, out);
            }
        }
    }

    /// The outline of the region (counter-clockwise, placed).
    pub fn outline(&self) -> Vec<[f64; 2]> {
        let mut o = self.map_loop(&self.region.outer, self.chord_tolerance());
        if signed_area(&o) < 0.0 {
            o.reverse();
        }
        o
    }
    fn refresh_coarse(&mut self) {
        let mut v = Vec::new();
        let l = &self.region.outer;
        for i in 0..l.len() {
            let (a, b) = (l[i], l[(i + 1) % l.len()]);
            for k in 0..16 {
                let s = k as f64 / 16.0;
                v.push(self.eval_intrinsic(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])).0);
            }
        }
        let (lo, hi) = bounds(&v);
        self.flat_size = dist2(lo, hi);
        self.coarse = Arc::new(v);
    }
    /// The holes (clockwise, placed).
    pub fn holes(&self) -> Vec<Vec<[f64; 2]>> {
        let tol = self.chord_tolerance();
        self.region
            .holes
            .iter()
            .map(|h| {
                let mut m = self.map_loop(h, tol);
                if signed_area(&m) > 0.0 {
                    m.reverse();
                }
                m
            })
            .collect()
    }
    /// The flat segments of the ruling `t` inside the region.
    pub fn ruling_segments(&self, t: f64) -> Vec<[[f64; 2]; 2]> {
        self.region.x_intervals(t).into_iter().map(|(a, b)| [self.uv_of(t, a), self.uv_of(t, b)]).collect()
    }
    /// The bend lines chosen in the options.
    pub fn bend_lines(&self) -> Vec<[[f64; 2]; 2]> {
        let (t0, t1) = self.region.t_range();
        let ts: Vec<f64> = match &self.options.bend_lines {
            BendLines::None => Vec::new(),
            BendLines::Knots => self.surface.breaks(),
            BendLines::At(v) => v.clone(),
            BendLines::Uniform(n) => (1..=*n).map(|k| t0 + (t1 - t0) * k as f64 / (*n + 1) as f64).collect(),
        };
        ts.into_iter().filter(|t| *t > t0 && *t < t1).flat_map(|t| self.ruling_segments(t)).collect()
    }
    /// The flat piece: outline, holes, bend lines, label.
    pub fn flat_piece(&self) -> FlatPiece {
        FlatPiece {
            outline: self.outline(),
            holes: self.holes(),
            bend_lines: self.bend_lines(),
            label: self.options.label.clone(),
            exact_arcs: false,
            markings: Vec::new(),
        }
    }
    /// A one-piece flat pattern.
    pub fn pattern(&self, unit: LengthUnit) -> FlatPattern {
        FlatPattern { pieces: vec![self.flat_piece()], unit }
    }

    /// True if the flat Jacobian `det(F_t, F_x)` takes both signs in the region:
    /// the curve of regression crosses it and the development folds.
    pub fn folds(&self) -> bool {
        let (t0, t1) = self.region.t_range();
        let mut ts: Vec<f64> = Vec::new();
        for s in self.spans.iter() {
            let (a, b) = (s.a.max(t0), s.b.min(t1));
            if b > a {
                ts.extend((0..=8).map(|k| a + (b - a) * (k as f64 + 0.5) / 9.0));
            }
        }
        let mut dets = Vec::new();
        for t in ts {
            for (a, b) in self.region.x_intervals(t) {
                for x in [a, 0.5 * (a + b), b] {
                    let (_, ft, fx) = self.eval_intrinsic(t, x);
                    dets.push(cross2(ft, fx));
                }
            }
        }
        let m = dets.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let pos = dets.iter().any(|d| *d > 1e-9 * m);
        let neg = dets.iter().any(|d| *d < -1e-9 * m);
        pos && neg
    }

    /// The isometry check with default options.
    pub fn report(&self) -> DevelopReport {
        self.report_with(&ReportOptions::default())
    }

    /// The fractions `s ∈ [0, 1]` of the parameter segment `p0 → p1` at which it
    /// crosses a span break of the surface (a knot in `t`), with 0 and 1, ascending:
    /// the pieces on which an integrand along the segment is smooth.
    fn span_cuts(&self, p0: [f64; 2], p1: [f64; 2]) -> Vec<f64> {
        let d = sub2(p1, p0);
        let mut cuts = vec![0.0];
        if d[0] != 0.0 {
            let (lo, hi) = (p0[0].min(p1[0]), p0[0].max(p1[0]));
            let mut inner: Vec<f64> = self.spans.iter().skip(1).map(|s| s.a).filter(|&t| t > lo && t < hi).map(|t| (t - p0[0]) / d[0]).collect();
            inner.sort_by(f64::total_cmp);
            cuts.extend(inner);
        }
        cuts.push(1.0);
        cuts
    }

    /// Lengths of the parameter segment `p0 → p1` on the surface and in the plane.
    fn segment_lengths(&self, p0: [f64; 2], p1: [f64; 2], rel_tol: f64) -> (f64, f64) {
        let d = sub2(p1, p0);
        let cuts = self.span_cuts(p0, p1);
        let at = |s: f64| [p0[0] + s * d[0], p0[1] + s * d[1]];
        let chord = norm(sub(self.point(p1[0], p1[1]), self.point(p0[0], p0[1]))).max(1e-300);
        let p3 = self.point(p0[0], p0[1]);
        let at_one_point = || [0.25, 0.5, 0.75].iter().all(|&s| norm(sub(self.point(at(s)[0], at(s)[1]), p3)) <= 1e-12 * self.scale3);
        if chord <= 1e-12 * self.scale3 && at_one_point() {
            // a segment at one point in space (a cone's apex, s = 0 of its patch; not
            // a closed curve, whose ends meet too): no length to measure a relative
            // error of; its flat image is one point too
            let (f0, f1) = (self.eval_intrinsic(p0[0], p0[1]).0, self.eval_intrinsic(p1[0], p1[1]).0);
            return (chord, norm2(sub2(f1, f0)));
        }
        let tol = rel_tol * chord / (cuts.len() - 1) as f64;
        let (mut l3, mut lf) = (0.0, 0.0);
        for w in cuts.windows(2) {
            let mut s3 = |s: f64| {
                let [t, x] = at(s);
                let f = self.surface.frame(self.clamp_t(t), x);
                norm(axpy(scale(f.point_dt, d[0]), d[1], f.ruling))
            };
            l3 += cheb::adaptive(&mut s3, w[0], w[1], tol).0;
            let mut sf = |s: f64| {
                let [t, x] = at(s);
                let (_, ft, fx) = self.eval_intrinsic(t, x);
                norm2([ft[0] * d[0] + fx[0] * d[1], ft[1] * d[0] + fx[1] * d[1]])
            };
            lf += cheb::adaptive(&mut sf, w[0], w[1], tol).0;
        }
        (l3, lf)
    }

    /// `∫∫ |X_t × X_x| dt dx` over the region. At fixed `t` the integrand is the norm
    /// of a vector linear in `x`; its inner integral is split at the minimum of that
    /// norm (where it has a kink if the curve of regression crosses), then the outer
    /// integral is adaptive between breaks and vertex parameters.
    pub fn area_3d(&self, rel_tol: f64) -> (f64, f64) {
        let (t0, t1) = self.region.t_range();
        let mut cuts: Vec<f64> = self.region.loops().flatten().map(|p| p[0]).collect();
        cuts.extend(self.spans.iter().map(|s| s.a).filter(|&t| t > t0 && t < t1));
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let inner = |t: f64| -> f64 {
            let f = self.surface.frame(t, self.x0);
            let v0 = cross(f.point_dt, f.ruling);
            let v1 = cross(f.ruling_dt, f.ruling);
            let nv = |x: f64| norm(axpy(v0, x - self.x0, v1));
            let v11 = dot(v1, v1);
            let xm = if v11 > 0.0 { self.x0 - dot(v0, v1) / v11 } else { f64::NAN };
            let mut s = 0.0;
            for (a, b) in self.region.x_intervals(t) {
                if xm > a && xm < b {
                    s += cheb::gauss8(&mut |x: f64| nv(x), a, xm) + cheb::gauss8(&mut |x: f64| nv(x), xm, b);
                } else {
                    s += cheb::gauss8(&mut |x: f64| nv(x), a, b);
                }
            }
            s
        };
        let rough = (t1 - t0) * inner(0.5 * (t0 + t1)).abs().max(1e-300);
        let tol = rel_tol * rough / cuts.len().max(1) as f64;
        // windows integrated in parallel, summed in order (the same sum as in series)
        use rayon::prelude::*;
        let parts: Vec<(f64, f64)> = cuts.par_windows(2).with_min_len(8).map(|w| cheb::adaptive(&mut |t: f64| inner(t), w[0], w[1], tol)).collect();
        let (mut area, mut err) = (0.0, 0.0);
        for (v, e) in parts {
            area += v;
            err += e;
        }
        (area, err)
    }

    /// `½∮ (u dv − v du)` over the region's loops through the computed flat map
    /// (outer minus holes, each in absolute value), by adaptive Gauss–Legendre.
    pub fn area_flat(&self, rel_tol: f64) -> f64 {
        let green = |l: &Vec<[f64; 2]>| -> f64 {
            let c = self.eval_intrinsic(l[0][0], l[0][1]).0;
            let n = l.len();
            // edges integrated in parallel, the pieces summed in order (the same sum as in series)
            use rayon::prelude::*;
            let per_edge: Vec<Vec<f64>> = (0..n)
                .into_par_iter()
                .with_min_len(16)
                .map(|i| {
                    let (p0, p1) = (l[i], l[(i + 1) % n]);
                    let d = sub2(p1, p0);
                    let cuts = self.span_cuts(p0, p1);
                    let mut f = |s: f64| {
                        let (pt, ft, fx) = self.eval_intrinsic(p0[0] + s * d[0], p0[1] + s * d[1]);
                        let dp = [ft[0] * d[0] + fx[0] * d[1], ft[1] * d[0] + fx[1] * d[1]];
                        0.5 * cross2(sub2(pt, c), dp)
                    };
                    let rough = self.flat_size.max(1e-300).powi(2);
                    cuts.windows(2).map(|w| cheb::adaptive(&mut f, w[0], w[1], rel_tol * rough / n as f64).0).collect()
                })
                .collect();
            let mut total = 0.0;
            for v in per_edge.into_iter().flatten() {
                total += v;
            }
            total
        };
        let outer = green(&self.region.outer).abs();
        outer - self.region.holes.iter().map(|h| green(h).abs()).sum::<f64>()
    }

    /// The isometry check: lengths of the boundary edges, of ruling segments and of
    /// short segments between random nearby points, 3D against flat; the areas; the
    /// integration estimate.
    pub fn report_with(&self, o: &ReportOptions) -> DevelopReport {
        use rayon::prelude::*;
        let tol = o.rel_tol;
        // the edges are independent: measured in parallel, combined in order
        let edges: Vec<([f64; 2], [f64; 2])> = self.region.loops().flat_map(|l| (0..l.len()).map(move |i| (l[i], l[(i + 1) % l.len()]))).collect();
        let errs: Vec<f64> = edges
            .par_iter()
            .with_min_len(16)
            .map(|&(a, b)| {
                let (l3, lf) = self.segment_lengths(a, b, tol);
                // (an edge at one point, a cone's apex: its flat image's length
                // against the surface's size)
                if l3 <= 1e-12 * self.scale3 {
                    lf / self.scale3
                } else {
                    rel_err(lf, l3)
                }
            })
            .collect();
        let boundary = errs.into_iter().fold(0.0f64, f64::max);
        let (t0, t1) = self.region.t_range();
        let mut ts: Vec<f64> = (1..=o.rulings).map(|k| t0 + (t1 - t0) * k as f64 / (o.rulings + 1) as f64).collect();
        ts.extend(self.surface.breaks().into_iter().filter(|t| *t > t0 && *t < t1));
        let mut ruling = 0.0f64;
        for t in ts {
            for (a, b) in self.region.x_intervals(t) {
                let l3 = norm(sub(self.point(t, b), self.point(t, a)));
                let lf = dist2(self.uv_of(t, b), self.uv_of(t, a));
                ruling = ruling.max(rel_err(lf, l3));
            }
        }
        let (x0, x1) = self.region.x_range();
        let mut rng = SplitMix(o.seed);
        let mut pair = 0.0f64;
        let (mut found, mut tries) = (0, 0);
        while found < o.pairs && tries < 200 * o.pairs.max(1) {
            tries += 1;
            let p = [t0 + (t1 - t0) * rng.next(), x0 + (x1 - x0) * rng.next()];
            let ang = std::f64::consts::TAU * rng.next();
            let q = [p[0] + o.pair_length_rel * (t1 - t0) * ang.cos(), p[1] + o.pair_length_rel * (x1 - x0) * ang.sin()];
            let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            if !(self.region.contains(p[0], p[1]) && self.region.contains(q[0], q[1]) && self.region.contains(m[0], m[1])) {
                continue;
            }
            found += 1;
            let (l3, lf) = self.segment_lengths(p, q, tol);
            pair = pair.max(rel_err(lf, l3));
        }
        let (area_3d, _) = self.area_3d(tol);
        let area_flat = self.area_flat(tol);
        DevelopReport {
            max_length_error_rel: boundary.max(ruling).max(pair),
            max_boundary_error_rel: boundary,
            max_ruling_error_rel: ruling,
            max_pair_error_rel: pair,
            area_3d,
            area_flat,
            area_error_rel: rel_err(area_flat, area_3d),
            estimated_integration_error: self.estimated_error(),
            folds: self.folds(),
        }
    }
}

fn check_region(region: &Region, (d0, d1): (f64, f64)) -> Result<()> {
    let (t0, t1) = region.t_range();
    let slack = 1e-12 * (d1 - d0);
    if t0 < d0 - slack || t1 > d1 + slack {
        return Err(Error::Geometry(format!("region t in [{t0}, {t1}] leaves the surface's domain [{d0}, {d1}]")));
    }
    Ok(())
}

/// A length scale of the surface: directrix length plus ruling extent.
fn length_scale(s: &dyn Ruled, (d0, d1): (f64, f64), x0: f64, (xa, xb): (f64, f64)) -> f64 {
    let n = 64;
    let mut len = 0.0;
    let mut rmax = 0.0f64;
    for k in 0..n {
        let t = d0 + (d1 - d0) * (k as f64 + 0.5) / n as f64;
        let f = s.frame(t, x0);
        len += norm(f.point_dt) * (d1 - d0) / n as f64;
        rmax = rmax.max(norm(f.ruling));
    }
    let s = len + rmax * ((xb - xa).abs() + (xa - x0).abs().max((xb - x0).abs()));
    if s.is_finite() && s > 0.0 {
        s
    } else {
        1.0
    }
}

/// Integrands at `t`: turning rate `ω = det(N, r, r')/|r|²` and `P' = a e₁ + b e₂`.
fn integrand(s: &dyn Ruled, t: f64, x0: f64, scale3: f64, width: f64) -> Result<(f64, f64, f64)> {
    let f = s.frame(t, x0);
    let lr = norm(f.ruling);
    let vals = [f.point, f.point_dt, f.ruling, f.ruling_dt, f.normal];
    if !(lr > 0.0) || vals.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::Geometry(format!("ruling direction vanishes or the frame is not finite at t = {t}")));
    }
    let e1 = scale(f.ruling, 1.0 / lr);
    let e2 = cross(f.normal, e1);
    let omega = dot(f.normal, cross(f.ruling, f.ruling_dt)) / (lr * lr);
    let a = dot(f.point_dt, e1);
    let b = dot(f.point_dt, e2);
    let defect = [
        (norm(f.normal) - 1.0).abs(),
        dot(f.normal, e1).abs(),
        dot(f.normal, f.ruling_dt).abs() / norm(f.ruling_dt).max(lr / width),
        dot(f.normal, f.point_dt).abs() / norm(f.point_dt).max(scale3 / width),
    ]
    .into_iter()
    .fold(0.0f64, f64::max);
    if defect > CONTRACT_TOL {
        return Err(Error::NotDevelopable {
            tolerance: CONTRACT_TOL,
            deviation: defect,
            location: format!("t = {t}: the normal is not orthogonal to the ruling, its derivative and X_t"),
            // (a relative defect: no length)
            unit: String::new(),
        });
    }
    Ok((omega, a, b))
}

type Integrated = (Vec<Span>, f64, f64, bool);

/// Adaptive Clenshaw–Curtis integration of `φ` and `p` over the cuts (knot spans).
fn integrate(s: &dyn Ruled, x0: f64, cuts: &[f64], rel_tol: f64, scale3: f64, (d0, d1): (f64, f64)) -> Result<Integrated> {
    let width = d1 - d0;
    let tol_phi = rel_tol / width;
    let tol_p = rel_tol * scale3 / width;
    let nodes = cheb::nodes();
    let mut queue: VecDeque<(f64, f64, usize)> = cuts.windows(2).filter(|w| w[1] > w[0]).map(|w| (w[0], w[1], 0)).collect();
    let (mut phi_a, mut p_a) = (0.0, [0.0, 0.0]);
    let (mut est_phi, mut est_p, mut converged) = (0.0, 0.0, true);
    let mut spans = Vec::new();
    while let Some((a, b, depth)) = queue.pop_front() {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let mut om = Vec::with_capacity(nodes.len());
        let mut ab = Vec::with_capacity(nodes.len());
        for tau in nodes {
            let (o, pa, pb) = integrand(s, mid + half * tau, x0, scale3, width)?;
            om.push(o);
            ab.push((pa, pb));
        }
        let dphi = cheb::coeffs(&om);
        let mut phi = cheb::integrate(&dphi, half);
        phi[0] += phi_a;
        let mut pu = Vec::with_capacity(nodes.len());
        let mut pv = Vec::with_capacity(nodes.len());
        for (tau, (pa, pb)) in nodes.iter().zip(&ab) {
            let (sn, cs) = cheb::eval(&phi, *tau).sin_cos();
            pu.push(pa * cs - pb * sn);
            pv.push(pa * sn + pb * cs);
        }
        let dp = [cheb::coeffs(&pu), cheb::coeffs(&pv)];
        let e_phi = half * cheb::tail(&dphi);
        let e_p = half * (cheb::tail(&dp[0]) + cheb::tail(&dp[1]));
        let ok = e_phi <= tol_phi * (b - a) && e_p <= tol_p * (b - a);
        let stop = depth >= MAX_DEPTH || (b - a) <= 1e-12 * width || spans.len() + queue.len() >= MAX_SPANS;
        if !ok && !stop {
            queue.push_front((mid, b, depth + 1));
            queue.push_front((a, mid, depth + 1));
            continue;
        }
        converged &= ok;
        let mut p = [cheb::integrate(&dp[0], half), cheb::integrate(&dp[1], half)];
        p[0][0] += p_a[0];
        p[1][0] += p_a[1];
        phi_a = cheb::value_at_one(&phi);
        p_a = [cheb::value_at_one(&p[0]), cheb::value_at_one(&p[1])];
        est_phi += e_phi;
        est_p += e_p;
        spans.push(Span { a, b, phi, dphi, p, dp });
    }
    Ok((spans, est_phi, est_p, converged))
}

/// Removes vertices of a closed polygon that lie within `eps` of the chord
/// joining the kept neighbours (every dropped vertex is checked against its chord).
fn drop_collinear(p: &[[f64; 2]], eps: f64) -> Vec<[f64; 2]> {
    let n = p.len();
    if n < 4 {
        return p.to_vec();
    }
    // start at the vertex farthest from the first one's neighbours' chord: a corner
    let start = (0..n)
        .max_by(|&i, &j| {
            let d = |k: usize| dist_point_segment(p[k], p[(k + n - 1) % n], p[(k + 1) % n]).0;
            d(i).total_cmp(&d(j))
        })
        .unwrap_or(0);
    let q: Vec<[f64; 2]> = (0..=n).map(|k| p[(start + k) % n]).collect();
    let mut out = vec![q[0]];
    let mut anchor = 0;
    let mut sleeve = Sleeve::new(q[0], eps);
    let mut j = 1;
    while j < n {
        // can the chord anchor → j + 1 replace the vertices anchor + 1 ..= j? The
        // sleeve answers yes in O(1) where that is certain; else every vertex is
        // checked (so the answer is always that of the full check)
        sleeve.add(q[j]);
        let ok = sleeve.surely_within(q[j + 1]) || (anchor + 1..=j).all(|k| dist_point_segment(q[k], q[anchor], q[j + 1]).0 <= eps);
        if !ok {
            out.push(q[j]);
            anchor = j;
            sleeve = Sleeve::new(q[j], eps);
        }
        j += 1;
    }
    if out.len() >= 3 {
        out
    } else {
        p.to_vec()
    }
}

/// The directions from an anchor `a` along which a chord passes within `eps/2` of
/// every point added so far: the intersection of one angular interval per point
/// (half-width `asin(eps / 2r)` at distance `r`; points within `eps/2` of `a` need
/// none). A chord `a → e` whose direction lies inside (with a margin) and that
/// reaches as far as the farthest point keeps every point within `eps/2` of it, so
/// well within `eps` whatever the rounding: a conservative test, O(1) per point,
/// that spares long straight runs the quadratic check.
struct Sleeve {
    a: [f64; 2],
    eps: f64,
    theta0: Option<f64>,
    lo: f64,
    hi: f64,
    rmax: f64,
}

impl Sleeve {
    fn new(a: [f64; 2], eps: f64) -> Self {
        Sleeve { a, eps, theta0: None, lo: f64::NEG_INFINITY, hi: f64::INFINITY, rmax: 0.0 }
    }
    fn rel(&self, theta: f64, t0: f64) -> f64 {
        let pi = std::f64::consts::PI;
        let mut d = theta - t0;
        if d > pi {
            d -= 2.0 * pi;
        } else if d < -pi {
            d += 2.0 * pi;
        }
        d
    }
    fn add(&mut self, p: [f64; 2]) {
        let d = sub2(p, self.a);
        let r = norm2(d);
        self.rmax = self.rmax.max(r);
        let half = 0.5 * self.eps;
        if !(r > half) {
            // NaN lands here too; `rmax` then refuses every chord
            if r.is_nan() {
                self.rmax = f64::NAN;
            }
            return;
        }
        let th = d[1].atan2(d[0]);
        let t0 = *self.theta0.get_or_insert(th);
        let rel = self.rel(th, t0);
        let w = (half / r).asin();
        self.lo = self.lo.max(rel - w);
        self.hi = self.hi.min(rel + w);
    }
    fn surely_within(&self, e: [f64; 2]) -> bool {
        let d = sub2(e, self.a);
        let l = norm2(d);
        if !(self.rmax <= l && l > 0.0) {
            return false;
        }
        match self.theta0 {
            None => true,
            Some(t0) => {
                let rel = self.rel(d[1].atan2(d[0]), t0);
                let margin = 1e-12;
                self.hi - self.lo > 2.0 * margin && rel >= self.lo + margin && rel <= self.hi - margin
            }
        }
    }
}

/// Points one edge's refinement may add: a curve that needs more is not smooth at
/// the chord tolerance (a fold, a NaN), and sampling it finer would not help.
const REFINE_BUDGET: usize = 1 << 16;

/// Recursive chord refinement of `eval` on `[s0, s1]`; pushes `f0` and interior
/// points, stopping where the chords are within `tol`, at depth 30, or once `out`
/// holds `limit` points (then the rest of the edge keeps its coarser chords).
#[allow(clippy::too_many_arguments)]
fn refine<E: Fn(f64) -> [f64; 2]>(eval: &E, s0: f64, f0: [f64; 2], s1: f64, f1: [f64; 2], tol: f64, depth: usize, limit: usize, out: &mut Vec<[f64; 2]>) {
    let sm = 0.5 * (s0 + s1);
    let fm = eval(sm);
    let dev = [0.25, 0.75].iter().map(|q| dist_point_segment(eval(s0 + q * (s1 - s0)), f0, f1).0).fold(dist_point_segment(fm, f0, f1).0, f64::max);
    // `!(dev > tol)` also stops on NaN
    if !(dev > tol) || depth >= 30 || out.len() >= limit {
        out.push(f0);
        return;
    }
    refine(eval, s0, f0, sm, fm, tol, depth + 1, limit, out);
    refine(eval, sm, fm, s1, f1, tol, depth + 1, limit, out);
}

/// Root of `f` in `[a, b]` with `f(a)·f(b) < 0`: Illinois regula falsi, with a
/// bisection step whenever three steps failed to halve the bracket.
pub(crate) fn bracketed_root<F: Fn(f64) -> f64>(f: &F, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64) -> f64 {
    let mut width = (b - a).abs();
    for it in 0..300 {
        let mut c = b - fb * (b - a) / (fb - fa);
        if it % 3 == 2 {
            if (b - a).abs() > 0.5 * width {
                c = 0.5 * (a + b);
            }
            width = (b - a).abs();
        }
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if fc * fb < 0.0 {
            a = b;
            fa = fb;
        } else {
            fa *= 0.5;
        }
        b = c;
        fb = fc;
        if (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300) {
            break;
        }
    }
    b
}

/// SplitMix64, for reproducible sampling.
pub(crate) struct SplitMix(pub(crate) u64);
impl SplitMix {
    /// Uniform in `[0, 1)`.
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
