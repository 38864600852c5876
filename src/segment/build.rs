//! Stage 6, build: the [`Segment`]s of an assignment, each with its frame (see
//! [`super::frame`]), vertices, boundary loops, `t` range and figures.
//!
//! Takes the mesh, its estimates, the segment of every triangle, each segment's
//! sorted triangles, kinds and (where known) normal moments; returns the segments
//! in id order (their neighbours still empty, see [`super::neighbours`]).
use super::frame::{segment_frame, FrameFigures, Moments, Weights};
use super::par::{ordered_flat_map, ordered_map};
use super::{Frame, Segment, SegmentStats, PARALLEL_TRIANGLES, UNSET};
use crate::estimate::{angle_between, unit, Estimates, FastMap, NO_TRIANGLE};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The vertices of a segment's triangles (sorted), the estimate slot of each (its
/// sheet on the segment's side of a crease) and each one's area within the segment.
pub(super) struct Vertices {
    pub(super) verts: Vec<u32>,
    pub(super) slots: Vec<u32>,
    pub(super) areas: Vec<f64>,
}

/// The triangles of each of `nseg` segments, in index order.
pub(super) fn triangles_of(seg_of: &[u32], nseg: usize) -> Vec<Vec<u32>> {
    let mut tris_of: Vec<Vec<u32>> = vec![Vec::new(); nseg];
    for (t, &s) in seg_of.iter().enumerate() {
        tris_of[s as usize].push(t as u32);
    }
    tris_of
}

/// Builds every segment: `tris_of` its sorted triangles, `planar_of` its kind,
/// `moments` its corner normals' moments where already summed over its triangles.
/// Large segments one at a time, each in parallel within; the others side by side.
pub(super) fn build_all(
    mesh: &Mesh,
    est: &Estimates,
    par: bool,
    seg_of: &[u32],
    tris_of: Vec<Vec<u32>>,
    planar_of: &[bool],
    moments: Vec<Option<Moments>>,
) -> Vec<Segment> {
    let nv = mesh.positions.len();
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
                part.into_iter().map(|(sid, tris, m)| (sid, build_segment(mesh, est, seg_of, sid as u32, tris, planar_of[sid], m, false, &mut local))).collect()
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
    let vs = if by_incidence { segment_vertices_par(mesh, est, seg_of, sid, local) } else { segment_vertices(mesh, est, &tris, local) };
    let seg = build_segment_with(mesh, est, seg_of, sid, tris, planar, local, vs, moments, par);
    clear_local(local, &seg.vertices);
    seg
}

/// [`build_segment`] once the vertices `vs` are known (`local` holds each one's index in them).
#[allow(clippy::too_many_arguments)]
fn build_segment_with(
    mesh: &Mesh,
    est: &Estimates,
    seg_of: &[u32],
    sid: u32,
    tris: Vec<u32>,
    planar: bool,
    local: &[u32],
    vs: Vertices,
    moments: Option<Moments>,
    par: bool,
) -> Segment {
    let weight = Weights::new(&vs.areas);
    let piece = Piece { seg_of, sid, tris: &tris, local, par };
    // the frame (serial sums) and the boundary figures (parallel passes) at once
    let frame_part = || segment_frame(mesh, est, &tris, &vs, weight, planar, moments);
    let boundary_part = || boundary_figures(mesh, est, piece, &vs);
    let (f, b) = if par { rayon::join(frame_part, boundary_part) } else { (frame_part(), boundary_part()) };
    let mut stats = SegmentStats {
        area: f.area,
        interior_vertices: b.interior,
        integrated_abs_defect: b.defect_sum,
        max_abs_defect: b.defect_max,
        integrated_abs_fit_curvature: b.fit_curvature,
        ..Default::default()
    };

    stats.plane_max_deviation = f.dev;
    // normal angles, spread, t range and monotonicity
    let (trange, tval) = normal_figures(est, &f, &vs, weight, planar, par, &mut stats);
    if !planar {
        stats.t_reversal_fraction = t_reversal_fraction(mesh, est, piece, &f.frame, &tval);
    }
    let boundary_loops = chain_directed(&b.edges);
    let Vertices { verts, slots, areas: vareas } = vs;
    Segment {
        kind: f.kind,
        frame: f.frame,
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

/// The segment being built: its id, its sorted triangles, each vertex's index in its
/// vertex list (`local`), the segment of every triangle, and whether its work runs
/// in parallel.
#[derive(Clone, Copy)]
struct Piece<'a> {
    seg_of: &'a [u32],
    sid: u32,
    tris: &'a [u32],
    local: &'a [u32],
    par: bool,
}

/// What [`boundary_figures`] finds of a segment.
struct Boundary {
    /// the boundary edges, oriented with the triangles, in triangle and edge order
    edges: Vec<(u32, u32)>,
    interior: usize,
    defect_sum: f64,
    defect_max: f64,
    fit_curvature: f64,
}

/// A segment's boundary edges, its interior vertices' count and angle defects, and
/// its integrated |K_fit| (parallel passes when `piece.par`).
fn boundary_figures(mesh: &Mesh, est: &Estimates, piece: Piece, vs: &Vertices) -> Boundary {
    let Piece { seg_of, sid, tris, local, par } = piece;
    let (verts, slots, vareas) = (&vs.verts[..], &vs.slots[..], &vs.areas[..]);
    let topo = &est.topology;
    // boundary vertices of the segment
    let boundary_edges: Vec<(u32, u32)> = ordered_flat_map(tris, par, |_, &t, out| {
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
    let interior_defects: Vec<Option<f64>> = ordered_map(verts, par, |i, &v| {
        let inside = !on_seg_boundary[i] && !est.on_boundary[v as usize] && topo.triangles_of(v as usize).iter().all(|&t| seg_of[t as usize] == sid);
        inside.then(|| est.angle_defect[v as usize].abs())
    });
    for dft in interior_defects.into_iter().flatten() {
        interior += 1;
        defect_sum += dft;
        defect_max = defect_max.max(dft);
    }
    let fit_curvature: f64 = if par {
        let terms: Vec<f64> = ordered_map(slots, par, |i, &s| est.fit_gaussian_curvature[s as usize].abs() * vareas[i]);
        terms.into_iter().sum()
    } else {
        slots.iter().zip(vareas).map(|(&s, &a)| est.fit_gaussian_curvature[s as usize].abs() * a).sum()
    };
    Boundary { edges: boundary_edges, interior, defect_sum, defect_max, fit_curvature }
}

/// The angles of the vertex normals to `e_z` and to their mean (into `stats`), and
/// for a curved segment each vertex's `t` (NaN where it has none) and their range.
fn normal_figures(
    est: &Estimates,
    f: &FrameFigures,
    vs: &Vertices,
    weight: Weights,
    planar: bool,
    par: bool,
    stats: &mut SegmentStats,
) -> (Option<(f64, f64)>, Vec<f64>) {
    let (frame, nmean, wn, verts, slots) = (&f.frame, f.nmean, f.wn, &vs.verts[..], &vs.slots[..]);
    let ez = frame.axes[2];
    let (mut amax, mut a2, mut s2): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let nm = unit(nmean).unwrap_or(ez);
    let mut trange: Option<(f64, f64)> = None;
    let mut tval = vec![f64::NAN; verts.len()];
    // (angle to e_z, angle to the mean normal, t) of each vertex with a normal
    let angles: Vec<Option<(f64, f64, Option<f64>)>> = ordered_map(slots, par, |_, &s| {
        if est.singular[s as usize] {
            return None;
        }
        let n = est.normals[s as usize];
        Some((angle_between(n, ez), angle_between(n, nm), if planar { None } else { frame.slope(n) }))
    });
    for (i, x) in angles.into_iter().enumerate() {
        let Some((a, b, t)) = x else { continue };
        amax = amax.max(a);
        a2 += weight.at(i) * a * a;
        s2 += weight.at(i) * b * b;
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
    (trange, tval)
}

/// The area-weighted fraction of `∂t/∂y` of the minority sign over a curved
/// segment's triangles, from the vertices' `t` values `tval`.
fn t_reversal_fraction(mesh: &Mesh, est: &Estimates, piece: Piece, frame: &Frame, tval: &[f64]) -> f64 {
    let Piece { tris, local, par, .. } = piece;
    let topo = &est.topology;
    let (mut pos, mut neg) = (0.0, 0.0);
    // (area × |∂t/∂y|, ∂t/∂y > 0) of each triangle where t has a gradient
    let gradients: Vec<(f64, bool)> = ordered_flat_map(tris, par, |_, &t, out| {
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
    if pos + neg > 0.0 {
        pos.min(neg) / (pos + neg)
    } else {
        0.0
    }
}

/// The vertices (sorted), their slots and their areas within a set of triangles.
/// `local` (all [`UNSET`] on entry) receives each vertex's index in the list; the
/// caller resets it with [`clear_local`].
fn segment_vertices(mesh: &Mesh, est: &Estimates, tris: &[u32], local: &mut [u32]) -> Vertices {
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
    Vertices { verts, slots, areas }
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
fn segment_vertices_par(mesh: &Mesh, est: &Estimates, seg_of: &[u32], sid: u32, local: &mut [u32]) -> Vertices {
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
    Vertices { verts, slots: found.iter().map(|x| x.1).collect(), areas: found.iter().map(|x| x.2).collect() }
}

/// Links directed edges into loops (open chains where the boundary is not a 1-manifold).
pub(super) fn chain_directed(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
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
