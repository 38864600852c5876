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
    /// centimetre (declared with `--units cm`, or asked for as the output unit)
    Centimetre,
    /// foot (declared with `--units ft`, or asked for as the output unit)
    Foot,
}

impl LengthUnit {
    /// The units a user may name, by their short names.
    pub const NAMED: [LengthUnit; 5] = [LengthUnit::Millimetre, LengthUnit::Centimetre, LengthUnit::Metre, LengthUnit::Inch, LengthUnit::Foot];

    /// Short name used in reports and DXF headers ("mm", "cm", "m", "in", "ft", "unitless").
    pub fn short_name(self) -> &'static str {
        match self {
            LengthUnit::Millimetre => "mm",
            LengthUnit::Centimetre => "cm",
            LengthUnit::Metre => "m",
            LengthUnit::Inch => "in",
            LengthUnit::Foot => "ft",
            LengthUnit::Unitless => "unitless",
        }
    }

    /// Metres per unit; `None` for [`LengthUnit::Unitless`].
    pub fn metres(self) -> Option<f64> {
        match self {
            LengthUnit::Millimetre => Some(1e-3),
            LengthUnit::Centimetre => Some(1e-2),
            LengthUnit::Metre => Some(1.0),
            LengthUnit::Inch => Some(0.0254),
            LengthUnit::Foot => Some(0.3048),
            LengthUnit::Unitless => None,
        }
    }

    /// Millimetres per unit; `None` for [`LengthUnit::Unitless`].
    pub fn millimetres(self) -> Option<f64> {
        // exact for every named unit: 25.4 and 304.8 are whole in tenths
        match self {
            LengthUnit::Millimetre => Some(1.0),
            LengthUnit::Centimetre => Some(10.0),
            LengthUnit::Metre => Some(1000.0),
            LengthUnit::Inch => Some(25.4),
            LengthUnit::Foot => Some(304.8),
            LengthUnit::Unitless => None,
        }
    }

    /// The factor that turns lengths in `self` into lengths in `to` (exact where
    /// the ratio is: mm → in is 1/25.4); `None` when either is unitless.
    pub fn factor_to(self, to: LengthUnit) -> Option<f64> {
        Some(self.millimetres()? / to.millimetres()?)
    }

    /// Reads a short name as `--units` takes it: mm, cm, m, in, ft (also "inch",
    /// "millimetre", … and "unitless").
    ///
    /// ```
    /// use torse::LengthUnit;
    /// let inch = LengthUnit::parse("in").unwrap();
    /// assert_eq!(inch.factor_to(LengthUnit::Millimetre), Some(25.4));
    /// assert_eq!(LengthUnit::parse("Feet"), Some(LengthUnit::Foot));
    /// // a model without a unit converts to none
    /// assert_eq!(LengthUnit::Unitless.factor_to(LengthUnit::Metre), None);
    /// ```
    pub fn parse(name: &str) -> Option<LengthUnit> {
        match name.trim().to_ascii_lowercase().as_str() {
            "mm" | "millimetre" | "millimeter" | "millimetres" | "millimeters" => Some(LengthUnit::Millimetre),
            "cm" | "centimetre" | "centimeter" | "centimetres" | "centimeters" => Some(LengthUnit::Centimetre),
            "m" | "metre" | "meter" | "metres" | "meters" => Some(LengthUnit::Metre),
            "in" | "inch" | "inches" | "\"" => Some(LengthUnit::Inch),
            "ft" | "foot" | "feet" | "'" => Some(LengthUnit::Foot),
            "unitless" | "none" => Some(LengthUnit::Unitless),
            _ => None,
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
    /// Axis-aligned bounding box `(min, max)` of the finite positions; `None` for an
    /// empty mesh.
    pub fn bbox(&self) -> Option<([f64; 3], [f64; 3])> {
        crate::geom::bbox3(&self.positions)
    }

    /// Length of the bounding-box diagonal (0 for an empty mesh).
    pub fn bbox_diagonal(&self) -> f64 {
        match self.bbox() {
            Some((lo, hi)) => ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt(),
            None => 0.0,
        }
    }
}

/// The unit square `[0, 1]²` mapped by `f`, as an `nx × ny` grid of quads cut into
/// two triangles each (for tests).
#[cfg(test)]
pub(crate) fn grid(nx: usize, ny: usize, f: impl Fn(f64, f64) -> [f64; 3]) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=ny {
        for i in 0..=nx {
            m.positions.push(f(i as f64 / nx as f64, j as f64 / ny as f64));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}
