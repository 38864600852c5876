//! Stage 1, topology: takes a [`Mesh`] (and the cosine of the sharp-edge angle),
//! returns its [`Topology`]: edge adjacency and [`EdgeKind`]s (creases,
//! boundary, non-manifold edges), a consistent orientation, face normals and areas,
//! and vertex incidence. Also the crease refinements the estimates run on it:
//! the noise-aware reclassification ([`Topology::classify_creases`]) and the
//! continuation of fading creases ([`Topology::extend_fading_creases`]).
use crate::geom::{angle_between, cross, dot, norm, scale, sub, unit};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Marks "no triangle" in [`Topology::adjacent`].
pub const NO_TRIANGLE: u32 = u32::MAX;

/// Largest turn (degrees) from one edge of a fading crease to the next it is
/// continued along (`Topology::extend_fading_creases`): an edge arc sampled with 36
/// or more points turns by 10° or less a step, a ruling leaving it by far more.
pub const FADING_CREASE_TURN_DEG: f64 = 30.0;

/// Smallest angle defect (radians) of a vertex a fading crease is continued to: far
/// above the rounding of a flat vertex's angles, below the defect of an oloid's
/// last arc vertex (5.6e-3 with 97 points an arc, falling as 1/n) up to ~10³ points
/// an arc.
pub const FADING_CREASE_DEFECT: f64 = 1e-4;

// ---------------------------------------------------------------------------
// topology
// ---------------------------------------------------------------------------

/// `(0..n).map(f).collect()`, on all threads if `parallel` (same result).
pub(super) fn map_range<T: Send>(n: usize, parallel: bool, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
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
    /// The unit normal of triangle `t` in the consistent orientation (zero for a
    /// degenerate or zero-area triangle): [`Topology::face_normals`]'s entry, or
    /// computed again from `mesh` the same way where they were freed
    /// ([`crate::estimate::Estimates::shed_diagnostics`]).
    pub fn face_normal(&self, mesh: &Mesh, t: usize) -> [f64; 3] {
        if let Some(n) = self.face_normals.get(t) {
            return *n;
        }
        let n = face_normal_raw(mesh, self.degenerate.get(t).copied().unwrap_or(true), t).0;
        if self.flipped.get(t).copied().unwrap_or(false) {
            scale(n, -1.0)
        } else {
            n
        }
    }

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
    pub(super) fn build(mesh: &Mesh, sharp_cos: f64, parallel: bool) -> Topology {
        let nt = mesh.triangles.len();
        let degenerate: Vec<bool> = map_range(nt, parallel, |t| {
            let t = mesh.triangles[t];
            t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
        });
        // vertex incidence (counting sort)
        let (offsets, vt) = vertex_incidence(mesh, &degenerate);
        // edge adjacency: the other triangles at an edge's first vertex that also hold its second
        let (adjacent, (edge_kind, same_dir)) = edge_adjacency(mesh, &degenerate, (&offsets, &vt), parallel);
        // face normals (in the mesh's winding) and areas
        let (mut face_normals, areas) = raw_face_normals(mesh, &degenerate, parallel);
        // consistent orientation by a walk over manifold edges; where no neighbours
        // disagree (the usual case) the walk would flip nothing
        let (flipped, consistent) = orientation(&adjacent, &same_dir, &degenerate, &areas, parallel);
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
        let (angle, boundary, mut degree) = self.crease_vertex_figures(mesh);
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

    /// Per vertex, for [`Topology::extend_fading_creases`]: the sum of its corner
    /// angles, whether it lies on the boundary (a boundary, non-manifold or
    /// degenerate triangle's edge), and the number of crease edges at it.
    fn crease_vertex_figures(&self, mesh: &Mesh) -> (Vec<f64>, Vec<bool>, Vec<u32>) {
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
        (angle, boundary, degree)
    }

    /// Marks the manifold edges Sharp or Smooth. An edge is a crease if its dihedral
    /// angle exceeds the sharp angle and three times the dihedral noise that position
    /// noise `sigma(t, k)` (model units, normal to the surface, at edge `k` of
    /// triangle `t`) causes on its two triangles, `1.2 σ √(1/h₁² + 1/h₂²)` with `hᵢ`
    /// their smallest heights (over their longest edges); then creases
    /// must form chains (an edge whose endpoint carries no other feature edge is
    /// dropped). Returns the new edge kinds.
    pub(super) fn classify_creases(&self, mesh: &Mesh, sharp_cos: f64, sigma: &(dyn Fn(usize, usize) -> f64 + Sync), parallel: bool) -> Vec<[EdgeKind; 3]> {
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

/// The vertex incidence of the non-degenerate triangles (a counting sort):
/// `(offsets, triangles)`, vertex `v`'s triangles at `triangles[offsets[v]..offsets[v + 1]]`
/// in increasing order.
fn vertex_incidence(mesh: &Mesh, degenerate: &[bool]) -> (Vec<usize>, Vec<u32>) {
    let nv = mesh.positions.len();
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
    (offsets, vt)
}

/// The edges of every triangle and their neighbours across them, as
/// [`Topology::build`] keeps them.
type Edges = (Vec<[u32; 3]>, (Vec<[EdgeKind; 3]>, Vec<[bool; 3]>));

/// Edge adjacency from the vertex incidence `(offsets, triangles)`: per triangle
/// edge the triangle across it ([`NO_TRIANGLE`] if none or several), its kind
/// before the crease test (Smooth, Boundary or NonManifold), and whether the
/// neighbour runs the edge the same way (an orientation conflict).
fn edge_adjacency(mesh: &Mesh, degenerate: &[bool], incidence: (&[usize], &[u32]), parallel: bool) -> Edges {
    let nt = mesh.triangles.len();
    let (offsets, vt) = incidence;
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
    if parallel {
        (0..nt).into_par_iter().with_min_len(4096).map(split).unzip()
    } else {
        (0..nt).map(split).unzip()
    }
}

/// Unit face normals (in the mesh's winding) and areas; zero for degenerate and
/// zero-area triangles.
/// Triangle `t`'s unit normal in the mesh's winding and its area (zero for a
/// degenerate or zero-area triangle).
fn face_normal_raw(mesh: &Mesh, degenerate: bool, t: usize) -> ([f64; 3], f64) {
    let tri = mesh.triangles[t];
    if degenerate {
        return ([0.0; 3], 0.0);
    }
    let [a, b, c] = [mesh.positions[tri[0] as usize], mesh.positions[tri[1] as usize], mesh.positions[tri[2] as usize]];
    let cr = cross(sub(b, a), sub(c, a));
    let l = norm(cr);
    match unit(cr) {
        Some(n) => (n, 0.5 * l),
        None => ([0.0; 3], 0.0),
    }
}

fn raw_face_normals(mesh: &Mesh, degenerate: &[bool], parallel: bool) -> (Vec<[f64; 3]>, Vec<f64>) {
    let nt = mesh.triangles.len();
    let raw_of = |t: usize| face_normal_raw(mesh, degenerate[t], t);
    if parallel {
        (0..nt).into_par_iter().with_min_len(4096).map(raw_of).unzip()
    } else {
        (0..nt).map(raw_of).unzip()
    }
}

/// The triangles to reverse for a consistent orientation, by a walk over the
/// manifold edges (per connected component the orientation held by the larger area
/// wins), and whether no neighbours disagreed at all (then nothing is flipped).
fn orientation(adjacent: &[[u32; 3]], same_dir: &[[bool; 3]], degenerate: &[bool], areas: &[f64], parallel: bool) -> (Vec<bool>, bool) {
    let nt = adjacent.len();
    let mut flipped = vec![false; nt];
    let consistent = if parallel { same_dir.par_iter().with_min_len(4096).all(|d| !d.contains(&true)) } else { same_dir.iter().all(|d| !d.contains(&true)) };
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
    (flipped, consistent)
}
