//! The last stage: each segment's [`Neighbour`]s (the segments it shares edges
//! with, and the shared vertex chains) and the mesh-wide [`SegmentationSummary`].
//!
//! Takes the built segments and the segment of every triangle; fills in the
//! segments' neighbours and returns the summary.
use super::par::ordered_range_flat_map;
use super::{Neighbour, Segment, SegmentationSummary};
use crate::estimate::{EdgeKind, Estimates, FastMap, NO_TRIANGLE};
use crate::mesh::Mesh;

/// Fills in every segment's neighbours, in the order of the pairs `(a, b)`, `a < b`
/// (the edges between segments found in parallel when `par`).
pub(super) fn link_neighbours(mesh: &Mesh, est: &Estimates, par: bool, seg_of: &[u32], segments: &mut [Segment]) {
    let topo = &est.topology;
    let nt = mesh.triangles.len();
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
}

/// The mesh-wide figures of `segments`; `tol` and `planar_angle` (radians) the
/// planar faces' tolerances.
pub(super) fn summary(segments: &[Segment], merged_fragments: usize, tol: f64, planar_angle: f64) -> SegmentationSummary {
    let mut summary = SegmentationSummary { merged_fragments, plane_tol: tol, planar_angle_deg: planar_angle.to_degrees(), ..Default::default() };
    for s in segments {
        if s.is_planar() {
            summary.planar += 1;
        } else {
            summary.curved += 1;
            summary.max_normal_angle_deg = summary.max_normal_angle_deg.max(s.stats.max_normal_angle_deg);
        }
        summary.integrated_abs_defect += s.stats.integrated_abs_defect;
        summary.integrated_abs_fit_curvature += s.stats.integrated_abs_fit_curvature;
    }
    summary
}

/// Links undirected edges into polylines (open chains first from their ends, then cycles).
pub(super) fn chain_edges(edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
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
