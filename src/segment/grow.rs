//! Stages 1–3, grow: assigns every triangle to a segment.
//!
//! 1. planar faces (the fit's facets and cone fans first, kept whole), then the
//!    smooth components of the rest (whole components on one plane become faces);
//! 2. curved pieces grown in each component from the extremes of its Gauss image;
//! 3. degenerate triangles joined to a segment at one of their vertices.
//!
//! Takes the mesh, its estimates, the [`Params`] and the triangles' [`TriData`];
//! fills in the segment of every triangle (`seg_of`, [`UNSET`] on entry) and
//! returns what the segments are ([`Made`]) and, between stages 1 and 2, the
//! components still to grow ([`Components`]).
use super::frame::Moments;
use super::grower::Grower;
use super::par::{all_of, filled, ordered_map, per_tri, prefetch, prefetch_neighbours, retain_of};
use super::records::TriData;
use super::validate::Params;
use super::{SegmentOptions, UNSET};
use crate::estimate::{add, dot, scale, sub, unit, Estimates, Topology, NO_TRIANGLE};
use crate::mesh::Mesh;
use rayon::prelude::*;

/// The segments made so far, by id.
#[derive(Default)]
pub(super) struct Made {
    /// true = planar
    pub(super) kinds: Vec<bool>,
    /// planar faces judged on the triangles' own planes (whole components, facets):
    /// never fragments, never merge targets (a neighbour's normals are not theirs)
    pub(super) by_planes: Vec<u32>,
}

/// What stage 1 leaves to stage 2: the smooth components of the unassigned
/// triangles, each in breadth-first order, and the growing's marks and stamp.
pub(super) struct Components {
    pub(super) comps: Vec<Vec<u32>>,
    pub(super) mark: Vec<u32>,
    pub(super) stamp: u32,
}

/// Stage 1: planar faces, then the smooth components of the rest (both serial, and
/// neither reading the triangles' records, which are built meanwhile).
pub(super) fn faces_and_components(
    mesh: &Mesh,
    est: &Estimates,
    opts: &SegmentOptions,
    p: &Params,
    d: &TriData,
    seg_of: &mut Vec<u32>,
    made: &mut Made,
) -> Components {
    let area = &est.topology.areas;
    let mut g = Grower { mesh, est, d, area, seg_of, mark: filled(p.nt, 0), stamp: 0, queue: Vec::new(), rejected: Vec::new() };
    // 0. triangles the fit found to form a flat polyhedron: planar facets by
    //     their own planes, grown over smooth edges within the facet tolerance
    if let Some(mask) = opts.facet_triangles.as_deref().filter(|m| m.len() == p.nt) {
        facets(&mut g, mask, p, made);
    }
    // 0b. cone fans: one curved segment per connected set of one apex's triangles
    //     (kept whole like the facets: never fragments, never merge targets)
    if let Some(apex) = opts.fan_apex.as_deref().filter(|a| a.len() == p.nt) {
        cone_fans(&mut g, apex, made);
    }
    planar_faces(&mut g, opts, p, made);
    // 2. curved pieces: seeds ordered, per smooth component of the rest, from the
    //    extreme of the Gauss image (farthest from the component's mean normal);
    //    here the components, each in breadth-first order
    let comps = smooth_components(&mut g, p, made);
    Components { comps, mark: g.mark, stamp: g.stamp }
}

/// Planar facets of the triangles of `mask`, by their own planes.
fn facets(g: &mut Grower, mask: &[bool], p: &Params, made: &mut Made) {
    let topo = &g.est.topology;
    for seed in 0..p.nt {
        if !mask[seed] || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
            continue;
        }
        // half the tolerance from the seed's plane: the least-squares plane
        // the face is written on then stays within the tolerance of all
        let facet = g.facet(seed, mask, p.cos_planar, 0.5 * p.facet_tol);
        let id = made.kinds.len() as u32;
        made.kinds.push(true);
        made.by_planes.push(id);
        for &t in &facet {
            g.seg_of[t as usize] = id;
        }
    }
}

/// One curved segment per connected set of triangles with one `apex`.
fn cone_fans(g: &mut Grower, apex: &[u32], made: &mut Made) {
    let topo = &g.est.topology;
    for seed in 0..apex.len() {
        if apex[seed] == UNSET || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
            continue;
        }
        let id = made.kinds.len() as u32;
        made.kinds.push(false);
        made.by_planes.push(id);
        g.seg_of[seed] = id;
        let mut stack = vec![seed];
        while let Some(t) = stack.pop() {
            for &u in &topo.adjacent[t] {
                let u = u as usize;
                if u != NO_TRIANGLE as usize && apex[u] == apex[seed] && g.seg_of[u] == UNSET && !topo.degenerate[u] {
                    g.seg_of[u] = id;
                    stack.push(u);
                }
            }
        }
    }
}

/// Planar faces grown from flat seeds (see [`Grower::planar`]).
fn planar_faces(g: &mut Grower, opts: &SegmentOptions, p: &Params, made: &mut Made) {
    let topo = &g.est.topology;
    let d = g.d;
    let nt = p.nt;
    let mut tried = filled(nt, false);
    let min_area = opts.min_planar_area_fraction * p.total_area;
    for seed in 0..nt {
        if !d.flat[seed] || tried[seed] || g.seg_of[seed] != UNSET || topo.degenerate[seed] {
            continue;
        }
        let region = g.planar(seed, p.cos_planar, p.plane_grow_tol, opts.min_planar_triangles.max(1), min_area, &mut tried);
        if region.is_empty() {
            continue;
        }
        let id = made.kinds.len() as u32;
        made.kinds.push(true);
        for &t in &region {
            g.seg_of[t as usize] = id;
        }
    }
}

/// The smooth components of the unassigned triangles, each in breadth-first order;
/// those on one plane become planar faces instead.
fn smooth_components(g: &mut Grower, p: &Params, made: &mut Made) -> Vec<Vec<u32>> {
    let (mesh, topo, d) = (g.mesh, &g.est.topology, g.d);
    let mut comps: Vec<Vec<u32>> = Vec::new();
    let st = g.next_stamp();
    for s in 0..p.nt {
        if g.seg_of[s] != UNSET || g.mark[s] == st || topo.degenerate[s] {
            continue;
        }
        let mut comp: Vec<u32> = vec![s as u32];
        g.mark[s] = st;
        let mut head = 0;
        while head < comp.len() {
            prefetch_neighbours(&comp, head, &d.smooth, |u| {
                prefetch(&g.mark, u);
                prefetch(g.seg_of, u);
                prefetch(&topo.degenerate, u);
            });
            let t = comp[head] as usize;
            head += 1;
            for k in 0..3 {
                let u = d.smooth[t][k];
                if u == NO_TRIANGLE {
                    continue;
                }
                let u = u as usize;
                if g.mark[u] != st && g.seg_of[u] == UNSET && !topo.degenerate[u] {
                    g.mark[u] = st;
                    comp.push(u as u32);
                }
            }
        }
        // a component bounded by creases and the mesh boundary that lies on one
        // plane within the tolerance is a planar face, however few triangles it
        // has: a box's sides have no interior vertex, so the vertex estimates
        // (which need a neighbourhood) cannot call them flat; this is judged on
        // the triangles' own planes
        // (clean data only: under noise, folds of single triangles make creases)
        if p.noise <= 0.1 * p.facet_tol && component_is_planar(mesh, topo, &comp, p.facet_tol, p.cos_planar) {
            let id = made.kinds.len() as u32;
            made.kinds.push(true);
            made.by_planes.push(id);
            for &t in &comp {
                g.seg_of[t as usize] = id;
            }
            continue;
        }
        comps.push(comp);
    }
    comps
}

/// Whether the triangles `comp` lie on one plane: every vertex within `tol` of the
/// area-weighted least-squares plane (normal `Σ Aₜ nₜ / |Σ Aₜ nₜ|` over the
/// consistently oriented face normals, through the area-weighted centroid), and every
/// triangle's own normal within the planar angle (`cos_planar`) of it. Zero-area
/// triangles count through their vertices only.
fn component_is_planar(mesh: &Mesh, topo: &Topology, comp: &[u32], tol: f64, cos_planar: f64) -> bool {
    let (mut nsum, mut csum, mut asum) = ([0.0; 3], [0.0; 3], 0.0);
    for &t in comp {
        let t = t as usize;
        let a = topo.areas[t];
        nsum = add(nsum, scale(topo.face_normal(mesh, t), a));
        let [p, q, r] = mesh.triangles[t].map(|v| mesh.positions[v as usize]);
        csum = add(csum, scale(add(add(p, q), r), a / 3.0));
        asum += a;
    }
    let Some(n) = unit(nsum) else { return false };
    if !(asum > 0.0) {
        return false;
    }
    let c = scale(csum, 1.0 / asum);
    comp.iter().all(|&t| {
        let t = t as usize;
        let nt = topo.face_normal(mesh, t);
        let normal_ok = topo.areas[t] == 0.0 || nt == [0.0; 3] || dot(nt, n) >= cos_planar;
        normal_ok && mesh.triangles[t].iter().all(|&v| dot(sub(mesh.positions[v as usize], c), n).abs() <= tol)
    })
}

/// Stage 2: the curved pieces of the components `found`, grown from seeds in order
/// of their normals' alignment with their component's mean normal (the extremes of
/// the Gauss image first); their ids are pushed to `kinds`.
pub(super) fn curved_pieces(mesh: &Mesh, est: &Estimates, p: &Params, d: &TriData, seg_of: &mut Vec<u32>, kinds: &mut Vec<bool>, found: Components) {
    let area = &est.topology.areas;
    let mut g = Grower { mesh, est, d, area, seg_of, mark: found.mark, stamp: found.stamp, queue: Vec::new(), rejected: Vec::new() };
    let components = keyed_components(d, area, found.comps, p.par);
    // seeds in order of that key, taken in growing sorted chunks (most triangles are
    // assigned long before their turn as seeds, so the full sort is never needed)
    let cmp = |a: &(f64, u32), b: &(f64, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let mut seeds: Vec<u32> = Vec::new();
    for mut keyed in components {
        let mut chunk_len = 256usize;
        loop {
            keyed.retain(|x| g.seg_of[x.1 as usize] == UNSET);
            if keyed.is_empty() {
                break;
            }
            let k = chunk_len.min(keyed.len());
            if keyed.len() > k {
                keyed.select_nth_unstable_by(k - 1, cmp);
            }
            keyed[..k].sort_unstable_by(cmp);
            seeds.clear();
            seeds.extend(keyed.drain(..k).map(|x| x.1));
            chunk_len = chunk_len.saturating_mul(2);
            for &seed in &seeds {
                let seed = seed as usize;
                if g.seg_of[seed] != UNSET {
                    continue;
                }
                grow_piece(&mut g, seed, p, kinds);
            }
        }
    }
}

/// Per component, its triangles keyed by their normal's alignment with the
/// component's mean normal.
fn keyed_components(d: &TriData, area: &[f64], comps: Vec<Vec<u32>>, par: bool) -> Vec<Vec<(f64, u32)>> {
    // per component, triangles keyed by their normal's alignment with the mean
    let mut components: Vec<Vec<(f64, u32)>> = Vec::new();
    for comp in comps {
        // Σ A n in the order of `comp`: the terms gathered (in parallel), then added
        let terms = ordered_map(&comp, par, |_, &t| scale(d.normal(t as usize), area[t as usize]));
        let mut nsum = [0.0; 3];
        for x in terms {
            nsum = add(nsum, x);
        }
        let mean = unit(nsum).unwrap_or([0.0; 3]);
        components.push(ordered_map(&comp, par, |_, &t| (dot(d.normal(t as usize), mean), t)));
    }
    components
}

/// One curved piece from `seed`: grown with a running axis, refilled with its axis
/// fixed until stable, trimmed to its own frame axis, then assigned a new id.
fn grow_piece(g: &mut Grower, seed: usize, p: &Params, kinds: &mut Vec<bool>) {
    let (nt, par, cos_grow, cos_r) = (p.nt, p.par, p.cos_grow, p.cos_r);
    let d = g.d;
    let (mut region, mut sums) = g.grow_running(seed, cos_grow, cos_r);
    // the region is stable if its own criteria keep all of it and turn down
    // every neighbour it turned down: a refill would find the same
    let grown = g.stamp;
    let crit = sums.criteria(d, seed, cos_grow, cos_r);
    // a large region is the set of triangles marked with its stamp: its
    // triangle-wise tests then run over the records in index order (a
    // stream) instead of in the order it grew (a cache miss each)
    let large = par && region.len() >= nt / 8;
    let all_accepted = if large {
        let mark = &g.mark;
        (0..nt).into_par_iter().with_min_len(4096).all(|t| mark[t] != grown || crit.accepts(d, t))
    } else {
        all_of(&region, |t| crit.accepts(d, t))
    };
    let stable = all_accepted && all_of(&g.rejected, |t| g.mark[t] == grown || !crit.accepts(d, t));
    if !stable {
        refill(g, seed, &mut region, &mut sums, cos_grow, cos_r);
    }
    // keep only what the segment's own frame axis (MATH.md §7) holds within
    // γ₀ − margin/2; the other half of the margin covers the last change of axis
    trim_to_axis(g, &mut region, sums.moments, large, p);
    if region.is_empty() {
        region.push(seed as u32);
    }
    let id = kinds.len() as u32;
    kinds.push(false);
    if large && !(region.len() == 1 && g.mark[region[0] as usize] != g.stamp) {
        let (mark, st) = (&g.mark, g.stamp);
        g.seg_of.par_iter_mut().with_min_len(4096).enumerate().for_each(|(t, s)| {
            if mark[t] == st {
                *s = id;
            }
        });
    } else {
        for &t in &region {
            g.seg_of[t as usize] = id;
        }
    }
    // a seed dropped by its own region starts another one
    if g.seg_of[seed] == UNSET {
        let id = kinds.len() as u32;
        kinds.push(false);
        g.seg_of[seed] = id;
    }
}

/// Refills an unstable `region` (with its `sums`) with its own criteria fixed, from
/// `seed` or its triangle nearest the axis, up to four times or until its size holds.
fn refill(g: &mut Grower, seed: usize, region: &mut Vec<u32>, sums: &mut super::grower::RegionSums, cos_grow: f64, cos_r: f64) {
    let d = g.d;
    for _ in 0..4 {
        let crit = sums.criteria(d, region[0] as usize, cos_grow, cos_r);
        let start = if crit.accepts(d, seed) {
            seed
        } else {
            region.iter().map(|&t| t as usize).max_by(|&a, &b| dot(d.normal(a), crit.axis).total_cmp(&dot(d.normal(b), crit.axis))).unwrap_or(seed)
        };
        if !crit.accepts(d, start) {
            break;
        }
        let (next, next_sums) = g.fill(start, &crit);
        let same = next.len() == region.len();
        *region = next;
        *sums = next_sums;
        if same {
            break;
        }
    }
}

/// Keeps of `region` what its frame axis (from `moments`, then from the kept
/// triangles) holds within `γ₀ − margin/2`, in up to three passes.
fn trim_to_axis(g: &mut Grower, region: &mut Vec<u32>, moments: Moments, large: bool, p: &Params) {
    let (nt, par, cos_keep) = (p.nt, p.par, p.cos_keep);
    let (d, est, area) = (g.d, g.est, g.area);
    for pass in 0..3 {
        let moments = if pass == 0 { moments } else { Moments::of(est, area, region) };
        let axis = moments.axis();
        let before = region.len();
        if large {
            // (the dropped triangles lose the region's stamp)
            let (mark, st) = (&mut g.mark, g.stamp);
            let keep = per_tri(nt, par, |t| mark[t] == st && d.within(t, axis, cos_keep));
            region.retain(|&t| {
                let k = keep[t as usize];
                if !k {
                    mark[t as usize] = 0;
                }
                k
            });
        } else {
            retain_of(region, |t| d.within(t, axis, cos_keep));
        }
        if region.len() == before {
            break;
        }
    }
}

/// Stage 3: degenerate triangles join a segment at one of their vertices (a new
/// curved one, its id pushed to `kinds`, where none of their vertices has one).
pub(super) fn degenerate(mesh: &Mesh, topo: &Topology, seg_of: &mut [u32], kinds: &mut Vec<bool>) {
    for t in 0..mesh.triangles.len() {
        if seg_of[t] != UNSET {
            continue;
        }
        let found = mesh.triangles[t].iter().flat_map(|&v| topo.triangles_of(v as usize).iter()).map(|&u| seg_of[u as usize]).find(|&s| s != UNSET);
        match found {
            Some(s) => seg_of[t] = s,
            None => {
                seg_of[t] = kinds.len() as u32;
                kinds.push(false);
            }
        }
    }
}
