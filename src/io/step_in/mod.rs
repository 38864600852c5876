//! STEP (ISO 10303-21) B-rep reader: exact surface types plus bounded samples of
//! every trimmed face.
//!
//! [`read_step`] returns a [`CadModel`]: for each face of each solid occurrence its
//! surface type with parameters ([`SurfaceKind`]), samples inside the trim with
//! exact unit normals ([`FaceSamples`]), the boundary loops in 3D and the faces it
//! shares an edge with. It reads AP203 / AP214 / AP242 B-rep files as written by
//! OpenCASCADE (FreeCAD), SolidWorks, Rhino and zoo.dev.
//!
//! # How it differs from `truck-stepio`
//! The file is parsed and walked here, not through `truck_stepio::r#in::Table`, because
//! truck-stepio 0.3 (on ruststep 0.4), on the files in `fixtures/step/`:
//! * drops an entity it cannot convert and still returns `Ok` (with a line on
//!   stderr): a face on an `OFFSET_SURFACE` (not in its surface table) disappears
//!   from its shell; edges built on an `AXIS2_PLACEMENT_3D($, …)` or a
//!   `TRIMMED_CURVE($, …)` with an unset name vanish (Rhino files), and so do the
//!   seam edges of OpenCASCADE sphere faces ("the point is not on surface");
//! * ignores assembly placements, so every part of an assembly lands at the origin;
//! * ignores the representation context's length unit;
//! * cannot tokenize an empty list, so a file with `PRODUCT('…','…',$,())`
//!   (zoo.dev/KittyCAD exports) is rejected as a whole;
//! * resolves references by recursion, so a reference cycle (two `SURFACE_CURVE`s
//!   naming each other) overflows the stack and aborts the process.
//!
//! Here every face referenced by a shell is either returned or reported: an entity
//! that cannot be converted is an [`Error::Input`] naming the face and the entity
//! (or, with [`StepReadOptions::skip_unreadable_faces`], a note in
//! [`CadModel::notes`]). Placements of `NEXT_ASSEMBLY_USAGE_OCCURRENCE` /
//! `CONTEXT_DEPENDENT_SHAPE_REPRESENTATION` / `ITEM_DEFINED_TRANSFORMATION` and of
//! `MAPPED_ITEM`s are applied, one [`CadFace`] per face per occurrence. The length
//! unit of the representation context becomes [`CadModel::unit`]; coordinates stay
//! in that unit (a unit without a [`LengthUnit`](crate::mesh::LengthUnit) variant, such as centimetres, is
//! converted to millimetres, with a note).
//!
//! # Sampling
//! Surfaces are evaluated directly from their STEP definition (no tessellator, so a
//! closed rational B-spline surface is as safe as a plane): a grid over the face's
//! trimmed parameter range, classified against the boundary loops mapped into the
//! parameter plane, with the grid cells inside the trim split into two triangles
//! (cells with three corners inside give one). Cells crossed by the trim are not
//! clipped, so the triangles cover slightly less than the face; the covered share is
//! reported in the notes.
//!
//! # Robustness
//! The parser is iterative and bounded by [`StepLimits`] (file size, entity count,
//! parenthesis nesting); recursive conversions (curves of curves, offset surfaces,
//! units, assemblies) detect reference cycles and stop at
//! [`StepLimits::max_reference_depth`]. Truncated files, garbage, dangling
//! references and cycles give an [`Error::Input`] that names the file, the entity
//! `#id` and the line. As a last resort the whole read runs under
//! [`std::panic::catch_unwind`], so a bug reached by a malformed file becomes an
//! error instead of a crash (the panic message is still printed by the default hook).
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;
use std::rc::Rc;

mod assembly;
mod build;
mod geom;
mod parse;
mod sample;
mod topo;
mod validation;

pub use crate::cad::{CadCurve, CadEdge, CadFace, CadModel, FaceSamples, SurfaceKind, ValidationProperty};

use assembly::Affine;
use geom::{scale, unit, Curve, Surface, V3};

/// Resource limits for reading a STEP file from an untrusted source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StepLimits {
    /// Largest file read, in bytes. Default 1 GiB.
    pub max_file_bytes: u64,
    /// Largest number of entity instances (also bounds the number of faces and of
    /// solid occurrences an assembly may expand to). Default 20 million.
    pub max_entities: usize,
    /// Deepest parenthesis nesting inside an entity instance. Default 32.
    pub max_nesting: usize,
    /// Longest chain of references followed by a recursive conversion (curve of a
    /// curve, offset of an offset, unit of a unit, assembly levels). Default 64.
    pub max_reference_depth: usize,
    /// Largest total number of samples over all faces of the model (each part
    /// occurrence counted). Default 100 million.
    pub max_samples: usize,
}

impl Default for StepLimits {
    fn default() -> Self {
        StepLimits { max_file_bytes: 1 << 30, max_entities: 20_000_000, max_nesting: 32, max_reference_depth: 64, max_samples: 100_000_000 }
    }
}

/// Options of [`read_step`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepReadOptions {
    /// Target number of samples per face (the grid is sized so that about this many
    /// grid points fall inside the trim). Default 2000. A plane takes at most
    /// 100 grid points (it is converted on its own edges, whose samples come on top).
    pub samples_per_face: usize,
    /// Resource limits.
    pub limits: StepLimits,
    /// When true, a face that cannot be read (unsupported surface or curve type,
    /// malformed trim) is left out and named in [`CadModel::notes`]; when false
    /// (the default) it is an error.
    pub skip_unreadable_faces: bool,
    /// The unit to convert the coordinates to as they are read (`--output-units`);
    /// `None` (the default): the file's own unit (centimetres and feet as millimetres).
    /// Ignored for a file that declares no length unit.
    pub unit: Option<crate::mesh::LengthUnit>,
}

impl Default for StepReadOptions {
    fn default() -> Self {
        StepReadOptions { samples_per_face: 2000, limits: StepLimits::default(), skip_unreadable_faces: false, unit: None }
    }
}

impl CadEdge {
    /// The edge cut at those of its sample points that are in `at` (bit for bit)
    /// and not its ends: consecutive pieces from start to end, each on the part of
    /// the curve between its cuts (a B-spline restricted by knot insertion, the same
    /// curve to rounding; a circle's arcs keep the circle), each with the samples
    /// between. The pieces' ids are the edge's with `/1`, `/2`, …; the edge itself
    /// when no sample is cut at (or a cut cannot be placed on the curve).
    pub fn split_at(&self, at: &std::collections::HashSet<[u64; 3]>) -> Vec<CadEdge> {
        let n = self.points.len();
        let cuts: Vec<usize> = (1..n.saturating_sub(1)).filter(|&k| at.contains(&self.points[k].map(f64::to_bits))).collect();
        if cuts.is_empty() {
            return vec![self.clone()];
        }
        let bounds: Vec<usize> = std::iter::once(0).chain(cuts.iter().copied()).chain(std::iter::once(n - 1)).collect();
        let curves: Vec<CadCurve> = match &self.curve {
            CadCurve::Circle { .. } => vec![self.curve.clone(); bounds.len() - 1],
            CadCurve::BSpline { degree, knots, poles, weights } => {
                let h: Vec<[f64; 4]> = poles
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        let w = weights.as_ref().map_or(1.0, |w| w[i]);
                        [p[0] * w, p[1] * w, p[2] * w, w]
                    })
                    .collect();
                let c = geom::BsCurve { p: *degree, knots: knots.clone(), poles: h, rational: weights.is_some() };
                let (d0, d1) = c.domain();
                let mut ts: Vec<f64> = vec![d0];
                ts.extend(cuts.iter().map(|&k| c.nearest_param(self.points[k])));
                ts.push(d1);
                if ts.windows(2).any(|w| !(w[1] > w[0])) {
                    return vec![self.clone()];
                }
                let mut out = Vec::with_capacity(ts.len() - 1);
                for w in ts.windows(2) {
                    let Some(r) = c.restricted(w[0], w[1]) else { return vec![self.clone()] };
                    out.push(CadCurve::BSpline {
                        degree: r.p,
                        knots: r.knots.clone(),
                        poles: r.poles.iter().map(|q| [q[0] / q[3], q[1] / q[3], q[2] / q[3]]).collect(),
                        weights: r.rational.then(|| r.poles.iter().map(|q| q[3]).collect()),
                    });
                }
                out
            }
        };
        bounds
            .windows(2)
            .zip(curves)
            .enumerate()
            .map(|(i, (w, curve))| CadEdge { id: format!("{}/{}", self.id, i + 1), solid: self.solid, points: self.points[w[0]..=w[1]].to_vec(), curve })
            .collect()
    }
}

/// Reads a STEP file.
///
/// # Errors
/// [`Error::Input`] naming the file and, where it applies, the entity (`#id`, type,
/// line): unreadable or oversized file, not a Part 21 file, truncated or malformed
/// syntax, dangling references, reference cycles, nesting beyond the limits,
/// unsupported or malformed geometry of a face (unless
/// [`StepReadOptions::skip_unreadable_faces`]), or a file without B-rep faces.
pub fn read_step(path: &Path, opts: &StepReadOptions) -> Result<CadModel> {
    let err = |reason: String| Error::Input { path: path.to_path_buf(), reason };
    let f = std::fs::File::open(path).map_err(|e| err(format!("cannot open: {e}")))?;
    let meta = f.metadata().map_err(|e| err(format!("cannot read metadata: {e}")))?;
    if !meta.is_file() {
        return Err(err("not a regular file".to_string()));
    }
    let max = opts.limits.max_file_bytes;
    if meta.len() > max {
        return Err(err(format!("file of {} bytes exceeds the limit of {max} bytes", meta.len())));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    f.take(max.saturating_add(1)).read_to_end(&mut bytes).map_err(|e| err(format!("read failed: {e}")))?;
    if bytes.len() as u64 > max {
        return Err(err(format!("file exceeds the limit of {max} bytes")));
    }
    read_step_bytes(&bytes, path, opts)
}

/// Reads STEP data already in memory; `path` is only used in messages.
///
/// # Errors
/// As [`read_step`].
pub fn read_step_bytes(bytes: &[u8], path: &Path, opts: &StepReadOptions) -> Result<CadModel> {
    let err = |reason: String| Error::Input { path: path.to_path_buf(), reason };
    if bytes.len() as u64 > opts.limits.max_file_bytes {
        return Err(err(format!("data of {} bytes exceeds the limit of {} bytes", bytes.len(), opts.limits.max_file_bytes)));
    }
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_inner(bytes, opts)));
    match run {
        Ok(Ok(m)) => Ok(m),
        Ok(Err(reason)) => Err(err(reason)),
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(err(format!("internal error while reading the STEP data ({msg}); the file is probably malformed")))
        }
    }
}

fn header_notes(file: &parse::StepFile, notes: &mut Vec<String>) {
    for r in &file.header {
        match r.name.as_str() {
            "FILE_NAME" => {
                let s = |i: usize| match r.params.get(i) {
                    Some(parse::Param::Str(s)) if !s.trim().is_empty() => Some(s.trim().to_string()),
                    _ => None,
                };
                let parts: Vec<String> =
                    [(5, "originating system"), (4, "preprocessor")].iter().filter_map(|&(i, what)| s(i).map(|v| format!("{what} '{v}'"))).collect();
                if !parts.is_empty() {
                    notes.push(format!("written by {}", parts.join(", ")));
                }
            }
            "FILE_SCHEMA" => {
                if let Some(parse::Param::List(l)) = r.params.first() {
                    let names: Vec<&str> = l.iter().filter_map(|p| if let parse::Param::Str(s) = p { Some(s.as_str()) } else { None }).collect();
                    if !names.is_empty() {
                        notes.push(format!("schema {}", names.join(", ")));
                    }
                }
            }
            _ => {}
        }
    }
}

fn kind_of(surface: &Surface, surface_type: &str, w: &Affine, normal_sign: f64) -> SurfaceKind {
    let s = w.scale_factor();
    let dir = |v: V3| unit(w.apply_vec(v)).unwrap_or(v);
    match surface {
        Surface::Plane { f } => SurfaceKind::Plane { origin: w.apply(f.o), normal: dir(scale(f.z, normal_sign)) },
        Surface::Cylinder { f, r } => SurfaceKind::Cylinder { origin: w.apply(f.o), axis: dir(f.z), radius: r * s },
        Surface::Cone { f, r, semi_angle, .. } => SurfaceKind::Cone { origin: w.apply(f.o), axis: dir(f.z), radius: r * s, semi_angle: *semi_angle },
        Surface::Sphere { f, r } => SurfaceKind::Sphere { center: w.apply(f.o), radius: r * s },
        Surface::Torus { f, big, small } => SurfaceKind::Torus { center: w.apply(f.o), axis: dir(f.z), major_radius: big * s, minor_radius: small * s },
        Surface::BSpline(b) => SurfaceKind::BSpline {
            degree_u: b.pu,
            degree_v: b.pv,
            rational: b.rational,
            ruled_direction: if b.pu == 1 {
                Some(0)
            } else if b.pv == 1 {
                Some(1)
            } else {
                None
            },
        },
        Surface::Extrusion { d, .. } => SurfaceKind::LinearExtrusion { direction: dir(*d) },
        Surface::Revolution { .. } => SurfaceKind::Other("SURFACE_OF_REVOLUTION".to_string()),
        Surface::Offset { base, dist } => {
            let d = *dist;
            match base.as_ref() {
                Surface::Plane { f } => SurfaceKind::Plane { origin: w.apply(geom::axpy(f.o, d, f.z)), normal: dir(scale(f.z, normal_sign)) },
                Surface::Cylinder { f, r } if r + d > 0.0 => SurfaceKind::Cylinder { origin: w.apply(f.o), axis: dir(f.z), radius: (r + d) * s },
                Surface::Sphere { f, r } if r + d > 0.0 => SurfaceKind::Sphere { center: w.apply(f.o), radius: (r + d) * s },
                Surface::Cone { f, r, semi_angle, .. } if r + d / semi_angle.cos() >= 0.0 => {
                    SurfaceKind::Cone { origin: w.apply(f.o), axis: dir(f.z), radius: (r + d / semi_angle.cos()) * s, semi_angle: *semi_angle }
                }
                Surface::Torus { f, big, small } if small + d > 0.0 => {
                    SurfaceKind::Torus { center: w.apply(f.o), axis: dir(f.z), major_radius: big * s, minor_radius: (small + d) * s }
                }
                Surface::Extrusion { d: e, .. } => SurfaceKind::LinearExtrusion { direction: dir(*e) },
                _ => SurfaceKind::Other(surface_type.to_string()),
            }
        }
    }
}

/// The face's surface as a ruled patch in model coordinates, when the file stores
/// it as one ([`crate::ruled_face`]): a polynomial B-spline surface of degree 1 with
/// two rows of poles in one direction, or a linear extrusion of a polynomial
/// B-spline curve over the samples' range of `v`. Clamped knot vectors only.
fn stored_ruled(surface: &Surface, w: &Affine, uv: &[[f64; 2]]) -> Option<crate::ruled_face::StoredRuled> {
    use crate::patch::RuledPatch;
    use crate::ruled_face::StoredRuled;
    let cart = |q: &[f64; 4]| w.apply([q[0] / q[3], q[1] / q[3], q[2] / q[3]]);
    // both rows on one clamped knot vector (a periodic curve's uniform knots clamped)
    let patch = |p: usize, knots: &[f64], a: Vec<[f64; 3]>, b: Vec<[f64; 3]>| -> Option<RuledPatch> {
        let (ka, pa) = crate::bspline::clamp_curve(p, knots, &a).ok()?;
        let (_, pb) = crate::bspline::clamp_curve(p, knots, &b).ok()?;
        Some(RuledPatch { degree: p, knots: ka, poles_a: pa, poles_b: pb })
    };
    match surface {
        Surface::BSpline(b) if !b.rational => {
            let [[u0, u1], [v0, v1]] = b.domain();
            // degree 1 in one direction (the rulings'): its knots [s0, s0, s1, …,
            // s_{n−1}, s_{n−1}] put pole row i at s_i; rows between the first and the
            // last must lie on the rulings at their knots' share (a ruled patch written
            // with its rulings extended, as SolidWorks writes cut walls). `t_param` is
            // the other direction, along the rows.
            let along = |t_param: usize| -> Option<StoredRuled> {
                let (n, knots, other_degree, other_knots, m) = if t_param == 1 { (b.nu, &b.ku, b.pv, &b.kv, b.nv) } else { (b.nv, &b.kv, b.pu, &b.ku, b.nu) };
                let row = |i: usize| -> Vec<[f64; 3]> { (0..m).map(|j| cart(&b.poles[if t_param == 1 { i * b.nv + j } else { j * b.nv + i }])).collect() };
                let (s0, s1) = (knots[1], knots[n]);
                let (first, last) = (row(0), row(n - 1));
                if !rows_on_rulings(&first, &last, (1..n - 1).map(|i| ((knots[i + 1] - s0) / (s1 - s0), row(i)))) {
                    return None;
                }
                Some(StoredRuled { patch: patch(other_degree, other_knots, first, last)?, t_param, s_range: [s0, s1], stored_as: "B-spline".into() })
            };
            if b.pu == 1 && b.nu >= 2 && b.pv >= 1 && u1 > u0 {
                return along(1);
            }
            if b.pv == 1 && b.nv >= 2 && b.pu >= 1 && v1 > v0 {
                return along(0);
            }
            None
        }
        Surface::Extrusion { curve, d } => {
            let Curve::BSpline(c) = curve.as_ref() else { return None };
            if c.rational {
                return None;
            }
            let (lo, hi) = uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| (lo.min(q[1]), hi.max(q[1])));
            if !(hi > lo) {
                return None;
            }
            let at = |v: f64| -> Vec<[f64; 3]> { c.poles.iter().map(|q| w.apply(geom::axpy([q[0] / q[3], q[1] / q[3], q[2] / q[3]], v, *d))).collect() };
            Some(StoredRuled { patch: patch(c.p, &c.knots, at(lo), at(hi))?, t_param: 0, s_range: [lo, hi], stored_as: "linear extrusion".into() })
        }
        _ => None,
    }
}

/// Whether each middle pole row lies on the rulings between the first and the last
/// row at its share `λ` (`P = (1 − λ) A + λ B` for every column, to 1e-12 of the
/// rows' size): the degree-1 patch through all rows is then the one through the outer
/// two.
fn rows_on_rulings(first: &[[f64; 3]], last: &[[f64; 3]], middle: impl Iterator<Item = (f64, Vec<[f64; 3]>)>) -> bool {
    let size = first.iter().chain(last).flat_map(|p| p.iter()).fold(0.0f64, |m, c| m.max(c.abs())).max(f64::MIN_POSITIVE);
    for (lambda, row) in middle {
        if !(lambda > 0.0 && lambda < 1.0) {
            return false;
        }
        for ((a, b), p) in first.iter().zip(last).zip(&row) {
            if (0..3).any(|k| ((1.0 - lambda) * a[k] + lambda * b[k] - p[k]).abs() > 1e-12 * size) {
                return false;
            }
        }
    }
    true
}

fn kind_label(k: &SurfaceKind) -> &'static str {
    match k {
        SurfaceKind::Plane { .. } => "plane",
        SurfaceKind::Cylinder { .. } => "cylinder",
        SurfaceKind::Cone { .. } => "cone",
        SurfaceKind::BSpline { .. } => "B-spline",
        SurfaceKind::LinearExtrusion { .. } => "linear extrusion",
        SurfaceKind::Sphere { .. } => "sphere",
        SurfaceKind::Torus { .. } => "torus",
        SurfaceKind::Other(_) => "other",
    }
}

fn read_inner(bytes: &[u8], opts: &StepReadOptions) -> std::result::Result<CadModel, String> {
    let file = parse::parse(bytes, opts.limits)?;
    let rd = build::Reader::new(&file, opts.limits);
    let mut notes = Vec::new();
    header_notes(&file, &mut notes);
    let st = assembly::structure(&rd, opts.unit)?;
    notes.extend(st.notes.iter().cloned());
    if st.instances.is_empty() {
        return Err("no B-rep solid or shell found (the file may hold only wireframe, tessellated or product data)".to_string());
    }
    let target = opts.samples_per_face.max(4);
    let topo = topo::Topo::new(&rd);
    // faces of each solid entity, read once and placed per occurrence
    let mut local: HashMap<(u64, u64), Rc<Vec<topo::LocalFace>>> = HashMap::new();
    let mut faces: Vec<CadFace> = Vec::new();
    let mut edges: Vec<CadEdge> = Vec::new();
    let mut referenced = 0usize;
    let mut skipped = 0usize;
    let (mut sampled_area, mut estimated_area) = (0.0, 0.0);
    let mut poor: Vec<(String, f64)> = Vec::new();
    let mut kinds: std::collections::BTreeMap<&'static str, usize> = std::collections::BTreeMap::new();
    let multi = st.instances.len() > 1;
    let mut total_samples = 0usize;
    for (si, inst) in st.instances.iter().enumerate() {
        rd.angle_factor.set(inst.angle_factor);
        let key = (inst.solid, inst.angle_factor.to_bits());
        let lf = match local.get(&key) {
            Some(v) => Rc::clone(v),
            None => {
                let face_refs = topo.solid_faces(inst.solid)?;
                let mut v = Vec::with_capacity(face_refs.len());
                for (f, ori) in face_refs {
                    referenced += 1;
                    match topo.face(f, ori, inst.solid, target) {
                        Ok(face) => v.push(face),
                        Err(e) if opts.skip_unreadable_faces => {
                            skipped += 1;
                            notes.push(format!("skipped: {e}"));
                        }
                        Err(e) => return Err(e),
                    }
                }
                let rc = Rc::new(v);
                local.insert(key, Rc::clone(&rc));
                rc
            }
        };
        if multi && si < 100 {
            notes.push(format!("solid {si}: {}", inst.path));
        } else if multi && si == 100 {
            notes.push(format!("… and {} more solid occurrences", st.instances.len() - 100));
        }
        let in_occurrence: usize = lf.iter().map(|f| f.samples.points.len()).sum();
        total_samples = total_samples.saturating_add(in_occurrence);
        if total_samples > opts.limits.max_samples {
            return Err(format!(
                "the model needs more than the limit of {} samples (at solid occurrence {si}, {}); lower samples_per_face",
                opts.limits.max_samples,
                rd.describe(inst.solid)
            ));
        }
        let w = inst.world;
        let flip = w.det() < 0.0;
        let base = faces.len();
        // the exact curves of the occurrence's edges (an affine map moves a B-spline's
        // Cartesian poles and keeps its weights)
        let mut edge_seen = std::collections::HashSet::new();
        for f in lf.iter() {
            for &e in &f.edges {
                if !edge_seen.insert(e) {
                    continue;
                }
                if let Some((pts, c)) = topo.exact_edge(e) {
                    let curve = match &*c {
                        topo::ExactCurve::BSpline(c) => CadCurve::BSpline {
                            degree: c.p,
                            knots: c.knots.clone(),
                            poles: c.poles.iter().map(|h| w.apply([h[0] / h[3], h[1] / h[3], h[2] / h[3]])).collect(),
                            weights: c.rational.then(|| c.poles.iter().map(|h| h[3]).collect()),
                        },
                        // a mirroring placement turns the arc the other way about the
                        // mirrored axis
                        topo::ExactCurve::Circle { centre, axis, radius } => {
                            let Some(a) = unit(w.apply_vec(*axis)) else { continue };
                            CadCurve::Circle { centre: w.apply(*centre), axis: if flip { a.map(|x| -x) } else { a }, radius: radius * w.scale_factor() }
                        }
                    };
                    edges.push(CadEdge { id: format!("#{e}"), solid: si, points: pts.iter().map(|&p| w.apply(p)).collect(), curve });
                }
            }
        }
        let mut by_edge: HashMap<u64, Vec<usize>> = HashMap::new();
        for (k, f) in lf.iter().enumerate() {
            for &e in &f.edges {
                by_edge.entry(e).or_default().push(base + k);
            }
        }
        for (k, f) in lf.iter().enumerate() {
            let mut nb: Vec<usize> = f.edges.iter().flat_map(|e| by_edge.get(e).into_iter().flatten().copied()).filter(|&j| j != base + k).collect();
            nb.sort_unstable();
            nb.dedup();
            let s = &f.samples;
            let points: Vec<[f64; 3]> = s.points.iter().map(|&p| w.apply(p)).collect();
            let normals: Vec<[f64; 3]> = s.normals.iter().map(|&n| unit(w.apply_vec(n)).unwrap_or(n)).collect();
            let triangles: Vec<[u32; 3]> = if flip { s.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect() } else { s.triangles.clone() };
            let boundary: Vec<Vec<[f64; 3]>> = f
                .boundary
                .iter()
                .map(|l| {
                    let mut out: Vec<[f64; 3]> = l.iter().map(|&p| w.apply(p)).collect();
                    if flip {
                        out.reverse();
                    }
                    out
                })
                .collect();
            let kind = kind_of(&f.surface, &f.surface_type, &w, f.normal_sign);
            let ruled = stored_ruled(&f.surface, &w, &s.uv).map(Box::new);
            *kinds.entry(kind_label(&kind)).or_insert(0) += 1;
            let area_scale = w.scale_factor().powi(2);
            sampled_area += s.sampled_area * area_scale;
            estimated_area += s.estimated_area * area_scale;
            if s.estimated_area > 0.0 {
                let c = s.sampled_area / s.estimated_area;
                if c < 0.9 {
                    poor.push((format!("#{} (solid {si})", f.id), c));
                }
            } else {
                poor.push((format!("#{} (solid {si})", f.id), 0.0));
            }
            faces.push(CadFace {
                id: format!("#{}", f.id),
                solid: si,
                kind,
                samples: FaceSamples { points, normals, uv: s.uv.clone(), triangles },
                boundary,
                neighbours: nb,
                ruled,
            });
        }
    }
    let kind_list: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    notes.push(format!(
        "{} faces in {} solid occurrence(s) ({}); {} face references read from the shells{}",
        faces.len(),
        st.instances.len(),
        kind_list.join(", "),
        referenced,
        if skipped > 0 { format!(", {skipped} skipped") } else { String::new() }
    ));
    if estimated_area > 0.0 {
        notes.push(format!(
            "sampling: the triangles cover {:.2} % of the estimated trimmed area ({} faces below 90 %{})",
            100.0 * sampled_area / estimated_area,
            poor.len(),
            if poor.is_empty() {
                String::new()
            } else {
                let shown: Vec<String> = poor.iter().take(10).map(|(id, c)| format!("{id} {:.0} %", 100.0 * c)).collect();
                format!(": {}{}", shown.join(", "), if poor.len() > 10 { ", …" } else { "" })
            }
        ));
    }
    if faces.is_empty() {
        return Err("no face could be read".to_string());
    }
    let validation = validation::read(&rd, &st, &mut notes);
    Ok(CadModel { unit: st.unit, faces, notes, validation, edges })
}
