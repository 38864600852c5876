//! Stage 0, validate: checks the mesh, its estimates and the options, and derives
//! the tolerances and cone angles every later stage reads.
//!
//! Takes the mesh, its [`Estimates`] and the [`SegmentOptions`]; returns the
//! [`Params`] (plain numbers) or the error [`segment`](super::segment) reports.
use super::{SegmentOptions, PARALLEL_TRIANGLES};
use crate::error::{Error, Result};
use crate::estimate::{validate_mesh, Estimates};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The figures derived from the inputs and options: tolerances, angles and cone
/// cosines of the stages.
#[derive(Clone, Copy, Debug)]
pub(super) struct Params {
    /// triangles of the mesh
    pub nt: usize,
    /// per-triangle and per-segment work in parallel (a large mesh)
    pub par: bool,
    /// the mesh's total area
    pub total_area: f64,
    /// the estimated noise level
    pub noise: f64,
    /// the distance tolerance of planar faces
    pub tol: f64,
    /// the tolerance of planar faces judged on the triangles' own planes
    pub facet_tol: f64,
    /// the distance tolerance planar faces grow with
    pub plane_grow_tol: f64,
    /// the normal angle tolerance of planar faces (radians)
    pub planar_angle: f64,
    /// its cosine
    pub cos_planar: f64,
    /// the least curvature that is not flat
    pub kappa_floor: f64,
    /// [`SegmentOptions::curvature_significance`], at least 0
    pub ksig: f64,
    /// the cone regions grow in (γ₀ − margin)
    pub cos_grow: f64,
    /// the cone regions are trimmed to (γ₀ − margin/2)
    pub cos_keep: f64,
    /// the cone fragments merge in (γ₀ + margin)
    pub cos_merge: f64,
    /// the ruling angle
    pub cos_r: f64,
}

/// Checks the inputs and derives the [`Params`].
pub(super) fn params(mesh: &Mesh, est: &Estimates, opts: &SegmentOptions) -> Result<Params> {
    check(mesh, est, opts)?;
    let nv = mesh.positions.len();
    let nt = mesh.triangles.len();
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
    let par = nt > PARALLEL_TRIANGLES;
    let cos_grow = (opts.gamma0_deg - opts.growth_margin_deg).to_radians().cos();
    let cos_keep = (opts.gamma0_deg - 0.5 * opts.growth_margin_deg).to_radians().cos();
    // fragments may stretch a neighbour's cone by the margin (staying below 90°)
    let cos_merge = (opts.gamma0_deg + opts.growth_margin_deg).min(89.0).to_radians().cos();
    let cos_r = opts.ruling_angle_deg.to_radians().cos();
    Ok(Params { nt, par, total_area, noise, tol, facet_tol, plane_grow_tol, planar_angle, cos_planar, kappa_floor, ksig, cos_grow, cos_keep, cos_merge, cos_r })
}

/// The checks of the mesh, the estimates (they must belong to `mesh`) and the options.
fn check(mesh: &Mesh, est: &Estimates, opts: &SegmentOptions) -> Result<()> {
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
    Ok(())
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
