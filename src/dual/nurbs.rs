//! General developable NURBS (eq. 1) and type (2).
use super::{intersect_planes, norm3, Line, Plane, PlaneCurve, ProjectivePoint, SurfaceClass};
use crate::bspline::SplineSpace;
use crate::error::{Error, Result};

/// A developable NURBS surface as the envelope of `U(t) = Σ Uᵢ Nᵢᵏ(t)` (eq. 1), with
/// homogeneous control planes `Uᵢ ∈ R⁴`. Homogeneous coordinates make this the
/// rational (NURBS) case: the generator and the regression curve are rational.
#[derive(Clone, Debug, PartialEq)]
pub struct DevelopableNurbs {
    space: SplineSpace,
    planes: Vec<Plane>,
}

impl DevelopableNurbs {
    /// Builds the surface from its spline space and control planes.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `planes.len() != space.dim()`; [`Error::NonFinite`].
    pub fn try_new(space: SplineSpace, planes: Vec<Plane>) -> Result<Self> {
        if planes.len() != space.dim() {
            return Err(Error::DimensionMismatch { what: "control planes", expected: space.dim(), got: planes.len() });
        }
        if planes.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("control planes".into()));
        }
        Ok(Self { space, planes })
    }
    /// The spline space.
    pub fn space(&self) -> &SplineSpace {
        &self.space
    }
    /// The control planes.
    pub fn planes(&self) -> &[Plane] {
        &self.planes
    }
    /// End rulings `U₀ ∩ U₁` and `U_{n−1} ∩ U_n` (the generators at the clamped ends).
    pub fn end_rulings(&self) -> (Option<Line>, Option<Line>) {
        let n = self.planes.len();
        (intersect_planes(&self.planes[0], &self.planes[1]), intersect_planes(&self.planes[n - 2], &self.planes[n - 1]))
    }
    /// Classifies the surface by its regression points at `samples` parameters:
    /// all at infinity → cylinder, all equal → cone, else tangent surface.
    /// `tol` is an absolute length for "equal".
    pub fn classify(&self, samples: usize, tol: f64) -> SurfaceClass {
        classify_samples(self, samples, tol)
    }
}

/// Shared sampling classifier for any [`PlaneCurve`].
pub(crate) fn classify_samples<C: PlaneCurve + ?Sized>(c: &C, samples: usize, tol: f64) -> SurfaceClass {
    let (t0, t1) = c.domain();
    let n = samples.max(3);
    let pts: Vec<ProjectivePoint> = (0..n).map(|i| c.regression_point(t0 + (t1 - t0) * (i as f64 + 0.5) / n as f64)).collect();
    if pts.iter().all(|p| matches!(p, ProjectivePoint::Undefined)) {
        return SurfaceClass::Pencil;
    }
    if pts.iter().all(|p| matches!(p, ProjectivePoint::AtInfinity(_))) {
        if let Some(g) = c.generator(0.5 * (t0 + t1)) {
            let l = norm3(g.direction);
            return SurfaceClass::Cylinder { direction: [g.direction[0] / l, g.direction[1] / l, g.direction[2] / l] };
        }
    }
    let finite: Vec<[f64; 3]> = pts.iter().filter_map(|p| if let ProjectivePoint::Finite(x) = p { Some(*x) } else { None }).collect();
    if finite.len() == pts.len() {
        let a = finite[0];
        if finite.iter().all(|p| norm3(super::sub3(p, a)) <= tol) {
            return SurfaceClass::Cone { apex: a };
        }
    }
    SurfaceClass::TangentSurface
}

impl PlaneCurve for DevelopableNurbs {
    fn domain(&self) -> (f64, f64) {
        self.space.domain()
    }
    fn plane_ders(&self, t: f64) -> [Plane; 4] {
        let (first, b) = self.space.basis_ders(t, 3);
        let mut out = [[0.0; 4]; 4];
        for (d, row) in b.iter().enumerate() {
            for (j, n) in row.iter().enumerate() {
                for (o, u) in out[d].iter_mut().zip(&self.planes[first + j]) {
                    *o += n * u;
                }
            }
        }
        out
    }
}

/// Type (2): `U(t) = (u₀(t), u₁(t), u₂(t), −1)`, i.e. tangent planes `z = u₀ + u₁x + u₂y`,
/// none parallel to the z axis. The dual curve is a B-spline curve in R³.
#[derive(Clone, Debug, PartialEq)]
pub struct DevelopableType2 {
    space: SplineSpace,
    coeffs: [Vec<f64>; 3],
}

impl DevelopableType2 {
    /// Builds the surface from coefficient vectors of `u₀, u₁, u₂`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NonFinite`].
    pub fn try_new(space: SplineSpace, u0: Vec<f64>, u1: Vec<f64>, u2: Vec<f64>) -> Result<Self> {
        for (name, c) in [("u0", &u0), ("u1", &u1), ("u2", &u2)] {
            if c.len() != space.dim() {
                return Err(Error::DimensionMismatch { what: name, expected: space.dim(), got: c.len() });
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinite(name.into()));
            }
        }
        Ok(Self { space, coeffs: [u0, u1, u2] })
    }
    /// The spline space.
    pub fn space(&self) -> &SplineSpace {
        &self.space
    }
    /// Coefficients of `u₀, u₁, u₂`.
    pub fn coeffs(&self) -> &[Vec<f64>; 3] {
        &self.coeffs
    }
    /// Classifies by sampled regression points (see [`DevelopableNurbs::classify`]).
    pub fn classify(&self, samples: usize, tol: f64) -> SurfaceClass {
        classify_samples(self, samples, tol)
    }
    /// As a general NURBS surface with control planes `(u₀ᵢ, u₁ᵢ, u₂ᵢ, −1)`.
    pub fn to_nurbs(&self) -> DevelopableNurbs {
        let planes = (0..self.space.dim()).map(|i| [self.coeffs[0][i], self.coeffs[1][i], self.coeffs[2][i], -1.0]).collect();
        DevelopableNurbs { space: self.space.clone(), planes }
    }
}

impl PlaneCurve for DevelopableType2 {
    fn domain(&self) -> (f64, f64) {
        self.space.domain()
    }
    fn plane_ders(&self, t: f64) -> [Plane; 4] {
        let d: Vec<Vec<f64>> = self.coeffs.iter().map(|c| self.space.eval_ders(c, t, 3)).collect();
        let mut out = [[0.0; 4]; 4];
        for (k, o) in out.iter_mut().enumerate() {
            *o = [d[0][k], d[1][k], d[2][k], if k == 0 { -1.0 } else { 0.0 }];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type2_cone_classified_with_apex() {
        // planes through the apex (1, 2, 3): z − 3 = u1 (x − 1) + u2 (y − 2),
        // u0 = 3 − u1 − 2 u2, with (u1, u2) on a curve
        let sp = SplineSpace::uniform(3, 6, 0.0, 1.0).unwrap();
        let u1: Vec<f64> = (0..6).map(|i| (i as f64 * 0.7).cos()).collect();
        let u2: Vec<f64> = (0..6).map(|i| (i as f64 * 0.7).sin() + 0.1 * i as f64).collect();
        let u0: Vec<f64> = u1.iter().zip(&u2).map(|(a, b)| 3.0 - a - 2.0 * b).collect();
        let s = DevelopableType2::try_new(sp, u0, u1, u2).unwrap();
        match s.classify(17, 1e-9) {
            SurfaceClass::Cone { apex } => assert!(norm3(super::super::sub3(apex, [1.0, 2.0, 3.0])) < 1e-10),
            other => panic!("{other:?}"),
        }
        let n = s.to_nurbs();
        let (a, b) = n.end_rulings();
        // both end rulings pass through the apex
        for l in [a.unwrap(), b.unwrap()] {
            let v = super::super::sub3([1.0, 2.0, 3.0], l.point);
            assert!(norm3(super::super::cross3(v, l.direction)) < 1e-10 * norm3(l.direction));
        }
        let (p, q) = (s.tangent_plane(0.3), n.tangent_plane(0.3));
        assert!(p.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-14));
    }
}
