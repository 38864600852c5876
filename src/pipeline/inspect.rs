//! `torse inspect` and `torse convert`: what a file holds and how developable each
//! part is; tessellation conversion between formats.
use super::import::{read_any, Input};
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::io::limits::ImportLimits;
use crate::io::step_in::StepReadOptions;
use std::path::Path;

/// One part of an inspected file.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PartInfo {
    /// part name (object, primitive or CAD face with its surface type)
    pub name: String,
    /// triangles
    pub triangles: usize,
    /// vertices used
    pub vertices: usize,
    /// area (model units²)
    pub area: f64,
    /// Σ |2π − Σθ| over interior vertices (radians): zero for a developable part
    pub integrated_abs_defect: f64,
    /// largest |angle defect| at an interior vertex (radians)
    pub max_abs_defect: f64,
    /// the discrete integral of |K| relative to a unit sphere's 4π
    pub developability: String,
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
    /// parts
    pub parts: Vec<PartInfo>,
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
            let u = sub3(&positions[b], &positions[a]);
            let v = sub3(&positions[cc], &positions[a]);
            let nu = norm3(&u) * norm3(&v);
            if nu > 0.0 {
                angle[c[k] as usize] += (dot3(&u, &v) / nu).clamp(-1.0, 1.0).acos();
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

/// As [`inspect`] on an already read input.
pub fn inspect_input(input: &Input) -> Inspection {
    let m = &input.mesh;
    let nparts = m.part_of_triangle.iter().copied().max().map_or(1, |x| x as usize + 1);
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
    let measure = |tris: &Vec<[u32; 3]>| -> Option<(usize, usize, f64, f64, f64)> {
        if tris.is_empty() {
            return None;
        }
        let mut used: Vec<u32> = tris.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        let local_of = |v: u32| used.binary_search(&v).unwrap_or(0) as u32;
        let pos: Vec<[f64; 3]> = used.iter().map(|&v| m.positions[v as usize]).collect();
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
                0.5 * norm3(&cross3(&sub3(&q[1], &q[0]), &sub3(&q[2], &q[0])))
            })
            .sum();
        Some((tris.len(), used.len(), area, integ, maxd))
    };
    let measured: Vec<Option<(usize, usize, f64, f64, f64)>> = {
        use rayon::prelude::*;
        by_part.par_iter().map(measure).collect()
    };
    let mut parts = Vec::new();
    for (p, r) in measured.into_iter().enumerate() {
        let Some((ntris, nused, area, integ, maxd)) = r else { continue };
        let ratio = integ / (4.0 * std::f64::consts::PI);
        let verdict = if ratio < 1e-4 {
            "developable (zero angle defect)".to_string()
        } else {
            format!("curved: ∫|K| = {:.4} of a sphere's", ratio)
        };
        parts.push(PartInfo {
            name: m.part_names.get(p).cloned().unwrap_or_else(|| format!("part {p}")),
            triangles: ntris,
            vertices: nused,
            area,
            integrated_abs_defect: integ,
            max_abs_defect: maxd,
            developability: verdict,
        });
    }
    if let Some(cad) = &input.cad {
        for (part, face) in parts.iter_mut().zip(&cad.faces) {
            part.name = format!("{} {:?}", part.name, face.kind).chars().take(160).collect();
        }
    }
    let validation = input.cad.as_ref().map(|c| c.validation.clone()).unwrap_or_default();
    Inspection { path: input.path.clone(), units: input.unit.short_name().into(), bbox: m.bbox(), parts, notes: input.notes.clone(), validation }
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
}
