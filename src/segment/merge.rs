//! Stages 4–5, merge and compact: fragments (too few triangles, or curved ones
//! too small a share of the area) merge into a neighbour they fit, then the
//! segment ids are made dense, planar faces first.
//!
//! Takes the segment of every triangle and what each segment is ([`Made`]);
//! renumbers `seg_of` in place and returns, per final segment, its kind, sorted
//! triangles and (where known) normal moments ([`Compacted`]).
use super::frame::Moments;
use super::grow::Made;
use super::par::all_of;
use super::records::{all_singular, TriData};
use super::validate::Params;
use super::{SegmentOptions, PARALLEL_TRIANGLES, UNSET};
use crate::estimate::{add, dot, scale, unit, EdgeKind, Estimates, FastMap, NO_TRIANGLE};
use rayon::prelude::*;

/// What the merging leaves.
pub(super) struct Merged {
    /// fragments merged into a neighbour
    pub(super) merged_fragments: usize,
    /// each segment's moments as a pass over its sorted triangles sums them, where known
    pub(super) kept_moments: Vec<Option<Moments>>,
    /// each segment's triangles in index order, where no fragment merged
    pub(super) unmerged_members: Option<Vec<Vec<u32>>>,
}

/// The segments during the merging: their triangles, sums and where each merged.
struct Fragments {
    size: Vec<usize>,
    /// each segment's triangles (a fragment's in index order, then those merged into it)
    members: Vec<Vec<u32>>,
    /// Σ A n
    nsum: Vec<[f64; 3]>,
    moments: Vec<Moments>,
    seg_area: Vec<f64>,
    /// the area-weighted curvature sign across the rulings
    seg_sign: Vec<f64>,
    /// the segment each merged into (itself if none)
    remap: Vec<u32>,
    /// segments that took in a fragment (their moments no longer sum their
    /// triangles in index order)
    absorbed: Vec<bool>,
    merged_fragments: usize,
}

/// What decides whether a fragment fits a neighbour.
struct Rules {
    /// twice the planar angle (planar neighbours)
    cos_planar2: f64,
    /// γ₀ + margin (curved neighbours)
    cos_merge: f64,
    /// whether the curvature signs of small fragments say something (clean data)
    signs_reliable: bool,
    min_segment_triangles: usize,
}

/// The segment `s` was merged into, following the chain of merges.
fn find(remap: &[u32], mut s: u32) -> u32 {
    while remap[s as usize] != s {
        s = remap[s as usize];
    }
    s
}

/// Stage 4: merges fragments into the neighbour sharing the most smooth edges
/// (curved first) if the fragment fits it (see [`Fragments::fits`]); a fragment that
/// fits nowhere stays. Fragments are taken smallest area first; `seg_of` is
/// renumbered to the merged segments.
pub(super) fn merge_fragments(est: &Estimates, opts: &SegmentOptions, p: &Params, d: &TriData, seg_of: &mut [u32], made: &Made) -> Merged {
    let topo = &est.topology;
    let kinds = &made.kinds;
    let nseg = kinds.len();
    let mut f = Fragments::of(d, &topo.areas, seg_of, nseg, p.par);
    // under noise a small fragment's sign says little: it merges as before
    let signs_reliable = p.noise <= 0.1 * p.tol;
    // fragments: too few triangles, or (curved ones) too small a share of the area
    let small_area = opts.min_segment_area_fraction * p.total_area;
    let mut judged_by_planes = vec![false; nseg];
    for &id in &made.by_planes {
        judged_by_planes[id as usize] = true;
    }
    let (size, seg_area) = (&f.size, &f.seg_area);
    let is_fragment = |s: usize| size[s] > 0 && !judged_by_planes[s] && (size[s] < opts.min_segment_triangles || (!kinds[s] && seg_area[s] < small_area));
    let mut order: Vec<usize> = (0..nseg).filter(|&s| is_fragment(s)).collect();
    order.sort_by(|&a, &b| seg_area[a].total_cmp(&seg_area[b]));
    let cos_planar2 = (2.0 * p.planar_angle).min(std::f64::consts::FRAC_PI_2).cos();
    let rules = Rules { cos_planar2, cos_merge: p.cos_merge, signs_reliable, min_segment_triangles: opts.min_segment_triangles };
    for s in order {
        if find(&f.remap, s as u32) != s as u32 {
            continue;
        }
        let frag = std::mem::take(&mut f.members[s]);
        // a fragment with no reliable normal (a fold under noise) may cross creases
        let unreliable = frag.iter().all(|&t| all_singular(est, t as usize));
        for (o, _) in f.candidates(est, seg_of, kinds, s, &frag, unreliable) {
            let (o, s) = (o as usize, s);
            if judged_by_planes[o] {
                continue;
            }
            if unreliable || f.fits(d, kinds, s, o, &frag, &rules) {
                f.absorb(s, o, &frag);
                break;
            }
        }
        if f.remap[s] == s as u32 {
            f.members[s] = frag;
        }
    }
    let merged_fragments = f.merged_fragments;
    if merged_fragments > 0 {
        for s in seg_of.iter_mut() {
            *s = find(&f.remap, *s);
        }
    }
    let unmerged_members = (merged_fragments == 0).then_some(f.members);
    let kept_moments = f.moments.into_iter().zip(&f.absorbed).map(|(m, &ab)| (!ab).then_some(m)).collect();
    Merged { merged_fragments, kept_moments, unmerged_members }
}

impl Fragments {
    /// The segments of `seg_of` (`nseg` of them) with their triangles in index
    /// order and their sums, none merged yet.
    fn of(d: &TriData, area: &[f64], seg_of: &[u32], nseg: usize, par: bool) -> Fragments {
        let mut size = vec![0usize; nseg];
        for &s in seg_of {
            size[s as usize] += 1;
        }
        let mut members: Vec<Vec<u32>> = size.iter().map(|&n| Vec::with_capacity(n)).collect();
        for (t, &s) in seg_of.iter().enumerate() {
            members[s as usize].push(t as u32);
        }
        let sums = segment_sums(d, area, &members, par);
        let nsum: Vec<[f64; 3]> = sums.iter().map(|x| x.0).collect();
        let moments: Vec<Moments> = sums.iter().map(|x| x.1).collect();
        let seg_area: Vec<f64> = sums.iter().map(|x| x.2).collect();
        let seg_sign: Vec<f64> = sums.iter().map(|x| x.3).collect();
        drop(sums);
        let remap: Vec<u32> = (0..nseg as u32).collect();
        let absorbed = vec![false; nseg];
        Fragments { size, members, nsum, moments, seg_area, seg_sign, remap, absorbed, merged_fragments: 0 }
    }

    /// The segments sharing edges with fragment `s` (triangles `frag`) across smooth
    /// edges (any edges if `unreliable`), with the number of such edges: curved
    /// first, then by most edges, then by id.
    fn candidates(&self, est: &Estimates, seg_of: &[u32], kinds: &[bool], s: usize, frag: &[u32], unreliable: bool) -> Vec<(u32, usize)> {
        let topo = &est.topology;
        let remap = &self.remap;
        let mut count: FastMap<u32, usize> = FastMap::default();
        for &t in frag {
            for k in 0..3 {
                let u = topo.adjacent[t as usize][k];
                if u == NO_TRIANGLE || (topo.edge_kind[t as usize][k] != EdgeKind::Smooth && !unreliable) {
                    continue;
                }
                let o = find(remap, seg_of[u as usize]);
                if o != s as u32 {
                    *count.entry(o).or_insert(0) += 1;
                }
            }
        }
        let mut cands: Vec<(u32, usize)> = count.into_iter().collect();
        cands.sort_by_key(|&(o, c)| (kinds[o as usize], std::cmp::Reverse(c), o));
        cands
    }

    /// Whether fragment `s` (triangles `frag`) fits neighbour `o`: its normals within
    /// twice the planar angle of a planar face's normal; for a curved neighbour, within
    /// γ₀ + margin of the union's frame axis (and the neighbour's too, unless the
    /// fragment is too small to move it), and not across an inflection generator.
    fn fits(&self, d: &TriData, kinds: &[bool], s: usize, o: usize, frag: &[u32], rules: &Rules) -> bool {
        let (size, nsum, moments, seg_area, seg_sign, members) = (&self.size, &self.nsum, &self.moments, &self.seg_area, &self.seg_sign, &self.members);
        let (cos_planar2, cos_merge, signs_reliable) = (rules.cos_planar2, rules.cos_merge, rules.signs_reliable);
        if kinds[o] {
            let Some(axis) = unit(nsum[o]) else { return false };
            frag.iter().all(|&t| dot(d.normal(t as usize), axis) >= cos_planar2)
        } else {
            // the union's frame axis must hold the fragment and (unless the
            // fragment is too small to move it) the neighbour
            let mut union = moments[o];
            union.merge(&moments[s]);
            let axis = union.axis();
            let check_o = seg_area[s] > 0.01 * seg_area[o];
            // a piece of fair size never merges across an inflection generator:
            // the union's t would turn back (small by area only means small
            // against the whole model, e.g. one narrow CAD face)
            let across_inflection = signs_reliable
                && size[s] >= rules.min_segment_triangles
                && seg_sign[s] * seg_sign[o] < 0.0
                && seg_sign[s].abs() > 0.5 * seg_area[s]
                && seg_sign[o].abs() > 0.5 * seg_area[o];
            !across_inflection
                && frag.iter().all(|&t| d.within(t as usize, axis, cos_merge))
                && (!check_o || all_of(&members[o], |t| d.within(t, axis, cos_merge)))
        }
    }

    /// Merges fragment `s` (triangles `frag`) into segment `o`.
    fn absorb(&mut self, s: usize, o: usize, frag: &[u32]) {
        self.remap[s] = o as u32;
        self.absorbed[o] = true;
        self.nsum[o] = add(self.nsum[o], self.nsum[s]);
        let ms = self.moments[s];
        self.moments[o].merge(&ms);
        self.seg_area[o] += self.seg_area[s];
        self.seg_sign[o] += self.seg_sign[s];
        self.members[o].extend_from_slice(frag);
        self.merged_fragments += 1;
    }
}

/// Per segment (`members`, each in index order): Σ A n, the moments, the area and
/// the area-weighted curvature sign.
fn segment_sums(d: &TriData, area: &[f64], members: &[Vec<u32>], par: bool) -> Vec<([f64; 3], Moments, f64, f64)> {
    // per segment, over its triangles in index order: Σ A n, the moments, the
    // area and the area-weighted curvature sign across the rulings (an inflection
    // between two pieces shows as opposite signs); segments are independent
    let sums_of = |tris: &Vec<u32>| {
        let (mut n, mut m, mut a, mut sg) = ([0.0; 3], Moments::default(), 0.0, 0.0);
        for &t in tris {
            let t = t as usize;
            n = add(n, scale(d.normal(t), area[t]));
            d.add_moments(&mut m, t);
            a += area[t];
            sg += area[t] * d.sign(t) as f64;
        }
        (n, m, a, sg)
    };
    // a large segment's sums in two halves at once: each sum still adds its
    // terms in the same order
    let sums_of_large = |tris: &Vec<u32>| {
        let (first, rows12) = rayon::join(
            || {
                let (mut n, mut a, mut sg) = ([0.0; 3], 0.0, 0.0);
                for &t in tris {
                    let t = t as usize;
                    n = add(n, scale(d.normal(t), area[t]));
                    a += area[t];
                    sg += area[t] * d.sign(t) as f64;
                }
                (n, a, sg)
            },
            || {
                let mut m = Moments::default();
                for &t in tris {
                    let t = t as usize;
                    d.add_moments_with(&mut m, t, area[t]);
                }
                m
            },
        );
        let ((n, a, sg), m) = (first, rows12);
        (n, m, a, sg)
    };
    if par {
        members.par_iter().with_max_len(1).map(|tris| if tris.len() >= PARALLEL_TRIANGLES / 2 { sums_of_large(tris) } else { sums_of(tris) }).collect()
    } else {
        members.iter().map(sums_of).collect()
    }
}

/// What the compaction leaves, per final segment.
pub(super) struct Compacted {
    /// whether it is planar
    pub(super) planar_of: Vec<bool>,
    /// its triangles in index order
    pub(super) tris_of: Vec<Vec<u32>>,
    /// its corner normals' moments as a pass over its triangles sums them, where known
    pub(super) moments_of: Vec<Option<Moments>>,
}

/// Stage 5: numbers the segments in use densely, planar faces first, then curved
/// pieces, in creation order; renumbers `seg_of` in place.
pub(super) fn compact(par: bool, seg_of: &mut [u32], kinds: &[bool], merged: Merged) -> Compacted {
    let Merged { kept_moments, unmerged_members, .. } = merged;
    let nseg = kinds.len();
    let used: Vec<bool> = match &unmerged_members {
        Some(members) => members.iter().map(|m| !m.is_empty()).collect(),
        None => {
            let mut used = vec![false; nseg];
            for &s in seg_of.iter() {
                used[s as usize] = true;
            }
            used
        }
    };
    let mut new_id = vec![UNSET; nseg];
    let mut next = 0u32;
    for pass_planar in [true, false] {
        for s in 0..nseg {
            if used[s] && kinds[s] == pass_planar {
                new_id[s] = next;
                next += 1;
            }
        }
    }
    if par {
        seg_of.par_iter_mut().with_min_len(4096).for_each(|s| *s = new_id[*s as usize]);
    } else {
        for s in seg_of.iter_mut() {
            *s = new_id[*s as usize];
        }
    }
    let mut planar_of = vec![false; next as usize];
    for s in 0..nseg {
        if new_id[s] != UNSET {
            planar_of[new_id[s] as usize] = kinds[s];
        }
    }
    let mut tris_of: Vec<Vec<u32>> = vec![Vec::new(); next as usize];
    match unmerged_members {
        // the same lists, as the compaction renumbers them
        Some(members) => {
            for (s, m) in members.into_iter().enumerate() {
                if new_id[s] != UNSET {
                    tris_of[new_id[s] as usize] = m;
                }
            }
        }
        None => {
            for (t, &s) in seg_of.iter().enumerate() {
                tris_of[s as usize].push(t as u32);
            }
        }
    }
    let mut moments_of = vec![None; next as usize];
    for (s, m) in kept_moments.into_iter().enumerate() {
        if new_id[s] != UNSET {
            moments_of[new_id[s] as usize] = m;
        }
    }
    Compacted { planar_of, tris_of, moments_of }
}
