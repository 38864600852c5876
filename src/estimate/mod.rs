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
//!
//! # Stages
//!
//! The estimates run as stages, each in its own file and each a function of plain
//! data: [`weld`] (`welding.rs`, optional, before), the [`Topology`] (`topology.rs`),
//! the slots and their rings (`slots.rs`), pass 1's local jets (`passes.rs` over
//! `jets.rs`, with the scratch pools of `scratch.rs`), settling the creases
//! (`creases.rs`), pass 2's rulings (`passes.rs`), the angle defects and summary
//! figures (`curvature.rs`), and optionally [`use_exact_normals`]
//! (`exact_normals.rs`). The vector helpers are [`crate::geom`]'s; `eigen2.rs` has the symmetric 2×2 eigen decomposition.
mod creases;
mod curvature;
mod eigen2;
mod exact_normals;
mod jets;
mod passes;
mod scratch;
mod slots;
#[cfg(test)]
mod tests;
mod topology;
mod welding;

pub(crate) use crate::geom::{add, angle_between, any_orthogonal, cross, dot, norm, scale, sub, unit};
pub use creases::{FADING_CREASE_NOISE_REL, HULL_LIKE_OFF_CREASE_SHARE};
pub use exact_normals::use_exact_normals;
pub use topology::{EdgeKind, Topology, FADING_CREASE_DEFECT, FADING_CREASE_TURN_DEG, NO_TRIANGLE};
pub(crate) use welding::FastMap;
pub use welding::{weld, weld_or_borrow, WeldStats, WELD_REL_TOL};

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use creases::{settle_creases, Settled};
use curvature::{angle_defects, edge_kind_counts, edge_length_sum, fit_gaussian_curvature, mark_degenerate, vertex_angle_sums};
use passes::{run_pass1, run_pass2, Ctx};
use rayon::prelude::*;
use slots::Slots;
use topology::map_range;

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
    /// Frees the figures that [`crate::segment::segment`] and the fit do not read,
    /// leaving them empty: [`Estimates::ruling_signal`], [`Estimates::major_directions`],
    /// [`Estimates::normal_sigma`], [`Estimates::radius`], [`Estimates::vertex_area`] and
    /// [`Estimates::gaussian_curvature`] (72 bytes a slot), and the topology's face
    /// normals (24 bytes a triangle; [`Topology::face_normal`] computes them again):
    /// 120 MB at 10⁶ vertices. The pipeline calls it; keep the estimates whole to
    /// inspect them.
    pub fn shed_diagnostics(&mut self) {
        self.topology.face_normals = Vec::new();
        for v in [&mut self.ruling_signal, &mut self.normal_sigma, &mut self.radius, &mut self.vertex_area, &mut self.gaussian_curvature] {
            *v = Vec::new();
        }
        self.major_directions = Vec::new();
    }

    /// Unit normal of triangle `t` from its corners' estimated normals, singular
    /// corners skipped (the face normal where nothing is left).
    pub fn triangle_normal(&self, mesh: &Mesh, t: usize) -> [f64; 3] {
        let mut sum = [0.0; 3];
        for &s in &self.corner_slots[t] {
            if !self.singular[s as usize] {
                sum = add(sum, self.normals[s as usize]);
            }
        }
        unit(sum).unwrap_or_else(|| self.topology.face_normal(mesh, t))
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

pub(super) fn median(mut v: Vec<f64>) -> f64 {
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
    let topo = Topology::build(mesh, sharp_cos, parallel);
    let slots = Slots::build(mesh, &topo, parallel);
    let p1 = run_pass1(mesh, &topo, &slots, opts, parallel);
    let Settled { topo, slots, mut p1, sigma } = settle_creases(mesh, opts, sharp_cos, parallel, (topo, slots, p1));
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
    let pass2 = || run_pass2(&ctx, &p1, &normals, &normal_sigma, nv, parallel);
    let median_sigma = || median(normal_sigma[..nv].to_vec());
    let (p2, median_normal_sigma) = if parallel { rayon::join(pass2, median_sigma) } else { (pass2(), median_sigma()) };

    // angle defects and vertex areas
    let mut summary = EstimateSummary::default();
    let (angle_sum, vertex_area, mut on_boundary) = vertex_angle_sums(mesh, &topo, parallel);
    let counts = edge_kind_counts(&topo, parallel);
    let edge_count = counts[0];
    summary.sharp_edges = counts[1];
    summary.boundary_edges = counts[2];
    summary.non_manifold_edges = counts[3];
    let edge_len_sum = edge_length_sum(mesh, &topo, parallel);
    summary.degenerate_triangles = mark_degenerate(mesh, &topo, &mut on_boundary);
    let (angle_defect, gaussian_curvature) = angle_defects(&topo, &slot_vertex, (&angle_sum, &vertex_area, &on_boundary), &mut summary);
    summary.noise_level = if opts.noise_free { 0.0 } else { sigma };
    summary.median_normal_sigma = median_normal_sigma;
    summary.mean_edge_length = if edge_count > 0 { edge_len_sum / edge_count as f64 } else { 0.0 };
    summary.total_area = topo.areas.iter().sum();
    let fit_gaussian_curvature = fit_gaussian_curvature(&p1.kappa, &p1.kappa_sigma, &singular, parallel);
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
