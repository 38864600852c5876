//! Sampling a trimmed face: boundary loops are mapped into the surface's parameter
//! plane, a grid over the trimmed parameter range is classified by ray crossings,
//! and the grid cells inside the trim are triangulated; where the edges do not all
//! lie on the grid's lines, the edges' samples and the grid nodes away from them are
//! triangulated instead (constrained Delaunay, see `conforming`).
//!
//! Periodic directions (cylinders, cones, spheres, tori, closed B-splines) are
//! handled by unwrapping each loop by continuity; a loop that winds once around the
//! period (a rim circle without a seam edge) is recognised by its net winding and the
//! face's orientation decides which side of it is inside. At singular points (cone
//! apex, sphere poles) the undetermined coordinate is taken from the neighbours, and
//! where that is ambiguous the alternative whose orientation matches the face is used.
use super::geom::{cross, dist, norm, sub, Frame, Surface, V3};

/// Points of one loop, in order, with the face interior on the left when seen from
/// the side the surface normal points to (for a face with `same_sense`).
pub(crate) struct LoopIn {
    pub pts: Vec<V3>,
    pub outer: bool,
}

/// Samples of one face (in the representation's coordinates).
#[derive(Debug, Default)]
pub(crate) struct Sampled {
    pub points: Vec<V3>,
    pub normals: Vec<V3>,
    pub uv: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// area of the triangles
    pub sampled_area: f64,
    /// estimate of the trimmed face area (full cells + sub-sampled boundary cells)
    pub estimated_area: f64,
    /// the uv images of the loops (in the order given)
    pub loops_uv: Vec<Vec<[f64; 2]>>,
}

/// A loop in parameter space with its winding numbers and whether it is an outer bound.
type UvLoop = (Vec<[f64; 2]>, [i64; 2], bool);
/// A candidate unwrapping of a loop: vertices, winding numbers, signed area.
type Candidate = (Vec<[f64; 2]>, [i64; 2], f64);

/// Largest number of grid nodes per face, whatever the requested density.
const MAX_NODES: usize = 4_000_000;

fn shoelace(pts: &[[f64; 2]], close_shift: [f64; 2]) -> f64 {
    let n = pts.len();
    if n < 2 {
        return 0.0;
    }
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[i];
        let q = if i + 1 < n { pts[i + 1] } else { [pts[0][0] + close_shift[0], pts[0][1] + close_shift[1]] };
        a += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * a
}

/// Representative of `x` (period `p`) nearest to `target`.
fn nearest_rep(x: f64, target: f64, p: f64) -> f64 {
    x + p * ((target - x) / p).round()
}

/// The loop mapped to (u, v), with its net winding in periods along u and v.
fn loop_uv(surf: &Surface, pts: &[V3], periods: [Option<f64>; 2], sing_tol: f64, prefer_sign: Option<f64>) -> Result<(Vec<[f64; 2]>, [i64; 2]), String> {
    let n = pts.len();
    if n == 0 {
        return Ok((Vec::new(), [0, 0]));
    }
    // raw projections and singular flags
    let mut raw: Vec<[f64; 2]> = Vec::with_capacity(n);
    let mut sing: Vec<[bool; 2]> = Vec::with_capacity(n);
    let mut hint: Option<[f64; 2]> = None;
    for &p in pts {
        let uv = surf.project(p, hint);
        if !(uv[0].is_finite() && uv[1].is_finite()) {
            return Err("a boundary point could not be mapped to the surface parameters".to_string());
        }
        let (_, su, sv) = surf.d1(uv[0], uv[1]);
        sing.push([norm(su) < sing_tol, norm(sv) < sing_tol]);
        raw.push(uv);
        hint = Some(uv);
    }
    // start at a point regular in both directions when there is one
    let start = (0..n).find(|&i| !sing[i][0] && !sing[i][1]).unwrap_or(0);
    raw.rotate_left(start);
    sing.rotate_left(start);

    // decision points: (direction, index) of the first regular point after a singular
    // run, index n standing for the closure back to point 0
    let mut decisions: Vec<(usize, usize)> = Vec::new();
    for d in 0..2 {
        if periods[d].is_none() {
            continue;
        }
        let mut in_run = false;
        for (i, s) in sing.iter().enumerate() {
            if s[d] {
                in_run = true;
            } else {
                if in_run && i > 0 {
                    decisions.push((d, i));
                }
                in_run = false;
            }
        }
        if in_run {
            decisions.push((d, n));
        }
    }
    let m = decisions.len().min(4);
    let mut best: Option<Candidate> = None;
    let mut candidates: Vec<Candidate> = Vec::new();
    for mask in 0..(1usize << m) {
        // unwrapped coordinate per direction: (values for 0..n, value of the closing copy of point 0)
        let mut coord = [vec![0.0; n], vec![0.0; n]];
        let mut end = [0.0; 2];
        let mut wraps = [0i64; 2];
        for d in 0..2 {
            match periods[d] {
                None => {
                    let mut prev = raw[0][d];
                    for i in 0..n {
                        if sing[i][d] {
                            coord[d][i] = prev;
                        } else {
                            coord[d][i] = raw[i][d];
                            prev = raw[i][d];
                        }
                    }
                    end[d] = raw[0][d];
                }
                Some(p) => {
                    let mut prev = raw[0][d];
                    for i in 0..=n {
                        let x = if i < n { raw[i][d] } else { raw[0][d] };
                        if i < n && sing[i][d] {
                            coord[d][i] = prev;
                            continue;
                        }
                        let mut val = if i == 0 { x } else { nearest_rep(x, prev, p) };
                        if let Some(k) = decisions.iter().position(|&(dd, ii)| dd == d && ii == i) {
                            if k < m && mask & (1 << k) != 0 {
                                val = if val <= prev { val + p } else { val - p };
                            }
                        }
                        if i < n {
                            coord[d][i] = val;
                        } else {
                            end[d] = val;
                        }
                        prev = val;
                    }
                    wraps[d] = ((end[d] - coord[d][0]) / p).round() as i64;
                }
            }
        }
        // vertices: singular points are doubled (coordinate of the previous and of the
        // next regular point in the undetermined direction)
        let next_regular = |d: usize, i: usize| -> f64 {
            let mut j = i + 1;
            while j < n && sing[j][d] {
                j += 1;
            }
            if j < n {
                coord[d][j]
            } else {
                end[d]
            }
        };
        let mut verts: Vec<[f64; 2]> = Vec::with_capacity(n + 4);
        for i in 0..n {
            let [su, sv] = sing[i];
            if !su && !sv {
                verts.push([coord[0][i], coord[1][i]]);
            } else {
                let first = [coord[0][i], coord[1][i]];
                let second = [if su { next_regular(0, i) } else { coord[0][i] }, if sv { next_regular(1, i) } else { coord[1][i] }];
                verts.push(first);
                if dist_sq(first, second) > 0.0 {
                    verts.push(second);
                }
            }
        }
        let shift = [periods[0].map_or(0.0, |p| wraps[0] as f64 * p), periods[1].map_or(0.0, |p| wraps[1] as f64 * p)];
        let area = shoelace(&verts, shift);
        if mask == 0 {
            best = Some((verts.clone(), wraps, area));
        }
        candidates.push((verts, wraps, area));
    }
    let Some(default) = best else {
        return Err("internal: no loop candidate".to_string());
    };
    if candidates.len() == 1 {
        return Ok((default.0, default.1));
    }
    if let Some(sign) = prefer_sign {
        let mut pick: Option<&Candidate> = None;
        for c in &candidates {
            if c.1 == [0, 0] && c.2 * sign > 0.0 && pick.is_none_or(|b| c.2.abs() > b.2.abs()) {
                pick = Some(c);
            }
        }
        if pick.is_none() {
            pick = candidates.iter().find(|c| c.1 != [0, 0]);
        }
        if let Some(c) = pick {
            return Ok((c.0.clone(), c.1));
        }
    }
    Ok((default.0, default.1))
}

fn dist_sq(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Classification of parameter points against the trim: crossings of vertical
/// lines (constant `a`) with the loops, counted upwards along `b`.
struct Trim {
    /// `a = v, b = u` when true
    transposed: bool,
    pa: Option<f64>,
    segs: Vec<([f64; 2], [f64; 2])>,
    virt: Vec<f64>,
    a0: f64,
    a1: f64,
    b0: f64,
    b1: f64,
    /// The loops as closed polygons in `(a, b)` (holes moved into the outer loop's
    /// period copy), each with the index of its [`LoopIn`]; empty when a loop winds
    /// around the period (its polygon does not close in the plane).
    closed: Vec<(usize, Vec<[f64; 2]>)>,
}

impl Trim {
    fn crossings(&self, a: f64) -> Vec<f64> {
        let mut out = self.virt.clone();
        for (p, q) in &self.segs {
            let (lo, hi) = (p[0].min(q[0]), p[0].max(q[0]));
            if hi <= lo {
                continue;
            }
            let (k0, k1) = match self.pa {
                Some(per) => {
                    let k0 = ((lo - a) / per).floor();
                    let k1 = ((hi - a) / per).ceil();
                    // a segment spanning more than a few periods is not a trim edge
                    if !(k0.is_finite() && k1.is_finite()) || k1 - k0 > 4.0 {
                        continue;
                    }
                    (k0 as i64, k1 as i64)
                }
                None => (0, 0),
            };
            for k in k0..=k1 {
                let x = a + k as f64 * self.pa.unwrap_or(0.0);
                if (p[0] <= x) != (q[0] <= x) {
                    let t = (x - p[0]) / (q[0] - p[0]);
                    out.push(p[1] + t * (q[1] - p[1]));
                }
            }
        }
        out.sort_by(f64::total_cmp);
        out
    }

    fn to_uv(&self, a: f64, b: f64) -> [f64; 2] {
        if self.transposed {
            [b, a]
        } else {
            [a, b]
        }
    }
}

/// Inside intervals along a column from its sorted crossings (a point is inside when
/// an odd number of crossings lies above it), clipped to `[b0, b1]`.
fn intervals(col: &[f64], b0: f64, b1: f64) -> Vec<(f64, f64)> {
    let m = col.len();
    let mut out = Vec::new();
    for k in 0..=m {
        if (m - k).is_multiple_of(2) {
            continue;
        }
        let lo = if k == 0 { b0 } else { col[k - 1].max(b0) };
        let hi = if k == m { b1 } else { col[k].min(b1) };
        if hi >= lo {
            out.push((lo, hi));
        }
    }
    out
}

/// Union of two sorted interval lists (intervals closer than `eps` are joined).
fn merge(a: Vec<(f64, f64)>, b: Vec<(f64, f64)>, eps: f64) -> Vec<(f64, f64)> {
    let mut all = a;
    all.extend(b);
    all.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(all.len());
    for iv in all {
        match out.last_mut() {
            Some(last) if iv.0 <= last.1 + eps => last.1 = last.1.max(iv.1),
            _ => out.push(iv),
        }
    }
    out
}

/// Whether `b` lies in one of the intervals (within `eps`).
fn in_intervals(col: &[(f64, f64)], b: f64, eps: f64) -> bool {
    let idx = col.partition_point(|iv| iv.1 < b - eps);
    idx < col.len() && col[idx].0 <= b + eps
}

/// Grid columns: uniform, with columns moved onto the `a` of boundary segments that
/// run along the columns (straight trims such as cylinder rulings), so that cells end
/// exactly there.
fn column_positions(t: &Trim, na: usize) -> Vec<f64> {
    let span = t.a1 - t.a0;
    let da = span / na as f64;
    let mut cols: Vec<f64> = (0..=na).map(|i| t.a0 + da * i as f64).collect();
    let bspan = t.b1 - t.b0;
    let mut feats: Vec<f64> = Vec::new();
    for (p, q) in &t.segs {
        if (p[0] - q[0]).abs() <= 1e-9 * span && (p[1] - q[1]).abs() >= 0.02 * bspan {
            let mut a = p[0];
            if let Some(per) = t.pa {
                a = t.a0 + (a - t.a0).rem_euclid(per);
                if (a - t.a1).abs() <= 1e-9 * span || a - t.a0 <= 1e-9 * span {
                    continue;
                }
            }
            if a > t.a0 + 1e-9 * span && a < t.a1 - 1e-9 * span {
                feats.push(a);
            }
        }
        if feats.len() > na {
            // many straight pieces along the columns: a plain grid is as good
            return cols;
        }
    }
    feats.sort_by(f64::total_cmp);
    feats.dedup_by(|x, y| (*x - *y).abs() <= 1e-7 * span);
    for f in feats {
        let i = (((f - t.a0) / da).round() as usize).min(na);
        if i > 0 && i < na && (cols[i] - f).abs() < 0.3 * da && (cols[i] - t.a0 - da * i as f64).abs() <= 1e-12 * span {
            cols[i] = f;
        } else if !cols.iter().any(|&c| (c - f).abs() <= 1e-7 * span) {
            cols.push(f);
        }
    }
    cols.sort_by(f64::total_cmp);
    cols.dedup_by(|x, y| (*x - *y).abs() <= 1e-9 * span);
    cols
}

/// Sets up the classification for the loops of a face.
fn build_trim(surf: &Surface, loops: &[UvLoop], sense: f64) -> Result<Trim, String> {
    let periods = surf.periods();
    let dom = surf.domain();
    let wrap_u = loops.iter().any(|l| l.1[0] != 0);
    let wrap_v = loops.iter().any(|l| l.1[1] != 0);
    let nonempty: Vec<&UvLoop> = loops.iter().filter(|l| l.0.len() >= 2).collect();
    let nonempty_index: Vec<usize> = (0..loops.len()).filter(|&i| loops[i].0.len() >= 2).collect();
    if nonempty.is_empty() || (wrap_u && wrap_v) {
        // whole parameter domain (closed surfaces bounded only by vertex loops)
        let [[u0, u1], [v0, v1]] = dom;
        if !(u0.is_finite() && u1.is_finite() && v0.is_finite() && v1.is_finite()) {
            return Err(if nonempty.is_empty() {
                "the face has no edge loop and its surface is unbounded".to_string()
            } else {
                "the face's loops wind around both periods of the surface".to_string()
            });
        }
        return Ok(Trim { transposed: false, pa: None, segs: Vec::new(), virt: vec![v1], a0: u0, a1: u1, b0: v0, b1: v1, closed: Vec::new() });
    }
    let transposed = wrap_v && !wrap_u;
    let (ia, ib) = if transposed { (1, 0) } else { (0, 1) };
    let pa = periods[ia];
    let pb = periods[ib];
    let s_eff = if transposed { -sense } else { sense };
    // loops in (a, b), with their winding along a
    let mut ab: Vec<(Vec<[f64; 2]>, i64, bool)> =
        nonempty.iter().map(|(pts, w, outer)| (pts.iter().map(|p| [p[ia], p[ib]]).collect(), w[ia], *outer)).collect();
    let wrapping: Vec<usize> = (0..ab.len()).filter(|&i| ab[i].1 != 0).collect();
    let mut virt = Vec::new();
    let (mut b_lo, mut b_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    if wrapping.is_empty() {
        // bring holes into the period copy of the outer loop
        let outer = (0..ab.len())
            .find(|&i| ab[i].2)
            .or_else(|| (0..ab.len()).max_by(|&i, &j| shoelace(&ab[i].0, [0.0, 0.0]).abs().total_cmp(&shoelace(&ab[j].0, [0.0, 0.0]).abs())))
            .unwrap_or(0);
        let centre = |pts: &[[f64; 2]], d: usize| -> f64 {
            let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[d]), h.max(p[d])));
            0.5 * (lo + hi)
        };
        let oc = [centre(&ab[outer].0, 0), centre(&ab[outer].0, 1)];
        for (i, l) in ab.iter_mut().enumerate() {
            if i == outer {
                continue;
            }
            for (d, per) in [(0usize, pa), (1usize, pb)] {
                if let Some(p) = per {
                    let c = centre(&l.0, d);
                    let shift = p * ((oc[d] - c) / p).round();
                    if shift != 0.0 {
                        for q in l.0.iter_mut() {
                            q[d] += shift;
                        }
                    }
                }
            }
        }
    } else {
        let bdom = dom[ib];
        let mean_b = |pts: &[[f64; 2]]| pts.iter().map(|p| p[1]).sum::<f64>() / pts.len().max(1) as f64;
        let mut order = wrapping.clone();
        order.sort_by(|&i, &j| mean_b(&ab[i].0).total_cmp(&mean_b(&ab[j].0)));
        let top = order[order.len() - 1];
        let above = (ab[top].1 as f64) * s_eff > 0.0;
        if order.len() % 2 == 1 {
            if pb.is_some() {
                return Err("a single loop winds around a surface that is closed in both directions".to_string());
            }
            if above {
                if !bdom[1].is_finite() {
                    return Err("the face is unbounded (a loop around an open surface with the inside away from all loops)".to_string());
                }
                virt.push(bdom[1]);
                b_hi = bdom[1];
            } else {
                if !bdom[0].is_finite() {
                    return Err("the face is unbounded (a loop around an open surface with the inside away from all loops)".to_string());
                }
                b_lo = bdom[0];
            }
        } else if above {
            match pb {
                Some(p) => {
                    let bottom = order[0];
                    for q in ab[bottom].0.iter_mut() {
                        q[1] += p;
                    }
                }
                None => {
                    if !(bdom[0].is_finite() && bdom[1].is_finite()) {
                        return Err("the face's loops are oriented inconsistently".to_string());
                    }
                    virt.push(bdom[1]);
                    b_hi = bdom[1];
                    b_lo = bdom[0];
                }
            }
        }
    }
    let mut segs = Vec::new();
    let (mut a0, mut a1) = (f64::INFINITY, f64::NEG_INFINITY);
    for (pts, w, _) in &ab {
        let shift = pa.map_or(0.0, |p| *w as f64 * p);
        for i in 0..pts.len() {
            let p = pts[i];
            let q = if i + 1 < pts.len() { pts[i + 1] } else { [pts[0][0] + shift, pts[0][1]] };
            segs.push((p, q));
            a0 = a0.min(p[0]);
            a1 = a1.max(p[0]);
            b_lo = b_lo.min(p[1]);
            b_hi = b_hi.max(p[1]);
        }
    }
    if !wrapping.is_empty() {
        if let Some(p) = pa {
            a1 = a0 + p;
        }
    }
    if !(a1 > a0 && b_hi > b_lo && a0.is_finite() && a1.is_finite() && b_lo.is_finite() && b_hi.is_finite()) {
        return Err("the trimming loops enclose no area in the surface parameters".to_string());
    }
    let closed = if wrapping.is_empty() && virt.is_empty() { nonempty_index.iter().zip(&ab).map(|(&i, l)| (i, l.0.clone())).collect() } else { Vec::new() };
    Ok(Trim { transposed, pa, segs, virt, a0, a1, b0: b_lo, b1: b_hi, closed })
}

/// Polyline length of the surface along `a` at fixed `b` (or along `b`).
fn iso_length(surf: &Surface, t: &Trim, along_a: bool, at: f64) -> f64 {
    let n = 24;
    let mut len = 0.0;
    let mut prev: Option<V3> = None;
    for i in 0..=n {
        let s = i as f64 / n as f64;
        let (a, b) = if along_a { (t.a0 + (t.a1 - t.a0) * s, at) } else { (at, t.b0 + (t.b1 - t.b0) * s) };
        let uv = t.to_uv(a, b);
        let p = surf.eval(uv[0], uv[1]);
        if let Some(q) = prev {
            len += dist(p, q);
        }
        prev = Some(p);
    }
    len
}

fn tri_area(a: V3, b: V3, c: V3) -> f64 {
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// Samples a face.
///
/// `sense` is +1 when the face normal is the surface normal (same_sense) and -1
/// otherwise; it relates the loop orientation to the inside. `normal_sign` is the
/// sign applied to the output normals (and triangle winding).
pub(crate) fn sample_face(surf: &Surface, loops: &[LoopIn], sense: f64, normal_sign: f64, target: usize) -> Result<Sampled, String> {
    let periods = surf.periods();
    // scale for singularity detection
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for l in loops {
        for p in &l.pts {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let diag = if lo[0].is_finite() { dist(lo, hi) } else { 1.0 };
    let sing_tol = 1e-7 * diag.max(1e-9);
    let edge_loops = loops.iter().filter(|l| l.pts.len() >= 2).count();
    let mut uv_loops = Vec::with_capacity(loops.len());
    for l in loops {
        let prefer = if l.outer || edge_loops == 1 { Some(sense) } else { None };
        let (uv, w) = loop_uv(surf, &l.pts, periods, sing_tol, prefer)?;
        uv_loops.push((uv, w, l.outer));
    }
    let trim = build_trim(surf, &uv_loops, sense)?;
    let eps_b = 1e-7 * (trim.b1 - trim.b0);
    let delta = 1e-7 * (trim.a1 - trim.a0);
    // inside intervals of a column: union of the two sides of the line, so that
    // points on a boundary running along the column count as inside
    let col_at = |a: f64| -> Vec<(f64, f64)> {
        let left = intervals(&trim.crossings((a - delta).max(trim.a0 + delta)), trim.b0, trim.b1);
        let right = intervals(&trim.crossings((a + delta).min(trim.a1 - delta)), trim.b0, trim.b1);
        merge(left, right, eps_b)
    };

    // inside fraction from a coarse grid
    let coarse = 24;
    let mut inside_count = 0usize;
    for i in 0..=coarse {
        let a = trim.a0 + (trim.a1 - trim.a0) * i as f64 / coarse as f64;
        let col = col_at(a);
        for j in 0..=coarse {
            let b = trim.b0 + (trim.b1 - trim.b0) * j as f64 / coarse as f64;
            if in_intervals(&col, b, eps_b) {
                inside_count += 1;
            }
        }
    }
    let frac = (inside_count as f64 / ((coarse + 1) * (coarse + 1)) as f64).max(0.02);
    // grid aspect from 3D lengths
    let mid_b = 0.5 * (trim.b0 + trim.b1);
    let mid_a = 0.5 * (trim.a0 + trim.a1);
    let la = [trim.b0, mid_b, trim.b1].iter().map(|&b| iso_length(surf, &trim, true, b)).fold(0.0, f64::max);
    let lb = [trim.a0, mid_a, trim.a1].iter().map(|&a| iso_length(surf, &trim, false, a)).fold(0.0, f64::max);
    let aspect = if la > 0.0 && lb > 0.0 { (la / lb).clamp(1e-3, 1e3) } else { 1.0 };
    let total = ((target.max(4) as f64) / frac).min(MAX_NODES as f64);
    let na = ((total * aspect).sqrt().round() as usize).clamp(1, MAX_NODES);
    let nb = ((total / aspect).sqrt().round() as usize).clamp(1, MAX_NODES);
    let (na, nb) = if (na + 1).saturating_mul(nb + 1) > MAX_NODES {
        let f = ((MAX_NODES as f64) / ((na + 1) * (nb + 1)) as f64).sqrt();
        (((na as f64) * f).max(1.0) as usize, ((nb as f64) * f).max(1.0) as usize)
    } else {
        (na, nb)
    };
    let cols = column_positions(&trim, na);
    let na = cols.len() - 1;
    let db = (trim.b1 - trim.b0) / nb as f64;
    let rows: Vec<f64> = (0..=nb).map(|j| trim.b0 + db * j as f64).collect();

    // node classification and snapping onto the trim along each column
    let stride = nb + 1;
    let mut inside_orig = vec![false; (na + 1) * stride];
    let mut node_b: Vec<f64> = Vec::with_capacity((na + 1) * stride);
    let mut use_node = vec![false; (na + 1) * stride];
    for (i, &a) in cols.iter().enumerate() {
        let col = col_at(a);
        for (j, &b) in rows.iter().enumerate() {
            let ins = in_intervals(&col, b, eps_b);
            inside_orig[i * stride + j] = ins;
            use_node[i * stride + j] = ins;
            node_b.push(b);
        }
        for &(lo, hi) in &col {
            let first_in = rows.partition_point(|&r| r < lo - eps_b);
            let end_in = rows.partition_point(|&r| r <= hi + eps_b);
            if first_in > 0 && (first_in == end_in || rows[first_in] > lo + eps_b) {
                let k = i * stride + first_in - 1;
                if !use_node[k] {
                    use_node[k] = true;
                    node_b[k] = lo;
                }
            }
            if end_in <= nb && (end_in == first_in || rows[end_in - 1] < hi - eps_b) {
                let k = i * stride + end_in;
                if !use_node[k] {
                    use_node[k] = true;
                    node_b[k] = hi;
                }
            }
        }
    }

    let mut out = Sampled::default();
    let mut node_index = vec![u32::MAX; (na + 1) * stride];
    let mut node_point = vec![[0.0; 3]; (na + 1) * stride];
    let mut orig_point = vec![[0.0; 3]; (na + 1) * stride];
    for (i, &a) in cols.iter().enumerate() {
        for (j, &b) in rows.iter().enumerate() {
            let k = i * stride + j;
            let uv0 = trim.to_uv(a, b);
            orig_point[k] = surf.eval(uv0[0], uv0[1]);
            if !use_node[k] {
                continue;
            }
            let uv = trim.to_uv(a, node_b[k]);
            let p = if node_b[k] == b { orig_point[k] } else { surf.eval(uv[0], uv[1]) };
            node_point[k] = p;
            if out.points.len() >= u32::MAX as usize {
                return Err("too many samples".to_string());
            }
            node_index[k] = out.points.len() as u32;
            out.points.push(p);
            let n = surf.normal(uv[0], uv[1]);
            out.normals.push([n[0] * normal_sign, n[1] * normal_sign, n[2] * normal_sign]);
            out.uv.push(uv);
        }
    }
    // triangles; winding so that the triangle normal agrees with the output normals
    let uv_ccw_wanted = normal_sign > 0.0;
    let sub_n = 4usize;
    let push_tri = |out: &mut Sampled, t: [usize; 3]| {
        let ids = [node_index[t[0]], node_index[t[1]], node_index[t[2]]];
        let (pa, pb, pc) = (node_point[t[0]], node_point[t[1]], node_point[t[2]]);
        let area = tri_area(pa, pb, pc);
        if area <= 1e-300 {
            return;
        }
        let (ua, ub, uc) = (out.uv[ids[0] as usize], out.uv[ids[1] as usize], out.uv[ids[2] as usize]);
        let orient = (ub[0] - ua[0]) * (uc[1] - ua[1]) - (uc[0] - ua[0]) * (ub[1] - ua[1]);
        let tri = if (orient > 0.0) == uv_ccw_wanted { ids } else { [ids[0], ids[2], ids[1]] };
        out.triangles.push(tri);
        out.sampled_area += area;
    };
    for i in 0..na {
        let sub_cols: Vec<Vec<(f64, f64)>> = (0..sub_n).map(|m| col_at(cols[i] + (cols[i + 1] - cols[i]) * (m as f64 + 0.5) / sub_n as f64)).collect();
        for j in 0..nb {
            let c = [i * stride + j, (i + 1) * stride + j, (i + 1) * stride + j + 1, i * stride + j + 1];
            let used: Vec<bool> = c.iter().map(|&k| use_node[k]).collect();
            let count = used.iter().filter(|&&x| x).count();
            if count == 4 {
                push_tri(&mut out, [c[0], c[1], c[2]]);
                push_tri(&mut out, [c[0], c[2], c[3]]);
            } else if count == 3 {
                let tri: Vec<usize> = (0..4).filter(|&k| used[k]).map(|k| c[k]).collect();
                push_tri(&mut out, [tri[0], tri[1], tri[2]]);
            }
            // trimmed area estimate on the undeformed grid
            let cell_area = tri_area(orig_point[c[0]], orig_point[c[1]], orig_point[c[2]]) + tri_area(orig_point[c[0]], orig_point[c[2]], orig_point[c[3]]);
            if c.iter().all(|&k| inside_orig[k]) {
                out.estimated_area += cell_area;
                continue;
            }
            let mut hits = 0usize;
            for col in &sub_cols {
                for sj in 0..sub_n {
                    let b = rows[j] + db * (sj as f64 + 0.5) / sub_n as f64;
                    if in_intervals(col, b, 0.0) {
                        hits += 1;
                    }
                }
            }
            out.estimated_area += cell_area * hits as f64 / (sub_n * sub_n) as f64;
        }
    }
    if let Some(c) = conforming(surf, loops, &trim, &cols, &rows, &inside_orig, normal_sign, diag) {
        out.points = c.points;
        out.normals = c.normals;
        out.uv = c.uv;
        out.triangles = c.triangles;
        out.sampled_area = c.area;
    }
    out.loops_uv = uv_loops.into_iter().map(|l| l.0).collect();
    Ok(out)
}

/// Triangles of [`conforming`].
struct Conforming {
    points: Vec<V3>,
    normals: Vec<V3>,
    uv: Vec<[f64; 2]>,
    triangles: Vec<[u32; 3]>,
    area: f64,
}

/// Boundary-conforming triangles of a face whose loops close in the parameter
/// plane: a constrained Delaunay triangulation (spade) of the loops' own points,
/// joined by constraint edges, and of the grid nodes inside the trim that lie at
/// least half a cell from every loop. The loops are cut to pieces no longer than a
/// cell first (straight in the parameters: a line edge on a plane, a ruling on a
/// cylinder or cone stays on its edge). The triangles then cover the face up to its
/// edges' chords, and its boundary vertices are its edges' own samples, the ones the
/// neighbouring face has too.
///
/// The grid alone leaves a strip uncovered wherever an edge runs nearly, but not
/// exactly, along the grid's columns: a cylinder seam 4e-6 rad off its axis left 10 %
/// of the face outside the triangles, and the face fitted to them 2.6 mm short of
/// its edge.
///
/// The inside is found by parity: faces of the triangulation reached from its outer
/// face across an odd number of constraint edges. `None` when a loop winds around
/// the period (the polygon does not close), loops cross each other, the face is
/// fewer than four grid cells across or has no grid node inside (a plane is taken
/// all the same), or all its edges lie on the grid's columns and rows; the grid's own
/// triangles are kept then.
#[allow(clippy::too_many_arguments)]
fn conforming(surf: &Surface, loops: &[LoopIn], trim: &Trim, cols: &[f64], rows: &[f64], inside: &[bool], normal_sign: f64, diag: f64) -> Option<Conforming> {
    use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
    if trim.closed.is_empty() || cols.len() < 2 || rows.len() < 2 {
        return None;
    }
    let (na, nb) = (cols.len() - 1, rows.len() - 1);
    // (a plane's triangles between its edges' samples lie on it, however coarse its
    // grid: `topo::PLANE_SAMPLES_PER_FACE` leaves a long, thin wall one or two cells
    // across, and the grid's whole cells alone covered 90 % of one)
    let plane = matches!(surf, Surface::Plane { .. });
    if (na < 4 || nb < 4) && !plane {
        // a face a few cells across (a sharp edge's 0.05 mm fillet): the grid's
        // columns reach its edges and the creases between them run from edge to edge;
        // with the grid nodes near the edges left out they would stop short
        return None;
    }
    // a face whose edges all lie on the grid's columns and rows (a cylinder between
    // its rims and seam, an extruded profile, a rectangle) is tiled by the grid
    // exactly; an edge along the parameter lines between two rows (an L-shaped
    // plate's inner side) is not: the grid smears its step across a cell. (Along a
    // line to 1e-9 of the span: a file's rounding; the columns' own classification
    // looks 1e-7 of the span beside them, and an edge slanted by more leaves them)
    let on_line = |lines: &[f64], x: f64, span: f64| {
        let i = lines.partition_point(|&c| c < x);
        [i.wrapping_sub(1), i].into_iter().any(|j| j < lines.len() && (lines[j] - x).abs() <= 1e-9 * span)
    };
    let on_grid = |p: [f64; 2], q: [f64; 2]| {
        let (sa_, sb_) = (trim.a1 - trim.a0, trim.b1 - trim.b0);
        ((q[0] - p[0]).abs() <= 1e-9 * sa_ && on_line(cols, p[0], sa_)) || ((q[1] - p[1]).abs() <= 1e-9 * sb_ && on_line(rows, p[1], sb_))
    };
    if trim.closed.iter().all(|(_, l)| (0..l.len()).all(|i| on_grid(l[i], l[(i + 1) % l.len()]))) {
        return None;
    }
    let (sa, sb) = (na as f64 / (trim.a1 - trim.a0), nb as f64 / (trim.b1 - trim.b0));
    if !(sa.is_finite() && sb.is_finite() && sa > 0.0 && sb > 0.0) {
        return None;
    }
    // scaled so that a grid cell is about a unit square
    let scaled = |a: f64, b: f64| [(a - trim.a0) * sa, (b - trim.b0) * sb];
    let stride = rows.len();
    // grid nodes closer than half a cell to a loop are left out
    let mut near = vec![false; cols.len() * stride];
    for (_, l) in &trim.closed {
        let n = l.len();
        for i in 0..n {
            let (p, q) = (scaled(l[i][0], l[i][1]), scaled(l[(i + 1) % n][0], l[(i + 1) % n][1]));
            let (alo, ahi) = (p[0].min(q[0]) - 0.5, p[0].max(q[0]) + 0.5);
            let (blo, bhi) = (p[1].min(q[1]) - 0.5, p[1].max(q[1]) + 0.5);
            let ci0 = cols.partition_point(|&c| (c - trim.a0) * sa < alo);
            let ci1 = cols.partition_point(|&c| (c - trim.a0) * sa <= ahi);
            let rj0 = (blo.ceil().max(0.0) as usize).min(stride);
            let rj1 = ((bhi.floor() + 1.0).max(0.0) as usize).min(stride);
            let d = [q[0] - p[0], q[1] - p[1]];
            let dd = d[0] * d[0] + d[1] * d[1];
            for (ci, &c) in cols.iter().enumerate().take(ci1).skip(ci0) {
                for rj in rj0..rj1 {
                    let x = scaled(c, rows[rj]);
                    let w = [x[0] - p[0], x[1] - p[1]];
                    let t = if dd > 0.0 { ((w[0] * d[0] + w[1] * d[1]) / dd).clamp(0.0, 1.0) } else { 0.0 };
                    let e = [w[0] - t * d[0], w[1] - t * d[1]];
                    if e[0] * e[0] + e[1] * e[1] < 0.25 {
                        near[ci * stride + rj] = true;
                    }
                }
            }
        }
    }
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> = ConstrainedDelaunayTriangulation::new();
    // per vertex (by handle index): its (a, b) and, for a loop point, its 3-D point
    let mut src: Vec<([f64; 2], Option<V3>)> = Vec::new();
    let mut insert = |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, ab: [f64; 2], p: Option<V3>| -> Option<spade::handles::FixedVertexHandle> {
        let x = scaled(ab[0], ab[1]);
        let h = cdt.insert(Point2::new(x[0], x[1])).ok()?;
        if h.index() == src.len() {
            src.push((ab, p));
        }
        Some(h)
    };
    // grid position → vertex, for the grid nodes inserted and the points of edges
    // along grid lines that fall on grid nodes
    let mut node: Vec<Option<spade::handles::FixedVertexHandle>> = vec![None; cols.len() * stride];
    let line_of = |lines: &[f64], x: f64, span: f64| -> Option<usize> {
        let i = lines.partition_point(|&c| c < x);
        [i.wrapping_sub(1), i].into_iter().find(|&j| j < lines.len() && (lines[j] - x).abs() <= 1e-9 * span)
    };
    let mut chains = Vec::with_capacity(trim.closed.len());
    for (li, l) in &trim.closed {
        let pts3 = &loops.get(*li)?.pts;
        if pts3.len() != l.len() {
            return None;
        }
        let n = l.len();
        let mut chain = Vec::with_capacity(n);
        for i in 0..n {
            let (p, q) = (l[i], l[(i + 1) % n]);
            chain.push(insert(&mut cdt, p, Some(pts3[i]))?);
            // an edge along a grid line (a cylinder's rim or seam, a rectangle's side)
            // is cut where the grid's lines cross it, so the triangles beside it are
            // the grid's own; any other piece into pieces no longer than a cell
            let along = [(q[0] - p[0]).abs() <= 1e-9 * (trim.a1 - trim.a0), (q[1] - p[1]).abs() <= 1e-9 * (trim.b1 - trim.b0)];
            if along[0] != along[1] {
                let (lines, d) = if along[1] { (cols, 0usize) } else { (rows, 1usize) };
                // the grid line the edge runs on, if any
                let on = if along[1] { line_of(rows, p[1], trim.b1 - trim.b0) } else { line_of(cols, p[0], trim.a1 - trim.a0) };
                let (lo, hi) = (p[d].min(q[d]), p[d].max(q[d]));
                let first = lines.partition_point(|&c| c <= lo);
                let mut cuts: Vec<(f64, usize)> =
                    (first..lines.len()).take_while(|&k| lines[k] < hi).take(100_000).map(|k| ((lines[k] - p[d]) / (q[d] - p[d]), k)).collect();
                cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
                for (t, k) in cuts.into_iter().filter(|c| c.0 > 1e-9 && c.0 < 1.0 - 1e-9) {
                    let h = insert(&mut cdt, [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])], None)?;
                    if let Some(j) = on {
                        let (ci, rj) = if along[1] { (k, j) } else { (j, k) };
                        node[ci * stride + rj] = Some(h);
                    }
                    chain.push(h);
                }
            } else {
                let (x, y) = (scaled(p[0], p[1]), scaled(q[0], q[1]));
                let len = ((y[0] - x[0]).powi(2) + (y[1] - x[1]).powi(2)).sqrt();
                let pieces = len.ceil().min(1e5) as usize;
                for k in 1..pieces {
                    let t = k as f64 / pieces as f64;
                    chain.push(insert(&mut cdt, [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])], None)?);
                }
            }
        }
        chains.push(chain);
    }
    for chain in &chains {
        let n = chain.len();
        for i in 0..n {
            let (h, k) = (chain[i], chain[(i + 1) % n]);
            if h == k {
                continue;
            }
            if !cdt.can_add_constraint(h, k) {
                return None;
            }
            cdt.add_constraint(h, k);
        }
    }
    let mut interior = 0usize;
    for (ci, &a) in cols.iter().enumerate() {
        for (rj, &b) in rows.iter().enumerate() {
            let k = ci * stride + rj;
            if inside[k] && !near[k] {
                node[k] = Some(insert(&mut cdt, [a, b], None)?);
                interior += 1;
            }
        }
    }
    // away from the loops, and beside edges along grid lines, the triangles are the
    // grid's: each whole cell split along the same diagonal (a Delaunay triangulation
    // of a square grid picks its diagonals at random, and on a curved face
    // alternating diagonals are creases)
    let mut diagonals = std::collections::HashSet::new();
    for ci in 0..na {
        for rj in 0..nb {
            let k = ci * stride + rj;
            if let (Some(h), Some(_), Some(g), Some(_)) = (node[k], node[k + stride], node[k + stride + 1], node[k + 1]) {
                if h != g && !cdt.exists_constraint(h, g) && cdt.can_add_constraint(h, g) {
                    cdt.add_constraint(h, g);
                    diagonals.insert((h.index().min(g.index()), h.index().max(g.index())));
                }
            }
        }
    }
    if interior == 0 && !plane {
        return None;
    }
    if src.len() != cdt.num_vertices() {
        return None;
    }
    // parity of the loops' constraint edges crossed from the outer face (not the
    // grid's diagonals)
    let loop_edge = |e: spade::handles::DirectedEdgeHandle<'_, Point2<f64>, (), spade::CdtEdge<()>, ()>| -> bool {
        let [v, w] = e.vertices().map(|v| v.fix().index());
        cdt.is_constraint_edge(e.as_undirected().fix()) && !diagonals.contains(&(v.min(w), v.max(w)))
    };
    let mut state: Vec<Option<bool>> = vec![None; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for e in cdt.directed_edges() {
        if e.face().is_outer() {
            if let Some(f) = e.rev().face().as_inner() {
                if state[f.fix().index()].is_none() {
                    state[f.fix().index()] = Some(loop_edge(e));
                    stack.push(f.fix());
                }
            }
        }
    }
    while let Some(f) = stack.pop() {
        let ins = state[f.index()].unwrap_or(false);
        for e in cdt.face(f).adjacent_edges() {
            if let Some(g) = e.rev().face().as_inner() {
                if state[g.fix().index()].is_none() {
                    state[g.fix().index()] = Some(ins ^ loop_edge(e));
                    stack.push(g.fix());
                }
            }
        }
    }
    // the vertices: loop points as given where they lie on the surface to rounding
    let centre = [0.5 * (trim.a0 + trim.a1), 0.5 * (trim.b0 + trim.b1)];
    let on_surface = 1e-9 * diag.max(1e-300);
    let mut index = vec![u32::MAX; src.len()];
    let mut out = Conforming { points: Vec::new(), normals: Vec::new(), uv: Vec::new(), triangles: Vec::new(), area: 0.0 };
    let uv_ccw_wanted = normal_sign > 0.0;
    for f in cdt.inner_faces() {
        if state[f.fix().index()] != Some(true) {
            continue;
        }
        let vs = f.vertices().map(|v| v.fix().index());
        let mut ids = [0u32; 3];
        for (slot, &vi) in ids.iter_mut().zip(&vs) {
            if index[vi] == u32::MAX {
                let (ab, given) = src[vi];
                let uv = trim.to_uv(ab[0], ab[1]);
                let on = surf.eval(uv[0], uv[1]);
                let p = match given {
                    Some(g) if dist(g, on) <= on_surface => g,
                    _ => on,
                };
                let mut n = surf.normal(uv[0], uv[1]);
                if !n.iter().all(|x| x.is_finite()) || norm(n) < 0.5 {
                    // a singular point (cone apex, pole): the normal just inside
                    let w = trim.to_uv(ab[0] + 1e-6 * (centre[0] - ab[0]), ab[1] + 1e-6 * (centre[1] - ab[1]));
                    n = surf.normal(w[0], w[1]);
                }
                if !(p.iter().all(|x| x.is_finite()) && n.iter().all(|x| x.is_finite())) {
                    return None;
                }
                index[vi] = out.points.len() as u32;
                out.points.push(p);
                out.normals.push([n[0] * normal_sign, n[1] * normal_sign, n[2] * normal_sign]);
                out.uv.push(uv);
            }
            *slot = index[vi];
        }
        let (pa, pb, pc) = (out.points[ids[0] as usize], out.points[ids[1] as usize], out.points[ids[2] as usize]);
        let area = tri_area(pa, pb, pc);
        if area <= 1e-300 {
            continue;
        }
        let (ua, ub, uc) = (out.uv[ids[0] as usize], out.uv[ids[1] as usize], out.uv[ids[2] as usize]);
        let orient = (ub[0] - ua[0]) * (uc[1] - ua[1]) - (uc[0] - ua[0]) * (ub[1] - ua[1]);
        out.triangles.push(if (orient > 0.0) == uv_ccw_wanted { ids } else { [ids[0], ids[2], ids[1]] });
        out.area += area;
    }
    if out.triangles.is_empty() || out.points.len() >= u32::MAX as usize {
        return None;
    }
    Some(out)
}

/// A plane frame whose x axis follows the principal direction of the boundary
/// points, so that long thin faces get a grid aligned with them.
pub(crate) fn aligned_plane(f: Frame, pts: &[V3]) -> Frame {
    if pts.len() < 3 {
        return f;
    }
    let loc: Vec<[f64; 2]> = pts
        .iter()
        .map(|&p| {
            let l = f.local(p);
            [l[0], l[1]]
        })
        .collect();
    let n = loc.len() as f64;
    let mx = loc.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = loc.iter().map(|p| p[1]).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in &loc {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    if !theta.is_finite() {
        return f;
    }
    let (s, c) = theta.sin_cos();
    let x = [c * f.x[0] + s * f.y[0], c * f.x[1] + s * f.y[1], c * f.x[2] + s * f.y[2]];
    let y = cross(f.z, x);
    Frame { o: f.o, x, y, z: f.z }
}
