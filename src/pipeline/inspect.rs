//! `torse inspect` and `torse convert`: what a file holds and how developable each
//! part is; tessellation conversion between formats.
use super::import::{read_any, Input};
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::io::limits::ImportLimits;
use crate::io::step_in::StepReadOptions;
use std::path::Path;

/// One face of a CAD part: its surface type and parameters (model units; angles in
/// degrees) and whether a developable surface can represent it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FaceInfo {
    /// entity id of the face in the file, e.g. `"#187"`
    pub id: String,
    /// `"plane"`, `"cylinder"`, `"cone"`, `"sphere"`, `"torus"`, `"bspline"`,
    /// `"extrusion"` (a surface of linear extrusion) or `"other"`
    #[serde(rename = "type")]
    pub kind: String,
    /// area of the face's sampled triangles (inscribed in the face, so slightly
    /// below the exact area of a curved face), model units²
    pub area: f64,
    /// triangles sampled on the face
    pub triangles: usize,
    /// radius of a cylinder or sphere; of a cone, the radius at `origin`
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// a torus's distance from its axis to the tube centre
    #[serde(skip_serializing_if = "Option::is_none")]
    pub major_radius: Option<f64>,
    /// a torus's tube radius
    #[serde(skip_serializing_if = "Option::is_none")]
    pub minor_radius: Option<f64>,
    /// a cone's half opening angle, degrees
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_angle_deg: Option<f64>,
    /// unit axis of a cylinder, cone or torus; extrusion direction of an extrusion
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// a point of a plane, or of the axis of a cylinder or cone
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 3]>,
    /// centre of a sphere or torus
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 3]>,
    /// unit normal of a plane, oriented as the face
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// degrees `[u, v]` of a B-spline surface
    #[serde(skip_serializing_if = "Option::is_none")]
    pub degrees: Option<[usize; 2]>,
    /// whether a B-spline surface is rational
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rational: Option<bool>,
    /// the STEP entity type of an `"other"` surface
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_type: Option<String>,
    /// true when a developable surface represents the face: planes, cylinders,
    /// cones and extrusions by their type, B-spline and other surfaces when their
    /// samples show no angle defect
    pub developable: bool,
    /// why the face is not developable, or how a B-spline or other face was judged
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One part of an inspected file: a mesh object or primitive, or a CAD solid
/// occurrence with its faces.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PartInfo {
    /// part name: the mesh object's or primitive's, or `"solid N"` for the N-th
    /// solid occurrence of a STEP file (0-based, as [`crate::io::step_in::CadFace::solid`])
    pub name: String,
    /// the faces of a CAD solid, in file order (empty for a mesh part)
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub faces: Vec<FaceInfo>,
    /// number of faces by [`FaceInfo::kind`] (empty for a mesh part)
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub counts_by_type: std::collections::BTreeMap<String, usize>,
    /// triangles
    pub triangles: usize,
    /// vertices used
    pub vertices: usize,
    /// area (model units²)
    pub area: f64,
    /// closed loops of boundary edges of a mesh part (after welding coincident
    /// vertices; a closed surface has none); not given for CAD solids
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_loops: Option<usize>,
    /// Σ |2π − Σθ| over interior vertices (radians): zero for a developable part
    /// (for a CAD solid, the sum over its faces, each on its own)
    pub integrated_abs_defect: f64,
    /// largest |angle defect| at an interior vertex (radians)
    pub max_abs_defect: f64,
    /// the discrete integral of |K| relative to a unit sphere's 4π, in words
    pub developability: String,
    /// true when a developable surface represents the whole part: for a CAD solid,
    /// every face (see [`FaceInfo::developable`]); for a mesh, no angle defect
    pub developable: bool,
    /// the verdict in words ("every face is a plane or cylinder", "faces #12, #40
    /// are spheres (curved in two directions)", "zero angle defect …")
    pub reason: String,
}

/// What `torse inspect` prints.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Inspection {
    /// the file
    pub path: std::path::PathBuf,
    /// model units
    pub units: String,
    /// bounding box
    pub bbox: Option<([f64; 3], [f64; 3])>,
    /// parts: CAD solids, or mesh objects / primitives
    pub parts: Vec<PartInfo>,
    /// total area of all parts (model units²)
    pub area: f64,
    /// true when every part is developable
    pub developable: bool,
    /// reader notes
    pub notes: Vec<String>,
    /// the STEP file's geometric validation properties (surface area, volume,
    /// centroid as the writing system computed them)
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub validation: Vec<crate::io::step_in::ValidationProperty>,
}

/// Angle defects `2π − Σθ` per vertex and a flag for boundary vertices (after
/// merging coincident positions, so split seams do not read as boundaries).
pub fn angle_defects(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> (Vec<f64>, Vec<bool>) {
    use std::collections::HashMap;
    // weld exactly coincident positions
    let mut id: HashMap<[u64; 3], u32> = HashMap::new();
    let canon: Vec<u32> = positions
        .iter()
        .map(|p| {
            let key = p.map(|v| (v + 0.0).to_bits());
            let next = id.len() as u32;
            *id.entry(key).or_insert(next)
        })
        .collect();
    let n = id.len();
    let mut angle = vec![0.0; n];
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in triangles {
        let c = t.map(|v| canon[v as usize]);
        for k in 0..3 {
            let (a, b, cc) = (t[k] as usize, t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize);
            let u = sub3(positions[b], positions[a]);
            let v = sub3(positions[cc], positions[a]);
            let nu = norm3(u) * norm3(v);
            if nu > 0.0 {
                angle[c[k] as usize] += (dot3(u, v) / nu).clamp(-1.0, 1.0).acos();
            }
            let e = (c[k].min(c[(k + 1) % 3]), c[k].max(c[(k + 1) % 3]));
            *edges.entry(e).or_insert(0) += 1;
        }
    }
    let mut boundary = vec![false; n];
    for ((a, b), k) in edges {
        if k != 2 {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    let defect: Vec<f64> = angle.iter().map(|a| 2.0 * std::f64::consts::PI - a).collect();
    let per_vertex = canon.iter().map(|&c| defect[c as usize]).collect();
    let per_vertex_b = canon.iter().map(|&c| boundary[c as usize]).collect();
    (per_vertex, per_vertex_b)
}

/// Samples per STEP face `torse inspect` takes: enough for the angle defect to tell
/// a curved face from a developable one, few enough that a 1,000-face part answers in
/// a second (`torse fit` takes [`StepReadOptions::samples_per_face`], 2000).
pub const INSPECT_SAMPLES_PER_FACE: usize = 200;

/// Inspects a file: parts, sizes, and discrete Gaussian curvature per part.
///
/// # Errors
/// The readers' errors, naming the file.
pub fn inspect(path: &Path) -> Result<Inspection> {
    let step = StepReadOptions { samples_per_face: INSPECT_SAMPLES_PER_FACE, ..StepReadOptions::default() };
    inspect_with(path, &ImportLimits::default(), &step)
}

/// As [`inspect`], with the readers' limits and STEP options given.
///
/// # Errors
/// The readers' errors, naming the file.
pub fn inspect_with(path: &Path, limits: &ImportLimits, step: &StepReadOptions) -> Result<Inspection> {
    let input = read_any(path, limits, step)?;
    Ok(inspect_input(&input))
}

/// Number of closed loops of boundary edges (edges of one triangle, after welding
/// exactly coincident positions): 0 for a closed surface, 1 for a disc, 2 for a tube.
pub fn boundary_loops(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> usize {
    use std::collections::HashMap;
    let mut id: HashMap<[u64; 3], u32> = HashMap::new();
    let canon: Vec<u32> = positions
        .iter()
        .map(|p| {
            let next = id.len() as u32;
            *id.entry(p.map(|v| (v + 0.0).to_bits())).or_insert(next)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in triangles {
        let Some(c) = t.iter().map(|&v| canon.get(v as usize).copied()).collect::<Option<Vec<u32>>>() else { continue };
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            if a != b {
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
    }
    // loops = connected components of the boundary edges (union-find)
    let mut parent: Vec<u32> = (0..id.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut on_boundary = vec![false; id.len()];
    for (&(a, b), &k) in &edges {
        if k == 1 {
            on_boundary[a as usize] = true;
            on_boundary[b as usize] = true;
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra as usize] = rb;
            }
        }
    }
    (0..id.len() as u32).filter(|&v| on_boundary[v as usize] && find(&mut parent, v) == v).count()
}

/// Below this fraction of a unit sphere's 4π, the integrated |angle defect| of a
/// part reads as zero (sampling and rounding leave ~1e-12 on exact developables).
const DEFECT_ZERO: f64 = 1e-4;

/// What the mesh measures of one part's triangles.
struct Measured {
    triangles: usize,
    vertices: usize,
    area: f64,
    integrated: f64,
    max_defect: f64,
    loops: usize,
}

/// As [`inspect`] on an already read input.
pub fn inspect_input(input: &Input) -> Inspection {
    let m = &input.mesh;
    let nparts = m.part_of_triangle.iter().copied().max().map_or(1, |x| x as usize + 1).max(m.part_names.len());
    // the triangles of each part, in one pass (a part's triangles in file order)
    let mut by_part: Vec<Vec<[u32; 3]>> = vec![Vec::new(); nparts];
    for (i, t) in m.triangles.iter().enumerate() {
        let p = m.part_of_triangle.get(i).map_or(0, |&q| q as usize);
        if let Some(v) = by_part.get_mut(p) {
            v.push(*t);
        }
    }
    // each part on its own vertices only (the work is linear in the file): parts
    // side by side
    let measure = |tris: &Vec<[u32; 3]>| -> Option<Measured> {
        if tris.is_empty() {
            return None;
        }
        let mut used: Vec<u32> = tris.iter().flatten().copied().filter(|&v| (v as usize) < m.positions.len()).collect();
        used.sort_unstable();
        used.dedup();
        let local_of = |v: u32| used.binary_search(&v).unwrap_or(0) as u32;
        let pos: Vec<[f64; 3]> = used.iter().map(|&v| m.positions[v as usize]).collect();
        if pos.is_empty() {
            return None;
        }
        let local: Vec<[u32; 3]> = tris.iter().map(|t| t.map(local_of)).collect();
        let (def, bnd) = angle_defects(&pos, &local);
        let mut seen = std::collections::HashSet::new();
        let (mut integ, mut maxd) = (0.0f64, 0.0f64);
        for (v, p) in pos.iter().enumerate() {
            let key = p.map(|x| (x + 0.0).to_bits());
            if !seen.insert(key) || bnd[v] {
                continue;
            }
            integ += def[v].abs();
            maxd = maxd.max(def[v].abs());
        }
        let area: f64 = local
            .iter()
            .map(|t| {
                let q = t.map(|i| pos[i as usize]);
                0.5 * norm3(cross3(sub3(q[1], q[0]), sub3(q[2], q[0])))
            })
            .sum();
        let loops = if input.cad.is_some() { 0 } else { boundary_loops(&pos, &local) };
        Some(Measured { triangles: tris.len(), vertices: used.len(), area, integrated: integ, max_defect: maxd, loops })
    };
    let measured: Vec<Option<Measured>> = {
        use rayon::prelude::*;
        by_part.par_iter().map(measure).collect()
    };
    let parts = match &input.cad {
        Some(cad) => cad_parts(cad, &measured),
        None => mesh_parts(&m.part_names, &measured),
    };
    let validation = input.cad.as_ref().map(|c| c.validation.clone()).unwrap_or_default();
    Inspection {
        path: input.path.clone(),
        units: input.unit.short_name().into(),
        bbox: m.bbox(),
        area: parts.iter().map(|p| p.area).sum(),
        developable: parts.iter().all(|p| p.developable),
        parts,
        notes: input.notes.clone(),
        validation,
    }
}

/// The integrated |angle defect| in words (the field [`PartInfo::developability`]).
fn developability_words(ratio: f64) -> String {
    if ratio < DEFECT_ZERO {
        "developable (zero angle defect)".to_string()
    } else {
        format!("curved: ∫|K| = {:.4} of a sphere's", ratio)
    }
}

fn mesh_parts(names: &[String], measured: &[Option<Measured>]) -> Vec<PartInfo> {
    let mut parts = Vec::new();
    for (p, r) in measured.iter().enumerate() {
        let Some(r) = r else { continue };
        let ratio = r.integrated / (4.0 * std::f64::consts::PI);
        let developable = ratio < DEFECT_ZERO;
        let reason = if developable {
            "zero angle defect at every interior vertex".to_string()
        } else {
            format!(
                "the angle defect at interior vertices adds up to {} of a sphere's (largest {}°): it cannot be flattened without stretching",
                round_sig(ratio, 4),
                round_sig(r.max_defect.to_degrees(), 4)
            )
        };
        parts.push(PartInfo {
            name: names.get(p).cloned().unwrap_or_else(|| format!("part {p}")),
            faces: Vec::new(),
            counts_by_type: Default::default(),
            triangles: r.triangles,
            vertices: r.vertices,
            area: r.area,
            boundary_loops: Some(r.loops),
            integrated_abs_defect: r.integrated,
            max_abs_defect: r.max_defect,
            developability: developability_words(ratio),
            developable,
            reason,
        });
    }
    parts
}

/// The order types are listed in, and their names in the singular and plural.
const TYPE_WORDS: [(&str, &str, &str); 8] = [
    ("plane", "plane", "planes"),
    ("cylinder", "cylinder", "cylinders"),
    ("cone", "cone", "cones"),
    ("extrusion", "linear extrusion", "linear extrusions"),
    ("bspline", "B-spline surface", "B-spline surfaces"),
    ("sphere", "sphere", "spheres"),
    ("torus", "torus", "tori"),
    ("other", "other surface", "other surfaces"),
];

fn type_words(kind: &str, n: usize) -> &'static str {
    let w = TYPE_WORDS.iter().find(|w| w.0 == kind).unwrap_or(&TYPE_WORDS[7]);
    if n == 1 {
        w.1
    } else {
        w.2
    }
}

/// One CAD face's description from its surface type and its samples' defect.
fn face_info(face: &crate::io::step_in::CadFace, r: Option<&Measured>) -> FaceInfo {
    use crate::io::step_in::SurfaceKind as K;
    let mut f = FaceInfo {
        id: face.id.clone(),
        kind: String::new(),
        area: r.map_or(0.0, |r| r.area),
        triangles: r.map_or(0, |r| r.triangles),
        radius: None,
        major_radius: None,
        minor_radius: None,
        half_angle_deg: None,
        axis: None,
        origin: None,
        center: None,
        normal: None,
        degrees: None,
        rational: None,
        step_type: None,
        developable: true,
        reason: None,
    };
    // by the angle defect of the samples, for surfaces whose type does not decide
    let measured = |f: &mut FaceInfo, what: &str| {
        let ratio = r.map_or(0.0, |r| r.integrated / (4.0 * std::f64::consts::PI));
        f.developable = ratio < DEFECT_ZERO;
        f.reason = Some(if f.developable {
            format!("{what} with zero angle defect at its samples")
        } else {
            format!("{what} curved in two directions (angle defect {} of a sphere's)", round_sig(ratio, 4))
        });
    };
    match &face.kind {
        K::Plane { origin, normal } => {
            f.kind = "plane".into();
            f.origin = Some(*origin);
            f.normal = Some(*normal);
        }
        K::Cylinder { origin, axis, radius } => {
            f.kind = "cylinder".into();
            f.origin = Some(*origin);
            f.axis = Some(*axis);
            f.radius = Some(*radius);
        }
        K::Cone { origin, axis, radius, semi_angle } => {
            f.kind = "cone".into();
            f.origin = Some(*origin);
            f.axis = Some(*axis);
            f.radius = Some(*radius);
            f.half_angle_deg = Some(semi_angle.to_degrees());
        }
        K::LinearExtrusion { direction } => {
            f.kind = "extrusion".into();
            f.axis = Some(*direction);
        }
        K::Sphere { center, radius } => {
            f.kind = "sphere".into();
            f.center = Some(*center);
            f.radius = Some(*radius);
            f.developable = false;
            f.reason = Some("a sphere is curved in two directions".into());
        }
        K::Torus { center, axis, major_radius, minor_radius } => {
            f.kind = "torus".into();
            f.center = Some(*center);
            f.axis = Some(*axis);
            f.major_radius = Some(*major_radius);
            f.minor_radius = Some(*minor_radius);
            f.developable = false;
            f.reason = Some("a torus is curved in two directions".into());
        }
        K::BSpline { degree_u, degree_v, rational, .. } => {
            f.kind = "bspline".into();
            f.degrees = Some([*degree_u, *degree_v]);
            f.rational = Some(*rational);
            measured(&mut f, "a B-spline surface");
        }
        K::Other(t) => {
            f.kind = "other".into();
            f.step_type = Some(t.clone());
            measured(&mut f, &format!("a {t}"));
        }
    }
    f
}

fn cad_parts(cad: &crate::io::step_in::CadModel, measured: &[Option<Measured>]) -> Vec<PartInfo> {
    // solids in order of their first face
    let mut solids: Vec<usize> = Vec::new();
    for f in &cad.faces {
        if !solids.contains(&f.solid) {
            solids.push(f.solid);
        }
    }
    let mut parts = Vec::new();
    for s in solids {
        let mut faces = Vec::new();
        let (mut tris, mut verts, mut integ, mut maxd) = (0, 0, 0.0, 0.0f64);
        for (i, face) in cad.faces.iter().enumerate().filter(|(_, f)| f.solid == s) {
            let r = measured.get(i).and_then(Option::as_ref);
            if let Some(r) = r {
                tris += r.triangles;
                verts += r.vertices;
                integ += r.integrated;
                maxd = maxd.max(r.max_defect);
            }
            faces.push(face_info(face, r));
        }
        let mut counts = std::collections::BTreeMap::new();
        for f in &faces {
            *counts.entry(f.kind.clone()).or_insert(0usize) += 1;
        }
        let developable = faces.iter().all(|f| f.developable);
        let reason = cad_verdict(&faces, &counts);
        parts.push(PartInfo {
            name: format!("solid {s}"),
            area: faces.iter().map(|f| f.area).sum(),
            counts_by_type: counts,
            faces,
            triangles: tris,
            vertices: verts,
            boundary_loops: None,
            integrated_abs_defect: integ,
            max_abs_defect: maxd,
            developability: developability_words(integ / (4.0 * std::f64::consts::PI)),
            developable,
            reason,
        });
    }
    parts
}

/// "every face is a plane or cylinder" / "faces #12, #40 are spheres (curved in two
/// directions)".
fn cad_verdict(faces: &[FaceInfo], counts: &std::collections::BTreeMap<String, usize>) -> String {
    let types: Vec<&str> = TYPE_WORDS.iter().map(|w| w.0).filter(|k| counts.contains_key(*k)).collect();
    if faces.iter().all(|f| f.developable) {
        let names: Vec<&str> = types.iter().map(|k| type_words(k, 1)).collect();
        let list = match names.as_slice() {
            [] => return "no faces".into(),
            [one] => one.to_string(),
            [init @ .., last] => format!("{} or {last}", init.join(", ")),
        };
        let judged: Vec<&str> = types.iter().filter(|k| **k == "bspline" || **k == "other").map(|k| type_words(k, 2)).collect();
        let by_defect = if judged.is_empty() { String::new() } else { format!(" (the {} by their zero angle defect)", judged.join(" and ")) };
        return format!("every face is a {list}{by_defect}");
    }
    let mut why = Vec::new();
    for k in &types {
        let bad: Vec<&FaceInfo> = faces.iter().filter(|f| f.kind == *k && !f.developable).collect();
        if bad.is_empty() {
            continue;
        }
        let shown: Vec<&str> = bad.iter().take(8).map(|f| f.id.as_str()).collect();
        let ids = format!("{}{}", shown.join(", "), if bad.len() > 8 { format!(" and {} more", bad.len() - 8) } else { String::new() });
        let what = match (*k, bad.len()) {
            ("sphere" | "torus", 1) => format!("face {ids} is a {} (curved in two directions)", type_words(k, 1)),
            ("sphere" | "torus", _) => format!("faces {ids} are {} (curved in two directions)", type_words(k, 2)),
            // an "other" surface by its STEP type
            ("other", 1) => format!("face {ids}, a {}, is curved in two directions (angle defect)", bad[0].step_type.as_deref().unwrap_or("surface")),
            (_, 1) => format!("face {ids}, a {}, is curved in two directions (angle defect)", type_words(k, 1)),
            (_, _) => format!("faces {ids}, {}, are curved in two directions (angle defect)", type_words(k, 2)),
        };
        why.push(what);
    }
    why.join("; ")
}

/// `x` to `digits` significant digits, without trailing zeros or a negative zero;
/// an exponent only below 1e-4 or from 1e6 up (`34.99999999999999` → `"35"`).
pub fn round_sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let digits = digits.max(1);
    if x == 0.0 {
        return "0".into();
    }
    // the exponent after rounding (9.9999999 → 10 has one more digit before the point)
    let rounded: f64 = format!("{:.*e}", digits - 1, x).parse().unwrap_or(x);
    let e = rounded.abs().log10().floor() as i32;
    if !(-4..6).contains(&e) {
        let s = format!("{:.*e}", digits - 1, x);
        let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
        let mant = if mant.contains('.') { mant.trim_end_matches('0').trim_end_matches('.') } else { mant };
        return format!("{mant}e{exp}");
    }
    let decimals = (digits as i32 - 1 - e).max(0) as usize;
    let s = format!("{:.*}", decimals, rounded);
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A point or direction as `(x, y, z)`, each to 6 significant digits, components
/// below 1e-9 of the largest shown as 0 (`-6.1e-17` of a unit normal is 0).
pub fn round_vec(v: &[f64; 3]) -> String {
    let big = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let c: Vec<String> = v.iter().map(|&x| if x.abs() <= 1e-9 * big { "0".into() } else { round_sig(x, 6) }).collect();
    format!("({}, {}, {})", c[0], c[1], c[2])
}

/// `lo–hi` to 6 significant digits, or one figure when they agree to it.
fn range_words(values: impl Iterator<Item = f64>) -> Option<String> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        return None;
    }
    let (a, b) = (round_sig(lo, 6), round_sig(hi, 6));
    Some(if a == b { a } else { format!("{a}–{b}") })
}

impl Inspection {
    /// The text `torse inspect` prints: a summary per part (faces by type with their
    /// radii, area, and whether it is developable and why), the reader's notes and
    /// the validation properties; with `verbose`, every face (or mesh part's
    /// figures) under its part. Numbers to 6 significant digits, with units.
    pub fn to_text(&self, verbose: bool) -> String {
        use std::fmt::Write as _;
        let (len, area_u) = match self.units.as_str() {
            "unitless" => (String::new(), String::new()),
            u => (format!(" {u}"), format!(" {u}²")),
        };
        let mut t = String::new();
        let nfaces: usize = self.parts.iter().map(|p| p.faces.len()).sum();
        let what = if nfaces > 0 {
            format!("{} solid{}, {nfaces} face{}", self.parts.len(), plural(self.parts.len()), plural(nfaces))
        } else {
            format!("{} part{}", self.parts.len(), plural(self.parts.len()))
        };
        let _ = writeln!(t, "{} ({}): {what}, area {}{area_u}", self.path.display(), self.units, round_sig(self.area, 6));
        for p in &self.parts {
            if p.faces.is_empty() {
                let loops = p.boundary_loops.map_or(String::new(), |n| format!(", {n} boundary loop{}", plural(n)));
                let _ = writeln!(t, "  {}: {} triangle{}, area {}{area_u}{loops}", p.name, p.triangles, plural(p.triangles), round_sig(p.area, 6));
            } else {
                let mut by_type = Vec::new();
                for (k, ..) in TYPE_WORDS {
                    let Some(&n) = p.counts_by_type.get(k) else { continue };
                    let of = p.faces.iter().filter(|f| f.kind == k);
                    let extra = match k {
                        "cylinder" | "sphere" => range_words(of.filter_map(|f| f.radius)).map(|r| format!(" (r {r}{len})")),
                        "cone" => range_words(of.filter_map(|f| f.half_angle_deg)).map(|a| format!(" (half-angle {a}°)")),
                        "torus" => {
                            let big = range_words(of.clone().filter_map(|f| f.major_radius));
                            let small = range_words(of.filter_map(|f| f.minor_radius));
                            big.zip(small).map(|(b, s)| format!(" (R {b}{len}, r {s}{len})"))
                        }
                        "other" => {
                            let mut t: Vec<&str> = of.filter_map(|f| f.step_type.as_deref()).collect();
                            t.sort_unstable();
                            t.dedup();
                            (!t.is_empty()).then(|| format!(" ({})", t.join(", ")))
                        }
                        _ => None,
                    };
                    by_type.push(format!("{n} {}{}", type_words(k, n), extra.unwrap_or_default()));
                }
                let _ =
                    writeln!(t, "  {}: {} face{}: {}; area {}{area_u}", p.name, p.faces.len(), plural(p.faces.len()), by_type.join(", "), round_sig(p.area, 6));
            }
            let _ = writeln!(t, "    {}: {}", if p.developable { "developable" } else { "not developable" }, p.reason);
            if !verbose {
                continue;
            }
            if p.faces.is_empty() {
                let _ = writeln!(
                    t,
                    "    {} vertices, angle defect: total {} rad, largest {}° ({})",
                    p.vertices,
                    round_sig(p.integrated_abs_defect, 6),
                    round_sig(p.max_abs_defect.to_degrees(), 6),
                    p.developability
                );
            }
            for f in &p.faces {
                let _ = writeln!(t, "    {}", face_text(f, &len, &area_u));
            }
        }
        for n in &self.notes {
            let _ = writeln!(t, "  note: {n}");
        }
        for v in &self.validation {
            let value: Vec<String> = v.value.iter().map(|&x| round_sig(x, 6)).collect();
            let _ = writeln!(t, "  validation property {}: {} {} of {}", v.property, v.kind, value.join(", "), v.target);
        }
        t
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// "#187 cylinder r 5.25 mm, axis (0, 0, -1) through (58.5, 35, -2), area 32.9787 mm², developable"
fn face_text(f: &FaceInfo, len: &str, area_u: &str) -> String {
    let r = |x: Option<f64>| x.map_or(String::new(), |x| round_sig(x, 6));
    let v = |x: &Option<[f64; 3]>| x.as_ref().map_or(String::new(), round_vec);
    let shape = match f.kind.as_str() {
        "plane" => format!("plane, normal {} through {}", v(&f.normal), v(&f.origin)),
        "cylinder" => format!("cylinder r {}{len}, axis {} through {}", r(f.radius), v(&f.axis), v(&f.origin)),
        "cone" => format!("cone half-angle {}°, r {}{len} at {}, axis {}", r(f.half_angle_deg), r(f.radius), v(&f.origin), v(&f.axis)),
        "sphere" => format!("sphere r {}{len}, centre {}", r(f.radius), v(&f.center)),
        "torus" => format!("torus R {}{len}, r {}{len}, axis {} through {}", r(f.major_radius), r(f.minor_radius), v(&f.axis), v(&f.center)),
        "extrusion" => format!("linear extrusion along {}", v(&f.axis)),
        "bspline" => {
            let d = f.degrees.unwrap_or_default();
            format!("B-spline surface of degree {}×{}{}", d[0], d[1], if f.rational == Some(true) { ", rational" } else { "" })
        }
        _ => format!("other surface ({})", f.step_type.as_deref().unwrap_or("?")),
    };
    let verdict = match (&f.reason, f.developable) {
        (None, true) => "developable".to_string(),
        (Some(why), true) => format!("developable: {why}"),
        (Some(why), false) => format!("not developable: {why}"),
        (None, false) => "not developable".to_string(),
    };
    format!("{} {shape}, area {}{area_u}, {verdict}", f.id, round_sig(f.area, 6))
}

/// Converts a tessellation between formats: input any of OBJ/glTF/GLB/STEP, output
/// `.obj` or `.glb` (a STEP of triangles would be a faceted model; use `torse fit`
/// for surfaces).
///
/// # Errors
/// Reader errors; [`Error::Output`] for an unsupported output type.
pub fn convert(input: &Path, output: &Path) -> Result<()> {
    convert_with(input, output, &ImportLimits::default(), &StepReadOptions::default())
}

/// As [`convert`], with the readers' limits and STEP options given.
///
/// # Errors
/// As [`convert`].
pub fn convert_with(input: &Path, output: &Path, limits: &ImportLimits, step: &StepReadOptions) -> Result<()> {
    let inp = read_any(input, limits, step)?;
    let ext = output.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "obj" => crate::io::mesh_out::write_obj(output, &inp.mesh),
        "glb" => crate::io::mesh_out::write_glb(output, &inp.mesh, inp.unit.short_name()),
        _ => Err(Error::Output {
            path: output.to_path_buf(),
            reason: format!("cannot write '.{ext}' tessellations (torse convert writes .obj and .glb; torse fit writes STEP surfaces)"),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defect_is_zero_on_a_flat_grid_and_positive_at_a_cone_apex() {
        // flat fan around vertex 0
        let mut pos = vec![[0.0, 0.0, 0.0]];
        let n = 8;
        for i in 0..n {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            pos.push([a.cos(), a.sin(), 0.0]);
        }
        let tris: Vec<[u32; 3]> = (0..n).map(|i| [0, 1 + i as u32, 1 + ((i + 1) % n) as u32]).collect();
        let (d, b) = angle_defects(&pos, &tris);
        assert!(d[0].abs() < 1e-12 && !b[0] && b[1]);
        pos[0][2] = 0.5; // lift the centre: a cone apex, positive defect
        let (d, _) = angle_defects(&pos, &tris);
        assert!(d[0] > 0.1);
    }

    #[test]
    fn numbers_round_to_six_significant_digits() {
        assert_eq!(round_sig(34.99999999999999, 6), "35");
        assert_eq!(round_sig(5.249999999999984, 6), "5.25");
        assert_eq!(round_sig(32.978654, 6), "32.9787");
        assert_eq!(round_sig(-0.0000001, 6), "-1e-7");
        assert_eq!(round_sig(1234567.0, 6), "1.23457e6");
        assert_eq!(round_sig(9.9999999, 6), "10");
        assert_eq!(round_sig(-1e-300 * 0.0, 6), "0");
        assert_eq!(round_vec(&[-1.0, -0.0, -6.123233995736766e-17]), "(-1, 0, 0)");
    }

    #[test]
    fn boundary_loops_of_a_disc_a_tube_and_a_closed_box() {
        // two triangles: one loop
        let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(boundary_loops(&quad, &[[0, 1, 2], [0, 2, 3]]), 1);
        // a tetrahedron: closed
        let tet = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(boundary_loops(&tet, &[[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]), 0);
        // a square tube of four quads: two loops
        let mut pos = Vec::new();
        for z in [0.0, 1.0] {
            for (x, y) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                pos.push([x, y, z]);
            }
        }
        let mut tris = Vec::new();
        for k in 0..4u32 {
            let (a, b) = (k, (k + 1) % 4);
            tris.push([a, b, b + 4]);
            tris.push([a, b + 4, a + 4]);
        }
        assert_eq!(boundary_loops(&pos, &tris), 2);
    }
}
