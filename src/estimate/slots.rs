//! Stage 1b, slots and rings: takes the [`Mesh`] and its [`Topology`], returns the
//! [`Slots`]: the smooth sheets of faces around every vertex (one slot per sheet,
//! the vertex's own first), the slot of every triangle corner, and the 1-ring of
//! every slot over its sheet ([`Rings`]), from which the passes gather their
//! neighbourhoods.
use super::curvature::corner_angle;
use super::topology::{EdgeKind, Topology};
use crate::mesh::Mesh;
use rayon::prelude::*;
use std::f64::consts::PI;

/// The sheets of faces around each vertex, separated by non-smooth edges.
pub(super) struct Slots {
    pub(super) corner_slots: Vec<[u32; 3]>,
    pub(super) slot_vertex: Vec<u32>,
    /// the triangles of each slot's sheet (offsets, triangles); `None` where every
    /// vertex has one sheet, which is then its incidence in the [`Topology`]
    pub(super) sheets: Option<(Vec<usize>, Vec<u32>)>,
    /// the 1-ring of each slot: `(vertex, its slot)` over the slot's sheet
    pub(super) rings: Rings,
}

impl Slots {
    /// The sheets' triangles `(offsets, triangles)` (see [`Slots::sheets`]).
    pub(super) fn sheets<'a>(&'a self, topo: &'a Topology) -> (&'a [usize], &'a [u32]) {
        match &self.sheets {
            Some((o, t)) => (o, t),
            None => (&topo.vertex_triangle_offsets, &topo.vertex_triangles),
        }
    }
}

impl Slots {
    pub(super) fn build(mesh: &Mesh, topo: &Topology, parallel: bool) -> Slots {
        let nv = mesh.positions.len();
        let nt = mesh.triangles.len();
        // the usual case, one sheet at every vertex: the slots are the vertices and
        // their sheets the vertex incidence, so only the rings need building
        let split_somewhere = if parallel {
            (0..nv).into_par_iter().with_min_len(4096).map_init(|| (Vec::new(), Vec::new()), |(cl, st), v| vertex_sheets(mesh, topo, v, cl, st) > 1).any(|x| x)
        } else {
            let (mut cl, mut st) = (Vec::new(), Vec::new());
            (0..nv).any(|v| vertex_sheets(mesh, topo, v, &mut cl, &mut st) > 1)
        };
        if !split_somewhere {
            let corner_slots = mesh.triangles.clone();
            let slot_vertex: Vec<u32> = (0..nv as u32).collect();
            let sheets = (&topo.vertex_triangle_offsets[..], &topo.vertex_triangles[..]);
            let rings = build_rings(mesh, &slot_vertex, sheets, &corner_slots, parallel);
            return Slots { corner_slots, slot_vertex, sheets: None, rings };
        }
        let mut corner_slots = vec![[u32::MAX; 3]; nt];
        let mut slot_vertex: Vec<u32> = (0..nv as u32).collect();
        let mut extra: Vec<(u32, Vec<u32>)> = Vec::new();
        let mut main_tris: Vec<Vec<u32>> = Vec::new();
        main_tris.resize_with(nv, Vec::new);
        let mut cluster: Vec<u32> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        for v in 0..nv {
            let tv = topo.triangles_of(v);
            if tv.is_empty() {
                continue;
            }
            let corner = |t: u32| mesh.triangles[t as usize].iter().position(|&u| u as usize == v).unwrap_or(0);
            let nclusters = vertex_sheets(mesh, topo, v, &mut cluster, &mut stack);
            // the sheet with the largest angle sum keeps the vertex's own slot; a
            // sheet of facets with no smooth edge at all (a fold under noise, a tiny
            // chamfer) only if there is nothing else
            let main = if nclusters > 1 {
                let mut angle = vec![0.0; nclusters as usize];
                let mut isolated = vec![true; nclusters as usize];
                for (i, &t) in tv.iter().enumerate() {
                    angle[cluster[i] as usize] += corner_angle(mesh, t as usize, corner(t));
                    if topo.edge_kind[t as usize].contains(&EdgeKind::Smooth) {
                        isolated[cluster[i] as usize] = false;
                    }
                }
                for (a, &iso) in angle.iter_mut().zip(&isolated) {
                    if iso {
                        *a -= 4.0 * PI;
                    }
                }
                (0..nclusters as usize).fold(0, |b, c| if angle[c] > angle[b] { c } else { b })
            } else {
                0
            };
            let mut slot_of_cluster = vec![u32::MAX; nclusters as usize];
            slot_of_cluster[main] = v as u32;
            for (c, slot) in slot_of_cluster.iter_mut().enumerate() {
                if c != main {
                    *slot = (nv + extra.len()) as u32;
                    extra.push((v as u32, Vec::new()));
                }
            }
            for (i, &t) in tv.iter().enumerate() {
                let slot = slot_of_cluster[cluster[i] as usize];
                corner_slots[t as usize][corner(t)] = slot;
                if slot as usize == v {
                    main_tris[v].push(t);
                } else {
                    extra[slot as usize - nv].1.push(t);
                }
            }
        }
        // degenerate triangles: their corners use the vertex's main slot
        for (t, cs) in corner_slots.iter_mut().enumerate() {
            for c in 0..3 {
                if cs[c] == u32::MAX {
                    cs[c] = mesh.triangles[t][c];
                }
            }
        }
        let nslots = nv + extra.len();
        let mut slot_tri_offsets = Vec::with_capacity(nslots + 1);
        let mut slot_tris = Vec::with_capacity(3 * nt);
        slot_tri_offsets.push(0);
        for tris in main_tris.iter().chain(extra.iter().map(|e| &e.1)) {
            slot_tris.extend_from_slice(tris);
            slot_tri_offsets.push(slot_tris.len());
        }
        slot_vertex.extend(extra.iter().map(|e| e.0));
        let rings = build_rings(mesh, &slot_vertex, (&slot_tri_offsets, &slot_tris), &corner_slots, parallel);
        Slots { corner_slots, slot_vertex, sheets: Some((slot_tri_offsets, slot_tris)), rings }
    }
}

/// Splits the triangles at vertex `v` into sheets joined by smooth edges:
/// `cluster[i]` receives the sheet of `triangles_of(v)[i]`; returns the number of sheets.
fn vertex_sheets(mesh: &Mesh, topo: &Topology, v: usize, cluster: &mut Vec<u32>, stack: &mut Vec<usize>) -> u32 {
    let tv = topo.triangles_of(v);
    cluster.clear();
    cluster.resize(tv.len(), u32::MAX);
    stack.clear();
    let corner = |t: u32| mesh.triangles[t as usize].iter().position(|&u| u as usize == v).unwrap_or(0);
    let mut nclusters = 0u32;
    for i0 in 0..tv.len() {
        if cluster[i0] != u32::MAX {
            continue;
        }
        cluster[i0] = nclusters;
        stack.push(i0);
        while let Some(i) = stack.pop() {
            let t = tv[i] as usize;
            let c = corner(tv[i]);
            for k in [c, (c + 2) % 3] {
                if topo.edge_kind[t][k] != EdgeKind::Smooth {
                    continue;
                }
                let n = topo.adjacent[t][k];
                if let Some(j) = tv.iter().position(|&x| x == n) {
                    if cluster[j] == u32::MAX {
                        cluster[j] = nclusters;
                        stack.push(j);
                    }
                }
            }
        }
        nclusters += 1;
    }
    nclusters
}

/// Slots per job of [`build_rings`].
const RING_CHUNK: usize = 16_384;

/// The 1-rings of all slots: slot `s`'s at `ring[offsets[s]..offsets[s + 1]]`.
pub(super) struct Rings {
    offsets: Vec<usize>,
    ring: Vec<(u32, u32)>,
}

impl Rings {
    /// The 1-ring `(vertex, its slot)` of slot `s`.
    #[inline]
    pub(super) fn of(&self, s: usize) -> &[(u32, u32)] {
        &self.ring[self.offsets[s]..self.offsets[s + 1]]
    }
}

/// The 1-ring `(vertex, its slot)` of every slot over the slot's sheet, in the
/// order of the sheet's triangles and their corners.
fn build_rings(mesh: &Mesh, slot_vertex: &[u32], sheets: (&[usize], &[u32]), corner_slots: &[[u32; 3]], parallel: bool) -> Rings {
    let (slot_tri_offsets, slot_tris) = sheets;
    let nslots = slot_vertex.len();
    // the rings of slots `range`, and their offsets
    let rings_of = |range: std::ops::Range<usize>| -> (Vec<(u32, u32)>, Vec<u32>) {
        let mut ring: Vec<(u32, u32)> = Vec::with_capacity(7 * range.len());
        let mut offsets = Vec::with_capacity(range.len() + 1);
        offsets.push(0);
        for s in range {
            let start = ring.len();
            let v = slot_vertex[s];
            for &t in &slot_tris[slot_tri_offsets[s]..slot_tri_offsets[s + 1]] {
                let t = t as usize;
                for c in 0..3 {
                    let u = mesh.triangles[t][c];
                    if u != v && !ring[start..].iter().any(|x| x.0 == u) {
                        ring.push((u, corner_slots[t][c]));
                    }
                }
            }
            offsets.push(ring.len() as u32);
        }
        (ring, offsets)
    };
    let part = |c: usize| rings_of(c * RING_CHUNK..((c + 1) * RING_CHUNK).min(nslots));
    let n = nslots.div_ceil(RING_CHUNK);
    if !parallel {
        let (ring, offsets) = rings_of(0..nslots);
        return Rings { offsets: offsets.into_iter().map(|o| o as usize).collect(), ring };
    }
    type Part = (Vec<(u32, u32)>, Vec<u32>);
    let parts: Vec<Part> = (0..n).into_par_iter().map(part).collect();
    // joined on all threads, each part into its own stretch of the arrays
    let mut starts = Vec::with_capacity(n + 1);
    starts.push(0usize);
    for p in &parts {
        starts.push(starts[starts.len() - 1] + p.0.len());
    }
    let mut ring = vec![(0u32, 0u32); starts[n]];
    let mut offsets = vec![0usize; nslots + 1];
    offsets[nslots] = starts[n];
    let mut stretches = Vec::with_capacity(n);
    let mut rest = &mut ring[..];
    for p in &parts {
        let (a, b) = std::mem::take(&mut rest).split_at_mut(p.0.len());
        stretches.push(a);
        rest = b;
    }
    stretches.into_par_iter().zip(offsets.par_chunks_mut(RING_CHUNK)).zip(&parts).zip(&starts).for_each(|(((r, o), p), &start)| {
        r.copy_from_slice(&p.0);
        for (o, &local) in o.iter_mut().zip(&p.1) {
            *o = start + local as usize;
        }
    });
    Rings { offsets, ring }
}
