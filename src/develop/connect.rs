//! Connected developments: pieces laid out as one flat pattern, joined along shared
//! rulings or straight edges; closed surfaces cut along a seam.
use super::geom2::{bounds, cross2, dist2, dist_point_segment, dot2, norm2, point_in_polygon, signed_area, sub2, Rigid2};
use super::overlap::{outlines_overlap, Overlap};
use super::planar::PlanarDevelopment;
use super::ruled::Development;
use super::surface::{norm, sub};
use super::{rel_err, DevelopReport};
use crate::error::{Error, Result};
use crate::mesh::LengthUnit;
use crate::pattern::{FlatPattern, FlatPiece, Marking, MarkingKind};
use std::collections::VecDeque;

/// One piece of a connected development.
#[derive(Clone, Debug)]
pub enum PieceDevelopment {
    /// a ruled developable (type (3) or any [`super::Ruled`])
    Ruled(Box<Development>),
    /// a planar face
    Planar(Box<PlanarDevelopment>),
    /// a circular cylinder or cone face, developed in closed form
    Circular(Box<super::circular::CircularDevelopment>),
}

impl From<Development> for PieceDevelopment {
    fn from(d: Development) -> Self {
        PieceDevelopment::Ruled(Box::new(d))
    }
}
impl From<super::circular::CircularDevelopment> for PieceDevelopment {
    fn from(d: super::circular::CircularDevelopment) -> Self {
        PieceDevelopment::Circular(Box::new(d))
    }
}
impl From<PlanarDevelopment> for PieceDevelopment {
    fn from(d: PlanarDevelopment) -> Self {
        PieceDevelopment::Planar(Box::new(d))
    }
}

impl PieceDevelopment {
    /// The flat point of a 3D point and the point's distance to the piece's surface.
    ///
    /// # Errors
    /// As [`Development::param_of_point`].
    pub fn flat_of_point(&self, p: &[f64; 3]) -> Result<([f64; 2], f64)> {
        match self {
            PieceDevelopment::Ruled(d) => d.flat_of_point(p),
            PieceDevelopment::Planar(d) => Ok(d.flat_of_point(p)),
            PieceDevelopment::Circular(d) => Ok(d.flat_of_point(p)),
        }
    }
    /// The 3D point of a flat point.
    ///
    /// # Errors
    /// As [`Development::param_of_flat`].
    pub fn point_of_flat(&self, uv: [f64; 2]) -> Result<[f64; 3]> {
        match self {
            PieceDevelopment::Ruled(d) => d.point_of_flat(uv),
            PieceDevelopment::Planar(d) => Ok(d.point_of_flat(uv)),
            PieceDevelopment::Circular(d) => Ok(d.point_of_flat(uv)),
        }
    }
    /// The unit normal of the piece's surface at the foot point of `p` (the side the
    /// pattern is seen from), or `None` where the surface has none.
    pub fn normal_at(&self, p: &[f64; 3]) -> Option<[f64; 3]> {
        let n = match self {
            PieceDevelopment::Ruled(d) => d.normal_at(p).ok()?,
            PieceDevelopment::Planar(d) => d.normal(),
            PieceDevelopment::Circular(d) => {
                let f = d.face();
                let [u, v] = f.params(p);
                let n = f.surface.normal(u, v);
                if f.same_sense {
                    n
                } else {
                    n.map(|x| -x)
                }
            }
        };
        let l = norm(n);
        (l > 0.0 && l.is_finite()).then(|| n.map(|x| x / l))
    }
    /// The flat piece in the current placement.
    pub fn flat_piece(&self) -> FlatPiece {
        match self {
            PieceDevelopment::Ruled(d) => d.flat_piece(),
            PieceDevelopment::Planar(d) => d.flat_piece(),
            PieceDevelopment::Circular(d) => d.flat_piece(),
        }
    }
    /// The placement.
    pub fn placement(&self) -> Rigid2 {
        match self {
            PieceDevelopment::Ruled(d) => d.placement(),
            PieceDevelopment::Planar(d) => d.placement(),
            PieceDevelopment::Circular(d) => d.placement(),
        }
    }
    /// Replaces the placement.
    pub fn set_placement(&mut self, m: Rigid2) {
        match self {
            PieceDevelopment::Ruled(d) => d.set_placement(m),
            PieceDevelopment::Planar(d) => d.set_placement(m),
            PieceDevelopment::Circular(d) => d.set_placement(m),
        }
    }
    /// The piece's isometry check.
    pub fn report(&self) -> DevelopReport {
        match self {
            PieceDevelopment::Ruled(d) => d.report(),
            PieceDevelopment::Planar(d) => d.report(),
            PieceDevelopment::Circular(d) => d.report(),
        }
    }
}

/// Two pieces share the 3D segment `p q` (a ruling, or a straight edge of a planar
/// face); both end points lie on both pieces.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Join {
    /// index of the first piece
    pub a: usize,
    /// index of the second piece
    pub b: usize,
    /// first end point (3D)
    pub p: [f64; 3],
    /// second end point (3D)
    pub q: [f64; 3],
    /// how the join's line is marked in the pattern: `None`, a fold line
    /// ([`FlatPiece::bend_lines`], layer `BEND`); or a marking of that kind (a
    /// [`MarkingKind::Seam`] between pieces of one smooth surface, a
    /// [`MarkingKind::BendZone`] where a flat meets a curved piece tangentially)
    pub marking: Option<MarkingKind>,
}

/// Options of [`connect`].
#[derive(Clone, Debug, PartialEq)]
pub struct ConnectOptions {
    /// unit of the pattern
    pub unit: LengthUnit,
    /// cut a join instead of making it when the piece would overlap the pieces
    /// already laid out
    pub split_on_overlap: bool,
    /// mark the joins as bend lines
    pub mark_joins: bool,
    /// gap between separate components (model units); default 5 % of the size
    pub gap: Option<f64>,
    /// matching tolerance of shared end points, relative to the pattern size
    pub match_tol: f64,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        Self { unit: LengthUnit::Unitless, split_on_overlap: true, mark_joins: true, gap: None, match_tol: 1e-7 }
    }
}

/// Why a join was not made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum SeamReason {
    /// the join closes a cycle (a closed surface): the pattern is cut here
    Cycle,
    /// making the join would overlap pieces already laid out
    Overlap,
}

/// A join that was cut: a seam of the flat pattern.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Seam {
    /// index of the join
    pub join: usize,
    /// why
    pub reason: SeamReason,
    /// 3D length of the seam
    pub length: f64,
}

/// What became of a join.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct JoinReport {
    /// index of the join
    pub join: usize,
    /// 3D length of the shared segment
    pub length_3d: f64,
    /// its flat length in piece `a` and in piece `b`
    pub length_flat: [f64; 2],
    /// distance of the end points from the two pieces' surfaces (largest)
    pub distance_to_pieces: f64,
    /// after placement, the largest distance between the two copies of an end point
    pub mismatch: f64,
    /// piece `b` had to be reflected (its normal disagreed with `a`'s)
    pub mirrored: bool,
    /// the outlines were merged into one
    pub merged: bool,
    /// `Some` if the join was cut
    pub seam: Option<SeamReason>,
}

/// A connected flat pattern.
#[derive(Clone, Debug)]
pub struct ConnectedPattern {
    /// the pieces, with their placements set
    pub pieces: Vec<PieceDevelopment>,
    /// the pattern: one flat piece per component (where outlines could be merged)
    pub pattern: FlatPattern,
    /// indices of the pieces of each component
    pub components: Vec<Vec<usize>>,
    /// one report per join that was not dropped (in join order; `join` names it)
    pub joins: Vec<JoinReport>,
    /// the joins that were cut
    pub seams: Vec<Seam>,
    /// the joins that could not be made at all, with the reason: bad piece
    /// indices, a degenerate segment, end points off a piece, or a segment that
    /// does not lie on a piece's outline. The other joins are made without them.
    pub dropped_joins: Vec<(usize, String)>,
}

impl ConnectedPattern {
    /// Combined isometry check of the pieces; the joins' flat lengths and
    /// mismatches count as length errors.
    pub fn report(&self) -> DevelopReport {
        self.report_from(&self.piece_reports())
    }
    /// Each piece's own isometry check (in piece order), on all cores.
    pub fn piece_reports(&self) -> Vec<DevelopReport> {
        use rayon::prelude::*;
        self.pieces.par_iter().map(|p| p.report()).collect()
    }
    /// [`Self::report`] from the pieces' reports made by [`Self::piece_reports`].
    pub fn report_from(&self, reports: &[DevelopReport]) -> DevelopReport {
        let mut r = DevelopReport::combine(reports);
        for j in &self.joins {
            let l = j.length_3d.max(1e-300);
            let e = rel_err(j.length_flat[0], j.length_3d).max(rel_err(j.length_flat[1], j.length_3d)).max(j.mismatch / l);
            r.max_boundary_error_rel = r.max_boundary_error_rel.max(e);
            r.max_length_error_rel = r.max_length_error_rel.max(e);
        }
        r
    }
    /// Overlaps of the laid-out pattern.
    pub fn overlaps(&self) -> Vec<Overlap> {
        super::overlap::find_overlaps(&self.pattern)
    }
}

/// Which side of the directed segment `s → e` the outline's interior lies on: `+1`
/// left, `−1` right; from the outline edge along the segment and the outline's
/// orientation, else by probing. `None` if the segment is not on the outline.
fn interior_side(outline: &[[f64; 2]], s: [f64; 2], e: [f64; 2]) -> Option<f64> {
    let d = sub2(e, s);
    let l = norm2(d);
    let n = outline.len();
    if l == 0.0 || n < 3 {
        return None;
    }
    let m = [0.5 * (s[0] + e[0]), 0.5 * (s[1] + e[1])];
    let orient = signed_area(outline).signum();
    let mut best: Option<(f64, usize)> = None;
    for i in 0..n {
        let (a, b) = (outline[i], outline[(i + 1) % n]);
        let dd = dist_point_segment(m, a, b).0;
        if best.is_none_or(|(bd, _)| dd < bd) {
            best = Some((dd, i));
        }
    }
    let (dd, i) = best?;
    let edge = sub2(outline[(i + 1) % n], outline[i]);
    if dd <= 1e-6 * l && cross2(edge, d).abs() <= 1e-6 * norm2(edge) * l {
        return Some(dot2(edge, d).signum() * orient);
    }
    let eps = 1e-4 * l;
    let left = [m[0] - eps * d[1] / l, m[1] + eps * d[0] / l];
    let right = [m[0] + eps * d[1] / l, m[1] - eps * d[0] / l];
    match (point_in_polygon(outline, left), point_in_polygon(outline, right)) {
        (true, false) => Some(1.0),
        (false, true) => Some(-1.0),
        _ => None,
    }
}

/// The rigid motion that puts piece B's copy `b_seg` of a shared segment onto piece
/// A's copy `a_seg` (end points in the same order), with B on the other side of the
/// segment than A (not folded over): a rotation and translation, composed with the
/// reflection across the segment when B's interior would land on A's side (B was
/// developed from the other side). Returns the motion and the end point mismatch.
///
/// # Errors
/// [`Error::Geometry`] if a segment is degenerate or does not lie on its outline.
pub fn place_on_segment(a_outline: &[[f64; 2]], a_seg: [[f64; 2]; 2], b_outline: &[[f64; 2]], b_seg: [[f64; 2]; 2]) -> Result<(Rigid2, f64)> {
    let (da, db) = (sub2(a_seg[1], a_seg[0]), sub2(b_seg[1], b_seg[0]));
    if norm2(da) == 0.0 || norm2(db) == 0.0 {
        return Err(Error::Geometry("shared segment has zero length".into()));
    }
    let rot = Rigid2::rotation(da[1].atan2(da[0]) - db[1].atan2(db[0]));
    let mid = |s: &[[f64; 2]; 2]| [0.5 * (s[0][0] + s[1][0]), 0.5 * (s[0][1] + s[1][1])];
    let mut m = rot.then(&Rigid2::translation(sub2(mid(&a_seg), rot.apply(mid(&b_seg)))));
    let side_a =
        interior_side(a_outline, a_seg[0], a_seg[1]).ok_or_else(|| Error::Geometry("shared segment does not lie on the first piece's outline".into()))?;
    let placed: Vec<[f64; 2]> = b_outline.iter().map(|p| m.apply(*p)).collect();
    let side_b =
        interior_side(&placed, a_seg[0], a_seg[1]).ok_or_else(|| Error::Geometry("shared segment does not lie on the second piece's outline".into()))?;
    if side_a == side_b {
        m = m.then(&Rigid2::reflection_across(a_seg[0], a_seg[1]));
    }
    let mismatch = dist2(m.apply(b_seg[0]), a_seg[0]).max(dist2(m.apply(b_seg[1]), a_seg[1]));
    Ok((m, mismatch))
}

/// Index of a vertex at `p` (within `tol`), inserting `p` on an edge if needed.
fn vertex_at(poly: &mut Vec<[f64; 2]>, p: [f64; 2], tol: f64) -> Option<usize> {
    if let Some(i) = (0..poly.len()).filter(|&i| dist2(poly[i], p) <= tol).min_by(|&i, &j| dist2(poly[i], p).total_cmp(&dist2(poly[j], p))) {
        return Some(i);
    }
    let n = poly.len();
    let (i, d) = (0..n).map(|i| (i, dist_point_segment(p, poly[i], poly[(i + 1) % n]).0)).min_by(|a, b| a.1.total_cmp(&b.1))?;
    if d > tol {
        return None;
    }
    poly.insert(i + 1, p);
    Some(i + 1)
}

/// True if the vertices strictly between `i` and `j` (forward) lie on the segment `pq`.
fn straight(poly: &[[f64; 2]], i: usize, j: usize, p: [f64; 2], q: [f64; 2], tol: f64) -> bool {
    let n = poly.len();
    if i == j {
        return false;
    }
    let mut k = (i + 1) % n;
    while k != j {
        if dist_point_segment(poly[k], p, q).0 > tol {
            return false;
        }
        k = (k + 1) % n;
    }
    true
}

/// Forward walk from `i` to `j`, both included.
fn walk(poly: &[[f64; 2]], i: usize, j: usize, out: &mut Vec<[f64; 2]>) {
    let n = poly.len();
    let mut k = i;
    loop {
        out.push(poly[k]);
        if k == j {
            break;
        }
        k = (k + 1) % n;
    }
}

/// Union of two counter-clockwise outlines sharing the segment `pq` on opposite
/// sides: the rest of `m` from one end point to the other, then the rest of `b`.
fn splice(m: &[[f64; 2]], b: &[[f64; 2]], p: [f64; 2], q: [f64; 2], tol: f64) -> Option<Vec<[f64; 2]>> {
    let (mut m, mut b) = (m.to_vec(), b.to_vec());
    vertex_at(&mut m, p, tol)?;
    vertex_at(&mut m, q, tol)?;
    let (ip, iq) = (vertex_at(&mut m, p, tol)?, vertex_at(&mut m, q, tol)?);
    vertex_at(&mut b, p, tol)?;
    vertex_at(&mut b, q, tol)?;
    let (jp, jq) = (vertex_at(&mut b, p, tol)?, vertex_at(&mut b, q, tol)?);
    // m runs s → e along the shared segment; b must run e → s
    let (ms, me, bs, be) = if straight(&m, ip, iq, p, q, tol) {
        (ip, iq, jp, jq)
    } else if straight(&m, iq, ip, p, q, tol) {
        (iq, ip, jq, jp)
    } else {
        return None;
    };
    if !straight(&b, be, bs, p, q, tol) {
        return None;
    }
    let mut out = Vec::with_capacity(m.len() + b.len());
    walk(&m, me, ms, &mut out);
    let mut rest = Vec::new();
    walk(&b, bs, be, &mut rest);
    out.extend(&rest[1..rest.len() - 1]);
    // repeated points go: within `tol` at the join's ends (where the two outlines
    // meet), to rounding elsewhere; a CAD face's smooth edge densified into points
    // closer than `tol` keeps them (featuretype: 9 600 points of a cubic edge were
    // thinned to 450, and the union's area grew by 4e-6 of the pair's)
    let extent = out.iter().fold(0.0f64, |m, x| m.max(x[0].abs()).max(x[1].abs()));
    let tiny = 1e-14 * extent;
    let repeat = |x: [f64; 2], y: [f64; 2]| {
        let d = dist2(x, y);
        d <= tiny || (d <= tol && (dist2(y, p) <= tol || dist2(y, q) <= tol))
    };
    out.dedup_by(|x, y| repeat(*x, *y));
    while out.len() > 1 && repeat(out[out.len() - 1], out[0]) {
        out.pop();
    }
    (out.len() >= 3).then_some(out)
}

struct Component {
    members: Vec<usize>,
    pieces: Vec<FlatPiece>,
    bends: Vec<([[f64; 2]; 2], Option<MarkingKind>)>,
}

/// Lays out pieces as one connected flat pattern.
///
/// Every join places piece `b` rigidly so that its copy of the shared segment
/// coincides with piece `a`'s copy, on the other side ([`place_on_segment`]); the
/// outlines are merged along the segment. The joins used form a spanning tree that
/// keeps the longest joins: a join closing a cycle (a closed surface such as a tube
/// or a full cone, built from several patches) is cut instead, so the seam is the
/// shortest shared ruling of the cycle, and is reported. With
/// [`ConnectOptions::split_on_overlap`], a join whose piece would overlap the
/// pieces already laid out is cut too, and the piece starts a new component;
/// components are laid out side by side along `+u`.
///
/// A join that cannot be made (bad piece indices, a degenerate shared segment, end
/// points far — more than 1e-3 of the size — from a piece, or a segment that does
/// not lie on a piece's outline) is dropped before the spanning tree is chosen and
/// listed in [`ConnectedPattern::dropped_joins`] with the reason; the other joins
/// are made as if it had not been given.
///
/// # Errors
/// [`Error::Geometry`] for no pieces.
pub fn connect(mut pieces: Vec<PieceDevelopment>, joins: &[Join], options: &ConnectOptions) -> Result<ConnectedPattern> {
    let n = pieces.len();
    if n == 0 {
        return Err(Error::Geometry("no pieces to connect".into()));
    }
    let base: Vec<FlatPiece> = pieces.iter().map(|p| p.flat_piece()).collect();
    let size = base
        .iter()
        .map(|p| {
            let (lo, hi) = bounds(&p.outline);
            dist2(lo, hi)
        })
        .fold(0.0, f64::max)
        .max(1e-300);
    let tol = options.match_tol * size;
    // flat copies of every usable join's end points in both pieces; the joins that
    // cannot be made are set aside with the reason
    let mut dropped: Vec<(usize, String)> = Vec::new();
    let mut ends_all: Vec<Option<JoinEnds>> = Vec::with_capacity(joins.len());
    let mut reports_all: Vec<Option<JoinReport>> = Vec::with_capacity(joins.len());
    for (k, j) in joins.iter().enumerate() {
        match join_ends(&pieces, &base, j, size) {
            Ok((e, r)) => {
                ends_all.push(Some(e));
                reports_all.push(Some(JoinReport { join: k, ..r }));
            }
            Err(why) => {
                dropped.push((k, why));
                ends_all.push(None);
                reports_all.push(None);
            }
        }
    }
    // the joins made from here on, renumbered densely (`reports[i].join` is the
    // index among all joins)
    let kept: Vec<usize> = (0..joins.len()).filter(|&k| ends_all[k].is_some()).collect();
    let joins_all = joins;
    let joins: Vec<Join> = kept.iter().map(|&k| joins_all[k]).collect();
    let ends: Vec<JoinEnds> = ends_all.into_iter().flatten().collect();
    let mut reports: Vec<JoinReport> = reports_all.into_iter().flatten().collect();
    // spanning tree keeping the longest joins
    let mut order: Vec<usize> = (0..joins.len()).collect();
    order.sort_by(|&x, &y| reports[y].length_3d.total_cmp(&reports[x].length_3d).then(x.cmp(&y)));
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &k in &order {
        let (ra, rb) = (find(&mut parent, joins[k].a), find(&mut parent, joins[k].b));
        if ra == rb {
            reports[k].seam = Some(SeamReason::Cycle);
        } else {
            parent[ra] = rb;
            adj[joins[k].a].push(k);
            adj[joins[k].b].push(k);
        }
    }
    for a in adj.iter_mut() {
        a.sort_by(|&x, &y| reports[y].length_3d.total_cmp(&reports[x].length_3d).then(x.cmp(&y)));
    }
    // breadth-first placement
    let mut failed_here: Vec<(usize, String)> = Vec::new();
    let mut motion: Vec<Option<Rigid2>> = vec![None; n];
    let mut comps: Vec<Component> = Vec::new();
    let mut pending: VecDeque<usize> = (0..n).collect();
    while let Some(root) = pending.pop_front() {
        if motion[root].is_some() {
            continue;
        }
        motion[root] = Some(Rigid2::IDENTITY);
        let mut comp = Component { members: vec![root], pieces: vec![base[root].clone()], bends: Vec::new() };
        let mut queue = VecDeque::from([root]);
        while let Some(u) = queue.pop_front() {
            let mu = motion[u].unwrap_or_default();
            for &k in &adj[u] {
                let j = &joins[k];
                let v = if j.a == u { j.b } else { j.a };
                if motion[v].is_some() || reports[k].seam.is_some() {
                    continue;
                }
                let (seg_u, seg_v) = if j.a == u { (ends[k].0, ends[k].1) } else { (ends[k].1, ends[k].0) };
                let seg_u = [mu.apply(seg_u[0]), mu.apply(seg_u[1])];
                let placed_u = mu.apply_piece(&base[u]);
                let (m, mismatch) = match place_on_segment(&placed_u.outline, seg_u, &base[v].outline, seg_v) {
                    Ok(x) => x,
                    // checked on the unplaced pieces already; should rounding still
                    // refuse it, the join is dropped here and `v` placed otherwise
                    Err(e) => {
                        failed_here.push((k, e.to_string()));
                        continue;
                    }
                };
                let placed_v = m.apply_piece(&base[v]);
                if options.split_on_overlap
                    && comp.pieces.iter().any(|c| outlines_overlap(&c.outline, &placed_v.outline, 10.0 * tol.max(1e-12 * size)).is_some())
                {
                    reports[k].seam = Some(SeamReason::Overlap);
                    pending.push_front(v);
                    continue;
                }
                reports[k].mismatch = mismatch;
                reports[k].mirrored = m.is_mirrored();
                motion[v] = Some(m);
                comp.members.push(v);
                queue.push_back(v);
                let mut merged = false;
                for c in comp.pieces.iter_mut() {
                    if let Some(o) = splice(&c.outline, &placed_v.outline, seg_u[0], seg_u[1], tol.max(mismatch * 2.0)) {
                        c.outline = o;
                        c.holes.extend(placed_v.holes.iter().cloned());
                        c.bend_lines.extend(placed_v.bend_lines.iter().copied());
                        c.markings.extend(placed_v.markings.iter().cloned());
                        // (the loops of a CAD face keep their arcs in the union)
                        c.exact_arcs |= placed_v.exact_arcs;
                        if !placed_v.label.is_empty() {
                            c.label = if c.label.is_empty() { placed_v.label.clone() } else { format!("{}+{}", c.label, placed_v.label) };
                        }
                        merged = true;
                        break;
                    }
                }
                if !merged {
                    comp.pieces.push(placed_v);
                }
                reports[k].merged = merged;
                if options.mark_joins {
                    comp.bends.push((seg_u, j.marking));
                }
            }
        }
        comps.push(comp);
    }
    // components side by side
    let gap = options.gap.unwrap_or(0.05 * size);
    let mut cursor: Option<(f64, f64)> = None;
    for comp in comps.iter_mut() {
        let (lo, hi) = bounds(comp.pieces.iter().flat_map(|p| p.outline.iter()));
        let shift = match cursor {
            None => [0.0, 0.0],
            Some((u, v)) => [u + gap - lo[0], v - lo[1]],
        };
        let t = Rigid2::translation(shift);
        for p in comp.pieces.iter_mut() {
            *p = t.apply_piece(p);
        }
        for (b, _) in comp.bends.iter_mut() {
            *b = [t.apply(b[0]), t.apply(b[1])];
        }
        for &i in &comp.members {
            motion[i] = Some(motion[i].unwrap_or_default().then(&t));
        }
        cursor = Some((hi[0] + shift[0], cursor.map_or(lo[1], |c| c.1)));
    }
    for (p, m) in pieces.iter_mut().zip(&motion) {
        let pl = p.placement().then(&m.unwrap_or_default());
        p.set_placement(pl);
    }
    let mut flat = Vec::new();
    for mut comp in comps.iter().map(|c| (c.pieces.clone(), c.bends.clone())) {
        if let Some(first) = comp.0.first_mut() {
            for (line, marking) in comp.1.drain(..) {
                match marking {
                    Some(kind) => first.markings.push(Marking { kind, line, text: String::new() }),
                    None => first.bend_lines.push(line),
                }
            }
        }
        flat.extend(comp.0);
    }
    // joins refused during placement are dropped too (their reports go)
    let failed_set: Vec<usize> = failed_here.iter().map(|f| f.0).collect();
    for (k, why) in failed_here {
        dropped.push((kept[k], why));
    }
    dropped.sort_by_key(|d| d.0);
    dropped.dedup_by_key(|d| d.0);
    let reports: Vec<JoinReport> = reports.into_iter().enumerate().filter(|(i, _)| !failed_set.contains(i)).map(|(_, r)| r).collect();
    let seams = reports.iter().filter_map(|r| r.seam.map(|reason| Seam { join: r.join, reason, length: r.length_3d })).collect();
    Ok(ConnectedPattern {
        pieces,
        pattern: FlatPattern { pieces: flat, unit: options.unit },
        components: comps.into_iter().map(|c| c.members).collect(),
        joins: reports,
        seams,
        dropped_joins: dropped,
    })
}

/// The flat copies of a join's end points in piece `a` and in piece `b`.
type JoinEnds = ([[f64; 2]; 2], [[f64; 2]; 2]);

/// The flat end points of a join and its report before placement, or why the join
/// cannot be made.
fn join_ends(pieces: &[PieceDevelopment], base: &[FlatPiece], j: &Join, size: f64) -> std::result::Result<(JoinEnds, JoinReport), String> {
    let n = pieces.len();
    if j.a >= n || j.b >= n || j.a == j.b {
        return Err(format!("it refers to pieces {} and {} of {n}", j.a, j.b));
    }
    let length_3d = norm(sub(j.q, j.p));
    if !(length_3d > 0.0) {
        return Err("its segment is degenerate".into());
    }
    let flat = |i: usize, p: &[f64; 3]| pieces[i].flat_of_point(p).map_err(|e| format!("an end point has no flat image in piece {i}: {e}"));
    let (pa, d1) = flat(j.a, &j.p)?;
    let (qa, d2) = flat(j.a, &j.q)?;
    let (pb, d3) = flat(j.b, &j.p)?;
    let (qb, d4) = flat(j.b, &j.q)?;
    let dist = d1.max(d2).max(d3).max(d4);
    if !(dist <= 1e-3 * size) {
        return Err(format!("an end point is {dist:.3e} from its piece"));
    }
    // the segment must lie on both outlines (rigid motions keep that)
    place_on_segment(&base[j.a].outline, [pa, qa], &base[j.b].outline, [pb, qb]).map_err(|e| e.to_string())?;
    let report = JoinReport {
        join: 0,
        length_3d,
        length_flat: [dist2(pa, qa), dist2(pb, qb)],
        distance_to_pieces: dist,
        mismatch: 0.0,
        mirrored: false,
        merged: false,
        seam: None,
    };
    Ok((([pa, qa], [pb, qb]), report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splice_two_squares() {
        let a = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let b = vec![[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]];
        let u = splice(&a, &b, [1.0, 0.0], [1.0, 1.0], 1e-12).unwrap();
        assert!((signed_area(&u) - 2.0).abs() < 1e-14, "{u:?}");
        // a segment that is only part of b's edge
        let b2 = vec![[1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [1.0, 2.0]];
        let u = splice(&a, &b2, [1.0, 0.0], [1.0, 1.0], 1e-12).unwrap();
        assert!((signed_area(&u) - 4.0).abs() < 1e-14, "{u:?}");
    }

    /// A densified smooth edge beside the join keeps its points in the union (points
    /// closer than the join tolerance are not repeats there), and a point repeated
    /// at the join's end goes.
    #[test]
    fn splice_keeps_dense_points_away_from_the_join() {
        let a = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        // b: the unit square beside a, its far side a dense quarter-wave
        let mut b = vec![[1.0, 0.0]];
        let n = 400;
        for k in 0..=n {
            let y = k as f64 / n as f64;
            b.push([2.0 + 0.05 * (std::f64::consts::PI * y).sin(), y]);
        }
        b.push([1.0, 1.0]);
        let tol = 1e-2;
        let u = splice(&a, &b, [1.0, 0.0], [1.0, 1.0], tol).unwrap();
        assert_eq!(u.len(), 4 + n + 1, "{}", u.len());
        assert!((signed_area(&u) - (signed_area(&a) + signed_area(&b))).abs() < 1e-14);
        // b's copy of the join's end a hair off a's: one point there
        let mut b2 = b.clone();
        b2.insert(1, [1.0 + 1e-3, 0.0]);
        let u2 = splice(&a, &b2, [1.0, 0.0], [1.0, 1.0], tol).unwrap();
        assert_eq!(u2.len(), u.len(), "{:?}", &u2[..4]);
    }

    #[test]
    fn an_inconsistent_join_is_dropped_and_the_others_are_made() {
        // four unit squares in a row in the plane z = 0, joined along their shared
        // edges; the middle join's segment lies half a unit above the plane
        let square = |i: f64| {
            PlanarDevelopment::new(vec![[i, 0.0, 0.0], [i + 1.0, 0.0, 0.0], [i + 1.0, 1.0, 0.0], [i, 1.0, 0.0]], vec![], 1e-9)
                .unwrap()
                .with_label(format!("s{i}"))
        };
        let pieces: Vec<PieceDevelopment> = (0..4).map(|i| square(i as f64).into()).collect();
        let edge = |x: f64, z: f64| ([x, 0.0, z], [x, 1.0, z]);
        let mk = |a: usize, b: usize, (p, q): ([f64; 3], [f64; 3])| Join { a, b, p, q, marking: None };
        let joins = [mk(0, 1, edge(1.0, 0.0)), mk(1, 2, edge(2.0, 0.5)), mk(2, 3, edge(3.0, 0.0))];
        let c = connect(pieces.clone(), &joins, &ConnectOptions::default()).unwrap();
        assert_eq!(c.dropped_joins.len(), 1, "{:?}", c.dropped_joins);
        assert_eq!(c.dropped_joins[0].0, 1);
        assert!(c.dropped_joins[0].1.contains("from its piece"), "{}", c.dropped_joins[0].1);
        // the two good joins are made: two components of two merged squares each
        assert_eq!(c.joins.iter().map(|j| j.join).collect::<Vec<_>>(), vec![0, 2]);
        assert!(c.joins.iter().all(|j| j.merged && j.seam.is_none() && j.mismatch < 1e-12));
        assert_eq!(c.components, vec![vec![0, 1], vec![2, 3]]);
        assert_eq!(c.pattern.pieces.len(), 2);
        for p in &c.pattern.pieces {
            assert!((signed_area(&p.outline) - 2.0).abs() < 1e-12, "{:?}", p.outline);
        }
        assert!(c.report().max_length_error_rel < 1e-12);
        // bad indices are dropped the same way, and all-good joins drop nothing
        let bad = [joins[0], mk(2, 7, edge(3.0, 0.0)), joins[2]];
        let c = connect(pieces.clone(), &bad, &ConnectOptions::default()).unwrap();
        assert_eq!(c.dropped_joins.iter().map(|d| d.0).collect::<Vec<_>>(), vec![1]);
        let good = [joins[0], mk(1, 2, edge(2.0, 0.0)), joins[2]];
        let c = connect(pieces, &good, &ConnectOptions::default()).unwrap();
        assert!(c.dropped_joins.is_empty());
        assert_eq!(c.components.len(), 1);
        assert!((signed_area(&c.pattern.pieces[0].outline) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn placement_puts_b_on_the_other_side() {
        let a = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        // b developed elsewhere, rotated; shared edge is its left edge (0,0)-(0,1) ↔ a's right edge
        let r = Rigid2::rotation(0.9).then(&Rigid2::translation([5.0, 3.0]));
        let b: Vec<[f64; 2]> = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]].iter().map(|p| r.apply(*p)).collect();
        let (m, mis) = place_on_segment(&a, [[1.0, 0.0], [1.0, 1.0]], &b, [r.apply([0.0, 0.0]), r.apply([0.0, 1.0])]).unwrap();
        assert!(mis < 1e-14 && !m.is_mirrored());
        let placed: Vec<[f64; 2]> = b.iter().map(|p| m.apply(*p)).collect();
        assert!(placed.iter().all(|p| p[0] >= 1.0 - 1e-12));
        // the same b seen from the other side gets reflected
        let bm: Vec<[f64; 2]> = b.iter().map(|p| Rigid2::mirror().apply(*p)).rev().collect();
        let seg = [Rigid2::mirror().apply(r.apply([0.0, 0.0])), Rigid2::mirror().apply(r.apply([0.0, 1.0]))];
        let (m2, _) = place_on_segment(&a, [[1.0, 0.0], [1.0, 1.0]], &bm, seg).unwrap();
        assert!(m2.is_mirrored());
        assert!(bm.iter().map(|p| m2.apply(*p)).all(|p| p[0] >= 1.0 - 1e-12));
    }
}
