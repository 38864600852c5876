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
//!
//! The stages, one file each (private): `validate` (inputs and tolerances),
//! `records` (per-slot and per-triangle records), `grow` (planar faces, components,
//! curved pieces; its machinery in `grower`), `merge` (fragments, compaction),
//! `build` (the segments; their frames in `frame`), `turn_backs` (peeling),
//! `neighbours` (and the summary); `par` holds the order-keeping parallel helpers,
//! `points` the fit's point data.
//!
//! [`PointDatum`]: crate::fit::PointDatum
mod build;
mod frame;
mod grow;
mod grower;
mod merge;
mod neighbours;
mod par;
mod points;
mod records;
mod turn_backs;
mod validate;

#[cfg(test)]
mod tests;

pub use points::{point_data, PointDataOptions};

use crate::error::Result;
use crate::estimate::{add, cross, dot, norm, scale, sub, Estimates};
use crate::mesh::Mesh;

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
    pub fn to_local(&self, p: impl std::borrow::Borrow<[f64; 3]>) -> [f64; 3] {
        let d = sub(p, self.origin);
        [dot(d, self.axes[0]), dot(d, self.axes[1]), dot(d, self.axes[2])]
    }

    /// Local coordinates → world point, `o + q₀ eₓ + q₁ e_y + q₂ e_z` summed in that order.
    pub fn to_world(&self, q: impl std::borrow::Borrow<[f64; 3]>) -> [f64; 3] {
        let q = q.borrow();
        [0, 1, 2].map(|i| self.origin[i] + self.axes[0][i] * q[0] + self.axes[1][i] * q[1] + self.axes[2][i] * q[2])
    }

    /// World direction (or normal) → local components.
    pub fn normal_to_local(&self, n: impl std::borrow::Borrow<[f64; 3]>) -> [f64; 3] {
        let n = n.borrow();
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

/// Splits the mesh into planar faces and curved pieces with type-(3) frames.
///
/// `est` must come from [`crate::estimate::estimate`] on the same `mesh`. Every
/// non-degenerate triangle lands in exactly one segment (degenerate ones join a
/// segment at one of their vertices). See the [module documentation](self).
///
/// # Errors
/// [`Error::Geometry`] for an empty mesh or bad options, [`Error::NonFinite`] for
/// non-finite positions, [`Error::DimensionMismatch`] if `est` belongs to another mesh.
///
/// [`Error::Geometry`]: crate::error::Error::Geometry
/// [`Error::NonFinite`]: crate::error::Error::NonFinite
/// [`Error::DimensionMismatch`]: crate::error::Error::DimensionMismatch
pub fn segment(mesh: &Mesh, est: &Estimates, opts: &SegmentOptions) -> Result<Segmentation> {
    let p = validate::params(mesh, est, opts)?;
    let (nt, par) = (p.nt, p.par);
    // per-slot flatness and curvature sign
    let (slot_flat, slot_kappa) = records::classify_slots(est, &p);
    let mut d = records::TriData::without_records(est, &slot_flat, par);
    let mut seg_of = par::filled(nt, UNSET);
    let mut made = grow::Made::default();
    // 1. planar faces, then the smooth components of the rest (both serial, and
    //    neither reading the triangles' records, which are built meanwhile)
    let mut faces_and_components = || grow::faces_and_components(mesh, est, opts, &p, &d, &mut seg_of, &mut made);
    // the triangles' records (wanted from the curved growing on; built while the
    // planar faces and smooth components are found)
    let tri_of = |t: usize| records::tri_record(mesh, est, &slot_kappa, t);
    let (found, tri) =
        if par { rayon::join(faces_and_components, || par::per_tri(nt, par, tri_of)) } else { (faces_and_components(), par::per_tri(nt, par, tri_of)) };
    d.tri = tri;
    let d = d;
    // 2. curved pieces
    grow::curved_pieces(mesh, est, &p, &d, &mut seg_of, &mut made.kinds, found);
    // 3. degenerate triangles join a segment at one of their vertices
    grow::degenerate(mesh, &est.topology, &mut seg_of, &mut made.kinds);
    // 4. merge fragments into the neighbour sharing the most smooth edges (curved
    //    first) if the fragment fits it: normals within γ₀ + margin of the union's
    //    axis for a curved neighbour, within twice the planar angle of a planar face's
    //    normal; a fragment that fits nowhere stays
    let merged = merge::merge_fragments(est, opts, &p, &d, &mut seg_of, &made);
    let merged_fragments = merged.merged_fragments;
    // the triangles' records are read no more: freed before the segments are built
    // (64 bytes a triangle and the packed slots: 180 MB at 10⁶ vertices, the run's
    // peak before)
    drop(d);
    drop((slot_flat, slot_kappa));
    // 5. compact: planar faces first, then curved pieces, in creation order
    let merge::Compacted { mut planar_of, tris_of, moments_of } = merge::compact(par, &mut seg_of, &made.kinds, merged);
    // 6. per-segment frames, kinds, loops, statistics
    let mut segments = build::build_all(mesh, est, par, &seg_of, tris_of, &planar_of, moments_of);
    // 7. triangles past a turn of the Gauss image go to the neighbour they belong to
    // (clean data only: under noise single triangles reverse t by the noise)
    // (not with cone fans: their pieces are made whole on purpose)
    let peel = if p.noise <= 0.1 * p.tol && opts.fan_apex.is_none() {
        turn_backs::peel_turn_backs(mesh, est, &segments, &seg_of, &planar_of, p.cos_merge)
    } else {
        None
    };
    if let Some((peeled_of, peeled_planar)) = peel {
        seg_of = peeled_of;
        planar_of = peeled_planar;
        let tris_of = build::triangles_of(&seg_of, planar_of.len());
        let unknown = vec![None; tris_of.len()];
        segments = build::build_all(mesh, est, par, &seg_of, tris_of, &planar_of, unknown);
    }
    // neighbours
    neighbours::link_neighbours(mesh, est, par, &seg_of, &mut segments);
    let summary = neighbours::summary(&segments, merged_fragments, p.tol, p.planar_angle);
    Ok(Segmentation { segments, segment_of_triangle: seg_of, summary })
}
