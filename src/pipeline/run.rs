//! `torse fit`: from a file to developable patches, their development and a report.
use super::facets::{cone_fans, flat_polyhedron_mask, with_fan_apexes, FACET_COPLANAR_REL, FAN_APEX_NEAR};
use super::import::{read_any, Input};
use super::segment_fit::{fit_segment, FittedSegment, LocalFrame, RulingJoin, SegmentFitOptions};
use super::strips::twisted_face_strips;
use crate::dual::{cross3, dot3, norm3, sub3};
use crate::error::{Error, Result};
use crate::io::limits::ImportLimits;
use crate::io::step_in::StepReadOptions;
use crate::io::step_out::StepFace;
use crate::mesh::{LengthUnit, Mesh};
use std::path::{Path, PathBuf};

/// One segment's samples, handed from segmentation to the fit.
#[derive(Clone, Debug)]
pub struct SegmentSamples {
    /// a name for reports (part / face / segment index)
    pub name: String,
    /// planar (one tangent plane) or curved
    pub planar: bool,
    /// sample points (world)
    pub points: Vec<[f64; 3]>,
    /// unit normals at the samples
    pub normals: Vec<[f64; 3]>,
    /// weights (vertex areas)
    pub weights: Vec<f64>,
    /// triangles over the samples
    pub triangles: Vec<[u32; 3]>,
    /// boundary loops as indices into `points`, outer first
    pub boundary: Vec<Vec<usize>>,
    /// index of each sample in the input mesh
    pub source_vertex: Vec<u32>,
    /// a whole CAD face of a circular cylinder or cone, converted as it is (no fit)
    pub circular: Option<Box<crate::circular::CircularFace>>,
    /// a whole CAD face stored as a ruled developable patch, converted as it is (no fit)
    pub ruled: Option<Box<crate::ruled_face::RuledCadFace>>,
    /// a strip of a twisted ruled CAD face ([`super::strips::twisted_face_strips`]): planar within
    /// the tolerance, its outline on the face's own edges and on rulings; written
    /// through those points ([`crate::io::step_out::StepFace::TolerantPlanar`]) so that
    /// it shares its edges with its neighbours. The outline: runs of the face's loop
    /// between the cuts, joined across by straight lines between two samples
    /// ([`super::strips::strip_outlines`]); empty where the loop could not be cut so (the strip's
    /// triangles then give it).
    pub strip: Option<Vec<[f64; 3]>>,
    /// the apex of a cone fan (a corner of the data that all the piece's rulings run
    /// through, [`super::facets::cone_fans`]): fitted as a cone through it
    /// ([`SegmentFitOptions::apex`])
    pub apex: Option<[f64; 3]>,
}

impl SegmentSamples {
    /// Whether the segment is a CAD face converted as it is (circular or ruled).
    pub fn is_exact(&self) -> bool {
        self.circular.is_some() || self.ruled.is_some()
    }
}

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
    pub frame: Option<LocalFrame>,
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

/// Lengths to 4 significant digits, each distinct figure once (three solids of one
/// thickness: "0.002286").
pub fn distinct_figures(values: &[f64]) -> String {
    let mut out: Vec<String> = Vec::new();
    for v in values {
        let s = crate::figures::figure(*v);
        if !out.contains(&s) {
            out.push(s);
        }
    }
    out.join(", ")
}

/// Whether every solid of a CAD model is a sheet-metal part with at least one bend
/// ([`crate::sheet::analyse_solid`]).
fn sheet_metal_hint(input: &Input) -> Option<SheetMetalHint> {
    let cad = input.cad.as_ref()?;
    let opts = crate::sheet::SheetOptions::default();
    let mut hint = SheetMetalHint { thickness: Vec::new(), bends: 0 };
    for s in crate::sheet::solids(cad) {
        let sh = crate::sheet::analyse_solid(cad, s, &opts).ok()?;
        hint.thickness.push(sh.thickness);
        hint.bends += sh.bends.len();
    }
    (hint.bends > 0).then_some(hint)
}

/// The report written as `report.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FitRunReport {
    /// "ok", "not developable", "partial" (`--partial`), or "over tolerance" (a
    /// `--lod` level coarser than the tolerance allows, or CAD faces whose written
    /// trims stray beyond it: written, its deviation reported, see [`run_fit`])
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
    pub validation: Vec<super::validation::ValidationCheck>,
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

/// Collects [`StageTime`]s: each `lap` closes the stage begun at the previous one.
#[derive(Debug)]
struct Stopwatch {
    last: std::time::Instant,
    laps: Vec<StageTime>,
    /// the spinner on a terminal, told each next stage
    progress: crate::progress::Progress,
}

/// What a run does after each timed stage, for the progress line.
fn next_activity(done: &str) -> &'static str {
    match done {
        "read" => "welding and estimating tangent planes and rulings",
        "weld" => "estimating tangent planes and rulings",
        "estimate" => "segmenting at creases and inflection generators",
        "segment" => "collecting the segments' samples",
        "samples" => "fitting developable surfaces",
        "fit" => "writing the report",
        "report" => "developing and writing surface.step",
        "develop" | "tessellate" => "writing the files",
        _ => "working",
    }
}

impl Stopwatch {
    fn new() -> Self {
        Self { last: std::time::Instant::now(), laps: Vec::new(), progress: crate::progress::Progress::hidden() }
    }
    /// A stopwatch that shows each stage on a terminal (see [`crate::progress`]).
    fn with_progress(enabled: bool, what: &str) -> Self {
        let progress = crate::progress::Progress::new(enabled, what);
        progress.stage("reading the input");
        Self { last: std::time::Instant::now(), laps: Vec::new(), progress }
    }
    /// Starts the next stage now (after stages timed on their own).
    fn restart(&mut self) {
        self.last = std::time::Instant::now();
    }
    fn lap(&mut self, stage: &str) {
        let now = std::time::Instant::now();
        self.laps.push(StageTime { stage: stage.into(), seconds: (now - self.last).as_secs_f64() });
        self.last = now;
        self.progress.stage(next_activity(stage));
    }
}

/// Area-weighted vertex normals and vertex areas (a third of each incident triangle).
pub fn vertex_normals_and_areas(mesh: &Mesh) -> (Vec<[f64; 3]>, Vec<f64>) {
    let mut n = vec![[0.0; 3]; mesh.positions.len()];
    let mut a = vec![0.0; mesh.positions.len()];
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let c = cross3(&sub3(&p[1], &p[0]), &sub3(&p[2], &p[0]));
        let area = 0.5 * norm3(&c);
        for &i in t {
            for k in 0..3 {
                n[i as usize][k] += c[k];
            }
            a[i as usize] += area / 3.0;
        }
    }
    for v in n.iter_mut() {
        let l = norm3(v);
        if l > 0.0 {
            *v = v.map(|x| x / l);
        }
    }
    (n, a)
}

/// Boundary loops of a triangle set: edges used by one triangle, chained.
pub fn boundary_loops(triangles: &[[u32; 3]]) -> Vec<Vec<usize>> {
    use std::collections::HashMap;
    let mut count: HashMap<(u32, u32), i32> = HashMap::new();
    for t in triangles {
        for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let key = (e.0.min(e.1), e.0.max(e.1));
            *count.entry(key).or_insert(0) += 1;
        }
    }
    // directed boundary edges keep the triangles' orientation
    let mut next: HashMap<u32, u32> = HashMap::new();
    for t in triangles {
        for e in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            if count.get(&(e.0.min(e.1), e.0.max(e.1))) == Some(&1) {
                next.insert(e.0, e.1);
            }
        }
    }
    let mut loops = Vec::new();
    let mut keys: Vec<u32> = next.keys().copied().collect();
    keys.sort_unstable();
    let mut used = std::collections::HashSet::new();
    for start in keys {
        if used.contains(&start) {
            continue;
        }
        let mut lp = vec![start as usize];
        used.insert(start);
        let mut cur = start;
        while let Some(&nx) = next.get(&cur) {
            if nx == start || used.contains(&nx) {
                break;
            }
            used.insert(nx);
            lp.push(nx as usize);
            cur = nx;
        }
        if lp.len() >= 3 {
            loops.push(lp);
        }
    }
    loops.sort_by_key(|l| std::cmp::Reverse(l.len()));
    loops
}

/// Splits a mesh into one segment per part (object / primitive / CAD face), each
/// classified planar when all its normals agree to `planar_angle`.
pub fn segments_by_part(input: &Input, planar_angle: f64) -> Vec<SegmentSamples> {
    let mesh = &input.mesh;
    let (est_n, areas) = vertex_normals_and_areas(mesh);
    let normals = if input.exact_normals { mesh.normals.clone().unwrap_or(est_n) } else { est_n };
    let nparts = mesh.part_of_triangle.iter().copied().max().map_or(1, |m| m as usize + 1);
    let mut out = Vec::new();
    for part in 0..nparts {
        let tris: Vec<[u32; 3]> = mesh.triangles.iter().zip(&mesh.part_of_triangle).filter(|(_, p)| **p as usize == part).map(|(t, _)| *t).collect();
        if tris.is_empty() {
            continue;
        }
        let mut map = std::collections::HashMap::new();
        let mut src = Vec::new();
        let local: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| {
                t.map(|v| {
                    *map.entry(v).or_insert_with(|| {
                        src.push(v);
                        (src.len() - 1) as u32
                    })
                })
            })
            .collect();
        let points: Vec<[f64; 3]> = src.iter().map(|&v| mesh.positions[v as usize]).collect();
        let nn: Vec<[f64; 3]> = src.iter().map(|&v| normals[v as usize]).collect();
        let w: Vec<f64> = src.iter().map(|&v| areas[v as usize].max(1e-300)).collect();
        let mean = nn.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
        let ml = norm3(&mean).max(1e-300);
        let mean = mean.map(|v| v / ml);
        let planar = nn.iter().all(|n| dot3(n, &mean) >= planar_angle.cos());
        let boundary = boundary_loops(&local);
        let name = mesh.part_names.get(part).cloned().unwrap_or_else(|| format!("part {part}"));
        out.push(SegmentSamples {
            name,
            planar,
            points,
            normals: nn,
            weights: w,
            triangles: local,
            boundary,
            source_vertex: src,
            circular: None,
            ruled: None,
            strip: None,
            apex: None,
        });
    }
    out
}

/// Segments from the estimator and segmenter ([`crate::estimate`], [`crate::segment`]):
/// vertices are welded (meshes from glTF or STL-like sources split them at seams),
/// normals come from neighbourhood plane fits, or are the exact CAD normals for
/// STEP input, and the mesh is split into planar faces and curved pieces at sharp
/// edges, inflection generators and where normals leave the cone of half-angle γ₀.
/// Returns the segments and the shared chains between them (for the development).
pub fn segments_estimated(input: &Input, notes: &mut Vec<String>) -> Result<(Vec<SegmentSamples>, Vec<SharedChain>)> {
    segments_estimated_timed(input, &crate::segment::SegmentOptions::default(), notes, &mut Stopwatch::new())
}

/// What the estimation and segmentation of `torse fit` worked on: the welded mesh,
/// its estimates and its segmentation (kept so that a region can be segmented again).
pub(super) struct Front<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) est: &'a crate::estimate::Estimates,
    pub(super) seg: crate::segment::Segmentation,
}

fn segments_estimated_timed(
    input: &Input,
    seg_opts: &crate::segment::SegmentOptions,
    notes: &mut Vec<String>,
    sw: &mut Stopwatch,
) -> Result<(Vec<SegmentSamples>, Vec<SharedChain>)> {
    let (mesh, est) = estimated(input, notes, sw)?;
    let tol = fit_tolerance(None, input.mesh.bbox_diagonal()).0;
    let (_, out, chains) = segmented(input, &mesh, &est, seg_opts, tol, notes, sw)?;
    Ok((out, chains))
}

/// The segmentation of an estimated mesh, and its segments' samples.
fn segmented<'a>(
    input: &Input,
    mesh: &'a Mesh,
    est: &'a crate::estimate::Estimates,
    seg_opts: &crate::segment::SegmentOptions,
    tol: f64,
    notes: &mut Vec<String>,
    sw: &mut Stopwatch,
) -> Result<(Front<'a>, Vec<SegmentSamples>, Vec<SharedChain>)> {
    let seg = crate::segment::segment(mesh, est, seg_opts)?;
    sw.lap("segment");
    let front = Front { mesh, est, seg };
    let (out, chains) = samples_of(input, &front, tol, notes);
    sw.lap("samples");
    Ok((front, out, chains))
}

/// The welded mesh (CAD faces stay apart) and its estimates.
fn estimated(input: &Input, notes: &mut Vec<String>, sw: &mut Stopwatch) -> Result<(Mesh, crate::estimate::Estimates)> {
    use crate::estimate::{estimate, weld, EstimateOptions, WELD_REL_TOL};
    let diag = input.mesh.bbox_diagonal();
    let mesh = if input.exact_normals {
        // CAD faces stay apart (their edges are where the exact normals jump)
        input.mesh.clone()
    } else {
        let (m, st) = weld(&input.mesh, WELD_REL_TOL * diag);
        if st.merged_vertices > 0 || st.degenerate_triangles > 0 || st.duplicate_triangles > 0 {
            notes.push(format!(
                "welded {} vertices, dropped {} degenerate and {} duplicate triangles",
                st.merged_vertices, st.degenerate_triangles, st.duplicate_triangles
            ));
        }
        if m.triangles.is_empty() {
            // every triangle had zero area or repeated another: nothing for the estimator
            return Err(Error::Input {
                path: input.path.clone(),
                reason: format!("all {} triangles have zero area or repeat another triangle", input.mesh.triangles.len()),
            });
        }
        m
    };
    sw.lap("weld");
    // CAD faces carry no noise (see `noise_free`)
    let mut est = estimate(&mesh, &EstimateOptions { noise_free: input.exact_normals, ..EstimateOptions::default() })?;
    if input.exact_normals {
        if let Some(n) = &mesh.normals {
            // curvature signs and rulings from the exact normals too: a neighbourhood
            // fit on a narrow CAD face sees too little across its rulings
            crate::estimate::use_exact_normals(&mesh, &mut est, n);
        }
    }
    sw.lap("estimate");
    Ok((mesh, est))
}

/// Each segment's samples (points, normals, weights, triangles, boundary loops) and
/// the chains the segments share; `tol` is the fit's tolerance (a CAD face that is
/// twisted is cut into strips that can each meet it).
fn samples_of(input: &Input, front: &Front, tol: f64, notes: &mut Vec<String>) -> (Vec<SegmentSamples>, Vec<SharedChain>) {
    let (mesh, est, seg) = (&front.mesh, &front.est, &front.seg);
    let mut out = Vec::with_capacity(seg.segments.len());
    let mut chains = Vec::new();
    // mesh vertex → index in the current segment; one dense table, cleared after each
    // segment (a hash map per segment costs more than the rest of this loop)
    const NONE: u32 = u32::MAX;
    let mut dense = vec![NONE; mesh.positions.len()];
    for (si, sg) in seg.segments.iter().enumerate() {
        for (i, &v) in sg.vertices.iter().enumerate() {
            if let Some(d) = dense.get_mut(v as usize) {
                *d = i as u32;
            }
        }
        let index = SegmentIndex(&dense);
        // the per-sample arrays are built on all threads (in order) for large segments
        use rayon::prelude::*;
        let par = sg.vertices.len() >= 1 << 15;
        fn ordered<T: Send + Sync, R: Send>(par: bool, items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
            if par {
                items.par_iter().with_min_len(1 << 12).map(f).collect()
            } else {
                items.iter().map(f).collect()
            }
        }
        let points: Vec<[f64; 3]> = ordered(par, &sg.vertices, |&v| mesh.positions[v as usize]);
        // singular vertices (a cone apex) have no tangent plane: they keep their
        // place in the tessellation but carry no weight, with the segment's mean normal
        let singular: Vec<bool> = ordered(par, &sg.vertex_slots, |&s| est.singular.get(s as usize).copied().unwrap_or(false));
        let mean = sg.vertex_slots.iter().zip(&singular).filter(|(_, b)| !**b).fold([0.0; 3], |m, (&s, _)| {
            let n = est.normals[s as usize];
            [m[0] + n[0], m[1] + n[1], m[2] + n[2]]
        });
        let ml = norm3(&mean).max(1e-300);
        let mean = mean.map(|v| v / ml);
        let (normals, weights): (Vec<[f64; 3]>, Vec<f64>) = if par {
            sg.vertex_slots
                .par_iter()
                .zip(&singular)
                .zip(&sg.vertex_areas)
                .with_min_len(1 << 12)
                .map(|((&s, &b), &a)| sample_normal_weight(est, mean, s, b, a))
                .unzip()
        } else {
            sg.vertex_slots.iter().zip(&singular).zip(&sg.vertex_areas).map(|((&s, &b), &a)| sample_normal_weight(est, mean, s, b, a)).unzip()
        };
        let triangle_of = |t: &u32| -> Option<[u32; 3]> {
            let tri = mesh.triangles.get(*t as usize)?;
            Some([index.get(&tri[0])?, index.get(&tri[1])?, index.get(&tri[2])?].map(|v| *v))
        };
        let triangles: Vec<[u32; 3]> = if par {
            sg.triangles.par_iter().with_min_len(1 << 12).filter_map(triangle_of).collect()
        } else {
            sg.triangles.iter().filter_map(triangle_of).collect()
        };
        let boundary: Vec<Vec<usize>> = sg
            .boundary_loops
            .iter()
            .map(|l| l.iter().filter_map(|v| index.get(v).map(|i| *i as usize)).collect::<Vec<usize>>())
            .filter(|l| l.len() >= 3)
            .collect();
        let part = sg.triangles.first().and_then(|&t| mesh.part_of_triangle.get(t as usize)).copied().unwrap_or(0);
        let part_name = mesh.part_names.get(part as usize).cloned().unwrap_or_default();
        for &v in &sg.vertices {
            if let Some(d) = dense.get_mut(v as usize) {
                *d = NONE;
            }
        }
        out.push(SegmentSamples {
            name: format!("{} segment {si}", part_name).trim().to_string(),
            planar: sg.is_planar(),
            points,
            normals,
            weights,
            triangles,
            boundary,
            source_vertex: sg.vertices.clone(),
            circular: None,
            ruled: None,
            strip: None,
            apex: None,
        });
        for nb in &sg.neighbours {
            if nb.segment <= si {
                continue;
            }
            for ch in &nb.chains {
                if ch.len() >= 2 {
                    chains.push(SharedChain { a: si, b: nb.segment, points: ch.iter().map(|&v| mesh.positions[v as usize]).collect(), vertices: ch.clone() });
                }
            }
        }
    }
    if input.exact_normals {
        // CAD faces were kept apart; where two of them share an edge its samples are
        // the same points (each edge is sampled once for both faces)
        chains.extend(chains_across_faces(mesh, &seg.segments));
    }
    notes.push(format!("segmentation: {} planar, {} curved", seg.summary.planar, seg.summary.curved));
    match input.cad.as_ref() {
        Some(cad) => {
            let part_of_segment: Vec<Option<usize>> =
                seg.segments.iter().map(|sg| sg.triangles.first().and_then(|&t| mesh.part_of_triangle.get(t as usize)).map(|&p| p as usize)).collect();
            whole_circular_faces(cad, mesh, out, chains, &part_of_segment, tol, notes)
        }
        None => (out, chains),
    }
}

/// How far (relative to the model's diagonal) a cylinder or cone face's edges may lie
/// from its surface for the face to be converted as it is: half the default fit
/// tolerance. CAD systems keep edges within their modelling tolerance of the faces
/// (Rhino: 2.7e-4 mm on a 260 mm part); the face is written with its edges on the
/// surface, and the report's boundary check measures the input's edges against it.
const CIRCULAR_EDGE_REL_TOL: f64 = 0.5 * crate::tolerance::DEFAULT_FIT_REL;

/// The CAD faces of circular cylinders and cones, each made one segment again (the
/// segments of one face merged, sharing their boundary samples) and given its
/// [`crate::circular::CircularFace`]: such a face is converted as it is, not fitted.
/// Faces whose trim torse cannot take as it is (no seam edge, loops against the
/// normals) stay as they were segmented, to be fitted. Chains are re-indexed; those
/// inside a merged face go.
fn whole_circular_faces(
    cad: &crate::io::step_in::CadModel,
    mesh: &Mesh,
    segments: Vec<SegmentSamples>,
    chains: Vec<SharedChain>,
    part_of_segment: &[Option<usize>],
    tol: f64,
    notes: &mut Vec<String>,
) -> (Vec<SegmentSamples>, Vec<SharedChain>) {
    use crate::circular::{Circular, CircularFace};
    use crate::io::step_in::SurfaceKind;
    let diag = mesh.bbox_diagonal();
    // the face of each CAD face index that converts as it is
    let mut faces: std::collections::HashMap<usize, CircularFace> = std::collections::HashMap::new();
    let mut ruled: std::collections::HashMap<usize, crate::ruled_face::RuledCadFace> = std::collections::HashMap::new();
    let mut ruled_apart = Vec::new();
    // stored ruled faces that are not developable as stored: fitted, as one piece
    let mut fitted_whole: std::collections::HashSet<usize> = std::collections::HashSet::new();
    let mut kept_apart = Vec::new();
    let mut recognised = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for p in part_of_segment.iter().flatten() {
        if !seen.insert(*p) {
            continue;
        }
        let Some(f) = cad.faces.get(*p) else { continue };
        let (origin, axis, radius, semi_angle) = match &f.kind {
            SurfaceKind::Cylinder { origin, axis, radius } => (*origin, *axis, *radius, 0.0),
            SurfaceKind::Cone { origin, axis, radius, semi_angle } if *semi_angle >= 0.0 => (*origin, *axis, *radius, *semi_angle),
            // a negative semi-angle: the same cone about the reversed axis
            SurfaceKind::Cone { origin, axis, radius, semi_angle } => (*origin, axis.map(|a| -a), *radius, -semi_angle),
            // a B-spline, an extrusion or a surface of revolution that is exactly a
            // circular cylinder or cone (to 1e-9 of the diagonal)
            SurfaceKind::BSpline { .. } | SurfaceKind::LinearExtrusion { .. } | SurfaceKind::Other(_) => {
                match Circular::recognize(&f.samples.points, &f.samples.normals, 1e-9 * diag) {
                    Some(c) => {
                        recognised.push(format!("{} ({})", f.id, if c.is_cone() { "cone" } else { "cylinder" }));
                        (c.origin, c.axis, c.radius, c.semi_angle)
                    }
                    None => {
                        // a ruled developable patch as stored: converted as it is
                        // unless its segments are planar (the planar path keeps arcs)
                        let planar = part_of_segment.iter().zip(&segments).any(|(q, s)| *q == Some(*p) && s.planar);
                        if let (Some(stored), false) = (f.ruled.as_deref(), planar) {
                            let s = &f.samples;
                            if f.boundary.len() != 1 {
                                ruled_apart.push(format!("{} (its {} boundary loops: holes are fitted)", f.id, f.boundary.len()));
                                continue;
                            }
                            match crate::ruled_face::RuledCadFace::new(stored, &f.boundary, &s.points, &s.normals, &s.uv, CIRCULAR_EDGE_REL_TOL * diag) {
                                Ok(face) => {
                                    ruled.insert(*p, face);
                                }
                                Err(why) => {
                                    ruled_apart.push(format!("{} ({why})", f.id));
                                    fitted_whole.insert(*p);
                                }
                            }
                        }
                        continue;
                    }
                }
            }
            _ => continue,
        };
        let seed = if axis[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let x = cross3(&axis, &seed);
        let l = norm3(&x);
        let surface = Circular { origin, axis, xdir: x.map(|c| c / l), radius, semi_angle };
        match CircularFace::new(surface, &f.boundary, &f.samples.points, &f.samples.normals, CIRCULAR_EDGE_REL_TOL * diag) {
            Ok(face) => {
                faces.insert(*p, face);
            }
            Err(why) => kept_apart.push(format!("{} ({why})", f.id)),
        }
    }
    if !recognised.is_empty() {
        notes.push(format!("{} face(s) stored as other surfaces are circular cylinders or cones: {}", recognised.len(), recognised.join(", ")));
    }
    if !kept_apart.is_empty() {
        notes.push(format!("{} cylinder or cone face(s) fitted instead of converted as they are: {}", kept_apart.len(), kept_apart.join(", ")));
    }
    if !ruled_apart.is_empty() {
        notes.push(format!("{} ruled B-spline or extrusion face(s) fitted instead of converted as they are: {}", ruled_apart.len(), ruled_apart.join(", ")));
    }
    if faces.is_empty() && ruled.is_empty() && fitted_whole.is_empty() {
        return (segments, chains);
    }
    let (n_circular, n_ruled) = (faces.len(), ruled.len());
    // new index of each segment; a merged face takes the place of its first segment
    let mut new_index = vec![usize::MAX; segments.len()];
    let mut slot_of_face: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    let mut merged: Vec<SegmentSamples> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (si, _) in segments.iter().enumerate() {
        let face = part_of_segment.get(si).copied().flatten().filter(|p| faces.contains_key(p) || ruled.contains_key(p) || fitted_whole.contains(p));
        match face.and_then(|p| slot_of_face.get(&p).copied()) {
            Some(k) => {
                new_index[si] = k;
                members[k].push(si);
            }
            None => {
                let k = merged.len();
                if let Some(p) = face {
                    slot_of_face.insert(p, k);
                }
                new_index[si] = k;
                members.push(vec![si]);
                merged.push(SegmentSamples { circular: None, ruled: None, ..segments[si].clone() });
            }
        }
    }
    for (p, &k) in &slot_of_face {
        let mut out = SegmentSamples {
            name: cad.faces[*p].id.clone() + &format!(" (solid {})", cad.faces[*p].solid),
            planar: false,
            points: Vec::new(),
            normals: Vec::new(),
            weights: Vec::new(),
            triangles: Vec::new(),
            boundary: Vec::new(),
            source_vertex: Vec::new(),
            circular: faces.remove(p).map(Box::new),
            ruled: ruled.remove(p).map(Box::new),
            strip: None,
            apex: None,
        };
        let mut index: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        for &si in &members[k] {
            let s = &segments[si];
            let local: Vec<u32> = s
                .source_vertex
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    *index.entry(v).or_insert_with(|| {
                        out.points.push(s.points[i]);
                        out.normals.push(s.normals[i]);
                        out.weights.push(0.0);
                        out.source_vertex.push(v);
                        (out.points.len() - 1) as u32
                    })
                })
                .collect();
            for (i, &w) in s.weights.iter().enumerate() {
                out.weights[local[i] as usize] += w;
            }
            out.triangles.extend(s.triangles.iter().map(|t| t.map(|v| local[v as usize])));
        }
        out.boundary = boundary_loops(&out.triangles);
        merged[k] = out;
    }
    let chains: Vec<SharedChain> = chains
        .into_iter()
        .filter_map(|c| {
            let (a, b) = (new_index[c.a], new_index[c.b]);
            (a != b).then_some(SharedChain { a: a.min(b), b: a.max(b), ..c })
        })
        .collect();
    // twisted ruled faces cut into strips along their rulings (chains to them go:
    // they are the face's edges to neighbours at an angle, see `twisted_face_strips`)
    let mut merged = merged;
    let mut chains = chains;
    let mut split: Vec<(usize, Vec<SegmentSamples>)> = Vec::new();
    for p in &fitted_whole {
        let (Some(&k), Some(stored), Some(uvs)) = (slot_of_face.get(p), cad.faces[*p].ruled.as_deref(), mesh.uvs.as_deref()) else { continue };
        let outer = cad.faces[*p].boundary.first().map(Vec::as_slice).filter(|_| cad.faces[*p].boundary.len() == 1);
        if let Some(strips) = twisted_face_strips(&merged[k], stored, uvs, outer, tol) {
            split.push((k, strips));
        }
    }
    if !split.is_empty() {
        split.sort_by_key(|(k, _)| *k);
        let mut renumber = vec![usize::MAX; merged.len()];
        let mut out = Vec::with_capacity(merged.len());
        let mut pieces = split.into_iter().peekable();
        let mut n_strips = 0;
        let mut names = Vec::new();
        for (k, seg) in merged.into_iter().enumerate() {
            match pieces.next_if(|(j, _)| *j == k) {
                Some((_, strips)) => {
                    n_strips += strips.len();
                    names.push(format!("{} ({})", seg.name, strips.len()));
                    out.extend(strips);
                }
                None => {
                    renumber[k] = out.len();
                    out.push(seg);
                }
            }
        }
        chains = chains
            .into_iter()
            .filter_map(|c| {
                let (a, b) = (renumber[c.a], renumber[c.b]);
                (a != usize::MAX && b != usize::MAX).then_some(SharedChain { a: a.min(b), b: a.max(b), ..c })
            })
            .collect();
        merged = out;
        notes.push(format!(
            "{} twisted ruled face(s) cut along their rulings into {n_strips} strips, each fitted within the tolerance as a developable: {}",
            names.len(),
            names.join(", ")
        ));
    }
    if n_circular > 0 {
        notes.push(format!("{n_circular} cylinder and cone face(s) converted as they are (exact surfaces, closed-form developments)"));
    }
    if n_ruled > 0 {
        notes.push(format!("{n_ruled} ruled B-spline or extrusion face(s) converted as they are (the stored patch, developed to rounding)"));
    }
    (merged, chains)
}

/// Chains shared by segments that do not share mesh vertices (separate CAD faces):
/// maximal runs of one segment's boundary loop whose points are, bit for bit,
/// consecutive points of another segment's boundary loop. A chain lists the mesh
/// vertices of both sides.
fn chains_across_faces(mesh: &Mesh, segs: &[crate::segment::Segment]) -> Vec<SharedChain> {
    use std::collections::HashMap;
    let key = |v: u32| mesh.positions.get(v as usize).map(|p| p.map(f64::to_bits));
    // position → (segment, loop, index in loop, vertex)
    type Place = (usize, usize, usize, u32);
    let mut at: HashMap<[u64; 3], Vec<Place>> = HashMap::new();
    for (si, sg) in segs.iter().enumerate() {
        for (li, lp) in sg.boundary_loops.iter().enumerate() {
            for (k, &v) in lp.iter().enumerate() {
                if let Some(kk) = key(v) {
                    at.entry(kk).or_default().push((si, li, k, v));
                }
            }
        }
    }
    let mut out = Vec::new();
    for (sa, sg) in segs.iter().enumerate() {
        for lp in &sg.boundary_loops {
            let n = lp.len();
            if n < 2 {
                continue;
            }
            // for each loop vertex: its twins on later segments' loops (other vertices at
            // the same point; a shared vertex is a chain of the mesh's own topology)
            let twins: Vec<Vec<Place>> = lp
                .iter()
                .map(|&v| key(v).and_then(|kk| at.get(&kk)).map(|l| l.iter().filter(|t| t.0 > sa && t.3 != v).copied().collect()).unwrap_or_default())
                .collect();
            // consecutive vertices k, k+1 linked when both have twins on the same loop
            // of the same segment, next to each other there
            // (segment, loop, twin of k, twin of k + 1)
            type Link = Option<(usize, usize, u32, u32)>;
            let link = |k: usize| -> Link {
                let j = (k + 1) % n;
                for a in &twins[k] {
                    for b in &twins[j] {
                        let m = segs[a.0].boundary_loops[a.1].len();
                        if a.0 == b.0 && a.1 == b.1 && ((a.2 + 1) % m == b.2 || (b.2 + 1) % m == a.2) {
                            return Some((a.0, a.1, a.3, b.3));
                        }
                    }
                }
                None
            };
            let links: Vec<Link> = (0..n).map(link).collect();
            // runs of links to the same (segment, loop); start after a break
            let same = |x: &Link, y: &Link| matches!((x, y), (Some(a), Some(b)) if a.0 == b.0 && a.1 == b.1);
            let Some(start) = (0..n).find(|&k| !same(&links[(k + n - 1) % n], &links[k])) else {
                continue; // the whole loop is shared with one other loop: not a chain between ends
            };
            let mut k = start;
            let mut done = 0;
            while done < n {
                let Some(first) = links[k] else {
                    k = (k + 1) % n;
                    done += 1;
                    continue;
                };
                let mut vertices = vec![lp[k]];
                let mut other = vec![first.2];
                let mut points = vec![mesh.positions[lp[k] as usize]];
                while done < n && same(&links[k], &Some(first)) {
                    let j = (k + 1) % n;
                    if let Some(l) = links[k] {
                        other.push(l.3);
                    }
                    vertices.push(lp[j]);
                    points.push(mesh.positions[lp[j] as usize]);
                    k = j;
                    done += 1;
                }
                vertices.extend(other);
                out.push(SharedChain { a: sa, b: first.0, points, vertices });
            }
        }
    }
    out
}

/// Lookup of a mesh vertex in the segment whose vertices the table holds.
struct SegmentIndex<'a>(&'a [u32]);

impl SegmentIndex<'_> {
    fn get(&self, v: &u32) -> Option<&u32> {
        self.0.get(*v as usize).filter(|i| **i != u32::MAX)
    }
}

/// A sample's normal and weight: a singular vertex (no tangent plane) takes the
/// segment's mean normal and a negligible weight.
fn sample_normal_weight(est: &crate::estimate::Estimates, mean: [f64; 3], slot: u32, singular: bool, area: f64) -> ([f64; 3], f64) {
    if singular {
        (mean, 1e-12 * area.max(1e-300))
    } else {
        (est.normals[slot as usize], area.max(1e-300))
    }
}

/// A vertex chain shared by two segments (3D points, in order).
#[derive(Clone, Debug)]
pub struct SharedChain {
    /// first segment
    pub a: usize,
    /// second segment
    pub b: usize,
    /// the chain's points
    pub points: Vec<[f64; 3]>,
    /// the chain's vertices (indices into the input mesh, as [`SegmentSamples::source_vertex`])
    pub vertices: Vec<u32>,
}

impl SharedChain {
    /// True when the chain is a straight segment: its length is its chord's to `rel`.
    pub fn is_straight(&self, rel: f64) -> bool {
        let (Some(p), Some(q)) = (self.points.first(), self.points.last()) else { return false };
        let chord = norm3(&sub3(q, p));
        let length: f64 = self.points.windows(2).map(|w| norm3(&sub3(&w[1], &w[0]))).sum();
        chord > 0.0 && length <= chord * (1.0 + rel)
    }
}

/// Largest angle between the two sides' mean normals along a shared ruling for the
/// segments to be joined G1 (a larger one is a crease, and each side keeps its own fit).
pub const JOIN_MAX_ANGLE_DEG: f64 = 5.0;

/// As [`JOIN_MAX_ANGLE_DEG`] for exact normals (CAD faces): there a G1 edge has equal
/// normals to rounding, and anything visibly apart is a real crease.
pub const JOIN_MAX_ANGLE_CAD_DEG: f64 = 0.05;

/// True when the tangent planes turn on through the shared plane `normal` from `a` into
/// `b` (the slope `t` of `a`'s frame passes the plane's value, as where a cone is split
/// to keep its normals in one cone), false when they turn back (an inflection
/// generator) or cannot be told.
fn continues_across(a: &SegmentSamples, b: &SegmentSamples, normal: &[f64; 3]) -> bool {
    let Ok(frame) = LocalFrame::from_normals(&a.points, &a.normals) else { return false };
    let slope = |n: &[f64; 3]| {
        let mut l = frame.dir_to_local(n);
        if l[2] < 0.0 {
            l = l.map(|v| -v);
        }
        (l[2] > 0.2).then(|| -l[1] / l[2])
    };
    let Some(te) = slope(normal) else { return false };
    let stride = |n: usize| n.div_ceil(4096).max(1);
    let ta: Vec<f64> = a.normals.iter().step_by(stride(a.normals.len())).filter_map(slope).collect();
    let mut tb: Vec<f64> = b.normals.iter().step_by(stride(b.normals.len())).filter_map(slope).collect();
    if ta.is_empty() || tb.is_empty() {
        return false;
    }
    let (lo, hi) = ta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &t| (l.min(t), h.max(t)));
    let at_end = (te - hi).abs() < (te - lo).abs();
    tb.sort_by(f64::total_cmp);
    let median = tb[tb.len() / 2];
    if at_end {
        median > te
    } else {
        median < te
    }
}

/// Why a fit that ends on the shared ruling of an inflection generator is not kept:
/// its trimmed surface folds (the Jacobian of the development changes sign: the
/// curve of regression crosses the part), or its area strays from the input
/// triangles' by more than 2 % (the spline wiggles between sparse data near the
/// turning slope, so the trim encloses surface the input does not have).
/// The development of a fitted segment over its trim, in world coordinates.
fn developed_in_trim(f: &FittedSegment) -> Result<crate::develop::Development> {
    use crate::develop::{DevelopOptions, Development, InFrame, Region};
    let surf = InFrame::new(f.surface().clone(), f.frame.rotation_to_world(), f.frame.origin)?;
    let (outer, holes) = f.trim_tx.split_first().ok_or_else(|| Error::Geometry("no trim".into()))?;
    Development::new(surf, Region::polygon(outer.clone(), holes.to_vec())?, DevelopOptions::default())
}

fn inflection_join_trouble(seg: &SegmentSamples, f: &FittedSegment) -> Option<String> {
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
fn fit_trouble(seg: &SegmentSamples, f: &FittedSegment, tol: f64) -> Option<String> {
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
fn coverage_distance(seg: &SegmentSamples, f: &FittedSegment, tol: f64) -> Option<f64> {
    use crate::mesh_distance::TriangleGrid;
    use rayon::prelude::*;
    let out = crate::tessellate::fitted_surface_mesh(f, tol / 8.0);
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
fn triangles_area(seg: &SegmentSamples) -> f64 {
    seg.triangles
        .iter()
        .filter_map(|t| {
            let [p, q, r] = t.map(|v| seg.points.get(v as usize).copied());
            let (p, q, r) = (p?, q?, r?);
            Some(0.5 * norm3(&cross3(&sub3(&q, &p), &sub3(&r, &p))))
        })
        .sum()
}

/// The ruling joins of each segment (chain index, join): every straight chain shared
/// by two curved segments whose normals along it agree (within
/// [`JOIN_MAX_ANGLE_DEG`]) becomes one line and one tangent plane that both fits end
/// on. The line is the least-squares line of the chain's points, cut at the
/// projections of its ends; the plane's normal is the mean of both sides' normals
/// there. Deciding them from the data of both sides (rather than from whichever side
/// is fitted first) keeps the join symmetric: near an inflection generator the
/// tangent plane barely turns, so one side's fitted end plane can differ from the
/// other side's data by more than its fit did.
pub fn ruling_joins(segments: &[SegmentSamples], chains: &[SharedChain], max_angle_deg: f64) -> RulingJoins {
    let mut out = vec![Vec::new(); segments.len()];
    let mut not_joined = Vec::new();
    let mut inflection = Vec::new();
    let mut planes: Vec<Option<([f64; 3], [f64; 3])>> = vec![None; segments.len()];
    // the current chain's vertices as bits over the vertex ids (set and cleared per
    // chain): the sides' samples are scanned for them, ~10⁶ tests on a large mesh
    let bits_len = chains.iter().flat_map(|c| c.vertices.iter()).max().map_or(0, |&v| v as usize / 64 + 1);
    let mut wanted_bits = vec![0u64; bits_len];
    let mut last_set: &[u32] = &[];
    for (ci, c) in chains.iter().enumerate() {
        let (Some(sa), Some(sb)) = (segments.get(c.a), segments.get(c.b)) else { continue };
        if (sa.planar && sb.planar) || c.points.len() < 2 || !c.is_straight(1e-6) {
            continue;
        }
        // a planar side gives the plane itself (a flange and its bend)
        let mut plane_side = None;
        for (si, s) in [(c.a, sa), (c.b, sb)] {
            if s.planar {
                plane_side = Some(*planes[si].get_or_insert_with(|| plane_of(s)));
            }
        }
        for &v in last_set {
            wanted_bits[v as usize / 64] = 0;
        }
        for &v in &c.vertices {
            wanted_bits[v as usize / 64] |= 1 << (v % 64);
        }
        last_set = &c.vertices;
        let bits = &wanted_bits;
        let wanted = |v: u32| bits.get(v as usize / 64).is_some_and(|w| w >> (v % 64) & 1 == 1);
        let side_mean = |s: &SegmentSamples| {
            let mut m = [0.0; 3];
            let mut first: Option<[f64; 3]> = None;
            // (a sample of no weight, a cone's apex, has no normal of its own)
            let weighed = s.source_vertex.iter().zip(&s.weights).any(|(v, w)| wanted(*v) && *w > 0.0);
            for ((v, n), w) in s.source_vertex.iter().zip(&s.normals).zip(&s.weights) {
                if wanted(*v) && (*w > 0.0 || !weighed) {
                    let f = *first.get_or_insert(*n);
                    let sg = if dot3(&f, n) < 0.0 { -1.0 } else { 1.0 };
                    m = [m[0] + sg * n[0], m[1] + sg * n[1], m[2] + sg * n[2]];
                }
            }
            let l = norm3(&m);
            (l > 0.0).then(|| m.map(|v| v / l))
        };
        let side = |s: &SegmentSamples| if s.planar { plane_side.map(|p| p.1) } else { side_mean(s) };
        let (Some(na), Some(mut nb)) = (side(sa), side(sb)) else { continue };
        if dot3(&na, &nb) < 0.0 {
            nb = nb.map(|v| -v);
        }
        if dot3(&na, &nb) < max_angle_deg.to_radians().cos() {
            let angle = dot3(&na, &nb).clamp(-1.0, 1.0).acos().to_degrees();
            not_joined.push((ci, format!("a crease: the sides' normals differ by {angle:.3}° (limit {max_angle_deg}°)")));
            continue;
        }
        let normal = match plane_side {
            Some((_, n)) => n,
            None => {
                let m = [na[0] + nb[0], na[1] + nb[1], na[2] + nb[2]];
                let l = norm3(&m);
                m.map(|v| v / l)
            }
        };
        if plane_side.is_none() && !continues_across(sa, sb, &normal) {
            // an inflection generator: the slope t of both sides turns back at the
            // ruling, where the dual curve's U'' is unbounded (U ≈ U₀ + U₀'(t − t_e) +
            // c |t − t_e|^{3/2}); a spline made to end there with the exact plane and
            // ruling may wiggle between sparse data. Joined, but each joined fit is
            // checked ([`inflection_join_trouble`]) and refitted alone if it folds.
            inflection.push(ci);
        }
        // least-squares line: centroid and principal direction of the chain's points
        let (cen, dir) = principal_axis(&c.points, true);
        let on_line = |p: &[f64; 3]| {
            let s = dot3(&sub3(p, &cen), &dir);
            [cen[0] + s * dir[0], cen[1] + s * dir[1], cen[2] + s * dir[2]]
        };
        let (mut p, mut q) = (on_line(&c.points[0]), on_line(&c.points[c.points.len() - 1]));
        if let Some((o, n)) = plane_side {
            // the line in the plane, so that the planar face holds it exactly
            for x in [&mut p, &mut q] {
                let d = dot3(&sub3(x, &o), &n);
                *x = [x[0] - d * n[0], x[1] - d * n[1], x[2] - d * n[2]];
            }
        }
        let on_chain = |s: &SegmentSamples| s.source_vertex.iter().enumerate().filter(|(_, &v)| wanted(v)).map(|(i, _)| i).collect();
        // against a planar face only its plane is imposed: the curved side's fit says
        // where it touches it (the chain may run a row of facets off the true line)
        // (but a cone fan's shared edge runs from its apex: it is a ruling itself)
        let fan_edge = [sa, sb]
            .iter()
            .any(|s| s.apex.is_some_and(|a| c.points.iter().any(|p| norm3(&sub3(p, &a)) <= 1e-12 * norm3(&sub3(&c.points[0], &c.points[c.points.len() - 1])))));
        let plane_only = plane_side.is_some() && !fan_edge;
        out[c.a].push((ci, RulingJoin { p, q, normal, samples: on_chain(sa), plane_only }));
        out[c.b].push((ci, RulingJoin { p, q, normal, samples: on_chain(sb), plane_only }));
    }
    RulingJoins { per_segment: out, not_joined, inflection }
}

/// The joins [`ruling_joins`] decides on.
#[derive(Clone, Debug, Default)]
pub struct RulingJoins {
    /// for each segment: (chain index, the join its fit should end on); for a planar
    /// segment, the rulings its curved neighbours end on (its outline is snapped to them)
    pub per_segment: Vec<Vec<(usize, RulingJoin)>>,
    /// straight chains between curved segments that are not joined: (chain index, why)
    pub not_joined: Vec<(usize, String)>,
    /// the joined chains that are inflection generators (ascending)
    pub inflection: Vec<usize>,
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

/// How far a segment's flat facets lie from a smooth surface through their vertices
/// with their normals: per edge of chord `L` whose end normals differ by `θ`, the
/// sagitta `(L/2) tan(θ/4)` of the circular arc between them; the 90th percentile over
/// the edges (a few noisy normals do not decide it). A tolerance well below this
/// cannot be met by any surface, developable or not.
/// Fraction of the sphere (4π sr) the Gauss image of a CAD face must cover for the
/// refusal to call the face curved in two directions.
const GAUSS_IMAGE_CURVED: f64 = 1e-4;

/// The area on the unit sphere covered by the segment's sample normals, triangle by
/// triangle: `Σ |E(n₀, n₁, n₂)|` with the spherical excess
/// `tan(E/2) = |n₀·(n₁ × n₂)| / (1 + n₀·n₁ + n₁·n₂ + n₂·n₀)` (Van Oosterom and
/// Strackee), which tends to `∫|K| dA` as the triangles shrink; a cylinder's normals
/// lie on a great circle and give 0, a cone's on a small circle and give a term of
/// the order of the triangles' angular size cubed.
fn gauss_image_area(seg: &SegmentSamples) -> f64 {
    seg.triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = [seg.normals.get(t[0] as usize)?, seg.normals.get(t[1] as usize)?, seg.normals.get(t[2] as usize)?];
            let num = dot3(a, &cross3(b, c)).abs();
            let den = 1.0 + dot3(a, b) + dot3(b, c) + dot3(c, a);
            Some(2.0 * num.atan2(den))
        })
        .filter(|e| e.is_finite())
        .sum()
}

fn facet_sagitta(seg: &SegmentSamples) -> f64 {
    let mut sag: Vec<f64> = Vec::with_capacity(3 * seg.triangles.len());
    for t in &seg.triangles {
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (Some(p), Some(q), Some(n), Some(m)) =
                (seg.points.get(i as usize), seg.points.get(j as usize), seg.normals.get(i as usize), seg.normals.get(j as usize))
            else {
                continue;
            };
            let theta = dot3(n, m).abs().clamp(0.0, 1.0).acos();
            sag.push(0.5 * norm3(&sub3(q, p)) * (0.25 * theta).tan());
        }
    }
    if sag.is_empty() {
        return 0.0;
    }
    let k = (sag.len() * 9 / 10).min(sag.len() - 1);
    *sag.select_nth_unstable_by(k, f64::total_cmp).1
}

/// The centroid of `points` and the unit eigenvector of their scatter matrix with the
/// largest (`largest`) or smallest eigenvalue: a least-squares line's direction or
/// plane's normal.
pub(super) fn principal_axis(points: &[[f64; 3]], largest: bool) -> ([f64; 3], [f64; 3]) {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = nalgebra::Vector3::new(p[0] - c[0], p[1] - c[1], p[2] - c[2]);
        m += d * d.transpose();
    }
    let e = m.symmetric_eigen();
    let by = |a: &usize, b: &usize| e.eigenvalues[*a].total_cmp(&e.eigenvalues[*b]);
    let i = if largest { (0..3).max_by(by) } else { (0..3).min_by(by) }.unwrap_or(0);
    (c, [e.eigenvectors[(0, i)], e.eigenvectors[(1, i)], e.eigenvectors[(2, i)]])
}

/// The least-squares plane of a segment's samples: (centroid, unit normal oriented
/// with the samples' normals).
///
/// The samples' mean normal is the other candidate, and the one the samples lie
/// nearer to is taken: nalgebra's symmetric eigensolver returned a normal in the
/// plane for a CAD face's samples lying exactly on `y = −3.75` (base_interface_AP203,
/// "samples 0.094 off their plane"), and a CAD face's exact normals give its plane.
fn plane_of(seg: &SegmentSamples) -> ([f64; 3], [f64; 3]) {
    let (c, mut normal) = principal_axis(&seg.points, false);
    let avg = seg.normals.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
    if dot3(&normal, &avg) < 0.0 {
        normal = normal.map(|x| -x);
    }
    let worst = |n: &[f64; 3]| seg.points.iter().map(|p| dot3(&sub3(p, &c), n).abs()).fold(0.0f64, f64::max);
    let extent = seg.points.iter().map(|p| norm3(&sub3(p, &c))).fold(0.0f64, f64::max);
    let len = norm3(&avg);
    let off = worst(&normal);
    if len > 0.0 && len.is_finite() && off > 1e-9 * extent {
        let mean = avg.map(|x| x / len);
        if worst(&mean) < 0.5 * off {
            return (c, mean);
        }
    }
    (c, normal)
}

/// A planar segment's face. `snaps` are the rulings a curved neighbour's fit ends on:
/// the run of each boundary loop along such a chain becomes the edge between the
/// line's two ends (which lie in this plane), so both faces share it.
///
/// `cad_loops`, for a segment that is one whole CAD face, are that face's boundary
/// loops sampled along its edges ([`crate::io::step_in::CadFace::boundary`]): the
/// outline and holes then follow the edges themselves (a circle at 96 points a
/// turn), not the sampled mesh's boundary, whose vertices are grid nodes near the
/// trim (the kcl bracket's holes came out as 16-gons 1.2e-4 m into the holes, a
/// frustum's caps 1.1 % short). Where a snap's run cannot be found on them, the
/// mesh's boundary is used.
/// One boundary loop of a planar segment: the area it encloses, its points
/// projected to the plane, and the same points where they were.
type PlanarLoop = (f64, Vec<[f64; 3]>, Vec<[f64; 3]>);

fn fit_planar(seg: &SegmentSamples, snaps: &[&RulingJoin], cad_loops: Option<&[Vec<[f64; 3]>]>) -> Result<SegmentResult> {
    let n = seg.points.len() as f64;
    let (c, normal) = plane_of(seg);
    let dists: Vec<f64> = seg.points.iter().map(|p| dot3(&sub3(p, &c), &normal).abs()).collect();
    let max = dists.iter().fold(0.0f64, |a, &b| a.max(b));
    let rms = (dists.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
    // every boundary loop projected to the plane; the one enclosing the most area is
    // the outline, the others are holes (bolt holes, cut-outs)
    let from_mesh =
        planar_loops(seg, snaps, seg.boundary.iter().map(|lp| lp.iter().map(|&i| (Some(i), seg.points[i])).collect()).collect(), c, normal).unwrap_or_default();
    // the edges' loops where they enclose what the face's triangles cover (a loop the
    // reader could not close, or a seam walked twice, encloses something else)
    let net = |l: &[PlanarLoop]| {
        let outer = l.iter().map(|x| x.0).fold(0.0f64, f64::max);
        2.0 * outer - l.iter().map(|x| x.0).sum::<f64>()
    };
    let covered = triangles_area(seg);
    let strip_loop = seg.strip.as_ref().filter(|o| o.len() >= 3).map(|o| vec![o.clone()]);
    let from_cad = strip_loop
        .as_deref()
        .or(cad_loops)
        .and_then(|l| planar_loops(seg, snaps, l.iter().map(|lp| lp.iter().map(|&p| (None, p)).collect()).collect(), c, normal))
        .filter(|l| {
            // (a strip's outline is its face's own edges and the lines between its
            // cuts; its triangles, taken by their centroids, may cover another share)
            let a = net(l);
            a > 0.0 && (strip_loop.is_some() || (a >= 0.9 * covered && a <= 1.1 * covered.max(net(&from_mesh))))
        });
    let mut loops = from_cad.unwrap_or(from_mesh);
    let outer = (0..loops.len())
        .max_by(|&a, &b| loops[a].0.total_cmp(&loops[b].0))
        .ok_or_else(|| Error::Geometry(format!("{}: planar segment without a boundary", seg.name)))?;
    let (outer_area, outline, outline_raw) = loops.swap_remove(outer);
    let holes_area: f64 = loops.iter().map(|l| l.0).sum();
    // a strip's outline at its samples (the face's edges, up to `offset` off the
    // plane): the face as written is the plane inside edges through those samples,
    // and a sample's distance to it the nearer of the plane and the edges
    let lifted = seg.strip.as_ref().map(|_| {
        let holes: Vec<Vec<[f64; 3]>> = loops.iter().map(|l| l.2.clone()).collect();
        let off = |l: &[[f64; 3]]| l.iter().map(|p| dot3(&sub3(p, &c), &normal).abs()).fold(0.0f64, f64::max);
        let offset = holes.iter().map(|l| off(l)).fold(off(&outline_raw), f64::max);
        // the face's normal (its outline's order) is the samples' side of the plane
        let mut outline_raw = outline_raw;
        if dot3(&crate::develop::newell(&outline_raw), &normal) < 0.0 {
            outline_raw.reverse();
        }
        (outline_raw, holes, offset)
    });
    let (max, rms) = match &lifted {
        Some((o, h, _)) => {
            let edges: Vec<Vec<[f64; 3]>> = std::iter::once(o).chain(h).cloned().collect();
            let d: Vec<f64> = seg.points.iter().zip(&dists).map(|(p, &d)| d.min(super::trimmed::loops_distance(p, &edges))).collect();
            (d.iter().fold(0.0f64, |a, &b| a.max(b)), (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt())
        }
        None => (max, rms),
    };
    let holes = loops.into_iter().map(|l| l.1).collect();
    Ok(SegmentResult::Planar { origin: c, normal, outline, holes, deviation: (max, rms), area: outer_area - holes_area, lifted })
}

/// The loops of a planar face, each with the snaps' runs replaced by their lines and
/// projected to the plane `(c, normal)`, with its enclosed area. A loop entry is
/// (sample index, point); entries without a sample (CAD edge points) are on a snap's
/// chain when they lie on its line as closely as the chain's own samples do. `None`
/// when a snap's run is not one piece of a loop on CAD points.
fn planar_loops(
    seg: &SegmentSamples,
    snaps: &[&RulingJoin],
    raw: Vec<Vec<(Option<usize>, [f64; 3])>>,
    c: [f64; 3],
    normal: [f64; 3],
) -> Option<Vec<PlanarLoop>> {
    let mut out = Vec::with_capacity(raw.len());
    for mut entries in raw {
        if entries.len() < 3 {
            continue;
        }
        for j in snaps {
            let on: std::collections::HashSet<usize> = j.samples.iter().copied().collect();
            let inside: Vec<bool> = if entries.iter().all(|e| e.0.is_none()) {
                // the chain's samples lie on the CAD edge; the edge's points within
                // their spread of the line (and along its extent) are the run
                let d = sub3(&j.q, &j.p);
                let len2 = dot3(&d, &d).max(1e-300);
                let off = |p: &[f64; 3]| {
                    let t = dot3(&sub3(p, &j.p), &d) / len2;
                    let foot = [j.p[0] + t * d[0], j.p[1] + t * d[1], j.p[2] + t * d[2]];
                    (t, norm3(&sub3(p, &foot)))
                };
                let spread = j.samples.iter().filter_map(|&i| seg.points.get(i)).map(|p| off(p).1).fold(0.0f64, f64::max);
                let eps = 2.0 * spread + 1e-9 * len2.sqrt();
                let (lo, hi) = j
                    .samples
                    .iter()
                    .filter_map(|&i| seg.points.get(i))
                    .map(|p| off(p).0)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| (a.min(t), b.max(t)));
                let margin = eps / len2.sqrt();
                entries
                    .iter()
                    .map(|e| {
                        let (t, o) = off(&e.1);
                        o <= eps && t >= lo.min(0.0) - margin && t <= hi.max(1.0) + margin
                    })
                    .collect()
            } else {
                entries.iter().map(|e| e.0.is_some_and(|i| on.contains(&i))).collect()
            };
            let run = super::segment_fit::single_run(&inside);
            let Some((start, len)) = run else {
                if entries.iter().all(|e| e.0.is_none()) && inside.iter().any(|&b| b) {
                    return None;
                }
                continue;
            };
            if len < 2 {
                continue;
            }
            let first = entries[start].1;
            let (pa, pb) = if norm3(&sub3(&first, &j.p)) <= norm3(&sub3(&first, &j.q)) { (j.p, j.q) } else { (j.q, j.p) };
            let k = entries.len();
            let mut next = vec![(None, pa), (None, pb)];
            next.extend((start + len..start + k).map(|m| entries[m % k]));
            entries = next;
        }
        let pts: Vec<[f64; 3]> = entries
            .iter()
            .map(|&(_, p)| {
                let d = dot3(&sub3(&p, &c), &normal);
                [p[0] - d * normal[0], p[1] - d * normal[1], p[2] - d * normal[2]]
            })
            .collect();
        let mut area_v = [0.0; 3];
        for i in 0..pts.len() {
            let cr = cross3(&pts[i], &pts[(i + 1) % pts.len()]);
            for k in 0..3 {
                area_v[k] += 0.5 * cr[k];
            }
        }
        let raw = entries.into_iter().map(|(_, p)| p).collect();
        out.push((dot3(&area_v, &normal).abs(), pts, raw));
    }
    Some(out)
}

/// The report of a CAD face converted as it is (no fit): its kind, degree and
/// parameter range, its samples' deviation and its area.
fn exact_face_report(
    index: usize,
    seg: &SegmentSamples,
    kind: &str,
    degree: usize,
    t_range: (f64, f64),
    deviation: &crate::fit::DeviationStats,
    area_3d: f64,
) -> SegmentReport {
    SegmentReport {
        index,
        name: seg.name.clone(),
        kind: kind.into(),
        degree,
        control_planes: 0,
        t_range,
        max_deviation: deviation.max,
        rms_deviation: deviation.rms,
        samples: deviation.count,
        area_3d,
        frame: None,
        regression: None,
        cuspidal_edge_in_part: false,
        refusal: None,
    }
}

/// Points of the cubic through each smooth run of a planar CAD loop
/// ([`crate::arcs::smooth_runs`]: an ellipse, a neighbour's B-spline edge) between its
/// samples: `k − 1` a step, `k` the fewest (at most [`SMOOTH_RUN_DENSITY`]) that bring
/// the net area between the run's chords and the cubic, `|Σ ±⅔·sagitta·chord| / k²`,
/// within 1e-8 of the loop's area. The polygon then has the area of the cubic the STEP
/// writer makes of the run; a run sampled densely already is left alone (more poles
/// would only grow the file). Lines and arcs are left as they are.
pub(super) fn densify_smooth_runs(pts: &[[f64; 3]], c: [f64; 3], normal: [f64; 3]) -> Vec<[f64; 3]> {
    let seed = if normal[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let x = cross3(&normal, &seed);
    let x = x.map(|v| v / norm3(&x));
    let y = cross3(&normal, &x);
    let local: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            let d = sub3(p, &c);
            [dot3(&d, &x), dot3(&d, &y)]
        })
        .collect();
    let mag = pts.iter().map(norm3).fold(0.0, f64::max);
    let contour = crate::arcs::recognize(&local, mag);
    let runs = crate::arcs::smooth_runs(&contour, pts.len());
    if runs.is_empty() {
        return pts.to_vec();
    }
    let target = 1e-8 * crate::arcs::polygon_signed_area(&local).abs();
    // the points to insert after each input point
    let mut extra: Vec<Vec<[f64; 3]>> = vec![Vec::new(); pts.len()];
    for run in &runs {
        let mut idx: Vec<usize> = run.iter().map(|&k| contour.spans[k].from).collect();
        idx.push(contour.spans[run[run.len() - 1]].to);
        let rp: Vec<[f64; 3]> = idx.iter().map(|&i| pts[i]).collect();
        let Some((knots, poles, t)) = crate::io::step_out::chord_length_cubic(&rp) else { continue };
        let at = |u: f64| crate::io::step_out::eval_curve(3, &knots, &poles, u);
        // the net area between the cubic and the chords: ⅔·sagitta·chord each, signed
        // by the side of the chord the cubic bulges to (an S-shaped run's lobes cancel)
        let between: f64 = (0..rp.len() - 1)
            .map(|j| {
                let chord = sub3(&rp[j + 1], &rp[j]);
                let off = sub3(&at(0.5 * (t[j] + t[j + 1])), &rp[j]);
                2.0 / 3.0 * dot3(&cross3(&chord, &off), &normal)
            })
            .sum::<f64>()
            .abs();
        let k = if target > 0.0 { (between / target).sqrt().ceil().clamp(1.0, SMOOTH_RUN_DENSITY as f64) as usize } else { 1 };
        for j in 0..rp.len() - 1 {
            extra[idx[j]] = (1..k).map(|i| at(t[j] + (t[j + 1] - t[j]) * i as f64 / k as f64)).collect();
        }
    }
    let mut out = Vec::with_capacity(pts.len() * 2);
    for (i, p) in pts.iter().enumerate() {
        out.push(*p);
        out.extend(extra[i].iter().copied());
    }
    out
}

/// Most points per sample step along a planar CAD loop's smooth runs ([`densify_smooth_runs`]).
const SMOOTH_RUN_DENSITY: usize = 16;

/// For each segment of a CAD input, the face it covers whole (all the face's
/// triangles and nothing else), if any: `None` throughout for a mesh.
fn whole_cad_faces(input: &Input, segments: &[SegmentSamples]) -> Vec<Option<usize>> {
    let Some(cad) = input.cad.as_ref() else { return vec![None; segments.len()] };
    let m = &input.mesh;
    let mut part_of_vertex = vec![u32::MAX; m.positions.len()];
    let mut triangles_of_part = vec![0usize; cad.faces.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        let p = m.part_of_triangle.get(t).copied().unwrap_or(0);
        if let Some(c) = triangles_of_part.get_mut(p as usize) {
            *c += 1;
        }
        for &v in tri {
            if let Some(x) = part_of_vertex.get_mut(v as usize) {
                *x = p;
            }
        }
    }
    segments
        .iter()
        .map(|seg| {
            let p = *part_of_vertex.get(*seg.source_vertex.first()? as usize)?;
            let whole = seg.source_vertex.iter().all(|&v| part_of_vertex.get(v as usize) == Some(&p))
                && triangles_of_part.get(p as usize) == Some(&seg.triangles.len());
            whole.then_some(p as usize).filter(|&f| f < cad.faces.len())
        })
        .collect()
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
struct FitPass {
    joins: Vec<Vec<(usize, RulingJoin)>>,
    not_joined: Vec<(usize, String)>,
    slots: Vec<Option<SegmentResult>>,
    lines: Vec<Option<([f64; 3], [f64; 3])>>,
    /// segments no fit could take: (index, best deviation reached, why)
    refused: Vec<(usize, f64, String)>,
    failure: Option<Error>,
    joined_sides: Vec<u8>,
    needed: Vec<u8>,
    notes: Vec<String>,
    /// a refused CAD segment's exact normals cover an area of the sphere: it is
    /// curved in two directions, and no tolerance short of its size makes it developable
    curved_both_ways: bool,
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
    // a sheet-metal part fitted face by face unrolls each skin and edge face on its
    // own: the report says what --sheet-metal would do instead
    let sheet_hint = sheet_metal_hint(&input);
    let diag = input.mesh.bbox_diagonal();
    if !(diag > 0.0) || !diag.is_finite() {
        return Err(Error::Input { path: input_path.to_path_buf(), reason: "the model has no extent".into() });
    }
    let mut notes = input.notes.clone();
    let (mut tol, mut tolerance_source) = fit_tolerance(opts.tolerance, diag);
    // a stage that fails on the geometry (not on the file) is a refusal with its reports
    let (mesh, est) = match estimated(&input, &mut notes, &mut sw) {
        Ok(x) => x,
        Err(e) if is_refusal(&e) => {
            return refuse_whole(&input, outdir, diag, tol, notes, &[], &[], sw, e);
        }
        Err(e) => return Err(e),
    };
    // CAD faces carry no noise (their residuals measure the sampling, not the data)
    let noise = if input.exact_normals { 0.0 } else { est.summary.noise_level };
    let attempt = |tol: f64, sw: &mut Stopwatch| -> Result<Attempt> {
        let mut notes = Vec::new();
        let seg_opts = crate::segment::SegmentOptions { facet_tol: Some(tol), ..Default::default() };
        let (front, segments, chains) = segmented(&input, &mesh, &est, &seg_opts, tol, &mut notes, sw)?;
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
                let dev = seg.points.iter().map(|p| dot3(&sub3(p, &c), &n).abs()).fold(0.0, f64::max);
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
            let (mut fan_segments, fan_chains) = samples_of(&input, &fan_front, tol, &mut renotes);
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
        let (segments, chains) = samples_of(&input, &front, tol, &mut renotes);
        let pass = fit_pass(&segments, &chains, opts, tol, input.exact_normals, input.unit.short_name())?;
        notes.push(format!(
            "{pieces} piece(s) that no fit could take within the tolerance without folding lie on a flat polyhedron (no angle defect at their inner vertices): written as its planar facets"
        ));
        notes.extend(renotes.into_iter().map(|n| format!("after splitting into facets, {n}")));
        Ok((segments, chains, pass, notes))
    };
    let (mut segments, mut chains, mut pass, mut tried_notes) = match attempt(tol, &mut sw) {
        Ok(x) => x,
        Err(e) if is_refusal(&e) => {
            return refuse_whole(&input, outdir, diag, tol, notes, &[], &[], sw, e);
        }
        Err(e) => return Err(e),
    };
    // a refusal at the default tolerance that the input's noise explains: fitted again
    // at a multiple of the noise (a scan), up to a bound beyond which the "noise" is
    // the shape itself (coarse facets, a crumpled sheet)
    let by_noise = NOISE_TOLERANCE_FACTOR * noise;
    if pass.failure.is_some() && tolerance_source == ToleranceSource::Diagonal && by_noise > tol && by_noise <= NOISE_TOLERANCE_MAX_REL * diag {
        match attempt(by_noise, &mut sw) {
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
    fit_planes(&input, &segments, &mut pass, tol)?;
    let looser = match &pass.failure {
        Some(Error::NotDevelopable { deviation, .. }) if deviation.is_finite() && !pass.curved_both_ways && input.non_developable_faces().is_none() => {
            let candidate = round_up(1.2 * deviation, 2);
            (candidate <= LOOSER_TOLERANCE_MAX_REL * diag && candidate > tol).then(|| attempt(candidate, &mut sw).ok()).flatten().and_then(
                |(segs, _, mut p, _)| {
                    fit_planes(&input, &segs, &mut p, candidate).ok()?;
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
    std::fs::create_dir_all(outdir).map_err(|e| Error::Output { path: outdir.to_path_buf(), reason: e.to_string() })?;
    let mut report = build_report(&input, diag, tol, &segments, &results, &refused, notes, failure.is_some());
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
        return match write_outputs(&input, outdir, &kept_segments, &kept_chains, &kept_lines, &results, &mut report, &mut sw, opts.outputs, opts.sheet) {
            Ok(()) => Ok(report),
            Err(e) if is_refusal(&e) => {
                // no half-written output: what was staged goes, the refusal is reported
                set.discard();
                let notes = std::mem::take(&mut report.notes);
                refuse_whole(&input, outdir, diag, tol, notes, &kept_segments, &results, sw, e)
            }
            Err(e) => Err(e),
        };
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
        report.timings = sw.laps;
        report.validation = super::validation::checks(&input, &segments, &report.segments);
        let failed_segments: Vec<(usize, String)> = refused.iter().map(|(i, _, why)| (*i, why.clone())).collect();
        let html = crate::report_html::ReportInput::from_pipeline(&report, &segments, &results, &failed_segments, None);
        if opts.outputs.html {
            crate::report_html::write_report_html(&outdir.join("report.html"), &html)?;
        }
        let p = outdir.join("report.json");
        write_json(&p, &report)?;
        return Err(err);
    }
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
    match write_outputs(&input, outdir, &segments, &chains, &exact_lines, &results, &mut report, &mut sw, opts.outputs, opts.sheet) {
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

/// Fits the planar segments of a pass (after its curved ones, whose ruling joins
/// they snap to), refusing a plane beyond the tolerance like any other piece.
fn fit_planes(input: &Input, segments: &[SegmentSamples], pass: &mut FitPass, tol: f64) -> Result<()> {
    let FitPass { joins, slots, lines, refused, failure, joined_sides, needed, .. } = pass;
    let holds = |ci: usize| needed[ci] > 0 && joined_sides[ci] == needed[ci];
    let whole_faces = whole_cad_faces(input, segments);
    for (si, seg) in segments.iter().enumerate() {
        if seg.planar {
            let snapped: Vec<RulingJoin> = joins[si]
                .iter()
                .filter(|(ci, _)| holds(*ci))
                .map(|(ci, j)| {
                    let (p, q) = lines[*ci].unwrap_or((j.p, j.q));
                    RulingJoin { p, q, ..j.clone() }
                })
                .collect();
            let snaps: Vec<&RulingJoin> = snapped.iter().collect();
            let planar = match fit_planar(seg, &snaps, whole_faces[si].and_then(|f| input.cad.as_ref().map(|c| c.faces[f].boundary.as_slice()))) {
                Ok(r) => r,
                Err(e) if is_refusal(&e) => {
                    let msg = format!("no plane could be fitted: {e}");
                    refused.push((si, f64::INFINITY, msg.clone()));
                    *failure = Some(Error::NotDevelopable {
                        tolerance: tol,
                        deviation: f64::INFINITY,
                        location: format!("{} around {}: {msg}", seg.name, place(seg, input.unit.short_name())),
                        unit: input.unit.short_name().into(),
                    });
                    continue;
                }
                Err(e) => return Err(e),
            };
            // a plane beyond the tolerance is refused like any other piece
            if let SegmentResult::Planar { deviation: (dev, _), .. } = &planar {
                if *dev > tol {
                    let why = format!("not developable within {tol:e}: its samples lie up to {dev:e} from their plane");
                    refused.push((si, *dev, why));
                    let worse = match &*failure {
                        Some(Error::NotDevelopable { deviation: d, .. }) => *dev > *d,
                        _ => true,
                    };
                    if worse {
                        *failure = Some(Error::NotDevelopable {
                            tolerance: tol,
                            deviation: *dev,
                            location: format!("{} around {}: a planar face's samples lie off its plane", seg.name, place(seg, input.unit.short_name())),
                            unit: input.unit.short_name().into(),
                        });
                    }
                    continue;
                }
            }
            slots[si] = Some(planar);
        }
    }
    Ok(())
}

/// Largest tolerance a refusal suggests, relative to the model's diagonal: beyond
/// 1 % the "fit" is a sketch of the shape, not a conversion of it.
const LOOSER_TOLERANCE_MAX_REL: f64 = 1e-2;

/// `x` rounded up to `digits` significant digits (0.01274 → 0.013 at 2).
fn round_up(x: f64, digits: i32) -> f64 {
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
fn place(seg: &SegmentSamples, unit: &str) -> String {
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
fn is_refusal(e: &Error) -> bool {
    !matches!(e, Error::Input { .. } | Error::Output { .. })
}

/// Writes the refusal of a whole run (a stage failed on the geometry):
/// `report.json` and `report.html` with status "refused" and the reason first in
/// the notes; returns the error to report, naming the reason.
#[allow(clippy::too_many_arguments)]
fn refuse_whole(
    input: &Input,
    outdir: &Path,
    diag: f64,
    tol: f64,
    mut notes: Vec<String>,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    mut sw: Stopwatch,
    e: Error,
) -> Result<FitRunReport> {
    let why = match e {
        Error::Geometry(m) => m,
        other => other.to_string(),
    };
    notes.insert(0, format!("refused: {why}"));
    std::fs::create_dir_all(outdir).map_err(|err| Error::Output { path: outdir.to_path_buf(), reason: err.to_string() })?;
    let mut report = build_report(input, diag, tol, segments, results, &[], notes, false);
    report.status = "refused".into();
    report.area_3d = f64::NAN;
    // no output surface: the file's figures without torse's
    report.validation = super::validation::checks(input, segments, &report.segments);
    for v in &mut report.validation {
        v.torse_value = None;
        v.relative_difference = None;
    }
    sw.lap("report");
    report.timings = sw.laps;
    let html = crate::report_html::ReportInput::from_pipeline(&report, segments, results, &[], None);
    crate::report_html::write_report_html(&outdir.join("report.html"), &html)?;
    write_json(&outdir.join("report.json"), &report)?;
    Err(Error::Geometry(format!("{why} (the input was refused; report.json and report.html say why)")))
}

/// The names of the files [`run_fit`] writes into its output folder.
pub const FIT_OUTPUTS: [&str; 7] = ["surface.step", "surface.glb", "surface.obj", "development.dxf", "development.svg", "report.html", "report.json"];

/// The report of a run. `results` holds the fitted segments in order, skipping the
/// `refused` ones (index, best deviation reached, reason): those are reported with
/// their deviation (`null` where no fit could be made at all), and count in the
/// overall maximum, so a refusal never reports a smaller deviation than it met.
#[allow(clippy::too_many_arguments)]
fn build_report(
    input: &Input,
    diag: f64,
    tol: f64,
    segments: &[SegmentSamples],
    results: &[SegmentResult],
    refused: &[(usize, f64, String)],
    notes: Vec<String>,
    triangle_areas: bool,
) -> FitRunReport {
    let mut segs = Vec::new();
    let (mut maxd, mut ss, mut cnt, mut area) = (0.0f64, 0.0, 0usize, 0.0);
    let mut fitted = results.iter();
    for (i, seg) in segments.iter().enumerate() {
        if let Some((_, dev, why)) = refused.iter().find(|r| r.0 == i) {
            maxd = maxd.max(*dev);
            segs.push(SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "refused".into(),
                degree: 0,
                control_planes: 0,
                t_range: (0.0, 0.0),
                max_deviation: *dev,
                rms_deviation: f64::NAN,
                samples: seg.points.len(),
                area_3d: 0.0,
                frame: None,
                regression: None,
                cuspidal_edge_in_part: false,
                refusal: Some(why.clone()),
            });
            continue;
        }
        let Some(r) = fitted.next() else { break };
        let sr = match r {
            SegmentResult::Planar { deviation, area: a, .. } => SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "planar".into(),
                degree: 0,
                control_planes: 0,
                t_range: (0.0, 0.0),
                max_deviation: deviation.0,
                rms_deviation: deviation.1,
                samples: seg.points.len(),
                area_3d: *a,
                frame: None,
                regression: None,
                cuspidal_edge_in_part: false,
                refusal: None,
            },
            SegmentResult::Curved(f) => SegmentReport {
                index: i,
                name: seg.name.clone(),
                kind: "developable".into(),
                degree: f.surface().space().degree(),
                control_planes: f.surface().space().dim(),
                t_range: f.surface().space().domain(),
                max_deviation: f.deviation().max,
                rms_deviation: f.deviation().rms,
                samples: f.deviation().count,
                // with outputs, replaced by the trimmed face's area (`write_outputs`);
                // without (a refusal), the fitted surface over the input's triangles
                area_3d: if triangle_areas { area_over_triangles(&f.patch_world, &f.samples_st, &seg.triangles) } else { 0.0 },
                frame: Some(f.frame),
                cuspidal_edge_in_part: f.regression.as_ref().is_some_and(|r| r.meets_region && !r.constrained),
                regression: f.regression.clone(),
                refusal: None,
            },
            SegmentResult::Circular(c) => {
                let kind = if c.face.surface.is_cone() { "cone" } else { "cylinder" };
                exact_face_report(i, seg, kind, 0, (0.0, 0.0), &c.deviation, c.face.area())
            }
            SegmentResult::RuledCad(c) => {
                let t_range = crate::develop::Ruled::t_domain(&c.face.surface);
                exact_face_report(i, seg, "ruled", c.face.patch().degree, t_range, &c.deviation, c.face.area())
            }
        };
        maxd = maxd.max(sr.max_deviation);
        ss += sr.rms_deviation.powi(2) * sr.samples as f64;
        cnt += sr.samples;
        area += sr.area_3d;
        segs.push(sr);
    }
    FitRunReport {
        status: "ok".into(),
        input: input.path.clone(),
        units: input.unit.short_name().into(),
        bbox_diagonal: diag,
        tolerance: tol,
        tolerance_source: ToleranceSource::Diagonal,
        noise_estimate: 0.0,
        sheet_metal: None,
        max_deviation: maxd,
        rms_deviation: if cnt > 0 { (ss / cnt as f64).sqrt() } else { 0.0 },
        area_3d: area,
        area_flat: 0.0,
        development: None,
        segments: segs,
        ruling_joins: Vec::new(),
        files: vec![],
        notes,
        validation: Vec::new(),
        timings: Vec::new(),
        layout: None,
    }
}

/// The area of `patch` over triangles in its `(s, t)` parameters: the rule of
/// [`crate::patch::RuledPatch::area_over_triangles`] (Dunavant, degree 5), with the
/// spline space built once and the triangles summed on all cores in fixed chunks
/// (so the sum does not depend on the number of threads).
fn area_over_triangles(patch: &crate::patch::RuledPatch, st: &[[f64; 2]], triangles: &[[u32; 3]]) -> f64 {
    use rayon::prelude::*;
    let Ok(space) = crate::bspline::SplineSpace::try_new(patch.degree, patch.knots.clone()) else {
        return patch.area_over_triangles(st, triangles);
    };
    if patch.degree > crate::bspline::MAX_FAST_DEGREE || patch.poles_a.len() != space.dim() || patch.poles_b.len() != space.dim() {
        return patch.area_over_triangles(st, triangles);
    }
    const RULE: [([f64; 3], f64); 7] = crate::patch::DUNAVANT_7;
    let k = patch.degree;
    // |S_s × S_t| with S_s = C_b − C_a and S_t = (1 − s) C_a' + s C_b'
    let element = |s: f64, t: f64, hint: &mut usize| -> f64 {
        let span = space.span_near(t, *hint);
        *hint = span;
        let mut b: crate::bspline::Basis2 = [[0.0; crate::bspline::FAST_LEN]; 3];
        let first = space.basis_ders2_at(t, span, 1, &mut b);
        let (mut ca, mut cb, mut da, mut db) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for j in 0..=k {
            let (pa, pb) = (patch.poles_a[first + j], patch.poles_b[first + j]);
            for c in 0..3 {
                ca[c] += b[0][j] * pa[c];
                cb[c] += b[0][j] * pb[c];
                da[c] += b[1][j] * pa[c];
                db[c] += b[1][j] * pb[c];
            }
        }
        let ss = sub3(&cb, &ca);
        let stv = [0, 1, 2].map(|c| (1.0 - s) * da[c] + s * db[c]);
        norm3(&cross3(&ss, &stv))
    };
    let chunk_area = |tris: &[[u32; 3]]| -> f64 {
        let mut total = 0.0;
        // neighbouring triangles lie on the same span: start each search there
        let mut hint = k;
        for tri in tris {
            let (Some(p0), Some(p1), Some(p2)) = (st.get(tri[0] as usize), st.get(tri[1] as usize), st.get(tri[2] as usize)) else { continue };
            let jac = ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1])).abs() * 0.5;
            if jac == 0.0 {
                continue;
            }
            for (bc, w) in &RULE {
                let s = bc[0] * p0[0] + bc[1] * p1[0] + bc[2] * p2[0];
                let t = bc[0] * p0[1] + bc[1] * p1[1] + bc[2] * p2[1];
                total += w * jac * element(s, t, &mut hint);
            }
        }
        total
    };
    let parts: Vec<f64> = triangles.par_chunks(4096).map(chunk_area).collect();
    parts.iter().sum()
}

fn write_json(path: &Path, report: &FitRunReport) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(report).map_err(|e| Error::Output { path: path.to_path_buf(), reason: e.to_string() })?;
    crate::io::atomic::write_atomic(path, &bytes)
}

/// Largest angle (radians) between the two pieces' normals at the middle of a join
/// for the pieces to meet tangentially (a seam on layer `SEAM`, or the edge of a
/// bend zone on `BEND_ZONE`) rather than at a fold (a bend line on `BEND`).
pub const SEAM_MAX_ANGLE: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// The flat development of all segments: one piece per segment, laid out by
/// [`crate::develop::connect`].
fn develop_segments(
    input: &Input,
    segments: &[SegmentSamples],
    chains: &[SharedChain],
    exact_lines: &[Option<([f64; 3], [f64; 3])>],
    results: &[SegmentResult],
    match_tol: f64,
    notes: &mut Vec<String>,
) -> Result<crate::develop::ConnectedPattern> {
    use crate::develop::{connect, ConnectOptions, DevelopOptions, Development, InFrame, PieceDevelopment, PlanarDevelopment, Region};
    let mut pieces: Vec<PieceDevelopment> = Vec::new();
    for (i, (seg, r)) in segments.iter().zip(results).enumerate() {
        let label = format!("segment {i}");
        match r {
            SegmentResult::Planar { outline, holes, origin, normal, .. } => {
                // a CAD face's smooth curved edges (not lines, not circles) as the STEP
                // writer's cubics through their samples, to the area
                let (outline, holes) = if input.cad.is_some() {
                    (densify_smooth_runs(outline, *origin, *normal), holes.iter().map(|h| densify_smooth_runs(h, *origin, *normal)).collect())
                } else {
                    (outline.clone(), holes.clone())
                };
                pieces.push(PlanarDevelopment::new(outline, holes, 1e-6)?.with_label(&label).with_exact_arcs(input.cad.is_some()).into());
            }
            SegmentResult::Curved(f) => {
                let surf = InFrame::new(f.surface().clone(), f.frame.rotation_to_world(), f.frame.origin)?;
                let (t0, t1) = f.surface().space().domain();
                let region = match f.trim_tx.split_first() {
                    Some((outer, holes)) => Region::polygon(outer.clone(), holes.to_vec()),
                    None => Region::slab(t0, t1, f.slab.0, f.slab.1),
                };
                let region = match region {
                    Ok(r) => r,
                    Err(e) => {
                        notes.push(format!("{}: trim outline not usable ({e}); developing the whole slab", seg.name));
                        Region::slab(t0, t1, f.slab.0, f.slab.1)?
                    }
                };
                let opts = DevelopOptions { label: label.clone(), ..DevelopOptions::default() };
                pieces.push(Development::new(surf, region, opts)?.into());
            }
            SegmentResult::Circular(c) => {
                pieces.push(crate::develop::CircularDevelopment::new(c.face.clone()).with_label(&label).into());
            }
            SegmentResult::RuledCad(c) => {
                // the face's own development (integrated once, when the face was taken)
                pieces.push(c.face.development.clone().with_label(&label).into());
            }
        }
    }
    // straight shared chains (rulings, polygon edges) join pieces into one pattern
    // (a ruling both fits end on is joined along that line itself)
    let joins: Vec<crate::develop::Join> = chains
        .iter()
        .enumerate()
        .filter_map(|(ci, c)| {
            if let Some(Some((p, q))) = exact_lines.get(ci) {
                return Some(crate::develop::Join { a: c.a, b: c.b, p: *p, q: *q, marking: None });
            }
            let (p, q) = (*c.points.first()?, *c.points.last()?);
            c.is_straight(1e-6).then_some(crate::develop::Join { a: c.a, b: c.b, p, q, marking: None })
        })
        .map(|mut j| {
            // a crease is a fold line (BEND); where the pieces meet tangentially, a
            // flat beside a curved piece is where a bend zone starts (BEND_ZONE), and
            // two curved or two flat pieces are one smooth surface cut apart (SEAM)
            let m = [0.5 * (j.p[0] + j.q[0]), 0.5 * (j.p[1] + j.q[1]), 0.5 * (j.p[2] + j.q[2])];
            if let (Some(da), Some(db)) = (pieces.get(j.a), pieces.get(j.b)) {
                if let (Some(na), Some(nb)) = (da.normal_at(&m), db.normal_at(&m)) {
                    if (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2]).abs() >= SEAM_MAX_ANGLE.cos() {
                        let flat = |d: &PieceDevelopment| matches!(d, PieceDevelopment::Planar(_));
                        j.marking = Some(if flat(da) != flat(db) { crate::pattern::MarkingKind::BendZone } else { crate::pattern::MarkingKind::Seam });
                    }
                }
            }
            j
        })
        .collect();
    // separately fitted neighbours meet within the fit tolerance, not to rounding
    let copts = ConnectOptions { unit: input.unit, match_tol, ..ConnectOptions::default() };
    // a join that cannot be made is dropped on its own; the others stand
    let connected = connect(pieces, &joins, &copts)?;
    // (one note a pair of pieces and reason: two pieces may meet along many chains)
    let mut said = std::collections::HashSet::new();
    for (k, why) in &connected.dropped_joins {
        if let Some(j) = joins.get(*k) {
            let note = format!("the join of segments {} and {} was not made ({why}); the other joins stand", j.a, j.b);
            if said.insert(note.clone()) {
                notes.push(note);
            }
        }
    }
    Ok(connected)
}

/// The solid occurrence each segment of a CAD model belongs to (that of the face its
/// first sample comes from; a segment never spans two faces of different solids,
/// which share no mesh vertex).
fn solids_of(mesh: &Mesh, cad: &crate::io::step_in::CadModel, segments: &[SegmentSamples]) -> Vec<usize> {
    let mut part = vec![u32::MAX; mesh.positions.len()];
    for (t, &p) in mesh.triangles.iter().zip(&mesh.part_of_triangle) {
        for &v in t {
            part[v as usize] = p;
        }
    }
    segments
        .iter()
        .map(|s| s.source_vertex.first().and_then(|&v| part.get(v as usize)).and_then(|&p| cad.faces.get(p as usize)).map_or(0, |f| f.solid))
        .collect()
}

/// The input's edges with those that strips of a twisted face run along
/// ([`super::strips::twisted_face_strips`]) cut where two strips meet on them, so that each strip's
/// run along the edge is a whole edge of its own, shared with the neighbour face
/// beyond (which the writer cuts at the same points).
fn edges_cut_at_strips(edges: &[crate::io::step_in::CadEdge], results: &[SegmentResult]) -> Vec<crate::io::step_in::CadEdge> {
    use std::collections::{HashMap, HashSet};
    // each outline point of a strip, with how many strips have it
    let mut count: HashMap<[u64; 3], usize> = HashMap::new();
    for r in results {
        if let SegmentResult::Planar { lifted: Some((outline, holes, _)), .. } = r {
            let mut own: HashSet<[u64; 3]> = HashSet::new();
            for p in outline.iter().chain(holes.iter().flatten()) {
                own.insert(p.map(f64::to_bits));
            }
            for k in own {
                *count.entry(k).or_default() += 1;
            }
        }
    }
    let shared: HashSet<[u64; 3]> = count.into_iter().filter(|&(_, n)| n >= 2).map(|(k, _)| k).collect();
    if shared.is_empty() {
        return edges.to_vec();
    }
    edges.iter().flat_map(|e| e.split_at(&shared)).collect()
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    input: &Input,
    outdir: &Path,
    segments: &[SegmentSamples],
    chains: &[SharedChain],
    exact_lines: &[Option<([f64; 3], [f64; 3])>],
    results: &[SegmentResult],
    report: &mut FitRunReport,
    sw: &mut Stopwatch,
    outputs: Outputs,
    sheet: Option<[f64; 2]>,
) -> Result<()> {
    let mut notes = Vec::new();
    // the STEP faces need only the fits: written while the development is made
    let mut faces = Vec::new();
    for (i, (seg, r)) in segments.iter().zip(results).enumerate() {
        let name = format!("segment {i}: {}", seg.name);
        match r {
            SegmentResult::Planar { lifted: Some((outline, holes, offset)), origin, normal, .. } => {
                faces.push(StepFace::TolerantPlanar {
                    origin: *origin,
                    normal: *normal,
                    outline: outline.clone(),
                    holes: holes.clone(),
                    max_offset: *offset,
                    name,
                });
            }
            SegmentResult::Planar { outline, holes, .. } => {
                faces.push(StepFace::Planar { outline: outline.clone(), holes: holes.clone(), arcs: input.cad.is_some(), name });
            }
            SegmentResult::Curved(f) => {
                // the trim as the development has it; where it is not a simple
                // polygon or turns straight back on itself, without its repeated points
                // and spikes (an apex on the boundary; points clamped onto the domain's
                // end ruling that turn back along it), which enclose nothing
                let raw = f.trim_st.first().cloned().unwrap_or_default();
                let n = raw.len();
                let turns_back = (0..n).any(|i| {
                    let (a, b, c) = (raw[(i + n - 1) % n], raw[i], raw[(i + 1) % n]);
                    let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
                    a == b || (u[0] * w[1] - u[1] * w[0] == 0.0 && u[0] * w[0] + u[1] * w[1] < 0.0)
                });
                let boundary = if !turns_back && crate::develop::self_intersections(&raw, 1e-12).is_empty() {
                    raw
                } else {
                    crate::io::step_out::clean_trim(&f.patch_world, &raw)
                };
                let simple = crate::develop::self_intersections(&boundary, 1e-12).is_empty();
                if boundary.len() >= 3 && !simple {
                    notes.push(format!("{name}: the input's outline folds on the fitted surface; the face is written untrimmed"));
                }
                if boundary.len() >= 3 && simple {
                    // a CAD face's fit faces the way the input face does (its samples'
                    // normals): the patch is written with its sides swapped where
                    // S_s × S_t points the other way, so that the shell closes
                    // consistently oriented
                    let mean_t = boundary.iter().map(|p| p[1]).sum::<f64>() / boundary.len() as f64;
                    let m = seg.normals.iter().fold([0.0; 3], |a, n| [a[0] + n[0], a[1] + n[1], a[2] + n[2]]);
                    let facing =
                        crate::ruled_face::RuledPatchSurface::new(f.patch_world.clone(), false).ok().and_then(|sf| sf.normal(mean_t)).map(|n| dot3(&n, &m));
                    if input.cad.is_some() && facing.is_some_and(|d| d < 0.0) {
                        let mut patch = f.patch_world.clone();
                        std::mem::swap(&mut patch.poles_a, &mut patch.poles_b);
                        let boundary_st = boundary.iter().map(|p| [1.0 - p[0], p[1]]).collect();
                        faces.push(StepFace::RuledTrimmed { patch, boundary_st, name });
                    } else {
                        faces.push(StepFace::RuledTrimmed { patch: f.patch_world.clone(), boundary_st: boundary, name });
                    }
                } else {
                    faces.push(StepFace::Ruled { patch: f.patch_world.clone(), name });
                }
            }
            SegmentResult::Circular(c) => {
                let f = &c.face;
                faces.push(StepFace::Circular { surface: f.surface, same_sense: f.same_sense, loops: f.loops.clone(), loops_uv: f.loops_uv.clone(), name });
            }
            SegmentResult::RuledCad(c) => {
                faces.push(StepFace::RuledTrimmed { patch: c.face.patch().clone(), boundary_st: c.face.outer_trim(), name });
            }
        }
    }
    let timed = |f: &dyn Fn() -> Result<()>| -> (Result<()>, f64) {
        let t0 = std::time::Instant::now();
        let r = f();
        (r, t0.elapsed().as_secs_f64())
    };
    let step = outdir.join("surface.step");
    let unit = input.unit;
    let match_tol = (4.0 * report.tolerance / report.bbox_diagonal).max(1e-7);
    type Developed = (crate::develop::ConnectedPattern, Vec<String>, f64);
    let (developed, r_step) = rayon::join(
        || -> Result<Developed> {
            let mut dnotes = Vec::new();
            let t0 = std::time::Instant::now();
            let connected = develop_segments(input, segments, chains, exact_lines, results, match_tol, &mut dnotes)?;
            Ok((connected, dnotes, t0.elapsed().as_secs_f64()))
        },
        || {
            // a CAD model's B-spline and ellipse edges go back as they were read, cut
            // where the strips of a twisted face meet them
            let edges = input.cad.as_ref().map_or(Vec::new(), |c| edges_cut_at_strips(&c.edges, results));
            let solids = input.cad.as_ref().map_or(Vec::new(), |c| solids_of(&input.mesh, c, segments));
            if outputs.step {
                timed(&|| crate::io::step_out::write_step_with_edges(&step, &faces, &edges, &solids, unit))
            } else {
                (Ok(()), 0.0)
            }
        },
    );
    // no surface file without its development
    let (connected, dnotes, t_develop) = match developed {
        Ok(d) => d,
        Err(e) => {
            let _ = std::fs::remove_file(&step);
            return Err(e);
        }
    };
    let (step_written, t_step) = r_step;
    step_written?;
    notes.extend(dnotes);
    // `develop` is its own time (the STEP file overlapped it)
    sw.restart();
    sw.laps.push(StageTime { stage: "develop".into(), seconds: t_develop });
    // the tessellation: each fitted face triangulated to a quarter of the fit
    // tolerance (rulings are straight, so a ruled face needs few triangles), its
    // vertices on the fitted surface with its normals and the development as texture
    // coordinates, the faces made on all threads (crate::tessellate)
    // (no tessellation when neither surface.glb nor surface.obj is asked for)
    let tess = if outputs.glb || outputs.obj {
        crate::tessellate::fitted_faces(segments, results, &connected.pieces, report.tolerance / 4.0)
    } else {
        Mesh::default()
    };
    sw.lap("tessellate");
    let glb = outdir.join("surface.glb");
    let obj = outdir.join("surface.obj");
    let dxf = outdir.join("development.dxf");
    let svg = outdir.join("development.svg");
    let html = outdir.join("report.html");
    report.files = [(outputs.step, &step), (outputs.glb, &glb), (outputs.obj, &obj), (outputs.dxf, &dxf), (outputs.svg, &svg), (outputs.html, &html)]
        .into_iter()
        .filter(|(w, _)| *w)
        .map(|(_, p)| p.clone())
        .collect();
    let skip = || (Ok(()), 0.0);
    // the files are independent: written side by side (the tessellations' formatting
    // and every file's fsync overlap), each timed on its own; `write` is their wall
    // time. The surfaces need only the tessellation, so the development's isometry
    // check (`develop_check`, its own time) and the report it completes are made
    // beside them, while the disk takes the large files
    let pattern = &connected.pattern;
    // the pieces laid out for cutting (the DXF and SVG); the HTML report keeps the development's own
    let nested = crate::nest::nest(pattern, &crate::nest::NestOptions { sheet, gap: None })?;
    report.layout = Some(nested.report());
    let ((t_check, r_dxf, r_svg, r_html), (r_glb, r_obj)) = rayon::join(
        || {
            let t0 = std::time::Instant::now();
            let piece_reports = connected.piece_reports();
            let t_check = t0.elapsed().as_secs_f64();
            let dev_report = connected.report_from(&piece_reports);
            // the areas of the faces as written: each piece's quadrature over its trimmed
            // region (what OpenCASCADE measures of surface.step), pieces in segment order
            for (sr, pr) in report.segments.iter_mut().filter(|s| s.refusal.is_none()).zip(&piece_reports) {
                sr.area_3d = pr.area_3d;
            }
            report.area_3d = report.segments.iter().map(|s| s.area_3d).sum();
            if dev_report.folds || dev_report.area_error_rel > 1e-6 {
                notes.push(format!(
                    "the development is not isometric (length error {:.3e}, area error {:.3e} relative{}): the fitted surface {}; a smaller tolerance or a finer mesh avoids it",
                    dev_report.max_length_error_rel,
                    dev_report.area_error_rel,
                    if dev_report.folds { ", folds" } else { "" },
                    if dev_report.folds { "folds over the part (its curve of regression crosses it)" } else { "could not be integrated to rounding" }
                ));
            }
            report.area_flat = connected.pattern.pieces.iter().map(|p| p.area()).sum();
            report.development = Some(dev_report);
            report.notes.extend(std::mem::take(&mut notes));
            let report_ref: &FitRunReport = report;
            let r_dxf = if outputs.dxf {
                timed(&|| crate::io::dxf::write_dxf_annotated(&dxf, &nested.pattern, &nested.annotations, &crate::io::dxf::DxfOptions::default()))
            } else {
                skip()
            };
            let r_svg = if outputs.svg {
                timed(&|| crate::io::svg::write_svg_annotated(&svg, &nested.pattern, &nested.annotations, &crate::io::svg::SvgOptions::default()))
            } else {
                skip()
            };
            let r_html = if outputs.html {
                timed(&|| {
                    let view = crate::report_html::ReportInput::from_pipeline(report_ref, segments, results, &[], Some(pattern));
                    crate::report_html::write_report_html(&html, &view)
                })
            } else {
                skip()
            };
            (t_check, r_dxf, r_svg, r_html)
        },
        || {
            rayon::join(
                || if outputs.glb { timed(&|| crate::io::mesh_out::write_glb(&glb, &tess, unit.short_name())) } else { skip() },
                || if outputs.obj { timed(&|| crate::io::mesh_out::write_obj(&obj, &tess)) } else { skip() },
            )
        },
    );
    sw.lap("write");
    sw.laps.push(StageTime { stage: "develop_check".into(), seconds: t_check });
    for (stage, (r, secs)) in
        [("write_step", (Ok(()), t_step)), ("write_glb", r_glb), ("write_obj", r_obj), ("write_dxf", r_dxf), ("write_svg", r_svg), ("write_html", r_html)]
    {
        r?;
        sw.laps.push(StageTime { stage: stage.into(), seconds: secs });
    }
    report.validation = super::validation::checks(input, segments, &report.segments);
    let rp = outdir.join("report.json");
    report.files.push(rp.clone());
    // the report's own writing is the last stage; its time cannot be inside it
    report.timings = sw.laps.clone();
    write_json(&rp, report)
}
