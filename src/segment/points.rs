//! The fit's input: a curved segment's vertices as [`PointDatum`]s in its frame.
//!
//! Takes the mesh, its estimates and one [`Segment`] of a [`super::Segmentation`];
//! returns the point data (eq. 12), or an error for a segment that has none.
use super::Segment;
use crate::error::{Error, Result};
use crate::estimate::Estimates;
use crate::fit::PointDatum;
use crate::mesh::Mesh;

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
