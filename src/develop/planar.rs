//! Planar faces: developed by a rigid motion into the plane.
use super::geom2::{dist2, signed_area, Rigid2};
use super::surface::{axpy, cross, dot, norm, scale, sub};
use super::{rel_err, DevelopReport};
use crate::error::{Error, Result};
use crate::pattern::FlatPiece;

/// A planar face (common in sheet metal: a plane has no type-(3) form, MATH.md §7)
/// and its development, the rigid motion `p ↦ (⟨p − o, e₁⟩, ⟨p − o, e₂⟩)` onto
/// its plane's coordinates, followed by a placement.
///
/// `e₁` is the direction of the first outline edge, `e₂ = N × e₁`; the flat piece
/// is seen from the side `N` points to.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarDevelopment {
    origin: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    normal: [f64; 3],
    outline: Vec<[f64; 3]>,
    holes: Vec<Vec<[f64; 3]>>,
    placement: Rigid2,
    label: String,
    planarity: f64,
    exact_arcs: bool,
}

/// Newell's normal `½ Σ (pᵢ − p₀) × (pᵢ₊₁ − p₀)`: its length is the area.
pub(crate) fn newell(p: &[[f64; 3]]) -> [f64; 3] {
    scale(crate::geom::newell_normal(p), 0.5)
}

impl PlanarDevelopment {
    /// A face from its outline and holes (closed 3D polygons, first point not
    /// repeated). The normal is Newell's normal of the outline, so the outline is
    /// counter-clockwise about it.
    ///
    /// # Errors
    /// [`Error::Geometry`] for fewer than three points, zero area, or points farther
    /// than `rel_tol` × size from the plane; [`Error::NonFinite`].
    pub fn new(outline: Vec<[f64; 3]>, holes: Vec<Vec<[f64; 3]>>, rel_tol: f64) -> Result<Self> {
        if outline.iter().chain(holes.iter().flatten()).flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("planar face".into()));
        }
        if outline.len() < 3 {
            return Err(Error::Geometry("a planar face needs at least three points".into()));
        }
        let nv = newell(&outline);
        let area = norm(nv);
        let size = outline.iter().map(|p| norm(sub(p, outline[0]))).fold(0.0, f64::max);
        if !(area > 1e-14 * size * size) {
            return Err(Error::Geometry("planar face has zero area".into()));
        }
        let normal = scale(nv, 1.0 / area);
        let origin = outline[0];
        let first = outline
            .iter()
            .skip(1)
            .map(|p| sub(p, origin))
            .map(|d| axpy(d, -dot(d, normal), normal))
            .find(|d| norm(d) > 1e-9 * size)
            .ok_or_else(|| Error::Geometry("planar face has no edge".into()))?;
        let e1 = scale(first, 1.0 / norm(first));
        let e2 = cross(normal, e1);
        let planarity = outline.iter().chain(holes.iter().flatten()).map(|p| dot(sub(p, origin), normal).abs()).fold(0.0, f64::max);
        if planarity > rel_tol.max(0.0) * size {
            return Err(Error::Geometry(format!("face is not planar: a point is {planarity:.3e} from its plane (tolerance {:.3e})", rel_tol * size)));
        }
        Ok(Self { origin, e1, e2, normal, outline, holes, placement: Rigid2::IDENTITY, label: String::new(), planarity, exact_arcs: false })
    }
    /// The same face seen from the side of `n` (flips the normal if it points away).
    pub fn with_normal(mut self, n: [f64; 3]) -> Self {
        if dot(n, self.normal) < 0.0 {
            self.normal = scale(self.normal, -1.0);
            self.e2 = scale(self.e2, -1.0);
        }
        self
    }
    /// The same face with a label.
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }
    /// The same face with its loops read as samples of exact curves (CAD edges) or
    /// not: with `true`, runs of points on one circle to rounding are that circle's
    /// arcs ([`crate::arcs`]) in the flat piece ([`FlatPiece::exact_arcs`]) and in
    /// the areas of [`PlanarDevelopment::report`]. Default `false`: the polygons as
    /// given (a mesh's boundary).
    pub fn with_exact_arcs(mut self, exact_arcs: bool) -> Self {
        self.exact_arcs = exact_arcs;
        self
    }
    /// Whether the loops are read with their exact arcs ([`PlanarDevelopment::with_exact_arcs`]).
    pub fn exact_arcs(&self) -> bool {
        self.exact_arcs
    }
    /// The same face with a placement.
    pub fn with_placement(mut self, placement: Rigid2) -> Self {
        self.placement = placement;
        self
    }
    /// The unit normal (the side the flat piece is seen from).
    pub fn normal(&self) -> [f64; 3] {
        self.normal
    }
    /// The largest distance of a vertex from the plane.
    pub fn planarity_defect(&self) -> f64 {
        self.planarity
    }
    /// The label.
    pub fn label(&self) -> &str {
        &self.label
    }
    /// The placement (applied after the plane coordinates).
    pub fn placement(&self) -> Rigid2 {
        self.placement
    }
    /// Replaces the placement.
    pub fn set_placement(&mut self, placement: Rigid2) {
        self.placement = placement;
    }
    /// The 3D outline.
    pub fn outline_3d(&self) -> &[[f64; 3]] {
        &self.outline
    }
    fn local(&self, p: &[f64; 3]) -> [f64; 2] {
        let d = sub(p, self.origin);
        [dot(d, self.e1), dot(d, self.e2)]
    }
    /// The flat point of a 3D point (orthogonal projection onto the plane) and the
    /// point's distance to the plane.
    pub fn flat_of_point(&self, p: &[f64; 3]) -> ([f64; 2], f64) {
        (self.placement.apply(self.local(p)), dot(sub(p, self.origin), self.normal).abs())
    }
    /// The 3D point of a flat point.
    pub fn point_of_flat(&self, uv: [f64; 2]) -> [f64; 3] {
        let [a, b] = self.placement.inverse().apply(uv);
        axpy(axpy(self.origin, a, self.e1), b, self.e2)
    }
    /// The flat piece (outline counter-clockwise, holes clockwise).
    pub fn flat_piece(&self) -> FlatPiece {
        let local = FlatPiece {
            outline: self.outline.iter().map(|p| self.local(p)).collect(),
            holes: self.holes.iter().map(|h| h.iter().map(|p| self.local(p)).collect()).collect(),
            bend_lines: Vec::new(),
            label: self.label.clone(),
            exact_arcs: self.exact_arcs,
            markings: Vec::new(),
        };
        self.placement.apply_piece(&local)
    }
    /// Edge lengths and area, 3D against flat (zero to rounding for a planar face).
    pub fn report(&self) -> DevelopReport {
        let mut boundary = 0.0f64;
        for l in std::iter::once(&self.outline).chain(&self.holes) {
            for i in 0..l.len() {
                let (a, b) = (l[i], l[(i + 1) % l.len()]);
                let l3 = norm(sub(b, a));
                let lf = dist2(self.local(&a), self.local(&b));
                boundary = boundary.max(rel_err(lf, l3));
            }
        }
        let fp = self.flat_piece();
        let (area_3d, area_flat) = if self.exact_arcs {
            // the loops with their arcs, in the plane's own coordinates (an isometry
            // of the face) and as placed
            let ring = |l: &[[f64; 3]]| {
                let local: Vec<[f64; 2]> = l.iter().map(|p| self.local(p)).collect();
                crate::arcs::recognize(&local, norm(self.origin)).signed_area().abs()
            };
            let holes3: f64 = self.holes.iter().filter(|h| h.len() >= 3).map(|h| ring(h)).sum();
            (ring(&self.outline) - holes3, fp.area())
        } else {
            let holes3: f64 = self.holes.iter().filter(|h| h.len() >= 3).map(|h| norm(newell(h))).sum();
            let area_3d = norm(newell(&self.outline)) - holes3;
            (area_3d, signed_area(&fp.outline).abs() - fp.holes.iter().map(|h| signed_area(h).abs()).sum::<f64>())
        };
        DevelopReport {
            max_length_error_rel: boundary,
            max_boundary_error_rel: boundary,
            max_ruling_error_rel: 0.0,
            max_pair_error_rel: 0.0,
            area_3d,
            area_flat,
            area_error_rel: rel_err(area_flat, area_3d),
            estimated_integration_error: 0.0,
            folds: false,
        }
    }
}
