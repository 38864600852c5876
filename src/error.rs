//! Typed errors. Each variant carries what a user needs to fix the input.
use std::path::PathBuf;

/// Result alias for torse.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Errors raised by torse.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A spline space is malformed (knots not sorted, too few knots, bad degree).
    #[error("invalid spline space: {0}")]
    InvalidSpace(String),
    /// A parameter lies outside the knot range.
    #[error("parameter {t} outside the knot range [{lo}, {hi}]")]
    ParameterOutOfRange {
        /// the parameter
        t: f64,
        /// knot range start
        lo: f64,
        /// knot range end
        hi: f64,
    },
    /// Coefficient arrays do not match the spline space.
    #[error("{what}: expected {expected} coefficients, got {got}")]
    DimensionMismatch {
        /// which array
        what: &'static str,
        /// expected length
        expected: usize,
        /// actual length
        got: usize,
    },
    /// A non-finite number (NaN or infinity) in input data.
    #[error("non-finite value in {0}")]
    NonFinite(String),
    /// A measure concentrated on a line: d_μ is not a metric (Lemma 4).
    #[error("degenerate region for plane {plane}: {reason} (Lemma 4: the measure must not lie on a line)")]
    DegenerateRegion {
        /// index of the plane (or data item) whose measure is degenerate
        plane: usize,
        /// what is degenerate
        reason: String,
    },
    /// The surface is not developable within the given tolerance.
    #[error(
        "not developable within {}: worst deviation {} at {location}",
        crate::figures::length(*.tolerance, .unit),
        crate::figures::length(*.deviation, .unit)
    )]
    NotDevelopable {
        /// requested tolerance
        tolerance: f64,
        /// worst deviation found
        deviation: f64,
        /// where the worst deviation is
        location: String,
        /// the length unit of both figures ("mm"; empty where the stage that found
        /// it does not know the model's unit: the pipeline fills it in)
        unit: String,
    },
    /// A fitted surface folds over its part (its curve of regression crosses it, or
    /// its trimmed area is not the input's): never written as a result.
    #[error("the fitted surface folds over the part at {location}: {reason}")]
    Folds {
        /// the segment
        location: String,
        /// what the check found
        reason: String,
    },
    /// A linear system could not be solved (singular or not positive definite).
    #[error("singular system: {0}")]
    Singular(String),
    /// Keeping the curve of regression out of the slab `x ∈ [lo, hi]` (§4.4) has no
    /// solution in the spline space: no surface has all its constrained control
    /// points of `(u₀'', u₁'')` in one component `K±` of the cone (Lemma 6).
    #[error(
        "keeping the curve of regression out of x in [{lo}, {hi}] is infeasible: no surface with {control_planes} control planes ({fixed} fixed) has all {constrained} constrained control points of (u0'', u1'') in K+ or all in K- (margin {margin:.3e}); use more control planes, fix fewer control planes, or a narrower slab"
    )]
    RegressionInfeasible {
        /// the slab's start
        lo: f64,
        /// the slab's end
        hi: f64,
        /// control planes of the spline space
        control_planes: usize,
        /// of them fixed (boundary planes of a join)
        fixed: usize,
        /// control points of `(u₀'', u₁'')` constrained to the cone
        constrained: usize,
        /// the margin kept inside the cone
        margin: f64,
    },
    /// A geometric configuration that the representation cannot hold.
    #[error("unsupported geometry: {0}")]
    Geometry(String),
    /// An input file could not be read.
    #[error("{path}: {reason}")]
    Input {
        /// the file
        path: PathBuf,
        /// what is wrong, with position where known
        reason: String,
    },
    /// A solid is not a sheet-metal part of constant thickness ([`crate::sheet`]).
    #[error("{path}: {problem}")]
    Sheet {
        /// the file
        path: PathBuf,
        /// what is wrong
        problem: SheetError,
    },
    /// An output file could not be written.
    #[error("{path}: {reason}")]
    Output {
        /// the file
        path: PathBuf,
        /// what went wrong
        reason: String,
    },
}

/// Exit code of a refusal: the input was read, and is not what the command can
/// convert (not developable within the tolerance, folds, not a sheet).
pub const EXIT_REFUSED: i32 = 1;
/// Exit code of bad input or an I/O error: a file that cannot be read (missing,
/// truncated, malformed, over a limit, NaN, no extent) or an output that cannot be
/// written.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code of `torse fit --partial` when some pieces were refused and the others
/// written.
pub const EXIT_PARTIAL: i32 = 3;

impl Error {
    /// The process exit code this error stands for: [`EXIT_BAD_INPUT`] for
    /// [`Error::Input`] and [`Error::Output`], [`EXIT_REFUSED`] for every refusal of
    /// the geometry.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Output { .. } => EXIT_BAD_INPUT,
            _ => EXIT_REFUSED,
        }
    }
}

/// Why a solid is not taken as a sheet-metal part.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SheetError {
    /// The K-factor or a tolerance is out of range.
    #[error("K-factor {0} is outside [0, 1]")]
    KFactor(f64),
    /// The model has no face in this solid.
    #[error("solid {solid} has no faces")]
    NoSolid {
        /// solid occurrence index
        solid: usize,
    },
    /// A face of a type skins are not read from (B-spline, sphere, torus, ...) that
    /// is too wide to be a thickness face.
    #[error(
        "solid {solid}: face {face} is a {kind} surface {} wide on average, wider than the thickness {}: skins are read from plane, cylinder and cone faces, other faces can only be thickness faces",
        crate::figures::length(*.width, .unit),
        crate::figures::length(*.thickness, .unit)
    )]
    UnsupportedFace {
        /// the model's length unit
        unit: &'static str,
        /// solid occurrence index
        solid: usize,
        /// face id
        face: String,
        /// surface type
        kind: String,
        /// 2·area / perimeter of the face
        width: f64,
        /// thickness
        thickness: f64,
    },
    /// No two faces of the solid lie opposite each other.
    #[error("solid {solid}: no two faces lie opposite each other (parallel planes or coaxial cylinders), so there are no skins{unread}")]
    NoSkins {
        /// solid occurrence index
        solid: usize,
        /// the faces skins are not read from, as "; faces ... are ... surfaces, which
        /// skins are not read from", or empty
        unread: String,
    },
    /// The distance between the skins varies more than the tolerance.
    #[error(
        "solid {solid}: the thickness is not constant: opposite faces are {} to {} apart (tolerance {} relative), worst between {faces}",
        crate::figures::length(*.min, .unit),
        crate::figures::length(*.max, .unit),
        crate::figures::figure(*.tol)
    )]
    NonConstantThickness {
        /// the model's length unit
        unit: &'static str,
        /// solid occurrence index
        solid: usize,
        /// smallest distance found between opposite skin faces
        min: f64,
        /// largest distance found
        max: f64,
        /// the relative tolerance
        tol: f64,
        /// the faces where the spread is largest
        faces: String,
    },
    /// The solid is as thick as it is wide.
    #[error(
        "solid {solid}: not a sheet: thickness {} is {} times the square root of the skin area (at most {max} allowed)",
        crate::figures::length(*.thickness, .unit),
        crate::figures::figure(*.ratio)
    )]
    NotThin {
        /// the model's length unit
        unit: &'static str,
        /// solid occurrence index
        solid: usize,
        /// thickness estimate
        thickness: f64,
        /// thickness / √(skin area)
        ratio: f64,
        /// the limit
        max: f64,
    },
    /// A skin face has no opposite face on the other skin.
    #[error("solid {solid}: skin face {face} has no opposite face on the other skin")]
    Unpaired {
        /// solid occurrence index
        solid: usize,
        /// face id
        face: String,
    },
    /// A face that is neither in a skin nor narrow enough for a thickness face.
    #[error(
        "solid {solid}: face {face} is neither a skin face nor a thickness face (mean width {} against thickness {})",
        crate::figures::length(*.width, .unit),
        crate::figures::length(*.thickness, .unit)
    )]
    NotAThicknessFace {
        /// the model's length unit
        unit: &'static str,
        /// solid occurrence index
        solid: usize,
        /// face id
        face: String,
        /// 2·area / perimeter of the face
        width: f64,
        /// thickness
        thickness: f64,
    },
    /// A configuration the construction does not handle.
    #[error("solid {solid}: {reason}")]
    Unsupported {
        /// solid occurrence index
        solid: usize,
        /// what
        reason: String,
    },
}
