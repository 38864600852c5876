//! The interface a ruled developable offers to its development, and its
//! implementation for type (3).
use crate::dual::DevelopableType3;
use crate::error::{Error, Result};
pub(crate) use crate::geom::{add, axpy, cross, dot, norm, scale, sub};

/// Everything the development needs at one point `(t, x)` of a ruled surface
/// `X(t, x) = X(t, x₀) + (x − x₀)·r(t)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RulingFrame {
    /// `X(t, x)`
    pub point: [f64; 3],
    /// `∂X/∂t` at `(t, x)`
    pub point_dt: [f64; 3],
    /// ruling direction `r(t) = ∂X/∂x` (any non-zero length)
    pub ruling: [f64; 3],
    /// `r'(t)`
    pub ruling_dt: [f64; 3],
    /// unit normal `N(t)`, constant along the ruling; the flat pattern is seen from
    /// the side it points to
    pub normal: [f64; 3],
}

/// A developable ruled surface `X(t, x) = X(t, x₀) + (x − x₀)·r(t)`.
///
/// Contract: `r(t) ≠ 0`; `N(t)` is a unit vector orthogonal to `r`, `r'` and
/// `∂X/∂t` (this is developability: the tangent plane is constant along rulings),
/// continuous in `t` (a consistent side). Derivatives may jump only at
/// [`Ruled::breaks`]. [`crate::develop::Development::new`] checks the contract at
/// its quadrature nodes.
pub trait Ruled: Send + Sync {
    /// The parameter domain `[t₀, t₁]`.
    fn t_domain(&self) -> (f64, f64);
    /// Parameters inside the domain where derivatives may be discontinuous (knots).
    fn breaks(&self) -> Vec<f64> {
        Vec::new()
    }
    /// The frame at `(t, x)`.
    fn frame(&self, t: f64, x: f64) -> RulingFrame;
    /// `X(t, x)`.
    fn point_at(&self, t: f64, x: f64) -> [f64; 3] {
        self.frame(t, x).point
    }
    /// The ruling direction `r(t)`, as [`Ruled::frame`] gives it (implementations
    /// may compute it alone, with the same operations).
    fn ruling(&self, t: f64) -> [f64; 3] {
        self.frame(t, 0.0).ruling
    }
}

/// Type (3) in its local frame: `x` is the abscissa, `X(t, x)` the point of the
/// generator `g(t)` (MATH.md §2), `∂X/∂t = −(u₀'' + x u₁'')·(0, 1, t)`,
/// `r = (1, −u₁', u₁ − t u₁')`, `r' = −u₁''·(0, 1, t)` and the upper normal
/// `N = (−u₁, −t, 1)/√(1 + t² + u₁²)` (the flat pattern is seen from `+z`).
impl Ruled for DevelopableType3 {
    fn t_domain(&self) -> (f64, f64) {
        self.space().domain()
    }
    fn breaks(&self) -> Vec<f64> {
        self.space().interior_breaks().into_iter().map(|(x, _)| x).collect()
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        // derivatives up to the second only (the frame needs no third): the
        // allocation-free routine where the degree allows it
        let (a, b) = if self.space().degree() <= crate::bspline::MAX_FAST_DEGREE {
            self.ders2(t)
        } else {
            let (a, b) = self.ders(t);
            ([a[0], a[1], a[2]], [b[0], b[1], b[2]])
        };
        let w = [0.0, 1.0, t];
        let m = -(a[2] + x * b[2]);
        let n = [-b[0], -t, 1.0];
        let ln = norm(n);
        RulingFrame {
            point: [x, -(a[1] + b[1] * x), (a[0] - t * a[1]) + (b[0] - t * b[1]) * x],
            point_dt: scale(w, m),
            ruling: [1.0, -b[1], b[0] - t * b[1]],
            ruling_dt: scale(w, -b[2]),
            normal: scale(n, 1.0 / ln),
        }
    }
    fn ruling(&self, t: f64) -> [f64; 3] {
        let k = self.space().degree();
        let b = if k <= crate::bspline::MAX_FAST_DEGREE {
            // u₁ and u₁' alone: the sums of `ders2` (same basis rows, same order)
            // without the second derivatives and without u₀
            let (first, basis) = self.space().basis_ders2(t, 1);
            let u1 = self.u1();
            let mut b = [0.0; 2];
            for (d, row) in basis[..2].iter().enumerate() {
                for (j, n) in row[..=k].iter().enumerate() {
                    b[d] += n * u1[first + j];
                }
            }
            b
        } else {
            let b = self.ders(t).1;
            [b[0], b[1]]
        };
        [1.0, -b[1], b[0] - t * b[1]]
    }
}

/// A ruled surface moved by the rigid motion `p ↦ R p + o` (for example a
/// segment's local frame placed in world coordinates).
#[derive(Clone, Debug)]
pub struct InFrame<S> {
    surface: S,
    rotation: [[f64; 3]; 3],
    origin: [f64; 3],
}

impl<S: Ruled> InFrame<S> {
    /// Wraps `surface`; `rotation` must be a proper rotation (orthonormal, det +1).
    ///
    /// # Errors
    /// [`Error::Geometry`] if `rotation` is not orthonormal with determinant +1
    /// (to 1e-9), or any entry is not finite.
    pub fn new(surface: S, rotation: [[f64; 3]; 3], origin: [f64; 3]) -> Result<Self> {
        if rotation.iter().flatten().chain(&origin).any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("frame of a ruled surface".into()));
        }
        let mut dev = 0.0f64;
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| rotation[k][i] * rotation[k][j]).sum();
                dev = dev.max((d - if i == j { 1.0 } else { 0.0 }).abs());
            }
        }
        let det = dot(rotation[0], cross(rotation[1], rotation[2]));
        if dev > 1e-9 || det < 0.0 {
            return Err(Error::Geometry(format!("frame is not a proper rotation (orthonormality defect {dev:.2e}, det {det:.3})")));
        }
        Ok(Self { surface, rotation, origin })
    }
    /// The wrapped surface (in its own frame).
    pub fn inner(&self) -> &S {
        &self.surface
    }
    fn rot(&self, v: &[f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| dot(self.rotation[i], v))
    }
}

impl<S: Ruled> Ruled for InFrame<S> {
    fn t_domain(&self) -> (f64, f64) {
        self.surface.t_domain()
    }
    fn breaks(&self) -> Vec<f64> {
        self.surface.breaks()
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let f = self.surface.frame(t, x);
        RulingFrame {
            point: add(self.rot(&f.point), self.origin),
            point_dt: self.rot(&f.point_dt),
            ruling: self.rot(&f.ruling),
            ruling_dt: self.rot(&f.ruling_dt),
            normal: self.rot(&f.normal),
        }
    }
    fn ruling(&self, t: f64) -> [f64; 3] {
        self.rot(&self.surface.ruling(t))
    }
}
