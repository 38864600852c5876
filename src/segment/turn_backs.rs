//! Stage 7, turn-backs: moves out of each curved segment the triangles past a turn
//! of its Gauss image (where `t` runs against the segment's direction) to the
//! neighbour they belong to.
//!
//! Takes the built segments and the segment of every triangle with the segments'
//! kinds; returns a new assignment and kinds (or `None` when nothing moved), which
//! the caller builds again.
use super::records::within;
use super::{Frame, Segment};
use crate::estimate::{scale, Estimates, FastMap, NO_TRIANGLE};
use crate::mesh::Mesh;

/// Sign and size of `∂t/∂y` over a triangle in a segment's frame: the gradient of the
/// slope `t = −n_y/n_z` of its corner normals, linear over the triangle's projection
/// to the local xy-plane. `None` where a corner is singular or the projection degenerate.
fn slope_gradient_y(mesh: &Mesh, est: &Estimates, frame: &Frame, t: usize) -> Option<f64> {
    let corners = est.corner_slots[t];
    let mut tv = [0.0; 3];
    for k in 0..3 {
        let c = corners[k] as usize;
        if est.singular[c] {
            return None;
        }
        tv[k] = frame.slope(est.normals[c])?;
    }
    let q = mesh.triangles[t].map(|v| frame.to_local(mesh.positions[v as usize]));
    let (x1, y1, x2, y2) = (q[1][0] - q[0][0], q[1][1] - q[0][1], q[2][0] - q[0][0], q[2][1] - q[0][1]);
    let det = x1 * y2 - x2 * y1;
    if !(det.abs() > 1e-300) {
        return None;
    }
    let (d1, d2) = (tv[1] - tv[0], tv[2] - tv[0]);
    let gy = (x1 * d2 - x2 * d1) / det;
    gy.is_finite().then_some(gy)
}

/// Moves out of each curved segment the triangles that lie past a turn of its Gauss
/// image: connected groups of triangles at the segment's border on which `t` runs
/// against the segment's majority direction (`∂t/∂y` of the minority sign). They come
/// from weak-signal triangles near an inflection generator, which may join either
/// side while the regions grow; on the wrong side `t` is not monotone and no type-(3)
/// surface can follow them (MATH.md §7). Each group goes to the curved neighbour it
/// shares most edges with, or becomes a segment of its own. Returns the new
/// assignment, or `None` when nothing moved.
pub(super) fn peel_turn_backs(
    mesh: &Mesh,
    est: &Estimates,
    segments: &[Segment],
    seg_of: &[u32],
    planar_of: &[bool],
    cos_merge: f64,
) -> Option<(Vec<u32>, Vec<bool>)> {
    let topo = &est.topology;
    let peel = Peel { mesh, est, segments, seg_of, planar_of, cos_merge };
    let mut out = seg_of.to_vec();
    let mut planar = planar_of.to_vec();
    let mut moved = false;
    for (sid, seg) in segments.iter().enumerate() {
        if seg.is_planar() || seg.stats.t_reversal_fraction <= 0.0 {
            continue;
        }
        let minority = peel.minority(seg);
        if minority.is_empty() {
            continue;
        }
        // flood from the border through minority triangles
        let on_border = |t: u32| topo.adjacent[t as usize].iter().any(|&u| u == NO_TRIANGLE || seg_of[u as usize] != sid as u32);
        let mut seen: FastMap<u32, ()> = FastMap::default();
        for &start in minority.keys() {
            if seen.contains_key(&start) || !on_border(start) {
                continue;
            }
            let group = peel.group(sid, &minority, &mut seen, start);
            // a group is peeled only while the segment keeps most of its area
            let garea: f64 = group.iter().map(|&t| topo.areas[t as usize]).sum();
            if garea > 0.25 * seg.stats.area {
                continue;
            }
            let target = peel.target(sid, &group, &mut planar);
            for &t in &group {
                out[t as usize] = target;
            }
            moved = true;
        }
    }
    moved.then_some((out, planar))
}

/// What the peeling reads: the built segments and their assignment.
struct Peel<'a> {
    mesh: &'a Mesh,
    est: &'a Estimates,
    segments: &'a [Segment],
    seg_of: &'a [u32],
    planar_of: &'a [bool],
    cos_merge: f64,
}

impl Peel<'_> {
    /// The triangles of curved segment `seg` on which `∂t/∂y` has the minority sign
    /// (by area × |∂t/∂y|).
    fn minority(&self, seg: &Segment) -> FastMap<u32, ()> {
        let (mesh, est, topo) = (self.mesh, self.est, &self.est.topology);
        let gy: Vec<(u32, f64)> = seg.triangles.iter().filter_map(|&t| slope_gradient_y(mesh, est, &seg.frame, t as usize).map(|g| (t, g))).collect();
        let (pos, neg) = gy.iter().fold((0.0, 0.0), |(p, n), &(t, g)| {
            let w = topo.areas[t as usize] * g.abs();
            if g > 0.0 {
                (p + w, n)
            } else {
                (p, n + w)
            }
        });
        let major = if pos >= neg { 1.0 } else { -1.0 };
        gy.iter().filter(|&&(_, g)| g * major < 0.0).map(|&(t, _)| (t, ())).collect()
    }

    /// The connected group of `minority` triangles of segment `sid` from `start`,
    /// in breadth-first order (each marked `seen`).
    fn group(&self, sid: usize, minority: &FastMap<u32, ()>, seen: &mut FastMap<u32, ()>, start: u32) -> Vec<u32> {
        let (topo, seg_of) = (&self.est.topology, self.seg_of);
        let mut group = vec![start];
        seen.insert(start, ());
        let mut i = 0;
        while i < group.len() {
            let t = group[i];
            i += 1;
            for &u in &topo.adjacent[t as usize] {
                if u != NO_TRIANGLE && seg_of[u as usize] == sid as u32 && minority.contains_key(&u) && !seen.contains_key(&u) {
                    seen.insert(u, ());
                    group.push(u);
                }
            }
        }
        group
    }

    /// Where a `group` peeled from segment `sid` goes: the curved neighbour sharing
    /// most edges with it that holds its normals in its cone, else a new curved
    /// segment (pushed to `planar`).
    fn target(&self, sid: usize, group: &[u32], planar: &mut Vec<bool>) -> u32 {
        let (est, topo, seg_of, planar_of, segments, cos_merge) = (self.est, &self.est.topology, self.seg_of, self.planar_of, self.segments, self.cos_merge);
        let mut votes: FastMap<u32, usize> = FastMap::default();
        for &t in group {
            for &u in &topo.adjacent[t as usize] {
                if u != NO_TRIANGLE {
                    let o = seg_of[u as usize];
                    if o != sid as u32 && !planar_of[o as usize] {
                        *votes.entry(o).or_default() += 1;
                    }
                }
            }
        }
        // the neighbour must hold the group's normals in its cone
        votes
            .into_iter()
            .filter(|&(o, _)| {
                // the frame's e_z has a canonical sign, not the normals' orientation
                let ez = segments[o as usize].frame.axes[2];
                [ez, scale(ez, -1.0)].into_iter().any(|axis| group.iter().all(|&t| within(est, t as usize, axis, cos_merge)))
            })
            .max_by_key(|&(o, c)| (c, std::cmp::Reverse(o)))
            .map(|(o, _)| o)
            .unwrap_or_else(|| {
                planar.push(false);
                (planar.len() - 1) as u32
            })
    }
}
