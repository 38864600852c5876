//! Rulings two curved segments share, and which of them their fits end on with one
//! tangent plane (G1 joins by fixed boundary planes, §4.2).
use super::planar::{plane_of, principal_axis};
use super::samples::{SegmentSamples, SharedChain};
use super::segment_fit::RulingJoin;
use crate::dual::{dot3, norm3, sub3};
use crate::segment::Frame;

/// Largest angle between the two sides' mean normals along a shared ruling for the
/// segments to be joined G1 (a larger one is a crease, and each side keeps its own fit).
pub const JOIN_MAX_ANGLE_DEG: f64 = 5.0;

/// As [`JOIN_MAX_ANGLE_DEG`] for exact normals (CAD faces): there a G1 edge has equal
/// normals to rounding, and anything visibly apart is a real crease.
pub const JOIN_MAX_ANGLE_CAD_DEG: f64 = 0.05;

/// True when the tangent planes turn on through the shared plane `normal` from `a` into
/// `b` (the slope `t` of `a`'s frame passes the plane's value, as where a cone is split
/// to keep its normals in one cone), false when they turn back (an inflection
/// generator) or cannot be told.
pub(crate) fn continues_across(a: &SegmentSamples, b: &SegmentSamples, normal: &[f64; 3]) -> bool {
    let Ok(frame) = Frame::from_normals(&a.points, &a.normals) else { return false };
    let slope = |n: &[f64; 3]| {
        let mut l = frame.normal_to_local(n);
        if l[2] < 0.0 {
            l = l.map(|v| -v);
        }
        (l[2] > 0.2).then(|| -l[1] / l[2])
    };
    let Some(te) = slope(normal) else { return false };
    let stride = |n: usize| n.div_ceil(4096).max(1);
    let ta: Vec<f64> = a.normals.iter().step_by(stride(a.normals.len())).filter_map(slope).collect();
    let mut tb: Vec<f64> = b.normals.iter().step_by(stride(b.normals.len())).filter_map(slope).collect();
    if ta.is_empty() || tb.is_empty() {
        return false;
    }
    let (lo, hi) = ta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &t| (l.min(t), h.max(t)));
    let at_end = (te - hi).abs() < (te - lo).abs();
    tb.sort_by(f64::total_cmp);
    let median = tb[tb.len() / 2];
    if at_end {
        median > te
    } else {
        median < te
    }
}

/// The ruling joins of each segment (chain index, join): every straight chain shared
/// by two curved segments whose normals along it agree (within
/// [`JOIN_MAX_ANGLE_DEG`]) becomes one line and one tangent plane that both fits end
/// on. The line is the least-squares line of the chain's points, cut at the
/// projections of its ends; the plane's normal is the mean of both sides' normals
/// there. Deciding them from the data of both sides (rather than from whichever side
/// is fitted first) keeps the join symmetric: near an inflection generator the
/// tangent plane barely turns, so one side's fitted end plane can differ from the
/// other side's data by more than its fit did.
pub fn ruling_joins(segments: &[SegmentSamples], chains: &[SharedChain], max_angle_deg: f64) -> RulingJoins {
    let mut out = vec![Vec::new(); segments.len()];
    let mut not_joined = Vec::new();
    let mut inflection = Vec::new();
    let mut planes: Vec<Option<([f64; 3], [f64; 3])>> = vec![None; segments.len()];
    // the current chain's vertices as bits over the vertex ids (set and cleared per
    // chain): the sides' samples are scanned for them, ~10⁶ tests on a large mesh
    let bits_len = chains.iter().flat_map(|c| c.vertices.iter()).max().map_or(0, |&v| v as usize / 64 + 1);
    let mut wanted_bits = vec![0u64; bits_len];
    let mut last_set: &[u32] = &[];
    for (ci, c) in chains.iter().enumerate() {
        let (Some(sa), Some(sb)) = (segments.get(c.a), segments.get(c.b)) else { continue };
        if (sa.planar && sb.planar) || c.points.len() < 2 || !c.is_straight(1e-6) {
            continue;
        }
        // a planar side gives the plane itself (a flange and its bend)
        let mut plane_side = None;
        for (si, s) in [(c.a, sa), (c.b, sb)] {
            if s.planar {
                plane_side = Some(*planes[si].get_or_insert_with(|| plane_of(s)));
            }
        }
        for &v in last_set {
            wanted_bits[v as usize / 64] = 0;
        }
        for &v in &c.vertices {
            wanted_bits[v as usize / 64] |= 1 << (v % 64);
        }
        last_set = &c.vertices;
        let bits = &wanted_bits;
        let wanted = |v: u32| bits.get(v as usize / 64).is_some_and(|w| w >> (v % 64) & 1 == 1);
        let side_mean = |s: &SegmentSamples| {
            let mut m = [0.0; 3];
            let mut first: Option<[f64; 3]> = None;
            // (a sample of no weight, a cone's apex, has no normal of its own)
            let weighed = s.source_vertex.iter().zip(&s.weights).any(|(v, w)| wanted(*v) && *w > 0.0);
            for ((v, n), w) in s.source_vertex.iter().zip(&s.normals).zip(&s.weights) {
                if wanted(*v) && (*w > 0.0 || !weighed) {
                    let f = *first.get_or_insert(*n);
                    let sg = if dot3(f, n) < 0.0 { -1.0 } else { 1.0 };
                    m = [m[0] + sg * n[0], m[1] + sg * n[1], m[2] + sg * n[2]];
                }
            }
            let l = norm3(m);
            (l > 0.0).then(|| m.map(|v| v / l))
        };
        let side = |s: &SegmentSamples| if s.planar { plane_side.map(|p| p.1) } else { side_mean(s) };
        let (Some(na), Some(mut nb)) = (side(sa), side(sb)) else { continue };
        if dot3(na, nb) < 0.0 {
            nb = nb.map(|v| -v);
        }
        if dot3(na, nb) < max_angle_deg.to_radians().cos() {
            let angle = dot3(na, nb).clamp(-1.0, 1.0).acos().to_degrees();
            not_joined.push((ci, format!("a crease: the sides' normals differ by {angle:.3}° (limit {max_angle_deg}°)")));
            continue;
        }
        let normal = match plane_side {
            Some((_, n)) => n,
            None => {
                let m = [na[0] + nb[0], na[1] + nb[1], na[2] + nb[2]];
                let l = norm3(m);
                m.map(|v| v / l)
            }
        };
        if plane_side.is_none() && !continues_across(sa, sb, &normal) {
            // an inflection generator: the slope t of both sides turns back at the
            // ruling, where the dual curve's U'' is unbounded (U ≈ U₀ + U₀'(t − t_e) +
            // c |t − t_e|^{3/2}); a spline made to end there with the exact plane and
            // ruling may wiggle between sparse data. Joined, but each joined fit is
            // checked ([`inflection_join_trouble`]) and refitted alone if it folds.
            inflection.push(ci);
        }
        // least-squares line: centroid and principal direction of the chain's points
        let (cen, dir) = principal_axis(&c.points, true);
        let on_line = |p: &[f64; 3]| {
            let s = dot3(sub3(p, cen), dir);
            [cen[0] + s * dir[0], cen[1] + s * dir[1], cen[2] + s * dir[2]]
        };
        let (mut p, mut q) = (on_line(&c.points[0]), on_line(&c.points[c.points.len() - 1]));
        if let Some((o, n)) = plane_side {
            // the line in the plane, so that the planar face holds it exactly
            for x in [&mut p, &mut q] {
                let d = dot3(sub3(*x, o), n);
                *x = [x[0] - d * n[0], x[1] - d * n[1], x[2] - d * n[2]];
            }
        }
        let on_chain = |s: &SegmentSamples| s.source_vertex.iter().enumerate().filter(|(_, &v)| wanted(v)).map(|(i, _)| i).collect();
        // against a planar face only its plane is imposed: the curved side's fit says
        // where it touches it (the chain may run a row of facets off the true line)
        // (but a cone fan's shared edge runs from its apex: it is a ruling itself)
        let fan_edge = [sa, sb]
            .iter()
            .any(|s| s.apex.is_some_and(|a| c.points.iter().any(|p| norm3(sub3(p, a)) <= 1e-12 * norm3(sub3(c.points[0], c.points[c.points.len() - 1])))));
        let plane_only = plane_side.is_some() && !fan_edge;
        out[c.a].push((ci, RulingJoin { p, q, normal, samples: on_chain(sa), plane_only }));
        out[c.b].push((ci, RulingJoin { p, q, normal, samples: on_chain(sb), plane_only }));
    }
    RulingJoins { per_segment: out, not_joined, inflection }
}

/// The joins [`ruling_joins`] decides on.
#[derive(Clone, Debug, Default)]
pub struct RulingJoins {
    /// for each segment: (chain index, the join its fit should end on); for a planar
    /// segment, the rulings its curved neighbours end on (its outline is snapped to them)
    pub per_segment: Vec<Vec<(usize, RulingJoin)>>,
    /// straight chains between curved segments that are not joined: (chain index, why)
    pub not_joined: Vec<(usize, String)>,
    /// the joined chains that are inflection generators (ascending)
    pub inflection: Vec<usize>,
}
