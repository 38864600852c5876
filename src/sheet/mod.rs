//! Sheet-metal solids: the two skins of a solid of constant thickness, its neutral
//! surface for a K-factor, and the neutral surface's exact development.
//!
//! A sheet-metal part bent from stock of thickness `T` is a B-rep solid whose faces
//! fall into two *skins* (the two sides of the sheet) and narrow *thickness faces*
//! (cut edges of width `T`, hole and notch walls). Each skin is a chain of faces
//! that meet tangentially (flats and bends). Opposite faces of the two skins are
//! parallel planes at distance `T` or coaxial cylinders of radii `r` and `r + T`.
//!
//! In a bend of inner radius `r` and angle `θ` the material is stretched outside and
//! compressed inside; the fibre that keeps its length lies at `K·T` from the inner
//! skin (`K` the K-factor, 0.5 for the mid-surface), so the bend's flat width, the
//! *bend allowance*, is `(r + K·T)·θ`; for a 90° bend `(r + K·T)·π/2`. Flats keep
//! their length on both skins, so the flat length of a part is the sum of the
//! straight lengths between tangent lines plus the bend allowances.
//!
//! [`analyse_solid`] finds the skins and `T`, and refuses a solid that is not a
//! sheet ([`SheetError`]). [`NeutralSurface::build`] makes the neutral surface: each
//! flat the inner skin's plane moved by `K·T` into the sheet, each bend the inner
//! cylinder's axis with radius `r + K·T` over the same angle (a conical bend: the
//! inner cone moved by `K·T` along its normal, same axis and semi-angle), trims and
//! holes carried across along the normal (flats: translated; cylinders: mapped
//! radially, which keeps the angle and the axial position; exact for holes punched
//! before bending, whose walls are normal to the sheet). [`SheetDevelopment`]
//! unfolds it with [`crate::develop`].
//!
//! # Exactness
//! The neutral faces are analytic, so they are not fitted by the B-spline fits of
//! [`mod@crate::fit`] (a polynomial curve of planes only approximates a circular
//! cylinder, whose dual curve is rational quadratic). A neutral bend is developed
//! as the exact ruled surface `X(θ, x) = c + R(cos θ·u + sin θ·v) + x·a`
//! ([`NeutralCylinder`], a [`crate::develop::Ruled`]): its turning rate is zero and
//! its directrix speed is the constant `R`, so the Chebyshev integration of the
//! development is exact and the strip's flat width is `R·θ` to rounding. A conical
//! bend's rulings turn at a constant rate, integrated to the development's 1e-12
//! tolerance. Both are written to STEP exactly as rational quadratic ruled patches. Planar flats are
//! developed by a rigid motion. Joins along tangent lines lay the pieces out.
//!
//! # Flats between bends of opposite sense
//! When a flat lies between two bends whose inner skins are on opposite sides (the
//! wall of a hat section) and `K ≠ 0.5`, the neutral fibres of the two bends lie at
//! `K·T` and `(1 − K)·T` from the same skin: no single plane is tangent to both
//! neutral cylinders. The flat's neutral plane is taken at `K·T` from the inner
//! skin of its first bend (its length between the tangent lines is the same at any
//! depth), and for the development each piece is moved rigidly (a translation
//! along the flat's normal, which changes nothing in its development) so that
//! neighbouring pieces share their tangent lines. The 3D neutral surface written
//! to STEP is the unmoved one and then has steps of `|1 − 2K|·T` there; the report
//! says so.
use crate::cad::{CadFace, CadModel, SurfaceKind};
use crate::develop::{Ruled, RulingFrame};
use crate::geom::{add, axpy, bbox2, cross, dot, norm, scale, sub, unit};
use std::collections::{BTreeMap, HashMap, VecDeque};

/// The box of no points: it overlaps nothing.
const EMPTY_BOX: ([f64; 2], [f64; 2]) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);

mod develop;
mod merge;
pub use merge::merge_touching_solids;
#[cfg(test)]
mod tests;

pub use develop::{BendResult, SheetDevelopment};

/// Default K-factor: the neutral fibre in the middle of the sheet.
pub const DEFAULT_K_FACTOR: f64 = 0.5;
/// Default relative tolerance of the thickness: every opposite pair of skin faces
/// must be `T` apart to `1e-3·T`.
pub const DEFAULT_THICKNESS_REL_TOL: f64 = 1e-3;
/// Angle (radians) below which two planes count as parallel and two axes as
/// parallel.
pub const PARALLEL_ANGLE_TOL: f64 = 1e-6;
/// Largest angle (radians) between nearly opposite planes that are taken as the two
/// sides of a tapered sheet (and refused as not of constant thickness).
pub const TAPER_ANGLE_MAX: f64 = 0.35;
/// Largest thickness of a sheet relative to the square root of its skin area.
pub const MAX_THICKNESS_RATIO: f64 = 0.25;

/// Options of the sheet-metal analysis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SheetOptions {
    /// K-factor: depth of the neutral fibre as a fraction of the thickness, from the
    /// inner skin of each bend; in `[0, 1]`, default 0.5
    pub k_factor: f64,
    /// relative tolerance of the thickness (see [`DEFAULT_THICKNESS_REL_TOL`])
    pub thickness_rel_tol: f64,
}

impl Default for SheetOptions {
    fn default() -> Self {
        Self { k_factor: DEFAULT_K_FACTOR, thickness_rel_tol: DEFAULT_THICKNESS_REL_TOL }
    }
}

impl SheetOptions {
    /// The options with another K-factor.
    pub fn with_k_factor(mut self, k: f64) -> Self {
        self.k_factor = k;
        self
    }
}

pub use crate::error::SheetError;

/// Role of a face of a sheet-metal solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum FaceRole {
    /// on skin 0 or 1
    Skin(u8),
    /// a narrow face of width `T` between the skins (cut edge), planar or convex
    ThicknessEdge,
    /// a concave narrow face: a hole or notch wall
    HoleWall,
}

/// A flat of the sheet: a plane face of skin 0 and its opposite faces.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Flat {
    /// index of the skin-0 face in [`CadModel::faces`]
    pub face: usize,
    /// the opposite faces on skin 1
    pub partners: Vec<usize>,
    /// outward unit normal of the skin-0 face (the sheet lies behind it)
    pub normal: [f64; 3],
    /// a point of the skin-0 face's plane
    pub origin: [f64; 3],
    /// skin of the inner side of the adjacent bends (0 when there are none)
    pub inner_skin: u8,
    /// true if adjacent bends have their inner sides on different skins
    pub conflicting_bends: bool,
}

/// An axial extent `(x₀, x₁)` along a bend's axis.
pub type AxialRange = (f64, f64);

/// A bend: a concave (inner) and a convex (outer) coaxial cylinder (or cone) face.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Bend {
    /// the inner (concave, radius `r`) face
    pub inner_face: usize,
    /// the outer (convex, radius `r + T`) face
    pub outer_face: usize,
    /// skin of the inner face
    pub inner_skin: u8,
    /// a point of the axis
    pub axis_origin: [f64; 3],
    /// unit axis direction `a`
    pub axis: [f64; 3],
    /// unit radial direction `u` at angle 0 (`v = a × u`)
    pub u: [f64; 3],
    /// inner radius `r` (of a cone: at `axis_origin`)
    pub inner_radius: f64,
    /// outer radius at the same axial position (`r + T/cos α`)
    pub outer_radius: f64,
    /// semi-angle `α` of a conical bend (0 for a cylinder); the loops' `x` then runs
    /// along the rulings
    pub semi_angle: f64,
    /// angular range `[θ₀, θ₁]` of the inner face about the axis (radians)
    pub theta: (f64, f64),
    /// the inner face's loops in `(θ, x)` (`x` along the axis from `axis_origin`), outer first
    pub loops: Vec<Vec<[f64; 2]>>,
}

impl Bend {
    /// The bend angle `θ₁ − θ₀` (radians).
    pub fn angle(&self) -> f64 {
        self.theta.1 - self.theta.0
    }
    fn v(&self) -> [f64; 3] {
        cross(self.axis, self.u)
    }
}

/// The result of [`analyse_solid`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SheetSolid {
    /// solid occurrence index
    pub solid: usize,
    /// the thickness `T` (median distance of the opposite skin faces, model units)
    pub thickness: f64,
    /// smallest and largest distance of opposite skin faces
    pub thickness_range: (f64, f64),
    /// number of opposite face pairs measured
    pub pairs: usize,
    /// role of every face of the solid (indices into [`CadModel::faces`])
    pub roles: Vec<(usize, FaceRole)>,
    /// the flats
    pub flats: Vec<Flat>,
    /// the bends
    pub bends: Vec<Bend>,
    /// what the analysis noticed
    pub notes: Vec<String>,
}

// ---------------------------------------------------------------- vectors

/// Component of `p − c` orthogonal to the unit axis `a`.
fn radial(p: &[f64; 3], c: &[f64; 3], a: &[f64; 3]) -> [f64; 3] {
    let d = sub(p, c);
    axpy(d, -dot(d, a), a)
}

// ---------------------------------------------------------------- face geometry

#[derive(Clone, Debug)]
enum Geo {
    Plane {
        o: [f64; 3],
        n: [f64; 3],
    },
    /// circular cylinder (`alpha = 0`) or cone: radius `r + v·tan(alpha)` at the axial
    /// position `v` from `c` along `a`
    Cyl {
        c: [f64; 3],
        a: [f64; 3],
        r: f64,
        alpha: f64,
        convex: bool,
    },
    /// any other surface (B-spline, extrusion, sphere, torus, ...): never a skin, at
    /// most a thickness face (a cut wall across a bend is a ruled B-spline)
    Other,
}

struct FaceInfo<'a> {
    index: usize,
    face: &'a CadFace,
    geo: Geo,
    area: f64,
    perimeter: f64,
}

fn loop_length(l: &[[f64; 3]]) -> f64 {
    (0..l.len()).map(|i| norm(sub(l[(i + 1) % l.len()], l[i]))).sum()
}

fn face_points(f: &CadFace) -> impl Iterator<Item = &[f64; 3]> {
    f.samples.points.iter().chain(f.boundary.iter().flatten())
}

/// An orthonormal pair spanning the plane orthogonal to the unit vector `n`.
fn plane_frame(n: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let t = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = unit(axpy(t, -dot(t, n), n)).unwrap_or([0.0, 1.0, 0.0]);
    (e1, cross(n, e1))
}

/// Overlap of two intervals relative to the smaller one.
fn overlap_frac(a: (f64, f64), b: (f64, f64)) -> f64 {
    let o = a.1.min(b.1) - a.0.max(b.0);
    let s = (a.1 - a.0).min(b.1 - b.0);
    if s > 0.0 {
        o / s
    } else if o >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// A pair of opposite faces and their distance range.
#[derive(Clone, Debug)]
struct Pair {
    i: usize,
    j: usize,
    dmin: f64,
    dmax: f64,
    exact: bool,
}

/// Opposite planes: anti-parallel within [`TAPER_ANGLE_MAX`], `j` behind `i`, and
/// overlapping when projected on `i`'s plane. Distances from the points of each face
/// to the other's plane.
fn plane_pair(fi: &FaceInfo, fj: &FaceInfo, eps: f64) -> Option<Pair> {
    let (Geo::Plane { o: oi, n: ni }, Geo::Plane { o: oj, n: nj }) = (&fi.geo, &fj.geo) else { return None };
    let c = dot(ni, nj);
    if c > -TAPER_ANGLE_MAX.cos() {
        return None;
    }
    let exact = c < -PARALLEL_ANGLE_TOL.cos();
    let (e1, e2) = plane_frame(ni);
    let proj = |p: &[f64; 3]| [dot(sub(p, oi), e1), dot(sub(p, oi), e2)];
    let (la, ha) = bbox2(face_points(fi.face).map(proj)).unwrap_or(EMPTY_BOX);
    let (lb, hb) = bbox2(face_points(fj.face).map(proj)).unwrap_or(EMPTY_BOX);
    if overlap_frac((la[0], ha[0]), (lb[0], hb[0])) <= 1e-6 || overlap_frac((la[1], ha[1]), (lb[1], hb[1])) <= 1e-6 {
        return None;
    }
    let mut dmin = f64::INFINITY;
    let mut dmax = f64::NEG_INFINITY;
    for p in face_points(fj.face) {
        let d = -dot(ni, sub(p, oi));
        dmin = dmin.min(d);
        dmax = dmax.max(d);
    }
    for p in face_points(fi.face) {
        let d = -dot(nj, sub(p, oj));
        dmin = dmin.min(d);
        dmax = dmax.max(d);
    }
    (dmin > eps).then_some(Pair { i: fi.index, j: fj.index, dmin, dmax, exact })
}

/// Opposite cylinders: coaxial, one concave (inner) and one convex (outer) of the
/// larger radius, overlapping in angle and along the axis.
fn cylinder_pair(fi: &FaceInfo, fj: &FaceInfo, eps: f64) -> Option<Pair> {
    let (Geo::Cyl { c: ci, a: ai, r: ri, alpha: al_i, convex: vi }, Geo::Cyl { c: cj, a: aj, r: rj, alpha: al_j, convex: vj }) = (&fi.geo, &fj.geo) else {
        return None;
    };
    if vi == vj || dot(ai, aj).abs() < PARALLEL_ANGLE_TOL.cos() {
        return None;
    }
    // j's semi-angle about i's axis direction
    let al_j = if dot(ai, aj) < 0.0 { -al_j } else { *al_j };
    if (al_i - al_j).abs() > PARALLEL_ANGLE_TOL || norm(radial(cj, ci, ai)) > eps + 1e-9 * ri.max(*rj) {
        return None;
    }
    // radii of both at i's origin; opposite cones of one family are cos(α)·Δρ apart
    let rj0 = rj + dot(sub(ci, cj), ai) * al_j.tan();
    let (r_in, r_out) = if *vi { (rj0, *ri) } else { (*ri, rj0) };
    if !(r_out > r_in + eps) {
        return None;
    }
    let mean_dir = |f: &FaceInfo| {
        let s = f.face.samples.points.iter().fold([0.0; 3], |s, p| add(s, unit(radial(p, ci, ai)).unwrap_or([0.0; 3])));
        unit(s)
    };
    match (mean_dir(fi), mean_dir(fj)) {
        (Some(a), Some(b)) if dot(a, b) > 0.0 => {}
        _ => return None,
    }
    let axial = |f: &FaceInfo| {
        face_points(f.face).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let x = dot(sub(p, ci), ai);
            (lo.min(x), hi.max(x))
        })
    };
    if overlap_frac(axial(fi), axial(fj)) <= 1e-6 {
        return None;
    }
    let d = (r_out - r_in) * al_i.cos();
    Some(Pair { i: fi.index, j: fj.index, dmin: d, dmax: d, exact: true })
}

/// True if neighbouring faces meet tangentially (they belong to the same skin).
fn tangent(a: &Geo, b: &Geo, eps: f64) -> bool {
    let par = PARALLEL_ANGLE_TOL.cos();
    match (a, b) {
        (Geo::Plane { o: oa, n: na }, Geo::Plane { o: ob, n: nb }) => dot(na, nb) > par && dot(na, sub(ob, oa)).abs() < eps,
        (Geo::Plane { o, n }, Geo::Cyl { c, a, r, alpha, .. }) | (Geo::Cyl { c, a, r, alpha, .. }, Geo::Plane { o, n }) => {
            if *alpha == 0.0 {
                dot(n, a).abs() < PARALLEL_ANGLE_TOL && (dot(n, sub(c, o)).abs() - r).abs() < eps + 1e-9 * r
            } else {
                // a plane along a ruling: through the apex, at the semi-angle to the axis
                let apex = axpy(c, -r / alpha.tan(), a);
                (dot(n, a).abs() - alpha.sin().abs()).abs() < PARALLEL_ANGLE_TOL && dot(n, sub(apex, o)).abs() < eps
            }
        }
        (Geo::Other, _) | (_, Geo::Other) => false,
        (Geo::Cyl { c: c1, a: a1, r: r1, alpha: al1, .. }, Geo::Cyl { c: c2, a: a2, r: r2, alpha: al2, .. }) => {
            if dot(a1, a2).abs() < par {
                return false;
            }
            if *al1 != 0.0 || *al2 != 0.0 {
                // faces of one cone
                let al2 = if dot(a1, a2) < 0.0 { -al2 } else { *al2 };
                let r20 = r2 + dot(sub(c1, c2), a1) * al2.tan();
                return (al1 - al2).abs() < PARALLEL_ANGLE_TOL && norm(radial(c2, c1, a1)) < eps && (r20 - r1).abs() < eps;
            }
            let d = norm(radial(c2, c1, a1));
            let tol = eps + 1e-9 * r1.max(*r2);
            (d - (r1 + r2)).abs() < tol || (d - (r1 - r2).abs()).abs() < tol
        }
    }
}

fn find(p: &mut [usize], mut i: usize) -> usize {
    while p[i] != i {
        p[i] = p[p[i]];
        i = p[i];
    }
    i
}

fn kind_name(k: &SurfaceKind) -> String {
    match k {
        SurfaceKind::Plane { .. } => "plane".into(),
        SurfaceKind::Cylinder { .. } => "cylinder".into(),
        SurfaceKind::Cone { .. } => "cone".into(),
        SurfaceKind::BSpline { .. } => "B-spline".into(),
        SurfaceKind::LinearExtrusion { .. } => "linear extrusion".into(),
        SurfaceKind::Sphere { .. } => "sphere".into(),
        SurfaceKind::Torus { .. } => "torus".into(),
        SurfaceKind::Other(s) => s.clone(),
    }
}

/// The solid occurrences of a model, in order.
pub fn solids(model: &CadModel) -> Vec<usize> {
    let mut s: Vec<usize> = model.faces.iter().map(|f| f.solid).collect();
    s.sort_unstable();
    s.dedup();
    s
}

/// Finds the skins, thickness, flats and bends of one solid occurrence.
///
/// The skins are the two groups of tangentially connected faces that have the
/// largest area of opposite face pairs between them; every skin face must have an
/// opposite face on the other skin, all at the same distance `T` (to
/// [`SheetOptions::thickness_rel_tol`]), and every other face must be a narrow face
/// (mean width `2·area/perimeter` at most `T`).
///
/// # Errors
/// [`SheetError`] naming the solid, the faces and the numbers involved.
pub fn analyse_solid(model: &CadModel, solid: usize, opts: &SheetOptions) -> Result<SheetSolid, SheetError> {
    if !(0.0..=1.0).contains(&opts.k_factor) {
        return Err(SheetError::KFactor(opts.k_factor));
    }
    let mut infos: Vec<FaceInfo> = Vec::new();
    for (index, face) in model.faces.iter().enumerate().filter(|(_, f)| f.solid == solid) {
        let geo = match &face.kind {
            SurfaceKind::Plane { origin, normal } => Geo::Plane { o: *origin, n: unit(normal).unwrap_or(*normal) },
            SurfaceKind::Cylinder { origin, axis, radius } => {
                let a = unit(axis).unwrap_or(*axis);
                let s: f64 = face.samples.points.iter().zip(&face.samples.normals).map(|(p, n)| dot(n, radial(p, origin, &a))).sum();
                Geo::Cyl { c: *origin, a, r: *radius, alpha: 0.0, convex: s > 0.0 }
            }
            SurfaceKind::Cone { origin, axis, radius, semi_angle } => {
                let a = unit(axis).unwrap_or(*axis);
                let s: f64 = face.samples.points.iter().zip(&face.samples.normals).map(|(p, n)| dot(n, radial(p, origin, &a))).sum();
                Geo::Cyl { c: *origin, a, r: *radius, alpha: *semi_angle, convex: s > 0.0 }
            }
            _ => Geo::Other,
        };
        let perimeter = face.boundary.iter().map(|l| loop_length(l)).sum();
        infos.push(FaceInfo { index, face, geo, area: face.samples.area(), perimeter });
    }
    if infos.is_empty() {
        return Err(SheetError::NoSolid { solid });
    }
    let (lo, hi) = infos.iter().flat_map(|f| face_points(f.face)).fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])], [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])])
    });
    let size = norm(sub(hi, lo));
    let eps = 1e-7 * size;
    let local: HashMap<usize, usize> = infos.iter().enumerate().map(|(k, f)| (f.index, k)).collect();
    // groups of tangentially connected faces
    let n = infos.len();
    let mut parent: Vec<usize> = (0..n).collect();
    for (k, f) in infos.iter().enumerate() {
        for nb in &f.face.neighbours {
            if let Some(&m) = local.get(nb) {
                if tangent(&f.geo, &infos[m].geo, eps) {
                    let (ra, rb) = (find(&mut parent, k), find(&mut parent, m));
                    parent[ra] = rb;
                }
            }
        }
    }
    let group: Vec<usize> = (0..n).map(|k| find(&mut parent, k)).collect();
    // opposite pairs between groups, scored by the smaller face area
    let mut pairs: Vec<Pair> = Vec::new();
    for a in 0..n {
        for b in 0..n {
            if a == b || group[a] == group[b] {
                continue;
            }
            let p = if b > a { cylinder_pair(&infos[a], &infos[b], eps) } else { None };
            if let Some(p) = plane_pair(&infos[a], &infos[b], eps).or(p) {
                pairs.push(p);
            }
        }
    }
    let mut score: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for p in &pairs {
        let (ga, gb) = (group[local[&p.i]], group[local[&p.j]]);
        let key = (ga.min(gb), ga.max(gb));
        *score.entry(key).or_insert(0.0) += infos[local[&p.i]].area.min(infos[local[&p.j]].area);
    }
    let Some((&(g0, g1), _)) = score.iter().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0))) else {
        let other: Vec<String> =
            infos.iter().filter(|f| matches!(f.geo, Geo::Other)).map(|f| format!("{} ({} surface)", f.face.id, kind_name(&f.face.kind))).collect();
        let unread = if other.is_empty() {
            String::new()
        } else {
            format!("; faces {} are of types skins are not read from (planes, cylinders, cones)", other.join(", "))
        };
        return Err(SheetError::NoSkins { solid, unread });
    };
    // skin 0 is the larger group
    let area_of = |g: usize| infos.iter().enumerate().filter(|(k, _)| group[*k] == g).map(|(_, f)| f.area).sum::<f64>();
    let (g0, g1) = if area_of(g0) >= area_of(g1) { (g0, g1) } else { (g1, g0) };
    let skin_of = |k: usize| -> Option<u8> {
        if group[k] == g0 {
            Some(0)
        } else if group[k] == g1 {
            Some(1)
        } else {
            None
        }
    };
    // nearest opposite face of every skin face
    let mut nearest: HashMap<usize, (f64, f64, usize, bool)> = HashMap::new();
    for p in &pairs {
        let (ka, kb) = (local[&p.i], local[&p.j]);
        let (Some(sa), Some(sb)) = (skin_of(ka), skin_of(kb)) else { continue };
        if sa == sb {
            continue;
        }
        for (k, other) in [(ka, kb), (kb, ka)] {
            let e = nearest.entry(k).or_insert((p.dmin, p.dmax, other, p.exact));
            if p.dmin < e.0 {
                *e = (p.dmin, p.dmax, other, p.exact);
            }
        }
    }
    let mut notes = Vec::new();
    let mut dists: Vec<f64> = Vec::new();
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut worst = (0.0f64, String::new());
    for k in 0..n {
        if skin_of(k).is_none() {
            continue;
        }
        let Some(&(dmin, dmax, other, _)) = nearest.get(&k) else {
            return Err(SheetError::Unpaired { solid, face: infos[k].face.id.clone() });
        };
        dists.push(0.5 * (dmin + dmax));
        tmin = tmin.min(dmin);
        tmax = tmax.max(dmax);
        if dmax - dmin >= worst.0 {
            worst = (dmax - dmin, format!("{} and {}", infos[k].face.id, infos[other].face.id));
        }
    }
    dists.sort_by(f64::total_cmp);
    let thickness = dists[dists.len() / 2];
    let tol = opts.thickness_rel_tol;
    if tmax - tmin > tol * thickness {
        // name the pair farthest from the median when no pair is itself tapered
        if worst.0 <= tol * thickness {
            for k in 0..n {
                if let Some(&(dmin, dmax, other, _)) = nearest.get(&k) {
                    let dev = (dmin - thickness).abs().max((dmax - thickness).abs());
                    if dev > worst.0 {
                        worst = (dev, format!("{} and {}", infos[k].face.id, infos[other].face.id));
                    }
                }
            }
        }
        return Err(SheetError::NonConstantThickness { unit: model.unit.short_name(), solid, min: tmin, max: tmax, tol, faces: worst.1 });
    }
    let skin_area = area_of(g0);
    let ratio = thickness / skin_area.sqrt().max(1e-300);
    if ratio > MAX_THICKNESS_RATIO {
        return Err(SheetError::NotThin { unit: model.unit.short_name(), solid, thickness, ratio, max: MAX_THICKNESS_RATIO });
    }
    // the other faces are narrow
    let mut roles = Vec::with_capacity(n);
    let (mut edges, mut holes) = (0, 0);
    let mut others: Vec<String> = Vec::new();
    for (k, f) in infos.iter().enumerate() {
        let role = match skin_of(k) {
            Some(s) => FaceRole::Skin(s),
            None => {
                let width = 2.0 * f.area / f.perimeter.max(1e-300);
                if width > thickness * (1.0 + 10.0 * tol) {
                    if matches!(f.geo, Geo::Other) {
                        return Err(SheetError::UnsupportedFace {
                            unit: model.unit.short_name(),
                            solid,
                            face: f.face.id.clone(),
                            kind: kind_name(&f.face.kind),
                            width,
                            thickness,
                        });
                    }
                    return Err(SheetError::NotAThicknessFace { unit: model.unit.short_name(), solid, face: f.face.id.clone(), width, thickness });
                }
                if matches!(f.geo, Geo::Other) {
                    others.push(format!("{} ({})", f.face.id, kind_name(&f.face.kind)));
                }
                if matches!(f.geo, Geo::Cyl { convex: false, .. }) {
                    holes += 1;
                    FaceRole::HoleWall
                } else {
                    edges += 1;
                    FaceRole::ThicknessEdge
                }
            }
        };
        roles.push((f.index, role));
    }
    notes.push(format!(
        "solid {solid}: thickness {thickness:.9e} (opposite faces {tmin:.9e} to {tmax:.9e} apart, {} skin faces), {edges} thickness edge faces, {holes} hole or notch walls",
        dists.len()
    ));
    if !others.is_empty() {
        notes.push(format!(
            "solid {solid}: {} thickness faces are neither planes nor cylinders nor cones and only bound the pattern (cut walls across bends): {}",
            others.len(),
            others.join(", ")
        ));
    }
    // bends: from every cylinder face of skin 0 and its opposite face
    let mut bends: Vec<Bend> = Vec::new();
    let mut bend_of_face: HashMap<usize, usize> = HashMap::new();
    for k in 0..n {
        if skin_of(k) != Some(0) {
            continue;
        }
        let Geo::Cyl { convex, .. } = infos[k].geo else { continue };
        let other = nearest[&k].2;
        let (ki, ko) = if convex { (other, k) } else { (k, other) };
        let Geo::Cyl { c, a, r, alpha, .. } = infos[ki].geo else { continue };
        if alpha.abs() >= 0.5 * std::f64::consts::PI - 1e-3 {
            return Err(SheetError::Unsupported { solid, reason: format!("bend face {} is a cone of semi-angle {alpha}", infos[ki].face.id) });
        }
        let r_out = r + nearest[&k].0 / alpha.cos();
        let fi = infos[ki].face;
        let centroid = fi.samples.points.iter().fold([0.0; 3], add);
        let u = unit(radial(&scale(centroid, 1.0 / fi.samples.points.len().max(1) as f64), &c, &a))
            .ok_or_else(|| SheetError::Unsupported { solid, reason: format!("bend face {} has no samples", fi.id) })?;
        let v = cross(a, u);
        let loops: Vec<Vec<[f64; 2]>> = fi
            .boundary
            .iter()
            .map(|l| {
                l.iter()
                    .map(|p| {
                        let d = sub(p, c);
                        [dot(d, v).atan2(dot(d, u)), dot(d, a) / alpha.cos()]
                    })
                    .collect()
            })
            .collect();
        let (t0, t1) = loops.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
        if !(t1 > t0) || t1 - t0 > std::f64::consts::PI * 1.999 {
            return Err(SheetError::Unsupported { solid, reason: format!("bend face {} spans no angle or a full turn", fi.id) });
        }
        bend_of_face.insert(ki, bends.len());
        bend_of_face.insert(ko, bends.len());
        bends.push(Bend {
            inner_face: infos[ki].index,
            outer_face: infos[ko].index,
            inner_skin: skin_of(ki).unwrap_or(0),
            axis_origin: c,
            axis: a,
            u,
            inner_radius: r,
            outer_radius: r_out,
            semi_angle: alpha,
            theta: (t0, t1),
            loops,
        });
    }
    // flats: plane faces of skin 0, inner side from the adjacent bends
    let mut flats = Vec::new();
    let mut decided: Vec<bool> = Vec::new();
    for k in 0..n {
        if skin_of(k) != Some(0) {
            continue;
        }
        let Geo::Plane { o, n: nrm } = infos[k].geo else { continue };
        let partners: Vec<usize> =
            nearest.iter().filter(|(kk, e)| e.2 == k && skin_of(**kk) == Some(1)).map(|(kk, _)| infos[*kk].index).chain([infos[nearest[&k].2].index]).collect();
        let mut partners = partners;
        partners.sort_unstable();
        partners.dedup();
        let mut sides: Vec<u8> = Vec::new();
        for f in std::iter::once(infos[k].index).chain(partners.iter().copied()) {
            for nb in &model.faces[f].neighbours {
                if let Some(b) = local.get(nb).and_then(|m| bend_of_face.get(m)) {
                    sides.push(bends[*b].inner_skin);
                }
            }
        }
        let inner_skin = sides.first().copied().unwrap_or(0);
        let conflicting = sides.iter().any(|s| *s != inner_skin);
        decided.push(!sides.is_empty());
        flats.push(Flat { face: infos[k].index, partners, normal: nrm, origin: o, inner_skin, conflicting_bends: conflicting });
    }
    // a flat with no bend beside it (a plate continuing a flange across a cut) takes
    // the inner side of the flat it continues, so both neutral planes are one plane
    let faces_of = |f: &Flat| -> Vec<usize> { std::iter::once(f.face).chain(f.partners.iter().copied()).collect() };
    for _ in 0..flats.len() {
        let mut changed = false;
        for i in 0..flats.len() {
            if decided[i] {
                continue;
            }
            let mine = faces_of(&flats[i]);
            let from =
                (0..flats.len()).find(|&j| decided[j] && faces_of(&flats[j]).iter().any(|g| mine.iter().any(|f| model.faces[*f].neighbours.contains(g))));
            if let Some(j) = from {
                flats[i].inner_skin = flats[j].inner_skin;
                decided[i] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Ok(SheetSolid { solid, thickness, thickness_range: (tmin, tmax), pairs: dists.len(), roles, flats, bends, notes })
}

/// The straight edge two planar faces of one plane share (the extreme boundary points
/// of `a` that lie on `b`'s boundary), or `None` when they are not one plane (same
/// orientation) or share no stretch of boundary.
fn coplanar_edge(a: &CadFace, b: &CadFace, eps: f64) -> Option<[[f64; 3]; 2]> {
    let (SurfaceKind::Plane { origin: oa, normal: na }, SurfaceKind::Plane { origin: ob, normal: nb }) = (&a.kind, &b.kind) else { return None };
    if dot(na, nb) < 1.0 - 1e-9 || dot(na, sub(ob, oa)).abs() > eps {
        return None;
    }
    let on_b = |p: &[f64; 3]| {
        b.boundary.iter().any(|l| {
            (0..l.len()).any(|i| {
                let (s, t) = (&l[i], &l[(i + 1) % l.len()]);
                let d = sub(t, s);
                let dd = dot(d, d);
                let u = if dd > 0.0 { (dot(sub(p, s), d) / dd).clamp(0.0, 1.0) } else { 0.0 };
                norm(sub(p, axpy(s, u, d))) <= eps
            })
        })
    };
    let shared: Vec<[f64; 3]> = a.boundary.iter().flatten().filter(|p| on_b(p)).copied().collect();
    // the two points farthest apart
    let mut best: Option<([f64; 3], [f64; 3], f64)> = None;
    for (i, p) in shared.iter().enumerate() {
        for q in &shared[i + 1..] {
            let d = norm(sub(q, p));
            if best.is_none_or(|b| d > b.2) {
                best = Some((*p, *q, d));
            }
        }
    }
    best.filter(|b| b.2 > eps).map(|(p, q, _)| [p, q])
}

// ---------------------------------------------------------------- neutral surface

/// A neutral bend: the circular cylinder `X(θ, x) = c + R·e(θ) + x·a`, `e(θ) = cos θ·u +
/// sin θ·v`, or for a semi-angle `α ≠ 0` the cone `X(θ, x) = c + (R + x sin α)·e(θ) +
/// x cos α·a` (`x` along the rulings), over a region of `(θ, x)`, as a [`Ruled`] surface.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NeutralCylinder {
    /// a point of the axis
    pub origin: [f64; 3],
    /// unit axis `a`
    pub axis: [f64; 3],
    /// unit radial direction at `θ = 0`
    pub u: [f64; 3],
    /// neutral radius `R = r + K·T/cos α` (at `origin`)
    pub radius: f64,
    /// semi-angle `α` (0 for a cylinder)
    pub semi_angle: f64,
    /// angular range (the t-domain)
    pub theta: (f64, f64),
    /// trim loops in `(θ, x)`, outer first
    pub loops: Vec<Vec<[f64; 2]>>,
}

impl NeutralCylinder {
    fn v(&self) -> [f64; 3] {
        cross(self.axis, self.u)
    }
    fn radial_dir(&self, t: f64) -> [f64; 3] {
        let (s, c) = t.sin_cos();
        add(scale(self.u, c), scale(self.v(), s))
    }
    /// The point `X(θ, x)`.
    pub fn point(&self, t: f64, x: f64) -> [f64; 3] {
        let (sa, ca) = self.semi_angle.sin_cos();
        add(axpy(self.origin, self.radius + x * sa, self.radial_dir(t)), scale(self.axis, x * ca))
    }
    /// The axial extent of the region on the ruling `θ = t` (the region's vertices
    /// on that ruling; for an end ruling, the tangent line).
    pub fn ruling_extent(&self, t: f64) -> Option<(f64, f64)> {
        let tol = 1e-9 * (self.theta.1 - self.theta.0).abs().max(1e-300);
        let xs: Vec<f64> = self.loops.first()?.iter().filter(|p| (p[0] - t).abs() <= tol).map(|p| p[1]).collect();
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (hi > lo).then_some((lo, hi))
    }
    /// The same cylinder moved by `d`.
    pub fn translated(&self, d: &[f64; 3]) -> Self {
        Self { origin: add(self.origin, d), ..self.clone() }
    }
}

impl Ruled for NeutralCylinder {
    fn t_domain(&self) -> (f64, f64) {
        self.theta
    }
    fn frame(&self, t: f64, x: f64) -> RulingFrame {
        let (s, c) = t.sin_cos();
        let (sa, ca) = self.semi_angle.sin_cos();
        let v = self.v();
        let e = add(scale(self.u, c), scale(v, s));
        let de = add(scale(self.u, -s), scale(v, c));
        RulingFrame {
            point: add(axpy(self.origin, self.radius + x * sa, e), scale(self.axis, x * ca)),
            point_dt: scale(de, self.radius + x * sa),
            ruling: add(scale(e, sa), scale(self.axis, ca)),
            ruling_dt: scale(de, sa),
            normal: add(scale(e, ca), scale(self.axis, -sa)),
        }
    }
}

/// A neutral flat: a plane polygon with holes.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NeutralPlane {
    /// outer loop (3D, first point not repeated)
    pub outline: Vec<[f64; 3]>,
    /// holes
    pub holes: Vec<Vec<[f64; 3]>>,
    /// unit normal (the skin-0 face's outward normal)
    pub normal: [f64; 3],
    /// a point of the plane
    pub origin: [f64; 3],
    /// depth below skin 0 (model units)
    pub depth: f64,
}

impl NeutralPlane {
    /// The same plane moved by `d`.
    pub fn translated(&self, d: &[f64; 3]) -> Self {
        let mv = |l: &Vec<[f64; 3]>| l.iter().map(|p| add(p, d)).collect::<Vec<_>>();
        Self { outline: mv(&self.outline), holes: self.holes.iter().map(mv).collect(), origin: add(self.origin, d), ..self.clone() }
    }
}

/// One piece of the neutral surface.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum NeutralPiece {
    /// a flat (index into [`SheetSolid::flats`])
    Flat(usize, NeutralPlane),
    /// a bend (index into [`SheetSolid::bends`])
    Bend(usize, NeutralCylinder),
}

/// Two neutral pieces sharing a tangent line.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct NeutralJoin {
    /// first piece
    pub a: usize,
    /// second piece
    pub b: usize,
    /// end ruling angle of the bend side(s): `(angle on a, angle on b)`, `None` for a flat
    pub theta: (Option<f64>, Option<f64>),
    /// axial extent `(x₀, x₁)` of the edge the two faces share, on the bend side(s)
    /// (cylindrical bends; `None` for a flat or a cone): a bend whose end ruling meets
    /// several faces (a notch or a cut across the tangent line) joins each along its
    /// own part of that ruling
    pub extent: (Option<AxialRange>, Option<AxialRange>),
    /// for two coplanar flats that meet across a cut (a plate continuing a flange):
    /// the straight edge their skin faces share
    pub edge: Option<[[f64; 3]; 2]>,
}

/// The neutral surface of a sheet-metal solid for one K-factor.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NeutralSurface {
    /// the K-factor used
    pub k_factor: f64,
    /// the thickness
    pub thickness: f64,
    /// pieces: flats in the order of [`SheetSolid::flats`], then bends
    pub pieces: Vec<NeutralPiece>,
    /// shared tangent lines
    pub joins: Vec<NeutralJoin>,
    /// what the construction noticed
    pub notes: Vec<String>,
}

/// Depth of a flat's neutral plane below skin 0: `K·T` when the inner side of its
/// bends is skin 0, `(1 − K)·T` when it is skin 1.
pub fn neutral_depth(inner_skin: u8, k: f64, t: f64) -> f64 {
    if inner_skin == 0 {
        k * t
    } else {
        (1.0 - k) * t
    }
}

/// Maps a point of an inner skin cylinder (radius `r` about the axis `c + s·a`) to
/// the cylinder of radius `big_r`, keeping its angle and axial position.
pub fn map_radially(p: &[f64; 3], c: &[f64; 3], a: &[f64; 3], big_r: f64) -> [f64; 3] {
    let rad = radial(p, c, a);
    let r = norm(rad);
    if r == 0.0 {
        return *p;
    }
    axpy(sub(p, rad), big_r / r, rad)
}

impl NeutralSurface {
    /// Builds the neutral surface of `sheet` (analysed from `model`) for the K-factor `k`.
    ///
    /// # Errors
    /// [`SheetError::KFactor`] for `k` outside `[0, 1]`.
    pub fn build(model: &CadModel, sheet: &SheetSolid, k: f64) -> Result<Self, SheetError> {
        if !(0.0..=1.0).contains(&k) {
            return Err(SheetError::KFactor(k));
        }
        let t = sheet.thickness;
        let mut pieces = Vec::new();
        let mut notes = Vec::new();
        let mut owner: HashMap<usize, usize> = HashMap::new();
        for (i, f) in sheet.flats.iter().enumerate() {
            let depth = neutral_depth(f.inner_skin, k, t);
            let d = scale(f.normal, -depth);
            let face = &model.faces[f.face];
            let mv = |l: &Vec<[f64; 3]>| l.iter().map(|p| add(p, d)).collect::<Vec<_>>();
            let outline = face.boundary.first().map(mv).unwrap_or_default();
            let holes = face.boundary.iter().skip(1).map(mv).collect();
            if f.conflicting_bends && (k - 0.5).abs() > 1e-12 {
                notes.push(format!(
                    "solid {}: flat {} lies between bends of opposite sense; its neutral plane is taken at {:.6e} below skin 0 and the 3D neutral surface steps by {:.6e} at one of its tangent lines",
                    sheet.solid,
                    face.id,
                    depth,
                    (1.0 - 2.0 * k).abs() * t
                ));
            }
            owner.insert(f.face, pieces.len());
            for p in &f.partners {
                owner.insert(*p, pieces.len());
            }
            pieces.push(NeutralPiece::Flat(i, NeutralPlane { outline, holes, normal: f.normal, origin: add(f.origin, d), depth }));
        }
        for (i, b) in sheet.bends.iter().enumerate() {
            owner.insert(b.inner_face, pieces.len());
            owner.insert(b.outer_face, pieces.len());
            pieces.push(NeutralPiece::Bend(
                i,
                NeutralCylinder {
                    origin: b.axis_origin,
                    axis: b.axis,
                    u: b.u,
                    radius: b.inner_radius + k * t / b.semi_angle.cos(),
                    semi_angle: b.semi_angle,
                    theta: b.theta,
                    // moved along the normal by K·T: along the rulings by −K·T·tan α
                    loops: b.loops.iter().map(|l| l.iter().map(|p| [p[0], p[1] - k * t * b.semi_angle.tan()]).collect()).collect(),
                },
            ));
        }
        // joins between pieces whose faces share an edge
        let size = model.bbox().map(|(lo, hi)| norm(sub(hi, lo))).unwrap_or(1.0);
        let eps = 1e-6 * size;
        let mut joins: Vec<NeutralJoin> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut faces: Vec<usize> = owner.keys().copied().collect();
        faces.sort_unstable();
        for &f in &faces {
            let pa = owner[&f];
            for &g in &model.faces[f].neighbours {
                let Some(&pb) = owner.get(&g) else { continue };
                if pa >= pb || !seen.insert((pa, pb)) {
                    continue;
                }
                let end = |piece: usize, own: usize, other: usize| -> Option<(f64, Option<(f64, f64)>)> {
                    let NeutralPiece::Bend(bi, cyl) = &pieces[piece] else { return None };
                    let b = &sheet.bends[*bi];
                    let on_other = |p: &[f64; 3]| match &model.faces[other].kind {
                        SurfaceKind::Plane { origin, normal } => dot(normal, sub(p, origin)).abs() < eps,
                        SurfaceKind::Cylinder { origin, axis, radius } => {
                            let a = unit(axis).unwrap_or(*axis);
                            (norm(radial(p, origin, &a)) - radius).abs() < eps
                        }
                        SurfaceKind::Cone { origin, axis, radius, semi_angle } => {
                            let a = unit(axis).unwrap_or(*axis);
                            let want = radius + dot(sub(p, origin), a) * semi_angle.tan();
                            ((norm(radial(p, origin, &a)) - want) * semi_angle.cos()).abs() < eps
                        }
                        _ => false,
                    };
                    let (u, v) = (b.u, b.v());
                    let shared: Vec<[f64; 3]> = model.faces[own].boundary.iter().flatten().filter(|p| on_other(p)).copied().collect();
                    if shared.is_empty() {
                        return None;
                    }
                    let th: Vec<f64> = shared
                        .iter()
                        .map(|p| {
                            let d = sub(p, b.axis_origin);
                            dot(d, v).atan2(dot(d, u))
                        })
                        .collect();
                    let m = th.iter().sum::<f64>() / th.len() as f64;
                    let theta = if (m - cyl.theta.0).abs() <= (m - cyl.theta.1).abs() { cyl.theta.0 } else { cyl.theta.1 };
                    // a cylinder's skins share the axial coordinate with the neutral one
                    let extent = (b.semi_angle == 0.0)
                        .then(|| {
                            shared
                                .iter()
                                .map(|p| dot(sub(p, b.axis_origin), b.axis))
                                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
                        })
                        .filter(|(lo, hi)| hi > lo);
                    Some((theta, extent))
                };
                let ea = end(pa, f, g);
                let eb = end(pb, g, f);
                let (ta, tb) = (ea.map(|e| e.0), eb.map(|e| e.0));
                let bend_a = matches!(pieces[pa], NeutralPiece::Bend(..));
                let bend_b = matches!(pieces[pb], NeutralPiece::Bend(..));
                if !bend_a && !bend_b {
                    // two flats: joined along their shared edge where they are one plane
                    match coplanar_edge(&model.faces[f], &model.faces[g], eps) {
                        Some(edge) => joins.push(NeutralJoin { a: pa, b: pb, theta: (None, None), extent: (None, None), edge: Some(edge) }),
                        None => notes.push(format!(
                            "solid {}: flats {} and {} meet at an angle with no bend between them; not joined",
                            sheet.solid, model.faces[f].id, model.faces[g].id
                        )),
                    }
                    continue;
                }
                if (bend_a && ta.is_none()) || (bend_b && tb.is_none()) {
                    notes.push(format!(
                        "solid {}: faces {} and {} share an edge that is not a tangent line; not joined",
                        sheet.solid, model.faces[f].id, model.faces[g].id
                    ));
                    continue;
                }
                joins.push(NeutralJoin { a: pa, b: pb, theta: (ta, tb), extent: (ea.and_then(|e| e.1), eb.and_then(|e| e.1)), edge: None });
            }
        }
        Ok(NeutralSurface { k_factor: k, thickness: t, pieces, joins, notes })
    }

    /// The shared tangent line of a join in the geometry of piece `p` (the bend's end
    /// ruling, or for a flat the other piece's ruling projected on the flat's plane).
    pub(crate) fn join_segment(&self, j: &NeutralJoin, on: usize) -> Option<[[f64; 3]; 2]> {
        let bend_side = match (&self.pieces[j.a], &self.pieces[j.b]) {
            (NeutralPiece::Bend(_, c), _) if on == j.a => (c, j.theta.0?, j.extent.0),
            (_, NeutralPiece::Bend(_, c)) if on == j.b => (c, j.theta.1?, j.extent.1),
            (NeutralPiece::Bend(_, c), _) => (c, j.theta.0?, j.extent.0),
            (_, NeutralPiece::Bend(_, c)) => (c, j.theta.1?, j.extent.1),
            (NeutralPiece::Flat(_, pl), _) | (_, NeutralPiece::Flat(_, pl)) if j.edge.is_some() => {
                // two flats: the shared skin edge, on the piece's neutral plane
                let pl = match &self.pieces[on] {
                    NeutralPiece::Flat(_, own) => own,
                    NeutralPiece::Bend(..) => pl,
                };
                return j.edge.map(|e| e.map(|p| axpy(p, -dot(pl.normal, sub(p, pl.origin)), pl.normal)));
            }
            _ => return None,
        };
        let (cyl, th, shared) = bend_side;
        let (mut x0, mut x1) = cyl.ruling_extent(th)?;
        // only the part of the tangent line the two faces share
        if let Some((s0, s1)) = shared {
            if s0.max(x0) < s1.min(x1) {
                (x0, x1) = (s0.max(x0), s1.min(x1));
            }
        }
        let seg = [cyl.point(th, x0), cyl.point(th, x1)];
        match &self.pieces[on] {
            NeutralPiece::Bend(..) => Some(seg),
            NeutralPiece::Flat(_, pl) => Some(seg.map(|p| axpy(p, -dot(pl.normal, sub(p, pl.origin)), pl.normal))),
        }
    }

    /// Translations of the pieces so that neighbours share their tangent lines
    /// (breadth first from the first piece; zero for `K = 0.5` or bends of one sense).
    pub(crate) fn layout_translations(&self) -> Vec<[f64; 3]> {
        let n = self.pieces.len();
        let mut tau: Vec<Option<[f64; 3]>> = vec![None; n];
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (k, j) in self.joins.iter().enumerate() {
            adj[j.a].push(k);
            adj[j.b].push(k);
        }
        for root in 0..n {
            if tau[root].is_some() {
                continue;
            }
            tau[root] = Some([0.0; 3]);
            let mut q = VecDeque::from([root]);
            while let Some(x) = q.pop_front() {
                let tx = tau[x].unwrap_or([0.0; 3]);
                for &k in &adj[x] {
                    let j = &self.joins[k];
                    let y = if j.a == x { j.b } else { j.a };
                    if tau[y].is_some() {
                        continue;
                    }
                    let (Some(sx), Some(sy)) = (self.join_segment(j, x), self.join_segment(j, y)) else { continue };
                    let mid = |s: &[[f64; 3]; 2]| scale(add(s[0], s[1]), 0.5);
                    tau[y] = Some(add(tx, sub(mid(&sx), mid(&sy))));
                    q.push_back(y);
                }
            }
        }
        tau.into_iter().map(|t| t.unwrap_or([0.0; 3])).collect()
    }
}
