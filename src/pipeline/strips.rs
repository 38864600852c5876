//! Twisted ruled CAD faces (a sheet-metal part's cut walls across a bend) cut along
//! their rulings into strips, each planar within the tolerance, with outlines on the
//! face's own edges ([`twisted_face_strips`], [`strip_outlines`]).
use super::planar::principal_axis;
use super::run::{boundary_loops, SegmentSamples};
use crate::dual::{cross3, dot3, norm3, sub3};

/// Share of the fit tolerance a strip of a twisted ruled face is cut to (its
/// estimated distance from a developable, [`crate::ruled_face::RuledPatchSurface::strip_breaks`]):
/// the estimate is first order, and the fit adds its own error.
const TWISTED_STRIP_SHARE: f64 = 0.35;

/// Most strips one twisted face is cut into.
const TWISTED_MAX_STRIPS: usize = 256;

/// Share of the tolerance a twisted face's strip may leave its plane by (the
/// samples' principal plane, the planar fit's) before it is cut again
/// ([`twisted_face_strips`]).
const TWISTED_STRIP_PLANE_SHARE: f64 = 0.8;

/// Rounds of cutting strips that leave their plane again at their middle.
const STRIP_SPLIT_ROUNDS: usize = 6;

/// A CAD face stored as a ruled patch that is not developable as stored (a cut wall
/// of bent sheet metal: rulings across the sheet, the tangent plane turning along
/// them like a helicoid's), cut along its rulings into strips each estimated within
/// [`TWISTED_STRIP_SHARE`] of the tolerance from a developable, to be fitted one by
/// one. A twisted strip of width `w` and length `L` is at best ≈ `θL/8` from a
/// developable (`θ` the turn of the tangent plane along a ruling), so no single
/// surface fits a long wall, and shorter strips fit in proportion.
///
/// The cuts run along the sampling grid's columns nearest to the estimated
/// breaks (`t` = const: rulings), so that each strip's outline is straight there.
/// `None` when one strip is enough, the patch is closed in `t`, or the samples'
/// parameters are missing.
///
/// `outer`, the face's one boundary loop sampled along its edges, gives each strip
/// its outline ([`strip_outlines`]); without it (or where it cannot be cut) the
/// strips' outlines are their triangles'.
pub(super) fn twisted_face_strips(
    seg: &SegmentSamples,
    stored: &crate::ruled_face::StoredRuled,
    uvs: &[[f64; 2]],
    outer: Option<&[[f64; 3]]>,
    tol: f64,
) -> Option<Vec<SegmentSamples>> {
    use crate::ruled_face::RuledPatchSurface;
    let surface = RuledPatchSurface::new(stored.patch.clone(), false).ok()?;
    let (d0, d1) = stored.patch.t_domain();
    let size = stored.patch.size();
    if norm3(sub3(surface.point(0.5, d0), surface.point(0.5, d1))) <= 1e-9 * size {
        return None;
    }
    let t_of: Vec<f64> = seg.source_vertex.iter().map(|&v| uvs.get(v as usize).map_or(f64::NAN, |uv| stored.st_of_uv(*uv)[1])).collect();
    if t_of.iter().any(|t| !t.is_finite()) || seg.triangles.is_empty() {
        return None;
    }
    let (lo, hi) = t_of.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| (a.min(t), b.max(t)));
    let breaks = surface.strip_breaks(lo, hi, TWISTED_STRIP_SHARE * tol, TWISTED_MAX_STRIPS);
    if breaks.len() <= 2 {
        return None;
    }
    // each break moved to the nearest column of samples (distinct t values)
    let mut columns = t_of.clone();
    columns.sort_by(f64::total_cmp);
    let eps = 1e-9 * (hi - lo);
    columns.dedup_by(|a, b| (*a - *b).abs() <= eps);
    let mut cuts: Vec<f64> = breaks[1..breaks.len() - 1]
        .iter()
        .filter_map(|&b| {
            let i = columns.partition_point(|&c| c < b);
            let near = [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|j| columns.get(j).copied())
                .min_by(|x, y| (x - b).abs().total_cmp(&(y - b).abs()))?;
            (near > lo + eps && near < hi - eps).then_some(near)
        })
        .collect();
    cuts.dedup_by(|a, b| (*a - *b).abs() <= eps);
    if cuts.is_empty() {
        return None;
    }
    // a triangle goes to the strip of its centroid's t
    let strip_triangles = |cuts: &[f64]| -> Vec<Vec<[u32; 3]>> {
        let mut tris: Vec<Vec<[u32; 3]>> = vec![Vec::new(); cuts.len() + 1];
        for t in &seg.triangles {
            let c = (t_of[t[0] as usize] + t_of[t[1] as usize] + t_of[t[2] as usize]) / 3.0;
            tris[cuts.partition_point(|&x| x < c)].push(*t);
        }
        tris
    };
    // how far a strip's samples lie from their principal plane (the planar fit's)
    let plane_offset = |ts: &[[u32; 3]]| {
        let mut pts: Vec<[f64; 3]> = ts.iter().flatten().map(|&v| seg.points[v as usize]).collect();
        pts.sort_by(|a, b| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));
        pts.dedup();
        let (c, nrm) = principal_axis(&pts, false);
        pts.iter().map(|p| dot3(sub3(p, c), nrm).abs()).fold(0.0, f64::max)
    };
    // a strip whose samples leave their plane by more than the share of the
    // tolerance (the wall also bends along its length: a strip of length L on a
    // wall of normal curvature κ along it is κL²/8 off its chord's plane) is cut
    // again at its middle column, while it has one
    for _ in 0..STRIP_SPLIT_ROUNDS {
        let tris = strip_triangles(&cuts);
        let mut more = Vec::new();
        for (k, ts) in tris.iter().enumerate() {
            if plane_offset(ts) <= TWISTED_STRIP_PLANE_SHARE * tol {
                continue;
            }
            let (a, b) = (if k == 0 { lo } else { cuts[k - 1] }, if k == cuts.len() { hi } else { cuts[k] });
            let mid = 0.5 * (a + b);
            let i = columns.partition_point(|&x| x < mid);
            if let Some(&m) = [i.checked_sub(1), Some(i)]
                .iter()
                .flatten()
                .filter_map(|&j| columns.get(j))
                .filter(|&&x| x > a + eps && x < b - eps)
                .min_by(|x, y| (*x - mid).abs().total_cmp(&(*y - mid).abs()))
            {
                more.push(m);
            }
        }
        if more.is_empty() || cuts.len() + more.len() + 1 > TWISTED_MAX_STRIPS {
            break;
        }
        cuts.extend(more);
        cuts.sort_by(f64::total_cmp);
    }
    let tris = strip_triangles(&cuts);
    let n = tris.len();
    let outlines = outer.and_then(|l| strip_outlines(&surface, l, &cuts)).filter(|o| o.len() == n);
    // strips the sampling cannot cut short enough (a broad twisted face, not a thin
    // wall): the face is fitted whole, and refused with its own reason
    if tris.iter().any(|ts| ts.is_empty() || plane_offset(ts) > tol) {
        return None;
    }
    let strips = tris
        .into_iter()
        .enumerate()
        .map(|(i, ts)| {
            let mut local = vec![u32::MAX; seg.points.len()];
            let mut out = SegmentSamples {
                name: format!("{} strip {}/{n}", seg.name, i + 1),
                planar: true,
                points: Vec::new(),
                normals: Vec::new(),
                weights: Vec::new(),
                triangles: Vec::with_capacity(ts.len()),
                boundary: Vec::new(),
                source_vertex: Vec::new(),
                circular: None,
                ruled: None,
                strip: Some(outlines.as_ref().map_or_else(Vec::new, |o| o[i].clone())),
                apex: None,
            };
            for t in &ts {
                let l = t.map(|v| {
                    let v = v as usize;
                    if local[v] == u32::MAX {
                        local[v] = out.points.len() as u32;
                        out.points.push(seg.points[v]);
                        out.normals.push(seg.normals[v]);
                        out.weights.push(0.0);
                        out.source_vertex.push(seg.source_vertex[v]);
                    }
                    local[v]
                });
                // vertex weights: a third of each triangle's area
                let [a, b, c] = l.map(|v| out.points[v as usize]);
                let area = 0.5 * norm3(cross3(sub3(b, a), sub3(c, a)));
                for v in l {
                    out.weights[v as usize] += area / 3.0;
                }
                out.triangles.push(l);
            }
            out.boundary = boundary_loops(&out.triangles);
            out
        })
        .collect();
    Some(strips)
}

/// The outlines of a twisted face's strips between the rulings `t = cuts[j]`
/// (increasing) from the face's boundary loop `outer` (its edges' samples): each cut
/// meets the loop twice (once on each side curve), at the samples whose `t` is
/// nearest; a strip is the two runs of the loop between its cuts' samples, closed by
/// the straight lines between the two samples of each cut. The strips' outlines are
/// then made of the edges' own samples, and two strips share the line between.
/// `None` when a cut does not cross the loop exactly twice, or two cuts fall on one
/// sample.
pub(super) fn strip_outlines(surface: &crate::ruled_face::RuledPatchSurface, outer: &[[f64; 3]], cuts: &[f64]) -> Option<Vec<Vec<[f64; 3]>>> {
    let n = outer.len();
    if n < 4 || cuts.is_empty() {
        return None;
    }
    let t: Vec<f64> = outer.iter().map(|p| surface.project_global(p).0[1]).collect();
    // the two marks (loop indices) of each cut
    let mut marks: Vec<(usize, usize)> = Vec::with_capacity(2 * cuts.len());
    for (j, &c) in cuts.iter().enumerate() {
        let mut hits = Vec::new();
        for i in 0..n {
            let (a, b) = (t[i] - c, t[(i + 1) % n] - c);
            // a crossing on the segment (i, i + 1), counted once where it is a sample
            if (a < 0.0 && b >= 0.0) || (a >= 0.0 && b < 0.0) {
                hits.push(if a.abs() <= b.abs() { i } else { (i + 1) % n });
            }
        }
        if hits.len() != 2 || hits[0] == hits[1] {
            return None;
        }
        marks.extend(hits.into_iter().map(|i| (i, j)));
    }
    marks.sort_unstable();
    if marks.windows(2).any(|w| w[0].0 == w[1].0) || marks.len() < 2 {
        return None;
    }
    // the loop's runs between consecutive marks, each from the mark of one cut to
    // the mark of the next; strips by the pair of cuts at their ends
    let run = |from: usize, to: usize| -> Vec<[f64; 3]> {
        let len = (to + n - from) % n;
        (0..=len).map(|k| outer[(from + k) % n]).collect()
    };
    let m = marks.len();
    let mut by_pair: std::collections::BTreeMap<(usize, usize), Vec<Vec<[f64; 3]>>> = std::collections::BTreeMap::new();
    for k in 0..m {
        let ((from, ja), (to, jb)) = (marks[k], marks[(k + 1) % m]);
        by_pair.entry((ja.min(jb), ja.max(jb))).or_default().push(run(from, to));
    }
    // strips in order of t: before the first cut (both ends on cut 0), between cuts
    // j and j + 1, after the last
    let mut out = Vec::with_capacity(cuts.len() + 1);
    let last = cuts.len() - 1;
    let mut keys: Vec<(usize, usize)> = vec![(0, 0)];
    keys.extend((0..last).map(|j| (j, j + 1)));
    keys.push((last, last));
    if cuts.len() == 1 {
        // both end strips are runs from cut 0's mark to the other: told apart by t
        let runs = by_pair.remove(&(0, 0))?;
        let [a, b] = <[Vec<[f64; 3]>; 2]>::try_from(runs).ok()?;
        let mean = |r: &[[f64; 3]]| r.iter().map(|p| surface.project_global(p).0[1]).sum::<f64>() / r.len() as f64;
        let (lo, hi) = if mean(&a) <= mean(&b) { (a, b) } else { (b, a) };
        return Some(vec![lo, hi]);
    }
    for key in keys {
        let runs = by_pair.remove(&key)?;
        let outline: Vec<[f64; 3]> = match runs.len() {
            // an end strip: the run from one mark of the cut to the other
            1 if key.0 == key.1 => runs.into_iter().next()?,
            // the two runs, each ending where the other starts across a cut
            2 if key.0 != key.1 => {
                let mut o = runs[0].clone();
                o.extend(runs[1].iter().copied());
                o
            }
            _ => return None,
        };
        if outline.len() < 3 {
            return None;
        }
        out.push(outline);
    }
    by_pair.is_empty().then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_outlines_are_the_loop_between_cuts_closed_by_lines_between_samples() {
        // the flat patch S(s, t) = (10 t, s, 0) and its boundary loop, sampled at
        // x = 0, 1, …, 10 along both sides and at the middle of both ends
        let patch = crate::patch::RuledPatch {
            degree: 1,
            knots: vec![0.0, 0.0, 1.0, 1.0],
            poles_a: vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]],
            poles_b: vec![[0.0, 1.0, 0.0], [10.0, 1.0, 0.0]],
        };
        let surface = crate::ruled_face::RuledPatchSurface::new(patch, false).unwrap();
        let mut outer: Vec<[f64; 3]> = (0..=10).map(|i| [i as f64, 0.0, 0.0]).collect();
        outer.push([10.0, 0.5, 0.0]);
        outer.extend((0..=10).rev().map(|i| [i as f64, 1.0, 0.0]));
        outer.push([0.0, 0.5, 0.0]);
        let strips = strip_outlines(&surface, &outer, &[0.3, 0.62]).unwrap();
        assert_eq!(strips.len(), 3);
        let x_range = |o: &[[f64; 3]]| o.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
        // in order of t, each from cut to cut at the samples nearest the cuts
        assert_eq!(x_range(&strips[0]), (0.0, 3.0));
        assert_eq!(x_range(&strips[1]), (3.0, 6.0));
        assert_eq!(x_range(&strips[2]), (6.0, 10.0));
        // every sample of the loop is in a strip; neighbours share the two samples
        // of their cut (the line between them) and nothing else
        for p in &outer {
            assert!(strips.iter().any(|o| o.contains(p)), "{p:?}");
        }
        let shared = |a: &[[f64; 3]], b: &[[f64; 3]]| a.iter().filter(|p| b.contains(p)).copied().collect::<Vec<_>>();
        let mut cut = shared(&strips[0], &strips[1]);
        cut.sort_by(|a, b| a[1].total_cmp(&b[1]));
        assert_eq!(cut, [[3.0, 0.0, 0.0], [3.0, 1.0, 0.0]]);
        assert_eq!(shared(&strips[1], &strips[2]).len(), 2);
        assert!(shared(&strips[0], &strips[2]).is_empty());
        // a strip runs round its area once: 8 samples for the middle one
        assert_eq!(strips[1].len(), 8);
        // a cut outside the face crosses the loop nowhere
        assert!(strip_outlines(&surface, &outer, &[1.5]).is_none());
    }
}
