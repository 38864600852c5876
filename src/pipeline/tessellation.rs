//! The fitted pieces as triangles, for surface.glb and surface.obj: each segment's
//! face (plane, fitted developable, exact cylinder or cone, exact ruled CAD face)
//! tessellated to a chord tolerance by [`crate::tessellate`], with the development
//! as texture coordinates.
use super::run::{SegmentResult, SegmentSamples};
use super::segment_fit::FittedSegment;
use crate::develop::{Development, PieceDevelopment};
use crate::dual::dot3;
use crate::mesh::Mesh;
use crate::tessellate::{circular_face, planar_face, ruled_cad_face, ruled_face, FaceMesh, RuledFace};

/// The side a curved segment's normals point to: that of the majority of its
/// samples' normals (up to 1024 of them, evenly spread), against `(u₁, t, −1)`.
fn flipped(f: &FittedSegment, seg: &SegmentSamples) -> bool {
    let n = f.samples_st.len().min(seg.normals.len());
    if n == 0 {
        return false;
    }
    let step = n.div_ceil(1024).max(1);
    let mut hint = usize::MAX;
    let mut s = 0.0;
    for k in (0..n).step_by(step) {
        let t = f.samples_st[k][1];
        let (_, b, span) = f.surface().ders2_fast(t, hint);
        hint = span;
        let nl = [b[0], t, -1.0];
        let nw = [0, 1, 2].map(|i| f.frame.axes[0][i] * nl[0] + f.frame.axes[1][i] * nl[1] + f.frame.axes[2][i] * nl[2]);
        s += dot3(nw, seg.normals[k]).signum();
    }
    s < 0.0
}

/// The region of a curved segment in `(t, x)`: its development's (which fell back to
/// the slab where the trim was not usable), else the trim, else the slab.
fn region_loops(f: &FittedSegment, dev: Option<&Development>) -> Vec<Vec<[f64; 2]>> {
    if let Some(d) = dev {
        return std::iter::once(d.region().outer().to_vec()).chain(d.region().holes().iter().cloned()).collect();
    }
    if !f.trim_tx.is_empty() {
        return f.trim_tx.clone();
    }
    slab_loop(f)
}

fn slab_loop(f: &FittedSegment) -> Vec<Vec<[f64; 2]>> {
    let (t0, t1) = f.surface().space().domain();
    let (a, b) = f.slab;
    vec![vec![[t0, a], [t1, a], [t1, b], [t0, b]]]
}

/// A fitted curved piece's tessellation over its trim (the slab where the trim does
/// not triangulate), before any development: what the piece's two-way check
/// measures against the input.
pub fn fitted_surface_mesh(f: &FittedSegment, chord_tol: f64) -> FaceMesh {
    curved_face(f, None, false, chord_tol)
}

/// A fitted curved piece over its region (the development's, else the trim), or
/// over the patch's slab where that region does not triangulate.
fn curved_face(f: &FittedSegment, dev: Option<&Development>, flip: bool, chord_tol: f64) -> FaceMesh {
    let face = RuledFace { surface: f.surface(), frame: &f.frame, development: dev, flip };
    let m = ruled_face(&face, &region_loops(f, dev), chord_tol);
    if m.triangles.is_empty() {
        ruled_face(&face, &slab_loop(f), chord_tol)
    } else {
        m
    }
}

/// One segment's tessellation (module docs).
pub fn segment_face(seg: &SegmentSamples, result: &SegmentResult, piece: Option<&PieceDevelopment>, chord_tol: f64) -> FaceMesh {
    match result {
        SegmentResult::Planar { outline, holes, normal, .. } => {
            let dev = match piece {
                Some(PieceDevelopment::Planar(d)) => Some(&**d),
                _ => None,
            };
            planar_face(outline, holes, *normal, dev, chord_tol)
        }
        SegmentResult::Curved(f) => {
            let dev = match piece {
                Some(PieceDevelopment::Ruled(d)) => Some(&**d),
                _ => None,
            };
            curved_face(f, dev, flipped(f, seg), chord_tol)
        }
        SegmentResult::Circular(c) => {
            let dev = match piece {
                Some(PieceDevelopment::Circular(d)) => Some(&**d),
                _ => None,
            };
            circular_face(&c.face, dev, chord_tol)
        }
        SegmentResult::RuledCad(c) => {
            let dev = match piece {
                Some(PieceDevelopment::Ruled(d)) => Some(&**d),
                _ => None,
            };
            ruled_cad_face(&c.face, dev, chord_tol)
        }
    }
}

/// The tessellation of all fitted segments, one part `segment i` each, segments
/// tessellated on all threads and appended in order.
pub fn fitted_faces(segments: &[SegmentSamples], results: &[SegmentResult], pieces: &[PieceDevelopment], chord_tol: f64) -> Mesh {
    use rayon::prelude::*;
    let faces: Vec<FaceMesh> =
        segments.par_iter().zip(results.par_iter()).enumerate().map(|(i, (s, r))| segment_face(s, r, pieces.get(i), chord_tol)).collect();
    let nv: usize = faces.iter().map(|f| f.positions.len()).sum();
    let nt: usize = faces.iter().map(|f| f.triangles.len()).sum();
    let mut mesh = Mesh { positions: Vec::with_capacity(nv), triangles: Vec::with_capacity(nt), part_of_triangle: Vec::with_capacity(nt), ..Mesh::default() };
    let (mut normals, mut uvs) = (Vec::with_capacity(nv), Vec::with_capacity(nv));
    for (i, f) in faces.into_iter().enumerate() {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(f.positions);
        normals.extend(f.normals);
        uvs.extend(f.uvs);
        mesh.triangles.extend(f.triangles.iter().map(|t| t.map(|v| v + base)));
        mesh.part_of_triangle.extend(std::iter::repeat_n(i as u32, f.triangles.len()));
        mesh.part_names.push(format!("segment {i}"));
    }
    mesh.normals = Some(normals);
    mesh.uvs = Some(uvs);
    mesh
}
