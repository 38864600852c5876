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
    /// Reads a mesh or CAD file (OBJ, glTF/GLB, STEP; told apart by their content)
    /// with the default size limits and STEP options, as `torse fit` does.
    ///
    /// # Errors
    /// [`Error::Input`] naming the file and the problem (missing, truncated,
    /// malformed, over a size limit, no geometry).
    pub fn read(path: &Path) -> Result<Input> {
        read_any(path, &ImportLimits::default(), &StepReadOptions::default())
    }

    /// A mesh the caller already has, in `unit`, as an input to [`crate::fit()`]: its
    /// `path` is `<mesh>` (the name errors and the report give it).
    ///
    /// ```
    /// use torse::{Input, LengthUnit, Mesh};
    /// let mut mesh = Mesh::default();
    /// assert!(Input::from_mesh(mesh.clone(), LengthUnit::Metre).is_err()); // no triangles
    /// mesh.positions = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, f64::NAN, 0.0]];
    /// mesh.triangles = vec![[0, 1, 2]];
    /// let err = Input::from_mesh(mesh, LengthUnit::Metre).unwrap_err();
    /// assert!(err.to_string().contains("vertex 2 has a coordinate that is not finite"), "{err}");
    /// ```
    ///
    /// # Errors
    /// [`Error::Input`] for a mesh with no triangles, a coordinate that is not
    /// finite, a triangle that indexes past the vertices or repeats one, or parts
    /// that do not match the triangles.
    pub fn from_mesh(mut mesh: Mesh, unit: LengthUnit) -> Result<Input> {
        let path = PathBuf::from("<mesh>");
        let bad = |reason: String| Err(Error::Input { path: path.clone(), reason });
        if mesh.triangles.is_empty() {
            return bad("the mesh has no triangles".into());
        }
        if let Some(v) = mesh.positions.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return bad(format!("vertex {v} has a coordinate that is not finite: {:?}", mesh.positions[v]));
        }
        let n = mesh.positions.len();
        if let Some(t) = mesh.triangles.iter().position(|t| t.iter().any(|&i| i as usize >= n) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
            return bad(format!("triangle {t} {:?} indexes past the {n} vertices or repeats one", mesh.triangles[t]));
        }
        if mesh.normals.as_ref().is_some_and(|v| v.len() != n) || mesh.uvs.as_ref().is_some_and(|v| v.len() != n) {
            return bad("the normals or texture coordinates are not one per vertex".into());
        }
        if mesh.part_of_triangle.is_empty() {
            mesh.part_of_triangle = vec![0; mesh.triangles.len()];
        }
        let parts = mesh.part_of_triangle.iter().max().map_or(0, |&p| p as usize + 1);
        if mesh.part_of_triangle.len() != mesh.triangles.len() {
            return bad(format!("{} part indices for {} triangles", mesh.part_of_triangle.len(), mesh.triangles.len()));
        }
        while mesh.part_names.len() < parts {
            mesh.part_names.push(format!("part {}", mesh.part_names.len()));
        }
        Ok(Input { path, unit, mesh, exact_normals: false, cad: None, notes: Vec::new() })
    }

    /// For CAD input, the faces whose surface type is never developable (spheres and
    /// tori: Gaussian curvature nowhere zero), by type and entity id: the reason a fit
    /// of the model is refused, named before anything else. `None` when there are none.
    pub fn non_developable_faces(&self) -> Option<String> {
        use crate::io::step_in::SurfaceKind;
        let cad = self.cad.as_ref()?;
        let u = self.unit.short_name();
        let named: Vec<String> = cad
            .faces
            .iter()
            .filter_map(|f| match &f.kind {
                SurfaceKind::Sphere { radius, .. } => Some(format!("{} sphere r {} (solid {})", f.id, crate::figures::length(*radius, u), f.solid)),
                SurfaceKind::Torus { major_radius, minor_radius, .. } => Some(format!(
                    "{} torus R {} r {} (solid {})",
                    f.id,
                    crate::figures::length(*major_radius, u),
                    crate::figures::length(*minor_radius, u),
                    f.solid
                )),
                _ => None,
            })
            .collect();
        if named.is_empty() {
            return None;
        }
        let shown: Vec<&str> = named.iter().take(20).map(String::as_str).collect();
        Some(format!("{} face(s) of a surface type that is never developable: {}{}", named.len(), shown.join(", "), if named.len() > 20 { ", …" } else { "" }))
    }
}

/// Applies the units the user gave to what was read: `declared` (`--units`) is
/// the unit of an input that has none (OBJ; glTF, which the specification puts in
/// metres but which tools often write in millimetres); `output` (`--output-units`)
/// converts the coordinates (a STEP model is converted as it is read, with
/// [`StepReadOptions::unit`]; a mesh here, by scaling its positions).
///
/// # Errors
/// [`Error::Input`] naming the file when `declared` contradicts the unit a STEP
/// file declares, or when `output` is asked of an input whose unit is unknown.
pub fn apply_units(mut input: Input, declared: Option<LengthUnit>, output: Option<LengthUnit>) -> Result<Input> {
    let bad = |input: &Input, reason: String| Error::Input { path: input.path.clone(), reason };
    if let Some(u) = declared.filter(|&u| u != input.unit) {
        match (&mut input.cad, input.unit) {
            (Some(cad), LengthUnit::Unitless) => cad.unit = u,
            (Some(_), own) => {
                return Err(bad(
                    &input,
                    format!(
                        "the STEP file declares its length unit ({}); --units is for input without one (use --output-units {} to convert)",
                        own.short_name(),
                        u.short_name()
                    ),
                ))
            }
            (None, LengthUnit::Unitless) => {}
            (None, own) => {
                input.notes.push(format!("the file's coordinates are read as {} (--units), not as the {} its format assumes", u.short_name(), own.short_name()))
            }
        }
        input.unit = u;
    }
    let Some(to) = output.filter(|&t| t != input.unit) else {
        return Ok(input);
    };
    let Some(k) = input.unit.factor_to(to) else {
        return Err(bad(&input, format!("the model has no length unit: say which with --units before converting to {} with --output-units", to.short_name())));
    };
    if input.cad.is_some() {
        // (a STEP file with a unit was converted as it was read)
        return Err(bad(&input, format!("a STEP model in {} cannot be converted to {} after reading", input.unit.short_name(), to.short_name())));
    }
    for p in &mut input.mesh.positions {
        *p = p.map(|c| c * k);
    }
    input.notes.push(format!("coordinates converted from {} to {} (× {k})", input.unit.short_name(), to.short_name()));
    input.unit = to;
    Ok(input)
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

/// The format of a path, by extension alone.
///
/// # Errors
/// [`Error::Input`] for an unknown or missing extension.
pub fn format_of(path: &Path) -> Result<Format> {
    format_by_extension(path).ok_or_else(|| Error::Input { path: path.to_path_buf(), reason: unknown_type(path) })
}

fn format_by_extension(path: &Path) -> Option<Format> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "obj" => Some(Format::Obj),
        "gltf" | "glb" => Some(Format::Gltf),
        "step" | "stp" | "p21" => Some(Format::Step),
        _ => None,
    }
}

fn unknown_type(path: &Path) -> String {
    match path.extension() {
        Some(e) => format!("unknown file type '.{}' (torse reads OBJ, glTF/GLB and STEP files)", e.to_string_lossy()),
        None => "no file extension, and the content is not OBJ, glTF/GLB or STEP".into(),
    }
}

/// The format of a file's first bytes, when they tell: `ISO-10303-21` opens a STEP
/// file, the magic `glTF` a GLB, a JSON object a glTF; an OBJ has no signature, but
/// a first keyword of `v`, `vn`, `vt`, `f`, `o`, `g`, `mtllib`, `usemtl`, `s` or a
/// comment marks one.
pub fn format_by_content(head: &[u8]) -> Option<Format> {
    if head.starts_with(b"glTF") {
        return Some(Format::Gltf);
    }
    let text = head.strip_prefix(b"\xEF\xBB\xBF".as_slice()).unwrap_or(head);
    let start = text.iter().position(|b| !b.is_ascii_whitespace())?;
    let text = &text[start..];
    if text.len() >= 12 && text[..12].eq_ignore_ascii_case(b"ISO-10303-21") {
        return Some(Format::Step);
    }
    if text[0] == b'{' {
        return Some(Format::Gltf);
    }
    let word: Vec<u8> = text.iter().take_while(|b| !b.is_ascii_whitespace()).copied().collect();
    match word.as_slice() {
        b"v" | b"vn" | b"vt" | b"f" | b"o" | b"g" | b"mtllib" | b"usemtl" | b"s" | b"l" => Some(Format::Obj),
        w if w.first() == Some(&b'#') => Some(Format::Obj),
        _ => None,
    }
}

/// The format of an input file: by its content where that tells, the extension
/// otherwise, with a note when the two disagree (a STEP file named `.obj` is read
/// as STEP). Checks first that the path is a readable file.
///
/// # Errors
/// [`Error::Input`]: no such file, a folder, unreadable, or neither content nor
/// extension names a format torse reads.
pub fn sniff_format(path: &Path) -> Result<(Format, Option<String>)> {
    let bad = |reason: String| Error::Input { path: path.to_path_buf(), reason };
    let meta =
        std::fs::metadata(path).map_err(|e| bad(if e.kind() == std::io::ErrorKind::NotFound { "no such file".into() } else { format!("cannot read: {e}") }))?;
    if meta.is_dir() {
        return Err(bad("is a folder, not a file (give the model file itself)".into()));
    }
    let mut head = [0u8; 256];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| bad(format!("cannot open: {e}")))?;
        let mut n = 0;
        while n < head.len() {
            match f.read(&mut head[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(bad(format!("cannot read: {e}"))),
            }
        }
        n
    };
    let by_ext = format_by_extension(path);
    match (format_by_content(&head[..n]), by_ext) {
        (Some(c), Some(e)) if c != e => Ok((c, Some(format!("the file is named as {e:?} but holds {c:?}: read as {c:?}")))),
        (Some(c), _) => Ok((c, None)),
        (None, Some(e)) => Ok((e, None)),
        (None, None) if n == 0 => Err(bad("the file is empty, and its name gives no format".into())),
        (None, None) => Err(bad(unknown_type(path))),
    }
}

/// Reads OBJ, glTF/GLB or STEP.
///
/// # Errors
/// The readers' [`Error::Input`] (naming the file and the position); an error for
/// input without triangles.
pub fn read_any(path: &Path, limits: &ImportLimits, step_opts: &StepReadOptions) -> Result<Input> {
    let (format, note) = sniff_format(path)?;
    let mut input = match format {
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
    if let Some(n) = note {
        input.notes.insert(0, n);
    }
    Ok(input)
}
