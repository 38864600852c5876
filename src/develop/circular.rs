//! The closed-form development of a circular cylinder or cone face
//! ([`crate::circular`]): `(u, v) ↦ (r·u, v)`, or `ρ(v)·(cos φ, sin φ)` with
//! `φ = u·sin α` on a cone, mirrored where the face looks at the axis so that every
//! piece is seen from the side its normal points to.
use super::geom2::Rigid2;
use super::DevelopReport;
use crate::circular::CircularFace;
use crate::pattern::FlatPiece;

/// The development of one [`CircularFace`], with the placement the layout gives it.
#[derive(Clone, Debug)]
pub struct CircularDevelopment {
    face: CircularFace,
    /// the flat map is reflected (`y ↦ −y`) so that the outer loop is
    /// counter-clockwise seen from the face's normal side
    mirror: bool,
    placement: Rigid2,
    label: String,
}

impl CircularDevelopment {
    /// The development of `face`.
    pub fn new(face: CircularFace) -> Self {
        // the flat maps keep the orientation of (u, v); a face whose outer loop is
        // clockwise there (it faces the axis) is reflected
        let mirror = !face.same_sense;
        CircularDevelopment { face, mirror, placement: Rigid2::IDENTITY, label: String::new() }
    }
    /// With a label for the pattern.
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }
    /// The face.
    pub fn face(&self) -> &CircularFace {
        &self.face
    }
    /// The placement.
    pub fn placement(&self) -> Rigid2 {
        self.placement
    }
    /// Replaces the placement.
    pub fn set_placement(&mut self, placement: Rigid2) {
        self.placement = placement;
    }
    /// The flat point of `(u, v)` before the placement.
    fn local(&self, uv: [f64; 2]) -> [f64; 2] {
        let f = self.face.surface.flat(uv[0], uv[1]);
        if self.mirror {
            [f[0], -f[1]]
        } else {
            f
        }
    }
    /// The flat point of `(u, v)`, placed.
    pub fn flat_of_uv(&self, uv: [f64; 2]) -> [f64; 2] {
        self.placement.apply(self.local(uv))
    }
    /// The flat point of a 3D point (its foot on the surface, `u` in the face's range)
    /// and the point's distance to the surface.
    pub fn flat_of_point(&self, p: &[f64; 3]) -> ([f64; 2], f64) {
        (self.flat_of_uv(self.face.params(p)), self.face.surface.distance(p).abs())
    }
    /// The 3D point of a flat point.
    pub fn point_of_flat(&self, f: [f64; 2]) -> [f64; 3] {
        let l = self.placement.inverse().apply(f);
        let l = if self.mirror { [l[0], -l[1]] } else { l };
        let [u, v] = self.face.surface.unflat(l, 0.5 * self.face.u_span);
        self.face.surface.point(u, v)
    }
    /// The flat piece: the loops' points developed; their circles (the circles
    /// `v = const`, which develop to circles about the apex's image on a cone) are
    /// found again as arcs ([`FlatPiece::exact_arcs`]).
    pub fn flat_piece(&self) -> FlatPiece {
        let map = |l: &[[f64; 2]]| l.iter().map(|q| self.local(*q)).collect::<Vec<_>>();
        let mut loops = self.face.loops_uv.iter().map(|l| map(l));
        let outline = loops.next().unwrap_or_default();
        let local = FlatPiece { outline, holes: loops.collect(), bend_lines: Vec::new(), label: self.label.clone(), exact_arcs: true, markings: Vec::new() };
        self.placement.apply_piece(&local)
    }
    /// The isometry check: along every boundary edge (a circle, a ruling, a straight
    /// line in `(u, v)` on a cylinder, a geodesic on a cone: [`CircularFace::step_point`]),
    /// the length of the edge on the surface, `∫ |S_u u' + S_v v'|`, against the length
    /// of its flat image, `∫ |F_u u' + F_v v'|`, both by 5-point Gauss–Legendre rules on
    /// the closed-form derivatives (the flat map's Jacobian is written out here, not
    /// taken from [`crate::circular::Circular::flat`]); the face's area by
    /// [`CircularFace::area`] against the flat piece's area (arcs exact).
    pub fn report(&self) -> DevelopReport {
        let s = &self.face.surface;
        let (sa, ca) = s.semi_angle.sin_cos();
        // F_u, F_v of the flat map
        let flat_jacobian = |u: f64, v: f64| -> ([f64; 2], [f64; 2]) {
            if !s.is_cone() {
                return ([s.radius, 0.0], [0.0, 1.0]);
            }
            let rho = s.slant(v);
            let (sp, cp) = (u * sa).sin_cos();
            ([-rho * sa * sp, rho * sa * cp], [cp / ca, sp / ca])
        };
        const GL: [(f64, f64); 5] = [
            (0.0, 0.568_888_888_888_888_9),
            (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
            (0.906_179_845_938_664, 0.236_926_885_056_189_1),
        ];
        let mut worst = 0.0f64;
        for l in &self.face.loops_uv {
            let n = l.len();
            for i in 0..n {
                let (a, b) = (l[i], l[(i + 1) % n]);
                let (mut l3, mut lf) = (0.0, 0.0);
                for (x, w) in GL {
                    let ([u, v], d) = self.face.step_point(a, b, 0.5 * (1.0 + x));
                    let (su, sv) = s.tangents(u, v);
                    let e3: [f64; 3] = [0, 1, 2].map(|k| su[k] * d[0] + sv[k] * d[1]);
                    let (fu, fv) = flat_jacobian(u, v);
                    let ef = [fu[0] * d[0] + fv[0] * d[1], fu[1] * d[0] + fv[1] * d[1]];
                    l3 += 0.5 * w * crate::dual::norm3(e3);
                    lf += 0.5 * w * ef[0].hypot(ef[1]);
                }
                if l3 > 0.0 {
                    worst = worst.max((lf - l3).abs() / l3);
                }
            }
        }
        let area_3d = self.face.area();
        let area_flat = self.flat_piece().area();
        DevelopReport {
            max_length_error_rel: worst,
            max_boundary_error_rel: worst,
            max_ruling_error_rel: 0.0,
            max_pair_error_rel: 0.0,
            area_3d,
            area_flat,
            area_error_rel: if area_3d > 0.0 { (area_flat - area_3d).abs() / area_3d } else { 0.0 },
            estimated_integration_error: 0.0,
            folds: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::circular::Circular;
    use std::f64::consts::{PI, TAU};

    fn frustum_face(outward: bool) -> CircularFace {
        // a 45°-wide sector of a frustum r 20 → 26 over a height of 6 (semi-angle 45°)
        let s = Circular { origin: [1.0, 2.0, 3.0], axis: [0.0, 0.0, 1.0], xdir: [1.0, 0.0, 0.0], radius: 20.0, semi_angle: PI / 4.0 };
        let (u1, n) = (PI / 4.0, 24);
        let mut l: Vec<[f64; 3]> = (0..=n).map(|k| s.point(u1 * k as f64 / n as f64, 0.0)).collect();
        l.extend((0..=n).rev().map(|k| s.point(u1 * k as f64 / n as f64, 6.0)));
        if !outward {
            l.reverse();
        }
        let n0 = s.normal(0.3, 3.0);
        let nrm = if outward { n0 } else { n0.map(|x| -x) };
        CircularFace::new(s, &[l], &[s.point(0.3, 3.0)], &[nrm], 1e-9).unwrap()
    }

    #[test]
    fn a_frustum_sector_develops_to_an_annular_sector() {
        for outward in [true, false] {
            let d = CircularDevelopment::new(frustum_face(outward));
            let r = d.report();
            assert!(r.max_length_error_rel < 1e-13, "{r:?}");
            // annulus sector between slant radii ρ0, ρ1 over the angle u·sin α
            let s = d.face().surface;
            let (r0, r1) = (s.slant(0.0), s.slant(6.0));
            let exact = 0.5 * (r1 * r1 - r0 * r0) * (PI / 4.0) * s.semi_angle.sin();
            assert!((r.area_3d - exact).abs() < 1e-12 * exact, "{} vs {exact}", r.area_3d);
            assert!((r.area_flat - exact).abs() < 1e-12 * exact, "{} vs {exact}", r.area_flat);
            let fp = d.flat_piece();
            assert!(crate::develop::geom2::signed_area(&fp.outline) > 0.0);
            // round trip through a flat point
            let p = s.point(0.5, 2.0);
            let (f, dist) = d.flat_of_point(&p);
            assert!(dist < 1e-12);
            let q = d.point_of_flat(f);
            assert!(crate::dual::norm3(crate::dual::sub3(p, q)) < 1e-12);
        }
    }

    #[test]
    fn a_cylinder_develops_to_a_rectangle() {
        let s = Circular { origin: [0.0; 3], axis: [0.0, 1.0, 0.0], xdir: [0.0, 0.0, 1.0], radius: 3.0, semi_angle: 0.0 };
        let n = 48;
        let mut l: Vec<[f64; 3]> = (0..=n).map(|k| s.point(TAU * k as f64 / n as f64, 0.0)).collect();
        l.push(s.point(TAU, 4.0));
        l.extend((0..=n).rev().map(|k| s.point(TAU * k as f64 / n as f64, 8.0)));
        l.push(s.point(0.0, 4.0));
        let f = CircularFace::new(s, &[l], &[s.point(1.0, 1.0)], &[s.normal(1.0, 1.0)], 1e-9).unwrap();
        let d = CircularDevelopment::new(f);
        let fp = d.flat_piece();
        let exact = TAU * 3.0 * 8.0;
        assert!((fp.area() - exact).abs() < 1e-12 * exact);
        let (lo, hi) = fp
            .outline
            .iter()
            .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])]));
        assert!((hi[0] - lo[0] - TAU * 3.0).abs() < 1e-12 && (hi[1] - lo[1] - 8.0).abs() < 1e-12);
        assert!(d.report().max_length_error_rel < 1e-14);
    }
}
