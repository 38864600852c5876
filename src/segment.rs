//! Segmentation of a mesh into pieces the type-(3) fit can take (MATH.md §3, §7).
//!
//! A type-(3) surface `U(t) = (u₀(t), u₁(t), t, −1)` needs a frame in which every
//! tangent plane is a graph (all normals within a cone of half-angle `γ₀ < 90°`
//! around the local z axis) and in which the y-slope `t = −n_y/n_z` is strictly
//! monotone across the rulings. Neither holds for a whole mesh in general, so the
//! mesh is cut:
//!
//! 1. **Creases.** Sharp edges (see [`crate::estimate::EstimateOptions::sharp_angle_deg`])
//!    separate segments: the faces of a box, the sides of a closed solid.
//! 2. **Planar faces.** A plane has a single tangent plane and no type-(3) form
//!    (MATH.md §7). Regions of flat vertices (principal curvature not significantly
//!    different from 0) whose normals stay within a small angle of one plane and whose
//!    points stay within `tol` of it become [`SegmentKind::Planar`]; they then absorb
//!    neighbouring triangles that fit the same plane within `tol`.
//! 3. **Curved pieces.** The rest is grown region by region over the smooth edges.
//!    A triangle joins a region only if its normal stays within `γ₀ − margin` of the
//!    region's axis, its curvature across the rulings has the region's sign (a sign
//!    change is an inflection generator, where the Gauss image stops and turns back),
//!    and its ruling stays within [`SegmentOptions::ruling_angle_deg`] of the region's
//!    mean ruling. A region first grows with a running axis from a seed at an extreme
//!    of the Gauss image, then is refilled with its axis fixed until stable.
//!    With a constant curvature sign and rulings never perpendicular to the local x
//!    axis, `dt/ds = κ (r · e_x) / n_z²` keeps its sign: `t` is monotone.
//! 4. **Frames.** `e_z` is the principal eigenvector of `Σ A n nᵀ`, `e_y` the principal
//!    direction of the normals' variation projected ⟂ `e_z`, `e_x = e_y × e_z` (along the
//!    rulings), origin at the area centroid (MATH.md §7).
//!
//! [`point_data`] turns a curved segment into the fit's [`PointDatum`]s in its frame.
use crate::error::{Error, Result};
use crate::estimate::{add, angle_between, any_orthogonal, cross, dot, norm, scale, sub, unit, validate_mesh, EdgeKind, Estimates, FastMap, NO_TRIANGLE};
use crate::fit::PointDatum;
use crate::mesh::Mesh;
use rayon::prelude::*;

const UNSET: u32 = u32::MAX;

/// Triangle count above which the per-triangle and per-segment work runs in parallel.
const PARALLEL_TRIANGLES: usize = 100_000;

/// Least share of a planar face's area in its flat core (the triangles whose
/// vertices all have insignificant curvature); the rest is absorbed within tolerance.
const PLANAR_CORE_FRACTION: f64 = 0.25;

/// Options of [`segment`].
#[derive(Clone, Debug)]
pub struct SegmentOptions {
    /// half-angle γ₀ of the cone around a segment's axis that holds all its normals
    /// (degrees, default 60); a merged fragment may stretch it by the margin
    pub gamma0_deg: f64,
    /// regions grow only up to `γ₀ − margin`, leaving room for the final frame;
    /// fragments merge up to `γ₀ + margin` (degrees, default 5)
    pub growth_margin_deg: f64,
    /// largest angle between the normals of a planar face and its plane (degrees,
    /// default 2; raised to 3× the median predicted normal error on noisy meshes)
    pub planar_angle_deg: f64,
    /// distance tolerance of planar faces (model units); `None`: `plane_tol_rel` of
    /// the bounding-box diagonal, raised to 3× the estimated noise level
    pub plane_tol: Option<f64>,
    /// see `plane_tol` (default 1e-3)
    pub plane_tol_rel: f64,
    /// largest angle between a ruling and its region's mean ruling (degrees, default 60)
    pub ruling_angle_deg: f64,
    /// a curvature counts as non-zero above this many predicted standard deviations (default 3)
    pub curvature_significance: f64,
    /// fewest triangles of a planar face (default 4)
    pub min_planar_triangles: usize,
    /// smallest planar face as a fraction of the total area (default 1e-4)
    pub min_planar_area_fraction: f64,
    /// segments with fewer triangles merge into a neighbour across a smooth edge (default 8)
    pub min_segment_triangles: usize,
    /// curved segments with a smaller share of the total area merge too (default 0.01)
    pub min_segment_area_fraction: f64,
    /// the tolerance a planar face must meet when it is judged on the triangles' own
    /// planes (a component bounded by creases, or a facet of a faceted region);
    /// `None` = the plane tolerance above. The fit's tolerance belongs here: a face
    /// called planar is then written as a plane within it.
    pub facet_tol: Option<f64>,
    /// triangles to be split into planar facets by their own planes (a region the
    /// fit found to be a flat polyhedron rather than a smooth surface, e.g. a
    /// coarse prism's band); `None` = none
    pub facet_triangles: Option<std::sync::Arc<Vec<bool>>>,
    /// per triangle, the apex vertex of the cone fan it belongs to (`u32::MAX`: none):
    /// each connected set of triangles with one apex becomes one curved segment, kept
    /// whole (a square-to-round transition's corner fans, fitted as cones through
    /// their apex by the pipeline); `None` = none
    pub fan_apex: Option<std::sync::Arc<Vec<u32>>>,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        Self {
            gamma0_deg: 60.0,
            growth_margin_deg: 5.0,
            planar_angle_deg: 2.0,
            plane_tol: None,
            plane_tol_rel: 1e-3,
            ruling_angle_deg: 60.0,
            curvature_significance: 3.0,
            min_planar_triangles: 4,
            min_planar_area_fraction: 1e-4,
            min_segment_triangles: 8,
            min_segment_area_fraction: 0.01,
            facet_tol: None,
            facet_triangles: None,
            fan_apex: None,
        }
    }
}

/// An orthonormal local frame: origin and axes (rows `e_x`, `e_y`, `e_z`), right-handed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Frame {
    /// origin (world)
    pub origin: [f64; 3],
    /// rows `e_x`, `e_y`, `e_z` (world unit vectors)
    pub axes: [[f64; 3]; 3],
}

impl Frame {
    /// World point → local coordinates.
    pub fn to_local(&self, p: [f64; 3]) -> [f64; 3] {
        let d = sub(p, self.origin);
        [dot(d, self.axes[0]), dot(d, self.axes[1]), dot(d, self.axes[2])]
    }

    /// Local coordinates → world point.
    pub fn to_world(&self, q: [f64; 3]) -> [f64; 3] {
        add(self.origin, self.vector_to_world(q))
    }

    /// World direction (or normal) → local components.
    pub fn normal_to_local(&self, n: [f64; 3]) -> [f64; 3] {
        [dot(n, self.axes[0]), dot(n, self.axes[1]), dot(n, self.axes[2])]
    }

    /// Local direction → world direction.
    pub fn vector_to_world(&self, v: [f64; 3]) -> [f64; 3] {
        add(add(scale(self.axes[0], v[0]), scale(self.axes[1], v[1])), scale(self.axes[2], v[2]))
    }

    /// The type-(3) parameter of a world normal: the y-slope `t = −n_y/n_z` of its
    /// tangent plane in this frame (`None` if the plane is vertical in the frame).
    pub fn slope(&self, n: [f64; 3]) -> Option<f64> {
        let l = self.normal_to_local(n);
        if l[2].abs() <= 1e-12 * norm(l) || !l[2].is_finite() {
            None
        } else {
            Some(-l[1] / l[2])
        }
    }

    /// Largest deviation of the axes from an orthonormal right-handed triple.
    pub fn orthonormality_error(&self) -> f64 {
        let a = self.axes;
        let mut e: f64 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                e = e.max((dot(a[i], a[j]) - want).abs());
            }
        }
        let c = cross(a[0], a[1]);
        e.max(norm(sub(c, a[2])))
    }
}

/// What a segment is.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum SegmentKind {
    /// a planar face: the plane `normal · x = offset`, `normal` the oriented unit normal
    Planar {
        /// oriented unit normal
        normal: [f64; 3],
        /// signed distance of the plane from the origin along `normal`
        offset: f64,
    },
    /// a curved developable candidate for the type-(3) fit
    Curved,
}

/// A segment sharing edges with another.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Neighbour {
    /// the other segment's index
    pub segment: usize,
    /// the shared vertex chains (ordered polylines, closed chains repeat no vertex)
    pub chains: Vec<Vec<u32>>,
    /// number of shared edges
    pub shared_edges: usize,
    /// all shared edges are creases
    pub sharp: bool,
}

/// Figures of one segment.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SegmentStats {
    /// area
    pub area: f64,
    /// largest angle between a vertex normal and the frame's `e_z` (degrees)
    pub max_normal_angle_deg: f64,
    /// RMS angle between the vertex normals and `e_z` (degrees)
    pub rms_normal_angle_deg: f64,
    /// RMS angle of the vertex normals around their mean (degrees): the normal spread
    pub normal_spread_deg: f64,
    /// vertices of the segment not on its boundary (nor on the mesh boundary)
    pub interior_vertices: usize,
    /// Σ |angle defect| over the interior vertices (radians): 0 on a developable
    pub integrated_abs_defect: f64,
    /// largest |angle defect| of an interior vertex (radians)
    pub max_abs_defect: f64,
    /// `Σ |K_fit| × area` over the segment's vertices (their area within the
    /// segment), `K_fit` the noise-robust quadric Gaussian curvature
    /// ([`Estimates::fit_gaussian_curvature`]): 0 on a developable, also under noise
    pub integrated_abs_fit_curvature: f64,
    /// planar faces: largest distance of a vertex from the plane (model units)
    pub plane_max_deviation: f64,
    /// curved segments: the area-weighted fraction of `∂t/∂y` of the minority sign
    /// (0 when `t` is monotone across the rulings, 0.5 when it has no direction)
    pub t_reversal_fraction: f64,
}

/// One segment of a mesh.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Segment {
    /// planar face or curved piece
    pub kind: SegmentKind,
    /// local frame (for a curved segment, the type-(3) frame of MATH.md §7)
    pub frame: Frame,
    /// the vertices of the segment's triangles, sorted
    pub vertices: Vec<u32>,
    /// the estimate slot used for each of `vertices` (the vertex's sheet on this segment's side of a crease)
    pub vertex_slots: Vec<u32>,
    /// each of `vertices`' area within the segment (a third of its triangles' areas)
    pub vertex_areas: Vec<f64>,
    /// triangle indices, sorted
    pub triangles: Vec<u32>,
    /// boundary loops as vertex index loops (first vertex not repeated), oriented
    /// with the triangles; an open chain appears where the boundary is non-manifold
    pub boundary_loops: Vec<Vec<u32>>,
    /// curved segments: the range of `t = −n_y/n_z` over the vertex normals
    pub t_range: Option<(f64, f64)>,
    /// segments sharing an edge with this one
    pub neighbours: Vec<Neighbour>,
    /// figures
    pub stats: SegmentStats,
}

impl Segment {
    /// Whether this is a planar face.
    pub fn is_planar(&self) -> bool {
        matches!(self.kind, SegmentKind::Planar { .. })
    }
}

/// Mesh-wide figures of a [`Segmentation`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SegmentationSummary {
    /// planar faces
    pub planar: usize,
    /// curved segments
    pub curved: usize,
    /// fragments below `min_segment_triangles` merged into a neighbour
    pub merged_fragments: usize,
    /// the distance tolerance of planar faces used (model units)
    pub plane_tol: f64,
    /// the normal angle tolerance of planar faces used (degrees)
    pub planar_angle_deg: f64,
    /// largest normal angle to `e_z` over the curved segments (degrees)
    pub max_normal_angle_deg: f64,
    /// Σ |angle defect| over the segments' interior vertices (radians)
    pub integrated_abs_defect: f64,
    /// Σ of the segments' integrated |K_fit| (see [`SegmentStats::integrated_abs_fit_curvature`])
    pub integrated_abs_fit_curvature: f64,
}

/// The segments of a mesh.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Segmentation {
    /// the segments (planar faces first, then curved pieces)
    pub segments: Vec<Segment>,
    /// the segment of every triangle
    pub segment_of_triangle: Vec<u32>,
    /// mesh-wide figures
    pub summary: SegmentationSummary,
}

/// What the region growing reads of a triangle, in one cache line: the growing
/// visits triangles in breadth-first order, far from index order.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Tri {
    normal: [f64; 3],
    ruling: [f64; 3],
    /// the triangle's area
    area: f64,
    has_ruling: bool,
    sign: i8,
}

/// Asks for the cache line holding `xs[i]` (if there is one), without waiting
/// for it: the breadth-first loops know which triangles come next well before
/// they read them, and hardware prefetching cannot follow that order.
#[inline(always)]
fn prefetch<T>(xs: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(x) = xs.get(i) {
        // SAFETY: a prefetch is a hint; it reads nothing and cannot fault
        #[allow(unused_unsafe)]
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const T).cast())
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (xs, i);
}

/// For a breadth-first `queue` being read at `head`: the smooth-neighbour lists of
/// the entry [`PREFETCH_AHEAD`] × 2 ahead, and `each` of the neighbours of the entry
/// [`PREFETCH_AHEAD`] ahead (their records, loaded before the loop reaches them).
#[inline(always)]
fn prefetch_neighbours(queue: &[u32], head: usize, smooth: &[[u32; 3]], each: impl Fn(usize)) {
    if let Some(&t) = queue.get(head + 2 * PREFETCH_AHEAD) {
        prefetch(smooth, t as usize);
    }
    if let Some(&t) = queue.get(head + PREFETCH_AHEAD) {
        for u in smooth[t as usize] {
            each(u as usize);
        }
    }
}

/// `vec![x; n]`, filled at once, so its pages fault in here rather than one by
/// one in a later serial loop. (Huge pages for such arrays were tried: with the
/// kernel's `defrag = madvise` their faults stall on compaction, and the
/// segmentation got slower and less even, 0.55 → 0.60–0.77 s at 10⁶.)
fn filled<T: Clone>(n: usize, x: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, x);
    v
}

/// How far ahead in a breadth-first queue the growing prefetches the neighbours'
/// records (the smooth-neighbour lists twice as far ahead).
const PREFETCH_AHEAD: usize = 8;

/// Per-triangle inputs of the region growing.
struct TriData<'a> {
    tri: Vec<Tri>,
    flat: Vec<bool>,
    /// the neighbours across smooth edges, [`NO_TRIANGLE`] across the others
    smooth: Vec<[u32; 3]>,
    /// per slot, the normal and (last) 1 if singular, 0 if not
    slot: Vec<[f64; 4]>,
    corner_slots: &'a [[u32; 3]],
}

impl TriData<'_> {
    fn normal(&self, t: usize) -> [f64; 3] {
        self.tri[t].normal
    }

    fn ruling(&self, t: usize) -> Option<[f64; 3]> {
        let x = &self.tri[t];
        x.has_ruling.then_some(x.ruling)
    }

    fn sign(&self, t: usize) -> i8 {
        self.tri[t].sign
    }

    /// [`within`] from the packed slot normals.
    #[inline]
    fn within(&self, t: usize, axis: [f64; 3], cos: f64) -> bool {
        self.corner_slots[t].iter().all(|&s| {
            let x = &self.slot[s as usize];
            x[3] != 0.0 || dot([x[0], x[1], x[2]], axis) >= cos
        })
    }

    /// [`Moments::add_triangle`] from the packed slot normals.
    fn add_moments(&self, m: &mut Moments, t: usize) {
        self.add_moments_with(m, t, self.tri[t].area);
    }

    /// [`TriData::add_moments`] with the triangle's area `a` given (from the dense
    /// area array, not the record).
    #[inline]
    fn add_moments_with(&self, m: &mut Moments, t: usize, a: f64) {
        let w = a.max(1e-300) / 3.0;
        for &c in &self.corner_slots[t] {
            let x = &self.slot[c as usize];
            if x[3] != 0.0 {
                continue;
            }
            m.add_normal([x[0], x[1], x[2]], w);
        }
    }
}

/// Running state of a curved region.
#[derive(Clone, Copy)]
struct Criteria {
    axis: [f64; 3],
    cos_gamma: f64,
    sign: i8,
    ruling: Option<[f64; 3]>,
    cos_ruling: f64,
}

/// Whether every non-singular corner normal of triangle `t` lies within the cone
/// `dot(n, axis) ≥ cos` (a triangle with only singular corners imposes nothing).
fn within(est: &Estimates, t: usize, axis: [f64; 3], cos: f64) -> bool {
    est.corner_slots[t].iter().all(|&s| est.singular[s as usize] || dot(est.normals[s as usize], axis) >= cos)
}

/// Whether every corner of triangle `t` is singular (the triangle says nothing reliable about normals).
fn all_singular(est: &Estimates, t: usize) -> bool {
    est.corner_slots[t].iter().all(|&s| est.singular[s as usize])
}

impl Criteria {
    // the triangle's own record is tested before its corners (the tests are
    // independent; so the loads of both are under way together)
    #[inline]
    fn accepts(&self, d: &TriData, t: usize) -> bool {
        let s = d.sign(t);
        if self.sign != 0 && s != 0 && s != self.sign {
            return false;
        }
        let ruling_ok = match (d.ruling(t), self.ruling) {
            (Some(r), Some(m)) => dot(r, m).abs() >= self.cos_ruling,
            _ => true,
        };
        ruling_ok && d.within(t, self.axis, self.cos_gamma)
    }
}

struct Grower<'a> {
    mesh: &'a Mesh,
    est: &'a Estimates,
    d: &'a TriData<'a>,
    area: &'a [f64],
    seg_of: &'a mut Vec<u32>,
    mark: Vec<u32>,
    stamp: u32,
    queue: Vec<u32>,
    rejected: Vec<u32>,
}

impl Grower<'_> {
    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 1;
        }
        self.stamp
    }

    /// The normal of triangle `t` (its record's, computed afresh: the planar faces
    /// are found before the records are built).
    fn tri_normal(&self, t: usize) -> [f64; 3] {
        self.est.triangle_normal(t)
    }

    fn centroid(&self, t: usize) -> [f64; 3] {
        let tri = self.mesh.triangles[t];
        let c = add(add(self.mesh.positions[tri[0] as usize], self.mesh.positions[tri[1] as usize]), self.mesh.positions[tri[2] as usize]);
        scale(c, 1.0 / 3.0)
    }

    /// Prefetches what examining the neighbours of the queue's entries after
    /// `head` will read: their neighbour lists, then the neighbours' own records
    /// and marks, then their corners' slot records (each stage loaded by the one
    /// before, at a shorter distance).
    #[inline(always)]
    fn prefetch_ahead(&self, head: usize) {
        let (q, d) = (&self.queue, self.d);
        prefetch_neighbours(q, head, &d.smooth, |u| {
            prefetch(&d.tri, u);
            prefetch(d.corner_slots, u);
            prefetch(&self.mark, u);
            prefetch(self.seg_of, u);
        });
        if let Some(&t) = q.get(head + PREFETCH_AHEAD / 2) {
            for u in d.smooth[t as usize] {
                if let Some(c) = d.corner_slots.get(u as usize) {
                    for &s in c {
                        prefetch(&d.slot, s as usize);
                    }
                }
            }
        }
    }

    fn smooth_neighbours(&self, t: usize) -> impl Iterator<Item = usize> {
        self.d.smooth[t].into_iter().filter(|&u| u != NO_TRIANGLE).map(|u| u as usize)
    }

    /// Planar region from a flat seed; `None` if it is too small (then its flat
    /// triangles are marked tried).
    fn planar(&mut self, seed: usize, cos_a: f64, tol: f64, min_tris: usize, min_area: f64, tried: &mut [bool]) -> Vec<u32> {
        let st = self.next_stamp();
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let mut nsum = scale(self.tri_normal(seed), self.area[seed].max(1e-300));
        let mut csum = scale(self.centroid(seed), self.area[seed].max(1e-300));
        let mut asum = self.area[seed].max(1e-300);
        self.queue.clear();
        self.queue.push(seed as u32);
        // phase 1: flat triangles, running plane
        let mut head = 0;
        while head < self.queue.len() {
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !self.d.flat[u] || tried[u] {
                    continue;
                }
                let n = unit(nsum).unwrap_or(self.tri_normal(seed));
                let c = scale(csum, 1.0 / asum);
                if self.fits_plane(u, n, c, cos_a, tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                    self.queue.push(u as u32);
                    let a = self.area[u];
                    nsum = add(nsum, scale(self.tri_normal(u), a));
                    csum = add(csum, scale(self.centroid(u), a));
                    asum += a;
                }
            }
        }
        let core_len = region.len();
        let core_area: f64 = region.iter().map(|&t| self.area[t as usize]).sum();
        // phase 2: absorb any neighbouring triangle on the frozen plane
        let n = unit(nsum).unwrap_or(self.tri_normal(seed));
        let c = scale(csum, 1.0 / asum);
        let mut head = 0;
        self.queue.clear();
        self.queue.extend_from_slice(&region);
        while head < self.queue.len() {
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET {
                    continue;
                }
                if self.fits_plane(u, n, c, cos_a, tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                    self.queue.push(u as u32);
                }
            }
        }
        // the flat core must make the face, not the absorbed rim: a strip of a
        // gently curved surface fits a plane within tolerance too
        let area: f64 = region.iter().map(|&t| self.area[t as usize]).sum();
        if core_len < min_tris || core_area < min_area || core_area < PLANAR_CORE_FRACTION * area {
            for &t in &region {
                if self.d.flat[t as usize] {
                    tried[t as usize] = true;
                }
            }
            region.clear();
        }
        region
    }

    /// A planar facet from `seed` over smooth edges, among the unassigned triangles of
    /// `mask`: a neighbour joins if its own face normal is within the planar angle of
    /// the seed's and its vertices lie within `tol` of the seed triangle's plane (a
    /// fixed plane: a running one could creep along a gently crumpled sheet). Judged
    /// on the triangles' planes only, so a facet needs no interior vertex.
    fn facet(&mut self, seed: usize, mask: &[bool], cos_a: f64, tol: f64) -> Vec<u32> {
        let st = self.next_stamp();
        let topo = &self.est.topology;
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let c0 = self.centroid(seed);
        let mut head = 0;
        while head < region.len() {
            let t = region[head] as usize;
            head += 1;
            for u in self.smooth_neighbours(t) {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !mask[u] || topo.degenerate[u] {
                    continue;
                }
                let (n, c) = (topo.face_normals[seed], c0);
                let normal_ok = dot(topo.face_normals[u], n) >= cos_a;
                if normal_ok && self.mesh.triangles[u].iter().all(|&v| dot(sub(self.mesh.positions[v as usize], c), n).abs() <= tol) {
                    self.mark[u] = st;
                    region.push(u as u32);
                }
            }
        }
        region
    }

    fn fits_plane(&self, t: usize, n: [f64; 3], c: [f64; 3], cos_a: f64, tol: f64) -> bool {
        if dot(self.tri_normal(t), n) < cos_a {
            return false;
        }
        self.mesh.triangles[t].iter().all(|&v| dot(sub(self.mesh.positions[v as usize], c), n).abs() <= tol)
    }

    /// Grows a curved region from `seed` with a running axis; the neighbours it
    /// turned down are left in `self.rejected`. Also returns the region's sums
    /// (see [`RegionSums`]).
    fn grow_running(&mut self, seed: usize, cos_g: f64, cos_r: f64) -> (Vec<u32>, RegionSums) {
        self.rejected.clear();
        let st = self.next_stamp();
        let mut region = vec![seed as u32];
        self.mark[seed] = st;
        let mut sums = RegionSums::default();
        sums.add(self.d, seed);
        let a0 = self.area[seed].max(1e-300);
        let mut nsum = scale(self.d.normal(seed), a0);
        let mut crit = Criteria { axis: self.d.normal(seed), cos_gamma: cos_g, sign: self.d.sign(seed), ruling: self.d.ruling(seed), cos_ruling: cos_r };
        self.queue.clear();
        self.queue.push(seed as u32);
        let mut head = 0;
        while head < self.queue.len() {
            self.prefetch_ahead(head);
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET {
                    continue;
                }
                if !crit.accepts(self.d, u) {
                    self.rejected.push(u as u32);
                    continue;
                }
                self.mark[u] = st;
                region.push(u as u32);
                self.queue.push(u as u32);
                let a = self.d.tri[u].area.max(1e-300);
                nsum = add(nsum, scale(self.d.normal(u), a));
                crit.axis = unit(nsum).unwrap_or(crit.axis);
                if crit.sign == 0 {
                    crit.sign = self.d.sign(u);
                }
                // the running mean ruling is the region's ruling sum so far
                sums.add(self.d, u);
                if self.d.ruling(u).is_some() {
                    crit.ruling = sums.rsum.and_then(unit).or(crit.ruling);
                }
            }
        }
        (region, sums)
    }

    /// Flood fill from `start` with fixed criteria; also returns the region's sums.
    fn fill(&mut self, start: usize, crit: &Criteria) -> (Vec<u32>, RegionSums) {
        let st = self.next_stamp();
        let mut region = vec![start as u32];
        self.mark[start] = st;
        let mut sums = RegionSums::default();
        sums.add(self.d, start);
        self.queue.clear();
        self.queue.push(start as u32);
        let mut head = 0;
        while head < self.queue.len() {
            self.prefetch_ahead(head);
            let t = self.queue[head] as usize;
            head += 1;
            let nb = self.smooth_neighbours(t);
            for u in nb {
                if self.mark[u] == st || self.seg_of[u] != UNSET || !crit.accepts(self.d, u) {
                    continue;
                }
                self.mark[u] = st;
                region.push(u as u32);
                self.queue.push(u as u32);
                sums.add(self.d, u);
            }
        }
        (region, sums)
    }
}

/// Sums over a region in the order its triangles joined it: what
/// [`RegionSums::criteria`] turns into the region's criteria (axis, majority
/// sign, mean ruling) and the moments of its corner normals, kept while the
/// region grows so that neither needs another pass over it. Each sum adds the
/// same terms in the same order as a pass over the finished region would.
#[derive(Clone, Copy, Default)]
struct RegionSums {
    nsum: [f64; 3],
    signed: f64,
    rsum: Option<[f64; 3]>,
    moments: Moments,
}

impl RegionSums {
    fn add(&mut self, d: &TriData, t: usize) {
        let x = &d.tri[t];
        let a = x.area.max(1e-300);
        self.nsum = add(self.nsum, scale(x.normal, a));
        self.signed += a * x.sign as f64;
        if let Some(r) = d.ruling(t) {
            self.rsum = Some(match self.rsum {
                Some(s) => add(s, scale(r, a * dot(r, s).signum())),
                None => scale(r, a),
            });
        }
        d.add_moments(&mut self.moments, t);
    }

    /// The criteria the region defines (axis, majority sign, mean ruling); `first`
    /// is the region's first triangle.
    fn criteria(&self, d: &TriData, first: usize, cos_g: f64, cos_r: f64) -> Criteria {
        let sign = if self.signed > 0.0 {
            1
        } else if self.signed < 0.0 {
            -1
        } else {
            0
        };
        Criteria { axis: unit(self.nsum).unwrap_or(d.normal(first)), cos_gamma: cos_g, sign, ruling: self.rsum.and_then(unit), cos_ruling: cos_r }
    }
}

/// Whether `f` holds for every triangle of `tris` (in parallel on large sets).
fn all_of(tris: &[u32], f: impl Fn(usize) -> bool + Sync + Send) -> bool {
    if tris.len() > PARALLEL_TRIANGLES / 2 {
        tris.par_iter().with_min_len(4096).all(|&t| f(t as usize))
    } else {
        tris.iter().all(|&t| f(t as usize))
    }
}

/// Keeps the triangles of `tris` for which `f` holds, in order (the test runs in
/// parallel on large sets).
fn retain_of(tris: &mut Vec<u32>, f: impl Fn(usize) -> bool + Sync + Send) {
    if tris.len() > PARALLEL_TRIANGLES / 2 {
        let keep: Vec<bool> = tris.par_iter().with_min_len(4096).map(|&t| f(t as usize)).collect();
        let mut k = keep.iter();
        tris.retain(|_| k.next().copied().unwrap_or(false));
    } else {
        tris.retain(|&t| f(t as usize));
    }
}

/// [`Mesh::bbox_diagonal`] in parallel: the same value (the bounds of finite
/// positions do not depend on the order they are taken in, but for the sign of a
/// zero bound, which the differences do not see).
fn bbox_diagonal_par(mesh: &Mesh) -> f64 {
    let bounds = |(lo, hi): ([f64; 3], [f64; 3]), p: &[f64; 3]| (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])));
    let Some(&first) = mesh.positions.first() else { return 0.0 };
    let (lo, hi) =
        mesh.positions.par_chunks(1 << 16).map(|ch| ch.iter().fold((first, first), bounds)).reduce(|| (first, first), |a, b| bounds(bounds(a, &b.0), &b.1));
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
}

/// Splits the mesh into planar faces and curved pieces with type-(3) frames.
///
/// `est` must come from [`crate::estimate::estimate`] on the same `mesh`. Every
/// non-degenerate triangle lands in exactly one segment (degenerate ones join a
/// segment at one of their vertices). See the [module documentation](self).
///
/// # Errors
/// [`Error::Geometry`] for an empty mesh or bad options, [`Error::NonFinite`] for
/// non-finite positions, [`Error::DimensionMismatch`] if `est` belongs to another mesh.
pub fn segment(mesh: &Mesh, est: &Estimates, opts: &SegmentOptions) -> Result<Segmentation> {
    validate_mesh(mesh)?;
    let nv = mesh.positions.len();
    let nt = mesh.triangles.len();
    if est.vertex_count != nv {
        return Err(Error::DimensionMismatch { what: "estimates (vertices)", expected: nv, got: est.vertex_count });
    }
    if est.corner_slots.len() != nt || est.topology.adjacent.len() != nt || est.topology.areas.len() != nt {
        return Err(Error::DimensionMismatch { what: "estimates (triangles)", expected: nt, got: est.corner_slots.len() });
    }
    let nslots = est.normals.len();
    let per_slot = [
        est.rulings.len(),
        est.curvatures.len(),
        est.curvature_sigma.len(),
        est.singular.len(),
        est.fit_residual.len(),
        est.normal_spread.len(),
        est.neighbour_count.len(),
        est.fit_gaussian_curvature.len(),
    ];
    if let Some(&bad) = per_slot.iter().find(|&&l| l != nslots) {
        return Err(Error::DimensionMismatch { what: "estimates (per-slot arrays)", expected: nslots, got: bad });
    }
    let vertex_arrays_ok = est.on_boundary.len() == nv && est.angle_defect.len() == nv && est.topology.vertex_triangle_offsets.len() == nv + 1;
    let bad_slot = |c: &[u32; 3]| c.iter().any(|&s| s as usize >= nslots);
    let bad_slots = if nt > PARALLEL_TRIANGLES { est.corner_slots.par_iter().with_min_len(4096).any(bad_slot) } else { est.corner_slots.iter().any(bad_slot) };
    if bad_slots || !vertex_arrays_ok {
        return Err(Error::DimensionMismatch { what: "estimates (slots or vertices)", expected: nslots, got: est.corner_slots.len() });
    }
    let cone_ok = opts.gamma0_deg > 0.0 && opts.gamma0_deg < 90.0 && opts.growth_margin_deg >= 0.0 && opts.growth_margin_deg < opts.gamma0_deg;
    if !cone_ok {
        return Err(Error::Geometry("segment options: need 0 < γ₀ < 90° and 0 ≤ margin < γ₀".into()));
    }
    if !(opts.planar_angle_deg >= 0.0) || !(opts.ruling_angle_deg > 0.0) || opts.plane_tol.is_some_and(|t| !(t >= 0.0) || !t.is_finite()) {
        return Err(Error::Geometry("segment options: angles and tolerances must be non-negative and finite".into()));
    }
    let topo = &est.topology;
    let area = &topo.areas;
    let total_area: f64 = area.iter().sum();
    let diag = if nv > PARALLEL_TRIANGLES { bbox_diagonal_par(mesh) } else { mesh.bbox_diagonal() };
    let noise = est.summary.noise_level;
    let tol = opts.plane_tol.unwrap_or_else(|| (opts.plane_tol_rel * diag).max(3.0 * noise));
    let facet_tol = opts.facet_tol.filter(|t| *t >= 0.0 && t.is_finite()).unwrap_or(tol);
    // (a plane grown here that strays beyond the fit's tolerance is split into
    // facets by the pipeline, or refused)
    let plane_grow_tol = tol;
    let planar_angle = opts.planar_angle_deg.to_radians().max(3.0 * est.summary.median_normal_sigma);
    let cos_planar = planar_angle.cos();
    let kappa_floor = if diag > 0.0 { 8.0 * tol / (diag * diag) } else { 0.0 };
    let ksig = opts.curvature_significance.max(0.0);
    // per-slot flatness and curvature sign
    let par = nt > PARALLEL_TRIANGLES;
    fn per_tri<T: Send>(nt: usize, par: bool, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        if par {
            let mut v = Vec::with_capacity(nt);
            (0..nt).into_par_iter().with_min_len(4096).with_max_len(1 << 15).map(f).collect_into_vec(&mut v);
            v
        } else {
            (0..nt).map(f).collect()
        }
    }
    // (flat, κ where the curvature has a sign) per slot
    let per_slot: Vec<(bool, f64)> = per_tri(nslots, par, |s| {
        let [k1, k2] = est.curvatures[s];
        let sk = est.curvature_sigma[s];
        if sk.is_finite() {
            let thr = (ksig * sk).max(kappa_floor);
            if k1.abs() > thr && k2.abs() <= 0.5 * k1.abs() {
                (false, k1)
            } else {
                (k1.abs() <= thr, 0.0)
            }
        } else {
            // only a plane could be fitted: flat if enough points lie on it
            (est.neighbour_count[s] >= 4 && est.fit_residual[s] <= tol / 3.0 && est.normal_spread[s] <= planar_angle, 0.0)
        }
    });
    let (slot_flat, slot_kappa): (Vec<bool>, Vec<f64>) =
        if par { per_slot.par_iter().with_min_len(4096).copied().unzip() } else { per_slot.iter().copied().unzip() };
    drop(per_slot);
    // the triangles' records (wanted from the curved growing on; built while the
    // planar faces and smooth components are found)
    let tri_of = |t: usize| {
        let mut rsum: Option<[f64; 3]> = None;
        for &s in &est.corner_slots[t] {
            if let Some(r) = est.rulings[s as usize] {
                rsum = Some(match rsum {
                    Some(q) => add(q, scale(r, dot(r, q).signum())),
                    None => r,
                });
            }
        }
        let ruling = rsum.and_then(unit);
        let ks: f64 = est.corner_slots[t].iter().map(|&s| slot_kappa[s as usize]).sum();
        let sign = if ks > 0.0 {
            1
        } else if ks < 0.0 {
            -1
        } else {
            0
        };
        Tri { normal: est.triangle_normal(t), ruling: ruling.unwrap_or([0.0; 3]), area: area[t], has_ruling: ruling.is_some(), sign }
    };
    let mut d = TriData {
        tri: Vec::new(),
        flat: per_tri(nt, par, |t| est.corner_slots[t].iter().all(|&s| slot_flat[s as usize])),
        smooth: per_tri(nt, par, |t| std::array::from_fn(|k| if topo.edge_kind[t][k] == EdgeKind::Smooth { topo.adjacent[t][k] } else { NO_TRIANGLE })),
        slot: per_tri(nslots, par, |s| {
            let n = est.normals[s];
            [n[0], n[1], n[2], if est.singular[s] { 1.0 } else { 0.0 }]
        }),
        corner_slots: &est.corner_slots,
    };
    let mut seg_of = filled(nt, UNSET);
    let mut kinds: Vec<bool> = Vec::new(); // true = planar
                                           // planar faces judged on the triangles' own planes (whole components, facets):
                                           // never fragments, never merge targets (a neighbour's normals are not theirs)
    let mut by_planes: Vec<u32> = Vec::new();
    let cos_grow = (opts.gamma0_deg - opts.growth_margin_deg).to_radians().cos();
    let cos_keep = (opts.gamma0_deg - 0.5 * opts.growth_margin_deg).to_radians().cos();
    // fragments may stretch a neighbour's cone by the margin (staying below 90°)
    let cos_merge = (opts.gamma0_deg + opts.growth_margin_deg).min(89.0).to_radians().cos();
    let cos_r = opts.ruling_angle_deg.to_radians().cos();
    // 1. planar faces, then the smooth components of the rest (both serial, and
    //    neither reading the triangles' records, which are built meanwhile)
    let mut faces_and_components = || {
        let mut g = Grower { mesh, est, d: &d, area, seg_of: &mut seg_of, mark: filled(nt, 0), stamp: 0, queue: Vec::new(), rejected: Vec::new() };
        // 0. triangles the fit found to form a flat polyhedron: planar facets by
        //     their own planes, grown over smooth edges within the facet tolerance
        if let Some(mask) = opts.facet_triangles.as_deref().filter(|m| m.len() == nt) {
            for seed in 0..nt {
                if !mask[seed] || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
                    continue;
                }
                // half the tolerance from the seed's plane: the least-squares plane
                // the face is written on then stays within the tolerance of all
                let facet = g.facet(seed, mask, cos_planar, 0.5 * facet_tol);
                let id = kinds.len() as u32;
                kinds.push(true);
                by_planes.push(id);
                for &t in &facet {
                    g.seg_of[t as usize] = id;
                }
            }
        }
        // 0b. cone fans: one curved segment per connected set of one apex's triangles
        //     (kept whole like the facets: never fragments, never merge targets)
        if let Some(apex) = opts.fan_apex.as_deref().filter(|a| a.len() == nt) {
            for seed in 0..nt {
                if apex[seed] == UNSET || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
                    continue;
                }
                let id = kinds.len() as u32;
                kinds.push(false);
                by_planes.push(id);
                g.seg_of[seed] = id;
                let mut stack = vec![seed];
                while let Some(t) = stack.pop() {
                    for &u in &topo.adjacent[t] {
                        let u = u as usize;
                        if u != NO_TRIANGLE as usize && apex[u] == apex[seed] && g.seg_of[u] == UNSET && !topo.degenerate[u] {
                            g.seg_of[u] = id;
                            stack.push(u);
                        }
                    }
                }
            }
        }
        let mut tried = filled(nt, false);
        let min_area = opts.min_planar_area_fraction * total_area;
        for seed in 0..nt {
            if !d.flat[seed] || tried[seed] || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
                continue;
            }
            let region = g.planar(seed, cos_planar, plane_grow_tol, opts.min_planar_triangles.max(1), min_area, &mut tried);
            if region.is_empty() {
                continue;
            }
            let id = kinds.len() as u32;
            kinds.push(true);
            for &t in &region {
                g.seg_of[t as usize] = id;
            }
        }
        // 2. curved pieces: seeds ordered, per smooth component of the rest, from the
        //    extreme of the Gauss image (farthest from the component's mean normal);
        //    here the components, each in breadth-first order
        let mut comps: Vec<Vec<u32>> = Vec::new();
        let st = g.next_stamp();
        for s in 0..nt {
            if g.seg_of[s] != UNSET || g.mark[s] == st || topo.degenerate[s] {
                continue;
            }
            let mut comp: Vec<u32> = vec![s as u32];
            g.mark[s] = st;
            let mut head = 0;
            while head < comp.len() {
                prefetch_neighbours(&comp, head, &d.smooth, |u| {
                    prefetch(&g.mark, u);
                    prefetch(g.seg_of, u);
                    prefetch(&topo.degenerate, u);
                });
                let t = comp[head] as usize;
                head += 1;
                for k in 0..3 {
                    let u = d.smooth[t][k];
                    if u == NO_TRIANGLE {
                        continue;
                    }
                    let u = u as usize;
                    if g.mark[u] != st && g.seg_of[u] == UNSET && !topo.degenerate[u] {
                        g.mark[u] = st;
                        comp.push(u as u32);
                    }
                }
            }
            // a component bounded by creases and the mesh boundary that lies on one
            // plane within the tolerance is a planar face, however few triangles it
            // has: a box's sides have no interior vertex, so the vertex estimates
            // (which need a neighbourhood) cannot call them flat; this is judged on
            // the triangles' own planes
            // (clean data only: under noise, folds of single triangles make creases)
            if noise <= 0.1 * facet_tol && component_is_planar(mesh, topo, &comp, facet_tol, cos_planar) {
                let id = kinds.len() as u32;
                kinds.push(true);
                by_planes.push(id);
                for &t in &comp {
                    g.seg_of[t as usize] = id;
                }
                continue;
            }
            comps.push(comp);
        }
        (comps, g.mark, g.stamp)
    };
    let ((comps, mark, stamp), tri) =
        if par { rayon::join(faces_and_components, || per_tri(nt, par, tri_of)) } else { (faces_and_components(), per_tri(nt, par, tri_of)) };
    d.tri = tri;
    let d = d;
    let mut g = Grower { mesh, est, d: &d, area, seg_of: &mut seg_of, mark, stamp, queue: Vec::new(), rejected: Vec::new() };
    // per component, triangles keyed by their normal's alignment with the mean
    let mut components: Vec<Vec<(f64, u32)>> = Vec::new();
    for comp in comps {
        // Σ A n in the order of `comp`: the terms gathered (in parallel), then added
        let terms = ordered_map(&comp, par, |_, &t| scale(d.normal(t as usize), area[t as usize]));
        let mut nsum = [0.0; 3];
        for x in terms {
            nsum = add(nsum, x);
        }
        let mean = unit(nsum).unwrap_or([0.0; 3]);
        components.push(ordered_map(&comp, par, |_, &t| (dot(d.normal(t as usize), mean), t)));
    }
    // seeds in order of that key, taken in growing sorted chunks (most triangles are
    // assigned long before their turn as seeds, so the full sort is never needed)
    let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let mut seeds: Vec<u32> = Vec::new();
    for mut keyed in components {
        let mut chunk_len = 256usize;
        loop {
            keyed.retain(|x| g.seg_of[x.1 as usize] == UNSET);
            if keyed.is_empty() {
                break;
            }
            let k = chunk_len.min(keyed.len());
            if keyed.len() > k {
                keyed.select_nth_unstable_by(k - 1, cmp);
            }
            keyed[..k].sort_unstable_by(cmp);
            seeds.clear();
            seeds.extend(keyed.drain(..k).map(|x| x.1));
            chunk_len = chunk_len.saturating_mul(2);
            for &seed in &seeds {
                let seed = seed as usize;
                if g.seg_of[seed] != UNSET {
                    continue;
                }
                let (mut region, mut sums) = g.grow_running(seed, cos_grow, cos_r);
                // the region is stable if its own criteria keep all of it and turn down
                // every neighbour it turned down: a refill would find the same
                let grown = g.stamp;
                let crit = sums.criteria(&d, seed, cos_grow, cos_r);
                // a large region is the set of triangles marked with its stamp: its
                // triangle-wise tests then run over the records in index order (a
                // stream) instead of in the order it grew (a cache miss each)
                let large = par && region.len() >= nt / 8;
                let all_accepted = if large {
                    let mark = &g.mark;
                    (0..nt).into_par_iter().with_min_len(4096).all(|t| mark[t] != grown || crit.accepts(&d, t))
                } else {
                    all_of(&region, |t| crit.accepts(&d, t))
                };
                let stable = all_accepted && all_of(&g.rejected, |t| g.mark[t] == grown || !crit.accepts(&d, t));
                for _ in 0..if stable { 0 } else { 4 } {
                    let crit = sums.criteria(&d, region[0] as usize, cos_grow, cos_r);
                    let start = if crit.accepts(&d, seed) {
                        seed
                    } else {
                        region.iter().map(|&t| t as usize).max_by(|&a, &b| dot(d.normal(a), crit.axis).total_cmp(&dot(d.normal(b), crit.axis))).unwrap_or(seed)
                    };
                    if !crit.accepts(&d, start) {
                        break;
                    }
                    let (next, next_sums) = g.fill(start, &crit);
                    let same = next.len() == region.len();
                    region = next;
                    sums = next_sums;
                    if same {
                        break;
                    }
                }
                // keep only what the segment's own frame axis (MATH.md §7) holds within
                // γ₀ − margin/2; the other half of the margin covers the last change of axis
                for pass in 0..3 {
                    let moments = if pass == 0 { sums.moments } else { Moments::of(est, area, &region) };
                    let axis = moments.axis();
                    let before = region.len();
                    if large {
                        // (the dropped triangles lose the region's stamp)
                        let (mark, st) = (&mut g.mark, g.stamp);
                        let keep = per_tri(nt, par, |t| mark[t] == st && d.within(t, axis, cos_keep));
                        region.retain(|&t| {
                            let k = keep[t as usize];
                            if !k {
                                mark[t as usize] = 0;
                            }
                            k
                        });
                    } else {
                        retain_of(&mut region, |t| d.within(t, axis, cos_keep));
                    }
                    if region.len() == before {
                        break;
                    }
                }
                if region.is_empty() {
                    region.push(seed as u32);
                }
                let id = kinds.len() as u32;
                kinds.push(false);
                if large && !(region.len() == 1 && g.mark[region[0] as usize] != g.stamp) {
                    let (mark, st) = (&g.mark, g.stamp);
                    g.seg_of.par_iter_mut().with_min_len(4096).enumerate().for_each(|(t, s)| {
                        if mark[t] == st {
                            *s = id;
                        }
                    });
                } else {
                    for &t in &region {
                        g.seg_of[t as usize] = id;
                    }
                }
                // a seed dropped by its own region starts another one
                if g.seg_of[seed] == UNSET {
                    let id = kinds.len() as u32;
                    kinds.push(false);
                    g.seg_of[seed] = id;
                }
            }
        }
    }
    drop(g);

    // 3. degenerate triangles join a segment at one of their vertices
    for t in 0..nt {
        if seg_of[t] != UNSET {
            continue;
        }
        let found = mesh.triangles[t].iter().flat_map(|&v| topo.triangles_of(v as usize).iter()).map(|&u| seg_of[u as usize]).find(|&s| s != UNSET);
        match found {
            Some(s) => seg_of[t] = s,
            None => {
                seg_of[t] = kinds.len() as u32;
                kinds.push(false);
            }
        }
    }
    // 4. merge fragments into the neighbour sharing the most smooth edges (curved
    //    first) if the fragment fits it: normals within γ₀ + margin of the union's
    //    axis for a curved neighbour, within twice the planar angle of a planar face's
    //    normal; a fragment that fits nowhere stays
    let mut merged_fragments = 0;
    // each segment's moments as a pass over its sorted triangles sums them, where known
    let kept_moments: Vec<Option<Moments>>;
    // each segment's triangles in index order, where no fragment merged
    let unmerged_members: Option<Vec<Vec<u32>>>;
    {
        let nseg = kinds.len();
        let mut size = vec![0usize; nseg];
        for &s in &seg_of {
            size[s as usize] += 1;
        }
        let mut members: Vec<Vec<u32>> = size.iter().map(|&n| Vec::with_capacity(n)).collect();
        for (t, &s) in seg_of.iter().enumerate() {
            members[s as usize].push(t as u32);
        }
        // per segment, over its triangles in index order: Σ A n, the moments, the
        // area and the area-weighted curvature sign across the rulings (an inflection
        // between two pieces shows as opposite signs); segments are independent
        let sums_of = |tris: &Vec<u32>| {
            let (mut n, mut m, mut a, mut sg) = ([0.0; 3], Moments::default(), 0.0, 0.0);
            for &t in tris {
                let t = t as usize;
                n = add(n, scale(d.normal(t), area[t]));
                d.add_moments(&mut m, t);
                a += area[t];
                sg += area[t] * d.sign(t) as f64;
            }
            (n, m, a, sg)
        };
        // a large segment's sums in two halves at once: each sum still adds its
        // terms in the same order
        let sums_of_large = |tris: &Vec<u32>| {
            let (first, rows12) = rayon::join(
                || {
                    let (mut n, mut a, mut sg) = ([0.0; 3], 0.0, 0.0);
                    for &t in tris {
                        let t = t as usize;
                        n = add(n, scale(d.normal(t), area[t]));
                        a += area[t];
                        sg += area[t] * d.sign(t) as f64;
                    }
                    (n, a, sg)
                },
                || {
                    let mut m = Moments::default();
                    for &t in tris {
                        let t = t as usize;
                        d.add_moments_with(&mut m, t, area[t]);
                    }
                    m
                },
            );
            let ((n, a, sg), m) = (first, rows12);
            (n, m, a, sg)
        };
        let sums: Vec<([f64; 3], Moments, f64, f64)> = if par {
            members.par_iter().with_max_len(1).map(|tris| if tris.len() >= PARALLEL_TRIANGLES / 2 { sums_of_large(tris) } else { sums_of(tris) }).collect()
        } else {
            members.iter().map(sums_of).collect()
        };
        let mut nsum: Vec<[f64; 3]> = sums.iter().map(|x| x.0).collect();
        let mut moments: Vec<Moments> = sums.iter().map(|x| x.1).collect();
        let mut seg_area: Vec<f64> = sums.iter().map(|x| x.2).collect();
        let mut seg_sign: Vec<f64> = sums.iter().map(|x| x.3).collect();
        drop(sums);
        // under noise a small fragment's sign says little: it merges as before
        let signs_reliable = noise <= 0.1 * tol;
        // fragments: too few triangles, or (curved ones) too small a share of the area
        let small_area = opts.min_segment_area_fraction * total_area;
        let mut judged_by_planes = vec![false; nseg];
        for &id in &by_planes {
            judged_by_planes[id as usize] = true;
        }
        let is_fragment = |s: usize| size[s] > 0 && !judged_by_planes[s] && (size[s] < opts.min_segment_triangles || (!kinds[s] && seg_area[s] < small_area));
        let mut order: Vec<usize> = (0..nseg).filter(|&s| is_fragment(s)).collect();
        order.sort_by(|&a, &b| seg_area[a].total_cmp(&seg_area[b]));
        let mut remap: Vec<u32> = (0..nseg as u32).collect();
        // segments that took in a fragment (their moments no longer sum their
        // triangles in index order)
        let mut absorbed = vec![false; nseg];
        let find = |remap: &Vec<u32>, mut s: u32| {
            while remap[s as usize] != s {
                s = remap[s as usize];
            }
            s
        };
        let cos_planar2 = (2.0 * planar_angle).min(std::f64::consts::FRAC_PI_2).cos();
        for s in order {
            if find(&remap, s as u32) != s as u32 {
                continue;
            }
            let mut count: FastMap<u32, usize> = FastMap::default();
            let frag = std::mem::take(&mut members[s]);
            // a fragment with no reliable normal (a fold under noise) may cross creases
            let unreliable = frag.iter().all(|&t| all_singular(est, t as usize));
            for &t in &frag {
                for k in 0..3 {
                    let u = topo.adjacent[t as usize][k];
                    if u == NO_TRIANGLE || (topo.edge_kind[t as usize][k] != EdgeKind::Smooth && !unreliable) {
                        continue;
                    }
                    let o = find(&remap, seg_of[u as usize]);
                    if o != s as u32 {
                        *count.entry(o).or_insert(0) += 1;
                    }
                }
            }
            let mut cands: Vec<(u32, usize)> = count.into_iter().collect();
            cands.sort_by_key(|&(o, c)| (kinds[o as usize], std::cmp::Reverse(c), o));
            for (o, _) in cands {
                let (o, s) = (o as usize, s);
                if judged_by_planes[o] {
                    continue;
                }
                let fits = if unreliable {
                    true
                } else if kinds[o] {
                    let Some(axis) = unit(nsum[o]) else { continue };
                    frag.iter().all(|&t| dot(d.normal(t as usize), axis) >= cos_planar2)
                } else {
                    // the union's frame axis must hold the fragment and (unless the
                    // fragment is too small to move it) the neighbour
                    let mut union = moments[o];
                    union.merge(&moments[s]);
                    let axis = union.axis();
                    let check_o = seg_area[s] > 0.01 * seg_area[o];
                    // a piece of fair size never merges across an inflection generator:
                    // the union's t would turn back (small by area only means small
                    // against the whole model, e.g. one narrow CAD face)
                    let across_inflection = signs_reliable
                        && size[s] >= opts.min_segment_triangles
                        && seg_sign[s] * seg_sign[o] < 0.0
                        && seg_sign[s].abs() > 0.5 * seg_area[s]
                        && seg_sign[o].abs() > 0.5 * seg_area[o];
                    !across_inflection
                        && frag.iter().all(|&t| d.within(t as usize, axis, cos_merge))
                        && (!check_o || all_of(&members[o], |t| d.within(t, axis, cos_merge)))
                };
                if fits {
                    remap[s] = o as u32;
                    absorbed[o] = true;
                    nsum[o] = add(nsum[o], nsum[s]);
                    let ms = moments[s];
                    moments[o].merge(&ms);
                    seg_area[o] += seg_area[s];
                    seg_sign[o] += seg_sign[s];
                    members[o].extend_from_slice(&frag);
                    merged_fragments += 1;
                    break;
                }
            }
            if remap[s] == s as u32 {
                members[s] = frag;
            }
        }
        if merged_fragments > 0 {
            for s in seg_of.iter_mut() {
                *s = find(&remap, *s);
            }
        }
        unmerged_members = (merged_fragments == 0).then_some(members);
        kept_moments = moments.into_iter().zip(&absorbed).map(|(m, &ab)| (!ab).then_some(m)).collect();
    }
    // 5. compact: planar faces first, then curved pieces, in creation order
    let nseg = kinds.len();
    let used: Vec<bool> = match &unmerged_members {
        Some(members) => members.iter().map(|m| !m.is_empty()).collect(),
        None => {
            let mut used = vec![false; nseg];
            for &s in &seg_of {
                used[s as usize] = true;
            }
            used
        }
    };
    let mut new_id = vec![UNSET; nseg];
    let mut next = 0u32;
    for pass_planar in [true, false] {
        for s in 0..nseg {
            if used[s] && kinds[s] == pass_planar {
                new_id[s] = next;
                next += 1;
            }
        }
    }
    if par {
        seg_of.par_iter_mut().with_min_len(4096).for_each(|s| *s = new_id[*s as usize]);
    } else {
        for s in seg_of.iter_mut() {
            *s = new_id[*s as usize];
        }
    }
    let mut planar_of = vec![false; next as usize];
    for s in 0..nseg {
        if new_id[s] != UNSET {
            planar_of[new_id[s] as usize] = kinds[s];
        }
    }
    let mut tris_of: Vec<Vec<u32>> = vec![Vec::new(); next as usize];
    match unmerged_members {
        // the same lists, as the compaction renumbers them
        Some(members) => {
            for (s, m) in members.into_iter().enumerate() {
                if new_id[s] != UNSET {
                    tris_of[new_id[s] as usize] = m;
                }
            }
        }
        None => {
            for (t, &s) in seg_of.iter().enumerate() {
                tris_of[s as usize].push(t as u32);
            }
        }
    }
    // 6. per-segment frames, kinds, loops, statistics
    // large segments one at a time, each in parallel within; the others side by side
    let build_all = |seg_of: &[u32], tris_of: Vec<Vec<u32>>, planar_of: &[bool], moments: Vec<Option<Moments>>| -> Vec<Segment> {
        type Job = (usize, Vec<u32>, Option<Moments>);
        let large = |n: usize| par && n >= PARALLEL_TRIANGLES / 2;
        let nseg = tris_of.len();
        let jobs: Vec<Job> = tris_of.into_iter().zip(moments).enumerate().map(|(i, (t, m))| (i, t, m)).collect();
        let (big, small): (Vec<Job>, Vec<Job>) = jobs.into_iter().partition(|j| large(j.1.len()));
        let threads = if par { rayon::current_num_threads().max(1) } else { 1 };
        let chunk = small.len().div_ceil(threads).max(1);
        let mut parts: Vec<Vec<Job>> = Vec::new();
        let mut small = small.into_iter().peekable();
        while small.peek().is_some() {
            parts.push(small.by_ref().take(chunk).collect());
        }
        let build_small = || -> Vec<Vec<(usize, Segment)>> {
            parts
                .into_par_iter()
                .map(|part| {
                    let mut local = vec![UNSET; nv];
                    part.into_iter()
                        .map(|(sid, tris, m)| (sid, build_segment(mesh, est, seg_of, sid as u32, tris, planar_of[sid], m, false, &mut local)))
                        .collect()
                })
                .collect()
        };
        let build_big = || -> Vec<(usize, Segment)> {
            if big.is_empty() {
                return Vec::new();
            }
            let mut local = vec![UNSET; nv];
            big.into_iter().map(|(sid, tris, m)| (sid, build_segment(mesh, est, seg_of, sid as u32, tris, planar_of[sid], m, true, &mut local))).collect()
        };
        // the small segments side by side with the large ones (whose serial
        // parts leave a core free)
        let (built, built_big) = if par { rayon::join(build_small, build_big) } else { (build_small(), build_big()) };
        let mut out: Vec<Option<Segment>> = (0..nseg).map(|_| None).collect();
        for (sid, seg) in built.into_iter().flatten().chain(built_big) {
            out[sid] = Some(seg);
        }
        out.into_iter().flatten().collect()
    };
    let mut moments_of = vec![None; next as usize];
    for (s, m) in kept_moments.into_iter().enumerate() {
        if new_id[s] != UNSET {
            moments_of[new_id[s] as usize] = m;
        }
    }
    let mut segments = build_all(&seg_of, tris_of, &planar_of, moments_of);
    // 7. triangles past a turn of the Gauss image go to the neighbour they belong to
    // (clean data only: under noise single triangles reverse t by the noise)
    // (not with cone fans: their pieces are made whole on purpose)
    let peel = if noise <= 0.1 * tol && opts.fan_apex.is_none() { peel_turn_backs(mesh, est, &segments, &seg_of, &planar_of, cos_merge) } else { None };
    if let Some((peeled_of, peeled_planar)) = peel {
        seg_of = peeled_of;
        planar_of = peeled_planar;
        let mut tris_of: Vec<Vec<u32>> = vec![Vec::new(); planar_of.len()];
        for (t, &s) in seg_of.iter().enumerate() {
            tris_of[s as usize].push(t as u32);
        }
        let unknown = vec![None; tris_of.len()];
        segments = build_all(&seg_of, tris_of, &planar_of, unknown);
    }
    // neighbours
    // shared edges of each pair of segments, and whether all of them are creases
    type SharedEdges = (Vec<(u32, u32)>, bool);
    let mut pairs: FastMap<(u32, u32), SharedEdges> = FastMap::default();
    // the edges between segments, in triangle and edge order (found in parallel)
    let cross: Vec<(u32, u8)> = ordered_range_flat_map(nt, par, |t, out| {
        for k in 0..3 {
            let u = topo.adjacent[t][k];
            if u != NO_TRIANGLE && (u as usize) >= t && seg_of[t] != seg_of[u as usize] {
                out.push((t as u32, k as u8));
            }
        }
    });
    for (t, k) in cross {
        let (t, k) = (t as usize, k as usize);
        let (a, b) = (seg_of[t], seg_of[topo.adjacent[t][k] as usize]);
        let tri = mesh.triangles[t];
        let e = pairs.entry((a.min(b), a.max(b))).or_insert((Vec::new(), true));
        e.0.push((tri[k], tri[(k + 1) % 3]));
        e.1 &= topo.edge_kind[t][k] == EdgeKind::Sharp;
    }
    let mut keys: Vec<(u32, u32)> = pairs.keys().copied().collect();
    keys.sort_unstable();
    for key in keys {
        let (edges, sharp) = &pairs[&key];
        let chains = chain_edges(edges);
        for (me, other) in [(key.0, key.1), (key.1, key.0)] {
            segments[me as usize].neighbours.push(Neighbour { segment: other as usize, chains: chains.clone(), shared_edges: edges.len(), sharp: *sharp });
        }
    }
    let mut summary = SegmentationSummary { merged_fragments, plane_tol: tol, planar_angle_deg: planar_angle.to_degrees(), ..Default::default() };
    for s in &segments {
        if s.is_planar() {
            summary.planar += 1;
        } else {
            summary.curved += 1;
            summary.max_normal_angle_deg = summary.max_normal_angle_deg.max(s.stats.max_normal_angle_deg);
        }
        summary.integrated_abs_defect += s.stats.integrated_abs_defect;
        summary.integrated_abs_fit_curvature += s.stats.integrated_abs_fit_curvature;
    }
    Ok(Segmentation { segments, segment_of_triangle: seg_of, summary })
}

/// Whether the triangles `comp` lie on one plane: every vertex within `tol` of the
/// area-weighted least-squares plane (normal `Σ Aₜ nₜ / |Σ Aₜ nₜ|` over the
/// consistently oriented face normals, through the area-weighted centroid), and every
/// triangle's own normal within the planar angle (`cos_planar`) of it. Zero-area
/// triangles count through their vertices only.
fn component_is_planar(mesh: &Mesh, topo: &crate::estimate::Topology, comp: &[u32], tol: f64, cos_planar: f64) -> bool {
    let (mut nsum, mut csum, mut asum) = ([0.0; 3], [0.0; 3], 0.0);
    for &t in comp {
        let t = t as usize;
        let a = topo.areas[t];
        nsum = add(nsum, scale(topo.face_normals[t], a));
        let [p, q, r] = mesh.triangles[t].map(|v| mesh.positions[v as usize]);
        csum = add(csum, scale(add(add(p, q), r), a / 3.0));
        asum += a;
    }
    let Some(n) = unit(nsum) else { return false };
    if !(asum > 0.0) {
        return false;
    }
    let c = scale(csum, 1.0 / asum);
    comp.iter().all(|&t| {
        let t = t as usize;
        let nt = topo.face_normals[t];
        let normal_ok = topo.areas[t] == 0.0 || nt == [0.0; 3] || dot(nt, n) >= cos_planar;
        normal_ok && mesh.triangles[t].iter().all(|&v| dot(sub(mesh.positions[v as usize], c), n).abs() <= tol)
    })
}

/// Sign and size of `∂t/∂y` over a triangle in a segment's frame: the gradient of the
/// slope `t = −n_y/n_z` of its corner normals, linear over the triangle's projection
/// to the local xy-plane. `None` where a corner is singular or the projection degenerate.
fn slope_gradient_y(mesh: &Mesh, est: &Estimates, frame: &Frame, t: usize) -> Option<f64> {
    let corners = est.corner_slots[t];
    let mut tv = [0.0; 3];
    for k in 0..3 {
        let c = corners[k] as usize;
        if est.singular[c] {
            return None;
        }
        tv[k] = frame.slope(est.normals[c])?;
    }
    let q = mesh.triangles[t].map(|v| frame.to_local(mesh.positions[v as usize]));
    let (x1, y1, x2, y2) = (q[1][0] - q[0][0], q[1][1] - q[0][1], q[2][0] - q[0][0], q[2][1] - q[0][1]);
    let det = x1 * y2 - x2 * y1;
    if !(det.abs() > 1e-300) {
        return None;
    }
    let (d1, d2) = (tv[1] - tv[0], tv[2] - tv[0]);
    let gy = (x1 * d2 - x2 * d1) / det;
    gy.is_finite().then_some(gy)
}

/// Moves out of each curved segment the triangles that lie past a turn of its Gauss
/// image: connected groups of triangles at the segment's border on which `t` runs
/// against the segment's majority direction (`∂t/∂y` of the minority sign). They come
/// from weak-signal triangles near an inflection generator, which may join either
/// side while the regions grow; on the wrong side `t` is not monotone and no type-(3)
/// surface can follow them (MATH.md §7). Each group goes to the curved neighbour it
/// shares most edges with, or becomes a segment of its own. Returns the new
/// assignment, or `None` when nothing moved.
fn peel_turn_backs(mesh: &Mesh, est: &Estimates, segments: &[Segment], seg_of: &[u32], planar_of: &[bool], cos_merge: f64) -> Option<(Vec<u32>, Vec<bool>)> {
    let topo = &est.topology;
    let mut out = seg_of.to_vec();
    let mut planar = planar_of.to_vec();
    let mut moved = false;
    for (sid, seg) in segments.iter().enumerate() {
        if seg.is_planar() || seg.stats.t_reversal_fraction <= 0.0 {
            continue;
        }
        let gy: Vec<(u32, f64)> = seg.triangles.iter().filter_map(|&t| slope_gradient_y(mesh, est, &seg.frame, t as usize).map(|g| (t, g))).collect();
        let (pos, neg) = gy.iter().fold((0.0, 0.0), |(p, n), &(t, g)| {
            let w = topo.areas[t as usize] * g.abs();
            if g > 0.0 {
                (p + w, n)
            } else {
                (p, n + w)
            }
        });
        let major = if pos >= neg { 1.0 } else { -1.0 };
        let minority: FastMap<u32, ()> = gy.iter().filter(|&&(_, g)| g * major < 0.0).map(|&(t, _)| (t, ())).collect();
        if minority.is_empty() {
            continue;
        }
        // flood from the border through minority triangles
        let on_border = |t: u32| topo.adjacent[t as usize].iter().any(|&u| u == NO_TRIANGLE || seg_of[u as usize] != sid as u32);
        let mut seen: FastMap<u32, ()> = FastMap::default();
        for &start in minority.keys() {
            if seen.contains_key(&start) || !on_border(start) {
                continue;
            }
            let mut group = vec![start];
            seen.insert(start, ());
            let mut i = 0;
            while i < group.len() {
                let t = group[i];
                i += 1;
                for &u in &topo.adjacent[t as usize] {
                    if u != NO_TRIANGLE && seg_of[u as usize] == sid as u32 && minority.contains_key(&u) && !seen.contains_key(&u) {
                        seen.insert(u, ());
                        group.push(u);
                    }
                }
            }
            // a group is peeled only while the segment keeps most of its area
            let garea: f64 = group.iter().map(|&t| topo.areas[t as usize]).sum();
            if garea > 0.25 * seg.stats.area {
                continue;
            }
            let mut votes: FastMap<u32, usize> = FastMap::default();
            for &t in &group {
                for &u in &topo.adjacent[t as usize] {
                    if u != NO_TRIANGLE {
                        let o = seg_of[u as usize];
                        if o != sid as u32 && !planar_of[o as usize] {
                            *votes.entry(o).or_default() += 1;
                        }
                    }
                }
            }
            // the neighbour must hold the group's normals in its cone
            let target = votes
                .into_iter()
                .filter(|&(o, _)| {
                    // the frame's e_z has a canonical sign, not the normals' orientation
                    let ez = segments[o as usize].frame.axes[2];
                    [ez, scale(ez, -1.0)].into_iter().any(|axis| group.iter().all(|&t| within(est, t as usize, axis, cos_merge)))
                })
                .max_by_key(|&(o, c)| (c, std::cmp::Reverse(o)))
                .map(|(o, _)| o)
                .unwrap_or_else(|| {
                    planar.push(false);
                    (planar.len() - 1) as u32
                });
            for &t in &group {
                out[t as usize] = target;
            }
            moved = true;
        }
    }
    moved.then_some((out, planar))
}

/// Second moments `Σ w n nᵀ` and first moments `Σ w n` of the non-singular corner
/// normals of a set of triangles, each corner weighted by a third of its triangle's
/// area (so each vertex by its area within the set).
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    m: [[f64; 3]; 3],
    s: [f64; 3],
}

impl Moments {
    fn of(est: &Estimates, area: &[f64], tris: &[u32]) -> Moments {
        let mut m = Moments::default();
        for &t in tris {
            m.add_triangle(est, area, t as usize);
        }
        m
    }

    fn add_triangle(&mut self, est: &Estimates, area: &[f64], t: usize) {
        let w = area[t].max(1e-300) / 3.0;
        for &c in &est.corner_slots[t] {
            let c = c as usize;
            if est.singular[c] {
                continue;
            }
            self.add_normal(est.normals[c], w);
        }
    }

    fn add_normal(&mut self, n: [f64; 3], w: f64) {
        outer_add(&mut self.m, n, w);
        self.s = add(self.s, scale(n, w));
    }

    fn merge(&mut self, o: &Moments) {
        for i in 0..3 {
            for j in 0..3 {
                self.m[i][j] += o.m[i][j];
            }
        }
        self.s = add(self.s, o.s);
    }

    /// The principal eigenvector, oriented with the mean normal (MATH.md §7).
    fn axis(&self) -> [f64; 3] {
        let (e, _) = principal(self.m);
        let mean = unit(self.s).unwrap_or([0.0, 0.0, 1.0]);
        match unit(e) {
            Some(e) if dot(e, mean) < 0.0 => scale(e, -1.0),
            Some(e) => e,
            None => mean,
        }
    }
}

/// Links undirected edges into polylines (open chains first from their ends, then cycles).
fn chain_edges(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut adj: FastMap<u32, Vec<usize>> = FastMap::default();
    for (i, &(a, b)) in edges.iter().enumerate() {
        adj.entry(a).or_default().push(i);
        adj.entry(b).or_default().push(i);
    }
    let mut used = vec![false; edges.len()];
    let mut chains = Vec::new();
    let mut starts: Vec<u32> = adj.iter().filter(|(_, e)| e.len() != 2).map(|(v, _)| *v).collect();
    starts.sort_unstable();
    let walk = |start: u32, used: &mut Vec<bool>| -> Option<Vec<u32>> {
        let mut chain = vec![start];
        let mut cur = start;
        loop {
            let next = adj.get(&cur).and_then(|es| es.iter().copied().find(|&e| !used[e]));
            let Some(e) = next else { break };
            used[e] = true;
            let (a, b) = edges[e];
            cur = if a == cur { b } else { a };
            if cur == start {
                break;
            }
            chain.push(cur);
        }
        (chain.len() > 1).then_some(chain)
    };
    for s in starts {
        while adj.get(&s).is_some_and(|es| es.iter().any(|&e| !used[e])) {
            if let Some(c) = walk(s, &mut used) {
                chains.push(c);
            }
        }
    }
    for i in 0..edges.len() {
        if !used[i] {
            if let Some(c) = walk(edges[i].0, &mut used) {
                chains.push(c);
            }
        }
    }
    chains
}

/// Principal eigenvector (largest eigenvalue) of a symmetric 3×3 matrix, and all eigenvalues.
fn principal(m: [[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let eig = mat.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let v = eig.eigenvectors.column(idx[0]);
    ([v[0], v[1], v[2]], [eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]], eig.eigenvalues[idx[2]]])
}

fn outer_add(m: &mut [[f64; 3]; 3], a: [f64; 3], w: f64) {
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] += w * a[i] * a[j];
        }
    }
}

/// Makes the largest-magnitude component of `v` positive (a deterministic sign).
fn canonical_sign(v: [f64; 3]) -> [f64; 3] {
    let i = (0..3).fold(0, |b, i| if v[i].abs() > v[b].abs() { i } else { b });
    if v[i] < 0.0 {
        scale(v, -1.0)
    } else {
        v
    }
}

/// The vertices (sorted), their slots and their areas within a set of triangles.
/// `local` (all [`UNSET`] on entry) receives each vertex's index in the list; the
/// caller resets it with [`clear_local`].
fn segment_vertices(mesh: &Mesh, est: &Estimates, tris: &[u32], local: &mut [u32]) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
    let mut verts = Vec::new();
    for &t in tris {
        for &v in &mesh.triangles[t as usize] {
            if local[v as usize] == UNSET {
                local[v as usize] = 0;
                verts.push(v);
            }
        }
    }
    verts.sort_unstable();
    for (i, &v) in verts.iter().enumerate() {
        local[v as usize] = i as u32;
    }
    let mut slots = vec![UNSET; verts.len()];
    let mut areas = vec![0.0; verts.len()];
    for &t in tris {
        let t = t as usize;
        for c in 0..3 {
            let i = local[mesh.triangles[t][c] as usize] as usize;
            if slots[i] == UNSET {
                slots[i] = est.corner_slots[t][c];
            }
            areas[i] += est.topology.areas[t] / 3.0;
        }
    }
    (verts, slots, areas)
}

fn clear_local(local: &mut [u32], verts: &[u32]) {
    for &v in verts {
        local[v as usize] = UNSET;
    }
}

/// The vertices of segment `sid` (sorted), their slots and their areas, from the
/// vertices' incidence lists, in parallel: the same lists as [`segment_vertices`]
/// makes from `tris`, when `tris` (sorted) holds no degenerate triangle (those are
/// not in the incidence lists). Each vertex's slot is that of its first triangle
/// in the segment, and its area sums its triangles in index order, as there.
/// Scans every vertex of the mesh: for segments holding much of it.
fn segment_vertices_par(mesh: &Mesh, est: &Estimates, seg_of: &[u32], sid: u32, local: &mut [u32]) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
    let topo = &est.topology;
    let found: Vec<(u32, u32, f64)> = (0..mesh.positions.len())
        .into_par_iter()
        .with_min_len(4096)
        .filter_map(|v| {
            let mut slot = UNSET;
            let mut a = 0.0;
            for &t in topo.triangles_of(v) {
                let t = t as usize;
                if seg_of[t] != sid {
                    continue;
                }
                let c = mesh.triangles[t].iter().position(|&w| w as usize == v).unwrap_or(0);
                if slot == UNSET {
                    slot = est.corner_slots[t][c];
                }
                a += topo.areas[t] / 3.0;
            }
            (slot != UNSET).then_some((v as u32, slot, a))
        })
        .collect();
    let verts: Vec<u32> = found.iter().map(|x| x.0).collect();
    for (i, &v) in verts.iter().enumerate() {
        local[v as usize] = i as u32;
    }
    (verts, found.iter().map(|x| x.1).collect(), found.iter().map(|x| x.2).collect())
}

/// `f(i, item, out)` over `items` in order, its outputs concatenated in that order
/// (in parallel chunks when `par`).
fn ordered_flat_map<T: Sync, R: Send>(items: &[T], par: bool, f: impl Fn(usize, &T, &mut Vec<R>) + Sync + Send) -> Vec<R> {
    ordered_range_flat_map(items.len(), par, |i, out| f(i, &items[i], out))
}

/// `f(i, out)` for `i` in `0..n`, its outputs concatenated in that order (in
/// parallel chunks when `par`).
fn ordered_range_flat_map<R: Send>(n: usize, par: bool, f: impl Fn(usize, &mut Vec<R>) + Sync + Send) -> Vec<R> {
    const CHUNK: usize = 16384;
    if par && n > 2 * CHUNK {
        let parts: Vec<Vec<R>> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut out = Vec::new();
                for i in c * CHUNK..n.min((c + 1) * CHUNK) {
                    f(i, &mut out);
                }
                out
            })
            .collect();
        let mut all = Vec::with_capacity(parts.iter().map(Vec::len).sum());
        for p in parts {
            all.extend(p);
        }
        all
    } else {
        let mut out = Vec::new();
        for i in 0..n {
            f(i, &mut out);
        }
        out
    }
}

/// `f(i, item)` over `items`, in order (in parallel when `par`).
fn ordered_map<T: Sync, R: Send>(items: &[T], par: bool, f: impl Fn(usize, &T) -> R + Sync + Send) -> Vec<R> {
    if par && items.len() > 16384 {
        let mut v = Vec::with_capacity(items.len());
        items.par_iter().with_min_len(4096).enumerate().map(|(i, x)| f(i, x)).collect_into_vec(&mut v);
        v
    } else {
        items.iter().enumerate().map(|(i, x)| f(i, x)).collect()
    }
}

/// Builds segment `sid` from its sorted triangles. `moments`: those of its corner
/// normals if already summed over `tris` in order; `par`: a large segment, whose
/// per-vertex and per-triangle work runs in parallel (every sum still adds its
/// terms in the same order, so the result is the same either way).
#[allow(clippy::too_many_arguments)]
fn build_segment(
    mesh: &Mesh,
    est: &Estimates,
    seg_of: &[u32],
    sid: u32,
    tris: Vec<u32>,
    planar: bool,
    moments: Option<Moments>,
    par: bool,
    local: &mut [u32],
) -> Segment {
    let by_incidence =
        par && tris.len().saturating_mul(8) >= mesh.triangles.len() && !tris.par_iter().with_min_len(4096).any(|&t| est.topology.degenerate[t as usize]);
    let (verts, slots, vareas) = if by_incidence { segment_vertices_par(mesh, est, seg_of, sid, local) } else { segment_vertices(mesh, est, &tris, local) };
    let seg = build_segment_with(mesh, est, seg_of, sid, tris, planar, local, verts, slots, vareas, moments, par);
    clear_local(local, &seg.vertices);
    seg
}

#[allow(clippy::too_many_arguments)]
fn build_segment_with(
    mesh: &Mesh,
    est: &Estimates,
    seg_of: &[u32],
    sid: u32,
    tris: Vec<u32>,
    planar: bool,
    local: &[u32],
    verts: Vec<u32>,
    slots: Vec<u32>,
    vareas: Vec<f64>,
    moments: Option<Moments>,
    par: bool,
) -> Segment {
    let topo = &est.topology;
    let wsum: f64 = vareas.iter().sum();
    let weight = |i: usize| if wsum > 0.0 { vareas[i] } else { 1.0 };
    // the frame (serial sums) and the boundary figures (parallel passes) at once
    let frame_part = || {
        let area: f64 = tris.iter().map(|&t| topo.areas[t as usize]).sum();
        let ws: f64 = (0..verts.len()).map(weight).sum::<f64>().max(1e-300);
        // centroid and normal moments
        let mut centroid = [0.0; 3];
        let mut nsum = [0.0; 3];
        let mut wn = 0.0;
        for (i, &v) in verts.iter().enumerate() {
            let w = weight(i);
            centroid = add(centroid, scale(mesh.positions[v as usize], w));
            if est.singular[slots[i] as usize] {
                continue;
            }
            let n = est.normals[slots[i] as usize];
            nsum = add(nsum, scale(n, w));
            wn += w;
        }
        centroid = scale(centroid, 1.0 / ws);
        let nmean = if wn > 0.0 { scale(nsum, 1.0 / wn) } else { tris.first().map_or([0.0, 0.0, 1.0], |&t| topo.face_normals[t as usize]) };
        // frame
        let (kind, frame, dev) = if planar {
            let mut cov = [[0.0; 3]; 3];
            for (i, &v) in verts.iter().enumerate() {
                outer_add(&mut cov, sub(mesh.positions[v as usize], centroid), weight(i));
            }
            let mat = nalgebra::Matrix3::from_fn(|i, j| cov[i][j]);
            let eig = mat.symmetric_eigen();
            let mut idx = [0usize, 1, 2];
            idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
            let col = |k: usize| {
                let c = eig.eigenvectors.column(idx[k]);
                [c[0], c[1], c[2]]
            };
            let mut ez = unit(col(2)).unwrap_or_else(|| unit(nmean).unwrap_or([0.0, 0.0, 1.0]));
            if dot(ez, nmean) < 0.0 {
                ez = scale(ez, -1.0);
            }
            // a degenerate (collinear) point set: fall back on the mean normal
            if eig.eigenvalues[idx[1]] <= 1e-24 * eig.eigenvalues[idx[0]].max(1e-300) {
                ez = unit(nmean).unwrap_or(ez);
            }
            let ex0 = col(0);
            let ex = unit(sub(ex0, scale(ez, dot(ex0, ez)))).unwrap_or_else(|| any_orthogonal(ez));
            let ex = canonical_sign(ex);
            let ey = cross(ez, ex);
            let offset = dot(ez, centroid);
            let mut dev: f64 = 0.0;
            for &v in &verts {
                dev = dev.max((dot(ez, mesh.positions[v as usize]) - offset).abs());
            }
            (SegmentKind::Planar { normal: ez, offset }, Frame { origin: centroid, axes: [ex, ey, ez] }, dev)
        } else {
            let ez = moments.unwrap_or_else(|| Moments::of(est, &topo.areas, &tris)).axis();
            // covariance of the normals, projected ⟂ ez
            let mut cov = [[0.0; 3]; 3];
            let mut rsum: Option<[f64; 3]> = None;
            for (i, &s) in slots.iter().enumerate() {
                let s = s as usize;
                if est.singular[s] {
                    continue;
                }
                let dn = sub(est.normals[s], nmean);
                let dp = sub(dn, scale(ez, dot(dn, ez)));
                outer_add(&mut cov, dp, weight(i));
                if let Some(r) = est.rulings[s] {
                    let w = weight(i);
                    rsum = Some(match rsum {
                        Some(q) => add(q, scale(r, w * dot(r, q).signum())),
                        None => scale(r, w),
                    });
                }
            }
            let (ymaj, ev) = principal(cov);
            let yproj = sub(ymaj, scale(ez, dot(ymaj, ez)));
            let ey = if ev[0] > 1e-18 * ws { unit(yproj) } else { None };
            let ey = match ey {
                Some(y) => canonical_sign(y),
                None => {
                    let ex = rsum.and_then(|r| unit(sub(r, scale(ez, dot(r, ez))))).unwrap_or_else(|| any_orthogonal(ez));
                    cross(ez, canonical_sign(ex))
                }
            };
            let ex = cross(ey, ez);
            (SegmentKind::Curved, Frame { origin: centroid, axes: [ex, ey, ez] }, 0.0)
        };
        (area, wn, nmean, kind, frame, dev)
    };
    let boundary_part = || {
        // boundary vertices of the segment
        let boundary_edges: Vec<(u32, u32)> = ordered_flat_map(&tris, par, |_, &t, out| {
            let t = t as usize;
            let tri = mesh.triangles[t];
            for k in 0..3 {
                let u = topo.adjacent[t][k];
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if a != b && (u == NO_TRIANGLE || seg_of[u as usize] != sid) {
                    out.push(if topo.flipped[t] { (b, a) } else { (a, b) });
                }
            }
        });
        let mut on_seg_boundary = vec![false; verts.len()];
        for &(a, b) in &boundary_edges {
            for v in [a, b] {
                on_seg_boundary[local[v as usize] as usize] = true;
            }
        }
        let mut interior = 0;
        let mut defect_sum = 0.0;
        let mut defect_max: f64 = 0.0;
        // a vertex is interior when all its triangles are in the segment
        let interior_defects: Vec<Option<f64>> = ordered_map(&verts, par, |i, &v| {
            let inside = !on_seg_boundary[i] && !est.on_boundary[v as usize] && topo.triangles_of(v as usize).iter().all(|&t| seg_of[t as usize] == sid);
            inside.then(|| est.angle_defect[v as usize].abs())
        });
        for dft in interior_defects.into_iter().flatten() {
            interior += 1;
            defect_sum += dft;
            defect_max = defect_max.max(dft);
        }
        let fit_curvature: f64 = if par {
            let terms: Vec<f64> = ordered_map(&slots, par, |i, &s| est.fit_gaussian_curvature[s as usize].abs() * vareas[i]);
            terms.into_iter().sum()
        } else {
            slots.iter().zip(&vareas).map(|(&s, &a)| est.fit_gaussian_curvature[s as usize].abs() * a).sum()
        };
        (boundary_edges, interior, defect_sum, defect_max, fit_curvature)
    };
    let ((area, wn, nmean, kind, frame, dev), (boundary_edges, interior, defect_sum, defect_max, fit_curvature)) =
        if par { rayon::join(frame_part, boundary_part) } else { (frame_part(), boundary_part()) };
    let mut stats = SegmentStats {
        area,
        interior_vertices: interior,
        integrated_abs_defect: defect_sum,
        max_abs_defect: defect_max,
        integrated_abs_fit_curvature: fit_curvature,
        ..Default::default()
    };

    stats.plane_max_deviation = dev;
    // normal angles, spread, t range and monotonicity
    let ez = frame.axes[2];
    let (mut amax, mut a2, mut s2): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let nm = unit(nmean).unwrap_or(ez);
    let mut trange: Option<(f64, f64)> = None;
    let mut tval = vec![f64::NAN; verts.len()];
    // (angle to e_z, angle to the mean normal, t) of each vertex with a normal
    let angles: Vec<Option<(f64, f64, Option<f64>)>> = ordered_map(&slots, par, |_, &s| {
        if est.singular[s as usize] {
            return None;
        }
        let n = est.normals[s as usize];
        Some((angle_between(n, ez), angle_between(n, nm), if planar { None } else { frame.slope(n) }))
    });
    for (i, x) in angles.into_iter().enumerate() {
        let Some((a, b, t)) = x else { continue };
        amax = amax.max(a);
        a2 += weight(i) * a * a;
        s2 += weight(i) * b * b;
        if let Some(t) = t {
            tval[i] = t;
            trange = Some(match trange {
                Some((lo, hi)) => (lo.min(t), hi.max(t)),
                None => (t, t),
            });
        }
    }
    stats.max_normal_angle_deg = amax.to_degrees();
    stats.rms_normal_angle_deg = (a2 / wn.max(1e-300)).sqrt().to_degrees();
    stats.normal_spread_deg = (s2 / wn.max(1e-300)).sqrt().to_degrees();
    if !planar {
        let (mut pos, mut neg) = (0.0, 0.0);
        // (area × |∂t/∂y|, ∂t/∂y > 0) of each triangle where t has a gradient
        let gradients: Vec<(f64, bool)> = ordered_flat_map(&tris, par, |_, &t, out| {
            let tri = mesh.triangles[t as usize];
            let [i0, i1, i2] = tri.map(|v| local[v as usize] as usize);
            let q = tri.map(|v| frame.to_local(mesh.positions[v as usize]));
            let tv = [tval[i0], tval[i1], tval[i2]];
            if tv.iter().any(|x| !x.is_finite()) {
                return;
            }
            // linear gradient of t over the triangle's projection to the local xy-plane
            let (x1, y1, x2, y2) = (q[1][0] - q[0][0], q[1][1] - q[0][1], q[2][0] - q[0][0], q[2][1] - q[0][1]);
            let det = x1 * y2 - x2 * y1;
            if det.abs() <= 1e-300 {
                return;
            }
            let (d1, d2) = (tv[1] - tv[0], tv[2] - tv[0]);
            let gy = (x1 * d2 - x2 * d1) / det;
            out.push((topo.areas[t as usize] * gy.abs(), gy > 0.0));
        });
        for (w, up) in gradients {
            if up {
                pos += w;
            } else {
                neg += w;
            }
        }
        stats.t_reversal_fraction = if pos + neg > 0.0 { pos.min(neg) / (pos + neg) } else { 0.0 };
    }
    let boundary_loops = chain_directed(&boundary_edges);
    Segment {
        kind,
        frame,
        vertices: verts,
        vertex_slots: slots,
        vertex_areas: vareas,
        triangles: tris,
        boundary_loops,
        t_range: trange,
        neighbours: Vec::new(),
        stats,
    }
}

/// Links directed edges into loops (open chains where the boundary is not a 1-manifold).
fn chain_directed(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut out: FastMap<u32, Vec<usize>> = FastMap::default();
    let mut indeg: FastMap<u32, usize> = FastMap::default();
    for (i, &(a, b)) in edges.iter().enumerate() {
        out.entry(a).or_default().push(i);
        *indeg.entry(b).or_insert(0) += 1;
    }
    let mut used = vec![false; edges.len()];
    let mut loops = Vec::new();
    // open chains start where a vertex has more outgoing than incoming edges
    let mut starts: Vec<usize> = (0..edges.len())
        .filter(|&i| {
            let a = edges[i].0;
            out.get(&a).map_or(0, |v| v.len()) > indeg.get(&a).copied().unwrap_or(0)
        })
        .collect();
    starts.extend(0..edges.len());
    for i in starts {
        if used[i] {
            continue;
        }
        used[i] = true;
        let start = edges[i].0;
        let mut chain = vec![start];
        let mut cur = edges[i].1;
        while cur != start {
            chain.push(cur);
            let next = out.get(&cur).and_then(|es| es.iter().copied().find(|&e| !used[e]));
            match next {
                Some(e) => {
                    used[e] = true;
                    cur = edges[e].1;
                }
                None => break,
            }
        }
        loops.push(chain);
    }
    loops
}

/// Options of [`point_data`].
#[derive(Clone, Copy, Debug)]
pub struct PointDataOptions {
    /// weight of the point-to-generator residual relative to the plane residual
    /// (default 0.01: the generator residual follows the normal error fully, so it
    /// must weigh much less than the plane residual)
    pub generator_weight: f64,
    /// weight points by their vertex area within the segment (mean weight 1), else all 1
    pub area_weights: bool,
}

impl Default for PointDataOptions {
    fn default() -> Self {
        Self { generator_weight: 0.01, area_weights: true }
    }
}

/// The fit's point data (eq. 12) of a curved segment, in the segment's frame: `p`
/// the local position, `t = −n_y/n_z` from the estimated normal, `w_plane` the
/// vertex's area share within the segment (mean 1) and `w_generator` that times
/// [`PointDataOptions::generator_weight`].
///
/// # Errors
/// [`Error::Geometry`] for a planar segment (a plane has no type-(3) form) or a
/// segment with no usable vertex; [`Error::DimensionMismatch`] if the segment or
/// estimates belong to another mesh.
pub fn point_data(mesh: &Mesh, est: &Estimates, seg: &Segment, opts: &PointDataOptions) -> Result<Vec<PointDatum>> {
    if seg.is_planar() {
        return Err(Error::Geometry("a planar segment has no type (3) form".into()));
    }
    if est.vertex_count != mesh.positions.len() {
        return Err(Error::DimensionMismatch { what: "estimates (vertices)", expected: mesh.positions.len(), got: est.vertex_count });
    }
    if seg.vertex_slots.len() != seg.vertices.len() {
        return Err(Error::DimensionMismatch { what: "segment vertex slots", expected: seg.vertices.len(), got: seg.vertex_slots.len() });
    }
    if seg.vertex_areas.len() != seg.vertices.len() {
        return Err(Error::DimensionMismatch { what: "segment vertex areas", expected: seg.vertices.len(), got: seg.vertex_areas.len() });
    }
    let vareas = &seg.vertex_areas;
    let total: f64 = vareas.iter().sum();
    let mean = total / seg.vertices.len().max(1) as f64;
    let mut out = Vec::with_capacity(seg.vertices.len());
    for (i, (&v, &s)) in seg.vertices.iter().zip(&seg.vertex_slots).enumerate() {
        let (Some(p), Some(n)) = (mesh.positions.get(v as usize), est.normals.get(s as usize)) else {
            return Err(Error::DimensionMismatch { what: "segment vertices", expected: mesh.positions.len(), got: v as usize + 1 });
        };
        let nl = seg.frame.normal_to_local(*n);
        if !(nl[2] > 1e-6) || est.singular.get(s as usize).copied().unwrap_or(true) {
            continue;
        }
        let w = if opts.area_weights && mean > 0.0 { vareas[i] / mean } else { 1.0 };
        if !(w > 0.0) {
            continue;
        }
        out.push(PointDatum { p: seg.frame.to_local(*p), t: -nl[1] / nl[2], w_plane: w, w_generator: w * opts.generator_weight });
    }
    if out.is_empty() {
        return Err(Error::Geometry("segment has no vertex with a usable normal".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::{estimate, EstimateOptions};

    fn strip(nx: usize, ny: usize, f: impl Fn(f64, f64) -> [f64; 3]) -> Mesh {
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

    #[test]
    fn segment_frame_roundtrip() {
        let ex = unit([1.0, 1.0, 0.0]).unwrap();
        let ez = [0.0, 0.0, 1.0];
        let f = Frame { origin: [1.0, 2.0, 3.0], axes: [ex, cross(ez, ex), ez] };
        assert!(f.orthonormality_error() < 1e-15);
        let p = [0.3, -2.0, 7.0];
        let q = f.to_world(f.to_local(p));
        assert!(norm(sub(p, q)) < 1e-14);
        assert!((f.slope([0.0, 0.0, 1.0]).unwrap()).abs() < 1e-15);
        assert!(f.slope(ex).is_none());
    }

    #[test]
    fn segment_plane_is_one_planar_face() {
        let m = strip(8, 8, |u, v| [u, v, 0.1 * u]);
        let e = estimate(&m, &EstimateOptions::default()).unwrap();
        let s = segment(&m, &e, &SegmentOptions::default()).unwrap();
        assert_eq!(s.segments.len(), 1);
        assert!(s.segments[0].is_planar());
        assert_eq!(s.segments[0].boundary_loops.len(), 1);
        assert_eq!(s.segments[0].boundary_loops[0].len(), 32);
        assert!(point_data(&m, &e, &s.segments[0], &PointDataOptions::default()).is_err());
    }

    #[test]
    fn segment_cylinder_strip_is_curved_with_monotone_t() {
        let m = strip(20, 6, |u, v| {
            let a = u * 1.5;
            [4.0 * v, a.sin(), -a.cos()]
        });
        let e = estimate(&m, &EstimateOptions::default()).unwrap();
        let s = segment(&m, &e, &SegmentOptions::default()).unwrap();
        assert_eq!(s.segments.len(), 1, "{:?}", s.summary);
        let seg = &s.segments[0];
        assert!(!seg.is_planar());
        assert!(seg.stats.t_reversal_fraction < 1e-9);
        assert!(seg.frame.orthonormality_error() < 1e-12);
        let pd = point_data(&m, &e, seg, &PointDataOptions::default()).unwrap();
        assert_eq!(pd.len(), m.positions.len());
        let mean: f64 = pd.iter().map(|p| p.w_plane).sum::<f64>() / pd.len() as f64;
        assert!((mean - 1.0).abs() < 1e-12);
    }

    #[test]
    fn segment_rejects_foreign_estimates() {
        let m = strip(4, 4, |u, v| [u, v, 0.0]);
        let m2 = strip(5, 4, |u, v| [u, v, 0.0]);
        let e = estimate(&m2, &EstimateOptions::default()).unwrap();
        assert!(matches!(segment(&m, &e, &SegmentOptions::default()), Err(Error::DimensionMismatch { .. })));
        assert!(matches!(segment(&Mesh::default(), &e, &SegmentOptions::default()), Err(Error::Geometry(_))));
    }

    #[test]
    fn segment_chains() {
        let c = chain_edges(&[(1, 2), (3, 2), (3, 4)]);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].len(), 4);
        let l = chain_directed(&[(1, 2), (2, 3), (3, 1)]);
        assert_eq!(l, vec![vec![1, 2, 3]]);
    }
}
