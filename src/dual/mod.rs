//! Developable surfaces as curves of planes (paper §2–3, MATH.md §1–2).
//!
//! A plane `u₀ + u₁x + u₂y + u₃z = 0` has homogeneous coordinates `U = (u₀, u₁, u₂, u₃)`;
//! points are homogeneous `X = (x₀, x₁, x₂, x₃)` with `U·X = 0`, affine points having
//! `x₀ ≠ 0` (`(x, y, z) = (x₁, x₂, x₃)/x₀`). A developable surface is the envelope of a
//! one-parameter family `U(t)`:
//! - generator (ruling) `U(t) ∩ U'(t)`,
//! - point of regression `U(t) ∩ U'(t) ∩ U''(t)` (at infinity for cylinders).
//!
//! [`PlaneCurve`] is anything that yields `U` and its derivatives; the three forms of
//! the paper implement it: [`DevelopableNurbs`] (eq. 1), [`DevelopableType2`] and
//! [`DevelopableType3`].
mod nurbs;
mod type3;

pub use crate::geom::{cross as cross3, dot as dot3, norm as norm3, scale as scale3, sub as sub3};
pub use nurbs::{DevelopableNurbs, DevelopableType2};
pub use type3::{DevelopableType3, RegressionReport, Type3Class};

/// Homogeneous plane coordinates `(u₀, u₁, u₂, u₃)`.
pub type Plane = [f64; 4];

/// A straight line: a point on it and a direction (not normalised).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// a point of the line
    pub point: [f64; 3],
    /// its direction
    pub direction: [f64; 3],
}

/// A point of the extended space: finite, or at infinity in a direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ProjectivePoint {
    /// an affine point
    Finite([f64; 3]),
    /// a point at infinity, given by a direction
    AtInfinity([f64; 3]),
    /// `U, U', U''` are linearly dependent: no unique point (e.g. a pencil of planes)
    Undefined,
}

/// Classification of a developable surface (MATH.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceClass {
    /// all rulings parallel (regression points at infinity)
    Cylinder {
        /// the common ruling direction (unit)
        direction: [f64; 3],
    },
    /// all rulings through one point
    Cone {
        /// the apex
        apex: [f64; 3],
    },
    /// rulings tangent to a proper space curve, the curve of regression
    TangentSurface,
    /// all planes through one line: the envelope degenerates to that line
    Pencil,
}

/// A one-parameter family of planes with derivatives.
pub trait PlaneCurve {
    /// Parameter domain `[t₀, t₁]`.
    fn domain(&self) -> (f64, f64);
    /// `[U(t), U'(t), U''(t), U'''(t)]`.
    fn plane_ders(&self, t: f64) -> [Plane; 4];

    /// Tangent plane `U(t)`.
    fn tangent_plane(&self, t: f64) -> Plane {
        self.plane_ders(t)[0]
    }
    /// Generator `U(t) ∩ U'(t)`; `None` where the two planes are parallel.
    fn generator(&self, t: f64) -> Option<Line> {
        let d = self.plane_ders(t);
        intersect_planes(&d[0], &d[1])
    }
    /// Point of regression `U(t) ∩ U'(t) ∩ U''(t)`.
    fn regression_point(&self, t: f64) -> ProjectivePoint {
        let d = self.plane_ders(t);
        meet3(&d[0], &d[1], &d[2])
    }
}

fn det3(m: [[f64; 3]; 3]) -> f64 {
    dot3(m[0], cross3(m[1], m[2]))
}

/// Line of intersection of two planes: direction `n₁ × n₂` (normals `nᵢ = (u₁, u₂, u₃)`),
/// point the one nearest the origin. `None` when the planes are parallel
/// (relative to their normals' sizes).
pub fn intersect_planes(p: &Plane, q: &Plane) -> Option<Line> {
    let n1 = [p[1], p[2], p[3]];
    let n2 = [q[1], q[2], q[3]];
    let d = cross3(n1, n2);
    let dd = dot3(d, d);
    if dd <= 1e-28 * dot3(n1, n1) * dot3(n2, n2) {
        return None;
    }
    // point = (−p₀ (n₂ × d) − q₀ (d × n₁)) / |d|²  satisfies n₁·x = −p₀, n₂·x = −q₀, d·x = 0
    let a = cross3(n2, d);
    let b = cross3(d, n1);
    let point = [(-p[0] * a[0] - q[0] * b[0]) / dd, (-p[0] * a[1] - q[0] * b[1]) / dd, (-p[0] * a[2] - q[0] * b[2]) / dd];
    Some(Line { point, direction: d })
}

/// The common point of three planes, by the cofactor expansion of the 3×4 matrix
/// `[U; U'; U'']` (its null vector). Returns a point at infinity when the null vector
/// has `x₀ ≈ 0`, [`ProjectivePoint::Undefined`] when the rank is below 3.
pub fn meet3(a: &Plane, b: &Plane, c: &Plane) -> ProjectivePoint {
    let col = |skip: usize| -> [[f64; 3]; 3] {
        let pick = |p: &Plane| {
            let mut r = [0.0; 3];
            let mut k = 0;
            for (j, v) in p.iter().enumerate() {
                if j != skip {
                    r[k] = *v;
                    k += 1;
                }
            }
            r
        };
        [pick(a), pick(b), pick(c)]
    };
    let x = [det3(col(0)), -det3(col(1)), det3(col(2)), -det3(col(3))];
    let scale = [a, b, c].iter().map(|p| p.iter().map(|v| v * v).sum::<f64>().sqrt()).product::<f64>();
    let size = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if size <= 1e-13 * scale {
        return ProjectivePoint::Undefined;
    }
    let dir = [x[1], x[2], x[3]];
    if x[0].abs() <= 1e-13 * size {
        let n = norm3(dir);
        return ProjectivePoint::AtInfinity(scale3(dir, 1.0 / n));
    }
    ProjectivePoint::Finite(scale3(dir, 1.0 / x[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The osculating planes of the helix c(s) = (r cos s, r sin s, h s):
    /// binormal b ∝ (h sin s, −h cos s, r), plane b·(X − c) = 0, so
    /// U(s) = (−r h s, h sin s, −h cos s, r). Exact, analytic.
    struct HelixOsculating {
        r: f64,
        h: f64,
    }
    impl PlaneCurve for HelixOsculating {
        fn domain(&self) -> (f64, f64) {
            (0.0, 6.0)
        }
        fn plane_ders(&self, s: f64) -> [Plane; 4] {
            let (r, h) = (self.r, self.h);
            let (sn, cs) = s.sin_cos();
            [[-r * h * s, h * sn, -h * cs, r], [-r * h, h * cs, h * sn, 0.0], [0.0, -h * sn, h * cs, 0.0], [0.0, -h * cs, -h * sn, 0.0]]
        }
    }

    #[test]
    fn helix_tangent_surface_regresses_onto_the_helix() {
        let hx = HelixOsculating { r: 2.0, h: 0.7 };
        for i in 0..20 {
            let s = 0.3 * i as f64;
            match hx.regression_point(s) {
                ProjectivePoint::Finite(p) => {
                    let c = [2.0 * s.cos(), 2.0 * s.sin(), 0.7 * s];
                    assert!(norm3(sub3(p, c)) < 1e-12, "{p:?} vs {c:?}");
                }
                other => panic!("expected a finite point, got {other:?}"),
            }
            // the generator is the helix tangent through c(s)
            let g = hx.generator(s).unwrap();
            let tangent = [-2.0 * s.sin(), 2.0 * s.cos(), 0.7];
            assert!(norm3(cross3(g.direction, tangent)) < 1e-12 * norm3(g.direction) * norm3(tangent));
        }
    }

    #[test]
    fn parallel_planes_and_pencils() {
        assert!(intersect_planes(&[1.0, 0.0, 0.0, 1.0], &[2.0, 0.0, 0.0, 3.0]).is_none());
        // three planes through the x axis
        let p = meet3(&[0.0, 0.0, 1.0, 0.0], &[0.0, 0.0, 0.0, 1.0], &[0.0, 0.0, 1.0, 1.0]);
        assert_eq!(p, ProjectivePoint::Undefined);
        // three planes with parallel intersection lines meet at infinity
        match meet3(&[0.0, 1.0, 0.0, 0.0], &[-1.0, 0.0, 1.0, 0.0], &[-2.0, 1.0, 1.0, 0.0]) {
            ProjectivePoint::AtInfinity(d) => assert!((d[2].abs() - 1.0).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
    }
}
