//! Stage 0, welding: takes a [`Mesh`] and an absolute tolerance, returns the welded
//! mesh (merged vertices; invalid, degenerate, duplicate triangles and unreferenced
//! vertices dropped) and its [`WeldStats`]. Also the crate's fast hasher for
//! integer keys ([`FastMap`]).
use crate::geom::{cross, dot, norm, sub};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Default relative weld tolerance: 1e-9 of the bounding-box diagonal.
pub const WELD_REL_TOL: f64 = 1e-9;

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
    let (m, st) = weld_or_borrow(mesh, tol);
    (m.into_owned(), st)
}

/// [`weld`], borrowing `mesh` where nothing is to be merged or dropped and every
/// vertex is used: a large clean mesh is not copied (56 MB at 10⁶ vertices). The
/// borrowed mesh keeps its own vertex order (a copy numbers the vertices in order
/// of first appearance).
pub fn weld_or_borrow(mesh: &Mesh, tol: f64) -> (std::borrow::Cow<'_, Mesh>, WeldStats) {
    weld_with(mesh, tol, mesh.positions.len() > WELD_PARALLEL_VERTICES)
}

/// [`weld_or_borrow`]; `large` runs the parallel parts (the result is the same).
pub(super) fn weld_with(mesh: &Mesh, tol: f64, large: bool) -> (std::borrow::Cow<'_, Mesh>, WeldStats) {
    let nv = mesh.positions.len();
    let tol = if tol.is_finite() && tol > 0.0 { tol } else { 0.0 };
    let mut stats = WeldStats { tol, vertices_in: nv, triangles_in: mesh.triangles.len(), ..Default::default() };
    // representative of every vertex
    let rep = representatives(&mesh.positions, tol, large);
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
    let same = stats.merged_vertices == 0
        && stats.triangles_in == tris.len()
        && order.len() == nv
        && (parts_ok || mesh.part_of_triangle.is_empty())
        && mesh.normals.as_ref().is_none_or(|n| n.len() == nv)
        && mesh.uvs.as_ref().is_none_or(|u| u.len() == nv);
    if same {
        stats.vertices_out = nv;
        stats.triangles_out = tris.len();
        return (std::borrow::Cow::Borrowed(mesh), stats);
    }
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
    (std::borrow::Cow::Owned(out), stats)
}

/// The representative of every vertex of `positions` for [`weld`]: the first
/// earlier vertex within `tol` (spatial hash, `tol > 0`) or bit-identical up to the
/// sign of zero (`tol = 0`), else the vertex itself. `large` first looks, in
/// parallel, whether anything is to be merged at all (the result is the same).
fn representatives(positions: &[[f64; 3]], tol: f64, large: bool) -> Vec<u32> {
    let nv = positions.len();
    let mut rep: Vec<u32> = (0..nv as u32).collect();
    if large && !has_close_pair(positions, tol) {
        // nothing to merge: every vertex is its own representative
    } else if tol > 0.0 {
        let cell = 16.0 * tol;
        let key = |x: f64| floor_i64(x / cell);
        let mut heads: FastMap<[i64; 3], u32> = FastMap::default();
        heads.reserve(nv);
        let mut next = vec![u32::MAX; nv];
        let t2 = tol * tol;
        for v in 0..nv {
            let p = positions[v];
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
                            let q = positions[h as usize];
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
            let p = positions[v];
            if !p.iter().all(|x| x.is_finite()) {
                continue;
            }
            // +0.0 and -0.0 are the same point
            let k = [(p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits(), (p[2] + 0.0).to_bits()];
            rep[v] = *first.entry(k).or_insert(v as u32);
        }
    }
    rep
}

/// The kept triangles (status 0) of `mapped` over the same vertex set as an
/// earlier kept one, in no particular order. Duplicates share their smallest
/// vertex, so the triangles are bucketed by it (a counting sort, in index order)
/// and compared within their bucket only; `parallel` runs the buckets on all
/// threads (the same set).
pub(super) fn duplicate_triangles(mapped: &[([u32; 3], u8)], nv: usize, parallel: bool) -> Vec<u32> {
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
pub(super) fn floor_i64(x: f64) -> i64 {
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
pub(super) fn has_close_pair(positions: &[[f64; 3]], tol: f64) -> bool {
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
