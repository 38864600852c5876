//! Stage: the model build, the writer's geometric pipeline. Takes the
//! [`StepFace`]s (with the input's exact edges and each face's solid) and returns
//! the [`Model`]: each face's surface and boundary segments ([`PendingFace`]s, from
//! the face stages), the edge passes over all faces (exact input curves, conformed
//! circles and lines, shared side curves), then the shared-edge topology and the
//! truck shell.
use super::analytic::{circular_face, validate_circular};
use super::conform::{conform_edges, share_ruled_side_curves};
use super::entities::FaceSurface;
use super::exact_edges::{use_exact_edges, EXACT_EDGE_END_REL};
use super::geom::{norm, sub, PointSet};
use super::planar::planar_face;
use super::ruled::{prepare_trim, rational_face, ruled_segments, ruled_surface, validate_patch, validate_weights};
use super::segments::Segment;
use super::topology::{truck_shell, Builder, Model};
use super::StepFace;
use crate::error::Result;
use crate::io::step_in::CadEdge;
use crate::patch::RuledPatch;

fn model_scale(faces: &[StepFace]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |p: &[f64; 3]| {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    for f in faces {
        match f {
            StepFace::Ruled { patch, .. } | StepFace::RuledTrimmed { patch, .. } => patch.poles_a.iter().chain(&patch.poles_b).for_each(&mut add),
            StepFace::RationalRuled { poles_a, poles_b, .. } => poles_a.iter().chain(poles_b).for_each(&mut add),
            StepFace::Planar { outline, .. } | StepFace::TolerantPlanar { outline, .. } => outline.iter().for_each(&mut add),
            StepFace::Circular { loops, .. } => loops.iter().flatten().for_each(&mut add),
        }
    }
    let d = norm(sub(hi, lo));
    if d.is_finite() && d > 0.0 {
        d
    } else {
        1.0
    }
}

/// One face's surface and boundary segments, before the edges are made.
pub(super) struct PendingFace {
    pub(super) name: String,
    pub(super) surface: FaceSurface,
    pub(super) outer: Vec<Segment>,
    pub(super) holes: Vec<Vec<Segment>>,
    /// the face's loops sample exact CAD edges (their edges are made to conform to
    /// their neighbours', [`conform_edges`])
    pub(super) exact: bool,
}

#[cfg(test)]
pub(super) fn build_model(faces: &[StepFace]) -> Result<Model> {
    build_model_with(faces, &[], &[])
}

/// The model of `faces`: each face's surface and boundary segments
/// ([`pending_face`]), the edge passes over all of them in order (the input's exact
/// curves, conformed arcs and lines, shared side curves), then the shared-edge
/// topology ([`Builder`]) and the truck shell ([`truck_shell`]).
pub(super) fn build_model_with(faces: &[StepFace], exact_edges: &[CadEdge], solids: &[usize]) -> Result<Model> {
    let scale = model_scale(faces);
    let mut b = Builder::new(1e-9 * scale);
    b.solids = solids.to_vec();
    let (edge_ends, breaks) = break_points(faces, exact_edges, scale, b.tol);
    let mut pending = faces.iter().map(|f| pending_face(f, scale, b.tol, &edge_ends, &breaks)).collect::<Result<Vec<PendingFace>>>()?;
    use_exact_edges(&mut pending, exact_edges, scale);
    conform_edges(&mut pending, b.tol);
    share_ruled_side_curves(&mut pending, b.tol, scale);
    for (i, f) in pending.into_iter().enumerate() {
        b.add_face_with_holes(&f.name, f.surface, f.outer, f.holes)?;
        debug_assert_eq!(b.faces.len(), i + 1);
    }
    let Builder { tol, points, edges, faces: face_recs, .. } = b;
    let shell = truck_shell(&points, &edges, &face_recs)?;
    Ok(Model { tol, edges, probes: b.probes.get(), shell })
}

/// The points where curves through samples are broken: `(edge_ends, breaks)`, the
/// input's exact edges' ends (within [`EXACT_EDGE_END_REL`] of the model's size
/// `scale`), and those with the ends of the circular faces' edges (within the
/// vertex tolerance `tol`).
fn break_points(faces: &[StepFace], exact_edges: &[CadEdge], scale: f64, tol: f64) -> (PointSet, PointSet) {
    // the ends of the input's exact edges: curves through samples are broken there,
    // so that each such edge is a run of its own ([`use_exact_edges`])
    let mut edge_ends = PointSet::new(EXACT_EDGE_END_REL * scale);
    for e in exact_edges {
        if let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) {
            edge_ends.insert(a);
            edge_ends.insert(z);
        }
    }
    // the ends of the circular faces' edges: a planar face's smooth run is split there
    // (see `smooth_runs_as_splines`)
    let mut breaks = PointSet::new(tol);
    for e in exact_edges {
        if let (Some(&a), Some(&z)) = (e.points.first(), e.points.last()) {
            breaks.insert(a);
            breaks.insert(z);
        }
    }
    for f in faces {
        if let StepFace::Circular { surface, loops, loops_uv, name, .. } = f {
            if validate_circular(surface, loops, loops_uv, name, scale).is_ok() {
                if let Ok((segs, holes)) = circular_face(surface, loops, loops_uv, name, tol, &edge_ends) {
                    for s in segs.iter().chain(holes.iter().flatten()) {
                        breaks.insert(s.front);
                        breaks.insert(s.back);
                    }
                }
            }
        }
    }
    (edge_ends, breaks)
}

/// One face's surface and boundary segments from its face stage ([`super::ruled`],
/// [`super::planar`], [`super::analytic`]), validated; `tol` the vertex tolerance,
/// `edge_ends` and `breaks` from [`break_points`].
fn pending_face(f: &StepFace, scale: f64, tol: f64, edge_ends: &PointSet, breaks: &PointSet) -> Result<PendingFace> {
    let push = |name: &str, surface: FaceSurface, outer: Vec<Segment>, holes: Vec<Vec<Segment>>, exact: bool| {
        Ok(PendingFace { name: name.to_string(), surface, outer, holes, exact })
    };
    match f {
        StepFace::Ruled { patch, name } => {
            validate_patch(patch, name)?;
            let k = patch.degree;
            let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
            let rect = [[0.0, lo], [1.0, lo], [1.0, hi], [0.0, hi]];
            let segs = ruled_segments(patch, &rect)?;
            push(name, FaceSurface::Truck(ruled_surface(patch)), segs, Vec::new(), false)
        }
        StepFace::RuledTrimmed { patch, boundary_st, name } => {
            validate_patch(patch, name)?;
            let st = prepare_trim(patch, boundary_st, name)?;
            let segs = ruled_segments(patch, &st)?;
            push(name, FaceSurface::Truck(ruled_surface(patch)), segs, Vec::new(), false)
        }
        StepFace::RationalRuled { degree, knots, weights, poles_a, poles_b, name } => {
            let patch = RuledPatch { degree: *degree, knots: knots.clone(), poles_a: poles_a.clone(), poles_b: poles_b.clone() };
            validate_patch(&patch, name)?;
            validate_weights(weights, patch.poles_a.len(), name)?;
            let (surface, segs) = rational_face(&patch, weights);
            push(name, FaceSurface::Truck(surface), segs, Vec::new(), false)
        }
        StepFace::Planar { outline, holes, arcs, name } => {
            let (surface, segs, hole_segs) = planar_face(outline, holes, *arcs, None, name, scale, breaks)?;
            push(name, FaceSurface::Truck(surface), segs, hole_segs, *arcs)
        }
        StepFace::TolerantPlanar { origin, normal, outline, holes, max_offset, name } => {
            let plane = Some((*origin, *normal, *max_offset));
            let (surface, segs, hole_segs) = planar_face(outline, holes, true, plane, name, scale, breaks)?;
            push(name, FaceSurface::Truck(surface), segs, hole_segs, true)
        }
        StepFace::Circular { surface, same_sense, loops, loops_uv, name } => {
            validate_circular(surface, loops, loops_uv, name, scale)?;
            let (segs, hole_segs) = circular_face(surface, loops, loops_uv, name, tol, edge_ends)?;
            let surface = FaceSurface::Circular { surface: *surface, same_sense: *same_sense };
            push(name, surface, segs, hole_segs, true)
        }
    }
}
