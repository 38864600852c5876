//! The report of a fit as plain data: what report.json holds (status, two-sided
//! deviations, areas, per segment, per ruling join, per stage, the file's validation
//! properties beside torse's figures). The pipeline fills it; report.json
//! ([`write_json`]) and report.html ([`crate::report_html`]) are its two writers.
use crate::error::{Error, Result};
use crate::segment::Frame;
use std::path::{Path, PathBuf};

/// A segment in the report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SegmentReport {
    /// index
    pub index: usize,
    /// name (source part)
    pub name: String,
    /// "planar", "developable", or "refused"
    pub kind: String,
    /// spline degree (0 for planar)
    pub degree: usize,
    /// number of control planes (0 for planar)
    pub control_planes: usize,
    /// parameter range of t (y-slopes in the segment frame)
    pub t_range: (f64, f64),
    /// largest point-to-surface distance of the segment's input points (model units)
    pub max_deviation: f64,
    /// rms distance (model units)
    pub rms_deviation: f64,
    /// number of input points measured
    pub samples: usize,
    /// area of the output face (model units²)
    pub area_3d: f64,
    /// the frame of the type-(3) form
    pub frame: Option<Frame>,
    /// the curve of regression against the data's region (§4.4); `None` for planar faces
    pub regression: Option<crate::fit::regression::RegressionCheck>,
    /// true if the cuspidal edge lies inside the exported part
    pub cuspidal_edge_in_part: bool,
    /// why no surface was fitted (kind "refused"); its `max_deviation` is the best
    /// the fit reached, `null` when no fit could be made
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refusal: Option<String>,
}

/// A STEP model that looks like sheet metal (see [`FitRunReport::sheet_metal`]).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SheetMetalHint {
    /// the thickness of each solid (model units)
    pub thickness: Vec<f64>,
    /// bends over all solids
    pub bends: usize,
}

/// The report written as `report.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitRunReport {
    /// "ok", "not developable", "partial" (`--partial`), or "over tolerance" (a
    /// `--lod` level coarser than the tolerance allows, or CAD faces whose written
    /// trims stray beyond it: written, its deviation reported, see [`run_fit`](crate::pipeline::run::run_fit))
    pub status: String,
    /// the input file
    pub input: PathBuf,
    /// model units of all lengths
    pub units: String,
    /// bounding-box diagonal of the input (model units)
    pub bbox_diagonal: f64,
    /// the tolerance used (model units)
    pub tolerance: f64,
    /// where the tolerance came from: "given", "diagonal" (the default fraction of
    /// the diagonal) or "noise" (a multiple of `noise_estimate`, when larger)
    pub tolerance_source: ToleranceSource,
    /// the input's estimated noise: the median RMS residual of the local quadric fits
    /// (model units; 0 for CAD faces)
    pub noise_estimate: f64,
    /// for a STEP model whose solids are all sheet-metal parts of constant
    /// thickness: what `--sheet-metal` would develop (their neutral surface, with
    /// bend allowances) instead of the faces fitted one by one
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sheet_metal: Option<SheetMetalHint>,
    /// largest point-to-surface distance over all input points (model units)
    pub max_deviation: f64,
    /// rms over all input points
    pub rms_deviation: f64,
    /// total area of the output surface
    pub area_3d: f64,
    /// total area of the flat pattern
    pub area_flat: f64,
    /// the development's isometry check (lengths and areas, 3D against flat)
    pub development: Option<crate::develop::DevelopReport>,
    /// per-segment results
    pub segments: Vec<SegmentReport>,
    /// G1 joins of curved segments along shared rulings (fixed boundary planes, §4.2)
    pub ruling_joins: Vec<RulingJoinReport>,
    /// files written
    pub files: Vec<PathBuf>,
    /// what the stages noticed
    pub notes: Vec<String>,
    /// the STEP file's validation properties beside torse's figures
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub validation: Vec<ValidationCheck>,
    /// wall-clock seconds of each stage, in order; the files are written side by side,
    /// so `write` is their common wall time and the `write_*` entries after it (each
    /// file's own time) overlap
    pub timings: Vec<StageTime>,
    /// where each piece of the development went in the nested layout of
    /// `development.dxf` / `.svg` (sheet, rotation, offset, size, label and quantity)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<crate::nest::LayoutReport>,
}

/// A ruling shared by two curved segments, and whether both fits end on it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RulingJoinReport {
    /// the two segments
    pub segments: (usize, usize),
    /// the shared line's ends (world, model units)
    pub line: ([f64; 3], [f64; 3]),
    /// both fits end on this line with this tangent plane: the faces meet along it to
    /// rounding (else each side was fitted on its own)
    pub joined: bool,
    /// why not joined
    pub reason: Option<String>,
}

/// Wall-clock time of one stage of `torse fit`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StageTime {
    /// stage name ("read", "weld", "estimate", "segment", "fit", "develop", "write_step", …)
    pub stage: String,
    /// seconds
    pub seconds: f64,
}

/// Where the fit's tolerance came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToleranceSource {
    /// given by the user
    Given,
    /// the default fraction of the bounding-box diagonal
    Diagonal,
    /// a multiple of the input's estimated noise: the diagonal default refused a
    /// noisy input
    Noise,
}

/// One validation property of the input and torse's figure for it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ValidationCheck {
    /// the file's PROPERTY_DEFINITION, e.g. `"#1116"`
    pub property: String,
    /// `"surface area"`, `"volume"` or `"centroid"`
    pub kind: String,
    /// what it is of (product or shape aspect)
    pub target: String,
    /// the solid occurrences it covers
    pub solids: Vec<usize>,
    /// the value the writing system stored (model units)
    pub file_value: Vec<f64>,
    /// torse's figure for the same solids: for a surface area the summed area of
    /// the output faces; `null` for volume and centroid, and when a covered segment
    /// was refused
    pub torse_value: Option<Vec<f64>>,
    /// |torse − file| / |file| (largest over the components)
    pub relative_difference: Option<f64>,
}

/// Writes `report` as pretty-printed JSON to `path`, atomically (report.json).
///
/// # Errors
/// [`Error::Output`] when the file cannot be written.
pub fn write_json(path: &Path, report: &FitRunReport) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(report).map_err(|e| Error::Output { path: path.to_path_buf(), reason: e.to_string() })?;
    crate::io::atomic::write_atomic(path, &bytes)
}
