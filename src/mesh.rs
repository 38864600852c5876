//! Plain triangle meshes: what the importers produce and the estimator consumes.
use std::path::PathBuf;

/// A triangle mesh in model units.
///
/// Importers fill it; nothing here knows about files. `triangles` index `positions`.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// vertex positions (model units)
    pub positions: Vec<[f64; 3]>,
    /// triangles as vertex index triples
    pub triangles: Vec<[u32; 3]>,
    /// optional per-vertex normals (unit), same length as `positions` when present
    pub normals: Option<Vec<[f64; 3]>>,
    /// optional per-vertex texture coordinates
    pub uvs: Option<Vec<[f64; 2]>>,
    /// for each triangle, the index of the part (object, mesh primitive or CAD face) it came from
    pub part_of_triangle: Vec<u32>,
    /// names of the parts, indexed by `part_of_triangle`
    pub part_names: Vec<String>,
}

/// Length unit of a model, as read from the file (STEP) or assumed (OBJ/glTF).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// millimetre
    Millimetre,
    /// metre (glTF's unit)
    Metre,
    /// inch
    Inch,
    /// unknown / unitless (OBJ)
    Unitless,
}

impl LengthUnit {
    /// Short name used in reports and DXF headers ("mm", "m", "in", "unitless").
    pub fn short_name(self) -> &'static str {
        match self {
            LengthUnit::Millimetre => "mm",
            LengthUnit::Metre => "m",
            LengthUnit::Inch => "in",
            LengthUnit::Unitless => "unitless",
        }
    }
}

/// A mesh together with where it came from and its unit.
#[derive(Clone, Debug)]
pub struct ImportedMesh {
    /// the file it was read from
    pub path: PathBuf,
    /// the geometry
    pub mesh: Mesh,
    /// the model's length unit
    pub unit: LengthUnit,
}

impl Mesh {
    /// Axis-aligned bounding box `(min, max)`; `None` for an empty mesh.
    pub fn bbox(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut it = self.positions.iter();
        let first = *it.next()?;
        let (mut lo, mut hi) = (first, first);
        for p in it {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some((lo, hi))
    }

    /// Length of the bounding-box diagonal (0 for an empty mesh).
    pub fn bbox_diagonal(&self) -> f64 {
        match self.bbox() {
            Some((lo, hi)) => ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt(),
            None => 0.0,
        }
    }
}
