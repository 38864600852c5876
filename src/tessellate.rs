//! Tessellating fitted faces: the triangles of `surface.glb` and `surface.obj`, made
//! from the fits to a chord tolerance δ, never from the input's sampling.
//!
//! **Planar faces.** The outline and holes, thinned where they are dense (a vertex
//! goes when it lies within δ of the chord of its kept neighbours, Douglas–Peucker),
//! are triangulated by a constrained Delaunay triangulation (spade) in the face's
//! plane; the triangles inside (even–odd across the loops) are kept. Their area is
//! the thinned polygon's exactly.
//!
//! **Ruled faces.** A type-(3) surface in its local frame is (MATH.md §2)
//!
//! ```text
//! X(t, x) = (x, −(u₀' + u₁'x), (u₀ − t u₀') + (u₁ − t u₁')x),
//! ```
//!
//! straight along `x` (the rulings), so only `t` needs sampling. With
//! `w = u₀'' + u₁''x`,
//!
//! ```text
//! ∂X/∂t = −w (0, 1, t),   ∂²X/∂t∂x = −u₁'' (0, 1, t),   ∂²X/∂x² = 0,
//! ∂²X/∂t² = −w' (0, 1, t) − w (0, 0, 1),
//! ```
//!
//! and `(0, 1, t)` is tangent (it is orthogonal to the normal `(u₁, t, −1)`). So the
//! only second derivative with a normal part is `∂²X/∂t²`, whose normal part is
//! `w / √(1 + t² + u₁²)`. A triangle with its vertices in the strip `tᵢ ≤ t ≤ tᵢ₊₁`
//! of width `h` is the linear interpolant of `X` there, whose distance from the
//! surface is at most (to second order)
//!
//! ```text
//! e ≤ h²/8 · max |u₀'' + u₁''x| / √(1 + t² + u₁²)
//! ```
//!
//! over the strip (the interpolation error `½ Σ λᵢλⱼ ∂²X(eᵢⱼ, eᵢⱼ)` of a triangle with
//! edge vectors `eᵢⱼ`, with `Δt ≤ h` on every edge). The rulings `tᵢ` are the knots
//! inside the face's `t`-range, and each knot span is cut into equal strips of width
//! `h ≤ √(8δ / M)`, `M` that maximum over the span (for a cubic, `u''` is linear on a
//! span, so `|w|` is largest at its ends and at the region's extreme `x`). The trim
//! polygon in `(t, x)` is thinned where it is dense: a vertex goes when its point
//! lies within δ of the surface point of the parameter segment between its kept
//! neighbours (at the foot of its point on their chord). Each ruling `t = tᵢ` is
//! clipped to the polygon (even–odd on its crossings); the polygon's edges are split
//! at the crossings, and the polygon with the clipped rulings as constraints is
//! triangulated by a constrained Delaunay triangulation in `(c·t, x)`, `c` the face's
//! typical `|∂X/∂t|` (so that triangles are well shaped on the surface). No triangle
//! crosses a ruling, so each lies in one strip. Every vertex is evaluated on the
//! fitted surface, with its normal and its place in the development (texture
//! coordinates), exactly as the fit's own evaluation gives them.
use crate::develop::{Development, PlanarDevelopment};
use crate::dual::{cross3, dot3, norm3, sub3, DevelopableType3};
use crate::geom::dist_to_segment;
use crate::segment::Frame;

/// One face's triangles: positions, unit normals, texture coordinates (the flat
/// development) and, for a ruled face, each vertex's surface parameters `(t, x)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceMesh {
    /// vertex positions (world)
    pub positions: Vec<[f64; 3]>,
    /// unit normals, oriented as the face's samples
    pub normals: Vec<[f64; 3]>,
    /// flat development of each vertex (`[0, 0]` without a development)
    pub uvs: Vec<[f64; 2]>,
    /// `(t, x)` of each vertex on a ruled face (empty for a planar face)
    pub params: Vec<[f64; 2]>,
    /// triangles, counter-clockwise about the normals
    pub triangles: Vec<[u32; 3]>,
}

impl FaceMesh {
    /// Sum of the triangles' areas.
    pub fn area(&self) -> f64 {
        self.triangles.iter().map(|t| tri_area(&self.positions, t)).sum()
    }
}

fn tri_area(p: &[[f64; 3]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|i| p[i as usize]);
    0.5 * norm3(cross3(sub3(b, a), sub3(c, a)))
}

/// A fitted ruled face ready to be evaluated: the type-(3) surface in its local
/// frame, the frame, its development (for texture coordinates) and the side its
/// normals point to.
#[derive(Clone, Copy)]
pub struct RuledFace<'a> {
    /// the surface in the local frame
    pub surface: &'a DevelopableType3,
    /// local → world
    pub frame: &'a Frame,
    /// the face's development (texture coordinates), if it has one
    pub development: Option<&'a Development>,
    /// normals are `−(u₁, t, −1)/|·|` (in the frame) when true, `+` otherwise
    pub flip: bool,
}

impl RuledFace<'_> {
    /// Point, unit normal and flat point at `(t, x)` from one evaluation of
    /// `(u, u', u'')` (the span searched from `hint`, updated): the ruling
    /// `X(t, x)`, the normal `±(u₁, t, −1)/√(1 + t² + u₁²)`, and the development's
    /// point for the ruling length `|r|`, `r = (1, −u₁', u₁ − t u₁')`.
    pub fn eval(&self, t: f64, x: f64, hint: &mut usize) -> ([f64; 3], [f64; 3], [f64; 2]) {
        let (a, b, span) = self.surface.ders2_fast(t, *hint);
        *hint = span;
        let f = self.frame;
        let p = f.to_world([x, -(a[1] + b[1] * x), (a[0] - t * a[1]) + (b[0] - t * b[1]) * x]);
        let nl = (b[0] * b[0] + t * t + 1.0).sqrt();
        let sgn = if self.flip { -1.0 } else { 1.0 };
        let n = [sgn * b[0] / nl, sgn * t / nl, -sgn / nl];
        let nw = [0, 1, 2].map(|k| f.axes[0][k] * n[0] + f.axes[1][k] * n[1] + f.axes[2][k] * n[2]);
        let r = [1.0, -b[1], b[0] - t * b[1]];
        let uv = self.development.map_or([0.0, 0.0], |d| d.uv_of_with_ruling_length(t, x, norm3(r)));
        (p, nw, uv)
    }

    /// The world point `X(t, x)`.
    fn point(&self, t: f64, x: f64, hint: &mut usize) -> [f64; 3] {
        let (a, b, span) = self.surface.ders2_fast(t, *hint);
        *hint = span;
        self.frame.to_world([x, -(a[1] + b[1] * x), (a[0] - t * a[1]) + (b[0] - t * b[1]) * x])
    }

    /// `|u₀'' + u₁''x| / √(1 + t² + u₁²)` at `t`, largest over `x ∈ {x₀, x₁}`: the
    /// normal curvature term of `∂²X/∂t²` (module docs).
    fn bend(&self, t: f64, x0: f64, x1: f64, hint: &mut usize) -> f64 {
        let (a, b, span) = self.surface.ders2_fast(t, *hint);
        *hint = span;
        let nl = (1.0 + t * t + b[0] * b[0]).sqrt();
        (a[2] + b[2] * x0).abs().max((a[2] + b[2] * x1).abs()) / nl
    }

    /// `|∂X/∂t| = |u₀'' + u₁''x| √(1 + t²)` at `(t, x)`.
    fn speed(&self, t: f64, x: f64, hint: &mut usize) -> f64 {
        let (a, b, span) = self.surface.ders2_fast(t, *hint);
        *hint = span;
        (a[2] + b[2] * x).abs() * (1.0 + t * t).sqrt()
    }
}

/// Most strips a knot span is cut into, and most rulings a face gets (a bound for
/// degenerate fits; a fit within any sane tolerance needs far fewer).
const MAX_STRIPS_PER_SPAN: usize = 4096;
const MAX_RULINGS: usize = 1 << 16;

/// The rulings `t` strictly inside `(t_lo, t_hi)` between which the surface lies
/// within `chord_tol` of its chords over `x ∈ [x0, x1]` (module docs): the knots,
/// and each knot span cut into equal strips of width `h ≤ √(8δ / M)`. Sorted.
pub fn ruling_parameters(face: &RuledFace, t_lo: f64, t_hi: f64, x0: f64, x1: f64, chord_tol: f64) -> Vec<f64> {
    if !(t_hi > t_lo) || !(chord_tol > 0.0) {
        return Vec::new();
    }
    let sp = face.surface.space();
    let mut breaks = vec![t_lo];
    breaks.extend(sp.interior_breaks().into_iter().map(|(k, _)| k).filter(|&k| k > t_lo && k < t_hi));
    breaks.push(t_hi);
    // samples per span for the maximum: the ends suffice for a cubic (w linear in t),
    // a few inside for 1/|N| and other degrees
    let inner = if sp.degree() <= 3 { 3 } else { 8 };
    let mut hint = usize::MAX;
    let mut out = Vec::new();
    for (i, w) in breaks.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        if i > 0 {
            out.push(a);
        }
        let len = b - a;
        if !(len > 0.0) {
            continue;
        }
        let m = (0..=inner + 1).map(|k| face.bend(a + len * k as f64 / (inner + 1) as f64, x0, x1, &mut hint)).fold(0.0f64, f64::max) * 1.25;
        let strips = if m > 0.0 && m.is_finite() {
            let h = (8.0 * chord_tol / m).sqrt();
            ((len / h).ceil() as usize).clamp(1, MAX_STRIPS_PER_SPAN)
        } else {
            1
        };
        out.extend((1..strips).map(|k| a + len * k as f64 / strips as f64));
        if out.len() > MAX_RULINGS {
            break;
        }
    }
    out.truncate(MAX_RULINGS);
    out
}

/// Douglas–Peucker thinning of a closed loop of `n` points: the indices kept
/// (ascending), every dropped point within `tol` of the boundary that replaces it,
/// as `err(a, b, v)` measures for the point `v` between kept `a` and `b`. Keeps at
/// least three points of a loop of three or more (the two farthest apart, as `far`
/// finds them from point 0, and the farthest from them on each side).
fn thin_loop(n: usize, tol: f64, far: impl Fn(usize) -> f64, err: impl Fn(usize, usize, usize) -> f64) -> Vec<usize> {
    thin_loop_keeping(n, tol, far, err, &[])
}

/// [`thin_loop`] keeping the points `fixed` too, each chain between kept points
/// thinned on its own (a cone's apex, two points of the trim at one point in space).
fn thin_loop_keeping(n: usize, tol: f64, far: impl Fn(usize) -> f64, err: impl Fn(usize, usize, usize) -> f64, fixed: &[usize]) -> Vec<usize> {
    if n <= 3 {
        return (0..n).collect();
    }
    let i1 = (1..n).max_by(|&a, &b| far(a).total_cmp(&far(b))).unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[i1] = true;
    for &k in fixed.iter().filter(|&&k| k < n) {
        keep[k] = true;
    }
    // chains (a, b) with b > a in the loop's order (b = n stands for 0)
    let at = |k: usize| k % n;
    let mut ends: Vec<usize> = (0..n).filter(|&k| keep[k]).collect();
    ends.push(n);
    let chains: Vec<(usize, usize)> = ends.windows(2).map(|w| (w[0], w[1])).collect();
    for (a, b) in chains {
        let mut stack = vec![(a, b)];
        let mut first = fixed.is_empty();
        while let Some((a, b)) = stack.pop() {
            if b <= a + 1 {
                continue;
            }
            let (mut worst, mut wi) = (-1.0f64, a + 1);
            for v in a + 1..b {
                let e = err(at(a), at(b), at(v));
                if e > worst {
                    worst = e;
                    wi = v;
                }
            }
            // each side keeps its farthest point, so no loop collapses to a segment
            if worst > tol || first {
                keep[at(wi)] = true;
                stack.push((a, wi));
                stack.push((wi, b));
            }
            first = false;
        }
    }
    (0..n).filter(|&k| keep[k]).collect()
}

/// A ruled face's region loops `(t, x)` (outer first), thinned to `chord_tol` on the
/// surface: a vertex `v` between kept `a` and `b` goes when `X(v)` lies within the
/// tolerance of `X(a + s (b − a))`, `s` the foot of `X(v)` on the chord `X(a) X(b)`.
pub fn thin_ruled_loops(face: &RuledFace, loops: &[Vec<[f64; 2]>], chord_tol: f64) -> Vec<Vec<[f64; 2]>> {
    loops
        .iter()
        .map(|l| {
            let mut hint = usize::MAX;
            let p: Vec<[f64; 3]> = l.iter().map(|q| face.point(q[0], q[1], &mut hint)).collect();
            let far = |k: usize| norm3(sub3(p[k], p[0]));
            let err = |a: usize, b: usize, v: usize| {
                let d = sub3(p[b], p[a]);
                let l2 = dot3(d, d);
                let s = if l2 > 0.0 { (dot3(sub3(p[v], p[a]), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
                let q = [l[a][0] + s * (l[b][0] - l[a][0]), l[a][1] + s * (l[b][1] - l[a][1])];
                let mut h = usize::MAX;
                norm3(sub3(p[v], face.point(q[0], q[1], &mut h)))
            };
            // two neighbours of the trim at one point in space (a cone's apex, where the
            // trim runs along s = 0) both stay: else an edge to the apex crosses the rulings
            let scale = p.iter().map(|q| norm3(sub3(q, p[0]))).fold(0.0f64, f64::max);
            let n = l.len();
            let fixed: Vec<usize> = (0..n)
                .filter(|&k| {
                    let j = (k + 1) % n;
                    l[k] != l[j] && norm3(sub3(p[k], p[j])) <= 1e-12 * scale
                })
                .flat_map(|k| [k, (k + 1) % n])
                .collect();
            thin_loop_keeping(n, chord_tol, far, err, &fixed).into_iter().map(|k| l[k]).collect()
        })
        .collect()
}

/// A spade vertex carrying its index into the caller's point list.
#[derive(Clone, Copy, Debug)]
struct CdtVertex {
    p: spade::Point2<f64>,
    id: u32,
}

impl spade::HasPosition for CdtVertex {
    type Scalar = f64;
    fn position(&self) -> spade::Point2<f64> {
        self.p
    }
}

/// Points in a plane and triangles over them.
pub type PlaneTriangles = (Vec<[f64; 2]>, Vec<[u32; 3]>);

/// Even–odd containment of `q` across all loops.
fn inside_loops(loops: &[Vec<[f64; 2]>], q: [f64; 2]) -> bool {
    loops.iter().fold(false, |inside, l| inside ^ crate::develop::point_in_polygon(l, q))
}

/// The triangulation of a polygon with holes (`loops`, outer first, points `[t, x]`)
/// cut by the lines `t = c` of `cuts` (sorted): the points (the loops' vertices, then
/// the cuts' crossings of the loop edges) and the triangles inside (even–odd),
/// counter-clockwise in `(t, x)`. The triangulation is made in `(scale·t, x)`. The
/// cuts are moved off the loops' vertices (by 1e-9 of the `t`-extent) so that each
/// crossing is inside an edge.
///
/// # Errors
/// A message when spade refuses a point (not finite).
pub fn triangulate_cut(loops: &[Vec<[f64; 2]>], cuts: &[f64], scale: f64) -> Result<PlaneTriangles, String> {
    let loops: Vec<&Vec<[f64; 2]>> = loops.iter().filter(|l| l.len() >= 3).collect();
    let all = || loops.iter().flat_map(|l| l.iter());
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in all() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if loops.is_empty() || !(hi[0] >= lo[0]) || !(hi[1] >= lo[1]) {
        return Ok((Vec::new(), Vec::new()));
    }
    // the cuts inside the t-extent, off the vertices
    let eps = 1e-9 * (hi[0] - lo[0]);
    let mut vt: Vec<f64> = all().map(|p| p[0]).collect();
    vt.sort_by(f64::total_cmp);
    let near_vertex = |c: f64| {
        let k = vt.partition_point(|&v| v < c - eps);
        k < vt.len() && vt[k] <= c + eps
    };
    let mut cs: Vec<f64> = Vec::with_capacity(cuts.len());
    for &c0 in cuts {
        let mut c = c0;
        for _ in 0..8 {
            if !near_vertex(c) {
                break;
            }
            c += 3.0 * eps;
        }
        if c > lo[0] && c < hi[0] && !near_vertex(c) {
            cs.push(c);
        }
    }
    cs.sort_by(f64::total_cmp);
    cs.dedup();
    // points: the loops' vertices, then the crossings; the loops with their crossings
    let mut pts: Vec<[f64; 2]> = all().copied().collect();
    let mut split_loops: Vec<Vec<u32>> = Vec::with_capacity(loops.len());
    let mut crossings: Vec<Vec<(f64, u32)>> = vec![Vec::new(); cs.len()];
    let mut base = 0u32;
    for l in &loops {
        let n = l.len();
        let mut idx = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = (l[i], l[(i + 1) % n]);
            idx.push(base + i as u32);
            if a[0] == b[0] {
                continue;
            }
            let (t0, t1) = (a[0].min(b[0]), a[0].max(b[0]));
            let (k0, k1) = (cs.partition_point(|&c| c <= t0), cs.partition_point(|&c| c < t1));
            let ks: Box<dyn Iterator<Item = usize>> = if b[0] > a[0] { Box::new(k0..k1) } else { Box::new((k0..k1).rev()) };
            for k in ks {
                let c = cs[k];
                let s = (c - a[0]) / (b[0] - a[0]);
                let x = a[1] + s * (b[1] - a[1]);
                let id = pts.len() as u32;
                pts.push([c, x]);
                idx.push(id);
                crossings[k].push((x, id));
            }
        }
        base += n as u32;
        split_loops.push(idx);
    }
    // constraints: the split loops' edges, then each cut's inside runs
    let mut edges: Vec<[usize; 2]> = Vec::new();
    for l in &split_loops {
        for i in 0..l.len() {
            edges.push([l[i] as usize, l[(i + 1) % l.len()] as usize]);
        }
    }
    let loop_edges = edges.len();
    for cr in &mut crossings {
        cr.sort_by(|a, b| a.0.total_cmp(&b.0));
        for pair in cr.chunks_exact(2) {
            if pair[1].0 > pair[0].0 && pair[0].1 != pair[1].1 {
                edges.push([pair[0].1 as usize, pair[1].1 as usize]);
            }
        }
    }
    // spade in normalised coordinates: (scale·t, x) about the middle, to a unit box
    let s = if scale > 0.0 && scale.is_finite() { scale } else { 1.0 };
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let ext = (s * (hi[0] - lo[0])).max(hi[1] - lo[1]);
    let ext = if ext > 0.0 { ext } else { 1.0 };
    let norm = |v: f64| if v.abs() < 1e-30 { 0.0 } else { v };
    let verts: Vec<CdtVertex> = pts
        .iter()
        .enumerate()
        .map(|(i, p)| CdtVertex { p: spade::Point2::new(norm(s * (p[0] - mid[0]) / ext), norm((p[1] - mid[1]) / ext)), id: i as u32 })
        .collect();
    let mut conflicts = 0usize;
    type Cdt = spade::ConstrainedDelaunayTriangulation<CdtVertex>;
    let cdt = Cdt::try_bulk_load_cdt(verts, edges.clone(), |_| conflicts += 1).map_err(|e| format!("{e:?}"))?;
    use spade::Triangulation;
    let mut tris = Vec::new();
    let all_loops: Vec<Vec<[f64; 2]>> = loops.iter().map(|l| l.to_vec()).collect();
    if conflicts == 0 && cdt.num_vertices() == pts.len() {
        // flood fill from the outside: crossing a loop edge flips inside/outside,
        // crossing a cut does not
        let key = |a: u32, b: u32| (a.min(b), a.max(b));
        let boundary: std::collections::HashSet<(u32, u32)> = edges[..loop_edges].iter().map(|e| key(e[0] as u32, e[1] as u32)).collect();
        let nf = cdt.num_all_faces();
        let mut state = vec![u8::MAX; nf];
        let mut queue = std::collections::VecDeque::new();
        // seeds: the faces on the convex hull, inside where the hull edge is a loop's
        for f in cdt.inner_faces() {
            for e in f.adjacent_edges() {
                if !e.rev().face().is_outer() {
                    continue;
                }
                let (a, b) = (e.from().data().id, e.to().data().id);
                let i = f.fix().index();
                if state[i] == u8::MAX {
                    state[i] = u8::from(boundary.contains(&key(a, b)));
                    queue.push_back(f.fix());
                }
            }
        }
        while let Some(fh) = queue.pop_front() {
            let f = cdt.face(fh);
            let s = state[fh.index()];
            for e in f.adjacent_edges() {
                let Some(g) = e.rev().face().as_inner() else { continue };
                let gi = g.fix().index();
                if state[gi] != u8::MAX {
                    continue;
                }
                let (a, b) = (e.from().data().id, e.to().data().id);
                state[gi] = if boundary.contains(&key(a, b)) { 1 - s } else { s };
                queue.push_back(g.fix());
            }
        }
        for f in cdt.inner_faces() {
            if state[f.fix().index()] == 1 {
                tris.push(f.vertices().map(|v| v.data().id));
            }
        }
    } else {
        // constraints that cross (a loop that touches itself): the centroid decides
        for f in cdt.inner_faces() {
            let ids = f.vertices().map(|v| v.data().id);
            let c = ids.iter().fold([0.0; 2], |c, &i| [c[0] + pts[i as usize][0] / 3.0, c[1] + pts[i as usize][1] / 3.0]);
            if inside_loops(&all_loops, c) {
                tris.push(ids);
            }
        }
    }
    // counter-clockwise in (t, x) (spade's faces are counter-clockwise in its own
    // coordinates, which keep the orientation)
    for t in &mut tris {
        let [a, b, c] = t.map(|i| pts[i as usize]);
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0.0 {
            t.swap(1, 2);
        }
    }
    Ok((pts, tris))
}

/// The vertices used by `tris`, renumbered in order of first use.
fn compact(n: usize, tris: &mut [[u32; 3]]) -> Vec<usize> {
    let mut map = vec![u32::MAX; n];
    let mut used = Vec::new();
    for t in tris.iter_mut() {
        for v in t.iter_mut() {
            let m = &mut map[*v as usize];
            if *m == u32::MAX {
                *m = used.len() as u32;
                used.push(*v as usize);
            }
            *v = *m;
        }
    }
    used
}

/// Orients each triangle counter-clockwise about its vertices' mean normal.
fn orient(mesh: &mut FaceMesh) {
    for t in &mut mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        let g = cross3(sub3(b, a), sub3(c, a));
        let n = t.iter().fold([0.0; 3], |s, &i| {
            let m = mesh.normals[i as usize];
            [s[0] + m[0], s[1] + m[1], s[2] + m[2]]
        });
        if dot3(g, n) < 0.0 {
            t.swap(1, 2);
        }
    }
}

/// The tessellation of a ruled face over its region `loops` (`(t, x)`, outer first,
/// then holes), to `chord_tol` (module docs): rulings by [`ruling_parameters`], the
/// loops thinned by [`thin_ruled_loops`], the region triangulated between the
/// rulings by [`triangulate_cut`], every vertex evaluated by [`RuledFace::eval`].
pub fn ruled_face(face: &RuledFace, loops: &[Vec<[f64; 2]>], chord_tol: f64) -> FaceMesh {
    let thinned = thin_ruled_loops(face, loops, chord_tol);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in thinned.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !(hi[0] >= lo[0] && hi[1] >= lo[1]) {
        return FaceMesh::default();
    }
    let cuts = ruling_parameters(face, lo[0], hi[0], lo[1], hi[1], chord_tol);
    // |∂X/∂t| across the face, for well-shaped triangles on the surface
    let mut hint = usize::MAX;
    let mut speeds: Vec<f64> = (0..=8)
        .flat_map(|i| (0..=2).map(move |j| (i, j)))
        .map(|(i, j)| face.speed(lo[0] + (hi[0] - lo[0]) * i as f64 / 8.0, lo[1] + (hi[1] - lo[1]) * j as f64 / 2.0, &mut hint))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    speeds.sort_by(f64::total_cmp);
    let scale = speeds.get(speeds.len() / 2).copied().unwrap_or_else(|| (hi[1] - lo[1]) / (hi[0] - lo[0]).max(1e-300));
    let Ok((pts, mut tris)) = triangulate_cut(&thinned, &cuts, scale) else { return FaceMesh::default() };
    let used = compact(pts.len(), &mut tris);
    let mut m = FaceMesh { triangles: tris, ..FaceMesh::default() };
    let mut hint = usize::MAX;
    for &i in &used {
        let [t, x] = pts[i];
        let (p, n, uv) = face.eval(t, x, &mut hint);
        m.positions.push(p);
        m.normals.push(n);
        m.uvs.push(uv);
        m.params.push([t, x]);
    }
    orient(&mut m);
    m
}

/// The tessellation of a planar face: outline and holes (world, closed, first
/// point not repeated) thinned to `chord_tol` and triangulated in the plane of
/// `normal` (module docs); the vertices are the loops' own points, the normal the
/// given one, the texture coordinates the development's flat points.
pub fn planar_face(outline: &[[f64; 3]], holes: &[Vec<[f64; 3]>], normal: [f64; 3], development: Option<&PlanarDevelopment>, chord_tol: f64) -> FaceMesh {
    let nl = norm3(normal);
    if !(nl > 0.0) || outline.len() < 3 {
        return FaceMesh::default();
    }
    let n = normal.map(|v| v / nl);
    // e1 ⟂ n along the smallest component, e2 = n × e1: (e1, e2, n) right-handed
    let k = (0..3).min_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap_or(0);
    let mut ax = [0.0; 3];
    ax[k] = 1.0;
    let e1 = cross3(ax, n);
    let e1 = e1.map(|v| v / norm3(e1));
    let e2 = cross3(n, e1);
    let thin = |l: &[[f64; 3]]| -> Vec<[f64; 3]> {
        let far = |k: usize| norm3(sub3(l[k], l[0]));
        let err = |a: usize, b: usize, v: usize| dist_to_segment(l[v], l[a], l[b]);
        thin_loop(l.len(), chord_tol, far, err).into_iter().map(|k| l[k]).collect()
    };
    let loops3: Vec<Vec<[f64; 3]>> = std::iter::once(outline).chain(holes.iter().map(|h| h.as_slice())).filter(|l| l.len() >= 3).map(thin).collect();
    let o = outline[0];
    let loops2: Vec<Vec<[f64; 2]>> = loops3
        .iter()
        .map(|l| {
            l.iter()
                .map(|p| {
                    let d = sub3(p, o);
                    [dot3(d, e1), dot3(d, e2)]
                })
                .collect()
        })
        .collect();
    let Ok((pts, mut tris)) = triangulate_cut(&loops2, &[], 1.0) else { return FaceMesh::default() };
    // the loops' points are the first ones, in order: no new point is made
    let flat3: Vec<[f64; 3]> = loops3.into_iter().flatten().collect();
    debug_assert!(pts.len() == flat3.len());
    let used = compact(pts.len(), &mut tris);
    let mut m = FaceMesh { triangles: tris, ..FaceMesh::default() };
    for &i in &used {
        let p = flat3[i];
        m.positions.push(p);
        m.normals.push(n);
        m.uvs.push(development.map_or([0.0, 0.0], |d| d.flat_of_point(&p).0));
    }
    orient(&mut m);
    m
}

/// The tessellation of a circular cylinder or cone face: its loops in `(u, v)`
/// thinned to `chord_tol` on the surface, triangulated between the rulings
/// `u = const` spaced so that the chord of the widest circle stays within `chord_tol`
/// (`r_max·(1 − cos(Δu/2)) ≤ δ`), every vertex on the surface with the face's normal
/// and its developed point as texture coordinates.
pub fn circular_face(face: &crate::circular::CircularFace, development: Option<&crate::develop::CircularDevelopment>, chord_tol: f64) -> FaceMesh {
    let s = &face.surface;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in face.loops_uv.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    if !(hi[0] >= lo[0] && hi[1] >= lo[1]) {
        return FaceMesh::default();
    }
    let r_max = s.radius_at(lo[1]).abs().max(s.radius_at(hi[1]).abs());
    if !(r_max > 0.0) {
        return FaceMesh::default();
    }
    // the loops thinned: a point goes when the chord past it stays within the
    // tolerance of it (on the surface the loops' points are exact)
    let thinned: Vec<Vec<[f64; 2]>> = face
        .loops
        .iter()
        .zip(&face.loops_uv)
        .map(|(l3, l2)| {
            let far = |k: usize| norm3(sub3(l3[k], l3[0]));
            let err = |a: usize, b: usize, v: usize| dist_to_segment(l3[v], l3[a], l3[b]);
            thin_loop(l3.len(), chord_tol, far, err).into_iter().map(|k| l2[k]).collect()
        })
        .collect();
    let ratio = (1.0 - (chord_tol / r_max).min(1.0)).clamp(-1.0, 1.0);
    let du = (2.0 * ratio.acos()).max(1e-6);
    let n = ((hi[0] - lo[0]) / du).ceil().max(1.0) as usize;
    // (a cut through a loop's vertex would be moved off it by the triangulation and
    // leave a sliver: the vertex's own ruling stands in for it)
    let mut at: Vec<f64> = thinned.iter().flatten().map(|q| q[0]).collect();
    at.sort_by(f64::total_cmp);
    let near = 1e-6 * (hi[0] - lo[0]);
    let cuts: Vec<f64> = (1..n)
        .map(|i| lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64)
        .filter(|c| {
            let k = at.partition_point(|x| *x < *c);
            !(k < at.len() && at[k] - c <= near || k > 0 && c - at[k - 1] <= near)
        })
        .collect();
    let scale = r_max;
    let Ok((pts, mut tris)) = triangulate_cut(&thinned, &cuts, scale) else { return FaceMesh::default() };
    let used = compact(pts.len(), &mut tris);
    let mut m = FaceMesh { triangles: tris, ..FaceMesh::default() };
    for &i in &used {
        let [u, v] = pts[i];
        m.positions.push(s.point(u, v));
        m.normals.push(face.normal(u, v));
        m.uvs.push(development.map_or([0.0, 0.0], |d| d.flat_of_uv([u, v])));
        m.params.push([u, v]);
    }
    orient(&mut m);
    m
}

/// The tessellation of a ruled CAD face ([`crate::ruled_face::RuledCadFace`]): its
/// loops thinned to `chord_tol` on the surface, triangulated between rulings spaced
/// so that the chord of the faster-bending edge curve stays within `chord_tol`
/// (`Δt ≤ √(8δ / max |C''|)` per knot span, over `C_a` and `C_b`), every vertex on
/// the surface with its normal and its developed point as texture coordinates.
pub fn ruled_cad_face(face: &crate::ruled_face::RuledCadFace, development: Option<&Development>, chord_tol: f64) -> FaceMesh {
    use crate::develop::Ruled;
    let s = &face.surface;
    let loops_tx: Vec<Vec<[f64; 2]>> = face.loops_st.iter().map(|l| l.iter().map(|q| [q[1], q[0]]).collect()).collect();
    let thinned: Vec<Vec<[f64; 2]>> = face
        .loops
        .iter()
        .zip(&loops_tx)
        .map(|(l3, l2)| {
            let far = |k: usize| norm3(sub3(l3[k], l3[0]));
            let err = |a: usize, b: usize, v: usize| dist_to_segment(l3[v], l3[a], l3[b]);
            thin_loop(l3.len(), chord_tol, far, err).into_iter().map(|k| l2[k]).collect()
        })
        .collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for q in thinned.iter().flatten() {
        lo = lo.min(q[0]);
        hi = hi.max(q[0]);
    }
    if !(hi > lo) {
        return FaceMesh::default();
    }
    // rulings: per knot span inside [lo, hi], as many as the curves' bending needs
    let mut knots: Vec<f64> = s.patch().knots.iter().copied().filter(|k| *k > lo && *k < hi).collect();
    knots.insert(0, lo);
    knots.push(hi);
    knots.dedup();
    let mut cuts = Vec::new();
    let mut speeds = Vec::new();
    for w in knots.windows(2) {
        let (a, b) = (w[0], w[1]);
        let mut bend = 0.0f64;
        for i in 0..=8 {
            let t = a + (b - a) * i as f64 / 8.0;
            let (ca, cb) = s.curves(t);
            bend = bend.max(norm3(ca[2])).max(norm3(cb[2]));
            speeds.push(norm3(ca[1]).max(norm3(cb[1])));
        }
        let dt = if bend > 0.0 { (8.0 * chord_tol / bend).sqrt() } else { b - a };
        let n = ((b - a) / dt).ceil().clamp(1.0, 4096.0) as usize;
        for i in 1..n {
            cuts.push(a + (b - a) * i as f64 / n as f64);
        }
        if b < hi {
            cuts.push(b);
        }
    }
    speeds.retain(|v| v.is_finite() && *v > 0.0);
    speeds.sort_by(f64::total_cmp);
    let scale = speeds.get(speeds.len() / 2).copied().unwrap_or(1.0);
    let Ok((pts, mut tris)) = triangulate_cut(&thinned, &cuts, scale) else { return FaceMesh::default() };
    let used = compact(pts.len(), &mut tris);
    let mut m = FaceMesh { triangles: tris, ..FaceMesh::default() };
    for &i in &used {
        let [t, x] = pts[i];
        let f = s.frame(t, x);
        m.positions.push(f.point);
        m.normals.push(f.normal);
        m.uvs.push(development.map_or([0.0, 0.0], |d| d.uv_of(t, x)));
        m.params.push([t, x]);
    }
    orient(&mut m);
    m
}

#[cfg(test)]
mod tests;
