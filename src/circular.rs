//! Circular cylinders and cones: the exact developable faces of CAD models.
//!
//! A CAD file's `CYLINDRICAL_SURFACE` and `CONICAL_SURFACE` faces are developable
//! exactly, and their developments are known in closed form, so torse converts them
//! as they are instead of fitting a polynomial curve of planes to their samples (a
//! circle's tangent planes are a rational family, which no polynomial B-spline in the
//! dual form holds exactly; see MATH.md §2).
//!
//! The parametrisation is ISO 10303-42's (§4.4.11, §4.4.12), with the placement
//! `(o, x, y = z × x, z)`:
//!
//! `S(u, v) = o + (r + v·tan α)·(cos u·x + sin u·y) + v·z`,
//!
//! `r` the radius at `o`, `α` the semi-angle (0 for a cylinder). The natural normal
//! `S_u × S_v` points away from the axis.
//!
//! The development (an isometry of the surface onto the plane):
//! - cylinder: `(u, v) ↦ (r·u, v)`;
//! - cone: with the apex at `v_a = −r / tan α` and the slant distance
//!   `ρ = (v − v_a) / cos α` from it, `(u, v) ↦ ρ·(cos φ, sin φ)` with `φ = u·sin α`.
//!
//! Both preserve the first fundamental form: on the cone `|S_u| = ρ sin α = |∂/∂u|`
//! of the flat map and `|S_v| = 1 / cos α = |∂/∂v|` of it, with `S_u ⟂ S_v` on both.
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::geom::signed_area;

/// A circular cylinder (`semi_angle == 0`) or cone, in ISO 10303-42's parametrisation
/// (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Circular {
    /// placement location `o`: the point of the axis at `v = 0`
    pub origin: [f64; 3],
    /// unit axis `z`
    pub axis: [f64; 3],
    /// unit reference direction `x` (`u = 0`), perpendicular to the axis
    pub xdir: [f64; 3],
    /// radius `r` at `v = 0` (≥ 0; a cone may have its apex at `o`)
    pub radius: f64,
    /// semi-angle `α` in radians: 0 for a cylinder, in (0, π/2) for a cone (the
    /// radius grows along `+z`)
    pub semi_angle: f64,
}

impl Circular {
    /// Whether this is a cone (`α > 0`).
    pub fn is_cone(&self) -> bool {
        self.semi_angle > 0.0
    }
    /// `y = z × x`.
    pub fn ydir(&self) -> [f64; 3] {
        cross3(self.axis, self.xdir)
    }
    /// The radius `r + v·tan α` of the circle at `v`.
    pub fn radius_at(&self, v: f64) -> f64 {
        self.radius + v * self.semi_angle.tan()
    }
    /// `v` of the apex, `−r / tan α` (`None` for a cylinder).
    pub fn apex_v(&self) -> Option<f64> {
        self.is_cone().then(|| -self.radius / self.semi_angle.tan())
    }
    /// The apex (`None` for a cylinder).
    pub fn apex(&self) -> Option<[f64; 3]> {
        self.apex_v().map(|va| self.axis_point(va))
    }
    /// The point of the axis at `v`.
    pub fn axis_point(&self, v: f64) -> [f64; 3] {
        [0, 1, 2].map(|k| self.origin[k] + v * self.axis[k])
    }
    /// `S(u, v)`.
    pub fn point(&self, u: f64, v: f64) -> [f64; 3] {
        let (x, y, z) = (self.xdir, self.ydir(), self.axis);
        let r = self.radius_at(v);
        let (s, c) = u.sin_cos();
        [0, 1, 2].map(|k| self.origin[k] + r * (c * x[k] + s * y[k]) + v * z[k])
    }
    /// `(S_u, S_v)` at `(u, v)`.
    pub fn tangents(&self, u: f64, v: f64) -> ([f64; 3], [f64; 3]) {
        let (x, y, z) = (self.xdir, self.ydir(), self.axis);
        let r = self.radius_at(v);
        let t = self.semi_angle.tan();
        let (s, c) = u.sin_cos();
        ([0, 1, 2].map(|k| r * (-s * x[k] + c * y[k])), [0, 1, 2].map(|k| t * (c * x[k] + s * y[k]) + z[k]))
    }
    /// The unit natural normal `S_u × S_v / |S_u × S_v|`, pointing away from the axis
    /// (tilted towards `−z` on a cone). Well defined away from the apex.
    pub fn normal(&self, u: f64, _v: f64) -> [f64; 3] {
        let (x, y, z) = (self.xdir, self.ydir(), self.axis);
        let (s, c) = u.sin_cos();
        let (sa, ca) = self.semi_angle.sin_cos();
        [0, 1, 2].map(|k| ca * (c * x[k] + s * y[k]) - sa * z[k])
    }
    /// The parameters `(u, v)` of a point on (or near) the surface, `u ∈ (−π, π]`; the
    /// point's signed distance from the surface is [`Circular::distance`].
    pub fn params(&self, p: &[f64; 3]) -> [f64; 2] {
        let d = sub3(p, self.origin);
        let v_axial = dot3(d, self.axis);
        let (px, py) = (dot3(d, self.xdir), dot3(d, self.ydir()));
        let u = py.atan2(px);
        if !self.is_cone() {
            return [u, v_axial];
        }
        // the foot on the cone's ruling through the point: along the slant direction
        // (sin α, cos α) in the (radial, axial) half-plane, from the apex
        let va = self.apex_v().unwrap_or(0.0);
        let (sa, ca) = self.semi_angle.sin_cos();
        let rho = (px.hypot(py) * sa + (v_axial - va) * ca).max(0.0);
        [u, va + rho * ca]
    }
    /// The signed distance of `p` from the surface, positive on the side the natural
    /// normal points to.
    pub fn distance(&self, p: &[f64; 3]) -> f64 {
        let d = sub3(p, self.origin);
        let v_axial = dot3(d, self.axis);
        let radial = norm3(sub3(d, self.axis.map(|a| a * v_axial)));
        if !self.is_cone() {
            return radial - self.radius;
        }
        let va = self.apex_v().unwrap_or(0.0);
        let (sa, ca) = self.semi_angle.sin_cos();
        // distance in the (radial, axial) half-plane from the line through the apex
        // with direction (sin α, cos α), normal (cos α, −sin α); beyond the apex the
        // apex itself is nearest
        let (a, b) = (radial, v_axial - va);
        let along = a * sa + b * ca;
        if along < 0.0 {
            return a.hypot(b);
        }
        a * ca - b * sa
    }
    /// Slant distance `ρ = (v − v_a) / cos α` of the circle `v` from the apex (cone only).
    pub fn slant(&self, v: f64) -> f64 {
        match self.apex_v() {
            Some(va) => (v - va) / self.semi_angle.cos(),
            None => v,
        }
    }
    /// The development of `(u, v)` (module docs): `(r·u, v)` on a cylinder,
    /// `ρ·(cos u sin α, sin u sin α)` on a cone.
    pub fn flat(&self, u: f64, v: f64) -> [f64; 2] {
        if !self.is_cone() {
            return [self.radius * u, v];
        }
        let rho = self.slant(v);
        let (s, c) = (u * self.semi_angle.sin()).sin_cos();
        [rho * c, rho * s]
    }
    /// The parameters of a flat point (the inverse of [`Circular::flat`]); on a cone
    /// the angle is taken in `(−π, π]` and then unwrapped towards `u_near`.
    pub fn unflat(&self, f: [f64; 2], u_near: f64) -> [f64; 2] {
        if !self.is_cone() {
            return [f[0] / self.radius, f[1]];
        }
        let sa = self.semi_angle.sin();
        let rho = f[0].hypot(f[1]);
        let mut phi = f[1].atan2(f[0]);
        // φ = u sin α: the branch nearest u_near·sin α
        let target = u_near * sa;
        phi += std::f64::consts::TAU * ((target - phi) / std::f64::consts::TAU).round();
        let va = self.apex_v().unwrap_or(0.0);
        [phi / sa, va + rho * self.semi_angle.cos()]
    }
    /// Area of the surface between `u ∈ [u0, u1]` and `v ∈ [v0, v1]` (exact):
    /// `(u1 − u0)·∫ (r + v tan α)/cos α dv`.
    pub fn area_of_rect(&self, u0: f64, u1: f64, v0: f64, v1: f64) -> f64 {
        let t = self.semi_angle.tan();
        let c = self.semi_angle.cos();
        let prim = |v: f64| (self.radius * v + 0.5 * t * v * v) / c;
        (u1 - u0) * (prim(v1) - prim(v0))
    }
}

/// Eigenvalues (ascending) and unit eigenvectors of a symmetric 3×3 matrix.
fn eigen3(m: [[f64; 3]; 3]) -> [(f64, [f64; 3]); 3] {
    let eig = nalgebra::Matrix3::from_fn(|i, j| m[i][j]).symmetric_eigen();
    let mut out = [0, 1, 2].map(|k| {
        let v = eig.eigenvectors.column(k);
        (eig.eigenvalues[k], [v[0], v[1], v[2]])
    });
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

impl Circular {
    /// The circular cylinder or cone through sample points with their unit normals,
    /// when the samples lie on one to `tol` (model units) and their normals agree with
    /// it to 1e-9: a CAD face stored as a B-spline, a surface of revolution or an
    /// extrusion that is exactly a cylinder or cone (CATIA V4 writes cones as rational
    /// B-splines whose apex is a row of equal poles). `None` otherwise (a plane, any
    /// other surface, too few samples).
    ///
    /// A cylinder's normals are all perpendicular to its axis (the smallest eigenvector
    /// of `Σ n nᵀ`, eigenvalue ≈ 0, the other two not); its points then lie on a circle
    /// in the plane across the axis (algebraic circle fit). A cone's tangent planes all
    /// pass through its apex (the least-squares point of the planes `n·x = n·p`) and
    /// its normals make one angle with the axis (the normals lie in a plane `n·a = c`:
    /// the smallest eigenvector of their covariance), `sin α = |c|`.
    pub fn recognize(points: &[[f64; 3]], normals: &[[f64; 3]], tol: f64) -> Option<Circular> {
        let n = points.len().min(normals.len());
        if n < 10 || !(tol > 0.0) {
            return None;
        }
        let (points, normals) = (&points[..n], &normals[..n]);
        let mut m = [[0.0; 3]; 3];
        for q in normals {
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += q[i] * q[j];
                }
            }
        }
        let e = eigen3(m);
        let nf = n as f64;
        // a plane: the normals span one direction
        if e[1].0 <= 1e-12 * nf {
            return None;
        }
        let unit = |v: [f64; 3]| {
            let l = norm3(v);
            v.map(|x| x / l)
        };
        let perp = |a: &[f64; 3]| {
            let seed = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            unit(cross3(a, seed))
        };
        let candidate = if e[0].0 <= 1e-16 * nf {
            // cylinder: the axis, then a circle across it
            let a = unit(e[0].1);
            let x = perp(&a);
            let y = cross3(a, x);
            // x² + y² = 2 cx x + 2 cy y + k, least squares (points relative to the first)
            let o = points[0];
            let mut ata = nalgebra::Matrix3::<f64>::zeros();
            let mut atb = nalgebra::Vector3::<f64>::zeros();
            for p in points {
                let d = sub3(p, o);
                let (px, py) = (dot3(d, x), dot3(d, y));
                let row = nalgebra::Vector3::new(2.0 * px, 2.0 * py, 1.0);
                ata += row * row.transpose();
                atb += row * (px * px + py * py);
            }
            let sol = ata.lu().solve(&atb)?;
            let (cx, cy) = (sol[0], sol[1]);
            let r2 = sol[2] + cx * cx + cy * cy;
            if !(r2 > 0.0) {
                return None;
            }
            let centre = [0, 1, 2].map(|k| o[k] + cx * x[k] + cy * y[k]);
            Circular { origin: centre, axis: a, xdir: x, radius: r2.sqrt(), semi_angle: 0.0 }
        } else {
            // cone: the apex where the tangent planes meet
            let mut rhs = [0.0; 3];
            for (p, q) in points.iter().zip(normals) {
                let d = dot3(q, p);
                for k in 0..3 {
                    rhs[k] += q[k] * d;
                }
            }
            let mm = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
            let apex = mm.lu().solve(&nalgebra::Vector3::new(rhs[0], rhs[1], rhs[2]))?;
            let apex = [apex[0], apex[1], apex[2]];
            // the axis: the normals' plane
            let mean = normals.iter().fold([0.0; 3], |s, q| [s[0] + q[0] / nf, s[1] + q[1] / nf, s[2] + q[2] / nf]);
            let mut cov = [[0.0; 3]; 3];
            for q in normals {
                let d = sub3(q, mean);
                for i in 0..3 {
                    for j in 0..3 {
                        cov[i][j] += d[i] * d[j];
                    }
                }
            }
            let mut a = unit(eigen3(cov)[0].1);
            // the radius grows along +a: the points lie on the +a side of the apex
            let side: f64 = points.iter().map(|p| dot3(sub3(p, apex), a)).sum();
            if side < 0.0 {
                a = a.map(|v| -v);
            }
            let c = dot3(mean, a);
            let alpha = c.abs().clamp(0.0, 1.0).asin();
            if !(alpha > 1e-9 && alpha < std::f64::consts::FRAC_PI_2 - 1e-9) {
                return None;
            }
            // the placement at the samples' mean height
            let vm = points.iter().map(|p| dot3(sub3(p, apex), a)).sum::<f64>() / nf;
            let origin = [0, 1, 2].map(|k| apex[k] + vm * a[k]);
            Circular { origin, axis: a, xdir: perp(&a), radius: vm * alpha.tan(), semi_angle: alpha }
        };
        // every sample on it, every normal its normal (either side)
        for (p, q) in points.iter().zip(normals) {
            if !(candidate.distance(p).abs() <= tol) {
                return None;
            }
            let [u, v] = candidate.params(p);
            if candidate.is_cone() && candidate.radius_at(v).abs() <= tol {
                continue;
            }
            if !(dot3(candidate.normal(u, v), q).abs() >= 1.0 - 1e-9) {
                return None;
            }
        }
        Some(candidate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cone() -> Circular {
        let z = [0.3f64, -0.2, 0.9];
        let l = norm3(z);
        let z = z.map(|a| a / l);
        let x0 = cross3(z, [1.0, 0.0, 0.0]);
        let l = norm3(x0);
        Circular { origin: [1.0, 2.0, -3.0], axis: z, xdir: x0.map(|a| a / l), radius: 2.5, semi_angle: 0.4 }
    }

    #[test]
    fn params_invert_point_and_distance_is_zero_on_the_surface() {
        for s in [cone(), Circular { semi_angle: 0.0, ..cone() }] {
            for &(u, v) in &[(0.3, 1.0), (-2.0, -0.5), (3.0, 4.0)] {
                let p = s.point(u, v);
                let q = s.params(&p);
                assert!((q[0] - u).abs() < 1e-12 && (q[1] - v).abs() < 1e-12, "{q:?} vs {u} {v}");
                assert!(s.distance(&p).abs() < 1e-12);
                // a point off the surface along the normal
                let n = s.normal(u, v);
                let off = [0, 1, 2].map(|k| p[k] + 0.01 * n[k]);
                assert!((s.distance(&off) - 0.01).abs() < 1e-12, "{}", s.distance(&off));
                let (su, sv) = s.tangents(u, v);
                let nn = cross3(su, sv);
                let l = norm3(nn);
                assert!(nn.iter().zip(&n).all(|(a, b)| (a / l - b).abs() < 1e-12));
            }
        }
    }

    #[test]
    fn development_is_an_isometry() {
        // the flat map's first fundamental form equals the surface's, by central
        // differences of both maps (independent of the closed forms above)
        for s in [cone(), Circular { semi_angle: 0.0, ..cone() }] {
            for &(u, v) in &[(0.3, 1.0), (-2.0, -0.5), (3.0, 4.0)] {
                let h = 1e-5;
                let d3 = |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect::<Vec<_>>();
                let d2 = |a: [f64; 2], b: [f64; 2]| a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect::<Vec<_>>();
                let su = d3(s.point(u + h, v), s.point(u - h, v));
                let sv = d3(s.point(u, v + h), s.point(u, v - h));
                let fu = d2(s.flat(u + h, v), s.flat(u - h, v));
                let fv = d2(s.flat(u, v + h), s.flat(u, v - h));
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                for (a, b) in [(dot(&su, &su), dot(&fu, &fu)), (dot(&su, &sv), dot(&fu, &fv)), (dot(&sv, &sv), dot(&fv, &fv))] {
                    assert!((a - b).abs() < 1e-8 * (1.0 + a.abs()), "{a} vs {b}");
                }
                let back = s.unflat(s.flat(u, v), u);
                assert!((back[0] - u).abs() < 1e-12 && (back[1] - v).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn rectangle_area_matches_quadrature() {
        let s = cone();
        let (u0, u1, v0, v1) = (0.2, 1.7, -0.3, 2.0);
        let n = 200;
        let mut a = 0.0;
        for i in 0..n {
            for j in 0..n {
                let u = u0 + (i as f64 + 0.5) * (u1 - u0) / n as f64;
                let v = v0 + (j as f64 + 0.5) * (v1 - v0) / n as f64;
                let (su, sv) = s.tangents(u, v);
                a += norm3(cross3(su, sv)) * (u1 - u0) * (v1 - v0) / (n * n) as f64;
            }
        }
        assert!((a - s.area_of_rect(u0, u1, v0, v1)).abs() < 1e-6 * a);
    }

    fn full_side(s: &Circular, v0: f64, v1: f64, outward: bool) -> Vec<[f64; 3]> {
        use std::f64::consts::TAU;
        let n = 96;
        let mut l = Vec::new();
        for k in 0..=n {
            l.push(s.point(TAU * k as f64 / n as f64, v0));
        }
        for k in 1..4 {
            l.push(s.point(TAU, v0 + (v1 - v0) * k as f64 / 4.0));
        }
        for k in (0..=n).rev() {
            l.push(s.point(TAU * k as f64 / n as f64, v1));
        }
        for k in (1..4).rev() {
            l.push(s.point(0.0, v0 + (v1 - v0) * k as f64 / 4.0));
        }
        if !outward {
            l.reverse();
        }
        l
    }

    #[test]
    fn a_full_turn_face_unwraps_along_its_seam() {
        let base = Circular { semi_angle: 0.0, radius: 2.0, ..cone() };
        for outward in [true, false] {
            // the loop starts a little way round, as a reader's loop may
            let mut l = full_side(&base, 0.0, 10.0, outward);
            l.rotate_left(30);
            let pts = vec![base.point(1.0, 5.0)];
            let n = base.normal(1.0, 5.0);
            let nrm = vec![if outward { n } else { n.map(|x| -x) }];
            let f = CircularFace::new(base, &[l], &pts, &nrm, 1e-9).unwrap();
            assert_eq!(f.same_sense, outward);
            assert!((f.u_span - std::f64::consts::TAU).abs() < 1e-12);
            let exact = std::f64::consts::TAU * 2.0 * 10.0;
            assert!((f.area() - exact).abs() < 1e-12 * exact, "{} vs {exact}", f.area());
            for (p, q) in f.loops[0].iter().zip(&f.loops_uv[0]) {
                let back = f.surface.point(q[0], q[1]);
                assert!(norm3(sub3(p, back)) < 1e-12);
                assert!(q[0] >= 0.0 && q[0] <= f.u_span);
            }
        }
    }

    #[test]
    fn a_pointed_cone_closes_its_loop_through_the_apex() {
        use std::f64::consts::TAU;
        let s = Circular { radius: 0.0, ..cone() };
        let (va, vb) = (0.0, 5.0);
        // apex, the seam down to the base, the base circle, the seam back up
        let mut l = vec![s.point(0.0, va)];
        for k in 1..4 {
            l.push(s.point(0.0, vb * k as f64 / 4.0));
        }
        for k in 0..=96 {
            l.push(s.point(TAU * k as f64 / 96.0, vb));
        }
        for k in (1..4).rev() {
            l.push(s.point(TAU, vb * k as f64 / 4.0));
        }
        // this loop is clockwise in (u, v) (up at u = 0, along the base, down at 2π):
        // it bounds the inward-facing face; reversed, the outward one
        let p = [s.point(1.0, 2.0)];
        let n = s.normal(1.0, 2.0);
        let f_in = CircularFace::new(s, &[l.clone()], &p, &[n.map(|x| -x)], 1e-9).unwrap();
        let mut rev = l.clone();
        rev.reverse();
        let f_out = CircularFace::new(s, &[rev], &p, &[n], 1e-9).unwrap();
        assert!(!f_in.same_sense && f_out.same_sense);
        assert!(CircularFace::new(s, &[l.clone()], &p, &[n], 1e-9).is_err(), "a loop against the normals");
        let f = f_out;
        let slant = s.slant(vb);
        let exact = std::f64::consts::PI * s.radius_at(vb) * slant;
        assert!((f.area() - exact).abs() < 1e-12 * exact, "{} vs {exact}", f.area());
        assert_eq!(f.loops[0].len(), l.len() + 1, "the apex twice");
    }

    #[test]
    fn cylinders_and_cones_are_recognised_from_samples() {
        for (s, what) in [(cone(), "cone"), (Circular { semi_angle: 0.0, ..cone() }, "cylinder")] {
            let mut pts = Vec::new();
            let mut nrm = Vec::new();
            for i in 0..8 {
                for j in 0..6 {
                    let (u, v) = (0.2 + 0.3 * i as f64, 0.5 + 0.7 * j as f64);
                    pts.push(s.point(u, v));
                    // the face's normals may point either way
                    nrm.push(s.normal(u, v).map(|x| -x));
                }
            }
            let c = Circular::recognize(&pts, &nrm, 1e-9).unwrap_or_else(|| panic!("{what} not recognised"));
            assert_eq!(c.is_cone(), s.is_cone(), "{what}");
            assert!((c.semi_angle - s.semi_angle).abs() < 1e-9, "{what}: {c:?}");
            // (a cylinder's axis either way)
            assert!(dot3(c.axis, s.axis).abs() > 1.0 - 1e-12, "{what}: {c:?}");
            assert!(!s.is_cone() || dot3(c.axis, s.axis) > 0.0, "{what}: {c:?}");
            for p in &pts {
                assert!(c.distance(p).abs() < 1e-9);
            }
            // a point off the surface: not this surface
            let mut off = pts.clone();
            off[5] = [off[5][0] + 1e-3, off[5][1], off[5][2]];
            assert!(Circular::recognize(&off, &nrm, 1e-9).is_none(), "{what}");
        }
        // a plane is neither
        let pts: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, (i * i % 7) as f64, 0.0]).collect();
        let nrm = vec![[0.0, 0.0, 1.0]; 20];
        assert!(Circular::recognize(&pts, &nrm, 1e-9).is_none());
    }

    #[test]
    fn a_face_between_two_full_circles_without_a_seam_is_cut_along_a_ruling() {
        use std::f64::consts::TAU;
        for (cone_angle, outward) in [(0.0, true), (0.0, false), (0.3, true), (0.3, false)] {
            let s = Circular { semi_angle: cone_angle, radius: 2.0, ..cone() };
            // two circles, at v = 1 and v = 4, each starting somewhere else
            let c = |v: f64, start: f64, ccw: bool| -> Vec<[f64; 3]> {
                (0..96).map(|k| s.point(start + if ccw { 1.0 } else { -1.0 } * TAU * k as f64 / 96.0, v)).collect()
            };
            // face on the left seen from the normal: for the outward face, the bottom
            // circle runs towards +u, the top towards −u
            let (bottom, top) = if outward { (c(1.0, 0.7, true), c(4.0, 2.9, false)) } else { (c(1.0, 0.7, false), c(4.0, 2.9, true)) };
            let n0 = s.normal(1.0, 2.0);
            let n = if outward { n0 } else { n0.map(|x| -x) };
            let f = CircularFace::new(s, &[bottom, top], &[s.point(1.0, 2.0)], &[n], 1e-9).unwrap();
            assert_eq!(f.same_sense, outward);
            assert_eq!(f.loops.len(), 1);
            let exact = s.area_of_rect(0.0, TAU, 1.0, 4.0);
            assert!((f.area() - exact).abs() < 1e-12 * exact, "{} vs {exact}", f.area());
            for (p, q) in f.loops[0].iter().zip(&f.loops_uv[0]) {
                assert!(norm3(sub3(p, f.surface.point(q[0], q[1]))) < 1e-12);
            }
        }
    }

    #[test]
    fn a_cone_closed_at_its_apex_without_a_seam() {
        use std::f64::consts::TAU;
        let s = Circular { radius: 0.0, ..cone() };
        // the outward face: the base (above the apex) runs towards −u
        let base: Vec<[f64; 3]> = (0..96).map(|k| s.point(1.0 - TAU * k as f64 / 96.0, 5.0)).collect();
        let f = CircularFace::new(s, &[base], &[s.point(1.0, 2.0)], &[s.normal(1.0, 2.0)], 1e-9).unwrap();
        let exact = s.area_of_rect(0.0, TAU, 0.0, 5.0);
        assert!((f.area() - exact).abs() < 1e-12 * exact);
    }
}

/// A trimmed face of a [`Circular`] surface: its closed boundary loops in space and
/// in the parameters `(u, v)`, with the placement turned so that the face lies in
/// `u ∈ [0, u_span]`, `u_span ≤ 2π`.
///
/// The loops are continuous in `(u, v)`: a full-turn face's outer loop runs along its
/// seam at `u = 0` and at `u = 2π`, and a cone's apex on a loop appears twice, at the
/// `u` of the ruling that reaches it and at that of the ruling that leaves it (the
/// two points are the same point in space). The outer loop is counter-clockwise in
/// `(u, v)` when the face's normal is the natural normal (`same_sense`), clockwise
/// otherwise; holes run the other way.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CircularFace {
    /// the surface, its reference direction at the face's smallest `u`
    pub surface: Circular,
    /// the face's normal is the natural normal `S_u × S_v` (away from the axis)
    pub same_sense: bool,
    /// boundary loops in space, outer first (first point not repeated)
    pub loops: Vec<Vec<[f64; 3]>>,
    /// the same loops in `(u, v)`, point for point
    pub loops_uv: Vec<Vec<[f64; 2]>>,
    /// the face's extent in `u`
    pub u_span: f64,
}

/// A loop of a face: its points, their (angle, axial) parameters unwrapped along
/// the loop, and its winding in parameters.
type WindingLoop = (Vec<[f64; 3]>, Vec<[f64; 2]>, f64);

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
// the published digits, one more than an f64 holds
#[allow(clippy::excessive_precision)]
pub(crate) const GAUSS_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329_0, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// `a` wrapped into `(−π, π]`.
pub(crate) fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut x = a % TAU;
    if x <= -PI {
        x += TAU;
    } else if x > PI {
        x -= TAU;
    }
    x
}

impl CircularFace {
    /// The face of `surface` bounded by `loops` (outer first, each with the face on
    /// its left seen from the side `normals` point to), given sample points of the
    /// face with their normals (to decide its side). The surface's reference
    /// direction is turned to the face's smallest `u`.
    ///
    /// # Errors
    /// A message when the face is not a single sheet of the surface that torse can
    /// convert as it is: loop points farther than `tol` from the surface, a loop that
    /// winds around the axis (a face between two full circles without a seam edge),
    /// a face wider than one turn, loops whose orientation disagrees with the
    /// normals, or too few points.
    pub fn new(surface: Circular, loops: &[Vec<[f64; 3]>], points: &[[f64; 3]], normals: &[[f64; 3]], tol: f64) -> Result<Self, String> {
        use std::f64::consts::TAU;
        let Some(outer) = loops.first() else { return Err("no boundary loop".into()) };
        if outer.len() < 3 {
            return Err("the outer loop has fewer than 3 points".into());
        }
        if !(surface.radius >= 0.0 && surface.semi_angle >= 0.0 && surface.semi_angle < std::f64::consts::FRAC_PI_2) {
            return Err(format!("radius {} or semi-angle {} out of range", surface.radius, surface.semi_angle));
        }
        if !surface.is_cone() && !(surface.radius > 0.0) {
            return Err("a cylinder of radius 0".into());
        }
        for p in loops.iter().flatten() {
            let d = surface.distance(p);
            if !(d.abs() <= tol) {
                return Err(format!("a boundary point lies {d:e} from the surface (tolerance {tol:e})"));
            }
        }
        // the apex: where the circle's radius vanishes (u undefined there)
        let apex_eps = 1e-9 * (1.0 + surface.radius) + tol;
        let at_apex = |uv: &[f64; 2]| surface.is_cone() && surface.radius_at(uv[1]).abs() <= apex_eps;
        let unwrap = |l: &[[f64; 3]]| -> Result<WindingLoop, String> {
            let raw: Vec<[f64; 2]> = l.iter().map(|p| surface.params(p)).collect();
            let n = raw.len();
            let apex: Vec<bool> = raw.iter().map(at_apex).collect();
            if apex.iter().all(|&a| a) {
                return Err("a loop lies at the apex".into());
            }
            // start just after an apex point, if the loop has one: the loop's winding
            // about the axis then closes through the apex
            let start = (0..n).find(|&i| apex[(i + n - 1) % n] && !apex[i]).unwrap_or(0);
            let va = surface.apex_v().unwrap_or(0.0);
            let (mut pts, mut uv): (Vec<[f64; 3]>, Vec<[f64; 2]>) = (Vec::with_capacity(n + 2), Vec::with_capacity(n + 2));
            let mut last: Option<f64> = None;
            let mut pending_apex = false;
            let mut through_apex = false;
            for k in 0..n {
                let i = (start + k) % n;
                if apex[i] {
                    // the end of the ruling that reaches the apex
                    if !pending_apex {
                        if let Some(u) = last {
                            pts.push(surface.point(u, va));
                            uv.push([u, va]);
                        }
                        pending_apex = true;
                        through_apex = true;
                    }
                    continue;
                }
                let u = match last {
                    None => raw[i][0],
                    Some(prev) => prev + wrap_pi(raw[i][0] - prev),
                };
                if std::mem::take(&mut pending_apex) {
                    // the start of the ruling that leaves it
                    if last.is_none_or(|prev| (u - prev).abs() > 1e-9) {
                        pts.push(surface.point(u, va));
                        uv.push([u, va]);
                    }
                }
                last = Some(u);
                // on the surface: an edge within the file's modelling tolerance of
                // it is written on it (the report measures the input's edges against
                // the faces written)
                pts.push(surface.point(u, raw[i][1]));
                uv.push([u, raw[i][1]]);
            }
            if pending_apex {
                // the loop ends at the apex: back to the first ruling's u
                let u0 = uv[0][0];
                if (u0 - uv[uv.len() - 1][0]).abs() > 1e-9 {
                    pts.push(surface.point(u0, va));
                    uv.push([u0, va]);
                }
            }
            let winding = if through_apex {
                0.0
            } else {
                let prev = last.unwrap_or(0.0);
                prev + wrap_pi(uv[0][0] - prev) - uv[0][0]
            };
            Ok((pts, uv, winding))
        };
        let mut loops3 = Vec::with_capacity(loops.len());
        let mut loops_uv = Vec::with_capacity(loops.len());
        // loops that wind around the axis: a face between two full circles without a
        // seam edge (two loops winding opposite ways), or a cone's face closed at its
        // apex (one loop)
        let mut winding_loops: Vec<WindingLoop> = Vec::new();
        for (k, l) in loops.iter().enumerate() {
            if l.len() < 2 {
                return Err(format!("loop {k} has fewer than 2 points"));
            }
            let (p, uv, winding) = unwrap(l)?;
            if winding.abs() > 1e-6 {
                if (winding.abs() - TAU).abs() > 1e-6 {
                    return Err(format!("loop {k} winds {:.3} times around the axis", winding / TAU));
                }
                winding_loops.push((p, uv, winding));
                continue;
            }
            loops3.push(p);
            loops_uv.push(uv);
        }
        match winding_loops.len() {
            0 => {}
            1 if surface.is_cone() => {
                // closed through the apex: the loop, its first point a turn on, the
                // apex at both ends of the turn
                let (mut p, mut uv, w) = winding_loops.pop().unwrap_or_default();
                let (p0, q0) = (p[0], uv[0]);
                let va = surface.apex_v().unwrap_or(q0[1]);
                let apex = surface.point(0.0, va);
                p.extend([p0, apex, apex]);
                uv.extend([[q0[0] + w, q0[1]], [q0[0] + w, va], [q0[0], va]]);
                loops3.insert(0, p);
                loops_uv.insert(0, uv);
            }
            2 if winding_loops[0].2 * winding_loops[1].2 < 0.0 => {
                // cut along the ruling through the first loop's first point: that loop
                // and a turn, the ruling across, the other loop from the ruling round
                // and back, the ruling back
                let (pb, uvb, wb) = winding_loops.pop().unwrap_or_default();
                let (mut p, mut uv, wa) = winding_loops.pop().unwrap_or_default();
                let (p0, q0) = (p[0], uv[0]);
                p.push(p0);
                uv.push([q0[0] + wa, q0[1]]);
                let target = q0[0] + wa;
                // where the other loop crosses the ruling u ≡ target (mod 2π)
                let nb = uvb.len();
                let mut cut = None;
                for i in 0..nb {
                    let a = uvb[i];
                    let b = if i + 1 < nb { uvb[i + 1] } else { [uvb[0][0] + wb, uvb[0][1]] };
                    let (ua, ub) = (a[0].min(b[0]), a[0].max(b[0]));
                    let m = ((target - ua) / TAU).floor();
                    let t_u = target - m * TAU;
                    if t_u >= ua && t_u <= ub && ub > ua {
                        let t = (t_u - a[0]) / (b[0] - a[0]);
                        cut = Some((i, t_u, a[1] + t * (b[1] - a[1])));
                        break;
                    }
                }
                let Some((i, t_u, vc)) = cut else { return Err("the two full-turn loops do not meet a common ruling".into()) };
                let shift = target - t_u;
                let pc = surface.point(t_u, vc);
                let mut bp = vec![pc];
                let mut bq = vec![[target, vc]];
                for k in 1..=nb {
                    let j = (i + k) % nb;
                    // u continues past the loop's closing edge
                    let extra = if i + k >= nb { wb } else { 0.0 };
                    let q = [uvb[j][0] + extra + shift, uvb[j][1]];
                    if (q[0] - bq[bq.len() - 1][0]).abs() <= 1e-12 && (q[1] - bq[bq.len() - 1][1]).abs() <= 1e-12 {
                        continue;
                    }
                    bp.push(pb[j]);
                    bq.push(q);
                }
                bp.push(pc);
                bq.push([target + wb, vc]);
                p.extend(bp);
                uv.extend(bq);
                loops3.insert(0, p);
                loops_uv.insert(0, uv);
            }
            n => return Err(format!("{n} loop(s) wind around the axis")),
        }
        if loops_uv.is_empty() {
            return Err("no loop bounds the face".into());
        }
        // the face's u extent, from the outer loop
        let (lo, hi) = loops_uv[0].iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[0]), b.max(q[0])));
        let span = hi - lo;
        if !(span <= TAU + 1e-9) {
            return Err(format!("the face spans {:.6} turns", span / TAU));
        }
        for (k, l) in loops_uv.iter_mut().enumerate() {
            // holes move by whole turns into the outer loop's range
            let mid = l.iter().map(|q| q[0]).sum::<f64>() / l.len() as f64;
            let shift = if k == 0 { lo } else { lo + TAU * ((mid - lo - 0.5 * span) / TAU).round() };
            for q in l.iter_mut() {
                q[0] = (q[0] - shift).clamp(if k == 0 { 0.0 } else { f64::NEG_INFINITY }, if k == 0 { span } else { f64::INFINITY });
            }
        }
        let (s, c) = lo.sin_cos();
        let y = surface.ydir();
        let surface = Circular { xdir: [0, 1, 2].map(|i| c * surface.xdir[i] + s * y[i]), ..surface };
        // the face's side: its normals against the natural normal
        let mut votes = 0i64;
        for (p, n) in points.iter().zip(normals) {
            let [u, v] = surface.params(p);
            if at_apex(&[u, v]) {
                continue;
            }
            votes += if dot3(surface.normal(u, v), n) >= 0.0 { 1 } else { -1 };
        }
        if votes == 0 {
            return Err("the face's normals do not say which side it faces".into());
        }
        let same_sense = votes > 0;
        let a = signed_area(&loops_uv[0]);
        if (a > 0.0) != same_sense {
            return Err("the outer loop runs against the face's normals".into());
        }
        let mut face = CircularFace { surface, same_sense, loops: loops3, loops_uv, u_span: span };
        face.densify_curves();
        Ok(face)
    }

    /// Whether the edge from `a` to `b` (a step of a loop in `(u, v)`) runs along a
    /// circle `v = const` (to 1e-9 of `1 + |v|`, the reader's rounding).
    pub fn on_circle(a: [f64; 2], b: [f64; 2]) -> bool {
        (b[1] - a[1]).abs() <= 1e-9 * (1.0 + a[1].abs().max(b[1].abs()))
    }
    /// Whether the edge from `a` to `b` runs along a ruling `u = const` (to 1e-9 rad).
    pub fn on_ruling(a: [f64; 2], b: [f64; 2]) -> bool {
        (b[0] - a[0]).abs() <= 1e-9
    }

    /// The points of a loop between its samples along curves that are neither
    /// circles nor rulings (a cut's trace on the surface): points in each step on the
    /// cubic (Catmull–Rom) through the step's ends and their neighbours in `(u, v)`,
    /// lifted onto the surface, three a step. The chords (the flat pattern's outline,
    /// and the geodesics the area is measured along) then follow the input's edge 16
    /// times closer than the samples' chords. Steps at a corner (a turn over 30° to a
    /// neighbour) or at the apex stay as they are.
    fn densify_curves(&mut self) {
        // (more points do not bring the writer's cubic through them nearer: measured
        // on a cylinder cut by an inclined plane, OpenCASCADE's area of the written face
        // drifted from 1e-6 to 1e-4 with 32 points a step)
        const PIECES: usize = 4;
        let s = self.surface;
        for (l3, l2) in self.loops.iter_mut().zip(self.loops_uv.iter_mut()) {
            let n = l2.len();
            if n < 4 {
                continue;
            }
            let general = |a: [f64; 2], b: [f64; 2]| !Self::on_circle(a, b) && !Self::on_ruling(a, b);
            // turns measured on the surface: u steps scaled by the circle's radius
            let smooth = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
                let r = s.radius_at(b[1]).abs().max(1e-300);
                let (d1, d2) = ([r * (b[0] - a[0]), b[1] - a[1]], [r * (c[0] - b[0]), c[1] - b[1]]);
                let (l1, l2) = (d1[0].hypot(d1[1]), d2[0].hypot(d2[1]));
                l1 > 0.0 && l2 > 0.0 && (d1[0] * d2[0] + d1[1] * d2[1]) >= (30f64.to_radians()).cos() * l1 * l2
            };
            let (mut p3, mut p2) = (Vec::with_capacity(n * 2), Vec::with_capacity(n * 2));
            for i in 0..n {
                let (a, b) = (l2[i], l2[(i + 1) % n]);
                p3.push(l3[i]);
                p2.push(a);
                let (z, c) = (l2[(i + n - 1) % n], l2[(i + 2) % n]);
                let near_apex = s.is_cone() && [a, b].iter().any(|q| s.radius_at(q[1]).abs() <= 1e-9 * (1.0 + s.radius));
                if !(general(a, b) && !near_apex && general(z, a) && smooth(z, a, b) && general(b, c) && smooth(a, b, c)) {
                    continue;
                }
                let cr = |t: f64| -> [f64; 2] {
                    let (t2, t3) = (t * t, t * t * t);
                    let w = [-0.5 * t3 + t2 - 0.5 * t, 1.5 * t3 - 2.5 * t2 + 1.0, -1.5 * t3 + 2.0 * t2 + 0.5 * t, 0.5 * t3 - 0.5 * t2];
                    [0, 1].map(|j| w[0] * z[j] + w[1] * a[j] + w[2] * b[j] + w[3] * c[j])
                };
                for k in 1..PIECES {
                    let t = k as f64 / PIECES as f64;
                    // uniform Catmull–Rom between a and b
                    let q = cr(t);
                    p3.push(s.point(q[0], q[1]));
                    p2.push(q);
                }
            }
            *l3 = p3;
            *l2 = p2;
        }
    }

    /// The flat point `(u(τ), v(τ))` and its derivative at `τ ∈ [0, 1]` of the
    /// geodesic from `a` to `b` on a cone: the preimage of the straight segment
    /// between their developments. (On a cylinder the geodesic is straight in `(u, v)`.)
    fn geodesic(&self, a: [f64; 2], b: [f64; 2], tau: f64) -> ([f64; 2], [f64; 2]) {
        let s = &self.surface;
        let (fa, fb) = (s.flat(a[0], a[1]), s.flat(b[0], b[1]));
        let d = [fb[0] - fa[0], fb[1] - fa[1]];
        let f = [fa[0] + tau * d[0], fa[1] + tau * d[1]];
        let r2 = f[0] * f[0] + f[1] * f[1];
        let (sa, ca) = s.semi_angle.sin_cos();
        let rho = r2.sqrt();
        // φ = u sin α, ρ = (v − v_a)/cos α
        let u = s.unflat(f, a[0] + tau * (b[0] - a[0]))[0];
        let v = s.apex_v().unwrap_or(0.0) + rho * ca;
        let dphi = (f[0] * d[1] - f[1] * d[0]) / r2;
        let drho = (f[0] * d[0] + f[1] * d[1]) / rho;
        ([u, v], [dphi / sa, drho * ca])
    }

    /// Whether the loop step from `a` to `b` is taken as a geodesic (on a cone, an
    /// edge that is neither a circle nor a ruling; it develops to the straight
    /// segment the flat piece draws).
    pub fn is_geodesic_step(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.surface.is_cone() && !Self::on_circle(a, b) && !Self::on_ruling(a, b)
    }

    /// Points `(u, v)` and derivatives `(u', v')` of a loop step at `τ ∈ [0, 1]`:
    /// straight in `(u, v)`, or the geodesic ([`CircularFace::is_geodesic_step`]).
    pub fn step_point(&self, a: [f64; 2], b: [f64; 2], tau: f64) -> ([f64; 2], [f64; 2]) {
        if self.is_geodesic_step(a, b) {
            return self.geodesic(a, b, tau);
        }
        ([a[0] + tau * (b[0] - a[0]), a[1] + tau * (b[1] - a[1])], [b[0] - a[0], b[1] - a[1]])
    }

    /// `u` of a point turned into the face's range (whole turns added where that
    /// brings it nearer `[0, u_span]`).
    pub fn u_in_range(&self, u: f64) -> f64 {
        use std::f64::consts::TAU;
        let gap = |x: f64| (-x).max(x - self.u_span).max(0.0);
        let mut best = u;
        for k in -2..=2 {
            let c = u + k as f64 * TAU;
            if gap(c) < gap(best) {
                best = c;
            }
        }
        best
    }

    /// The parameters of a point, `u` in the face's range.
    pub fn params(&self, p: &[f64; 3]) -> [f64; 2] {
        let [u, v] = self.surface.params(p);
        [self.u_in_range(u), v]
    }

    /// The face's unit normal at `(u, v)` (the natural normal, or its opposite).
    pub fn normal(&self, u: f64, v: f64) -> [f64; 3] {
        let n = self.surface.normal(u, v);
        if self.same_sense {
            n
        } else {
            n.map(|x| -x)
        }
    }

    /// The area of the face bounded by its loops, each step a circle arc, a ruling,
    /// a straight line in `(u, v)` (cylinder) or a geodesic (cone), by Green's theorem
    /// in the parameters: `∬ (r + v tan α)/cos α du dv = −∮ G(v) du` with
    /// `G' = (r + v tan α)/cos α`. Straight steps in `(u, v)` by Simpson's rule (exact:
    /// `G` is quadratic in `v`); geodesics by 8-point Gauss–Legendre over their
    /// parameter, `−∫ G(v(τ)) u'(τ) dτ`.
    pub fn area(&self) -> f64 {
        let (t, c) = (self.surface.semi_angle.tan(), self.surface.semi_angle.cos());
        let g = |v: f64| (self.surface.radius * v + 0.5 * t * v * v) / c;
        let mut total = 0.0;
        for l in &self.loops_uv {
            let n = l.len();
            for i in 0..n {
                let (a, b) = (l[i], l[(i + 1) % n]);
                if self.is_geodesic_step(a, b) {
                    for (x, w) in GAUSS_8 {
                        let ([_, v], [du, _]) = self.geodesic(a, b, 0.5 * (1.0 + x));
                        total -= 0.5 * w * g(v) * du;
                    }
                    continue;
                }
                let du = b[0] - a[0];
                total -= du * (g(a[1]) + 4.0 * g(0.5 * (a[1] + b[1])) + g(b[1])) / 6.0;
            }
        }
        total.abs()
    }
}
