//! The 3D pictures' scene: the oblique and top views, the input decimated to what a
//! picture shows (a stratified subset), and its triangles projected and sorted by depth.
use super::pictures::legend_lines;
use super::{bbox3, SegmentView, MAX_TRIANGLES};
use crate::dual::{cross3, dot3, norm3, sub3};
use std::fmt::Write as _;

/// An orthographic view: rows of `r` are screen x, screen y (up) and the direction
/// towards the viewer.
#[derive(Clone, Copy, Debug)]
pub(crate) struct View3 {
    pub(super) r: [[f64; 3]; 3],
}

impl View3 {
    pub(super) fn apply(&self, p: &[f64; 3]) -> [f64; 3] {
        [dot3(self.r[0], p), dot3(self.r[1], p), dot3(self.r[2], p)]
    }
    /// Turned by `yaw` about screen y, then `pitch` about screen x.
    pub(super) fn turned(&self, yaw: f64, pitch: f64) -> View3 {
        let (cy, sy, cp, sp) = (yaw.cos(), yaw.sin(), pitch.cos(), pitch.sin());
        let x = [0, 1, 2].map(|k| cy * self.r[0][k] - sy * self.r[2][k]);
        let z = [0, 1, 2].map(|k| sy * self.r[0][k] + cy * self.r[2][k]);
        let y = self.r[1];
        View3 { r: [x, [0, 1, 2].map(|k| cp * y[k] - sp * z[k]), [0, 1, 2].map(|k| sp * y[k] + cp * z[k])] }
    }
}

pub(crate) struct Views {
    pub(super) top: View3,
    pub(super) oblique: View3,
    pub(super) back: View3,
}

impl Views {
    /// Views from the principal axes of all input points: the top view looks along
    /// the least axis, so it shows the input's largest extent.
    pub(super) fn new(segs: &[SegmentView]) -> Views {
        let pts: Vec<&[f64; 3]> = segs.iter().flat_map(|s| s.points.iter()).filter(|p| p.iter().all(|v| v.is_finite())).collect();
        let n = pts.len().max(1) as f64;
        let c = pts.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        for p in &pts {
            let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
            m += d * d.transpose();
        }
        let e = m.symmetric_eigen();
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| e.eigenvalues[b].total_cmp(&e.eigenvalues[a]));
        let col = |i: usize| {
            let v = e.eigenvectors.column(i);
            [v[0], v[1], v[2]]
        };
        let (ex, ey) = (col(idx[0]), col(idx[1]));
        let ez = cross3(ex, ey);
        let ok = [ex, ey, ez].iter().all(|v| v.iter().all(|x| x.is_finite())) && norm3(ez) > 0.5;
        let top = View3 { r: if ok { [ex, ey, ez] } else { [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] } };
        let oblique = top.turned(30f64.to_radians(), 35f64.to_radians());
        let back = top.turned(210f64.to_radians(), -35f64.to_radians());
        Views { top, oblique, back }
    }
}

/// A picture frame: maps model coordinates (after a view) to SVG pixels, y up.
pub(crate) struct Frame2 {
    pub(super) w: f64,
    pub(super) h: f64,
    pub(super) scale: f64,
    pub(super) ox: f64,
    pub(super) oy: f64,
}

impl Frame2 {
    pub(super) fn fit(lo: [f64; 2], hi: [f64; 2], w: f64, h: f64, pad: f64) -> Frame2 {
        let (dx, dy) = ((hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300));
        let scale = ((w - 2.0 * pad) / dx).min((h - 2.0 * pad) / dy);
        let scale = if scale.is_finite() && scale > 0.0 { scale } else { 1.0 };
        let ox = 0.5 * w - scale * 0.5 * (lo[0] + hi[0]);
        let oy = 0.5 * h + scale * 0.5 * (lo[1] + hi[1]);
        Frame2 { w, h, scale, ox, oy }
    }
    pub(super) fn px(&self, p: [f64; 2]) -> [f64; 2] {
        [self.ox + self.scale * p[0], self.oy - self.scale * p[1]]
    }
}

/// Filled triangles in drawing order, each stroked in its own colour so
/// antialiasing leaves no seams. Colours are CSS classes (the picture's `<style>`),
/// and consecutive triangles of one colour share a `<path>`: a few tens of bytes
/// per triangle.
#[derive(Default)]
pub(crate) struct Triangles {
    pub(super) classes: Vec<(String, String)>,
    pub(super) index: std::collections::HashMap<(String, String), usize>,
    pub(super) body: String,
    pub(super) run: Option<usize>,
}

impl Triangles {
    pub(super) fn add(&mut self, fill: &str, stroke: &str, q: &[[f64; 2]; 3]) {
        let key = (fill.to_string(), stroke.to_string());
        let n = self.classes.len();
        let c = *self.index.entry(key.clone()).or_insert(n);
        if c == n {
            self.classes.push(key);
        }
        if self.run != Some(c) {
            if self.run.is_some() {
                self.body.push_str("\"/>");
            }
            let _ = write!(self.body, "<path class=\"t{c}\" d=\"");
            self.run = Some(c);
        }
        let _ = write!(self.body, "M{:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z", q[0][0], q[0][1], q[1][0], q[1][1], q[2][0], q[2][1]);
    }
    pub(super) fn finish(mut self, out: &mut String, id: &str) {
        if self.run.is_some() {
            self.body.push_str("\"/>");
        }
        out.push_str("<style>");
        for (i, (f, s)) in self.classes.iter().enumerate() {
            let _ = write!(out, "#{id} .t{i}{{fill:{f};stroke:{s}}}");
        }
        out.push_str("</style>");
        out.push_str(&self.body);
    }
}

/// Shading steps: coarse enough that neighbouring triangles share a colour.
pub(crate) fn quantise(f: f64, steps: f64) -> f64 {
    (f * steps).round() / steps
}

pub(crate) fn pt(out: &mut String, p: [f64; 2]) {
    let _ = write!(out, "{:.1},{:.1} ", p[0], p[1]);
}

/// A triangle set ready to draw: positions, per-vertex deviation, triangles.
pub(crate) struct DrawMesh {
    pub(super) points: Vec<[f64; 3]>,
    pub(super) deviation: Vec<f64>,
    pub(super) triangles: Vec<[u32; 3]>,
}

/// The segment's triangles, clustered down to about `budget` when there are more:
/// vertices are merged per cell of a grid (positions averaged, the largest deviation
/// kept, so the worst places stay visible), degenerate triangles dropped.
pub(crate) fn decimate(s: &SegmentView, budget: usize) -> DrawMesh {
    let valid = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < s.points.len());
    let tris: Vec<[u32; 3]> = s.triangles.iter().copied().filter(valid).collect();
    if tris.len() <= budget.max(1) {
        return DrawMesh { points: s.points.clone(), deviation: s.deviation.clone(), triangles: tris };
    }
    let area: f64 = tris
        .iter()
        .map(|t| {
            let p = t.map(|v| s.points[v as usize]);
            0.5 * norm3(cross3(sub3(p[1], p[0]), sub3(p[2], p[0])))
        })
        .sum();
    let Some((lo, _)) = bbox3(&s.points) else { return DrawMesh { points: vec![], deviation: vec![], triangles: vec![] } };
    // vertices on the boundary keep their place, so neighbouring segments still meet
    // (while that thins the triangles enough)
    let mut edges: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
    for t in &tris {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut on_boundary = vec![false; s.points.len()];
    for (&(a, b), &c) in &edges {
        if c == 1 {
            on_boundary[a as usize] = true;
            on_boundary[b as usize] = true;
        }
    }
    let mut cell = (area / (0.5 * budget as f64)).sqrt().max(1e-300);
    let mut best = None;
    for round in 0..8 {
        // (after three rounds the boundary is clustered too: a CAD face's triangles
        // are mostly along its edges, and pinned they would not thin at all)
        let pin = round < 3;
        let mut id: std::collections::HashMap<[i64; 3], u32> = std::collections::HashMap::new();
        let mut sum: Vec<([f64; 3], f64, f64)> = Vec::new();
        let map: Vec<u32> = s
            .points
            .iter()
            .zip(&s.deviation)
            .enumerate()
            .map(|(v, (p, d))| {
                let key = if pin && on_boundary[v] { [i64::MIN, v as i64, 0] } else { [0, 1, 2].map(|k| ((p[k] - lo[k]) / cell).floor() as i64) };
                let i = *id.entry(key).or_insert_with(|| {
                    sum.push(([0.0; 3], 0.0, f64::NAN));
                    (sum.len() - 1) as u32
                });
                let e = &mut sum[i as usize];
                for k in 0..3 {
                    e.0[k] += p[k];
                }
                e.1 += 1.0;
                if d.is_finite() {
                    e.2 = if e.2.is_nan() { *d } else { e.2.max(*d) };
                }
                i
            })
            .collect();
        let mut seen = std::collections::HashSet::new();
        let t2: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| t.map(|v| map[v as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter(|t| {
                let mut k = *t;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
        let done = t2.len() <= budget + budget / 3;
        best = Some(DrawMesh { points: sum.iter().map(|e| e.0.map(|v| v / e.1)).collect(), deviation: sum.iter().map(|e| e.2).collect(), triangles: t2 });
        if done {
            break;
        }
        cell *= 1.4;
    }
    best.unwrap_or(DrawMesh { points: vec![], deviation: vec![], triangles: vec![] })
}

/// A fast hasher for the integer keys of the subset (cell coordinates, vertex
/// triples): multiply–rotate (FxHash), deterministic.
#[derive(Default, Clone, Copy)]
pub(crate) struct FxHasher(u64);

impl std::hash::Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

pub(crate) type FxBuild = std::hash::BuildHasherDefault<FxHasher>;

/// The points and triangles to draw of a mesh, at most `budget` triangles when it
/// has more: a stratified subset of the points, one per cell of a uniform grid
/// (the lowest-numbered point of the cell, or `keep` in its cell), every boundary
/// point (so neighbouring segments still meet), and the triangles between the
/// cells' points (a triangle whose corners fall into three different cells becomes
/// the triangle of their representatives, each once). The cell grows until the
/// budget is met; each larger cell clusters the previous level's points and
/// triangles (not the whole mesh again), so the cost is one pass over the mesh.
/// Returns the input indices of the drawn points and the triangles over them.
/// Deterministic.
pub(crate) fn stratified_subset(
    points: &[[f64; 3]],
    triangles: &[[u32; 3]],
    boundary: &[Vec<usize>],
    budget: usize,
    keep: Option<usize>,
) -> (Vec<u32>, Vec<[u32; 3]>) {
    use std::collections::{HashMap, HashSet};
    let n = points.len();
    // (this runs beside the writing of the large files: one thread, no copies)
    let valid = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < n);
    let tris: std::borrow::Cow<[[u32; 3]]> = if triangles.iter().all(valid) {
        std::borrow::Cow::Borrowed(triangles)
    } else {
        std::borrow::Cow::Owned(triangles.iter().copied().filter(valid).collect())
    };
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    if tris.len() <= budget.max(1) || n > u32::MAX as usize {
        return ((0..n as u32).collect(), tris.into_owned());
    }
    // the area sets only the first cell size: from at most 2¹⁶ evenly spaced triangles
    let stride = tris.len().div_ceil(1 << 16);
    let sampled: f64 = tris
        .iter()
        .step_by(stride)
        .map(|t| {
            let p = t.map(|v| points[v as usize]);
            0.5 * norm3(cross3(sub3(p[1], p[0]), sub3(p[2], p[0])))
        })
        .filter(|a| a.is_finite())
        .sum();
    let area = sampled * (tris.len() as f64 / tris.len().div_ceil(stride) as f64);
    let Some((lo, _)) = bbox3(points) else { return (Vec::new(), Vec::new()) };
    let mut on_boundary = vec![false; n];
    for &v in boundary.iter().flatten().filter(|&&v| v < n) {
        on_boundary[v] = true;
    }
    let keep = keep.filter(|&k| k < n);
    // about two triangles per cell of a surface
    let mut cell = (area / (0.5 * budget as f64)).sqrt().max(1e-300);
    // the current level: input index of each node (ascending), triangles over nodes
    let mut nodes: Vec<u32> = (0..n as u32).collect();
    let mut level = tris;
    let mut kept_node = keep.map(|k| k as u32);
    for round in 0..12 {
        let mut id: HashMap<[i64; 3], u32, FxBuild> = HashMap::with_capacity_and_hasher(4 * budget, FxBuild::default());
        // cluster of each node; each cluster's representative (an input index)
        let mut reps: Vec<u32> = Vec::new();
        let mut map = vec![u32::MAX; nodes.len()];
        for (c, &v) in nodes.iter().enumerate() {
            let p = &points[v as usize];
            if !finite(p) {
                continue;
            }
            map[c] = if on_boundary[v as usize] {
                reps.push(v);
                (reps.len() - 1) as u32
            } else {
                let key = [0, 1, 2].map(|k| ((p[k] - lo[k]) / cell).floor() as i64);
                *id.entry(key).or_insert_with(|| {
                    reps.push(v);
                    (reps.len() - 1) as u32
                })
            };
        }
        // the kept point represents its cluster
        let kept_cluster = kept_node.and_then(|k| nodes.binary_search(&k).ok()).map(|c| map[c]).filter(|&c| c != u32::MAX);
        if let (Some(c), Some(k)) = (kept_cluster, kept_node) {
            reps[c as usize] = k;
        }
        let mut seen: HashSet<[u32; 3], FxBuild> = HashSet::with_capacity_and_hasher(2 * budget, FxBuild::default());
        let t2: Vec<[u32; 3]> = level
            .iter()
            .map(|t| t.map(|v| map[v as usize]))
            .filter(|t| t.iter().all(|&c| c != u32::MAX) && t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .filter(|t| {
                let mut k = *t;
                k.sort_unstable();
                seen.insert(k)
            })
            .collect();
        let count = t2.len();
        // only the clusters some triangle uses (and the kept point) are kept, in the
        // order the triangles first use them
        let mut used = vec![u32::MAX; reps.len()];
        let mut drawn: Vec<u32> = Vec::new();
        let renum = |c: u32, used: &mut Vec<u32>, drawn: &mut Vec<u32>| {
            if used[c as usize] == u32::MAX {
                used[c as usize] = drawn.len() as u32;
                drawn.push(reps[c as usize]);
            }
            used[c as usize]
        };
        let t3: Vec<[u32; 3]> = t2.iter().map(|t| t.map(|c| renum(c, &mut used, &mut drawn))).collect();
        if let Some(c) = kept_cluster {
            renum(c, &mut used, &mut drawn);
        }
        if count <= budget || round == 11 {
            return (drawn, t3);
        }
        // the next level clusters this one: its nodes in ascending input order (so a
        // cell's representative is again its lowest-numbered point)
        let mut order: Vec<u32> = (0..drawn.len() as u32).collect();
        order.sort_unstable_by_key(|&i| drawn[i as usize]);
        let mut rank = vec![0u32; drawn.len()];
        for (r, &i) in order.iter().enumerate() {
            rank[i as usize] = r as u32;
        }
        nodes = order.iter().map(|&i| drawn[i as usize]).collect();
        level = t3.iter().map(|t| t.map(|c| rank[c as usize])).collect();
        kept_node = kept_cluster.map(|c| reps[c as usize]);
        // the triangle count goes as the inverse square of the cell size
        cell *= (count as f64 / budget as f64).sqrt().max(1.05) * 1.02;
    }
    (Vec::new(), Vec::new())
}

pub(crate) fn budgets(segs: &[SegmentView]) -> Vec<usize> {
    let total: usize = segs.iter().map(|s| s.triangles.len()).sum::<usize>().max(1);
    segs.iter().map(|s| if total <= MAX_TRIANGLES { s.triangles.len() } else { (MAX_TRIANGLES * s.triangles.len() / total).max(16) }).collect()
}

pub(crate) const W3: f64 = 560.0;

pub(crate) const H3: f64 = 460.0;

/// The frame of a 3D picture: all input points and rulings in view.
pub(crate) fn frame_of(segs: &[SegmentView], view: &View3) -> Frame2 {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in segs.iter().flat_map(|s| s.points.iter().chain(s.rulings.iter().flatten())) {
        let q = view.apply(p);
        if q.iter().all(|v| v.is_finite()) {
            lo = [lo[0].min(q[0]), lo[1].min(q[1])];
            hi = [hi[0].max(q[0]), hi[1].max(q[1])];
        }
    }
    if !(lo[0] <= hi[0]) {
        lo = [0.0, 0.0];
        hi = [1.0, 1.0];
    }
    // the segment legend sits below the drawing
    let legend = 14.0 * legend_lines(segs.len()) as f64;
    let mut fr = Frame2::fit(lo, hi, W3, H3 - legend, 20.0);
    fr.h = H3;
    fr
}

/// Triangles of all segments, depth-sorted back to front: (depth, segment, 2D corners, view normal z, deviation).
#[allow(clippy::type_complexity)]
pub(crate) fn sorted_triangles(segs: &[SegmentView], view: &View3, fr: &Frame2) -> Vec<(f64, usize, [[f64; 2]; 3], f64, f64)> {
    // Sheets modelled as thin solids put two faces within a hair of each other; depth
    // sorting by centroids interleaves them. Triangles facing the viewer (counter-
    // clockwise on screen, outward for consistently oriented input) are drawn as if a
    // hundredth of the model's size nearer, so the near face wins.
    let all_pts: Vec<[f64; 3]> = segs.iter().flat_map(|s| s.points.iter().copied()).collect();
    let bias = bbox3(&all_pts).map_or(0.0, |(lo, hi)| 0.01 * norm3(sub3(hi, lo)));
    let mut all = Vec::new();
    for ((si, s), budget) in segs.iter().enumerate().zip(budgets(segs)) {
        let m = decimate(s, budget);
        let pv: Vec<[f64; 3]> = m.points.iter().map(|p| view.apply(p)).collect();
        for t in &m.triangles {
            let q = t.map(|v| pv[v as usize]);
            if q.iter().flatten().any(|v| !v.is_finite()) {
                continue;
            }
            let n = cross3(sub3(q[1], q[0]), sub3(q[2], q[0]));
            let l = norm3(n);
            let nz = if l > 0.0 { (n[2] / l).abs() } else { 0.0 };
            let depth = (q[0][2] + q[1][2] + q[2][2]) / 3.0 + if n[2] > 0.0 { bias } else { 0.0 };
            let dev = t.iter().map(|&v| m.deviation[v as usize]).fold(f64::NAN, |a, d| {
                if d.is_finite() {
                    if a.is_nan() {
                        d
                    } else {
                        a.max(d)
                    }
                } else {
                    a
                }
            });
            all.push((depth, si, q.map(|p| fr.px([p[0], p[1]])), nz, dev));
        }
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all
}
