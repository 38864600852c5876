//! Plane geometry: rigid motions and polygon helpers.
pub(crate) use crate::geom::{add2, cross2, dist2, dot2, norm2, signed_area, sub2};
use crate::pattern::FlatPiece;

/// A rigid motion of the plane, `p ↦ A p + o`, `A` orthogonal (`det A = ±1`; `−1`
/// is a reflection: the piece is then seen from its other side).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Rigid2 {
    /// the orthogonal matrix `A`, row-major
    pub linear: [[f64; 2]; 2],
    /// the translation `o`
    pub offset: [f64; 2],
}

impl Default for Rigid2 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Rigid2 {
    /// The identity.
    pub const IDENTITY: Rigid2 = Rigid2 { linear: [[1.0, 0.0], [0.0, 1.0]], offset: [0.0, 0.0] };
    /// Rotation by `angle` (radians, counter-clockwise) about the origin.
    pub fn rotation(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Rigid2 { linear: [[c, -s], [s, c]], offset: [0.0, 0.0] }
    }
    /// Translation by `d`.
    pub fn translation(d: [f64; 2]) -> Self {
        Rigid2 { linear: Self::IDENTITY.linear, offset: d }
    }
    /// The reflection `(u, v) ↦ (u, −v)`.
    pub fn mirror() -> Self {
        Rigid2 { linear: [[1.0, 0.0], [0.0, -1.0]], offset: [0.0, 0.0] }
    }
    /// The reflection across the line through `a` and `b` (identity if `a = b`).
    pub fn reflection_across(a: [f64; 2], b: [f64; 2]) -> Self {
        let d = sub2(b, a);
        let l2 = dot2(d, d);
        if l2 == 0.0 {
            return Self::IDENTITY;
        }
        // A = [[cos 2γ, sin 2γ], [sin 2γ, −cos 2γ]]
        let (c2, s2) = ((d[0] * d[0] - d[1] * d[1]) / l2, 2.0 * d[0] * d[1] / l2);
        let linear = [[c2, s2], [s2, -c2]];
        let aa = mat(&linear, a);
        Rigid2 { linear, offset: sub2(a, aa) }
    }
    /// `A p + o`.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        add2(mat(&self.linear, p), self.offset)
    }
    /// `A v` (directions, derivatives).
    pub fn apply_vector(&self, v: [f64; 2]) -> [f64; 2] {
        mat(&self.linear, v)
    }
    /// `next ∘ self`: first `self`, then `next`.
    pub fn then(&self, next: &Rigid2) -> Rigid2 {
        let (a, b) = (&next.linear, &self.linear);
        let linear = [
            [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
            [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
        ];
        Rigid2 { linear, offset: next.apply(self.offset) }
    }
    /// The inverse motion `p ↦ Aᵀ(p − o)`.
    pub fn inverse(&self) -> Rigid2 {
        let a = &self.linear;
        let linear = [[a[0][0], a[1][0]], [a[0][1], a[1][1]]];
        let o = mat(&linear, self.offset);
        Rigid2 { linear, offset: [-o[0], -o[1]] }
    }
    /// True for a reflection (`det A < 0`).
    pub fn is_mirrored(&self) -> bool {
        let a = &self.linear;
        a[0][0] * a[1][1] - a[0][1] * a[1][0] < 0.0
    }
    /// The motion applied to a piece: outline kept counter-clockwise and holes
    /// clockwise (a reflection reverses them).
    pub fn apply_piece(&self, piece: &FlatPiece) -> FlatPiece {
        let map = |l: &Vec<[f64; 2]>| l.iter().map(|p| self.apply(*p)).collect::<Vec<_>>();
        let mut outline = map(&piece.outline);
        if signed_area(&outline) < 0.0 {
            outline.reverse();
        }
        let holes = piece
            .holes
            .iter()
            .map(|h| {
                let mut h = map(h);
                if signed_area(&h) > 0.0 {
                    h.reverse();
                }
                h
            })
            .collect();
        let bend_lines = piece.bend_lines.iter().map(|[a, b]| [self.apply(*a), self.apply(*b)]).collect();
        let markings = piece
            .markings
            .iter()
            .map(|m| crate::pattern::Marking { kind: m.kind, line: [self.apply(m.line[0]), self.apply(m.line[1])], text: m.text.clone() })
            .collect();
        FlatPiece { outline, holes, bend_lines, label: piece.label.clone(), exact_arcs: piece.exact_arcs, markings }
    }
}

fn mat(a: &[[f64; 2]; 2], p: [f64; 2]) -> [f64; 2] {
    [a[0][0] * p[0] + a[0][1] * p[1], a[1][0] * p[0] + a[1][1] * p[1]]
}
/// Even–odd point-in-polygon test.
pub(crate) fn point_in_polygon(poly: &[[f64; 2]], q: [f64; 2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `q` to the segment `ab` and the segment parameter of the foot.
pub(crate) fn dist_point_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let d = sub2(b, a);
    let l2 = dot2(d, d);
    let s = if l2 > 0.0 { (dot2(sub2(q, a), d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (dist2(q, [a[0] + s * d[0], a[1] + s * d[1]]), s)
}

/// Distance from `q` to the closed polygon's boundary.
pub(crate) fn dist_to_boundary(poly: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| dist_point_segment(q, poly[i], poly[(i + 1) % n]).0).fold(f64::INFINITY, f64::min)
}

/// Intersection of segments `ab` and `cd` with both parameters strictly inside
/// `(eps, 1 − eps)`; parallel segments never intersect here.
pub(crate) fn proper_intersection(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2], eps: f64) -> Option<[f64; 2]> {
    let r = sub2(b, a);
    let s = sub2(d, c);
    let den = cross2(r, s);
    let scale = norm2(r) * norm2(s);
    if den.abs() <= 1e-12 * scale || scale == 0.0 {
        return None;
    }
    let ac = sub2(c, a);
    let u = cross2(ac, s) / den;
    let v = cross2(ac, r) / den;
    (u > eps && u < 1.0 - eps && v > eps && v < 1.0 - eps).then(|| [a[0] + u * r[0], a[1] + u * r[1]])
}

/// Axis-aligned bounds of points.
pub(crate) fn bounds<'a, I: IntoIterator<Item = &'a [f64; 2]>>(pts: I) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// A point strictly inside a simple polygon (near the middle of its longest edge,
/// stepped inward), if one is found.
pub(crate) fn interior_point(poly: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = poly.len();
    if n < 3 {
        return None;
    }
    let (lo, hi) = bounds(poly);
    let size = dist2(lo, hi);
    let mut edges: Vec<usize> = (0..n).collect();
    edges.sort_by(|&i, &j| dist2(poly[(j + 1) % n], poly[j]).total_cmp(&dist2(poly[(i + 1) % n], poly[i])));
    let ccw = signed_area(poly) > 0.0;
    for &i in edges.iter().take(8) {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let d = sub2(b, a);
        let l = norm2(d);
        if l == 0.0 {
            continue;
        }
        let left = [-d[1] / l, d[0] / l];
        let inward = if ccw { left } else { [-left[0], -left[1]] };
        let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let mut eps = 1e-3 * l.min(size);
        for _ in 0..20 {
            let q = [m[0] + eps * inward[0], m[1] + eps * inward[1]];
            if point_in_polygon(poly, q) && dist_to_boundary(poly, q) > 0.25 * eps {
                return Some(q);
            }
            eps *= 0.5;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motions_compose_and_invert() {
        let m = Rigid2::rotation(0.7).then(&Rigid2::translation([1.0, -2.0]));
        let r = Rigid2::reflection_across([0.5, 0.5], [2.0, 1.0]);
        let c = m.then(&r);
        assert!(c.is_mirrored() && !m.is_mirrored());
        for p in [[0.0, 0.0], [1.0, 3.0], [-2.0, 0.5]] {
            let q = c.inverse().apply(c.apply(p));
            assert!(dist2(p, q) < 1e-14);
            assert!(dist2(c.apply(p), r.apply(m.apply(p))) < 1e-14);
        }
        // points on the mirror line are fixed
        assert!(dist2(r.apply([3.5, 1.5]), [3.5, 1.5]) < 1e-14);
    }

    #[test]
    fn polygon_helpers() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        assert!((signed_area(&sq) - 2.0).abs() < 1e-15);
        assert!(point_in_polygon(&sq, [1.0, 0.5]) && !point_in_polygon(&sq, [2.5, 0.5]));
        let q = interior_point(&sq).unwrap();
        assert!(point_in_polygon(&sq, q));
        assert!(proper_intersection([0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0], 1e-12).is_some());
        assert!(proper_intersection([0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 1.0], 1e-12).is_none());
        let m = Rigid2::mirror().apply_piece(&FlatPiece { outline: sq.to_vec(), ..Default::default() });
        assert!(signed_area(&m.outline) > 0.0);
    }
}
