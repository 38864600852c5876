//! Distances to the faces as written. A fitted surface is written trimmed to its
//! segment's outline (`surface.step`'s face is the patch over the trim polygon in
//! `(s, t)`), so the deviation the report states is measured to that trimmed face:
//! a point whose foot on the unbounded surface falls outside the trim is measured to
//! the trim's curves instead. For CAD input the faces' boundary edges are measured
//! against every written face as well: a written outline that stops short of the
//! part's edge is a deviation like any other.
use super::run::{SegmentResult, SegmentSamples};
use super::segment_fit::FittedSegment;
use crate::dual::DevelopableType3;
use crate::fit::{foot_point, foot_point_global, DeviationStats};
use crate::geom::{dist, dist_to_segment, dot, sub};

/// The point of the ruling at `t` with local `x`, from `(u₀, u₀', u₀'')` in `a` and
/// the same of `u₁` in `b` (MATH.md §2).
fn ruling_point(a: &[f64; 3], b: &[f64; 3], t: f64, x: f64) -> [f64; 3] {
    [x, -(a[1] + b[1] * x), (a[0] - t * a[1]) + (b[0] - t * b[1]) * x]
}

/// Distance from `p` to the chords of closed loops (first point not repeated).
pub(super) fn loops_distance(p: &[f64; 3], loops: &[Vec<[f64; 3]>]) -> f64 {
    loops.iter().flat_map(|l| (0..l.len()).map(move |i| dist_to_segment(p, l[i], l[(i + 1) % l.len()]))).fold(f64::INFINITY, f64::min)
}

/// Even-odd test of a point against closed polygons, edges binned by their range in
/// the second coordinate.
struct PolygonTest {
    edges: Vec<([f64; 2], [f64; 2])>,
    lo: f64,
    step: f64,
    bins: Vec<Vec<u32>>,
}

impl PolygonTest {
    fn new(loops: &[&[[f64; 2]]]) -> Self {
        let edges: Vec<([f64; 2], [f64; 2])> = loops.iter().flat_map(|l| (0..l.len()).map(move |i| (l[i], l[(i + 1) % l.len()]))).collect();
        let lo = edges.iter().map(|e| e.0[1].min(e.1[1])).fold(f64::INFINITY, f64::min);
        let hi = edges.iter().map(|e| e.0[1].max(e.1[1])).fold(f64::NEG_INFINITY, f64::max);
        let n = edges.len().clamp(1, 1 << 16);
        let step = if hi > lo { (hi - lo) / n as f64 } else { 1.0 };
        let mut bins = vec![Vec::new(); n];
        for (k, e) in edges.iter().enumerate() {
            let (a, b) = (e.0[1].min(e.1[1]), e.0[1].max(e.1[1]));
            let (i0, i1) = (((a - lo) / step) as usize, ((b - lo) / step) as usize);
            for bin in bins.iter_mut().take(i1.min(n - 1) + 1).skip(i0.min(n - 1)) {
                bin.push(k as u32);
            }
        }
        PolygonTest { edges, lo, step, bins }
    }

    fn inside(&self, q: [f64; 2]) -> bool {
        let i = (q[1] - self.lo) / self.step;
        if !(i >= 0.0) || i as usize > self.bins.len() {
            return false;
        }
        let mut inside = false;
        for &k in &self.bins[(i as usize).min(self.bins.len() - 1)] {
            let (a, b) = self.edges[k as usize];
            if (a[1] > q[1]) != (b[1] > q[1]) {
                let s = a[0] + (q[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if s > q[0] {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

/// A curved segment's face as `surface.step` holds it: the patch over its trim
/// polygon in `(s, t)`, or over the whole slab when it is written untrimmed.
struct CurvedFace<'a> {
    f: &'a FittedSegment,
    /// the trim polygon `(s, t)`
    trim: Vec<[f64; 2]>,
    test: PolygonTest,
    /// the trim's vertices on the surface (local frame)
    corners: Vec<[f64; 3]>,
    /// per trim edge: how far its curve's middle lies from its chord
    sag: Vec<f64>,
}

impl<'a> CurvedFace<'a> {
    fn new(f: &'a FittedSegment) -> Self {
        let (t0, t1) = f.surface().space().domain();
        // what `write_outputs` writes: the first loop, when simple; else untrimmed
        let first = f.trim_st.first().cloned().unwrap_or_default();
        let trim = if first.len() >= 3 && crate::develop::self_intersections(&first, 1e-12).is_empty() {
            first
        } else {
            vec![[0.0, t0], [1.0, t0], [1.0, t1], [0.0, t1]]
        };
        let test = PolygonTest::new(&[&trim]);
        let mut face = CurvedFace { f, trim, test, corners: Vec::new(), sag: Vec::new() };
        face.corners = face.trim.iter().map(|q| face.at(*q)).collect();
        let n = face.trim.len();
        face.sag = (0..n)
            .map(|i| {
                let (a, b) = (face.trim[i], face.trim[(i + 1) % n]);
                let m = face.at([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
                let (ca, cb) = (face.corners[i], face.corners[(i + 1) % n]);
                dist(m, [0.5 * (ca[0] + cb[0]), 0.5 * (ca[1] + cb[1]), 0.5 * (ca[2] + cb[2])])
            })
            .collect();
        face
    }

    /// The surface point of patch parameters `(s, t)` (local frame).
    fn at(&self, q: [f64; 2]) -> [f64; 3] {
        let (a, b, _) = self.f.surface().ders2_fast(q[1], usize::MAX);
        let (lo, hi) = self.f.slab;
        ruling_point(&a, &b, q[1], lo + q[0] * (hi - lo))
    }

    /// Whether the foot at `t` of `p` (local frame) lies inside the trim.
    fn foot_inside(&self, p: &[f64; 3], t: f64) -> bool {
        let (a, b, _) = self.f.surface().ders2_fast(t, usize::MAX);
        let r = [1.0, -b[1], b[0] - t * b[1]];
        let x0 = [0.0, -a[1], a[0] - t * a[1]];
        let x = dot(sub(p, x0), r) / dot(r, r);
        let (lo, hi) = self.f.slab;
        self.test.inside([(x - lo) / (hi - lo), t])
    }

    /// Distance from `p` (local frame) to the trimmed face, given its foot `(t, d)` on
    /// the unbounded surface: `d` when the foot lies inside the trim, else the
    /// distance to the nearest trim curve (a point of the face, so never less than
    /// the true distance).
    fn distance(&self, p: &[f64; 3], t: f64, d: f64) -> f64 {
        if self.foot_inside(p, t) {
            return d;
        }
        self.to_boundary(p)
    }

    /// Distance from `p` to the trim's curves: the edges whose chord is near enough
    /// (within twice their sagitta of the nearest), each minimised along its length.
    fn to_boundary(&self, p: &[f64; 3]) -> f64 {
        let n = self.trim.len();
        let chord: Vec<f64> = (0..n).map(|i| dist_to_segment(p, self.corners[i], self.corners[(i + 1) % n])).collect();
        let bound = (0..n).map(|i| chord[i] + 2.0 * self.sag[i]).fold(f64::INFINITY, f64::min);
        let mut best = f64::INFINITY;
        for i in 0..n {
            if chord[i] - 2.0 * self.sag[i] > bound {
                continue;
            }
            let (qa, qb) = (self.trim[i], self.trim[(i + 1) % n]);
            let g = |l: f64| dist(p, self.at([qa[0] + l * (qb[0] - qa[0]), qa[1] + l * (qb[1] - qa[1])]));
            // the best of nine, then golden sections around it
            best = best.min(crate::minimize::sampled_min(&g, 0.0, 1.0, 8).1);
        }
        best
    }
}

/// Replaces each curved segment's deviation by the distances of its samples to the
/// faces as written (see the module doc): a sample whose foot lies inside its face's
/// trim keeps its distance to the surface, one outside is measured to the nearest
/// written face (its own trim curves, or a neighbour); the maximum is the distance to
/// the nearest written face, the rms an upper bound of it. The planar faces' outlines
/// pass through their boundary samples; they keep theirs. `margin` bounds how far a
/// written face may lie from its samples (a few tolerances).
pub fn measure_to_trimmed_faces(segments: &[SegmentSamples], results: &mut [SegmentResult], margin: f64, exact_arcs: bool) {
    use rayon::prelude::*;
    let stats: Vec<Option<(DeviationStats, Vec<f64>)>> = {
        let written = Written::new(segments, results, margin, exact_arcs);
        results
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let SegmentResult::Curved(f) = r else { return None };
                let Face::Curved(face) = &written.faces[i] else { return None };
                let surf: &DevelopableType3 = f.surface();
                let d: Vec<f64> = f
                    .fit
                    .points
                    .par_iter()
                    .with_min_len(1024)
                    .map(|pd| {
                        let (t, d) = foot_point(surf, &pd.p, pd.t);
                        if face.foot_inside(&pd.p, t) {
                            d
                        } else {
                            written.distance(&f.frame.to_world(pd.p)).min(face.to_boundary(&pd.p))
                        }
                    })
                    .collect();
                // a sample may lie nearer another written face than its own (at a
                // join, or a triangle given to the wrong side): the largest distances
                // are measured again to every face, until the next own-face distance
                // cannot raise the maximum
                let mut d = d;
                let mut order: Vec<usize> = (0..d.len()).collect();
                order.sort_by(|&a, &b| d[b].total_cmp(&d[a]).then(a.cmp(&b)));
                let mut top = 0.0f64;
                for &k in &order {
                    if d[k] <= top {
                        break;
                    }
                    d[k] = d[k].min(written.distance(&f.frame.to_world(f.fit.points[k].p)));
                    top = top.max(d[k]);
                }
                Some((DeviationStats::of_distances(&d), d))
            })
            .collect()
    };
    for (r, st) in results.iter_mut().zip(stats) {
        if let (SegmentResult::Curved(f), Some((st, d))) = (r, st) {
            f.fit.deviation = st;
            f.written_deviation = Some(d);
        }
    }
}

enum Face<'a> {
    Planar(PlanarFace),
    Curved(CurvedFace<'a>),
    Circular(CircularTrimmed<'a>),
    RuledCad(RuledCadTrimmed<'a>),
}

/// A ruled CAD face as written: its loops in `(s, t)` for the inside test, in space
/// for the distance to its edges.
struct RuledCadTrimmed<'a> {
    face: &'a crate::ruled_face::RuledCadFace,
    test: PolygonTest,
}

impl<'a> RuledCadTrimmed<'a> {
    fn new(face: &'a crate::ruled_face::RuledCadFace) -> Self {
        let test = PolygonTest::new(&face.loops_st.iter().map(|l| l.as_slice()).collect::<Vec<_>>());
        RuledCadTrimmed { face, test }
    }

    /// The distance to the surface where the point's foot is inside the loops, else
    /// to the nearest edge (the loops' chords).
    fn distance(&self, p: &[f64; 3]) -> f64 {
        let (st, d) = self.face.surface.project_global(p);
        if self.test.inside(st) {
            return d;
        }
        loops_distance(p, &self.face.loops)
    }
}

/// A circular cylinder or cone face as written: its loops in `(u, v)` for the
/// inside test, in space for the distance to its edges.
struct CircularTrimmed<'a> {
    face: &'a crate::circular::CircularFace,
    test: PolygonTest,
}

impl<'a> CircularTrimmed<'a> {
    fn new(face: &'a crate::circular::CircularFace) -> Self {
        let test = PolygonTest::new(&face.loops_uv.iter().map(|l| l.as_slice()).collect::<Vec<_>>());
        CircularTrimmed { face, test }
    }

    /// The distance to the surface where the point's foot is inside the loops, else
    /// to the nearest edge (the loops' chords).
    fn distance(&self, p: &[f64; 3]) -> f64 {
        if self.test.inside(self.face.params(p)) {
            return self.face.surface.distance(p).abs();
        }
        loops_distance(p, &self.face.loops)
    }
}

/// Every face written, and the tree of their boxes (each face's samples widened by
/// the margin).
struct Written<'a> {
    faces: Vec<Face<'a>>,
    boxes: BoxTree,
}

impl<'a> Written<'a> {
    fn new(segments: &[SegmentSamples], results: &'a [SegmentResult], margin: f64, exact_arcs: bool) -> Self {
        let (mut faces, mut boxes) = (Vec::new(), Vec::new());
        for (seg, r) in segments.iter().zip(results) {
            // (no samples: an empty box, never near)
            let (lo, hi) = crate::geom::bbox3(&seg.points).unwrap_or(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]));
            boxes.push((lo.map(|x| x - margin), hi.map(|x| x + margin)));
            let face = match r {
                SegmentResult::Planar { origin, normal, outline, holes, .. } if exact_arcs => {
                    // as written: circles exact, smooth curves on their cubics
                    let dense = |l: &[[f64; 3]]| super::planar::densify_smooth_runs(l, *origin, *normal);
                    let holes: Vec<Vec<[f64; 3]>> = holes.iter().map(|h| dense(h)).collect();
                    Face::Planar(PlanarFace::new(*origin, *normal, &dense(outline), &holes, true))
                }
                SegmentResult::Planar { origin, normal, outline, holes, .. } => Face::Planar(PlanarFace::new(*origin, *normal, outline, holes, false)),
                SegmentResult::Curved(f) => Face::Curved(CurvedFace::new(f)),
                SegmentResult::Circular(c) => Face::Circular(CircularTrimmed::new(&c.face)),
                SegmentResult::RuledCad(c) => Face::RuledCad(RuledCadTrimmed::new(&c.face)),
            };
            faces.push(face);
        }
        Written { faces, boxes: BoxTree::new(boxes) }
    }

    /// Distance from a world point to the nearest written face (faces in the order of
    /// their boxes' distance, until no box is nearer than the nearest face found).
    fn distance(&self, p: &[f64; 3]) -> f64 {
        self.distance_but(p, usize::MAX)
    }

    /// [`Written::distance`] to the faces other than face `skip`.
    fn distance_but(&self, p: &[f64; 3], skip: usize) -> f64 {
        self.boxes.nearest(p, skip, |i| match &self.faces[i] {
            Face::Planar(pf) => pf.distance(p),
            Face::Curved(cf) => {
                let l = cf.f.frame.to_local(p);
                let (t, d) = foot_point_global(cf.f.surface(), &l, 64);
                cf.distance(&l, t, d)
            }
            Face::Circular(cf) => cf.distance(p),
            Face::RuledCad(cf) => cf.distance(p),
        })
    }
}

/// Gap from `p` to the box `[lo, hi]` (0 inside).
fn box_gap(p: &[f64; 3], lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    (0..3).map(|k| (lo[k] - p[k]).max(p[k] - hi[k]).max(0.0).powi(2)).sum::<f64>().sqrt()
}

/// A bounding-volume tree over the written faces' boxes, for the nearest face to a
/// point: each node's box holds its faces' boxes; leaves hold up to
/// [`BoxTree::LEAF`] faces. Before, every query sorted every face's box by its gap
/// (40 % of the whole run on an assembly of 417 faces).
struct BoxTree {
    /// per node: its box, and its children (`Inner`) or its run of `order` (`Leaf`)
    nodes: Vec<([f64; 3], [f64; 3], BoxNode)>,
    /// face indices, each leaf's a contiguous run
    order: Vec<usize>,
    /// each face's box
    boxes: Vec<([f64; 3], [f64; 3])>,
}

#[derive(Clone, Copy)]
enum BoxNode {
    Inner(usize, usize),
    Leaf(usize, usize),
}

impl BoxTree {
    const LEAF: usize = 4;

    fn new(boxes: Vec<([f64; 3], [f64; 3])>) -> Self {
        let mut t = BoxTree { nodes: Vec::new(), order: (0..boxes.len()).collect(), boxes };
        if !t.order.is_empty() {
            t.build(0, t.order.len());
        }
        t
    }

    /// Builds the node over `order[a..b]` (split at the median of the boxes' centres
    /// along the widest extent of the centres) and returns its index.
    fn build(&mut self, a: usize, b: usize) -> usize {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let (mut clo, mut chi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &i in &self.order[a..b] {
            let (l, h) = &self.boxes[i];
            for k in 0..3 {
                lo[k] = lo[k].min(l[k]);
                hi[k] = hi[k].max(h[k]);
                let c = 0.5 * (l[k] + h[k]);
                clo[k] = clo[k].min(c);
                chi[k] = chi[k].max(c);
            }
        }
        let at = self.nodes.len();
        self.nodes.push((lo, hi, BoxNode::Leaf(a, b)));
        if b - a > Self::LEAF {
            let axis = (0..3).max_by(|&i, &j| (chi[i] - clo[i]).total_cmp(&(chi[j] - clo[j]))).unwrap_or(0);
            let mid = a + (b - a) / 2;
            let boxes = &self.boxes;
            let centre = |i: usize| boxes[i].0[axis] + boxes[i].1[axis];
            self.order[a..b].select_nth_unstable_by(mid - a, |&i, &j| centre(i).total_cmp(&centre(j)).then(i.cmp(&j)));
            let left = self.build(a, mid);
            let right = self.build(mid, b);
            self.nodes[at].2 = BoxNode::Inner(left, right);
        }
        at
    }

    /// The least `measure(i)` over the faces `i ≠ skip`: nodes and faces are taken
    /// nearest box first from one heap (faces in the order of their boxes' gaps, as a
    /// sort of all of them would give), stopping where no box is nearer than the least
    /// found: exact as long as no face is nearer to `p` than its box.
    fn nearest(&self, p: &[f64; 3], skip: usize, measure: impl Fn(usize) -> f64) -> f64 {
        use std::cmp::Reverse;
        let mut best = f64::INFINITY;
        let Some(root) = self.nodes.first() else { return best };
        // entries: a node `n` as `n`, a face `i` as `nodes + i`
        let faces_from = self.nodes.len();
        let mut heap = std::collections::BinaryHeap::new();
        heap.push(Reverse(ByGap(box_gap(p, &root.0, &root.1), 0)));
        while let Some(Reverse(ByGap(g, e))) = heap.pop() {
            if g >= best {
                break;
            }
            if e >= faces_from {
                best = best.min(measure(e - faces_from));
                continue;
            }
            match self.nodes[e].2 {
                BoxNode::Inner(l, r) => {
                    for c in [l, r] {
                        let gc = box_gap(p, &self.nodes[c].0, &self.nodes[c].1);
                        if gc < best {
                            heap.push(Reverse(ByGap(gc, c)));
                        }
                    }
                }
                BoxNode::Leaf(a, b) => {
                    for &i in &self.order[a..b] {
                        let gi = box_gap(p, &self.boxes[i].0, &self.boxes[i].1);
                        if i != skip && gi < best {
                            heap.push(Reverse(ByGap(gi, faces_from + i)));
                        }
                    }
                }
            }
        }
        best
    }
}

/// A box gap and a face's or node's index, ordered by the gap (`total_cmp`), then the index.
#[derive(PartialEq)]
struct ByGap(f64, usize);

impl Eq for ByGap {}

impl PartialOrd for ByGap {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for ByGap {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

/// A planar face as written: its plane, outline and holes in plane coordinates.
struct PlanarFace {
    origin: [f64; 3],
    normal: [f64; 3],
    axes: [[f64; 3]; 2],
    loops: Vec<Vec<[f64; 2]>>,
    test: PolygonTest,
    /// the loops' exact arcs with their start angles, where the writer puts circles
    /// back (CAD input)
    arcs: Vec<(crate::arcs::Arc, f64)>,
}

impl PlanarFace {
    fn new(origin: [f64; 3], normal: [f64; 3], outline: &[[f64; 3]], holes: &[Vec<[f64; 3]>], exact_arcs: bool) -> Self {
        let seed = if normal[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let u = crate::dual::cross3(normal, seed);
        let u = u.map(|c| c / crate::dual::norm3(u));
        let v = crate::dual::cross3(normal, u);
        let flat = |l: &[[f64; 3]]| l.iter().map(|p| [dot(sub(p, origin), u), dot(sub(p, origin), v)]).collect::<Vec<_>>();
        let mut loops = vec![flat(outline)];
        loops.extend(holes.iter().map(|h| flat(h)));
        let test = PolygonTest::new(&loops.iter().map(|l| l.as_slice()).collect::<Vec<_>>());
        let mut arcs = Vec::new();
        if exact_arcs {
            // as the STEP writer reads them (its plane frame differs; the arcs do not)
            let mag = outline.iter().chain(holes.iter().flatten()).map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
            for l in &loops {
                let contour = crate::arcs::recognize(l, mag);
                for sp in &contour.spans {
                    if let Some(a) = &sp.arc {
                        arcs.push((*a, a.angle_of(sp.a)));
                    }
                }
            }
        }
        PlanarFace { origin, normal, axes: [u, v], loops, test, arcs }
    }

    fn distance(&self, p: &[f64; 3]) -> f64 {
        let w = sub(p, self.origin);
        let h = dot(w, self.normal);
        let q = [dot(w, self.axes[0]), dot(w, self.axes[1])];
        if self.test.inside(q) {
            return h.abs();
        }
        let mut d2 = f64::INFINITY;
        for l in &self.loops {
            for i in 0..l.len() {
                let (a, b) = (l[i], l[(i + 1) % l.len()]);
                let e = [b[0] - a[0], b[1] - a[1]];
                let l2 = e[0] * e[0] + e[1] * e[1];
                let s = if l2 > 0.0 { (((q[0] - a[0]) * e[0] + (q[1] - a[1]) * e[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
                let (dx, dy) = (q[0] - a[0] - s * e[0], q[1] - a[1] - s * e[1]);
                d2 = d2.min(dx * dx + dy * dy);
            }
        }
        // an arc is nearer than its chords where the point's angle lies on it
        for (a, start) in &self.arcs {
            let phi = a.angle_of(q);
            let along = if a.sweep > 0.0 { (phi - start).rem_euclid(std::f64::consts::TAU) } else { (start - phi).rem_euclid(std::f64::consts::TAU) };
            if along <= a.sweep.abs() {
                let r = ((q[0] - a.centre[0]).powi(2) + (q[1] - a.centre[1]).powi(2)).sqrt();
                d2 = d2.min((r - a.radius).powi(2));
            }
        }
        (d2 + h * h).sqrt()
    }
}

/// Points between a boundary loop's samples wherever the loop runs straight: the
/// reader samples a line edge at its ends and three points between, and a written
/// face that cuts a corner between them (sliced_cylinder.step: 2.6 mm at a point
/// between two samples of a 122 mm line) would go unseen. A segment counts as straight
/// when it is collinear with a neighbouring one (to 1e-9 of its length), or 8 times
/// longer than the loop's median spacing (a line edge sampled at its two ends): its
/// inner points lie on the edge itself; the chords of a circle do not, and stay as
/// they are.
fn densified(lp: &[[f64; 3]]) -> Vec<[f64; 3]> {
    const STEPS: usize = 16;
    let n = lp.len();
    if n < 3 {
        return lp.to_vec();
    }
    let collinear = |a: &[f64; 3], b: &[f64; 3], c: &[f64; 3]| {
        let (u, v) = (sub(b, a), sub(c, b));
        let cr = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let (lu, lv) = (dot(u, u).sqrt(), dot(v, v).sqrt());
        lu > 0.0 && lv > 0.0 && dot(u, v) > 0.0 && dot(cr, cr).sqrt() <= 1e-9 * lu * lv
    };
    // a segment much longer than the loop's usual spacing is a line edge sampled at
    // its ends (the reader samples curves densely: 96 points a turn of a circle)
    let mut lengths: Vec<f64> = (0..n).map(|i| dot(sub(lp[(i + 1) % n], lp[i]), sub(lp[(i + 1) % n], lp[i])).sqrt()).collect();
    let long = {
        lengths.sort_by(f64::total_cmp);
        8.0 * lengths[n / 2]
    };
    let mut out = Vec::with_capacity(n * 2);
    for i in 0..n {
        let (p, q) = (&lp[i], &lp[(i + 1) % n]);
        out.push(*p);
        let straight = collinear(&lp[(i + n - 1) % n], p, q) || collinear(p, q, &lp[(i + 2) % n]) || dist(p, q) > long;
        if straight {
            for k in 1..STEPS {
                let w = k as f64 / STEPS as f64;
                out.push([p[0] + w * (q[0] - p[0]), p[1] + w * (q[1] - p[1]), p[2] + w * (q[2] - p[2])]);
            }
        }
    }
    out
}

/// The largest distance from the CAD faces' boundary edges (the points the reader
/// sampled along them) to the faces written, and where: `None` without points or
/// faces.
pub fn cad_boundary_deviation(
    cad: &crate::io::step_in::CadModel,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    margin: f64,
) -> Option<(f64, [f64; 3])> {
    use rayon::prelude::*;
    let written = Written::new(segments, results, margin, true);
    let points: Vec<[f64; 3]> = cad.faces.iter().flat_map(|f| f.boundary.iter().flat_map(|l| densified(l))).collect();
    if written.faces.is_empty() || points.is_empty() {
        return None;
    }
    let d: Vec<f64> = points.par_iter().with_min_len(64).map(|p| written.distance(p)).collect();
    let (k, m) = d.iter().enumerate().fold((0, f64::NEG_INFINITY), |b, (i, &x)| if x > b.1 { (i, x) } else { b });
    Some((m, points[k]))
}

/// The largest distance from the points of the edges that the cylinder and cone
/// faces share with a neighbour (their loops' points, the cubic through the input
/// edge's samples: [`crate::circular::CircularFace`]) to the nearest other face as
/// written, and where: a neighbour written as a polygon (a planar face whose edge is
/// a curve) cuts the curve's chords. Points farther than `margin` from every other
/// face are on no shared edge and not counted. `None` without such points.
pub fn circular_edge_gaps(segments: &[SegmentSamples], results: &[SegmentResult], margin: f64) -> Option<(f64, [f64; 3])> {
    use rayon::prelude::*;
    if !results.iter().any(|r| matches!(r, SegmentResult::Circular(_) | SegmentResult::RuledCad(_))) {
        return None;
    }
    let written = Written::new(segments, results, margin, true);
    let points: Vec<(usize, [f64; 3])> = results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| match r {
            SegmentResult::Circular(c) => Some(c.face.loops.iter().flatten().map(|p| (i, *p)).collect::<Vec<_>>()),
            SegmentResult::RuledCad(c) => Some(c.face.loops.iter().flatten().map(|p| (i, *p)).collect::<Vec<_>>()),
            _ => None,
        })
        .flatten()
        .collect();
    let d: Vec<f64> = points.par_iter().with_min_len(64).map(|(i, p)| written.distance_but(p, *i)).collect();
    let mut best: Option<(f64, [f64; 3])> = None;
    for ((_, p), &x) in points.iter().zip(&d) {
        if x <= margin && best.is_none_or(|b| x > b.0) {
            best = Some((x, *p));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tree's nearest face is the brute-force one, for any point, with and
    /// without a face skipped (the measure: the distance to the box's centre, never
    /// below the gap to the box).
    #[test]
    fn box_tree_finds_the_nearest_face_as_a_scan_does() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [1usize, 3, 4, 5, 17, 200] {
            let boxes: Vec<([f64; 3], [f64; 3])> = (0..n)
                .map(|_| {
                    let c = [rnd() * 10.0, rnd() * 10.0, rnd() * 10.0];
                    let h = [rnd(), rnd() * 2.0, rnd() * 0.1];
                    ([c[0] - h[0], c[1] - h[1], c[2] - h[2]], [c[0] + h[0], c[1] + h[1], c[2] + h[2]])
                })
                .collect();
            let centre = |i: usize| [0, 1, 2].map(|k| 0.5 * (boxes[i].0[k] + boxes[i].1[k]));
            let tree = BoxTree::new(boxes.clone());
            for _ in 0..200 {
                let p = [rnd() * 12.0 - 1.0, rnd() * 12.0 - 1.0, rnd() * 12.0 - 1.0];
                let skip = if rnd() < 0.5 { (rnd() * n as f64) as usize } else { usize::MAX };
                let measure = |i: usize| crate::geom::dist(p, centre(i));
                let scan = (0..n).filter(|&i| i != skip).map(measure).fold(f64::INFINITY, f64::min);
                assert_eq!(tree.nearest(&p, skip, measure), scan, "{n} boxes, point {p:?}");
            }
        }
        assert_eq!(BoxTree::new(Vec::new()).nearest(&[0.0; 3], usize::MAX, |_| 0.0), f64::INFINITY);
    }
}
