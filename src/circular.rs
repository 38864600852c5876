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
        cross3(&self.axis, &self.xdir)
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
        (
            [0, 1, 2].map(|k| r * (-s * x[k] + c * y[k])),
            [0, 1, 2].map(|k| t * (c * x[k] + s * y[k]) + z[k]),
        )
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
        let d = sub3(p, &self.origin);
        let v_axial = dot3(&d, &self.axis);
        let (px, py) = (dot3(&d, &self.xdir), dot3(&d, &self.ydir()));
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
        let d = sub3(p, &self.origin);
        let v_axial = dot3(&d, &self.axis);
        let radial = norm3(&sub3(&d, &self.axis.map(|a| a * v_axial)));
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

#[cfg(test)]
mod tests {
    use super::*;

    fn cone() -> Circular {
        let z = [0.3f64, -0.2, 0.9];
        let l = norm3(&z);
        let z = z.map(|a| a / l);
        let x0 = cross3(&z, &[1.0, 0.0, 0.0]);
        let l = norm3(&x0);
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
                let nn = cross3(&su, &sv);
                let l = norm3(&nn);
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
                a += norm3(&cross3(&su, &sv)) * (u1 - u0) * (v1 - v0) / (n * n) as f64;
            }
        }
        assert!((a - s.area_of_rect(u0, u1, v0, v1)).abs() < 1e-6 * a);
    }
}
