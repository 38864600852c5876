//! The front door: an [`Input`] (a mesh or a CAD model) fitted to developable
//! pieces in one call, [`fit`], and their development in another,
//! [`FittedModel::develop`]. `torse fit` is these two calls and the writers.
//!
//! ```
//! use torse::{fit, Input, LengthUnit, PipelineOptions};
//!
//! // the demo's conical duct as 32 × 8 quads, its vertices on the exact cone
//! let input = Input::from_mesh(torse::demo::duct_mesh(32, 8)?, LengthUnit::Millimetre)?;
//! let model = fit(&input, &PipelineOptions::default())?;
//! assert_eq!(model.report.status, "ok");
//! assert!(model.report.max_deviation <= model.tolerance);
//! // unfolded without stretching: lengths and areas kept to rounding
//! let developed = model.develop()?;
//! let check = developed.report();
//! assert!(!check.folds && check.area_error_rel < 1e-9 && check.max_length_error_rel < 1e-6);
//! // the cone's area, within the mesh's chords of it
//! let (_, exact) = torse::demo::duct_patch(&Default::default())?;
//! let area = exact.area_adaptive(1e-12).0;
//! assert!((check.area_flat - area).abs() < 1e-3 * area, "{} vs {area}", check.area_flat);
//! # Ok::<(), torse::Error>(())
//! ```
use super::import::Input;
use super::report::{FitRunReport, Stopwatch};
use super::run::{fit_model, PipelineOptions, SegmentResult};
use super::samples::{SegmentSamples, SharedChain};
use crate::error::{Error, Result};

/// A fitted model: each segment of the input with what it became, the rulings the
/// pieces share, and the report (deviations, areas, joins) as `report.json` has it,
/// before anything is written.
#[derive(Clone, Debug)]
pub struct FittedModel<'a> {
    /// the input fitted
    pub input: &'a Input,
    /// the input's bounding-box diagonal (model units)
    pub diag: f64,
    /// the tolerance the fit met (model units): given, the default fraction of the
    /// diagonal, or a multiple of the input's noise ([`FitRunReport::tolerance_source`])
    pub tolerance: f64,
    /// the segments, each with its samples
    pub segments: Vec<SegmentSamples>,
    /// the chains of points two segments share
    pub chains: Vec<SharedChain>,
    /// per chain, the line both fits end on (a G1 join along a ruling), if they do
    pub joined_lines: Vec<Option<([f64; 3], [f64; 3])>>,
    /// per segment, what it became: a plane with its outline, a fitted developable
    /// (its dual curve, (1,k) patch and trims), an exact cylinder or cone, or an exact
    /// ruled CAD face
    pub results: Vec<SegmentResult>,
    /// the report: status, two-sided deviations, areas, joins, notes
    pub report: FitRunReport,
}

/// What [`fit_model`] ends with.
pub(crate) enum Outcome<'a> {
    /// a stage failed on the geometry before any piece was fitted
    Refused { diag: f64, tol: f64, notes: Vec<String>, error: Error },
    /// some piece does not fit within the tolerance (and `--partial` was not asked
    /// for): the model as far as it got, the refused segments (index, deviation,
    /// reason) and the error naming the worst
    NotDevelopable { model: FittedModel<'a>, refused: Vec<(usize, f64, String)>, error: Error },
    /// every piece fitted (status "ok" or "over tolerance"), or the pieces that did
    /// (status "partial")
    Fitted(FittedModel<'a>),
}

/// Fits `input` to developable pieces within `opts.tolerance` (default: a fraction of
/// the diagonal, [`crate::tolerance::DEFAULT_FIT_REL`]): estimates tangent planes and
/// rulings, segments at inflection generators, fits each curved segment in the dual
/// form (type (3), §4.2–4.4) with G1 joins along shared rulings, planar segments as
/// planes and exact CAD cylinders, cones and ruled faces as they are. The same call
/// `torse fit` makes, with the same options; nothing is written.
///
/// `report.max_deviation` is two-sided (input to output, output to input, the CAD
/// boundaries). A curved piece's `area_3d` is that of the input's triangles mapped
/// onto its fitted surface (the written files measure the trimmed faces by
/// quadrature; [`FittedModel::develop`]'s report does too). A progress line is shown
/// when `opts.progress` is set.
///
/// # Errors
/// [`Error::NotDevelopable`] or [`Error::Folds`] naming the worst piece and its
/// deviation, unless `opts.partial` keeps the pieces that fit; [`Error::Geometry`]
/// when a stage fails on the geometry (e.g. a degenerate region, Lemma 4);
/// [`Error::Input`] for a tolerance that is no length or a model with no extent.
pub fn fit<'a>(input: &'a Input, opts: &PipelineOptions) -> Result<FittedModel<'a>> {
    super::usage::check_tolerance(&input.path, opts.tolerance)?;
    let mut sw = Stopwatch::with_progress(opts.progress, "torse fit");
    match fit_model(input, opts, &mut sw)? {
        Outcome::Refused { error, .. } | Outcome::NotDevelopable { error, .. } => Err(error),
        Outcome::Fitted(mut model) => {
            model.report.timings = std::mem::take(&mut sw.laps);
            // a curved piece's area is measured by the writers over its trimmed face;
            // here, over the input's triangles mapped onto the fitted surface
            let curved = model.segments.iter().zip(&model.results).zip(model.report.segments.iter_mut().filter(|s| s.refusal.is_none()));
            for ((seg, r), sr) in curved {
                if let SegmentResult::Curved(f) = r {
                    sr.area_3d = super::report::area_over_triangles(&f.patch_world, &f.samples_st, &seg.triangles);
                }
            }
            model.report.area_3d = model.report.segments.iter().map(|s| s.area_3d).sum();
            Ok(model)
        }
    }
}

impl FittedModel<'_> {
    /// The flat development of the pieces, joined along the rulings and straight
    /// edges they share into as few connected pieces as the joins allow: each
    /// fitted developable developed exactly (directrix by its geodesic curvature,
    /// rulings by length and angle), planes and exact cylinders and cones in closed
    /// form. What `development.dxf` and `.svg` draw (before nesting).
    ///
    /// # Errors
    /// [`Error::Geometry`] when a piece cannot be developed (its trim folds on the
    /// fitted surface).
    pub fn develop(&self) -> Result<crate::develop::ConnectedPattern> {
        let match_tol = (4.0 * self.tolerance / self.diag).max(1e-7);
        let mut notes = Vec::new();
        super::write::develop_segments(self.input, &self.segments, &self.chains, &self.joined_lines, &self.results, match_tol, &mut notes)
    }
}
