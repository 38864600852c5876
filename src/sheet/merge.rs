//! One sheet from several solids: a part modelled leg / bend / leg (or a sheet-metal
//! body exported as several solids) is one sheet when its solids touch face to face.
//!
//! Two solids touch where a planar face of one lies on a planar face of the other
//! with opposite normals and the same boundary (the cut at a tangent line between a
//! flat and its bend), and they continue one sheet where that face is a thickness
//! face of both (a cut of width `T` across the sheet, not a skin: a plate laid on
//! another is two sheets). [`merge_touching_solids`] joins such solids into one: the two
//! touching faces, which are inside the merged solid, are left out, and the faces
//! that met them along their boundary become neighbours across the cut (the skin of
//! a leg and the skin of its bend share the tangent line), as they would be in a
//! solid modelled in one piece. Solids that overlap or touch along part of a face
//! only are left as they are.
use super::{dot, sub};
use crate::cad::{CadModel, SurfaceKind};
use crate::geom::dist;

/// The faces of `model` after merging the solids that touch face to face where
/// `continues(a, b)` says the touching faces `a` and `b` (indices into
/// `model.faces`) continue one sheet, and a note per merge. Face indices change (the
/// touching faces go); each face's `solid` is renumbered to stay consecutive, in the
/// order of the solids' first faces.
pub fn merge_touching_solids(model: &CadModel, continues: impl Fn(usize, usize) -> bool) -> (CadModel, Vec<String>) {
    let n = model.faces.len();
    let size = model.bbox().map(|(lo, hi)| ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()).unwrap_or(1.0);
    let eps = 1e-7 * size.max(f64::MIN_POSITIVE);
    // touching planar faces of different solids
    let mut touching: Vec<(usize, usize)> = Vec::new();
    for a in 0..n {
        let SurfaceKind::Plane { origin: oa, normal: na } = &model.faces[a].kind else { continue };
        for b in a + 1..n {
            let (fa, fb) = (&model.faces[a], &model.faces[b]);
            if fa.solid == fb.solid {
                continue;
            }
            let SurfaceKind::Plane { normal: nb, origin: ob } = &fb.kind else { continue };
            let opposite = dot(na, nb) < -1.0 + 1e-9;
            let coplanar = dot(na, sub(ob, oa)).abs() <= eps;
            if opposite && coplanar && same_boundary(&fa.boundary, &fb.boundary, eps) && continues(a, b) {
                touching.push((a, b));
            }
        }
    }
    if touching.is_empty() {
        return (model.clone(), Vec::new());
    }
    // solids joined through their touching faces
    let solid_count = model.faces.iter().map(|f| f.solid + 1).max().unwrap_or(0);
    let mut parent: Vec<usize> = (0..solid_count).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for &(a, b) in &touching {
        let (ra, rb) = (root(&mut parent, model.faces[a].solid), root(&mut parent, model.faces[b].solid));
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi] = lo;
    }
    let gone: std::collections::HashSet<usize> = touching.iter().flat_map(|&(a, b)| [a, b]).collect();
    // new face indices, new solid numbers (consecutive, in order of first face)
    let mut new_index = vec![usize::MAX; n];
    let mut renumber: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    let mut faces = Vec::with_capacity(n - gone.len());
    for (i, f) in model.faces.iter().enumerate() {
        if gone.contains(&i) {
            continue;
        }
        new_index[i] = faces.len();
        let r = root(&mut parent, f.solid);
        let next = renumber.len();
        let s = *renumber.entry(r).or_insert(next);
        let mut g = f.clone();
        g.solid = s;
        faces.push(g);
    }
    // neighbours: the old ones that remain, plus the faces across each cut that met
    // the two touching faces along one edge
    for (i, f) in model.faces.iter().enumerate() {
        if new_index[i] == usize::MAX {
            continue;
        }
        let mut nb: Vec<usize> = f.neighbours.iter().filter_map(|&j| (new_index[j] != usize::MAX).then_some(new_index[j])).collect();
        for &(a, b) in &touching {
            for (own, other) in [(a, b), (b, a)] {
                if !f.neighbours.contains(&own) {
                    continue;
                }
                for &g in &model.faces[other].neighbours {
                    if new_index[g] != usize::MAX && share_an_edge(&f.boundary, &model.faces[g].boundary, eps) {
                        nb.push(new_index[g]);
                    }
                }
            }
        }
        nb.sort_unstable();
        nb.dedup();
        nb.retain(|&j| j != new_index[i]);
        faces[new_index[i]].neighbours = nb;
    }
    let mut notes = Vec::new();
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = std::collections::BTreeMap::new();
    for s in 0..solid_count {
        let r = root(&mut parent, s);
        groups.entry(r).or_default().push(s);
    }
    for members in groups.values().filter(|m| m.len() > 1) {
        let cuts = touching.iter().filter(|&&(a, _)| members.contains(&model.faces[a].solid)).count();
        notes.push(format!(
            "solids {} touch face to face ({cuts} shared face(s): {}) and are unfolded as one sheet",
            members.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", "),
            touching
                .iter()
                .filter(|&&(a, _)| members.contains(&model.faces[a].solid))
                .map(|&(a, b)| format!("{} = {}", model.faces[a].id, model.faces[b].id))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let mut merged = model.clone();
    merged.faces = faces;
    (merged, notes)
}

/// Whether two faces' boundary loops are the same curves: every sample of each lies
/// on the other's loops (within `eps`), and their lengths agree.
fn same_boundary(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>], eps: f64) -> bool {
    let len = |ls: &[Vec<[f64; 3]>]| ls.iter().map(|l| loop_segments(l).map(|(p, q)| dist(p, q)).sum::<f64>()).sum::<f64>();
    let (la, lb) = (len(a), len(b));
    if a.len() != b.len() || la <= 0.0 || (la - lb).abs() > 1e-6 * la.max(lb) {
        return false;
    }
    let on = |p: &[f64; 3], ls: &[Vec<[f64; 3]>]| ls.iter().any(|l| loop_segments(l).any(|(s, t)| point_segment(p, s, t) <= eps));
    a.iter().flatten().all(|p| on(p, b)) && b.iter().flatten().all(|p| on(p, a))
}

/// Whether two faces' boundaries run together along a stretch (two boundary samples
/// of one, apart by more than `eps`, lie on the other's boundary, and so does their
/// midpoint).
fn share_an_edge(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>], eps: f64) -> bool {
    let on = |p: &[f64; 3]| b.iter().any(|l| loop_segments(l).any(|(s, t)| point_segment(p, s, t) <= eps));
    a.iter().any(|l| {
        loop_segments(l).any(|(p, q)| {
            let mid = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]), 0.5 * (p[2] + q[2])];
            dist(p, q) > eps && on(p) && on(q) && on(&mid)
        })
    })
}

/// The segments of a closed loop (the last point joins the first).
fn loop_segments(l: &[[f64; 3]]) -> impl Iterator<Item = (&[f64; 3], &[f64; 3])> {
    (0..l.len()).map(move |i| (&l[i], &l[(i + 1) % l.len()]))
}

/// Distance from `p` to the segment `s`–`t`.
fn point_segment(p: &[f64; 3], s: &[f64; 3], t: &[f64; 3]) -> f64 {
    let d = sub(t, s);
    let dd = dot(d, d);
    let u = if dd > 0.0 { (dot(sub(p, s), d) / dd).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [s[0] + u * d[0], s[1] + u * d[1], s[2] + u * d[2]])
}
