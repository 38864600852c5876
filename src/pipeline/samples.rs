//! A mesh's segments as the fit takes them: each segment's samples (points, normals,
//! weights, triangles, boundary) and the chains of vertices two segments share.
use super::import::Input;
use super::report::Stopwatch;
use super::run::fit_tolerance;
use super::strips::twisted_face_strips;
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::mesh::Mesh;

/// One segment's samples, handed from segmentation to the fit.
#[derive(Clone, Debug)]
pub struct SegmentSamples {
    /// a name for reports (part / face / segment index)
    pub name: String,
    /// planar (one tangent plane) or curved
    pub planar: bool,
    /// sample points (world)
    pub points: Vec<[f64; 3]>,
    /// unit normals at the samples
    pub normals: Vec<[f64; 3]>,
    /// weights (vertex areas)
    pub weights: Vec<f64>,
    /// triangles over the samples
    pub triangles: Vec<[u32; 3]>,
    /// boundary loops as indices into `points`, outer first
    pub boundary: Vec<Vec<usize>>,
    /// index of each sample in the input mesh
    pub source_vertex: Vec<u32>,
    /// a whole CAD face of a circular cylinder or cone, converted as it is (no fit)
    pub circular: Option<Box<crate::circular::CircularFace>>,
    /// a whole CAD face stored as a ruled developable patch, converted as it is (no fit)
    pub ruled: Option<Box<crate::ruled_face::RuledCadFace>>,
    /// a strip of a twisted ruled CAD face (`strips::twisted_face_strips`): planar within
    /// the tolerance, its outline on the face's own edges and on rulings; written
    /// through those points ([`crate::io::step_out::StepFace::TolerantPlanar`]) so that
    /// it shares its edges with its neighbours. The outline: runs of the face's loop
    /// between the cuts, joined across by straight lines between two samples
    /// (`strips::strip_outlines`); empty where the loop could not be cut so (the strip's
    /// triangles then give it).
    pub strip: Option<Vec<[f64; 3]>>,
    /// the apex of a cone fan (a corner of the data that all the piece's rulings run
    /// through, `facets::cone_fans`): fitted as a cone through it
    /// ([`SegmentFitOptions::apex`](crate::pipeline::segment_fit::SegmentFitOptions::apex))
    pub apex: Option<[f64; 3]>,
}

impl SegmentSamples {
    /// Whether the segment is a CAD face converted as it is (circular or ruled).
    pub fn is_exact(&self) -> bool {
        self.circular.is_some() || self.ruled.is_some()
    }
}

/// Area-weighted vertex normals and vertex areas (a third of each incident triangle).
pub fn vertex_normals_and_areas(mesh: &Mesh) -> (Vec<[f64; 3]>, Vec<f64>) {
    let mut n = vec![[0.0; 3]; mesh.positions.len()];
    let mut a = vec![0.0; mesh.positions.len()];
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let c = cross3(sub3(p[1], p[0]), sub3(p[2], p[0]));
        let area = 0.5 * norm3(c);
        for &i in t {
            for k in 0..3 {
                n[i as usize][k] += c[k];
            }
            a[i as usize] += area / 3.0;
        }
    }
    for v in n.iter_mut() {
        let l = norm3(*v);
        if l > 0.0 {
            *v = v.map(|x| x / l);
        }
    }
    (n, a)
}

/// Boundary loops of a triangle set: edges used by one triangle, chained.
pub fn boundary_loops(triangles: &[[u32; 3]]) -> Vec<Vec<usize>> {
    use std::collections::HashMap;
    let mut count: HashMap<(u32, u32), i32> = HashMap::new();
    for t in triangles {
        for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let key = (e.0.min(e.1), e.0.max(e.1));
            *count.entry(key).or_insert(0) += 1;
        }
    }
    // directed boundary edges keep the triangles' orientation
    let mut next: HashMap<u32, u32> = HashMap::new();
    for t in triangles {
        for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if count.get(&(e.0.min(e.1), e.0.max(e.1))) == Some(&1) {
                next.insert(e.0, e.1);
            }
        }
    }
    let mut loops = Vec::new();
    let mut keys: Vec<u32> = next.keys().copied().collect();
    keys.sort_unstable();
    let mut used = std::collections::HashSet::new();
    for start in keys {
        if used.contains(&start) {
            continue;
        }
        let mut lp = vec![start as usize];
        used.insert(start);
        let mut cur = start;
        while let Some(&nx) = next.get(&cur) {
            if nx == start || used.contains(&nx) {
                break;
            }
            used.insert(nx);
            lp.push(nx as usize);
            cur = nx;
        }
        if lp.len() >= 3 {
            loops.push(lp);
        }
    }
    loops.sort_by_key(|l| std::cmp::Reverse(l.len()));
    loops
}

/// Splits a mesh into one segment per part (object / primitive / CAD face), each
/// classified planar when all its normals agree to `planar_angle`.
pub fn segments_by_part(input: &Input, planar_angle: f64) -> Vec<SegmentSamples> {
    let mesh = &input.mesh;
    let (est_n, areas) = vertex_normals_and_areas(mesh);
    let normals = if input.exact_normals { mesh.normals.clone().unwrap_or(est_n) } else { est_n };
    let nparts = mesh.part_of_triangle.iter().copied().max().map_or(1, |m| m as usize + 1);
    let mut out = Vec::new();
    for part in 0..nparts {
        let tris: Vec<[u32; 3]> = mesh.triangles.iter().zip(&mesh.part_of_triangle).filter(|(_, p)| **p as usize == part).map(|(t, _)| *t).collect();
        if tris.is_empty() {
            continue;
        }
        let mut map = std::collections::HashMap::new();
        let mut src = Vec::new();
        let local: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| {
                t.map(|v| {
                    *map.entry(v).or_insert_with(|| {
                        src.push(v);
                        (src.len() - 1) as u32
                    })
                })
            })
            .collect();
        let points: Vec<[f64; 3]> = src.iter().map(|&v| mesh.positions[v as usize]).collect();
        let nn: Vec<[f64; 3]> = src.iter().map(|&v| normals[v as usize]).collect();
        let w: Vec<f64> = src.iter().map(|&v| areas[v as usize].max(1e-300)).collect();
        let mean = nn.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
        let ml = norm3(mean).max(1e-300);
        let mean = mean.map(|v| v / ml);
        let planar = nn.iter().all(|n| dot3(n, mean) >= planar_angle.cos());
        let boundary = boundary_loops(&local);
        let name = mesh.part_names.get(part).cloned().unwrap_or_else(|| format!("part {part}"));
        out.push(SegmentSamples {
            name,
            planar,
            points,
            normals: nn,
            weights: w,
            triangles: local,
            boundary,
            source_vertex: src,
            circular: None,
            ruled: None,
            strip: None,
            apex: None,
        });
    }
    out
}

/// Segments from the estimator and segmenter ([`crate::estimate`], [`crate::segment`]):
/// vertices are welded (meshes from glTF or STL-like sources split them at seams),
/// normals come from neighbourhood plane fits, or are the exact CAD normals for
/// STEP input, and the mesh is split into planar faces and curved pieces at sharp
/// edges, inflection generators and where normals leave the cone of half-angle γ₀.
/// Returns the segments and the shared chains between them (for the development).
pub fn segments_estimated(input: &Input, notes: &mut Vec<String>) -> Result<(Vec<SegmentSamples>, Vec<SharedChain>)> {
    segments_estimated_timed(input, &crate::segment::SegmentOptions::default(), notes, &mut Stopwatch::new())
}

/// What the estimation and segmentation of `torse fit` worked on: the welded mesh,
/// its estimates and its segmentation (kept so that a region can be segmented again).
pub(super) struct Front<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) est: &'a crate::estimate::Estimates,
    pub(super) seg: crate::segment::Segmentation,
}

pub(crate) fn segments_estimated_timed(
    input: &Input,
    seg_opts: &crate::segment::SegmentOptions,
    notes: &mut Vec<String>,
    sw: &mut Stopwatch,
) -> Result<(Vec<SegmentSamples>, Vec<SharedChain>)> {
    let (mesh, est) = estimated(input, notes, sw)?;
    let tol = fit_tolerance(None, input.mesh.bbox_diagonal()).0;
    let (_, out, chains) = segmented(input, &mesh, &est, seg_opts, tol, notes, sw)?;
    Ok((out, chains))
}

/// The segmentation of an estimated mesh, and its segments' samples.
pub(crate) fn segmented<'a>(
    input: &Input,
    mesh: &'a Mesh,
    est: &'a crate::estimate::Estimates,
    seg_opts: &crate::segment::SegmentOptions,
    tol: f64,
    notes: &mut Vec<String>,
    sw: &mut Stopwatch,
) -> Result<(Front<'a>, Vec<SegmentSamples>, Vec<SharedChain>)> {
    let seg = crate::segment::segment(mesh, est, seg_opts)?;
    sw.lap("segment");
    let front = Front { mesh, est, seg };
    let (out, chains) = samples_of(input, &front, tol, notes);
    sw.lap("samples");
    Ok((front, out, chains))
}

/// The welded mesh (CAD faces stay apart) and its estimates.
pub(crate) fn estimated<'a>(input: &'a Input, notes: &mut Vec<String>, sw: &mut Stopwatch) -> Result<(std::borrow::Cow<'a, Mesh>, crate::estimate::Estimates)> {
    use crate::estimate::{estimate, weld_or_borrow, EstimateOptions, WELD_REL_TOL};
    let diag = input.mesh.bbox_diagonal();
    let mesh = if input.exact_normals {
        // CAD faces stay apart (their edges are where the exact normals jump)
        std::borrow::Cow::Borrowed(&input.mesh)
    } else {
        let (m, st) = weld_or_borrow(&input.mesh, WELD_REL_TOL * diag);
        if st.merged_vertices > 0 || st.degenerate_triangles > 0 || st.duplicate_triangles > 0 {
            notes.push(format!(
                "welded {} vertices, dropped {} degenerate and {} duplicate triangles",
                st.merged_vertices, st.degenerate_triangles, st.duplicate_triangles
            ));
        }
        if m.triangles.is_empty() {
            // every triangle had zero area or repeated another: nothing for the estimator
            return Err(Error::Input {
                path: input.path.clone(),
                reason: format!("all {} triangles have zero area or repeat another triangle", input.mesh.triangles.len()),
            });
        }
        m
    };
    sw.lap("weld");
    // CAD faces carry no noise (see `noise_free`)
    let mut est = estimate(&mesh, &EstimateOptions { noise_free: input.exact_normals, ..EstimateOptions::default() })?;
    if input.exact_normals {
        if let Some(n) = &mesh.normals {
            // curvature signs and rulings from the exact normals too: a neighbourhood
            // fit on a narrow CAD face sees too little across its rulings
            crate::estimate::use_exact_normals(&mesh, &mut est, n);
        }
    }
    est.shed_diagnostics();
    sw.lap("estimate");
    Ok((mesh, est))
}

/// Each segment's samples (points, normals, weights, triangles, boundary loops) and
/// the chains the segments share; `tol` is the fit's tolerance (a CAD face that is
/// twisted is cut into strips that can each meet it).
pub(crate) fn samples_of(input: &Input, front: &Front, tol: f64, notes: &mut Vec<String>) -> (Vec<SegmentSamples>, Vec<SharedChain>) {
    let (mesh, est, seg) = (&front.mesh, &front.est, &front.seg);
    let mut out = Vec::with_capacity(seg.segments.len());
    let mut chains = Vec::new();
    // mesh vertex → index in the current segment; one dense table, cleared after each
    // segment (a hash map per segment costs more than the rest of this loop)
    const NONE: u32 = u32::MAX;
    let mut dense = vec![NONE; mesh.positions.len()];
    for (si, sg) in seg.segments.iter().enumerate() {
        for (i, &v) in sg.vertices.iter().enumerate() {
            if let Some(d) = dense.get_mut(v as usize) {
                *d = i as u32;
            }
        }
        let index = SegmentIndex(&dense);
        // the per-sample arrays are built on all threads (in order) for large segments
        use rayon::prelude::*;
        let par = sg.vertices.len() >= 1 << 15;
        fn ordered<T: Send + Sync, R: Send>(par: bool, items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
            if par {
                items.par_iter().with_min_len(1 << 12).map(f).collect()
            } else {
                items.iter().map(f).collect()
            }
        }
        let points: Vec<[f64; 3]> = ordered(par, &sg.vertices, |&v| mesh.positions[v as usize]);
        // singular vertices (a cone apex) have no tangent plane: they keep their
        // place in the tessellation but carry no weight, with the segment's mean normal
        let singular: Vec<bool> = ordered(par, &sg.vertex_slots, |&s| est.singular.get(s as usize).copied().unwrap_or(false));
        let mean = sg.vertex_slots.iter().zip(&singular).filter(|(_, b)| !**b).fold([0.0; 3], |m, (&s, _)| {
            let n = est.normals[s as usize];
            [m[0] + n[0], m[1] + n[1], m[2] + n[2]]
        });
        let ml = norm3(mean).max(1e-300);
        let mean = mean.map(|v| v / ml);
        let (normals, weights): (Vec<[f64; 3]>, Vec<f64>) = if par {
            sg.vertex_slots
                .par_iter()
                .zip(&singular)
                .zip(&sg.vertex_areas)
                .with_min_len(1 << 12)
                .map(|((&s, &b), &a)| sample_normal_weight(est, mean, s, b, a))
                .unzip()
        } else {
            sg.vertex_slots.iter().zip(&singular).zip(&sg.vertex_areas).map(|((&s, &b), &a)| sample_normal_weight(est, mean, s, b, a)).unzip()
        };
        let triangle_of = |t: &u32| -> Option<[u32; 3]> {
            let tri = mesh.triangles.get(*t as usize)?;
            Some([index.get(&tri[0])?, index.get(&tri[1])?, index.get(&tri[2])?].map(|v| *v))
        };
        let triangles: Vec<[u32; 3]> = if par {
            sg.triangles.par_iter().with_min_len(1 << 12).filter_map(triangle_of).collect()
        } else {
            sg.triangles.iter().filter_map(triangle_of).collect()
        };
        let boundary: Vec<Vec<usize>> = sg
            .boundary_loops
            .iter()
            .map(|l| l.iter().filter_map(|v| index.get(v).map(|i| *i as usize)).collect::<Vec<usize>>())
            .filter(|l| l.len() >= 3)
            .collect();
        let part = sg.triangles.first().and_then(|&t| mesh.part_of_triangle.get(t as usize)).copied().unwrap_or(0);
        let part_name = mesh.part_names.get(part as usize).cloned().unwrap_or_default();
        for &v in &sg.vertices {
            if let Some(d) = dense.get_mut(v as usize) {
                *d = NONE;
            }
        }
        out.push(SegmentSamples {
            name: format!("{} segment {si}", part_name).trim().to_string(),
            planar: sg.is_planar(),
            points,
            normals,
            weights,
            triangles,
            boundary,
            source_vertex: sg.vertices.clone(),
            circular: None,
            ruled: None,
            strip: None,
            apex: None,
        });
        for nb in &sg.neighbours {
            if nb.segment <= si {
                continue;
            }
            for ch in &nb.chains {
                if ch.len() >= 2 {
                    chains.push(SharedChain { a: si, b: nb.segment, points: ch.iter().map(|&v| mesh.positions[v as usize]).collect(), vertices: ch.clone() });
                }
            }
        }
    }
    if input.exact_normals {
        // CAD faces were kept apart; where two of them share an edge its samples are
        // the same points (each edge is sampled once for both faces)
        chains.extend(chains_across_faces(mesh, &seg.segments));
    }
    notes.push(format!("segmentation: {} planar, {} curved", seg.summary.planar, seg.summary.curved));
    match input.cad.as_ref() {
        Some(cad) => {
            let part_of_segment: Vec<Option<usize>> =
                seg.segments.iter().map(|sg| sg.triangles.first().and_then(|&t| mesh.part_of_triangle.get(t as usize)).map(|&p| p as usize)).collect();
            whole_circular_faces(cad, mesh, out, chains, &part_of_segment, tol, notes)
        }
        None => (out, chains),
    }
}

/// How far (relative to the model's diagonal) a cylinder or cone face's edges may lie
/// from its surface for the face to be converted as it is: half the default fit
/// tolerance. CAD systems keep edges within their modelling tolerance of the faces
/// (Rhino: 2.7e-4 mm on a 260 mm part); the face is written with its edges on the
/// surface, and the report's boundary check measures the input's edges against it.
pub(crate) const CIRCULAR_EDGE_REL_TOL: f64 = 0.5 * crate::tolerance::DEFAULT_FIT_REL;

/// The CAD faces of circular cylinders and cones, each made one segment again (the
/// segments of one face merged, sharing their boundary samples) and given its
/// [`crate::circular::CircularFace`]: such a face is converted as it is, not fitted.
/// Faces whose trim torse cannot take as it is (no seam edge, loops against the
/// normals) stay as they were segmented, to be fitted. Chains are re-indexed; those
/// inside a merged face go.
pub(crate) fn whole_circular_faces(
    cad: &crate::io::step_in::CadModel,
    mesh: &Mesh,
    segments: Vec<SegmentSamples>,
    chains: Vec<SharedChain>,
    part_of_segment: &[Option<usize>],
    tol: f64,
    notes: &mut Vec<String>,
) -> (Vec<SegmentSamples>, Vec<SharedChain>) {
    use crate::circular::{Circular, CircularFace};
    use crate::io::step_in::SurfaceKind;
    let diag = mesh.bbox_diagonal();
    // the face of each CAD face index that converts as it is
    let mut faces: std::collections::HashMap<usize, CircularFace> = std::collections::HashMap::new();
    let mut ruled: std::collections::HashMap<usize, crate::ruled_face::RuledCadFace> = std::collections::HashMap::new();
    let mut ruled_apart = Vec::new();
    // stored ruled faces that are not developable as stored: fitted, as one piece
    let mut fitted_whole: std::collections::HashSet<usize> = std::collections::HashSet::new();
    let mut kept_apart = Vec::new();
    let mut recognised = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for p in part_of_segment.iter().flatten() {
        if !seen.insert(*p) {
            continue;
        }
        let Some(f) = cad.faces.get(*p) else { continue };
        let (origin, axis, radius, semi_angle) = match &f.kind {
            SurfaceKind::Cylinder { origin, axis, radius } => (*origin, *axis, *radius, 0.0),
            SurfaceKind::Cone { origin, axis, radius, semi_angle } if *semi_angle >= 0.0 => (*origin, *axis, *radius, *semi_angle),
            // a negative semi-angle: the same cone about the reversed axis
            SurfaceKind::Cone { origin, axis, radius, semi_angle } => (*origin, axis.map(|a| -a), *radius, -semi_angle),
            // a B-spline, an extrusion or a surface of revolution that is exactly a
            // circular cylinder or cone (to 1e-9 of the diagonal)
            SurfaceKind::BSpline { .. } | SurfaceKind::LinearExtrusion { .. } | SurfaceKind::Other(_) => {
                match Circular::recognize(&f.samples.points, &f.samples.normals, 1e-9 * diag) {
                    Some(c) => {
                        recognised.push(format!("{} ({})", f.id, if c.is_cone() { "cone" } else { "cylinder" }));
                        (c.origin, c.axis, c.radius, c.semi_angle)
                    }
                    None => {
                        // a ruled developable patch as stored: converted as it is
                        // unless its segments are planar (the planar path keeps arcs)
                        let planar = part_of_segment.iter().zip(&segments).any(|(q, s)| *q == Some(*p) && s.planar);
                        if let (Some(stored), false) = (f.ruled.as_deref(), planar) {
                            let s = &f.samples;
                            if f.boundary.len() != 1 {
                                ruled_apart.push(format!("{} (its {} boundary loops: holes are fitted)", f.id, f.boundary.len()));
                                continue;
                            }
                            match crate::ruled_face::RuledCadFace::new(stored, &f.boundary, &s.points, &s.normals, &s.uv, CIRCULAR_EDGE_REL_TOL * diag) {
                                Ok(face) => {
                                    ruled.insert(*p, face);
                                }
                                Err(why) => {
                                    ruled_apart.push(format!("{} ({why})", f.id));
                                    fitted_whole.insert(*p);
                                }
                            }
                        }
                        continue;
                    }
                }
            }
            _ => continue,
        };
        let seed = if axis[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let x = cross3(axis, seed);
        let l = norm3(x);
        let surface = Circular { origin, axis, xdir: x.map(|c| c / l), radius, semi_angle };
        match CircularFace::new(surface, &f.boundary, &f.samples.points, &f.samples.normals, CIRCULAR_EDGE_REL_TOL * diag) {
            Ok(face) => {
                faces.insert(*p, face);
            }
            Err(why) => kept_apart.push(format!("{} ({why})", f.id)),
        }
    }
    if !recognised.is_empty() {
        notes.push(format!("{} face(s) stored as other surfaces are circular cylinders or cones: {}", recognised.len(), recognised.join(", ")));
    }
    if !kept_apart.is_empty() {
        notes.push(format!("{} cylinder or cone face(s) fitted instead of converted as they are: {}", kept_apart.len(), kept_apart.join(", ")));
    }
    if !ruled_apart.is_empty() {
        notes.push(format!("{} ruled B-spline or extrusion face(s) fitted instead of converted as they are: {}", ruled_apart.len(), ruled_apart.join(", ")));
    }
    if faces.is_empty() && ruled.is_empty() && fitted_whole.is_empty() {
        return (segments, chains);
    }
    let (n_circular, n_ruled) = (faces.len(), ruled.len());
    // new index of each segment; a merged face takes the place of its first segment
    let mut new_index = vec![usize::MAX; segments.len()];
    let mut slot_of_face: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    let mut merged: Vec<SegmentSamples> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (si, _) in segments.iter().enumerate() {
        let face = part_of_segment.get(si).copied().flatten().filter(|p| faces.contains_key(p) || ruled.contains_key(p) || fitted_whole.contains(p));
        match face.and_then(|p| slot_of_face.get(&p).copied()) {
            Some(k) => {
                new_index[si] = k;
                members[k].push(si);
            }
            None => {
                let k = merged.len();
                if let Some(p) = face {
                    slot_of_face.insert(p, k);
                }
                new_index[si] = k;
                members.push(vec![si]);
                merged.push(SegmentSamples { circular: None, ruled: None, ..segments[si].clone() });
            }
        }
    }
    for (p, &k) in &slot_of_face {
        let mut out = SegmentSamples {
            name: cad.faces[*p].id.clone() + &format!(" (solid {})", cad.faces[*p].solid),
            planar: false,
            points: Vec::new(),
            normals: Vec::new(),
            weights: Vec::new(),
            triangles: Vec::new(),
            boundary: Vec::new(),
            source_vertex: Vec::new(),
            circular: faces.remove(p).map(Box::new),
            ruled: ruled.remove(p).map(Box::new),
            strip: None,
            apex: None,
        };
        let mut index: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        for &si in &members[k] {
            let s = &segments[si];
            let local: Vec<u32> = s
                .source_vertex
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    *index.entry(v).or_insert_with(|| {
                        out.points.push(s.points[i]);
                        out.normals.push(s.normals[i]);
                        out.weights.push(0.0);
                        out.source_vertex.push(v);
                        (out.points.len() - 1) as u32
                    })
                })
                .collect();
            for (i, &w) in s.weights.iter().enumerate() {
                out.weights[local[i] as usize] += w;
            }
            out.triangles.extend(s.triangles.iter().map(|t| t.map(|v| local[v as usize])));
        }
        out.boundary = boundary_loops(&out.triangles);
        merged[k] = out;
    }
    let chains: Vec<SharedChain> = chains
        .into_iter()
        .filter_map(|c| {
            let (a, b) = (new_index[c.a], new_index[c.b]);
            (a != b).then_some(SharedChain { a: a.min(b), b: a.max(b), ..c })
        })
        .collect();
    // twisted ruled faces cut into strips along their rulings (chains to them go:
    // they are the face's edges to neighbours at an angle, see `twisted_face_strips`)
    let mut merged = merged;
    let mut chains = chains;
    let mut split: Vec<(usize, Vec<SegmentSamples>)> = Vec::new();
    for p in &fitted_whole {
        let (Some(&k), Some(stored), Some(uvs)) = (slot_of_face.get(p), cad.faces[*p].ruled.as_deref(), mesh.uvs.as_deref()) else { continue };
        let outer = cad.faces[*p].boundary.first().map(Vec::as_slice).filter(|_| cad.faces[*p].boundary.len() == 1);
        if let Some(strips) = twisted_face_strips(&merged[k], stored, uvs, outer, tol) {
            split.push((k, strips));
        }
    }
    if !split.is_empty() {
        split.sort_by_key(|(k, _)| *k);
        let mut renumber = vec![usize::MAX; merged.len()];
        let mut out = Vec::with_capacity(merged.len());
        let mut pieces = split.into_iter().peekable();
        let mut n_strips = 0;
        let mut names = Vec::new();
        for (k, seg) in merged.into_iter().enumerate() {
            match pieces.next_if(|(j, _)| *j == k) {
                Some((_, strips)) => {
                    n_strips += strips.len();
                    names.push(format!("{} ({})", seg.name, strips.len()));
                    out.extend(strips);
                }
                None => {
                    renumber[k] = out.len();
                    out.push(seg);
                }
            }
        }
        chains = chains
            .into_iter()
            .filter_map(|c| {
                let (a, b) = (renumber[c.a], renumber[c.b]);
                (a != usize::MAX && b != usize::MAX).then_some(SharedChain { a: a.min(b), b: a.max(b), ..c })
            })
            .collect();
        merged = out;
        notes.push(format!(
            "{} twisted ruled face(s) cut along their rulings into {n_strips} strips, each fitted within the tolerance as a developable: {}",
            names.len(),
            names.join(", ")
        ));
    }
    if n_circular > 0 {
        notes.push(format!("{n_circular} cylinder and cone face(s) converted as they are (exact surfaces, closed-form developments)"));
    }
    if n_ruled > 0 {
        notes.push(format!("{n_ruled} ruled B-spline or extrusion face(s) converted as they are (the stored patch, developed to rounding)"));
    }
    (merged, chains)
}

/// Chains shared by segments that do not share mesh vertices (separate CAD faces):
/// maximal runs of one segment's boundary loop whose points are, bit for bit,
/// consecutive points of another segment's boundary loop. A chain lists the mesh
/// vertices of both sides.
pub(crate) fn chains_across_faces(mesh: &Mesh, segs: &[crate::segment::Segment]) -> Vec<SharedChain> {
    use std::collections::HashMap;
    let key = |v: u32| mesh.positions.get(v as usize).map(|p| p.map(f64::to_bits));
    // position → (segment, loop, index in loop, vertex)
    type Place = (usize, usize, usize, u32);
    let mut at: HashMap<[u64; 3], Vec<Place>> = HashMap::new();
    for (si, sg) in segs.iter().enumerate() {
        for (li, lp) in sg.boundary_loops.iter().enumerate() {
            for (k, &v) in lp.iter().enumerate() {
                if let Some(kk) = key(v) {
                    at.entry(kk).or_default().push((si, li, k, v));
                }
            }
        }
    }
    let mut out = Vec::new();
    for (sa, sg) in segs.iter().enumerate() {
        for lp in &sg.boundary_loops {
            let n = lp.len();
            if n < 2 {
                continue;
            }
            // for each loop vertex: its twins on later segments' loops (other vertices at
            // the same point; a shared vertex is a chain of the mesh's own topology)
            let twins: Vec<Vec<Place>> = lp
                .iter()
                .map(|&v| key(v).and_then(|kk| at.get(&kk)).map(|l| l.iter().filter(|t| t.0 > sa && t.3 != v).copied().collect()).unwrap_or_default())
                .collect();
            // consecutive vertices k, k+1 linked when both have twins on the same loop
            // of the same segment, next to each other there
            // (segment, loop, twin of k, twin of k + 1)
            type Link = Option<(usize, usize, u32, u32)>;
            let link = |k: usize| -> Link {
                let j = (k + 1) % n;
                for a in &twins[k] {
                    for b in &twins[j] {
                        let m = segs[a.0].boundary_loops[a.1].len();
                        if a.0 == b.0 && a.1 == b.1 && ((a.2 + 1) % m == b.2 || (b.2 + 1) % m == a.2) {
                            return Some((a.0, a.1, a.3, b.3));
                        }
                    }
                }
                None
            };
            let links: Vec<Link> = (0..n).map(link).collect();
            // runs of links to the same (segment, loop); start after a break
            let same = |x: &Link, y: &Link| matches!((x, y), (Some(a), Some(b)) if a.0 == b.0 && a.1 == b.1);
            let Some(start) = (0..n).find(|&k| !same(&links[(k + n - 1) % n], &links[k])) else {
                continue; // the whole loop is shared with one other loop: not a chain between ends
            };
            let mut k = start;
            let mut done = 0;
            while done < n {
                let Some(first) = links[k] else {
                    k = (k + 1) % n;
                    done += 1;
                    continue;
                };
                let mut vertices = vec![lp[k]];
                let mut other = vec![first.2];
                let mut points = vec![mesh.positions[lp[k] as usize]];
                while done < n && same(&links[k], &Some(first)) {
                    let j = (k + 1) % n;
                    if let Some(l) = links[k] {
                        other.push(l.3);
                    }
                    vertices.push(lp[j]);
                    points.push(mesh.positions[lp[j] as usize]);
                    k = j;
                    done += 1;
                }
                vertices.extend(other);
                out.push(SharedChain { a: sa, b: first.0, points, vertices });
            }
        }
    }
    out
}

/// Lookup of a mesh vertex in the segment whose vertices the table holds.
pub(crate) struct SegmentIndex<'a>(&'a [u32]);

impl SegmentIndex<'_> {
    fn get(&self, v: &u32) -> Option<&u32> {
        self.0.get(*v as usize).filter(|i| **i != u32::MAX)
    }
}

/// A sample's normal and weight: a singular vertex (no tangent plane) takes the
/// segment's mean normal and a negligible weight.
pub(crate) fn sample_normal_weight(est: &crate::estimate::Estimates, mean: [f64; 3], slot: u32, singular: bool, area: f64) -> ([f64; 3], f64) {
    if singular {
        (mean, 1e-12 * area.max(1e-300))
    } else {
        (est.normals[slot as usize], area.max(1e-300))
    }
}

/// A vertex chain shared by two segments (3D points, in order).
#[derive(Clone, Debug)]
pub struct SharedChain {
    /// first segment
    pub a: usize,
    /// second segment
    pub b: usize,
    /// the chain's points
    pub points: Vec<[f64; 3]>,
    /// the chain's vertices (indices into the input mesh, as [`SegmentSamples::source_vertex`])
    pub vertices: Vec<u32>,
}

impl SharedChain {
    /// True when the chain is a straight segment: its length is its chord's to `rel`.
    pub fn is_straight(&self, rel: f64) -> bool {
        let (Some(p), Some(q)) = (self.points.first(), self.points.last()) else { return false };
        let chord = norm3(sub3(q, p));
        let length: f64 = self.points.windows(2).map(|w| norm3(sub3(w[1], w[0]))).sum();
        chord > 0.0 && length <= chord * (1.0 + rel)
    }
}
