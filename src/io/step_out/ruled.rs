//! Stage: ruled faces and their trims. Takes a [`RuledPatch`] (with, for a trimmed
//! face, its `(s, t)` polygon; for a rational one, its weights) and returns the
//! validated input, the cleaned and oriented trim polygon, the face's truck surface
//! and its boundary [`Segment`]s, each with the exact parameter-space end points
//! its `PCURVE` is written from.
use super::bspline::{eval_patch, interpolate};
use super::entities::homogenize;
use super::geom::pt;
use super::segments::{EdgeGeom, Segment};
use super::text::knots_mults;
use crate::error::{Error, Result};
use crate::geom::signed_area;
use crate::patch::RuledPatch;
use truck_modeling::{BSplineSurface, KnotVec, NurbsSurface, Surface};

// ---------------------------------------------------------------------------
// validation

pub(super) fn check_finite(what: &str, xs: impl IntoIterator<Item = f64>) -> Result<()> {
    if xs.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(Error::NonFinite(what.into()))
    }
}

pub(super) fn validate_patch(patch: &RuledPatch, name: &str) -> Result<()> {
    let k = patch.degree;
    let n = patch.poles_a.len();
    let bad = |m: String| Err(Error::Geometry(format!("ruled face '{name}': {m}")));
    if k == 0 {
        return bad("degree must be at least 1".into());
    }
    if patch.poles_b.len() != n {
        return bad(format!("C_a has {n} poles but C_b has {}", patch.poles_b.len()));
    }
    if n < k + 1 {
        return bad(format!("{n} poles are too few for degree {k}"));
    }
    if patch.knots.len() != n + k + 1 {
        return bad(format!("{} knots for {n} poles of degree {k}, expected {}", patch.knots.len(), n + k + 1));
    }
    check_finite(&format!("ruled face '{name}' knots"), patch.knots.iter().copied())?;
    check_finite(&format!("ruled face '{name}' poles"), patch.poles_a.iter().chain(&patch.poles_b).flatten().copied())?;
    if patch.knots.windows(2).any(|w| w[1] < w[0]) {
        return bad("knots are not sorted".into());
    }
    let kn = &patch.knots;
    let (lo, hi) = (kn[k], kn[n]);
    if kn[..=k].iter().any(|&x| x != lo) || kn[n..].iter().any(|&x| x != hi) {
        return bad(format!("knot vector is not clamped (end knots need multiplicity {})", k + 1));
    }
    if hi <= lo {
        return bad("knot range is empty".into());
    }
    let (_, mults) = knots_mults(&kn[k..=n]);
    if mults.len() > 2 && mults[1..mults.len() - 1].iter().any(|&m| m > k) {
        return bad(format!("an interior knot has multiplicity above the degree {k}"));
    }
    Ok(())
}

fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = crate::geom::orient2;
    let on_seg = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| r[0] >= p[0].min(q[0]) && r[0] <= p[0].max(q[0]) && r[1] >= p[1].min(q[1]) && r[1] <= p[1].max(q[1]);
    let (d1, d2, d3, d4) = (orient(c, d, a), orient(c, d, b), orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && on_seg(c, d, a)) || (d2 == 0.0 && on_seg(c, d, b)) || (d3 == 0.0 && on_seg(a, b, c)) || (d4 == 0.0 && on_seg(a, b, d))
}

/// A trim polygon in `(s, t)` as [`StepFace::RuledTrimmed`](super::StepFace::RuledTrimmed) takes it: clamped into
/// the patch's domain (as the writer clamps it), with repeated points and spikes (a
/// point where the polygon runs straight back the way it came) removed. Both enclose
/// no area, so the trimmed region is unchanged; they arise where several boundary
/// samples map to one point, as at a cone apex on the boundary, where every ruling
/// meets and the samples' `t` is arbitrary; so do the middle points of a run along a
/// side of the domain (samples beyond it, clamped onto it). Returns the polygon
/// unchanged in shape otherwise (fewer than 3 points left means the trim encloses
/// nothing).
pub fn clean_trim(patch: &RuledPatch, boundary: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let k = patch.degree;
    if patch.knots.len() < 2 * k + 2 {
        return boundary.to_vec();
    }
    let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
    // clamped, and snapped onto the sides s = 0 and s = 1 within the writer's own
    // domain tolerance (an apex curve at s = 0 comes back as s ~ 1e-15)
    let snap = |s: f64| {
        if s.abs() <= 1e-9 {
            0.0
        } else if (1.0 - s).abs() <= 1e-9 {
            1.0
        } else {
            s.clamp(0.0, 1.0)
        }
    };
    let mut pts: Vec<[f64; 2]> = boundary.iter().map(|&[s, t]| [snap(s), t.clamp(lo, hi)]).collect();
    // the writer's snap of nearly constant-t segments onto exact rulings
    let n = pts.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i][1] != pts[j][1] && (pts[i][1] - pts[j][1]).abs() <= 1e-12 * (hi - lo) {
            pts[j][1] = pts[i][1];
        }
    }
    // remove repeats and spikes until none is left (each pass removes at least one
    // point or stops)
    loop {
        let n = pts.len();
        if n < 3 {
            return pts;
        }
        let mut drop = None;
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            if b == c || a == b {
                drop = Some(i);
                break;
            }
            let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
            if u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0 {
                drop = Some(i);
                break;
            }
            // a middle point of a run along a side of the domain (where clamping put
            // the points beyond it): the run, zigzag or not, encloses nothing
            let side = |k: usize, v: f64| a[k] == v && b[k] == v && c[k] == v;
            if side(0, 0.0) || side(0, 1.0) || side(1, lo) || side(1, hi) {
                drop = Some(i);
                break;
            }
        }
        match drop {
            Some(i) => {
                pts.remove(i);
            }
            None => return pts,
        }
    }
}

/// Check, clamp into the domain and orient counter-clockwise a trim polygon.
pub(super) fn prepare_trim(patch: &RuledPatch, boundary: &[[f64; 2]], name: &str) -> Result<Vec<[f64; 2]>> {
    let bad = |m: String| Err(Error::Geometry(format!("trimmed face '{name}': {m}")));
    check_finite(&format!("trimmed face '{name}' boundary"), boundary.iter().flatten().copied())?;
    if boundary.len() < 3 {
        return bad(format!("boundary needs at least 3 points, got {}", boundary.len()));
    }
    let k = patch.degree;
    let (lo, hi) = (patch.knots[k], patch.knots[patch.knots.len() - k - 1]);
    let (es, et) = (1e-9, 1e-9 * (hi - lo));
    let mut pts = Vec::with_capacity(boundary.len());
    for (i, &[s, t]) in boundary.iter().enumerate() {
        if s < -es || s > 1.0 + es || t < lo - et || t > hi + et {
            return bad(format!("point {i} ({s}, {t}) lies outside the domain [0, 1] x [{lo}, {hi}]"));
        }
        pts.push([s.clamp(0.0, 1.0), t.clamp(lo, hi)]);
    }
    // snap nearly constant-t segments onto exact rulings
    let n = pts.len();
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i][1] != pts[j][1] && (pts[i][1] - pts[j][1]).abs() <= 1e-12 * (hi - lo) {
            pts[j][1] = pts[i][1];
        }
    }
    for i in 0..n {
        let j = (i + 1) % n;
        if pts[i] == pts[j] {
            return bad(format!("points {i} and {j} coincide"));
        }
    }
    for i in 0..n {
        // the boundary must not fold back on itself at a corner
        let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
        let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        if u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0 {
            return bad(format!("boundary folds back at point {i}"));
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            if segments_intersect(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n]) {
                return bad(format!("boundary segments {i} and {j} intersect"));
            }
        }
    }
    let area = signed_area(&pts);
    if area.abs() <= 1e-14 * (hi - lo) {
        return bad("boundary encloses no area".into());
    }
    if area < 0.0 {
        pts.reverse();
    }
    Ok(pts)
}

/// The boundary segments of a ruled face trimmed by the counter-clockwise polygon `st`.
///
/// Left whole: one loop over the polygon's sides with the three cases of the module
/// doc (a ruling, `s` constant, both varying), each a few lines on the same locals.
pub(super) fn ruled_segments(patch: &RuledPatch, st: &[[f64; 2]]) -> Result<Vec<Segment>> {
    let k = patch.degree;
    let kn = &patch.knots;
    let (lo, hi) = (kn[k], kn[kn.len() - k - 1]);
    let n = st.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (p, q) = (st[i], st[(i + 1) % n]);
        // a ruling (to rounding: a straight edge along a ruling sampled at several
        // points, whose t differ in the last digits; a spline over such a span has
        // coincident collocation points)
        if (p[1] - q[1]).abs() <= 1e-12 * (hi - lo) {
            // a ruling: straight, parameter [0, 1] from p to q
            out.push(Segment {
                front: eval_patch(patch, p[0], p[1]),
                back: eval_patch(patch, q[0], q[1]),
                geom: EdgeGeom::Straight,
                forward: true,
                pcurve: Some([p, q]),
            });
            continue;
        }
        // canonical direction: increasing t, parameter t
        let forward = p[1] < q[1];
        let (a, b) = if forward { (p, q) } else { (q, p) };
        let (ta, tb) = (a[1], b[1]);
        let span = (hi - lo) * 1e-12;
        let interior: Vec<f64> = kn.iter().copied().filter(|&u| u > ta + span && u < tb - span).collect();
        let (degree, knots, poles) = if a[0] == b[0] {
            let s = a[0];
            let mut knots = vec![ta; k + 1];
            knots.extend_from_slice(&interior);
            knots.extend(std::iter::repeat_n(tb, k + 1));
            let poles = if ta == lo && tb == hi {
                patch
                    .poles_a
                    .iter()
                    .zip(&patch.poles_b)
                    .map(|(pa, pb)| {
                        if s == 0.0 {
                            *pa
                        } else if s == 1.0 {
                            *pb
                        } else {
                            [0, 1, 2].map(|c| (1.0 - s) * pa[c] + s * pb[c])
                        }
                    })
                    .collect()
            } else {
                interpolate(k, &knots, |t| eval_patch(patch, s, t))?
            };
            (k, knots, poles)
        } else {
            let (k1, mults) = knots_mults(&interior);
            let mut knots = vec![ta; k + 2];
            for (x, m) in k1.iter().zip(&mults) {
                knots.extend(std::iter::repeat_n(*x, m + 1));
            }
            knots.extend(std::iter::repeat_n(tb, k + 2));
            let (sa, sb) = (a[0], b[0]);
            let s_of = |t: f64| sa + (sb - sa) * (t - ta) / (tb - ta);
            let poles = interpolate(k + 1, &knots, |t| eval_patch(patch, s_of(t), t))?;
            (k + 1, knots, poles)
        };
        out.push(Segment {
            front: eval_patch(patch, a[0], a[1]),
            back: eval_patch(patch, b[0], b[1]),
            geom: EdgeGeom::Spline { degree, knots, poles },
            forward,
            pcurve: Some([a, b]),
        });
    }
    Ok(out)
}

pub(super) fn ruled_surface(patch: &RuledPatch) -> Surface {
    let rows = vec![patch.poles_a.iter().map(|p| pt(*p)).collect::<Vec<_>>(), patch.poles_b.iter().map(|p| pt(*p)).collect::<Vec<_>>()];
    // validated beforehand: clamped sorted knots, rows of equal length
    Surface::BSplineSurface(BSplineSurface::new_unchecked((KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), KnotVec::from(patch.knots.clone())), rows))
}

pub(super) fn validate_weights(weights: &[f64], n: usize, name: &str) -> Result<()> {
    if weights.len() != n {
        return Err(Error::Geometry(format!("rational ruled face '{name}': {} weights for {n} poles", weights.len())));
    }
    check_finite(&format!("rational ruled face '{name}' weights"), weights.iter().copied())?;
    if weights.iter().any(|&w| w <= 0.0) {
        return Err(Error::Geometry(format!("rational ruled face '{name}': weights must be positive")));
    }
    Ok(())
}

/// The rational surface and the four boundary segments of a validated rational
/// ruled patch (`patch` holds the poles and knots, `weights` the shared weights):
/// the ruling at `t_min`, `B`, the ruling at `t_max`, `A` backwards.
pub(super) fn rational_face(patch: &RuledPatch, weights: &[f64]) -> (Surface, Vec<Segment>) {
    let k = patch.degree;
    let n = patch.poles_a.len();
    let (lo, hi) = (patch.knots[k], patch.knots[n]);
    // clamped: the curve ends are the end poles
    let (a0, a1) = (patch.poles_a[0], patch.poles_a[n - 1]);
    let (b0, b1) = (patch.poles_b[0], patch.poles_b[n - 1]);
    let row = |poles: &[[f64; 3]]| poles.iter().zip(weights).map(|(p, w)| homogenize(*p, *w)).collect::<Vec<_>>();
    let surface = Surface::NurbsSurface(NurbsSurface::new(BSplineSurface::new_unchecked(
        (KnotVec::from(vec![0.0, 0.0, 1.0, 1.0]), KnotVec::from(patch.knots.clone())),
        vec![row(&patch.poles_a), row(&patch.poles_b)],
    )));
    let curve = |poles: &[[f64; 3]]| EdgeGeom::Rational { knots: patch.knots.clone(), poles: poles.to_vec(), weights: weights.to_vec() };
    let segments = vec![
        Segment { front: a0, back: b0, geom: EdgeGeom::Straight, forward: true, pcurve: Some([[0.0, lo], [1.0, lo]]) },
        Segment { front: b0, back: b1, geom: curve(&patch.poles_b), forward: true, pcurve: Some([[1.0, lo], [1.0, hi]]) },
        Segment { front: b1, back: a1, geom: EdgeGeom::Straight, forward: true, pcurve: Some([[1.0, hi], [0.0, hi]]) },
        Segment { front: a0, back: a1, geom: curve(&patch.poles_a), forward: false, pcurve: Some([[0.0, lo], [0.0, hi]]) },
    ];
    (surface, segments)
}
