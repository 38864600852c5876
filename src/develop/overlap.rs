//! Overlaps of flat patterns, and splitting a development along rulings until its
//! pieces no longer overlap themselves.
use super::geom2::{bounds, dist2, dist_to_boundary, interior_point, point_in_polygon, proper_intersection, Rigid2};
use super::ruled::Development;
use crate::error::{Error, Result};
use crate::pattern::FlatPattern;
use std::collections::{HashMap, HashSet};

/// What kind of overlap was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum OverlapKind {
    /// an outline crosses itself
    SelfIntersection,
    /// the outlines of two pieces cross
    Crossing,
    /// a piece lies (partly) inside another one without crossing edges being found
    Containment,
}

/// An overlap in a flat pattern: the sheet would have to be in two places at once.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Overlap {
    /// index of the first piece
    pub piece_a: usize,
    /// index of the second piece (equal to `piece_a` for a self-intersection)
    pub piece_b: usize,
    /// a point of the overlap (a crossing point, or a point inside both)
    pub at: [f64; 2],
    /// the kind
    pub kind: OverlapKind,
}

type Seg = ([f64; 2], [f64; 2]);

/// True if the segments `pq` and `rs` cross by more than `tol`: each one's end points
/// lie more than `tol` from the other's line, on opposite sides. Nearly collinear
/// edges that run along each other (two joined pieces' shared edge written with
/// rounding of 1e-10) cross at some point by the sign test alone, however small the
/// angle; they only touch.
fn crosses_by(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2], tol: f64) -> bool {
    let side = |a: [f64; 2], b: [f64; 2], x: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = (dx * dx + dy * dy).sqrt().max(1e-300);
        (dx * (x[1] - a[1]) - dy * (x[0] - a[0])) / l
    };
    let (a, b) = (side(p, q, r), side(p, q, s));
    let (c, d) = (side(r, s, p), side(r, s, q));
    a.abs() > tol && b.abs() > tol && c.abs() > tol && d.abs() > tol && (a > 0.0) != (b > 0.0) && (c > 0.0) != (d > 0.0)
}

/// Calls `f(i, j)` (i < j) for every pair of segments whose bounding boxes share a
/// cell of a uniform grid (each pair once).
fn candidate_pairs<F: FnMut(usize, usize)>(segs: &[Seg], mut f: F) {
    let n = segs.len();
    if n < 2 {
        return;
    }
    let (lo, hi) = bounds(segs.iter().flat_map(|(a, b)| [a, b]));
    let g = ((n as f64).sqrt().ceil() as usize).clamp(1, 1024);
    let w = [(hi[0] - lo[0]).max(1e-300) / g as f64, (hi[1] - lo[1]).max(1e-300) / g as f64];
    let cell = |p: f64, k: usize| (((p - lo[k]) / w[k]).floor().max(0.0) as usize).min(g - 1);
    let mut grid: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (i, (a, b)) in segs.iter().enumerate() {
        let (c0, c1) = (cell(a[0].min(b[0]), 0), cell(a[0].max(b[0]), 0));
        let (r0, r1) = (cell(a[1].min(b[1]), 1), cell(a[1].max(b[1]), 1));
        for cx in c0..=c1 {
            for cy in r0..=r1 {
                grid.entry((cx, cy)).or_default().push(i);
            }
        }
    }
    let mut seen = HashSet::new();
    for list in grid.values() {
        for (k, &i) in list.iter().enumerate() {
            for &j in &list[k + 1..] {
                let key = (i.min(j), i.max(j));
                if seen.insert(key) {
                    f(key.0, key.1);
                }
            }
        }
    }
}

fn edges(p: &[[f64; 2]]) -> Vec<Seg> {
    (0..p.len()).map(|i| (p[i], p[(i + 1) % p.len()])).collect()
}

/// Points where a closed outline crosses itself (non-adjacent edges intersecting
/// in their interiors); touching at vertices and collinear contact are not counted.
/// `tol` (model units) is the size below which a crossing is ignored as rounding.
pub fn self_intersections(outline: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
    let segs = edges(outline);
    let n = segs.len();
    let mut out = Vec::new();
    candidate_pairs(&segs, |i, j| {
        if j == i + 1 || (i == 0 && j == n - 1) {
            return;
        }
        let (a, b) = segs[i];
        let (c, d) = segs[j];
        let eps = tol / dist2(a, b).min(dist2(c, d)).max(1e-300);
        if let Some(p) = proper_intersection(a, b, c, d, eps.min(0.25)) {
            out.push(p);
        }
    });
    out
}

/// Whether two closed outlines overlap: crossing edges, or a point strictly inside
/// both (farther than `tol` from the boundaries). Outlines that only touch (share
/// an edge, as joined pieces do) do not overlap.
pub fn outlines_overlap(a: &[[f64; 2]], b: &[[f64; 2]], tol: f64) -> Option<([f64; 2], OverlapKind)> {
    let (la, ha) = bounds(a);
    let (lb, hb) = bounds(b);
    if la[0] > hb[0] + tol || lb[0] > ha[0] + tol || la[1] > hb[1] + tol || lb[1] > ha[1] + tol {
        return None;
    }
    let mut segs = edges(a);
    let na = segs.len();
    segs.extend(edges(b));
    let mut hit = None;
    candidate_pairs(&segs, |i, j| {
        if hit.is_some() || (i < na) == (j < na) {
            return;
        }
        let (p, q) = segs[i];
        let (r, s) = segs[j];
        let eps = tol / dist2(p, q).min(dist2(r, s)).max(1e-300);
        if let Some(x) = proper_intersection(p, q, r, s, eps.min(0.25)) {
            if crosses_by(p, q, r, s, tol) {
                hit = Some(x);
            }
        }
    });
    if let Some(x) = hit {
        return Some((x, OverlapKind::Crossing));
    }
    let strictly_inside = |poly: &[[f64; 2]], q: [f64; 2]| point_in_polygon(poly, q) && dist_to_boundary(poly, q) > tol;
    for (p, q) in [(a, b), (b, a)] {
        if let Some(ip) = interior_point(p) {
            if strictly_inside(q, ip) {
                return Some((ip, OverlapKind::Containment));
            }
        }
        let step = (p.len() / 200).max(1);
        for i in (0..p.len()).step_by(step) {
            let (u, v) = (p[i], p[(i + 1) % p.len()]);
            for x in [u, [0.5 * (u[0] + v[0]), 0.5 * (u[1] + v[1])]] {
                if strictly_inside(q, x) {
                    return Some((x, OverlapKind::Containment));
                }
            }
        }
    }
    None
}

/// All overlaps of a pattern: self-intersections of each outline and overlaps
/// between pairs of pieces (tolerance 1e-9 of the pattern's size).
pub fn find_overlaps(pattern: &FlatPattern) -> Vec<Overlap> {
    let (lo, hi) = bounds(pattern.pieces.iter().flat_map(|p| p.outline.iter()));
    let tol = 1e-9 * dist2(lo, hi);
    let mut out = Vec::new();
    for (i, p) in pattern.pieces.iter().enumerate() {
        for at in self_intersections(&p.outline, tol) {
            out.push(Overlap { piece_a: i, piece_b: i, at, kind: OverlapKind::SelfIntersection });
        }
    }
    for i in 0..pattern.pieces.len() {
        for j in i + 1..pattern.pieces.len() {
            if let Some((at, kind)) = outlines_overlap(&pattern.pieces[i].outline, &pattern.pieces[j].outline, tol) {
                out.push(Overlap { piece_a: i, piece_b: j, at, kind });
            }
        }
    }
    out
}

impl Development {
    /// Splits the region along rulings (`t = const`, halving the t-range) until no
    /// piece's outline crosses itself, or `max_pieces` is reached; the pieces are
    /// then laid out side by side along `+u` (each keeps its own placement, so
    /// [`Development::uv_of`] and the inverse map stay valid per piece).
    ///
    /// # Errors
    /// [`Error::Geometry`] if the development folds (the curve of regression
    /// crosses the region): a fold runs across the rulings and cutting along
    /// rulings cannot remove it.
    pub fn split_at_overlaps(&self, max_pieces: usize) -> Result<Vec<Development>> {
        if self.folds() {
            return Err(Error::Geometry("the curve of regression crosses the region: the development folds along it and cannot be split along rulings".into()));
        }
        let tol = 1e-9 * self.flat_size();
        let mut done: Vec<Development> = Vec::new();
        let mut work = vec![self.region().clone()];
        while let Some(r) = work.pop() {
            let d = self.with_region(r.clone())?;
            if self_intersections(&d.outline(), tol).is_empty() || done.len() + work.len() + 2 > max_pieces.max(1) {
                done.push(d);
                continue;
            }
            let (t0, t1) = r.t_range();
            let tc = (0..32)
                .map(|k| 0.5 * (t0 + t1) + (t1 - t0) / 64.0 * if k % 2 == 0 { (k / 2) as f64 } else { -((k / 2 + 1) as f64) })
                .find(|tc| {
                    r.holes().iter().all(|h| {
                        let (lo, hi) = bounds(h);
                        *tc < lo[0] || *tc > hi[0]
                    })
                })
                .unwrap_or(0.5 * (t0 + t1));
            match r.split_at_t(tc) {
                (Some(left), Some(right)) => {
                    work.push(right);
                    work.push(left);
                }
                _ => done.push(d),
            }
        }
        done.sort_by(|a, b| a.region().t_range().0.total_cmp(&b.region().t_range().0));
        let gap = 0.05 * self.flat_size();
        let mut cursor: Option<(f64, f64)> = None;
        for d in done.iter_mut() {
            let (lo, hi) = bounds(&d.outline());
            let shift = match cursor {
                None => [0.0, 0.0],
                Some((u, v)) => [u + gap - lo[0], v - lo[1]],
            };
            d.set_placement(d.placement().then(&Rigid2::translation(shift)));
            let v0 = cursor.map_or(lo[1], |c| c.1);
            cursor = Some((hi[0] + shift[0], v0));
        }
        Ok(done)
    }
}
