//! The CAD model as the STEP reader hands it on: faces with their surface type and
//! exact parameters, sampled triangles and boundary loops, edges with their curves,
//! the file's unit and validation properties. Plain data, below the readers and the
//! analyses that use it (the sheet-metal analysis, the pipeline); the reader that
//! fills it is [`crate::io::step_in`].
use crate::geom;
use crate::mesh::{LengthUnit, Mesh};

/// A B-rep model read from a STEP file.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CadModel {
    /// Length unit of the coordinates (the file's own unit).
    pub unit: LengthUnit,
    /// All faces of all solid occurrences, solid by solid.
    pub faces: Vec<CadFace>,
    /// What the reader noticed: originating system, unit decisions, assembly
    /// structure, skipped faces, sampling coverage.
    pub notes: Vec<String>,
    /// The geometric validation properties the writing system stored (surface area,
    /// volume, centroid), in model units.
    #[serde(default)]
    pub validation: Vec<ValidationProperty>,
    /// The edges whose exact curve the samples do not say (B-splines, ellipses),
    /// once per solid occurrence: a face converted as it is gets them back in
    /// `surface.step` instead of curves through their samples.
    #[serde(default)]
    pub edges: Vec<CadEdge>,
}

/// An edge of the file with its exact curve, in model coordinates: the part of
/// the file's curve the edge uses, from its start vertex to its end vertex.
/// Lines are not listed (their end vertices say them).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CadEdge {
    /// the EDGE_CURVE's entity id, e.g. `"#123"`
    pub id: String,
    /// the solid occurrence ([`CadFace::solid`])
    pub solid: usize,
    /// the samples the faces' boundary loops have along the edge, start to end
    pub points: Vec<[f64; 3]>,
    /// the curve
    pub curve: CadCurve,
}

/// The curve of a [`CadEdge`], running from the edge's start.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum CadCurve {
    /// the arc of a circle from the start the positive way about `axis` (a whole
    /// circle when the edge is closed)
    Circle {
        /// centre
        centre: [f64; 3],
        /// unit axis
        axis: [f64; 3],
        /// radius
        radius: f64,
    },
    /// a B-spline (an ellipse as a rational quadratic one, exactly)
    BSpline {
        /// degree
        degree: usize,
        /// full clamped knot vector
        knots: Vec<f64>,
        /// poles (Cartesian)
        poles: Vec<[f64; 3]>,
        /// weights, one per pole, for a rational curve
        weights: Option<Vec<f64>>,
    },
}

/// A geometric validation property of the file (CAx-IF recommended practice): a
/// figure the writing system computed, to check a reading against.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ValidationProperty {
    /// the PROPERTY_DEFINITION, e.g. `"#1116"`
    pub property: String,
    /// `"surface area"`, `"volume"` or `"centroid"`
    pub kind: String,
    /// the value in model units (area: unit², volume: unit³, centroid: a point)
    pub value: Vec<f64>,
    /// what the property is of (the product or shape aspect)
    pub target: String,
    /// the solid occurrences ([`CadFace::solid`]) it covers
    pub solids: Vec<usize>,
}

/// One face of one solid occurrence, in model coordinates.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CadFace {
    /// Entity id of the face in the file, e.g. `"#123"` (the ADVANCED_FACE or
    /// FACE_SURFACE). A part placed twice by an assembly gives two faces with the
    /// same id and different [`CadFace::solid`].
    pub id: String,
    /// Index of the solid occurrence the face belongs to (0-based, in file order).
    pub solid: usize,
    /// The surface type and its parameters, in model coordinates.
    pub kind: SurfaceKind,
    /// Samples inside the trim.
    pub samples: FaceSamples,
    /// Closed boundary loops sampled along the edges, outer loop first; the last
    /// point connects back to the first (it is not repeated). Loops run with the
    /// face on their left when seen from the side the normals point to. Vertex
    /// loops (a sphere pole, a cone apex) have no curve and are not listed.
    pub boundary: Vec<Vec<[f64; 3]>>,
    /// Indices into [`CadModel::faces`] of the faces of the same occurrence that
    /// share an edge with this one (sorted, without this face).
    pub neighbours: Vec<usize>,
    /// The surface as a ruled patch, when the file stores it as one (a B-spline of
    /// degree 1 in one direction, a linear extrusion of a B-spline curve).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ruled: Option<Box<crate::ruled_face::StoredRuled>>,
}

/// Surface type of a face, with its parameters in model coordinates.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum SurfaceKind {
    /// `PLANE`
    Plane {
        /// a point of the plane (the placement's location)
        origin: [f64; 3],
        /// unit normal, oriented as the face (pointing to the side the face's normals point to)
        normal: [f64; 3],
    },
    /// `CYLINDRICAL_SURFACE`
    Cylinder {
        /// a point of the axis (the placement's location)
        origin: [f64; 3],
        /// unit axis direction
        axis: [f64; 3],
        /// radius
        radius: f64,
    },
    /// `CONICAL_SURFACE`
    Cone {
        /// the point of the axis where the radius is `radius`
        origin: [f64; 3],
        /// unit axis direction; the radius grows along it (for a positive semi-angle)
        axis: [f64; 3],
        /// radius at `origin`
        radius: f64,
        /// half opening angle in radians
        semi_angle: f64,
    },
    /// B-spline surface (`B_SPLINE_SURFACE_WITH_KNOTS`, Bezier, uniform, quasi-uniform,
    /// rational or not)
    BSpline {
        /// degree along u
        degree_u: usize,
        /// degree along v
        degree_v: usize,
        /// whether the weights differ (a rational surface with equal weights is polynomial)
        rational: bool,
        /// `Some(0)` when the u degree is 1, else `Some(1)` when the v degree is 1:
        /// the parameter along which the iso-curves are straight lines
        ruled_direction: Option<u8>,
    },
    /// `SURFACE_OF_LINEAR_EXTRUSION` (a general cylinder)
    LinearExtrusion {
        /// unit extrusion direction
        direction: [f64; 3],
    },
    /// `SPHERICAL_SURFACE`
    Sphere {
        /// centre
        center: [f64; 3],
        /// radius
        radius: f64,
    },
    /// `TOROIDAL_SURFACE` / `DEGENERATE_TOROIDAL_SURFACE`
    Torus {
        /// centre
        center: [f64; 3],
        /// unit axis
        axis: [f64; 3],
        /// distance from the axis to the tube centre
        major_radius: f64,
        /// tube radius
        minor_radius: f64,
    },
    /// Any other surface that could still be sampled (`SURFACE_OF_REVOLUTION`, an
    /// `OFFSET_SURFACE` of a B-spline, …); the string names the STEP type.
    Other(String),
}

/// Samples of a face.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaceSamples {
    /// sample points (model units)
    pub points: Vec<[f64; 3]>,
    /// exact unit normals of the surface at the points, oriented as the face
    /// (outwards for a solid)
    pub normals: Vec<[f64; 3]>,
    /// surface parameters of the points (ISO 10303-42 parameterisation; for planes,
    /// coordinates in an in-plane frame aligned with the face's principal direction)
    pub uv: Vec<[f64; 2]>,
    /// triangles covering the trimmed face up to its edges, indexing `points`, wound
    /// counter-clockwise seen from the side the normals point to
    pub triangles: Vec<[u32; 3]>,
}

impl FaceSamples {
    /// Total area of the triangles (triangles with out-of-range indices are ignored).
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .filter_map(|t| {
                let p = |k: u32| self.points.get(k as usize).copied();
                let (a, b, c) = (p(t[0])?, p(t[1])?, p(t[2])?);
                Some(0.5 * geom::norm(geom::cross(geom::sub(b, a), geom::sub(c, a))))
            })
            .sum()
    }
}

impl CadModel {
    /// Axis-aligned bounding box `(min, max)` of all sample and boundary points;
    /// `None` for a model without points.
    pub fn bbox(&self) -> Option<([f64; 3], [f64; 3])> {
        crate::geom::bbox3(self.faces.iter().flat_map(|f| f.samples.points.iter().chain(f.boundary.iter().flatten())))
    }

    /// All face samples as one triangle mesh; part `i` is face `i` (named by its id
    /// and solid occurrence).
    pub fn to_mesh(&self) -> Mesh {
        let mut m = Mesh::default();
        let mut normals = Vec::new();
        let mut uvs = Vec::new();
        for (fi, f) in self.faces.iter().enumerate() {
            let base = m.positions.len() as u32;
            m.positions.extend_from_slice(&f.samples.points);
            normals.extend_from_slice(&f.samples.normals);
            uvs.extend_from_slice(&f.samples.uv);
            for t in &f.samples.triangles {
                m.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
                m.part_of_triangle.push(fi as u32);
            }
            m.part_names.push(format!("{} (solid {})", f.id, f.solid));
        }
        m.normals = Some(normals);
        m.uvs = Some(uvs);
        m
    }
}
