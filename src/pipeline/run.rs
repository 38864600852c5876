//! `torse fit`: from a file to developable patches, their development and a report.
use super::facets::{cone_fans, flat_polyhedron_mask, with_fan_apexes, FACET_COPLANAR_REL, FAN_APEX_NEAR};
use super::import::{read_any, Input};
use super::model::{FittedModel, Outcome};
use super::planar::{facet_sagitta, fit_planes, gauss_image_area, plane_of, GAUSS_IMAGE_CURVED};
use super::report::{build_report, refuse_whole, sheet_metal_hint, write_json, Stopwatch};
use super::samples::{estimated, samples_of, segmented, Front};
use super::segment_fit::{fit_segment, FittedSegment, RulingJoin, SegmentFitOptions};
use super::write::write_outputs;
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::io::limits::ImportLimits;
use crate::io::step_in::StepReadOptions;
use crate::mesh::LengthUnit;
use std::path::Path;
// the types and calls of `torse fit` that live in the stage files, at their old paths
pub use super::joins::{ruling_joins, RulingJoins, JOIN_MAX_ANGLE_CAD_DEG, JOIN_MAX_ANGLE_DEG};
pub use super::report::{distinct_figures, FitRunReport, RulingJoinReport, SegmentReport, SheetMetalHint, StageTime, ToleranceSource};
pub use super::samples::{boundary_loops, segments_by_part, segments_estimated, vertex_normals_and_areas, SegmentSamples, SharedChain};
pub use super::write::SEAM_MAX_ANGLE;

/// Options of `torse fit`.
#[derive(Clone, Debug)]
pub struct PipelineOptions {
    /// spline degree k
    pub degree: usize,
    /// Euclidean tolerance in model units; `None` = [`crate::tolerance::DEFAULT_FIT_REL`]
    /// (2e-4) of the bounding-box diagonal
    pub tolerance: Option<f64>,
    /// input limits
    pub limits: ImportLimits,
    /// STEP reader options
    pub step: StepReadOptions,
    /// largest number of control planes per segment
    pub max_control_planes: usize,
    /// keep the curve of regression out of each segment's data region (§4.4)
    pub keep_cuspidal_edge_out: bool,
    /// wavelet level of detail of each fitted segment (§4.5 (a)); `None` = the fit itself
    pub lod: Option<usize>,
    /// when some pieces are refused, write the ones that fitted (status "partial")
    /// instead of refusing the whole input
    pub partial: bool,
    /// which files to write besides `report.json`
    pub outputs: Outputs,
    /// show the stage at work on a terminal (stderr; nothing when it is not one)
    pub progress: bool,
    /// the length unit of an input that has none (`--units`; OBJ is unitless)
    pub units: Option<LengthUnit>,
    /// the length unit of the results (`--output-units`): the model is converted
    /// to it as it is read; `None` keeps the input's
    pub output_units: Option<LengthUnit>,
    /// stock sheet `[W, H]` (model units) to nest the development's pieces on
    /// (`--sheet WxH`); `None`: one roughly square layout ([`crate::nest`])
    pub sheet: Option<[f64; 2]>,
}

/// The files `torse fit` writes besides `report.json` (always written): all by
/// default, or those named by `--outputs step,glb,obj,dxf,svg,html`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// `surface.step`
    pub step: bool,
    /// `surface.glb`
    pub glb: bool,
    /// `surface.obj`
    pub obj: bool,
    /// `development.dxf`
    pub dxf: bool,
    /// `development.svg`
    pub svg: bool,
    /// `report.html`
    pub html: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs { step: true, glb: true, obj: true, dxf: true, svg: true, html: true }
    }
}

impl Outputs {
    /// The names `--outputs` takes, in the order of the files.
    pub const NAMES: [&'static str; 6] = ["step", "glb", "obj", "dxf", "svg", "html"];

    /// Parses a comma-separated list of [`Outputs::NAMES`] (`all` for every one).
    ///
    /// # Errors
    /// A message naming an unknown entry, or an empty list.
    pub fn parse(list: &str) -> std::result::Result<Self, String> {
        let mut o = Outputs { step: false, glb: false, obj: false, dxf: false, svg: false, html: false };
        let mut any = false;
        for w in list.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            any = true;
            match w.to_ascii_lowercase().as_str() {
                "step" | "stp" => o.step = true,
                "glb" | "gltf" => o.glb = true,
                "obj" => o.obj = true,
                "dxf" => o.dxf = true,
                "svg" => o.svg = true,
                "html" => o.html = true,
                "all" => o = Outputs::default(),
                other => return Err(format!("unknown output '{other}' (choose from {}, or all; report.json is always written)", Outputs::NAMES.join(", "))),
            }
        }
        if any {
            Ok(o)
        } else {
            Err(format!("no outputs named (choose from {}, or all)", Outputs::NAMES.join(", ")))
        }
    }
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            degree: 3,
            tolerance: None,
            limits: ImportLimits::default(),
            step: StepReadOptions::default(),
            max_control_planes: 130,
            keep_cuspidal_edge_out: true,
            lod: None,
            partial: false,
            outputs: Outputs::default(),
            progress: false,
            units: None,
            output_units: None,
            sheet: None,
        }
    }
}

/// Why a fit that ends on the shared ruling of an inflection generator is not kept:
/// its trimmed surface folds (the Jacobian of the development changes sign: the
/// curve of regression crosses the part), or its area strays from the input
/// triangles' by more than 2 % (the spline wiggles between sparse data near the
/// turning slope, so the trim encloses surface the input does not have).
/// The development of a fitted segment over its trim, in world coordinates.
pub(crate) fn developed_in_trim(f: &FittedSegment) -> Result<crate::develop::Development> {
    use crate::develop::{DevelopOptions, Development, InFrame, Region};
    let surf = InFrame::new(f.surface().clone(), f.frame.rotation_to_world(), f.frame.origin)?;
    let (outer, holes) = f.trim_tx.split_first().ok_or_else(|| Error::Geometry("no trim".into()))?;
    Development::new(surf, Region::polygon(outer.clone(), holes.to_vec())?, DevelopOptions::default())
}

pub(crate) fn inflection_join_trouble(seg: &SegmentSamples, f: &FittedSegment) -> Option<String> {
    let d = match developed_in_trim(f) {
        Ok(d) => d,
        Err(e) => return Some(format!("the joined surface cannot be developed ({e})")),
    };
    if d.folds() {
        return Some("the joined surface folds over the part (its curve of regression crosses it)".into());
    }
    let mesh = triangles_area(seg);
    let (area, _) = d.area_3d(1e-9);
    ((area - mesh).abs() > 2e-2 * mesh).then(|| format!("the joined surface's trimmed area {area:.6e} is not the input's {mesh:.6e}"))
}

/// Why a curved fit is not kept although it met the tolerance: its trimmed surface
/// folds over the part (the development's Jacobian changes sign inside the trim), or
/// its trimmed area strays from the input triangles' by more than 10 % (a spline
/// with too little data bulges between the samples, so the trim encloses surface the
/// input does not have; facets, roughness and noise change the area by far less), or,
/// where its samples nearly all lie on its boundary, the trimmed surface leaves part of
/// the input's triangles farther than the tolerance ([`coverage_distance`]).
pub(crate) fn fit_trouble(seg: &SegmentSamples, f: &FittedSegment, tol: f64) -> Option<String> {
    let d = match developed_in_trim(f) {
        Ok(d) => d,
        Err(e) => return Some(format!("its fitted surface cannot be developed ({e})")),
    };
    if d.folds() {
        return Some("the fitted surface folds over the part (its curve of regression crosses the trim)".into());
    }
    let mesh = triangles_area(seg);
    let (area, _) = d.area_3d(1e-6);
    if (area - mesh).abs() > 0.1 * mesh {
        return Some(format!(
            "the fitted surface's trimmed area {area:.4e} is {:.2}x the input's {mesh:.4e}: it bulges where the data do not hold it (too few samples for a curved piece)",
            area / mesh
        ));
    }
    // (only where the samples do not hold the surface: a piece whose points nearly
    // all lie on its boundary, as on a hull whose every vertex is on an edge arc)
    let on_boundary: std::collections::HashSet<usize> = seg.boundary.iter().flatten().copied().collect();
    if (on_boundary.len() as f64) < COVERAGE_BOUNDARY_SHARE * seg.points.len() as f64 {
        return None;
    }
    let to_output = coverage_distance(seg, f, tol)?;
    (to_output > COVERAGE_SLACK * tol).then(|| {
        format!("the trimmed surface leaves part of the input uncovered (a point of its triangles lies {} from it)", crate::figures::figure(to_output))
    })
}

/// The distance a fitted piece's coverage check allows, as a multiple of the
/// tolerance: the points measured are the input triangles' centroids (on a faceted
/// mesh up to the facets' sagitta off a smooth surface through the vertices) against a
/// tessellation within an eighth of the tolerance of the fitted surface.
const COVERAGE_SLACK: f64 = 1.25;

/// The share of a piece's points on its boundary above which its samples do not hold
/// the surface between them, so that [`fit_trouble`] measures the coverage.
const COVERAGE_BOUNDARY_SHARE: f64 = 0.9;

/// Input triangles measured by [`coverage_distance`], evenly spread.
const COVERAGE_POINTS: usize = 4096;

/// How far the input triangles' centroids lie from a fitted piece as written (its
/// tessellation over the trim, within `tol / 8` of the surface). The samples' own
/// distances say nothing between the samples: on a faceted mesh whose vertices all
/// lie on its edges (an oloid's hull) a fit can meet every vertex while its trim
/// leaves part of the piece out. `None` where either side has no triangles.
pub(crate) fn coverage_distance(seg: &SegmentSamples, f: &FittedSegment, tol: f64) -> Option<f64> {
    use crate::mesh_distance::TriangleGrid;
    use rayon::prelude::*;
    let out = super::tessellation::fitted_surface_mesh(f, tol / 8.0);
    let output = TriangleGrid::new(&out.positions, &out.triangles)?;
    let centroid = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|v| seg.points.get(v as usize).copied());
        let (a, b, c) = (a?, b?, c?);
        Some([0, 1, 2].map(|i| (a[i] + b[i] + c[i]) / 3.0))
    };
    let n = seg.triangles.len();
    let picked: Vec<usize> = (0..n).step_by(n.div_ceil(COVERAGE_POINTS).max(1)).collect();
    Some(picked.par_iter().with_min_len(256).filter_map(|&i| centroid(&seg.triangles[i])).map(|p| output.distance(p)).reduce(|| 0.0, f64::max))
}

/// The area of a segment's input triangles.
pub(crate) fn triangles_area(seg: &SegmentSamples) -> f64 {
    seg.triangles
        .iter()
        .filter_map(|t| {
            let [p, q, r] = t.map(|v| seg.points.get(v as usize).copied());
            let (p, q, r) = (p?, q?, r?);
            Some(0.5 * norm3(cross3(sub3(q, p), sub3(r, p))))
        })
        .sum()
}

/// A planar strip of a twisted face lifted onto its samples: the outline, the holes
/// and their largest distance from the plane.
pub type LiftedStrip = (Vec<[f64; 3]>, Vec<Vec<[f64; 3]>>, f64);

/// What one segment became.
#[derive(Clone, Debug)]
pub enum SegmentResult {
    /// a planar face
    Planar {
        /// plane point
        origin: [f64; 3],
        /// unit normal
        normal: [f64; 3],
        /// outline (world), the boundary loop enclosing the most area
        outline: Vec<[f64; 3]>,
        /// the other boundary loops (world): holes in the face
        holes: Vec<Vec<[f64; 3]>>,
        /// max / rms distance of the samples from the plane
        deviation: (f64, f64),
        /// area of the outline
        area: f64,
        /// a strip of a twisted face ([`SegmentSamples::strip`]): the outline and
        /// holes at their samples, on the face's edges and rulings, and their largest
        /// distance from the plane
        lifted: Option<LiftedStrip>,
    },
    /// a fitted developable
    Curved(Box<FittedSegment>),
    /// a CAD face of a circular cylinder or cone, as it is
    Circular(Box<CircularResult>),
    /// a CAD face stored as a ruled developable patch, as it is
    RuledCad(Box<RuledCadResult>),
}

/// A CAD face stored as a ruled developable patch, converted as it is: the face,
/// and its samples' distances to it.
#[derive(Clone, Debug)]
pub struct RuledCadResult {
    /// the face
    pub face: crate::ruled_face::RuledCadFace,
    /// the samples' distances to the surface
    pub deviation: crate::fit::DeviationStats,
    /// each sample's distance to the faces as written, once measured
    pub written_deviation: Option<Vec<f64>>,
}

impl RuledCadResult {
    /// The result for a segment's samples.
    pub fn new(face: crate::ruled_face::RuledCadFace, points: &[[f64; 3]]) -> Self {
        use rayon::prelude::*;
        let d: Vec<f64> = points.par_iter().with_min_len(256).map(|p| face.distance(p)).collect();
        RuledCadResult { face, deviation: crate::fit::DeviationStats::of_distances(&d), written_deviation: Some(d) }
    }
}

/// A circular cylinder or cone face converted as it is: the face, and its samples'
/// distances to it.
#[derive(Clone, Debug)]
pub struct CircularResult {
    /// the face
    pub face: crate::circular::CircularFace,
    /// the samples' distances to the surface (they lie inside the face's loops)
    pub deviation: crate::fit::DeviationStats,
    /// each sample's distance to the faces as written, once measured
    pub written_deviation: Option<Vec<f64>>,
}

impl CircularResult {
    /// The result for a segment's samples.
    pub fn new(face: crate::circular::CircularFace, points: &[[f64; 3]]) -> Self {
        let d: Vec<f64> = points.iter().map(|p| face.surface.distance(p).abs()).collect();
        CircularResult { face, deviation: crate::fit::DeviationStats::of_distances(&d), written_deviation: Some(d) }
    }
}

/// The multiple of the estimated noise (an RMS) the default tolerance covers: the
/// largest of n Gaussian deviations is ≈ √(2 ln n) σ, 3.7σ for 10³ samples and 5.3σ
/// for 10⁶, and the local fits' residual under-reads σ by their degrees of freedom.
pub const NOISE_TOLERANCE_FACTOR: f64 = 5.0;

/// The largest noise-based tolerance, as a fraction of the diagonal: beyond it the
/// local fits' residual is the shape's own (coarse facets, a crumpled sheet), not
/// a scanner's noise.
pub const NOISE_TOLERANCE_MAX_REL: f64 = 5e-3;

/// The fit's first tolerance: the given one, else [`crate::tolerance::DEFAULT_FIT_REL`]
/// of the diagonal. (A refusal there that the estimated noise explains is fitted
/// again at [`NOISE_TOLERANCE_FACTOR`] times the noise, see [`run_fit`].)
pub fn fit_tolerance(given: Option<f64>, diag: f64) -> (f64, ToleranceSource) {
    match given {
        Some(t) => (t, ToleranceSource::Given),
        None => (crate::tolerance::DEFAULT_FIT_REL * diag, ToleranceSource::Diagonal),
    }
}

/// One try at a tolerance: the segments, their shared chains, their fits and the
/// notes for the report.
type Attempt = (Vec<SegmentSamples>, Vec<SharedChain>, FitPass, Vec<String>);

/// The curved fits of one segmentation, before the planar faces are fitted.
pub(crate) struct FitPass {
    pub(crate) joins: Vec<Vec<(usize, RulingJoin)>>,
    pub(crate) not_joined: Vec<(usize, String)>,
    pub(crate) slots: Vec<Option<SegmentResult>>,
    pub(crate) lines: Vec<Option<([f64; 3], [f64; 3])>>,
    /// segments no fit could take: (index, best deviation reached, why)
    pub(crate) refused: Vec<(usize, f64, String)>,
    pub(crate) failure: Option<Error>,
    pub(crate) joined_sides: Vec<u8>,
    pub(crate) needed: Vec<u8>,
    pub(crate) notes: Vec<String>,
    /// a refused CAD segment's exact normals cover an area of the sphere: it is
    /// curved in two directions, and no tolerance short of its size makes it developable
    pub(crate) curved_both_ways: bool,
}

/// Fits every curved segment (side by side), each ending on the ruling joins decided
/// beforehand, and checks each fit for folds.
fn fit_pass(segments: &[SegmentSamples], chains: &[SharedChain], opts: &PipelineOptions, tol: f64, exact_normals: bool, unit: &str) -> Result<FitPass> {
    let max_angle = if exact_normals { JOIN_MAX_ANGLE_CAD_DEG } else { JOIN_MAX_ANGLE_DEG };
    let RulingJoins { per_segment: joins, not_joined, inflection } = ruling_joins(segments, chains, max_angle);
    // chains both of whose sides end their fits on the shared ruling
    let mut joined_sides = vec![0u8; chains.len()];
    // curved sides per chain: a join holds when all of them end on the line
    let mut needed = vec![0u8; chains.len()];
    for (si, js) in joins.iter().enumerate() {
        for (ci, _) in js {
            if !segments[si].planar && !segments[si].is_exact() {
                needed[*ci] += 1;
            }
        }
    }
    let mut slots: Vec<Option<SegmentResult>> = vec![None; segments.len()];
    // the line each chain's curved fits end on (for a planar neighbour, the one its
    // curved side found)
    let mut lines: Vec<Option<([f64; 3], [f64; 3])>> = vec![None; chains.len()];
    let mut failure: Option<Error> = None;
    let mut notes: Vec<String> = Vec::new();
    // segments no fit could take: (index, best deviation reached, why)
    let mut refused: Vec<(usize, f64, String)> = Vec::new();
    let mut curved_both_ways = false;
    // curved segments first: a planar face snaps to the rulings they end on. Their
    // fits are independent (the joins are fixed beforehand): run side by side, so
    // that one fit's serial steps leave the other cores to the next; the outcomes
    // are then taken in segment order, as a loop over them would
    let fit_curved = |si: usize| -> (Result<FittedSegment>, Vec<String>) {
        let seg = &segments[si];
        let mut notes = Vec::new();
        let sopts = SegmentFitOptions {
            degree: opts.degree,
            tolerance: tol,
            max_control_planes: opts.max_control_planes,
            keep_cuspidal_edge_out: opts.keep_cuspidal_edge_out,
            lod: opts.lod,
            joins: joins[si].iter().map(|j| j.1.clone()).collect(),
            apex: seg.apex,
            ..Default::default()
        };
        let mut fitted = fit_segment(&seg.points, &seg.normals, Some(&seg.weights), &seg.boundary, &sopts);
        // a fit ending on an inflection generator is kept only if it does not fold;
        // else it is fitted again without those joins (keeping the others)
        let is_inflection = |k: &usize| joins[si].get(*k).is_some_and(|(ci, _)| inflection.binary_search(ci).is_ok());
        let mut sopts = sopts;
        let trouble = match &fitted {
            Ok(f) if f.joins.applied.iter().any(is_inflection) => inflection_join_trouble(seg, f),
            _ => None,
        };
        if let Some(why) = trouble {
            notes.push(format!("{}: not joined along its inflection generators: {why}; fitted without those joins", seg.name));
            // the joins kept keep their indices into `joins[si]` (the outcome's indices)
            let keep: Vec<usize> = (0..joins[si].len()).filter(|k| !is_inflection(k)).collect();
            sopts.joins = keep.iter().map(|&k| joins[si][k].1.clone()).collect();
            fitted = fit_segment(&seg.points, &seg.normals, Some(&seg.weights), &seg.boundary, &sopts).map(|mut f| {
                f.joins.applied = f.joins.applied.iter().map(|&k| keep[k]).collect();
                f.joins.skipped = f.joins.skipped.iter().map(|(k, w)| (keep[*k], w.clone())).collect();
                f
            });
        }
        if !sopts.joins.is_empty() && matches!(fitted, Err(Error::NotDevelopable { .. }) | Err(Error::Geometry(_))) {
            // the shared rulings cost more than the tolerance (or fit no frame): fit
            // this side on its own and say so
            let alone = SegmentFitOptions { joins: Vec::new(), ..sopts.clone() };
            let retry = fit_segment(&seg.points, &seg.normals, Some(&seg.weights), &seg.boundary, &alone);
            if retry.is_ok() {
                notes.push(format!(
                    "{}: fitted without its joins to neighbouring segments (joined, {})",
                    seg.name,
                    fitted.as_ref().err().map_or(String::new(), |e| e.to_string())
                ));
            }
            fitted = retry;
        }
        (fitted, notes)
    };
    // cylinder and cone faces as they are; the other curved segments fitted
    for (si, seg) in segments.iter().enumerate() {
        if let Some(face) = &seg.circular {
            slots[si] = Some(SegmentResult::Circular(Box::new(CircularResult::new((**face).clone(), &seg.points))));
        }
        if let Some(face) = &seg.ruled {
            slots[si] = Some(SegmentResult::RuledCad(Box::new(RuledCadResult::new((**face).clone(), &seg.points))));
        }
    }
    let curved: Vec<usize> = (0..segments.len()).filter(|&si| !segments[si].planar && !segments[si].is_exact()).collect();
    let outcomes: Vec<(Result<FittedSegment>, Vec<String>)> = {
        use rayon::prelude::*;
        curved.par_iter().with_max_len(1).map(|&si| fit_curved(si)).collect()
    };
    for (&si, (fitted, fit_notes)) in curved.iter().zip(outcomes) {
        let seg = &segments[si];
        notes.extend(fit_notes);
        // a fit that folds over its part (or whose trimmed area is not the input's) is
        // not a success, whatever its deviation: the piece is refused with the reason
        let fitted = match fitted {
            Ok(f) => match fit_trouble(seg, &f, tol) {
                Some(why) => {
                    let dev = f.deviation().max;
                    refused.push((si, dev, why.clone()));
                    // the message names the worst deviation; a fold within the
                    // tolerance is named only if nothing else failed
                    let worse = match &failure {
                        Some(Error::NotDevelopable { deviation: d, .. }) => dev > tol && dev > *d,
                        Some(_) => dev > tol,
                        None => true,
                    };
                    if worse {
                        failure = Some(if dev > tol {
                            Error::NotDevelopable {
                                tolerance: tol,
                                deviation: dev,
                                location: format!("{} around {}: {why}", seg.name, place(seg, unit)),
                                unit: unit.into(),
                            }
                        } else {
                            Error::Folds { location: seg.name.clone(), reason: why }
                        });
                    }
                    continue;
                }
                None => Ok(f),
            },
            Err(e) => Err(e),
        };
        match fitted {
            Ok(f) => {
                for (k, why) in &f.joins.skipped {
                    if let Some((ci, _)) = joins[si].get(*k) {
                        let c = &chains[*ci];
                        notes.push(format!("{}: not joined to segment {} along their shared ruling: {why}", seg.name, if c.a == si { c.b } else { c.a }));
                    }
                }
                for (k, line) in f.joins.applied.iter().zip(&f.joins.lines) {
                    if let Some((ci, _)) = joins[si].get(*k) {
                        joined_sides[*ci] += 1;
                        lines[*ci] = Some(*line);
                    }
                }
                slots[si] = Some(SegmentResult::Curved(Box::new(f)));
            }
            Err(Error::NotDevelopable { tolerance, deviation, location, .. }) => {
                // the fit's own words (data point, control planes) stay in the report;
                // the message says where in the model, and why in words
                let mut why = String::new();
                let facets = facet_sagitta(seg);
                // only when the facets account for the deviation met (noise does not)
                if facets > 0.5 * tolerance && facets > 0.25 * deviation {
                    why.push_str(&format!(
                        " (the mesh is coarse for this tolerance: its facets lie up to {} from a smooth surface through their vertices)",
                        crate::figures::length(facets, unit)
                    ));
                }
                // a CAD face's exact normals: the area their Gauss image covers is
                // ∫|K| dA, zero for a developable face (its normals lie on a curve)
                if exact_normals {
                    let g = gauss_image_area(seg);
                    if g > GAUSS_IMAGE_CURVED * 4.0 * std::f64::consts::PI {
                        curved_both_ways = true;
                        why.push_str(&format!(
                            " (curved in two directions: its normals cover {} sr, {} of a sphere's, where a developable surface's lie on a curve)",
                            crate::figures::figure(g),
                            crate::figures::figure(g / (4.0 * std::f64::consts::PI))
                        ));
                    }
                }
                if why.is_empty() {
                    why.push_str(" (no developable surface fits its samples within the tolerance)");
                }
                let location = format!("{location}{why}");
                refused.push((si, deviation, format!("not developable within {tolerance:.3e}: {location}")));
                // the message names the worst segment
                let worse = match &failure {
                    Some(Error::NotDevelopable { deviation: d, .. }) => deviation > *d,
                    _ => true,
                };
                if worse {
                    failure = Some(Error::NotDevelopable {
                        tolerance,
                        deviation,
                        location: format!("{} around {}{why}", seg.name, place(seg, unit)),
                        unit: unit.into(),
                    });
                }
            }
            Err(e) if is_refusal(&e) => {
                // no fit could be made (a degenerate measure, a singular system, a
                // configuration the representation cannot hold): the segment is refused
                let msg = match e {
                    Error::Geometry(m) => m,
                    other => other.to_string(),
                };
                refused.push((si, f64::INFINITY, msg.clone()));
                notes.push(format!("{}: {msg}", seg.name));
                failure = Some(Error::NotDevelopable {
                    tolerance: tol,
                    deviation: f64::INFINITY,
                    location: format!("{} around {}: {msg}", seg.name, place(seg, unit)),
                    unit: unit.into(),
                });
            }
            Err(e) => return Err(e),
        }
    }
    Ok(FitPass { joins, not_joined, slots, lines, refused, failure, joined_sides, needed, notes, curved_both_ways })
}

/// Runs the whole conversion: read `input`, segment, fit each segment to the
/// tolerance, and write `surface.step`, `surface.glb`, `surface.obj`,
/// `development.dxf`, `development.svg` and `report.json` into `outdir`.
///
/// When the tolerance cannot be met the run writes only `report.json` (status
/// "not developable") and returns [`Error::NotDevelopable`], [`Error::Folds`] naming the worst
/// deviation and where. A level of detail (`opts.lod`) keeps the coarse part of
/// each fit whatever it costs: when its deviation exceeds the tolerance the outputs
/// are written all the same, with status "over tolerance" and a note giving both.
///
/// The outputs are one [`OutputSet`](crate::io::atomic::OutputSet): written beside
/// what an earlier run left in `outdir` and swapped in together at the end, the
/// files of [`FIT_OUTPUTS`] this run did not write removed then (never the input
/// itself). A refusal's set is its report.json and report.html; a run that fails
/// on bad input or output, or is interrupted, leaves the folder as it was.
///
/// # Errors
/// Import errors (naming the file), [`Error::NotDevelopable`], [`Error::Folds`], output errors.
pub fn run_fit(input_path: &Path, outdir: &Path, opts: &PipelineOptions) -> Result<FitRunReport> {
    // the call's mistakes before any work: a tolerance that is no length, an input
    // that is not a model file, an output folder that cannot take files
    super::usage::check_tolerance(input_path, opts.tolerance)?;
    super::usage::check_input(input_path)?;
    super::usage::check_output_folder(outdir)?;
    let set = crate::io::atomic::OutputSet::begin(outdir, &FIT_OUTPUTS, Some(input_path))?;
    let result = fit_into(input_path, outdir, opts, &set);
    match &result {
        Ok(_) => set.commit()?,
        // a refusal is reported: its report replaces the earlier set
        Err(e) if is_refusal(e) && set.has("report.json") => set.commit()?,
        Err(_) => drop(set),
    }
    result
}

/// [`run_fit`] once the call is checked, writing into the open `set`.
fn fit_into(input_path: &Path, outdir: &Path, opts: &PipelineOptions, set: &crate::io::atomic::OutputSet) -> Result<FitRunReport> {
    let name = input_path.file_name().map_or_else(|| input_path.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut sw = Stopwatch::with_progress(opts.progress, &format!("torse fit {name}"));
    let step = StepReadOptions { unit: opts.output_units.or(opts.step.unit), ..opts.step };
    let input = super::import::apply_units(read_any(input_path, &opts.limits, &step)?, opts.units, opts.output_units)?;
    sw.lap("read");
    match fit_model(&input, opts, &mut sw)? {
        Outcome::Refused { diag, tol, notes, error } => refuse_whole(&input, outdir, diag, tol, notes, &[], &[], sw, error),
        Outcome::NotDevelopable { model, refused, error } => {
            std::fs::create_dir_all(outdir).map_err(|e| Error::Output { path: outdir.to_path_buf(), reason: e.to_string() })?;
            let FittedModel { segments, results, mut report, .. } = model;
            report.timings = sw.laps;
            report.validation = super::validation::checks(&input, &segments, &report.segments);
            let failed_segments: Vec<(usize, String)> = refused.iter().map(|(i, _, why)| (*i, why.clone())).collect();
            let html = super::report_view::report_input(&report, &segments, &results, &failed_segments, None);
            if opts.outputs.html {
                crate::report_html::write_report_html(&outdir.join("report.html"), &html)?;
            }
            write_json(&outdir.join("report.json"), &report)?;
            Err(error)
        }
        Outcome::Fitted(model) => {
            std::fs::create_dir_all(outdir).map_err(|e| Error::Output { path: outdir.to_path_buf(), reason: e.to_string() })?;
            let FittedModel { diag, tolerance: tol, segments, chains, joined_lines, results, mut report, .. } = model;
            match write_outputs(&input, outdir, &segments, &chains, &joined_lines, &results, &mut report, &mut sw, opts.outputs, opts.sheet) {
                Ok(()) => Ok(report),
                Err(e) if is_refusal(&e) => {
                    // no half-written output: what was staged goes, the refusal is reported
                    set.discard();
                    let notes = std::mem::take(&mut report.notes);
                    refuse_whole(&input, outdir, diag, tol, notes, &segments, &results, sw, e)
                }
                Err(e) => Err(e),
            }
        }
    }
}

/// Largest tolerance a refusal suggests, relative to the model's diagonal: beyond
/// 1 % the "fit" is a sketch of the shape, not a conversion of it.
const LOOSER_TOLERANCE_MAX_REL: f64 = 1e-2;

/// The whole fit of an input, before anything is written: what [`fit_into`] writes and
/// [`super::model::fit`] returns.
pub(crate) fn fit_model<'a>(input: &'a Input, opts: &PipelineOptions, sw: &mut Stopwatch) -> Result<Outcome<'a>> {
    // a sheet-metal part fitted face by face unrolls each skin and edge face on its
    // own: the report says what --sheet-metal would do instead
    let sheet_hint = sheet_metal_hint(input);
    let diag = input.mesh.bbox_diagonal();
    if !(diag > 0.0) || !diag.is_finite() {
        return Err(Error::Input { path: input.path.clone(), reason: "the model has no extent".into() });
    }
    let mut notes = input.notes.clone();
    let (mut tol, mut tolerance_source) = fit_tolerance(opts.tolerance, diag);
    // a stage that fails on the geometry (not on the file) is a refusal with its reports
    let (mesh, est) = match estimated(input, &mut notes, &mut *sw) {
        Ok(x) => x,
        Err(e) if is_refusal(&e) => {
            return Ok(Outcome::Refused { diag, tol, notes, error: e });
        }
        Err(e) => return Err(e),
    };
    // CAD faces carry no noise (their residuals measure the sampling, not the data)
    let noise = if input.exact_normals { 0.0 } else { est.summary.noise_level };
    let attempt = |tol: f64, sw: &mut Stopwatch| -> Result<Attempt> {
        let mut notes = Vec::new();
        let seg_opts = crate::segment::SegmentOptions { facet_tol: Some(tol), ..Default::default() };
        let (front, segments, chains) = segmented(input, &mesh, &est, &seg_opts, tol, &mut notes, sw)?;
        let pass = fit_pass(&segments, &chains, opts, tol, input.exact_normals, input.unit.short_name())?;
        // (not for CAD faces: their sampled triangles have no angle defect because the
        // faces are developable, and facets of a cone would stand in for the cone)
        if input.exact_normals {
            return Ok((segments, chains, pass, notes));
        }
        // curved pieces that no fit could take (or whose fit folds) over a region that
        // is a flat polyhedron (no angle defect at its interior vertices: a coarse
        // prism's band, a faceted rim) are that polyhedron's planar facets: segment
        // them again as such
        // planar segments whose points stray beyond the tolerance from their plane (a
        // plane grown across a gentle fold) are candidates too
        let mut candidates = pass.refused.clone();
        for (si, seg) in segments.iter().enumerate() {
            if seg.planar {
                let (c, n) = plane_of(seg);
                let dev = seg.points.iter().map(|p| dot3(sub3(p, c), n).abs()).fold(0.0, f64::max);
                if dev > tol {
                    candidates.push((si, dev, String::new()));
                }
            }
        }
        let Some((mask, pieces)) = flat_polyhedron_mask(&front, &candidates) else {
            return Ok((segments, chains, pass, notes));
        };
        // first as cone fans where the triangles fan out from corners of the mesh
        // (a square-to-round transition: a cone through each corner, planar
        // triangles between), the rest as facets; kept if every piece fits
        // (over the curved pieces that fitted too: a fan may have been cut between
        // pieces that fitted and pieces that did not)
        let curved: Vec<bool> =
            (0..mask.len()).map(|t| mask[t] || front.seg.segment_of_triangle.get(t).is_some_and(|&s| !front.seg.segments[s as usize].is_planar())).collect();
        if let Some((apex_of, fans)) = cone_fans(&front, &curved, FAN_APEX_NEAR * tol) {
            let facets: Vec<bool> = mask.iter().zip(apex_of.iter()).map(|(&m, &a)| m && a == u32::MAX).collect();
            let by_fans = crate::segment::SegmentOptions {
                facet_triangles: Some(std::sync::Arc::new(facets)),
                fan_apex: Some(std::sync::Arc::new(apex_of.clone())),
                facet_tol: Some(FACET_COPLANAR_REL * diag),
                ..seg_opts.clone()
            };
            let fan_front = Front { seg: crate::segment::segment(&mesh, &est, &by_fans)?, mesh: front.mesh, est: front.est };
            let mut renotes = Vec::new();
            let (mut fan_segments, fan_chains) = samples_of(input, &fan_front, tol, &mut renotes);
            let cones = with_fan_apexes(&fan_front, &apex_of, &mut fan_segments);
            let fan_pass = fit_pass(&fan_segments, &fan_chains, opts, tol, input.exact_normals, input.unit.short_name())?;
            if fan_pass.failure.is_none() && fan_pass.refused.is_empty() && cones > 0 {
                notes.push(format!(
                    "{pieces} piece(s) that no fit could take within the tolerance without folding are {fans} cone fan(s) through corners of the mesh and planar triangles between them: fitted as cones through their apexes ({cones} piece(s))"
                ));
                notes.extend(renotes.into_iter().map(|n| format!("after splitting into cone fans, {n}")));
                return Ok((fan_segments, fan_chains, fan_pass, notes));
            }
            let why = fan_pass.refused.first().map_or_else(String::new, |r| format!(": {}", r.2));
            notes.push(format!("{fans} cone fan(s) through corners of the mesh did not all fit as cones{why}"));
        }
        // the facets in their own planes (coplanar ones merged to rounding): facets
        // merged within the tolerance would be projected onto a plane each, and
        // neighbours' shared edges would come out of different lengths in the net
        let again = crate::segment::SegmentOptions { facet_triangles: Some(std::sync::Arc::new(mask)), facet_tol: Some(FACET_COPLANAR_REL * diag), ..seg_opts };
        let front = Front { seg: crate::segment::segment(&mesh, &est, &again)?, ..front };
        let mut renotes = Vec::new();
        let (segments, chains) = samples_of(input, &front, tol, &mut renotes);
        let pass = fit_pass(&segments, &chains, opts, tol, input.exact_normals, input.unit.short_name())?;
        notes.push(format!(
            "{pieces} piece(s) that no fit could take within the tolerance without folding lie on a flat polyhedron (no angle defect at their inner vertices): written as its planar facets"
        ));
        notes.extend(renotes.into_iter().map(|n| format!("after splitting into facets, {n}")));
        Ok((segments, chains, pass, notes))
    };
    let (mut segments, mut chains, mut pass, mut tried_notes) = match attempt(tol, &mut *sw) {
        Ok(x) => x,
        Err(e) if is_refusal(&e) => {
            return Ok(Outcome::Refused { diag, tol, notes, error: e });
        }
        Err(e) => return Err(e),
    };
    // a refusal at the default tolerance that the input's noise explains: fitted again
    // at a multiple of the noise (a scan), up to a bound beyond which the "noise" is
    // the shape itself (coarse facets, a crumpled sheet)
    let by_noise = NOISE_TOLERANCE_FACTOR * noise;
    if pass.failure.is_some() && tolerance_source == ToleranceSource::Diagonal && by_noise > tol && by_noise <= NOISE_TOLERANCE_MAX_REL * diag {
        match attempt(by_noise, &mut *sw) {
            Ok(retry) => {
                notes.push(format!(
                    "the mesh is noisy (estimated noise {noise:.3e}, the median residual of the local fits): not developable within the default tolerance {tol:.3e} ({} of the diagonal), so fitted within {NOISE_TOLERANCE_FACTOR} times the noise, {by_noise:.3e}; give --tolerance to choose another",
                    crate::tolerance::DEFAULT_FIT_REL
                ));
                (segments, chains, pass, tried_notes) = retry;
                tol = by_noise;
                tolerance_source = ToleranceSource::Noise;
            }
            Err(e) if is_refusal(&e) => {
                notes.push(format!("fitting again within {NOISE_TOLERANCE_FACTOR} times the estimated noise ({by_noise:.3e}) failed: {e}"))
            }
            Err(e) => return Err(e),
        }
    }
    // a refusal that a looser tolerance would pass says which one, measured: the
    // figure is fitted again, curved and planar pieces alike
    fit_planes(input, &segments, &mut pass, tol)?;
    let looser = match &pass.failure {
        Some(Error::NotDevelopable { deviation, .. }) if deviation.is_finite() && !pass.curved_both_ways && input.non_developable_faces().is_none() => {
            let candidate = round_up(1.2 * deviation, 2);
            (candidate <= LOOSER_TOLERANCE_MAX_REL * diag && candidate > tol).then(|| attempt(candidate, &mut *sw).ok()).flatten().and_then(
                |(segs, _, mut p, _)| {
                    fit_planes(input, &segs, &mut p, candidate).ok()?;
                    (p.failure.is_none() && p.refused.is_empty()).then_some(candidate)
                },
            )
        }
        _ => None,
    };
    notes.append(&mut tried_notes);
    notes.append(&mut pass.notes);
    let FitPass { joins, not_joined, slots, lines, refused, mut failure, joined_sides, needed, .. } = pass;
    let holds = |ci: usize| needed[ci] > 0 && joined_sides[ci] == needed[ci];
    if let (Some(c), Some(Error::NotDevelopable { location, .. })) = (looser, &mut failure) {
        let u = input.unit.short_name();
        location.push_str(&format!("; it fits within {} (fitted again to check: `--tolerance {}`)", crate::figures::length(c, u), crate::figures::figure(c)));
        notes.push(format!("fitted again within {}: every piece fits (the tolerance that would pass)", crate::figures::length(c, u)));
    }
    let mut results: Vec<SegmentResult> = slots.into_iter().flatten().collect();
    // the deviation the report states is to the faces as written (trimmed); the
    // results then pair with the segments one to one
    if refused.is_empty() {
        super::trimmed::measure_to_trimmed_faces(&segments, &mut results, 4.0 * tol, input.cad.is_some());
    } else if opts.partial {
        let kept: Vec<SegmentSamples> = segments.iter().enumerate().filter(|(i, _)| !refused.iter().any(|r| r.0 == *i)).map(|(_, s)| s.clone()).collect();
        super::trimmed::measure_to_trimmed_faces(&kept, &mut results, 4.0 * tol, input.cad.is_some());
    }
    sw.lap("fit");
    let mut report = build_report(input, diag, tol, &segments, &results, &refused, notes, failure.is_some());
    report.tolerance_source = tolerance_source;
    report.noise_estimate = noise;
    if let Some(h) = &sheet_hint {
        report.notes.push(format!(
            "the model looks like sheet metal ({} solid(s) of thickness {}, {} bend(s)): torse fit --sheet-metal develops its neutral surface with bend allowances, one pattern per part, instead of each face on its own",
            h.thickness.len(),
            distinct_figures(&h.thickness),
            h.bends
        ));
    }
    report.sheet_metal = sheet_hint;
    let mut exact_lines: Vec<Option<([f64; 3], [f64; 3])>> = vec![None; chains.len()];
    for (si, js) in joins.iter().enumerate() {
        for (ci, j) in js {
            let c = &chains[*ci];
            if c.a == si {
                // a CAD cylinder or cone meets its planar or circular neighbour along
                // the input's own edge: joined as the input is
                let exact = |k: usize| segments[k].is_exact();
                let exact_join = (exact(c.a) || exact(c.b)) && (exact(c.a) || segments[c.a].planar) && (exact(c.b) || segments[c.b].planar);
                let joined = holds(*ci) || exact_join;
                let (p, q) = lines[*ci].unwrap_or((j.p, j.q));
                if holds(*ci) {
                    exact_lines[*ci] = Some((p, q));
                }
                let reason = (!joined).then(|| "a fit could not end on it within the tolerance, or folded there (see notes)".to_string());
                report.ruling_joins.push(RulingJoinReport { segments: (c.a, c.b), line: (p, q), joined, reason });
            }
        }
    }
    for (ci, why) in &not_joined {
        let c = &chains[*ci];
        let line = (c.points[0], c.points[c.points.len() - 1]);
        report.ruling_joins.push(RulingJoinReport { segments: (c.a, c.b), line, joined: false, reason: Some(why.clone()) });
    }
    report.ruling_joins.sort_by_key(|j| j.segments);
    sw.lap("report");
    if failure.is_some() && opts.partial && !results.is_empty() {
        // the pieces that fitted, alone: segments re-indexed, chains kept where both
        // sides fitted; the refused ones stay listed in the report with their reason
        let kept: Vec<usize> = (0..segments.len()).filter(|i| !refused.iter().any(|r| r.0 == *i)).collect();
        let mut new_index = vec![usize::MAX; segments.len()];
        for (k, &i) in kept.iter().enumerate() {
            new_index[i] = k;
        }
        let kept_segments: Vec<SegmentSamples> = kept.iter().map(|&i| segments[i].clone()).collect();
        let (mut kept_chains, mut kept_lines) = (Vec::new(), Vec::new());
        for (c, line) in chains.iter().zip(&exact_lines) {
            if new_index[c.a] != usize::MAX && new_index[c.b] != usize::MAX {
                kept_chains.push(SharedChain { a: new_index[c.a], b: new_index[c.b], ..c.clone() });
                kept_lines.push(*line);
            }
        }
        report.status = "partial".into();
        report.notes.push(format!(
            "partial result: {} of {} pieces written; refused: {}",
            kept.len(),
            segments.len(),
            refused.iter().map(|(i, d, _)| format!("{} (deviation {d:.3e})", segments[*i].name)).collect::<Vec<_>>().join(", ")
        ));
        return Ok(Outcome::Fitted(FittedModel {
            input,
            diag,
            tolerance: tol,
            segments: kept_segments,
            chains: kept_chains,
            joined_lines: kept_lines,
            results,
            report,
        }));
    }
    if let Some(mut err) = failure {
        report.status = "not developable".into();
        // the faces that cannot be developable at all come first
        if let Some(why) = input.non_developable_faces() {
            report.notes.insert(0, why.clone());
            if let Error::NotDevelopable { location, .. } = &mut err {
                *location = format!("{why}; worst segment {location}");
            }
        }
        // a sheet-metal part refused face by face: say what unfolds it
        if let Some(h) = &report.sheet_metal {
            let hint = format!(
                "; it looks like sheet metal (thickness {} {}, {} bend(s)): `torse fit INPUT -o DIR --sheet-metal` unfolds its neutral surface, thickness faces only bounding it",
                distinct_figures(&h.thickness),
                report.units,
                h.bends
            );
            match &mut err {
                Error::NotDevelopable { location, .. } => location.push_str(&hint),
                Error::Folds { reason, .. } => reason.push_str(&hint),
                _ => {}
            }
        }
        let model = FittedModel { input, diag, tolerance: tol, segments, chains, joined_lines: exact_lines, results, report };
        return Ok(Outcome::NotDevelopable { model, refused, error: err });
    }
    // CAD input: the faces' boundary edges against the faces written
    // CAD input: the faces' boundary edges against the faces written
    if let Some((d, at)) = input.cad.as_ref().and_then(|cad| super::trimmed::cad_boundary_deviation(cad, &segments, &results, 4.0 * tol)) {
        if d > report.max_deviation {
            report.max_deviation = d;
            report.notes.push(format!("the input's face boundaries lie up to {d:e} from the faces written (at {at:?}): the maximum deviation"));
        }
    }
    // and along the edges a cylinder or cone shares with a neighbour, the neighbour's
    // distance from the edge (the cubic through the edge's samples): a planar face
    // written as a polygon cuts the chords of a curved edge, and the input between
    // chord and edge lies up to half that gap from the faces written
    if let Some((gap, at)) = super::trimmed::circular_edge_gaps(&segments, &results, 4.0 * tol) {
        let d = 0.5 * gap;
        if d > report.max_deviation {
            report.max_deviation = d;
            report.notes.push(format!(
                "a neighbour of a cylinder or cone is written up to {gap:e} from their shared curved edge (at {at:?}; a polygon's chords): the input between them lies up to {d:e} from the faces written, the maximum deviation"
            ));
        }
    }
    if report.max_deviation > tol {
        report.status = "over tolerance".into();
        let why = match opts.lod {
            Some(l) => format!("level of detail {l}"),
            None => "the faces written".into(),
        };
        report.notes.push(format!("{why}: max deviation {:e} exceeds the tolerance {tol:e}", report.max_deviation));
    }
    Ok(Outcome::Fitted(FittedModel { input, diag, tolerance: tol, segments, chains, joined_lines: exact_lines, results, report }))
}

/// `x` rounded up to `digits` significant digits (0.01274 → 0.013 at 2).
pub(crate) fn round_up(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let step = 10f64.powi(x.log10().floor() as i32 - digits + 1);
    let r = (x / step).ceil() * step;
    // (the product may fall a rounding short of x)
    if r < x {
        r + step
    } else {
        r
    }
}

/// Where a segment is, in words for a message: the centre of its samples' bounding
/// box in model coordinates ("(12.5, -3, 0.25) mm").
pub(crate) fn place(seg: &SegmentSamples, unit: &str) -> String {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &seg.points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !lo[0].is_finite() {
        return "no samples".into();
    }
    crate::figures::point([0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])), unit)
}

/// Whether an error of a stage after reading is a refusal of the input (every error
/// but bad input and failed output: the geometry could not be converted).
pub(crate) fn is_refusal(e: &Error) -> bool {
    !matches!(e, Error::Input { .. } | Error::Output { .. })
}

/// The names of the files [`run_fit`] writes into its output folder.
pub const FIT_OUTPUTS: [&str; 7] = ["surface.step", "surface.glb", "surface.obj", "development.dxf", "development.svg", "report.html", "report.json"];
