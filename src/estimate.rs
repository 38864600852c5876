//! Per-vertex estimates on a triangle mesh: welding, topology, normals, rulings,
//! flatness and discrete Gaussian curvature.
//!
//! The fit (MATH.md §4, eq. 12) consumes points together with the y-slope `t` of
//! their tangent planes, so the quality of every fitted surface is bounded by the
//! quality of the normals estimated here. Area-weighted face normals follow the
//! noise of every single triangle; this module therefore fits the surface locally:
//!
//! 1. **Neighbourhood.** For every vertex its topological `k`-ring
//!    ([`EstimateOptions::rings`], default 2) over *smooth* edges (dihedral angle
//!    below [`EstimateOptions::sharp_angle_deg`]) is collected. Rings follow the
//!    tessellation, so they adapt to its local density and anisotropy (the long thin
//!    triangles CAD tessellators lay along rulings), the two sides of a thin sheet
//!    never mix, and no neighbourhood crosses a crease: a vertex on a crease has one
//!    estimate per smooth sheet of faces around it (a *slot*, see
//!    [`Estimates::corner_slots`]). Points are weighted by distance.
//! 2. **Local jet.** A weighted least-squares quadric `h = a + bx + cy + dx² + exy + fy²`
//!    over the tangent plane of the faces gives the normal (from `(b, c)`), the
//!    principal curvatures (from the Hessian), the residual (the noise level) and
//!    the predicted normal uncertainty. If that uncertainty exceeds
//!    [`EstimateOptions::target_normal_error_deg`] the neighbourhood grows by a ring
//!    (up to [`EstimateOptions::max_rings`]): more neighbours under noise.
//! 3. **Rulings.** The normals of a developable vary only across its rulings
//!    (MATH.md §7). The covariance `Σ w (nᵢ − n̄)(nᵢ − n̄)ᵀ` of the estimated normals in
//!    the neighbourhood, projected to the tangent plane, has its major eigenvector
//!    `d₁` across the rulings; the ruling is `n × d₁`. The eigenvalue ratio is the
//!    signal strength; weak or flat samples are left undecided (`None`).
//! 4. **Curvature.** The angle defect `2π − Σθ` of every interior vertex (the
//!    integrated Gaussian curvature over its barycentric area) is reported per vertex
//!    and summed in magnitude, so that a torus (total defect 0) or a capsule (tiny
//!    per-vertex defect, 4π on the caps) is measured honestly.
//!
//! Meshes from glTF/STL-like sources often split vertices at seams: call [`weld`]
//! first. [`estimate`] works on the mesh as given.
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::hash::{BuildHasherDefault, Hasher};

/// Marks "no triangle" in [`Topology::adjacent`].
pub const NO_TRIANGLE: u32 = u32::MAX;

/// Default relative weld tolerance: 1e-9 of the bounding-box diagonal.
pub const WELD_REL_TOL: f64 = 1e-9;

/// Largest noise level (the local fits' median residual), relative to the mean
/// longest edge of the triangles, at which fading creases are continued
/// ([`Topology::extend_fading_creases`]): a scan's noise of a few per cent of its
/// edges gives every vertex an angle defect of that order.
pub const FADING_CREASE_NOISE_REL: f64 = 0.01;

/// The largest share of vertices off the creases and the boundary at which a mesh
/// counts as hull-like (its vertices on its edge curves, see `estimate`): an oloid's
/// hull has a few such vertices near each end of its edge arcs.
pub const HULL_LIKE_OFF_CREASE_SHARE: f64 = 0.25;

/// The mean over the (non-degenerate) triangles of their longest edge.
fn mean_longest_edge(mesh: &Mesh, topo: &Topology) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if topo.degenerate[t] {
            continue;
        }
        let p = tri.map(|v| mesh.positions[v as usize]);
        sum += norm(sub(p[1], p[0])).max(norm(sub(p[2], p[1]))).max(norm(sub(p[0], p[2])));
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Largest turn (degrees) from one edge of a fading crease to the next it is
/// continued along ([`Topology::extend_fading_creases`]): an edge arc sampled with 36
/// or more points turns by 10° or less a step, a ruling leaving it by far more.
pub const FADING_CREASE_TURN_DEG: f64 = 30.0;

/// Smallest angle defect (radians) of a vertex a fading crease is continued to: far
/// above the rounding of a flat vertex's angles, below the defect of an oloid's
/// last arc vertex (5.6e-3 with 97 points an arc, falling as 1/n) up to ~10³ points
/// an arc.
pub const FADING_CREASE_DEFECT: f64 = 1e-4;

// ---------------------------------------------------------------------------
// small vector helpers
// ---------------------------------------------------------------------------

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
/// Unit vector along `a`, or `None` for a zero or non-finite vector.
#[inline]
pub(crate) fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let l = norm(a);
    if l > 0.0 && l.is_finite() {
        Some(scale(a, 1.0 / l))
    } else {
        None
    }
}
/// Some unit vector orthogonal to the unit vector `n`.
#[inline]
pub(crate) fn any_orthogonal(n: [f64; 3]) -> [f64; 3] {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() < 0.6 {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let v = sub(a, scale(n, dot(a, n)));
    unit(v).unwrap_or([0.0, 0.0, 1.0])
}
/// Angle between two unit vectors, robust near 0 and π.
#[inline]
pub(crate) fn angle_between(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(cross(a, b)).atan2(dot(a, b))
}

/// Eigen decomposition of the symmetric 2×2 matrix `[[a, b], [b, c]]`:
/// `(λ_major, λ_minor, unit eigenvector of λ_major)` with `λ_major ≥ λ_minor`.
fn sym2_eigen(a: f64, b: f64, c: f64) -> (f64, f64, [f64; 2]) {
    let m = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (m + d, m - d);
    // eigenvector of l1: (b, l1 - a) or (l1 - c, b)
    let v1 = [b, l1 - a];
    let v2 = [l1 - c, b];
    // the longer of the two, by its squared length where that decides it beyond
    // doubt (far from under- and overflow, lengths apart by more than 1e-9, where
    // the comparison of the `hypot`s, each within an ulp, cannot come out
    // otherwise): then only its own `hypot` is needed
    let (s1, s2) = (v1[0] * v1[0] + v1[1] * v1[1], v2[0] * v2[0] + v2[1] * v2[1]);
    let normal = |x: f64| (1e-290..=1e290).contains(&x);
    if normal(s1) && normal(s2) {
        if s1 > s2 * (1.0 + 1e-9) {
            let n1 = v1[0].hypot(v1[1]);
            return (l1, l2, [v1[0] / n1, v1[1] / n1]);
        }
        if s2 > s1 * (1.0 + 1e-9) {
            let n2 = v2[0].hypot(v2[1]);
            return (l1, l2, [v2[0] / n2, v2[1] / n2]);
        }
    }
    let (n1, n2) = (v1[0].hypot(v1[1]), v2[0].hypot(v2[1]));
    let v = if n1 >= n2 && n1 > 0.0 {
        [v1[0] / n1, v1[1] / n1]
    } else if n2 > 0.0 {
        [v2[0] / n2, v2[1] / n2]
    } else {
        [1.0, 0.0]
    };
    (l1, l2, v)
}

// ---------------------------------------------------------------------------
// a fast hasher for integer keys (welding, duplicate detection)
// ---------------------------------------------------------------------------

#[derive(Default)]
pub(crate) struct MixHasher(u64);
impl Hasher for MixHasher {
    fn finish(&self) -> u64 {
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(29) ^ i).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
    fn write_i64(&mut self, i: i64) {
        self.write_u64(i as u64);
    }
    fn write_u32(&mut self, i: u32) {
        self.write_u64(i as u64);
    }
    fn write_usize(&mut self, i: usize) {
        self.write_u64(i as u64);
    }
}
pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<MixHasher>>;

/// A set of ids in `0..n` cleared in constant time: an id is in the set while its
/// stamp equals the current epoch. One array per worker, reused for every slot, so
/// that gathering a neighbourhood costs one load and store per candidate (no
/// hashing, no clearing).
struct StampSet {
    stamp: Vec<u32>,
    epoch: u32,
}
impl StampSet {
    fn new(n: usize) -> Self {
        Self { stamp: vec![0; n], epoch: 1 }
    }
    /// Inserts `k` (which must be below `n`); true if it was not present.
    #[inline]
    fn insert(&mut self, k: u32) -> bool {
        let s = &mut self.stamp[k as usize];
        if *s == self.epoch {
            false
        } else {
            *s = self.epoch;
            true
        }
    }
    /// Empties the set.
    fn clear(&mut self) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            // after 2³² clears the old stamps could come back
            self.stamp.fill(0);
            self.epoch = 1;
        }
    }
}

// ---------------------------------------------------------------------------
// welding
// ---------------------------------------------------------------------------

/// What [`weld`] changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct WeldStats {
    /// the absolute tolerance used (model units)
    pub tol: f64,
    /// vertices in the input
    pub vertices_in: usize,
    /// vertices in the output
    pub vertices_out: usize,
    /// vertices merged into an earlier vertex within `tol`
    pub merged_vertices: usize,
    /// vertices no remaining triangle referenced (dropped)
    pub unreferenced_vertices: usize,
    /// triangles in the input
    pub triangles_in: usize,
    /// triangles in the output
    pub triangles_out: usize,
    /// triangles with a vertex index out of range (dropped)
    pub invalid_triangles: usize,
    /// triangles with two equal vertices after welding, or of zero area (dropped)
    pub degenerate_triangles: usize,
    /// triangles over the same three vertices as an earlier one, in either orientation (dropped)
    pub duplicate_triangles: usize,
}

/// Merges vertices closer than `tol` (absolute, model units; use
/// `WELD_REL_TOL * mesh.bbox_diagonal()` for the usual 1e-9 of the diagonal) and
/// drops out-of-range, degenerate (repeated vertex or zero area) and duplicate
/// triangles, and unreferenced vertices.
///
/// Every vertex maps to the first earlier vertex within `tol` (so the kept vertices
/// are pairwise farther apart than `tol`); a kept vertex keeps its own position,
/// normal and texture coordinate. Triangle order, orientation and
/// `part_of_triangle` are preserved for the kept triangles. `tol = 0` (or a negative
/// or non-finite `tol`) merges bit-identical positions only. Non-finite positions are
/// never merged. Runs in expected linear time (spatial hash).
pub fn weld(mesh: &Mesh, tol: f64) -> (Mesh, WeldStats) {
    weld_with(mesh, tol, mesh.positions.len() > WELD_PARALLEL_VERTICES)
}

/// [`weld`]; `large` runs the parallel parts (the result is the same).
fn weld_with(mesh: &Mesh, tol: f64, large: bool) -> (Mesh, WeldStats) {
    let nv = mesh.positions.len();
    let tol = if tol.is_finite() && tol > 0.0 { tol } else { 0.0 };
    let mut stats = WeldStats { tol, vertices_in: nv, triangles_in: mesh.triangles.len(), ..Default::default() };
    // representative of every vertex
    let mut rep: Vec<u32> = (0..nv as u32).collect();
    if large && !has_close_pair(&mesh.positions, tol) {
        // nothing to merge: every vertex is its own representative
    } else if tol > 0.0 {
        let cell = 16.0 * tol;
        let key = |x: f64| floor_i64(x / cell);
        let mut heads: FastMap<[i64; 3], u32> = FastMap::default();
        heads.reserve(nv);
        let mut next = vec![u32::MAX; nv];
        let t2 = tol * tol;
        for v in 0..nv {
            let p = mesh.positions[v];
            if !p.iter().all(|x| x.is_finite()) {
                continue;
            }
            let lo = [key(p[0] - tol), key(p[1] - tol), key(p[2] - tol)];
            let hi = [key(p[0] + tol), key(p[1] + tol), key(p[2] + tol)];
            let mut found = None;
            'search: for cx in lo[0]..=hi[0] {
                for cy in lo[1]..=hi[1] {
                    for cz in lo[2]..=hi[2] {
                        let mut h = heads.get(&[cx, cy, cz]).copied().unwrap_or(u32::MAX);
                        while h != u32::MAX {
                            let q = mesh.positions[h as usize];
                            let d = sub(p, q);
                            if dot(d, d) <= t2 {
                                found = Some(h);
                                break 'search;
                            }
                            h = next[h as usize];
                        }
                    }
                }
            }
            match found {
                Some(r) => rep[v] = r,
                None => {
                    let c = [key(p[0]), key(p[1]), key(p[2])];
                    let e = heads.entry(c).or_insert(u32::MAX);
                    next[v] = *e;
                    *e = v as u32;
                }
            }
        }
    } else {
        let mut first: FastMap<[u64; 3], u32> = FastMap::default();
        first.reserve(nv);
        for v in 0..nv {
            let p = mesh.positions[v];
            if !p.iter().all(|x| x.is_finite()) {
                continue;
            }
            // +0.0 and -0.0 are the same point
            let k = [(p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits(), (p[2] + 0.0).to_bits()];
            rep[v] = *first.entry(k).or_insert(v as u32);
        }
    }
    stats.merged_vertices = rep.iter().enumerate().filter(|(v, r)| **r as usize != *v).count();
    // triangles
    let parts_ok = mesh.part_of_triangle.len() == mesh.triangles.len();
    // mapped triangles; 0 = kept, 1 = invalid, 2 = degenerate, 3 = duplicate
    let map_triangle = |t: &[u32; 3]| -> ([u32; 3], u8) {
        if t.iter().any(|&v| v as usize >= nv) {
            return (*t, 1);
        }
        let r = [rep[t[0] as usize], rep[t[1] as usize], rep[t[2] as usize]];
        if r[0] == r[1] || r[1] == r[2] || r[0] == r[2] {
            return (r, 2);
        }
        let [a, b, c] = [mesh.positions[r[0] as usize], mesh.positions[r[1] as usize], mesh.positions[r[2] as usize]];
        let (e0, e1, e2) = (sub(b, a), sub(c, a), sub(c, b));
        let lmax = dot(e0, e0).max(dot(e1, e1)).max(dot(e2, e2));
        let cr = norm(cross(e0, e1));
        let zero = cr.is_finite() && lmax.is_finite() && cr <= 1e-12 * lmax;
        (r, if zero { 2 } else { 0 })
    };
    let mut mapped: Vec<([u32; 3], u8)> =
        if large { mesh.triangles.par_iter().with_min_len(4096).map(map_triangle).collect() } else { mesh.triangles.iter().map(map_triangle).collect() };
    // duplicates (same vertex set, either orientation); the first one stays
    for t in duplicate_triangles(&mapped, nv, large) {
        mapped[t as usize].1 = 3;
    }
    let count = |k: u8| if large { mapped.par_iter().filter(|m| m.1 == k).count() } else { mapped.iter().filter(|m| m.1 == k).count() };
    stats.invalid_triangles = count(1);
    stats.degenerate_triangles = count(2);
    stats.duplicate_triangles = count(3);
    // the kept triangles and their parts, in order
    let mut tris: Vec<[u32; 3]> =
        if large { mapped.par_iter().filter(|m| m.1 == 0).map(|m| m.0).collect() } else { mapped.iter().filter(|m| m.1 == 0).map(|m| m.0).collect() };
    let parts: Vec<u32> = match (parts_ok, large) {
        (false, _) => Vec::new(),
        (true, true) => mapped.par_iter().zip(&mesh.part_of_triangle).filter(|(m, _)| m.1 == 0).map(|(_, &p)| p).collect(),
        (true, false) => mapped.iter().zip(&mesh.part_of_triangle).filter(|(m, _)| m.1 == 0).map(|(_, &p)| p).collect(),
    };
    // compact the referenced representatives, in order of first appearance
    let mut new_index = vec![u32::MAX; nv];
    let mut order: Vec<u32> = Vec::new();
    for t in tris.iter_mut() {
        for v in t.iter_mut() {
            let o = *v as usize;
            if new_index[o] == u32::MAX {
                new_index[o] = order.len() as u32;
                order.push(*v);
            }
            *v = new_index[o];
        }
    }
    let distinct_reps = rep.iter().enumerate().filter(|(v, r)| **r as usize == *v).count();
    stats.unreferenced_vertices = distinct_reps - order.len();
    let positions: Vec<[f64; 3]> = if large {
        order.par_iter().with_min_len(4096).map(|&v| mesh.positions[v as usize]).collect()
    } else {
        order.iter().map(|&v| mesh.positions[v as usize]).collect()
    };
    let normals = mesh.normals.as_ref().filter(|n| n.len() == nv).map(|n| order.iter().map(|&v| n[v as usize]).collect::<Vec<_>>());
    let uvs = mesh.uvs.as_ref().filter(|u| u.len() == nv).map(|u| order.iter().map(|&v| u[v as usize]).collect::<Vec<_>>());
    stats.vertices_out = positions.len();
    stats.triangles_out = tris.len();
    let out = Mesh { positions, triangles: tris, normals, uvs, part_of_triangle: parts, part_names: mesh.part_names.clone() };
    (out, stats)
}

/// The kept triangles (status 0) of `mapped` over the same vertex set as an
/// earlier kept one, in no particular order. Duplicates share their smallest
/// vertex, so the triangles are bucketed by it (a counting sort, in index order)
/// and compared within their bucket only; `parallel` runs the buckets on all
/// threads (the same set).
fn duplicate_triangles(mapped: &[([u32; 3], u8)], nv: usize, parallel: bool) -> Vec<u32> {
    let key = |t: &[u32; 3]| {
        let mut k = *t;
        k.sort_unstable();
        k
    };
    let mut start = vec![0u32; nv + 1];
    for (r, status) in mapped {
        if *status == 0 {
            start[r[0].min(r[1]).min(r[2]) as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut bucket = vec![0u32; start[nv] as usize];
    for (t, (r, status)) in mapped.iter().enumerate() {
        if *status == 0 {
            let a = r[0].min(r[1]).min(r[2]) as usize;
            bucket[fill[a] as usize] = t as u32;
            fill[a] += 1;
        }
    }
    drop(fill);
    // the duplicates in the bucket of vertex v
    let in_bucket = |v: usize| -> Vec<u32> {
        let b = &bucket[start[v] as usize..start[v + 1] as usize];
        let mut out = Vec::new();
        if b.len() <= 32 {
            for (i, &t) in b.iter().enumerate() {
                let k = key(&mapped[t as usize].0);
                if b[..i].iter().any(|&u| key(&mapped[u as usize].0) == k) {
                    out.push(t);
                }
            }
        } else {
            // a large fan: sort its keys (ties by index, so the first stays)
            let mut keys: Vec<([u32; 3], u32)> = b.iter().map(|&t| (key(&mapped[t as usize].0), t)).collect();
            keys.sort_unstable();
            out.extend(keys.windows(2).filter(|w| w[0].0 == w[1].0).map(|w| w[1].1));
        }
        out
    };
    if parallel {
        (0..nv).into_par_iter().with_min_len(4096).flat_map_iter(in_bucket).collect()
    } else {
        (0..nv).flat_map(in_bucket).collect()
    }
}

/// `x.floor() as i64`, for every `x` (NaN and infinities included), without the
/// library call that `floor` is on baseline x86-64.
#[inline]
fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// Vertex count above which [`weld`] first looks, in parallel, whether anything is
/// to be merged at all.
const WELD_PARALLEL_VERTICES: usize = 100_000;

/// Whether two distinct finite vertices are close enough for [`weld`] to merge one
/// into the other: within `tol` of each other and in each other's search cells
/// (`tol > 0`), or bit-identical up to the sign of zero (`tol = 0`). When not,
/// the representative search finds nothing and every vertex stays itself.
/// Sorts the vertices by cell in parallel; `true` (the search then runs) is
/// always safe.
fn has_close_pair(positions: &[[f64; 3]], tol: f64) -> bool {
    let finite = |p: &[f64; 3]| p.iter().all(|x| x.is_finite());
    if tol > 0.0 {
        let cell = 16.0 * tol;
        let key = |x: f64| floor_i64(x / cell);
        let mut keys: Vec<([i64; 3], u32)> =
            positions.par_iter().enumerate().filter(|(_, p)| finite(p)).map(|(i, p)| ([key(p[0]), key(p[1]), key(p[2])], i as u32)).collect();
        keys.par_sort_unstable();
        let t2 = tol * tol;
        keys.par_iter().enumerate().with_min_len(4096).any(|(i, &(own, v))| {
            let p = positions[v as usize];
            let lo = [key(p[0] - tol), key(p[1] - tol), key(p[2] - tol)];
            let hi = [key(p[0] + tol), key(p[1] + tol), key(p[2] + tol)];
            for cx in lo[0]..=hi[0] {
                for cy in lo[1]..=hi[1] {
                    for cz in lo[2]..=hi[2] {
                        let c = [cx, cy, cz];
                        // the vertex's own cell starts at or before it (no search)
                        let start = if c == own {
                            let mut s = i;
                            while s > 0 && keys[s - 1].0 == c {
                                s -= 1;
                            }
                            s
                        } else {
                            keys.partition_point(|k| k.0 < c)
                        };
                        for &(kc, u) in &keys[start..] {
                            if kc != c {
                                break;
                            }
                            let d = sub(p, positions[u as usize]);
                            if u != v && dot(d, d) <= t2 {
                                return true;
                            }
                        }
                    }
                }
            }
            false
        })
    } else {
        let mut keys: Vec<[u64; 3]> =
            positions.par_iter().filter(|p| finite(p)).map(|p| [(p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits(), (p[2] + 0.0).to_bits()]).collect();
        keys.par_sort_unstable();
        keys.par_windows(2).any(|w| w[0] == w[1])
    }
}

// ---------------------------------------------------------------------------
// topology
// ---------------------------------------------------------------------------

/// `(0..n).map(f).collect()`, on all threads if `parallel` (same result).
fn map_range<T: Send>(n: usize, parallel: bool, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    if parallel {
        (0..n).into_par_iter().with_min_len(4096).with_max_len(1 << 15).map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// What separates two triangles along one of their edges.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum EdgeKind {
    /// two triangles, dihedral angle below the sharp threshold
    Smooth,
    /// two triangles, dihedral angle above the sharp threshold (a crease)
    Sharp,
    /// one triangle only (mesh boundary)
    Boundary,
    /// three or more triangles, or an edge of a degenerate triangle
    NonManifold,
}

/// Edge adjacency, orientation and vertex incidence of a mesh.
///
/// Edge `k` of triangle `t` runs from `triangles[t][k]` to `triangles[t][(k + 1) % 3]`.
#[derive(Clone, Debug, Default)]
pub struct Topology {
    /// the triangle across edge `k` of each triangle ([`NO_TRIANGLE`] on boundary and non-manifold edges)
    pub adjacent: Vec<[u32; 3]>,
    /// the kind of each triangle edge
    pub edge_kind: Vec<[EdgeKind; 3]>,
    /// triangles whose winding disagrees with their neighbours' (reversed in every
    /// oriented use: face normals, boundary loops); per connected component the
    /// orientation held by the larger area wins
    pub flipped: Vec<bool>,
    /// triangles with a repeated vertex index (ignored by the estimates)
    pub degenerate: Vec<bool>,
    /// unit face normals in the consistent orientation (zero for zero-area triangles)
    pub face_normals: Vec<[f64; 3]>,
    /// triangle areas
    pub areas: Vec<f64>,
    /// `vertex_triangles[vertex_triangle_offsets[v]..vertex_triangle_offsets[v + 1]]` are the triangles at `v`
    pub vertex_triangle_offsets: Vec<usize>,
    /// see [`Topology::vertex_triangle_offsets`]
    pub vertex_triangles: Vec<u32>,
    /// edges whose two triangles keep opposite orientations (a non-orientable surface)
    conflict: Vec<[bool; 3]>,
}

impl Topology {
    /// The (non-degenerate) triangles incident to vertex `v`.
    pub fn triangles_of(&self, v: usize) -> &[u32] {
        match (self.vertex_triangle_offsets.get(v), self.vertex_triangle_offsets.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.vertex_triangles[a..b],
            _ => &[],
        }
    }

    /// Triangle `t`'s vertices in the consistent orientation.
    pub fn oriented(&self, tri: [u32; 3], t: usize) -> [u32; 3] {
        if self.flipped.get(t).copied().unwrap_or(false) {
            [tri[0], tri[2], tri[1]]
        } else {
            tri
        }
    }

    /// Builds the topology. `sharp_cos` is the cosine of the sharp-edge angle.
    fn build(mesh: &Mesh, sharp_cos: f64, parallel: bool) -> Topology {
        let nt = mesh.triangles.len();
        let nv = mesh.positions.len();
        let degenerate: Vec<bool> = map_range(nt, parallel, |t| {
            let t = mesh.triangles[t];
            t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
        });
        // vertex incidence (counting sort)
        let mut counts = vec![0usize; nv + 1];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if !degenerate[t] {
                for &v in tri {
                    counts[v as usize + 1] += 1;
                }
            }
        }
        for v in 0..nv {
            counts[v + 1] += counts[v];
        }
        let offsets = counts;
        let mut fill = offsets.clone();
        let mut vt = vec![0u32; offsets[nv]];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if !degenerate[t] {
                for &v in tri {
                    vt[fill[v as usize]] = t as u32;
                    fill[v as usize] += 1;
                }
            }
        }
        drop(fill);
        // edge adjacency: the other triangles at an edge's first vertex that also hold its second
        let edges_of = |t: usize| -> [(u32, EdgeKind, bool); 3] {
            let mut out = [(NO_TRIANGLE, EdgeKind::NonManifold, false); 3];
            if degenerate[t] {
                return out;
            }
            let tri = mesh.triangles[t];
            for (k, o) in out.iter_mut().enumerate() {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                // the other (non-degenerate) triangles at both a and b: the common
                // entries of their incidence lists, which are increasing (the last
                // one found is the last at a holding b)
                let la = &vt[offsets[a as usize]..offsets[a as usize + 1]];
                let lb = &vt[offsets[b as usize]..offsets[b as usize + 1]];
                let mut found = NO_TRIANGLE;
                let mut count = 0;
                let (mut i, mut j) = (0, 0);
                while i < la.len() && j < lb.len() {
                    match la[i].cmp(&lb[j]) {
                        std::cmp::Ordering::Less => i += 1,
                        std::cmp::Ordering::Greater => j += 1,
                        std::cmp::Ordering::Equal => {
                            if la[i] as usize != t {
                                found = la[i];
                                count += 1;
                            }
                            i += 1;
                            j += 1;
                        }
                    }
                }
                *o = match count {
                    0 => (NO_TRIANGLE, EdgeKind::Boundary, false),
                    1 => {
                        let ut = mesh.triangles[found as usize];
                        // the neighbour runs the edge the same way: an orientation conflict
                        let same = (0..3).any(|k2| ut[k2] == a && ut[(k2 + 1) % 3] == b);
                        (found, EdgeKind::Smooth, same)
                    }
                    _ => (NO_TRIANGLE, EdgeKind::NonManifold, false),
                };
            }
            out
        };
        let split = |t: usize| {
            let e = edges_of(t);
            (e.map(|e| e.0), (e.map(|e| e.1), e.map(|e| e.2)))
        };
        type Edges = (Vec<[u32; 3]>, (Vec<[EdgeKind; 3]>, Vec<[bool; 3]>));
        let (adjacent, (edge_kind, same_dir)): Edges =
            if parallel { (0..nt).into_par_iter().with_min_len(4096).map(split).unzip() } else { (0..nt).map(split).unzip() };
        // face normals (in the mesh's winding) and areas
        let raw_of = |t: usize| {
            let tri = mesh.triangles[t];
            if degenerate[t] {
                return ([0.0; 3], 0.0);
            }
            let [a, b, c] = [mesh.positions[tri[0] as usize], mesh.positions[tri[1] as usize], mesh.positions[tri[2] as usize]];
            let cr = cross(sub(b, a), sub(c, a));
            let l = norm(cr);
            match unit(cr) {
                Some(n) => (n, 0.5 * l),
                None => ([0.0; 3], 0.0),
            }
        };
        let (mut face_normals, areas): (Vec<[f64; 3]>, Vec<f64>) =
            if parallel { (0..nt).into_par_iter().with_min_len(4096).map(raw_of).unzip() } else { (0..nt).map(raw_of).unzip() };
        // consistent orientation by a walk over manifold edges; where no neighbours
        // disagree (the usual case) the walk would flip nothing
        let mut flipped = vec![false; nt];
        let consistent =
            if parallel { same_dir.par_iter().with_min_len(4096).all(|d| !d.contains(&true)) } else { same_dir.iter().all(|d| !d.contains(&true)) };
        let mut visited = vec![consistent; nt];
        let mut stack = Vec::new();
        let mut comp = Vec::new();
        for s in 0..nt {
            if visited[s] || degenerate[s] {
                continue;
            }
            visited[s] = true;
            stack.push(s);
            comp.clear();
            while let Some(t) = stack.pop() {
                comp.push(t);
                for k in 0..3 {
                    let u = adjacent[t][k];
                    if u == NO_TRIANGLE {
                        continue;
                    }
                    let u = u as usize;
                    if !visited[u] {
                        visited[u] = true;
                        flipped[u] = flipped[t] ^ same_dir[t][k];
                        stack.push(u);
                    }
                }
            }
            let (mut a_keep, mut a_flip) = (0.0, 0.0);
            for &t in &comp {
                if flipped[t] {
                    a_flip += areas[t];
                } else {
                    a_keep += areas[t];
                }
            }
            if a_flip > a_keep {
                for &t in &comp {
                    flipped[t] = !flipped[t];
                }
            }
        }
        if !consistent {
            let flip = |(n, &f): (&mut [f64; 3], &bool)| {
                if f {
                    *n = scale(*n, -1.0);
                }
            };
            if parallel {
                face_normals.par_iter_mut().zip(&flipped).with_min_len(4096).for_each(flip);
            } else {
                face_normals.iter_mut().zip(&flipped).for_each(flip);
            }
        }
        let conflict: Vec<[bool; 3]> = map_range(nt, parallel, |t| {
            std::array::from_fn(|k| {
                let u = adjacent[t][k];
                u != NO_TRIANGLE && same_dir[t][k] != (flipped[t] != flipped[u as usize])
            })
        });
        let mut topo =
            Topology { adjacent, edge_kind, flipped, degenerate, face_normals, areas, vertex_triangle_offsets: offsets, vertex_triangles: vt, conflict };
        topo.edge_kind = topo.classify_creases(mesh, sharp_cos, &|_, _| 0.0, parallel);
        topo
    }

    /// The share of the vertices (of non-degenerate triangles) that lie neither on
    /// the mesh boundary nor on a crease.
    pub(crate) fn off_crease_share(&self, mesh: &Mesh) -> f64 {
        let nv = mesh.positions.len();
        let (mut used, mut feature) = (vec![false; nv], vec![false; nv]);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if self.degenerate[t] {
                continue;
            }
            for k in 0..3 {
                used[tri[k] as usize] = true;
                if self.edge_kind[t][k] != EdgeKind::Smooth {
                    feature[tri[k] as usize] = true;
                    feature[tri[(k + 1) % 3] as usize] = true;
                }
            }
        }
        let n = used.iter().filter(|&&u| u).count();
        let off = used.iter().zip(&feature).filter(|(u, f)| **u && !**f).count();
        if n == 0 {
            0.0
        } else {
            off as f64 / n as f64
        }
    }

    /// Continues creases that fade out. An oloid's edge arcs meet their surface at a
    /// dihedral angle that falls to 0 at the arcs' ends, and a sphericon's rim ends in
    /// the apex of the other half's cone: the sharp-angle test stops such a crease
    /// short of its end, leaving its last vertices, which carry Gaussian curvature,
    /// inside a smooth piece. On a developable surface the curvature lies on the sharp
    /// edges alone (a smooth vertex has no angle defect), so from each open end of a
    /// crease chain the crease goes on along the smooth edge that continues it best
    /// (turning by less than [`FADING_CREASE_TURN_DEG`]) while the vertex it reaches
    /// has an angle defect `|2π − Σθ|` above [`FADING_CREASE_DEFECT`], and stops at
    /// the mesh boundary or another crease. A crease that fades on a flat or smooth
    /// developable region (a defect-free vertex) stays where it ends.
    pub(crate) fn extend_fading_creases(&mut self, mesh: &Mesh) {
        let nv = mesh.positions.len();
        let mut angle = vec![0.0; nv];
        let mut boundary = vec![false; nv];
        let mut degree = vec![0u32; nv];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if self.degenerate[t] {
                for &v in tri {
                    boundary[v as usize] = true;
                }
                continue;
            }
            let p = tri.map(|v| mesh.positions[v as usize]);
            for k in 0..3 {
                let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                let (e1, e2) = (sub(p[(k + 1) % 3], p[k]), sub(p[(k + 2) % 3], p[k]));
                if let (Some(e1), Some(e2)) = (unit(e1), unit(e2)) {
                    angle[a] += angle_between(e1, e2);
                }
                match self.edge_kind[t][k] {
                    EdgeKind::Boundary | EdgeKind::NonManifold => {
                        boundary[a] = true;
                        boundary[b] = true;
                    }
                    EdgeKind::Sharp if (self.adjacent[t][k] as usize) > t => {
                        degree[a] += 1;
                        degree[b] += 1;
                    }
                    _ => {}
                }
            }
        }
        let defect = |v: usize| (2.0 * std::f64::consts::PI - angle[v]).abs();
        let min_cos = FADING_CREASE_TURN_DEG.to_radians().cos();
        // the open ends of crease chains and the vertex before each
        let mut ends: Vec<(usize, usize)> = Vec::new();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                if self.edge_kind[t][k] != EdgeKind::Sharp || (self.adjacent[t][k] as usize) < t {
                    continue;
                }
                let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                for (end, prev) in [(a, b), (b, a)] {
                    if degree[end] == 1 && !boundary[end] {
                        ends.push((end, prev));
                    }
                }
            }
        }
        for (end, prev) in ends {
            let (mut v, mut prev) = (end, prev);
            // each step marks a new edge: at most one pass over the vertices
            for _ in 0..nv {
                if degree[v] != 1 || boundary[v] || defect(v) <= FADING_CREASE_DEFECT {
                    break;
                }
                let Some(dir) = unit(sub(mesh.positions[v], mesh.positions[prev])) else { break };
                let mut best: Option<(f64, usize, usize, usize)> = None;
                for &t in self.triangles_of(v) {
                    let (t, tri) = (t as usize, mesh.triangles[t as usize]);
                    for k in 0..3 {
                        let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                        let w = if a == v {
                            b
                        } else if b == v {
                            a
                        } else {
                            continue;
                        };
                        if w == prev || self.edge_kind[t][k] != EdgeKind::Smooth {
                            continue;
                        }
                        let Some(d) = unit(sub(mesh.positions[w], mesh.positions[v])) else { continue };
                        let c = dot(dir, d);
                        if best.is_none_or(|b| c > b.0) {
                            best = Some((c, t, k, w));
                        }
                    }
                }
                let Some((c, t, k, w)) = best else { break };
                if c < min_cos {
                    break;
                }
                self.edge_kind[t][k] = EdgeKind::Sharp;
                let u = self.adjacent[t][k] as usize;
                if let Some(k2) = (0..3).find(|&k2| self.adjacent[u][k2] == t as u32) {
                    self.edge_kind[u][k2] = EdgeKind::Sharp;
                }
                degree[v] += 1;
                degree[w] += 1;
                (prev, v) = (v, w);
            }
        }
    }

    /// Marks the manifold edges Sharp or Smooth. An edge is a crease if its dihedral
    /// angle exceeds the sharp angle and three times the dihedral noise that position
    /// noise `sigma(t, k)` (model units, normal to the surface, at edge `k` of
    /// triangle `t`) causes on its two triangles, `1.2 σ √(1/h₁² + 1/h₂²)` with `hᵢ`
    /// their smallest heights (over their longest edges); then creases
    /// must form chains (an edge whose endpoint carries no other feature edge is
    /// dropped). Returns the new edge kinds.
    fn classify_creases(&self, mesh: &Mesh, sharp_cos: f64, sigma: &(dyn Fn(usize, usize) -> f64 + Sync), parallel: bool) -> Vec<[EdgeKind; 3]> {
        let nt = mesh.triangles.len();
        let nv = mesh.positions.len();
        // each edge is decided once, from its lower-numbered triangle, so both sides agree
        let canonical = |t: usize, k: usize| -> (usize, usize, usize) {
            let u = self.adjacent[t][k] as usize;
            if t < u {
                (t, k, u)
            } else {
                let k2 = (0..3).find(|&k2| self.adjacent[u][k2] == t as u32).unwrap_or(0);
                (u, k2, t)
            }
        };
        let decide = |t: usize| -> [EdgeKind; 3] {
            let mut out = self.edge_kind[t];
            for (k, o) in out.iter_mut().enumerate() {
                if self.adjacent[t][k] == NO_TRIANGLE {
                    continue;
                }
                let (t0, k0, u) = canonical(t, k);
                let (n1, n2) = (self.face_normals[t0], self.face_normals[u]);
                let zero = dot(n1, n1) == 0.0 || dot(n2, n2) == 0.0;
                let mut sharp = !zero && (self.conflict[t0][k0] || dot(n1, n2) < sharp_cos);
                let sig = if sharp && !self.conflict[t0][k0] { sigma(t0, k0) } else { 0.0 };
                if sig > 0.0 {
                    // a face normal tilts by noise / height about every in-plane axis:
                    // the smallest height (over the longest edge) bounds it
                    let longest = |t: usize| {
                        let p = mesh.triangles[t].map(|v| mesh.positions[v as usize]);
                        norm(sub(p[1], p[0])).max(norm(sub(p[2], p[1]))).max(norm(sub(p[0], p[2])))
                    };
                    let (h1, h2) = (2.0 * self.areas[t0] / longest(t0), 2.0 * self.areas[u] / longest(u));
                    let noise = 1.2 * sig * (1.0 / (h1 * h1) + 1.0 / (h2 * h2)).sqrt();
                    sharp = angle_between(n1, n2) > 3.0 * noise;
                }
                *o = if sharp { EdgeKind::Sharp } else { EdgeKind::Smooth };
            }
            out
        };
        let mut kinds: Vec<[EdgeKind; 3]> =
            if parallel { (0..nt).into_par_iter().with_min_len(4096).map(decide).collect() } else { (0..nt).map(decide).collect() };
        // only sharp edges can be dropped
        let any_sharp = if parallel {
            kinds.par_iter().with_min_len(4096).any(|k| k.contains(&EdgeKind::Sharp))
        } else {
            kinds.iter().any(|k| k.contains(&EdgeKind::Sharp))
        };
        if !any_sharp {
            return kinds;
        }
        // a crease is a chain: drop sharp edges isolated at an end (noise), keeping
        // edges whose both endpoints carry another feature edge
        let mut feature_degree = vec![0u32; nv];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if self.degenerate[t] {
                continue;
            }
            for k in 0..3 {
                let u = self.adjacent[t][k];
                let counted_once = u == NO_TRIANGLE || (u as usize) > t;
                if kinds[t][k] != EdgeKind::Smooth && counted_once {
                    feature_degree[tri[k] as usize] += 1;
                    feature_degree[tri[(k + 1) % 3] as usize] += 1;
                }
            }
        }
        for t in 0..nt {
            for k in 0..3 {
                let u = self.adjacent[t][k];
                if kinds[t][k] != EdgeKind::Sharp || u == NO_TRIANGLE || (u as usize) < t || self.conflict[t][k] {
                    continue;
                }
                let tri = mesh.triangles[t];
                let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                if feature_degree[a] < 2 || feature_degree[b] < 2 {
                    kinds[t][k] = EdgeKind::Smooth;
                    if let Some(k2) = (0..3).find(|&k2| self.adjacent[u as usize][k2] == t as u32) {
                        kinds[u as usize][k2] = EdgeKind::Smooth;
                    }
                }
            }
        }
        kinds
    }
}

// ---------------------------------------------------------------------------
// options and results
// ---------------------------------------------------------------------------

/// How rulings are read off the neighbourhood.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum RulingMethod {
    /// minor eigenvector of the covariance of the estimated normals (projected to the
    /// tangent plane): the normals of a developable vary only across the rulings
    NormalCovariance,
    /// direction of zero normal curvature from the local quadric's Hessian (one pass, cheaper)
    Curvature,
}

/// Options of [`estimate`]. `Default` suits meshes from CAD tessellation and scans alike.
#[derive(Clone, Debug)]
pub struct EstimateOptions {
    /// topological rings of the neighbourhood (default 2)
    pub rings: usize,
    /// most rings the noise adaptation may grow to (default 6)
    pub max_rings: usize,
    /// fewest neighbours (the vertex included) before the radius grows (default 12)
    pub min_neighbours: usize,
    /// most neighbours gathered (default 400)
    pub max_neighbours: usize,
    /// the neighbourhood grows while the predicted normal error exceeds this (degrees, default 0.5)
    pub target_normal_error_deg: f64,
    /// dihedral angle above which an edge is a crease that neighbourhoods do not cross (degrees, default 30)
    pub sharp_angle_deg: f64,
    /// ruling method (default [`RulingMethod::NormalCovariance`])
    pub ruling_method: RulingMethod,
    /// least signal strength `1 − λ₂/λ₁` for a ruling to be decided (default 0.6)
    pub min_ruling_signal: f64,
    /// least angular spread of the normals (degrees) for a ruling to be decided,
    /// raised to 3× the predicted normal error where that is larger (default 0.05)
    pub min_ruling_spread_deg: f64,
    /// vertex count above which the per-vertex work runs in parallel (default 50 000)
    pub parallel_threshold: usize,
    /// the positions are exact (CAD faces sampled on their surfaces): the noise level is
    /// 0 and creases are judged on their dihedral angle alone (default false). The local
    /// fits' residuals there measure the sampling, not noise: irregular triangles along
    /// edges gave a "noise" that turned a 0.05 mm fillet's 90° creases smooth.
    pub noise_free: bool,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        Self {
            rings: 2,
            max_rings: 6,
            min_neighbours: 12,
            max_neighbours: 400,
            target_normal_error_deg: 0.5,
            sharp_angle_deg: 30.0,
            ruling_method: RulingMethod::NormalCovariance,
            min_ruling_signal: 0.6,
            min_ruling_spread_deg: 0.05,
            parallel_threshold: 50_000,
            noise_free: false,
        }
    }
}

/// Mesh-wide figures of an [`Estimates`].
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct EstimateSummary {
    /// median RMS residual of the local quadric fits with at least 9 points (model
    /// units): the noise level (on coarse curved meshes it includes the faceting)
    pub noise_level: f64,
    /// median predicted normal error (radians)
    pub median_normal_sigma: f64,
    /// mean edge length (model units)
    pub mean_edge_length: f64,
    /// total area
    pub total_area: f64,
    /// sum of the angle defects of interior vertices (radians; 2π χ for a closed surface)
    pub total_defect: f64,
    /// sum of |angle defect| over interior vertices (radians)
    pub total_abs_defect: f64,
    /// largest |angle defect| of an interior vertex (radians)
    pub max_abs_defect: f64,
    /// sum of |angle defect| over interior vertices on no crease (radians): the
    /// curvature of the smooth parts, which a developable input keeps near 0
    pub smooth_abs_defect: f64,
    /// `Σ |K_fit| × vertex area` over vertices off the boundary (their main slot),
    /// with `K_fit` from [`Estimates::fit_gaussian_curvature`]: the noise-robust
    /// integrated |Gaussian curvature|
    pub fit_abs_curvature: f64,
    /// sharp (crease) edges
    pub sharp_edges: usize,
    /// boundary edges
    pub boundary_edges: usize,
    /// non-manifold edges
    pub non_manifold_edges: usize,
    /// triangles reversed for a consistent orientation
    pub reoriented_triangles: usize,
    /// triangles with a repeated vertex (ignored)
    pub degenerate_triangles: usize,
    /// vertices on no triangle (their estimates are zero)
    pub isolated_vertices: usize,
    /// slots (vertices plus extra sheets at creases)
    pub slots: usize,
    /// slots whose ruling is undecided
    pub undecided_rulings: usize,
    /// singular slots (see [`Estimates::singular`])
    pub singular_slots: usize,
}

/// Per-vertex estimates of a mesh.
///
/// Most arrays are indexed by *slot*: a vertex together with one smooth sheet of the
/// faces around it. Slot `v` (for `v < vertex_count`) is vertex `v`'s main sheet;
/// a vertex on a crease has further slots appended after the vertices (a box corner
/// has three). [`Estimates::corner_slots`] says which slot each triangle corner uses.
#[derive(Clone, Debug)]
pub struct Estimates {
    /// number of mesh vertices
    pub vertex_count: usize,
    /// the vertex of every slot
    pub slot_vertex: Vec<u32>,
    /// for each triangle the slot of each of its corners
    pub corner_slots: Vec<[u32; 3]>,
    /// unit normal per slot, oriented like the (consistently oriented) triangle normals
    pub normals: Vec<[f64; 3]>,
    /// unit ruling direction per slot (sign arbitrary), `None` where the signal is weak
    pub rulings: Vec<Option<[f64; 3]>>,
    /// ruling signal strength per slot: `1 − λ₂/λ₁` of the normal variation (0..1)
    pub ruling_signal: Vec<f64>,
    /// RMS angle (radians) of the neighbourhood normals around their mean: the
    /// flatness measure (0 on a plane)
    pub normal_spread: Vec<f64>,
    /// signed principal curvatures `[κ_major, κ_minor]` (|κ_major| ≥ |κ_minor|),
    /// positive where the surface bends towards its normal
    pub curvatures: Vec<[f64; 2]>,
    /// unit direction of `κ_major` (across the rulings on a developable; zero if unknown)
    pub major_directions: Vec<[f64; 3]>,
    /// predicted standard deviation of the curvatures (∞ where only a plane could be fitted)
    pub curvature_sigma: Vec<f64>,
    /// predicted standard deviation of the normal (radians)
    pub normal_sigma: Vec<f64>,
    /// slots whose normal is not meaningful: the surrounding faces share no tangent
    /// plane (their normals spread by more than about 45°, as at a cone's apex), or
    /// creases leave the sheet fewer than 4 points (a lone facet, a fold under noise)
    pub singular: Vec<bool>,
    /// RMS residual of the local fit (model units)
    pub fit_residual: Vec<f64>,
    /// neighbourhood radius used (model units)
    pub radius: Vec<f64>,
    /// neighbours used (the vertex included)
    pub neighbour_count: Vec<u32>,
    /// angle defect `2π − Σθ` per vertex (0 on boundary, non-manifold and isolated vertices)
    pub angle_defect: Vec<f64>,
    /// barycentric vertex area (a third of the incident triangle areas)
    pub vertex_area: Vec<f64>,
    /// discrete Gaussian curvature per vertex: angle defect / vertex area
    pub gaussian_curvature: Vec<f64>,
    /// Gaussian curvature `κ_major κ_minor` of the local quadric per slot, 0 unless
    /// both curvatures differ from 0 by more than three predicted standard
    /// deviations, and 0 on singular slots: a noise-robust companion of the angle
    /// defect (which noise inflates). On coarse tessellations the quadric's model
    /// error can show as curvature here where the defect is exact (e.g. the long
    /// fan triangles of a coarse cone); read it together with the defect
    pub fit_gaussian_curvature: Vec<f64>,
    /// vertices on a boundary or non-manifold edge
    pub on_boundary: Vec<bool>,
    /// adjacency, creases and orientation
    pub topology: Topology,
    /// mesh-wide figures
    pub summary: EstimateSummary,
}

impl Estimates {
    /// Unit normal of triangle `t` from its corners' estimated normals, singular
    /// corners skipped (the face normal where nothing is left).
    pub fn triangle_normal(&self, t: usize) -> [f64; 3] {
        let mut sum = [0.0; 3];
        for &s in &self.corner_slots[t] {
            if !self.singular[s as usize] {
                sum = add(sum, self.normals[s as usize]);
            }
        }
        unit(sum).unwrap_or(self.topology.face_normals[t])
    }

    /// Sum of |angle defect| over the given vertices, skipping boundary vertices.
    pub fn abs_defect_of(&self, vertices: &[u32]) -> f64 {
        vertices.iter().filter(|&&v| (v as usize) < self.vertex_count && !self.on_boundary[v as usize]).map(|&v| self.angle_defect[v as usize].abs()).sum()
    }

    /// Whether the ruling of slot `s` is decided.
    pub fn has_ruling(&self, s: usize) -> bool {
        self.rulings.get(s).is_some_and(|r| r.is_some())
    }
}

// ---------------------------------------------------------------------------
// the local fits
// ---------------------------------------------------------------------------

/// Result of one local fit.
#[derive(Clone, Copy, Debug)]
struct LocalFit {
    normal: [f64; 3],
    kappa: [f64; 2],
    major_dir: [f64; 3],
    kappa_sigma: f64,
    normal_sigma: f64,
    residual: f64,
}

/// Inverse of a small SPD matrix by Cholesky, with the smallest pivot `lᵢᵢ²`
/// relative to the largest diagonal entry. `None` if not (numerically) positive
/// definite (a pivot below 1e-10 of the largest diagonal entry).
fn cholesky_inverse_pivot<const N: usize>(m: &[[f64; N]; N]) -> Option<([[f64; N]; N], f64)> {
    let mut l = [[0.0; N]; N];
    let maxd = (0..N).map(|i| m[i][i]).fold(0.0f64, f64::max);
    if !(maxd > 0.0) || !maxd.is_finite() {
        return None;
    }
    let mut min_pivot = f64::INFINITY;
    // column by column (every entry `(mᵢⱼ − Σₖ lᵢₖ lⱼₖ) / lⱼⱼ` as row by row, the
    // pivots in the same order), the entries below the diagonal two rows at a time
    // in SSE2 lanes where available
    for j in 0..N {
        let mut s = m[j][j];
        for k in 0..j {
            s -= l[j][k] * l[j][k];
        }
        if s <= 1e-10 * maxd {
            return None;
        }
        min_pivot = min_pivot.min(s / maxd);
        l[j][j] = s.sqrt();
        #[allow(unused_mut)]
        let mut i = j + 1;
        #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
        while i + 1 < N {
            use sse2::{div2, hi, lo, mul2, pair, splat, sub2};
            let mut s = pair(m[i][j], m[i + 1][j]);
            for k in 0..j {
                s = sub2(s, mul2(pair(l[i][k], l[i + 1][k]), splat(l[j][k])));
            }
            let q = div2(s, splat(l[j][j]));
            l[i][j] = lo(q);
            l[i + 1][j] = hi(q);
            i += 2;
        }
        for i in i..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / l[j][j];
        }
    }
    // inverse two columns at a time, then column by column
    let mut inv = [[0.0; N]; N];
    let mut first = 0;
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    while first + 1 < N {
        inverse_column_pair(&l, first, &mut inv);
        first += 2;
    }
    for c in first..N {
        // the solution of L y = e_c is 0 above row c (and subtracting those zeros
        // changes nothing)
        let mut y = [0.0; N];
        for i in c..N {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            let mut s = y[i];
            for k in i + 1..N {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        for i in 0..N {
            inv[i][c] = x[i];
        }
    }
    Some((inv, min_pivot))
}

/// Columns `c` and `c + 1` of the inverse of `L Lᵀ` in the two lanes of SSE2
/// registers: each lane runs the operations of [`cholesky_inverse_pivot`]'s
/// column-by-column solve in the same order (the one term of column `c` that
/// column `c + 1` lacks is done first, on its own), so the inverse is the same to
/// the bit.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
fn inverse_column_pair<const N: usize>(l: &[[f64; N]; N], c: usize, inv: &mut [[f64; N]; N]) {
    use sse2::{div2, hi, lo, mul2, pair, splat, sub2};
    // L y = e_c, e_(c+1); below the diagonal start of a column its y is 0
    let mut y = [splat(0.0); N];
    let yc = 1.0 / l[c][c];
    y[c] = pair(yc, 0.0);
    for i in c + 1..N {
        let mut s = pair(0.0 - l[i][c] * yc, if i == c + 1 { 1.0 } else { 0.0 });
        for k in c + 1..i {
            s = sub2(s, mul2(splat(l[i][k]), y[k]));
        }
        y[i] = div2(s, splat(l[i][i]));
    }
    // Lᵀ x = y
    let mut x = [splat(0.0); N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s = sub2(s, mul2(splat(l[k][i]), x[k]));
        }
        x[i] = div2(s, splat(l[i][i]));
    }
    for i in 0..N {
        inv[i][c] = lo(x[i]);
        inv[i][c + 1] = hi(x[i]);
    }
}

/// Weighted least-squares fit of `h = β·φ(x, y)`, φ the terms `terms` of
/// `1, x, y, x², xy, y²`, with the sandwich covariance of β.
/// Returns `(β, diag(cov), residual RMS, smallest relative Cholesky pivot)` in the
/// scaled units of the input; the variance of the constant term is left 0.
fn weighted_poly_fit<const N: usize>(pts: &[([f64; 3], f64)], terms: [usize; N]) -> Option<([f64; N], [f64; N], f64, f64)> {
    let mut m = [[0.0; N]; N];
    let mut b2 = [[0.0; N]; N];
    let mut rhs = [0.0; N];
    for &(q, w) in pts {
        let f = poly_basis(q[0], q[1], &terms);
        for i in 0..N {
            let wf = w * f[i];
            rhs[i] += wf * q[2];
            for j in 0..=i {
                m[i][j] += wf * f[j];
                b2[i][j] += w * wf * f[j];
            }
        }
    }
    for i in 0..N {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    solve_poly_fit(pts, terms, &m, &b2, &rhs)
}

/// The terms `terms` of `1, x, y, x², xy, y²`.
#[inline(always)]
fn poly_basis<const N: usize>(x: f64, y: f64, terms: &[usize; N]) -> [f64; N] {
    let all = [1.0, x, y, x * x, x * y, y * y];
    let mut f = [0.0; N];
    for (fi, &k) in f.iter_mut().zip(terms) {
        *fi = all[k];
    }
    f
}

/// [`weighted_poly_fit`] of the full quadric (all six terms). The normal equations
/// are summed two rows at a time in SSE2 registers (part of the x86-64 baseline):
/// every entry is still `Σ (w·fᵢ)·fⱼ` (and `Σ (w·(w·fᵢ))·fⱼ`, `Σ (w·fᵢ)·h`) over the
/// points in order, the same operations as the scalar sums, so the result is the
/// same to the bit; a product by the constant term 1 is left out (it is exact).
/// The few SSE2 operations of [`quadric_fit`] (SSE2 is part of the x86-64
/// baseline, so these always run): the lane-wise IEEE sums and products, each lane
/// rounded exactly as the scalar operation.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
mod sse2 {
    use std::arch::x86_64::{__m128d, _mm_add_pd, _mm_cvtsd_f64, _mm_div_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd, _mm_sub_pd, _mm_unpackhi_pd};
    /// `[a, b]`
    #[inline(always)]
    pub(super) fn pair(a: f64, b: f64) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_set_pd(b, a) }
    }
    /// `[a, a]`
    #[inline(always)]
    pub(super) fn splat(a: f64) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_set1_pd(a) }
    }
    /// `a + b` lane-wise
    #[inline(always)]
    pub(super) fn add2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_add_pd(a, b) }
    }
    /// `a · b` lane-wise
    #[inline(always)]
    pub(super) fn mul2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_mul_pd(a, b) }
    }
    /// `a − b` lane-wise
    #[inline(always)]
    pub(super) fn sub2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_sub_pd(a, b) }
    }
    /// `a / b` lane-wise
    #[inline(always)]
    pub(super) fn div2(a: __m128d, b: __m128d) -> __m128d {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_div_pd(a, b) }
    }
    /// the first lane
    #[inline(always)]
    pub(super) fn lo(v: __m128d) -> f64 {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_cvtsd_f64(v) }
    }
    /// the second lane
    #[inline(always)]
    pub(super) fn hi(v: __m128d) -> f64 {
        // SAFETY: SSE2 is enabled (the cfg above)
        unsafe { _mm_cvtsd_f64(_mm_unpackhi_pd(v, v)) }
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
fn quadric_fit(pts: &[([f64; 3], f64)]) -> Option<([f64; 6], [f64; 6], f64, f64)> {
    if std::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX (just checked)
        let (m, b2, rhs) = unsafe { quadric_sums_avx(pts) };
        return solve_poly_fit(pts, [0, 1, 2, 3, 4, 5], &m, &b2, &rhs);
    }
    use sse2::{add2, hi, lo, mul2, pair, splat};
    let zero = splat(0.0);
    // mᵢⱼ for the row pairs (0, 1), (2, 3), (4, 5): `mp[j]` holds rows 2p and 2p + 1
    // of column j (for j ≤ 2p + 1; the upper entry (2p, 2p + 1) is not used)
    let (mut m0, mut m1, mut m2) = ([zero; 2], [zero; 4], [zero; 6]);
    let (mut c0, mut c1, mut c2) = ([zero; 2], [zero; 4], [zero; 6]);
    let mut r = [zero; 3];
    for &(q, w) in pts {
        let (x, y) = (q[0], q[1]);
        let (xx, xy, yy) = (x * x, x * y, y * y);
        let wv = splat(w);
        // w·fᵢ for the row pairs, and w·(w·fᵢ)
        let p0 = mul2(wv, pair(1.0, x));
        let p1 = mul2(wv, pair(y, xx));
        let p2 = mul2(wv, pair(xy, yy));
        let (q0, q1, q2) = (mul2(wv, p0), mul2(wv, p1), mul2(wv, p2));
        let f = [splat(x), splat(y), splat(xx), splat(xy), splat(yy)];
        let h = splat(q[2]);
        r[0] = add2(r[0], mul2(p0, h));
        r[1] = add2(r[1], mul2(p1, h));
        r[2] = add2(r[2], mul2(p2, h));
        // column 0 (f₀ = 1): the products are the factors themselves
        m0[0] = add2(m0[0], p0);
        m1[0] = add2(m1[0], p1);
        m2[0] = add2(m2[0], p2);
        c0[0] = add2(c0[0], q0);
        c1[0] = add2(c1[0], q1);
        c2[0] = add2(c2[0], q2);
        for j in 1..6 {
            let fj = f[j - 1];
            if j < 2 {
                m0[j] = add2(m0[j], mul2(p0, fj));
                c0[j] = add2(c0[j], mul2(q0, fj));
            }
            if j < 4 {
                m1[j] = add2(m1[j], mul2(p1, fj));
                c1[j] = add2(c1[j], mul2(q1, fj));
            }
            m2[j] = add2(m2[j], mul2(p2, fj));
            c2[j] = add2(c2[j], mul2(q2, fj));
        }
    }
    let mut m = [[0.0; 6]; 6];
    let mut b2 = [[0.0; 6]; 6];
    for (p, (mp, cp)) in [(&m0[..], &c0[..]), (&m1[..], &c1[..]), (&m2[..], &c2[..])].into_iter().enumerate() {
        for j in 0..=2 * p {
            m[2 * p][j] = lo(mp[j]);
            b2[2 * p][j] = lo(cp[j]);
        }
        for j in 0..=2 * p + 1 {
            m[2 * p + 1][j] = hi(mp[j]);
            b2[2 * p + 1][j] = hi(cp[j]);
        }
    }
    for i in 0..6 {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    let rhs = [lo(r[0]), hi(r[0]), lo(r[1]), hi(r[1]), lo(r[2]), hi(r[2])];
    solve_poly_fit(pts, [0, 1, 2, 3, 4, 5], &m, &b2, &rhs)
}

/// `(colᵀ b2 col` for the columns `c` and `d` of `inv`), each summed as
/// `Σᵢ Σⱼ (colᵢ · b2ᵢⱼ) · colⱼ` in this order (the two in the lanes of SSE2
/// registers where available).
fn sandwich_pair<const N: usize>(inv: &[[f64; N]; N], b2: &[[f64; N]; N], c: usize, d: usize) -> (f64, f64) {
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        use sse2::{add2, hi, lo, mul2, pair, splat};
        let col: [_; N] = std::array::from_fn(|i| pair(inv[i][c], inv[i][d]));
        let mut s = splat(0.0);
        for i in 0..N {
            for j in 0..N {
                s = add2(s, mul2(mul2(col[i], splat(b2[i][j])), col[j]));
            }
        }
        (lo(s), hi(s))
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
    {
        let one = |c: usize| {
            let mut s = 0.0;
            for i in 0..N {
                for j in 0..N {
                    s += inv[i][c] * b2[i][j] * inv[j][c];
                }
            }
            s
        };
        (one(c), one(d))
    }
}

/// The normal equations of [`quadric_fit`] with rows 2 to 5 four at a time in
/// AVX registers (rows 0 and 1 two at a time): per lane the same operations in
/// the same order as the scalar sums (AVX without FMA: every product and sum
/// rounded on its own), so the same bits. `(m, b2, rhs)`, both matrices filled
/// symmetrically from their lower triangles.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[target_feature(enable = "avx")]
fn quadric_sums_avx(pts: &[([f64; 3], f64)]) -> ([[f64; 6]; 6], [[f64; 6]; 6], [f64; 6]) {
    use std::arch::x86_64::{
        __m128d, __m256d, _mm256_add_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_set_pd, _mm256_setzero_pd, _mm_add_pd, _mm_mul_pd, _mm_set1_pd, _mm_set_pd,
        _mm_setzero_pd,
    };
    let (z2, z4) = (_mm_setzero_pd(), _mm256_setzero_pd());
    // rows 0, 1 (columns 0, 1) and rows 2..5 (columns 0..5); `c` for b2
    let (mut m0, mut c0, mut r0) = ([z2; 2], [z2; 2], z2);
    let (mut m1, mut c1, mut r1) = ([z4; 6], [z4; 6], z4);
    for &(q, w) in pts {
        let (x, y) = (q[0], q[1]);
        let (xx, xy, yy) = (x * x, x * y, y * y);
        let p0 = _mm_mul_pd(_mm_set1_pd(w), _mm_set_pd(x, 1.0));
        let q0 = _mm_mul_pd(_mm_set1_pd(w), p0);
        let w4 = _mm256_set1_pd(w);
        let p1 = _mm256_mul_pd(w4, _mm256_set_pd(yy, xy, xx, y));
        let q1 = _mm256_mul_pd(w4, p1);
        r0 = _mm_add_pd(r0, _mm_mul_pd(p0, _mm_set1_pd(q[2])));
        r1 = _mm256_add_pd(r1, _mm256_mul_pd(p1, _mm256_set1_pd(q[2])));
        // column 0 (f₀ = 1): the products are the factors themselves
        m0[0] = _mm_add_pd(m0[0], p0);
        c0[0] = _mm_add_pd(c0[0], q0);
        m1[0] = _mm256_add_pd(m1[0], p1);
        c1[0] = _mm256_add_pd(c1[0], q1);
        let x2 = _mm_set1_pd(x);
        m0[1] = _mm_add_pd(m0[1], _mm_mul_pd(p0, x2));
        c0[1] = _mm_add_pd(c0[1], _mm_mul_pd(q0, x2));
        let f = [x, y, xx, xy, yy];
        for j in 1..6 {
            let fj = _mm256_set1_pd(f[j - 1]);
            m1[j] = _mm256_add_pd(m1[j], _mm256_mul_pd(p1, fj));
            c1[j] = _mm256_add_pd(c1[j], _mm256_mul_pd(q1, fj));
        }
    }
    // SAFETY: plain reinterpretations of 16 and 32 bytes of f64 lanes (lowest first)
    let l2 = |v: __m128d| -> [f64; 2] { unsafe { std::mem::transmute(v) } };
    let l4 = |v: __m256d| -> [f64; 4] { unsafe { std::mem::transmute(v) } };
    let mut m = [[0.0; 6]; 6];
    let mut b2 = [[0.0; 6]; 6];
    for j in 0..2 {
        let (a, b) = (l2(m0[j]), l2(c0[j]));
        for i in j..2 {
            m[i][j] = a[i];
            b2[i][j] = b[i];
        }
    }
    for j in 0..6 {
        let (a, b) = (l4(m1[j]), l4(c1[j]));
        for i in 2.max(j)..6 {
            m[i][j] = a[i - 2];
            b2[i][j] = b[i - 2];
        }
    }
    for i in 0..6 {
        for j in 0..i {
            m[j][i] = m[i][j];
            b2[j][i] = b2[i][j];
        }
    }
    let (ra, rb) = (l2(r0), l4(r1));
    (m, b2, [ra[0], ra[1], rb[0], rb[1], rb[2], rb[3]])
}

/// [`weighted_poly_fit`] of the full quadric.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
fn quadric_fit(pts: &[([f64; 3], f64)]) -> Option<([f64; 6], [f64; 6], f64, f64)> {
    weighted_poly_fit::<6>(pts, [0, 1, 2, 3, 4, 5])
}

/// The rest of [`weighted_poly_fit`] from its (symmetric) normal equations `m β = rhs`
/// and the middle `b2 = Σ w² φ φᵀ` of the sandwich covariance.
fn solve_poly_fit<const N: usize>(
    pts: &[([f64; 3], f64)],
    terms: [usize; N],
    m: &[[f64; N]; N],
    b2: &[[f64; N]; N],
    rhs: &[f64; N],
) -> Option<([f64; N], [f64; N], f64, f64)> {
    let basis = |x: f64, y: f64| poly_basis(x, y, &terms);
    let (inv, pivot) = cholesky_inverse_pivot(m)?;
    let mut beta = [0.0; N];
    for i in 0..N {
        beta[i] = (0..N).map(|j| inv[i][j] * rhs[j]).sum();
    }
    let (mut ss, mut sw) = (0.0, 0.0);
    #[allow(unused_assignments)]
    let mut rest = pts;
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    {
        // the weighted squared residuals of two points at a time (one per lane),
        // summed in point order
        use sse2::{add2, hi, lo, mul2, pair, splat, sub2};
        let start = splat(std::iter::empty::<f64>().sum());
        let bv = beta.map(splat);
        let mut two = pts.chunks_exact(2);
        for p in two.by_ref() {
            let ((q0, w0), (q1, w1)) = (p[0], p[1]);
            let (x, y) = (pair(q0[0], q1[0]), pair(q0[1], q1[1]));
            let all = [splat(1.0), x, y, mul2(x, x), mul2(x, y), mul2(y, y)];
            let mut fit = start;
            for i in 0..N {
                fit = add2(fit, mul2(bv[i], all[terms[i]]));
            }
            let r = sub2(pair(q0[2], q1[2]), fit);
            let wrr = mul2(mul2(pair(w0, w1), r), r);
            ss += lo(wrr);
            sw += w0;
            ss += hi(wrr);
            sw += w1;
        }
        rest = two.remainder();
    }
    for &(q, w) in rest {
        let f = basis(q[0], q[1]);
        let r = q[2] - (0..N).map(|i| beta[i] * f[i]).sum::<f64>();
        ss += w * r * r;
        sw += w;
    }
    let n = pts.len() as f64;
    let dof = (n - N as f64).max(1.0);
    let sigma2 = if sw > 0.0 { ss / sw * n / dof } else { 0.0 };
    // diag of inv · b2 · inv, but for the constant term, whose variance no caller reads
    let mut var = [0.0; N];
    let mut c = 0;
    while c < N {
        if terms[c] == 0 {
            c += 1;
            continue;
        }
        // this column and the next one at once
        let d = if c + 1 < N && terms[c + 1] != 0 { c + 1 } else { c };
        let (sc, sd) = sandwich_pair(&inv, b2, c, d);
        var[c] = sigma2 * sc.max(0.0);
        var[d] = sigma2 * sd.max(0.0);
        c = d + 1;
    }
    Some((beta, var, sigma2.sqrt(), pivot))
}

/// Fits a quadric (or a plane, with few points) over the tangent plane of `n0` at
/// `centre` to the points `pts` (world positions, weights), all within `r`.
fn local_fit(centre: [f64; 3], n0: [f64; 3], r: f64, pts: &[([f64; 3], f64)], buf: &mut Vec<([f64; 3], f64)>) -> Option<LocalFit> {
    // tangent axes along the principal directions of the points' spread, so that a
    // neighbourhood too thin to fix one quadratic term is thin along an axis
    let a0 = any_orthogonal(n0);
    let b0 = cross(n0, a0);
    let (mut sxx, mut sxy, mut syy, mut sw) = (0.0, 0.0, 0.0, 0.0);
    for &(p, w) in pts {
        let q = sub(p, centre);
        let (x, y) = (dot(q, a0), dot(q, b0));
        sxx += w * x * x;
        sxy += w * x * y;
        syy += w * y * y;
        sw += w;
    }
    let (a, b) = if sw > 0.0 {
        let (_, _, v) = sym2_eigen(sxx, sxy, syy);
        let a = add(scale(a0, v[0]), scale(b0, v[1]));
        (a, cross(n0, a))
    } else {
        (a0, b0)
    };
    buf.clear();
    let inv_r = 1.0 / r;
    for &(p, w) in pts {
        let q = scale(sub(p, centre), inv_r);
        buf.push(([dot(q, a), dot(q, b), dot(q, n0)], w));
    }
    // the full quadric; where the points barely determine it (all on or near two
    // lines, as on a cylinder tessellated by long strips) also the quadrics without
    // x² and without y², keeping the best determined normal
    let mut quad: Option<([f64; 6], [f64; 6], f64)> = None;
    if buf.len() >= 9 {
        let full = quadric_fit(buf);
        let ill = full.as_ref().is_none_or(|f| f.3 < 1e-6);
        quad = full.map(|f| (f.0, f.1, f.2));
        if ill {
            let expand = |(b, v, r, _): ([f64; 5], [f64; 5], f64, f64), skip: usize| {
                let mut bb = [0.0; 6];
                let mut vv = [0.0; 6];
                let mut j = 0;
                for k in 0..6 {
                    if k != skip {
                        bb[k] = b[j];
                        vv[k] = v[j];
                        j += 1;
                    }
                }
                (bb, vv, r)
            };
            let no_xx = weighted_poly_fit::<5>(buf, [0, 1, 2, 4, 5]).map(|f| expand(f, 3));
            let no_yy = weighted_poly_fit::<5>(buf, [0, 1, 2, 3, 4]).map(|f| expand(f, 5));
            for cand in [no_xx, no_yy].into_iter().flatten() {
                let better = match &quad {
                    None => true,
                    Some(q) => cand.1[1] + cand.1[2] < q.1[1] + q.1[2],
                };
                if better {
                    quad = Some(cand);
                }
            }
        }
    }
    if let Some((beta, var, res)) = quad {
        let (gx, gy) = (beta[1], beta[2]);
        let normal = unit(add(add(scale(a, -gx), scale(b, -gy)), n0))?;
        // Hessian in world units
        let (hxx, hxy, hyy) = (2.0 * beta[3] * inv_r, beta[4] * inv_r, 2.0 * beta[5] * inv_r);
        let g = (1.0 + gx * gx + gy * gy).sqrt();
        let (l1, l2, v) = sym2_eigen(hxx / g, hxy / g, hyy / g);
        let (kmaj, kmin, dir2) = if l1.abs() >= l2.abs() { (l1, l2, v) } else { (l2, l1, [-v[1], v[0]]) };
        let d = add(scale(a, dir2[0]), scale(b, dir2[1]));
        let major_dir = unit(sub(d, scale(normal, dot(d, normal)))).unwrap_or([0.0; 3]);
        let ks = (4.0 * var[3] + 2.0 * var[4] + 4.0 * var[5]).sqrt() * inv_r;
        return Some(LocalFit { normal, kappa: [kmaj, kmin], major_dir, kappa_sigma: ks, normal_sigma: (var[1] + var[2]).sqrt(), residual: res * r });
    }
    if buf.len() >= 3 {
        if let Some((beta, var, res, _)) = weighted_poly_fit::<3>(buf, [0, 1, 2]) {
            let normal = unit(add(add(scale(a, -beta[1]), scale(b, -beta[2])), n0))?;
            return Some(LocalFit {
                normal,
                kappa: [0.0, 0.0],
                major_dir: [0.0; 3],
                kappa_sigma: f64::INFINITY,
                normal_sigma: (var[1] + var[2]).sqrt(),
                residual: res * r,
            });
        }
    }
    None
}

/// Scratch space of one worker.
struct Scratch {
    verts: StampSet,
    frontier: Vec<u32>,
    next: Vec<u32>,
    /// `(vertex, slot, squared distance)` of the neighbourhood
    pts: Vec<(u32, u32, f64)>,
    rings: usize,
    wpts: Vec<([f64; 3], f64)>,
    buf: Vec<([f64; 3], f64)>,
}
impl Scratch {
    /// Scratch for a mesh of `nv` vertices.
    fn new(nv: usize) -> Self {
        Self { verts: StampSet::new(nv), frontier: Vec::new(), next: Vec::new(), pts: Vec::new(), rings: 0, wpts: Vec::new(), buf: Vec::new() }
    }
}

/// Read-only context of the per-slot work.
struct Ctx<'a> {
    mesh: &'a Mesh,
    topo: &'a Topology,
    slot_vertex: &'a [u32],
    /// triangles of each slot's sheet at its vertex
    slot_tri_offsets: &'a [usize],
    slot_tris: &'a [u32],
    rings: &'a Rings,
    opts: &'a EstimateOptions,
}

/// What pass 1 yields per slot: the fit, the neighbourhood radius, its size and ring
/// count, and whether the sheet's faces spread too far for a tangent plane.
type Pass1 = (LocalFit, f64, u32, u8, bool);

impl Ctx<'_> {
    fn slot_triangles(&self, s: usize) -> &[u32] {
        &self.slot_tris[self.slot_tri_offsets[s]..self.slot_tri_offsets[s + 1]]
    }

    /// Starts the neighbourhood of slot `s` (ring 0: the vertex itself).
    fn gather_start(&self, s: usize, sc: &mut Scratch) {
        let v = self.slot_vertex[s];
        sc.verts.clear();
        sc.pts.clear();
        sc.frontier.clear();
        sc.verts.insert(v);
        sc.pts.push((v, s as u32, 0.0));
        sc.frontier.push(s as u32);
        sc.rings = 0;
    }

    /// Adds the next topological ring: the corners of the sheets of the current
    /// frontier. Sheets never cross a crease, so neither does the neighbourhood.
    /// Returns false if nothing was added.
    fn gather_ring(&self, s: usize, sc: &mut Scratch) -> bool {
        let pv = self.mesh.positions[self.slot_vertex[s] as usize];
        let cap = self.opts.max_neighbours.max(3);
        sc.next.clear();
        let before = sc.pts.len();
        'rings: for i in 0..sc.frontier.len() {
            let f = sc.frontier[i] as usize;
            for &(u, su) in self.rings.of(f) {
                if sc.pts.len() >= cap {
                    break 'rings;
                }
                if sc.verts.insert(u) {
                    let d = sub(self.mesh.positions[u as usize], pv);
                    sc.pts.push((u, su, dot(d, d)));
                    sc.next.push(su);
                }
            }
        }
        std::mem::swap(&mut sc.frontier, &mut sc.next);
        sc.rings += 1;
        sc.pts.len() > before
    }

    /// The weighted world points of the neighbourhood and its radius.
    fn weighted_points(&self, sc: &mut Scratch) -> f64 {
        let r2max = sc.pts.iter().fold(0.0f64, |m, p| m.max(p.2));
        let big_r2 = 1.5625 * r2max;
        sc.wpts.clear();
        for &(u, _, d2) in &sc.pts {
            let w = if big_r2 > 0.0 { (1.0 - d2 / big_r2).powi(2) } else { 1.0 };
            sc.wpts.push((self.mesh.positions[u as usize], w));
        }
        r2max.sqrt()
    }

    /// Area-weighted oriented face normal of slot `s`'s sheet, and whether the
    /// sheet's face normals spread too far for a tangent plane (their resultant
    /// below [`SINGULAR_RESULTANT`] of the area).
    fn sheet_normal(&self, s: usize) -> ([f64; 3], bool) {
        let (mut n, mut a) = ([0.0; 3], 0.0);
        for &t in self.slot_triangles(s) {
            let tu = t as usize;
            n = add(n, scale(self.topo.face_normals[tu], self.topo.areas[tu]));
            a += self.topo.areas[tu];
        }
        (unit(n).unwrap_or([0.0; 3]), a > 0.0 && norm(n) < SINGULAR_RESULTANT * a)
    }

    /// Pass 1 for slot `s`: normal and curvature by the adaptive local fit.
    fn pass1(&self, s: usize, sc: &mut Scratch) -> Pass1 {
        let none = LocalFit { normal: [0.0; 3], kappa: [0.0; 2], major_dir: [0.0; 3], kappa_sigma: f64::INFINITY, normal_sigma: f64::INFINITY, residual: 0.0 };
        let (n_face, spread) = self.sheet_normal(s);
        let pv = self.mesh.positions[self.slot_vertex[s] as usize];
        let target = self.opts.target_normal_error_deg.to_radians();
        let max_rings = self.opts.max_rings.max(self.opts.rings).max(1);
        self.gather_start(s, sc);
        let mut more = true;
        for _ in 0..self.opts.rings.max(1) {
            more = self.gather_ring(s, sc);
        }
        let mut best: Option<Pass1> = None;
        loop {
            let count = sc.pts.len();
            let can_grow = more && sc.rings < max_rings && count < self.opts.max_neighbours;
            if count < self.opts.min_neighbours && can_grow {
                more = self.gather_ring(s, sc);
                continue;
            }
            let r = self.weighted_points(sc);
            if !(r > 0.0) {
                break;
            }
            let mut n0 = n_face;
            if dot(n0, n0) == 0.0 {
                n0 = pca_normal(&sc.wpts).unwrap_or([0.0, 0.0, 1.0]);
            }
            // refit in the frame of the fitted normal while it moves (a tilted frame
            // biases the quadric by the surface's cubic terms)
            let mut fit = local_fit(pv, n0, r, &sc.wpts, &mut sc.buf);
            let mut frame = n0;
            for _ in 0..3 {
                let Some(f) = fit else { break };
                if dot(f.normal, frame) >= REFIT_COS {
                    break;
                }
                frame = f.normal;
                match local_fit(pv, frame, r, &sc.wpts, &mut sc.buf) {
                    Some(f2) => fit = Some(f2),
                    None => break,
                }
            }
            match fit {
                Some(mut f) => {
                    if dot(f.normal, n_face) < 0.0 {
                        f.normal = scale(f.normal, -1.0);
                        f.major_dir = scale(f.major_dir, -1.0);
                        f.kappa = [-f.kappa[0], -f.kappa[1]];
                    }
                    // keep the best determined fit: a quadric over a plane, then the
                    // smaller predicted normal error; stop growing once a ring makes it
                    // worse (model error, not noise, dominates the residual)
                    let better = match &best {
                        None => true,
                        Some((b, ..)) => {
                            let (fq, bq) = (f.kappa_sigma.is_finite(), b.kappa_sigma.is_finite());
                            (fq && !bq) || (fq == bq && f.normal_sigma < b.normal_sigma)
                        }
                    };
                    if better {
                        best = Some((f, r, count as u32, sc.rings as u8, spread));
                    }
                    if better && f.normal_sigma > target && can_grow {
                        more = self.gather_ring(s, sc);
                        continue;
                    }
                }
                None => {
                    if can_grow {
                        more = self.gather_ring(s, sc);
                        continue;
                    }
                }
            }
            break;
        }
        best.unwrap_or((LocalFit { normal: n_face, ..none }, 0.0, sc.pts.len() as u32, sc.rings as u8, spread))
    }

    /// Pass 2 for slot `s`: covariance of the neighbourhood normals.
    /// Returns `(ruling or None, signal, spread)`.
    fn pass2(&self, s: usize, rings: u8, normals: &[[f64; 3]], sigma: f64, sc: &mut Scratch) -> (Option<[f64; 3]>, f64, f64) {
        let ns = normals[s];
        if dot(ns, ns) == 0.0 {
            return (None, 0.0, 0.0);
        }
        self.gather_start(s, sc);
        for _ in 0..rings.max(1) {
            if !self.gather_ring(s, sc) {
                break;
            }
        }
        let r2max = sc.pts.iter().fold(0.0f64, |m, p| m.max(p.2));
        let big_r2 = 1.5625 * r2max;
        let mut sw = 0.0;
        let mut mean = [0.0; 3];
        sc.wpts.clear();
        for &(_, slot, d2) in &sc.pts {
            let mut n = normals[slot as usize];
            if dot(n, ns) < 0.0 {
                n = scale(n, -1.0);
            }
            let w = if big_r2 > 0.0 { (1.0 - d2 / big_r2).powi(2) } else { 1.0 };
            sc.wpts.push((n, w));
            mean = add(mean, scale(n, w));
            sw += w;
        }
        if sw <= 0.0 {
            return (None, 0.0, 0.0);
        }
        mean = scale(mean, 1.0 / sw);
        let a = any_orthogonal(ns);
        let b = cross(ns, a);
        let (mut caa, mut cab, mut cbb, mut cnn) = (0.0, 0.0, 0.0, 0.0);
        for &(n, w) in &sc.wpts {
            let d = sub(n, mean);
            let (da, db, dn) = (dot(d, a), dot(d, b), dot(d, ns));
            caa += w * da * da;
            cab += w * da * db;
            cbb += w * db * db;
            cnn += w * dn * dn;
        }
        let (caa, cab, cbb, cnn) = (caa / sw, cab / sw, cbb / sw, cnn / sw);
        let spread = (caa + cbb + cnn).sqrt();
        let (l1, l2, v) = sym2_eigen(caa, cab, cbb);
        let signal = if l1 > 0.0 { (1.0 - l2.max(0.0) / l1).clamp(0.0, 1.0) } else { 0.0 };
        let d1 = add(scale(a, v[0]), scale(b, v[1]));
        let floor = self.opts.min_ruling_spread_deg.to_radians().max(3.0 * sigma);
        let ruling = if l1.max(0.0).sqrt() >= floor && signal >= self.opts.min_ruling_signal { unit(cross(ns, d1)) } else { None };
        (ruling, signal, spread)
    }
}

/// Normal of the weighted least-squares plane through the points (unoriented).
fn pca_normal(pts: &[([f64; 3], f64)]) -> Option<[f64; 3]> {
    let mut sw = 0.0;
    let mut c = [0.0; 3];
    for &(p, w) in pts {
        c = add(c, scale(p, w));
        sw += w;
    }
    if !(sw > 0.0) {
        return None;
    }
    c = scale(c, 1.0 / sw);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for &(p, w) in pts {
        let d = nalgebra::Vector3::from(sub(p, c));
        m += d * d.transpose() * w;
    }
    let eig = m.symmetric_eigen();
    let (i, _) = eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |acc, (i, &l)| if l < acc.1 { (i, l) } else { acc });
    let v = eig.eigenvectors.column(i);
    unit([v[0], v[1], v[2]])
}

/// Scratch spaces handed to the workers of [`Pass1s::run`] and [`Pass2s::run`] and back: rayon starts
/// many more jobs than it has threads, and each would otherwise allocate (and
/// fault in) its own vertex-sized [`StampSet`].
struct ScratchPool {
    nv: usize,
    free: std::sync::Mutex<Vec<Scratch>>,
}
/// A [`Scratch`] on loan from a [`ScratchPool`], returned when dropped.
struct Lease<'a> {
    pool: &'a ScratchPool,
    sc: Option<Scratch>,
}
impl ScratchPool {
    fn lease(&self) -> Lease<'_> {
        let sc = self.free.lock().ok().and_then(|mut f| f.pop()).unwrap_or_else(|| Scratch::new(self.nv));
        Lease { pool: self, sc: Some(sc) }
    }
}
impl Drop for Lease<'_> {
    fn drop(&mut self) {
        if let (Some(sc), Ok(mut free)) = (self.sc.take(), self.pool.free.lock()) {
            free.push(sc);
        }
    }
}
impl Lease<'_> {
    fn get(&mut self) -> &mut Scratch {
        let nv = self.pool.nv;
        self.sc.get_or_insert_with(|| Scratch::new(nv))
    }
}

/// Slots per job of [`Pass1s::run`] and [`Pass2s::run`].
const SLOT_CHUNK: usize = 2048;

/// Pass 1 over all slots, one array per figure (written in place by the workers,
/// which hand these arrays on to [`Estimates`] without further copies).
struct Pass1s {
    normal: Vec<[f64; 3]>,
    kappa: Vec<[f64; 2]>,
    major_dir: Vec<[f64; 3]>,
    kappa_sigma: Vec<f64>,
    normal_sigma: Vec<f64>,
    residual: Vec<f64>,
    /// the neighbourhood radius
    radius: Vec<f64>,
    /// the neighbourhood size
    count: Vec<u32>,
    /// the neighbourhood's rings
    rings: Vec<u8>,
    /// whether the sheet's faces spread too far for a tangent plane
    spread: Vec<bool>,
}

impl Pass1s {
    /// [`Ctx::pass1`] of every slot, in parallel if asked (the same result: every
    /// slot is computed on its own, the scratch carries nothing from one to the next).
    fn run(ctx: &Ctx, n: usize, nv: usize, parallel: bool) -> Pass1s {
        let mut out = Pass1s {
            normal: vec![[0.0; 3]; n],
            kappa: vec![[0.0; 2]; n],
            major_dir: vec![[0.0; 3]; n],
            kappa_sigma: vec![0.0; n],
            normal_sigma: vec![0.0; n],
            residual: vec![0.0; n],
            radius: vec![0.0; n],
            count: vec![0; n],
            rings: vec![0; n],
            spread: vec![false; n],
        };
        type Chunk<'a> = (
            &'a mut [[f64; 3]],
            &'a mut [[f64; 2]],
            &'a mut [[f64; 3]],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [f64],
            &'a mut [u32],
            &'a mut [u8],
            &'a mut [bool],
        );
        let fill = |start: usize, c: Chunk, sc: &mut Scratch| {
            for i in 0..c.0.len() {
                let (f, r, count, rings, spread) = ctx.pass1(start + i, sc);
                c.0[i] = f.normal;
                c.1[i] = f.kappa;
                c.2[i] = f.major_dir;
                c.3[i] = f.kappa_sigma;
                c.4[i] = f.normal_sigma;
                c.5[i] = f.residual;
                c.6[i] = r;
                c.7[i] = count;
                c.8[i] = rings;
                c.9[i] = spread;
            }
        };
        let o = &mut out;
        if parallel {
            let pool = ScratchPool { nv, free: std::sync::Mutex::new(Vec::new()) };
            (
                o.normal.par_chunks_mut(SLOT_CHUNK),
                o.kappa.par_chunks_mut(SLOT_CHUNK),
                o.major_dir.par_chunks_mut(SLOT_CHUNK),
                o.kappa_sigma.par_chunks_mut(SLOT_CHUNK),
                o.normal_sigma.par_chunks_mut(SLOT_CHUNK),
                o.residual.par_chunks_mut(SLOT_CHUNK),
                o.radius.par_chunks_mut(SLOT_CHUNK),
                o.count.par_chunks_mut(SLOT_CHUNK),
                o.rings.par_chunks_mut(SLOT_CHUNK),
                o.spread.par_chunks_mut(SLOT_CHUNK),
            )
                .into_par_iter()
                .enumerate()
                // one chunk per job: a job is not split once it runs, and the last
                // ones would otherwise leave a core idle for tens of milliseconds
                .with_max_len(1)
                .for_each_init(|| pool.lease(), |sc, (k, c)| fill(k * SLOT_CHUNK, c, sc.get()));
        } else {
            let mut sc = Scratch::new(nv);
            let c = (
                &mut o.normal[..],
                &mut o.kappa[..],
                &mut o.major_dir[..],
                &mut o.kappa_sigma[..],
                &mut o.normal_sigma[..],
                &mut o.residual[..],
                &mut o.radius[..],
                &mut o.count[..],
                &mut o.rings[..],
                &mut o.spread[..],
            );
            fill(0, c, &mut sc);
        }
        out
    }
}

/// Pass 2 over all slots: rulings, their signal and the normals' spread.
struct Pass2s {
    ruling: Vec<Option<[f64; 3]>>,
    signal: Vec<f64>,
    spread: Vec<f64>,
}

impl Pass2s {
    /// `f(slot, scratch)` of every slot, in parallel if asked (the same result).
    fn run<F: Fn(usize, &mut Scratch) -> (Option<[f64; 3]>, f64, f64) + Sync>(n: usize, nv: usize, parallel: bool, f: F) -> Pass2s {
        let mut out = Pass2s { ruling: vec![None; n], signal: vec![0.0; n], spread: vec![0.0; n] };
        type Chunk<'a> = (&'a mut [Option<[f64; 3]>], &'a mut [f64], &'a mut [f64]);
        let fill = |start: usize, c: Chunk, sc: &mut Scratch| {
            for i in 0..c.0.len() {
                (c.0[i], c.1[i], c.2[i]) = f(start + i, sc);
            }
        };
        let o = &mut out;
        if parallel {
            let pool = ScratchPool { nv, free: std::sync::Mutex::new(Vec::new()) };
            (o.ruling.par_chunks_mut(SLOT_CHUNK), o.signal.par_chunks_mut(SLOT_CHUNK), o.spread.par_chunks_mut(SLOT_CHUNK))
                .into_par_iter()
                .enumerate()
                // one chunk per job: a job is not split once it runs, and the last
                // ones would otherwise leave a core idle for tens of milliseconds
                .with_max_len(1)
                .for_each_init(|| pool.lease(), |sc, (k, c)| fill(k * SLOT_CHUNK, c, sc.get()));
        } else {
            let mut sc = Scratch::new(nv);
            fill(0, (&mut o.ruling[..], &mut o.signal[..], &mut o.spread[..]), &mut sc);
        }
        out
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    let (_, x, _) = v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    *x
}

/// Checks a mesh for emptiness, non-finite positions and bad indices.
pub(crate) fn validate_mesh(mesh: &Mesh) -> Result<()> {
    if mesh.positions.is_empty() || mesh.triangles.is_empty() {
        return Err(Error::Geometry("empty mesh".into()));
    }
    let nv = mesh.positions.len();
    let bad_position = |p: &[f64; 3]| !p.iter().all(|x| x.is_finite());
    let bad_triangle = |t: &[u32; 3]| t.iter().any(|&v| v as usize >= nv);
    // the first offender either way
    let (position, triangle) = if nv > 100_000 {
        (mesh.positions.par_iter().position_first(bad_position), mesh.triangles.par_iter().position_first(bad_triangle))
    } else {
        (mesh.positions.iter().position(bad_position), mesh.triangles.iter().position(bad_triangle))
    };
    if let Some(i) = position {
        return Err(Error::NonFinite(format!("mesh vertex {i}")));
    }
    if let Some((i, t)) = triangle.map(|i| (i, mesh.triangles[i])) {
        return Err(Error::Geometry(format!("triangle {i} refers to vertex {t:?}, but the mesh has {nv} vertices")));
    }
    Ok(())
}

/// Estimates normals, rulings, flatness and discrete Gaussian curvature of every vertex.
///
/// See the [module documentation](self) for the method. Weld the mesh first
/// ([`weld`]) if it may have split vertices at seams. Near-linear in the mesh size;
/// the per-vertex work runs on rayon above [`EstimateOptions::parallel_threshold`] vertices.
///
/// # Errors
/// [`Error::Geometry`] for an empty mesh (`"empty mesh"`) or out-of-range indices,
/// [`Error::NonFinite`] for NaN or infinite positions, [`Error::Geometry`] for
/// meaningless options.
pub fn estimate(mesh: &Mesh, opts: &EstimateOptions) -> Result<Estimates> {
    validate_mesh(mesh)?;
    if opts.rings == 0 || !opts.sharp_angle_deg.is_finite() || !opts.target_normal_error_deg.is_finite() {
        return Err(Error::Geometry("estimate options: need at least one ring and finite angles".into()));
    }
    let nv = mesh.positions.len();
    let parallel = nv > opts.parallel_threshold;
    let sharp_cos = opts.sharp_angle_deg.to_radians().cos();
    let mut topo = Topology::build(mesh, sharp_cos, parallel);
    let mut slots = Slots::build(mesh, &topo, parallel);
    let mut p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
    // creases that position noise explains are not creases: with the noise level of
    // this first pass, classify again and redo the pass if anything changed
    // (the noise at an edge: the median residual over the mesh, unless a
    // well-determined fit at one of its endpoints is exact, far below that: an exact
    // plane on one side keeps a crease however coarse the other side is)
    let healthy = |p1: &Pass1s, s: usize| p1.count[s] as usize >= opts.min_neighbours.max(9) && p1.kappa_sigma[s].is_finite();
    let healthy_residuals: Vec<f64> = if parallel {
        (0..p1.count.len()).into_par_iter().with_min_len(4096).filter(|&s| healthy(&p1, s)).map(|s| p1.residual[s]).collect()
    } else {
        (0..p1.count.len()).filter(|&s| healthy(&p1, s)).map(|s| p1.residual[s]).collect()
    };
    let sigma = median(healthy_residuals);
    let edge_sigma = |t: usize, k: usize| {
        let tri = mesh.triangles[t];
        let ends = [tri[k], tri[(k + 1) % 3]];
        let mut best = f64::INFINITY;
        let u = topo.adjacent[t][k];
        for tt in [t as u32, u] {
            if tt == NO_TRIANGLE {
                continue;
            }
            let tt = tt as usize;
            for c in 0..3 {
                if ends.contains(&mesh.triangles[tt][c]) {
                    let x = slots.corner_slots[tt][c] as usize;
                    if healthy(&p1, x) {
                        best = best.min(p1.residual[x]);
                    }
                }
            }
        }
        // a side far below the mesh's noise level is exact (a plane of a CAD
        // model): noise would show on both sides, so the crease is real
        if best < 0.1 * sigma {
            best
        } else {
            sigma
        }
    };
    // (noise only turns creases smooth: without any there is nothing to redo)
    let any_sharp = if parallel {
        topo.edge_kind.par_iter().with_min_len(4096).any(|k| k.contains(&EdgeKind::Sharp))
    } else {
        topo.edge_kind.iter().any(|k| k.contains(&EdgeKind::Sharp))
    };
    // a mesh whose vertices nearly all lie on its creases or its boundary (a hull of
    // points on edge curves, a coarse faceted band) has no smooth region for noise to
    // show in: its local fits' residuals measure its facets, and its creases stay as
    // found
    let hull_like = !opts.noise_free && topo.off_crease_share(mesh) <= HULL_LIKE_OFF_CREASE_SHARE;
    if sigma > 0.0 && any_sharp && !opts.noise_free && !hull_like {
        let refined = topo.classify_creases(mesh, sharp_cos, &edge_sigma, parallel);
        if refined != topo.edge_kind {
            topo.edge_kind = refined;
            slots = Slots::build(mesh, &topo, parallel);
            p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
        }
    }
    // creases that fade out, continued where the mesh is clean: noise puts angle
    // defects at every vertex, and a crease would wander along them (a CAD model's
    // faces meet along their edges, which its samples carry already)
    if !opts.noise_free && (hull_like || sigma < FADING_CREASE_NOISE_REL * mean_longest_edge(mesh, &topo)) {
        let before = topo.edge_kind.clone();
        topo.extend_fading_creases(mesh);
        if topo.edge_kind != before {
            slots = Slots::build(mesh, &topo, parallel);
            p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
        }
    }
    let Slots { corner_slots, slot_vertex, sheets, rings } = slots;
    let (slot_tri_offsets, slot_tris) = match &sheets {
        Some((o, t)) => (&o[..], &t[..]),
        None => (&topo.vertex_triangle_offsets[..], &topo.vertex_triangles[..]),
    };
    let nslots = slot_vertex.len();
    let ctx = Ctx { mesh, topo: &topo, slot_vertex: &slot_vertex, slot_tri_offsets, slot_tris, rings: &rings, opts };
    let normals = std::mem::take(&mut p1.normal);
    let normal_sigma = std::mem::take(&mut p1.normal_sigma);
    // singular slots: the faces around the vertex share no tangent plane (a cone's
    // apex), or the sheet is too small to fit (a lone facet between creases)
    let singular: Vec<bool> = map_range(nslots, parallel, |s| p1.spread[s] || p1.count[s] < 4);
    // pass 2: rulings, signal and spread (beside it, the median normal error)
    let pass2 = || match opts.ruling_method {
        RulingMethod::NormalCovariance => Pass2s::run(nslots, nv, parallel, |s, sc| ctx.pass2(s, p1.rings[s], &normals, normal_sigma[s].min(1.0), sc)),
        RulingMethod::Curvature => {
            let mut p2 = Pass2s { ruling: Vec::with_capacity(nslots), signal: Vec::with_capacity(nslots), spread: Vec::with_capacity(nslots) };
            for s in 0..nslots {
                let (k1, k2) = (p1.kappa[s][0].abs(), p1.kappa[s][1].abs());
                let signal = if k1 > 0.0 { 1.0 - k2 / k1 } else { 0.0 };
                let spread = k1 * p1.radius[s];
                let floor = opts.min_ruling_spread_deg.to_radians().max(3.0 * normal_sigma[s].min(1.0));
                let decided = spread >= floor && signal >= opts.min_ruling_signal && k1 > 3.0 * p1.kappa_sigma[s];
                let ruling = if decided { unit(cross(normals[s], p1.major_dir[s])) } else { None };
                p2.ruling.push(ruling);
                p2.signal.push(signal);
                p2.spread.push(spread);
            }
            p2
        }
    };
    let median_sigma = || median(normal_sigma[..nv].to_vec());
    let (p2, median_normal_sigma) = if parallel { rayon::join(pass2, median_sigma) } else { (pass2(), median_sigma()) };

    // angle defects and vertex areas
    let mut summary = EstimateSummary::default();
    let nt = mesh.triangles.len();
    // per vertex over its (non-degenerate) triangles in increasing order: the sums
    // of a loop over the triangles; every corner's angle is computed once, here
    let per_vertex = |v: usize| -> (f64, (f64, bool)) {
        let (mut angle, mut area, mut boundary) = (AngleSum::default(), 0.0, false);
        for &t in topo.triangles_of(v) {
            let t = t as usize;
            let tri = mesh.triangles[t];
            let c = tri.iter().position(|&u| u as usize == v).unwrap_or(0);
            angle.add(corner_vectors(mesh, t, c));
            area += topo.areas[t] / 3.0;
            // the edges at v: c (from v) and c + 2 (to v)
            for k in [c, (c + 2) % 3] {
                boundary |= matches!(topo.edge_kind[t][k], EdgeKind::Boundary | EdgeKind::NonManifold);
            }
        }
        (angle.total(), (area, boundary))
    };
    type Sums = (Vec<f64>, (Vec<f64>, Vec<bool>));
    let (angle_sum, (vertex_area, mut on_boundary)): Sums =
        if parallel { (0..nv).into_par_iter().with_min_len(4096).map(per_vertex).unzip() } else { (0..nv).map(per_vertex).unzip() };
    // each edge once (from its lower triangle, or its only one): the kinds counted
    // on all threads, the lengths summed in order
    let kinds_of = |t: usize| -> [usize; 4] {
        let mut count = [0usize; 4];
        if topo.degenerate[t] {
            return count;
        }
        for c in 0..3 {
            let u = topo.adjacent[t][c];
            if u == NO_TRIANGLE || (u as usize) > t {
                count[0] += 1;
                match topo.edge_kind[t][c] {
                    EdgeKind::Sharp => count[1] += 1,
                    EdgeKind::Boundary => count[2] += 1,
                    EdgeKind::NonManifold => count[3] += 1,
                    EdgeKind::Smooth => {}
                }
            }
        }
        count
    };
    let plus = |a: [usize; 4], b: [usize; 4]| std::array::from_fn(|k| a[k] + b[k]);
    let counts: [usize; 4] =
        if parallel { (0..nt).into_par_iter().with_min_len(4096).map(kinds_of).reduce(|| [0; 4], plus) } else { (0..nt).map(kinds_of).fold([0; 4], plus) };
    let edge_count = counts[0];
    summary.sharp_edges = counts[1];
    summary.boundary_edges = counts[2];
    summary.non_manifold_edges = counts[3];
    // the edge lengths of triangles `range`, in order
    let edge_lengths = |range: std::ops::Range<usize>, out: &mut Vec<f64>| {
        for t in range {
            if topo.degenerate[t] {
                continue;
            }
            let tri = mesh.triangles[t];
            for c in 0..3 {
                let u = topo.adjacent[t][c];
                if u == NO_TRIANGLE || (u as usize) > t {
                    out.push(norm(sub(mesh.positions[tri[(c + 1) % 3] as usize], mesh.positions[tri[c] as usize])));
                }
            }
        }
    };
    // measured on all threads a round of blocks at a time, summed in order
    let mut edge_len_sum = 0.0;
    const BLOCK: usize = 8192;
    let round = if parallel { 64 * BLOCK } else { nt.max(1) };
    for start in (0..nt).step_by(round) {
        let end = (start + round).min(nt);
        let lengths: Vec<Vec<f64>> = if parallel {
            (start..end)
                .into_par_iter()
                .step_by(BLOCK)
                .map(|b| {
                    let mut out = Vec::with_capacity(3 * BLOCK);
                    edge_lengths(b..(b + BLOCK).min(end), &mut out);
                    out
                })
                .collect()
        } else {
            let mut out = Vec::new();
            edge_lengths(start..end, &mut out);
            vec![out]
        };
        for l in lengths.iter().flatten() {
            edge_len_sum += l;
        }
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if topo.degenerate[t] {
            summary.degenerate_triangles += 1;
            for &v in tri {
                on_boundary[v as usize] = true;
            }
        }
    }
    let mut angle_defect = vec![0.0; nv];
    let mut gaussian_curvature = vec![0.0; nv];
    let mut multi_slot = vec![false; nv];
    for &v in &slot_vertex[nv..] {
        multi_slot[v as usize] = true;
    }
    for v in 0..nv {
        if topo.triangles_of(v).is_empty() {
            summary.isolated_vertices += 1;
            continue;
        }
        if on_boundary[v] {
            continue;
        }
        let d = 2.0 * PI - angle_sum[v];
        angle_defect[v] = d;
        if vertex_area[v] > 0.0 {
            gaussian_curvature[v] = d / vertex_area[v];
        }
        summary.total_defect += d;
        summary.total_abs_defect += d.abs();
        summary.max_abs_defect = summary.max_abs_defect.max(d.abs());
        if !multi_slot[v] {
            summary.smooth_abs_defect += d.abs();
        }
    }
    summary.noise_level = if opts.noise_free { 0.0 } else { sigma };
    summary.median_normal_sigma = median_normal_sigma;
    summary.mean_edge_length = if edge_count > 0 { edge_len_sum / edge_count as f64 } else { 0.0 };
    summary.total_area = topo.areas.iter().sum();
    let fit_gaussian_curvature: Vec<f64> = map_range(nslots, parallel, |s| {
        let [k1, k2] = p1.kappa[s];
        let sig = 3.0 * p1.kappa_sigma[s];
        if !singular[s] && sig.is_finite() && k1.abs() > sig && k2.abs() > sig {
            k1 * k2
        } else {
            0.0
        }
    });
    summary.fit_abs_curvature = (0..nv).filter(|&v| !on_boundary[v]).map(|v| fit_gaussian_curvature[v].abs() * vertex_area[v]).sum();
    let count = |v: &[bool]| if parallel { v.par_iter().with_min_len(4096).filter(|&&f| f).count() } else { v.iter().filter(|&&f| f).count() };
    summary.reoriented_triangles = count(&topo.flipped);
    summary.slots = nslots;
    summary.undecided_rulings = p2.ruling.iter().filter(|x| x.is_none()).count();
    summary.singular_slots = count(&singular);

    Ok(Estimates {
        vertex_count: nv,
        corner_slots,
        normals,
        rulings: p2.ruling,
        ruling_signal: p2.signal,
        normal_spread: p2.spread,
        curvatures: p1.kappa,
        major_directions: p1.major_dir,
        curvature_sigma: p1.kappa_sigma,
        normal_sigma,
        singular,
        fit_residual: p1.residual,
        radius: p1.radius,
        neighbour_count: p1.count,
        slot_vertex,
        angle_defect,
        vertex_area,
        gaussian_curvature,
        fit_gaussian_curvature,
        on_boundary,
        topology: topo,
        summary,
    })
}

/// The local fit is repeated in the frame of its normal while that moves by more
/// than 0.2° (the cosine of that angle).
const REFIT_COS: f64 = 0.999_993_907;

/// Below this resultant length `|Σ A n| / Σ A` of the face normals around a vertex
/// (normals spread by more than ~45°) the vertex is singular.
const SINGULAR_RESULTANT: f64 = 0.7;

/// The sheets of faces around each vertex, separated by non-smooth edges.
struct Slots {
    corner_slots: Vec<[u32; 3]>,
    slot_vertex: Vec<u32>,
    /// the triangles of each slot's sheet (offsets, triangles); `None` where every
    /// vertex has one sheet, which is then its incidence in the [`Topology`]
    sheets: Option<(Vec<usize>, Vec<u32>)>,
    /// the 1-ring of each slot: `(vertex, its slot)` over the slot's sheet
    rings: Rings,
}

impl Slots {
    /// The sheets' triangles `(offsets, triangles)` (see [`Slots::sheets`]).
    fn sheets<'a>(&'a self, topo: &'a Topology) -> (&'a [usize], &'a [u32]) {
        match &self.sheets {
            Some((o, t)) => (o, t),
            None => (&topo.vertex_triangle_offsets, &topo.vertex_triangles),
        }
    }
}

impl Slots {
    fn build(mesh: &Mesh, topo: &Topology, parallel: bool) -> Slots {
        let nv = mesh.positions.len();
        let nt = mesh.triangles.len();
        // the usual case, one sheet at every vertex: the slots are the vertices and
        // their sheets the vertex incidence, so only the rings need building
        let split_somewhere = if parallel {
            (0..nv).into_par_iter().with_min_len(4096).map_init(|| (Vec::new(), Vec::new()), |(cl, st), v| vertex_sheets(mesh, topo, v, cl, st) > 1).any(|x| x)
        } else {
            let (mut cl, mut st) = (Vec::new(), Vec::new());
            (0..nv).any(|v| vertex_sheets(mesh, topo, v, &mut cl, &mut st) > 1)
        };
        if !split_somewhere {
            let corner_slots = mesh.triangles.clone();
            let slot_vertex: Vec<u32> = (0..nv as u32).collect();
            let sheets = (&topo.vertex_triangle_offsets[..], &topo.vertex_triangles[..]);
            let rings = build_rings(mesh, &slot_vertex, sheets, &corner_slots, parallel);
            return Slots { corner_slots, slot_vertex, sheets: None, rings };
        }
        let mut corner_slots = vec![[u32::MAX; 3]; nt];
        let mut slot_vertex: Vec<u32> = (0..nv as u32).collect();
        let mut extra: Vec<(u32, Vec<u32>)> = Vec::new();
        let mut main_tris: Vec<Vec<u32>> = Vec::new();
        main_tris.resize_with(nv, Vec::new);
        let mut cluster: Vec<u32> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        for v in 0..nv {
            let tv = topo.triangles_of(v);
            if tv.is_empty() {
                continue;
            }
            let corner = |t: u32| mesh.triangles[t as usize].iter().position(|&u| u as usize == v).unwrap_or(0);
            let nclusters = vertex_sheets(mesh, topo, v, &mut cluster, &mut stack);
            // the sheet with the largest angle sum keeps the vertex's own slot; a
            // sheet of facets with no smooth edge at all (a fold under noise, a tiny
            // chamfer) only if there is nothing else
            let main = if nclusters > 1 {
                let mut angle = vec![0.0; nclusters as usize];
                let mut isolated = vec![true; nclusters as usize];
                for (i, &t) in tv.iter().enumerate() {
                    angle[cluster[i] as usize] += corner_angle(mesh, t as usize, corner(t));
                    if topo.edge_kind[t as usize].contains(&EdgeKind::Smooth) {
                        isolated[cluster[i] as usize] = false;
                    }
                }
                for (a, &iso) in angle.iter_mut().zip(&isolated) {
                    if iso {
                        *a -= 4.0 * PI;
                    }
                }
                (0..nclusters as usize).fold(0, |b, c| if angle[c] > angle[b] { c } else { b })
            } else {
                0
            };
            let mut slot_of_cluster = vec![u32::MAX; nclusters as usize];
            slot_of_cluster[main] = v as u32;
            for (c, slot) in slot_of_cluster.iter_mut().enumerate() {
                if c != main {
                    *slot = (nv + extra.len()) as u32;
                    extra.push((v as u32, Vec::new()));
                }
            }
            for (i, &t) in tv.iter().enumerate() {
                let slot = slot_of_cluster[cluster[i] as usize];
                corner_slots[t as usize][corner(t)] = slot;
                if slot as usize == v {
                    main_tris[v].push(t);
                } else {
                    extra[slot as usize - nv].1.push(t);
                }
            }
        }
        // degenerate triangles: their corners use the vertex's main slot
        for (t, cs) in corner_slots.iter_mut().enumerate() {
            for c in 0..3 {
                if cs[c] == u32::MAX {
                    cs[c] = mesh.triangles[t][c];
                }
            }
        }
        let nslots = nv + extra.len();
        let mut slot_tri_offsets = Vec::with_capacity(nslots + 1);
        let mut slot_tris = Vec::with_capacity(3 * nt);
        slot_tri_offsets.push(0);
        for tris in main_tris.iter().chain(extra.iter().map(|e| &e.1)) {
            slot_tris.extend_from_slice(tris);
            slot_tri_offsets.push(slot_tris.len());
        }
        slot_vertex.extend(extra.iter().map(|e| e.0));
        let rings = build_rings(mesh, &slot_vertex, (&slot_tri_offsets, &slot_tris), &corner_slots, parallel);
        Slots { corner_slots, slot_vertex, sheets: Some((slot_tri_offsets, slot_tris)), rings }
    }
}

/// Splits the triangles at vertex `v` into sheets joined by smooth edges:
/// `cluster[i]` receives the sheet of `triangles_of(v)[i]`; returns the number of sheets.
fn vertex_sheets(mesh: &Mesh, topo: &Topology, v: usize, cluster: &mut Vec<u32>, stack: &mut Vec<usize>) -> u32 {
    let tv = topo.triangles_of(v);
    cluster.clear();
    cluster.resize(tv.len(), u32::MAX);
    stack.clear();
    let corner = |t: u32| mesh.triangles[t as usize].iter().position(|&u| u as usize == v).unwrap_or(0);
    let mut nclusters = 0u32;
    for i0 in 0..tv.len() {
        if cluster[i0] != u32::MAX {
            continue;
        }
        cluster[i0] = nclusters;
        stack.push(i0);
        while let Some(i) = stack.pop() {
            let t = tv[i] as usize;
            let c = corner(tv[i]);
            for k in [c, (c + 2) % 3] {
                if topo.edge_kind[t][k] != EdgeKind::Smooth {
                    continue;
                }
                let n = topo.adjacent[t][k];
                if let Some(j) = tv.iter().position(|&x| x == n) {
                    if cluster[j] == u32::MAX {
                        cluster[j] = nclusters;
                        stack.push(j);
                    }
                }
            }
        }
        nclusters += 1;
    }
    nclusters
}

/// Slots per job of [`build_rings`].
const RING_CHUNK: usize = 16_384;

/// The 1-rings of all slots: slot `s`'s at `ring[offsets[s]..offsets[s + 1]]`.
struct Rings {
    offsets: Vec<usize>,
    ring: Vec<(u32, u32)>,
}

impl Rings {
    /// The 1-ring `(vertex, its slot)` of slot `s`.
    #[inline]
    fn of(&self, s: usize) -> &[(u32, u32)] {
        &self.ring[self.offsets[s]..self.offsets[s + 1]]
    }
}

/// The 1-ring `(vertex, its slot)` of every slot over the slot's sheet, in the
/// order of the sheet's triangles and their corners.
fn build_rings(mesh: &Mesh, slot_vertex: &[u32], sheets: (&[usize], &[u32]), corner_slots: &[[u32; 3]], parallel: bool) -> Rings {
    let (slot_tri_offsets, slot_tris) = sheets;
    let nslots = slot_vertex.len();
    // the rings of slots `range`, and their offsets
    let rings_of = |range: std::ops::Range<usize>| -> (Vec<(u32, u32)>, Vec<u32>) {
        let mut ring: Vec<(u32, u32)> = Vec::with_capacity(7 * range.len());
        let mut offsets = Vec::with_capacity(range.len() + 1);
        offsets.push(0);
        for s in range {
            let start = ring.len();
            let v = slot_vertex[s];
            for &t in &slot_tris[slot_tri_offsets[s]..slot_tri_offsets[s + 1]] {
                let t = t as usize;
                for c in 0..3 {
                    let u = mesh.triangles[t][c];
                    if u != v && !ring[start..].iter().any(|x| x.0 == u) {
                        ring.push((u, corner_slots[t][c]));
                    }
                }
            }
            offsets.push(ring.len() as u32);
        }
        (ring, offsets)
    };
    let part = |c: usize| rings_of(c * RING_CHUNK..((c + 1) * RING_CHUNK).min(nslots));
    let n = nslots.div_ceil(RING_CHUNK);
    if !parallel {
        let (ring, offsets) = rings_of(0..nslots);
        return Rings { offsets: offsets.into_iter().map(|o| o as usize).collect(), ring };
    }
    type Part = (Vec<(u32, u32)>, Vec<u32>);
    let parts: Vec<Part> = (0..n).into_par_iter().map(part).collect();
    // joined on all threads, each part into its own stretch of the arrays
    let mut starts = Vec::with_capacity(n + 1);
    starts.push(0usize);
    for p in &parts {
        starts.push(starts[starts.len() - 1] + p.0.len());
    }
    let mut ring = vec![(0u32, 0u32); starts[n]];
    let mut offsets = vec![0usize; nslots + 1];
    offsets[nslots] = starts[n];
    let mut stretches = Vec::with_capacity(n);
    let mut rest = &mut ring[..];
    for p in &parts {
        let (a, b) = std::mem::take(&mut rest).split_at_mut(p.0.len());
        stretches.push(a);
        rest = b;
    }
    stretches.into_par_iter().zip(offsets.par_chunks_mut(RING_CHUNK)).zip(&parts).zip(&starts).for_each(|(((r, o), p), &start)| {
        r.copy_from_slice(&p.0);
        for (o, &local) in o.iter_mut().zip(&p.1) {
            *o = start + local as usize;
        }
    });
    Rings { offsets, ring }
}

/// Pass 1 (normals and curvatures) over all slots.
fn run_pass1(mesh: &Mesh, topo: &Topology, slots: &Slots, opts: &EstimateOptions, parallel: bool) -> Pass1s {
    let ctx =
        Ctx { mesh, topo, slot_vertex: &slots.slot_vertex, slot_tri_offsets: slots.sheets(topo).0, slot_tris: slots.sheets(topo).1, rings: &slots.rings, opts };
    Pass1s::run(&ctx, slots.slot_vertex.len(), mesh.positions.len(), parallel)
}

/// Interior angle of triangle `t` at corner `c`.
fn corner_angle(mesh: &Mesh, t: usize, c: usize) -> f64 {
    let (a, b) = corner_vectors(mesh, t, c);
    norm(cross(a, b)).atan2(dot(a, b))
}

/// The edge vectors of triangle `t` from its corner `c`: to the next corner, to the
/// one after.
#[inline]
fn corner_vectors(mesh: &Mesh, t: usize, c: usize) -> ([f64; 3], [f64; 3]) {
    let tri = mesh.triangles[t];
    let p = mesh.positions[tri[c] as usize];
    (sub(mesh.positions[tri[(c + 1) % 3] as usize], p), sub(mesh.positions[tri[(c + 2) % 3] as usize], p))
}

/// The sum of corner angles `θₖ = atan2(|aₖ × bₖ|, aₖ · bₖ) ∈ [0, π]` at a vertex,
/// with one `atan2` in all instead of one per corner: the complex numbers
/// `zₖ = aₖ · bₖ + i |aₖ × bₖ|` (argument θₖ) are multiplied, and the turns the
/// product's argument completes are counted. A factor turns the product by at most
/// π, so a turn is completed exactly when it moves from the lower half-plane
/// (argument in [π, 2π)) to the upper one (argument in [0, π)).
#[derive(Clone, Copy)]
struct AngleSum {
    re: f64,
    im: f64,
    turns: u32,
}

impl Default for AngleSum {
    fn default() -> Self {
        AngleSum { re: 1.0, im: 0.0, turns: 0 }
    }
}

impl AngleSum {
    /// Whether the argument of `re + i im` lies in [π, 2π).
    #[inline]
    fn lower(re: f64, im: f64) -> bool {
        im < 0.0 || (im == 0.0 && re < 0.0)
    }

    /// Adds the angle `atan2(|a × b|, a · b)` between `a` and `b`.
    #[inline]
    fn add(&mut self, (a, b): ([f64; 3], [f64; 3])) {
        let (mut c, mut s) = (dot(a, b), norm(cross(a, b)));
        let mz = c.abs().max(s);
        if mz == 0.0 {
            // a zero edge: atan2(0, ±0) is 0 or π by the sign of the zero
            if c.is_sign_positive() {
                return;
            }
            (c, s) = (-1.0, 0.0);
        } else if !(1e-100..=1e100).contains(&mz) {
            (c, s) = (c / mz, s / mz);
        }
        let was_lower = Self::lower(self.re, self.im);
        let (re, im) = (self.re * c - self.im * s, self.re * s + self.im * c);
        // kept near unit size (the factors' sizes are |a||b|, far from 1 for models
        // in small or large units)
        let m = re.abs().max(im.abs());
        (self.re, self.im) = if (1e-100..=1e100).contains(&m) { (re, im) } else { (re / m, im / m) };
        if was_lower && !Self::lower(self.re, self.im) {
            self.turns += 1;
        }
    }

    /// The sum `Σ θₖ`.
    fn total(&self) -> f64 {
        let arg = self.im.atan2(self.re);
        let arg = if Self::lower(self.re, self.im) && arg < 0.0 { arg + 2.0 * PI } else { arg };
        arg + 2.0 * PI * self.turns as f64
    }
}

/// Replaces the normals of `est` by exact ones (one per mesh vertex, e.g. from CAD
/// surfaces) and derives the curvatures and rulings from them instead of from the
/// neighbourhood fits.
///
/// Per triangle, the Weingarten map is the least-squares solution of
/// `dn = −W dp` over its edges (in the triangle's plane, symmetrised); each vertex
/// takes the area-weighted mean of its triangles' maps, projected to its tangent plane.
/// Its eigenvalues are the signed principal curvatures (positive where the surface
/// bends towards its normal), the eigenvector of the smaller one the ruling. With
/// exact normals this is accurate on narrow faces and coarse samplings, where a
/// quadric fit over a neighbourhood sees too few points across the rulings. The
/// predicted curvature error is set from the normals' rounding.
pub fn use_exact_normals(mesh: &Mesh, est: &mut Estimates, normals: &[[f64; 3]]) {
    let ns = est.slot_vertex.len();
    for s in 0..ns {
        if let Some(n) = normals.get(est.slot_vertex[s] as usize).and_then(|n| unit(*n)) {
            est.normals[s] = n;
        }
    }
    // accumulate 3×3 tensors Σ A W per slot
    let mut acc = vec![[[0.0f64; 3]; 3]; ns];
    let mut wsum = vec![0.0f64; ns];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let slots = est.corner_slots[t];
        let p = tri.map(|v| mesh.positions[v as usize]);
        let n = slots.map(|s| est.normals[s as usize]);
        let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
        let fnrm = cross(e1, e2);
        let area2 = norm(fnrm);
        if !(area2 > 0.0) || slots.iter().any(|&s| est.singular[s as usize]) {
            continue;
        }
        let Some(u) = unit(e1) else { continue };
        let Some(w) = unit(fnrm) else { continue };
        let v = cross(w, u);
        // edges in the (u, v) basis and the normal changes along them
        let d = [(e1, sub(n[1], n[0])), (e2, sub(n[2], n[0])), (sub(p[2], p[1]), sub(n[2], n[1]))];
        // least squares for the 2×2 map M with M·[a, b] = −[dn·u, dn·v]
        let (mut ata, mut atb) = ([[0.0f64; 2]; 2], [[0.0f64; 2]; 2]);
        for (e, dn) in d {
            let (a, b) = (dot(e, u), dot(e, v));
            let (cu, cv) = (-dot(dn, u), -dot(dn, v));
            ata[0][0] += a * a;
            ata[0][1] += a * b;
            ata[1][1] += b * b;
            atb[0][0] += a * cu;
            atb[1][0] += b * cu;
            atb[0][1] += a * cv;
            atb[1][1] += b * cv;
        }
        ata[1][0] = ata[0][1];
        let det = ata[0][0] * ata[1][1] - ata[0][1] * ata[0][1];
        if !(det.abs() > 1e-30 * (ata[0][0] * ata[1][1]).max(1e-300)) {
            continue;
        }
        let inv = [[ata[1][1] / det, -ata[0][1] / det], [-ata[0][1] / det, ata[0][0] / det]];
        // rows of Mᵀ: m[i][j] = M_ji, M = (ata⁻¹ atb)ᵀ
        let mut m = [[0.0f64; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                m[j][i] = inv[i][0] * atb[0][j] + inv[i][1] * atb[1][j];
            }
        }
        let off = 0.5 * (m[0][1] + m[1][0]);
        let (w00, w11) = (m[0][0], m[1][1]);
        let area = 0.5 * area2;
        let basis = [u, v];
        let coef = [[w00, off], [off, w11]];
        for &s in &slots {
            let s = s as usize;
            for i in 0..2 {
                for j in 0..2 {
                    let c = area * coef[i][j];
                    for a in 0..3 {
                        for b in 0..3 {
                            acc[s][a][b] += c * basis[i][a] * basis[j][b];
                        }
                    }
                }
            }
            wsum[s] += area;
        }
    }
    for s in 0..ns {
        if !(wsum[s] > 0.0) || est.singular[s] {
            continue;
        }
        let n = est.normals[s];
        let t1 = any_orthogonal(n);
        let t2 = cross(n, t1);
        let apply = |x: [f64; 3]| -> [f64; 3] { [0, 1, 2].map(|a| (0..3).map(|b| acc[s][a][b] * x[b]).sum::<f64>() / wsum[s]) };
        let (a11, a12, a22) = (dot(t1, apply(t1)), 0.5 * (dot(t1, apply(t2)) + dot(t2, apply(t1))), dot(t2, apply(t2)));
        // eigen-decomposition of the symmetric 2×2 map
        let mean = 0.5 * (a11 + a22);
        let rad = (0.25 * (a11 - a22) * (a11 - a22) + a12 * a12).sqrt();
        let (l1, l2) = (mean + rad, mean - rad);
        let (kmaj, kmin) = if l1.abs() >= l2.abs() { (l1, l2) } else { (l2, l1) };
        // eigenvector of kmaj
        let (ex, ey) = if a12.abs() > 1e-300 {
            (kmaj - a22, a12)
        } else if (a11 - kmaj).abs() <= (a22 - kmaj).abs() {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        };
        let Some(major) = unit(add(scale(t1, ex), scale(t2, ey))) else { continue };
        est.curvatures[s] = [kmaj, kmin];
        est.major_directions[s] = major;
        est.rulings[s] = if kmaj.abs() > 0.0 { Some(cross(n, major)) } else { None };
        est.ruling_signal[s] = if kmaj.abs() > 0.0 { 1.0 - (kmin / kmaj).abs() } else { 0.0 };
        // exact normals: the curvature is as good as the rounding of the differences
        est.curvature_sigma[s] = 1e-9 * kmaj.abs() + f64::EPSILON / est.radius[s].max(1e-300);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize, f: impl Fn(f64, f64) -> [f64; 3]) -> Mesh {
        let mut m = Mesh::default();
        for j in 0..=ny {
            for i in 0..=nx {
                m.positions.push(f(i as f64 / nx as f64, j as f64 / ny as f64));
            }
        }
        let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
        for j in 0..ny {
            for i in 0..nx {
                m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        m
    }

    /// The sphericon of radius 1 with `n` triangles a half-cone fan (as
    /// scripts/make_mesh_classes.py writes it): rims `upper` (x = 0) and `lower`
    /// (y = 0), each ending in the other half's apexes.
    fn sphericon(n: usize) -> (Mesh, Vec<u32>, Vec<u32>) {
        use std::f64::consts::PI;
        let mut m = Mesh::default();
        let mut push = |p: [f64; 3]| {
            m.positions.push(p);
            (m.positions.len() - 1) as u32
        };
        let lower: Vec<u32> = (0..=n).map(|k| push([(PI * k as f64 / n as f64).cos(), 0.0, -(PI * k as f64 / n as f64).sin()])).collect();
        let (ax_p, ax_m) = (lower[0], lower[n]);
        let mut upper = vec![0u32; n + 1];
        upper[0] = push([0.0, 1.0, 0.0]);
        for (k, u) in upper.iter_mut().enumerate().take(n).skip(1) {
            *u = push([0.0, (PI * k as f64 / n as f64).cos(), (PI * k as f64 / n as f64).sin()]);
        }
        upper[n] = push([0.0, -1.0, 0.0]);
        let (ay_p, ay_m) = (upper[0], upper[n]);
        for k in 0..n {
            let (a, b) = (upper[k], upper[k + 1]);
            m.triangles.push([ax_p, a, b]);
            m.triangles.push([ax_m, b, a]);
            let (a, b) = (lower[k], lower[k + 1]);
            m.triangles.push([ay_p, b, a]);
            m.triangles.push([ay_m, a, b]);
        }
        (m, upper, lower)
    }

    #[test]
    fn fading_creases_are_followed_to_their_ends() {
        // a sphericon's 90° rims end in the other half's apexes, where the crease
        // chain's pruning cuts their last edges: continued, every rim edge is a crease
        let (mesh, upper, lower) = sphericon(12);
        let sharp_cos = 30f64.to_radians().cos();
        let mut topo = Topology::build(&mesh, sharp_cos, false);
        let kind = |topo: &Topology, a: u32, b: u32| {
            mesh.triangles.iter().enumerate().find_map(|(t, tri)| {
                (0..3).find(|&k| tri[k] == a && tri[(k + 1) % 3] == b || tri[k] == b && tri[(k + 1) % 3] == a).map(|k| topo.edge_kind[t][k])
            })
        };
        let rim_edges = |rim: &[u32]| rim.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>();
        let all: Vec<(u32, u32)> = rim_edges(&upper).into_iter().chain(rim_edges(&lower)).collect();
        let sharp = |topo: &Topology| all.iter().filter(|&&(a, b)| kind(topo, a, b) == Some(EdgeKind::Sharp)).count();
        // pruned: the last edge at each of the four rim ends
        assert_eq!(sharp(&topo), all.len() - 4);
        topo.extend_fading_creases(&mesh);
        assert_eq!(sharp(&topo), all.len());
        // and nothing else: the rulings and the cut plane's shared generators stay smooth
        let total: usize = topo.edge_kind.iter().flatten().filter(|k| **k == EdgeKind::Sharp).count();
        assert_eq!(total, 2 * all.len(), "each crease edge is seen from both its triangles");
    }

    #[test]
    fn exact_normals_give_the_curvature_sign_and_ruling_of_a_narrow_strip() {
        // a narrow strip of an S-shaped general cylinder y = sin(3x), z ∈ [0, 0.05],
        // sampled coarsely across its rulings: the curvature changes sign at x = 0
        let f = |u: f64, v: f64| {
            let x = -1.0 + 2.0 * u;
            [x, (3.0 * x).sin(), 0.05 * v]
        };
        let g = grid(40, 1, f);
        let normals: Vec<[f64; 3]> = g.positions.iter().map(|p| unit([-3.0 * (3.0 * p[0]).cos(), 1.0, 0.0]).unwrap()).collect();
        let mut e = estimate(&g, &EstimateOptions::default()).unwrap();
        use_exact_normals(&g, &mut e, &normals);
        for s in 0..e.slot_vertex.len() {
            let p = g.positions[e.slot_vertex[s] as usize];
            let x = p[0];
            // curvature of y = sin 3x with normal (−y', 1): κ = y''/(1 + y'²)^{3/2}
            let (d1, d2) = (3.0 * (3.0 * x).cos(), -9.0 * (3.0 * x).sin());
            let k = d2 / (1.0 + d1 * d1).powf(1.5);
            let [kmaj, kmin] = e.curvatures[s];
            if k.abs() > 0.5 {
                assert_eq!(kmaj.signum(), k.signum(), "x {x}: {kmaj} vs {k}");
                assert!((kmaj - k).abs() < 0.2 * k.abs(), "x {x}: {kmaj} vs {k}");
                assert!(kmin.abs() < 1e-6 * k.abs().max(1.0), "{kmin}");
                let r = e.rulings[s].unwrap();
                assert!(r[2].abs() > 1.0 - 1e-9, "ruling {r:?}");
            }
        }
    }

    #[test]
    fn estimate_rejects_empty_and_nan() {
        let m = Mesh::default();
        assert!(matches!(estimate(&m, &EstimateOptions::default()), Err(Error::Geometry(s)) if s == "empty mesh"));
        let mut g = grid(3, 3, |u, v| [u, v, 0.0]);
        g.positions[2][1] = f64::NAN;
        assert!(matches!(estimate(&g, &EstimateOptions::default()), Err(Error::NonFinite(_))));
        let mut g = grid(3, 3, |u, v| [u, v, 0.0]);
        g.triangles[0][0] = 1000;
        assert!(matches!(estimate(&g, &EstimateOptions::default()), Err(Error::Geometry(_))));
    }

    #[test]
    fn estimate_plane_is_exact_and_flat() {
        let g = grid(6, 6, |u, v| [u, v, 0.3 * u - 0.2 * v]);
        let e = estimate(&g, &EstimateOptions::default()).unwrap();
        let exact = unit([-0.3, 0.2, 1.0]).unwrap();
        for n in &e.normals {
            assert!(angle_between(*n, exact) < 1e-9, "{n:?}");
        }
        assert!(e.rulings.iter().all(|r| r.is_none()));
        assert!(e.summary.total_abs_defect < 1e-9);
        assert_eq!(e.summary.sharp_edges, 0);
    }

    #[test]
    fn estimate_orientation_is_made_consistent() {
        let mut g = grid(4, 4, |u, v| [u, v, 0.0]);
        g.triangles[5].swap(1, 2);
        let e = estimate(&g, &EstimateOptions::default()).unwrap();
        assert_eq!(e.summary.reoriented_triangles, 1);
        assert_eq!(e.summary.sharp_edges, 0);
        assert!(e.normals.iter().all(|n| n[2] > 0.999));
    }

    #[test]
    fn estimate_weld_merges_and_drops() {
        let mut g = grid(2, 1, |u, v| [u, v, 0.0]);
        // split vertex 1 (duplicate), a duplicate triangle, a degenerate one, an invalid one
        g.positions.push([0.5, 0.0, 1e-12]);
        let last = (g.positions.len() - 1) as u32;
        g.triangles[0][1] = last;
        g.triangles.push(g.triangles[1]);
        g.triangles.push([0, 0, 1]);
        g.triangles.push([0, 1, 99]);
        g.positions.push([5.0, 5.0, 5.0]);
        let (w, st) = weld(&g, 1e-9);
        assert_eq!(st.merged_vertices, 1);
        assert_eq!(st.duplicate_triangles, 1);
        assert_eq!(st.degenerate_triangles, 1);
        assert_eq!(st.invalid_triangles, 1);
        assert_eq!(st.unreferenced_vertices, 1);
        assert_eq!(w.positions.len(), 6);
        assert_eq!(w.triangles.len(), 4);
    }

    #[test]
    fn estimate_close_pairs_are_found_across_cells() {
        let tol = 1e-3;
        // 16·tol cells: a pair on either side of a cell border, and one just too far
        let near = [[0.016 - 4e-4, 0.0, 0.0], [0.016 + 5e-4, 0.0, 0.0], [1.0, 1.0, 1.0]];
        assert!(has_close_pair(&near, tol));
        let far = [[0.016 - 6e-4, 0.0, 0.0], [0.016 + 5e-4, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [f64::NAN, 0.0, 0.0]];
        assert!(!has_close_pair(&far, tol));
        assert!(has_close_pair(&[[0.0, -0.0, 1.0], [0.0, 0.0, 1.0]], 0.0));
        assert!(!has_close_pair(&[[0.0, 0.0, 1.0], [0.0, 1e-300, 1.0]], 0.0));
    }

    #[test]
    fn estimate_weld_in_parallel_matches_the_search() {
        // with and without split vertices, bit-identical positions and not
        let g = grid(60, 40, |u, v| [u, v, 0.1 * u * v]);
        let mut split = g.clone();
        split.positions.push(split.positions[70]);
        split.positions.push(add(split.positions[75], [1e-12, 0.0, 0.0]));
        let n = split.positions.len() as u32;
        for (t, (v, new)) in [(70u32, n - 2), (75, n - 1)].into_iter().enumerate() {
            let k = split.triangles.iter().position(|tri| tri.contains(&v)).unwrap_or(0) + t;
            split.triangles[k] = split.triangles[k].map(|u| if u == v { new } else { u });
        }
        for m in [&g, &split] {
            for tol in [0.0, 1e-9] {
                let (a, sa) = weld_with(m, tol, false);
                let (b, sb) = weld_with(m, tol, true);
                assert_eq!(sa, sb);
                assert_eq!((a.positions, a.triangles), (b.positions, b.triangles));
            }
        }
        assert_eq!(weld_with(&split, 1e-9, true).1.merged_vertices, 2);
        assert_eq!(weld_with(&split, 0.0, true).1.merged_vertices, 1);
    }

    #[test]
    fn estimate_stamp_set_behaves_like_a_set() {
        let mut s = StampSet::new(7000);
        s.clear();
        for k in 0..1000u32 {
            assert!(s.insert(k * 7));
        }
        for k in 0..1000u32 {
            assert!(!s.insert(k * 7));
        }
        s.clear();
        assert!(s.insert(7));
        assert!(!s.insert(7));
        assert!(s.insert(14));
        // the epoch wrapping round empties the set too
        s.epoch = u32::MAX;
        s.stamp[21] = u32::MAX;
        assert!(!s.insert(21));
        s.clear();
        assert!(s.insert(21));
        assert!(s.insert(7));
    }

    #[test]
    fn estimate_floor_i64_is_floor() {
        let big = i64::MAX as f64;
        for x in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.5,
            -2.5,
            1e-300,
            -1e-300,
            4503599627370495.5,
            -4503599627370497.0,
            big,
            -big,
            1e19,
            -1e19,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn estimate_duplicates_by_smallest_vertex_match_a_sort() {
        // a fan of 40 triangles at vertex 0 (a large bucket) and small buckets,
        // with repeats in both orientations
        let mut mapped: Vec<([u32; 3], u8)> = Vec::new();
        for i in 1..41u32 {
            mapped.push(([0, i, i + 1], 0));
        }
        for i in (1..41u32).step_by(3) {
            mapped.push(([i + 1, i, 0], 0));
            mapped.push(([0, i, i + 1], 2));
        }
        for i in 50..60u32 {
            mapped.push(([i, i + 1, i + 2], 0));
            if i % 2 == 0 {
                mapped.push(([i + 2, i, i + 1], 0));
                mapped.push(([i + 1, i + 2, i], 0));
            }
        }
        let nv = 70;
        let mut want: Vec<u32> = Vec::new();
        let mut keys: Vec<([u32; 3], u32)> = mapped
            .iter()
            .enumerate()
            .filter(|(_, m)| m.1 == 0)
            .map(|(i, m)| {
                let mut k = m.0;
                k.sort_unstable();
                (k, i as u32)
            })
            .collect();
        keys.sort_unstable();
        want.extend(keys.windows(2).filter(|w| w[0].0 == w[1].0).map(|w| w[1].1));
        want.sort_unstable();
        assert!(want.len() > 15);
        for parallel in [false, true] {
            let mut got = duplicate_triangles(&mapped, nv, parallel);
            got.sort_unstable();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn estimate_angle_sum_matches_the_sum_of_atan2() {
        // fans of 1..12 corners around a vertex, at scales from 1e-120 to 1e70,
        // with degenerate corners (zero edges, angles 0 and π) among them
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..4000 {
            let scale = 10f64.powi((case % 20) * 10 - 120);
            let n = 1 + case as usize % 12;
            let (mut sum, mut fast) = (0.0, AngleSum::default());
            for k in 0..n {
                let mut a = [rnd(), rnd(), rnd()].map(|x| x * scale);
                let mut b = [rnd(), rnd(), rnd()].map(|x| x * scale);
                match (case + k as i32) % 17 {
                    0 => a = [0.0; 3],
                    1 => b = scale_by(a, 2.5),
                    2 => b = scale_by(a, -0.5),
                    _ => {}
                }
                sum += norm(cross(a, b)).atan2(dot(a, b));
                fast.add((a, b));
            }
            let got = fast.total();
            assert!((got - sum).abs() <= 1e-13 * (1.0 + sum), "case {case}: {got} against {sum}");
        }
    }

    fn scale_by(a: [f64; 3], f: f64) -> [f64; 3] {
        a.map(|x| x * f)
    }

    #[test]
    fn estimate_cholesky_inverse() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let (inv, _) = cholesky_inverse_pivot(&m).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| m[i][k] * inv[k][j]).sum();
                assert!((s - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(cholesky_inverse_pivot(&[[1.0, 1.0], [1.0, 1.0]]).is_none());
    }
}
