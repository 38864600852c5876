//! Reading any supported input into one triangle mesh (with exact normals and the
//! CAD faces where the input is STEP).
use crate::error::{Error, Result};
use crate::io::limits::ImportLimits;
use crate::io::step_in::{read_step, CadModel, StepReadOptions};
use crate::mesh::{LengthUnit, Mesh};
use std::path::{Path, PathBuf};

/// What an input file holds, in one form for the later stages.
#[derive(Clone, Debug)]
pub struct Input {
    /// the file
    pub path: PathBuf,
    /// its length unit
    pub unit: LengthUnit,
    /// all geometry as triangles (parts = objects, primitives or CAD faces)
    pub mesh: Mesh,
    /// true when `mesh.normals` are exact surface normals (CAD input)
    pub exact_normals: bool,
    /// the CAD model, for STEP input
    pub cad: Option<CadModel>,
    /// what the readers noticed
    pub notes: Vec<String>,
}

impl Input {
    /// For CAD input, the faces whose surface type is never developable (spheres and
    /// tori: Gaussian curvature nowhere zero), by type and entity id: the reason a fit
    /// of the model is refused, named before anything else. `None` when there are none.
    pub fn non_developable_faces(&self) -> Option<String> {
        use crate::io::step_in::SurfaceKind;
        let cad = self.cad.as_ref()?;
        let named: Vec<String> = cad
            .faces
            .iter()
            .filter_map(|f| match &f.kind {
                SurfaceKind::Sphere { radius, .. } => Some(format!("{} sphere r {radius} (solid {})", f.id, f.solid)),
                SurfaceKind::Torus { major_radius, minor_radius, .. } => {
                    Some(format!("{} torus R {major_radius} r {minor_radius} (solid {})", f.id, f.solid))
                }
                _ => None,
            })
            .collect();
        if named.is_empty() {
            return None;
        }
        let shown: Vec<&str> = named.iter().take(20).map(String::as_str).collect();
        Some(format!(
            "{} face(s) of a surface type that is never developable: {}{}",
            named.len(),
            shown.join(", "),
            if named.len() > 20 { ", …" } else { "" }
        ))
    }
}

/// The input formats torse reads, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ
    Obj,
    /// glTF 2.0 (.gltf or .glb)
    Gltf,
    /// STEP (AP203/AP214/AP242)
    Step,
}

/// The format of a path, by extension.
///
/// # Errors
/// [`Error::Input`] for an unknown extension.
pub fn format_of(path: &Path) -> Result<Format> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "obj" => Ok(Format::Obj),
        "gltf" | "glb" => Ok(Format::Gltf),
        "step" | "stp" | "p21" => Ok(Format::Step),
        _ => Err(Error::Input { path: path.to_path_buf(), reason: format!("unknown file type '.{ext}' (torse reads .obj, .gltf, .glb, .step, .stp)") }),
    }
}

/// Reads OBJ, glTF/GLB or STEP.
///
/// # Errors
/// The readers' [`Error::Input`] (naming the file and the position); an error for
/// input without triangles.
pub fn read_any(path: &Path, limits: &ImportLimits, step_opts: &StepReadOptions) -> Result<Input> {
    let input = match format_of(path)? {
        Format::Obj => {
            let m = crate::io::obj::read_obj(path, limits)?;
            Input { path: path.to_path_buf(), unit: m.unit, mesh: m.mesh, exact_normals: false, cad: None, notes: vec![] }
        }
        Format::Gltf => {
            let m = crate::io::gltf::read_gltf(path, limits)?;
            Input { path: path.to_path_buf(), unit: m.unit, mesh: m.mesh, exact_normals: false, cad: None, notes: vec![] }
        }
        Format::Step => {
            let cad = read_step(path, step_opts)?;
            let mesh = cad.to_mesh();
            Input { path: path.to_path_buf(), unit: cad.unit, mesh, exact_normals: true, notes: cad.notes.clone(), cad: Some(cad) }
        }
    };
    if input.mesh.triangles.is_empty() {
        return Err(Error::Input { path: path.to_path_buf(), reason: "no triangles or faces in the file".into() });
    }
    Ok(input)
}
